"""The manual in docs/: its examples run, its site builds strictly, and nothing in the
repository points at a file outside it."""

from __future__ import annotations

import subprocess
import sys

import pytest
from docblocks import DOCS, README, ROOT, blocks, run_python, run_shell

PAGES = sorted(DOCS.glob("*.md"))
PYTHON_PAGES = [p for p in PAGES if blocks(p, "python") and p.name != "index.md"]
SHELL_PAGES = [p for p in PAGES if blocks(p, "bash") and p.name != "index.md"]
# Slower examples (SDPs, workspace sizing); the rest run in the quick selection.
SLOW_PAGES = {"convex.md", "models.md", "cli.md", "tolerances.md"}


def test_the_manual_has_its_pages():
    names = {p.name for p in PAGES}
    expected = {"problem-file.md", "cli.md", "python-api.md", "optimization.md", "convex.md"}
    expected |= {"scaling-out.md", "theory.md", "benchmarks.md", "development.md", "reference.md", "models.md"}
    expected |= {"frequency-response.md", "tolerances.md"}
    assert expected <= names


def test_the_home_page_shows_what_the_readme_shows():
    # index.md is the README with links inside the site: the README's tests run its blocks.
    for language in ("python", "bash"):
        assert blocks(DOCS / "index.md", language) == blocks(README, language)


@pytest.mark.parametrize(
    "page",
    [pytest.param(p, id=p.name, marks=[pytest.mark.slow] if p.name in SLOW_PAGES else []) for p in PYTHON_PAGES],
)
def test_python_examples_run(page, capsys):
    run_python(page)
    out = capsys.readouterr().out
    if page.name == "python-api.md":
        assert "(2, 6, 6)" in out and "modal (500, 1, 3)" in out


@pytest.mark.slow
@pytest.mark.parametrize("page", SHELL_PAGES, ids=[p.name for p in SHELL_PAGES])
def test_shell_examples_run(page, tmp_path):
    assert run_shell(page, tmp_path)


@pytest.mark.slow
def test_site_builds_with_strict_checks(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "-d", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={"NO_MKDOCS_2_WARNING": "1", **__import__("os").environ},
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "site" / "reference" / "index.html").read_text().count("doc-heading") > 100


def test_every_page_is_in_the_site_navigation():
    nav = (ROOT / "mkdocs.yml").read_text()
    assert all(f": {p.name}" in nav for p in PAGES)


def test_nothing_refers_to_files_outside_the_repository():
    # Spelled in pieces so that this file does not match itself.
    patterns = ["DESIGN" + r"\.md", "STYLE" + r"\.md", r"\.\./" + "shared", "shared/" + "(reference|seed)"]
    done = subprocess.run(
        ["git", "grep", "-n", "-E", "|".join(patterns), "--", "."], cwd=ROOT, capture_output=True, text=True
    )
    assert done.stdout == "", done.stdout
