"""Exceptions that carry a one-line message meant for the user."""

from __future__ import annotations


class PendresError(Exception):
    """Base class: the message is one line that the CLI prints as it is."""


class Missing(str):
    """Stands for a value that is not a value: a missing or unknown key."""

    def __str__(self):
        return str.__str__(self)


MISSING = Missing("nothing (the key is missing)")
UNKNOWN = Missing("an unknown key")
MISSING_SECTION = Missing("nothing (the section is missing)")


class SceneError(PendresError, ValueError):
    """A scene key holds a value that is not allowed.

    The message names the key, the value and what was expected.
    """

    def __init__(self, key: str, value, expected: str, hint: str = ""):
        self.key, self.value, self.expected = key, value, expected
        shown = value if isinstance(value, Missing) else repr(value)
        text = f"{key}: got {shown}, expected {expected}"
        if hint:
            text += f" ({hint})"
        super().__init__(text)


class OutsideValidityError(PendresError, ValueError):
    """The scene lies outside the validity of an asymptotic model."""
