"""The model-error study of D, D̃ and D + C (paper sec. IV): the free hover (a), the hover
holding the jammed pole (b) and the arm swing (c)."""

import numpy as np
import pytest
from conftest import PROCESS_POOL_GROUP

from aerial_manip.core.config import ConfigError, Scenario
from aerial_manip.core.modes import without_frozen_states
from aerial_manip.loops.hover.diagram import hover_context
from aerial_manip.loops.hover.trim import TRIM_TOLERANCE, linearize_hover, trim_and_linearize, trim_hover
from aerial_manip.physics.plant import apply_inertial_errors
from aerial_manip.studies.eigen import least_damped_attitude_mode
from aerial_manip.studies.hover_study import interaction_power
from aerial_manip.studies.robustness import (
    ROLL_PITCH_STATES,
    VARIANTS,
    RobustnessConfig,
    case_hover,
    draw_model_errors,
    format_robustness_table,
    grasp_the_pole,
    robustness_study,
    roll_pitch_share,
)
from aerial_manip.studies.stats import wilson_interval

# The tests that read the study: under pytest-xdist (--dist loadgroup) they run on one
# worker, so the module fixture is computed once, not once per worker.
STUDY_GROUP = pytest.mark.xdist_group("robustness_study")
# The settling run before a perturbed trim (RobustnessConfig.trim_settle_s, default 25 s):
# after 1 s Newton reaches the same equilibrium as after 25 s (every eigenvalue of these
# tests' samples, and of test_dask's, within 1e-12 of it; from 0.5 s too), at a small
# part of the simulation.
SETTLE_S = 1.0


@pytest.fixture(scope="module")
def study():
    """One sample per variant at 0 and ±20 %, the arm held, free and holding the pole
    (D and D̃ at ±20 % settle before their trim)."""
    return robustness_study(
        RobustnessConfig(
            samples=1, levels=[0.0, 0.2], cases=["free", "pole"], seed=3, arm_control=["hold"], trim_settle_s=SETTLE_S
        )
    )


def _matched(expected, actual, rtol):
    """Every eigenvalue of ``expected`` has one of ``actual`` within rtol·max(1, |λ|)."""
    return all(np.min(np.abs(actual - lam)) <= rtol * max(1.0, abs(lam)) for lam in expected)


@STUDY_GROUP
def test_zero_error_follows_each_variants_fuselage_mode_not_the_arms_joint_hold(study):
    for variant in VARIANTS:
        nominal = trim_and_linearize(case_hover(Scenario(), variant, "free"))
        sample = study["variants"][variant]["hold"]["free"]["0"]["samples"][0]
        reference = study["nominal_fuselage_mode"][variant]["hold"]["free"]
        followed, least = sample["fuselage_mode"], sample["least_damped_mode"]
        assert least["damping_ratio"] == sample["min_damping"] <= followed["damping_ratio"]
        # Level 0 rewrites the default inertias: the nominal mode to round-off, a perfect match.
        assert followed["eigenvalue"] == pytest.approx(reference["eigenvalue"], rel=1e-9, abs=1e-9), variant
        assert sample["fuselage_mode_mac"] == pytest.approx(1.0, abs=1e-9), variant
        assert sample["max_real_part"] == pytest.approx(nominal.max_real_part, abs=1e-9), variant
        assert followed["dominant_states"][0] in ROLL_PITCH_STATES and followed["roll_pitch_share"] > 0.7, variant
        assert sample["min_damping"] == pytest.approx(min(m.damping_ratio for m in nominal.modes), abs=1e-9)
        # ±20 % reaches the plant: the slowest (position) mode moves with the mass error.
        perturbed = study["variants"][variant]["hold"]["free"]["0.2"]["samples"][0]
        assert abs(perturbed["max_real_part"] - sample["max_real_part"]) > 1e-3, variant
    # What the old study compared: with D̃ its "least-damped attitude mode" (the fuselage
    # carries 20 % of the mode and its largest fuselage state is an angle) is the held arm's
    # (a joint leads, roll/pitch a small part); the fuselage mode that D̃ shapes is another one.
    tilde = study["variants"]["D_tilde"]["hold"]["free"]["0"]["samples"][0]
    old = least_damped_attitude_mode(trim_and_linearize(case_hover(Scenario(), "D_tilde", "free")).modes)
    assert old.dominant_states[0].startswith("plant:lwr_joint_") and roll_pitch_share(old) < 0.3
    assert abs(old.frequency_hz - tilde["fuselage_mode"]["frequency_hz"]) > 0.5
    # Every variant meets the same perturbed helicopter (the seed depends on level and index only).
    seeds = {v: study["variants"][v]["hold"]["pole"]["0.2"]["samples"][0]["seed"] for v in VARIANTS}
    assert len(set(seeds.values())) == 1


