"""Rows an IMU holds (repeats) while it moves are found and interpolated from its fresh rows."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from analysis import aligned_trial
from design import SensorModel, simulate_named
from estimation import EstimationOptions, identify
from estimation.exceptions import DataWarning, HingeAxisWarning
from estimation.geometry import axis_angle_deg
from estimation.held_samples import MOVING_RAD_S, find_held_samples


def _held(x: np.ndarray, factor: int) -> np.ndarray:
    """Every ``factor``-th row repeated over the next ``factor - 1`` (an IMU at 1 / factor the rate)."""
    return x[(np.arange(x.shape[0]) // factor) * factor]


def _error_deg(estimate, truth) -> float:
    return max(axis_angle_deg(estimate.j1, truth.j1), axis_angle_deg(estimate.j2, truth.j2))


@pytest.fixture(scope="module")
def fast_sim():
    return simulate_named("fast", seed=0, sensor=SensorModel.typical_mems())


def test_no_held_samples_in_simulated_recordings():
    for mount in (None, "foam", "skin"):
        sim = simulate_named("random_3d", seed=1, sensor=SensorModel.typical_mems(), mount=mount or "rigid")
        assert find_held_samples(sim.trial) is None


def test_held_rows_are_those_that_repeat_while_the_imu_moves(fast_sim):
    trial = fast_sim.trial
    held = trial.replace(gyr2=_held(trial.gyr2, 2), acc2=_held(trial.acc2, 2))
    found = find_held_samples(held)
    odd = np.arange(trial.n_samples) % 2 == 1
    moving = np.linalg.norm(trial.gyr2[::2], axis=1).repeat(2)[: trial.n_samples] > MOVING_RAD_S
    np.testing.assert_array_equal(found.held2, odd & moving)
    assert not found.held1.any()
    # The rows between fresh ones come back close to the true samples: the spline through the 50 Hz
    # fresh rows of a motion below 5 Hz (rates of a few rad/s).
    filled = found.filled(held)
    rows = np.flatnonzero(found.held2[:-8])
    assert np.max(np.abs(filled.gyr2[rows] - trial.gyr2[rows])) < 0.05
    assert np.max(np.abs(held.gyr2[rows] - trial.gyr2[rows])) > 0.5
    np.testing.assert_array_equal(filled.gyr2[~found.held2], held.gyr2[~found.held2])  # left as they are
    np.testing.assert_array_equal(filled.gyr1, trial.gyr1)


def test_a_still_sensor_that_repeats_its_values_is_not_holding(fast_sim):
    trial = fast_sim.trial
    still = np.round(trial.gyr1[:1000] * 0 + 0.01, 3)  # a constant reading below MOVING_RAD_S
    gyr1 = np.concatenate([still, trial.gyr1[1000:]])
    acc1 = np.concatenate([np.round(trial.acc1[:1000] * 0 + [0.0, 0.0, 9.81], 2), trial.acc1[1000:]])
    assert find_held_samples(trial.replace(gyr1=gyr1, acc1=acc1)) is None


def test_an_imu_at_half_the_rate_is_filled_before_the_fit(fast_sim):
    """IMU 2's rows held in pairs moved the axes by 0.8 deg and passed for a saturated gyroscope.

    Not filled, they also pass for a clock offset of half a sample (a held row lags by half a sample
    on average), whose removal takes the error to 0.07 deg; the test compares without it."""
    trial = fast_sim.trial
    held = trial.replace(gyr2=_held(trial.gyr2, 2), acc2=_held(trial.acc2, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        kept = identify(held, EstimationOptions(fill_held_samples=False, time_offset_s=None))
    assert _error_deg(kept, fast_sim.truth) > 0.3
    assert any("range limit" in reason for reason in kept.reasons)
    with pytest.warns(DataWarning, match="held samples"):
        estimate = identify(held)
    assert estimate.held_samples == find_held_samples(held).counts()
    assert (
        estimate.held_samples[0] == 0 and estimate.held_samples[1] > 0.2 * trial.n_samples
    )  # half the motion
    assert _error_deg(estimate, fast_sim.truth) < 0.05
    assert _error_deg(estimate, fast_sim.truth) < 3.0 * max(estimate.j1_std_deg, estimate.j2_std_deg)
    assert not any("range limit" in reason for reason in estimate.reasons)
    assert estimate.to_dict()["held_samples"] == list(estimate.held_samples)
    np.testing.assert_array_equal(
        aligned_trial(held, estimate).gyr2, find_held_samples(held).filled(held).gyr2
    )
    assert aligned_trial(trial, identify(trial)) is trial
