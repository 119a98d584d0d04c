"""Reports of optimisation runs, the page: one self-contained ``report.html`` from the data and figures."""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import CRITERION_WORDS
from ..optimization import make_folder, write_file
from ..problem import measure
from ._content import BUILD_SAFETY_FACTOR, DesignFigures, DesignReport, ReportData
from ._data import MAX_POSES, build_report
from ._figures import _convergence_figure, _design_figures_png, _design_title, _Figure, _front_figure, _pyplot

__all__ = ["render_report", "write_report"]


# --- HTML -----------------------------------------------------------------------------------

_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; color: #222; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2em; }
table { border-collapse: collapse; margin: .8em 0; font-size: .9em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: right; }
th { background: #eef2f7; } td.text, th.text { text-align: left; }
figure { margin: 1em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: .85em; color: #555; }
pre { background: #f6f8fa; padding: .8em; overflow-x: auto; font-size: .8em; }
.roles { color: #a05a00; font-weight: 600; }
.checks { border: 2px solid #c0392b; background: #fdf0ee; padding: .2em 1em; }
"""


def _fmt(x: Any, digits: int = 6) -> str:
    if x is None:
        return "–"
    if isinstance(x, float | np.floating):
        if not math.isfinite(x):
            return "inf" if x > 0 else "–" if math.isnan(x) else "-inf"
        return f"{x:.{digits}g}"
    return html.escape(str(x))


def _table(header: list[str], rows: list[list[Any]], text_columns: int = 1) -> str:
    head = "".join(
        f'<th scope="col"{" class=text" if i < text_columns else ""}>{html.escape(h)}</th>'
        for i, h in enumerate(header)
    )
    body = []
    for row in rows:
        cells = "".join(
            f"<td{' class=text' if i < text_columns else ''}>{c if isinstance(c, _Raw) else _fmt(c)}</td>"
            for i, c in enumerate(row)
        )
        body.append(f"<tr>{cells}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


class _Raw(str):
    """Cell content that is already HTML."""


def _img(fig: _Figure) -> str:
    data = base64.b64encode(fig.png).decode("ascii")
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(fig.alt)}">'
        f"<figcaption>{html.escape(fig.caption)} (also <code>{html.escape(fig.name)}</code>)</figcaption></figure>"
    )


def _design_img(figures: dict[str, _Figure], d: DesignReport, name: str) -> str:
    """The ``<figure>`` of one of a design's figures (``geometry``, ``workspace``, ...); "" if not drawn."""
    key = f"{d.anchor}-{name}.png"
    return _img(figures[key]) if key in figures else ""


def _design_html(data: ReportData, d: DesignReport, figures: dict[str, _Figure]) -> str:
    """One design's ``<section>``: its values and parameters, and for a chosen design its
    damping, workspace, screws, margin and knock, each table followed by its figure."""
    parts = [f'<section id="{d.anchor}"><h2>{html.escape(_design_title(d).capitalize())}</h2>']
    f = d.figures
    if f is not None:
        parts.append(f"<p><strong>Verdict.</strong> {html.escape(verdict(f))}</p>")
    parts.append(_measures_table(data, d))
    parts.append(_table(["parameter", "value", "unit"], [[k, v, parameter_unit(k)] for k, v in d.params.items()]))
    if f is None:
        parts.append("<p>On the front; not among the chosen designs, so drawn only in the front figure.</p></section>")
        return "".join(parts)
    parts.append("<h3>Build sheet</h3>")
    parts.append(_joints_table(f))
    parts.append(_dampers_table(f))
    parts.append(_damping_table(f))
    parts.append(_design_img(figures, d, "geometry"))
    parts.append("<h3>Frequencies and damping over the workspace</h3>")
    parts.append(_modes_table(f))
    parts.append(_design_img(figures, d, "workspace"))
    if f.heatmap_axes is None:
        parts.append("<p>No heat map: the workspace has fewer than two free axes or is a list of poses.</p>")
    parts.append(_design_img(figures, d, "heatmap"))
    parts.append("<h3>Harmonic screws at the home pose</h3>")
    parts.append(_screws_table(f))
    if f.participation is not None:
        parts.append(_participation_table(f))
    parts.append(_design_img(figures, d, "screws"))
    parts.append("<h3>Margin against xi</h3>")
    parts.append(_design_img(figures, d, "margin"))
    parts.append("<h3>A knock at the decisive pose</h3>")
    parts.append(_knock_table(f))
    parts.append(_design_img(figures, d, "impulse"))
    if f.bode is not None:
        parts.append("<h3>Frequency response</h3>")
        parts.append(_bode_table(f))
        parts.append(_design_img(figures, d, "bode"))
    if f.trajectory_times is not None:
        parts.append("<h3>Along the trajectory</h3>")
        parts.append(_design_img(figures, d, "trajectory"))
    parts.append("</section>")
    return "".join(parts)


def parameter_unit(name: str) -> str:
    """The unit of a design parameter, from its name."""
    if name.endswith("_deg"):
        return "deg"
    if name == "xi":
        return "s"
    if name.startswith("stiffness") or name.endswith("stiffness"):
        return "N/m"
    if name.endswith(("radius", "height", "_x", "_y", "_z", "_r", "offset")):
        return "m"
    return "1"


def verdict(f: DesignFigures) -> str:
    """One sentence: over-damped everywhere with its margin, or where it rings and what it needs."""
    where = (
        f"({', '.join(f'{x:+.4f}' for x in f.decisive_position)}) m, roll, pitch, yaw "
        f"({', '.join(f'{x:+.2f}' for x in f.decisive_rpy_deg)}) deg"
    )
    if f.xi > 0 and np.isfinite(f.xi_star):
        factor = f.xi_star / f.xi
    else:
        factor = np.inf
    if f.margin > 0:
        return (
            f"Over-damped everywhere in the {f.verdict_poses} workspace poses, with margin {f.margin:.3g}: its dampers "
            f"are {1 / factor:.3g} times the least that stops every ring (decisive pose {where})."
        )
    if not np.isfinite(factor):
        need = (
            f"dampers of at least {f.xi_star:.4g} s times each leg's stiffness"
            if np.isfinite(f.xi_star)
            else ("damping in every direction (some mode has none)")
        )
        return f"Rings after a knock at {where}: it needs {need}."
    needed = "" if f.needed_damping is None else f" (about {np.mean(f.needed_damping):.3g} N s/m per leg)"
    return (
        f"Rings after a knock: at the decisive pose {where} its slowest mode oscillates (margin {f.margin:.3g}). "
        f"It needs {factor:.3g} times its damping{needed} to be over-damped everywhere."
    )


def _joints_table(f: DesignFigures) -> str:
    """Joint coordinates (mm) and each leg's length at home and over the workspace, with the stroke."""
    rows = []
    for i in range(6):
        a = 1e3 * f.base_points[i]
        row = [str(i + 1), *(f"{x:.2f}" for x in a)]
        local = f.platform_joints_local
        row += [f"{1e3 * x:.2f}" for x in local[i]] if local is not None else ["", "", ""]
        if f.leg_lengths_home is not None and f.leg_lengths_range is not None:
            lo, hi = 1e3 * f.leg_lengths_range[i]
            row += [f"{1e3 * f.leg_lengths_home[i]:.2f}", f"{lo:.2f}", f"{hi:.2f}", f"{hi - lo:.2f}"]
        rows.append(row)
    header = [
        "leg",
        *(f"base {c} (mm)" for c in "xyz"),
        *(f"platform {c} (mm)" for c in "xyz"),
        "length at home (mm)",
        "shortest (mm)",
        "longest (mm)",
        "stroke used (mm)",
    ]
    note = (
        "<p>Joint centres: base in the world frame, platform in the platform frame; lengths joint to joint, "
        "over the workspace poses used.</p>"
    )
    return note + _table(header, rows)


def _dampers_table(f: DesignFigures) -> str:
    """Each leg's damper as designed, the least that over-damps the workspace, and with the safety factor."""
    if f.damping is None:
        return ""
    rows = []
    for i in range(6):
        need = None if f.needed_damping is None else f.needed_damping[i]
        rows.append(
            [
                str(i + 1),
                f"{f.stiffness[i]:.4g}",
                f"{f.damping[i]:.4g}",
                "none suffices" if need is None else f"{need:.4g}",
                "" if need is None else f"{BUILD_SAFETY_FACTOR * need:.4g}",
            ]
        )
    header = ["leg", "stiffness (N/m)", "damper as designed (N s/m)", "least over-damping (N s/m)",
              f"with safety factor {BUILD_SAFETY_FACTOR:g} (N s/m)"]  # fmt: skip
    return _table(header, rows)


def _measures_table(data: ReportData, d: DesignReport) -> str:
    """The design's objectives, then the other measures its trial recorded, with units."""
    rows = [[n, d.values[n], u] for n, u in zip(data.objectives, data.units, strict=True)]
    rows += [[k, v, measure(k).unit] for k, v in d.measures.items() if k not in d.values]
    return _table(["measure", "value", "unit"], rows)


def _damping_table(f: DesignFigures) -> str:
    """The design's damping: xi, xi*, the margin, the criterion, the model and the decisive pose."""
    return _table(
        ["damping", "value"],
        [
            ["xi of the legs (s)", f.xi],
            ["stiffness per leg (N/m)", ", ".join(f"{k:.4g}" for k in f.stiffness)],
            ["lowest frequency over the workspace (Hz)", f.mu_min / (2 * np.pi)],
            [CRITERION_WORDS[f.criterion].xi_star, f.xi_star],
            ["margin at the design's xi", f.margin],
            ["over-damping test", CRITERION_WORDS[f.criterion].test],
            ["model beyond the paper", ", ".join(f.model) or "none"],
            ["decisive pose position (m)", ", ".join(f"{x:+.4f}" for x in f.decisive_position)],
            ["decisive pose roll, pitch, yaw (deg)", ", ".join(f"{x:+.3f}" for x in f.decisive_rpy_deg)],
            ["poses the margin and xi* are taken over (with the box's corners)", f.verdict_poses],
            ["workspace poses in the histograms (excluded by limits)", f"{f.poses_used} ({f.poses_excluded})"],
        ],
    )


def _bode_table(f: DesignFigures) -> str:
    """Peak transmissibility, isolation frequency, static stiffness and peak compliance, home and decisive pose."""
    m = f.bode_measures
    assert m is not None and f.bode is not None
    rows = [
        ["peak transmissibility (1)", *m.peak_transmissibility],
        ["at (Hz)", *m.peak_transmissibility_hz],
        ["isolation frequency (Hz)", *m.isolation_frequency_hz],
        ["static stiffness at the point (N/m)", *m.static_stiffness],
        ["peak compliance at the point (m/N)", *m.peak_compliance],
        ["at (Hz)", *m.peak_compliance_hz],
    ]
    band = f"{m.band_hz[0]:.4g}-{m.band_hz[1]:.4g} Hz"
    return _table([f"frequency response ({band})", "home pose", "decisive pose"], rows)


def _modes_table(f: DesignFigures) -> str:
    """Each mode's range of natural frequency and damping ratio over the workspace."""
    return _table(
        ["mode", "f min (Hz)", "f max (Hz)", "zeta min", "zeta max"],
        [
            [
                str(j + 1),
                f.frequencies_hz[:, j].min(),
                f.frequencies_hz[:, j].max(),
                f.damping_ratios[:, j].min(),
                f.damping_ratios[:, j].max(),
            ]
            for j in range(6)
        ],
    )


def _screws_table(f: DesignFigures) -> str:
    """Each harmonic screw at the home pose: frequency, pitch, a point of its axis and its direction."""
    return _table(
        ["mode", "f (Hz)", "pitch (m/rad)", "axis point (m)", "direction"],
        [
            [
                str(j + 1),
                f.screw_frequencies_hz[j],
                f.screw_pitches[j],
                ", ".join(f"{x:+.3f}" for x in f.screw_points[j]),
                ", ".join(f"{x:+.3f}" for x in f.screw_directions[j]),
            ]
            for j in range(6)
        ],
    )


def _participation_table(f: DesignFigures) -> str:
    """Per mode at home: effective mass in % of each direction's total, and each leg's share of the strain energy."""
    p = f.participation
    assert p is not None
    frac, legs = 100 * p.effective_mass_fraction, 100 * p.leg_energy_share
    header = ["mode", *(f"{d} (% mass)" for d in p.directions), *(f"leg {i + 1} (% energy)" for i in range(6))]
    rows = [[str(j + 1), *(f"{x:.1f}" for x in frac[j]), *(f"{x:.1f}" for x in legs[j])] for j in range(6)]
    # a load's geometric stiffness and flexure joints hold the rest of K, beyond the leg springs
    if {"static load", "flexure joints"} & set(f.model):
        header.append("beyond the leg springs (% energy)")
        for j, row in enumerate(rows):
            row.append(f"{100 * p.load_energy_share[j]:.1f}")
    c = ", ".join(f"{x:+.3f}" for x in p.reference_point)
    note = (
        f"<p>Modal participation at the home pose: effective mass per direction (rotations about the centre of mass "
        f"({c}) m; each column sums to 100 %), and each leg's share of the mode's strain energy. Modes that share a "
        "frequency have no defined split between them, only its sums.</p>"
    )
    return note + _table(header, rows)


def _knock_table(f: DesignFigures) -> str:
    """The knock at the decisive pose: where, the impulse, the peak displacement and the decay."""
    peak = np.abs(f.response_displacement).max(axis=0)
    return _table(
        ["knock", "value"],
        [
            ["knocked point (m)", ", ".join(f"{x:+.4f}" for x in f.knock_point)],
            ["impulse, moment (N m s)", ", ".join(f"{x:+.4g}" for x in f.knock_impulse[:3])],
            ["impulse, force (N s)", ", ".join(f"{x:+.4g}" for x in f.knock_impulse[3:])],
            ["peak displacement x, y, z (m)", ", ".join(f"{x:.4g}" for x in peak)],
            ["slowest decay rate (1/s)", f.slowest_decay_rate],
            ["time constant (s)", 1.0 / f.slowest_decay_rate if f.slowest_decay_rate > 0 else math.inf],
        ],
    )


def _html(data: ReportData, figures: dict[str, _Figure]) -> str:
    """The whole page: head, run summary, front or convergence, designs, bound, each design's
    section and the provenance, one element a line."""
    title = f"stewart-opt report: {data.problem}"
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    if data.description:
        out.append(f"<p>{html.escape(data.description)}</p>")
    out.append(f"<p>{html.escape(data.message)}</p>")
    if data.checks:  # first, before any number the reader might take from the files
        out.append('<div class="checks" role="alert"><h2>The run folder disagrees with its study</h2><ul>')
        out += [f"<li>{html.escape(note)}</li>" for note in data.checks]
        out.append("</ul></div>")
    out.append(_run_table(data))
    out += _overview_html(data, figures)
    out += _designs_html(data)
    if data.outer_front:
        out.append("<h2>Certified outer front</h2>")
        out.append(
            "<p>At each footprint level no layout of the design space within that footprint beats the bound "
            "(the geometry relaxation of the space cut down to it); the gap is on mu_min^2.</p>"
        )
        missing = {True: "no layout", False: "none"}
        rows = [
            [r["footprint_m"], missing[r["no_layout"]] if r["bound"] is None else r["bound"], r["best"], r["gap"]]
            for r in data.outer_front
        ]
        out.append(_table(["footprint at most (m)", "bound", "best found", "gap"], rows, text_columns=0))
    if data.bound is not None:
        out.append("<h2>Bound and gap</h2>")
        gap = "" if data.gap is None else f"{100 * data.gap:.2f} % (bound / best - 1, measured on mu_min^2)"
        out.append(_table(["certificate", "value"], [["bound", data.bound], ["gap", gap]]))
    for d in data.designs:
        out.append(_design_html(data, d, figures))
    out += _provenance_html(data)
    out.append("</body></html>")
    return "\n".join(out)


def _run_table(data: ReportData) -> str:
    """The run at a glance: its objectives, evaluations and folder."""
    p = data.provenance
    return _table(
        ["run", "value"],
        [
            [
                "objectives",
                ", ".join(f"{n} ({s}, {u})" for n, s, u in zip(data.objectives, data.senses, data.units, strict=True)),
            ],
            ["evaluations (feasible)", f"{p.get('evaluations')} ({p.get('feasible_evaluations')})"],
            *_front_rows(data),
            ["run folder", data.run_dir],
        ],
    )


def knee_advice(data: ReportData) -> str:
    """Which design of a front to build and why: the knee, and what it trades against its neighbours."""
    if data.knee is None or not data.front:
        return ""
    rows = {int(t): i for i, t in enumerate(data.trial_numbers)}
    values = {t: data.trial_values[rows[t]] for t in data.front if t in rows}
    order = sorted(values, key=lambda t: values[t][0])
    k = order.index(data.knee)
    v = values[data.knee]
    names = [f"{n} {x:.4g} {u}" for n, x, u in zip(data.objectives, v, data.units, strict=True)]
    text = f"Build the knee, trial {data.knee} ({', '.join(names)}): the best compromise the front offers."
    for j in (k - 1, k + 1):
        if 0 <= j < len(order):
            w = values[order[j]]
            change = [
                f"{data.objectives[i]} {100 * (w[i] - v[i]) / abs(v[i]):+.1f} %" for i in range(len(v)) if v[i] != 0
            ]
            text += f" Trial {order[j]} beside it on the front changes {', '.join(change)}."
    return text


def _front_rows(data: ReportData) -> list[list[Any]]:
    """The front's ends (each objective optimised alone) and its hypervolume, when the run has them."""
    rows: list[list[Any]] = []
    units = dict(zip(data.objectives, data.units, strict=True))
    for e in data.front_ends:
        if e.get("best") is not None:
            rows.append(
                [f"{e['objective']} alone ({e['trials']} trials)", f"{_fmt(e['best'])} {units.get(e['objective'], '')}"]
            )
    hv = data.hypervolume
    if hv is not None:
        ref = ", ".join(_fmt(x) for x in hv["reference_point"])
        unit = " × ".join(data.units)
        rows.append(
            ["hypervolume of the front", f"{_fmt(hv['value'])} {unit} (reference point {ref}: {hv['reference']})"]
        )
    return rows


def _overview_html(data: ReportData, figures: dict[str, _Figure]) -> list[str]:
    """The page's lines of the Pareto front (several objectives) or the convergence (one)."""
    out = []
    if data.multi:
        out.append("<h2>Pareto front</h2>")
        if "pareto.png" in figures:
            out.append(_img(figures["pareto.png"]))
        out.append(
            "<p>The knee is the front's design farthest inside the hyperplane through its extremes, with each "
            "objective scaled to [0, 1] over the front.</p>"
        )
        advice = knee_advice(data)
        if advice:
            out.append(f"<p><strong>Which to build.</strong> {html.escape(advice)}</p>")
    else:
        out.append("<h2>Convergence</h2>")
        if "convergence.png" in figures:
            out.append(_img(figures["convergence.png"]))
    return out


def _designs_html(data: ReportData) -> list[str]:
    """The page's lines of the designs table (one row a design, linked to its section), or the
    note that no feasible design was found."""
    if not data.designs:
        return ["<p>No feasible design was found: there is no design to show.</p>"]
    header = ["trial", "role", *[f"{n} ({u})" for n, u in zip(data.objectives, data.units, strict=True)]]
    extra = sorted({k for d in data.designs for k in d.measures} - set(data.objectives))
    header += [f"{k} ({measure(k).unit})" for k in extra]
    params = list(data.designs[0].params)
    header += params
    rows = []
    for d in sorted(data.designs, key=lambda d: data.front.index(d.trial) if d.trial in data.front else 0):
        rows.append(
            [
                _Raw(f'<a href="#{d.anchor}">{d.trial}</a>'),
                ", ".join(d.roles),
                *[d.values[n] for n in data.objectives],
                *[d.measures.get(k) for k in extra],
                *[d.params[k] for k in params],
            ]
        )
    return [
        "<h2>Designs on the front</h2>" if data.multi else "<h2>Best design</h2>",
        _table(header, rows, text_columns=2),
    ]


def _provenance_html(data: ReportData) -> list[str]:
    """The page's lines of the provenance: where the run came from, and the problem file's text."""
    p = data.provenance
    versions = p.get("versions") or {}
    return [
        "<h2>Provenance</h2>",
        _table(
            ["item", "value"],
            [
                ["problem file", p.get("problem_file")],
                ["study", p.get("study")],
                ["study file", p.get("study_file")],
                ["sampler", p.get("sampler")],
                ["seed", p.get("seed")],
                ["trials requested", p.get("trials_requested")],
                ["evaluations", p.get("evaluations")],
                ["wall time, all sessions (s)", p.get("wall_time_total_s")],
                *[[f"version of {k}", v] for k, v in versions.items()],
            ],
        ),
        f"<pre>{html.escape(p.get('problem_text') or '')}</pre>",
    ]


def render_report(data: ReportData, out_dir: str | Path | None = None, *, pdf: bool = False) -> Path:
    """Draw the figures of ``data`` and write ``report.html`` (figures embedded) and the
    PNG figures into ``out_dir`` (the run folder by default); with ``pdf``, also
    ``report.pdf`` (the verdicts, build sheets and figures, one page each). Returns the HTML path."""
    plt = _pyplot()
    out = Path(out_dir) if out_dir is not None else Path(data.run_dir)
    figures: list[_Figure] = []
    if data.multi and data.front:
        figures.append(_front_figure(plt, data))
    elif not data.multi and len(data.trial_numbers):
        figures.append(_convergence_figure(plt, data))
    for d in data.designs:
        if d.figures is not None:
            figures += _design_figures_png(plt, data, d)
    folder = make_folder(out / "report_figures")
    for fig in figures:
        write_file(folder / fig.name, fig.png)
    path = out / "report.html"
    write_file(path, _html(data, {f.name: f for f in figures}))
    if pdf:
        write_file(out / "report.pdf", _pdf(plt, data, figures))
    return path


def _sheet_lines(data: ReportData) -> list[str]:
    """The PDF's first page: the run, and each chosen design's verdict, joints and dampers as text."""
    lines = [f"{data.problem}: {data.description}", "", data.message, ""]
    if data.checks:
        lines += ["The run folder disagrees with its study:", *(f"  - {note}" for note in data.checks), ""]
    for d in data.designs:
        f = d.figures
        if f is None:
            continue
        lines += [f"{_design_title(d)}", "  " + verdict(f), ""]
        lines.append(
            "  leg   base x, y, z (mm)             platform x, y, z (mm)         stroke used (mm)  damper (N s/m)"
        )
        for i in range(6):
            a = ", ".join(f"{1e3 * x:8.2f}" for x in f.base_points[i])
            b = (
                ", ".join(f"{1e3 * x:8.2f}" for x in f.platform_joints_local[i])
                if f.platform_joints_local is not None
                else ""
            )
            rng = f.leg_lengths_range
            stroke = f"{1e3 * (rng[i, 1] - rng[i, 0]):8.2f}" if rng is not None else ""
            need = "" if f.needed_damping is None else f"{BUILD_SAFETY_FACTOR * f.needed_damping[i]:.4g}"
            lines.append(f"  {i + 1:>3}   {a}    {b}    {stroke}          {need}")
        lines += [f"  (dampers: the least that over-damps the workspace times {BUILD_SAFETY_FACTOR:g})", ""]
    return lines


def _pdf(plt: Any, data: ReportData, figures: list[_Figure]) -> bytes:
    """The report as a multipage PDF (matplotlib's backend): the build sheets, then each figure."""
    import io

    from matplotlib.backends.backend_pdf import PdfPages
    from matplotlib.image import imread

    buffer = io.BytesIO()
    with PdfPages(buffer, metadata={"Title": f"stewart-opt report: {data.problem}", "Creator": "stewart-opt"}) as pages:
        lines = _sheet_lines(data)
        for start in range(0, max(len(lines), 1), 60):
            page = plt.figure(figsize=(11.69, 8.27))  # A4 landscape
            page.text(0.03, 0.97, "\n".join(lines[start : start + 60]), va="top", family="monospace", fontsize=7)
            pages.savefig(page)
            plt.close(page)
        for fig in figures:
            page = plt.figure(figsize=(11.69, 8.27))
            ax = page.add_axes((0.03, 0.1, 0.94, 0.85))
            ax.imshow(imread(io.BytesIO(fig.png), format="png"))
            ax.set_axis_off()
            page.text(0.03, 0.04, fig.caption, fontsize=8, wrap=True)
            pages.savefig(page)
            plt.close(page)
    return buffer.getvalue()


def write_report(run_dir: str | Path, *, max_poses: int = MAX_POSES) -> tuple[ReportData, Path]:
    """:func:`build_report` then :func:`render_report` into the run folder."""
    data = build_report(run_dir, max_poses=max_poses)
    return data, render_report(data)
