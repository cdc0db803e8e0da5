"""Drake against MuJoCo on the same model: mass matrix, open loop, hovering closed loop.

The MuJoCo model is written from the Drake plant (``mujoco_model``), so a difference
is the two engines' dynamics and integration, not two hand-made models.

- ``mass_matrix_agreement``: M(q), the bias term and the forward dynamics at random states.
- ``compare_open_loop``: both models driven by one open-loop input (arm joint torques
  and a fuselage wrench) held by a zero-order hold; trajectories compared.
- ``compare_closed_loop_hover``: one Python control law (``HoverLaw``) at the same
  rates closing the loop on MuJoCo and in a Drake diagram; wall times, final states.
- ``mujoco_crossval``: all of them, for ``aerial-manip bench``.

Every function returns a plain dict of numbers (and configuration names), JSON-ready.
"""

from __future__ import annotations

import copy
import math
import time

import numpy as np
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from aerial_manip.core.config import Scenario
from aerial_manip.core.frames import cross3, rotation_WH
from aerial_manip.physics.plant import make_nominal_plant
from aerial_manip.studies.crossval.mujoco_model import MujocoAerialManipulator, make_mujoco_model

# Drake integrator names (ResetIntegratorFromFlags) without error control.
_FIXED_STEP_INTEGRATORS = ("explicit_euler", "semi_explicit_euler", "runge_kutta2")


def _mujoco():
    try:
        import mujoco
    except ImportError as error:  # pragma: no cover - depends on the environment
        raise ImportError("the MuJoCo cross-check needs `pip install mujoco`") from error
    return mujoco


def _rotation_angle(R_a, R_b) -> float:
    """Angle (rad) of the rotation R_aᵀ R_b."""
    R = R_a.T @ R_b
    # atan2(sin, cos) keeps the precision that acos(cos) loses near 0.
    s = 0.5 * math.sqrt((R[2, 1] - R[1, 2]) ** 2 + (R[0, 2] - R[2, 0]) ** 2 + (R[1, 0] - R[0, 1]) ** 2)
    return float(math.atan2(s, 0.5 * (np.trace(R) - 1.0)))


def _flying(scenario) -> Scenario:
    scenario = copy.deepcopy(scenario if scenario is not None else Scenario())
    if scenario.airframe.fixed_to_world:
        raise ValueError("the MuJoCo comparison flies the fuselage: airframe.fixed_to_world must be false")
    return scenario


def _set_integrator(simulator, name: str, max_step_s: float, accuracy: float) -> None:
    integrator = ResetIntegratorFromFlags(simulator, name, max_step_s)
    if name not in _FIXED_STEP_INTEGRATORS:
        integrator.set_target_accuracy(accuracy)


def mass_matrix_agreement(
    scenario: Scenario | None = None, *, samples: int = 5, seed: int = 0, mj: MujocoAerialManipulator | None = None
) -> dict:
    """Largest relative differences of M(q), the bias and the forward dynamics at random states.

    Each is max |Drake − MuJoCo| / max |Drake| over ``samples`` states: random fuselage
    pose (rpy in ±0.8 rad, position in ±2 m), arm angles in ±1.5 rad, velocities ~N(0, 1),
    arm torques up to 1.5× the effort limits (so both engines' clamps are exercised).
    MuJoCo's quantities are mapped with ``StateMap.velocity_map`` T: M = Tᵀ M_mj T,
    C − τ_g = Tᵀ qfrc_bias (joint damping is not in either: MuJoCo counts it as passive).
    """
    mujoco = _mujoco()
    mj = mj if mj is not None else make_mujoco_model(_flying(scenario))
    plant, model, smap = mj.am.plant, mj.model, mj.state_map
    context = plant.CreateDefaultContext()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    nv = plant.num_velocities()
    effort = np.array([plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()])
    start = mj.am.floating_joint.position_start()
    worst = dict(mass_matrix=0.0, bias=0.0, acceleration=0.0)
    M_mj = np.zeros((nv, nv))
    for _ in range(samples):
        q = plant.GetPositions(context).copy()
        for joint in mj.am.arm_joints:
            q[joint.position_start()] = rng.uniform(-1.5, 1.5)
        q[start : start + 3] = rng.uniform(-0.8, 0.8, 3)
        q[start + 3 : start + 6] = rng.uniform(-2.0, 2.0, 3)
        v = rng.normal(0.0, 1.0, nv)
        u = rng.uniform(-1.5, 1.5, effort.size) * effort
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        plant.get_actuation_input_port().FixValue(context, u)
        data.qpos[:], data.qvel[:] = smap.to_mujoco(q, v)
        data.ctrl[list(mj.actuator_ids)] = u
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, M_mj)
        T = smap.velocity_map(q)
        M = plant.CalcMassMatrix(context)
        bias = plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context)
        vdot = plant.EvalTimeDerivatives(context).get_generalized_velocity().CopyToVector()
        # MuJoCo's qacc is d/dt of qvel = T v, and Ṫ v = 0 (see velocity_map).
        vdot_mj = np.linalg.solve(T, data.qacc)
        for key, a, b in (
            ("mass_matrix", M, T.T @ M_mj @ T),
            ("bias", bias, T.T @ data.qfrc_bias),
            ("acceleration", vdot, vdot_mj),
        ):
            worst[key] = max(worst[key], float(np.max(np.abs(a - b)) / np.max(np.abs(a))))
    total = float(plant.CalcTotalMass(context))
    return dict(
        samples=float(samples),
        mass_matrix_rel=worst["mass_matrix"],
        bias_rel=worst["bias"],
        acceleration_rel=worst["acceleration"],
        total_mass_kg=total,
        total_mass_diff_kg=abs(total - float(np.sum(model.body_mass))),
    )


