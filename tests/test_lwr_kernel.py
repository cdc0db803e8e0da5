"""The LWR kernel (the impedance law's kinematics and law as array code) against Drake's
plant, and its compiled float path against its Python (AutoDiff) path."""

import numpy as np
import pytest
from conftest import scenario_for
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.multibody.tree import JacobianWrtVariable

from aerial_manip.control import lwr_kernel as kernel
from aerial_manip.control.nominal import NominalModel
from aerial_manip.physics.plant import make_nominal_plant


def _random_state(rng):
    fuselage = np.concatenate(
        [rng.uniform(-0.4, 0.4, 3), rng.uniform(-3, 3, 3), rng.uniform(-0.5, 0.5, 3), rng.uniform(-1, 1, 3)]
    )
    return fuselage, rng.uniform(-1.5, 1.5, 7), rng.uniform(-1, 1, 7)


@pytest.fixture(params=["main_tail", "flettner"])
def plant_and_chain(request):
    scenario = scenario_for(request.param, arm={"payload": {"mass_kg": 1.5, "p_com_m": [0.0, 0.01, 0.05]}})
    am = make_nominal_plant(scenario)
    return scenario, am, kernel.ChainModel.from_plant(am)


def test_chain_kinematics_are_the_plants(plant_and_chain):
    scenario, am, chain = plant_and_chain
    plant = am.plant
    context = plant.CreateDefaultContext()
    W = plant.world_frame()
    arm_v = [joint.velocity_start() for joint in am.arm_joints]
    elbow = am.arm_bodies[kernel.ELBOW_LINK].body_frame()
    rng = np.random.default_rng(1)
    for _ in range(5):
        fuselage, q, v = _random_state(rng)
        plant.SetPositionsAndVelocities(context, am.airframe, fuselage)
        plant.SetPositionsAndVelocities(context, am.arm, np.r_[q, v])
        R_links, p_links, z, o, R_WE, p_WE, r_cog, J_cog, com_W, masses = kernel.COMPILED["chain_kinematics"](
            *chain.arrays(), fuselage, q
        )
        X_WE = plant.CalcRelativeTransform(context, W, am.frame_E)
        np.testing.assert_allclose(p_WE, X_WE.translation(), rtol=0, atol=1e-12)
        np.testing.assert_allclose(R_WE, X_WE.rotation().matrix(), rtol=0, atol=1e-12)
        for k, body in enumerate(am.arm_bodies):
            X = plant.EvalBodyPoseInWorld(context, body)
            np.testing.assert_allclose(p_links[k], X.translation(), rtol=0, atol=1e-12)
            np.testing.assert_allclose(R_links[k], X.rotation().matrix(), rtol=0, atol=1e-12)
        np.testing.assert_allclose(r_cog, am.arm_cog_W(context), rtol=0, atol=1e-12)
        J_cog_drake = plant.CalcJacobianCenterOfMassTranslationalVelocity(
            context, am.arm_and_gripper_instances(), JacobianWrtVariable.kV, W, W
        )[:, arm_v]
        np.testing.assert_allclose(J_cog, J_cog_drake, rtol=0, atol=1e-12)
        J_E = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, am.frame_E, np.zeros(3), W, W)
        np.testing.assert_allclose(
            kernel.COMPILED["point_jacobian"](z, o, p_WE, 7, 0.0), J_E[3:6][:, arm_v], rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(z.T, J_E[0:3][:, arm_v], rtol=0, atol=1e-12)
        J_4 = plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, elbow, np.zeros(3), W, W)
        np.testing.assert_allclose(
            kernel.COMPILED["point_jacobian"](z, o, p_links[kernel.ELBOW_LINK], kernel.ELBOW_LINK, 0.0),
            J_4[:, arm_v],
            rtol=0,
            atol=1e-12,
        )
        nominal = NominalModel(scenario)
        nominal.set_state(fuselage, np.r_[q, v])
        np.testing.assert_allclose(
            kernel.COMPILED["gravity_compensation"](z, o, com_W, masses, scenario.gravity_m_s2, 0.0),
            nominal.arm_gravity_compensation(),
            rtol=0,
            atol=1e-10,
        )
    assert chain.arm_mass == pytest.approx(plant.CalcTotalMass(context, am.arm_and_gripper_instances()), abs=1e-12)


