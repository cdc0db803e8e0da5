"""A campaign's files: the per-run table, the summary and the figure."""

from __future__ import annotations

import csv
from pathlib import Path

from aerial_manip.core.machine import measured_on
from aerial_manip.report.plotting import plot_campaign
from aerial_manip.report.results import atomic_path, write_json_atomic
from aerial_manip.studies.campaign import COLUMNS, CampaignResult, outcome


def write_rows(rows: list[dict], path: Path) -> None:
    """The per-run table (CSV, one row per run, COLUMNS)."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({**row, "outcome": outcome(row)})


def write_campaign(result: CampaignResult, out) -> None:
    """Writes runs.csv, summary.json (the summary and ``measured_on``) and campaign.png to
    the folder ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_rows(result.rows, out / "runs.csv")
    # The file's summary says what its wall time was measured on.
    write_json_atomic(out / "summary.json", {**result.summary, "measured_on": measured_on()})
    plot_campaign([row for row in result.rows if not row.get("not_run")], result.summary, out / "campaign.png")
