"""Signals delayed by a fraction of a sample: the band-limited interpolant, by FFT.

A clock offset between two IMUs is rarely a whole number of samples. Re-pairing the samples
(:func:`estimation.time_offset.shifted_trial`) removes the whole samples and leaves up to half a
sample: on the rigid development recordings half a sample (12.5 ms at 40 Hz) moved the axes by
0.6-1.1 deg. :func:`delayed_columns` removes the rest: each column is extended at both ends by
point reflection (``2 x_0 - x_k``, as ``scipy.signal.filtfilt`` pads), a straight line through the
ends of the extension is removed so that its periodic continuation is continuous, and its FFT is
multiplied by ``exp(-2 pi i f delay)``; the line is added back at the delayed times. For a signal
whose content lies well below the Nyquist frequency this is exact up to the reflections' effect
within :data:`PAD_SAMPLES` of the ends.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import fft as sp_fft

#: Samples of reflected extension at each end (beyond the delay itself).
PAD_SAMPLES = 64


def delayed_columns(x: np.ndarray, delay_samples: float) -> np.ndarray:
    """The columns of ``x`` delayed by ``delay_samples``: ``y_k = x(k - delay_samples)``.

    Parameters
    ----------
    x : ndarray, shape (N, C)
        Samples in rows (any unit); N at least 2.
    delay_samples : float
        Delay in samples (positive: ``y`` lags ``x``); a fraction of a sample or a few samples.

    Returns
    -------
    ndarray, shape (N, C)
        Same unit as ``x``.
    """
    if delay_samples == 0.0:
        return np.array(x, dtype=np.float64)
    return Delays(x, abs(delay_samples))(delay_samples)


class Delays:
    """The columns of ``x`` (N, C) transformed once, delayed by any amount up to ``max_delay_samples``.

    ``Delays(x, m)(d)`` equals ``delayed_columns(x, d)`` for ``|d| <= m``; each call costs one inverse
    FFT (the search for a clock offset evaluates many delays of the same rates).
    """

    def __init__(self, x: np.ndarray, max_delay_samples: float = 1.0) -> None:
        x = np.asarray(x, dtype=np.float64)
        n = x.shape[0]
        self.n = n
        self.pad = pad = min(n - 1, PAD_SAMPLES + int(math.ceil(abs(max_delay_samples))))
        head = 2.0 * x[0] - x[pad:0:-1]
        tail = 2.0 * x[-1] - x[-2 : -2 - pad : -1]
        extended = np.concatenate([head, x, tail])
        self.total = total = extended.shape[0]
        self.length = length = sp_fft.next_fast_len(total, real=True)
        # The line through the extension's first and last values, removed so that the zero-padded,
        # periodic continuation has no step: what is left starts and ends at zero.
        u = np.arange(total) / (total - 1)
        self.start, self.rise = extended[0], extended[-1] - extended[0]
        self.spectrum = sp_fft.rfft(extended - self.start - u[:, None] * self.rise, n=length, axis=0)
        self.freqs = np.arange(self.spectrum.shape[0]) / length

    def __call__(self, delay_samples: float) -> np.ndarray:
        """The columns delayed by ``delay_samples`` (positive: later), shape (N, C)."""
        phase = np.exp(-2j * np.pi * self.freqs * delay_samples)[:, None]
        delayed = sp_fft.irfft(self.spectrum * phase, n=self.length, axis=0)[self.pad : self.pad + self.n]
        times = (np.arange(self.n) + self.pad - delay_samples) / (self.total - 1)
        return delayed + self.start + times[:, None] * self.rise
