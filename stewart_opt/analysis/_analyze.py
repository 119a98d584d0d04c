"""Analysis reports as data: one pose, or a workspace of poses (rendered by the CLI)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .._results import Result, Summary, attribute_dict, deprecated_alias
from .._validate import require
from ..errors import EmptyWorkspaceError, SingularConfigurationError
from ..model import Geometry, Limits, Platform, Poses, Workspace, check_limits, leg_stiffness, takes_platform
from ._criteria import _frequencies_over
from ._criterion import Criterion
from ._display import pose_summary, workspace_frame, workspace_summary
from ._margins import equivalent_margin, least_xi, paper_margin
from ._modal import (
    ModalParticipation,
    ScrewAxis,
    harmonic_screws,
    modal_participation,
    screw_axis,
    slowest_decay_rate,
)
from ._motion import MotionAnalysis, analyze_motion

__all__ = [
    "PoseAnalysis",
    "WorkspaceAnalysis",
    "FeasibleSet",
    "analyze_pose",
    "analyze_workspace",
    "feasible_poses",
    "pose_dict",
    "slowest_decay_rate",
]

#: How ``Platform.model`` names a static load and flexure joints (``ModelExtensions.describe``):
#: the parts of K beyond the legs' springs.
_LOAD = "static load"
_JOINTS = "flexure joints"


@dataclass(frozen=True, eq=False, repr=False)
class PoseAnalysis(Result):
    """Everything the paper says about one pose.

    Attributes
    ----------
    pose : Poses
        The pose (one).
    leg_lengths : (6,) ndarray, m
    mu : (6,) ndarray
        Undamped frequencies, rad/s, ascending.
    screws : ScrewAxis
        Axes (point, direction, pitch) of the six harmonic screws, {F}.
    eigenvalues : (12,) complex ndarray
        Damped eigenvalues, 1/s, sorted by real then imaginary part.
    damping_ratios : (6,) ndarray
        ``xi mu_j / 2``, or the modal approximation ``s_j^T D s_j / 2 mu_j`` when D is
        not proportional (see ``damping_ratio_method``).
    xi : float or None
        ``delta/k`` (s) when common to every leg.
    margin : float or None
        ``xi^2 mu_min^2 - 4`` (None when D is not proportional).
    min_xi_overdamped : float
        ``xi* = 2 / mu_min``, s.
    overdamped : bool
        By the paper's test, or Duffin's when D is not proportional (``criterion``).
    eigenstiffness_signature : (int, int)
        Patterson-Lipkin signature ``[n_positive, n_negative]`` of the test matrix:
        ``xi^2 K - 4N``; for non-proportional damping ``-(nu^2 N + nu D + K)`` at the
        Duffin certificate (or at ``nu = -2 sum(k)/sum(delta)`` when there is none). A
        negative definite matrix has ``(3, 3)`` too: read it with the next field.
    eigenstiffness_positive_definite : bool
        The Patterson-Lipkin certificate of that matrix (an independent check of the
        verdict; see :func:`eigenstiffnesses`).
    damping_ratio_method : str
        How ``damping_ratios`` were computed.
    criterion : {"paper", "Duffin"}
        Which over-damping test gave ``overdamped`` (see :class:`Criterion`).
    duffin_nu : float or None
        The certificate ``nu`` (1/s) for non-proportional damping, when it exists.
    duffin_reason : str or None
    damping_scale : float
        The least factor on the legs' damping that over-damps this pose (joint friction
        held fixed; see :func:`damping_scale`): over-damped iff below 1; ``xi*/xi`` when
        ``D = xi K``.
    model : tuple of str
        What the model adds to the paper's (actuators, joint friction, static load).
    criterion_description : str
        What that test checks, one line.
    xi_star : float or None
        The least ratio ``xi`` (s, ``delta_i = xi k_i``) that over-damps this pose by its
        criterion: ``2 / mu_min`` by the paper's, ``s* xi`` by Duffin's (None without one ratio).
    participation : ModalParticipation or None
        Effective modal masses about the platform's centre of mass at the pose (``p + R
        com``, {F}) and the legs' shares of each mode's strain energy (see
        :func:`modal_participation`; arrays without a pose axis), modes in the order of
        ``mu``; None only for a report built without it.
    leg_forces : (6,) ndarray or None
        The leg forces that hold the static load at the pose, N, positive pushing
        (:meth:`Platform.leg_forces`); None without a load.
    leg_force_limits : (float, float) or None
        ``(push, pull)`` the legs are rated for, N (:attr:`Platform.leg_force_limits`), or None.
    """

    pose: Poses
    leg_lengths: NDArray[np.float64]
    mu: NDArray[np.float64]
    screws: ScrewAxis
    eigenvalues: NDArray[np.complex128]
    damping_ratios: NDArray[np.float64]
    damping_ratio_method: str
    xi: float | None
    margin: float | None
    min_xi_overdamped: float
    overdamped: bool
    criterion: str
    eigenstiffness_signature: tuple[int, int]
    eigenstiffness_positive_definite: bool
    duffin_nu: float | None
    duffin_reason: str | None
    damping_scale: float = float("nan")
    model: tuple[str, ...] = ()
    criterion_description: str = ""
    participation: ModalParticipation | None = None
    xi_star: float | None = None
    leg_forces: NDArray[np.float64] | None = None
    leg_force_limits: tuple[float, float] | None = None

    def _summary(self) -> Summary:
        return pose_summary(self)

    @property
    def frequencies_hz(self) -> NDArray[np.float64]:
        return self.mu / (2 * np.pi)

    def cli_dict(self) -> dict[str, Any]:
        """The CLI's ``--json`` document (its documented keys, see docs/cli.md); :meth:`to_dict` has the attributes."""
        return {
            "pose": pose_dict(self.pose),
            "leg_lengths": self.leg_lengths.tolist(),
            "natural_frequencies_rad_s": self.mu.tolist(),
            "natural_frequencies_hz": self.frequencies_hz.tolist(),
            "harmonic_screws": [
                {
                    "point": self.screws.point[j].tolist(),
                    "direction": self.screws.direction[j].tolist(),
                    "pitch": _finite_or_none(self.screws.pitch[j]),
                }
                for j in range(6)
            ],
            "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
            "damping_ratios": self.damping_ratios.tolist(),
            "damping_ratio_method": self.damping_ratio_method,
            "xi": self.xi,
            "margin": self.margin,
            "min_xi_overdamped": self.min_xi_overdamped,
            "overdamped": self.overdamped,
            "criterion": self.criterion,
            "criterion_description": self.criterion_description,
            "xi_star": self.xi_star,
            "eigenstiffness_signature": list(self.eigenstiffness_signature),
            "eigenstiffness_positive_definite": self.eigenstiffness_positive_definite,
            "duffin_nu": self.duffin_nu,
            "duffin_reason": self.duffin_reason,
            "damping_scale": _finite_or_none(self.damping_scale),
            "model": list(self.model),
            "modal_participation": self._participation_dict(),
            "leg_forces": None if self.leg_forces is None else self.leg_forces.tolist(),
            "leg_force_limits": None if self.leg_force_limits is None else list(self.leg_force_limits),
        }

    def _participation_dict(self) -> dict[str, Any] | None:
        """The ``modal_participation`` key of :meth:`cli_dict` (see docs/cli.md)."""
        p = self.participation
        if p is None:
            return None
        return {
            "reference_point": p.reference_point.tolist(),
            "directions": list(p.directions),
            "effective_mass": p.effective_mass.tolist(),
            "effective_mass_fraction": p.effective_mass_fraction.tolist(),
            "direction_totals": p.direction_totals.tolist(),
            "leg_energy_share": p.leg_energy_share.tolist(),
            # Only a static load and flexure joints put a part of K outside the legs' springs;
            # without them the remainder is rounding. The key keeps its first name.
            "load_energy_share": (
                p.load_energy_share.tolist() if _LOAD in self.model or _JOINTS in self.model else None
            ),
        }


