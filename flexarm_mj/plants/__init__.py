"""Plants the fixed-rate loop can drive: the analytic assumed-modes arm and MuJoCo."""

from flexarm_mj._lazy import lazy_exports

#: public name -> module that defines it
_API = {
    "SENSOR_NAMES": "flexarm_mj.plants.base", "SENSOR_UNITS": "flexarm_mj.plants.base",
    "Plant": "flexarm_mj.plants.base", "SimulationDiverged": "flexarm_mj.plants.base",
    "substeps": "flexarm_mj.plants.base",
    "AnalyticPlant": "flexarm_mj.plants.analytic",
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _API)
