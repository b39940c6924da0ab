"""The controller's view of one plant run without ROS (hdd_controller_pkg.measurement_supervisor): the order of
the measurements, refused ones, the plant watch and the words of its events, with hand-written samples and times."""
from __future__ import annotations

import math

from hdd_common.commander_guard import ABSENT, TRUSTED, Publisher, Verdict
from hdd_controller_pkg.measurement_supervisor import (GAP, IN_ORDER, NEW_RUN, PLANT_GONE_TIMEOUT, STALE,
                                                       MeasurementSupervisor)

PLANT = Publisher("hdd_plant", "/", "01.0f.aa")


def test_each_sample_once_in_order_a_gap_restarts_the_law_and_sample_0_is_a_new_run():
    sup = MeasurementSupervisor()
    assert sup.order(7) == IN_ORDER  # the first of a run, whichever it is
    sup.answered(7, 1e-6)
    assert sup.order(8) == IN_ORDER
    assert sup.order(7) == STALE and sup.order(3) == STALE and sup.ignored == 2
    assert sup.order(12) == GAP
    assert sup.restart_at(12) == "samples 8..11 ran without this controller; law restarted at 12"
    assert sup.next_k is None and sup.last_y is None and sup.order(12) == IN_ORDER
    sup.answered(12, 2e-6)
    assert sup.order(0) == NEW_RUN


def test_a_refused_measurement_is_answered_with_zero_first_then_with_the_last_good_one():
    sup = MeasurementSupervisor()
    assert sup.refuse(math.nan) == (None, "zero", "measurement y = nan refused")
    sup.answered(0, 2.5e-6)
    assert sup.refuse(math.inf) == (2.5e-6, "hold", "measurement y = inf refused; the law gets the last good "
                                                    "y = 2.5e-06")
    assert sup.refused == 2


def test_the_plant_watch_waits_for_a_run_and_tells_a_plant_unmatched_for_the_timeout():
    sup = MeasurementSupervisor()
    assert not sup.watched(None) and sup.watched(PLANT)
    sup.answered(4, 0.0)
    assert sup.watched(None) and sup.fault_k == 5  # found between measurements: acts from the next
    assert not sup.plant_unmatched(10.0, 0)  # first look: counts from here
    assert not sup.plant_unmatched(10.0 + PLANT_GONE_TIMEOUT, 0)
    assert sup.plant_unmatched(10.01 + PLANT_GONE_TIMEOUT, 0)
    assert not sup.plant_unmatched(20.0, 1) and not sup.plant_unmatched(20.0 + PLANT_GONE_TIMEOUT, 0)


def test_trust_left_distrusted_and_trusted_again():
    sup = MeasurementSupervisor()
    left = Verdict(ABSENT, PLANT)
    assert sup.plant_left(left, 0, False)
    assert not sup.plant_left(left, 1, False) and not sup.plant_left(left, 0, True)
    assert not sup.plant_left(Verdict(ABSENT, None), 0, False)  # none trusted yet: nobody left
    sup.fault_k = 9
    sup.distrust()
    sup.fault_k = 12
    sup.distrust()
    assert sup.untrusted_k0 == 9 and not sup.plant_left(left, 0, False)  # untrusted: the rogue's business
    sup.measurements_untrusted = 3
    assert sup.trust_again(Verdict(TRUSTED, PLANT)) == (
        "only the trusted publisher on /hdd/measurement: trusted /hdd_plant gid=01.0f.aa; others none again; "
        "3 measurements answered with the held command")
    assert sup.untrusted_k0 is None


def test_the_words_of_a_run_gone_and_of_the_stop():
    sup = MeasurementSupervisor()
    assert sup.gone_text("no plant") == ("no plant before its first sample; 0 measurements ignored, 0 refused; the "
                                         "next plant's run starts the law from its initial state")
    assert sup.last_run() is None
    assert sup.stopped_text(None) == "[hdd_controller] stopped before its first sample: 0 measurements ignored, 0 refused"
    assert sup.stopped_text((40, 1, 2)) == ("[hdd_controller] stopped at sample 40: 1 measurements ignored, 2 refused "
                                            "(in the last plant run; none since)")
    sup.answered(40, 0.0)
    sup.ignored = 1
    assert sup.gone_text("the trusted plant left /hdd/measurement").startswith(
        "the trusted plant left /hdd/measurement after sample 40; 1 measurements ignored")
    assert sup.last_run() == (41, 1, 0)
    assert sup.stopped_text((40, 1, 2)) == "[hdd_controller] stopped at sample 41: 1 measurements ignored, 0 refused"
