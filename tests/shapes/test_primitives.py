import math

import numpy as np
import pytest

from shapes import CLASSES, InputError
from shapes.primitives import Primitive, PrimitiveSpec, sample_primitive

SPEC = PrimitiveSpec()


def _samples(kind, count=200, seed=0, spec=SPEC):
    rng = np.random.default_rng(seed)
    return [sample_primitive(kind, rng, spec) for _ in range(count)]


@pytest.mark.parametrize("kind", CLASSES)
def test_every_primitive_rests_on_the_floor_within_its_size(kind):
    for primitive in _samples(kind, 50):
        vertices, _ = primitive.mesh()
        assert vertices[:, 2].min() == pytest.approx(0, abs=1e-6)
        assert SPEC.size[0] - 1e-9 <= primitive.dims.max() <= SPEC.size[1] + 1e-9
        assert np.allclose(primitive.rotation @ primitive.rotation.T, np.eye(3))


@pytest.mark.parametrize("kind", CLASSES)
def test_mesh_vertices_lie_on_the_ideal_surface(kind):
    for primitive in _samples(kind, 10):
        vertices, _ = primitive.mesh()
        assert primitive.surface_distance(vertices).max() < 1e-6 * primitive.dims.max() + 1e-7


def test_surface_distance_of_points_off_the_surface():
    box = Primitive("cube", np.array([2.0, 2.0, 2.0]), np.eye(3), np.zeros(3))
    assert box.surface_distance(np.array([[0, 0, 0], [3, 0, 0], [2, 2, 1]])).tolist() == \
        pytest.approx([1, 2, math.sqrt(2)])
    cone = Primitive("cone", np.array([2.0, 2.0, 2.0]), np.eye(3), np.zeros(3))
    # The apex is at z = 1, the base disc of radius 1 at z = -1.
    assert cone.surface_distance(np.array([[0, 0, 2], [0, 0, -1], [0, 0, -3]])).tolist() == \
        pytest.approx([1, 0, 2])
    sphere = Primitive("sphere", np.array([2.0, 2.0, 2.0]), np.eye(3), np.zeros(3))
    assert sphere.surface_distance(np.array([[0, 0, 0], [0, 3, 0]])).tolist() == [1, 2]


def test_boxes_range_from_cubes_to_flat_and_long():
    ratios = np.array([np.sort(p.dims) / p.dims.max() for p in _samples("cube", 400)])
    assert (ratios[:, 0] == 1).mean() == pytest.approx(SPEC.cube_probability, abs=0.06)
    assert (ratios[:, 0] < 0.3).mean() > 0.2  # flat or long
    long = (ratios[:, 1] < 0.3)  # two short sides: a long box
    flat = (ratios[:, 0] < 0.3) & (ratios[:, 1] > 0.7)
    assert long.any() and flat.any()


def test_attitudes_follow_their_weights():
    spec = PrimitiveSpec(attitude={"standing": 1, "lying": 1, "tipped": 2})
    tilts = np.degrees([math.acos(np.clip(p.rotation[2, 2], -1, 1))
                        for p in _samples("cylinder", 800, spec=spec)])
    standing, lying = np.isclose(tilts, 0, atol=1e-6), np.isclose(tilts, 90, atol=1e-6)
    tipped = (tilts >= 10) & (tilts <= 80)
    assert standing.mean() == pytest.approx(0.25, abs=0.05)
    assert lying.mean() == pytest.approx(0.25, abs=0.05)
    assert tipped.mean() == pytest.approx(0.5, abs=0.05)


def test_a_lying_cone_rests_on_a_generator_line():
    spec = PrimitiveSpec(attitude={"lying": 1})
    for cone in _samples("cone", 20, spec=spec):
        vertices, _ = cone.mesh()
        local = cone.to_local(vertices)
        apex = vertices[np.argmax(local[:, 2])]
        assert apex[2] < 0.005 * cone.dims.max()  # the apex touches the floor...
        touching = vertices[vertices[:, 2] < 0.005 * cone.dims.max()]  # 48-gon rim: not exact
        # ...and so does a line from it to the base rim, one slant height long.
        slant = math.hypot(cone.dims[0] / 2, cone.dims[2])
        assert np.linalg.norm(touching - apex, axis=1).max() == pytest.approx(slant, rel=1e-3)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"size": (0.2, 0.1)}, "primitives.size"),
    ({"attitude": {"upside_down": 1}}, "unknown attitude 'upside_down'"),
    ({"attitude": {"standing": 0, "lying": 0}}, "not all zero"),
])
def test_bad_primitive_specs_are_named(kwargs, message):
    with pytest.raises(InputError, match=message):
        PrimitiveSpec(**kwargs)


def test_unknown_class_is_named():
    with pytest.raises(InputError, match="unknown class 'pyramid'"):
        sample_primitive("pyramid", np.random.default_rng(0), SPEC)
