"""Figures (matplotlib, Agg): each readable on its own, with units and a title."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

# Figures without pyplot: no backend is chosen or changed (notebooks keep theirs).
from matplotlib.figure import Figure
from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

from aerial_manip.core.frames import body_rates_series
from aerial_manip.studies.energy import relative_drift

AXES = ("x", "y", "z")


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def plot_hover(run, target, out: Path, title: str) -> list[Path]:
    """Position, attitude and fuselage angular rates of a hover run."""
    out = Path(out)
    t = run.time
    s = run.fuselage_state
    paths = []
    fig = Figure(figsize=(8, 4))
    ax = fig.subplots()
    for i, name in enumerate(AXES):
        ax.plot(t, s[:, 3 + i], label=f"{name} (m)")
        ax.axhline(target[i], color=f"C{i}", ls=":", lw=1)
    ax.set(xlabel="time (s)", ylabel="fuselage position in W (m)", title=f"{title}: position (dotted: target)")
    ax.legend(), ax.grid(True, alpha=0.3)
    paths.append(_save(fig, out / "position.png"))
    fig = Figure(figsize=(8, 4))
    ax = fig.subplots()
    for i, name in enumerate(("roll", "pitch", "yaw")):
        ax.plot(t, np.degrees(s[:, i]), label=name)
    ax.set(xlabel="time (s)", ylabel="attitude (deg)", title=f"{title}: fuselage attitude")
    ax.legend(), ax.grid(True, alpha=0.3)
    paths.append(_save(fig, out / "attitude.png"))
    fig = Figure(figsize=(8, 4))
    ax = fig.subplots()
    rates = run.body_rates
    for i, name in enumerate(("p (roll rate)", "q (pitch rate)", "r (yaw rate)")):
        ax.plot(t, np.degrees(rates[:, i]), label=name)
    ax.set(xlabel="time (s)", ylabel="angular rate in H (deg/s)", title=f"{title}: fuselage angular rates")
    ax.legend(), ax.grid(True, alpha=0.3)
    paths.append(_save(fig, out / "angular_rates.png"))
    return paths


def plot_eigenvalues(eigenvalues, out: Path, title: str) -> Path:
    """The closed loop's eigenvalues in the complex plane."""
    eigenvalues = np.asarray(eigenvalues)
    fig = Figure(figsize=(6, 5))
    ax = fig.subplots()
    ax.scatter(eigenvalues.real, eigenvalues.imag, marker="x")
    ax.axvline(0, color="k", lw=0.8)
    ax.set(xlabel="Re λ (1/s)", ylabel="Im λ (rad/s)", title=title)
    ax.set_xscale("symlog", linthresh=1.0)
    ax.grid(True, alpha=0.3)
    return _save(fig, Path(out))


def plot_sweep(result: dict, out: Path) -> Path:
    """Max real eigenvalue against the swept parameter (stability map in one dimension)."""
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    ax.plot(result["values"], result["max_real_part"], marker=".")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set(
        xlabel=result["parameter"],
        ylabel="max Re λ (1/s)",
        title=f"hover stability vs {result['parameter']} (below 0: stable)",
    )
    ax.grid(True, alpha=0.3)
    return _save(fig, Path(out))


def plot_root_locus(values, eigenvalue_sets, out: Path, parameter: str) -> Path:
    """Eigenvalues coloured by the swept parameter (root-locus style)."""
    fig = Figure(figsize=(7, 5))
    ax = fig.subplots()
    values = np.asarray(values, float)
    for value, eigenvalues in zip(values, eigenvalue_sets):
        eigenvalues = np.asarray(eigenvalues)
        slow = eigenvalues[np.abs(eigenvalues) < 20.0]
        ax.scatter(
            slow.real, slow.imag, s=6, c=np.full(len(slow), value), cmap="viridis", vmin=values.min(), vmax=values.max()
        )
    ax.axvline(0, color="k", lw=0.8)
    ax.set(xlabel="Re λ (1/s)", ylabel="Im λ (rad/s)", title=f"hover eigenvalues (|λ| < 20) vs {parameter}")
    fig.colorbar(ax.collections[0], ax=ax, label=parameter)
    ax.grid(True, alpha=0.3)
    return _save(fig, Path(out))


