"""Model-error robustness of the attitude loop: D, D̃ and D + C (paper sec. IV).

The paper: the orientation controller with D̃, the whole system's inverse dynamics, "is
quite sensitive to variation of the system parameters (5 % variation could be
critical)", while D (the helicopter alone) with the compensator C, which feeds the
measured F/T wrench into the rotor torques, "becomes very robust".

**Model error** (``ModelErrors``, ``draw_model_errors``). The controllers keep the nominal
model (D and C: ``HelicopterModel``; D̃ and the arm's gravity compensation:
``NominalModel``); the *true* plant differs, per error kind in ``errors``:

- ``inertial``: every body of the fuselage and of the arm (links, gripper, payloads) has
  its mass, its CoM position (in the body frame) and its central inertia scaled by
  three independent factors ``1 + δ``, ``δ ~ U(−level, level)``. The fuselage's CoM
  sits at its body origin Ho, so the factor cannot move it;
- ``cog``: the fuselage's CoM moved off Ho (off the rotor shaft) by an absolute offset,
  each axis of H uniform in ± ``level · cog_offset_per_level_m`` (±1 cm at 5 %, ±2 cm
  at 10 % by default);
- ``rotor_momentum``: the true rotor's spin inertia, so its angular momentum h = I_r Ω,
  times ``1 + δ`` (block D cancels the nominal gyroscopic term);
- ``rotor_lag``: the true rotor's lift, hub-torque and yaw-torque bandwidths times
  ``1 + δ`` (a slower or faster rotor than the controllers assume).

The pole and its fixing are the environment and keep their values. Sample i of level j
draws from the seed ``(seed, j, i)`` whatever the variant, every kind always (a kind
left out is then set to no error), so every variant meets the same perturbed
helicopters and the variants compare sample by sample.

**Arm control** (``arm_control``): ``hold``, the arm held in joint space (coupling
"none"); ``active``, the Cartesian impedance controller with the null-space CoG control
(coupling "kinematic", for D + C "full": the coupling mode decides C), the paper's
setting for D̃ and C. D̃'s model takes the fuselage acceleration from the position
loop's target and assumes the arm's joints do not accelerate (``AttitudeController``).

**Cases** (per sample):

- ``free`` (a): the hover, re-trimmed on the perturbed plant and linearised.
- ``pole`` (b): the gripper holds the jammed pole, the system coupled to the
  ground. The perturbed hover is trimmed with the grasp open, then moved (with its
  position target, and the arm's end-effector target when it has one) so that the tcp
  sits on the pole's grasp point; the hover loop is translation-invariant, so that is
  again an equilibrium, with no force in the grasp; the grasp is closed and the loop
  re-trimmed and linearised. The grasp spring and the stuck jam's spring
  (``environment.PoleJam``, below breakaway) are in A; the jam's stick point and
  loosening do not move while stuck (``HoverLinearization.frozen_states``) and are left
  out of the eigenvalues. D̃'s model has no pole; C measures what the pole does to the arm.
- ``swing`` (c, arm held only: the swing drives the joint hold): from the perturbed
  trim, the held arm swings through its workspace at its rated joint speeds
  (``config.ArmSwingConfig``, ``disturbances.ArmJointSwing``); the peak attitude error
  (max |Δroll|, |Δpitch| from the trim) and the energy the arm delivers to the
  helicopter through the F/T sensor (``hover.interaction_power``, H(t) = ∫ P dt, the
  3-D form of the paper's eq. (7); ``energy_peak_J`` = max |H|).

**Trim** (``loops.hover.trim.trim_and_linearize``). Newton from the nominal trim; where it
misses the perturbed equilibrium (no integral action: a mass error moves it), from
where the closed loop is after ``trim_settle_s`` (``settled_before_trim``).

**The fuselage's attitude mode, followed.** Per variant, arm control and case, the
nominal model (no error) names its *fuselage attitude mode*: among the modes inside the
attitude loop's band (|λ| ≤ K_u, its rate gain), the least-damped one whose roll/pitch
share (``roll_pitch_share``: ‖(roll, pitch)‖ over the eigenvector's plant configuration
states) is at least ``fuselage_mode_share``; if none reaches it (with the active arm the
joints counter-rotate to hold the tcp, so they share every fuselage tilt), the mode of
largest share (its share says so). Each perturbed model's mode is the one that continues
it: the largest modal assurance criterion |v₀ᴴ v|² / (‖v₀‖² ‖v‖²) with the nominal
mode's eigenvector v₀ over the plant's configuration states (``fuselage_mode_mac``: 1 is
the same shape). Beside it, the least-damped mode of any kind, named by its dominant
states (``least_damped_mode``): that can be the arm's joint hold or the impedance's null
space, on which no decoupling block acts.

**Measures.** ``stable``: the trim converged (max |ẋ| ≤ ``TRIM_TOLERANCE``) and every
eigenvalue has Re λ < 0. ``fuselage_mode_damping``: ζ of the followed mode;
``above_threshold``: stable and that ζ ≥ ``damping_threshold``; ``min_damping``: the
smallest ζ of any mode. Fractions come with Wilson 95 % score intervals. The study
prints its numbers (``format_robustness_table``); none are quoted here.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import Simulator

from aerial_manip.core.config import MAX_ROTOR_BANDWIDTH_HZ, ConfigError, Scenario
from aerial_manip.core.modes import is_velocity_name
from aerial_manip.core.parallel import map_ordered
from aerial_manip.loops.hover.diagram import make_hover_diagram
from aerial_manip.loops.hover.simulate import simulate_hover
from aerial_manip.loops.hover.trim import trim_and_linearize, trim_hover
from aerial_manip.physics.plant import apply_inertial_errors, draw_inertial_errors
from aerial_manip.studies.hover_study import interaction_power
from aerial_manip.studies.stats import wilson_interval

# The paper's orientation controllers (sec. IV); D̃ + C counts the arm twice and is rejected.
VARIANTS = {
    "D": dict(decoupling="D", compensator=False),
    "D_tilde": dict(decoupling="D_tilde", compensator=False),
    "D_with_C": dict(decoupling="D", compensator=True),
}
CASES = ("free", "pole", "swing")
ERROR_KINDS = ("inertial", "cog", "rotor_momentum", "rotor_lag")
# hold: the joint hold (coupling none); active: impedance + CoG control (kinematic; with C full).
ARM_CONTROLS = ("hold", "active")
# Cases that need the joint hold (the swing drives its target).
_HOLD_ONLY_CASES = ("swing",)


@dataclass
class RobustnessConfig:
    """A model-error study: variants × arm controls × error levels × samples, each in the cases."""

    # Orientation controllers to compare (keys of VARIANTS).
    variants: list[str] = field(default_factory=lambda: list(VARIANTS))
    # Relative errors (0.05 = ±5 %) of the true plant's parameters, 1; in [0, 0.5).
    levels: list[float] = field(default_factory=lambda: [0.0, 0.05, 0.10, 0.15, 0.20])
    # Samples per variant and level.
    samples: int = 20
    # Seed of the random errors; sample i of level j uses seed (seed, j, i).
    seed: int = 1
    airframe: str = "main_tail"
    # Cases to run (CASES): free hover (a), holding the jammed pole (b), arm swing (c).
    cases: list[str] = field(default_factory=lambda: list(CASES))
    # Error kinds applied (ERROR_KINDS); the others stay nominal.
    errors: list[str] = field(default_factory=lambda: list(ERROR_KINDS))
    # The fuselage CoG offset's bound per axis per unit level, m: 0.2 gives ±1 cm at ±5 %.
    # In (0, 0.2]: at the largest level (0.5) ±10 cm, whose weight moment (102.7 kg · g ·
    # 0.1 m = 101 N m) is a quarter of the main–tail's hub-torque limit (392 N m).
    cog_offset_per_level_m: float = 0.2
    # The arm's control (ARM_CONTROLS): held in joint space, or impedance + CoG control.
    arm_control: list[str] = field(default_factory=lambda: list(ARM_CONTROLS))
    # Attitude damping ratio below which a sample counts as too lightly damped, 1.
    damping_threshold: float = 0.3
    # The share of a mode's kinetic energy in the fuselage's roll/pitch rotation that makes
    # it a fuselage attitude mode of the nominal model, 1, in (0, 1).
    fuselage_mode_share: float = 0.5
    # Swing case: simulated time after the swing ends (settling), s.
    swing_settle_s: float = 1.5
    # Swing case: the integrator's target accuracy (RK3); 1e-3 matches a 1e-6 run's peak
    # attitude error to 0.01 % on the nominal swing at a third of the cost.
    swing_accuracy: float = 1e-3
    # Swing case: log period, s (the power is integrated on this grid, trapezoidal).
    swing_log_period_s: float = 0.005
    # When Newton's method misses the perturbed trim from the nominal one, the closed loop
    # runs this long toward it before Newton again, s (the slowest hover mode, the height
    # loop near 0.16 Hz, has decayed by e^-25 in 25 s).
    trim_settle_s: float = 25.0

    def validate(self) -> "RobustnessConfig":
        """Raises ConfigError naming the first bad field and its allowed range. Returns self."""
        for name, allowed in (
            ("variants", VARIANTS),
            ("cases", CASES),
            ("errors", ERROR_KINDS),
            ("arm_control", ARM_CONTROLS),
        ):
            values = getattr(self, name)
            if not values:
                raise ConfigError(f"robustness.{name}: give at least one")
            for value in values:
                if value not in allowed:
                    kind = name.removesuffix("s").replace("_", " ")
                    raise ConfigError(f"robustness.{name}: unknown {kind} {value!r}; allowed: {', '.join(allowed)}")
            if len(set(values)) != len(values):
                raise ConfigError(f"robustness.{name}: repeated name in {values}")
        if "hold" not in self.arm_control and all(case in _HOLD_ONLY_CASES for case in self.cases):
            raise ConfigError(
                "robustness.cases: the swing drives the joint hold; with arm_control active only, give free or pole"
            )
        if not self.levels:
            raise ConfigError("robustness.levels: give at least one")
        for level in self.levels:
            if not (math.isfinite(level) and 0.0 <= level < 0.5):
                raise ConfigError(f"robustness.levels: each level must be in [0, 0.5), got {level}")
        if len(set(self.levels)) != len(self.levels):
            raise ConfigError(f"robustness.levels: repeated level in {self.levels}")
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 1:
            raise ConfigError(f"robustness.samples: must be an integer >= 1, got {self.samples}")
        for name in ("damping_threshold", "fuselage_mode_share"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 < value < 1.0):
                raise ConfigError(f"robustness.{name}: must be in (0, 1), got {value}")
        if not (math.isfinite(self.cog_offset_per_level_m) and 0.0 < self.cog_offset_per_level_m <= 0.2):
            raise ConfigError(
                f"robustness.cog_offset_per_level_m: must be in (0, 0.2] m (at level 0.5 a quarter of "
                f"the hub-torque limit), got {self.cog_offset_per_level_m}"
            )
        for name in ("swing_settle_s", "swing_accuracy", "swing_log_period_s", "trim_settle_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"robustness.{name}: must be finite and > 0, got {value}")
        return self

    def runs(self, arm_control: str, case: str) -> bool:
        """Whether ``case`` runs with ``arm_control`` (the swing needs the joint hold)."""
        return arm_control == "hold" or case not in _HOLD_ONLY_CASES


@dataclass
class ModelErrors:
    """One sample's true plant against the nominal model."""

    # Per perturbed body (by name): its [mass, CoM, central inertia] factors 1 + δ.
    inertial: dict[str, list[float]]
    # The fuselage CoM's offset from Ho, m, in H.
    fuselage_cog_offset_H_m: list[float]
    # Factors on the true rotor's spin inertia and on its lift, hub- and yaw-torque bandwidths.
    rotor_momentum_factor: float = 1.0
    rotor_lag_factor: float = 1.0

    def apply(self, hover, context) -> None:
        """Writes the perturbed bodies into the true plant's context (the rotor errors are
        in the diagram: ``true_rotor``)."""
        apply_inertial_errors(
            hover.am, hover.am.plant.GetMyContextFromRoot(context), self.inertial, self.fuselage_cog_offset_H_m
        )

    def true_rotor(self, scenario: Scenario):
        """The rotor the physics runs (None: the nominal one)."""
        if self.rotor_momentum_factor == 1.0 and self.rotor_lag_factor == 1.0:
            return None
        rotor = scenario.rotor_config()
        f = self.rotor_lag_factor
        return dataclasses.replace(
            rotor,
            spin_inertia_kg_m2=rotor.spin_inertia_kg_m2 * self.rotor_momentum_factor,
            **{
                name: min(getattr(rotor, name) * f, MAX_ROTOR_BANDWIDTH_HZ)
                for name in ("lift_bandwidth_hz", "torque_bandwidth_hz", "yaw_bandwidth_hz")
            },
        )


