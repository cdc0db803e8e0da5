"""Monte-Carlo mission campaigns: sampling, identical results on a pool and serially, a
failing run kept as a row, the Wilson interval, bad campaign files."""

import csv
import json

import numpy as np
import pytest
from conftest import DEFAULT_MISSION_GROUP

from aerial_manip.cli import main
from aerial_manip.core.config import ConfigError
from aerial_manip.loops.mission.diagram import make_mission_diagram
from aerial_manip.studies.campaign import (
    DECOUPLING_VARIANTS,
    FIGURES,
    PAPER_CHECKS,
    CampaignConfig,
    UncertaintyConfig,
    apply_model_error,
    load_campaign,
    outcome,
    run_case,
    sample_cases,
    summarize,
)
from aerial_manip.studies.stats import distribution, wilson_interval


def _rows(path):
    with open(path) as handle:
        return [{k: v for k, v in row.items() if k != "wall_time_s"} for row in csv.DictReader(handle)]


def test_campaign_on_two_workers_equals_the_serial_campaign(tmp_path):
    """CI-sized (4 runs of 0.5 s, two per worker, no Fig. 7 ablation): the same seeds give the
    same rows and summary whether the missions run in this process or on a pool of two
    spawned workers."""
    common = [
        "campaign",
        "--runs",
        "4",
        "--duration",
        "0.5",
        "--seed",
        "3",
        "--cog-offset",
        "0.02",
        "--no-fig7-ablation",
    ]
    assert main([*common, "--workers", "2", "--out", str(tmp_path / "pool")]) == 0
    assert main([*common, "--out", str(tmp_path / "serial")]) == 0
    pool, serial = _rows(tmp_path / "pool" / "runs.csv"), _rows(tmp_path / "serial" / "runs.csv")
    assert len(pool) == 4 and pool == serial
    assert [row["run"] for row in pool] == [str(i) for i in range(4)]
    offsets = np.array([[float(row[f"fuselage_cog_offset_{axis}_m"]) for axis in "xyz"] for row in pool])
    assert np.all(np.abs(offsets) <= 0.02) and len({tuple(o) for o in offsets}) == 4
    assert all(row["peak_attitude_excursion_deg"] == "" for row in pool)  # 0.5 s: no grasp yet
    summaries = [json.loads((tmp_path / name / "summary.json").read_text()) for name in ("pool", "serial")]
    for summary in summaries:
        summary.pop("wall_time_s"), summary.pop("measured_on")
    assert summaries[0] == summaries[1]
    variant = summaries[0]["variants"]["default"]
    # 0.5 s is the flight to the target area: every run ends at the time limit, none fails.
    assert variant["runs"] == 4 and variant["outcomes"] == {"time limit": 4} and variant["successes"] == 0
    assert variant["success_rate_wilson95"] == pytest.approx([0.0, wilson_interval(0, 4)[1]])
    # Nor does any reach the grasp: no paper check applies, each says so with its count.
    assert summaries[0]["fig7_ablation"] is False
    for check in variant["paper_checks"].values():
        assert check == dict(applicable=0, reproduced=0, not_applicable=4, fraction=None, wilson95=[None, None])
    assert (tmp_path / "pool" / "campaign.png").stat().st_size > 10_000


def test_cases_share_the_sampled_values_across_variants():
    config = CampaignConfig(
        runs=5, seed=11, variants={"full": {}, "kinematic": {"scenario": {"coupling": "kinematic"}}}
    )
    cases = sample_cases(config.validate())
    assert [(c.index, c.variant) for c in cases] == [(i, v) for i in range(5) for v in ("full", "kinematic")]
    base_breakaway = config.mission.scenario.scene.breakaway_force_N
    for full, kinematic in zip(cases[0::2], cases[1::2]):
        assert full.sampled == kinematic.sampled
        assert full.mission.scenario.coupling == "full" and kinematic.mission.scenario.coupling == "kinematic"
        assert full.mission.sensors.seed == full.sampled["sensor_seed"]
        assert full.mission.scenario.scene.breakaway_force_N == pytest.approx(
            base_breakaway * full.sampled["breakaway_factor"]
        )
        assert 0.8 <= full.sampled["breakaway_factor"] <= 1.2
        assert full.mission.scenario.disturbance.enabled == (full.sampled["gust_peak_N"] > 0)
    # Different runs draw different values; the same seed draws the same ones again.
    assert len({c.sampled["gust_start_s"] for c in cases}) == 5
    assert [c.sampled for c in sample_cases(config)] == [c.sampled for c in cases]


