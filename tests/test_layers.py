"""The packages import one way, along the data's path (README, "Layout"): parsed from the sources.

Each gaitfix module belongs to a layer; a module imports only from its own layer and those below
it, never from ``cli`` unless it is in ``cli``, never from its own package's ``__init__`` (the
package's re-exports are for users), and no chain of imports comes back to where it started.
Imports under ``if TYPE_CHECKING:`` are annotations only and do not count.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import gaitfix

ROOT = Path(gaitfix.__file__).parent

LAYERS = (
    ("errors",),
    ("timing", "signals", "native_stderr", "allocator"),  # process plumbing: no physics, no files
    ("pattern",),
    ("io",),
    ("geometry", "numerics"),
    ("model",),
    ("kinematics",),
    ("dynamics",),
    ("reporting",),
    ("visuals",),
    ("init_robot", "generate"),
    ("compensation",),
    ("replay",),
    ("cli",),
)
"""Bottom to top; the names in one tuple are one layer and do not import each other."""

LAZY_ALLOWED = {
    ("gaitfix.compensation.loop.compiled", "gaitfix.compensation.loop._loop"): "the optional C extension",
    ("gaitfix.reporting.html", "gaitfix.reporting.plots"): "matplotlib only when a page has plots",
    ("gaitfix.replay", "gaitfix.replay.scene"): "MuJoCo only when a replay runs",
    ("gaitfix.replay", "gaitfix.replay.video"): "the video writer only with --video",
    ("gaitfix.replay.scene", "gaitfix.replay.video"): "the renderer only with --video",
}
"""Imports of gaitfix modules inside functions, outside ``cli`` (where they keep ``--help`` fast), and why."""


def _name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_name(path): path for path in sorted([*ROOT.rglob("*.py"), *ROOT.rglob("*.c")])}
"""Every module by name: the Python sources, and the C extensions by their sources (nothing to parse)."""


def _imports(module: str) -> list[tuple[str, bool, int]]:
    """The gaitfix modules ``module`` imports: (name, at module level, line), TYPE_CHECKING blocks left out.
    ``from package import name`` imports the module ``package.name`` when there is one, else the package."""
    path = MODULES[module]
    if path.suffix == ".c":
        return []
    tree = ast.parse(path.read_text(), str(path))
    annotations_only = {id(node) for block in ast.walk(tree) if isinstance(block, ast.If)
                        and getattr(block.test, "id", getattr(block.test, "attr", None)) == "TYPE_CHECKING"
                        for statement in block.body for node in ast.walk(statement)}
    top = {id(node) for node in tree.body}
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if id(node) in annotations_only:
            continue
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
            submodules = [f"{base}.{alias.name}" for alias in node.names if f"{base}.{alias.name}" in MODULES]
            names = submodules if len(submodules) == len(node.names) else [base, *submodules]
        else:
            continue
        found += [(name, id(node) in top, node.lineno) for name in names if name in MODULES and name != module]
    return found


GRAPH = {module: _imports(module) for module in MODULES}


def _layer(module: str) -> int | None:
    """The layer's index of ``gaitfix.<package>…``; None for the package root ``gaitfix`` (its lazy API)."""
    parts = module.split(".")
    if len(parts) == 1:
        return None
    for index, names in enumerate(LAYERS):
        if parts[1] in names:
            return index
    raise LookupError(f"{module}: in no layer of LAYERS")


def test_every_module_is_in_a_layer():
    assert all(_layer(module) is not None for module in MODULES if module != "gaitfix")


@pytest.mark.parametrize("module", sorted(MODULES))
def test_a_module_imports_only_from_its_layer_and_below(module):
    mine = _layer(module)
    if mine is None:
        return
    upward = [f"{name} (line {line}, layer {LAYERS[_layer(name)]})" for name, _, line in GRAPH[module]
              if _layer(name) is not None and _layer(name) > mine]
    assert not upward, f"{module} (layer {LAYERS[mine]}) imports upward: {upward}"
    sideways = [name for name, _, _ in GRAPH[module] if _layer(name) == mine and name.split(".")[1] != module.split(".")[1]]
    assert not sideways, f"{module} imports another package of its layer: {sideways}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.count(".") >= 2 and not m.startswith("gaitfix.cli")))
def test_no_module_imports_its_own_package_init(module):
    """A package's ``__init__`` re-exports for users; inside, modules import each other directly."""
    packages = {module.rsplit(".", k)[0] for k in range(1, module.count("."))}
    through_init = [(name, line) for name, _, line in GRAPH[module]
                    if name in packages and MODULES[name].name == "__init__.py"]
    assert not through_init, f"{module} imports through its package's __init__: {through_init}"


def test_no_import_cycles():
    """Tarjan's strongly connected components of the module graph: every one a single module."""
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []

    def visit(module: str) -> None:
        index[module] = low[module] = len(index)
        stack.append(module)
        on_stack.add(module)
        for name, _, _ in GRAPH[module]:
            if name not in index:
                visit(name)
                low[module] = min(low[module], low[name])
            elif name in on_stack:
                low[module] = min(low[module], index[name])
        if low[module] == index[module]:
            component = []
            while not component or component[-1] != module:
                component.append(stack.pop())
                on_stack.discard(component[-1])
            if len(component) > 1:
                cycles.append(sorted(component))

    for module in MODULES:
        if module not in index:
            visit(module)
    assert cycles == [], cycles


def test_inside_functions_only_the_imports_that_keep_heavy_libraries_out():
    lazy = {(module, name) for module, imports in GRAPH.items() if not module.startswith("gaitfix.cli")
            for name, at_top, _ in imports if not at_top}
    assert lazy <= set(LAZY_ALLOWED), sorted(lazy - set(LAZY_ALLOWED))


def test_the_checks_see_a_bad_import(tmp_path, monkeypatch):
    """The parser itself: an upward import, a lazy one and a cycle, in modules made for the test."""
    fake = {"gaitfix.pattern.fake": tmp_path / "fake.py", "gaitfix.io.other": tmp_path / "other.py"}
    fake["gaitfix.pattern.fake"].write_text("from gaitfix.io import other\n")
    fake["gaitfix.io.other"].write_text("def f():\n    from gaitfix.pattern import fake\n")
    monkeypatch.setitem(MODULES, "gaitfix.pattern.fake", fake["gaitfix.pattern.fake"])
    monkeypatch.setitem(MODULES, "gaitfix.io.other", fake["gaitfix.io.other"])
    assert _imports("gaitfix.pattern.fake") == [("gaitfix.io.other", True, 1)]
    assert _imports("gaitfix.io.other") == [("gaitfix.pattern.fake", False, 2)]
    assert _layer("gaitfix.io.other") > _layer("gaitfix.pattern.fake")


def test_no_package_shadows_the_api_of_the_package_root():
    """``gaitfix.report(pattern, robot)`` is a function: a subpackage of that name would replace it once imported."""
    packages = {module.split(".")[1] for module in MODULES if module.count(".") >= 1}
    assert not packages & set(gaitfix.__all__), packages & set(gaitfix.__all__)
