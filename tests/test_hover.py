"""The hovering closed loop: trim, stability, step response, the 90° phase shift, C."""

import json
import struct
from xml.etree import ElementTree

import numpy as np
import pytest
from conftest import scenario_for
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.multibody.tree import JacobianWrtVariable

from aerial_manip.core.config import Scenario
from aerial_manip.core.frames import rotation_WH
from aerial_manip.loops.hover.diagram import make_hover_diagram
from aerial_manip.loops.hover.simulate import simulate_hover
from aerial_manip.loops.hover.trim import linearize_hover, trim_and_linearize, trim_hover
from aerial_manip.report.hover import write_hover_study
from aerial_manip.studies.hover_study import cross_coupling_ratio, hover_study, step_metrics


def _trimmed(airframe="main_tail", **control):
    scenario = scenario_for(airframe, helicopter_control=control) if control else scenario_for(airframe)
    hover = make_hover_diagram(scenario)
    return hover, trim_hover(hover)


@pytest.mark.parametrize("decoupling, compensator", [("none", False), ("D", False), ("D", True), ("D_tilde", False)])
def test_trim_is_an_exact_equilibrium_and_asymptotically_stable(airframe_name, decoupling, compensator):
    hover, trim = _trimmed(airframe_name, decoupling=decoupling, compensator=compensator)
    assert trim.residual <= 1e-9
    assert trim.limits_binding == []  # the rotor's thrust and hub-torque limits are not reached
    linear, names = linearize_hover(hover, trim)
    assert len(names) == linear.A().shape[0] == 30
    eigenvalues = np.linalg.eigvals(linear.A())
    assert eigenvalues.real.max() < -0.1, eigenvalues.real.max()
    assert hover.diagram.ToAutoDiffXdMaybe() is not None


def test_compensator_and_d_tilde_remove_the_arm_cog_offset():
    """Without C, the bent arm's CoG torque costs a steady position error (about 0.1 m)."""
    offsets = {}
    for key, control in {"D": {}, "D+C": {"compensator": True}, "D_tilde": {"decoupling": "D_tilde"}}.items():
        hover, trim = _trimmed(**control)
        offsets[key] = np.linalg.norm(hover.fuselage_state(trim.context)[3:6])
    assert offsets["D"] > 0.05, offsets
    assert offsets["D+C"] < 1e-9 and offsets["D_tilde"] < 1e-9, offsets


def test_two_metre_step_settles():
    """Documented: main–tail, D, default gains: settles (2 %) within 7 s, overshoot below 5 %."""
    hover, trim = _trimmed()
    start = hover.fuselage_state(trim.context)[3:6]
    target = start + [2.0, 0.0, 0.0]
    run = simulate_hover(hover, trim.context, 10.0, position_target=target)
    assert run.divergence is None
    metrics = step_metrics(run.time, run.fuselage_state[:, 3:6], target)
    assert metrics["settling_time_s"] is not None and metrics["settling_time_s"] < 7.0, metrics
    assert metrics["overshoot_percent"] < 5.0, metrics
    assert np.degrees(np.abs(run.fuselage_state[:, :2]).max()) < 15.0


def test_ninety_degree_phase_shift_without_decoupling():
    """A roll step on the spinning main rotor mostly makes pitch rate; D removes it. The
    roll steps integrated at accuracy 1e-3 (the ratio's default 1e-6 costs 4× as much):
    measured 1.5146, 0.07097, 6.52e-4, 6.01e-4 against 1.5138, 0.07098, 6.52e-4, 6.01e-4
    at 1e-6, far inside the margins below."""
    ratios = {}
    for airframe in ("main_tail", "flettner"):
        for decoupling in ("none", "D"):
            hover, trim = _trimmed(airframe, decoupling=decoupling)
            ratios[airframe, decoupling] = cross_coupling_ratio(hover, trim, accuracy=1e-3)
    assert ratios["main_tail", "none"] > 1.3, ratios
    assert ratios["flettner", "none"] < 0.05 * ratios["main_tail", "none"], ratios
    assert ratios["main_tail", "D"] < 0.1, ratios


