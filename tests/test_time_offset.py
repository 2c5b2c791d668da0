"""A clock offset between the IMUs is found from the gyroscope constraint and removed by shifting."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from analysis import aligned_trial
from design import Protocol, SensorModel, simulate, simulate_named
from design.evaluation import draw_trial
from design.primitives import AxisTilt, Rest, SequentialRotation
from estimation import EstimationOptions, identify, time_offset
from estimation.exceptions import DataWarning, ExcitationWarning, HingeAxisWarning, OptionsError
from estimation.fractional_delay import delayed_columns
from estimation.geometry import axis_angle_deg, random_rotation
from estimation.lifted import reduced_constraint_basis
from estimation.moments import Features
from estimation.pairing import ORIENTATION_RESIDUAL_RATIO
from estimation.time_offset import (
    DECISIVE_LIFTED_COST_RATIO,
    FRACTIONAL_SHIFT_KEY,
    LARGE_OFFSET_COST_RATIO,
    continuous_offset,
    delayed_trial,
    find_large_time_offset,
    find_time_offset,
    find_time_offset_without_axes,
    lifted_shift_costs,
    shift_costs,
    shifted_trial,
)

RATE_HZ = 100.0


def _delayed(trial, samples: int):
    """IMU 2's samples delayed by ``samples`` (its sample k is the true one of k - samples)."""
    return trial.replace(gyr2=np.roll(trial.gyr2, samples, axis=0), acc2=np.roll(trial.acc2, samples, axis=0))


def _error_deg(estimate, truth) -> float:
    return max(axis_angle_deg(estimate.j1, truth.j1), axis_angle_deg(estimate.j2, truth.j2))


def test_the_cost_vanishes_at_the_shift_that_pairs_the_samples():
    rng = np.random.default_rng(0)
    gyr1 = rng.normal(0.0, 1.0, (600, 3))
    rotation = random_rotation(rng)
    j1 = np.array([0.0, 0.6, 0.8])
    gyr2 = np.roll(gyr1 @ rotation.T, 2, axis=0)  # the same rates in another frame, two samples late
    costs = shift_costs(gyr1, gyr2, j1, rotation @ j1, 0.005, 4)
    # Zero up to the rounding of the FFT correlations (1e-11 against costs above 1e3).
    assert costs[4 + 2] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.delete(costs, 6) > 1e3)
    found = find_time_offset(gyr1, gyr2, j1, rotation @ j1, 0.005, RATE_HZ)
    assert found.shift_samples == 2
    assert found.cost_ratio < 1e-12


def test_the_shifted_trial_pairs_imu1_sample_k_with_imu2_sample_k_plus_shift():
    sim = simulate_named("random_3d", seed=0, sensor=SensorModel())
    trial = sim.trial
    for shift in (3, -2):
        moved = shifted_trial(trial, shift)
        assert moved.n_samples == trial.n_samples - abs(shift)
        k = np.arange(5, 15)
        first = k if shift > 0 else k - shift
        np.testing.assert_array_equal(moved.gyr1[k], trial.gyr1[first])
        np.testing.assert_array_equal(moved.gyr2[k], trial.gyr2[first + shift])
        np.testing.assert_array_equal(moved.acc2[k], trial.acc2[first + shift])
        np.testing.assert_array_equal(moved.time_s[k], trial.time_s[first])
    assert shifted_trial(trial, 0) is trial


@pytest.fixture(scope="module")
def rich_sim():
    return simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems())


