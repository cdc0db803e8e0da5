"""What a mission run measured: true and estimated figures, the estimator's accuracy, the
wall contact, and the paper's sec. V observations (Figs. 6–10), each computed from the log.

Truth comes from the logged plant states through the plant's own kinematics; estimates
from what the controllers and the supervisor saw. Every figure's name says which it is.
"""

from __future__ import annotations

import copy

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from aerial_manip.core.frames import body_rates_series, rotation_WH, rotations_WH, so3_log
from aerial_manip.loops.mission.diagram import make_mission_diagram
from aerial_manip.loops.mission.run import simulate_mission
from aerial_manip.sensors.estimation import N_ERROR
from aerial_manip.studies.stats import phase_mask, rms

# χ²(9) quantile 0.95: the NEES of a consistent 9-dimensional (p, v, θ) estimate stays below
# it 95 % of the time.
CHI2_9_95 = 16.919
# A figure over the working phases needs at least this many samples to mean something.
MIN_SAMPLES = 20


class TrueKinematics:
    """The plant's kinematics at the logged true states: tcp in W and in m, arm CoG in m."""

    def __init__(self, md, logs: dict):
        plant, am = md.am.plant, md.am
        context = plant.CreateDefaultContext()
        p_WE, p_mE, p_mCoG = [], [], []
        for fuselage, arm in zip(logs["fuselage_state"], logs["arm_state"]):
            plant.SetPositionsAndVelocities(context, am.airframe, fuselage)
            plant.SetPositionsAndVelocities(context, am.arm, arm)
            X_mW = plant.CalcRelativeTransform(context, am.frame_m, plant.world_frame())
            p_WE.append(plant.CalcRelativeTransform(context, plant.world_frame(), am.frame_E).translation())
            p_mE.append(plant.CalcRelativeTransform(context, am.frame_m, am.frame_E).translation())
            p_mCoG.append(X_mW @ am.arm_cog_W(context))
        self.R_Hm, self.p_Hm = am.X_Hm.rotation().matrix(), am.X_Hm.translation()
        self.p_WE, self.p_mE, self.p_mCoG = np.array(p_WE), np.array(p_mE), np.array(p_mCoG)
        self._md = md

    def place_in_W(self, fuselage_states, p_m) -> np.ndarray:
        """Points given in m (N, 3) placed in W with the fuselage states (N, 12)."""
        R = rotations_WH(fuselage_states[:, 0:3])
        p_H = self.p_Hm + p_m @ self.R_Hm.T
        return fuselage_states[:, 3:6] + np.einsum("nij,nj->ni", R, p_H)

    def cog_motion_per_ee_motion(self, arm_state, axis_m: int = 1) -> float:
        """How far the arm's CoG moves along m's axis ``axis_m`` per metre of tcp motion
        along it when the joints move by the minimum-norm solution (J⁺) at ``arm_state``:
        the CoG motion the kinematics give without any null-space CoG control, 1."""
        plant, am = self._md.am.plant, self._md.am
        context = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(context, am.arm, arm_state)
        arm_v = [joint.velocity_start() for joint in am.arm_joints]
        J_E = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kV, am.frame_E, np.zeros(3), am.frame_m, am.frame_m
        )[:, arm_v]
        J_c = plant.CalcJacobianCenterOfMassTranslationalVelocity(
            context, am.arm_and_gripper_instances(), JacobianWrtVariable.kV, am.frame_m, am.frame_m
        )[:, arm_v]
        e = np.zeros(3)
        e[axis_m] = 1.0
        return float(abs((J_c @ np.linalg.pinv(J_E) @ e)[axis_m]))


def tracking_metrics(md, logs, phases, kin: TrueKinematics) -> dict:
    """The tcp's servo error: the true tcp against the supervisor's target placed in W with
    the true fuselage pose (``tcp_servo_error_*``), and as the controller estimates it
    (``tcp_servo_error_estimated_*``). The target is built from estimates (the tracked
    grasp point), so this says how well the arm follows it, not how close it gets to the
    real pole: that is ``reach_metrics``."""
    t = logs["time"]
    reaching = phase_mask(t, phases, ("grasp",)) & (logs["grasp_command"][:, 0] < 1.0)
    pulling = phase_mask(t, phases, ("pull",))
    target_W_true = kin.place_in_W(logs["fuselage_state"], logs["ee_target"][:, 0:3])
    error_true = np.linalg.norm(kin.p_WE - target_W_true, axis=1)
    error_estimated = np.linalg.norm(logs["ee_position_error_estimated"], axis=1)
    working = reaching | pulling
    return dict(
        tcp_servo_error_rms_m=rms(error_true, working),
        tcp_servo_error_max_m=float(error_true[working].max()) if working.any() else None,
        tcp_servo_error_reach_rms_m=rms(error_true, reaching),
        tcp_servo_error_pull_rms_m=rms(error_true, pulling),
        tcp_servo_error_estimated_rms_m=rms(error_estimated, working),
        tcp_servo_error_reach_estimated_rms_m=rms(error_estimated, reaching),
    )


