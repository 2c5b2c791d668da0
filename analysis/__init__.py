"""hingeaxis analysis: identifiability, Fisher information, Cramer-Rao bounds, landscapes and reports."""

from analysis.aligned import aligned_problem, aligned_trial
from analysis.fisher import (
    FisherReport,
    a_criterion,
    d_criterion,
    e_criterion,
    fisher_information,
    joint_position_information,
    window_information,
)
from analysis.identifiability_findings import (
    Finding,
    IdentifiabilityReport,
    MotionContent,
    identifiability,
    motion_content,
)
from analysis.landscape import (
    FLAT,
    MULTIPLE_MINIMA,
    SIGN_PAIRING,
    SINGLE_MINIMUM,
    Landscape,
    LandscapeMinimum,
    axis_pair_distance_deg,
    error_landscape,
)
from analysis.landscape_plot import LandscapeArtists, plot_landscape
from analysis.recording_advice import recording_findings
from analysis.report import (
    Report,
    ReportPaths,
    build_report,
    report_residuals,
    truth_errors,
    write_report,
)
from analysis.sensitivity_study import (
    BootstrapResult,
    SensitivityArgumentError,
    SensitivityReport,
    block_bootstrap,
    sensitivity,
)

__all__ = [
    "aligned_problem",
    "aligned_trial",
    "FLAT",
    "BootstrapResult",
    "SensitivityArgumentError",
    "SensitivityReport",
    "block_bootstrap",
    "sensitivity",
    "MULTIPLE_MINIMA",
    "SIGN_PAIRING",
    "SINGLE_MINIMUM",
    "Finding",
    "FisherReport",
    "IdentifiabilityReport",
    "Landscape",
    "LandscapeArtists",
    "LandscapeMinimum",
    "MotionContent",
    "Report",
    "ReportPaths",
    "a_criterion",
    "axis_pair_distance_deg",
    "d_criterion",
    "e_criterion",
    "error_landscape",
    "fisher_information",
    "identifiability",
    "joint_position_information",
    "motion_content",
    "plot_landscape",
    "recording_findings",
    "report_residuals",
    "truth_errors",
    "write_report",
    "build_report",
    "window_information",
]
