"""The reference motion: a straight tip line with a Gaussian speed profile, its inverse
kinematics (elbow down, θ2 < 0), and the rigid arm's feed-forward torque u_n(t).

Speed profile, a Gaussian bell g(t) = exp(−(t − T/2)² / (2σ²)), σ = width·T, made to start
and end exactly at rest (s(0) = 0, s(T) = 1, ṡ = 0 at both ends):

    "smooth" (default):  ṡ(t) = (g(t) − g(0) − g'(0) t (T − t) / T) / Z,
    "truncated":         ṡ(t) = (g(t) − g(0)) / Z,

with Z the integral of the numerator over [0, T], or

    "gevrey":            s(t) = φ(t/T),  φ(τ) = f(τ) / (f(τ) + f(1 − τ)),  f(x) = exp(−1/x),

the C∞ transition from 0 to 1 whose derivatives of every order vanish at both ends (Tu, *An
Introduction to Manifolds*, 2nd ed., 2011, Sec. 13.1; a Gevrey-class function of order 2, as
used for motion planning of flexible systems: Laroche, Martin & Rouchon, *Int. J. Robust
Nonlinear Control* 10 (2000) 629-643). With u = 1/τ − 1/(1 − τ), φ = 1/(1 + eᵘ),
φ' = φ(1 − φ) k and φ'' = φ'(1 − 2φ) k + φ(1 − φ) k', k = 1/τ² + 1/(1 − τ)². Its jerk and
every higher derivative are continuous, so no inverse meets a jump at the end of the move;
its peak speed is 2/T (the bell's 2.4/T). The truncated bell's acceleration jumps at
both ends (by g'(0)/Z, 1.1 % of its peak at width 1/6); every inverse-dynamics torque jumps
with it, and the flexible arm's stable inverse turns that jump into a torque step (2.5 N m
at the end of the default move with one mode per link, 147 N m with two), so the default
profile subtracts the parabola that makes s̈(0) = s̈(T) = 0 (acceleration continuous, 5 % of
the peak speed at mid-move). Position, velocity and acceleration are closed form (erf);
before t = 0 and after T the tip holds still.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np
from numba import njit

from flexarm_mj.constants import DEFAULT_DURATION_S, DEFAULT_LINE_END, DEFAULT_LINE_START, SPEED_PROFILES
from flexarm_mj.errors import ParameterError
from flexarm_mj.model.params import ArmParams
from flexarm_mj.model.rigid import RigidArm

__all__ = ["TipLine", "inverse_kinematics", "ReferenceMotion", "reference_motion", "DEFAULT_DURATION_S",
           "SPEED_PROFILES"]

#: Default σ/T of the Gaussian speed profile: ±3σ spans the move.
DEFAULT_WIDTH = 1.0 / 6.0


def _finite_point(name, p):
    p = np.asarray(p, dtype=float)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise ParameterError(f"TipLine.{name} must be a finite (x, y) point in m, got {p!r}")
    return p


@dataclass(frozen=True)
class TipLine:
    """A straight tip line with a Gaussian speed profile.

    Attributes:
        start, end: (x, y) in the base frame, m.
        duration: T, s, > 0.
        width: σ/T of the speed profile, in [0.05, 1].
        speed_profile: "smooth" (acceleration continuous, zero at both ends), "truncated"
            (the bell cut at its ends; acceleration jumps there) or "gevrey" (C∞: every
            derivative continuous and zero at both ends; ``width`` is not used).
    """

    start: tuple = DEFAULT_LINE_START
    end: tuple = DEFAULT_LINE_END
    duration: float = DEFAULT_DURATION_S
    width: float = DEFAULT_WIDTH
    speed_profile: str = "smooth"

    def __post_init__(self):
        if self.speed_profile not in SPEED_PROFILES:
            raise ParameterError(f"TipLine.speed_profile must be one of {SPEED_PROFILES}, got {self.speed_profile!r}")
        # tuples of floats, so that equal lines hash alike (designs are cached by spec)
        object.__setattr__(self, "start", tuple(float(v) for v in _finite_point("start", self.start)))
        object.__setattr__(self, "end", tuple(float(v) for v in _finite_point("end", self.end)))
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration)
                and self.duration > 0):
            raise ParameterError(f"TipLine.duration must be > 0 s, got {self.duration!r}")
        if not (isinstance(self.width, (int, float)) and 0.05 <= self.width <= 1.0):
            raise ParameterError(f"TipLine.width (σ/T) must be in [0.05, 1], got {self.width!r}")

    @property
    def p0(self):
        return np.asarray(self.start, dtype=float)

    @property
    def delta(self):
        return np.asarray(self.end, dtype=float) - self.p0

    @cached_property
    def _profile_constants(self) -> tuple[float, float, float]:
        """(T, σ, c) of :func:`_profile_kernel`: c = g'(0)/T, the subtracted parabola's weight;
        σ = 0 selects the C∞ ("gevrey") transition (the compiled kernels keep one signature)."""
        T, sig = float(self.duration), self.width * self.duration
        if self.speed_profile == "gevrey":
            return T, 0.0, 0.0
        g0 = math.exp(-((T / 2) ** 2) / (2 * sig**2))
        c = (T / 2) / sig**2 * g0 / T if self.speed_profile == "smooth" else 0.0
        return T, sig, c

    def profile(self, t):
        """(s, ṡ, s̈) at times t (s), each shaped like t; s ∈ [0, 1]."""
        t = np.asarray(t, dtype=float)
        out = np.empty((t.size, 3))
        _profile_kernel(t.ravel(), *self._profile_constants, out)
        return out[:, 0].reshape(t.shape), out[:, 1].reshape(t.shape), out[:, 2].reshape(t.shape)

    def tip(self, t):
        """(p, ṗ, p̈) of the reference tip at times t: each shape t.shape + (2,), m, m/s, m/s²."""
        t = np.asarray(t, dtype=float)
        out = np.empty((t.size, 6))
        _tip_kernel(t.ravel(), *self._line_constants, out)
        shape = t.shape + (2,)
        return out[:, 0:2].reshape(shape), out[:, 2:4].reshape(shape), out[:, 4:6].reshape(shape)

    @cached_property
    def _line_constants(self) -> tuple[float, ...]:
        """(T, σ, c, x0, y0, dx, dy) of the compiled kernels: the profile's and the line's."""
        return (*self._profile_constants, *map(float, self.p0), *map(float, self.delta))


def inverse_kinematics(p, l1: float, l2: float) -> np.ndarray:
    """Elbow-down (θ2 < 0) joint angles reaching tip position p = (x, y), rad, shape (2,).

    Raises ValueError when p is outside the annulus |l1 − l2| < r < l1 + l2 or on its
    boundary (the singular stretched or folded arm), naming the point.
    """
    x, y = float(p[0]), float(p[1])
    r2 = x * x + y * y
    c2 = (r2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    if not -1.0 < c2 < 1.0:
        raise ParameterError(
            f"tip point ({x:.6g}, {y:.6g}) m is at distance {math.sqrt(r2):.6g} m from the base; "
            f"reachable without a singularity is |l1 - l2| < r < l1 + l2 = {l1 + l2:.6g} m")
    t2 = -math.acos(c2)
    t1 = math.atan2(y, x) - math.atan2(l2 * math.sin(t2), l1 + l2 * math.cos(t2))
    return np.array([t1, t2])


@dataclass(frozen=True)
class ReferenceMotion:
    """The nominal joint motion along a tip line and its rigid feed-forward torque.

    Attributes:
        params: the arm (lengths and mass distribution of the rigid counterpart).
        line: the tip line.
    """

    #: What a feed-forward following this nominal is called (FeedForward.metadata).
    feedforward_kind = "rigid"

    params: ArmParams
    line: TipLine = field(default_factory=TipLine)

    def __post_init__(self):
        l1, l2 = self.params.link1.length, self.params.link2.length
        p0, d = self.line.p0, self.line.delta
        # The distance to the base along the line is convex in s: check its extremes.
        s_star = float(np.clip(-(p0 @ d) / (d @ d), 0.0, 1.0)) if d @ d > 0 else 0.0
        for s in (0.0, s_star, 1.0):
            pt = p0 + s * d
            try:
                inverse_kinematics(pt, l1, l2)
            except ValueError as exc:
                which = {0.0: "start", 1.0: "end"}.get(s, f"s = {s:.4f} of the line")
                raise ParameterError(f"the tip line does not stay in the workspace at its {which}: {exc}") from None
            r = float(np.hypot(*pt))
            if r >= l1 + l2 - 1e-9 or r <= abs(l1 - l2) + 1e-9:
                raise ParameterError(f"the tip line passes through the singular configuration at {pt}")

    @cached_property
    def rigid(self) -> RigidArm:
        return RigidArm(self.params)

    def joints(self, t):
        """(θ, θ̇, θ̈) of the elbow-down rigid arm at scalar time t, each (2,), rad, rad/s, rad/s²."""
        r = self._sample_rows(np.array([float(t)]))[0]
        return r[2:4], r[4:6], r[6:8]

    def feedforward(self, t) -> np.ndarray:
        """u_n(t): the rigid arm's inverse-dynamics torque along the reference, N m, (2,)."""
        return self._sample_rows(np.array([float(t)]))[0, 8:10]

    def sample(self, t):
        """Vectorised over times t (shape (T,); a scalar is one time): dict of tip (T, 2) m,
        theta, theta_d, theta_dd (T, 2) rad, rad/s, rad/s², and u (T, 2) N m, the rigid
        arm's inverse dynamics. Compiled (a few µs a call), so a controller may call it
        every tick."""
        rows = self._sample_rows(np.atleast_1d(np.asarray(t, dtype=float)).ravel())
        return {"tip": rows[:, 0:2], "theta": rows[:, 2:4], "theta_d": rows[:, 4:6], "theta_dd": rows[:, 6:8],
                "u": rows[:, 8:10]}

    @cached_property
    def _sample_constants(self) -> tuple:
        rg = self.rigid
        return (*self.line._line_constants, float(rg.l1), float(rg.l2), float(rg.a1), float(rg.a2), float(rg.a3))

    def _sample_rows(self, t: np.ndarray) -> np.ndarray:
        """(T, 10) rows [tip x, y, θ1, θ2, θ̇1, θ̇2, θ̈1, θ̈2, u1, u2] at times t (T,)."""
        out = np.empty((t.shape[0], 10))
        _reference_kernel(t, *self._sample_constants, out)
        return out

    # ------------------------------------------------------------ the θ2 parameterisation
    @cached_property
    def _branch(self):
        p0, d = self.line.p0, self.line.delta
        s_star = float(np.clip(-(p0 @ d) / (d @ d), 0.0, 1.0))
        return p0, d, s_star

    @cached_property
    def theta2_range(self) -> tuple[float, float]:
        """(lo, hi) θ2 range of the frozen family, rad: from θ2 at the start to θ2 at the
        end, restricted to the monotone part of θ2 along the line (the part that ends at
        the line's end). For the default line: (−90°, −36.4°); θ2 dips to −90.16° first."""
        l1, l2 = self.rigid.l1, self.rigid.l2
        p0, d, s_star = self._branch
        a = inverse_kinematics(p0, l1, l2)[1]
        b = inverse_kinematics(p0 + s_star * d, l1, l2)[1]
        e = inverse_kinematics(p0 + d, l1, l2)[1]
        lo_b, hi_b = min(b, e), max(b, e)
        lo, hi = min(a, e), max(a, e)
        return (max(lo, lo_b), min(hi, hi_b))

    @cached_property
    def _time_of_s(self):
        t = np.linspace(0.0, self.line.duration, 4001)
        return self.line.profile(t)[0], t

    def time_at_theta2(self, theta2: float) -> float:
        """The time (s, in [0, T]) at which the tip passes the path configuration with this
        θ2 (rad, inside :attr:`theta2_range`)."""
        tip = self.rigid.tip_position(self.configuration_at_theta2(theta2))
        d = self.line.delta
        s = float(np.clip((tip - self.line.p0) @ d / (d @ d), 0.0, 1.0))
        return float(np.interp(s, *self._time_of_s))

    def configuration_at_theta2(self, theta2: float) -> np.ndarray:
        """(θ1, θ2) of the path configuration with this θ2 on the monotone part, rad.

        Raises ValueError outside :attr:`theta2_range`, giving the range in degrees.
        """
        lo, hi = self.theta2_range
        tol = 1e-12
        if not (lo - tol <= theta2 <= hi + tol):
            raise ParameterError(
                f"theta2 = {math.degrees(theta2):.4f} deg is outside the path's range "
                f"[{math.degrees(lo):.4f}, {math.degrees(hi):.4f}] deg")
        return np.array([_path_theta1(float(theta2), *self._path_constants), theta2])

    @cached_property
    def _path_constants(self) -> tuple[float, ...]:
        """(l1, l2, x0, y0, dx, dy, s*) of :func:`_path_theta1`."""
        p0, d, s_star = self._branch
        return (float(self.rigid.l1), float(self.rigid.l2), *map(float, p0), *map(float, d), s_star)