def test_a_failing_run_is_a_row_with_its_reason():
    config = CampaignConfig(runs=1).validate()
    (case,) = sample_cases(config)
    case.mission.scenario.airframe.fixed_to_world = True  # the diagram refuses a welded helicopter
    row = run_case(case)
    assert row["completed"] is False and row["error"].startswith("ConfigError")
    assert outcome(row).startswith("error: ConfigError") and "fixed_to_world" in row["error"]
    summary = summarize([row], config, wall_time_s=1.0)["variants"]["default"]
    assert summary["runs"] == 1 and summary["successes"] == 0 and list(summary["outcomes"]) == [outcome(row)]
    assert summary["figures"]["max_interaction_force_N"]["count"] == 0


def test_a_run_with_the_fig7_ablation_flies_the_mission_twice_and_keeps_its_row():
    """The ablation is flown after the run (same case, the CoG term off): both flights'
    simulated time count in the row; 0.5 s ends before the grasp, so the checks are null."""
    config = CampaignConfig(runs=1, fig7_ablation=True).validate()
    config.mission.duration_s = 0.5
    (case,) = sample_cases(config)
    assert case.fig7_ablation
    row = run_case(case)
    assert row["error"] is None and row["sim_time_s"] == pytest.approx(1.0, rel=1e-6)
    assert all(row[name] is None for name in PAPER_CHECKS) and row["fig7_reduction"] is None
    assert set(FIGURES) <= set(row)


def test_wilson_interval_and_distribution():
    # n = 10: p = 0.5 → 0.5 ± 1.96·√(0.025 + 0.0096)/1.384 = [0.2366, 0.7634]; 0 of 10 → [0, 0.2775].
    assert wilson_interval(5, 10) == pytest.approx((0.23659, 0.76341), abs=1e-5)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-5)
    assert wilson_interval(10, 10) == pytest.approx((0.72247, 1.0), abs=1e-5)
    assert wilson_interval(0, 0) == (None, None)
    # Exactly 0 and 1 at the ends, never past the proportion (10/10 gave 1 − 1e-16).
    assert all(wilson_interval(n, n)[1] == 1.0 and wilson_interval(0, n)[0] == 0.0 for n in range(1, 200))
    d = distribution([3.0, 1.0, 2.0, None])
    assert d["count"] == 3 and d["median"] == 2.0 and d["min"] == 1.0 and d["max"] == 3.0
    assert distribution([])["count"] == 0


@pytest.mark.parametrize(
    "text, match",
    [
        ("runs: 0", r"runs: must be an integer >= 1"),
        ("repeats: 3", r"repeats: unknown key"),
        ("variants: {bad: {scenario: {coupling: sideways}}}", r"variants\.bad: .*scenario\.coupling"),
        ("uncertainty: {gust_peak_N: [50, 10]}", r"uncertainty\.gust_peak_N: min 50"),
        ("uncertainty: {model_error: 1.5}", r"uncertainty\.model_error: must be below 1"),
        ("uncertainty: {fuselage_cog_offset_m: 0.5}", r"uncertainty\.fuselage_cog_offset_m: must be at most 0\.1"),
        ("variants: {a: {uncertainty: {gust_peak_N: [0, 1]}}}", r"variants\.a\.uncertainty\.gust_peak_N: unknown key"),
        ("variants: {a: {uncertainty: {model_error: -0.1}}}", r"variants\.a\.uncertainty\.model_error: must be"),
        ("mission: {duration_s: -1}", r"mission\.duration_s"),
        ("[1, 2]", r"expected a mapping"),
        ("fig7_ablation: 3", r"fig7_ablation: must be true or false"),
    ],
)
def test_bad_campaign_files_name_the_field(text, match):
    with pytest.raises(ConfigError, match=match):
        load_campaign(data=text)


