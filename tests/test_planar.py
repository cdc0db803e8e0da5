"""Tests of aerial_manip.physics.planar: the Section II planar helicopter + one-link
arm of Kondak et al. 2014.

The equations of motion are derived here independently (sympy, Lagrange's
equations with the arm joint a rheonomic constraint q_dot = u, checked
against Newton-Euler of the fuselage and the driven link) and compared with
both variants of the plant ("paper": u_dot = 0; "exact") and with the
paper's printed eqs. (1)-(3)."""

import dataclasses
import math

import numpy as np
import pytest
import sympy as sp
from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Expression
from pydrake.systems.primitives import Linearize
from scipy.integrate import quad

from aerial_manip.physics.planar import (
    COMPILED_OUTPUTS,
    PLANAR_DYNAMICS,
    PLANAR_STATE_NAMES,
    PlanarArmController,
    PlanarControllerParams,
    PlanarHelicopterArm,
    PlanarHelicopterController,
    PlanarParams,
    compile_planar_loop,
    hover_lift_force,
    kv_bound,
    make_planar_diagram,
    planar_accelerations,
    planar_motion,
    simulate_energy_flow,
    state_index,
)
from aerial_manip.studies.energy import kv_stability_limit

PARAMS = PlanarParams()
EXACT = PlanarParams(dynamics="exact")
N_STATES = len(PLANAR_STATE_NAMES)


# --------------------------------------------------------------------------
# Independent derivation (sympy).
# --------------------------------------------------------------------------


class Derivation:
    """Lagrange's equations of Fig. 2. Generalised coordinates x, y, theta,
    q; the link's point mass sits at p = (x + l sin(phi), y - l cos(phi)),
    phi = theta + q (straight down at phi = 0, like the paper's
    eqs. 1-2 and its 'q_d = -theta points down'). Generalised forces:
    the lift F along (-sin theta, cos theta) through the helicopter CoM
    gives Q_x = -F sin(theta), Q_y = F cos(theta); the rotor torque gives
    Q_theta = T; the joint torque tau (whatever realises q_dot = u) is
    Q_q. The q equation only fixes tau, so the motion is given by the
    x, y, theta equations with q_dot = u, q_ddot = u_dot.

    ``eom[i]`` is d/dt dL/d(qdot_i) - dL/dq_i - Q_i (= 0 on motions) in the
    symbols below; a_x, a_y, alpha are v_x_dot, v_y_dot, omega_dot."""

    def __init__(self):
        t = sp.Symbol("t")
        self.m_h, self.m_l, self.l, self.I_h, self.I_l, self.g = sp.symbols("m_h m_l l I_h I_l g", positive=True)
        (
            self.theta,
            self.q,
            self.v_x,
            self.v_y,
            self.omega,
            self.F,
            self.T,
            self.u,
            self.u_dot,
            self.a_x,
            self.a_y,
            self.alpha,
            self.tau,
        ) = sp.symbols("theta q v_x v_y omega F T u u_dot a_x a_y alpha tau", real=True)
        m_h, m_l, l, I_h, I_l, g = (self.m_h, self.m_l, self.l, self.I_h, self.I_l, self.g)
        X, Y, TH, Q = (sp.Function(n)(t) for n in ("X", "Y", "TH", "Q"))
        phi = TH + Q
        p_x = X + l * sp.sin(phi)
        p_y = Y - l * sp.cos(phi)
        kinetic = (
            sp.Rational(1, 2) * m_h * (X.diff(t) ** 2 + Y.diff(t) ** 2)
            + sp.Rational(1, 2) * I_h * TH.diff(t) ** 2
            + sp.Rational(1, 2) * I_l * phi.diff(t) ** 2
            + sp.Rational(1, 2) * m_l * (p_x.diff(t) ** 2 + p_y.diff(t) ** 2)
        )
        potential = m_h * g * Y + m_l * g * p_y
        lagrangian = kinetic - potential
        forces = {X: -self.F * sp.sin(TH), Y: self.F * sp.cos(TH), TH: self.T, Q: self.tau}
        to_symbols = {
            X.diff(t, 2): self.a_x,
            Y.diff(t, 2): self.a_y,
            TH.diff(t, 2): self.alpha,
            Q.diff(t, 2): self.u_dot,
            X.diff(t): self.v_x,
            Y.diff(t): self.v_y,
            TH.diff(t): self.omega,
            Q.diff(t): self.u,
            TH: self.theta,
            Q: self.q,
        }
        self.eom = []
        for coord in (X, Y, TH, Q):
            e = lagrangian.diff(coord.diff(t)).diff(t) - lagrangian.diff(coord) - forces[coord]
            self.eom.append(sp.expand(e.subs(to_symbols)))
        self.accelerations = (self.a_x, self.a_y, self.alpha)
        mass, bias = sp.linear_eq_to_matrix(self.eom[:3], self.accelerations)
        args = (self.theta, self.q, self.omega, self.F, self.T, self.u, self.u_dot, m_h, m_l, l, I_h, I_l, g)
        self._mass = sp.lambdify(args, mass, "numpy")
        self._bias = sp.lambdify(args, bias, "numpy")
        # The exact model: the joint acceleration u_dot = b + s alpha (the
        # arm's rate law differentiated) is a fourth unknown.
        self.b, self.s = sp.symbols("b s", real=True)
        unknowns = (self.a_x, self.a_y, self.alpha, self.u_dot)
        constraint = self.u_dot - self.b - self.s * self.alpha
        mass4, bias4 = sp.linear_eq_to_matrix(self.eom[:3] + [constraint], unknowns)
        args4 = (self.theta, self.q, self.omega, self.F, self.T, self.u, self.b, self.s, m_h, m_l, l, I_h, I_l, g)
        self._mass4 = sp.lambdify(args4, mass4, "numpy")
        self._bias4 = sp.lambdify(args4, bias4, "numpy")

    def solve(self, params, theta, q, omega, F, T, u, u_dot=0.0):
        """(v_x_dot, v_y_dot, omega_dot) from a numeric linear solve."""
        args = (
            theta,
            q,
            omega,
            F,
            T,
            u,
            u_dot,
            params.m_h,
            params.m_l,
            params.l,
            params.I_h_zz,
            params.I_l_zz,
            params.g,
        )
        return np.linalg.solve(
            np.array(self._mass(*args), dtype=float), np.array(self._bias(*args), dtype=float).ravel()
        )

    def solve_exact(self, params, theta, q, omega, F, T, u, b, s):
        """(v_x_dot, v_y_dot, omega_dot, u_dot) with u_dot = b + s omega_dot,
        from a numeric 4x4 solve."""
        args = (
            theta,
            q,
            omega,
            F,
            T,
            u,
            b,
            s,
            params.m_h,
            params.m_l,
            params.l,
            params.I_h_zz,
            params.I_l_zz,
            params.g,
        )
        return np.linalg.solve(
            np.array(self._mass4(*args), dtype=float), np.array(self._bias4(*args), dtype=float).ravel()
        )

    def newton_euler(self):
        """The x, y, theta equations from Newton-Euler of the two bodies, in
        the same symbols, as "0 = ..." residuals (for any u_dot).

        Link (point mass m_l at p, inertia I_l about p, angle phi): hinge
        force R from the fuselage at the hinge h = (x, y), gravity, joint
        torque tau from the fuselage: m_l p_ddot = R - m_l g e_y,
        I_l phi_ddot = tau + (h - p) x R. Fuselage: m_h h_ddot =
        F (-sin theta, cos theta) - R - m_h g e_y, I_h theta_ddot =
        T - tau (R acts at its centre of mass). Eliminating R and tau: the
        sum of the two force balances, and the sum of the two moment
        balances with R = m_l (p_ddot + g e_y)."""
        c = sp.cos(self.theta + self.q)
        s_ = sp.sin(self.theta + self.q)
        phi_dot = self.omega + self.u
        phi_ddot = self.alpha + self.u_dot
        # p = h + l (sin phi, -cos phi), differentiated twice.
        p_ddot = (
            self.a_x + self.l * (c * phi_ddot - s_ * phi_dot**2),
            self.a_y + self.l * (s_ * phi_ddot + c * phi_dot**2),
        )
        R = (self.m_l * p_ddot[0], self.m_l * (p_ddot[1] + self.g))
        h_minus_p = (-self.l * s_, self.l * c)
        moment = h_minus_p[0] * R[1] - h_minus_p[1] * R[0]
        return [
            self.m_h * self.a_x + R[0] + self.F * sp.sin(self.theta),
            self.m_h * self.a_y + R[1] - self.F * sp.cos(self.theta) + self.m_h * self.g,
            self.I_h * self.alpha + self.I_l * phi_ddot - moment - self.T,
        ]

    # The paper's eqs. (1)-(3) as printed, as "0 = ..." right-hand sides.
    def paper_eq1(self):
        c, phi, r = self.m_l * self.l, self.theta + self.q, self.omega + self.u
        return (
            -c * sp.cos(phi) * self.alpha
            + c * sp.sin(phi) * r**2
            - self.F * sp.sin(self.theta)
            - (self.m_h + self.m_l) * self.a_x
        )

    def paper_eq2(self):
        c, phi, r = self.m_l * self.l, self.theta + self.q, self.omega + self.u
        M = self.m_h + self.m_l
        return (
            -c * sp.sin(phi) * self.alpha
            - c * sp.cos(phi) * r**2
            + self.F * sp.cos(self.theta)
            - M * self.a_y
            - self.g * M
        )

    def paper_eq3_printed(self):
        return self._eq3(vy_term_factor=self.g)

    def paper_eq3_corrected(self):
        return self._eq3(vy_term_factor=1)

    def _eq3(self, vy_term_factor):
        c, phi = self.m_l * self.l, self.theta + self.q
        J = self.I_h + self.I_l + self.m_l * self.l**2
        return (
            -c * self.g * sp.sin(phi)
            - c * sp.cos(phi) * self.a_x
            - c * vy_term_factor * sp.sin(phi) * self.a_y
            + self.T
            - J * self.alpha
        )


