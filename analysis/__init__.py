"""hingeaxis analysis: identifiability, Fisher information, Cramer-Rao bounds, landscapes and reports."""

from analysis.fisher import (
    FisherReport,
    a_criterion,
    d_criterion,
    e_criterion,
    fisher_information,
    window_information,
)
from analysis.identifiability import (
    Finding,
    IdentifiabilityReport,
    MotionContent,
    identifiability,
    motion_content,
)

__all__ = [
    "Finding",
    "FisherReport",
    "IdentifiabilityReport",
    "MotionContent",
    "a_criterion",
    "d_criterion",
    "e_criterion",
    "fisher_information",
    "identifiability",
    "motion_content",
    "window_information",
]
