"""Rest detection, gyroscope bias removal and angular acceleration from sampled rates."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
from scipy.ndimage import binary_erosion

from estimation.exceptions import OptionsError
from estimation.trial import GRAVITY_M_S2, Trial

logger = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True, kw_only=True)
class RestDetectionOptions:
    """Thresholds that decide when both sensors are at rest.

    A window of ``window_s`` is at rest when, over it, both gyroscopes' per-axis
    standard deviations (root-sum-square over axes) stay below ``max_gyr_std_rad_s``, both
    accelerometers' below ``max_acc_std_m_s2``, both mean rates below ``max_rate_rad_s`` (which
    admits a constant bias) and both mean specific-force norms within ``max_gravity_error_m_s2`` of g.

    Parameters
    ----------
    window_s : float, default 0.5
        Window length, s.
    max_gyr_std_rad_s : float, default 0.03
        Largest gyroscope standard deviation in the window, rad/s.
    max_acc_std_m_s2 : float, default 0.2
        Largest accelerometer standard deviation in the window, m/s^2.
    max_rate_rad_s : float, default 0.2
        Largest mean angular rate in the window, rad/s (a bias larger than this is not removed).
    max_gravity_error_m_s2 : float, default 0.5
        Largest deviation of the mean specific-force norm from g, m/s^2.
    min_rest_s : float, default 1.0
        Least total rest time needed to estimate a bias, s.
    """

    window_s: float = 0.5
    max_gyr_std_rad_s: float = 0.03
    max_acc_std_m_s2: float = 0.2
    max_rate_rad_s: float = 0.2
    max_gravity_error_m_s2: float = 0.5
    min_rest_s: float = 1.0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise OptionsError(
                    f"RestDetectionOptions.{field.name} must be a finite number > 0; got {value!r}"
                )


def _block_stats(x: np.ndarray, size: int, n_blocks: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-block mean (n_blocks, 3) and root-sum-square of per-axis standard deviations (n_blocks,)."""
    blocks = np.ascontiguousarray(x[: n_blocks * size].T).reshape(3, n_blocks, size)
    mean = blocks.mean(axis=2)
    mean_sq = np.einsum("abk,abk->ab", blocks, blocks) / size
    spread = np.sqrt(np.maximum(mean_sq - mean * mean, 0.0).sum(axis=0))
    return mean.T, spread


def detect_rest(trial: Trial, options: RestDetectionOptions | None = None) -> np.ndarray:
    """Boolean mask (shape (N,)) of the samples where both sensors are at rest.

    The trial is cut into consecutive windows of ``window_s``; a window is at rest when both sensors
    meet every threshold of :class:`RestDetectionOptions` in it, and its samples count as rest only if
    the windows before and after it are at rest too (one window of erosion at both ends of each rest
    phase, so that the onset and end of motion do not enter the bias estimate). Samples after the last
    whole window are not at rest.

    Parameters
    ----------
    trial : Trial
    options : RestDetectionOptions, optional

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    options = options or RestDetectionOptions()
    size = max(3, int(round(options.window_s * trial.sampling_rate_hz)))
    n_blocks = trial.n_samples // size
    rest_blocks = np.ones(n_blocks, dtype=bool)
    for acc, gyr in ((trial.acc1, trial.gyr1), (trial.acc2, trial.gyr2)):
        gyr_mean, gyr_spread = _block_stats(gyr, size, n_blocks)
        acc_mean, acc_spread = _block_stats(acc, size, n_blocks)
        rest_blocks &= gyr_spread < options.max_gyr_std_rad_s
        rest_blocks &= acc_spread < options.max_acc_std_m_s2
        rest_blocks &= np.sqrt(np.einsum("ij,ij->i", gyr_mean, gyr_mean)) < options.max_rate_rad_s
        gravity = np.sqrt(np.einsum("ij,ij->i", acc_mean, acc_mean))
        rest_blocks &= np.abs(gravity - GRAVITY_M_S2) < options.max_gravity_error_m_s2
    eroded = binary_erosion(rest_blocks, structure=np.ones(3, dtype=bool), border_value=1)
    rest = np.zeros(trial.n_samples, dtype=bool)
    rest[: n_blocks * size] = np.repeat(eroded, size)
    return rest


def estimate_gyro_bias(
    trial: Trial, options: RestDetectionOptions | None = None
) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray]:
    """Gyroscope biases from the rest phases, rad/s.

    Parameters
    ----------
    trial : Trial
    options : RestDetectionOptions, optional

    Returns
    -------
    bias1, bias2 : ndarray, shape (3,), or None
        Mean gyroscope reading of each sensor over the rest samples; ``None`` when the trial holds less
        than ``options.min_rest_s`` of rest.
    rest : ndarray of bool, shape (N,)
        The rest mask used.
    """
    options = options or RestDetectionOptions()
    rest = detect_rest(trial, options)
    rest_s = rest.sum() / trial.sampling_rate_hz
    if rest_s < options.min_rest_s:
        logger.info(
            "%.2f s of rest found (< %.2f s): gyroscope bias not estimated", rest_s, options.min_rest_s
        )
        return None, None, rest
    bias1 = trial.gyr1[rest].mean(axis=0)
    bias2 = trial.gyr2[rest].mean(axis=0)
    logger.info("gyroscope bias from %.2f s of rest: %s, %s rad/s", rest_s, bias1, bias2)
    return bias1, bias2, rest


def angular_acceleration(gyr: np.ndarray, sampling_rate_hz: float) -> np.ndarray:
    """Angular acceleration by second-order central differences of sampled rates, rad/s^2 (N, 3)."""
    return np.gradient(gyr, 1.0 / sampling_rate_hz, axis=0)