def draw_model_errors(am, rng: np.random.Generator, level: float, config: RobustnessConfig) -> ModelErrors:
    """One sample's errors at ``level``: every kind drawn, in a fixed order, those not in
    ``config.errors`` then set to none (so a kind's values do not depend on the others)."""
    inertial = draw_inertial_errors(am, rng, level)
    offset = rng.uniform(-1.0, 1.0, size=3) * level * config.cog_offset_per_level_m
    momentum, lag = 1.0 + rng.uniform(-level, level, size=2)
    kinds = set(config.errors)
    return ModelErrors(
        inertial=inertial if "inertial" in kinds else {},
        fuselage_cog_offset_H_m=offset.tolist() if "cog" in kinds else [0.0, 0.0, 0.0],
        rotor_momentum_factor=float(momentum) if "rotor_momentum" in kinds else 1.0,
        rotor_lag_factor=float(lag) if "rotor_lag" in kinds else 1.0,
    )


def grasp_the_pole(hover, trim) -> object:
    """A context of the pole scene's hover holding the pole: ``trim`` (grasp open) moved
    with its position target (and the arm's end-effector target, if any) so that the tcp
    is on the pole's grasp point, the grasp closed. An equilibrium (no force in the
    grasp) when ``trim`` is one."""
    context = trim.context.Clone()
    plant, am = hover.am.plant, hover.am
    plant_context = plant.GetMyContextFromRoot(context)
    p_tcp = am.frame_E.CalcPoseInWorld(plant_context).translation()
    p_grasp = plant.GetFrameByName("grasp_point", am.scene).CalcPoseInWorld(plant_context).translation()
    shift = p_grasp - p_tcp
    q = plant.GetPositions(plant_context, am.airframe)
    q[3:6] += shift  # the floating joint's [rpy, p_WH]
    plant.SetPositions(plant_context, am.airframe, q)
    target = hover.diagram.GetInputPort("position_target")
    target.FixValue(context, target.Eval(context) + shift)
    if hover.diagram.HasInputPort("ee_target") and hover.scenario.impedance.target_frame == "world":
        ee_target = hover.diagram.GetInputPort("ee_target")
        value = np.array(ee_target.Eval(context), float)
        value[0:3] += shift  # [p, rpy, v, w] in W
        ee_target.FixValue(context, value)
    hover.diagram.GetInputPort("grasp").FixValue(context, [1.0])
    return context


