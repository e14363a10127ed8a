"""Design-point selection along the scheduling parameter (Sec. V, Eqs. 20 and 25)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from flexarm_mj.errors import ParameterError
from flexarm_mj.robust.ncf import gamma_min
from flexarm_mj.robust.norms import DISTANCES, plant_distance

__all__ = ["DesignPointSelection", "select_design_points"]


@dataclass(frozen=True)
class DesignPointSelection:
    """Result of :func:`select_design_points`.

    Attributes:
        points: the selected values of the parameter (same units as the grid).
        epsilon_max: ε_k,max at each selected point.
        grid: the parameter grid marched along, shape (G,).
        distance: for each grid value, the distance to the design point that covers it,
            shape (G,).
        delta_n: the unmodelled-dynamics bound ‖Δ_N‖∞ subtracted at each selected point
            (0 for Eq. 20), one per point.
        metric: the distance marched with ("ncf": Eq. 20's, "gap", "nugap").
    """

    points: tuple
    epsilon_max: tuple
    grid: np.ndarray
    distance: np.ndarray
    delta_n: tuple
    metric: str = "ncf"


def _checked_grid(grid, delta_n, safety: float, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """(the grid, ‖Δ_N‖∞ at each of its values) of :func:`select_design_points`, checked."""
    grid = np.asarray(grid, dtype=float)
    if grid.ndim != 1 or grid.size < 2 or np.any(np.diff(grid) <= 0):
        raise ParameterError("grid must be a strictly increasing 1-D sequence of at least 2 values")
    dn = np.broadcast_to(np.asarray(delta_n, dtype=float), grid.shape) if np.ndim(delta_n) == 0 \
        else np.asarray(delta_n, dtype=float)
    if dn.shape != grid.shape:
        raise ParameterError(f"delta_n must be one number or one per grid value ({grid.size}), got {dn.shape[0]}")
    if not np.all(dn >= 0):
        raise ParameterError(f"delta_n must be >= 0, got {delta_n!r}")
    if not 0 < safety <= 1:
        raise ParameterError(f"safety must be in (0, 1], got {safety!r}")
    if metric not in DISTANCES:
        raise ParameterError(f"metric must be one of {DISTANCES}, got {metric!r}")
    return grid, dn


def _next_point(plants: list, k: int, allowed: float, metric: str, dist: np.ndarray) -> int | None:
    """The index of the next design point after ``k``: the last grid value before the
    first whose plant is ``allowed`` or farther from ``plants[k]`` (``dist`` records each
    distance measured), or None when every later plant is closer."""
    for i in range(k + 1, len(plants)):
        dist[i] = plant_distance(plants[k], plants[i], metric)
        if dist[i] >= allowed:
            return max(i - 1, k + 1)
    return None


def select_design_points(shaped_plant: Callable[[float], object], grid: Sequence[float],
                         delta_n=0.0, safety: float = 1.0, metric: str = "ncf") -> DesignPointSelection:
    """March along ``grid`` from its first value; place the next design point at the last
    grid value whose shaped plant stays within ε_k,max − ‖Δ_N‖∞ of the current one.

    Eq. 20: ‖N_k − N_{k+1}, M_k − M_{k+1}‖∞ < ε_k,max; Eq. 25 subtracts ‖Δ_N‖∞ when an
    unmodelled-dynamics bound is given. ``safety`` ∈ (0, 1] scales the allowed distance.
    ``metric`` replaces Eq. 20's distance by the gap ("gap") or the ν-gap ("nugap"), for
    which Georgiou & Smith (1990) and Vinnicombe (1993) prove that a controller with margin
    b stabilizes every plant closer than b.

    Args:
        shaped_plant: parameter value -> shaped plant Gs (StateSpace).
        grid: increasing parameter values (e.g. θ2 in rad).
        delta_n: ‖Δ_N‖∞ (>= 0): one number, or one per grid value (Eq. 24 computed along
            the path), of which the design point's own is used.
    Raises:
        ParameterError: when ‖Δ_N‖∞ ≥ ε_k,max at a design point (no neighbourhood is
            covered: Eq. 25 admits no design there), or for bad arguments.
    """
    grid, dn = _checked_grid(grid, delta_n, safety, metric)
    plants = [shaped_plant(float(g)) for g in grid]
    points, eps, used = [float(grid[0])], [], []
    dist = np.zeros(grid.size)
    k = 0
    while True:
        e = 1.0 / gamma_min(plants[k])
        eps.append(e)
        used.append(float(dn[k]))
        allowed = safety * (e - dn[k])
        if allowed <= 0:
            raise ParameterError(
                f"at the design point {grid[k]:.6g} the unmodelled-dynamics bound ||Delta_N|| = "
                f"{dn[k]:.4g} is not below epsilon_max = {e:.4g}: no neighbourhood is covered")
        nxt = _next_point(plants, k, allowed, metric, dist)
        if nxt is None:
            break
        # Grid points past nxt are re-measured from the new design point.
        k = nxt
        points.append(float(grid[k]))
        dist[k] = 0.0
        if k == grid.size - 1:
            break
    return DesignPointSelection(points=tuple(points), epsilon_max=tuple(eps), grid=grid,
                                distance=dist, delta_n=tuple(used), metric=metric)
