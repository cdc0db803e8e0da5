"""The aerial manipulator's MultibodyPlant (continuous, or discrete for simulation): fuselage, arm, scene.

Frames (Drake monogram notation): W world (z up); H fuselage (x forward, y left,
z up, origin at the fuselage body's centre of mass); m the force/torque sensor
frame on the fuselage, coincident with the arm base ``lwr_link_0``; E the gripper's
tool centre point ``tcp``. The fuselage floats on a roll-pitch-yaw joint, so the
state is [roll, pitch, yaw, p_WH (3), q_arm (7), (pole slide); w_WH_W (3),
v_WH_W (3), v_arm (7), (pole slide rate)] and its linearisation has no
quaternion redundancy.
"""

from __future__ import annotations

import copy
import logging
from dataclasses import dataclass
from functools import cache, cached_property
from pathlib import Path

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, DiscreteContactApproximation, MultibodyPlant
from pydrake.multibody.tree import (
    Frame,
    ModelInstanceIndex,
    PrismaticJoint,
    RevoluteJoint,
    RigidBody,
    RotationalInertia,
    RpyFloatingJoint,
    SpatialInertia,
    WeldJoint,
)
from pydrake.systems.framework import DiagramBuilder

from aerial_manip.core.config import ConfigError, RigidPayload, Scenario


def _drop_continuous_joint_limit_warning(record: logging.LogRecord) -> bool:
    # Every Finalize (and every AutoDiff copy of a plant) warns that a continuous plant
    # ignores joint limits; by design here: the arm controllers keep the arm inside them.
    return "does not handle joint limits for continuous models" not in record.getMessage()


logging.getLogger("drake").addFilter(_drop_continuous_joint_limit_warning)
# The models, as paths inside the Drake package ``aerial_manip`` (models/).
AIRFRAME_MODELS = {
    "main_tail": "airframes/main_tail.sdf",
    "flettner": "airframes/flettner.sdf",
}
ARM_MODEL = "lwr/lwr.sdf"
GRIPPER_MODEL = "lwr/gripper.sdf"
SCENE_MODEL = "scene/pole_scene.sdf"
ARM_JOINT_NAMES = tuple(f"lwr_joint_{i}" for i in range(1, 8))
ARM_LINK_NAMES = tuple(f"lwr_link_{i}" for i in range(0, 8))


def resource_dir(name: str, installed_name: str | None = None) -> Path:
    """A data folder: inside the installed wheel (aerial_manip/INSTALLED_NAME) or,
    in a source checkout, the folder NAME at the top of the repository."""
    package = Path(__file__).resolve().parents[1]  # aerial_manip/
    installed = package / (installed_name or name)
    if installed.is_dir():
        return installed
    checkout = package.parent / name
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError(f"aerial_manip data folder {name!r} not found at {installed} or {checkout}")


def models_dir() -> Path:
    """The Drake package ``aerial_manip`` (folder holding ``package.xml``)."""
    return resource_dir("models")


@cache
def model_text(path: str) -> str:
    """The SDFormat text of the model at PATH inside ``models/``, read once per process.

    Parsing from a string costs ~1 ms; Drake's file parse of the same text ~38 ms (AMD EPYC),
    and every hover, mission and AutoDiff plant parses four models. The models reference no
    file (no ``<uri>``, no ``<include>``), so nothing resolves relative to the file's folder."""
    return (models_dir() / path).read_text()


def add_model(parser: Parser, path: str) -> ModelInstanceIndex:
    """Adds the one model at PATH inside ``models/`` to the parser's plant."""
    (instance,) = parser.AddModelsFromString(model_text(path), "sdf")
    return instance


