"""The trial's gyroscope rates with the biases the estimator removed.

Constant biases, or biases interpolated between drifting rest phases (docs/estimation.md, "Gyroscope
bias"), as :class:`estimation.AxisEstimate` reports them.
"""

from __future__ import annotations

import numpy as np

from estimation import AxisEstimate, Trial
from estimation.preprocessing import RestDetectionOptions, rest_gyro_bias


def debiased_gyros(
    trial: Trial, estimate: AxisEstimate, rest_detection: RestDetectionOptions | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The trial's rates minus the biases the estimate removed, (N, 3) each, rad/s.

    A bias the estimator interpolated between drifting rest phases (``gyr_bias_change_rad_s``) is
    found again from the rest phases with ``rest_detection`` (the estimator's options; default ones
    when omitted).
    """
    if estimate.gyr_bias_change_rad_s is not None:
        bias = rest_gyro_bias(trial, rest_detection).bias_at(trial.time_s)
        return trial.gyr1 - bias[:, :3], trial.gyr2 - bias[:, 3:]
    gyr1 = trial.gyr1 if estimate.gyr1_bias_rad_s is None else trial.gyr1 - estimate.gyr1_bias_rad_s
    gyr2 = trial.gyr2 if estimate.gyr2_bias_rad_s is None else trial.gyr2 - estimate.gyr2_bias_rad_s
    return gyr1, gyr2
