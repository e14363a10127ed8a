"""Figures (PNG) of the paper remade, and of this project's measurements."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["coincident", "fig_error_torque", "loop_gain_data", "fig_loop_gains", "fig_gamma_min", "fig_distance",
           "fig_tracking", "fig_frozen", "fig_gain_rates", "fig_output_scaling", "fig_distance_spectra", "fig_delta_n"]


def _save(fig, path) -> Path:
    """Save a figure as PNG atomically (a reader never sees a half-written file)."""
    from flexarm_mj.storage import atomic_path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=120, format="png")
    finally:
        plt.close(fig)
    return path


def loop_gain_data(P, Ps, w=None) -> dict:
    """|P(jω)| and |Ps(jω)| from u1 to X_p and Y_p (m / N m) on ω (rad/s): Fig. 2's data."""
    w = np.logspace(-1, 3, 800) if w is None else np.asarray(w, dtype=float)
    return {"w": w.tolist(), "unshaped": np.abs(P(1j * w))[:2, 0, :].tolist(),
            "shaped": np.abs(Ps(1j * w))[:2, 0, :].tolist()}


def fig_loop_gains(data: dict, path, theta2_deg=None):
    """Fig. 2: magnitude from u1 to X_p and Y_p, unshaped (a) and shaped (b), from
    :func:`loop_gain_data`."""
    w = np.asarray(data["w"])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharex=True)
    for ax, key, title in ((axes[0], "unshaped", "a) unshaped P"), (axes[1], "shaped", "b) shaped P·W1")):
        fr = np.asarray(data[key])
        for i, lab in enumerate(("X_p", "Y_p")):
            ax.loglog(w, fr[i], label=f"u1 → {lab}")
        ax.axhline(1.0, color="k", lw=0.6)
        ax.set_xlabel("frequency (rad/s)")
        ax.set_title(title + (f", θ2 = {theta2_deg:.0f}°" if theta2_deg is not None else ""))
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    axes[0].set_ylabel("magnitude (m / N m)")
    axes[1].set_ylabel("magnitude of P·W1 (m / N m)")
    return _save(fig, path)


def fig_gamma_min(theta2_deg, gmin, path, gamma=None, extra: dict | None = None):
    """Fig. 3: γ_min of the shaped plant along θ2."""
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(theta2_deg, gmin, label="γ_min (default outputs)")
    for lab, y in (extra or {}).items():
        ax.plot(theta2_deg, y, "--", label=lab)
    if gamma is not None:
        ax.axhline(gamma, color="r", lw=0.8, ls=":", label=f"paper's γ = {gamma}")
    ax.set_xlabel("θ2 (deg)")
    ax.set_ylabel("γ_min = 1/ε_max")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return _save(fig, path)


def fig_distance(theta2_deg, dist, eps_first, path, points_deg=(), extra: dict | None = None):
    """Fig. 4: distance ‖N − N1, M − M1‖∞ from the first design point, with ε_max."""
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(theta2_deg, dist, label="‖[N−N₁, M−M₁]‖∞ (Eq. 20)")
    for lab, y in (extra or {}).items():
        ax.plot(theta2_deg, y, "--", label=lab)
    ax.axhline(eps_first, color="r", lw=0.8, ls=":", label=f"ε_max at first point = {eps_first:.3f}")
    for i, p in enumerate(points_deg):
        ax.axvline(p, color="g", lw=0.6, alpha=0.6, label="the paper's design points" if i == 0 else None)
    ax.set_xlabel("θ2 (deg)")
    ax.set_ylabel("distance")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def coincident(results: dict, rtol: float = 5e-3) -> dict:
    """name -> (earlier name, max tip distance in m) for a run whose tip path stays within
    ``rtol`` of the path's extent of an earlier run's, so a figure can say that one curve
    hides another (and by how much)."""
    out = {}
    names = list(results)
    for i, a in enumerate(names):
        ra = results[a]
        for b in names[:i]:
            rb = results[b]
            if ra.t.size != rb.t.size or not ra.t.size:
                continue
            gap = float(np.max(np.hypot(*(ra.sensors[:, :2] - rb.sensors[:, :2]).T)))
            if gap <= rtol * max(np.ptp(rb.sensors[:, :2]), 1e-12):
                out[a] = (b, gap)
                break
    return out


def _run_label(name: str, r, same: dict) -> str:
    tag = name if r.stable else f"{name} (diverged at {r.diverged_at:.2f} s)"
    if name in same:
        other, gap = same[name]
        tag += f", within {1000 * gap:.1f} mm of {other}"
    return tag


