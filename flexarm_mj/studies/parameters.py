"""What a study can vary: every parameter by name, with its unit, its allowed range and how
it changes a run (``apply(RunSpec, value) -> RunSpec``).

The arm's numeric fields are parameters under their own names (``payload_mass``,
``link1.EI``, ...; unit, meaning and range come from the fields themselves,
:func:`~flexarm_mj.model.params.field_info`): they perturb the evaluation plant only, never
the design model, and apply to the nominal arm once. Beside them: relative changes of the
links (``EI1_pct``: link 1's EI changed by that many %), the analytic plants' damping model,
and the run's own options (move duration, control rate, MuJoCo segments, measurement delay
and noise, torque limits, the design's output scales).

Adding a parameter touches this file alone: a :func:`parameter` entry with its apply
function (see CONTRIBUTING.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

from flexarm_mj.constants import DAMPING_MODELS, MAX_CHAIN_SEGMENTS, SIM_DT
from flexarm_mj.errors import ParameterError, in_range, range_text
from flexarm_mj.model.params import ArmParams, field_info, param_names

__all__ = ["Parameter", "PARAMETERS", "parameter", "study_parameter", "apply_all"]


@dataclass(frozen=True)
class Parameter:
    """One quantity a study can vary.

    Attributes:
        name: as studies and the command line write it.  meaning, unit: for tables and
            axes.  low, high (with low_open, high_open): the allowed range of a number;
            integer: whole numbers only; choices: the allowed names of a categorical one.
        apply: (RunSpec, value) -> the RunSpec with this parameter at ``value``.
        arm: (ArmParams, value) -> ArmParams, for a parameter of the arm itself (None
            otherwise): a claims study varies the design model's arm with it.
    """

    name: str
    meaning: str
    unit: str
    apply: Callable
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    integer: bool = False
    choices: tuple | None = None
    arm: Callable | None = None
    require: Callable | None = None
    field: str = ""

    def __post_init__(self):
        if not self.field:
            object.__setattr__(self, "field", self.name)

    @property
    def label(self) -> str:
        """``meaning, unit (name)``, for axes and tables."""
        return f"{self.meaning}{', ' + self.unit if self.unit else ''} ({self.name})"

    def check(self, value, where: str) -> None:
        """ParameterError naming ``where`` unless ``value`` is allowed."""
        if self.choices is not None:
            if value not in self.choices:
                raise ParameterError(f"{where}: {value!r} is not one of {self.choices}")
            return
        bounds = (self.low, self.high, self.low_open, self.high_open)
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
            raise ParameterError(f"{where}: {value!r} is not a finite number")
        if not in_range(value, *bounds):
            raise ParameterError(f"{where}: {value} is outside the allowed range {range_text(*bounds)} ({self.meaning}"
                                 f"{', ' + self.unit if self.unit else ''})")
        if self.integer and int(value) != value:
            raise ParameterError(f"{where}: {value} must be an integer")
        why = self.require(value) if self.require else None
        if why:
            raise ParameterError(f"{where}: {why}")


#: Every parameter a study can vary, by name.
PARAMETERS: dict[str, Parameter] = {}


def parameter(name: str, meaning: str, unit: str, apply: Callable | None = None, **kw) -> Parameter:
    """Register a study parameter (a name not yet taken); returns it. A parameter of the arm
    gives ``arm`` (ArmParams, value) -> ArmParams; its ``apply`` then changes the evaluation
    plant's arm with it, the design kept."""
    if name in PARAMETERS:
        raise ParameterError(f"study parameter {name!r} is already defined")
    if apply is None:
        apply = _on_plant(kw["arm"])
    PARAMETERS[name] = Parameter(name, meaning, unit, apply, **kw)
    return PARAMETERS[name]


def study_parameter(name: str, where: str = "dimensions") -> Parameter:
    """The parameter called ``name``; ParameterError listing the names."""
    if name not in PARAMETERS:
        raise ParameterError(f"{where}.{name}: unknown parameter {name!r}; allowed: {sorted(PARAMETERS)}")
    return PARAMETERS[name]


def apply_all(spec, values: dict):
    """``spec`` with every parameter of ``values`` (name -> value) applied, in order; the
    arm's parameters together on the evaluation plant's arm (one RunSpec built for them)."""
    arm = None
    for name, value in values.items():
        par = PARAMETERS[name]
        if par.arm is not None:
            arm = par.arm(spec.evaluation_params if arm is None else arm, value)
        else:
            spec = par.apply(spec, value)
    return spec if arm is None else replace(spec, plant_params=arm)


# ------------------------------------------------------------------- the arm
def _on_plant(arm: Callable) -> Callable:
    """apply() of an arm parameter: the evaluation plant's arm changed, the design kept."""
    def apply(spec, value):
        return replace(spec, plant_params=arm(spec.evaluation_params, value))
    return apply