@pytest.mark.parametrize("samples", [3, -2])
def test_an_offset_clock_is_found_and_removed(rich_sim, samples):
    late = _delayed(rich_sim.trial, samples)
    with pytest.warns(DataWarning, match="clocks are offset"):
        estimate = identify(late)
    ignored = identify(late, EstimationOptions(time_offset_s=None))
    # Ignored, 30 (20) ms move the axes by 2.1 (1.3) deg; removed, the error is that of the synchronous
    # trial (0.075 deg), within its reported std.
    assert _error_deg(ignored, rich_sim.truth) > 0.5
    assert estimate.time_offset_s == pytest.approx(samples / RATE_HZ)
    assert _error_deg(estimate, rich_sim.truth) < 0.15
    assert _error_deg(estimate, rich_sim.truth) < 3.0 * max(estimate.j1_std_deg, estimate.j2_std_deg)
    assert any("clocks are offset" in reason for reason in estimate.reasons)
    assert estimate.n_samples == rich_sim.trial.n_samples
    assert estimate.to_dict()["time_offset_s"] == estimate.time_offset_s
    assert "Clock offset removed" in estimate.summary()
    given = identify(late, EstimationOptions(time_offset_s=samples / RATE_HZ))
    np.testing.assert_allclose(given.j1, estimate.j1, atol=1e-9)
    assert given.time_offset_s == estimate.time_offset_s


def test_synchronous_imus_are_not_shifted(rich_sim):
    assert identify(rich_sim.trial).time_offset_s is None
    foam = simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems(), mount="foam")
    # A soft mount lags its segment a little and violates the hinge model: the search runs, finds no offset.
    assert identify(foam.trial).time_offset_s is None


def test_the_option_is_checked():
    for bad in ("yes", True, float("nan")):
        with pytest.raises(OptionsError, match="time_offset_s"):
            EstimationOptions(time_offset_s=bad)
    assert EstimationOptions(time_offset_s=-0.01).time_offset_s == -0.01


def test_an_offset_of_one_sample_is_removed(rich_sim):
    """10 ms at 100 Hz: on the rates low-passed as the solver's samples are, one whole sample lowers
    the cost to 0.30 (0.77 on the raw rates), and the offset is removed."""
    late = _delayed(rich_sim.trial, 1)
    with pytest.warns(DataWarning, match="clocks are offset"):
        estimate = identify(late)
    ignored = identify(late, EstimationOptions(time_offset_s=None))
    assert estimate.time_offset_s * RATE_HZ == pytest.approx(1.0, abs=0.05)
    assert _error_deg(ignored, rich_sim.truth) > 0.3
    assert _error_deg(estimate, rich_sim.truth) < 3.0 * max(estimate.j1_std_deg, estimate.j2_std_deg)


@pytest.mark.parametrize("samples", [2.4, -1.6])
def test_an_offset_that_is_not_a_whole_number_of_samples_is_removed(rich_sim, samples):
    """IMU 2 late by 24 ms (early by 16 ms) at 100 Hz: whole samples re-paired, the fraction interpolated."""
    trial = rich_sim.trial
    late = trial.replace(
        gyr2=delayed_columns(trial.gyr2, samples), acc2=delayed_columns(trial.acc2, samples)
    ).segment(16, trial.n_samples - 16)  # the delay's ends extrapolate: left out
    ignored = identify(late, EstimationOptions(time_offset_s=None))
    with pytest.warns(DataWarning, match="clocks are offset"):
        estimate = identify(late)
    assert estimate.time_offset_s * RATE_HZ == pytest.approx(samples, abs=0.05)
    assert _error_deg(estimate, rich_sim.truth) < 3.0 * max(estimate.j1_std_deg, estimate.j2_std_deg)
    assert _error_deg(ignored, rich_sim.truth) > 3.0 * _error_deg(estimate, rich_sim.truth)
    # The analyses see the same pairing: whole samples re-paired, the fraction in the metadata.
    aligned = aligned_trial(late, estimate)
    whole = round(estimate.time_offset_s * RATE_HZ)
    assert aligned.n_samples == late.n_samples - abs(whole)
    fraction = aligned.metadata.get(FRACTIONAL_SHIFT_KEY, 0.0)
    assert whole + fraction == pytest.approx(estimate.time_offset_s * RATE_HZ, abs=1e-9)
    # A known offset given in seconds is applied as it is, fraction included.
    given = identify(late, EstimationOptions(time_offset_s=samples / RATE_HZ))
    assert given.time_offset_s == pytest.approx(samples / RATE_HZ, rel=1e-12)
    assert _error_deg(given, rich_sim.truth) < 3.0 * max(given.j1_std_deg, given.j2_std_deg)


