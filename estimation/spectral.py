"""Zero-phase low-pass, decimation and angular acceleration in one FFT (robust preprocessing).

The response is that of a Butterworth filter of order ``LOWPASS_ORDER`` run forwards and backwards,
``|H(f)|^2 = 1 / (1 + (f / fc)^(2 LOWPASS_ORDER))``, applied in the frequency domain: the signal is
extended at both ends by point reflection (as ``scipy.signal.filtfilt`` pads), a straight line through
the ends of the extension is removed so that its periodic continuation is continuous, and one real FFT
of each column serves three purposes:

- the automatic cutoff, from the angular-rate power spectrum (:func:`automatic_cutoff_hz`);
- the low-pass itself, evaluated directly at every ``step``-th sample by an inverse FFT of the kept
  band (the decimation cannot alias: nothing above the new Nyquist frequency is kept);
- the angular acceleration of the band-limited rates, by spectral differentiation.

With white noise of variance ``s^2`` at the input, each output sample carries ``noise_fraction s^2``
(:attr:`BandLimited.noise_fraction`, summed over the kept band, exact for this filter).

The forward transform runs in single precision on the extended columns shifted to start at zero
(:data:`_TRANSFORM_DTYPE` says what that costs in accuracy: about 2.4e-8 of each column's range), and
only the bins below the largest new Nyquist frequency the cutoff allows are kept, in double
precision, for the rest.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
from scipy import fft as sp_fft

from estimation.exceptions import OptionsError

logger = logging.getLogger(__name__)

#: Order of the Butterworth response run forwards and backwards (zero phase).
LOWPASS_ORDER = 4

#: Band of the automatic cutoff, Hz: calibration motions of people and machines live below ~2 Hz,
#: resonances of soft mounts and skin at 5-15 Hz.
AUTO_CUTOFF_BAND_HZ = (3.0, 6.0)

#: The automatic cutoff is this many times the frequency below which 90 % of the rate power lies.
AUTO_CUTOFF_FACTOR = 4.0

#: The automatic cutoff is not applied above this fraction of the sampling rate (nothing to remove).
MAX_CUTOFF_FRACTION = 0.4

#: Length of each reflected extension, in periods of the cutoff (the response decays within ~1 period).
PAD_PERIODS = 3.0


@dataclasses.dataclass(frozen=True)
class BandLimited:
    """Low-passed signals at every ``step``-th sample, with the derivatives of some columns.

    Attributes
    ----------
    signals : ndarray, shape (M, C)
        The filtered columns at samples ``0, step, 2 step, ...`` of the input (``M = ceil(N / step)``).
    derivatives : ndarray, shape (M, D)
        Time derivatives of the first ``D`` filtered columns (their unit per second).
    cutoff_hz : float
        Frequency where ``|H|^2 = 1/2``, Hz.
    step : int
        Decimation factor.
    noise_fraction : float
        Variance of a filtered white-noise sample over the input's.
    sampling_rate_hz : float
        Rate of the output samples, Hz.
    derivative_noise_gain_s2 : float
        Variance of the derivative of filtered white noise over the input noise's variance, 1/s^2.
    """

    signals: np.ndarray
    derivatives: np.ndarray
    cutoff_hz: float
    step: int
    noise_fraction: float
    sampling_rate_hz: float
    derivative_noise_gain_s2: float


def squared_response(freqs_hz: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """``|H(f)|^2`` of the forwards-backwards Butterworth low-pass (dimensionless)."""
    return 1.0 / (1.0 + (np.abs(freqs_hz) / cutoff_hz) ** (2 * LOWPASS_ORDER))


def _largest_smooth_at_most(n: int) -> int:
    """Largest ``2^a 3^b 5^c`` not above ``n`` (1 for n < 1): decimation steps with fast FFT sizes."""
    best = 1
    p2 = 1
    while p2 <= n:
        p3 = p2
        while p3 <= n:
            p5 = p3
            while p5 <= n:
                best = max(best, p5)
                p5 *= 5
            p3 *= 3
        p2 *= 2
    return best


def decimation_step(cutoff_hz: float, sampling_rate_hz: float, margin: float) -> int:
    """Largest smooth step keeping at least ``margin`` output samples per cutoff period."""
    return _largest_smooth_at_most(int(sampling_rate_hz // (margin * cutoff_hz)))


def automatic_cutoff_hz(
    power: np.ndarray, freqs_hz: np.ndarray, sampling_rate_hz: float, total: float | None = None
) -> float | None:
    """Cutoff chosen from an angular-rate power spectrum, Hz; None if filtering would not help.

    ``AUTO_CUTOFF_FACTOR`` times the frequency below which 90 % of the power (DC excluded) lies,
    clipped to ``AUTO_CUTOFF_BAND_HZ``: four times the motion's bandwidth keeps the motion (the filter
    attenuates it by less than 2e-5 in power) while removing high-frequency noise and mount resonances.
    None when the cutoff would lie above ``MAX_CUTOFF_FRACTION`` times the sampling rate.

    Parameters
    ----------
    power : ndarray, shape (K,)
        Power per frequency bin (any unit), bin 0 at DC.
    freqs_hz : ndarray, shape (K,)
        Bin frequencies, Hz, ascending.
    sampling_rate_hz : float
    total : float, optional
        The power of all bins but DC, when ``power`` holds only the first bins of the spectrum: they
        must reach ``AUTO_CUTOFF_BAND_HZ[1] / AUTO_CUTOFF_FACTOR``, above which every 90 % frequency
        gives the top of the band.
    """
    power = np.asarray(power, dtype=np.float64)[1:]
    cumulative = np.cumsum(power)
    partial = total is not None
    if not partial:
        total = cumulative[-1] if cumulative.size else 0.0
    if not total > 0.0:
        f90 = 0.0
    else:
        index = int(np.searchsorted(cumulative, 0.9 * total))
        # Not reached within a partial spectrum: beyond its last bin, hence the top of the band.
        f90 = np.inf if partial and index >= power.size else float(freqs_hz[1:][min(index, power.size - 1)])
    cutoff = float(np.clip(AUTO_CUTOFF_FACTOR * f90, *AUTO_CUTOFF_BAND_HZ))
    if cutoff >= MAX_CUTOFF_FRACTION * sampling_rate_hz:
        return None
    return cutoff


def band_limit(
    signals: np.ndarray,
    sampling_rate_hz: float,
    cutoff_hz: float | str,
    *,
    margin: float = 4.0,
    min_samples: int = 0,
    derivative_columns: int = 0,
    auto_columns: int = 0,
) -> BandLimited | None:
    """Zero-phase low-pass with decimation and derivatives, from one FFT of all columns.

    Parameters
    ----------
    signals : ndarray, shape (N, C)
        Samples in rows.
    sampling_rate_hz : float
    cutoff_hz : float or "auto"
        Frequency where ``|H|^2 = 1/2``, Hz (below the Nyquist frequency), or ``"auto"``: chosen by
        :func:`automatic_cutoff_hz` from the power of the first ``auto_columns`` columns (angular rates).
    margin : float, default 4
        Least output samples per period of the cutoff: the step is the largest ``2^a 3^b 5^c`` at most
        ``rate / (margin cutoff)`` that also divides the transform (1 when that would leave fewer than
        ``min_samples`` samples).
    min_samples : int, default 0
    derivative_columns : int, default 0
        Differentiate the first this many columns.
    auto_columns : int, default 0
        Columns whose power chooses the automatic cutoff.

    Returns
    -------
    BandLimited or None
        None when the automatic cutoff finds nothing to remove.

    Raises
    ------
    OptionsError
        If a given cutoff is not below the Nyquist frequency, or ``"auto"`` has no columns to use.
    """
    x = np.asarray(signals, dtype=np.float64)
    n, n_columns = x.shape
    rate = float(sampling_rate_hz)
    auto = isinstance(cutoff_hz, str)
    if auto and not 0 < auto_columns <= n_columns:
        raise OptionsError(f"an automatic cutoff needs 1..{n_columns} rate columns; got {auto_columns}")
    if not auto and not 0.0 < cutoff_hz < 0.5 * rate:
        raise OptionsError(f"cutoff {cutoff_hz!r} Hz must lie in (0, {0.5 * rate:g}) Hz, the Nyquist band")
    lowest = AUTO_CUTOFF_BAND_HZ[0] if auto else float(cutoff_hz)
    # Every transform length is a multiple of the largest step the cutoff can ask for, and so is the
    # leading pad: output samples then fall on input samples.
    step_max = decimation_step(lowest, rate, margin)
    pad = step_max * math.ceil(PAD_PERIODS * rate / lowest / step_max)
    length = step_max * sp_fft.next_fast_len(math.ceil((n + 2 * pad) / step_max), real=True)
    bins = length // 2 + 1
    freqs = np.arange(bins) * (rate / length)
    top = 0
    if auto:
        # Only the bins below the highest 90 % frequency that matters are summed one by one; the total
        # comes from the time domain (Parseval).
        highest = AUTO_CUTOFF_BAND_HZ[1] / AUTO_CUTOFF_FACTOR
        top = min(bins, int(np.searchsorted(freqs, highest)) + 2)
    # Kept: the bins below the new Nyquist frequency of the smallest step the cutoff can ask for (all
    # of them where the sample floor could force step 1), and the bins the cutoff choice sums.
    fastest = AUTO_CUTOFF_BAND_HZ[1] if auto else float(cutoff_hz)
    step_min = _common_step(decimation_step(fastest, rate, margin), length, pad)
    keep = bins if -(-n // step_max) < min_samples else min(bins, max((length // step_min) // 2 + 1, top))
    ramp = _ramp_transform(length, np.arange(keep))
    nyquist = _ramp_transform(length, np.array([bins - 1]))[0]
    low, start, rise, offset, total = _low_bins(x, pad, length, keep, auto_columns if auto else 0, nyquist)
    if auto:
        rows = slice(0, auto_columns)
        power = _detrended_power(low[rows, :top], rise[rows], ramp[:top])
        cutoff = automatic_cutoff_hz(power, freqs[:top], rate, total=total)
        if cutoff is None:
            return None
    else:
        cutoff = float(cutoff_hz)
    step = _common_step(decimation_step(cutoff, rate, margin), length, pad)
    if -(-n // step) < min_samples:
        step = 1
    out_length = length // step
    kept = out_length // 2 + 1
    gain = squared_response(freqs[:kept], cutoff)
    if out_length % 2 == 0:
        gain[-1] = 0.0  # the new Nyquist bin cannot hold a complex value
    band = low[:, :kept] - rise[:, None] * ramp[:kept]
    band[:, 0] -= length * start
    band *= gain
    scale = out_length / length
    first, count = pad // step, -(-n // step)
    times = (np.arange(count) * step + pad) / (length - 1)
    filtered = sp_fft.irfft(band, n=out_length, axis=1)[:, first : first + count].T * scale
    filtered += offset + start + times[:, None] * rise
    derivatives = np.empty((count, 0))
    if derivative_columns:
        omega = 2.0j * np.pi * freqs[:kept]
        derived = sp_fft.irfft(band[:derivative_columns] * omega, n=out_length, axis=1)
        derivatives = derived[:, first : first + count].T * scale
        derivatives += rise[:derivative_columns] * (rate / (length - 1))
    weights = np.full(kept, 2.0)
    weights[0] = 1.0
    fraction = float(np.sum(weights * gain**2) / length)
    derivative_gain = float(np.sum(weights * (gain * 2.0 * np.pi * freqs[:kept]) ** 2) / length)
    logger.debug("low-pass at %.3g Hz (noise fraction %.3g), step %d", cutoff, fraction, step)
    return BandLimited(
        signals=np.ascontiguousarray(filtered),
        derivatives=np.ascontiguousarray(derivatives),
        cutoff_hz=cutoff,
        step=step,
        noise_fraction=fraction,
        sampling_rate_hz=rate / step,
        derivative_noise_gain_s2=derivative_gain,
    )


#: Precision of the forward transform. Each extension's first value is subtracted in double
#: precision first (so gravity and the biases do not take up the mantissa), and what single precision
#: adds to the filtered samples is about 2.4e-8 of each column's largest deviation from its first
#: value, RMS (measured against double precision on simulated 64k trials; 1e-7 for the derivatives):
#: 1e-5 of a MEMS gyroscope's noise, and 1 % of a navigation-grade gyroscope's 1e-5 rad/s per sample
#: only at rates of 4 rad/s. The transform runs along the contiguous rows of the transposed
#: extension (C, L), which :func:`_reflected_columns` fills in cache-sized blocks: filling and
#: transforming 12 x 64,800 points take 5.0 ms with a cold cache, against 7.0 ms for the same
#: transform along the columns of a (samples, columns) extension (measured on one machine, in one
#: process, alternating).
_TRANSFORM_DTYPE = np.float32


def _low_bins(
    x: np.ndarray, pad: int, length: int, keep: int, auto_columns: int, ramp_nyquist: complex
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float | None]:
    """The first ``keep`` bins of the real FFT of every extended column.

    Returns the bins (C, keep); each extension's first value in the transformed (shifted) columns
    (about zero) and its rise to the last value (C,); the shift, the first value of each original
    extension (C,) (:func:`_reflected_columns`); and, for the first ``auto_columns`` columns, their
    detrended power summed over all bins but DC (:func:`_detrended_power_total`; None without such
    columns). ``ramp_nyquist``: the last bin of :func:`_ramp_transform`.
    """
    extended, offset = _reflected_columns(x, pad, length)
    spectrum = sp_fft.rfft(extended, axis=1)
    low = spectrum[:, :keep].astype(np.complex128)
    start = extended[:, 0].astype(np.float64)
    rise = extended[:, -1] - start
    total = None
    if auto_columns:
        rows = slice(0, auto_columns)
        total = _detrended_power_total(
            extended[rows], spectrum[rows, -1], start[rows], rise[rows], ramp_nyquist
        )
    return low, start, rise, offset, total


#: Input rows per block of the transposing fill (12 columns of doubles: about 400 kB, in cache).
_FILL_ROWS = 4096


def _reflected_columns(x: np.ndarray, pad: int, length: int) -> tuple[np.ndarray, np.ndarray]:
    """The columns of ``x`` (N, C) extended by point reflection to ``length`` samples, shifted to start at 0.

    ``pad`` samples before the data and ``length - N - pad`` after it, reflected about the end samples
    (``2 x_0 - x_k``) as ``scipy.signal.filtfilt`` pads; repeated reflection where the data are shorter
    than the extension. Each column's first extended value ``offset`` (C,) is subtracted in double
    precision before the columns are stored as ``_TRANSFORM_DTYPE`` (so gravity and the biases do not
    take up the single-precision mantissa); point reflection commutes with removing a constant.
    Returns the extension transposed, one contiguous row per column (C, length), and ``offset``: the
    transform then runs along contiguous rows, and the transposition is done in blocks of
    ``_FILL_ROWS`` samples that stay in cache.
    """
    n = x.shape[0]
    tail = length - n - pad
    if pad >= n or tail >= n:
        extended = np.pad(x, ((pad, tail), (0, 0)), mode="reflect", reflect_type="odd")
        offset = extended[0].copy()
        return np.ascontiguousarray((extended - offset).T, dtype=_TRANSFORM_DTYPE), offset
    offset = 2.0 * x[0] - x[pad]
    out = np.empty((x.shape[1], length), dtype=_TRANSFORM_DTYPE)
    shift = offset[:, None]
    for begin in range(0, n, _FILL_ROWS):
        end = min(begin + _FILL_ROWS, n)
        np.subtract(x[begin:end].T, shift, out=out[:, pad + begin : pad + end], casting="same_kind")
    first, last = pad, pad + n - 1
    out[:, :pad] = 2.0 * out[:, first : first + 1] - out[:, first + pad : first : -1]
    out[:, last + 1 :] = 2.0 * out[:, last : last + 1] - out[:, last - 1 : last - 1 - tail : -1]
    return out, offset


def _ramp_transform(length: int, k: np.ndarray) -> np.ndarray:
    """Real FFT of ``i / (length - 1)``, ``i = 0 .. length - 1``, at the bins ``k`` (0 .. length // 2).

    ``-length / ((length - 1)(1 - w^k))`` with ``w = exp(-2 pi i / length)``, written with
    ``1 / (1 - exp(-i t)) = (1 - i cot(t / 2)) / 2``; ``length / 2`` at DC. Only the kept bins and
    the Nyquist bin are evaluated (the tangents of all bins took 0.25 ms of a 64k solve).
    """
    out = np.empty(k.size, dtype=np.complex128)
    factor = -0.5 * length / (length - 1)
    dc = k == 0
    out[dc] = 0.5 * length
    out.real[~dc] = factor
    out.imag[~dc] = -factor / np.tan(np.pi * k[~dc] / length)
    return out


def _detrended_power(spectrum: np.ndarray, rise: np.ndarray, ramp: np.ndarray) -> np.ndarray:
    """Power per bin summed over the rows of ``spectrum - rise ramp`` (DC bin not meaningful)."""
    power = np.einsum("ck,ck->k", spectrum.real, spectrum.real) + np.einsum(
        "ck,ck->k", spectrum.imag, spectrum.imag
    )
    cross = rise @ spectrum
    power -= 2.0 * (ramp * cross.conj()).real
    power += (ramp.real**2 + ramp.imag**2) * float(rise @ rise)
    return power


def _detrended_power_total(
    extended: np.ndarray, nyquist: np.ndarray, start: np.ndarray, rise: np.ndarray, ramp_nyquist: complex
) -> float:
    """The sum over all bins but DC of :func:`_detrended_power`, from the time domain.

    ``d_i = x_i - start - rise u_i`` with ``u_i = i / (L - 1)``: the bins ``1 .. L/2`` of the real
    transform of each column hold ``(L sum d^2 - |D_0|^2 + |D_{L/2}|^2) / 2`` (Parseval; the Nyquist
    term only for even L), from the columns ``extended``, one per row (R, L), and their Nyquist bins
    ``nyquist`` (R,). The sums run in the extension's single precision (relative error about 1e-5 here): the
    total only places the 90 % point of the automatic cutoff.
    """
    length = extended.shape[1]
    u = np.arange(length, dtype=extended.dtype) / extended.dtype.type(length - 1)
    sum_x, sum_ux = (extended @ np.stack([np.ones_like(u), u], axis=1)).T.astype(np.float64)
    sum_xx = np.einsum("ck,ck->c", extended, extended).astype(np.float64)
    sum_u, sum_uu = 0.5 * length, length * (2.0 * length - 1.0) / (6.0 * (length - 1.0))
    sum_dd = (
        sum_xx - 2.0 * start * sum_x - 2.0 * rise * sum_ux + length * start**2
        + 2.0 * start * rise * sum_u + rise**2 * sum_uu
    )  # fmt: skip
    dc = sum_x - length * start - rise * sum_u
    total = length * sum_dd - dc**2
    if length % 2 == 0:
        detrended = nyquist - rise * ramp_nyquist
        total += detrended.real**2 + detrended.imag**2
    return float(0.5 * total.sum())


def _common_step(wanted: int, length: int, pad: int) -> int:
    """Largest divisor of both ``length`` and ``pad`` that is at most ``wanted`` (at least 1)."""
    common = math.gcd(length, pad)
    for step in range(max(1, wanted), 0, -1):
        if common % step == 0:
            return step
    return 1
