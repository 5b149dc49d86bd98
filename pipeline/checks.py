"""Value checks for the pipeline's parameter dataclasses (their `__post_init__`).

Each check raises `InputError` with one line that names the parameter, the rule and the value
given ("voxel_size must be > 0, got 0"), so a wrong config value stops a run before its first
scene. Values come from Hydra, so a wrong type (`voxel_size=abc`) arrives here as a string.
"""

import math

from shapes import InputError


def number(name: str, value) -> None:
    """A finite int or float (not a bool: `true` is no length)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{name} must be a number, got {value!r}")


def positive(name: str, value) -> None:
    number(name, value)
    if not value > 0:
        raise InputError(f"{name} must be > 0, got {value}")


def non_negative(name: str, value) -> None:
    number(name, value)
    if not value >= 0:
        raise InputError(f"{name} must be >= 0, got {value}")


def fraction(name: str, value) -> None:
    number(name, value)
    if not 0 <= value <= 1:
        raise InputError(f"{name} must lie in [0, 1], got {value}")


def angle(name: str, value) -> None:
    """Degrees between two normals' lines, as the region growing and background tests take them."""
    number(name, value)
    if not 0 < value <= 90:
        raise InputError(f"{name} must lie in (0, 90] degrees, got {value}")


def count(name: str, value, least: int = 1) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f"{name} must be an integer, got {value!r}")
    if value < least:
        raise InputError(f"{name} must be >= {least}, got {value}")


def flag(name: str, value) -> None:
    if not isinstance(value, bool):
        raise InputError(f"{name} must be true or false, got {value!r}")


def choice(name: str, value, options) -> None:
    if not isinstance(value, str) or value not in options:
        raise InputError(f"{name} must be one of {', '.join(options)}, got {value!r}")


def ordered(low_name: str, low, high_name: str, high, strict: bool = False) -> None:
    """Two parameters in order, low <= high (strict: <); both already checked as numbers."""
    if not (low < high if strict else low <= high):
        raise InputError(f"{low_name} must be {'<' if strict else '<='} {high_name} ({high}), "
                         f"got {low}")
