"""The layers contract: the import graph of the four Python packages has no cycle and no upward or sideways import.

Layers, lowest first (a module may import its own layer and the layers listed as allowed for it):

- numerics: hdd_common's pure modules (no rclpy)
- glue: hdd_common's rclpy glue (ros_runtime, ros_params, loop_transport, wire, recorder_match, managed_node, fault_reporter,
  trusted_topic)
- plant, controller: the plant and controller math; neither package imports the other
- bag: MCAP bag I/O
- engine: the in-process and batch simulation engine, run configurations and named scenarios
- models: the linear design models of the plants (hdd_tools.design.models)
- analysis: metrics, PES, the scorer, margins, segments, Table 2, plots, frequency responses (never ROS tooling)
- design: the model-based controller designs (LQG/H2, multi-model, RRO peaks) that write state-space files
- standins: the ROS stand-ins (ros2cli_lite, the recorder and player nodes)
- nodes: the plant and controller nodes, the graph runner, composed mode, the live view
- experiments: the paper study, the tuner, sweeps, the seek and benchmark studies

Every import counts, also one inside a function or under TYPE_CHECKING: each is a dependency. A module is placed
by the first rule of LAYERS its dotted name matches; the rules name the modules both where they are now and where
the package moves put them (hdd_common.ros, hdd_tools.analysis, hdd_tools.experiments, hdd_tools.standins).
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("hdd_common", "hdd_plant_pkg", "hdd_controller_pkg", "hdd_tools")

_GLUE = r"(ros_runtime|ros_params|loop_transport|wire|recorder_match|managed_node|fault_reporter|trusted_topic)"
_ANALYSIS = r"(metrics|pes|scorer|margins|segments|run_metrics|seek_metrics|table2|plots|benchmark_reference)"
_STANDINS = r"(ros2cli_lite|recorder_node|player_node|action_topics|topic_names)"
# (layer, pattern over the dotted module name); the first match wins.
LAYERS: tuple[tuple[str, str], ...] = (
    ("glue", rf"hdd_common\.(ros(\..*)?|{_GLUE})"),
    ("numerics", r"hdd_common(\..*)?"),
    ("nodes", r"hdd_plant_pkg\.plant_node|hdd_controller_pkg\.(controller_node|seek_action)"),
    ("plant", r"hdd_plant_pkg(\..*)?"),
    ("controller", r"hdd_controller_pkg(\..*)?"),
    ("bag", r"hdd_tools\.bag(\..*)?"),
    ("engine", r"hdd_tools\.engine(\..*)?|hdd_tools\.evaluation\.study_scenarios"),
    ("models", r"hdd_tools\.design\.models"),
    ("design", r"hdd_tools\.design(\..*)?"),
    ("analysis", rf"hdd_tools\.analysis(\..*)?|hdd_tools\.evaluation(\.{_ANALYSIS})?"),
    ("experiments", r"hdd_tools\.experiments(\..*)?|hdd_tools\.evaluation\..*"),
    ("standins", rf"hdd_tools\.standins(\..*)?|hdd_tools\.rostools\.{_STANDINS}(\..*)?"),
    ("nodes", r"hdd_tools(\.rostools(\..*)?)?"),
)
ALLOWED: dict[str, set[str]] = {
    "numerics": set(),
    "glue": {"numerics"},
    "plant": {"numerics"},
    "controller": {"numerics"},
    "bag": {"numerics"},
    "engine": {"numerics", "plant", "controller"},
    "models": {"numerics", "plant", "controller"},
    "analysis": {"numerics", "plant", "controller", "bag", "engine", "models"},
    "design": {"numerics", "plant", "controller", "engine", "models", "analysis"},
    "standins": {"numerics", "glue", "bag"},
    "nodes": {"numerics", "glue", "plant", "controller", "bag", "engine", "standins"},
    "experiments": {"numerics", "glue", "plant", "controller", "bag", "engine", "models", "analysis", "design",
                    "nodes"},
}
# Layers that run without ROS: no import of rclpy, ROS messages or ROS tools, anywhere in them.
ROS_FREE = ("numerics", "plant", "controller", "bag", "engine", "models", "analysis", "design")
ROS_MODULES = re.compile(r"(rclpy|rosidl_\w+|rosbag2_py|ros2\w*|launch(_ros)?|rcl_interfaces|\w+_msgs|"
                         r"hdd_interfaces)(\.|$)")


def layer_of(module: str) -> str:
    for layer, pattern in LAYERS:
        if re.fullmatch(pattern, module):
            return layer
    raise AssertionError(f"{module} is in no layer: add it to LAYERS in {Path(__file__).name}")


def modules() -> dict[str, Path]:
    """Dotted name -> file, for every module of the four packages."""
    found = {}
    for pkg in PACKAGES:
        for f in sorted((REPO / pkg / pkg).rglob("*.py")):
            parts = list(f.relative_to(REPO / pkg).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = f
    return found


def imports_of(module: str, path: Path, known: set[str]) -> tuple[set[str], set[str]]:
    """(first-party modules imported, other top-level names imported) by one module, anywhere in it."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    ours, others = set(), set()

    def add(name: str) -> None:
        while name and name not in known:
            name = name.rpartition(".")[0]
        if name and name != module:
            ours.add(name)

    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] in PACKAGES:
                    add(alias.name)
                else:
                    others.add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            if base.split(".")[0] not in PACKAGES:
                others.add(base)
                continue
            for alias in node.names:  # `from pkg import mod` imports pkg.mod; `from mod import name`, mod
                add(f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base)
    return ours, others


