"""What every fixed-rate plant shares: the sensor layout, the divergence error, and the
integer ratio of control period to physics step."""

from __future__ import annotations

from flexarm_mj.errors import ParameterError, SimulationDiverged
from flexarm_mj.protocols import SENSOR_NAMES, SENSOR_UNITS, Plant

__all__ = ["SENSOR_NAMES", "SENSOR_UNITS", "Plant", "SimulationDiverged", "substeps"]


def substeps(control_dt: float, sim_dt: float) -> int:
    """n = control_dt / sim_dt (both s), refusing a non-integer ratio (dm_control's rule)."""
    if not (control_dt > 0 and sim_dt > 0):
        raise ParameterError(f"control_dt and sim_dt must be > 0 s, got {control_dt!r}, {sim_dt!r}")
    n = control_dt / sim_dt
    if abs(n - round(n)) > 1e-9 * n or round(n) < 1:
        raise ParameterError(f"control_dt = {control_dt!r} s must be an integer multiple of the physics "
                             f"step sim_dt = {sim_dt!r} s (ratio {n:.6g})")
    return int(round(n))
