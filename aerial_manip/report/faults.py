"""The fault catalogue's runs and outcome table: each case's mission folder, ``outcomes.json``
and ``outcomes.md``."""

from __future__ import annotations

import json
import time
from pathlib import Path

from aerial_manip.report.mission import run_mission
from aerial_manip.report.results import write_text_atomic
from aerial_manip.studies.fault_catalogue import CATALOGUE_DIR, expected_outcomes, fault_outcome, load_case


def run_fault_case(name: str, out, *, ci: bool = False, folder: Path = CATALOGUE_DIR) -> dict:
    """Runs one case into ``out`` (summary.json, log.npz, figures; no replay); its outcome."""
    summary = run_mission(load_case(name, ci=ci, folder=folder), out, replay=False)
    return fault_outcome(name, summary, expected_outcomes(folder)[name])


def run_fault_cases(names, out, *, ci: bool = False, progress=None) -> list[dict]:
    """Runs the cases ``names`` into ``out/<case>/`` (``ci``: each for its ``ci_duration_s``,
    as the test does), writes ``out/outcomes.json`` and ``out/outcomes.md``; the outcomes.
    ``progress(outcome)`` is called after each case."""
    out = Path(out)
    outcomes = []
    for name in names:
        start = time.perf_counter()
        outcomes.append(run_fault_case(name, out / name, ci=ci))
        outcomes[-1]["wall_time_s"] = time.perf_counter() - start
        if progress is not None:
            progress(outcomes[-1])
    write_text_atomic(out / "outcomes.json", json.dumps(outcomes, indent=2))
    write_text_atomic(out / "outcomes.md", outcome_table(outcomes))
    return outcomes


def _fault_text(faults) -> str:
    parts = []
    for f in faults:
        end = "end" if f["end_s"] is None else f"{f['end_s']:g} s"
        size = (
            ""
            if not f["magnitude_meaning"]
            else (f", ×{f['magnitude']:g}" if f["unit"] == "1" else f", {f['magnitude']:g} {f['unit']}")
        )
        parts.append(f"{f['target']} {f['kind']} {f['start_s']:g} s–{end}{size}")
    return "; ".join(parts)


def outcome_table(outcomes: list[dict]) -> str:
    """The outcomes as a Markdown table (``outcomes.md``)."""
    lines = [
        "| case | fault | expected | responses | abort reason | max dist. to target [m] | safe | as expected |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for o in outcomes:
        lines.append(
            f"| {o['case']} | {_fault_text(o['faults'])} | {', '.join(o['expected_responses']) or 'none'} | "
            f"{', '.join(o['responses']) or 'none'} | {o['abort_reason'] or '–'} | "
            f"{o['max_distance_to_target_m']:.2f} | {'yes' if o['safe'] else 'NO'} | "
            f"{'yes' if o['as_expected'] else 'NO'} |"
        )
    return "\n".join(lines) + "\n"
