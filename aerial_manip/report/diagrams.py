"""The open-loop plant diagram and the catalogue of named diagram configurations of
``diagrams/`` (each ``NAME.yaml`` names a builder and a scenario; its SVG lies beside it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydrake.systems.framework import Diagram, DiagramBuilder

from aerial_manip.core.config import ConfigError, Scenario, load_scenario
from aerial_manip.loops.hover.diagram import make_hover_diagram
from aerial_manip.loops.mission.diagram import make_mission_diagram
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.physics.plant import AerialManipulator, add_aerial_manipulator, resource_dir
from aerial_manip.sensors.ideal import add_ft_sensor

__all__ = [
    "DIAGRAM_BUILDERS",
    "DiagramSpec",
    "PlantDiagram",
    "diagram_specs",
    "diagrams_dir",
    "load_diagram_spec",
    "make_plant_diagram",
]


@dataclass
class PlantDiagram:
    """A built plant diagram and the handles into it."""

    diagram: Diagram
    am: AerialManipulator


def make_plant_diagram(scenario: Scenario | None = None) -> PlantDiagram:
    """The open-loop plant: MultibodyPlant + SceneGraph + F/T sensor.

    Exported inputs: ``arm_torque`` (7, N m, joint torques), ``applied_spatial_force``
    (abstract, forces on bodies such as the rotor's on the fuselage). Exported
    outputs: ``state`` (the plant state), ``ft_wrench`` (6, [T; F] on the fuselage
    at m in m), ``body_poses``, ``query_object``.
    """
    scenario = scenario if scenario is not None else Scenario()
    builder = DiagramBuilder()
    am = add_aerial_manipulator(builder, scenario)
    sensor = add_ft_sensor(builder, am)
    builder.ExportInput(am.plant.get_actuation_input_port(am.arm), "arm_torque")
    builder.ExportInput(am.plant.get_applied_spatial_force_input_port(), "applied_spatial_force")
    builder.ExportOutput(am.plant.get_state_output_port(), "state")
    builder.ExportOutput(sensor.GetOutputPort("wrench"), "ft_wrench")
    builder.ExportOutput(am.plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(am.scene_graph.get_query_output_port(), "query_object")
    diagram = builder.Build()
    diagram.set_name(f"aerial_manipulator_plant_{scenario.airframe.name}")
    return PlantDiagram(diagram=diagram, am=am)


# Builders that a diagram configuration in diagrams/ may name.
DIAGRAM_BUILDERS = {
    "plant": lambda scenario: make_plant_diagram(scenario).diagram,
    "hover": lambda scenario: make_hover_diagram(scenario).diagram,
    "mission": lambda scenario: make_mission_diagram(MissionScenario(scenario=scenario)).diagram,
}


@dataclass
class DiagramSpec:
    """One named diagram configuration: ``diagrams/NAME.yaml`` (its SVG beside it)."""

    name: str
    # Key of DIAGRAM_BUILDERS.
    diagram: str
    # Nesting depth drawn in the SVG (None: everything).
    max_depth: int | None = 1
    description: str = ""
    scenario: Scenario = field(default_factory=Scenario)

    def build(self) -> Diagram:
        """The diagram this configuration names, built from its scenario."""
        return DIAGRAM_BUILDERS[self.diagram](self.scenario)


def diagrams_dir() -> Path:
    """The ``diagrams/`` folder of the checkout, or its copy inside the installed package."""
    return resource_dir("diagrams", installed_name="diagrams_data")


def load_diagram_spec(path: Path) -> DiagramSpec:
    """Reads ``diagrams/NAME.yaml``: ``diagram``, ``max_depth``, ``description``, ``scenario``."""
    raw = yaml.safe_load(Path(path).read_text()) or {}
    allowed = {"diagram", "max_depth", "description", "scenario"}
    unknown = set(raw) - allowed
    if unknown:
        raise ConfigError(f"{path}: unknown keys {sorted(unknown)}; allowed: {sorted(allowed)}")
    kind = raw.get("diagram")
    if kind not in DIAGRAM_BUILDERS:
        raise ConfigError(f"{path}: diagram: unknown builder {kind!r}; allowed: {sorted(DIAGRAM_BUILDERS)}")
    max_depth = raw.get("max_depth", 1)
    if max_depth is not None and (not isinstance(max_depth, int) or max_depth < 0):
        raise ConfigError(f"{path}: max_depth: expected a non-negative integer or null, got {max_depth!r}")
    scenario = load_scenario(data=yaml.safe_dump(raw.get("scenario") or {}))
    return DiagramSpec(
        name=Path(path).stem,
        diagram=kind,
        max_depth=max_depth,
        description=str(raw.get("description", "")),
        scenario=scenario,
    )


def diagram_specs() -> list[DiagramSpec]:
    """Every named diagram configuration, sorted by name."""
    return [load_diagram_spec(path) for path in sorted(diagrams_dir().glob("*.yaml"))]
