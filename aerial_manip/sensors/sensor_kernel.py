"""The realistic sensors' plain sample (no fault active) as compiled kernels on plain arrays.

``sample_plain`` does what ``_SampledSensor`` does in Python for a sample with no fault:
the optional first-order low-pass of the sample, the ring buffer's write, the delayed
sample's read, and the outputs ``(delayed + bias) + std · noise`` written into the state's
output vectors, in the order and with the operations of the Python path (elementwise
IEEE arithmetic: the same bits). ``imu_sample`` is the IMU's true sample, as
``ImuSensor._measure`` (the same BLAS calls for the two products with R_WHᵀ).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def sample_plain(internal, rows_start, depth, delay, sample, t, alpha, bias, has_bias, std, noise_a, noise_b,
                 outputs):
    """One sample and its output, no fault active. ``internal``: the sensor's internal
    state [count, newest row, memory (len(sample) when ``alpha >= 0``, the low-pass),
    rows]; ``noise_a`` then ``noise_b`` give the noise of the sample's entries in order;
    ``outputs``: the output vectors, then ``sample_time`` (1), written in place."""
    size = sample.size
    if alpha >= 0.0:  # y ← y + α (u − y), the low-pass's output buffered
        memory = internal[2:2 + size]
        y = memory + alpha * (sample - memory)
        memory[:] = y
        sample = y
    internal[0] = internal[0] + 1.0
    newest = (int(internal[1]) - 1) % depth
    internal[1] = newest
    width = size + 1
    start = rows_start + newest * width
    internal[start:start + size] = sample
    internal[start + size] = t
    start = rows_start + (newest + delay) % depth * width
    j = 0
    n_a = noise_a.size
    for o in range(len(outputs) - 1):
        out = outputs[o]
        for i in range(out.size):
            noise = noise_a[j] if j < n_a else noise_b[j - n_a]
            value = internal[start + j] + bias[j] if has_bias[j] else internal[start + j]
            out[i] = value + std[j] * noise
            j += 1
    outputs[len(outputs) - 1][0] = internal[start + size]


@njit(cache=True)
def imu_sample(x, acceleration, g_W):
    """[rpy, u = R_WHᵀ w_WH_W, R_WHᵀ (a_WHo_W − g_W)] of a fuselage state and acceleration."""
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
    return out


def warm_up() -> None:
    """Compiles (or loads from numba's cache) the kernels for the sensors' argument types."""
    internal, flags = np.zeros(2 + 3 + 2 * 4), np.zeros(3, dtype=np.bool_)
    a, b = np.zeros(3), np.zeros(3)
    for outputs in ((np.zeros(3), np.zeros(1)), (np.zeros(3), np.zeros(0), np.zeros(1)),
                    (np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1))):
        sample_plain(internal, 5, 2, 1, a, 0.0, 0.5, b, flags, b, a, b, outputs)
    imu_sample(np.zeros(12), np.zeros(6), a)
