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
from pydrake.systems.framework import BasicVector_, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from aerial_manip.control import lwr_kernel
from aerial_manip.control.nominal import NUMERIC_SCALARS, NominalModel, chain_model
from aerial_manip.core.config import ConfigError, ImpedanceConfig, ProtectionWallConfig, Scenario  # noqa: F401 (re-export)
from aerial_manip.core.frames import (
    ARM_STATE_SIZE,
    FUSELAGE_STATE_SIZE,
    NUM_ARM_JOINTS,
    distance_to_plane,
    horizontal_offset_from_axis,
    rotation_WH,
    rpy_from_rotation,
    wrap_angle,
)

# ee_target layout: [p_WEd (3, m), rpy_WEd (3, rad), v_WEd_W (3, m/s), w_WEd_W (3, rad/s)].
EE_TARGET_SIZE = 12


def ee_target_vector(p_WE, rpy_WE, v_WE_W=(0.0, 0.0, 0.0), w_WE_W=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The ``ee_target`` input (12): [p_WEd (m), rpy_WEd (rad), v_WEd_W (m/s), w_WEd_W (rad/s)]."""
    return np.concatenate([np.asarray(x, float).ravel() for x in (p_WE, rpy_WE, v_WE_W, w_WE_W)])


def _law_parameters(config: ImpedanceConfig, am, gravity_m_s2: float) -> np.ndarray:
    """The law's parameter vector (lwr_kernel's layout) from the configuration and the arm."""
    P = np.zeros(lwr_kernel.N_PARAMETERS)
    P[lwr_kernel.P_K : lwr_kernel.P_K + 6] = config.stiffness_diag
    P[lwr_kernel.P_D : lwr_kernel.P_D + 6] = config.damping_diag
    P[lwr_kernel.P_COG_K], P[lwr_kernel.P_COG_C] = config.cog_stiffness_N_m, config.cog_damping_N_s_m
    P[lwr_kernel.P_NS_DAMPING] = config.null_space_damping_N_m_s_rad
    P[lwr_kernel.P_LIMIT_K] = config.joint_limit_stiffness_N_m_rad
    P[lwr_kernel.P_PINV] = config.pinv_damping
    wall = config.wall
    P[lwr_kernel.P_WALL_ON] = 1.0 if wall.enabled else 0.0
    P[lwr_kernel.P_WALL_OFFSET], P[lwr_kernel.P_WALL_K], P[lwr_kernel.P_WALL_C] = (
        wall.offset_m,
        wall.stiffness_N_m,
        wall.damping_N_s_m,
    )
    P[lwr_kernel.P_WALL_N : lwr_kernel.P_WALL_N + 3] = np.asarray(wall.normal_m, float) / np.linalg.norm(wall.normal_m)
    P[lwr_kernel.P_PLANE_N : lwr_kernel.P_PLANE_N + 3] = config.plane_unit_normal_H()
    P[lwr_kernel.P_PLANE_P : lwr_kernel.P_PLANE_P + 3] = config.plane_point_H_m
    P[lwr_kernel.P_YAW_MODE] = 1.0 if config.mode == "yaw_axis" else 0.0
    P[lwr_kernel.P_AT_COG] = 1.0 if config.cog_force_point == "cog" else 0.0
    P[lwr_kernel.P_YAW_HOME_K] = config.yaw_home_stiffness_N_m_rad
    P[lwr_kernel.P_GRAVITY] = gravity_m_s2
    margin = config.joint_limit_margin_rad
    P[lwr_kernel.P_Q_LOW : lwr_kernel.P_Q_LOW + 7] = [j.position_lower_limits()[0] + margin for j in am.arm_joints]
    P[lwr_kernel.P_Q_HIGH : lwr_kernel.P_Q_HIGH + 7] = [j.position_upper_limits()[0] - margin for j in am.arm_joints]
    limits = [am.plant.GetJointActuatorByName(j.name(), am.arm).effort_limit() for j in am.arm_joints]
    P[lwr_kernel.P_TAU_LIMIT : lwr_kernel.P_TAU_LIMIT + 7] = config.torque_limit_fraction * np.asarray(limits)
    return P


# float and AutoDiffXd only: the law branches on values (wall contact, joint limits, the
# torque clip), which symbolic expressions cannot decide.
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

        def _construct(self, scenario: Scenario, config: ImpedanceConfig, time_step: float = 0.0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            config.validate()
            self._scenario, self._config, self._time_step = scenario, config, float(time_step)
            am = NominalModel(scenario).handles  # the controller's own model of the arm
            self._chain = chain_model(scenario)
            self._chain_arrays = self._chain.arrays()
            self._parameters = _law_parameters(config, am, scenario.gravity_m_s2)
            self._law = lwr_kernel.COMPILED["impedance_law"] if T is float else lwr_kernel.impedance_law
            self._points = lwr_kernel.COMPILED["chain_points"] if T is float else lwr_kernel.chain_points
            self._target = lwr_kernel.COMPILED["target_in_world"] if T is float else lwr_kernel.target_in_world
            self._step_law = lwr_kernel.COMPILED["impedance_torque"] if T is float else lwr_kernel.impedance_torque
            if T is float:
                lwr_kernel.warm_up(self._chain, self._parameters)
            self._yaw_mode = config.mode == "yaw_axis"
            self._target_in_base = config.target_frame == "base"
            self._R_Hm, self._p_Hm = self._chain.R_Hm, self._chain.p_Hm
            self._n_H = config.plane_unit_normal_H()
            self._p_H = np.asarray(config.plane_point_H_m, float)

            self._arm_port = self.DeclareVectorInputPort("arm_state", ARM_STATE_SIZE)
            self._fuselage_port = self.DeclareVectorInputPort("fuselage_state", FUSELAGE_STATE_SIZE)
            self._target_port = self.DeclareVectorInputPort("ee_target", EE_TARGET_SIZE)
            states = {self._arm_port.ticket(), self._fuselage_port.ticket()}
            law_inputs = states | {self._target_port.ticket(), self.all_parameters_ticket()}
            # Every part of τ_d, for inspection (``torque_terms``); the step needs only the
            # torque (and τ_ψ), which the lean cache entry computes without the parts.
            self._terms_cache = self.DeclareCacheEntry(
                description="torque terms",
                value_producer=ValueProducer(allocate=lambda: AbstractValue.Make(dict()), calc=self._calc_terms_cache),
                prerequisites_of_calc=law_inputs,
            )
            # Mode yaw_axis shares the law's result with ψ_d's rate (a cache entry); otherwise
            # the output computes it directly (one callback a step fewer).
            if self._yaw_mode:
                self._step_cache = self.DeclareCacheEntry(
                    description="torque and yaw torque",
                    value_producer=ValueProducer(
                        allocate=lambda: AbstractValue.Make((None, None)), calc=self._calc_step_cache
                    ),
                    prerequisites_of_calc=law_inputs,
                )
                self.DeclareVectorOutputPort(
                    "arm_torque", NUM_ARM_JOINTS, self._calc_torque, prerequisites_of_calc={self._step_cache.ticket()}
                )
            else:
                self.DeclareVectorOutputPort(
                    "arm_torque", NUM_ARM_JOINTS, self._calc_torque_direct, prerequisites_of_calc=law_inputs
                )
            self.DeclareVectorOutputPort(
                "ee_position_error",
                3,
                self._calc_position_error,
                prerequisites_of_calc=states | {self._target_port.ticket()},
            )
            self.DeclareVectorOutputPort("cog_distance", 1, self._calc_cog_distance, prerequisites_of_calc=states)
            self.DeclareVectorOutputPort(
                "ee_position_m", 3, self._calc_position_m, prerequisites_of_calc={self._arm_port.ticket()}
            )
            if self._yaw_mode:
                if self._time_step > 0.0:  # ψ_d by explicit Euler (its rate is slow and bounded)
                    yaw_state = self.DeclareDiscreteState(1)
                    self.DeclarePeriodicDiscreteUpdateEvent(self._time_step, 0.0, self._yaw_update)
                else:
                    yaw_state = self.DeclareContinuousState(1)
                self.DeclareStateOutputPort("yaw_target", yaw_state)
                # The home heading ψ_home (rad) of the yaw joint's null-space spring.
                self._yaw_home_index = self.DeclareNumericParameter(BasicVector_[T]([0.0]))

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._scenario, other._config, other._time_step, converter=converter)

        # ----------------------------------------------------------------------------
        def _inputs(self, context):
            """(arm_state, fuselage_state) as arrays of this system's scalar type."""
            return np.asarray(self._arm_port.Eval(context)), np.asarray(self._fuselage_port.Eval(context))

        def _chain_points(self, context):
            arm, s = self._inputs(context)
            return self._points(*self._chain_arrays, s, arm[0:7])

        def _calc_cog_distance(self, context, output):
            _, s = self._inputs(context)
            r = self._chain_points(context)[3]
            if self._yaw_mode:
                output.SetFromVector([horizontal_offset_from_axis(r, s[3:6])[1]])
            else:
                output.SetFromVector([distance_to_plane(r, rotation_WH(s[0:3]), s[3:6], self._n_H, self._p_H)[0]])

        def _calc_position_error(self, context, output):
            _, s = self._inputs(context)
            p_WE = self._chain_points(context)[0]
            output.SetFromVector(self._target_W(self._target_port.Eval(context), s)[0] - p_WE)

        def _calc_position_m(self, context, output):
            output.SetFromVector(self._chain_points(context)[2])

        def _target_W(self, target, s):
            """(p_WEd, R_WEd, v_WEd_W, w_WEd_W) of the ``ee_target`` input; a target in the
            base frame m is placed with the measured fuselage state ``s``."""
            return self._target(self._R_Hm, self._p_Hm, np.asarray(target), np.asarray(s), self._target_in_base)

        def _calc_torque(self, context, output):
            output.SetFromVector(self._step_cache.Eval(context)[0])

        def _step(self, context):
            """(τ_d (7), τ_ψ) at ``context``: ``lwr_kernel.impedance_torque``."""
            arm, s = self._inputs(context)
            home = context.get_numeric_parameter(self._yaw_home_index)[0] if self._yaw_mode else 0.0
            return self._step_law(
                *self._chain_arrays,
                self._parameters,
                s,
                arm,
                np.asarray(self._target_port.Eval(context)),
                self._target_in_base,
                home,
            )

        def _calc_step_cache(self, context, value):
            value.set_value(self._step(context))

        def _calc_torque_direct(self, context, output):
            output.SetFromVector(self._step(context)[0])

        def _yaw_target(self, context):
            if self._time_step > 0.0:
                return context.get_discrete_state_vector()[0]
            return context.get_continuous_state_vector()[0]

        def _yaw_rate(self, context):
            """ψ̇_d (rad/s): the yaw joint's torque through its damping, limited, and held
            while ψ_d leads the measured ψ by more than the offset limit."""
            cfg = self._config
            yaw_torque = self._step_cache.Eval(context)[1]
            rate = yaw_torque / cfg.yaw_joint_damping_N_m_s_rad
            limit = cfg.yaw_rate_limit_rad_s
            rate = min(max(rate, T(-limit)), T(limit))
            lead = wrap_angle(self._yaw_target(context) - self._fuselage_port.Eval(context)[2])
            if (lead > cfg.yaw_offset_limit_rad and rate > 0) or (lead < -cfg.yaw_offset_limit_rad and rate < 0):
                rate = 0.0 * rate
            return rate

        def DoCalcTimeDerivatives(self, context, derivatives):
            if self._yaw_mode and self._time_step == 0.0:
                derivatives.get_mutable_vector().SetFromVector([self._yaw_rate(context)])

        def _yaw_update(self, context, state):
            state.get_mutable_vector().SetFromVector(
                [self._yaw_target(context) + self._time_step * self._yaw_rate(context)]
            )

        def set_yaw_target(self, context, yaw_rad) -> None:
            """Mode yaw_axis: sets the integrator ψ_d and the home heading ψ_home (rad) in
            this system's ``context``."""
            if self._time_step > 0.0:
                context.SetDiscreteState([yaw_rad])
            else:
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
            arm, s = self._inputs(context)
            p_d, R_d, v_d, w_d = self._target_W(self._target_port.Eval(context), s)
            home = context.get_numeric_parameter(self._yaw_home_index)[0] if self._yaw_mode else 0.0
            result = self._law(*self._chain_arrays, self._parameters, s, arm, p_d, R_d, v_d, w_d, home)
            (
                total,
                unclipped,
                cartesian,
                wall,
                null_space,
                cog,
                gravity,
                J,
                J_pinv,
                cog_force,
                wrench,
                p_WE,
                p_mE,
                cog_distance,
                yaw_torque,
                J_8,
                J_8_pinv,
                null_space_8,
                cog_8,
            ) = result
            terms = dict(
                cartesian=cartesian,
                wall=wall,
                null_space=null_space,
                cog=cog,
                gravity=gravity,
                unclipped=unclipped,
                total=total,
                J=J,
                J_pinv=J_pinv,
                cog_force=cog_force,
                wrench_W=wrench,
            )
            if self._yaw_mode:
                terms.update(
                    J_8=J_8, J_8_pinv=J_8_pinv, cog_8=cog_8, null_space_8=null_space_8, yaw_torque=yaw_torque, yaw=s[2]
                )
            return terms

        # ----------------------------------------------------------------------------
        def ee_target_here(self, fuselage_state, arm_state) -> np.ndarray:
            """The ``ee_target`` (12, zero twist) that is E's current world pose (float)."""
            if T is not float:
                raise TypeError("ee_target_here is for the float controller")
            p_WE, R_WE, _, _ = self._points(
                *self._chain_arrays, np.asarray(fuselage_state, float), np.asarray(arm_state, float)[0:7]
            )
            return ee_target_vector(p_WE, rpy_from_rotation(R_WE))

    return Impl


