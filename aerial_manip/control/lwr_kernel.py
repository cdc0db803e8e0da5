"""The LWR's kinematics and the Cartesian impedance law, as plain array code.

One source, two ways to run it: compiled with numba for ``float`` (the 1 kHz controller of
the simulations, ~20 µs a call), and as ordinary Python on NumPy object arrays for
``AutoDiffXd`` (trim and linearisation). Everything here is written for both: arrays are
created as ``_zeros(shape, zero)`` (``zero`` a scalar of the caller's type), small
matrix products and solves are written out, and no library routine that object arrays
lack is called.

The kinematic and mass data come from the Drake plant (``ChainModel.from_plant``); the
tests compare every quantity with the plant's own to 1e-12.

Chain: fuselage H → (weld) m = lwr_link_0 → joints 1..7 → lwr_link_7 → the tool (gripper
and payload, rigid) with the tcp E. Link i's pose ``X_W,i = X_W,i−1 X_PF,i X_FM,i(q_i)
X_MC,i`` (Drake's joint frames: F on the parent, M on the child, rotation q_i about the
axis in F).
"""

from __future__ import annotations

import types
from dataclasses import dataclass

import numpy as np
from numba import njit

N_JOINTS = 7
N_LINKS = 8  # lwr_link_0 .. lwr_link_7


@dataclass(frozen=True)
class ChainModel:
    """The arm's kinematic and mass data, in plain float arrays (read from a plant).

    ``R_Hm``, ``p_Hm``: the arm base m in H. Per joint i (0-based): ``R_PF[i]``, ``p_PF[i]``
    (its frame F in the parent link's frame), ``axis[i]`` (unit, in F), ``R_MC[i]``,
    ``p_MC[i]`` (the child link's frame in the joint's frame M). Per link k = 0..7:
    ``link_mass[k]`` (kg), ``link_com[k]`` (its CoM in the link frame, m). The tool (all
    bodies welded to link 7: gripper, payload): ``tool_mass``, ``tool_com`` (in link 7);
    the tcp E in link 7: ``R_7E``, ``p_7E``. ``arm_mass``: links + tool, kg.
    """

    R_Hm: np.ndarray
    p_Hm: np.ndarray
    R_PF: np.ndarray
    p_PF: np.ndarray
    axis: np.ndarray
    R_MC: np.ndarray
    p_MC: np.ndarray
    link_mass: np.ndarray
    link_com: np.ndarray
    tool_mass: float
    tool_com: np.ndarray
    R_7E: np.ndarray
    p_7E: np.ndarray

    @property
    def arm_mass(self) -> float:
        return float(self.link_mass.sum() + self.tool_mass)

    def arrays(self) -> tuple:
        """The arrays in the order the kernel functions take them."""
        return (
            self.R_Hm,
            self.p_Hm,
            self.R_PF,
            self.p_PF,
            self.axis,
            self.R_MC,
            self.p_MC,
            self.link_mass,
            self.link_com,
            float(self.tool_mass),
            self.tool_com,
            self.R_7E,
            self.p_7E,
        )

    @staticmethod
    def from_plant(am) -> "ChainModel":
        """The data of the arm of ``am`` (an AerialManipulator, float plant) at its default
        parameters."""
        plant = am.plant
        context = am.default_context
        X_Hm = am.X_Hm
        link_0 = am.arm_bodies[0]
        X_m0 = plant.CalcRelativeTransform(context, am.frame_m, link_0.body_frame())
        if not np.allclose(X_m0.GetAsMatrix4(), np.eye(4), atol=1e-12):
            raise ValueError("lwr_link_0 must coincide with the F/T frame m")
        R_PF, p_PF, axes, R_MC, p_MC = [], [], [], [], []
        for joint in am.arm_joints:
            X_PF = joint.frame_on_parent().GetFixedPoseInBodyFrame()
            X_CM = joint.frame_on_child().GetFixedPoseInBodyFrame()
            X_MC = X_CM.inverse()
            R_PF.append(X_PF.rotation().matrix())
            p_PF.append(X_PF.translation())
            axes.append(joint.revolute_axis())
            R_MC.append(X_MC.rotation().matrix())
            p_MC.append(X_MC.translation())
        link_mass = np.array([body.default_mass() for body in am.arm_bodies])
        link_com = np.array([body.default_com() for body in am.arm_bodies])
        link_7 = am.arm_bodies[7]
        tool_bodies = [plant.get_body(index) for index in plant.GetBodyIndices(am.gripper)] if am.gripper else []
        arm_body_ids = {int(body.index()) for body in am.arm_bodies}
        tool_bodies += [
            plant.get_body(index) for index in plant.GetBodyIndices(am.arm) if int(index) not in arm_body_ids
        ]
        tool_mass, tool_moment = 0.0, np.zeros(3)
        for body in tool_bodies:
            X_7B = plant.CalcRelativeTransform(context, link_7.body_frame(), body.body_frame())
            tool_mass += body.default_mass()
            tool_moment += body.default_mass() * (X_7B @ body.default_com())
        tool_com = tool_moment / tool_mass if tool_mass > 0 else np.zeros(3)
        X_7E = plant.CalcRelativeTransform(context, link_7.body_frame(), am.frame_E)
        return ChainModel(
            R_Hm=X_Hm.rotation().matrix(),
            p_Hm=X_Hm.translation().copy(),
            R_PF=np.array(R_PF),
            p_PF=np.array(p_PF),
            axis=np.array(axes),
            R_MC=np.array(R_MC),
            p_MC=np.array(p_MC),
            link_mass=link_mass,
            link_com=link_com,
            tool_mass=float(tool_mass),
            tool_com=tool_com,
            R_7E=X_7E.rotation().matrix(),
            p_7E=X_7E.translation().copy(),
        )


