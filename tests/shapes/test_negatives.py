"""Every negative family, walked through the registry: a new family is covered here without new
test code."""

import numpy as np
import pytest

from shapes import CLASSES, InputError
from shapes.kinds import KINDS, NEGATIVES, OPEN_SET_CLASSES, OTHER, get_negative
from shapes.kinds.negatives import TRAITS
from shapes.primitives import PrimitiveSpec, sample_negative, sample_primitive
from shapes.scanner import FLOOR_ID, ScannerSpec, scan

FAMILIES = list(NEGATIVES)
SPEC = PrimitiveSpec()
SEEDS = range(8)


def _ray_hits(vertices, triangles, origins, directions) -> np.ndarray:
    """Distance along each ray to the first hit (inf: none)."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene(nthreads=1)
    scene.add_triangles(vertices.astype(np.float32), triangles.astype(np.uint32))
    rays = np.c_[origins, directions].astype(np.float32)
    return scene.cast_rays(rays, nthreads=1)["t_hit"].numpy()


def _axis_rays(vertices, triangles) -> np.ndarray:
    """Along each local axis, both ways, a ray through the bounding box's centre from outside it:
    the first hit's distance past the centre (negative: before it; inf: no hit)."""
    centre = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
    reach = 2 * np.ptp(vertices, axis=0).max()
    directions = np.concatenate([np.eye(3), -np.eye(3)])
    return _ray_hits(vertices, triangles, centre - reach * directions, directions) - reach


def has_hole(vertices, triangles) -> bool:
    return bool(np.isinf(_axis_rays(vertices, triangles)).any())


def is_open(vertices, triangles) -> bool:
    return bool((_axis_rays(vertices, triangles) > 0).any())


def is_concave(vertices, triangles) -> bool:
    """Enclosing well under 90 % of its convex hull (a tessellated primitive fills 97 % or more)."""
    from scipy.spatial import ConvexHull

    corners = vertices[triangles]
    volume = np.einsum("ij,ij->i", corners[:, 0], np.cross(corners[:, 1], corners[:, 2])).sum() / 6
    return abs(volume) < 0.9 * ConvexHull(vertices).volume


def is_bumpy(vertices, triangles) -> bool:
    """The distance from a least-squares sphere's centre varies by 15 % of its mean or more."""
    design = np.c_[2 * vertices, np.ones(len(vertices))]
    centre = np.linalg.lstsq(design, (vertices ** 2).sum(axis=1), rcond=None)[0][:3]
    radius = np.linalg.norm(vertices - centre, axis=1)
    return np.ptp(radius) >= 0.15 * radius.mean()


def is_slanted(vertices, triangles) -> bool:
    """Two of its faces meet more than 10 degrees away from parallel or square."""
    corners = vertices[triangles]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    cosines = np.abs(normals @ normals.T)
    box_like = (cosines > np.cos(np.radians(10))) | (cosines < np.sin(np.radians(10)))
    return not box_like.all()


def is_thin(vertices, triangles) -> bool:
    """Thinner than the flattest box and disc the primitives' ranges give."""
    extents = np.ptp(vertices, axis=0)
    return extents.min() < min(SPEC.box_aspect[0], SPEC.cylinder_aspect[0]) * extents.max()


# Each trait's test and the primitives it tells a family apart from (a box is bumpy about a
# sphere's centre, but it is no blob: the blob has no planes).
TRAIT_TESTS = {
    "hole": (has_hole, CLASSES),
    "open": (is_open, CLASSES),
    "concave": (is_concave, CLASSES),
    "bumpy": (is_bumpy, ("sphere",)),
    "slanted": (is_slanted, ("cube",)),
    "thin": (is_thin, ("cube", "cylinder")),
}


def test_the_registry_keeps_the_four_classes_first():
    assert CLASSES == ("cube", "cylinder", "cone", "sphere")
    assert OPEN_SET_CLASSES == ("cube", "cylinder", "cone", "sphere", "other")
    assert OPEN_SET_CLASSES.index(OTHER) == 4
    assert not set(NEGATIVES) & set(OPEN_SET_CLASSES)
    assert all(kind.label == OTHER for kind in NEGATIVES.values())
    assert all(kind.label == name for name, kind in KINDS.items())
    assert set(TRAIT_TESTS) == set(TRAITS)


def test_an_unknown_family_is_named():
    with pytest.raises(InputError, match="unknown negative family 'donut'"):
        get_negative("donut")


@pytest.mark.parametrize("family", FAMILIES)
def test_shapes_rest_on_the_floor_within_the_size_range(family):
    spec = PrimitiveSpec(size=(0.1, 0.2))
    rng = np.random.default_rng(1)
    for _ in range(10):
        negative = sample_negative(family, rng, spec)
        vertices, triangles = negative.mesh()
        assert vertices.dtype == np.float32 and triangles.dtype == np.uint32
        assert triangles.max() < len(vertices)
        assert abs(vertices[:, 2].min()) < 1e-6
        assert 0.1 - 1e-6 <= negative.dims.max() <= 0.2 + 1e-6
        assert np.allclose(np.ptp(negative.vertices, axis=0), negative.dims)
        assert np.allclose(negative.rotation @ negative.rotation.T, np.eye(3))
        assert negative.label == 4


@pytest.mark.parametrize("family", FAMILIES)
def test_shapes_scan_like_primitives(family):
    """The virtual scanner sees each shape, as render_shape casts rays at it."""
    spec = ScannerSpec(noise=False, dropout=0.0)
    rng = np.random.default_rng(2)
    for _ in range(3):
        vertices, triangles = sample_negative(family, rng, SPEC).mesh()
        target = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
        radius = float(np.linalg.norm(vertices - target, axis=1).max())
        view = scan([(vertices, triangles)], target + np.array([0.0, -0.9, 0.9]), target,
                    radius, rng, spec)
        assert (view.mesh_ids != FLOOR_ID).sum() >= 20


@pytest.mark.parametrize("family", FAMILIES)
def test_each_family_has_its_trait(family):
    kind = NEGATIVES[family]
    assert kind.trait in TRAIT_TESTS, f"{family}: trait {kind.trait!r} has no test"
    has_trait = TRAIT_TESTS[kind.trait][0]
    for seed in SEEDS:
        assert has_trait(*kind.local_mesh(np.random.default_rng(seed), SPEC)), (family, seed)


@pytest.mark.parametrize("trait", list(TRAIT_TESTS))
def test_primitives_lack_the_traits(trait):
    has_trait, unlike = TRAIT_TESTS[trait]
    rng = np.random.default_rng(3)
    for name in unlike:
        for _ in range(len(SEEDS)):
            primitive = sample_primitive(name, rng, SPEC)
            vertices, triangles = primitive.shape.unit_mesh
            assert not has_trait(vertices * primitive.dims, triangles), (trait, name)

