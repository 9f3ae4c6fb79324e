"""The layers of DESIGN.md hold in the code: every import (module level or inside a function)
points down, ``dem`` and ``fem`` never see each other, and no modules import each other in a
cycle.

Layers, bottom to top: core < contact < dem, fem < coupling < rigs, benchmarks < cli.
The package root ``rutlab`` (its version and the Numba threading layer) may be imported from
anywhere.
"""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "rutlab"
RANK = {"core": 0, "contact": 1, "dem": 2, "fem": 2, "coupling": 3, "rigs": 4, "benchmarks": 4, "cli": 5}
"""Layer of each top-level package of rutlab (DESIGN.md, 'Layers')."""


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path, root: Path) -> list[tuple[str, int]]:
    """(imported rutlab module, line) for every import statement of the file, wherever it sits."""
    name = module_name(path, root)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names if a.name.split(".")[0] == root.name]
        elif isinstance(node, ast.ImportFrom):
            if node.level:                                   # relative: from .x import y
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != root.name:
                continue
            # "from rutlab.dem import forces" imports the module rutlab.dem.forces
            subs = [f"{target}.{a.name}" for a in node.names
                    if (root.parent / Path(*f"{target}.{a.name}".split("."))).with_suffix(".py").is_file()
                    or (root.parent / Path(*f"{target}.{a.name}".split("."))).is_dir()]
            out += [(t, node.lineno) for t in (subs or [target])]
    return out


def layer_violations(root: Path) -> list[str]:
    """Every import that points up a layer or sideways between dem and fem."""
    bad = []
    for path in sorted(root.rglob("*.py")):
        src = module_name(path, root).split(".")
        if len(src) < 2:
            continue                                         # the package root
        for target, line in imports(path, root):
            dst = target.split(".")
            if len(dst) < 2 or dst[1] == src[1]:
                continue
            a, b = RANK.get(src[1]), RANK.get(dst[1])
            if a is None or b is None:
                bad.append(f"{path.relative_to(root.parent)}:{line}: {target}: a package with no layer in RANK")
            elif b > a or (b == a):
                bad.append(f"{path.relative_to(root.parent)}:{line}: {'.'.join(src)} ({src[1]}) imports "
                           f"{target} ({dst[1]}), which is {'above' if b > a else 'beside'} it")
    return bad


def import_cycles(root: Path) -> list[list[str]]:
    """Cycles in the graph of module imports (function-level imports included)."""
    graph: dict[str, set[str]] = {}
    for path in sorted(root.rglob("*.py")):
        name = module_name(path, root)
        graph[name] = {t for t, _ in imports(path, root) if t != name}
    for name in graph:
        graph[name] = {t for t in graph[name] if t in graph and not name.startswith(t + ".")}
    cycles, state = [], {}

    def visit(node, trail):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycles.append(trail[trail.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, trail + [nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    return cycles


def test_every_import_points_down():
    assert layer_violations(SRC) == []


def test_no_import_cycles():
    assert import_cycles(SRC) == []


def _tree(tmp_path, files: dict[str, str]) -> Path:
    root = tmp_path / "rutlab"
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return root


@pytest.mark.parametrize("rel, text, expected", [
    ("core/io.py", "def f():\n    from rutlab.dem import model\n", "core/io.py:2: rutlab.core.io (core) imports "
     "rutlab.dem.model (dem), which is above it"),
    ("dem/model.py", "from rutlab.fem.mesh import Mesh\n", "dem/model.py:1: rutlab.dem.model (dem) imports "
     "rutlab.fem.mesh (fem), which is beside it"),
    ("contact/law.py", "from ..coupling import forces\n", "contact/law.py:1: rutlab.contact.law (contact) imports "
     "rutlab.coupling.forces (coupling), which is above it"),
])
def test_the_layer_check_fails_on_an_upward_or_sideways_import(tmp_path, rel, text, expected):
    files = {"__init__.py": "", "core/__init__.py": "", "dem/__init__.py": "", "fem/__init__.py": "",
             "contact/__init__.py": "", "coupling/__init__.py": "", "coupling/forces.py": "",
             "dem/model.py": "", "fem/mesh.py": "Mesh = 1\n", "core/io.py": "", "contact/law.py": ""}
    files[rel] = text
    root = _tree(tmp_path, files)
    assert layer_violations(root) == ["rutlab/" + expected]


def test_the_cycle_check_finds_a_function_level_cycle(tmp_path):
    root = _tree(tmp_path, {"__init__.py": "", "coupling/__init__.py": "",
                            "coupling/a.py": "from rutlab.coupling import b\n",
                            "coupling/b.py": "def f():\n    from rutlab.coupling.a import g\n"})
    assert import_cycles(root) == [["rutlab.coupling.a", "rutlab.coupling.b", "rutlab.coupling.a"]]