def _sampling(workspace: Workspace | None) -> dict[str, Any] | None:
    """How the poses were drawn, for provenance (None for an explicit list)."""
    if workspace is None or workspace.poses is not None:
        return None
    return {"sampler": workspace.sampler, "samples": workspace.samples, "seed": workspace.seed}


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def pose_dict(pose: Poses) -> dict[str, Any]:
    """One pose as JSON-ready position (m), rotation matrix and roll, pitch, yaw (deg)."""
    return {
        "position": pose.position[0].tolist(),
        "rotation_matrix": pose.rotation[0].tolist(),
        "rpy_deg": np.rad2deg(pose.rpy[0]).tolist(),
    }


@takes_platform("geometry", "body", "legs", "pose", "struts", "extensions")
def analyze_pose(platform: Platform, pose: Poses) -> PoseAnalysis:
    """Frequencies, harmonic screws, damped spectrum and the over-damping verdict at one pose.

    Parameters
    ----------
    platform : Platform
        The design and its model (struts, extensions).
    pose : Poses
        The pose (the first of the batch is used).

    Notes
    -----
    With ``D = xi K`` (one ratio ``delta/k`` and no extension) the verdict is the paper's
    test ``xi^2 K - 4N > 0`` and the eigenvalues are the closed form of §6; otherwise the
    verdict is Duffin's test and the eigenvalues come from the first-order form of §5.
    """
    require("pose", pose, Poses, "a Poses, e.g. problem.pose or so.Poses(position, rotation)")
    geometry, legs = platform.geometry, platform.legs
    pose = pose[:1]
    m = platform.assemble(pose)
    K, N = m.K[0], m.N[0]
    try:
        modes = harmonic_screws(K, N)
    except SingularConfigurationError:
        raise SingularConfigurationError(
            f"the stiffness matrix K is singular at the pose {pose.position[0].tolist()} m, rpy "
            f"{np.rad2deg(pose.rpy[0]).round(4).tolist()} deg: the legs cannot resist some small motion there; "
            "move the pose or change the joint layout",
            pose_index=0,
            position=tuple(pose.position[0].tolist()),
        ) from None
    criterion = Criterion(platform)
    verdict = criterion.at_pose(m, modes)
    certificate = verdict.certificate
    signature = certificate.signature
    centre = pose.position[0] + pose.rotation[0] @ platform.body.com
    k = leg_stiffness(legs, m.lengths, platform.extensions)[0]
    participation = modal_participation(K, N, m.lines[0], k, centre, modes=modes)
    return PoseAnalysis(
        pose=pose,
        leg_lengths=m.lengths[0],
        mu=modes.mu,
        screws=screw_axis(modes.screws, length_scale=geometry.scale),
        eigenvalues=verdict.eigenvalues,
        damping_ratios=verdict.damping_ratios,
        damping_ratio_method=verdict.damping_ratio_method,
        xi=legs.xi,
        margin=verdict.margin,
        min_xi_overdamped=float(least_xi(modes.mu[0])),
        overdamped=verdict.overdamped,
        criterion=criterion.name,
        criterion_description=criterion.description,
        eigenstiffness_signature=(int(signature[0]), int(signature[1])),
        eigenstiffness_positive_definite=bool(certificate.positive_definite),
        duffin_nu=verdict.duffin_nu,
        duffin_reason=verdict.duffin_reason,
        damping_scale=verdict.damping_scale,
        model=platform.model,
        participation=participation,
        xi_star=verdict.xi_star,
        leg_forces=_first(platform.leg_forces(pose)),
        leg_force_limits=platform.leg_force_limits,
    )


