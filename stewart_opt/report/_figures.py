"""Reports of optimisation runs, the figures: drawn with matplotlib (Agg) from the report data."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._imports import optional
from .._validate import printable  # names in titles: a control character is a missing glyph and a warning
from ..analysis import CRITERION_WORDS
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


def _label(data: ReportData, k: int) -> str:
    unit = data.units[k]
    return f"{data.objectives[k]} ({unit}, {'lower' if data.senses[k] == 'min' else 'higher'} is better)"


def _outer_staircase(data: ReportData, i: int, j: int) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """The outer front as a staircase in the panel of objectives ``(i, j)``: over footprints
    between two levels the bound is the upper level's (every layout within it is bounded)."""
    rows = [r for r in data.outer_front if r["bound"] is not None]
    if not rows or "footprint" not in (data.objectives[i], data.objectives[j]):
        return None
    fp = [float(r["footprint_m"]) for r in rows]  # type: ignore[arg-type]
    b = [float(r["bound"]) for r in rows]  # type: ignore[arg-type]
    first = fp[0] - (fp[1] - fp[0] if len(fp) > 1 else 0.05 * abs(fp[0]))
    xs, ys = [first], [b[0]]
    for k in range(len(fp)):
        xs += [fp[k], fp[k]] if k + 1 < len(fp) else [fp[k]]
        ys += [b[k], b[k + 1]] if k + 1 < len(fp) else [b[k]]
    f, v = np.array(xs), np.array(ys)
    return (f, v) if data.objectives[i] == "footprint" else (v, f)


def _label_front(fig: Any, ax: Any, trials: Any, x: Any, y: Any, knee: int | None) -> None:
    """Label the knee, the front's two ends and as many others as fit without overlapping
    (their text boxes, as drawn); the designs table lists every trial of the front."""
    if len(trials) == 0:
        return
    order = np.argsort(x)
    first = [int(k) for k in np.flatnonzero(trials == knee)] + [int(order[0]), int(order[-1])]
    rest = [int(k) for k in order[np.linspace(0, len(order) - 1, min(len(order), 12)).round().astype(int)]]
    renderer = fig.canvas.get_renderer()
    placed: list[Any] = []
    for k in dict.fromkeys(first + rest):  # in that order, each once
        text = ax.annotate(
            str(trials[k]), (x[k], y[k]), xytext=(4, 4), textcoords="offset points", fontsize=7, color="#123d6b"
        )
        box = text.get_window_extent(renderer).expanded(1.15, 1.3)
        if any(box.overlaps(other) for other in placed):
            text.remove()
        else:
            placed.append(box)


def _front_figure(plt: Any, data: ReportData) -> _Figure:
    m = len(data.objectives)
    values = data.trial_values
    ok = data.trial_feasible & np.all(np.isfinite(values), axis=1)
    on_front = np.isin(data.trial_numbers, data.front) & ok
    dominated = ok & ~on_front
    infeasible = ~data.trial_feasible & np.all(np.isfinite(values), axis=1)
    knee = data.trial_numbers == data.knee
    fv = values[on_front]
    order = np.argsort(fv[:, 0])
    if m == 2:
        fig, ax = plt.subplots(figsize=(7.5, 5.2), layout="constrained")
        pairs = [(ax, 0, 1)]
    else:
        fig, grid = plt.subplots(m, m, figsize=(2.6 * m + 1, 2.6 * m + 0.5), squeeze=False, layout="constrained")
        pairs = [(grid[r, c], c, r) for r in range(m) for c in range(m) if r != c]
        for k in range(m):
            grid[k, k].hist(values[ok, k], bins=20, color="#9aa7b8")
            grid[k, k].set_title(data.objectives[k], fontsize=9)
    for ax, i, j in pairs:
        ax.scatter(values[infeasible, i], values[infeasible, j], marker="x", s=14, c="#d0d0d0", label="infeasible")
        ax.scatter(values[dominated, i], values[dominated, j], s=16, c="#a8a8a8", label="dominated")
        ax.scatter(fv[:, i], fv[:, j], s=30, c="#1f5fa8", zorder=3, label="Pareto front")
        if m == 2:
            ax.plot(fv[order, i], fv[order, j], c="#1f5fa8", lw=0.8, alpha=0.6, zorder=2)
        ax.scatter(values[knee, i], values[knee, j], marker="*", s=260, c="#e8a317", ec="k", zorder=4, label="knee")
        stair = _outer_staircase(data, i, j)
        if stair is not None:
            ax.plot(*stair, c="#b5312a", lw=1.4, ls="--", zorder=2, label="certified outer front")
        # the view holds the feasible trials (and the outer front); far-off infeasible ones fall outside it
        for k, setter in ((i, ax.set_xlim), (j, ax.set_ylim)):
            seen = values[ok, k] if stair is None else np.concatenate([values[ok, k], stair[0 if k == i else 1]])
            lo, hi = float(seen.min()), float(seen.max())
            pad = 0.08 * (hi - lo) if hi > lo else 0.05 * max(abs(hi), 1e-12)
            setter(lo - pad, hi + pad)
        _label_front(fig, ax, data.trial_numbers[on_front], fv[:, i], fv[:, j], data.knee)
        if m == 2:
            ax.set_xlabel(_label(data, i))
            ax.set_ylabel(_label(data, j))
        else:
            ax.tick_params(labelsize=7)
            ax.set_xlabel(f"{data.objectives[i]} ({data.units[i]})", fontsize=8)
            ax.set_ylabel(f"{data.objectives[j]} ({data.units[j]})", fontsize=8)
    if m == 2:
        pairs[0][0].legend(fontsize=8, framealpha=0.9)
    else:
        handles, labels = pairs[0][0].get_legend_handles_labels()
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
        + (" Off-diagonal panels pair the objectives, the diagonal shows each one's spread." if m > 2 else "")
    )
    return _save(plt, fig, "pareto.png", alt, caption)


