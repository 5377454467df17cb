"""The package layout: imports only go down (cli -> studies -> visualization -> simulation ->
models -> the package's utilities -> controllers), and controllers never see Pinocchio."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Rank of each part: a module may import parts of lower or equal rank only.
RANKS = {
    "twolink_pin.controllers": 0,  # the repository's controllers/ folder
    "twolink_pin.util": 1,  # exceptions, numbers, limits, outputs, interrupts
    "twolink_pin.models": 2,
    "twolink_pin.simulation": 3,
    "twolink_pin.visualization": 4,
    "twolink_pin.studies": 5,
    "twolink_pin.cli": 6,
}


def part_of(module: str) -> str | None:
    if not (module == "twolink_pin" or module.startswith("twolink_pin.")):
        return None
    parts = module.split(".")
    if len(parts) >= 2 and f"twolink_pin.{parts[1]}" in RANKS:
        return f"twolink_pin.{parts[1]}"
    return "twolink_pin.util" if len(parts) == 2 else None


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[0] == "controllers":  # installed as twolink_pin.controllers (pyproject.toml)
        parts.insert(0, "twolink_pin")
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _without_type_checking(tree: ast.Module) -> ast.Module:
    """``tree`` less its ``if TYPE_CHECKING:`` blocks (imports for annotations only)."""
    for node in ast.walk(tree):
        for field in ("body", "orelse"):
            block = getattr(node, field, None)
            if isinstance(block, list):
                setattr(node, field, [n for n in block if not _is_type_checking(n)])
    return tree


def _is_type_checking(node: ast.AST) -> bool:
    return (
        isinstance(node, ast.If)
        and isinstance(node.test, (ast.Name, ast.Attribute))
        and ast.unparse(node.test).endswith("TYPE_CHECKING")
    )


def imported(path: Path, *, type_checking: bool = True) -> list[str]:
    """Absolute names of every module imported by ``path`` (relative imports resolved);
    ``type_checking=False`` leaves out imports under ``if TYPE_CHECKING:``."""
    tree = ast.parse(path.read_text())
    if not type_checking:
        tree = _without_type_checking(tree)
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.append(target)
            out += [f"{target}.{a.name}" for a in node.names]
    return out


SOURCES = sorted((ROOT / "twolink_pin").rglob("*.py")) + sorted((ROOT / "controllers").glob("*.py"))


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_only_go_down(path):
    here = part_of(module_name(path))
    if module_name(path) == "twolink_pin":  # the package's lazy re-exports
        return
    for target in imported(path):
        there = part_of(target)
        if there is None or there == here:
            continue
        assert RANKS[there] <= RANKS[here], f"{module_name(path)} imports {target} (upward)"


@pytest.mark.parametrize("path", sorted((ROOT / "controllers").glob("*.py")), ids=lambda p: p.name)
def test_controllers_never_import_pinocchio_or_twolink_pin(path):
    for target in imported(path):
        if target.startswith("twolink_pin.controllers"):
            continue  # its own modules
        assert not target.startswith(("pinocchio", "twolink_pin")), (path.name, target)


def test_no_top_level_controllers_import():
    """The folder is installed as ``twolink_pin.controllers``: a bare ``import controllers``
    works only from the repository root, and would pick another distribution's package."""
    paths = [*SOURCES, *ROOT.glob("tests/*.py"), *ROOT.glob("examples/*.py")]
    paths += list(ROOT.glob("benchmarks/*.py"))
    for path in paths:
        for target in imported(path):
            assert not (target == "controllers" or target.startswith("controllers.")), (
                f"{path.relative_to(ROOT)} imports {target}"
            )


def _import_graph(*, type_checking: bool) -> dict[str, set[str]]:
    """Module -> the package modules it imports (at run time, or also under TYPE_CHECKING)."""
    names = {module_name(p): p for p in SOURCES}
    graph: dict[str, set[str]] = {}
    for name, path in names.items():
        targets = set()
        for target in imported(path, type_checking=type_checking):
            while target and target not in names:
                target = target.rpartition(".")[0]
            if target and target != name and target not in ("twolink_pin",):
                targets.add(target)
        graph[name] = targets
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return out


@pytest.mark.parametrize("type_checking", [False, True], ids=["run_time", "type_checking"])
def test_no_import_cycles(type_checking):
    """No two modules import each other, directly or through others (a package's
    ``__init__`` re-exports are left out: they import their own modules lazily)."""
    graph = _import_graph(type_checking=type_checking)
    inits = {module_name(p) for p in SOURCES if p.name == "__init__.py"}
    graph = {k: {t for t in v if t not in inits} for k, v in graph.items() if k not in inits}
    assert _cycles(graph) == []


@pytest.mark.parametrize("package", ["twolink_pin", "twolink_pin.controllers"])
def test_public_names_resolve_once(package):
    import importlib

    module = importlib.import_module(package)
    assert len(set(module.__all__)) == len(module.__all__)
    for name in module.__all__:
        assert getattr(module, name) is not None, name
