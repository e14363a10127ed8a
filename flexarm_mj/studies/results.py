"""Tables and plots of a study, derived from its results store and written atomically:
runs.csv, summary.csv / summary.json, worst.json / worst.md (the worst case per scheme),
error against each swept parameter, worst case against each, stability map."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexarm_mj.storage import atomic_path, atomic_write_text
from flexarm_mj.storage.store import row_status

__all__ = ["write_outputs", "summarize", "worst_cases", "worst_markdown", "regenerate", "curve", "Layout"]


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
        st = [row_status(r) for r in sel]
        ok = [r["rms_tip_error_m"] for r, s in zip(sel, st) if s == "stable" and r.get("rms_tip_error_m") is not None]
        out.append({"plant": plant, "controller": ctrl, "runs": len(sel), "stable": st.count("stable"),
                    "diverged": st.count("diverged"), "errors": st.count("error"),
                    "stable_fraction": len(ok) / len(sel) if sel else None,
                    "median_rms_tip_error_m": float(np.median(ok)) if ok else None,
                    "p95_rms_tip_error_m": float(np.percentile(ok, 95)) if ok else None})
    return out


def worst_cases(rows: list[dict], dimensions: tuple) -> list[dict]:
    """Per (plant, controller and feed-forward): runs, how many were not stable, the worst
    tip RMS error over the stable runs (m) and the point (dimension values) where it was
    reached; the worst of all the runs is that of the unstable ones when there are any."""
    out = []
    for plant, label in sorted({(r["plant"], curve(r)) for r in rows}):
        sel = [r for r in rows if r["plant"] == plant and curve(r) == label]
        ok = [r for r in sel if row_status(r) == "stable" and r.get("rms_tip_error_m") is not None]
        worst = max(ok, key=lambda r: r["rms_tip_error_m"], default=None)
        out.append({"plant": plant, "controller": label, "runs": len(sel), "not_stable": len(sel) - len(ok),
                    "worst_rms_tip_error_m": None if worst is None else worst["rms_tip_error_m"],
                    "worst_max_tip_error_m": None if worst is None else worst.get("max_tip_error_m"),
                    "worst_at": None if worst is None else {d: worst.get(d) for d in dimensions}})
    return out


def worst_markdown(worst: list[dict], title: str) -> str:
    """The worst cases as a Markdown table, plants as columns (mm; "n unstable" beside)."""
    plants = list(dict.fromkeys(w["plant"] for w in worst))
    labels = list(dict.fromkeys(w["controller"] for w in worst))
    by = {(w["plant"], w["controller"]): w for w in worst}

    def cell(w):
        if w is None:
            return "–"
        v = w["worst_rms_tip_error_m"]
        text = "no stable run" if v is None else f"{1000 * v:.3g}"
        return text + (f" ({w['not_stable']} of {w['runs']} not stable)" if w["not_stable"] else "")

    lines = [f"*{title}: worst tip RMS over the stable runs, mm*", "",
             "| controller | " + " | ".join(plants) + " |", "|---|" + "---|" * len(plants)]
    lines += [f"| {c} | " + " | ".join(cell(by.get((p, c))) for p in plants) + " |" for c in labels]
    return "\n".join(lines) + "\n"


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
    rows = [{**r, "status": row_status(r)} for r in rows]
    atomic_write_text(out / "runs.csv", _csv(rows))
    summ = summarize(rows)
    atomic_write_text(out / "summary.csv", _csv(summ))
    atomic_write_text(out / "summary.json", json.dumps(summ, indent=1, allow_nan=False))
    worst = worst_cases(rows, spec.dimensions)
    atomic_write_text(out / "worst.json", json.dumps(worst, indent=1, allow_nan=False))
    atomic_write_text(out / "worst.md", worst_markdown(worst, spec.name))
    if not figures:
        return
    import matplotlib

    matplotlib.use("Agg")
    for plant in spec.plants:
        for dim in spec.dimensions:
            _save(_error_figure(rows, spec, plant, dim), out / f"error_vs_{dim}_{plant}.png")
        if len(spec.dimensions) >= 2:
            _save(_stability_map(rows, spec, plant), out / f"stability_map_{plant}.png")
        if spec.dimensions:
            _save(_worst_figure(rows, spec, plant), out / f"worst_vs_dimensions_{plant}.png")


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def _curves(spec: Layout) -> tuple[list, dict, dict]:
    """(labels, colour, line style) of a study's curves: one colour per controller, solid
    with the rigid feed-forward, dashed with the flexible one, dotted with it adapted."""
    from flexarm_mj.simulation.runs import run_label

    labels = [run_label(c, f) for c in spec.controllers for f in spec.feedforwards]
    color = {run_label(c, f): f"C{i % 10}" for i, c in enumerate(spec.controllers) for f in spec.feedforwards}
    style = {"rigid": "-", "flexible": "--", "flexible+adapt": ":"}
    dash = {run_label(c, f): style.get(f, "-") for c in spec.controllers for f in spec.feedforwards}
    return labels, color, dash


def _error_figure(rows: list[dict], spec: Layout, plant: str, dim: str):
    """Tip RMS error of the stable runs against one dimension, a curve per controller and
    per value of the other dimensions that vary; below it, which runs were not stable."""
    import matplotlib.pyplot as plt

    labels, color, dash = _curves(spec)
    others = [d for d in spec.dimensions if d != dim and len({r.get(d) for r in rows}) > 1]
    fig, (ax, axs) = plt.subplots(2, 1, figsize=(6.5, 4.8), sharex=True, height_ratios=(4, 1))
    for ci, c in enumerate(labels):
        groups = _groups([r for r in rows if r["plant"] == plant and curve(r) == c and dim in r], others)
        for gi, (g, grp) in enumerate(groups):
            style = {"color": color[c], "alpha": 1.0 if len(groups) == 1 else 0.35 + 0.65 * gi / (len(groups) - 1),
                     "fmt": "o" if spec.samples else "o" + dash[c]}
            _plot_group(ax, axs, grp, dim, ci, f"{c}{' (' + _tag(others, g) + ')' if others else ''}", style)
    _finish_error_axes(ax, axs, labels, dim, f"{spec.name}: {plant}", log=any(r["status"] == "stable" for r in rows))
    fig.tight_layout()
    return fig


def _finish_error_axes(ax, axs, labels: list, dim: str, title: str, log: bool) -> None:
    ax.set_ylabel("tip RMS error, stable runs (mm)")
    if log:
        ax.set_yscale("log")  # rigid and flexible feed-forwards differ by decades
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    axs.set_yticks(range(len(labels)), labels, fontsize=7)
    axs.set_ylim(-0.5, len(labels) - 0.5)
    axs.set_ylabel("unstable", fontsize=8)
    axs.set_xlabel(_label(dim))
    _ticks(axs, dim)


def _groups(rows: list[dict], dims: list) -> list[tuple]:
    """(values of ``dims``, the rows that have them), one per distinct combination, in a fixed order."""
    keys = sorted({tuple(r.get(d) for d in dims) for r in rows}, key=str)
    return [(k, [r for r in rows if tuple(r.get(d) for d in dims) == k]) for k in keys]


def _tag(dims, values) -> str:
    """``d = v, ...`` naming one group of the other dimensions."""
    return ", ".join(f"{d} = {v:g}" if isinstance(v, (int, float)) else f"{d} = {v}" for d, v in zip(dims, values))


def _plot_group(ax, axs, grp: list[dict], dim: str, row: int, label: str, style: dict) -> None:
    """One curve (the stable runs' RMS error, mm) on ``ax``, and its unstable runs as
    crosses on row ``row`` of ``axs``."""
    xs = _axis(dim, [r[dim] for r in grp])
    ys = np.array([r["rms_tip_error_m"] if r["status"] == "stable" else np.nan for r in grp], float)
    order = np.argsort(xs, kind="stable")
    ax.plot(xs[order], 1000 * ys[order], style["fmt"], ms=3, color=style["color"], alpha=style["alpha"], label=label)
    bad = np.array([r["status"] != "stable" for r in grp])
    if bad.any():
        axs.plot(xs[bad], np.full(bad.sum(), row), "x", color=style["color"])


def _worst_figure(rows: list[dict], spec: Layout, plant: str):
    """A panel per dimension: for each controller and feed-forward, the worst tip RMS error
    over the other dimensions at each of its values (stable runs, mm, log scale); a value
    with a run that was not stable is marked with a cross at the top."""
    import matplotlib.pyplot as plt

    labels, color, dash = _curves(spec)
    dims = spec.dimensions
    fig, axes = plt.subplots(1, len(dims), figsize=(2.6 * len(dims) + 1.6, 3.6), squeeze=False, sharey=True)
    for ax, dim in zip(axes[0], dims):
        for c in labels:
            sel = [r for r in rows if r["plant"] == plant and curve(r) == c and dim in r]
            values = sorted({r[dim] for r in sel}, key=lambda v: (isinstance(v, str), v))
            worst = [max([r["rms_tip_error_m"] for r in sel if r[dim] == v and r["status"] == "stable"], default=np.nan)
                     for v in values]
            bad = [any(r["status"] != "stable" for r in sel if r[dim] == v) for v in values]
            xs = _axis(dim, values)
            ax.plot(xs, 1000 * np.array(worst, float), "o" + dash[c], ms=3, color=color[c], label=c)
            ax.plot(xs[np.array(bad, bool)], np.full(sum(bad), 1.0), "x", color=color[c], transform=ax.get_xaxis_transform())
        ax.set_xlabel(_label(dim), fontsize=7)
        _ticks(ax, dim)
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("worst tip RMS, stable runs (mm)")
    axes[0][-1].legend(fontsize=6, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.suptitle(f"{spec.name}, {plant}: worst case over the other dimensions (x at top: a run not stable)", fontsize=9)
    fig.tight_layout()
    return fig


def _stability_map(rows: list[dict], spec: Layout, plant: str):
    """Which runs were stable over the first two dimensions, a panel per controller."""
    import matplotlib.pyplot as plt

    labels, _, _ = _curves(spec)
    a, b = spec.dimensions[:2]
    fig, axes = plt.subplots(1, len(labels), figsize=(3.6 * len(labels), 3.4), squeeze=False)
    for ax, c in zip(axes[0], labels):
        sel = [r for r in rows if r["plant"] == plant and curve(r) == c]
        st = np.array([r["status"] == "stable" for r in sel], dtype=bool)  # bool also when a label has no rows yet
        xa, xb = _axis(a, [r[a] for r in sel]), _axis(b, [r[b] for r in sel])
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
    return fig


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
