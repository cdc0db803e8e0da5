"""Small statistics of sampled studies: binomial intervals and distributions."""

from __future__ import annotations

import math

import numpy as np

# The standard normal's 97.5 % quantile (two-sided 95 %).
Z_95 = 1.959963984540054


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float | None, float | None]:
    """The Wilson score interval of a binomial proportion (95 % by default): good at small
    ``trials`` and at proportions of 0 or 1, where the normal approximation fails.
    (None, None) for no trials."""
    if trials == 0:
        return None, None
    p = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1.0 - p) / trials + z * z / (4 * trials * trials)) / denominator
    # At 0 or all successes the bound is exactly 0 or 1 (centre ∓ half cancel); rounding
    # left 1 − 1e-16, below the proportion itself (a negative error bar in plot_campaign).
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high


def distribution(values) -> dict:
    """{count, min, p5, median, mean, p95, max} of ``values`` (None entries when empty)."""
    values = np.asarray([v for v in values if v is not None], float)
    if values.size == 0:
        return dict(count=0, min=None, p5=None, median=None, mean=None, p95=None, max=None)
    p5, median, p95 = np.percentile(values, [5, 50, 95])
    return dict(
        count=int(values.size),
        min=float(values.min()),
        p5=float(p5),
        median=float(median),
        mean=float(values.mean()),
        p95=float(p95),
        max=float(values.max()),
    )


def phase_mask(time_s, phases, names) -> np.ndarray:
    """Samples of ``time_s`` inside any phase of ``names`` (phases: (name, start, end))."""
    mask = np.zeros(len(time_s), dtype=bool)
    for name, start, end in phases:
        if name in names:
            mask |= (time_s >= start) & (time_s <= end)
    return mask


def rms(values, mask=None) -> float | None:
    """Root mean square of ``values`` (where ``mask``), in their unit; None when empty."""
    values = np.asarray(values, float)
    if mask is not None:
        values = values[mask]
    return float(np.sqrt(np.mean(values**2))) if values.size else None
