"""Every reference in gaitfix's docstrings and comments points to something in the repository.

Two kinds of reference are checked, read from the sources as text (docstrings and comments alike):

- a README section in quotes after ``README`` (``README, "Layout"``) begins one of its headings or
  is one of its bold items;
- a path ``docs/NAME.md`` (or a bare ``method.md``, ``gait-pattern.md``, ``robot-config.md``,
  ``performance.md``) names a file of ``docs/``; a section given after it in quotes
  (``docs/method.md, "Limits"``) is one of that file's headings;
- a Sphinx role ``:mod:``, ``:func:``, ``:class:``, ``:data:``, ``:meth:``, ``:attr:``, ``:exc:``
  names a module, or an attribute reachable from one by import: absolute (``gaitfix.io.read_pattern``),
  relative to the module the reference is in (``compensate``, ``.compiled``), to the class it is
  written in (``Stacks.placements`` or ``placements`` inside ``Stacks``), or a standard-library name
  (``OSError``, ``io.BytesIO``). Dataclass and annotated fields and the ``self.NAME`` a class's
  methods assign count as its attributes; names imported under ``if TYPE_CHECKING:`` count as the
  module's.
"""

from __future__ import annotations

import ast
import builtins
import functools
import importlib
import inspect
import re
import textwrap
from pathlib import Path

import pytest

import gaitfix

PACKAGE = Path(gaitfix.__file__).parent
ROOT = PACKAGE.parent
DOCS = ROOT / "docs"

ROLE = re.compile(r":(mod|func|class|data|meth|attr|exc):`([^`]+)`")
README_SECTION = re.compile(r"README,?\s+\"([^\"]+)\"")
"""A README section named in quotes after ``README``: a heading it begins, or a bold ``**item**``."""
DOC_PATH = re.compile(r"(?:docs/)?\b([a-z][a-z-]*\.md)\b(?:[,;:]?\s+\"([^\"]+)\")?")
"""A markdown file's name, with ``docs/`` or without, and the quoted section that may follow it."""


def _sources() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py")) + sorted(PACKAGE.rglob("*.c"))


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _classes_by_line(path: Path) -> list[tuple[int, int, list[str]]]:
    """(first line, last line, nested class names) of every class in a Python source."""
    if path.suffix != ".py":
        return []
    spans: list[tuple[int, int, list[str]]] = []

    def visit(node: ast.AST, outer: list[str]) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.ClassDef):
                names = [*outer, child.name]
                spans.append((child.lineno, child.end_lineno or child.lineno, names))
                visit(child, names)
            else:
                visit(child, outer)

    visit(ast.parse(path.read_text(encoding="utf-8")), [])
    return spans


