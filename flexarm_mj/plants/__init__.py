"""Plants the fixed-rate loop can drive: the analytic assumed-modes arm and MuJoCo."""

from .base import SENSOR_NAMES, Plant, SimulationDiverged
from .analytic import AnalyticPlant

__all__ = ["SENSOR_NAMES", "Plant", "SimulationDiverged", "AnalyticPlant"]
