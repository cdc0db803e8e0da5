"""Contract tests of the disturbances of the hover: the lateral gust and the target sway."""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd

from aerial_manip.core.config import DisturbanceConfig
from aerial_manip.physics.disturbances import EndEffectorTargetMotion, FuselageGust, raised_cosine

CONFIG = DisturbanceConfig(
    enabled=True,
    gust_peak_N=80.0,
    gust_start_s=1.0,
    gust_duration_s=2.0,
    target_amplitude_m=0.05,
    target_period_s=8.0,
    target_start_s=0.5,
)


def _gust_force(system, t):
    context = system.CreateDefaultContext()
    context.SetTime(t)
    (force,) = system.GetOutputPort("spatial_force").Eval(context)
    return force


def test_gust_ports_and_scalar_conversion():
    gust = FuselageGust(7, CONFIG)
    assert gust.num_input_ports() == 0
    assert [gust.get_output_port(i).get_name() for i in range(gust.num_output_ports())] == ["spatial_force"]
    assert gust.CreateDefaultContext().num_total_states() == 0
    assert gust.ToAutoDiffXd() is not None and gust.ToSymbolic() is not None


@pytest.mark.parametrize(
    "t, expected_N",
    [
        (0.0, 0.0),
        (0.999, 0.0),  # before the gust
        (1.5, 40.0),  # a quarter in: (1 − cos(π/2))/2 = 1/2 of the peak
        (2.0, 80.0),  # mid-pulse: the peak
        (2.5, 40.0),
        (3.0, 0.0),
        (4.0, 0.0),  # falling, over
    ],
)
def test_gust_is_a_raised_cosine_along_world_y_at_the_fuselage_com(t, expected_N):
    gust = FuselageGust(7, CONFIG)
    if not 1.0 <= t <= 3.0:  # outside the pulse the gust applies nothing
        context = gust.CreateDefaultContext()
        context.SetTime(t)
        assert gust.GetOutputPort("spatial_force").Eval(context) == [] and expected_N == 0.0
        return
    force = _gust_force(gust, t)
    assert int(force.body_index) == 7
    np.testing.assert_array_equal(force.p_BoBq_B, np.zeros(3))
    # The raised cosine at these times rounds at a few eps of the 80 N peak.
    np.testing.assert_allclose(force.F_Bq_W.translational(), [0.0, expected_N, 0.0], rtol=1e-13, atol=1e-12)
    np.testing.assert_array_equal(force.F_Bq_W.rotational(), np.zeros(3))


def test_gust_has_the_autodiff_scalar_type_after_conversion():
    gust = FuselageGust(7, CONFIG).ToAutoDiffXd()
    context = gust.CreateDefaultContext()
    context.SetTime(2.0)
    (force,) = gust.GetOutputPort("spatial_force").Eval(context)
    value = force.F_Bq_W.translational()[1]
    assert isinstance(value, AutoDiffXd) and value.value() == pytest.approx(80.0, rel=1e-13)


def test_raised_cosine_integrates_to_half_its_duration():
    t = np.linspace(0.0, 5.0, 50001)
    area = np.trapezoid([raised_cosine(x, 1.0, 2.0) for x in t], t)
    assert area == pytest.approx(1.0, rel=1e-6)  # ∫ (1 − cos)/2 over one period = duration / 2


def _target(system, t, base):
    context = system.CreateDefaultContext()
    context.SetTime(t)
    system.GetInputPort("ee_target").FixValue(context, base)
    return system.GetOutputPort("ee_target").Eval(context)


def test_target_motion_ports_and_scalar_conversion():
    motion = EndEffectorTargetMotion(CONFIG)
    assert motion.GetInputPort("ee_target").size() == 12 and motion.GetOutputPort("ee_target").size() == 12
    assert motion.CreateDefaultContext().num_total_states() == 0
    assert motion.ToAutoDiffXd() is not None and motion.ToSymbolic() is not None