def _law_inputs(rng, chain, yaw_mode):
    parameters = np.zeros(kernel.N_PARAMETERS)
    parameters[kernel.P_K : kernel.P_K + 6] = [800, 800, 800, 60, 60, 60]
    parameters[kernel.P_D : kernel.P_D + 6] = [60, 60, 60, 4, 4, 4]
    parameters[[kernel.P_COG_K, kernel.P_COG_C, kernel.P_NS_DAMPING, kernel.P_LIMIT_K, kernel.P_PINV]] = [
        800,
        40,
        4,
        100,
        0.01,
    ]
    parameters[kernel.P_WALL_ON], parameters[kernel.P_WALL_OFFSET] = 1.0, 0.2
    parameters[kernel.P_WALL_K], parameters[kernel.P_WALL_C] = 20000.0, 400.0
    parameters[kernel.P_WALL_N : kernel.P_WALL_N + 3] = [0.0, 0.0, 1.0]
    parameters[kernel.P_PLANE_N : kernel.P_PLANE_N + 3] = [0.0, 1.0, 0.0]
    parameters[kernel.P_YAW_MODE] = 1.0 if yaw_mode else 0.0
    parameters[kernel.P_YAW_HOME_K], parameters[kernel.P_GRAVITY] = 0.5, 9.81
    parameters[kernel.P_Q_LOW : kernel.P_Q_LOW + 7] = -1.0  # some joints beyond: the limit springs act
    parameters[kernel.P_Q_HIGH : kernel.P_Q_HIGH + 7] = 1.0
    parameters[kernel.P_TAU_LIMIT : kernel.P_TAU_LIMIT + 7] = 30.0  # some torques clipped
    fuselage, q, v = _random_state(rng)
    R_d = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    R_d *= np.sign(np.linalg.det(R_d))
    return parameters, fuselage, np.r_[q, v], rng.normal(size=3), R_d, rng.normal(size=3), rng.normal(size=3), 0.3


@pytest.mark.parametrize("yaw_mode", [False, True])
def test_compiled_law_equals_the_python_law(plant_and_chain, yaw_mode):
    _, _, chain = plant_and_chain
    rng = np.random.default_rng(2)
    for _ in range(4):
        inputs = _law_inputs(rng, chain, yaw_mode)
        compiled = kernel.COMPILED["impedance_law"](*chain.arrays(), *inputs)
        python = kernel.impedance_law(*chain.arrays(), *inputs)
        for a, b in zip(compiled, python):
            np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-11, atol=1e-9)
        assert np.any(np.abs(compiled[0]) == 30.0)  # the clip engaged: both branches compared


def test_autodiff_law_gives_the_values_and_the_derivatives(plant_and_chain):
    _, _, chain = plant_and_chain
    rng = np.random.default_rng(3)
    parameters, fuselage, arm, p_d, R_d, v_d, w_d, home = _law_inputs(rng, chain, False)
    parameters[kernel.P_TAU_LIMIT : kernel.P_TAU_LIMIT + 7] = 1e4  # smooth: no clip, so finite differences hold
    parameters[kernel.P_Q_LOW : kernel.P_Q_LOW + 7], parameters[kernel.P_Q_HIGH : kernel.P_Q_HIGH + 7] = -3.0, 3.0
    x = np.r_[fuselage, arm]
    ad = InitializeAutoDiff(x).ravel()
    result = kernel.impedance_law(*chain.arrays(), parameters, ad[0:12], ad[12:26], p_d, R_d, v_d, w_d, home)
    total_ad = np.array(result[0])
    total = kernel.COMPILED["impedance_law"](*chain.arrays(), parameters, fuselage, arm, p_d, R_d, v_d, w_d, home)[0]
    np.testing.assert_allclose(ExtractValue(total_ad).ravel(), total, rtol=1e-12, atol=1e-10)
    gradient = ExtractGradient(total_ad)
    h = 1e-6
    for j in rng.choice(len(x), size=6, replace=False):
        step = np.zeros(len(x))
        step[j] = h
        plus = kernel.COMPILED["impedance_law"](
            *chain.arrays(), parameters, *np.split(x + step, [12]), p_d, R_d, v_d, w_d, home
        )[0]
        minus = kernel.COMPILED["impedance_law"](
            *chain.arrays(), parameters, *np.split(x - step, [12]), p_d, R_d, v_d, w_d, home
        )[0]
        np.testing.assert_allclose(gradient[:, j], (plus - minus) / (2 * h), rtol=1e-5, atol=1e-4)
    assert isinstance(result[0][0], AutoDiffXd)
