"""A mission's files: build, simulate, summarise and write summary.json, log.npz, the
figures and the replay."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from aerial_manip.loops.mission.diagram import make_mission_diagram
from aerial_manip.loops.mission.run import simulate_mission
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.report.plotting import plot_mission
from aerial_manip.report.results import atomic_path, write_json_atomic, write_text_atomic
from aerial_manip.studies.mission_summary import mission_summary
from aerial_manip.studies.paper_checks import TrueKinematics, fly_cog_ablation, has_cog_term


def run_mission(
    mission: MissionScenario,
    out,
    *,
    replay: bool = True,
    progress=None,
    stop=None,
    fig7_ablation: bool = False,
    figures: bool = True,
) -> dict:
    """Builds, simulates and writes a mission to ``out``: summary.json, log.npz, fig6–fig10
    (not with ``figures=False``: a caller that reads only the numbers),
    replay.html (a self-contained Meshcat recording). Returns the summary. With
    ``fig7_ablation`` the mission is flown a second time without the null-space CoG term
    (``paper_checks.fly_cog_ablation``; not recorded) for the paper's Fig. 7 check.

    A run stopped by ``stop`` (see simulate_mission) or by a divergence writes the same
    files from what it logged, with ``interrupted``/``interruption`` or ``divergence`` in
    the summary. The logs and the summary come first, each written atomically."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    meshcat = None
    if replay:
        from pydrake.geometry import StartMeshcat  # starts a server: only when a replay is wanted

        meshcat = StartMeshcat()
    md = make_mission_diagram(mission, meshcat=meshcat)
    run = simulate_mission(md, progress=progress, meshcat=meshcat, stop=stop)
    kin = TrueKinematics(md, run.logs)
    ablated = None
    if fig7_ablation and run.interruption is None and has_cog_term(md.flown.scenario):
        ablated = fly_cog_ablation(mission, stop=stop)
    summary = mission_summary(md, run, kin, ablated_motion=ablated)
    with atomic_path(out / "log.npz") as tmp:
        np.savez_compressed(tmp, p_mE=kin.p_mE, p_mCoG=kin.p_mCoG, p_WE=kin.p_WE, **run.logs)
    write_json_atomic(out / "summary.json", summary)
    if figures:
        plot_mission(run.logs, kin.p_mE, kin.p_mCoG, summary, out)
    if meshcat is not None:
        write_text_atomic(out / "replay.html", meshcat.StaticHtml())
    return summary
