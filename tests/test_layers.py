"""One direction of flow between the rooms of the package, checked on its import graph."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "stewart_opt"
# Each room may import only the rooms of earlier levels; rooms of one level do not import each
# other. A room is a subpackage or a top-level module. The front door of optimization/ uses
# convex/; the black-box search and the convex side are siblings (neither imports the other).
LEVELS = [
    {"errors"},
    {"_validate", "_imports", "_results", "_environment"},
    {"model"},
    {"analysis"},
    {"problem"},
    {"convex"},
    {"optimization"},
    {"distributed"},
    {"report"},
    {"examples"},
    {"cli"},
]
LEVEL = {room: i for i, rooms in enumerate(LEVELS) for room in rooms}


def modules() -> dict[str, Path]:
    """Dotted module name (under stewart_opt) -> file, for every module of the package."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def walk(tree: ast.AST):
    """Every node, leaving out ``if TYPE_CHECKING:`` blocks (names for annotations, not imports)."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            continue
        yield node
        yield from walk(node)


def imports(name: str, path: Path) -> set[str]:
    """Modules of the package that ``name`` imports, relative imports resolved, ``from . import x`` included."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    known = modules()
    out = set()
    for node in walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[: len(package) - node.level + 1] + (node.module.split(".") if node.module else [])
            for alias in node.names:
                candidate = ".".join([*base, alias.name])
                out.add(candidate if candidate in known else ".".join(base))
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("stewart_opt."):
            out.add(node.module.removeprefix("stewart_opt."))
        elif isinstance(node, ast.Import):
            out |= {a.name.removeprefix("stewart_opt.") for a in node.names if a.name.startswith("stewart_opt.")}
    return {m for m in out if m}


def room(name: str) -> str:
    return name.split(".")[0]


def test_every_room_is_placed():
    rooms = {room(m) for m in modules() if m} - {"__main__"}
    assert rooms == set(LEVEL), rooms ^ set(LEVEL)


def test_rooms_import_only_earlier_levels():
    for name, path in modules().items():
        if not name or name == "__main__":
            continue  # the package's own __init__ gathers the public names of every room
        for other in imports(name, path):
            if room(other) == room(name):
                continue
            assert LEVEL[room(other)] < LEVEL[room(name)], f"stewart_opt.{name} imports stewart_opt.{other}"


def reachable(start: str) -> set[str]:
    known = modules()
    seen, todo = set(), [start]
    while todo:
        name = todo.pop()
        if name in seen or name not in known:
            continue
        seen.add(name)
        todo += imports(name, known[name])
    return seen


def test_parsing_a_problem_file_needs_no_analysis():
    pulled = {room(m) for m in reachable("problem._file")}
    assert "analysis" not in pulled, sorted(reachable("problem._file"))


def test_convex_and_blackbox_are_siblings():
    assert not {room(m) for m in reachable("convex")} & {"optimization"}
    assert not {room(m) for m in reachable("optimization._blackbox")} & {"convex"}


def test_core_does_not_pull_in_heavy_packages():
    code = (
        "import sys, stewart_opt, stewart_opt.model, stewart_opt.analysis, stewart_opt.problem\n"
        "bad = [m for m in ('cvxpy', 'optuna', 'matplotlib', 'psycopg') if m in sys.modules]\n"
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""
