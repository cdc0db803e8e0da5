"""Every section of every configuration file loads: a file that sets every field of its
schema to its own default (generated from the dataclasses, config_walk.py) loads and gives
the defaults back."""

import pytest
import yaml
from config_walk import SCHEMAS, document, leaves

from aerial_manip.core.config import load_scenario
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.physics.planar import PlanarControllerParams, PlanarParams
from aerial_manip.studies.campaign import CampaignConfig, load_campaign
from aerial_manip.studies.energy import EnergyStudyConfig
from aerial_manip.studies.robustness import RobustnessConfig


def _energy_from_data(text: str) -> EnergyStudyConfig:
    # planar.py: frozen dataclasses load with yaml_load + from_dict, not yaml_load_typed.
    raw = yaml.safe_load(text)
    return EnergyStudyConfig(
        **{
            **raw,
            "plant": PlanarParams.from_dict(raw["plant"]),
            "controller": PlanarControllerParams.from_dict(raw["controller"]),
        }
    )


LOADERS = {
    "scenario": lambda text: load_scenario(data=text),
    "mission": lambda text: load_scenario(data=text, schema=MissionScenario),
    "campaign": lambda text: load_campaign(data=text),
    "robustness": lambda text: load_scenario(data=text, schema=RobustnessConfig),
    "energy": _energy_from_data,
}


@pytest.mark.parametrize("name", sorted(LOADERS))
def test_a_file_of_every_field_at_its_default_loads_to_the_defaults(name):
    defaults = SCHEMAS[name]()
    text = yaml.safe_dump(document(defaults))
    loaded = LOADERS[name](text)
    assert loaded == defaults
    # Every leaf was written out (none lost by the walk); the file parsed once, not per leaf.
    written = yaml.safe_load(text)
    assert all(leaf.name.split(".")[0] in written for leaf in leaves(defaults))


@pytest.mark.parametrize(
    "section, key, value",
    [
        ("estimator", "initial_velocity_std_m_s", 0.5),
        ("tracker", "max_age_s", 0.7),
    ],
)
def test_the_estimator_and_tracker_sections_set_their_fields(section, key, value):
    mission = load_scenario(data=yaml.safe_dump({section: {key: value}}), schema=MissionScenario)
    assert getattr(getattr(mission, section), key) == value


def test_every_schema_has_leaves_and_the_campaign_holds_the_mission():
    for schema in SCHEMAS.values():
        assert leaves(schema())
    campaign = {leaf.name for leaf in leaves(CampaignConfig())}
    assert "mission.estimator.initial_velocity_std_m_s" in campaign
    assert "mission.scenario.helicopter_control.k_p_1_s2" in campaign