# Where the open-loop arm starts, rad: mildly bent, near its hanging rest. From the
# standard pose (main_tail: elbow bent 1.2 rad) the un-held arm falls and its wrist swings past the
# joint limits within seconds (neither the continuous plant nor MuJoCo here enforce them).
OPEN_LOOP_Q_ARM0 = (0.2, 0.3, -0.2, -0.4, 0.3, 0.3, 0.0)


class OpenLoopProfile:
    """The open-loop input of ``compare_open_loop``, a function of time only.

    Arm joint torques: per joint, ``M_ii(q_start) · a`` times the mean of three cosines
    (0.5–2.5 Hz), i.e. an angular acceleration of amplitude ``a = arm_acceleration_rad_s2``
    on each joint alone. Cosines, not sines: a joint without a restoring torque then
    swings about an offset instead of drifting away.
    Fuselage wrench in W at a point fixed in the fuselage: a lift equal to the total
    weight plus sines of amplitude ``force_N`` (three forces) and ``torque_N_m`` (three
    torques), 0.2–1.2 Hz.
    """

    def __init__(
        self,
        am,
        q_start,
        *,
        arm_acceleration_rad_s2: float = 2.0,
        force_N: float = 40.0,
        torque_N_m: float = 15.0,
        seed: int = 1,
    ):
        rng = np.random.default_rng(seed)
        plant = am.plant
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, q_start)
        self.weight_N = float(plant.CalcTotalMass(context)) * -plant.gravity_field().gravity_vector()[2]
        v_arm = [joint.velocity_start() for joint in am.arm_joints]
        self._arm_amplitude = arm_acceleration_rad_s2 * np.diag(plant.CalcMassMatrix(context))[v_arm]
        self._arm_w = 2 * np.pi * rng.uniform(0.5, 2.5, (7, 3))
        self._wrench_amplitude = np.array([torque_N_m] * 3 + [force_N] * 3)
        self._wrench_w = 2 * np.pi * rng.uniform(0.2, 1.2, 6)
        self._wrench_phase = rng.uniform(0, 2 * np.pi, 6)

    def arm_torque(self, t: float) -> np.ndarray:
        """Joint torques τ1..τ7, N m."""
        return self._arm_amplitude * np.mean(np.cos(self._arm_w * t), axis=1)

    def fuselage_wrench(self, t: float) -> np.ndarray:
        """[torque (3), N m; force (3), N], in W."""
        wrench = self._wrench_amplitude * np.sin(self._wrench_w * t + self._wrench_phase)
        wrench[5] += self.weight_N
        return wrench


def _drake_open_loop(
    mj: MujocoAerialManipulator, profile, q0, v0, steps: int, dt: float, integrator: str, accuracy: float
):
    """(positions at every sample, wall time s, steps taken) of the Drake plant driven by
    ``profile``, the input held over each sample period ``dt``."""
    am, model = mj.am, mj.model
    plant = am.plant
    simulator = Simulator(plant)
    context = simulator.get_mutable_context()
    plant.SetPositions(context, q0)
    plant.SetVelocities(context, v0)
    _set_integrator(simulator, integrator, dt, accuracy)
    actuation = plant.get_actuation_input_port()
    spatial = plant.get_applied_spatial_force_input_port()
    force = ExternallyAppliedSpatialForce()
    force.body_index = am.fuselage.index()
    # MuJoCo body frame = Drake body frame, so body_ipos is p_BoBq_B.
    force.p_BoBq_B = np.array(model.body_ipos[mj.fuselage_id])

    def drake_input(t):
        actuation.FixValue(context, profile.arm_torque(t))
        wrench = profile.fuselage_wrench(t)
        force.F_Bq_W = SpatialForce(wrench[:3], wrench[3:])
        spatial.FixValue(context, [force])

    q = np.zeros((steps + 1, plant.num_positions()))
    q[0] = q0
    start = time.perf_counter()
    drake_input(0.0)
    simulator.Initialize()
    for k in range(1, steps + 1):
        simulator.AdvanceTo(k * dt)
        q[k] = plant.GetPositions(context)
        drake_input(k * dt)
    return q, time.perf_counter() - start, simulator.get_integrator().get_num_steps_taken()


