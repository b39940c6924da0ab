"""Record layouts: one field tuple per record, from which its row's index constants, its dataclass and its wire
order follow (pure Python: no numpy, no rclpy, no numba).

A record is a row of float64 (what the kernels write, one slot per field, index constant = position in the tuple)
and a dataclass of the same fields (what a caller reads). The dataclass spells the fields out for type checkers;
``fields_are`` refuses, at import, one whose fields differ from the tuple's.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


def fields_are(names: tuple[str, ...]) -> Callable[[type[T]], type[T]]:
    """A class decorator (over ``@dataclass``) that raises TypeError unless the dataclass's fields are ``names``, in
    that order."""

    def check(cls: type[T]) -> type[T]:
        found = field_names(cls)
        if found != names:
            raise TypeError(f"{cls.__name__}'s fields {found} differ from its layout {names}")
        return cls

    return check


def field_names(cls: Any) -> tuple[str, ...]:
    """The field names of a dataclass, in order."""
    return tuple(f.name for f in dataclasses.fields(cls))
