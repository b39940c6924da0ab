"""Message definitions: find .msg files, build rosbag2's ``ros2msg`` schema text, parse it back.

The schema text follows rosbag2's ``LocalMessageDefinitionSource`` (Jazzy): the root ``.msg``
text, then for each non-primitive dependency, depth-first, each once, in the lexicographic order
of ``std::set``, a newline, a line of 80 ``=``, ``MSG: <type as written>`` and that type's text.
Dependencies are found with the very regex rosbag2 uses, so corner cases match it too.
"""

from __future__ import annotations

import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from .errors import MessageDefinitionError

SEPARATOR = "=" * 80

# rosbag2's MSG_FIELD_TYPE_REGEX; Python's '^' without MULTILINE matches only at the start,
# exactly like std::regex's default ECMAScript grammar.
_DEP_RE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")

PRIMITIVE_TYPES = frozenset(
    {
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
        "int32", "uint32", "int64", "uint64", "string", "wstring",
    }
)

_NAME_RE = re.compile(r"^[a-zA-Z][a-zA-Z0-9_]*$")
_TYPE_RE = re.compile(
    r"^(?P<base>[a-zA-Z][a-zA-Z0-9_/]*)(?:<=(?P<strbound>\d+))?"
    r"(?:\[(?P<bounded><=)?(?P<size>\d*)\])?$"
)


@dataclass(frozen=True)
class Field:
    """One field of a message: ``base`` is a primitive or a full ``pkg/msg/Type`` name.

    ``array_size`` is None for a scalar, the length for ``T[N]``, and for sequences
    (``T[]`` or ``T[<=N]``) ``is_sequence`` is True and ``array_size`` holds the bound (0 = none).
    """

    name: str
    base: str
    array_size: int | None = None
    is_sequence: bool = False
    string_bound: int = 0

    @property
    def is_primitive(self) -> bool:
        """True when the element type is a primitive (not a nested message)."""
        return self.base in PRIMITIVE_TYPES


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """Split ``pkg/Type`` or ``pkg/msg/Type`` into (package, namespace, type)."""
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise MessageDefinitionError(f"invalid message type name: {type_name!r}")


def full_type_name(type_name: str, package_context: str = "") -> str:
    """Normalise a field type (``Time``, ``pkg/Time``, ``pkg/msg/Time``) to ``pkg/msg/Type``."""
    if type_name in PRIMITIVE_TYPES:
        return type_name
    if "/" not in type_name:
        if not package_context:
            raise MessageDefinitionError(f"type {type_name!r} needs a package")
        return f"{package_context}/msg/{type_name}"
    pkg, ns, name = split_type_name(type_name)
    return f"{pkg}/{ns}/{name}"


def default_search_prefixes(extra_paths: Iterable[str | os.PathLike[str]] = ()) -> list[Path]:
    """Search roots, in priority order: explicit paths, AMENT_PREFIX_PATH, then sys.prefix."""
    roots = [Path(p) for p in extra_paths]
    roots += [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    roots.append(Path(sys.prefix))
    return roots


def find_msg_file(
    type_name: str, extra_paths: Iterable[str | os.PathLike[str]] = ()
) -> Path:
    """Locate the ``.msg`` file of ``type_name``.

    Each root may be an install prefix (``share/<pkg>/<ns>/<T>.msg``), a source tree holding
    packages (``<pkg>/<ns>/<T>.msg``) or a package directory itself (``<ns>/<T>.msg`` when the
    directory is named after the package).
    """
    pkg, ns, name = split_type_name(type_name)
    for root in default_search_prefixes(extra_paths):
        candidates = [root / "share" / pkg / ns / f"{name}.msg", root / pkg / ns / f"{name}.msg"]
        if root.name == pkg:
            candidates.append(root / ns / f"{name}.msg")
        for candidate in candidates:
            if candidate.is_file():
                return candidate
    raise MessageDefinitionError(f"no .msg definition found for {type_name}")


def parse_dependencies(text: str, package_context: str) -> list[str]:
    """Dependencies of a .msg text as rosbag2 finds them (sorted, as written, no primitives)."""
    deps: set[str] = set()
    for match in _DEP_RE.finditer(text):
        typ = match.group(1)
        if typ in PRIMITIVE_TYPES:
            continue
        deps.add(typ if "/" in typ else f"{package_context}/{typ}")
    return sorted(deps)


def message_definition(
    type_name: str, extra_paths: Sequence[str | os.PathLike[str]] = (), max_depth: int = 50
) -> str:
    """Build the complete ``ros2msg`` definition of ``type_name`` the way rosbag2 stores it."""
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise MessageDefinitionError(f"max recursion depth resolving {type_name}")
        text = find_msg_file(name, extra_paths).read_text(encoding="utf-8")
        result = text
        for dep in parse_dependencies(text, split_type_name(name)[0]):
            # rosbag2 keys 'seen' on the name as written, so pkg/T and pkg/msg/T both appear
            if dep not in seen:
                seen.add(dep)
                result += f"\n{SEPARATOR}\nMSG: {dep}\n" + append(dep, depth - 1)
        return result

    return append(type_name, max_depth)


def split_definition(type_name: str, schema_text: str) -> dict[str, str]:
    """Split a ``ros2msg`` schema into ``{pkg/msg/Type: .msg text}`` (root first)."""
    sections = re.split(rf"(?:^|\n){SEPARATOR}\n", schema_text)
    out = {full_type_name(type_name): sections[0]}
    for section in sections[1:]:
        header, _, body = section.partition("\n")
        if not header.startswith("MSG: "):
            raise MessageDefinitionError(f"bad section header in definition: {header!r}")
        out[full_type_name(header[5:].strip())] = body
    return out


def _strip_comment(line: str) -> str:
    # A '#' inside a string constant or default is data, not a comment.
    head = line.split("#", 1)[0]
    if "=" in head or re.match(r"^\s*(string|wstring)\S*\s+\S+\s+['\"]", line):
        return line.strip()
    return head.strip()


def parse_msg(text: str, package_context: str) -> list[Field]:
    """Parse the fields of one .msg text (constants are skipped; defaults are ignored)."""
    fields: list[Field] = []
    for raw in text.splitlines():
        line = _strip_comment(raw)
        if not line:
            continue
        parts = line.split(None, 2)
        if len(parts) < 2:
            raise MessageDefinitionError(f"cannot parse .msg line: {raw!r}")
        typ, rest = parts[0], line[len(parts[0]):].strip()
        name = re.split(r"[\s=]", rest, maxsplit=1)[0]
        if re.match(r"^[a-zA-Z][a-zA-Z0-9_]*\s*=", rest):
            continue  # constant
        m = _TYPE_RE.match(typ)
        if not m or not _NAME_RE.match(name):
            raise MessageDefinitionError(f"cannot parse .msg line: {raw!r}")
        size = m.group("size")
        is_seq = m.group("size") is not None and (size == "" or bool(m.group("bounded")))
        array_size: int | None = None
        if size is not None:
            array_size = int(size) if size else 0
        fields.append(
            Field(
                name=name,
                base=full_type_name(m.group("base"), package_context),
                array_size=array_size,
                is_sequence=is_seq,
                string_bound=int(m.group("strbound") or 0),
            )
        )
    return fields


def parse_definition(type_name: str, schema_text: str) -> dict[str, list[Field]]:
    """Parse a full ``ros2msg`` schema into ``{pkg/msg/Type: fields}`` for every type in it."""
    out: dict[str, list[Field]] = {}
    for name, text in split_definition(type_name, schema_text).items():
        out[name] = parse_msg(text, split_type_name(name)[0])
    return out