def _mujoco_open_loop(mujoco, mj: MujocoAerialManipulator, profile, q0, v0, steps: int, dt: float, substeps: int):
    """(Drake-ordered positions at every sample, wall time s) of the MuJoCo model driven
    by ``profile``; ``xfrc_applied`` is [force; torque] in W at the body's CoM."""
    model, smap = mj.model, mj.state_map
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = smap.to_mujoco(q0, v0)
    q = np.zeros((steps + 1, len(q0)))
    q[0] = q0
    actuators = list(mj.actuator_ids)
    start = time.perf_counter()
    for k in range(steps):
        data.ctrl[actuators] = profile.arm_torque(k * dt)
        wrench = profile.fuselage_wrench(k * dt)
        data.xfrc_applied[mj.fuselage_id, :3] = wrench[3:]
        data.xfrc_applied[mj.fuselage_id, 3:] = wrench[:3]
        mujoco.mj_step(model, data, substeps)
        q[k + 1] = smap.from_mujoco(data.qpos, data.qvel)[0]
    return q, time.perf_counter() - start


def compare_open_loop(
    scenario: Scenario | None = None,
    duration_s: float = 5.0,
    dt: float = 1e-3,
    *,
    mujoco_substeps: int = 10,
    drake_integrator: str = "runge_kutta5",
    drake_accuracy: float = 1e-12,
    q_arm0=None,
    profile_kwargs=None,
) -> dict:
    """Drives Drake and MuJoCo with one ``OpenLoopProfile`` held for ``dt`` s at a time.

    MuJoCo: RK4 at ``dt / mujoco_substeps``, the input set before each ``dt``. Drake: the
    continuous plant with ``drake_integrator`` at ``drake_accuracy`` (max step ``dt``),
    stopped at every sample, so the input is constant over each step. The fuselage
    wrench acts at the MuJoCo fuselage body's CoM (where ``xfrc_applied`` acts; the
    fuselage CoM Ho unless a point mass was merged into it), the same body-fixed point
    in Drake. Both start at rest at the origin, the arm at ``q_arm0`` (default
    ``OPEN_LOOP_Q_ARM0``).

    Returns the largest deviations over the samples — arm angles (rad), fuselage
    position (m), attitude (rad, angle of R_drakeᵀ R_mujoco) — and the size of the motion
    (largest |q − q0|, fuselage displacement and rotation, and the arm's smallest margin
    to its joint limits, rad), so that small deviations mean something; wall times in s.
    """
    mujoco = _mujoco()
    mj = make_mujoco_model(_flying(scenario), timestep_s=dt / mujoco_substeps, integrator="RK4")
    am, model = mj.am, mj.model
    plant = am.plant
    steps = int(round(duration_s / dt))
    q0 = plant.GetPositions(plant.CreateDefaultContext()).copy()
    for joint, angle in zip(am.arm_joints, q_arm0 if q_arm0 is not None else OPEN_LOOP_Q_ARM0):
        q0[joint.position_start()] = angle
    v0 = np.zeros(plant.num_velocities())
    profile = OpenLoopProfile(am, q0, **(profile_kwargs or {}))

    q_drake, drake_wall, drake_steps = _drake_open_loop(
        mj, profile, q0, v0, steps, dt, drake_integrator, drake_accuracy
    )
    q_mujoco, mujoco_wall = _mujoco_open_loop(mujoco, mj, profile, q0, v0, steps, dt, mujoco_substeps)
    f = am.floating_joint.position_start()
    rpy, p = slice(f, f + 3), slice(f + 3, f + 6)
    arm = np.array([joint.position_start() for joint in am.arm_joints])
    lower = np.array([joint.position_lower_limits()[0] for joint in am.arm_joints])
    upper = np.array([joint.position_upper_limits()[0] for joint in am.arm_joints])
    R_drake = [rotation_WH(q[rpy]) for q in q_drake]
    R_mujoco = [rotation_WH(q[rpy]) for q in q_mujoco]
    return dict(
        duration_s=float(duration_s),
        dt_s=float(dt),
        mujoco_step_s=float(model.opt.timestep),
        drake_accuracy=float(drake_accuracy),
        drake_steps=float(drake_steps),
        arm_q_max_dev_rad=float(np.max(np.abs(q_drake[:, arm] - q_mujoco[:, arm]))),
        fuselage_position_max_dev_m=float(np.max(np.linalg.norm(q_drake[:, p] - q_mujoco[:, p], axis=1))),
        fuselage_rotation_max_dev_rad=max(_rotation_angle(a, b) for a, b in zip(R_drake, R_mujoco)),
        arm_q_range_rad=float(np.max(np.abs(q_drake[:, arm] - q0[arm]))),
        fuselage_displacement_m=float(np.max(np.linalg.norm(q_drake[:, p] - q0[p], axis=1))),
        fuselage_rotation_range_rad=max(_rotation_angle(R_drake[0], R) for R in R_drake),
        arm_limit_margin_rad=float(np.min(np.minimum(q_drake[:, arm] - lower, upper - q_drake[:, arm]))),
        drake_wall_s=float(drake_wall),
        mujoco_wall_s=float(mujoco_wall),
    )