@lru_cache(maxsize=16)
def reference_motion(params: ArmParams, line: TipLine) -> ReferenceMotion:
    """The :class:`ReferenceMotion` of an arm and a tip line, built once per process and
    shared: a design's reference and a run's rigid nominal are the same object, and a run
    that needs no design gets it without building one."""
    return ReferenceMotion(params, line)


@njit(cache=True)
def _profile_scalars(T, sig, c):
    """(g0, e0, Z) of the speed profile: g(0), erf(T / (2√2 σ)) and the normaliser Z, the
    same for every time of a line (computed once per kernel call; unused by the C∞ one)."""
    if sig <= 0.0:
        return 0.0, 0.0, 1.0
    g0 = math.exp(-((T / 2) ** 2) / (2 * sig**2))
    e0 = math.erf(T / (2 * math.sqrt(2.0) * sig))
    return g0, e0, sig * math.sqrt(2 * math.pi) * e0 - T * g0 - c * T**3 / 6


@njit(cache=True)
def _profile_at(t, T, sig, c, g0, e0, Z):
    """(s, ṡ, s̈) of the speed profile at one time t (s); T, σ, c as in
    TipLine._profile_constants, g0, e0, Z from :func:`_profile_scalars`."""
    if sig <= 0.0:
        return _transition_at(t, T)
    r2 = math.sqrt(2.0)
    tc = min(max(t, 0.0), T)
    g = math.exp(-((tc - T / 2) ** 2) / (2 * sig**2))
    s = (sig * math.sqrt(math.pi / 2) * (math.erf((tc - T / 2) / (r2 * sig)) + e0) - g0 * tc
         - c * (T * tc**2 / 2 - tc**3 / 3)) / Z
    if 0.0 < t < T:
        return s, (g - g0 - c * tc * (T - tc)) / Z, (-(tc - T / 2) / sig**2 * g - c * (T - 2 * tc)) / Z
    return s, 0.0, 0.0


