"""Time-varying disturbances of the hover: a lateral gust, a swaying end-effector target
and the held arm swinging through its workspace.

All are zero, with zero rate, until they start, so a diagram that holds them still
trims and linearises at t = 0.
"""

import numpy as np
from pydrake.common.cpp_param import List
from pydrake.common.value import Value
from pydrake.multibody.math import SpatialForce_
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from aerial_manip.core.config import ArmSwingConfig, ConfigError, DisturbanceConfig


def raised_cosine(t, start: float, duration: float):
    """(1 − cos) pulse: 0 before ``start``, rises to 1 at mid-pulse, 0 after ``duration``."""
    if t < start or t > start + duration:
        return 0.0 * t
    return 0.5 * (1.0 - np.cos(2.0 * np.pi * (t - start) / duration))


@TemplateSystem.define("FuselageGust_")
def FuselageGust_(T):

    class Impl(LeafSystem_[T]):
        """A lateral gust on the fuselage: force ``gust_peak_N`` × (1 − cos)/2 along W y, at Ho.

        .. pydrake_system::

            name: FuselageGust
            output_ports:
            - spatial_force
        """

        def _construct(self, fuselage_body_index: int, config: DisturbanceConfig, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._body, self._config = int(fuselage_body_index), config
            self.DeclareAbstractOutputPort(
                "spatial_force",
                lambda: Value[List[ExternallyAppliedSpatialForce_[T]]]([]),
                self._calc,
                prerequisites_of_calc={self.time_ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._body, other._config, converter=converter)

        def _calc(self, context, output):
            c = self._config
            t = context.get_time()
            if T is float and not c.gust_start_s <= t <= c.gust_start_s + c.gust_duration_s:
                output.set_value([])  # no gust: nothing to apply
                return
            force = ExternallyAppliedSpatialForce_[T]()
            force.body_index = BodyIndex(self._body)
            force.p_BoBq_B = np.zeros(3)
            f_y = c.gust_peak_N * raised_cosine(t, c.gust_start_s, c.gust_duration_s)
            force.F_Bq_W = SpatialForce_[T](tau=np.zeros(3), f=np.array([0.0 * f_y, f_y, 0.0 * f_y]))
            output.set_value([force])

    return Impl


@TemplateSystem.define("EndEffectorTargetMotion_")
def EndEffectorTargetMotion_(T):

    class Impl(LeafSystem_[T]):
        """Adds a slow sway along W y to an end-effector target (the 12-vector
        [p, rpy, v, w] of the impedance controller): ``a (1 − cos(2π (t − t0)/P))/2``.

        .. pydrake_system::

            name: EndEffectorTargetMotion
            input_ports:
            - ee_target
            output_ports:
            - ee_target
        """

        def _construct(self, config: DisturbanceConfig, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._config = config
            self._input = self.DeclareVectorInputPort("ee_target", 12)
            self.DeclareVectorOutputPort(
                "ee_target", 12, self._calc, prerequisites_of_calc={self.time_ticket(), self._input.ticket()}
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._config, converter=converter)

        def _calc(self, context, output):
            c = self._config
            t = context.get_time()
            target = self._input.Eval(context).copy()
            if t >= c.target_start_s:
                phase = 2.0 * np.pi * (t - c.target_start_s) / c.target_period_s
                target[1] = target[1] + 0.5 * c.target_amplitude_m * (1.0 - np.cos(phase))
                target[7] = target[7] + 0.5 * c.target_amplitude_m * np.sin(phase) * 2.0 * np.pi / c.target_period_s
            output.SetFromVector(target)

    return Impl


def joint_swing_amplitudes(config: ArmSwingConfig, q0, lower, upper, rated_speed) -> np.ndarray:
    """Signed swing amplitude per joint (7, rad; 0 for the joints that do not swing):
    ``|A| = speed_fraction × rated_speed × P / π`` (so the peak rate ``A π / P`` is the
    fraction of the rated one), toward the middle of the joint's range ``[lower, upper]``
    (rad); ConfigError if the swing leaves the range."""
    amplitudes = np.zeros(7)
    for joint in config.joints:
        i = joint - 1
        size = config.speed_fraction * rated_speed[i] * config.period_s / np.pi
        sign = 1.0 if q0[i] <= 0.5 * (lower[i] + upper[i]) else -1.0
        if not lower[i] <= q0[i] + sign * size <= upper[i]:
            raise ConfigError(
                f"arm_swing.period_s: joint {joint} would swing {np.degrees(size):.0f}° from {q0[i]:.3f} rad, "
                f"outside its range [{lower[i]:.3f}, {upper[i]:.3f}] rad; shorten the period or the speed_fraction"
            )
        amplitudes[i] = sign * size
    return amplitudes


@TemplateSystem.define("ArmJointSwing_")
def ArmJointSwing_(T):

    class Impl(LeafSystem_[T]):
        """The joint hold's target ``[q_d; v_d]`` (14, rad and rad/s): ``q0`` until
        ``start_s``, then ``q0 + A (1 − cos φ)/2``, ``v_d = A (π/P) sin φ`` with
        ``φ = 2π (t − start_s)/P`` for one period P, then ``q0`` again
        (``joint_swing_amplitudes`` gives A).

        .. pydrake_system::

            name: ArmJointSwing
            output_ports:
            - arm_target
        """

        def _construct(self, config: ArmSwingConfig, q0, amplitudes, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._config = config
            self._q0, self._amplitudes = np.asarray(q0, float), np.asarray(amplitudes, float)
            self.DeclareVectorOutputPort("arm_target", 14, self._calc, prerequisites_of_calc={self.time_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._config, other._q0, other._amplitudes, converter=converter)

        def _calc(self, context, output):
            c = self._config
            t = context.get_time()
            shape = raised_cosine(t, c.start_s, c.period_s)
            rate = 0.0 * t
            if c.start_s <= t <= c.start_s + c.period_s:
                rate = np.pi / c.period_s * np.sin(2.0 * np.pi * (t - c.start_s) / c.period_s)
            output.SetFromVector(np.concatenate([self._q0 + self._amplitudes * shape, self._amplitudes * rate]))

    return Impl


FuselageGust = FuselageGust_[None]
EndEffectorTargetMotion = EndEffectorTargetMotion_[None]
ArmJointSwing = ArmJointSwing_[None]
