"""The mission supervisor alone: every phase transition, guard, timeout and the abort path,
driven by hand-set measurements on its own context."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator

from aerial_manip.loops.mission.scenario import PHASES, MissionConfig
from aerial_manip.loops.mission.supervisor import MissionSupervisor

HOVER_POINT = np.array([1.0, 2.0, 3.0])
# The arm base m under the fuselage (main–tail mount: z_m down), and the ready pose's tcp
# in H: ahead of and below the fuselage.
X_Hm = RigidTransform(RollPitchYaw(np.pi, 0.0, 0.0), [0.0, 0.0, -0.4])
READY_TCP_H = RigidTransform(RollPitchYaw(np.pi, 0.0, 0.0), [0.6, 0.0, -1.2])
DEPTH = 0.25
# Where the tracker sees the grasp point and the fixing's top, in H, hovering at the
# hover point (level, yaw 0: then W and H axes agree), and so where they are in W.
P_HT = READY_TCP_H.translation() - [0.0, 0.0, 0.1]
P_HF = P_HT - [0.0, 0.0, 0.85]
GRASP_W, FIXING_W = HOVER_POINT + P_HT, HOVER_POINT + P_HF


def _H_to_m(p_H):
    return X_Hm.inverse() @ np.asarray(p_H, float)


class Driver:
    """A bare supervisor on its own context: set the measurements, advance whole periods.
    With ``follow`` the measured tcp follows the supervisor's target exactly."""

    def __init__(self, **config):
        # The inputs here are noise-free constants: no stuck-measurement check.
        self.config = MissionConfig(**{"stuck_periods": 0, **config})
        self.supervisor = MissionSupervisor(
            self.config, hover_point_W=HOVER_POINT, ready_tcp_H=READY_TCP_H, X_Hm=X_Hm, insertion_depth_m=DEPTH
        )
        self.simulator = Simulator(self.supervisor)
        self.context = self.simulator.get_mutable_context()
        self.inputs = dict(
            fuselage_state=np.zeros(12),
            p_HT=P_HT,
            v_HT=np.zeros(3),
            target_valid=[0.0],
            p_HF=P_HF,
            v_HF=np.zeros(3),
            fixing_valid=[1.0],
            ee_position_m=_H_to_m(READY_TCP_H.translation()),
            ft_wrench=np.zeros(6),
        )
        self.follow = False
        self.at(self.supervisor.start_position())
        self.simulator.Initialize()

    def set(self, **values):
        self.inputs.update(values)
        for name, value in self.inputs.items():
            self.supervisor.GetInputPort(name).FixValue(self.context, np.asarray(value, float))

    def at(self, position, velocity=(0.0, 0.0, 0.0)):
        """The helicopter (level) at ``position``: the tracked points move in H to match."""
        position = np.asarray(position, float)
        self.set(
            fuselage_state=np.r_[np.zeros(3), position, np.zeros(3), velocity],
            p_HT=GRASP_W - position,
            p_HF=FIXING_W - position,
        )

    def advance(self, seconds):
        for _ in range(int(round(seconds / self.config.period_s))):
            if self.follow:
                self.set(ee_position_m=self.output("ee_target")[0:3])
            self.simulator.AdvanceTo(self.context.get_time() + self.config.period_s)

    @property
    def state(self):
        return self.supervisor.state(self.context)

    def output(self, name):
        return self.supervisor.GetOutputPort(name).Eval(self.context).copy()

    def phase(self):
        index = int(self.output("phase")[0])
        assert PHASES[index] == self.state.phase
        return self.state.phase


def _area(driver):
    return HOVER_POINT + np.asarray(driver.config.area_offset_m)


def _goal(driver):
    return HOVER_POINT  # the tracked point at P_HT puts the hover goal at the hover point


def _to_tracking_on(driver):
    driver.at(_area(driver))
    driver.advance(0.04)
    assert driver.phase() == "tracking_on"


def _to_approach(driver):
    _to_tracking_on(driver)
    driver.set(target_valid=[1.0])
    driver.advance(0.6)
    assert driver.phase() == "approach"


def _to_hover_close(driver):
    _to_approach(driver)
    driver.at(_goal(driver))
    driver.advance(0.04)
    assert driver.phase() == "hover_close"


def _to_grasp(driver):
    _to_hover_close(driver)
    driver.advance(driver.config.settle_time_s + 0.1)
    assert driver.phase() == "grasp"


def _to_pull(driver):
    _to_grasp(driver)
    driver.follow = True
    driver.advance(0.1 / driver.config.reach_speed_m_s + driver.config.gripper_close_s + 0.2)
    assert driver.phase() == "pull"


