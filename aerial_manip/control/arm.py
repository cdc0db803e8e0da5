"""Arm controllers (joint torque commands for the LWR)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from aerial_manip.control.nominal import NUMERIC_SCALARS, NominalModel
from aerial_manip.core.config import ArmHoldConfig, Scenario
from aerial_manip.core.frames import FUSELAGE_STATE_SIZE


# float and AutoDiffXd only: a symbolic MultibodyPlant inside would make Drake's
# feedthrough inspection (and every symbolic use) intractably slow.
@TemplateSystem.define("JointHoldController_", T_list=NUMERIC_SCALARS)
def JointHoldController_(T):

    class Impl(LeafSystem_[T]):
        """Holds the arm at ``q_d``: ``τ = K (q_d − q) + D (v_d − q̇) + g(q)``, N m, with
        ``v_d = 0``; or, with ``target_input``, follows ``[q_d; v_d]`` from the input
        ``arm_target`` (14, rad and rad/s; e.g. ``disturbances.ArmJointSwing``).

        ``g(q)`` is the nominal model's gravity compensation at the measured fuselage
        attitude (input ``fuselage_state``) and arm configuration; exact when the
        model is, so a still arm stays still whatever the fuselage's attitude.

        .. pydrake_system::

            name: JointHoldController
            input_ports:
            - arm_state
            - fuselage_state
            - arm_target (with target_input only)
            output_ports:
            - arm_torque
        """

        def _construct(
            self, scenario: Scenario, q_desired, gains: ArmHoldConfig, target_input: bool = False, converter=None
        ):
            LeafSystem_[T].__init__(self, converter)
            self._scenario, self._q_desired, self._gains = scenario, np.asarray(q_desired, float), gains
            self._target_input = bool(target_input)
            self._target_port = self.DeclareVectorInputPort("arm_target", 14) if target_input else None
            self._nominal = NominalModel(scenario, T)
            self._K = np.asarray(gains.stiffness_N_m_rad)
            self._D = np.asarray(gains.damping_N_m_s_rad)
            self._arm_port = self.DeclareVectorInputPort("arm_state", 14)
            self._fuselage_port = self.DeclareVectorInputPort("fuselage_state", FUSELAGE_STATE_SIZE)
            self.DeclareVectorOutputPort(
                "arm_torque", 7, self._calc_torque, prerequisites_of_calc={self.all_input_ports_ticket()}
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self, other._scenario, other._q_desired, other._gains, other._target_input, converter=converter
            )

        def _calc_torque(self, context, output):
            arm = self._arm_port.Eval(context)
            self._nominal.set_state(self._fuselage_port.Eval(context), arm)
            if self._target_port is None:
                q_d, v_d = self._q_desired, 0.0
            else:
                target = self._target_port.Eval(context)
                q_d, v_d = target[:7], target[7:]
            tau = self._K * (q_d - arm[:7]) + self._D * (v_d - arm[7:]) + self._nominal.arm_gravity_compensation()
            output.SetFromVector(tau)

    return Impl


JointHoldController = JointHoldController_[None]
