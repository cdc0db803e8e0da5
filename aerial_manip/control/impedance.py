"""Manipulator control of paper sec. III: Cartesian impedance with null-space CoG control.

``CartesianImpedanceController`` computes the desired joint torque of eq. (11),

    τ_d = τ_Cart + τ_wall + τ_NSp + g(q),

- ``τ_Cart = J_qᵀ (K_x (x_d − x) + D_x (ẋ_d − ẋ))``, eq. (12). The paper writes
  ``x − x_d`` with the sign folded into its convention; here the virtual spring
  *pulls the end-effector toward the target*: K_x, D_x are positive definite and
  the Cartesian wrench is target minus actual.
- ``τ_NSp = (I − (J⁺J)ᵀ) τ_CoG``, eq. (16), ``τ_CoG = J_4ᵀ f_CoG``, eq. (13), with
  ``f_CoG = −k_cog d_P,CoG − c_cog ḋ_P,CoG`` (eqs. 14–15) a force on the elbow (origin
  of ``lwr_link_4``, the 4th joint; or, ``cog_force_point: cog``, on the CoG itself),
  plus a small joint damping of the self-motion, pulling the arm's centre of mass toward a
  vertical plane P (mode ``plane``, 7 DoF) or toward the helicopter's yaw axis
  (mode ``yaw_axis``, 8 DoF: helicopter yaw is the first joint of the chain; the
  yaw's share becomes the output ``yaw_target`` for the helicopter's yaw loop).
  J⁺ is the *damped* pseudo-inverse ``Jᵀ (J Jᵀ + λ² I)⁻¹``, so a nearly degenerate
  wrist (as in the paper's experiment) keeps every torque bounded; λ = 0 gives the
  Moore–Penrose projector of eq. (16).
- ``g(q)``: gravity compensation of the controller's nominal model at the
  *measured* fuselage attitude (input ``fuselage_state``) — "we get the actual
  gravitation from the on-board attitude sensors" (sec. III).
- ``τ_wall``: a virtual protection wall, a half-space boundary fixed in the arm
  base frame m; a spring-damper force along the wall normal only (so the
  end-effector slides along it), mapped with ``J_qᵀ``.

The sum is clipped joint by joint to ``torque_limit_fraction`` × the LWR's effort
limits (a hard clip: continuous, differentiable everywhere except on the limit
itself; a linearisation at a saturated point sees the saturated joint as open).

Conventions. The end-effector E is the gripper tcp (``am.frame_E``). The Cartesian
coordinates are translational first: a 6-vector is ``[linear (3); angular (3)]``.
``x`` is the pose X_WE of E in the world, computed from the measured fuselage state
and arm state, so a world-fixed target stays fixed while the helicopter moves;
ẋ is E's spatial velocity in W (fuselage motion included). The orientation error
is ``e_R = 2 sin(θ/2) k`` for ``R_WEd R_WEᵀ = exp(θ k×)`` (twice the vector part of
the error quaternion: smooth, equal to the rotation vector to second order, good
up to |θ| → π). Errors are expressed in the axes of m (the arm base) before the
diagonal gains act, so ``stiffness_diag`` and ``damping_diag`` are diagonal in m.
``J_q`` is the spatial-velocity Jacobian of E in W w.r.t. the 7 arm-joint rates
only, i.e. E's Jacobian relative to m (fuselage attached), expressed in W.
"""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RollPitchYaw, inv
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector_, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from ..config import ConfigError, ImpedanceConfig, ProtectionWallConfig, Scenario  # noqa: F401 (re-export)
from ..frames import (ARM_STATE_SIZE, FUSELAGE_STATE_SIZE, NUM_ARM_JOINTS, cross3, distance_to_plane,
                      horizontal_offset_from_axis, rotation_WH, wrap_angle)
from .nominal import NUMERIC_SCALARS, NominalModel

_Z = np.array([0.0, 0.0, 1.0])