@TemplateSystem.define("JointTorqueLag_")
def JointTorqueLag_(T):

    class Impl(LeafSystem_[T]):
        """The LWR's joint-torque loop as a first-order lag per joint:
        ``τ̇ = (τ_command − τ) / time_constant``, N m (state 7: τ). Continuous
        (``time_step`` 0) or discrete with period ``time_step`` (s): the lag's exact
        zero-order-hold discretisation, the same response at the samples.

        Insert between a controller's ``arm_torque`` and the plant's actuation; with an
        ideal torque loop (``torque_lag_s = 0``) leave it out.

        .. pydrake_system::

            name: JointTorqueLag
            input_ports:
            - torque_command
            output_ports:
            - torque
        """

        def _construct(
            self, time_constant_s: float, size: int = NUM_ARM_JOINTS, time_step: float = 0.0, converter=None
        ):
            LeafSystem_[T].__init__(self, converter)
            if not (math.isfinite(time_constant_s) and time_constant_s > 0):
                raise ConfigError(
                    f"impedance.torque_lag_s: JointTorqueLag needs a time constant > 0, got {time_constant_s}"
                )
            self._time_constant, self._size, self._time_step = float(time_constant_s), int(size), float(time_step)
            self._command_port = self.DeclareVectorInputPort("torque_command", self._size)
            if self._time_step > 0.0:
                state = self.DeclareDiscreteState(self._size)
                self._decay = math.exp(-self._time_step / self._time_constant)
                self.DeclarePeriodicDiscreteUpdateEvent(self._time_step, 0.0, self._discrete_update)
            else:
                state = self.DeclareContinuousState(self._size)
            self.DeclareStateOutputPort("torque", state)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._time_constant, other._size, other._time_step, converter=converter)

        def _discrete_update(self, context, state):
            tau = context.get_discrete_state_vector().CopyToVector()
            command = self._command_port.Eval(context)
            state.get_mutable_vector().SetFromVector(self._decay * tau + (1.0 - self._decay) * command)

        def DoCalcTimeDerivatives(self, context, derivatives):
            if self._time_step > 0.0:
                return
            tau = context.get_continuous_state_vector().CopyToVector()
            command = self._command_port.Eval(context)
            derivatives.get_mutable_vector().SetFromVector((command - tau) / self._time_constant)

    return Impl


CartesianImpedanceController = CartesianImpedanceController_[None]
JointTorqueLag = JointTorqueLag_[None]
