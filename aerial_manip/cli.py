"""The ``aerial-manip`` command line: ``mission``, ``hover``, ``campaign``, ``faults``,
``analyze {energy,eigen,sweep,robustness}``, ``diagrams``, ``bench`` and ``docs``.

**Bad input** stops before anything runs, with one line on stderr naming the option or
field (``aerial-manip hover: error: argument --kv: expected a finite number > 0, got 'x'``)
and exit code 2, never a traceback: a ``--config`` that is missing, a folder, unreadable,
binary, not UTF-8 or not YAML; numbers and lists that do not parse, are out of range or have
the wrong count; counts below 1; a mission's controller rates slower than its supervisor or
faster than its simulation step; a payload above the LWR's rating less the gripper; the
yaw-axis modes ``kinematic_yaw``/``full_yaw`` on the main–tail (its joint 1 lies on the yaw
axis: the 8-DoF scheme is the Flettner's, Fig. 3); an ``--out`` that is a file or cannot be
written; a ``--scheduler`` where no Dask scheduler answers in time. Values with a physical
bound are refused beyond it, the reason in the message and in the field's comment
(``core.config``, ``loops.mission.scenario``). A value that is accepted and still makes the
dynamics blow up ends the run with the divergence message (when, in which phase, what) and
its results. ``tests/test_cli_errors.py`` walks every option of every command and
``tests/test_config_fuzz.py`` every field of every file.

**Results folders.** Every run's ``--out`` is a folder of its own, new or empty; the run ends
by writing ``manifest.json`` there (the command line, ``status``: completed, interrupted or
failed, and the files it wrote); ``--overwrite`` removes only the files a previous manifest
lists (``report.results``). SIGINT or SIGTERM during a ``mission`` stops the simulation at the
next 0.01 s of simulated time and writes what it had (``summary.json`` with
``interrupted: true``, the log, the figures), then exits 130 or 143; a ``campaign`` keeps the
runs that finished (the others are rows "not run") and ends its workers. A second signal, or
one to another command, stops at once; the files already written are whole.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys
import threading
from pathlib import Path

from aerial_manip.core.config import (
    AIRFRAMES,
    COUPLINGS,
    DECOUPLING_ROTOR_MODELS,
    DECOUPLINGS,
    ROTOR_MODELS,
    TURBULENCE_W20_KT,
    YAW_AXIS_COUPLINGS,
    ConfigError,
)
from aerial_manip.core.parallel import SCHEDULER_TIMEOUT_S, executor_scope
from aerial_manip.core.progress import ProgressBar
from aerial_manip.report.results import folder_files, prepare_out_dir, write_manifest, write_text_atomic

# --turbulence: off, or the intensity of an enabled turbulence section.
TURBULENCE_CHOICES = ("off", *TURBULENCE_W20_KT)
# --models of analyze energy (planar.PLANAR_DYNAMICS; a test checks they agree).
PLANAR_MODELS = ("paper", "exact")
# --variants / --cases / --arm-control / --errors of analyze robustness (studies.robustness.VARIANTS, CASES,
# ARM_CONTROLS, ERROR_KINDS; a test checks), and
# --decouplings of campaign (studies.campaign.DECOUPLING_VARIANTS, the same names).
ROBUSTNESS_VARIANTS = ("D", "D_tilde", "D_with_C")
ROBUSTNESS_CASES = ("free", "pole", "swing")
ROBUSTNESS_ARM_CONTROLS = ("hold", "active")
ROBUSTNESS_ERRORS = ("inertial", "cog", "rotor_momentum", "rotor_lag")
# The bars of a simulation (the mission, the soak): simulated time against the horizon, then
# the mission's phase ("t = " is what a caller watching stderr waits for, tests/test_results.py).
SIMULATED_TIME_BAR_FORMAT = (
    "{desc}: {percentage:3.0f}%|{bar}| t = {n:5.1f} s of {total:.1f} s [{elapsed}<{remaining}{postfix}]"
)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: "PROG: error: MESSAGE (see PROG --help)", exit 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


# Option types: each names what it expects; argparse prefixes the option ("argument --runs: ").
def _int_at_least(low: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {text!r}")
        return value

    return parse


def _float(text: str, *, positive: bool = False) -> float:
    bound = "a finite number > 0" if positive else "a finite number"
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {bound}, got {text!r}") from None
    if not math.isfinite(value) or (positive and value <= 0):
        raise argparse.ArgumentTypeError(f"expected {bound}, got {text!r}")
    return value


def _finite_float(text: str) -> float:
    return _float(text)


def _positive_float(text: str) -> float:
    return _float(text, positive=True)


def _float_list(*, count: int | None = None, positive: bool = False):
    """Comma-separated numbers (``count`` of them, or at least one)."""

    def parse(text: str) -> list[float]:
        what = (
            (f"{count}" if count else "one or more") + " comma-separated " + ("numbers > 0" if positive else "numbers")
        )
        try:
            values = [_float(v, positive=positive) for v in text.split(",")]
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if count is not None and len(values) != count:
            raise argparse.ArgumentTypeError(f"expected {what}, got {len(values)} in {text!r}")
        return values

    return parse


def _choice_list(choices):
    """Comma-separated distinct names from ``choices``."""

    def parse(text: str) -> list[str]:
        names = text.split(",")
        for name in names:
            if name not in choices:
                raise argparse.ArgumentTypeError(f"unknown {name!r} in {text!r}; allowed: {', '.join(choices)}")
        if len(set(names)) != len(names):
            raise argparse.ArgumentTypeError(f"a name given twice in {text!r}")
        return names

    return parse


def _cmd_diagrams(args: argparse.Namespace) -> int:
    from aerial_manip.report.diagrams import diagram_specs
    from aerial_manip.report.export import to_svg

    # The catalogue's own folder holds its YAML files: diagrams replaces the SVGs by name
    # (no one-run-per-folder rule here).
    out = _out_dir(args, "diagrams", one_run=False)
    for spec in diagram_specs():
        svg = to_svg(spec.build(), max_depth=spec.max_depth)
        path = write_text_atomic(out / f"{spec.name}.svg", svg)
        print(f"wrote {path}")
    return 0


def _default_out(kind: str) -> Path:
    import datetime

    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("results") / f"{kind}-{stamp}"


def _out_dir(args: argparse.Namespace, kind: str, *, one_run: bool = True) -> Path:
    """--out (or results/KIND-TIME), created and checked; with ``one_run`` it must be new,
    empty, or (--overwrite) a previous run's folder (results.prepare_out_dir). Recorded in
    ``args.out_dir``: main lists the run's files there when the command ends."""
    out = Path(args.out) if args.out else _default_out(kind)
    if not one_run and out.is_dir():
        # The catalogue's folder (diagrams/): checked for writing only, see results.prepare_out_dir.
        return prepare_out_dir(out, overwrite=True, check_only=True)
    existed = out.is_dir()
    out = prepare_out_dir(out, overwrite=getattr(args, "overwrite", False))
    if one_run:
        args.out_dir, args.out_dir_created, args.out_files_before = out, not existed, folder_files(out)
    return out


