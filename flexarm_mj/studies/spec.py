"""Study specification: what to compare, on which plant, under which mismatches.

TOML schema (every key but ``name`` optional; see scripts/studies/*.toml):

    name = "payload_stiffness"          # the study's name (required)
    plants = ["model12"]                # evaluation plants: model8, model12, mujoco, yours
    controllers = ["scheduled", "naive", "lti-65"]   # any registered name, yours too
    feedforwards = ["rigid", "flexible"] # feed-forwards each controller runs with (default rigid)
    feedforward_modes = 2               # modes per link of the flexible inverse's model (default:
                                        # the design model's)
    feedforward_basis = "static-correction"  # that model's shapes (default: the design model's)
    plugins = ["my_controllers"]        # modules that register your controllers/plants
                                        # (imported here and in every Dask worker)
    samples = 0                         # 0: full grid over the grid dimensions;
                                        # N > 0: N random draws from the distributions
    seed = 0                            # base seed (run i uses seed + i)
    [design]                            # the design model (never perturbed)
    weight = "robust"                   # seed | robust | none
    outputs = "both"                    # tip | joints | both
    linearization = "rest"              # rest | motion (plants along the flexible nominal)
    speed_profile = "smooth"            # smooth | truncated
    gamma = 4.6                         # optional absolute γ (else factor·γ_min)
    tip_scale = 1.0                     # W2 per metre of tip (1: m, 1000: mm); joint_scale per rad
    [dimensions.payload_mass]           # one table per swept dimension, either
    grid = [0.0, 0.1, 0.3]              #   a grid of values, or
    # dist = "uniform", low = .., high = ..   or   dist = "normal", mean = .., std = ..

A dimension varies one study parameter (:data:`~flexarm_mj.studies.parameters.PARAMETERS`:
every numeric arm field by its own name, ``link1.EI`` say, relative link changes such as
``EI1_pct``, and the run's options); its values are checked against the parameter's range
before any run starts. Perturbations apply once to the nominal parameters (seed_params()),
never compounding.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

from flexarm_mj.errors import ParameterError
from flexarm_mj.registry import load_plugins, parse_controller, parse_plant
from flexarm_mj.studies.parameters import PARAMETERS, study_parameter

__all__ = ["PARAMETERS", "Dimension", "StudySpec", "load_spec"]

@dataclass(frozen=True)
class Dimension:
    """One swept dimension: a grid, or a distribution ("uniform" low..high, "normal")."""

    name: str
    grid: tuple | None = None
    dist: str | None = None
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None

    def __post_init__(self):
        where = f"dimensions.{self.name}"
        par = study_parameter(self.name)
        if (self.grid is None) == (self.dist is None):
            raise ParameterError(f"{where}: give either 'grid' or 'dist'")
        if self.grid is not None:
            if len(self.grid) == 0:
                raise ParameterError(f"{where}.grid must not be empty")
            for v in self.grid:
                par.check(v, f"{where}.grid")
            return
        if par.integer or par.choices is not None:
            raise ParameterError(f"{where}: {self.name} takes a grid, not a distribution")
        if self.dist == "uniform":
            if self.low is None or self.high is None:
                raise ParameterError(f"{where}: uniform needs 'low' and 'high'")
            par.check(self.low, f"{where}.low")
            par.check(self.high, f"{where}.high")
            if not self.low <= self.high:
                raise ParameterError(f"{where}: negative range, low = {self.low} > high = {self.high}")
        elif self.dist == "normal":
            if self.mean is None or self.std is None:
                raise ParameterError(f"{where}: normal needs 'mean' and 'std'")
            par.check(self.mean, f"{where}.mean")
            if isinstance(self.std, bool) or not isinstance(self.std, (int, float)) \
                    or not (math.isfinite(self.std) and self.std >= 0):
                raise ParameterError(f"{where}.std must be a finite number >= 0, got {self.std!r}")
        else:
            raise ParameterError(f"{where}.dist must be 'uniform' or 'normal', got {self.dist!r}")

    @property
    def parameter(self):
        """The :class:`~flexarm_mj.studies.parameters.Parameter` this dimension varies."""
        return study_parameter(self.name)

    def draw(self, rng):
        """One value: uniform on [low, high], or normal, kept inside the parameter's range."""
        if self.dist == "uniform":
            return float(rng.uniform(self.low, self.high))
        par = self.parameter
        lo = math.nextafter(par.low, math.inf) if par.low_open else par.low
        hi = math.nextafter(par.high, -math.inf) if par.high_open else par.high
        return float(min(max(rng.normal(self.mean, self.std), lo), hi))


