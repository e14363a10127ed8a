"""Compiled (numba) kernels of the assumed-modes arm's dynamics: what runs every physics step.

The arm's mass matrix has the structure M(q) = M0 + Σ_k f_k(q) B_k with six scalar
functions f_k and constant symmetric B_k (:meth:`AssumedModesArm._build_structure`).
:func:`structure_functions` evaluates (f, ∂f/∂q); :func:`mass_and_velocity_terms` builds M
and the Coriolis/centrifugal forces C = Ṁq̇ − ½∂(q̇ᵀMq̇)/∂q from them;
:func:`forward_dynamics` solves M q̈ = Bu − C − Dq̇ − Kq by Cholesky; :func:`rk4` takes n
classical Runge-Kutta steps under a constant torque (one control period of a plant).
:func:`inverse_dynamics` evaluates the generalised forces for a batch of states and
:func:`force_jacobians` their Jacobians in closed form (the stable inversion's collocation; the
f_k's Hessians from :func:`structure_hessians_into`);
:func:`frozen_state_matrices` and :func:`tip_jacobian` give the plant linearised at rest (a
design's frozen plants, evaluated at every θ2 of the exact scheduling law). f_k, M and C
accept complex states too (a complex step differentiates through them).

The constants after the state are the tuple the arm builds once (``AssumedModesArm._kconst``):
(a1, b1, a2, dof, (r1l1, r2l2, mp, m12), M0, Bk, KD) with a1 = φ1(l1), b1 = φ1'(l1),
a2 = φ2(l2) (n,), dof the link-2 offset row (n,), the four mass constants, M0 (nq, nq),
Bk (6, nq, nq) and KD = [K D] (nq, 2 nq). The kernels are compiled on first use and cached
on disk by numba (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["structure_functions", "structure_hessians_into", "mass_matrix", "mass_and_velocity_terms",
           "forward_dynamics", "rk4", "inverse_dynamics", "force_jacobians", "frozen_state_matrices", "tip_position",
           "tip_jacobian", "sensor_vector", "state_check"]


@njit(cache=True)
def structure_functions_into(q, a1, b1, a2, dof, c2, f, df):
    """(f, ∂f/∂q) of M(q) = M0 + Σ f_k B_k at q (nq,), written into f (6,) and df (nq, 6).
    Real, or complex for a complex step: the arrays share q's dtype."""
    r1l1, r2l2, mp, m12 = c2
    n = a1.shape[0]
    zero = q[1] * 0.0  # a zero of q's type (−0 when θ2 < 0: −0 + x = x for x ≠ 0, the same sums)
    w1l = zero
    w2l = zero
    off = zero
    s11 = zero
    s22 = zero
    beta = q[1]
    for j in range(n):
        e1, e2 = q[2 + j], q[2 + n + j]
        w1l += e1 * a1[j]
        beta += e1 * b1[j]
        s11 += e1 * e1
        w2l += e2 * a2[j]
        off += e2 * dof[j]
        s22 += e2 * e2
    c, s = np.cos(beta), np.sin(beta)
    f[0] = r1l1 * s11 + m12 * w1l * w1l
    f[1] = -w1l * c * off
    f[2] = w1l * s
    f[3] = s * off
    f[4] = c
    f[5] = r2l2 * s22 + mp * w2l * w2l
    df[:, :] = 0.0
    df[1, 1] = w1l * s * off
    df[1, 2] = w1l * c
    df[1, 3] = c * off
    df[1, 4] = -s
    for j in range(n):
        r = 2 + j
        df[r, 0] = 2 * r1l1 * q[r] + 2 * m12 * w1l * a1[j]
        df[r, 1] = -a1[j] * c * off + w1l * s * off * b1[j]
        df[r, 2] = a1[j] * s + w1l * c * b1[j]
        df[r, 3] = c * off * b1[j]
        df[r, 4] = -s * b1[j]
        r = 2 + n + j
        df[r, 1] = -w1l * c * dof[j]
        df[r, 3] = s * dof[j]
        df[r, 5] = 2 * r2l2 * q[r] + 2 * mp * w2l * a2[j]


