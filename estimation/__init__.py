"""hingeaxis estimation: the trial data model, file formats and the hinge-axis solver."""

from estimation.exceptions import (
    ExcitationWarning,
    HingeAxisError,
    HingeAxisWarning,
    ModelWarning,
    OptionsError,
    SolverError,
    TrialError,
    TrialFormatError,
    UnitError,
)
from estimation.trial import Trial

__all__ = [
    "ExcitationWarning",
    "HingeAxisError",
    "HingeAxisWarning",
    "ModelWarning",
    "OptionsError",
    "SolverError",
    "Trial",
    "TrialError",
    "TrialFormatError",
    "UnitError",
]
