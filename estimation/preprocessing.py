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
    admits a constant bias), both mean specific-force norms within ``max_gravity_error_m_s2`` of g, and
    both mean specific-force directions within ``max_tilt_change_deg`` of the neighbouring windows'.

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
    max_tilt_change_deg : float, default 0.25
        Largest change of each window's mean specific-force direction against its neighbours', degrees:
        a slow rotation (which a constant rate would pass for a bias) turns gravity in the sensor frame.
    min_rest_s : float, default 1.0
        Least total rest time needed to estimate a bias, s.
    """

    window_s: float = 0.5
    max_gyr_std_rad_s: float = 0.03
    max_acc_std_m_s2: float = 0.2
    max_rate_rad_s: float = 0.2
    max_gravity_error_m_s2: float = 0.5
    max_tilt_change_deg: float = 0.25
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
        if n_blocks > 1:
            direction = acc_mean / np.maximum(gravity, np.finfo(float).tiny)[:, None]
            cosine = np.clip(np.einsum("ij,ij->i", direction[1:], direction[:-1]), -1.0, 1.0)
            turned = np.degrees(np.arccos(cosine)) > options.max_tilt_change_deg
            rest_blocks[1:] &= ~turned
            rest_blocks[:-1] &= ~turned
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


#: Order of the Butterworth low-pass applied forwards and backwards (zero phase).
LOWPASS_ORDER = 4

#: Band of the automatic cutoff, Hz: calibration motions of people and machines live below ~2 Hz,
#: resonances of soft mounts and skin at 5-15 Hz.
AUTO_CUTOFF_BAND_HZ = (3.0, 6.0)

#: The automatic cutoff is this many times the frequency below which 90 % of the rate power lies.
AUTO_CUTOFF_FACTOR = 4.0


def auto_cutoff_hz(gyr1: np.ndarray, gyr2: np.ndarray, sampling_rate_hz: float) -> float | None:
    """Cutoff of the zero-phase low-pass chosen from the data, Hz; None if filtering would not help.

    ``AUTO_CUTOFF_FACTOR`` times the frequency below which 90 % of the (mean-removed) angular-rate
    power lies (periodogram of the whole trial), clipped to ``AUTO_CUTOFF_BAND_HZ``: four times the
    motion's bandwidth keeps the motion (a 4th-order zero-phase Butterworth attenuates it by less than
    2e-5 in power) while removing high-frequency noise and mount resonances. None when the cutoff would
    lie above 0.4 times the sampling rate (nothing to remove).
    """
    from scipy.fft import next_fast_len, rfft, rfftfreq

    size = next_fast_len(gyr1.shape[0], real=True)
    spectrum = rfft(np.hstack([gyr1 - gyr1.mean(axis=0), gyr2 - gyr2.mean(axis=0)]), n=size, axis=0)
    power = (spectrum.real**2 + spectrum.imag**2).sum(axis=1)
    freqs = rfftfreq(size, d=1.0 / sampling_rate_hz)
    cumulative = np.cumsum(power) / max(power.sum(), np.finfo(float).tiny)
    f90 = float(freqs[min(np.searchsorted(cumulative, 0.9), freqs.size - 1)])
    cutoff = float(np.clip(AUTO_CUTOFF_FACTOR * f90, *AUTO_CUTOFF_BAND_HZ))
    if cutoff >= 0.4 * sampling_rate_hz:
        return None
    return cutoff


def lowpass(signal: np.ndarray, cutoff_hz: float, sampling_rate_hz: float) -> np.ndarray:
    """Zero-phase Butterworth low-pass (order ``LOWPASS_ORDER``, forwards and backwards), shape kept.

    Parameters
    ----------
    signal : ndarray, shape (N, k)
        Samples in rows (any number of columns).
    cutoff_hz : float
        -3 dB frequency of one pass, Hz (below the Nyquist frequency).
    sampling_rate_hz : float
    """
    from scipy.signal import butter, sosfiltfilt

    sos = butter(LOWPASS_ORDER, cutoff_hz, fs=sampling_rate_hz, output="sos")
    return sosfiltfilt(sos, signal, axis=0)


def lowpass_noise_fraction(cutoff_hz: float, sampling_rate_hz: float) -> float:
    """Fraction of white-noise variance passing :func:`lowpass`: ``2 B / fs``, ``B`` the noise bandwidth."""
    from scipy.signal import butter, sosfreqz

    sos = butter(LOWPASS_ORDER, cutoff_hz, fs=sampling_rate_hz, output="sos")
    freqs, response = sosfreqz(sos, worN=8192, fs=sampling_rate_hz)
    gain = np.abs(response) ** 4
    bandwidth = float(np.trapezoid(gain, freqs))
    return min(1.0, 2.0 * bandwidth / sampling_rate_hz)


#: Window of the local spread of the despiker, s, and its threshold in local mean absolute deviations.
DESPIKE_WINDOW_S = 0.2
DESPIKE_THRESHOLD = 8.0


#: Most despiking passes (neighbouring spikes hide each other from a single pass).
DESPIKE_PASSES = 3


def despike(signal: np.ndarray, sampling_rate_hz: float, noise_std: float) -> np.ndarray:
    """Replace isolated spikes (:func:`despike_once`, repeated up to ``DESPIKE_PASSES`` times).

    Parameters
    ----------
    signal : ndarray, shape (N, 3)
    sampling_rate_hz : float
    noise_std : float
        White-noise standard deviation of the signal (its unit).

    Returns
    -------
    ndarray, shape (N, 3)
    """
    total = 0
    for _ in range(DESPIKE_PASSES):
        signal, found = despike_once(signal, sampling_rate_hz, noise_std)
        total += found
        if not found:
            break
    if total:
        logger.debug("despiking replaced %d values", total)
    return signal


def despike_once(signal: np.ndarray, sampling_rate_hz: float, noise_std: float) -> tuple[np.ndarray, int]:
    """Replace isolated spikes by the mean of their neighbours, before any low-pass.

    A sample is a spike when its second difference ``x_k - (x_{k-1} + x_{k+1}) / 2`` exceeds
    ``DESPIKE_THRESHOLD`` times the larger of a local robust mean absolute second difference (from the
    medians of ``DESPIKE_WINDOW_S`` blocks and their neighbours, so it follows the motion's own
    curvature and ignores the spikes) and the white noise's ``sqrt(1.5) * 0.8 * noise_std``, and is the
    largest of its neighbours. A low-pass would otherwise smear each spike over its neighbours, where no
    robust loss can find it again. O(N).

    Parameters
    ----------
    signal : ndarray, shape (N, 3)
    sampling_rate_hz : float
    noise_std : float
        White-noise standard deviation of the signal (its unit).

    Returns
    -------
    cleaned : ndarray, shape (N, 3)
    n_spikes : int
        Number of replaced values.
    """
    if signal.shape[0] < 5:
        return signal, 0
    neighbours = 0.5 * (signal[:-2] + signal[2:])
    second = np.abs(signal[1:-1] - neighbours)
    size = 2 * max(1, int(round(DESPIKE_WINDOW_S * sampling_rate_hz / 2.0))) + 1
    n = second.shape[0]
    n_blocks = -(-n // size)
    padded = np.concatenate([second, np.repeat(second[-1:], n_blocks * size - n, axis=0)])
    # Blocks along the last, contiguous axis and an odd block length: np.partition finds each median
    # several times faster than np.median.
    blocks = np.ascontiguousarray(np.moveaxis(padded.reshape(n_blocks, size, -1), 1, 2))
    block_median = np.partition(blocks, size // 2, axis=-1)[..., size // 2]
    # The larger of each block's median and its neighbours' follows the motion's changing curvature.
    neighbourhood = np.maximum(
        block_median, np.maximum(np.roll(block_median, 1, 0), np.roll(block_median, -1, 0))
    )
    local = np.repeat(neighbourhood, size, axis=0)[:n] / 0.6745 * np.sqrt(2.0 / np.pi)
    floor = np.sqrt(1.5) * np.sqrt(2.0 / np.pi) * noise_std
    spikes = second > DESPIKE_THRESHOLD * np.maximum(local, floor)
    # A spike of height A leaves A/2 in its neighbours' second differences: keep only local maxima.
    peak = np.ones_like(spikes)
    peak[1:] &= second[1:] >= second[:-1]
    peak[:-1] &= second[:-1] >= second[1:]
    spikes &= peak
    if not spikes.any():
        return signal, 0
    cleaned = np.array(signal)
    cleaned[1:-1] = np.where(spikes, neighbours, signal[1:-1])
    return cleaned, int(spikes.sum())