def _to_retreat(driver, pulled_from=None):
    """Through the pull to the retreat; ``pulled_from``: where the helicopter is during the
    pull (default: where the approach left it)."""
    _to_pull(driver)
    if pulled_from is not None:
        driver.at(pulled_from)
    driver.advance(
        (DEPTH + driver.config.extraction_margin_m) / driver.config.pull_speed_m_s + driver.config.release_time_s + 0.2
    )
    assert driver.phase() == "retreat"


def test_ports_and_initial_outputs():
    driver = Driver()
    s = driver.supervisor
    assert {s.get_input_port(i).get_name() for i in range(s.num_input_ports())} == {
        "fuselage_state",
        "p_HT",
        "v_HT",
        "target_valid",
        "p_HF",
        "v_HF",
        "fixing_valid",
        "ee_position_m",
        "ft_wrench",
        "navigation_health",
    }
    assert driver.phase() == "navigate"
    np.testing.assert_allclose(driver.output("position_target"), driver.supervisor.start_position())
    assert driver.output("grasp")[0] == 0.0 and driver.output("vision_enabled")[0] == 0.0
    # Before the grasp the arm's target is the ready pose, in m.
    np.testing.assert_allclose(driver.output("ee_target")[:3], _H_to_m(READY_TCP_H.translation()), atol=1e-12)
    np.testing.assert_allclose(driver.output("ee_target")[3:6], [0.0, 0.0, 0.0], atol=1e-12)


def test_navigation_moves_the_target_at_cruise_speed_and_arrives_when_slow_and_close():
    driver = Driver()
    start = driver.output("position_target")
    driver.advance(1.0)
    travelled = np.linalg.norm(driver.output("position_target") - start)
    assert travelled == pytest.approx(driver.config.cruise_speed_m_s * 1.0, rel=0.03)
    assert driver.phase() == "navigate"
    driver.at(_area(driver), velocity=(0.5, 0.0, 0.0))  # there, but too fast
    driver.advance(0.1)
    assert driver.phase() == "navigate"
    _to_tracking_on(driver)
    assert driver.output("vision_enabled")[0] == 1.0


def test_tracking_must_hold_half_a_second_before_the_approach():
    driver = Driver()
    _to_tracking_on(driver)
    driver.set(target_valid=[1.0])
    driver.advance(0.4)
    assert driver.phase() == "tracking_on"
    driver.advance(0.2)
    assert driver.phase() == "approach"


def test_the_approach_goal_is_where_the_tracked_point_puts_the_tcp():
    driver = Driver()
    _to_approach(driver)
    # Vision places the grasp point at the estimated position + R_WH p_HT.
    np.testing.assert_allclose(driver.state.grasp_W, GRASP_W, atol=1e-12)
    driver.advance(30.0)  # the target walks there at the approach speed
    np.testing.assert_allclose(
        driver.output("position_target"),
        GRASP_W - READY_TCP_H.translation() + [0.0, 0.0, driver.config.standoff_m],
        atol=1e-9,
    )