@pytest.fixture(scope="module")
def derivation():
    return Derivation()


def random_points(n, seed):
    """n random (state, F, T, u) tuples; state in PLANAR_STATE_NAMES order."""
    rng = np.random.default_rng(seed)
    points = []
    for _ in range(n):
        state = np.concatenate(
            [
                rng.uniform(-5.0, 5.0, 2),  # x, y, m
                rng.uniform(-1.2, 1.2, 2),  # theta, q, rad
                rng.uniform(-3.0, 3.0, 2),  # v_x, v_y, m/s
                rng.uniform(-2.0, 2.0, 1),  # omega, rad/s
            ]
        )
        F = hover_lift_force(PARAMS) * rng.uniform(0.6, 1.4)  # N
        T = rng.uniform(-80.0, 80.0)  # N m
        u = rng.uniform(-2.0, 2.0)  # rad/s
        points.append((state, F, T, u))
    return points


def plant_context(plant, state, F, T, u, b=None, s=None):
    """The plant's context at ``state`` with its inputs fixed; ``b``, ``s``
    (the joint acceleration's bias and gain) only for the exact plant."""
    context = plant.CreateDefaultContext()
    context.SetContinuousState(state)
    plant.GetInputPort("lift_force").FixValue(context, [F])
    plant.GetInputPort("torque").FixValue(context, [T])
    plant.GetInputPort("arm_rate").FixValue(context, [u])
    if b is not None:
        plant.GetInputPort("arm_acceleration_bias").FixValue(context, [b])
        plant.GetInputPort("arm_acceleration_gain").FixValue(context, [s])
    return context


def random_exact_points(n, seed):
    """random_points plus the joint acceleration's bias b (rad/s^2) and
    gain s (unitless; the controller gives 0 or -1)."""
    rng = np.random.default_rng(seed + 100)
    return [
        (state, F, T, u, rng.uniform(-5.0, 5.0), rng.uniform(-1.5, 0.5)) for state, F, T, u in random_points(n, seed)
    ]


# --------------------------------------------------------------------------
# Contract tests.
# --------------------------------------------------------------------------


