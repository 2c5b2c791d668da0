"""Findings about the recording itself: the estimator's data checks turned into advice."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from analysis import identifiability, recording_findings
from analysis.recording_advice import WANDER_SHARE
from design import SensorModel, simulate_named
from estimation import EstimationOptions, HingeAxisProblem
from estimation.exceptions import HingeAxisWarning


@pytest.fixture(scope="module")
def problem():
    return HingeAxisProblem()


def _codes(findings):
    return {f.code: f for f in findings}


def _solve(problem, trial):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        return problem.solve(trial)


def test_a_clean_recording_adds_no_findings(problem):
    sim = simulate_named("sequential_tilted", seed=0, sensor=SensorModel.typical_mems())
    estimate = _solve(problem, sim.trial)
    assert estimate.bias_source == "rest"
    assert recording_findings(estimate) == ()


def test_no_rest_phase_asks_for_one(problem):
    """Without rest the biases stay in the data; the advice is to record rest or pass the biases."""
    sim = simulate_named("random_3d", seed=0, rest_s=0.0, sensor=SensorModel.typical_mems())
    estimate = _solve(problem, sim.trial)
    assert estimate.bias_source == "none"
    found = _codes(recording_findings(estimate))["gyro_bias_rest"]
    assert not found.ok and "3 s of rest" in found.advice
    bias = estimate.bias_axis_std_deg
    assert f"{bias[0]:.2g} deg (j1)" in found.message
    # The biases turn the cross-check's orientations: its hinge residual shows as axis wander on this
    # rigid mount, and neither the reason nor the findings blame the mounts alone.
    [wander] = [reason for reason in estimate.reasons if "axis_wander_deg" in reason]
    assert "gyroscope biases left in the data" in wander
    assert "mounts" not in _codes(recording_findings(estimate))
    # Given biases leave nothing to advise.
    truth = sim.truth
    given = EstimationOptions(gyr1_bias_rad_s=truth.gyr1_bias_rad_s, gyr2_bias_rad_s=truth.gyr2_bias_rad_s)
    known = _solve(HingeAxisProblem(given), sim.trial)
    assert known.bias_source == "given" and "gyro_bias_rest" not in _codes(recording_findings(known))
    # Bias removal turned off: the user chose it, and the std has no bias part to quote.
    off = _solve(HingeAxisProblem(EstimationOptions(remove_gyro_bias=False)), sim.trial)
    assert "gyro_bias_rest" not in _codes(recording_findings(off))


def test_mounts_that_move_are_named_where_they_dominate_the_std(problem):
    sim = simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems(), mount="foam")
    estimate = _solve(problem, sim.trial)
    wander, std = estimate.axis_wander_deg, max(estimate.j1_std_deg, estimate.j2_std_deg)
    found = _codes(recording_findings(estimate)).get("mounts")
    assert wander is not None
    assert (found is not None) == (wander >= WANDER_SHARE * std)
    if found is not None:
        assert not found.ok and "fasten the IMUs" in found.advice


def test_a_saturated_gyroscope_asks_for_a_larger_range(problem):
    """`fast` with the gyroscope range at the 99th percentile of its rates: the values at the limit are
    left out, and the advice is a larger range; the accelerometers did not saturate."""
    sensor = SensorModel.typical_mems()
    unclipped = simulate_named("fast", seed=0, sensor=sensor)
    limit = float(np.percentile(np.abs(np.concatenate([unclipped.trial.gyr1, unclipped.trial.gyr2])), 99))
    sim = simulate_named("fast", seed=0, sensor=dataclasses.replace(sensor, gyr_range_rad_s=limit))
    estimate = _solve(problem, sim.trial)
    assert {name[:3] for name, _, _ in estimate.saturated_columns} == {"gyr"}
    assert all(abs(abs(value) - limit) < 1e-9 * limit for _, value, _ in estimate.saturated_columns)
    assert estimate.saturation_excluded_s > 0.0
    found = _codes(recording_findings(estimate))["saturation"]
    assert not found.ok and f"{limit:.4g} rad/s" in found.message
    assert f"{estimate.saturation_excluded_s:.2f} s" in found.message
    assert "gyroscope range" in found.advice and "accelerometer" not in found.advice
    clean = _solve(problem, unclipped.trial)
    assert clean.saturated_columns is None and "saturation" not in _codes(recording_findings(clean))


def test_a_removed_clock_offset_asks_for_synchronised_imus(problem):
    sim = simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems())
    trial = sim.trial
    late = trial.replace(gyr2=np.roll(trial.gyr2, 3, axis=0), acc2=np.roll(trial.acc2, 3, axis=0))
    estimate = _solve(problem, late)
    assert estimate.time_offset_s == pytest.approx(0.03)
    found = _codes(recording_findings(estimate))["clock_offset"]
    assert found.ok and "+30 ms" in found.message and "synchronise" in found.advice


def test_the_report_lists_the_recording_advice(problem):
    """The identifiability report's advice (the HTML report's "What to do") includes it."""
    sim = simulate_named("random_3d", seed=0, rest_s=0.0, sensor=SensorModel.typical_mems())
    report = identifiability(sim.trial, problem=problem)
    codes = [f.code for f in report.findings]
    assert codes[-1] == "gyro_bias_rest" and "R1_relative_motion" in codes
    assert any("3 s of rest" in advice for advice in report.advice)
    assert "advice: start and end the recording with 3 s of rest" in report.summary()
