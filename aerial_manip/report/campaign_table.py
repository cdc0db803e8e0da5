"""A campaign's tables for the README, generated from its ``summary.json`` (``aerial-manip
campaign``).

``python -m aerial_manip.report.campaign_table results/campaign/summary.json`` prints, in
Markdown, the campaign's stamp (runs, wall time, machine and load where the summary records
them), its variant table (success rate with the Wilson 95 % interval, peak attitude
excursion, peak interaction force) and the paper checks' fractions per variant;
``--tables variants`` keeps only the named tables; ``--readme README.md --name NAME``
replaces the part between the ``<!-- campaign-table NAME -->`` and
``<!-- /campaign-table NAME -->`` markers of that file instead, so the README's numbers are
the file's, not typed by hand.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from aerial_manip.report.bench_table import print_or_replace
from aerial_manip.studies.campaign import PAPER_CHECKS, format_variant_table


def markers(name: str) -> tuple[str, str]:
    """The README markers around the campaign ``name``'s tables."""
    return f"<!-- campaign-table {name} -->", f"<!-- /campaign-table {name} -->"


def campaign_stamp(summary: dict) -> str:
    """How the campaign ran, from what its summary records."""
    variants = summary["variants"]
    runs = sum(v["runs"] for v in variants.values())
    text = (
        f"{runs} missions ({summary['runs_per_variant']} per variant asked, "
        f"{len(variants)} variant{'s' if len(variants) != 1 else ''}, "
        f"seed {summary['seed']}{', interrupted' if summary.get('interrupted') else ''}"
        f"{'; each flown again without the null-space CoG term for Fig. 7' if summary.get('fig7_ablation') else ''}), "
        f"{summary['sim_time_s']:.0f} s simulated in {summary['wall_time_s'] / 60:.1f} min of wall time"
    )
    on = summary.get("measured_on")
    if on:
        text += (
            f", on {on.get('date', 'an unknown date')}, {on.get('cpu_model') or 'an unknown CPU'} "
            f"({on.get('cpu_count', '?')} cores), load average {on['load_average'][1]:.1f} over the last 5 min "
            f"at the end"
        )
    return text


def paper_check_table(summary: dict) -> str:
    """Each paper check's fraction reproduced per variant, with its Wilson 95 % interval
    (– where it applied to no run)."""
    names = list(summary["variants"])
    rows = ["| check | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for check in PAPER_CHECKS:
        cells = []
        for name in names:
            c = summary["variants"][name]["paper_checks"][check]
            low, high = c["wilson95"]
            cells.append("–" if not c["applicable"] else f"{c['reproduced']}/{c['applicable']} [{low:.2f}, {high:.2f}]")
        rows.append(f"| {check} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


# The reach and flight figures of the second table: (summary key, column, unit factor, format).
REACH_COLUMNS = (
    ("tcp_to_grasp_point_at_close_m", "tcp to the true grasp point at closing, cm", 100.0, ".2f"),
    ("tcp_belief_error_at_close_m", "tcp belief error at closing, cm", 100.0, ".2f"),
    ("tcp_servo_error_rms_m", "tcp servo error rms, cm", 100.0, ".2f"),
    ("helicopter_position_deviation_rms_m", "helicopter position deviation rms, cm", 100.0, ".1f"),
    ("time_to_extraction_s", "time to extraction, s", 1.0, ".1f"),
)


def reach_table(summary: dict) -> str:
    """Per variant, the median (max) over its runs of the reach and flight figures
    (``REACH_COLUMNS``; – where no run has the figure)."""
    rows = [
        "| variant | " + " | ".join(title for _, title, _, _ in REACH_COLUMNS) + " |",
        "|---|" + "---:|" * len(REACH_COLUMNS),
    ]
    for name, variant in summary["variants"].items():
        cells = []
        for key, _, factor, spec in REACH_COLUMNS:
            d = variant["figures"][key]
            cells.append(
                "–" if not d["count"] else f"{format(factor * d['median'], spec)} ({format(factor * d['max'], spec)})"
            )
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


# The tables ``campaign_tables`` can give, in their order: name -> (heading, maker).
TABLES = {
    "variants": ("", format_variant_table),
    "reach": ("Reach and flight, median (max) over the runs:", reach_table),
    "checks": ("The paper's checks (reproduced / applicable):", paper_check_table),
}


def table_names(names) -> tuple[str, ...]:
    """``names`` (a sequence, or one comma-separated string) checked against ``TABLES``;
    ValueError on an unknown name or none."""
    chosen = tuple(n.strip() for n in (names.split(",") if isinstance(names, str) else names) if n.strip())
    unknown = sorted(set(chosen) - set(TABLES))
    if unknown or not chosen:
        raise ValueError(f"tables: unknown {unknown or 'none given'}; known: {', '.join(TABLES)}")
    return chosen


def campaign_tables(summary: dict, tables: tuple[str, ...] = tuple(TABLES)) -> str:
    """The stamp, then the ``tables`` of ``summary`` (names of ``TABLES``: the variant table,
    the reach table, the paper-check table; all by default), each under its heading."""
    tables = table_names(tables)
    parts = [f"Measured by `aerial-manip campaign`: {campaign_stamp(summary)}."]
    for name in (name for name in TABLES if name in tables):
        heading, make = TABLES[name]
        parts += ["", heading, ""] if heading else [""]
        parts.append(make(summary))
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    """``python -m aerial_manip.report.campaign_table SUMMARY_JSON [--readme FILE --name NAME]``."""
    parser = argparse.ArgumentParser(
        prog="python -m aerial_manip.report.campaign_table", description=__doc__.split("\n")[0]
    )
    parser.add_argument("summary_json", help="a summary.json written by aerial-manip campaign")
    parser.add_argument("--readme", help="replace the tables between this file's campaign-table NAME markers")
    parser.add_argument("--name", default="main", help="the markers' name (default: main)")
    parser.add_argument(
        "--tables",
        default=",".join(TABLES),
        help=f"comma-separated, of {', '.join(TABLES)} (default: all)",
    )
    args = parser.parse_args(argv)
    try:
        chosen = table_names(args.tables)
    except ValueError as error:
        print(f"{parser.prog}: error: --tables: {args.tables!r}: {error}", file=sys.stderr)
        return 2
    try:
        tables = campaign_tables(json.loads(Path(args.summary_json).read_text(encoding="utf-8")), chosen)
    except (OSError, ValueError, KeyError, TypeError) as error:
        print(
            f"{parser.prog}: error: {args.summary_json}: not a summary.json of aerial-manip campaign "
            f"({type(error).__name__}: {error})",
            file=sys.stderr,
        )
        return 2
    return print_or_replace(parser.prog, tables, args.readme, *markers(args.name), f"the campaign tables {args.name!r}")


if __name__ == "__main__":
    sys.exit(main())


__all__ = [
    "REACH_COLUMNS",
    "TABLES",
    "campaign_stamp",
    "campaign_tables",
    "main",
    "markers",
    "paper_check_table",
    "reach_table",
    "table_names",
]
