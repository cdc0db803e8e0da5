"""The fault catalogue (``aerial_manip/faults_catalogue/``): one mission file per fault
case and ``expected.yaml`` with each case's expected supervisor responses; running a
case, judging its outcome, and the outcome table of the README's "Faults and safety".

``python -m aerial_manip.mission.catalogue --out DIR [--ci] [CASE ...]`` runs the cases
(``--ci``: each for its ``ci_duration_s``, as the test does) into ``DIR/<case>/`` and
writes ``DIR/outcomes.json`` and ``DIR/outcomes.md``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import yaml

from ..config import load_scenario
from .run import run_mission
from .scenario import MissionScenario

CATALOGUE_DIR = Path(__file__).resolve().parents[1] / "faults_catalogue"


def expected_outcomes(folder: Path = CATALOGUE_DIR) -> dict:
    """case name -> {responses, abort, ci_duration_s} (``expected.yaml``)."""
    return yaml.safe_load((folder / "expected.yaml").read_text())


def case_names(folder: Path = CATALOGUE_DIR) -> list[str]:
    return sorted(p.stem for p in folder.glob("*.yaml") if p.stem != "expected")


def load_case(name: str, *, ci: bool = False, folder: Path = CATALOGUE_DIR) -> MissionScenario:
    """The case's mission (``ci``: shortened to its ``ci_duration_s``)."""
    mission = load_scenario(filename=folder / f"{name}.yaml", schema=MissionScenario)
    if ci:
        mission.duration_s = float(expected_outcomes(folder)[name]["ci_duration_s"])
    return mission


def outcome(name: str, summary: dict, expected: dict) -> dict:
    """What the run did against what the catalogue expects: the responses in order, the
    abort, ``safe``; ``as_expected`` when all agree and the run is safe."""
    responses = [r["response"] for r in summary["fault_responses"]]
    aborted = bool(summary["phases"] and summary["phases"][-1]["name"] == "abort")
    matches = responses == list(expected["responses"]) and aborted == bool(expected["abort"])
    return dict(case=name, faults=summary["faults"], responses=responses, expected_responses=expected["responses"],
                aborted=aborted, abort_reason=summary["abort_reason"], safe=bool(summary["safe"]),
                max_distance_to_target_m=summary["safety"]["max_distance_to_target_m"],
                max_joint_torque_ratio=summary["safety"]["max_joint_torque_ratio"],
                sim_time_s=summary["sim_time_s"], as_expected=bool(matches and summary["safe"]))


def run_case(name: str, out, *, ci: bool = False, folder: Path = CATALOGUE_DIR) -> dict:
    """Runs one case into ``out`` (summary.json, log.npz, figures; no replay); its outcome."""
    summary = run_mission(load_case(name, ci=ci, folder=folder), out, replay=False)
    return outcome(name, summary, expected_outcomes(folder)[name])


def _fault_text(faults) -> str:
    parts = []
    for f in faults:
        end = "end" if f["end_s"] is None else f"{f['end_s']:g} s"
        size = "" if not f["magnitude_meaning"] else (
            f", ×{f['magnitude']:g}" if f["unit"] == "1" else f", {f['magnitude']:g} {f['unit']}")
        parts.append(f"{f['target']} {f['kind']} {f['start_s']:g} s–{end}{size}")
    return "; ".join(parts)


def outcome_table(outcomes: list[dict]) -> str:
    """The README's Markdown table of the outcomes."""
    lines = ["| case | fault | expected | responses | abort reason | max dist. to target [m] | safe | as expected |",
             "|---|---|---|---|---|---|---|---|"]
    for o in outcomes:
        lines.append(f"| {o['case']} | {_fault_text(o['faults'])} | {', '.join(o['expected_responses']) or 'none'} | "
                     f"{', '.join(o['responses']) or 'none'} | {o['abort_reason'] or '–'} | "
                     f"{o['max_distance_to_target_m']:.2f} | {'yes' if o['safe'] else 'NO'} | "
                     f"{'yes' if o['as_expected'] else 'NO'} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m aerial_manip.mission.catalogue", description=__doc__)
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--ci", action="store_true", help="each case for its ci_duration_s")
    parser.add_argument("cases", nargs="*", help="case names (default: all)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    names = args.cases or case_names()
    outcomes = []
    for name in names:
        start = time.perf_counter()
        outcomes.append(run_case(name, out / name, ci=args.ci))
        outcomes[-1]["wall_time_s"] = time.perf_counter() - start
        print(f"{name}: {outcomes[-1]['responses']} safe={outcomes[-1]['safe']} "
              f"as_expected={outcomes[-1]['as_expected']} ({outcomes[-1]['wall_time_s']:.0f} s)", flush=True)
    (out / "outcomes.json").write_text(json.dumps(outcomes, indent=2))
    (out / "outcomes.md").write_text(outcome_table(outcomes))
    return 0 if all(o["as_expected"] for o in outcomes) else 1


if __name__ == "__main__":
    raise SystemExit(main())