def test_plant_ports_and_state_by_name():
    plant = PlanarHelicopterArm(PARAMS)
    for name in ("lift_force", "torque", "arm_rate"):
        assert plant.GetInputPort(name).size() == 1
    assert plant.GetOutputPort("state").size() == N_STATES
    assert plant.GetOutputPort("interaction_force").size() == 1
    assert plant.GetOutputPort("power").size() == 1
    assert plant.num_input_ports() == 3
    assert plant.num_output_ports() == 3
    exact = PlanarHelicopterArm(EXACT)
    for name in ("lift_force", "torque", "arm_rate", "arm_acceleration_bias", "arm_acceleration_gain"):
        assert exact.GetInputPort(name).size() == 1
    assert exact.num_input_ports() == 5
    assert exact.num_output_ports() == 3
    assert not plant.HasInputPort("arm_acceleration_bias")
    context = plant.CreateDefaultContext()
    assert context.num_continuous_states() == N_STATES
    assert context.num_discrete_state_groups() == 0
    assert PLANAR_STATE_NAMES == ("x", "y", "theta", "q", "v_x", "v_y", "omega")
    assert state_index("omega") == 6
    with pytest.raises(ValueError, match="unknown planar state 'phi'"):
        state_index("phi")


def test_controller_ports_by_name():
    heli = PlanarHelicopterController(PARAMS, PlanarControllerParams())
    assert heli.GetInputPort("state").size() == N_STATES
    for name in ("lift_force", "torque", "desired_attitude"):
        assert heli.GetOutputPort(name).size() == 1
    assert heli.CreateDefaultContext().num_continuous_states() == 0
    arm = PlanarArmController(PlanarControllerParams())
    assert arm.GetInputPort("state").size() == N_STATES
    for name in ("arm_rate", "arm_acceleration_bias", "arm_acceleration_gain"):
        assert arm.GetOutputPort(name).size() == 1
    assert arm.num_output_ports() == 3
    assert arm.CreateDefaultContext().num_continuous_states() == 0


def test_diagram_names_and_exported_ports():
    diagram = make_planar_diagram(PARAMS, PlanarControllerParams())
    assert diagram.get_name() == "planar_helicopter_arm"
    for name in ("planar.plant", "planar.helicopter_controller", "planar.arm_controller", "planar.energy"):
        assert diagram.HasSubsystemNamed(name)
    sizes = {
        "state": N_STATES,
        "interaction_force": 1,
        "power": 1,
        "energy": 1,
        "lift_force": 1,
        "torque": 1,
        "desired_attitude": 1,
        "arm_rate": 1,
    }
    for name, size in sizes.items():
        assert diagram.GetOutputPort(name).size() == size
    assert diagram.num_input_ports() == 0
    # Plant states + H.
    assert diagram.CreateDefaultContext().num_continuous_states() == (N_STATES + 1)


def test_scalar_conversion():
    systems = [
        PlanarHelicopterArm(PARAMS),
        PlanarHelicopterArm(EXACT),
        PlanarHelicopterController(PARAMS, PlanarControllerParams()),
        PlanarArmController(PlanarControllerParams()),
        PlanarArmController(PlanarControllerParams(arm_mode="hold")),
        make_planar_diagram(PARAMS, PlanarControllerParams()),
        make_planar_diagram(EXACT, PlanarControllerParams()),
    ]
    for system in systems:
        assert system.ToAutoDiffXdMaybe() is not None
        assert system.ToSymbolicMaybe() is not None


@pytest.mark.parametrize("dynamics", PLANAR_DYNAMICS)
def test_symbolic_and_autodiff_derivatives_equal_float(dynamics):
    params = PlanarParams(dynamics=dynamics)
    plant = PlanarHelicopterArm(params)
    ((state, F, T, u, b, s),) = random_exact_points(1, seed=3)
    inputs = [("lift_force", F), ("torque", T), ("arm_rate", u)]
    if dynamics == "exact":
        inputs += [("arm_acceleration_bias", b), ("arm_acceleration_gain", s)]
    else:
        b = s = None
    expected = plant.EvalTimeDerivatives(plant_context(plant, state, F, T, u, b, s)).CopyToVector()

    sym = plant.ToSymbolic()
    sym_context = sym.CreateDefaultContext()
    sym_context.SetContinuousState([Expression(v) for v in state])
    for name, value in inputs:
        sym.GetInputPort(name).FixValue(sym_context, [Expression(value)])
    derivs = sym.EvalTimeDerivatives(sym_context).CopyToVector()
    np.testing.assert_allclose([d.Evaluate() for d in derivs], expected, rtol=1e-12, atol=1e-12)

    ad = plant.ToAutoDiffXd()
    ad_context = ad.CreateDefaultContext()
    ad_context.SetContinuousState([AutoDiffXd(v, [1.0]) for v in state])
    for name, value in inputs:
        ad.GetInputPort(name).FixValue(ad_context, [AutoDiffXd(value)])
    derivs = ad.EvalTimeDerivatives(ad_context).CopyToVector()
    np.testing.assert_allclose([d.value() for d in derivs], expected, rtol=1e-12, atol=1e-12)


# --------------------------------------------------------------------------
# Plant versus the independent derivation, and versus the paper.
# --------------------------------------------------------------------------


def test_derivatives_match_lagrangian_at_random_states(derivation):
    plant = PlanarHelicopterArm(PARAMS)
    for state, F, T, u in random_points(20, seed=0):
        derivs = plant.EvalTimeDerivatives(plant_context(plant, state, F, T, u)).CopyToVector()
        _, _, theta, q, v_x, v_y, omega = state
        expected_acc = derivation.solve(PARAMS, theta, q, omega, F, T, u)
        expected = np.concatenate([[v_x, v_y, omega, u], expected_acc])
        np.testing.assert_allclose(derivs, expected, rtol=1e-9, atol=1e-9)


def test_lagrange_equals_newton_euler(derivation):
    """The Lagrange equations (any u_dot) are Newton-Euler's of the fuselage
    and the driven link with the hinge force and joint torque eliminated."""
    d = derivation
    for lagrange, newton_euler in zip(d.eom[:3], d.newton_euler()):
        assert sp.simplify(sp.expand(lagrange - newton_euler)) == 0


