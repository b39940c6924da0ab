"""What plant and controller share (hdd_common.loop_supervision): the exit codes, the fault topic's settings and the
binding to the trusted publisher of a node's input topic over a run and across runs, what a node does about an
untrusted publisher, and the log line of a run-time change."""
from __future__ import annotations

from hdd_common import topics
from hdd_common.commander_guard import ABSENT, REPLACED, SECOND, TRUSTED, UNKNOWN_NAME, Publisher
from hdd_common.commander_guard import Verdict
from hdd_common.loop_supervision import (AUTOSTART, EXIT_FAULT_COMPLETE, EXIT_FAULT_STOP, EXIT_NO_PEER, EXIT_USAGE,
                                         FAULT_DEPTH, FAULT_TOPIC, HOLD, REFUSE, STOP, TrustBinding, applied_text,
                                         trusted_left, untrusted_action)
from hdd_common.node_cli import EXIT_USAGE as CLI_EXIT_USAGE

PLANT = Publisher("hdd_plant", "/", "01.0f.aa")
NEXT_PLANT = Publisher("hdd_plant", "/", "01.0f.bb")
ROGUE = Publisher("rogue", "/", "01.0f.cc")


def test_codes_and_settings_are_the_documented_ones():
    assert (EXIT_USAGE, EXIT_NO_PEER, EXIT_FAULT_STOP, EXIT_FAULT_COMPLETE) == (2, 3, 4, 5)
    assert EXIT_USAGE == CLI_EXIT_USAGE
    assert FAULT_TOPIC == topics.FAULT == "/hdd/fault" and FAULT_DEPTH >= 1000
    assert AUTOSTART.name == "autostart" and AUTOSTART.default is True and AUTOSTART.read_only


def test_looks_again_only_when_the_matched_count_changes_or_a_writer_is_unlisted():
    binding = TrustBinding()
    assert binding.needs_look(1)
    assert binding.check([PLANT], 1).kind == TRUSTED and binding.trusted == PLANT
    assert not binding.needs_look(1) and binding.needs_look(2)
    verdict = binding.check([PLANT], 2)  # a second writer matched, not listed yet
    assert verdict.kind == SECOND and verdict.unlisted == 1
    assert binding.settle(verdict, lambda: verdict, timeout=0.0) is verdict
    assert binding.unsettled and binding.needs_look(2)


def test_settle_waits_for_the_names_of_a_new_fault_and_reports_each_situation_once():
    binding = TrustBinding()
    binding.check([PLANT], 1)
    unnamed = binding.check([PLANT, Publisher(UNKNOWN_NAME, "/", ROGUE.gid)], 2)
    looks = iter([binding.check([PLANT, ROGUE], 2)])
    named = binding.settle(unnamed, lambda: next(looks), timeout=5.0)
    assert named.kind == SECOND and named.others == (ROGUE,) and not binding.unsettled
    assert binding.is_new(named) and not binding.is_new(binding.check([PLANT, ROGUE], 2))


def test_release_lets_the_next_plant_be_trusted_as_at_start_up():
    binding = TrustBinding()
    binding.check([PLANT], 1)
    assert binding.check([], 0).kind == ABSENT  # the trusted plant left the graph
    assert binding.check([NEXT_PLANT], 1).kind == REPLACED  # without a release the next one is a replacement
    binding.release()
    assert binding.trusted is None and binding.needs_look(1) and binding.last is None
    assert binding.check([NEXT_PLANT], 1).kind == TRUSTED and binding.trusted == NEXT_PLANT


def test_an_untrusted_publisher_is_refused_composed_else_stops_or_holds_as_configured():
    assert untrusted_action(True, "stop") == REFUSE and untrusted_action(True, "hold") == REFUSE
    assert untrusted_action(False, "stop") == STOP and untrusted_action(False, "hold") == HOLD


def test_trusted_left_needs_the_trusted_one_unlisted_and_unmatched_on_the_graph():
    assert trusted_left(Verdict(ABSENT, PLANT), 0, False)
    assert not trusted_left(Verdict(ABSENT, PLANT), 1, False)  # killed: still matched until its lease ends
    assert not trusted_left(Verdict(ABSENT, PLANT), 0, True)  # composed
    assert not trusted_left(Verdict(ABSENT, None), 0, False)
    assert not trusted_left(Verdict(TRUSTED, PLANT), 0, False)


def test_applied_text_names_each_change_with_its_value():
    assert applied_text(12, {"pd.kp": 3e7, "fault.safe_action": "zero"}) == (
        "sample 12: applied pd.kp=30000000.0, fault.safe_action='zero'")
