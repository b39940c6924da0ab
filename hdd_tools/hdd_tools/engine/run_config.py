"""What one run of the loop is: scenario file + controller type + overrides -> full parameter sets (no ROS).

The bringup scripts, the in-process simulator and the recorder's run information all derive from one
RunConfig, so a node-graph run and an in-process run with the same config use the same numbers.
Scenario files are ROS params files under `hdd_tools/config/<scenario>.yaml` (sections hdd_plant and
hdd_controller). Overrides are `name:=value` (routed to whichever node declares the name; `sample_time` to
both) or `hdd_plant:name:=value` / `hdd_controller:name:=value`. Files and values are read as rcl reads them
(hdd_common.params_file) and refused where the nodes would refuse them (docs/parameters.md).
"""
from __future__ import annotations

import platform
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from hdd_common.param_spec import ParamSpec, spec_map
from hdd_common.params_file import (GRAPH_NODES, ParamsFileError, dump_params_file, integer_for_double_reason,
                                    load_params_file, params_for_node, parse_value_text, unknown_section_reason,
                                    unknown_sections)
from hdd_controller_pkg import parameters as controller_parameters
from hdd_plant_pkg import parameters as plant_parameters

PLANT_NODE = "hdd_plant"
CONTROLLER_NODE = "hdd_controller"
SCENARIOS = ("sine", "step", "disturbance", "inertia")  # the paper's: the study runs each
OTHER_SCENARIOS = ("benchmark",)  # the HDD benchmark plant, track following (docs/hdd-benchmark.md)

PLANT_SPECS: dict[str, ParamSpec] = spec_map((*plant_parameters.PARAMETERS, *plant_parameters.NODE_PARAMETERS))
CONTROLLER_SPECS: dict[str, ParamSpec] = spec_map(
    (*controller_parameters.PARAMETERS, *controller_parameters.NODE_PARAMETERS))
_SPECS = {PLANT_NODE: PLANT_SPECS, CONTROLLER_NODE: CONTROLLER_SPECS}


class ConfigError(ValueError):
    """A bad scenario name, params file or override: one line for the user."""


@dataclass
class RunConfig:
    scenario: str
    plant: dict[str, object] = field(default_factory=dict)  # every plant parameter, effective value
    controller: dict[str, object] = field(default_factory=dict)  # every controller parameter

    @property
    def controller_type(self) -> str:
        return str(self.controller["controller_type"])

    @property
    def num_samples(self) -> int:
        return int(self.plant["num_samples"])  # type: ignore[call-overload]

    def physics(self) -> tuple[dict[str, object], dict[str, object]]:
        """(plant, controller) values without the node plumbing, for make_plant / make_controller."""
        plant = {s.name: self.plant[s.name] for s in plant_parameters.PARAMETERS}
        ctrl = {s.name: self.controller[s.name] for s in controller_parameters.PARAMETERS}
        return plant, ctrl

    def params_yaml(self) -> str:
        return dump_params_file({PLANT_NODE: self.plant, CONTROLLER_NODE: self.controller})

    def name(self) -> str:
        te = float(self.plant["sample_time"])
        return f"{self.scenario}_{self.controller_type}_Te{te * 1e6:g}us"