def test_the_continuous_offset_is_found_at_the_true_axes():
    """White noise only (no bias to remove), IMU 2 1.7 samples late: found to 0.02 samples."""
    sim = simulate_named("random_3d", seed=0, sensor=SensorModel())
    trial, truth = sim.trial, sim.truth
    late = delayed_columns(trial.gyr2, 1.7)[16:-16]
    found, ratio = continuous_offset(trial.gyr1[16:-16], late, truth.j1, truth.j2, 0.005, RATE_HZ)
    assert found == pytest.approx(1.7, abs=0.02) and ratio < 0.5  # the rest: white noise
    found, ratio = continuous_offset(trial.gyr1, trial.gyr2, truth.j1, truth.j2, 0.005, RATE_HZ)
    assert found == pytest.approx(0.0, abs=0.02) and ratio == pytest.approx(1.0, abs=0.01)


def test_a_fraction_of_a_sample_adds_to_one_already_applied(rich_sim):
    trial = rich_sim.trial
    once = delayed_trial(trial, 1.3)
    assert once.n_samples == trial.n_samples - 1 and once.metadata[FRACTIONAL_SHIFT_KEY] == pytest.approx(0.3)
    twice = delayed_trial(once, 0.4)  # 0.3 + 0.4: one more whole sample, -0.3 left
    assert twice.n_samples == trial.n_samples - 2
    assert twice.metadata[FRACTIONAL_SHIFT_KEY] == pytest.approx(-0.3)
    assert delayed_trial(trial, 0.0) is trial


def test_the_lifted_shift_costs_are_the_lifted_minimum_at_each_pairing():
    """Equal to the lifted solve of the paired samples, shift by shift; zero at an exact hinge's pairing."""
    rng = np.random.default_rng(1)
    gyr1, gyr2 = rng.normal(0.0, 1.0, (300, 3)), rng.normal(0.0, 1.0, (300, 3))
    costs = lifted_shift_costs(gyr1, gyr2, 7)
    particular, null = reduced_constraint_basis()
    for shift in range(-7, 8):
        first, second = (
            (gyr1[: 300 - shift], gyr2[shift:]) if shift >= 0 else (gyr1[-shift:], gyr2[: 300 + shift])
        )
        features = Features.from_signals(first, second, np.zeros_like(first), np.zeros_like(first))
        g = features.gyro @ features.gyro.T / first.shape[0]
        b = null.T @ g @ particular
        expected = particular @ g @ particular - b @ np.linalg.pinv(null.T @ g @ null) @ b
        assert costs[7 + shift] == pytest.approx(expected, rel=1e-10)
    # An exact hinge (w2 = R (w1 + joint rate j1)), IMU 2 three samples late: zero only there.
    rotation, j1 = random_rotation(rng), np.array([0.0, 0.6, 0.8])
    joint_rate = rng.normal(0.0, 1.0, (300, 1))
    late = np.roll((gyr1 + joint_rate * j1) @ rotation.T, 3, axis=0)
    costs = lifted_shift_costs(gyr1, late, 7)
    assert costs[7 + 3] < 1e-12
    assert np.all(np.delete(costs, 10) > 1.0)