def plot_robustness(summary: dict, out: Path) -> Path:
    """Per arm control and case, every sample's followed fuselage-mode damping ratio
    (free, pole; hollow: the least-damped mode of any kind) or peak attitude error (swing)
    per variant and error level, with the damping threshold."""
    panels = [
        (arm, case)
        for arm in summary["arm_control"]
        for case in summary["cases"]
        if any(case in per_arm.get(arm, {}) for per_arm in summary["variants"].values())
    ]
    fig = Figure(figsize=(4.5 * len(panels), 4))
    axes = np.atleast_1d(fig.subplots(1, len(panels)))
    levels = [f"{level:g}" for level in summary["levels"]]
    titles = dict(free="(a) free hover", pole="(b) holding the jammed pole", swing="(c) arm swing")
    for ax, (arm, case) in zip(axes, panels):
        for i, (variant, per_arm) in enumerate(summary["variants"].items()):
            for j, level in enumerate(levels):
                samples = per_arm[arm][case][level]["samples"]
                x = j + 0.2 * (i - 1)
                if case == "swing":
                    values = [s["peak_attitude_error_deg"] for s in samples if s["peak_attitude_error_deg"] is not None]
                    ax.scatter(np.full(len(values), x), values, s=10, color=f"C{i}", label=variant if j == 0 else None)
                    continue
                followed = [s["fuselage_mode_damping"] for s in samples if s["fuselage_mode_damping"] is not None]
                least = [s["min_damping"] for s in samples if s["min_damping"] is not None]
                ax.scatter(
                    np.full(len(followed), x),
                    followed,
                    s=12,
                    color=f"C{i}",
                    label=f"{variant}: fuselage mode" if j == 0 else None,
                )
                ax.scatter(
                    np.full(len(least), x + 0.05),
                    least,
                    s=12,
                    facecolors="none",
                    edgecolors=f"C{i}",
                    label=f"{variant}: least damped" if j == 0 else None,
                )
        if case != "swing":
            ax.axhline(summary["damping_threshold"], color="k", lw=0.8, ls="--", label="threshold")
        ax.set_xticks(range(len(levels)), [f"±{float(level) * 100:g} %" for level in levels])
        ax.set(
            xlabel="parameter error",
            title=f"{titles[case]}, arm {arm}",
            ylabel="peak attitude error (°)" if case == "swing" else "damping ratio ζ",
        )
        ax.legend(fontsize=7), ax.grid(True, alpha=0.3)
    return _save(fig, Path(out))


_PHASE_COLORS = {
    "navigate": "0.85",
    "tracking_on": "C9",
    "approach": "C0",
    "hover_close": "C8",
    "grasp": "C2",
    "pull": "C3",
    "retreat": "C4",
    "done": "0.6",
    "abort": "k",
}


def _shade_phases(ax, phases, wall_contacts=()):
    """Every phase shaded and named; wall contact marked (hatched band, red)."""
    for phase in phases:
        color = _PHASE_COLORS.get(phase["name"], "0.5")
        ax.axvspan(phase["t_start"], phase["t_end"], color=color, alpha=0.07, lw=0)
        ax.text(
            phase["t_start"],
            1.0,
            phase["name"],
            transform=ax.get_xaxis_transform(),
            fontsize=7,
            va="top",
            rotation=90,
            color=color,
        )
    for i, (start, end) in enumerate(wall_contacts):
        ax.axvspan(
            start,
            max(end, start + 0.01),
            facecolor="none",
            edgecolor="r",
            hatch="///",
            lw=0.5,
            label="wall contact" if i == 0 else None,
        )


