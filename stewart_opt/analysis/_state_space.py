"""The linearised platform at a pose as a state-space model, for control design.

The platform obeys ``N z'' + D z' + K z = w`` (twists ``z = (theta; delta)`` about the world
origin, wrenches ``w = (moment; force)``, {F}; docs/frequency-response.md). With the state
``x = (z; z')`` (12) this is ``x' = A x + B u``, ``y = C x + D u``, whose transfer function
``C (sI - A)^{-1} B + D`` at ``s = i omega`` is the frequency response the rest of the
package computes (receptance, leg plant, transmissibility, point compliance): the tests
check it to 1e-10.

Inputs: ``"force"`` a wrench on the platform (N m; N), ``"legs"`` the six leg forces (N,
pushing the platform away), ``"base"`` a small rigid motion of the floor (a twist, rad; m).
Outputs: ``"platform"`` the platform's twist (rad; m), ``"point"`` the displacement of a
platform point (m), ``"legs"`` the six leg extensions (m).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._imports import optional
from .._results import Result, Summary
from .._validate import as_float_array, require
from ..errors import OptionError
from ..model import Platform, Poses
from ._frequency import base_coupling, point_transform

__all__ = ["StateSpace", "state_space", "INPUTS", "OUTPUTS"]

#: The input groups a state-space model can take, each six signals.
INPUTS = ("force", "legs", "base")
#: The output groups: the platform's twist (6), a point's displacement (3), the leg extensions (6).
OUTPUTS = ("platform", "point", "legs")

_AXES = ("rx", "ry", "rz", "x", "y", "z")


@dataclass(frozen=True, eq=False, repr=False)
class StateSpace(Result):
    """``x' = A x + B u``, ``y = C x + D u``: the platform linearised at one pose.

    Attributes
    ----------
    A : (12, 12) ndarray
        The state ``x = (z; z')``: the twist about the world origin (rad; m) and its rate, {F}.
    B : (12, m) ndarray
    C : (p, 12) ndarray
    D : (p, m) ndarray
    inputs : tuple of str
        The name of each input signal, e.g. ``"force_fz"`` (N), ``"legs_3"`` (N),
        ``"base_x"`` (m).
    outputs : tuple of str
        The name of each output signal, e.g. ``"platform_rx"`` (rad), ``"point_z"`` (m),
        ``"legs_1"`` (m).
    states : tuple of str
        The name of each state, ``"z_rx"`` ... ``"dz_z"``.
    pose : Poses
        The pose it is linearised at.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    pose: Poses

    def _summary(self) -> Summary:
        # the slowest and fastest poles say at a glance what the designer is closing a loop around
        poles = np.linalg.eigvals(self.A)
        rows: list[tuple[str, Any, str]] = [
            ("states", len(self.states), ""),
            ("inputs", list(self.inputs), ""),
            ("outputs", list(self.outputs), ""),
            ("pose position", self.pose.position[0], "m"),
            ("pose roll, pitch, yaw", np.rad2deg(self.pose.rpy[0]), "deg"),
            ("slowest pole decay", float(np.min(-poles.real)), "1/s"),
            ("largest pole frequency", float(np.max(np.abs(poles)) / (2 * np.pi)), "Hz"),
        ]
        shape = f"{len(self.outputs)} outputs x {len(self.inputs)} inputs, {len(self.states)} states"
        return Summary("StateSpace", shape, rows)

    def frequency_response(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """``C (i omega I - A)^{-1} B + D`` at each angular frequency (rad/s): ``(F, p, m)``."""
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        resolvent = 1j * w[:, None, None] * np.eye(12) - self.A
        rhs = np.broadcast_to(self.B, (len(w), *self.B.shape)).astype(complex)
        return np.asarray(self.C @ np.linalg.solve(resolvent, rhs) + self.D, dtype=complex)

    def to_control(self) -> Any:
        """The model as python-control's ``control.StateSpace``, its signals named
        (``pip install 'stewart-opt[control]'``)."""
        control = optional("control")
        return control.ss(
            self.A,
            self.B,
            self.C,
            self.D,
            inputs=list(self.inputs),
            outputs=list(self.outputs),
            states=list(self.states),
        )


def _group(name: str, value: str | tuple[str, ...] | list[str], allowed: tuple[str, ...]) -> tuple[str, ...]:
    if not isinstance(value, str | tuple | list):
        raise OptionError(f"{name} = {value!r}: give a group name or a list of them, of {', '.join(allowed)}")
    groups = (value,) if isinstance(value, str) else tuple(value)
    if not groups:
        raise OptionError(f"{name} = {list(groups)}: give at least one of {', '.join(allowed)}")
    for g in groups:
        if g not in allowed:
            raise OptionError(f"{name} = {g!r}: choose from {', '.join(map(repr, allowed))}")
    if len(set(groups)) < len(groups):
        raise OptionError(f"{name} = {list(groups)}: each group once")
    return groups


def state_space(
    platform: Platform,
    pose: Poses,
    *,
    inputs: str | tuple[str, ...] | list[str] = "force",
    outputs: str | tuple[str, ...] | list[str] = "platform",
    point: ArrayLike | None = None,
) -> StateSpace:
    """The platform linearised at ``pose`` as a state-space model ``(A, B, C, D)``.

    Parameters
    ----------
    platform : Platform
        The design and its model (any extension: K, D and N are the assembled ones).
    pose : Poses
        The pose (the first of the batch).
    inputs : str or sequence of str
        Input groups of :data:`INPUTS`, in order: ``"force"`` (a wrench on the platform about
        the world origin, N m and N, {F}), ``"legs"`` (the six leg forces, N, pushing the
        platform away), ``"base"`` (a rigid twist of the floor about the world origin, rad
        and m; with strut inertia the model is then given the floor's motion, not its
        acceleration, and is still proper).
    outputs : str or sequence of str
        Output groups of :data:`OUTPUTS`: ``"platform"`` (the platform's twist about the
        world origin, rad and m), ``"point"`` (the displacement of ``point``, m, {F}),
        ``"legs"`` (the six leg extensions, m).
    point : (3,) array_like, optional
        The platform point of the ``"point"`` output at the pose, m, {F}; the platform's
        centre of mass there by default.

    Returns
    -------
    StateSpace
        Its transfer function is the package's frequency responses: the receptance from
        ``"force"`` to ``"platform"``, the leg plant from ``"legs"`` to ``"legs"``, the
        transmissibility from ``"base"`` to ``"platform"``.

    Examples
    --------
    >>> sys = so.analysis.state_space(problem.platform, problem.pose, inputs="legs", outputs="legs")
    >>> sys.to_control()  # doctest: +SKIP
    """
    require("platform", platform, Platform, "a stewart_opt.Platform (problem.platform)")
    require("pose", pose, Poses, "a Poses, e.g. problem.pose")
    ins, outs = _group("inputs", inputs, INPUTS), _group("outputs", outputs, OUTPUTS)
    pose = pose[:1]
    m = platform.assemble(pose)
    K, D, N, lines = m.K[0], m.D[0], m.N[0], m.lines[0]
    Ninv = np.linalg.inv(N)
    eye, zero = np.eye(6), np.zeros((6, 6))
    A = np.block([[zero, eye], [-Ninv @ K, -Ninv @ D]])
    # The base input enters through q = z + N^-1 N_c y and v = q' - N^-1 D (I + N^-1 N_c) y,
    # which keeps the model proper (no y' or y''): the state is (q; v), equal to (z; z') when the
    # floor is still, and the outputs read z = q - N^-1 N_c y. A wrench or leg forces enter v'
    # alone either way; A is the same.
    Kc, Nc = base_coupling(platform, pose, m)
    Kc, Nc = Kc[0], Nc[0]
    shift = Ninv @ Nc  # z = q - shift y
    lead = Ninv @ D @ (eye + shift)  # q' = v + lead y
    columns, names = [], []
    for g in ins:
        if g == "force":
            columns.append(np.vstack([zero, Ninv]))
            names += [f"force_{a}" for a in ("mx", "my", "mz", "fx", "fy", "fz")]
        elif g == "legs":
            columns.append(np.vstack([zero, Ninv @ lines.T]))
            names += [f"legs_{i + 1}" for i in range(6)]
        else:
            # v' = N^-1 (-K q - D v + (K N^-1 N_c + K_c - D N^-1 D (I + N^-1 N_c)) y), q' = v + lead y
            drive = Ninv @ (K @ shift + Kc - D @ lead)
            columns.append(np.vstack([lead, drive]))
            names += [f"base_{a}" for a in _AXES]
    B = np.hstack(columns)
    # z = q - shift y for the base input's columns, q for the others
    z_of_u = np.hstack([(-shift if g == "base" else zero) for g in ins])
    rows, through, out_names = [], [], []
    for g in outs:
        if g == "platform":
            map_ = eye
            out_names += [f"platform_{a}" for a in _AXES]
        elif g == "point":
            p = _point(platform, pose, point)
            map_ = point_transform(p)[3:, :]
            out_names += [f"point_{a}" for a in ("x", "y", "z")]
        else:
            map_ = lines
            out_names += [f"legs_{i + 1}" for i in range(6)]
        rows.append(np.hstack([map_, np.zeros((len(map_), 6))]))
        through.append(map_ @ z_of_u)
    C, Dm = np.vstack(rows), np.vstack(through)
    states = tuple(f"z_{a}" for a in _AXES) + tuple(f"dz_{a}" for a in _AXES)
    return StateSpace(A, B, C, Dm, tuple(names), tuple(out_names), states, pose)


def _point(platform: Platform, pose: Poses, point: ArrayLike | None) -> NDArray[np.float64]:
    """The ``"point"`` output's point at ``pose``: the one given (m, {F}), or the platform's
    centre of mass there."""
    if point is None:
        return pose.position[0] + pose.rotation[0] @ platform.body.com
    return as_float_array("point", point, (3,))