class HoverLaw:
    """A hover controller in plain numpy written for this comparison, the same for both
    engines: each engine's adapter only turns its state into this law's arguments and
    the law's outputs into its inputs.

    It is *not* the repository's helicopter controller (``control/helicopter.py``: Euler
    angles through Q⁻¹, the rotor's lags and gyroscopic term, blocks D/D̃, C); MuJoCo has
    no rotor model, so the law acts on the fuselage directly. It uses the scenario's gains
    in a geometric form. Helicopter, every ``helicopter_period_s``: desired acceleration
    ``a = k_p (p_d − p) − k_v v``, lift vector ``f = m (a + g ẑ)``, desired attitude R_d
    (z along f, heading ψ_d); attitude error ``e_R = ½ (R_dᵀR − RᵀR_d)^∨``, rate command
    ``ω_d = −K_q e_R`` and ``α_d = K_u (ω_d − ω)`` (body axes; the third entries are the
    yaw gains), hub torque ``τ = J α_d + ω × J ω + τ_ff`` (J: the fuselage's inertia about
    Ho), lift ``(f · z_H) z_H``. ``τ_ff``, the arm's gravity moment about Ho at hover,
    lets the hover hold without an attitude error.
    Arm, every ``arm_period_s``: ``τ = K (q_d − q) − D q̇ + g(q_d)`` with the scenario's
    ``arm_hold`` gains and the hover's gravity torques as a constant feed-forward.
    """

    def __init__(
        self,
        *,
        mass_kg,
        gravity_m_s2,
        J_H,
        torque_ff_H,
        p_d_W,
        yaw_d,
        k_p,
        k_v,
        K_q,
        K_u,
        q_d,
        K_arm,
        D_arm,
        tau_ff_arm,
        helicopter_period_s=0.01,
        arm_period_s=0.001,
    ):
        self.mass_kg, self.gravity_m_s2 = float(mass_kg), float(gravity_m_s2)
        self.J_H, self.torque_ff_H = np.asarray(J_H, float), np.asarray(torque_ff_H, float)
        self.p_d_W, self.yaw_d = np.asarray(p_d_W, float), float(yaw_d)
        self.k_p, self.k_v = float(k_p), float(k_v)
        self.K_q, self.K_u = np.asarray(K_q, float), np.asarray(K_u, float)
        self.q_d, self.K_arm, self.D_arm = (np.asarray(x, float) for x in (q_d, K_arm, D_arm))
        self.tau_ff_arm = np.asarray(tau_ff_arm, float)
        self.helicopter_period_s, self.arm_period_s = float(helicopter_period_s), float(arm_period_s)
        self._e_z = np.array([0.0, 0.0, 1.0])
        self._heading = np.array([math.cos(self.yaw_d), math.sin(self.yaw_d), 0.0])

    @staticmethod
    def from_plant(am, scenario: Scenario, p_d_W=(0.0, 0.0, 0.0), yaw_d: float = 0.0) -> "HoverLaw":
        """The law for ``am`` (the nominal plant) hovering at ``p_d_W``, the arm held at the
        plant's default (the scenario's initial) pose q0."""
        plant = am.plant
        context = plant.CreateDefaultContext()
        q_d = [joint.get_angle(context) for joint in am.arm_joints]
        # Gravity's generalized force at hover (fuselage level, yaw 0: W axes = H axes);
        # −τ_g holds it. The floating joint's part is [torque about Ho; force].
        tau_g = plant.CalcGravityGeneralizedForces(context)
        w = am.floating_joint.velocity_start()
        gains = scenario.helicopter_control
        return HoverLaw(
            mass_kg=plant.CalcTotalMass(context),
            gravity_m_s2=scenario.gravity_m_s2,
            J_H=am.fuselage.default_spatial_inertia().CalcRotationalInertia().CopyToFullMatrix3(),
            torque_ff_H=-tau_g[w : w + 3],
            p_d_W=p_d_W,
            yaw_d=yaw_d,
            k_p=gains.k_p_1_s2,
            k_v=gains.k_v_1_s,
            K_q=[gains.k_q_1_s, gains.k_q_1_s, gains.k_yaw_1_s],
            K_u=[gains.k_u_1_s, gains.k_u_1_s, gains.k_yaw_rate_1_s],
            q_d=q_d,
            K_arm=scenario.arm_hold.stiffness_N_m_rad,
            D_arm=scenario.arm_hold.damping_N_m_s_rad,
            tau_ff_arm=-tau_g[[joint.velocity_start() for joint in am.arm_joints]],
        )

    def helicopter(self, p_WH, R_WH, v_WH_W, w_WH_W) -> np.ndarray:
        """Fuselage wrench [torque about Ho (3), N m; force (3), N], both in W."""
        a = self.k_p * (self.p_d_W - p_WH) - self.k_v * v_WH_W
        f = self.mass_kg * (a + self.gravity_m_s2 * self._e_z)
        z_d = f / math.sqrt(f @ f)
        y_d = cross3(z_d, self._heading)
        y_d /= math.sqrt(y_d @ y_d)
        R_d = np.array((cross3(y_d, z_d), y_d, z_d)).T
        E = R_d.T @ R_WH
        e_R = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        w = R_WH.T @ w_WH_W
        alpha = self.K_u * (-self.K_q * e_R - w)
        J = self.J_H
        torque_H = J @ alpha + cross3(w, J @ w) + self.torque_ff_H
        z_H = R_WH[:, 2]
        return np.concatenate((R_WH @ torque_H, (f @ z_H) * z_H))

    def arm(self, q, v) -> np.ndarray:
        """Joint torques τ1..τ7, N m."""
        return self.K_arm * (self.q_d - q) - self.D_arm * v + self.tau_ff_arm


