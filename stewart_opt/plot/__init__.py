"""Plots of the package's results with matplotlib, in the manner of ``optuna.visualization.matplotlib``
and python-control's ``bode_plot``: each function takes a result and an optional ``ax`` and
returns the Axes it drew into (a new figure's when none is given), drawing nothing else.

The run reports draw their figures with these same functions. Each one also takes the small
record of what it draws (:class:`Joints`, :class:`ModeAxes`, :class:`WorkspaceSlice`,
:class:`Trials`), which the matching function (:func:`joints_at`, :func:`mode_axes`,
:func:`workspace_slice`, :func:`trials_of`) computes from a result: data first, then the
drawing. matplotlib is imported when a function draws, not with the room.
"""

from __future__ import annotations

from ._frequency import RESPONSE_KINDS, frequency_response
from ._motion import knock_response
from ._platform import Joints, ModeAxes, geometry, joints_at, mode_axes, modes, plan
from ._trials import Trials, axis_label, convergence, front, front_gaps, trials_of
from ._workspace import (
    SLICE_QUANTITIES,
    SLICE_TICKS,
    WorkspaceSlice,
    default_axes,
    workspace_margin,
    workspace_slice,
)

__all__ = [
    "frequency_response",
    "knock_response",
    "modes",
    "workspace_margin",
    "front",
    "front_gaps",
    "convergence",
    "geometry",
    "plan",
    "Joints",
    "ModeAxes",
    "WorkspaceSlice",
    "Trials",
    "joints_at",
    "mode_axes",
    "workspace_slice",
    "trials_of",
    "default_axes",
    "axis_label",
    "RESPONSE_KINDS",
    "SLICE_QUANTITIES",
    "SLICE_TICKS",
]
