"""Add-on peak filters for the RRO: one lightly damped oscillator per spindle harmonic, in parallel with a
stabilising base controller, each phased from the base loop's responses over a plant set (a multi-model
internal model of the repeatable runout).

The RRO repeats every revolution (N = 220 samples), so it lives on the harmonics w_k = 2 pi k / N (k = 1 .. N/2,
in rad/sample). For harmonic k the add-on is the oscillator

    s+ = rho R(w_k) s + [1, 0]' pes,     a = c_k s   (the same added command on both half-sample inputs)

with transfer r_k / (z - e^{j w_k}) + conj near z = e^{j w_k} (residue r_k = (c_1 - j c_2) / 2). With G(z) the
base loop's response from a common added command to the PES, the closed loop's pole near the peak moves to
e^{j w_k} + G r_k (first order in r_k): it is inside the unit circle when Re(e^{-j w_k} G r_k) < 0. For a plant set
the residue is r_k = -mu_k e^{j w_k} e^{-j alpha_k} / |G|_median with alpha_k the centre of the set's phases of G:
every plant whose phase lies within 90 deg of alpha_k is stabilised, and mu_k |G_i| cos(phase_i - alpha_k) /
|G|_median is plant i's rate of convergence per sample. A harmonic whose phases spread more than
``max_phase_spread_deg`` either side of the centre, or whose RRO is below ``min_amplitude``, gets no peak.

Assumptions (docs/workbench.md): the RRO is periodic with the spindle (its harmonics at k x 120 Hz exactly); the
plant set (v1 and v2 variations) spans the plants the controller meets; the peaks are narrow (rate well below
the harmonic spacing), so each sees only its own harmonic; the closed loop's stability is checked exactly
afterwards (closed_loop.score), the first-order rule only chooses the phases.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hdd_common.lti import StateSpace
from hdd_tools.analysis.closed_loop import closed_loop
from hdd_tools.design.models import DisturbanceModel, PlantModel


@dataclass(frozen=True)
class PeakSettings:
    """How the add-on is chosen."""

    harmonics: tuple[int, ...]  # k of w_k = 2 pi k / N, 1 <= k < N / 2
    revolutions_to_converge: float = 3.0  # 1 / (mu_k N): e-folding time of the median plant, in revolutions
    max_phase_spread_deg: float = 60.0
    radius: float = 1.0  # rho: 1 is a pure internal model (zero sensitivity at every harmonic kept)


def added_command_response(plant: PlantModel, dist: DisturbanceModel, base: StateSpace,
                           omegas: np.ndarray) -> np.ndarray:
    """G(e^{j w}) of the loop of ``plant`` with ``base``: from a command added to every half-sample input to the PES."""
    loop = closed_loop(plant, dist, base)
    m = plant.lifted.num_inputs
    b = loop.Bw[:, :m] @ np.ones(m)  # the force noise enters where an added command does
    n = loop.A.shape[0]
    return np.array([loop.C_pes[0] @ np.linalg.solve(np.exp(1j * w) * np.eye(n) - loop.A, b) for w in omegas])


def peak_bank(omegas: Sequence[float], residues: Sequence[complex], outputs: int, radius: float,
              dt: float) -> StateSpace:
    """The oscillators (PES -> ``outputs`` equal commands) with the given residues at e^{j w_k}."""
    n = 2 * len(omegas)
    A, B, C = np.zeros((n, n)), np.zeros((n, 1)), np.zeros((1, n))
    for i, (w, r) in enumerate(zip(omegas, residues)):
        c, s = math.cos(w), math.sin(w)
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = radius * np.array([[c, -s], [s, c]])
        B[2 * i, 0] = 1.0
        C[0, 2 * i], C[0, 2 * i + 1] = 2.0 * r.real, -2.0 * r.imag
    return StateSpace(A, B, np.repeat(C, outputs, axis=0), np.zeros((outputs, 1)), dt)


def parallel(base: StateSpace, addon: StateSpace) -> StateSpace:
    """base + addon (same input, outputs summed)."""
    n0, n1 = base.num_states, addon.num_states
    A = np.zeros((n0 + n1, n0 + n1))
    A[:n0, :n0], A[n0:, n0:] = base.A, addon.A
    return StateSpace(A, np.vstack([base.B, addon.B]), np.hstack([base.C, addon.C]), base.D + addon.D, base.dt)


@dataclass(frozen=True)
class PeakChoice:
    harmonic: int
    alpha: float  # the phase centre [rad]
    margin: float  # min over the plants of cos(phase_i - alpha)
    kept: bool


def choose_peaks(base: StateSpace, plants: Sequence[PlantModel], dist: DisturbanceModel, settings: PeakSettings,
                 samples_per_revolution: int) -> tuple[StateSpace, list[PeakChoice]]:
    """The add-on (PES -> commands) for ``base`` over ``plants``, and what was decided per harmonic."""
    N = samples_per_revolution
    omegas = np.array([2.0 * math.pi * k / N for k in settings.harmonics])
    G = np.array([added_command_response(p, dist, base, omegas) for p in plants])  # (plants, harmonics)
    mu = 1.0 / (settings.revolutions_to_converge * N)
    limit = math.cos(math.radians(settings.max_phase_spread_deg))
    kept_w, kept_r, choices = [], [], []
    for j, k in enumerate(settings.harmonics):
        phases = np.angle(G[:, j])
        # centre of the phases on the circle: the mean direction, then the smallest worst deviation around it
        centre = float(np.angle(np.mean(np.exp(1j * phases))))
        candidates = centre + np.linspace(-math.pi / 2, math.pi / 2, 181)
        margins = np.array([np.min(np.cos(phases - a)) for a in candidates])
        alpha = float(candidates[int(np.argmax(margins))])
        margin = float(np.max(margins))
        keep = margin >= limit
        choices.append(PeakChoice(k, alpha, margin, keep))
        if keep:
            scale = float(np.median(np.abs(G[:, j])))
            kept_w.append(omegas[j])
            kept_r.append(-mu * np.exp(1j * omegas[j]) * np.exp(-1j * alpha) / scale)
    addon = peak_bank(kept_w, kept_r, base.num_outputs, settings.radius, base.dt)
    return parallel(base, addon), choices
