"""Reports of optimisation runs, the figures: drawn with matplotlib (Agg) from the report data."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import plot
from .._imports import optional
from .._validate import printable  # names in titles: a control character is a missing glyph and a warning
from ..analysis import CRITERION_WORDS, SETTLE_FRACTION, KnockResponse
from ._content import DesignFigures, DesignReport, ReportData

__all__: list[str] = []


# --- rendering ------------------------------------------------------------------------------


def _pyplot() -> Any:
    matplotlib = optional("matplotlib")
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


@dataclass(frozen=True)
class _Figure:
    name: str
    png: bytes
    alt: str
    caption: str


def _save(plt: Any, fig: Any, name: str, alt: str, caption: str) -> _Figure:
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return _Figure(name, buffer.getvalue(), alt, caption)


def _trials(data: ReportData) -> plot.Trials:
    """The report's trials as the plotting room reads them (one record, drawn by the same functions)."""
    return plot.Trials(
        objectives=data.objectives,
        senses=data.senses,
        units=data.units,
        numbers=data.trial_numbers,
        feasible=data.trial_feasible,
        values=data.trial_values,
        front=data.front,
        knee=data.knee,
        bound=data.bound,
        gap=data.gap,
        outer_front=data.outer_front,
        front_levels=data.front_levels,
    )


def _front_figure(plt: Any, data: ReportData) -> _Figure:
    m = len(data.objectives)
    trials = _trials(data)
    values = data.trial_values
    ok = data.trial_feasible & np.all(np.isfinite(values), axis=1)
    if m == 2:
        fig, ax = plt.subplots(figsize=(7.5, 5.2), layout="constrained")
        plot.front(trials, (0, 1), ax=ax)
        ax.legend(fontsize=8, framealpha=0.9)
    else:
        fig, grid = plt.subplots(m, m, figsize=(2.6 * m + 1, 2.6 * m + 0.5), squeeze=False, layout="constrained")
        for k in range(m):
            grid[k, k].hist(values[ok, k], bins=20, color="#9aa7b8")
            grid[k, k].set_title(data.objectives[k], fontsize=9)
        for r in range(m):
            for c in range(m):
                if r != c:
                    plot.front(trials, (c, r), ax=grid[r, c], short_labels=True)
                    grid[r, c].tick_params(labelsize=7)
                    grid[r, c].xaxis.label.set_fontsize(8)
                    grid[r, c].yaxis.label.set_fontsize(8)
        handles, labels = grid[1, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncols=4, fontsize=8)
    fig.suptitle(f"{printable(data.problem)}: Pareto front of {len(data.front)} designs, knee trial {data.knee}")
    alt = (
        f"Pareto front of {' against '.join(data.objectives)}: {int(ok.sum())} feasible trials, "
        f"{len(data.front)} on the front (trials {', '.join(map(str, data.front))}), knee trial {data.knee}"
    )
    caption = (
        "Every feasible trial: the non-dominated ones in blue (the knee, the ends and others that fit labelled by "
        "trial number; the designs table lists them all), dominated ones grey, "
        "infeasible ones as light crosses; the star is the knee."
        + (
            " The dashed red staircase is the certified outer front: no layout of the design space with a "
            "footprint up to a level beats the bound there (the geometry relaxation at that level)."
            if data.outer_front
            else ""
        )
        + (
            " The dashed red staircase is the certified bound at each level of "
            f"{data.objectives[1]}: no design within a level beats it (the level's own single-objective bound)."
            if data.front_levels and any(r["bound"] is not None for r in data.front_levels)
            else ""
        )
        + (" Off-diagonal panels pair the objectives, the diagonal shows each one's spread." if m > 2 else "")
    )
    return _save(plt, fig, "pareto.png", alt, caption)


def _levels_figure(plt: Any, data: ReportData) -> _Figure:
    """The gap of each level of an epsilon-constraint front to its certified bound."""
    fig, ax = plt.subplots(figsize=(7.5, 3.0), layout="constrained")
    plot.front_gaps(_trials(data), ax=ax)
    rows = [r for r in data.front_levels if r["gap"] is not None]
    worst = max((r["gap"] for r in rows), default=None)
    alt = f"Gap of each of {len(data.front_levels)} levels of {data.objectives[1]} to its certified bound" + (
        "" if worst is None else f", the largest {100 * worst:.2f} %"
    )
    caption = (
        "Each level's best design against its certified bound: the gap (bound / best - 1, on mu_min^2), "
        "in percent; a level without a bar has no bound (the table says why)."
    )
    return _save(plt, fig, "front-gaps.png", alt, caption)


