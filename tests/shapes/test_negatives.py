"""Every negative family, walked through the registry (a new family is covered here without new
test code), datasets with the class `other`, and classes drawn in part from a family."""

from dataclasses import replace

import numpy as np
import pytest
import yaml

from shapes import CLASSES, InputError
from shapes.dataset import DatasetSpec, class_counts, generate, split_labels, write_dataset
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


def has_cut(vertices, triangles) -> bool:
    """A flat face (triangles facing the same way, within a degree), 5 % of the surface or more,
    15 degrees or more from each local axis; a primitive's facets off its axes are its sides'
    strips, each a 48th of them."""
    corners = vertices[triangles]
    areas = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    size = np.linalg.norm(areas, axis=1)
    normals = areas / size[:, None]
    facing = normals @ normals.T > np.cos(np.radians(1))
    oblique = np.abs(normals).max(axis=1) < np.cos(np.radians(15))
    return bool((oblique & (facing @ size >= 0.05 * size.sum())).any())


# Each trait's test and the primitives it tells a family apart from (a box is bumpy about a
# sphere's centre, but it is no blob: the blob has no planes).
TRAIT_TESTS = {
    "hole": (has_hole, CLASSES),
    "open": (is_open, CLASSES),
    "concave": (is_concave, CLASSES),
    "bumpy": (is_bumpy, ("sphere",)),
    "slanted": (is_slanted, ("cube",)),
    "thin": (is_thin, ("cube", "cylinder")),
    "cut": (has_cut, CLASSES),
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
def test_each_family_is_a_closed_surface(family):
    """Every edge is walked once each way by the triangles: no hole in the surface, and its
    triangles all turned the same way (overlapping parts are each closed)."""
    for seed in SEEDS:
        _, triangles = NEGATIVES[family].local_mesh(np.random.default_rng(seed), SPEC)
        edges = triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).tolist()
        assert sorted(map(tuple, edges)) == sorted((b, a) for a, b in edges), (family, seed)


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


OPEN_SET = {"cube": 8, "cylinder": 8, "cone": 4, "sphere": 6, "other": 6}


@pytest.mark.parametrize(("total", "expected"), [(32, [8, 8, 4, 6, 6]), (10, [3, 2, 1, 2, 2])])
def test_other_is_label_4_in_its_proportion(total, expected):
    assert class_counts(total, OPEN_SET).tolist() == expected
    spec = DatasetSpec(seed=1, splits={"train": total}, proportions=OPEN_SET)
    assert spec.classes == OPEN_SET_CLASSES
    assert np.bincount(split_labels(spec, "train"), minlength=5).tolist() == expected


def test_a_dataset_with_negatives_records_them(tmp_path):
    spec = DatasetSpec(seed=2, splits={"train": 12}, negatives=("torus", "bowl"),
                       proportions={"cube": 1, "sphere": 1, "other": 2})
    split = write_dataset(spec, tmp_path, fmt="both", workers=1)["train"]
    with np.load(tmp_path / "train.npz", allow_pickle=False) as data:
        assert tuple(data["classes"]) == OPEN_SET_CLASSES
        assert np.bincount(data["labels"], minlength=5).tolist() == [3, 0, 0, 3, 6]
    with np.load(tmp_path / "train_points.npz", allow_pickle=False) as data:
        family = data["family"]
        assert set(family[data["labels"] == 4]) <= {"torus", "bowl"}
        assert (family[data["labels"] < 4] == np.array(CLASSES)[data["labels"][data["labels"] < 4]]
                ).all()
        assert data["dims"].shape == (12, 3)
    record = yaml.safe_load((tmp_path / "dataset.yaml").read_text())
    assert record["counts"]["train"] == {"cube": 3, "cylinder": 0, "cone": 0, "sphere": 3,
                                         "other": 6}
    assert DatasetSpec.from_config(record) == spec
    assert [p.kind for p in split.primitives] == family.tolist()


def test_without_other_nothing_changes(small_spec, tmp_path):
    """Zero weight for `other` (or none) and any choice of families give the same bytes."""
    write_dataset(small_spec, tmp_path / "none", fmt="both", workers=1)
    zero = DatasetSpec(seed=small_spec.seed, splits=small_spec.splits,
                       proportions=small_spec.proportions | {"other": 0}, negatives=("torus",))
    write_dataset(zero, tmp_path / "zero", fmt="both", workers=1)
    for name in ("train.npz", "train_points.npz", "val.npz", "test.npz"):
        assert (tmp_path / "none" / name).read_bytes() == (tmp_path / "zero" / name).read_bytes()
    with np.load(tmp_path / "zero" / "train_points.npz", allow_pickle=False) as data:
        assert tuple(data["classes"]) == CLASSES and "family" not in data


