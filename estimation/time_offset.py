"""A clock offset between the two IMUs, found from the gyroscope constraint and removed by shifting.

The constraints compare the two IMUs sample by sample, so their samples must be taken at the same
time. IMUs on separate loggers or radio links are often offset by tens of milliseconds; one sample at
40 Hz (25 ms) moved the axes of the development recordings by up to 3.8 deg, three samples by up to
8 deg.

The offset is found at the estimated axes: the gyroscope cost (THEORY.md section 2, each sample's
squared residual over its variance at the unshifted pairing) is evaluated with IMU 2's samples
shifted by ``s = -S .. S`` whole samples against IMU 1's (``S`` covers :data:`MAX_TIME_OFFSET_S`),
as four cross-correlations by FFT. A shift counts when it lowers that cost to
:data:`OFFSET_COST_RATIO` of the unshifted one or less: a clock offset makes the cost rise steeply on
both sides of it (100-700 times within three samples on the rigid development recordings), while a
soft mount, which lags its segment a little, lowers it by 10-40 % at most at a shift of one sample.
The offset quoted is the vertex of a parabola through the best shift and its neighbours; the
correction shifts by the whole samples only, so a recording is compared at most half a sample apart.
A shift that lowers the cost to :data:`SUSPECT_COST_RATIO` but not to half is only mentioned in the
reasons: one sample of offset at 100 Hz on simulated rigid ``random_3d`` lowers it to 0.77 and moves
the axes by 0.2-0.8 deg, but the foam development recording of the ``rx`` joint, without an offset,
lowers it to 0.89 at one sample.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import fft as sp_fft

from estimation.geometry import cross
from estimation.trial import Trial

#: Largest clock offset searched for, s.
MAX_TIME_OFFSET_S = 0.2

#: A shift counts as a clock offset, and is applied, when it lowers the gyroscope cost to this
#: fraction or less.
OFFSET_COST_RATIO = 0.5

#: A shift that lowers the cost to this fraction or less (but not to ``OFFSET_COST_RATIO``) is only
#: mentioned in the reasons: a clock offset of about one sample, or a soft mount's lag.
SUSPECT_COST_RATIO = 0.8


@dataclasses.dataclass(frozen=True)
class TimeOffset:
    """A clock offset between the two IMUs.

    Attributes
    ----------
    shift_samples : int
        IMU 2's sample ``k + shift_samples`` belongs with IMU 1's sample ``k`` (positive: IMU 2's
        samples lag).
    offset_s : float
        The offset to a fraction of a sample (parabola vertex), s; positive when IMU 2 lags.
    cost_ratio : float
        Gyroscope cost at the best whole shift over the cost unshifted.
    """

    shift_samples: int
    offset_s: float
    cost_ratio: float

    @property
    def corrected(self) -> bool:
        """Whether the shift is applied (``cost_ratio <= OFFSET_COST_RATIO``) or only mentioned."""
        return self.cost_ratio <= OFFSET_COST_RATIO


def shift_costs(
    gyr1: np.ndarray,
    gyr2: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    gyr_noise_rad_s: float,
    max_shift: int,
) -> np.ndarray:
    """Mean normalised gyroscope cost with IMU 2 shifted by ``-max_shift .. max_shift`` samples.

    Parameters
    ----------
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rates with the biases removed, rad/s.
    j1, j2 : ndarray, shape (3,)
        Unit axes in each sensor's frame.
    gyr_noise_rad_s : float
        White-noise std of each rate component, rad/s (sets the variances, THEORY.md section 3:
        ``4 s^2 (|P1 w1|^2 + |P2 w2|^2)`` at the unshifted pairing).
    max_shift : int

    Returns
    -------
    ndarray, shape (2 max_shift + 1,)
        Entry ``max_shift + s``: the mean over the overlapping samples of
        ``(|w1_k x j1|^2 - |w2_(k+s) x j2|^2)^2 / v_k``.
    """
    a = np.einsum("ij,ij->i", cross(gyr1, j1), cross(gyr1, j1))
    b = np.einsum("ij,ij->i", cross(gyr2, j2), cross(gyr2, j2))
    weight = 1.0 / (4.0 * gyr_noise_rad_s**2 * (a + b) + 4.0 * gyr_noise_rad_s**4)
    n = a.size
    length = sp_fft.next_fast_len(n + max_shift + 1, real=True)

    def correlate(first: np.ndarray, second: np.ndarray) -> np.ndarray:
        # sum_k first[k] second[k + s] for s = -max_shift .. max_shift
        full = sp_fft.irfft(np.conj(sp_fft.rfft(first, length)) * sp_fft.rfft(second, length), length)
        return np.concatenate([full[length - max_shift :], full[: max_shift + 1]])

    ones = np.ones(n)
    total = correlate(weight * a * a, ones) - 2.0 * correlate(weight * a, b) + correlate(weight, b * b)
    pairs = correlate(ones, ones)
    # The expanded square cancels to about 1e-15 of its terms; a sum of squares is not negative.
    return np.maximum(total, 0.0) / np.maximum(pairs, 1.0)


def find_time_offset(
    gyr1: np.ndarray,
    gyr2: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    gyr_noise_rad_s: float,
    sampling_rate_hz: float,
) -> TimeOffset | None:
    """The clock offset the gyroscope constraint shows at the axes (module docstring); None if none.

    A shift that lowers the cost to ``SUSPECT_COST_RATIO`` but not to ``OFFSET_COST_RATIO`` is
    returned too, with ``corrected`` False.

    Parameters are those of :func:`shift_costs`, with the sampling rate in Hz.
    """
    max_shift = min(int(math.ceil(MAX_TIME_OFFSET_S * sampling_rate_hz)), max(0, gyr1.shape[0] // 4))
    if max_shift < 1:
        return None
    costs = shift_costs(gyr1, gyr2, j1, j2, gyr_noise_rad_s, max_shift)
    best = int(np.argmin(costs))
    ratio = float(costs[best] / costs[max_shift]) if costs[max_shift] > 0.0 else 1.0
    if best == max_shift or not ratio <= SUSPECT_COST_RATIO:
        return None
    vertex = 0.0
    if 0 < best < costs.size - 1:
        left, mid, right = costs[best - 1], costs[best], costs[best + 1]
        curvature = left - 2.0 * mid + right
        vertex = 0.5 * (left - right) / curvature if curvature > 0.0 else 0.0
    shift = best - max_shift
    return TimeOffset(shift_samples=shift, offset_s=(shift + vertex) / sampling_rate_hz, cost_ratio=ratio)


def shifted_trial(trial: Trial, shift_samples: int) -> Trial:
    """The trial with IMU 2's samples moved by ``shift_samples`` against IMU 1's (both trimmed).

    IMU 1's sample ``k`` is paired with IMU 2's sample ``k + shift_samples``; the samples without a
    partner are dropped, and the time stamps are IMU 1's.
    """
    if shift_samples == 0:
        return trial
    n = trial.n_samples
    s = abs(int(shift_samples))
    first, second = (slice(0, n - s), slice(s, n)) if shift_samples > 0 else (slice(s, n), slice(0, n - s))
    return trial.segment(first.start, first.stop).replace(acc2=trial.acc2[second], gyr2=trial.gyr2[second])