# The hover run starts off the hover point, at rest, so that every loop works:
# fuselage position (m, W) and roll-pitch-yaw (rad), arm angles (rad, added to q0).
HOVER_P0_W = (0.04, -0.03, 0.02)
HOVER_RPY0 = (0.03, -0.02, 0.05)
HOVER_DQ_ARM0 = (0.1, -0.1, 0.1, 0.1, -0.1, 0.1, -0.1)


def _hover_initial_state(am):
    """Drake (q, v) of the hover run's start."""
    plant = am.plant
    q = plant.GetPositions(plant.CreateDefaultContext()).copy()
    start = am.floating_joint.position_start()
    q[start : start + 3] = HOVER_RPY0
    q[start + 3 : start + 6] = HOVER_P0_W
    for joint, dq in zip(am.arm_joints, HOVER_DQ_ARM0):
        q[joint.position_start()] += dq
    return q, np.zeros(plant.num_velocities())


def _contiguous(indices):
    """A slice for consecutive indices (basic indexing: a view, faster than fancy indexing)."""
    indices = [int(i) for i in indices]
    if indices != list(range(indices[0], indices[0] + len(indices))):
        return np.array(indices)
    return slice(indices[0], indices[0] + len(indices))


def _mujoco_hover(
    mj: MujocoAerialManipulator,
    law: HoverLaw,
    q0,
    v0,
    duration_s: float,
    physics_step_s: float,
    integrator: str,
    record: bool = False,
):
    """Runs the law on MuJoCo: (wall s, Drake q at the helicopter samples and at the end
    if ``record``, else at the end only (rows))."""
    mujoco = _mujoco()
    model = mj.model
    model.opt.timestep = physics_step_s
    model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    substeps = int(round(law.arm_period_s / physics_step_s))
    arm_per_helicopter = int(round(law.helicopter_period_s / law.arm_period_s))
    periods = int(round(duration_s / law.arm_period_s))
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = mj.state_map.to_mujoco(q0, v0)

    def address(joint, table):
        return int(table[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint.name())])

    arm_q = _contiguous([address(j, model.jnt_qposadr) for j in mj.am.arm_joints])
    arm_v = _contiguous([address(j, model.jnt_dofadr) for j in mj.am.arm_joints])
    free_q = address(mj.am.floating_joint, model.jnt_qposadr)
    free_v = address(mj.am.floating_joint, model.jnt_dofadr)
    p, quat = slice(free_q, free_q + 3), slice(free_q + 3, free_q + 7)
    v, w_B = slice(free_v, free_v + 3), slice(free_v + 3, free_v + 6)
    ctrl = _contiguous(mj.actuator_ids)
    R = np.zeros(9)
    qpos, qvel, xfrc = data.qpos, data.qvel, data.xfrc_applied[mj.fuselage_id]
    samples = []
    start = time.perf_counter()
    for k in range(periods):
        if k % arm_per_helicopter == 0:
            if record:
                samples.append(qpos.copy())
            mujoco.mju_quat2Mat(R, qpos[quat])
            R_WH = R.reshape(3, 3)
            wrench = law.helicopter(qpos[p], R_WH, qvel[v], R_WH @ qvel[w_B])
            # xfrc_applied: [force; torque] in W at the body's CoM (= Ho, checked).
            xfrc[:3] = wrench[3:]
            xfrc[3:] = wrench[:3]
        data.ctrl[ctrl] = law.arm(qpos[arm_q], qvel[arm_v])
        mujoco.mj_step(model, data, substeps)
    wall = time.perf_counter() - start
    samples.append(qpos.copy())
    return wall, np.array([mj.state_map.from_mujoco(x, np.zeros(model.nv))[0] for x in samples])