def _load_config(args: argparse.Namespace, loader, **kwargs):
    """``loader(filename=--config, ...)``; its errors name --config and the file."""
    try:
        return loader(filename=args.config, **kwargs)
    except ConfigError as error:
        raise ConfigError(f"--config {error}") from None


def _scenario_from_args(args: argparse.Namespace):
    """The scenario file (or the defaults) with the command-line overrides applied."""
    import dataclasses

    from aerial_manip.core.config import Scenario, load_scenario

    scenario = _load_config(args, load_scenario) if args.config else Scenario()
    if getattr(args, "airframe", None):
        scenario.airframe.name = args.airframe
    if getattr(args, "rotor", None):
        scenario.rotor.model = args.rotor
    control = scenario.helicopter_control
    if getattr(args, "decoupling", None):
        control.decoupling = args.decoupling
    if getattr(args, "decoupling_rotor", None):
        control.decoupling_rotor_model = args.decoupling_rotor
    if getattr(args, "compensator", None) is not None:
        control.compensator = args.compensator
    if getattr(args, "kv", None) is not None:
        control.k_v_1_s = args.kv
    if getattr(args, "coupling", None):
        if getattr(args, "compensator", None) is not None and args.coupling != "none":
            raise ConfigError(
                "--compensator: the coupling mode decides the compensator "
                "(dynamic and full use C); give one or the other"
            )
        scenario.coupling = args.coupling
        # The coupling modes are compared on the same disturbed hover (gust + target sway).
        disturbance = getattr(args, "disturbance", None)
        scenario.disturbance.enabled = disturbance if disturbance is not None else True
    elif getattr(args, "disturbance", None) is not None:
        scenario.disturbance.enabled = args.disturbance
    _apply_turbulence(scenario.turbulence, getattr(args, "turbulence", None))
    return dataclasses.replace(scenario).validate()


def _apply_turbulence(turbulence, choice: str | None) -> None:
    """--turbulence on a ``TurbulenceConfig``: "off" disables it, an intensity enables it."""
    if choice is not None:
        turbulence.enabled = choice != "off"
        if turbulence.enabled:
            turbulence.intensity = choice


def _cmd_hover(args: argparse.Namespace) -> int:
    import json

    scenario = _scenario_from_args(args)
    if args.ee_target is not None and scenario.coupling == "none":
        raise ConfigError("--ee-target: needs a coupling mode (--coupling), the joint hold has no target")
    step = args.step_m if args.step_m is not None else (2.0 if scenario.coupling == "none" else 0.0)
    out = _out_dir(args, "hover")
    from aerial_manip.report.hover import write_hover_study  # (validation first: this import takes seconds)
    from aerial_manip.studies.hover_study import hover_study

    study = hover_study(scenario, step_m=step, duration_s=args.duration, ee_target_W=args.ee_target)
    write_hover_study(study, out)
    summary = study.summary
    keys = [
        "equilibrium_residual",
        "max_real_part",
        "cross_coupling_ratio",
        "position_error_final_m",
        "settling_time_s",
        "overshoot_percent",
        "helicopter_position_deviation_rms_m",
        "max_joint_torque_Nm",
        "diverged",
        "wall_time_s",
    ]
    keys += [
        k
        for k in (
            "ee_position_error_rms_m",
            "ee_position_error_max_m",
            "cog_distance_to_reference_rms_m",
            "cog_distance_reference",
        )
        if k in summary
    ]
    print(json.dumps({k: summary[k] for k in keys}, indent=2))
    if not summary["trim_converged"]:
        print(
            f"aerial-manip: hover: no equilibrium found (max |xdot| = {summary['equilibrium_residual']:.2e} "
            "at the best point); simulated from there, no eigenvalues",
            file=sys.stderr,
        )
    if summary["diverged"]:
        print(f"aerial-manip: hover {summary['divergence']}", file=sys.stderr)
    print(f"results in {out}")
    return 0


def _executor_scope(args):
    """``with _executor_scope(args) as executor``: a Dask cluster's executor
    (``--scheduler``), a process pool (``--workers`` > 1) or None; shut down afterwards
    (see analysis.parallel.executor_scope; after an interruption, ``args.stop()``, busy
    workers are ended, not awaited)."""
    workers, scheduler = getattr(args, "workers", 1), getattr(args, "scheduler", None)
    if scheduler and workers > 1:
        raise ConfigError("--workers: runs on this machine; --scheduler runs on a cluster: give one of them")
    return executor_scope(
        workers=workers, scheduler=scheduler, stop=getattr(args, "stop", None), scheduler_path="--scheduler"
    )


