"""One run of the plant node without ROS (hdd_plant_pkg.plant_run): which command is applied, what a look at the
commanders leads to, and the drain's order, driven by hand-made commands, verdicts and phases."""
from __future__ import annotations

import math

from hdd_common.commander_guard import (ABSENT, NAMING_TIMEOUT, RESTART_NAMING_TIMEOUT, SECOND, TRUSTED, Publisher,
                                        Verdict)
from hdd_common.loop_supervision import EXIT_FAULT_COMPLETE
from hdd_plant_pkg.plant_run import (ACCEPT_RESTART, APPLY, CONTROLLER_LEFT, IGNORE, INPUTS_MISMATCH,
                                     SAMPLE_TIME_MISMATCH, SILENT_CONTROLLER_DRAIN, STALE, PlantRun,
                                     commanders_allow_start, commanders_look, drain_plan, naming_timeout,
                                     trusted_again)
from hdd_plant_pkg.supervisor import FAULT_HOLD, RUNNING, WAITING, Phase, PlantSupervisor

UNTRUSTED_HOLD = Phase.UNTRUSTED_HOLD

CONTROLLER = Publisher("hdd_controller", "/", "01.0f.aa")
RESTARTED = Publisher("hdd_controller", "/", "01.0f.bb")


def plant_run(**kw) -> PlantRun:
    args = dict(sample_time=1e-4, plant_inputs=1, safe_action="hold", limit=10.0)
    args.update(kw)
    return PlantRun(**args)


def supervisor(phase: Phase) -> PlantSupervisor:
    sup = PlantSupervisor(0.5, 30.0, 10.0, 3.5, 100.0)
    sup.begin(100.0)
    sup.phase = phase
    return sup


def test_only_the_command_for_the_awaited_sample_is_applied():
    run = plant_run()
    assert run.judge_order(5, RUNNING, 5, 1e-4, ()) == APPLY
    assert run.judge_order(5, FAULT_HOLD, 5, 1e-4, ()) == APPLY  # the controller answers again
    assert run.judge_order(5, RUNNING, 6, 1e-4, ()) == IGNORE  # early
    assert run.judge_order(5, RUNNING, 4, 1e-4, ()) == STALE  # already run: a controller catching up
    assert run.judge_order(0, WAITING, 0, 1e-4, ()) == IGNORE  # before the start
    assert run.judge_order(5, UNTRUSTED_HOLD, 5, 1e-4, ()) == IGNORE
    assert run.ignored == 4


def test_a_mismatch_stops_once_started_whatever_the_sample():
    run = plant_run(plant_inputs=1)
    assert run.judge_order(5, RUNNING, 2, 2e-4, ()) == SAMPLE_TIME_MISMATCH
    assert run.judge_order(5, RUNNING, 5, 1e-4, (0.1, 0.2)) == INPUTS_MISMATCH
    assert run.judge_order(0, WAITING, 0, 2e-4, ()) == IGNORE  # not started: nothing is compared yet
    assert plant_run(plant_inputs=2).judge_order(5, RUNNING, 5, 1e-4, (0.1, 0.2)) == APPLY
    assert run.ignored == 1


def test_a_bad_command_is_refused_and_the_safe_command_is_the_last_good_one_or_zero():
    run = plant_run(limit=10.0)
    assert run.bad_command(3.0, ()) is None and run.last_u == 3.0
    assert run.bad_command(10.0, ()) is None  # at the limit: applied
    assert run.bad_command(10.5, ()) == 10.5
    assert math.isnan(run.bad_command(math.nan, ()))
    assert run.bad_command(1.0, (1.0, math.inf)) == math.inf  # the first refused one of the sub-commands
    assert (run.refused, run.last_u, run.safe_u()) == (3, 10.0, 10.0)
    run.safe_action = "zero"
    assert run.safe_u() == 0.0