class HoverLawSystem(LeafSystem):
    """``HoverLaw`` as sampled controllers: two periodic discrete updates (helicopter,
    arm) read the plant's state and hold their outputs until the next sample (ZOH).

    The outputs are the discrete state itself, so no Python runs per derivative
    evaluation. Simulation only: a plain, discrete LeafSystem (not linearisable).

    With a continuous plant the samples are at k·period. A discrete plant (step h)
    updates at the same instants and would read the outputs of the sample before (an
    extra step of delay); with ``plant_time_step_s`` = h the arm samples at k·h + h/2
    and the helicopter at (k + 1)·period − h/2, where the plant's state is already that
    of the next step, and an initialization update covers t = 0. Either way the plant
    steps from x_k with u_k = law(x_k), as in the MuJoCo loop.

    .. pydrake_system::

        name: HoverLawSystem
        input_ports:
        - plant_state
        output_ports:
        - generalized_force
        - arm_torque
    """

    def __init__(self, law: HoverLaw, am, plant_time_step_s: float = 0.0):
        LeafSystem.__init__(self)
        plant = am.plant
        self._law = law
        nq, nv = plant.num_positions(), plant.num_velocities()
        f_q, f_v = am.floating_joint.position_start(), am.floating_joint.velocity_start()
        self._rpy, self._p = slice(f_q, f_q + 3), slice(f_q + 3, f_q + 6)
        self._w, self._v = slice(nq + f_v, nq + f_v + 3), slice(nq + f_v + 3, nq + f_v + 6)
        self._wrench = slice(f_v, f_v + 6)
        self._arm_q = _contiguous([j.position_start() for j in am.arm_joints])
        self._arm_v = _contiguous([nq + j.velocity_start() for j in am.arm_joints])
        self._tau = np.zeros(nv)
        self._state_port = self.DeclareVectorInputPort("plant_state", nq + nv)
        self._force_index = self.DeclareDiscreteState(nv)
        self._arm_index = self.DeclareDiscreteState(len(am.arm_joints))
        self.DeclareStateOutputPort("generalized_force", self._force_index)
        self.DeclareStateOutputPort("arm_torque", self._arm_index)
        h = plant_time_step_s
        self.DeclareInitializationDiscreteUpdateEvent(self._update_both)
        helicopter_offset_s = law.helicopter_period_s - h / 2 if h > 0 else 0.0
        self.DeclarePeriodicDiscreteUpdateEvent(law.helicopter_period_s, helicopter_offset_s, self._update_helicopter)
        self.DeclarePeriodicDiscreteUpdateEvent(law.arm_period_s, h / 2, self._update_arm)

    def _update_both(self, context, discrete_state):
        self._update_helicopter(context, discrete_state)
        self._update_arm(context, discrete_state)

    def _update_helicopter(self, context, discrete_state):
        x = self._state_port.Eval(context)
        # The RPY floating joint's v is [w_WH_W, v_WHo_W], so its generalized force is
        # the [torque about Ho; force] in W.
        self._tau[self._wrench] = self._law.helicopter(x[self._p], rotation_WH(x[self._rpy]), x[self._v], x[self._w])
        discrete_state.get_mutable_vector(self._force_index).SetFromVector(self._tau)

    def _update_arm(self, context, discrete_state):
        x = self._state_port.Eval(context)
        discrete_state.get_mutable_vector(self._arm_index).SetFromVector(self._law.arm(x[self._arm_q], x[self._arm_v]))


def _drake_hover_diagram(scenario: Scenario, law: HoverLaw, time_step_s: float):
    """The plant (continuous, or discrete at ``time_step_s`` > 0) and a ``HoverLawSystem``."""
    am = make_nominal_plant(scenario, time_step=time_step_s)
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", am.plant)
    controller = builder.AddNamedSystem("hover_law", HoverLawSystem(law, am, time_step_s))
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("plant_state"))
    builder.Connect(controller.GetOutputPort("generalized_force"), plant.get_applied_generalized_force_input_port())
    builder.Connect(controller.GetOutputPort("arm_torque"), plant.get_actuation_input_port())
    diagram = builder.Build()
    diagram.set_name("crossval_hover")
    return diagram, am


