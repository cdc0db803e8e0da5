"""The API reference: HTML pages built from the docstrings with pdoc (``aerial-manip docs``).

``build_api_docs(out)`` writes one page per module of the package (``index.html`` first,
``aerial_manip.html`` and ``aerial_manip/...``) and returns what went wrong on the way:
pdoc's own warnings (a docstring that does not render, a module that does not import, a
link it cannot resolve). ``missing_docstrings()`` lists every public name without a
docstring: each module, and each class and function that the module documents (in its
``__all__``, or, without one, defined there and not starting with ``_``), methods included.
``tests/test_api_docs.py`` holds both at zero.

Docstrings are reStructuredText in the plain style of the package (double backquotes for code,
``*emphasis*``, paragraphs and bullet lists); pdoc turns them into Markdown
(``docformat="restructuredtext"``). The pages are self-contained (no maths renderer or
font fetched from the network: the package's formulas are plain text) and leave the source
listings out (highlighting them was most of the build's time; the source is a click away in
the checkout).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

# The package documented and the docstring format of its docstrings.
PACKAGE = "aerial_manip"
DOCFORMAT = "restructuredtext"


def _configure():
    import pdoc.render  # third-party; imported here so that the rest of report/ loads without it

    pdoc.render.configure(
        docformat=DOCFORMAT,
        math=False,
        show_source=False,
        search=True,
        footer_text="aerial_manip API reference (generated from the docstrings)",
    )


def _is_pdoc_warning(warning: warnings.WarningMessage) -> bool:
    """A warning raised by pdoc itself (not one of the imported modules' own)."""
    return "pdoc" in Path(warning.filename).parts


@dataclass
class ApiDocs:
    """What ``build_api_docs`` wrote and found."""

    files: list[Path]  # every file written, sorted (HTML pages, index.html, search.js)
    warnings: list[str]  # pdoc's warnings, "file:line: message" each
    missing: list[str]  # public names without a docstring (``missing_docstrings``), sorted


def build_api_docs(out, *, package: str = PACKAGE) -> ApiDocs:
    """Writes the API reference of ``package`` and its submodules into the folder ``out``.

    The pages are written even when pdoc warns or a docstring is missing; the caller
    decides whether those are errors (the test does; the command line reports them).
    """
    import pdoc.doc
    import pdoc.extract
    import pdoc.render

    out = Path(out)
    _configure()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        modules = {name: pdoc.doc.Module.from_name(name) for name in pdoc.extract.walk_specs([package])}
        missing = sorted({name for module in modules.values() for name in _missing_in_module(module, package)})
        for module in modules.values():
            page = out / f"{module.fullname.replace('.', '/')}.html"
            page.parent.mkdir(parents=True, exist_ok=True)
            page.write_text(pdoc.render.html_module(module, modules), encoding="utf-8")
        (out / "index.html").write_text(pdoc.render.html_index(modules), encoding="utf-8")
        (out / "search.js").write_text(pdoc.render.search_index(modules), encoding="utf-8")
    problems = [f"{Path(w.filename).name}:{w.lineno}: {w.message}" for w in caught if _is_pdoc_warning(w)]
    return ApiDocs(files=sorted(p for p in out.rglob("*") if p.is_file()), warnings=problems, missing=missing)


def _documented(module, member) -> bool:
    """Whether ``module`` documents ``member``: named in its ``__all__``, or (without one)
    defined in it with a name not starting with ``_``."""
    names = getattr(module.obj, "__all__", None)
    if names is not None:
        return member.name in names
    return not member.name.startswith("_") and member.taken_from[0] == module.modulename


def missing_docstrings(package: str = PACKAGE) -> list[str]:
    """Every public module, class, function and method of ``package`` without a docstring
    of its own, sorted. Methods of Drake's API (``DoCalcTimeDerivatives`` and the other
    overrides, the scalar conversions a ``TemplateSystem`` adds) are Drake's to document."""
    import pdoc.doc
    import pdoc.extract

    _configure()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return sorted(
            {
                name
                for module_name in pdoc.extract.walk_specs([package])
                for name in _missing_in_module(pdoc.doc.Module.from_name(module_name), package)
            }
        )


def _missing_in_module(module, package: str) -> list[str]:
    """The module itself and the classes and functions it documents, where undocumented."""
    import pdoc.doc

    missing = [] if module.docstring.strip() else [module.fullname]
    for member in module.members.values():
        if isinstance(member, (pdoc.doc.Class, pdoc.doc.Function)) and _documented(module, member):
            missing += _missing_in(member, package)
    return missing


def _missing_in(doc, package: str) -> list[str]:
    """``doc`` (a class or function pdoc documents) and, for a class, its own public
    methods, where the docstring is empty."""
    import pdoc.doc

    missing = [] if doc.docstring.strip() else [doc.fullname]
    if isinstance(doc, pdoc.doc.Class):
        for member in doc.own_members:
            if (
                isinstance(member, pdoc.doc.Function)
                and not member.name.startswith("_")
                and not member.docstring.strip()
                and not _drake_api(doc.obj, member.name, package)
            ):
                missing.append(member.fullname)
    return missing


def _drake_api(cls, name: str, package: str) -> bool:
    """Whether method ``name`` of ``cls`` is Drake's (an override of a base class outside
    ``package``, e.g. ``DoCalcTimeDerivatives``, or added by pydrake's ``TemplateSystem``):
    Drake documents it."""
    function = cls.__dict__.get(name)
    defined_in = getattr(function, "__module__", None) or ""
    if not (defined_in == package or defined_in.startswith(package + ".")):
        return True
    return any(
        name in vars(base)
        for base in cls.__mro__[1:]
        if not (base.__module__ == package or base.__module__.startswith(package + "."))
    )


__all__ = ["DOCFORMAT", "PACKAGE", "ApiDocs", "build_api_docs", "missing_docstrings"]
