"""A property-based fuzz of every configuration file: one or a few leaves of a schema
(found by walking its dataclasses, config_walk.py: a field added later is fuzzed without a
case written for it) set to a value of the wrong type, out of range, non-finite, of the
wrong length, empty or extreme. The property: the command exits 0 or 2, never with a
traceback, and exit 2 is one line on stderr naming a field of the file.

Most examples stop after validation (the run itself replaced by a stub, so only loading
and validating are timed); a handful build the mission diagram and simulate 2 ms.
Seeded (derandomize): the same examples on every run.
"""

import dataclasses
import math
import re
import tempfile
import typing
from pathlib import Path

import pytest
import yaml
from config_walk import SCHEMAS, leaves, set_leaf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import aerial_manip.report.mission
import aerial_manip.studies.campaign
import aerial_manip.studies.hover_study
from aerial_manip.cli import main
from aerial_manip.core.config import ConfigError, load_scenario

# Values any field may be given: wrong types, empty, null, extreme and non-finite numbers.
ANY = [None, "text", "", [], {}, True, 0, -1, 1e12, -1e12, math.nan, math.inf, -math.inf, [1.0, 2.0], {"key": 1.0}]
NUMBERS = st.one_of(
    st.sampled_from([0.0, -1.0, 1e-300, 1e12, -1e12, 1e300, math.nan, math.inf, -math.inf]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**13), max_value=10**13),
)


def bad_values(leaf):
    """A strategy of wrong or extreme values for ``leaf``, from its type and default."""
    hint = leaf.hint
    if hint is float or hint is int:
        extra = [10**12, -(10**12), 1.5] if hint is int else []
        return st.one_of(NUMBERS, st.sampled_from(ANY + extra))
    if hint is str:
        return st.sampled_from(ANY + ["nonexistent", "x" * 300, "main_tail"])
    if typing.get_origin(hint) in (list, tuple) and isinstance(leaf.default, (list, tuple)):
        n = max(len(leaf.default), 1)
        return st.one_of(
            st.sampled_from(
                ANY
                + [
                    [1e12] * n,
                    [-1e12] * n,
                    [math.nan] * n,
                    [math.inf] * n,
                    ["a"] * n,
                    [0.0] * (n + 1),
                    [0.0] * (n - 1),
                    [[1.0]] * n,
                    [None] * n,
                ]
            ),
            st.lists(NUMBERS, min_size=n, max_size=n),
        )
    return st.sampled_from(ANY)


def plausible_values(leaf):
    """A strategy of values near ``leaf``'s default (scaled, negated, flipped): mostly
    accepted, so that the diagram is built and simulated with them."""
    default, factors = leaf.default, [0.0, 0.5, 2.0, 10.0, -1.0]
    if isinstance(default, bool):
        return st.just(not default)
    if isinstance(default, (int, float)):
        return st.sampled_from([type(default)(default * f) for f in factors] if default else [1, -1, 0.1])
    if isinstance(default, str):
        return st.sampled_from([default, "flettner", "kinematic", "D_tilde"])
    if isinstance(default, (list, tuple)) and all(isinstance(v, (int, float)) for v in default):
        return st.sampled_from(factors).map(lambda f: [type(v)(v * f) for v in default])
    return st.just(default)


def known_paths(schema_name: str) -> set[str]:
    """Every leaf's dotted path and every section's (a message may name either)."""
    paths = set()
    for leaf in leaves(SCHEMAS[schema_name]()):
        for i in range(1, len(leaf.path) + 1):
            paths.add(".".join(leaf.path[:i]))
    return paths


class Accepted(Exception):
    """Raised by the stubbed run: the command validated its input and would now run."""


# Commands fuzzed through cli.main, the schema their --config takes, and the function
# that runs after validation (stubbed on the validation-only path).
COMMANDS = {
    "mission": (
        ["mission", "--no-replay", "--duration", "0.002"],
        "mission",
        (aerial_manip.report.mission, "run_mission"),
    ),
    "hover": (["hover", "--duration", "0.002"], "scenario", (aerial_manip.studies.hover_study, "hover_study")),
    "campaign": (["campaign", "--runs", "1"], "campaign", (aerial_manip.studies.campaign, "run_campaign")),
}


