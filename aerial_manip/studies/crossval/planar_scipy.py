"""The Section II planar model as a plain SciPy model versus the Drake diagram.

A user's "plain SciPy model" of Kondak et al. 2014, sec. II, written from
the paper and not from ``aerial_manip.physics.planar`` (only its parameter
dataclasses are shared): the closed loop's right-hand side is a numpy
function for ``scipy.integrate.solve_ivp``.

* Plant, ``params.dynamics = "paper"``: eqs. (1)-(3), with eq. (3)'s
  ``v_y_dot`` term corrected (printed ``-l m_l g sin(theta+q) v_y_dot``,
  correct ``-l m_l sin(theta+q) v_y_dot``; planar.py item 1), are linear in
  ``(v_x_dot, v_y_dot, omega_dot)``; they are solved as printed with
  ``numpy.linalg.solve``, not in planar.py's closed form.
* Plant, ``"exact"``: the same equations with the joint acceleration
  ``u_dot`` (the link's absolute acceleration ``omega_dot + u_dot`` in (1)-(2),
  ``-(I_l + m_l l^2) u_dot`` in (3)) and, as a fourth equation, the arm's rate
  law differentiated along the motion, ``u_dot = du/dtheta omega + du/dq u +
  du/domega omega_dot``: a 4x4 solve for ``(v_x_dot, v_y_dot, omega_dot,
  u_dot)``, not planar.py's split of u_dot into the controller's bias and
  gain and its closed form.
* Controllers: the laws of planar.py's controllers (position loop,
  eqs. (4)-(5) attitude, the planar Fig. 4 cascade with block D = I_h_zz,
  the ideal arm tracking ``q_d = -theta``), rewritten with ``math``.
* Energy: ``H_dot = F_int v_x``, ``F_int = f1 + f2`` (eq. 7), f1 with
  ``omega_dot + u_dot`` (u_dot = 0 for "paper").

State order: CROSSVAL_STATE_NAMES = PLANAR_STATE_NAMES + ("H",), the order
of ``make_planar_diagram``'s continuous state (plant, then the energy
integrator).

``planar_crossval`` integrates the SciPy model and the Drake diagram from
the same start and compares them on the same output times: agreement with
both integrators tight, then wall time and achieved error at the
tolerances a user would pick. Drake runs ``runge_kutta5``, the
Dormand-Prince 5(4) tableau of SciPy's RK45, with steps bounded only by
the output times; SciPy has no step bound and reads the output times from
its dense output. Timings are the simulation alone (building the diagram,
~10 ms, is reported separately), min and median of ``repeat`` runs.

What it measures on a machine is in ``bench.json`` and in what ``aerial-manip bench``
prints. A Drake behaviour this check found: after a
rejected runge_kutta5 step, IntegratorBase restores xc through a live reference and
notifies only the change of t, so a cache entry on xc but not t (``DeclareStateOutputPort``,
MultibodyPlant's state output) feeds the retry's first stage the rejected attempt's value;
planar.py's plant therefore lists t in its output prerequisites.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from aerial_manip.core.config import ConfigError
from aerial_manip.core.timing import timed
from aerial_manip.physics.planar import (
    PLANAR_STATE_NAMES,
    PlanarControllerParams,
    PlanarParams,
    compile_planar_loop,
    kv_bound,
    make_planar_diagram,
)

__all__ = [
    "CROSSVAL_STATE_NAMES",
    "arm_control",
    "arm_rate_gradient",
    "crossval_initial_state",
    "crossval_scenario",
    "exact_accelerations",
    "helicopter_control",
    "paper_accelerations",
    "planar_crossval",
    "planar_rhs",
    "simulate_drake",
    "simulate_scipy",
]

# The diagram's continuous state: the plant's 7, then the energy H (J).
CROSSVAL_STATE_NAMES = PLANAR_STATE_NAMES + ("H",)

# Drake's explicit Dormand-Prince 5(4), the tableau of SciPy's RK45.
DRAKE_SCHEME = "runge_kutta5"
# Tolerances of the timing comparison (Drake accuracy = SciPy rtol = atol).
TIMING_TOLERANCES = (1e-6, 1e-10)
# Tolerance of the agreement check, both integrators.
TIGHT_TOLERANCE = 1e-12
# SciPy method of the agreement check and of the reference solution.
TIGHT_METHOD = "DOP853"
# Tolerance of the reference solution the errors are measured against.
REFERENCE_TOLERANCE = 1e-13
# SciPy methods timed; "scipy" in the ratios means the first.
SCIPY_METHODS = ("RK45", "DOP853")
# Drake accuracies tried (as multiples of the tolerance) to match the
# error SciPy RK45 reaches at that tolerance, loosest first.
MATCH_FACTORS = (100.0, 30.0, 10.0, 3.0, 1.0, 0.3, 0.1, 0.03, 0.01)
OUTPUT_PERIOD = 0.5  # s, between the comparison's output times
# The comparison's horizon, s: full / ``quick`` (the bench's smoke run, CI). The first
# second holds the transient's largest swing (theta to 0.38 rad, H to -10 J).
HORIZON_S = 20.0
QUICK_HORIZON_S = 1.0


# --------------------------------------------------------------------------
# The plain model (numpy/math only).
# --------------------------------------------------------------------------


def paper_accelerations(
    params: PlanarParams, theta: float, q: float, omega: float, F: float, T: float, u: float
) -> np.ndarray:
    """``(v_x_dot, v_y_dot, omega_dot)`` (m/s^2, m/s^2, rad/s^2) from the
    paper's eqs. (1)-(3), eq. (3) corrected, solved as a 3x3 linear system.

    ``theta``, ``q`` (rad), ``omega`` (rad/s), lift ``F`` (N), torque ``T``
    (N m), arm rate ``u`` (rad/s). With ``c = l m_l``, ``M = m_h + m_l``,
    ``J = I_h_zz + I_l_zz + m_l l^2``, ``phi = theta + q`` and ``r = omega +
    u``, eqs. (1)-(3) read::

      M v_x_dot + c cos(phi) omega_dot = c sin(phi) r^2 - F sin(theta)
      M v_y_dot + c sin(phi) omega_dot = -c cos(phi) r^2 + F cos(theta) - M g
      c cos(phi) v_x_dot + c sin(phi) v_y_dot + J omega_dot
                                       = T - c g sin(phi)
    """
    p = params
    c = p.l * p.m_l  # kg m
    M = p.m_h + p.m_l  # kg
    J = p.I_h_zz + p.I_l_zz + p.m_l * p.l**2  # kg m^2
    phi = theta + q
    s, co = math.sin(phi), math.cos(phi)
    r2 = (omega + u) ** 2
    A = np.array([[M, 0.0, c * co], [0.0, M, c * s], [c * co, c * s, J]])
    b = np.array([c * s * r2 - F * math.sin(theta), -c * co * r2 + F * math.cos(theta) - M * p.g, T - c * p.g * s])
    return np.linalg.solve(A, b)


def exact_accelerations(
    params: PlanarParams, theta: float, q: float, omega: float, F: float, T: float, u: float, gradient: Sequence[float]
) -> np.ndarray:
    """``(v_x_dot, v_y_dot, omega_dot, u_dot)`` (m/s^2, m/s^2, rad/s^2,
    rad/s^2) of the exact equations, for an arm whose rate law u(theta, q,
    omega) has the partial derivatives ``gradient`` = (du/dtheta, du/dq,
    du/domega) (1/s, 1/s, unitless; arm_rate_gradient). Arguments as
    paper_accelerations. With ``J`` as there and ``K = I_l_zz + m_l l^2``::

      M v_x_dot + c cos(phi) (omega_dot + u_dot) = c sin(phi) r^2 - F sin(theta)
      M v_y_dot + c sin(phi) (omega_dot + u_dot)
                                   = -c cos(phi) r^2 + F cos(theta) - M g
      c cos(phi) v_x_dot + c sin(phi) v_y_dot + J omega_dot + K u_dot
                                   = T - c g sin(phi)
      -du/domega omega_dot + u_dot = du/dtheta omega + du/dq u
    """
    p = params
    c = p.l * p.m_l  # kg m
    M = p.m_h + p.m_l  # kg
    J = p.I_h_zz + p.I_l_zz + p.m_l * p.l**2  # kg m^2
    K = p.I_l_zz + p.m_l * p.l**2  # kg m^2, the link about the hinge
    du_dtheta, du_dq, du_domega = gradient
    phi = theta + q
    s, co = math.sin(phi), math.cos(phi)
    r2 = (omega + u) ** 2
    A = np.array([[M, 0.0, c * co, c * co], [0.0, M, c * s, c * s], [c * co, c * s, J, K], [0.0, 0.0, -du_domega, 1.0]])
    b = np.array(
        [
            c * s * r2 - F * math.sin(theta),
            -c * co * r2 + F * math.cos(theta) - M * p.g,
            T - c * p.g * s,
            du_dtheta * omega + du_dq * u,
        ]
    )
    return np.linalg.solve(A, b)


def helicopter_control(
    x: Sequence[float], params: PlanarParams, controller_params: PlanarControllerParams
) -> tuple[float, float, float]:
    """The independent helicopter controller: ``(F, T, theta_d)`` (N, N m,
    rad) from the state ``x`` (CROSSVAL_STATE_NAMES order; H unused).

    Position loop ``a = -k_v v - k_p (pos - ref)`` per axis (altitude with
    its own gains); eqs. (4)-(5) solved for the lift and the attitude that
    give ``a`` to the total mass; the orientation cascade ``T = I_h_zz
    k_omega (k_theta (theta_d - theta) - omega)`` (block D knows the
    helicopter alone).
    """
    p, k = params, controller_params
    px, py, theta, _, v_x, v_y, omega = x[:7]
    a_x = -k.k_v * v_x - k.k_p * (px - k.x_ref)
    a_y = -k.k_v_alt * v_y - k.k_p_alt * (py - k.y_ref)
    theta_d = math.atan2(-a_x, p.g + a_y)
    F = (p.m_h + p.m_l) * math.hypot(a_x, p.g + a_y)
    T = p.I_h_zz * k.k_omega * (k.k_theta * (theta_d - theta) - omega)
    return F, T, theta_d


def arm_control(x: Sequence[float], controller_params: PlanarControllerParams) -> float:
    """The ideal arm's rate command ``u = q_dot`` (rad/s): "point_down"
    tracks ``q_d = -theta`` (with the feed-forward ``-omega`` if enabled),
    "hold" commands 0."""
    k = controller_params
    if k.arm_mode == "hold":
        return 0.0
    theta, q, omega = x[2], x[3], x[6]
    u = k.k_arm * (-theta - q)
    return u - omega if k.arm_rate_feedforward else u


def arm_rate_gradient(controller_params: PlanarControllerParams) -> tuple[float, float, float]:
    """``(du/dtheta, du/dq, du/domega)`` of arm_control's law (1/s, 1/s,
    unitless): constant, the law being linear in the state."""
    k = controller_params
    if k.arm_mode == "hold":
        return 0.0, 0.0, 0.0
    return -k.k_arm, -k.k_arm, (-1.0 if k.arm_rate_feedforward else 0.0)


def planar_rhs(t: float, x, params: PlanarParams, controller_params: PlanarControllerParams) -> np.ndarray:
    """Closed-loop ``dx/dt`` for ``solve_ivp``. ``x`` has the 8 entries of
    CROSSVAL_STATE_NAMES (m, rad, m/s, rad/s, J), or only the first 7 (then
    H is left out). ``t`` (s) is unused: the loop is autonomous. The plant's
    equations are ``params.dynamics``'s."""
    del t
    F, T, _ = helicopter_control(x, params, controller_params)
    u = arm_control(x, controller_params)
    _, _, theta, q, v_x, v_y, omega = x[:7]
    if params.dynamics == "exact":
        v_x_dot, v_y_dot, omega_dot, u_dot = exact_accelerations(
            params, theta, q, omega, F, T, u, arm_rate_gradient(controller_params)
        )
    else:
        v_x_dot, v_y_dot, omega_dot = paper_accelerations(params, theta, q, omega, F, T, u)
        u_dot = 0.0
    if len(x) == 7:
        return np.array([v_x, v_y, omega, u, v_x_dot, v_y_dot, omega_dot])
    c, phi = params.l * params.m_l, theta + q
    f_int = -c * math.cos(phi) * (omega_dot + u_dot) + c * math.sin(phi) * (omega + u) ** 2  # f1 + f2, N
    return np.array([v_x, v_y, omega, u, v_x_dot, v_y_dot, omega_dot, f_int * v_x])


