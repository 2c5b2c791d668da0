"""The analyses of an estimate that removed a clock offset see the samples it was fitted to."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from analysis import aligned_trial, identifiability, report_residuals
from analysis.sensitivity_inputs import _frozen_options
from design import SensorModel, simulate_named
from estimation import EstimationOptions, HingeAxisProblem
from estimation.exceptions import DataWarning
from estimation.time_offset import shifted_trial


@pytest.fixture(scope="module")
def late():
    """IMU 2 three samples (30 ms) late, and its estimate (which removes the offset)."""
    sim = simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems())
    trial = sim.trial.replace(
        gyr2=np.roll(sim.trial.gyr2, 3, axis=0), acc2=np.roll(sim.trial.acc2, 3, axis=0)
    )
    problem = HingeAxisProblem()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        estimate = problem.solve(trial)
    assert estimate.time_offset_s == pytest.approx(0.03)
    return trial, estimate, problem


def test_the_aligned_trial_is_the_shifted_one_and_stays_so(late):
    trial, estimate, _ = late
    aligned = aligned_trial(trial, estimate)
    expected = shifted_trial(trial, 3)
    np.testing.assert_array_equal(aligned.gyr2, expected.gyr2)
    np.testing.assert_array_equal(aligned.gyr1, expected.gyr1)
    assert aligned_trial(aligned, estimate) is aligned  # applying it twice shifts once


def test_an_estimate_without_a_clock_offset_leaves_the_trial_alone():
    sim = simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems())
    estimate = HingeAxisProblem().solve(sim.trial)
    assert aligned_trial(sim.trial, estimate) is sim.trial


def test_the_residuals_of_the_report_are_those_the_estimate_fitted(late):
    trial, estimate, problem = late
    residuals = report_residuals(trial, estimate, problem)
    # Documented invariant: their RMS is the estimate's; on the unshifted samples it was 9 times larger.
    assert float(np.sqrt(np.mean(residuals.gyro_rad_s**2))) == pytest.approx(estimate.gyr_rms_rad_s, rel=1e-9)
    assert identifiability(trial, estimate, problem=problem).verdict == estimate.identifiability


def test_the_sensitivity_analysis_does_not_shift_again(late):
    _, estimate, problem = late
    assert _frozen_options(problem.options, estimate, lowpass=True).time_offset_s is None
    assert EstimationOptions().time_offset_s == "auto"