def _convergence_figure(plt: Any, data: ReportData) -> _Figure:
    v = data.trial_values[:, 0]
    ok = data.trial_feasible & np.isfinite(v)
    fig, ax = plt.subplots(figsize=(7.5, 4.5), layout="constrained")
    plot.convergence(_trials(data), ax=ax)
    ax.set_title(f"{printable(data.problem)}: convergence of {data.objectives[0]}")
    best = [float(x) for x in v[np.isin(data.trial_numbers, data.front[:1])]]
    final = best[0] if best else math.nan
    alt = (
        f"Convergence of {data.objectives[0]} over {len(v)} trials: {int(ok.sum())} feasible, "
        f"best {final:.6g} {data.units[0]} at trial {data.front[0] if data.front else 'none'}"
    )
    return _save(plt, fig, "convergence.png", alt, "Each feasible trial's objective and the best so far.")


def _design_title(d: DesignReport) -> str:
    return f"trial {d.trial}" + (f" ({', '.join(d.roles)})" if d.roles else "")


def _design_figures_png(plt: Any, data: ReportData, d: DesignReport) -> list[_Figure]:
    """Draw the figures of a chosen design's full section.

    Returns
    -------
    list of _Figure
        Geometry, workspace histograms, the heat maps (when the design has them), harmonic
        screws, margin against xi and the impulse response, in the order the page shows them.
    """
    f = d.figures
    assert f is not None
    title = _design_title(d)
    prefix = f"{d.anchor}-"
    out = [_geometry_figure(plt, f, title, prefix), _workspace_figure(plt, f, title, prefix)]
    heatmap = _heatmap_figure(plt, f, title, prefix)
    if heatmap is not None:
        out.append(heatmap)
    out.append(_screws_figure(plt, f, title, prefix))
    out.append(_margin_figure(plt, f, title, prefix))
    out.append(_impulse_figure(plt, f, title, prefix))
    if f.bode is not None:
        out.append(_bode_figure(plt, f, title, prefix))
    if f.trajectory_times is not None:
        out.append(_trajectory_figure(plt, f, title, prefix))
    if f.knock_while_moving is not None:
        out.append(_knock_moving_figure(plt, f.knock_while_moving, title, prefix))
    return out


def _joints(f: DesignFigures) -> plot.Joints:
    return plot.Joints(f.base_points, f.platform_points)


def _geometry_figure(plt: Any, f: DesignFigures, title: str, prefix: str) -> _Figure:
    """Draw the design at its home pose.

    Returns
    -------
    _Figure
        ``<prefix>geometry.png``: base, platform and legs in 3-D, legs and joints numbered.
    """
    fig = plt.figure(figsize=(6.2, 5.6), layout="constrained")
    ax = plot.geometry(_joints(f), ax=fig.add_subplot(projection="3d"))
    ax.set_title(f"{title}: base, platform and legs at home")
    r_base = float(np.max(np.linalg.norm(f.base_points[:, :2] - f.base_points[:, :2].mean(0), axis=1)))
    height = float(f.platform_points[:, 2].mean() - f.base_points[:, 2].mean())
    return _save(
        plt,
        fig,
        prefix + "geometry.png",
        f"3-D drawing of {title}: base joints on a radius of {r_base:.3g} m, platform {height:.3g} m above, six legs "
        "numbered 1 to 6",
        "The design at its home pose: base (grey), platform (blue) and the six legs (red), numbered as the build "
        "sheet's rows; leg i joins base joint a_i to platform joint b_i.",
    )