# --------------------------------------------------------------------------
# The scenario and the simulations.
# --------------------------------------------------------------------------


def crossval_scenario(
    k_v_factor: float = 1.1, v_max: float = 1.0, arm_mode: str = "point_down", dynamics: str = "paper"
) -> tuple[PlanarParams, PlanarControllerParams]:
    """The energy study's case: default plant with the equations
    ``dynamics``, ``k_v = k_v_factor`` times the eq. (10) bound for
    ``v_max`` (m/s)."""
    params = PlanarParams(dynamics=dynamics)
    controller = PlanarControllerParams(k_v=k_v_factor * kv_bound(params.g, v_max), arm_mode=arm_mode)
    return params, controller


def crossval_initial_state(v_max: float = 1.0, link_offset: float = 0.3) -> np.ndarray:
    """Hover with ``v_x(0) = v_max`` (m/s), as in the energy study, and
    ``q(0) = link_offset`` (rad) so that f2 and the arm's tracking transient
    take part too; H(0) = 0. CROSSVAL_STATE_NAMES order."""
    x0 = np.zeros(len(CROSSVAL_STATE_NAMES))
    x0[CROSSVAL_STATE_NAMES.index("v_x")] = v_max
    x0[CROSSVAL_STATE_NAMES.index("q")] = link_offset
    return x0


