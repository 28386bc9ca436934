"""Algorithm 1 (the online planner) and its mission log."""

from prts_verify.planning.algorithm1 import MissionResult, PlannerConfig, run_mission
from prts_verify.planning.log import MissionLog, load_log

__all__ = ["MissionLog", "MissionResult", "PlannerConfig", "load_log", "run_mission"]
