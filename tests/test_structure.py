"""The structure of src/sbtwb_sim: function length, the import graph's layers, one home per default.

These tests read the source as text (the standard library's ``ast``); they run nothing of the
project. Their expectations are the developers' guide's rules, not this code's output.
"""

from __future__ import annotations

import ast
import pathlib
import re

import pytest

SRC = pathlib.Path(__file__).resolve().parent.parent / "src" / "sbtwb_sim"
PACKAGE = "sbtwb_sim"
MAX_FUNCTION_LINES = 80

# The floors of the house, lowest first. A module may import from its own floor or a lower one,
# never from a higher one. Each entry is a module path below sbtwb_sim (a package covers its
# submodules); the longest matching entry decides.
FLOORS: tuple[tuple[str, ...], ...] = (
    (
        "errors",
        "formatting",
        "poles",
        "realization",
        "paths",
        "fileio",
        "schema",
        "plotting",
        "testpoints",
        "workers",
    ),
    ("plant", "settings", "wheel_parameters", "reduction", "analysis", "riding"),
    ("bicycle",),
    ("controllers", "discrete", "sim"),
    ("physics", "sensors", "task"),
    ("loop",),
    ("capture", "validation", "design", "export", "recording", "paper", "ident"),
    ("campaign",),
    ("envs",),
    ("learn",),
    ("commands", "cli", "__init__", "__main__"),
)


def _modules() -> dict[str, pathlib.Path]:
    out = {}
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__" and len(parts) > 1:
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _floor(module: str) -> int:
    best, floor = -1, None
    for level, names in enumerate(FLOORS):
        for name in names:
            if (module == name or module.startswith(name + ".")) and len(name) > best:
                best, floor = len(name), level
    if floor is None:
        raise AssertionError(f"module {module!r} has no floor in FLOORS: add it")
    return floor


def _imports(module: str, path: pathlib.Path) -> set[str]:
    """Modules of the package that ``module`` imports (at any depth of its code)."""
    tree = ast.parse(path.read_text())
    is_package = path.name == "__init__.py"
    here = module.split(".") if is_package else module.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)] if node.level > 1 else here
                stem = ".".join([*base, node.module] if node.module else base)
                names = [stem] + [f"{stem}.{a.name}" if stem else a.name for a in node.names]
                names = [f"{PACKAGE}.{n}" if n else PACKAGE for n in names]
            else:
                stem = node.module or ""
                names = [stem] + [f"{stem}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            if name == PACKAGE or not name.startswith(PACKAGE + "."):
                continue
            target = name[len(PACKAGE) + 1 :]
            while target and target not in MODULES:
                target = target.rpartition(".")[0]
            if target and target != module:
                found.add(target)
    return found


GRAPH = {m: _imports(m, p) for m, p in MODULES.items()}


def test_no_function_in_src_is_over_80_lines() -> None:
    long = []
    for path in sorted(SRC.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name} ({lines})")
    assert not long, "functions over 80 lines:\n" + "\n".join(long)


def test_every_import_points_down_or_sideways() -> None:
    upward = [
        f"{m} (floor {_floor(m)}) imports {t} (floor {_floor(t)})"
        for m, targets in sorted(GRAPH.items())
        if not m.startswith("__") and m not in ("cli",)
        for t in sorted(targets)
        if _floor(t) > _floor(m)
    ]
    assert not upward, "\n".join(upward)


def test_the_import_graph_has_no_cycle() -> None:
    # A package's __init__ re-exporting its own submodules is not a cycle between rooms.
    def edges(m: str) -> set[str]:
        return {t for t in GRAPH[m] if not t.startswith(m + ".")}

    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for t in sorted(edges(m)):
            if state.get(t) == 1:
                return [*stack[stack.index(t) :], t]
            if t not in state and (cycle := visit(t)):
                return cycle
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(GRAPH):
        if m not in state and (cycle := visit(m)):
            pytest.fail("import cycle: " + " -> ".join(cycle))


def test_the_supply_default_is_defined_once() -> None:
    """The 15 V supply is a number in exactly one place of src: a float literal 15.0, or "15 V" in
    a string that is not documentation (docstrings, attribute docstrings and comments aside)."""
    places = []
    pattern = re.compile(r"(?<![\w.{])15(\.0*)? ?V\b")
    for path in sorted(SRC.rglob("*.py")):
        tree = ast.parse(path.read_text())
        documentation = {
            id(n.value)
            for n in ast.walk(tree)
            if isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant)
        }
        for node in ast.walk(tree):
            if not isinstance(node, ast.Constant) or id(node) in documentation:
                continue
            value = node.value
            if isinstance(value, float) and value == 15.0:
                places.append(f"{path.relative_to(SRC)}:{node.lineno}")
            elif isinstance(value, str) and pattern.search(value):
                places.append(f"{path.relative_to(SRC)}:{node.lineno} (text)")
    assert len(places) == 1, "15 V appears in: " + ", ".join(places)
