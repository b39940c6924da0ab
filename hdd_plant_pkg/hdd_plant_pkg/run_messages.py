"""What the plant node logs and writes in its fault events (ROS-free): one function per situation of
docs/faults.md, so that the node only says which one happened."""
from __future__ import annotations

from hdd_common import topics
from hdd_common.commander_guard import Verdict

from hdd_plant_pkg.supervisor import PlantSupervisor

COMMAND = topics.COMMAND


def waiting(sup: PlantSupervisor, now: float, k: int, startup_timeout: float, wait_for_recorder: bool) -> str:
    """What the plant waits for (said at once and every WAITING_LOG_PERIOD: a plant alone is not hung)."""
    if sup.paused and sup.left_since is not None:  # (paused: always set)
        left = startup_timeout - (now - sup.left_since)
        return f"paused at sample {k}: waiting for a controller on {COMMAND} ({left:.0f} s left)"
    left = startup_timeout - (now - sup.t_wait)
    return (f"waiting for a controller on {COMMAND}" + (" and a recorder" if wait_for_recorder else "")
            + f" (startup_timeout: {left:.0f} s left)")


def no_peer(startup_timeout: float, wait_for_recorder: bool) -> str:
    return (f"no controller on {COMMAND} after {startup_timeout:g} s"
            + (" (or no recorder)" if wait_for_recorder else ""))


def no_handshake(startup_timeout: float) -> str:
    return f"no answer to sample 0 on {COMMAND} within startup_timeout = {startup_timeout:g} s"


def sample_time_mismatch(plant: float, controller: float) -> str:
    return (f"sample_time mismatch: plant {plant:g} s, controller {controller:g} s; give both nodes the same "
            "sample_time")


def inputs_mismatch(sent: int, plant_inputs: int) -> str:
    return (f"the controller sends {sent} commands per sample (u_inputs), the plant has {plant_inputs} input(s) "
            "per sample: benchmark_baseline needs plant_model:=hdd_benchmark with benchmark.input_rate_factor:=2")


def bad_command(bad: float, command_limit: float) -> str:
    return f"command u = {bad!r} refused (not finite or |u| > {command_limit:g} u_max)"


def run_complete(k: int, rate: float, p50: float, p99: float, ignored: int, refused: int, fault_events: int) -> str:
    return (f"run complete: {k} samples, {rate:.0f} samples/s, round trip p50 {p50:.0f} us p99 {p99:.0f} us, "
            f"{ignored} commands ignored, {refused} refused, {fault_events} fault events")


def command_timeout(k: int, timeout: float) -> str:
    return f"no command for sample {k} within command_timeout = {timeout:g} s"


def controller_resumed(fault_k0: int, k: int, safe_action: str, note: str) -> str:
    return (f"controller answers again; samples {fault_k0}..{k - 1} ran with the safe command ({safe_action})"
            + (f"; {note}" if note else ""))


def recovery_timeout(why: str, timeout: float) -> str:
    """``why`` opens the detail: fault_hold_why or untrusted_hold_why."""
    return f"{why} fault.recovery_timeout = {timeout:g} s"


def fault_hold_why(fault_k0: int) -> str:
    return f"no controller since sample {fault_k0} within"


def untrusted_hold_why(untrusted_k0: int) -> str:
    return f"commands untrusted since sample {untrusted_k0} for longer than"


def controller_left(k: int, fault_k0: int | None, safe_action: str, startup_timeout: float) -> str:
    ran_safe = (f"; samples {fault_k0}..{k - 1} ran with the safe command ({safe_action})"
                if fault_k0 is not None else "")
    return (f"the trusted controller left {COMMAND} before answering sample {k}{ran_safe}; simulated time paused, "
            f"waiting up to startup_timeout = {startup_timeout:g} s for a new controller")


def new_controller(k: int, paused_at: int, paused_for: float) -> str:
    return (f"a new controller answers from sample {k}; simulated time was paused at sample {paused_at} for "
            f"{paused_for:.1f} s")


def no_new_controller(startup_timeout: float, paused_at: int) -> str:
    return (f"no controller on {COMMAND} within startup_timeout = {startup_timeout:g} s after the controller left "
            f"at sample {paused_at}")


def restart_accepted(verdict: Verdict) -> str:
    return (f"publisher_replaced: {verdict.detail(COMMAND)}; the new one accepted (the trusted one was silent for "
            "command_timeout)")


def untrusted_refused(detail: str) -> str:
    return detail + "; outside publishers cannot reach this plant (loop topics intra-process)"


def untrusted_held(detail: str, held_u: float) -> str:
    return f"{detail}; every command refused, u = {held_u:g} V held until the trusted commander is alone"


def trusted_again(verdict: Verdict, sup: PlantSupervisor, k: int) -> str:
    return (f"{verdict.detail(COMMAND)} again; samples {sup.untrusted_k0}..{k - 1} ran with u = {sup.held_u:g} V "
            f"held, {sup.untrusted_refused} commands refused")
