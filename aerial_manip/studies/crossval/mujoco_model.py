"""The aerial manipulator as a MuJoCo model, written by walking the Drake plant.

One source of truth: ``mjcf_from_plant`` builds the nominal Drake plant
(``plant.make_nominal_plant``: no scene, no SceneGraph) and writes MJCF from what
the plant holds — body masses, centres of mass and full inertia tensors, joint
frames and axes, joint damping, reflected rotor inertia, effort limits, gravity.
Nothing is read from the SDF files a second time.

Conventions. A MuJoCo body frame is the Drake body frame; ``<inertial pos=...>`` is
the CoM in it and ``fullinertia`` the inertia about the CoM in body axes. Drake's
roll-pitch-yaw floating joint becomes a MuJoCo free joint:

- Drake  q = [rpy (3), p_WB (3)],  v = [w_WB_W (3), v_WBo_W (3)];
- MuJoCo qpos = [p_WB (3), quat_WB (w, x, y, z)],  qvel = [v_WBo_W (3), w_WB_B (3)].

``StateMap`` converts between the two. A weld becomes a nested body without a joint
(a welded point mass, whose inertia MuJoCo rejects, is merged into its parent). Joint
damping → ``damping``; Drake's reflected rotor inertia ``rotor_inertia · gear_ratio²``
(which Drake adds to the mass matrix diagonal) → ``armature``; the effort limits that
Drake's continuous plant clamps the actuation to → ``ctrlrange``. Joint limits are
off, as in the continuous plant; contacts are off (the plant has no collision
geometry either).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import BodyIndex, JointActuatorIndex, JointIndex, SpatialInertia

from aerial_manip.core.config import Scenario
from aerial_manip.physics.plant import AerialManipulator, make_nominal_plant

# Drake joint types this writer knows (type_name()).
_REVOLUTE, _PRISMATIC, _WELD = "revolute", "prismatic", "weld"
_FLOATING = "rpy_floating"


def _num(x: float) -> str:
    # Round-trip precision: the models must agree to ~1e-15, not to a printed 6 digits.
    return repr(float(x))


def _vec(values) -> str:
    return " ".join(_num(v) for v in np.ravel(values))


def _quat(rotation: RotationMatrix) -> str:
    return _vec(rotation.ToQuaternion().wxyz())


def _is_identity(X: RigidTransform) -> bool:
    return X.IsNearlyIdentity(1e-14)


def _mujoco_accepts(M_BBo_B: SpatialInertia) -> bool:
    """MuJoCo's compiler needs a positive mass and a positive-definite central inertia."""
    if not M_BBo_B.get_mass() > 0.0:
        return False
    I = M_BBo_B.Shift(M_BBo_B.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
    principal = np.linalg.eigvalsh(I)
    return bool(principal[0] > 1e-12 * max(1.0, principal[-1]))


def _mjcf_name(plant, body) -> str:
    unique = sum(1 for i in range(plant.num_bodies()) if plant.get_body(BodyIndex(i)).name() == body.name()) == 1
    return body.name() if unique else f"{plant.GetModelInstanceName(body.model_instance())}/{body.name()}"


class _TreeWriter:
    """Writes the plant's kinematic tree as nested MJCF bodies.

    A Drake body becomes a MuJoCo body with the same frame; a weld becomes a nested
    body without a joint. A welded body whose inertia MuJoCo rejects (a point-mass
    payload) is merged into its parent instead: the parent's MuJoCo inertia is then
    the composite, and the merged body's children hang from the parent.
    """

    def __init__(self, plant):
        self.plant = plant
        self.inboard = {}
        for i in range(plant.num_joints()):
            joint = plant.get_joint(JointIndex(i))
            if joint.child_body().index() in self.inboard:
                raise ValueError(f"{joint.child_body().name()}: a kinematic loop (not a tree)")
            self.inboard[joint.child_body().index()] = joint
        self.children = {}
        for child, joint in sorted(self.inboard.items(), key=lambda item: int(item[0])):
            self.children.setdefault(joint.parent_body().index(), []).append(child)
        self.actuators = {}
        for i in range(plant.num_actuators()):
            actuator = plant.get_joint_actuator(JointActuatorIndex(i))
            self.actuators[actuator.joint().index()] = actuator
        self.lines = []
        # Drake body index -> name of the MuJoCo body it is (part of).
        self.mujoco_body = {}

    def write(self) -> str:
        for child in self.children.get(self.plant.world_body().index(), []):
            self._body(child, RigidTransform(), 2)
        return "\n".join(self.lines)

    def _X_PC(self, joint) -> RigidTransform:
        """Pose of the child body in the parent body at the joint's zero (MuJoCo's qpos0)."""
        X_PF = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        X_CM = joint.frame_on_child().GetFixedPoseInBodyFrame()
        # A floating body's pose is its state; its reference pose does not matter.
        X_FM = joint.X_FM() if joint.type_name() == _WELD else RigidTransform()
        return X_PF @ X_FM @ X_CM.inverse()

    def _merged(self, index) -> list:
        """[(Drake body G, X_BG)]: the body B itself and the welded bodies merged into it."""
        group, stack = [], [(index, RigidTransform())]
        while stack:
            g, X_BG = stack.pop()
            group.append((g, X_BG))
            for child in self.children.get(g, []):
                joint = self.inboard[child]
                if joint.type_name() == _WELD and not _mujoco_accepts(
                    self.plant.get_body(child).default_spatial_inertia()
                ):
                    stack.append((child, X_BG @ self._X_PC(joint)))
        return group

    def _body(self, index, X_PB_offset: RigidTransform, depth: int) -> None:
        plant = self.plant
        body, joint = plant.get_body(index), self.inboard[index]
        pad = "  " * depth
        name = _mjcf_name(plant, body)
        X_PB = X_PB_offset @ self._X_PC(joint)
        self.lines.append(
            f'{pad}<body name={quoteattr(name)} pos="{_vec(X_PB.translation())}" quat="{_quat(X_PB.rotation())}">'
        )
        group = self._merged(index)
        M_BBo_B = SpatialInertia.Zero()
        for member, X_BG in group:
            self.mujoco_body[member] = name
            # M_GGo_G → M_GBo_B: re-express in B's axes, then shift from Go to Bo.
            M_BBo_B += (
                plant.get_body(member).default_spatial_inertia().ReExpress(X_BG.rotation()).Shift(-X_BG.translation())
            )
        if not _mujoco_accepts(M_BBo_B):
            raise ValueError(
                f"{body.name()}: MuJoCo rejects its inertia (a moving body needs a "
                "positive mass and a positive-definite central inertia)"
            )
        p_BoBcm_B = M_BBo_B.get_com()
        I = M_BBo_B.Shift(p_BoBcm_B).CalcRotationalInertia().CopyToFullMatrix3()
        self.lines.append(
            f'{pad}  <inertial pos="{_vec(p_BoBcm_B)}" mass="{_num(M_BBo_B.get_mass())}" '
            f'fullinertia="{_vec([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>'
        )
        self._joint(joint, pad + "  ")
        members = {member for member, _ in group}
        for member, X_BG in group:
            for child in self.children.get(member, []):
                if child not in members:
                    self._body(child, X_BG, depth + 1)
        self.lines.append(f"{pad}</body>")

    def _joint(self, joint, pad: str) -> None:
        kind = joint.type_name()
        X_PF = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        X_CM = joint.frame_on_child().GetFixedPoseInBodyFrame()
        if kind == _FLOATING:
            if joint.parent_body().index() != self.plant.world_body().index():
                raise ValueError(f"{joint.name()}: MuJoCo free joints must hang from the world")
            if not (_is_identity(X_PF) and _is_identity(X_CM)):
                raise ValueError(f"{joint.name()}: a floating joint's frames must be the world and body frames")
            if np.any(joint.default_damping_vector() != 0.0):
                raise ValueError(f"{joint.name()}: floating-joint damping has no MuJoCo equivalent here")
            self.lines.append(f"{pad}<freejoint name={quoteattr(joint.name())}/>")
        elif kind in (_REVOLUTE, _PRISMATIC):
            axis_F = joint.revolute_axis() if kind == _REVOLUTE else joint.translation_axis()
            actuator = self.actuators.get(joint.index())
            # Drake adds the reflected rotor inertia (rotor_inertia · gear_ratio²) to the
            # mass matrix diagonal; MuJoCo's armature is exactly that.
            armature = actuator.default_reflected_inertia() if actuator is not None else 0.0
            # MuJoCo's joint axis and position live in the child body frame C (M = F at q = 0).
            self.lines.append(
                f"{pad}<joint name={quoteattr(joint.name())} "
                f'type="{"hinge" if kind == _REVOLUTE else "slide"}" pos="{_vec(X_CM.translation())}" '
                f'axis="{_vec(X_CM.rotation() @ axis_F)}" damping="{_num(joint.default_damping())}" '
                f'armature="{_num(armature)}" limited="false"/>'
            )
        elif kind != _WELD:
            raise ValueError(f"{joint.name()}: Drake joint type {kind!r} is not translated")


def mjcf_from_plant(scenario: Scenario | None = None, *, timestep_s: float = 1e-4, integrator: str = "RK4") -> str:
    """MJCF text of ``scenario``'s aerial manipulator (scene excluded).

    ``timestep_s`` and ``integrator`` ("RK4", "Euler", ...) go into ``<option>``;
    both can be changed on the compiled model (``model.opt``).
    """
    scenario = copy.deepcopy(scenario if scenario is not None else Scenario())
    scenario.scene.enabled = False
    return _mjcf(make_nominal_plant(scenario), timestep_s, integrator)[0]


def _mjcf(am: AerialManipulator, timestep_s: float, integrator: str):
    """(MJCF text, {Drake body index: MuJoCo body name})."""
    plant = am.plant
    tree = _TreeWriter(plant)
    bodies = tree.write()
    actuators = []
    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))
        limit = actuator.effort_limit()
        # Drake's continuous plant clamps u to the effort limit; so does ctrlrange here.
        clamp = (
            f' ctrllimited="true" ctrlrange="{_num(-limit)} {_num(limit)}"'
            if np.isfinite(limit)
            else ' ctrllimited="false"'
        )
        actuators.append(
            f'    <motor name={quoteattr(actuator.name())} joint={quoteattr(actuator.joint().name())} gear="1"{clamp}/>'
        )
    text = "\n".join(
        [
            f"<mujoco model={quoteattr('aerial_manip_' + plant.GetModelInstanceName(am.airframe))}>",
            "  <!-- Generated by aerial_manip.studies.crossval.mujoco_model from the Drake plant; do not edit. -->",
            '  <compiler angle="radian" inertiafromgeom="false" autolimits="false"/>',
            f'  <option timestep="{_num(timestep_s)}" integrator="{integrator}" '
            f'gravity="{_vec(plant.gravity_field().gravity_vector())}">',
            '    <flag contact="disable"/>',
            "  </option>",
            "  <worldbody>",
            bodies,
            "  </worldbody>",
            "  <actuator>",
            *actuators,
            "  </actuator>",
            "</mujoco>",
            "",
        ]
    )
    return text, tree.mujoco_body