def test_a_lateral_cog_offset_moves_the_trim_as_the_statics_say():
    """The true fuselage's CoM 1 cm to the left (+y in H) of the nominal one. By hand: the
    system's CoG moves by m_f/m of it; the rotor's wrench balances the weight about the new
    CoG, so the hub's roll moment grows by m_f g Δy (the lumped rotor makes hub moments
    directly: its thrust stays on the shaft and the fuselage level, the wrench's line of
    action τ_x/F passes through the new CoG); block D, at rest τ = I K_u K_q (φ_d − φ),
    asks for that with a roll target Δφ_d = m_f g Δy / (I_xx K_u K_q); and the position loop
    (no integral), tan φ_d = −m k_p e_y / f, gives it at a position error g tan Δφ_d / k_p."""
    hover = case_hover(Scenario(), "D", "free")
    am, plant = hover.am, hover.am.plant
    nominal = trim_hover(hover)
    context = nominal.context.Clone()
    dy = 0.01
    apply_inertial_errors(am, plant.GetMyContextFromRoot(context), {}, [0.0, dy, 0.0])
    offset = trim_hover(hover, context)
    assert nominal.converged and offset.converged
    m_f, m = am.fuselage.default_mass(), hover.model.total_mass_kg
    g, gains, I_xx = hover.scenario.gravity_m_s2, hover.scenario.helicopter_control, hover.model.I[0, 0]
    weight_moment = m_f * g * dy

    def at(trim):
        wrench = hover.diagram.GetOutputPort("rotor_wrench_H").Eval(trim.context)  # [τ; f] about Ho, in H
        plant_context = plant.GetMyContextFromRoot(trim.context)
        X_WH = am.fuselage.EvalPoseInWorld(plant_context)
        p_cm_H = X_WH.inverse() @ plant.CalcCenterOfMassPositionInWorld(
            plant_context, [am.airframe, *am.arm_and_gripper_instances()]
        )
        attitude = hover.systems["attitude"]
        target = attitude.GetInputPort("attitude_target").Eval(attitude.GetMyContextFromRoot(trim.context))
        return wrench, p_cm_H, hover.fuselage_state(trim.context), target

    (w0, cm0, s0, t0), (w1, cm1, s1, t1) = at(nominal), at(offset)
    assert cm1[1] - cm0[1] == pytest.approx(m_f / m * dy, rel=1e-9)
    for wrench, p_cm in ((w0, cm0), (w1, cm1)):
        # The rotor's moment about the system's CoG vanishes: its wrench passes through it.
        about_cog = wrench[:3] - np.cross(p_cm, wrench[3:])
        np.testing.assert_allclose(about_cog[:2], 0.0, atol=1e-6 * m * g)
    assert w1[0] - w0[0] == pytest.approx(weight_moment, rel=1e-6)
    assert w1[1] - w0[1] == pytest.approx(0.0, abs=1e-9 * weight_moment)
    # The fuselage stays level (to round-off against the target's 0.39°)...
    assert np.abs(s1[:2] - s0[:2]).max() < 1e-9
    # ... the attitude loop holds the moment with a roll target ...
    target_change = weight_moment / (I_xx * gains.k_u_1_s * gains.k_q_1_s)
    assert t1[0] - t0[0] == pytest.approx(target_change, rel=1e-6)
    # ... that the position loop gives at a lateral position error (the hover drifts left).
    assert s1[4] - s0[4] == pytest.approx(g * np.tan(target_change) / gains.k_p_1_s2, rel=1e-3)


