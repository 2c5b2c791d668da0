"""The weighted objective of a trial at given axes (:meth:`estimation.HingeAxisProblem.evaluate`)."""

from __future__ import annotations

import dataclasses

import numpy as np

from estimation.information import TangentInformation
from estimation.moments import Features, Moments


@dataclasses.dataclass(frozen=True)
class AxisEvaluation:
    """The weighted objective of one trial at given axes (see :meth:`estimation.HingeAxisProblem.evaluate`).

    Attributes
    ----------
    j1, j2 : ndarray, shape (3,)
        The unit axes.
    features : Features
        Per-sample features of the bias-corrected trial.
    gyro_weight, acc_weight : ndarray, shape (N,)
        Per-sample weights ``1 / variance`` of the squared gyroscope residual (s^4/rad^4) and of the
        accelerometer residual (s^4/m^2), variances evaluated at (j1, j2).
    moments : Moments
        Moment matrices centred at (j1, j2).
    information : TangentInformation
        Observed information on the tangent space (rad^-2).
    acc_offset_m_s2 : float
        Best admissible accelerometer offset at (j1, j2), m/s^2.
    offset_free : bool
        Whether that offset lies strictly inside its bounds (a free nuisance parameter).
    gyr1_bias_rad_s, gyr2_bias_rad_s : ndarray or None
        Gyroscope biases removed before weighting, rad/s.
    sampling_rate_hz : float
        Sampling rate of ``features``, Hz (the trial's, divided by the decimation after a low-pass).
    """

    j1: np.ndarray
    j2: np.ndarray
    features: Features
    gyro_weight: np.ndarray
    acc_weight: np.ndarray
    moments: Moments
    information: TangentInformation
    acc_offset_m_s2: float
    offset_free: bool
    gyr1_bias_rad_s: np.ndarray | None
    gyr2_bias_rad_s: np.ndarray | None
    sampling_rate_hz: float