@pytest.mark.parametrize("samples", [130, -45])
def test_an_offset_beyond_the_axis_search_is_found_without_axes(rich_sim, samples):
    """1.3 s late (0.45 s early): the unshifted fit is not identifiable and far off; the shift is found,
    and only the shifted solve's warnings are given."""
    late = _delayed(rich_sim.trial, samples)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        ignored = identify(late, EstimationOptions(time_offset_s=None))
    assert _error_deg(ignored, rich_sim.truth) > 20.0  # 40-48 deg
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        estimate = identify(late)
    assert estimate.time_offset_s == pytest.approx(samples / RATE_HZ)
    assert estimate.identifiability == "unique"
    assert _error_deg(estimate, rich_sim.truth) < 3.0 * max(estimate.j1_std_deg, estimate.j2_std_deg)
    messages = [str(w.message) for w in caught if issubclass(w.category, HingeAxisWarning)]
    assert sum("clocks are offset" in m for m in messages) == 1
    # The unshifted fit's "not identifiable" describes samples paired wrongly: held back.
    assert not any(issubclass(w.category, ExcitationWarning) for w in caught)
    assert all(w.filename == __file__ for w in caught if issubclass(w.category, HingeAxisWarning))


def test_the_large_search_leaves_offsets_within_the_axis_search_alone(rich_sim):
    gyr1, gyr2 = rich_sim.trial.gyr1, rich_sim.trial.gyr2
    assert find_large_time_offset(gyr1, gyr2, RATE_HZ) is None
    assert find_large_time_offset(gyr1, np.roll(gyr2, 15, axis=0), RATE_HZ) is None  # 0.15 s: the axes'
    assert find_large_time_offset(gyr1, np.roll(gyr2, 40, axis=0), RATE_HZ) == 40


def test_the_search_without_axes_takes_a_near_shift_only_where_it_is_decisive(rich_sim):
    """Within the axis search's 0.2 s, only a lifted cost that falls to a quarter or less counts."""
    gyr1, gyr2 = rich_sim.trial.gyr1, rich_sim.trial.gyr2
    late = np.roll(gyr2, 15, axis=0)
    assert find_time_offset_without_axes(gyr1, gyr2, RATE_HZ) is None
    assert find_time_offset_without_axes(gyr1, late, RATE_HZ) == 15
    costs = lifted_shift_costs(gyr1, late, 20)
    assert costs[20 + 15] <= DECISIVE_LIFTED_COST_RATIO * costs[20]
    assert find_time_offset_without_axes(gyr1, np.roll(gyr2, 40, axis=0), RATE_HZ) == 40


@pytest.mark.parametrize(("seed", "duration_s"), [(1, 8.0), (4, 8.0), (5, 5.0)])
def test_an_offset_that_turned_a_short_trials_axes_is_found_without_axes(seed, duration_s):
    """100 ms of offset on 5-8 s of rigid random_3d: the first fit came out 8-55 deg off (seed 1:
    `up_to_sign` 54 deg off at a std of 3.5 deg), and at its axes the gyroscope cost showed no
    offset; two of the fits named misread gyroscope axes that were never misread. The lifted cost
    falls to 0.01 at the offset, which is found and removed."""
    sim = simulate_named("random_3d", seed=seed, duration_s=duration_s, sensor=SensorModel.typical_mems())
    late = _delayed(sim.trial, 10)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        ignored = identify(late, EstimationOptions(time_offset_s=None))
        estimate = identify(late)
    assert _error_deg(ignored, sim.truth) > 5.0
    assert estimate.time_offset_s == pytest.approx(0.1, abs=0.01)
    assert estimate.identifiability == "unique"
    assert _error_deg(estimate, sim.truth) < max(0.5, 3.0 * max(estimate.j1_std_deg, estimate.j2_std_deg))
    assert not any("read" in reason and "gyroscope" in reason for reason in estimate.reasons)


def test_the_shifted_trial_lists_the_rows_either_imu_had_filled(rich_sim):
    trial = rich_sim.trial.replace(metadata={"filled_samples": [2, 10, 500]})
    # IMU 1's row k + 3 and IMU 2's row k + 3 + 4 share row k: rows 10 and 500 of either IMU.
    moved = shifted_trial(trial.segment(3, trial.n_samples), 4)
    assert moved.metadata["filled_samples"] == [3, 7, 493, 497]
    assert shifted_trial(trial, -2).metadata["filled_samples"] == [0, 2, 8, 10, 498, 500]


