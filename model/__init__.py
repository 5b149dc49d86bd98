"""Classifiers of voxel grids and point sets and their registry,
`build_model({"name": ..., **params})`; `point_count` says which input a model reads."""

import inspect
from collections.abc import Mapping

from flax import nnx

from model.conv import implementation
from model.nets import MultiViewNet, PointNet, ResNet3D, ThesisNet, VoxNet
from shapes import InputError

MODELS: dict[str, type[nnx.Module]] = {
    "thesis": ThesisNet,
    "voxnet": VoxNet,
    "resnet": ResNet3D,
    "multiview": MultiViewNet,
    "pointnet": PointNet,
}


def model_class(config: Mapping) -> type[nnx.Module]:
    """The class of the model config["name"] names."""
    name = config.get("name")
    if name not in MODELS:
        raise InputError(f"unknown model {name!r} (known: {', '.join(MODELS)})")
    return MODELS[name]


def point_count(config: Mapping) -> int | None:
    """The points per shape of a model that reads point sets (its config's `points`, else the
    class's default); None for a model of occupancy grids."""
    model = model_class(config)
    if model.inputs != "points":
        return None
    count = config.get("points", inspect.signature(model.__init__).parameters["points"].default)
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InputError(f"model {config['name']}: points={count!r} must be an integer >= 1")
    return count


def build_model(config: Mapping, *, grid: int, num_classes: int, rngs: nnx.Rngs,
                conv: str = "auto") -> nnx.Module:
    """The model named by config["name"], with the rest of `config` as its hyper-parameters."""
    model = model_class(config)
    point_count(config)  # a bad number of points is named before anything is built
    config = dict(config)
    name = config.pop("name")
    try:
        return model(grid=grid, num_classes=num_classes, ops=implementation(conv), rngs=rngs,
                     **config)
    except (TypeError, ValueError) as error:
        raise InputError(f"model {name}: {error}") from None