@njit(cache=True)
def structure_functions(q, a1, b1, a2, dof, c2):
    """(f, ∂f/∂q) of M(q) = M0 + Σ f_k B_k at q (nq,): shapes (6,), (nq, 6), q's dtype."""
    f = np.empty(6, q.dtype)
    df = np.empty((q.shape[0], 6), q.dtype)
    structure_functions_into(q, a1, b1, a2, dof, c2, f, df)
    return f, df


@njit(cache=True)
def mass_and_velocity_terms_into(q, qd, a1, b1, a2, dof, c2, M0, Bk, f, df, M, C):
    """M(q) (nq, nq) and C(q, q̇) (nq,) written into M and C, with (f, ∂f/∂q) into f and df
    (work arrays of q's dtype; q̇ real or of q's dtype). C = Σ_k ḟ_k B_k q̇ − ½ Σ_k ∂f_k/∂q (q̇ᵀ B_k q̇)."""
    structure_functions_into(q, a1, b1, a2, dof, c2, f, df)
    nq = q.shape[0]
    M[:, :] = M0
    C[:] = 0.0
    for k in range(6):
        fd = f[k] * 0.0
        for j in range(nq):
            fd += qd[j] * df[j, k]
        g = f[k] * 0.0
        for i in range(nq):
            bq = f[k] * 0.0
            for j in range(nq):
                M[i, j] += f[k] * Bk[k, i, j]
                bq += Bk[k, i, j] * qd[j]
            C[i] += fd * bq
            g += qd[i] * bq
        for j in range(nq):
            C[j] -= 0.5 * df[j, k] * g


@njit(cache=True)
def mass_and_velocity_terms(q, qd, a1, b1, a2, dof, c2, M0, Bk):
    """(M, C) at (q, q̇): M(q) (nq, nq) and C(q, q̇) (nq,), the Coriolis and centrifugal
    generalised forces (see :func:`mass_and_velocity_terms_into`)."""
    nq = q.shape[0]
    f, df = np.empty(6, q.dtype), np.empty((nq, 6), q.dtype)
    M, C = np.empty((nq, nq), q.dtype), np.empty(nq, q.dtype)
    mass_and_velocity_terms_into(q, qd, a1, b1, a2, dof, c2, M0, Bk, f, df, M, C)
    return M, C


@njit(cache=True)
def mass_matrix(q, a1, b1, a2, dof, c2, M0, Bk):
    """M(q) = M0 + Σ_k f_k(q) B_k, (nq, nq), q's dtype: the M of :func:`mass_and_velocity_terms`."""
    return mass_and_velocity_terms(q, np.zeros_like(q), a1, b1, a2, dof, c2, M0, Bk)[0]


@njit(cache=True)
def frozen_state_matrices(q, a1, b1, a2, dof, c2, M0, Bk, KD):
    """(A, B) of the arm linearised at rest at q (nq,): A = [[0, I], [−M⁻¹K, −M⁻¹D]]
    (2 nq, 2 nq), B = [[0], [M⁻¹ B_u]] (2 nq, 2) with the torques on θ1, θ2."""
    nq = q.shape[0]
    Minv = np.linalg.solve(mass_matrix(q, a1, b1, a2, dof, c2, M0, Bk), np.eye(nq))
    A = np.zeros((2 * nq, 2 * nq))
    for i in range(nq):
        A[i, nq + i] = 1.0
    A[nq:, :] = -(Minv @ KD)
    B = np.zeros((2 * nq, 2))
    B[nq:, :] = Minv[:, :2]
    return A, B


@njit(cache=True)
def _generalised_forces_into(q, qd, qdd, a1, b1, a2, dof, c2, M0, Bk, KD, f, df, M, C, out):
    """out = M(q) q̈ + C(q, q̇) + D q̇ + K q (nq,), with the work arrays of
    :func:`mass_and_velocity_terms_into`."""
    mass_and_velocity_terms_into(q, qd, a1, b1, a2, dof, c2, M0, Bk, f, df, M, C)
    nq = q.shape[0]
    for i in range(nq):
        mq = C[i] * 0.0
        kq = mq
        dq = mq
        for j in range(nq):
            mq += M[i, j] * qdd[j]
            kq += KD[i, j] * q[j]
            dq += KD[i, nq + j] * qd[j]
        out[i] = mq + C[i] + dq + kq  # inertia, velocity, damping, stiffness: each summed alone