@dataclass
class StateMap:
    """Drake (q, v) ↔ MuJoCo (qpos, qvel) for the same model, joint by joint."""

    # Per joint: (kind, Drake q start, Drake v start, MuJoCo qpos address, MuJoCo dof address).
    joints: tuple
    nq_drake: int
    nv: int
    nq_mujoco: int

    @staticmethod
    def make(plant, model) -> "StateMap":
        """The map between the Drake ``plant``'s and the MuJoCo ``model``'s joint coordinates
        (joint by joint, welds skipped)."""
        import mujoco

        joints = []
        for i in range(plant.num_joints()):
            joint = plant.get_joint(JointIndex(i))
            kind = joint.type_name()
            if kind == _WELD:
                continue
            mj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint.name())
            if mj < 0:
                raise ValueError(f"{joint.name()}: not in the MuJoCo model")
            joints.append(
                (
                    kind,
                    joint.position_start(),
                    joint.velocity_start(),
                    int(model.jnt_qposadr[mj]),
                    int(model.jnt_dofadr[mj]),
                )
            )
        return StateMap(tuple(joints), plant.num_positions(), plant.num_velocities(), model.nq)

    def to_mujoco(self, q, v):
        """(qpos, qvel) of the Drake state (q, v)."""
        qpos, qvel = np.zeros(self.nq_mujoco), np.zeros(self.nv)
        for kind, iq, iv, jq, jv in self.joints:
            if kind == _FLOATING:
                R_WB = RollPitchYaw(q[iq : iq + 3]).ToRotationMatrix()
                qpos[jq : jq + 3] = q[iq + 3 : iq + 6]
                qpos[jq + 3 : jq + 7] = R_WB.ToQuaternion().wxyz()
                qvel[jv : jv + 3] = v[iv + 3 : iv + 6]
                qvel[jv + 3 : jv + 6] = R_WB.inverse() @ v[iv : iv + 3]
            else:
                qpos[jq], qvel[jv] = q[iq], v[iv]
        return qpos, qvel

    def from_mujoco(self, qpos, qvel):
        """(q, v) in Drake's coordinates of the MuJoCo state (qpos, qvel)."""
        q, v = np.zeros(self.nq_drake), np.zeros(self.nv)
        for kind, iq, iv, jq, jv in self.joints:
            if kind == _FLOATING:
                R_WB = _quat_matrix(qpos[jq + 3 : jq + 7])
                q[iq : iq + 3] = RollPitchYaw(RotationMatrix(R_WB)).vector()
                q[iq + 3 : iq + 6] = qpos[jq : jq + 3]
                v[iv : iv + 3] = R_WB @ qvel[jv + 3 : jv + 6]
                v[iv + 3 : iv + 6] = qvel[jv : jv + 3]
            else:
                q[iq], v[iv] = qpos[jq], qvel[jv]
        return q, v

    def velocity_map(self, q) -> np.ndarray:
        """T (nv x nv) with qvel = T v at the Drake configuration q.

        Kinetic energy is coordinate-free, so M_drake = Tᵀ M_mujoco T; and since
        d/dt (R_WBᵀ w_WB_W) = R_WBᵀ ẇ_WB_W (w × w = 0), Ṫ v = 0 and the bias terms
        map the same way: C_drake − τ_g = Tᵀ qfrc_bias.
        """
        T = np.zeros((self.nv, self.nv))
        for kind, iq, iv, jq, jv in self.joints:
            if kind == _FLOATING:
                R_WB = RollPitchYaw(q[iq : iq + 3]).ToRotationMatrix().matrix()
                T[jv : jv + 3, iv + 3 : iv + 6] = np.eye(3)
                T[jv + 3 : jv + 6, iv : iv + 3] = R_WB.T
            else:
                T[jv, iv] = 1.0
        return T