def _first(forces: NDArray[np.float64] | None) -> NDArray[np.float64] | None:
    return None if forces is None else forces[0]


@dataclass(frozen=True, eq=False, repr=False)
class WorkspaceAnalysis(Result):
    """The design over a workspace of poses (feasible ones only).

    Attributes
    ----------
    poses_evaluated, poses_excluded : int
    exclusions : dict
        Poses breaking each limit (see :class:`Feasibility`).
    mu : (P, 6) ndarray
        Frequencies at every evaluated pose, rad/s.
    poses : Poses
        The evaluated poses.
    worst_index : int
        The pose with the lowest ``mu_min`` (decisive for ``xi*``).
    min_margin : float or None
        ``xi^2 min mu_min^2 - 4`` (None when D is not proportional).
    min_xi_overdamped : float
        ``2 / min mu_min``, s.
    overdamped_per_pose : (P,) bool ndarray
        Per pose, by the criterion of :class:`PoseAnalysis` (``overdamped``, its deprecated old
        name: that name is a bool in every other result).
    criterion : {"paper", "Duffin"}
        Which over-damping test decided (see :class:`Criterion`).
    damping_scales : (P,) ndarray or None
        Per pose, the least factor on the legs' damping that over-damps it (Duffin's
        criterion; None when D = xi K, where it is ``xi* / xi`` at every pose). Plural, as an
        array: ``damping_scale`` is a float everywhere else (its deprecated old name here).
    model : tuple of str
        What the model adds to the paper's.
    xi_star : float or None
        The least ratio ``xi`` (s) that over-damps every pose by the criterion: ``2 / min mu_min``
        by the paper's, ``max s* xi`` by Duffin's (None when the legs have no one ratio).
    criterion_description : str
        What the test checks, one line.
    times : (P,) ndarray or None
        Along a trajectory, the instant of each evaluated pose, s.
    xi : float or None
        The legs' common ratio when the paper's criterion decides, s.
    motion : MotionAnalysis or None
        Along a trajectory the platform moves on (``Workspace.motion``): the margins and
        frequencies while moving, beside these quasi-static ones at the same poses.
    leg_force_range : (float, float) or None
        The most pulling and the most pushing of the leg forces that hold the static load over
        the evaluated poses, N (positive pushing); None without a load.
    leg_force_limits : (float, float) or None
        ``(push, pull)`` the legs are rated for, N (:attr:`Platform.leg_force_limits`), or None.
    """

    poses_evaluated: int
    poses_excluded: int
    exclusions: dict[str, int]
    mu: NDArray[np.float64]
    poses: Poses
    worst_index: int
    min_margin: float | None
    min_xi_overdamped: float
    overdamped_per_pose: NDArray[np.bool_]
    criterion: str
    workspace: Workspace | None = None
    damping_scales: NDArray[np.float64] | None = None
    model: tuple[str, ...] = ()
    xi_star: float | None = None
    criterion_description: str = ""
    times: NDArray[np.float64] | None = None
    xi: float | None = None
    motion: MotionAnalysis | None = None
    leg_force_range: tuple[float, float] | None = None
    leg_force_limits: tuple[float, float] | None = None

    def _summary(self) -> Summary:
        return workspace_summary(self)

    def to_dataframe(self) -> Any:
        """One row per evaluated pose (pandas, optional): the time along a trajectory (s), the
        offsets ``x_m``... ``yaw_deg``, ``frequency_1_hz``... ``frequency_6_hz``, the ``margin``,
        ``damping_scale`` (Duffin) and ``overdamped``; units in ``frame.attrs["units"]``."""
        return workspace_frame(self)

    damping_scale = deprecated_alias("damping_scales")
    overdamped = deprecated_alias("overdamped_per_pose")

    @property
    def margins(self) -> NDArray[np.float64] | None:
        """The margin at every evaluated pose, ``(P,)``: ``xi^2 mu_min^2 - 4``, or ``4 (1/s*^2 - 1)``
        by Duffin's criterion (None for the paper's criterion without a damping ratio)."""
        if self.damping_scales is not None:
            return equivalent_margin(self.damping_scales)
        return None if self.xi is None else np.asarray(paper_margin(self.xi, self.mu[:, 0]))

    @property
    def max_damping_scale(self) -> float | None:
        """The least factor on the legs' damping that over-damps every pose (Duffin), or None."""
        return None if self.damping_scales is None else float(self.damping_scales.max())

    @property
    def worst_pose(self) -> Poses:
        return self.poses[self.worst_index]

    @property
    def overdamped_fraction(self) -> float:
        return float(np.mean(self.overdamped_per_pose))

    def cli_dict(self) -> dict[str, Any]:
        """The CLI's ``--json`` document (its documented keys, see docs/cli.md); :meth:`to_dict` has the attributes.

        Along a trajectory the platform moves on, the verdict (``min_margin``, ``worst_pose``,
        ``overdamped_fraction``, ``max_damping_scale``) is the moving one; ``quasi_static_min_margin``
        and the ``trajectory`` section set the quasi-static answers beside it.
        """
        doc = self._quasi_static_dict()
        m = self.motion
        if m is not None:
            # each key keeps its type: a margin where the criterion gives one, the factor where it does not
            doc["quasi_static_min_margin"] = _finite_or_none(m.quasi_static_min_margin)
            if doc["min_margin"] is not None:
                doc["min_margin"] = _finite_or_none(m.min_margin)
            if doc["max_damping_scale"] is not None:
                doc["max_damping_scale"] = _finite_or_none(m.max_damping_scale)
            doc["worst_pose"] = pose_dict(self.poses[m.worst_index])
            doc["overdamped_fraction"] = float(np.mean(m.overdamped_per_instant))
        return doc

    def _quasi_static_dict(self) -> dict[str, Any]:
        return {
            "poses_evaluated": self.poses_evaluated,
            "poses_excluded": self.poses_excluded,
            "exclusions": self.exclusions,
            "min_margin": self.min_margin,
            "worst_pose": pose_dict(self.worst_pose),
            "min_xi_overdamped": self.min_xi_overdamped,
            "overdamped_fraction": self.overdamped_fraction,
            "criterion": self.criterion,
            "criterion_description": self.criterion_description,
            "xi_star": self.xi_star,
            "model": list(self.model),
            "max_damping_scale": _finite_or_none(self.max_damping_scale)
            if self.max_damping_scale is not None
            else None,
            "frequency_range_hz": [[float(lo), float(hi)] for lo, hi in self.frequency_range_hz],
            "sampling": _sampling(self.workspace),
            "trajectory": self._trajectory_dict(),
            "leg_force_range": None if self.leg_force_range is None else list(self.leg_force_range),
            "leg_force_limits": None if self.leg_force_limits is None else list(self.leg_force_limits),
        }

    def _trajectory_dict(self) -> dict[str, Any] | None:
        """Along a trajectory: the instants, the lowest frequency and the margin at each, the worst instant."""
        if self.times is None:
            return None
        if self.motion is not None:
            return self.motion.summary()
        margins = self.margins
        return {
            "times_s": self.times.tolist(),
            "lowest_frequency_hz": (self.mu[:, 0] / (2 * np.pi)).tolist(),
            "margin": None if margins is None else [_finite_or_none(m) for m in margins],
            "worst_time_s": float(self.times[self.worst_index]),
            "dynamics": False,
        }

    @property
    def frequency_range_hz(self) -> NDArray[np.float64]:
        """``(6, 2)``: lowest and highest frequency of each mode (by rank) over the poses, Hz."""
        return np.column_stack([self.mu.min(axis=0), self.mu.max(axis=0)]) / (2 * np.pi)