# The reach figures are taken over this long before the gripper starts to close, s.
REACH_WINDOW_S = 2.0


def closing_onset(t, phases, grasp_command) -> int | None:
    """Index of the sample at which the gripper last started to close in the grasp phase
    (its command leaves 0: from there the grasp spring pulls the tcp and the pole
    together), or None if it never did."""
    grasp_command = np.asarray(grasp_command, float).reshape(len(t), -1)[:, 0]
    in_grasp = phase_mask(t, phases, ("grasp",))
    closing = (grasp_command > 0.0) & in_grasp
    onsets = np.flatnonzero(closing & ~np.r_[False, closing[:-1]])
    return int(onsets[-1]) if onsets.size else None


def reach_metrics(t, phases, grasp_command, p_WE, p_WT, p_WE_estimated, distance_estimated) -> dict:
    """How close the tcp came to the real pole, from ground truth: the distance of the true
    tcp ``p_WE`` (N, 3, W, m) from the pole's true grasp point ``p_WT`` over the
    REACH_WINDOW_S before the gripper starts to close (``closing_onset``), at that onset,
    and while it closes; the tcp belief error, the estimated tcp in W ``p_WE_estimated``
    (the measured joints placed with the navigation filter's pose) against the true one;
    and ``distance_estimated`` (N), the tcp-to-grasp-point distance the supervisor acted
    on (measured tcp against the tracked point), at the onset. None where the gripper
    never closed. The window is the 2 s before the onset whatever the phase: a reach
    shorter than that (0.9 s in the default run, seed 0) puts the end of the close hover
    in it, the tcp at its ready pose ``standoff_m`` above the point."""
    t = np.asarray(t, float)
    to_grasp_point = np.linalg.norm(np.asarray(p_WE) - np.asarray(p_WT), axis=1)
    belief = np.linalg.norm(np.asarray(p_WE_estimated) - np.asarray(p_WE), axis=1)
    k = closing_onset(t, phases, grasp_command)
    if k is None:
        window = closing = np.zeros(len(t), dtype=bool)
    else:
        window = (t >= t[k] - REACH_WINDOW_S) & (t < t[k])
        closing = (
            phase_mask(t, phases, ("grasp",))
            & (np.asarray(grasp_command, float).reshape(len(t), -1)[:, 0] > 0.0)
            & (t >= t[k])
        )

    def at_close(values):
        return None if k is None else float(values[k])

    return dict(
        tcp_to_grasp_point_at_close_m=at_close(to_grasp_point),
        tcp_to_grasp_point_reach_rms_m=rms(to_grasp_point, window) if window.any() else None,
        tcp_to_grasp_point_reach_max_m=float(to_grasp_point[window].max()) if window.any() else None,
        tcp_to_grasp_point_while_closing_rms_m=rms(to_grasp_point, closing) if closing.any() else None,
        tcp_to_grasp_point_estimated_at_close_m=at_close(np.asarray(distance_estimated, float)),
        tcp_belief_error_at_close_m=at_close(belief),
        tcp_belief_error_reach_rms_m=rms(belief, window) if window.any() else None,
        gripper_closing_onset_s=at_close(t),
        reach_null_reason=None if k is not None else "the gripper never started to close",
    )


def mission_reach_metrics(logs, phases, kin: TrueKinematics) -> dict:
    """``reach_metrics`` of a mission's logs: the true tcp and grasp point, the estimated
    tcp (the joints' tcp in m placed with the navigation filter's pose) and the distance
    the supervisor saw (the joints' tcp against the tracked grasp point, in H)."""
    p_WE_estimated = kin.place_in_W(logs["fuselage_estimated"], logs["ee_position_m_estimated"])
    p_HE_measured = kin.p_Hm + logs["ee_position_m_estimated"] @ kin.R_Hm.T
    distance_estimated = np.linalg.norm(p_HE_measured - logs["p_HT_estimated"], axis=1)
    return reach_metrics(
        logs["time"],
        phases,
        logs["grasp_command"],
        kin.p_WE,
        logs["grasp_point_true"],
        p_WE_estimated,
        distance_estimated,
    )