ROLL_PITCH_STATES = ("plant:fuselage_floating_qx", "plant:fuselage_floating_qy")


def _configuration_indices(names: list[str]) -> list[int]:
    """The plant's configuration states among the state ``names`` (those ``modes.modes``
    reads dominance on: angles in rad, positions in m)."""
    return [i for i, name in enumerate(names) if name.startswith("plant:") and not is_velocity_name(name)]


def roll_pitch_share(mode) -> float:
    """‖(roll, pitch)‖ / ‖configuration‖ of the mode's eigenvector: how much of the mode is
    the fuselage tilting (1: only roll and pitch move), 1."""
    p = mode.participation
    total = math.sqrt(sum(v * v for v in p.values()))
    return math.hypot(*(p.get(name, 0.0) for name in ROLL_PITCH_STATES)) / total if total > 0 else 0.0


def _one_per_pair(hover_modes) -> list:
    """The modes with Im λ ≥ 0 (one of each complex pair, every real one)."""
    return [m for m in hover_modes if m.eigenvalue.imag >= 0.0]


def mode_record(mode) -> dict:
    """A mode for the summary: eigenvalue, frequency, ζ, dominant states, roll/pitch share."""
    return dict(**mode.as_dict(), roll_pitch_share=roll_pitch_share(mode))


