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
from estimation.unfit_ends import WINDOW_S, find_unfit_ends, find_unfit_ends_in_orientation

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


# ---------------------------------------------------------------------- in the relative orientation
def _edges(n_windows: int) -> np.ndarray:
    return WINDOW_S * np.arange(n_windows + 1, dtype=float)


def test_an_unfit_start_in_the_orientation_runs_while_it_stays_above_the_lower_ratio():
    time_s = np.arange(0.0, 40.0, 1.0 / RATE_HZ)
    # 20 windows of 2 s: a start that begins above 4 x the median window and dips to 3.3 (above 2.5)
    ratios = np.r_[4.8, 3.9, 7.5, 3.3, 3.8, 1.1, np.ones(14)]
    found = find_unfit_ends_in_orientation(_edges(20), 0.7 * ratios, time_s)
    assert (found.start, found.stop) == (int(10.0 * RATE_HZ), time_s.size)
    assert found.ratio == pytest.approx(3.3) and found.measure == "orientation misalignment"
    # the same at the end
    found = find_unfit_ends_in_orientation(_edges(20), 0.7 * ratios[::-1], time_s)
    assert (found.start, found.stop) == (0, int(30.0 * RATE_HZ))


def test_no_unfit_end_in_the_orientation_without_a_start_above_the_upper_ratio():
    time_s = np.arange(0.0, 40.0, 1.0 / RATE_HZ)
    edges = _edges(20)
    # the clean recordings' largest window ratio is 2.3; a run must begin at the first window
    assert find_unfit_ends_in_orientation(edges, np.r_[2.3, 2.3, np.ones(18)], time_s) is None
    assert find_unfit_ends_in_orientation(edges, np.r_[1.0, 9.0, 9.0, np.ones(17)], time_s) is None
    # more than MAX_UNFIT_FRACTION of the trial: the trial as a whole does not fit
    assert find_unfit_ends_in_orientation(edges, np.r_[np.full(9, 9.0), np.ones(11)], time_s) is None
    assert find_unfit_ends_in_orientation(_edges(4), np.r_[9.0, 1.0, 1.0, 1.0], time_s[:800]) is None


def test_a_soft_mounted_start_the_gyroscopes_hide_is_found_in_the_orientation():
    """Foam mounts, rich motion without rest: IMU 2's first 10 s replaced by its own motion of 25-35 s.
    The gyroscope residual of that start stays within the foam's own misfit; the whole trial was
    not_identifiable, 50 deg off."""
    sim = simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems(), mount="foam", rest_s=0.0)
    trial = sim.trial
    rows, other = int(10.0 * RATE_HZ), int(25.0 * RATE_HZ)
    rng = np.random.default_rng(0)
    gyr2, acc2 = trial.gyr2.copy(), trial.acc2.copy()
    gyr2[:rows] = trial.gyr2[other : other + rows] + rng.normal(0.0, 0.005, (rows, 3))
    acc2[:rows] = trial.acc2[other : other + rows] + rng.normal(0.0, 0.03, (rows, 3))
    handled = trial.replace(gyr2=gyr2, acc2=acc2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        kept = identify(handled, EstimationOptions(exclude_unfit_ends=False))
        estimate = identify(handled)
    assert kept.identifiability == "not_identifiable" and _error_deg(kept, sim.truth) > 20.0
    assert estimate.fitted_rows == (rows, trial.n_samples)
    assert any("relative orientation" in reason for reason in estimate.reasons)
    assert estimate.identifiability == "unique"
    assert axis_angle_deg(estimate.j1, sim.truth.j1) < 3.0 * estimate.j1_std_deg
    assert axis_angle_deg(estimate.j2, sim.truth.j2) < 3.0 * estimate.j2_std_deg
    assert _error_deg(estimate, sim.truth) < 3.0
