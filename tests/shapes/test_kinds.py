"""Every registered kind of shape, walked through the registry: a new kind is covered here
without new test code."""

import json
import math

import numpy as np
import pytest

from shapes import CLASSES, InputError
from shapes.kinds import KINDS, RECOVERY_KIND, get_kind
from shapes.primitives import Primitive, PrimitiveSpec, sample_primitive

KIND_NAMES = list(KINDS)


def test_labels_follow_the_registry():
    assert CLASSES == tuple(KINDS) == ("cube", "cylinder", "cone", "sphere")
    assert RECOVERY_KIND in KINDS
    assert all(Primitive(name, np.ones(3), np.eye(3), np.zeros(3)).label == label
               for label, name in enumerate(CLASSES))


def test_an_unknown_kind_is_named():
    with pytest.raises(InputError, match="unknown class 'torus'"):
        get_kind("torus")


@pytest.mark.parametrize("name", KIND_NAMES)
def test_unit_mesh_has_unit_extent_and_is_centred(name):
    vertices, triangles = get_kind(name).unit_mesh
    assert np.allclose(vertices.max(0) - vertices.min(0), 1, atol=1e-3)
    assert np.allclose((vertices.max(0) + vertices.min(0)) / 2, 0, atol=1e-3)
    assert triangles.dtype == np.uint32 and triangles.max() < len(vertices)


@pytest.mark.parametrize("name", KIND_NAMES)
def test_surface_samples_lie_on_the_surface_and_nothing_else_does(name):
    rng = np.random.default_rng(1)
    primitive = sample_primitive(name, rng, PrimitiveSpec())
    surface = primitive.sample_surface(500, rng)
    scale = primitive.dims.max()
    # The mesh is a polygon approximation of curved surfaces: within a fraction of a percent.
    assert primitive.surface_distance(surface).max() < 0.005 * scale
    centre = primitive.translation
    far = centre + np.array([[2 * scale, 0, 0], [0, 0, 3 * scale]])
    assert (primitive.surface_distance(far) > scale).all()
    # Shrunk towards its centre by half, the surface is strictly inside: off the surface.
    inside = centre + (surface - centre) * 0.5
    assert primitive.surface_distance(inside).min() > 0


@pytest.mark.parametrize("name", KIND_NAMES)
def test_sampled_dims_respect_the_size_range(name):
    spec = PrimitiveSpec(size=(0.1, 0.2))
    rng = np.random.default_rng(2)
    for _ in range(30):
        dims = get_kind(name).sample_dims(rng, spec)
        assert dims.shape == (3,) and (dims > 0).all()
        assert 0.1 - 1e-9 <= dims.max() <= 0.2 + 1e-9


@pytest.mark.parametrize("name", KIND_NAMES)
def test_free_sizes_round_trip(name):
    kind = get_kind(name)
    dims = kind.sample_dims(np.random.default_rng(3), PrimitiveSpec())
    assert np.allclose(kind.dims_from_sizes(kind.free_sizes(dims)), dims)


@pytest.mark.parametrize("name", KIND_NAMES)
def test_parameters_are_plain_json_with_finite_numbers(name):
    primitive = sample_primitive(name, np.random.default_rng(4), PrimitiveSpec())
    named = json.loads(json.dumps(primitive.parameters()))
    numbers = np.concatenate([np.ravel(v) for v in named.values()]).astype(float)
    assert len(named) >= 2 and np.isfinite(numbers).all()


@pytest.mark.parametrize("name", KIND_NAMES)
def test_contact_pairs_are_opposite_points_of_the_surface(name):
    rng = np.random.default_rng(5)
    up = np.array([0.0, 0.0, 1.0])
    for _ in range(5):
        primitive = sample_primitive(name, rng, PrimitiveSpec())
        pairs = primitive.shape.contact_pairs(primitive, np.zeros(3), up)
        assert pairs
        for contacts, normals in pairs:
            assert primitive.surface_distance(contacts).max() < 1e-6
            assert np.allclose(np.linalg.norm(normals, axis=1), 1)
            # Mirror images across the grasp line (opposite, but for a cone's flank tilted
            # alike toward the apex), pointing away from each other along it.
            line = contacts[0] - contacts[1]
            line /= np.linalg.norm(line)
            along = normals @ line
            assert np.isclose(along[0], -along[1]) and along[0] > 0
            assert np.allclose(normals[0] - along[0] * line, normals[1] - along[1] * line)


def test_parameters_name_each_class_in_its_own_terms():
    cone = Primitive("cone", np.array([0.1, 0.1, 0.2]), np.eye(3), np.array([0, 0, 0.1]))
    named = cone.parameters()
    assert np.allclose(named["apex"], [0, 0, 0.2]) and np.allclose(named["axis"], [0, 0, -1])
    assert np.isclose(named["half_angle_deg"], math.degrees(math.atan(0.05 / 0.2)))
    assert named["height"] == 0.2 and named["radius"] == 0.05
    lying = Primitive("cylinder", np.array([0.06, 0.06, 0.3]),
                      np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float), np.zeros(3))
    named = lying.parameters()
    assert np.allclose(np.abs(named["axis"]), [1, 0, 0]) and named["length"] == 0.3
    ball = Primitive("sphere", np.full(3, 0.1), np.eye(3), np.zeros(3))
    assert ball.parameters() == {"centre": [0.0, 0.0, 0.0], "radius": 0.05}
    box = Primitive("cube", np.array([0.1, 0.2, 0.3]), np.eye(3), np.zeros(3))
    assert box.parameters()["size"] == [0.1, 0.2, 0.3]