# Closed-loop configurations; name -> settings. Drake: plant time step (0: continuous),
# integrator (a ResetIntegratorFromFlags name), target accuracy, max step (s). The 1 kHz
# arm samples cap every integrator step at 1 ms.
DRAKE_HOVER_CONFIGS = {
    "rk3_1e-4": dict(time_step_s=0.0, integrator="runge_kutta3", accuracy=1e-4, max_step_s=1e-3),
    "rk2_1ms": dict(time_step_s=0.0, integrator="runge_kutta2", accuracy=0.0, max_step_s=1e-3),
    "semi_explicit_euler_1ms": dict(time_step_s=0.0, integrator="semi_explicit_euler", accuracy=0.0, max_step_s=1e-3),
    "discrete_1ms": dict(time_step_s=1e-3, integrator=None, accuracy=0.0, max_step_s=1e-3),
}
# MuJoCo: physics step (s; divides the arm period) and integrator.
MUJOCO_HOVER_CONFIGS = {
    "rk4_1ms": dict(physics_step_s=1e-3, integrator="RK4"),
    "euler_1ms": dict(physics_step_s=1e-3, integrator="Euler"),
    "implicitfast_1ms": dict(physics_step_s=1e-3, integrator="implicitfast"),
}
# The reference every configuration is measured against (Drake's RK5 held to 1e-12),
# and MuJoCo's most accurate run (RK4 at 0.1 ms), which must agree with it.
_DRAKE_REFERENCE = dict(time_step_s=0.0, integrator="runge_kutta5", accuracy=1e-12, max_step_s=1e-3)
_MUJOCO_REFERENCE = dict(physics_step_s=1e-4, integrator="RK4")


class _DrakeHover:
    """A built Drake hover loop whose simulator reruns from the start."""

    def __init__(self, scenario, law, config):
        self.law = law
        self.diagram, self.am = _drake_hover_diagram(scenario, law, config["time_step_s"])
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.plant = self.am.plant
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        if config["integrator"] is not None:
            _set_integrator(self.simulator, config["integrator"], config["max_step_s"], config["accuracy"])
        self._initial = self.diagram.CreateDefaultContext()
        f = self.am.floating_joint.position_start()
        self._p = slice(f + 3, f + 6)

    def run(self, q0, v0, duration_s, record=False):
        """(wall s, q at the helicopter samples and at the end if ``record``, else at the
        end only (rows)). Stopping at the samples changes nothing: they are event times."""
        self.context.SetTimeStateAndParametersFrom(self._initial)
        self.plant.SetPositions(self.plant_context, q0)
        self.plant.SetVelocities(self.plant_context, v0)
        samples = []
        start = time.perf_counter()
        self.simulator.Initialize()
        if record:
            period = self.law.helicopter_period_s
            for k in range(int(round(duration_s / period))):
                self.simulator.AdvanceTo(k * period)
                samples.append(self.plant.GetPositions(self.plant_context).copy())
        self.simulator.AdvanceTo(duration_s)
        wall = time.perf_counter() - start
        samples.append(self.plant.GetPositions(self.plant_context).copy())
        return wall, np.array(samples)


def _difference(am, q_a, q_b) -> dict:
    """Largest differences over the rows of two trajectories (Drake q per row)."""
    f = am.floating_joint.position_start()
    arm = [j.position_start() for j in am.arm_joints]
    q_a, q_b = np.atleast_2d(q_a), np.atleast_2d(q_b)
    p = slice(f + 3, f + 6)
    return dict(
        position_m=float(np.max(np.linalg.norm(q_a[:, p] - q_b[:, p], axis=1))),
        rotation_rad=max(
            _rotation_angle(rotation_WH(a[f : f + 3]), rotation_WH(b[f : f + 3])) for a, b in zip(q_a, q_b)
        ),
        arm_rad=float(np.max(np.abs(q_a[:, arm] - q_b[:, arm]))),
    )


