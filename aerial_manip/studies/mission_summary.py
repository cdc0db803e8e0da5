"""The figures of a mission run (its ``summary.json``): true ones from the logged plant
states, estimated ones from what the controllers saw, and the paper's checks."""

from __future__ import annotations

import numpy as np

from aerial_manip.loops.mission.diagram import MissionDiagram
from aerial_manip.loops.mission.run import MissionRun
from aerial_manip.studies.paper_checks import (
    TrueKinematics,
    cog_lateral_motion,
    estimator_metrics,
    mission_reach_metrics,
    paper_checks,
    safety,
    tracking_metrics,
    wall_metrics,
)
from aerial_manip.studies.stats import phase_mask, rms

# The summary's headline figures, first in summary.json and in the command line's print:
# how close the tcp came to the real pole, and how wrong the tcp's estimate was.
HEADLINE = (
    "tcp_to_grasp_point_at_close_m",
    "tcp_to_grasp_point_reach_rms_m",
    "tcp_to_grasp_point_reach_max_m",
    "tcp_belief_error_at_close_m",
    "tcp_belief_error_reach_rms_m",
)


def peak_attitude_excursion_deg(time_s, fuselage_state, phases) -> float | None:
    """The largest |Δroll| or |Δpitch| (true, deg) during the grasp and the pull from
    the mean attitude of the close hover before them (the trimmed attitude, whatever a
    CoG offset makes it): how far the interaction tips the fuselage. None without both
    phases in the log."""
    reference = phase_mask(time_s, phases, ("hover_close",))
    working = phase_mask(time_s, phases, ("grasp", "pull"))
    if not (reference.any() and working.any()):
        return None
    attitude = fuselage_state[:, 0:2]
    return float(np.degrees(np.abs(attitude[working] - attitude[reference].mean(axis=0)).max()))


def cog_distances(md: MissionDiagram, logs, kin: TrueKinematics) -> dict:
    """The true arm CoG's distance, m, at every logged sample, to both references of the
    null-space CoG term: ``plane`` (signed, to the plane P fixed in H) and ``yaw_axis``
    (horizontal, to the vertical through Ho), as the impedance controller measures them."""
    impedance = md.flown.scenario.impedance
    fuselage = logs["fuselage_state"]
    p_WCoG = kin.place_in_W(fuselage, kin.p_mCoG)
    n_H = impedance.plane_unit_normal_H()
    p_HCoG = kin.p_Hm + kin.p_mCoG @ kin.R_Hm.T
    return dict(
        plane=(p_HCoG - np.asarray(impedance.plane_point_H_m, float)) @ n_H,
        yaw_axis=np.linalg.norm((p_WCoG - fuselage[:, 3:6])[:, 0:2], axis=1),
    )


def mission_summary(
    md: MissionDiagram, run: MissionRun, kin: TrueKinematics | None = None, *, ablated_motion: dict | None = None
) -> dict:
    """The figures of a mission run (summary.json), the HEADLINE first. True figures come
    from the logged plant states (``kin``, computed here when not given); ``*_estimated_*``
    ones from what the controllers saw; ``estimator``: the estimators' errors against
    truth; ``paper_checks``: the paper's sec. V observations measured on this run (Fig. 7
    against ``ablated_motion``, ``cog_lateral_motion`` of the same mission flown with the
    null-space CoG term off, when given). The scenario figures are those flown
    (``md.flown``)."""
    logs, state = run.logs, run.supervisor_state
    t = logs["time"]
    phases = [(name, float(start), float(end)) for name, start, end in state.log]
    kin = kin if kin is not None else TrueKinematics(md, logs)
    working = phase_mask(t, phases, ("grasp", "pull"))
    hovering = phase_mask(t, phases, ("hover_close", "grasp", "pull"))
    pulling = phase_mask(t, phases, ("pull",))
    grasp_force = np.linalg.norm(logs["grasp_force"], axis=1)
    deviation = np.linalg.norm(logs["fuselage_state"][:, 3:6] - logs["position_target"], axis=1)
    scenario = md.flown.scenario
    reach = mission_reach_metrics(logs, phases, kin)
    wall = wall_metrics(md, logs, phases, kin)
    motion = cog_lateral_motion(logs, phases, kin)
    return dict(
        **{key: reach.pop(key) for key in HEADLINE},
        **reach,
        completed=bool(run.completed),
        phases=[dict(name=n, t_start=s, t_end=e) for n, s, e in phases],
        grasped=bool(state.grasped),
        pole_extracted=bool(state.extracted),
        pole_extracted_true=bool(logs["pole_state"][-1, 0] > scenario.scene.insertion_depth_m),
        grasp_retries=int(state.grasp_retries),
        max_interaction_force_N=float(grasp_force.max()) if len(grasp_force) else 0.0,
        peak_attitude_excursion_deg=peak_attitude_excursion_deg(t, logs["fuselage_state"], phases),
        max_interaction_force_during_pull_N=float(grasp_force[pulling].max()) if pulling.any() else 0.0,
        breakaway_force_N=scenario.scene.breakaway_force_N,  # as flown (a pole_jam fault raises it)
        max_ft_force_change_estimated_N=float(state.max_force),
        **tracking_metrics(md, logs, phases, kin),
        helicopter_position_deviation_rms_m=rms(deviation, hovering),
        # Over grasp + pull, true, to both references; the controller pulls toward
        # cog_distance_reference, and estimates its distance to it (from the measured joints).
        cog_distance_rms_m={name: rms(value, working) for name, value in cog_distances(md, logs, kin).items()},
        cog_distance_reference=scenario.impedance.mode,
        cog_distance_estimated_rms_m=rms(logs["cog_distance_estimated"][:, 0], working),
        cog_lateral_motion=motion,
        estimator=estimator_metrics(logs, phases),
        **wall,
        paper_checks=paper_checks(md, logs, phases, kin, wall, ablated_motion=ablated_motion),
        abort_reason=state.reason,
        divergence=run.divergence,
        interrupted=run.interruption is not None,
        interruption=run.interruption,
        # Injected faults, the supervisor's responses, and the verdict from ground truth.
        faults=[fault.describe() for fault in md.flown.faults],
        fault_responses=list(state.responses),
        **safety(md, logs, state, run.divergence),
        sim_time_s=float(run.sim_time_s),
        wall_time_s=float(run.wall_time_s),
        real_time_factor=float(run.sim_time_s / run.wall_time_s) if run.wall_time_s > 0 else None,
        seed=int(md.flown.sensors.seed),
        airframe=scenario.airframe.name,
        coupling=scenario.coupling,
    )
