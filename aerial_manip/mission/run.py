"""Running a mission: the simulation, its summary, and the files it writes."""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import EventStatus

from ..plotting import plot_mission
from ..results import atomic_path, write_json_atomic, write_text_atomic
from ..safety import Envelope, envelope_violation, non_finite_error
from .checks import (TrueKinematics, estimator_metrics, paper_checks, phase_mask, rms, safety, tracking_metrics,
                     wall_metrics)
from .diagram import LOG_PERIOD_S, MissionDiagram, make_mission_diagram
from .scenario import MissionScenario
from .supervisor import SupervisorState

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


def simulate_mission(md: MissionDiagram, *, progress=None, meshcat=None,
                     envelope: Envelope = Envelope(), prepare=None, stop=None) -> MissionRun:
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
    md.helicopter.hold_weight(context, md.mission.scenario.gravity_m_s2)
    if prepare is not None:
        prepare(md, context)
    simulator = Simulator(diagram, context)
    if md.mission.plant_time_step_s == 0.0:
        # The 1 kHz sensors (LWR joints, F/T) restart the integrator every millisecond and
        # their noise makes every restart a small discontinuity: a fixed 1 ms RK2 step,
        # aligned with the fastest sensor, beats error control here.
        ResetIntegratorFromFlags(simulator, "runge_kutta2", md.mission.simulation_step_s())
    supervisor_context = md.supervisor.GetMyContextFromRoot(context)
    report = {}
    duration = md.mission.duration_s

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
            report["divergence"] = (f"t = {last_good[0]:.2f} s, phase {last_good[1]}: a state or force became "
                                    f"non-finite within {MONITOR_PERIOD_S:g} s of this check (Drake: {marker})")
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
    return MissionRun(logs=logs, supervisor_state=state, completed=state.phase == "done" and "divergence" not in report,
                      divergence=report.get("divergence"), wall_time_s=wall, sim_time_s=context.get_time(),
                      interruption=report.get("interruption"))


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


def mission_summary(md: MissionDiagram, run: MissionRun, kin: TrueKinematics | None = None) -> dict:
    """The figures of a mission run (summary.json). True figures come from the logged
    plant states (``kin``, computed here when not given); ``*_estimated_*`` ones from
    what the controllers saw; ``estimator``: the estimators' errors against truth;
    ``paper_checks``: the paper's sec. V observations measured on this run."""
    logs, state = run.logs, run.supervisor_state
    t = logs["time"]
    phases = [(name, float(start), float(end)) for name, start, end in state.log]
    kin = kin if kin is not None else TrueKinematics(md, logs)
    working = phase_mask(t, phases, ("grasp", "pull"))
    hovering = phase_mask(t, phases, ("hover_close", "grasp", "pull"))
    pulling = phase_mask(t, phases, ("pull",))
    grasp_force = np.linalg.norm(logs["grasp_force"], axis=1)
    deviation = np.linalg.norm(logs["fuselage_state"][:, 3:6] - logs["position_target"], axis=1)
    impedance = md.scenario.impedance
    if impedance.mode == "yaw_axis":  # the CoG's horizontal distance from the yaw axis through Ho
        p_WCoG = kin.place_in_W(logs["fuselage_state"], kin.p_mCoG)
        cog_to_plane = np.linalg.norm((p_WCoG - logs["fuselage_state"][:, 3:6])[:, 0:2], axis=1)
    else:  # the CoG's distance from the plane (in H)
        n_H = np.asarray(impedance.plane_normal_H, float) / np.linalg.norm(impedance.plane_normal_H)
        p_HCoG = kin.p_Hm + kin.p_mCoG @ kin.R_Hm.T
        cog_to_plane = (p_HCoG - np.asarray(impedance.plane_point_H_m, float)) @ n_H
    wall = wall_metrics(md, logs, phases, kin)
    return dict(
        completed=bool(run.completed), phases=[dict(name=n, t_start=s, t_end=e) for n, s, e in phases],
        grasped=bool(state.grasped), pole_extracted=bool(state.extracted),
        pole_extracted_true=bool(logs["pole_state"][-1, 0] > md.scenario.scene.insertion_depth_m),
        grasp_retries=int(state.grasp_retries),
        max_interaction_force_N=float(grasp_force.max()) if len(grasp_force) else 0.0,
        max_interaction_force_during_pull_N=float(grasp_force[pulling].max()) if pulling.any() else 0.0,
        breakaway_force_N=md.scenario.scene.breakaway_force_N,  # as flown (a pole_jam fault raises it)
        max_ft_force_change_estimated_N=float(state.max_force),
        **tracking_metrics(md, logs, phases, kin),
        helicopter_position_deviation_rms_m=rms(deviation, hovering),
        cog_deviation_rms_m=rms(cog_to_plane, working),
        cog_deviation_estimated_rms_m=rms(logs["cog_distance_estimated"][:, 0], working),
        estimator=estimator_metrics(logs, phases), **wall, paper_checks=paper_checks(md, logs, phases, kin, wall),
        abort_reason=state.reason, divergence=run.divergence,
        interrupted=run.interruption is not None, interruption=run.interruption,
        # Injected faults, the supervisor's responses, and the verdict from ground truth.
        faults=[fault.describe() for fault in md.mission.faults], fault_responses=list(state.responses),
        **safety(md, logs, state, run.divergence),
        sim_time_s=float(run.sim_time_s), wall_time_s=float(run.wall_time_s),
        real_time_factor=float(run.sim_time_s / run.wall_time_s) if run.wall_time_s > 0 else None,
        seed=int(md.mission.sensors.seed), airframe=md.mission.scenario.airframe.name,
        coupling=md.mission.scenario.coupling)


def run_mission(mission: MissionScenario, out, *, replay: bool = True, progress=None, stop=None) -> dict:
    """Builds, simulates and writes a mission to ``out``: summary.json, log.npz, fig6–fig10,
    replay.html (a self-contained Meshcat recording). Returns the summary.

    A run stopped by ``stop`` (see simulate_mission) or by a divergence writes the same
    files from what it logged, with ``interrupted``/``interruption`` or ``divergence`` in
    the summary. The logs and the summary come first, each written atomically."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    meshcat = None
    if replay:
        from pydrake.geometry import StartMeshcat  # starts a server: only when a replay is wanted
        meshcat = StartMeshcat()
    md = make_mission_diagram(mission, meshcat=meshcat)
    run = simulate_mission(md, progress=progress, meshcat=meshcat, stop=stop)
    kin = TrueKinematics(md, run.logs)
    summary = mission_summary(md, run, kin)
    with atomic_path(out / "log.npz") as tmp:
        np.savez_compressed(tmp, p_mE=kin.p_mE, p_mCoG=kin.p_mCoG, p_WE=kin.p_WE, **run.logs)
    write_json_atomic(out / "summary.json", summary)
    plot_mission(run.logs, kin.p_mE, kin.p_mCoG, summary, out)
    if meshcat is not None:
        write_text_atomic(out / "replay.html", meshcat.StaticHtml())
    return summary
