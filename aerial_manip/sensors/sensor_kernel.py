"""The realistic sensors' plain sample (no fault active) as compiled kernels on plain arrays.

``sample_plain`` does what ``_SampledSensor`` does in Python for a sample with no fault:
the optional first-order low-pass of the sample, the ring buffer's write, the delayed
sample's read, the Gauss–Markov errors' step, and the outputs
``((delayed + bias) + std · noise) + correlated`` written into the state's output vectors,
in the order and with the operations of the Python path (elementwise IEEE arithmetic: the
same bits). ``imu_sample`` is the IMU's true sample, as ``ImuSensor._measure`` (the same
BLAS calls for the two products with R_WHᵀ), with the rotor's vibration
(``rotor_vibration``, which both paths call) added to the rates and the specific force.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def gauss_markov_step(internal, gm_start, gm_phi, gm_drive, gm_noise):
    """c ← φ c + q m: the first-order Gauss–Markov errors kept at ``internal[gm_start:]``
    (``q = σ √(1 − φ²)`` keeps the stationary σ; ``gm_noise``: the standard normals m)."""
    for i in range(gm_phi.size):
        internal[gm_start + i] = gm_phi[i] * internal[gm_start + i] + gm_drive[i] * gm_noise[i]


@njit(cache=True)
def sample_plain(
    internal,
    rows_start,
    depth,
    delay,
    sample,
    t,
    alpha,
    bias,
    has_bias,
    std,
    noise_a,
    noise_b,
    gm_start,
    gm_phi,
    gm_drive,
    gm_noise,
    outputs,
):
    """One sample and its output, no fault active. ``internal``: the sensor's internal
    state [count, newest row, memory (len(sample) when ``alpha >= 0``, the low-pass),
    Gauss–Markov errors (``gm_phi.size``, at ``gm_start``), rows]; ``noise_a`` then
    ``noise_b`` give the noise of the sample's entries in order; the Gauss–Markov errors
    add to the first ``gm_phi.size`` entries; ``outputs``: the output vectors, then
    ``sample_time`` (1), written in place."""
    size = sample.size
    if alpha >= 0.0:  # y ← y + α (u − y), the low-pass's output buffered
        memory = internal[2 : 2 + size]
        y = memory + alpha * (sample - memory)
        memory[:] = y
        sample = y
    internal[0] = internal[0] + 1.0
    gauss_markov_step(internal, gm_start, gm_phi, gm_drive, gm_noise)
    n_gm = gm_phi.size
    newest = (int(internal[1]) - 1) % depth
    internal[1] = newest
    width = size + 1
    start = rows_start + newest * width
    internal[start : start + size] = sample
    internal[start + size] = t
    start = rows_start + (newest + delay) % depth * width
    j = 0
    n_a = noise_a.size
    for o in range(len(outputs) - 1):
        out = outputs[o]
        for i in range(out.size):
            noise = noise_a[j] if j < n_a else noise_b[j - n_a]
            value = internal[start + j] + bias[j] if has_bias[j] else internal[start + j]
            value = value + std[j] * noise
            out[i] = value + internal[gm_start + j] if j < n_gm else value
            j += 1
    outputs[len(outputs) - 1][0] = internal[start + size]


@njit(cache=True)
def rotor_vibration(t, omega, amplitude, phase, out):
    """``out[i] = Σ_h A[h, i] sin((h + 1) Ω t + φ[h, i])``: the rotor harmonics 1/rev,
    2/rev, … (rows of ``amplitude`` and ``phase``) at time ``t`` (s), Ω in rad/s."""
    for i in range(out.size):
        value = 0.0
        for h in range(amplitude.shape[0]):
            value += amplitude[h, i] * math.sin((h + 1) * omega * t + phase[h, i])
        out[i] = value


@njit(cache=True)
def imu_sample(x, acceleration, g_W, vibration):
    """[rpy, u = R_WHᵀ w_WH_W, R_WHᵀ (a_WHo_W − g_W)] of a fuselage state and acceleration,
    ``vibration`` (6: rates, specific force) added to the last six."""
    sr, cr, sp, cp = math.sin(x[0]), math.cos(x[0]), math.sin(x[1]), math.cos(x[1])
    sy, cy = math.sin(x[2]), math.cos(x[2])
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    R[1, 0], R[1, 1], R[1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    R[2, 0], R[2, 1], R[2, 2] = -sp, cp * sr, cp * cr
    out = np.empty(9)
    out[0:3] = x[0:3]
    out[3:6] = R.T @ x[6:9].copy()
    out[6:9] = R.T @ (acceleration[3:6] - g_W)
    for i in range(6):
        out[3 + i] = out[3 + i] + vibration[i]
    return out


def warm_up() -> None:
    """Compiles (or loads from numba's cache) the kernels for the sensors' argument types."""
    internal, flags = np.zeros(2 + 3 + 3 + 2 * 4), np.zeros(3, dtype=np.bool_)
    a, b, none = np.zeros(3), np.zeros(3), np.zeros(0)
    for outputs in (
        (np.zeros(3), np.zeros(1)),
        (np.zeros(3), np.zeros(0), np.zeros(1)),
        (np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1)),
    ):
        for gm in (none, a):
            sample_plain(internal, 8, 2, 1, a, 0.0, 0.5, b, flags, b, a, b, 5, gm, gm, gm, outputs)
    vibration = np.zeros(6)
    rotor_vibration(0.0, 1.0, np.zeros((2, 6)), np.zeros((2, 6)), vibration)
    imu_sample(np.zeros(12), np.zeros(6), a, vibration)