def test_holding_the_pole_adds_its_states_and_couples_the_hover_to_the_ground():
    scenario = Scenario()
    free = trim_and_linearize(case_hover(scenario, "D_with_C", "free"))
    hover = case_hover(scenario, "D_with_C", "pole")
    plant, am = hover.am.plant, hover.am
    open_trim = trim_hover(hover)
    assert open_trim.converged
    # Grasp open: the stuck jam carries the pole's weight.
    jam = hover.systems["pole_jam"]
    friction = jam.GetOutputPort("friction_force").Eval(jam.GetMyContextFromRoot(open_trim.context))[0]
    pole = plant.GetBodyByName("pole", am.scene).default_mass()
    assert friction == pytest.approx(pole * scenario.gravity_m_s2, rel=1e-9)
    linear, names = linearize_hover(hover, open_trim)
    A_open, kept, frozen = without_frozen_states(linear.A(), names)
    # Slide position and rate, and the jam's stick point and loosening (frozen while stuck).
    assert len(names) == len(free.state_names) + 4
    assert frozen == ["environment.pole_jam:x0", "environment.pole_jam:x1"]
    # Open, the pole is decoupled: the free hover's eigenvalues plus the pole on the jam's
    # spring-damper, m s² + c s + k = 0.
    c, k = scenario.scene.jam_damping_N_s_m, scenario.scene.jam_stiffness_N_m
    pole_roots = np.roots([pole, c, k])
    open_eigenvalues = np.linalg.eigvals(A_open)
    assert len(open_eigenvalues) == len(free.eigenvalues) + 2
    assert _matched(np.r_[free.eigenvalues, pole_roots], open_eigenvalues, rtol=1e-6)

    # Closed on the pole, the tcp on its grasp point: still an equilibrium, with no force.
    held = grasp_the_pole(hover, open_trim)
    plant_context = plant.GetMyContextFromRoot(held)
    np.testing.assert_allclose(
        am.frame_E.CalcPoseInWorld(plant_context).translation(),
        plant.GetFrameByName("grasp_point", am.scene).CalcPoseInWorld(plant_context).translation(),
        rtol=0,
        atol=1e-12,
    )
    assert np.abs(hover.diagram.EvalTimeDerivatives(held).CopyToVector()).max() <= TRIM_TOLERANCE
    np.testing.assert_allclose(hover.diagram.GetOutputPort("grasp_force").Eval(held), np.zeros(3), atol=1e-6)
    trim = trim_hover(hover, held)
    linear, names = linearize_hover(hover, trim)
    A_held, _, frozen = without_frozen_states(linear.A(), names)
    assert frozen == ["environment.pole_jam:x0", "environment.pole_jam:x1"]
    held_eigenvalues = np.linalg.eigvals(A_held)
    # The grasp spring ties the helicopter to the ground: the free hover's slowest mode
    # (the height loop s² + k_v s + k_p) is gone, every slow eigenvalue has moved.
    slow_free = free.eigenvalues[np.abs(free.eigenvalues) < 3.0]
    assert len(slow_free) == 6
    assert all(np.min(np.abs(held_eigenvalues - lam)) > 0.05 for lam in slow_free)
    assert held_eigenvalues.real.max() < 0.0


@PROCESS_POOL_GROUP
def test_study_is_deterministic_for_a_seed_and_the_same_on_a_process_pool(process_pool):
    config = RobustnessConfig(
        samples=1,
        levels=[0.1],
        seed=5,
        variants=["D_tilde"],
        cases=["free"],
        arm_control=["hold"],
        trim_settle_s=SETTLE_S,
    )
    pooled = robustness_study(config, executor=process_pool)
    serial = robustness_study(config)
    assert pooled == serial
    # The sample settles before its trim: that path too runs the same on the pool.
    sample = serial["variants"]["D_tilde"]["hold"]["free"]["0.1"]["samples"][0]
    assert sample["settled_before_trim"] and sample["trimmed"]
    am = case_hover(Scenario(), "D", "free").am
    first = draw_model_errors(am, np.random.default_rng(7), 0.15, config)
    assert first == draw_model_errors(am, np.random.default_rng(7), 0.15, config)
    assert first != draw_model_errors(am, np.random.default_rng(8), 0.15, config)
    factors = np.array(list(first.inertial.values()))
    assert factors.shape == (len(first.inertial), 3) and np.all(np.abs(factors - 1.0) <= 0.15)
    assert "fuselage" in first.inertial and "lwr_link_4" in first.inertial and "pole" not in first.inertial
    # The CoG offset: ±cog_offset_per_level_m · level per axis; the rotor factors within 1 ± level.
    assert np.all(np.abs(first.fuselage_cog_offset_H_m) <= 0.15 * config.cog_offset_per_level_m)
    assert np.linalg.norm(first.fuselage_cog_offset_H_m) > 0
    assert abs(first.rotor_momentum_factor - 1) <= 0.15 and abs(first.rotor_lag_factor - 1) <= 0.15
    # A kind left out is nominal, the others keep their values.
    only_cog = draw_model_errors(am, np.random.default_rng(7), 0.15, RobustnessConfig(errors=["cog"]))
    assert only_cog.inertial == {} and only_cog.rotor_momentum_factor == 1.0 == only_cog.rotor_lag_factor
    assert only_cog.fuselage_cog_offset_H_m == first.fuselage_cog_offset_H_m
    rotor = first.true_rotor(Scenario())
    nominal = Scenario().rotor_config()
    assert rotor.spin_inertia_kg_m2 == pytest.approx(nominal.spin_inertia_kg_m2 * first.rotor_momentum_factor)
    assert rotor.torque_bandwidth_hz == pytest.approx(nominal.torque_bandwidth_hz * first.rotor_lag_factor)


