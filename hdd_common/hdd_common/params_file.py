"""Read and write ROS 2 parameter files the way rcl reads them (rcl_yaml_param_parser), without rclpy.

Every path of the project (the nodes' start-up check, the bringup, the in-process simulator, the tuner) reads
params files here, so a file means the same everywhere and the same as it means to rcl:

- A plain scalar is, in this order (rcl's ``get_value``): a bool (``true``/``yes``/``on``/``y`` ... in the case
  forms rcl lists), an int64 if C's ``strtol(value, 0)`` reads all of it (``3000``, ``0x10``, ``010`` = 8), a
  double if C's ``strtod`` reads all of it without a range error (``1e-8``, ``08``, ``inf``, ``.inf``), else a
  string. A quoted scalar, or one tagged ``!!str``, is a string. PyYAML's own (YAML 1.1) typing is not used:
  under it ``1e-8`` is a string. strtol/strtod are libc's own, called through ctypes, so the edge cases (overflow,
  hex floats) are rcl's.
- Node sections nest (``ns: {node: {ros__parameters: ...}}`` is ``ns/node``) and may be wildcards (``/**``,
  ``/*``, ``/**/node``); nested parameter maps flatten to dotted names; a list holds one type.
- What rcl refuses is refused here too (an empty value, aliases, a mixed list, a value before
  ``ros__parameters``), as one line ``file:line:col: problem``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import math
import re
from collections.abc import Iterable
from pathlib import Path

import yaml

ParamValue = bool | int | float | str | list

PARAMS_KEY = "ros__parameters"
# The graph's nodes that take parameters (fully qualified names): a section that applies to none of them is a
# misspelling (hdd_controler) and refused by the bringup and by the nodes alike (docs/parameters.md).
GRAPH_NODES = ("/hdd_plant", "/hdd_controller")
STR_TAG = "tag:yaml.org,2002:str"
# rcl's bool spellings (parse.c get_value), exactly: other cases (e.g. "tRue") are strings.
_TRUE = frozenset({"Y", "y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON"})
_FALSE = frozenset({"N", "n", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF"})
_YAML_SPECIAL_FLOATS = frozenset({".nan", ".NaN", ".NAN", ".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF",
                                  "-.inf", "-.Inf", "-.INF"})
_LIBC = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
_LIBC.strtol.restype, _LIBC.strtol.argtypes = ctypes.c_long, (ctypes.c_char_p, ctypes.POINTER(ctypes.c_char_p),
                                                              ctypes.c_int)
_LIBC.strtod.restype, _LIBC.strtod.argtypes = ctypes.c_double, (ctypes.c_char_p, ctypes.POINTER(ctypes.c_char_p))


class ParamsFileError(ValueError):
    """A params file that cannot be used; the message is one line naming the file, the place and the problem."""


def _c_parse(func, text: str, *extra: int) -> tuple[bool, float | int]:
    """(read whole string without errno, value) for libc strtol/strtod, as rcl's get_value tests them."""
    raw = text.encode("utf-8")
    if not raw or b"\0" in raw:
        return False, 0
    buf = ctypes.create_string_buffer(raw)
    end = ctypes.c_char_p()
    ctypes.set_errno(0)
    value = func(buf, ctypes.byref(end), *extra)
    errno = ctypes.get_errno()
    consumed = ctypes.cast(end, ctypes.c_void_p).value - ctypes.addressof(buf)  # type: ignore[operator]
    return errno == 0 and consumed == len(raw), value


def plain_scalar(text: str) -> bool | int | float | str:
    """The value rcl gives an unquoted, untagged scalar (bool, int64, double or string)."""
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    whole, ival = _c_parse(_LIBC.strtol, text, 0)
    if whole:
        return int(ival)
    if text in _YAML_SPECIAL_FLOATS:  # rcl reads these itself, strtod does not know the leading dot
        value = math.nan if "nan" in text.lower() else math.inf
        return -value if text.startswith("-") else value
    whole, dval = _c_parse(_LIBC.strtod, text)
    if whole:
        return float(dval)
    return text


def _at(where: str, mark: yaml.Mark | None) -> str:
    return f"{where}:{mark.line + 1}:{mark.column + 1}" if mark is not None else where


def _scalar(event: yaml.ScalarEvent, where: str) -> bool | int | float | str:
    if event.style in ("'", '"') or event.tag == STR_TAG:
        return event.value
    if event.value == "":
        raise ParamsFileError(f"{_at(where, event.start_mark)}: no value (an empty value is refused by rcl; "
                              "write '' for an empty string)")
    return plain_scalar(event.value)


