"""The README's campaign tables are generated from a campaign's summary.json
(report/campaign_table.py): the counts and Wilson intervals of the summary, replaced in
place between named markers; the README's sec. IV block is the committed campaign's."""

import json
from pathlib import Path

import pytest

from aerial_manip.report.campaign_table import campaign_tables, main, markers
from aerial_manip.studies.campaign import FIGURES, PAPER_CHECKS, CampaignConfig, summarize
from aerial_manip.studies.stats import wilson_interval

REPO = Path(__file__).resolve().parents[1]
# The campaigns behind the README's tables (each summary.json with its runs.csv).
DATA = REPO / "notebooks" / "data"


def _row(run: int, variant: str, completed: bool, excursion: float, fig6) -> dict:
    row = dict(
        run=run,
        variant=variant,
        completed=completed,
        pole_extracted=completed,
        error=None,
        divergence=None,
        abort_reason=None if completed else "no_target",
        sim_time_s=30.0,
        wall_time_s=45.0,
        **{name: None for name in FIGURES + PAPER_CHECKS},
    )
    row.update(
        peak_attitude_excursion_deg=excursion,
        max_interaction_force_N=100.0 + run,
        tcp_to_grasp_point_at_close_m=0.01 * (run + 1),
        fig6_ee_compensates_lateral_motion=fig6,
    )
    return row


def _summary() -> dict:
    config = CampaignConfig(runs=4, variants={"D": {}, "D_with_C": {}}).validate()
    rows = [_row(i, "D", i < 3, 1.0 + i, i != 1) for i in range(4)]
    rows += [_row(i, "D_with_C", True, 0.5, None) for i in range(4)]
    return summarize(rows, config, wall_time_s=600.0)


def test_the_tables_carry_the_summarys_counts_and_intervals():
    text = campaign_tables(_summary())
    low, high = wilson_interval(3, 4)
    assert (
        f"| D | ±5 % | ±0 | 4 | 3/4 [{low:.2f}, {high:.2f}] | 2.50 (4.00) | 102 (103) | abort: no_target ×1 |" in text
    )
    assert f"| D_with_C | ±5 % | ±0 | 4 | 4/4 [{wilson_interval(4, 4)[0]:.2f}, 1.00] |" in text
    # Fig. 6 applied to D's four runs and reproduced on three; to none of D_with_C's.
    assert f"| fig6_ee_compensates_lateral_motion | 3/4 [{low:.2f}, {high:.2f}] | – |" in text
    # The tcp at closing, 1–4 cm over D's runs: median 2.5, max 4; no run has an extraction time.
    assert "| D | 2.50 (4.00) | – | – | – | – |" in text
    assert text.startswith(
        "Measured by `aerial-manip campaign`: 8 missions (4 per variant asked, 2 variants, seed 0; "
        "each flown again without the null-space CoG term for Fig. 7)"
    )
    assert "240 s simulated in 10.0 min of wall time" in text.splitlines()[0]


def test_readme_replaces_only_its_named_block(tmp_path, capsys):
    summary = tmp_path / "summary.json"
    summary.write_text(
        json.dumps(
            {
                **_summary(),
                "measured_on": dict(date="2026-12-22", cpu_model="AMD EPYC", cpu_count=2, load_average=[2.0, 3.5, 3.0]),
            }
        )
    )
    begin, end = markers("sec_iv")
    other_begin, other_end = markers("other")
    readme = tmp_path / "README.md"
    readme.write_text(f"a\n{begin}\nold\n{end}\nb\n{other_begin}\nkept\n{other_end}\n")
    assert main([str(summary), "--readme", str(readme), "--name", "sec_iv"]) == 0
    text = readme.read_text()
    assert "old" not in text and f"{other_begin}\nkept\n{other_end}" in text
    assert "on 2026-12-22, AMD EPYC (2 cores), load average 3.5 over the last 5 min at the end" in text
    assert main([str(summary), "--readme", str(tmp_path / "missing.md")]) == 2
    (tmp_path / "bad.json").write_text("{}")
    assert main([str(tmp_path / "bad.json")]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 2


@pytest.mark.parametrize(
    ("name", "folder", "tables"),
    # The README keeps sec. IV's variant table (the reach and paper-check tables are notebook
    # 06's) and every table of the default mission's 100-seed campaign.
    [
        ("sec_iv", "campaign_sec_iv", ("variants",)),
        ("default_100", "campaign_default_100", ("variants", "reach", "checks")),
    ],
)
def test_the_readme_holds_the_committed_campaigns(name, folder, tables):
    begin, end = markers(name)
    text = (REPO / "README.md").read_text(encoding="utf-8")
    block = text[text.index(begin) + len(begin) : text.index(end)].strip()
    summary = json.loads((DATA / folder / "summary.json").read_text(encoding="utf-8"))
    assert block == campaign_tables(summary, tables), (
        f"regenerate it: python -m aerial_manip.report.campaign_table notebooks/data/{folder}/summary.json "
        f"--tables {','.join(tables)} --readme README.md --name {name}"
    )


def test_tables_are_chosen_by_name_and_an_unknown_one_is_refused(tmp_path, capsys):
    summary = _summary()
    variants_only = campaign_tables(summary, ("variants",))
    assert "| variant | model error |" in variants_only and "| check |" not in variants_only
    checks_only = campaign_tables(summary, ("checks",))
    assert "| check | D | D_with_C |" in checks_only and "| variant | model error |" not in checks_only
    assert campaign_tables(summary) == campaign_tables(summary, ("checks", "reach", "variants"))  # TABLES' order
    with pytest.raises(ValueError, match="unknown"):
        campaign_tables(summary, ("variant",))
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(summary))
    assert main([str(path), "--tables", "reach,nope"]) == 2
    assert "--tables" in capsys.readouterr().err
