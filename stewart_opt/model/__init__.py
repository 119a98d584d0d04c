"""The model: poses, joint layouts, workspaces and limits, actuators, and the matrices K, D, N
(with the extensions beyond the paper), batched over poses.
"""

from __future__ import annotations

# every actuator model its module lists: a new model is exported where it is written
from . import _actuators
from ._actuators import *  # noqa: F403
from ._extensions import (
    FlexureJoints,
    JointFriction,
    ModelExtensions,
    StaticLoad,
    flexure_matrices,
    joint_friction_matrix,
)
from ._geometry import (
    Geometry,
    cubic,
    leg_lengths,
    leg_lines,
    leg_vectors,
    platform_joints,
    semi_regular,
)
from ._matrices import (
    Legs,
    LoadStiffness,
    ModelMatrices,
    RigidBody,
    StrutInertia,
    assemble,
    damping_matrix,
    inertia_matrix,
    is_proportional,
    leg_stiffness,
    load_stiffness,
    stiffness_matrix,
    strut_inertia_matrix,
)
from ._mjcf import to_mjcf
from ._platform import (
    Platform,
)
from ._poses import (
    Poses,
    matrix_to_rpy,
    quaternion_to_matrix,
    rpy_to_matrix,
    skew,
)
from ._tolerances import Tolerances, draw_builds
from ._workspace import (
    AXES,
    SAMPLERS,
    Feasibility,
    Limits,
    Workspace,
    check_limits,
    limit_excess,
)

__all__ = [
    "Poses",
    "rpy_to_matrix",
    "matrix_to_rpy",
    "quaternion_to_matrix",
    "Geometry",
    "semi_regular",
    "cubic",
    "platform_joints",
    "leg_vectors",
    "leg_lengths",
    "leg_lines",
    "Workspace",
    "Limits",
    "Feasibility",
    "SAMPLERS",
    "AXES",
    "check_limits",
    "limit_excess",
    *_actuators.__all__,
    "RigidBody",
    "Legs",
    "StrutInertia",
    "ModelMatrices",
    "skew",
    "stiffness_matrix",
    "damping_matrix",
    "inertia_matrix",
    "strut_inertia_matrix",
    "joint_friction_matrix",
    "LoadStiffness",
    "load_stiffness",
    "JointFriction",
    "FlexureJoints",
    "flexure_matrices",
    "StaticLoad",
    "ModelExtensions",
    "is_proportional",
    "leg_stiffness",
    "assemble",
    "Platform",
    "Tolerances",
    "draw_builds",
    "to_mjcf",
]
