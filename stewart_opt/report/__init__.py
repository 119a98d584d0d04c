"""Run reports: data first, then figures and one self-contained HTML page."""

from __future__ import annotations

from ._content import (
    DesignFigures,
    DesignReport,
    ReportData,
)
from ._data import MAX_POSES, build_report
from ._html import (
    render_report,
    write_report,
)

__all__ = [
    "ReportData",
    "DesignReport",
    "DesignFigures",
    "build_report",
    "render_report",
    "write_report",
    "MAX_POSES",
]
