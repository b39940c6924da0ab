"""Read and write ROS 2 parameter YAML files without rclpy.

Layout: ``node_name: {ros__parameters: {...}}``; ``/**`` is the wildcard node name; nested
dicts are flattened to dotted names (``rise: {ks: 1}`` -> ``rise.ks``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml


class ParamsFileError(ValueError):
    """A params file that cannot be used; the message is one line naming the file and problem."""


def _flatten(prefix: str, tree: dict[str, Any], out: dict[str, object], where: str) -> None:
    for key, value in tree.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict):
            _flatten(name, value, out, where)
        else:
            out[name] = value


def parse_params_text(text: str, where: str = "<string>") -> dict[str, dict[str, object]]:
    """Parse params YAML text -> {node_name: {dotted_name: value}}."""
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ParamsFileError(f"{where}: malformed YAML ({first})") from None
    if not isinstance(doc, dict):
        raise ParamsFileError(f"{where}: expected a mapping 'node_name: {{ros__parameters: ...}}'")
    result: dict[str, dict[str, object]] = {}
    for node, body in doc.items():
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ParamsFileError(f"{where}: node '{node}' has no 'ros__parameters' mapping")
        params = body["ros__parameters"]
        if params is None:
            params = {}
        if not isinstance(params, dict):
            raise ParamsFileError(f"{where}: '{node}.ros__parameters' must be a mapping")
        flat: dict[str, object] = {}
        _flatten("", params, flat, where)
        result[str(node)] = flat
    return result


def load_params_file(path: str | Path) -> dict[str, dict[str, object]]:
    """Load a params file -> {node_name: {dotted_name: value}} (``/**`` kept as its own key)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParamsFileError(f"{p}: params file not found") from None
    except OSError as exc:
        raise ParamsFileError(f"{p}: cannot read params file ({exc.strerror})") from None
    return parse_params_text(text, str(p))


def params_for_node(files: dict[str, dict[str, object]], node_name: str) -> dict[str, object]:
    """Values for one node: the ``/**`` wildcard overlaid by the node's own section."""
    bare = node_name.lstrip("/")
    merged: dict[str, object] = dict(files.get("/**", {}))
    for key in (bare, "/" + bare):
        merged.update(files.get(key, {}))
    return merged


def _nest(flat: dict[str, object]) -> dict[str, Any]:
    tree: dict[str, Any] = {}
    for name, value in flat.items():
        node = tree
        *groups, leaf = name.split(".")
        for g in groups:
            node = node.setdefault(g, {})
        node[leaf] = value
    return tree


def dump_params_file(node_values: dict[str, dict[str, object]]) -> str:
    """Render {node_name: {dotted_name: value}} as ROS 2 params YAML (nested by dots)."""
    doc = {node: {"ros__parameters": _nest(flat)} for node, flat in node_values.items()}
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=False)
