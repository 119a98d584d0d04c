"""A knock while moving: the integrated deviation and its decay envelope beside the frozen-time prediction."""

from __future__ import annotations

from typing import Any

from .._validate import require
from ..analysis import SETTLE_FRACTION, KnockResponse
from ._axes import axes_for

__all__ = ["knock_response"]


def knock_response(result: KnockResponse, *, ax: Any | None = None, log: bool = True) -> Any:
    """Draw the deviation after a knock while moving, integrated and frozen-time, with their envelopes.

    Parameters
    ----------
    result : KnockResponse
        From :func:`~stewart_opt.analysis.simulate`.
    ax : matplotlib Axes, optional
        Drawn into; a new figure's by default.
    log : bool
        A logarithmic amplitude axis, where an over-damped decay is a straight line's slope.

    Returns
    -------
    matplotlib Axes
        The mass-weighted amplitude ``sqrt(y^T N y / m)`` (mm) against the time after the
        knock (s): the time-varying model's (solid) and the frozen-time one's (dashed), each
        with its decay envelope (thin), the settling level (:data:`~stewart_opt.analysis.SETTLE_FRACTION`
        of the peak) and each settling time (dotted).
    """
    require("result", result, KnockResponse, "a KnockResponse (stewart_opt.analysis.simulate)")
    ax = axes_for(ax)
    t, mm = result.times, 1e3
    ax.plot(t, mm * result.amplitude, color="C0", lw=1.6, label="time-varying (integrated)")
    ax.plot(t, mm * result.envelope, color="C0", lw=0.8, alpha=0.6, label="its decay envelope")
    ax.plot(t, mm * result.frozen_amplitude, color="C1", lw=1.4, ls="--", label="frozen at the knock")
    ax.plot(t, mm * result.frozen_envelope, color="C1", lw=0.8, ls="--", alpha=0.6, label="its decay envelope")
    peak = float(result.amplitude.max())
    ax.axhline(
        mm * SETTLE_FRACTION * peak, color="0.5", lw=0.8, ls=":", label=f"{100 * SETTLE_FRACTION:g} % of the peak"
    )
    for settle, color in ((result.settling_time_s, "C0"), (result.frozen_settling_time_s, "C1")):
        if settle is not None:
            ax.axvline(settle, color=color, lw=0.8, ls=":")
    if log:
        ax.set_yscale("log")
        ax.set_ylim(mm * peak * 1e-4, mm * peak * 2.0)
    ax.set_xlabel("time after the knock (s)")
    ax.set_ylabel("deviation from the nominal, mass-weighted (mm)")
    ax.set_title(
        f"Knock at t = {result.knock_time_s:.3g} s: freezing time misses {100 * result.difference:.3g} % of the peak"
    )
    ax.legend(fontsize="small", loc="upper right")
    return ax