def test_a_long_trial_is_searched_without_axes_on_every_kth_sample(rich_sim):
    """Subsampled pairs keep the hinge constraint: the shift is found to k samples (here k = 3)."""
    gyr1, gyr2 = rich_sim.trial.gyr1, rich_sim.trial.gyr2
    late = np.roll(gyr2, 130, axis=0)
    whole = find_large_time_offset(gyr1, late, RATE_HZ)
    thinned = find_large_time_offset(gyr1, late, RATE_HZ, max_samples=rich_sim.trial.n_samples // 3 + 1)
    assert whole == 130
    assert thinned is not None and thinned % 3 == 0 and abs(thinned - 130) <= 3


def test_a_long_trial_is_searched_to_a_fraction_on_its_busiest_block(monkeypatch):
    """Above CONTINUOUS_SAMPLES rows only the block with the most rate is searched (here 2,000 of the
    5,969 rows): the offset comes out the same."""
    sim = simulate_named("random_3d", seed=0, sensor=SensorModel())
    trial, truth = sim.trial, sim.truth
    gyr1, late = trial.gyr1[16:-16], delayed_columns(trial.gyr2, 1.7)[16:-16]
    monkeypatch.setattr(time_offset, "CONTINUOUS_SAMPLES", 2000)
    found, _ = continuous_offset(gyr1, late, truth.j1, truth.j2, 0.005, RATE_HZ)
    assert found == pytest.approx(1.7, abs=0.02)


def test_glitches_do_not_hide_an_offset_of_a_fraction_of_a_sample(rich_sim):
    """Ten data-link glitches of 20 rad/s per gyroscope: their squares would outweigh the motion in
    the cost of each shift; the search sees the rates despiked."""
    trial = rich_sim.trial
    late = trial.replace(
        gyr2=delayed_columns(trial.gyr2, 2.4), acc2=delayed_columns(trial.acc2, 2.4)
    ).segment(16, trial.n_samples - 16)
    rng = np.random.default_rng(4)
    gyr1, gyr2 = late.gyr1.copy(), late.gyr2.copy()
    for gyr in (gyr1, gyr2):
        rows = rng.choice(np.arange(100, late.n_samples - 100), 10, replace=False)
        gyr[rows, rng.integers(0, 3, 10)] = rng.choice([-20.0, 20.0], 10)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        estimate = identify(late.replace(gyr1=gyr1, gyr2=gyr2))
    # 2.39 samples without the glitches; 2.33 with them (despiked values are their neighbours' mean).
    # Without despiking the search found no offset.
    assert estimate.time_offset_s * RATE_HZ == pytest.approx(2.4, abs=0.1)
    assert _error_deg(estimate, rich_sim.truth) < 3.0 * max(estimate.j1_std_deg, estimate.j2_std_deg)


def test_glitches_alone_give_no_offset_and_no_mention():
    """Ten glitches of 10-30 per signal (rad/s or m/s^2) on a foam-mounted trial without an offset:
    neither a shift nor an offset "maybe" (before the searches saw despiked rates: "may lead IMU 1's
    by about 460 ms")."""
    trial = simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems(), mount="foam").trial
    rng = np.random.default_rng(5)
    signals = {name: getattr(trial, name).copy() for name in ("acc1", "gyr1", "acc2", "gyr2")}
    for values in signals.values():
        rows = rng.choice(values.shape[0], 10, replace=False)
        values[rows, rng.integers(0, 3, 10)] = rng.choice([-1.0, 1.0], 10) * rng.uniform(10.0, 30.0, 10)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        estimate = identify(trial.replace(**signals))
    assert estimate.time_offset_s is None and estimate.time_offset_segments is None
    assert not any("lag" in reason or "lead" in reason for reason in estimate.reasons)


