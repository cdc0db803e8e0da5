"""The hover's integrators: the default (fixed-step RK2, 5 ms), the discrete hovers and
error-controlled ones after a position step, against a tight RK5 reference: their
real-time factors and how far each strays."""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import SimulatorConfig

from aerial_manip.core.config import Scenario
from aerial_manip.loops.hover.diagram import discrete_context, make_hover_diagram
from aerial_manip.loops.hover.simulate import simulate_hover
from aerial_manip.loops.hover.trim import trim_and_linearize

# The study's disturbance: a step of the position target from the trimmed hover, m (W).
STUDY_POSITION_STEP_M = (0.5, 0.5, 0.2)
# The accuracy reference: RK5 with error control at this accuracy.
STUDY_REFERENCE = SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-10, max_step_size=0.01)
# The continuous integrators compared with the default (hover.simulate.DEFAULT_INTEGRATOR:
# fixed-step RK2 at 5 ms).
STUDY_CONTINUOUS = {
    "rk3_1e-6": SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-6, max_step_size=0.1),
    "rk3_1e-4": SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-4, max_step_size=0.1),
    "implicit_euler_1e-4": SimulatorConfig(integration_scheme="implicit_euler", accuracy=1e-4, max_step_size=0.1),
    "radau3_1e-4": SimulatorConfig(integration_scheme="radau3", accuracy=1e-4, max_step_size=0.1),
}
# The study's name of the default integrator's case.
STUDY_DEFAULT_CASE = "continuous_rk2_fixed_5ms (default)"
# The discrete hovers' plant periods, s (the rotor's and the arm's lags sampled exactly).
STUDY_TIME_STEPS_S = (0.001, 0.002, 0.005)


def _deviation(run, reference) -> dict:
    """Max |Δ position| (m) and |Δ roll, pitch, yaw| (rad) of a hover run against the
    reference run on their common log grid, and the real-time factor."""
    n = min(len(run.time), len(reference.time))
    delta = run.fuselage_state[:n] - reference.fuselage_state[:n]
    return dict(
        rtf=float(run.time[n - 1] / run.wall_time_s),
        max_position_dev_m=float(np.abs(delta[:, 3:6]).max()),
        max_attitude_dev_rad=float(np.abs(delta[:, 0:3]).max()),
        diverged=run.divergence is not None,
    )


def hover_integrator_study(horizon_s: float, scenario: Scenario | None = None) -> dict:
    """The hover closed loop after a position-target step (``STUDY_POSITION_STEP_M``)
    over ``horizon_s``: the real-time factor and the max deviation from a tight-tolerance
    reference (``STUDY_REFERENCE``) of the default continuous run (fixed RK2, 5 ms),
    the discrete hovers (``STUDY_TIME_STEPS_S``) started from the same trim, and the
    continuous one under other integrators (``STUDY_CONTINUOUS``)."""
    scenario = scenario if scenario is not None else Scenario()
    hover = make_hover_diagram(scenario)
    trim = trim_and_linearize(hover).trim
    step = np.asarray(STUDY_POSITION_STEP_M, float)

    def run(config=None, diagram=hover, context=trim.context):
        return simulate_hover(diagram, context, horizon_s, position_target=step, config=config)

    reference = run(STUDY_REFERENCE)
    cases = {STUDY_DEFAULT_CASE: _deviation(run(), reference)}
    for time_step in STUDY_TIME_STEPS_S:
        discrete = make_hover_diagram(scenario, time_step=time_step)
        cases[f"discrete_{1e3 * time_step:g}ms"] = _deviation(
            run(diagram=discrete, context=discrete_context(discrete, hover, trim.context)), reference
        )
    for name, config in STUDY_CONTINUOUS.items():
        cases[f"continuous_{name}"] = _deviation(run(config), reference)
    return dict(
        horizon_s=horizon_s,
        position_step_m=list(STUDY_POSITION_STEP_M),
        reference=dict(
            integrator="runge_kutta5",
            accuracy=STUDY_REFERENCE.accuracy,
            rtf=float(reference.time[-1] / reference.wall_time_s),
        ),
        cases=cases,
    )


def hover_default_accuracy(horizon_s: float, scenario: Scenario | None = None, *, hover=None) -> dict:
    """The default hover integrator's max deviation (position m, attitude rad) from the
    RK5 reference (``STUDY_REFERENCE``) over ``horizon_s`` after the study's position
    step: what the bench's ``hover_rtf`` is bought with. ``hover``: (the hover diagram of
    ``scenario``, its trim) if already built (the bench's hover stage has them)."""
    if hover is None:
        diagram = make_hover_diagram(scenario if scenario is not None else Scenario())
        hover = diagram, trim_and_linearize(diagram).trim
    diagram, trim = hover
    step = np.asarray(STUDY_POSITION_STEP_M, float)
    reference = simulate_hover(diagram, trim.context, horizon_s, position_target=step, config=STUDY_REFERENCE)
    case = _deviation(simulate_hover(diagram, trim.context, horizon_s, position_target=step), reference)
    return dict(
        horizon_s=horizon_s,
        max_position_dev_m=case["max_position_dev_m"],
        max_attitude_dev_rad=case["max_attitude_dev_rad"],
    )