def compare_closed_loop_hover(
    scenario: Scenario | None = None,
    duration_s: float = 10.0,
    *,
    repeats: int = 3,
    drake_configs=None,
    mujoco_configs=None,
    tolerance: float = 1e-6,
) -> dict:
    """One ``HoverLaw`` (helicopter 100 Hz, arm 1 kHz) closing the loop on Drake and on MuJoCo.

    The run starts off the hover point (``HOVER_P0_W``, ``HOVER_RPY0``, arm q0 +
    ``HOVER_DQ_ARM0``), at rest. Every configuration in ``drake_configs`` /
    ``mujoco_configs`` (names of ``DRAKE_HOVER_CONFIGS`` / ``MUJOCO_HOVER_CONFIGS``;
    default all) runs once recorded at the helicopter samples — ``*_error_*``: its largest
    distance from the reference run (Drake RK5, accuracy 1e-12) — and ``repeats`` times
    untouched: ``*_wall_s`` is the fastest (building and compiling excluded).
    ``references_*``: MuJoCo RK4 at 0.1 ms against that reference;
    ``*_reference_max_distance_m``: how far Ho strays from the hover point.

    ``drake_over_mujoco`` compares the fastest configuration of each engine whose position
    (m), attitude and arm angles (rad) stay within ``tolerance`` of the reference
    (``drake_config``, ``mujoco_config``); ``max_*``/``final_*``: the largest and the
    final differences between those two runs.
    """
    scenario = _flying(scenario)
    drake_names = list(drake_configs if drake_configs is not None else DRAKE_HOVER_CONFIGS)
    mujoco_names = list(mujoco_configs if mujoco_configs is not None else MUJOCO_HOVER_CONFIGS)
    mj = make_mujoco_model(scenario)
    if np.linalg.norm(mj.model.body_ipos[mj.fuselage_id]) > 1e-12:
        # MuJoCo applies the wrench at the body's CoM, Drake's generalized force at Ho.
        raise ValueError(
            "compare_closed_loop_hover: the MuJoCo fuselage body's CoM must be the "
            "fuselage origin Ho (a point-mass fuselage payload moves it)"
        )
    law = HoverLaw.from_plant(mj.am, scenario)
    q0, v0 = _hover_initial_state(mj.am)
    p = slice(mj.am.floating_joint.position_start() + 3, mj.am.floating_joint.position_start() + 6)

    _, reference = _DrakeHover(scenario, law, _DRAKE_REFERENCE).run(q0, v0, duration_s, record=True)
    _, mujoco_reference = _mujoco_hover(mj, law, q0, v0, duration_s, record=True, **_MUJOCO_REFERENCE)

    def farthest(run):
        return float(np.max(np.linalg.norm(run[:, p] - law.p_d_W, axis=1)))

    result = dict(
        duration_s=float(duration_s),
        repeats=float(repeats),
        tolerance=float(tolerance),
        helicopter_period_s=law.helicopter_period_s,
        arm_period_s=law.arm_period_s,
        initial_distance_m=float(np.linalg.norm(HOVER_P0_W)),
        drake_reference_max_distance_m=farthest(reference),
        mujoco_reference_max_distance_m=farthest(mujoco_reference),
    )
    result.update({f"references_{k}": v for k, v in _difference(mj.am, reference, mujoco_reference).items()})

    recorded, accurate = {}, {"drake": [], "mujoco": []}

    def measure(engine, name, run):
        key = f"{engine}_{name}"
        _, recorded[key] = run(record=True)
        wall = min(run()[0] for _ in range(repeats))
        result[f"{key}_wall_s"] = float(wall)
        errors = _difference(mj.am, recorded[key], reference)
        result.update({f"{key}_error_{k}": v for k, v in errors.items()})
        if max(errors.values()) <= tolerance:
            accurate[engine].append((wall, name))

    for name in drake_names:
        loop = _DrakeHover(scenario, law, DRAKE_HOVER_CONFIGS[name])
        measure("drake", name, lambda record=False: loop.run(q0, v0, duration_s, record=record))
    for name in mujoco_names:
        config = MUJOCO_HOVER_CONFIGS[name]
        measure(
            "mujoco", name, lambda record=False: _mujoco_hover(mj, law, q0, v0, duration_s, record=record, **config)
        )
    if not accurate["drake"] or not accurate["mujoco"]:
        raise RuntimeError(f"no configuration of each engine stays within {tolerance} of the reference: {result}")
    (drake_wall, drake_name), (mujoco_wall, mujoco_name) = min(accurate["drake"]), min(accurate["mujoco"])
    result.update(
        drake_config=drake_name,
        mujoco_config=mujoco_name,
        drake_wall_s=float(drake_wall),
        mujoco_wall_s=float(mujoco_wall),
        drake_over_mujoco=float(drake_wall / mujoco_wall),
    )
    drake_run, mujoco_run = recorded[f"drake_{drake_name}"], recorded[f"mujoco_{mujoco_name}"]
    result.update({f"max_{k}": v for k, v in _difference(mj.am, drake_run, mujoco_run).items()})
    result.update({f"final_{k}": v for k, v in _difference(mj.am, drake_run[-1], mujoco_run[-1]).items()})
    return result


# The open loop's and the closed-loop hover's durations, s: (full, quick). Half a second
# of the open loop already moves the arm 0.55 rad and the fuselage 6.7 cm.
OPEN_LOOP_S = (5.0, 0.5)
CLOSED_LOOP_S = (10.0, 0.5)


def mujoco_crossval(quick: bool = False, repeat: int = 3) -> dict:
    """Mass matrices (both airframes), the open loop (``OPEN_LOOP_S``: 5 s; quick 0.5 s) and
    the closed-loop hover (``CLOSED_LOOP_S``: 10 s; quick 0.5 s; wall times the fastest of
    ``repeat``) of the default scenario, for ``bench.json``."""
    mujoco = _mujoco()
    mass_matrix = {}
    for airframe in ("main_tail", "flettner"):
        scenario = Scenario()
        scenario.airframe.name = airframe
        mass_matrix[airframe] = mass_matrix_agreement(scenario.validate())
    return dict(
        mujoco_version=mujoco.__version__,
        mass_matrix=mass_matrix,
        open_loop=compare_open_loop(duration_s=OPEN_LOOP_S[quick]),
        closed_loop=compare_closed_loop_hover(duration_s=CLOSED_LOOP_S[quick], repeats=repeat),
    )
