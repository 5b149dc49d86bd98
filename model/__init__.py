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
    default = inspect.signature(model.__init__).parameters["points"].default
    count = config.get("points", default)
    check_hyperparameter(config["name"], "points", count, default)
    return count


def check_hyperparameter(name: str, key: str, value, default) -> None:
    """As its default is: a size (an int, or a tuple of ints) is an integer >= 1, a `dropout`
    rate a number in [0, 1), each item of a list where the default is a tuple."""
    listed = isinstance(default, tuple)
    if listed and not isinstance(value, list | tuple):
        raise InputError(f"model {name}: {key}={value!r} must be a list")
    kind = type(default[0] if listed and default else default)
    if key == "dropout":
        valid = [isinstance(v, int | float) and not isinstance(v, bool) and 0 <= v < 1
                 for v in (value if listed else [value])]
        rule = "numbers in [0, 1)" if listed else "a number in [0, 1)"
    elif kind is int:
        valid = [isinstance(v, int) and not isinstance(v, bool) and v >= 1
                 for v in (value if listed else [value])]
        rule = "integers >= 1" if listed else "an integer >= 1"
    else:
        return
    if not all(valid):
        raise InputError(f"model {name}: {key}={value!r} must be {rule}")


def build_model(config: Mapping, *, grid: int, num_classes: int, rngs: nnx.Rngs,
                conv: str = "auto") -> nnx.Module:
    """The model named by config["name"], with the rest of `config` as its hyper-parameters."""
    model = model_class(config)
    config = dict(config)
    name = config.pop("name")
    defaults = inspect.signature(model.__init__).parameters
    for key, value in config.items():
        if key in defaults:  # named before anything is built; an unknown key is the TypeError below
            check_hyperparameter(name, key, value, defaults[key].default)
    try:
        return model(grid=grid, num_classes=num_classes, ops=implementation(conv), rngs=rngs,
                     **config)
    except (TypeError, ValueError) as error:
        raise InputError(f"model {name}: {error}") from None
