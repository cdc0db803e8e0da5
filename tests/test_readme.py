"""The README is a guide that stays true: short, and every command it shows parses as
written (the command line's own parser, so an option renamed or removed fails here)."""

import argparse
import importlib
import re
import shlex
from pathlib import Path

import pytest

from aerial_manip.cli import make_parser

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
# `.venv/bin/aerial-manip ARGS`, in a bash block or inline, up to a backtick, comment or line end.
COMMANDS = re.findall(r"\.venv/bin/aerial-manip ([^`#\n]+)", README)
MODULES = re.findall(r"python -m (aerial_manip[\w.]*)", README)
# The example of 'From Python and Jupyter': the README's one Python block.
_PYTHON_START = README.index("```python") + len("```python")
PYTHON_EXAMPLE = README[_PYTHON_START : README.index("```", _PYTHON_START)]


def test_the_readme_is_a_guide_of_at_most_270_lines():
    # A guide, not a lab notebook (it had 825 lines): the commands, and the findings in tables
    # generated from committed data (tests/test_campaign_table.py).
    assert len(README.splitlines()) <= 270


def test_it_shows_every_command_of_the_command_line():
    shown = {shlex.split(command)[0] for command in COMMANDS}
    (subcommands,) = (a for a in make_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert shown == set(subcommands.choices)


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_it_shows_parses(command):
    make_parser().parse_args(shlex.split(command))  # argparse exits (code 2) on a bad option


def test_every_module_it_runs_and_every_name_it_imports_exists():
    assert MODULES, "the README runs no module"
    for module in MODULES:
        importlib.import_module(module)
    for module, names in re.findall(r"^from (\S+) import (.+)$", PYTHON_EXAMPLE, flags=re.M):
        imported = importlib.import_module(module)
        for name in names.split(","):
            assert hasattr(imported, name.strip()), f"{module}.{name.strip()}"


def test_the_python_example_runs_as_written(capsys):
    """The example of 'From Python and Jupyter', executed: a Flettner hover trimmed,
    linearised, its slowest modes printed, 5 s simulated."""
    namespace = {}
    exec(compile(PYTHON_EXAMPLE, "README.md", "exec"), namespace)
    assert namespace["trim"].residual < 1e-6 and "Mode(" in capsys.readouterr().out
    run = namespace["run"]
    assert run.divergence is None and abs(run.time[-1] - 5.0) < 0.011  # logged every 10 ms to 5 s
