"""Plants the fixed-rate loop can drive: the analytic assumed-modes arm and MuJoCo."""

from .analytic import AnalyticPlant
from .base import SENSOR_NAMES, Plant, SimulationDiverged

__all__ = ["SENSOR_NAMES", "Plant", "SimulationDiverged", "AnalyticPlant"]
