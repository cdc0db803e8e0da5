"""The README's benchmark table is generated from a bench.json (report/bench_table.py):
stamped with the machine and the date the file records, and replaced in place between its
markers."""

import json
from pathlib import Path

import pytest

from aerial_manip.report.bench_table import BEGIN, END, bench_table, main, replace_in

REPO = Path(__file__).resolve().parents[1]


def _stats(low, mid):
    return {"min": low, "median": mid}


# The keys of bench.json that the table reads (aerial_manip.bench.run_bench writes them).
BENCH = {
    "date": "2026-12-20",
    "quick": True,
    "repeat": 3,
    "cpu_count": 2,
    "cpu_model": "AMD EPYC 7B13",
    "versions": {"drake": "1.51.1", "python": "3.11.7"},
    "load_average": [0.9, 1.2, 1.1],
    "hover_seconds": 2.0,
    "hover_rtf": _stats(14.2, 14.9),
    "hover_rtf_coupling_full": _stats(6.1, 6.3),
    "mission_rtf": _stats(2.40, 2.48),
    "linearize_states": 30,
    "linearize_ms": _stats(4.4, 4.8),
    "kv_sweep_s": {"points": 20, "serial": _stats(0.05, 0.06)},
    "peak_rss_mb": 301.4,
    "replay": {"replay_overhead": 0.012},
    "reference_rtf": {"main_tail": {"discrete_1ms": _stats(42.0, 43.6), "continuous_rk2_1ms": _stats(29.0, 30.6)}},
    "mission_over_reference": 0.057,
    "hover_over_reference": 0.49,
    "hover_coupling_full_over_reference": 0.21,
}


def test_the_table_is_stamped_with_the_machine_and_date_of_its_bench_json():
    table = bench_table(BENCH)
    first = table.splitlines()[0]
    for text in ("2026-12-20", "AMD EPYC 7B13", "2 cores", "--quick", "drake 1.51.1", "load average 1.2"):
        assert text in first, first
    assert "| mission real-time factor (2 s) | 2.4 | 2.48 | 0.057 | ratio ≥ 0.2 |" in table
    assert "| replay recording overhead | +1.2 % |" in table
    rows = [line for line in table.splitlines() if line.startswith("| ")]
    assert len({line.count("|") for line in rows}) == 1, "every row has the header's columns"


def test_readme_replaces_only_the_marked_block(tmp_path, capsys):
    bench = tmp_path / "bench.json"
    bench.write_text(json.dumps(BENCH))
    readme = tmp_path / "README.md"
    readme.write_text(f"before\n{BEGIN}\nold table\n{END}\nafter\n")
    assert main([str(bench), "--readme", str(readme)]) == 0
    assert capsys.readouterr().out == f"updated the bench table in {readme}\n"
    text = readme.read_text()
    assert text.startswith(f"before\n{BEGIN}\nMeasured by ") and text.endswith(f"\n{END}\nafter\n")
    assert "old table" not in text
    assert replace_in(text, bench_table(BENCH)) == text  # generating again changes nothing
    assert main([str(bench)]) == 0 and capsys.readouterr().out.strip() == bench_table(BENCH)


def test_bad_input_is_one_line(tmp_path, capsys):
    (tmp_path / "not_bench.json").write_text("{}")
    assert main([str(tmp_path / "not_bench.json")]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 1
    (tmp_path / "bench.json").write_text(json.dumps(BENCH))
    (tmp_path / "plain.md").write_text("no markers\n")
    assert main([str(tmp_path / "bench.json"), "--readme", str(tmp_path / "plain.md")]) == 2
    assert "no <!-- bench-table -->" in capsys.readouterr().err


def test_the_repository_readme_holds_a_generated_table():
    text = (REPO / "README.md").read_text(encoding="utf-8")
    block = text[text.index(BEGIN) + len(BEGIN) : text.index(END)]
    assert block.strip().startswith("Measured by `aerial-manip bench"), "regenerate it with bench_table --readme"


@pytest.mark.parametrize("key", ["reference_rtf", "mission_rtf"])
def test_a_bench_json_without_a_figure_is_refused(tmp_path, key, capsys):
    path = tmp_path / "bench.json"
    path.write_text(json.dumps({k: v for k, v in BENCH.items() if k != key}))
    assert main([str(path)]) == 2
    assert key in capsys.readouterr().err