def config_dir() -> Path:
    """Scenario files: the installed share dir when built, else the source tree."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            installed = Path(get_package_share_directory("hdd_tools")) / "config"
            if installed.is_dir():
                return installed
        except PackageNotFoundError:
            pass
    except ImportError:
        pass
    return Path(__file__).resolve().parents[2] / "config"


def scenario_file(scenario: str) -> Path:
    if scenario not in (*SCENARIOS, *OTHER_SCENARIOS):
        raise ConfigError(f"unknown scenario {scenario!r}, must be one of {', '.join((*SCENARIOS, *OTHER_SCENARIOS))}")
    return config_dir() / f"{scenario}.yaml"


def _checked_type(spec: ParamSpec, value: object, where: str) -> object:
    # The nodes refuse an integer for a double (rclpy's declare_parameter does): so does every other path.
    if isinstance(spec.default, float) and isinstance(value, int) and not isinstance(value, bool):
        raise ConfigError(f"{where}: {integer_for_double_reason(spec.name, value)}")
    return value


def parse_override(text: str) -> tuple[list[str], str, object]:
    """`[node:]name:=value` -> (target nodes, name, YAML-parsed value)."""
    if ":=" not in text:
        raise ConfigError(f"-p {text!r}: expected name:=value")
    key, raw = text.split(":=", 1)
    node, _, name = key.rpartition(":")
    try:
        value = parse_value_text(raw, f"-p {text!r}")  # as rcl reads `-p name:=value`: 1e-05 is a double
    except ParamsFileError as exc:
        raise ConfigError(str(exc)) from None
    if node:
        if node.lstrip("/") not in _SPECS:
            raise ConfigError(f"-p {text!r}: unknown node {node!r}, must be {PLANT_NODE} or {CONTROLLER_NODE}")
        return [node.lstrip("/")], name, value
    targets = [n for n, specs in _SPECS.items() if name in specs]
    if not targets:
        raise ConfigError(f"-p {text!r}: no node has a parameter {name!r}")
    # A name both nodes declare (sample_time, u_max, executor, ...) goes to both.
    return targets, name, value


def build_run_config(scenario: str = "step", controller_type: str | None = None,
                     params_files: list[str] | None = None, overrides: list[str] | None = None) -> RunConfig:
    """Defaults <- scenario file <- params files <- overrides, each value validated; ConfigError on the first
    problem (naming the parameter and the allowed values)."""
    layers: list[tuple[str, dict[str, dict[str, object]]]] = []
    try:
        layers.append((f"scenario {scenario}", load_params_file(scenario_file(scenario))))
        for path in params_files or []:
            layers.append((path, load_params_file(path)))
    except ParamsFileError as exc:
        raise ConfigError(str(exc)) from None
    values = {node: {name: spec.default for name, spec in specs.items()} for node, specs in _SPECS.items()}
    for where, tree in layers:
        for section in unknown_sections(tree, GRAPH_NODES):
            raise ConfigError(unknown_section_reason(where, section, GRAPH_NODES))
        for node, specs in _SPECS.items():
            for name, value in params_for_node(tree, "/" + node).items():
                if name not in specs:
                    raise ConfigError(f"{where}: {node} has no parameter {name!r}")
                values[node][name] = _checked_type(specs[name], value, where)
    for text in overrides or []:
        targets, name, value = parse_override(text)
        for node in targets:
            if name not in _SPECS[node]:
                raise ConfigError(f"-p {text!r}: {node} has no parameter {name!r}")
            values[node][name] = _checked_type(_SPECS[node][name], value, f"-p {text!r}")
    if controller_type is not None:
        values[CONTROLLER_NODE]["controller_type"] = controller_type
    for node, specs in _SPECS.items():
        for name, value in values[node].items():
            reason = specs[name].check(value)
            if reason:
                raise ConfigError(f"{node}: {reason}")
    reasons = (plant_parameters.validate_values({s.name: values[PLANT_NODE][s.name]
                                                 for s in plant_parameters.PARAMETERS})
               + controller_parameters.validate_values({s.name: values[CONTROLLER_NODE][s.name]
                                                        for s in controller_parameters.PARAMETERS}))
    if reasons:
        raise ConfigError("; ".join(reasons))
    te_p, te_c = values[PLANT_NODE]["sample_time"], values[CONTROLLER_NODE]["sample_time"]
    if te_p != te_c:
        raise ConfigError(f"sample_time differs: {PLANT_NODE} {te_p:g} s, {CONTROLLER_NODE} {te_c:g} s; "
                          "both nodes must run at the same sample time")
    return RunConfig(scenario, values[PLANT_NODE], values[CONTROLLER_NODE])


def project_version(repo: Path | None = None) -> str:
    """git revision of the source tree (with -dirty), or 'unknown' outside a checkout."""
    repo = repo or Path(__file__).resolve().parents[3]
    try:
        out = subprocess.run(["git", "-C", str(repo), "describe", "--always", "--dirty", "--abbrev=12"],
                             capture_output=True, text=True, timeout=5, check=True)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def run_description(cfg: RunConfig) -> dict[str, str]:
    """The run's own keys of run_info (scenario, controller, seed, every parameter), without the environment:
    what the scorer reads, cheap enough to build for every run of a sweep."""
    info = {
        "scenario": cfg.scenario,
        "controller_type": cfg.controller_type,
        "seed": str(cfg.plant["noise.seed"]),
        "sample_time": repr(cfg.plant["sample_time"]),
    }
    # repr() of a float round-trips exactly; strings are stored as they are.
    info.update({f"plant.{k}": v if isinstance(v, str) else repr(v) for k, v in cfg.plant.items()})
    info.update({f"controller.{k}": v if isinstance(v, str) else repr(v) for k, v in cfg.controller.items()})
    return info


def run_info(cfg: RunConfig, mode: str) -> dict[str, str]:
    """The flat string map stored in each bag (MCAP metadata `run_info` and custom_data)."""
    import numpy

    description = run_description(cfg)
    info = {k: description[k] for k in ("scenario", "controller_type", "seed", "sample_time")}
    info.update({
        "mode": mode,
        "project_version": project_version(),
        "ros_distro": "jazzy",
        "python_version": platform.python_version(),
        "numpy_version": numpy.__version__,
    })
    try:
        from importlib.metadata import version

        info["rclpy_version"] = version("ros-jazzy-rclpy")
    except Exception:  # noqa: BLE001 - a normal Jazzy install has no such distribution name
        info["rclpy_version"] = "system"
    from hdd_common import jit

    # The kernels give bit-identical results either way; recorded so a speed figure can be traced.
    info["numba_version"] = jit.numba_version() if jit.ENABLED else "none (kernels interpreted)"
    info.update({k: v for k, v in description.items() if k.startswith(("plant.", "controller."))})
    return info