def _every(n: int, points: int = 1200) -> slice:
    """A stride that keeps about ``points`` samples of a time history for drawing (a 1 kHz
    run has 5000; a PNG a few inches wide shows no more)."""
    return slice(None, None, max(1, n // points))


def fig_tracking(results: dict, path, title: str = ""):
    """Figs. 5-6: desired (solid) and achieved (dashed) X_p, Y_p, θ1, θ2 for runs; a run
    whose curves coincide with another's says so in the legend."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    labels = ("a) X_p (m)", "b) Y_p (m)", "c) θ1 (deg)", "d) θ2 (deg)")
    first = next(iter(results.values()))
    ref = np.column_stack([first.tip_ref, np.degrees(first.theta_ref)])
    same = coincident(results)
    for i, ax in enumerate(axes.flat):
        k = _every(first.t.size)
        ax.plot(first.t[k], ref[k, i], "k-", lw=1.5, label="desired")
        for name, r in results.items():
            k = _every(r.t.size)
            val = r.sensors[k, i] if i < 2 else np.degrees(r.sensors[k, i])
            ax.plot(r.t[k], val, "--", lw=1.0, label=_run_label(name, r, same))
        ax.set_title(labels[i])
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def fig_error_torque(by_plant: dict, path, title: str = "", log_error: bool = False):
    """Tip error (mm) and joint torques (N m) against time (s): one column per plant, one
    curve per controller (``by_plant[plant][controller]`` is a LoopResult); log_error: the
    error on a log axis (to show cm and sub-mm errors together)."""
    plants = list(by_plant)
    fig, axes = plt.subplots(3, len(plants), figsize=(4.6 * len(plants), 8), sharex=True, squeeze=False)
    for j, plant in enumerate(plants):
        runs = by_plant[plant]
        same = coincident(runs)
        for name, r in runs.items():
            lab = _run_label(name, r, same)
            k = _every(r.t.size)
            axes[0, j].plot(r.t[k], 1000 * r.tip_error[k], lw=1.0, label=lab)
            axes[1, j].plot(r.t[k], r.torque[k, 0], lw=1.0, label=lab)
            axes[2, j].plot(r.t[k], r.torque[k, 1], lw=1.0, label=lab)
        axes[0, j].set_title(f"plant {plant}")
        if log_error:
            axes[0, j].set_yscale("log")
            axes[0, j].set_ylim(bottom=1e-3)
        axes[2, j].set_xlabel("time (s)")
        for ax in axes[:, j]:
            ax.grid(True, alpha=0.3)
        axes[0, j].legend(fontsize=7)
    axes[0, 0].set_ylabel("tip error (mm)")
    axes[1, 0].set_ylabel("torque u1 (N m)")
    axes[2, 0].set_ylabel("torque u2 (N m)")
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def fig_frozen(curves: dict, path, points_deg=(), title: str = ""):
    """Frozen-point certificates: spectral abscissa and NCF margin along θ2 per scheme;
    ``curves[name]`` holds theta_deg, abscissa (1/s) and margin lists."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for name, c in curves.items():
        axes[0].plot(c["theta_deg"], c["abscissa"], label=name)
        if c.get("margin") is not None:
            axes[1].plot(c["theta_deg"], c["margin"], label=name)
    if title:
        fig.suptitle(f"frozen-point certificates, {title}")
    axes[0].set_ylabel("spectral abscissa of A_cλ (1/s)")
    axes[1].set_ylabel("NCF margin b(Gs, K∞) at frozen θ2")
    for ax in axes:
        for p in points_deg:
            ax.axvline(p, color="g", lw=0.5, alpha=0.5)
        ax.set_xlabel("θ2 (deg)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)



def fig_gain_rates(profile: dict, path):
    """‖dF/dθ2‖, ‖dL/dθ2‖ (1/rad) per scheme along θ2 (deg), and cond(T_F), cond(T_L) of the
    paper's law; ``profile`` is :func:`flexarm_mj.analysis.certify.schedule_profile`'s."""
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for k, v in profile.items():
        th = np.array(v["theta_deg"])[1:]
        axes[0].semilogy(th, v["dF"], label=k)
        axes[1].semilogy(th, v["dL"], label=k)
        if v.get("cond_TF"):
            axes[2].semilogy(v["theta_deg"], v["cond_TF"], label=f"cond T_F ({k})")
            axes[2].semilogy(v["theta_deg"], v["cond_TL"], label=f"cond T_L ({k})")
    for ax, lab in zip(axes, ("‖dF/dθ2‖ (1/rad)", "‖dL/dθ2‖ (1/rad)", "condition number (paper's law)")):
        ax.set_xlabel("θ2 (deg)")
        ax.set_ylabel(lab)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)


def fig_output_scaling(rows: list[dict], path):
    """γ_min along the path (band: min..max) and the frozen NCF margins of the paper's law
    and of naive interpolation at its worst θ2, against the tip unit scale of W2, one line
    per output set (rows of flexarm_mj.analysis.paper_audit.output_scaling_rows)."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8))
    for i, out in enumerate(dict.fromkeys(r["outputs"] for r in rows)):
        sel = sorted((r for r in rows if r["outputs"] == out), key=lambda r: r["tip_scale"])
        x = [r["tip_scale"] for r in sel]
        a.fill_between(x, [r["gamma_min_min"] for r in sel], [r["gamma_min_max"] for r in sel], color=f"C{i}",
                       alpha=0.3)
        a.plot(x, [r["gamma_min_max"] for r in sel], "o-", color=f"C{i}", label=f"outputs {out}: max over θ2")
        b.plot(x, [np.nan if r["margin_scheduled"] is None else r["margin_scheduled"] for r in sel], "o-",
               color=f"C{i}", label=f"{out}: paper's law (gaps: law not built)")
        b.plot(x, [r["margin_naive"] for r in sel], "s--", color=f"C{i}", label=f"{out}: naive")
        b.plot(x, [r["design_margin"] for r in sel], ":", color=f"C{i}", label=f"{out}: 1/γ at the points")
    a.axhline(4.6, color="k", lw=0.8, ls=":", label="γ = 4.6 (paper)")
    for ax in (a, b):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("tip scale of W2, 1/m (1: metres, 1000: millimetres)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    a.set_ylabel("γ_min of the shaped plant (W_s)")
    b.set_ylabel("frozen NCF margin at the law's worst θ2")
    a.set_title("γ_min depends on the output units")
    b.set_title("margins, same θ2 (γ = 1.1 γ_min)")
    return _save(fig, path)


def fig_distance_spectra(spectra: list[dict], path):
    """Pointwise chordal distance κ(ω) (solid; its sup is the ν-gap) and σ̄([ΔN, ΔM](jω))
    (dashed; its sup is Eq. 20's distance) from the −90° shaped plant, one panel per
    output set (data of flexarm_mj.analysis.paper_audit.distance_spectra)."""
    fig, axes = plt.subplots(1, len(spectra), figsize=(5.2 * len(spectra), 3.8), squeeze=False)
    for ax, sp in zip(axes[0], spectra):
        w = sp["omega_rad_s"]
        for i, (th, c) in enumerate(sp["curves"].items()):
            ax.semilogx(w, c["chordal"], color=f"C{i}", label=f"κ, θ2 = {th}°")
            ax.semilogx(w, c["eq20"], "--", color=f"C{i}", label=f"Eq. 20 pointwise, {th}°")
        ax.set_xlabel("ω (rad/s)")
        ax.set_ylabel(f"distance from θ2 = {sp['ref_deg']:g}°")
        ax.set_title(f"outputs {sp['outputs']}, weight {sp['weight']}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)


def fig_delta_n(reports: list[dict], path):
    """Eq. 24's ‖Δ_N‖∞ along θ2 against ε_max (Eq. 25 needs ‖Δ_N‖∞ < ε_max), one line per
    design (data of flexarm_mj.analysis.paper_audit.delta_n_rows; unbounded ones are named
    in the legend, not drawn)."""
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for i, r in enumerate(reports):
        tag = f"{r['weight']}, outputs {r['outputs']}"
        if r["unbounded"]:
            ax.plot([], [], color=f"C{i}", label=f"‖Δ_N‖∞, {tag}: unbounded (pole at ω = 0)")
        else:
            ax.semilogy(r["theta2_deg"], r["delta_n"], color=f"C{i}", label=f"‖Δ_N‖∞, {tag}")
        ax.semilogy(r["theta2_deg"], r["epsilon_max"], ":", color=f"C{i}", label=f"ε_max, {tag}")
    ax.set_xlabel("θ2 (deg)")
    ax.set_ylabel("Eq. 24 vs ε_max")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)