@functools.cache
def _instance_attributes(klass: type) -> frozenset[str]:
    """The names a class's methods assign as ``self.NAME`` (instance attributes)."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
    except (OSError, TypeError):
        return frozenset()
    return frozenset(node.attr for node in ast.walk(tree)
                     if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store)
                     and isinstance(node.value, ast.Name) and node.value.id == "self")


@functools.cache
def _annotation_imports(module_name: str) -> dict[str, str]:
    """The names a module imports under ``if TYPE_CHECKING:`` (for annotations), to their dotted targets."""
    module = importlib.import_module(module_name)
    names: dict[str, str] = {}
    for node in ast.walk(ast.parse(Path(module.__file__).read_text(encoding="utf-8"))):
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", None)) == "TYPE_CHECKING":
            for statement in node.body:
                if isinstance(statement, ast.ImportFrom) and statement.module and not statement.level:
                    for alias in statement.names:
                        names[alias.asname or alias.name] = f"{statement.module}.{alias.name}"
    return names


def _has(owner: object, name: str) -> tuple[bool, object]:
    """Whether ``owner`` has ``name`` as an attribute, a dataclass field, an annotated member or an
    instance attribute its methods assign."""
    if hasattr(owner, name):
        return True, getattr(owner, name)
    for klass in getattr(owner, "__mro__", ()):
        if (name in getattr(klass, "__dataclass_fields__", {}) or name in getattr(klass, "__annotations__", {})
                or name in _instance_attributes(klass)):
            return True, None
    return False, None


def _walk(start: object, dotted: list[str]) -> bool:
    """Whether ``start.a.b…`` exists, importing submodules of packages on the way."""
    here = start
    for name in dotted:
        found, value = _has(here, name)
        if not found and isinstance(here, type(gaitfix)):
            try:
                value, found = importlib.import_module(f"{here.__name__}.{name}"), True
            except ImportError:
                found = False
        if not found:
            return False
        if value is None:  # a field without a class-level value: nothing further to walk
            return name == dotted[-1]
        here = value
    return True


def _absolute(target: str) -> bool:
    """Whether ``target`` names a module or an attribute of one, by import."""
    parts = target.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            module = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        return _walk(module, parts[cut:])
    return _walk(builtins, parts)


def resolves(target: str, module_name: str, classes: list[str]) -> bool:
    """Whether a role's target resolves from the module (and the classes) it is written in."""
    target = target.strip()
    if "<" in target and target.endswith(">"):  # "title <target>"
        target = target[target.index("<") + 1 : -1]
    target = target.lstrip("~!").rstrip("()")
    module = importlib.import_module(module_name)
    if target.startswith("."):
        package = module_name if module.__file__.endswith("__init__.py") else module_name.rpartition(".")[0]
        return _absolute(package + target) or _absolute(module_name + target)
    parts = target.split(".")
    for depth in range(len(classes), 0, -1):  # innermost class first
        if _walk(module, [*classes[:depth], *parts]):
            return True
    if _walk(module, parts) or _absolute(target):
        return True
    imported = _annotation_imports(module_name).get(parts[0])
    return imported is not None and _absolute(".".join([imported, *parts[1:]]))


def _role_references() -> list[tuple[str, int, str, str, list[str]]]:
    found = []
    for path in _sources():
        text = path.read_text(encoding="utf-8")
        spans = _classes_by_line(path)
        module_name = _module_name(path) if path.suffix == ".py" else _module_name(path).rpartition(".")[0]
        for match in ROLE.finditer(text):
            line = text.count("\n", 0, match.start()) + 1
            inside = [names for first, last, names in spans if first <= line <= last]
            classes = max(inside, key=len) if inside else []
            found.append((str(path.relative_to(ROOT)), line, match.group(2), module_name, classes))
    return found


def _headings(path: Path) -> set[str]:
    """A markdown file's headings without their ``#`` marks."""
    return {line.lstrip("#").strip() for line in path.read_text(encoding="utf-8").splitlines() if line.startswith("#")}


def _doc_references() -> list[tuple[str, int, str, str | None]]:
    found = []
    for path in _sources():
        text = path.read_text(encoding="utf-8")
        for match in DOC_PATH.finditer(text):
            line = text.count("\n", 0, match.start()) + 1
            section = " ".join(match.group(2).split()) if match.group(2) else None
            found.append((str(path.relative_to(ROOT)), line, match.group(1), section))
    return found


def _readme_references() -> list[tuple[str, int, str]]:
    found = []
    for path in _sources():
        text = path.read_text(encoding="utf-8")
        for match in README_SECTION.finditer(text):
            line = text.count("\n", 0, match.start()) + 1
            found.append((str(path.relative_to(ROOT)), line, " ".join(match.group(1).split())))
    return found


ROLES = _role_references()
DOC_PATHS = _doc_references()
README_SECTIONS = _readme_references()

def _params(rows, target_index):
    """``rows`` as pytest params, each named by its file, line and target."""
    return [pytest.param(*row, id=f"{row[0]}:{row[1]}:{row[target_index]}") for row in rows]


