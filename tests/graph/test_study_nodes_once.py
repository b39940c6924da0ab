"""The main job with its nodes started once (hdd_tools.rostools.managed_graph): each run's bag and scores equal those
of the path that starts fresh nodes per run (graph_runner), bit for bit on every loop topic."""
from __future__ import annotations

import math

import pytest

from hdd_common.topics import CLOCK, LOOP_TOPICS
from hdd_tools.bag import open_bag
from hdd_tools.experiments.study import run_study, study_configs


def same_scores(a: dict, b: dict) -> bool:
    """Equal but for the bag's path, NaN equal to NaN (a metric that does not apply)."""
    return a.keys() == b.keys() and all(
        x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))
        for x, y in ((a[k], b[k]) for k in a if k != "bag"))


def test_runs_through_nodes_started_once_equal_runs_through_fresh_nodes(ros_domain, tmp_path):
    runs = study_configs(["num_samples:=400"])
    # Two laws at one sample time (one node pair, new parameters each run), then another sample time (a new pair).
    te = {float(r.cfg.plant["sample_time"]) for r in runs}
    first = [r for r in runs if float(r.cfg.plant["sample_time"]) == min(te) and r.configuration.name == "paper"][:2]
    other = [r for r in runs if float(r.cfg.plant["sample_time"]) == max(te) and r.configuration.name == "paper"][:1]
    chosen = [*first, *other, first[0]]  # and back to the first configuration on the running pair
    assert len({r.cfg.controller_type for r in first}) == 2 and len(chosen) == 4
    fresh = run_study(tmp_path / "fresh", runs=chosen[:3], force=True, progress=lambda _m: None)
    once = run_study(tmp_path / "once", runs=chosen, force=True, progress=lambda _m: None, nodes_once=True)
    for i, run in enumerate(chosen):
        j = i if i < 3 else 0
        assert same_scores(once[i], fresh[j]), (run.name, once[i], fresh[j])
        a = open_bag(tmp_path / "fresh" / "runs" / chosen[j].name / "bag")
        b = open_bag(tmp_path / "once" / "runs" / run.name / "bag")
        for topic in (*LOOP_TOPICS, CLOCK):
            # Every message byte for byte (their stamps are simulated time). Not the log and publish times: the
            # recorder's clock follows /clock as it arrives, beside the other topics, and publish times are wall time.
            assert list(a.raw(topic).data) == list(b.raw(topic).data), f"{run.name} {topic}"
    fresh_info = (tmp_path / "fresh" / "runs" / chosen[0].name / "run_info.json").read_text()
    assert (tmp_path / "once" / "runs" / chosen[0].name / "run_info.json").read_text() == fresh_info


def test_a_commander_that_appeared_while_the_nodes_were_up_is_refused_at_the_next_run(ros_domain, tmp_path):
    """The nodes have been up for longer than fault.discovery_wait when a rogue commander joins the domain between two
    runs: the next run is refused (the plant stops on the guard's fault, exit code 4) and not one rogue command is
    applied; once the rogue has left, the same nodes run the same run again, with the same bag as before."""
    from hdd_tools.bag import read_series
    from hdd_tools.rostools.graph_runner import RunFailed
    from hdd_tools.rostools.managed_graph import ManagedGraph

    from test_rogue import ROGUE_U, Rogue, applied, faults

    run = next(r for r in study_configs(["num_samples:=400"])
               if r.cfg.controller_type == "pd" and float(r.cfg.plant["sample_time"]) == 5e-5)
    with ManagedGraph(tmp_path / "nodes", timeout=120) as graph:
        graph.run(run.cfg, tmp_path / "before")
        rogue = Rogue(tmp_path, "commander", ROGUE_U)  # returns once it is up
        try:
            with pytest.raises(RunFailed) as failed:
                graph.run(run.cfg, tmp_path / "rogue")
        finally:
            rogue.stop()
        assert failed.value.exit_codes.get("plant") == 4, failed.value
        bag = tmp_path / "rogue" / "bag"
        events = faults(bag, "hdd_plant", guard_only=True)
        assert events and events[0].action == "stop", events
        # Both seen at once before sample 0 (several_publishers), or the rogue's writer matched after the start and
        # was refused at its first command (second_publisher).
        assert events[0].kind in ("several_publishers", "second_publisher"), events[0]
        labels = " ".join(events[0].publishers)
        assert "/rogue_commander gid=" in labels and "/hdd_controller gid=" in labels, labels
        _k, u = applied(read_series(bag))
        assert not (u == ROGUE_U).any(), "a rogue command was applied"
        graph.run(run.cfg, tmp_path / "after")
    a, b = open_bag(tmp_path / "before" / "bag"), open_bag(tmp_path / "after" / "bag")
    for topic in (*LOOP_TOPICS, CLOCK):
        assert list(a.raw(topic).data) == list(b.raw(topic).data), topic
