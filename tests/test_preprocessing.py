"""Preprocessing against closed forms and reference implementations: spectral low-pass, despiking, rest."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from design import SensorModel, simulate_named
from design.motions import make_motion
from design.simulator import simulate
from estimation import HingeAxisProblem, Trial, spectral
from estimation.exceptions import OptionsError
from estimation.geometry import axis_angle_deg
from estimation.preprocessing import (
    DESPIKE_THRESHOLD,
    DESPIKE_WINDOW_S,
    RestDetectionOptions,
    despike,
    despike_once,
    detect_rest,
    estimate_gyro_bias,
    rest_gyro_bias,
)
from estimation.spectral import (
    AUTO_CUTOFF_BAND_HZ,
    AUTO_CUTOFF_FACTOR,
    LOWPASS_ORDER,
    automatic_cutoff_hz,
    band_limit,
    decimation_step,
    squared_response,
)

RATE_HZ = 100.0


def _sines(n: int, freqs_hz, amplitudes, rate_hz: float = RATE_HZ) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) / rate_hz
    columns = [
        a * np.sin(2 * np.pi * f * t + 0.3 * k)
        for k, (f, a) in enumerate(zip(freqs_hz, amplitudes, strict=True))
    ]
    return t, np.column_stack(columns)


# ---------------------------------------------------------------------------------------------- low-pass
def test_each_frequency_is_scaled_by_the_squared_butterworth_response():
    """Away from the ends a sinusoid comes out scaled by |H(f)|^2 = 1 / (1 + (f/fc)^8), phase unchanged."""
    freqs = [0.5, 2.0, 3.0, 4.0, 6.0]
    t, x = _sines(6000, freqs, [1.0] * 5)
    band = band_limit(x, RATE_HZ, 3.0)
    assert band.step == decimation_step(3.0, RATE_HZ, 4.0) == 8
    t_out = t[:: band.step]
    inner = (t_out > 2.0) & (t_out < t[-1] - 2.0)
    for k, f in enumerate(freqs):
        expected = squared_response(f, 3.0) * np.sin(2 * np.pi * f * t_out + 0.3 * k)
        np.testing.assert_allclose(band.signals[inner, k], expected[inner], atol=2e-4)
    assert squared_response(3.0, 3.0) == pytest.approx(0.5)


def test_matches_scipy_forwards_backwards_butterworth_in_the_interior():
    """The digital filtfilt response differs from the analogue one only by the bilinear warp (tiny here)."""
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.normal(size=(5000, 4)), axis=0) * 0.01 + rng.normal(scale=0.01, size=(5000, 4))
    band = band_limit(x, RATE_HZ, 3.0, min_samples=10_000)  # step 1: compare sample by sample
    assert band.step == 1
    reference = sosfiltfilt(butter(LOWPASS_ORDER, 3.0, fs=RATE_HZ, output="sos"), x, axis=0)
    inner = slice(300, -300)
    scale = np.std(reference[inner])
    assert np.max(np.abs(band.signals[inner] - reference[inner])) < 2e-3 * scale


def test_straight_lines_pass_exactly_with_their_slopes():
    """A zero-phase filter with unit DC gain passes a ramp unchanged, ends included (the ramp handling).

    Exactly up to the single-precision transform: its rounding is about 6e-8 of each column's range
    (0.6 and 15 here), so 1e-6 of the range bounds the values with room, and that times the
    differentiation's largest gain 2 pi fc bounds the slopes; a constant is exact (the first value is
    removed in double precision).
    """
    n = 3001
    t = np.arange(n) / RATE_HZ
    x = np.column_stack([0.3 + 0.02 * t, -1.0 - 0.5 * t, np.full(n, 9.81)])
    band = band_limit(x, RATE_HZ, 4.0, derivative_columns=2)
    t_out = t[:: band.step]
    np.testing.assert_allclose(band.signals[:, 0], 0.3 + 0.02 * t_out, rtol=0, atol=1e-6 * 0.6)
    np.testing.assert_allclose(band.signals[:, 1], -1.0 - 0.5 * t_out, rtol=0, atol=1e-6 * 15.0)
    np.testing.assert_allclose(band.signals[:, 2], 9.81, rtol=0, atol=1e-12)
    gain = 2.0 * np.pi * 4.0
    np.testing.assert_allclose(band.derivatives[:, 0], 0.02, rtol=0, atol=1e-6 * 0.6 * gain)
    np.testing.assert_allclose(band.derivatives[:, 1], -0.5, rtol=0, atol=1e-6 * 15.0 * gain)


@pytest.mark.parametrize("length", [10, 11, 64800])
def test_the_ramp_transform_is_the_fft_of_the_ramp(length):
    """The closed form behind the straight-line handling, at any bins (even and odd lengths)."""
    expected = np.fft.rfft(np.arange(length) / (length - 1))
    bins = np.array([0, 1, 2, expected.size - 2, expected.size - 1])
    got = spectral._ramp_transform(length, bins)
    np.testing.assert_allclose(got, expected[bins], rtol=1e-9, atol=1e-9 * length)


@pytest.mark.parametrize("n", [70, 3001])
def test_single_precision_rounds_the_deviation_not_the_offset(monkeypatch, n):
    """Against the double-precision transform, a signal riding on gravity is off by a fraction of its
    own range (0.02 m/s^2 here), not of gravity: 1e-6 of the range bounds the measured ~2.4e-8 with
    room, while rounding the 9.81 m/s^2 offset would leave about 6e-7. n = 70 takes np.pad's path
    (the extension is longer than the signal), n = 3001 the chunk-free one.
    """
    t = np.arange(n) / RATE_HZ
    x = np.column_stack([9.81 + 0.01 * np.sin(2 * np.pi * 0.3 * t), np.full(n, -9.81)])
    single = band_limit(x, RATE_HZ, 4.0)
    monkeypatch.setattr(spectral, "_TRANSFORM_DTYPE", np.float64)
    double = band_limit(x, RATE_HZ, 4.0)
    np.testing.assert_allclose(single.signals[:, 0], double.signals[:, 0], rtol=0, atol=1e-6 * 0.02)
    np.testing.assert_allclose(single.signals[:, 1], -9.81, rtol=0, atol=1e-12)


def test_derivatives_of_the_band_limited_signal():
    freqs = [0.4, 1.1]
    t, x = _sines(8000, freqs, [1.5, 0.7])
    band = band_limit(x, RATE_HZ, 3.0, derivative_columns=2)
    t_out = t[:: band.step]
    inner = (t_out > 2.0) & (t_out < t[-1] - 2.0)
    for k, (f, a) in enumerate(zip(freqs, [1.5, 0.7], strict=True)):
        expected = squared_response(f, 3.0) * a * 2 * np.pi * f * np.cos(2 * np.pi * f * t_out + 0.3 * k)
        np.testing.assert_allclose(band.derivatives[inner, k], expected[inner], atol=1e-3)


def test_constants_commute_with_the_filter():
    """Bias removal after filtering equals bias removal before it (the estimator relies on this)."""
    rng = np.random.default_rng(5)
    x = rng.normal(size=(4000, 3))
    offset = np.array([0.02, -0.5, 3.0])
    plain, shifted = band_limit(x, RATE_HZ, 5.0), band_limit(x + offset, RATE_HZ, 5.0)
    np.testing.assert_allclose(shifted.signals - offset, plain.signals, atol=1e-12)


def test_noise_fraction_is_the_filtered_white_noise_variance():
    """Closed form: 2 fc / fs * int_0^inf du / (1 + u^8)^2 = 2 fc / fs * (7/8) pi / (8 sin(pi/8))."""
    n_order = 2 * LOWPASS_ORDER
    integral = (1.0 - 1.0 / n_order) * math.pi / (n_order * math.sin(math.pi / n_order))
    x = np.random.default_rng(11).normal(size=(200_000, 4))
    band = band_limit(x, RATE_HZ, 3.0)
    assert band.noise_fraction == pytest.approx(2.0 * 3.0 / RATE_HZ * integral, rel=1e-3)
    # Monte Carlo: 4 x 25,000 output samples, correlated over ~2 samples -> relative spread ~1.3 %.
    measured = float(np.mean(band.signals[100:-100] ** 2))
    assert measured == pytest.approx(band.noise_fraction, rel=0.05)


@pytest.mark.parametrize(
    ("motion_hz", "expected_hz"), [(0.3, AUTO_CUTOFF_BAND_HZ[0]), (1.25, 5.0), (3.0, AUTO_CUTOFF_BAND_HZ[1])]
)
def test_automatic_cutoff_is_four_times_the_rate_bandwidth_within_its_band(motion_hz, expected_hz):
    _, x = _sines(20_000, [motion_hz] * 6, [1.0] * 6)
    band = band_limit(x, RATE_HZ, "auto", auto_columns=6)
    assert band.cutoff_hz == pytest.approx(expected_hz, abs=0.02)


def test_output_rate_keeps_four_samples_per_cutoff_period():
    _, x = _sines(20_000, [1.25] * 6, [1.0] * 6)
    band = band_limit(x, RATE_HZ, "auto", auto_columns=6)
    assert band.sampling_rate_hz >= 4.0 * band.cutoff_hz
    assert band.signals.shape == (math.ceil(20_000 / band.step), 6)


def test_no_filter_when_the_cutoff_would_reach_the_sampling_rate():
    power = np.ones(50)
    freqs = np.linspace(0.0, 5.0, 50)
    assert automatic_cutoff_hz(power, freqs, sampling_rate_hz=10.0) is None
    _, x = _sines(2000, [2.0] * 6, [1.0] * 6, rate_hz=12.0)
    assert band_limit(x, 12.0, "auto", auto_columns=6) is None


@pytest.mark.parametrize(("cutoff", "columns"), [(50.0, 0), (0.0, 0), (-1.0, 0), ("auto", 0), ("auto", 7)])
def test_bad_cutoffs_are_rejected(cutoff, columns):
    with pytest.raises(OptionsError, match="cutoff"):
        band_limit(np.zeros((500, 6)), RATE_HZ, cutoff, auto_columns=columns)


# ---------------------------------------------------------------------------------------------- despiking
def _despike_reference(x: np.ndarray, rate_hz: float, noise_std: np.ndarray) -> np.ndarray:
    """One pass written out with np.median over every block, for comparison."""
    second = np.abs(x[1:-1] - 0.5 * (x[:-2] + x[2:]))
    size = 2 * max(1, int(round(DESPIKE_WINDOW_S * rate_hz / 2.0))) + 1
    n = second.shape[0]
    n_blocks = -(-n // size)
    padded = np.concatenate([second, np.repeat(second[-1:], n_blocks * size - n, axis=0)])
    medians = np.median(padded.reshape(n_blocks, size, -1), axis=1)
    neighbourhood = np.maximum(medians, np.maximum(np.roll(medians, 1, 0), np.roll(medians, -1, 0)))
    local = np.repeat(neighbourhood, size, axis=0)[:n] / 0.6745 * np.sqrt(2.0 / np.pi)
    floor = np.sqrt(1.5) * np.sqrt(2.0 / np.pi) * noise_std
    spikes = second > DESPIKE_THRESHOLD * np.maximum(local, floor)
    peak = np.ones_like(spikes)
    peak[1:] &= second[1:] >= second[:-1]
    peak[:-1] &= second[:-1] >= second[1:]
    spikes &= peak
    cleaned = np.array(x)
    cleaned[1:-1] = np.where(spikes, 0.5 * (x[:-2] + x[2:]), x[1:-1])
    return cleaned


def test_despiking_matches_the_written_out_reference():
    rng = np.random.default_rng(7)
    noise = np.array([0.005, 0.005, 0.03])
    for _ in range(20):
        n = int(rng.integers(60, 3000))
        t, x = _sines(n, rng.uniform(0.2, 4.0, 3), rng.uniform(0.1, 3.0, 3))
        x += rng.normal(size=x.shape) * noise
        rows = rng.integers(0, n, int(rng.integers(0, 15)))
        x[rows, rng.integers(0, 3, rows.size)] += rng.normal(0.0, 2.0, rows.size)
        cleaned, _ = despike_once(x, RATE_HZ, noise)
        np.testing.assert_array_equal(cleaned, _despike_reference(x, RATE_HZ, noise))


def test_despiking_removes_isolated_spikes_and_leaves_clean_data_alone():
    t, clean = _sines(4000, [0.5, 1.0], [1.0, 2.0])
    noisy = clean + np.random.default_rng(2).normal(scale=0.005, size=clean.shape)
    assert despike(noisy, RATE_HZ, 0.005) is noisy  # nothing to replace: not even a copy
    spiked = np.array(noisy)
    spiked[[500, 1700, 1703, 3000], [0, 1, 1, 0]] += [3.0, -2.0, 2.5, 1.0]
    cleaned = despike(spiked, RATE_HZ, 0.005)
    # Each spike becomes the mean of its neighbours: off by the curvature and noise only.
    np.testing.assert_allclose(cleaned, clean, atol=0.02)
    changed = np.flatnonzero(np.any(cleaned != spiked, axis=1))
    np.testing.assert_array_equal(changed, [500, 1700, 1703, 3000])


# ---------------------------------------------------------------------------------------------- rest, bias
def test_bias_is_the_mean_rate_over_the_rest_samples():
    sim = simulate_named("sequential_tilted", seed=4, sensor=SensorModel.typical_mems())
    trial = sim.trial
    bias1, bias2, rest = estimate_gyro_bias(trial)
    np.testing.assert_array_equal(rest, detect_rest(trial))
    assert rest.sum() > 2 * trial.sampling_rate_hz
    np.testing.assert_allclose(bias1, trial.gyr1[rest].mean(axis=0), atol=1e-15)
    np.testing.assert_allclose(bias2, trial.gyr2[rest].mean(axis=0), atol=1e-15)
    # ... and close to the simulated bias (0.005 rad/s noise averaged over the rest samples)
    np.testing.assert_allclose(bias1, sim.truth.gyr1_bias_rad_s, atol=1e-3)


def _step_trial(onset: int, n: int = 600) -> Trial:
    """Still sensors (noise only) until sample ``onset``, then both turning at 1 rad/s about gravity."""
    rng = np.random.default_rng(onset)
    gyr = 0.005 * rng.standard_normal((n, 3))
    gyr[onset:, 2] += 1.0  # about the vertical: the specific force does not turn (no tilt guard)
    acc = np.array([0.0, 0.0, 9.81]) + 0.03 * rng.standard_normal((n, 3))
    return Trial(acc1=acc, gyr1=gyr, acc2=acc.copy(), gyr2=gyr.copy(), sampling_rate_hz=RATE_HZ)


@pytest.mark.parametrize("onset", [300, 310, 324])
def test_rest_stops_a_quarter_to_half_a_window_before_a_motion(onset):
    """Windows of 0.5 s every 0.25 s, eroded by one step: the last rest sample lies 0.25-0.5 s before
    the motion (the old non-overlapping windows lost 0.5-1 s there)."""
    rest = detect_rest(_step_trial(onset))
    last = int(np.flatnonzero(rest).max())
    hop = 25  # half of a 0.5 s window at 100 Hz
    assert hop < onset - last <= 2 * hop
    assert rest[: last + 1].all() and not rest[last + 1 :].any()


def test_one_second_rests_at_the_ends_of_a_short_trial_give_the_bias():
    """A 10 s calibration with 1 s of rest at each end: the rest is found, the biases come out within
    the noise of 100 rest samples, and the axes are as good as with known biases. Before the
    overlapping windows the tilt guard and the erosion took 1-1.5 s at each end, nothing was left,
    and the biased trial gave errors of 3-60 deg."""
    problem = HingeAxisProblem()
    for seed in (1000, 1003):
        motion = make_motion("random_3d", duration_s=7.992, rest_s=0.999, seed=seed)
        sim = simulate(motion, sensor=SensorModel.typical_mems(RATE_HZ), seed=seed)
        found = rest_gyro_bias(sim.trial)
        assert found.rest_s >= 1.0 and found.phase_time_s.size == 2
        # 0.005 rad/s noise over 100 samples: 5e-4 rad/s; 4 of them
        np.testing.assert_allclose(found.bias1, sim.truth.gyr1_bias_rad_s, atol=2e-3)
        np.testing.assert_allclose(found.bias2, sim.truth.gyr2_bias_rad_s, atol=2e-3)
        estimate = problem.solve(sim.trial)
        assert estimate.bias_source == "rest" and estimate.identifiability == "unique"
        errors = [axis_angle_deg(estimate.j1, sim.truth.j1), axis_angle_deg(estimate.j2, sim.truth.j2)]
        assert max(errors) < 3.0 * min(estimate.j1_std_deg, estimate.j2_std_deg)


def test_a_short_pause_between_motions_is_no_rest_phase():
    """sequential_tilted seed 1 turns both segments together at up to 0.01 rad/s for 1.3 s between its
    two phases: still by every threshold (a slow turn about the vertical tilts nothing), it would
    enter the bias as a 0.5 s phase off by 0.006 rad/s. Interior phases need min_interior_phase_s."""
    sim = simulate_named("sequential_tilted", seed=1, sensor=SensorModel.typical_mems())
    found = rest_gyro_bias(sim.trial)
    assert found.phase_time_s.size == 2 and not found.drifting
    lenient = rest_gyro_bias(sim.trial, RestDetectionOptions(min_interior_phase_s=0.25))
    assert lenient.phase_time_s.size == 3
    middle = lenient.phase_mean[1] - np.concatenate([sim.truth.gyr1_bias_rad_s, sim.truth.gyr2_bias_rad_s])
    assert np.abs(middle).max() > 5e-3  # far beyond the 7e-4 rad/s noise of its 50 samples


def _drifting(sim, change1, change2):
    """The trial with gyroscope biases ramping linearly by change1, change2 (rad/s) over its length."""
    t = sim.trial
    ramp = ((t.time_s - t.time_s[0]) / (t.time_s[-1] - t.time_s[0]))[:, None]
    return t.replace(gyr1=t.gyr1 + ramp * change1, gyr2=t.gyr2 + ramp * change2)


def test_constant_biases_are_not_called_drifting():
    """The chi-square test at a 1e-3 false-alarm rate: none of 12 constant-bias trials is flagged."""
    for seed in range(12):
        sim = simulate_named("random_3d", seed=seed, sensor=SensorModel.typical_mems())
        found = rest_gyro_bias(sim.trial)
        assert found.phase_time_s.size == 2  # rest before and after the motion
        assert not found.drifting
        np.testing.assert_array_equal(found.change_rad_s, 0.0)
        np.testing.assert_array_equal(
            found.bias_at(sim.trial.time_s[:5]), np.tile(np.r_[found.bias1, found.bias2], (5, 1))
        )


def test_a_linear_drift_is_found_and_interpolated_between_the_rest_phases():
    sim = simulate_named("sequential_tilted", seed=1, sensor=SensorModel.typical_mems())
    change1, change2 = np.array([0.004, -0.002, 0.001]), np.array([0.0, 0.003, -0.005])
    trial = _drifting(sim, change1, change2)
    found = rest_gyro_bias(trial)
    assert found.drifting
    t = trial.time_s
    u = (found.phase_time_s - t[0]) / (t[-1] - t[0])  # ramp coordinate of the phase mid-times
    true_change = (u[-1] - u[0]) * np.concatenate([change1, change2])
    # Phase means of about 900 samples of 0.005 rad/s noise: std 1.7e-4 rad/s; 4.5 of them.
    np.testing.assert_allclose(found.change_rad_s, true_change, atol=8e-4)
    middle = np.array([0.5 * (t[0] + t[-1])])
    truth_middle = np.concatenate(
        [sim.truth.gyr1_bias_rad_s + 0.5 * change1, sim.truth.gyr2_bias_rad_s + 0.5 * change2]
    )
    np.testing.assert_allclose(found.bias_at(middle)[0], truth_middle, atol=8e-4)
    rate = np.concatenate([change1, change2]) / (t[-1] - t[0])
    np.testing.assert_allclose(found.bias_rate_at(middle)[0], rate, atol=8e-4 / (t[-1] - t[0]) * 2)
    np.testing.assert_array_equal(found.bias_rate_at(np.array([t[0]]))[0], 0.0)  # before the first phase


def test_automatic_cutoff_from_the_first_bins_and_the_total_equals_the_full_spectrum():
    """band_limit sums only the bins below 1.5 Hz one by one and takes the total from Parseval."""
    rng = np.random.default_rng(9)
    freqs = np.arange(4000) * 0.01
    top = int(np.searchsorted(freqs, AUTO_CUTOFF_BAND_HZ[1] / AUTO_CUTOFF_FACTOR)) + 2
    for _ in range(50):
        power = rng.exponential(size=freqs.size) * np.exp(-freqs / rng.uniform(0.05, 3.0))
        full = automatic_cutoff_hz(power, freqs, RATE_HZ)
        partial = automatic_cutoff_hz(power[:top], freqs[:top], RATE_HZ, total=float(power[1:].sum()))
        assert partial == full
