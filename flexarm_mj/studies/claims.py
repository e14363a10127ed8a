"""The unknown-arm study: does any plausible arm make the paper's statements true together?

The paper gives the links (Sec. VII) but not the hubs, the elbow motor, the payload, the
damping, the output units or the move's duration. A claims study draws candidate arms from
a stated box of those unknowns and evaluates, for each, the paper's checkable statements
(:data:`STATEMENTS`), each on the candidate's own design model (1 mode per link) with the
paper's outputs (tip position, scaled by the candidate's unit), W_s of Eq. 41 and γ = 4.6:

- ``crossover_u1``: u1 → tip crossover "around 1 rad/s" (Fig. 2a) at θ2 = −90° and −65°;
- ``crossover_shaped``: u1 → tip crossover of the shaped plant near 30 rad/s (Fig. 2b);
- ``gamma_below_4_6``: γ_min < 4.6 on the whole path (Fig. 3; γ = 4.6 feasible);
- ``three_points``: Eq. 20 marching from −90° selects three design points (Fig. 4);
- ``stable_on_12``: the 8-state scheduled design is frozen-stable on the 12-state model
  along the whole path (Fig. 6), and, when ``simulate`` is on, its closed loop on the
  12-state model does not diverge over the move and the settle.

TOML schema (scripts/studies/unknown_arm.toml):

    kind = "claims"
    name = "unknown_arm"
    samples = 96                 # candidates (a Latin hypercube in the box)
    quick_samples = 4            # with --quick
    seed = 0
    simulate = true              # also run the 12-state closed loop (the duration matters)
    [box.hub1_inertia]           # one table per unknown: low, high, optional scale = "log"
    low = 0.02
    high = 2.0
    scale = "log"
    [tolerances]                 # optional; the defaults are CLAIM_TOLERANCES
    crossover_u1 = [0.7, 1.4]

Every candidate is committed to the folder's results store as it finishes (resumable like
every study); ``claims.csv`` and ``report.md`` are derived from the store.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from flexarm_mj.errors import ParameterError, require_int

__all__ = ["BOX_EXTRAS", "box_parameter", "STATEMENTS", "CLAIM_TOLERANCES", "BoxDimension", "ClaimsSpec", "load_claims_spec",
           "candidates", "evaluate_candidate", "claims_sweep", "claims_report", "regenerate"]

#: Unknowns a claims box may span besides the arm's own parameters (every study parameter
#: that changes the arm: :data:`~flexarm_mj.studies.parameters.PARAMETERS`): W2's tip scale and
#: the move's duration.
BOX_EXTRAS = ("tip_scale", "duration")


def _tolerances(given: dict) -> dict:
    """CLAIM_TOLERANCES with ``given`` (a claims spec's [tolerances]) over them, checked."""
    unknown = set(given) - set(CLAIM_TOLERANCES)
    if unknown:
        raise ParameterError(f"tolerances: unknown field(s) {sorted(unknown)}; allowed: {sorted(CLAIM_TOLERANCES)}")
    tol = {**CLAIM_TOLERANCES, **given}
    for key in ("crossover_u1", "crossover_shaped"):
        v = tol[key]
        if not (isinstance(v, (list, tuple)) and len(v) == 2 and all(isinstance(x, (int, float)) for x in v)
                and 0 < v[0] < v[1]):
            raise ParameterError(f"tolerances.{key} must be [low, high] rad/s with 0 < low < high, got {v!r}")
    if not (isinstance(tol["gamma"], (int, float)) and tol["gamma"] > 1):
        raise ParameterError(f"tolerances.gamma must be a number > 1, got {tol['gamma']!r}")
    require_int("tolerances.points", tol["points"], 1)
    return {k: (tuple(v) if isinstance(v, list) else v) for k, v in tol.items()}


def box_parameter(name: str):
    """The study parameter a box dimension spans; ParameterError naming the allowed ones."""
    from flexarm_mj.studies.parameters import PARAMETERS

    allowed = sorted(n for n, p in PARAMETERS.items() if p.arm is not None or n in BOX_EXTRAS)
    if name not in allowed:
        raise ParameterError(f"box.{name}: unknown parameter {name!r}; allowed: {allowed}")
    return PARAMETERS[name]


#: The statements, in the order reports list them, with what each checks.
STATEMENTS = {
    "crossover_u1": "u1 → tip crossover ≈ 1 rad/s at θ2 = −90°, −65° (Fig. 2a)",
    "crossover_shaped": "shaped u1 → tip crossover ≈ 30 rad/s with W_s (Fig. 2b)",
    "gamma_below_4_6": "γ_min < 4.6 on the whole path, tip outputs (Fig. 3)",
    "three_points": "Eq. 20 selects three design points (Fig. 4)",
    "stable_on_12": "the 8-state scheduled design is stable on the 12-state model (Fig. 6)",
}

#: What "≈" means here: crossover intervals (rad/s), the γ bound, the number of points.
CLAIM_TOLERANCES = {"crossover_u1": (0.7, 1.4), "crossover_shaped": (20.0, 45.0), "gamma": 4.6, "points": 3}


@dataclass(frozen=True)
class BoxDimension:
    """One unknown of the box: uniform (or log-uniform) on [low, high]."""

    name: str
    low: float
    high: float
    scale: str = "linear"

    def __post_init__(self):
        where = f"box.{self.name}"
        par = box_parameter(self.name)
        if par.choices is not None or par.integer:
            raise ParameterError(f"{where}: {self.name} is not a continuous parameter; a box spans continuous ones")
        for k in ("low", "high"):
            par.check(getattr(self, k), f"{where}.{k}")
        if not self.low <= self.high:
            raise ParameterError(f"{where}: low = {self.low} > high = {self.high}")
        if self.scale not in ("linear", "log"):
            raise ParameterError(f"{where}.scale must be 'linear' or 'log', got {self.scale!r}")
        if self.scale == "log" and not self.low > 0:
            raise ParameterError(f"{where}: a log scale needs low > 0, got {self.low!r}")

    def value(self, u: float) -> float:
        """The value at u ∈ [0, 1) of the unit interval."""
        if self.scale == "log":
            return float(math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low))))
        return float(self.low + u * (self.high - self.low))


