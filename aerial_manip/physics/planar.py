"""Section II of Kondak et al. 2014: helicopter + one-link ideal arm, planar.

The model (Fig. 2)
------------------
A helicopter moves in the vertical x-y plane (gravity ``g`` along -y). Its
state is the position ``x, y`` of its centre of mass (CoM), the fuselage
angle ``theta`` (counter-clockwise), ``v_x, v_y`` and ``omega``. The lift
``F`` acts through the CoM along ``(-sin theta, cos theta)`` (so eq. 4 reads
``0 = -F sin(theta) - m_h v_x_dot``); the rotor torque ``T`` acts on the
fuselage. A one-link arm is hinged at the CoM: a point mass ``m_l`` at
``p = (x + l sin(phi), y - l cos(phi))`` with ``phi = theta + q`` (it hangs
straight down at ``phi = 0``) plus the link inertia ``I_l_zz``. The arm is
the paper's *ideal manipulator*: ``q_dot = u`` is an input, realised
instantly; the joint torque is whatever that takes (it appears only in the
q equation, which therefore drops out). State order: PLANAR_STATE_NAMES =
``(x, y, theta, q, v_x, v_y, omega)``.

Lagrange's equations for x, y, theta with ``q_dot = u``, ``q_ddot = u_dot``
(``c = m_l l``, ``M = m_h + m_l``, ``J = I_h_zz + I_l_zz + m_l l^2``,
``K = I_l_zz + m_l l^2`` the link's inertia about the hinge):

  (1) 0 = -c cos(phi) (omega_dot + u_dot) + c sin(phi) (omega+u)^2
          - F sin(theta) - M v_x_dot
  (2) 0 = -c sin(phi) (omega_dot + u_dot) - c cos(phi) (omega+u)^2
          + F cos(theta) - M v_y_dot - M g
  (3) 0 = -c g sin(phi) - c cos(phi) v_x_dot - c sin(phi) v_y_dot + T
          - J omega_dot - K u_dot

The paper prints them with ``u_dot = 0`` (item 2 below). Two variants,
``PlanarParams.dynamics`` (PLANAR_DYNAMICS):

* ``"paper"``: the paper's equations, ``u_dot = 0`` whatever the arm does
  (u is taken as piecewise constant). Eliminating v_x_dot, v_y_dot gives
  ``J_eff omega_dot = T - (c/M) F sin(q)`` with ``J_eff = J - c^2/M = I_h +
  K_eff``, ``K_eff = K - c^2/M = I_l + m_l l^2 m_h / M`` (gravity drops out:
  it acts on the system CoM).
* ``"exact"``: the u_dot terms kept. The ideal arm prescribes the joint
  motion, so the plant needs ``u_dot`` as well as ``u``. The arm's rate law
  ``u(theta, q, omega)`` (PlanarArmController) is differentiated exactly:
  ``u_dot = du/dtheta omega + du/dq u + du/domega omega_dot``, affine in
  the fuselage's angular acceleration. The controller can give the first
  two terms and the slope ``du/domega`` from the state, but not
  ``omega_dot`` (that would be an algebraic loop: omega_dot depends on
  u_dot), so it sends ``u_dot = b + s omega_dot`` as the pair
  ``arm_acceleration_bias`` b (rad/s^2) and ``arm_acceleration_gain`` s
  (unitless), and the plant solves (1)-(3) with it:
  ``(I_h + (1 + s) K_eff) omega_dot = T - (c/M) F sin(q) - K_eff b``, then
  ``u_dot = b + s omega_dot`` and (1)-(2) with the link's absolute angular
  acceleration ``omega_dot + u_dot``. For "point_down" with the rate
  feed-forward (``u = -omega - k_arm phi``) s = -1, b = -k_arm (omega + u):
  the arm holds the link's absolute rate ``phi_dot = -k_arm phi``, so the
  fuselage turns under it with its own inertia I_h. For "hold", b = s = 0
  and the two variants are the same equations.

See planar_accelerations. tests/test_planar.py re-derives all of this with
sympy (Lagrange, and Newton-Euler of the fuselage and the driven link) and
checks both variants at 20 random states to 1e-9.

Discrepancies with the paper as printed (each asserted in the tests)
--------------------------------------------------------------------
1. Eq. (3), v_y_dot term. Printed ``-l m_l g sin(theta+q) v_y_dot``;
   correct ``-l m_l sin(theta+q) v_y_dot``. The printed term has the unit
   kg m^3/s^4, not N m (under a length scaling lam it scales as lam^3, all
   other terms as lam^2), and at random states the printed (3) misses by
   exactly ``-(g - 1) l m_l sin(theta+q) v_y_dot`` while the corrected form
   holds to 1e-9. Eqs. (1) and (2) are exactly right (for u_dot = 0). The
   sign of the gravity term of (3), ``-l m_l g sin(theta+q)``, is right
   (it restores the link to hanging down), and (3) rightly has no
   ``(omega+u)^2`` term: it cancels in the theta equation.
2. ``u_dot = 0`` is implicit. With a time-varying rate command the exact
   equations have the link's absolute angular acceleration
   ``omega_dot + u_dot`` where (1)-(2) have ``omega_dot``, and (3) gains
   ``-(I_l_zz + m_l l^2) u_dot``. The ``"paper"`` variant follows the paper;
   the ``"exact"`` variant keeps these terms (above). They agree in the
   ``"hold"`` arm mode (u = 0). In the ``"point_down"`` mode they do not: if
   the arm keeps the link straight down (``phi = 0``, ``u = -omega``), the
   exact ``F_int`` is identically zero (the link's x equals the
   helicopter's), while the paper's ``f1 = -l m_l cos(phi) omega_dot`` is
   not. What this does to the energy study is in notebook 01 (``01_energy_flow``).
3. After eq. (8): with ``v_x_dot = -k_v v_x`` the attitude of eqs. (4)-(5)
   is ``theta = +k_v v_x / sqrt(k_v^2 v_x^2 + g^2)`` (printed with a minus);
   the printed omega has a sign slip in its second term; correctly
   ``omega = -g^2 k_v^2 v_x / (g^2 + k_v^2 v_x^2)^(3/2)``. Eq. (9) and the
   printed "derivative" are consistent with the corrected theta:
   ``omega_dot v_x = g^2 k_v^3 v_x^2 (g^2 - 2 k_v^2 v_x^2) /
   (g^2 + k_v^2 v_x^2)^(5/2)`` exactly. (Eq. 8 also drops the minus sign of
   f1; harmless for a bound.)
4. What eq. (10) says. ``k_v < g / (v_max sqrt 2)`` is the condition for
   ``omega_dot v_x`` not to change sign along the ideal trajectory. It is
   not needed for a bounded H: along ``v_x = v_max exp(-k_v t)`` the
   integrand decays like ``exp(-2 k_v t)`` and ``int_0^oo omega_dot v_x dt``
   is finite for every k_v > 0 (checked with quadrature at 0.5x, 2x, 10x
   the bound).

``F_int`` (output ``interaction_force``) is the x-force by which the system
departs from a point-mass helicopter of mass M (eq. 1 versus eq. 4),
``F_int = M v_x_dot + F sin(theta) = f1 + f2`` with
``f1 = -c cos(phi) (omega_dot + u_dot)``, ``f2 = c sin(phi) (omega + u)^2``:
the paper's f1 + f2 in the "paper" variant (u_dot = 0), the same definition
in the "exact" one, so that ``H = int F_int v_x dt`` compares one to one. It
is not the hinge reaction on the fuselage (that is ``F_int - m_l v_x_dot``).

The closed loop
---------------
Controllers: position loop ``a_x = -k_v v_x`` (k_p = 0 as in the paper),
attitude by eqs. (4)-(5), the planar Fig. 4 cascade with block D = the
helicopter's own inertia, the arm tracking ``q_d = -theta``. For the helicopter
alone the x-loop's characteristic polynomial is ``s^3 + k_omega s^2 + k_omega
k_theta s + k_omega k_theta k_v``, stable iff ``k_v < k_omega``. With the exact
equations and the link held down (phi = 0) the arm's joint torque puts
``(c/M) F sin(theta) ~ m_l l g theta`` on the fuselage, the linear term becomes
``(k_omega k_theta - m_l l g / I_h) s`` and the limit ``k_v < k_omega - m_l l g /
(I_h k_theta)`` (14.69 1/s with the defaults; tests/test_planar.py). What the energy
study finds (``studies.energy``) is computed in notebook 01.

Parameters are frozen dataclasses validated at construction.
``pydrake.common.yaml.yaml_load_typed`` cannot fill a frozen dataclass
(it assigns fields one by one), so load YAML with ``yaml_load`` and pass the
dict to ``PlanarParams.from_dict`` / ``PlanarControllerParams.from_dict``
(unknown keys are rejected by name).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydrake.math import atan2, cos, sin, sqrt
from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    Simulator,
    SimulatorConfig,
    SimulatorStatus,
)
from pydrake.systems.framework import (
    BasicVector_,
    Diagram,
    DiagramBuilder,
    EventStatus,
    LeafSystem_,
)
from pydrake.systems.primitives import Integrator, LogVectorOutput
from pydrake.systems.scalar_conversion import TemplateSystem

from aerial_manip.core.config import ConfigError, check_finite, check_positive, fail

__all__ = [
    "ARM_MODES",
    "EnergyFlowResult",
    "PLANAR_DYNAMICS",
    "PLANAR_STATE_NAMES",
    "PlanarArmController",
    "PlanarArmController_",
    "PlanarControllerParams",
    "PlanarHelicopterArm",
    "PlanarHelicopterArm_",
    "PlanarHelicopterController",
    "PlanarHelicopterController_",
    "PlanarParams",
    "hover_lift_force",
    "interaction_force",
    "kv_bound",
    "compile_planar_loop",
    "make_planar_diagram",
    "planar_accelerations",
    "planar_motion",
    "simulate_energy_flow",
    "state_index",
]

# Order of the plant's continuous state (and of its `state` output port).
PLANAR_STATE_NAMES = ("x", "y", "theta", "q", "v_x", "v_y", "omega")

# Policies of the ideal manipulator, see PlanarControllerParams.arm_mode.
ARM_MODES = ("point_down", "hold")

# Variants of the equations of motion, see PlanarParams.dynamics: the
# paper's (u_dot = 0) and the exact ones (u_dot from the arm's rate law).
PLANAR_DYNAMICS = ("paper", "exact")


def state_index(name: str) -> int:
    """Index of the state called ``name`` (one of PLANAR_STATE_NAMES)."""
    try:
        return PLANAR_STATE_NAMES.index(name)
    except ValueError:
        raise ConfigError(f"unknown planar state {name!r}; expected one of {PLANAR_STATE_NAMES}") from None


def _require_positive(owner: str, name: str, value: float) -> None:
    check_positive(f"{owner}.{name}", value)


def _require_non_negative(owner: str, name: str, value: float) -> None:
    check_positive(f"{owner}.{name}", value, allow_zero=True)


def _require_finite(owner: str, name: str, value: float) -> None:
    check_finite(f"{owner}.{name}", value)


def _from_mapping(cls, data: Mapping[str, Any]):
    """Builds the frozen dataclass ``cls`` from a mapping (e.g. parsed
    YAML), rejecting unknown keys by name. (`yaml_load_typed` cannot fill a
    frozen dataclass, so load with `yaml_load` and pass the dict here.)"""
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{cls.__name__}: unknown field(s) {unknown}; allowed: {sorted(names)}")
    return cls(**dict(data))


@dataclass(frozen=True)
class PlanarParams:
    """Physical parameters of the Section II planar model (Fig. 2).

    The paper gives no numbers for Section II. The defaults make a
    120 kg-class main-tail-rotor helicopter (the paper's sec. V take-off
    mass is 120 kg in total) carrying a ~16 kg arm (the LWR's mass; Drake's
    weld reaction for it reads 156.96 N = 16 kg * 9.81 m/s^2, FACTS.md).
    The arm is lumped into one link: a point mass ``m_l`` at distance ``l``
    from the hinge, plus the link's own inertia ``I_l_zz`` about that mass.
    ``dynamics`` picks the equations of motion (module docstring).
    """

    # Helicopter mass without the arm, kg (120 kg total take-off mass minus
    # the arm, paper sec. V).
    m_h: float = 104.0
    # Point mass at the link tip, kg (the 16 kg LWR, lumped).
    m_l: float = 16.0
    # Hinge-to-point-mass distance, m (the LWR's centre of mass lies
    # roughly half a metre from its base; an assumed lumped value).
    l: float = 0.5
    # Helicopter inertia about the axis normal to the x-y plane, kg m^2
    # (assumed order of magnitude for a ~100 kg helicopter pitch axis; not
    # in the paper).
    I_h_zz: float = 15.0
    # Link inertia about its own centre of mass, kg m^2 (assumed: a 16 kg,
    # ~0.6 m slender body, m L^2 / 12 ~ 0.5).
    I_l_zz: float = 0.5
    # Gravitational acceleration, m/s^2, acting along -y.
    g: float = 9.81
    # Equations of motion, one of PLANAR_DYNAMICS: "paper" (eqs. 1-3 as
    # printed, u_dot = 0) or "exact" (with the arm's u_dot).
    dynamics: str = "paper"

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raises ConfigError naming the first non-physical field."""
        for name in ("m_h", "m_l", "l", "I_h_zz", "I_l_zz", "g"):
            _require_positive("PlanarParams", name, getattr(self, name))
        if self.dynamics not in PLANAR_DYNAMICS:
            fail("PlanarParams.dynamics", f"must be one of {PLANAR_DYNAMICS}, got {self.dynamics!r}")

    @property
    def m_total(self) -> float:
        """Total mass m_h + m_l, kg."""
        return self.m_h + self.m_l

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "PlanarParams":
        """From a mapping; unknown keys raise ConfigError naming them."""
        return _from_mapping(cls, data)


