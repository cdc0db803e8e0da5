"""The benchmark (``aerial-manip bench``): ``run_bench`` measures and returns every figure
and writes ``bench.json``."""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
from importlib.util import find_spec
from pathlib import Path

import numpy as np
from pydrake.geometry import StartMeshcat

from aerial_manip.bench.costs import mission_step_costs
from aerial_manip.bench.integrators import STUDY_DEFAULT_CASE, hover_default_accuracy, hover_integrator_study
from aerial_manip.bench.pool import pooled_kv_sweep
from aerial_manip.bench.reference import over_reference, python_crossing_us, reference_rtf
from aerial_manip.bench.soak import SOAK_S, soak
from aerial_manip.core.config import ConfigError, Scenario
from aerial_manip.core.machine import measured_on
from aerial_manip.core.timing import stats as _stats
from aerial_manip.core.timing import timed as _timed
from aerial_manip.loops.hover.diagram import make_hover_diagram
from aerial_manip.loops.hover.simulate import simulate_hover
from aerial_manip.loops.hover.trim import linearize_hover, trim_and_linearize
from aerial_manip.loops.mission.diagram import make_mission_diagram
from aerial_manip.loops.mission.run import simulate_mission
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.report.results import write_json_atomic
from aerial_manip.studies.crossval.planar_scipy import planar_crossval
from aerial_manip.studies.mission_summary import mission_summary
from aerial_manip.studies.sweeps import kv_eigenvalues


def _hover_figures(scenario, hover_s: float, repeat: int):
    """(real-time factor stats, Linearize ms stats, the linearisation, the hover diagram, its
    trim) of the trimmed hover closed loop of ``scenario``."""
    hover = make_hover_diagram(scenario)
    result = trim_and_linearize(hover)
    if not result.converged:
        raise RuntimeError(
            f"bench: the {scenario.coupling!r} hover has no equilibrium (max |xdot| {result.trim.residual:.1e})"
        )
    times, _ = _timed(lambda: simulate_hover(hover, result.trim.context, hover_s), repeat)
    rtf = _stats([hover_s / t for t in times])
    times, _ = _timed(lambda: linearize_hover(hover, result.trim), repeat)
    return rtf, _stats([1e3 * t for t in times]), result.linear, hover, result.trim


# A fresh process's start of a mission: the imports, the first build (numba loading its
# cached kernels), the first millisecond flown (what a campaign worker pays once).
_COLD_START = """
import json, time
start = time.perf_counter()
from aerial_manip.loops.mission.diagram import make_mission_diagram
from aerial_manip.loops.mission.run import simulate_mission
from aerial_manip.loops.mission.scenario import MissionScenario
imported = time.perf_counter()
md = make_mission_diagram(MissionScenario(duration_s=0.001))
built = time.perf_counter()
simulate_mission(md)
flown = time.perf_counter()
print(json.dumps(dict(import_s=imported - start, first_build_s=built - imported, first_step_s=flown - built)))
"""


def mission_fixed_cost(md, run, scenario: MissionScenario, repeat: int) -> dict:
    """What a mission costs beside its simulation, s: a fresh process's start
    (``_COLD_START``, once per campaign worker), and in a warm process the build of the
    diagram and the summary of a run (``md``, ``run``: a flown mission of ``scenario``),
    each run's."""
    cold = json.loads(
        subprocess.run([sys.executable, "-c", _COLD_START], check=True, capture_output=True, text=True).stdout
    )
    builds, _ = _timed(lambda: make_mission_diagram(scenario), repeat)
    summaries, _ = _timed(lambda: mission_summary(md, run), repeat)
    return dict(**cold, build_s=_stats(builds), summary_s=_stats(summaries))


def replay_overhead(horizon_s: float, repeat: int) -> dict:
    """The mission's simulation wall time with the Meshcat replay recording (as
    ``run_mission(replay=True)`` runs it) against without, over ``horizon_s``; the runs
    alternate so that the machine's load falls on both alike. ``replay_overhead``: the
    ratio of the medians − 1 (target ≤ 0.10); publishing the recording afterwards is
    timed apart (``publish_s``). Each diagram is built once: a run starts from a fresh
    context (``simulate_mission``), so a repeat flies the same mission bit for bit."""
    meshcat = StartMeshcat()
    plain_md = make_mission_diagram(MissionScenario(duration_s=horizon_s))
    recorded_md = make_mission_diagram(MissionScenario(duration_s=horizon_s), meshcat=meshcat)
    plain, recorded, publish = [], [], []
    for _ in range(repeat):
        run = simulate_mission(plain_md)
        plain.append(run.wall_time_s)
        meshcat.DeleteRecording()
        start = time.perf_counter()
        run = simulate_mission(recorded_md, meshcat=meshcat)
        recorded.append(run.wall_time_s)
        publish.append(time.perf_counter() - start - run.wall_time_s)
    plain_stats, recorded_stats = _stats(plain), _stats(recorded)
    return dict(
        horizon_s=horizon_s,
        wall_s_without=plain_stats,
        wall_s_with=recorded_stats,
        publish_s=_stats(publish),
        replay_overhead=recorded_stats["median"] / plain_stats["median"] - 1.0,
    )


