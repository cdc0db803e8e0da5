"""The soak: ten simulated minutes of a disturbed hover, its deviations and memory
against bounds stated beforehand, and the same seed's log hashed here, in a fresh
process and on a 2-worker pool (``aerial-manip bench --soak``)."""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

from aerial_manip.core.config import Scenario
from aerial_manip.core.machine import machine, rss_mb
from aerial_manip.core.parallel import make_executor
from aerial_manip.loops.hover.diagram import discrete_context, make_hover_diagram
from aerial_manip.loops.hover.trim import trim_and_linearize
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.report.results import write_json_atomic

# The soak's length, s simulated (the full bench's and ``--soak``'s).
SOAK_S = 600.0
# The soak's logged samples, s (the state at every multiple of it; also the loop's chunk).
SOAK_SAMPLE_S = 0.05
# The soak's plant period, s: the discrete hover (its lags sampled exactly), the fastest
# at the study's accuracy (hover_integrator_study: 5e-4 m after a 0.5 m step).
SOAK_TIME_STEP_S = 0.005
# RSS is sampled this often, s of simulated time.
SOAK_RSS_PERIOD_S = 10.0
# Bounds the soak must stay within: position from the hover point (m), roll/pitch and yaw
# deviation (rad), arm joint deviation from the hold pose (rad), RSS growth between
# minute 1 and the end (MB).
SOAK_BOUNDS = dict(
    max_position_dev_m=1.0, max_attitude_dev_rad=np.radians(10.0), max_arm_joint_dev_rad=0.05, rss_growth_mb=20.0
)


def soak_scenario(seed: int = 0) -> Scenario:
    """The soak's hover: the arm on joint hold under light Dryden turbulence over its own
    mean wind (W20 = 15 kt: 8.5 m/s at 10 m; seeded, from 1 s, the record 600 s long and
    mirrored past its end) and the lateral gust of the disturbed hover (80 N peak at 1–3 s),
    with the mission's position integral (a flying helicopter's loop: the PD law alone lets
    a steady wind load offset the hover). Light, not moderate: moderate's mean wind at 10 m,
    17.0 m/s, is past the hover models' 16.75 m/s (Scenario.validate refuses it)."""
    scenario = Scenario()
    scenario.helicopter_control.k_i_1_s3 = MissionScenario().scenario.helicopter_control.k_i_1_s3
    scenario.turbulence.enabled = True
    scenario.turbulence.intensity = "light"
    scenario.turbulence.seed = int(seed)
    scenario.disturbance.enabled = True
    return scenario.validate()


def soak_log(duration_s: float, seed: int = 0, progress=None) -> dict:
    """Simulates the soak hover (``soak_scenario(seed)``, trimmed continuous, then run
    discrete at ``SOAK_TIME_STEP_S``) for ``duration_s`` and returns its log: ``time``, ``fuselage_state``, ``arm_state`` at
    every ``SOAK_SAMPLE_S`` (preallocated, so the log does not grow the process), ``rss``
    ([t, MB] every ``SOAK_RSS_PERIOD_S``) and ``wall_s``. ``progress(t, duration_s)`` at every
    RSS sample and at the end."""
    scenario = soak_scenario(seed)
    continuous = make_hover_diagram(scenario)
    trim = trim_and_linearize(continuous).trim
    if not trim.converged:
        raise RuntimeError(f"soak: the hover has no equilibrium (max |xdot| {trim.residual:.1e})")
    hover = make_hover_diagram(scenario, time_step=SOAK_TIME_STEP_S)
    context = discrete_context(hover, continuous, trim.context)
    simulator = Simulator(hover.diagram, context)
    simulator.Initialize()
    diagram = hover.diagram
    fuselage, arm = diagram.GetOutputPort("fuselage_state"), diagram.GetOutputPort("arm_state")
    count = int(round(duration_s / SOAK_SAMPLE_S)) + 1
    times = SOAK_SAMPLE_S * np.arange(count)
    log = dict(time=times, fuselage_state=np.empty((count, 12)), arm_state=np.empty((count, 14)))
    rss, every = [], int(round(SOAK_RSS_PERIOD_S / SOAK_SAMPLE_S))
    start = time.perf_counter()
    for i, t in enumerate(times):
        if i > 0:
            simulator.AdvanceTo(t)
        log["fuselage_state"][i] = fuselage.Eval(context)
        log["arm_state"][i] = arm.Eval(context)
        if i % every == 0:
            rss.append((t, rss_mb()))
            if progress is not None:
                progress(t, duration_s)
    if progress is not None:
        progress(times[-1], duration_s)
    log.update(wall_s=time.perf_counter() - start, rss=np.asarray(rss))
    return log


