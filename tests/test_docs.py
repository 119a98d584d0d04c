"""The manual in docs/: its examples run, its site builds strictly, and nothing in the
repository points at a file outside it."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from docblocks import DOCS, README, ROOT, blocks, code_spans, run_python, run_shell

PAGES = sorted(DOCS.glob("*.md"))
PYTHON_PAGES = [p for p in PAGES if blocks(p, "python") and p.name != "index.md"]
SHELL_PAGES = [p for p in PAGES if blocks(p, "bash") and p.name != "index.md"]
NOTEBOOKS = sorted((DOCS / "notebooks").glob("*.md"))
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


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_the_notebooks_execute_in_a_jupyter_kernel(notebook, tmp_path):
    """Each jupytext markdown notebook, converted to .ipynb, runs in a fresh IPython kernel
    (nbclient, nbmake's engine; a cell that raises fails here), and shows what a notebook
    user sees: text, figures, and the results' HTML tables."""
    import jupytext
    import nbformat
    from nbclient import NotebookClient

    assert notebook.read_text(encoding="utf-8").startswith("---\njupyter:\n  jupytext:")
    ipynb = tmp_path / notebook.with_suffix(".ipynb").name
    jupytext.write(jupytext.read(notebook), ipynb)
    executed = nbformat.read(ipynb, as_version=4)
    client = NotebookClient(executed, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}})
    client.extra_arguments = ["--IPKernelApp.log_level=ERROR"]  # not its notice about unencrypted loopback ports
    client.execute()
    code = [c for c in executed.cells if c.cell_type == "code"]
    assert code and all(c.execution_count for c in code), "every code cell ran"
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    shown = {kind for o in outputs for kind in o.get("data", {})}
    assert "image/png" in shown, "a figure drawn inline"
    if notebook.name != "size-the-dampers.md":
        assert "text/html" in shown, "a result or a DataFrame shown as a table"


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
    site = tmp_path / "site"
    reference = sorted((site / "reference").glob("*/index.html"))
    assert len(reference) == 9 and sum(p.read_text().count("doc-heading") for p in reference) > 100
    pages = [p.read_text(encoding="utf-8") for p in site.rglob("*.html")]
    # the docstrings' roles are links, not text; the formulas typeset by the KaTeX served beside them
    assert not any(":class:<code>" in p or ":func:<code>" in p for p in pages)
    assert sum(p.count('class="autorefs autorefs-internal"') for p in pages) > 300
    theory = (site / "theory" / "index.html").read_text(encoding="utf-8")
    assert theory.count('class="arithmatex"') > 20 and "assets/katex/katex.min.js" in theory
    assert (site / "assets" / "katex" / "fonts" / "KaTeX_Main-Regular.woff2").exists()
    # nothing is fetched from the network: no web fonts, scripts or style sheets from elsewhere
    for page in pages:
        assert not re.search(r'<(script|link)[^>]+(src|href)="(https?:)?//', page)
    # the figures drawn by stewart_opt.plot when the site is built
    for name in ("geometry.png", "modes.png", "bode.png", "iff-root-locus.png"):
        assert (site / "figures" / name).read_bytes()[:4] == b"\x89PNG"
    # the notebooks shown executed: the kernel's printed text, inline figures and HTML tables
    for notebook in NOTEBOOKS:
        shown = (site / "notebooks" / notebook.stem / "index.html").read_text(encoding="utf-8")
        assert 'class="nb-output"><img alt="figure" src="data:image/png;base64,' in shown, notebook.name
        assert '<pre class="nb-output">' in shown, notebook.name


# Formula symbols: Greek letters, super- and subscripts, operators. A code span holding one is a
# formula set as code; the manual typesets formulas ($...$, KaTeX) and keeps code spans for code.
FORMULA = re.compile(
    "[\u0391-\u03a9\u03b1-\u03c9\u00b2\u00b3\u00b9\u2070-\u209c\u1d40-\u1d5b\u2212\u00d7\u00b7\u00b1"
    "\u2190-\u21ff\u2200-\u22ff\u2a7d-\u2ab0\u0307\u0308\u00bd]"
)
# Code spans that keep such a symbol because they are code or what a program prints (none today).
KEPT_AS_CODE: frozenset[str] = frozenset()
TEXT_PAGES = [README, *PAGES, *NOTEBOOKS]


@pytest.mark.parametrize("page", TEXT_PAGES, ids=[p.name for p in TEXT_PAGES])
def test_formulas_are_typeset_not_set_as_code(page):
    spans = [s for s in code_spans(page.read_text(encoding="utf-8")) if FORMULA.search(s) and s not in KEPT_AS_CODE]
    assert not spans, f"{page.name}: formulas in code spans, write them as $...$ (LaTeX): {spans[:5]}"


@pytest.mark.browser
def test_katex_typesets_every_formula(tmp_path):
    """Every formula of the manual, as arithmatex marks it, set by the manual's own math.js and
    KaTeX in headless Chromium: none is left as an error."""
    import markdown
    from browser import ARGS, CHROMIUM
    from ci import missing

    if not CHROMIUM.exists():
        missing(f"{CHROMIUM} is not installed", "apt-get install chromium; .ci/run installs it on CI")
    sync_playwright = pytest.importorskip("playwright.sync_api").sync_playwright
    config = {"pymdownx.arithmatex": {"generic": True}}
    extensions = ["tables", "admonition", "pymdownx.superfences", "pymdownx.arithmatex"]
    bodies = [
        markdown.markdown(p.read_text(encoding="utf-8"), extensions=extensions, extension_configs=config)
        for p in TEXT_PAGES
    ]
    assets = DOCS / "assets"
    page = tmp_path / "formulas.html"
    page.write_text(
        f'<!DOCTYPE html><html><head><meta charset="utf-8"><link rel="stylesheet" href="{(assets / "katex" / "katex.min.css").as_uri()}">'
        f'<script src="{(assets / "katex" / "katex.min.js").as_uri()}"></script></head><body>'
        + "\n".join(bodies)
        + f'<script src="{(assets / "math.js").as_uri()}"></script></body></html>',
        encoding="utf-8",
    )
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=ARGS)
        try:
            tab = browser.new_page()
            tab.goto(page.as_uri(), wait_until="load")
            counts = tab.evaluate(
                """() => ({marked: document.querySelectorAll('.arithmatex').length,
                           set: document.querySelectorAll('.arithmatex > .katex, .arithmatex > .katex-display').length,
                           errors: Array.from(document.querySelectorAll('.katex-error')).map(e => e.title)})"""
            )
        finally:
            browser.close()
    assert counts["errors"] == [], counts["errors"][:5]
    assert counts["marked"] > 900 and counts["set"] == counts["marked"], counts


def test_every_page_is_in_the_site_navigation():
    nav = (ROOT / "mkdocs.yml").read_text()
    assert all(f": {p.name}" in nav for p in PAGES)
    assert len(NOTEBOOKS) == 3 and all(f": notebooks/{p.name}" in nav for p in NOTEBOOKS)


def test_nothing_refers_to_files_outside_the_repository():
    # Spelled in pieces so that this file does not match itself.
    patterns = ["DESIGN" + r"\.md", "STYLE" + r"\.md", r"\.\./" + "shared", "shared/" + "(reference|seed)"]
    done = subprocess.run(
        ["git", "grep", "-n", "-E", "|".join(patterns), "--", "."], cwd=ROOT, capture_output=True, text=True
    )
    assert done.stdout == "", done.stdout
