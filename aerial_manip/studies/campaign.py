"""Monte-Carlo mission campaigns: many grasp-and-pull missions with sampled uncertainties,
on any ``concurrent.futures.Executor`` (serial, a process pool, a Dask cluster), with
identical results for the same seeds wherever they run.

Every run is a pure function of its ``CampaignCase`` (the mission with its sampled values
written in, and the seed of its model error): the sensors' noise streams are indexed by
seed and sample number, the turbulence record by its seed, and the model error draws from
its own generator; nothing depends on the process or on the order the runs finish in.

Each run is one row of ``runs.csv``; a run that fails (an exception) or diverges is a row
with its reason, never a lost campaign. ``summary.json`` holds per variant the success
rate with its Wilson 95 % interval, the distributions of the figures and every abort
reason counted. A campaign stopped from outside (``run_campaign(..., stop=...)``, the
command line's SIGINT/SIGTERM) keeps the rows it has; the others are rows with the outcome
"not run", left out of the statistics, and the summary says ``interrupted``.
"""

import copy
import dataclasses
import functools
import math
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from aerial_manip.core.config import (
    ConfigError,
    check_at_most,
    check_int,
    check_positive,
    check_sequence,
    fail,
    load_scenario,
    parse_yaml,
    read_config_file,
)
from aerial_manip.core.parallel import iterate_ordered
from aerial_manip.loops.mission.diagram import make_mission_diagram
from aerial_manip.loops.mission.run import simulate_mission
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.physics.plant import perturb_inertial_parameters
from aerial_manip.studies.mission_summary import mission_summary
from aerial_manip.studies.paper_checks import fly_cog_ablation, has_cog_term
from aerial_manip.studies.stats import distribution, wilson_interval

# The figures of a run that the summary gives distributions of: how close the tcp came to
# the real pole when the gripper started to close and how wrong its estimate was there
# (the mission summary's headline), the arm's servo error, the force, the time, the station, the
# fuselage's tipping.
FIGURES = (
    "tcp_to_grasp_point_at_close_m",
    "tcp_belief_error_at_close_m",
    "tcp_servo_error_rms_m",
    "max_interaction_force_N",
    "time_to_extraction_s",
    "helicopter_position_deviation_rms_m",
    "peak_attitude_excursion_deg",
)
# The paper's checks (studies.paper_checks), one column each: True, False or None (cannot apply).
PAPER_CHECKS = (
    "fig6_ee_compensates_lateral_motion",
    "fig7_cog_held_in_y",
    "fig8_torques_load_and_vibrate_on_wall",
    "fig9_wrist_moves_most",
    "fig10_rate_correlation_while_arm_moves",
)
# The largest fuselage CoG offset a campaign samples, per axis, m: its weight moment
# (102.7 kg · g · 0.1 m = 101 N m) is a quarter of the main–tail's hub-torque limit (392 N m,
# models/README.md §7.5); a larger error is a mis-loaded helicopter, not a model error.
MAX_FUSELAGE_COG_OFFSET_M = 0.1


# The orientation controllers of paper sec. IV as mission variants (overlays; the hover's
# are ``studies.robustness.VARIANTS``): D and D̃ with the arm's impedance and CoG control
# but no C (coupling kinematic), D + C with both (coupling full, the mission's default).
# D̃ + C would count the arm twice.
DECOUPLING_VARIANTS = {
    "D": {"scenario": {"coupling": "kinematic", "helicopter_control": {"decoupling": "D"}}},
    "D_tilde": {"scenario": {"coupling": "kinematic", "helicopter_control": {"decoupling": "D_tilde"}}},
    "D_with_C": {"scenario": {"coupling": "full", "helicopter_control": {"decoupling": "D"}}},
}


