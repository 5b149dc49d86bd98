"""The label-keeping symmetries of a classifier's inputs: quarter turns about "up", mirror images.

A view's class does not change when the view is turned about the support plane's normal (z) or
mirrored, so training draws one of these eight symmetries at random for each input
(`model.training.augment`) and inference can average the net over all eight
(`model.inference.Classifier(symmetric=True)`). Inputs are batches of occupancy grids
(N x s x s x s, axes x, y, z) or of point sets (N x n x 3); a point set is turned and mirrored as
np.rot90 and a flip of the first axis move a grid.
"""

import numpy as np

TURNS = 4
COUNT = 2 * TURNS  # the symmetries of the square, about up


def _is_point_sets(inputs: np.ndarray) -> bool:
    return inputs.ndim == 3


def turn(inputs: np.ndarray, turns: np.ndarray) -> np.ndarray:
    """Each input turned by its number of quarter turns about z (`turns`, one per input)."""
    if not _is_point_sets(inputs):
        return np.stack([np.rot90(v, k, axes=(0, 1)) for v, k in zip(inputs, turns, strict=True)])
    cos, sin = np.array([1, 0, -1, 0])[turns], np.array([0, 1, 0, -1])[turns]
    x, y = inputs[..., 0], inputs[..., 1]
    return np.stack([cos[:, None] * x - sin[:, None] * y, sin[:, None] * x + cos[:, None] * y,
                     inputs[..., 2]], axis=-1).astype(inputs.dtype)


def mirror(inputs: np.ndarray, mirrored: np.ndarray) -> np.ndarray:
    """The inputs for which `mirrored` is True mirrored in x, the others as they are."""
    if _is_point_sets(inputs):
        return np.where(mirrored[:, None, None], inputs * np.array([-1, 1, 1], inputs.dtype),
                        inputs)
    return np.where(mirrored[:, None, None, None], inputs[:, ::-1], inputs)


def all_symmetries(inputs: np.ndarray) -> np.ndarray:
    """The eight symmetric copies of every input (COUNT x N x ...), the identity first."""
    count = len(inputs)
    copies = []
    for turns in range(TURNS):
        turned = turn(inputs, np.full(count, turns))
        copies += [turned, mirror(turned, np.ones(count, bool))]
    return np.ascontiguousarray(np.stack(copies))
