"""Sensors of the aerial manipulator, ideal forms (analysis diagrams).

Every system here is a ``TemplateSystem`` so diagrams that contain it linearise. The
realistic forms (rates, latency, noise) are in ``sensors.realistic``.
"""

from __future__ import annotations

from pydrake.common.cpp_param import List
from pydrake.common.value import Value
from pydrake.multibody.math import SpatialForce_
from pydrake.systems.framework import DiagramBuilder, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from aerial_manip.physics.plant import AerialManipulator


@TemplateSystem.define("ForceTorqueSensor_")
def ForceTorqueSensor_(T):

    class Impl(LeafSystem_[T]):
        """The ideal force/torque sensor between fuselage and arm base (frame m).

        Reads the plant's reaction force on the sensor weld and reports the wrench
        that the arm (and whatever it touches) exerts on the fuselage, at m,
        expressed in m: ``[T_inter; F_inter]`` in N m and N, the convention of the
        paper's compensator ``T_r = F_inter × p_m-cm + T_inter`` (sec. IV).

        .. pydrake_system::

            name: ForceTorqueSensor
            input_ports:
            - reaction_forces
            output_ports:
            - wrench
        """

        def _construct(self, weld_joint_index: int, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._weld_joint_index = int(weld_joint_index)
            self._reaction_forces_port = self.DeclareAbstractInputPort(
                "reaction_forces", Value[List[SpatialForce_[T]]]([])
            )
            self._wrench_port = self.DeclareVectorOutputPort(
                "wrench", 6, self._calc_wrench, prerequisites_of_calc={self.all_input_ports_ticket()}
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._weld_joint_index, converter=converter)

        def _calc_wrench(self, context, output):
            # The plant gives F_CJc_Jc on the child (arm base); the fuselage feels the opposite.
            F_arm_base = self._reaction_forces_port.Eval(context)[self._weld_joint_index]
            output.SetFromVector(-F_arm_base.get_coeffs())

    return Impl


ForceTorqueSensor = ForceTorqueSensor_[None]


def add_ft_sensor(builder: DiagramBuilder, am: AerialManipulator, name: str = "sensors.ft_ideal"):
    """Adds the ideal F/T sensor on the fuselage–arm weld of ``am``, wired to the plant."""
    sensor = builder.AddNamedSystem(name, ForceTorqueSensor(int(am.ft_weld.index())))
    builder.Connect(am.plant.get_reaction_forces_output_port(), sensor.GetInputPort("reaction_forces"))
    return sensor
