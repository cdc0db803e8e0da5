"""Atmospheric turbulence (Dryden, MIL-F-8785C low altitude) and the loads the wind causes.

Two systems, parameters in ``config.TurbulenceConfig``:

* ``DrydenWind`` — output ``wind_velocity_W`` (3, m/s, in W): a mean wind plus Dryden
  turbulence, a pure function of time, zero until ``start_s`` and faded in by a raised
  cosine over ``ramp_s``. It has no state, so a diagram holding it trims at t = 0 exactly
  as without it.
* ``AerodynamicLoads`` — inputs ``fuselage_state`` (12, the true state), ``wind_velocity_W``
  (3, m/s) and ``lift`` (1, N, the rotor's generated lift); output ``spatial_force`` on the
  fuselage (and ``wrench_H``): fuselage drag (quadratic, and about the rotor's downwash
  where the fuselage sits in the wake) plus the rotor's linear response to the relative
  wind. Zero relative wind gives exactly zero load; its derivatives do not vanish (the
  rotor's speed and heave damping, the wake's drag), so they enter a hover linearisation.

``turbulence_forces`` (``TurbulenceForce``, ``add_turbulence``) adds both to a closed loop
through ``closed_loop.add_helicopter``'s ``extra_forces`` (hover/diagram.py,
mission/diagram.py) when ``scenario.turbulence.enabled``.

1. The turbulence (MIL-F-8785C §3.7.2.3; MIL-HDBK-1797 App. A, "Dryden form")
----------------------------------------------------------------------------
Low altitude, h in ft (10 ≤ h ≤ 1000, ``TURBULENCE_ALTITUDE_RANGE_M``):

    L_w = h,   L_u = L_v = h / (0.177 + 0.000823 h)^1.2                       (ft)
    σ_w = 0.1 W20,   σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4

W20, the wind speed at 20 ft, sets the intensity: 15 / 30 / 45 kt for light / moderate /
severe (``TURBULENCE_W20_KT``; or ``wind_speed_at_20ft_m_s``). At the default 10 m
(32.8 ft), light: L_u = L_v = 67.4 m, L_w = 10 m, σ_u = σ_v = 1.46 m/s, σ_w = 0.77 m/s.

*One reference wind.* W20 is the input; the mean wind at the helicopter's height comes
from it through the spec's low-altitude profile (MIL-F-8785C §3.7.3; the same law as
MATLAB's Wind Shear Model), u(h) = W20 ln(h/z0)/ln(20 ft/z0), z0 = 0.15 ft (Category C:
``TurbulenceConfig.mean_wind_speed_m_s``), along ``mean_wind_direction_W``. Light at 10 m:
7.72 m/s × 1.101 = 8.50 m/s. (Before, a free 3 m/s mean carried the 15 kt intensity:
σ_u/V = 0.49 instead of 0.17, τ_u = 22 s instead of 7.9 s.) Moderate (30 kt) at 10 m
would be 17.0 m/s, past the hover models' 16.75 m/s (μ = 0.1, ``Scenario.validate``
rejects it); moderate holds below 9.25 m, severe (23.2 m/s already at 20 ft, 19.9 m/s at
10 ft) nowhere in the range. The axes: u along the mean wind, w up
(z_W), v = w × u; the spec's spectra are one-sided in the spatial frequency Ω (rad/m),

    Φ_u(Ω) = σ_u² (2 L_u/π) / (1 + (L_u Ω)²)
    Φ_v(Ω) = σ_v² (L_v/π) (1 + 3 (L_v Ω)²) / (1 + (L_v Ω)²)²        (Φ_w alike with L_w, σ_w).

*Taylor's hypothesis.* The spec freezes this field in the air and lets the aircraft fly
through it at airspeed V. A hovering helicopter does not move; the mean wind carries the
frozen field past it, so the time frequency is ω = Ω V with V = |mean wind|. Then
time constants τ = L/V (light, 10 m, 8.50 m/s: τ_u = 7.93 s, τ_w = 1.18 s) and, one-sided in Hz,

    G_u(f) = 4 σ_u² τ_u / (1 + (2π f τ_u)²)
    G_v(f) = 2 σ_v² τ_v (1 + 3 (2π f τ_v)²) / (1 + (2π f τ_v)²)²        (∫₀^∞ G df = σ²):

a plateau 4σ²τ (u) or 2σ²τ (v, w), a break at f_b = V/(2π L), and −20 dB/decade above it
(u: first order; v, w: second order over the √3 zero, asymptote 3× the plateau's
extension). As V → 0 the correlation times grow without bound and the hypothesis fails
(it needs σ ≪ V; with the profile's mean wind σ_u/V = 0.17 at any intensity at 10 m, as
σ_u and V both scale with W20): the configuration rejects a mean wind below
``TURBULENCE_MIN_MEAN_WIND_M_S`` (0.5 m/s, a W20 below 0.45 m/s at 10 m). Not modelled: the spec's rotational gusts (p_g, q_g, r_g) and the averaging of
small eddies over the rotor disc (R = 1.6 m ≪ L_w = 10 m).

*Filters and their exact sampling.* Driven by unit-intensity white noise n(t)
(E n(t) n(s) = δ(t − s)) the shaping filters

    H_u(s) = σ_u √(2 τ_u) / (1 + τ_u s),    H_v(s) = σ_v √τ_v (1 + √3 τ_v s) / (1 + τ_v s)²

give exactly these spectra (G = 2 |H(j2πf)|²). Each is a linear SDE dx = A x dt + B dW,
y = C x. Between samples Δ = 1/``sample_rate_hz`` it is solved exactly:
x_{k+1} = Φ x_k + q_k, Φ = e^{AΔ}, q_k ~ N(0, Q_d), Q_d = ∫₀^Δ e^{As} B Bᵀ e^{Aᵀs} ds by
Van Loan's matrix exponential (IEEE TAC 23(3), 1978). x_0 is drawn from the stationary
covariance P (A P + P Aᵀ + B Bᵀ = 0), so every sample has exactly the spec's σ, whatever
the sample rate, and the record's statistics do not drift. The record (``record_s`` long)
is generated once at construction from seeded normals (one NumPy generator per axis,
``default_rng([seed, axis])``): a pure function of the configuration. Between samples the
wind is linearly interpolated (first-order hold); past the end the record is read
backwards and forwards again (time folded at its ends), which keeps the wind continuous
and, a stationary Gaussian process being time-reversible, its σ and spectrum.

*Measured* (2026-12-22, the consistent wind and the downwash drag against the free 3 m/s
mean and the wash-free drag before; 2 shared cores, ground truth): the main_tail's PD
hover under light turbulence (tests/test_hover.py's case) deviates at most 0.44 m and
2.96° in 2.5 s (before 0.16 m, 0.74°), 0.80 m and 3.07° in 20 s (0.32 m, 0.86°): the
steady 42 N of the 8.5 m/s mean offsets the PD loop by ~0.35 m. The soak (bench, with the
mission's position integral) over 60 s instead of its 600 s: 0.47 m and 0.064 rad, light
(its former moderate, 0.73 m and 0.068 rad, is now refused). The default mission with
``--turbulence light``: completed, grasped and pulled the pole as before, but the tcp error
rms 0.106 m (max 0.222 m; before 0.025 m, max 0.056 m), the helicopter's position
deviation rms 0.27 m (0.25 m), and it took 56.3 s to done (31.6 s), 23.4 s of it in
navigate against the headwind (7.3 s). No rotor limit bound in it.

2. The loads (``AerodynamicLoads``)
-----------------------------------
The relative air velocity at a point p of the fuselage (in H) is
v_a(p) = R_WHᵀ (wind_W − v_WHo_W) − ω_H × p.

*(a) Fuselage drag*, each body axis i with its equivalent flat-plate area f_i = Σ C_D A
and centre of pressure p_i (the form of Gavrilets, Mettler & Feron, AIAA GNC 2001, for a
small helicopter, with the rotor wash). The part k_i f_i of each area that lies in the
rotor's wake (``wake_fraction``, centre q_i: ``wake_centre_of_pressure_H_m``) meets the
air plus the downwash v_d, the rest (centre chosen so the axis keeps its moment f_i p_i)
the air alone:

    F_i = ½ ρ (1 − k_i) f_i |v_a(r_i)| v_a(r_i)·e_i
        + ½ ρ k_i f_i (|u(q_i)| u(q_i)·e_i + v_h² δ_iz),   u(q) = v_a(q) − v_d z_H,

along e_i, each part at its centre. v_h = √(T/(2ρπR²)) is momentum theory's hover
induced velocity at the rotor's thrust T (the ``lift`` input's share per rotor: 7.73 m/s
at 120 kg on the main_tail, 6.10 m/s under each Flettner rotor); v_d its value with an
in-plane air speed V through the disc (Glauert: v_d² = (√(V⁴ + 4 v_h⁴) − V²)/2; 5.81 m/s
in the 8.50 m/s mean wind). The v_h² δ_iz term takes away the calm-air download
½ρ k_z f_z v_h² (part of the trimmed lift), so calm air still gives no load. About hover
the wake part is linear in a gust: ∂F_x/∂v_x = ½ρ k_x f_x v_h, ∂F_y/∂v_y = ½ρ k_y f_y v_h
(main_tail 4.60 N s/m, twice the rotor's K_ip below; 5.35 for the whole side area),
∂F_z/∂v_z = ρ k_z f_z v_h (7.74 N s/m, 18 % of the rotor's heave damping); a 1.5 m/s side
gust loads the fuselage with 7.18 N, 4.6 times the 1.56 N of |v| v without the wash.

Which area is in the wake: the components within 0.8 R of a mast (the slipstream
contracts toward 0.78 R below the disc; the fuselage is 0.5–1 m under it), uniform inflow
including the mast. main_tail (0.8 R = 1.28 m): all of f_x (k = 1.0, q_x = (0.07, 0,
−0.06)); of f_y all but the fin (0.106 m²) and the boom aft of 1.28 m (0.050): k = 0.86,
q_y = (0.04, 0, −0.05); of f_z all but that boom part: k = 0.94, q_z = (0.04, 0, −0.07).
flettner (0.8 R = 1.16 m): all but the fins and stabiliser and the boom aft of 1.16 m:
k = (0.95, 0.83, 0.86), q = (0.06, 0, −0.01), (0.03, 0, −0.03), (0.01, 0, −0.06). The
Flettner's discs overlap over the fuselage, whose air sees both (up to √2 v_h): one
rotor's v_h is the lower bound used.

Derived from models/README.md §5: every bluff component's projection along x_H, y_H, z_H
(parts inside the shell's outline along that axis add nothing; C_D = 1.0 for boxes
(Hoerner, *Fluid-Dynamic Drag*, 1965: cube face-on 1.05, blocks 0.9-1.2) and for tubes
in cross-flow at Re ~1e4-1e5 with finite length (0.8-1.2), 1.2 for thin plates (fins):

    main_tail                          A_x     A_y     A_z    m²   centre in H [m]
    shell 1.30×0.45×0.50              0.225   0.650   0.585        (0.10, 0, 0)
    arm mount frame below the shell   0.058   0.058   —            (0, 0, −0.32)
    rotor head + mast above the shell 0.048   0.048   —            (0, 0, 0.40)
    tail boom r 0.04, L 1.30          —       0.104   0.104        (−1.25, 0, 0.20)
    tail fin/gearbox 0.25×0.35 plate  —       0.088   —   (×1.2)   (−1.90, 0, 0.35)
    skid tubes 2 × r 0.02, L 1.50     0.003   0.120   0.120        (0.05, 0, −0.42)
    cross bows 2 × Ø 0.04             0.072   0.027   0.036        (0.05, 0, −0.32)
    nose beyond the shell             —       0.020   0.020        (0.80, 0, −0.10)
    f = Σ C_D A                       0.41    1.13    0.87

    flettner
    shell 1.20×0.55×0.60              0.330   0.720   0.660        (0.05, 0, 0)
    arm wedge below the shell         0.038   0.038   —            (0.30, 0, −0.32)
    two masts above the shell         0.070   0.070   —            (0, 0, 0.425)
    tail boom r 0.04, L 0.80          —       0.064   0.064        (−0.95, 0, 0.10)
    twin fins 2×0.25×0.40, stabiliser
      0.60×0.20 (×1.2)                0.028   0.200   0.120        (−1.30, 0, 0.25)
    skid tubes 2 × r 0.02, L 1.30     0.003   0.104   0.104        (0.05, 0, −0.42)
    cross bows                        0.072   0.019   0.028        (0.05, 0, −0.32)
    nose beyond the shell             —       0.020   0.020        (0.70, 0, −0.10)
    f = Σ C_D A                       0.55    1.28    1.02

The centres of pressure are the C_D A-weighted centroids (``fuselage_centre_of_pressure_H_m``);
the side force acts 0.21 m (main_tail) / 0.24 m (flettner) aft of Ho, so a side wind
turns the nose into the wind. The fin chords (0.25 m) are our estimate; §5 gives only
their mass envelope. Not modelled: the arm's drag; the wake's skew in a wind (at 8.5 m/s
the wake leaves the disc ~56° from the vertical, atan(V/v_d), so an aft part of the
fuselage leaves it; the wake fractions are hover's); the downwash's change with an axial
gust (the rotor's own inflow change is K_ax below); the tail rotor's response to a side
wind. The free part's |v| v has zero value and zero slope at v = 0: about hover in calm
air only the wake part and the rotor enter a linearisation.

*(b) The rotor*, each lift rotor (hub p_r, shaft n_r, spin sense s_r, thrust
T_r = lift / Σ n_z as in ``RotorDynamics``), from blade-element and momentum theory in
hover, quasi-steady (the flapping time constant 16/(γΩ), 0.066 s main_tail / 0.078 s
flettner, and the inflow's settle well inside the turbulence's band). The blades are the
rotor's own, ``RotorConfig.blades(airframe)`` (``config.ROTOR_BLADES``, models/README.md
§7): N blades, radius R, chord c, lift slope a, speed Ω, flap stiffness K_β, profile drag
δ, twist θ_tw; ρ is ``rotor.air_density_kg_m3``. As in ``rotor_flapping``, the blades
flap as one tip-path plane about a centre spring (stiffness number S_β = 8 (λ_β² − 1)/γ,
hub stiffness K_hub = N K_β/2), with no coning freedom. V_t = Ω R, σ = N c/(π R),
C_T = T/(ρ π R² V_t²), hover inflow λ₀ = √(C_T/2), root collective
θ₀ = 6 C_T/(aσ) − ¾ θ_tw + 3/2 λ₀ from C_T = (aσ/2)(θ₀/3 + θ_tw/4 − λ₀/2). The relative
wind at the hub splits into the in-plane v = v_a − (v_a·n) n (advance ratio
μ = |v|/V_t) and the axial w = v_a·n.

- *Disc tilt.* Write the tip-path plane β = −a₁ cos ψ − b₁ sin ψ, ψ measured from the
  direction of v in the spin sense, so the disc normal tilts by a₁ along v and by b₁
  along s n × v. The first harmonics of the blade's flap equation K_β β = M_aero (the
  1/rev inertia and centrifugal terms cancel; small angles, first order in μ, uniform
  inflow) are a₁ − S_β b₁ = δ₀ and b₁ = −S_β a₁, where
  δ₀ = 2 μ (4/3 θ₀ + θ_tw − λ₀) = 2 μ (8 C_T/(aσ) + λ₀) is the spring-less blowback (the
  twist cancels at given thrust; Johnson, *Helicopter Theory*, 1980, ch. 5; Padfield,
  *Helicopter Flight Dynamics*, 2nd ed. 2007, ch. 4, X_u). So the disc tilts away from the
  oncoming air by δ₀/(1 + S_β²) and sideways against the spin by S_β δ₀/(1 + S_β²): the
  steady form, for this forcing, of ``rotor_flapping``'s K = I + s S_β J.
- *In-plane force.* Integrating the blade-element forces over radius and azimuth to the
  same order (the tilted thrust, the flapping velocity's tilt of the lift, profile drag
  and the inflow's tilt of the lift):

      F_ip / (ρ π R² V_t²) = (C_T − aσλ₀/8) (a₁ e_v + b₁ s n × e_v) + μ h e_v,
      h = 3 λ₀ C_T/2 + σ (3 aλ₀²/8 − aλ₀θ_tw/16 + δ/4),

  which for S_β = 0 is the teetering rotor's T δ₀ plus the H-force
  C_H = μ [δσ/4 + (aσλ₀/8)(λ₀ − 4 C_T/(aσ) − θ_tw/2)]. Per m/s of in-plane air, with
  c_b = 2 (8 C_T/(aσ) + λ₀)/V_t (rad per m/s) and k_t = ρ π R² V_t² (C_T − aσλ₀/8):

      F_ip = K_ip v + s K_x (n × v),  K_ip = k_t c_b/(1 + S_β²) + ρ π R² V_t h/μ,
                                      K_x = −S_β k_t c_b/(1 + S_β²)                (N s/m)

- *Hub moment.* The flap springs pull the shaft after the disc, K_hub n × (tilt):

      M_hub = K_m (n × v) + s S_β K_m v,  K_m = K_hub c_b/(1 + S_β²)          (N m per m/s)

  in the same sense as the tilted thrust's moment p_r × F_ip (a headwind pitches the nose
  up), and several times larger with this hub.
- *Heave damping.* At fixed collective, dC_T = −(aσ/4)(dλ_c + dλ_i) (blade elements) and
  dC_T = 4 λ₀ dλ_i + 2 λ₀ dλ_c (momentum, C_T = 2 λ_i (λ_c + λ_i)) give
  ∂C_T/∂λ_c = −2aσλ₀/(16 λ₀ + aσ) (Padfield ch. 4, Z_w); an updraft (w > 0) is a descent
  through the air, λ_c = −w / V_t:

      ΔT = K_ax w,  K_ax = ρ π R² V_t · 2 aσλ₀/(16 λ₀ + aσ)              (N s/m)

  along n.

At 120 kg (``rotor_wind_derivatives`` with ROTOR_BLADES; per rotor):

    airframe   T [N]    S_β    K_ip     K_x     K_m [N m s/m]  S_β K_m   K_ax [N s/m]
    main_tail  1177.2   0.343  2.31    −0.42    4.83           1.66      43.5
    flettner    602.8   0.409  1.16    −0.24    2.80           1.15      27.7

(main_tail X_u = −K_ip/m = −0.019 /s, Z_w = −0.36 /s, of the order of full-size
helicopters' hover X_u and Z_w; the spring's pitch moment per m/s, K_m = 4.8 N m, is 3.8×
the tilted thrust's 0.55 m × K_ip.) ``tests/test_turbulence.py`` checks them against a
numerical blade-element/momentum solution with the flap springs (100 × 32 radius-azimuth
grid, μ = 0.001) for both airframes: within 0.04 % with the same small angles; with exact
inflow angles (φ = λ/r is not small near the root) K_ip is 5.2 % (flettner 5.0 %), K_x
1.6 % (1.2 %) and the spring moments 0.2-0.9 % larger, K_ax 0.4 % (0.3 %) smaller.

Each rotor's force acts at its hub (moment p_r × F about Ho) and its spring moment on the
fuselage. With ``rotor.model: flapping`` the rotor's own tilt state answers the cyclic and
the shaft's rotation; the wind's forcing enters the flap equations like a cyclic input, so
its quasi-steady part adds here (linear superposition). Not modelled: the rotor torque's
change with inflow (yaw), coning, the inflow's non-uniformity. The derivatives scale with
the ``lift`` input (zero for lift ≤ 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.linalg
from pydrake.common.cpp_param import List
from pydrake.common.value import Value
from pydrake.math import cos, sqrt
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.symbolic import Expression
from pydrake.systems.framework import DiagramBuilder, LeafSystem_, OutputPort
from pydrake.systems.primitives import Demultiplexer
from pydrake.systems.scalar_conversion import TemplateSystem

from aerial_manip.core.config import (
    FT_M,
    AirframeAerodynamics,
    RotorBlades,
    RotorConfig,
    Scenario,
    TurbulenceConfig,
)
from aerial_manip.core.frames import FUSELAGE_STATE_SIZE, body_rates, skew
from aerial_manip.physics.applied_wrench import AppliedWrench, wrench_H_to_W
from aerial_manip.physics.rotor import RotorLayout, rotor_layout

AXES = ("u", "v", "w")


@dataclass(frozen=True)
class DrydenScales:
    """σ (m/s) and L (m) of the u, v, w turbulence and the convection speed V (m/s)."""

    sigma_m_s: tuple[float, float, float]
    length_m: tuple[float, float, float]
    convection_speed_m_s: float

    def time_constants_s(self) -> np.ndarray:
        """τ = L/V of u, v, w, s."""
        return np.asarray(self.length_m) / self.convection_speed_m_s


def dryden_scales(config: TurbulenceConfig) -> DrydenScales:
    """MIL-F-8785C low-altitude σ and L at ``config.altitude_m`` from W20, and the
    convection speed V: the mean wind there, from the same W20 (``mean_wind_speed_m_s``)."""
    h_ft = config.altitude_m / FT_M
    factor = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * config.wind_speed_at_20ft_m_s_resolved()
    sigma_uv = sigma_w / factor**0.4
    length_uv = h_ft / factor**1.2 * FT_M
    return DrydenScales(
        (sigma_uv, sigma_uv, sigma_w), (length_uv, length_uv, config.altitude_m), config.mean_wind_speed_m_s()
    )


def dryden_state_space(axis: str, sigma: float, tau: float):
    """(A, B, C) of the shaping filter of ``axis`` ("u": first order; "v", "w": second
    order with the √3 zero) for unit-intensity white noise; τ = L/V, s."""
    if axis == "u":
        return np.array([[-1.0 / tau]]), np.array([[1.0]]), np.array([[sigma * np.sqrt(2.0 / tau)]])
    A = np.array([[0.0, 1.0], [-1.0 / tau**2, -2.0 / tau]])
    return A, np.array([[0.0], [1.0]]), sigma * tau**-1.5 * np.array([[1.0, np.sqrt(3.0) * tau]])


def dryden_psd(axis: str, frequency_hz, sigma: float, tau: float) -> np.ndarray:
    """The one-sided Dryden spectrum G(f), (m/s)²/Hz, with ∫₀^∞ G df = σ²."""
    x2 = (2.0 * np.pi * np.asarray(frequency_hz, float) * tau) ** 2
    if axis == "u":
        return 4.0 * sigma**2 * tau / (1.0 + x2)
    return 2.0 * sigma**2 * tau * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2


def exact_discretisation(A: np.ndarray, B: np.ndarray, dt: float):
    """(Φ, Q_d) of dx = A x dt + B dW over dt: Φ = e^{A dt}, Q_d = ∫₀^dt e^{As} B Bᵀ e^{Aᵀs} ds
    (Van Loan 1978)."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -A, B @ B.T, A.T
    E = scipy.linalg.expm(M * dt)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    return Phi, 0.5 * (Qd + Qd.T)


