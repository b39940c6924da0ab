"""Exceptions of the bag layer: one base class, one subclass per kind of bad input."""

from __future__ import annotations


class BagError(Exception):
    """Base class of every bag error; its message is one line meant for the user."""


class BagNotFoundError(BagError):
    """The given path does not exist."""


class NotABagError(BagError):
    """The path exists but is not a rosbag2 MCAP bag (foreign file, empty directory...)."""


class EmptyBagError(BagError):
    """The file is empty (zero bytes)."""


class BagExistsError(BagError):
    """The writer refuses to overwrite an existing, non-empty bag directory."""


class MessageDefinitionError(BagError):
    """A message definition could not be found or parsed."""


class BagDiskFullError(BagError):
    """The bag's filesystem is full: the message names the path and the space left; complete chunks are kept."""


def read_error_line(program: str, path: object, exc: BagError | OSError) -> str:
    """The one line a command prints when it cannot read the bag at ``path``."""
    if isinstance(exc, BagError):
        return f"{program}: error: {exc}"
    return f"{program}: error: cannot read {path}: {exc.strerror}"
