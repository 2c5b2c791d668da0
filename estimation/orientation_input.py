"""What the cross-check's sensor fusion (VQF) gets: the rates with glitches replaced, and its bias prior.

An orientation is the integral of the rates, so two things the estimator's own preprocessing copes
with leave lasting errors in it, and the cross-check's hinge residual would report them as the axis
wandering (``AxisEstimate.axis_wander_deg``):

- **A glitch**: one wrong sample. 20 rad/s for one sample at 40 Hz turns the orientation by 29 deg.
  Isolated spikes are found as the estimator finds them (:func:`estimation.preprocessing.despike`,
  with the default noise model's floor) and replaced by the mean of their neighbours, but only where
  the other IMU shows no spike within :data:`PAIRING_SAMPLES` samples. A knock on the mechanism shows
  in both IMUs at once (the joint couples them), and at low sampling rates it can be one or two
  samples long: it is motion, and removing it would turn the orientation by what it rotated. On the
  development recordings (40 Hz) an impact at 5.1 s is flagged in both IMUs of every rigid recording
  and kept; ten glitches of 20 rad/s or m/s^2 in every column are removed.
- **A bias no rest phase removed.** VQF estimates the bias during motion, but its prior allows
  0.5 deg/s and clips at 2 deg/s. When no bias was removed and VQF's estimate reached its clip in
  either IMU, both are fused again with the default noise model's bias as the prior
  (:attr:`estimation.NoiseModel.gyr_bias_rad_s`, 0.02 rad/s = 1.15 deg/s, as the std) and
  :data:`BIAS_CLIP_STDS` times it as the clip. A 0.05 rad/s bias per axis on the development
  recordings (no rest phases) made the wander up to 21 deg before; with the wider prior the RMS
  error over the six fell from 1.54 to 1.37 deg and its ratio to the reported std rose from 0.65
  to 0.82. The wider prior is not the default: where no bias reached the clip (the typical 0.02
  rad/s of a MEMS gyroscope) it let VQF's estimate follow soft-tissue motion and made cross-checks
  unavailable on simulated 14 s skin-mount trials. A ``vqf_params`` entry of the user's for either
  parameter is kept, and nothing is widened then.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from estimation.noise import NoiseModel
from estimation.preprocessing import despike

#: A spike of one IMU within this many samples of a spike of the other counts as motion and is kept.
PAIRING_SAMPLES = 2

#: VQF's bias clip, in standard deviations of the prior, when no bias was removed.
BIAS_CLIP_STDS = 4.0

#: VQF's bias estimate counts as clipped from this fraction of the clip on.
CLIP_REACHED = 0.99

#: VQF's default bias prior std and clip, deg/s (``VQFParams.biasSigmaInit``, ``biasClip``).
VQF_DEFAULT_BIAS_SIGMA_DEG_S = 0.5
VQF_DEFAULT_BIAS_CLIP_DEG_S = 2.0


def glitches(
    gyr: np.ndarray, acc: np.ndarray, sampling_rate_hz: float, noise: NoiseModel | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The isolated spikes of one IMU and the values that replace them.

    Parameters
    ----------
    gyr : ndarray, shape (N, 3)
        Angular rates, rad/s.
    acc : ndarray, shape (N, 3)
        Specific force, m/s^2.
    sampling_rate_hz : float
    noise : NoiseModel, optional
        Sets the despiker's noise floor (default: ``NoiseModel()``).

    Returns
    -------
    rows : ndarray of int, shape (K,)
        Sample of each replaced value, ascending.
    columns : ndarray of int, shape (K,)
        Its column of ``[gyr, acc]`` (0-2 rates, 3-5 specific force).
    values : ndarray, shape (K,)
        The replacing values (the mean of the two neighbours), in the column's unit.
    """
    noise = NoiseModel() if noise is None else noise
    signal = np.hstack([gyr, acc])
    floor = np.repeat([noise.gyr_noise_rad_s, noise.acc_noise_m_s2], 3)
    cleaned = despike(signal, sampling_rate_hz, floor)
    if cleaned is signal:
        empty = np.empty(0, dtype=np.intp)
        return empty, empty, np.empty(0)
    rows, columns = np.nonzero(cleaned != signal)
    return rows, columns, cleaned[rows, columns]


def unpaired(rows: np.ndarray, other_rows: np.ndarray, reach: int = PAIRING_SAMPLES) -> np.ndarray:
    """Which of ``rows`` lie more than ``reach`` samples from every one of ``other_rows`` (bool mask)."""
    if rows.size == 0 or other_rows.size == 0:
        return np.ones(rows.size, dtype=bool)
    other = np.unique(other_rows)
    after = np.searchsorted(other, rows)
    before = np.clip(after - 1, 0, other.size - 1)
    after = np.clip(after, 0, other.size - 1)
    nearest = np.minimum(np.abs(other[before] - rows), np.abs(other[after] - rows))
    return nearest > reach


def bias_clipped(vqf_bias_rad_s: np.ndarray, vqf_params: Mapping[str, Any]) -> bool:
    """Whether VQF's bias estimate (N, 3), rad/s, reached ``CLIP_REACHED`` of its clip anywhere."""
    clip = math.radians(float(vqf_params.get("biasClip", VQF_DEFAULT_BIAS_CLIP_DEG_S)))
    return bool(np.max(np.abs(vqf_bias_rad_s), initial=0.0) >= CLIP_REACHED * clip)


def widened_bias_prior(vqf_params: Mapping[str, Any], noise: NoiseModel | None = None) -> dict | None:
    """VQF's parameters with the bias prior of the noise model (module docstring); None if not wider.

    Parameters
    ----------
    vqf_params : mapping
        The user's ``OrientationOptions.vqf_params``; when it sets ``biasSigmaInit`` or ``biasClip``
        itself, nothing is widened (None).
    noise : NoiseModel, optional
        Its ``gyr_bias_rad_s`` is the wider prior's std (default: ``NoiseModel()``).

    Returns
    -------
    dict or None
        Parameters for ``vqf.offlineVQF`` (deg/s for the two bias entries, as VQF takes them); None
        when the user set the prior or the noise model's is not wider than VQF's default.
    """
    if "biasSigmaInit" in vqf_params or "biasClip" in vqf_params:
        return None
    noise = NoiseModel() if noise is None else noise
    sigma = max(VQF_DEFAULT_BIAS_SIGMA_DEG_S, math.degrees(noise.gyr_bias_rad_s))
    clip = BIAS_CLIP_STDS * sigma
    if clip <= VQF_DEFAULT_BIAS_CLIP_DEG_S:
        return None
    return {**vqf_params, "biasSigmaInit": sigma, "biasClip": clip}
