"""Error types.

``InputError`` is raised for bad user input; the message names the field, the value and what
is allowed, and the CLI prints it without a traceback (exit status 2).  ``NumericalError`` is
raised when a run breaks numerically (NaN, overlap beyond a bound, inverted element); the CLI
exits with status 3 after writing a diagnostic.
"""

from __future__ import annotations


class RutlabError(Exception):
    """Base class of all errors rutlab raises on purpose."""


class InputError(RutlabError, ValueError):
    """Bad user input: ``field`` is the name of the offending item, ``allowed`` what is allowed."""

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r} is not allowed: {allowed}")


class NumericalError(RutlabError, RuntimeError):
    """The integration broke down (NaN, blow-up, inverted element, unstable time step)."""


def require(condition: bool, field: str, value: object, allowed: str) -> None:
    """Raise :class:`InputError` for ``field`` unless ``condition`` holds."""
    if not condition:
        raise InputError(field, value, allowed)
