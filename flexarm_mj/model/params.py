"""Arm parameters: the one place numbers enter.

All quantities are SI (m, kg, N m², kg/m, kg m², rad/s). Angles are radians
inside the package; degrees appear only at the edges (CLI, plots).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, fields, replace

from flexarm_mj.constants import DAMPING_MODELS, MAX_MODES, MODE_BASES, MODE_BASIS_MIN_MODES
from flexarm_mj.errors import ParameterError, in_range, range_text

__all__ = ["LinkParams", "ArmParams", "seed_params", "MAX_MODES", "ARM_FIELDS", "LINK_FIELDS", "param_names",
           "field_info", "load_params_file", "check_feedforward_basis"]

def _field(default, unit: str, meaning: str, low: float = 0.0, high: float = math.inf, *, low_open: bool = False,
           high_open: bool = False):
    """A numeric parameter field: its default, unit, meaning and allowed range, in one place
    (the validation and the studies' dimensions both read them: :func:`field_info`)."""
    return field(default=default, metadata={"unit": unit, "meaning": meaning, "low": low, "high": high,
                                            "low_open": low_open, "high_open": high_open})


@functools.cache
def _numeric_fields(cls) -> tuple:
    """(name, metadata, (low, high, low_open, high_open)) of each numeric field of a
    parameter class, read once per class."""
    return tuple((f.name, f.metadata, _bounds(f.metadata)) for f in fields(cls) if "low" in f.metadata)


def _bounds(meta: dict) -> tuple:
    return meta["low"], meta["high"], meta["low_open"], meta["high_open"]


def _check_numbers(obj) -> None:
    """Refuse any numeric field of ``obj`` outside its declared range (ParameterError naming it)."""
    for name, meta, bounds in _numeric_fields(type(obj)):
        value = getattr(obj, name)
        if not in_range(value, *bounds):
            raise ParameterError(f"{type(obj).__name__}.{name} must be a finite number in "
                                 f"{range_text(*bounds)} ({meta['unit']}), got {value!r}")


@dataclass(frozen=True)
class LinkParams:
    """One uniform Euler–Bernoulli link.

    Attributes:
        length: l, m.
        EI: bending stiffness, N m².
        rho: mass per unit length ρ, kg/m.
        area: cross-section area, m² (informational; ρ already carries the mass).
    """

    length: float = _field(1.0, "m", "length", low_open=True)
    EI: float = _field(1.4, "N m²", "bending stiffness", low_open=True)
    rho: float = _field(0.15, "kg/m", "mass per length", low_open=True)
    area: float = _field(6e-5, "m²", "cross-section area", low_open=True)

    def __post_init__(self) -> None:
        _check_numbers(self)

    @property
    def mass(self) -> float:
        """Link mass ρ l, kg."""
        return self.rho * self.length


@dataclass(frozen=True)
class ArmParams:
    """The planar two-link flexible arm (horizontal plane, no gravity).

    Lumped bodies (all default to the choices of :func:`seed_params`, see README):

    Attributes:
        link1, link2: the two beams.
        hub1_inertia: J_h1, rotor + hub inertia at joint 1, rotating with θ1, kg m².
        elbow_mass: m_e, elbow motor mass carried at link 1's tip (before the elbow
            hinge), kg.
        elbow_inertia: J_e, elbow motor stator inertia at link 1's tip, rotating with
            link 1's tip frame (θ1 + α1), kg m².
        hub2_inertia: J_h2, elbow rotor + hub clamping link 2, rotating with link 2's
            root frame (θ1 + α1 + θ2), kg m².
        payload_mass: m_p at link 2's tip, kg.
        payload_inertia: J_p at link 2's tip, rotating with link 2's tip frame, kg m².
        damping_ratio: ζ, dimensionless, in [0, 1): the damping of each clamped-free link's
            first mode.
        damping_model: how ζ extends to the other modes (constants.DAMPING_MODELS):
            "modal" (default; the paper's Sec. V assumption): ζ on every clamped-free
            coordinate, d_i = 2 ζ ω_i ρ l; "stiffness" (Kelvin-Voigt): D = β K with
            β = 2 ζ / ω_1, so clamped-free mode i gets ζ ω_i / ω_1. The MuJoCo plant's
            hinge damping β k is the discretised Kelvin-Voigt law whatever this says (a
            diagonal hinge damping cannot make every mode's ζ equal), so "stiffness" is the
            model that gives the analytic and the MuJoCo plants the same modal damping.
        n_modes: assumed shapes per link, 1..MAX_MODES.
        mode_basis: what they are (constants.MODE_BASES): "clamped-free" (default; the
            first n_modes clamped-free modes) or "static-correction" (the first
            n_modes − 1 and the static correction for a tip moment, which gives each link
            the beam's tip-moment compliance l/EI; n_modes >= 2; :mod:`~flexarm_mj.model.beam`).
    """

    link1: LinkParams = field(default_factory=LinkParams)
    link2: LinkParams = field(default_factory=LinkParams)
    hub1_inertia: float = _field(0.3, "kg m²", "hub 1 inertia")
    elbow_mass: float = _field(0.3, "kg", "elbow motor mass")
    elbow_inertia: float = _field(0.0, "kg m²", "elbow stator inertia")
    hub2_inertia: float = _field(0.05, "kg m²", "elbow rotor and hub inertia")
    payload_mass: float = _field(0.1, "kg", "payload mass at link 2's tip")
    payload_inertia: float = _field(0.0, "kg m²", "payload inertia")
    damping_ratio: float = _field(0.02, "", "damping ratio of each link's first mode", high=1.0, high_open=True)
    n_modes: int = 1
    damping_model: str = "modal"
    mode_basis: str = "clamped-free"

    def __post_init__(self) -> None:
        for name in ("link1", "link2"):
            if not isinstance(getattr(self, name), LinkParams):
                raise ParameterError(f"ArmParams.{name} must be a LinkParams, got {getattr(self, name)!r}")
        _check_numbers(self)
        if self.damping_model not in DAMPING_MODELS:
            raise ParameterError(f"ArmParams.damping_model must be one of {DAMPING_MODELS}, got {self.damping_model!r}")
        n = self.n_modes
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_MODES:
            raise ParameterError(f"ArmParams.n_modes must be an integer in 1..{MAX_MODES}, got {n!r}")
        if self.mode_basis not in MODE_BASES:
            raise ParameterError(f"ArmParams.mode_basis must be one of {MODE_BASES}, got {self.mode_basis!r}")
        if n < MODE_BASIS_MIN_MODES[self.mode_basis]:
            raise ParameterError(f"ArmParams.mode_basis 'static-correction' needs n_modes in 2..{MAX_MODES} "
                                 f"(n_modes − 1 clamped-free modes and the correction), got n_modes = {n}")

    @property
    def links(self) -> tuple[LinkParams, LinkParams]:
        return (self.link1, self.link2)

    def with_(self, **changes) -> "ArmParams":
        """A copy with some fields replaced (validated again)."""
        return replace(self, **changes)

    def with_n_modes(self, n: int) -> "ArmParams":
        """A copy with n modes per link in this basis, except that a single shape per link is
        the first clamped-free mode whatever the basis (the static correction replaces a
        mode beside another one)."""
        return replace(self, n_modes=n,
                       mode_basis=self.mode_basis if n >= MODE_BASIS_MIN_MODES[self.mode_basis] else "clamped-free")

    def to_dict(self) -> dict:
        """Every field, links as nested dicts (JSON-serialisable; :meth:`from_dict` reads it)."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if (f.name, v) in (("damping_model", "modal"), ("mode_basis", "clamped-free")):
                continue  # defaults are left out: records made before the option keep their keys
            out[f.name] = {g.name: getattr(v, g.name) for g in fields(v)} if isinstance(v, LinkParams) else v
        return out

    def with_overrides(self, overrides: dict) -> "ArmParams":
        """A copy with fields replaced by name: ``{"payload_mass": 0.5, "link1.EI": 2.0}``
        (a link field as ``link1.NAME`` / ``link2.NAME``, or a nested ``{"link1": {...}}``).
        Every value is validated; an unknown name is a ParameterError listing the names."""
        flat: dict = {}
        for key, value in overrides.items():
            if key in ("link1", "link2") and isinstance(value, dict):
                flat.update({f"{key}.{k}": v for k, v in value.items()})
            else:
                flat[key] = value
        links = {"link1": {}, "link2": {}}
        top = {}
        for key, value in flat.items():
            head, _, sub = key.partition(".")
            if head in links and sub:
                if sub not in LINK_FIELDS:
                    raise ParameterError(f"unknown arm parameter {key!r}; allowed: {', '.join(param_names())}")
                links[head][sub] = value
            elif key in ARM_FIELDS:
                top[key] = value
            else:
                raise ParameterError(f"unknown arm parameter {key!r}; allowed: {', '.join(param_names())}")
        for name, ch in links.items():
            if ch:
                top[name] = replace(getattr(self, name), **ch)
        return replace(self, **top)

    @classmethod
    def from_dict(cls, data: dict) -> "ArmParams":
        """ArmParams from :meth:`to_dict`'s form (every field optional; unknown ones refused)."""
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ParameterError(f"unknown ArmParams field(s) {sorted(unknown)}; allowed: {sorted(known)}")
        kwargs = dict(data)
        for name in ("link1", "link2"):
            if name in kwargs and isinstance(kwargs[name], dict):
                kwargs[name] = LinkParams(**kwargs[name])
        return cls(**kwargs)


#: Scalar fields of ArmParams settable by name (the links are set as link1.NAME, link2.NAME).
ARM_FIELDS = tuple(f.name for f in fields(ArmParams) if f.name not in ("link1", "link2"))
#: Fields of each LinkParams.
LINK_FIELDS = tuple(f.name for f in fields(LinkParams))


def param_names() -> tuple[str, ...]:
    """Every name :meth:`ArmParams.with_overrides` accepts."""
    return ARM_FIELDS + tuple(f"link{i}.{f}" for i in (1, 2) for f in LINK_FIELDS)


def field_info(name: str) -> dict | None:
    """Unit, meaning and allowed range ({"unit", "meaning", "low", "high", "low_open",
    "high_open"}) of a numeric arm parameter by its :func:`param_names` name
    (``"payload_mass"``, ``"link1.EI"``); None for a name that is not numeric."""
    head, _, sub = name.partition(".")
    cls, key = (LinkParams, sub) if head in ("link1", "link2") and sub else (ArmParams, name)
    f = next((f for f in fields(cls) if f.name == key), None)
    if f is None or "low" not in f.metadata:
        return None
    meaning = f.metadata["meaning"] if cls is ArmParams else f"link {head[-1]} {f.metadata['meaning']}"
    return {**f.metadata, "meaning": meaning}


def check_feedforward_basis(prefix: str, basis, modes: int | None, design: ArmParams | None = None) -> None:
    """Refuse a flexible inverse's shape basis that is unknown, or a model of fewer than 2
    modes per link with the "static-correction" basis: ``basis`` and ``modes``, each the
    design model's (``design``, default seed_params()) when None."""
    if basis is not None and basis not in MODE_BASES:
        raise ParameterError(f"{prefix}feedforward_basis must be one of {MODE_BASES} or None, got {basis!r}")
    design = design or seed_params()
    n = design.n_modes if modes is None else modes
    if n < MODE_BASIS_MIN_MODES[design.mode_basis if basis is None else basis]:
        whose = " (the design model's)" if basis is None else ""
        raise ParameterError(f"{prefix}feedforward_basis 'static-correction'{whose} needs feedforward_modes in "
                             f"2..{MAX_MODES} (n − 1 clamped-free modes and the correction), got {n} mode(s) per link")


def load_params_file(path, base: ArmParams | None = None) -> ArmParams:
    """ArmParams from a TOML file of overrides on ``base`` (default seed_params()):
    top-level names as in :func:`param_names`, links as ``[link1]`` tables or dotted
    keys. Errors name the file and the field."""
    from pathlib import Path

    from flexarm_mj.storage.files import read_toml

    p = Path(path)
    data = read_toml(p, "parameter file")
    try:
        return (base or seed_params()).with_overrides(data)
    except ParameterError as exc:
        raise ParameterError(f"{p.name}: {exc}") from None


@functools.lru_cache(maxsize=8)
def _seed(n_modes: int) -> ArmParams:
    return ArmParams(n_modes=n_modes)


def seed_params(n_modes: int = 1, **changes) -> ArmParams:
    """The seed paper's arm (Sec. VII) plus this project's documented choices.

    Given by the paper: l = 1 m, A = 6e-5 m², EI = 1.4 N m², ρ = 0.15 kg/m for both links.
    Chosen here (the paper is silent; see the README's parameter table): the hub,
    elbow-motor and payload values and ζ of :class:`ArmParams`'s defaults, calibrated so
    that the open-loop crossover from u1 to the tip sits near 1 rad/s (the paper's Fig. 2a).
    """
    return _seed(n_modes).with_(**changes) if changes else _seed(n_modes)