@dataclass(frozen=True)
class ClaimsSpec:
    """A claims study (the TOML file as a Python object); see the module docstring."""

    name: str
    box: tuple
    samples: int = 64
    quick_samples: int = 4
    seed: int = 0
    simulate: bool = True
    tolerances: dict = field(default_factory=dict)
    theta2_points: int = 25
    selection_points: int = 60

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError("name: required, a non-empty string")
        if not self.box:
            raise ParameterError("box: at least one [box.NAME] table is needed")
        for key, lo, hi in (("samples", 1, 100_000), ("quick_samples", 1, 100_000), ("seed", 0, 2**31 - 1),
                            ("theta2_points", 3, 1000), ("selection_points", 3, 1000)):
            require_int(key, getattr(self, key), lo, hi)
        if not isinstance(self.simulate, bool):
            raise ParameterError(f"simulate must be true or false, got {self.simulate!r}")
        object.__setattr__(self, "tolerances", _tolerances(self.tolerances))

    @classmethod
    def from_dict(cls, data: dict) -> "ClaimsSpec":
        """A ClaimsSpec from the TOML schema's data (see the module docstring)."""
        known = {"kind", "name", "samples", "quick_samples", "seed", "simulate", "box", "tolerances",
                 "theta2_points", "selection_points"}
        unknown = set(data) - known
        if unknown:
            raise ParameterError(f"unknown field(s) {sorted(unknown)}; allowed: {sorted(known)}")
        if data.get("kind") != "claims":
            raise ParameterError(f"kind must be \"claims\" for a claims study, got {data.get('kind')!r}")
        box = data.get("box") or {}
        if not isinstance(box, dict):
            raise ParameterError("box must be a table of tables ([box.NAME] with low, high)")
        dims = []
        for name, d in box.items():
            if not isinstance(d, dict) or set(d) - {"low", "high", "scale"} or not {"low", "high"} <= set(d):
                raise ParameterError(f"box.{name} must be a table with low, high and optionally scale")
            dims.append(BoxDimension(name=name, **d))
        kw = {k: data[k] for k in ("samples", "quick_samples", "seed", "simulate", "theta2_points",
                                    "selection_points") if k in data}
        return cls(name=data.get("name"), box=tuple(dims), tolerances=dict(data.get("tolerances") or {}), **kw)

    def to_dict(self) -> dict:
        """The spec as plain data (what the store records; :meth:`from_dict` reads it)."""
        return {"kind": "claims", "name": self.name, "samples": self.samples, "quick_samples": self.quick_samples,
                "seed": self.seed, "simulate": self.simulate, "theta2_points": self.theta2_points,
                "selection_points": self.selection_points,
                "box": {d.name: {"low": d.low, "high": d.high, "scale": d.scale} for d in self.box},
                "tolerances": {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.tolerances.items()}}

    def quick(self) -> "ClaimsSpec":
        """The same study, smaller: quick_samples candidates on coarser θ2 grids."""
        return replace(self, samples=self.quick_samples, theta2_points=min(self.theta2_points, 7),
                       selection_points=min(self.selection_points, 15))


