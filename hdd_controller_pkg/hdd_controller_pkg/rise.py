"""RISE feedback (paper eq. 16), sampled with a left-rectangle integral.

mu_k = (ks+1)(e2_k - e2_0) + I_k,  I_0 = 0,  I_{k+1} = I_k + Te ((ks+1) a2 e2_k + b1 sign(e2_k)).
Subtracting e2_0 makes mu_0 = 0 whatever the initial error (no initial kick).
"""

from __future__ import annotations

import math


def sign(x: float) -> float:
    """sign(x) in {-1, 0, 1}."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


class RiseFeedback:
    """Sampled RISE term; gains ks, alpha2, beta1 >= 0 may be changed between samples."""

    def __init__(self, sample_time: float, ks: float, alpha2: float, beta1: float) -> None:
        self.sample_time = sample_time
        self.ks = ks
        self.alpha2 = alpha2
        self.beta1 = beta1
        self.reset()

    def reset(self) -> None:
        """Back to t = 0: the next e2 becomes e2_0 and the integral restarts at 0."""
        self._e2_0: float | None = None
        self.integral = 0.0

    @property
    def e2_initial(self) -> float | None:
        """e2_0, or None before the first sample."""
        return self._e2_0

    def update(self, e2: float) -> float:
        """mu_k for the current e2_k, then advance the integral to I_{k+1}."""
        e2_0 = self._e2_0
        if e2_0 is None:
            self._e2_0 = e2_0 = e2
        gain = self.ks + 1.0
        integral = self.integral
        self.integral = integral + self.sample_time * (gain * self.alpha2 * e2 + self.beta1 * sign(e2))
        return gain * (e2 - e2_0) + integral

    def reseed(self, mu: float, e2: float) -> None:
        """Set the state so that the next ``update(e2)`` returns exactly ``mu`` (bumpless switch).

        Keeps e2_0 when already known (so the proportional part stays continuous) and puts the
        difference in the integral; before the first sample, e2_0 := e2 and I := mu.
        """
        if not (math.isfinite(mu) and math.isfinite(e2)):
            raise ValueError("reseed needs finite mu and e2")
        if self._e2_0 is None:
            self._e2_0 = e2
        self.integral = mu - (self.ks + 1.0) * (e2 - self._e2_0)
