"""Every notebook in notebooks/ runs without errors (with short horizons,
AERIAL_MANIP_QUICK=1) and is committed with its outputs cleared."""

import os
import sys
from pathlib import Path

import jupyter_client
import nbclient
import nbformat
import pytest
from conftest import DEFAULT_MISSION_GROUP

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((REPO / "notebooks").glob("*.ipynb"))
# Notebooks that display a run the session flies once for other tests too (the fixture
# giving (summary, folder)), passed in AERIAL_MANIP_MISSION_RUN, instead of flying their own.
SHARED_RUNS = {"05_grasp_experiment.ipynb": ("default_mission_run", DEFAULT_MISSION_GROUP)}


def test_there_are_notebooks():
    assert NOTEBOOKS, f"no notebooks in {REPO / 'notebooks'}"


def test_python3_kernel_runs_this_interpreter():
    """jupyter_client starts the "python3" spec's ``python -m
    ipykernel_launcher`` with sys.executable (the venv's python), so the
    kernel sees the packages under test."""
    command = jupyter_client.KernelManager(kernel_name="python3").format_kernel_cmd()
    assert command[0] == sys.executable
    assert command[1:3] == ["-m", "ipykernel_launcher"]


@pytest.fixture
def notebook_env(monkeypatch, tmp_path):
    """The kernel inherits this environment: short horizons, the repo on
    the path, figures written to a temporary folder."""
    monkeypatch.setenv("AERIAL_MANIP_QUICK", "1")
    monkeypatch.setenv("AERIAL_MANIP_OUT", str(tmp_path))
    path = os.environ.get("PYTHONPATH")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(REPO)] + ([path] if path else [])))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    return tmp_path


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_committed_with_cleared_outputs(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    assert nb.nbformat == 4
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        assert cell.outputs == [], f"{path.name} cell {index} has outputs"
        assert cell.execution_count is None, f"{path.name} cell {index} has an execution count"


@pytest.mark.parametrize(
    "path",
    [
        pytest.param(path, id=path.name, marks=SHARED_RUNS[path.name][1:])
        if path.name in SHARED_RUNS
        else pytest.param(path, id=path.name)
        for path in NOTEBOOKS
    ],
)
def test_notebook_executes(path, notebook_env, request, monkeypatch):
    if path.name in SHARED_RUNS:
        _, folder = request.getfixturevalue(SHARED_RUNS[path.name][0])
        monkeypatch.setenv("AERIAL_MANIP_MISSION_RUN", str(folder))
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(REPO)}}
    )
    client.execute()  # raises CellExecutionError on the first failing cell
    errors = [
        output
        for cell in nb.cells
        if cell.cell_type == "code"
        for output in cell.outputs
        if output.output_type == "error"
    ]
    assert errors == []
    assert all(cell.execution_count is not None for cell in nb.cells if cell.cell_type == "code")