def _write_json(out: Path, summary: dict) -> None:
    from aerial_manip.report.results import write_json_atomic

    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "summary.json", summary, default=float)


def _cmd_analyze_energy(args: argparse.Namespace) -> int:
    from aerial_manip.report.energy import write_energy_summary
    from aerial_manip.report.plotting import plot_energy_study
    from aerial_manip.studies.energy import EnergyStudyConfig, energy_study, format_energy_table

    options = {}
    if args.duration is not None:
        options["duration"] = args.duration
    if args.models:
        options["models"] = tuple(args.models)
    if args.kv_multiples:
        options["k_v"] = tuple(args.kv_multiples)
    try:
        config = EnergyStudyConfig(**options)
    except ValueError as error:
        raise ConfigError(str(error)) from None
    with _executor_scope(args) as executor:
        out = _out_dir(args, "energy")
        result = energy_study(config, executor=executor)
    plot_energy_study(result, out)
    write_energy_summary(result, out)
    for model in result["models"]:
        print(f"{model} equations (linear stability limit k_v = {result['stability_limit_k_v'][model]:.4g} 1/s):")
        print(format_energy_table(result, model))
    print(f"results in {out}")
    return 0


def _cmd_analyze_eigen(args: argparse.Namespace) -> int:
    from aerial_manip.core.config import YAW_JOINT_AIRFRAMES

    if args.coupling in YAW_AXIS_COUPLINGS and args.airframe is None:
        args.airframe = YAW_JOINT_AIRFRAMES[0]  # the yaw-axis modes exist there only
    scenario = _scenario_from_args(args)  # refuses a yaw-axis mode on --airframe main_tail
    scenario.disturbance.enabled = False  # eigenvalues of the undisturbed hover
    airframes = [args.airframe] if args.airframe else list(AIRFRAMES)
    couplings = [args.coupling] if args.coupling else list(COUPLINGS)
    with _executor_scope(args) as executor:
        out = _out_dir(args, "eigen")
        from aerial_manip.report.plotting import plot_eigenvalues
        from aerial_manip.studies.eigen import eigen_study

        result = eigen_study(
            scenario,
            airframes=airframes,
            couplings=couplings,
            decouplings=[args.decoupling] if args.decoupling else ["D"],
            executor=executor,
        )
    control = scenario.helicopter_control
    block = args.decoupling or "D"
    inverted = scenario.rotor.model if control.decoupling_rotor_model == "same" else "lumped"
    print(
        f"rotor: {scenario.rotor.model}; "
        + ("no decoupling block" if block == "none" else f"block {block} inverts the {inverted} rotor")
        + (", with compensator C" if control.compensator else "")
    )
    for case in result["cases"]:
        name = f"{case['airframe']}_{case['coupling']}"
        if not case["trim_converged"]:
            print(f"{name:28s} no equilibrium (max |xdot| {case['equilibrium_residual']:.1e})")
            continue
        plot_eigenvalues(
            [complex(*m["eigenvalue"]) for m in case["modes"]],
            out / f"eigenvalues_{name}.png",
            f"slowest hover eigenvalues: {name}",
        )
        cycle = case["phase_cycle"]
        print(
            f"{name:28s} max Re λ = {case['max_real_part']:+.4f} 1/s"
            + (
                f"   phase-cycle mode λ = {cycle['eigenvalue'][0]:+.3f} ± {abs(cycle['eigenvalue'][1]):.3f}j 1/s, "
                f"{cycle['frequency_hz']:.3f} Hz, ζ = {cycle['damping_ratio']:.3f}"
                if cycle
                else "   no phase-cycle mode"
            )
        )
    _write_json(out, result)
    print(f"results in {out}")
    return 0


def _cmd_analyze_sweep(args: argparse.Namespace) -> int:
    import numpy as np

    from aerial_manip.report.plotting import plot_root_locus, plot_stability_map, plot_sweep
    from aerial_manip.studies.sweeps import kv_eigenvalues, stability_map, sweep, with_parameter

    scenario = _scenario_from_args(args)

    def grid(option: str, parameter: str, low: float, high: float, count: float):
        """LOW HIGH COUNT checked (COUNT a whole number >= 2, LOW < HIGH, both ends valid
        values of ``parameter``: the range between them is too) -> the values."""
        given = " ".join(f"{v:g}" for v in (low, high, count))
        if not (count == int(count) and count >= 2 and high > low):
            raise ConfigError(f"{option}: expected LOW HIGH COUNT with HIGH > LOW and a whole COUNT >= 2, got {given}")
        if parameter == "f_bw" and scenario.rotor.model != "lumped":
            raise ConfigError(
                f"{option}: f_bw is the lumped rotor's torque bandwidth; the {scenario.rotor.model} "
                "rotor of --config has no such lag"
            )
        for end in (low, high):
            try:
                with_parameter(scenario, parameter, end)
            except ConfigError as error:
                raise ConfigError(f"{option}: {parameter} = {end:g}: {error}") from None
        return np.linspace(low, high, int(count))

    values = grid("--range", args.parameter, *args.range)
    if args.map:
        parameter_y, *numbers = args.map
        if parameter_y not in SWEEP_CHOICES or parameter_y == args.parameter:
            raise ConfigError(
                f"--map: PARAMETER must be one of {', '.join(SWEEP_CHOICES)} other than --parameter "
                f"{args.parameter}, got {parameter_y!r}"
            )
        try:
            numbers = [_finite_float(v) for v in numbers]
        except argparse.ArgumentTypeError:
            raise ConfigError(f"--map: expected PARAMETER LOW HIGH COUNT (numbers), got {' '.join(args.map)}") from None
        values_y = grid("--map", parameter_y, *numbers)
        with _executor_scope(args) as executor:
            out = _out_dir(args, f"sweep-{args.parameter}")
            with ProgressBar(f"sweep {args.parameter} × {parameter_y}", unit="point") as bar:
                result = stability_map(
                    scenario, args.parameter, values, parameter_y, values_y, executor=executor, progress=bar
                )
        plot_stability_map(result, out / "stability_map.png")
        _write_json(out, result)
        print(f"stability map {args.parameter} × {parameter_y}: results in {out}")
        return 0
    with _executor_scope(args) as executor:
        out = _out_dir(args, f"sweep-{args.parameter}")
        if args.parameter == "k_v":
            # Exact: the hover loop is affine in k_v (see analysis.sweeps.kv_eigenvalues).
            eigenvalue_sets = kv_eigenvalues(scenario, values)
            result = dict(
                parameter="k_v", values=values.tolist(), max_real_part=[float(e.real.max()) for e in eigenvalue_sets]
            )
        else:
            with ProgressBar(f"sweep {args.parameter}", unit="value") as bar:
                result = sweep(scenario, args.parameter, values, executor=executor, progress=bar)
            eigenvalue_sets = None
    plot_sweep(result, out / "max_real_part.png")
    if eigenvalue_sets is not None:
        plot_root_locus(values, eigenvalue_sets, out / "root_locus.png", "k_v (1/s)")
    _write_json(out, result)
    unstable = [v for v, r in zip(result["values"], result["max_real_part"]) if not r < 0]
    print(
        f"{args.parameter}: {len(values)} values, unstable at {len(unstable)}"
        + (f" (from {min(unstable):g})" if unstable else "")
    )
    print(f"results in {out}")
    return 0


