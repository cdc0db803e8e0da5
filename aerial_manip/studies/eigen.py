"""Hover eigen-studies per airframe × coupling mode, and the phase-cycle mode.

A *phase cycle* (paper sec. I, V) is a slow oscillation of roll/pitch together with
translation. Here it is the slowest oscillatory mode whose dominant configuration
states include a fuselage angle (roll or pitch) and a horizontal position.
"""

import copy

import numpy as np

from aerial_manip.core.config import COUPLINGS, YAW_AXIS_COUPLINGS, YAW_JOINT_AIRFRAMES, Scenario
from aerial_manip.core.parallel import map_ordered
from aerial_manip.loops.hover.diagram import make_hover_diagram
from aerial_manip.loops.hover.trim import trim_and_linearize

ANGLE_STATES = ("plant:fuselage_floating_qx", "plant:fuselage_floating_qy")
TRANSLATION_STATES = ("plant:fuselage_floating_x", "plant:fuselage_floating_y")


def fuselage_share(mode) -> float:
    """Fraction of a mode's configuration-state norm carried by the fuselage's states."""
    total = np.linalg.norm(list(mode.participation.values()))
    fuselage = np.linalg.norm([v for k, v in mode.participation.items() if "fuselage_floating" in k])
    return float(fuselage / total) if total > 0 else 0.0


def fuselage_ranking(mode) -> list[str]:
    """The fuselage's configuration states of a mode, largest participation first."""
    return [
        k for _, k in sorted(((v, k) for k, v in mode.participation.items() if "fuselage_floating" in k), reverse=True)
    ]


def phase_cycle_mode(hover_modes, *, min_fuselage_share: float = 0.2):
    """The slowest oscillatory mode of the fuselage in which roll or pitch moves together
    with a horizontal translation: the largest fuselage state is one of them and the
    three largest include one of each. (The height loop's mode, s² + k_v s + k_p, can
    carry a trace of pitch and x among its three largest; its largest is the height.)"""
    for mode in hover_modes:  # slowest (largest real part) first
        if abs(mode.eigenvalue.imag) < 1e-6 or fuselage_share(mode) < min_fuselage_share:
            continue
        fuselage = fuselage_ranking(mode)
        top = set(fuselage[:3])
        if (
            fuselage
            and fuselage[0] in ANGLE_STATES + TRANSLATION_STATES
            and top & set(ANGLE_STATES)
            and top & set(TRANSLATION_STATES)
        ):
            return mode
    return None


def attitude_modes(hover_modes, *, min_fuselage_share: float = 0.2) -> list:
    """The modes of the attitude loop: the fuselage carries at least
    ``min_fuselage_share`` of the mode (as in ``phase_cycle_mode``) and its largest
    fuselage state is roll or pitch (not a translation, not yaw)."""
    return [
        mode
        for mode in hover_modes
        if fuselage_share(mode) >= min_fuselage_share
        and (ranking := fuselage_ranking(mode))
        and ranking[0] in ANGLE_STATES
    ]


def least_damped_attitude_mode(hover_modes, *, min_fuselage_share: float = 0.2):
    """The attitude mode (``attitude_modes``) of smallest damping ratio (a real mode
    counts as ζ = 1, an unstable one as ζ < 0); None if there is none."""
    candidates = attitude_modes(hover_modes, min_fuselage_share=min_fuselage_share)
    return min(candidates, key=lambda mode: mode.damping_ratio) if candidates else None


def eigen_case(args) -> dict:
    """(scenario, airframe, coupling, decoupling) -> max real part, slowest modes, phase cycle."""
    scenario, airframe, coupling, decoupling = args
    scenario = copy.deepcopy(scenario)
    scenario.airframe.name = airframe
    scenario.coupling = coupling
    scenario.helicopter_control.decoupling = decoupling
    scenario.validate()
    result = trim_and_linearize(make_hover_diagram(scenario))
    cycle = phase_cycle_mode(result.modes) if result.converged else None
    return dict(
        airframe=airframe,
        coupling=coupling,
        decoupling=decoupling,
        rotor_model=scenario.rotor.model,
        decoupling_rotor_model=scenario.helicopter_control.decoupling_rotor_model,
        trim_converged=result.converged,
        equilibrium_residual=result.trim.residual,
        num_states=int(result.trim.context.num_continuous_states()),
        max_real_part=result.max_real_part if result.converged else None,
        modes=[m.as_dict() for m in result.modes[:12]],
        phase_cycle=cycle.as_dict() if cycle is not None else None,
    )


def eigen_study(
    scenario: Scenario | None = None,
    *,
    airframes=("main_tail", "flettner"),
    couplings=COUPLINGS,
    decouplings=("D",),
    executor=None,
) -> dict:
    """Every airframe × coupling mode (× decoupling block), each trimmed and linearised;
    the yaw-axis modes only on the airframes whose yaw is an arm joint (config.YAW_JOINT_AIRFRAMES)."""
    scenario = scenario if scenario is not None else Scenario()
    jobs = [
        (scenario, a, c, d)
        for a in airframes
        for c in couplings
        for d in decouplings
        if c not in YAW_AXIS_COUPLINGS or a in YAW_JOINT_AIRFRAMES
    ]
    return dict(cases=map_ordered(eigen_case, jobs, executor=executor))


def to_control_ss(linear_system):
    """A Drake LinearSystem as a python-control ``StateSpace`` (Bode plots, margins)."""
    import control

    return control.ss(linear_system.A(), linear_system.B(), linear_system.C(), linear_system.D())
