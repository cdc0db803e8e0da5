"""The files of a hover study: its summary, figures and diagram."""

from __future__ import annotations

from pathlib import Path

from aerial_manip.report.export import to_svg
from aerial_manip.report.plotting import plot_eigenvalues, plot_hover
from aerial_manip.report.results import write_json_atomic, write_text_atomic
from aerial_manip.studies.hover_study import HoverStudy


def write_hover_study(study: HoverStudy, out) -> None:
    """Writes ``summary.json``, ``position.png``, ``attitude.png``, ``angular_rates.png``,
    ``eigenvalues.png`` (when the trim has eigenvalues) and ``diagram.svg`` to the folder ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = study.summary
    title = f"{summary['airframe']}, {summary['decoupling']}" + (" + C" if summary["compensator"] else "")
    plot_hover(study.run, study.target, out, title)
    if summary["eigenvalues"]:
        plot_eigenvalues(
            [complex(*e) for e in summary["eigenvalues"]], out / "eigenvalues.png", f"hover eigenvalues ({title})"
        )
    write_text_atomic(out / "diagram.svg", to_svg(study.hover.diagram, max_depth=1))
    write_json_atomic(out / "summary.json", summary)
