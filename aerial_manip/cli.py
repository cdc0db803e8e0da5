"""The ``aerial-manip`` command line."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .config import (AIRFRAMES, COUPLINGS, DECOUPLING_ROTOR_MODELS, DECOUPLINGS, ROTOR_MODELS, TURBULENCE_W20_KT,
                     ConfigError)

# --turbulence: off, or the intensity of an enabled turbulence section.
TURBULENCE_CHOICES = ("off", *TURBULENCE_W20_KT)


def _cmd_diagrams(args: argparse.Namespace) -> int:
    from .diagrams import diagram_specs
    from .export import to_svg

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for spec in diagram_specs():
        svg = to_svg(spec.build(), max_depth=spec.max_depth)
        path = out / f"{spec.name}.svg"
        path.write_text(svg)
        print(f"wrote {path}")
    return 0


def _default_out(kind: str) -> Path:
    import datetime
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("results") / f"{kind}-{stamp}"


def _scenario_from_args(args: argparse.Namespace):
    """The scenario file (or the defaults) with the command-line overrides applied."""
    import dataclasses

    from .config import Scenario, load_scenario
    scenario = load_scenario(filename=args.config) if args.config else Scenario()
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
            raise ConfigError("--compensator: the coupling mode decides the compensator "
                              "(dynamic and full use C); give one or the other")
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


def _parse_vector(text: str, name: str, size: int = 3):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ConfigError(f"{name}: expected {size} comma-separated numbers, got {text!r}") from None
    if len(values) != size:
        raise ConfigError(f"{name}: expected {size} comma-separated numbers, got {text!r}")
    return values


def _cmd_hover(args: argparse.Namespace) -> int:
    import json

    from .hover import hover_study
    scenario = _scenario_from_args(args)
    if args.duration <= 0:
        raise ConfigError(f"--duration: must be > 0 s, got {args.duration}")
    ee_target = None
    if args.ee_target is not None:
        if scenario.coupling == "none":
            raise ConfigError("--ee-target: needs a coupling mode (--coupling), the joint hold has no target")
        ee_target = _parse_vector(args.ee_target, "--ee-target")
    step = args.step_m if args.step_m is not None else (2.0 if scenario.coupling == "none" else 0.0)
    out = Path(args.out) if args.out else _default_out("hover")
    summary = hover_study(scenario, step_m=step, duration_s=args.duration, ee_target_W=ee_target, out=out)
    keys = ["equilibrium_residual", "max_real_part", "cross_coupling_ratio", "position_error_final_m",
            "settling_time_s", "overshoot_percent", "helicopter_position_deviation_rms_m",
            "max_joint_torque_Nm", "diverged", "wall_time_s"]
    keys += [k for k in ("ee_position_error_rms_m", "ee_position_error_max_m", "cog_plane_distance_rms_m")
             if k in summary]
    print(json.dumps({k: summary[k] for k in keys}, indent=2))
    if not summary["trim_converged"]:
        print(f"aerial-manip: hover: no equilibrium found (max |xdot| = {summary['equilibrium_residual']:.2e} "
              "at the best point); simulated from there, no eigenvalues", file=sys.stderr)
    if summary["diverged"]:
        print(f"aerial-manip: hover {summary['divergence']}", file=sys.stderr)
    print(f"results in {out}")
    return 0


def _executor(args: argparse.Namespace):
    """A Dask cluster's executor (``--scheduler``), a process pool (``--workers`` > 1) or None."""
    if getattr(args, "scheduler", None):
        try:
            from distributed import Client
        except ImportError:
            raise ConfigError("--scheduler: needs dask.distributed (pip install 'aerial-manip[dask]')") from None
        return Client(args.scheduler).get_executor()
    if getattr(args, "workers", 1) and args.workers > 1:
        from .analysis.parallel import make_executor
        return make_executor("process", max_workers=args.workers)
    return None


class _executor_scope:
    """``with _executor_scope(args) as executor``: shuts a process pool down afterwards."""

    def __init__(self, args):
        self._executor = _executor(args)

    def __enter__(self):
        return self._executor

    def __exit__(self, *exc):
        if hasattr(self._executor, "shutdown"):
            self._executor.shutdown()
        return False


def _write_json(out: Path, summary: dict) -> None:
    import json
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))


