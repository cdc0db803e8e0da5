"""Simulating the hover closed loop, with a monitor that stops a diverging run."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import EventStatus

from aerial_manip.core.frames import body_rates_series
from aerial_manip.core.safety import Divergence, Envelope, divergence_error, envelope_violation
from aerial_manip.loops.hover.diagram import HoverDiagram

# The default integrator of hover runs: fixed-step RK2 at 5 ms. Against an RK5 1e-10
# reference after a 0.5 m step it keeps the fuselage within ~3e-6 m and the arm within
# ~7e-5 rad (every airframe and coupling mode, with the gust), 3-10x faster than
# error-controlled RK3 at 1e-6 (the bench's hover integrator study measures both).
DEFAULT_INTEGRATOR = SimulatorConfig(integration_scheme="runge_kutta2", max_step_size=0.005, use_error_control=False)

# The exported outputs a hover run logs (those the diagram has).
LOGGED_PORTS = ("fuselage_state", "arm_state", "ft_wrench", "arm_torque", "ee_position_error", "cog_distance")


@dataclass
class HoverRun:
    """A simulated hover: logged signals (rows of time) and how the run ended."""

    time: np.ndarray
    fuselage_state: np.ndarray  # (N, 12)
    arm_state: np.ndarray  # (N, 14)
    ft_wrench: np.ndarray  # (N, 6)
    arm_torque: np.ndarray  # (N, 7)
    divergence: Divergence | None
    wall_time_s: float
    ee_position_error: np.ndarray | None = None  # (N, 3), m, target − actual in W
    cog_distance: np.ndarray | None = None  # (N, 1), m, to the plane P or the yaw axis

    @property
    def body_rates(self) -> np.ndarray:
        """Fuselage angular velocity in H, (N, 3) rad/s."""
        return body_rates_series(self.fuselage_state)


def simulate_hover(
    hover: HoverDiagram,
    context,
    duration_s: float,
    *,
    position_target=None,
    log_period_s: float = 0.01,
    accuracy: float | None = None,
    envelope: Envelope | None = Envelope(),
    config: SimulatorConfig | None = None,
) -> HoverRun:
    """Simulates the hover closed loop from ``context`` (not modified) for ``duration_s``.

    ``position_target`` (3, m) replaces the fixed target for the run (a step). A run
    that leaves ``envelope`` (None: no check) stops early; what was logged is kept and
    ``divergence`` says when and why. The hover diagram is simulated as it is (it gets
    no parent diagram, so its contexts keep working with ``GetMyContextFromRoot``); the
    outputs are recorded after every integrator step (with fixed steps that divide
    ``log_period_s``: after the steps on its grid) and resampled onto a ``log_period_s``
    grid. The integrator: ``config`` (scheme, step, accuracy, error control) if given,
    else error-controlled RK3 at ``accuracy`` if given (short transients logged finer than
    5 ms), else ``DEFAULT_INTEGRATOR``.
    """
    diagram = hover.diagram
    run_context = context.Clone()
    if position_target is not None:
        diagram.GetInputPort("position_target").FixValue(run_context, np.asarray(position_target, float))
    ports = {name: diagram.GetOutputPort(name) for name in LOGGED_PORTS if diagram.HasOutputPort(name)}
    fuselage_port = diagram.GetOutputPort("fuselage_state")
    times: list[float] = []
    samples: dict[str, list] = {name: [] for name in ports}
    report = {}

    simulator = Simulator(diagram, run_context)
    if config is None and accuracy is not None:
        simulator.get_mutable_integrator().set_target_accuracy(accuracy)
    else:
        ApplySimulatorConfig(config if config is not None else DEFAULT_INTEGRATOR, simulator)
    t_start = run_context.get_time()
    # Fixed steps that divide the log period put a step on every grid point: only those are
    # recorded (evaluating the outputs, the F/T sensor's reaction forces among them, is
    # ~1/3 of a hover's cost), and the resampling below reads them as they are. A step
    # past a grid point that no step hit (an event's short step) is recorded too.
    integrator = simulator.get_integrator()
    ratio = log_period_s / integrator.get_maximum_step_size()
    grid_only = integrator.get_fixed_step_mode() and abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1
    last = [-np.inf]

    def due(t: float) -> bool:
        # On the grid, or past a grid point that no step hit.
        periods = (t - t_start) / log_period_s
        return abs(periods - round(periods)) < 1e-6 or t > last[0] + log_period_s * (1.0 + 1e-6)

    def record(ctx):
        t = ctx.get_time()
        what = envelope_violation(fuselage_port.Eval(ctx), envelope) if envelope is not None else None
        if not grid_only or what is not None or due(t):
            last[0] = t
            times.append(t)
            for name, port in ports.items():
                samples[name].append(port.Eval(ctx).copy())
        if what is not None:
            report["divergence"] = Divergence(t, what)
            return EventStatus.ReachedTermination(None, what)
        return EventStatus.DidNothing()

    simulator.set_monitor(record)
    simulator.Initialize()
    start = time.perf_counter()
    try:
        simulator.AdvanceTo(t_start + duration_s)
    except RuntimeError as error:
        if divergence_error(error) is None:
            raise  # not a run blowing up: a modelling error
        if "divergence" not in report:
            report["divergence"] = Divergence(run_context.get_time(), f"integrator failed: {error}")
    wall = time.perf_counter() - start
    # The monitor also fires at Initialize: keep one sample per time.
    stamps, unique = np.unique(np.asarray(times), return_index=True)
    grid = t_start + np.arange(0.0, stamps[-1] - t_start + 1e-12, log_period_s)

    def resample(name):
        data = np.asarray(samples[name])[unique]
        return np.array([np.interp(grid, stamps, column) for column in data.T]).T

    optional = {name: resample(name) for name in ("ee_position_error", "cog_distance") if name in ports}
    return HoverRun(
        time=grid - t_start,
        fuselage_state=resample("fuselage_state"),
        arm_state=resample("arm_state"),
        ft_wrench=resample("ft_wrench"),
        arm_torque=resample("arm_torque"),
        divergence=report.get("divergence"),
        wall_time_s=wall,
        ee_position_error=optional.get("ee_position_error"),
        cog_distance=optional.get("cog_distance"),
    )
