"""Stable (noncausal) inversion of the flexible arm: the torques and the full nominal state
(deflections included) under which the assumed-modes model's tip follows the reference line.

Method (Devasia, Chen & Paden, "Nonlinear inversion-based output tracking", IEEE TAC 41(7),
1996; for elastic multi-link arms, Bayo, Papadopoulos, Stubbe & Serna, "Inverse dynamics and
kinematics of multi-link elastic robots: an iterative frequency domain approach", IJRR 8(6),
1989). The tip of an arm driven by joint torques is non-minimum phase: the zero dynamics
(the flexible equations with the tip held on the line) have unstable as well as stable
eigenvalues, so no causal torque tracks the line with bounded deflections. The bounded
solution is noncausal: the arm starts to move *before* the tip does (pre-actuation, the
unstable zeros run backwards in time) and keeps acting after the tip stops (post-actuation,
the stable zeros decaying forwards).

The bounded solution is computed in the time domain as a two-point boundary-value problem.
On the grid t_i = −t_pre + i h, i = 0..N, h = control_dt / substeps, the unknowns are q_i (all
nq coordinates) and the equations

    tip(q_i) = p_d(t_i)                                    (2 per point, the output),
    [M(q_i) q̈_i + C(q_i, q̇_i) + D q̇_i + K q_i]_flex = 0   (2n per interior point),
    η_0 = η_N = 0                                          (the arm at rest outside the window),

with central differences q̇_i = (q_{i+1} − q_{i−1}) / 2h, q̈_i = (q_{i+1} − 2 q_i + q_{i−1}) / h²
(second order). The torques are the two actuated rows of the same equations, averaged over
each control period (what a zero-order hold must apply). The Jacobian is exact to rounding
(the compiled Jacobians of the generalised forces, :meth:`AssumedModesArm.force_jacobians_batch`,
through the central differences; the tip rows by complex step) and banded (bandwidth
2 nq − 1); a Newton step is one banded LU solve.

Three methods (``InversionSettings.method``):

- ``"iterative"`` (default): Bayo's iteration. The Jacobian J₀ about the rigid motion is
  factored once; the first step Q₁ = Q₀ − J₀⁻¹ R(Q₀) is the linearised inverse (below), and
  each further step Q_{k+1} = Q_k − J₀⁻¹ R(Q_k) moves the second-order terms of the last
  iterate to the right-hand side (one residual and one banded back-substitution each). Where
  the exact inverse exists it converges to it (the 8 s move: residual 3e-9 in 4 steps);
  where it does not (the decoupling singularity, below) the residual falls, then grows again
  as the iterates pick up the direction the tip cannot follow, and the iteration stops at its
  smallest residual (semi-convergence, as an iterative regularisation: the kept iterate is
  the one with the smallest residual of the full model). For the default 4 s move: 5 steps,
  0.5 s, and the torque applied open loop to the model keeps the tip within about 0.01 mm
  RMS of the line, against 3.1 mm for one step (README, ``scripts/bench_feedforward.py`` with :mod:`flexarm_mj.analysis.feedforward`).
  That iterate is not converged, and rounding decides part of it: moving the line's start
  by 1e-15 m changes its torque by up to 0.3 % of the peak, almost all at the grid scale
  (above 100 Hz on the 0.5 ms grid), and its open-loop residual between 0.009 and 0.014 mm;
  the first step alone changes by 2e-6. Results with this inverse reproduce to the last
  digit only under bit-identical arithmetic.
- ``"linear"``: the first step alone, i.e. the exact stable inverse of the model linearised
  about the rigid motion along the line (the linear time-varying model of Eqs. 2-3,
  deflections to first order). It always exists when the zero dynamics at rest are
  hyperbolic. What it neglects, terms of second order in the deflection, leaves a tip error
  on the nonlinear model that scales like T⁻⁴: 3.1 mm RMS for the 4 s move, 0.16 mm for 8 s.
- ``"nonlinear"``: Newton with backtracking on the full model, with continuation on the
  length of the move. It converges quadratically where the nonlinear inverse exists (the 12 s
  move: 3 iterations, tip error on the model below 1e-3 mm), and stops with a NumericalError
  where it does not: the decoupling matrix J M⁻¹ B of the truncated model (tip acceleration
  per torque, a near-cancellation of rigid and modal terms: det = −0.021 at rest for the seed
  arm) changes sign under about 1.8 cm of link-1 tip deflection, after which the
  tip-constrained dynamics are singular (an impasse point of the differential-algebraic
  equations) and Newton's Jacobian, taken about the bent arm, is singular with them. The 8 s
  move needs more than that at 69 % of its length, the 4 s move about 10 cm. The smallest
  singular value of J M⁻¹ B at rest falls from 8e-3 to 1.3e-6 as the modes per link go from
  1 to 4 (tested): in that direction the continuous beams have no instantaneous tip
  response, and the truncated model's small one is an artefact. Bayo's iteration never
  factors a Jacobian about the bent arm, which is why it gets through: on the 8 s move it
  converges to the exact inverse Newton cannot reach; on the 4 s move it stalls (no exact
  inverse, as both methods indicate).

Windows. The zeros of u -> tip at rest are real (−27.4 and +30.6 rad/s, each twice, for the
seed arm with one mode per link; −31.8, +38.2, −103.9, +94.4 with two); the boundary layer at
each end decays like exp(−z_min t) with z_min the slowest |Re z|, so
t_pre = t_post = ln(1/decay) / z_min, rounded up to the control period (decay 1e-6: 0.504 s).

Assumptions: the model is the truth (it is not on model12 and MuJoCo: README), the line is
reachable away from the singular configurations and has continuous acceleration (the
"smooth" speed profile; with the truncated one the inverse torque steps at both ends of the
move), and the torques stay inside the actuator limits (checked before any run:
:class:`~flexarm_mj.errors.ParameterError` names the time and the joint).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from functools import cached_property, lru_cache

import numpy as np
import scipy.linalg as sla
from numba import njit

from flexarm_mj.constants import CONTROL_DT, TORQUE_LIMITS
from flexarm_mj.errors import NumericalError, ParameterError, require_int, require_number
from flexarm_mj.model.arm import AssumedModesArm
from flexarm_mj.model.params import ArmParams
from flexarm_mj.model.trajectory import ReferenceMotion, TipLine

__all__ = ["InversionSettings", "FlexibleNominal", "stable_inversion", "flexible_nominal", "zero_dynamics_rates",
           "clear_inverse_cache"]

_CS = 1e-30  # complex step
#: "iterative": Bayo's fixed-Jacobian iteration on the full model; "linear": one step of it,
#: the model linearised about the rigid motion; "nonlinear": Newton on the full model.
METHODS = ("iterative", "linear", "nonlinear")


@dataclass(frozen=True)
class InversionSettings:
    """How the stable inversion is computed.

    Attributes:
        control_dt: control period, s; the torque is given per period (its average over
            the period, what a zero-order hold must apply).
        substeps: grid points per control period (h = control_dt / substeps), 1..16.
        decay: boundary decay that sets the pre/post windows, in (0, 0.1].
        window_s: fixed pre/post window, s (None: from ``decay`` and the zeros).
        tol: Newton stops when the largest residual is below this (m for the tip rows,
            modal amplitude for the flexible rows, each divided by its stiffness), > 0.
        max_iter: Newton or fixed-point iterations, >= 1.
        torque_limits: |u1|, |u2| allowed, N m (None: unchecked).
        method: "iterative" (Bayo's iteration on the full model, stopped at its smallest
            residual), "linear" (its first step: the inverse of the model linearised about
            the rigid motion) or "nonlinear" (Newton on the full model, where the exact
            inverse exists); see the module docstring.
    """

    control_dt: float = CONTROL_DT
    substeps: int = 2
    decay: float = 1e-6
    window_s: float | None = None
    tol: float = 1e-9
    max_iter: int = 30
    torque_limits: tuple | None = TORQUE_LIMITS
    method: str = "iterative"

    def __post_init__(self):
        if self.method not in METHODS:
            raise ParameterError(f"InversionSettings.method must be one of {METHODS}, got {self.method!r}")
        require_number("InversionSettings.control_dt", self.control_dt, 1e-5, 0.05, unit="s")
        require_int("InversionSettings.substeps", self.substeps, 1, 16)
        require_number("InversionSettings.decay", self.decay, 0.0, 0.1, lo_open=True)
        if self.window_s is not None:
            require_number("InversionSettings.window_s", self.window_s, 0.0, 60.0, lo_open=True, unit="s (or None)")
        require_number("InversionSettings.tol", self.tol, 0.0, lo_open=True)
        require_int("InversionSettings.max_iter", self.max_iter, 1)
        if self.torque_limits is not None:
            try:
                lim = tuple(float(v) for v in self.torque_limits)
            except (TypeError, ValueError):
                lim = ()
            if len(lim) != 2 or not all(v > 0 for v in lim):
                raise ParameterError(f"InversionSettings.torque_limits must be two numbers > 0 N m or None, "
                                     f"got {self.torque_limits!r}")
            object.__setattr__(self, "torque_limits", lim)


def zero_dynamics_rates(params: ArmParams, theta: np.ndarray) -> np.ndarray:
    """|Re z| of the transmission zeros u -> tip of the arm at rest at joint angles θ
    (rad, (2,)), sorted, 1/s: the decay rates of the zero dynamics. Raises
    ParameterError if a zero lies on the imaginary axis (no stable inverse)."""
    import control

    from flexarm_mj.model.linearize import output_matrix

    arm = AssumedModesArm(params)
    q = np.zeros(arm.nq)
    q[:2] = theta
    A, B = arm.frozen_state_matrices(q)
    z = np.asarray(control.ss(A, B, output_matrix(arm, q, "tip"), np.zeros((2, 2))).zeros())
    rates = np.sort(np.abs(z.real))
    if rates.size == 0 or rates[0] < 1e-6 * max(1.0, np.abs(z).max()):
        raise ParameterError("the tip output has zeros on the imaginary axis at this configuration: "
                             "no bounded (stable) inverse exists")
    return rates


@dataclass(frozen=True)
class FlexibleNominal:
    """The flexible arm's nominal motion along a tip line, from :func:`stable_inversion`.

    Times are those of the reference line (the move starts at t = 0); the grid starts at
    ``t_start = −pre_s``. Arrays over the N + 1 grid points.

    Attributes:
        params: the arm it was computed on (its n_modes).  line: the tip line.
        settings: how it was computed.  t: (N+1,) s.  q, qd, qdd: (N+1, nq) coordinates
            [θ1, θ2, η1, η2] and their rates (rad, rad/s, rad/s²; modal amplitudes).
        u_grid: (N+1, 2) N m, the torques at the grid points.  pre_s, post_s: the
            windows before the move and after its end T, s.  zero_rate: slowest zero
            decay rate z_min, 1/s.  iterations: Newton steps.  residual: largest residual
            of the full model's equations at the solution (m, or modal amplitude): below
            tol for "nonlinear", the neglected second-order terms for "linear".
            start_rate: largest |q̇| at the first grid point (how far from rest the
            nominal starts), 1/s.  compute_s: wall time of the computation, s.
            stopped: why the iteration ended ("converged", "smallest residual",
            "max_iter"; "one step" for "linear").
    """

    params: ArmParams
    line: TipLine
    settings: InversionSettings
    t: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    qd: np.ndarray = field(repr=False)
    qdd: np.ndarray = field(repr=False)
    u_grid: np.ndarray = field(repr=False)
    pre_s: float = 0.0
    post_s: float = 0.0
    zero_rate: float = 0.0
    iterations: int = 0
    residual: float = 0.0
    start_rate: float = 0.0
    compute_s: float = 0.0
    stopped: str = ""

    #: What a feed-forward following this nominal is called (FeedForward.metadata).
    feedforward_kind = "flexible"

    @property
    def t_start(self) -> float:
        """First time of the nominal (−pre_s), s."""
        return float(self.t[0])

    @cached_property
    def _tick_u(self) -> np.ndarray:
        # Average of u over each control period [t_k, t_k + dt]: Simpson on the grid when the
        # substeps are even, trapezoid otherwise (what a zero-order hold must apply).
        m = self.settings.substeps
        u = self.u_grid
        nt = (u.shape[0] - 1) // m
        blocks = u[: nt * m + 1]
        if m % 2 == 0:
            w = np.ones(m + 1)
            w[1:-1:2], w[2:-1:2] = 4.0, 2.0
            w /= 3 * m
        else:
            w = np.ones(m + 1)
            w[1:-1] = 2.0
            w /= 2 * m
        idx = np.arange(nt)[:, None] * m + np.arange(m + 1)[None, :]
        return np.einsum("kij,j->ki", blocks[idx].transpose(0, 2, 1), w)

    def sample(self, t) -> dict:
        """Vectorised over times t (shape (T,); a scalar is one time), for the runtime
        controllers: tip (T, 2) m (the line), theta (T, 2) rad and theta_d (T, 2) rad/s of
        the flexible nominal, q (T, nq), and u (T, 2) N m: the torque averaged over
        [t, t + control_dt] (t on the control grid), theta_dd (T, 2) rad/s². Outside the
        window the arm is at rest with zero torque. Compiled: numpy's linear interpolation
        (``np.interp``, bit for bit, tested) of every column in one call, about 15 µs for
        one time, so a controller may call it every tick."""
        t = np.atleast_1d(np.asarray(t, dtype=float)).ravel()
        nq = self.q.shape[1]
        rows = np.empty((t.size, nq + 6))
        _nominal_rows(t, self.t, self.q, self.qd, self.qdd, self._tick_u, self.t_start, self.settings.control_dt,
                      rows)
        tip, _, _ = self.line.tip(t)
        q = rows[:, :nq]
        return {"tip": tip, "theta": q[:, :2], "theta_d": rows[:, nq:nq + 2], "theta_dd": rows[:, nq + 2:nq + 4],
                "q": q, "u": rows[:, nq + 4:]}

    def state(self, t: float):
        """(q, q̇, q̈, u) of the nominal at time t (s), linearly interpolated on the grid;
        shapes (nq,) x 3 and (2,)."""
        t = float(t)
        col = lambda a: np.array([np.interp(t, self.t, a[:, j]) for j in range(a.shape[1])])  # noqa: E731
        return col(self.q), col(self.qd), col(self.qdd), col(self.u_grid)

    def _torque_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """(u (N, 2) N m, t (N,) s): the torque a run applies, where it is defined (the grid)."""
        return self.u_grid, self.t

    def check_torque_limits(self, limits) -> None:
        """Raise ParameterError, naming the time and the joint, if the nominal torque
        exceeds ``limits`` = (|u1|, |u2|) N m anywhere."""
        lim = np.asarray(limits, dtype=float)
        u, t = self._torque_samples()
        over = np.abs(u) > lim
        if over.any():
            i, j = np.argwhere(over)[0]
            peak = np.abs(u[:, j]).max()
            raise ParameterError(
                f"the flexible feed-forward of this {self.line.duration:g} s move needs |u{j + 1}| = "
                f"{abs(u[i, j]):.3g} N m at t = {t[i]:.3f} s (peak {peak:.3g} N m), above the "
                f"actuator limit {lim[j]:g} N m of joint {j + 1}: slow the move (duration) or raise the limits")

    def max_deflection(self) -> tuple[float, float]:
        """Largest tip deflection of link 1 and link 2 along the nominal, m: how far the
        inverse asks the arm to bend (the small-deflection model's validity)."""
        arm = AssumedModesArm(self.params)
        return tuple(float(np.max(np.abs(self.q[:, sl] @ md.tip)))
                     for sl, md in ((arm.i_eta1, arm.modes[0]), (arm.i_eta2, arm.modes[1])))

    def summary(self) -> dict:
        """Convergence and window facts as plain data (s, 1/s, N m, m)."""
        return {"method": self.settings.method, "max_deflection_m": list(self.max_deflection()),
                "n_modes": self.params.n_modes, "pre_s": self.pre_s, "post_s": self.post_s,
                "zero_rate_per_s": self.zero_rate, "iterations": self.iterations, "residual": self.residual,
                "start_rate": self.start_rate, "grid_step_s": float(self.t[1] - self.t[0]),
                "peak_torque_Nm": np.abs(self._torque_samples()[0]).max(axis=0).tolist(), "compute_s": self.compute_s,
                "stopped": self.stopped}


def _window(params: ArmParams, ref: ReferenceMotion, s: InversionSettings) -> tuple[float, float]:
    """(window length, z_min): the slowest zero-dynamics decay over the line's two ends."""
    rates = min(zero_dynamics_rates(params, ref.joints(tt)[0])[0] for tt in (0.0, ref.line.duration))
    w = s.window_s if s.window_s is not None else math.log(1.0 / s.decay) / rates
    return math.ceil(w / s.control_dt - 1e-9) * s.control_dt, float(rates)


class _Collocation:
    """The discretised boundary-value problem on one grid: residual, banded Newton solve,
    torques. Q is (N+1, nq) throughout."""

    def __init__(self, arm: AssumedModesArm, t: np.ndarray, h: float):
        self.arm, self.t, self.h = arm, t, h
        self.N, self.nq = t.size - 1, arm.nq
        # merit weights: each flexible force divided by its modal stiffness (the static
        # deflection it would cause), comparable with the tip rows (m) on any grid
        self.w_merit = np.ones(arm.nq)
        self.w_merit[2:] = 1.0 / (h * h * np.diag(arm.K)[2:])
        nq, N = self.nq, self.N
        # Banded Jacobian: unknown (i, j) touches residual rows of points i-1, i, i+1, so
        # with unknowns ordered point by point the bandwidth is 2 nq - 1 on either side.
        self.bw = bw = 2 * nq - 1
        # Where each Jacobian entry goes in LAPACK's gbtrf storage (bw spare rows on top):
        # J[r, c] -> ab[2 bw + r - c, c]. The tip rows of point i depend on Q_i; its flexible
        # rows (interior points) on Q_i-1, Q_i, Q_i+1 through the central differences.
        pts, rows2, cols = np.arange(N + 1), np.arange(2), np.arange(nq)
        r, c = pts[:, None, None] * nq + rows2[None, :, None], pts[:, None, None] * nq + cols[None, None, :]
        self.tip_at = (2 * bw + r - c, c)  # (N+1, 2, nq) each
        inner, flex = np.arange(1, N), np.arange(2, nq)
        r = inner[:, None, None, None] * nq + flex[None, None, :, None]
        c = (inner[:, None, None, None] - 1 + np.arange(3)[None, :, None, None]) * nq + cols[None, None, None, :]
        self.flex_at = (2 * bw + r - c, c)  # (N-1, 3, nq-2, nq) each
        ends = (np.array([0, N])[:, None] * nq + flex[None, :]).ravel()
        self.ends_at = (np.full(ends.size, 2 * bw), ends)  # the end points' flexible rows: Q itself

    def rates(self, Q):
        """(q̇, q̈) at the interior points by central differences, (N-1, nq) each."""
        h = self.h
        return (Q[2:] - Q[:-2]) / (2 * h), (Q[2:] - 2 * Q[1:-1] + Q[:-2]) / (h * h)

    def residual(self, Q, tip_d):
        # The flexible rows are multiplied by h²: their q̈ part becomes a second difference of
        # Q, of the size of the tip rows, which keeps the banded solve accurate (the torques
        # are second differences of its solution). Convergence is judged on :meth:`merit`.
        R = np.empty_like(Q)
        R[:, :2] = self.arm.tip_positions(Q) - tip_d
        qd, qdd = self.rates(Q)
        R[1:-1, 2:] = (self.h * self.h) * self.arm.inverse_dynamics_batch(Q[1:-1], qd, qdd)[:, 2:]
        R[0, 2:], R[-1, 2:] = Q[0, 2:], Q[-1, 2:]
        return R

    def jacobian(self, Q):
        """The Jacobian J(Q) of :meth:`residual` in LAPACK's banded storage (3 bw + 1,
        (N+1) nq), exact to rounding: the tip rows by complex step, the flexible rows from
        the compiled Jacobians of the generalised forces (AssumedModesArm.force_jacobians_batch)
        combined with the central differences: h² ∂τ/∂q − 2 M for Q_i and M ∓ (h/2) ∂τ/∂q̇
        for Q_i∓1."""
        bw, nq, N, h = self.bw, self.nq, self.N, self.h
        ab = np.zeros((3 * bw + 1, (N + 1) * nq))
        dtip = np.empty((N + 1, 2, nq))
        P = Q.astype(complex)
        for j in range(nq):
            P[:, j] += 1j * _CS
            dtip[:, :, j] = self.arm.tip_positions(P).imag / _CS
            P[:, j] = Q[:, j]
        ab[self.tip_at] = dtip
        qd, qdd = self.rates(Q)
        Jq, Jv, M = self.arm.force_jacobians_batch(Q[1:-1], qd, qdd)
        blocks = np.stack([M - 0.5 * h * Jv, h * h * Jq - 2.0 * M, M + 0.5 * h * Jv], axis=1)  # (N-1, 3, nq, nq)
        ab[self.flex_at] = blocks[:, :, 2:, :]
        ab[self.ends_at] = 1.0
        return ab

    def factor(self, Q):
        """The Jacobian of :meth:`residual` at Q (:meth:`jacobian`), LU-factored once:
        returns ``step(R)``, the S with J(Q) S = −R (one banded back-substitution)."""
        bw, nq, N = self.bw, self.nq, self.N
        ab = self.jacobian(Q)
        lu, piv, info = sla.lapack.dgbtrf(ab, bw, bw, overwrite_ab=True)
        if info != 0:
            raise NumericalError(f"stable inversion: singular Newton system (LAPACK dgbtrf info {info})")

        def step(R):
            x, info = sla.lapack.dgbtrs(lu, bw, bw, -R.ravel(), piv)
            if info != 0 or not np.all(np.isfinite(x)):
                raise NumericalError(f"stable inversion: banded solve failed (LAPACK dgbtrs info {info})")
            return x.reshape(N + 1, nq)

        return step

    def merit(self, R):
        """The residual in m (tip rows) and modal amplitude (flexible rows), (N+1, nq)."""
        return R * self.w_merit

    def newton(self, Q, tip_d, tol: float, max_iter: int):
        """Damped Newton from Q: (Q, iterations, largest merit residual, converged).
        Converged when the largest :meth:`merit` residual is below ``tol``."""
        R = self.residual(Q, tip_d)
        for k in range(1, max_iter + 1):
            if float(np.max(np.abs(self.merit(R)))) < tol:
                return Q, k - 1, float(np.max(np.abs(self.merit(R)))), True
            S = self.factor(Q)(R)
            r0, a = np.linalg.norm(self.merit(R)), 1.0
            while True:  # backtracking on the merit norm
                Qn = Q + a * S
                Rn = self.residual(Qn, tip_d)
                if np.all(np.isfinite(Rn)) and np.linalg.norm(self.merit(Rn)) <= (1 - 1e-4 * a) * r0:
                    break
                a *= 0.5
                if a < 1e-6:
                    return Q, k, float(np.max(np.abs(self.merit(R)))), False
            Q, R = Qn, Rn
        res = float(np.max(np.abs(self.merit(R))))
        return Q, max_iter, res, res < tol

    def torques(self, Q):
        """(q̇, q̈, u) on the grid: rates (N+1, nq) (zero at the two ends) and the joint
        torques (N+1, 2), N m (the ends copy their neighbours)."""
        qd, qdd = np.zeros_like(Q), np.zeros_like(Q)
        qd[1:-1], qdd[1:-1] = self.rates(Q)
        U = np.zeros((self.N + 1, 2), dtype=Q.dtype)
        U[1:-1] = self.arm.inverse_dynamics_batch(Q[1:-1], qd[1:-1], qdd[1:-1])[:, :2]
        U[0], U[-1] = U[1], U[-2]
        return qd, qdd, U


def _fixed_point(col: _Collocation, step, Q, tip_d, s: InversionSettings):
    """Bayo's iteration Q ← Q − J₀⁻¹ R(Q) with the Jacobian J₀ about the rigid motion held
    fixed (``step``), from the linearised inverse Q: (best Q, iterations, why it stopped).

    Each step moves the second-order terms of the last iterate to the right-hand side. Where
    the exact inverse exists the iteration converges (linearly) to it; where it does not (the
    decoupling singularity, module docstring) the residual first falls, then grows again as
    the iterates pick up the direction the tip cannot follow. It stops at the smallest
    residual: below ``tol`` ("converged"), at the first step that does not reduce it
    ("smallest residual", the best least-residual iterate is kept) or after ``max_iter``."""
    R = col.residual(Q, tip_d)
    best = float(np.max(np.abs(col.merit(R))))
    for it in range(2, s.max_iter + 1):
        if best < s.tol:
            return Q, it - 1, "converged"
        with np.errstate(all="ignore"):
            Qn = Q + step(R)
            Rn = col.residual(Qn, tip_d)
            res = float(np.max(np.abs(col.merit(Rn))))
        if not res < best:
            return Q, it - 1, "smallest residual"
        Q, R, best = Qn, Rn, res
    return Q, s.max_iter, "converged" if best < s.tol else "max_iter"


def stable_inversion(params: ArmParams, line: TipLine | None = None,
                     settings: InversionSettings | None = None) -> FlexibleNominal:
    """The flexible nominal motion and torques along ``line`` for the arm ``params``
    (``params.n_modes`` modes per link); see the module docstring for the method.

    Computed once per process for equal arguments (the torque limits are checked on each
    call) and shared, so its arrays are read-only: the nominal a run follows
    (:func:`flexible_nominal`) is the one a user computed with the same settings.

    Raises:
        ParameterError: the motion needs more torque than ``settings.torque_limits``
            (the message names the time and the joint), or the tip has no stable inverse.
        NumericalError: Newton did not converge (the message gives iterations and residual).
    """
    line = line or TipLine()
    s = settings or InversionSettings()
    nominal = _inverse(params, line, replace(s, torque_limits=None))
    if s.torque_limits is not None:
        nominal = replace(nominal, settings=s)
        nominal.check_torque_limits(s.torque_limits)
    return nominal


def clear_inverse_cache() -> None:
    """Forget the inverses computed so far in this process: the next :func:`stable_inversion`
    computes afresh (what a benchmark of its time needs)."""
    _inverse.cache_clear()


@lru_cache(maxsize=32)
def _inverse(params: ArmParams, line: TipLine, s: InversionSettings) -> FlexibleNominal:
    """:func:`stable_inversion` without the torque-limit check, cached."""
    t_begin = time.perf_counter()
    arm = AssumedModesArm(params)
    ref = ReferenceMotion(params, line)
    window, zmin = _window(params, ref, s)
    h = s.control_dt / s.substeps
    T = line.duration
    n_pre = int(round(window / h))
    t = np.arange(-n_pre, int(round((T + window) / h)) + 1) * h
    col = _Collocation(arm, t, h)
    tip_full = line.tip(t)[0]
    p0 = np.asarray(line.start, dtype=float)

    def rigid_guess(lam):
        sub = replace(line, end=tuple(p0 + lam * (np.asarray(line.end) - p0)))
        Q = np.zeros((t.size, arm.nq))
        Q[:, :2] = ReferenceMotion(params, sub).sample(np.clip(t, 0.0, T))["theta"]
        return Q

    Q = rigid_guess(1.0)
    stopped = "one step"
    if s.method in ("linear", "iterative"):
        # The Jacobian about the rigid motion, factored once: one step of it is the
        # linearised inverse; repeated on the full model's residual it is Bayo's iteration.
        step = col.factor(Q)
        Q = Q + step(col.residual(Q, tip_full))
        it = 1
        if s.method == "iterative":
            Q, it, stopped = _fixed_point(col, step, Q, tip_full, s)
    else:
        # Continuation on the length of the move (fraction lam of the line): short moves
        # bend the arm little, and each solution starts Newton close to the next.
        lam, dlam, it, Q = 0.0, 1.0, 0, None
        while lam < 1.0:
            target = min(1.0, lam + dlam)
            start = rigid_guess(target) if Q is None else Q
            Qn, k, res, ok = col.newton(start, p0 + target * (tip_full - p0), s.tol, s.max_iter)
            it += k
            if ok:
                Q, lam = Qn, target
                dlam = min(2 * dlam, 1.0 - lam) if lam < 1.0 else dlam
            else:
                dlam /= 2
                if dlam < 1.0 / 64:
                    raise NumericalError(
                        f"stable inversion (nonlinear) failed at {100 * target:.1f} % of the line (residual "
                        f"{res:.3g} after {k} Newton iterations): the tip's decoupling matrix J M⁻¹ B of the "
                        f"truncated model turns singular under the deflections this {T:g} s move needs; use "
                        "method='iterative' or slow the move")
        stopped = "converged"
    res = float(np.max(np.abs(col.merit(col.residual(Q, tip_full)))))
    qd, qdd, U = col.torques(Q)
    for arr in (t, Q, qd, qdd, U):
        arr.flags.writeable = False  # shared by every caller with these arguments
    return FlexibleNominal(params=params, line=line, settings=s, t=t, q=Q, qd=qd, qdd=qdd, u_grid=U,
                           pre_s=n_pre * h, post_s=t[-1] - T, zero_rate=zmin, iterations=it, residual=res, stopped=stopped,
                           start_rate=float(np.max(np.abs(qd[1]))), compute_s=time.perf_counter() - t_begin)


def flexible_nominal(params: ArmParams, line: TipLine, control_dt: float = CONTROL_DT) -> FlexibleNominal:
    """:func:`stable_inversion` with the default settings at this control period (s) and no
    torque-limit check (a run checks its own limits), computed once per process: the
    nominal that runs follow and that design plants along the motion are linearised about."""
    return stable_inversion(params, line, InversionSettings(control_dt=control_dt, torque_limits=None))


@njit(cache=True)
def _interp_at(x, xp, fp, col, left, right):
    """``np.interp(x, xp, fp[:, col], left, right)`` at one x, with numpy's own formula and
    special cases (a node returns its value exactly), so the two agree bit for bit."""
    n = xp.shape[0]
    if x != x:
        return x
    if x < xp[0]:
        return left
    if x > xp[n - 1]:
        return right
    if x == xp[n - 1]:
        return fp[n - 1, col]
    lo, hi = 0, n - 1  # xp[lo] <= x < xp[hi]
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    if xp[lo] == x:
        return fp[lo, col]
    slope = (fp[lo + 1, col] - fp[lo, col]) / (xp[lo + 1] - xp[lo])
    r = slope * (x - xp[lo]) + fp[lo, col]
    if r != r:  # numpy's fallback for a non-finite slope
        r = slope * (x - xp[lo + 1]) + fp[lo + 1, col]
        if r != r and fp[lo, col] == fp[lo + 1, col]:
            r = fp[lo, col]
    return r


@njit(cache=True)
def _nominal_rows(t, xp, q, qd, qdd, tick_u, t_start, dt, out):
    """out[i] = [q (nq), θ̇ (2), θ̈ (2), u (2)] of a FlexibleNominal at t[i]: q held at its end
    values outside the grid, the rates zero there, u the tick torque of the control period
    starting at t[i] (zero outside the window)."""
    nq, nk, last = q.shape[1], tick_u.shape[0], q.shape[0] - 1
    for i in range(t.shape[0]):
        x = t[i]
        for c in range(nq):
            out[i, c] = _interp_at(x, xp, q, c, q[0, c], q[last, c])
        for c in range(2):
            out[i, nq + c] = _interp_at(x, xp, qd, c, 0.0, 0.0)
            out[i, nq + 2 + c] = _interp_at(x, xp, qdd, c, 0.0, 0.0)
        k = np.rint((x - t_start) / dt)
        inside = 0 <= k < nk
        out[i, nq + 4] = tick_u[int(k), 0] if inside else 0.0
        out[i, nq + 5] = tick_u[int(k), 1] if inside else 0.0
