"""The fault catalogue (``aerial_manip/studies/fault_cases/``): one mission file per fault
case and ``expected.yaml`` with each case's expected supervisor responses; running a
case and judging its outcome. ``aerial-manip faults`` runs the cases (``report.faults``).
"""

from __future__ import annotations

from pathlib import Path

import yaml

from aerial_manip.core.config import load_scenario
from aerial_manip.loops.mission.scenario import MissionScenario

CATALOGUE_DIR = Path(__file__).resolve().parent / "fault_cases"


def expected_outcomes(folder: Path = CATALOGUE_DIR) -> dict:
    """case name -> {responses, abort, ci_duration_s} (``expected.yaml``)."""
    return yaml.safe_load((folder / "expected.yaml").read_text())


def case_names(folder: Path = CATALOGUE_DIR) -> list[str]:
    """The names of the catalogue's cases (its YAML files but ``expected.yaml``), sorted."""
    return sorted(p.stem for p in folder.glob("*.yaml") if p.stem != "expected")


def load_case(name: str, *, ci: bool = False, folder: Path = CATALOGUE_DIR) -> MissionScenario:
    """The case's mission (``ci``: shortened to its ``ci_duration_s``)."""
    mission = load_scenario(filename=folder / f"{name}.yaml", schema=MissionScenario)
    if ci:
        mission.duration_s = float(expected_outcomes(folder)[name]["ci_duration_s"])
    return mission


def fault_outcome(name: str, summary: dict, expected: dict) -> dict:
    """What the run did against what the catalogue expects: the responses in order, the
    abort, ``safe``; ``as_expected`` when all agree and the run is safe."""
    responses = [r["response"] for r in summary["fault_responses"]]
    aborted = bool(summary["phases"] and summary["phases"][-1]["name"] == "abort")
    matches = responses == list(expected["responses"]) and aborted == bool(expected["abort"])
    return dict(
        case=name,
        faults=summary["faults"],
        responses=responses,
        expected_responses=expected["responses"],
        aborted=aborted,
        abort_reason=summary["abort_reason"],
        safe=bool(summary["safe"]),
        max_distance_to_target_m=summary["safety"]["max_distance_to_target_m"],
        max_joint_torque_ratio=summary["safety"]["max_joint_torque_ratio"],
        sim_time_s=summary["sim_time_s"],
        as_expected=bool(matches and summary["safe"]),
    )