def _cmd_analyze_robustness(args: argparse.Namespace) -> int:
    from aerial_manip.report.plotting import plot_robustness
    from aerial_manip.studies.robustness import (
        RobustnessConfig,
        format_first_failures,
        format_nominal_modes,
        format_robustness_table,
        robustness_study,
    )

    scenario = _scenario_from_args(args)
    config = RobustnessConfig(
        levels=args.levels,
        samples=args.samples,
        seed=args.seed,
        airframe=scenario.airframe.name,
        variants=args.variants,
        cases=args.cases,
        damping_threshold=args.damping_threshold,
        arm_control=args.arm_control,
        errors=args.errors,
    ).validate()
    with _executor_scope(args) as executor:
        out = _out_dir(args, "robustness")
        summary = robustness_study(config, scenario, executor=executor)
    plot_robustness(summary, out / "robustness.png")
    _write_json(out, summary)
    print(format_nominal_modes(summary))
    print(format_robustness_table(summary))
    print(format_first_failures(summary))
    print(f"results in {out}")
    return 0


def _cmd_analyze_nees(args: argparse.Namespace) -> int:
    scenario = _scenario_from_args(args) if args.config else None  # bad input fails before the imports
    out = _out_dir(args, "nees")
    from aerial_manip.loops.hover.navigation import NavigationHoverSetup
    from aerial_manip.report.navigation import format_nees_table, write_nees_study
    from aerial_manip.sensors.estimation import NavigationFilterConfig
    from aerial_manip.studies.navigation import NeesStudyConfig, navigation_consistency

    config = NeesStudyConfig(runs=args.runs, duration_s=args.duration, seed=args.seed).validate()
    setup = NavigationHoverSetup(
        scenario=scenario, estimator=NavigationFilterConfig(correlated_errors=not args.white_tuning)
    )
    with _executor_scope(args) as executor:
        study = navigation_consistency(config, setup, executor=executor)
    write_nees_study(study, out)
    print(format_nees_table(study))
    print(f"results in {out}")
    return 0


def _mission_from_args(args: argparse.Namespace):
    """The mission file (or the defaults) with the command-line overrides applied."""
    from aerial_manip.core.config import load_scenario
    from aerial_manip.loops.mission.scenario import MissionScenario

    mission = _load_config(args, load_scenario, schema=MissionScenario) if args.config else MissionScenario()
    if args.airframe:
        mission.scenario.airframe.name = args.airframe
    if args.coupling:
        mission.scenario.coupling = args.coupling
    if args.seed is not None:
        mission.sensors.seed = args.seed
    if args.duration is not None:
        mission.duration_s = args.duration
    _apply_turbulence(mission.scenario.turbulence, args.turbulence)
    return mission.validate()


def _cmd_mission(args: argparse.Namespace) -> int:
    import json

    from aerial_manip.report.mission import run_mission
    from aerial_manip.studies.mission_summary import HEADLINE

    mission = _mission_from_args(args)
    out = _out_dir(args, "mission")

    # The bar's total is the time limit; a mission that ends before it fills the bar (its
    # total becomes the end time), an interrupted one stays where it stopped.
    bar = ProgressBar("mission", unit="s", bar_format=SIMULATED_TIME_BAR_FORMAT)
    try:
        summary = run_mission(
            mission, out, replay=args.replay, progress=bar, stop=args.stop, fig7_ablation=args.fig7_ablation
        )
        bar.close(complete=not summary["interrupted"])
    finally:
        bar.close()
    keys = (
        *HEADLINE,
        "completed",
        "grasped",
        "pole_extracted",
        "max_interaction_force_N",
        "tcp_servo_error_rms_m",
        "helicopter_position_deviation_rms_m",
        "cog_distance_rms_m",
        "cog_distance_reference",
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
    )
    print(json.dumps({k: summary[k] for k in keys}, indent=2))
    print("phases: " + " → ".join(f"{p['name']} ({p['t_start']:.1f} s)" for p in summary["phases"]))
    if summary["interrupted"]:
        print(f"{args.prog}: interrupted by {summary['interruption']}; what it had is in {out}", file=sys.stderr)
        return _signal_exit_code(args.stop())
    if summary["divergence"]:
        print(f"aerial-manip: mission diverged: {summary['divergence']}", file=sys.stderr)
    elif summary["abort_reason"]:
        print(f"aerial-manip: mission aborted: {summary['abort_reason']}", file=sys.stderr)
    print(f"results in {out}")
    return 0


