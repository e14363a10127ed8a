"""Plants the fixed-rate loop can drive: the analytic assumed-modes arm and MuJoCo."""

from flexarm_mj.plants.analytic import AnalyticPlant
from flexarm_mj.plants.base import SENSOR_NAMES, SENSOR_UNITS, Plant, SimulationDiverged, substeps

__all__ = ["SENSOR_NAMES", "SENSOR_UNITS", "Plant", "SimulationDiverged", "AnalyticPlant", "substeps"]
