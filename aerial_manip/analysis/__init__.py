"""Studies built on the closed loops: ``eigen`` (hover eigen-modes per airframe ×
coupling, the phase-cycle mode), ``sweeps`` (gains, bandwidth, arm configuration,
stability maps), ``robustness`` (Monte-Carlo parameter variation), ``energy`` (the
paper's condition (10) on the planar Section II model), ``campaign`` (Monte-Carlo
missions), ``stats`` (Wilson intervals, distributions), ``parallel`` (the executor seam
every study runs its cases through)."""