def _campaign_from_args(args: argparse.Namespace):
    """The campaign file (or the defaults) with the command-line overrides applied."""
    from aerial_manip.studies.campaign import DECOUPLING_VARIANTS, CampaignConfig, load_campaign

    config = _load_config(args, load_campaign) if args.config else CampaignConfig()
    if args.runs is not None:
        config.runs = args.runs
    if args.seed is not None:
        config.seed = args.seed
    if args.duration is not None:
        config.mission.duration_s = args.duration
    if args.couplings and args.decouplings:
        raise ConfigError("--couplings and --decouplings: give one of them (each replaces the variants)")
    if args.couplings:
        config.variants = {name: {"scenario": {"coupling": name}} for name in args.couplings}
    if args.decouplings:
        config.variants = {name: DECOUPLING_VARIANTS[name] for name in args.decouplings}
    errors, offsets = args.model_error, args.cog_offset
    if errors is not None and offsets is not None and len(offsets) not in (1, len(errors)):
        raise ConfigError(f"--cog-offset: give one value or one per --model-error ({len(errors)}), got {len(offsets)}")
    if errors is not None and len(errors) > 1:
        # One variant per (variant, level): the level is the variant's own uncertainty.
        offsets = offsets if offsets is not None and len(offsets) > 1 else (offsets or [None]) * len(errors)
        config.variants = {
            f"{name}@{error:g}": {
                **overlay,
                "uncertainty": {"model_error": error, **({} if offset is None else {"fuselage_cog_offset_m": offset})},
            }
            for error, offset in zip(errors, offsets)
            for name, overlay in config.variants.items()
        }
    else:
        if errors is not None:
            config.uncertainty.model_error = errors[0]
        if offsets is not None:
            if len(offsets) > 1:
                raise ConfigError("--cog-offset: several values need as many --model-error levels")
            config.uncertainty.fuselage_cog_offset_m = offsets[0]
    if args.fig7_ablation is not None:
        config.fig7_ablation = args.fig7_ablation
    return config.validate()


def _cmd_campaign(args: argparse.Namespace) -> int:
    import json

    from aerial_manip.report.campaign import write_campaign
    from aerial_manip.studies.campaign import format_variant_table, outcome, run_campaign

    config = _campaign_from_args(args)
    bar = ProgressBar("campaign", unit="run")

    def progress(done, total, row):
        bar(done, total, f"last: {row['variant']} #{row['run']} {outcome(row)[:40]}")

    with _executor_scope(args) as executor, bar:
        out = _out_dir(args, "campaign")
        result = run_campaign(config, executor=executor, progress=progress, stop=args.stop)
    write_campaign(result, out)
    summary = result.summary
    table = {
        name: dict(
            success_rate=v["success_rate"],
            wilson95=v["success_rate_wilson95"],
            outcomes=v["outcomes"],
            paper_checks={
                check: f"{c['reproduced']}/{c['applicable']} (wilson95 "
                + ("–" if c["fraction"] is None else f"{c['wilson95'][0]:.2f}–{c['wilson95'][1]:.2f}")
                + f"; {c['not_applicable']} n/a)"
                for check, c in v["paper_checks"].items()
            },
        )
        for name, v in summary["variants"].items()
    }
    print(json.dumps(table, indent=2))
    print(format_variant_table(summary))
    print(
        f"{sum(v['runs'] for v in summary['variants'].values())} runs in {summary['wall_time_s']:.0f} s; "
        f"results in {out}"
    )
    if summary["interrupted"]:
        not_run = sum(v["not_run"] for v in summary["variants"].values())
        print(
            f"{args.prog}: interrupted by {args.stop()}; {not_run} runs not run, the others are in {out}",
            file=sys.stderr,
        )
        return _signal_exit_code(args.stop())
    return 0


def _cmd_faults(args: argparse.Namespace) -> int:
    from aerial_manip.studies.fault_catalogue import case_names

    names = args.cases or case_names()
    unknown = sorted(set(names) - set(case_names()))
    if unknown:
        raise ConfigError(f"faults: unknown case(s) {', '.join(unknown)}; the catalogue has {', '.join(case_names())}")
    from aerial_manip.report.faults import run_fault_cases

    out = _out_dir(args, "faults")

    def progress(o):
        print(
            f"{o['case']}: {o['responses']} safe={o['safe']} as_expected={o['as_expected']} ({o['wall_time_s']:.0f} s)",
            flush=True,
        )

    outcomes = run_fault_cases(names, out, ci=args.ci, progress=progress)
    print(f"{len(outcomes)} cases; outcomes in {out / 'outcomes.md'}")
    return 0 if all(o["as_expected"] for o in outcomes) else 1


def _cmd_bench(args: argparse.Namespace) -> int:
    from aerial_manip.bench.format import format_bench, format_soak
    from aerial_manip.bench.run import run_bench
    from aerial_manip.bench.soak import run_soak

    out = _out_dir(args, "bench")
    if args.soak:
        with ProgressBar("soak", unit="s", bar_format=SIMULATED_TIME_BAR_FORMAT) as bar:
            figures = run_soak(out=out, progress=bar)
        print(format_soak(figures))
        print(f"results in {out}")
        return 0
    with ProgressBar("bench", unit="stage") as bar:
        result = run_bench(quick=args.quick, repeat=args.repeat, out=out, progress=bar)
    print(format_bench(result))
    print(f"results in {out}")
    return 0


