"""Results folders: atomic writes, one run per folder (manifest.json, --overwrite), and what
an interrupted mission or campaign leaves behind."""

import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aerial_manip.core.config import ConfigError
from aerial_manip.report.results import MANIFEST_NAME, prepare_out_dir, write_json_atomic, write_manifest

ROOT = Path(__file__).resolve().parents[1]


def test_a_failing_writer_leaves_the_old_file_and_no_partial_one(tmp_path):
    path = write_json_atomic(tmp_path / "summary.json", {"run": 1})
    with pytest.raises(TypeError):
        write_json_atomic(path, {"run": object()})  # not JSON: fails while writing
    assert json.loads(path.read_text()) == {"run": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_overwrite_clears_only_the_files_the_previous_run_listed(tmp_path):
    out = prepare_out_dir(tmp_path / "run")
    (out / "summary.json").write_text("{}")
    (out / "figs").mkdir()
    (out / "figs" / "a.png").write_bytes(b"png")
    write_manifest(out, argv=["hover"], status="completed")
    assert json.loads((out / MANIFEST_NAME).read_text())["files"] == ["figs/a.png", "summary.json"]
    (out / "notes.txt").write_text("mine")  # added by hand after the run
    with pytest.raises(ConfigError, match=r"--out: .* already holds another run's results .*--overwrite"):
        prepare_out_dir(out)
    prepare_out_dir(out, overwrite=True)
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == ["notes.txt"]
    # Now nobody's manifest lists notes.txt: never cleared.
    with pytest.raises(ConfigError, match=r"holds files that no run listed"):
        prepare_out_dir(out, overwrite=True)
    assert (out / "notes.txt").read_text() == "mine"


def test_overwrite_replaces_a_previous_run_and_keeps_a_file_it_did_not_write(tmp_path, capsys):
    """(The refusals without --overwrite: tests/test_cli_errors.py.)"""
    from aerial_manip.cli import main

    out = tmp_path / "energy"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    (out / "old.png").write_bytes(b"png")
    write_manifest(out, argv=["analyze", "energy"], status="completed")
    (out / "notes.txt").write_text("mine")
    argv = [
        "analyze",
        "energy",
        "--duration",
        "0.5",
        "--kv-multiples",
        "0.5",
        "--models",
        "paper",
        "--out",
        str(out),
        "--overwrite",
    ]
    assert main(argv) == 0
    assert not (out / "old.png").exists() and (out / "notes.txt").read_text() == "mine"
    assert json.loads((out / "summary.json").read_text())["models"] == ["paper"]
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert manifest["status"] == "completed" and manifest["argv"] == argv
    assert "summary.json" in manifest["files"] and "notes.txt" not in manifest["files"]


def _python_env():
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def test_sigint_during_a_mission_writes_its_summary_and_logs(tmp_path):
    out = tmp_path / "mission"
    process = subprocess.Popen(
        [sys.executable, "-m", "aerial_manip", "mission", "--no-replay", "--duration", "60", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=_python_env(),
    )
    err, deadline = b"", time.monotonic() + 120.0  # s: building the diagram takes seconds here
    try:
        while b"t = " not in err:  # the progress line: the simulation runs
            assert process.poll() is None and time.monotonic() < deadline, err.decode()
            if select.select([process.stderr], [], [], 1.0)[0]:
                err += os.read(process.stderr.fileno(), 4096)
        process.send_signal(signal.SIGINT)
        stdout, rest = process.communicate(timeout=120)
    finally:
        process.kill()
    err = (err + rest).decode()
    assert process.returncode == 130, err
    assert "Traceback" not in err and "interrupted by SIGINT at t = " in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["interruption"].startswith("SIGINT at t = ")
    assert summary["completed"] is False and summary["sim_time_s"] < 60.0
    assert (out / "log.npz").stat().st_size > 0
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert manifest["status"] == "interrupted" and {"summary.json", "log.npz"} <= set(manifest["files"])
    assert not [p for p in out.iterdir() if ".partial" in p.name]


def test_a_stopped_campaign_keeps_its_rows_and_says_interrupted(tmp_path):
    import csv

    from aerial_manip.report.campaign import write_campaign
    from aerial_manip.studies.campaign import CampaignConfig, run_campaign

    config = CampaignConfig(runs=3, seed=2)
    config.mission.duration_s = 0.3  # s
    config.validate()
    finished = []
    result = run_campaign(
        config, progress=lambda done, total, row: finished.append(row), stop=lambda: "SIGTERM" if finished else None
    )
    write_campaign(result, tmp_path)
    summary = result.summary
    assert summary["interrupted"] is True
    variant = summary["variants"]["default"]
    assert variant["runs"] == 1 and variant["not_run"] == 2 and variant["outcomes"] == {"time limit": 1}
    with open(tmp_path / "runs.csv") as handle:
        outcomes = [row["outcome"] for row in csv.DictReader(handle)]
    assert outcomes == ["time limit", "not run", "not run"]
