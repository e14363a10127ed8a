"""The tip inverse of the geometrically exact hinge chain, by regularised least squares.

The chain (:class:`~flexarm_mj.model.chain.HingeChain`) has no well-defined relative degree
from torque to tip once its hinges bend, so an exact stable inverse is not available. Its
least-squares inverse is: start from the assumed-modes arm's stable inverse u₀(t)
(:mod:`flexarm_mj.model.inversion`), parameterise the torque as u = u₀ + Σ_j c_j φ_j(t) on
hat functions φ_j (knots every ``knot_s`` over the inverse's window, zero at its ends), and
minimise

    ‖e(c)‖² + λ ‖c‖²,    e(c): the chain's tip error at samples every ``sample_s``,
    λ = ``regularization`` · σ̄(J₀)²

by Levenberg–Marquardt steps (Nocedal & Wright, *Numerical Optimization*, 2nd ed., 2006,
Sec. 10.3):

    c ← c − (JᵀJ + (λ + ν) I)⁻¹ (Jᵀ e + λ c),

J = ∂e/∂c the chain linearised along its current trajectory and lifted over the samples; the
damping ν starts at 0 (a Gauss–Newton step), grows tenfold (from 1e-6 σ̄²) while a step
would raise the error, which is then not taken, and shrinks tenfold after a step that lowers
it. The 4 s move needs one step; a 2 s move, whose small-deflection start is 0.14 m off on
the chain, five. A faster move starts instead from the chain inverse of a slower one, time-
scaled (continuation in the duration: t ↦ t T'/T during the move, the pre- and post-
actuation windows kept, the torque × (T'/T)², as the inertial torques scale), because from the
small-deflection start (0.4 m off at 1.5 s) the least squares stall in a local minimum. The
run's feedback then acts on deviations from the chain's trajectory: its joint references are
the bent chain's hub angles, not the small-deflection model's.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field, fields, replace
from functools import cached_property

import numpy as np

from flexarm_mj.constants import DEFAULT_CHAIN_SEGMENTS, MAX_CHAIN_SEGMENTS, SETTLE_S
from flexarm_mj.errors import SimulationDiverged, require_int, require_number
from flexarm_mj.model.chain import HingeChain
from flexarm_mj.model.inversion import FlexibleNominal, flexible_nominal
from flexarm_mj.model.params import ArmParams
from flexarm_mj.model.sampling import hat_functions, zoh
from flexarm_mj.model.trajectory import TipLine

__all__ = ["ChainInverseSettings", "ChainNominal", "chain_nominal"]


@dataclass(frozen=True)
class ChainInverseSettings:
    """How the chain's least-squares inverse is computed.

    Attributes:
        segments: rigid segments per link of the chain, 2..MAX_CHAIN_SEGMENTS (default:
            DEFAULT_CHAIN_SEGMENTS, the flexible feed-forward's).
        iterations: most Jacobians (steps taken), 1..50; the iteration stops earlier once a
            step lowers the tip RMS by less than ``stall`` (a fraction), or no damping finds a
            step that lowers it.
        stall: that fraction, in [0, 1).
        knot_s: spacing of the torque correction's hat functions, s, in [0.005, 1].
        sample_s: spacing of the tip samples of the objective, s, in [0.001, 0.1].
        regularization: λ / σ̄(J)², in (0, 1].
        settle_s: how long after the inverse's window the tip is still sampled, s, in [0, 10].
        continuation_from_s: a move shorter than this (s) starts from the time-scaled chain
            inverse of a move ``continuation_step_s`` slower (recursively, up to this
            duration), in [0, 60]; 0: always from the assumed-modes inverse.
        continuation_step_s: that step, s, in (0, 10].
    """

    segments: int = DEFAULT_CHAIN_SEGMENTS
    iterations: int = 20
    stall: float = 0.01
    knot_s: float = 0.05
    sample_s: float = 0.01
    regularization: float = 1e-7
    settle_s: float = SETTLE_S
    continuation_from_s: float = 2.0
    continuation_step_s: float = 0.25

    def __post_init__(self):
        require_int("ChainInverseSettings.segments", self.segments, 2, MAX_CHAIN_SEGMENTS)
        require_int("ChainInverseSettings.iterations", self.iterations, 1, 50)
        require_number("ChainInverseSettings.knot_s", self.knot_s, 0.005, 1.0, unit="s")
        require_number("ChainInverseSettings.sample_s", self.sample_s, 0.001, 0.1, unit="s")
        require_number("ChainInverseSettings.regularization", self.regularization, 0.0, 1.0, lo_open=True)
        require_number("ChainInverseSettings.stall", self.stall, 0.0, 0.999)
        require_number("ChainInverseSettings.settle_s", self.settle_s, 0.0, 10.0, unit="s")
        require_number("ChainInverseSettings.continuation_from_s", self.continuation_from_s, 0.0, 60.0, unit="s")
        require_number("ChainInverseSettings.continuation_step_s", self.continuation_step_s, 0.0, 10.0, lo_open=True,
                       unit="s")

    def to_dict(self) -> dict:
        """Every field (JSON), for the record of a run that follows this inverse."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class ChainNominal(FlexibleNominal):
    """A :class:`~flexarm_mj.model.inversion.FlexibleNominal` whose torque is the chain's
    least-squares inverse and whose joint angles and rates are the chain's along it (the
    modal coordinates stay the assumed-modes inverse's, for the linearisations that need
    them). ``tick_torque``: (K, 2) N m per control period from t_start; ``chain``: how the
    inverse was computed and its tip RMS on the chain after each step (m)."""

    tick_torque: np.ndarray = field(default=None, repr=False)
    chain: dict = field(default_factory=dict)

    feedforward_kind = "flexible"

    @cached_property
    def _tick_u(self) -> np.ndarray:
        return self.tick_torque

    def _torque_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """The per-tick torque and each tick's start (s): what the limits and the peak are
        read from (``u_grid`` stays the assumed-modes inverse's)."""
        return self.tick_torque, self.t_start + np.arange(self.tick_torque.shape[0]) * self.settings.control_dt

    def summary(self) -> dict:
        return super().summary() | {"method": "chain-least-squares", "chain": self.chain}


def _lift(chain: HingeChain, X: np.ndarray, u: np.ndarray, basis: np.ndarray, per: int, dt: float) -> np.ndarray:
    """J (2S, 2J): the sampled tip's sensitivity to the coefficients, the chain linearised
    along its trajectory X (K + 1, 2nq) under u (K, 2) at every sample and held between."""
    nb = basis.shape[1]
    S = np.zeros((2 * chain.nq, 2 * nb))
    rows = []
    U = np.zeros((2, 2 * nb))
    for k in range(u.shape[0] + 1):
        if k % per == 0:
            rows.append(chain.tip_jacobian(X[k, :chain.nq]) @ S[:chain.nq])
            if k < u.shape[0]:
                Phi, Gam = zoh(*chain.linearize(X[k], u[k]), dt)
        if k < u.shape[0]:
            U[0, :nb], U[1, nb:] = basis[k], basis[k]
            S = Phi @ S + Gam @ U
    return np.vstack(rows)


def _tip_error(chain: HingeChain, X, ticks_t, line, per: int) -> np.ndarray:
    """(2S,) m: the chain's tip minus the line at every sample."""
    tip, _, _ = line.tip(ticks_t[::per])
    return (chain.tip(X[::per, :chain.nq]) - tip).ravel()


def _joint_columns(base: FlexibleNominal, ticks_t, X, nq: int, joints) -> tuple:
    """The base nominal's q, q̇, q̈ with their joint columns replaced by the chain's,
    interpolated from the control ticks onto the base grid."""
    q, qd, qdd = base.q.copy(), base.qd.copy(), base.qdd.copy()
    for col, j in enumerate(joints):
        q[:, col] = np.interp(base.t, ticks_t, X[:, j])
        qd[:, col] = np.interp(base.t, ticks_t, X[:, nq + j])
        qdd[:, col] = np.gradient(qd[:, col], base.t)
    return q, qd, qdd


#: Levenberg–Marquardt damping: its first nonzero value (× σ̄(J)²), its factor, and how many
#: times one step may be damped further before the iteration ends.
_DAMPING = (1e-6, 10.0, 8)


def _rms(e: np.ndarray) -> float:
    """Tip RMS (m) of stacked (x, y) errors."""
    return float(np.sqrt(np.mean(e.reshape(-1, 2) ** 2) * 2))


def _damped_step(torque, J, e, c, lam, nu, sim):
    """(c, X, e, ν) after the first damping ν' ≥ ν whose step lowers the error (a step whose
    chain diverges does not), or (c, None, e, ν) unchanged when none of ``_DAMPING``'s tries
    does."""
    first, grow, tries = _DAMPING
    scale = np.linalg.norm(J, 2) ** 2
    JtJ, g = J.T @ J, J.T @ e + lam * c
    for _ in range(tries):
        step = c - np.linalg.solve(JtJ + (lam + nu) * np.eye(c.size), g)
        X_step, e_step = sim(torque(step))
        if X_step is not None and _rms(e_step) < _rms(e):
            return step, X_step, e_step, nu / grow
        nu = max(nu * grow, first * scale)
    return c, None, e, nu


def _gauss_newton(chain, x0, u0, basis, per, dt, ticks_t, line, s: ChainInverseSettings):
    """(u (K, 2), X (K + 1, 2nq), tip RMS after each step taken (m)) of the least-squares
    inverse."""
    c = np.zeros(2 * basis.shape[1])
    full = np.hstack([basis, np.zeros_like(basis)]), np.hstack([np.zeros_like(basis), basis])
    torque = lambda c: u0 + np.column_stack([full[0] @ c, full[1] @ c])  # noqa: E731

    def sim(u):
        try:
            X = chain.simulate(x0, u, dt)
        except SimulationDiverged:
            return None, None
        return X, _tip_error(chain, X, ticks_t, line, per)

    X = chain.simulate(x0, u0, dt)  # the start diverging is the move's failure, not a step's
    e = _tip_error(chain, X, ticks_t, line, per)
    rms, lam, nu = [_rms(e)], None, 0.0
    for _ in range(s.iterations):
        J = _lift(chain, X, torque(c), basis, per, dt)
        lam = s.regularization * np.linalg.norm(J, 2) ** 2 if lam is None else lam
        c, X_new, e, nu = _damped_step(torque, J, e, c, lam, nu, sim)
        if X_new is None:
            break
        X = X_new
        rms.append(_rms(e))
        if rms[-1] > (1.0 - s.stall) * rms[-2]:
            break
    return torque(c), X, rms


def _time_scaled(prev: ChainNominal, base: FlexibleNominal, dt: float) -> np.ndarray:
    """``prev``'s per-tick torque (a move of duration T') on ``base``'s ticks (a move of T):
    t ↦ t T'/T during the move, the windows before and after it kept, × (T'/T)²."""
    T_prev, T = prev.line.duration, base.line.duration
    t = base.t_start + (np.arange(base._tick_u.shape[0]) + 0.5) * dt
    t_prev = np.where(t < 0.0, t, np.where(t <= T, t * T_prev / T, t - T + T_prev))
    grid = prev.t_start + (np.arange(prev.tick_torque.shape[0]) + 0.5) * dt
    return (T_prev / T) ** 2 * np.column_stack([np.interp(t_prev, grid, prev.tick_torque[:, j]) for j in range(2)])


def _start_torque(params: ArmParams, base: FlexibleNominal, dt: float, s: ChainInverseSettings):
    """(per-tick torque the least squares start from, the slower move's duration or None):
    the assumed-modes inverse's, or the continuation's (module docstring)."""
    T = base.line.duration
    if T >= s.continuation_from_s - 1e-9:
        return base._tick_u, None
    slower = min(T + s.continuation_step_s, s.continuation_from_s)
    prev = chain_nominal(params, replace(base.line, duration=slower), dt, s)
    return _time_scaled(prev, base, dt), slower


@functools.lru_cache(maxsize=32)
def chain_nominal(params: ArmParams, line: TipLine, control_dt: float,
                  settings: ChainInverseSettings = ChainInverseSettings()) -> ChainNominal:
    """The chain's least-squares inverse of ``params`` along ``line`` at control period
    ``control_dt`` (s), started from the assumed-modes stable inverse of the same arm
    (:func:`~flexarm_mj.model.inversion.flexible_nominal`), on its window (cached)."""
    t0 = time.perf_counter()
    s = settings
    base = flexible_nominal(params, line, control_dt)
    dt = float(control_dt)
    chain = HingeChain(params, s.segments)
    n_window = base._tick_u.shape[0]
    n_ticks = n_window + int(round(s.settle_s / dt))
    ticks_t = base.t_start + np.arange(n_ticks + 1) * dt
    u0 = np.zeros((n_ticks, 2))
    u0[:n_window], continued_from = _start_torque(params, base, dt, s)
    per = max(1, int(round(s.sample_s / dt)))
    knots = np.arange(base.t_start + s.knot_s, base.t_start + (n_window - 0.5) * dt - s.knot_s, s.knot_s)
    basis = hat_functions((ticks_t[:-1] + 0.5 * dt)[:, None], knots, s.knot_s)
    u, X, rms = _gauss_newton(chain, chain.rest(base.q[0, :2]), u0, basis, per, dt, ticks_t, line, s)
    q, qd, qdd = _joint_columns(base, ticks_t, X, chain.nq, chain.joints)
    record = {"segments": s.segments, "iterations": len(rms) - 1, "regularization": s.regularization,
              "knot_s": s.knot_s, "tip_rms_by_step_m": rms, "continued_from_s": continued_from,
              "compute_s": time.perf_counter() - t0}
    torque = np.ascontiguousarray(u[:n_window])  # writable, as the per-tick torque of the inverse it refines
    for arr in (q, qd, qdd):
        arr.flags.writeable = False  # shared by every caller, as the inverse it refines
    kept = {f.name: getattr(base, f.name) for f in fields(FlexibleNominal)}
    return ChainNominal(**(kept | {"q": q, "qd": qd, "qdd": qdd}), tick_torque=torque, chain=record)