def test_target_motion_adds_the_sway_to_y_and_its_rate_to_v_y_only():
    base = np.arange(12, dtype=float) * 0.1 - 0.3
    motion = EndEffectorTargetMotion(CONFIG)
    a, P, t0 = CONFIG.target_amplitude_m, CONFIG.target_period_s, CONFIG.target_start_s
    np.testing.assert_array_equal(_target(motion, 0.4, base), base)  # not started
    for t, dy, dv in (
        (t0 + P / 4, a / 2, a * math.pi / P),  # a (1 − cos(π/2))/2, a π/P sin(π/2)
        (t0 + P / 2, a, 0.0),  # the full amplitude, at rest
        (t0 + P, 0.0, 0.0),
    ):  # back where it started
        out = _target(motion, t, base)
        expected = base.copy()
        expected[1] += dy
        expected[7] += dv
        # cos(π/2) is 6e-17, not 0, and the sums round at eps of the 0.8 m/rad values: 1e-13.
        np.testing.assert_allclose(out, expected, rtol=0, atol=1e-13)


def test_target_motion_rate_is_the_derivative_of_its_position():
    motion = EndEffectorTargetMotion(CONFIG)
    base = np.zeros(12)
    h = 1e-6
    for t in (0.7, 2.3, 5.9):
        rate = (_target(motion, t + h, base)[1] - _target(motion, t - h, base)[1]) / (2 * h)
        assert _target(motion, t, base)[7] == pytest.approx(rate, rel=1e-7, abs=1e-12)


# The LWR's rated speeds (models/README.md §2.3), rad/s, and the main–tail arm pose, rad.
RATED = np.radians([110.0, 110.0, 128.0, 128.0, 204.0, 184.0, 184.0])
LIMIT = np.radians([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 170.0])
Q0 = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0])


def _swing_target(system, t):
    context = system.CreateDefaultContext()
    context.SetTime(t)
    return system.GetOutputPort("arm_target").Eval(context)


def test_arm_swing_reaches_the_rated_speed_toward_the_middle_of_each_range_and_returns():
    from aerial_manip.core.config import ArmSwingConfig
    from aerial_manip.physics.disturbances import ArmJointSwing, joint_swing_amplitudes

    config = ArmSwingConfig(enabled=True, joints=[1, 2, 4], speed_fraction=1.0, period_s=2.0, start_s=0.5)
    amplitudes = joint_swing_amplitudes(config, Q0, -LIMIT, LIMIT, RATED)
    # |A| = v P / π; joint 1 at 0 swings up, joint 2 (0.6) down, joint 4 (−1.2) up.
    expected = np.zeros(7)
    expected[[0, 1, 3]] = np.array([1.0, -1.0, 1.0]) * RATED[[0, 1, 3]] * 2.0 / np.pi
    np.testing.assert_allclose(amplitudes, expected, rtol=1e-13, atol=0)  # the formula in another order
    swing = ArmJointSwing(config, Q0, amplitudes)
    assert swing.num_input_ports() == 0 and swing.ToAutoDiffXd() is not None
    # Q0 + A sin(·) where the sine is 0 only up to rounding (sin(π) = 1.2e-16): 1e-13 of
    # the 1.2 rad angles.
    np.testing.assert_allclose(_swing_target(swing, 0.4), np.r_[Q0, np.zeros(7)], rtol=0, atol=1e-13)
    quarter = _swing_target(swing, 0.5 + 0.5)  # a quarter period in: the peak rate, half the amplitude
    np.testing.assert_allclose(quarter[7:], expected * np.pi / 2.0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(np.abs(quarter[7:])[[0, 1, 3]], RATED[[0, 1, 3]], rtol=1e-12)
    np.testing.assert_allclose(quarter[:7], Q0 + 0.5 * expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(_swing_target(swing, 1.5)[:7], Q0 + expected, rtol=1e-12, atol=1e-15)  # turn
    np.testing.assert_allclose(_swing_target(swing, 2.6), np.r_[Q0, np.zeros(7)], rtol=0, atol=1e-13)


def test_arm_swing_outside_a_joint_range_is_refused():
    from aerial_manip.core.config import ArmSwingConfig, ConfigError
    from aerial_manip.physics.disturbances import joint_swing_amplitudes

    # Joint 4 from −1.2 rad toward 0 at 128 °/s over 6 s would swing 4.27 rad, past +2.09.
    with pytest.raises(ConfigError, match=r"arm_swing.period_s: joint 4 would swing 244°"):
        joint_swing_amplitudes(ArmSwingConfig(joints=[4], period_s=6.0), Q0, -LIMIT, LIMIT, RATED)
    with pytest.raises(ConfigError, match=r"arm_swing.joints: expected distinct joint numbers in 1..7"):
        ArmSwingConfig(joints=[0, 2]).validate()
