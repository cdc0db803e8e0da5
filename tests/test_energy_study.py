"""The condition (10) study (aerial_manip.studies.energy) and the executor
seam (aerial_manip.core.parallel)."""

import dataclasses
import json
import math

import numpy as np
import pytest
from conftest import PROCESS_POOL_GROUP
from pydrake.systems.primitives import Linearize

from aerial_manip.core.parallel import SerialExecutor, make_executor, map_ordered
from aerial_manip.physics.planar import (
    PlanarControllerParams,
    PlanarParams,
    make_planar_diagram,
    simulate_energy_flow,
    state_index,
)
from aerial_manip.report.energy import write_energy_summary
from aerial_manip.report.plotting import plot_energy_study
from aerial_manip.studies.energy import (
    SUMMARY_RUN_KEYS,
    EnergyStudyConfig,
    closed_loop_stability,
    energy_study,
    format_energy_table,
    relative_drift,
)

G = 9.81  # m/s^2, PlanarParams().g

# Two gains in 1/s from 1 cm/s: 3 1/s settles, 25 1/s is beyond the linear
# stability limit (~17 1/s), so |H| grows from the small start. The paper's
# equations only (both models: BOTH).
TINY = dict(k_v=(3.0, 25.0), k_v_units="1/s", v_max=(0.01,), duration=4.0, log_period=0.02, models=("paper",))
# One gain, 1 m/s, both models: 2 runs.
BOTH = dict(k_v=(1.1,), v_max=(1.0,), duration=4.0, log_period=0.02)


@pytest.fixture(scope="module")
def tiny_result():
    return energy_study(EnergyStudyConfig(**TINY))


def half_maxima_and_drift(run, duration):
    t, H = run["time"], run["energy"]
    first = np.max(np.abs(H[t < 0.5 * duration]))
    second = np.max(np.abs(H[t >= 0.5 * duration]))
    drift = np.mean(H[t >= 0.75 * duration]) - np.mean(H[(t >= 0.5 * duration) & (t < 0.75 * duration)])
    return first, second, drift


