"""The navigation filter's consistency over a Monte-Carlo ensemble (Bar-Shalom, Li and
Kirubarajan, *Estimation with Applications to Tracking and Navigation*, 2001, sec. 5.4.2).

Each of ``runs`` runs flies the same disturbed hover (``loops.hover.navigation``) with
its own sensor seed, so the runs differ in the noise alone. At every log time t_k the
normalised estimation error squared of run i, ε_i(k) = e_i(k)ᵀ P_i(k)⁻¹ e_i(k), with e
the true minus the estimated (δp, δv, δθ) (δθ = Log(R̂ᵀ R), in H) and P the filter's
covariance of it, is averaged over the runs: ε̄(k) = (1/N) Σ_i ε_i(k). For a consistent
filter N ε̄(k) is χ² with N n degrees of freedom (n the dimension), so ε̄(k) lies in the
two-sided interval [χ²_{Nn}(α/2), χ²_{Nn}(1 − α/2)] / N with probability 1 − α at every
k: the fraction of times inside it should be near 1 − α; far fewer inside, or ε̄ above
the interval, is an optimistic filter, below it a pessimistic one. The times of one run
are correlated, so no interval is claimed for the average over time (it is reported as
a summary only). Each block (position, velocity, attitude; n = 3) is tested alike,
besides the whole (n = 9). The errors themselves are measured against ground truth
(RMS over runs and times).

The sensors' slow errors (the AHRS's τ = 30 s, the GPS's 15 min) share their realisation
across the times of one run: a 15 s run is nearly one draw of them, so ε̄(k) moves as a
whole and the fraction of times inside the interval is that of a few independent draws.
Judge by where the curve lies (the verdict: its time average against the interval).

Measured (2026-12-22, 2 cores at load ~12; ``aerial-manip analyze nees --runs 20
--duration 15 --workers 2``, 141 times from 1 to 15 s): ε̄ position 3.56 (interval
[2.02, 4.17], 100 % of times inside), velocity 2.65 (89 %, the rest below), attitude 3.91
(82 %, the rest above: ~1.6 σ of one draw of ε̄ above n = 3, the mildest optimism), all
10.21 ([7.24, 10.95], 89 %); true RMS errors 3.5 cm, 1.1 cm/s, 6.3 mrad (3-D). The white
tuning (``--white-tuning``) is off the scale on the attitude (the test: > 10× the bound).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import chi2

from aerial_manip.core.config import check_positive, fail
from aerial_manip.core.frames import rotations_WH, so3_log
from aerial_manip.core.parallel import map_ordered
from aerial_manip.loops.hover.navigation import NavigationHoverSetup, fly_navigation_hover

# The error blocks tested, each a slice of e = [δp, δv, δθ] (and the whole).
NEES_BLOCKS = {"position": slice(0, 3), "velocity": slice(3, 6), "attitude": slice(6, 9), "all": slice(0, 9)}


@dataclass
class NeesStudyConfig:
    """A Monte-Carlo consistency test of the navigation filter."""

    # Runs, each with its own sensor seed: >= 2 (an average needs two). Bar-Shalom's
    # examples use 50; 20 already narrows the 95 % interval of a 9-dimensional ε̄ to
    # [7.4, 10.8] (one run: [2.7, 19.0]).
    runs: int = 24
    # Simulated time of each run, s (> 0), and the first time tested, s (>= 0): the
    # filter starts from its prior (initial_*_std), which the first second forgets.
    duration_s: float = 30.0
    start_s: float = 1.0
    # Seed of the ensemble: run i has the sensor seed seed · 100003 + i (>= 0).
    seed: int = 0
    # Probability 1 − α of the two-sided interval, in (0, 1).
    confidence: float = 0.95

    def validate(self, path: str = "nees") -> NeesStudyConfig:
        """Raises ConfigError naming the first bad field (under ``path``); returns self."""
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 2:
            fail(f"{path}.runs", f"must be an integer >= 2, got {self.runs!r}")
        check_positive(f"{path}.duration_s", self.duration_s)
        check_positive(f"{path}.start_s", self.start_s, allow_zero=True)
        if self.start_s >= self.duration_s:
            fail(f"{path}.start_s", f"must be below duration_s = {self.duration_s}, got {self.start_s}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            fail(f"{path}.seed", f"must be an integer >= 0, got {self.seed!r}")
        if not (isinstance(self.confidence, float) and 0.0 < self.confidence < 1.0):
            fail(f"{path}.confidence", f"must be a probability in (0, 1), got {self.confidence!r}")
        return self

    def run_seed(self, i: int) -> int:
        """The sensor seed of run ``i``."""
        return self.seed * 100_003 + i


def chi2_interval(runs: int, dimension: int, confidence: float) -> tuple[float, float]:
    """The two-sided ``confidence`` interval of the average of ``runs`` independent χ²(n)
    values (n = ``dimension``): [χ²_{N n}(α/2), χ²_{N n}(1 − α/2)] / N."""
    alpha = 1.0 - confidence
    dof = runs * dimension
    return float(chi2.ppf(alpha / 2.0, dof) / runs), float(chi2.ppf(1.0 - alpha / 2.0, dof) / runs)


def estimation_errors(truth: np.ndarray, estimate: np.ndarray) -> np.ndarray:
    """(N, 9): true minus estimated position (m, W), velocity (m/s, W) and the attitude
    error δθ = Log(R̂ᵀ R) (rad, in H) of fuselage states (N, 12)."""
    theta = np.array(
        [so3_log(Re.T @ Rt) for Re, Rt in zip(rotations_WH(estimate[:, 0:3]), rotations_WH(truth[:, 0:3]))]
    ).reshape(-1, 3)
    return np.concatenate([truth[:, 3:6] - estimate[:, 3:6], truth[:, 9:12] - estimate[:, 9:12], theta], axis=1)


def nees_by_block(errors: np.ndarray, covariance: np.ndarray) -> dict[str, np.ndarray]:
    """ε(k) = e(k)ᵀ P(k)⁻¹ e(k) of each block of NEES_BLOCKS (errors (N, 9); covariance
    (N, ≥ 9, ≥ 9), whose leading 9 × 9 is (δp, δv, δθ))."""
    out = {}
    for name, block in NEES_BLOCKS.items():
        e, P = errors[:, block], covariance[:, block, block]
        out[name] = np.einsum("ki,ki->k", e, np.linalg.solve(P, e[:, :, None])[:, :, 0])
    return out


@dataclass
class _RunResult:
    time: np.ndarray
    nees: dict
    errors: np.ndarray


def _fly(item) -> _RunResult:
    """One run of the ensemble (module level: a process pool's function)."""
    setup, seed, start_s = item
    run = fly_navigation_hover(setup, seed)
    tested = run.time >= start_s - 1e-9
    errors = estimation_errors(run.truth[tested], run.estimate[tested])
    return _RunResult(time=run.time[tested], nees=nees_by_block(errors, run.covariance[tested]), errors=errors)


@dataclass
class NeesStudy:
    """The ensemble's average NEES per time and block, with the χ² interval."""

    config: NeesStudyConfig
    time: np.ndarray  # (K,) s
    average_nees: dict  # block -> (K,) ε̄(k)
    intervals: dict  # block -> (low, high)
    dimensions: dict  # block -> n
    errors_rms: dict = field(default_factory=dict)  # ground truth, over runs and times

    def fraction_inside(self, block: str) -> float:
        """The fraction of the times at which ε̄ of ``block`` lies inside its interval."""
        low, high = self.intervals[block]
        values = self.average_nees[block]
        return float(np.mean((values >= low) & (values <= high)))

    def summary(self) -> dict:
        """Plain data (summary.json): per block, n, the interval, the fraction of times inside
        (and above, below) it, the time average and the range of ε̄; the RMS errors."""
        blocks = {}
        for name, values in self.average_nees.items():
            low, high = self.intervals[name]
            blocks[name] = dict(
                dimension=self.dimensions[name],
                interval=[low, high],
                fraction_inside=self.fraction_inside(name),
                fraction_above=float(np.mean(values > high)),
                fraction_below=float(np.mean(values < low)),
                time_average=float(values.mean()),
                min=float(values.min()),
                max=float(values.max()),
                verdict=verdict(float(values.mean()), low, high),
            )
        c = self.config
        return dict(
            runs=c.runs,
            duration_s=c.duration_s,
            start_s=c.start_s,
            seed=c.seed,
            confidence=c.confidence,
            times=len(self.time),
            blocks=blocks,
            errors_rms=self.errors_rms,
        )


def verdict(time_average: float, low: float, high: float) -> str:
    """ "consistent", "optimistic" (P too small: ε̄ above the interval) or "pessimistic"
    (below), from where the time average of ε̄ lies against the per-time interval (lenient:
    an average over times varies less than one time's ε̄)."""
    if time_average > high:
        return "optimistic"
    return "pessimistic" if time_average < low else "consistent"


def navigation_consistency(
    config: NeesStudyConfig | None = None, setup: NavigationHoverSetup | None = None, *, executor=None
) -> NeesStudy:
    """The average NEES of ``config.runs`` navigation hovers of ``setup`` (its
    ``duration_s`` replaced by the config's) on ``executor`` (None: serially)."""
    config = copy.deepcopy(config) if config is not None else NeesStudyConfig()
    config.validate()
    setup = copy.deepcopy(setup) if setup is not None else NavigationHoverSetup()
    setup.duration_s = config.duration_s
    items = [(setup, config.run_seed(i), config.start_s) for i in range(config.runs)]
    results = map_ordered(_fly, items, executor)
    length = min(len(r.time) for r in results)
    time = results[0].time[:length]
    average = {name: np.mean([r.nees[name][:length] for r in results], axis=0) for name in NEES_BLOCKS}
    dimensions = {name: block.stop - block.start for name, block in NEES_BLOCKS.items()}
    intervals = {name: chi2_interval(config.runs, n, config.confidence) for name, n in dimensions.items()}
    errors = np.concatenate([r.errors[:length] for r in results])
    rms = {
        name: float(math.sqrt(np.mean(np.sum(errors[:, block] ** 2, axis=1))))
        for name, block in (("position_m", slice(0, 3)), ("velocity_m_s", slice(3, 6)), ("attitude_rad", slice(6, 9)))
    }
    return NeesStudy(
        config=config, time=time, average_nees=average, intervals=intervals, dimensions=dimensions, errors_rms=rms
    )
