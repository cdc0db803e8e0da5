"""The grasp-and-pull mission of the paper's sec. V (the sampled simulation loop):
``scenario`` (what a run needs), ``supervisor`` (the phase machine), ``diagram`` (the
simulation diagram with realistic sensors), ``run`` (simulate, summarise, write)."""

from .diagram import MissionDiagram, make_mission_diagram
from .checks import TrueKinematics, paper_checks
from .run import MissionRun, mission_summary, run_mission, simulate_mission
from .scenario import PHASES, MissionConfig, MissionScenario
from .supervisor import MissionSupervisor, SupervisorState

__all__ = ["PHASES", "MissionConfig", "MissionDiagram", "MissionRun", "MissionScenario", "MissionSupervisor",
           "SupervisorState", "TrueKinematics", "paper_checks", "make_mission_diagram", "mission_summary", "run_mission",
           "simulate_mission"]
