"""The navigation filter watching a disturbed hover: the IMU and GPS on the true hover
loop's fuselage, the filter on them, and the truth beside its estimate and covariance.

The hover loop flies on the true state (the continuous analysis loop of
``loops.hover.diagram``); the sensors and the filter only watch it, so runs that differ
in the sensors' seed fly the same trajectory and differ in the noise alone: the
Monte-Carlo ensemble of a consistency test (``studies.navigation``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from aerial_manip.core.config import Scenario, load_scenario
from aerial_manip.loops.hover.diagram import make_hover_diagram
from aerial_manip.loops.hover.simulate import DEFAULT_INTEGRATOR
from aerial_manip.loops.hover.trim import trim_hover
from aerial_manip.sensors.estimation import N_ERROR, NavigationFilter, NavigationFilterConfig
from aerial_manip.sensors.realistic import GpsConfig, GpsSensor, ImuConfig, ImuSensor


@dataclass
class NavigationHoverSetup:
    """What a navigation hover flies and measures with (plain data: a process pool's item)."""

    # The hover's scenario; None: the defaults with the lateral gust on (the motion that
    # makes the attitude and the accelerometer biases observable).
    scenario: Scenario | None = None
    imu: ImuConfig = field(default_factory=ImuConfig)
    gps: GpsConfig = field(default_factory=GpsConfig)
    estimator: NavigationFilterConfig = field(default_factory=NavigationFilterConfig)
    # Simulated time, s, and the logs' period, s.
    duration_s: float = 30.0
    log_period_s: float = 0.1


@dataclass
class NavigationHoverRun:
    """The truth and the filter's estimate at the log times (rows)."""

    time: np.ndarray  # (N,) s
    truth: np.ndarray  # (N, 12) the true fuselage state [rpy, p, w_W, v]
    estimate: np.ndarray  # (N, 12) the filter's
    covariance: np.ndarray  # (N, N_ERROR, N_ERROR) its P (of its newest IMU sample)
    seed: int


def default_navigation_scenario() -> Scenario:
    """The default scenario with the lateral gust on."""
    return load_scenario(data="disturbance: {enabled: true}")


def fly_navigation_hover(setup: NavigationHoverSetup, seed: int) -> NavigationHoverRun:
    """The hover of ``setup`` watched by the IMU, the GPS (noise ``seed``) and the filter."""
    scenario = copy.deepcopy(setup.scenario) if setup.scenario is not None else default_navigation_scenario()
    hover = make_hover_diagram(scenario)
    trim = trim_hover(hover)
    rotor_speed = scenario.rotor.blades(scenario.airframe.name).speed_rad_s
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("hover", hover.diagram)
    imu = builder.AddNamedSystem(
        "imu", ImuSensor(setup.imu, seed=seed, gravity_m_s2=scenario.gravity_m_s2, rotor_speed_rad_s=rotor_speed)
    )
    gps = builder.AddNamedSystem("gps", GpsSensor(setup.gps, seed=seed))
    navigation = builder.AddNamedSystem(
        "navigation",
        NavigationFilter(
            setup.estimator,
            imu=setup.imu,
            gps=setup.gps,
            gravity_m_s2=scenario.gravity_m_s2,
            rotor_speed_rad_s=rotor_speed,
        ),
    )
    fuselage = plant.GetOutputPort("fuselage_state")
    for sensor in (imu, gps):
        builder.Connect(fuselage, sensor.GetInputPort("fuselage_state"))
    builder.Connect(plant.GetOutputPort("fuselage_acceleration"), imu.GetInputPort("fuselage_acceleration"))
    for name in ("attitude", "body_rates", "specific_force", "sample_time"):
        builder.Connect(imu.GetOutputPort(name), navigation.GetInputPort(f"imu_{name}"))
    for name in ("position", "velocity", "sample_time"):
        builder.Connect(gps.GetOutputPort(name), navigation.GetInputPort(f"gps_{name}"))
    loggers = {
        name: LogVectorOutput(port, builder, setup.log_period_s)
        for name, port in (
            ("truth", fuselage),
            ("estimate", navigation.GetOutputPort("fuselage_state")),
            ("covariance", navigation.GetOutputPort("covariance")),
        )
    }
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    hover_context = plant.GetMyMutableContextFromRoot(context)
    hover_context.SetContinuousState(trim.context.get_continuous_state_vector().CopyToVector())
    for i in range(hover.diagram.num_input_ports()):
        port = hover.diagram.get_input_port(i)
        port.FixValue(hover_context, port.Eval(trim.context))
    simulator = Simulator(diagram, context)
    ApplySimulatorConfig(DEFAULT_INTEGRATOR, simulator)
    simulator.AdvanceTo(setup.duration_s)
    logs = {name: log.FindLog(context) for name, log in loggers.items()}
    return NavigationHoverRun(
        time=logs["truth"].sample_times().copy(),
        truth=logs["truth"].data().T.copy(),
        estimate=logs["estimate"].data().T.copy(),
        covariance=logs["covariance"].data().T.reshape(-1, N_ERROR, N_ERROR).copy(),
        seed=int(seed),
    )
