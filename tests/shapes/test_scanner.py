import math

import numpy as np
import pytest

from shapes import InputError
from shapes.primitives import Primitive
from shapes.scanner import FLOOR_ID, ScannerSpec, random_camera, scan

EXACT = ScannerSpec(noise=False, dropout=0.0, grazing_deg=90.0)


def _sphere(radius):
    return Primitive("sphere", np.full(3, 2 * radius), np.eye(3), np.array([0, 0, radius]))


def _scan(primitive, camera, spec=EXACT, seed=0, margin=0.0):
    vertices, triangles = primitive.mesh()
    target = primitive.translation
    radius = float(np.linalg.norm(vertices - target, axis=1).max())
    return scan([(vertices, triangles)], np.asarray(camera, float), target, radius,
                np.random.default_rng(seed), spec, margin=margin)


def test_only_the_surface_facing_the_camera_is_seen():
    sphere = _sphere(0.1)
    camera = np.array([0.0, -1.0, 0.6])
    view = _scan(sphere, camera)
    on_object = view.points[view.mesh_ids != FLOOR_ID]
    assert len(on_object) > 500
    outward = on_object - sphere.translation
    outward /= np.linalg.norm(outward, axis=1, keepdims=True)
    sight = camera - on_object
    sight /= np.linalg.norm(sight, axis=1, keepdims=True)
    # Visible points face the camera; the mesh's facets (7.5 degrees) allow a little past the limb.
    cosine = np.sum(outward * sight, axis=1)
    assert cosine.min() > -math.sin(math.radians(7.5))
    assert np.mean(cosine > 0.5) > 0.5
    assert sphere.surface_distance(on_object).max() < 2e-3


def test_floor_hits_are_labelled_and_lie_at_zero():
    view = _scan(_sphere(0.1), [0.0, -1.0, 0.6], margin=0.05)
    floor = view.points[view.mesh_ids == FLOOR_ID]
    assert len(floor) > 0
    assert np.abs(floor[:, 2]).max() < 1e-5


def test_depth_noise_follows_the_quadratic_model():
    box = Primitive("cube", np.array([0.3, 0.3, 0.1]), np.eye(3), np.array([0, 0, 0.05]))
    spec = ScannerSpec(noise=True, dropout=0.0, grazing_deg=90.0)
    camera = np.array([0.0, 0.0, 1.5])  # looking straight down at the top face, z = 1.4 m away
    view = _scan(box, camera, spec)
    top = view.points[view.mesh_ids != FLOOR_ID]
    top = top[np.abs(top[:, 2] - 0.1) < 0.05]
    sigma = spec.noise_base + spec.noise_quadratic * (1.4 - 0.4) ** 2
    assert np.std(top[:, 2] - 0.1) == pytest.approx(sigma, rel=0.15)


def test_dropout_removes_up_to_its_fraction():
    sphere = _sphere(0.05)
    full = len(_scan(sphere, [0, -1, 0.5]).points)
    kept = [len(_scan(sphere, [0, -1, 0.5], ScannerSpec(noise=False, dropout=0.6,
                                                         grazing_deg=90.0), seed).points) / full
            for seed in range(40)]
    assert min(kept) >= 0.4 - 0.05 and max(kept) <= 1
    assert np.mean(kept) == pytest.approx(0.7, abs=0.07)


def test_grazing_incidence_loses_depth():
    sphere = _sphere(0.05)
    full = _scan(sphere, [0, -1, 0.5])
    grazing = _scan(sphere, [0, -1, 0.5], ScannerSpec(noise=False, dropout=0.0, grazing_deg=45))
    assert len(grazing.points) < 0.9 * len(full.points)


def test_far_objects_get_fewer_points():
    sphere = _sphere(0.025)
    near = len(_scan(sphere, [0, -0.6, 0.025]).points)
    far = len(_scan(sphere, [0, -2.0, 0.025]).points)
    assert near / far == pytest.approx((2.0 / 0.6) ** 2, rel=0.25)


def test_cameras_stay_in_the_upper_hemisphere():
    rng = np.random.default_rng(0)
    spec = ScannerSpec()
    target = np.array([0, 0, 0.1])
    for _ in range(200):
        offset = random_camera(rng, target, spec) - target
        distance = np.linalg.norm(offset)
        elevation = math.degrees(math.asin(offset[2] / distance))
        assert spec.distance[0] <= distance <= spec.distance[1]
        assert spec.elevation[0] - 1e-9 <= elevation <= spec.elevation[1] + 1e-9


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"distance": (2.0, 1.0)}, "scanner.distance"),
    ({"elevation": (10.0, 100.0)}, "scanner.elevation"),
    ({"dropout": 1.0}, "scanner.dropout"),
])
def test_bad_scanner_specs_are_named(kwargs, message):
    with pytest.raises(InputError, match=message):
        ScannerSpec(**kwargs)