# --------------------------------------------------------------------------------------
# Small linear algebra, written out (numba and object arrays alike).
# --------------------------------------------------------------------------------------


def _zeros(shape, zero):
    """An array of zeros of ``zero``'s scalar type (the compiled twin: plain float zeros)."""
    return np.zeros(shape) * zero


def _unit_z(zero):
    return np.array([0.0, 0.0, 1.0]) + zero


def _zeros_float(shape, zero):
    return np.zeros(shape)


def _unit_z_float(zero):
    return np.array([0.0, 0.0, 1.0])


def _matmul(A, B, zero):
    n, k = A.shape
    m = B.shape[1]
    C = _zeros((n, m), zero)
    for i in range(n):
        for j in range(m):
            acc = zero
            for r in range(k):
                acc = acc + A[i, r] * B[r, j]
            C[i, j] = acc
    return C


def _matvec(A, x, zero):
    n, k = A.shape
    y = _zeros(n, zero)
    for i in range(n):
        acc = zero
        for r in range(k):
            acc = acc + A[i, r] * x[r]
        y[i] = acc
    return y


def _matTvec(A, x, zero):
    """Aᵀ x."""
    n, k = A.shape
    y = _zeros(k, zero)
    for j in range(k):
        acc = zero
        for r in range(n):
            acc = acc + A[r, j] * x[r]
        y[j] = acc
    return y


def _cross(a, b, zero):
    c = _zeros(3, zero)
    c[0] = a[1] * b[2] - a[2] * b[1]
    c[1] = a[2] * b[0] - a[0] * b[2]
    c[2] = a[0] * b[1] - a[1] * b[0]
    return c


def _dot(a, b, zero):
    acc = zero
    for i in range(a.shape[0]):
        acc = acc + a[i] * b[i]
    return acc


