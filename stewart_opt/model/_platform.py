"""A platform: the joint layout, the moving body, the legs and the model around them, as one value."""

from __future__ import annotations

import dataclasses
import functools
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ParamSpec, TypeVar

import numpy as np
from numpy.typing import NDArray

from ..errors import OptionError
from ._extensions import ModelExtensions
from ._geometry import Geometry
from ._matrices import Legs, ModelMatrices, RigidBody, StrutInertia, assemble, load_stiffness
from ._poses import Poses

__all__ = ["Platform"]

_P = ParamSpec("_P")
_R = TypeVar("_R")


@dataclass(frozen=True, eq=False)
class Platform:
    """Everything that decides a platform's vibrations, bundled once.

    Parameters
    ----------
    geometry : Geometry
        Joint layout: base joints ``a_i`` in {F}, platform joints ``b_i`` in {M}, m.
    body : RigidBody
        The moving body (mass, centre of mass, inertia), in {M}.
    legs : Legs
        ``k_i`` (N/m) and ``delta_i`` (N s/m) of the six legs.
    struts : StrutInertia, optional
        The legs' own masses; massless legs (the paper's) by default.
    extensions : ModelExtensions, optional
        Actuator stiffness, joint friction, static load; the paper's model by default.
        An empty ``ModelExtensions()`` is stored as None: both are the paper's model.
    """

    geometry: Geometry
    body: RigidBody
    legs: Legs
    struts: StrutInertia | None = None
    extensions: ModelExtensions | None = None

    def __post_init__(self) -> None:
        for name, kind in (("geometry", Geometry), ("body", RigidBody), ("legs", Legs)):
            if not isinstance(getattr(self, name), kind):
                raise OptionError(
                    f"Platform {name} = {type(getattr(self, name)).__name__}: give a stewart_opt.{kind.__name__}"
                )
        if self.struts is not None and not isinstance(self.struts, StrutInertia):
            raise OptionError(f"Platform struts = {type(self.struts).__name__}: give a StrutInertia or None")
        if self.extensions is not None and not isinstance(self.extensions, ModelExtensions):
            raise OptionError(f"Platform extensions = {type(self.extensions).__name__}: give ModelExtensions or None")
        if self.extensions is not None and self.extensions.empty:
            object.__setattr__(self, "extensions", None)

    def assemble(self, poses: Poses) -> ModelMatrices:
        """K, D and N at every pose (see :func:`stewart_opt.assemble`): ``(P, 6, 6)`` each, {F}."""
        return assemble(self.geometry, self.body, self.legs, poses, self.struts, self.extensions)

    def leg_forces(self, poses: Poses) -> NDArray[np.float64] | None:
        """The leg forces that hold the static load at each pose ``(P, 6)``, N, positive pushing
        the platform away from the base (:func:`load_stiffness`); None without a load.

        Raises
        ------
        SingularConfigurationError
            At a pose where the legs cannot hold the load.
        """
        load = None if self.extensions is None else self.extensions.load
        if load is None:
            return None
        return load_stiffness(self.geometry, self.body, poses, load.gravity, load.force, load.force_point).forces

    @property
    def leg_force_limits(self) -> tuple[float, float] | None:
        """``(push, pull)``, N (both positive): what the legs can hold a static load with (a
        hydraulic cylinder's rated pressure times its areas, :meth:`Actuator.force_limits`);
        None without a load or without a rating."""
        ext = self.extensions
        if ext is None or ext.load is None or ext.actuator is None:
            return None
        return ext.actuator.force_limits()

    def replace(self, **changes: object) -> Platform:
        """A copy with some parts changed, e.g. ``platform.replace(legs=Legs.proportional(k, xi))``."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    @property
    def model(self) -> tuple[str, ...]:
        """What the model adds to the paper's (``("hydraulic actuators", "joint friction")``; empty for the paper's)."""
        return tuple(self.extensions.describe()) if self.extensions is not None else ()


def takes_platform(*old: str) -> Callable[[Callable[_P, _R]], Callable[_P, _R]]:
    """Let a function of ``(platform, ...)`` still be called the 0.1 way until 0.2, with a warning.

    In 0.1 the analysis functions took the platform's parts loose:
    ``f(geometry, body, legs, poses, ..., struts=..., extensions=...)``; ``old`` names
    that signature's positional parameters in order (``legs`` or ``stiffness`` third).
    A call whose first argument is a :class:`~stewart_opt.Geometry` (or that passes
    ``geometry=``) is turned into ``f(Platform(...), ...)`` with a
    :class:`DeprecationWarning`; the rest of the arguments keep their names.
    """

    def wrap(function: Callable[_P, _R]) -> Callable[_P, _R]:
        @functools.wraps(function)
        def call(*args: Any, **kwargs: Any) -> Any:
            if (args and isinstance(args[0], Geometry)) or "geometry" in kwargs:
                platform, kwargs = _from_parts(function.__name__, old, args, kwargs)
                return function(platform, **kwargs)  # type: ignore[arg-type]
            first = args[0] if args else kwargs.get("platform")
            if not isinstance(first, Platform):
                raise OptionError(
                    f"{function.__name__}: the first argument is {type(first).__name__}; give a stewart_opt.Platform "
                    "(problem.platform, or Platform(geometry, body, legs))"
                )
            return function(*args, **kwargs)

        return call  # type: ignore[return-value]

    return wrap


def _from_parts(
    name: str, old: tuple[str, ...], args: tuple[Any, ...], kwargs: dict[str, Any]
) -> tuple[Platform, dict[str, Any]]:
    """The platform and the remaining keyword arguments of a 0.1-style call of ``name``."""
    if len(args) > len(old):
        raise TypeError(f"{name}() takes at most {len(old)} positional arguments in the 0.1 form ({len(args)} given)")
    given = dict(zip(old, args, strict=False))
    for key in given.keys() & kwargs.keys():
        raise TypeError(f"{name}() got multiple values for argument {key!r}")
    given.update(kwargs)
    parts = {
        key: given.pop(key) for key in ("geometry", "body", "legs", "stiffness", "struts", "extensions") if key in given
    }
    if "geometry" not in parts or "body" not in parts or ("legs" not in parts and "stiffness" not in parts):
        raise TypeError(f"{name}() takes a stewart_opt.Platform first: {name}(Platform(geometry, body, legs), ...)")
    legs = parts["legs"] if "legs" in parts else Legs(parts["stiffness"], np.zeros(6))
    platform = Platform(parts["geometry"], parts["body"], legs, parts.get("struts"), parts.get("extensions"))
    warnings.warn(
        f"{name}(geometry, body, legs, ...) is deprecated: pass one platform, "
        f"{name}(stewart_opt.Platform(geometry, body, legs, struts, extensions), ...); the loose form goes in 0.2",
        DeprecationWarning,
        stacklevel=3,
    )
    return platform, given
