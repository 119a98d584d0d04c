"""MkDocs hooks of the manual: its figures drawn by ``stewart_opt.plot`` when the site is built,
the notebooks executed in a Jupyter kernel and shown with their outputs, and the docstrings'
Sphinx roles (``:class:`Poses```) turned into cross-references."""

from __future__ import annotations

import html
import io
import re
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

#: Figures the pages show from ``figures/``, each drawn here.
FIGURES = ("geometry.png", "modes.png", "bode.png")
_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|attr|data|exc|mod|obj|const|ref):<code>~?([\w.]+)</code>")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _png(fig: Any) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100, metadata={"Software": None})
    _pyplot().close(fig)
    return buffer.getvalue()


def _pair_angle(ax: Any, points: np.ndarray, i: int, j: int, label: str, colour: str, radius: float) -> None:
    """Mark the angle at the plate's centre between joints ``i`` and ``j``."""
    a, b = np.arctan2(points[[i, j], 1], points[[i, j], 0])
    for angle in (a, b):
        ax.plot([0, radius * np.cos(angle)], [0, radius * np.sin(angle)], ls=":", c=colour, lw=0.9)
    t = np.linspace(a, b, 30)
    ax.plot(0.35 * radius * np.cos(t), 0.35 * radius * np.sin(t), c=colour, lw=1.2)
    mid = 0.5 * (a + b)
    ax.annotate(label, (0.38 * radius * np.cos(mid), 0.38 * radius * np.sin(mid)), color=colour, fontsize=8)


def geometry_png() -> bytes:
    import stewart_opt as so
    from stewart_opt import plot

    plt = _pyplot()
    problem = so.load_problem("flight-simulator")
    fig = plt.figure(figsize=(11, 5), layout="constrained")
    ax = plot.plan(problem.platform, ax=fig.add_subplot(1, 2, 1))
    joints = plot.joints_at(problem.platform)
    r_base = float(np.linalg.norm(joints.base_points[0, :2]))
    _pair_angle(ax, joints.base_points, 0, 1, "base_pair_angle_deg", "#555555", r_base)
    _pair_angle(ax, joints.platform_points, 1, 2, "platform_pair_angle_deg", "#1f5fa8", 0.8 * r_base)
    ax.set_title("from above: joints a_i (base), b_i (platform), legs 1-6")
    plot.geometry(problem.platform, ax=fig.add_subplot(1, 2, 2, projection="3d"))
    return _png(fig)


def modes_png() -> bytes:
    import stewart_opt as so
    from stewart_opt import plot

    fig = _pyplot().figure(figsize=(7, 7), layout="constrained")
    plot.modes(so.load_problem("vibration-isolator").platform, ax=fig.add_subplot(projection="3d"))
    return _png(fig)


def bode_png() -> bytes:
    import stewart_opt as so
    from stewart_opt import plot
    from stewart_opt.analysis import frequency_response

    problem = so.load_problem("vibration-isolator")
    platform = problem.platform
    response = frequency_response(platform, platform.geometry.home, band_hz=(1.0, 2000.0), count=300)
    fig, (left, right) = _pyplot().subplots(1, 2, figsize=(11, 4), layout="constrained")
    plot.frequency_response(response, "transmissibility", ax=left, labels=["home pose"])
    plot.frequency_response(response, "compliance", ax=right, labels=["home pose"])
    return _png(fig)


def on_files(files: Any, config: Any) -> Any:
    from mkdocs.structure.files import File

    for name in FIGURES:
        draw = globals()[name.replace(".png", "_png")]
        files.append(File.generated(config, f"figures/{name}", content=draw()))
    return files


@cache
def _full_names() -> dict[str, str]:
    """Short name -> the documented path, for every public name of the package's rooms."""
    import importlib

    import stewart_opt

    out: dict[str, str] = {}
    for room in ("errors", "model", "analysis", "problem", "convex", "optimization", "distributed", "plot", "report"):
        module = importlib.import_module(f"stewart_opt.{room}")
        for name in getattr(module, "__all__", ()):
            out.setdefault(name, f"stewart_opt.{room}.{name}")
    for name in stewart_opt.__all__:
        out.setdefault(name, f"stewart_opt.{name}")
    return out


def _reference(match: re.Match[str]) -> str:
    path = match.group(1)
    parts = path.removeprefix("stewart_opt.").split(".")
    names = _full_names()
    shown = parts[-1]
    if parts[0] in names:
        target = ".".join([names[parts[0]], *parts[1:]])
    elif len(parts) > 1 and parts[1] in names:  # stewart_opt.room.Name
        target = ".".join([names[parts[1]], *parts[2:]])
    else:
        target = path
    return f'<autoref identifier="{target}" optional><code>{shown}</code></autoref>'


def on_page_content(html: str, page: Any, config: Any, files: Any) -> str:
    """The docstrings' roles (``:class:`~stewart_opt.Poses```), shown as text until now, as links."""
    return _ROLE.sub(_reference, html)


@cache
def _executed(source: str, folder: str) -> Any:
    """A jupytext markdown notebook run top to bottom in a fresh Jupyter kernel (nbclient, the
    engine of nbconvert and nbmake); a cell that raises fails the build."""
    import jupytext
    from nbclient import NotebookClient

    notebook = jupytext.reads(source, fmt="md")
    # the kernel's own log (a notice that its loopback ports are not encrypted) is not the page's
    quiet = ["--IPKernelApp.log_level=ERROR"]
    client = NotebookClient(
        notebook, timeout=600, kernel_name="python3", extra_arguments=quiet, resources={"metadata": {"path": folder}}
    )
    client.execute()
    return notebook


def _output(output: Any) -> str:
    """One cell output as markdown: a figure inline, a rich table as its HTML, else the text.
    stderr (library warnings such as tqdm's) is left out."""
    kind = output.get("output_type")
    if kind == "stream":
        text = output["text"] if output.get("name") == "stdout" else ""
        return f'<pre class="nb-output"><code>{html.escape(text.rstrip())}</code></pre>' if text.strip() else ""
    data = output.get("data", {})
    if "image/png" in data:
        png = "".join(data["image/png"].split())
        return f'<div class="nb-output"><img alt="figure" src="data:image/png;base64,{png}"></div>'
    if "text/html" in data:
        return f'<div class="nb-output">{data["text/html"]}</div>'
    if "text/plain" in data:
        return f'<pre class="nb-output"><code>{html.escape(data["text/plain"].rstrip())}</code></pre>'
    return ""


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """A page under notebooks/ shown as the notebook executed: each code cell, then its outputs."""
    if not page.file.src_uri.startswith("notebooks/"):
        return markdown
    source = Path(page.file.abs_src_path).read_text(encoding="utf-8")
    notebook = _executed(source, str(Path(config.config_file_path).parent))
    parts = []
    for cell in notebook.cells:
        if cell.cell_type == "markdown":
            parts.append(cell.source)
        elif cell.cell_type == "code":
            parts.append(f"```python\n{cell.source}\n```")
            parts.extend(shown for shown in map(_output, cell.get("outputs", [])) if shown)
    return "\n\n".join(parts) + "\n"
