"""railviz: see why a train/track system has a critical speed.

Public API: :func:`simulate`, :func:`load_scenario`; analyses in :mod:`railviz.analysis`.
"""
from .errors import ScenarioError, SimulationError, UserError
from .scenario import Scenario, available_scenarios, available_vehicles, load_scenario
from .simulate import RailvizWarning, Result, simulate
from .analysis.sweep import SweepResult, grid, sweep

__all__ = ["simulate", "Result", "load_scenario", "Scenario", "available_scenarios", "available_vehicles",
           "ScenarioError", "SimulationError", "UserError", "RailvizWarning"]
__all__ += ["sweep", "grid", "SweepResult"]
from .analysis.receptance import ReceptanceResult, receptance
__all__ += ["receptance", "ReceptanceResult"]
__version__ = "0.1.0"
