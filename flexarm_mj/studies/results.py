"""Tables and plots of a study, derived from its results store and written atomically:
runs.csv, summary.csv / summary.json, error against each swept parameter, stability map."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexarm_mj.storage import atomic_path, atomic_write_text

__all__ = ["write_outputs", "summarize", "regenerate", "curve", "Layout"]


@dataclass(frozen=True)
class Layout:
    """What a study's tables and figures are drawn by: its name, plants, controllers,
    feed-forwards, dimension names and whether it samples, as plain names. Read from the
    stored spec as data (:meth:`from_stored`): drawing a folder's figures needs none of
    the plugins that registered its names, and imports nothing the folder names."""

    name: str
    plants: tuple
    controllers: tuple
    feedforwards: tuple
    dimensions: tuple
    samples: int

    @classmethod
    def of(cls, spec) -> "Layout":
        """The layout of a StudySpec."""
        return cls(spec.name, tuple(spec.plants), tuple(spec.controllers), tuple(spec.feedforwards),
                   tuple(d.name for d in spec.dimensions), spec.samples)

    @classmethod
    def from_stored(cls, spec: dict, where) -> "Layout":
        """The layout of a stored spec (``StudySpec.to_dict()`` form); StoreError naming
        ``where`` when it is not that."""
        from flexarm_mj.errors import StoreError

        def names(key, default=None):
            v = spec.get(key, default)
            if not (isinstance(v, list) and v and all(isinstance(x, str) for x in v)):
                raise StoreError(f"{where}: the stored spec's {key} is not a list of names")
            return tuple(v)

        dims = spec.get("dimensions", {})
        samples = spec.get("samples", 0)
        if not isinstance(spec.get("name"), str) or not isinstance(dims, dict) or isinstance(samples, bool) \
                or not isinstance(samples, int):
            raise StoreError(f"{where}: the stored spec is not a study spec (name, dimensions, samples)")
        return cls(spec["name"], names("plants"), names("controllers"), names("feedforwards", ["rigid"]),
                   tuple(str(d) for d in dims), samples)


def _status(r: dict) -> str:
    if r.get("exception"):
        return "error"
    return "stable" if r.get("stable") else "diverged"


def curve(r: dict) -> str:
    """The label a row is grouped under: its controller, with "+flexible" when it ran with
    the flexible feed-forward (:func:`~flexarm_mj.simulation.runs.run_label`)."""
    from flexarm_mj.simulation.runs import run_label

    return run_label(r["controller"], r.get("feedforward"))


def summarize(rows: list[dict]) -> list[dict]:
    """Per (plant, controller and feed-forward): runs, how many were stable, diverged (a
    result) and raised (an error), the stable fraction, and the median and 95th percentile
    of the tip RMS error over the stable runs (m; None when no run was stable)."""
    out = []
    for plant, ctrl in sorted({(r["plant"], curve(r)) for r in rows}):
        sel = [r for r in rows if r["plant"] == plant and curve(r) == ctrl]
        st = [_status(r) for r in sel]
        ok = [r["rms_tip_error_m"] for r, s in zip(sel, st) if s == "stable" and r.get("rms_tip_error_m") is not None]
        out.append({"plant": plant, "controller": ctrl, "runs": len(sel), "stable": st.count("stable"),
                    "diverged": st.count("diverged"), "errors": st.count("error"),
                    "stable_fraction": len(ok) / len(sel) if sel else None,
                    "median_rms_tip_error_m": float(np.median(ok)) if ok else None,
                    "p95_rms_tip_error_m": float(np.percentile(ok, 95)) if ok else None})
    return out


def _csv(rows: list[dict]) -> str:
    fields = []
    for r in rows:
        for k in r:
            if k not in fields and k != "traceback":
                fields.append(k)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(r)
    return buf.getvalue()


def _label(name: str) -> str:
    from .parameters import PARAMETERS

    return PARAMETERS[name].label if name in PARAMETERS else name


def _choices(dim: str) -> tuple | None:
    from .parameters import PARAMETERS

    return PARAMETERS[dim].choices if dim in PARAMETERS else None


def _axis(dim: str, values) -> np.ndarray:
    """Plot coordinates of a dimension's values: the values, or a named value's index."""
    names = _choices(dim)
    if names is not None:
        return np.array([names.index(v) if v in names else np.nan for v in values], dtype=float)
    return np.array(values, dtype=float)


def _ticks(ax, dim: str, which: str = "x") -> None:
    names = _choices(dim)
    if names is not None:
        (ax.set_xticks if which == "x" else ax.set_yticks)(range(len(names)), names)


def write_outputs(rows: list[dict], spec, out, figures: bool = True) -> None:
    """Write every derived file of a study into ``out``, each atomically: the tables, and
    the figures unless ``figures`` is False. ``spec``: a StudySpec or its :class:`Layout`."""
    out = Path(out)
    spec = spec if isinstance(spec, Layout) else Layout.of(spec)
    rows = [{**r, "status": _status(r)} for r in rows]
    atomic_write_text(out / "runs.csv", _csv(rows))
    summ = summarize(rows)
    atomic_write_text(out / "summary.csv", _csv(summ))
    atomic_write_text(out / "summary.json", json.dumps(summ, indent=1, allow_nan=False))
    if not figures:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dims = list(spec.dimensions)
    from flexarm_mj.simulation.runs import run_label

    ctrls = [run_label(c, f) for c in spec.controllers for f in spec.feedforwards]
    # one colour per controller, solid with the rigid feed-forward and dashed with the flexible one
    color = {run_label(c, f): f"C{i % 10}" for i, c in enumerate(spec.controllers) for f in spec.feedforwards}
    dash = {run_label(c, f): ("--" if f == "flexible" else "-") for c in spec.controllers for f in spec.feedforwards}
    for plant in spec.plants:
        for dim in dims:
            others = [d for d in dims if d != dim and len({r.get(d) for r in rows}) > 1]
            fig, (ax, axs) = plt.subplots(2, 1, figsize=(6.5, 4.8), sharex=True, height_ratios=(4, 1))
            for ci, c in enumerate(ctrls):
                sel = [r for r in rows if r["plant"] == plant and curve(r) == c and dim in r]
                groups = sorted({tuple(r.get(d) for d in others) for r in sel}, key=str)
                for gi, g in enumerate(groups):
                    grp = [r for r in sel if tuple(r.get(d) for d in others) == g]
                    xs = _axis(dim, [r[dim] for r in grp])
                    ys = np.array([r["rms_tip_error_m"] if r["status"] == "stable" else np.nan for r in grp], float)
                    order = np.argsort(xs, kind="stable")
                    tag = ", ".join(f"{d} = {v:g}" if isinstance(v, (int, float)) else f"{d} = {v}"
                                    for d, v in zip(others, g))
                    ax.plot(xs[order], 1000 * ys[order], "o" + dash[c] if not spec.samples else "o", ms=3,
                            color=color[c], alpha=1.0 if len(groups) == 1 else 0.35 + 0.65 * gi / (len(groups) - 1),
                            label=f"{c}{' (' + tag + ')' if tag else ''}")
                    bad = np.array([r["status"] != "stable" for r in grp])
                    if bad.any():
                        axs.plot(xs[bad], np.full(bad.sum(), ci), "x", color=color[c])
            ax.set_ylabel("tip RMS error, stable runs (mm)")
            if any(r["status"] == "stable" for r in rows):
                ax.set_yscale("log")  # rigid and flexible feed-forwards differ by decades
            ax.set_title(f"{spec.name}: {plant}")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=6, ncol=2)
            axs.set_yticks(range(len(ctrls)), ctrls, fontsize=7)
            axs.set_ylim(-0.5, len(ctrls) - 0.5)
            axs.set_ylabel("unstable", fontsize=8)
            axs.set_xlabel(_label(dim))
            _ticks(axs, dim)
            fig.tight_layout()
            with atomic_path(out / f"error_vs_{dim}_{plant}.png") as tmp:
                fig.savefig(tmp, dpi=110, format="png")
            plt.close(fig)
        if len(dims) >= 2:
            a, b = dims[:2]
            fig, axes = plt.subplots(1, len(ctrls), figsize=(3.6 * len(ctrls), 3.4), squeeze=False)
            for ax, c in zip(axes[0], ctrls):
                sel = [r for r in rows if r["plant"] == plant and curve(r) == c]
                st = np.array([r["status"] == "stable" for r in sel])
                xa = _axis(a, [r[a] for r in sel])
                xb = _axis(b, [r[b] for r in sel])
                _ticks(ax, a)
                _ticks(ax, b, "y")
                ax.scatter(xa[st], xb[st], c="tab:green", s=30, label="stable")
                ax.scatter(xa[~st], xb[~st], c="tab:red", marker="x", s=30, label="diverged or error")
                ax.set_xlabel(_label(a), fontsize=8)
                ax.set_ylabel(_label(b), fontsize=8)
                ax.set_title(c)
            axes[0][0].legend(fontsize=7)
            fig.suptitle(f"{spec.name}: stability map, {plant}")
            fig.tight_layout()
            with atomic_path(out / f"stability_map_{plant}.png") as tmp:
                fig.savefig(tmp, dpi=110, format="png")
            plt.close(fig)


def regenerate(out) -> list[dict]:
    """Rewrite a study folder's derived files from its store alone (no plugin is imported:
    the spec is read as data); returns its rows."""
    from flexarm_mj.errors import StoreError
    from flexarm_mj.storage import load

    owner, rows, _meta = load(out)
    if owner.get("kind") != "study":
        raise StoreError(f"{out} is not a study folder (its owner is {owner.get('kind')!r})")
    where = Path(out) / "results.sqlite"
    bad = next((r["key"] for r in rows if not (isinstance(r.get("plant"), str) and isinstance(r.get("controller"), str))),
               None)
    if bad is not None:
        raise StoreError(f"{where}: the row of run {bad[:12]} has no plant and controller names")
    write_outputs(rows, Layout.from_stored(owner["spec"], where), out)
    return rows
