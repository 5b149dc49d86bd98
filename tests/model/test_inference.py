"""model.inference.Classifier: a symmetric classifier reads every turn and mirror image alike."""

import numpy as np
import pytest
from scipy.special import softmax

from model.checkpoint import member_folders
from model.inference import Classifier
from model.openset import Rejector
from model.symmetry import all_symmetries
from shapes import InputError
from shapes.dataset import DatasetSpec, generate


@pytest.fixture(scope="module")
def views():
    """Test shapes of the shipped checkpoint's recipe, of every class."""
    plain = Classifier("default", rejector=None, symmetric=False)
    data = generate(DatasetSpec.from_config(plain.record["dataset"] | {"splits": {"test": 12}}))
    return plain, data["test"].voxels


def test_a_symmetric_classifier_gives_every_symmetric_copy_the_same_probabilities(views):
    plain, voxels = views
    symmetric = Classifier("default", rejector=None)
    for copy in all_symmetries(voxels)[1:]:
        assert np.allclose(symmetric.grids(copy), symmetric.grids(voxels), atol=1e-5)
    # the net alone is not invariant: the averaging is what makes the copies agree
    assert not np.allclose(plain.grids(all_symmetries(voxels)[1]), plain.grids(voxels),
                           atol=1e-3)


def test_symmetric_probabilities_are_the_softmax_of_the_copies_mean_logits(views):
    _, voxels = views
    net = member_folders("default")[0]  # one net: an ensemble then averages its members
    plain = Classifier(net, rejector=None, symmetric=False)
    logits = np.mean([plain.activations(copy)[0] for copy in all_symmetries(voxels)], axis=0)
    symmetric = Classifier(net, rejector=None)
    assert np.allclose(symmetric.activations(voxels)[0], logits, atol=1e-4)
    assert np.allclose(symmetric.grids(voxels), softmax(logits, axis=1), atol=1e-5)


def test_a_rejector_is_read_the_way_it_was_fitted():
    fitted_plain = Rejector("max_softmax", 0.5, 0.05)
    with pytest.raises(InputError, match="fitted without the symmetries"):
        Classifier("default", rejector=fitted_plain)
    assert Classifier("default", rejector=fitted_plain, symmetric=False).rejector is fitted_plain
    assert Rejector.from_record(Rejector("energy", 1.0, 0.05, symmetric=True).to_record()).symmetric
    with pytest.raises(InputError, match="symmetric must be true or false, got 'yes'"):
        Classifier("default", symmetric="yes")
