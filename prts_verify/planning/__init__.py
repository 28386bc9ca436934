"""Algorithm 1 (the online planner) and its mission log."""

from prts_verify.planning.algorithm1 import MissionResult, run_mission
from prts_verify.planning.config import PlannerConfig
from prts_verify.planning.log import MissionLog, load_log
from prts_verify.planning.prepare import PreparedMission, prepare_mission

__all__ = ["MissionLog", "MissionResult", "PlannerConfig", "PreparedMission", "load_log", "prepare_mission", "run_mission"]
