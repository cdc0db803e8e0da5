"""What a mission run needs: the physical scenario, the sensors, the supervisor's
waypoints, speeds, guards and timeouts, and the controllers' sample rates.

Mission files are YAML overlays on ``MissionScenario`` (``config.load_scenario(...,
schema=MissionScenario)``).
"""

from dataclasses import dataclass, field

from aerial_manip.core.config import (
    LWR_MAX_TCP_SPEED_M_S,
    LWR_REACH_M,
    SENSOR_CLASS_LIMITS,
    ControllerRates,
    Scenario,
    check_at_most,
    check_finite_vector,
    check_positive,
    fail,
)
from aerial_manip.core.safety import Envelope
from aerial_manip.physics.faults import FaultConfig, validate_faults
from aerial_manip.sensors.estimation import NavigationFilterConfig, TargetTrackerConfig
from aerial_manip.sensors.realistic import SensorsConfig

# The farthest a waypoint or climb may take the helicopter, m: half the safe envelope's
# distance from the origin (safety.Envelope), which stops a run beyond it as diverged.
MAX_EXCURSION_M = Envelope().max_distance_m / 2

# The pole's mass (models/scene), kg: what the jam and the grasp springs act on.
POLE_MASS_KG = 1.06

# The supervisor's phases, in the order of a successful mission, then the abort.
PHASES = ("navigate", "tracking_on", "approach", "hover_close", "grasp", "pull", "retreat", "done", "abort")