@dataclass(frozen=True)
class PlanarControllerParams:
    """Gains of the independent helicopter and (ideal) arm controllers.

    Position loop (paper sec. II): desired accelerations
    ``a_x = -k_v v_x - k_p (x - x_ref)`` and
    ``a_y = -k_v_alt v_y - k_p_alt (y - y_ref)``, turned into a lift force
    and a desired attitude with eqs. (4)-(5). The paper's analysis uses
    ``v_x_dot = -k_v v_x``, hence ``k_p = 0`` by default (x is then not
    regulated, only v_x).

    Orientation loop (the planar form of Fig. 4, Q^-1 = 1): desired rate
    ``omega_d = k_theta (theta_d - theta)`` (K_q), desired angular
    acceleration ``k_omega (omega_d - omega)`` (K_u), torque from block D,
    the inverse rotational dynamics of the helicopter *alone*:
    ``T = I_h_zz k_omega (k_theta (theta_d - theta) - omega)``.

    Ideal manipulator: ``arm_mode = "point_down"`` commands
    ``q_dot = -omega * arm_rate_feedforward + k_arm (-theta - q)`` so that
    the link tracks ``q_d = -theta`` (pointing straight down, paper after
    eq. 10); ``"hold"`` commands ``q_dot = 0``.
    """

    # Outer (velocity) gain of the horizontal position loop, 1/s; the
    # paper's k_v of eq. (10).
    k_v: float = 0.5
    # Horizontal position gain, 1/s^2; 0 reproduces the paper's analysis.
    k_p: float = 0.0
    # Altitude velocity gain, 1/s.
    k_v_alt: float = 1.0
    # Altitude position gain, 1/s^2.
    k_p_alt: float = 0.25
    # Horizontal position set-point, m.
    x_ref: float = 0.0
    # Altitude set-point, m.
    y_ref: float = 0.0
    # Orientation-loop gain K_q (attitude error -> desired rate), 1/s.
    k_theta: float = 4.0
    # Rotation-speed-loop gain K_u (rate error -> angular accel.), 1/s.
    k_omega: float = 16.0
    # Ideal manipulator policy, one of ARM_MODES.
    arm_mode: str = "point_down"
    # Rate gain of the arm's q_d = -theta tracking, 1/s.
    k_arm: float = 20.0
    # Whether "point_down" feeds the known rate q_d_dot = -omega forward
    # (then theta + q decays as exp(-k_arm t), whatever the helicopter does).
    arm_rate_feedforward: bool = True

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raises ConfigError naming the first invalid field."""
        owner = "PlanarControllerParams"
        for name in ("k_v", "k_v_alt", "k_theta", "k_omega", "k_arm"):
            _require_positive(owner, name, getattr(self, name))
        for name in ("k_p", "k_p_alt"):
            _require_non_negative(owner, name, getattr(self, name))
        for name in ("x_ref", "y_ref"):
            _require_finite(owner, name, getattr(self, name))
        if self.arm_mode not in ARM_MODES:
            raise ConfigError(f"{owner}.arm_mode: must be one of {ARM_MODES}, got {self.arm_mode!r}")
        if not isinstance(self.arm_rate_feedforward, bool):
            raise ConfigError(f"{owner}.arm_rate_feedforward: must be a bool, got {self.arm_rate_feedforward!r}")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "PlanarControllerParams":
        """From a mapping; unknown keys raise ConfigError naming them."""
        return _from_mapping(cls, data)


def kv_bound(g: float, v_max: float) -> float:
    """The paper's eq. (10) bound on the outer gain: ``g / (v_max sqrt 2)``,
    1/s, for gravity ``g`` (m/s^2) and a speed bound ``v_max`` (m/s).

    It is exactly the gain at which ``g^2 - 2 k_v^2 v_x^2`` (the sign of
    d/dt of the paper's eq. 9) vanishes at ``|v_x| = v_max``.
    """
    _require_positive("kv_bound", "g", g)
    _require_positive("kv_bound", "v_max", v_max)
    return g / (v_max * math.sqrt(2.0))


def hover_lift_force(params: PlanarParams) -> float:
    """Lift force that holds the hover equilibrium, ``(m_h + m_l) g``, N."""
    return params.m_total * params.g


def planar_motion(
    params: PlanarParams,
    theta,
    q,
    omega,
    lift_force,
    torque,
    arm_rate,
    arm_acceleration_bias=0.0,
    arm_acceleration_gain=0.0,
):
    """``(v_x_dot, v_y_dot, omega_dot, u_dot)`` of the planar model (m/s^2,
    m/s^2, rad/s^2, rad/s^2) for any scalar type (float, AutoDiffXd,
    Expression); ``u_dot`` is the arm joint's acceleration.

    Eqs. (1)-(3) of the module docstring (eq. 3 corrected), solved in closed
    form for ``params.dynamics``: "paper" takes ``u_dot = 0`` (the two
    ``arm_acceleration_*`` arguments are not used); "exact" takes
    ``u_dot = arm_acceleration_bias + arm_acceleration_gain * omega_dot``
    (rad/s^2 and unitless: the arm's rate law differentiated, see
    PlanarArmController). With ``c = m_l l``, ``phi = theta + q``,
    ``K_eff = I_l + m_l l^2 m_h / M`` and s the gain, the three equations
    eliminate to ``(I_h + (1 + s) K_eff) omega_dot = T - (c/M) F sin(q) -
    K_eff b``: gravity acts on the system's centre of mass and drops out, the
    lift's only torque about that centre of mass is through the
    hinge-to-CoM offset ``c / M``. (1)-(2) then give v_x_dot, v_y_dot from
    the link's absolute angular acceleration ``omega_dot + u_dot``.
    Requires ``I_h + (1 + s) K_eff > 0`` (s = 0 or -1 from the controller).
    """
    p = params
    M = p.m_h + p.m_l
    c = p.m_l * p.l  # first moment of the link about the hinge, kg m
    K_eff = p.I_l_zz + p.m_l * p.l**2 * p.m_h / M  # kg m^2
    phi = theta + q
    s_phi = sin(phi)
    c_phi = cos(phi)
    phi_dot = omega + arm_rate
    coupling = torque - (c / M) * lift_force * sin(q)  # N m
    if p.dynamics == "exact":
        b, s = arm_acceleration_bias, arm_acceleration_gain
        omega_dot = (coupling - K_eff * b) / (p.I_h_zz + (1.0 + s) * K_eff)
        u_dot = b + s * omega_dot
        link_acceleration = omega_dot + u_dot  # phi_ddot, rad/s^2
    else:
        omega_dot = coupling / (p.I_h_zz + K_eff)
        u_dot = 0.0 * omega_dot
        link_acceleration = omega_dot
    b_x = -lift_force * sin(theta) + c * s_phi * phi_dot * phi_dot
    b_y = lift_force * cos(theta) - M * p.g - c * c_phi * phi_dot * phi_dot
    v_x_dot = (b_x - c * c_phi * link_acceleration) / M
    v_y_dot = (b_y - c * s_phi * link_acceleration) / M
    return v_x_dot, v_y_dot, omega_dot, u_dot


def planar_accelerations(
    params: PlanarParams,
    theta,
    q,
    omega,
    lift_force,
    torque,
    arm_rate,
    arm_acceleration_bias=0.0,
    arm_acceleration_gain=0.0,
):
    """``(v_x_dot, v_y_dot, omega_dot)`` (m/s^2, m/s^2, rad/s^2): the first
    three of planar_motion (see there; same arguments)."""
    return planar_motion(
        params, theta, q, omega, lift_force, torque, arm_rate, arm_acceleration_bias, arm_acceleration_gain
    )[:3]


def interaction_force(params: PlanarParams, theta, q, omega, omega_dot, arm_rate, arm_acceleration=0.0):
    """``F_int = f1 + f2`` along x, N:
    ``f1 = -l m_l cos(theta + q) (omega_dot + u_dot)``,
    ``f2 = l m_l sin(theta + q) (omega + u)^2``, with the joint's rate
    ``arm_rate`` u (rad/s) and acceleration ``arm_acceleration`` u_dot
    (rad/s^2; 0, the default, gives the paper's f1).

    It equals ``(m_h + m_l) v_x_dot + F sin(theta)`` (for u_dot = 0 with
    the "paper" equations, for the given u_dot with the "exact" ones): the
    x-force by which the whole system departs from a rigid point-mass
    helicopter of mass ``m_h + m_l``. It is *not* the hinge reaction on the
    fuselage, which is ``F_int - m_l v_x_dot``.
    """
    c = params.m_l * params.l
    phi = theta + q
    phi_dot = omega + arm_rate
    return -c * cos(phi) * (omega_dot + arm_acceleration) + c * sin(phi) * phi_dot * phi_dot


def _unpack_state(x):
    # tolist: Python floats (T = float) are cheaper than numpy scalars.
    return tuple(x.tolist())


@TemplateSystem.define("PlanarHelicopterArm_")
def PlanarHelicopterArm_(T):
    class Impl(LeafSystem_[T]):
        """Helicopter in the vertical x-y plane with a one-link ideal arm
        hinged at its centre of mass (paper sec. II, Fig. 2; corrected
        eqs. 1-3, the variant ``params.dynamics``).

        .. pydrake_system::

            name: PlanarHelicopterArm
            input_ports:
            - lift_force
            - torque
            - arm_rate
            - arm_acceleration_bias
            - arm_acceleration_gain
            output_ports:
            - state
            - interaction_force
            - power

        Inputs: ``lift_force`` F (N, along the fuselage axis
        ``(-sin theta, cos theta)``, through the helicopter CoM);
        ``torque`` T (N m, about the axis normal to the plane, on the
        fuselage); ``arm_rate`` u = q_dot (rad/s, realised instantly).
        Only with ``dynamics = "exact"``: ``arm_acceleration_bias`` b
        (rad/s^2) and ``arm_acceleration_gain`` s (unitless), the joint's
        acceleration ``u_dot = b + s omega_dot`` (planar_motion).

        Continuous state (7, order PLANAR_STATE_NAMES): x, y (m, CoM of the
        helicopter = hinge), theta (rad, fuselage angle, counter-clockwise),
        q (rad, link angle relative to the fuselage; the link points
        straight down at theta + q = 0), v_x, v_y (m/s), omega (rad/s).

        Outputs: ``state`` (the 7 states); ``interaction_force`` F_int
        (N, f1 + f2 = M v_x_dot + F sin(theta) from the current state and
        inputs, see the function interaction_force); ``power`` F_int v_x (W).
        """

        @staticmethod
        def continuous_state_names() -> tuple[str, ...]:
            """Names of the continuous state, in order (PLANAR_STATE_NAMES)."""
            return PLANAR_STATE_NAMES

        def _construct(self, params: PlanarParams, converter=None):
            LeafSystem_[T].__init__(self, converter)
            params.validate()
            self._params = params
            n = len(PLANAR_STATE_NAMES)
            self._lift_force_port = self.DeclareVectorInputPort("lift_force", 1)
            self._torque_port = self.DeclareVectorInputPort("torque", 1)
            self._arm_rate_port = self.DeclareVectorInputPort("arm_rate", 1)
            self._arm_acceleration_ports = (
                (
                    self.DeclareVectorInputPort("arm_acceleration_bias", 1),
                    self.DeclareVectorInputPort("arm_acceleration_gain", 1),
                )
                if params.dynamics == "exact"
                else ()
            )
            self.DeclareContinuousState(n)
            # Time is listed though no output depends on it: after a rejected
            # runge_kutta5 step Drake restores xc through a live reference
            # and notifies only the change of t, so a port cached on xc
            # alone would feed the retry a stale value
            # (tests/test_crossval_planar.py).
            state_and_time = {self.time_ticket(), self.xc_ticket()}
            self._state_port = self.DeclareVectorOutputPort(
                "state", n, self._calc_state, prerequisites_of_calc=state_and_time
            )
            state_and_inputs = state_and_time | {self.all_input_ports_ticket()}
            self._interaction_force_port = self.DeclareVectorOutputPort(
                "interaction_force", 1, self._calc_interaction_force, prerequisites_of_calc=state_and_inputs
            )
            self._power_port = self.DeclareVectorOutputPort(
                "power", 1, self._calc_power, prerequisites_of_calc=state_and_inputs
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._params, converter=converter)

        def _inputs(self, context):
            """(F, T, u, b, s); b = s = 0 for the paper's equations."""
            F = self._lift_force_port.Eval(context)[0]
            T_in = self._torque_port.Eval(context)[0]
            u = self._arm_rate_port.Eval(context)[0]
            if not self._arm_acceleration_ports:
                return F, T_in, u, 0.0, 0.0
            bias, gain = self._arm_acceleration_ports
            return (F, T_in, u, bias.Eval(context)[0], gain.Eval(context)[0])

        def _state(self, context):
            return context.get_continuous_state_vector().CopyToVector()

        def _f_int(self, context):
            x, y, theta, q, v_x, v_y, omega = _unpack_state(self._state(context))
            F, T_in, u, b, s = self._inputs(context)
            _, _, omega_dot, u_dot = planar_motion(self._params, theta, q, omega, F, T_in, u, b, s)
            f_int = interaction_force(self._params, theta, q, omega, omega_dot, u, u_dot)
            return f_int, v_x

        def DoCalcTimeDerivatives(self, context, derivatives):
            x, y, theta, q, v_x, v_y, omega = _unpack_state(self._state(context))
            F, T_in, u, b, s = self._inputs(context)
            v_x_dot, v_y_dot, omega_dot, _ = planar_motion(self._params, theta, q, omega, F, T_in, u, b, s)
            derivatives.get_mutable_vector().SetFromVector(np.array([v_x, v_y, omega, u, v_x_dot, v_y_dot, omega_dot]))

        def _calc_state(self, context, output: BasicVector_[T]):
            output.SetFromVector(self._state(context))

        def _calc_interaction_force(self, context, output: BasicVector_[T]):
            f_int, _ = self._f_int(context)
            output.SetAtIndex(0, f_int)

        def _calc_power(self, context, output: BasicVector_[T]):
            f_int, v_x = self._f_int(context)
            output.SetAtIndex(0, f_int * v_x)

    return Impl


PlanarHelicopterArm = PlanarHelicopterArm_[None]


@TemplateSystem.define("PlanarHelicopterController_")
def PlanarHelicopterController_(T):
    class Impl(LeafSystem_[T]):
        """Independent helicopter controller: position loop -> (F, theta_d)
        by eqs. (4)-(5) generalised, then the planar Fig. 4 orientation
        loop -> T (see PlanarControllerParams).

        .. pydrake_system::

            name: PlanarHelicopterController
            input_ports:
            - state
            output_ports:
            - lift_force
            - torque
            - desired_attitude

        Input ``state``: the plant's 7 states (PLANAR_STATE_NAMES).
        Outputs: ``lift_force`` F = (m_h + m_l) sqrt(a_x^2 + (g + a_y)^2)
        (N); ``torque`` T (N m); ``desired_attitude``
        theta_d = atan2(-a_x, g + a_y) (rad).

        Valid while ``g + a_y > 0`` (|theta_d| < pi/2); the attitude error
        is not wrapped, so theta_d must stay away from the atan2 cut at
        +-pi.

        The controller knows the total mass (for F) and the helicopter's
        own inertia I_h_zz (block D); it knows nothing about the arm's
        state: the two controllers are independent, as in the paper.
        """

        def _construct(self, params: PlanarParams, controller_params: PlanarControllerParams, converter=None):
            LeafSystem_[T].__init__(self, converter)
            params.validate()
            controller_params.validate()
            self._params = params
            self._controller_params = controller_params
            self._state_port = self.DeclareVectorInputPort("state", len(PLANAR_STATE_NAMES))
            only_state = {self._state_port.ticket()}
            self._lift_force_port = self.DeclareVectorOutputPort(
                "lift_force", 1, self._calc_lift_force, prerequisites_of_calc=only_state
            )
            self._torque_port = self.DeclareVectorOutputPort(
                "torque", 1, self._calc_torque, prerequisites_of_calc=only_state
            )
            self._desired_attitude_port = self.DeclareVectorOutputPort(
                "desired_attitude", 1, self._calc_desired_attitude, prerequisites_of_calc=only_state
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._params, other._controller_params, converter=converter)

        def _desired_acceleration(self, context):
            c = self._controller_params
            x, y, theta, q, v_x, v_y, omega = _unpack_state(self._state_port.Eval(context))
            a_x = -c.k_v * v_x - c.k_p * (x - c.x_ref)
            a_y = -c.k_v_alt * v_y - c.k_p_alt * (y - c.y_ref)
            return a_x, a_y, theta, omega

        def _theta_d(self, a_x, a_y):
            return atan2(-a_x, self._params.g + a_y)

        def _calc_lift_force(self, context, output: BasicVector_[T]):
            a_x, a_y, _, _ = self._desired_acceleration(context)
            g = self._params.g
            output.SetAtIndex(0, self._params.m_total * sqrt(a_x * a_x + (g + a_y) * (g + a_y)))

        def _calc_torque(self, context, output: BasicVector_[T]):
            c = self._controller_params
            a_x, a_y, theta, omega = self._desired_acceleration(context)
            omega_d = c.k_theta * (self._theta_d(a_x, a_y) - theta)
            output.SetAtIndex(0, self._params.I_h_zz * c.k_omega * (omega_d - omega))

        def _calc_desired_attitude(self, context, output: BasicVector_[T]):
            a_x, a_y, _, _ = self._desired_acceleration(context)
            output.SetAtIndex(0, self._theta_d(a_x, a_y))

    return Impl


PlanarHelicopterController = PlanarHelicopterController_[None]


@TemplateSystem.define("PlanarArmController_")
def PlanarArmController_(T):
    class Impl(LeafSystem_[T]):
        """The ideal manipulator's rate command u = q_dot (rad/s) and its
        exact time derivative.

        .. pydrake_system::

            name: PlanarArmController
            input_ports:
            - state
            output_ports:
            - arm_rate
            - arm_acceleration_bias
            - arm_acceleration_gain

        ``arm_mode = "point_down"``:
        ``u = -kappa omega + k_arm (-theta - q)`` with kappa = 1 if
        ``arm_rate_feedforward`` else 0, i.e. q tracks q_d = -theta (link
        straight down); ``"hold"``: u = 0.

        The ideal arm realises u exactly, so its joint accelerates at
        ``u_dot = du/dtheta omega + du/dq u + du/domega omega_dot
        = -k_arm (omega + u) - kappa omega_dot`` ("hold": 0). omega_dot is
        the plant's (an input here would close an algebraic loop), so the
        outputs are the two parts: ``arm_acceleration_bias`` b =
        -k_arm (omega + u) (rad/s^2) and ``arm_acceleration_gain`` s =
        -kappa (unitless), ``u_dot = b + s omega_dot``; the "exact" plant
        solves with them (planar_motion), the "paper" plant has no such
        inputs.
        """

        def _construct(self, controller_params: PlanarControllerParams, converter=None):
            LeafSystem_[T].__init__(self, converter)
            controller_params.validate()
            self._controller_params = controller_params
            self._state_port = self.DeclareVectorInputPort("state", len(PLANAR_STATE_NAMES))
            only_state = {self._state_port.ticket()}
            self._arm_rate_port = self.DeclareVectorOutputPort(
                "arm_rate", 1, self._calc_arm_rate, prerequisites_of_calc=only_state
            )
            self._arm_acceleration_bias_port = self.DeclareVectorOutputPort(
                "arm_acceleration_bias", 1, self._calc_arm_acceleration_bias, prerequisites_of_calc=only_state
            )
            self._arm_acceleration_gain_port = self.DeclareVectorOutputPort(
                "arm_acceleration_gain", 1, self._calc_arm_acceleration_gain, prerequisites_of_calc=only_state
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._controller_params, converter=converter)

        def _rate(self, context):
            """(u, omega) from the state; u = 0 when holding."""
            c = self._controller_params
            x, y, theta, q, v_x, v_y, omega = _unpack_state(self._state_port.Eval(context))
            if c.arm_mode == "hold":
                return T(0.0), omega
            u = c.k_arm * (-theta - q)
            if c.arm_rate_feedforward:
                u = u - omega
            return u, omega

        def _calc_arm_rate(self, context, output: BasicVector_[T]):
            output.SetAtIndex(0, self._rate(context)[0])

        def _calc_arm_acceleration_bias(self, context, output: BasicVector_[T]):
            c = self._controller_params
            if c.arm_mode == "hold":
                output.SetAtIndex(0, T(0.0))
                return
            u, omega = self._rate(context)
            output.SetAtIndex(0, -c.k_arm * (omega + u))

        def _calc_arm_acceleration_gain(self, context, output: BasicVector_[T]):
            c = self._controller_params
            feedforward = c.arm_mode == "point_down" and c.arm_rate_feedforward
            output.SetAtIndex(0, T(-1.0 if feedforward else 0.0))

    return Impl


PlanarArmController = PlanarArmController_[None]


def make_planar_diagram(
    params: PlanarParams | None = None, controller_params: PlanarControllerParams | None = None
) -> Diagram:
    """The closed loop of sec. II: plant + independent helicopter
    controller + ideal arm controller + the energy integrator
    ``H = integral of F_int v_x dt`` (eq. 7). ``params.dynamics`` picks
    the plant's equations; with "exact" the arm controller's
    ``arm_acceleration_*`` outputs feed the plant too.

    Subsystems: ``planar.plant``, ``planar.helicopter_controller``,
    ``planar.arm_controller``, ``planar.energy`` (a Drake ``Integrator``,
    state H in J, initially 0). Exported outputs: ``state``,
    ``interaction_force``, ``power``, ``energy``, ``lift_force``,
    ``torque``, ``desired_attitude``, ``arm_rate``. No inputs. Purely
    continuous and scalar-convertible, so ``Linearize`` works on it.
    """
    params = PlanarParams() if params is None else params
    controller_params = PlanarControllerParams() if controller_params is None else controller_params
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("planar.plant", PlanarHelicopterArm(params))
    heli = builder.AddNamedSystem("planar.helicopter_controller", PlanarHelicopterController(params, controller_params))
    arm = builder.AddNamedSystem("planar.arm_controller", PlanarArmController(controller_params))
    energy = builder.AddNamedSystem("planar.energy", Integrator(1))

    state = plant.GetOutputPort("state")
    builder.Connect(state, heli.GetInputPort("state"))
    builder.Connect(state, arm.GetInputPort("state"))
    builder.Connect(heli.GetOutputPort("lift_force"), plant.GetInputPort("lift_force"))
    builder.Connect(heli.GetOutputPort("torque"), plant.GetInputPort("torque"))
    builder.Connect(arm.GetOutputPort("arm_rate"), plant.GetInputPort("arm_rate"))
    if params.dynamics == "exact":
        for name in ("arm_acceleration_bias", "arm_acceleration_gain"):
            builder.Connect(arm.GetOutputPort(name), plant.GetInputPort(name))
    builder.Connect(plant.GetOutputPort("power"), energy.get_input_port())

    builder.ExportOutput(state, "state")
    builder.ExportOutput(plant.GetOutputPort("interaction_force"), "interaction_force")
    builder.ExportOutput(plant.GetOutputPort("power"), "power")
    builder.ExportOutput(energy.get_output_port(), "energy")
    for name in ("lift_force", "torque", "desired_attitude"):
        builder.ExportOutput(heli.GetOutputPort(name), name)
    builder.ExportOutput(arm.GetOutputPort("arm_rate"), "arm_rate")
    diagram = builder.Build()
    diagram.set_name("planar_helicopter_arm")
    return diagram


# Outputs of compile_planar_loop, after the 8 states [PLANAR_STATE_NAMES, H].
COMPILED_OUTPUTS = ("interaction_force", "power", "desired_attitude")


def compile_planar_loop(params: PlanarParams | None = None, controller_params: PlanarControllerParams | None = None):
    """make_planar_diagram's closed loop as one Drake ``SymbolicVectorSystem``: the
    diagram converted with ``ToSymbolic`` and evaluated once on symbolic states, so its
    derivatives and outputs are expressions evaluated in C++, without a Python
    callback per evaluation (~10x faster to simulate; the same equations).

    State (8): PLANAR_STATE_NAMES then H (J). Output (11): the state, then F_int (N),
    the power F_int v_x (W) and theta_d (rad), COMPILED_OUTPUTS.
    """
    from pydrake.symbolic import Expression, MakeVectorContinuousVariable
    from pydrake.systems.primitives import SymbolicVectorSystem

    symbolic = make_planar_diagram(params, controller_params).ToSymbolic()
    context = symbolic.CreateDefaultContext()
    x = MakeVectorContinuousVariable(len(PLANAR_STATE_NAMES) + 1, "x")
    context.SetContinuousState([Expression(v) for v in x])
    dynamics = symbolic.EvalTimeDerivatives(context).CopyToVector()
    outputs = [symbolic.GetOutputPort(name).Eval(context)[0] for name in COMPILED_OUTPUTS]
    return SymbolicVectorSystem(
        state=x, dynamics=dynamics, output=np.concatenate([[Expression(v) for v in x], outputs])
    )


# Integration settings of simulate_energy_flow: Drake's adaptive RK3 with
# error control at this relative accuracy and step bound.
ENERGY_FLOW_ACCURACY = 1e-8  # Drake integrator target accuracy, unitless
ENERGY_FLOW_MAX_STEP = 0.01  # s
ENERGY_FLOW_LOG_PERIOD = 0.01  # s


@dataclass(frozen=True)
class EnergyFlowResult:
    """Logged closed-loop run. Arrays share the time axis ``time`` (s):
    ``states`` (N, 7; PLANAR_STATE_NAMES), ``interaction_force`` F_int
    (N,), N; ``power`` F_int v_x (N,), W; ``energy`` H (N,), J."""

    time: np.ndarray
    states: np.ndarray
    interaction_force: np.ndarray
    power: np.ndarray
    energy: np.ndarray
    v_max: float  # |v_x(0)|, m/s
    k_v: float  # the run's outer gain, 1/s
    k_v_bound: float  # eq. (10) with v_max (inf if v_max == 0), 1/s
    # Why a guarded run was stopped early (None: it ran its full duration).
    divergence: str | None = None
    # The run's equations of motion (PlanarParams.dynamics).
    dynamics: str = "paper"

    def state(self, name: str) -> np.ndarray:
        """The logged trajectory of one state, by name."""
        return self.states[:, state_index(name)]


def _energy_flow_diagram(params, controller_params, log_period: float, compiled: bool):
    """(diagram, the loop in it, its loggers by name) of simulate_energy_flow: the
    compiled C++ loop with one logger of its outputs, or the diagram of Python systems
    with a logger per output."""
    builder = DiagramBuilder()
    if compiled:
        loop = builder.AddNamedSystem("planar", compile_planar_loop(params, controller_params))
        loggers = {"outputs": LogVectorOutput(loop.get_output_port(), builder, log_period)}
    else:
        loop = builder.AddNamedSystem("planar", make_planar_diagram(params, controller_params))
        loggers = {
            name: LogVectorOutput(loop.GetOutputPort(name), builder, log_period)
            for name in ("state", "interaction_force", "power", "energy")
        }
    for name, logger in loggers.items():
        logger.set_name(f"log.{name}")
    diagram = builder.Build()
    diagram.set_name("planar_energy_flow")
    return diagram, loop, loggers


def _read_energy_logs(loggers, context, compiled: bool):
    """(time, states, H, F_int, power) from the loggers of _energy_flow_diagram."""
    n = len(PLANAR_STATE_NAMES)
    if compiled:
        log = loggers["outputs"].FindLog(context)
        data = log.data()
        return (log.sample_times().copy(), data[:n].T.copy(), data[n].copy(), data[n + 1].copy(), data[n + 2].copy())
    logs = {name: logger.FindLog(context) for name, logger in loggers.items()}
    return (
        logs["state"].sample_times().copy(),
        logs["state"].data().T.copy(),
        logs["energy"].data()[0].copy(),
        logs["interaction_force"].data()[0].copy(),
        logs["power"].data()[0].copy(),
    )


def simulate_energy_flow(
    params: PlanarParams | None,
    controller_params: PlanarControllerParams | None,
    x0,
    duration: float,
    *,
    accuracy: float = ENERGY_FLOW_ACCURACY,
    max_step_size: float = ENERGY_FLOW_MAX_STEP,
    log_period: float = ENERGY_FLOW_LOG_PERIOD,
    max_tilt: float | None = None,
    max_steps: int | None = None,
    compiled: bool = True,
) -> EnergyFlowResult:
    """Simulates make_planar_diagram from the plant state ``x0`` (7,
    PLANAR_STATE_NAMES; H starts at 0) for ``duration`` s and logs the
    state, F_int, the power and H (eq. 7) every ``log_period`` s. Drake's
    RK3 with error control (``accuracy``, ``max_step_size``).

    Guards (off by default): ``max_tilt`` (rad) stops a run whose |theta| reaches it,
    or whose desired attitude reaches ±π/2 (the controller's validity ends there), or
    whose state is not finite; ``max_steps`` stops a stalled run. A stopped run ends at
    the stopping time and says why in ``divergence``. A monitor that never fires does
    not change the numbers.

    ``compiled`` (default): simulate compile_planar_loop's C++ system; else the diagram
    of Python systems (the same equations; tests/test_planar.py compares the two)."""
    params = PlanarParams() if params is None else params
    controller_params = PlanarControllerParams() if controller_params is None else controller_params
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    if x0.shape != (len(PLANAR_STATE_NAMES),):
        raise ConfigError(f"x0: must have {len(PLANAR_STATE_NAMES)} entries {PLANAR_STATE_NAMES}, got shape {x0.shape}")
    _require_positive("simulate_energy_flow", "duration", duration)
    diagram, loop, loggers = _energy_flow_diagram(params, controller_params, log_period, compiled)
    simulator = Simulator(diagram)
    ApplySimulatorConfig(
        SimulatorConfig(
            integration_scheme="runge_kutta3", max_step_size=max_step_size, accuracy=accuracy, use_error_control=True
        ),
        simulator,
    )
    context = simulator.get_mutable_context()
    if compiled:
        loop.GetMyMutableContextFromRoot(context).SetContinuousState(np.r_[x0, 0.0])
    else:
        plant = loop.GetSubsystemByName("planar.plant")
        plant.GetMyMutableContextFromRoot(context).SetContinuousState(x0)
        energy = loop.GetSubsystemByName("planar.energy")
        energy.set_integral_value(energy.GetMyMutableContextFromRoot(context), [0.0])
    if max_tilt is not None or max_steps is not None:
        simulator.set_monitor(_divergence_monitor(diagram, loop, max_tilt, max_steps, compiled))
    simulator.Initialize()
    status = simulator.AdvanceTo(duration)
    divergence = None
    if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
        divergence = status.message()

    time, states, energy_J, interaction, power = _read_energy_logs(loggers, context, compiled)
    v_max = abs(float(x0[state_index("v_x")]))
    return EnergyFlowResult(
        divergence=divergence,
        time=time,
        states=states,
        interaction_force=interaction,
        power=power,
        energy=energy_J,
        dynamics=params.dynamics,
        v_max=v_max,
        k_v=controller_params.k_v,
        k_v_bound=(kv_bound(params.g, v_max) if v_max > 0.0 else math.inf),
    )


def _divergence_monitor(diagram, loop, max_tilt, max_steps, compiled):
    """Simulator monitor of simulate_energy_flow's guards (see there)."""
    max_tilt = math.pi / 2 if max_tilt is None else max_tilt
    theta_index = state_index("theta")
    if compiled:
        theta_d_index = len(PLANAR_STATE_NAMES) + 1 + COMPILED_OUTPUTS.index("desired_attitude")
        output = loop.get_output_port()

        def desired_theta(loop_context):
            return output.Eval(loop_context)[theta_d_index]
    else:
        desired_attitude = loop.GetOutputPort("desired_attitude")

        def desired_theta(loop_context):
            return desired_attitude.Eval(loop_context)[0]

    steps = [0]

    def monitor(root_context):
        steps[0] += 1
        loop_context = loop.GetMyContextFromRoot(root_context)
        x = loop_context.get_continuous_state_vector().CopyToVector()
        if not np.all(np.isfinite(x)):
            reason = "non-finite state"
        elif abs(x[theta_index]) >= max_tilt:
            reason = f"|theta| reached {max_tilt:.4g} rad"
        elif abs(desired_theta(loop_context)) >= math.pi / 2:
            reason = "|theta_d| reached pi/2 (g + a_y <= 0: outside the controller's validity)"
        elif max_steps is not None and steps[0] > max_steps:
            reason = f"more than {max_steps} integrator steps (stalled)"
        else:
            return EventStatus.Succeeded()
        return EventStatus.ReachedTermination(diagram, f"{reason} at t = {root_context.get_time():.4g} s")

    return monitor
