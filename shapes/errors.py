"""The one error type for bad input or configuration, the registry lookup that raises it, and the
entry points' one-line report of a configuration that Hydra cannot compose."""

import os
import sys


class InputError(ValueError):
    """Bad input or configuration; its message is one line that names the problem."""


def lookup(registry, name, what: str):
    """`registry[name]`, or an InputError naming the unknown `what` and the known names."""
    try:
        return registry[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown {what} {name!r} (known: {', '.join(registry)})") from None


def run_entry_point(main) -> None:
    """Call a `hydra.main` function; a configuration Hydra or OmegaConf refuses (an unknown key or
    group option, a malformed override, an interpolation that does not resolve) stops it with one
    line, `error: ...`, and exit status 1, where Hydra prints 5-20. HYDRA_FULL_ERROR=1 still gives
    the whole trace."""
    if os.environ.get("HYDRA_FULL_ERROR") == "1":
        main()
        return
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    os.environ["HYDRA_FULL_ERROR"] = "1"  # Hydra raises the error instead of printing it
    try:
        main()
    except (HydraException, OmegaConfBaseException) as error:
        sys.exit(f"error: {config_error_line(error)}")


def config_error_line(error: Exception) -> str:
    """Hydra's message (and that of the OmegaConf error behind it) as one line: the list of
    available options joined with commas, the key named where the message does not name it,
    the config search path and OmegaConf's other details left out."""
    text = str(error).split("Config search path:")[0]
    cause = error.__cause__
    if cause is not None and type(cause).__module__.startswith("omegaconf"):
        text += "\n" + str(cause)
    parts: list[str] = []
    key = None
    for line in text.splitlines():
        if line.strip().startswith("full_key:"):
            key = line.split(":", 1)[1].strip()
        elif line.startswith("\t") and parts:
            parts[-1] += (" " if parts[-1].endswith(":") else ", ") + line.strip()
        elif line.strip() and not line.startswith((" ", "\t")):
            parts.append(line.strip().rstrip("."))
    message = "; ".join(parts)
    return message if not key or f"'{key}'" in message else f"{message} (at {key})"
