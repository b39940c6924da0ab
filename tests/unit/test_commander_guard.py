"""The trust rules of hdd_common.commander_guard: who may publish the loop topic a node listens to."""
from __future__ import annotations

from hdd_common.commander_guard import (ABSENT, REPLACED, SECOND, SEVERAL, TRUSTED, Publisher, PublisherGuard,
                                        gid_text)

CONTROLLER = Publisher("hdd_controller", "/", "01.0f.aa")
ROGUE = Publisher("rogue", "/", "01.0f.bb")
SPOOF = Publisher("hdd_controller", "/", "01.0f.cc")  # same name as the controller, another writer
RESTARTED = Publisher("hdd_controller", "/", "01.0f.dd")


def test_first_publisher_alone_is_trusted_and_stays_trusted():
    guard = PublisherGuard()
    assert guard.check([], matched=0).kind == ABSENT and guard.trusted is None
    v = guard.check([CONTROLLER], matched=1)
    assert (v.kind, v.trusted, v.fault) == (TRUSTED, CONTROLLER, False)
    assert guard.check([CONTROLLER, CONTROLLER], matched=1).kind == TRUSTED  # listed twice: one writer


def test_a_second_publisher_is_a_fault_naming_both():
    guard = PublisherGuard()
    guard.check([CONTROLLER], 1)
    v = guard.check([CONTROLLER, ROGUE], 2)
    assert v.kind == SECOND and v.fault and v.trusted == CONTROLLER and v.others == (ROGUE,)
    assert v.publishers() == ["/hdd_controller gid=01.0f.aa", "/rogue gid=01.0f.bb"]
    assert "second publisher on /hdd/command" in v.detail("/hdd/command")
    # the same node name is no credential: another GID is another publisher
    assert guard.check([CONTROLLER, SPOOF], 2).kind == SECOND


def test_a_matched_writer_the_graph_does_not_list_yet_is_a_second_publisher():
    guard = PublisherGuard()
    guard.check([CONTROLLER], 1)
    v = guard.check([CONTROLLER], matched=2)
    assert v.kind == SECOND and v.unlisted == 1 and len(v.publishers()) == 2


def test_the_trusted_one_replaced_is_a_fault_and_nobody_is_not():
    guard = PublisherGuard()
    guard.check([CONTROLLER], 1)
    assert guard.check([], 0).kind == ABSENT
    v = guard.check([SPOOF], 1)
    assert v.kind == REPLACED and v.trusted == CONTROLLER and v.others == (SPOOF,)
    assert guard.check([], matched=1).kind == REPLACED  # a writer matched, not the trusted one, not listed yet


def test_several_before_any_is_trusted_is_a_fault_and_trusts_nobody():
    guard = PublisherGuard()
    v = guard.check([ROGUE, CONTROLLER], 2)
    assert v.kind == SEVERAL and v.trusted is None and set(v.others) == {ROGUE, CONTROLLER}
    assert guard.trusted is None
    assert guard.check([ROGUE], matched=2).kind == SEVERAL  # one listed, two matched
    assert guard.check([], matched=1).kind == ABSENT and guard.trusted is None  # not listed yet: look again
    assert guard.check([CONTROLLER], 1).kind == TRUSTED and guard.trusted == CONTROLLER


def test_accepted_replacement_retires_the_old_one_which_may_linger_in_the_graph():
    guard = PublisherGuard()
    guard.check([CONTROLLER], 1)
    assert guard.check([CONTROLLER, RESTARTED], 2).kind == SECOND
    guard.accept(RESTARTED)
    assert guard.trusted == RESTARTED and CONTROLLER.gid in guard.retired
    # a killed process stays listed and matched until its lease ends: not a rogue
    assert guard.check([CONTROLLER, RESTARTED], 2).kind == TRUSTED
    assert guard.check([RESTARTED], 1).kind == TRUSTED
    assert guard.check([CONTROLLER], 1).kind == ABSENT  # only the retired one: nobody trusted is there
    v = guard.check([CONTROLLER, RESTARTED, ROGUE], 3)
    assert v.kind == SECOND and v.others == (ROGUE,)


def test_verdict_keys_tell_situations_apart_and_gid_text():
    guard = PublisherGuard()
    guard.check([CONTROLLER], 1)
    a, b = guard.check([CONTROLLER, ROGUE], 2), guard.check([CONTROLLER, ROGUE], 2)
    c = guard.check([CONTROLLER, ROGUE, SPOOF], 3)
    assert a.key() == b.key() != c.key()
    assert gid_text([1, 15, 120, 253, 0]) == "01.0f.78.fd.00"


def test_settle_names_waits_until_the_graph_names_the_rogue():
    from types import SimpleNamespace

    from hdd_common.commander_guard import UNKNOWN_NAME, publishers_of, settle_names

    guard = PublisherGuard()
    guard.check([CONTROLLER], 1)
    unnamed = Publisher(UNKNOWN_NAME, "_NODE_NAMESPACE_UNKNOWN_", ROGUE.gid)
    graphs = iter([[CONTROLLER, unnamed], [CONTROLLER, unnamed], [CONTROLLER, ROGUE]])
    now = [0.0]
    v = settle_names(lambda: guard.check(next(graphs), 2), timeout=1.0, sleep=lambda dt: now.__setitem__(0, now[0] + dt),
                     clock=lambda: now[0])
    assert v.kind == SECOND and v.others == (ROGUE,) and v.fully_named
    # never named: gives up at the timeout with the unnamed verdict
    now[0] = 0.0
    v = settle_names(lambda: guard.check([CONTROLLER, unnamed], 2), timeout=0.1,
                     sleep=lambda dt: now.__setitem__(0, now[0] + dt), clock=lambda: now[0])
    assert v.kind == SECOND and not v.fully_named and 0.1 <= now[0] < 0.2
    info = SimpleNamespace(node_name="rogue", node_namespace="/", endpoint_gid=[1, 15, 187])
    assert publishers_of([info]) == [ROGUE]


def test_a_publisher_trusted_before_its_name_was_known_gets_its_name():
    from hdd_common.commander_guard import UNKNOWN_NAME

    guard = PublisherGuard()
    guard.check([Publisher(UNKNOWN_NAME, "_NODE_NAMESPACE_UNKNOWN_", CONTROLLER.gid)], 1)
    assert not guard.trusted.named
    v = guard.check([CONTROLLER, ROGUE], 2)
    assert v.kind == SECOND and v.trusted == CONTROLLER and guard.trusted == CONTROLLER and v.fully_named