def fuselage_attitude_mode(hover_modes, min_share: float, max_rate_1_s: float):
    """The nominal model's fuselage attitude mode: among the modes with |λ| ≤
    ``max_rate_1_s`` (the attitude loop's band: its rate gain K_u), the least-damped one
    whose roll/pitch share is at least ``min_share``; without one, the one of largest
    share."""
    candidates = [m for m in _one_per_pair(hover_modes) if abs(m.eigenvalue) <= max_rate_1_s]
    shares = [roll_pitch_share(m) for m in candidates]
    qualified = [m for m, share in zip(candidates, shares) if share >= min_share]
    if qualified:
        return min(qualified, key=lambda m: m.damping_ratio)
    return candidates[int(np.argmax(shares))]


def follow_mode(reference: dict, hover_modes, names: list[str]):
    """(the mode of ``hover_modes`` that continues the nominal ``reference`` mode, its modal
    assurance criterion): among the modes in the nominal one's band (|λ| ≤
    ``reference["max_rate_1_s"]``), the largest |v₀ᴴ v|² / (‖v₀‖² ‖v‖²) over the plant's
    configuration states ``names`` (a mode's conjugate counts as the mode; 1: the same
    shape). The band keeps a rotor-lag mode of similar shape far above it out."""
    if names != reference["state_names"]:
        raise ValueError("follow_mode: the perturbed hover's states differ from the nominal one's")
    configuration = _configuration_indices(names)
    v0 = reference["configuration_vector"]
    best, best_mac = None, -1.0
    for mode in _one_per_pair(hover_modes):
        if abs(mode.eigenvalue) > reference["max_rate_1_s"]:
            continue
        v = mode.vector[configuration]
        mac = max(abs(np.vdot(v0, v)), abs(np.vdot(v0, np.conj(v)))) ** 2 / (np.vdot(v0, v0).real * np.vdot(v, v).real)
        if mac > best_mac:
            best, best_mac = mode, float(mac)
    return best, best_mac


