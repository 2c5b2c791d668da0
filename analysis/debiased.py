"""The trial's gyroscope rates with the biases the estimator removed.

Constant biases, or biases interpolated between drifting rest phases (docs/estimation.md, "Gyroscope
bias"), as :meth:`estimation.AxisEstimate.gyr_bias_at` reports them.
"""

from __future__ import annotations

import numpy as np

from estimation import AxisEstimate, Trial


def debiased_gyros(trial: Trial, estimate: AxisEstimate) -> tuple[np.ndarray, np.ndarray]:
    """The trial's rates minus the biases the estimate removed, (N, 3) each, rad/s.

    The bias is :meth:`estimation.AxisEstimate.gyr_bias_at`: constant, none, or interpolated between
    drifting rest phases from the estimate's own knots, so the rates are those the estimator used,
    whatever rest-detection options it ran with.
    """
    bias = estimate.gyr_bias_at(trial.time_s)
    return trial.gyr1 - bias[:, :3], trial.gyr2 - bias[:, 3:]
