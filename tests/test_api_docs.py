"""The API reference builds from the docstrings (``aerial-manip docs``): pdoc renders every
module without a warning, and every public name has a docstring (report/api_docs.py says
which names are public)."""

import sys
import textwrap

import pytest

pytest.importorskip("pdoc")

from aerial_manip.report.api_docs import build_api_docs  # noqa: E402

# Under pytest-xdist (--dist loadgroup) the module's tests run on one worker: the module
# fixture `docs` is built once, not once per worker that runs one of its tests.
pytestmark = pytest.mark.xdist_group("api_docs")


@pytest.fixture(scope="module")
def docs(tmp_path_factory):
    """The package's API reference, built once (~20 s of CPU: importing every module is most of it)."""
    out = tmp_path_factory.mktemp("api")
    return out, build_api_docs(out)


def test_every_module_has_a_page(docs):
    out, result = docs
    import pdoc.extract

    modules = list(pdoc.extract.walk_specs(["aerial_manip"]))
    assert "aerial_manip.cli" in modules and "aerial_manip.__main__" not in modules
    for name in modules:
        page = out / f"{name.replace('.', '/')}.html"
        assert page.is_file(), f"no page for {name}"
    assert (out / "index.html").is_file() and (out / "search.js").is_file()
    assert "compensator" in (out / "aerial_manip" / "control" / "helicopter.html").read_text(encoding="utf-8")


def test_pdoc_renders_every_docstring_without_a_warning(docs):
    _, result = docs
    assert result.warnings == [], "pdoc warned:\n" + "\n".join(result.warnings)


def test_every_public_name_has_a_docstring(docs):
    _, result = docs
    assert result.missing == [], "public names without a docstring:\n" + "\n".join(result.missing)


@pytest.fixture
def toy_package(tmp_path, monkeypatch):
    """A small package with one undocumented public function, one undocumented public method,
    an undocumented private function, and a docstring pdoc cannot render (an include of a file
    that does not exist)."""
    root = tmp_path / "toy_pkg"
    root.mkdir()
    (root / "__init__.py").write_text('"""A toy package."""\n')
    (root / "good.py").write_text(
        textwrap.dedent('''\
        """Documented."""


        def documented():
            """Has one."""


        def _private():
            pass
        ''')
    )
    (root / "bad.py").write_text(
        textwrap.dedent('''\
        """.. include:: no_such_file.md"""


        def undocumented():
            pass


        class Thing:
            """A thing."""

            def method(self):
                pass
        ''')
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "toy_pkg"
    for name in [m for m in sys.modules if m == "toy_pkg" or m.startswith("toy_pkg.")]:
        del sys.modules[name]


def test_the_checks_find_a_missing_docstring_and_a_docstring_that_does_not_render(toy_package, tmp_path):
    result = build_api_docs(tmp_path / "out", package=toy_package)
    assert result.missing == ["toy_pkg.bad.Thing.method", "toy_pkg.bad.undocumented"]
    assert len(result.warnings) == 1 and "Cannot include" in result.warnings[0], result.warnings