def simulate_scipy(params, controller_params, x0, t_eval, *, method: str = "RK45", tol: float = 1e-10):
    """``solve_ivp`` of planar_rhs from ``x0`` (8) with ``rtol = atol =
    tol``; returns (states (len(t_eval), 8), number of RHS evaluations).
    The states at ``t_eval`` (s) come from the method's dense output."""
    t_eval = np.asarray(t_eval, dtype=float)
    sol = solve_ivp(
        planar_rhs,
        (t_eval[0], t_eval[-1]),
        np.asarray(x0, dtype=float),
        method=method,
        t_eval=t_eval,
        rtol=tol,
        atol=tol,
        args=(params, controller_params),
    )
    if not sol.success:
        raise RuntimeError(f"solve_ivp ({method}, tol {tol}): {sol.message}")
    return sol.y.T, int(sol.nfev)


def _drake_runner(system, x0, t_eval, *, scheme: str, accuracy: float) -> Callable[[], tuple[np.ndarray, int]]:
    """A function that simulates ``system`` from ``x0`` and returns (states
    at ``t_eval``, derivative evaluations). Steps are bounded only by the
    output times (a step then ends exactly on one)."""
    from pydrake.systems.analysis import (
        ApplySimulatorConfig,
        Simulator,
        SimulatorConfig,
    )

    t_eval = np.asarray(t_eval, dtype=float)
    max_step = float(np.max(np.diff(t_eval)))
    x0 = np.asarray(x0, dtype=float)
    config = SimulatorConfig(
        integration_scheme=scheme, accuracy=accuracy, max_step_size=max_step, use_error_control=True
    )

    def run():
        simulator = Simulator(system)
        ApplySimulatorConfig(config, simulator)
        context = simulator.get_mutable_context()
        context.SetTime(t_eval[0])
        context.SetContinuousState(x0)
        simulator.Initialize()
        states = np.empty((t_eval.size, x0.size))
        states[0] = x0
        continuous = context.get_continuous_state_vector()
        for i in range(1, t_eval.size):
            simulator.AdvanceTo(t_eval[i])
            states[i] = continuous.CopyToVector()
        return states, int(simulator.get_integrator().get_num_derivative_evaluations())

    return run


