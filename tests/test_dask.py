"""Sweeps run unchanged on a Dask cluster (a LocalCluster here): same results as serial."""

import pytest

from aerial_manip.analysis.robustness import RobustnessConfig, robustness_study
from aerial_manip.analysis.sweeps import sweep
from aerial_manip.config import Scenario

distributed = pytest.importorskip("distributed", reason="dask.distributed is the optional 'dask' extra")


@pytest.fixture(scope="module")
def dask_executor():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    client = distributed.Client(cluster)
    try:
        yield client.get_executor()
    finally:
        client.close()
        cluster.close()


def test_sweep_on_dask_equals_serial(dask_executor):
    scenario = Scenario()
    assert sweep(scenario, "k_q", [4.0, 8.0], executor=dask_executor) == sweep(scenario, "k_q", [4.0, 8.0])


def test_robustness_on_dask_equals_serial(dask_executor):
    config = RobustnessConfig(samples=1, levels=[0.05], seed=11, variants=["D_tilde", "D_with_C"], cases=["free"])
    assert robustness_study(config, executor=dask_executor) == robustness_study(config)