def _workspace_figure(plt: Any, f: DesignFigures, title: str, prefix: str) -> _Figure:
    """Draw the histograms over the workspace poses.

    Returns
    -------
    _Figure
        ``<prefix>workspace.png``: each mode's natural frequency (left) and the lowest
        modal damping ratio (right).
    """
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
    for j in range(6):
        a1.hist(f.frequencies_hz[:, j], bins=30, alpha=0.6, label=f"mode {j + 1}")
    a1.set_xlabel("natural frequency (Hz)")
    a1.set_ylabel("poses")
    a1.legend(fontsize=7, ncol=2)
    zmin = f.damping_ratios[:, 0]
    a2.hist(zmin, bins=30, color="#1f5fa8")
    lo, hi = float(zmin.min()), float(zmin.max())
    if hi - lo < 1e-9 * max(abs(hi), 1e-12):  # one value: a window around it, not 0 to 1
        a2.set_xlim(lo * 0.95 - 1e-12, hi * 1.05 + 1e-12)
    if lo * 0.5 <= 1.0 <= hi * 1.5 + 1e-12:  # critical damping drawn only where the data are
        a2.axvline(1.0, c="k", ls="--", lw=1)
    else:
        side = "above" if hi < 1.0 else "below"
        a2.text(
            0.98,
            0.95,
            f"critical damping (1) lies far {side}",
            transform=a2.transAxes,
            ha="right",
            va="top",
            fontsize=8,
        )
    a2.set_xlabel(CRITERION_WORDS[f.criterion].damping_ratio)
    a2.set_ylabel("poses")
    fig.suptitle(f"{title}: over {f.poses_used} workspace poses")
    f_lo, f_hi = float(f.frequencies_hz.min()), float(f.frequencies_hz.max())
    return _save(
        plt,
        fig,
        prefix + "workspace.png",
        f"Histograms over {f.poses_used} workspace poses of {title}: natural frequencies from {f_lo:.3g} to "
        f"{f_hi:.3g} Hz; lowest damping ratio from {zmin.min():.3g} to {zmin.max():.3g}",
        "Left: each mode's natural frequency over the workspace. Right: the lowest modal damping ratio; "
        "the dashed line is critical damping.",
    )


def _heatmap_figure(plt: Any, f: DesignFigures, title: str, prefix: str) -> _Figure | None:
    """Draw the heat maps over two workspace axes.

    Returns
    -------
    _Figure or None
        ``<prefix>heatmap.png``: the lowest frequency (left) and the damping index (right);
        None when the design has no heat maps.
    """
    if f.heatmap_axes is None or f.heatmap_ticks is None:
        return None
    assert f.heatmap_frequency_hz is not None and f.heatmap_zeta_min is not None
    names = f.heatmap_axes
    cut = plot.WorkspaceSlice(
        axes=names,
        ticks=f.heatmap_ticks,
        frequency_hz=f.heatmap_frequency_hz,
        damping_index=f.heatmap_zeta_min,
        margin=f.heatmap_margin if f.heatmap_margin is not None else np.full_like(f.heatmap_zeta_min, np.nan),
        through=np.zeros(6),
        criterion=f.criterion,
    )
    fig, (h1, h2) = plt.subplots(1, 2, figsize=(10, 4.0), layout="constrained")
    plot.workspace_margin(cut, quantity="frequency", ax=h1)
    plot.workspace_margin(cut, quantity="damping_index", ax=h2)
    fig.suptitle(f"{title}: over {names[0]} and {names[1]}, the other axes at the decisive pose")
    finite = f.heatmap_frequency_hz[np.isfinite(f.heatmap_frequency_hz)]
    lo = f"{finite.min():.3g}" if finite.size else "none"
    hi = f"{finite.max():.3g}" if finite.size else "none"
    return _save(
        plt,
        fig,
        prefix + "heatmap.png",
        f"Heat maps of {title} over the {names[0]} and {names[1]} offsets: lowest frequency from {lo} to {hi} "
        "Hz, and the lowest damping ratio",
        "The lowest frequency (left) and lowest modal damping ratio (right) over two workspace axes; "
        "blank cells break a stroke or joint limit.",
    )


