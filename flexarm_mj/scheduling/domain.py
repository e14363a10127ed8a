"""The scheduling domain: the one owner of the θ2 range, its clamping and its grids.

Every path that evaluates a scheduled controller (the exact online law, the runtime gain
table, the frozen certificates, the rate certificate) clamps θ2 here and nowhere else, so
a measured θ2 slightly outside the design range (the elbow encoder of a flexible arm
overshoots the path's end) is treated alike by all of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from flexarm_mj.errors import ParameterError

__all__ = ["SchedulingDomain", "clamp"]


@njit(cache=True)
def clamp(theta2, lo, hi):
    """θ2 (rad) held inside [lo, hi]: the domain's clamp, compiled so that the runtime gain
    tables' kernels call the same function."""
    return min(max(theta2, lo), hi)


@dataclass(frozen=True)
class SchedulingDomain:
    """θ2 ∈ [lo, hi] (rad), the range between the first and the last design point.

    Outside it the scheduled controller is held at the nearest end (``clamp``).
    """

    lo: float
    hi: float

    def __post_init__(self):
        if not (math.isfinite(self.lo) and math.isfinite(self.hi) and self.lo <= self.hi):
            raise ParameterError(f"scheduling domain needs finite lo <= hi (rad), got [{self.lo!r}, {self.hi!r}]")

    @classmethod
    def of_points(cls, thetas) -> "SchedulingDomain":
        """The domain spanned by increasing design points θ (rad)."""
        th = [float(t) for t in thetas]
        if not th:
            raise ParameterError("at least one design point is needed")
        return cls(th[0], th[-1])

    @property
    def degenerate(self) -> bool:
        """One design point: the domain is a single θ2."""
        return self.hi <= self.lo

    def clamp(self, theta2: float) -> float:
        """θ2 (rad) held inside [lo, hi]."""
        return clamp(float(theta2), self.lo, self.hi)

    def grid(self, n: int) -> np.ndarray:
        """n ≥ 2 equally spaced θ2 (rad) from lo to hi, shape (n,). A degenerate domain
        gets a grid of width 1e-9 rad, so that interpolation on it is defined."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise ParameterError(f"grid size must be an integer >= 2, got {n!r}")
        hi = self.hi if not self.degenerate else self.lo + 1e-9
        return np.linspace(self.lo, hi, int(n))