# ee_target layout: [p_WEd (3, m), rpy_WEd (3, rad), v_WEd_W (3, m/s), w_WEd_W (3, rad/s)].
EE_TARGET_SIZE = 12


def ee_target_vector(p_WE, rpy_WE, v_WE_W=(0.0, 0.0, 0.0), w_WE_W=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The ``ee_target`` input (12): [p_WEd (m), rpy_WEd (rad), v_WEd_W (m/s), w_WEd_W (rad/s)]."""
    return np.concatenate([np.asarray(x, float).ravel() for x in (p_WE, rpy_WE, v_WE_W, w_WE_W)])


def _orientation_error(R_WEd, R_WE):
    """2 sin(θ/2) k (in W) for R_WEd R_WEᵀ = exp(θ k×): rotates E toward the target."""
    R = R_WEd @ R_WE.T
    vee = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    # 1 + tr R = 4 cos²(θ/2); bounded away from 0 so that θ → π stays finite.
    c = 1.0 + R[0, 0] + R[1, 1] + R[2, 2]
    if c < 1e-6:
        c = c * 0.0 + 1e-6
    return vee / np.sqrt(c)


def _damped_pinv(J, damping: float):
    """Jᵀ (J Jᵀ + λ² I)⁻¹ for any scalar type (λ = 0: Moore–Penrose of a full-row-rank J)."""
    rows = J.shape[0]
    A = J @ J.T + (damping * damping) * np.eye(rows)
    if J.dtype == object:
        return J.T @ inv(A)
    return np.linalg.solve(A, J).T  # A is symmetric: (A⁻¹ J)ᵀ = Jᵀ A⁻¹


# float and AutoDiffXd only: a symbolic MultibodyPlant inside would make Drake's
# feedthrough inspection (and every symbolic use) intractably slow.
@TemplateSystem.define("CartesianImpedanceController_", T_list=NUMERIC_SCALARS)
def CartesianImpedanceController_(T):

    class Impl(LeafSystem_[T]):
        """Cartesian impedance + null-space CoG control of the LWR, eqs. (11)–(16).

        Inputs: ``arm_state`` (14: q, v of lwr_joint_1..7; rad, rad/s);
        ``fuselage_state`` (12: [rpy, p_WH, w_WH_W, v_WH_W], the measured fuselage
        state; with a fuselage welded to the world feed the constant weld pose, zeros);
        ``ee_target`` (12: [p_WEd (m), rpy_WEd (rad), v_WEd_W (m/s), w_WEd_W (rad/s)],
        the desired pose and twist of E in the world, see ``ee_target_vector``; with
        ``target_frame: base`` the same in the arm base frame m, [p_mEd, rpy_mEd,
        v_mEd_m, w_mEd_m], rates relative to m: it is placed in W with the measured
        fuselage state, whose position then cancels out of the error).

        Outputs: ``arm_torque`` (7, N m, τ_d of eq. 11, clipped to the limits);
        ``ee_position_error`` (3, m, p_WEd − p_WE in W); ``ee_position_m`` (3, m, the tcp
        in m from the measured joints); ``cog_distance`` (1, m: mode
        ``plane``: signed distance n̂·(r_CoG − p) of the arm CoG (8 links + gripper +
        payload) from P; mode ``yaw_axis``: its horizontal distance from the yaw axis);
        mode ``yaw_axis`` only: ``yaw_target`` (1, rad, for the helicopter's yaw loop).

        Mode ``yaw_axis``: the yaw axis is the vertical line z_W through the fuselage
        CoM Ho (p_WH). The 8-joint chain is [yaw, q1..q7]; the Jacobians of E and of the
        elbow get the yaw column (z_W; z_W × (p − p_WH)), d is the horizontal vector from
        the axis to the CoG. The yaw component τ_ψ of the 8-joint null-space torque
        ``N_8ᵀ (J_4,8ᵀ f_CoG + τ_home)`` (eq. 16 with the extended Jacobians; τ_home: a
        weak spring of the yaw joint to the home heading, parameter, set with
        ``set_yaw_target``) drives an admittance: the continuous state ψ_d (1, rad; the output ``yaw_target``)
        obeys ``ψ̇_d = clip(τ_ψ / b_ψ, ±yaw_rate_limit_rad_s)``, held (anti-windup)
        while ψ_d leads the measured yaw by more than ``yaw_offset_limit_rad`` in that
        direction. The yaw loop keeps its angle feedback, so a yaw disturbance torque
        gives a bounded yaw error, not a drift. Set ψ_d to the initial yaw with
        ``set_yaw_target`` (its default is 0). The arm's torques keep the 7-joint
        projector, so the yaw (moved by its own loop, not by a torque) cannot push the
        tcp off the target; the equilibria are those of the 8-joint scheme (τ_ψ = 0 and
        no 7-joint null-space torque); the Flettner's standard pose (CoG on the axis) is
        one.

        .. pydrake_system::

            name: CartesianImpedanceController
            input_ports:
            - arm_state
            - fuselage_state
            - ee_target
            output_ports:
            - arm_torque
            - ee_position_error
            - cog_distance
            - ee_position_m
            - yaw_target (mode yaw_axis only)
        """

        def _construct(self, scenario: Scenario, config: ImpedanceConfig, converter=None):
            LeafSystem_[T].__init__(self, converter)
            config.validate()
            self._scenario, self._config = scenario, config
            self._nominal = NominalModel(scenario, T)
            plant, am = self._nominal.plant, self._nominal.handles
            self._W = plant.world_frame()
            self._E = plant.get_frame(am.frame_E.index())
            self._m = plant.get_frame(am.frame_m.index())
            self._elbow = plant.get_frame(am.arm_bodies[4].body_frame().index())
            self._fuselage = plant.get_body(am.fuselage.index())
            self._instances = am.arm_and_gripper_instances()
            self._arm_v = np.array([plant.get_joint(j.index()).velocity_start() for j in am.arm_joints])
            limits = [am.plant.GetJointActuatorByName(j.name(), am.arm).effort_limit()
                      for j in am.arm_joints]
            self._torque_limit = config.torque_limit_fraction * np.asarray(limits)
            margin = config.joint_limit_margin_rad
            self._q_low = np.array([j.position_lower_limits()[0] + margin for j in am.arm_joints])
            self._q_high = np.array([j.position_upper_limits()[0] - margin for j in am.arm_joints])
            self._K = np.asarray(config.stiffness_diag, float)
            self._D = np.asarray(config.damping_diag, float)
            normal = np.asarray(config.plane_normal_H, float)
            self._n_H = normal / np.linalg.norm(normal)
            self._p_H = np.asarray(config.plane_point_H_m, float)
            wall = config.wall
            self._wall_n_m = np.asarray(wall.normal_m, float) / np.linalg.norm(wall.normal_m)
            self._yaw_mode = config.mode == "yaw_axis"
            self._target_in_base = config.target_frame == "base"
            X_Hm = am.plant.CalcRelativeTransform(am.plant.CreateDefaultContext(), am.fuselage.body_frame(), am.frame_m)
            self._R_Hm, self._p_Hm = X_Hm.rotation().matrix(), X_Hm.translation()

            self._arm_port = self.DeclareVectorInputPort("arm_state", ARM_STATE_SIZE)
            self._fuselage_port = self.DeclareVectorInputPort("fuselage_state", FUSELAGE_STATE_SIZE)
            self._target_port = self.DeclareVectorInputPort("ee_target", EE_TARGET_SIZE)
            states = {self._arm_port.ticket(), self._fuselage_port.ticket()}
            self._terms_cache = self.DeclareCacheEntry(
                description="torque terms",
                value_producer=ValueProducer(allocate=lambda: AbstractValue.Make(dict()),
                                             calc=self._calc_terms_cache),
                prerequisites_of_calc=states | {self._target_port.ticket()})
            self.DeclareVectorOutputPort("arm_torque", NUM_ARM_JOINTS, self._calc_torque,
                                         prerequisites_of_calc={self._terms_cache.ticket()})
            self.DeclareVectorOutputPort("ee_position_error", 3, self._calc_position_error,
                                         prerequisites_of_calc=states | {self._target_port.ticket()})
            self.DeclareVectorOutputPort("cog_distance", 1, self._calc_cog_distance,
                                         prerequisites_of_calc=states)
            self.DeclareVectorOutputPort("ee_position_m", 3, self._calc_position_m,
                                         prerequisites_of_calc={self._arm_port.ticket()})
            if self._yaw_mode:
                yaw_state = self.DeclareContinuousState(1)
                self.DeclareStateOutputPort("yaw_target", yaw_state)
                # The home heading ψ_home (rad) of the yaw joint's null-space spring.
                self._yaw_home_index = self.DeclareNumericParameter(BasicVector_[T]([0.0]))

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._scenario, other._config, converter=converter)

        # ----------------------------------------------------------------------------
        def _set_state(self, context):
            arm = self._arm_port.Eval(context)
            s = self._fuselage_port.Eval(context)
            self._nominal.set_state(s, arm)
            return arm, s

        def _cog(self, s, r=None):
            """(r_CoG in W, d: vector from P or the yaw axis to the CoG, signed or
            horizontal distance, unit normal of P in W or None); ``r``: the CoG if known."""
            r = r if r is not None else self._nominal.arm_cog_W()
            if self._yaw_mode:
                d, distance = horizontal_offset_from_axis(r, s[3:6])
                return r, d, distance, None
            distance, n_W = distance_to_plane(r, rotation_WH(s[0:3]), s[3:6], self._n_H, self._p_H)
            return r, distance * n_W, distance, n_W

        def _calc_cog_distance(self, context, output):
            _, s = self._set_state(context)
            output.SetFromVector([self._cog(s)[2]])

        def _calc_position_error(self, context, output):
            _, s = self._set_state(context)
            plant, pc = self._nominal.plant, self._nominal.context
            p_WE = plant.CalcRelativeTransform(pc, self._W, self._E).translation()
            output.SetFromVector(self._target_W(self._target_port.Eval(context), s)[0] - p_WE)

        def _calc_position_m(self, context, output):
            arm = self._arm_port.Eval(context)
            self._nominal.set_state(self._fuselage_port.Eval(context), arm)
            plant, pc = self._nominal.plant, self._nominal.context
            output.SetFromVector(plant.CalcRelativeTransform(pc, self._m, self._E).translation())

        def _target_W(self, target, s):
            """(p_WEd, R_WEd, v_WEd_W, w_WEd_W) of the ``ee_target`` input; a target in the
            base frame m is placed with the measured fuselage state ``s``."""
            R_d = rotation_WH(target[3:6])  # any roll-pitch-yaw to R, written out
            if not self._target_in_base:
                return target[0:3], R_d, target[6:9], target[9:12]
            R_WH, p_WH, w_W = rotation_WH(s[0:3]), s[3:6], s[6:9]
            R_Wm = R_WH @ self._R_Hm
            p = p_WH + R_WH @ self._p_Hm + R_Wm @ target[0:3]
            return (p, R_Wm @ R_d, s[9:12] + cross3(w_W, p - p_WH) + R_Wm @ target[6:9],
                    w_W + R_Wm @ target[9:12])

        def _calc_torque(self, context, output):
            output.SetFromVector(self.torque_terms(context)["total"])

        def DoCalcTimeDerivatives(self, context, derivatives):
            if not self._yaw_mode:
                return
            cfg = self._config
            terms = self.torque_terms(context)
            rate = terms["yaw_torque"] / cfg.yaw_joint_damping_N_m_s_rad
            limit = cfg.yaw_rate_limit_rad_s
            rate = min(max(rate, T(-limit)), T(limit))
            lead = context.get_continuous_state_vector()[0] - terms["yaw"]
            lead = wrap_angle(lead)
            if (lead > cfg.yaw_offset_limit_rad and rate > 0) or (
                    lead < -cfg.yaw_offset_limit_rad and rate < 0):
                rate = 0.0 * rate
            derivatives.get_mutable_vector().SetFromVector([rate])

        def set_yaw_target(self, context, yaw_rad) -> None:
            """Mode yaw_axis: sets the integrator ψ_d and the home heading ψ_home (rad) in
            this system's ``context``."""
            context.SetContinuousState([yaw_rad])
            context.get_mutable_numeric_parameter(self._yaw_home_index).SetAtIndex(0, yaw_rad)

        def torque_terms(self, context) -> dict:
            """The parts of τ_d (each 7, N m) at ``context``: ``cartesian``, ``wall``,
            ``null_space``, ``cog`` (τ_CoG before the projection, incl. the null-space
            joint damping), ``gravity``, ``total`` (clipped), ``unclipped``; plus ``J``
            (6×7 or 6×8, rows [v; w]), ``J_pinv``, ``cog_force`` (f_CoG, N, in W) and, in
            mode yaw_axis, ``yaw_torque`` (τ_ψ, N m) and ``yaw`` (measured ψ, rad)."""
            return self._terms_cache.Eval(context)

        def _calc_terms_cache(self, context, value):
            value.set_value(self._compute(context))

        def _compute(self, context) -> dict:
            cfg = self._config
            arm, s = self._set_state(context)
            target = self._target_port.Eval(context)
            kinematics = self._kinematics()
            F_W = self._cartesian_wrench(kinematics, self._target_W(target, s))
            J_q = kinematics["J_q"]
            tau_cart = J_q.T @ F_W
            tau_wall = self._wall_torque(kinematics, arm)
            tau_cog, f_cog, joint_damping = self._cog_torque(kinematics, arm, s)
            J_pinv = _damped_pinv(J_q, cfg.pinv_damping)
            tau_nsp = tau_cog - (J_pinv @ J_q).T @ tau_cog
            gravity = self._nominal.arm_gravity_compensation()
            unclipped = tau_cart + tau_wall + tau_nsp + gravity
            if T is float:
                total = np.clip(unclipped, -self._torque_limit, self._torque_limit)
            else:
                total = np.array([min(max(t, T(-lim)), T(lim)) for t, lim in zip(unclipped, self._torque_limit)])
            terms = dict(cartesian=tau_cart, wall=tau_wall, null_space=tau_nsp, cog=tau_cog, gravity=gravity,
                         unclipped=unclipped, total=total, J=J_q, J_pinv=J_pinv, cog_force=f_cog, wrench_W=F_W)
            if self._yaw_mode:
                terms.update(self._yaw_chain(context, kinematics, s, f_cog, joint_damping))
            return terms

        def _kinematics(self) -> dict:
            """Poses and Jacobians of the nominal model at the set state: E's pose X_WE
            (p_WE, R_WE), R_Wm, p_WmO, E's spatial velocity V_WE ([w; v]), J_q (6×7, rows
            [v; w], arm joints only), the CoG r and its Jacobian J_cog (3×7), and the
            force point of f_CoG: its position p_W4 and Jacobian J_4 (3×7)."""
            plant, pc, zero3 = self._nominal.plant, self._nominal.context, np.zeros(3)
            X_WE = plant.CalcRelativeTransform(pc, self._W, self._E)
            X_Wm = plant.CalcRelativeTransform(pc, self._W, self._m)
            J_full = plant.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, self._E, zero3, self._W, self._W)
            J_cog = plant.CalcJacobianCenterOfMassTranslationalVelocity(
                pc, self._instances, JacobianWrtVariable.kV, self._W, self._W)[:, self._arm_v]
            r = self._nominal.arm_cog_W()
            if self._config.cog_force_point == "cog":
                J_4, p_W4 = J_cog, r
            else:
                J_4 = plant.CalcJacobianTranslationalVelocity(
                    pc, JacobianWrtVariable.kV, self._elbow, zero3, self._W, self._W)[:, self._arm_v]
                p_W4 = plant.CalcRelativeTransform(pc, self._W, self._elbow).translation()
            return dict(p_WE=X_WE.translation(), R_WE=X_WE.rotation().matrix(), R_Wm=X_Wm.rotation().matrix(),
                        p_WmO=X_Wm.translation(), V_WE=J_full @ plant.GetVelocities(pc),
                        J_q=np.vstack([J_full[3:6][:, self._arm_v], J_full[0:3][:, self._arm_v]]),
                        r=r, J_cog=J_cog, J_4=J_4, p_W4=p_W4)

        def _cartesian_wrench(self, k: dict, target_W) -> np.ndarray:
            """The impedance wrench of eq. (12), [force; torque] in W, for the target pose
            and twist ``target_W`` (p, R, v, w in W); gains diagonal in m."""
            p_d, R_WEd, v_d, w_d = target_W
            R_Wm, V_WE = k["R_Wm"], k["V_WE"]
            error_W = np.concatenate([p_d - k["p_WE"], _orientation_error(R_WEd, k["R_WE"])])
            rate_error_W = np.concatenate([v_d - V_WE[3:6], w_d - V_WE[0:3]])
            F_m = (self._K * np.concatenate([R_Wm.T @ error_W[:3], R_Wm.T @ error_W[3:]])
                   + self._D * np.concatenate([R_Wm.T @ rate_error_W[:3], R_Wm.T @ rate_error_W[3:]]))
            return np.concatenate([R_Wm @ F_m[:3], R_Wm @ F_m[3:]])

        def _wall_torque(self, k: dict, arm) -> np.ndarray:
            """The protection wall, fixed in m: a normal force on E only, so it slides."""
            wall = self._config.wall
            tau = np.array([0.0 * arm[0]] * NUM_ARM_JOINTS)
            if not wall.enabled:
                return tau
            n_W = k["R_Wm"] @ self._wall_n_m
            penetration = wall.offset_m - n_W @ (k["p_WE"] - k["p_WmO"])
            if penetration > 0:
                v_rel_W = k["J_q"][0:3] @ arm[7:]  # E's velocity relative to m, in W
                force = wall.stiffness_N_m * penetration - wall.damping_N_s_m * (n_W @ v_rel_W)
                if force > 0:  # a wall pushes, never pulls
                    tau = k["J_q"][0:3].T @ (force * n_W)
            return tau

        def _cog_torque(self, k: dict, arm, s):
            """(τ_CoG = J_4ᵀ f_CoG + self-motion damping + joint-limit avoidance, f_CoG,
            the joint terms) of eqs. (13)–(15), before the projection of eq. (16)."""
            cfg, v_arm = self._config, arm[7:]
            r, d, _, n_P = self._cog(s, k["r"])
            v_cog = k["J_cog"] @ v_arm  # CoG velocity relative to the fuselage, in W
            if self._yaw_mode:
                d_dot = (v_cog + s[8] * cross3(_Z, r - s[3:6])) * np.array([1.0, 1.0, 0.0])
            else:
                d_dot = n_P * (n_P @ v_cog)
            f_cog = -cfg.cog_stiffness_N_m * d - cfg.cog_damping_N_s_m * d_dot
            joint_terms = -cfg.null_space_damping_N_m_s_rad * v_arm + self._joint_limit_torque(arm[:7])
            return k["J_4"].T @ f_cog + joint_terms, f_cog, joint_terms

        def _yaw_chain(self, context, k: dict, s, f_cog, joint_terms) -> dict:
            """Mode yaw_axis: the 8-joint chain [yaw, q1..q7] (the Jacobians get the yaw
            column) and the yaw joint's share τ_ψ of its null-space torque."""
            cfg, p_WHo = self._config, s[3:6]
            col_E = np.concatenate([cross3(_Z, k["p_WE"] - p_WHo), _Z])
            J_8 = np.hstack([col_E.reshape(6, 1), k["J_q"]])
            J_4_8 = np.hstack([cross3(_Z, k["p_W4"] - p_WHo).reshape(3, 1), k["J_4"]])
            # The yaw joint's own null-space task: a weak spring to the home heading.
            # With the CoG on the axis, yawing does not move the CoG, and without
            # it that self-motion is neutral (λ ≈ 4e-6: no isolated equilibrium).
            home = context.get_numeric_parameter(self._yaw_home_index)[0]
            tau_home = -cfg.yaw_home_stiffness_N_m_rad * wrap_angle(s[2] - home)
            tau_cog_8 = J_4_8.T @ f_cog + np.concatenate([[tau_home], joint_terms])
            J_8_pinv = _damped_pinv(J_8, cfg.pinv_damping)
            tau_nsp_8 = tau_cog_8 - (J_8_pinv @ J_8).T @ tau_cog_8
            return dict(J_8=J_8, J_8_pinv=J_8_pinv, cog_8=tau_cog_8, null_space_8=tau_nsp_8,
                        yaw_torque=tau_nsp_8[0], yaw=s[2])

        def _joint_limit_torque(self, q):
            """Null-space joint-limit avoidance: −k (q − (limit ∓ margin)) inside the margin."""
            k = self._config.joint_limit_stiffness_N_m_rad
            if T is float:
                return -k * (np.maximum(q - self._q_high, 0.0) + np.minimum(q - self._q_low, 0.0))
            result = []
            for qi, low, high in zip(q, self._q_low, self._q_high):
                if qi > high:
                    result.append(-k * (qi - high))
                elif qi < low:
                    result.append(-k * (qi - low))
                else:
                    result.append(0.0 * qi)
            return np.array(result)

        # ----------------------------------------------------------------------------
        def ee_target_here(self, fuselage_state, arm_state) -> np.ndarray:
            """The ``ee_target`` (12, zero twist) that is E's current world pose (float)."""
            if T is not float:
                raise TypeError("ee_target_here is for the float controller")
            self._nominal.set_state(np.asarray(fuselage_state, float), np.asarray(arm_state, float))
            plant, pc = self._nominal.plant, self._nominal.context
            X_WE = plant.CalcRelativeTransform(pc, self._W, self._E)
            return ee_target_vector(X_WE.translation(), RollPitchYaw(X_WE.rotation()).vector())

    return Impl


@TemplateSystem.define("JointTorqueLag_")
def JointTorqueLag_(T):

    class Impl(LeafSystem_[T]):
        """The LWR's joint-torque loop as a first-order lag per joint:
        ``τ̇ = (τ_command − τ) / time_constant``, N m (continuous state 7: τ).

        Insert between a controller's ``arm_torque`` and the plant's actuation; with an
        ideal torque loop (``torque_lag_s = 0``) leave it out.

        .. pydrake_system::

            name: JointTorqueLag
            input_ports:
            - torque_command
            output_ports:
            - torque
        """

        def _construct(self, time_constant_s: float, size: int = NUM_ARM_JOINTS, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if not (math.isfinite(time_constant_s) and time_constant_s > 0):
                raise ConfigError(f"impedance.torque_lag_s: JointTorqueLag needs a time constant > 0, "
                                  f"got {time_constant_s}")
            self._time_constant, self._size = float(time_constant_s), int(size)
            self._command_port = self.DeclareVectorInputPort("torque_command", self._size)
            state = self.DeclareContinuousState(self._size)
            self.DeclareStateOutputPort("torque", state)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._time_constant, other._size, converter=converter)

        def DoCalcTimeDerivatives(self, context, derivatives):
            tau = context.get_continuous_state_vector().CopyToVector()
            command = self._command_port.Eval(context)
            derivatives.get_mutable_vector().SetFromVector((command - tau) / self._time_constant)

    return Impl


CartesianImpedanceController = CartesianImpedanceController_[None]
JointTorqueLag = JointTorqueLag_[None]