@pytest.mark.parametrize("spin", [1, -1])
def test_phase_shift_sign_follows_the_spin_direction(spin):
    scenario = scenario_for("main_tail", helicopter_control={"decoupling": "none"}, rotor={"spin_direction": spin})
    hover = make_hover_diagram(scenario)
    trim = trim_hover(hover)
    opened = make_hover_diagram(scenario, open_attitude_loop=True)
    context = opened.diagram.CreateDefaultContext()
    for name in ("position_target", "yaw_target"):
        opened.diagram.GetInputPort(name).FixValue(context, hover.diagram.GetInputPort(name).Eval(trim.context))
    context.SetContinuousState(trim.context.get_continuous_state_vector().CopyToVector())
    attitude = hover.systems["attitude"]
    u_dot = attitude.desired_angular_acceleration(attitude.GetMyContextFromRoot(trim.context))[0][:2]
    opened.diagram.GetInputPort("angular_acceleration_command").FixValue(context, u_dot + [1.0, 0.0])
    run = simulate_hover(opened, context, 0.05, log_period_s=0.001)
    pitch_rate = run.body_rates[-1, 1]
    # h = spin I Ω ẑ; a roll rate p gives the pitch torque +p h: precession with the spin sign.
    assert np.sign(pitch_rate) == spin and abs(pitch_rate) > 1e-3


def test_compensator_reduces_the_attitude_disturbance_of_a_fast_arm_motion():
    deviations = {}
    for compensator in (False, True):
        hover, trim = _trimmed(compensator=compensator)
        context = trim.context.Clone()
        attitude_trim = hover.fuselage_state(context)[:2].copy()
        plant = hover.am.plant
        plant_context = plant.GetMyContextFromRoot(context)
        q = plant.GetPositions(plant_context, hover.am.arm)
        q[1] += 0.4  # shoulder kicked 23° off; the hold loop swings it back in ~0.3 s
        q[3] -= 0.3
        plant.SetPositions(plant_context, hover.am.arm, q)
        run = simulate_hover(hover, context, 3.0, log_period_s=0.005)
        deviations[compensator] = np.abs(run.fuselage_state[:, :2] - attitude_trim).max()
    ratio = deviations[True] / deviations[False]
    assert ratio < 0.5, f"attitude deviation with C / without C = {ratio:.3f} ({deviations})"


