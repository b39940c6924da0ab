"""The same params file means the same on every path, and the same as it means to rcl.

Each file is fed to: the nodes (their real start-up, `run_node` with rcl reading `--params-file`, in a short
process that builds each node and stops), the bringup (`run_scenario.py`, which writes the params.yaml its
nodes then read), the in-process simulator (`build_run_config(...).physics()`) and the tuner's config path
(`tuner.scenario_config`). Accepted files must give every path the same values (rcl, through the nodes, is the
oracle for the typing: `1e-8` a double, `"2"` a string); refused ones must be refused by each with one line.
"""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from hdd_common.params_file import load_params_file, params_for_node
from hdd_tools.engine.run_config import ConfigError, build_run_config
from hdd_tools.experiments import tuner

REPO = Path(__file__).resolve().parents[2]

# Builds each node through run_node (the nodes' own start-up: params-file pre-check, rclpy.init with the file,
# declaration with descriptors) and stops it at once; prints the values it declared, or run_node's exit code.
_NODE_START = textwrap.dedent('''
    import json, sys
    from hdd_common.ros.ros_runtime import run_node
    from hdd_controller_pkg.controller_node import ControllerNode
    from hdd_plant_pkg.plant_node import PlantNode

    path = sys.argv[1]
    for name, cls in (("hdd_plant", PlantNode), ("hdd_controller", ControllerNode)):
        def build(cls=cls, name=name):
            node = cls()
            print("VALUES " + name + " " + json.dumps(node.values), flush=True)
            node.done.set_result(0)
            return node
        code = run_node(name, build, ["node", "--ros-args", "--params-file", path])
        print("EXIT " + name + " " + str(code), flush=True)
''')

ACCEPTED = {
    # rcl's typing: 1e-8 and 2.5e-05 are doubles (PyYAML's YAML 1.1 says strings), 7 an int, a nested map
    # flattens to dotted names, /** applies to both nodes, a later section overrides an earlier one.
    "rcl_scalars": """\
        /**:
          ros__parameters:
            sample_time: 2.5e-05
        hdd_plant:
          ros__parameters:
            num_samples: 60
            noise.std: 1e-8
            noise:
              seed: 7
            input_disturbance.kind: step
        /hdd_controller:
          ros__parameters:
            controller_type: pd
            pd:
              kd: 3.0e+3
              kp: 2E7
            reference.target: 2e-6
        """,
}

REFUSED = {
    # (file text, fragment every path's message holds)
    "integer_for_double": ("hdd_controller:\n  ros__parameters:\n    pd.kd: 3000\n",
                           "pd.kd: 3000 is an integer, the parameter is a double"),
    "misspelled_section": ("hdd_controler:\n  ros__parameters:\n    pd.kd: 3000.0\n",
                           "node section 'hdd_controler' applies to no node"),
    "unknown_key": ("hdd_plant:\n  ros__parameters:\n    noise.sdt: 1.0e-9\n", "noise.sdt"),
    "quoted_number": ("hdd_plant:\n  ros__parameters:\n    u_max: '2.0'\n", "u_max"),
    "yaml_error": ("hdd_plant:\n  ros__parameters:\n    u_max: [1.0, 2.0\n", ".yaml:4:1: malformed YAML"),
    "mixed_list": ("hdd_plant:\n  ros__parameters:\n    u_max: [1, 2.0]\n", ".yaml:3:16: a list holds one type"),
}


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(textwrap.dedent(text))
    return path


def _start_nodes(path: Path) -> tuple[dict[str, dict], dict[str, int], str]:
    out = subprocess.run([sys.executable, "-c", _NODE_START, str(path)], capture_output=True, text=True,
                         timeout=120)
    values, codes = {}, {}
    for line in out.stdout.splitlines():
        kind, _, rest = line.partition(" ")
        if kind == "VALUES":
            node, _, text = rest.partition(" ")
            values[node] = json.loads(text)
        elif kind == "EXIT":
            node, _, code = rest.partition(" ")
            codes[node] = int(code)
    return values, codes, out.stderr


def _bringup(path: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / "bringup_scripts" / "run_scenario.py"), "--out", str(out),
                           "--params-file", str(path), *extra], capture_output=True, text=True, timeout=180)