def _convergence_figure(plt: Any, data: ReportData) -> _Figure:
    v = data.trial_values[:, 0]
    ok = data.trial_feasible & np.isfinite(v)
    sign = 1.0 if data.senses[0] == "max" else -1.0
    best = np.full(len(v), np.nan)
    running = -np.inf
    for i, x in enumerate(np.where(ok, sign * v, -np.inf)):  # a running best over trials, not poses
        running = max(running, x)
        best[i] = sign * running if np.isfinite(running) else np.nan
    fig, ax = plt.subplots(figsize=(7.5, 4.5), layout="constrained")
    ax.scatter(data.trial_numbers[ok], v[ok], s=12, c="#8fa5c0", label="feasible trial")
    ax.step(data.trial_numbers, best, where="post", c="#1f5fa8", lw=1.6, label="best so far")
    if (~ok).any():
        low = np.nanmin(v[ok]) if ok.any() else 0.0
        ax.scatter(data.trial_numbers[~ok], np.full(int((~ok).sum()), low), marker="|", c="#c0c0c0", label="infeasible")
    if data.front:
        t = data.front[0]
        ax.scatter([t], v[data.trial_numbers == t], marker="*", s=220, c="#e8a317", ec="k", zorder=4, label="best")
    if data.bound is not None and np.isfinite(data.bound):
        gap = "" if data.gap is None else f", gap {100 * data.gap:.2f} % on mu_min^2"
        ax.axhline(data.bound, c="#b5312a", ls="--", lw=1.2, label=f"certified bound {data.bound:.4g}{gap}")
    ax.set_xlabel("trial")
    ax.set_ylabel(_label(data, 0))
    ax.legend(fontsize=8)
    ax.set_title(f"{printable(data.problem)}: convergence of {data.objectives[0]}")
    final = best[-1] if len(best) else math.nan
    alt = (
        f"Convergence of {data.objectives[0]} over {len(v)} trials: {int(ok.sum())} feasible, "
        f"best {final:.6g} {data.units[0]} at trial {data.front[0] if data.front else 'none'}"
    )
    return _save(plt, fig, "convergence.png", alt, "Each feasible trial's objective and the best so far.")


def _draw_platform(ax: Any, f: DesignFigures, extra: NDArray[np.float64] | None = None) -> None:
    """Base, platform and legs; the view holds them and the ``extra`` points ``(n, 3)``."""
    a, b = f.base_points, f.platform_points
    ring = [0, 1, 2, 3, 4, 5, 0]
    for pts, colour, label in ((a, "#555555", "base"), (b, "#1f5fa8", "platform")):
        centre = pts.mean(axis=0)
        angle = np.argsort(np.arctan2(pts[:, 1] - centre[1], pts[:, 0] - centre[0]))
        loop = pts[angle][ring]
        ax.plot(loop[:, 0], loop[:, 1], loop[:, 2], c=colour, lw=2, label=label)
    for i in range(6):
        ax.plot(*np.column_stack([a[i], b[i]]), c="#c0392b", lw=1.6, label="legs" if i == 0 else None)
    ax.scatter(*a.T, c="#555555", s=12)
    ax.scatter(*b.T, c="#1f5fa8", s=12)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    span = np.vstack([a, b] + ([extra] if extra is not None else []))
    mid = 0.5 * (span.max(0) + span.min(0))
    r = 0.5 * float(np.max(span.max(0) - span.min(0)))
    ax.set_xlim(mid[0] - r, mid[0] + r)
    ax.set_ylim(mid[1] - r, mid[1] + r)
    ax.set_zlim(mid[2] - r, mid[2] + r)
    ax.set_box_aspect((1, 1, 1))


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
    return out