def load_claims_spec(path) -> ClaimsSpec:
    """Read and validate a claims study TOML; errors name the field."""
    from flexarm_mj.storage.files import read_toml

    return ClaimsSpec.from_dict(read_toml(path, "claims study spec"))


def candidates(spec: ClaimsSpec) -> list[dict]:
    """The candidate arms: a Latin hypercube (scipy.stats.qmc, seeded) in the box, every
    unknown stratified into ``samples`` bins; the same spec gives the same candidates."""
    from scipy.stats import qmc

    u = qmc.LatinHypercube(d=len(spec.box), seed=spec.seed).random(spec.samples)
    return [{d.name: d.value(float(x)) for d, x in zip(spec.box, row)} for row in u]


def _params_and_options(inputs: dict):
    """(the candidate's arm, W2's tip scale, the move's duration in s) of a candidate."""
    from flexarm_mj.model.params import seed_params

    params = seed_params()
    for name, value in inputs.items():
        if name not in BOX_EXTRAS:
            params = box_parameter(name).arm(params, value)
    return params, float(inputs.get("tip_scale", 1.0)), float(inputs.get("duration", 4.0))


def evaluate_candidate(inputs: dict, tolerances: dict | None = None, theta2_points: int = 25,
                       selection_points: int = 60, simulate: bool = True) -> dict:
    """The paper's statements on one candidate arm: a row with the inputs, the measured
    value behind each statement and whether it holds (``holds_NAME``), and ``n_hold``."""
    from flexarm_mj.constants import PAPER_GAMMA
    from flexarm_mj.controllers.builtin import ControllerBank
    from flexarm_mj.design import ArmDesign, paper_spec
    from flexarm_mj.model.linearize import crossover_frequency
    from flexarm_mj.model.trajectory import TipLine
    from flexarm_mj.scheduling.laws import SchedulingError, frozen_stability_report

    tol = {**CLAIM_TOLERANCES, **(tolerances or {})}
    params, tip_scale, duration = _params_and_options(inputs)
    row = dict(inputs)
    spec = paper_spec(params=params, outputs="tip", tip_scale=tip_scale, line=TipLine(duration=duration),
                      gamma=None)
    d = ArmDesign(spec)
    pts = [math.radians(-90.0), math.radians(-65.0)]
    # Fig. 2a: the unshaped plant in the candidate's units (W2 without W_s's input weight).
    cu = [crossover_frequency(tip_scale * d.plant(p), input_index=0) for p in pts]
    cs = [crossover_frequency(d.shaped(p), input_index=0) for p in pts]
    lo, hi = tol["crossover_u1"]
    row.update(crossover_u1_rad_s=cu, holds_crossover_u1=all(lo <= c <= hi for c in cu))
    lo, hi = tol["crossover_shaped"]
    row.update(crossover_shaped_rad_s=cs, holds_crossover_shaped=all(lo <= c <= hi for c in cs))
    g = d.gamma_min_curve(d.theta2_grid(theta2_points))
    row.update(gamma_min_max=float(g.max()), gamma_min_min=float(g.min()),
               holds_gamma_below_4_6=bool(g.max() < tol["gamma"]))
    sel = d.select_points(d.theta2_grid(selection_points))
    row.update(eq20_points=len(sel.points), eq20_points_deg=np.degrees(sel.points).tolist(),
               holds_three_points=len(sel.points) == tol["points"])
    # Fig. 6: the paper's γ where it is feasible, else 1.1 γ_min (so the design exists).
    if g.max() < PAPER_GAMMA:
        d = ArmDesign(replace(spec, gamma=PAPER_GAMMA))
    row["gamma_design"] = "4.6" if d.spec.gamma else "1.1 gamma_min"
    try:
        bank = ControllerBank(d)
        twelve = ArmDesign(replace(d.spec, params=replace(params, n_modes=2)))
        rep = frozen_stability_report(bank.scheduler("scheduled"), d.domain.grid(theta2_points),
                                      plants=twelve.shaped_matrices, margins=False)
        row["frozen_abscissa_12_max"] = float(rep.abscissa.max())
        stable = rep.stable
        if simulate:
            from flexarm_mj.simulation.runs import RunSpec
            from flexarm_mj.simulation.runs import simulate as run

            res = run(RunSpec(plant="model12", controller="scheduled", design=d.spec,
                              plant_params=replace(params, n_modes=2)))
            row.update(sim_12_stable=bool(res.stable), sim_12_rms_tip_error_m=res.metrics().get("rms_tip_error_m"),
                       sim_12_reason=res.reason or None)
            stable = stable and res.stable
    except SchedulingError as exc:  # the law cannot be built for this arm: Fig. 6 cannot hold
        row["law_error"] = str(exc)
        stable = False
    row["holds_stable_on_12"] = bool(stable)
    row["n_hold"] = sum(bool(row[f"holds_{k}"]) for k in STATEMENTS)
    return row