@njit(cache=True)
def _transition_at(t, T):
    """(s, ṡ, s̈) of the C∞ transition φ(t/T) at one time t (s) (module docstring)."""
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= T:
        return 1.0, 0.0, 0.0
    tau = t / T
    u = 1.0 / tau - 1.0 / (1.0 - tau)
    if u > 0.0:  # φ = 1/(1 + eᵘ) without overflow
        e = math.exp(-u)
        phi = e / (1.0 + e)
    else:
        phi = 1.0 / (1.0 + math.exp(u))
    k = 1.0 / tau**2 + 1.0 / (1.0 - tau) ** 2
    dk = -2.0 / tau**3 + 2.0 / (1.0 - tau) ** 3
    w = phi * (1.0 - phi)
    d1 = w * k
    return phi, d1 / T, (d1 * (1.0 - 2.0 * phi) * k + w * dk) / T**2


@njit(cache=True)
def _profile_kernel(t, T, sig, c, out):
    """out[i] = (s, ṡ, s̈) at t[i] (T,): out (T, 3)."""
    g0, e0, Z = _profile_scalars(T, sig, c)
    for i in range(t.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = _profile_at(t[i], T, sig, c, g0, e0, Z)


@njit(cache=True)
def _tip_kernel(t, T, sig, c, px, py, dx, dy, out):
    """out[i] = [p (2), ṗ (2), p̈ (2)] of the tip line p0 + s(t) d at t[i]: out (T, 6)."""
    g0, e0, Z = _profile_scalars(T, sig, c)
    for i in range(t.shape[0]):
        s, sd, sdd = _profile_at(t[i], T, sig, c, g0, e0, Z)
        out[i, 0], out[i, 1] = px + s * dx, py + s * dy
        out[i, 2], out[i, 3], out[i, 4], out[i, 5] = sd * dx, sd * dy, sdd * dx, sdd * dy


@njit(cache=True)
def _elbow_down(x, y, l1, l2):
    """(θ1, θ2) of the elbow-down arm (θ2 ≤ 0) with its tip at (x, y), rad (the cosine of θ2
    clamped to [−1, 1]: the callers' points are reachable)."""
    c2 = min(max((x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0), 1.0)
    t2 = -math.acos(c2)
    return math.atan2(y, x) - math.atan2(l2 * math.sin(t2), l1 + l2 * math.cos(t2)), t2


@njit(cache=True)
def _path_theta1(theta2, l1, l2, px, py, dx, dy, s_star):
    """θ1 of the path configuration with this θ2 (rad): its tip is the point p0 + s d of the
    line at the distance from the base that θ2 sets, s the root of |p0 + s d|² = r² on
    [s*, 1] (the monotone part), clamped to it."""
    r2 = l1 * l1 + l2 * l2 + 2 * l1 * l2 * math.cos(theta2)
    a, b, c = dx * dx + dy * dy, 2 * (px * dx + py * dy), px * px + py * py - r2
    sq = math.sqrt(max(b * b - 4 * a * c, 0.0))
    s, best = 0.0, math.inf
    for sgn in (1.0, -1.0):  # the first root inside [s*, 1], else the one nearer to it
        r = (-b + sgn * sq) / (2 * a)
        key = 0.0 if s_star - 1e-12 <= r <= 1 + 1e-12 else abs(r - 0.5) + 10
        if key < best:
            s, best = r, key
    s = min(max(s, s_star), 1.0)
    return _elbow_down(px + s * dx, py + s * dy, l1, l2)[0]


@njit(cache=True)
def _reference_kernel(t, T, sig, c, px, py, dx, dy, l1, l2, a1, a2, a3, out):
    """out[i] = [tip (2), θ (2), θ̇ (2), θ̈ (2), u (2)] at t[i]: the tip on the line p0 + s d,
    elbow-down inverse kinematics, θ̇ = J⁻¹ ṗ, θ̈ = J⁻¹ (p̈ − J̇ θ̇) and the rigid arm's
    inverse dynamics u = M(θ2) θ̈ + C(θ, θ̇) (M11 = a1 + 2 a3 cos θ2, M12 = a2 + a3 cos θ2,
    M22 = a2; :class:`~flexarm_mj.model.rigid.RigidArm`, which a test keeps equal)."""
    g0, e0, Z = _profile_scalars(T, sig, c)
    for i in range(t.shape[0]):
        s, sd, sdd = _profile_at(t[i], T, sig, c, g0, e0, Z)
        x, y = px + s * dx, py + s * dy
        t1, t2 = _elbow_down(x, y, l1, l2)
        s1, co1, s12, c12 = math.sin(t1), math.cos(t1), math.sin(t1 + t2), math.cos(t1 + t2)
        # J = [[a, b], [c, d]]; det = l1 l2 sin θ2.
        ja, jb = -l1 * s1 - l2 * s12, -l2 * s12
        jc, jd = l1 * co1 + l2 * c12, l2 * c12
        det = ja * jd - jb * jc
        w1 = (jd * sd * dx - jb * sd * dy) / det
        w2 = (-jc * sd * dx + ja * sd * dy) / det
        w12 = w1 + w2
        r0 = sdd * dx + l1 * co1 * w1**2 + l2 * c12 * w12**2
        r1 = sdd * dy + l1 * s1 * w1**2 + l2 * s12 * w12**2
        al1 = (jd * r0 - jb * r1) / det
        al2 = (-jc * r0 + ja * r1) / det
        cth2, sth2 = math.cos(t2), math.sin(t2)
        m11, m12 = a1 + 2 * a3 * cth2, a2 + a3 * cth2
        h = a3 * sth2
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = x, y, t1, t2
        out[i, 4], out[i, 5], out[i, 6], out[i, 7] = w1, w2, al1, al2
        out[i, 8] = m11 * al1 + m12 * al2 - h * (2 * w1 * w2 + w2**2)
        out[i, 9] = m12 * al1 + a2 * al2 + h * w1**2
