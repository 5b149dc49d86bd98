import hashlib
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from shapes import InputError
from shapes.corruptions import FAMILIES, stream
from shapes.dataset import SPLITS, DatasetSpec, RimSpec, generate, generate_sample
from shapes.randomize import ORDER, RandomizeSpec, streams

SPLIT_SIZES = {"train": 6, "val": 2, "test": 3}
# Computed with the generator as it was before randomization existed (8aa0097^): the thesis
# recipe, four classes and open set. Voxels and point counts, not the points' bytes: their last
# bits follow the CPU's vector maths (AVX-512 and AVX2 builds of numpy round differently).
THESIS_DIGEST = "8fb1ff869498de18588925211d603002679e58b5df79ed79f0fbf5ab511a4cfd"


def _spec(**families) -> DatasetSpec:
    return DatasetSpec(seed=2, splits=SPLIT_SIZES, rim=RimSpec(probability=1.0),
                       randomize=RandomizeSpec(families=families))


def _always(name, severity=(5.0, 5.0)) -> DatasetSpec:
    return _spec(**{name: {"probability": 1.0, "severity": severity}})


def _pairs(spec, split="train"):
    """Each sample of `split` with randomization and the same sample without."""
    plain = _spec()
    return [(generate_sample(spec, split, i), generate_sample(plain, split, i))
            for i in range(spec.splits[split])]


# The families `other` was drawn from when THESIS_DIGEST was taken (later ones change the draw).
FIRST_NEGATIVES = ("torus", "bowl", "cup", "l_bracket", "t_bracket", "wedge", "pyramid",
                   "tetrahedron", "blob", "fragment", "box_cylinder", "sphere_pair")


def test_off_leaves_the_thesis_dataset_identical():
    digest = hashlib.sha256()
    for other in (0, 6):
        spec = DatasetSpec(splits={"train": 5, "val": 2, "test": 2},
                           proportions={"cube": 8, "cylinder": 8, "cone": 4, "sphere": 6,
                                        "other": other}, negatives=FIRST_NEGATIVES)
        for split in generate(spec, workers=1, points=True).values():
            digest.update(split.voxels.tobytes())
            digest.update(np.array([len(points) for points in split.points]).tobytes())
    assert digest.hexdigest() == THESIS_DIGEST


def test_an_old_record_without_randomize_means_off():
    record = DatasetSpec().to_config()
    del record["randomize"]
    assert DatasetSpec.from_config(record) == DatasetSpec()
    assert DatasetSpec().randomize == RandomizeSpec(families={n: {"probability": 0.0}
                                                              for n in ORDER})


def test_rim_keeps_floor_beyond_the_samples_own_rim():
    spec = _always("rim")
    for index in range(SPLIT_SIZES["train"]):
        randomized = generate_sample(spec, "train", index)
        objects = randomized.points[~randomized.on_floor]
        distance = cKDTree(objects).query(randomized.points[randomized.on_floor])[0]
        assert distance.max() > RimSpec().width[1] + 0.01


def test_occlusion_removes_points():
    for randomized, plain in _pairs(_always("occlusion")):
        assert len(randomized.points) < 0.6 * len(plain.points)


def test_scale_mode_voxelizes_the_same_points_at_a_fixed_scale():
    for randomized, plain in _pairs(_always("scale_mode")):
        assert np.array_equal(randomized.points, plain.points)
        # A grid 1 m across: shapes of 5-30 cm fill a few voxels, far fewer than when fitted.
        assert 0 < randomized.voxels.sum() < plain.voxels.sum() / 4


def _floor_tilt(sample) -> float:
    """Degrees between "up" and the normal of the plane fitted to the sample's floor points."""
    floor = sample.points[sample.on_floor].astype(np.float64)
    normal = np.linalg.svd(floor - floor.mean(axis=0), full_matrices=False)[2][-1]
    return math.degrees(math.acos(abs(normal[2])))


def test_up_error_tilts_the_floor_rim():
    wide_rim = {"probability": 1.0, "severity": (5.0, 5.0)}
    tilted = _spec(rim=wide_rim, up_error={"probability": 1.0, "severity": (5.0, 5.0)})
    for index in range(SPLIT_SIZES["train"]):
        assert _floor_tilt(generate_sample(_spec(rim=wide_rim), "train", index)) < 3
        assert _floor_tilt(generate_sample(tilted, "train", index)) > 15


def test_the_test_split_stays_clean():
    spec = _spec(**{name: {"probability": 1.0} for name in ORDER})
    for randomized, plain in _pairs(spec, "test"):
        assert np.array_equal(randomized.points, plain.points)
        assert np.array_equal(randomized.voxels, plain.voxels)


def test_randomization_is_deterministic_and_independent_of_workers():
    spec = _spec(occlusion={"probability": 0.5}, noise={"probability": 0.5},
                 neighbour_fragment={"probability": 0.5})
    one, two = generate(spec, workers=1), generate(spec, workers=2)
    for split in spec.splits:
        assert np.array_equal(one[split].voxels, two[split].voxels)
    alone = generate_sample(spec, "train", 4)
    assert np.array_equal(alone.voxels, one["train"].voxels[4])


def test_the_noise_models_are_drawn_per_sample():
    spec = DatasetSpec(seed=2, splits=SPLIT_SIZES,
                       randomize=RandomizeSpec(noise_models=("lateral",)))
    changed = [not np.array_equal(randomized.points, plain.points)
               for randomized, plain in _pairs(spec)]
    assert all(changed)


@pytest.mark.parametrize(("randomize", "message"), [
    ({"families": {"fog": {"probability": 0.5}}}, "unknown randomize family 'fog'"),
    ({"families": {"rim": {"probability": 1.5}}}, "rim.probability must be in [0, 1]"),
    ({"families": {"rim": {"probability": -0.1}}}, "rim.probability must be in [0, 1]"),
    ({"families": {"rim": {"severity": [0, 6]}}}, "rim.severity must be a range in [1, 5]"),
    ({"splits": ["train", "holdout"]}, "unknown split 'holdout' in randomize.splits"),
    ({"noise_models": ["sonar"]}, "randomize.noise_models must be a list of"),
])
def test_bad_randomize_configs_are_one_line_errors(randomize, message):
    with pytest.raises(InputError) as error:
        DatasetSpec.from_config({"randomize": randomize})
    assert message in str(error.value) and "\n" not in str(error.value)


def test_randomizing_several_views_is_refused():
    with pytest.raises(InputError, match="randomize needs one-view shapes"):
        DatasetSpec(views=(2, 3), randomize=RandomizeSpec(families={"rim": {"probability": 1}}))


def test_the_randomized_streams_are_not_the_benchmarks():
    for index in range(5):
        benchmark = {tuple(stream(0, name, index).random(4)) for name in FAMILIES}
        for split_index in range(len(SPLITS)):
            ours = {tuple(rng.random(4)) for rng in streams(0, split_index, index).values()}
            assert len(ours) == len(ORDER) + 1 and not ours & benchmark
