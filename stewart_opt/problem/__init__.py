"""Problems: the catalogue of measures, design spaces, and the TOML problem file."""

from __future__ import annotations

from ._evaluation import (
    FREQUENCY_POSES,
    DesignEvaluation,
)
from ._file import (
    FAMILIES,
    bundled_problems,
    load_problem,
    parse_problem,
)
from ._measures import (
    MEASURES,
    MOVING_MEASURES,
    MU_MIN_MEASURES,
    Bound,
    Measure,
    measure,
)
from ._objective import (
    PENALTY,
    DesignObjective,
    Outcome,
    check_damping,
    ranking_value,
)
from ._problem import (
    MULTI_OBJECTIVE_SAMPLERS,
    OPTIMIZE_SAMPLERS,
    OptimizeSettings,
    Problem,
    ReportSettings,
    motion_reason,
)
from ._space import (
    REGIONS,
    SEMI_REGULAR_PARAMETERS,
    Design,
    DesignSpace,
    Parameter,
    Region,
)

__all__ = [
    "Measure",
    "MEASURES",
    "MU_MIN_MEASURES",
    "MOVING_MEASURES",
    "measure",
    "Bound",
    "Parameter",
    "Region",
    "DesignSpace",
    "Design",
    "SEMI_REGULAR_PARAMETERS",
    "REGIONS",
    "Problem",
    "OptimizeSettings",
    "load_problem",
    "bundled_problems",
    "parse_problem",
    "FAMILIES",
    "OPTIMIZE_SAMPLERS",
    "MULTI_OBJECTIVE_SAMPLERS",
    "ReportSettings",
    "DesignEvaluation",
    "FREQUENCY_POSES",
    "Outcome",
    "DesignObjective",
    "PENALTY",
    "ranking_value",
    "check_damping",
    "motion_reason",
]
