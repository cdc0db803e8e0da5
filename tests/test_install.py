"""The installed package (a non-editable wheel install) is complete and works from anywhere.

The test suite itself imports the source tree, and an editable install of the checkout
in the same environment could serve a module that the wheel lacks. So the installed
copy is checked in a fresh interpreter started with ``-S`` (no site processing: no
``.pth`` file, hence no editable-install import hook), whose path holds only the
installed copy and the environment's site-packages, run from a folder outside the
checkout.
"""

import pkgutil
import site
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# Under pytest-xdist (--dist loadgroup) the three tests run on one worker: one install.
pytestmark = pytest.mark.xdist_group("installed_copy")


def _site_packages() -> list[str]:
    """The environment's site-packages folders (where drake, numpy, ... live)."""
    paths = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages()}
    return sorted(p for p in paths if Path(p).is_dir())


def _source_modules() -> set[str]:
    import aerial_manip

    names = {"aerial_manip"}
    for info in pkgutil.walk_packages(aerial_manip.__path__, "aerial_manip.", onerror=lambda name: None):
        names.add(info.name)
    # Running __main__ would run the command line.
    return {name for name in names if not name.endswith("__main__")}


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(folder holding the installed copy, a folder outside the checkout, env, run)."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target), str(REPO)], check=True
    )
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    env = {
        "PYTHONPATH": ":".join([str(target), *_site_packages()]),
        "PATH": "/usr/bin:/bin",
        "MPLBACKEND": "Agg",
        "HOME": str(elsewhere),
    }

    def run(*args, timeout=600, extra_env=None):
        return subprocess.run(
            [sys.executable, "-S", *args],
            cwd=elsewhere,
            capture_output=True,
            text=True,
            env={**env, **(extra_env or {})},
            timeout=timeout,
        )

    return target, elsewhere, run


def test_every_module_of_the_source_tree_is_in_the_installed_copy_and_imports(installed):
    target, _, run = installed
    script = textwrap.dedent(f"""
        import pkgutil, pathlib, importlib, json
        import aerial_manip
        assert pathlib.Path(aerial_manip.__file__).is_relative_to(pathlib.Path(r"{target}")), aerial_manip.__file__
        names = {{"aerial_manip"}} | {{info.name for info in pkgutil.walk_packages(
            aerial_manip.__path__, "aerial_manip.", onerror=lambda name: None)}}
        names = sorted(n for n in names if not n.endswith("__main__"))
        failed = {{}}
        for name in names:
            try:
                module = importlib.import_module(name)
                assert pathlib.Path(module.__file__).is_relative_to(pathlib.Path(r"{target}")), module.__file__
            except ImportError as error:
                # Optional extras may be missing; anything of ours missing is a failure.
                if getattr(error, "name", "") and not error.name.startswith("aerial_manip"):
                    continue
                failed[name] = repr(error)
        print(json.dumps(dict(names=names, failed=failed)))
    """)
    result = run("-c", script)
    assert result.returncode == 0, result.stderr
    import json

    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["failed"] == {}
    missing = _source_modules() - set(report["names"])
    assert not missing, f"modules of the source tree missing from the installed copy: {sorted(missing)}"


def test_installed_copy_finds_its_models_and_draws_every_diagram(installed):
    target, elsewhere, run = installed
    result = run("-c", "from aerial_manip.physics.plant import models_dir; print(models_dir())")
    assert result.returncode == 0, result.stderr
    assert Path(result.stdout.strip()).is_relative_to(target)
    out = elsewhere / "svg"
    # The diagrams are built and drawn, never simulated: numba's first compile of the arm's
    # kernel in a fresh copy (no cache beside it yet; 25-70 s here, most of this test) is
    # not what this checks. The kernels are compiled by the source tree's simulation tests.
    result = run(
        str(target / "bin" / "aerial-manip"), "diagrams", "--out", str(out), extra_env={"NUMBA_DISABLE_JIT": "1"}
    )
    assert result.returncode == 0, result.stderr
    drawn = sorted(path.name for path in out.glob("*.svg"))
    shipped = sorted(
        path.with_suffix(".svg").name for path in (target / "aerial_manip" / "diagrams_data").glob("*.yaml")
    )
    assert drawn == shipped and len(drawn) >= 10


def test_installed_copy_ships_the_fault_catalogue(installed):
    target, _, run = installed
    result = run(
        "-c",
        "from aerial_manip.studies.fault_catalogue import CATALOGUE_DIR; "
        "print(CATALOGUE_DIR, len(list(CATALOGUE_DIR.glob('*.yaml'))))",
    )
    assert result.returncode == 0, result.stderr
    folder, count = result.stdout.split()
    assert Path(folder).is_relative_to(target)
    source = Path(__file__).resolve().parents[1] / "aerial_manip" / "studies" / "fault_cases"
    assert int(count) == len(list(source.glob("*.yaml"))) >= 13  # 15 cases + expected.yaml