def case_scenario(scenario: Scenario, variant: str, case: str, arm_control: str = "hold") -> Scenario:
    """The scenario of one variant in one case: the arm held (coupling "none") or active
    (impedance + CoG control: coupling "kinematic", "full" with C), with the pole scene
    (``pole``) or the arm swing (``swing``)."""
    result = copy.deepcopy(scenario)
    for key, value in VARIANTS[variant].items():
        setattr(result.helicopter_control, key, value)
    if arm_control == "hold":
        result.coupling = "none"
    else:
        result.coupling = "full" if VARIANTS[variant]["compensator"] else "kinematic"
    result.scene.enabled = case == "pole"
    result.arm_swing.enabled = case == "swing"
    return result.validate()


def case_hover(scenario: Scenario, variant: str, case: str, arm_control: str = "hold", true_rotor=None):
    """The hover diagram of ``case_scenario``, with ``true_rotor`` (None: nominal)."""
    return make_hover_diagram(case_scenario(scenario, variant, case, arm_control), true_rotor=true_rotor)


def _perturbed_linearization(hover, errors: ModelErrors | None, config):
    """(the trim and linearisation of ``hover`` with the true plant's ``errors``, whether it
    needed the settling run): Newton from the nominal trim; if that fails, from where the
    closed loop is after ``config.trim_settle_s`` (a loop that is not stable there does
    not trim)."""
    context = trim_hover(hover).context
    if errors is not None:
        errors.apply(hover, context)
    lin = trim_and_linearize(hover, context)
    if lin.converged:
        return lin, False
    simulator = Simulator(hover.diagram, context.Clone())
    simulator.get_mutable_integrator().set_target_accuracy(1e-5)
    try:
        simulator.AdvanceTo(config.trim_settle_s)
    except RuntimeError:  # the integrator gave up: the loop left the hover
        return lin, True
    settled = simulator.get_context().Clone()
    settled.SetTime(0.0)  # the swing's clock restarts; the trim is at rest before it
    return trim_and_linearize(hover, settled), True


def _case_linearization(hover, errors, config, case: str):
    """The case's trimmed, linearised hover (the pole case: grasped), and the settling flag."""
    lin, settled = _perturbed_linearization(hover, errors, config)
    if case == "pole" and lin.converged:
        lin = trim_and_linearize(hover, grasp_the_pole(hover, lin.trim))
    return lin, settled


def nominal_reference(args) -> dict:
    """(scenario, config, variant, arm_control, case) -> the nominal model's fuselage
    attitude mode (its record, state names and configuration eigenvector) for
    ``follow_mode``. A top-level function, for any Executor."""
    scenario, config, variant, arm_control, case = args
    hover = case_hover(scenario, variant, case, arm_control)
    lin, _ = _case_linearization(hover, None, config, case)
    if not lin.converged:
        raise RuntimeError(
            f"robustness: the nominal {variant} hover ({arm_control}, {case}) does not trim "
            f"(max |ẋ| = {lin.trim.residual:.3g})"
        )
    band = hover.scenario.helicopter_control.k_u_1_s
    mode = fuselage_attitude_mode(lin.moving_modes, config.fuselage_mode_share, band)
    return dict(
        variant=variant,
        arm_control=arm_control,
        case=case,
        mode=mode_record(mode),
        max_rate_1_s=band,
        state_names=list(lin.moving_state_names),
        configuration_vector=mode.vector[_configuration_indices(lin.moving_state_names)],
    )


def _linear_measures(lin, reference: dict, damping_threshold: float) -> dict:
    """Stability, the followed fuselage mode and the least-damped mode of a trimmed hover
    (None where undefined)."""
    out = dict(
        trimmed=lin.converged,
        residual=float(lin.trim.residual),
        stable=False,
        max_real_part=None,
        fuselage_mode=None,
        fuselage_mode_damping=None,
        fuselage_mode_mac=None,
        least_damped_mode=None,
        min_damping=None,
        above_threshold=False,
        num_states=None,
        frozen_states=[],
    )
    if not lin.converged:
        return out
    hover_modes = lin.moving_modes
    max_real = float(hover_modes[0].eigenvalue.real)
    followed, mac = follow_mode(reference, hover_modes, lin.moving_state_names)
    least = min(hover_modes, key=lambda m: m.damping_ratio)
    stable = max_real < 0.0
    out.update(
        stable=stable,
        max_real_part=max_real,
        num_states=len(lin.state_names),
        frozen_states=list(lin.frozen_states),
        fuselage_mode=mode_record(followed),
        fuselage_mode_damping=followed.damping_ratio,
        fuselage_mode_mac=mac,
        least_damped_mode=mode_record(least),
        min_damping=least.damping_ratio,
        above_threshold=bool(stable and followed.damping_ratio >= damping_threshold),
    )
    return out


