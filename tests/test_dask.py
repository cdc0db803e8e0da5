"""Sweeps and campaigns run unchanged on a Dask cluster (a LocalCluster here): same results
as serial, through the library and through the command line's ``--scheduler``."""

import csv
import json
import logging
import os
from pathlib import Path

import pytest

from aerial_manip.cli import main
from aerial_manip.core.config import Scenario
from aerial_manip.studies.robustness import RobustnessConfig, robustness_study
from aerial_manip.studies.sweeps import sweep

REPO = Path(__file__).resolve().parents[1]

distributed = pytest.importorskip("distributed", reason="dask.distributed is the optional 'dask' extra")
# Under pytest-xdist (--dist loadgroup) the module's tests share one cluster on one worker.
pytestmark = pytest.mark.xdist_group("dask_cluster")


@pytest.fixture(scope="module")
def dask_cluster():
    """Two worker processes. They import aerial_manip themselves: the source tree under test
    is put first on the PYTHONPATH they inherit (not an installed copy)."""
    previous = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join([str(REPO)] + ([previous] if previous else []))
    try:
        cluster = distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.ERROR
        )
        try:
            yield cluster
        finally:
            cluster.close()
    finally:
        if previous is None:
            os.environ.pop("PYTHONPATH")
        else:
            os.environ["PYTHONPATH"] = previous


@pytest.fixture(scope="module")
def dask_executor(dask_cluster):
    client = distributed.Client(dask_cluster)
    try:
        yield client.get_executor()
    finally:
        client.close()


def test_sweep_on_dask_equals_serial(dask_executor):
    scenario = Scenario()
    assert sweep(scenario, "k_q", [4.0, 8.0], executor=dask_executor) == sweep(scenario, "k_q", [4.0, 8.0])


def test_robustness_on_dask_equals_serial(dask_executor):
    # D̃ with the active arm settles before its trim; 1 s of settling (default 25 s) reaches the
    # same equilibrium (tests/test_robustness.py, SETTLE_S).
    config = RobustnessConfig(
        samples=1, levels=[0.05], seed=11, variants=["D_tilde", "D_with_C"], cases=["free"], trim_settle_s=1.0
    )
    serial = robustness_study(config)
    assert robustness_study(config, executor=dask_executor) == serial
    assert serial["variants"]["D_tilde"]["active"]["free"]["0.05"]["samples"][0]["settled_before_trim"]


def _rows(path):
    with open(path) as handle:
        return [{k: v for k, v in row.items() if k != "wall_time_s"} for row in csv.DictReader(handle)]


def _summary(path):
    """A summary.json without what differs between two runs of the same work: the wall time
    and (a campaign's) what it was measured on."""
    summary = json.loads(path.read_text())
    summary.pop("wall_time_s", None), summary.pop("measured_on", None)
    return summary


def test_command_line_scheduler_runs_a_campaign_and_a_sweep_as_serially(dask_cluster, tmp_path):
    """``--scheduler ADDRESS`` of a running cluster: exit code 0 (the executor is shut down
    without Executor.shutdown's cancel_futures, which distributed's ClientExecutor lacks)
    and the same rows as the serial run. CI-sized: 2 missions of 0.3 s, a sweep of 4 values."""
    address = dask_cluster.scheduler_address
    campaign = ["campaign", "--runs", "2", "--duration", "0.3", "--seed", "5"]
    assert main([*campaign, "--scheduler", address, "--out", str(tmp_path / "campaign-dask")]) == 0
    assert main([*campaign, "--out", str(tmp_path / "campaign-serial")]) == 0
    dask_rows, serial_rows = (_rows(tmp_path / name / "runs.csv") for name in ("campaign-dask", "campaign-serial"))
    assert len(dask_rows) == 2 and dask_rows == serial_rows
    assert _summary(tmp_path / "campaign-dask" / "summary.json") == _summary(
        tmp_path / "campaign-serial" / "summary.json"
    )
    sweep_argv = ["analyze", "sweep", "--parameter", "k_v", "--range", "1", "5", "4"]
    assert main([*sweep_argv, "--scheduler", address, "--out", str(tmp_path / "sweep-dask")]) == 0
    assert main([*sweep_argv, "--out", str(tmp_path / "sweep-serial")]) == 0
    dask_sweep, serial_sweep = (_summary(tmp_path / name / "summary.json") for name in ("sweep-dask", "sweep-serial"))
    assert len(dask_sweep["values"]) == 4 and dask_sweep == serial_sweep
    # The cluster outlives the command line's client: it still runs work afterwards.
    with distributed.Client(address) as client:
        assert client.submit(sum, [1, 2]).result() == 3