def _screws_figure(plt: Any, f: DesignFigures, title: str, prefix: str) -> _Figure:
    """Draw the harmonic screw axes at the home pose through the platform.

    Returns
    -------
    _Figure
        ``<prefix>screws.png``: the six axes (dashed), each labelled by frequency and pitch.
    """
    fig = plt.figure(figsize=(7.0, 7.0), layout="constrained")
    drawn = plot.ModeAxes(_joints(f), f.screw_frequencies_hz, f.screw_points, f.screw_directions, f.screw_pitches)
    ax = plot.modes(drawn, ax=fig.add_subplot(projection="3d"))
    ax.get_legend().remove()  # below the drawing, where it hides nothing
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncols=2, fontsize=7)
    ax.set_title(f"{title}: harmonic screw axes at home")
    return _save(
        plt,
        fig,
        prefix + "screws.png",
        f"The six harmonic screw axes of {title} at the home pose, drawn through the platform; frequencies "
        + ", ".join(f"{x:.3g}" for x in f.screw_frequencies_hz)
        + " Hz",
        "Each mode's screw axis (dashed) near the platform; the table below gives the axes and pitches.",
    )


def _margin_figure(plt: Any, f: DesignFigures, title: str, prefix: str) -> _Figure:
    """Draw the over-damping margin against xi.

    Returns
    -------
    _Figure
        ``<prefix>margin.png``: the margin curve, xi* and the design's xi.
    """
    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.plot(
        f.margin_xi * 1e3,
        f.margin_curve,
        c="#1f5fa8",
        label=CRITERION_WORDS[f.criterion].margin_curve,
    )
    ax.axhline(0.0, c="k", lw=0.8)
    ax.axvline(f.xi_star * 1e3, c="#c0392b", ls="--", label=f"xi* = {f.xi_star * 1e3:.4g} ms")
    ax.scatter([f.xi * 1e3], [f.margin], marker="o", s=50, c="#e8a317", ec="k", zorder=3, label="design's xi")
    ax.set_xlabel("xi = delta / k (ms)")
    ax.set_ylabel("over-damping margin")
    ax.legend(fontsize=8)
    ax.set_title(f"{title}: margin against xi over the workspace")
    return _save(
        plt,
        fig,
        prefix + "margin.png",
        f"Over-damping margin of {title} against xi: zero at xi* = {f.xi_star * 1e3:.4g} ms; at the design's "
        f"xi = {f.xi * 1e3:.4g} ms the margin is {f.margin:+.3g}",
        "The margin over the workspace (its decisive pose refined) as the damping ratio xi varies; "
        "positive means over-damped everywhere.",
    )


def _impulse_figure(plt: Any, f: DesignFigures, title: str, prefix: str) -> _Figure:
    """Draw the free response to the knock at the decisive pose.

    Returns
    -------
    _Figure
        ``<prefix>impulse.png``: the knocked point's x, y, z displacement against time.
    """
    fig, ax = plt.subplots(figsize=(7.5, 4), layout="constrained")
    peak = float(np.max(np.abs(f.response_displacement)))
    # the largest unit in which the peak is at least 1
    scale, unit = (1e3, "mm") if peak >= 1e-3 else (1e6, "µm") if peak >= 1e-6 else (1e9, "nm")
    t_scale, t_unit = (1e3, "ms") if f.response_times[-1] < 1.0 else (1.0, "s")
    for k, axis_name in enumerate("xyz"):
        ax.plot(f.response_times * t_scale, f.response_displacement[:, k] * scale, label=axis_name)
    ax.set_xlabel(f"time after the knock ({t_unit})")
    ax.set_ylabel(f"displacement ({unit})")
    ax.legend(fontsize=8)
    ax.set_title(f"{title}: a 1 N s knock at the decisive pose")
    return _save(
        plt,
        fig,
        prefix + "impulse.png",
        f"Impulse response of the platform centre of {title} after a 1 N s knock at the decisive pose: peak "
        f"{peak * scale:.3g} {unit}, slowest decay rate {f.slowest_decay_rate:.3g} 1/s",
        "Displacement of the platform joints' centroid (world x, y, z) after a knock along its motion in the "
        "lowest mode.",
    )


