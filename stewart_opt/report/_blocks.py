"""Reports of optimisation runs, the page as blocks: headings, paragraphs, tables and figures,
built once from the report data and rendered both as HTML and as PDF (the same tables in each)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._results import number, unit
from ..analysis import CRITERION_WORDS, SETTLE_FRACTION, KnockResponse
from ..problem import measure
from ._content import DesignFigures, DesignReport, ReportData
from ._figures import _design_title

__all__: list[str] = []


@dataclass(frozen=True)
class Heading:
    text: str
    level: int = 2
    anchor: str = ""


@dataclass(frozen=True)
class Text:
    """A paragraph; ``lead`` is set in bold before it (``Verdict.``)."""

    text: str
    lead: str = ""


@dataclass(frozen=True)
class Link:
    """A table cell that links to a section of the page."""

    text: str
    anchor: str


@dataclass(frozen=True)
class Table:
    """Header and rows; cells are strings (shown as they are), numbers (by :func:`number`),
    None (``–``) or :class:`Link`. The first ``text_columns`` columns are left-aligned."""

    header: list[str]
    rows: list[list[Any]]
    text_columns: int = 1
    style: str = ""


@dataclass(frozen=True)
class Image:
    """One of the rendered figures, by file name."""

    name: str


@dataclass(frozen=True)
class Alert:
    title: str
    items: list[str]


@dataclass(frozen=True)
class Pre:
    text: str


@dataclass(frozen=True)
class Section:
    """A design's section: its blocks under one anchor."""

    anchor: str
    blocks: list[Any] = field(default_factory=list)


def cell(x: Any) -> str:
    """A table cell or number as text: engineering numbers, ``–`` for none."""
    if x is None:
        return "–"
    if isinstance(x, str):
        return x
    if isinstance(x, float | np.floating) and math.isnan(x):
        return "–"
    return number(x)


def fixed(x: float, decimals: int, sign: bool = True) -> str:
    """``x`` to ``decimals`` places (with its sign when ``sign``), never ``-0.000``."""
    form = f"+.{decimals}f" if sign else f".{decimals}f"
    text = format(x, form)
    return format(0.0, form) if float(text) == 0.0 else text