def test_exact_derivatives_match_lagrangian_at_random_states(derivation):
    """The exact plant against the 4x4 solve of the Lagrange equations with
    u_dot = b + s omega_dot, and its F_int = M v_x_dot + F sin(theta) =
    f1 (with the link's absolute acceleration omega_dot + u_dot) + f2."""
    plant = PlanarHelicopterArm(EXACT)
    p = EXACT
    c = p.m_l * p.l
    for state, F, T, u, b, s in random_exact_points(20, seed=4):
        context = plant_context(plant, state, F, T, u, b, s)
        derivs = plant.EvalTimeDerivatives(context).CopyToVector()
        _, _, theta, q, v_x, v_y, omega = state
        a_x, a_y, alpha, u_dot = derivation.solve_exact(p, theta, q, omega, F, T, u, b, s)
        np.testing.assert_allclose(derivs, [v_x, v_y, omega, u, a_x, a_y, alpha], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(planar_motion(p, theta, q, omega, F, T, u, b, s)[3], u_dot, rtol=1e-9, atol=1e-9)
        f_int = plant.GetOutputPort("interaction_force").Eval(context)[0]
        np.testing.assert_allclose(f_int, p.m_total * a_x + F * math.sin(theta), rtol=1e-9, atol=1e-9)
        phi = theta + q
        np.testing.assert_allclose(
            f_int, -c * math.cos(phi) * (alpha + u_dot) + c * math.sin(phi) * (omega + u) ** 2, rtol=1e-9, atol=1e-9
        )
        np.testing.assert_allclose(plant.GetOutputPort("power").Eval(context)[0], f_int * v_x, rtol=1e-12, atol=1e-12)


def test_exact_plant_with_zero_joint_acceleration_is_the_paper_plant():
    paper, exact = PlanarHelicopterArm(PARAMS), PlanarHelicopterArm(EXACT)
    for state, F, T, u in random_points(10, seed=5):
        contexts = (plant_context(paper, state, F, T, u), plant_context(exact, state, F, T, u, 0.0, 0.0))
        for port in ("interaction_force", "power"):
            np.testing.assert_allclose(
                exact.GetOutputPort(port).Eval(contexts[1]),
                paper.GetOutputPort(port).Eval(contexts[0]),
                rtol=1e-12,
                atol=1e-12,
            )
        np.testing.assert_allclose(
            exact.EvalTimeDerivatives(contexts[1]).CopyToVector(),
            paper.EvalTimeDerivatives(contexts[0]).CopyToVector(),
            rtol=1e-12,
            atol=1e-12,
        )


def closed_loop_at(params, controller, x):
    """(derivatives, F_int, arm outputs (u, b, s)) of make_planar_diagram at
    the 8-state x (plant state, H)."""
    diagram = make_planar_diagram(params, controller)
    context = diagram.CreateDefaultContext()
    context.SetContinuousState(x)
    arm = diagram.GetSubsystemByName("planar.arm_controller")
    arm_context = arm.GetMyContextFromRoot(context)
    outputs = [
        arm.GetOutputPort(name).Eval(arm_context)[0]
        for name in ("arm_rate", "arm_acceleration_bias", "arm_acceleration_gain")
    ]
    return (
        diagram.EvalTimeDerivatives(context).CopyToVector(),
        diagram.GetOutputPort("interaction_force").Eval(context)[0],
        outputs,
    )


def random_loop_states(n, seed):
    rng = np.random.default_rng(seed)
    return [np.r_[rng.normal(0.0, 0.4, N_STATES), rng.normal()] for _ in range(n)]


def test_the_models_agree_when_holding_and_differ_pointing_down():
    """Arm held (u = 0, u_dot = 0): the paper's equations are exact, the two
    closed loops have the same derivatives. Pointing down (u_dot =
    -k_arm (omega + u) - omega_dot != 0) they do not."""
    hold = PlanarControllerParams(arm_mode="hold")
    point_down = PlanarControllerParams()
    largest = 0.0
    for x in random_loop_states(10, seed=6):
        paper, f_paper, _ = closed_loop_at(PARAMS, hold, x)
        exact, f_exact, _ = closed_loop_at(EXACT, hold, x)
        np.testing.assert_allclose(exact, paper, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(f_exact, f_paper, rtol=1e-12, atol=1e-12)
        paper, _, _ = closed_loop_at(PARAMS, point_down, x)
        exact, _, _ = closed_loop_at(EXACT, point_down, x)
        largest = max(largest, np.max(np.abs(exact - paper)))
    assert largest > 1.0  # rad/s^2 or m/s^2: different equations


@pytest.mark.parametrize(
    "controller",
    [
        PlanarControllerParams(),
        PlanarControllerParams(arm_rate_feedforward=False),
        PlanarControllerParams(arm_mode="hold"),
    ],
    ids=["point_down", "no_feedforward", "hold"],
)
def test_arm_acceleration_is_the_time_derivative_of_the_arm_rate(controller):
    """The exact loop's joint acceleration b + s omega_dot is d/dt of the
    arm's rate command u(x) along the closed loop's own motion (central
    difference of u along x_dot; u is linear in x, so the difference is
    exact up to rounding)."""
    diagram = make_planar_diagram(EXACT, controller)
    context = diagram.CreateDefaultContext()
    arm_rate = diagram.GetOutputPort("arm_rate")
    step = 1e-6  # s
    for x in random_loop_states(5, seed=7):
        x_dot, _, (u, b, s) = closed_loop_at(EXACT, controller, x)
        rates = []
        for sign in (1.0, -1.0):
            context.SetContinuousState(x + sign * step * x_dot)
            rates.append(arm_rate.Eval(context)[0])
        u_dot = (rates[0] - rates[1]) / (2.0 * step)
        omega_dot = x_dot[state_index("omega")]
        np.testing.assert_allclose(b + s * omega_dot, u_dot, rtol=1e-7, atol=1e-7)
        assert x_dot[state_index("q")] == u


def test_exact_interaction_force_vanishes_with_the_link_held_down():
    """Point-down arm with the rate feed-forward, link straight down
    (phi = theta + q = 0): the arm holds phi_dot = -k_arm phi = 0, the link
    moves with the hinge, and the exact F_int (so the power and H_dot) is
    zero at any state, while the paper's f1 = -l m_l omega_dot is not. From
    hover with v_x(0) = 1 m/s, phi stays 0 and so do F_int and H."""
    controller = PlanarControllerParams(k_v=7.6)
    largest_paper = 0.0
    for x in random_loop_states(10, seed=8):
        x[state_index("q")] = -x[state_index("theta")]
        exact, f_exact, _ = closed_loop_at(EXACT, controller, x)
        _, f_paper, _ = closed_loop_at(PARAMS, controller, x)
        np.testing.assert_allclose(f_exact, 0.0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(exact[-1], 0.0, rtol=0, atol=1e-12)
        largest_paper = max(largest_paper, abs(f_paper))
    assert largest_paper > 10.0  # N
    x0 = np.zeros(N_STATES)
    x0[state_index("v_x")] = 1.0  # m/s
    run = simulate_energy_flow(EXACT, controller, x0, 5.0)
    assert run.dynamics == "exact"
    phi = run.state("theta") + run.state("q")
    np.testing.assert_allclose(phi, 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(run.interaction_force, 0.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.energy, 0.0, rtol=0, atol=1e-9)
    assert np.max(np.abs(run.state("theta"))) > 0.1  # rad: it did manoeuvre


def test_exact_linear_stability_limit_on_k_v():
    """Exact model, point-down arm, at hover: phi decouples (phi_dot =
    -k_arm phi) and with phi = 0, M v_x_dot = -F sin(theta) ~ -M g theta
    and I_h omega_dot = T + (c/M) F sin(theta) ~ T + m_l l g theta (the
    joint torque that keeps the link vertical while the hinge accelerates).
    With the cascade T = I_h k_omega (k_theta (k_v v_x / g - theta) -
    omega): s^3 + k_omega s^2 + (k_omega k_theta - m_l l g / I_h) s +
    k_omega k_theta k_v, stable iff k_v < k_omega - m_l l g / (I_h
    k_theta) (Routh-Hurwitz) = 14.69 1/s, against 16.98 1/s for the
    paper's equations."""
    c = PlanarControllerParams()
    p = EXACT
    expected = c.k_omega - p.m_l * p.l * p.g / (p.I_h_zz * c.k_theta)
    np.testing.assert_allclose(expected, 14.692, rtol=0, atol=1e-3)
    np.testing.assert_allclose(kv_stability_limit(p, c), expected, rtol=1e-5, atol=0)


def test_paper_eqs_1_2_hold_and_eq3_has_a_misprint(derivation):
    """Symbolically: with u_dot = 0, eqs. (1) and (2) are (minus) the
    Lagrange equations for x and y exactly; eq. (3) is only after its
    v_y_dot term loses the factor g."""
    d = derivation
    at_rest_rate = {d.u_dot: 0}
    eom = [e.subs(at_rest_rate) for e in d.eom]
    assert sp.simplify(eom[0] + d.paper_eq1()) == 0
    assert sp.simplify(eom[1] + d.paper_eq2()) == 0
    assert sp.simplify(eom[2] + d.paper_eq3_corrected()) == 0
    difference = sp.simplify(d.paper_eq3_printed() - d.paper_eq3_corrected())
    expected = -(d.g - 1) * d.m_l * d.l * sp.sin(d.theta + d.q) * d.a_y
    assert sp.simplify(difference - expected) == 0
    # The sign of the gravity term in (3) is right: -l m_l g sin(theta+q)
    # restores the link towards hanging down; and (3) rightly has no
    # (omega + u)^2 term: it cancels in the theta equation.
    theta_eq = sp.expand(-eom[2])
    assert theta_eq.coeff(d.g) == -d.l * d.m_l * sp.sin(d.theta + d.q)
    assert sp.expand(theta_eq).coeff(d.omega, 2) == 0
    assert sp.expand(theta_eq).coeff(d.u, 2) == 0


def test_printed_eq3_fails_and_corrected_eq3_holds_numerically(derivation):
    d = derivation
    symbols = (d.theta, d.q, d.omega, d.F, d.T, d.u, d.a_x, d.a_y, d.alpha, d.m_h, d.m_l, d.l, d.I_h, d.I_l, d.g)
    residuals = {
        name: sp.lambdify(symbols, expr, "numpy")
        for name, expr in (
            ("eq1", d.paper_eq1()),
            ("eq2", d.paper_eq2()),
            ("eq3_printed", d.paper_eq3_printed()),
            ("eq3_corrected", d.paper_eq3_corrected()),
        )
    }
    p = PARAMS
    for state, F, T, u in random_points(20, seed=1):
        theta, q, omega = state[2], state[3], state[6]
        acc = planar_accelerations(p, theta, q, omega, F, T, u)
        args = (theta, q, omega, F, T, u, *acc, p.m_h, p.m_l, p.l, p.I_h_zz, p.I_l_zz, p.g)
        for name in ("eq1", "eq2", "eq3_corrected"):
            np.testing.assert_allclose(residuals[name](*args), 0.0, rtol=0, atol=1e-9)
        printed = residuals["eq3_printed"](*args)
        np.testing.assert_allclose(
            printed, -(p.g - 1) * p.m_l * p.l * math.sin(theta + q) * acc[1], rtol=1e-9, atol=1e-9
        )
        assert abs(printed) > 1e-3  # N m: clearly violated


def test_printed_eq3_is_dimensionally_inconsistent(derivation):
    """Scale every length by lam (l, g, accelerations, forces, torques and
    inertias accordingly). A consistent equation has every term scale alike
    (lam for (1)-(2), forces; lam^2 for (3), torques). The printed (3)'s
    v_y_dot term scales as lam^3: 'l m_l g sin(theta+q) v_y_dot' has the
    unit kg m^3/s^4, not N m."""
    d = derivation
    lam = sp.Symbol("lam", positive=True)
    scale = {
        d.l: lam * d.l,
        d.g: lam * d.g,
        d.a_x: lam * d.a_x,
        d.a_y: lam * d.a_y,
        d.F: lam * d.F,
        d.T: lam**2 * d.T,
        d.I_h: lam**2 * d.I_h,
        d.I_l: lam**2 * d.I_l,
    }

    def term_scalings(expr):
        return {sp.simplify(term.subs(scale, simultaneous=True) / term) for term in sp.Add.make_args(sp.expand(expr))}

    assert term_scalings(d.paper_eq1()) == {lam}
    assert term_scalings(d.paper_eq2()) == {lam}
    assert term_scalings(d.paper_eq3_corrected()) == {lam**2}
    assert term_scalings(d.paper_eq3_printed()) == {lam**2, lam**3}


def test_exact_constraint_dynamics_need_u_dot(derivation):
    """The paper's (1)-(3) (and the plant) take u_dot = 0. With a varying
    rate command the exact equations carry the link's *absolute* angular
    acceleration omega_dot + u_dot in f1 and in (3). For the ideal arm
    that holds the link straight down (phi = 0, u = -omega, u_dot =
    -omega_dot) the exact F_int = M v_x_dot + F sin(theta) is identically
    zero, while the paper's f1 = -l m_l omega_dot is not."""
    d = derivation
    c, phi = d.m_l * d.l, d.theta + d.q
    extra = [sp.expand(e - e.subs(d.u_dot, 0)) for e in d.eom[:3]]
    assert sp.simplify(extra[0] - c * sp.cos(phi) * d.u_dot) == 0
    assert sp.simplify(extra[1] - c * sp.sin(phi) * d.u_dot) == 0
    assert sp.simplify(extra[2] - (d.I_l + d.m_l * d.l**2) * d.u_dot) == 0
    held_down = {d.q: -d.theta, d.u: -d.omega, d.u_dot: -d.alpha}
    M = d.m_h + d.m_l
    exact_f_int = sp.solve(d.eom[0].subs(held_down), d.a_x)[0] * M + (d.F * sp.sin(d.theta))
    assert sp.simplify(exact_f_int) == 0

    plant = PlanarHelicopterArm(PARAMS)
    theta, omega, T = 0.2, 0.3, 40.0  # rad, rad/s, N m
    state = np.array([0.0, 0.0, theta, -theta, 0.5, 0.0, omega])
    context = plant_context(plant, state, hover_lift_force(PARAMS), T, -omega)
    omega_dot = plant.EvalTimeDerivatives(context).CopyToVector()[6]
    f_int = plant.GetOutputPort("interaction_force").Eval(context)[0]
    np.testing.assert_allclose(f_int, -PARAMS.m_l * PARAMS.l * omega_dot, rtol=1e-12, atol=1e-12)
    assert abs(f_int) > 1.0  # N


def test_interaction_force_and_power_definitions():
    plant = PlanarHelicopterArm(PARAMS)
    p = PARAMS
    for state, F, T, u in random_points(5, seed=2):
        context = plant_context(plant, state, F, T, u)
        derivs = plant.EvalTimeDerivatives(context).CopyToVector()
        theta, q, v_x, omega = state[2], state[3], state[4], state[6]
        c, phi = p.m_l * p.l, theta + q
        f1 = -c * math.cos(phi) * derivs[6]
        f2 = c * math.sin(phi) * (omega + u) ** 2
        f_int = plant.GetOutputPort("interaction_force").Eval(context)[0]
        np.testing.assert_allclose(f_int, f1 + f2, rtol=1e-12, atol=1e-12)
        # Equivalently: the departure from a point-mass helicopter of the
        # total mass, eq. (1) against eq. (4).
        np.testing.assert_allclose(f_int, p.m_total * derivs[4] + F * math.sin(theta), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(plant.GetOutputPort("power").Eval(context)[0], f_int * v_x, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(plant.GetOutputPort("state").Eval(context), state, rtol=0, atol=0)


# --------------------------------------------------------------------------
# Equilibrium and linearisation.
# --------------------------------------------------------------------------


def test_hover_is_an_equilibrium():
    plant = PlanarHelicopterArm(PARAMS)
    for x, y in ((0.0, 0.0), (-3.0, 12.0)):  # m
        state = np.array([x, y, 0.0, 0.0, 0.0, 0.0, 0.0])
        context = plant_context(plant, state, hover_lift_force(PARAMS), 0.0, 0.0)
        np.testing.assert_allclose(
            plant.EvalTimeDerivatives(context).CopyToVector(), np.zeros(N_STATES), rtol=0, atol=1e-12
        )
        assert plant.GetOutputPort("interaction_force").Eval(context)[0] == 0
    diagram = make_planar_diagram(PARAMS, PlanarControllerParams())
    context = diagram.CreateDefaultContext()
    np.testing.assert_allclose(
        diagram.EvalTimeDerivatives(context).CopyToVector(), np.zeros(N_STATES + 1), rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(
        diagram.GetOutputPort("lift_force").Eval(context), [hover_lift_force(PARAMS)], rtol=1e-12, atol=0
    )


def closed_loop_eigenvalues(controller_params):
    diagram = make_planar_diagram(PARAMS, controller_params)
    return np.linalg.eigvals(Linearize(diagram, diagram.CreateDefaultContext()).A())


def test_hover_linearisation_eigenvalues():
    # k_p = 0 (the paper's loop): x and H are pure integrators -> two zero
    # eigenvalues; everything else is strictly stable.
    eig = closed_loop_eigenvalues(PlanarControllerParams())
    zero = np.abs(eig) < 1e-9
    assert np.count_nonzero(zero) == 2
    assert np.all(eig[~zero].real < -0.4)
    # Altitude: s^2 + k_v_alt s + k_p_alt = (s + 0.5)^2, a defective double
    # root (numerically split by ~sqrt(eps)); the arm's point-down loop is
    # decoupled at -k_arm.
    np.testing.assert_allclose(np.min(np.abs(eig[~zero] + 0.5)), 0.0, rtol=0, atol=1e-6)
    np.testing.assert_allclose(np.min(np.abs(eig[~zero] + 20.0)), 0.0, rtol=0, atol=1e-9)
    # With a position gain only H's integrator remains marginal.
    eig = closed_loop_eigenvalues(PlanarControllerParams(k_p=0.1))
    assert np.count_nonzero(np.abs(eig) < 1e-9) == 1


def test_linearisation_matches_central_differences():
    diagram = make_planar_diagram(PARAMS, PlanarControllerParams(k_p=0.1))
    context = diagram.CreateDefaultContext()
    A = Linearize(diagram, context).A()
    x0 = context.get_continuous_state_vector().CopyToVector()
    step = 1e-5  # state units
    A_fd = np.zeros_like(A)
    for i in range(x0.size):
        columns = []
        for sign in (1.0, -1.0):
            x = x0.copy()
            x[i] += sign * step
            context.SetContinuousState(x)
            columns.append(diagram.EvalTimeDerivatives(context).CopyToVector())
        A_fd[:, i] = (columns[0] - columns[1]) / (2.0 * step)
    np.testing.assert_allclose(A, A_fd, rtol=1e-6, atol=1e-6)


def is_stable(params, controller_params):
    diagram = make_planar_diagram(params, controller_params)
    eig = np.linalg.eigvals(Linearize(diagram, diagram.CreateDefaultContext()).A())
    return bool(np.all(eig[np.abs(eig) > 1e-9].real < 0.0))


def test_helicopter_alone_is_stable_iff_k_v_below_k_omega():
    """Without the arm the hover loop's x-part is
    s^3 + k_omega s^2 + k_omega k_theta s + k_omega k_theta k_v (v_x_dot =
    -g theta, theta_d = k_v v_x / g); Routh-Hurwitz: stable iff
    k_v < k_omega, for any v_max."""
    bare = PlanarParams(m_h=120.0, m_l=1e-9, I_l_zz=1e-9)
    k_omega = PlanarControllerParams().k_omega
    assert is_stable(bare, PlanarControllerParams(k_v=0.99 * k_omega))
    assert not is_stable(bare, PlanarControllerParams(k_v=1.01 * k_omega))


def test_linear_stability_limit_on_k_v():
    """With the default attitude gains the closed loop loses stability at
    k_v ~ 17 1/s (a Hopf pair near 6.8 rad/s), whatever v_max: the
    linearisation knows no v_max. Eq. (10) with v_max = 1 m/s gives
    6.94 1/s, inside the stable range."""

    def stable(k_v):
        return is_stable(PARAMS, PlanarControllerParams(k_v=k_v))

    lo, hi = 1.0, 40.0  # 1/s
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    np.testing.assert_allclose(lo, 16.98, rtol=0, atol=0.01)
    assert kv_bound(PARAMS.g, 1.0) < lo


# --------------------------------------------------------------------------
# Eq. (9)-(10): the paper's idealised analysis, checked symbolically.
# --------------------------------------------------------------------------


def test_paper_ideal_analysis_eq9_and_the_meaning_of_eq10():
    """Along the paper's ideal loop (v_x_dot = -k_v v_x, theta equal to the
    eq. (4)-(5) attitude theta = k_v v_x / sqrt(k_v^2 v_x^2 + g^2)):
    * the printed theta has the wrong sign and the printed omega has a sign
      slip in its second term; with the correct theta,
      omega = -g^2 k_v^2 v_x / (g^2 + k_v^2 v_x^2)^(3/2);
    * omega_dot v_x equals the printed 'derivative' of eq. (9) exactly, so
      eq. (10) is the condition that omega_dot v_x > 0 for |v_x| < v_max;
    * int_0^oo omega_dot v_x dt is finite for every k_v > 0, also above
      eq. (10)'s bound: (10) fixes the sign of the integrand, it is not
      needed for the bound of H."""
    k, g, v = sp.symbols("k_v g v_x", positive=True)
    s = g**2 + k**2 * v**2
    theta = k * v / sp.sqrt(s)  # = arcsin(-v_x_dot / sqrt(...)), v_x_dot=-kv
    v_dot = -k * v

    def ddt(expr):
        return sp.diff(expr, v) * v_dot

    printed_theta = -k * v / sp.sqrt(s)
    assert sp.simplify(printed_theta + theta) == 0  # opposite sign
    omega = ddt(theta)
    assert sp.simplify(omega + g**2 * k**2 * v / s ** sp.Rational(3, 2)) == 0
    printed_omega = k**3 * v**2 * v_dot / s ** sp.Rational(3, 2) + k * v_dot / sp.sqrt(s)
    assert sp.simplify(printed_omega - omega) != 0
    assert sp.simplify(printed_omega + ddt(printed_theta)) != 0
    omega_dot_v = sp.simplify(ddt(omega) * v)
    printed_derivative = g**2 * k**3 * v**2 * (g**2 - 2 * k**2 * v**2) / s ** sp.Rational(5, 2)
    assert sp.simplify(omega_dot_v - printed_derivative) == 0

    integrand = sp.lambdify((k, g, v), omega_dot_v, "math")
    g_val, v_max = 9.81, 1.0  # m/s^2, m/s
    bound = kv_bound(g_val, v_max)
    np.testing.assert_allclose(bound, 6.936717523440031, rtol=1e-12, atol=0)
    for factor in (0.5, 2.0, 10.0):
        k_v = factor * bound

        def f(time):
            return integrand(k_v, g_val, v_max * math.exp(-k_v * time))

        samples = [f(time) for time in np.linspace(0.0, 5.0, 501)]
        changes_sign = min(samples) < 0.0 < max(samples)
        assert changes_sign == (factor > 1.0)
        value, error = quad(f, 0.0, np.inf, limit=200)
        assert math.isfinite(value) and error < 1e-6
        assert abs(value) < 10.0  # m/s^3 ... finite for every k_v


# --------------------------------------------------------------------------
# Energy flow H (eq. 7) in the closed-loop model.
# --------------------------------------------------------------------------


def first_and_second_half_max_abs(result):
    half = len(result.energy) // 2
    return (np.max(np.abs(result.energy[:half])), np.max(np.abs(result.energy[half:])))


@pytest.mark.parametrize("factor, arm_mode", [(0.5, "point_down"), (1.5, "point_down"), (1.5, "hold")])
def test_energy_converges_below_and_above_eq10_bound(factor, arm_mode):
    """v_max = v_x(0) = 1 m/s, so eq. (10) bounds k_v by 6.94 1/s. The
    model's H settles both at 0.5x (3.47 1/s) and at 1.5x (10.4 1/s) the
    bound, also with the arm held (u = 0, where the u_dot = 0 equations
    are exact): what bounds H is the closed loop's stability, not (10)."""
    v_max = 1.0  # m/s
    k_v = factor * kv_bound(PARAMS.g, v_max)
    x0 = np.zeros(N_STATES)
    x0[state_index("v_x")] = v_max
    result = simulate_energy_flow(
        PARAMS, PlanarControllerParams(k_v=k_v, arm_mode=arm_mode), x0, 8.0, accuracy=1e-6, log_period=0.02
    )
    assert result.v_max == v_max
    np.testing.assert_allclose(result.k_v_bound, 6.936717523440031, rtol=1e-12, atol=0)
    first, second = first_and_second_half_max_abs(result)
    assert first > 1.0  # J: a real transient energy exchange
    assert second < 0.15 * first
    np.testing.assert_allclose(result.time[-1], 8.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.state("v_x")[-1], 0.0, rtol=0, atol=2e-2)  # m/s
    # H is the integral of the logged power (trapezoid, 20 ms samples).
    trapezoid = np.concatenate([[0.0], np.cumsum(0.5 * (result.power[1:] + result.power[:-1]) * np.diff(result.time))])
    np.testing.assert_allclose(result.energy, trapezoid, rtol=0, atol=0.05 * first)


def test_energy_grows_beyond_the_stability_limit():
    """k_v = 25 1/s, above the linear limit ~17 1/s: even from 1 cm/s the
    oscillation and with it |H| grow."""
    x0 = np.zeros(N_STATES)
    x0[state_index("v_x")] = 0.01  # m/s
    result = simulate_energy_flow(PARAMS, PlanarControllerParams(k_v=25.0), x0, 8.0, accuracy=1e-6, log_period=0.02)
    first, second = first_and_second_half_max_abs(result)
    assert second > 3.0 * first


# --------------------------------------------------------------------------
# Parameters.
# --------------------------------------------------------------------------


@pytest.mark.parametrize("field", ["m_h", "m_l", "l", "I_h_zz", "I_l_zz", "g"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
def test_bad_plant_params_raise(field, value):
    with pytest.raises(ValueError, match=f"PlanarParams.{field}: must be"):
        PlanarParams(**{field: value})


@pytest.mark.parametrize(
    "field, value",
    [
        ("k_v", 0.0),
        ("k_v", -0.5),
        ("k_v_alt", 0.0),
        ("k_theta", -1.0),
        ("k_omega", 0.0),
        ("k_arm", float("inf")),
        ("k_p", -0.1),
        ("k_p_alt", -1.0),
        ("x_ref", float("nan")),
    ],
)
def test_bad_controller_params_raise(field, value):
    with pytest.raises(ValueError, match=f"PlanarControllerParams.{field}: must be"):
        PlanarControllerParams(**{field: value})


def test_bad_arm_mode_and_unknown_keys_raise():
    with pytest.raises(ValueError, match="arm_mode: must be one of"):
        PlanarControllerParams(arm_mode="track")
    with pytest.raises(ValueError, match="arm_rate_feedforward"):
        PlanarControllerParams(arm_rate_feedforward=1)
    with pytest.raises(ValueError, match="PlanarParams.dynamics: must be one of"):
        PlanarParams(dynamics="lagrange")
    assert PlanarParams.from_dict({"dynamics": "exact"}) == EXACT
    with pytest.raises(ValueError, match=r"unknown field\(s\) \['mass'\]"):
        PlanarParams.from_dict({"mass": 3.0})
    assert PlanarParams.from_dict({"m_l": 10.0}).m_l == 10.0
    assert PlanarControllerParams.from_dict({"k_v": 2.0}).k_v == 2.0
    with pytest.raises(ValueError, match="kv_bound.v_max: must be"):
        kv_bound(9.81, 0.0)
    with pytest.raises(ValueError, match="x0: must have 7 entries"):
        simulate_energy_flow(PARAMS, PlanarControllerParams(), [0.0], 1.0)
    # Frozen: a parameter set cannot drift after validation.
    with pytest.raises(dataclasses.FrozenInstanceError):
        PARAMS.m_h = 1.0


def test_arm_controller_modes():
    state = np.array([0.0, 0.0, 0.3, 0.1, 0.0, 0.0, 0.5])
    # (u, b, s): u_dot = b + s omega_dot with b = -k_arm (omega + u).
    expected = {
        PlanarControllerParams(): (-8.5, -20.0 * (0.5 - 8.5), -1.0),
        PlanarControllerParams(arm_rate_feedforward=False): (-8.0, -20.0 * (0.5 - 8.0), 0.0),
        PlanarControllerParams(arm_mode="hold"): (0.0, 0.0, 0.0),
    }
    for controller_params, values in expected.items():
        arm = PlanarArmController(controller_params)
        context = arm.CreateDefaultContext()
        arm.GetInputPort("state").FixValue(context, state)
        for name, value in zip(("arm_rate", "arm_acceleration_bias", "arm_acceleration_gain"), values):
            np.testing.assert_allclose(arm.GetOutputPort(name).Eval(context), [value], rtol=1e-12, atol=1e-12)


def test_helicopter_controller_hand_computed_point():
    p, c = PARAMS, PlanarControllerParams(k_v=2.0)
    heli = PlanarHelicopterController(p, c)
    context = heli.CreateDefaultContext()
    state = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0])  # v_x = 1 m/s
    heli.GetInputPort("state").FixValue(context, state)
    a_x = -2.0  # m/s^2
    theta_d = math.atan2(-a_x, p.g)
    np.testing.assert_allclose(heli.GetOutputPort("desired_attitude").Eval(context), [theta_d], rtol=1e-12, atol=0)
    np.testing.assert_allclose(
        heli.GetOutputPort("lift_force").Eval(context), [p.m_total * math.hypot(a_x, p.g)], rtol=1e-12, atol=0
    )
    np.testing.assert_allclose(
        heli.GetOutputPort("torque").Eval(context), [p.I_h_zz * c.k_omega * c.k_theta * theta_d], rtol=1e-12, atol=0
    )


@pytest.mark.parametrize("dynamics, arm_mode", [("paper", "point_down"), ("paper", "hold"), ("exact", "point_down")])
def test_compiled_loop_is_the_diagram(dynamics, arm_mode):
    """compile_planar_loop (one C++ SymbolicVectorSystem) against the diagram of Python
    systems: the same derivatives and outputs at random states, and the same 5 s run."""
    params = PlanarParams(dynamics=dynamics)
    controller = PlanarControllerParams(k_v=7.6, arm_mode=arm_mode)
    diagram = make_planar_diagram(params, controller)
    compiled = compile_planar_loop(params, controller)
    d_context, c_context = diagram.CreateDefaultContext(), compiled.CreateDefaultContext()
    rng = np.random.default_rng(3)
    for _ in range(10):
        x = np.r_[rng.normal(0.0, 0.3, 7), rng.normal()]
        d_context.SetContinuousState(x)
        c_context.SetContinuousState(x)
        np.testing.assert_allclose(
            compiled.EvalTimeDerivatives(c_context).CopyToVector(),
            diagram.EvalTimeDerivatives(d_context).CopyToVector(),
            rtol=1e-12,
            atol=1e-12,
        )
        y = compiled.get_output_port().Eval(c_context)
        for k, name in enumerate(COMPILED_OUTPUTS):
            np.testing.assert_allclose(y[8 + k], diagram.GetOutputPort(name).Eval(d_context)[0], rtol=1e-12, atol=1e-12)
    # Link 0.1 rad off vertical, so that the exact F_int is not identically zero.
    x0 = [0.0, 0.0, 0.2, -0.1, 1.0, 0.0, 0.0]
    runs = [simulate_energy_flow(params, controller, x0, 3.0, compiled=flag) for flag in (True, False)]
    assert np.max(np.abs(runs[0].energy)) > 1.0  # J
    for field in ("states", "interaction_force", "power", "energy"):
        np.testing.assert_allclose(getattr(runs[0], field), getattr(runs[1], field), rtol=0, atol=1e-9)
