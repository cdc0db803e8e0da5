"""The bench's printed table: a line per figure with its target."""

from __future__ import annotations


def format_bench(result: dict) -> str:
    """The table of a ``run_bench`` result: a row per timed figure (min, median, target), then
    the mission's cost by system, the speed figures and the cross-checks."""
    rows = [
        ("hover_rtf (%g s hover, continuous RK2 5 ms)" % result["hover_seconds"], result["hover_rtf"], ""),
        ("linearize_ms (%d states)" % result["linearize_states"], result["linearize_ms"], "≤ 10"),
        ("hover_rtf, coupling full (impedance + C)", result["hover_rtf_coupling_full"], ""),
        ("linearize_ms, coupling full", result["linearize_ms_coupling_full"], ""),
        ("kv_sweep_s serial (%d points)" % result["kv_sweep_s"]["points"], result["kv_sweep_s"]["serial"], "≤ 5"),
        ("kv_sweep_s process pool", result["kv_sweep_s"]["process_pool"], ""),
        ("mission_rtf (sampled, realistic sensors)", result["mission_rtf"], ""),
    ]
    lines = [f"{'figure':44s} {'min':>10s} {'median':>10s}  target"]
    for name, stats, target in rows:
        lines.append(f"{name:44s} {stats['min']:10.3f} {stats['median']:10.3f}  {target}")
    lines.append(f"{'peak_rss_mb':44s} {result['peak_rss_mb']:10.1f}")
    lines.extend(format_step_costs(result["mission_step_costs"]))
    fixed = result["mission_fixed_cost"]
    lines.append(
        f"mission fixed cost: a fresh process {fixed['import_s']:.2f} s of imports, {fixed['first_build_s']:.2f} s "
        f"first build, {fixed['first_step_s']:.2f} s first step (once per worker); each run "
        f"{fixed['build_s']['median']:.3f} s build, {fixed['summary_s']['median']:.3f} s summary (medians)"
    )
    lines.extend(format_speed_figures(result))
    planar = result["scipy_planar"]
    lines.append(
        f"SciPy planar model ({planar['horizon_s']:g} s): max deviation "
        f"{planar['max_dev_overall']:.1e}, exact equations {planar['max_dev_overall_exact']:.1e} "
        "(target ≤ 1e-8); Drake / SciPy RK45 wall time "
        + ", ".join(f"{ratio:.2f} at {tol}" for tol, ratio in planar["drake_over_scipy"].items())
        + " (target ≤ 1); compiled symbolic / RK45 "
        + ", ".join(f"{v['symbolic_over_scipy']:.2f}" for v in planar["timing"].values())
    )
    mujoco = result["mujoco"]
    if "skipped" in mujoco:
        lines.append(f"MuJoCo: skipped, {mujoco['skipped']}")
    else:
        open_loop, closed = mujoco["open_loop"], mujoco["closed_loop"]
        lines.append(
            f"MuJoCo {mujoco['mujoco_version']} open loop ({open_loop['duration_s']:g} s): "
            f"arm {open_loop['arm_q_max_dev_rad']:.1e} rad, fuselage "
            f"{open_loop['fuselage_position_max_dev_m']:.1e} m, "
            f"{open_loop['fuselage_rotation_max_dev_rad']:.1e} rad (targets ≤ 1e-6) "
            f"over a motion of {open_loop['arm_q_range_rad']:.2f} rad, "
            f"{open_loop['fuselage_displacement_m']:.2f} m"
        )
        lines.append(
            f"MuJoCo closed-loop hover ({closed['duration_s']:g} s): drake_over_mujoco "
            f"{closed['drake_over_mujoco']:.2f} ({closed['drake_config']} vs "
            f"{closed['mujoco_config']}; target ≤ 1)"
        )
    lines.append(f"versions: {result['versions']}, cpus: {result['cpu_count']} ({result.get('cpu_model')})")
    return "\n".join(lines)


def format_step_costs(costs: dict) -> list[str]:
    """The mission's cost by system, a line each (µs per simulated ms)."""
    lines = [
        f"mission cost by system over {costs['horizon_s']:g} s (µs per simulated ms, estimated; "
        f"total {costs['plain_us_per_ms']:.0f}):"
    ]
    lines += [f"  {name:44s} {value:8.1f}" for name, value in costs["us_per_ms"].items()]
    lines.append(
        f"  per plant step: {costs['python_callbacks_per_step']:.1f} calls from Drake into Python, "
        f"{costs['python_reentries_per_step']:.1f} from Python back into Drake"
    )
    return lines


