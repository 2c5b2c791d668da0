"""Rest detection, gyroscope bias removal, despiking and angular acceleration from sampled rates."""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
from scipy.ndimage import binary_erosion
from scipy.special import chdtri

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
        Window length, s; windows start every half window.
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
    min_interior_phase_s : float, default 1.5
        Least rest time of a phase between two motions (one that touches neither end of the trial), s;
        a shorter pause is often a slow common rotation that passes every threshold (a rotation about
        the vertical turns no specific force): on simulated sequential motions 13 of 15 interior
        phases of 0.5-1 s were off by 5-200 times their noise, while holds of 1.5 s and longer were
        clean but one. Phases at the trial's ends count from one window.
    """

    window_s: float = 0.5
    max_gyr_std_rad_s: float = 0.03
    max_acc_std_m_s2: float = 0.2
    max_rate_rad_s: float = 0.2
    max_gravity_error_m_s2: float = 0.5
    max_tilt_change_deg: float = 0.25
    min_rest_s: float = 1.0
    min_interior_phase_s: float = 1.5

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise OptionsError(
                    f"RestDetectionOptions.{field.name} must be a finite number > 0; got {value!r}"
                )


@dataclasses.dataclass(frozen=True)
class _RestGrid:
    """Rest flags of a trial on a grid of half windows (``hop`` samples each).

    Windows of ``2 hop`` samples start at every half window: window ``k`` covers half windows ``k`` and
    ``k + 1``. ``kept`` (n_windows,) marks the windows where both sensors are still after the tilt guard
    and the erosion, ``each`` (n_windows, 2) those where each sensor on its own is; ``half_mean``
    (n_half, 12) holds the mean of every half window and ``variance`` (n_windows, 12) every window's
    own variance.
    """

    hop: int
    kept: np.ndarray
    each: np.ndarray
    half_mean: np.ndarray
    variance: np.ndarray

    def half_flags(self, windows: np.ndarray) -> np.ndarray:
        """Half windows covered by any of the flagged windows (n_half,)."""
        flags = np.zeros(self.half_mean.shape[0], dtype=bool)
        flags[:-1] |= windows
        flags[1:] |= windows
        return flags

    def sample_mask(self, halves: np.ndarray, n_samples: int) -> np.ndarray:
        """Per-sample mask of flagged half windows (from :meth:`half_flags`).

        Samples after the last whole half window are False.
        """
        mask = np.zeros(n_samples, dtype=bool)
        mask[: halves.size * self.hop] = np.repeat(halves, self.hop)
        return mask


def _rest_grid(stacked: np.ndarray, sampling_rate_hz: float, options: RestDetectionOptions) -> _RestGrid:
    """Rest windows of stacked signals ``[gyr1, gyr2, acc1, acc2]`` (N, 12), every half window.

    Each window of ``window_s`` is tested on the thresholds; the tilt guard compares each window's mean
    specific-force direction with that of the window one window length later (the next one that does
    not overlap it) and clears both and the one between when it turned; the erosion then clears every
    window whose neighbour half a window earlier or later is not still, and drops the phases between
    two motions shorter than ``min_interior_phase_s``. Rest samples (the union of the windows left)
    thus stop a quarter to half a window before a detected motion (more where it tilts the sensors).
    """
    hop = max(2, int(round(0.5 * options.window_s * sampling_rate_hz)))
    n_half = stacked.shape[0] // hop
    if n_half < 2:
        empty = np.zeros(0, dtype=bool)
        return _RestGrid(hop, empty, np.zeros((0, 2), dtype=bool), np.zeros((n_half, 12)), np.zeros((0, 12)))
    halves = stacked[: n_half * hop].reshape(n_half, hop, 12)
    # Half-window sums as a batched product with a row of ones (several times faster than a reduction
    # over the middle axis), sums of squares by einsum; a window is two neighbouring halves.
    sums = (np.ones((1, hop)) @ halves)[:, 0, :]
    squares = np.einsum("bkc,bkc->bc", halves, halves)
    size = 2 * hop
    mean = (sums[:-1] + sums[1:]) / size
    variance = np.maximum((squares[:-1] + squares[1:]) / size - mean * mean, 0.0)
    n_windows = mean.shape[0]
    spread = np.sqrt(variance.reshape(n_windows, 4, 3).sum(axis=2))
    norms = np.sqrt(np.einsum("bsa,bsa->bs", mean.reshape(n_windows, 4, 3), mean.reshape(n_windows, 4, 3)))
    # Each sensor on its own: its rates and specific force steady, rates small, |a| near g, no tilt.
    still = spread[:, :2] < options.max_gyr_std_rad_s
    still &= spread[:, 2:] < options.max_acc_std_m_s2
    still &= norms[:, :2] < options.max_rate_rad_s
    still &= np.abs(norms[:, 2:] - GRAVITY_M_S2) < options.max_gravity_error_m_s2
    if n_windows > 2:
        for k in (2, 3):
            direction = mean[:, 3 * k : 3 * k + 3] / np.maximum(norms[:, k], np.finfo(float).tiny)[:, None]
            cosine = np.clip(np.einsum("ij,ij->i", direction[2:], direction[:-2]), -1.0, 1.0)
            turned = np.degrees(np.arccos(cosine)) > options.max_tilt_change_deg
            for shift in (0, 1, 2):
                still[shift : n_windows - 2 + shift, k - 2] &= ~turned
    # A run of r windows covers r + 1 half windows.
    shortest = int(math.ceil(options.min_interior_phase_s * sampling_rate_hz / hop)) - 1

    def eroded(flags: np.ndarray) -> np.ndarray:
        return _long_runs(binary_erosion(flags, structure=np.ones(3, dtype=bool), border_value=1), shortest)

    kept = eroded(still[:, 0] & still[:, 1])
    each = np.column_stack([eroded(still[:, 0]), eroded(still[:, 1])])
    return _RestGrid(hop, kept, each, sums / hop, variance)


def _long_runs(flags: np.ndarray, shortest: int) -> np.ndarray:
    """``flags`` without the runs of fewer than ``shortest`` windows that touch neither end."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], flags.astype(np.int8), [0]])))
    out = flags.copy()
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        if stop - start < shortest and start > 0 and stop < flags.size:
            out[start:stop] = False
    return out


