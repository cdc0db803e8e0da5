"""Running a mission: the simulation, which returns its logs (``MissionRun``); its summary is
``studies.mission_summary``, its files ``report.mission``."""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import EventStatus

from aerial_manip.core.safety import Envelope, envelope_violation, non_finite_error
from aerial_manip.loops.mission.diagram import LOG_PERIOD_S, MissionDiagram
from aerial_manip.loops.mission.supervisor import SupervisorState

# After done or abort the run goes on this long (the helicopter settles), s.
AFTER_END_S = 2.0
# The envelope and the end are checked this often, s (a divergence is caught within it).
MONITOR_PERIOD_S = 0.01


@dataclass
class MissionRun:
    """A simulated mission: logs (name -> (N, n) array, with ``time``), the supervisor's
    final state, and how it ended."""

    logs: dict
    supervisor_state: SupervisorState
    completed: bool
    divergence: str | None
    wall_time_s: float
    sim_time_s: float
    # Why the run was stopped from outside (``stop``), with when and in which phase, or None.
    interruption: str | None = None


def _ended(state: SupervisorState, t: float) -> bool:
    return state.phase in ("done", "abort") and t - state.t_phase > AFTER_END_S


def simulate_mission(
    md: MissionDiagram, *, progress=None, meshcat=None, envelope: Envelope = Envelope(), prepare=None, stop=None
) -> MissionRun:
    """Runs the mission from the start waypoint until done/abort (+2 s) or ``duration_s``.

    A run that leaves ``envelope`` stops with a message saying when, in which phase and
    what, and keeps its logs; so does a run whose state or forces become non-finite within
    a step (Drake's check fails: the time and phase are those of the last good check), its
    logs cut before the first non-finite sample. ``progress(t, duration, phase)`` is called after every
    chunk of simulated time and once at the end. ``prepare(md, context)``, if given, may
    change the initial context (a campaign's model error) before the simulation starts.
    ``stop()``, if given, is asked every MONITOR_PERIOD_S of simulated time; a reason it
    returns (e.g. "SIGINT") stops the run there, which keeps its logs and says so in
    ``interruption``.
    """
    diagram, plant, am = md.diagram, md.am.plant, md.am
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetPositions(plant_context, am.airframe, np.r_[0.0, 0.0, 0.0, md.supervisor.start_position()])
    md.helicopter.hold_weight(context, md.flown.scenario.gravity_m_s2)
    if prepare is not None:
        prepare(md, context)
    simulator = Simulator(diagram, context)
    if md.flown.plant_time_step_s == 0.0:
        # The 1 kHz sensors (LWR joints, F/T) restart the integrator every millisecond and
        # their noise makes every restart a small discontinuity: a fixed 1 ms RK2 step,
        # aligned with the fastest sensor, beats error control here.
        ResetIntegratorFromFlags(simulator, "runge_kutta2", md.flown.simulation_step_s())
    supervisor_context = md.supervisor.GetMyContextFromRoot(context)
    report = {}
    duration = md.flown.duration_s

    next_check = [0.0]
    last_good = [0.0, md.supervisor.state(supervisor_context).phase]

    def monitor(root_context):
        # Checked every MONITOR_PERIOD_S, not at every one of the ~1,200 steps a second.
        t = root_context.get_time()
        if t < next_check[0]:
            return EventStatus.DidNothing()
        next_check[0] = t + MONITOR_PERIOD_S
        state = md.supervisor.state(supervisor_context)
        reason = stop() if stop is not None else None
        if reason:
            report["interruption"] = f"{reason} at t = {t:.2f} s, phase {state.phase}"
            return EventStatus.ReachedTermination(None, report["interruption"])
        what = envelope_violation(plant.GetPositionsAndVelocities(plant_context, am.airframe), envelope)
        if what is None and not np.all(np.isfinite(plant.GetPositionsAndVelocities(plant_context))):
            what = "arm or pole state is not finite"
        if what is not None:
            report["divergence"] = f"t = {t:.2f} s, phase {state.phase}: {what}"
            return EventStatus.ReachedTermination(None, report["divergence"])
        last_good[:] = [t, state.phase]
        if _ended(state, t):
            return EventStatus.ReachedTermination(None, state.phase)
        return EventStatus.DidNothing()

    simulator.set_monitor(monitor)
    if meshcat is not None:
        meshcat.StartRecording()
    simulator.Initialize()
    start = time.perf_counter()
    chunk = max(1.0, duration / 50)
    while context.get_time() < duration - 1e-9:
        try:
            simulator.AdvanceTo(min(duration, context.get_time() + chunk))
        except RuntimeError as error:
            marker = non_finite_error(error)
            if marker is None:
                raise
            report["divergence"] = (
                f"t = {last_good[0]:.2f} s, phase {last_good[1]}: a state or force became "
                f"non-finite within {MONITOR_PERIOD_S:g} s of this check (Drake: {marker})"
            )
            break
        state = md.supervisor.state(supervisor_context)
        if progress is not None:
            progress(context.get_time(), duration, state.phase)
        if "divergence" in report or "interruption" in report or _ended(state, context.get_time()):
            break
    wall = time.perf_counter() - start
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    logs, time_keys = {}, {}
    for name, logger in md.loggers.items():
        log = logger.FindLog(context)
        logs[name] = log.data().T.copy()
        time_keys[name] = "time" if md.log_periods[name] == LOG_PERIOD_S else f"{name}_time"
        logs.setdefault(time_keys[name], log.sample_times().copy())
    if "divergence" in report:
        _cut_before_non_finite(logs, time_keys)
    state = copy.deepcopy(md.supervisor.state(supervisor_context))
    if state.log[-1][2] is None:
        state.log[-1][2] = context.get_time()
    return MissionRun(
        logs=logs,
        supervisor_state=state,
        completed=state.phase == "done" and "divergence" not in report,
        divergence=report.get("divergence"),
        wall_time_s=wall,
        sim_time_s=context.get_time(),
        interruption=report.get("interruption"),
    )


def _cut_before_non_finite(logs: dict, time_keys: dict) -> None:
    """Cuts every log (in place) before the first time at which any log holds a
    non-finite sample: a diverged run keeps what it logged while it was still finite."""
    first_bad = np.inf
    for name, key in time_keys.items():
        bad = ~np.all(np.isfinite(logs[name]), axis=1)
        if bad.any():
            first_bad = min(first_bad, float(logs[key][np.argmax(bad)]))
    if np.isfinite(first_bad):
        for name, key in time_keys.items():
            keep = logs[key] < first_bad
            logs[name] = logs[name][keep]
        for key in set(time_keys.values()):
            logs[key] = logs[key][logs[key] < first_bad]