def _arm_field(name: str) -> Callable:
    # replace() on the field directly, not ArmParams.with_overrides: the name is known valid
    # here, and with_overrides' name handling cost 6-9 % of expanding a 10 000-run study.
    link, _, key = name.rpartition(".")

    def arm(params: ArmParams, value) -> ArmParams:
        if link:
            return replace(params, **{link: replace(getattr(params, link), **{key: value})})
        return replace(params, **{key: value})
    return arm


def _arm_relative(link: int, key: str) -> Callable:
    def arm(params: ArmParams, pct) -> ArmParams:
        base = getattr(params, f"link{link}")
        return replace(params, **{f"link{link}": replace(base, **{key: getattr(base, key) * (1 + pct / 100)})})
    return arm


for _name in param_names():
    _info = field_info(_name)
    if _info is not None:
        parameter(_name, _info["meaning"], _info["unit"], low=_info["low"], high=_info["high"],
                  low_open=_info["low_open"], high_open=_info["high_open"], arm=_arm_field(_name))
for _i in (1, 2):
    for _key, _what in (("EI", "bending stiffness"), ("rho", "mass per length")):
        parameter(f"{_key}{_i}_pct", f"link {_i} {_what} change", "%", low=-100.0, low_open=True,
                  arm=_arm_relative(_i, _key), field=f"link{_i}.{_key}")
parameter("damping_model", "the analytic plants' damping model", "", choices=DAMPING_MODELS,
          arm=_arm_field("damping_model"))


# --------------------------------------------------------------- the run's options
def _duration(spec, value):
    from flexarm_mj.simulation.runs import with_duration

    return with_duration(spec, float(value))


def _control_rate(spec, value):
    return replace(spec, control_dt=1.0 / value)


def _options(**change) -> Callable:
    def apply(spec, value):
        return replace(spec, options=replace(spec.options, **{k: f(spec.options, value) for k, f in change.items()}))
    return apply


def _noise(index: tuple) -> Callable:
    def noise(options, value):
        std = list(options.noise_std or (0.0,) * 6)
        for i in index:
            std[i] = value
        return tuple(std)
    return noise


def _design(key: str) -> Callable:
    def apply(spec, value):
        return replace(spec, design=replace(spec.design, **{key: float(value)}))
    return apply


def _line_coordinate(end: str, axis: int) -> Callable:
    """apply() of one coordinate (m) of the tip line's start or end, in the design's line (the
    run's reference and the design's θ2 range move with it; the arm's workspace is checked
    when the run builds its reference)."""
    def apply(spec, value):
        line = spec.design.line
        point = list(getattr(line, end))
        point[axis] = float(value)
        return replace(spec, design=replace(spec.design, line=replace(line, **{end: tuple(point)})))
    return apply


def _divides_physics(rate) -> str | None:
    if abs(1 / (SIM_DT * rate) - round(1 / (SIM_DT * rate))) > 1e-9:
        return f"{rate} Hz is not an integer divisor of the {1 / SIM_DT:g} Hz physics rate"
    return None


parameter("duration", "move duration", "s", _duration, low=0.0, low_open=True, high=3600.0)
for _end in ("start", "end"):
    for _axis, _name in enumerate("xy"):
        parameter(f"line_{_end}_{_name}", f"the tip line's {_end}, {_name}", "m", _line_coordinate(_end, _axis),
                  low=-100.0, high=100.0)
parameter("control_rate_hz", "control rate", "Hz", _control_rate, low=20.0, high=1e4, require=_divides_physics)
parameter("ilc_trials", "learning trials before the run", "", lambda spec, v: replace(spec, ilc_trials=int(v)), low=0,
          high=100, integer=True)
parameter("feedforward_chain", "hinge-chain segments per link of the flexible inverse (0: none)", "",
          lambda spec, v: replace(spec, feedforward_chain=int(v)) if spec.feedforward == "flexible" else spec, low=0,
          high=MAX_CHAIN_SEGMENTS, integer=True, require=lambda v: "1 segment is no chain" if v == 1 else None)
parameter("segments", "MuJoCo segments per link", "", lambda spec, v: replace(spec, segments=int(v)), low=2, high=100,
          integer=True)
parameter("delay", "measurement delay", "samples", _options(delay=lambda o, v: int(v)), low=0, high=1, integer=True)
parameter("noise_tip_m", "tip measurement noise std", "m", _options(noise_std=_noise((0, 1))), low=0.0, high=1.0)
parameter("noise_joint_rad", "joint angle noise std", "rad", _options(noise_std=_noise((2, 3))), low=0.0, high=1.0)
parameter("torque_limit", "torque limit on both joints", "N m", _options(torque_limit=lambda o, v: v), low=0.0,
          low_open=True, high=1e6)
parameter("tip_scale", "W2 per metre of tip (1: m, 1000: mm)", "", _design("tip_scale"), low=1e-6, high=1e6)
parameter("joint_scale", "W2 per radian of joint angle", "", _design("joint_scale"), low=1e-6, high=1e6)