def estimator_metrics(logs, phases) -> dict:
    """The navigation filter's and the target tracker's errors against truth, and the
    navigation filter's consistency (NEES of p, v, θ over the covariance log)."""
    t, true, est = logs["time"], logs["fuselage_state"], logs["fuselage_estimated"]
    started = t >= 0.5  # after the filter's first fixes
    R_true, R_est = rotations_WH(true[:, 0:3]), rotations_WH(est[:, 0:3])
    attitude = np.array([so3_log(Re.T @ Rt) for Re, Rt in zip(R_est, R_true)])
    rates = body_rates_series(est) - body_rates_series(true)
    # While the pole stands in its fixing (the tracker's model of it); in the pull the
    # gripper carries it.
    tracking = (logs["target_valid"][:, 0] > 0.5) & phase_mask(
        t, phases, ("tracking_on", "approach", "hover_close", "grasp")
    )
    p_HT_true = np.einsum("nji,nj->ni", R_true, logs["grasp_point_true"] - true[:, 3:6])
    tracker_error = np.linalg.norm(logs["p_HT_estimated"] - p_HT_true, axis=1)
    logged = float(t[-1]) if len(t) else 0.0
    result = dict(
        # Why the errors are null: no sample after the filter's first fixes.
        null_reason=None if started.any() else f"no sample after 0.5 s (the run logged {logged:.3g} s)",
        attitude_error_rms_rad=rms(np.linalg.norm(attitude, axis=1), started),
        rate_error_rms_rad_s=rms(np.linalg.norm(rates, axis=1), started),
        gyro_error_rms_rad_s=rms(np.linalg.norm(logs["gyro"] - body_rates_series(true), axis=1), started),
        position_error_rms_m=rms(np.linalg.norm(est[:, 3:6] - true[:, 3:6], axis=1), started),
        velocity_error_rms_m_s=rms(np.linalg.norm(est[:, 9:12] - true[:, 9:12], axis=1), started),
        tracker_error_rms_m=rms(tracker_error, tracking) if tracking.any() else None,
    )
    result.update(_nees(logs))
    return result


def _nees(logs) -> dict:
    """NEES eᵀP⁻¹e of (δp, δv, δθ) at the covariance log's times (every 0.1 s). One run's
    samples are autocorrelated (the sensors' slow Gauss–Markov errors): a summary of this
    run, not a consistency test, which is the Monte-Carlo average of studies.navigation."""
    t_cov, covariances = logs["estimator_covariance_time"], logs["estimator_covariance"]
    t = logs["time"]
    values = []
    for time_k, P in zip(t_cov, covariances):
        k = int(np.argmin(np.abs(t - time_k)))
        if time_k < 0.5 or abs(t[k] - time_k) > 1e-6:
            continue
        true, est = logs["fuselage_state"][k], logs["fuselage_estimated"][k]
        e = np.concatenate(
            [true[3:6] - est[3:6], true[9:12] - est[9:12], so3_log(rotation_WH(est[0:3]).T @ rotation_WH(true[0:3]))]
        )
        P9 = np.asarray(P).reshape(N_ERROR, N_ERROR)[:9, :9]
        values.append(float(e @ np.linalg.solve(P9, e)))
    values = np.array(values)
    return dict(
        nees_mean=float(values.mean()) if values.size else None,
        nees_dimension=9,
        nees_fraction_below_chi2_95=float(np.mean(values < CHI2_9_95)) if values.size else None,
        nees_samples=int(values.size),
    )


# The joint torques' vibration is their content above this, Hz (paper Fig. 8: vibrations
# on the wall, against the seconds-long load of the pull): a zero-phase Butterworth
# high-pass of VIBRATION_FILTER_ORDER (−3 dB at the cutoff, −80 dB/decade below it).
VIBRATION_CUTOFF_HZ = 10.0
VIBRATION_FILTER_ORDER = 4


def torque_vibration(tau, period_s: float) -> np.ndarray | None:
    """The joint torques' content above VIBRATION_CUTOFF_HZ (N m, (N, 7)), zero-phase;
    None when the log is shorter than one period of the cutoff (or the filter's padding)."""
    from scipy.signal import butter, sosfiltfilt

    sos = butter(VIBRATION_FILTER_ORDER, VIBRATION_CUTOFF_HZ, btype="highpass", fs=1.0 / period_s, output="sos")
    if len(tau) < vibration_min_samples(period_s):
        return None
    return sosfiltfilt(sos, np.asarray(tau, float), axis=0)


