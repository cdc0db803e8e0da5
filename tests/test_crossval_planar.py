"""Cross-validation of the planar Drake model (aerial_manip.physics.planar), both
its paper's and its exact equations, against the plain SciPy model written
from eqs. (1)-(3) (aerial_manip.studies.crossval.planar_scipy)."""

import json
import math

import numpy as np
import pytest
from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    Simulator,
    SimulatorConfig,
)

from aerial_manip.physics.planar import (
    PlanarControllerParams,
    PlanarHelicopterArm,
    PlanarParams,
    compile_planar_loop,
    hover_lift_force,
    make_planar_diagram,
)
from aerial_manip.studies.crossval.planar_scipy import (
    CROSSVAL_STATE_NAMES,
    QUICK_HORIZON_S,
    SCIPY_METHODS,
    arm_control,
    arm_rate_gradient,
    crossval_initial_state,
    crossval_scenario,
    exact_accelerations,
    paper_accelerations,
    planar_crossval,
    planar_rhs,
    simulate_drake,
    simulate_scipy,
)

PARAMS, CONTROLLER = crossval_scenario()
EXACT = PlanarParams(dynamics="exact")
PLANTS = {"paper": PARAMS, "exact": EXACT}
N = len(CROSSVAL_STATE_NAMES)
HORIZON = 4.0  # s, short enough for CI
T_EVAL = np.linspace(0.0, HORIZON, 9)  # s, every 0.5 s

# The closed loops checked: the study's case, the arm held, no arm rate
# feed-forward, a position gain and off-zero set-points.
CONTROLLERS = {
    "point_down": CONTROLLER,
    "hold": crossval_scenario(arm_mode="hold")[1],
    "no_feedforward": PlanarControllerParams(k_v=3.0, arm_rate_feedforward=False),
    "position_loop": PlanarControllerParams(k_v=2.0, k_p=0.4, x_ref=1.5, y_ref=-2.0),
}


def random_states(n, seed):
    """n random states (CROSSVAL_STATE_NAMES order: m, rad, m/s, rad/s, J)."""
    rng = np.random.default_rng(seed)
    return [
        np.concatenate(
            [
                rng.uniform(-5.0, 5.0, 2),  # x, y
                rng.uniform(-1.2, 1.2, 2),  # theta, q
                rng.uniform(-3.0, 3.0, 2),  # v_x, v_y
                rng.uniform(-2.0, 2.0, 1),  # omega
                rng.uniform(-20.0, 20.0, 1),  # H
            ]
        )
        for _ in range(n)
    ]


def test_paper_accelerations_match_the_drake_plant():
    """The 3x3 solve of eqs. (1)-(3) against the plant's closed form, at
    random states and inputs."""
    plant = PlanarHelicopterArm(PARAMS)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(7)
    for x in random_states(20, seed=1):
        F = hover_lift_force(PARAMS) * rng.uniform(0.6, 1.4)  # N
        T = rng.uniform(-80.0, 80.0)  # N m
        u = rng.uniform(-2.0, 2.0)  # rad/s
        context.SetContinuousState(x[:7])
        plant.GetInputPort("lift_force").FixValue(context, [F])
        plant.GetInputPort("torque").FixValue(context, [T])
        plant.GetInputPort("arm_rate").FixValue(context, [u])
        derivatives = plant.EvalTimeDerivatives(context).CopyToVector()
        _, _, theta, q, v_x, v_y, omega = x[:7]
        expected = np.concatenate([[v_x, v_y, omega, u], paper_accelerations(PARAMS, theta, q, omega, F, T, u)])
        np.testing.assert_allclose(derivatives, expected, rtol=1e-12, atol=1e-12)