def _cmd_analyze_energy(args: argparse.Namespace) -> int:
    from .analysis.energy import EnergyStudyConfig, energy_study, format_energy_table, write_energy_summary
    from .plotting import plot_energy_study
    out = Path(args.out) if args.out else _default_out("energy")
    options = {}
    if args.duration:
        options["duration"] = args.duration
    if args.models:
        options["models"] = tuple(args.models.split(","))
    try:
        if args.kv_multiples:
            options["k_v"] = tuple(float(v) for v in args.kv_multiples.split(","))
        config = EnergyStudyConfig(**options)
    except ValueError as error:
        raise ConfigError(str(error)) from None
    with _executor_scope(args) as executor:
        result = energy_study(config, executor=executor)
    out.mkdir(parents=True, exist_ok=True)
    plot_energy_study(result, out)
    write_energy_summary(result, out)
    for model in result["models"]:
        print(f"{model} equations (linear stability limit k_v = "
              f"{result['stability_limit_k_v'][model]:.4g} 1/s):")
        print(format_energy_table(result, model))
    print(f"results in {out}")
    return 0


def _cmd_analyze_eigen(args: argparse.Namespace) -> int:
    from .analysis.eigen import eigen_study
    from .plotting import plot_eigenvalues
    scenario = _scenario_from_args(args)
    scenario.disturbance.enabled = False  # eigenvalues of the undisturbed hover
    out = Path(args.out) if args.out else _default_out("eigen")
    airframes = [args.airframe] if args.airframe else ["main_tail", "flettner"]
    couplings = [args.coupling] if args.coupling else list(COUPLINGS)
    with _executor_scope(args) as executor:
        result = eigen_study(scenario, airframes=airframes, couplings=couplings,
                             decouplings=[args.decoupling] if args.decoupling else ["D"], executor=executor)
    out.mkdir(parents=True, exist_ok=True)
    control = scenario.helicopter_control
    block = args.decoupling or "D"
    inverted = scenario.rotor.model if control.decoupling_rotor_model == "same" else "lumped"
    print(f"rotor: {scenario.rotor.model}; "
          + ("no decoupling block" if block == "none" else f"block {block} inverts the {inverted} rotor")
          + (", with compensator C" if control.compensator else ""))
    for case in result["cases"]:
        name = f"{case['airframe']}_{case['coupling']}"
        if not case["trim_converged"]:
            print(f"{name:28s} no equilibrium (max |xdot| {case['equilibrium_residual']:.1e})")
            continue
        plot_eigenvalues([complex(*m["eigenvalue"]) for m in case["modes"]], out / f"eigenvalues_{name}.png",
                         f"slowest hover eigenvalues: {name}")
        cycle = case["phase_cycle"]
        print(f"{name:28s} max Re λ = {case['max_real_part']:+.4f} 1/s"
              + (f"   phase-cycle mode λ = {cycle['eigenvalue'][0]:+.3f} ± {abs(cycle['eigenvalue'][1]):.3f}j 1/s, "
                 f"{cycle['frequency_hz']:.3f} Hz, ζ = {cycle['damping_ratio']:.3f}"
                 if cycle else "   no phase-cycle mode"))
    _write_json(out, result)
    print(f"results in {out}")
    return 0


def _cmd_analyze_sweep(args: argparse.Namespace) -> int:
    import numpy as np

    from .analysis.sweeps import kv_eigenvalues, sweep
    from .plotting import plot_root_locus, plot_sweep
    scenario = _scenario_from_args(args)
    out = Path(args.out) if args.out else _default_out(f"sweep-{args.parameter}")
    if args.map:
        from .analysis.sweeps import stability_map
        from .plotting import plot_stability_map
        parameter_y, low_y, high_y, count_y = args.map[0], *map(float, args.map[1:])
        if not (count_y >= 2 and high_y > low_y):
            raise ConfigError(f"--map: expected PARAMETER LOW HIGH COUNT with HIGH > LOW and COUNT >= 2, got {args.map}")
        low, high, count = args.range
        with _executor_scope(args) as executor:
            result = stability_map(scenario, args.parameter, np.linspace(low, high, int(count)), parameter_y,
                                   np.linspace(low_y, high_y, int(count_y)), executor=executor)
        out.mkdir(parents=True, exist_ok=True)
        plot_stability_map(result, out / "stability_map.png")
        _write_json(out, result)
        print(f"stability map {args.parameter} × {parameter_y}: results in {out}")
        return 0
    low, high, count = args.range
    if not (count >= 2 and high > low):
        raise ConfigError(f"--range: expected LOW HIGH COUNT with HIGH > LOW and COUNT >= 2, got {args.range}")
    values = np.linspace(low, high, int(count))
    if args.parameter == "k_v":
        # Exact: the hover loop is affine in k_v (see analysis.sweeps.kv_eigenvalues).
        eigenvalue_sets = kv_eigenvalues(scenario, values)
        result = dict(parameter="k_v", values=values.tolist(),
                      max_real_part=[float(e.real.max()) for e in eigenvalue_sets])
    else:
        with _executor_scope(args) as executor:
            result = sweep(scenario, args.parameter, values, executor=executor)
        eigenvalue_sets = None
    out.mkdir(parents=True, exist_ok=True)
    plot_sweep(result, out / "max_real_part.png")
    if eigenvalue_sets is not None:
        plot_root_locus(values, eigenvalue_sets, out / "root_locus.png", "k_v (1/s)")
    _write_json(out, result)
    unstable = [v for v, r in zip(result["values"], result["max_real_part"]) if not r < 0]
    print(f"{args.parameter}: {len(values)} values, unstable at {len(unstable)}"
          + (f" (from {min(unstable):g})" if unstable else ""))
    print(f"results in {out}")
    return 0


