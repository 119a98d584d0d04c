"""A platform as a MuJoCo model (MJCF): base sites, the platform body, the legs as spatial tendons."""

from __future__ import annotations

import html

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from .._validate import printable, require
from ..errors import UnsupportedModelError
from ._geometry import leg_lengths
from ._matrices import leg_stiffness, load_stiffness
from ._platform import Platform
from ._poses import Poses

__all__ = ["to_mjcf"]


def _f(x: float) -> str:
    # the shortest text that reads back as the same double
    text = repr(float(x) + 0.0)
    return text[:-2] if text.endswith(".0") else text


def _v(x: ArrayLike) -> str:
    return " ".join(_f(c) for c in np.ravel(x))


def to_mjcf(platform: Platform, pose: Poses, name: str = "stewart-platform") -> str:
    """An MJCF document of the platform at ``pose``, for simulation and as an independent model.

    Parameters
    ----------
    platform : Platform
        The design. Supported: the paper's model, actuators (each tendon takes the leg's
        stiffness ``k(L)`` at the pose), dashpots, and gravity as a static load (each
        tendon's spring length holds the platform at the pose: ``L_i + t_i / k_i`` with
        ``t_i`` the preloads of :func:`~stewart_opt.model.load_stiffness`).
    pose : Poses
        The pose (the first of the batch): the platform's place in the model and the
        linearisation point.
    name : str
        The model's name.

    Returns
    -------
    str
        MJCF: a world site at each base joint ``a_i``; the platform a free body at the
        pose with its mass and inertia about its centre of mass and a site at each platform
        joint ``b_i`` (platform frame); each leg a spatial tendon between the two sites with
        stiffness ``k_i`` (N/m), damping ``delta_i`` (N s/m) and spring length as above.
        Contacts are off; the time step is 1e-4 s (implicit-fast integrator).

    Raises
    ------
    UnsupportedModelError
        Strut inertia, joint friction, flexure joints or a dead-load force: MJCF's tendons
        are massless two-site springs and dampers, with no joint torques or external force.
    """
    require("platform", platform, Platform, "a stewart_opt.Platform (problem.platform)")
    require("pose", pose, Poses, "a Poses")
    pose = pose[:1]
    ext = platform.extensions
    refused = []
    if platform.struts is not None:
        refused.append("strut inertia ([legs.strut]: the legs would need bodies of their own)")
    if ext is not None and ext.friction is not None:
        refused.append("joint friction ([legs.friction]: joint torques, not tendon forces)")
    if ext is not None and ext.joints is not None:
        refused.append("flexure joints ([legs.joints]: joint torques, not tendon forces)")
    if ext is not None and ext.load is not None and np.any(ext.load.force != 0):
        refused.append("a dead-load force ([load] force: MJCF has no constant external force)")
    if refused:
        raise UnsupportedModelError(
            "MJCF export: the model has " + "; ".join(refused) + ": leave them out of the problem to export it"
        )
    geometry, body = platform.geometry, platform.body
    L = leg_lengths(geometry, pose)
    k = leg_stiffness(platform.legs, L, ext)[0]
    rest = L[0].copy()
    gravity = np.zeros(3)
    if ext is not None and ext.load is not None:
        gravity = ext.load.gravity
        t = load_stiffness(geometry, body, pose, gravity).forces[0]
        rest = rest + t / k  # compressed springs that hold the platform at the pose
    x, y, z, w = Rotation.from_matrix(pose.rotation[0]).as_quat()
    I = body.inertia
    lines = [
        f'<mujoco model="{html.escape(printable(name), quote=True)}">',  # XML holds no control characters
        "  <!-- written by stewart-opt; SI units, world frame z as in the problem file -->",
        f'  <option gravity="{_v(gravity)}" timestep="1e-4" integrator="implicitfast">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <worldbody>",
    ]
    lines += [f'    <site name="base_{i}" pos="{_v(a)}" size="0.01"/>' for i, a in enumerate(geometry.base_points)]
    lines += [
        f'    <body name="platform" pos="{_v(pose.position[0])}" quat="{_v([w, x, y, z])}">',
        '      <freejoint name="platform"/>',
        f'      <inertial pos="{_v(body.com)}" mass="{_f(body.mass)}" '
        f'fullinertia="{_v([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>',
    ]
    platform_sites = enumerate(geometry.platform_points)
    lines += [f'      <site name="platform_{i}" pos="{_v(b)}" size="0.01"/>' for i, b in platform_sites]
    lines += ["    </body>", "  </worldbody>", "  <tendon>"]
    for i in range(6):
        lines += [
            f'    <spatial name="leg_{i}" stiffness="{_f(k[i])}" damping="{_f(platform.legs.damping[i])}" '
            f'springlength="{_f(rest[i])}">',
            f'      <site site="base_{i}"/>',
            f'      <site site="platform_{i}"/>',
            "    </spatial>",
        ]
    lines += ["  </tendon>", "</mujoco>", ""]
    return "\n".join(lines)