def log_hash(log: dict) -> str:
    """SHA-256 of a soak log's arrays (time, fuselage_state, arm_state), bit for bit."""
    digest = hashlib.sha256()
    for name in ("time", "fuselage_state", "arm_state"):
        digest.update(np.ascontiguousarray(log[name]).tobytes())
    return digest.hexdigest()


def soak_log_hash(duration_s: float, seed: int) -> str:
    """``log_hash(soak_log(duration_s, seed))`` (what a worker returns)."""
    return log_hash(soak_log(duration_s, seed))


def soak(duration_s: float = SOAK_S, *, determinism_s: float = 20.0, seed: int = 0, progress=None) -> dict:
    """The long run: ``duration_s`` of the soak hover, its max deviations (position from
    the trimmed hover point, roll/pitch/yaw from the trim, arm joints from the hold pose)
    and RSS over time (growth from the first sample at or after 60 s to the end) against
    ``SOAK_BOUNDS``; and the same seed's log over ``determinism_s`` hashed in this
    process, in a fresh (spawned) process and twice at once on a 2-worker pool.
    ``progress(t, duration_s)``: the long run's progress (see soak_log)."""
    log = soak_log(duration_s, seed, progress)
    fuselage, arm = log["fuselage_state"], log["arm_state"]
    rss = log["rss"]
    after_minute = rss[rss[:, 0] >= min(60.0, rss[-1, 0])]
    figures = dict(
        max_position_dev_m=float(np.linalg.norm(fuselage[:, 3:6] - fuselage[0, 3:6], axis=1).max()),
        max_attitude_dev_rad=float(np.abs(fuselage[:, 0:3] - fuselage[0, 0:3]).max()),
        max_arm_joint_dev_rad=float(np.abs(arm[:, 0:7] - arm[0, 0:7]).max()),
        rss_growth_mb=float(after_minute[-1, 1] - after_minute[0, 1]),
    )
    # Per minute: a drift grows from minute to minute, a bounded response does not.
    distance = np.linalg.norm(fuselage[:, 3:6] - fuselage[0, 3:6], axis=1)
    minute = np.maximum(np.ceil(log["time"] / 60.0) - 1, 0).astype(int)  # t = 60 s closes minute 0
    figures["max_position_dev_per_minute_m"] = [float(distance[minute == m].max()) for m in np.unique(minute)]
    figures["mean_position_offset_m"] = (
        (fuselage[log["time"] >= 60.0, 3:6].mean(axis=0) - fuselage[0, 3:6]).tolist()
        if log["time"][-1] >= 60.0
        else None
    )
    bounded = all(figures[name] <= bound for name, bound in SOAK_BOUNDS.items())
    here = soak_log_hash(determinism_s, seed)
    with make_executor("process", max_workers=1) as executor:
        fresh = executor.submit(soak_log_hash, determinism_s, seed).result()
    with make_executor("process", max_workers=2) as executor:
        pooled = [f.result() for f in [executor.submit(soak_log_hash, determinism_s, seed) for _ in range(2)]]
    hashes = dict(this_process=here, fresh_process=fresh, pool_worker_1=pooled[0], pool_worker_2=pooled[1])
    return dict(
        duration_s=duration_s,
        seed=seed,
        scenario="hover, joint hold, light Dryden turbulence + gust, "
        f"true-state feedback, discrete plant {1e3 * SOAK_TIME_STEP_S:g} ms",
        wall_s=float(log["wall_s"]),
        rtf=float(duration_s / log["wall_s"]),
        **figures,
        bounds={k: float(v) for k, v in SOAK_BOUNDS.items()},
        bounded=bool(bounded),
        rss_mb=rss.tolist(),
        determinism_s=determinism_s,
        hashes=hashes,
        bit_identical=len(set(hashes.values())) == 1,
    )


def run_soak(duration_s: float = SOAK_S, out=None, progress=None) -> dict:
    """The soak alone (``aerial-manip bench --soak``): its figures, written to ``soak.json``
    in ``out`` when given."""
    figures = dict(soak(duration_s, progress=progress), **machine(), date=time.strftime("%Y-%m-%d"))
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        write_json_atomic(out / "soak.json", figures)
    return figures