def _geometry_figure(plt: Any, f: DesignFigures, title: str, prefix: str) -> _Figure:
    """Draw the design at its home pose.

    Returns
    -------
    _Figure
        ``<prefix>geometry.png``: base, platform and legs in 3-D.
    """
    fig = plt.figure(figsize=(6.2, 5.6), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    _draw_platform(ax, f)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(f"{title}: base, platform and legs at home")
    r_base = float(np.max(np.linalg.norm(f.base_points[:, :2] - f.base_points[:, :2].mean(0), axis=1)))
    height = float(f.platform_points[:, 2].mean() - f.base_points[:, 2].mean())
    return _save(
        plt,
        fig,
        prefix + "geometry.png",
        f"3-D drawing of {title}: base joints on a radius of {r_base:.3g} m, platform {height:.3g} m above, six legs",
        "The design at its home pose: base (grey), platform (blue) and the six legs (red).",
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
    names = [a if a in ("x", "y", "z") else f"{a}" for a in f.heatmap_axes]
    units = ["m" if a in ("x", "y", "z") else "deg" for a in f.heatmap_axes]
    fig, (h1, h2) = plt.subplots(1, 2, figsize=(10, 4.0), layout="constrained")
    extent = (f.heatmap_ticks[0, 0], f.heatmap_ticks[0, -1], f.heatmap_ticks[1, 0], f.heatmap_ticks[1, -1])
    for ax, grid, label in (
        (h1, f.heatmap_frequency_hz, "lowest frequency (Hz)"),
        (h2, f.heatmap_zeta_min, CRITERION_WORDS[f.criterion].damping_index),
    ):
        im = ax.imshow(grid, origin="lower", extent=extent, aspect="auto", cmap="viridis")
        fig.colorbar(im, ax=ax, label=label)
        ax.set_xlabel(f"{names[0]} offset ({units[0]})")
        ax.set_ylabel(f"{names[1]} offset ({units[1]})")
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
    ax = fig.add_subplot(projection="3d")
    size = float(np.max(np.linalg.norm(f.platform_points - f.platform_points.mean(0), axis=1)))
    ends = np.concatenate(
        [f.screw_points - 0.9 * size * f.screw_directions, f.screw_points + 0.9 * size * f.screw_directions]
    )
    _draw_platform(ax, f, ends)
    colours = plt.get_cmap("tab10")
    for j in range(6):
        p, u = f.screw_points[j], f.screw_directions[j]
        seg = np.column_stack([p - 0.9 * size * u, p + 0.9 * size * u])
        pitch = "translation" if not np.isfinite(f.screw_pitches[j]) else f"pitch {f.screw_pitches[j]:+.3g} m/rad"
        ax.plot(*seg, c=colours(j), lw=2.4, ls="--", label=f"mode {j + 1}: {f.screw_frequencies_hz[j]:.3g} Hz, {pitch}")
        ax.scatter(*p, color=colours(j), s=18)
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
    for k, label in enumerate(labels):
        style = "-" if k == 0 else "--"
        if r.transmissibility_gain is not None:
            top.loglog(r.frequencies_hz, r.transmissibility_gain[k], style, label=label)
        bottom.loglog(r.frequencies_hz, r.compliance_gain[k], style, label=label)
    top.axhline(1.0, color="0.5", linewidth=0.8)
    iso = m.isolation_frequency_hz[0]
    if np.isfinite(iso):
        top.axvline(iso, color="0.5", linestyle=":", linewidth=0.8)
        top.annotate(f"isolation above {iso:.3g} Hz", (iso, 1.0), textcoords="offset points", xytext=(4, 6), fontsize=8)
    for ax in (top, bottom):
        for mu in r.natural_frequencies_hz[0]:
            ax.axvline(mu, color="0.85", linewidth=0.6, zorder=0)
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    top.set_ylabel("transmissibility gain (1)")
    bottom.set_ylabel("compliance at the point (m/N)")
    bottom.set_xlabel("frequency (Hz)")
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
    bottom.set_ylabel("over-damping margin (1)")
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
