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

Dimensions (DIMENSIONS) and their allowed ranges are checked before any run starts.
Perturbations apply once to the nominal parameters (seed_params()), never compounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from flexarm_mj.constants import DAMPING_MODELS
from flexarm_mj.errors import ParameterError
from flexarm_mj.registry import load_plugins, parse_controller, parse_plant

__all__ = ["DIMENSIONS", "Dimension", "StudySpec", "load_spec"]

#: name -> (lo, hi, meaning). Percentages are relative changes of the nominal value.
DIMENSIONS = {
    "EI1_pct": (-90.0, 500.0, "link 1 bending stiffness change, %"),
    "EI2_pct": (-90.0, 500.0, "link 2 bending stiffness change, %"),
    "rho1_pct": (-90.0, 500.0, "link 1 mass per length change, %"),
    "rho2_pct": (-90.0, 500.0, "link 2 mass per length change, %"),
    "payload_mass": (0.0, 5.0, "payload mass at link 2's tip, kg"),
    "hub1_inertia": (0.0, 10.0, "hub 1 inertia, kg m²"),
    "hub2_inertia": (0.0, 5.0, "elbow rotor/hub inertia, kg m²"),
    "elbow_mass": (0.0, 5.0, "elbow motor mass, kg"),
    "elbow_inertia": (0.0, 5.0, "elbow stator inertia, kg m²"),
    "damping_ratio": (0.0, 0.5, "modal damping ratio"),
    "segments": (2, 100, "MuJoCo segments per link (integer)"),
    "control_rate_hz": (50.0, 10000.0, "control rate, Hz (1e4/rate must be an integer)"),
    "delay": (0, 1, "measurement delay, samples (0 or 1)"),
    "noise_tip_m": (0.0, 0.1, "tip measurement noise std, m"),
    "noise_joint_rad": (0.0, 0.1, "joint angle noise std, rad"),
    "torque_limit": (0.1, 1000.0, "torque limit on both joints, N m"),
    "duration": (0.5, 60.0, "move duration, s"),
    "damping_model": (None, None, "the analytic plants' damping model: modal | stiffness (a grid of names)"),
}
_INTEGER = {"segments", "delay"}
#: Dimensions whose values are names, not numbers: name -> allowed values.
_CATEGORICAL = {"damping_model": DAMPING_MODELS}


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
        if self.name not in DIMENSIONS:
            raise ParameterError(f"{where}: unknown parameter {self.name!r}; allowed: {sorted(DIMENSIONS)}")
        lo, hi, _ = DIMENSIONS[self.name]
        if (self.grid is None) == (self.dist is None):
            raise ParameterError(f"{where}: give either 'grid' or 'dist'")
        if self.grid is not None:
            if len(self.grid) == 0:
                raise ParameterError(f"{where}.grid must not be empty")
            for v in self.grid:
                self._check(v, lo, hi, f"{where}.grid")
        else:
            if self.dist == "uniform":
                if self.low is None or self.high is None:
                    raise ParameterError(f"{where}: uniform needs 'low' and 'high'")
                self._check(self.low, lo, hi, f"{where}.low")
                self._check(self.high, lo, hi, f"{where}.high")
                if not self.low <= self.high:
                    raise ParameterError(f"{where}: negative range, low = {self.low} > high = {self.high}")
            elif self.dist == "normal":
                if self.mean is None or self.std is None:
                    raise ParameterError(f"{where}: normal needs 'mean' and 'std'")
                self._check(self.mean, lo, hi, f"{where}.mean")
                if isinstance(self.std, bool) or not isinstance(self.std, (int, float)) \
                        or not (math.isfinite(self.std) and self.std >= 0):
                    raise ParameterError(f"{where}.std must be a finite number >= 0, got {self.std!r}")
            else:
                raise ParameterError(f"{where}.dist must be 'uniform' or 'normal', got {self.dist!r}")
            if self.name in _INTEGER or self.name in _CATEGORICAL:
                raise ParameterError(f"{where}: {self.name} takes a grid, not a distribution")

    def _check(self, v, lo, hi, where):
        if self.name in _CATEGORICAL:
            if v not in _CATEGORICAL[self.name]:
                raise ParameterError(f"{where}: {v!r} is not one of {_CATEGORICAL[self.name]}")
            return
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise ParameterError(f"{where}: {v!r} is not a finite number")
        if not lo <= v <= hi:
            raise ParameterError(f"{where}: {v} is outside the allowed range [{lo}, {hi}] ({DIMENSIONS[self.name][2]})")
        if self.name in _INTEGER and int(v) != v:
            raise ParameterError(f"{where}: {v} must be an integer")
        if self.name == "control_rate_hz" and abs(1e4 / v - round(1e4 / v)) > 1e-9:
            raise ParameterError(f"{where}: {v} Hz is not an integer divisor of the 10 kHz physics rate")

    def draw(self, rng):
        lo, hi, _ = DIMENSIONS[self.name]
        if self.dist == "uniform":
            return float(rng.uniform(self.low, self.high))
        return float(min(max(rng.normal(self.mean, self.std), lo), hi))


#: Largest number of random draws of a study.
MAX_SAMPLES = 1_000_000


def _check_design(design: dict) -> None:
    """The [design] table's values, checked as the command line checks --weight,
    --outputs, --gamma (and the factor γ/γ_min)."""
    from flexarm_mj.constants import LINEARIZATIONS, OUTPUTS, SPEED_PROFILES, WEIGHT_NAMES

    for key, allowed in (("linearization", LINEARIZATIONS), ("speed_profile", SPEED_PROFILES)):
        if key in design and design[key] not in allowed:
            raise ParameterError(f"design.{key} must be one of {allowed}, got {design[key]!r}")
    if "weight" in design and design["weight"] not in WEIGHT_NAMES:
        raise ParameterError(f"design.weight must be one of {WEIGHT_NAMES}, got {design['weight']!r}")
    if "outputs" in design and design["outputs"] not in OUTPUTS:
        raise ParameterError(f"design.outputs must be one of {OUTPUTS}, got {design['outputs']!r}")
    for key in ("tip_scale", "joint_scale"):
        if key in design:
            v = design[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 1e-6 <= v <= 1e6:
                raise ParameterError(f"design.{key} must be a number in [1e-06, 1e+06], got {v!r}")
    for key, what in (("gamma", "design.gamma must be a number > 1"), ("factor", "design.factor (γ/γ_min) must be > 1")):
        if key in design:
            v = design[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not v > 1:
                raise ParameterError(f"{what}, got {v!r}")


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
        _check_design(self.design)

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
