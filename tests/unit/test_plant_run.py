"""One run of the plant node without ROS (hdd_plant_pkg.plant_run): which command is applied, what a fault or a
look at the commanders leads to, and the drain's order, driven by hand-made commands, verdicts, phases and times."""
from __future__ import annotations

import math

from hdd_common.commander_guard import (ABSENT, NAMING_TIMEOUT, RESTART_NAMING_TIMEOUT, SECOND, TRUSTED, Publisher,
                                        Verdict)
from hdd_common.loop_supervision import EXIT_FAULT_COMPLETE, EXIT_FAULT_STOP, EXIT_NO_PEER
from hdd_plant_pkg.plant_run import (ACCEPT_RESTART, APPLY, CONTROLLER_LEFT, FAULT_STEPS, IGNORE, INPUTS_MISMATCH,
                                     SAMPLE_TIME_MISMATCH, SILENT_CONTROLLER_DRAIN, STALE, UNTRUSTED_STEPS, Advance,
                                     Fault, Finish, Log, PlantRun, Resend, StartHold, StopHold,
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


def test_a_command_timeout_stops_or_holds_and_an_answer_ends_the_hold():
    run, sup = plant_run(safe_action="stop"), supervisor(RUNNING)
    detail = "no command for sample 17 within command_timeout = 0.5 s"
    assert run.command_timeout(sup, 101.0, 17) == [Fault("command_timeout", "stop", detail),
                                                   Finish(EXIT_FAULT_STOP, detail)]
    assert sup.phase is RUNNING and run.controller_silent
    run = plant_run()
    assert run.command_timeout(sup, 101.0, 17) == [Fault("command_timeout", "hold", detail), StartHold(FAULT_STEPS)]
    assert sup.phase is FAULT_HOLD and sup.fault_k0 == 17
    run.replacement = ("publisher_replaced: p", ["a", "b"])  # an accepted restart, told when it answers
    assert run.answered_in_fault(sup, 20) == [
        StopHold(FAULT_STEPS), Fault("controller_resumed", "resume", "controller answers again; samples 17..19 ran "
                                     "with the safe command (hold); publisher_replaced: p", ["a", "b"])]
    assert sup.phase is RUNNING and not run.controller_silent and run.replacement is None
    assert run.end_code() == 0
    run.fault_events = 1
    assert run.end_code() == EXIT_FAULT_COMPLETE


def test_a_hold_advances_one_sample_per_tick_until_the_recovery_timeout():
    run, sup = plant_run(), supervisor(RUNNING)
    run.last_u = 0.25
    run.command_timeout(sup, 101.0, 17)
    assert run.hold_tick(sup, FAULT_STEPS, 101.01) == [Advance(0.25)]
    sup.stale_command(101.02)  # a controller catching up: no step for command_timeout
    assert run.hold_tick(sup, FAULT_STEPS, 101.03) == []
    detail = "no controller since sample 17 within fault.recovery_timeout = 10 s"
    assert run.hold_tick(sup, FAULT_STEPS, 120.0) == [Fault("recovery_timeout", "stop", detail),
                                                       Finish(EXIT_FAULT_STOP, detail)]
    assert run.hold_tick(sup, UNTRUSTED_STEPS, 120.0) == []  # not in an untrusted hold


def test_an_untrusted_commander_is_refused_composed_stops_or_holds_until_trusted_again():
    second = Verdict(SECOND, CONTROLLER, (RESTARTED,))
    detail = second.detail("/hdd/command")
    refused = plant_run().untrusted(supervisor(RUNNING), second, 101.0, 7, True, "stop")
    assert refused == [Fault(SECOND, "refuse", detail + "; outside publishers cannot reach this plant (loop topics "
                             "intra-process)", second.publishers(), harmless=True)]
    assert plant_run().untrusted(supervisor(RUNNING), second, 101.0, 7, False, "stop") == [
        Fault(SECOND, "stop", detail, second.publishers()),
        Finish(EXIT_FAULT_STOP, f"{detail}; stopped (fault.commander_action = stop)")]
    run, sup = plant_run(), supervisor(RUNNING)
    run.last_u = 0.25
    held = run.untrusted(sup, second, 101.0, 7, False, "hold")
    assert held == [StartHold(UNTRUSTED_STEPS), Fault(SECOND, "hold", f"{detail}; every command refused, u = 0.25 V "
                                                      "held until the trusted commander is alone", second.publishers())]
    assert run.hold_tick(sup, UNTRUSTED_STEPS, 101.05) == [Advance(0.25)]
    again = run.trusted_again(sup, Verdict(TRUSTED, CONTROLLER), 9)
    assert again[0] == StopHold(UNTRUSTED_STEPS) and again[2] == Advance(0.25) and sup.phase is RUNNING
    assert "samples 7..8 ran with u = 0.25 V held" in again[1].detail
    fault_sup = supervisor(FAULT_HOLD)  # untrusted in fault hold: its own steps go on
    assert not any(isinstance(e, StartHold) for e in run.untrusted(fault_sup, second, 101.0, 7, False, "hold"))


def test_a_controller_that_left_pauses_time_and_a_new_one_resumes_or_the_run_stops():
    run, sup = plant_run(), supervisor(RUNNING)
    effects = run.controller_left(sup, 110.0, 42, ["/hdd_controller gid=01.0f.aa"])
    assert effects[:2] == [StopHold(FAULT_STEPS), StopHold(UNTRUSTED_STEPS)] and sup.paused
    assert effects[2].kind == "controller_left" and effects[2].publishers == ["/hdd_controller gid=01.0f.aa"]
    assert run.paused_look(sup, 110.05, False, 42, False, None) == []  # nobody trusted yet
    assert run.paused_look(sup, 110.1, True, 42, False, RESTARTED) == []  # one ready look: not yet
    resumed = run.paused_look(sup, 112.0, True, 42, False, RESTARTED)
    assert resumed == [Fault("controller_resumed", "resume", "a new controller answers from sample 42; simulated "
                             "time was paused at sample 42 for 2.0 s", [RESTARTED.label()], harmless=True),
                       Resend()]
    sup = supervisor(RUNNING)
    run.controller_left(sup, 110.0, 42, [])
    assert isinstance(run.paused_look(sup, 116.0, False, 42, False, None)[0], Log)
    assert run.paused_look(sup, 141.0, False, 42, False, None) == [
        Finish(EXIT_NO_PEER, "no controller on /hdd/command within startup_timeout = 30 s after the controller left "
               "at sample 42")]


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
