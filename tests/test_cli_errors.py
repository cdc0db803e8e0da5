"""Every bad input to the command line: one line on stderr naming the option or field,
exit code 2, no traceback, and nothing simulated (each case fails in validation).

``CASES`` walks every subcommand's options; ``test_every_option_has_a_bad_input_case``
checks against the parser that none is left out."""

import argparse
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aerial_manip.cli import (
    PLANAR_MODELS,
    ROBUSTNESS_ARM_CONTROLS,
    ROBUSTNESS_CASES,
    ROBUSTNESS_ERRORS,
    ROBUSTNESS_VARIANTS,
    SCHEDULER_TIMEOUT_S,
    SWEEP_CHOICES,
    main,
    make_parser,
)
from aerial_manip.report.results import MANIFEST_NAME

# Commands by their words on the command line; which of them read a scenario file, write
# a results folder, or run on an executor.
COMMANDS = {
    ("diagrams",),
    ("hover",),
    ("mission",),
    ("campaign",),
    ("faults",),
    ("bench",),
    ("docs",),
    ("analyze", "energy"),
    ("analyze", "eigen"),
    ("analyze", "sweep"),
    ("analyze", "robustness"),
    ("analyze", "nees"),
}
WITH_CONFIG = [
    ("hover",),
    ("mission",),
    ("campaign",),
    ("analyze", "eigen"),
    ("analyze", "sweep"),
    ("analyze", "robustness"),
    ("analyze", "nees"),
]
WITH_RUN_OUT = sorted(c for c in COMMANDS if c != ("diagrams",))  # sorted: every xdist worker collects the same order
WITH_EXECUTOR = [
    ("campaign",),
    ("analyze", "energy"),
    ("analyze", "eigen"),
    ("analyze", "sweep"),
    ("analyze", "robustness"),
    ("analyze", "nees"),
]
# Options with no bad value to give (help is not an input).
NO_BAD_VALUE = {"-h": "prints the help", "--help": "prints the help"}


@pytest.fixture(scope="module", autouse=True)
def imported():
    """The commands' modules, imported once before the cases are timed (seconds here)."""
    import aerial_manip.bench.run  # noqa: F401
    import aerial_manip.loops.hover  # noqa: F401
    import aerial_manip.report.diagrams  # noqa: F401
    import aerial_manip.studies.campaign  # noqa: F401
    import aerial_manip.studies.eigen  # noqa: F401
    import aerial_manip.studies.energy  # noqa: F401
    import aerial_manip.studies.navigation  # noqa: F401
    import aerial_manip.studies.robustness  # noqa: F401
    import aerial_manip.studies.sweeps  # noqa: F401