def test_a_restart_accepted_is_told_once_when_the_controller_answers_again():
    run = plant_run()
    run.controller_silent = True
    run.replacement = ("publisher_replaced: ...", ["a", "b"])
    assert run.leave_fault() == ("publisher_replaced: ...", ["a", "b"])
    assert run.leave_fault() == ("", []) and not run.controller_silent
    assert run.end_code() == 0
    run.fault_events = 1
    assert run.end_code() == EXIT_FAULT_COMPLETE


def test_a_controller_that_left_pauses_the_run_unless_a_measurement_rogue_is_there():
    left = Verdict(ABSENT, CONTROLLER)
    sup = supervisor(RUNNING)
    asked = []

    def rogue(answer: bool):
        def look() -> bool:
            asked.append(answer)
            return answer
        return look

    assert commanders_look(left, sup, True, False, 0, rogue(False)) == CONTROLLER_LEFT
    assert commanders_look(left, sup, True, False, 0, rogue(True)) == ""  # stopped on a rogue: a fault
    assert commanders_look(left, sup, False, False, 0, rogue(False)) == ""  # restarts not accepted
    assert commanders_look(left, sup, True, True, 0, rogue(False)) == ""  # composed: the graph says nothing
    assert commanders_look(left, sup, True, False, 1, rogue(False)) == ""  # a writer still matched (killed)
    assert commanders_look(left, supervisor(WAITING), True, False, 0, rogue(False)) == ""
    assert asked == [False, True]  # the graph is only listed when the rest says the controller left


def test_a_newcomer_alone_in_fault_hold_is_taken_as_the_restart():
    newcomer = Verdict(SECOND, CONTROLLER, (RESTARTED,))
    never = lambda: False  # noqa: E731
    assert commanders_look(newcomer, supervisor(FAULT_HOLD), True, False, 2, never) == ACCEPT_RESTART
    assert commanders_look(newcomer, supervisor(RUNNING), True, False, 2, never) == ""  # not silent: a rogue
    assert commanders_look(newcomer, supervisor(FAULT_HOLD), False, False, 2, never) == ""
    unlisted = Verdict(SECOND, CONTROLLER, (RESTARTED,), unlisted=1)
    assert commanders_look(unlisted, supervisor(FAULT_HOLD), True, False, 3, never) == ""
    assert naming_timeout(supervisor(FAULT_HOLD), True, CONTROLLER) == RESTART_NAMING_TIMEOUT
    assert naming_timeout(supervisor(RUNNING), True, CONTROLLER) == NAMING_TIMEOUT
    assert naming_timeout(supervisor(FAULT_HOLD), True, None) == NAMING_TIMEOUT


def test_trust_again_and_the_start_need_the_trusted_commander_alone():
    sup = supervisor(RUNNING)
    assert not trusted_again(Verdict(TRUSTED, CONTROLLER), sup)  # never untrusted: nothing to tell
    sup.distrust(101.0, 7, 0.5)
    assert trusted_again(Verdict(TRUSTED, CONTROLLER), sup)
    assert not commanders_allow_start(sup, False, CONTROLLER)
    assert commanders_allow_start(sup, True, None)  # composed: the in-process controller
    assert not commanders_allow_start(supervisor(WAITING), False, None)
    assert commanders_allow_start(supervisor(WAITING), False, CONTROLLER)


def test_the_drain_puts_a_silent_controllers_reader_first_and_bounds_it():
    state, clock, meas = object(), object(), object()
    assert drain_plan(state, clock, meas, False, False) == ([state, clock], None)
    assert drain_plan(state, clock, meas, False, True) == ([state, clock, meas], None)
    assert drain_plan(state, clock, meas, True, True) == ([meas, state, clock], {id(meas): SILENT_CONTROLLER_DRAIN})
    assert drain_plan(state, clock, meas, True, False) == ([state, clock], {id(meas): SILENT_CONTROLLER_DRAIN})