# Horizons (s, simulated) and sizes as (full bench, --quick). The quick bench is a smoke
# run of seconds: every stage runs and every figure is written, over horizons too short
# for its rates to mean much. The fixed-step reference's rate does not depend on its
# horizon; the study's 5 s hold the step's transient (rise and overshoot) at a third of
# the 10 s cost on this machine.
HOVER_S = (10.0, 0.5)
KV_POINTS = (200, 4)
MISSION_S = (MissionScenario().duration_s, 0.5)
REFERENCE_S = (10.0, 0.2)
REPLAY_S = (5.0, 0.2)
STUDY_S = 5.0
# The quick bench's check of the default hover integrator after a step (the full bench
# reads it off the integrator study's default case), s: the step's first 0.3 s hold its
# largest attitude deviation.
QUICK_ACCURACY_S = 0.3
# The mission's cost by system is profiled over this much of it (full / quick), s: the
# hook slows the run ~4×, and the first half second already runs every 1 kHz system.
STEP_COSTS_S = (6.0, 0.5)


def _reference_ratios(result: dict) -> dict:
    """Every real-time factor of ``result`` as a ratio (of medians) to the reference
    workload on the same plant type and airframe: the mission (discrete 1 ms) to
    ``discrete_1ms``, the continuous hovers to ``continuous_rk2_1ms``, the study's
    discrete hovers to ``discrete_1ms``; main–tail throughout."""
    reference = result["reference_rtf"]["main_tail"]
    ratios = dict(
        mission_over_reference=over_reference(result["mission_rtf"], reference["discrete_1ms"]),
        hover_over_reference=over_reference(result["hover_rtf"], reference["continuous_rk2_1ms"]),
        hover_coupling_full_over_reference=over_reference(
            result["hover_rtf_coupling_full"], reference["continuous_rk2_1ms"]
        ),
    )
    study = result.get("hover_integrators")
    if study is not None:
        for name, case in study["cases"].items():
            base = reference["discrete_1ms" if name.startswith("discrete") else "continuous_rk2_1ms"]
            case["over_reference"] = case["rtf"] / base["median"]
    soak_figures = result.get("soak")
    if soak_figures is not None:
        soak_figures["over_reference"] = soak_figures["rtf"] / reference["discrete_1ms"]["median"]
    return ratios


def bench_stages(*, quick: bool, soak: bool, mujoco: bool) -> list[str]:
    """The bench's stages in the order it runs them (what its progress reports)."""
    return [
        "hover",
        "hover, coupling full",
        "k_v sweep",
        "mission",
        "planar cross-check",
        *(["MuJoCo cross-check"] if mujoco else []),
        "mission cost by system",
        "reference workload",
        "replay overhead",
        "hover accuracy" if quick else "hover integrator study",
        *(["soak"] if soak else []),
    ]


def _stage_reporter(stages: list[str], progress):
    """``stage(name)``: tells ``progress(done, total, name)`` that ``name`` starts (the stages
    before it are done); ``stage(None)``: all are done."""

    def stage(name: str | None) -> None:
        if progress is not None:
            progress(len(stages) if name is None else stages.index(name), len(stages), name or "done")

    return stage


def speed_figures(result: dict, *, quick: bool, repeat: int, soak_s: float | None, stage=None, hover=None) -> dict:
    """The figures of issue 13 added to a bench ``result`` (its hover and mission RTFs
    measured): the reference workload, the replay overhead, and in the full bench the hover
    integrator study and (``soak_s`` not None) the soak; with the ratios to the reference.
    ``stage(name)`` (``_stage_reporter``) as each starts. ``hover``: (the default hover
    diagram, its trim), already built, for the quick bench's accuracy check."""
    stage = stage if stage is not None else (lambda name: None)
    stage("reference workload")
    figures = dict(reference_rtf=reference_rtf(REFERENCE_S[quick], repeat), reference_seconds=REFERENCE_S[quick])
    crossing = python_crossing_us(REFERENCE_S[quick], repeat)
    # The ratio the mission could reach if its Python systems computed nothing: the
    # reference step plus one crossing per callback of the mission's step.
    callbacks = result["mission_step_costs"]["python_callbacks_per_step"]
    crossing["mission_callbacks_per_step"] = callbacks
    crossing["mission_floor_over_reference"] = crossing["reference_step_us"] / (
        crossing["reference_step_us"] + callbacks * crossing["crossing_us"]
    )
    figures["python_crossing"] = crossing
    stage("replay overhead")
    figures["replay"] = replay_overhead(REPLAY_S[quick], repeat)
    if quick:
        stage("hover accuracy")
        figures["hover_accuracy"] = hover_default_accuracy(QUICK_ACCURACY_S, hover=hover)
    else:
        stage("hover integrator study")
        study = hover_integrator_study(STUDY_S)
        default = study["cases"][STUDY_DEFAULT_CASE]
        figures.update(
            hover_integrators=study,
            hover_accuracy=dict(
                horizon_s=STUDY_S,
                max_position_dev_m=default["max_position_dev_m"],
                max_attitude_dev_rad=default["max_attitude_dev_rad"],
            ),
        )
    if soak_s is not None:
        stage("soak")
        figures["soak"] = soak(soak_s)
    figures.update(_reference_ratios({**result, **figures}))
    return figures


