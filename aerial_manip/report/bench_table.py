"""The README's benchmark table, generated from a ``bench.json`` (``aerial-manip bench``).

``python -m aerial_manip.report.bench_table results/bench/bench.json`` prints the table
in Markdown, stamped with the machine and the date that ``bench.json`` records;
``--readme README.md`` replaces the table between the ``<!-- bench-table -->`` and
``<!-- /bench-table -->`` markers of that file instead. The table keeps the figures that
travel between machines beside the ones that do not: absolute real-time factors move ~4×
from one machine to another, their ratio to the reference workload (the same plant driven
by Drake's C++ systems only, measured in the same run) much less. Every other figure of
the bench is in ``bench.json`` and in what ``aerial-manip bench`` prints.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

BEGIN, END = "<!-- bench-table -->", "<!-- /bench-table -->"


def _stats(stats: dict, spec: str = ".3g") -> tuple[str, str]:
    return format(stats["min"], spec), format(stats["median"], spec)


def bench_stamp(bench: dict) -> str:
    """Where and when ``bench`` was measured, from what it records."""
    kind = "quick" if bench.get("quick") else "full"
    versions = bench.get("versions", {})
    return (
        f"`aerial-manip bench{' --quick' if bench.get('quick') else ''}` ({kind}, min / median of "
        f"{bench.get('repeat', '?')}) on {bench.get('date', 'an unknown date')}, "
        f"{bench.get('cpu_model') or 'an unknown CPU'} ({bench.get('cpu_count', '?')} cores), "
        f"drake {versions.get('drake', '?')}, Python {versions.get('python', '?')}"
        + (f", load average {bench['load_average'][1]:.1f} over the last 5 min" if bench.get("load_average") else "")
    )


def _mission_horizon(bench: dict) -> str:
    """How much of the mission the quick bench flew (a bench.json from before it recorded
    ``mission_seconds`` flew 2 s), or the whole default mission."""
    return f"{bench.get('mission_seconds', 2.0):g} s" if bench.get("quick") else "whole default mission"


def bench_table(bench: dict) -> str:
    """The Markdown table of ``bench`` (a loaded ``bench.json``), its stamp above it."""
    reference = bench["reference_rtf"]["main_tail"]
    rows = [
        (
            f"hover real-time factor ({bench['hover_seconds']:g} s hold, arm on joint hold)",
            *_stats(bench["hover_rtf"]),
            f"{bench['hover_over_reference']:.3f}",
            "ratio ≥ 2",
        ),
        (
            "hover real-time factor, coupling full (impedance + C)",
            *_stats(bench["hover_rtf_coupling_full"]),
            f"{bench['hover_coupling_full_over_reference']:.3f}",
            "",
        ),
        (
            f"mission real-time factor ({_mission_horizon(bench)})",
            *_stats(bench["mission_rtf"]),
            f"{bench['mission_over_reference']:.3f}",
            "ratio ≥ 0.2",
        ),
        ("reference workload, discrete 1 ms (the mission's reference)", *_stats(reference["discrete_1ms"]), "1", ""),
        (
            "reference workload, continuous RK2 1 ms (the hovers' reference)",
            *_stats(reference["continuous_rk2_1ms"]),
            "1",
            "",
        ),
        (
            f"`Linearize` of the hover loop, ms ({bench['linearize_states']} states)",
            *_stats(bench["linearize_ms"]),
            "",
            "≤ 10",
        ),
        (
            f"k_v eigen-sweep, {bench['kv_sweep_s']['points']} points, serial, s",
            *_stats(bench["kv_sweep_s"]["serial"]),
            "",
            "≤ 5",
        ),
        ("replay recording overhead", f"{100 * bench['replay']['replay_overhead']:+.1f} %", "", "", "≤ 10 %"),
        ("peak RSS, MB", f"{bench['peak_rss_mb']:.0f}", "", "", ""),
    ]
    lines = [
        f"Measured by {bench_stamp(bench)}:",
        "",
        "| figure | min | median | ratio to the reference (medians) | target |",
        "|---|---:|---:|---:|---|",
    ]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def replace_in(text: str, table: str, begin: str = BEGIN, end: str = END) -> str:
    """``text`` with the part between the markers ``begin`` and ``end`` replaced by ``table``."""
    start, stop = text.find(begin), text.find(end)
    if start < 0 or stop < start:
        raise ValueError(f"no {begin} … {end} block to replace")
    return text[: start + len(begin)] + "\n" + table + "\n" + text[stop:]


def print_or_replace(prog: str, block: str, readme: str | None, begin: str, end: str, what: str) -> int:
    """A table command's output: ``block`` printed, or (``readme`` given) written between the
    markers ``begin`` and ``end`` of that file; the exit code (2 with one line on stderr when
    the file cannot be read or written or has no such markers)."""
    if readme is None:
        print(block)
        return 0
    path = Path(readme)
    try:
        path.write_text(replace_in(path.read_text(encoding="utf-8"), block, begin, end), encoding="utf-8")
    except (OSError, ValueError) as error:
        print(f"{prog}: error: --readme {path}: {error}", file=sys.stderr)
        return 2
    print(f"updated {what} in {path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m aerial_manip.report.bench_table BENCH_JSON [--readme FILE]``."""
    parser = argparse.ArgumentParser(
        prog="python -m aerial_manip.report.bench_table", description=__doc__.split("\n")[0]
    )
    parser.add_argument("bench_json", help="a bench.json written by aerial-manip bench")
    parser.add_argument("--readme", help="replace the table between the bench-table markers of this file")
    args = parser.parse_args(argv)
    try:
        bench = json.loads(Path(args.bench_json).read_text(encoding="utf-8"))
        table = bench_table(bench)
    except (OSError, ValueError, KeyError, TypeError) as error:
        print(
            f"{parser.prog}: error: {args.bench_json}: not a bench.json of aerial-manip bench "
            f"({type(error).__name__}: {error})",
            file=sys.stderr,
        )
        return 2
    return print_or_replace(parser.prog, table, args.readme, BEGIN, END, "the bench table")


__all__ = ["BEGIN", "END", "bench_stamp", "bench_table", "main", "print_or_replace", "replace_in"]

if __name__ == "__main__":
    sys.exit(main())
