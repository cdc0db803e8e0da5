"""Trim and linearisation of the hover closed loop: the exact equilibrium, then A.

``trim_and_linearize`` is the one sequence (trim → equilibrium check → ``Linearize`` →
eigenvalues) that every hover analysis uses: the hover study, the eigen study, the
sweeps, the robustness study and the benchmark.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff
from pydrake.systems.framework import Context, InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import Linearize, LinearSystem

from aerial_manip.core.modes import Mode, continuous_state_names, modes, without_frozen_states
from aerial_manip.loops.hover.diagram import HoverDiagram, hover_context

# Max |ẋ| below which a trim counts as an equilibrium (Linearize's own check is 1e-6).
TRIM_TOLERANCE = 1e-8


@dataclass
class Trim:
    """A trimmed hover: the root ``context`` at the equilibrium, the largest remaining
    ``|ẋ|`` there (``residual``), Newton's iterations and the rotor limits that bind."""

    context: Context
    residual: float  # max |ẋ| at the trimmed state
    iterations: int
    # The rotor commands at their physical limits at the trim ("lift", "hub_torque"; rotor.py
    # RotorLimits): a trim with a binding limit holds only on the limit's edge.
    limits_binding: list[str] = field(default_factory=list)

    @property
    def converged(self) -> bool:
        """Whether the trim is an equilibrium (max |ẋ| ≤ TRIM_TOLERANCE)."""
        return bool(self.residual <= TRIM_TOLERANCE)


def trim_hover(hover: HoverDiagram, context=None, *, tolerance: float = 1e-10, max_iterations: int = 60) -> Trim:
    """Newton's method (with backtracking) on ẋ(x) = 0 over the whole continuous state,
    Jacobian by AutoDiff, until max |ẋ| ≤ ``tolerance``.

    Returns the context at the equilibrium (targets and parameters as in ``context``,
    default ``hover_context(hover)``) and which rotor limits bind there.
    """
    diagram = hover.diagram
    context = (context if context is not None else hover_context(hover)).Clone()
    residual = np.inf
    for iteration in range(max_iterations + 1):
        xdot = diagram.EvalTimeDerivatives(context).CopyToVector()
        residual = float(np.max(np.abs(xdot)))
        if residual <= tolerance or iteration == max_iterations:
            break
        context.SetContinuousState(_newton_step(hover, context, xdot, residual))
    rotor = hover.systems["rotor"]
    binding = rotor.limits_binding(rotor.GetMyContextFromRoot(context))
    return Trim(context=context, residual=residual, iterations=iteration, limits_binding=binding)


def _newton_step(hover: HoverDiagram, context, xdot, residual) -> np.ndarray:
    """The next state: the better of the Newton step and the step without the nearly
    singular directions, each backtracked until the residual falls. A nearly neutral mode
    (the 8-DoF scheme's yaw self-motion, |λ| ~ 1e-6 against 1e6) makes the full step
    huge along it, and backtracking it then crawls."""
    A = state_jacobian(hover, context)
    x = context.get_continuous_state_vector().CopyToVector()
    best, best_x = residual, x
    for rcond in (None, 1e-10):
        step = np.linalg.lstsq(A, -xdot, rcond=rcond)[0]
        # Backtracking: far from the equilibrium a full Newton step can overshoot.
        for _ in range(12):
            context.SetContinuousState(x + step)
            trial = np.abs(hover.diagram.EvalTimeDerivatives(context).CopyToVector()).max()
            if np.isfinite(trial) and trial < residual:
                if trial < best:
                    best, best_x = trial, x + step
                break
            step = 0.5 * step
    return best_x


def state_jacobian(hover: HoverDiagram, context) -> np.ndarray:
    """∂ẋ/∂x of the hover diagram at ``context`` (its inputs as fixed there), by AutoDiff.

    The AutoDiff copy of the diagram is made once per HoverDiagram (converting costs
    ~80 ms, mostly the controllers' own plants); one Jacobian then costs a few ms.
    """
    if hover.autodiff is None:
        hover.autodiff = hover.diagram.ToAutoDiffXd()
    autodiff = hover.autodiff
    ad_context = autodiff.CreateDefaultContext()
    ad_context.SetTimeStateAndParametersFrom(context)
    for i in range(hover.diagram.num_input_ports()):
        autodiff.get_input_port(i).FixValue(ad_context, hover.diagram.get_input_port(i).Eval(context))
    ad_context.SetContinuousState(InitializeAutoDiff(context.get_continuous_state_vector().CopyToVector()))
    return ExtractGradient(autodiff.EvalTimeDerivatives(ad_context).CopyToVector())


def linearize_hover(hover: HoverDiagram, trim: Trim, *, equilibrium_tolerance: float = 1e-6):
    """Drake's ``Linearize`` at the trim (no inputs, no outputs): (LinearSystem, state names)."""
    linear = Linearize(
        hover.diagram,
        trim.context,
        input_port_index=InputPortSelection.kNoInput,
        output_port_index=OutputPortSelection.kNoOutput,
        equilibrium_check_tolerance=equilibrium_tolerance,
    )
    return linear, continuous_state_names(hover.diagram, trim.context)


@dataclass
class HoverLinearization:
    """The trimmed hover and, when the trim is an equilibrium, its linearisation."""

    trim: Trim
    # Drake LinearSystem (A only: no inputs or outputs), or None when the trim failed.
    linear: LinearSystem | None
    state_names: list[str]

    @property
    def converged(self) -> bool:
        return self.trim.converged

    @cached_property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A (1/s); empty when the trim did not converge."""
        return np.linalg.eigvals(self.linear.A()) if self.linear is not None else np.zeros(0, complex)

    @property
    def max_real_part(self) -> float:
        """Largest real part of the eigenvalues, 1/s (NaN without an equilibrium)."""
        return float(self.eigenvalues.real.max()) if self.eigenvalues.size else float("nan")

    @cached_property
    def modes(self) -> list[Mode]:
        """The modes, slowest first (``modes.modes``); empty without an equilibrium."""
        return modes(self.linear.A(), self.state_names) if self.linear is not None else []

    @cached_property
    def _moving(self) -> tuple[list[Mode], list[str], list[str]]:
        if self.linear is None:
            return [], [], []
        A, names, frozen = without_frozen_states(self.linear.A(), self.state_names)
        return modes(A, names), names, frozen

    @property
    def frozen_states(self) -> list[str]:
        """The states whose row of A is zero (a stuck contact's stick point and loosening):
        they do not move near the trim (``modes.without_frozen_states``)."""
        return self._moving[2]

    @property
    def moving_modes(self) -> list[Mode]:
        """The modes of A without the frozen states (each of those adds only an exact
        eigenvalue 0), slowest first; their vectors are over ``moving_state_names``."""
        return self._moving[0]

    @property
    def moving_state_names(self) -> list[str]:
        return self._moving[1]


def trim_and_linearize(hover: HoverDiagram, context=None, *, tolerance: float = 1e-10) -> HoverLinearization:
    """Trims ``hover`` from ``context`` (default ``hover_context``) to max |ẋ| ≤
    ``tolerance``; if the result is an equilibrium (≤ TRIM_TOLERANCE), linearises it."""
    trim = trim_hover(hover, context, tolerance=tolerance)
    if not trim.converged:
        return HoverLinearization(trim=trim, linear=None, state_names=[])
    linear, names = linearize_hover(hover, trim)
    return HoverLinearization(trim=trim, linear=linear, state_names=names)