def test_a_trial_whose_axes_are_not_identified_with_or_without_the_shift_gets_no_offset():
    """0.6 s (60 samples) of skin-mounted `random_3d`: `not_identifiable`, and the cost at its
    arbitrary axes fell to half at -13 samples, which was applied as a 131 ms "offset" although the
    fit with it identified nothing either and fitted the gyroscopes no better (the clocks are
    synchronous). The pairing check is off, so that only the search at the axes can find an offset."""
    sim = simulate_named("random_3d", seed=0, mount="skin", duration_s=5.0, sensor=SensorModel.typical_mems())
    short = sim.trial.segment(1000, 1060)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        estimate = identify(short, EstimationOptions(pairing_check=False))
        unshifted = identify(short, EstimationOptions(time_offset_s=0.0))
        shifted = identify(shifted_trial(short, -13), EstimationOptions(time_offset_s=0.0))
    assert unshifted.identifiability == shifted.identifiability == "not_identifiable"
    assert shifted.gyr_rms_rad_s > unshifted.gyr_rms_rad_s
    assert estimate.identifiability == "not_identifiable" and estimate.time_offset_s is None
    assert not any("clocks are offset" in reason for reason in estimate.reasons)


def test_an_offset_a_foam_mount_hid_is_found_on_the_low_passed_rates():
    """IMU 2 late by 120 ms on 15 s of foam-mounted random motion. On the raw rates the mount's
    10.5 Hz wobble dominated the cost of every shift and the offset was not found (12.5 deg off); the
    searches see the rates low-passed as the solver's samples are."""
    sim = simulate_named(
        "random_3d", seed=4, duration_s=15.0, sensor=SensorModel.typical_mems(), mount="foam"
    )
    late = _delayed(sim.trial, 12).segment(12, sim.trial.n_samples)  # rows without a partner cut
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        ignored = identify(late, EstimationOptions(time_offset_s=None))
        estimate = identify(late)
    # Placed 10.5 samples late: the wobble leaves the minimum broad.
    assert estimate.time_offset_s * RATE_HZ == pytest.approx(12.0, abs=2.0)
    assert _error_deg(ignored, sim.truth) > 8.0
    assert _error_deg(estimate, sim.truth) < 3.0
    assert _error_deg(estimate, sim.truth) < 3.0 * max(estimate.j1_std_deg, estimate.j2_std_deg)