def test_exact_accelerations_match_the_drake_plant():
    """The 4x4 solve (the arm law's derivative as the fourth equation)
    against the exact plant's closed form fed with u_dot = b + s omega_dot,
    b = du/dtheta omega + du/dq u, s = du/domega, for random gradients."""
    plant = PlanarHelicopterArm(EXACT)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(8)
    for x in random_states(20, seed=4):
        F = hover_lift_force(EXACT) * rng.uniform(0.6, 1.4)  # N
        T = rng.uniform(-80.0, 80.0)  # N m
        u = rng.uniform(-2.0, 2.0)  # rad/s
        gradient = (rng.uniform(-20.0, 20.0), rng.uniform(-20.0, 20.0), rng.uniform(-1.5, 0.5))  # 1/s, 1/s, unitless
        _, _, theta, q, v_x, v_y, omega = x[:7]
        context.SetContinuousState(x[:7])
        for name, value in (
            ("lift_force", F),
            ("torque", T),
            ("arm_rate", u),
            ("arm_acceleration_bias", gradient[0] * omega + gradient[1] * u),
            ("arm_acceleration_gain", gradient[2]),
        ):
            plant.GetInputPort(name).FixValue(context, [value])
        derivatives = plant.EvalTimeDerivatives(context).CopyToVector()
        expected = exact_accelerations(EXACT, theta, q, omega, F, T, u, gradient)
        np.testing.assert_allclose(derivatives[4:], expected[:3], rtol=1e-12, atol=1e-12)


