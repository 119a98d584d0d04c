"""The over-damping criterion of a platform, decided once: the paper's or Duffin's.

With ``D = xi K`` (one ratio ``delta_i / k_i`` and the paper's model) the paper's test
``xi^2 K - 4N > 0`` decides, through the lowest frequency and its compiled fast path. With
any other damping (unequal ratios, actuators, joint friction, a static load, flexure joints) Duffin's test
decides, through the least factor ``s*`` on the legs' damping. Every caller that needs to
know which one applies asks :class:`Criterion`; nothing else decides.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from .._results import Result, deprecated_alias
from ..model._matrices import Legs
from ..model._platform import Platform
from ..model._poses import Poses
from ._criteria import (
    OverdampedCheck,
    _all_overdamped,
    _frequencies_over,
    _use_numba,
    _workspace_damping_scale,
    _workspace_mu_min,
    equivalent_margin,
)
from ._duffin import compiled_applies, first_scale_at_or_above, workspace_max_scale

__all__ = ["Criterion", "CriterionResult", "PAPER", "DUFFIN"]

#: What each criterion tests, for reports.
PAPER = "paper: xi^2 K - 4N positive definite (D = xi K)"
DUFFIN = "Duffin: nu^2 N + nu D + K negative definite for some nu < 0 (D not proportional to K)"


@dataclass(frozen=True, eq=False)
class CriterionResult(Result):
    """A platform's over-damping over a set of poses, by its criterion.

    Attributes
    ----------
    criterion : {"paper", "Duffin"}
        Which test decided.
    margin : float
        The worst margin over the poses, dimensionless: ``xi^2 mu_min^2 - 4`` by the paper's
        test, ``4 (1/s*^2 - 1)`` by Duffin's (the same number when ``D = xi K``). Positive
        means over-damped at every pose.
    damping_scale : float
        ``s*``, the least factor on the legs' damping that over-damps every pose
        (``xi* / xi`` by the paper's test); below 1 means over-damped.
    xi_star : float or None
        The least ratio ``xi`` (s, ``delta_i = xi k_i``) that over-damps every pose; by
        Duffin's test ``s* xi``, None when the legs have no common ratio.
    worst_index : int
        The decisive pose's index: the lowest frequency (paper), the most damping needed
        (Duffin).
    worst_pose : Poses
        That pose.
    exact_evaluations : int
        Poses whose eigenvalues were computed exactly (the compiled path rules out the rest);
        ``evaluations`` is its deprecated old name.
    poses : int
        Poses considered.
    """

    criterion: Literal["paper", "Duffin"]
    margin: float
    damping_scale: float
    xi_star: float | None
    worst_index: int
    worst_pose: Poses
    exact_evaluations: int
    poses: int

    evaluations = deprecated_alias("exact_evaluations")

    @property
    def overdamped(self) -> bool:
        """Whether every pose is over-damped."""
        return bool(self.margin > 0)


@dataclass(frozen=True, eq=False)
class Criterion:
    """The over-damping test that applies to ``platform``, with its batched answers.

    Parameters
    ----------
    platform : Platform

    Attributes
    ----------
    name : {"paper", "Duffin"}
        ``"paper"`` when the legs have one ratio ``xi = delta/k`` and the model is the
        paper's (strut inertia changes N only, so it keeps the paper's test); ``"Duffin"``
        otherwise.
    """

    platform: Platform
    name: Literal["paper", "Duffin"] = field(init=False)

    def __post_init__(self) -> None:
        paper = self.platform.legs.xi is not None and self.platform.extensions is None
        object.__setattr__(self, "name", "paper" if paper else "Duffin")

    @property
    def paper(self) -> bool:
        """Whether the paper's test decides (``D = xi K``)."""
        return self.name == "paper"

    @property
    def description(self) -> str:
        """What the test checks, one line."""
        return PAPER if self.paper else DUFFIN

    @property
    def constant_stiffness(self) -> bool:
        """Whether K is the springs' own (no actuator, load or flexure joints): the compiled
        frequency kernels apply; joint friction changes D only."""
        ext = self.platform.extensions
        return ext is None or (ext.actuator is None and ext.load is None and ext.joints is None)

    @property
    def xi(self) -> float | None:
        """The legs' common ratio ``delta/k`` (s), None when they differ."""
        return self.platform.legs.xi

    def damping_scales(self, poses: Poses, index: NDArray[np.intp] | None = None) -> NDArray[np.float64]:
        """``s*`` at every pose, ``(P,)``: over-damped at pose ``p`` iff ``s*[p] < 1``.

        ``index`` says where the poses sit in the caller's batch (errors name that index).
        """
        p = self.platform
        if self.paper:
            xi = float(self.xi)  # type: ignore[arg-type]
            mu = _frequencies_over(p.geometry, p.body, p.legs, poses, p.struts, index)[:, 0]
            with np.errstate(divide="ignore"):
                return np.where(xi > 0, 2.0 / (xi * mu), np.inf)
        return _workspace_damping_scale(
            p.geometry, p.body, p.legs, poses, struts=p.struts, extensions=p.extensions, index=index
        )

    def margins(self, poses: Poses) -> NDArray[np.float64]:
        """The margin at every pose, ``(P,)``: ``xi^2 mu_min^2 - 4`` or ``4 (1/s*^2 - 1)``."""
        if self.paper:
            p = self.platform
            mu = _frequencies_over(p.geometry, p.body, p.legs, poses, p.struts)[:, 0]
            return float(self.xi) ** 2 * mu**2 - 4.0  # type: ignore[arg-type]
        return equivalent_margin(self.damping_scales(poses))

    def evaluate(self, poses: Poses, *, method: Literal["auto", "numba", "numpy"] = "auto") -> CriterionResult:
        """The worst pose over ``poses`` and the margin, ``s*`` and ``xi*`` there.

        By the paper's test this is the compiled, pruned minimum of ``mu_min``; by Duffin's,
        the compiled, pruned maximum of ``s*`` (``method`` chooses the path; both give the
        same numbers).
        """
        p = self.platform
        if self.paper:
            xi = float(self.xi)  # type: ignore[arg-type]
            mu2, i, exact = _workspace_mu_min(p.geometry, p.body, p.legs, poses, struts=p.struts, method=method)
            mu_min = float(np.sqrt(mu2))
            scale = 2.0 / (xi * mu_min) if xi > 0 else np.inf
            return CriterionResult("paper", xi**2 * mu2 - 4.0, scale, 2.0 / mu_min, i, poses[i], exact, len(poses))
        if _use_numba(method) and compiled_applies(p):
            i, s, exact = _compiled_worst(p, poses)
        else:
            scales = self.damping_scales(poses)
            i, s, exact = int(np.argmax(scales)), float(np.max(scales)), len(poses)
        xi_star = s * self.xi if self.xi is not None else None
        return CriterionResult("Duffin", float(equivalent_margin(s)), s, xi_star, i, poses[i], exact, len(poses))

    def worst_damping_scale(self, poses: Poses, index: NDArray[np.intp] | None = None) -> tuple[int, float]:
        """The pose needing the most damping and its ``s*``: the compiled, pruned path where it
        applies (the same numbers as ``damping_scales(poses).max()``), the numpy path otherwise."""
        p = self.platform
        if self.paper or not compiled_applies(p):
            scales = self.damping_scales(poses, index)
            return int(np.argmax(scales)), float(np.max(scales))
        i, s, _ = _compiled_worst(p, poses, index)
        return i, s

    def first_at_or_above(self, poses: Poses, level: float) -> int | None:
        """The first pose whose ``s*`` is at least ``level`` (not over-damped with the legs'
        damping times ``level``), or None: the compiled yes/no test at that level.

        By the paper's test the legs' ratio becomes ``level xi``; by Duffin's the kernel
        certifies the poses below ``level`` and evaluates the rest in order.
        """
        p = self.platform
        if self.paper:
            legs = Legs.proportional(p.legs.stiffness, level * float(self.xi))  # type: ignore[arg-type]
            return _all_overdamped(p.geometry, p.body, legs, poses, struts=p.struts).first_failure
        if _use_numba("auto") and compiled_applies(p):
            return first_scale_at_or_above(p, poses, level)[0]
        bad = np.flatnonzero(self.damping_scales(poses) >= level)
        return int(bad[0]) if bad.size else None

    def overdamped(self, poses: Poses, *, method: Literal["auto", "numba", "numpy"] = "auto") -> OverdampedCheck:
        """Is the platform over-damped at every pose? ``ok`` and the first pose that is not.

        By the paper's test a Cholesky factorisation per pose that stops at the first
        failure (compiled); by Duffin's, ``s* < 1`` at every pose, certified by compiled
        Cholesky factorisations where they can, computed where they cannot.
        """
        p = self.platform
        if self.paper:
            return _all_overdamped(p.geometry, p.body, p.legs, poses, struts=p.struts, method=method)
        if _use_numba(method) and compiled_applies(p):
            first, _ = first_scale_at_or_above(p, poses, 1.0)
            return OverdampedCheck(first is None, first)
        bad = np.flatnonzero(self.damping_scales(poses) >= 1.0)
        return OverdampedCheck(bad.size == 0, int(bad[0]) if bad.size else None)


def _compiled_worst(platform: Platform, poses: Poses, index: NDArray[np.intp] | None = None) -> tuple[int, float, int]:
    found = workspace_max_scale(platform, poses, index)
    return found.pose_index, found.scale, found.exact_evaluations