#: Largest number of random draws of a study.
MAX_SAMPLES = 1_000_000


@dataclass(frozen=True)
class StudySpec:
    """A study (the TOML file as a Python object). See the module docstring."""

    name: str
    plants: tuple = ("model12",)
    controllers: tuple = ("scheduled", "naive", "lti-65")
    dimensions: tuple = ()
    samples: int = 0
    seed: int = 0
    design: dict = field(default_factory=dict)
    plugins: tuple = ()
    feedforwards: tuple = ("rigid",)
    feedforward_modes: int | None = None
    feedforward_basis: str | None = None

    def __post_init__(self):
        from flexarm_mj.constants import FEEDFORWARDS
        from flexarm_mj.model.params import MAX_MODES, check_feedforward_basis

        ff = self.feedforwards
        if isinstance(ff, str) or not isinstance(ff, (list, tuple)) or not ff or any(f not in FEEDFORWARDS for f in ff) \
                or len(set(ff)) != len(ff):
            raise ParameterError(f"feedforwards must be a non-empty list of distinct names from {FEEDFORWARDS}, got {ff!r}")
        object.__setattr__(self, "feedforwards", tuple(ff))
        m = self.feedforward_modes
        if m is not None and (isinstance(m, bool) or not isinstance(m, int) or not 1 <= m <= MAX_MODES):
            raise ParameterError(f"feedforward_modes must be an integer in 1..{MAX_MODES}, got {m!r}")
        check_feedforward_basis("", self.feedforward_basis, m)
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError("name: required, a non-empty string")
        if isinstance(self.plugins, str) or not all(isinstance(m, str) for m in self.plugins):
            raise ParameterError(f"plugins must be a list of module names, got {self.plugins!r}")
        object.__setattr__(self, "plugins", tuple(self.plugins))
        for what in ("plants", "controllers"):
            v = getattr(self, what)
            if isinstance(v, str) or not isinstance(v, (list, tuple)):
                raise ParameterError(f"{what} must be a list of names, got {v!r}")
        load_plugins(self.plugins)  # they register the controller and plant names checked next
        for what, parse, items in (("plants", parse_plant, self.plants), ("controllers", parse_controller,
                                                                          self.controllers)):
            for x in items:
                try:
                    parse(x)
                except ParameterError as exc:
                    raise ParameterError(f"{what}: {exc}") from None
        object.__setattr__(self, "plants", tuple(str(parse_plant(p)) for p in self.plants))
        object.__setattr__(self, "controllers", tuple(str(parse_controller(c)) for c in self.controllers))
        if not self.plants or not self.controllers:
            raise ParameterError("plants and controllers must not be empty")
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or not 0 <= self.samples <= MAX_SAMPLES:
            raise ParameterError(f"samples must be an integer in [0, {MAX_SAMPLES}], got {self.samples!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.samples and not any(d.dist for d in self.dimensions):
            raise ParameterError("samples > 0 needs at least one dimension with a 'dist'")
        if not self.samples and any(d.dist for d in self.dimensions):
            raise ParameterError("a dimension with 'dist' needs samples > 0")
        if not isinstance(self.design, dict):
            raise ParameterError(f"design must be a table (weight, outputs, gamma, factor), got {self.design!r}")
        allowed = {"weight", "outputs", "gamma", "factor", "linearization", "speed_profile", "tip_scale", "joint_scale"}
        unknown = set(self.design) - allowed
        if unknown:
            raise ParameterError(f"design: unknown field(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
        bad = [k for k, v in self.design.items() if not isinstance(v, (str, int, float))]
        if bad:
            raise ParameterError(f"design.{bad[0]} must be a name or a number, got {self.design[bad[0]]!r}")
        try:
            self.design_spec()
        except ParameterError as exc:  # the DesignSpec's own checks, named as the [design] table
            raise ParameterError(str(exc).replace("DesignSpec.", "design.", 1).replace("TipLine.", "design.", 1)) \
                from None
        fields_changed = [d.parameter.field for d in self.dimensions]
        twice = sorted({f for f in fields_changed if fields_changed.count(f) > 1})
        if twice:  # they would compound, or the later one would undo the earlier
            raise ParameterError(f"dimensions: more than one dimension changes {', '.join(twice)}")

    def design_spec(self, duration: float | None = None):
        """The study's DesignSpec (the [design] table; the paper's γ with the seed weight
        unless γ is given) for a move of ``duration`` s (default: the default move)."""
        from flexarm_mj.constants import DEFAULT_DURATION_S

        return _design_spec(tuple(sorted(self.design.items())), float(duration or DEFAULT_DURATION_S))

    @classmethod
    def from_dict(cls, data: dict) -> "StudySpec":
        """A StudySpec from the TOML schema's data (see the module docstring)."""
        known = {"name", "plants", "controllers", "dimensions", "samples", "seed", "design", "plugins", "feedforwards",
                 "feedforward_modes", "feedforward_basis"}
        unknown = set(data) - known
        if unknown:
            raise ParameterError(f"unknown field(s) {sorted(unknown)}; allowed: {sorted(known)}")
        if "name" not in data:
            raise ParameterError("name: missing required field")
        for key in ("plants", "controllers", "plugins", "feedforwards"):
            if key in data and not isinstance(data[key], list):
                raise ParameterError(f"{key} must be a list of names, e.g. {key} = [\"...\"], got {data[key]!r}")
        if "dimensions" in data and not isinstance(data["dimensions"], dict):
            raise ParameterError(f"dimensions must be a table of tables, got {data['dimensions']!r}")
        if "design" in data and not isinstance(data["design"], dict):
            raise ParameterError(f"design must be a table (weight, outputs, gamma, factor), got {data['design']!r}")
        dims = []
        for name, d in (data.get("dimensions") or {}).items():
            if not isinstance(d, dict):
                raise ParameterError(f"dimensions.{name} must be a table with 'grid' or 'dist'")
            extra = set(d) - {"grid", "dist", "low", "high", "mean", "std"}
            if extra:
                raise ParameterError(f"dimensions.{name}: unknown field(s) {sorted(extra)}")
            if "grid" in d and not isinstance(d["grid"], list):
                raise ParameterError(f"dimensions.{name}.grid must be a list of values, got {d['grid']!r}")
            dims.append(Dimension(name=name, grid=tuple(d["grid"]) if "grid" in d else None,
                                  **{k: d[k] for k in ("dist", "low", "high", "mean", "std") if k in d}))
        return cls(name=data["name"], plants=tuple(data.get("plants", cls.plants)),
                   controllers=tuple(data.get("controllers", cls.controllers)), dimensions=tuple(dims),
                   samples=data.get("samples", 0), seed=data.get("seed", 0),
                   design=data.get("design", {}), plugins=tuple(data.get("plugins", ())),
                   feedforwards=tuple(data.get("feedforwards", cls.feedforwards)),
                   feedforward_modes=data.get("feedforward_modes"),
                   feedforward_basis=data.get("feedforward_basis"))

    def to_dict(self) -> dict:
        """The spec as plain data (what spec.json records; :meth:`from_dict` reads it)."""
        dims = {}
        for d in self.dimensions:
            dims[d.name] = ({"grid": list(d.grid)} if d.grid is not None else
                            {k: getattr(d, k) for k in ("dist", "low", "high", "mean", "std") if getattr(d, k) is not None})
        out = {"name": self.name, "plants": list(self.plants), "controllers": list(self.controllers),
               "samples": self.samples, "seed": self.seed, "design": dict(self.design), "dimensions": dims,
               "plugins": list(self.plugins)}
        if self.feedforwards != ("rigid",) or self.feedforward_modes is not None:  # older specs keep their hash
            out.update({"feedforwards": list(self.feedforwards), "feedforward_modes": self.feedforward_modes})
        if self.feedforward_basis is not None:
            out["feedforward_basis"] = self.feedforward_basis
        return out


@functools.lru_cache(maxsize=256)
def _design_spec(items: tuple, duration: float):
    from flexarm_mj.design import DesignSpec
    from flexarm_mj.model.trajectory import TipLine

    d = dict(items)
    profile = d.pop("speed_profile", "smooth")
    return DesignSpec.for_weight(d.pop("weight", "robust"), d.pop("gamma", None),
                                 line=TipLine(duration=duration, speed_profile=profile), **d)


def load_spec(path, log=None) -> StudySpec:
    """Read and validate a TOML study spec; errors name the field. A spec that names
    plugins imports them (trusted code, like a Python script): ``log`` is told which,
    before they are imported."""
    from flexarm_mj.storage.files import read_toml

    data = read_toml(path, "study spec")
    if data.get("kind") == "claims":
        raise ParameterError(f"{path} is a claims study (kind = \"claims\"): run it with `flexarm claims`")
    plugins = data.get("plugins")
    if log and isinstance(plugins, list) and plugins:
        log(f"{path} names plugins: importing {', '.join(map(str, plugins))} (a spec's plugins are code it runs)")
    return StudySpec.from_dict(data)