def _cmd_docs(args: argparse.Namespace) -> int:
    out = _out_dir(args, "docs")
    from aerial_manip.report.api_docs import build_api_docs

    docs = build_api_docs(out)
    for line in docs.warnings:
        print(f"{args.prog}: warning: {line}", file=sys.stderr)
    if docs.missing:
        print(
            f"{args.prog}: warning: {len(docs.missing)} public names without a docstring: " + ", ".join(docs.missing),
            file=sys.stderr,
        )
    print(f"wrote {len(docs.files)} files; open {out / 'index.html'}")
    return 0


def _add_rotor_arguments(parser) -> None:
    parser.add_argument(
        "--rotor",
        choices=ROTOR_MODELS,
        help="rotor model: lumped (gyroscope + torque lag) or flapping (tip-path planes)",
    )
    parser.add_argument(
        "--decoupling-rotor",
        choices=DECOUPLING_ROTOR_MODELS,
        help="the rotor block D inverts: same as --rotor (default), or lumped",
    )


def _add_out_arguments(parser, kind: str) -> None:
    parser.add_argument("--out", help=f"output folder, new or empty (default: results/{kind}-TIME)")
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="--out may hold a previous run's results: remove the files its manifest.json lists first",
    )


def _add_executor_arguments(parser, what: str) -> None:
    parser.add_argument("--workers", type=_int_at_least(1), default=1, help="local worker processes (>= 1)")
    parser.add_argument(
        "--scheduler",
        help=f"Dask scheduler address, [tcp://]HOST[:PORT] (runs the {what} there; "
        f"it must answer within {SCHEDULER_TIMEOUT_S:g} s)",
    )


def _command(commands, name: str, help_text: str, run):
    parser = commands.add_parser(name, help=help_text)
    parser.set_defaults(run=run, prog=parser.prog)
    return parser


def _add_hover_command(commands) -> None:
    hover = _command(
        commands, "hover", "trim, linearise and simulate a position step of the hovering closed loop", _cmd_hover
    )
    hover.add_argument("--config", help="scenario YAML overlay")
    hover.add_argument("--airframe", choices=AIRFRAMES)
    hover.add_argument("--decoupling", choices=DECOUPLINGS, help="block D of Fig. 4")
    _add_rotor_arguments(hover)
    hover.add_argument(
        "--compensator",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="compensator C (F/T wrench fed to the rotor torques)",
    )
    hover.add_argument("--kv", type=_positive_float, help="outer velocity gain k_v (1/s, > 0)")
    hover.add_argument(
        "--coupling",
        choices=[c for c in COUPLINGS if c != "none"],
        help="run the Cartesian impedance arm controller in this coupling mode",
    )
    hover.add_argument(
        "--ee-target", type=_float_list(count=3), help="end-effector target x,y,z in W (m; coupling modes)"
    )
    hover.add_argument(
        "--disturbance",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="lateral gust + target sway (default: on with --coupling)",
    )
    hover.add_argument(
        "--turbulence",
        choices=TURBULENCE_CHOICES,
        help="Dryden turbulence and its loads (MIL-F-8785C intensity; default: the config's)",
    )
    hover.add_argument(
        "--step-m", type=_finite_float, default=None, help="position step along x (m; default 2, or 0 with --coupling)"
    )
    hover.add_argument("--duration", type=_positive_float, default=15.0, help="simulated time (s, > 0)")
    _add_out_arguments(hover, "hover")


def _add_mission_command(commands) -> None:
    mission = _command(commands, "mission", "the grasp-and-pull mission of the paper's sec. V", _cmd_mission)
    mission.add_argument("--config", help="mission YAML overlay (MissionScenario)")
    mission.add_argument("--airframe", choices=AIRFRAMES)
    mission.add_argument("--coupling", choices=[c for c in COUPLINGS if c != "none"])
    mission.add_argument("--seed", type=_int_at_least(0), help="seed of every sensor's noise (>= 0)")
    mission.add_argument("--duration", type=_positive_float, help="simulated time limit (s, > 0; default 120)")
    mission.add_argument(
        "--turbulence",
        choices=TURBULENCE_CHOICES,
        help="Dryden turbulence and its loads (MIL-F-8785C intensity; default: the config's)",
    )
    mission.add_argument(
        "--fig7-ablation",
        action="store_true",
        help="fly the mission again without the null-space CoG term, for the paper's Fig. 7 check "
        "(doubles the cost; without it that check is null)",
    )
    mission.add_argument(
        "--replay",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="write replay.html, a Meshcat recording (default: on)",
    )
    _add_out_arguments(mission, "mission")


def _add_campaign_command(commands) -> None:
    campaign = _command(
        commands,
        "campaign",
        "Monte-Carlo missions: seeds and sampled uncertainties, success rates (runs.csv)",
        _cmd_campaign,
    )
    campaign.add_argument("--config", help="campaign YAML (runs, seed, mission, variants, uncertainty)")
    campaign.add_argument(
        "--runs", type=_int_at_least(1), help="missions per variant (>= 1; default: the file's, or 100)"
    )
    campaign.add_argument("--seed", type=_int_at_least(0), help="the campaign's seed (>= 0; default 0)")
    campaign.add_argument("--duration", type=_positive_float, help="every mission's simulated time limit (s, > 0)")
    campaign.add_argument(
        "--fig7-ablation",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="fly every run again without the null-space CoG term for the paper's Fig. 7 check "
        "(doubles the cost; default: the file's, or on)",
    )
    campaign.add_argument(
        "--couplings",
        type=_choice_list([c for c in COUPLINGS if c != "none"]),
        help="variants: comma-separated coupling modes (replaces the file's)",
    )
    campaign.add_argument(
        "--decouplings",
        type=_choice_list(ROBUSTNESS_VARIANTS),
        help="variants: the paper's sec. IV orientation controllers, comma-separated (D, D_tilde: "
        "coupling kinematic; D_with_C: coupling full; replaces the file's)",
    )
    campaign.add_argument(
        "--model-error",
        type=_float_list(),
        help="relative error of the true bodies' masses, CoMs and inertias (uncertainty.model_error); "
        "several, comma-separated: every variant at each level (variants NAME@LEVEL)",
    )
    campaign.add_argument(
        "--cog-offset",
        type=_float_list(),
        help="the true fuselage CoG's offset, uniform in ± this per axis, m "
        "(uncertainty.fuselage_cog_offset_m); one, or one per --model-error level",
    )
    _add_executor_arguments(campaign, "missions")
    _add_out_arguments(campaign, "campaign")


