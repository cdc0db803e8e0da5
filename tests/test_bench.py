"""The benchmark's workloads: the discrete hover against the continuous one, the
reference workload's equilibrium, the soak log's determinism."""

import numpy as np
from pydrake.systems.analysis import Simulator, SimulatorConfig

from aerial_manip.bench.costs import mission_step_costs
from aerial_manip.bench.format import format_step_costs
from aerial_manip.bench.reference import reference_diagram
from aerial_manip.bench.soak import log_hash, soak_log
from aerial_manip.core.config import Scenario
from aerial_manip.loops.hover.diagram import discrete_context, make_hover_diagram
from aerial_manip.loops.hover.simulate import simulate_hover
from aerial_manip.loops.hover.trim import trim_and_linearize
from aerial_manip.loops.mission.diagram import flown_scenario
from aerial_manip.loops.mission.scenario import MissionScenario

# Over 1 s after a (0.5, 0.5, 0.2) m position step, the discrete hover at 1 ms (semi-
# implicit Euler plant, exact lags) stays this close to the continuous one, m and rad.
# The continuous run is fixed-step RK2 at 2 ms (the bench's study: within ~1e-5 of an
# RK5 1e-10 reference at 5 ms), far cheaper than error-controlled RK3 from the step.
CONTINUOUS = SimulatorConfig(integration_scheme="runge_kutta2", max_step_size=0.002, use_error_control=False)
DISCRETE_HOVER_POSITION_TOL_M = 5e-4  # measured 1.5e-4 (x), 1.0e-4 (y)
DISCRETE_HOVER_ATTITUDE_TOL_RAD = 1e-3  # measured 1.5e-4


def test_discrete_hover_agrees_with_the_continuous_one_over_1s():
    scenario = Scenario()
    continuous = make_hover_diagram(scenario)
    trim = trim_and_linearize(continuous).trim
    discrete = make_hover_diagram(scenario, time_step=0.001)
    context = discrete_context(discrete, continuous, trim.context)
    # The carried-over state is the trim's, the rotor lags included.
    np.testing.assert_array_equal(
        discrete.helicopter.rotor.generated(discrete.helicopter.rotor.GetMyContextFromRoot(context)),
        continuous.helicopter.rotor.generated(continuous.helicopter.rotor.GetMyContextFromRoot(trim.context)),
    )
    step = np.array([0.5, 0.5, 0.2])
    a = simulate_hover(continuous, trim.context, 1.0, position_target=step, config=CONTINUOUS)
    b = simulate_hover(discrete, context, 1.0, position_target=step)
    assert a.divergence is None and b.divergence is None
    assert len(a.time) == len(b.time) == 101
    moved = np.abs(a.fuselage_state[:, 3:6] - a.fuselage_state[0, 3:6]).max()
    assert moved > 20 * DISCRETE_HOVER_POSITION_TOL_M  # the step moves the helicopter
    assert np.abs(a.fuselage_state[:, 3:6] - b.fuselage_state[:, 3:6]).max() < DISCRETE_HOVER_POSITION_TOL_M
    assert np.abs(a.fuselage_state[:, 0:3] - b.fuselage_state[:, 0:3]).max() < DISCRETE_HOVER_ATTITUDE_TOL_RAD


def test_reference_workload_holds_its_initial_state():
    diagram, am = reference_diagram(flown_scenario(MissionScenario().validate()), 0.001)
    simulator = Simulator(diagram)
    start = am.plant.GetPositionsAndVelocities(am.plant.GetMyContextFromRoot(simulator.get_context()))
    simulator.AdvanceTo(0.2)
    end = am.plant.GetPositionsAndVelocities(am.plant.GetMyContextFromRoot(simulator.get_context()))
    # The constant force is minus gravity's at the start and the PD's error is zero.
    np.testing.assert_allclose(end, start, rtol=0.0, atol=1e-9)


def test_soak_log_is_bit_identical_for_the_same_seed():
    first, second = soak_log(0.3, seed=3), soak_log(0.3, seed=3)
    assert first["fuselage_state"].shape == (7, 12) and np.isfinite(first["arm_state"]).all()
    assert log_hash(first) == log_hash(second)
    second["arm_state"][-1, 0] += 1e-15
    assert log_hash(first) != log_hash(second)


def test_mission_step_costs_split_the_plain_run_among_the_systems():
    costs = mission_step_costs(0.2)
    shares = costs["us_per_ms"]
    # The shares add up to the plain run's cost (a sum of ~25 positive numbers).
    np.testing.assert_allclose(sum(shares.values()), costs["plain_us_per_ms"], rtol=1e-9)
    assert all(value >= 0.0 for value in shares.values())
    # Every 1 kHz Python system is charged something, and Drake's own part is there.
    for name in (
        "drake_and_dispatch",
        "arm.impedance_controller",
        "helicopter.rotor",
        "environment.pole_jam",
        "sensors.navigation_filter",
    ):
        assert shares.get(name, 0.0) > 0.0, name
    assert costs["profiled_us_per_ms"] > 0.0
    assert format_step_costs(costs)[0].startswith("mission cost by system over 0.2 s")
    # At least the 1 kHz work enters Python every 1 ms step: the rotor's lag update and its
    # force on the fuselage, the jam's update and its force, the impedance controller's
    # step, the F/T and the joint sensors' samples (7); each of them reads an input.
    assert costs["python_callbacks_per_step"] >= 7.0 and costs["python_reentries_per_step"] >= 7.0, costs
    assert "calls from Drake into Python" in format_step_costs(costs)[-1]