def _linear_case(hover, errors, config, case, reference) -> dict:
    lin, settled = _case_linearization(hover, errors, config, case)
    out = dict(**_linear_measures(lin, reference, config.damping_threshold), settled_before_trim=settled)
    if case == "pole" and lin.converged:
        out["grasp_force_N"] = float(np.linalg.norm(hover.diagram.GetOutputPort("grasp_force").Eval(lin.trim.context)))
    return out


def _swing_case(hover, errors, config, case, reference) -> dict:
    lin, settled = _perturbed_linearization(hover, errors, config)
    trim = lin.trim
    out = dict(
        trimmed=trim.converged,
        settled_before_trim=settled,
        diverged=None,
        peak_attitude_error_deg=None,
        energy_peak_J=None,
        energy_final_J=None,
        peak_joint_speed_fraction=None,
    )
    if not trim.converged:
        return out
    swing = hover.scenario.arm_swing
    run = simulate_hover(
        hover,
        trim.context,
        swing.start_s + swing.period_s + config.swing_settle_s,
        log_period_s=config.swing_log_period_s,
        accuracy=config.swing_accuracy,
    )
    trimmed_attitude = hover.fuselage_state(trim.context)[:2]
    power = interaction_power(hover, run.fuselage_state, run.ft_wrench)
    energy = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(run.time))])
    rated = np.array([j.velocity_upper_limits()[0] for j in hover.am.arm_joints])
    swinging = [j - 1 for j in swing.joints]
    out.update(
        diverged=run.divergence is not None,
        peak_attitude_error_deg=float(np.degrees(np.abs(run.fuselage_state[:, :2] - trimmed_attitude).max())),
        energy_peak_J=float(np.abs(energy).max()),
        energy_final_J=float(energy[-1]),
        peak_joint_speed_fraction=float((np.abs(run.arm_state[:, 7:]).max(axis=0) / rated)[swinging].max()),
    )
    return out


_CASE_FUNCTIONS = dict(free=_linear_case, pole=_linear_case, swing=_swing_case)


def sample_robustness(args) -> dict:
    """One sample: (scenario, config, variant, level, seed, references) -> per arm control
    and case the measures (``references``: ``nominal_reference`` per (arm control, case)).
    A top-level function, so that any concurrent.futures Executor can run it."""
    scenario, config, variant, level, seed, references = args
    # The same bodies, in the same order, in every case's plant (the scene comes after).
    errors = draw_model_errors(case_hover(scenario, variant, "free").am, np.random.default_rng(seed), level, config)
    result = dict(variant=variant, level=level, seed=seed, errors=dataclasses.asdict(errors))
    for arm in config.arm_control:
        result[arm] = {}
        for case in config.cases:
            if not config.runs(arm, case):
                continue
            true_scenario = case_scenario(scenario, variant, case, arm)
            hover = case_hover(scenario, variant, case, arm, true_rotor=errors.true_rotor(true_scenario))
            result[arm][case] = _CASE_FUNCTIONS[case](hover, errors, config, case, references.get((arm, case)))
    return result


def _fraction(flags: list[bool]) -> dict:
    n, k = len(flags), int(sum(flags))
    low, high = wilson_interval(k, n)
    return dict(count=k, samples=n, fraction=k / n, wilson_95=[low, high])


def _median(values) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else None


def _least_damped_name(rows: list[dict]) -> str | None:
    """The most frequent largest state of the rows' least-damped modes (plant: dropped)."""
    names = [
        r["least_damped_mode"]["dominant_states"][0].removeprefix("plant:") for r in rows if r.get("least_damped_mode")
    ]
    return max(set(names), key=names.count) if names else None