def make_parser(plant: MultibodyPlant) -> Parser:
    """A parser that resolves ``package://aerial_manip/...`` and nothing remote."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models_dir() / "package.xml"))
    return parser


@dataclass
class AerialManipulator:
    """Handles to the parts of the plant that controllers and tests need."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    airframe: ModelInstanceIndex
    arm: ModelInstanceIndex
    gripper: ModelInstanceIndex | None
    scene: ModelInstanceIndex | None
    fuselage: RigidBody
    floating_joint: RpyFloatingJoint | None
    # The weld through the F/T sensor: parent frame m on the fuselage, child the arm base.
    ft_weld: WeldJoint
    frame_m: Frame
    frame_E: Frame
    arm_joints: tuple[RevoluteJoint, ...]
    arm_bodies: tuple[RigidBody, ...]
    pole_slide: PrismaticJoint | None

    @cached_property
    def default_context(self):
        """A context of ``plant`` at its default parameters and positions (read-only use)."""
        return self.plant.CreateDefaultContext()

    @cached_property
    def X_Hm(self) -> RigidTransform:
        """Pose of the F/T frame m in the fuselage frame H (the weld: fixed), m."""
        return self.plant.CalcRelativeTransform(self.default_context, self.fuselage.body_frame(), self.frame_m)

    @cached_property
    def X_H_tcp_default(self) -> RigidTransform:
        """Pose of the tcp E in H at the arm's default joint angles (``arm.q0_rad``), m."""
        return self.plant.CalcRelativeTransform(self.default_context, self.fuselage.body_frame(), self.frame_E)

    @cached_property
    def grasp_point_W(self) -> np.ndarray:
        """The pole's grasp point in W with the pole in its fixing (slide at 0), m."""
        if self.scene is None:
            raise ValueError("grasp_point_W: the plant has no pole scene (scenario.scene.enabled)")
        return self.plant.CalcRelativeTransform(
            self.default_context, self.plant.world_frame(), self.plant.GetFrameByName("grasp_point", self.scene)
        ).translation()

    def arm_mass(self, context=None) -> float:
        """Mass of everything on the child side of the F/T sensor (arm, gripper, payload), kg."""
        bodies = [self.plant.get_body(index) for index in self.plant.GetBodyIndices(self.arm)]
        if self.gripper is not None:
            bodies += [self.plant.get_body(index) for index in self.plant.GetBodyIndices(self.gripper)]
        if context is None:
            return float(sum(body.default_mass() for body in bodies))
        return float(sum(body.get_mass(context) for body in bodies))

    def arm_and_gripper_instances(self) -> list[ModelInstanceIndex]:
        """The model instances whose bodies make up the arm: the LWR and, when fitted, the gripper."""
        return [self.arm] + ([self.gripper] if self.gripper is not None else [])

    def arm_cog_W(self, context, plant=None):
        """The arm's centre of mass (links, gripper, payload) in W, m, at ``context`` of
        ``plant`` (default this plant; a scalar-converted copy of it works alike)."""
        plant = plant if plant is not None else self.plant
        return plant.CalcCenterOfMassPositionInWorld(context, self.arm_and_gripper_instances())


def _add_payload(
    plant: MultibodyPlant, name: str, payload: RigidPayload, frame: Frame, instance: ModelInstanceIndex
) -> None:
    if payload.mass_kg == 0.0:
        return
    ixx, iyy, izz, ixy, ixz, iyz = payload.inertia_kg_m2
    inertia = SpatialInertia.MakeFromCentralInertia(
        payload.mass_kg, np.zeros(3), RotationalInertia(ixx, iyy, izz, ixy, ixz, iyz)
    )
    body = plant.AddRigidBody(name, instance, inertia)
    plant.WeldFrames(frame, body.body_frame(), RigidTransform(np.asarray(payload.p_com_m)))


