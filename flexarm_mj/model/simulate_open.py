"""Open-loop simulation of the analytic arm for a given torque history."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from flexarm_mj.errors import ParameterError
from flexarm_mj.model.arm import AssumedModesArm

__all__ = ["OpenLoopResult", "simulate_open_loop"]


@dataclass(frozen=True)
class OpenLoopResult:
    """Time history of an open-loop run.

    Attributes:
        t: (T,) s.  q, qd: (T, nq).  tip: (T, 2) m.  energy: (T,) J.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tip: np.ndarray
    energy: np.ndarray


def simulate_open_loop(
    arm: AssumedModesArm,
    torque: Callable[[float], np.ndarray],
    t_final: float,
    q0=None,
    qd0=None,
    *,
    dt_out: float = 1e-3,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "DOP853",
) -> OpenLoopResult:
    """Integrate Eq. 1 with scipy's ``solve_ivp`` (adaptive DOP853 by default).

    Args:
        torque: u(t), N m, returns shape (2,).
        t_final: s, > 0.  q0, qd0: initial state, (nq,), default rest at q = 0.
        dt_out: output sample period, s.
    Raises:
        RuntimeError: when the integrator fails or the state leaves the finite numbers,
            with the time where it happened.
    """
    if not t_final > 0:
        raise ParameterError(f"t_final must be > 0 s, got {t_final!r}")
    nq = arm.nq
    q0 = np.zeros(nq) if q0 is None else np.asarray(q0, dtype=float)
    qd0 = np.zeros(nq) if qd0 is None else np.asarray(qd0, dtype=float)

    def rhs(t, x):
        q, qd = x[:nq], x[nq:]
        return np.concatenate([qd, arm.forward_dynamics(q, qd, torque(t))])

    t_eval = np.arange(0.0, t_final + 0.5 * dt_out, dt_out)
    t_eval = t_eval[t_eval <= t_final]
    sol = solve_ivp(rhs, (0.0, t_final), np.concatenate([q0, qd0]), method=method,
                    t_eval=t_eval, rtol=rtol, atol=atol)
    if sol.status != 0 or not np.all(np.isfinite(sol.y)):
        t_fail = sol.t[-1] if sol.t.size else 0.0
        raise RuntimeError(f"open-loop simulation failed at t = {t_fail:.4f} s: {sol.message}")
    q, qd = sol.y[:nq].T, sol.y[nq:].T
    tip = np.array([arm.tip_position(qi) for qi in q])
    energy = np.array([arm.energy(qi, vi) for qi, vi in zip(q, qd)])
    return OpenLoopResult(t=sol.t, q=q, qd=qd, tip=tip, energy=energy)