def detect_rest(trial: Trial, options: RestDetectionOptions | None = None) -> np.ndarray:
    """Boolean mask (shape (N,)) of the samples where both sensors are at rest.

    Windows of ``window_s`` start every half window; a window is at rest when both sensors meet every
    threshold of :class:`RestDetectionOptions` in it and its mean specific-force direction matches that
    of the windows one window length before and after it; it counts only if the windows half a window
    before and after it are at rest too (erosion, so that the onset and end of motion do not enter the
    bias estimate). The rest samples are those of the windows left: they stop a quarter to half a
    window before a detected motion (more where the motion tilts the sensors), so a rest of twice
    ``window_s`` at an end of the trial keeps about half its samples. A phase between two motions
    counts only with ``min_interior_phase_s`` of rest. Samples after the last whole half window are
    not at rest.

    Parameters
    ----------
    trial : Trial
    options : RestDetectionOptions, optional

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    options = options or RestDetectionOptions()
    grid = _rest_grid(trial.stacked_signals, trial.sampling_rate_hz, options)
    return grid.sample_mask(grid.half_flags(grid.kept), trial.n_samples)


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
        Mean gyroscope reading of each sensor over the rest samples (:func:`detect_rest`), or, without
        ``options.min_rest_s`` of them, over the windows where that sensor on its own is still
        (:func:`rest_gyro_bias`); ``None`` when neither gives enough.
    rest : ndarray of bool, shape (N,)
        The rest mask used.
    """
    bias = rest_gyro_bias(trial, options)
    return bias.bias1, bias.bias2, bias.rest


#: A change of the bias between rest phases counts only at this false-alarm probability (over 6 axes).
DRIFT_FALSE_ALARM = 1e-3

_TINY = np.finfo(float).tiny