def test_a_campaign_file_overlays_its_sections_on_the_defaults():
    config = load_campaign(data="runs: 4\nuncertainty: {model_error: 0.0}\nmission: {duration_s: 30}")
    assert config.runs == 4 and config.uncertainty.model_error == 0.0
    # The keys the file leaves out keep their defaults.
    assert config.uncertainty.gust_peak_N == UncertaintyConfig().gust_peak_N
    assert config.mission.duration_s == 30.0


def test_no_file_and_an_empty_file_are_the_defaults():
    for config in (load_campaign(), load_campaign(data=""), load_campaign(data="# nothing\n")):
        assert config == CampaignConfig().validate()


def test_levels_as_variants_fly_the_same_cases_and_reach_the_true_plant():
    """Each variant with its own model-error level and CoG bound: the same sampled cases,
    the offset the same direction scaled by the bound, and written into the true plant."""
    variants = {
        "D@0": {**DECOUPLING_VARIANTS["D"], "uncertainty": {"model_error": 0.0, "fuselage_cog_offset_m": 0.0}},
        "D_tilde@0.1": {
            **DECOUPLING_VARIANTS["D_tilde"],
            "uncertainty": {"model_error": 0.1, "fuselage_cog_offset_m": 0.02},
        },
    }
    config = CampaignConfig(runs=2, seed=4, variants=variants).validate()
    cases = sample_cases(config)
    assert [c.variant for c in cases] == ["D@0", "D_tilde@0.1"] * 2
    for nominal, perturbed in zip(cases[0::2], cases[1::2]):
        shared = {k: v for k, v in nominal.sampled.items() if not k.startswith("fuselage_cog_offset")}
        assert shared == {k: v for k, v in perturbed.sampled.items() if not k.startswith("fuselage_cog_offset")}
        assert nominal.model_error == 0.0 and nominal.fuselage_cog_offset_H_m == [0.0, 0.0, 0.0]
        assert perturbed.model_error == 0.1 and 0 < np.abs(perturbed.fuselage_cog_offset_H_m).max() <= 0.02
        assert perturbed.mission.scenario.helicopter_control.decoupling == "D_tilde"
        assert perturbed.mission.scenario.coupling == "kinematic" and nominal.mission.scenario.coupling == "kinematic"
    summary = summarize([], config, wall_time_s=0.0)["variants"]
    assert summary["D_tilde@0.1"]["uncertainty"] == {"model_error": 0.1, "fuselage_cog_offset_m": 0.02}
    # The true fuselage of the perturbed case: its CoM at the offset (Ho is the nominal CoM), its
    # mass within ±10 %; the controllers' model keeps the nominal fuselage.
    case = cases[1]
    md = make_mission_diagram(case.mission)
    context = md.diagram.CreateDefaultContext()
    apply_model_error(case, md, context)
    plant_context = md.am.plant.GetMyContextFromRoot(context)
    inertia = md.am.fuselage.CalcSpatialInertiaInBodyFrame(plant_context)
    np.testing.assert_allclose(inertia.get_com(), case.fuselage_cog_offset_H_m, rtol=1e-12, atol=1e-15)
    nominal_mass = md.am.fuselage.default_mass()
    assert inertia.get_mass() != nominal_mass and abs(inertia.get_mass() / nominal_mass - 1) <= 0.1
    assert md.helicopter.model.helicopter_mass_kg == pytest.approx(
        md.am.plant.CalcTotalMass(md.am.plant.CreateDefaultContext(), [md.am.airframe]), rel=1e-12
    )


@DEFAULT_MISSION_GROUP
def test_the_peak_attitude_excursion_is_the_true_tilt_during_the_interaction(default_mission_run):
    summary, out = default_mission_run
    log = np.load(out / "log.npz")
    t, attitude = log["time"], log["fuselage_state"][:, :2]
    phases = {p["name"]: (p["t_start"], p["t_end"]) for p in summary["phases"]}
    inside = lambda *names: np.any([(t >= phases[n][0]) & (t <= phases[n][1]) for n in names], axis=0)  # noqa: E731
    reference = attitude[inside("hover_close")].mean(axis=0)
    expected = np.degrees(np.abs(attitude[inside("grasp", "pull")] - reference).max())
    # The pull tilts the fuselage visibly, within a few degrees (the attitude loop holds it).
    assert 0.05 < summary["peak_attitude_excursion_deg"] < 10.0
    assert summary["peak_attitude_excursion_deg"] == pytest.approx(expected, rel=1e-12)
