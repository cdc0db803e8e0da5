import pytest

from aerial_manip.core.config import Scenario, load_scenario


@pytest.fixture(params=["main_tail", "flettner"])
def airframe_name(request):
    return request.param


# The tests that use process_pool: under pytest-xdist (--dist loadgroup) they run on one
# worker, so the pool's workers are spawned once.
PROCESS_POOL_GROUP = pytest.mark.xdist_group("process_pool")


@pytest.fixture(scope="session")
def process_pool():
    """A spawned 2-worker process pool, shared by the tests that check a study gives the same
    results on a pool as serially (starting one costs seconds: each worker imports Drake and
    the package)."""
    from aerial_manip.core.parallel import make_executor

    with make_executor("process", max_workers=2) as pool:
        yield pool


# The tests that read default_mission_run: under pytest-xdist (--dist loadgroup) they run on
# one worker, so the mission is flown once.
DEFAULT_MISSION_GROUP = pytest.mark.xdist_group("default_mission")


@pytest.fixture(scope="session")
def default_mission_run(tmp_path_factory):
    """The default mission, flown once per session (~30 s here) without the replay:
    (its summary, the folder with summary.json, log.npz and fig6–fig10). Read-only for its
    users: test_mission checks the run, notebook 05 displays it."""
    from aerial_manip.loops.mission.scenario import MissionScenario
    from aerial_manip.report.mission import run_mission

    out = tmp_path_factory.mktemp("default_mission")
    return run_mission(MissionScenario(), out, replay=False), out


def scenario_for(airframe_name: str, **overlay) -> Scenario:
    """The default scenario on ``airframe_name`` with top-level sections overlaid."""
    import yaml

    data = {"airframe": {"name": airframe_name}}
    for key, value in overlay.items():
        data.setdefault(key, {})
        if isinstance(value, dict):
            data[key] = {**data[key], **value} if isinstance(data[key], dict) else value
        else:
            data[key] = value
    return load_scenario(data=yaml.safe_dump(data))


def assert_matrix_close(actual, desired, *, rtol: float) -> None:
    """‖actual − desired‖₂ ≤ rtol·‖desired‖₂: a matrix compared relative to its norm. An
    entry-wise rtol/atol asks an entry that is zero in exact arithmetic (an off-diagonal, say)
    to come out below atol, whereas rounding leaves it at a few eps times the matrix's size
    — how many eps depends on the CPU's summation order and fused multiply-adds."""
    import numpy as np

    actual, desired = np.asarray(actual, dtype=float), np.asarray(desired, dtype=float)
    error, size = np.linalg.norm(actual - desired, 2), np.linalg.norm(desired, 2)
    assert error <= rtol * size, f"‖actual − desired‖₂ = {error:.3g} > {rtol:g}·‖desired‖₂ = {rtol * size:.3g}"
