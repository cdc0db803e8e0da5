"""The estimators' arithmetic as compiled kernels on plain float arrays: the navigation
filter's, and the target tracker's carry between frames.

Each kernel is the filter's NumPy code written again, operation for operation and in the
same order (the same products through the same BLAS/LAPACK routines, ``@`` and
``numpy.linalg.solve``; the same scalar expressions through libm), so that the compiled
filter gives the numbers of the NumPy one bit for bit on the machine that runs it (checked
against the logs of the NumPy filter: the default mission, a faulted mission and the
estimator hovers of ``tests/test_estimation.py``). The one step that is not in a kernel
is the ``arccos`` of the attitude residual: NumPy's ``arccos`` is a SIMD routine that
differs from libm's in the last bit, so the filter calls NumPy's between
``attitude_prepare`` and ``attitude_finish``.

Layouts as ``estimation.py``: nominal [t, p (3), v (3), R_WH (9, row-major), b_g (3),
b_a (3), c_a (3), c_p (3)] (c_a: the AHRS's roll-pitch-yaw error, c_p: the GPS position's
correlated error); the error state [δp, δv, δθ, δb_g, δb_a, δc_a, δc_p]; an entry of the
history [nominal (28), P (441, row-major), IMU sample (9): body rates, specific force,
rpy]. ``gm`` = [τ_a, σ_a², τ_p, σ_p²]: the Gauss–Markov errors' correlation times (s) and
stationary variances (σ² = 0: the state is not modelled, it stays 0).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

N_ERROR = 21
N_NOMINAL = 28
N_IMU = 9
ENTRY_SIZE = N_NOMINAL + N_ERROR * N_ERROR + N_IMU
_P_START = N_NOMINAL
_IMU_START = N_NOMINAL + N_ERROR * N_ERROR


@njit(cache=True)
def so3_exp(x, y, z):
    """exp([φ×]) of the rotation vector φ = (x, y, z) (rad): I + a K + b K², K = [φ×], written out."""
    angle2 = x * x + y * y + z * z
    if angle2 < 1e-16:
        a, b = 1.0, 0.5
    else:
        angle = math.sqrt(angle2)
        a, b = math.sin(angle) / angle, (1.0 - math.cos(angle)) / angle2
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = 1.0 - b * (y * y + z * z), b * x * y - a * z, b * x * z + a * y
    R[1, 0], R[1, 1], R[1, 2] = b * x * y + a * z, 1.0 - b * (x * x + z * z), b * y * z - a * x
    R[2, 0], R[2, 1], R[2, 2] = b * x * z - a * y, b * y * z + a * x, 1.0 - b * (x * x + y * y)
    return R


@njit(cache=True)
def rotation_rpy(r, p, y):
    """R_WH = Rz(yaw) Ry(pitch) Rx(roll), as ``frames.rotation_WH`` for floats."""
    sr, cr, sp, cp, sy, cy = math.sin(r), math.cos(r), math.sin(p), math.cos(p), math.sin(y), math.cos(y)
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    R[1, 0], R[1, 1], R[1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    R[2, 0], R[2, 1], R[2, 2] = -sp, cp * sr, cp * cr
    return R


@njit(cache=True)
def _skew(a):
    zero = 0.0 * a[0]
    K = np.empty((3, 3))
    K[0, 0], K[0, 1], K[0, 2] = zero, -a[2], a[1]
    K[1, 0], K[1, 1], K[1, 2] = a[2], zero, -a[0]
    K[2, 0], K[2, 1], K[2, 2] = -a[1], a[0], zero
    return K


@njit(cache=True)
def propagate(nominal, P, imu_previous, imu, dt, g_W, q_f, q_g, q_bg, q_ba, gm):
    """(nominal, P) over ``dt`` with the trapezoid of two IMU samples (``q_f``, ``q_g``: the
    per-sample noise variances per axis; ``q_bg``, ``q_ba``: the squared bias walks; ``gm``:
    module docstring), as ``NavigationFilter.propagate``."""
    nominal = nominal.copy()
    if dt <= 0.0:
        return nominal, P.copy()
    R = nominal[7:16].copy().reshape(3, 3)
    omega = 0.5 * (imu_previous[0:3] + imu[0:3]) - nominal[16:19]
    f = 0.5 * (imu_previous[3:6] + imu[3:6]) - nominal[19:22]
    half = 0.5 * dt * omega
    R_half = R @ so3_exp(half[0], half[1], half[2])
    a = R_half @ f + g_W
    p, v = nominal[1:4].copy(), nominal[4:7].copy()
    nominal[0] += dt
    nominal[1:4] = p + v * dt + 0.5 * a * dt * dt
    nominal[4:7] = v + a * dt
    full = dt * omega
    nominal[7:16] = (R @ so3_exp(full[0], full[1], full[2])).ravel()
    Phi = np.eye(N_ERROR)
    Phi[0:3, 3:6] = dt * np.eye(3)
    Phi[3:6, 6:9] = -dt * R_half @ _skew(f)
    Phi[3:6, 12:15] = -dt * R_half
    back = -dt * omega
    Phi[6:9, 6:9] = so3_exp(back[0], back[1], back[2])
    Phi[6:9, 9:12] = -dt * np.eye(3)
    q = np.zeros(N_ERROR)
    q[3:6] = q_f * dt * dt
    q[6:9] = q_g * dt * dt
    q[9:12] = q_bg * dt
    q[12:15] = q_ba * dt
    for block in range(2):  # c ← φ c, φ = exp(−Δt/τ), Q = σ² (1 − φ²): the stationary σ kept
        phi = math.exp(-dt / gm[2 * block])
        start = 15 + 3 * block
        for i in range(3):
            nominal[22 + 3 * block + i] *= phi
            Phi[start + i, start + i] = phi
            q[start + i] = gm[2 * block + 1] * (1.0 - phi * phi)
    P = Phi @ P @ Phi.T + np.diag(q)
    return nominal, 0.5 * (P + P.T)


@njit(cache=True)
def correct(nominal, P, H, residual, R_meas):
    """The Joseph-form update, the error injected, as ``NavigationFilter._correct``."""
    S = H @ P @ H.T + R_meas
    # numba's solve returns Fortran order, NumPy's C order: the layouts of K (and so the
    # BLAS routine behind K r) as NumPy's.
    K = np.ascontiguousarray(np.linalg.solve(S, H @ P)).T
    dx = K @ residual
    I_KH = np.eye(N_ERROR) - K @ H
    P = I_KH @ P @ I_KH.T + K @ R_meas @ K.T
    nominal = nominal.copy()
    nominal[1:7] += dx[0:6]
    R = nominal[7:16].copy().reshape(3, 3)
    nominal[7:16] = (R @ so3_exp(dx[6], dx[7], dx[8])).ravel()
    nominal[16:28] += dx[9:21]
    return nominal, 0.5 * (P + P.T)


@njit(cache=True)
def attitude_prepare(nominal, rpy):
    """(M = Rᵀ R(rpy − c_a), the clipped cosine of its angle): what ``so3_log`` needs before
    its arccos (which the caller takes with NumPy)."""
    R = nominal[7:16].copy().reshape(3, 3)
    M = R.T @ rotation_rpy(rpy[0] - nominal[22], rpy[1] - nominal[23], rpy[2] - nominal[24])
    cos_angle = 0.5 * (np.trace(M) - 1.0)
    return M, min(1.0, max(-1.0, cos_angle))


@njit(cache=True)
def _so3_log(M, angle):
    """``frames.so3_log`` of M given its angle."""
    vee = 0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    if angle < 1e-6:
        return vee
    if np.pi - angle < 1e-6:  # near π: the axis from the symmetric part
        axis = np.sqrt(np.maximum(np.diag(M) + 1.0, 0.0) / 2.0)
        for i in range(3):
            if np.sign(vee[i]) != 0:
                axis[i] *= np.sign(vee[i])
        return angle * axis / math.sqrt(np.dot(axis, axis))
    return angle / np.sin(angle) * vee


@njit(cache=True)
def attitude_finish(nominal, P, M, angle, rpy, sigma2, extra):
    """The AHRS attitude update from ``attitude_prepare``'s M and the angle, as
    ``NavigationFilter.attitude_update``: residual Log(M) = δθ + E δc_a + E n (E maps
    roll-pitch-yaw errors to body angles, at rpy − c_a), R = σ² E Eᵀ + diag(extra)
    (``extra``: the body-frame variances beyond the AHRS's, 3)."""
    residual = _so3_log(M, angle)
    roll, pitch = rpy[0] - nominal[22], rpy[1] - nominal[23]
    sr, cr = np.sin(roll), np.cos(roll)
    sp, cp = np.sin(pitch), np.cos(pitch)
    E = np.empty((3, 3))
    E[0, 0], E[0, 1], E[0, 2] = 1.0, 0.0, -sp
    E[1, 0], E[1, 1], E[1, 2] = 0.0, cr, sr * cp
    E[2, 0], E[2, 1], E[2, 2] = 0.0, -sr, cr * cp
    H = np.zeros((3, N_ERROR))
    H[:, 6:9] = np.eye(3)
    H[:, 15:18] = E
    R_meas = sigma2 * E @ E.T
    for i in range(3):
        R_meas[i, i] += extra[i]
    return correct(nominal, P, H, residual, R_meas)


@njit(cache=True)
def gps_model(nominal, position, velocity):
    """The GPS measurement model z_p = p + c_p + n_p, z_v = v + n_v: (H, the 6 × 21
    error-state Jacobian; the residual of position and velocity against the nominal state)."""
    H = np.zeros((6, N_ERROR))
    H[0:3, 0:3] = np.eye(3)
    H[0:3, 18:21] = np.eye(3)
    H[3:6, 3:6] = np.eye(3)
    residual = np.empty(6)
    residual[0:3] = position - nominal[1:4] - nominal[25:28]
    residual[3:6] = velocity - nominal[4:7]
    return H, residual


@njit(cache=True)
def gps_nis(nominal, P, position, velocity, R_gps):
    """rᵀ (H P Hᵀ + R)⁻¹ r of a fix."""
    H, residual = gps_model(nominal, position, velocity)
    return np.dot(residual, np.linalg.solve(H @ P @ H.T + R_gps, residual))


@njit(cache=True)
def gps_update(nominal, P, position, velocity, R_gps):
    """One GPS fix through the Kalman correction: (nominal, P) after it."""
    H, residual = gps_model(nominal, position, velocity)
    return correct(nominal, P, H, residual, R_gps)


@njit(cache=True)
def predict(entry, t, g_W, out):
    """The fuselage state [rpy, p, R ω, v] of the newest entry predicted to ``t``, into
    ``out`` (12), as ``NavigationFilter._calc_state``."""
    omega = entry[_IMU_START : _IMU_START + 3] - entry[16:19]
    f = entry[_IMU_START + 3 : _IMU_START + 6] - entry[19:22]
    R = entry[7:16].copy().reshape(3, 3)
    dt = max(0.0, t - entry[0])
    a = R @ f + g_W
    step = dt * omega
    R_now = R @ so3_exp(step[0], step[1], step[2])
    out[0] = math.atan2(R_now[2, 1], R_now[2, 2])
    out[1] = math.asin(min(1.0, max(-1.0, -R_now[2, 0])))
    out[2] = math.atan2(R_now[1, 0], R_now[0, 0])
    out[3:6] = entry[1:4] + entry[4:7] * dt + 0.5 * a * dt * dt
    out[6:9] = R_now @ omega
    out[9:12] = entry[4:7] + a * dt


@njit(cache=True)
def step_prepare(entry, imu, dt, g_W, q_f, q_g, q_bg, q_ba, gm):
    """The newest entry propagated with the new IMU sample over ``dt``, and
    ``attitude_prepare`` of it: (nominal, P, M, cos_angle)."""
    P = entry[_P_START:_IMU_START].copy().reshape(N_ERROR, N_ERROR)
    nominal, P = propagate(
        entry[0:N_NOMINAL].copy(), P, entry[_IMU_START:].copy(), imu, dt, g_W, q_f, q_g, q_bg, q_ba, gm
    )
    M, cos_angle = attitude_prepare(nominal, imu[6:9].copy())
    return nominal, P, M, cos_angle


@njit(cache=True)
def step_finish(nominal, P, M, angle, imu, sigma2, extra, out):
    """``attitude_finish`` with the IMU sample's rpy, the entry [nominal, P, imu] into ``out``."""
    nominal, P = attitude_finish(nominal, P, M, angle, imu[6:9].copy(), sigma2, extra)
    pack(nominal, P, imu, out)


@njit(cache=True)
def pack(nominal, P, imu, out):
    """An entry [nominal, P, imu] into ``out``."""
    out[0:N_NOMINAL] = nominal
    out[_P_START:_IMU_START] = P.ravel()
    out[_IMU_START:] = imu


@njit(cache=True)
def tracker_carry(x, P, carried_0, carried_1, R_WH, previous_R, v_W, dt, q_target, q_velocity):
    """The target tracker's points carried from the previous pose of H to the current one
    (``carried_i``: point i is in the filter; ``q_*``: the squared walks), as
    ``TargetTracker._carry``."""
    n = x.size
    F = np.eye(n)
    q = np.zeros(n)
    R_rel = R_WH.T @ previous_R
    x = x.copy()
    for i in range(2):
        if (carried_0 if i == 0 else carried_1) > 0.5:
            x[3 * i : 3 * i + 3] = R_rel @ x[3 * i : 3 * i + 3].copy() - R_WH.T @ (v_W - x[n - 3 :]) * dt
            F[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = R_rel
            F[3 * i : 3 * i + 3, n - 3 :] = R_WH.T * dt
            q[3 * i : 3 * i + 3] = q_target * dt
    q[n - 3 :] = q_velocity * dt
    P = F @ P @ F.T + np.diag(q)
    return x, 0.5 * (P + P.T)


def notch_coefficients(frequency_rad_s, rate_hz, quality):
    """[b0, b1, b2, a1, a2] of a second-order notch at ``frequency_rad_s`` for samples at
    ``rate_hz`` (the bilinear transform, pre-warped: the notch is exact at that frequency;
    Q = ``quality``, the centre frequency over the −3 dB width; unity gain at DC)."""
    w0 = frequency_rad_s / rate_hz
    alpha = math.sin(w0) / (2.0 * quality)
    a0 = 1.0 + alpha
    c = -2.0 * math.cos(w0)
    return np.array([1.0 / a0, c / a0, 1.0 / a0, c / a0, (1.0 - alpha) / a0])


@njit(cache=True)
def notch_apply(coefficients, state, x, first):
    """``x`` (the 6 rates and specific forces of an IMU sample) through the cascade of
    notches (rows of ``coefficients``: [b0, b1, b2, a1, a2]), in place, direct form II
    transposed; ``state`` [notch, channel, 2] flat, written in place. ``first``: the
    state starts at the steady state of a constant input x (no start-up transient)."""
    n = x.size
    for k in range(coefficients.shape[0]):
        b0, b1, b2, a1, a2 = (
            coefficients[k, 0],
            coefficients[k, 1],
            coefficients[k, 2],
            coefficients[k, 3],
            coefficients[k, 4],
        )
        for i in range(n):
            j = 2 * (k * n + i)
            u = x[i]
            if first:
                state[j + 1] = (b2 - a2) * u
                state[j] = (b1 - a1) * u + state[j + 1]
            y = b0 * u + state[j]
            state[j] = b1 * u - a1 * y + state[j + 1]
            state[j + 1] = b2 * u - a2 * y
            x[i] = y


def warm_up() -> None:
    """Compiles (or loads from numba's cache) the kernels for the filter's argument types."""
    entry = np.zeros(ENTRY_SIZE)
    entry[7:16] = np.eye(3).ravel()
    nominal, P, imu, g = entry[:N_NOMINAL].copy(), np.eye(N_ERROR), np.zeros(N_IMU), np.array([0.0, 0.0, -9.81])
    q3, gm = np.ones(3), np.array([30.0, 1e-5, 900.0, 1e-4])
    nominal, P = propagate(nominal, P, imu, imu, 0.005, g, q3, q3, 1.0, 1.0, gm)
    M, cos_angle = attitude_prepare(nominal, imu[6:9])
    nominal, P = attitude_finish(nominal, P, M, float(np.arccos(cos_angle)), imu[6:9], 1.0, q3)
    R_gps = np.eye(6)
    gps_nis(nominal, P, nominal[1:4], nominal[4:7], R_gps)
    gps_update(nominal, P, nominal[1:4], nominal[4:7], R_gps)
    pack(nominal, P, imu, entry)
    nominal, P, M, cos_angle = step_prepare(entry, imu, 0.005, g, q3, q3, 1.0, 1.0, gm)
    step_finish(nominal, P, M, float(np.arccos(cos_angle)), imu, 1.0, q3, entry)
    step_prepare(entry, imu, np.float64(0.005), g, q3, q3, 1.0, 1.0, gm)
    predict(entry, 0.01, g, np.zeros(12))
    x9, R = np.zeros(9), np.eye(3)
    tracker_carry(x9, np.eye(9), 1.0, 1.0, R, R, x9[0:3].copy(), 0.005, 1.0, 1.0)
    coefficients = np.stack([notch_coefficients(100.0, 200.0, 2.0), notch_coefficients(200.0, 200.0, 2.0)])
    notch_apply(coefficients, np.zeros(24), np.zeros(6), True)
    entry.flags.writeable = False  # the context's state, as the output reads it
    predict(entry, 0.01, g, np.zeros(12))
