"""Gain and bandwidth sweeps of the hover closed loop: max real eigenvalue per value."""

import copy

import numpy as np

from aerial_manip.core.config import ConfigError, Scenario
from aerial_manip.core.parallel import iterate_ordered
from aerial_manip.loops.hover.diagram import make_hover_diagram
from aerial_manip.loops.hover.trim import trim_and_linearize

# Sweepable parameters: name -> (section of the scenario, field).
SWEEP_PARAMETERS = {
    "k_v": ("helicopter_control", "k_v_1_s"),
    "k_q": ("helicopter_control", "k_q_1_s"),
    "k_u": ("helicopter_control", "k_u_1_s"),
    "f_bw": ("rotor", "torque_bandwidth_hz"),
    # Arm configuration: the shoulder (joint 2) and elbow (joint 4) angles of the held pose, rad.
    "q2": ("arm", "q0_rad", 1),
    "q4": ("arm", "q0_rad", 3),
}


def with_parameter(scenario: Scenario, parameter: str, value: float) -> Scenario:
    """A copy of ``scenario`` with one sweepable parameter set (and validated)."""
    if parameter not in SWEEP_PARAMETERS:
        raise ConfigError(f"sweep parameter: unknown {parameter!r}; allowed: {', '.join(SWEEP_PARAMETERS)}")
    section, name, *index = SWEEP_PARAMETERS[parameter]
    scenario = copy.deepcopy(scenario)
    if index:
        if (section, name) == ("arm", "q0_rad"):
            scenario.arm.q0_rad = scenario.initial_arm_pose()  # the airframe's pose, then one joint
        getattr(getattr(scenario, section), name)[index[0]] = float(value)
    else:
        setattr(getattr(scenario, section), name, float(value))
    return scenario.validate()


def hover_eigenvalues(scenario: Scenario) -> np.ndarray:
    """Eigenvalues of the trimmed, linearised hover closed loop (NaN if the trim fails)."""
    result = trim_and_linearize(make_hover_diagram(scenario))
    return result.eigenvalues if result.converged else np.full(1, np.nan + 0j)


def _max_real(args) -> float:
    scenario, parameter, value = args
    return float(np.max(hover_eigenvalues(with_parameter(scenario, parameter, value)).real))


def _collect(jobs: list, executor, progress) -> list[float]:
    """``_max_real`` of every job in order; ``progress(done, total)`` after each."""
    results = []
    for value in iterate_ordered(_max_real, jobs, executor):
        results.append(value)
        if progress is not None:
            progress(len(results), len(jobs))
    return results


def sweep(scenario: Scenario, parameter: str, values, executor=None, progress=None) -> dict:
    """Re-trims and re-linearises the hover loop at every value (any parameter);
    ``progress(done, total)`` is called as the values finish (in order)."""
    values = [float(v) for v in values]
    for value in values:
        with_parameter(scenario, parameter, value)  # fails early, naming the field
    max_real = _collect([(scenario, parameter, v) for v in values], executor, progress)
    return dict(parameter=parameter, values=values, max_real_part=max_real)


def kv_eigenvalues(scenario: Scenario, kv_values) -> list[np.ndarray]:
    """Eigenvalues for many k_v at the cost of two linearisations.

    At the hover trim the fuselage is at rest, so the trim does not depend on k_v, and
    k_v enters the loop only through ``a = k_p e − k_v v``: the closed-loop A is affine
    in k_v, exactly: A(k_v) = A(k0) + (k_v − k0) (A(k1) − A(k0)) / (k1 − k0).
    """
    k0 = scenario.helicopter_control.k_v_1_s
    k1 = 2.0 * k0
    matrices = []
    for k in (k0, k1):
        result = trim_and_linearize(make_hover_diagram(with_parameter(scenario, "k_v", k)))
        if not result.converged:
            raise ConfigError(
                f"sweep k_v: the hover at k_v = {k:g} 1/s has no equilibrium (max |xdot| {result.trim.residual:.1e})"
            )
        matrices.append(result.linear.A())
    slope = (matrices[1] - matrices[0]) / (k1 - k0)
    return [np.linalg.eigvals(matrices[0] + (float(k) - k0) * slope) for k in kv_values]


def stability_map(
    scenario: Scenario, parameter_x: str, values_x, parameter_y: str, values_y, executor=None, progress=None
) -> dict:
    """Max real eigenvalue on a grid of two parameters (a 2-D stability map);
    ``progress(done, total)`` as the grid's points finish."""
    values_x, values_y = [float(v) for v in values_x], [float(v) for v in values_y]
    jobs = []
    for y in values_y:
        for x in values_x:
            jobs.append((with_parameter(with_parameter(scenario, parameter_x, x), parameter_y, y), parameter_x, x))
    flat = _collect(jobs, executor, progress)
    grid = [flat[i * len(values_x) : (i + 1) * len(values_x)] for i in range(len(values_y))]
    return dict(
        parameter_x=parameter_x, values_x=values_x, parameter_y=parameter_y, values_y=values_y, max_real_part=grid
    )
