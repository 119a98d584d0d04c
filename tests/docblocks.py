"""The code blocks of the README and of docs/*.md, and how the tests run them.

Fenced ``python`` blocks of one page run in order in one namespace, from the repository's
folder (they read ``problems/``). Fenced ``bash`` blocks run as written, with ``bash -e``, in
a scratch folder holding a copy of ``problems/``. Sessions that need what a test cannot have
(sudo, a database server, another package, a placeholder URL) are fenced ``console`` and
are not run.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"
# The README's two start-up commands install the package: CI runs them itself.
INSTALL = re.compile(r"^python3 -m venv ")


def blocks(path: Path, language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", path.read_text(), flags=re.S | re.M)


def code_spans(text: str) -> list[str]:
    """The inline code spans of a markdown text (CommonMark's pairing of backtick runs, a span
    may cross a line end but not a blank line), fenced blocks left out."""
    text = re.sub(r"^ {0,3}```.*?^ {0,3}```", "", text, flags=re.S | re.M)
    runs = list(re.finditer(r"`+", text))
    spans, i = [], 0
    while i < len(runs):
        opening = runs[i]
        for j in range(i + 1, len(runs)):
            body = text[opening.end() : runs[j].start()]
            if "\n\n" in body:
                break
            if runs[j].group() == opening.group():
                spans.append(body.replace("\n", " "))
                i = j
                break
        i += 1
    return spans


def run_python(path: Path) -> dict:
    namespace: dict = {}
    old = Path.cwd()
    os.chdir(ROOT)
    try:
        for block in blocks(path, "python"):
            exec(compile(block, str(path), "exec"), namespace)
    finally:
        os.chdir(old)
    return namespace


def run_shell(path: Path, scratch: Path) -> list[subprocess.CompletedProcess]:
    """Run every bash block of ``path`` (install commands left out) in ``scratch``."""
    shutil.copytree(ROOT / "problems", scratch / "problems", dirs_exist_ok=True)
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    out = []
    for block in blocks(path, "bash"):
        script = "\n".join(line for line in block.splitlines() if not INSTALL.match(line))
        if script.strip():
            done = subprocess.run(
                ["bash", "-e", "-c", script], cwd=scratch, env=env, capture_output=True, text=True, timeout=900
            )
            assert done.returncode == 0, f"{path.name}: {script}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
            out.append(done)
    return out