@dataclass
class MissionConfig:
    """Waypoints, speeds, guards and timeouts of the mission supervisor."""

    # Start of the flight relative to the grasp hover point, m (W); each component within
    # ±MAX_EXCURSION_M (as retreat_height_m and abort_climb_m): inside the safe envelope.
    start_offset_m: list[float] = field(default_factory=lambda: [-8.0, 0.0, 3.0])
    # GPS waypoint of the target area relative to the grasp hover point, m (W).
    area_offset_m: list[float] = field(default_factory=lambda: [-2.0, 0.0, 1.0])
    # The helicopter hovers this far above the point where the arm's ready pose would
    # put the tcp on the grasp point, m (so the arm reaches down a little); at most the
    # arm's reach (LWR_REACH_M), as pull_height_m.
    standoff_m: float = 0.10
    # Speeds of the moving targets: cruise and approach of the helicopter, m/s, at most
    # the airframe's speed limit (Scenario.speed_limit_m_s: the hover models' airspeed);
    # the end-effector reaching the grasp point and pulling, m/s, at most the LWR's tcp
    # speed (LWR_MAX_TCP_SPEED_M_S).
    cruise_speed_m_s: float = 1.5
    approach_speed_m_s: float = 0.4
    reach_speed_m_s: float = 0.10
    pull_speed_m_s: float = 0.08
    # Pull the end-effector target this far up from the grasp point, m.
    pull_height_m: float = 0.45
    # Retreat: climb this far, m.
    retreat_height_m: float = 2.0
    # Guards: position tolerance, m (at most safe_distance_m: "arrived" is safe), and
    # speed, m/s (at most the airframe's speed limit), for "arrived"; tcp-to-grasp-point
    # distance to close the gripper, m (at most the arm's reach); hover settling time, s
    # (this, gripper_close_s and release_time_s at most phase_timeout_s: a longer one would
    # time its phase out first).
    arrive_tolerance_m: float = 0.15
    arrive_speed_m_s: float = 0.15
    grasp_tolerance_m: float = 0.02
    settle_time_s: float = 2.0
    # Time the gripper takes to close, s.
    gripper_close_s: float = 0.5
    # Extraction, from measurements: the tcp has risen by the pole's insertion depth plus
    # this margin since the gripper closed, m, and the interaction force has stayed below
    # release_force_N for release_time_s. 20 N lies between the pole's weight (1.06 kg:
    # 10.4 N) and what the fixing holds it with while it slides (15 N friction + weight);
    # below max_interaction_force_N (a release force above the abort force aborts first).
    extraction_margin_m: float = 0.03
    release_force_N: float = 20.0
    release_time_s: float = 0.2
    # The protection wall (paper sec. V, Fig. 8: the arm "reached a virtual protection wall
    # and slid on it"): a plane in m, normal to the pull, this far along the pull beyond
    # the point where the pole leaves its fixing, m; so the pull's follow-through and the
    # retreat meet it. It sets impedance.wall (enabled, normal_m, offset_m) unless
    # wall_from_mission is false, when impedance.wall is used as given.
    wall_from_mission: bool = True
    wall_clearance_m: float = 0.05
    # Abort when the F/T force exceeds this, N (LWR payload class); at most the F/T
    # sensor class's range (config.SENSOR_CLASS_LIMITS: beyond it the sensor saturates first).
    max_interaction_force_N: float = 250.0
    # Timeout of every phase, s; no upper bound: a timeout only ends a phase early, and
    # duration_s ends the run.
    phase_timeout_s: float = 40.0
    # Supervisor period, s: at most release_time_s, the shortest guard (one period each).
    period_s: float = 0.02
    # Fault responses (the supervisor module's docstring): a fault seen in the measurements (the
    # navigation filter's health, vision lost, a stuck F/T or tcp measurement) holds the
    # helicopter's and the arm's targets; cleared within fault_hold_s the phase is retried,
    # else the mission aborts (gripper opened, arm folded, climb of abort_climb_m). A
    # navigation or F/T fault while the arm holds the pole aborts at once. fault_hold_s at
    # most phase_timeout_s (a persisting fault must end in the abort, not in a timeout).
    fault_hold_s: float = 2.0
    abort_climb_m: float = 2.0
    # A measurement bit-identical over this many supervisor periods is stuck (a sensor
    # with noise never repeats exactly; 0: no such check, for noise-free inputs); at most
    # phase_timeout_s of periods (a longer check never fires within a phase).
    stuck_periods: int = 10
    # The run is safe (summary "safe") only with the true helicopter within this of its
    # position target all along, m; at most MAX_EXCURSION_M.
    safe_distance_m: float = 1.0

    def validate(self, path: str = "mission") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        for name in ("start_offset_m", "area_offset_m"):
            check_finite_vector(
                f"{path}.{name}",
                getattr(self, name),
                3,
                bound=MAX_EXCURSION_M,
                why="m; half the safe envelope's distance (safety.Envelope)",
            )
        for name in ("standoff_m", "wall_clearance_m"):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        for name in (
            "cruise_speed_m_s",
            "approach_speed_m_s",
            "reach_speed_m_s",
            "pull_speed_m_s",
            "pull_height_m",
            "retreat_height_m",
            "arrive_tolerance_m",
            "arrive_speed_m_s",
            "grasp_tolerance_m",
            "settle_time_s",
            "max_interaction_force_N",
            "phase_timeout_s",
            "period_s",
            "gripper_close_s",
            "extraction_margin_m",
            "release_force_N",
            "release_time_s",
        ):
            check_positive(f"{path}.{name}", getattr(self, name))
        for name in ("fault_hold_s", "safe_distance_m"):
            check_positive(f"{path}.{name}", getattr(self, name))
        check_positive(f"{path}.abort_climb_m", self.abort_climb_m, allow_zero=True)
        for name in ("retreat_height_m", "abort_climb_m"):
            check_at_most(
                f"{path}.{name}",
                getattr(self, name),
                MAX_EXCURSION_M,
                allow_zero=True,
                why="m; half the safe envelope's distance (safety.Envelope)",
            )
        for name in ("standoff_m", "pull_height_m"):
            check_at_most(
                f"{path}.{name}",
                getattr(self, name),
                LWR_REACH_M,
                allow_zero=True,
                why="m; the LWR's reach from shoulder to tcp",
            )
        for name in ("reach_speed_m_s", "pull_speed_m_s"):
            check_at_most(
                f"{path}.{name}",
                getattr(self, name),
                LWR_MAX_TCP_SPEED_M_S,
                why="m/s; the tcp speed of the LWR's slowest joint at full reach",
            )
        for name in ("settle_time_s", "gripper_close_s", "release_time_s", "fault_hold_s"):
            check_at_most(
                f"{path}.{name}",
                getattr(self, name),
                self.phase_timeout_s,
                why="s; phase_timeout_s: its phase would time out first",
            )
        check_at_most(
            f"{path}.safe_distance_m",
            self.safe_distance_m,
            MAX_EXCURSION_M,
            why="m; half the safe envelope's distance (safety.Envelope)",
        )
        check_at_most(
            f"{path}.arrive_tolerance_m",
            self.arrive_tolerance_m,
            self.safe_distance_m,
            why="m; safe_distance_m: an arrival must be safe",
        )
        for name in ("grasp_tolerance_m", "extraction_margin_m", "wall_clearance_m"):
            check_at_most(
                f"{path}.{name}",
                getattr(self, name),
                LWR_REACH_M,
                allow_zero=name == "wall_clearance_m",
                why="m; the LWR's reach from shoulder to tcp",
            )
        check_at_most(
            f"{path}.max_interaction_force_N",
            self.max_interaction_force_N,
            SENSOR_CLASS_LIMITS["ft"]["force_bias_N"],
            why="N; the F/T sensor class's range",
        )
        check_at_most(
            f"{path}.period_s",
            self.period_s,
            self.release_time_s,
            why="s; release_time_s, the shortest guard, needs a period",
        )
        if self.stuck_periods * self.period_s > self.phase_timeout_s:
            fail(
                f"{path}.stuck_periods",
                f"{self.stuck_periods} periods of {self.period_s:g} s exceed "
                f"phase_timeout_s ({self.phase_timeout_s:g} s): the check would never fire within a phase",
            )
        if self.release_force_N >= self.max_interaction_force_N:
            fail(
                f"{path}.release_force_N",
                f"must be below max_interaction_force_N ({self.max_interaction_force_N:g} "
                f"N: the abort force), got {self.release_force_N!r}",
            )
        if isinstance(self.stuck_periods, bool) or not isinstance(self.stuck_periods, int) or self.stuck_periods < 0:
            fail(f"{path}.stuck_periods", f"must be an integer >= 0, got {self.stuck_periods!r}")


