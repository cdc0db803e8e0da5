"""The reference workload: the same plant as the mission, driven only by Drake's C++
systems; the floor that Drake itself sets on this machine, to which the bench gives
every real-time factor as a ratio (absolute rates move 4× between machines)."""

from __future__ import annotations

import time

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from aerial_manip.core.config import AIRFRAMES, Scenario
from aerial_manip.core.timing import stats as _stats
from aerial_manip.loops.mission.diagram import flown_scenario
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.physics.plant import add_aerial_manipulator

# The mission's sample period (its 1 kHz joint sensors and discrete plant), s.
REFERENCE_STEP_S = 0.001
# The plant types the reference runs on: the mission's (discrete, TAMSI) and the
# continuous plant under fixed-step RK2 (what the mission ran before), both at 1 ms.
REFERENCE_PLANTS = ("discrete_1ms", "continuous_rk2_1ms")


class _OneCrossing(LeafSystem):
    """A Python system doing the least a 1 kHz part does: every ``period_s`` Drake calls
    its discrete update, which reads one input (the arm state, 14) and writes its state."""

    def __init__(self, period_s: float):
        LeafSystem.__init__(self)
        self._input = self.DeclareVectorInputPort("arm_state", 14)
        self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)

    def _update(self, context, state):
        state.get_mutable_vector().SetAtIndex(0, self._input.Eval(context)[0])


def reference_diagram(scenario: Scenario, time_step: float, *, python_crossings: int = 0):
    """The reference workload's diagram: the plant of ``scenario`` (``time_step`` 0:
    continuous), a constant generalized force equal to minus gravity's at the initial
    pose (the rotor's hover wrench on the fuselage, the arm's gravity compensation, the
    pole held), and a C++ ``PidController`` (the arm hold's PD gains, no integral) holding
    the arm at its initial pose through the actuation input; ``python_crossings``
    ``_OneCrossing`` systems beside it (``python_crossing_us``). Returns (diagram, am)."""
    builder = DiagramBuilder()
    am = add_aerial_manipulator(builder, scenario, time_step=time_step)
    plant = am.plant
    context = plant.CreateDefaultContext()
    hold = builder.AddNamedSystem(
        "reference.hover_wrench", ConstantVectorSource(-plant.CalcGravityGeneralizedForces(context))
    )
    builder.Connect(hold.get_output_port(), plant.get_applied_generalized_force_input_port())
    gains = scenario.arm_hold
    kp = np.asarray(gains.stiffness_N_m_rad, float)
    pd = builder.AddNamedSystem(
        "reference.arm_pd", PidController(kp, np.zeros(7), np.asarray(gains.damping_N_m_s_rad, float))
    )
    desired = builder.AddNamedSystem(
        "reference.arm_target", ConstantVectorSource(plant.GetPositionsAndVelocities(context, am.arm))
    )
    builder.Connect(plant.get_state_output_port(am.arm), pd.get_input_port_estimated_state())
    builder.Connect(desired.get_output_port(), pd.get_input_port_desired_state())
    builder.Connect(pd.get_output_port_control(), plant.get_actuation_input_port(am.arm))
    for i in range(python_crossings):
        crossing = builder.AddNamedSystem(f"reference.python_crossing_{i}", _OneCrossing(time_step))
        builder.Connect(plant.get_state_output_port(am.arm), crossing.get_input_port())
    return builder.Build(), am


def _reference_run(diagram, plant_type: str, horizon_s: float) -> float:
    """Wall time (s) of ``horizon_s`` of the reference workload's ``diagram`` (of
    ``plant_type``), from a fresh context."""
    discrete = plant_type == "discrete_1ms"
    simulator = Simulator(diagram)
    if not discrete:
        ResetIntegratorFromFlags(simulator, "runge_kutta2", REFERENCE_STEP_S)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(horizon_s)
    return time.perf_counter() - start


def reference_rtf(horizon_s: float, repeat: int) -> dict:
    """Real-time factor stats of the reference workload per airframe and plant type
    (``REFERENCE_PLANTS``), over ``horizon_s``, on the mission's physical scenario (its
    scene with the pole)."""
    result = {}
    for airframe in AIRFRAMES:
        mission = MissionScenario()
        mission.scenario.airframe.name = airframe
        scenario = flown_scenario(mission.validate())
        result[airframe] = {}
        for plant_type in REFERENCE_PLANTS:
            diagram, _ = reference_diagram(scenario, REFERENCE_STEP_S if plant_type == "discrete_1ms" else 0.0)
            result[airframe][plant_type] = _stats(
                [horizon_s / _reference_run(diagram, plant_type, horizon_s) for _ in range(repeat)]
            )
    return result


def python_crossing_us(horizon_s: float, repeat: int, count: int = 10) -> dict:
    """The cost of one Python callback that reads one input, µs per plant step: the
    discrete reference workload (main–tail) with ``count`` ``_OneCrossing`` systems at
    1 kHz against the same without them (minimum wall times of ``repeat`` runs each),
    per system. What a Python part costs at 1 kHz before it computes anything."""
    mission = MissionScenario()
    scenario = flown_scenario(mission.validate())
    walls = {}
    for crossings in (0, count):
        diagram, _ = reference_diagram(scenario, REFERENCE_STEP_S, python_crossings=crossings)
        walls[crossings] = min(_reference_run(diagram, "discrete_1ms", horizon_s) for _ in range(repeat))
    steps = horizon_s / REFERENCE_STEP_S
    reference_step_us = 1e6 * walls[0] / steps
    return dict(
        count=count,
        crossing_us=1e6 * (walls[count] - walls[0]) / (steps * count),
        reference_step_us=reference_step_us,
    )


def over_reference(rtf: dict, reference: dict) -> float:
    """The ratio of the medians of an RTF figure and its reference figure."""
    return rtf["median"] / reference["median"]