def _png_size(path) -> tuple[int, int]:
    """(width, height) in pixels from a PNG's header (its IHDR chunk)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR", path.name
    return struct.unpack(">II", data[16:24])


def test_hover_study_writes_its_summary(tmp_path):
    scenario = scenario_for("main_tail")
    study = hover_study(scenario, step_m=1.0, duration_s=2.0)
    write_hover_study(study, tmp_path)
    summary, run = study.summary, study.run
    # The file holds the returned summary, value for value (plain JSON types: a tuple or a
    # NumPy number would not compare equal after the round trip).
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    # Its figures are those of its run and its linearisation.
    assert summary["diverged"] is False and summary["divergence"] is None
    assert summary["rotor_limits_binding"] == []  # the nominal hover is inside the rotor's limits
    assert summary["sim_time_s"] == run.time[-1] == pytest.approx(2.0, abs=1e-9)
    assert summary["equilibrium_residual"] <= 1e-9
    assert len(summary["eigenvalues"]) == summary["num_states"] == 30
    assert summary["max_real_part"] == max(real for real, _ in summary["eigenvalues"]) < -0.1
    np.testing.assert_array_equal(study.target, [1.0, 0.0, 0.0])  # the step from the commanded origin
    np.testing.assert_allclose(
        summary["position_error_final_m"], np.linalg.norm(run.fuselage_state[-1, 3:6] - study.target), rtol=1e-12
    )
    metrics = step_metrics(run.time, run.fuselage_state[:, 3:6], study.target)
    assert {k: summary[k] for k in metrics} == metrics
    assert summary["max_joint_torque_Nm"] == np.abs(run.arm_torque).max() > 0
    # The figures: PNGs of the plotted size (8 x 4 in, 6 x 5 in the eigenvalues', at 120 dpi).
    for name in ("position.png", "attitude.png", "angular_rates.png"):
        assert _png_size(tmp_path / name) == (960, 480), name
    assert _png_size(tmp_path / "eigenvalues.png") == (720, 600)
    # The diagram: an SVG document that names every system of the hover diagram.
    svg = ElementTree.parse(tmp_path / "diagram.svg").getroot()
    assert svg.tag == "{http://www.w3.org/2000/svg}svg"
    text = " ".join(t.text or "" for t in svg.iter("{http://www.w3.org/2000/svg}text"))
    names = [system.get_name() for system in study.hover.diagram.GetSystems()]
    assert {"plant", "helicopter.rotor", "helicopter.attitude_controller"} <= set(names)
    assert [n for n in names if n not in text] == []


def test_a_hover_diagram_simulates_more_than_once_and_is_deterministic():
    hover, trim = _trimmed()
    first = simulate_hover(hover, trim.context, 0.5, position_target=[1.0, 0.0, 0.0])
    second = simulate_hover(hover, trim.context, 0.5, position_target=[1.0, 0.0, 0.0])
    np.testing.assert_array_equal(first.fuselage_state, second.fuselage_state)
    assert first.time[-1] == pytest.approx(0.5, abs=1e-9)


def test_a_fixed_step_hover_logs_the_steps_on_its_grid_as_they_are():
    """With fixed 5 ms steps a 10 ms log records every other step: the same samples as a
    5 ms log's every other row (the steps are the same; the grid times and the steps' times
    may differ by an ulp, so the values by ~1e-16 of their size)."""
    hover, trim = _trimmed()
    coarse = simulate_hover(hover, trim.context, 0.5, position_target=[1.0, 0.0, 0.0])
    fine = simulate_hover(hover, trim.context, 0.5, position_target=[1.0, 0.0, 0.0], log_period_s=0.005)
    np.testing.assert_allclose(coarse.time, fine.time[::2], rtol=0, atol=1e-12)
    for name in ("fuselage_state", "arm_state", "ft_wrench", "arm_torque"):
        a, b = getattr(coarse, name), getattr(fine, name)[::2]
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max(), err_msg=name)


def test_contexts_stay_usable_after_a_simulation():
    hover, trim = _trimmed()
    simulate_hover(hover, trim.context, 0.2)
    linear, names = linearize_hover(hover, trim)  # needs GetMyContextFromRoot on its subsystems
    assert len(names) == linear.A().shape[0]


def test_turbulent_hover_trims_as_calm_and_its_loads_enter_the_linearisation():
    """The wind is calm until turbulence.start_s: the trim is the calm one, state for state;
    the loads' slopes there (the rotor's blowback, spring moment and heave damping) change A
    by exactly M⁻¹ J_Vᵀ ∂W/∂v on the plant's velocity rows and the fuselage-velocity columns."""
    calm, calm_trim = _trimmed()
    windy = make_hover_diagram(scenario_for("main_tail", turbulence={"enabled": True}))
    trim = trim_hover(windy)
    assert trim.residual <= 1e-9
    np.testing.assert_allclose(
        trim.context.get_continuous_state_vector().CopyToVector(),
        calm_trim.context.get_continuous_state_vector().CopyToVector(),
        rtol=1e-12,
        atol=1e-12,
    )  # the state holds ~1e3 N lags: atol alone was below their last bit
    (calm_linear, names), (linear, windy_names) = linearize_hover(calm, calm_trim), linearize_hover(windy, trim)
    assert windy_names == names
    delta = linear.A() - calm_linear.A()
    # The loads' wrench about Ho in W per fuselage velocity [w_WH_W; v_WH_W], by AutoDiff
    # (at zero relative air the wrench is zero, so R_WH's own slope does not enter).
    loads = windy.systems["aerodynamic_loads"]
    fuselage = windy.fuselage_state(trim.context)
    lift = loads.GetInputPort("lift").Eval(loads.GetMyContextFromRoot(trim.context))
    autodiff = loads.ToAutoDiffXd()
    ad_context = autodiff.CreateDefaultContext()
    autodiff.GetInputPort("fuselage_state").FixValue(ad_context, InitializeAutoDiff(fuselage).ravel())
    autodiff.GetInputPort("wind_velocity_W").FixValue(ad_context, [AutoDiffXd(0.0, np.zeros(12))] * 3)
    autodiff.GetInputPort("lift").FixValue(ad_context, [AutoDiffXd(lift[0], np.zeros(12))])
    R_WH = rotation_WH(fuselage[:3])
    dW_dv = np.kron(np.eye(2), R_WH) @ ExtractGradient(autodiff.GetOutputPort("wrench_H").Eval(ad_context))[:, 6:]
    am = windy.am
    plant_context = am.plant.GetMyContextFromRoot(trim.context)
    J_V = am.plant.CalcJacobianSpatialVelocity(
        plant_context,
        JacobianWrtVariable.kV,
        am.fuselage.body_frame(),
        np.zeros(3),
        am.plant.world_frame(),
        am.plant.world_frame(),
    )
    expected = np.zeros_like(delta)
    rows = [names.index(f"plant:{v}") for v in am.plant.GetVelocityNames(False)]
    start = am.floating_joint.velocity_start()
    columns = rows[start : start + 6]
    expected[np.ix_(rows, columns)] = np.linalg.solve(am.plant.CalcMassMatrix(plant_context), J_V.T @ dW_dv)
    assert np.abs(expected).max() > 0.1  # the heave damping alone: K_ax / m ≈ 0.36 /s
    np.testing.assert_allclose(delta, expected, rtol=0, atol=1e-9)


