"""The package table of the README is true: every import between our packages is one the table
allows, every package is in the table, and the supervisor reaches the robot only through
`interfaces` (no `sim`, no `ros` among the execution modules it imports).

Imports are read with :mod:`ast` from the source, lazy ones inside functions included, and
relative imports are resolved, so a module cannot pass by importing late or by ``from ..sim``.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "autosurg"


def package_table(readme: str) -> dict[str, set[str] | str]:
    """``{package: allowed packages}`` from the README's table ("every package" and "every
    package but ..." are kept as text and resolved by :func:`allowed`)."""
    rows: dict[str, set[str] | str] = {}
    start = readme.index("| package | owns | may import |")
    for line in readme[start:].splitlines()[2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        name, may = cells[0].strip("`"), cells[-1]
        rows[name] = may if may.startswith("every package") else set(re.findall(r"`(\w+)`", may))
    return rows


def allowed(table: dict[str, set[str] | str], package: str) -> set[str]:
    may = table[package]
    if isinstance(may, set):
        return may
    return set(table) - {package} - set(re.findall(r"`(\w+)`", may))


def module_name(path: Path, root: Path) -> list[str]:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def imported_modules(path: Path, root: Path) -> set[tuple[str, ...]]:
    """Our modules (as dotted parts under ``root``) that ``path`` imports, at any depth."""
    own = module_name(path, root)
    package = own if path.name == "__init__.py" else own[:-1]
    found: set[tuple[str, ...]] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                target = base + (node.module.split(".") if node.module else [])
                found.add(tuple(target))
                if not node.module:
                    found |= {(*target, alias.name) for alias in node.names}
            elif node.module and node.module.split(".")[0] == root.name:
                target = node.module.split(".")[1:]
                found.add(tuple(target))
                if not target:  # from autosurg import sim
                    found |= {(alias.name,) for alias in node.names}
        elif isinstance(node, ast.Import):
            found |= {tuple(a.name.split(".")[1:]) for a in node.names if a.name.split(".")[0] == root.name}
    return {m for m in found if m}


def violations(root: Path, table: dict[str, set[str] | str]) -> list[str]:
    out = []
    for path in sorted(root.rglob("*.py")):
        parts = module_name(path, root)
        if len(parts) < 2 and path.parent == root:
            continue  # the top-level __init__ / __main__
        package = parts[0]
        ok = allowed(table, package) | {package}
        for target in sorted(imported_modules(path, root)):
            if target[0] not in ok:
                out.append(f"{path.relative_to(root)} imports {'.'.join(target)}")
    return out


def supervisor_closure(root: Path) -> dict[tuple[str, ...], set[tuple[str, ...]]]:
    """Every execution module the supervisor imports, transitively, with what each imports."""
    seen: dict[tuple[str, ...], set[tuple[str, ...]]] = {}
    todo = [("execution", "supervisor")]
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        path = root.joinpath(*module).with_suffix(".py")
        if not path.is_file():
            path = root.joinpath(*module, "__init__.py")
        if not path.is_file():
            continue  # a name imported from a package, not a module
        seen[module] = imported_modules(path, root)
        todo += [m for m in seen[module] if m[0] == "execution"]
    return seen


def test_every_package_is_in_the_table():
    table = package_table((ROOT / "README.md").read_text())
    packages = {p.name for p in SRC.iterdir() if (p / "__init__.py").is_file()}
    assert packages == set(table), (packages - set(table), set(table) - packages)


def test_every_import_between_packages_is_one_the_table_allows():
    table = package_table((ROOT / "README.md").read_text())
    assert violations(SRC, table) == []
    # the reader sees imports: execution wires the modules, reasoning imports world
    seen = {t[0] for p in (SRC / "execution").rglob("*.py") for t in imported_modules(p, SRC)}
    assert {"reasoning", "motion", "perception", "awareness", "sim", "world"} <= seen


def test_the_supervisor_imports_neither_the_simulator_nor_ros():
    closure = supervisor_closure(SRC)
    assert ("execution", "scheduler") in closure and ("execution", "actions") in closure
    reached = {t[0] for imports in closure.values() for t in imports}
    assert "sim" not in reached and "ros" not in reached, {m: i for m, i in closure.items()}


def test_the_checker_finds_a_forbidden_import_in_every_form(tmp_path):
    root = tmp_path / "autosurg"
    for package in ("world", "sim", "motion"):
        (root / package).mkdir(parents=True)
        (root / package / "__init__.py").write_text("")
    (root / "motion" / "a.py").write_text("from ..sim import model\n")
    (root / "motion" / "b.py").write_text("def f():\n    import autosurg.sim.faults\n")
    (root / "motion" / "c.py").write_text("from autosurg import sim\nfrom . import a\nfrom autosurg.world import x\n")
    table = package_table(
        "| package | owns | may import |\n|---|---|---|\n| `world` | | nothing of ours |\n"
        "| `sim` | | `world` |\n| `motion` | | `world` |\n"
    )
    found = violations(root, table)
    assert found == [
        "motion/a.py imports sim",
        "motion/b.py imports sim.faults",
        "motion/c.py imports sim",
    ], found
    table_all = package_table(
        "| package | owns | may import |\n|---|---|---|\n| `world` | | nothing of ours |\n"
        "| `sim` | | every package but `motion` |\n| `motion` | | every package |\n"
    )
    assert allowed(table_all, "sim") == {"world"} and allowed(table_all, "motion") == {"world", "sim"}