class _Events:
    """PyYAML's event stream (no typing of its own) with rcl's structural refusals, each with line and column."""

    def __init__(self, text: str, where: str) -> None:
        self.where = where
        try:
            self.events = list(yaml.parse(text, Loader=yaml.SafeLoader))
        except yaml.MarkedYAMLError as exc:
            problem = " ".join(str(exc.problem or exc.context or "syntax error").split())
            raise ParamsFileError(f"{_at(where, exc.problem_mark or exc.context_mark)}: malformed YAML: "
                                  f"{problem}") from None
        except yaml.YAMLError as exc:
            raise ParamsFileError(f"{where}: malformed YAML: {' '.join(str(exc).split())}") from None
        self.i = 0

    def next(self) -> yaml.Event:
        event = self.events[self.i]
        self.i += 1
        if isinstance(event, yaml.AliasEvent):
            raise ParamsFileError(f"{_at(self.where, event.start_mark)}: YAML aliases are not supported (rcl "
                                  "refuses them)")
        return event

    def fail(self, event: yaml.Event, problem: str) -> ParamsFileError:
        return ParamsFileError(f"{_at(self.where, event.start_mark)}: {problem}")


def _type_name(value: object) -> str:
    return {bool: "bool", int: "integer", float: "double", str: "string"}[type(value)]


def _read_list(ev: _Events) -> list:
    values: list = []
    while True:
        event = ev.next()
        if isinstance(event, yaml.SequenceEndEvent):
            return values
        if not isinstance(event, yaml.ScalarEvent):
            raise ev.fail(event, "a parameter list holds scalars only")
        value = _scalar(event, ev.where)
        if values and type(value) is not type(values[0]):
            raise ev.fail(event, f"a list holds one type: {_type_name(value)} {event.value!r} in a list of "
                                 f"{_type_name(values[0])}")
        values.append(value)


def _read_params(ev: _Events, prefix: str, out: dict[str, ParamValue]) -> None:
    """Inside a ros__parameters mapping (its start already read): flatten to dotted names."""
    while True:
        event = ev.next()
        if isinstance(event, yaml.MappingEndEvent):
            return
        if not isinstance(event, yaml.ScalarEvent) or event.value == "":
            raise ev.fail(event, "a parameter name must be a non-empty scalar")
        name = f"{prefix}.{event.value}" if prefix else event.value
        value = ev.next()
        if isinstance(value, yaml.MappingStartEvent):
            _read_params(ev, name, out)
        elif isinstance(value, yaml.SequenceStartEvent):
            out[name] = _read_list(ev)
        elif isinstance(value, yaml.ScalarEvent):
            out[name] = _scalar(value, ev.where)  # a repeated name: the last one wins, as in rcl
        else:
            raise ev.fail(value, f"unexpected YAML for parameter {name!r}")


def _read_nodes(ev: _Events, namespace: list[str], out: dict[str, dict[str, ParamValue]]) -> bool:
    """Inside a node-name level mapping (its start already read); whether it held a ros__parameters map."""
    found = False
    while True:
        event = ev.next()
        if isinstance(event, yaml.MappingEndEvent):
            return found
        if not isinstance(event, yaml.ScalarEvent) or event.value == "":
            raise ev.fail(event, "a node name must be a non-empty scalar")
        body = ev.next()
        if event.value.startswith(PARAMS_KEY):  # rcl compares the prefix only
            if not namespace:
                raise ev.fail(event, f"no node name before {PARAMS_KEY}")
            if not isinstance(body, yaml.MappingStartEvent):
                raise ev.fail(body, f"'{'/'.join(namespace)}.{PARAMS_KEY}' must be a mapping")
            _read_params(ev, "", out.setdefault("/".join(namespace), {}))
            found = True
        elif isinstance(body, yaml.MappingStartEvent):
            # rcl silently reads a section without ros__parameters as nothing: refused, it is a mistake.
            if not _read_nodes(ev, [*namespace, event.value], out):
                raise ev.fail(event, f"node section {'/'.join([*namespace, event.value])!r} has no "
                                     f"'{PARAMS_KEY}' mapping")
            found = True
        else:
            raise ev.fail(body, f"node section {'/'.join([*namespace, event.value])!r} has no "
                                f"'{PARAMS_KEY}' mapping")


def parse_params_text(text: str, where: str = "<string>") -> dict[str, dict[str, ParamValue]]:
    """Params YAML text -> {node section as written (``ns/node``, ``/**``): {dotted name: value}}, in file order
    (a section given twice is merged into its first place, as rcl does)."""
    ev = _Events(text, where)
    out: dict[str, dict[str, ParamValue]] = {}
    ev.next()  # stream start
    event = ev.next()
    if isinstance(event, yaml.StreamEndEvent):
        raise ParamsFileError(f"{where}: empty params file, expected 'node_name: {{{PARAMS_KEY}: ...}}'")
    event = ev.next()  # after the document start
    if not isinstance(event, yaml.MappingStartEvent):
        raise ev.fail(event, f"expected a mapping 'node_name: {{{PARAMS_KEY}: ...}}'")
    _read_nodes(ev, [], out)
    return out