def test_the_four_classes_draw_what_they_drew_before():
    """The first labels of the thesis' test split, as the generator drew them before negatives."""
    assert split_labels(DatasetSpec(), "test")[:12].tolist() == [0, 2, 0, 1, 1, 2, 3, 3, 0, 0, 1, 0]


def test_negatives_come_only_with_other():
    spec = DatasetSpec(seed=4, splits={"train": 16}, proportions={"cube": 1, "other": 1},
                       negatives=("blob",))
    split = generate(spec, workers=1, points=True)["train"]
    kinds = [p.kind for p in split.primitives]
    assert {kinds[i] for i in np.flatnonzero(split.labels == 4)} == {"blob"}
    assert {kinds[i] for i in np.flatnonzero(split.labels == 0)} == {"cube"}


@pytest.mark.parametrize(("config", "message"), [
    ({"negatives": ["torus", "donut"]}, "unknown negative family 'donut'"),
    ({"negatives": []}, "negatives must be a non-empty list"),
    ({"negatives": "torus"}, "negatives must be a non-empty list"),
    ({"negatives": ["torus", "torus"]}, "negatives lists 'torus' more than once"),
    ({"proportions": {"cube": 1, "other": -1}}, "must be finite and >= 0"),
    ({"proportions": {"others": 1}}, "unknown class 'others'"),
])
def test_bad_negatives_are_named_in_one_line(config, message):
    with pytest.raises(InputError, match=message) as error:
        DatasetSpec.from_config(config)
    assert "\n" not in str(error.value)


def test_a_class_can_draw_a_share_of_its_shapes_from_a_family(tmp_path):
    """Open-topped cups counted as cylinders (real scans label pots and mugs so): drawn in about
    their share of the cylinders, labelled cylinder, named in the points file; the other classes'
    shapes are what they were without the variant."""
    plain = DatasetSpec(seed=3, splits={"train": 40}, proportions={"cube": 1, "cylinder": 3})
    spec = replace(plain, variants={"cylinder": {"cup": 0.5}})
    split = write_dataset(spec, tmp_path, fmt="both", workers=1)["train"]
    before = generate(plain, workers=1)["train"]
    kinds = np.array([p.kind for p in split.primitives])
    cylinders = split.labels == 1
    assert set(kinds[cylinders]) == {"cylinder", "cup"}
    assert 0.3 <= np.mean(kinds[cylinders] == "cup") <= 0.7
    assert (split.labels == before.labels).all()
    assert (split.voxels[~cylinders] == before.voxels[~cylinders]).all()
    with np.load(tmp_path / "train_points.npz", allow_pickle=False) as data:
        assert (data["family"] == kinds).all() and tuple(data["classes"]) == CLASSES
    assert DatasetSpec.from_config(
        yaml.safe_load((tmp_path / "dataset.yaml").read_text())) == spec


@pytest.mark.parametrize(("config", "message"), [
    ({"variants": {"cyl": {"cup": 0.2}}}, "unknown class 'cyl' in variants"),
    ({"variants": {"cylinder": {"mug": 0.2}}}, "unknown negative family 'mug'"),
    ({"variants": {"cylinder": {"cup": 1.5}}}, r"cylinder.cup must be a share in \(0, 1\]"),
    ({"variants": {"cylinder": {"cup": 0.6, "tube": 0.6}}}, "shares sum to 1.2 > 1"),
    ({"variants": {"cylinder": {"cup": True}}}, r"cylinder.cup must be a share in \(0, 1\]"),
    ({"variants": {"cylinder": 0.3}}, "variants.cylinder must map families to shares"),
    ({"variants": {"cylinder": {"cup": 0.2}}, "proportions": {"cube": 1, "other": 1},
      "negatives": ["cup", "bowl"]}, "'cup' is also one of the negatives"),
])
def test_bad_variants_are_named_in_one_line(config, message):
    with pytest.raises(InputError, match=message) as error:
        DatasetSpec.from_config(config)
    assert "\n" not in str(error.value)
