"""One direction of flow: the numeric core imports neither heavy optional packages nor
modules to its right."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "stewart_opt"
# Each module may import only modules earlier in this list.
ORDER = [
    "errors",
    "_validate",
    "_poses",
    "_geometry",
    "_workspace",
    "_actuators",
    "_model",
    "_modal",
    "_kernels",
    "_criteria",
    "_analysis",
    "_sizing",
    "_catalogue",
    "_design",
    "_problem",
    "_pareto",
    "_optimize",
    "_distributed",
    "_sdp",
    "_relax",
    "_hybrid",
    "_report",
    "examples",
    "cli",
]


def test_core_does_not_pull_in_heavy_packages():
    code = (
        "import sys, stewart_opt, stewart_opt._kernels\n"
        "bad = [m for m in ('cvxpy', 'optuna', 'matplotlib') if m in sys.modules]\n"
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""


def test_every_module_is_placed():
    assert {p.stem for p in PACKAGE.glob("*.py")} - {"__init__", "__main__"} == set(ORDER)


def test_modules_import_only_to_their_left():
    for name in ORDER:
        tree = ast.parse((PACKAGE / f"{name}.py").read_text())
        imported = {
            node.module.split(".")[0]
            for node in ast.walk(tree)
            if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module
        }
        for other in imported:
            if other in ORDER:
                assert ORDER.index(other) < ORDER.index(name), f"{name} imports {other}"
