"""Imports inside aerial_manip run one way: no module-level import cycle, and no import of
our own modules tucked into a function to dodge one."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "aerial_manip"
# Entry points import their commands lazily so that ``aerial-manip --help`` starts fast;
# they are at the bottom of the graph, where no cycle can pass through them.
LAZY_ALLOWED = {"aerial_manip.cli", "aerial_manip.__main__"}


def _modules(root: Path) -> dict[str, Path]:
    modules = {}
    for path in root.rglob("*.py"):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph(root: Path, *, module_level_only: bool) -> dict[str, set[str]]:
    """module -> the modules of the same package it imports (module level, or anywhere)."""
    modules = _modules(root)
    package = root.name
    graph = {name: set() for name in modules}
    for name, path in modules.items():
        tree = ast.parse(path.read_text())
        nodes = tree.body if module_level_only else list(ast.walk(tree))
        if module_level_only:  # imports under a module-level if/try count too
            nodes = [
                n
                for top in tree.body
                if not isinstance(top, (ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef))
                for n in ast.walk(top)
            ]
        for node in nodes:
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(name, path.name == "__init__.py", node)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            for target in targets:
                while target not in modules and "." in target:
                    target = target.rsplit(".", 1)[0]
                if target in modules and target != name and target.startswith(package):
                    graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), ignoring the
    edges between a package's ``__init__`` and its own submodules (re-exports)."""

    def related(a, b):
        return a.startswith(b + ".") or b.startswith(a + ".")

    edges = {u: {v for v in vs if not related(u, v)} for u, vs in graph.items()}
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(u):
        index[u] = low[u] = len(index)
        stack.append(u)
        on_stack.add(u)
        for v in sorted(edges[u]):
            if v not in index:
                visit(v)
                low[u] = min(low[u], low[v])
            elif v in on_stack:
                low[u] = min(low[u], index[v])
        if low[u] == index[u]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == u:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for u in sorted(edges):
        if u not in index:
            visit(u)
    return found


def test_the_detector_finds_a_cycle(tmp_path):
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "sub" / "__init__.py").write_text("from .b import x\n")
    (package / "a.py").write_text("from .sub.b import x\n")
    (package / "sub" / "b.py").write_text("import pkg.c\nx = 1\n")
    (package / "c.py").write_text("from . import a\n")
    assert cycles(import_graph(package, module_level_only=True)) == [["pkg.a", "pkg.c", "pkg.sub.b"]]
    (package / "c.py").write_text("def f():\n    from . import a\n")
    assert cycles(import_graph(package, module_level_only=True)) == []
    assert cycles(import_graph(package, module_level_only=False)) == [["pkg.a", "pkg.c", "pkg.sub.b"]]


def test_no_module_level_import_cycle_in_the_package():
    assert cycles(import_graph(PACKAGE, module_level_only=True)) == []


def test_no_function_level_import_of_our_own_modules_outside_the_entry_points():
    module_level = import_graph(PACKAGE, module_level_only=True)
    anywhere = import_graph(PACKAGE, module_level_only=False)
    lazy = {
        name: sorted(anywhere[name] - module_level[name])
        for name in anywhere
        if name not in LAZY_ALLOWED and anywhere[name] - module_level[name]
    }
    # The one exception: the optional MuJoCo cross-check, imported only where MuJoCo is.
    assert lazy == {"aerial_manip.bench.run": ["aerial_manip.studies.crossval.mujoco_compare"]}


# The layers of aerial_manip, bottom first: a module imports only from its own layer or the
# ones below (the benchmark measures the loops and studies and writes through report; the
# entry points cli and __main__ sit above them all).
LAYERS = ("core", "physics", "sensors", "control", "loops", "studies", "report", "bench")
ENTRY_POINTS = {"aerial_manip", "aerial_manip.cli", "aerial_manip.__main__"}


def layer_of(module: str) -> int:
    if module in ENTRY_POINTS:
        return len(LAYERS)
    return LAYERS.index(module.split(".")[1])


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    return sorted(f"{m} -> {d}" for m, deps in graph.items() for d in deps if layer_of(d) > layer_of(m))


def test_every_module_sits_in_a_layer():
    names = sorted(import_graph(PACKAGE, module_level_only=False))
    assert [m for m in names if m not in ENTRY_POINTS and m.split(".")[1] not in LAYERS] == []
    top = sorted(p.name for p in PACKAGE.iterdir() if not p.name.startswith(("_", ".")) and p.name != "__pycache__")
    assert top == sorted([*LAYERS, "cli.py"])


def test_imports_run_down_the_layers():
    assert upward_imports(import_graph(PACKAGE, module_level_only=False)) == []


def test_the_layer_check_finds_an_upward_import():
    graph = {
        "aerial_manip.physics.plant": {"aerial_manip.report.plotting"},
        "aerial_manip.cli": {"aerial_manip.core.config"},
        "aerial_manip.report.hover": {"aerial_manip.bench.run"},
        "aerial_manip.bench.run": {"aerial_manip.report.results"},
    }
    assert upward_imports(graph) == [
        "aerial_manip.physics.plant -> aerial_manip.report.plotting",
        "aerial_manip.report.hover -> aerial_manip.bench.run",
    ]