def edits(schema_name: str, values=bad_values):
    """1–3 distinct leaves of the schema, each with a value from ``values(leaf)``."""
    candidates = leaves(SCHEMAS[schema_name]())
    return st.lists(st.sampled_from(candidates), min_size=1, max_size=3, unique_by=lambda leaf: leaf.path).flatmap(
        lambda chosen: st.tuples(*[st.tuples(st.just(leaf), values(leaf)) for leaf in chosen])
    )


def _document(changes) -> dict:
    """The overlay that sets each changed leaf (leaves are never sections: no clash)."""
    data = {}
    for leaf, value in changes:
        set_leaf(data, leaf.path, value)
    return data


def run_cli(command: str, changes, *, stub: bool, capsys) -> tuple[int, str]:
    """(exit code, stderr) of the command on a file with ``changes``; with ``stub`` the
    run after validation is replaced by raising Accepted (exit code 0)."""
    argv, _, (module, name) = COMMANDS[command]
    with tempfile.TemporaryDirectory() as folder:
        config = Path(folder) / "config.yaml"
        config.write_text(yaml.safe_dump(_document(changes)))
        original = getattr(module, name)

        def accepted(*args, **kwargs):
            raise Accepted

        if stub:
            setattr(module, name, accepted)
        try:
            code = main([*argv, "--config", str(config), "--out", str(Path(folder) / "out")])
        except Accepted:
            code = 0
        except SystemExit as exit_info:
            code = exit_info.code
        finally:
            setattr(module, name, original)
    return code, capsys.readouterr().err


def check_outcome(command: str, code: int, err: str) -> None:
    assert "Traceback" not in err, err
    assert code in (0, 2), (code, err)
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1, err
        named = re.search(r"--config [^:]+: ((?:[\w\[\]]+\.)*[\w\[\]]+): ", lines[0])
        assert named, lines[0]
        field = re.sub(r"\[\d+\]", "", named.group(1))
        paths = known_paths(COMMANDS[command][1])
        assert field in paths or field.startswith("variants."), lines[0]


FUZZ = settings(
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=60,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture, HealthCheck.data_too_large],
)


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_any_bad_leaf_is_refused_in_one_line_or_accepted(command, capsys):
    @FUZZ
    @given(changes=edits(COMMANDS[command][1]))
    def fuzz(changes):
        code, err = run_cli(command, changes, stub=True, capsys=capsys)
        check_outcome(command, code, err)

    fuzz()


@settings(
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=6,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(changes=edits("mission", plausible_values))
def test_a_sample_of_changed_missions_is_built_and_simulated_without_a_traceback(changes, capsys):
    code, err = run_cli("mission", changes, stub=False, capsys=capsys)
    check_outcome("mission", code, err)


# The studies without a file (energy: options only; robustness: options and a scenario
# file): their dataclasses are validated the same way, errors naming the field.
def _energy(changes):
    from aerial_manip.physics.planar import PlanarControllerParams, PlanarParams
    from aerial_manip.studies.energy import EnergyStudyConfig

    data = _document(changes)
    sections = {"plant": PlanarParams, "controller": PlanarControllerParams}
    for key, schema in sections.items():
        if key in data:
            base = dataclasses.asdict(schema())
            data[key] = schema.from_dict({**base, **data[key]})
    return EnergyStudyConfig(**data)


def _robustness(changes):
    from aerial_manip.studies.robustness import RobustnessConfig

    return load_scenario(data=yaml.safe_dump(_document(changes)), schema=RobustnessConfig)


@pytest.mark.parametrize("study, build", [("energy", _energy), ("robustness", _robustness)])
def test_the_studies_configs_refuse_bad_leaves_naming_them(study, build):
    paths = known_paths(study)

    @settings(
        derandomize=True, database=None, deadline=None, max_examples=60, suppress_health_check=[HealthCheck.too_slow]
    )
    @given(changes=edits(study))
    def fuzz(changes):
        try:
            build(changes)
        except ConfigError as error:
            message = str(error).removeprefix("<data>: ")
            assert len(message.splitlines()) == 1, message
            field = re.sub(r"\[\d+\]", "", message.split(": ")[0])
            # The classes name their fields by owner: the energy study's sections by class.
            for owner, section in (
                ("EnergyStudyConfig.", ""),
                ("robustness.", ""),
                ("PlanarParams", "plant"),
                ("PlanarControllerParams", "controller"),
            ):
                if field.startswith(owner):
                    field = section + field.removeprefix(owner)
            assert field in paths, message

    fuzz()