@dataclass
class MissionScenario:
    """Everything a mission run needs: the physical scenario, sensors, supervisor."""

    scenario: Scenario = field(default_factory=lambda: _mission_defaults())
    sensors: SensorsConfig = field(default_factory=lambda: _mission_sensors())
    mission: MissionConfig = field(default_factory=MissionConfig)
    controller_rates: ControllerRates = field(default_factory=ControllerRates)
    # The navigation filter (INS/GPS) and the target tracker (vision, relative).
    estimator: NavigationFilterConfig = field(default_factory=NavigationFilterConfig)
    tracker: TargetTrackerConfig = field(default_factory=TargetTrackerConfig)
    # Simulated time limit of the whole mission, s; no upper bound: every phase ends
    # within phase_timeout_s, and the run 2 s after done or abort.
    duration_s: float = 120.0
    # The plant's period, s: a discrete plant stepped with the LWR's 1 kHz joint loop (one
    # evaluation of every system per step, no integrator restarts at the sensor samples),
    # or 0: a continuous plant with a fixed RK2 step of the joint sensors' period (the
    # flapping rotor needs it). The joint sensors' period must be a whole number of steps.
    plant_time_step_s: float = 0.001
    # Injected faults (aerial_manip/physics/faults.py; supervisor.py for the responses): each a target,
    # kind, start_s, duration_s and magnitude; empty: none.
    faults: list[FaultConfig] = field(default_factory=list)

    def validate(self) -> "MissionScenario":
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range. Returns self."""
        self.scenario.validate("scenario")
        if not self.scenario.scene.enabled:
            fail("scenario.scene.enabled", "the mission needs the pole scene (true)")
        if self.scenario.coupling == "none":
            fail("scenario.coupling", "the mission needs the impedance controller (a coupling mode)")
        if self.scenario.impedance.target_frame != "base":
            fail(
                "scenario.impedance.target_frame",
                'the mission\'s arm reaches relative to the helicopter (vision): it must be "base"',
            )
        self.sensors.validate("sensors")
        self.mission.validate("mission")
        limit = self.scenario.speed_limit_m_s()
        for name in ("cruise_speed_m_s", "approach_speed_m_s", "arrive_speed_m_s"):
            check_at_most(
                f"mission.{name}",
                getattr(self.mission, name),
                limit,
                why="m/s; the airframe's speed limit, the hover models' airspeed (Scenario.speed_limit_m_s)",
            )
        self._validate_rates()
        self._validate_gains_against_rates()
        self.estimator.validate("estimator")
        self.tracker.validate("tracker")
        check_positive("duration_s", self.duration_s)
        self._validate_time_step()
        validate_faults(self.faults, "faults")
        return self

    def simulation_step_s(self) -> float:
        """The step the plant advances by: plant_time_step_s, or with 0 the fixed RK2 step
        of the joint sensors' period (mission.run), s."""
        return self.plant_time_step_s if self.plant_time_step_s > 0.0 else 1.0 / self.sensors.joints.rate_hz

    def _validate_rates(self) -> None:
        # The controllers' holds run between the supervisor's period (slower, they would
        # skip its commands) and the simulation step (faster, the plant never sees it);
        # a sensor sampling faster than the step would repeat the same state.
        check_positive("plant_time_step_s", self.plant_time_step_s, allow_zero=True)
        max_hz = 1.0 / self.simulation_step_s()
        self.controller_rates.validate("controller_rates", min_hz=1.0 / self.mission.period_s, max_hz=max_hz)
        for name in ("imu", "gps", "ft", "joints", "vision"):
            rate = getattr(self.sensors, name).rate_hz
            if rate > max_hz * (1 + 1e-9):
                fail(f"sensors.{name}.rate_hz", f"{rate:g} Hz is faster than the simulation step ({max_hz:g} Hz)")

    # The helicopter's gains by the loop that runs them (closed_loop.add_helicopter): the
    # lift and attitude target at position_hz, the hub torques at attitude_hz, the yaw
    # torque at yaw_hz; (field, order): a gain of order n (1/s^n) enters as k^(1/n).
    _GAINS_BY_RATE = {
        "position_hz": (("k_p_1_s2", 2), ("k_v_1_s", 1)),
        "attitude_hz": (("k_q_1_s", 1), ("k_u_1_s", 1)),
        "yaw_hz": (("k_yaw_1_s", 1), ("k_yaw_rate_1_s", 1)),
    }

    def _validate_gains_against_rates(self) -> None:
        # A loop sampled every T with gain k has the discrete pole 1 − kT: at kT >= 1 it
        # alternates in sign, at 2 it is unstable, before any lag of the rotor.
        control = self.scenario.helicopter_control
        for rate_name, gains in self._GAINS_BY_RATE.items():
            period = 1.0 / getattr(self.controller_rates, rate_name)
            for name, order in gains:
                gain = getattr(control, name)
                if gain ** (1.0 / order) * period >= 1.0:
                    limit, unit = period**-order, "1/s" if order == 1 else f"1/s^{order}"
                    fail(
                        f"scenario.helicopter_control.{name}",
                        f"must be below {limit:g} {unit}: the loop "
                        f"sampled at controller_rates.{rate_name} = {1.0 / period:g} Hz needs k·T < 1, got {gain!r}",
                    )

    def _validate_time_step(self) -> None:
        step = self.plant_time_step_s
        check_positive("plant_time_step_s", step, allow_zero=True)
        if step == 0.0:
            return
        steps_per_sample = 1.0 / (self.sensors.joints.rate_hz * step)
        if abs(steps_per_sample - round(steps_per_sample)) > 1e-9 or round(steps_per_sample) < 1:
            fail(
                "plant_time_step_s",
                f"the joint sensors' period 1/{self.sensors.joints.rate_hz:g} Hz must be a "
                f"whole number of plant steps, got a step of {step:g} s",
            )
        if self.scenario.rotor.model == "flapping":
            fail("plant_time_step_s", "the flapping rotor needs the continuous plant: set it to 0")
        scene = self.scenario.scene
        # The jam and the grasp are springs on the 1.06 kg pole: the discrete plant integrates
        # them without overshoot while k Δt²/m and c Δt/m stay below 1.
        for name, power in (
            ("jam_stiffness_N_m", 2),
            ("grasp_stiffness_N_m", 2),
            ("jam_damping_N_s_m", 1),
            ("grasp_damping_N_s_m", 1),
        ):
            value = getattr(scene, name)
            if value * step**power / POLE_MASS_KG >= 1.0:
                fail(
                    f"scenario.scene.{name}",
                    f"must be below {POLE_MASS_KG / step**power:g} for the {step:g} s "
                    f"plant step (the {POLE_MASS_KG:g} kg pole on it: k Δt²/m, c Δt/m < 1), got {value!r}",
                )
        slip = self.scenario.scene.slip_rate_1_s * step
        if slip >= 1.0:
            fail(
                "plant_time_step_s",
                f"the pole's slip (scene.slip_rate_1_s · step = {slip:.3g}) must stay below 1 "
                "for the discrete jam to settle without overshoot; shorten the step",
            )


