"""Plant and controller on two "hosts" (network namespaces joined by a veth pair), DDS over UDP only.

Each test creates its own namespaces (unique names) and always removes them. The loop's values must equal the
in-process simulator's (an independent path, as in test_loop_graph.py), the bag recorded on host A must be complete
(the controller's topics crossed the link), and the veth counters must show every sample crossing the link in
both directions (with shared memory the data would bypass it: /dev/shm is common to both namespaces).
"""
from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest

pytest.importorskip("rclpy")
from hdd_tools.bag import read_series
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate
from hdd_tools.rostools.graph_runner import RunFailed, run_graph
from hdd_tools.rostools.two_hosts import TwoHosts, namespaces

pytestmark = [
    pytest.mark.skipif(shutil.which("ip") is None, reason="the `ip` command (iproute2) is not installed"),
    pytest.mark.skipif(os.geteuid() != 0, reason="network namespaces need root (the CI runs as root)"),
]
N = 3000


def _counter(hosts: TwoHosts, host: str, name: str) -> int:
    path = f"/sys/class/net/{hosts.veth[host]}/statistics/{name}"
    out = subprocess.run(["ip", "netns", "exec", hosts.ns[host], "cat", path], capture_output=True, text=True,
                         timeout=30, check=True)
    return int(out.stdout)


@pytest.mark.parametrize("discovery", ["static", "subnet"])
def test_loop_across_two_namespaces_over_udp(ros_domain, tmp_path, discovery):
    cfg = build_run_config("step", "pd", overrides=[f"num_samples:={N}"])
    before = namespaces()
    hosts = TwoHosts(discovery=discovery)
    with hosts:
        assert {hosts.ns["a"], hosts.ns["b"]} <= namespaces() and not {hosts.ns["a"], hosts.ns["b"]} & before
        try:
            result = run_graph(cfg, tmp_path / "run", record=True, timeout=240, wrap=hosts.wrap)
        except RunFailed as exc:
            if "does not hold" not in str(exc):
                raise
            # The loop nodes' known start-up race (seen on one host too, without namespaces): the loop can start
            # before the recorder holds every topic, and the bag misses the first samples. Once more.
            print(f"note: {exc}; running again")
            result = run_graph(cfg, tmp_path / "run2", record=True, timeout=240, wrap=hosts.wrap)
        packets = {host: _counter(hosts, host, "rx_packets") for host in ("a", "b")}
    assert not {hosts.ns["a"], hosts.ns["b"]} & namespaces(), "namespaces left behind"
    # Each sample sends a measurement A -> B and a command B -> A (plus the controller state to the recorder).
    assert packets["b"] >= N and packets["a"] >= N, packets
    series = read_series(result.bag)
    sim = simulate(*cfg.physics())
    np.testing.assert_array_equal(series["/hdd/measurement"]["y"], sim.y)
    np.testing.assert_array_equal(series["/hdd/command"]["u"], sim.u)
    assert np.array_equal(series["/hdd/controller_state"]["sample"], np.arange(N))
    plant_log = (result.run_dir / "logs" / "plant.log").read_text()
    assert f"run complete: {N} samples" in plant_log


def test_namespaces_removed_when_the_run_fails(ros_domain, tmp_path):
    hosts = TwoHosts()
    with pytest.raises(RuntimeError, match="boom"):
        with hosts:
            assert hosts.ns["a"] in namespaces()
            raise RuntimeError("boom")
    assert hosts.ns["a"] not in namespaces() and hosts.ns["b"] not in namespaces()