def format_speed_figures(result: dict) -> list[str]:
    """The lines of the reference workload, the ratios, the replay overhead, the hover
    integrator study and the soak (the keys ``speed_figures`` adds)."""
    lines = [f"reference_rtf ({result['reference_seconds']:g} s, C++ systems only; min / median):"]
    for airframe, plants in result["reference_rtf"].items():
        lines.append(
            f"  {airframe:10s} "
            + ", ".join(f"{plant} {stats['min']:.2f} / {stats['median']:.2f}" for plant, stats in plants.items())
        )
    # The targets are ratios to the reference of the same run (issue 19): they travel between machines.
    lines.append(
        f"mission_over_reference {result['mission_over_reference']:.3f} (discrete 1 ms; target ≥ 0.2), "
        f"hover_over_reference {result['hover_over_reference']:.3f} (target ≥ 2), coupling full "
        f"{result['hover_coupling_full_over_reference']:.3f} (continuous RK2 1 ms); the hover's default "
        f"integrator within {result['hover_accuracy']['max_position_dev_m']:.1e} m, "
        f"{result['hover_accuracy']['max_attitude_dev_rad']:.1e} rad of RK5 1e-10 over "
        f"{result['hover_accuracy']['horizon_s']:g} s after a step"
    )
    crossing = result["python_crossing"]
    lines.append(
        f"a 1 kHz Python callback reading one input costs {crossing['crossing_us']:.1f} µs a step (the reference "
        f"step {crossing['reference_step_us']:.0f} µs); the mission's {crossing['mission_callbacks_per_step']:.1f} "
        f"callbacks a step alone hold mission_over_reference at ≤ {crossing['mission_floor_over_reference']:.2f}"
    )
    replay = result["replay"]
    lines.append(
        f"replay_overhead {100 * replay['replay_overhead']:+.1f} % over {replay['horizon_s']:g} s "
        f"(wall {replay['wall_s_without']['median']:.2f} s without, {replay['wall_s_with']['median']:.2f} s "
        f"with; publishing {replay['publish_s']['median']:.2f} s; target ≤ 10 %)"
    )
    study = result.get("hover_integrators")
    if study is not None:
        lines.append(
            f"hover integrators ({study['horizon_s']:g} s after a {study['position_step_m']} m step; "
            f"reference RK5 at {study['reference']['accuracy']:g}, rtf {study['reference']['rtf']:.2f}):"
        )
        lines.append(f"  {'case':34s} {'rtf':>8s} {'/ref':>7s} {'max |Δp| m':>11s} {'max |Δrpy| rad':>15s}")
        for name, case in study["cases"].items():
            lines.append(
                f"  {name:34s} {case['rtf']:8.2f} {case.get('over_reference', float('nan')):7.3f} "
                f"{case['max_position_dev_m']:11.1e} {case['max_attitude_dev_rad']:15.1e}"
                + ("  diverged" if case["diverged"] else "")
            )
    soak_figures = result.get("soak")
    if soak_figures is not None:
        lines.append(format_soak(soak_figures))
    return lines


def format_soak(figures: dict) -> str:
    """One paragraph of the soak's figures and bounds."""
    bounds = figures["bounds"]
    return (
        f"soak {figures['duration_s']:g} s ({figures['scenario']}; rtf {figures['rtf']:.2f}): "
        f"max |Δp| {figures['max_position_dev_m']:.3f} m (≤ {bounds['max_position_dev_m']:g}), "
        f"max |Δrpy| {figures['max_attitude_dev_rad']:.3f} rad (≤ {bounds['max_attitude_dev_rad']:.3f}), "
        f"arm {figures['max_arm_joint_dev_rad']:.4f} rad (≤ {bounds['max_arm_joint_dev_rad']:g}), "
        f"RSS growth minute 1 → end {figures['rss_growth_mb']:+.1f} MB (≤ {bounds['rss_growth_mb']:g}): "
        f"{'bounded' if figures['bounded'] else 'NOT bounded'}; max |Δp| per minute "
        + ", ".join(f"{d:.2f}" for d in figures["max_position_dev_per_minute_m"])
        + " m; "
        f"{figures['determinism_s']:g} s logs "
        f"{'bit-identical' if figures['bit_identical'] else 'DIFFER'} here, in a fresh process and on a "
        f"2-worker pool"
    )