def test_references_are_found():
    """The scan sees the references (a broken pattern would pass every check below vacuously)."""
    assert len(ROLES) > 300
    assert len(DOC_PATHS) > 30


@pytest.mark.parametrize(("where", "line", "target", "module", "classes"), _params(ROLES, 2))
def test_role_target_resolves(where, line, target, module, classes):
    assert resolves(target, module, classes), (
        f"{where}:{line}: `{target}` is neither a module nor an attribute reachable from {module}"
        + (f" or its class {'.'.join(classes)}" if classes else "") + " by import")


@pytest.mark.parametrize(("where", "line", "name", "section"), _params(DOC_PATHS, 2))
def test_doc_reference_exists(where, line, name, section):
    path = DOCS / name
    assert path.is_file(), f"{where}:{line}: {name} is not in docs/ ({sorted(p.name for p in DOCS.glob('*.md'))})"
    if section is not None:
        assert section in _headings(path), (
            f"{where}:{line}: {name} has no section {section!r} (its headings: {sorted(_headings(path))})")


@pytest.mark.parametrize(("where", "line", "section"), _params(README_SECTIONS, 2))
def test_readme_section_exists(where, line, section):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    headings = [h for h in _headings(ROOT / "README.md")]
    assert any(h.startswith(section) for h in headings) or f"**{section}**" in text, (
        f"{where}:{line}: README has no section or bold item {section!r}")


def test_markdown_links_resolve():
    """The README's ``docs/…`` paths and the relative links between the docs point to files that exist."""
    missing = []
    for page in [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]:
        text = page.read_text(encoding="utf-8")
        targets = re.findall(r"\]\(([^)#\s]+)", text)  # [text](target)
        if page.name == "README.md":
            targets += re.findall(r"\b(docs/[\w./-]+\.md)\b", text)
        missing += [f"{page.relative_to(ROOT)}: {t}" for t in targets
                    if "://" not in t and not (page.parent / t).exists()]
    assert not missing, missing


FILE_PATH = re.compile(r"\b((?:[\w-]+/)*[\w-]+\.(?:py|c|json|toml))\b")
"""A repository file named in prose: ``tests/geometry/test_lie.py``, ``schemas/robot.schema.json``, ``knee/stage.py``."""


def _missing_files(text: str, roots: tuple[Path, ...]) -> list[str]:
    return sorted({name for name in FILE_PATH.findall(text) if "/" in name
                   and not any((root / name).exists() for root in roots)})


def test_file_paths_in_sources_exist():
    """Paths like ``tests/geometry/test_lie.py`` or ``schemas/robot.schema.json`` in gaitfix's sources name files that exist."""
    tops = ("tests/", "gaitfix/", "schemas/", "samples/", "docs/")  # not examples like ``a.csv/out.json``
    missing = {str(path.relative_to(ROOT)): found for path in _sources()
               if (found := [f for f in _missing_files(path.read_text(encoding="utf-8"), (ROOT,)) if f.startswith(tops)])}
    assert not missing, missing


def test_file_paths_in_docs_exist():
    """The modules, schemas and tests docs/ names exist (paths from the repository or from ``gaitfix/``), so a
    renamed module cannot leave the docs behind."""
    missing = {page.name: found for page in sorted(DOCS.glob("*.md"))
               if (found := _missing_files(page.read_text(encoding="utf-8"), (ROOT, PACKAGE)))}
    assert not missing, missing


def test_resolver_rejects_what_does_not_exist():
    """The resolver is not a yes-machine: a missing module, attribute or class member fails."""
    assert not resolves("gaitfix.compensation.feedback", "gaitfix.compensation.loop.feedforward", [])
    assert not resolves("no_such_function", "gaitfix.io", [])
    assert not resolves("GaitPattern.no_such_member", "gaitfix.pattern.gait_pattern", [])
    assert resolves("GaitPattern.row", "gaitfix.pattern.gait_pattern", [])
    assert resolves("io.BytesIO", "gaitfix.io.mcapfile", [])
