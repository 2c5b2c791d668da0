"""Accelerometer weights that allow for sensors tilting on their mounts (the axis wander's second use).

Known truth: small rotations drawn at random (the variance's closed form), the prepared trial itself
(what the tilt adds), and the simulator's foam mounts. On 15 s of foam-mounted ``sequential_tilted``
the foam's slow drift turns the gravity each sensor measures by about the axis wander; weighted as
rigid mounts, the accelerometer outweighed a gyroscope its model error had down-weighted, and one trial
came out 27 deg off with a 2.5 deg std.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from analysis import aligned_problem, aligned_trial
from design.simulator import SensorModel, simulate_named
from estimation import DataWarning, EstimationOptions, ExcitationWarning, HingeAxisProblem, OptionsError
from estimation.geometry import axis_angle_deg
from estimation.noise import mount_tilt_variance
from estimation.prepared import MIN_TILT_VARIANCE_GAIN, prepare_trial, with_mount_tilt, without_mount_tilt


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def test_the_tilt_variance_bounds_the_projection_error_of_tilting_sensors():
    """Each sensor turned by an isotropic small rotation of std c per component: the residual's error
    has variance c^2 (|a1 x j1|^2 + |a2 x j2|^2) (sampling error 0.3 % at 2e5 draws, second order
    ~c^2 = 1e-4), the axis as one sensor sees it against the other turns by 2 c RMS, and the bound
    for that wander is c^2 (|a1|^2 + |a2|^2)."""
    rng = np.random.default_rng(7)
    c, n = 0.01, 200_000
    a1, a2 = np.array([0.3, -1.2, 9.7]), np.array([2.0, 0.5, -9.1])
    j1, j2 = _unit(np.array([0.2, 0.9, -0.4])), _unit(np.array([-0.6, 0.1, 0.8]))
    turn1 = Rotation.from_rotvec(c * rng.standard_normal((n, 3)))
    turn2 = Rotation.from_rotvec(c * rng.standard_normal((n, 3)))
    # a sensor turned by R relative to its segment measures R' a
    error = (turn1.inv().apply(a1) @ j1 - a1 @ j1) - (turn2.inv().apply(a2) @ j2 - a2 @ j2)
    exact = c**2 * (np.sum(np.cross(a1, j1) ** 2) + np.sum(np.cross(a2, j2) ** 2))
    assert np.mean(error**2) == pytest.approx(exact, rel=0.02)
    # the same axis seen through the two turned sensors
    seen1, seen2 = turn1.apply(j1), turn2.apply(j1)
    angles = np.arccos(np.clip(np.einsum("ij,ij->i", seen1, seen2), -1.0, 1.0))
    wander = float(np.sqrt(np.mean(angles**2)))
    assert wander == pytest.approx(2.0 * c, rel=0.01)
    acc = np.concatenate([a1, -a2])[:, None]
    bound = mount_tilt_variance(acc, wander)
    assert bound.shape == (1,)
    assert bound[0] == pytest.approx(c**2 * (a1 @ a1 + a2 @ a2), rel=0.02)
    assert bound[0] >= np.mean(error**2)


def test_the_tilt_enters_the_variances_only_where_it_matters():
    sim = simulate_named("sequential_tilted", seed=0, duration_s=15.0)
    data = prepare_trial(sim.trial, EstimationOptions())
    assert data.acc_tilt_deg == 0.0
    assert with_mount_tilt(data, 0.01) is data  # far below MIN_TILT_VARIANCE_GAIN
    tilted = with_mount_tilt(data, 2.0)
    added = mount_tilt_variance(data.features.acc, math.radians(2.0))
    np.testing.assert_array_equal(tilted.acc_variance, data.acc_variance + added)
    assert np.median(added / data.acc_variance) >= MIN_TILT_VARIANCE_GAIN
    assert tilted.acc_tilt_deg == 2.0
    assert tilted.features is data.features and tilted.noise == data.noise
    thin = tilted.thinned(200)
    np.testing.assert_array_equal(thin.acc_variance, tilted.acc_variance[:: thin.step])
    # Undone, the variances of a rigid mount come back (to rounding: the tilt's share is added and
    # subtracted), and data that allow for no tilt are returned as they are.
    rigid = without_mount_tilt(tilted)
    np.testing.assert_allclose(rigid.acc_variance, data.acc_variance, rtol=1e-12)
    assert rigid.acc_tilt_deg == 0.0 and rigid.features is data.features
    assert without_mount_tilt(data) is data


def _errors_over_std(estimate, truth) -> tuple[list[float], list[float]]:
    errors = [axis_angle_deg(estimate.j1, truth.j1), axis_angle_deg(estimate.j2, truth.j2)]
    return errors, [e / s for e, s in zip(errors, (estimate.j1_std_deg, estimate.j2_std_deg), strict=True)]


def test_foam_sequential_calibrations_are_fitted_again_with_the_tilt():
    """Six 15 s foam-mounted sequential_tilted trials (white-noise sensors): as rigid mounts the RMS
    error is 11.5 deg, up to 27 deg at 9 stds (one trial too uncertain); allowing for the tilt,
    1.6 deg and within 0.9 stds (1.9 deg within 1.3 stds before the combined std bounded any
    correlation and the wander was measured while the sensors move). The pairing check is off in the
    comparison: it finds the 27 deg trial, whose cross-check is not available, to depend on the
    pairing (a fit with IMU 2 20 ms early explains the gyroscopes better 16 deg away), and makes it
    `not_identifiable`."""
    problem = HingeAxisProblem()
    rigid_weights = HingeAxisProblem(EstimationOptions(wander_acc_weights=False, pairing_check=False))
    errors, z, errors_before, z_before = [], [], [], []
    for seed in range(6):
        sim = simulate_named("sequential_tilted", seed=seed, duration_s=15.0, mount="foam")
        estimate = problem.solve(sim.trial)
        assert estimate.identifiability == "unique"
        assert estimate.acc_tilt_deg is not None and estimate.acc_tilt_deg > 0.5
        assert any("acc_tilt_deg" in reason for reason in estimate.reasons)
        e, r = _errors_over_std(estimate, sim.truth)
        errors += e
        z += r
        with warnings.catch_warnings():
            # without the tilt seed 5 is 8.6 deg off and "too uncertain" (std 11 deg)
            warnings.simplefilter("ignore", ExcitationWarning)
            before = rigid_weights.solve(sim.trial)
        assert before.acc_tilt_deg is None
        errors_before += [axis_angle_deg(before.j1, sim.truth.j1), axis_angle_deg(before.j2, sim.truth.j2)]
        if before.j1_std_deg is not None:
            z_before += _errors_over_std(before, sim.truth)[1]
    assert math.sqrt(np.mean(np.square(errors))) < 3.0 and max(z) < 3.0
    # what the tilt corrects
    assert math.sqrt(np.mean(np.square(errors_before))) > 6.0 and max(z_before) > 5.0


def test_the_tilt_is_reported():
    sim = simulate_named("sequential_tilted", seed=3, duration_s=15.0, mount="foam")
    estimate = HingeAxisProblem().solve(sim.trial)
    assert "accelerometer weights allow for a mount tilt" in estimate.summary()
    assert json.loads(json.dumps(estimate.to_dict()))["acc_tilt_deg"] == estimate.acc_tilt_deg
    # Under rigid weights the fit depends on the pairing of the samples (the pairing check makes it
    # not identifiable): the check is off here, where the summary's tilt line is the subject.
    off = HingeAxisProblem(EstimationOptions(wander_acc_weights=False, pairing_check=False)).solve(sim.trial)
    assert "mount tilt" not in off.summary() and off.to_dict()["acc_tilt_deg"] is None


def test_rigid_mounts_and_one_sensor_kind_are_untouched():
    """No wander on rigid mounts: the option changes nothing; without the gyroscope there is no first
    fit's wander to allow for."""
    sim = simulate_named("sequential_tilted", seed=0, sensor=SensorModel.typical_mems())
    on = HingeAxisProblem().solve(sim.trial)
    off = HingeAxisProblem(EstimationOptions(wander_acc_weights=False)).solve(sim.trial)
    assert on.acc_tilt_deg is None
    np.testing.assert_array_equal(on.j1, off.j1)
    np.testing.assert_array_equal(on.j2, off.j2)
    soft = simulate_named("sequential_tilted", seed=3, duration_s=15.0, mount="foam")
    gyro_only = HingeAxisProblem(EstimationOptions(use_accelerometer=False)).solve(soft.trial)
    assert gyro_only.acc_tilt_deg is None