@pytest.mark.parametrize("name", sorted(ACCEPTED))
def test_an_accepted_file_gives_every_path_the_same_values(ros_domain, tmp_path, name):
    path = _write(tmp_path, name, ACCEPTED[name])
    cfg = build_run_config("step", params_files=[str(path)])  # the simulator's and the bringup's config
    plant, controller = cfg.physics()
    assert plant["noise.std"] == 1e-8 and plant["sample_time"] == controller["sample_time"] == 2.5e-5
    assert plant["noise.seed"] == 7 and controller["pd.kd"] == 3000.0 and controller["pd.kp"] == 2e7

    # The nodes, reading the file through rcl, declare exactly these values (and types: JSON keeps 7 vs 7.0).
    values, codes, err = _start_nodes(path)
    assert codes == {"hdd_plant": 0, "hdd_controller": 0}, err
    for node, expected in (("hdd_plant", plant), ("hdd_controller", controller)):
        assert values[node] == expected, node
        assert {k: type(v) for k, v in values[node].items()} == {k: type(v) for k, v in expected.items()}, node

    # The tuner's config path reads the file the same way (its own overrides aside).
    tuned = tuner.scenario_config(tuner.SCENARIO_SET["step"], "pd", {}, params_files=[str(path)])
    assert tuned.plant["noise.std"] == 1e-8 and tuned.controller["pd.kd"] == 3000.0

    # The bringup runs the graph with it: its params.yaml, read by the nodes through rcl, reads back to the config.
    run = _bringup(path, tmp_path / "run", "--no-record")
    assert run.returncode == 0, run.stderr
    written = load_params_file(tmp_path / "run" / "params.yaml")
    assert params_for_node(written, "/hdd_plant") == cfg.plant
    assert params_for_node(written, "/hdd_controller") == cfg.controller
    values, codes, err = _start_nodes(tmp_path / "run" / "params.yaml")
    assert codes == {"hdd_plant": 0, "hdd_controller": 0}, err
    assert values == {"hdd_plant": plant, "hdd_controller": controller}


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_a_refused_file_is_refused_by_every_path_in_one_line(ros_domain, tmp_path, name):
    text, fragment = REFUSED[name]
    path = _write(tmp_path, name, text)

    with pytest.raises(ConfigError) as info:  # the simulator's config
        build_run_config("step", params_files=[str(path)])
    assert fragment in str(info.value) and "\n" not in str(info.value)

    with pytest.raises(ConfigError) as info:  # the tuner's
        tuner.scenario_config(tuner.SCENARIO_SET["step"], "pd", {}, params_files=[str(path)])
    assert fragment in str(info.value)

    run = _bringup(path, tmp_path / "run")  # the bringup, before starting anything
    assert run.returncode == 2 and fragment in run.stderr, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and not (tmp_path / "run").exists()

    # The nodes: the graph does not start (the node the section is for refuses it; both, for a file-level
    # problem), with one line each.
    values, codes, err = _start_nodes(path)
    refusing = [node for node, code in codes.items() if code == 2]
    assert refusing and set(codes.values()) <= {0, 2}, (codes, err)
    # run_node's refusal is `<node>: <reason>` on stderr (a node that accepts the file logs its own lines).
    lines = [line for line in err.splitlines() if line.startswith(("hdd_plant: ", "hdd_controller: "))]
    assert sorted(line.split(":")[0] for line in lines) == sorted(refusing), err
    assert all(fragment in line for line in lines), err
    assert "Traceback" not in err


# Scalars whose typing differs between YAML readers; rcl itself (rclpy reading the file) is the oracle.
SCALARS = ["1e-8", "3000", "0x10", "010", "08", "-0", "+5", "5.", ".5", "1.5e+3", "2E7", ".inf", "-.Inf", "inf",
           "-infinity", "nan", ".NaN", "0x1p3", "1e999", "1e-400", "9223372036854775807", "9223372036854775808",
           "1_000", "yes", "On", "n", "tRue", "~", "null", "step", "'5'", '"1.0"', "!!str 12", "!!float 1",
           "[1, 2]", "[1.5, 2e-3]", "[a, 'b']", "[true, no]"]


def test_scalars_are_typed_as_rcl_types_them(ros_domain, tmp_path):
    import math

    import rclpy
    from rclpy.node import Node

    names = [f"v{i}" for i in range(len(SCALARS))]
    path = tmp_path / "scalars.yaml"
    path.write_text("oracle:\n  ros__parameters:\n" + "".join(f"    {n}: {s}\n" for n, s in zip(names, SCALARS)))
    ours = params_for_node(load_params_file(path), "/oracle")
    context = rclpy.Context()
    rclpy.init(args=["--ros-args", "--params-file", str(path)], context=context)
    try:
        node = Node("oracle", context=context, automatically_declare_parameters_from_overrides=True)
        try:
            theirs = {n: node.get_parameter(n).value for n in names}
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)

    def same(a: object, b: object) -> bool:
        if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
            return (isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)) and len(a) == len(b)
                    and all(same(x, y) for x, y in zip(a, b)))
        if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
            return math.isnan(b)
        return type(a) is type(b) and a == b

    theirs = {n: v if isinstance(v, (bool, int, float, str)) else list(v) for n, v in theirs.items()}  # arrays
    differ = {s: (ours[n], theirs[n]) for n, s in zip(names, SCALARS) if not same(ours[n], theirs[n])}
    assert not differ, differ
    assert ours[names[0]] == 1e-8 and ours[names[1]] == 3000 and ours[names[-6]] == "12"  # not vacuous