def _check_range(path: str, value, *, low: float = -math.inf) -> None:
    """[min, max]: two finite numbers, min <= max, min >= ``low``."""
    check_sequence(path, value, items="finite numbers [min, max]", length=2)
    if value[0] > value[1]:
        fail(path, f"min {value[0]} exceeds max {value[1]}")
    if value[0] < low:
        fail(path, f"must be >= {low}, got {value[0]}")


@dataclass
class UncertaintyConfig:
    """What a campaign samples per run (uniform within each range). Every run also gets
    its own sensor-noise seed (and turbulence seed)."""

    # (This module has no ``from __future__ import annotations``: Drake's YAML loader needs
    # these fields' types as objects, not strings.)

    # The pole's breakaway force: the mission's value times a factor in 1 ± this.
    breakaway_spread: float = 0.2
    # The lateral gust on the fuselage: peak force, N, its start (mission time, s) and
    # duration, s; a peak range of [0, 0] leaves it off.
    gust_peak_N: list[float] = field(default_factory=lambda: [0.0, 100.0])
    gust_start_s: list[float] = field(default_factory=lambda: [14.0, 22.0])
    gust_duration_s: list[float] = field(default_factory=lambda: [1.0, 3.0])
    # The vision tracker's noise (position and orientation) scaled by a factor in this range.
    vision_noise_scale: list[float] = field(default_factory=lambda: [0.5, 2.0])
    # Model error: every airframe and arm body's mass, CoM and inertia of the true plant
    # scaled by factors in 1 ± this (the controllers keep the nominal model).
    model_error: float = 0.05
    # The true fuselage's CoM moved off its nominal place (H's origin, on the rotor shaft)
    # by an offset uniform in ± this along each axis of H, m; 0: none. At most
    # MAX_FUSELAGE_COG_OFFSET_M. (The CoM factor of ``model_error`` cannot move a CoM that
    # sits at its body's origin, as the fuselage's does.)
    fuselage_cog_offset_m: float = 0.0

    def validate(self, path: str = "uncertainty") -> "UncertaintyConfig":
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range. Returns self."""
        for name in ("breakaway_spread", "model_error"):
            value = getattr(self, name)
            check_positive(f"{path}.{name}", value, allow_zero=True)
            if value >= 1.0:
                fail(f"{path}.{name}", f"must be below 1 (a fraction), got {value}")
        _check_range(f"{path}.gust_peak_N", self.gust_peak_N)
        _check_range(f"{path}.gust_start_s", self.gust_start_s, low=0.0)
        _check_range(f"{path}.gust_duration_s", self.gust_duration_s, low=0.0)
        if self.gust_duration_s[0] <= 0.0:
            fail(f"{path}.gust_duration_s", f"must be > 0, got {self.gust_duration_s[0]}")
        _check_range(f"{path}.vision_noise_scale", self.vision_noise_scale, low=0.0)
        check_at_most(
            f"{path}.fuselage_cog_offset_m",
            self.fuselage_cog_offset_m,
            MAX_FUSELAGE_COG_OFFSET_M,
            allow_zero=True,
            why="m; its weight moment is a quarter of the main-tail's hub-torque limit",
        )
        return self


@dataclass
class CampaignConfig:
    """A campaign: ``runs`` missions per variant, from ``seed``."""

    runs: int = 100
    seed: int = 0
    # The mission every run starts from (a MissionScenario overlay, as a mission file).
    mission: MissionScenario = field(default_factory=MissionScenario)
    # Variant name -> an overlay on ``mission`` (e.g. {scenario: {coupling: kinematic}});
    # every variant flies the same sampled cases (paired comparison).
    variants: dict = field(default_factory=lambda: {"default": {}})
    uncertainty: UncertaintyConfig = field(default_factory=UncertaintyConfig)
    # Fig. 7's ablation: each run is flown a second time with the null-space CoG term off
    # (same seeds, same sampled values, same model error) and the paper check compares the
    # two; this doubles the campaign's cost. False: Fig. 7 is None (no ablation) in every row.
    fig7_ablation: bool = True

    def validate(self) -> "CampaignConfig":
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range. Returns self."""
        check_int("runs", self.runs, low=1)
        check_int("seed", self.seed, low=0)
        self.mission.validate()
        if not isinstance(self.variants, dict) or not self.variants:
            fail("variants", "must map at least one variant name to a mission overlay")
        for name, overlay in self.variants.items():
            if not isinstance(name, str) or not name:
                fail("variants", f"variant names must be non-empty strings, got {name!r}")
            variant_mission(self.mission, name, overlay)  # raises naming variants.NAME
        self.uncertainty.validate()
        for name, overlay in self.variants.items():
            variant_uncertainty(self.uncertainty, name, overlay)
        if not isinstance(self.fig7_ablation, bool):
            fail("fig7_ablation", f"must be true or false, got {self.fig7_ablation!r}")
        return self


