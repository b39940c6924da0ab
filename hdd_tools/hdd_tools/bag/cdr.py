"""Vectorised little-endian CDR decoding of many messages of one type into numpy columns.

The decoder is built from the parsed ``ros2msg`` definition. All messages are concatenated in
one byte buffer and each field is read for every message at once: a per-message cursor array
follows the CDR rules (4-byte encapsulation header, each primitive aligned to its size relative
to the end of that header, strings as uint32 length incl. NUL + bytes, sequences as a uint32
count then the elements, aligned only when there is at least one). When every message has the
same length and the cursor is the same for all of them (the usual case: a fixed controller type
and weight count per run) fields are column slices of a 2-D view, which is what makes it fast.

Supported: numeric/bool primitives, strings, nested messages, fixed arrays and sequences of
numeric primitives and of strings (tuples of str). Arrays of messages raise :class:`CdrError`.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .errors import BagError
from .msgdefs import Field

Columns = dict[str, np.ndarray]

_DTYPES = {
    "bool": "u1", "byte": "u1", "char": "u1", "int8": "i1", "uint8": "u1", "int16": "<i2",
    "uint16": "<u2", "int32": "<i4", "uint32": "<u4", "int64": "<i8", "uint64": "<u8",
    "float32": "<f4", "float64": "<f8",
}


class CdrError(BagError):
    """Payloads that cannot be decoded with the given definition."""


class _Buffer:
    """Concatenated payloads; ``base[i]`` is where message i's CDR body starts."""

    def __init__(self, payloads: Sequence[bytes]) -> None:
        self.n = len(payloads)
        lengths = np.fromiter((len(p) for p in payloads), dtype=np.int64, count=self.n)
        self.buf = np.frombuffer(b"".join(payloads), dtype=np.uint8)
        starts = np.zeros(self.n, dtype=np.int64)
        np.cumsum(lengths[:-1], out=starts[1:])
        self.base = starts + 4
        self.end = starts + lengths
        self.uniform = self.n > 0 and bool(np.all(lengths == lengths[0]))
        self.matrix = self.buf.reshape(self.n, -1) if self.uniform else None
        if self.n and (np.any(lengths < 4) or np.any(self.buf[starts + 1] != 1)):
            raise CdrError("not little-endian CDR (encapsulation header is not 00 01)")

    def read(self, cur: np.ndarray | int, size: int, count: int, dtype: str) -> np.ndarray:
        """Read ``count`` items of ``dtype`` at each message's cursor: shape (n, count)."""
        nbytes = size * count
        if self.n == 0:
            return np.zeros((0, count), dtype=dtype)
        if np.any(self.base + cur + nbytes > self.end):
            raise CdrError("message shorter than its definition")
        scalar = np.ndim(cur) == 0 or bool(np.all(cur == np.ravel(cur)[0]))
        if self.matrix is not None and scalar:
            c = 4 + int(np.ravel(cur)[0])
            block = np.ascontiguousarray(self.matrix[:, c : c + nbytes])
        else:
            idx = (self.base + cur)[:, None] + np.arange(nbytes)
            block = self.buf[idx]
        return block.view(dtype).reshape(self.n, count)


def _align(cur: np.ndarray | int, size: int) -> np.ndarray | int:
    return (cur + (size - 1)) // size * size


def _decode_struct(
    buf: _Buffer,
    type_name: str,
    defs: dict[str, list[Field]],
    cur: np.ndarray | int,
    prefix: str,
    out: Columns,
) -> np.ndarray | int:
    for field in defs[type_name]:
        key = prefix + field.name
        if not field.is_primitive:
            if field.array_size is not None:
                raise CdrError(f"{key}: arrays of messages are not supported")
            if field.base not in defs:
                raise CdrError(f"{key}: no definition of {field.base}")
            cur = _decode_struct(buf, field.base, defs, cur, key + ".", out)
        elif field.base in ("string", "wstring"):
            if field.array_size is not None:  # string[N] / string[]: rare (fault events), read message by message
                out[key], cur = _string_arrays(buf, cur, field)
                continue
            cur = _align(cur, 4)
            length = buf.read(cur, 4, 1, "<u4")[:, 0].astype(np.int64)
            out[key] = _strings(buf, cur + 4, length)
            cur = cur + 4 + length
        else:
            dtype = _DTYPES[field.base]
            size = np.dtype(dtype).itemsize
            if field.is_sequence:
                cur = _align(cur, 4)
                counts = buf.read(cur, 4, 1, "<u4")[:, 0].astype(np.int64)
                cur = cur + 4
                cur = np.where(counts > 0, _align(cur, size), cur)
                out[key] = _sequence(buf, cur, counts, size, dtype, field.base)
                cur = cur + counts * size
            else:
                count = 1 if field.array_size is None else field.array_size
                cur = _align(cur, size)
                values = buf.read(cur, size, count, dtype)
                if field.base == "bool":
                    values = values != 0
                out[key] = values[:, 0] if field.array_size is None else values
                cur = cur + size * count
    return cur