def run_bench(*, quick: bool = False, repeat: int = 3, out=None, soak_s: float | None = SOAK_S, progress=None) -> dict:
    """Measures the hover, the linearisation, the k_v sweep, the mission and (``speed_figures``)
    the reference workload, the replay overhead, the hover's integrators and the soak
    (``soak_s`` of simulated hover; None or ``quick``: no soak). ``progress(done, total,
    stage)`` as each stage of ``bench_stages`` starts, and once more when all are done."""
    if repeat < 3:
        raise ConfigError(f"--repeat: a min and a median need at least 3 runs, got {repeat}")
    soak_s = None if quick else soak_s
    with_mujoco = find_spec("mujoco") is not None  # the optional extra ``bench``
    stage = _stage_reporter(bench_stages(quick=quick, soak=soak_s is not None, mujoco=with_mujoco), progress)
    hover_s = HOVER_S[quick]
    stage("hover")
    hover_rtf, linearize, linear, hover, trim = _hover_figures(Scenario(), hover_s, repeat)
    # The same with the arm under the impedance controller and C (coupling "full").
    stage("hover, coupling full")
    hover_rtf_full, linearize_full, *_ = _hover_figures(Scenario(coupling="full"), hover_s, repeat)
    stage("k_v sweep")
    points = KV_POINTS[quick]
    values = np.linspace(0.2, 8.0, points)
    times, _ = _timed(lambda: kv_eigenvalues(Scenario(), values), repeat)
    kv_serial = _stats(times)
    kv_pool, pool_start_s = pooled_kv_sweep(values, repeat, warm=quick)
    mission_s = MISSION_S[quick]
    stage("mission")
    rtfs, wall = [], []
    mission = MissionScenario(duration_s=mission_s)
    md = make_mission_diagram(mission)  # each run from a fresh context
    for _ in range(repeat):
        run = simulate_mission(md)
        rtfs.append(run.sim_time_s / run.wall_time_s)
        wall.append(run.wall_time_s)
    fixed_cost = mission_fixed_cost(md, run, mission, repeat)
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    # Cross-validation: the planar Section II model against plain SciPy; the plant and a
    # closed-loop hover against MuJoCo (optional extra ``bench``).
    stage("planar cross-check")
    scipy_planar = planar_crossval(quick=quick, repeat=repeat)
    if not with_mujoco:
        mujoco = dict(skipped="mujoco not installed; pip install 'aerial-manip[bench]'")
    else:  # imported only where MuJoCo is
        stage("MuJoCo cross-check")
        from aerial_manip.studies.crossval.mujoco_compare import mujoco_crossval

        mujoco = mujoco_crossval(quick=quick, repeat=repeat)
    stage("mission cost by system")
    step_costs = mission_step_costs(STEP_COSTS_S[quick])

    result = dict(
        quick=quick,
        repeat=repeat,
        hover_rtf=hover_rtf,
        hover_seconds=hover_s,
        linearize_ms=linearize,
        linearize_states=int(linear.A().shape[0]),
        hover_rtf_coupling_full=hover_rtf_full,
        linearize_ms_coupling_full=linearize_full,
        kv_sweep_s=dict(
            points=points,
            serial=kv_serial,
            process_pool=kv_pool,
            pool_started_per_run=not quick,
            pool_start_s=pool_start_s,
            speedup=kv_serial["median"] / kv_pool["median"] if kv_pool["median"] > 0 else None,
        ),
        mission_seconds=mission_s,
        mission_rtf=_stats(rtfs),
        mission_wall_s=_stats(wall),
        mission_step_costs=step_costs,
        mission_fixed_cost=fixed_cost,
        peak_rss_mb=float(rss_mb),
        scipy_planar=scipy_planar,
        mujoco=mujoco,
        # The date, the machine, its load averages at the end (the rates mean little under load), the versions.
        **measured_on(),
    )
    result.update(speed_figures(result, quick=quick, repeat=repeat, soak_s=soak_s, stage=stage, hover=(hover, trim)))
    stage(None)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        write_json_atomic(out / "bench.json", result)
    return result