# The uncertainties a variant may set for itself (its overlay's ``uncertainty`` key): the
# model-error level is then a property of the variant, so one campaign holds every level
# and every variant and level meets the same sampled cases.
VARIANT_UNCERTAINTY_KEYS = ("model_error", "fuselage_cog_offset_m")


def variant_mission(base: MissionScenario, name: str, overlay) -> MissionScenario:
    """``base`` with the variant's overlay applied and validated (its ``uncertainty`` key,
    see ``variant_uncertainty``, left out)."""
    if overlay is None or overlay == {}:
        return copy.deepcopy(base).validate()
    if not isinstance(overlay, dict):
        fail(f"variants.{name}", f"expected a mission overlay (a mapping), got {overlay!r}")
    overlay = {key: value for key, value in overlay.items() if key != "uncertainty"}
    if not overlay:
        return copy.deepcopy(base).validate()
    try:
        return load_scenario(data=yaml.safe_dump(overlay), defaults=base, schema=MissionScenario)
    except ConfigError as error:
        raise ConfigError(f"variants.{name}: {str(error).removeprefix('<data>: ')}") from None


def variant_uncertainty(uncertainty: UncertaintyConfig, name: str, overlay) -> UncertaintyConfig:
    """The campaign's ``uncertainty`` with the variant's own VARIANT_UNCERTAINTY_KEYS (its
    overlay's ``uncertainty`` mapping, e.g. ``{model_error: 0.1}``) in place, validated."""
    own = (overlay or {}).get("uncertainty") if isinstance(overlay, dict) else None
    result = copy.deepcopy(uncertainty)
    if own is None:
        return result
    path = f"variants.{name}.uncertainty"
    if not isinstance(own, dict):
        fail(path, f"expected a mapping of {', '.join(VARIANT_UNCERTAINTY_KEYS)}, got {own!r}")
    for key, value in own.items():
        if key not in VARIANT_UNCERTAINTY_KEYS:
            fail(f"{path}.{key}", f"unknown key; a variant may set {', '.join(VARIANT_UNCERTAINTY_KEYS)}")
        setattr(result, key, value)
    return result.validate(path)


_TOP_KEYS = {"runs", "seed", "mission", "variants", "uncertainty", "fig7_ablation"}