def _axis_rotation(axis, angle, zero):
    """exp([axis×] angle) for a unit axis (Rodrigues)."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = axis[0], axis[1], axis[2]
    t = 1.0 - c
    R = _zeros((3, 3), zero)
    R[0, 0] = c + x * x * t
    R[0, 1] = x * y * t - z * s
    R[0, 2] = x * z * t + y * s
    R[1, 0] = y * x * t + z * s
    R[1, 1] = c + y * y * t
    R[1, 2] = y * z * t - x * s
    R[2, 0] = z * x * t - y * s
    R[2, 1] = z * y * t + x * s
    R[2, 2] = c + z * z * t
    return R


def _rotation_rpy(r, p, y, zero):
    """Drake's roll-pitch-yaw R = Rz(y) Ry(p) Rx(r)."""
    sr, cr, sp, cp, sy, cy = np.sin(r), np.cos(r), np.sin(p), np.cos(p), np.sin(y), np.cos(y)
    R = _zeros((3, 3), zero)
    R[0, 0] = cy * cp
    R[0, 1] = cy * sp * sr - sy * cr
    R[0, 2] = cy * sp * cr + sy * sr
    R[1, 0] = sy * cp
    R[1, 1] = sy * sp * sr + cy * cr
    R[1, 2] = sy * sp * cr - cy * sr
    R[2, 0] = -sp
    R[2, 1] = cp * sr
    R[2, 2] = cp * cr
    return R


def _solve_spd(A, B, zero):
    """A⁻¹ B for a symmetric positive definite A (Cholesky), B with several columns."""
    n = A.shape[0]
    L = _zeros((n, n), zero)
    for i in range(n):
        for j in range(i + 1):
            acc = A[i, j]
            for k in range(j):
                acc = acc - L[i, k] * L[j, k]
            if i == j:
                L[i, i] = np.sqrt(acc)
            else:
                L[i, j] = acc / L[j, j]
    m = B.shape[1]
    X = _zeros((n, m), zero)
    for c in range(m):
        y = _zeros(n, zero)
        for i in range(n):
            acc = B[i, c]
            for k in range(i):
                acc = acc - L[i, k] * y[k]
            y[i] = acc / L[i, i]
        for i in range(n - 1, -1, -1):
            acc = y[i]
            for k in range(i + 1, n):
                acc = acc - L[k, i] * X[k, c]
            X[i, c] = acc / L[i, i]
    return X


def damped_pinv(J, damping, zero):
    """Jᵀ (J Jᵀ + λ² I)⁻¹ (λ = 0: the Moore–Penrose inverse of a full-row-rank J)."""
    rows = J.shape[0]
    A = _matmul(J, J.T.copy(), zero)
    for i in range(rows):
        A[i, i] = A[i, i] + damping * damping
    return _solve_spd(A, J, zero).T.copy()  # A symmetric: (A⁻¹ J)ᵀ = Jᵀ A⁻¹


# --------------------------------------------------------------------------------------
# Kinematics of the chain.
# --------------------------------------------------------------------------------------


