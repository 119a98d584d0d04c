"""stewart-opt: vibration analysis and damping design of Stewart platforms.

The numeric core follows Selig & Ding, "Theory of Vibrations in Stewart Platforms":
leg lines and the model matrices K, D, N (batched over poses), harmonic screws and the
damped spectrum, and the over-damping criteria. Conventions are in docs/theory.md: SI
units, screws ordered (omega; v), the pose axis first.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from . import errors
from .analysis._analyze import PoseAnalysis, WorkspaceAnalysis, analyze_pose, analyze_workspace, slowest_decay_rate
from .analysis._criteria import (
    Q0,
    DampingScale,
    DuffinResult,
    Eigenstiffnesses,
    OverdampedCheck,
    WorkspaceMargin,
    all_overdamped,
    damping_scale,
    duffin_test,
    eigenstiffnesses,
    equivalent_margin,
    min_xi_overdamped,
    overdamping_margin,
    per_leg_damping,
    rayleigh_bounds,
    rayleigh_quotient,
    workspace_damping_scale,
    workspace_margin,
    workspace_mu_min,
)
from .analysis._modal import (
    DampedSpectrum,
    HarmonicScrews,
    ImpulseResponse,
    ScrewAxis,
    damped_spectrum,
    damping_ratios,
    eigenvalue_damping_ratios,
    harmonic_screws,
    impulse_response,
    modal_damping_ratios,
    natural_frequencies,
    proportional_eigenvalues,
    proportional_spectrum,
    proportional_xi,
    screw_axis,
    sort_eigenvalues,
)
from .analysis._sizing import (
    ScaleSizingResult,
    SizingResult,
    WorstPose,
    refine_worst_pose,
    size_damping,
    size_damping_scale,
)
from .convex._lmi import (
    MU_MIN_MEASURES,
    SDPResult,
    allocate_damping,
    allocate_stiffness,
    min_damping_lmi,
    sdp_refine,
    size_damping_per_leg,
)
from .convex._relaxation import (
    ALL_CUTS,
    BOUNDED_MEASURES,
    RelaxationResult,
    branch_and_bound,
    geometry_bound,
    relaxation_applies,
    round_relaxation,
)
from .distributed._worker import StudyRun, list_studies, load_run, run_worker
from .model._actuators import (
    HydraulicActuator,
    PneumaticActuator,
    orifice_damping,
    turbulent_flow_pressure_coefficient,
)
from .model._geometry import Geometry, cubic, leg_lengths, leg_lines, leg_vectors, platform_joints, semi_regular
from .model._matrices import (
    JointFriction,
    Legs,
    LoadStiffness,
    ModelExtensions,
    ModelMatrices,
    RigidBody,
    StaticLoad,
    StrutInertia,
    assemble,
    damping_matrix,
    inertia_matrix,
    is_proportional,
    joint_friction_matrix,
    load_stiffness,
    skew,
    stiffness_matrix,
    strut_inertia_matrix,
)
from .model._poses import Poses, matrix_to_rpy, quaternion_to_matrix, rpy_to_matrix
from .model._workspace import AXES, SAMPLERS, Feasibility, Limits, Workspace, check_limits
from .optimization._blackbox import OptimizeResult, RunPlan, list_runs
from .optimization._methods import METHODS, optimize
from .optimization._pareto import knee_point, non_dominated
from .problem._evaluation import DesignEvaluation
from .problem._file import (
    MULTI_OBJECTIVE_SAMPLERS,
    OPTIMIZE_SAMPLERS,
    OptimizeSettings,
    Problem,
    ReportSettings,
    load_problem,
    parse_problem,
)
from .problem._measures import MEASURES, Bound, Measure, measure
from .problem._space import Design, DesignSpace, Parameter, Region
from .report._html import DesignFigures, DesignReport, ReportData, build_report, render_report, write_report

try:
    __version__ = version("stewart-opt")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0+unknown"

__all__ = [
    "__version__",
    "errors",
    # geometry and poses
    "Geometry",
    "semi_regular",
    "cubic",
    "Poses",
    "rpy_to_matrix",
    "matrix_to_rpy",
    "quaternion_to_matrix",
    "platform_joints",
    "leg_vectors",
    "leg_lengths",
    "leg_lines",
    # model
    "RigidBody",
    "Legs",
    "StrutInertia",
    "ModelMatrices",
    "assemble",
    "skew",
    "stiffness_matrix",
    "damping_matrix",
    "inertia_matrix",
    "strut_inertia_matrix",
    "joint_friction_matrix",
    "HydraulicActuator",
    "PneumaticActuator",
    "LoadStiffness",
    "load_stiffness",
    "orifice_damping",
    "turbulent_flow_pressure_coefficient",
    "JointFriction",
    "StaticLoad",
    "ModelExtensions",
    "is_proportional",
    # modal analysis
    "HarmonicScrews",
    "ScrewAxis",
    "DampedSpectrum",
    "ImpulseResponse",
    "natural_frequencies",
    "harmonic_screws",
    "screw_axis",
    "proportional_eigenvalues",
    "proportional_spectrum",
    "damped_spectrum",
    "sort_eigenvalues",
    "damping_ratios",
    "modal_damping_ratios",
    "eigenvalue_damping_ratios",
    "proportional_xi",
    "impulse_response",
    # criteria
    "Q0",
    "overdamping_margin",
    "min_xi_overdamped",
    "per_leg_damping",
    "WorkspaceMargin",
    "workspace_margin",
    "workspace_mu_min",
    "OverdampedCheck",
    "all_overdamped",
    "Eigenstiffnesses",
    "eigenstiffnesses",
    "rayleigh_quotient",
    "rayleigh_bounds",
    "DuffinResult",
    "duffin_test",
    "DampingScale",
    "damping_scale",
    "equivalent_margin",
    "workspace_damping_scale",
    # workspaces and limits
    "AXES",
    "SAMPLERS",
    "Workspace",
    "Limits",
    "Feasibility",
    "check_limits",
    # analysis and sizing
    "PoseAnalysis",
    "WorkspaceAnalysis",
    "analyze_pose",
    "analyze_workspace",
    "slowest_decay_rate",
    "WorstPose",
    "SizingResult",
    "refine_worst_pose",
    "size_damping",
    "ScaleSizingResult",
    "size_damping_scale",
    # problem files
    "Problem",
    "load_problem",
    "parse_problem",
    "ReportSettings",
    # optimisation
    "MEASURES",
    "Measure",
    "measure",
    "Bound",
    "DesignEvaluation",
    "Parameter",
    "Region",
    "DesignSpace",
    "Design",
    "OptimizeSettings",
    "OPTIMIZE_SAMPLERS",
    "MULTI_OBJECTIVE_SAMPLERS",
    "OptimizeResult",
    "optimize",
    "METHODS",
    "RunPlan",
    "list_runs",
    # Pareto fronts
    "non_dominated",
    "knee_point",
    # shared studies: many workers on PostgreSQL or a journal file
    "run_worker",
    "load_run",
    "StudyRun",
    "list_studies",
    # SDP formulations
    "SDPResult",
    "min_damping_lmi",
    "allocate_stiffness",
    "allocate_damping",
    "size_damping_per_leg",
    "sdp_refine",
    "MU_MIN_MEASURES",
    "RelaxationResult",
    "ALL_CUTS",
    "BOUNDED_MEASURES",
    "relaxation_applies",
    "geometry_bound",
    "branch_and_bound",
    "round_relaxation",
    # reports
    "ReportData",
    "DesignReport",
    "DesignFigures",
    "build_report",
    "render_report",
    "write_report",
]
