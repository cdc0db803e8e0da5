"""Time-varying disturbances of the hover: a lateral gust and a swaying end-effector target.

Both are zero, with zero rate, until they start, so a diagram that holds them still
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

from .config import DisturbanceConfig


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
                "spatial_force", lambda: Value[List[ExternallyAppliedSpatialForce_[T]]]([]),
                self._calc, prerequisites_of_calc={self.time_ticket()})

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
            self.DeclareVectorOutputPort("ee_target", 12, self._calc,
                                         prerequisites_of_calc={self.time_ticket(), self._input.ticket()})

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


FuselageGust = FuselageGust_[None]
EndEffectorTargetMotion = EndEffectorTargetMotion_[None]