def anchor_of(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def _h(text: str, level: int = 2) -> Heading:
    return Heading(text, level, anchor_of(text) if level == 2 else "")


def parameter_unit(name: str) -> str:
    """The unit of a design parameter, from its name (``–`` for none)."""
    if name.endswith("_deg"):
        return "deg"
    if name == "xi":
        return "s"
    if name.startswith("stiffness") or name.endswith("stiffness"):
        return "N/m"
    if name.endswith(("radius", "height", "_x", "_y", "_z", "_r", "offset")):
        return "m"
    return unit("1")


def _vector(values: Any, decimals: int) -> str:
    return ", ".join(fixed(float(x), decimals) for x in values)


def verdict(f: DesignFigures) -> str:
    """One sentence: over-damped everywhere with its margin, or where it rings and what it needs."""
    where = f"({_vector(f.decisive_position, 4)}) m, roll, pitch, yaw ({_vector(f.decisive_rpy_deg, 2)}) deg"
    factor = f.xi_star / f.xi if f.xi > 0 and np.isfinite(f.xi_star) else np.inf
    if f.margin > 0:
        return (
            f"Over-damped everywhere in the {f.verdict_poses} workspace poses, with margin {number(f.margin)}: its "
            f"dampers are {number(1 / factor)} times the least that stops every ring (decisive pose {where})."
        )
    if not np.isfinite(factor):
        need = (
            f"dampers of at least {number(f.xi_star)} s times each leg's stiffness"
            if np.isfinite(f.xi_star)
            else ("damping in every direction (some mode has none)")
        )
        return f"Rings after a knock at {where}: it needs {need}."
    needed = "" if f.needed_damping is None else f" (about {number(np.mean(f.needed_damping))} N s/m per leg)"
    return (
        f"Rings after a knock: at the decisive pose {where} its slowest mode oscillates (margin {number(f.margin)}). "
        f"It needs {number(factor)} times its damping{needed} to be over-damped everywhere."
    )


def fit_this(f: DesignFigures, safety_factor: float) -> list[Table]:
    """What to fit, leg by leg: the damper (the least over-damping one times the safety factor),
    the stiffness and the strut's shortest and longest length; then the platform frame's home pose."""
    rows: list[list[Any]] = []
    for i in range(6):
        need = None if f.needed_damping is None else float(f.needed_damping[i])
        lengths = f.leg_lengths_range
        rows.append(
            [
                f"leg {i + 1}",
                "none suffices" if need is None else safety_factor * need,
                float(f.stiffness[i]),
                "" if lengths is None else fixed(1e3 * lengths[i, 0], 2, sign=False),
                "" if lengths is None else fixed(1e3 * lengths[i, 1], 2, sign=False),
            ]
        )
    header = [
        "fit this",
        f"damper (N s/m): {number(safety_factor)} × the least",
        "stiffness (N/m)",
        "strut length min (mm)",
        "strut length max (mm)",
    ]
    rpy = f.home_rpy_deg if f.home_rpy_deg is not None else np.full(3, np.nan)
    home = Table(
        ["platform frame at home", "x (m)", "y (m)", "z (m)", "roll (deg)", "pitch (deg)", "yaw (deg)"],
        [["position, orientation", *(fixed(x, 4) for x in f.home_position), *(fixed(x, 3) for x in rpy)]],
        style="fit",
    )
    return [Table(header, rows, style="fit"), home]


def _joints_table(f: DesignFigures) -> list[Any]:
    """Joint coordinates (mm) and each leg's length at home and over the workspace, with the stroke."""
    rows = []
    for i in range(6):
        row = [str(i + 1), *(fixed(1e3 * x, 2, sign=False) for x in f.base_points[i])]
        local = f.platform_joints_local
        row += [fixed(1e3 * x, 2, sign=False) for x in local[i]] if local is not None else ["", "", ""]
        if f.leg_lengths_home is not None and f.leg_lengths_range is not None:
            lo, hi = 1e3 * f.leg_lengths_range[i]
            home = 1e3 * f.leg_lengths_home[i]
            row += [fixed(v, 2, sign=False) for v in (home, lo, hi, hi - lo)]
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
    note = Text(
        "Joint centres: base in the world frame, platform in the platform frame; lengths joint to joint, "
        "over the workspace poses used."
    )
    return [note, Table(header, rows)]


def _dampers_table(f: DesignFigures, safety_factor: float) -> list[Any]:
    """Each leg's damper as designed, the least that over-damps the workspace, and with the safety factor."""
    if f.damping is None:
        return []
    rows = []
    for i in range(6):
        need = None if f.needed_damping is None else float(f.needed_damping[i])
        rows.append(
            [
                str(i + 1),
                float(f.stiffness[i]),
                float(f.damping[i]),
                "none suffices" if need is None else need,
                "" if need is None else safety_factor * need,
            ]
        )
    header = ["leg", "stiffness (N/m)", "damper as designed (N s/m)", "least over-damping (N s/m)",
              f"with safety factor {safety_factor:g} (N s/m)"]  # fmt: skip
    return [Table(header, rows)]


def _measures_table(data: ReportData, d: DesignReport) -> Table:
    """The design's objectives, then the other measures its trial recorded, with units."""
    rows = [[n, d.values[n], unit(u)] for n, u in zip(data.objectives, data.units, strict=True)]
    rows += [[k, v, unit(measure(k).unit)] for k, v in d.measures.items() if k not in d.values]
    return Table(["measure", "value", "unit"], rows)


def _damping_table(f: DesignFigures) -> Table:
    """The design's damping: xi, xi*, the margin, the criterion, the model and the decisive pose."""
    return Table(
        ["damping", "value"],
        [
            ["xi of the legs (s)", f.xi],
            ["stiffness per leg (N/m)", ", ".join(number(k) for k in f.stiffness)],
            ["lowest frequency over the workspace (Hz)", f.mu_min / (2 * np.pi)],
            [CRITERION_WORDS[f.criterion].xi_star, f.xi_star],
            ["margin at the design's xi (–)", f.margin],
            ["over-damping test", CRITERION_WORDS[f.criterion].test],
            ["model beyond the paper", ", ".join(f.model) or "none"],
            ["decisive pose position (m)", _vector(f.decisive_position, 4)],
            ["decisive pose roll, pitch, yaw (deg)", _vector(f.decisive_rpy_deg, 3)],
            ["poses the margin and xi* are taken over (with the box's corners)", f.verdict_poses],
            ["workspace poses in the histograms (excluded by limits)", f"{f.poses_used} ({f.poses_excluded})"],
        ],
    )


def _bode_table(f: DesignFigures) -> Table:
    """Peak transmissibility, isolation frequency, static stiffness and peak compliance, home and decisive pose."""
    m = f.bode_measures
    assert m is not None and f.bode is not None
    rows = [
        ["peak transmissibility (–)", *m.peak_transmissibility],
        ["at (Hz)", *m.peak_transmissibility_hz],
        ["isolation frequency (Hz)", *m.isolation_frequency_hz],
        ["static stiffness at the point (N/m)", *m.static_stiffness],
        ["peak compliance at the point (m/N)", *m.peak_compliance],
        ["at (Hz)", *m.peak_compliance_hz],
    ]
    band = f"{number(m.band_hz[0])}-{number(m.band_hz[1])} Hz"
    return Table([f"frequency response ({band})", "home pose", "decisive pose"], rows)


def _modes_table(f: DesignFigures) -> Table:
    """Each mode's range of natural frequency and damping ratio over the workspace."""
    return Table(
        ["mode", "f min (Hz)", "f max (Hz)", "zeta min (–)", "zeta max (–)"],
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


def _screws_table(f: DesignFigures) -> Table:
    """Each harmonic screw at the home pose: frequency, pitch, a point of its axis and its direction."""
    return Table(
        ["mode", "f (Hz)", "pitch (m/rad)", "axis point (m)", "direction (–)"],
        [
            [
                str(j + 1),
                f.screw_frequencies_hz[j],
                f.screw_pitches[j],
                _vector(f.screw_points[j], 3),
                _vector(f.screw_directions[j], 3),
            ]
            for j in range(6)
        ],
    )


def _participation_table(f: DesignFigures) -> list[Any]:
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
    note = Text(
        "Modal participation at the home pose: effective mass per direction (rotations about the centre of mass "
        f"({_vector(p.reference_point, 3)}) m; each column sums to 100 %), and each leg's share of the mode's strain "
        "energy. Modes that share a frequency have no defined split between them, only its sums."
    )
    return [note, Table(header, rows)]


def _knock_table(f: DesignFigures) -> Table:
    """The knock at the decisive pose: where, the impulse, the peak displacement and the decay."""
    peak = np.abs(f.response_displacement).max(axis=0)
    return Table(
        ["knock", "value"],
        [
            ["knocked point (m)", _vector(f.knock_point, 4)],
            ["impulse, moment (N m s)", ", ".join(number(x) for x in f.knock_impulse[:3])],
            ["impulse, force (N s)", ", ".join(number(x) for x in f.knock_impulse[3:])],
            ["peak displacement x, y, z (m)", ", ".join(number(x) for x in peak)],
            ["slowest decay rate (1/s)", f.slowest_decay_rate],
            ["time constant (s)", 1.0 / f.slowest_decay_rate if f.slowest_decay_rate > 0 else math.inf],
        ],
    )


def _knock_moving_table(k: KnockResponse) -> Table:
    """A knock while moving: when, and the time-varying model's decay beside the frozen-time one's."""
    return Table(
        ["knock while moving", "time-varying", "frozen at the knock"],
        [
            ["knock time (s)", k.knock_time_s, k.knock_time_s],
            ["peak deviation, mass-weighted (m)", float(k.amplitude.max()), float(k.frozen_amplitude.max())],
            [f"settling time to {100 * SETTLE_FRACTION:g} % (s)", k.settling_time_s, k.frozen_settling_time_s],
            ["frozen-time miss (share of the peak)", k.difference, "–"],
        ],
    )


def _img(d: DesignReport, name: str, figures: set[str]) -> list[Any]:
    key = f"{d.anchor}-{name}.png"
    return [Image(key)] if key in figures else []


def design_section(data: ReportData, d: DesignReport, figures: set[str]) -> Section:
    """One design's section: its values and parameters, and for a chosen design what to fit, its
    damping, workspace, screws, margin and knock, each table followed by its figure."""
    out: list[Any] = [Heading(_design_title(d).capitalize(), 2)]  # the section holds the anchor
    f = d.figures
    if f is not None:
        out.append(Text(verdict(f), lead="Verdict."))
        out += fit_this(f, data.safety_factor)
    out.append(_measures_table(data, d))
    out.append(Table(["parameter", "value", "unit"], [[k, v, parameter_unit(k)] for k, v in d.params.items()]))
    if f is None:
        out.append(Text("On the front; not among the chosen designs, so drawn only in the front figure."))
        return Section(d.anchor, out)
    out += [Heading("Build sheet", 3), *_joints_table(f), *_dampers_table(f, data.safety_factor), _damping_table(f)]
    out += _img(d, "geometry", figures)
    out += [Heading("Frequencies and damping over the workspace", 3), _modes_table(f), *_img(d, "workspace", figures)]
    if f.heatmap_axes is None:
        out.append(Text("No heat map: the workspace has fewer than two free axes or is a list of poses."))
    out += _img(d, "heatmap", figures)
    out += [Heading("Harmonic screws at the home pose", 3), _screws_table(f)]
    if f.participation is not None:
        out += _participation_table(f)
    out += _img(d, "screws", figures)
    out += [Heading("Margin against xi", 3), *_img(d, "margin", figures)]
    out += [Heading("A knock at the decisive pose", 3), _knock_table(f), *_img(d, "impulse", figures)]
    if f.bode is not None:
        out += [Heading("Frequency response", 3), _bode_table(f), *_img(d, "bode", figures)]
    if f.trajectory_times is not None:
        out += [Heading("Along the trajectory", 3), *_img(d, "trajectory", figures)]
    if f.knock_while_moving is not None:
        out += [Heading("A knock while moving", 3), _knock_moving_table(f.knock_while_moving)]
        out += _img(d, "knock-moving", figures)
    return Section(d.anchor, out)


def knee_advice(data: ReportData) -> str:
    """Which design of a front to build and why: the knee, and what it trades against its neighbours.

    An epsilon-constraint front's knee is among its certified points (each level's best design),
    and the text says each point's gap to its bound.
    """
    if data.knee is None or not data.front:
        return ""
    rows = {int(t): i for i, t in enumerate(data.trial_numbers)}
    certified = {r["trial"]: r for r in data.front_levels if r["trial"] is not None and r["bound"] is not None}
    among = [t for t in certified if t in rows] if data.knee in certified else [t for t in data.front if t in rows]
    values = {t: data.trial_values[rows[t]] for t in among}
    order = sorted(values, key=lambda t: values[t][0])
    k = order.index(data.knee)
    v = values[data.knee]
    names = [f"{n} {number(x)} {unit(u)}" for n, x, u in zip(data.objectives, v, data.units, strict=True)]
    text = f"Build the knee, trial {data.knee} ({', '.join(names)}): the best compromise the front offers."
    if data.knee in certified:
        text = (
            f"Build the knee of the certified points, trial {data.knee} ({', '.join(names)}): the best "
            f"compromise the front offers. {_certified_words(data, certified[data.knee])}"
        )
    for j in (k - 1, k + 1):
        if 0 <= j < len(order):
            w = values[order[j]]
            change = [
                f"{data.objectives[i]} {100 * (w[i] - v[i]) / abs(v[i]):+.1f} %" for i in range(len(v)) if v[i] != 0
            ]
            gap = certified.get(order[j], {}).get("gap") if data.knee in certified else None
            said = "" if gap is None else f" (gap {100 * gap:.2f} % to its level's bound)"
            text += f" Trial {order[j]} beside it on the front changes {', '.join(change)}{said}."
    return text


def _certified_words(data: ReportData, row: dict[str, Any]) -> str:
    """What a level's certificate says of its best design, in a sentence."""
    first, second = data.objectives
    word = "at most" if data.senses[1] == "min" else "at least"
    better = "less" if data.senses[0] == "min" else "more"
    u0, u1 = unit(data.units[0]), unit(data.units[1])
    gap = "" if row["gap"] is None else f" (gap {100 * row['gap']:.2f} %, on mu_min^2)"
    return (
        f"No design with {second} {word} {number(row['level'])} {u1} has {better} {first} than "
        f"{number(row['bound'])} {u0}{gap}."
    )


def _front_rows(data: ReportData) -> list[list[Any]]:
    """The front's ends (each objective optimised alone) and its hypervolume, when the run has them."""
    rows: list[list[Any]] = []
    units = dict(zip(data.objectives, data.units, strict=True))
    for e in data.front_ends:
        if e.get("best") is not None:
            shown = f"{cell(e['best'])} {unit(units.get(e['objective']))}"
            rows.append([f"{e['objective']} alone ({e['trials']} trials)", shown])
    hv = data.hypervolume
    if hv is not None:
        ref = ", ".join(cell(x) for x in hv["reference_point"])
        product = " × ".join(unit(u) for u in data.units)
        rows.append(
            ["hypervolume of the front", f"{cell(hv['value'])} {product} (reference point {ref}: {hv['reference']})"]
        )
    return rows


def _run_table(data: ReportData) -> Table:
    """The run at a glance: its objectives, evaluations and folder."""
    p = data.provenance
    objectives = ", ".join(
        f"{n} ({s}, {unit(u)})" for n, s, u in zip(data.objectives, data.senses, data.units, strict=True)
    )
    return Table(
        ["run", "value"],
        [
            ["objectives", objectives],
            ["evaluations (feasible)", f"{p.get('evaluations')} ({p.get('feasible_evaluations')})"],
            *_front_rows(data),
            ["run folder", data.run_dir],
        ],
    )


def _overview(data: ReportData, figures: set[str]) -> list[Any]:
    """The Pareto front (several objectives) or the convergence (one)."""
    if not data.multi:
        return [_h("Convergence"), *([Image("convergence.png")] if "convergence.png" in figures else [])]
    out: list[Any] = [_h("Pareto front"), *([Image("pareto.png")] if "pareto.png" in figures else [])]
    if "front-gaps.png" in figures:
        out.append(Image("front-gaps.png"))
    out.append(
        Text(
            "The knee is the front's design farthest inside the hyperplane through its extremes, with each "
            "objective scaled to [0, 1] over the front."
        )
    )
    advice = knee_advice(data)
    if advice:
        out.append(Text(advice, lead="Which to build."))
    return out


def _designs(data: ReportData) -> list[Any]:
    """The designs table (one row a design, linked to its section), or the note that none was found."""
    if not data.designs:
        return [Text("No feasible design was found: there is no design to show.")]
    header = ["trial", "role", *[f"{n} ({unit(u)})" for n, u in zip(data.objectives, data.units, strict=True)]]
    extra = sorted({k for d in data.designs for k in d.measures} - set(data.objectives))
    header += [f"{k} ({unit(measure(k).unit)})" for k in extra]
    params = list(data.designs[0].params)
    header += params
    rows = []
    for d in sorted(data.designs, key=lambda d: data.front.index(d.trial) if d.trial in data.front else 0):
        rows.append(
            [
                Link(str(d.trial), d.anchor),
                ", ".join(d.roles),
                *[d.values[n] for n in data.objectives],
                *[d.measures.get(k) for k in extra],
                *[d.params[k] for k in params],
            ]
        )
    return [_h("Designs on the front" if data.multi else "Best design"), Table(header, rows, text_columns=2)]


def _certificates(data: ReportData) -> list[Any]:
    out: list[Any] = []
    if data.outer_front:
        out.append(_h("Certified outer front"))
        out.append(
            Text(
                "At each footprint level no layout of the design space within that footprint beats the bound "
                "(the geometry relaxation of the space cut down to it); the gap is on mu_min^2."
            )
        )
        missing = {True: "no layout", False: "none"}
        rows = [
            [r["footprint_m"], missing[r["no_layout"]] if r["bound"] is None else r["bound"], r["best"], r["gap"]]
            for r in data.outer_front
        ]
        out.append(Table(["footprint at most (m)", "bound", "best found", "gap (–)"], rows, text_columns=0))
    if data.front_levels:
        first, second = data.objectives
        word = "at most" if data.senses[1] == "min" else "at least"
        out.append(_h("Certified front"))
        out.append(
            Text(
                f"Each level is a run of {first} alone among the designs with {second} {word} the level, with the "
                "certified bound of that run: no design within the level beats the bound. The best found is the "
                "best feasible trial of the front within the level; the gap is bound / best - 1 on mu_min^2."
            )
        )
        rows = [
            [
                r["level"],
                r["best"],
                r["bound"],
                None if r["gap"] is None else f"{100 * r['gap']:.2f} %",
                "" if r["trial"] is None else str(r["trial"]),
                _level_note(r),
            ]
            for r in data.front_levels
        ]
        header = [
            f"{second} {word} ({unit(data.units[1])})",
            f"best {first} ({unit(data.units[0])})",
            f"bound ({unit(data.units[0])})",
            "gap",
            "trial",
            "note",
        ]
        out.append(Table(header, rows, text_columns=0))
    if data.bound is not None:
        out.append(_h("Bound and gap"))
        how = "bound / best - 1, measured on mu_min^2" if data.gap_on == "mu_min^2" else f"measured on {data.gap_on}"
        gap = "" if data.gap is None else f"{100 * data.gap:.2f} % ({how})"
        out.append(Table(["certificate", "value"], [["bound", data.bound], ["gap", gap]]))
    return out


def _level_note(row: dict[str, Any]) -> str:
    """Why a level's bound is missing or looser than the level (one line)."""
    if row["bound"] is None:
        return row["bound_reason"] or "no bound"
    return row["bound_reason"] or ""  # a bound over the whole space where the level is a constraint it cannot see


def _provenance(data: ReportData) -> list[Any]:
    """Where the run came from, and the problem file's text."""
    p = data.provenance
    versions = p.get("versions") or {}
    return [
        _h("Provenance"),
        Table(
            ["item", "value"],
            [
                ["problem file", p.get("problem_file")],
                ["study", p.get("study")],
                ["study file", p.get("study_file")],
                ["sampler", p.get("sampler")],
                ["seed", None if p.get("seed") is None else str(p.get("seed"))],
                ["trials requested", p.get("trials_requested")],
                ["evaluations", p.get("evaluations")],
                ["wall time, all sessions (s)", p.get("wall_time_total_s")],
                *[[f"version of {k}", str(v)] for k, v in versions.items()],
            ],
        ),
        Pre(p.get("problem_text") or ""),
    ]


def page_blocks(data: ReportData, figures: set[str]) -> list[Any]:
    """The whole report, in order: summary, the run, front or convergence, designs, certificates,
    each design's section and the provenance."""
    out: list[Any] = []
    if data.description:
        out.append(Text(data.description))
    out.append(Text(data.message))
    if data.checks:  # first, before any number the reader might take from the files
        out.append(Alert("The run folder disagrees with its study", list(data.checks)))
    out.append(_run_table(data))
    out += _overview(data, figures)
    out += _designs(data)
    out += _certificates(data)
    out += [design_section(data, d, figures) for d in data.designs]
    out += _provenance(data)
    return out
