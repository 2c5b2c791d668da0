"""The axes' response to a gyroscope bias left in the data, and its part in the reported uncertainty."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from analysis.debiased import debiased_gyros
from design.motions import make_motion
from design.simulator import SensorModel, simulate, simulate_named
from estimation import DataWarning, EstimationOptions, ExcitationWarning, HingeAxisProblem, NoiseModel
from estimation.bias_sensitivity import bias_sensitivity
from estimation.geometry import axis_angle_deg, tangent_basis
from estimation.moments import Features
from estimation.preprocessing import RestDetectionOptions, rest_gyro_bias

# Most trials here have no usable rest phase on purpose; the DataWarning the estimator gives for that
# is expected (test_a_trial_without_rest_warns_once checks it).
pytestmark = pytest.mark.filterwarnings("ignore::estimation.exceptions.DataWarning")


def _no_rest_trial(seed: int, duration_s: float = 20.0):
    motion = make_motion("random_3d", duration_s=duration_s, rest_s=0.0, seed=seed)
    return simulate(motion, sensor=SensorModel(), seed=seed, noise_free=True)


def _gyro_gradient(gyr1, gyr2, acc1, acc2, weight, j1, j2):
    """Euclidean gradient of sum W r^2 in [j1, j2] at rates gyr1, gyr2 (N, 3), by central differences."""
    features = Features.from_signals(gyr1, gyr2, acc1, acc2)

    def cost(x):
        r, _ = features.residuals(x[:3], x[3:])
        return float(weight @ (r * r))

    x0, h = np.concatenate([j1, j2]), 1e-6
    return np.array([(cost(x0 + h * e) - cost(x0 - h * e)) / (2 * h) for e in np.eye(6)])


def test_mixed_derivative_matches_finite_differences():
    """M = T' d(grad)/db from the closed form equals central differences of the gradient in the bias."""
    sim = _no_rest_trial(3)
    t = sim.trial
    rng = np.random.default_rng(0)
    # Noisy rates, so the residual term r d^2r/dx db is exercised too, and axes off the truth.
    gyr1 = t.gyr1[::10] + 0.01 * rng.standard_normal((t.n_samples // 10 + 1, 3))[: t.gyr1[::10].shape[0]]
    gyr2 = t.gyr2[::10] + 0.01 * rng.standard_normal(gyr1.shape)
    acc1, acc2 = t.acc1[::10], t.acc2[::10]
    weight = rng.uniform(0.5, 2.0, gyr1.shape[0])
    j1 = sim.truth.j1 + np.array([0.02, -0.01, 0.03])
    j2 = sim.truth.j2 + np.array([-0.03, 0.02, 0.01])
    j1, j2 = j1 / np.linalg.norm(j1), j2 / np.linalg.norm(j2)
    basis = np.zeros((6, 4))
    basis[:3, :2], basis[3:, 2:] = tangent_basis(j1), tangent_basis(j2)
    closed = bias_sensitivity(Features.from_signals(gyr1, gyr2, acc1, acc2), weight, j1, j2, basis)
    h = 1e-5
    numeric = np.empty((6, 6))
    for k in range(6):
        shift = np.zeros(6)
        shift[k] = h
        plus = _gyro_gradient(gyr1 - shift[:3], gyr2 - shift[3:], acc1, acc2, weight, j1, j2)
        minus = _gyro_gradient(gyr1 + shift[:3], gyr2 + shift[3:], acc1, acc2, weight, j1, j2)
        numeric[:, k] = (plus - minus) / (2 * h)
    np.testing.assert_allclose(closed, basis.T @ numeric, rtol=1e-4, atol=1e-6 * np.abs(closed).max())


def test_reported_std_covers_random_biases_left_in_the_data():
    """No rest phase, white noise and a random bias of std sigma per axis: errors match the reported std.

    24 trials (20 s random motion); the bias dominates the error (its reported part is about 90 % of
    the std). The RMS angle error pooled over both axes estimates the RMS reported std with a relative
    standard error of about 1 / sqrt(2 * 2 * 24) ~ 0.1 (two tangent components per axis); the band is
    3 of them.
    """
    sigma = 0.005
    # The constraint estimate alone (a fusion with the cross-check would replace its std).
    problem = HingeAxisProblem(EstimationOptions(noise=NoiseModel(gyr_bias_rad_s=sigma), fusion="never"))
    errors, reported, bias_part, wander = [], [], [], []
    for k in range(24):
        motion = make_motion("random_3d", duration_s=20.0, rest_s=0.0, seed=100 + k)
        sim = simulate(motion, sensor=SensorModel(), seed=100 + k)
        rng = np.random.default_rng(k)
        b1, b2 = sigma * rng.standard_normal(3), sigma * rng.standard_normal(3)
        estimate = problem.solve(sim.trial.replace(gyr1=sim.trial.gyr1 + b1, gyr2=sim.trial.gyr2 + b2))
        assert estimate.bias_source == "none" and estimate.gyr_bias_std_rad_s == sigma
        assert any("biases were not removed" in reason for reason in estimate.reasons)
        errors.append([axis_angle_deg(estimate.j1, sim.truth.j1), axis_angle_deg(estimate.j2, sim.truth.j2)])
        reported.append([estimate.j1_std_deg, estimate.j2_std_deg])
        bias_part.append(estimate.bias_axis_std_deg)
        wander.append(estimate.axis_wander_deg or 0.0)
    errors, reported, bias_part = np.array(errors), np.array(reported), np.array(bias_part)
    assert np.all(bias_part < reported)
    assert np.sqrt(np.mean(bias_part**2)) > 0.8 * np.sqrt(np.mean(reported**2))
    ratio = np.sqrt(np.mean(errors**2)) / np.sqrt(np.mean(reported**2))
    assert 0.7 < ratio < 1.3, ratio
    # Without the bias term the std would be several times too small (the axis wander, added where the
    # orientation cross-check's residual exceeds an exact hinge's, is not part of the bound either).
    crlb_only = np.sqrt(np.maximum(reported**2 - bias_part**2 - np.square(wander)[:, None], 0.0))
    assert np.sqrt(np.mean(errors**2)) > 2.0 * np.sqrt(np.mean(crlb_only**2))


def test_rest_phase_leaves_a_small_bias_part():
    """With rest phases the bias is removed; what its noise leaves is small next to the Cramer-Rao std."""
    motion = make_motion("random_3d", duration_s=30.0, rest_s=5.0, seed=2)
    sim = simulate(motion, sensor=SensorModel.typical_mems(), seed=2)
    estimate = HingeAxisProblem().solve(sim.trial)
    assert estimate.bias_source == "rest"
    n_rest = estimate.rest_s * sim.trial.sampling_rate_hz
    assert estimate.gyr_bias_std_rad_s == pytest.approx(0.005 / np.sqrt(n_rest))
    stds = (estimate.j1_std_deg, estimate.j2_std_deg)
    assert all(0.0 < b < 0.5 * s for b, s in zip(estimate.bias_axis_std_deg, stds, strict=True))
    assert not any("biases were not removed" in reason for reason in estimate.reasons)


@pytest.mark.filterwarnings("error::estimation.exceptions.DataWarning")
def test_a_trial_without_rest_warns_once():
    """The reason about the biases that were not removed is also a DataWarning (filterable); given
    biases need no rest and give none."""
    sim = _no_rest_trial(4, duration_s=15.0)
    with pytest.warns(DataWarning, match="the gyroscope biases were not removed") as record:
        estimate = HingeAxisProblem().solve(sim.trial)
    assert len(record) == 1 and str(record[0].message) in estimate.reasons
    given = HingeAxisProblem(EstimationOptions(gyr1_bias_rad_s=(0, 0, 0), gyr2_bias_rad_s=(0, 0, 0)))
    given.solve(sim.trial)  # an error here would be a DataWarning raised although biases were given


def test_given_biases_count_as_exact_and_zero_prior_turns_the_term_off():
    sim = _no_rest_trial(4, duration_s=15.0)
    given = HingeAxisProblem(EstimationOptions(gyr1_bias_rad_s=(0, 0, 0), gyr2_bias_rad_s=(0, 0, 0)))
    estimate = given.solve(sim.trial)
    assert estimate.bias_source == "given"
    assert estimate.gyr_bias_std_rad_s == 0.0 and estimate.bias_axis_std_deg is None
    off = HingeAxisProblem(EstimationOptions(noise=NoiseModel(gyr_bias_rad_s=0.0))).solve(sim.trial)
    assert off.bias_axis_std_deg is None
    assert any("biases were not removed" in reason for reason in off.reasons)  # still said
    assert off.to_dict()["gyr_bias_std_rad_s"] == 0.0


def test_an_axis_the_unremoved_bias_leaves_undetermined_is_not_identified():
    """The verdict's curvature test covers the Cramer-Rao part only; once the bias left in the data
    makes the std exceed max_std_deg, "unique" would promise what the data cannot give."""
    sim = _no_rest_trial(4, duration_s=15.0)
    small = HingeAxisProblem(EstimationOptions(noise=NoiseModel(gyr_bias_rad_s=0.002))).solve(sim.trial)
    assert small.identifiability == "unique" and max(small.j1_std_deg, small.j2_std_deg) < 10.0
    with pytest.warns(ExcitationWarning, match="known to only"):
        large = HingeAxisProblem(EstimationOptions(noise=NoiseModel(gyr_bias_rad_s=0.5))).solve(sim.trial)
    assert large.identifiability == "not_identifiable"
    assert large.j1_std_deg is None and large.bias_axis_std_deg is None
    assert large.reasons[0].startswith("the axes are known to only")
    assert any("biases were not removed" in reason for reason in large.reasons)


def test_fused_estimate_keeps_the_constraint_share_of_the_bias_part():
    """Foam mounts, no rest: the estimate is combined with the cross-check, whose VQF orientations
    estimate their own biases; only the constraint estimate's share of the bias part remains."""
    motion = make_motion("random_3d", duration_s=30.0, rest_s=0.0, seed=2)
    sim = simulate(motion, sensor=SensorModel(), seed=2, mount="foam")
    fused = HingeAxisProblem().solve(sim.trial)
    alone = HingeAxisProblem(EstimationOptions(fusion="never")).solve(sim.trial)
    assert fused.fusion is not None and fused.fusion.applied
    share = np.asarray(fused.fusion.crosscheck_share)
    np.testing.assert_allclose(fused.bias_axis_std_deg, np.asarray(alone.bias_axis_std_deg) * (1.0 - share))
    # The foam's axis wander is shared by both estimators and added after the combination.
    assert fused.axis_wander_deg is not None
    combined = np.hypot([fused.fusion.j1_std_deg, fused.fusion.j2_std_deg], fused.bias_axis_std_deg)
    combined = np.hypot(combined, fused.axis_wander_deg)
    np.testing.assert_allclose([fused.j1_std_deg, fused.j2_std_deg], combined)


def test_a_drifting_bias_is_interpolated_and_leaves_the_axes_where_a_constant_one_does():
    """Biases ramping by about 0.01 rad/s over the trial: without interpolation random_3d errs 0.3 deg
    (6x its error with constant biases); interpolated between the rest phases the axes stay within a
    fraction of their std of the constant-bias estimate."""
    sim = simulate_named("random_3d", seed=3, sensor=SensorModel.typical_mems())
    t = sim.trial
    ramp = ((t.time_s - t.time_s[0]) / (t.time_s[-1] - t.time_s[0]))[:, None]
    change1, change2 = np.array([0.008, -0.01, 0.006]), np.array([-0.009, 0.004, 0.01])
    drifting = t.replace(gyr1=t.gyr1 + ramp * change1, gyr2=t.gyr2 + ramp * change2)
    problem = HingeAxisProblem()
    constant, drifted = problem.solve(t), problem.solve(drifting)
    assert constant.gyr_bias_change_rad_s is None
    assert drifted.gyr_bias_change_rad_s is not None
    assert any("changed between the rest phases" in reason for reason in drifted.reasons)
    assert "drifting, interpolated" in drifted.summary()
    for a, b, std in (
        (constant.j1, drifted.j1, drifted.j1_std_deg),
        (constant.j2, drifted.j2, drifted.j2_std_deg),
    ):
        assert axis_angle_deg(a, b) < 0.25 * std
    assert max(axis_angle_deg(drifted.j1, sim.truth.j1), axis_angle_deg(drifted.j2, sim.truth.j2)) < 3 * max(
        drifted.j1_std_deg, drifted.j2_std_deg
    )


def test_the_simulator_s_drifting_bias_is_found_and_interpolated():
    """A warm-up drift of 1e-4 rad/s per second (0.008 rad/s over the 80 s trial), simulated."""
    sensor = dataclasses.replace(SensorModel.typical_mems(), gyr_bias_drift_std_rad_s2=1e-4)
    sim = simulate_named("random_3d", seed=5, sensor=sensor)
    estimate = HingeAxisProblem().solve(sim.trial)
    change = estimate.gyr_bias_change_rad_s
    assert change is not None
    found = rest_gyro_bias(sim.trial)
    span = found.phase_time_s[-1] - found.phase_time_s[0]
    truth = span * np.concatenate([sim.truth.gyr1_bias_drift_rad_s2, sim.truth.gyr2_bias_drift_rad_s2])
    np.testing.assert_allclose(change, truth, atol=6e-4)  # phase means of ~900 samples: 1.7e-4 each
    error = max(axis_angle_deg(estimate.j1, sim.truth.j1), axis_angle_deg(estimate.j2, sim.truth.j2))
    assert error < 3 * max(estimate.j1_std_deg, estimate.j2_std_deg)


def test_the_estimate_reports_the_interpolated_bias_it_removed():
    """``gyr_bias_at`` follows the simulator's linear drift between the rest phases, is the constant
    removed bias without drift, and the report's debiased rates use it, whatever rest options ran."""
    sensor = dataclasses.replace(SensorModel.typical_mems(), gyr_bias_drift_std_rad_s2=1e-4)
    sim = simulate_named("random_3d", seed=5, sensor=sensor)
    options = EstimationOptions(rest_detection=RestDetectionOptions(window_s=0.4))
    estimate = HingeAxisProblem(options).solve(sim.trial)
    knots = estimate.gyr_bias_knot_time_s
    assert knots is not None and estimate.gyr_bias_knot_rad_s.shape == (knots.size, 6)
    t = sim.trial.time_s
    inside = (t >= knots[0]) & (t <= knots[-1])
    truth = np.hstack(
        [
            sim.truth.gyr1_bias_rad_s + np.outer(t - t[0], sim.truth.gyr1_bias_drift_rad_s2),
            sim.truth.gyr2_bias_rad_s + np.outer(t - t[0], sim.truth.gyr2_bias_drift_rad_s2),
        ]
    )
    # Phase means of ~900 samples of 0.005 rad/s noise: 1.7e-4 rad/s each; 5 of them.
    np.testing.assert_allclose(estimate.gyr_bias_at(t[inside]), truth[inside], atol=9e-4)
    gyr1, gyr2 = debiased_gyros(sim.trial, estimate)
    bias = estimate.gyr_bias_at(t)
    np.testing.assert_array_equal(gyr1, sim.trial.gyr1 - bias[:, :3])
    np.testing.assert_array_equal(gyr2, sim.trial.gyr2 - bias[:, 3:])
    assert estimate.to_dict()["gyr_bias_knot_rad_s"] == estimate.gyr_bias_knot_rad_s.tolist()
    steady = HingeAxisProblem().solve(
        simulate_named("random_3d", seed=5, sensor=SensorModel.typical_mems()).trial
    )
    assert steady.gyr_bias_knot_time_s is None
    np.testing.assert_array_equal(
        steady.gyr_bias_at(t[:4]),
        np.tile(np.concatenate([steady.gyr1_bias_rad_s, steady.gyr2_bias_rad_s]), (4, 1)),
    )
    off = HingeAxisProblem(EstimationOptions(remove_gyro_bias=False)).solve(sim.trial)
    np.testing.assert_array_equal(off.gyr_bias_at(t[:4]), np.zeros((4, 6)))


def test_a_drifting_bias_without_common_rest_is_interpolated_through_each_sensor_s_still_phases():
    """Sequential motion without rest, biases ramping by up to 0.01 rad/s per axis over the trial.
    Each gyroscope's own still phases show the change: its bias is interpolated between them (seed 1
    erred 0.083 deg with the pooled bias, 5.5 x the error with a constant bias). With constant biases
    the same trials (6 seeds) are not taken for drifting and stay bit-identical."""
    problem = HingeAxisProblem()
    for seed in range(6):
        motion = make_motion("sequential_tilted", duration_s=40.0, rest_s=0.0, seed=seed)
        sim = simulate(motion, sensor=SensorModel.typical_mems(), seed=seed)
        t = sim.trial
        ramp = ((t.time_s - t.time_s[0]) / (t.time_s[-1] - t.time_s[0]))[:, None]
        rng = np.random.default_rng(seed)
        change1, change2 = rng.uniform(-0.01, 0.01, 3), rng.uniform(-0.01, 0.01, 3)
        drifted = problem.solve(t.replace(gyr1=t.gyr1 + ramp * change1, gyr2=t.gyr2 + ramp * change2))
        constant = problem.solve(t)
        assert drifted.bias_source == constant.bias_source == "sensor_rest"
        assert constant.gyr_bias_change_rad_s is None and constant.gyr_bias_knot_time_s is None
        assert drifted.gyr_bias_change_rad_s is not None
        assert any("phases where each sensor was still" in reason for reason in drifted.reasons)
        # At the knots (both sensors' still phases; each bias held constant beyond its own) the removed
        # bias follows the ramp far better than the pooled one does.
        knots = drifted.gyr_bias_knot_time_s
        frac = ((knots - t.time_s[0]) / (t.time_s[-1] - t.time_s[0]))[:, None]
        start = np.concatenate([sim.truth.gyr1_bias_rad_s, sim.truth.gyr2_bias_rad_s])
        truth = start + frac * np.concatenate([change1, change2])
        pooled = np.concatenate([drifted.gyr1_bias_rad_s, drifted.gyr2_bias_rad_s])
        interpolated_rms = np.sqrt(np.mean((drifted.gyr_bias_knot_rad_s - truth) ** 2))
        assert interpolated_rms < 0.5 * np.sqrt(np.mean((pooled - truth) ** 2))
        for axis, true_axis, std in (
            (drifted.j1, sim.truth.j1, drifted.j1_std_deg),
            (drifted.j2, sim.truth.j2, drifted.j2_std_deg),
        ):
            assert axis_angle_deg(axis, true_axis) < 3.0 * std


@pytest.mark.parametrize("seed", [0, 1])
def test_sequential_motion_without_rest_takes_each_bias_from_its_own_still_sensor(seed):
    """No phase with both segments still, but each segment is held while the other moves: each
    gyroscope's bias comes from its own still windows, and the axes are as good as with rest. Seed 0
    pauses for about 2 s between its phases while both segments turn slowly together; that pause must
    not pass for a common rest phase (it would be 0.0026 rad/s off)."""
    motion = make_motion("sequential_tilted", duration_s=40.0, rest_s=0.0, seed=seed)
    sim = simulate(motion, sensor=SensorModel.typical_mems(), seed=seed)
    estimate = HingeAxisProblem().solve(sim.trial)
    assert estimate.bias_source == "sensor_rest" and estimate.rest_s > 10.0
    # ~1700 still samples of 0.005 rad/s noise per sensor: std 1.2e-4 rad/s; 5 of them
    np.testing.assert_allclose(estimate.gyr1_bias_rad_s, sim.truth.gyr1_bias_rad_s, atol=6e-4)
    np.testing.assert_allclose(estimate.gyr2_bias_rad_s, sim.truth.gyr2_bias_rad_s, atol=6e-4)
    assert any("never still together" in reason for reason in estimate.reasons)
    assert not any("biases were not removed" in reason for reason in estimate.reasons)
    for axis, truth, std in (
        (estimate.j1, sim.truth.j1, estimate.j1_std_deg),
        (estimate.j2, sim.truth.j2, estimate.j2_std_deg),
    ):
        assert axis_angle_deg(axis, truth) < 3.0 * std < 0.3  # without the biases removed: 0.4-2.4 deg
    # random motion: both sensors always move, no bias can be estimated
    moving = simulate(
        make_motion("random_3d", duration_s=40.0, rest_s=0.0, seed=1),
        sensor=SensorModel.typical_mems(),
        seed=1,
    )
    assert HingeAxisProblem().solve(moving.trial).bias_source == "none"
