"""The aerial-manip command line: runs, writes results, rejects bad input clearly."""

import json
import os
from importlib.metadata import version

import numpy as np
import pytest

from aerial_manip.bench.format import format_bench
from aerial_manip.cli import _mission_from_args, _scenario_from_args, main, make_parser
from aerial_manip.core.config import ConfigError, Scenario
from aerial_manip.studies.sweeps import hover_eigenvalues, with_parameter


def test_hover_command_writes_summary(tmp_path):
    out = tmp_path / "hover"
    assert (
        main(
            [
                "hover",
                "--airframe",
                "flettner",
                "--decoupling",
                "D",
                "--compensator",
                "--step-m",
                "1.0",
                "--duration",
                "1.5",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["airframe"] == "flettner" and summary["compensator"] is True
    assert summary["equilibrium_residual"] <= 1e-9
    assert summary["max_real_part"] < 0
    assert len(summary["eigenvalues"]) == summary["num_states"]


@pytest.mark.parametrize("airframe", ["main_tail", "flettner"])
def test_hover_command_with_the_flapping_rotor(tmp_path, airframe):
    out = tmp_path / "hover"
    # No step: the first second of a step costs 5-15 s of integration here; the trim,
    # eigenvalues, cross-coupling and the run are the command's all the same.
    assert (
        main(
            [
                "hover",
                "--airframe",
                airframe,
                "--rotor",
                "flapping",
                "--step-m",
                "0",
                "--duration",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rotor_model"] == "flapping" and summary["decoupling_rotor_model"] == "same"
    assert summary["equilibrium_residual"] <= 1e-9 and summary["max_real_part"] < 0
    assert summary["diverged"] is False


def test_eigen_command_prints_the_phase_cycle_of_the_flapping_rotor(tmp_path, capsys):
    assert (
        main(
            [
                "analyze",
                "eigen",
                "--airframe",
                "main_tail",
                "--coupling",
                "none",
                "--rotor",
                "flapping",
                "--no-compensator",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "rotor: flapping; block D inverts the flapping rotor" in printed
    assert "phase-cycle mode λ = " in printed
    case = json.loads((tmp_path / "summary.json").read_text())["cases"][0]
    assert case["rotor_model"] == "flapping" and case["phase_cycle"]["damping_ratio"] > 0


def test_bad_scenario_file_names_the_file_and_field(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text("rotor: {torque_bandwidth_hz: -30}\n")
    assert main(["hover", "--config", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "s.yaml" in err and "rotor.torque_bandwidth_hz" in err


def test_turbulence_option_and_files_select_it_for_hover_and_mission(tmp_path):
    """--turbulence off|light|moderate|severe, or a file's turbulence section (hover,
    analyze: top level; mission: under scenario). The option overrides the file. The mean
    wind follows W20 (MIL-F-8785C's profile): moderate's 30 kt give 15.4 m/s at 6 m, inside
    the hover models' 16.75 m/s, but 17.0 m/s at the default 10 m; severe's 45 kt exceed it
    at any height, and the error names the field that set the wind."""
    parser = make_parser()
    hover_file = tmp_path / "windy.yaml"
    hover_file.write_text("turbulence: {enabled: true, intensity: moderate, altitude_m: 6.0}\n")
    mission_file = tmp_path / "mission.yaml"
    mission_file.write_text("scenario: {turbulence: {enabled: true, intensity: moderate, altitude_m: 6.0}}\n")
    cases = [
        (["hover"], False, "light"),
        (["hover", "--turbulence", "light"], True, "light"),
        (["hover", "--config", str(hover_file)], True, "moderate"),
        (["hover", "--config", str(hover_file), "--turbulence", "off"], False, "moderate"),
        (["hover", "--config", str(hover_file), "--turbulence", "light"], True, "light"),
        (["analyze", "eigen", "--config", str(hover_file)], True, "moderate"),
    ]
    for argv, enabled, intensity in cases:
        turbulence = _scenario_from_args(parser.parse_args(argv)).turbulence
        assert (turbulence.enabled, turbulence.intensity) == (enabled, intensity), argv
    for argv, enabled, intensity in [
        (["mission"], False, "light"),
        (["mission", "--turbulence", "light"], True, "light"),
        (["mission", "--config", str(mission_file)], True, "moderate"),
        (["mission", "--config", str(mission_file), "--turbulence", "off"], False, "moderate"),
    ]:
        turbulence = _mission_from_args(parser.parse_args(argv)).scenario.turbulence
        assert (turbulence.enabled, turbulence.intensity) == (enabled, intensity), argv
    for argv in (
        ["hover", "--turbulence", "moderate"],
        ["hover", "--config", str(hover_file), "--turbulence", "severe"],
    ):
        with pytest.raises(ConfigError, match=r"turbulence\.intensity: gives a mean wind of \d+\.\d+ m/s"):
            _scenario_from_args(parser.parse_args(argv))


def test_hover_turbulence_option_refuses_an_unknown_intensity(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["hover", "--turbulence", "storm"])
    assert exit_info.value.code == 2
    assert "invalid choice: 'storm'" in capsys.readouterr().err


def test_unknown_decoupling_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["hover", "--decoupling", "E"])
    assert exit_info.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_analyze_commands_write_summaries(tmp_path):
    runs = {
        "energy": ["analyze", "energy", "--duration", "4", "--kv-multiples", "0.5,2"],
        "eigen": ["analyze", "eigen", "--airframe", "main_tail", "--coupling", "none"],
        "sweep": ["analyze", "sweep", "--parameter", "k_v", "--range", "0.5", "3", "5"],
        "robustness": [
            "analyze",
            "robustness",
            "--samples",
            "1",
            "--levels",
            "0.05",
            "--variants",
            "D_with_C",
            "--cases",
            "pole,swing",
        ],
    }
    for name, argv in runs.items():
        assert main(argv + ["--out", str(tmp_path / name)]) == 0, name
    # energy: the options reach the study. Eq. (10)'s bound g / (v_max √2) per default speed
    # bound (1 and 2 m/s), the two multiples of it for both equations, 4 s each.
    energy = json.loads((tmp_path / "energy" / "summary.json").read_text())
    assert energy["v_max"] == [1.0, 2.0] and energy["models"] == ["paper", "exact"]
    np.testing.assert_allclose(energy["kv_bound"], [9.81 / np.sqrt(2.0), 9.81 / (2.0 * np.sqrt(2.0))], rtol=1e-12)
    assert [(r["model"], r["v_max"], r["k_v_over_bound"]) for r in energy["runs"]] == [
        (model, v_max, multiple) for model in ("paper", "exact") for v_max in (1.0, 2.0) for multiple in (0.5, 2.0)
    ]
    for run in energy["runs"]:
        np.testing.assert_allclose(run["k_v"], run["k_v_over_bound"] * 9.81 / (run["v_max"] * np.sqrt(2.0)), rtol=1e-12)
        assert run["diverged"] or run["final_time"] == pytest.approx(4.0, abs=1e-9), run
    # sweep k_v: the values asked for, and the affine shortcut (kv_eigenvalues: two
    # linearisations) equal to a full re-trim and re-linearisation at the first of them.
    sweep = json.loads((tmp_path / "sweep" / "summary.json").read_text())
    np.testing.assert_allclose(sweep["values"], np.linspace(0.5, 3.0, 5), rtol=0, atol=1e-15)
    retrimmed = float(hover_eigenvalues(with_parameter(Scenario(), "k_v", 0.5)).real.max())
    assert retrimmed < 0
    # (the slowest eigenvalue is ~0.1-1 /s; the two routes differ by rounding in A's ~1e3 entries)
    np.testing.assert_allclose(sweep["max_real_part"][0], retrimmed, rtol=1e-6)
    robustness = json.loads((tmp_path / "robustness" / "summary.json").read_text())
    assert list(robustness["variants"]) == ["D_with_C"] and robustness["cases"] == ["pole", "swing"]
    hold, active = (robustness["variants"]["D_with_C"][arm] for arm in ("hold", "active"))
    pole, swing = (hold[case]["0.05"] for case in ("pole", "swing"))
    assert "swing" not in active  # the swing drives the joint hold
    for summary in (pole, active["pole"]["0.05"]):
        assert {"stable", "above_threshold", "median_fuselage_mode_damping", "least_damped_state", "samples"} <= set(
            summary
        )
        sample = summary["samples"][0]
        # The followed mode and how well it continues the nominal one (1: the same shape).
        assert sample["trimmed"] and 0.0 < sample["fuselage_mode_mac"] <= 1.0 + 1e-12
    assert pole["samples"][0]["num_states"] == 34
    assert {"not_diverged", "median_peak_attitude_error_deg", "median_energy_peak_J"} <= set(swing)
    run = swing["samples"][0]
    # The joint hold follows the rated-speed swing (its peak rate within 20 % of the rated one),
    # and the helicopter feels it: a visible tilt held to a few degrees, energy through the sensor.
    assert run["trimmed"] and not run["diverged"] and 0.9 < run["peak_joint_speed_fraction"] < 1.2
    assert 0.2 < run["peak_attitude_error_deg"] < 5.0 and run["energy_peak_J"] > 1.0
    assert (tmp_path / "robustness" / "robustness.png").is_file()
    eigen = json.loads((tmp_path / "eigen" / "summary.json").read_text())
    (case,) = eigen["cases"]
    assert (case["airframe"], case["coupling"]) == ("main_tail", "none") and case["trim_converged"]
    assert case["max_real_part"] == max(mode["eigenvalue"][0] for mode in case["modes"]) < 0


def test_analyze_rejects_bad_input(capsys, tmp_path):
    assert main(["analyze", "sweep", "--range", "3", "1", "5", "--out", str(tmp_path)]) == 2
    assert "--range" in capsys.readouterr().err
    # The parser's checks are in test_cli_errors.py; these reach the study's own validation.
    for argv, message in (
        (["--levels", "0.9"], "robustness.levels: each level must be in [0, 0.5), got 0.9"),
        (["--damping-threshold", "1.5"], "robustness.damping_threshold: must be in (0, 1), got 1.5"),
    ):
        assert main(["analyze", "robustness", *argv, "--out", str(tmp_path / "r")]) == 2, argv
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err


def _stats_of_runs(stats: dict, runs: int) -> None:
    """A min/median figure of ``runs`` timed runs: positive, finite, min <= median."""
    assert stats["runs"] == runs and 0 < stats["min"] <= stats["median"] < np.inf, stats


def test_bench_quick_writes_its_figures(tmp_path):
    """bench --quick: every timing a min and median of 3 runs; the ratios and derived figures
    as they are defined from the timings; the workloads' sizes; the cross-checks' agreement,
    MuJoCo's included (a test dependency: required here, not skipped)."""
    import mujoco as mujoco_module  # a test dependency (pip install '.[test]'): its absence fails here

    assert main(["bench", "--quick", "--repeat", "3", "--out", str(tmp_path)]) == 0
    bench = json.loads((tmp_path / "bench.json").read_text())
    assert bench["quick"] is True and bench["repeat"] == 3
    for key in (
        "hover_rtf",
        "mission_rtf",
        "mission_wall_s",
        "linearize_ms",
        "hover_rtf_coupling_full",
        "linearize_ms_coupling_full",
    ):
        _stats_of_runs(bench[key], 3)
    assert (bench["hover_seconds"], bench["linearize_states"], bench["kv_sweep_s"]["points"]) == (0.5, 30, 4)
    assert bench["mission_seconds"] == 0.5
    kv = bench["kv_sweep_s"]
    _stats_of_runs(kv["serial"], 3), _stats_of_runs(kv["process_pool"], 3)
    # The quick bench times the sweep on one pool, started (and timed) before.
    assert kv["pool_started_per_run"] is False and kv["pool_start_s"] > 0
    assert kv["speedup"] == kv["serial"]["median"] / kv["process_pool"]["median"]
    for airframe in ("main_tail", "flettner"):
        for plant in ("discrete_1ms", "continuous_rk2_1ms"):
            _stats_of_runs(bench["reference_rtf"][airframe][plant], 3)
    reference = bench["reference_rtf"]["main_tail"]
    assert bench["mission_over_reference"] == bench["mission_rtf"]["median"] / reference["discrete_1ms"]["median"]
    assert bench["hover_over_reference"] == bench["hover_rtf"]["median"] / reference["continuous_rk2_1ms"]["median"]
    replay = bench["replay"]
    _stats_of_runs(replay["wall_s_without"], 3), _stats_of_runs(replay["wall_s_with"], 3)
    assert replay["replay_overhead"] == replay["wall_s_with"]["median"] / replay["wall_s_without"]["median"] - 1
    # The default hover integrator (fixed RK2, 5 ms) after the 0.5 m step, against RK5 at
    # 1e-10 over 0.3 s: within 1 mm and 1 mrad (it is ~1e-6 m, 1e-5 rad; the soak's discrete
    # 5 ms, 5e-4 m).
    accuracy = bench["hover_accuracy"]
    assert accuracy["horizon_s"] == 0.3
    assert 0 < accuracy["max_position_dev_m"] < 1e-3 and 0 < accuracy["max_attitude_dev_rad"] < 1e-3, accuracy
    crossing = bench["python_crossing"]
    assert crossing["count"] == 10 and crossing["crossing_us"] > 0 and crossing["reference_step_us"] > 0, crossing
    floor = crossing["reference_step_us"] / (
        crossing["reference_step_us"] + crossing["mission_callbacks_per_step"] * crossing["crossing_us"]
    )
    assert crossing["mission_floor_over_reference"] == floor and bench["mission_over_reference"] < floor
    fixed = bench["mission_fixed_cost"]
    _stats_of_runs(fixed["build_s"], 3), _stats_of_runs(fixed["summary_s"], 3)
    assert all(fixed[k] > 0 for k in ("import_s", "first_build_s", "first_step_s")), fixed
    costs = bench["mission_step_costs"]
    assert costs["horizon_s"] == 0.5
    np.testing.assert_allclose(sum(costs["us_per_ms"].values()), costs["plain_us_per_ms"], rtol=1e-9)
    assert "soak" not in bench and "hover_integrators" not in bench  # full bench only
    planar = bench["scipy_planar"]
    assert planar["horizon_s"] == 1.0
    assert planar["max_dev_overall"] < 1e-8 and all(r > 0 for r in planar["drake_over_scipy"].values())
    # MuJoCo: the same plant to 1e-6 over a motion that is not small, both airframes' mass matrices.
    mujoco = bench["mujoco"]
    assert "skipped" not in mujoco and mujoco["mujoco_version"] == mujoco_module.__version__
    open_loop = mujoco["open_loop"]
    assert open_loop["duration_s"] == 0.5 and mujoco["closed_loop"]["duration_s"] == 0.5
    assert (
        max(open_loop[k] for k in ("arm_q_max_dev_rad", "fuselage_position_max_dev_m", "fuselage_rotation_max_dev_rad"))
        < 1e-6
    ), open_loop
    assert open_loop["arm_q_range_rad"] > 1e-2 and open_loop["fuselage_displacement_m"] > 1e-3, open_loop
    for airframe in ("main_tail", "flettner"):
        agreement = mujoco["mass_matrix"][airframe]
        assert max(agreement["mass_matrix_rel"], agreement["bias_rel"], agreement["acceleration_rel"]) < 1e-9
        assert agreement["total_mass_diff_kg"] < 1e-9 * agreement["total_mass_kg"], agreement
    closed = mujoco["closed_loop"]
    assert closed["drake_over_mujoco"] == closed["drake_wall_s"] / closed["mujoco_wall_s"]
    assert bench["versions"]["drake"] == version("drake") and bench["versions"]["numpy"] == np.__version__
    assert bench["versions"]["mujoco"] == mujoco_module.__version__ and bench["cpu_count"] == os.cpu_count()
    printed = format_bench(bench)  # the table prints from the file's figures
    assert f"MuJoCo {mujoco_module.__version__} open loop (0.5 s)" in printed and "skipped" not in printed


def test_analyze_sweep_map_and_arm_configuration(tmp_path):
    assert (
        main(["analyze", "sweep", "--parameter", "q2", "--range", "0.3", "0.9", "2", "--out", str(tmp_path / "q2")])
        == 0
    )
    assert (
        main(
            [
                "analyze",
                "sweep",
                "--parameter",
                "k_u",
                "--range",
                "15",
                "30",
                "2",
                "--map",
                "k_q",
                "4",
                "8",
                "2",
                "--out",
                str(tmp_path / "map"),
            ]
        )
        == 0
    )
    assert (tmp_path / "map" / "stability_map.png").is_file()
    grid = json.loads((tmp_path / "map" / "summary.json").read_text())
    assert len(grid["max_real_part"]) == 2 and len(grid["max_real_part"][0]) == 2