def _string_arrays(buf: _Buffer, cur: np.ndarray | int, field: Field) -> tuple[np.ndarray, np.ndarray]:
    """A string[N] or string[] field: a 1-D object array of tuples of str, and the cursors after it."""
    cursors = np.array(np.broadcast_to(cur, (buf.n,)), dtype=np.int64)
    data, base, end = buf.buf, buf.base, buf.end
    values = np.empty(buf.n, dtype=object)
    for i in range(buf.n):
        c = int(cursors[i])

        def u32(at: int) -> int:
            if base[i] + at + 4 > end[i]:  # noqa: B023 - called within this iteration only
                raise CdrError("message shorter than its definition")
            return int(data[base[i] + at: base[i] + at + 4].view("<u4")[0])  # noqa: B023 - called within this iteration only

        if field.is_sequence:
            c = (c + 3) // 4 * 4
            count = u32(c)
            c += 4
        else:
            count = int(field.array_size)  # type: ignore[arg-type]
        items = []
        for _ in range(count):
            c = (c + 3) // 4 * 4
            length = u32(c)
            if base[i] + c + 4 + length > end[i]:
                raise CdrError("message shorter than its definition")
            items.append(_text(data[base[i] + c + 4: base[i] + c + 4 + length].tobytes()))
            c += 4 + length
        values[i] = tuple(items)
        cursors[i] = c
    return values, cursors


def _strings(buf: _Buffer, cur: np.ndarray | int, length: np.ndarray) -> np.ndarray:
    cur = np.broadcast_to(cur, (buf.n,))
    if buf.n and np.all(length == length[0]) and np.all(cur == cur[0]):
        raw = buf.read(cur[0], 1, int(length[0]), "u1")  # same span everywhere: decode uniques
        if not raw.shape[1] or bool(np.all(raw == raw[0])):
            return np.full(buf.n, _text(raw[0].tobytes()), dtype=object)
        keys = np.ascontiguousarray(raw).view(f"V{raw.shape[1]}").ravel()
        uniques, inverse = np.unique(keys, return_inverse=True)
        texts = np.array([_text(bytes(u)) for u in uniques], dtype=object)
        return texts[inverse.ravel()]
    data, base = buf.buf, buf.base
    return np.array(
        [_text(data[b + c : b + c + n].tobytes()) for b, c, n in zip(base, cur, length)],
        dtype=object,
    )


def _text(raw: bytes) -> str:
    return raw.rstrip(b"\x00").decode("utf-8", "replace")


def _sequence(
    buf: _Buffer, cur: np.ndarray, counts: np.ndarray, size: int, dtype: str, base: str
) -> np.ndarray:
    if buf.n == 0:
        return np.zeros((0, 0), dtype=dtype)
    if np.all(counts == counts[0]):
        values = buf.read(cur, size, int(counts[0]), dtype)
        return values != 0 if base == "bool" else values
    # ragged: pad to the longest with NaN so the result stays one 2-D float array
    width = int(counts.max())
    out = np.full((buf.n, width), np.nan)
    for i in np.flatnonzero(counts):
        start = buf.base[i] + cur[i]
        out[i, : counts[i]] = buf.buf[start : start + counts[i] * size].view(dtype)
    return out


def decode_columns(
    type_name: str, defs: dict[str, list[Field]], payloads: Sequence[bytes]
) -> Columns:
    """Decode ``payloads`` (CDR messages of ``type_name``) into ``{dotted.field: array}``.

    Scalars give 1-D arrays of length n, fixed arrays and sequences 2-D arrays (n, k)."""
    buf = _Buffer(payloads)
    out: Columns = {}
    _decode_struct(buf, type_name, defs, 0, "", out)
    return out