def _summarise(case: str, rows: list[dict]) -> dict:
    if case == "swing":
        finished = [r["trimmed"] and not r["diverged"] for r in rows]
        return dict(
            not_diverged=_fraction(finished),
            median_peak_attitude_error_deg=_median([r["peak_attitude_error_deg"] for r in rows]),
            max_peak_attitude_error_deg=max(
                (r["peak_attitude_error_deg"] for r in rows if r["peak_attitude_error_deg"] is not None), default=None
            ),
            median_energy_peak_J=_median([r["energy_peak_J"] for r in rows]),
            max_energy_peak_J=max((r["energy_peak_J"] for r in rows if r["energy_peak_J"] is not None), default=None),
            median_peak_joint_speed_fraction=_median([r["peak_joint_speed_fraction"] for r in rows]),
        )
    dampings = [r["fuselage_mode_damping"] for r in rows if r["fuselage_mode_damping"] is not None]
    macs = [r["fuselage_mode_mac"] for r in rows if r["fuselage_mode_mac"] is not None]
    return dict(
        stable=_fraction([r["stable"] for r in rows]),
        above_threshold=_fraction([r["above_threshold"] for r in rows]),
        trimmed=int(sum(r["trimmed"] for r in rows)),
        median_fuselage_mode_damping=_median(dampings),
        min_fuselage_mode_damping=float(min(dampings)) if dampings else None,
        min_fuselage_mode_mac=float(min(macs)) if macs else None,
        median_min_damping=_median([r["min_damping"] for r in rows]),
        min_min_damping=min((r["min_damping"] for r in rows if r["min_damping"] is not None), default=None),
        least_damped_state=_least_damped_name(rows),
        worst_max_real_part=max((r["max_real_part"] for r in rows if r["max_real_part"] is not None), default=None),
    )


def _first_failing_level(per_level: dict, key: str) -> float | None:
    """The smallest level at which a sample fails ``key`` (stable, above_threshold,
    not_diverged), or None if none does."""
    for level, summary in sorted(per_level.items(), key=lambda item: float(item[0])):
        if key in summary and summary[key]["count"] < summary[key]["samples"]:
            return float(level)
    return None


def robustness_study(config: RobustnessConfig, scenario: Scenario | None = None, executor=None) -> dict:
    """Every variant × level × sample, with every arm control in every case it runs, on
    ``executor`` (``parallel.map_ordered``). Returns per variant, arm control, case and
    level the summary (fractions with Wilson 95 % intervals, the followed fuselage mode's
    median ζ, the least-damped mode's, peak attitude error, energy) and the samples; per
    variant, arm control and case the nominal fuselage attitude mode and the first level
    at which a sample fails."""
    config.validate()
    scenario = copy.deepcopy(scenario) if scenario is not None else Scenario()
    scenario.airframe.name = config.airframe
    scenario.validate()
    linear_cases = [case for case in config.cases if case != "swing"]
    keys = [(variant, arm, case) for variant in config.variants for arm in config.arm_control for case in linear_cases]
    nominal = map_ordered(nominal_reference, [(scenario, config, *key) for key in keys], executor=executor)
    references = {key: ref for key, ref in zip(keys, nominal)}
    jobs = [
        (
            scenario,
            config,
            variant,
            level,
            int(np.random.SeedSequence([config.seed, j, i]).generate_state(1)[0]),
            {(arm, case): references[(variant, arm, case)] for arm in config.arm_control for case in linear_cases},
        )
        for variant in config.variants
        for j, level in enumerate(config.levels)
        for i in range(config.samples)
    ]
    results = map_ordered(sample_robustness, jobs, executor=executor)
    summary = dict(
        airframe=config.airframe,
        samples_per_level=config.samples,
        seed=config.seed,
        levels=list(config.levels),
        cases=list(config.cases),
        arm_control=list(config.arm_control),
        errors=list(config.errors),
        cog_offset_per_level_m=config.cog_offset_per_level_m,
        damping_threshold=config.damping_threshold,
        fuselage_mode_share=config.fuselage_mode_share,
        nominal_fuselage_mode={},
        variants={},
        first_failing_level={},
    )
    for variant in config.variants:
        rows = [r for r in results if r["variant"] == variant]
        summary["variants"][variant], summary["first_failing_level"][variant] = {}, {}
        summary["nominal_fuselage_mode"][variant] = {
            arm: {case: references[(variant, arm, case)]["mode"] for case in linear_cases} for arm in config.arm_control
        }
        for arm in config.arm_control:
            cases = {}
            for case in config.cases:
                if not config.runs(arm, case):
                    continue
                cases[case] = {
                    f"{level:g}": dict(
                        **_summarise(case, [r[arm][case] for r in rows if r["level"] == level]),
                        samples=[
                            dict(seed=r["seed"], errors=r["errors"], **r[arm][case])
                            for r in rows
                            if r["level"] == level
                        ],
                    )
                    for level in config.levels
                }
            summary["variants"][variant][arm] = cases
            summary["first_failing_level"][variant][arm] = {
                case: {
                    key: _first_failing_level(per_level, key)
                    for key in ("stable", "above_threshold", "not_diverged")
                    if key in next(iter(per_level.values()))
                }
                for case, per_level in cases.items()
            }
    return summary


def _fraction_text(fraction: dict) -> str:
    low, high = fraction["wilson_95"]
    return f"{fraction['count']}/{fraction['samples']} [{low:.2f}, {high:.2f}]"