def parse_value_text(text: str, where: str = "-p") -> ParamValue:
    """A ``-p name:=value`` value as rcl reads it (the same scalar rules; a ``[..]`` list of one type)."""
    ev = _Events(text, where)
    ev.next()
    event = ev.next()
    if isinstance(event, yaml.StreamEndEvent):
        raise ParamsFileError(f"{where}: no value (an empty value is refused by rcl)")
    event = ev.next()
    if isinstance(event, yaml.ScalarEvent):
        return _scalar(event, where)
    if isinstance(event, yaml.SequenceStartEvent):
        return _read_list(ev)
    raise ev.fail(event, "a parameter value is a scalar or a list")


def load_params_file(path: str | Path) -> dict[str, dict[str, ParamValue]]:
    """Load a params file -> {node section: {dotted name: value}} (see parse_params_text)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParamsFileError(f"{p}: params file not found") from None
    except UnicodeDecodeError:
        raise ParamsFileError(f"{p}: not a UTF-8 text file") from None
    except OSError as exc:
        raise ParamsFileError(f"{p}: cannot read params file ({exc.strerror})") from None
    return parse_params_text(text, str(p))


def section_pattern(section: str) -> re.Pattern[str]:
    """The node names a section applies to, as ROS matches them: a leading ``/`` is implied, ``/*`` is one
    name token, ``/**`` any number of tokens (partial matches such as ``hdd_*`` are not wildcards)."""
    name = section if section.startswith("/") else "/" + section
    parts = re.split(r"(/\*\*|/\*)", name)
    regex = "".join({"/**": r"(/\w+)*", "/*": r"(/\w+)"}.get(p, re.escape(p)) for p in parts)
    return re.compile(regex)


def section_matches(section: str, node_fqn: str) -> bool:
    """Whether a params-file section applies to the node of fully qualified name `node_fqn` (e.g. /hdd_plant)."""
    fqn = node_fqn if node_fqn.startswith("/") else "/" + node_fqn
    return section_pattern(section).fullmatch(fqn) is not None


def params_for_node(files: dict[str, dict[str, ParamValue]], node_fqn: str) -> dict[str, ParamValue]:
    """Values for one node: every section that applies to it, in file order, a later one overriding."""
    merged: dict[str, ParamValue] = {}
    for section, values in files.items():
        if section_matches(section, node_fqn):
            merged.update(values)
    return merged


def unknown_sections(files: dict[str, dict[str, ParamValue]], node_fqns: Iterable[str]) -> list[str]:
    """Sections that apply to none of the given nodes (a misspelled node name, e.g. ``hdd_controler``)."""
    nodes = tuple(node_fqns)
    return [s for s in files if not any(section_matches(s, n) for n in nodes)]


def unknown_section_reason(where: str, section: str, node_fqns: Iterable[str]) -> str:
    """One line for a section that applies to no node of the graph."""
    names = ", ".join(n.lstrip("/") for n in node_fqns)
    return f"{where}: node section {section!r} applies to no node of the graph ({names}, or a wildcard such as /**)"


def integer_for_double_reason(name: str, value: int) -> str:
    """Why `name: 3000` is refused for a double parameter, on every path (rclpy refuses it at declaration)."""
    return (f"{name}: {value} is an integer, the parameter is a double: write {value}.0 "
            f"(ROS reads {value} as an integer and refuses it for a double parameter)")


def _plain_safe(text: str) -> bool:
    return (re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.\-/]*", text) is not None
            and plain_scalar(text) == text and isinstance(plain_scalar(text), str))


def format_value(value: ParamValue) -> str:
    """A value as YAML text that rcl (and parse_params_text) reads back as exactly this value and type."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)  # '3000.0', '1e-08', 'inf', 'nan': strtod reads each back to the same double
    if isinstance(value, str):
        return value if _plain_safe(value) else json.dumps(value)  # a JSON string is a YAML double-quoted one
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    raise TypeError(f"cannot write a parameter of type {type(value).__name__}")


def _nest(flat: dict[str, ParamValue]) -> dict:
    tree: dict = {}
    for name, value in flat.items():
        node = tree
        *groups, leaf = name.split(".")
        for g in groups:
            node = node.setdefault(g, {})
        node[leaf] = value
    return tree


def _emit(tree: dict, indent: int, lines: list[str]) -> None:
    for key, value in tree.items():
        head = " " * indent + (key if _plain_safe(key) else json.dumps(key)) + ":"
        if isinstance(value, dict):
            lines.append(head)
            _emit(value, indent + 2, lines)
        else:
            lines.append(f"{head} {format_value(value)}")


def dump_params_file(node_values: dict[str, dict[str, ParamValue]]) -> str:
    """Render {node name: {dotted name: value}} as a ROS 2 params file (nested by dots) that reads back equal."""
    lines: list[str] = []
    for node, flat in node_values.items():
        lines.append((node if _plain_safe(node) or node == "/**" else json.dumps(node)) + ":")
        lines.append(f"  {PARAMS_KEY}:")
        _emit(_nest(flat), 4, lines)
    return "\n".join(lines) + "\n"
