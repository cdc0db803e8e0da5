"""The navigation consistency study's files: summary.json and nees.png."""

from __future__ import annotations

from pathlib import Path

from aerial_manip.report.plotting import plot_nees
from aerial_manip.report.results import write_json_atomic
from aerial_manip.studies.navigation import NeesStudy


def write_nees_study(study: NeesStudy, out_dir) -> list[Path]:
    """``summary.json`` (NeesStudy.summary, with the average NEES per time) and ``nees.png``
    into ``out_dir`` (created); returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = study.summary()
    summary["time_s"] = study.time.tolist()
    summary["average_nees"] = {name: values.tolist() for name, values in study.average_nees.items()}
    path = out / "summary.json"
    write_json_atomic(path, summary, default=float)
    return [path, plot_nees(study, out / "nees.png")]


def format_nees_table(study: NeesStudy) -> str:
    """One line per block: n, the interval, the time average of ε̄, the fraction inside, the verdict."""
    lines = [
        f"average NEES of {study.config.runs} runs, {study.config.start_s:g}–{study.config.duration_s:g} s "
        f"({study.config.confidence:.0%} two-sided χ² interval)"
    ]
    for name, block in study.summary()["blocks"].items():
        low, high = block["interval"]
        lines.append(
            f"  {name:9s} n={block['dimension']}  [{low:6.3f}, {high:6.3f}]  mean {block['time_average']:8.3f}  "
            f"inside {block['fraction_inside']:5.1%}  above {block['fraction_above']:5.1%}  "
            f"{block['verdict']}"
        )
    rms = study.errors_rms
    lines.append(
        f"  true errors (RMS over runs and times): position {rms['position_m']:.4f} m, velocity "
        f"{rms['velocity_m_s']:.4f} m/s, attitude {rms['attitude_rad']:.5f} rad"
    )
    return "\n".join(lines)