def add_aerial_manipulator(builder: DiagramBuilder, scenario: Scenario, *, time_step: float = 0.0) -> AerialManipulator:
    """Adds the plant and its SceneGraph to ``builder``: continuous (``time_step`` 0, every
    analysis diagram) or discrete with period ``time_step`` (s; a simulation's plant).

    The discrete plant uses TAMSI: the model has no contact, so its step is the implicit
    joint damping and the semi-implicit Euler step of the free dynamics; SAP, Drake's
    default, costs 3× more per step here for nothing the model uses. The plant is
    finalised. The fuselage floats (RPY joint) unless ``scenario.airframe.fixed_to_world``.
    Gravity is ``-gravity_m_s2`` along W z.
    """
    if not (time_step >= 0.0 and np.isfinite(time_step)):
        raise ConfigError(f"time_step: must be 0 (continuous) or a positive period in s, got {time_step}")
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=float(time_step))
    if time_step > 0.0:
        plant.set_discrete_contact_approximation(DiscreteContactApproximation.kTamsi)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    return _populate(plant, scene_graph, scenario)


def make_nominal_plant(scenario: Scenario, *, time_step: float = 0.0) -> AerialManipulator:
    """A standalone plant (no SceneGraph, no scene) with the model's nominal parameters,
    continuous (``time_step`` 0) or discrete (s).

    Controllers that need a model of the system (gravity compensation, inverse
    dynamics D̃) own one of these, so they never read the true plant's state of mind.
    """
    nominal = copy.deepcopy(scenario)
    nominal.scene.enabled = False
    return _populate(MultibodyPlant(time_step=time_step), None, nominal)


def _populate(plant: MultibodyPlant, scene_graph, scenario: Scenario) -> AerialManipulator:
    scenario.validate()
    parser = make_parser(plant)

    airframe = add_model(parser, AIRFRAME_MODELS[scenario.airframe.name])
    fuselage = plant.GetBodyByName("fuselage", airframe)
    frame_m = plant.GetFrameByName("m", airframe)
    arm = add_model(parser, ARM_MODEL)
    ft_weld = plant.WeldFrames(frame_m, plant.GetFrameByName("lwr_link_0", arm))
    gripper = None
    frame_E = plant.GetFrameByName("lwr_flange", arm)
    if scenario.arm.gripper:
        gripper = add_model(parser, GRIPPER_MODEL)
        plant.WeldFrames(frame_E, plant.GetFrameByName("gripper_body", gripper))
        frame_E = plant.GetFrameByName("tcp", gripper)
        _add_payload(plant, "gripper_payload", scenario.arm.payload, frame_E, gripper)
    _add_payload(plant, "fuselage_payload", scenario.airframe.payload, fuselage.body_frame(), airframe)

    scene = None
    pole_slide = None
    if scenario.scene.enabled:
        scene = add_model(parser, SCENE_MODEL)
        plant.WeldFrames(
            plant.world_frame(),
            plant.GetFrameByName("fixing", scene),
            RigidTransform(np.asarray(scenario.scene.p_WFixing_m)),
        )
        pole_slide = plant.GetJointByName("pole_slide", scene)

    floating_joint = None
    if scenario.airframe.fixed_to_world:
        plant.WeldFrames(plant.world_frame(), fuselage.body_frame())
    else:
        floating_joint = plant.AddJoint(
            RpyFloatingJoint("fuselage_floating", plant.world_frame(), fuselage.body_frame())
        )

    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -scenario.gravity_m_s2])
    plant.Finalize()

    arm_joints = tuple(plant.GetJointByName(name, arm) for name in ARM_JOINT_NAMES)
    q0 = scenario.initial_arm_pose()
    _check_initial_arm_pose(q0, arm_joints)
    for joint, angle in zip(arm_joints, q0):
        joint.set_default_angle(angle)
    return AerialManipulator(
        plant=plant,
        scene_graph=scene_graph,
        airframe=airframe,
        arm=arm,
        gripper=gripper,
        scene=scene,
        fuselage=fuselage,
        floating_joint=floating_joint,
        ft_weld=ft_weld,
        frame_m=frame_m,
        frame_E=frame_E,
        arm_joints=arm_joints,
        arm_bodies=tuple(plant.GetBodyByName(name, arm) for name in ARM_LINK_NAMES),
        pole_slide=pole_slide,
    )