def _add_faults_command(commands) -> None:
    faults = _command(
        commands,
        "faults",
        "the fault catalogue: one mission per injected fault, judged against "
        "its expected supervisor responses (outcomes.md)",
        _cmd_faults,
    )
    faults.add_argument("--ci", action="store_true", help="each case for its short ci_duration_s, as the tests do")
    faults.add_argument("cases", nargs="*", help="case names (default: all)")
    _add_out_arguments(faults, "faults")


def _add_bench_command(commands) -> None:
    bench = _command(commands, "bench", "speed and memory figures (bench.json)", _cmd_bench)
    bench.add_argument("--quick", action="store_true", help="short runs (for CI)")
    bench.add_argument("--repeat", type=_int_at_least(3), default=3, help="runs per figure, >= 3 (min and median)")
    bench.add_argument(
        "--soak",
        action="store_true",
        help="only the soak: a 10-minute disturbed hover, bounded, flat memory, bit-identical logs",
    )
    _add_out_arguments(bench, "bench")


def _add_docs_command(commands) -> None:
    docs = _command(commands, "docs", "the API reference: HTML pages built from the docstrings (pdoc)", _cmd_docs)
    _add_out_arguments(docs, "docs")


# --parameter and --map of analyze sweep (analysis.sweeps.SWEEP_PARAMETERS; a test checks they agree).
SWEEP_CHOICES = ("k_v", "k_q", "k_u", "f_bw", "q2", "q4")


def _add_analyze_commands(commands) -> None:
    analyze = commands.add_parser("analyze", help="stability studies (paper secs. II–IV)")
    studies = analyze.add_subparsers(dest="study", required=True)

    def study_parser(name, help_text, run, *, scenario=True):
        study = _command(studies, name, help_text, run)
        if scenario:  # the planar energy study has its own model, no scenario file
            study.add_argument("--config", help="scenario YAML overlay")
        _add_out_arguments(study, name)
        _add_executor_arguments(study, "cases")
        return study

    energy = study_parser(
        "energy", "condition (10): energy flow H between helicopter and arm vs k_v", _cmd_analyze_energy, scenario=False
    )
    energy.add_argument("--duration", type=_positive_float, help="simulated time per run (s, > 0; default 20)")
    energy.add_argument(
        "--kv-multiples",
        type=_float_list(positive=True),
        help="k_v values as multiples of the eq. (10) bound, comma-separated (> 0)",
    )
    energy.add_argument(
        "--models",
        type=_choice_list(PLANAR_MODELS),
        help="equations of motion, comma-separated from paper,exact (default: both)",
    )
    eigen = study_parser("eigen", "hover eigenvalues per airframe × coupling mode", _cmd_analyze_eigen)
    eigen.add_argument("--airframe", choices=AIRFRAMES)
    eigen.add_argument(
        "--coupling",
        choices=COUPLINGS,
        help="one coupling mode (default: all; kinematic_yaw and full_yaw on the flettner only)",
    )
    eigen.add_argument("--decoupling", choices=DECOUPLINGS, help="block D of Fig. 4 (default D)")
    eigen.add_argument(
        "--compensator",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="compensator C (with --coupling none; the other modes decide it)",
    )
    _add_rotor_arguments(eigen)
    sweep = study_parser("sweep", "max real eigenvalue over a gain or bandwidth", _cmd_analyze_sweep)
    sweep.add_argument("--parameter", choices=SWEEP_CHOICES, default="k_v")
    sweep.add_argument(
        "--map",
        nargs=4,
        metavar=("PARAMETER", "LOW", "HIGH", "COUNT"),
        help="a second parameter: a 2-D stability map over --parameter × this",
    )
    sweep.add_argument(
        "--range", type=_finite_float, nargs=3, metavar=("LOW", "HIGH", "COUNT"), default=[0.2, 8.0, 200]
    )
    sweep.add_argument("--airframe", choices=AIRFRAMES)
    sweep.add_argument("--decoupling", choices=DECOUPLINGS)
    robustness = study_parser(
        "robustness", "model error: D, D̃ and D + C, free, holding the pole, arm swing", _cmd_analyze_robustness
    )
    robustness.add_argument("--samples", type=_int_at_least(1), default=20, help="samples per variant and level (>= 1)")
    robustness.add_argument(
        "--levels",
        type=_float_list(),
        default=[0.0, 0.05, 0.10, 0.15, 0.20],
        help="relative errors of the true plant's parameters in [0, 0.5), comma-separated",
    )
    robustness.add_argument(
        "--variants",
        type=_choice_list(ROBUSTNESS_VARIANTS),
        default=list(ROBUSTNESS_VARIANTS),
        help="orientation controllers, comma-separated",
    )
    robustness.add_argument(
        "--cases",
        type=_choice_list(ROBUSTNESS_CASES),
        default=list(ROBUSTNESS_CASES),
        help="free hover (a), holding the jammed pole (b), arm swing at rated speed (c)",
    )
    robustness.add_argument(
        "--damping-threshold",
        type=_positive_float,
        default=0.3,
        help="attitude damping ratio below which a sample counts as too lightly damped",
    )
    robustness.add_argument(
        "--arm-control",
        type=_choice_list(ROBUSTNESS_ARM_CONTROLS),
        default=list(ROBUSTNESS_ARM_CONTROLS),
        help="the arm held in joint space (hold), or impedance + CoG control (active; the swing "
        "runs held only), comma-separated",
    )
    robustness.add_argument(
        "--errors",
        type=_choice_list(ROBUSTNESS_ERRORS),
        default=list(ROBUSTNESS_ERRORS),
        help="model errors applied: inertial (masses, CoMs, inertias), cog (the fuselage CoG off "
        "the shaft, ±0.2 m per unit level), rotor_momentum, rotor_lag; comma-separated",
    )
    robustness.add_argument("--seed", type=_int_at_least(0), default=1, help="seed of the errors (>= 0)")
    robustness.add_argument("--airframe", choices=AIRFRAMES)
    nees = study_parser(
        "nees", "navigation filter consistency: average NEES of Monte-Carlo hovers, χ² interval", _cmd_analyze_nees
    )
    nees.add_argument("--runs", type=_int_at_least(2), default=24, help="runs, each its own sensor seed (>= 2)")
    nees.add_argument("--duration", type=_positive_float, default=30.0, help="simulated time per run (s, > 0)")
    nees.add_argument("--seed", type=_int_at_least(0), default=0, help="seed of the ensemble (>= 0)")
    nees.add_argument(
        "--white-tuning",
        action="store_true",
        help="fuse the AHRS's and GPS's correlated errors as white noise (the naive filter)",
    )