def chain_kinematics(
    R_Hm, p_Hm, R_PF, p_PF, axis, R_MC, p_MC, link_mass, link_com, tool_mass, tool_com, R_7E, p_7E, fuselage_state, q
):
    """Link frames, joint axes and origins, the tcp, the arm's CoM, in W.

    Returns (R_links (8,3,3), p_links (8,3), z (7,3) joint axes in W, o (7,3) joint
    origins in W, R_WE (3,3), p_WE (3), r_cog (3), J_cog (3,7), gravity-free CoM data
    (com_W (9,3): the 8 link CoMs and the tool's; masses (9))."""
    zero = q[0] * 0.0
    R_WH = _rotation_rpy(fuselage_state[0], fuselage_state[1], fuselage_state[2], zero)
    R = _matmul(R_WH, R_Hm, zero)
    p = fuselage_state[3:6] + _matvec(R_WH, p_Hm, zero)
    R_links = _zeros((N_LINKS, 3, 3), zero)
    p_links = _zeros((N_LINKS, 3), zero)
    z = _zeros((N_JOINTS, 3), zero)
    o = _zeros((N_JOINTS, 3), zero)
    R_links[0] = R
    p_links[0] = p
    for i in range(N_JOINTS):
        R_F = _matmul(R, R_PF[i], zero)
        p_F = p + _matvec(R, p_PF[i], zero)
        z[i] = _matvec(R_F, axis[i], zero)
        o[i] = p_F
        R_M = _matmul(R_F, _axis_rotation(axis[i], q[i], zero), zero)
        R = _matmul(R_M, R_MC[i], zero)
        p = p_F + _matvec(R_M, p_MC[i], zero)
        R_links[i + 1] = R
        p_links[i + 1] = p
    R_WE = _matmul(R, R_7E, zero)
    p_WE = p + _matvec(R, p_7E, zero)
    com_W = _zeros((N_LINKS + 1, 3), zero)
    masses = np.zeros(N_LINKS + 1)
    for k in range(N_LINKS):
        com_W[k] = p_links[k] + _matvec(R_links[k], link_com[k], zero)
        masses[k] = link_mass[k]
    com_W[N_LINKS] = p_links[N_LINKS - 1] + _matvec(R_links[N_LINKS - 1], tool_com, zero)
    masses[N_LINKS] = tool_mass
    total = masses.sum()
    r_cog = _zeros(3, zero)
    for k in range(N_LINKS + 1):
        r_cog = r_cog + masses[k] * com_W[k]
    r_cog = r_cog / total
    J_cog = _zeros((3, N_JOINTS), zero)
    for k in range(1, N_LINKS + 1):  # link 0 does not move with the joints
        last = k if k < N_LINKS else N_LINKS - 1  # the joints that move body k: 1..k (tool: all)
        for j in range(last):
            column = _cross(z[j], com_W[k] - o[j], zero) * (masses[k] / total)
            for a in range(3):
                J_cog[a, j] = J_cog[a, j] + column[a]
    return R_links, p_links, z, o, R_WE, p_WE, r_cog, J_cog, com_W, masses


def point_jacobian(z, o, point, joints, zero):
    """(3, 7): ∂ṗ/∂q̇ of a point moved by the first ``joints`` joints, in W."""
    J = _zeros((3, N_JOINTS), zero)
    for j in range(joints):
        column = _cross(z[j], point - o[j], zero)
        for a in range(3):
            J[a, j] = column[a]
    return J


def gravity_compensation(z, o, com_W, masses, gravity, zero):
    """Joint torques (7) that hold the arm against gravity −g ẑ_W: −Σ m_k J_kᵀ g_W."""
    tau = _zeros(N_JOINTS, zero)
    for k in range(1, N_LINKS + 1):
        last = k if k < N_LINKS else N_LINKS - 1
        for j in range(last):
            # −(z_j × (c_k − o_j)) · (m_k g_W) with g_W = (0, 0, −g)
            column = _cross(z[j], com_W[k] - o[j], zero)
            tau[j] = tau[j] + column[2] * masses[k] * gravity
    return tau


def orientation_error(R_d, R, zero):
    """2 sin(θ/2) k (in W) for R_d Rᵀ = exp(θ k×): rotates E toward the target."""
    E = _matmul(R_d, R.T.copy(), zero)
    vee = _zeros(3, zero)
    vee[0] = E[2, 1] - E[1, 2]
    vee[1] = E[0, 2] - E[2, 0]
    vee[2] = E[1, 0] - E[0, 1]
    # 1 + tr E = 4 cos²(θ/2); bounded away from 0 so that θ → π stays finite.
    c = 1.0 + E[0, 0] + E[1, 1] + E[2, 2]
    if c < 1e-6:
        c = c * 0.0 + 1e-6
    return vee / np.sqrt(c)