class FeasibleSet(NamedTuple):
    """The workspace poses that respect the limits."""

    poses: Poses
    """The feasible poses."""
    indices: NDArray[np.intp]
    """Their indices among the sampled poses."""
    counts: dict[str, int]
    """Sampled poses breaking each limit."""
    excluded: int
    """Sampled poses left out."""

    def to_dict(self) -> dict[str, Any]:
        """The fields under their own names, JSON-ready (as :meth:`Result.to_dict`)."""
        return attribute_dict(self)


def feasible_poses(geometry: Geometry, workspace: Workspace, limits: Limits) -> FeasibleSet:
    """Sample a workspace around the home pose and keep the poses within the limits.

    Raises
    ------
    EmptyWorkspaceError
        No pose is left.
    """
    require("workspace", workspace, Workspace, "a Workspace (for given poses: so.Workspace(poses=poses))")
    require("limits", limits, Limits, "a Limits, or None for no limits")
    poses = workspace.sample(geometry.home)
    feas = check_limits(geometry, poses, limits)
    if not feas.ok.any():
        broken = ", ".join(f"{k}: {v}" for k, v in feas.counts.items() if v)
        raise EmptyWorkspaceError(
            f"all {len(poses)} workspace poses break a limit ({broken}): widen the stroke or joint limits, "
            "or shrink the workspace"
        )
    keep = np.flatnonzero(feas.ok)
    return FeasibleSet(poses[keep], keep, feas.counts, feas.excluded)


