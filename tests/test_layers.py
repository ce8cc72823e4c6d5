"""The package's import graph: no cycle, and no arrow up the layers of CONTRIBUTING.md.

Every ``import`` of the package is read with :mod:`ast`, at the top of a module and inside
functions alike (an import put inside a function is still a dependency); imports under
``if TYPE_CHECKING:`` are type annotations only and are left out.  The layers are read from
the table under "## Layers" in CONTRIBUTING.md, so the page and the test cannot drift apart.
"""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "pegtutor"


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _type_checking_only(node: ast.AST) -> bool:
    test = node.test if isinstance(node, ast.If) else None
    return isinstance(test, ast.Name | ast.Attribute) and "TYPE_CHECKING" in ast.unparse(test)


def _imports(tree: ast.AST):
    """The Import/ImportFrom nodes of ``tree``, anywhere but under ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _type_checking_only(node):
            stack.extend(node.orelse)
            continue
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        stack.extend(ast.iter_child_nodes(node))


@functools.cache
def import_graph(root: Path) -> dict[str, set[str]]:
    """``{module: modules of the package it imports}`` for the package in the folder ``root``."""
    top = root.name
    files = {module_name(p, root): p for p in root.rglob("*.py")}
    graph = {}
    for name, path in files.items():
        is_pkg = path.name == "__init__.py"
        targets = set()
        for node in _imports(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets |= {a.name for a in node.names}
                continue
            base = node.module or ""
            if node.level:  # relative: from its package, one level up per extra dot
                pkg = name.split(".") if is_pkg else name.split(".")[:-1]
                pkg = pkg[: len(pkg) - node.level + 1]
                base = ".".join([*pkg, base] if base else pkg)
            for alias in node.names:  # `from pkg import module` names the module itself
                sub = f"{base}.{alias.name}"
                targets.add(sub if sub in files else base)
        graph[name] = {
            t for t in targets if t in files and t != name and (t == top or t.startswith(top + "."))
        }
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as ``[a, b, ..., a]``, or None."""
    state: dict[str, int] = {}  # 1 on the current path, 2 finished
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        state[node] = 2
        path.pop()
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def read_layers(text: str, top: str = "pegtutor") -> list[tuple[str, list[str]]]:
    """The rows ``| N name | `module`, `package.*`, ... |`` of the section "## Layers"."""
    section = text.split("## Layers", 1)[1].split("\n## ", 1)[0]
    layers = []
    for line in section.splitlines():
        row = re.match(r"\|\s*(\d+)\s+([^|]+)\|([^|]+)\|", line)
        if row:
            names = [f"{top}.{n}" if n != top else n for n in re.findall(r"`([^`]+)`", row[3])]
            layers.append((row[2].strip(), names))
    return layers


def layer_of(module: str, layers: list[tuple[str, list[str]]]) -> int | None:
    """The index of the layer that lists ``module`` (``pkg.*`` lists a package and all in it)."""
    for i, (_, names) in enumerate(layers):
        for n in names:
            if module == n or (n.endswith(".*") and (module + ".").startswith(n[:-1])):
                return i
            if n.endswith(".*") and module == n[:-2]:
                return i
    return None


def upward_arrows(graph, layers) -> list[str]:
    out = []
    for a in sorted(graph):
        for b in sorted(graph[a]):
            la, lb = layer_of(a, layers), layer_of(b, layers)
            if la is not None and lb is not None and lb > la:
                out.append(f"{a} ({layers[la][0]}) imports {b} ({layers[lb][0]})")
    return out


LAYERS = read_layers((ROOT / "CONTRIBUTING.md").read_text(encoding="utf-8"))


def test_the_layers_are_documented_in_order():
    assert [name for name, _ in LAYERS] == [
        "leaves",
        "maths",
        "tasks",
        "algorithms",
        "widgets and exercises",
        "experiments, classroom, CLI",
    ]


def test_every_module_has_a_layer():
    graph = import_graph(PACKAGE)
    assert [m for m in sorted(graph) if layer_of(m, LAYERS) is None] == []


def test_the_package_has_no_import_cycle():
    assert find_cycle(import_graph(PACKAGE)) is None


def test_no_import_runs_up_the_layers():
    assert upward_arrows(import_graph(PACKAGE), LAYERS) == []


def test_the_leaves_import_nothing_of_the_package():
    graph = import_graph(PACKAGE)
    leaves = [m for m in graph if layer_of(m, LAYERS) == 0]
    assert "pegtutor.storage" in leaves
    assert {m: graph[m] - set(leaves) for m in leaves if graph[m] - set(leaves)} == {}
    assert graph["pegtutor.storage"] == set()


# -- the checks catch what they are for ----------------------------------------------------------
def plant(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "pkg"
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root


PLANTED_LAYERS = read_layers(
    "## Layers\n\n| layer | modules |\n|---|---|\n| 1 low | `a`, `b` |\n| 2 high | `sub.*` |\n",
    top="pkg",
)


def test_a_planted_cycle_through_a_function_level_import_is_found(tmp_path):
    root = plant(
        tmp_path,
        {
            "__init__.py": "",
            "a.py": "from pkg.b import f\n",
            "b.py": "def f():\n    from pkg import a  # late, still an arrow\n    return a\n",
        },
    )
    assert import_graph(root) == {"pkg": set(), "pkg.a": {"pkg.b"}, "pkg.b": {"pkg.a"}}
    assert find_cycle(import_graph(root)) == ["pkg.a", "pkg.b", "pkg.a"]


def test_a_type_checking_import_is_not_an_arrow(tmp_path):
    body = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.b import f\n"
    root = plant(tmp_path, {"__init__.py": "", "a.py": body, "b.py": "import pkg.a\n"})
    assert find_cycle(import_graph(root)) is None


@pytest.mark.parametrize("late", [False, True])
def test_a_planted_upward_arrow_is_found(tmp_path, late):
    line = "from pkg.sub.c import g\n"
    a = ("def f():\n    " + line) if late else line
    root = plant(
        tmp_path,
        {
            "__init__.py": "",
            "a.py": a,
            "b.py": "",
            "sub/__init__.py": "",
            "sub/c.py": "import pkg.b\n",
        },
    )
    assert upward_arrows(import_graph(root), PLANTED_LAYERS) == [
        "pkg.a (low) imports pkg.sub.c (high)"
    ]