# Layout of the law's parameters (one float vector, so numba gets plain data): the
# start index of each entry (vectors: 3, 6 or 7 long).
P_K = 0  # K_x (6), diagonal in m: [x, y, z, rx, ry, rz]
P_D = 6  # D_x (6), diagonal in m
P_COG_K, P_COG_C, P_NS_DAMPING, P_LIMIT_K, P_PINV = 12, 13, 14, 15, 16
P_WALL_ON, P_WALL_OFFSET, P_WALL_K, P_WALL_C = 17, 18, 19, 20
P_WALL_N = 21  # unit wall normal in m (3)
P_PLANE_N = 24  # unit normal of P in H (3)
P_PLANE_P = 27  # a point of P in H (3)
P_YAW_MODE, P_AT_COG, P_YAW_HOME_K, P_GRAVITY = 30, 31, 32, 33
P_Q_LOW, P_Q_HIGH, P_TAU_LIMIT = 34, 41, 48  # (7 each)
N_PARAMETERS = 55
ELBOW_LINK = 4


def impedance_law(
    R_Hm,
    p_Hm,
    R_PF,
    p_PF,
    axis,
    R_MC,
    p_MC,
    link_mass,
    link_com,
    tool_mass,
    tool_com,
    R_7E,
    p_7E,
    parameters,
    fuselage_state,
    arm_state,
    p_d,
    R_d,
    v_d,
    w_d,
    yaw_home,
):
    """τ_d of eq. (11) and its parts, for a target pose and twist of E in W.

    Returns a tuple: (total (7, clipped), unclipped, cartesian, wall, null_space, cog (τ_CoG
    incl. the joint terms, before the projection), gravity, J (6×7, rows [v; w]), J_pinv,
    cog_force (W), wrench (W, [f; τ]), p_WE, p_mE, cog_distance, yaw_torque (mode yaw
    axis; 0 else), J_8 (6×8, mode yaw axis; zeros else), J_8_pinv, null_space_8 (8), cog_8
    (8, the 8-joint τ_CoG before its projection))."""
    zero = arm_state[0] * 0.0
    q, v_arm = arm_state[0:7], arm_state[7:14]
    R_links, p_links, z, o, R_WE, p_WE, r_cog, J_cog, com_W, masses = chain_kinematics(
        R_Hm,
        p_Hm,
        R_PF,
        p_PF,
        axis,
        R_MC,
        p_MC,
        link_mass,
        link_com,
        tool_mass,
        tool_com,
        R_7E,
        p_7E,
        fuselage_state,
        q,
    )
    w_H, v_H, p_WH = fuselage_state[6:9], fuselage_state[9:12], fuselage_state[3:6]
    R_Wm, p_Wm = R_links[0], p_links[0]
    # J_q: E's translational rows (v) over its rotational rows (w), arm joints only.
    J = _zeros((6, N_JOINTS), zero)
    J_v = point_jacobian(z, o, p_WE, N_JOINTS, zero)
    for j in range(N_JOINTS):
        for a in range(3):
            J[a, j] = J_v[a, j]
            J[3 + a, j] = z[j, a]
    v_rel = _matvec(J, v_arm, zero)
    v_WE = v_H + _cross(w_H, p_WE - p_WH, zero) + v_rel[0:3]
    w_WE = w_H + v_rel[3:6]
    # Eq. (12), gains diagonal in m.
    e_p = _matTvec(R_Wm, p_d - p_WE, zero)
    e_r = _matTvec(R_Wm, orientation_error(R_d, R_WE, zero), zero)
    de_p = _matTvec(R_Wm, v_d - v_WE, zero)
    de_r = _matTvec(R_Wm, w_d - w_WE, zero)
    K, D = parameters[P_K : P_K + 6], parameters[P_D : P_D + 6]
    force_m = K[0:3] * e_p + D[0:3] * de_p
    torque_m = K[3:6] * e_r + D[3:6] * de_r
    wrench = _zeros(6, zero)
    wrench[0:3] = _matvec(R_Wm, force_m, zero)
    wrench[3:6] = _matvec(R_Wm, torque_m, zero)
    tau_cart = _matTvec(J, wrench, zero)
    # The protection wall, fixed in m: a normal force on E only, so it slides.
    tau_wall = _zeros(N_JOINTS, zero)
    if parameters[P_WALL_ON] > 0.5:
        n_W = _matvec(R_Wm, parameters[P_WALL_N : P_WALL_N + 3], zero)
        penetration = parameters[P_WALL_OFFSET] - _dot(n_W, p_WE - p_Wm, zero)
        if penetration > 0:
            force = parameters[P_WALL_K] * penetration - parameters[P_WALL_C] * _dot(n_W, v_rel[0:3], zero)
            if force > 0:  # a wall pushes, never pulls
                tau_wall = _matTvec(J_v, n_W * force, zero)
    # Null-space CoG control, eqs. (13)-(16).
    yaw_mode = parameters[P_YAW_MODE] > 0.5
    v_cog = _matvec(J_cog, v_arm, zero)
    d = _zeros(3, zero)
    d_dot = _zeros(3, zero)
    if yaw_mode:
        d[0], d[1] = r_cog[0] - p_WH[0], r_cog[1] - p_WH[1]
        d2 = d[0] * d[0] + d[1] * d[1]
        # sqrt'(0) is infinite: an exact zero (with zero derivatives) on the axis.
        cog_distance = np.sqrt(d2) if d2 > 0 else d2 * 0.0
        swirl = _cross(_unit_z(zero), r_cog - p_WH, zero) * w_H[2]
        d_dot[0], d_dot[1] = v_cog[0] + swirl[0], v_cog[1] + swirl[1]
    else:
        R_WH = _rotation_rpy(fuselage_state[0], fuselage_state[1], fuselage_state[2], zero)
        n_P = _matvec(R_WH, parameters[P_PLANE_N : P_PLANE_N + 3], zero)
        p_P = p_WH + _matvec(R_WH, parameters[P_PLANE_P : P_PLANE_P + 3], zero)
        cog_distance = _dot(n_P, r_cog - p_P, zero)
        d = n_P * cog_distance
        d_dot = n_P * _dot(n_P, v_cog, zero)
    f_cog = d * (-parameters[P_COG_K]) - d_dot * parameters[P_COG_C]
    if parameters[P_AT_COG] > 0.5:
        J_4, p_W4 = J_cog, r_cog
    else:
        p_W4 = p_links[ELBOW_LINK]
        J_4 = point_jacobian(z, o, p_W4, ELBOW_LINK, zero)
    joint_terms = v_arm * (-parameters[P_NS_DAMPING])
    q_low, q_high, k_limit = (
        parameters[P_Q_LOW : P_Q_LOW + 7],
        parameters[P_Q_HIGH : P_Q_HIGH + 7],
        parameters[P_LIMIT_K],
    )
    for j in range(N_JOINTS):  # joint-limit avoidance inside the margin
        if q[j] > q_high[j]:
            joint_terms[j] = joint_terms[j] - k_limit * (q[j] - q_high[j])
        elif q[j] < q_low[j]:
            joint_terms[j] = joint_terms[j] - k_limit * (q[j] - q_low[j])
    tau_cog = _matTvec(J_4, f_cog, zero) + joint_terms
    J_pinv = damped_pinv(J, parameters[P_PINV], zero)
    P_null = _matmul(J_pinv, J, zero)  # (7, 7); the projector is I − (J⁺J)ᵀ
    tau_nsp = tau_cog - _matTvec(P_null, tau_cog, zero)
    gravity = gravity_compensation(z, o, com_W, masses, parameters[P_GRAVITY], zero)
    unclipped = tau_cart + tau_wall + tau_nsp + gravity
    limit = parameters[P_TAU_LIMIT : P_TAU_LIMIT + 7]
    total = _zeros(N_JOINTS, zero)
    for j in range(N_JOINTS):
        value = unclipped[j]
        if value > limit[j]:
            value = value * 0.0 + limit[j]
        elif value < -limit[j]:
            value = value * 0.0 - limit[j]
        total[j] = value
    # The 8-joint chain [yaw, q1..q7] (mode yaw axis).
    J_8 = _zeros((6, N_JOINTS + 1), zero)
    J_8_pinv = _zeros((N_JOINTS + 1, 6), zero)
    tau_nsp_8 = _zeros(N_JOINTS + 1, zero)
    tau_cog_8 = _zeros(N_JOINTS + 1, zero)
    yaw_torque = zero
    if yaw_mode:
        e_z = _unit_z(zero)
        column = _cross(e_z, p_WE - p_WH, zero)
        for a in range(3):
            J_8[a, 0] = column[a]
            J_8[3 + a, 0] = e_z[a]
        for j in range(N_JOINTS):
            for a in range(6):
                J_8[a, j + 1] = J[a, j]
        J_4_8 = _zeros((3, N_JOINTS + 1), zero)
        column = _cross(e_z, p_W4 - p_WH, zero)
        for a in range(3):
            J_4_8[a, 0] = column[a]
            for j in range(N_JOINTS):
                J_4_8[a, j + 1] = J_4[a, j]
        # The yaw joint's own null-space task: a weak spring to the home heading. With
        # the CoG on the axis, yawing does not move the CoG, and without it that
        # self-motion is neutral (λ ≈ 4e-6: no isolated equilibrium).
        heading = np.arctan2(np.sin(fuselage_state[2] - yaw_home), np.cos(fuselage_state[2] - yaw_home))
        tau_cog_8 = _matTvec(J_4_8, f_cog, zero)
        tau_cog_8[0] = tau_cog_8[0] - parameters[P_YAW_HOME_K] * heading
        for j in range(N_JOINTS):
            tau_cog_8[j + 1] = tau_cog_8[j + 1] + joint_terms[j]
        J_8_pinv = damped_pinv(J_8, parameters[P_PINV], zero)
        tau_nsp_8 = tau_cog_8 - _matTvec(_matmul(J_8_pinv, J_8, zero), tau_cog_8, zero)
        yaw_torque = tau_nsp_8[0]
    p_mE = _matTvec(R_Wm, p_WE - p_Wm, zero)
    return (
        total,
        unclipped,
        tau_cart,
        tau_wall,
        tau_nsp,
        tau_cog,
        gravity,
        J,
        J_pinv,
        f_cog,
        wrench,
        p_WE,
        p_mE,
        cog_distance,
        yaw_torque,
        J_8,
        J_8_pinv,
        tau_nsp_8,
        tau_cog_8,
    )


