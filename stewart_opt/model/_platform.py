"""A platform: the joint layout, the moving body, the legs and the model around them, as one value."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..errors import OptionError
from ._geometry import Geometry
from ._matrices import Legs, ModelExtensions, ModelMatrices, RigidBody, StrutInertia, assemble
from ._poses import Poses

__all__ = ["Platform"]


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

    def replace(self, **changes: object) -> Platform:
        """A copy with some parts changed, e.g. ``platform.replace(legs=Legs.proportional(k, xi))``."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    @property
    def model(self) -> tuple[str, ...]:
        """What the model adds to the paper's (``("hydraulic actuators", "joint friction")``; empty for the paper's)."""
        return tuple(self.extensions.describe()) if self.extensions is not None else ()
