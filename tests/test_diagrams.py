"""Named diagram configurations, SVG export, the `diagrams` command."""

import pytest

from aerial_manip.cli import main
from aerial_manip.core.config import ConfigError
from aerial_manip.report.diagrams import diagram_specs, diagrams_dir, load_diagram_spec
from aerial_manip.report.export import dot_hash, graphviz_source, svg_dot_hash, to_svg

SPECS = diagram_specs()


def test_every_configuration_has_a_committed_svg():
    names = {spec.name for spec in SPECS}
    assert {"plant_main_tail", "plant_flettner"} <= names
    svgs = {path.stem for path in diagrams_dir().glob("*.svg")}
    assert names == svgs, f"missing or orphaned SVGs: {names ^ svgs}"


@pytest.mark.parametrize("spec", SPECS, ids=[spec.name for spec in SPECS])
def test_committed_svg_is_not_stale(spec):
    committed = (diagrams_dir() / f"{spec.name}.svg").read_text()
    current = dot_hash(graphviz_source(spec.build(), max_depth=spec.max_depth))
    assert svg_dot_hash(committed) == current, (
        f"diagrams/{spec.name}.svg is stale: run `aerial-manip diagrams --out diagrams`"
    )


def test_graphviz_source_does_not_depend_on_earlier_systems():
    first = graphviz_source(SPECS[0].build(), max_depth=1)
    for _ in range(3):
        SPECS[1].build()  # makes more systems, moving Drake's system ids on
    assert graphviz_source(SPECS[0].build(), max_depth=1) == first


def test_diagrams_command_writes_svgs_naming_the_plant(tmp_path):
    assert main(["diagrams", "--out", str(tmp_path)]) == 0
    svg = (tmp_path / "plant_main_tail.svg").read_text()
    assert svg.lstrip().startswith("<?xml") or "<svg" in svg
    for text in ("MultibodyPlant", "plant", "scene_graph", "sensors.ft_ideal", "arm_torque", "ft_wrench"):
        assert text in svg, text
    assert svg_dot_hash(svg) is not None


def test_to_svg_of_a_leaf_system():
    from aerial_manip.sensors.ideal import ForceTorqueSensor

    assert "ForceTorqueSensor" in to_svg(ForceTorqueSensor(0))


def test_bad_diagram_spec_is_rejected(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("diagram: teleporter\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: diagram: unknown builder 'teleporter'"):
        load_diagram_spec(path)
    path.write_text("diagram: plant\nscenario: {airframe: {name: blimp}}\n")
    with pytest.raises(ConfigError, match=r"airframe\.name: unknown airframe 'blimp'"):
        load_diagram_spec(path)
