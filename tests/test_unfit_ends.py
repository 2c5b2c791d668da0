"""A start or an end of a recording that does not fit the hinge at all is left out of the fit."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from analysis import aligned_trial
from design import SensorModel, simulate_named
from estimation import EstimationOptions, identify
from estimation.exceptions import DataWarning, HingeAxisWarning
from estimation.geometry import axis_angle_deg
from estimation.unfit_ends import WINDOW_S, find_unfit_ends

RATE_HZ = 100.0


def _error_deg(estimate, truth) -> float:
    return max(axis_angle_deg(estimate.j1, truth.j1), axis_angle_deg(estimate.j2, truth.j2))


@pytest.fixture(scope="module")
def sim():
    return simulate_named("random_3d", seed=3, sensor=SensorModel.typical_mems(), rest_s=2.0)


@pytest.fixture(scope="module")
def handled(sim):
    """IMU 2's first 12 s replaced by another motion of the sensor: it was not yet on its segment."""
    other = simulate_named("fast", seed=8, sensor=SensorModel.typical_mems(), rest_s=0.0).trial
    rows = 1200
    gyr2, acc2 = sim.trial.gyr2.copy(), sim.trial.acc2.copy()
    gyr2[:rows], acc2[:rows] = other.gyr2[:rows], other.acc2[:rows]
    return sim.trial.replace(gyr2=gyr2, acc2=acc2), rows


def test_an_unfit_start_is_found_at_the_true_axes(sim, handled):
    trial, rows = handled
    truth = sim.truth
    found = find_unfit_ends(trial.gyr1, trial.gyr2, truth.j1, truth.j2, RATE_HZ)
    window = int(WINDOW_S * RATE_HZ)
    assert abs(found.start - rows) <= window  # whole windows
    assert found.stop == trial.n_samples
    assert found.ratio > 30.0
    assert find_unfit_ends(sim.trial.gyr1, sim.trial.gyr2, truth.j1, truth.j2, RATE_HZ) is None


def test_the_estimate_leaves_the_unfit_start_out(sim, handled):
    trial, rows = handled
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        whole = identify(trial, EstimationOptions(exclude_unfit_ends=False))
    with pytest.warns(DataWarning, match="do not fit a hinge at all"):
        estimate = identify(trial)
    start, stop = estimate.fitted_rows
    assert abs(start - rows) <= int(WINDOW_S * RATE_HZ) and stop == trial.n_samples
    assert estimate.n_samples == trial.n_samples
    assert _error_deg(estimate, sim.truth) < 3.0 * max(estimate.j1_std_deg, estimate.j2_std_deg)
    assert _error_deg(whole, sim.truth) > 3.0 * _error_deg(estimate, sim.truth)
    assert "Rows fitted" in estimate.summary() and estimate.to_dict()["fitted_rows"] == [start, stop]
    aligned = aligned_trial(trial, estimate)
    np.testing.assert_array_equal(aligned.gyr2, trial.gyr2[start:stop])
    assert aligned_trial(aligned, estimate) is aligned


def test_no_unfit_ends_on_recordings_that_fit():
    for mount in ("rigid", "foam", "skin"):
        for name in ("random_3d", "sequential_tilted"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", HingeAxisWarning)
                estimate = identify(
                    simulate_named(name, seed=1, sensor=SensorModel.typical_mems(), mount=mount).trial
                )
            assert estimate.fitted_rows is None
