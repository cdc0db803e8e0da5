"""``aerial-manip bench``: speed and memory figures, measured in one process run.

Each timing is the min and median of ``repeat`` runs. Targets (issue 7, this machine):
hover_rtf ≥ 50, mission_rtf ≥ 10, linearize_ms ≤ 10, kv_sweep_s (serial) ≤ 5. The
figures are printed and written to ``bench.json``; no test asserts them.
"""

import os
import platform
import resource
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from .analysis.parallel import make_executor
from .analysis.sweeps import kv_eigenvalues
from .config import ConfigError, Scenario
from .crossval.planar_scipy import planar_crossval
from .hover import linearize_hover, make_hover_diagram, simulate_hover, trim_and_linearize
from .mission import MissionScenario, make_mission_diagram, simulate_mission
from .results import write_json_atomic
from .timing import stats as _stats
from .timing import timed as _timed


def _hover_figures(scenario, hover_s: float, repeat: int):
    """(real-time factor stats, Linearize ms stats, the linearisation) of the trimmed
    hover closed loop of ``scenario``."""
    hover = make_hover_diagram(scenario)
    result = trim_and_linearize(hover)
    if not result.converged:
        raise RuntimeError(f"bench: the {scenario.coupling!r} hover has no equilibrium "
                           f"(max |xdot| {result.trim.residual:.1e})")
    times, _ = _timed(lambda: simulate_hover(hover, result.trim.context, hover_s), repeat)
    rtf = _stats([hover_s / t for t in times])
    times, _ = _timed(lambda: linearize_hover(hover, result.trim), repeat)
    return rtf, _stats([1e3 * t for t in times]), result.linear


def run_bench(*, quick: bool = False, repeat: int = 3, out=None) -> dict:
    """Measures the hover, the linearisation, the k_v sweep and the mission."""
    if repeat < 3:
        raise ConfigError(f"--repeat: a min and a median need at least 3 runs, got {repeat}")
    hover_s = 2.0 if quick else 10.0
    hover_rtf, linearize, linear = _hover_figures(Scenario(), hover_s, repeat)
    # The same with the arm under the impedance controller and C (coupling "full").
    hover_rtf_full, linearize_full, _ = _hover_figures(Scenario(coupling="full"), hover_s, repeat)
    points = 20 if quick else 200
    values = np.linspace(0.2, 8.0, points)
    times, _ = _timed(lambda: kv_eigenvalues(Scenario(), values), repeat)
    kv_serial = _stats(times)

    def pooled():
        with make_executor("process", max_workers=2) as executor:
            return [f.result() for f in [executor.submit(kv_eigenvalues, Scenario(), chunk)
                                         for chunk in np.array_split(values, 2)]]
    times, _ = _timed(pooled, repeat)
    kv_pool = _stats(times)
    mission_s = 2.0 if quick else MissionScenario().duration_s
    rtfs, wall = [], []
    for _ in range(repeat):
        md = make_mission_diagram(MissionScenario(duration_s=mission_s))
        run = simulate_mission(md)
        rtfs.append(run.sim_time_s / run.wall_time_s)
        wall.append(run.wall_time_s)
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    # Cross-validation: the planar Section II model against plain SciPy; the plant and a
    # closed-loop hover against MuJoCo (optional extra ``bench``).
    scipy_planar = planar_crossval(quick=quick, repeat=repeat)
    try:
        # The optional extra ``bench`` (MuJoCo): imported only when it is there.
        from .crossval.mujoco_compare import mujoco_crossval
        mujoco = mujoco_crossval(quick=quick, repeat=repeat)
    except ImportError as error:
        mujoco = dict(skipped=f"mujoco not installed ({error}); pip install 'aerial-manip[bench]'")

    def maybe(name):
        try:
            return version(name)
        except PackageNotFoundError:  # not installed: reported as None
            return None

    result = dict(
        date=time.strftime("%Y-%m-%d"), quick=quick, repeat=repeat,
        hover_rtf=hover_rtf, hover_seconds=hover_s,
        linearize_ms=linearize, linearize_states=int(linear.A().shape[0]),
        hover_rtf_coupling_full=hover_rtf_full, linearize_ms_coupling_full=linearize_full,
        kv_sweep_s=dict(points=points, serial=kv_serial, process_pool=kv_pool,
                        speedup=kv_serial["median"] / kv_pool["median"] if kv_pool["median"] > 0 else None),
        mission_rtf=_stats(rtfs), mission_wall_s=_stats(wall),
        peak_rss_mb=float(rss_mb),
        versions=dict(drake=maybe("drake"), numpy=np.__version__, mujoco=maybe("mujoco"),
                      python=platform.python_version()),
        cpu_count=os.cpu_count(), scipy_planar=scipy_planar, mujoco=mujoco)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        write_json_atomic(out / "bench.json", result)
    return result