def _cmd_analyze_robustness(args: argparse.Namespace) -> int:
    from .analysis.robustness import RobustnessConfig, robustness_study
    from .plotting import plot_robustness
    scenario = _scenario_from_args(args)
    out = Path(args.out) if args.out else _default_out("robustness")
    config = RobustnessConfig(levels=[float(v) for v in args.levels.split(",")], samples=args.samples,
                              seed=args.seed, airframe=scenario.airframe.name)
    with _executor_scope(args) as executor:
        summary = robustness_study(config, scenario, executor=executor)
    out.mkdir(parents=True, exist_ok=True)
    plot_robustness(summary, out / "robustness.png")
    _write_json(out, summary)
    for variant, levels in summary["variants"].items():
        for level, case in levels.items():
            print(f"{variant:9s} ±{float(level) * 100:4.1f} %: fraction stable {case['fraction_stable']:.2f}, "
                  f"worst max Re λ {case['worst_max_real_part']:+.4f} 1/s ({len(case['samples'])} samples)")
    print(f"results in {out}")
    return 0


def _mission_from_args(args: argparse.Namespace):
    """The mission file (or the defaults) with the command-line overrides applied."""
    from .config import load_scenario
    from .mission import MissionScenario
    mission = load_scenario(filename=args.config, schema=MissionScenario) if args.config else MissionScenario()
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

    from .mission import run_mission
    mission = _mission_from_args(args)
    out = Path(args.out) if args.out else _default_out("mission")

    def progress(t, total, phase):
        width = 30
        done = int(width * min(t / total, 1.0))
        print(f"\r[{'#' * done}{'.' * (width - done)}] t = {t:5.1f} s  {phase:12s}", end="", file=sys.stderr,
              flush=True)

    summary = run_mission(mission, out, replay=args.replay, progress=progress)
    print(file=sys.stderr)
    keys = ("completed", "grasped", "pole_extracted", "max_interaction_force_N", "ee_tracking_error_rms_m",
            "helicopter_position_deviation_rms_m", "cog_deviation_rms_m", "sim_time_s", "wall_time_s",
            "real_time_factor")
    print(json.dumps({k: summary[k] for k in keys}, indent=2))
    print("phases: " + " → ".join(f"{p['name']} ({p['t_start']:.1f} s)" for p in summary["phases"]))
    if summary["divergence"]:
        print(f"aerial-manip: mission diverged: {summary['divergence']}", file=sys.stderr)
    elif summary["abort_reason"]:
        print(f"aerial-manip: mission aborted: {summary['abort_reason']}", file=sys.stderr)
    print(f"results in {out}")
    return 0


def _campaign_from_args(args: argparse.Namespace):
    """The campaign file (or the defaults) with the command-line overrides applied."""
    from .analysis.campaign import CampaignConfig, load_campaign
    config = load_campaign(filename=args.config) if args.config else CampaignConfig()
    if args.runs is not None:
        config.runs = args.runs
    if args.seed is not None:
        config.seed = args.seed
    if args.duration is not None:
        config.mission.duration_s = args.duration
    if args.couplings:
        config.variants = {name: {"scenario": {"coupling": name}} for name in args.couplings.split(",")}
    return config.validate()


