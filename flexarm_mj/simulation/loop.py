"""The fixed-rate closed loop shared by every plant, its result and metrics."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flexarm_mj.constants import MAX_TIP_ERROR_M
from flexarm_mj.errors import ParameterError, ProtocolError, SimulationDiverged
from flexarm_mj.protocols import Controller, Plant

__all__ = ["LoopOptions", "LoopResult", "run_loop"]


@dataclass(frozen=True)
class LoopOptions:
    """Sampled-data effects applied between plant and controller.

    Attributes:
        noise_std: standard deviation of white measurement noise per sensor (SENSOR_NAMES
            order: m, m, rad, rad, rad/s, rad/s); None for none.
        delay: 0 or 1 control samples of measurement delay.
        torque_limit: |u_i| ≤ limit_i (N m): one number for both joints, a pair, or None.
        max_tip_error: a tip error above this (m) ends the run as diverged.
        max_saturation_s: torque saturated in more than 80 % of the ticks of any window
            this long (s) ends the run as diverged: a loop that stays bounded only because
            the motors saturate (bang-bang) is an unstable loop in a limit cycle.
        seed: seed of the noise generator (same seed, same run).
    """

    noise_std: tuple | None = None
    delay: int = 0
    torque_limit: float | tuple | None = None
    max_tip_error: float = MAX_TIP_ERROR_M
    max_saturation_s: float = 0.5
    seed: int = 0

    @property
    def torque_limits(self) -> tuple[float, float] | None:
        """(|u1|, |u2|) limits, N m, or None (also None for a malformed value)."""
        t = self.torque_limit
        if t is None:
            return None
        try:
            vals = (float(t), float(t)) if isinstance(t, (int, float)) else tuple(float(v) for v in t)
        except (TypeError, ValueError):
            return None
        return vals if len(vals) == 2 else None

    def __post_init__(self):
        if self.delay not in (0, 1):
            raise ParameterError(f"LoopOptions.delay must be 0 or 1 samples, got {self.delay!r}")
        if self.torque_limit is not None:
            lim = self.torque_limits
            if lim is None or not all(math.isfinite(v) and v > 0 for v in lim):
                raise ParameterError(f"LoopOptions.torque_limit must be one number or a pair > 0 N m, "
                                     f"got {self.torque_limit!r}")
        if not self.max_tip_error > 0:
            raise ParameterError(f"LoopOptions.max_tip_error must be > 0 m, got {self.max_tip_error!r}")
        if self.noise_std is not None:
            ns = np.asarray(self.noise_std, dtype=float)
            if ns.shape != (6,) or np.any(ns < 0) or not np.all(np.isfinite(ns)):
                raise ParameterError("LoopOptions.noise_std must be 6 non-negative numbers (one per sensor)")


@dataclass
class LoopResult:
    """A closed-loop run. Arrays over the T logged ticks.

    Attributes:
        t: (T,) s.  sensors: (T, 6) as the plant reported them (before noise).
        torque: (T, 2) N m applied.  tip_ref: (T, 2) m.  theta_ref: (T, 2) rad.
        q: (T, nq) assumed-modes coordinates where the plant has them, else None.
        diverged_at: time of divergence (s) or None; reason: its message.
    """

    t: np.ndarray
    sensors: np.ndarray
    torque: np.ndarray
    tip_ref: np.ndarray
    theta_ref: np.ndarray
    q: np.ndarray | None = None
    diverged_at: float | None = None
    reason: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def stable(self) -> bool:
        return self.diverged_at is None

    @property
    def tip(self) -> np.ndarray:
        return self.sensors[:, :2]

    @property
    def tip_error(self) -> np.ndarray:
        return np.linalg.norm(self.sensors[:, :2] - self.tip_ref, axis=1)

    def metrics(self) -> dict:
        """Tip error (m) RMS, max and final over the move and the settle (t >= 0; a
        flexible nominal's pre-actuation before t = 0 is reported apart, as
        ``max_tip_error_pre_m``), RMS over the move and over the settle apart when the run
        records its move duration (with their maxima, and ``settle_s``, the settle length
        every figure over t >= 0 depends on: the feed-forward-only arm coasts after the
        move, so its errors grow with it), peak |torque| (N m) over the whole run, stability."""
        e = self.tip_error
        after = self.t >= -1e-12
        ea = e[after]
        out = {
            "stable": self.stable,
            "diverged_at_s": self.diverged_at,
            "rms_tip_error_m": float(np.sqrt(np.mean(ea**2))) if ea.size else float("nan"),
            "max_tip_error_m": float(np.max(ea)) if ea.size else float("nan"),
            "final_tip_error_m": float(e[-1]) if e.size else float("nan"),
            "peak_torque_Nm": float(np.max(np.abs(self.torque))) if e.size else float("nan"),
            "saturated_fraction": self.meta.get("saturated_ticks", 0) / max(e.size, 1),
            "duration_s": float(self.t[-1]) if e.size else 0.0,
            "max_tip_error_pre_m": float(np.max(e[~after])) if (~after).any() else 0.0,
        }
        move = self.meta.get("run", {}).get("design", {}).get("line", {}).get("duration_s")
        if move is not None:
            out["settle_s"] = max(float(self.t[-1]) - move, 0.0) if e.size else 0.0
            for key, sel in (("move", after & (self.t <= move + 1e-12)), ("settle", self.t > move + 1e-12)):
                out[f"rms_{key}_tip_error_m"] = float(np.sqrt(np.mean(e[sel] ** 2))) if sel.any() else None
                out[f"max_{key}_tip_error_m"] = float(np.max(e[sel])) if sel.any() else None
        return out


def run_loop(plant: Plant, controller: Controller, t_final: float, *, reference=None,
             options: LoopOptions | None = None, raise_on_divergence: bool = False,
             t_start: float = 0.0) -> LoopResult:
    """Run ``controller`` on ``plant`` every plant.control_dt from t_start to t_final.

    At tick k (t = t_start + k·dt) the loop reads ``plant.sensors()`` (6,), applies noise and delay,
    calls ``controller(t, seen)`` -> torque (2,) N m, saturates it and holds it for one
    period (``plant.step``). A divergence ends the run: the result keeps what was logged
    up to it and records when and why (or re-raises with raise_on_divergence).

    Args:
        plant: a :class:`~flexarm_mj.protocols.Plant`.  controller: a
            :class:`~flexarm_mj.protocols.Controller` with the plant's control period.
        t_final: s, > t_start.  t_start: s, <= 0, a multiple of the control period (a
            flexible nominal's pre-actuation starts before the move at t = 0).
        reference: anything with ``sample(t) -> {"tip": (T, 2) m, "theta": (T, 2) rad}``
            (a ReferenceMotion), logged beside the run and used for the tip-error limit;
            None: no reference (tip_ref and theta_ref are zeros, no tip-error limit).
    Raises:
        ParameterError before the first tick when the controller or plant does not
        implement its protocol, or when their control periods differ; ProtocolError at
        the tick where the controller returns something that is not a (2,) torque.
        A non-finite torque or tip sensor ends the run as diverged.
    """
    _check_protocols(plant, controller)
    dt = plant.control_dt
    k0, n = _tick_range(t_start, t_final, dt)
    opts = options or LoopOptions()
    times = (k0 + np.arange(n + 1)) * dt
    tip_ref, theta_ref = _reference(reference, times)
    S, U, Q = np.empty((n + 1, 6)), np.empty((n + 1, 2)), np.empty((n + 1, np.asarray(plant.q).size))
    sat = _Saturation(opts, dt)
    controller.reset()
    T, diverged_at, reason = _ticks(plant, controller, opts, tip_ref if reference is not None else None, sat,
                                    (S, U, Q), times, raise_on_divergence)
    meta = {"saturated_ticks": sat.count, "plant": getattr(plant, "name", type(plant).__name__)}
    meta.update(controller.metadata() or {})
    cut = (lambda a: a) if T == n + 1 else (lambda a: a[:T].copy())  # a diverged run keeps what it logged
    return LoopResult(t=times[:T], sensors=cut(S), torque=cut(U), tip_ref=tip_ref[:T], theta_ref=theta_ref[:T],
                      q=cut(Q) if T else None, diverged_at=diverged_at, reason=reason, meta=meta)


def _tick_range(t_start, t_final, dt: float) -> tuple[int, int]:
    """(index of the first tick, number of periods) of a run; ParameterError for bad times."""
    if not (isinstance(t_final, (int, float)) and math.isfinite(t_final) and t_final > 0):
        raise ParameterError(f"t_final must be a finite number > 0 s, got {t_final!r}")
    if not (isinstance(t_start, (int, float)) and math.isfinite(t_start) and t_start <= 0
            and abs(t_start / dt - round(t_start / dt)) < 1e-6):
        raise ParameterError(f"t_start must be <= 0 s and a multiple of the control period {dt:g} s, got {t_start!r}")
    k0 = int(round(t_start / dt))
    return k0, int(round(t_final / dt)) - k0


def _reference(reference, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(tip (T, 2) m, joint angles (T, 2) rad) of the reference at the ticks; zeros without one."""
    if reference is None:
        zeros = np.zeros((times.size, 2))
        return zeros, zeros
    ref = reference.sample(times)
    return np.asarray(ref["tip"], float), np.asarray(ref["theta"], float)


class _Saturation:
    """The actuator limits: clips each torque, counts the saturated ticks, and ends a run
    whose torque saturates in more than 80 % of the ticks of a max_saturation_s window."""

    def __init__(self, opts: LoopOptions, dt: float):
        lim = opts.torque_limits
        self.limits = None if lim is None else (float(lim[0]), float(lim[1]))
        self.window = max(1, int(round(opts.max_saturation_s / dt)))
        self.span = opts.max_saturation_s
        self.flags = [False] * self.window  # saturation of the last `window` ticks, and their count
        self.in_window = 0
        self.count = 0

    def clip(self, k: int, u0: float, u1: float):
        """(u0, u1 clipped, the divergence reason or ""); as given without limits."""
        if self.limits is None:
            return u0, u1, ""
        l1, l2 = self.limits
        is_sat = abs(u0) > l1 or abs(u1) > l2
        self.count += is_sat
        self.in_window += is_sat - self.flags[k % self.window]
        self.flags[k % self.window] = is_sat
        if is_sat:
            u0, u1 = min(max(u0, -l1), l1), min(max(u1, -l2), l2)
        if k >= self.window and self.in_window > 0.8 * self.window:
            return u0, u1, (f"torque saturated in {100 * self.in_window / self.window:.0f} % of the last "
                            f"{self.span} s (limit cycle at the actuator limits)")
        return u0, u1, ""


def _tip_divergence(s, rx: float | None, ry: float | None, max_err: float) -> str:
    """Why the run must stop at these sensors (the tip error above its limit, or tip sensors
    that are no longer numbers), or ""."""
    if rx is None:  # no reference: no tip-error limit
        return "" if math.isfinite(s[0]) and math.isfinite(s[1]) else _not_finite(s)
    e = math.hypot(s[0] - rx, s[1] - ry)
    if e <= max_err:
        return ""
    return f"tip error {e:.3g} m exceeds max_tip_error = {max_err} m" if e == e else _not_finite(s)


def _not_finite(s) -> str:
    return f"the plant's tip sensors are not finite ({s[0]!r}, {s[1]!r})"


def _observer(opts: LoopOptions):
    """What the controller sees of the sensors (6,): noise and a sample of delay, as one
    function of the true readings; None when the sensors are seen as they are."""
    if opts.noise_std is None and not opts.delay:
        return None
    rng = np.random.default_rng(opts.seed)
    noise = None if opts.noise_std is None else np.asarray(opts.noise_std, dtype=float)
    held = []

    def observe(s):
        seen = s if noise is None else s + noise * rng.standard_normal(6)
        if not opts.delay:
            return seen
        held.append(seen)
        return held.pop(0) if len(held) > 1 else seen

    return observe


def _tip_lists(tip_ref, size: int) -> tuple[list, list]:
    """The reference tip's x and y at the ticks as lists (m), or lists of None without one."""
    if tip_ref is None:
        return [None] * size, [None] * size
    return tip_ref[:, 0].tolist(), tip_ref[:, 1].tolist()


def _ticks(plant, controller, opts: LoopOptions, tip_ref, sat: _Saturation, logs, times, raise_on_divergence: bool):
    """The ticks of a run, logged into ``logs`` (S, U, Q); returns (ticks logged, time of
    the divergence or None, its reason)."""
    S, U, Q = logs
    n = times.size - 1
    tt, (rx, ry) = times.tolist(), _tip_lists(tip_ref, n + 1)
    isfinite, ndarray, max_err, observe, clip = math.isfinite, np.ndarray, opts.max_tip_error, _observer(opts), sat.clip
    read, step, q_view = plant.sensors, plant.step, getattr(plant, "q_view", None)  # bound once: every tick
    for k in range(n + 1):
        t = tt[k]
        s = read()
        u = controller(t, s if observe is None else observe(s))
        if type(u) is not ndarray or u.shape != (2,) or u.dtype.kind != "f":
            u = _torque(u, controller, t)
        u0, u1 = u.tolist()
        why = "" if isfinite(u0 + u1) else "controller returned a non-finite torque"
        if not why:
            u0, u1, why = clip(k, u0, u1)
        why = why or _tip_divergence(s, rx[k], ry[k], max_err)
        if why:
            return k, t, why
        S[k], U[k, 0], U[k, 1] = s, u0, u1
        Q[k] = plant.q if q_view is None else q_view
        if k == n:
            break
        try:
            step(U[k])
        except SimulationDiverged as exc:
            if raise_on_divergence:
                raise
            return k + 1, exc.time, exc.reason
    return n + 1, None, ""


def _torque(u, controller, t: float) -> np.ndarray:
    """A controller's output as a (2,) float array; ProtocolError when it is not two numbers."""
    try:
        arr = np.asarray(u, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (2,):
        what = f"shape {arr.shape}" if arr is not None and u is not None else type(u).__name__
        raise ProtocolError(f"controller {type(controller).__name__} returned {what} at t = {t:.4f} s, not a torque "
                            "of shape (2,) N m")
    return arr


_REQUIRED = {"plant": (Plant, ("name", "control_dt", "time", "q", "reset", "sensors", "step")),
             "controller": (Controller, ("control_dt", "reset", "__call__", "metadata"))}


def _check_protocols(plant, controller) -> None:
    """Refuse, before any tick, what the loop cannot drive."""
    for what, obj in (("plant", plant), ("controller", controller)):
        proto, members = _REQUIRED[what]
        missing = [m for m in members if not hasattr(obj, m)]
        if missing:
            raise ParameterError(f"{what} {type(obj).__name__} does not implement the {proto.__name__} protocol "
                                 f"(missing: {', '.join(missing)}); see flexarm_mj.protocols")
    pc, cc = float(plant.control_dt), float(controller.control_dt)
    if abs(pc - cc) > 1e-12 * max(pc, cc):
        raise ParameterError(f"controller control_dt = {cc:g} s differs from the plant's control_dt = {pc:g} s: "
                             "build both from one RunSpec (or at the same period)")
