"""The same sweep command on a user's Dask cluster (`dask scheduler` + two `dask worker` processes on localhost)
and on the embedded LocalCluster gives the same results file, bit for bit: on the paper plant and on the HDD
benchmark plant (both parameter sets, the three controllers, PES scores)."""
from __future__ import annotations

import os
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from hdd_tools.experiments.sweep.results import read_results, same_results
from hdd_tools.rostools.processes import terminate

REPO = Path(__file__).resolve().parents[2]
DASK = os.path.join(os.path.dirname(sys.executable), "dask")
SWEEP = ["--seeds", "2", "--inertia-error", "-0.5,0.8", "--gain-scale", "0.9,1.1", "-p", "num_samples:=200",
         "--batch-size", "3", "--no-report", "--no-progress"]
BENCHMARK_SWEEP = ["--scenario", "benchmark", "--plant-variations", "nss_v1_00,nss_v1_14,nss_v2_05", "--seeds", "2",
                   "--revolutions", "4", "--no-report", "--no-progress"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def project_env() -> dict[str, str]:
    """The test's environment with the project's packages on PYTHONPATH, as a user's env.sh shell has them."""
    env = dict(os.environ)
    paths = [str(REPO / p) for p in ("hdd_common", "hdd_plant_pkg", "hdd_controller_pkg", "hdd_tools")]
    env["PYTHONPATH"] = os.pathsep.join([*paths, *filter(None, [env.get("PYTHONPATH")])])
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    return env


@pytest.fixture
def user_cluster(tmp_path: Path) -> Iterator[str]:
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs: list[subprocess.Popen] = []

    def start(name: str, *args: str) -> None:
        log = open(tmp_path / f"{name}.log", "wb")  # closed with the process below
        procs.append(subprocess.Popen([DASK, *args], stdout=log, stderr=subprocess.STDOUT, env=project_env(),
                                      stdin=subprocess.DEVNULL, start_new_session=True))
        log.close()

    try:
        start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")
        for i in (1, 2):
            start(f"worker{i}", "worker", address, "--nthreads", "1", "--nworkers", "1", "--host", "127.0.0.1",
                  "--no-dashboard", "--name", f"worker{i}")
        with Client(address, timeout=120) as client:  # retries until the scheduler listens
            client.wait_for_workers(2, timeout=300)
            assert len(client.scheduler_info()["workers"]) == 2
        yield address
    finally:
        for proc in reversed(procs):
            terminate(proc, 60, group=True)


def run_sweep(*args: str, env: dict[str, str] | None = None, sweep: list[str] = SWEEP) -> subprocess.CompletedProcess:
    out = subprocess.run([sys.executable, str(REPO / "bringup_scripts" / "run_sweep.py"), *sweep, *args],
                         capture_output=True, text=True, timeout=600, env=env or project_env())
    assert out.returncode == 0, out.stderr
    return out


def test_user_cluster_results_equal_the_embedded_run(user_cluster, tmp_path):
    run_sweep("--scheduler", user_cluster, "--out", str(tmp_path / "cluster"))
    env = project_env() | {"DASK_SCHEDULER_ADDRESS": user_cluster}  # the same cluster, found from the environment
    run_sweep("--out", str(tmp_path / "from_env"), env=env)
    run_sweep("--workers", "2", "--out", str(tmp_path / "embedded"))
    cluster, info = read_results(tmp_path / "cluster" / "results.parquet")
    from_env, info_env = read_results(tmp_path / "from_env" / "results.parquet")
    embedded, info_embedded = read_results(tmp_path / "embedded" / "results.parquet")
    assert (info["scheduler"], info["workers"], info["tasks"]) == (user_cluster, 2, 6)
    assert info_env["scheduler"] == user_cluster and info_embedded["scheduler"] == "embedded"
    assert cluster.num_rows == 2 * 2 * 2 * 2
    assert same_results(cluster, embedded) and same_results(from_env, embedded)
    # The benchmark plant on the same cluster: tasks of one seed's variations of a parameter set, other batches
    # (--batch-size 1) on the embedded cluster; the same table.
    run_sweep("--scheduler", user_cluster, "--out", str(tmp_path / "bench_cluster"), sweep=BENCHMARK_SWEEP)
    run_sweep("--workers", "2", "--batch-size", "1", "--out", str(tmp_path / "bench_embedded"), sweep=BENCHMARK_SWEEP)
    bench_cluster, bench_info = read_results(tmp_path / "bench_cluster" / "results.parquet")
    bench_embedded, _ = read_results(tmp_path / "bench_embedded" / "results.parquet")
    assert (bench_info["workers"], bench_info["tasks"]) == (2, 3 * 2 * 2)  # (v1, v2) x 3 controllers x 2 seeds
    assert bench_cluster.num_rows == 3 * 3 * 2
    assert set(bench_cluster.column("controller").to_pylist()) == {"benchmark_baseline", "pd", "rise_nn"}
    assert all(5.0 < x < 12.0 for x in bench_cluster.column("nrpe_3sigma_pct").to_pylist())
    assert same_results(bench_cluster, bench_embedded)


def test_unreachable_scheduler_is_one_line(tmp_path):
    port = free_port()  # nothing listens there
    out = subprocess.run([sys.executable, str(REPO / "bringup_scripts" / "run_sweep.py"), *SWEEP,
                          "--scheduler", f"tcp://127.0.0.1:{port}", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300, env=project_env()
                         | {"DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "3s"})
    assert out.returncode == 2
    errors = [ln for ln in out.stderr.splitlines() if ln.startswith("run_sweep: error:")]
    assert errors and f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}" in errors[0], out.stderr
    assert not (tmp_path / "results.parquet").exists()
