"""Classifiers of voxel grids and their registry, `build_model({"name": ..., **params})`."""

from collections.abc import Mapping

from flax import nnx

from model.conv import implementation
from model.nets import MultiViewNet, ResNet3D, ThesisNet, VoxNet
from shapes import InputError

MODELS: dict[str, type[nnx.Module]] = {
    "thesis": ThesisNet,
    "voxnet": VoxNet,
    "resnet": ResNet3D,
    "multiview": MultiViewNet,
}


def build_model(config: Mapping, *, grid: int, num_classes: int, rngs: nnx.Rngs,
                conv: str = "auto") -> nnx.Module:
    """The model named by config["name"], with the rest of `config` as its hyper-parameters."""
    config = dict(config)
    name = config.pop("name", None)
    if name not in MODELS:
        raise InputError(f"unknown model {name!r} (known: {', '.join(MODELS)})")
    try:
        return MODELS[name](grid=grid, num_classes=num_classes, ops=implementation(conv),
                            rngs=rngs, **config)
    except (TypeError, ValueError) as error:
        raise InputError(f"model {name}: {error}") from None
