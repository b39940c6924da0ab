"""The plant's phases (hdd_plant_pkg.supervisor): waiting, running, fault hold, untrusted hold, paused, done, driven
by hand-written wall times (no ROS, no clock)."""
from __future__ import annotations

import pytest
from hdd_plant_pkg.supervisor import (ADVANCE, COMMAND_TIMEOUT, HANDSHAKE_TIMEOUT, LOG_WAITING, NOTHING,
                                      RECOVERY_TIMEOUT, RESUME, START, STARTUP_TIMEOUT, WAITING_LOG_PERIOD, Phase,
                                      PlantSupervisor, TransitionError)


def supervisor(t0: float = 100.0, **kw) -> PlantSupervisor:
    args = dict(command_timeout=0.5, startup_timeout=30.0, recovery_timeout=10.0, discovery_wait=3.5, t_joined=t0)
    args.update(kw)
    sup = PlantSupervisor(**args)
    sup.begin(t0)
    return sup


def running(t: float = 100.0) -> PlantSupervisor:
    sup = supervisor(t - 4.0)
    sup.waiting_look(t - 0.05, True)
    assert sup.waiting_look(t, True) == START
    return sup


def test_starts_on_the_second_ready_look_once_the_discovery_wait_is_over():
    sup = supervisor()
    assert sup.phase is Phase.WAITING and not sup.started
    assert sup.waiting_look(101.0, True) == NOTHING  # ready, but discovery_wait (3.5 s) not over
    assert sup.waiting_look(103.6, True) == NOTHING  # first ready look after it
    assert sup.waiting_look(103.65, False) == NOTHING  # not ready: the count starts again
    assert sup.waiting_look(103.7, True) == NOTHING
    assert sup.waiting_look(103.75, True) == START
    assert sup.phase is Phase.RUNNING and sup.t_wait == 103.75


def test_composed_needs_no_discovery_wait_and_an_untrusted_commander_blocks_the_start():
    sup = supervisor(bus_fed=True)
    sup.waiting_look(100.0, True)
    assert sup.waiting_look(100.05, True) == START
    sup = supervisor()
    assert sup.distrust(101.0, 0, 0.0) is False  # before sample 0: no hold steps, the start is held back
    assert sup.phase is Phase.WAITING and sup.untrusted
    for t in (104.0, 104.05, 104.1):
        assert sup.waiting_look(t, True) == NOTHING
    assert sup.trust_again() is False
    sup.waiting_look(104.15, True)
    assert sup.waiting_look(104.2, True) == START


def test_waiting_says_so_every_period_then_gives_up_after_startup_timeout():
    sup = supervisor()
    assert sup.waiting_look(100.1, False) == NOTHING
    assert sup.waiting_look(100.0 + WAITING_LOG_PERIOD, False) == LOG_WAITING
    assert sup.waiting_look(100.1 + WAITING_LOG_PERIOD, False) == NOTHING
    assert sup.waiting_look(130.01, False) == STARTUP_TIMEOUT


def test_no_fault_before_sample_0_is_answered_only_the_handshake_timeout():
    sup = running()
    assert sup.running_look(100.4, 0) == NOTHING
    assert sup.running_look(101.0, 0) == NOTHING  # slower than command_timeout at sample 0: no fault
    assert sup.running_look(130.01, 0) == HANDSHAKE_TIMEOUT


def test_command_timeout_fault_hold_advances_and_a_command_ends_it():
    sup = running()
    sup.advanced(100.2)
    assert sup.running_look(100.7, 5) == NOTHING  # exactly command_timeout: not yet
    assert sup.running_look(100.71, 5) == COMMAND_TIMEOUT
    sup.enter_fault(100.71, 5)
    assert sup.phase is Phase.FAULT_HOLD and sup.in_fault
    assert sup.running_look(102.0, 5) == NOTHING  # the fault's own steps run now
    assert sup.fault_look(100.72) == ADVANCE
    assert sup.answered() == 5 and sup.phase is Phase.RUNNING
    assert sup.answered() is None  # not in fault: nothing to leave


def test_fault_hold_stops_after_recovery_timeout_and_a_catching_up_controller_pushes_it_on():
    sup = running()
    sup.enter_fault(101.0, 7)
    sup.stale_command(108.0)  # a restarted controller answers samples already run with the safe command
    assert sup.fault_look(108.2) == NOTHING  # steps paused for command_timeout
    assert sup.fault_since == 108.2 - 10.0 / 2  # and the recovery bound pushed on (half of it left)
    assert sup.fault_look(108.6) == ADVANCE
    assert sup.fault_look(113.2) == ADVANCE
    assert sup.fault_look(113.21) == RECOVERY_TIMEOUT


def test_untrusted_hold_advances_the_held_command_until_trusted_again_or_recovery_timeout():
    sup = running()
    assert sup.distrust(101.0, 12, 0.25) is True
    assert sup.phase is Phase.UNTRUSTED_HOLD and sup.held_u == 0.25 and sup.untrusted_k0 == 12
    assert sup.distrust(101.5, 13, 0.0) is False and sup.held_u == 0.25  # the same hold goes on
    sup.refused_untrusted()
    sup.refused_untrusted()
    assert sup.untrusted_refused == 2
    assert sup.running_look(105.0, 13) == NOTHING  # no command timeout while the hold advances
    assert sup.untrusted_look(105.0) == ADVANCE
    assert sup.trust_again() is True and sup.phase is Phase.RUNNING
    sup.distrust(120.0, 20, 0.1)
    assert sup.untrusted_look(130.01) == RECOVERY_TIMEOUT


def test_untrusted_during_a_fault_hold_stays_in_the_fault_hold():
    sup = running()
    sup.enter_fault(101.0, 3)
    assert sup.distrust(101.1, 4, 0.0) is False  # the fault's steps go on; commands refused meanwhile
    assert sup.phase is Phase.FAULT_HOLD and sup.untrusted
    assert sup.untrusted_look(101.2) == NOTHING
    assert sup.trust_again() is False and sup.phase is Phase.FAULT_HOLD


def test_a_controller_that_left_pauses_until_a_new_one_is_ready_or_startup_timeout():
    sup = running()
    assert sup.controller_left(101.0, 40) is None and sup.paused and sup.left_k == 40
    assert sup.running_look(110.0, 40) == NOTHING and sup.fault_look(110.0) == NOTHING  # time stands still
    assert sup.paused_look(102.0, True) == NOTHING
    assert sup.paused_look(102.05, True) == RESUME
    assert sup.phase is Phase.RUNNING and sup.t_wait == 102.05
    sup.enter_fault(103.0, 41)
    assert sup.controller_left(103.5, 45) == 41  # left during a fault hold: its samples are named
    assert sup.fault_since is None
    assert sup.paused_look(103.5 + WAITING_LOG_PERIOD, False) == LOG_WAITING
    assert sup.paused_look(133.51, False) == STARTUP_TIMEOUT


def test_done_is_final_and_a_wrong_transition_is_a_bug():
    sup = supervisor()
    with pytest.raises(TransitionError):
        sup.enter_fault(100.0, 0)  # waiting -> fault hold: not a phase change the plant makes
    sup.finish()
    sup.finish()  # (the same phase again is no change)
    assert sup.done
    with pytest.raises(TransitionError):
        sup.waiting_look(200.0, True) and sup.waiting_look(200.05, True)  # no start out of done