def test_the_option_must_be_a_bool():
    with pytest.raises(OptionsError, match="wander_acc_weights must be True or False"):
        EstimationOptions(wander_acc_weights="yes")
    assert EstimationOptions().to_dict()["wander_acc_weights"] is True
    assert dataclasses.replace(EstimationOptions(), wander_acc_weights=False).wander_acc_weights is False


def test_the_first_fits_warnings_are_not_given_again():
    """Without rest the biases stay in the data: both fits say so, and the user is told once."""
    sim = simulate_named("sequential_tilted", seed=0, duration_s=15.0, rest_s=0.0, mount="foam")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        estimate = HingeAxisProblem().solve(sim.trial)
    assert estimate.acc_tilt_deg is not None  # fitted twice
    no_rest = [w for w in caught if "no rest phase" in str(w.message)]
    assert len(no_rest) == 1 and issubclass(no_rest[0].category, DataWarning)


def test_a_given_tilt_gives_the_estimate_the_wander_found():
    """The tilt the axis wander found, given from the start (EstimationOptions.acc_tilt_deg), reaches
    the same minimum (the model error is estimated again after the tilt either way), and the analysis
    layer's problem for the estimate weights the samples as its fit did."""
    sim = simulate_named("sequential_tilted", seed=3, duration_s=15.0, mount="foam")
    problem = HingeAxisProblem()
    found = problem.solve(sim.trial)
    given = HingeAxisProblem(EstimationOptions(acc_tilt_deg=found.acc_tilt_deg)).solve(sim.trial)
    assert given.acc_tilt_deg == found.acc_tilt_deg
    assert axis_angle_deg(given.j1, found.j1) < 0.05 and axis_angle_deg(given.j2, found.j2) < 0.05
    assert any("EstimationOptions.acc_tilt_deg" in reason for reason in given.reasons)
    weighted = aligned_problem(problem, found)
    assert weighted.options.acc_tilt_deg == found.acc_tilt_deg and not weighted.options.wander_acc_weights
    trial = aligned_trial(sim.trial, found)
    scale = np.max(np.abs(found.fisher))
    aligned = weighted.evaluate(trial, found.j1, found.j2).information.fisher
    plain = problem.evaluate(trial, found.j1, found.j2).information.fisher
    assert np.max(np.abs(aligned - found.fisher)) < 0.01 * scale
    assert np.max(np.abs(plain - found.fisher)) > 0.1 * scale  # rigid weights: another information
    rigid = simulate_named("sequential_tilted", seed=0, duration_s=15.0)
    assert aligned_problem(problem, problem.solve(rigid.trial)) is problem