def test_interaction_power_is_the_sensor_wrench_times_the_fuselage_twist_at_m():
    hover = case_hover(Scenario(), "D", "free")
    context = hover_context(hover)
    plant = hover.am.plant
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetPositions(plant_context, hover.am.airframe, [0.1, -0.2, 0.3, 1.0, 2.0, 3.0])
    plant.SetVelocities(plant_context, np.random.default_rng(0).normal(size=plant.num_velocities()))
    wrench = hover.diagram.GetOutputPort("ft_wrench").Eval(context)
    power = interaction_power(hover, hover.fuselage_state(context)[None, :], wrench[None, :])[0]
    # Drake's own frame kinematics: the wrench (in m) rotated to W, times V_Wm.
    R_Wm = hover.am.frame_m.CalcPoseInWorld(plant_context).rotation().matrix()
    V_Wm = hover.am.frame_m.CalcSpatialVelocityInWorld(plant_context)
    expected = (R_Wm @ wrench[:3]) @ V_Wm.rotational() + (R_Wm @ wrench[3:]) @ V_Wm.translational()
    assert abs(expected) > 1.0
    assert power == pytest.approx(expected, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize(
    "k, n, expected",
    [
        # By hand, z = 1.959964: k = 0 gives [0, z²/(n + z²)]; k = n/2 is symmetric about 1/2.
        (0, 20, (0.0, 0.161125)),
        (20, 20, (0.838875, 1.0)),
        (10, 20, (0.299298, 0.700702)),
        (1, 1, (0.206549, 1.0)),
    ],
)
def test_wilson_interval(k, n, expected):
    np.testing.assert_allclose(wilson_interval(k, n), expected, rtol=0, atol=2e-6)


@pytest.mark.parametrize(
    "config, message",
    [
        (RobustnessConfig(levels=[0.7]), r"robustness.levels: each level must be in \[0, 0.5\), got 0.7"),
        (RobustnessConfig(levels=[]), "robustness.levels: give at least one"),
        (RobustnessConfig(variants=["D_tilde_with_C"]), "robustness.variants: unknown variant 'D_tilde_with_C'"),
        (RobustnessConfig(cases=["hover"]), "robustness.cases: unknown case 'hover'; allowed: free, pole, swing"),
        (RobustnessConfig(errors=["wind"]), "robustness.errors: unknown error 'wind'; allowed: inertial, cog"),
        (RobustnessConfig(arm_control=["loose"]), "robustness.arm_control: unknown arm control 'loose'"),
        (
            RobustnessConfig(arm_control=["active"], cases=["swing"]),
            "robustness.cases: the swing drives the joint hold",
        ),
        (RobustnessConfig(samples=0), "robustness.samples: must be an integer >= 1, got 0"),
        (RobustnessConfig(damping_threshold=1.5), r"robustness.damping_threshold: must be in \(0, 1\)"),
        (RobustnessConfig(fuselage_mode_share=0.0), r"robustness.fuselage_mode_share: must be in \(0, 1\)"),
        (RobustnessConfig(cog_offset_per_level_m=0.5), r"robustness.cog_offset_per_level_m: must be in \(0, 0.2\] m"),
    ],
)
def test_robustness_config_is_validated(config, message):
    with pytest.raises(ConfigError, match=message):
        robustness_study(config)


def test_arm_swing_needs_the_joint_hold():
    scenario = Scenario(coupling="independent")
    scenario.arm_swing.enabled = True
    with pytest.raises(ConfigError, match="arm_swing.enabled: the swing drives the joint hold"):
        scenario.validate()


@STUDY_GROUP
def test_table_lists_every_variant_and_level(study):
    table = format_robustness_table(study).splitlines()
    assert len(table) == 2 + len(VARIANTS) * 2
    assert table[2].startswith("| D | hold | ±0 % | 1/1 [0.21, 1.00] (1) | 1/1 [0.21, 1.00] |")
