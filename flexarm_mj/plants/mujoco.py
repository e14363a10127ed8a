"""The MuJoCo hinge-chain arm as a fixed-rate plant.

Control tick: the invariant is that ``mj_step1`` has run for the current
state, so position and velocity sensors are fresh at the sample instant. ``step(u)`` sets
the torque, finishes that physics step with ``mj_step2``, runs the remaining n − 1 steps
with ``mj_step`` and calls ``mj_step1`` again for the next sample.
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import mj_step, mj_step1, mj_step2, mju_dot

from flexarm_mj.model.beam import modal_data
from flexarm_mj.model.params import ArmParams
from flexarm_mj.plants.base import Plant, SimulationDiverged, substeps
from flexarm_mj.plants.mjcf import DEFAULT_SEGMENTS, SIM_DT, build_model, joint_space_matrices

__all__ = ["MujocoPlant", "hinge_angles_from_modes", "make_mujoco_plant"]

#: A hinge rate above this (rad/s) is taken as divergence: the bending hinges of a healthy
#: run stay below ~10 rad/s, the joints below ~5 rad/s.
MAX_HINGE_RATE = 1e3


def hinge_angles_from_modes(params: ArmParams, segments: int, eta1, eta2) -> tuple[np.ndarray, np.ndarray]:
    """Bending-hinge angles (rad, (N,) per link) that put each chain on the assumed-modes
    deflection w = Σ φ_j η_j: segment k's absolute angle is the slope w' at its midpoint
    (the last half segment takes w'(l), so θ2 keeps meaning "from link 1's tip tangent").
    The η are amplitudes of params' shapes (its mode_basis, :meth:`ArmParams.with_n_modes`)."""
    out = []
    for link, eta in ((params.link1, eta1), (params.link2, eta2)):
        eta = np.asarray(eta, dtype=float)
        l = link.length
        dl = l / segments
        mids = np.append((np.arange(1, segments)) * dl, l)
        slope = (eta @ modal_data(link, eta.size, params.with_n_modes(eta.size).mode_basis).shapes(mids, 1)
                 if eta.size else np.zeros(segments))
        out.append(np.diff(np.concatenate([[0.0], slope])))
    return out[0], out[1]


class MujocoPlant(Plant):
    """The arm in MuJoCo, N segments per link; the controller sees only the sensors.

    Args:
        params: the arm (defaults: the seed's).  segments: N per link.
        control_dt: s, an integer multiple of sim_dt.  sim_dt: physics step, s.
        model: a compiled model to use instead of generating one (e.g. models/flexarm.xml).
    """

    name = "mujoco"

    def __init__(self, params: ArmParams | None = None, segments: int = DEFAULT_SEGMENTS,
                 control_dt: float = 1e-3, sim_dt: float = SIM_DT, model: mujoco.MjModel | None = None):
        from flexarm_mj.model.params import seed_params

        self.params = params or seed_params()
        self.segments = segments
        self.model = model if model is not None else build_model(self.params, segments, sim_dt)
        self.control_dt = float(control_dt)
        self.n_sub = substeps(self.control_dt, float(self.model.opt.timestep))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._j1 = m.joint("theta1").qposadr[0]
        self._j2 = m.joint("theta2").qposadr[0]
        self._flex1 = np.array([m.joint(f"link1_flex{i}").qposadr[0] for i in range(1, segments + 1)])
        self._flex2 = np.array([m.joint(f"link2_flex{i}").qposadr[0] for i in range(1, segments + 1)])
        self._sens = np.concatenate([np.arange(m.sensor(n).adr[0], m.sensor(n).adr[0] + m.sensor(n).dim[0])
                                     for n in ("tip_pos", "theta1_pos", "theta2_pos", "theta1_vel", "theta2_vel")])
        self._sens = np.delete(self._sens, 2)  # drop the tip's z
        self._badqacc = int(mujoco.mjtWarning.mjWARN_BADQACC)
        self._warn = self.data.warning[self._badqacc]  # a live view into mjData
        self._rate2 = MAX_HINGE_RATE**2
        # Views into mjData, taken once: each attribute access builds a new array object
        # (about a microsecond a tick each).
        self._qpos, self._qvel, self._ctrl, self._sdata = (self.data.qpos, self.data.qvel, self.data.ctrl,
                                                           self.data.sensordata)
        self.q_view = self._qpos.view()
        self.q_view.flags.writeable = False
        self.time = 0.0

    @property
    def q(self) -> np.ndarray:
        """MuJoCo's qpos (θ1, hinges of link 1, θ2, hinges of link 2), rad."""
        return self._qpos.copy()

    def qpos_from_modes(self, q) -> np.ndarray:
        """qpos for assumed-modes coordinates q = [θ1, θ2, η1 (n), η2 (n)]."""
        q = np.asarray(q, dtype=float)
        n = (q.size - 2) // 2
        h1, h2 = hinge_angles_from_modes(self.params, self.segments, q[2:2 + n], q[2 + n:])
        qpos = np.zeros(self.model.nq)
        qpos[self._j1], qpos[self._j2] = q[0], q[1]
        qpos[self._flex1], qpos[self._flex2] = h1, h2
        return qpos

    def reset(self, q0, qd0=None):
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self.qpos_from_modes(q0)
        if qd0 is not None:
            qd0 = np.asarray(qd0, dtype=float)
            self.data.qvel[self._j1], self.data.qvel[self._j2] = qd0[0], qd0[1]
        mujoco.mj_step1(self.model, self.data)
        self.time = 0.0

    def sensors(self):
        return self._sdata[self._sens]  # fancy indexing: already a copy

    def step(self, u):
        m, d, v = self.model, self.data, self._qvel
        self._ctrl[:] = u
        mj_step2(m, d)
        if self.n_sub > 1:
            mj_step(m, d, self.n_sub - 1)  # positional: pybind's keyword path costs 0.7 µs a call
        mj_step1(m, d)
        self.time += self.control_dt
        # ‖v‖ < limit implies every |v_i| < limit (and NaN fails it): one dot product per tick,
        # the exact per-hinge check only when that does not settle it. MuJoCo's own mju_dot:
        # numpy's `v @ v` on this 22-vector costs 5 µs a tick here, mju_dot 2.
        if self._warn.number > 0 or not mju_dot(v, v) < self._rate2:
            self._check()

    def _check(self):
        d = self.data
        w = self._warn
        if w.number > 0:
            dof = int(w.lastinfo)
            name = self.model.joint(int(self.model.dof_jntid[dof])).name if 0 <= dof < self.model.nv else "?"
            raise SimulationDiverged(self.time, f"MuJoCo reported bad qacc (joint {name}); it reset the state")
        vmax = float(np.max(np.abs(d.qvel)))
        if not vmax < MAX_HINGE_RATE:  # also catches NaN, which fails every comparison
            bad = int(np.argmax(np.where(np.isfinite(d.qvel), np.abs(d.qvel), np.inf)))
            name = self.model.joint(int(self.model.dof_jntid[bad])).name
            what = "non-finite state" if not np.isfinite(d.qvel[bad]) else f"rate {abs(d.qvel[bad]):.3g} rad/s"
            raise SimulationDiverged(self.time, f"{what} at joint {name} (limit {MAX_HINGE_RATE:g} rad/s)")

    def linearization(self):
        """(A, B) of the hinge-chain model at rest at the current configuration:
        x = [qpos, qvel], inputs [u1, u2]; from mj_fullM, joint stiffness and damping."""
        m = self.model
        M, K, D = joint_space_matrices(m, self.data)
        Bu = np.zeros((m.nv, 2))
        Bu[m.joint("theta1").dofadr[0], 0] = 1.0
        Bu[m.joint("theta2").dofadr[0], 1] = 1.0
        Minv = np.linalg.inv(M)
        nv = m.nv
        A = np.block([[np.zeros((nv, nv)), np.eye(nv)], [-Minv @ K, -Minv @ D]])
        B = np.vstack([np.zeros((nv, 2)), Minv @ Bu])
        return A, B

    def tip_jacobian(self) -> np.ndarray:
        """∂(tip x, y)/∂qpos at the current state, (2, nv)."""
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, None, m.site("tip").id)
        return jacp[:2]


def make_mujoco_plant(run, params: ArmParams) -> MujocoPlant:
    """Registry factory of ``mujoco``: the hinge-chain arm with ``run.segments`` segments
    per link, stepped at the run's control period."""
    return MujocoPlant(params, segments=run.segments, control_dt=run.control_dt)
