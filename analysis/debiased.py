"""The trial's gyroscope rates with the biases the estimator removed.

Constant biases, or biases interpolated between drifting rest phases (docs/estimation.md, "Gyroscope
bias"), as :meth:`estimation.AxisEstimate.gyr_bias_at` reports them.
"""

from __future__ import annotations

import numpy as np

from estimation import AxisEstimate, Trial


def debiased_gyros(trial: Trial, estimate: AxisEstimate) -> tuple[np.ndarray, np.ndarray]:
    """The trial's rates minus the biases the estimate removed, (N, 3) each, rad/s.

    A bias the estimator interpolated between drifting rest phases comes from the estimate's own knots
    (``gyr_bias_knot_time_s``, ``gyr_bias_knot_rad_s``), so the rates are those the estimator used,
    whatever rest-detection options it ran with.
    """
    if estimate.gyr_bias_knot_time_s is not None:
        bias = estimate.gyr_bias_at(trial.time_s)
        return trial.gyr1 - bias[:, :3], trial.gyr2 - bias[:, 3:]
    gyr1 = trial.gyr1 if estimate.gyr1_bias_rad_s is None else trial.gyr1 - estimate.gyr1_bias_rad_s
    gyr2 = trial.gyr2 if estimate.gyr2_bias_rad_s is None else trial.gyr2 - estimate.gyr2_bias_rad_s
    return gyr1, gyr2