def plot_mission(logs, p_mE, p_mCoG, summary: dict, out: Path) -> list[Path]:
    """The paper's Figs. 6–10 for a simulated mission, phases shaded, wall contact marked.

    Figs. 6–9 show the truth (the plant's states); Fig. 10 the filtered fuselage rates (the
    navigation filter's estimate, as the paper shows), the raw gyro faintly behind."""
    out = Path(out)
    t = logs["time"]
    phases, contacts = summary["phases"], summary.get("wall_contact_intervals_s", [])
    paths = []

    def figure(name, title, ylabel, series, labels, time=t, faint=None):
        fig = Figure(figsize=(10, 4.2))
        ax = fig.subplots()
        if faint is not None:
            for i, values in enumerate(faint):
                ax.plot(time, values, lw=0.5, alpha=0.25, color=f"C{i}")
        for i, (values, label) in enumerate(zip(series, labels)):
            ax.plot(time, values, label=label, lw=1, color=f"C{i}")
        _shade_phases(ax, phases, contacts)
        ax.set(xlabel="time (s)", ylabel=ylabel, title=title)
        ax.legend(fontsize=7, ncol=min(len(labels) + 1, 8), loc="lower left"), ax.grid(True, alpha=0.3)
        paths.append(_save(fig, out / name))

    figure(
        "fig6_end_effector.png",
        "Fig. 6: end-effector position in the manipulator-base frame m (true)",
        "p_mE (m)",
        p_mE.T,
        ["x_m", "y_m", "z_m"],
    )
    figure(
        "fig7_cog.png",
        "Fig. 7: arm centre of gravity in the manipulator-base frame m (true)",
        "p_mCoG (m)",
        p_mCoG.T,
        ["x_m", "y_m", "z_m"],
    )
    figure(
        "fig8_joint_torques.png",
        "Fig. 8: LWR joint torques",
        "τ (N m)",
        logs["arm_torque"].T,
        [f"joint {i}" for i in range(1, 8)],
        time=logs["arm_torque_time"],
    )
    figure(
        "fig9_joint_velocities.png",
        "Fig. 9: LWR joint velocities (true)",
        "q̇ (rad/s)",
        logs["arm_state"][:, 7:].T,
        [f"joint {i}" for i in range(1, 8)],
    )
    rates = body_rates_series(logs["fuselage_estimated"])
    figure(
        "fig10_angular_rates.png",
        "Fig. 10: fuselage angular rates in H, filtered (navigation filter); faint: raw gyro",
        "rate (deg/s)",
        np.degrees(rates).T,
        ["p (x_H)", "q (y_H)", "r (z_H)"],
        faint=np.degrees(logs["gyro"]).T,
    )
    return paths


def plot_stability_map(result: dict, out: Path) -> Path:
    """Max Re λ over two parameters; the contour at 0 is the stability boundary."""
    fig = Figure(figsize=(7, 5))
    ax = fig.subplots()
    x, y = np.asarray(result["values_x"]), np.asarray(result["values_y"])
    z = np.asarray(result["max_real_part"], float)
    mesh = ax.pcolormesh(x, y, z, shading="nearest", cmap="coolwarm", vmin=-abs(z).max(), vmax=abs(z).max())
    if z.min() < 0 < z.max():
        ax.contour(x, y, z, levels=[0.0], colors="k")
    fig.colorbar(mesh, ax=ax, label="max Re λ (1/s)")
    ax.set(xlabel=result["parameter_x"], ylabel=result["parameter_y"], title="hover stability map (black: Re λ = 0)")
    return _save(fig, Path(out))