def test_arm_rate_gradient_is_the_arm_laws():
    """(du/dtheta, du/dq, du/domega) by central differences of arm_control."""
    for controller in CONTROLLERS.values():
        x = random_states(1, seed=5)[0]
        step = 1e-6  # rad, rad/s
        numeric = []
        for index in (2, 3, 6):  # theta, q, omega
            up, down = x.copy(), x.copy()
            up[index] += step
            down[index] -= step
            numeric.append((arm_control(up, controller) - arm_control(down, controller)) / (2 * step))
        np.testing.assert_allclose(numeric, arm_rate_gradient(controller), rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("dynamics", sorted(PLANTS))
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_rhs_matches_the_drake_diagram(name, dynamics):
    """planar_rhs (8 states with H, and 7 without) against the closed-loop
    diagram's derivatives at random states, for both equations."""
    controller, params = CONTROLLERS[name], PLANTS[dynamics]
    diagram = make_planar_diagram(params, controller)
    context = diagram.CreateDefaultContext()
    for x in random_states(20, seed=2):
        context.SetContinuousState(x)
        expected = diagram.EvalTimeDerivatives(context).CopyToVector()
        rhs = planar_rhs(0.0, x, params, controller)
        assert rhs.shape == (N,)
        np.testing.assert_allclose(rhs, expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(planar_rhs(0.0, x[:7], params, controller), expected[:7], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("dynamics, name", [("paper", "point_down"), ("paper", "hold"), ("exact", "point_down")])
def test_trajectories_agree_to_1e_8(dynamics, name):
    """Both integrators tight (1e-12), same output times: the energy-flow
    run (v_x(0) = 1 m/s, link 0.3 rad off vertical) agrees to 1e-8 in
    every state, H included, and is a real energy exchange."""
    controller, params = CONTROLLERS[name], PLANTS[dynamics]
    x0 = crossval_initial_state()
    drake, _ = simulate_drake(params, controller, x0, T_EVAL, accuracy=1e-12)
    scipy, _ = simulate_scipy(params, controller, x0, T_EVAL, method="DOP853", tol=1e-12)
    assert np.max(np.abs(drake - scipy)) <= 1e-8
    assert np.max(np.abs(scipy[:, CROSSVAL_STATE_NAMES.index("H")])) > 1.0


def test_compiled_system_follows_the_diagram():
    x0 = crossval_initial_state()
    system = compile_planar_loop(PARAMS, CONTROLLER)
    context = system.CreateDefaultContext()
    diagram = make_planar_diagram(PARAMS, CONTROLLER)
    diagram_context = diagram.CreateDefaultContext()
    for x in random_states(5, seed=3):
        context.SetContinuousState(x)
        diagram_context.SetContinuousState(x)
        np.testing.assert_allclose(
            system.EvalTimeDerivatives(context).CopyToVector(),
            diagram.EvalTimeDerivatives(diagram_context).CopyToVector(),
            rtol=1e-12,
            atol=1e-12,
        )
    compiled, compiled_nfev = simulate_drake(PARAMS, CONTROLLER, x0, T_EVAL, accuracy=1e-10, compiled=True)
    drake, nfev = simulate_drake(PARAMS, CONTROLLER, x0, T_EVAL, accuracy=1e-10)
    assert compiled_nfev == nfev
    # The same steps on derivatives that differ by rounding (~1e-14 of the state, above):
    # over the run the difference grows to ~1e-14 of the trajectory's size (7e-14 of 4.8
    # measured); 1e-12 of that size leaves a margin for another CPU's rounding.
    np.testing.assert_allclose(compiled, drake, rtol=0, atol=1e-12 * np.abs(drake).max())


def test_rejected_rk5_steps_do_not_reuse_stale_outputs():
    """After a rejected runge_kutta5 step Drake restores xc without telling
    the cache (only t changes observably). With the plant's outputs cached
    on xc alone the retry started from stale controller inputs and this run
    missed the reference by 1.8e-8 at accuracy 1e-10; with t in their
    prerequisites it is 8e-10, like SciPy."""
    x0 = crossval_initial_state()
    reference, _ = simulate_scipy(PARAMS, CONTROLLER, x0, T_EVAL, method="DOP853", tol=1e-13)
    simulator = Simulator(make_planar_diagram(PARAMS, CONTROLLER))
    ApplySimulatorConfig(
        SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-10, max_step_size=0.5, use_error_control=True),
        simulator,
    )
    context = simulator.get_mutable_context()
    context.SetContinuousState(x0)
    simulator.Initialize()
    states = [x0]
    for t in T_EVAL[1:]:
        simulator.AdvanceTo(t)
        states.append(context.get_continuous_state_vector().CopyToVector())
    integrator = simulator.get_integrator()
    assert integrator.get_num_step_shrinkages_from_error_control() > 0
    assert np.max(np.abs(np.array(states) - reference)) < 3e-9


def test_planar_crossval_quick_returns_every_key_finite():
    result = planar_crossval(quick=True, repeat=1)
    json.dumps(result)  # plain data
    scalar_keys = (
        "horizon_s",
        "output_period_s",
        "tight_tolerance",
        "reference_tolerance",
        "repeat",
        "k_v",
        "max_dev_overall",
        "drake_tight_max_err",
        "scipy_tight_max_err",
        "drake_build_s",
        "symbolic_build_s",
        "max_dev_overall_exact",
    )
    for key in scalar_keys:
        assert math.isfinite(result[key]), key
    assert result["horizon_s"] == QUICK_HORIZON_S == 1.0
    assert set(result["max_dev"]) == set(CROSSVAL_STATE_NAMES)
    assert all(math.isfinite(v) for v in result["max_dev"].values())
    assert result["max_dev_overall"] <= 1e-8
    assert result["max_dev_overall_exact"] <= 1e-8
    assert set(result["max_dev_exact"]) == set(CROSSVAL_STATE_NAMES)
    assert result["scipy_methods"] == list(SCIPY_METHODS)
    tolerances = [f"{t:.0e}" for t in result["timing_tolerances"]]
    assert list(result["timing"]) == tolerances
    assert list(result["drake_over_scipy"]) == tolerances
    names = ["drake", "symbolic"] + [m.lower() for m in SCIPY_METHODS]
    per_run = [f"{name}_{what}" for name in names for what in ("s_min", "s_median", "nfev", "max_err")]
    ratios = [
        "drake_over_scipy",
        "drake_over_dop853",
        "symbolic_over_scipy",
        "symbolic_over_dop853",
        "matched_accuracy",
        "matched_s_min",
        "matched_max_err",
        "matched_over_scipy",
    ]
    for tol in tolerances:
        entry = result["timing"][tol]
        assert set(entry) == set(per_run + ratios)
        for key, value in entry.items():
            assert isinstance(value, float) and math.isfinite(value), (tol, key)
        assert entry["drake_over_scipy"] == result["drake_over_scipy"][tol]
        assert entry["matched_max_err"] <= entry["rk45_max_err"]
    with pytest.raises(ValueError, match="repeat: must be >= 1"):
        planar_crossval(quick=True, repeat=0)
