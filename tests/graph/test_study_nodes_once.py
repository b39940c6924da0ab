"""The main job with its nodes started once (hdd_tools.rostools.managed_graph): each run's bag and scores equal those
of the path that starts fresh nodes per run (graph_runner), bit for bit on every loop topic."""
from __future__ import annotations

import math

import numpy as np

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


def test_a_commander_that_joins_while_the_nodes_are_up_is_refused_and_never_commands(ros_domain, tmp_path):
    """The nodes have been up for longer than fault.discovery_wait when a rogue commander joins the domain between two
    runs and stays. The runs go on: a run that ends before the plant has discovered it ends as without it (its
    writer is not matched: not one of its commands reaches the plant), and the run going on then is refused (the
    plant stops on the guard's fault, exit code 4), before sample 0 or at the rogue's first command. Once the rogue
    has left, the same nodes run the same run again, with the same bag as before."""
    from hdd_tools.bag import read_series
    from hdd_tools.rostools.graph_runner import RunFailed
    from hdd_tools.rostools.managed_graph import ManagedGraph

    from test_rogue import ROGUE_U, Rogue, faults

    run = next(r for r in study_configs(["num_samples:=400"])
               if r.cfg.controller_type == "pd" and float(r.cfg.plant["sample_time"]) == 5e-5)
    with ManagedGraph(tmp_path / "nodes", timeout=120) as graph:
        graph.run(run.cfg, tmp_path / "before")
        rogue = Rogue(tmp_path, "commander", ROGUE_U)  # returns once it is up
        failed, runs = None, 0
        try:
            # Discovery of a new participant takes up to one DDS announcement period (3 s, docs/security.md): a
            # bounded number of runs, each longer than 50 ms, spans it many times over on any machine.
            while failed is None and runs < 100:
                bag = tmp_path / f"rogue{runs}" / "bag"
                try:
                    graph.run(run.cfg, bag.parent)
                except RunFailed as exc:
                    if exc.exit_codes.get("plant") == 4:
                        failed = exc
                    elif "does not hold" not in str(exc):  # the recorder heard the rogue's commands: the bag
                        raise                               # holds more than one per sample
                runs += 1
                state = read_series(bag).get("/hdd/plant_state", {})
                assert not (np.asarray(state.get("u_applied", [])) == ROGUE_U).any(), f"rogue command in run {runs}"
        finally:
            rogue.stop()
        assert failed is not None and failed.exit_codes.get("plant") == 4, (runs, failed)
        events = faults(bag, "hdd_plant", guard_only=True)
        assert events and events[0].action == "stop", events
        # Both seen at once before sample 0 (several_publishers), or the rogue's writer matched after the start and
        # was refused at its first command (second_publisher).
        assert events[0].kind in ("several_publishers", "second_publisher"), events[0]
        labels = " ".join(events[0].publishers)
        assert "/rogue_commander gid=" in labels and "/hdd_controller gid=" in labels, labels
        graph.run(run.cfg, tmp_path / "after")
    a, b = open_bag(tmp_path / "before" / "bag"), open_bag(tmp_path / "after" / "bag")
    for topic in (*LOOP_TOPICS, CLOCK):
        assert list(a.raw(topic).data) == list(b.raw(topic).data), topic