def chain_points(
    R_Hm, p_Hm, R_PF, p_PF, axis, R_MC, p_MC, link_mass, link_com, tool_mass, tool_com, R_7E, p_7E, fuselage_state, q
):
    """(p_WE, R_WE, p_mE, r_cog (W)) only: what the cheap outputs need."""
    R_links, p_links, z, o, R_WE, p_WE, r_cog, J_cog, com_W, masses = chain_kinematics(
        R_Hm,
        p_Hm,
        R_PF,
        p_PF,
        axis,
        R_MC,
        p_MC,
        link_mass,
        link_com,
        tool_mass,
        tool_com,
        R_7E,
        p_7E,
        fuselage_state,
        q,
    )
    return p_WE, R_WE, _matTvec(R_links[0], p_WE - p_links[0], q[0] * 0.0), r_cog


def target_in_world(R_Hm, p_Hm, target, fuselage_state, in_base):
    """(p_WEd, R_WEd, v_WEd_W, w_WEd_W) of an ``ee_target`` [p, rpy, v, w] given in W, or
    (``in_base``) in the arm's base frame m, placed with the fuselage state
    [rpy_WH, p_WH, w_WH_W, v_WH_W]."""
    zero = target[0] * 0.0
    R_d = _rotation_rpy(target[3], target[4], target[5], zero)
    if not in_base:
        return target[0:3].copy(), R_d, target[6:9].copy(), target[9:12].copy()
    s = fuselage_state
    R_WH = _rotation_rpy(s[0], s[1], s[2], zero)
    R_Wm = _matmul(R_WH, R_Hm, zero)
    p = s[3:6] + _matvec(R_WH, p_Hm, zero) + _matvec(R_Wm, target[0:3], zero)
    w_W = s[6:9]
    v = s[9:12] + _cross(w_W, p - s[3:6], zero) + _matvec(R_Wm, target[6:9], zero)
    return p, _matmul(R_Wm, R_d, zero), v, w_W + _matvec(R_Wm, target[9:12], zero)