@njit(cache=True)
def inverse_dynamics(q, qd, qdd, a1, b1, a2, dof, c2, M0, Bk, KD):
    """M(q) q̈ + C(q, q̇) + D q̇ + K q for a batch of states, (B, nq) each (real, or complex
    for a complex step: q's dtype) -> (B, nq) generalised forces (joint torques in columns
    0-1, the flexible equations' residual in the others)."""
    nb, nq = q.shape
    out = np.empty((nb, nq), q.dtype)
    f, df = np.empty(6, q.dtype), np.empty((nq, 6), q.dtype)
    M, C = np.empty((nq, nq), q.dtype), np.empty(nq, q.dtype)
    for r in range(nb):
        _generalised_forces_into(q[r], qd[r], qdd[r], a1, b1, a2, dof, c2, M0, Bk, KD, f, df, M, C, out[r])
    return out


@njit(cache=True)
def structure_hessians_into(q, a1, b1, a2, dof, c2, H):
    """H[k] = ∂²f_k/∂q² at q (nq,), written into H (6, nq, nq). With w1 = φ1(l1)·η1,
    β = θ2 + φ1'(l1)·η1, off = dof·η2, w2 = φ2(l2)·η2 (each linear in q; ∇ their gradients)
    and c, s = cos β, sin β: H0 = 2 r1l1 I_η1 + 2 m12 ∇w1∇w1ᵀ, H1 = s off (∇w1∇βᵀ)ˢ − c (∇w1∇offᵀ)ˢ
    + w1 s (∇β∇offᵀ)ˢ + w1 off c ∇β∇βᵀ, H2 = c (∇w1∇βᵀ)ˢ − w1 s ∇β∇βᵀ, H3 = c (∇β∇offᵀ)ˢ
    − s off ∇β∇βᵀ, H4 = −c ∇β∇βᵀ, H5 = 2 r2l2 I_η2 + 2 mp ∇w2∇w2ᵀ ((xyᵀ)ˢ = xyᵀ + yxᵀ)."""
    r1l1, r2l2, mp, m12 = c2
    n = a1.shape[0]
    nq = q.shape[0]
    gw1, gb, goff, gw2 = np.zeros(nq), np.zeros(nq), np.zeros(nq), np.zeros(nq)
    gb[1] = 1.0
    w1l, off, beta = 0.0, 0.0, q[1]
    for j in range(n):
        gw1[2 + j], gb[2 + j] = a1[j], b1[j]
        goff[2 + n + j], gw2[2 + n + j] = dof[j], a2[j]
        w1l += q[2 + j] * a1[j]
        beta += q[2 + j] * b1[j]
        off += q[2 + n + j] * dof[j]
    c, s = math.cos(beta), math.sin(beta)
    for i in range(nq):
        for m in range(nq):
            bb = gb[i] * gb[m]
            w1b = gw1[i] * gb[m] + gb[i] * gw1[m]
            w1o = gw1[i] * goff[m] + goff[i] * gw1[m]
            bo = gb[i] * goff[m] + goff[i] * gb[m]
            H[0, i, m] = 2 * m12 * gw1[i] * gw1[m]
            H[1, i, m] = s * off * w1b - c * w1o + w1l * s * bo + w1l * off * c * bb
            H[2, i, m] = c * w1b - w1l * s * bb
            H[3, i, m] = c * bo - s * off * bb
            H[4, i, m] = -c * bb
            H[5, i, m] = 2 * mp * gw2[i] * gw2[m]
    for j in range(n):
        H[0, 2 + j, 2 + j] += 2 * r1l1
        H[5, 2 + n + j, 2 + n + j] += 2 * r2l2


