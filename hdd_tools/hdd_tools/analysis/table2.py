"""The paper's Table 2: its values, its 32 cells (4 scenarios x 2 controllers x 4 metrics) and how each of our
scores maps onto a cell -- the one definition the scorer, the study and the tuning report use (no rclpy here).

Every Table 2 metric is lower-is-better. Settling and recovery are in ms, overshoot in %, max |u| in V, E = sum |u_k|
on the paper's 50 us grid (a study run at Te/10 stores it as ``energy_50us``).
"""
from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

# Table 2 of the paper: settling (recovery for disturbance) [ms], overshoot [%], max |u|, E.
PAPER_TABLE2: dict[str, dict[str, dict[str, float]]] = {
    "sine": {
        "pd": {"settling_ms": 2.85, "overshoot_pct": 40.0, "max_abs_u": 3.0, "energy": 311.0},
        "rise_nn": {"settling_ms": 1.62, "overshoot_pct": 25.0, "max_abs_u": 3.0, "energy": 538.0},
    },
    "step": {
        "pd": {"settling_ms": 5.55, "overshoot_pct": 50.0, "max_abs_u": 3.0, "energy": 303.0},
        "rise_nn": {"settling_ms": 2.33, "overshoot_pct": 1.5, "max_abs_u": 1.07, "energy": 43.44},
    },
    "disturbance": {
        "pd": {"recovery_ms": 3.2, "overshoot_pct": 9.5, "max_abs_u": 3.0, "energy": 384.0},
        "rise_nn": {"recovery_ms": 2.7, "overshoot_pct": 15.0, "max_abs_u": 1.5, "energy": 120.0},
    },
    "inertia": {  # 80 % inertia error
        "pd": {"settling_ms": 9.8, "overshoot_pct": 62.0, "max_abs_u": 3.0, "energy": 483.0},
        "rise_nn": {"settling_ms": 5.6, "overshoot_pct": 15.0, "max_abs_u": 1.5, "energy": 77.66},
    },
}
CONTROLLERS = ("pd", "rise_nn")
CONTROLLER_NAMES = {"pd": "PD", "rise_nn": "RISE-NN"}
PAPER_U_MAX = 3.0  # the actuator limit of every Table 2 run
DIFFERS = 0.10  # a cell "differs" when ours is more than 10 % away from the paper's value


@dataclass(frozen=True)
class Row:
    """One metric row of Table 2: its label, our score key and the paper's key."""

    label: str
    key: str
    paper_key: str

    def ours(self, score: Mapping[str, Any]) -> float | None:
        """Our value of this row in a score dict; E on the 50 us grid when the study stored it so."""
        key = "energy_50us" if self.key == "energy" and "energy_50us" in score else self.key
        value = score.get(key)
        return None if value is None else float(value)


_SETTLING = Row("settling time 5 % [ms]", "settling_ms", "settling_ms")
_OVERSHOOT = Row("max overshoot [%]", "overshoot_pct", "overshoot_pct")
_MAX_U = Row("max abs u [V]", "max_abs_u", "max_abs_u")
_ENERGY = Row("energy E", "energy", "energy")
# Scenario -> its four rows. The disturbance row's "overshoot" is the head's peak deviation after the impulse.
ROWS: dict[str, tuple[Row, ...]] = {
    "sine": (Row("settling time (abs e1 < 5 % of A) [ms]", "settling_ms", "settling_ms"),
             Row("max overshoot (peak abs e1 after 1 period, % of A)", "overshoot_pct", "overshoot_pct"),
             _MAX_U, _ENERGY),
    "step": (_SETTLING, _OVERSHOOT, _MAX_U, _ENERGY),
    "disturbance": (Row("recovery time [ms]", "recovery_ms", "recovery_ms"),
                    Row("peak after impulse [% of step]", "disturbance_peak_pct", "overshoot_pct"),
                    _MAX_U, _ENERGY),
    "inertia": (_SETTLING, _OVERSHOOT, _MAX_U, _ENERGY),
}
# Scenarios beyond the paper that are read with another scenario's rows (no paper values).
ROWS_LIKE = {"inertia_minus": "step", "fast_track": "sine"}


@dataclass(frozen=True)
class Cell:
    """One of the 32 cells: (scenario, controller, row) and the paper's value."""

    scenario: str
    controller: str
    row: Row
    paper: float

    @property
    def can_fail(self) -> bool:
        """False for a max abs u cell whose paper value is the actuator limit: every run meets it."""
        return not (self.row.key == "max_abs_u" and self.paper >= PAPER_U_MAX)


def rows_of(scenario: str) -> tuple[Row, ...]:
    """The Table 2 rows a scenario is read with (its own, or those of the scenario it is like)."""
    return ROWS[ROWS_LIKE.get(scenario, scenario)]


def paper_value(scenario: str, controller: str, row: Row) -> float | None:
    """The paper's value of a cell, None outside Table 2."""
    return PAPER_TABLE2.get(scenario, {}).get(controller, {}).get(row.paper_key)


def paper_value_for_key(scenario: str, controller: str, score_key: str) -> float | None:
    """The paper's value compared with our score ``score_key`` in that scenario (None: not a Table 2 cell)."""
    for row in ROWS.get(scenario, ()):
        if row.key == score_key:
            return paper_value(scenario, controller, row)
    return None


def cells() -> Iterator[Cell]:
    """The 32 cells, scenario by scenario, PD then RISE-NN."""
    for scenario, rows in ROWS.items():
        for controller in CONTROLLERS:
            for row in rows:
                yield Cell(scenario, controller, row, PAPER_TABLE2[scenario][controller][row.paper_key])


