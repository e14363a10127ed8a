"""Plants the fixed-rate loop can drive: the analytic assumed-modes arm and MuJoCo."""

from flexarm_mj._lazy import lazy_exports

#: module -> the public names it defines
_API = {
    "flexarm_mj.plants.base": ("SENSOR_NAMES", "SENSOR_UNITS", "Plant", "SimulationDiverged", "substeps"),
    "flexarm_mj.plants.analytic": ("AnalyticPlant",),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