def scaled_spatial_inertia(
    default: SpatialInertia, mass_factor: float, com_factor: float, inertia_factor: float, com_offset_m=(0.0, 0.0, 0.0)
) -> SpatialInertia:
    """``default`` with its mass, its CoM position (from the body origin) and its central
    inertia each multiplied by a factor, and then its CoM moved by ``com_offset_m`` (m, in
    the body frame). The factor leaves a CoM at the body origin where it is (the
    fuselage's: H is at its CoM), so only the offset moves that one."""
    mass = default.get_mass()
    p_com = default.get_com()
    I_origin = default.CalcRotationalInertia().CopyToFullMatrix3()
    I_central = I_origin - mass * (p_com @ p_com * np.eye(3) - np.outer(p_com, p_com))
    I_new = inertia_factor * I_central
    return SpatialInertia.MakeFromCentralInertia(
        mass * mass_factor,
        p_com * com_factor + np.asarray(com_offset_m, float),
        RotationalInertia(I_new[0, 0], I_new[1, 1], I_new[2, 2], I_new[0, 1], I_new[0, 2], I_new[1, 2]),
    )


def perturbed_bodies(am: AerialManipulator) -> list:
    """The bodies a model error acts on: the airframe's, the arm's and the gripper's (in
    index order)."""
    plant = am.plant
    return [
        plant.get_body(index)
        for instance in [am.airframe] + am.arm_and_gripper_instances()
        for index in plant.GetBodyIndices(instance)
    ]


def draw_inertial_errors(am: AerialManipulator, rng: np.random.Generator, level: float) -> dict[str, list[float]]:
    """Per perturbed body (by name): its [mass, CoM, central inertia] factors, independent,
    uniform in [1 − level, 1 + level]."""
    return {body.name(): (1.0 + rng.uniform(-level, level, size=3)).tolist() for body in perturbed_bodies(am)}


def apply_inertial_errors(
    am: AerialManipulator, plant_context, errors: dict[str, list[float]], fuselage_com_offset_H_m=(0.0, 0.0, 0.0)
) -> None:
    """Writes the bodies' defaults scaled by ``errors`` (draw_inertial_errors) into
    ``plant_context`` (the truth; a controller's nominal model keeps the defaults), the
    fuselage's CoM moved by ``fuselage_com_offset_H_m`` (m, in H: an absolute CoG error,
    which moves the whole system's CoG off the rotor shaft by m_fuselage/m_total of it)."""
    for body in perturbed_bodies(am):
        offset = fuselage_com_offset_H_m if body.index() == am.fuselage.index() else (0.0, 0.0, 0.0)
        body.SetSpatialInertiaInBodyFrame(
            plant_context,
            scaled_spatial_inertia(
                body.default_spatial_inertia(), *errors.get(body.name(), (1.0, 1.0, 1.0)), com_offset_m=offset
            ),
        )


def perturb_inertial_parameters(
    am: AerialManipulator,
    plant_context,
    rng: np.random.Generator,
    level: float,
    fuselage_com_offset_H_m=(0.0, 0.0, 0.0),
) -> None:
    """Model error: every airframe, arm and gripper body's mass, CoM and central inertia
    scaled in ``plant_context`` by independent factors uniform in [1 − level, 1 + level];
    the fuselage's CoM moved by ``fuselage_com_offset_H_m`` (m, in H)."""
    apply_inertial_errors(am, plant_context, draw_inertial_errors(am, rng, level), fuselage_com_offset_H_m)


def _check_initial_arm_pose(q0, joints) -> None:
    for i, (angle, joint) in enumerate(zip(q0, joints)):
        low, high = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        if not low <= angle <= high:
            raise ConfigError(
                f"arm.q0_rad[{i}]: {angle:.4f} rad is outside {joint.name()}'s limits [{low:.4f}, {high:.4f}] rad"
            )
