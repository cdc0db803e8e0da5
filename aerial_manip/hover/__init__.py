"""The continuous hover closed loop (the analysis loop): ``diagram`` builds it, ``trim``
finds its exact equilibrium and linearises it, ``simulate`` runs it, ``study`` measures
it (cross-coupling, step response, the disturbed hover of the coupling modes)."""

from ..closed_loop import add_helicopter
from ..modes import Mode, continuous_state_names, modes
from ..safety import Divergence
from .diagram import HoverDiagram, discrete_context, hover_context, make_hover_diagram
from .simulate import HoverRun, simulate_hover
from .study import (cog_distances, cross_coupling_ratio, hover_study, interaction_power, pitch_per_roll_rate,
                    roll_step_response, step_metrics)
from .trim import (TRIM_TOLERANCE, HoverLinearization, Trim, linearize_hover, state_jacobian, trim_and_linearize,
                   trim_hover)

__all__ = ["TRIM_TOLERANCE", "Divergence", "HoverDiagram", "HoverLinearization", "HoverRun", "Mode", "Trim",
           "add_helicopter", "cog_distances", "continuous_state_names", "cross_coupling_ratio", "discrete_context",
           "hover_context", "hover_study", "interaction_power", "linearize_hover", "make_hover_diagram", "modes",
           "pitch_per_roll_rate",
           "roll_step_response", "simulate_hover", "state_jacobian", "step_metrics", "trim_and_linearize",
           "trim_hover"]