def test_a_pairing_the_relative_orientation_does_not_confirm_is_not_made():
    """15 s of sequential motion on foam, synchronous: the gyroscope constraint fits better with IMU 2
    shifted by 18 samples (the foam's wobble), but the relative orientation does not fit a hinge better
    with it; the samples stay paired and the reason says why (before: shifted by 188 ms, j2 2.1 -> 4.2
    deg off)."""
    sim = simulate_named(
        "sequential_tilted", seed=4, duration_s=15.0, sensor=SensorModel.typical_mems(), mount="foam"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        estimate = identify(sim.trial)
        shifted = identify(sim.trial, EstimationOptions(time_offset_s=0.18))
    assert estimate.time_offset_s is None and estimate.time_offset_segments is None
    # The shift, and the segments that try the same pairing from 22.7 s on, each turned down.
    turned_down = [reason for reason in estimate.reasons if "does not fit a hinge better" in reason]
    assert any(reason.startswith("IMU 2 shifted by +18 samples") for reason in turned_down)
    assert all("left paired as they are" in reason for reason in turned_down)
    # The shift the gyroscopes preferred: the relative orientation's hinge residual is not lower with it.
    residual, unshifted = shifted.crosscheck.residual_rms_deg, estimate.crosscheck.residual_rms_deg
    assert residual > ORIENTATION_RESIDUAL_RATIO * unshifted
    assert shifted.gyr_rms_rad_s < estimate.gyr_rms_rad_s
    assert _error_deg(estimate, sim.truth) < _error_deg(shifted, sim.truth)


def test_a_large_shift_must_fit_clearly_better():
    """15 s of vertical-plane motion on skin, synchronous: IMU 2 shifted by the motion's 2.47 s
    repetition fits the gyroscope constraint 2.2 times better; a shift beyond 0.2 s must fit 4 times
    better (the development recordings' large offsets: 6-1000 times)."""
    sim = simulate_named(
        "vertical_plane", seed=1, duration_s=15.0, sensor=SensorModel.typical_mems(), mount="skin"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        estimate = identify(sim.trial)
    assert estimate.time_offset_s is None and estimate.time_offset_segments is None
    [reason] = [reason for reason in estimate.reasons if "must fit it at least" in reason]
    assert reason.startswith("IMU 2 shifted by +247 samples")
    assert f"at least {1.0 / LARGE_OFFSET_COST_RATIO:.3g} times better" in reason


def test_a_pairing_that_pulls_the_common_rest_apart_is_not_made():
    """A designed sequential protocol on foam mounts: segment 1 swings, then segment 2 the same way
    2.25 s later. Pairing IMU 1's swing with IMU 2's fits the gyroscope constraint 5-6 times better and
    gave axes 87-89 deg off (`unique`) in 4 of 100 simulated recordings; it also leaves no rest with
    both segments still, which a clock offset cannot do. (Draw 21 served here until the axis-free
    search stopped taking a lowest cost at the end of its span for an offset; draw 43 still proposes
    the +225 samples.)"""
    protocol = Protocol(
        (
            Rest(1.5),
            SequentialRotation(1, 30.0, repetitions=1, seconds_per_way=0.75),
            SequentialRotation(2, 30.0, repetitions=1, seconds_per_way=0.75),
            AxisTilt(45.0, seconds=0.94),
            Rest(1.5),
        ),
        name="designed",
    )
    draw = draw_trial(np.random.SeedSequence(1).spawn(100)[43], 0.15, vary_lever_arm=True)
    sim = simulate(
        protocol.to_motion(seed=draw.seed), mounting1=draw.mounting1, mounting2=draw.mounting2,
        sensor=SensorModel.typical_mems(), seed=draw.seed, mount="foam",
    )  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        estimate = identify(sim.trial)
    assert estimate.time_offset_s is None and estimate.bias_source == "rest"
    [reason] = [reason for reason in estimate.reasons if "still together only" in reason]
    assert reason.startswith("IMU 2 shifted by +225 samples")
    assert _error_deg(estimate, sim.truth) < 3.0


def test_a_lowest_cost_at_the_end_of_the_search_span_is_no_offset():
    """One segment moving at a time: the axis-free cost falls towards the ends of its span (fewer
    samples overlap), which gave -5 s for an offset of 0.3 s, and the search at the axes, limited to
    0.2 s, then stopped at 0.2 s. The ends are no minimum: the axis-free search finds none, and the
    search at the axes widens its span until its lowest cost lies inside."""
    sim = simulate_named("sequential_tilted", seed=5, sensor=SensorModel.typical_mems())
    trial, s = sim.trial, 30
    lagged = trial.replace(
        acc1=trial.acc1[s:], gyr1=trial.gyr1[s:], acc2=trial.acc2[:-s], gyr2=trial.gyr2[:-s], time_s=None
    )
    unshifted = identify(lagged, EstimationOptions(time_offset_s=None))
    gyr1, gyr2 = lagged.gyr1 - unshifted.gyr1_bias_rad_s, lagged.gyr2 - unshifted.gyr2_bias_rad_s
    assert time_offset.find_large_time_offset(gyr1, gyr2, 100.0) is None
    found = time_offset.find_time_offset(gyr1, gyr2, unshifted.j1, unshifted.j2, 0.005, 100.0)
    assert found.shift_samples == s
    with pytest.warns(DataWarning, match="IMU 2's samples lag IMU 1's by about 29[0-9] ms"):
        estimate = identify(lagged)
    assert estimate.time_offset_s == pytest.approx(0.3, abs=0.01)