def test_turbulent_hover_simulation_moves_the_helicopter_within_bounds():
    """Light turbulence over its own 8.5 m/s headwind (W20 = 15 kt at 10 m; calm until
    0.3 s, faded in over 1 s) moves the trimmed helicopter by the PD loop's answer to the
    mean wind's load, not more; the calm loop stays at its trim. The bounds come from the
    loads at the mean wind (the fuselage in the downwash and the rotor, ~42 N): a PD loop
    (k_p = 1/s², ζ ≈ 0.7, 5 % overshoot) settles at F/(m k_p) ≈ 0.35 m and tilts by
    F/W ≈ 2°; the gusts (σ_u = 1.46 m/s) stay inside twice that. Measured: 0.44 m and 2.96°
    in 2.5 s (over the former 3 m/s mean: 0.16 m, 0.74°). Run at accuracy 1e-4 for speed (a
    long turbulent hover wants the default 1e-6)."""
    scenario = scenario_for("main_tail", turbulence={"enabled": True, "start_s": 0.3, "ramp_s": 1.0})
    hover = make_hover_diagram(scenario)
    trim = trim_hover(hover)
    run = simulate_hover(hover, trim.context, 2.5, accuracy=1e-4)
    assert run.divergence is None and run.time[-1] == pytest.approx(2.5)
    fuselage = hover.fuselage_state(trim.context)
    deviation = run.fuselage_state[:, 3:6] - fuselage[3:6]
    calm = run.time <= 0.3
    assert np.abs(deviation[calm]).max() < 1e-6
    # The mean wind's steady load on the trimmed helicopter, and the PD loop's answer to it.
    loads = hover.systems["aerodynamic_loads"]
    context = loads.CreateDefaultContext()
    lift = loads.GetInputPort("lift").Eval(loads.GetMyContextFromRoot(trim.context))
    loads.GetInputPort("fuselage_state").FixValue(context, fuselage)
    loads.GetInputPort("wind_velocity_W").FixValue(context, scenario.turbulence.mean_wind_W_m_s())
    loads.GetInputPort("lift").FixValue(context, lift)
    force = np.linalg.norm(loads.GetOutputPort("wrench_H").Eval(context)[3:5])
    assert 35.0 < force < 50.0, force
    mass, k_p = 120.0, scenario.helicopter_control.k_p_1_s2
    moved = np.linalg.norm(deviation, axis=1).max()
    assert 0.005 < moved < 2.0 * force / (mass * k_p), (moved, force)
    attitude = np.degrees(np.abs(run.fuselage_state[:, :3] - fuselage[:3]).max())
    assert attitude < 2.0 * np.degrees(force / (mass * 9.81)), (attitude, force)


