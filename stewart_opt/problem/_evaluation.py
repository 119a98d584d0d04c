"""One design over a pose set, each quantity the catalogue needs computed once and only when asked."""

from __future__ import annotations

import warnings
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._results import deprecated_alias
from .._validate import require
from ..analysis import (
    Criterion,
    CriterionResult,
    FrequencyMeasures,
    MotionAnalysis,
    analyze_motion,
    damping_shape,
    frequency_measures,
    motion_damping_scales,
    natural_frequencies,
    workspace_mu_min,
)
from ..errors import OptionError
from ..model import (
    Geometry,
    Legs,
    Limits,
    ModelExtensions,
    NominalMotion,
    Platform,
    Poses,
    RigidBody,
    StrutInertia,
    limit_excess,
)
from ._file import AnalysisSettings

__all__ = ["DesignEvaluation", "FREQUENCY_POSES"]

#: The most poses of a set at which the frequency-domain measures are evaluated (each pose
#: costs about 4 ms, against microseconds for the damping measures); spread over the set.
FREQUENCY_POSES = 256


class DesignEvaluation:
    """A design over a pose set, computing each quantity once and only when asked.

    Parameters
    ----------
    platform : Platform
        The design and its model. With D not ``xi K`` (unequal ratios, actuators, joint
        friction, a static load, flexure joints) the damping measures come from Duffin's
        criterion (:func:`damping_scale`): the margin is ``4 (1/s^2 - 1)`` with ``s`` the least
        factor on the legs' damping, which is the paper's margin when ``D = xi K``.
    poses : Poses
        The workspace poses, P of them.
    limits : Limits, optional
        Stroke and joint angle limits.
    analysis : AnalysisSettings, optional
        The ``[analysis]`` point, band and length scale of the frequency-domain measures
        (peak transmissibility, isolation frequency, peak compliance, static stiffness),
        which are evaluated at up to :data:`FREQUENCY_POSES` poses spread over the set.
    motion : NominalMotion, optional
        The platform moves along ``poses`` (its poses, a ``[workspace] trajectory`` with
        ``dynamics = true``): the measures of :data:`~stewart_opt.problem.MOVING_MEASURES`
        (margin, ``min_xi``, fundamental frequency, settling rate) are then those of the moving
        platform, frozen time with the motion's terms in (:func:`~stewart_opt.analysis.analyze_motion`);
        the others, and :attr:`mu_min` and :attr:`verdict`, stay those of the poses held still.

    Notes
    -----
    The 0.1 form ``DesignEvaluation(geometry, body, legs, poses, limits, struts, extensions,
    analysis)`` still works until 0.2, with a :class:`DeprecationWarning`.
    """

    def __init__(self, platform: Platform | Geometry, *args: Any, **kwargs: Any) -> None:
        if isinstance(platform, Geometry):  # the 0.1 form, the parts loose
            platform, poses, limits, analysis = _loose_form(platform, *args, **kwargs)
            motion = None
        else:
            require("platform", platform, Platform, "a stewart_opt.Platform (problem.platform)")
            poses, limits, analysis, motion = _platform_form(*args, **kwargs)
        #: The design and its model.
        self.platform: Platform = platform
        self.poses = poses
        if motion is not None:
            require("motion", motion, NominalMotion, "a NominalMotion (stewart_opt.model.motion_along)")
            if len(motion) != len(poses):
                raise OptionError(
                    f"motion has {len(motion)} instants for {len(poses)} poses: give the motion's own poses"
                )
        #: The nominal motion the platform moves along (None: each pose held still).
        self.motion: NominalMotion | None = motion
        #: Where the frequency-domain measures look (point, band, length scale).
        self.analysis = analysis or AnalysisSettings()
        self.limits = limits or Limits()
        #: The over-damping test that applies (the paper's when D = xi K, Duffin's otherwise).
        self.criterion = Criterion(platform)
        self._paper_stiffness = self.criterion.constant_stiffness
        #: ``delta/k`` when common to the legs (None when they differ: Duffin's measures only).
        self.xi: float | None = platform.legs.xi

    proportional = deprecated_alias("criterion.paper")

    @property
    def geometry(self) -> Geometry:
        return self.platform.geometry

    @property
    def body(self) -> RigidBody:
        return self.platform.body

    @property
    def legs(self) -> Legs:
        return self.platform.legs

    @property
    def struts(self) -> StrutInertia | None:
        return self.platform.struts

    @property
    def extensions(self) -> ModelExtensions | None:
        return self.platform.extensions

    @cached_property
    def frequency(self) -> FrequencyMeasures:
        """The frequency-domain measures at up to :data:`FREQUENCY_POSES` poses spread over the set."""
        P = len(self.poses)
        keep = np.unique(np.linspace(0, P - 1, min(P, FREQUENCY_POSES)).round().astype(int))
        a = self.analysis
        return frequency_measures(
            self.platform, self.poses[keep], point=a.point, band_hz=a.band_hz, length_scale=a.length_scale
        )

    @cached_property
    def excess(self) -> dict[str, NDArray[np.float64]]:
        """Per-pose excess over each limit (see :func:`limit_excess`), with ``lengths``."""
        return limit_excess(self.geometry, self.poses, self.limits)

    @cached_property
    def leg_forces(self) -> NDArray[np.float64] | None:
        """The leg forces that hold the static load at each pose ``(P, 6)``, N, positive pushing
        (:meth:`~stewart_opt.model.Platform.leg_forces`); None without a ``[load]``.

        Raises
        ------
        SingularConfigurationError
            At a pose where the legs cannot hold the load.
        """
        return self.platform.leg_forces(self.poses)

    @cached_property
    def lengths(self) -> NDArray[np.float64]:
        """Leg lengths ``(P, 6)``, m."""
        return self.excess["lengths"]

    @cached_property
    def mu(self) -> NDArray[np.float64]:
        """All frequencies ``(P, 6)``, rad/s (numpy path)."""
        m = self.platform.assemble(self.poses)
        return natural_frequencies(m.K, m.N)

    @cached_property
    def worst(self) -> tuple[float, int]:
        """``(mu_min, index)``: the lowest frequency over the poses (rad/s) and where."""
        if "mu" in self.__dict__ or not self._paper_stiffness:
            i = int(np.argmin(self.mu[:, 0]))
            return float(self.mu[i, 0]), i
        mu2, i, _ = workspace_mu_min(self.platform, self.poses)
        return float(np.sqrt(mu2)), i

    @property
    def mu_min(self) -> float:
        return self.worst[0]

    def _xi(self) -> float:
        if self.xi is None:
            raise OptionError("this measure needs legs with one ratio xi = delta/k: give [legs] xi or a free xi")
        return self.xi

    @cached_property
    def verdict(self) -> CriterionResult:
        """The criterion over the poses: the margin, ``s*`` and ``xi*`` with the worst pose
        (the paper's from :attr:`worst`, which the frequency measures share)."""
        return self.criterion.evaluate(self.poses, lowest=lambda: self.worst)

    @cached_property
    def moving(self) -> MotionAnalysis:
        """The frozen-time analysis along :attr:`motion` (the motion's terms in).

        Raises
        ------
        OptionError
            The platform is held still (no motion given).
        """
        if self.motion is None:
            raise OptionError("this evaluation has no motion: give motion= (a [workspace] trajectory, dynamics = true)")
        return analyze_motion(self.platform, self.motion)

    @property
    def damping_scale(self) -> float:
        """The least factor on the legs' damping that over-damps every pose (Duffin), or every
        instant while moving along :attr:`motion`."""
        if self.motion is not None:
            return self.moving.max_damping_scale
        return float(self.verdict.damping_scale)

    @property
    def margin(self) -> float:
        """``xi^2 mu_min^2 - 4``; with D not ``xi K``, ``4 (1/s^2 - 1)`` (the same when D = xi K);
        along :attr:`motion`, ``4 (1/s*^2 - 1)`` of the moving platform's factor."""
        if self.motion is not None:
            return self.moving.min_margin
        return float(self.verdict.margin)

    @property
    def fundamental_frequency_hz(self) -> float:
        """The lowest natural frequency over the poses, Hz; along :attr:`motion`, the least
        modulus of the undamped frozen-time eigenvalues seen from the moving platform."""
        if self.motion is not None:
            return float(np.min(self.moving.lowest_frequency_hz))
        return self.mu_min / (2 * np.pi)

    @cached_property
    def min_xi(self) -> float:
        """The least ``xi`` (delta_i = xi k_i) over-damped at every pose, s.

        Beyond the paper it is Duffin's least factor on dampers ``delta_i = xi k_i`` times
        their ``xi``, whatever that ``xi``: legs without damping are sized at a reference one
        (as :func:`size_damping` does), not read as ``inf * 0``.
        """
        if self.motion is not None:
            return self._moving_min_xi()
        least = self.criterion.least_xi(self.poses, lambda: self.verdict)
        if least is None:
            self._xi()
        return float(least)  # type: ignore[arg-type]

    def _moving_min_xi(self) -> float:
        """``s* xi`` of the moving platform's factor, on dampers ``delta_i = xi k_i`` (sized at a
        reference ``xi`` on legs without damping, as :func:`size_damping` does)."""
        assert self.motion is not None
        shaped = damping_shape(self.legs)
        if shaped.xi is None:
            raise OptionError("this measure needs legs with one ratio xi = delta/k: give [legs] xi or a free xi")
        if shaped is self.legs:
            return self.moving.max_damping_scale * shaped.xi
        platform = self.platform.replace(legs=shaped)
        quasi = Criterion(platform).damping_scales(self.poses)
        return float(np.max(motion_damping_scales(platform, self.motion, start=quasi))) * shaped.xi

    @property
    def settling_rate(self) -> float:
        """The slowest decay rate ``min |Re lambda|`` over the poses, 1/s; along :attr:`motion`,
        over the instants' frozen-time eigenvalues."""
        if self.motion is not None:
            return float(np.min(-self.moving.eigenvalues.real))
        return self.criterion.slowest_decay_rate(self.poses, lambda: self.mu)


def _platform_form(
    poses: Poses,
    limits: Limits | None = None,
    analysis: AnalysisSettings | None = None,
    *,
    motion: NominalMotion | None = None,
) -> tuple[Poses, Limits | None, AnalysisSettings | None, NominalMotion | None]:
    return poses, limits, analysis, motion


def _loose_form(
    geometry: Geometry,
    body: RigidBody,
    legs: Legs,
    poses: Poses,
    limits: Limits | None = None,
    struts: StrutInertia | None = None,
    extensions: ModelExtensions | None = None,
    analysis: AnalysisSettings | None = None,
) -> tuple[Platform, Poses, Limits | None, AnalysisSettings | None]:
    warnings.warn(
        "DesignEvaluation(geometry, body, legs, poses, ...) is deprecated: pass one platform, "
        "DesignEvaluation(stewart_opt.Platform(geometry, body, legs, struts, extensions), poses, limits, analysis); "
        "the loose form goes in 0.2",
        DeprecationWarning,
        stacklevel=3,
    )
    return Platform(geometry, body, legs, struts, extensions), poses, limits, analysis