def _bode_figure(plt: Any, f: DesignFigures, title: str, prefix: str) -> _Figure:
    """Draw the Bode magnitudes: transmissibility from the floor and compliance at the point.

    Returns
    -------
    _Figure
        ``<prefix>bode.png``: two log-log panels over the ``[analysis]`` band, at the home
        pose and the decisive pose, with the natural frequencies at home marked.
    """
    r, m = f.bode, f.bode_measures
    assert r is not None and m is not None
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True, layout="constrained")
    labels = ("home pose", "decisive pose")
    if r.transmissibility_gain is not None:
        plot.frequency_response(r, "transmissibility", ax=top, labels=labels, isolation_hz=m.isolation_frequency_hz[0])
        top.set_xlabel("")
    plot.frequency_response(r, "compliance", ax=bottom, labels=labels)
    point = ", ".join(f"{x:+.3f}" for x in r.point)
    top.set_title(f"{title}: floor to platform, and compliance at ({point}) m")
    peak = m.peak_transmissibility[0]
    return _save(
        plt,
        fig,
        prefix + "bode.png",
        f"Bode magnitudes of {title}: transmissibility from the floor (peak {peak:.3g} at "
        f"{m.peak_transmissibility_hz[0]:.3g} Hz at home) and compliance at the point ({point}) m (peak "
        f"{m.peak_compliance[0]:.3g} m/N), at the home and the decisive pose",
        "Largest singular values over frequency: transmissibility of rigid floor motion to the platform (rotations "
        f"weighed by {r.length_scale:.3g} m; 1 is no isolation), and displacement per force at the point. Grey "
        "lines: natural frequencies at home.",
    )


def _trajectory_figure(plt: Any, f: DesignFigures, title: str, prefix: str) -> _Figure:
    """Draw the lowest frequency and the margin along the trajectory.

    Returns
    -------
    _Figure
        ``<prefix>trajectory.png``: two panels against time, the worst instant marked.
    """
    t, fr, margin = f.trajectory_times, f.trajectory_frequency_hz, f.trajectory_margin
    assert t is not None and fr is not None
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 5.5), sharex=True, layout="constrained")
    top.plot(t, fr)
    top.set_ylabel("lowest frequency (Hz)")
    worst = int(np.argmin(fr))
    if margin is not None:
        bottom.plot(t, margin)
        bottom.axhline(0.0, color="0.5", linewidth=0.8)
        worst = int(np.argmin(margin))
        bottom.plot([t[worst]], [margin[worst]], "o", color="C3", label=f"worst instant, t = {t[worst]:.3g} s")
        bottom.legend(fontsize=8)
    bottom.set_ylabel("over-damping margin (–)")
    bottom.set_xlabel("time along the trajectory (s)")
    top.set_title(f"{title}: along the trajectory")
    low = float(np.min(margin)) if margin is not None else float("nan")
    return _save(
        plt,
        fig,
        prefix + "trajectory.png",
        f"Lowest natural frequency and over-damping margin of {title} along the trajectory, "
        f"{t[0]:.3g} to {t[-1]:.3g} s: lowest margin {low:.3g} at t = {t[worst]:.3g} s",
        "The margin is positive where no mode rings after a knock; instants outside the limits are left out.",
    )


def _knock_moving_figure(plt: Any, knock: KnockResponse, title: str, prefix: str) -> _Figure:
    """Draw a knock while moving (:func:`stewart_opt.plot.knock_response`).

    Returns
    -------
    _Figure
        ``<prefix>knock-moving.png``: the integrated deviation and the frozen-time one, with their envelopes.
    """
    fig, ax = plt.subplots(figsize=(7.5, 4.2), layout="constrained")
    plot.knock_response(knock, ax=ax)
    ax.set_title(f"{title}: a knock at t = {knock.knock_time_s:.3g} s while moving")

    def settle(t: float | None) -> str:
        return "not within the window" if t is None else f"{t:.3g} s"

    return _save(
        plt,
        fig,
        prefix + "knock-moving.png",
        f"A knock of {title} while it moves, at t = {knock.knock_time_s:.3g} s (the least moving margin that "
        f"leaves the decay time before the path ends): settled in {settle(knock.settling_time_s)}, "
        f"{settle(knock.frozen_settling_time_s)} by the frozen-time model, which misses "
        f"{100 * knock.difference:.3g} % of the peak",
        "The deviation from the nominal motion, mass-weighted, after an impulse of 1 N s along x through the centre "
        "of mass: the time-varying model integrated (solid) and the model frozen at the knock (dashed), each with "
        f"its decay envelope; the dotted lines mark {100 * SETTLE_FRACTION:g} % of the peak and the settling times.",
    )
