"""Eigen-modes of a linearised closed loop: frequency, damping and the states that move.

Shared by the hover analyses (``hover``, ``analysis.eigen``) and the planar Section II
study (``analysis.energy``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import Diagram


@dataclass
class Mode:
    """One eigen-mode of a linearised loop: the eigenvalue (1/s), its natural frequency and
    damping ratio, and the states that dominate its eigenvector."""

    eigenvalue: complex
    frequency_hz: float  # undamped natural frequency |λ|/2π
    damping_ratio: float  # −Re λ / |λ|
    dominant_states: list  # names of the largest entries of the eigenvector
    # |eigenvector| over the plant's configuration states (the names in ``configuration``).
    participation: dict = field(default_factory=dict, repr=False)
    # The eigenvector (complex, unit 2-norm, in the order of the state names).
    vector: np.ndarray | None = field(default=None, repr=False, compare=False)

    def as_dict(self) -> dict:
        """The mode for a summary (JSON): eigenvalue [Re, Im], frequency, damping, states."""
        return dict(
            eigenvalue=[self.eigenvalue.real, self.eigenvalue.imag],
            frequency_hz=self.frequency_hz,
            damping_ratio=self.damping_ratio,
            dominant_states=self.dominant_states,
        )


def leaf_systems(diagram: Diagram):
    """Every leaf system of ``diagram``, depth first, in the diagram's order."""
    for system in diagram.GetSystems():
        if isinstance(system, Diagram):
            yield from leaf_systems(system)
        else:
            yield system


def continuous_state_names(diagram: Diagram, context) -> list[str]:
    """Names of the diagram's continuous states in the order of its state vector:
    ``system:name``, with a MultibodyPlant's own names, those of a system that has a
    ``continuous_state_names()`` method, else ``x0, x1, ...``."""
    names: list[str] = []
    for system in leaf_systems(diagram):
        n = system.GetMyContextFromRoot(context).num_continuous_states()
        if n == 0:
            continue
        if hasattr(system, "GetStateNames"):
            own = list(system.GetStateNames(False))
        elif hasattr(system, "continuous_state_names"):
            own = list(system.continuous_state_names())
        else:
            own = [f"x{i}" for i in range(n)]
        names += [f"{system.get_name()}:{s}" for s in own]
    return names


def is_velocity_name(name: str) -> bool:
    """Drake names generalized velocities ``..._w*``, ``..._v*`` (floating) and ``..._wz``/``_v``."""
    tail = name.rsplit("_", 1)[-1]
    return tail in ("wx", "wy", "wz", "vx", "vy", "vz", "w", "v")


def without_frozen_states(A: np.ndarray, names: list[str]) -> tuple[np.ndarray, list[str], list[str]]:
    """(A reduced, its state names, the removed names): A without the states whose row
    is identically zero, states that do not move near the point (a stuck friction
    contact's stick point). Each contributes an exact eigenvalue 0 that says nothing
    about stability: ordered last, A = [[A₁₁, A₁₂], [0, 0]], so
    det(sI − A) = s^k det(sI − A₁₁), and every other eigenvector is zero on them."""
    frozen = np.all(A == 0.0, axis=1)
    keep = ~frozen
    return (A[np.ix_(keep, keep)], [n for n, k in zip(names, keep) if k], [n for n, f in zip(names, frozen) if f])


def modes(A: np.ndarray, names: list[str], *, top: int = 3) -> list[Mode]:
    """Eigen-decomposition of A, slowest first, with frequency, damping and dominant states.

    Dominance is read on the plant's configuration states only (angles in rad,
    positions in m, names ``plant:..._q*``/``..._x``): rotor and controller states carry
    newtons and would swamp the comparison, and a mode's velocities are λ times its
    positions anyway."""
    eigenvalues, vectors = np.linalg.eig(A)
    order = np.argsort(-eigenvalues.real, kind="stable")
    configuration = [i for i, name in enumerate(names) if name.startswith("plant:") and not is_velocity_name(name)]
    result = []
    for i in order:
        lam = eigenvalues[i]
        magnitude = abs(lam)
        vector = np.abs(vectors[configuration, i])
        dominant = [names[configuration[j]] for j in np.argsort(-vector, kind="stable")[:top]]
        result.append(
            Mode(
                eigenvalue=complex(lam),
                frequency_hz=float(magnitude / (2 * np.pi)),
                damping_ratio=float(-lam.real / magnitude) if magnitude > 0 else 1.0,
                dominant_states=dominant,
                participation={names[j]: float(v) for j, v in zip(configuration, vector)},
                vector=vectors[:, i],
            )
        )
    return result
