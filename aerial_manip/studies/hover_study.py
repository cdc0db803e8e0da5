"""The hover study: trim, linearise, cross-coupling, a position step (or the disturbed
hover of the coupling modes) and its summary; ``report.hover`` writes its files."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from aerial_manip.control.nominal import NominalModel
from aerial_manip.core.config import ConfigError, Scenario
from aerial_manip.core.frames import body_rates_series, rotations_WH, wrap_angle
from aerial_manip.loops.hover.diagram import HoverDiagram, hover_context, make_hover_diagram
from aerial_manip.loops.hover.simulate import HoverRun, simulate_hover
from aerial_manip.loops.hover.trim import HoverLinearization, Trim, trim_and_linearize
from aerial_manip.studies.stats import rms


def interaction_power(hover: HoverDiagram, fuselage_state, ft_wrench) -> np.ndarray:
    """The power the arm delivers to the fuselage through the F/T sensor, W, per row of
    a run's logs (``fuselage_state`` (N, 12), ``ft_wrench`` (N, 6)): the sensor's wrench
    [T; F] (the arm's action on the fuselage at m, in m) times the fuselage's twist at m,
    ``P = T·ω + F·(v_Ho + ω × p_HoM)``; positive when energy flows from the arm into the
    helicopter. Its integral is the 3-D form of the paper's H (eq. 7, ∫ F_int v dt)."""
    states, wrench = np.asarray(fuselage_state, float), np.asarray(ft_wrench, float)
    R_Hm = np.reshape(hover.model.R_Hm, (3, 3))
    w_H = body_rates_series(states)
    v_H = np.einsum("nji,nj->ni", rotations_WH(states[:, 0:3]), states[:, 9:12])
    v_m_H = v_H + np.cross(w_H, np.asarray(hover.model.p_Hm_H))
    return np.einsum("ni,ni->n", wrench[:, :3] @ R_Hm.T, w_H) + np.einsum("ni,ni->n", wrench[:, 3:] @ R_Hm.T, v_m_H)


def roll_step_response(
    hover: HoverDiagram,
    trim: Trim,
    *,
    step_rad_s2: float = 1.0,
    duration_s: float = 0.2,
    log_period_s: float | None = None,
    accuracy: float = 1e-6,
) -> HoverRun:
    """The run after a roll step with the roll/pitch loops opened, from the trimmed hover.

    From ``trim`` of ``hover``, the roll/pitch loops are opened and a roll step of
    ``step_rad_s2`` is added at the input of the decoupling block (with ``none`` the
    block is diag(I): a torque step straight into the rotor's hub-torque input), for
    ``duration_s`` (logged every ``log_period_s``, default ``duration_s``/100; the
    integrator's target ``accuracy`` as in ``simulate_hover``).
    """
    attitude = hover.helicopter.attitude
    u_dot_trim = attitude.desired_angular_acceleration(attitude.GetMyContextFromRoot(trim.context))[0][:2]
    opened = make_hover_diagram(hover.scenario, open_attitude_loop=True)
    context = hover_context(opened)
    for name in ("position_target", "yaw_target", "ee_target"):
        if hover.diagram.HasInputPort(name):
            opened.diagram.GetInputPort(name).FixValue(context, hover.diagram.GetInputPort(name).Eval(trim.context))
    context.SetContinuousState(trim.context.get_continuous_state_vector().CopyToVector())
    opened.diagram.GetInputPort("angular_acceleration_command").FixValue(
        context, u_dot_trim + np.array([step_rad_s2, 0.0])
    )
    return simulate_hover(
        opened,
        context,
        duration_s,
        accuracy=accuracy,
        log_period_s=log_period_s if log_period_s is not None else duration_s / 100,
    )


def cross_coupling_ratio(
    hover: HoverDiagram, trim: Trim, *, step_rad_s2: float = 1.0, window_s: float = 0.2, accuracy: float = 1e-6
) -> float:
    """RMS pitch rate over RMS roll rate in the first ``window_s`` after a roll step
    (``roll_step_response``, the integrator's target ``accuracy``). A spinning rotor turns
    it into pitch rate (the 90° phase shift)."""
    return pitch_per_roll_rate(
        roll_step_response(hover, trim, step_rad_s2=step_rad_s2, duration_s=window_s, accuracy=accuracy)
    )


def pitch_per_roll_rate(run: HoverRun) -> float:
    """RMS pitch rate over RMS roll rate of ``run`` (the cross-coupling ratio of a
    ``roll_step_response``)."""
    rates = run.body_rates
    return float(np.sqrt(np.mean(rates[:, 1] ** 2)) / np.sqrt(np.mean(rates[:, 0] ** 2)))


def step_metrics(time_s, position, target, *, band: float = 0.02) -> dict:
    """Final error, overshoot (% of the step) and settling time of a position step.

    Settling: the time after which the position stays within ``band`` × step of its
    final value (so a steady offset, e.g. from the arm's CoG without C, still settles);
    None when it has not settled by the end of the run.
    """
    position, target = np.asarray(position), np.asarray(target, float)
    start = position[0]
    step = np.linalg.norm(target - start)
    error = np.linalg.norm(position - target, axis=1)
    direction = (target - start) / step if step > 0 else np.zeros(3)
    progress = (position - start) @ direction
    outside = np.nonzero(np.linalg.norm(position - position[-1], axis=1) > band * max(step, 1e-9))[0]
    # A response still moving in the last fifth of the run has not settled.
    settled = outside.size == 0 or time_s[outside[-1]] < 0.8 * time_s[-1]
    return dict(
        position_error_final_m=float(error[-1]),
        overshoot_percent=float(max(0.0, (progress.max() - step) / step * 100.0)) if step > 0 else 0.0,
        settling_time_s=(float(time_s[outside[-1] + 1]) if outside.size else 0.0) if settled else None,
    )


def cog_distances(hover: HoverDiagram, run: HoverRun):
    """(signed distance to the plane P, horizontal distance to the yaw axis), m, of the
    arm's CoG (links, gripper, payload) at every logged sample of ``run``."""
    nominal = NominalModel(hover.scenario)  # the controllers' model: parsed once per scenario
    config = hover.scenario.impedance
    n_H = config.plane_unit_normal_H()
    p_H = np.asarray(config.plane_point_H_m, float)
    distances = []
    for fuselage, arm in zip(run.fuselage_state, run.arm_state):
        nominal.set_state(fuselage, arm)
        distances.append(nominal.arm_cog_distances(fuselage, n_H, p_H))
    distances = np.array(distances, float).reshape(-1, 2)
    return distances[:, 0], distances[:, 1]


def _step_response(hover: HoverDiagram, trim: Trim, step_m: float, duration_s: float):
    """(run, target, metrics) of a step of ``step_m`` along x from the trim.

    The step is on the commanded position; without C the trim sits off it (the arm's
    CoG torque), and that offset is part of the response, not a step."""
    p_trim = hover.fuselage_state(trim.context)[3:6]
    commanded = hover.diagram.GetInputPort("position_target").Eval(trim.context)
    target = commanded + np.array([step_m, 0.0, 0.0])
    run = simulate_hover(hover, trim.context, duration_s, position_target=target)
    if step_m != 0:
        metrics = step_metrics(run.time, run.fuselage_state[:, 3:6], target)
    else:
        metrics = dict(
            position_error_final_m=float(np.linalg.norm(run.fuselage_state[-1, 3:6] - target)),
            overshoot_percent=0.0,
            settling_time_s=0.0,
        )
    # Deviation from where the helicopter would rest (its trim, moved by the step), and of
    # its attitude from the trim's (roll, pitch, yaw).
    deviation = np.linalg.norm(run.fuselage_state[:, 3:6] - (p_trim + target - commanded), axis=1)
    metrics["helicopter_position_deviation_rms_m"] = rms(deviation)
    metrics["helicopter_position_deviation_max_m"] = float(deviation.max())
    attitude = wrap_angle(run.fuselage_state[:, 0:3] - hover.fuselage_state(trim.context)[0:3])
    metrics["attitude_deviation_rms_rad"] = [rms(a) for a in attitude.T]
    metrics["attitude_deviation_max_rad"] = np.abs(attitude).max(axis=0).tolist()
    metrics["max_joint_torque_Nm"] = float(np.abs(run.arm_torque).max())
    return run, target, metrics


def _arm_metrics(hover: HoverDiagram, run: HoverRun) -> dict:
    """End-effector error and the arm CoG's distances, m: ``cog_distance_rms_m`` to the
    plane P and to the yaw axis (both for every mode so that the modes compare on either),
    and ``cog_distance_to_reference_rms_m``, the controller's own distance to the
    reference its mode pulls toward (``cog_distance_reference``: "plane" or "yaw_axis")."""
    if run.ee_position_error is None:
        return {}
    error = np.linalg.norm(run.ee_position_error, axis=1)
    plane, axis = cog_distances(hover, run)
    return dict(
        ee_position_error_rms_m=rms(error),
        ee_position_error_max_m=float(error.max()),
        cog_distance_to_reference_rms_m=rms(run.cog_distance[:, 0]),
        cog_distance_reference=hover.scenario.impedance.mode,
        cog_distance_rms_m=dict(plane=rms(plane), yaw_axis=rms(axis)),
    )


def _linearization_summary(hover: HoverDiagram, result: HoverLinearization) -> dict:
    trim = result.trim
    return dict(
        trim_converged=result.converged,
        equilibrium_residual=trim.residual,
        rotor_limits_binding=list(trim.limits_binding),
        trim_position_m=hover.fuselage_state(trim.context)[3:6].tolist(),
        trim_attitude_rad=hover.fuselage_state(trim.context)[0:3].tolist(),
        num_states=int(trim.context.num_continuous_states()),
        eigenvalues=[[e.real, e.imag] for e in (m.eigenvalue for m in result.modes)],
        max_real_part=float(result.modes[0].eigenvalue.real) if result.modes else None,
        slowest_modes=[m.as_dict() for m in result.modes[:8]],
        # No equilibrium (e.g. the 8-DoF yaw joint keeps turning): no eigenvalues either.
        cross_coupling_ratio=cross_coupling_ratio(hover, trim) if result.converged else None,
    )


@dataclass
class HoverStudy:
    """A hover study's diagram, its step run, the run's position target (m, W) and its
    summary (plain JSON types)."""

    hover: HoverDiagram
    run: HoverRun
    target: np.ndarray
    summary: dict


def hover_study(scenario: Scenario, *, step_m: float = 2.0, duration_s: float = 15.0, ee_target_W=None) -> HoverStudy:
    """Trim, linearise, measure cross-coupling, simulate a step along x; returns the diagram,
    the run, its target and the summary (``report.hover.write_hover_study`` writes them).

    In a coupling mode the arm holds its end-effector on a world target (``ee_target_W``,
    m; default where the initial pose puts it) and the summary adds the end-effector
    error, the CoG's distance to the plane P (or the yaw axis) and the joint torques.
    Without an equilibrium the run starts from the best point the trim found.
    """
    if not (np.isfinite(step_m) and np.isfinite(duration_s) and duration_s > 0):
        raise ConfigError(
            f"hover study: step must be finite and duration > 0, got step {step_m} m, duration {duration_s} s"
        )
    start = time.perf_counter()
    hover = make_hover_diagram(scenario)
    context = hover_context(hover)
    if ee_target_W is not None:
        target12 = hover.diagram.GetInputPort("ee_target").Eval(context).copy()
        target12[:3] = ee_target_W
        hover.diagram.GetInputPort("ee_target").FixValue(context, target12)
    result = trim_and_linearize(hover, context)
    linearization = _linearization_summary(hover, result)
    run, target, metrics = _step_response(hover, result.trim, step_m, duration_s)
    metrics.update(_arm_metrics(hover, run))
    control = hover.scenario.helicopter_control
    summary = dict(
        trim_converged=linearization.pop("trim_converged"),
        airframe=scenario.airframe.name,
        decoupling=control.decoupling,
        compensator=control.compensator,
        coupling=scenario.coupling,
        rotor_model=scenario.rotor.model,
        decoupling_rotor_model=control.decoupling_rotor_model,
        disturbance=scenario.disturbance.enabled,
        turbulence=scenario.turbulence.intensity if scenario.turbulence.enabled else "off",
        k_v_1_s=control.k_v_1_s,
        **linearization,
        step_m=step_m,
        **metrics,
        diverged=run.divergence is not None,
        divergence=str(run.divergence) if run.divergence is not None else None,
        sim_time_s=float(run.time[-1]) if len(run.time) else 0.0,
        wall_time_s=time.perf_counter() - start,
    )
    return HoverStudy(hover=hover, run=run, target=target, summary=summary)