@takes_platform("geometry", "body", "legs", "workspace", "limits", "struts", "extensions")
def analyze_workspace(platform: Platform, workspace: Workspace, limits: Limits | None = None) -> WorkspaceAnalysis:
    """Frequencies and the over-damping verdict at every feasible pose of a workspace.

    Parameters
    ----------
    platform : Platform
        The design and its model.
    workspace : Workspace
        Sampled around ``platform.geometry.home``; poses outside ``limits`` are left out.
    limits : Limits, optional
        Leg strokes and joint angles; none by default.

    Notes
    -----
    With non-proportional damping (unequal ``delta/k``, or any extension) each pose gets
    Duffin's criterion through :func:`damping_scale`, and ``worst_index`` is the pose
    that needs the most damping; with ``D = xi K`` it is the pose of the lowest
    frequency, the one that decides ``xi*``.
    """
    feasible = feasible_poses(platform.geometry, workspace, limits or Limits())
    poses = feasible.poses
    mu = _frequencies_over(platform, poses, feasible.indices)
    criterion = Criterion(platform)
    verdict = criterion.over(poses, mu, feasible.indices)
    return WorkspaceAnalysis(
        poses_evaluated=len(poses),
        poses_excluded=feasible.excluded,
        exclusions=feasible.counts,
        mu=mu,
        poses=poses,
        worst_index=verdict.worst_index,
        min_margin=verdict.min_margin,
        min_xi_overdamped=float(least_xi(mu[:, 0].min())),
        overdamped_per_pose=verdict.overdamped_per_pose,
        criterion=criterion.name,
        criterion_description=criterion.description,
        xi_star=verdict.xi_star,
        workspace=workspace,
        damping_scales=verdict.damping_scales,
        model=platform.model,
        times=None if workspace.times is None else workspace.times[feasible.indices],
        xi=verdict.xi,
        motion=None
        if workspace.motion is None
        else analyze_motion(platform, workspace.motion.subset(feasible.indices)),
        leg_force_range=_extremes(platform.leg_forces(poses)),
        leg_force_limits=platform.leg_force_limits,
    )


def _extremes(forces: NDArray[np.float64] | None) -> tuple[float, float] | None:
    return None if forces is None else (float(forces.min()), float(forces.max()))
