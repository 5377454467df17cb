"""The package layout: imports only go down (cli -> studies -> visualization -> simulation ->
models -> the package's utilities -> controllers), and controllers never see Pinocchio."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Rank of each part: a module may import parts of lower or equal rank only.
RANKS = {
    "controllers": 0,
    "twolink_pin.util": 1,  # exceptions, numbers, limits, outputs, interrupts
    "twolink_pin.models": 2,
    "twolink_pin.simulation": 3,
    "twolink_pin.visualization": 4,
    "twolink_pin.studies": 5,
    "twolink_pin.cli": 6,
}


def part_of(module: str) -> str | None:
    if module == "controllers" or module.startswith("controllers."):
        return "controllers"
    if not (module == "twolink_pin" or module.startswith("twolink_pin.")):
        return None
    parts = module.split(".")
    if len(parts) >= 2 and f"twolink_pin.{parts[1]}" in RANKS:
        return f"twolink_pin.{parts[1]}"
    return "twolink_pin.util" if len(parts) == 2 else None


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imported(path: Path) -> list[str]:
    """Absolute names of every module imported by ``path`` (relative imports resolved)."""
    tree = ast.parse(path.read_text())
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
        assert not target.startswith(("pinocchio", "twolink_pin")), (path.name, target)


@pytest.mark.parametrize("package", ["twolink_pin", "controllers"])
def test_public_names_resolve_once(package):
    import importlib

    module = importlib.import_module(package)
    assert len(set(module.__all__)) == len(module.__all__)
    for name in module.__all__:
        assert getattr(module, name) is not None, name
