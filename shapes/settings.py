"""Settings dataclasses built from config mappings, with one-line errors naming what is wrong."""

import dataclasses
from collections.abc import Mapping

import numpy as np

from shapes import InputError


def build(kind, values, group: str, base=None):
    """`kind(**values)` for a dataclass of settings (`values` a plain or OmegaConf mapping, None
    for the defaults), or `base` with `values` replaced: a key `kind` has not, or a value its own
    checks refuse, is an InputError naming `group.key`; lists become tuples for its tuple fields,
    and a mapping given for a field that is itself settings (a tabletop's `scanner`) changes
    those of its default (`group.key.name` in errors)."""
    values = {} if values is None else plain(values)
    if not isinstance(values, Mapping):
        raise InputError(f"{group} must be a mapping, got {values!r}")
    known = {f.name: f for f in dataclasses.fields(kind)}
    for key in values:
        if key not in known:
            raise InputError(f"unknown key {group}.{key} (known: {', '.join(known)})")
    tuples = {n for n, f in known.items() if str(f.type).startswith("tuple")}
    values = dict(values)
    for key, value in values.items():
        default = (getattr(base, key) if base is not None
                   else None if known[key].default_factory is dataclasses.MISSING
                   else known[key].default_factory())
        if dataclasses.is_dataclass(default):
            values[key] = build(type(default), value, f"{group}.{key}", default)
    try:
        chosen = {k: tuple(v) if k in tuples and isinstance(v, list) else v
                  for k, v in values.items()}
        return dataclasses.replace(base, **chosen) if base is not None else kind(**chosen)
    except InputError as error:  # the kind's own message may name its group already
        message = str(error)
        parent, _, last = group.rpartition(".")
        if message.startswith(f"{last}."):  # a nested group's own name: `scanner.dropout`
            message = message if not parent else f"{parent}.{message}"
        raise InputError(message if message.startswith(f"{group}.") else f"{group}.{message}"
                         ) from None


def plain(config):
    """Plain dicts, lists and scalars from OmegaConf containers, tuples and NumPy scalars."""
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(config, DictConfig | ListConfig):
            config = OmegaConf.to_container(config, resolve=True)
    except ImportError:
        pass
    if isinstance(config, Mapping):
        return {k: plain(v) for k, v in config.items()}
    if isinstance(config, list | tuple):
        return [plain(v) for v in config]
    if isinstance(config, np.generic):
        return config.item()
    return config