def make_parser() -> argparse.ArgumentParser:
    """The ``aerial-manip`` argument parser with every command and option (the tests walk it)."""
    parser = _Parser(
        prog="aerial-manip",
        description="Model, simulate and analyse a helicopter carrying a 7-DoF LWR arm.",
        epilog="Bad input: one line on stderr naming the option or field, exit code 2. SIGINT/SIGTERM: a "
        "mission or campaign stops and writes what it has (exit 130/143).",
    )
    commands = parser.add_subparsers(dest="command", required=True)
    diagrams = _command(
        commands, "diagrams", "draw every named diagram configuration of diagrams/ as SVG", _cmd_diagrams
    )
    diagrams.add_argument("--out", default="diagrams", help="output folder (default: diagrams; SVGs replaced by name)")
    _add_hover_command(commands)
    _add_mission_command(commands)
    _add_campaign_command(commands)
    _add_faults_command(commands)
    _add_bench_command(commands)
    _add_docs_command(commands)
    _add_analyze_commands(commands)
    return parser


def _signal_exit_code(name: str | None) -> int:
    """128 + the signal's number (130 SIGINT, 143 SIGTERM), the shells' convention."""
    return 128 + int(getattr(signal, name)) if name else 130


class _Interruption:
    """SIGINT and SIGTERM while a command runs. A mission or campaign (``graceful``) gets a
    flag that its simulation checks (``reason()``: the signal's name, or None) and then
    writes what it has; a second signal, or any signal to another command, raises
    KeyboardInterrupt at once (atomic writes leave no half-written file)."""

    def __init__(self, graceful: bool):
        self._graceful, self._signal = graceful, None

    def reason(self) -> str | None:
        return self._signal

    def _handle(self, signum, frame):
        first = self._signal is None
        self._signal = signal.Signals(signum).name
        if not (first and self._graceful):
            raise KeyboardInterrupt(self._signal)

    @contextlib.contextmanager
    def installed(self):
        if threading.current_thread() is not threading.main_thread():
            yield self  # signal handlers can only be set from the main thread
            return
        previous = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}
        for number in previous:
            signal.signal(number, self._handle)
        try:
            yield self
        finally:
            for number, handler in previous.items():
                signal.signal(number, handler)


def main(argv: list[str] | None = None) -> int:
    """The command line. Bad input: one line "PROG: error: ..." on stderr and exit code 2
    (argparse's own errors raise SystemExit(2) with the same one line)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = make_parser().parse_args(argv)
    interruption = _Interruption(graceful=args.run in (_cmd_mission, _cmd_campaign))
    args.stop = interruption.reason
    status = "failed"
    with interruption.installed():
        try:
            code = args.run(args)
            status = "interrupted" if interruption.reason() else "completed"
            return code
        except ConfigError as error:
            print(f"{args.prog}: error: {error}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            status = "interrupted"
            name = interruption.reason() or "SIGINT"
            out = getattr(args, "out_dir", None)
            print(
                f"{args.prog}: interrupted by {name}" + (f"; the files written so far are in {out}" if out else ""),
                file=sys.stderr,
            )
            return _signal_exit_code(name)
        except OSError as error:  # writing the results (the folder was checked first: a full disk, say)
            where = f"{error.filename}: " if error.filename else ""
            print(f"{args.prog}: error: {where}{error.strerror or error}", file=sys.stderr)
            return 1
        finally:
            _close_out_dir(args, argv, status)


def _close_out_dir(args: argparse.Namespace, argv: list[str], status: str) -> None:
    """Lists the run's files in its manifest.json; a folder the run created and left empty
    (it failed before writing) is removed."""
    out = getattr(args, "out_dir", None)
    if out is None or not out.is_dir():
        return
    if not any(out.iterdir()):
        if args.out_dir_created:
            out.rmdir()
        return
    with contextlib.suppress(OSError):  # the run's own error, if it could not write, was reported
        write_manifest(out, argv=argv, status=status, before=args.out_files_before)


if __name__ == "__main__":
    sys.exit(main())