@dataclasses.dataclass(frozen=True)
class RestBias:
    """Gyroscope biases from the rest phases, and whether they changed between phases.

    Attributes
    ----------
    bias1, bias2 : ndarray, shape (3,), or None
        Mean reading of each gyroscope over all rest samples, rad/s (None: too little rest).
    rest : ndarray of bool, shape (N,)
        The rest mask.
    rest_s : float
        Rest time, s.
    phase_time_s : ndarray, shape (P,)
        Mid-time of each rest phase (a run of eroded rest windows), s.
    phase_mean : ndarray, shape (P, 6)
        Mean reading of each phase, ``[gyr1, gyr2]``, rad/s.
    phase_samples : ndarray, shape (P,)
        Samples in each phase.
    noise_var : ndarray, shape (6,)
        Variance of one rest sample per gyroscope axis (the windows' own variances), rad^2/s^2.
    drifting : bool
        The phase means differ beyond their noise: on some axis ``Q = sum_p n_p (m_p - m)^2 / s^2``
        exceeds the chi-square quantile with ``P - 1`` degrees of freedom at
        ``DRIFT_FALSE_ALARM / 6``.
    sensor_rest_samples : ndarray, shape (2,), or None
        Set when no phase had both sensors still and each bias comes from the (eroded) windows where
        its own sensor was still, as in sequential motions: the samples behind each bias. None
        otherwise (the biases come from the common rest phases).
    sensor_phase_samples : ndarray, shape (2,), or None
        For such biases when they drift: the samples of each gyroscope's smallest still phase. The
        phases are then the union of both sensors' still phases (``phase_mean`` holds each bias
        interpolated through its own phases at their times, ``phase_samples`` zeros).
    """

    bias1: np.ndarray | None
    bias2: np.ndarray | None
    rest: np.ndarray
    rest_s: float
    phase_time_s: np.ndarray
    phase_mean: np.ndarray
    phase_samples: np.ndarray
    noise_var: np.ndarray
    drifting: bool
    sensor_rest_samples: np.ndarray | None = None
    sensor_phase_samples: np.ndarray | None = None

    def bias_at(self, time_s: np.ndarray) -> np.ndarray:
        """The bias to remove at the given times, (K, 6) rad/s.

        Piecewise linear through the phase means when ``drifting`` (constant before the first and after
        the last phase), else the pooled mean.
        """
        time_s = np.asarray(time_s, dtype=np.float64)
        if not self.drifting:
            return np.broadcast_to(np.concatenate([self.bias1, self.bias2]), (time_s.size, 6))
        return np.column_stack([np.interp(time_s, self.phase_time_s, m) for m in self.phase_mean.T])

    def bias_rate_at(self, time_s: np.ndarray) -> np.ndarray:
        """Time derivative of :meth:`bias_at`, (K, 6) rad/s^2 (zeros unless ``drifting``)."""
        time_s = np.asarray(time_s, dtype=np.float64)
        out = np.zeros((time_s.size, 6))
        if self.drifting:
            slopes = np.diff(self.phase_mean, axis=0) / np.diff(self.phase_time_s)[:, None]
            segment = np.searchsorted(self.phase_time_s, time_s, side="right") - 1
            inside = (segment >= 0) & (segment < slopes.shape[0])
            out[inside] = slopes[segment[inside]]
        return out

    @property
    def change_rad_s(self) -> np.ndarray:
        """Last phase mean minus the first, ``[gyr1, gyr2]`` (6,), rad/s (zeros unless ``drifting``)."""
        if not self.drifting:
            return np.zeros(6)
        return self.phase_mean[-1] - self.phase_mean[0]


def rest_gyro_bias(trial: Trial, options: RestDetectionOptions | None = None) -> RestBias:
    """Gyroscope biases from the rest phases, with a test for a change between separate phases.

    Rest phases have both sensors still. Without ``min_rest_s`` of them, each gyroscope's bias comes
    from the windows where its own sensor is still (the same thresholds, that sensor's signals only),
    if each sensor has ``min_rest_s`` of those (``RestBias.sensor_rest_samples``): in a sequential
    motion one segment is held still while the other moves.

    Each rest phase (a run of eroded rest windows) gives its own mean reading ``m_p`` from ``n_p``
    samples; the pooled bias is ``m = sum n_p m_p / sum n_p``. Under a constant bias
    ``Q = sum_p n_p (m_p - m)^2 / s^2`` is chi-square with ``P - 1`` degrees of freedom (``s^2`` the
    mean within-window variance); a ``Q`` beyond its quantile at ``DRIFT_FALSE_ALARM / 6`` on any axis
    marks the bias as drifting, and :meth:`RestBias.bias_at` then interpolates it linearly between the
    phases.
    """
    options = options or RestDetectionOptions()
    grid = _rest_grid(trial.stacked_signals, trial.sampling_rate_hz, options)
    hop, rate = grid.hop, trial.sampling_rate_hz
    halves = grid.half_flags(grid.kept)
    rest = grid.sample_mask(halves, trial.n_samples)
    rest_s = float(halves.sum() * hop / rate)
    empty = np.zeros(0)
    if rest_s < options.min_rest_s:
        # No phase with both still: each gyroscope's bias from the windows where its own sensor is
        # still (sequential motions: one segment held while the other moves), if each has enough.
        own = [grid.half_flags(grid.each[:, i]) for i in (0, 1)]
        samples = np.array([flags.sum() * hop for flags in own], dtype=float)
        if np.all(samples / rate >= options.min_rest_s):
            return _sensor_rest_bias(grid, own, samples, rest, rest_s, trial)
        logger.info(
            "%.2f s of rest found (< %.2f s): gyroscope bias not estimated", rest_s, options.min_rest_s
        )
        return RestBias(None, None, rest, rest_s, empty, np.zeros((0, 6)), empty, np.zeros(6), False)
    # Every half window has the same length: the mean over rest samples is the mean of their means.
    mean = grid.half_mean[:, :6]
    bias = mean[halves].mean(axis=0)
    phase_mean, phase_samples, phase_time = _phases(halves, mean, hop, trial.time_s)
    noise_var = np.maximum(grid.variance[grid.kept, :6].mean(axis=0), _TINY)
    drifting = _drifting(phase_mean, phase_samples, bias, noise_var, 6)
    logger.info(
        "gyroscope bias from %.2f s of rest in %d phase(s)%s: %s, %s rad/s",
        rest_s, phase_time.size, " (drifting: interpolated between phases)" if drifting else "", bias[:3],
        bias[3:],
    )  # fmt: skip
    return RestBias(
        bias[:3], bias[3:], rest, rest_s, phase_time, phase_mean, phase_samples, noise_var, drifting
    )