def _number(value, spec: str) -> str:
    return "–" if value is None else format(value, spec)


def format_robustness_table(summary: dict) -> str:
    """The study as a Markdown table: a row per variant × arm control × level; per linear
    case the fraction stable and the fraction whose followed fuselage mode has ζ ≥ the
    threshold (count/samples [Wilson 95 %]; a sample that does not trim is not stable, the
    count that trimmed in brackets), that mode's median ζ (min) and its smallest modal
    assurance criterion against the nominal mode, and the least-
    damped mode's median ζ (min) with its most frequent largest state; for the swing the
    median (max) peak attitude error and energy through the F/T sensor ("–": not run)."""
    cases = summary["cases"]
    threshold = summary["damping_threshold"]
    titles = dict(free="(a) free", pole="(b) pole")
    header, rule = ["variant", "arm", "error"], ["---", "---", "---:"]
    for case in cases:
        if case == "swing":
            header += [
                "(c) not diverged",
                "(c) peak attitude error, ° median (max)",
                "(c) energy max \\|H\\|, J median (max)",
            ]
            rule += ["---", "---:", "---:"]
        else:
            header += [
                f"{titles[case]} stable (trimmed)",
                f"{titles[case]} fuselage ζ ≥ {threshold:g}",
                f"{titles[case]} fuselage ζ median (min), match ≥",
                f"{titles[case]} least-damped ζ median (min), state",
            ]
            rule += ["---", "---", "---:", "---"]
    rows = ["| " + " | ".join(header) + " |", "|" + "|".join(rule) + "|"]
    for variant, per_arm in summary["variants"].items():
        for arm, per_case in per_arm.items():
            for level in summary["levels"]:
                key = f"{level:g}"
                cells = [variant, arm, f"±{100 * level:g} %"]
                for case in cases:
                    if case not in per_case:
                        cells += ["–"] * (3 if case == "swing" else 4)
                        continue
                    c = per_case[case][key]
                    if case == "swing":
                        cells += [
                            _fraction_text(c["not_diverged"]),
                            f"{_number(c['median_peak_attitude_error_deg'], '.2f')} "
                            f"({_number(c['max_peak_attitude_error_deg'], '.2f')})",
                            f"{_number(c['median_energy_peak_J'], '.1f')} ({_number(c['max_energy_peak_J'], '.1f')})",
                        ]
                    else:
                        cells += [
                            f"{_fraction_text(c['stable'])} ({c['trimmed']})",
                            _fraction_text(c["above_threshold"]),
                            f"{_number(c['median_fuselage_mode_damping'], '.3f')} "
                            f"({_number(c['min_fuselage_mode_damping'], '.3f')}), "
                            f"{_number(c['min_fuselage_mode_mac'], '.2f')}",
                            f"{_number(c['median_min_damping'], '.3f')} ({_number(c['min_min_damping'], '.3f')}), "
                            f"{c['least_damped_state'] or '–'}",
                        ]
                rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def format_nominal_modes(summary: dict) -> str:
    """One line per variant, arm control and case: the nominal fuselage attitude mode that
    the study follows (frequency, ζ, its roll/pitch share, dominant states)."""
    lines = []
    for variant, per_arm in summary["nominal_fuselage_mode"].items():
        for arm, per_case in per_arm.items():
            for case, mode in per_case.items():
                states = ", ".join(s.removeprefix("plant:") for s in mode["dominant_states"])
                lines.append(
                    f"{variant} ({arm}, {case}): {mode['frequency_hz']:.3f} Hz, ζ {mode['damping_ratio']:.3f}, "
                    f"roll/pitch share {mode['roll_pitch_share']:.2f}; {states}"
                )
    return "\n".join(lines)


def format_first_failures(summary: dict) -> str:
    """One line per variant and arm control: per case the first level at which a sample is
    unstable, its fuselage mode drops below the damping threshold, or (swing) diverges;
    "never" up to the largest level."""
    largest = f"±{100 * max(summary['levels']):g} %"
    names = dict(
        stable="unstable", above_threshold=f"fuselage ζ < {summary['damping_threshold']:g}", not_diverged="diverged"
    )
    lines = []
    for variant, per_arm in summary["first_failing_level"].items():
        for arm, per_case in per_arm.items():
            parts = []
            for case, keys in per_case.items():
                text = ", ".join(
                    f"{names[key]} from ±{100 * level:g} %"
                    if level is not None
                    else f"never {names[key]} up to {largest}"
                    for key, level in keys.items()
                )
                parts.append(f"{case}: {text}")
            lines.append(f"{variant} ({arm}): " + "; ".join(parts))
    return "\n".join(lines)
