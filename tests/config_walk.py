"""The configuration schemas walked from their dataclasses: every leaf field with its
dotted path, type and default, and a YAML document setting every field.

Shared by the round-trip test (test_config_files.py) and the fuzz (test_config_fuzz.py):
a field added to a config dataclass is found here without anyone listing it.
"""

import dataclasses
import types
import typing

from aerial_manip.core.config import Scenario
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.studies.campaign import CampaignConfig, UncertaintyConfig
from aerial_manip.studies.energy import EnergyStudyConfig
from aerial_manip.studies.robustness import RobustnessConfig

# Every schema of a configuration file or study, by name.
SCHEMAS = {
    "scenario": Scenario,
    "mission": MissionScenario,
    "campaign": CampaignConfig,
    "uncertainty": UncertaintyConfig,
    "energy": EnergyStudyConfig,
    "robustness": RobustnessConfig,
}


@dataclasses.dataclass(frozen=True)
class Leaf:
    """A field that is not itself a section: its path from the file's top, its type
    (Optional unwrapped, ``nullable`` set) and its default."""

    path: tuple[str, ...]
    hint: object
    nullable: bool
    default: object

    @property
    def name(self) -> str:
        return ".".join(self.path)


def leaves(instance, path: tuple[str, ...] = ()) -> list[Leaf]:
    """Every leaf field of the dataclass ``instance`` (its values are the defaults),
    nested sections walked through ``dataclasses.fields``."""
    hints = typing.get_type_hints(type(instance))
    found = []
    for item in dataclasses.fields(instance):
        value, hint = getattr(instance, item.name), hints[item.name]
        # Optional[X] is a typing.Union, X | None a types.UnionType.
        nullable = typing.get_origin(hint) in (typing.Union, types.UnionType) and type(None) in typing.get_args(hint)
        if nullable:
            hint = next(a for a in typing.get_args(hint) if a is not type(None))
        if dataclasses.is_dataclass(hint) and value is not None:
            found += leaves(value, path + (item.name,))
        else:
            found.append(Leaf(path + (item.name,), hint, nullable, value))
    return found


def document(instance) -> dict:
    """``instance`` as plain YAML data: every field, sections as mappings, tuples as lists."""

    def plain(value):
        if dataclasses.is_dataclass(value):
            return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
        if isinstance(value, (list, tuple)):
            return [plain(v) for v in value]
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items()}
        return value

    return plain(instance)


def set_leaf(data: dict, path: tuple[str, ...], value) -> dict:
    """``data`` (nested mappings) with the leaf at ``path`` set, sections created as needed."""
    node = data
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value
    return data