@njit(cache=True)
def force_jacobians(q, qd, qdd, a1, b1, a2, dof, c2, M0, Bk, KD):
    """The Jacobians of τ(q, q̇, q̈) = M q̈ + C + D q̇ + K q for a batch of real states (B, nq)
    each: (∂τ/∂q, ∂τ/∂q̇, ∂τ/∂q̈), (B, nq, nq) each, in closed form from f, ∇f and the
    Hessians of the f_k (:func:`structure_hessians_into`), B_k symmetric:
    ∂τ/∂q̈ = M; ∂τ/∂q̇ = D + Σ_k [(B_k q̇)∇f_kᵀ + ḟ_k B_k − ∇f_k (B_k q̇)ᵀ];
    ∂τ/∂q = K + Σ_k [(B_k q̈)∇f_kᵀ + (B_k q̇)(H_k q̇)ᵀ − ½ (q̇ᵀB_k q̇) H_k]."""
    nb, nq = q.shape
    Jq, Jv, Ja = np.empty((nb, nq, nq)), np.empty((nb, nq, nq)), np.empty((nb, nq, nq))
    f, df, C = np.empty(6), np.empty((nq, 6)), np.empty(nq)
    H = np.empty((6, nq, nq))
    bv, ba, hv = np.empty(nq), np.empty(nq), np.empty(nq)
    for r in range(nb):
        x, v, a = q[r], qd[r], qdd[r]
        mass_and_velocity_terms_into(x, v, a1, b1, a2, dof, c2, M0, Bk, f, df, Ja[r], C)
        structure_hessians_into(x, a1, b1, a2, dof, c2, H)
        Jv[r] = KD[:, nq:]
        Jq[r] = KD[:, :nq]
        for k in range(6):
            fd = 0.0
            for j in range(nq):
                fd += v[j] * df[j, k]
            g = 0.0
            for i in range(nq):
                tv, ta, th = 0.0, 0.0, 0.0
                for j in range(nq):
                    tv += Bk[k, i, j] * v[j]
                    ta += Bk[k, i, j] * a[j]
                    th += H[k, i, j] * v[j]
                bv[i], ba[i], hv[i] = tv, ta, th
                g += v[i] * tv
            for i in range(nq):
                for m in range(nq):
                    Jv[r, i, m] += bv[i] * df[m, k] + fd * Bk[k, i, m] - df[i, k] * bv[m]
                    Jq[r, i, m] += ba[i] * df[m, k] + bv[i] * hv[m] - 0.5 * g * H[k, i, m]
    return Jq, Jv, Ja