def test_summary_keys_and_files(tiny_result, tmp_path):
    path = write_energy_summary(tiny_result, tmp_path)
    assert path == tmp_path / "summary.json"
    summary = json.loads(path.read_text())
    assert summary["v_max"] == [0.01]
    assert len(summary["kv_bound"]) == 1
    assert len(summary["runs"]) == 2
    assert summary["models"] == ["paper"]
    for run in summary["runs"]:
        assert set(run) == set(SUMMARY_RUN_KEYS)
        assert run["model"] == "paper"
        for key in ("k_v", "final_H", "max_real_part"):
            assert isinstance(run[key], float)
        assert isinstance(run["bounded"], bool)
    assert [run["k_v"] for run in summary["runs"]] == [3.0, 25.0]
    paths = plot_energy_study(tiny_result, tmp_path)
    assert [p.name for p in paths] == ["energy_H.png", "energy_map.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert p.stat().st_size > 10_000  # bytes: a real figure
    table = format_energy_table(tiny_result)
    assert len(table.splitlines()) == 2 + 2  # header, rule, two runs


def test_numbers_are_sane(tiny_result):
    v_max = 0.01  # m/s
    expected_bound = G / (v_max * math.sqrt(2.0))
    np.testing.assert_allclose(tiny_result["kv_bound"], [expected_bound], rtol=1e-12, atol=0)
    duration = TINY["duration"]
    for run in tiny_result["runs"]:
        np.testing.assert_allclose(run["kv_bound"], expected_bound, rtol=1e-12, atol=0)
        np.testing.assert_allclose(run["k_v_over_bound"], run["k_v"] / expected_bound, rtol=1e-12, atol=0)
        assert run["final_H"] == run["energy"][-1]
        assert not run["diverged"] and run["divergence"] is None
        np.testing.assert_allclose(run["final_time"], duration, rtol=0, atol=1e-9)
        # The flag is what the traces say, by the documented criterion.
        first, second, drift = half_maxima_and_drift(run, duration)
        assert run["max_abs_H_first_half"] == first
        assert run["max_abs_H_second_half"] == second
        np.testing.assert_allclose(run["drift_H"], drift, rtol=1e-12, atol=1e-15)
        assert run["bounded"] == bool(second <= 1.05 * first and abs(drift) <= 0.1 * first)
        assert run["decoupled_integrators"] == ["x", "H"]
    settles, grows = tiny_result["runs"]
    assert settles["bounded"] and settles["linearly_stable"]
    assert settles["max_abs_H_second_half"] < 0.1 * (settles["max_abs_H_first_half"])
    assert settles["residual_speed"] < 0.02 * v_max  # back near hover
    assert not grows["bounded"] and not grows["linearly_stable"]
    assert grows["growth_ratio"] > 2.0  # ~exp(2 Re(lambda) T / 2)
    assert grows["max_real_part"] > 0.0 > settles["max_real_part"]
    # The study's stability limit is the planar model's (tests/test_planar).
    assert list(tiny_result["stability_limit_k_v"]) == ["paper"]
    np.testing.assert_allclose(tiny_result["stability_limit_k_v"]["paper"], 16.98, rtol=0, atol=0.01)


def test_study_runs_both_models(tmp_path):
    """The default models: the paper's and the exact equations, one run each
    at 1.1x the bound from 1 m/s. Pointing down from phi = 0 the exact
    F_int, and so H, is identically zero; the paper's H is not. Each model
    has its own linear stability limit (tests/test_planar.py)."""
    config = EnergyStudyConfig(**BOTH)
    assert config.models == ("paper", "exact")
    result = energy_study(config)
    assert result["models"] == ["paper", "exact"]
    paper, exact = result["runs"]
    assert (paper["model"], exact["model"]) == ("paper", "exact")
    assert paper["k_v"] == exact["k_v"]
    assert paper["max_abs_H_first_half"] > 1.0  # J
    assert np.max(np.abs(exact["energy"])) <= 1e-9  # J
    assert math.isnan(relative_drift(exact)) and relative_drift(paper) >= 0
    for run in (paper, exact):
        assert run["linearly_stable"] and run["bounded"]
    limits = result["stability_limit_k_v"]
    np.testing.assert_allclose([limits["paper"], limits["exact"]], [16.98, 14.69], rtol=0, atol=0.01)
    summary = json.loads(write_energy_summary(result, tmp_path).read_text())
    assert [run["model"] for run in summary["runs"]] == ["paper", "exact"]
    assert set(summary["stability_limit_k_v"]) == {"paper", "exact"}
    for model in ("paper", "exact"):
        rows = format_energy_table(result, model).splitlines()
        assert len(rows) == 3 and rows[2].startswith(f"| {model} | 1 |")
    assert len(format_energy_table(result).splitlines()) == 4
    with pytest.raises(ValueError, match="format_energy_table.model: must be"):
        format_energy_table(result, "lagrange")
    paths = plot_energy_study(result, tmp_path)
    for p in paths:
        assert p.stat().st_size > 10_000  # bytes: a real figure


def test_max_real_part_ignores_only_the_pure_integrators():
    controller = PlanarControllerParams(k_v=3.0)
    diagram = make_planar_diagram(PlanarParams(), controller)
    eig = np.linalg.eigvals(Linearize(diagram, diagram.CreateDefaultContext()).A())
    nonzero = np.abs(eig) > 1e-9
    assert np.count_nonzero(~nonzero) == 2  # x and H (k_p = 0)
    max_real_part, decoupled = closed_loop_stability(PlanarParams(), controller)
    assert decoupled == ["x", "H"]
    np.testing.assert_allclose(max_real_part, np.max(eig[nonzero].real), rtol=1e-9, atol=1e-12)
    # With a position gain x is no longer decoupled; H still is.
    _, decoupled = closed_loop_stability(PlanarParams(), dataclasses.replace(controller, k_p=0.1))
    assert decoupled == ["H"]


def test_gains_in_units_of_the_bound():
    config = EnergyStudyConfig(k_v=(0.5, 2.0), v_max=(1.0, 2.0))
    np.testing.assert_allclose(
        config.gains(2.0), [0.5 * G / (2.0 * math.sqrt(2.0)), 2.0 * G / (2.0 * math.sqrt(2.0))], rtol=1e-12, atol=0
    )
    absolute = EnergyStudyConfig(k_v=(0.5, 2.0), k_v_units="1/s")
    assert absolute.gains(2.0) == (0.5, 2.0)


@PROCESS_POOL_GROUP
def test_serial_and_process_pool_give_identical_results(tiny_result, process_pool):
    pooled = energy_study(EnergyStudyConfig(**TINY), process_pool)
    assert len(pooled["runs"]) == len(tiny_result["runs"])
    for serial_run, pooled_run in zip(tiny_result["runs"], pooled["runs"]):
        assert serial_run.keys() == pooled_run.keys()
        for key, value in serial_run.items():
            if isinstance(value, np.ndarray):
                assert value.dtype == pooled_run[key].dtype
                assert np.array_equal(value, pooled_run[key]), key  # bitwise
            else:
                assert value == pooled_run[key], key
    for key in ("kv_bound", "stability_limit_k_v", "v_max", "config"):
        assert pooled[key] == tiny_result[key]


def test_runaway_run_is_stopped_and_reported(tmp_path):
    """10x the bound at 1 m/s (69 1/s, a_x = -69 m/s^2) leaves the
    controller's validity within a second; unguarded the integrator
    stalls."""
    result = energy_study(EnergyStudyConfig(k_v=(10.0,), v_max=(1.0,), duration=2.0, models=("paper",)))
    (run,) = result["runs"]
    assert run["diverged"] and not run["bounded"]
    assert "theta_d| reached pi/2" in run["divergence"]
    assert run["final_time"] < 1.0  # s
    assert math.isnan(run["max_abs_H_second_half"])
    summary = json.loads(write_energy_summary(result, tmp_path).read_text())
    assert summary["runs"][0]["max_abs_H_second_half"] is None
    # A step budget stops a stall as well.
    x0 = np.zeros(7)
    x0[state_index("v_x")] = 1.0  # m/s
    run = simulate_energy_flow(
        PlanarParams(), PlanarControllerParams(k_v=3.0), x0, 2.0, accuracy=1e-6, log_period=0.02, max_steps=50
    )
    assert "more than 50 integrator steps" in run.divergence


@pytest.mark.parametrize(
    "field, value",
    [
        ("k_v", ()),
        ("k_v", (1.0, -2.0)),
        ("k_v", (float("nan"),)),
        ("k_v", 1.0),
        ("k_v", (True,)),
        ("k_v_units", "rad/s"),
        ("v_max", (0.0,)),
        ("v_max", "1.0"),
        ("duration", 0.0),
        ("duration", float("inf")),
        ("log_period", 0.0),
        ("log_period", 10.0),
        ("accuracy", 1.0),
        ("bounded_ratio", 0.9),
        ("drift_fraction", -0.1),
        ("max_tilt", 4.0),
        ("max_steps_per_second", 10.0),
        ("stability_bracket", (5.0, 1.0)),
        ("stability_bracket", (1.0,)),
        ("plant", {"m_h": 1.0}),
        ("controller", None),
        ("models", ()),
        ("models", "paper"),
        ("models", ("lagrange",)),
        ("models", ("exact", "exact")),
    ],
)
def test_bad_config_raises_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"EnergyStudyConfig.{field}: must"):
        EnergyStudyConfig(**{field: value})


def test_config_is_revalidated_by_the_study():
    config = EnergyStudyConfig()
    config.duration = -1.0
    with pytest.raises(ValueError, match="EnergyStudyConfig.duration: must"):
        energy_study(config)


def _square(x):
    return x * x


def _fail_on_three(x):
    if x == 3:
        raise ZeroDivisionError("three")
    return x


def test_map_ordered_serial_paths():
    items = [3, 1, 2]
    assert map_ordered(_square, items) == [9, 1, 4]
    assert map_ordered(_square, iter(items), SerialExecutor()) == [9, 1, 4]
    assert make_executor("serial").__class__ is SerialExecutor
    for executor in (None, SerialExecutor()):
        with pytest.raises(ZeroDivisionError, match="three"):
            map_ordered(_fail_on_three, [1, 3, 2], executor)


def test_make_executor_rejects_bad_arguments():
    with pytest.raises(ValueError, match="make_executor.kind: must be one of"):
        make_executor("thread")
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match="make_executor.max_workers"):
            make_executor("process", max_workers=bad)