def import_graph() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    found = modules()
    known = set(found)
    graph, external = {}, {}
    for module, path in found.items():
        graph[module], external[module] = imports_of(module, path, known)
    return graph, external


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def violations(graph: dict[str, set[str]]) -> list[str]:
    out = []
    for module, targets in sorted(graph.items()):
        mine = layer_of(module)
        for target in sorted(targets):
            theirs = layer_of(target)
            if theirs != mine and theirs not in ALLOWED[mine]:
                out.append(f"{module} ({mine}) imports {target} ({theirs})")
    return out


GRAPH, EXTERNAL = import_graph()


def test_every_module_has_a_layer() -> None:
    assert len(GRAPH) > 100
    for module in GRAPH:
        assert layer_of(module) in ALLOWED


def test_no_import_cycle() -> None:
    assert cycles(GRAPH) == []


def test_no_upward_or_sideways_import() -> None:
    assert violations(GRAPH) == []


def test_the_ros_free_layers_import_no_ros() -> None:
    bad = {m: sorted(n for n in names if ROS_MODULES.match(n)) for m, names in EXTERNAL.items()
           if layer_of(m) in ROS_FREE}
    assert {m: names for m, names in bad.items() if names} == {}


def test_the_layers_form_a_hierarchy() -> None:
    """ALLOWED itself has no cycle, and the ROS-free layers may import only ROS-free layers."""
    assert cycles({layer: set(allowed) for layer, allowed in ALLOWED.items()}) == []
    assert all(layer not in allowed for layer, allowed in ALLOWED.items())
    for layer in ROS_FREE:
        assert ALLOWED[layer] <= set(ROS_FREE), layer


# --- the checks themselves fail on a bad graph ------------------------------------------------------------------
def test_a_cycle_is_found() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]


@pytest.mark.parametrize(("module", "target"), [
    ("hdd_common.lti", "hdd_plant_pkg.plant"),                            # numerics -> domain
    ("hdd_controller_pkg.controllers", "hdd_plant_pkg.benchmark.parameter_sets"),  # controller -> plant
    ("hdd_tools.evaluation.scorer", "hdd_tools.rostools.graph_runner"),   # analysis -> ROS tooling
    ("hdd_tools.analysis.scorer", "hdd_tools.experiments.study"),         # analysis -> experiments
    ("hdd_tools.engine.simulator", "hdd_common.ros.loop_transport"),      # engine -> rclpy glue
    ("hdd_tools.bag.reader", "hdd_tools.standins.recorder_node"),         # bag I/O -> a stand-in
])
def test_an_upward_or_sideways_import_is_found(module: str, target: str) -> None:
    assert violations({module: {target}}) == [f"{module} ({layer_of(module)}) imports {target} ({layer_of(target)})"]


@pytest.mark.parametrize(("module", "layer"), [
    ("hdd_common.jit", "numerics"), ("hdd_common.ros_runtime", "glue"), ("hdd_common.ros.ros_runtime", "glue"),
    ("hdd_plant_pkg.plant_node", "nodes"), ("hdd_controller_pkg.seek_action", "nodes"),
    ("hdd_tools.evaluation.study_scenarios", "engine"), ("hdd_tools.engine.study_scenarios", "engine"),
    ("hdd_tools.evaluation.margins", "analysis"), ("hdd_tools.analysis.margins", "analysis"),
    ("hdd_tools.evaluation.sweep.rerun", "experiments"), ("hdd_tools.experiments.sweep.rerun", "experiments"),
    ("hdd_tools.rostools.ros2cli_lite.topic", "standins"), ("hdd_tools.standins.ros2cli_lite.topic", "standins"),
    ("hdd_tools.rostools.graph_runner", "nodes"), ("hdd_tools.rostools.live_view.node", "nodes"),
])
def test_modules_are_placed_in_both_layouts(module: str, layer: str) -> None:
    assert layer_of(module) == layer
