"""A controller's own model of the system, for any scalar type."""

from __future__ import annotations

import copy
from collections import OrderedDict

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.tree import MultibodyForces_

from aerial_manip.control.lwr_kernel import ChainModel
from aerial_manip.core.config import Scenario
from aerial_manip.core.frames import distance_to_plane, horizontal_offset_from_axis, rotation_WH
from aerial_manip.physics.plant import make_nominal_plant

# Scalar types of systems that own a NominalModel.
NUMERIC_SCALARS = (float, AutoDiffXd)

# Parsed nominal plants, by scenario (its repr lists every field): parsing costs
# ~80 ms, and every scalar conversion of a diagram (Linearize, the trim's AutoDiff
# copy) re-constructs the controllers, which re-parsed the model each time. A
# finalised plant is never changed; each owner has its own context. Bounded, so a
# sweep over many scenarios does not keep every plant alive.
_PLANTS: OrderedDict = OrderedDict()
_PLANTS_KEPT = 8


def _nominal_plant(scenario: Scenario, T):
    """(float handles, MultibodyPlant_[T]) of the nominal model of ``scenario``."""
    key = repr(scenario)
    if key not in _PLANTS:
        _PLANTS[key] = {float: make_nominal_plant(scenario)}
        if len(_PLANTS) > _PLANTS_KEPT:
            _PLANTS.popitem(last=False)
    _PLANTS.move_to_end(key)
    entry = _PLANTS[key]
    am = entry[float]
    if T is float:
        return am, am.plant
    if T not in entry:
        entry[T] = am.plant.ToAutoDiffXd() if T is AutoDiffXd else am.plant.ToSymbolic()
    return am, entry[T]


_CHAINS: OrderedDict = OrderedDict()


def chain_model(scenario: Scenario):
    """The arm's kinematic and mass data (``lwr_kernel.ChainModel``) of the nominal model
    of ``scenario``, read once per scenario."""
    key = repr(scenario)
    if key not in _CHAINS:
        _CHAINS[key] = ChainModel.from_plant(NominalModel(scenario).handles)
        if len(_CHAINS) > _PLANTS_KEPT:
            _CHAINS.popitem(last=False)
    _CHAINS.move_to_end(key)
    return _CHAINS[key]


class NominalModel:
    """The nominal helicopter + arm (no scene) as a ``MultibodyPlant_[T]`` with its context.

    The controller systems that own one write the measured fuselage and arm states
    into it, then ask for gravity torques or inverse dynamics.
    """

    def __init__(self, scenario: Scenario, T=float):
        # The model always floats: it places the arm with the measured fuselage state,
        # whatever holds the true fuselage (a fixed-base test feeds the weld pose).
        floating = copy.deepcopy(scenario)
        floating.airframe.fixed_to_world = False
        am, plant = _nominal_plant(floating, T)
        self.handles = am
        self._T = T
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self._airframe, self._arm = am.airframe, am.arm
        self._arm_v = np.array([plant.get_joint(j.index()).velocity_start() for j in am.arm_joints])
        floating = plant.get_joint(am.floating_joint.index())
        self._fuselage_v = np.arange(floating.velocity_start(), floating.velocity_start() + 6)
        self._forces = MultibodyForces_[T](plant)

    def set_state(self, fuselage_state, arm_state) -> None:
        """fuselage_state: [rpy, p_WH, w_WH_W, v_WH_W] (12); arm_state: [q (7), v (7)]."""
        self.plant.SetPositionsAndVelocities(self.context, self._airframe, fuselage_state)
        self.plant.SetPositionsAndVelocities(self.context, self._arm, arm_state)

    def arm_cog_W(self):
        """The arm's centre of mass (links, gripper, payload) in W at the set state, m."""
        return self.handles.arm_cog_W(self.context, self.plant)

    def arm_cog_distances(self, fuselage_state, plane_normal_H, plane_point_H) -> tuple[float, float]:
        """(signed distance to the plane P through ``plane_point_H`` with unit normal
        ``plane_normal_H``, both in H; horizontal distance to the yaw axis through Ho), m,
        of the arm's CoG at the set state (``fuselage_state`` as set)."""
        r = self.arm_cog_W()
        distance, _ = distance_to_plane(
            r, rotation_WH(fuselage_state[0:3]), fuselage_state[3:6], plane_normal_H, plane_point_H
        )
        return distance, horizontal_offset_from_axis(r, fuselage_state[3:6])[1]

    def arm_gravity_compensation(self) -> np.ndarray:
        """Joint torques (7, N m) that hold the arm against gravity at the set state."""
        return -self.plant.CalcGravityGeneralizedForces(self.context)[self._arm_v]

    def fuselage_inverse_dynamics(self, alpha_W, a_W) -> np.ndarray:
        """Generalized force on the floating joint, [torque about Ho; force] in W, that
        gives the fuselage angular acceleration ``alpha_W`` and acceleration ``a_W`` with
        the arm joints not accelerating (the whole system's inverse dynamics)."""
        vdot = np.array([self._T(0.0)] * self.plant.num_velocities())
        vdot[self._fuselage_v[:3]] = alpha_W
        vdot[self._fuselage_v[3:]] = a_W
        # Gravity (and joint damping) are force elements, which inverse dynamics only
        # counts when they are handed in as applied forces.
        self.plant.CalcForceElementsContribution(self.context, self._forces)
        tau = self.plant.CalcInverseDynamics(self.context, vdot, self._forces)
        return tau[self._fuselage_v]
