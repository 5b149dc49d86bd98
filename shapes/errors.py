"""The one error type for bad input or configuration, and the registry lookup that raises it."""


class InputError(ValueError):
    """Bad input or configuration; its message is one line that names the problem."""


def lookup(registry, name, what: str):
    """`registry[name]`, or an InputError naming the unknown `what` and the known names."""
    try:
        return registry[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown {what} {name!r} (known: {', '.join(registry)})") from None
