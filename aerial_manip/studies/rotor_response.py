"""Frequency responses of a standalone rotor system (either model) at hover, from Drake's
``Linearize``: body rate → moment on the fuselage, hub-torque command → moment.

The rotor is linearised on its own, at a level fuselage at rest with the lift state at
its command (an equilibrium of the rotor alone), so these are the rotor's transfer
functions, not the closed loop's. Moments are about Ho in H (the ``wrench_H`` output),
N m; body rates rad/s in H (at a level fuselage the world and body rates agree).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.primitives import Linearize

from aerial_manip.core.config import RotorConfig
from aerial_manip.physics.rotor import RotorLayout
from aerial_manip.physics.rotor_flapping import rotor_dynamics


def rotor_at_hover(layout: RotorLayout, rotor: RotorConfig, lift_N: float):
    """(system, context): the rotor that ``rotor.model`` names, with ``lift_N`` (N) of
    commanded and generated lift, zero hub and yaw torque commands, level fuselage at
    rest, the rest of its state zero."""
    system = rotor_dynamics(layout, rotor)
    context = system.CreateDefaultContext()
    system.GetInputPort("lift_command").FixValue(context, [lift_N])
    system.GetInputPort("hub_torque_command").FixValue(context, np.zeros(2))
    system.GetInputPort("yaw_torque_command").FixValue(context, [0.0])
    system.GetInputPort("fuselage_state").FixValue(context, np.zeros(12))
    context.SetContinuousState(np.r_[lift_N, np.zeros(context.num_continuous_states() - 1)])
    return system, context


def frequency_response(system, context, input_port: str, output_port: str, frequencies_hz) -> np.ndarray:
    """G(j 2π f) (len(f), outputs, inputs), complex: ``Linearize`` of ``system`` at
    ``context`` from ``input_port`` to ``output_port`` (other inputs held as fixed there)."""
    linear = Linearize(
        system,
        context,
        input_port_index=system.GetInputPort(input_port).get_index(),
        output_port_index=system.GetOutputPort(output_port).get_index(),
    )
    A, B, C, D = linear.A(), linear.B(), linear.C(), linear.D()
    identity = np.eye(A.shape[0])
    return np.array(
        [C @ np.linalg.solve(2j * np.pi * f * identity - A, B) + D for f in np.asarray(frequencies_hz, float)]
    )


def rate_to_moment(system, context, frequencies_hz) -> np.ndarray:
    """(len(f), 3, 3): moment about Ho (N m, in H) per body rate (rad/s, in H), N m s/rad.
    At DC the lumped rotor's is [h×], the flapping rotor's its quasi-steady C."""
    return frequency_response(system, context, "fuselage_state", "wrench_H", frequencies_hz)[:, :3, 6:9]


def torque_to_moment(system, context, frequencies_hz) -> np.ndarray:
    """(len(f), 2, 2): roll/pitch moment about Ho per commanded hub torque (rows and
    columns roll, pitch; 1 at DC for both models): the lumped model's torque lag, the
    flapping model's tip-path-plane lag."""
    return frequency_response(system, context, "hub_torque_command", "wrench_H", frequencies_hz)[:, :2, :]