def _run_candidate(job: tuple) -> dict:
    i, inputs, tol, n1, n2, simulate = job
    t0 = time.perf_counter()
    try:
        row = evaluate_candidate(inputs, tol, n1, n2, simulate)
    except Exception as exc:  # recorded, never fatal for the study
        from flexarm_mj.storage.executor import failure

        row = {**inputs, **failure(exc), "n_hold": 0}
    row.update(candidate=i, wall_s=time.perf_counter() - t0)
    return row


def claims_tasks(spec: ClaimsSpec) -> list:
    """The study's candidates as executor tasks (:class:`~flexarm_mj.storage.executor.Task`),
    each keyed by its inputs, tolerances, grids, whether it simulates, and the version."""
    from flexarm_mj import __version__
    from flexarm_mj.storage import run_key
    from flexarm_mj.storage.executor import Task

    tol = dict(spec.tolerances)
    return [Task(run_key({"candidate": c, "tolerances": tol, "grids": [spec.theta2_points, spec.selection_points],
                          "simulate": spec.simulate, "version": __version__}), f"candidate/{i:05d}",
                 (i, c, tol, spec.theta2_points, spec.selection_points, spec.simulate))
            for i, c in enumerate(candidates(spec))]


def claims_sweep(spec: ClaimsSpec, out, quick: bool = False, workers: int = 1, intent: str = "new",
                 progress: bool = True, log=None) -> list[dict]:
    """Evaluate every candidate of the study into ``out`` (each committed as it finishes;
    intent as in :func:`flexarm_mj.studies.runner.sweep`); returns the rows, in candidate
    order, and writes claims.csv and report.md."""
    from flexarm_mj.processes import backend
    from flexarm_mj.storage import ResultStore, atomic_write_text, canonical_json
    from flexarm_mj.storage.executor import execute
    from flexarm_mj.storage.store import check_owner

    spec = spec.quick() if quick else spec
    out = Path(out)
    owner = {"kind": "claims", "name": spec.name, "spec": spec.to_dict()}
    check_owner(out, owner, intent)  # read-only, before any work
    tasks = claims_tasks(spec)
    with ResultStore(out, owner, intent) as store:
        left = len({t.key for t in tasks} - store.keys())
        if log:
            log(f"claims study {spec.name!r}: {len(tasks)} candidates, {len(tasks) - left} already finished, "
                f"{left} to evaluate")
        atomic_write_text(out / "spec.json", canonical_json(spec.to_dict()))
        where = backend(workers if left > 1 else 1)
        try:
            execute(store, tasks, _run_candidate, where, desc=f"claims {spec.name}", unit="arm", progress=progress,
                    log=log)
        finally:
            where.close()
        rows = store.rows({t.key for t in tasks})
    rows.sort(key=lambda r: r.get("candidate", 0))
    claims_report(rows, spec, out)
    return rows


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "/".join(_fmt(x) for x in v)
    return "" if v is None else str(v)