def simulate_drake(
    params,
    controller_params,
    x0,
    t_eval,
    *,
    scheme: str = DRAKE_SCHEME,
    accuracy: float = 1e-10,
    compiled: bool = False,
):
    """``make_planar_diagram`` (or, if ``compiled``, planar.compile_planar_loop)
    simulated from ``x0`` (8: plant state, H) with ``scheme`` at target
    ``accuracy``; returns (states at ``t_eval`` (len(t_eval), 8), number
    of derivative evaluations)."""
    build = compile_planar_loop if compiled else make_planar_diagram
    return _drake_runner(build(params, controller_params), x0, t_eval, scheme=scheme, accuracy=accuracy)()


# --------------------------------------------------------------------------
# The comparison.
# --------------------------------------------------------------------------


def _timed(fn, repeat):
    times, result = timed(fn, repeat)
    return min(times), statistics.median(times), result


def _max_dev(a, b) -> float:
    return float(np.max(np.abs(a - b)))


def _drake_entry(name, system, x0, t_eval, accuracy, reference, repeat) -> dict:
    t_min, t_med, (states, nfev) = _timed(
        _drake_runner(system, x0, t_eval, scheme=DRAKE_SCHEME, accuracy=accuracy), repeat
    )
    return {
        f"{name}_s_min": t_min,
        f"{name}_s_median": t_med,
        f"{name}_nfev": nfev,
        f"{name}_max_err": _max_dev(states, reference),
    }