def test_a_given_tilt_must_be_a_non_negative_angle():
    for bad in (-1.0, float("nan"), "2", True):
        with pytest.raises(OptionsError, match="acc_tilt_deg must be None or a mount tilt"):
            EstimationOptions(acc_tilt_deg=bad)
    assert EstimationOptions(acc_tilt_deg=2).acc_tilt_deg == 2.0


def test_the_sensitivity_holds_the_tilt_fixed():
    """Perturbed re-solves keep the estimate's tilt (or none), as they keep its model error."""
    from analysis.sensitivity_inputs import _frozen_options

    sim = simulate_named("sequential_tilted", seed=3, duration_s=15.0, mount="foam")
    estimate = HingeAxisProblem().solve(sim.trial)
    frozen = _frozen_options(EstimationOptions(), estimate, lowpass=True)
    assert frozen.acc_tilt_deg == estimate.acc_tilt_deg and not frozen.wander_acc_weights
    rigid = HingeAxisProblem().solve(simulate_named("sequential_tilted", seed=0, duration_s=15.0).trial)
    frozen = _frozen_options(EstimationOptions(), rigid, lowpass=True)
    assert frozen.acc_tilt_deg is None and not frozen.wander_acc_weights


def test_a_given_zero_tilt_keeps_the_rigid_weights():
    sim = simulate_named("sequential_tilted", seed=3, duration_s=15.0, mount="foam")
    # The pairing check, which makes this rigid-weight fit not identifiable, is off in both.
    zero = HingeAxisProblem(EstimationOptions(acc_tilt_deg=0.0, pairing_check=False)).solve(sim.trial)
    rigid = HingeAxisProblem(EstimationOptions(wander_acc_weights=False, pairing_check=False)).solve(
        sim.trial
    )
    assert zero.acc_tilt_deg is None and zero.axis_wander_deg is not None
    np.testing.assert_array_equal(zero.j1, rigid.j1)
    np.testing.assert_array_equal(zero.j2, rigid.j2)