def _cmd_campaign(args: argparse.Namespace) -> int:
    import json

    from .analysis.campaign import outcome, run_campaign
    config = _campaign_from_args(args)
    out = Path(args.out) if args.out else _default_out("campaign")
    start = time.perf_counter()

    def progress(done, total, row):
        width = 30
        filled = int(width * done / total)
        elapsed = time.perf_counter() - start
        eta = elapsed / done * (total - done)
        print(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} runs  {elapsed:6.0f} s, "
              f"~{eta:5.0f} s left  last: {row['variant']} #{row['run']} {outcome(row)[:40]:40s}", end="",
              file=sys.stderr, flush=True)

    with _executor_scope(args) as executor:
        summary = run_campaign(config, out, executor=executor, progress=progress)
    print(file=sys.stderr)
    table = {name: dict(success_rate=v["success_rate"], wilson95=v["success_rate_wilson95"], outcomes=v["outcomes"])
             for name, v in summary["variants"].items()}
    print(json.dumps(table, indent=2))
    print(f"{sum(v['runs'] for v in summary['variants'].values())} runs in {summary['wall_time_s']:.0f} s; "
          f"results in {out}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import format_bench, format_soak, run_bench, run_soak
    out = Path(args.out) if args.out else _default_out("bench")
    if args.soak:
        print(format_soak(run_soak(out=out)))
        return 0
    result = run_bench(quick=args.quick, repeat=args.repeat, out=out)
    print(format_bench(result))
    print(f"results in {out}")
    return 0


def _add_rotor_arguments(parser) -> None:
    parser.add_argument("--rotor", choices=ROTOR_MODELS,
                        help="rotor model: lumped (gyroscope + torque lag) or flapping (tip-path planes)")
    parser.add_argument("--decoupling-rotor", choices=DECOUPLING_ROTOR_MODELS,
                        help="the rotor block D inverts: same as --rotor (default), or lumped")


def _add_hover_command(commands) -> None:
    hover = commands.add_parser(
        "hover", help="trim, linearise and simulate a position step of the hovering closed loop")
    hover.add_argument("--config", help="scenario YAML overlay")
    hover.add_argument("--airframe", choices=AIRFRAMES)
    hover.add_argument("--decoupling", choices=DECOUPLINGS, help="block D of Fig. 4")
    _add_rotor_arguments(hover)
    hover.add_argument("--compensator", action=argparse.BooleanOptionalAction, default=None,
                       help="compensator C (F/T wrench fed to the rotor torques)")
    hover.add_argument("--kv", type=float, help="outer velocity gain k_v (1/s)")
    hover.add_argument("--coupling", choices=[c for c in COUPLINGS if c != "none"],
                       help="run the Cartesian impedance arm controller in this coupling mode")
    hover.add_argument("--ee-target", help="end-effector target x,y,z in W (m; coupling modes)")
    hover.add_argument("--disturbance", action=argparse.BooleanOptionalAction, default=None,
                       help="lateral gust + target sway (default: on with --coupling)")
    hover.add_argument("--turbulence", choices=TURBULENCE_CHOICES,
                       help="Dryden turbulence and its loads (MIL-F-8785C intensity; default: the config's)")
    hover.add_argument("--step-m", type=float, default=None,
                       help="position step along x (m; default 2, or 0 with --coupling)")
    hover.add_argument("--duration", type=float, default=15.0, help="simulated time (s)")
    hover.add_argument("--out", help="output folder (default: results/hover-TIME)")
    hover.set_defaults(run=_cmd_hover)


def _add_mission_command(commands) -> None:
    mission = commands.add_parser("mission", help="the grasp-and-pull mission of the paper's sec. V")
    mission.add_argument("--config", help="mission YAML overlay (MissionScenario)")
    mission.add_argument("--airframe", choices=AIRFRAMES)
    mission.add_argument("--coupling", choices=[c for c in COUPLINGS if c != "none"])
    mission.add_argument("--seed", type=int, help="seed of every sensor's noise")
    mission.add_argument("--duration", type=float, help="simulated time limit (s; default 120)")
    mission.add_argument("--turbulence", choices=TURBULENCE_CHOICES,
                         help="Dryden turbulence and its loads (MIL-F-8785C intensity; default: the config's)")
    mission.add_argument("--replay", action=argparse.BooleanOptionalAction, default=True,
                         help="write replay.html, a Meshcat recording (default: on)")
    mission.add_argument("--out", help="output folder (default: results/mission-TIME)")
    mission.set_defaults(run=_cmd_mission)


def _add_campaign_command(commands) -> None:
    campaign = commands.add_parser(
        "campaign", help="Monte-Carlo missions: seeds and sampled uncertainties, success rates (runs.csv)")
    campaign.add_argument("--config", help="campaign YAML (runs, seed, mission, variants, uncertainty)")
    campaign.add_argument("--runs", type=int, help="missions per variant (default: the file's, or 100)")
    campaign.add_argument("--seed", type=int, help="the campaign's seed (default 0)")
    campaign.add_argument("--duration", type=float, help="every mission's simulated time limit (s)")
    campaign.add_argument("--couplings", help="variants: comma-separated coupling modes (replaces the file's)")
    campaign.add_argument("--workers", type=int, default=1, help="local worker processes")
    campaign.add_argument("--scheduler", help="Dask scheduler address (runs the missions there)")
    campaign.add_argument("--out", help="output folder (default: results/campaign-TIME)")
    campaign.set_defaults(run=_cmd_campaign)


def _add_bench_command(commands) -> None:
    bench = commands.add_parser("bench", help="speed and memory figures (bench.json)")
    bench.add_argument("--quick", action="store_true", help="short runs (for CI)")
    bench.add_argument("--repeat", type=int, default=3, help="runs per figure, >= 3 (min and median)")
    bench.add_argument("--soak", action="store_true",
                       help="only the soak: a 10-minute disturbed hover, bounded, flat memory, bit-identical logs")
    bench.add_argument("--out", help="output folder (default: results/bench-TIME)")
    bench.set_defaults(run=_cmd_bench)


def _add_analyze_commands(commands) -> None:
    analyze = commands.add_parser("analyze", help="stability studies (paper secs. II–IV)")
    studies = analyze.add_subparsers(dest="study", required=True)

    def study_parser(name, help_text, run):
        study = studies.add_parser(name, help=help_text)
        study.add_argument("--config", help="scenario YAML overlay")
        study.add_argument("--out", help=f"output folder (default: results/{name}-TIME)")
        study.add_argument("--workers", type=int, default=1, help="local worker processes")
        study.add_argument("--scheduler", help="Dask scheduler address (runs the cases there)")
        study.set_defaults(run=run)
        return study

    energy = study_parser("energy", "condition (10): energy flow H between helicopter and arm vs k_v",
                          _cmd_analyze_energy)
    energy.add_argument("--duration", type=float, help="simulated time per run (s; default 20)")
    energy.add_argument("--kv-multiples", help="k_v values as multiples of the eq. (10) bound, comma-separated")
    energy.add_argument("--models", help="equations of motion, comma-separated from paper,exact (default: both)")
    eigen = study_parser("eigen", "hover eigenvalues per airframe × coupling mode", _cmd_analyze_eigen)
    eigen.add_argument("--airframe", choices=AIRFRAMES)
    eigen.add_argument("--coupling", choices=COUPLINGS)
    eigen.add_argument("--decoupling", choices=DECOUPLINGS, help="block D of Fig. 4 (default D)")
    eigen.add_argument("--compensator", action=argparse.BooleanOptionalAction, default=None,
                       help="compensator C (with --coupling none; the other modes decide it)")
    _add_rotor_arguments(eigen)
    sweep = study_parser("sweep", "max real eigenvalue over a gain or bandwidth", _cmd_analyze_sweep)
    sweep.add_argument("--parameter", choices=["k_v", "k_q", "k_u", "f_bw", "q2", "q4"], default="k_v")
    sweep.add_argument("--map", nargs=4, metavar=("PARAMETER", "LOW", "HIGH", "COUNT"),
                       help="a second parameter: a 2-D stability map over --parameter × this")
    sweep.add_argument("--range", type=float, nargs=3, metavar=("LOW", "HIGH", "COUNT"),
                       default=[0.2, 8.0, 200])
    sweep.add_argument("--airframe", choices=AIRFRAMES)
    sweep.add_argument("--decoupling", choices=DECOUPLINGS)
    robustness = study_parser("robustness", "Monte-Carlo: D̃ alone vs D with C under parameter variation",
                              _cmd_analyze_robustness)
    robustness.add_argument("--samples", type=int, default=20)
    robustness.add_argument("--levels", default="0.05,0.10", help="relative variations, comma-separated")
    robustness.add_argument("--seed", type=int, default=1)
    robustness.add_argument("--airframe", choices=AIRFRAMES)


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="aerial-manip",
        description="Model, simulate and analyse a helicopter carrying a 7-DoF LWR arm.")
    commands = parser.add_subparsers(dest="command", required=True)
    diagrams = commands.add_parser(
        "diagrams", help="draw every named diagram configuration of diagrams/ as SVG")
    diagrams.add_argument("--out", default="diagrams", help="output folder (default: diagrams)")
    diagrams.set_defaults(run=_cmd_diagrams)
    _add_hover_command(commands)
    _add_mission_command(commands)
    _add_campaign_command(commands)
    _add_bench_command(commands)
    _add_analyze_commands(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    try:
        return args.run(args)
    except ConfigError as error:
        print(f"aerial-manip: configuration error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