def load_campaign(*, filename: str | Path | None = None, data: str | None = None) -> CampaignConfig:
    """A campaign file: ``runs``, ``seed``, ``mission`` (a mission overlay), ``variants``
    (name -> overlay), ``uncertainty`` (UncertaintyConfig), ``fig7_ablation``; every key
    optional (neither ``filename`` nor ``data``: the defaults)."""
    source = str(filename) if filename is not None else "<data>"
    text = read_config_file(filename) if filename is not None else (data or "")
    raw = parse_yaml(text, source) or {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: expected a mapping of {sorted(_TOP_KEYS)}, got {type(raw).__name__}")
    unknown = set(raw) - _TOP_KEYS
    if unknown:
        raise ConfigError(f"{source}: {sorted(unknown)[0]}: unknown key; allowed: {', '.join(sorted(_TOP_KEYS))}")
    try:
        mission = (
            load_scenario(data=yaml.safe_dump(raw["mission"]), schema=MissionScenario)
            if raw.get("mission")
            else MissionScenario()
        )
    except ConfigError as error:
        raise ConfigError(f"{source}: mission.{str(error).removeprefix('<data>: ')}") from None
    try:
        uncertainty = (
            load_scenario(
                data=yaml.safe_dump(raw["uncertainty"]), schema=UncertaintyConfig, defaults=UncertaintyConfig()
            )
            if raw.get("uncertainty")
            else UncertaintyConfig()
        )
    except ConfigError as error:
        # UncertaintyConfig.validate names its fields "uncertainty.…" already, the key check does not.
        inner = str(error).removeprefix("<data>: ").removeprefix("uncertainty.")
        raise ConfigError(f"{source}: uncertainty.{inner}") from None
    config = CampaignConfig(
        runs=raw.get("runs", 100),
        seed=raw.get("seed", 0),
        mission=mission,
        variants=raw.get("variants") or {"default": {}},
        uncertainty=uncertainty,
        fig7_ablation=raw.get("fig7_ablation", True),
    )
    try:
        return config.validate()
    except ConfigError as error:
        raise ConfigError(f"{source}: {error}") from None


@dataclass
class CampaignCase:
    """One run: its mission with the sampled values written in, and its model error."""

    index: int
    variant: str
    mission: MissionScenario
    model_error: float
    model_error_seed: int
    sampled: dict
    # The true fuselage's CoM offset from its nominal place, m, in H.
    fuselage_cog_offset_H_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Also fly the mission with the null-space CoG term off (Fig. 7's ablation).
    fig7_ablation: bool = False


def sample_cases(config: CampaignConfig) -> list[CampaignCase]:
    """The campaign's runs: for run i the same sampled values in every variant."""
    u = config.uncertainty
    variants = {name: variant_mission(config.mission, name, overlay) for name, overlay in config.variants.items()}
    uncertainties = {name: variant_uncertainty(u, name, overlay) for name, overlay in config.variants.items()}
    cases = []
    for i in range(config.runs):
        rng = np.random.default_rng([config.seed, i])
        sampled = dict(
            sensor_seed=int(config.seed * 100_003 + i),
            breakaway_factor=float(1.0 + rng.uniform(-u.breakaway_spread, u.breakaway_spread)),
            gust_peak_N=float(rng.uniform(*u.gust_peak_N)),
            gust_start_s=float(rng.uniform(*u.gust_start_s)),
            gust_duration_s=float(rng.uniform(*u.gust_duration_s)),
            vision_noise_scale=float(rng.uniform(*u.vision_noise_scale)),
            model_error_seed=int(rng.integers(2**31)),
        )
        # Drawn after the others (always three), so that the values above stay those of the
        # same seed in a campaign without CoG offsets; scaled per variant (its own bound).
        direction = rng.uniform(-1.0, 1.0, size=3)
        for name, base in variants.items():
            own = uncertainties[name]
            offset = direction * own.fuselage_cog_offset_m
            mine = dict(sampled, **{f"fuselage_cog_offset_{axis}_m": float(v) for axis, v in zip("xyz", offset)})
            mission = copy.deepcopy(base)
            mission.sensors.seed = sampled["sensor_seed"]
            mission.scenario.turbulence.seed = sampled["sensor_seed"]
            scene = mission.scenario.scene
            scene.breakaway_force_N *= sampled["breakaway_factor"]
            scene.sliding_friction_N = min(scene.sliding_friction_N, scene.breakaway_force_N)
            gust = mission.scenario.disturbance
            gust.enabled = sampled["gust_peak_N"] > 0.0
            gust.gust_peak_N, gust.gust_start_s = sampled["gust_peak_N"], sampled["gust_start_s"]
            gust.gust_duration_s = sampled["gust_duration_s"]
            vision = mission.sensors.vision
            vision.position_noise_std_m *= sampled["vision_noise_scale"]
            vision.orientation_noise_std_rad *= sampled["vision_noise_scale"]
            cases.append(
                CampaignCase(
                    index=i,
                    variant=name,
                    mission=mission.validate(),
                    model_error=own.model_error,
                    model_error_seed=sampled["model_error_seed"],
                    sampled=mine,
                    fuselage_cog_offset_H_m=offset.tolist(),
                    fig7_ablation=config.fig7_ablation,
                )
            )
    return cases


def _time_to_extraction(summary: dict):
    """From the start to the supervisor's extraction (the retreat's start), s, or None."""
    if not summary["pole_extracted"]:
        return None
    return next((p["t_start"] for p in summary["phases"] if p["name"] == "retreat"), None)


def _no_result(error=None, **extra) -> dict:
    """A row's fields for a run that gave no summary (not run, or failed with ``error``;
    ``extra`` after the error, e.g. its traceback)."""
    return dict(
        completed=False,
        pole_extracted=False,
        abort_reason=None,
        divergence=None,
        error=error,
        **extra,
        **{name: None for name in FIGURES + PAPER_CHECKS},
        sim_time_s=None,
        wall_time_s=None,
    )


def not_run_row(case: CampaignCase) -> dict:
    """The row of a run that a stopped campaign did not finish (outcome "not run")."""
    return dict(run=case.index, variant=case.variant, **case.sampled, not_run=True, **_no_result())


def apply_model_error(case: CampaignCase, md, context) -> None:
    """Writes the case's true plant (its model error and fuselage CoG offset) into the
    mission diagram ``md``'s ``context``; the controllers keep the nominal model."""
    if case.model_error > 0.0 or any(case.fuselage_cog_offset_H_m):
        plant_context = md.am.plant.GetMyContextFromRoot(context)
        perturb_inertial_parameters(
            md.am,
            plant_context,
            np.random.default_rng(case.model_error_seed),
            case.model_error,
            case.fuselage_cog_offset_H_m,
        )


def run_case(case: CampaignCase, stop=None) -> dict:
    """One campaign run as a row; a failing run is a row with its error (never raises).
    ``stop`` (in this process only): see simulate_mission; a run it stops is "not run".
    With ``case.fig7_ablation`` (and the CoG term on) the mission is flown again without
    the null-space CoG term for Fig. 7; its simulated and wall time count in the row's."""
    row = dict(run=case.index, variant=case.variant, **case.sampled)
    try:
        md = make_mission_diagram(case.mission)

        run = simulate_mission(md, prepare=functools.partial(apply_model_error, case), stop=stop)
        if run.interruption is not None:
            return not_run_row(case)
        ablated = None
        if case.fig7_ablation and has_cog_term(md.flown.scenario):
            ablated = fly_cog_ablation(case.mission, prepare=functools.partial(apply_model_error, case), stop=stop)
            if ablated["interrupted"]:
                return not_run_row(case)
        summary = mission_summary(md, run, ablated_motion=ablated)
        row.update(
            completed=summary["completed"],
            pole_extracted=summary["pole_extracted_true"],
            abort_reason=summary["abort_reason"],
            divergence=summary["divergence"],
            error=None,
            **{name: summary[name] for name in FIGURES if name != "time_to_extraction_s"},
            time_to_extraction_s=_time_to_extraction(summary),
            **{name: summary["paper_checks"][name]["reproduced"] for name in PAPER_CHECKS},
            fig7_reduction=summary["paper_checks"]["fig7_cog_held_in_y"]["this_run_measures"]["reduction"],
            sim_time_s=summary["sim_time_s"] + (ablated["sim_time_s"] if ablated else 0.0),
            wall_time_s=summary["wall_time_s"] + (ablated["wall_time_s"] if ablated else 0.0),
        )
    except Exception as error:  # a campaign keeps every run: this one becomes a row with its reason
        row.update(_no_result(f"{type(error).__name__}: {error}", traceback=traceback.format_exc(limit=5)))
    return row


def outcome(row: dict) -> str:
    """ "completed", or why not: the divergence, the error, the abort reason, or the time limit;
    "not run" for a run a stopped campaign did not finish."""
    if row.get("not_run"):
        return "not run"
    if row["completed"]:
        return "completed"
    if row.get("error"):
        return f"error: {row['error']}"
    if row.get("divergence"):
        return "diverged"
    if row.get("abort_reason"):
        return f"abort: {row['abort_reason']}"
    return "time limit"


def paper_check_fraction(results) -> dict:
    """A paper check over runs (``results``: True, False or None per run): how many runs it
    applied to, how many reproduced it, the fraction and its Wilson 95 % interval (None
    where it applied to none)."""
    applied = [result for result in results if result is not None]
    reproduced = sum(bool(result) for result in applied)
    low, high = wilson_interval(reproduced, len(applied))
    return dict(
        applicable=len(applied),
        reproduced=reproduced,
        not_applicable=len(results) - len(applied),
        fraction=reproduced / len(applied) if applied else None,
        wilson95=[low, high],
    )


def summarize(rows: list[dict], config: CampaignConfig, wall_time_s: float, *, interrupted: bool = False) -> dict:
    """Per variant: runs, successes, success rate and its Wilson 95 % interval, the
    distributions of FIGURES over the runs that have them, each paper check's pass fraction
    over the runs it applied to (``paper_check_fraction``), and the outcomes counted;
    rows "not run" are only counted (``not_run``)."""
    variants = {}
    for name in config.variants:
        not_run = sum(bool(row.get("not_run")) for row in rows if row["variant"] == name)
        mine = [row for row in rows if row["variant"] == name and not row.get("not_run")]
        successes = sum(bool(row["completed"]) for row in mine)
        low, high = wilson_interval(successes, len(mine))
        outcomes: dict[str, int] = {}
        for row in mine:
            outcomes[outcome(row)] = outcomes.get(outcome(row), 0) + 1
        variants[name] = dict(
            runs=len(mine),
            successes=successes,
            success_rate=successes / len(mine) if mine else None,
            success_rate_wilson95=[low, high],
            figures={
                figure: distribution([row[figure] for row in mine if row[figure] is not None]) for figure in FIGURES
            },
            paper_checks={name: paper_check_fraction([row.get(name) for row in mine]) for name in PAPER_CHECKS},
            outcomes=dict(sorted(outcomes.items(), key=lambda item: -item[1])),
            not_run=not_run,
            uncertainty={
                key: getattr(variant_uncertainty(config.uncertainty, name, config.variants[name]), key)
                for key in VARIANT_UNCERTAINTY_KEYS
            },
        )
    return dict(
        runs_per_variant=config.runs,
        seed=config.seed,
        interrupted=interrupted,
        fig7_ablation=config.fig7_ablation,
        variants=variants,
        uncertainty=dataclasses.asdict(config.uncertainty),
        wall_time_s=wall_time_s,
        sim_time_s=float(sum(row["sim_time_s"] or 0.0 for row in rows)),
    )


COLUMNS = (
    "run",
    "variant",
    "completed",
    "pole_extracted",
    "outcome",
    *FIGURES,
    *PAPER_CHECKS,
    "fig7_reduction",
    "sensor_seed",
    "breakaway_factor",
    "gust_peak_N",
    "gust_start_s",
    "gust_duration_s",
    "vision_noise_scale",
    "model_error_seed",
    "fuselage_cog_offset_x_m",
    "fuselage_cog_offset_y_m",
    "fuselage_cog_offset_z_m",
    "sim_time_s",
    "wall_time_s",
)


@dataclass
class CampaignResult:
    """A campaign's rows (one per case, in run order; ``not_run`` rows for the cases a stop
    left) and its summary (``summarize``); ``report.campaign`` writes them."""

    rows: list[dict]
    summary: dict


def run_campaign(config: CampaignConfig, *, executor=None, progress=None, stop=None) -> CampaignResult:
    """Runs every case of ``config`` (on ``executor``; None: in this process); returns the
    rows and their summary.
    ``progress(done, total, row)`` is called as runs finish (in run order).

    ``stop()``, if given, is asked after every finished run (and, in this process, during
    a run: see simulate_mission); once it returns a reason the campaign stops collecting,
    cancels what has not started, and writes the rows it has, the others "not run"
    (a run that ended with KeyboardInterrupt in a worker, as a terminal's Ctrl-C does to
    a process pool, is "not run" too), with ``interrupted`` true in the summary."""
    cases = sample_cases(config)
    start = time.perf_counter()
    rows = []
    fn = functools.partial(run_case, stop=stop) if executor is None and stop is not None else run_case
    results = iterate_ordered(fn, cases, executor)
    interrupted = False
    try:
        for case in cases:
            try:
                row = next(results)
            except KeyboardInterrupt:  # a worker's; ours would have set stop() first
                if stop is None or not stop():
                    raise
                row = not_run_row(case)
            if row.get("not_run"):
                interrupted = True
                break
            rows.append(row)
            if progress is not None:
                progress(len(rows), len(cases), row)
            if stop is not None and stop():
                interrupted = True
                break
    finally:
        results.close()  # cancels the futures that have not started
    rows += [not_run_row(case) for case in cases[len(rows) :]]
    return CampaignResult(rows, summarize(rows, config, time.perf_counter() - start, interrupted=interrupted))


def format_variant_table(summary: dict) -> str:
    """The campaign as a Markdown table, a row per variant: its model-error level and CoG
    bound, runs, the success rate with its Wilson 95 % interval, and the median (max) of
    the peak attitude excursion and of the peak interaction force (true, from the logs),
    and the most frequent other outcome."""
    rows = [
        "| variant | model error | CoG bound, cm | runs | success [Wilson 95 %] | peak attitude excursion, ° "
        "median (max) | peak interaction force, N median (max) | other outcomes |",
        "|---|---:|---:|---:|---|---:|---:|---|",
    ]

    def spread(d, spec):
        return "–" if not d["count"] else f"{format(d['median'], spec)} ({format(d['max'], spec)})"

    for name, v in summary["variants"].items():
        u = v.get("uncertainty") or {key: summary["uncertainty"][key] for key in VARIANT_UNCERTAINTY_KEYS}
        low, high = v["success_rate_wilson95"]
        rate = "–" if not v["runs"] else f"{v['successes']}/{v['runs']} [{low:.2f}, {high:.2f}]"
        others = ", ".join(f"{k} ×{n}" for k, n in v["outcomes"].items() if k != "completed") or "–"
        rows.append(
            f"| {name} | ±{100 * u['model_error']:g} % | ±{100 * u['fuselage_cog_offset_m']:g} | {v['runs']} | "
            f"{rate} | {spread(v['figures']['peak_attitude_excursion_deg'], '.2f')} | "
            f"{spread(v['figures']['max_interaction_force_N'], '.0f')} | {others} |"
        )
    return "\n".join(rows)


__all__ = [
    "DECOUPLING_VARIANTS",
    "VARIANT_UNCERTAINTY_KEYS",
    "CampaignCase",
    "CampaignConfig",
    "UncertaintyConfig",
    "apply_model_error",
    "format_variant_table",
    "load_campaign",
    "not_run_row",
    "outcome",
    "paper_check_fraction",
    "run_campaign",
    "run_case",
    "sample_cases",
    "summarize",
    "variant_uncertainty",
]