def plot_energy_study(result: dict[str, Any], out_dir) -> list[Path]:
    """Writes into ``out_dir`` (created):

    * ``energy_H.png``: H(t) of every k_v, one row of panels per model
      (paper's / exact equations), one column per v_max, the eq. (10) bound
      and the model's linear stability limit in the legend title;
    * ``energy_map.png``: growth ratio max|H|(2nd half) / max|H|(1st half),
      relative drift of H, residual speed and max real part against
      k_v / bound, a colour per v_max and a line style per model, with the
      bound (k_v / bound = 1), the two thresholds of the bounded criterion
      and the linear stability limit of each model and v_max (runs that are
      not bounded crossed out; a model whose H is identically zero has no
      growth or drift to draw, which the panels say).

    Uses matplotlib's object API (no pyplot, no backend switch)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    models, v_maxes, bounds = result["models"], result["v_max"], result["kv_bound"]
    limits = result["stability_limit_k_v"]
    paths = []

    fig = Figure(figsize=(6.0 * len(v_maxes), 4.5 * len(models)))
    grid = fig.subplots(len(models), len(v_maxes), squeeze=False)
    for row, model in zip(grid, models):
        for ax, v_max, bound in zip(row, v_maxes, bounds):
            runs = [r for r in result["runs"] if r["model"] == model and r["v_max"] == v_max]
            for run in runs:
                note = "" if run["linearly_stable"] else ", unstable at hover"
                if run["diverged"]:
                    note += ", diverged"
                ax.plot(
                    run["time"],
                    run["energy"],
                    lw=1.2,
                    label=(f"k_v = {run['k_v']:.3g} 1/s ({run['k_v_over_bound']:.2g}x bound{note})"),
                )
            ax.axhline(0.0, color="k", lw=0.6)
            if runs and all(np.all(run["energy"] == 0.0) for run in runs):
                ax.text(0.02, 0.9, "H ≡ 0 in every run", transform=ax.transAxes)
            ax.set(
                xlabel="time (s)",
                ylabel="H = ∫ F_int v_x dt (J)",
                title=f"{model} equations: H, v_x(0) = v_max = {v_max:g} m/s",
            )
            ax.legend(
                fontsize=7,
                title_fontsize=8,
                title=(f"eq. (10) bound: k_v < {bound:.3g} 1/s; stable for k_v < {limits[model]:.4g} 1/s"),
            )
            ax.grid(True, alpha=0.3)
    fig.tight_layout()
    paths.append(out / "energy_H.png")
    fig.savefig(paths[-1], dpi=120)
    paths.append(_plot_energy_map(result, out / "energy_map.png"))
    return paths


# Line style and marker of each model in the energy map.
_MODEL_STYLE = {"paper": ("-", "o"), "exact": ("--", "s")}


def _plot_energy_map(result, path: Path) -> Path:
    """The energy study's map against k_v / bound (see plot_energy_study)."""
    models, v_maxes, bounds = result["models"], result["v_max"], result["kv_bound"]
    limits = result["stability_limit_k_v"]
    fig = Figure(figsize=(13.0, 9.0))
    (ax_growth, ax_drift), (ax_speed, ax_real) = fig.subplots(2, 2)
    panels = (
        (ax_growth, lambda r: r["growth_ratio"]),
        (ax_drift, relative_drift),
        (ax_speed, lambda r: r["residual_speed"]),
        (ax_real, lambda r: r["max_real_part"]),
    )
    zero_H = []
    for model in models:
        line, marker = _MODEL_STYLE[model]
        for i, (v_max, bound) in enumerate(zip(v_maxes, bounds)):
            runs = [r for r in result["runs"] if r["model"] == model and r["v_max"] == v_max]
            if runs and all(r["max_abs_H_first_half"] == 0.0 and r["max_abs_H_second_half"] == 0.0 for r in runs):
                zero_H.append(f"{model}, v_max = {v_max:g} m/s")
            x = [r["k_v_over_bound"] for r in runs]
            color = f"C{i}"
            for ax, value in panels:
                ax.plot(
                    x,
                    [value(r) for r in runs],
                    ls=line,
                    marker=marker,
                    color=color,
                    label=f"{model}, v_max = {v_max:g} m/s",
                )
                for r in runs:
                    if not r["bounded"]:
                        ax.plot(r["k_v_over_bound"], value(r), "x", color="k", ms=9)
                limit = limits[model]
                if math.isfinite(limit):
                    ax.axvline(
                        limit / bound,
                        color=color,
                        ls=line,
                        lw=1,
                        label=(f"{model}: linear stability limit ({limit:.4g} 1/s = {limit / bound:.2g}x bound)"),
                    )
    if zero_H:
        for ax in (ax_growth, ax_drift):
            ax.text(
                0.02,
                0.02,
                "H ≡ 0 (nothing to draw): " + "; ".join(zero_H),
                transform=ax.transAxes,
                fontsize=7,
                va="bottom",
            )
    config = result["config"]
    growth_threshold = ax_growth.axhline(
        config["bounded_ratio"], color="k", ls=":", lw=1, label=f"bounded: below {config['bounded_ratio']:g}"
    )
    ax_growth.set(yscale="log", ylabel="max|H| 2nd half / max|H| 1st half", title="growth of |H| (x: not bounded)")
    drift_threshold = ax_drift.axhline(
        config["drift_fraction"], color="k", ls=":", lw=1, label=f"bounded: below {config['drift_fraction']:g}"
    )
    ax_drift.set(ylabel="|drift of mean H, 3rd to 4th quarter| / max|H| 1st half", title="drift of H (x: not bounded)")
    ax_drift.set_yscale("symlog", linthresh=1e-3)
    ax_speed.set(ylabel="max |v_x| over last quarter (m/s)", title="residual speed (> 0: no return to hover)")
    ax_speed.set_yscale("symlog", linthresh=1e-3)
    ax_real.axhline(0.0, color="k", lw=0.8)
    ax_real.set(ylabel="max Re λ at hover (1/s)", title="linear stability at hover (no v_max in it)")
    for ax in (ax_drift, ax_speed):
        ax.set_ylim(bottom=0.0)
    for ax, _ in panels:
        ax.axvline(1.0, color="r", lw=1.2, label="eq. (10) bound")
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("k_v / (g / (v_max √2))")
        ax.grid(True, alpha=0.3, which="both")
    # One full legend (models, v_max, limits, the bound); the others name their threshold.
    ax_real.legend(fontsize=7)
    ax_growth.legend(handles=[growth_threshold], fontsize=7, loc="upper left")
    ax_drift.legend(handles=[drift_threshold], fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def plot_campaign(rows: list[dict], summary: dict, path: Path) -> Path:
    """A campaign at a glance: each variant's success rate with its Wilson 95 % interval,
    and the distributions over the runs of the figures of ``summary`` (histograms per
    variant)."""
    variants = list(summary["variants"])
    figures = list(next(iter(summary["variants"].values()))["figures"])
    # The rates, a histogram per figure, the outcomes' text.
    columns = math.ceil((len(figures) + 2) / 2)
    fig = Figure(figsize=(4 * columns, 6.5))
    axes = fig.subplots(2, columns).ravel()
    ax = axes[0]
    rates = [summary["variants"][v]["success_rate"] or 0.0 for v in variants]
    low = [rate - (summary["variants"][v]["success_rate_wilson95"][0] or 0.0) for v, rate in zip(variants, rates)]
    high = [(summary["variants"][v]["success_rate_wilson95"][1] or 0.0) - rate for v, rate in zip(variants, rates)]
    ax.bar(range(len(variants)), rates, yerr=[low, high], capsize=4, color=[f"C{i}" for i in range(len(variants))])
    ax.set_xticks(range(len(variants)), variants, rotation=20)
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("success rate (Wilson 95 %)")
    ax.set_title(f"{summary['runs_per_variant']} runs per variant")
    for ax, figure in zip(axes[1:], figures):
        for i, variant in enumerate(variants):
            values = [row[figure] for row in rows if row["variant"] == variant and row[figure] is not None]
            if values:
                ax.hist(values, bins=max(5, min(30, len(values) // 3)), alpha=0.5, color=f"C{i}", label=variant)
        ax.set_xlabel(figure)
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
    if axes[1].get_legend_handles_labels()[0]:  # no legend where no run has the first figure
        axes[1].legend(fontsize=8)
    for ax in axes[1 + len(figures) :]:
        ax.axis("off")
    outcome_lines = [
        f"{variant}: "
        + ", ".join(f"{name} ×{count}" for name, count in summary["variants"][variant]["outcomes"].items())
        for variant in variants
    ]
    axes[-1].text(0.0, 1.0, "\n".join(outcome_lines), va="top", fontsize=7, wrap=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return Path(path)


def plot_nees(study, path: Path) -> Path:
    """The run-averaged NEES ε̄(t) of each block (studies.navigation) with its χ² interval."""
    fig = Figure(figsize=(9, 7))
    names = list(study.average_nees)
    for i, name in enumerate(names):
        ax = fig.add_subplot(len(names), 1, i + 1)
        low, high = study.intervals[name]
        ax.plot(study.time, study.average_nees[name], lw=1.0, label="average NEES")
        ax.axhspan(low, high, color="tab:green", alpha=0.2, label=f"{study.config.confidence:.0%} interval")
        ax.axhline(study.dimensions[name], color="k", lw=0.6, ls="--")
        ax.set_ylabel(f"{name} (n={study.dimensions[name]})")
        ax.set_yscale("log")
        if i == 0:
            ax.set_title(f"Navigation filter consistency: average NEES of {study.config.runs} runs")
            ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel("time (s)")
    return _save(fig, path)