def impedance_torque(
    R_Hm,
    p_Hm,
    R_PF,
    p_PF,
    axis,
    R_MC,
    p_MC,
    link_mass,
    link_com,
    tool_mass,
    tool_com,
    R_7E,
    p_7E,
    parameters,
    fuselage_state,
    arm_state,
    target,
    in_base,
    yaw_home,
):
    """What the controller's step needs of ``impedance_law``: (τ_d (7, clipped), τ_ψ (the
    yaw joint's null-space torque, mode yaw axis; 0 else)) for an ``ee_target`` [p, rpy,
    v, w] in W or (``in_base``) in m. Compiled, the parts stay inside the kernel: nothing
    else is boxed into Python objects at each step."""
    p_d, R_d, v_d, w_d = target_in_world(R_Hm, p_Hm, target, fuselage_state, in_base)
    terms = impedance_law(
        R_Hm,
        p_Hm,
        R_PF,
        p_PF,
        axis,
        R_MC,
        p_MC,
        link_mass,
        link_com,
        tool_mass,
        tool_com,
        R_7E,
        p_7E,
        parameters,
        fuselage_state,
        arm_state,
        p_d,
        R_d,
        v_d,
        w_d,
        yaw_home,
    )
    return terms[0], terms[14]


def warm_up(chain: "ChainModel", parameters) -> None:
    """Compiles (or loads from numba's cache) the float kernels for the argument types of
    the controller's calls, so that no simulation pays it in its first step."""
    arrays = chain.arrays()
    # A bent arm (the straight one is singular); the values do not matter, the types do.
    arm = np.r_[0.1, 0.6, 0.1, -1.2, 0.1, 0.8, 0.1, np.zeros(N_JOINTS)]
    s, target = np.zeros(12), np.zeros(12)
    p_d, R_d, v_d, w_d = COMPILED["target_in_world"](chain.R_Hm, chain.p_Hm, target, s, True)
    COMPILED["impedance_law"](*arrays, parameters, s, arm, p_d, R_d, v_d, w_d, 0.0)
    COMPILED["chain_points"](*arrays, s, arm[0:N_JOINTS])
    for in_base in (False, True):
        COMPILED["impedance_torque"](*arrays, parameters, s, arm, target, in_base, 0.0)