def _phases(
    halves: np.ndarray, mean: np.ndarray, hop: int, time_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per phase (a run of flagged half windows): its mean (P, C), samples (P,) and mid-time (P,), s.

    ``mean`` holds every half window's mean (n_half, C); the mid-time is the time stamps linearly
    interpolated at the fractional sample index of the phase's mean half-window centre.
    """
    phase, n_phases = _phase_labels(halves)
    counts = np.bincount(phase, minlength=n_phases).astype(float)
    columns = range(mean.shape[1])
    phase_mean = np.stack([np.bincount(phase, mean[halves, k], n_phases) for k in columns], axis=1)
    phase_mean /= counts[:, None]
    centre = (np.flatnonzero(halves) + 0.5) * hop  # half-window centres in samples
    index = np.bincount(phase, centre, n_phases) / counts
    below = np.minimum(index.astype(np.intp), time_s.size - 2)
    phase_time = time_s[below] + (index - below) * (time_s[below + 1] - time_s[below])
    return phase_mean, counts * hop, phase_time


def _phase_labels(halves: np.ndarray) -> tuple[np.ndarray, int]:
    """The phase (run of flagged half windows) of each flagged half window, 0-based, and their number."""
    onsets = np.diff(np.concatenate([[0], halves.astype(np.int8)])) == 1
    return np.cumsum(onsets)[halves] - 1, int(onsets.sum())


def _drifting(
    phase_mean: np.ndarray, phase_samples: np.ndarray, bias: np.ndarray, noise_var: np.ndarray, n_axes: int
) -> bool:
    """The chi-square test of :func:`rest_gyro_bias` on the phase means of ``n_axes`` axes in all."""
    n_phases = phase_mean.shape[0]
    if n_phases < 2:
        return False
    q = phase_samples @ (phase_mean - bias) ** 2 / noise_var
    return bool(np.any(q > chdtri(n_phases - 1, DRIFT_FALSE_ALARM / n_axes)))


def _within_phase_variance(halves: np.ndarray, mean: np.ndarray, phase_mean: np.ndarray) -> np.ndarray:
    """Variance of the flagged half windows' means about their phase's mean, per column (C,).

    Pooled over the phases with ``n_halves - P`` degrees of freedom (at least one).
    """
    phase, _ = _phase_labels(halves)
    residual = mean[halves] - phase_mean[phase]
    dof = max(residual.shape[0] - phase_mean.shape[0], 1)
    return np.maximum((residual * residual).sum(axis=0) / dof, _TINY)


def _sensor_rest_bias(
    grid: _RestGrid, own: list[np.ndarray], samples: np.ndarray, rest: np.ndarray, rest_s: float, trial: Trial
) -> RestBias:
    """Each gyroscope's bias from the half windows where its own sensor is still (``own``).

    The phases of each sensor get the drift test of the common rest phases (over the six axes of
    both sensors), with one difference: the variance of a phase mean comes from the scatter of the
    half-window means within the phases, not from white noise. A held segment moves a little (a
    slow tilt below the thresholds, tremor), and with white noise alone 2 of 64 constant-bias
    sequential trials without rest were taken for drifting (Q up to 144); measured this way none were
    (Q at most 8.3), while biases ramping by up to 0.01 rad/s gave Q of 38 and more. When either
    drifts, both biases are interpolated through their own phase means, evaluated at the union of
    the two sensors' phase times (piecewise linear through all of them: the same functions, on one
    set of knots).
    """
    hop, time_s = grid.hop, trial.time_s
    biases, phases, variances = [], [], []
    drifting = False
    for i, flags in enumerate(own):
        mean = grid.half_mean[:, 3 * i : 3 * i + 3]
        biases.append(mean[flags].mean(axis=0))
        phase_mean, phase_samples, phase_time = _phases(flags, mean, hop, time_s)
        phases.append((phase_mean, phase_samples, phase_time))
        variances.append(np.maximum(grid.variance[grid.each[:, i], 3 * i : 3 * i + 3].mean(axis=0), _TINY))
        # Q with the phase means' variance measured: (half-window scatter) / (half windows), i.e. the
        # white-noise form with the per-sample variance hop times the half-window means' variance.
        scatter = _within_phase_variance(flags, mean, phase_mean)
        drifting |= _drifting(phase_mean, phase_samples, biases[-1], hop * scatter, 6)
    noise_var = np.concatenate(variances)
    logger.info(
        "no common rest; gyroscope biases from each sensor's own still time (%.2f s, %.2f s)%s: "
        "%s, %s rad/s",
        samples[0] / trial.sampling_rate_hz, samples[1] / trial.sampling_rate_hz,
        " (drifting: interpolated between each sensor's still phases)" if drifting else "", *biases,
    )  # fmt: skip
    if not drifting:
        empty = np.zeros(0)
        return RestBias(
            biases[0], biases[1], rest, rest_s, empty, np.zeros((0, 6)), empty, noise_var, False,
            sensor_rest_samples=samples,
        )  # fmt: skip
    knots = np.unique(np.concatenate([t for _, _, t in phases]))
    knot_mean = np.column_stack([np.interp(knots, t, m[:, k]) for m, _, t in phases for k in range(3)])
    smallest = np.array([float(n.min()) for _, n, _ in phases])
    return RestBias(
        biases[0], biases[1], rest, rest_s, knots, knot_mean, np.zeros(knots.size), noise_var, True,
        sensor_rest_samples=samples, sensor_phase_samples=smallest,
    )  # fmt: skip


def angular_acceleration(gyr: np.ndarray, sampling_rate_hz: float) -> np.ndarray:
    """Angular acceleration by second-order central differences of sampled rates, rad/s^2 (N, 3)."""
    return np.gradient(gyr, 1.0 / sampling_rate_hz, axis=0)


#: Window of the local spread of the despiker, s, and its threshold in local mean absolute deviations.
DESPIKE_WINDOW_S = 0.2
DESPIKE_THRESHOLD = 8.0


#: Most despiking passes (neighbouring spikes hide each other from a single pass).
DESPIKE_PASSES = 3


def despike(signal: np.ndarray, sampling_rate_hz: float, noise_std: float | np.ndarray) -> np.ndarray:
    """Replace isolated spikes (:func:`despike_once`, repeated up to ``DESPIKE_PASSES`` times).

    Parameters
    ----------
    signal : ndarray, shape (N, C)
        Samples in rows, any number of columns.
    sampling_rate_hz : float
    noise_std : float or ndarray, shape (C,)
        White-noise standard deviation of each column (its unit).

    Returns
    -------
    ndarray, shape (N, C)
        ``signal`` itself when it holds no spike, otherwise a cleaned copy.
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


