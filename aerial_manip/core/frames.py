"""Frames, angles and state layouts shared by every part of the model.

Drake monogram notation: W world (z up), H fuselage (x forward, y left, z up), m the
F/T sensor frame, E the end-effector. Angles are Drake's roll-pitch-yaw,
``R_WH = Rz(yaw) Ry(pitch) Rx(roll)``. The functions work for any scalar type
(float, AutoDiffXd, Expression): they are written out, because the template lookup
and binding of ``RollPitchYaw_[T]`` cost more than the arithmetic in a loop that runs
at every integrator stage.
"""

from __future__ import annotations

import math

import numpy as np


def _is_float_vector(v) -> bool:
    """A 1-D vector of floats (not AutoDiffXd or Expression entries, not a batch)."""
    if isinstance(v, np.ndarray):
        return v.dtype == np.float64 and v.ndim == 1
    return isinstance(v[0], float)


# The fuselage state, as the plant's airframe state output:
# [rpy_WH (3, rad), p_WH (3, m), w_WH_W (3, rad/s), v_WH_W (3, m/s)].
FUSELAGE_STATE_SIZE = 12
# The arm: 7 revolute joints; its state [q (7, rad), v (7, rad/s)].
NUM_ARM_JOINTS = 7
ARM_STATE_SIZE = 2 * NUM_ARM_JOINTS


def rotation_WH(rpy):
    """R_WH = Rz(yaw) Ry(pitch) Rx(roll) (Drake's roll-pitch-yaw) for any scalar type."""
    if _is_float_vector(rpy):  # math's scalar functions cost a tenth of NumPy's (1 kHz loops)
        r, p, y = float(rpy[0]), float(rpy[1]), float(rpy[2])
        sr, cr, sp, cp, sy, cy = math.sin(r), math.cos(r), math.sin(p), math.cos(p), math.sin(y), math.cos(y)
    else:
        sr, cr = np.sin(rpy[0]), np.cos(rpy[0])
        sp, cp = np.sin(rpy[1]), np.cos(rpy[1])
        sy, cy = np.sin(rpy[2]), np.cos(rpy[2])
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotations_WH(rpy) -> np.ndarray:
    """R_WH for every row of ``rpy`` (N, 3), float: (N, 3, 3)."""
    rpy = np.asarray(rpy, float)
    return np.moveaxis(rotation_WH(rpy.T), -1, 0)


def rpy_from_rotation(R):
    """Roll-pitch-yaw (rad) of a rotation matrix (float; pitch in [-π/2, π/2])."""
    R = np.asarray(R, float)
    return np.array(
        [math.atan2(R[2, 1], R[2, 2]), math.asin(min(1.0, max(-1.0, -R[2, 0]))), math.atan2(R[1, 0], R[0, 0])]
    )


def wrap_angle(angle):
    """``angle`` wrapped to (-π, π], rad, for any scalar type."""
    return np.arctan2(np.sin(angle), np.cos(angle))


def cross3(a, b):
    """a × b for 3-vectors of any scalar type (float, AutoDiffXd, Expression)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def skew(a):
    """The matrix [a×] with [a×] b = a × b (3×3, any scalar type)."""
    zero = 0.0 * a[0]
    return np.array([[zero, -a[2], a[1]], [a[2], zero, -a[0]], [-a[1], a[0], zero]])


def body_rates(fuselage_state):
    """(R_WH, u): the rotation and the fuselage angular velocity expressed in H (rad/s),
    u = R_WHᵀ w_WH_W, from one fuselage state (any scalar type)."""
    R_WH = rotation_WH(fuselage_state[0:3])
    return R_WH, R_WH.T @ fuselage_state[6:9]


def body_rates_series(fuselage_states) -> np.ndarray:
    """u = R_WHᵀ w_WH_W (rad/s, in H) for every row of a (N, 12) fuselage-state log."""
    states = np.asarray(fuselage_states, float)
    return np.einsum("nji,nj->ni", rotations_WH(states[:, 0:3]), states[:, 6:9])


def euler_rates_to_body_rates(rpy, rpy_dot):
    """Q⁻¹ of the paper's Fig. 4: body rates u (in H) from roll-pitch-yaw rates (ZYX)."""
    roll, pitch = rpy[0], rpy[1]
    sr, cr = np.sin(roll), np.cos(roll)
    sp, cp = np.sin(pitch), np.cos(pitch)
    return np.array(
        [rpy_dot[0] - sp * rpy_dot[2], cr * rpy_dot[1] + sr * cp * rpy_dot[2], -sr * rpy_dot[1] + cr * cp * rpy_dot[2]]
    )


def yaw_rate_from_body_rates(rpy, u):
    """ψ̇ (rad/s) from body rates u (in H), ZYX convention."""
    roll, pitch = rpy[0], rpy[1]
    return (np.sin(roll) * u[1] + np.cos(roll) * u[2]) / np.cos(pitch)


def distance_to_plane(r_W, R_WH, p_WH, n_H, p_H):
    """Signed distance (m) of the point ``r_W`` from the plane through ``p_H`` with unit
    normal ``n_H`` (both in the fuselage frame H at pose (R_WH, p_WH)); with the unit
    normal in W, ``(distance, n_W)``."""
    n_W = R_WH @ n_H
    return n_W @ (r_W - (p_WH + R_WH @ p_H)), n_W


def horizontal_offset_from_axis(r_W, p_WH):
    """The horizontal vector (m, in W, z = 0) from the vertical line through ``p_WH``
    (the yaw axis through Ho) to ``r_W``, and its length; an exact zero (with zero
    derivatives) on the axis, where sqrt has no derivative."""
    d = (r_W - p_WH) * np.array([1.0, 1.0, 0.0])
    d2 = d[0] * d[0] + d[1] * d[1]
    return d, (np.sqrt(d2) if d2 > 0 else d2 * 0.0)


def so3_log(R) -> np.ndarray:
    """The rotation vector φ (rad) with exp([φ×]) = R, |φ| ≤ π, float."""
    R = np.asarray(R, float)
    cos_angle = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    angle = float(np.arccos(cos_angle))
    vee = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-6:
        return vee
    if np.pi - angle < 1e-6:  # near π: the axis from the symmetric part
        axis = np.sqrt(np.maximum(np.diag(R) + 1.0, 0.0) / 2.0)
        axis *= np.where(np.sign(vee) == 0, 1.0, np.sign(vee))
        return angle * axis / np.linalg.norm(axis)
    return angle / np.sin(angle) * vee