def _mission_sensors() -> SensorsConfig:
    sensors = SensorsConfig()
    # A wide-angle tracking camera: the target must stay in view from the approach
    # waypoint down to the close hover, where it is almost below the nose (deg).
    sensors.vision.fov_half_angle_deg = 45.0
    return sensors


def _mission_defaults() -> Scenario:
    scenario = Scenario()
    scenario.scene.enabled = True
    # The arm reaches forward-down, under the nose camera (the hover default hangs aft).
    scenario.arm.q0_rad = [0.0, -0.6, 0.0, 1.2, 0.0, -0.9, 0.0]
    # The paper's kinematic coupling (CoG kept in a plane by the null space, sec. III and
    # V, Fig. 7) and its dynamical coupling (C, sec. IV: the measured wrench fed to the
    # rotor, the force to the lift): without C the helicopter sinks ~0.2 m under the pull
    # and the tcp meets the protection wall before the pole is out.
    scenario.coupling = "full"
    # The arm reaches relative to the helicopter, with vision (paper sec. III).
    scenario.impedance.target_frame = "base"
    # A slow position integral (time constant k_p / k_i = 5 s), as a flying helicopter has:
    # with the PD law alone a model mass error δ sags the hover by δ g / k_p (0.15 m, the
    # arrival tolerance, at 1.5 %), and a campaign's ±5 % model error failed the arrival.
    scenario.helicopter_control.k_i_1_s3 = 0.2
    return scenario