def _quat_matrix(wxyz) -> np.ndarray:
    """R_WB (3x3) of a (not necessarily unit) quaternion [w, x, y, z]."""
    w, x, y, z = np.asarray(wxyz, float) / np.linalg.norm(wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass
class MujocoAerialManipulator:
    """A compiled MuJoCo model, the Drake plant it was written from, and the state map."""

    am: AerialManipulator
    model: object
    mjcf: str
    state_map: StateMap
    # MuJoCo ids of the fuselage body and of the arm actuators (Drake actuator order).
    fuselage_id: int
    actuator_ids: tuple


def make_mujoco_model(
    scenario: Scenario | None = None, *, timestep_s: float = 1e-4, integrator: str = "RK4"
) -> MujocoAerialManipulator:
    """Builds the Drake nominal plant, writes its MJCF and compiles it with MuJoCo."""
    import mujoco

    scenario = copy.deepcopy(scenario if scenario is not None else Scenario())
    scenario.scene.enabled = False
    am = make_nominal_plant(scenario)
    text, mujoco_body = _mjcf(am, timestep_s, integrator)
    model = mujoco.MjModel.from_xml_string(text)
    plant = am.plant
    actuators = tuple(
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, plant.get_joint_actuator(JointActuatorIndex(i)).name())
        for i in range(plant.num_actuators())
    )
    fuselage = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, mujoco_body[am.fuselage.index()])
    return MujocoAerialManipulator(
        am=am,
        model=model,
        mjcf=text,
        state_map=StateMap.make(plant, model),
        fuselage_id=fuselage,
        actuator_ids=actuators,
    )