def test_the_reach_follows_the_tracked_point_and_closes_on_it():
    driver = Driver()
    _to_grasp(driver)
    step = driver.config.reach_speed_m_s * driver.config.period_s
    # The target starts (nearly) at the ready pose, 0.1 m (the standoff) above the grasp
    # point, and is tied to the tracked point through an offset fixed in W ...
    offset = driver.state.reach_offset_W.copy()
    assert 0.1 - 5 * step <= offset[2] < 0.1 and np.allclose(offset[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(driver.output("ee_target")[:3], _H_to_m(P_HT + offset), atol=1e-12)
    driver.advance(0.5)
    # ... which shrinks at the reach speed; the helicopter drifts 5 cm back, the target with the point.
    np.testing.assert_allclose(driver.state.reach_offset_W, offset - [0.0, 0.0, 25 * step], atol=1e-12)
    driver.at(HOVER_POINT - [0.05, 0.0, 0.0])
    np.testing.assert_allclose(
        driver.output("ee_target")[:3], _H_to_m(P_HT + [0.05, 0.0, 0.0] + driver.state.reach_offset_W), atol=1e-12
    )
    driver.follow = True
    driver.advance(driver.state.reach_offset_W[2] / driver.config.reach_speed_m_s + 0.1)
    assert 0.0 < driver.output("grasp")[0] < 1.0  # closing, on the point
    driver.advance(driver.config.gripper_close_s)
    assert driver.phase() == "pull" and driver.state.grasped


def test_a_tcp_that_slips_off_while_closing_reopens_and_tries_again():
    driver = Driver()
    _to_grasp(driver)
    driver.follow = True
    driver.advance(1.0 + 0.2)
    assert driver.output("grasp")[0] > 0.0
    driver.follow = False
    driver.set(ee_position_m=driver.output("ee_target")[0:3] + [0.05, 0.0, 0.0])
    driver.advance(0.04)
    assert driver.output("grasp")[0] == 0.0 and driver.state.grasp_retries == 1
    driver.follow = True
    driver.advance(driver.config.gripper_close_s + 0.1)
    assert driver.phase() == "pull"


def test_the_retreat_climbs_from_the_hover_point_when_a_gust_has_pushed_the_helicopter_off():
    # A gust at release puts the helicopter 0.46 m off the pole's axis (campaign run 32):
    # the retreat climbs straight up from the hover point over the pole (still on its
    # slide), not from where the gust left the helicopter, and ends there.
    driver = Driver()
    c = driver.config
    pushed = HOVER_POINT + [0.46, 0.0, 0.0]
    _to_retreat(driver, pulled_from=pushed)
    np.testing.assert_allclose(driver.state.retreat_goal, HOVER_POINT + [0.0, 0.0, c.retreat_height_m], atol=1e-9)
    driver.at(pushed + [0.0, 0.0, c.retreat_height_m])
    driver.advance(0.04)
    assert driver.phase() == "retreat"
    driver.at(driver.state.retreat_goal)
    driver.advance(0.04)
    assert driver.phase() == "done"


def test_the_pull_rises_relative_to_the_fixing_and_ends_when_the_pole_is_free():
    driver = Driver()
    _to_pull(driver)
    c = driver.config
    # Where the tcp closed, relative to the fixing (W axes): the gripper closed on the
    # grasp point, 0.85 m above the fixing's top.
    np.testing.assert_allclose(driver.state.pull_offset_W, GRASP_W - FIXING_W, atol=1e-9)
    # The jam holds: a 60 N pull (the F/T reads it) keeps the pole in; the tcp target rises
    # along W up to pull_height_m above where the gripper closed, and the pull goes on.
    driver.set(ft_wrench=[0.0, 0.0, 0.0, 0.0, 0.0, -60.0])
    driver.advance(c.pull_height_m / c.pull_speed_m_s + 0.5)
    assert driver.phase() == "pull" and driver.state.pull_travel_m == c.pull_height_m
    np.testing.assert_allclose(driver.output("ee_target")[0:3], _H_to_m(P_HT + [0.0, 0.0, c.pull_height_m]), atol=1e-9)
    # The helicopter sinks 0.2 m under the load: the target stays put relative to the
    # fixing (the world), so in m it rises by as much.
    driver.at(HOVER_POINT - [0.0, 0.0, 0.2])
    np.testing.assert_allclose(
        driver.output("ee_target")[0:3], _H_to_m(P_HT + [0.0, 0.0, c.pull_height_m + 0.2]), atol=1e-9
    )
    # Free (the force falls below release_force_N), high enough: out after release_time_s.
    driver.set(ft_wrench=[0.0, 0.0, 0.0, 0.0, 0.0, -10.4])
    driver.advance(c.release_time_s + 0.05)
    assert driver.phase() == "retreat" and driver.state.extracted
    driver.at(driver.state.retreat_goal)
    driver.advance(0.04)
    assert driver.phase() == "done"
    assert [name for name, *_ in driver.state.log] == [
        "navigate",
        "tracking_on",
        "approach",
        "hover_close",
        "grasp",
        "pull",
        "retreat",
        "done",
    ]


def test_a_light_force_before_the_tcp_has_risen_is_not_an_extraction():
    driver = Driver()
    _to_pull(driver)
    driver.advance(0.5)  # only 4 cm up: a weak pull must not count as a free pole
    assert driver.phase() == "pull" and not driver.state.extracted


REACH = {
    "navigate": lambda driver: None,
    "tracking_on": _to_tracking_on,
    "approach": _to_approach,
    "hover_close": _to_hover_close,
    "grasp": _to_grasp,
    "pull": _to_pull,
    "retreat": _to_retreat,
}


@pytest.mark.parametrize("phase", list(REACH))
def test_every_phase_times_out_into_the_abort(phase):
    driver = Driver(phase_timeout_s=8.0, settle_time_s=10.0 if phase == "hover_close" else 2.0)
    REACH[phase](driver)
    assert driver.phase() == phase
    driver.follow = False
    if phase == "approach":
        driver.at(_area(driver))  # held away from the goal
    elif phase == "grasp":
        driver.set(ee_position_m=driver.output("ee_target")[0:3] + [0.05, 0.0, 0.0])  # never gets there
    elif phase == "pull":
        driver.set(ft_wrench=[0.0, 0.0, 0.0, 0.0, 0.0, -60.0])  # jammed for good
    elif phase == "retreat":
        driver.at(driver.state.retreat_goal - [0.0, 0.0, 1.0])  # never climbs
    driver.advance(driver.state.t_phase + 8.1 - driver.context.get_time())
    assert driver.phase() == "abort"
    assert driver.state.reason == f"{phase}: timeout after 8 s"


def test_losing_the_target_while_closing_in_holds_then_aborts_opens_the_gripper_and_climbs():
    driver = Driver(fault_hold_s=1.0, abort_climb_m=2.0)
    _to_grasp(driver)
    here = driver.inputs["fuselage_state"][3:6].copy()
    target = driver.output("position_target")
    driver.set(target_valid=[0.0])
    driver.advance(0.5)
    assert driver.phase() == "grasp" and driver.state.hold_fault == "vision: target not tracked"
    np.testing.assert_allclose(driver.output("position_target"), target, atol=1e-12)  # held
    assert driver.output("grasp")[0] == 0.0
    driver.advance(0.56)  # more than fault_hold_s without the target
    assert driver.phase() == "abort"
    assert driver.state.reason == "grasp: vision: target not tracked for more than 1 s"
    assert [r["response"] for r in driver.state.responses] == ["hold", "abort"]
    driver.at(here + [0.3, 0.0, 0.0])  # drifting: the climb starts where the abort began
    driver.advance(20.0)
    np.testing.assert_allclose(driver.output("position_target"), here + [0.0, 0.0, 2.0], atol=1e-12)
    assert driver.output("grasp")[0] == 0.0
    np.testing.assert_allclose(driver.output("ee_target")[:3], _H_to_m(READY_TCP_H.translation()), atol=1e-12)


def test_a_short_vision_loss_is_held_and_the_phase_retried():
    driver = Driver(fault_hold_s=1.0)
    _to_hover_close(driver)
    driver.set(target_valid=[0.0])
    driver.advance(0.5)
    assert driver.phase() == "hover_close" and driver.state.hold_fault is not None
    driver.set(target_valid=[1.0])
    driver.advance(0.1)
    assert driver.state.hold_fault is None
    assert [r["response"] for r in driver.state.responses] == ["hold", "retry"]
    driver.advance(driver.config.settle_time_s + 0.1)
    assert driver.phase() == "grasp"


def test_losing_the_fixing_in_the_pull_holds_then_aborts_and_releases_the_pole():
    driver = Driver(fault_hold_s=0.5)
    _to_pull(driver)
    driver.set(fixing_valid=[0.0])
    driver.advance(0.3)
    assert driver.phase() == "pull" and driver.state.hold_fault == "vision: fixing not tracked"
    driver.advance(0.3)
    assert driver.phase() == "abort" and driver.state.reason == "pull: vision: fixing not tracked for more than 0.5 s"
    assert driver.output("grasp")[0] == 0.0


@pytest.mark.parametrize(
    "health, name", [([0.0, 1.0, 0.0], "GPS stale"), ([0.0, 0.0, 1.0], "GPS rejected"), ([1.0, 0.0, 0.0], "IMU stale")]
)
def test_a_navigation_fault_while_holding_the_pole_aborts_at_once(health, name):
    driver = Driver()
    _to_pull(driver)
    driver.set(navigation_health=health)
    driver.advance(0.04)
    assert driver.phase() == "abort" and driver.state.reason == f"pull: navigation: {name}"
    assert driver.state.responses[-1]["response"] == "abort"


def test_a_stuck_force_measurement_is_a_fault():
    driver = Driver(stuck_periods=5)
    driver.advance(0.2)  # the constant F/T input counts as stuck after 5 periods
    assert driver.state.hold_fault == "ft: force measurement stuck"


def test_an_excessive_interaction_force_aborts_the_pull():
    driver = Driver(max_interaction_force_N=100.0)
    # The F/T force of the free hover (the arm's own weight etc.) is the baseline, not
    # an interaction.
    baseline = np.array([0.0, 0.0, 0.0, 1.0, -2.0, 150.0])
    driver.set(ft_wrench=baseline)
    _to_pull(driver)
    driver.advance(0.1)
    assert driver.phase() == "pull"
    driver.set(ft_wrench=baseline + [0.0, 0.0, 0.0, 0.0, 0.0, 120.0])
    driver.advance(0.04)
    assert driver.phase() == "abort" and "interaction force 120 N > 100 N" in driver.state.reason
