"""The grasp experiment's environment (paper sec. V): the jammed pole and the grasp.

``PoleJam``: an elasto-plastic friction model of the pole in its fixing. A stuck point
``x_s`` (state) holds the pole through a stiff spring-damper; while the spring force
exceeds the friction threshold the stuck point slips toward the pole, so the force
saturates at the threshold. The threshold starts at the breakaway force and falls to
the sliding friction as the pole slips (state ``loosened`` 0 → 1 over
``release_length_m``); outside the fixing it is zero. Continuous: no events, and the
hold is an ordinary equilibrium.

``GraspCoupling``: a spring-damper between the gripper tcp and the pole's grasp
point, scaled by the gripper closing command.

``PoleGraspPoint``: where the grasp point is in W as the pole slides (what the vision
tracker looks at).
"""

import numpy as np
from pydrake.common.cpp_param import List
from pydrake.common.value import Value
from pydrake.math import RigidTransform_
from pydrake.multibody.math import SpatialVelocity_
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from aerial_manip.core.config import SceneConfig
from aerial_manip.physics.applied_wrench import AppliedWrench


@TemplateSystem.define("PoleJam_")
def PoleJam_(T):

    class Impl(LeafSystem_[T]):
        """Friction force of the fixing on the pole, along the pole_slide joint.

        Input ``pole_state`` (2: slide position m, rate m/s). State: [x_s (m), loosened (1)],
        continuous (``time_step`` 0) or discrete with period ``time_step`` (s; explicit Euler
        of the same rates, stable while ``slip_rate_1_s · time_step`` < 2). Output ``generalized_force`` (the plant's full velocity size; only the pole_slide
        entry is non-zero, N) for the plant's ``applied_generalized_force`` input, and
        ``friction_force`` (1, N, on the pole along its axis).

        .. pydrake_system::

            name: PoleJam
            input_ports:
            - pole_state
            output_ports:
            - generalized_force
            - friction_force
        """

        def _construct(
            self,
            config: SceneConfig,
            num_velocities: int,
            slide_velocity_index: int,
            time_step: float = 0.0,
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter)
            self._config, self._nv, self._index = config, int(num_velocities), int(slide_velocity_index)
            self._time_step = float(time_step)
            self._state_port = self.DeclareVectorInputPort("pole_state", 2)
            if self._time_step > 0.0:
                self.DeclareDiscreteState(2)
                self.DeclarePeriodicDiscreteUpdateEvent(self._time_step, 0.0, self._discrete_update)
                deps = {self.xd_ticket(), self._state_port.ticket()}
            else:
                self.DeclareContinuousState(2)
                deps = {self.xc_ticket(), self._state_port.ticket()}
            self.DeclareVectorOutputPort(
                "generalized_force", self._nv, self._calc_generalized, prerequisites_of_calc=deps
            )
            self.DeclareVectorOutputPort("friction_force", 1, self._calc_force, prerequisites_of_calc=deps)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._config, other._nv, other._index, other._time_step, converter=converter)

        def _state(self, context):
            if self._time_step > 0.0:
                return context.get_discrete_state_vector().CopyToVector()
            return context.get_continuous_state_vector().CopyToVector()

        def threshold(self, position, loosened):
            """Friction threshold, N: breakaway → sliding as the pole loosens; 0 once out."""
            c = self._config
            if position > c.insertion_depth_m:
                return 0.0 * loosened
            return c.breakaway_force_N * (1.0 - loosened) + c.sliding_friction_N * loosened

        def _spring(self, context):
            c = self._config
            # As Python scalars (tolist): their arithmetic is several times NumPy scalars'.
            q, v = self._state_port.Eval(context).tolist()
            x_s, loosened = self._state(context).tolist()
            return q, v, x_s, loosened, -c.jam_stiffness_N_m * (q - x_s)

        def force(self, context):
            """The jam's friction force on the pole along its axis (N): the spring-damper while it
            sticks, the breakaway threshold against the stretch once it slips."""
            q, v, x_s, loosened, spring = self._spring(context)
            threshold = self.threshold(q, loosened)
            if abs(spring) > threshold or threshold == 0.0:
                # Slipping: the force is the friction threshold against the spring's stretch.
                return np.sign(spring) * threshold if threshold > 0 else 0.0 * spring
            return spring - self._config.jam_damping_N_s_m * v

        def _rates(self, q, v, x_s, loosened, spring):
            """[ẋ_s (m/s), loosening rate (1/s)] from ``_spring``'s values."""
            c = self._config
            threshold = self.threshold(q, loosened)
            excess = abs(spring) - threshold
            if excess > 0:
                # The stuck point slips toward the pole until the spring is at the threshold.
                slip = c.slip_rate_1_s * excess / c.jam_stiffness_N_m * np.sign(q - x_s)
            else:
                slip = 0.0 * x_s
            return [slip, abs(slip) / c.release_length_m * (1.0 - loosened)]

        def DoCalcTimeDerivatives(self, context, derivatives):
            if self._time_step == 0.0:
                derivatives.get_mutable_vector().SetFromVector(self._rates(*self._spring(context)))

        def _discrete_update(self, context, state):
            values = self._spring(context)  # the input and the state read once
            _, _, x_s, loosened, _ = values
            slip, loosen = self._rates(*values)
            if slip == 0.0:
                return  # stuck: the state (handed in at its current value) stays as it is
            state.get_mutable_vector().SetFromVector(
                [x_s + self._time_step * slip, min(loosened + self._time_step * loosen, 1.0)]
            )

        def _calc_force(self, context, output):
            output.SetFromVector([self.force(context)])

        def _calc_generalized(self, context, output):
            force = self.force(context)
            if T is float:  # in place: no list of nv entries at every step
                value = output.get_mutable_value()
                value[:] = 0.0
                value[self._index] = force
                return
            value = [0.0 * force] * self._nv
            value[self._index] = force
            output.SetFromVector(value)

    return Impl


