"""The plant node's log lines and fault-event details (hdd_plant_pkg.run_messages), written out by hand: the
graph tests and docs/faults.md read these words."""
from __future__ import annotations

from hdd_common.commander_guard import SECOND, TRUSTED, Publisher, Verdict
from hdd_plant_pkg import run_messages as say
from hdd_plant_pkg.supervisor import PlantSupervisor

CONTROLLER = Publisher("hdd_controller", "/", "01.0f.aa")
ROGUE = Publisher("rogue", "/", "01.0f.bb")


def test_waiting_says_for_what_and_how_long_is_left():
    sup = PlantSupervisor(0.5, 30.0, 10.0, 3.5, 100.0)
    sup.begin(100.0)
    assert say.waiting(sup, 112.4, 0, 30.0, True) == ("waiting for a controller on /hdd/command and a recorder "
                                                      "(startup_timeout: 18 s left)")
    assert say.waiting(sup, 101.0, 0, 30.0, False) == "waiting for a controller on /hdd/command (startup_timeout: 29 s left)"
    sup.waiting_look(101.0, True)
    sup.waiting_look(104.0, True)
    sup.waiting_look(104.05, True)
    sup.controller_left(110.0, 42)
    assert say.waiting(sup, 115.0, 42, 30.0, True) == "paused at sample 42: waiting for a controller on /hdd/command (25 s left)"


def test_the_start_up_and_run_end_lines():
    assert say.no_peer(30.0, True) == "no controller on /hdd/command after 30 s (or no recorder)"
    assert say.no_peer(2.5, False) == "no controller on /hdd/command after 2.5 s"
    assert say.no_handshake(30.0) == "no answer to sample 0 on /hdd/command within startup_timeout = 30 s"
    assert say.sample_time_mismatch(1e-4, 2e-4) == ("sample_time mismatch: plant 0.0001 s, controller 0.0002 s; give "
                                                    "both nodes the same sample_time")
    assert say.inputs_mismatch(2, 1) == ("the controller sends 2 commands per sample (u_inputs), the plant has 1 "
                                         "input(s) per sample: benchmark_baseline needs plant_model:=hdd_benchmark "
                                         "with benchmark.input_rate_factor:=2")
    assert say.run_complete(2000, 2556.4, 282.2, 754.0, 1, 2, 3) == (
        "run complete: 2000 samples, 2556 samples/s, round trip p50 282 us p99 754 us, 1 commands ignored, "
        "2 refused, 3 fault events")


def test_the_fault_details():
    assert say.bad_command(float("nan"), 10.0) == "command u = nan refused (not finite or |u| > 10 u_max)"
    assert say.command_timeout(17, 0.5) == "no command for sample 17 within command_timeout = 0.5 s"
    assert say.controller_resumed(17, 40, "hold", "") == ("controller answers again; samples 17..39 ran with the "
                                                          "safe command (hold)")
    assert say.controller_resumed(17, 40, "zero", "n").endswith("(zero); n")
    assert say.recovery_timeout(say.fault_hold_why(17), 10.0) == ("no controller since sample 17 within "
                                                                  "fault.recovery_timeout = 10 s")
    assert say.recovery_timeout(say.untrusted_hold_why(5), 2.0) == ("commands untrusted since sample 5 for longer "
                                                                    "than fault.recovery_timeout = 2 s")
    assert say.controller_left(40, None, "hold", 30.0) == (
        "the trusted controller left /hdd/command before answering sample 40; simulated time paused, waiting up "
        "to startup_timeout = 30 s for a new controller")
    assert "; samples 17..39 ran with the safe command (hold); simulated" in say.controller_left(40, 17, "hold", 30.0)
    assert say.new_controller(40, 40, 2.04) == ("a new controller answers from sample 40; simulated time was paused "
                                                "at sample 40 for 2.0 s")
    assert say.no_new_controller(30.0, 40) == ("no controller on /hdd/command within startup_timeout = 30 s after "
                                               "the controller left at sample 40")


def test_the_trust_details():
    second = Verdict(SECOND, CONTROLLER, (ROGUE,))
    detail = second.detail("/hdd/command")
    assert say.restart_accepted(second) == (f"publisher_replaced: {detail}; the new one accepted (the trusted one "
                                            "was silent for command_timeout)")
    assert say.untrusted_refused("d") == "d; outside publishers cannot reach this plant (loop topics intra-process)"
    assert say.untrusted_held("d", 0.25) == ("d; every command refused, u = 0.25 V held until the trusted commander "
                                             "is alone")
    sup = PlantSupervisor(0.5, 30.0, 10.0, 3.5, 100.0)
    sup.untrusted_k0, sup.held_u, sup.untrusted_refused = 7, 0.25, 4
    assert say.trusted_again(Verdict(TRUSTED, CONTROLLER), sup, 12) == (
        "only the trusted publisher on /hdd/command: trusted /hdd_controller gid=01.0f.aa; others none again; "
        "samples 7..11 ran with u = 0.25 V held, 4 commands refused")