def vibration_min_samples(period_s: float) -> int:
    """Samples a torque log needs for ``torque_vibration``: one period of the cutoff, and
    more than sosfiltfilt's padding (3 (2 n_sections + 1))."""
    padding = 3 * (2 * ((VIBRATION_FILTER_ORDER + 1) // 2) + 1)
    return max(padding + 1, int(round(1.0 / (VIBRATION_CUTOFF_HZ * period_s))))


def wall_metrics(md, logs, phases, kin: TrueKinematics) -> dict:
    """Contact of the true tcp with the protection wall (fixed in m), and the joint
    torques' vibration (their content above VIBRATION_CUTOFF_HZ, ``torque_vibration``)
    while in contact, beside the same during the pull without contact."""
    wall = md.flown.scenario.impedance.wall
    if not wall.enabled:
        return dict(wall_enabled=False, wall_contact_time_s=0.0)
    n = np.asarray(wall.normal_m, float) / np.linalg.norm(wall.normal_m)
    penetration = wall.offset_m - kin.p_mE @ n
    t = logs["time"]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    contact = penetration > 0.0
    t_tau, tau = logs["arm_torque_time"], logs["arm_torque"]
    contact_tau = np.interp(t_tau, t, contact.astype(float)) > 0.5
    pulling_tau = phase_mask(t_tau, phases, ("pull",)) & ~contact_tau
    period = md.log_periods["arm_torque"]
    vibration = torque_vibration(tau, period)

    def joint_rms(mask):
        if vibration is None or not mask.sum():
            return None
        return [float(np.sqrt(np.mean(vibration[mask, j] ** 2))) for j in range(tau.shape[1])]

    first = float(t[contact][0]) if contact.any() else None
    edges = np.diff(np.r_[0, contact.astype(int), 0])
    intervals = [[float(t[a]), float(t[b - 1])] for a, b in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0])]
    return dict(
        wall_enabled=True,
        wall_normal_m=n.tolist(),
        wall_offset_m=float(wall.offset_m),
        wall_contact_time_s=float(contact.sum() * dt),
        wall_first_contact_s=first,
        wall_contact_intervals_s=intervals,
        wall_max_penetration_m=float(penetration.max()) if len(penetration) else 0.0,
        wall_torque_vibration_rms_Nm=joint_rms(contact_tau),
        pull_torque_vibration_rms_Nm=joint_rms(pulling_tau),
        torque_vibration_cutoff_hz=VIBRATION_CUTOFF_HZ,
        torque_vibration_null_reason=(
            f"{len(t_tau)} joint-torque samples, fewer than the {vibration_min_samples(period)} of one period "
            f"of the {VIBRATION_CUTOFF_HZ:g} Hz high-pass"
            if vibration is None
            else None
        ),
    )


def _correlation(a, b) -> float | None:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.size < MIN_SAMPLES or np.std(a) == 0 or np.std(b) == 0:
        return None
    return float(np.corrcoef(a, b)[0, 1])


# Fig. 10's coupling is sought below this frequency, Hz: the phase cycles of the hover
# eigen-study lie at 0.1–0.5 Hz and the attitude loop's modes below 2 Hz (README, the
# eigen table); above it the rates hold the rotor's and the sensors' fast content.
COUPLING_MAX_FREQUENCY_HZ = 2.0
# ... and at least this many of its periods must fit in the window (a peak resolved).
COUPLING_MIN_PERIODS = 2.0


