"""The condition (10) study: is the energy flow H bounded, and where?

Kondak et al. 2014, sec. II, argue that the helicopter and an independently
controlled arm exchange the energy ``H = integral of F_int v_x dt`` (eq. 7,
``F_int = f1 + f2``) and that H stays bounded if the outer gain obeys
eq. (10), ``k_v < g / (v_max sqrt 2)``. This module sweeps k_v (as
multiples of that bound, or in 1/s) for several ``v_max``, simulates the
closed loop of ``aerial_manip.physics.planar`` from hover with ``v_x(0) = v_max``
and measures H, and linearises the same loop at hover; all of it for each
of ``EnergyStudyConfig.models``, the paper's equations (``u_dot = 0``) and
the exact ones (planar.PLANAR_DYNAMICS), with F_int defined alike
(``M v_x_dot + F sin(theta)``), so that H compares one to one.

Definitions (one place; the summary, the figures and the tests use them)
-------------------------------------------------------------------------
* ``max_abs_H_first_half``, ``max_abs_H_second_half``: max |H| (J) over the
  logged samples with ``t < T/2`` and ``t >= T/2``, T = ``duration``.
* ``growth_ratio`` = second / first (0 if H is identically zero: a run of
  the exact equations with the link held down has ``F_int = 0``, so
  ``H = 0``, and is *bounded* whatever its stability; read ``max_real_part``
  and ``residual_speed`` for that).
* ``drift_H`` (J): mean H over ``t >= 3T/4`` minus mean H over
  ``T/2 <= t < 3T/4``. A settled H has ~0; on a limit cycle on which the
  force does net work per period H drifts, and a growth ratio < 1 over a
  short window can hide that (the initial transient's peak is large).
* ``bounded``: the run did not diverge, |H| did not grow,
  ``max_abs_H_second_half <= bounded_ratio * max_abs_H_first_half``
  (1.05 by default), and H does not drift,
  ``|drift_H| <= drift_fraction * max_abs_H_first_half`` (0.1 by
  default). Like any finite-window test it cannot tell a very slow growth
  from a bound; read it with ``max_real_part``.
* ``diverged``: the run was stopped before T because the state became
  non-finite, the fuselage tilt |theta| reached ``max_tilt`` (pi/2 by
  default: the lift no longer carries the weight), the desired attitude
  |theta_d| reached pi/2 (``g + a_y <= 0``, outside the validity of the
  eqs. (4)-(5) controller, whose attitude error is not wrapped) or the
  integrator used more than ``max_steps_per_second * T`` steps (a stall;
  without this guard a run at k_v = 69 1/s from 1 m/s does not finish).
  The guard is a Simulator monitor that only reads the state, so a run
  that does not trip it is bitwise the run of ``simulate_energy_flow``
  (tests/test_energy_study.py checks this).
* ``residual_speed``: max |v_x| (m/s) over the last quarter of the run; a
  run that settles has ~0, a limit cycle does not.
* ``max_real_part``: the largest real part (1/s) of the eigenvalues of the
  planar diagram's ``Linearize`` at hover, after removing the *decoupled
  integrators*: states whose column of A is identically zero (nothing
  depends on them; with k_p = 0 these are x and H). Each such column
  contributes an exact eigenvalue 0 that says nothing about stability
  (``det(sI - A) = s det(sI - A_reduced)``). ``linearly_stable`` is
  ``max_real_part < 0``. The linearisation knows no v_max.
* ``stability_limit_k_v``: per model, the k_v (1/s) at which
  ``max_real_part`` crosses 0, by bisection in ``stability_bracket``
  (assumes one crossing there; inf if the loop is stable at the bracket's
  top).
* ``relative_drift``: ``|drift_H| / max_abs_H_first_half``; nan if H is
  identically zero over the first half (then the ratio says nothing).

What the study finds with the defaults is computed and discussed in
``notebooks/01_energy_flow.ipynb``; ``aerial-manip analyze energy`` prints its tables.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.systems.primitives import Linearize

from aerial_manip.core.config import (
    ConfigError,
    check_at_least,
    check_in,
    check_instance,
    check_positive,
    check_range,
    check_sequence,
    fail,
    is_finite_number,
)
from aerial_manip.core.modes import continuous_state_names
from aerial_manip.core.parallel import map_ordered
from aerial_manip.physics.planar import (
    ENERGY_FLOW_MAX_STEP,
    PLANAR_DYNAMICS,
    PLANAR_STATE_NAMES,
    PlanarControllerParams,
    PlanarParams,
    kv_bound,
    make_planar_diagram,
    simulate_energy_flow,
    state_index,
)

__all__ = [
    "K_V_UNITS",
    "SUMMARY_RUN_KEYS",
    "EnergyStudyConfig",
    "closed_loop_stability",
    "energy_summary",
    "energy_study",
    "format_energy_table",
    "kv_stability_limit",
    "relative_drift",
]

# How EnergyStudyConfig.k_v is read: "bound" = multiples of the eq. (10)
# bound of each v_max; "1/s" = absolute gains, the same for every v_max.
K_V_UNITS = ("bound", "1/s")

# Per-run keys written to summary.json (the traces stay in memory).
SUMMARY_RUN_KEYS = (
    "model",
    "v_max",
    "kv_bound",
    "k_v",
    "k_v_over_bound",
    "final_H",
    "max_abs_H_first_half",
    "max_abs_H_second_half",
    "growth_ratio",
    "drift_H",
    "bounded",
    "diverged",
    "divergence",
    "final_time",
    "residual_speed",
    "max_abs_theta",
    "max_real_part",
    "linearly_stable",
    "decoupled_integrators",
)


def _positive_floats(path: str, values, *, length: int | None = None) -> tuple[float, ...]:
    """A sequence of finite numbers > 0 (``length`` of them, or at least one) as floats."""
    return tuple(
        float(v)
        for v in check_sequence(
            path, values, item=lambda v: is_finite_number(v) and v > 0, items="finite numbers > 0", length=length
        )
    )


@dataclass
class EnergyStudyConfig:
    """What energy_study sweeps and how it judges a run (see the module
    docstring for the definitions). Validated at construction and again by
    energy_study; errors name the field and the allowed range."""

    # Outer gains to sweep, in the unit of k_v_units: multiples of
    # kv_bound(g, v_max) ("bound") or 1/s ("1/s").
    k_v: tuple[float, ...] = (0.5, 0.9, 1.1, 2.0, 3.0, 5.0)
    # Unit of k_v, one of K_V_UNITS.
    k_v_units: str = "bound"
    # Speed bounds of eq. (10), m/s; each run starts at hover with
    # v_x(0) = v_max.
    v_max: tuple[float, ...] = (1.0, 2.0)
    # Simulated time per run, s; H is compared between its two halves.
    duration: float = 20.0
    # Sampling period of the logged state, F_int, power and H, s.
    log_period: float = 0.02
    # Target accuracy of Drake's error-controlled RK3, unitless (the
    # max step is planar.ENERGY_FLOW_MAX_STEP).
    accuracy: float = 1e-6
    # bounded needs max|H| (2nd half) <= bounded_ratio * max|H| (1st
    # half); unitless, >= 1.
    bounded_ratio: float = 1.05
    # ... and |drift_H| <= drift_fraction * max|H| (1st half); unitless,
    # >= 0.
    drift_fraction: float = 0.1
    # Fuselage tilt |theta| that stops a run as diverged, rad.
    max_tilt: float = math.pi / 2
    # Integrator steps per simulated second after which a run is stopped
    # as stalled (diverged), 1/s; at least 1 / ENERGY_FLOW_MAX_STEP.
    max_steps_per_second: float = 20000.0
    # Bracket (lo, hi) of the bisection for the linear stability limit on
    # k_v, 1/s.
    stability_bracket: tuple[float, float] = (0.01, 200.0)
    # Equations of motion to run, each of planar.PLANAR_DYNAMICS at most
    # once: the paper's (u_dot = 0) and the exact ones.
    models: tuple[str, ...] = PLANAR_DYNAMICS
    # Plant parameters (sec. II model); its dynamics is replaced by each of
    # models.
    plant: PlanarParams = field(default_factory=PlanarParams)
    # Controller gains; its k_v is replaced by each swept value.
    controller: PlanarControllerParams = field(default_factory=PlanarControllerParams)

    def __post_init__(self):
        self.validate()

    def validate(self) -> "EnergyStudyConfig":
        """Normalises the sequences to tuples of floats; raises ConfigError
        naming the first invalid field. Returns self."""
        owner = "EnergyStudyConfig"
        self.k_v = _positive_floats(f"{owner}.k_v", self.k_v)
        self.v_max = _positive_floats(f"{owner}.v_max", self.v_max)
        self.models = check_sequence(
            f"{owner}.models",
            self.models,
            item=lambda m: m in PLANAR_DYNAMICS,
            items=f"names from {PLANAR_DYNAMICS}",
            distinct=True,
        )
        check_in(f"{owner}.k_v_units", self.k_v_units, K_V_UNITS)
        check_positive(f"{owner}.duration", self.duration)
        check_range(
            f"{owner}.log_period", self.log_period, 0.0, self.duration / 4, low_open=True, why="s; at most duration / 4"
        )
        check_range(f"{owner}.accuracy", self.accuracy, 0.0, 1.0, low_open=True, high_open=True)
        check_at_least(f"{owner}.bounded_ratio", self.bounded_ratio, 1.0)
        check_positive(f"{owner}.drift_fraction", self.drift_fraction, allow_zero=True)
        check_range(f"{owner}.max_tilt", self.max_tilt, 0.0, math.pi, low_open=True, why="rad")
        check_at_least(
            f"{owner}.max_steps_per_second",
            self.max_steps_per_second,
            1.0 / ENERGY_FLOW_MAX_STEP,
            why="1/s: one step per planar.ENERGY_FLOW_MAX_STEP",
        )
        bracket = _positive_floats(f"{owner}.stability_bracket", self.stability_bracket, length=2)
        if not bracket[0] < bracket[1]:
            fail(f"{owner}.stability_bracket", f"must be two numbers 0 < lo < hi (1/s), got {bracket}")
        self.stability_bracket = bracket
        check_instance(f"{owner}.plant", self.plant, PlanarParams)
        check_instance(f"{owner}.controller", self.controller, PlanarControllerParams)
        self.plant.validate()
        self.controller.validate()
        return self

    def plant_for(self, model: str) -> PlanarParams:
        """``plant`` with the equations of motion ``model``."""
        return dataclasses.replace(self.plant, dynamics=model)

    def gains(self, v_max: float) -> tuple[float, ...]:
        """The swept k_v in 1/s for the speed bound ``v_max`` (m/s)."""
        if self.k_v_units == "1/s":
            return self.k_v
        bound = kv_bound(self.plant.g, v_max)
        return tuple(factor * bound for factor in self.k_v)


# --------------------------------------------------------------------------
# Linear stability at hover.
# --------------------------------------------------------------------------


def closed_loop_stability(params: PlanarParams, controller_params: PlanarControllerParams) -> tuple[float, list[str]]:
    """``(max_real_part, decoupled_integrators)`` of make_planar_diagram
    linearised at its default context (hover at the origin): the largest
    real part of the eigenvalues (1/s) after removing the states whose
    column of A is identically zero, and the names of those states."""
    diagram = make_planar_diagram(params, controller_params)
    context = diagram.CreateDefaultContext()
    A = Linearize(diagram, context).A()
    # The plant's own names (x, theta, ...), and H for the energy integrator.
    names = [
        "H" if name.startswith("planar.energy:") else name.split(":", 1)[1]
        for name in continuous_state_names(diagram, context)
    ]
    decoupled = np.all(A == 0.0, axis=0)
    keep = ~decoupled
    eigenvalues = np.linalg.eigvals(A[np.ix_(keep, keep)])
    return (float(np.max(eigenvalues.real)), [name for name, d in zip(names, decoupled) if d])


def kv_stability_limit(
    params: PlanarParams,
    controller_params: PlanarControllerParams,
    bracket: tuple[float, float] = (0.01, 200.0),
    *,
    rtol: float = 1e-6,
) -> float:
    """The k_v (1/s) at which closed_loop_stability's max real part crosses
    zero, by bisection on ``bracket`` (lo, hi) to relative width ``rtol``.
    Returns inf if the loop is stable at hi; raises ConfigError if it is
    unstable at lo. Assumes a single crossing in the bracket."""

    def stable(k_v):
        return closed_loop_stability(params, dataclasses.replace(controller_params, k_v=k_v))[0] < 0

    lo, hi = (float(b) for b in bracket)
    if not stable(lo):
        raise ConfigError(f"kv_stability_limit.bracket: the loop is unstable already at k_v = {lo} 1/s")
    if stable(hi):
        return math.inf
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return 0.5 * (lo + hi)


# --------------------------------------------------------------------------
# One run.
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class _Case:
    """One (v_max, k_v) run of the study; plain data, so it pickles."""

    plant: PlanarParams
    controller: PlanarControllerParams
    v_max: float
    duration: float
    log_period: float
    accuracy: float
    bounded_ratio: float
    drift_fraction: float
    max_tilt: float
    max_steps: int


def _max_abs(values: np.ndarray) -> float:
    return float(np.max(np.abs(values))) if values.size else math.nan


def _run_case(case: _Case) -> dict[str, Any]:
    """Simulates and linearises one case; module level, so executors can
    pickle it."""
    x0 = np.zeros(len(PLANAR_STATE_NAMES))
    x0[state_index("v_x")] = case.v_max
    run = simulate_energy_flow(
        case.plant,
        case.controller,
        x0,
        case.duration,
        accuracy=case.accuracy,
        log_period=case.log_period,
        max_tilt=case.max_tilt,
        max_steps=case.max_steps,
    )
    divergence = run.divergence
    t, H, T = run.time, run.energy, case.duration
    first = _max_abs(H[t < 0.5 * T])
    second = _max_abs(H[t >= 0.5 * T])
    if first > 0.0:
        growth = second / first
    else:
        growth = 0.0 if second == 0.0 else math.inf
    third_quarter = H[(t >= 0.5 * T) & (t < 0.75 * T)]
    last_quarter = H[t >= 0.75 * T]
    drift = (
        float(np.mean(last_quarter) - np.mean(third_quarter)) if third_quarter.size and last_quarter.size else math.nan
    )
    diverged = divergence is not None or not np.all(np.isfinite(H))
    bounded = bool(not diverged and second <= case.bounded_ratio * first and abs(drift) <= case.drift_fraction * first)
    tail = run.time >= 0.75 * case.duration
    max_real_part, decoupled = closed_loop_stability(case.plant, case.controller)
    return dict(
        model=case.plant.dynamics,
        v_max=case.v_max,
        kv_bound=run.k_v_bound,
        k_v=case.controller.k_v,
        k_v_over_bound=case.controller.k_v / run.k_v_bound,
        final_H=float(run.energy[-1]),
        max_abs_H_first_half=first,
        max_abs_H_second_half=second,
        growth_ratio=growth,
        drift_H=drift,
        bounded=bounded,
        diverged=bool(diverged),
        divergence=divergence,
        final_time=float(run.time[-1]),
        residual_speed=_max_abs(run.state("v_x")[tail]),
        max_abs_theta=_max_abs(run.state("theta")),
        max_real_part=max_real_part,
        linearly_stable=bool(max_real_part < 0.0),
        decoupled_integrators=decoupled,
        time=run.time,
        energy=run.energy,
    )


# --------------------------------------------------------------------------
# The study.
# --------------------------------------------------------------------------


def energy_study(config: EnergyStudyConfig | None = None, executor=None) -> dict[str, Any]:
    """Runs every (model, v_max, k_v) of ``config`` (default
    EnergyStudyConfig()) on ``executor`` (a concurrent.futures.Executor,
    None = serial; see analysis.parallel) and returns

    ``config`` (dict), ``models`` (list), ``v_max`` (list, m/s),
    ``kv_bound`` (list, 1/s, one per v_max: eq. 10),
    ``stability_limit_k_v`` ({model: 1/s}), ``bounded_criterion`` (str),
    ``runs`` (list of dicts ordered by model, then v_max, then k_v: the keys
    of SUMMARY_RUN_KEYS plus the traces ``time`` (s) and ``energy`` H (J)),
    ``wall_time_s``.
    """
    config = EnergyStudyConfig() if config is None else config
    config.validate()
    start = time.perf_counter()
    max_steps = int(math.ceil(config.max_steps_per_second * config.duration))
    cases = [
        _Case(
            plant=config.plant_for(model),
            controller=dataclasses.replace(config.controller, k_v=k_v),
            v_max=v_max,
            duration=config.duration,
            log_period=config.log_period,
            accuracy=config.accuracy,
            bounded_ratio=config.bounded_ratio,
            drift_fraction=config.drift_fraction,
            max_tilt=config.max_tilt,
            max_steps=max_steps,
        )
        for model in config.models
        for v_max in config.v_max
        for k_v in config.gains(v_max)
    ]
    runs = map_ordered(_run_case, cases, executor)
    limits = {
        model: kv_stability_limit(config.plant_for(model), config.controller, config.stability_bracket)
        for model in config.models
    }
    return dict(
        config=dataclasses.asdict(config),
        models=list(config.models),
        v_max=list(config.v_max),
        kv_bound=[kv_bound(config.plant.g, v) for v in config.v_max],
        stability_limit_k_v=limits,
        bounded_criterion=(
            f"not diverged, max|H| over t >= T/2 <= "
            f"{config.bounded_ratio:g} * max|H| over t < T/2, and "
            f"|mean H over t >= 3T/4 - mean H over T/2 <= t < 3T/4| <= "
            f"{config.drift_fraction:g} * max|H| over t < T/2 "
            f"(T = {config.duration:g} s)"
        ),
        runs=runs,
        wall_time_s=time.perf_counter() - start,
    )


def _json_value(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, (list, tuple)):
        return [_json_value(v) for v in value]
    if isinstance(value, dict):
        return {k: _json_value(v) for k, v in value.items()}
    return value


def energy_summary(result: dict[str, Any]) -> dict[str, Any]:
    """The JSON-ready summary of an energy_study result: everything but the
    traces; non-finite floats become None (nan) or "inf"/"-inf"."""
    summary = {key: value for key, value in result.items() if key != "runs"}
    summary["runs"] = [{key: run[key] for key in SUMMARY_RUN_KEYS} for run in result["runs"]]
    return _json_value(summary)


def relative_drift(run: dict[str, Any]) -> float:
    """``|drift_H| / max_abs_H_first_half`` of a run (unitless); nan if H
    is identically zero over the first half."""
    first = run["max_abs_H_first_half"]
    return abs(run["drift_H"]) / first if first > 0.0 else math.nan


def format_energy_table(result: dict[str, Any], model: str | None = None) -> str:
    """The runs of ``model`` (all if None) as a Markdown table, one row per
    run, the model in the first column."""
    if model is not None and model not in result["models"]:
        raise ConfigError(f"format_energy_table.model: must be one of {result['models']}, got {model!r}")
    lines = [
        "| model | v_max (m/s) | k_v (1/s) | k_v / bound "
        "| max\\|H\\| 1st half (J) "
        "| max\\|H\\| 2nd half (J) | H drift (J) | final H (J) | bounded "
        "| residual v_x "
        "(m/s) | max Re λ (1/s) |",
        "|:---|---:|---:|---:|---:|---:|---:|---:|:---:|---:|---:|",
    ]
    for run in result["runs"]:
        if model is not None and run["model"] != model:
            continue
        bounded = "yes" if run["bounded"] else ("diverged" if run["diverged"] else "no")
        lines.append(
            f"| {run['model']} | {run['v_max']:g} | {run['k_v']:.3g} "
            f"| {run['k_v_over_bound']:.3g} "
            f"| {run['max_abs_H_first_half']:.3g} "
            f"| {run['max_abs_H_second_half']:.3g} "
            f"| {run['drift_H']:+.2g} "
            f"| {run['final_H']:.3g} | {bounded} "
            f"| {run['residual_speed']:.2g} "
            f"| {run['max_real_part']:+.3g} |"
        )
    return "\n".join(lines)
