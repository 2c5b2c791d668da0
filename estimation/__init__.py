"""hingeaxis estimation: the trial data model, file formats and the hinge-axis solver."""

from estimation.crosscheck import CrossCheck, CrossCheckOptions, OrientationOptions, orientation_crosscheck
from estimation.exceptions import (
    ConvergenceWarning,
    DataWarning,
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
from estimation.formats import (
    CSV_COLUMNS,
    read_csv,
    read_npz,
    read_trial,
    read_truth,
    truth_path,
    write_csv,
    write_npz,
    write_trial,
    write_truth,
)
from estimation.fusion import AxisFusion
from estimation.hinge_quality_check import HingeQuality, HingeQualityOptions, hinge_quality
from estimation.imu_pair import (
    IMU_CSV_COLUMNS,
    ClockOffset,
    ImuRecording,
    find_clock_offset,
    pair_imus,
    read_imu_csv,
)
from estimation.joint_information import JointInformation
from estimation.joint_position import JointPosition
from estimation.noise import NoiseModel
from estimation.options import EstimationOptions
from estimation.preprocessing import RestDetectionOptions
from estimation.problem import HingeAxisProblem, identify
from estimation.result import AxisEstimate, SignCandidate
from estimation.trial import Trial
from estimation.verdict import NOT_IDENTIFIABLE, UNIQUE, UP_TO_SIGN, Evidence

__all__ = [
    "CSV_COLUMNS",
    "IMU_CSV_COLUMNS",
    "NOT_IDENTIFIABLE",
    "UNIQUE",
    "UP_TO_SIGN",
    "AxisEstimate",
    "AxisFusion",
    "ClockOffset",
    "CrossCheck",
    "CrossCheckOptions",
    "HingeQuality",
    "HingeQualityOptions",
    "ImuRecording",
    "JointInformation",
    "JointPosition",
    "OrientationOptions",
    "EstimationOptions",
    "Evidence",
    "ConvergenceWarning",
    "DataWarning",
    "ExcitationWarning",
    "HingeAxisError",
    "HingeAxisProblem",
    "HingeAxisWarning",
    "ModelWarning",
    "NoiseModel",
    "OptionsError",
    "RestDetectionOptions",
    "SignCandidate",
    "SolverError",
    "Trial",
    "TrialError",
    "TrialFormatError",
    "UnitError",
    "find_clock_offset",
    "hinge_quality",
    "identify",
    "orientation_crosscheck",
    "pair_imus",
    "read_csv",
    "read_imu_csv",
    "read_npz",
    "read_trial",
    "read_truth",
    "truth_path",
    "write_csv",
    "write_npz",
    "write_trial",
    "write_truth",
]
