"""Signals delayed by a fraction of a sample (estimation.fractional_delay)."""

from __future__ import annotations

import numpy as np

from estimation.fractional_delay import PAD_SAMPLES, delayed_columns


def _signal(t_s: np.ndarray) -> np.ndarray:
    """Two columns of motion well below the Nyquist frequency (40 Hz sampling), with a trend."""
    return np.stack(
        [np.sin(2 * np.pi * 1.3 * t_s) + 0.3 * t_s + 2.0, np.cos(2 * np.pi * 3.1 * t_s + 0.4) - 0.2 * t_s],
        axis=1,
    )


def test_a_whole_sample_delay_shifts_the_samples():
    x = np.random.default_rng(0).normal(size=(500, 3))
    y = delayed_columns(x, 2.0)
    # Inside, a whole sample of delay is exact (up to rounding); the first two samples extrapolate.
    np.testing.assert_allclose(y[2:], x[:-2], atol=1e-12)


def test_a_fraction_of_a_sample_is_the_band_limited_value_between_the_samples():
    t_s = np.arange(2000) / 40.0
    for delay in (0.37, -0.5, 1.6):
        y = delayed_columns(_signal(t_s), delay)
        error = y - _signal(t_s - delay / 40.0)
        # Away from the ends by the pad, to 2e-4 of the unit amplitude: what is left is the point
        # reflection's kink in the second derivative at the ends.
        assert np.abs(error[PAD_SAMPLES:-PAD_SAMPLES]).max() < 2e-4


def test_no_delay_is_a_copy():
    x = np.arange(12.0).reshape(6, 2)
    y = delayed_columns(x, 0.0)
    np.testing.assert_array_equal(y, x)
    assert y is not x
