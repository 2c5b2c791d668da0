"""Did the segments move relative to each other at all? (docs/theory.md, result R1)."""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.ndimage import uniform_filter1d

#: Window of the moving average applied to the relative-rate residual, s.
RELATIVE_RATE_WINDOW_S = 0.2

#: Percentile of the smoothed residual reported as the peak relative rate.
RELATIVE_RATE_PERCENTILE = 99.0


@dataclasses.dataclass(frozen=True)
class RelativeMotion:
    """Fit of one constant rotation between the two gyroscopes.

    If the segments move as one rigid body, ``w2 = R w1`` with a constant ``R``; a hinge that moves
    adds ``d(alpha)/dt j2``. The residual of the best constant ``R`` therefore measures the relative
    rotation rate about the hinge.

    Attributes
    ----------
    rotation : ndarray, shape (3, 3)
        Best constant rotation with ``w2 ~ R w1`` (Wahba's problem, solved by SVD).
    rms_residual_rad_s : float
        RMS of ``|w2 - R w1|`` over all samples, rad/s.
    peak_relative_rate_rad_s : float
        99th percentile of the residual norm after a 0.2 s moving average, rad/s: about the peak joint
        rate, and near zero (noise averaged down) for a fixed joint.
    """

    rotation: np.ndarray
    rms_residual_rad_s: float
    peak_relative_rate_rad_s: float


def relative_motion(gyr1: np.ndarray, gyr2: np.ndarray, sampling_rate_hz: float) -> RelativeMotion:
    """Fit ``w2 = R w1`` with one constant rotation and report how much relative rotation remains.

    Parameters
    ----------
    gyr1, gyr2 : ndarray, shape (N, 3)
        Bias-corrected angular rates, rad/s.
    sampling_rate_hz : float
        Sampling rate, Hz.

    Returns
    -------
    RelativeMotion
    """
    b = gyr2.T @ gyr1
    u, _, vt = np.linalg.svd(b)
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    rotation = u @ np.diag([1.0, 1.0, d]) @ vt
    residual = np.linalg.norm(gyr2 - gyr1 @ rotation.T, axis=1)
    size = max(1, int(round(RELATIVE_RATE_WINDOW_S * sampling_rate_hz)))
    smooth = uniform_filter1d(residual, size=size, mode="nearest")
    return RelativeMotion(
        rotation=rotation,
        rms_residual_rad_s=float(np.sqrt(np.mean(residual**2))),
        peak_relative_rate_rad_s=float(np.percentile(smooth, RELATIVE_RATE_PERCENTILE)),
    )
