"""Wrenches that systems apply to the plant's bodies, through the plant's
``applied_spatial_force`` input (a list of ``ExternallyAppliedSpatialForce``)."""

import numpy as np
from pydrake.multibody.math import SpatialForce_
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.multibody.tree import BodyIndex


class AppliedWrench:
    """The wrenches a system applies to bodies, written into its abstract output of
    ``List[ExternallyAppliedSpatialForce_[T]]``: one force object per (body, point), built
    once (building one from Python costs ~10 µs, a step's worth of several systems; the
    output copies it by value, so reusing it is safe).

    ``points``: ((body index, p_BoBq_B (m, in B)), ...), in the order of ``write``'s wrenches."""

    def __init__(self, T, points):
        self._SpatialForce, self._float = SpatialForce_[T], T is float
        self._forces = []
        for body_index, p_BoBq_B in points:
            force = ExternallyAppliedSpatialForce_[T]()
            force.body_index = BodyIndex(int(body_index))
            force.p_BoBq_B = np.asarray(p_BoBq_B, float)
            self._forces.append(force)

    def write(self, output, *wrenches_W) -> None:
        """Sets ``output`` to the wrenches [τ; f] (N m, N; in W, at each force's point), one
        per force in order."""
        for force, wrench_W in zip(self._forces, wrenches_W):
            if self._float:  # from the 6-vector: half the cost of (tau, f)
                force.F_Bq_W = self._SpatialForce(wrench_W)
            else:
                force.F_Bq_W = self._SpatialForce(tau=wrench_W[:3], f=wrench_W[3:])
        output.set_value(self._forces)


def wrench_H_to_W(wrench_H, R_WH):
    """[τ; f] in H re-expressed in W with ``R_WH`` (the same point)."""
    return np.concatenate([R_WH @ wrench_H[:3], R_WH @ wrench_H[3:]])
