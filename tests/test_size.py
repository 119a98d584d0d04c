"""Modules and functions of the package stay short enough to read: split by responsibility.

No module over ``MAX_MODULE_LINES`` lines, no function over ``MAX_FUNCTION_LINES`` (from its
``def`` to its last line, docstring included). The compiled kernels are exempt from the
second: a kernel's loops are one function for numba to optimise as one, and splitting it
would cost speed. A kernel is what numba compiles, found by asking numba: the Python function
behind a dispatcher of the package (``_jit(_py_x)``, ``_inline(_py_x)``, ``_vector(_py_x)``
in ``analysis/_kernels.py``, ``_duffin_kernel.py`` and ``_kernel_algebra.py``), not a list of names.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path
from types import CodeType, ModuleType

from numba.core.dispatcher import Dispatcher

PACKAGE = Path(__file__).resolve().parent.parent / "stewart_opt"
MAX_MODULE_LINES = 800
MAX_FUNCTION_LINES = 100

# Modules being split in work that has not landed yet (paths under stewart_opt/): exempt from the
# module limit until it lands; then delete the entry. An entry left here is only a lapsed
# exemption, never a failure, so landing a split does not break this test.
PENDING: set[str] = set()


def _files() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _dotted(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> list[tuple[Path, ModuleType]]:
    """Every module of the package, imported (``__main__`` runs the command line: read, not run)."""
    return [(path, importlib.import_module(_dotted(path))) for path in _files() if path.name != "__main__.py"]


def _compiled() -> set[CodeType]:
    """The code of every Python function the package hands to numba to compile."""
    out = set()
    for _, module in _modules():
        out |= {v.py_func.__code__ for v in vars(module).values() if isinstance(v, Dispatcher)}
    return out


def _long_functions(path: Path) -> list[tuple[str, int, int]]:
    """``(qualified name, first line, lines)`` of every function of the module over the limit."""
    out = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    length = child.end_lineno - child.lineno + 1  # type: ignore[operator]
                    if length > MAX_FUNCTION_LINES:
                        out.append((name, child.lineno, length))
                visit(child, f"{name}.")
            else:
                visit(child, prefix)

    visit(ast.parse(path.read_text(encoding="utf-8")), "")
    return out


def test_no_module_is_over_800_lines():
    long = {}
    for path in _files():
        lines = len(path.read_text(encoding="utf-8").splitlines())
        if lines > MAX_MODULE_LINES and path.relative_to(PACKAGE).as_posix() not in PENDING:
            long[path.relative_to(PACKAGE).as_posix()] = lines
    assert not long, f"split these by responsibility (at most {MAX_MODULE_LINES} lines each): {long}"


def test_pending_names_real_modules():
    for entry in PENDING:
        assert (PACKAGE / entry).is_file(), f"PENDING names {entry}, which is not a module of stewart_opt: delete it"


def test_no_function_is_over_100_lines_outside_the_compiled_kernels():
    compiled = _compiled()
    assert compiled, "numba compiles no function of the package: the kernels are not found"
    long = []
    for path, module in _modules():
        for name, line, length in _long_functions(path):
            function = getattr(module, name, None) if "." not in name else None
            if getattr(function, "__code__", None) in compiled:
                continue
            long.append(f"{path.relative_to(PACKAGE).as_posix()}:{line} {name} ({length} lines)")
    assert not long, f"split into named steps (at most {MAX_FUNCTION_LINES} lines each): {long}"


def test_the_exempt_kernels_are_the_package_s_own_compiled_functions():
    """The exemption asks numba: each compiled function is a function of the package (the
    ``_py_*`` kernels, and the actuators' ``StiffnessLaw.evaluate`` the kernels inline)."""
    files = {Path(code.co_filename).resolve() for code in _compiled()}
    assert files and all(PACKAGE in f.parents for f in files), sorted(map(str, files))
