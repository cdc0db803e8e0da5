r"""Flapping rotor: first-order tip-path-plane dynamics per lift rotor (``rotor.model: flapping``).

The lumped model (``rotor.RotorDynamics``) puts the rotor's 90° phase shift into a
gyroscopic torque ``-ω × h`` on the fuselage and the hub torques behind a lag. In a
real rotor the phase shift comes from blade flapping: cyclic pitch tilts the
tip-path plane (TPP) about 90° later in azimuth, a shaft rotation leaves the disc
behind, and the hub moment follows the tilt of the disc relative to the shaft. This
module models that, the way flight-dynamics codes do (Chen 1980; Talbot et al. 1982;
Padfield, *Helicopter Flight Dynamics*, 2nd ed., §3.2; Johnson, *Helicopter Theory*,
ch. 5 and 11; ArduPilot ``SIM_Helicopter`` with τ_f ≈ 0.07 s; JSBSim ``FGRotor``).

Derivation (one rotor; hover; rigid blades with a centre flap spring)
--------------------------------------------------------------------
Shaft frame S: z_S = n (the shaft axis, up), x_S the fuselage x axis projected on the
disc plane, y_S = z_S × x_S. The rotor spins at Ω s about n (Ω > 0; s = +1
counter-clockwise seen from above, −1 clockwise); blade k is at azimuth
ψ_k = sΩt + 2πk/N, measured from x_S about z_S (a geometric angle, not the textbook
"from aft"). A blade is a uniform rod, flap inertia I_b = m_b R²/3 about the hub, flap
angle β (up), flap spring K_β (an elastomeric hingeless hub; a hinge offset e acts like
K_β = e M_β Ω²). The fuselage turns at ω = (p, q, r) (components in S).

*Blade equation.* With the blade's unit vector e = (cos β cos ψ, cos β sin ψ, sin β)
and its flap axis f = (sin ψ, −cos ψ, 0) (a rotation about f raises the blade),
Lagrange's equation for T = ½ I_b |ė|² (ė in the inertial frame), linear in β and ω,
is::

    β̈ + λ_β² Ω² β + 2 sΩ (p cos ψ + q sin ψ) [+ ṗ sin ψ − q̇ cos ψ] = M_aero / I_b,
    λ_β² = 1 + K_β/(I_b Ω²).

The bracket is the blades' own inertia turning with the shaft; models/README.md §5
keeps that inertia in the fuselage body, so it is left out here (it is of order
ω/2Ω of the gyroscopic term). Blade-element lift in hover (uniform inflow λ_i, lift
slope a, chord c; the blade's absolute flap rate β̇ + ω·f lowers its angle of
attack)::

    M_aero / I_b = (γ Ω²/8) [θ − 4λ_i/3 − (β̇ + p sin ψ − q cos ψ)/Ω],
    γ = ρ a c R⁴ / I_b   (Lock number).

*Tip-path plane.* β = β_0 + β_c cos ψ + β_s sin ψ (multiblade coordinates, exact
for N ≥ 3, the rotor average for N = 2, whose 2/rev terms are left out). Collect
the cos ψ and sin ψ terms, drop β̈_c, β̈_s (the disc modes at ~Ω and ~2Ω are far above
the body modes: the "first-order" TPP model), divide by 2sΩ and multiply by
τ_f = 16/(γΩ). With the disc tilt relative to the shaft as a small rotation
a = (a_x, a_y) about (x_S, y_S) — a_x = β_s, a_y = −β_c, the disc normal
d = n − a_x y_S + a_y x_S — and J = [[0, −1], [1, 0]] (a quarter turn, J a = z_S × a)::

    M ȧ = −K a + u − M ω_⊥,        M = τ_f I + (s/Ω) J,    K = I + s S_β J,
    S_β = 8 (λ_β² − 1)/γ   (Padfield's stiffness number),

where ω_⊥ = (ω·x_S, ω·y_S) and the cyclic input u = s (θ_c, θ_s) is the feathering
θ = θ_c cos ψ + θ_s sin ψ written as the tilt it would give a spring-less rotor.
Cos ψ feathering (pitch largest over x_S) gives the tilt a_x: the largest flap is
90° later in azimuth — the 90° phase shift (with a spring, atan(1/S_β) instead). In the
form the integrator uses::

    ȧ = −ω_⊥ + M⁻¹ K (â − a),        â = K⁻¹ u (the commanded tilt),

so without aerodynamics or spring the disc keeps its attitude in space (ȧ = −ω_⊥), and
otherwise it returns to â with the rate −Re λ, λ = −(1 + i s S_β)/(τ_f + i s/Ω) the
eigenvalue (J acting as i): −Re λ = (τ_f + S_β/Ω)/(τ_f² + 1/Ω²) ≈ 1/τ_f. Keeping
(s/Ω) J ȧ is the exact β̈-free result; the conventional form drops it (a γ/16 change)
and reads τ_f ȧ = −a + u − τ_f ω_⊥ − (s/Ω) J ω_⊥ + coupling(a): the p/Ω and q/Ω
cross terms of the quasi-steady flapping.

*Quasi-steady limit* (constant rates): a = â − K⁻¹ M ω_⊥, i.e. with
K⁻¹ = (I − s S_β J)/(1 + S_β²)::

    a − â = −[(τ_f + S_β/Ω) ω_⊥ + s (1/Ω − S_β τ_f) J ω_⊥] / (1 + S_β²).

A roll rate p lags the disc behind the shaft by (τ_f + S_β/Ω) p/(1 + S_β²) (the
rotor's roll damping) and tilts it off-axis by s (S_β τ_f − 1/Ω) p/(1 + S_β²) about
y_S: aerodynamics precess the disc to follow the shaft, and only the off-axis part
that the hub spring has to supply reaches the fuselage. The off-axis hub moment
changes sign at S_β τ_f Ω = 1 (S = 128 (λ_β² − 1)/γ² = 1); both airframes here are
above it (same sign as the gyroscope, ~7 % of its size).

*The agreement limit.* With the aerodynamics removed (γ → 0) the spring carries all:
S_β → ∞, K⁻¹ M → −(s/S_β) J τ_f, so a = (2s/((λ_β² − 1) Ω)) J ω_⊥ and the spring
moment K_hub a = N I_b Ω s J ω_⊥ = (I_r Ω s n) × ω = −ω × h: exactly the lumped
gyroscope (h = I_r Ω n, I_r = N I_b), at any hub stiffness at DC; a stiff hub puts
the flap mode ((λ_β² − 1) Ω/2 in this model) far above the body modes, so the
frequency responses agree over the band of interest too.

Moments and forces on the fuselage (per lift rotor)
---------------------------------------------------
* Hub moment of the flap springs: Σ_k K_β β_k f_k = K_hub (a_x x_S + a_y y_S),
  K_hub = N K_β / 2 (N = 2: the average over a revolution).
* The thrust along the disc normal, T d, applied at the hub p: force T d, moment
  p × T d about Ho (the tilt's moment T (p × (d − n)) adds to the spring's).
* T = lift / Σ n_z per rotor, the lift behind its lag as in the lumped model; the
  yaw torque (tail rotor with its side force, or the Flettner's differential torque)
  behind its lag as in the lumped model; drag torque and linear damping options as there.

Commanded hub torque to cyclic
------------------------------
At zero rates and steady state a = â, and the moment about Ho is G(T) â with
G_i = K_hub [x_S, y_S] + T_i [p_i ×] [−y_S, x_S] (3×2 per rotor, thrust T_i from the
lift state). The commanded roll/pitch torque τ_c (in H) maps to the tilts through the
minimum-norm inverse â = G_rᵀ (G_r G_rᵀ)⁻¹ b of that steady relation, with
b = τ_c (rows roll, pitch: one rotor) or b = (τ_c, 0) (rows roll, pitch, yaw: two
rotors, whose tilts must not fight the yaw loop). So at DC and zero rates a commanded
torque gives the same hub moment as the lumped model, and the controllers stay as they
are. The lumped model's ``torque_bandwidth_hz`` is not used: the TPP is that lag.

Frames and units: everything in H (x forward, y left, z up) about Ho; tilts in rad;
moments N m; forces N. The rotor data (N, m_b, R, c, a, Ω, K_β) come from
``RotorConfig.blades(airframe)`` (``config.ROTOR_BLADES``; models/README.md §7).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.cpp_param import List
from pydrake.common.value import Value
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from aerial_manip.core.config import ConfigError, RotorConfig
from aerial_manip.core.frames import FUSELAGE_STATE_SIZE, body_rates, cross3
from aerial_manip.physics.applied_wrench import AppliedWrench, wrench_H_to_W
from aerial_manip.physics.faults import FaultWindow
from aerial_manip.physics.rotor import (
    LIMIT_NAMES,
    RotorDynamics,
    RotorLayout,
    RotorLimits,
    add_drag_and_damping,
    limit_scale,
    saturate_lower,
    saturate_norm,
    saturate_upper,
    scalar_value,
)

# The quarter turn J a = z_S × a in the disc plane's (x_S, y_S) coordinates.
_J = np.array([[0.0, -1.0], [1.0, 0.0]])


def shaft_axes(n_H) -> tuple[np.ndarray, np.ndarray]:
    """(x_S, y_S): the fuselage x axis projected on the plane normal to the shaft n_H, and
    y_S = n × x_S (unit vectors in H)."""
    n = np.asarray(n_H, float) / np.linalg.norm(n_H)
    x = np.array([1.0, 0.0, 0.0]) - n[0] * n
    x /= np.linalg.norm(x)
    return x, np.cross(n, x)


def _inverse(A):
    """Inverse of a 2×2 or 3×3 matrix of any scalar type (adjugate over determinant)."""
    if len(A) == 2:
        det = A[0][0] * A[1][1] - A[0][1] * A[1][0]
        return np.array([[A[1][1], -A[0][1]], [-A[1][0], A[0][0]]]) / det
    a, b, c = A[0], A[1], A[2]
    bc = cross3(b, c)
    return np.array([bc, cross3(c, a), cross3(a, b)]).T / (a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2])


@TemplateSystem.define("FlappingRotorDynamics_")
def FlappingRotorDynamics_(T):

    class Impl(LeafSystem_[T]):
        """Tip-path-plane flapping of each lift rotor (derivation: module docstring).

        State (continuous): [lift (N, net force along z_H, first-order lag of
        ``lift_bandwidth_hz``), yaw torque (N m, lag of ``yaw_bandwidth_hz``), then per
        lift rotor its tilt (a_x, a_y) relative to the shaft, rad, about (x_S, y_S)].

        Inputs as ``RotorDynamics``: ``lift_command`` (1, N), ``hub_torque_command`` (2,
        N m, roll and pitch in H; mapped to cyclic by the inverse steady relation),
        ``yaw_torque_command`` (1, N m), ``fuselage_state`` (12).

        Limits (``rotor.limits``, ``RotorLimits``): the lift command is clipped to the smaller
        of the lift at the blades' stall loading and the lift the engine's power holds, the
        yaw-torque command to the tail rotor's range (or the Flettner's differential torque)
        at the lift state, and each rotor's commanded tilt â to the flap stop β_max (its
        length; the azimuth kept), so the hub moment is limited where the disc is (the
        disc's own lag behind a turning shaft, the gyroscopic part, can carry it past the
        stop: no stop in the flap equations); ``limit_windows`` (fault injection,
        simulation only) scale them down over their time windows.

        Outputs: ``spatial_force`` (the wrench on the fuselage about Ho, expressed in W),
        ``wrench_H`` (6, the same as [τ; f] in H), ``generated`` (4: lift N; roll and
        pitch moment about Ho, N m in H, that the disc tilts produce — springs plus the
        tilted thrust —, the lumped model's hub torques; yaw torque N m), ``flapping``
        (2 per lift rotor: a_x, a_y in rad), ``saturation`` (4, ``rotor.LIMIT_NAMES``: 1
        where the lift command is beyond the stall lift / a commanded tilt at the flap stop
        / the lift command beyond the power lift / the yaw command outside its range).

        .. pydrake_system::

            name: FlappingRotorDynamics
            input_ports:
            - lift_command
            - hub_torque_command
            - yaw_torque_command
            - fuselage_state
            output_ports:
            - spatial_force
            - wrench_H
            - generated
            - flapping
            - saturation
        """

        def _construct(
            self, layout: RotorLayout, rotor: RotorConfig, limit_windows: tuple[FaultWindow, ...] = (), converter=None
        ):
            LeafSystem_[T].__init__(self, converter)
            self._layout = layout
            self._rotor = rotor.for_airframe(layout.airframe)
            self.limits = RotorLimits.of(layout, rotor) if rotor.limits else None
            self._limit_windows = tuple(limit_windows)
            blades = rotor.blades(layout.airframe)
            rho = self._rotor.air_density_kg_m3
            omega = blades.speed_rad_s
            self.flapping_time_constant_s = blades.flapping_time_constant_s(rho)
            self.lock_number = blades.lock_number(rho)
            self.stiffness_number = blades.stiffness_number(rho)
            self.hub_stiffness_N_m_rad = blades.hub_stiffness_N_m_rad
            tau, S_beta, K_hub = self.flapping_time_constant_s, self.stiffness_number, self.hub_stiffness_N_m_rad
            self._thrust_per_lift = layout.thrust_per_lift
            self._yaw_wrench = layout.yaw_wrench_per_torque()
            # Per lift rotor, all in H: hub p, shaft n, rows [x_S; y_S] (ω_⊥ = P ω),
            # d(d)/da = [−y_S, x_S], M⁻¹K of the TPP equation, and the spring moment map.
            self._rotors = []
            for p_H, n_H, sign in layout.lift_rotors:
                x_S, y_S = shaft_axes(n_H)
                M = tau * np.eye(2) + (sign / omega) * _J
                K = np.eye(2) + sign * S_beta * _J
                tilt_to_normal = np.column_stack([-y_S, x_S])
                self._rotors.append(
                    dict(
                        p=np.asarray(p_H, float),
                        n=np.asarray(n_H, float),
                        P=np.vstack([x_S, y_S]),
                        dn=tilt_to_normal,
                        MinvK=np.linalg.solve(M, K),
                        KinvM=np.linalg.solve(K, M),
                        spring=K_hub * np.column_stack([x_S, y_S]),
                        thrust_moment=np.array([np.cross(p_H, column) for column in tilt_to_normal.T]).T,
                    )
                )
            # Moment rows the allocation holds: roll, pitch (and yaw with two rotors).
            self._rows = [0, 1] if len(self._rotors) == 1 else [0, 1, 2]
            self._applied = AppliedWrench(T, [(layout.fuselage_body_index, np.zeros(3))])
            self._lag_rates = 2.0 * np.pi * np.array([self._rotor.lift_bandwidth_hz, self._rotor.yaw_bandwidth_hz])
            self._lift_port = self.DeclareVectorInputPort("lift_command", 1)
            self._hub_port = self.DeclareVectorInputPort("hub_torque_command", 2)
            self._yaw_port = self.DeclareVectorInputPort("yaw_torque_command", 1)
            self._fuselage_port = self.DeclareVectorInputPort("fuselage_state", FUSELAGE_STATE_SIZE)
            self._num_tilts = 2 * len(self._rotors)
            self.DeclareContinuousState(2 + self._num_tilts)
            state_only = {self.xc_ticket(), self._fuselage_port.ticket()}
            self.DeclareAbstractOutputPort(
                "spatial_force",
                lambda: Value[List[ExternallyAppliedSpatialForce_[T]]]([]),
                self._calc_spatial_force,
                prerequisites_of_calc=state_only,
            )
            self.DeclareVectorOutputPort("wrench_H", 6, self._calc_wrench_H, prerequisites_of_calc=state_only)
            self.DeclareVectorOutputPort("generated", 4, self._calc_generated, prerequisites_of_calc={self.xc_ticket()})
            self.DeclareVectorOutputPort(
                "flapping", self._num_tilts, self._calc_flapping, prerequisites_of_calc={self.xc_ticket()}
            )
            self.DeclareVectorOutputPort(
                "saturation",
                len(LIMIT_NAMES),
                self._calc_saturation,
                prerequisites_of_calc={
                    self.xc_ticket(),
                    self._lift_port.ticket(),
                    self._hub_port.ticket(),
                    self._yaw_port.ticket(),
                    self.time_ticket(),
                },
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._layout, other._rotor, other._limit_windows, converter=converter)

        def _scale(self, context) -> float:
            """The factor on the limits at the context's time (fault windows), 1 without."""
            return limit_scale(self._limit_windows, context.get_time()) if self._limit_windows else 1.0

        def _lift_and_yaw_commands(self, context, lift_state):
            """[lift, yaw torque] commands, saturated (``RotorLimits``; the yaw range at the
            lift state ``lift_state``)."""
            lift, yaw = self._lift_port.Eval(context)[0], self._yaw_port.Eval(context)[0]
            if self.limits is None:
                return np.array([lift, yaw])
            scale = self._scale(context)
            low, high = self.limits.yaw_torque_bounds(self._thrust_per_lift * lift_state, scale)
            return np.array(
                [saturate_upper(lift, scale * self.limits.max_lift_N), saturate_upper(saturate_lower(yaw, low), high)]
            )

        def _target_tilts(self, context, lift):
            """The commanded tilts â (n_rotors, 2), each within the flap stop."""
            target = self.commanded_tilts(self._thrust_per_lift * lift, self._hub_port.Eval(context))
            if self.limits is None:
                return target
            stop = self._scale(context) * self.limits.max_flap_angle_rad
            return np.array([saturate_norm(a, stop) for a in target])

        def limits_binding(self, context) -> list[str]:
            """Which limits bind in this system's ``context`` (``rotor.LIMIT_NAMES``, float
            values): "lift" / "power" (the lift command at or beyond the stall / power lift),
            "hub_torque" (a commanded tilt at the flap stop), "yaw_torque" (the yaw command at
            or outside its range)."""
            if self.limits is None:
                return []
            scale, limits = self._scale(context), self.limits
            lift, _, _ = self._state(context)
            command = scalar_value(self._lift_port.Eval(context)[0])
            yaw = scalar_value(self._yaw_port.Eval(context)[0])
            tilts = self.commanded_tilts(self._thrust_per_lift * lift, self._hub_port.Eval(context))
            largest = max(float(np.hypot(scalar_value(a[0]), scalar_value(a[1]))) for a in tilts)
            low, high = (
                scalar_value(v) for v in limits.yaw_torque_bounds(self._thrust_per_lift * scalar_value(lift), scale)
            )
            margin = 1e-9 * max(abs(low), abs(high), 1.0)
            binding = dict(
                lift=command >= scale * limits.stall_lift_N * (1.0 - 1e-9),
                hub_torque=largest >= scale * limits.max_flap_angle_rad * (1.0 - 1e-9),
                power=command >= scale * limits.power_lift_N * (1.0 - 1e-9),
                yaw_torque=not (low + margin < yaw < high - margin),
            )
            return [name for name in LIMIT_NAMES if binding[name]]

        def _calc_saturation(self, context, output):
            binding = self.limits_binding(context)
            output.SetFromVector([1.0 if name in binding else 0.0 for name in LIMIT_NAMES])

        def _state(self, context):
            """(lift N, yaw torque N m, tilts (n_rotors, 2) rad) from the context."""
            x = context.get_continuous_state_vector().CopyToVector()
            return x[0], x[1], np.reshape(x[2:], (len(self._rotors), 2))

        def tilt_moment_maps(self, thrust):
            """Per lift rotor, G_i (3×2): moment about Ho (N m, in H) per rad of tilt at a
            thrust of ``thrust`` N per rotor (springs plus the tilted thrust)."""
            return [r["spring"] + thrust * r["thrust_moment"] for r in self._rotors]

        def quasi_steady_rate_moment_H(self, thrust: float) -> np.ndarray:
            """C (3×3, N m s/rad): the moment about Ho (in H) of the disc tilts per body rate
            (in H) once the discs have settled, at ``thrust`` N per rotor: with
            a − â = −K⁻¹ M ω_⊥, C = −Σ G_i K_i⁻¹ M_i [x_S; y_S]. The lumped model's is
            [h×] (−ω × h = h × ω); here the symmetric part is the rotor's rate damping."""
            maps = self.tilt_moment_maps(float(thrust))
            return -sum(G @ r["KinvM"] @ r["P"] for G, r in zip(maps, self._rotors))

        def commanded_tilts(self, thrust, torque_H):
            """â (n_rotors, 2), rad: the steady tilts that give the roll/pitch moment
            ``torque_H`` (2, N m in H) about Ho (and no yaw moment with two rotors)."""
            G = np.hstack(self.tilt_moment_maps(thrust))[self._rows]
            b = np.concatenate([torque_H, [0.0 * torque_H[0]]])[: len(self._rows)]
            return np.reshape(G.T @ (_inverse(G @ G.T) @ b), (len(self._rotors), 2))

        def DoCalcTimeDerivatives(self, context, derivatives):
            lift, yaw, tilts = self._state(context)
            s = self._fuselage_port.Eval(context)
            _, w_H = body_rates(s)
            commands = self._lift_and_yaw_commands(context, lift)
            lag = self._lag_rates * (commands - np.array([lift, yaw]))
            target = self._target_tilts(context, lift)
            rates = [-(r["P"] @ w_H) + r["MinvK"] @ (target[i] - tilts[i]) for i, r in enumerate(self._rotors)]
            derivatives.get_mutable_vector().SetFromVector(np.concatenate([lag] + rates))

        def tilt_moment_H(self, context):
            """Moment about Ho (N m, in H) of the disc tilts: springs plus the tilted thrust."""
            lift, _, tilts = self._state(context)
            maps = self.tilt_moment_maps(self._thrust_per_lift * lift)
            return sum(G @ a for G, a in zip(maps, tilts))

        def wrench_H_and_rotation(self, context):
            """([τ; f] about Ho in H, R_WH) from the state and the fuselage motion."""
            lift, yaw, tilts = self._state(context)
            s = self._fuselage_port.Eval(context)
            R_WH, w_H = body_rates(s)
            thrust = self._thrust_per_lift * lift
            wrench = self._yaw_wrench * yaw
            for r, a in zip(self._rotors, tilts):
                f = thrust * (r["n"] + r["dn"] @ a)
                wrench = wrench + np.concatenate([cross3(r["p"], f) + r["spring"] @ a, f])
            add_drag_and_damping(wrench, self._layout, self._rotor, thrust, w_H, R_WH.T @ s[9:12])
            return wrench, R_WH

        def _calc_wrench_H(self, context, output):
            wrench, _ = self.wrench_H_and_rotation(context)
            output.SetFromVector(wrench)

        def _calc_generated(self, context, output):
            lift, yaw, _ = self._state(context)
            moment = self.tilt_moment_H(context)
            output.SetFromVector([lift, moment[0], moment[1], yaw])

        def _calc_flapping(self, context, output):
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector()[2:])

        def _calc_spatial_force(self, context, output):
            wrench, R_WH = self.wrench_H_and_rotation(context)
            self._applied.write(output, wrench_H_to_W(wrench, R_WH))

    return Impl


FlappingRotorDynamics = FlappingRotorDynamics_[None]


def rotor_dynamics(
    layout: RotorLayout, rotor: RotorConfig, time_step: float = 0.0, limit_windows: tuple[FaultWindow, ...] = ()
):
    """The rotor system that ``rotor.model`` names: ``RotorDynamics`` ("lumped") or
    ``FlappingRotorDynamics`` ("flapping"), for the rotors of ``layout``; ``time_step`` > 0
    (s): the lumped rotor's lags discrete, for a discrete plant (the flapping rotor is
    continuous only: its disc modes want an error-controlled integrator);
    ``limit_windows``: the rotor's limits scaled down over time (fault injection)."""
    if rotor.model != "flapping":
        return RotorDynamics(layout, rotor, time_step, limit_windows)
    if time_step > 0.0:
        raise ConfigError(
            "scenario.rotor.model: the flapping rotor runs with a continuous plant only; "
            "set the simulation's plant time step to 0"
        )
    return FlappingRotorDynamics(layout, rotor, limit_windows)