def _timing_at(tol, params, controller, diagram, compiled, x0, t_eval, reference, repeat) -> dict:
    """The timing entry of one tolerance (see planar_crossval's ``timing``)."""
    entry = _drake_entry("drake", diagram, x0, t_eval, tol, reference, repeat)
    entry.update(_drake_entry("symbolic", compiled, x0, t_eval, tol, reference, repeat))
    for method in SCIPY_METHODS:
        key = method.lower()
        t_min, t_med, (states, nfev) = _timed(
            lambda: simulate_scipy(params, controller, x0, t_eval, method=method, tol=tol), repeat
        )
        entry.update(
            {
                f"{key}_s_min": t_min,
                f"{key}_s_median": t_med,
                f"{key}_nfev": nfev,
                f"{key}_max_err": _max_dev(states, reference),
            }
        )
    scipy_key = SCIPY_METHODS[0].lower()
    scipy_s = entry[f"{scipy_key}_s_min"]
    entry["drake_over_scipy"] = entry["drake_s_min"] / scipy_s
    entry["drake_over_dop853"] = entry["drake_s_min"] / entry["dop853_s_min"]
    entry["symbolic_over_scipy"] = entry["symbolic_s_min"] / scipy_s
    entry["symbolic_over_dop853"] = entry["symbolic_s_min"] / entry["dop853_s_min"]
    # Same accuracy: the loosest Drake accuracy whose error is within RK45's (one
    # untimed run per candidate, then timed).
    entry.update(
        matched_accuracy=math.nan, matched_s_min=math.nan, matched_max_err=math.nan, matched_over_scipy=math.nan
    )
    for factor in MATCH_FACTORS:
        accuracy = tol * factor
        states, _ = _drake_runner(diagram, x0, t_eval, scheme=DRAKE_SCHEME, accuracy=accuracy)()
        if _max_dev(states, reference) <= entry[f"{scipy_key}_max_err"]:
            matched = _drake_entry("matched", diagram, x0, t_eval, accuracy, reference, repeat)
            entry.update(
                matched_accuracy=accuracy,
                matched_s_min=matched["matched_s_min"],
                matched_max_err=matched["matched_max_err"],
                matched_over_scipy=matched["matched_s_min"] / scipy_s,
            )
            break
    return {k: float(v) for k, v in entry.items()}