def relative_difference(ours: float | None, paper: float) -> float:
    """(ours - paper) / paper; inf for a run that never settles (NaN), NaN when there is no value."""
    if ours is None:
        return math.nan
    if not math.isfinite(ours):
        return math.inf
    return (ours - paper) / paper


def differs(ours: float | None, paper: float) -> bool:
    """More than DIFFERS (10 %) away from the paper (a missing or never-settling value differs)."""
    d = relative_difference(ours, paper)
    return not abs(d) <= DIFFERS * (1 + 1e-9)  # exactly 10 % (up to rounding) is not "more than"


def met(ours: float | None, paper: float) -> bool:
    """Ours <= paper at 3 significant figures (every Table 2 metric is lower-is-better)."""
    return ours is not None and math.isfinite(ours) and float(f"{ours:.3g}") <= paper


def _energy_window(run_ms: int) -> str:
    return f"E over our {run_ms} ms run; the paper's window is not given"


def _energy_holding(run_ms: int) -> str:
    return f"E over our {run_ms} ms run includes the holding command"


# One line per cell whose value differs from the paper's by more than 10 % in some configuration of the study;
# key (scenario, controller, our score key). docs/paper-readings.md has the longer story.
REASONS: dict[tuple[str, str, str], str] = {
    ("sine", "pd", "settling_ms"): "within 10 % at Te/10; the 50 us sampling delay costs PD damping",
    ("sine", "pd", "overshoot_pct"): "our overshoot is the error after the first period; the paper's probably "
                                      "includes the start-up transient (not defined in the paper)",
    ("sine", "pd", "energy"): "E depends on the window: our run is 40 ms, the paper's window is not given",
    ("sine", "rise_nn", "settling_ms"): "at 50 us without anti-windup the integral winds up under saturation and "
                                         "the run diverges; with it the run settles, slowly: the linear loop has "
                                         "2.7 deg of phase margin and a 14 ms slowest pole (docs/margins.md)",
    ("sine", "rise_nn", "overshoot_pct"): "same definition issue as PD (the error after the first period); at "
                                           "50 us without anti-windup: windup, divergence",
    ("sine", "rise_nn", "energy"): "window not given; at 50 us without anti-windup the diverging run sits at 3 V",
    ("step", "pd", "settling_ms"): "matches at Te/10; at 50 us the sampling delay costs damping (PM 9.9 vs 16 deg)",
    ("step", "pd", "overshoot_pct"): "at 50 us the sampling delay costs damping (PM 9.9 deg vs 16.1 at Te/10)",
    ("step", "pd", "energy"): _energy_window(30),
    ("step", "rise_nn", "settling_ms"): "the integral must build the presliding holding force s0 z (0.1 N at 1 um) "
                                         "at the rate the Table 1 gains allow",
    ("step", "rise_nn", "overshoot_pct"): "10 % of the paper's 1.5 % is 1.5 nm; ours are 1.0-1.7 %, the same size "
                                           "(less damping at 50 us, more at 5 us)",
    ("step", "rise_nn", "max_abs_u"): "not traced: the Table 1 gains peak at 1.2 V on our plant reading at both "
                                       "samplings (the paper gives too little to find its 0.13 V less)",
    ("step", "rise_nn", "energy"): "E over 30 ms includes the ~0.09 V holding command of every settled sample",
    ("disturbance", "pd", "recovery_ms"): "within 10 % at 50 us; at Te/10 PD recovers faster (2.1 ms)",
    ("disturbance", "pd", "disturbance_peak_pct"): "the impulse's shape and width are not given: our 0.3 um, "
                                                    "0.25 ms measured pulse kicks PD's derivative to 3 V",
    ("disturbance", "pd", "energy"): _energy_window(60),
    ("disturbance", "rise_nn", "recovery_ms"): "the impulse's shape and width are not given (ours: 0.3 um, 0.25 ms, "
                                                "measured only); ours recovers sooner, with anti-windup sooner still "
                                                "(the integral no longer winds up during the 3 V kick)",
    ("disturbance", "rise_nn", "disturbance_peak_pct"): "impulse shape not given; the unfiltered derivative turns "
                                                         "the measured jump into a 3 V kick (anti-windup: a smaller "
                                                         "swing after it)",
    ("disturbance", "rise_nn", "max_abs_u"): "the 0.3 um measured jump over one sample is a 6 mm/s velocity spike "
                                              "times (ks+1): saturated for a sample",
    ("disturbance", "rise_nn", "energy"): _energy_holding(60),
    ("inertia", "pd", "settling_ms"): "matches at Te/10; at 50 us the sampling delay costs damping (PM 7.6 deg)",
    ("inertia", "pd", "overshoot_pct"): "matches at Te/10; at 50 us the sampling delay costs damping (PM 7.6 vs "
                                         "12.1 deg)",
    ("inertia", "pd", "energy"): _energy_window(40),
    ("inertia", "rise_nn", "settling_ms"): "M = 1.8 slows the presliding response (crossover 283 vs 401 Hz, PM "
                                            "10 deg at 50 us); the integral builds the holding force slowly",
    ("inertia", "rise_nn", "overshoot_pct"): "PM 10-15 deg with M = 1.8 (margins table): a lightly damped loop",
    ("inertia", "rise_nn", "max_abs_u"): "not traced: 1.7 V at both samplings; the larger mass swings further "
                                          "before the integral catches it",
    ("inertia", "rise_nn", "energy"): _energy_holding(40),
}
NO_REASON = "no reason recorded (add one to table2.REASONS)"


def reason(cell: Cell) -> str:
    """The one-line reason of a differing cell."""
    return REASONS.get((cell.scenario, cell.controller, cell.row.key), NO_REASON)
