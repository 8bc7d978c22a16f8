"""Exceptions that carry a one-line message meant for the user."""

from __future__ import annotations

from .limits import MAX_ECHO_CHARS


def shorten(text: str) -> str:
    """``text`` cut to ``limits.MAX_ECHO_CHARS`` (a user's value echoed in a message)."""
    if len(text) <= MAX_ECHO_CHARS:
        return text
    return text[: MAX_ECHO_CHARS - 25] + f"... ({len(text)} characters)"


def _bounded_repr(value) -> str:
    """repr of a value, without walking more than a few levels and items of a collection."""
    if isinstance(value, (list, tuple, dict, set)):
        import reprlib
        r = reprlib.Repr()
        r.maxlevel, r.maxlist, r.maxtuple, r.maxdict, r.maxset = 3, 8, 8, 8, 8
        r.maxstring = r.maxother = 200
        return r.repr(value)
    return repr(value)


class PendresError(Exception):
    """Base class: the message is one line that the CLI prints as it is."""


class Missing(str):
    """Stands for a value that is not a value: a missing or unknown key."""

    def __str__(self):
        return str.__str__(self)


MISSING = Missing("nothing (the key is missing)")
UNKNOWN = Missing("an unknown key")
MISSING_SECTION = Missing("nothing (the section is missing)")
BROKEN_YAML = Missing("broken YAML")


class SceneError(PendresError, ValueError):
    """A scene key holds a value that is not allowed.

    The message names the key, the value and what was expected.
    """

    def __init__(self, key: str, value, expected: str, hint: str = ""):
        self.key, self.value, self.expected = key, value, expected
        shown = value if isinstance(value, Missing) else shorten(_bounded_repr(value))
        key = shorten(str(key))    # a key can be the user's text too (--set KEY=...)
        text = f"{key}: got {shown}, expected {expected}"
        if hint:
            text += f" ({hint})"
        super().__init__(text)


class OutsideValidityError(PendresError, ValueError):
    """The scene lies outside the validity of an asymptotic model."""