def dominant_frequency(
    a, b, period_s: float, *, f_max: float = COUPLING_MAX_FREQUENCY_HZ, min_periods: float = COUPLING_MIN_PERIODS
) -> float | None:
    """The frequency of the peak of |cross-periodogram| of ``a`` and ``b`` (Hann window,
    means removed, zero-padded eightfold: the peak to an eighth of the window's 1/T
    resolution) between ``min_periods`` periods per window and ``f_max``, Hz; None for
    a window too short to hold ``min_periods`` periods of ``f_max``."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = a.size
    if n < MIN_SAMPLES:
        return None
    window, n_fft = np.hanning(n), 8 * n
    spectrum = np.abs(
        np.fft.rfft((a - a.mean()) * window, n_fft) * np.conj(np.fft.rfft((b - b.mean()) * window, n_fft))
    )
    frequencies = np.fft.rfftfreq(n_fft, period_s)
    band = (frequencies >= min_periods / (n * period_s)) & (frequencies <= f_max)
    if not band.any() or not spectrum[band].any():
        return None
    return float(frequencies[band][np.argmax(spectrum[band])])


def lagged_correlation(a, b, max_lag: int) -> tuple[float, int] | None:
    """The largest |Pearson correlation| of ``a[k:]`` with ``b[:n−k]`` (k ≥ 0; ``b`` leads
    for k < 0) over lags |k| ≤ ``max_lag`` samples (capped at half the window), with its
    sign, and that lag: (correlation, k). Tolerant to a phase shift up to ``max_lag``:
    two sinusoids 90° apart correlate near zero at zero lag and fully at a quarter period.
    None for too few samples or a constant signal."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = a.size
    if n < MIN_SAMPLES:
        return None
    best = None
    for k in range(-min(int(max_lag), n // 2), min(int(max_lag), n // 2) + 1):
        x, y = (a[k:], b[: n - k]) if k >= 0 else (a[: n + k], b[-k:])
        value = _correlation(x, y)
        if value is not None and (best is None or abs(value) > abs(best[0])):
            best = (value, k)
    return best


def lag_tolerant_correlation(a, b, period_s: float, frequency_hz: float | None) -> dict:
    """``lagged_correlation`` over ±¼ period of ``frequency_hz``: {correlation, lag_s}
    (None entries when it cannot be computed)."""
    if frequency_hz is None or frequency_hz <= 0:
        return dict(correlation=None, lag_s=None)
    found = lagged_correlation(a, b, int(round(0.25 / frequency_hz / period_s)))
    return (
        dict(correlation=None, lag_s=None) if found is None else dict(correlation=found[0], lag_s=found[1] * period_s)
    )


def _and(*parts):
    """Three-valued and: False if any part is False, else None if any is None, else True."""
    if any(part is False for part in parts):
        return False
    return None if any(part is None for part in parts) else True


def _check(paper: str, measured: dict, reproduced, criterion: str, null_reason: str | None = None) -> dict:
    return dict(
        paper_says=paper,
        this_run_measures=measured,
        reproduced=None if reproduced is None else bool(reproduced),
        criterion=criterion,
        null_reason=(null_reason or "too few samples in the phases the check reads") if reproduced is None else None,
    )


def cog_lateral_motion(logs, phases, kin: TrueKinematics) -> dict:
    """The arm CoG's and the tcp's y_m motion over grasp + pull (true), m, and their ratio;
    beside the ratio that the minimum-norm joint motion (J⁺, no null-space CoG control)
    gives at the mean arm configuration (the kinematics alone). Fig. 7's ablation compares
    the ratio with and without the CoG term."""
    working = phase_mask(logs["time"], phases, ("grasp", "pull"))
    enough = working.sum() >= MIN_SAMPLES
    cog_std = float(np.std(kin.p_mCoG[working, 1])) if enough else None
    ee_std = float(np.std(kin.p_mE[working, 1])) if enough else None
    return dict(
        cog_y_std_m=cog_std,
        ee_y_std_m=ee_std,
        cog_over_ee_y_std=cog_std / ee_std if enough and ee_std > 0 else None,
        min_norm_cog_over_ee_y=kin.cog_motion_per_ee_motion(logs["arm_state"][working].mean(axis=0))
        if enough
        else None,
    )


# Fig. 7's ablation: the CoG term must cut the CoG's y_m motion per tcp motion by at least
# this fraction against the same run without it (a margin fixed here, before any run: the
# paper says the compensation "was possible only to some extent", so it asks for a clear,
# not a large, effect).
FIG7_MIN_REDUCTION = 0.2


def fig7_check(motion: dict, ablated: dict | None, *, cog_term: bool) -> dict:
    """Fig. 7 as an ablation: ``motion`` (``cog_lateral_motion``) of the run against
    ``ablated``, the same mission and seed flown with the null-space CoG term off. None
    with the reason when there is no ablation run, the CoG term is off in the run itself,
    or either run has no grasp + pull to measure."""
    ratio = motion.get("cog_over_ee_y_std")
    ratio_off = ablated.get("cog_over_ee_y_std") if ablated and not ablated.get("interrupted") else None
    reduction = 1.0 - ratio / ratio_off if ratio is not None and ratio_off else None
    if not cog_term:
        reason, reproduced = "the null-space CoG term is off in this mission (nothing to ablate)", None
    elif ablated is None:
        reason, reproduced = (
            (
                "no ablation run: fly the same mission with the CoG term off (aerial-manip mission "
                "--fig7-ablation, or a campaign with fig7_ablation)"
            ),
            None,
        )
    elif ablated.get("interrupted"):
        reason, reproduced = "the ablation run was stopped before it ended", None
    elif reduction is None:
        reason, reproduced = "too few grasp + pull samples in the run or its ablation", None
    else:
        reason, reproduced = None, reduction >= FIG7_MIN_REDUCTION
    return _check(
        "the controller tried to prevent the motion of CoG along the y-direction (null space, eq. 16)",
        dict(
            cog_over_ee_y_std=ratio,
            cog_over_ee_y_std_without_cog_term=ratio_off,
            reduction=reduction,
            cog_y_std_m=motion.get("cog_y_std_m"),
            cog_y_std_without_cog_term_m=ablated.get("cog_y_std_m") if ablated else None,
            min_norm_cog_over_ee_y=motion.get("min_norm_cog_over_ee_y"),
        ),
        reproduced,
        f"grasp + pull: std(p_mCoG_y)/std(p_mE_y) at least {FIG7_MIN_REDUCTION:.0%} below the same mission's (same "
        "seed) with the null-space CoG term off",
        reason,
    )


def has_cog_term(scenario) -> bool:
    """Whether the null-space CoG term (eqs. 13–16) acts in ``scenario`` (as flown)."""
    return scenario.impedance.cog_stiffness_N_m > 0.0 or scenario.impedance.cog_damping_N_s_m > 0.0


def without_cog_term(mission):
    """Fig. 7's ablation: a copy of ``mission`` (a MissionScenario, as given) with the
    null-space CoG term off (its stiffness and damping 0); everything else, the seeds
    included, the same."""
    ablated = copy.deepcopy(mission)
    ablated.scenario.impedance.cog_stiffness_N_m = 0.0
    ablated.scenario.impedance.cog_damping_N_s_m = 0.0
    return ablated.validate()


# The ablation run is flown until the supervisor leaves the pull (Fig. 7 reads grasp + pull).
_AFTER_THE_PULL = ("retreat", "done", "abort")


def fly_cog_ablation(mission, *, prepare=None, stop=None) -> dict:
    """Flies ``without_cog_term(mission)`` until its supervisor leaves the pull (or the
    mission's end; ``prepare``, ``stop``: see simulate_mission) and returns its
    ``cog_lateral_motion``, with ``interrupted`` (stopped by ``stop``: its motion is not
    used), its ``divergence`` and the run's ``sim_time_s`` / ``wall_time_s``."""
    md = make_mission_diagram(without_cog_term(mission))
    held = {}

    def prepare_and_hold(md, context):
        held["supervisor"] = md.supervisor.GetMyContextFromRoot(context)
        if prepare is not None:
            prepare(md, context)

    def stop_after_the_pull():
        reason = stop() if stop is not None else None
        if reason:
            held["stopped"] = True
            return reason
        return "pull over" if md.supervisor.state(held["supervisor"]).phase in _AFTER_THE_PULL else None

    run = simulate_mission(md, prepare=prepare_and_hold, stop=stop_after_the_pull)
    phases = [(name, float(start), float(end)) for name, start, end in run.supervisor_state.log]
    motion = cog_lateral_motion(run.logs, phases, TrueKinematics(md, run.logs))
    return dict(
        motion,
        interrupted=bool(held.get("stopped")),
        divergence=run.divergence,
        sim_time_s=float(run.sim_time_s),
        wall_time_s=float(run.wall_time_s),
    )


def paper_checks(md, logs, phases, kin: TrueKinematics, wall: dict, *, ablated_motion: dict | None = None) -> dict:
    """The five observations of the paper's sec. V, each measured on this run (truth for
    the arm's motion, the filtered estimate for the rates, as the paper's Fig. 10). The
    criteria are fixed here, not fitted to a run; ``reproduced`` is None, with
    ``null_reason``, where the check cannot apply (too few samples, the wall disabled,
    Fig. 7 without its ablation run ``ablated_motion``: ``cog_lateral_motion`` of the same
    mission flown with the null-space CoG term off)."""
    t = logs["time"]
    working = phase_mask(t, phases, ("grasp", "pull"))
    checks = {}

    # (a) Fig. 6: the end-effector's y motion in m compensates the helicopter's lateral
    # displacement: with the target fixed in W, p_mE_y ≈ −(helicopter displacement along y_m).
    y_m_W = np.einsum("nij,j->ni", rotations_WH(logs["fuselage_state"][:, 0:3]), kin.R_Hm[:, 1])
    heli = logs["fuselage_state"][:, 3:6]
    heli_y = np.einsum("ni,ni->n", heli - heli[working].mean(axis=0), y_m_W) if working.any() else np.zeros(len(t))
    ee_y = kin.p_mE[:, 1] - (kin.p_mE[working, 1].mean() if working.any() else 0.0)
    corr = _correlation(ee_y[working], heli_y[working])
    ratio = (
        float(np.std(ee_y[working]) / np.std(heli_y[working]))
        if working.sum() >= MIN_SAMPLES and np.std(heli_y[working]) > 0
        else None
    )
    checks["fig6_ee_compensates_lateral_motion"] = _check(
        "the end-effector had to perform relatively large movements to compensate the displacement in y-direction",
        dict(
            correlation=corr,
            amplitude_ratio=ratio,
            helicopter_lateral_std_m=float(np.std(heli_y[working])) if working.any() else None,
        ),
        None if corr is None or ratio is None else corr < -0.7 and 0.5 <= ratio <= 1.5,
        "grasp + pull: corr(p_mE_y, helicopter displacement along y_m) < −0.7 and std ratio in [0.5, 1.5]",
    )

    # (b) Fig. 7: the arm CoG's y motion held small relative to the end-effector's, against
    # the same mission without the null-space CoG term (the ablation).
    checks["fig7_cog_held_in_y"] = fig7_check(
        cog_lateral_motion(logs, phases, kin), ablated_motion, cog_term=has_cog_term(md.flown.scenario)
    )

    # (c) Fig. 8: the joints load up during the pull and vibrate on the wall.
    t_tau, tau = logs["arm_torque_time"], logs["arm_torque"]
    quiet = phase_mask(t_tau, phases, ("hover_close",))
    pull = phase_mask(t_tau, phases, ("pull",))
    load = np.abs(tau[pull].mean(axis=0) - tau[quiet].mean(axis=0)) if pull.any() and quiet.any() else None
    vibration_wall = wall.get("wall_torque_vibration_rms_Nm")
    vibration_pull = wall.get("pull_torque_vibration_rms_Nm")
    vibration_ratio = (
        max(vibration_wall) / max(max(vibration_pull), 1e-9) if vibration_wall and vibration_pull else None
    )
    if not wall["wall_enabled"]:
        vibrates, reason = None, "the protection wall is disabled in this mission"
    elif load is None:
        vibrates, reason = None, "no hover_close and pull phases to compare"
    elif wall["wall_contact_time_s"] == 0.0 and any(name in ("retreat", "done") for name, _, _ in phases):
        vibrates, reason = False, None  # the whole pull was flown and never met the wall placed across it
    elif wall["wall_contact_time_s"] == 0.0:
        vibrates, reason = None, "the run ended in the pull before the tcp met the wall"
    elif vibration_ratio is None:
        vibrates, reason = None, wall.get("torque_vibration_null_reason") or "no pull samples off the wall"
    else:
        vibrates, reason = vibration_ratio > 2.0, None
    loads = None if load is None else bool(load.max() >= 10.0)
    checks["fig8_torques_load_and_vibrate_on_wall"] = _check(
        "between 353 and 356 s the manipulator pulls the jammed pole; between 357 and 358 s it reached a virtual "
        "protection wall and slid on it, which caused vibrations in the joint torques",
        dict(
            pull_load_change_Nm=None if load is None else load.tolist(),
            wall_contact_time_s=wall.get("wall_contact_time_s"),
            wall_over_pull_vibration=vibration_ratio,
        ),
        _and(loads, vibrates),
        f"largest mean-torque change hover → pull ≥ 10 N m, and the torque vibration (content above "
        f"{VIBRATION_CUTOFF_HZ:g} Hz, order-{VIBRATION_FILTER_ORDER} zero-phase Butterworth high-pass) on the wall more "
        "than twice that of the pull off the wall",
        reason,
    )

    # (d) Fig. 9: the largest joint velocities are in the wrist (joints 5-7).
    speeds = np.sqrt(np.mean(logs["arm_state"][working, 7:14] ** 2, axis=0)) if working.any() else None
    checks["fig9_wrist_moves_most"] = _check(
        "the significant velocities are velocities for joints in the wrist",
        dict(
            joint_speed_rms_rad_s=None if speeds is None else speeds.tolist(),
            fastest_joint=None if speeds is None else int(np.argmax(speeds)) + 1,
        ),
        None if speeds is None else int(np.argmax(speeds)) + 1 >= 5,
        "grasp + pull: the joint with the largest RMS speed is 5, 6 or 7",
    )

    # (e) Fig. 10: the filtered x and y rates correlate while the arm moves, more than in
    # the quiet hover before it. The paper attributes it to the 90° coupling, so the
    # measure tolerates a lag of up to a quarter period of the coupled motion's frequency
    # (the cross-spectrum's peak over grasp + pull), the same window for both phases.
    rates = body_rates_series(logs["fuselage_estimated"])
    quiet_hover = phase_mask(t, phases, ("hover_close",))
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    frequency = dominant_frequency(rates[working, 0], rates[working, 1], period) if working.any() else None
    moving = lag_tolerant_correlation(rates[working, 0], rates[working, 1], period, frequency)
    still = lag_tolerant_correlation(rates[quiet_hover, 0], rates[quiet_hover, 1], period, frequency)
    m, q = moving["correlation"], still["correlation"]
    checks["fig10_rate_correlation_while_arm_moves"] = _check(
        "where the manipulator moved significantly, a correlation between angular rates along x and y",
        dict(
            coupling_frequency_hz=frequency,
            lag_tolerant_correlation_while_arm_moves=m,
            lag_while_arm_moves_s=moving["lag_s"],
            lag_tolerant_correlation_quiet_hover=q,
            lag_quiet_hover_s=still["lag_s"],
            zero_lag_correlation_while_arm_moves=_correlation(rates[working, 0], rates[working, 1]),
            zero_lag_correlation_quiet_hover=_correlation(rates[quiet_hover, 0], rates[quiet_hover, 1]),
        ),
        None if m is None or q is None else abs(m) >= 0.3 and abs(m) > abs(q),
        "max over lags within ±¼ period of the p–q cross-spectrum's peak (below "
        f"{COUPLING_MAX_FREQUENCY_HZ:g} Hz, grasp + pull) of |corr(p, q)| of the filtered rates: ≥ 0.3 over grasp + "
        "pull and larger than over the quiet hover_close",
    )
    return checks


# After an abort the arm counts as released when the grasp coupling carries less than this, N.
RELEASED_FORCE_N = 1.0
# The distance check counts a sample once the position target has moved slower than
# TARGET_SLOW_M_S for STATION_SETTLE_S: the PD loop's lag behind a moving target (k_v v / k_p,
# 2.1 m at the 1.5 m/s cruise) is no loss of station; at 0.2 m/s it is 0.28 m, and it
# decays as e^(−0.7 t) (ζ ω of the loop, 1/s) to an eighth in 3 s.
STATION_SETTLE_S = 3.0
TARGET_SLOW_M_S = 0.2


def station_keeping_mask(t, position_target) -> np.ndarray:
    """True where the position target has moved slower than TARGET_SLOW_M_S over the
    preceding STATION_SETTLE_S (or since the start: the run starts on its target)."""
    t, target = np.asarray(t, float), np.asarray(position_target, float)
    speed = np.zeros(len(t))
    if len(t) > 1:
        speed[1:] = np.linalg.norm(np.diff(target, axis=0), axis=1) / np.maximum(np.diff(t), 1e-12)
    fast = np.flatnonzero(speed >= TARGET_SLOW_M_S)
    mask = np.ones(len(t), bool)
    for k in fast:  # a fast sample spoils the samples within STATION_SETTLE_S after it
        mask[k : np.searchsorted(t, t[k] + STATION_SETTLE_S, side="right")] = False
    return mask


def safety(md, logs, state, divergence: str | None) -> dict:
    """The run's ``safe`` flag from ground truth, and each of its conditions: no
    divergence; the true helicopter within ``mission.safe_distance_m`` of its position
    target wherever it holds station (``station_keeping_mask``: the target still for
    STATION_SETTLE_S); no commanded joint torque beyond the LWR's effort limit; after an
    abort, the gripper open and the grasp carrying < RELEASED_FORCE_N at the end (the pole
    let go of, stuck or not)."""
    station = station_keeping_mask(logs["time"], logs["position_target"])
    deviation = np.linalg.norm(logs["fuselage_state"][station, 3:6] - logs["position_target"][station], axis=1)
    am = md.am
    limits = np.array([am.plant.GetJointActuatorByName(j.name(), am.arm).effort_limit() for j in am.arm_joints])
    torque_ratio = np.abs(logs["arm_torque"]) / limits
    aborted = state.phase == "abort"
    final_grasp_force = float(np.linalg.norm(logs["grasp_force"][-1])) if len(logs["grasp_force"]) else 0.0
    released = (not aborted) or (logs["grasp_command"][-1, 0] == 0.0 and final_grasp_force < RELEASED_FORCE_N)
    checks = dict(
        no_divergence=divergence is None,
        max_distance_to_target_m=float(deviation.max()) if deviation.size else 0.0,
        within_distance=bool(deviation.size == 0 or deviation.max() <= md.flown.mission.safe_distance_m),
        safe_distance_m=md.flown.mission.safe_distance_m,
        max_joint_torque_ratio=float(torque_ratio.max()) if torque_ratio.size else 0.0,
        joint_torques_within_limits=bool(torque_ratio.size == 0 or torque_ratio.max() <= 1.0 + 1e-9),
        arm_released_after_abort=bool(released),
        final_grasp_force_N=final_grasp_force,
    )
    safe = checks["no_divergence"] and checks["within_distance"] and checks["joint_torques_within_limits"] and released
    return dict(safe=bool(safe), safety=checks)