def planar_crossval(quick: bool = False, repeat: int = 3) -> dict:
    """The plain SciPy model against the Drake diagram on one scenario
    (crossval_scenario(), crossval_initial_state()).

    Returns plain floats, strings and lists (JSON-serialisable):

    * ``horizon_s``, ``output_period_s`` (s), ``tight_tolerance``,
      ``reference_tolerance``, ``timing_tolerances``, ``repeat``, ``k_v``
      (1/s) and the methods (``drake_scheme``, ``scipy_tight_method``,
      ``scipy_methods``).
    * ``max_dev`` {state: float}, ``max_dev_overall``: max |Drake - SciPy|
      over the output times, both at ``tight_tolerance`` (Drake
      runge_kutta5, SciPy DOP853), in each state's unit;
      ``max_dev_exact``, ``max_dev_overall_exact``: the same for the exact
      equations (``crossval_scenario(dynamics="exact")``; not timed);
      ``drake_tight_max_err``, ``scipy_tight_max_err``: each against the
      reference (DOP853 at ``reference_tolerance``).
    * ``timing`` {"1e-06": {...}, "1e-10": {...}}, per tolerance: for
      ``drake`` (the diagram), ``symbolic`` (compile_planar_loop) and
      each SciPy method (``rk45``, ``dop853``): ``<name>_s_min``,
      ``<name>_s_median`` (s), ``<name>_nfev``, ``<name>_max_err``
      (against the reference); the min-time ratios ``drake_over_scipy``
      (SciPy = RK45), ``drake_over_dop853``, ``symbolic_over_scipy``,
      ``symbolic_over_dop853``; and
      at matched error: ``matched_accuracy``, the loosest Drake accuracy
      (tolerance x MATCH_FACTORS) whose error is within RK45's,
      ``matched_s_min``, ``matched_max_err``, ``matched_over_scipy``
      (nan if none of MATCH_FACTORS gets there).
    * ``drake_over_scipy`` {tolerance: ratio}, a copy of the above.
    * ``drake_build_s``, ``symbolic_build_s`` (s): building the diagram and
      the compiled system once, not in the timings.

    ``quick`` shortens the horizon from 20 s to 1 s (CI).
    """
    if repeat < 1:
        raise ConfigError(f"planar_crossval.repeat: must be >= 1, got {repeat}")
    horizon = QUICK_HORIZON_S if quick else HORIZON_S
    t_eval = np.linspace(0.0, horizon, int(round(horizon / OUTPUT_PERIOD)) + 1)
    params, controller = crossval_scenario()
    x0 = crossval_initial_state()

    start = time.perf_counter()
    diagram = make_planar_diagram(params, controller)
    build_s = time.perf_counter() - start
    start = time.perf_counter()
    compiled = compile_planar_loop(params, controller)
    symbolic_build_s = time.perf_counter() - start

    reference, _ = simulate_scipy(params, controller, x0, t_eval, method=TIGHT_METHOD, tol=REFERENCE_TOLERANCE)
    drake_tight, _ = _drake_runner(diagram, x0, t_eval, scheme=DRAKE_SCHEME, accuracy=TIGHT_TOLERANCE)()
    scipy_tight, _ = simulate_scipy(params, controller, x0, t_eval, method=TIGHT_METHOD, tol=TIGHT_TOLERANCE)
    deviation = np.max(np.abs(drake_tight - scipy_tight), axis=0)
    exact_params, exact_controller = crossval_scenario(dynamics="exact")
    exact_drake, _ = simulate_drake(exact_params, exact_controller, x0, t_eval, accuracy=TIGHT_TOLERANCE)
    exact_scipy, _ = simulate_scipy(
        exact_params, exact_controller, x0, t_eval, method=TIGHT_METHOD, tol=TIGHT_TOLERANCE
    )
    deviation_exact = np.max(np.abs(exact_drake - exact_scipy), axis=0)

    timing = {
        f"{tol:.0e}": _timing_at(tol, params, controller, diagram, compiled, x0, t_eval, reference, repeat)
        for tol in TIMING_TOLERANCES
    }

    return dict(
        horizon_s=float(horizon),
        output_period_s=float(OUTPUT_PERIOD),
        tight_tolerance=float(TIGHT_TOLERANCE),
        reference_tolerance=float(REFERENCE_TOLERANCE),
        timing_tolerances=[float(t) for t in TIMING_TOLERANCES],
        repeat=int(repeat),
        k_v=float(controller.k_v),
        drake_scheme=DRAKE_SCHEME,
        scipy_tight_method=TIGHT_METHOD,
        scipy_methods=list(SCIPY_METHODS),
        max_dev={name: float(d) for name, d in zip(CROSSVAL_STATE_NAMES, deviation)},
        max_dev_overall=float(np.max(deviation)),
        max_dev_exact={name: float(d) for name, d in zip(CROSSVAL_STATE_NAMES, deviation_exact)},
        max_dev_overall_exact=float(np.max(deviation_exact)),
        drake_tight_max_err=_max_dev(drake_tight, reference),
        scipy_tight_max_err=_max_dev(scipy_tight, reference),
        drake_over_scipy={key: value["drake_over_scipy"] for key, value in timing.items()},
        drake_build_s=float(build_s),
        symbolic_build_s=float(symbolic_build_s),
        timing=timing,
    )


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(planar_crossval(quick="--quick" in sys.argv[1:]), indent=2))
