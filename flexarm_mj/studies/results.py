"""Tables and plots of a study: runs.csv, summary.csv, error vs parameter, stability map."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = ["write_outputs", "summarize"]


def summarize(rows: list[dict]) -> list[dict]:
    """Per (plant, controller): runs, stability fraction, median and 95th percentile of the
    tip RMS error over the stable runs (m)."""
    out = []
    keys = sorted({(r["plant"], r["controller"]) for r in rows})
    for plant, ctrl in keys:
        sel = [r for r in rows if r["plant"] == plant and r["controller"] == ctrl]
        ok = [r["rms_tip_error_m"] for r in sel if r.get("stable") and r.get("rms_tip_error_m") is not None]
        out.append({"plant": plant, "controller": ctrl, "runs": len(sel),
                    "stable_fraction": len(ok) / len(sel) if sel else float("nan"),
                    "median_rms_tip_error_m": float(np.median(ok)) if ok else float("nan"),
                    "p95_rms_tip_error_m": float(np.percentile(ok, 95)) if ok else float("nan")})
    return out


def _write_csv(path: Path, rows: list[dict]) -> None:
    fields = []
    for r in rows:
        for k in r:
            if k not in fields and k != "traceback":
                fields.append(k)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)


def write_outputs(rows: list[dict], spec, out) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    _write_csv(out / "runs.csv", rows)
    _write_csv(out / "summary.csv", summarize(rows))
    dims = [d.name for d in spec.dimensions]
    ctrls = list(spec.controllers)
    for plant in spec.plants:
        for dim in dims:
            fig, ax = plt.subplots(figsize=(6, 4))
            for c in ctrls:
                sel = [r for r in rows if r["plant"] == plant and r["controller"] == c and dim in r]
                xs = np.array([r[dim] for r in sel], dtype=float)
                ys = np.array([r["rms_tip_error_m"] if r.get("stable") else np.nan for r in sel], dtype=float)
                order = np.argsort(xs, kind="stable")
                ax.plot(xs[order], 100 * ys[order], "o-" if not spec.samples else "o", ms=3, label=c)
                bad = ~np.isfinite(ys)
                if bad.any():
                    ax.plot(xs[bad], np.zeros(bad.sum()), "x", color="r")
            ax.set_xlabel(dim)
            ax.set_ylabel("tip RMS error (cm); x = unstable")
            ax.set_title(f"{spec.name}: {plant}")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
            fig.tight_layout()
            fig.savefig(out / f"error_vs_{dim}_{plant}.png", dpi=110)
            plt.close(fig)
        if len(dims) >= 2:
            a, b = dims[:2]
            fig, axes = plt.subplots(1, len(ctrls), figsize=(3.6 * len(ctrls), 3.4), squeeze=False)
            for ax, c in zip(axes[0], ctrls):
                sel = [r for r in rows if r["plant"] == plant and r["controller"] == c]
                st = np.array([bool(r.get("stable")) for r in sel])
                xa = np.array([r[a] for r in sel], dtype=float)
                xb = np.array([r[b] for r in sel], dtype=float)
                ax.scatter(xa[st], xb[st], c="tab:green", s=30, label="stable")
                ax.scatter(xa[~st], xb[~st], c="tab:red", marker="x", s=30, label="unstable")
                ax.set_xlabel(a)
                ax.set_ylabel(b)
                ax.set_title(c)
            axes[0][0].legend(fontsize=7)
            fig.suptitle(f"{spec.name}: stability map, {plant}")
            fig.tight_layout()
            fig.savefig(out / f"stability_map_{plant}.png", dpi=110)
            plt.close(fig)
