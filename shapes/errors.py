"""The one error type for bad input or configuration."""


class InputError(ValueError):
    """Bad input or configuration; its message is one line that names the problem."""