def despike_once(
    signal: np.ndarray, sampling_rate_hz: float, noise_std: float | np.ndarray
) -> tuple[np.ndarray, int]:
    """Replace isolated spikes by the mean of their neighbours, before any low-pass.

    A sample is a spike when its second difference ``x_k - (x_{k-1} + x_{k+1}) / 2`` exceeds
    ``DESPIKE_THRESHOLD`` times the larger of a local robust mean absolute second difference (from the
    medians of ``DESPIKE_WINDOW_S`` blocks and their neighbours, so it follows the motion's own
    curvature and ignores the spikes) and the white noise's ``sqrt(1.5) * 0.8 * noise_std``, and is the
    largest of its neighbours. A low-pass would otherwise smear each spike over its neighbours, where no
    robust loss can find it again. O(N); the block medians are only computed around samples above the
    noise threshold, which smooth motion rarely reaches.

    Parameters
    ----------
    signal : ndarray, shape (N, C)
    sampling_rate_hz : float
    noise_std : float or ndarray, shape (C,)
        White-noise standard deviation of each column (its unit).

    Returns
    -------
    cleaned : ndarray, shape (N, C)
    n_spikes : int
        Number of replaced values.
    """
    if signal.shape[0] < 5:
        return signal, 0
    floor = DESPIKE_THRESHOLD * np.sqrt(1.5) * np.sqrt(2.0 / np.pi) * np.asarray(noise_std, dtype=np.float64)
    floor = np.broadcast_to(floor, (signal.shape[1],))
    # Every spike exceeds the noise threshold; without such samples there is nothing to do.
    rows, cols = _above_noise(signal, floor)
    if rows.size == 0:
        return signal, 0
    size = 2 * max(1, int(round(DESPIKE_WINDOW_S * sampling_rate_hz / 2.0))) + 1
    n = signal.shape[0] - 2
    n_blocks = -(-n // size)
    # The larger of each block's median and its neighbours' follows the motion's changing curvature;
    # only the blocks next to a candidate are needed.
    blocks = np.unique(np.concatenate([rows // size + d for d in (-1, 0, 1)]) % n_blocks)
    window = np.minimum(blocks[:, None] * size + np.arange(size), n - 1)
    # Odd block length along the last, contiguous axis: np.partition finds each median several times
    # faster than np.median. The last block is padded with its last value.
    values = np.ascontiguousarray(np.moveaxis(_second_difference(signal, window), 1, 2))
    medians = np.full((n_blocks, signal.shape[1]), np.nan)
    medians[blocks] = np.partition(values, size // 2, axis=-1)[..., size // 2]
    block = rows // size
    local = np.fmax(
        medians[block, cols],
        np.fmax(medians[(block - 1) % n_blocks, cols], medians[(block + 1) % n_blocks, cols]),
    )
    local *= np.sqrt(2.0 / np.pi) / 0.6745
    height = _second_difference(signal, rows, cols)
    spike = height > DESPIKE_THRESHOLD * local
    # A spike of height A leaves A/2 in its neighbours' second differences: keep only local maxima.
    spike &= (rows == 0) | (height >= _second_difference(signal, np.maximum(rows - 1, 0), cols))
    spike &= (rows == n - 1) | (height >= _second_difference(signal, np.minimum(rows + 1, n - 1), cols))
    if not spike.any():
        return signal, 0
    rows, cols = rows[spike], cols[spike]
    cleaned = np.array(signal)
    cleaned[rows + 1, cols] = 0.5 * (signal[rows, cols] + signal[rows + 2, cols])
    return cleaned, int(rows.size)


#: Rows per chunk of the despiker's first pass (about 400 kB for 12 columns: stays in cache).
_CHUNK_ROWS = 4096


def _above_noise(signal: np.ndarray, floor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices (k, column) where the absolute second difference at sample ``k + 1`` exceeds ``floor``.

    One pass in cache-sized chunks: the signal is read from memory once.
    """
    n = signal.shape[0] - 2
    buffer = np.empty((min(n, _CHUNK_ROWS), signal.shape[1]))
    found_rows, found_cols = [], []
    for start in range(0, n, _CHUNK_ROWS):
        stop = min(start + _CHUNK_ROWS, n)
        second = buffer[: stop - start]
        np.add(signal[start:stop], signal[start + 2 : stop + 2], out=second)
        second *= -0.5
        second += signal[start + 1 : stop + 1]
        np.abs(second, out=second)
        above = second > floor
        if above.any():
            r, c = np.nonzero(above)
            found_rows.append(r + start)
            found_cols.append(c)
    if not found_rows:
        return np.empty(0, dtype=np.intp), np.empty(0, dtype=np.intp)
    return np.concatenate(found_rows), np.concatenate(found_cols)


def _second_difference(signal: np.ndarray, k: np.ndarray, cols: np.ndarray | None = None) -> np.ndarray:
    """``|x[k+1] - (x[k] + x[k+2]) / 2|`` at indices ``k`` (all columns, or the matching ``cols``)."""
    if cols is None:
        return np.abs(signal[k + 1] - 0.5 * (signal[k] + signal[k + 2]))
    return np.abs(signal[k + 1, cols] - 0.5 * (signal[k, cols] + signal[k + 2, cols]))