def _sqrt_psd(M: np.ndarray) -> np.ndarray:
    """S with S Sᵀ = M for a symmetric positive semi-definite M (round-off clipped)."""
    values, vectors = np.linalg.eigh(M)
    return vectors * np.sqrt(np.clip(values, 0.0, None))


def sample_dryden(axis: str, sigma: float, tau: float, dt: float, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` samples, ``dt`` apart, of the stationary Dryden process of ``axis`` (m/s).

    Exact: x_{k+1} = Φ x_k + q_k with x_0 ~ N(0, P) and q_k ~ N(0, Q_d). The recursion runs
    as a linear filter (scipy.signal.lfilter) of the sequence [x_0, q_0, q_1, …] from rest:
    with s_0 = 0 and s_{k+1} = Φ s_k + in_k, s_{k+1} = x_k, so y_k = C Φ s_k + C in_k.
    """
    import scipy.signal  # here: ~1 s to import, and only this sampler needs it

    A, B, C = dryden_state_space(axis, sigma, tau)
    n = A.shape[0]
    Phi, Qd = exact_discretisation(A, B, dt)
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    inputs = np.empty((count, n))
    inputs[0] = _sqrt_psd(P) @ rng.standard_normal(n)
    inputs[1:] = rng.standard_normal((count - 1, n)) @ _sqrt_psd(Qd).T
    y = np.zeros(count)
    for j in range(n):
        num, den = scipy.signal.ss2tf(Phi, np.eye(n), C @ Phi, C, input=j)
        y += scipy.signal.lfilter(num[0], den, inputs[:, j])
    return y


@dataclass(frozen=True)
class TurbulenceRecord:
    """The generated wind: samples ``sample_period_s`` apart from the start of the wind."""

    scales: DrydenScales
    sample_period_s: float
    # Turbulence along u (mean wind), v, w (up), m/s: (N, 3).
    turbulence_D: np.ndarray
    # Columns e_u, e_v, e_w in W: turbulence_W = turbulence_D R_WDᵀ.
    R_WD: np.ndarray
    # The same in W, m/s: (N, 3); and the mean wind in W, m/s.
    turbulence_W: np.ndarray
    mean_W: np.ndarray

    @property
    def duration_s(self) -> float:
        return self.sample_period_s * (len(self.turbulence_W) - 1)


def generate_record(config: TurbulenceConfig) -> TurbulenceRecord:
    """The turbulence record of ``config`` (a pure function of it, seed included)."""
    scales = dryden_scales(config)
    dt = 1.0 / config.sample_rate_hz
    count = int(np.ceil(config.record_s * config.sample_rate_hz)) + 1
    taus = scales.time_constants_s()
    samples = np.column_stack(
        [
            sample_dryden(axis, scales.sigma_m_s[i], taus[i], dt, count, np.random.default_rng([config.seed, i]))
            for i, axis in enumerate(AXES)
        ]
    )
    mean_W = np.asarray(config.mean_wind_W_m_s(), float)
    e_u = mean_W / np.linalg.norm(mean_W)
    e_w = np.array([0.0, 0.0, 1.0])
    R_WD = np.column_stack([e_u, np.cross(e_w, e_u), e_w])
    turbulence_W = samples @ R_WD.T
    for array in (samples, R_WD, turbulence_W, mean_W):
        array.flags.writeable = False
    return TurbulenceRecord(scales, dt, samples, R_WD, turbulence_W, mean_W)


def _value(x) -> float:
    """The float value of a scalar of any type (a symbolic time must be a constant)."""
    if isinstance(x, (float, int, np.floating)):
        return float(x)
    if isinstance(x, Expression):
        return float(x.Evaluate())
    return float(x.value())


def raised_cosine_ramp(t, start: float, duration: float):
    """0 before ``start``, ½(1 − cos(π (t − start)/duration)) up to 1, then 1."""
    if _value(t) <= start:
        return 0.0 * t
    if _value(t) >= start + duration:
        return 1.0 + 0.0 * t
    return 0.5 * (1.0 - cos(np.pi * (t - start) / duration))


@TemplateSystem.define("DrydenWind_")
def DrydenWind_(T):

    class Impl(LeafSystem_[T]):
        """Mean wind plus Dryden turbulence in W, a pure function of time (no state).

        ``wind_velocity_W`` (3, m/s): zero until ``start_s``, then
        r(t) (mean_W + turbulence_W(t − start_s)), r a raised-cosine ramp over ``ramp_s``;
        the record is interpolated linearly and folded back at its ends. The record is
        generated at construction (``self.record``; model: module docstring). With T =
        Expression the time must be a constant.

        .. pydrake_system::

            name: DrydenWind
            output_ports:
            - wind_velocity_W
        """

        def _construct(self, config: TurbulenceConfig, record: TurbulenceRecord | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            config.validate()
            self._config = config
            self.record = record if record is not None else generate_record(config)
            self.DeclareVectorOutputPort("wind_velocity_W", 3, self._calc, prerequisites_of_calc={self.time_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._config, other.record, converter=converter)

        def wind_velocity_W(self, t):
            """The wind at time ``t`` (any scalar type), m/s, in W."""
            c, record = self._config, self.record
            if _value(t) <= c.start_s:
                return np.zeros(3) * t
            tau = t - c.start_s
            span = record.duration_s
            folds = np.floor(_value(tau) / span)
            local = tau - folds * span
            if int(folds) % 2 == 1:
                local = span - local
            position = local / record.sample_period_s
            k = min(int(np.floor(_value(position))), len(record.turbulence_W) - 2)
            k = max(k, 0)
            weight = position - k
            samples = record.turbulence_W
            turbulence = samples[k] + (samples[k + 1] - samples[k]) * weight
            return raised_cosine_ramp(t, c.start_s, c.ramp_s) * (record.mean_W + turbulence)

        def _calc(self, context, output):
            output.SetFromVector(self.wind_velocity_W(context.get_time()))

    return Impl


class RotorWindDerivatives(NamedTuple):
    """The quasi-steady response of one lift rotor in hover to the relative air at its hub
    (module docstring, 2 (b)); any scalar type. With v the in-plane air (⟂ the shaft n), w
    the axial air and s the spin sense: force F = K_ip v + s K_x (n × v) + K_ax w n, spring
    moment M = K_m (n × v) + s S_β K_m v."""

    # K_ip, along the in-plane air, N s/m.
    in_plane_N_s_m: object
    # K_x, along s n × v, N s/m.
    cross_N_s_m: object
    # K_m, hub moment along n × v per m/s, N m s/m.
    moment_N_s: object
    # S_β K_m, hub moment along s v per m/s, N m s/m.
    moment_cross_N_s: object
    # K_ax, thrust along n per m/s of axial air, N s/m.
    axial_N_s_m: object


def rotor_wind_derivatives(thrust_N, blades: RotorBlades, air_density_kg_m3: float) -> RotorWindDerivatives:
    """The derivatives of one rotor with ``blades`` (``RotorConfig.blades(airframe)``)
    giving ``thrust_N`` in hover (any scalar type; all zero for thrust ≤ 0), at the air
    density ``air_density_kg_m3`` (kg/m³). Derivation: module docstring, 2 (b)."""
    symbolic = isinstance(thrust_N, Expression)
    if not symbolic and _value(thrust_N) <= 0.0:
        return RotorWindDerivatives(*([0.0 * thrust_N] * 5))
    radius, rho = blades.radius_m, air_density_kg_m3
    tip_speed = blades.speed_rad_s * radius
    dynamic = rho * np.pi * radius**2 * tip_speed**2
    solidity = blades.solidity
    a_sigma = blades.lift_curve_slope_1_rad * solidity
    s_beta = blades.stiffness_number(rho)
    ct = thrust_N / dynamic
    inflow = sqrt(ct / 2.0)  # pydrake.math: np.sqrt of an Expression warns
    # Spring-less blowback per m/s (rad s/m), reduced by the hub spring.
    tilt = 2.0 * (8.0 * ct / a_sigma + inflow) / tip_speed / (1.0 + s_beta**2)
    tilt_force = dynamic * (ct - a_sigma * inflow / 8.0)
    h_force = (
        dynamic
        / tip_speed
        * (
            1.5 * inflow * ct
            + solidity * blades.profile_drag_coefficient / 4.0
            + a_sigma * inflow * (3.0 * inflow / 8.0 - blades.twist_rad / 16.0)
        )
    )
    moment = blades.hub_stiffness_N_m_rad * tilt
    return RotorWindDerivatives(
        in_plane_N_s_m=tilt_force * tilt + h_force,
        cross_N_s_m=-s_beta * tilt_force * tilt,
        moment_N_s=moment,
        moment_cross_N_s=s_beta * moment,
        axial_N_s_m=dynamic / tip_speed * 2.0 * a_sigma * inflow / (16.0 * inflow + a_sigma),
    )


@TemplateSystem.define("AerodynamicLoads_")
def AerodynamicLoads_(T):

    class Impl(LeafSystem_[T]):
        """Fuselage drag and the rotor's response to the relative wind, on the fuselage.

        Inputs: ``fuselage_state`` (12, the true [rpy_WH, p_WH, w_WH_W, v_WH_W]),
        ``wind_velocity_W`` (3, m/s, in W), ``lift`` (1, N, the net rotor lift along z_H,
        e.g. ``RotorDynamics`` ``generated``[0]; it scales the rotor derivatives). Outputs:
        ``spatial_force`` (the wrench about Ho, expressed in W, on the fuselage body) and
        ``wrench_H`` (6, [τ (N m); f (N)] about Ho in H). Model: module docstring.

        .. pydrake_system::

            name: AerodynamicLoads
            input_ports:
            - fuselage_state
            - wind_velocity_W
            - lift
            output_ports:
            - spatial_force
            - wrench_H
        """

        def _construct(
            self, layout: RotorLayout, aerodynamics: AirframeAerodynamics, rotor: RotorConfig, converter=None
        ):
            LeafSystem_[T].__init__(self, converter)
            aerodynamics.validate("aerodynamics")
            self._layout, self._aero, self._rotor = layout, aerodynamics, rotor
            # One copy of the blade data: the rotor's, with its overrides (radius, speed, ...).
            self._blades = rotor.blades(layout.airframe)
            # Per axis i the drag area f_i splits into the part in the rotor's wake (fraction
            # k_i, centre c_i) and the free rest, whose centre keeps the axis' moment f_i p_i.
            half_rho = 0.5 * rotor.air_density_kg_m3
            area = np.asarray(aerodynamics.fuselage_drag_area_m2, float)
            wake = area * np.asarray(aerodynamics.wake_fraction, float)
            free = area - wake
            centres = np.asarray(aerodynamics.fuselage_centre_of_pressure_H_m, float).reshape(3, 3)
            wake_centres = np.asarray(aerodynamics.wake_centre_of_pressure_H_m, float).reshape(3, 3)
            free_centres = np.array(
                [
                    (area[i] * centres[i] - wake[i] * wake_centres[i]) / free[i]
                    if free[i] > 1e-9 * max(area[i], 1e-12)
                    else centres[i]
                    for i in range(3)
                ]
            )
            self._drag, self._wake_drag = half_rho * free, half_rho * wake
            # p × a = [p×] a, stacked: (9, 3) for the three centres of each part.
            self._skew_centres = np.vstack([skew(p) for p in free_centres])
            self._skew_wake_centres = np.vstack([skew(p) for p in wake_centres])
            # The drag forces f_i e_i at p_i have the moment Σ_i [p_i×] e_i f_i.
            self._fuselage_moment_arm = np.column_stack([skew(p)[:, i] for i, p in enumerate(free_centres)])
            self._wake_moment_arm = np.column_stack([skew(p)[:, i] for i, p in enumerate(wake_centres)])
            # The downwash is v_h = √(T/(2ρA)) (momentum theory at the rotor's thrust T per rotor).
            self._downwash_per_root_thrust = 1.0 / np.sqrt(
                2.0 * rotor.air_density_kg_m3 * np.pi * self._blades.radius_m**2
            )
            # Per lift rotor: [p×] of its hub, its shaft n, [n×], its spin sense.
            self._lift_rotors = [
                (skew(np.asarray(p, float)), np.asarray(n, float), skew(np.asarray(n, float)), float(sign))
                for p, n, sign in layout.lift_rotors
            ]
            self._thrust_per_lift = layout.thrust_per_lift
            self._symbolic = T == Expression
            self._applied = AppliedWrench(T, [(layout.fuselage_body_index, np.zeros(3))])
            self._state_port = self.DeclareVectorInputPort("fuselage_state", FUSELAGE_STATE_SIZE)
            self._wind_port = self.DeclareVectorInputPort("wind_velocity_W", 3)
            self._lift_port = self.DeclareVectorInputPort("lift", 1)
            inputs = {self._state_port.ticket(), self._wind_port.ticket(), self._lift_port.ticket()}
            self.DeclareAbstractOutputPort(
                "spatial_force",
                lambda: Value[List[ExternallyAppliedSpatialForce_[T]]]([]),
                self._calc_spatial_force,
                prerequisites_of_calc=inputs,
            )
            self.DeclareVectorOutputPort("wrench_H", 6, self._calc_wrench_H, prerequisites_of_calc=inputs)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._layout, other._aero, other._rotor, converter=converter)

        def _speeds(self, V):
            """|row| of V (any scalar type); an exact zero (zero slope) for a zero row: |v| v has
            zero slope at 0, sqrt has none there."""
            d2 = (V * V).sum(axis=1)
            if V.dtype != object:
                return np.sqrt(d2)
            return np.array([sqrt(x) if (self._symbolic or x > 0) else 0.0 * x for x in d2])

        def _downwash(self, thrust):
            """v_h = √(T/(2ρA)), m/s, at ``thrust`` N per rotor (any scalar type; 0 for T <= 0)."""
            if not self._symbolic and _value(thrust) <= 0.0:
                return 0.0 * thrust
            return self._downwash_per_root_thrust * sqrt(thrust)

        def _forward_flight_downwash(self, hover, in_plane_squared):
            """Glauert's induced velocity with an in-plane air speed V (V² = ``in_plane_squared``)
            through the disc: v_d = v_h² / √(V² + v_d²), i.e. v_d² = (√(V⁴ + 4 v_h⁴) − V²)/2, m/s;
            v_h at V = 0, with zero slope there (hover linearisations see v_h)."""
            if not self._symbolic and _value(hover) <= 0.0:
                return hover
            h2 = hover * hover
            return sqrt(0.5 * (sqrt(in_plane_squared * in_plane_squared + 4.0 * h2 * h2) - in_plane_squared))

        def wrench_H_and_rotation(self, context):
            """([τ; f] about Ho in H, R_WH)."""
            if self._symbolic:
                # NumPy's object loops report a floating-point flag that Drake's Expression
                # products (with sqrt terms) leave set; the expressions themselves are exact.
                with np.errstate(invalid="ignore"):
                    return self._wrench_H_and_rotation(context)
            return self._wrench_H_and_rotation(context)

        def _wrench_H_and_rotation(self, context):
            s = self._state_port.Eval(context)
            R_WH, w_H = body_rates(s)
            v_air_H = R_WH.T @ (self._wind_port.Eval(context) - s[9:12])
            # Fuselage: row i is the air at the i-axis centre of pressure, v_air + p_i × ω.
            V = v_air_H + (self._skew_centres @ w_H).reshape(3, 3)
            force = self._drag * self._speeds(V) * np.diagonal(V)
            torque = self._fuselage_moment_arm @ force
            thrust = self._thrust_per_lift * self._lift_port.Eval(context)[0]
            # The wake part: the same air plus the downwash −v_d z_H, less its calm-air value
            # (the download, −½ρ f_z v_h² along z, is part of the trimmed lift).
            hover_downwash = self._downwash(thrust)
            downwash = self._forward_flight_downwash(hover_downwash, v_air_H[0] ** 2 + v_air_H[1] ** 2)
            V_wake = v_air_H + (self._skew_wake_centres @ w_H).reshape(3, 3)
            V_wake[:, 2] = V_wake[:, 2] - downwash
            wake = self._wake_drag * self._speeds(V_wake) * np.diagonal(V_wake)
            wake[2] = wake[2] + self._wake_drag[2] * hover_downwash * hover_downwash
            force = force + wake
            torque = torque + self._wake_moment_arm @ wake
            d = rotor_wind_derivatives(thrust, self._blades, self._rotor.air_density_kg_m3)
            # Rotors: the air at the hub, v_air + p × ω, split along and across the shaft n.
            for p_cross, n, n_cross, spin in self._lift_rotors:
                v = v_air_H + p_cross @ w_H
                axial = v @ n
                v_ip = v - axial * n
                n_x_v = n_cross @ v_ip
                F = d.in_plane_N_s_m * v_ip + spin * d.cross_N_s_m * n_x_v + d.axial_N_s_m * axial * n
                force = force + F
                torque = torque + p_cross @ F + d.moment_N_s * n_x_v + spin * d.moment_cross_N_s * v_ip
            return np.concatenate([torque, force]), R_WH

        def _calc_wrench_H(self, context, output):
            output.SetFromVector(self.wrench_H_and_rotation(context)[0])

        def _calc_spatial_force(self, context, output):
            wrench, R_WH = self.wrench_H_and_rotation(context)
            self._applied.write(output, wrench_H_to_W(wrench, R_WH))

    return Impl


DrydenWind = DrydenWind_[None]
AerodynamicLoads = AerodynamicLoads_[None]


@dataclass
class TurbulenceSystems:
    """The turbulence's systems in a diagram."""

    wind: object
    # Takes the lift (element 0) of the rotor's ``generated``.
    lift: object
    loads: object


def add_turbulence(
    builder: DiagramBuilder, am, scenario: Scenario, rotor, *, rotor_config: RotorConfig | None = None
) -> TurbulenceSystems:
    """Adds ``turbulence.wind`` (DrydenWind), ``turbulence.lift`` (the lift, element 0, of
    ``rotor``'s ``generated``) and ``turbulence.loads`` (AerodynamicLoads, reading the
    plant's true fuselage state) to ``builder``. ``rotor``: the rotor system in the
    diagram (``RotorDynamics`` or ``FlappingRotorDynamics``, lift first in ``generated``);
    ``rotor_config``: the rotor it runs (default ``scenario.rotor``), whose blades the loads
    use.

    Leaves ``turbulence.loads`` ``spatial_force`` unconnected: it joins the other applied
    forces (``closed_loop.add_applied_forces``).
    """
    rotor_config = rotor_config if rotor_config is not None else scenario.rotor
    turbulence = scenario.turbulence
    wind = builder.AddNamedSystem("turbulence.wind", DrydenWind(turbulence))
    lift = builder.AddNamedSystem("turbulence.lift", Demultiplexer([1, 3]))
    loads = builder.AddNamedSystem(
        "turbulence.loads",
        AerodynamicLoads(rotor_layout(am, rotor_config), turbulence.aerodynamics(scenario.airframe.name), rotor_config),
    )
    builder.Connect(rotor.GetOutputPort("generated"), lift.get_input_port())
    builder.Connect(lift.get_output_port(0), loads.GetInputPort("lift"))
    builder.Connect(wind.GetOutputPort("wind_velocity_W"), loads.GetInputPort("wind_velocity_W"))
    builder.Connect(am.plant.get_state_output_port(am.airframe), loads.GetInputPort("fuselage_state"))
    return TurbulenceSystems(wind=wind, lift=lift, loads=loads)


@dataclass
class TurbulenceForce:
    """An ``extra_forces`` entry of ``closed_loop.add_helicopter`` (which calls it with the
    rotor system once that exists): adds the wind and the loads (``add_turbulence``) and
    returns the loads' ``spatial_force``. Afterwards ``systems`` holds them."""

    builder: DiagramBuilder
    am: object
    scenario: Scenario
    rotor_config: RotorConfig | None = None
    systems: TurbulenceSystems | None = None

    def __call__(self, rotor) -> OutputPort:
        self.systems = add_turbulence(self.builder, self.am, self.scenario, rotor, rotor_config=self.rotor_config)
        return self.systems.loads.GetOutputPort("spatial_force")


def turbulence_forces(
    builder: DiagramBuilder, am, scenario: Scenario, *, rotor_config: RotorConfig | None = None
) -> list[TurbulenceForce]:
    """The turbulence's entries for ``add_helicopter``'s ``extra_forces``: none when
    ``scenario.turbulence.enabled`` is False, else one ``TurbulenceForce``. ``rotor_config``:
    the rotor the physics runs (default ``scenario.rotor``)."""
    if not scenario.turbulence.enabled:
        return []
    return [TurbulenceForce(builder, am, scenario, rotor_config)]
