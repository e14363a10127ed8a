"""Study specification: what to compare, on which plant, under which mismatches.

TOML schema (every key but ``name`` optional; see scripts/studies/*.toml):

    name = "payload_stiffness"          # the study's name (required)
    plants = ["model12"]                # evaluation plants: model8, model12, mujoco, yours
    controllers = ["scheduled", "naive", "lti-65"]   # any registered name, yours too
    feedforwards = ["rigid", "flexible"] # feed-forwards each controller runs with (default rigid);
                                        # "flexible+adapt": the flexible inverse with the payload,
                                        # EI and hub inertias identified first (RunSpec.adapt)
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
    speed_profile = "smooth"            # smooth | truncated | gevrey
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

from flexarm_mj.errors import ParameterError, require_int, require_names
from flexarm_mj.registry import load_plugins, parse_controller, parse_plant
from flexarm_mj.studies.parameters import study_parameter

__all__ = ["Dimension", "StudySpec", "load_spec"]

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
        elif par.integer or par.choices is not None:
            raise ParameterError(f"{where}: {self.name} takes a grid, not a distribution")
        else:
            self._check_distribution(par, where)

    def _check_distribution(self, par, where: str) -> None:
        needs = {"uniform": ("low", "high"), "normal": ("mean", "std")}
        if self.dist not in needs:
            raise ParameterError(f"{where}.dist must be 'uniform' or 'normal', got {self.dist!r}")
        if any(getattr(self, k) is None for k in needs[self.dist]):
            raise ParameterError(f"{where}: {self.dist} needs {' and '.join(repr(k) for k in needs[self.dist])}")
        for k in ("low", "high") if self.dist == "uniform" else ("mean",):
            par.check(getattr(self, k), f"{where}.{k}")
        if self.dist == "uniform" and not self.low <= self.high:
            raise ParameterError(f"{where}: negative range, low = {self.low} > high = {self.high}")
        std = self.std
        if self.dist == "normal" and (isinstance(std, bool) or not isinstance(std, (int, float))
                                      or not (math.isfinite(std) and std >= 0)):
            raise ParameterError(f"{where}.std must be a finite number >= 0, got {std!r}")

    @classmethod
    def from_table(cls, name: str, d) -> "Dimension":
        """A Dimension from its TOML table (``grid``, or ``dist`` with its fields)."""
        if not isinstance(d, dict):
            raise ParameterError(f"dimensions.{name} must be a table with 'grid' or 'dist'")
        extra = set(d) - {"grid", "dist", "low", "high", "mean", "std"}
        if extra:
            raise ParameterError(f"dimensions.{name}: unknown field(s) {sorted(extra)}")
        if "grid" in d and not isinstance(d["grid"], list):
            raise ParameterError(f"dimensions.{name}.grid must be a list of values, got {d['grid']!r}")
        return cls(name=name, grid=tuple(d["grid"]) if "grid" in d else None,
                   **{k: d[k] for k in ("dist", "low", "high", "mean", "std") if k in d})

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
#: The fields of a study's [design] table.
DESIGN_FIELDS = frozenset({"weight", "outputs", "gamma", "factor", "linearization", "speed_profile", "tip_scale",
                           "joint_scale"})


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
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError("name: required, a non-empty string")
        self._check_feedforward()
        self._check_names()
        require_int("samples", self.samples, 0, MAX_SAMPLES)
        require_int("seed", self.seed, 0)
        if bool(self.samples) != any(d.dist for d in self.dimensions):
            raise ParameterError("samples > 0 needs at least one dimension with a 'dist'" if self.samples
                                 else "a dimension with 'dist' needs samples > 0")
        self._check_design_table()
        fields_changed = [d.parameter.field for d in self.dimensions]
        twice = sorted({f for f in fields_changed if fields_changed.count(f) > 1})
        if twice:  # they would compound, or the later one would undo the earlier
            raise ParameterError(f"dimensions: more than one dimension changes {', '.join(twice)}")

    def _check_feedforward(self) -> None:
        from flexarm_mj.constants import MAX_MODES, STUDY_FEEDFORWARDS
        from flexarm_mj.model.params import check_feedforward_basis

        object.__setattr__(self, "feedforwards", require_names("feedforwards", self.feedforwards, STUDY_FEEDFORWARDS,
                                                                distinct=True, empty=False))
        if self.feedforward_modes is not None:
            require_int("feedforward_modes", self.feedforward_modes, 1, MAX_MODES)
        check_feedforward_basis("", self.feedforward_basis, self.feedforward_modes)

    def _check_names(self) -> None:
        """The plugins, then (once they have registered theirs) every plant and controller
        name, stored in their canonical spelling."""
        object.__setattr__(self, "plugins", require_names("plugins", self.plugins))
        for what in ("plants", "controllers"):
            require_names(what, getattr(self, what), empty=False)
        load_plugins(self.plugins)
        for what, parse in (("plants", parse_plant), ("controllers", parse_controller)):
            try:
                object.__setattr__(self, what, tuple(str(parse(x)) for x in getattr(self, what)))
            except ParameterError as exc:
                raise ParameterError(f"{what}: {exc}") from None

    def _check_design_table(self) -> None:
        """The [design] table: known fields of names and numbers, as the DesignSpec checks them."""
        if not isinstance(self.design, dict):
            raise ParameterError(f"design must be a table (weight, outputs, gamma, factor), got {self.design!r}")
        unknown = set(self.design) - DESIGN_FIELDS
        if unknown:
            raise ParameterError(f"design: unknown field(s) {sorted(unknown)}; allowed: {sorted(DESIGN_FIELDS)}")
        bad = [k for k, v in self.design.items() if not isinstance(v, (str, int, float))]
        if bad:
            raise ParameterError(f"design.{bad[0]} must be a name or a number, got {self.design[bad[0]]!r}")
        try:
            self.design_spec()
        except ParameterError as exc:  # the DesignSpec's own checks, named as the [design] table
            raise ParameterError(str(exc).replace("DesignSpec.", "design.", 1).replace("TipLine.", "design.", 1)) \
                from None

    def design_spec(self):
        """The study's DesignSpec: its [design] table on the default move (the paper's γ
        with the seed weight unless γ is given); a ``duration`` dimension changes the move
        of each run."""
        return _design_spec(tuple(sorted(self.design.items())))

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
        dims = tuple(Dimension.from_table(name, d) for name, d in (data.get("dimensions") or {}).items())
        return cls(name=data["name"], plants=tuple(data.get("plants", cls.plants)),
                   controllers=tuple(data.get("controllers", cls.controllers)), dimensions=dims,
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
def _design_spec(items: tuple):
    from flexarm_mj.constants import DEFAULT_DURATION_S
    from flexarm_mj.design import DesignSpec
    from flexarm_mj.model.trajectory import TipLine

    d = dict(items)
    line = TipLine(duration=DEFAULT_DURATION_S, speed_profile=d.pop("speed_profile", "smooth"))
    return DesignSpec.for_weight(d.pop("weight", "robust"), d.pop("gamma", None), line=line, **d)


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
