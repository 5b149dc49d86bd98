"""Inference: class probabilities from a model, and a trained classifier ready for point clouds.

Training scores its validation and test splits with `predict`; the scene pipeline and the
evaluation use `Classifier`, which loads a checkpoint with the voxelizer settings it was trained
with. Nothing here depends on training code.
"""

import jax
import numpy as np
from flax import nnx

from shapes.dataset import DATA_PACKAGES
from shapes.dataset import versions as package_versions
from shapes.voxelize import VoxelSpec, voxelize

MODEL_PACKAGES = ("jax", "jaxlib", "flax", "optax", "orbax-checkpoint", *DATA_PACKAGES)


def versions() -> dict:
    """Versions of Python and of the packages a model's results depend on."""
    return package_versions(MODEL_PACKAGES)


@nnx.jit
def predict_step(model, voxels):
    return jax.nn.softmax(model(voxels))


def predict(model, voxels: np.ndarray, batch_size: int, sharding=None) -> np.ndarray:
    """Class probabilities (N x classes) in batches, the last one padded to a full batch."""
    model.eval()
    out = []
    for start in range(0, len(voxels), batch_size):
        batch = voxels[start:start + batch_size]
        padded = np.concatenate([batch, np.zeros((batch_size - len(batch), *batch.shape[1:]),
                                                 batch.dtype)])
        device_batch = jax.device_put(padded, sharding) if sharding else padded
        out.append(np.asarray(predict_step(model, device_batch))[:len(batch)])
    return np.concatenate(out)


class Classifier:
    """A trained model with the voxelizer settings it was trained with."""

    def __init__(self, checkpoint="default", batch_size: int = 32, temperature: float = 1.0):
        from model.checkpoint import load_classifier

        self.model, self.record = load_classifier(checkpoint)
        self.voxel = VoxelSpec(**self.record["dataset"]["voxel"])
        self.batch_size = batch_size
        self.temperature = temperature

    def __call__(self, clouds: list[np.ndarray]) -> np.ndarray:
        """Class probabilities of point clouds already in the "up" frame (N x classes)."""
        return self.grids(np.stack([voxelize(points, self.voxel) for points in clouds]))

    def grids(self, voxels: np.ndarray) -> np.ndarray:
        """Class probabilities of occupancy grids, softened by the temperature (softmax of the
        logits / T: 1 leaves them as trained, > 1 makes them less confident)."""
        probabilities = predict(self.model, voxels, self.batch_size)
        if self.temperature == 1.0:
            return probabilities
        scaled = np.log(np.maximum(probabilities, 1e-30)) / self.temperature
        scaled = np.exp(scaled - scaled.max(axis=1, keepdims=True))
        return scaled / scaled.sum(axis=1, keepdims=True)