def claims_report(rows: list[dict], spec: ClaimsSpec, out) -> str:
    """Write claims.csv (one row per candidate) and report.md (the box, how often each
    statement holds, the best candidates with what holds and fails); returns the report."""
    from flexarm_mj.storage import atomic_write_text

    out = Path(out)
    atomic_write_text(out / "claims.csv", _claims_csv(rows, spec))
    ok = [r for r in rows if not r.get("exception")]
    lines = [f"# Claims study {spec.name!r}: {len(rows)} candidate arms ({len(rows) - len(ok)} errors)", "",
             "The box (a Latin hypercube in it; every other parameter is seed_params()'s):", "",
             "| unknown | low | high | scale |", "|---|---|---|---|"]
    lines += [f"| {box_parameter(d.name).label} | {d.low:g} | {d.high:g} | {d.scale} |" for d in spec.box]
    tol = spec.tolerances
    lines += ["", f"Tolerances: crossover u1 → tip in {list(tol['crossover_u1'])} rad/s, shaped in "
                  f"{list(tol['crossover_shaped'])} rad/s, γ_min < {tol['gamma']}, {tol['points']} points.", "",
              "| statement | holds for |", "|---|---|"]
    lines += [f"| {what} | {sum(bool(r.get(f'holds_{k}')) for r in ok)} of {len(ok)} |" for k, what in STATEMENTS.items()]
    n_all = sum(r.get("n_hold") == len(STATEMENTS) for r in ok)
    lines += ["", f"**All {len(STATEMENTS)} statements hold together for {n_all} of {len(ok)} candidates.**", ""]
    text = "\n".join(lines + _best_candidates(ok, spec)) + "\n"
    atomic_write_text(out / "report.md", text)
    return text


def _claims_csv(rows: list[dict], spec: ClaimsSpec) -> str:
    import csv
    import io

    cols = ["candidate"] + [d.name for d in spec.box] + [
        "crossover_u1_rad_s", "crossover_shaped_rad_s", "gamma_min_max", "eq20_points", "frozen_abscissa_12_max",
        "sim_12_stable", "n_hold"] + [f"holds_{k}" for k in STATEMENTS] + ["law_error", "exception"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_fmt(r.get(c)) for c in cols])
    return buf.getvalue()


def _best_candidates(ok: list[dict], spec: ClaimsSpec) -> list[str]:
    """The table of the eight candidates with most statements holding, then lowest γ_min."""
    best = sorted(ok, key=lambda r: (-r["n_hold"], r.get("gamma_min_max", math.inf)))[:8]
    head = [d.name for d in spec.box]
    lines = ["Best candidates (most statements holding, then lowest γ_min on the path):", "",
             "| # | " + " | ".join(head) + " | holds | fails | γ_min max | Eq. 20 points | crossovers u1 / shaped, rad/s |",
             "|" + "---|" * (len(head) + 6)]
    for r in best:
        holds = ", ".join(k for k in STATEMENTS if r.get(f"holds_{k}")) or "–"
        fails = ", ".join(k for k in STATEMENTS if not r.get(f"holds_{k}")) or "–"
        lines.append(f"| {r['candidate']} | " + " | ".join(_fmt(r[h]) for h in head)
                     + f" | {holds} | {fails} | {_fmt(r['gamma_min_max'])} | {r['eq20_points']} | "
                       f"{_fmt(r['crossover_u1_rad_s'])} / {_fmt(r['crossover_shaped_rad_s'])} |")
    return lines


def regenerate(out) -> list[dict]:
    """Rewrite a claims folder's claims.csv and report.md from its store alone; returns its
    rows (in candidate order)."""
    from flexarm_mj.errors import StoreError
    from flexarm_mj.storage import load

    owner, rows, _meta = load(out)
    if owner.get("kind") != "claims":
        raise StoreError(f"{out} is not a claims folder (its owner is {owner.get('kind')!r})")
    try:
        spec = ClaimsSpec.from_dict(owner["spec"])
    except ParameterError as exc:
        raise StoreError(f"{Path(out) / 'results.sqlite'}: its stored claims spec is malformed ({exc})") from None
    rows.sort(key=lambda r: r.get("candidate", 0) if isinstance(r.get("candidate"), int) else 0)
    claims_report(rows, spec, out)
    return rows