@TemplateSystem.define("GraspCoupling_")
def GraspCoupling_(T):

    class Impl(LeafSystem_[T]):
        """The closed gripper holds the pole: ``F = g (k Δp + c Δv)`` on the gripper at the
        tcp, ``−F`` on the pole at its grasp point (Δ: grasp point minus tcp, in W), with
        ``g`` the closing command (input ``grasp``, 0…1).

        .. pydrake_system::

            name: GraspCoupling
            input_ports:
            - body_poses
            - body_spatial_velocities
            - grasp
            output_ports:
            - spatial_force
            - grasp_force
        """

        def _construct(
            self, config: SceneConfig, gripper_body: int, p_GripperTcp, pole_body: int, p_PoleGrasp, converter=None
        ):
            LeafSystem_[T].__init__(self, converter)
            self._args = (config, int(gripper_body), tuple(p_GripperTcp), int(pole_body), tuple(p_PoleGrasp))
            self._config = config
            self._gripper, self._pole = int(gripper_body), int(pole_body)
            self._p_G, self._p_P = np.asarray(p_GripperTcp, float), np.asarray(p_PoleGrasp, float)
            self._applied = AppliedWrench(T, [(self._gripper, self._p_G), (self._pole, self._p_P)])
            self._poses = self.DeclareAbstractInputPort("body_poses", Value[List[RigidTransform_[T]]]([]))
            self._velocities = self.DeclareAbstractInputPort(
                "body_spatial_velocities", Value[List[SpatialVelocity_[T]]]([])
            )
            self._grasp = self.DeclareVectorInputPort("grasp", 1)
            self.DeclareAbstractOutputPort(
                "spatial_force",
                lambda: Value[List[ExternallyAppliedSpatialForce_[T]]]([]),
                self._calc_forces,
                prerequisites_of_calc={self.all_input_ports_ticket()},
            )
            self.DeclareVectorOutputPort(
                "grasp_force", 3, self._calc_grasp_force, prerequisites_of_calc={self.all_input_ports_ticket()}
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._args, converter=converter)

        def _point(self, context, body, p_B):
            X_WB = self._poses.Eval(context)[body]
            V_WB = self._velocities.Eval(context)[body]
            R = X_WB.rotation().matrix()
            r_W = R @ p_B
            w, v = V_WB.rotational(), V_WB.translational()
            velocity = v + np.array(
                [w[1] * r_W[2] - w[2] * r_W[1], w[2] * r_W[0] - w[0] * r_W[2], w[0] * r_W[1] - w[1] * r_W[0]]
            )
            return X_WB.translation() + r_W, velocity

        def grasp_force_W(self, context):
            """Force on the gripper at its tcp (N, in W); the pole feels the opposite."""
            c = self._config
            closing = self._grasp.Eval(context)[0]
            if T is float and closing == 0.0:
                return np.zeros(3)  # open gripper: skips two pose lookups per stage
            p_tcp, v_tcp = self._point(context, self._gripper, self._p_G)
            p_grasp, v_grasp = self._point(context, self._pole, self._p_P)
            return closing * (c.grasp_stiffness_N_m * (p_grasp - p_tcp) + c.grasp_damping_N_s_m * (v_grasp - v_tcp))

        def _calc_grasp_force(self, context, output):
            output.SetFromVector(self.grasp_force_W(context))

        def _calc_forces(self, context, output):
            if T is float and self._grasp.Eval(context)[0] == 0.0:
                output.set_value([])  # open gripper: no force (the plant's input takes an empty list)
                return
            force = self.grasp_force_W(context)
            zero = 0.0 * force
            self._applied.write(output, np.concatenate([zero, force]), np.concatenate([zero, -force]))

    return Impl


@TemplateSystem.define("PoleGraspPoint_")
def PoleGraspPoint_(T):

    class Impl(LeafSystem_[T]):
        """The pole's grasp point in W (m) from the pole's slide position: the point at
        ``p_W_at_zero`` (slide at 0) moved up the vertical slide axis.

        .. pydrake_system::

            name: PoleGraspPoint
            input_ports:
            - pole_state
            output_ports:
            - p_WT
        """

        def _construct(self, p_W_at_zero, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._p0 = np.asarray(p_W_at_zero, float)
            self._pole = self.DeclareVectorInputPort("pole_state", 2)
            self.DeclareVectorOutputPort("p_WT", 3, self._calc, prerequisites_of_calc={self._pole.ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._p0, converter=converter)

        def _calc(self, context, output):
            slide = self._pole.Eval(context)[0]
            output.SetFromVector(self._p0 + np.array([0.0 * slide, 0.0 * slide, slide]))

    return Impl


PoleJam = PoleJam_[None]
GraspCoupling = GraspCoupling_[None]
PoleGraspPoint = PoleGraspPoint_[None]