def format_bench(result: dict) -> str:
    rows = [("hover_rtf (10 s hover, continuous)", result["hover_rtf"], "≥ 50"),
            ("linearize_ms (%d states)" % result["linearize_states"], result["linearize_ms"], "≤ 10"),
            ("hover_rtf, coupling full (impedance + C)", result["hover_rtf_coupling_full"], ""),
            ("linearize_ms, coupling full", result["linearize_ms_coupling_full"], ""),
            ("kv_sweep_s serial (%d points)" % result["kv_sweep_s"]["points"], result["kv_sweep_s"]["serial"], "≤ 5"),
            ("kv_sweep_s process pool", result["kv_sweep_s"]["process_pool"], ""),
            ("mission_rtf (sampled, realistic sensors)", result["mission_rtf"], "≥ 10")]
    lines = [f"{'figure':44s} {'min':>10s} {'median':>10s}  target"]
    for name, stats, target in rows:
        lines.append(f"{name:44s} {stats['min']:10.3f} {stats['median']:10.3f}  {target}")
    lines.append(f"{'peak_rss_mb':44s} {result['peak_rss_mb']:10.1f}")
    planar = result["scipy_planar"]
    lines.append(f"SciPy planar model ({planar['horizon_s']:.0f} s): max deviation "
                 f"{planar['max_dev_overall']:.1e}, exact equations {planar['max_dev_overall_exact']:.1e} "
                 "(target ≤ 1e-8); Drake / SciPy RK45 wall time "
                 + ", ".join(f"{ratio:.2f} at {tol}" for tol, ratio in planar["drake_over_scipy"].items())
                 + " (target ≤ 1); compiled symbolic / RK45 "
                 + ", ".join(f"{v['symbolic_over_scipy']:.2f}" for v in planar["timing"].values()))
    mujoco = result["mujoco"]
    if "skipped" in mujoco:
        lines.append(f"MuJoCo: skipped, {mujoco['skipped']}")
    else:
        open_loop, closed = mujoco["open_loop"], mujoco["closed_loop"]
        lines.append(f"MuJoCo {mujoco['mujoco_version']} open loop ({open_loop['duration_s']:.0f} s): "
                     f"arm {open_loop['arm_q_max_dev_rad']:.1e} rad, fuselage "
                     f"{open_loop['fuselage_position_max_dev_m']:.1e} m, "
                     f"{open_loop['fuselage_rotation_max_dev_rad']:.1e} rad (targets ≤ 1e-6) "
                     f"over a motion of {open_loop['arm_q_range_rad']:.2f} rad, "
                     f"{open_loop['fuselage_displacement_m']:.2f} m")
        lines.append(f"MuJoCo closed-loop hover ({closed['duration_s']:.0f} s): drake_over_mujoco "
                     f"{closed['drake_over_mujoco']:.2f} ({closed['drake_config']} vs "
                     f"{closed['mujoco_config']}; target ≤ 1)")
    lines.append(f"versions: {result['versions']}, cpus: {result['cpu_count']}")
    return "\n".join(lines)