_KERNEL_FUNCTIONS = (
    "_matmul",
    "_matvec",
    "_matTvec",
    "_cross",
    "_dot",
    "_axis_rotation",
    "_rotation_rpy",
    "_solve_spd",
    "damped_pinv",
    "chain_kinematics",
    "point_jacobian",
    "gravity_compensation",
    "orientation_error",
    "impedance_law",
    "chain_points",
    "target_in_world",
    "impedance_torque",
)


def _compile() -> dict | None:
    """The float path: copies of the functions above whose globals are a namespace of
    their compiled twins (so that numba resolves the calls between them), each compiled
    with numba; the module's own functions stay Python for AutoDiff."""
    namespace = dict(globals())
    # Float arrays need no scalar to copy the type from (one allocation, not two).
    namespace["_zeros"], namespace["_unit_z"] = njit(_zeros_float), njit(_unit_z_float)
    for name in _KERNEL_FUNCTIONS:
        function = globals()[name]
        copy = types.FunctionType(function.__code__, namespace, name, function.__defaults__, function.__closure__)
        namespace[name] = njit(cache=True)(copy)
    return {name: namespace[name] for name in _KERNEL_FUNCTIONS}


# The compiled float functions by name (the Python ones stay as they are for AutoDiff).
COMPILED = _compile()