@pytest.fixture(scope="module")
def silent_port():
    """A port that accepts connections (the kernel's backlog) and never answers."""
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(8)
        yield server.getsockname()[1]


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Bad files and folders, by name."""
    root = tmp_path_factory.mktemp("bad")
    paths = {
        "missing": root / "missing.yaml",
        "folder": root / "a_folder",
        "binary": root / "binary.yaml",
        "latin1": root / "latin1.yaml",
        "malformed": root / "malformed.yaml",
        "list": root / "list.yaml",
        "unknown_key": root / "unknown.yaml",
        "payload": root / "payload.yaml",
        "rates": root / "rates.yaml",
        "sensor_rate": root / "sensor_rate.yaml",
        "yaw_main_tail": root / "yaw.yaml",
        "runs": root / "runs.yaml",
        "a_file": root / "a_file.txt",
        "full": root / "full",
        "previous_run": root / "previous",
    }
    paths["folder"].mkdir()
    paths["binary"].write_bytes(b"\x7fELF\x02\x01\x01\x00\x00\x00\x00")
    paths["latin1"].write_bytes("airframe: {name: caf\u00e9}\n".encode("latin-1"))
    paths["malformed"].write_text("airframe: {name: main_tail\nrotor: [\n")
    paths["list"].write_text("- 1\n- 2\n")
    paths["unknown_key"].write_text("airfrme: {name: main_tail}\n")
    paths["payload"].write_text("arm: {payload: {mass_kg: 40.0}}\n")
    paths["yaw_main_tail"].write_text("airframe: {name: main_tail}\ncoupling: kinematic_yaw\n")
    paths["rates"].write_text("controller_rates: {arm_hz: 0.001}\n")
    paths["sensor_rate"].write_text("sensors: {imu: {rate_hz: 5000.0}}\n")
    paths["runs"].write_text("runs: 0\n")
    paths["a_file"].write_text("not a folder\n")
    paths["full"].mkdir()
    (paths["full"] / "notes.txt").write_text("someone's file\n")
    paths["previous_run"].mkdir()
    (paths["previous_run"] / "summary.json").write_text("{}\n")
    (paths["previous_run"] / MANIFEST_NAME).write_text(
        json.dumps({"argv": [], "status": "completed", "files": ["summary.json"]})
    )
    return {name: str(path) for name, path in paths.items()}


def _cases():
    """(command, extra argv, expected text of the one error line); {NAME} is a path of
    ``files``, {PORT} a port where nothing listens, {SILENT} one that never answers."""
    cases = []
    # Every file argument: missing, a folder, unreadable, binary, not UTF-8, not YAML, not a mapping.
    file_errors = [
        ("missing", "no such file"),
        ("folder", "is a folder"),
        ("binary", "not a text file"),
        ("latin1", "not UTF-8"),
        ("malformed", "malformed YAML at line"),
        ("list", "expected a mapping"),
    ]
    for command in WITH_CONFIG:
        for name, text in file_errors:
            cases.append((command, ["--config", "{%s}" % name], (f"--config {{{name}}}: ", text)))
        cases.append((command, ["--config", "/proc/self/mem"], "--config /proc/self/mem: cannot read it"))
    for command in [("hover",), ("analyze", "eigen"), ("analyze", "sweep"), ("analyze", "robustness")]:
        cases.append((command, ["--config", "{unknown_key}"], "airfrme: unknown key"))
        cases.append((command, ["--config", "{payload}"], "arm.payload.mass_kg: 40 kg exceeds the LWR's rated"))
    cases += [
        (("hover",), ["--config", "{yaw_main_tail}"], "coupling: kinematic_yaw uses the helicopter's yaw"),
        (("mission",), ["--config", "{rates}"], "controller_rates.arm_hz: 0.001 Hz is slower than the supervisor"),
        (("mission",), ["--config", "{sensor_rate}"], "sensors.imu.rate_hz: 5000 Hz is faster than the simulation"),
        (("campaign",), ["--config", "{runs}"], "runs: must be an integer >= 1"),
    ]
    # Every results folder: a file, uncreatable, another run's, someone's files.
    for command in WITH_RUN_OUT + [("diagrams",)]:
        cases.append((command, ["--out", "{a_file}"], "--out: {a_file} is an existing file"))
        cases.append((command, ["--out", "/sys/aerial-manip-results"], "--out: cannot create or write the folder"))
    for command in WITH_RUN_OUT:
        cases.append((command, ["--out", "{previous_run}"], "already holds another run's results"))
        cases.append((command, ["--out", "{full}"], "already holds files (notes.txt)"))
        cases.append((command, ["--out", "{full}", "--overwrite"], "holds files that no run listed"))
        cases.append((command, ["--overwrite=yes"], "--overwrite: ignored explicit argument"))
    # Every executor: counts, an unreachable or malformed scheduler, both at once.
    for command in WITH_EXECUTOR:
        cases += [
            (command, ["--workers", "-2"], "argument --workers: expected an integer >= 1, got '-2'"),
            (command, ["--workers", "0"], "argument --workers: expected an integer >= 1"),
            (command, ["--workers", "two"], "argument --workers: expected an integer"),
            (
                command,
                ["--scheduler", "tcp://127.0.0.1:{PORT}"],
                "--scheduler: no Dask scheduler answered at tcp://127.0.0.1:{PORT} within 3 s",
            ),
            (command, ["--scheduler", "tcp://localhost:port"], "--scheduler: expected [tcp://]HOST[:PORT]"),
            (command, ["--workers", "2", "--scheduler", "tcp://127.0.0.1:{PORT}"], "--workers: runs on this"),
        ]
    cases.append(
        (
            ("campaign",),
            ["--scheduler", "tcp://127.0.0.1:{SILENT}"],
            "--scheduler: no Dask scheduler answered at tcp://127.0.0.1:{SILENT} within 3 s (it accepts",
        )
    )
    hover, mission, campaign, bench = ("hover",), ("mission",), ("campaign",), ("bench",)
    energy, eigen, sweep, robustness = (("analyze", s) for s in ("energy", "eigen", "sweep", "robustness"))
    cases += [
        (("diagrams",), ["--bogus"], "unrecognized arguments: --bogus"),
        (hover, ["--airframe", "cessna"], "argument --airframe: invalid choice: 'cessna'"),
        (hover, ["--decoupling", "E"], "argument --decoupling: invalid choice"),
        (hover, ["--rotor", "jet"], "argument --rotor: invalid choice"),
        (hover, ["--decoupling-rotor", "other"], "argument --decoupling-rotor: invalid choice"),
        (
            hover,
            ["--decoupling", "none", "--decoupling-rotor", "lumped"],
            "helicopter_control.decoupling_rotor_model: 'lumped' chooses the rotor",
        ),
        (hover, ["--compensator=1"], "--compensator/--no-compensator: ignored explicit argument"),
        (hover, ["--coupling", "kinematic", "--no-compensator"], "--compensator: the coupling mode decides"),
        (hover, ["--kv", "x"], "argument --kv: expected a finite number > 0, got 'x'"),
        (hover, ["--kv", "-1"], "argument --kv: expected a finite number > 0"),
        (hover, ["--kv", "nan"], "argument --kv: expected a finite number > 0"),
        (hover, ["--coupling", "loose"], "argument --coupling: invalid choice"),
        (hover, ["--coupling", "full_yaw"], "coupling: full_yaw uses the helicopter's yaw as the arm's 8th joint"),
        (hover, ["--coupling", "kinematic", "--ee-target", "1,2"], "argument --ee-target: expected 3 comma-separated"),
        (hover, ["--coupling", "kinematic", "--ee-target", "a,b,c"], "argument --ee-target: expected 3"),
        (hover, ["--ee-target", "1,2,3"], "--ee-target: needs a coupling mode"),
        (hover, ["--disturbance=on"], "--disturbance/--no-disturbance: ignored explicit argument"),
        (hover, ["--turbulence", "storm"], "argument --turbulence: invalid choice: 'storm'"),
        (hover, ["--step-m", "inf"], "argument --step-m: expected a finite number, got 'inf'"),
        (hover, ["--step-m", "one"], "argument --step-m: expected a finite number"),
        (hover, ["--duration", "0"], "argument --duration: expected a finite number > 0, got '0'"),
        (hover, ["--duration=-inf"], "argument --duration: expected a finite number > 0"),
        (mission, ["--airframe", "cessna"], "argument --airframe: invalid choice"),
        (mission, ["--coupling", "none"], "argument --coupling: invalid choice: 'none'"),
        (mission, ["--coupling", "kinematic_yaw"], "scenario.coupling: kinematic_yaw uses the helicopter's yaw"),
        (mission, ["--seed", "-1"], "argument --seed: expected an integer >= 0, got '-1'"),
        (mission, ["--seed", "1.5"], "argument --seed: expected an integer >= 0"),
        (mission, ["--duration", "0"], "argument --duration: expected a finite number > 0"),
        (mission, ["--duration", "120s"], "argument --duration: expected a finite number > 0, got '120s'"),
        (mission, ["--turbulence", "calm"], "argument --turbulence: invalid choice"),
        (mission, ["--replay=no"], "--replay/--no-replay: ignored explicit argument"),
        (mission, ["--fig7-ablation=yes"], "argument --fig7-ablation: ignored explicit argument"),
        (campaign, ["--fig7-ablation=yes"], "--fig7-ablation/--no-fig7-ablation: ignored explicit argument"),
        (campaign, ["--runs", "0"], "argument --runs: expected an integer >= 1, got '0'"),
        (campaign, ["--runs", "ten"], "argument --runs: expected an integer >= 1"),
        (campaign, ["--seed", "-3"], "argument --seed: expected an integer >= 0"),
        (campaign, ["--duration", "-5"], "argument --duration: expected a finite number > 0"),
        (campaign, ["--couplings", "kinematic,loose"], "argument --couplings: unknown 'loose'"),
        (campaign, ["--couplings", "full,full"], "argument --couplings: a name given twice"),
        (campaign, ["--couplings", ""], "argument --couplings: unknown ''"),
        (campaign, ["--couplings", "full_yaw"], "variants.full_yaw: scenario.coupling: full_yaw uses"),
        (("faults",), ["--ci=1"], "argument --ci: ignored explicit argument"),
        (("faults",), ["imu_freeze", "no_such_case"], "faults: unknown case(s) no_such_case; the catalogue has "),
        (bench, ["--quick=1"], "argument --quick: ignored explicit argument"),
        (bench, ["--soak=yes"], "argument --soak: ignored explicit argument"),
        (bench, ["--repeat", "2"], "argument --repeat: expected an integer >= 3, got '2'"),
        (bench, ["--repeat", "many"], "argument --repeat: expected an integer >= 3"),
        (("docs",), ["--bogus"], "unrecognized arguments: --bogus"),
        (energy, ["--config", "{payload}"], "unrecognized arguments: --config"),
        (energy, ["--duration", "0"], "argument --duration: expected a finite number > 0"),
        (energy, ["--kv-multiples", "x"], "argument --kv-multiples: expected one or more comma-separated numbers > 0"),
        (energy, ["--kv-multiples", "0.5,-2"], "argument --kv-multiples: expected one or more"),
        (energy, ["--models", "newton"], "argument --models: unknown 'newton'"),
        (energy, ["--models", "paper,paper"], "argument --models: a name given twice"),
        (eigen, ["--airframe", "cessna"], "argument --airframe: invalid choice"),
        (eigen, ["--coupling", "loose"], "argument --coupling: invalid choice"),
        (eigen, ["--airframe", "main_tail", "--coupling", "kinematic_yaw"], "coupling: kinematic_yaw uses"),
        (eigen, ["--decoupling", "E"], "argument --decoupling: invalid choice"),
        (eigen, ["--coupling", "full", "--compensator"], "--compensator: the coupling mode decides"),
        (eigen, ["--compensator=0"], "--compensator/--no-compensator: ignored explicit argument"),
        (eigen, ["--rotor", "jet"], "argument --rotor: invalid choice"),
        (eigen, ["--decoupling-rotor", "other"], "argument --decoupling-rotor: invalid choice"),
        (sweep, ["--parameter", "k_z"], "argument --parameter: invalid choice: 'k_z'"),
        (sweep, ["--range", "0.5", "x", "5"], "argument --range: expected a finite number, got 'x'"),
        (sweep, ["--range", "3", "1", "5"], "--range: expected LOW HIGH COUNT with HIGH > LOW"),
        (sweep, ["--range", "1", "3", "2.5"], "--range: expected LOW HIGH COUNT with HIGH > LOW and a whole COUNT"),
        (sweep, ["--range", "1", "3"], "argument --range: expected 3 arguments"),
        (sweep, ["--range", "-1", "3", "5"], "--range: k_v = -1: helicopter_control.k_v_1_s: must be finite and > 0"),
        (
            sweep,
            ["--parameter", "k_u", "--range", "15", "30", "2", "--map", "k_w", "4", "8", "2"],
            "--map: PARAMETER must be one of",
        ),
        (
            sweep,
            ["--parameter", "k_u", "--range", "15", "30", "2", "--map", "k_u", "4", "8", "2"],
            "other than --parameter k_u",
        ),
        (
            sweep,
            ["--parameter", "k_u", "--range", "15", "30", "2", "--map", "k_q", "4", "x", "2"],
            "--map: expected PARAMETER LOW HIGH COUNT (numbers)",
        ),
        (
            sweep,
            ["--parameter", "k_u", "--range", "15", "30", "2", "--map", "k_q", "4", "8", "1"],
            "--map: expected LOW HIGH COUNT with HIGH > LOW",
        ),
        (sweep, ["--airframe", "cessna"], "argument --airframe: invalid choice"),
        (sweep, ["--decoupling", "E"], "argument --decoupling: invalid choice"),
        (robustness, ["--samples", "0"], "argument --samples: expected an integer >= 1, got '0'"),
        (robustness, ["--levels", "abc"], "argument --levels: expected one or more comma-separated numbers"),
        (robustness, ["--levels", "0.05,0.9"], "robustness.levels: each level must be in [0, 0.5), got 0.9"),
        (robustness, ["--seed", "-1"], "argument --seed: expected an integer >= 0"),
        (robustness, ["--variants", "D,E"], "argument --variants: "),
        (robustness, ["--cases", "free,storm"], "argument --cases: "),
        (robustness, ["--damping-threshold", "-0.1"], "argument --damping-threshold: expected a finite number > 0"),
        (robustness, ["--airframe", "cessna"], "argument --airframe: invalid choice"),
        (("analyze", "nees"), ["--runs", "1"], "argument --runs: expected an integer >= 2, got '1'"),
        (("analyze", "nees"), ["--duration", "0"], "argument --duration: expected a finite number > 0"),
        (("analyze", "nees"), ["--seed", "-1"], "argument --seed: expected an integer >= 0"),
        (("analyze", "nees"), ["--white-tuning=yes"], "argument --white-tuning: ignored explicit argument"),
        (robustness, ["--arm-control", "hold,loose"], "argument --arm-control: unknown 'loose'"),
        (robustness, ["--errors", "inertial,wind"], "argument --errors: unknown 'wind'"),
        (
            robustness,
            ["--arm-control", "active", "--cases", "swing"],
            "robustness.cases: the swing drives the joint hold",
        ),
        (campaign, ["--decouplings", "D,E"], "argument --decouplings: unknown 'E'"),
        (campaign, ["--decouplings", "D", "--couplings", "full"], "--couplings and --decouplings: give one of them"),
        (campaign, ["--model-error", "1.5"], "uncertainty.model_error: must be below 1"),
        (campaign, ["--model-error", "x"], "argument --model-error: expected one or more comma-separated numbers"),
        (campaign, ["--cog-offset", "0.5"], "uncertainty.fuselage_cog_offset_m: must be at most 0.1"),
        (
            campaign,
            ["--model-error", "0,0.1", "--cog-offset", "0,0.01,0.02"],
            "--cog-offset: give one value or one per --model-error (2), got 3",
        ),
        (
            campaign,
            ["--decouplings", "D", "--model-error", "0,0.1", "--cog-offset", "0,0.2"],
            "variants.D@0.1.uncertainty.fuselage_cog_offset_m: must be at most 0.1",
        ),
    ]
    return cases


CASES = _cases()


def _run(argv, capsys):
    """(exit code, stderr) of ``main(argv)``, whether it returns or argparse exits."""
    try:
        code = main(argv)
    except SystemExit as exit_info:
        code = exit_info.code
    return code, capsys.readouterr().err


@pytest.mark.parametrize("command, extra, expected", CASES, ids=[" ".join(c + tuple(e)) for c, e, _ in CASES])
def test_bad_input_is_one_line_naming_it(command, extra, expected, files, silent_port, tmp_path, capsys):
    port = str(_free_port())
    fill = {**files, "PORT": port, "SILENT": str(silent_port)}
    argv = [*command, *(arg.format(**fill) for arg in extra)]
    if "--out" not in extra and "--overwrite=yes" not in extra:
        argv += ["--out", str(tmp_path / "out")]
    start = time.perf_counter()
    code, err = _run(argv, capsys)
    elapsed = time.perf_counter() - start
    lines = err.splitlines()
    assert code == 2, (argv, code, err)
    assert len(lines) == 1, (argv, err)
    for text in (expected,) if isinstance(expected, str) else expected:
        assert text.format(**fill) in lines[0], (argv, lines[0])
    assert "Traceback" not in err
    # s: nothing runs; a silent scheduler is given SCHEDULER_TIMEOUT_S + 1 s.
    limit = 5.0 + (SCHEDULER_TIMEOUT_S + 1.0 if "{SILENT}" in " ".join(extra) else 0.0)
    assert elapsed < limit, f"{argv}: {elapsed:.1f} s: the case must fail before anything runs"
    assert not (tmp_path / "out").exists(), "a refused run leaves no results folder behind"


def test_the_installed_entry_point_gives_the_same_one_line(files, tmp_path):
    """The module as a program (python -m aerial_manip), not only main()."""
    result = subprocess.run(
        [sys.executable, "-m", "aerial_manip", "hover", "--config", files["binary"], "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])},
    )
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.splitlines() == [
        f"aerial-manip hover: error: --config {files['binary']}: not a text file (it holds NUL bytes)"
    ]


def _commands_and_options(parser, words=()):
    """{command words: {option string: the action}} of every subcommand of ``parser``."""
    found = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                found.update(_commands_and_options(sub, words + (name,)))
    if words and not any(isinstance(a, argparse._SubParsersAction) for a in parser._actions):
        found[words] = {option: action for action in parser._actions for option in action.option_strings}
    return found


def test_every_option_has_a_bad_input_case():
    commands = _commands_and_options(make_parser())
    assert set(commands) == COMMANDS
    for command, options in commands.items():
        given = {arg.split("=")[0] for c, extra, _ in CASES if c == command for arg in extra}
        for option, action in options.items():
            if option in NO_BAD_VALUE:
                continue
            # One case per action: --compensator covers --no-compensator.
            assert given & set(action.option_strings), f"{' '.join(command)} {option}: no bad-input case"


def test_choice_lists_match_the_library():
    from aerial_manip.physics.planar import PLANAR_DYNAMICS
    from aerial_manip.studies.sweeps import SWEEP_PARAMETERS

    assert tuple(SWEEP_CHOICES) == tuple(SWEEP_PARAMETERS)
    assert tuple(PLANAR_MODELS) == tuple(PLANAR_DYNAMICS)
    from aerial_manip.studies.campaign import DECOUPLING_VARIANTS
    from aerial_manip.studies.robustness import ARM_CONTROLS, CASES, ERROR_KINDS, VARIANTS

    assert tuple(ROBUSTNESS_VARIANTS) == tuple(VARIANTS) == tuple(DECOUPLING_VARIANTS)
    assert tuple(ROBUSTNESS_CASES) == tuple(CASES)
    assert tuple(ROBUSTNESS_ARM_CONTROLS) == tuple(ARM_CONTROLS)
    assert tuple(ROBUSTNESS_ERRORS) == tuple(ERROR_KINDS)
