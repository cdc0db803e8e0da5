"""Scenario loading: overlays, unknown keys, wrong types, unphysical values."""

import re

import numpy as np
import pytest

from aerial_manip.core.config import (
    GRIPPER_MASS_KG,
    LWR_RATED_PAYLOAD_KG,
    ConfigError,
    Scenario,
    check_at_least,
    check_in,
    check_int,
    check_sequence,
    load_scenario,
)


def test_empty_overlay_gives_defaults():
    assert load_scenario(data="") == Scenario()


def test_overlay_replaces_only_named_keys():
    scenario = load_scenario(data="airframe: {name: flettner}\narm: {gripper: false}\n")
    assert scenario.airframe.name == "flettner"
    assert scenario.arm.gripper is False
    assert scenario.arm.q0_rad == Scenario().arm.q0_rad
    # The defaults object is not modified by loading.
    assert Scenario().airframe.name == "main_tail"


def test_loads_from_file(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("gravity_m_s2: 9.80665\n")
    assert load_scenario(filename=path).gravity_m_s2 == 9.80665


@pytest.mark.parametrize(
    "text, match",
    [
        ("airframe: {name: quadrotor}", r"airframe\.name: unknown airframe 'quadrotor'"),
        ("airframe: {nme: flettner}", r"airframe\.nme: unknown key"),
        ("wind: 3", r"wind: unknown key"),
        ("arm: {gripper: 3}", r"arm\.gripper: expected true or false"),
        ("gravity_m_s2: strong", r"gravity_m_s2: expected a number"),
        ("gravity_m_s2: -9.81", r"gravity_m_s2: must be finite and >= 0"),
        ("arm: {q0_rad: [0, 0, 0]}", r"arm\.q0_rad: expected 7 values, got 3"),
        ("arm: {q0_rad: [0, 0, 0, .nan, 0, 0, 0]}", r"arm\.q0_rad: values must be finite"),
        ("arm: {payload: {mass_kg: -1.0}}", r"arm\.payload\.mass_kg: must be finite and >= 0, got -1\.0"),
        (
            "airframe: {payload: {mass_kg: 2.0, inertia_kg_m2: [1, 1, -1, 0, 0, 0]}}",
            r"airframe\.payload\.inertia_kg_m2: not positive semi-definite",
        ),
        (
            "airframe: {payload: {mass_kg: 2.0, inertia_kg_m2: [1, 1, 3, 0, 0, 0]}}",
            r"airframe\.payload\.inertia_kg_m2: .*triangle inequality",
        ),
        (
            "arm: {gripper: false, payload: {mass_kg: 1.0, inertia_kg_m2: [1, 1, 1, 0, 0, 0]}}",
            r"arm\.payload: a payload needs the gripper",
        ),
        ("airframe: flettner", r"airframe: expected a mapping"),
        ("arm: {q0_rad: [0, 0, x, 0, 0, 0, 0]}", r"arm\.q0_rad: expected a list of numbers"),
        # 7 kg at the flange less the 1.3 kg gripper: 5.7 kg may be held, 5.8 kg not.
        (
            "arm: {payload: {mass_kg: 5.8}}",
            r"arm\.payload\.mass_kg: 5\.8 kg exceeds the LWR's rated payload.*at most 5\.7 kg",
        ),
        ("coupling: kinematic_yaw", r"coupling: kinematic_yaw uses the helicopter's yaw.*'main_tail' joint 1 lies on"),
        ("airframe: {name: main_tail}\ncoupling: full_yaw", r"coupling: full_yaw uses the helicopter's yaw"),
        (
            "helicopter_control: {decoupling: none, decoupling_rotor_model: lumped}",
            r"helicopter_control\.decoupling_rotor_model: 'lumped' chooses the rotor",
        ),
    ],
)
def test_bad_values_are_rejected_naming_the_field(text, match):
    with pytest.raises(ConfigError, match=match):
        load_scenario(data=text)


def test_the_payload_rating_and_the_yaw_axis_modes_accept_what_they_allow():
    held = load_scenario(data="arm: {payload: {mass_kg: 5.7}}")
    assert held.arm.payload.mass_kg == 5.7
    assert load_scenario(data="airframe: {name: flettner}\ncoupling: kinematic_yaw").coupling == "kinematic_yaw"


def test_the_gripper_mass_of_the_rating_is_the_models():
    from pathlib import Path

    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    sdf = Path(__file__).resolve().parents[1] / "models" / "lwr" / "gripper.sdf"
    Parser(plant).AddModels(str(sdf))
    assert plant.GetBodyByName("gripper_body").default_mass() == GRIPPER_MASS_KG
    assert LWR_RATED_PAYLOAD_KG == 7.0  # kg, the KUKA LBR 4+ rating (models/README.md [KUKA])


def test_malformed_yaml_is_reported_with_the_source(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("airframe: {name: [main_tail\n")
    with pytest.raises(ConfigError, match=r"broken\.yaml: malformed YAML"):
        load_scenario(filename=path)


@pytest.mark.parametrize(
    "check, args, kwargs, message",
    [
        (check_int, ("runs", 0), dict(low=1), "runs: must be an integer >= 1, got 0"),
        (check_int, ("seed", True), dict(low=0), "seed: must be an integer >= 0, got True"),  # a bool is no integer
        (check_int, ("seed", 2.0), {}, "seed: must be an integer, got 2.0"),
        (
            check_in,
            ("k_v_units", "rad/s", ("bound", "1/s")),
            {},
            "k_v_units: must be one of ('bound', '1/s'), got 'rad/s'",
        ),
        (check_in, ("mode", 1, ("1", "2")), {}, "mode: must be one of ('1', '2'), got 1"),  # compared with its type
        (check_sequence, ("k_v", "1.0"), {}, "k_v: must be a non-empty sequence of finite numbers, got '1.0'"),
        (check_sequence, ("k_v", ()), {}, "k_v: must not be empty (one or more finite numbers)"),
        (check_sequence, ("k_v", [1.0, float("inf")]), {}, "k_v: must contain only finite numbers, got inf"),
        (check_sequence, ("k_v", [1.0, True]), {}, "k_v: must contain only finite numbers, got True"),
        (
            check_sequence,
            ("span", [1.0, 2.0, 3.0]),
            dict(length=2, items="finite numbers [min, max]"),
            "span: must be 2 finite numbers [min, max], got [1.0, 2.0, 3.0]",
        ),
        (
            check_sequence,
            ("models", ["a", "a"]),
            dict(item=lambda m: m in ("a", "b"), items="names", distinct=True),
            "models: must not name an entry twice, got ['a', 'a']",
        ),
        (check_at_least, ("ratio", 0.5, 1.0), {}, "ratio: must be finite and >= 1, got 0.5"),
    ],
)
def test_the_validators_name_the_field_and_what_it_must_be(check, args, kwargs, message):
    with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
        check(*args, **kwargs)


def test_the_validators_accept_numpy_values_and_return_the_sequence():
    check_int("seed", np.int64(3), low=0)
    assert check_sequence("v", np.array([1.0, 2.0])) == (1.0, 2.0)
    assert check_sequence("models", ("a", "b"), item=lambda m: m in ("a", "b"), items="names", distinct=True) == (
        "a",
        "b",
    )