def test_a_position_integral_adds_the_roots_of_each_axis_characteristic_polynomial():
    """With k_i the position loop of each axis has the integral's extra root. Vertically the
    lift acts at once: s³ + k_v s² + k_p s + k_i. Horizontally the acceleration comes from
    tilting the lift, through the attitude cascade G(s) = K_u K_q / (s² + K_u s + K_u K_q)
    (u̇_d = K_u (K_q (θ_d − θ) − θ̇), block D inverting the dynamics, θ_d = a_d / g):
    s³ (s² + K_u s + K_u K_q) + K_u K_q (k_v s² + k_p s + k_i), whose three slow roots the
    linearised hover has for x and y. Each eigenvalue is assigned to an axis by its
    eigenvector's largest integral-state entry."""
    scenario = Scenario()
    scenario.helicopter_control.k_i_1_s3 = 0.2
    result = trim_and_linearize(make_hover_diagram(scenario))
    assert result.converged
    assert len(result.state_names) == 33
    integral = [i for i, name in enumerate(result.state_names) if "position_controller:integral" in name]
    assert [result.state_names[i].rsplit("_", 1)[1] for i in integral] == ["x", "y", "z"]
    g = scenario.helicopter_control
    vertical = np.roots([1.0, g.k_v_1_s, g.k_p_1_s2, g.k_i_1_s3])
    k_att = g.k_u_1_s * g.k_q_1_s
    quintic = np.polyadd(
        np.polymul([1.0, 0.0, 0.0, 0.0], [1.0, g.k_u_1_s, k_att]), k_att * np.array([g.k_v_1_s, g.k_p_1_s2, g.k_i_1_s3])
    )
    horizontal = sorted(np.roots(quintic), key=abs)[:3]  # the slow three; the other two are the cascade's own
    eigenvalues, vectors = np.linalg.eig(result.linear.A())
    axis_of = np.argmax(np.abs(vectors[integral, :]), axis=0)
    for axis, roots in ((0, horizontal), (1, horizontal), (2, vertical)):
        candidates = np.flatnonzero(axis_of == axis)
        matched = []
        for root in roots:
            nearest = candidates[np.argmin(np.abs(eigenvalues[candidates] - root))]
            # Measured: within 1.1 % of |root| (the rotor's torque lag, the arm and the
            # roll/pitch coupling are left out of both polynomials); 2 % holds that.
            assert abs(eigenvalues[nearest] - root) <= 0.02 * abs(root), ("xyz"[axis], root, eigenvalues[nearest])
            matched.append(nearest)
        assert len(set(matched)) == 3, "xyz"[axis]  # three distinct eigenvalues per axis
    # The two polynomials differ where the test can tell: the horizontal complex pair sits
    # ~16 % of |root| off the vertical one (the tilt's cascade adds damping and speed).
    pair_v, pair_h = (next(r for r in roots if r.imag > 0) for roots in (vertical, horizontal))
    assert abs(pair_h - pair_v) > 0.1 * abs(pair_v)


def test_only_drakes_blow_up_errors_end_a_hover_run_as_a_divergence():
    from aerial_manip.core.safety import divergence_error

    assert divergence_error(RuntimeError("Error control wants to select step smaller than minimum allowed (1e-14)"))
    assert divergence_error(RuntimeError("Detected NaN in applied generalized force input port of plant"))
    # Anything else is a modelling error, which simulate_hover lets propagate.
    assert divergence_error(RuntimeError("InputPort::Eval(): required InputPort[0] is not connected")) is None