@njit(cache=True)
def _cholesky_solve(M, b):
    """x with M x = b for a symmetric positive definite M (n, n); NaNs if M is not PD."""
    n = b.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return np.full(n, np.nan)
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, n):
            v = M[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = v / L[j, j]
    y = np.empty(n)
    for i in range(n):
        v = b[i]
        for k in range(i):
            v -= L[i, k] * y[k]
        y[i] = v / L[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        v = y[i]
        for k in range(i + 1, n):
            v -= L[k, i] * x[k]
        x[i] = v / L[i, i]
    return x


@njit(cache=True)
def forward_dynamics(q, qd, u, a1, b1, a2, dof, c2, M0, Bk, KD):
    """q̈ = M⁻¹(B u − C − D q̇ − K q), shape (nq,); the torques u (2,) act on θ1, θ2. NaNs
    where M is not positive definite (a diverged state)."""
    M, C = mass_and_velocity_terms(q, qd, a1, b1, a2, dof, c2, M0, Bk)
    nq = q.shape[0]
    rhs = np.empty(nq)
    for i in range(nq):
        v = -C[i]
        for j in range(nq):
            v -= KD[i, j] * q[j] + KD[i, nq + j] * qd[j]
        rhs[i] = v
    rhs[0] += u[0]
    rhs[1] += u[1]
    return _cholesky_solve(M, rhs)


@njit(cache=True)
def rk4(q, qd, u, h, steps, a1, b1, a2, dof, c2, M0, Bk, KD):
    """``steps`` classical RK4 steps of length h (s) under the constant torque u (2,), N m,
    from (q, q̇): returns the new (q, q̇), (nq,) each."""
    for _ in range(steps):
        k1 = forward_dynamics(q, qd, u, a1, b1, a2, dof, c2, M0, Bk, KD)
        q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * k1
        k2 = forward_dynamics(q2, v2, u, a1, b1, a2, dof, c2, M0, Bk, KD)
        q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * k2
        k3 = forward_dynamics(q3, v3, u, a1, b1, a2, dof, c2, M0, Bk, KD)
        q4, v4 = q + h * v3, qd + h * k3
        k4 = forward_dynamics(q4, v4, u, a1, b1, a2, dof, c2, M0, Bk, KD)
        q = q + h / 6 * (qd + 2 * v2 + 2 * v3 + v4)
        qd = qd + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return q, qd


@njit(cache=True)
def _tip_deflections(q, a1, b1, a2):
    """(w1(l1), φ1'(l1)·η1, w2(l2)): link 1's tip deflection (m) and slope (rad), link 2's
    tip deflection (m), from the modal amplitudes of q."""
    n = a1.shape[0]
    w1 = 0.0
    w2 = 0.0
    slope = 0.0
    for j in range(n):
        w1 += q[2 + j] * a1[j]
        slope += q[2 + j] * b1[j]
        w2 += q[2 + n + j] * a2[j]
    return w1, slope, w2


@njit(cache=True)
def tip_position(q, a1, b1, a2, l1, l2):
    """Tip of link 2 in the base frame (x, y), m: R(θ1)[l1, w1(l1)] + R(ψ)[l2, w2(l2)] with
    ψ = θ1 + θ2 + φ1'(l1)·η1 (a1 = φ1(l1), b1 = φ1'(l1), a2 = φ2(l2), (n,))."""
    w1, slope, w2 = _tip_deflections(q, a1, b1, a2)
    c0, s0 = math.cos(q[0]), math.sin(q[0])
    psi = q[0] + q[1] + slope
    cp, sp = math.cos(psi), math.sin(psi)
    return c0 * l1 - s0 * w1 + cp * l2 - sp * w2, s0 * l1 + c0 * w1 + sp * l2 + cp * w2


@njit(cache=True)
def tip_jacobian(q, a1, b1, a2, l1, l2):
    """∂(tip x, y)/∂q at q (nq,): (2, nq), m per rad or per modal amplitude (the derivative
    of :func:`tip_position`)."""
    n = a1.shape[0]
    w1l, slope, w2l = _tip_deflections(q, a1, b1, a2)
    psi = q[0] + q[1] + slope
    co, si = math.cos(q[0]), math.sin(q[0])
    cp, sp = math.cos(psi), math.sin(psi)
    r2x, r2y = cp * l2 - sp * w2l, sp * l2 + cp * w2l  # R(ψ)[l2, w2(l2)]
    J = np.empty((2, q.shape[0]))
    J[0, 0], J[0, 1] = -(si * l1 + co * w1l + r2y), -r2y
    J[1, 0], J[1, 1] = co * l1 - si * w1l + r2x, r2x
    for j in range(n):
        J[0, 2 + j] = -si * a1[j] + (-r2y) * b1[j]
        J[1, 2 + j] = co * a1[j] + r2x * b1[j]
        J[0, 2 + n + j] = -sp * a2[j]
        J[1, 2 + n + j] = cp * a2[j]
    return J


@njit(cache=True)
def sensor_vector(q, qd, a1, b1, a2, l1, l2):
    """[tip x, tip y, θ1, θ2, θ̇1, θ̇2] (m, rad, rad/s), shape (6,): what the analytic plant's
    sensors read."""
    x, y = tip_position(q, a1, b1, a2, l1, l2)
    out = np.empty(6)
    out[0], out[1], out[2], out[3], out[4], out[5] = x, y, q[0], q[1], qd[0], qd[1]
    return out


@njit(cache=True)
def state_check(q, qd, a1, b1, a2, max_deflection, max_rate):
    """(code, value) of the first limit the state breaks: 0 none; 1 a non-finite entry;
    2 / 3 link 1 / 2 tip deflection |w(l)| > max_deflection (value: m); 4 / 5 joint 1 / 2
    rate > max_rate (value: rad/s, the larger of the two)."""
    for v in q:
        if not math.isfinite(v):
            return 1, 0.0
    for v in qd:
        if not math.isfinite(v):
            return 1, 0.0
    w1, _, w2 = _tip_deflections(q, a1, b1, a2)
    if abs(w1) > max_deflection:
        return 2, abs(w1)
    if abs(w2) > max_deflection:
        return 3, abs(w2)
    r1, r2 = abs(qd[0]), abs(qd[1])
    if max(r1, r2) > max_rate:
        return (4, r1) if r1 >= r2 else (5, r2)
    return 0, 0.0
