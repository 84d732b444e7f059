"""The architecture of fest: one folder per layer, imports only downward, no cycle.

Every ``import`` and ``from ... import`` of every module under ``fest/`` is read with ``ast``,
those inside functions included, so a function-level import cannot hide a cycle or an
upward arrow. ``fest/__init__.py`` (lazy public names) and ``cli`` (imports the selected
command) are the only places that may use ``importlib``; an outside package (an optional
extra, matplotlib's pyplot) may still be imported inside a function.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

FEST = Path(__file__).resolve().parents[1] / "fest"

#: The rank of each layer: a module may import only modules of a lower or equal rank.
RANKS = {
    "errors": 0, "settings": 0, "checks": 0,
    "models": 1, "domains": 2, "structures": 3, "learning": 4, "serialize": 5,
    "experiments": 6, "teaching": 7, "commands": 8, "cli": 9, "__main__": 10,
}
#: Modules allowed to import with importlib (lazy public names, the selected command).
IMPORTLIB_ALLOWED = {"fest", "fest.cli"}


def _module_name(path: Path) -> str:
    parts = path.relative_to(FEST.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(FEST.rglob("*.py"))}


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The fest module an import name refers to (``fest.models.dp.value_iteration`` -> module)."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def _imports(path: Path, modules: dict[str, Path]) -> list[tuple[str, int, bool]]:
    """(imported fest module, line, inside a function) of each import in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            names: list[str] = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom) and child.module and child.level == 0:
                names = [f"{child.module}.{a.name}" for a in child.names]
            for name in names:
                target = _resolve(name, modules) if name.split(".")[0] == "fest" else None
                found.append((target or name, child.lineno, in_function))
            visit(child, inner)

    visit(tree, False)
    return found


def _rank(module: str) -> int | None:
    parts = module.split(".")
    return RANKS.get(parts[1]) if len(parts) > 1 else None


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: {t for t, _, _ in _imports(path, modules) if t in modules and t != name}
            for name, path in modules.items()}


def test_every_module_belongs_to_a_layer() -> None:
    unplaced = [m for m in _modules() if m != "fest" and _rank(m) is None]
    assert unplaced == [], f"modules outside the layers: {unplaced}"


def test_imports_only_go_downward() -> None:
    modules = _modules()
    upward = []
    for name, path in modules.items():
        if name == "fest":
            continue  # the lazy public names point into every layer
        for target, line, _ in _imports(path, modules):
            if target in modules and target != "fest" and _rank(target) > _rank(name):
                upward.append(f"{path.relative_to(FEST.parent)}:{line} imports {target}")
    assert upward == [], "upward imports:\n" + "\n".join(upward)


def test_no_import_cycle() -> None:
    graph = _graph()
    graph.pop("fest")
    state: dict[str, int] = {}  # 1: on the stack, 2: done
    cycles = []

    def walk(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if nxt == "fest":
                continue
            if state.get(nxt) == 1:
                cycles.append(" -> ".join([*stack[stack.index(nxt):], nxt]))
            elif nxt not in state:
                walk(nxt, [*stack, nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            walk(node, [node])
    assert cycles == [], "import cycles:\n" + "\n".join(cycles)


def test_no_function_level_import_of_fest_and_no_importlib_dodge() -> None:
    modules = _modules()
    hidden = []
    for name, path in modules.items():
        for target, line, in_function in _imports(path, modules):
            where = f"{path.relative_to(FEST.parent)}:{line}"
            if target in ("importlib", "importlib.import_module") \
                    and name not in IMPORTLIB_ALLOWED:
                hidden.append(f"{where} uses importlib")
            elif in_function and target.split(".")[0] == "fest":
                hidden.append(f"{where} imports {target} inside a function")
    assert hidden == [], "\n".join(hidden)


@pytest.mark.parametrize(("importer", "imported", "allowed"), [
    ("fest.models.dp", "fest.errors", True),
    ("fest.structures.est", "fest.models.mdp", True),
    ("fest.models.mdp", "fest.structures.est", False),
    ("fest.experiments.claims", "fest.teaching.figures", False),
    ("fest.commands.run", "fest.teaching.drawings", True),
])
def test_the_rank_rule_itself(importer: str, imported: str, allowed: bool) -> None:
    assert (_rank(imported) <= _rank(importer)) is allowed
