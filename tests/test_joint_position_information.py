"""Information, verdict and weights of the joint position under the exact model, against known truth."""

from __future__ import annotations

import json

import numpy as np
import pytest

from analysis import identifiability, joint_position_information
from design.simulator import SensorModel, simulate_named
from estimation import EstimationOptions, HingeAxisProblem, identify
from estimation.geometry import axis_angle_deg, random_unit_vector
from estimation.joint_information import (
    POSITION_IDENTIFIED,
    POSITION_NOT_IDENTIFIABLE,
    lagrangian_hessian,
    tangent_coordinates,
)
from estimation.joint_position import (
    JointPositionNLP,
    derivative_noise_variance,
    exact_features,
    lifted_exact,
    nlp_parameters,
    smoothed_angular_acceleration,
)
from estimation.moments import LIFTED_SIZE
from estimation.preprocessing import angular_acceleration
from estimation.spectral import band_limit

#: The automatic low-pass biases both models on the fast motion (noise-free: 0.010 deg RMS axis error
#: with it, 0.0003 deg without), which would hide the accelerometer's contribution; these tests compare
#: the models on unfiltered samples.
UNFILTERED = EstimationOptions(lowpass_hz=None)


def _perpendicular_errors(position, truth):
    info = position.information
    out = []
    for o, o_true, dirs, std in (
        (position.o1_m, truth.o1, info.o1_directions, info.o1_std_m),
        (position.o2_m, truth.o2, info.o2_directions, info.o2_std_m),
    ):
        out.append((dirs.T @ (o - o_true)) / std)
    return np.concatenate(out)


@pytest.mark.parametrize(("lowpass_hz", "sampling_rate_hz"), [(None, 100.0), (6.0, 100.0), (20.0, 200.0)])
def test_derivative_noise_variance_matches_filtered_white_noise(lowpass_hz, sampling_rate_hz):
    """Central differences without a low-pass, the spectral derivative of the band-limited rates with it."""
    rng = np.random.default_rng(3)
    noise = 0.005 * rng.standard_normal((200_000, 3))
    if lowpass_hz is None:
        empirical = float(np.var(angular_acceleration(noise, sampling_rate_hz)[100:-100]))
        predicted = derivative_noise_variance(0.005, sampling_rate_hz)
    else:
        band = band_limit(noise, sampling_rate_hz, lowpass_hz, derivative_columns=3)
        empirical = float(np.var(band.derivatives[100:-100]))
        predicted = 0.005**2 * band.derivative_noise_gain_s2
    # 600k samples of a correlated process: a few per cent of sampling error.
    assert empirical == pytest.approx(predicted, rel=0.05)


def test_smoothed_derivative_noise_and_signal():
    rng = np.random.default_rng(4)
    rate = 100.0
    t = np.arange(20_000) / rate
    signal = np.stack([np.sin(2 * np.pi * 1.5 * t), np.cos(2 * np.pi * 3.0 * t), 0 * t], axis=1)
    w1, w2 = 2 * np.pi * 1.5, 2 * np.pi * 3.0
    derivative = np.stack([w1 * np.cos(w1 * t), -w2 * np.sin(w2 * t), 0 * t], axis=1)
    noise = 0.005 * rng.standard_normal(signal.shape)
    d1, clean, variance = smoothed_angular_acceleration(signal + noise, signal, rate, 0.005)
    inner = slice(50, -50)
    assert float(np.var((d1 - clean)[inner])) == pytest.approx(variance, rel=0.05)
    # A cubic over 0.11 s keeps 3 Hz motion to well under 1 % of its amplitude (18.8 rad/s^2).
    assert np.max(np.abs(clean - derivative)[inner]) < 0.01 * 2 * np.pi * 3.0
    # and it is about three times quieter than the central difference (0.35 rad/s^2 at 100 Hz).
    assert np.sqrt(variance) < 0.4 * 0.005 * rate / np.sqrt(2.0)


def test_observed_information_is_the_curvature_on_the_constraint_manifold():
    """At a KKT point, half the second derivative of the objective along any curve on the manifold."""
    rng = np.random.default_rng(5)
    n = 400
    a1, w1, dw1, a2, w2, dw2 = (rng.standard_normal((n, 3)) for _ in range(6))
    features = exact_features(a1 + [0, 0, 9.81], w1, dw1, a2 + [0, 0, 9.81], w2, dw2)
    weight = rng.uniform(0.5, 2.0, n)
    j1, j2 = random_unit_vector(rng), random_unit_vector(rng)
    o1, o2 = 0.1 * rng.standard_normal(3), 0.1 * rng.standard_normal(3)
    no_gyro = (
        np.zeros((LIFTED_SIZE, LIFTED_SIZE)),
        *(np.zeros(LIFTED_SIZE),) * 2,
        0.0,
        np.zeros(LIFTED_SIZE),
    )
    params = nlp_parameters(no_gyro, features, weight, lifted_exact(j1, j2, o1, o2), n)
    nlp = JointPositionNLP()
    x, _, success = nlp.solve(params, np.concatenate([j1, j2, o1, o2, [0.0]]), 100.0)
    assert success and abs(x[12]) < 99.0
    x[0:3] /= np.linalg.norm(x[0:3])
    x[3:6] /= np.linalg.norm(x[3:6])
    gradient, hessian = nlp.derivatives(params, x)
    basis = tangent_coordinates(x, offset_free=True)
    fisher = 0.5 * basis.T @ lagrangian_hessian(x, gradient, hessian) @ basis

    def objective(y):
        e = lifted_exact(y[0:3], y[3:6], y[6:9], y[9:12]) @ features - y[12]
        return float(np.sum(weight * e * e))

    def on_manifold(v):
        y = x + basis @ v
        y[0:3] /= np.linalg.norm(y[0:3])
        y[3:6] /= np.linalg.norm(y[3:6])
        shift = 0.5 * (y[0:3] @ y[6:9] + y[3:6] @ y[9:12])
        y[6:9] -= shift * y[0:3]
        y[9:12] -= shift * y[3:6]
        return y

    step = 1e-4
    for _ in range(4):
        v = rng.standard_normal(basis.shape[1])
        v /= np.linalg.norm(v)
        curvature = objective(on_manifold(step * v)) - 2 * objective(x) + objective(on_manifold(-step * v))
        # The multipliers' terms change the matrix by about 1 %; finite differences agree to 1e-5.
        assert 0.5 * curvature / step**2 == pytest.approx(v @ fisher @ v, rel=1e-3)


def test_fast_motion_identifies_the_centre_in_all_perpendicular_directions():
    sim = simulate_named("fast", seed=0, sensor=SensorModel())
    estimate = identify(sim.trial, EstimationOptions(joint_position=True))
    position = estimate.joint_position
    info = position.information
    assert position.verdict == POSITION_IDENTIFIED
    assert "all directions perpendicular" in info.message
    # Sub-millimetre bounds (measured 0.1-0.2 mm) and errors within four of them in every direction.
    assert np.all(info.o1_std_m < 1e-3) and np.all(info.o2_std_m < 1e-3)
    assert np.all(np.abs(_perpendicular_errors(position, sim.truth)) < 4.0)
    # The joint axes' bound is below the axis-only one: the accelerometer adds information.
    assert estimate.axes_source == "joint_position"
    assert position.axes_adopted
    # the joint model's Cramer-Rao std, with the part the gyroscope bias left in the rates adds
    bias = estimate.bias_axis_std_deg
    assert 0.0 < bias[0] < 0.5 * info.axis_std_deg[0]
    assert estimate.j1_std_deg == pytest.approx(np.hypot(info.axis_std_deg[0], bias[0]))
    np.testing.assert_allclose(estimate.j1, position.j1)
    # The exact model's residual: noise-model scale (about 0.02 m/s^2), far below the slow model's.
    assert position.exact_rms_m_s2 < 0.05 < position.slow_rms_m_s2
    data = json.loads(json.dumps(estimate.to_dict()))
    assert data["axes_source"] == "joint_position"
    assert data["joint_position"]["information"]["verdict"] == POSITION_IDENTIFIED
    # Asking again with the adopted estimate starts from the axis-only axes and finds the same.
    again = HingeAxisProblem(EstimationOptions(joint_position=True)).joint_position(sim.trial, estimate)
    assert again.axes_adopted
    np.testing.assert_allclose(again.o1_m, position.o1_m, atol=1e-9)
    # The analysis layer reports the same information and a positive finding.
    assert joint_position_information(sim.trial, estimate) is info
    report = identifiability(sim.trial, estimate)
    finding = next(f for f in report.findings if f.code == "joint_position")
    assert finding.ok and finding.advice is None


def test_slow_sequential_motion_gives_no_position_and_keeps_the_axes():
    sim = simulate_named("sequential_tilted", seed=0, sensor=SensorModel())
    problem = HingeAxisProblem(EstimationOptions(joint_position=True))
    estimate = problem.solve(sim.trial)
    position = estimate.joint_position
    info = position.information
    # Rotation about the axis alone leaves the coefficient of o_i, K_i'j_i, zero (rate along the axis):
    # only the small off-axis motion of the protocol carries position information (measured stds
    # 35-51 mm, against the 10 mm of an identified direction).
    assert position.verdict == POSITION_NOT_IDENTIFIABLE
    assert "not identifiable" in info.message
    for stds in (info.o1_std_m, info.o2_std_m):
        assert np.all(~np.isfinite(stds) | (stds > 2 * info.max_std_m))
    assert not position.axes_adopted and estimate.axes_source == "axis_only"
    axis_only = HingeAxisProblem().solve(sim.trial)
    np.testing.assert_allclose(estimate.j1, axis_only.j1)
    np.testing.assert_allclose(estimate.j2, axis_only.j2)
    finding = next(f for f in identifiability(sim.trial, estimate).findings if f.code == "joint_position")
    assert not finding.ok and finding.advice


def test_analysis_solves_the_position_when_the_estimate_has_none():
    sim = simulate_named("fast", seed=1, sensor=SensorModel())
    problem = HingeAxisProblem()
    estimate = problem.solve(sim.trial)
    info = joint_position_information(sim.trial, estimate, problem=problem)
    assert info.verdict == POSITION_IDENTIFIED
    assert "Joint position: identified" in info.summary()


def test_noise_free_fast_motion_keeps_model_exact_accuracy():
    sim = simulate_named("fast", seed=2, sensor=SensorModel.noise_free())
    estimate = identify(sim.trial, EstimationOptions(lowpass_hz=None, joint_position=True))
    truth = sim.truth
    # The Savitzky-Golay angular acceleration is the only model error left (measured 2e-4 deg); the
    # noisy bound is 0.012 deg.
    assert axis_angle_deg(estimate.j1, truth.j1) < 2e-3
    assert axis_angle_deg(estimate.j2, truth.j2) < 2e-3
    errors = _perpendicular_errors(estimate.joint_position, truth) * np.concatenate(
        [estimate.joint_position.information.o1_std_m, estimate.joint_position.information.o2_std_m]
    )
    assert np.all(np.abs(errors) < 1e-4)


@pytest.mark.slow
def test_position_spread_matches_its_cramer_rao_bound():
    problem = HingeAxisProblem(UNFILTERED)
    z = []
    for seed in range(8):
        sim = simulate_named("fast", seed=seed, sensor=SensorModel())
        position = problem.joint_position(sim.trial, problem.solve(sim.trial))
        z.extend(_perpendicular_errors(position, sim.truth))
    # 32 normalised errors: their mean square is chi-square/32, 1 +- 0.25; measured 1.30.
    assert 0.4 < float(np.mean(np.square(z))) < 2.0


@pytest.mark.slow
def test_joint_model_lowers_the_fast_motion_axis_error():
    axis_only = HingeAxisProblem(UNFILTERED)
    joint = HingeAxisProblem(EstimationOptions(lowpass_hz=None, joint_position=True))
    errors_axis, errors_joint, bound_axis, bound_joint = [], [], [], []
    for seed in range(12):
        sim = simulate_named("fast", seed=seed, sensor=SensorModel.typical_mems())
        truth = sim.truth
        a, b = axis_only.solve(sim.trial), joint.solve(sim.trial)
        assert b.axes_source == "joint_position"
        errors_axis += [axis_angle_deg(a.j1, truth.j1), axis_angle_deg(a.j2, truth.j2)]
        errors_joint += [axis_angle_deg(b.j1, truth.j1), axis_angle_deg(b.j2, truth.j2)]
        bound_axis += [a.j1_std_deg, a.j2_std_deg]
        bound_joint += [b.j1_std_deg, b.j2_std_deg]

    def rms(v):
        return float(np.sqrt(np.mean(np.square(v))))

    # The gyroscope dominates the axis information on fast motion; the exact accelerometer adds about
    # 6 % (bound ratio 0.97). Both share the gyroscope data, so the paired errors move together and a
    # small gain is resolvable: measured 0.01120 vs 0.01144 deg RMS (ratio 0.979).
    assert rms(bound_joint) < rms(bound_axis)
    assert rms(errors_joint) < rms(errors_axis)
    # and the errors stay at the level of the bound (2 axes x 12 seeds; ratio measured 0.9).
    assert rms(errors_joint) < 1.5 * rms(bound_joint)


@pytest.mark.slow
def test_joint_model_removes_the_lever_arm_error_of_moderate_motion():
    """Static poses joined by moderate motion: the axis-only model must down-weight every moving sample."""
    axis_only = HingeAxisProblem()
    joint = HingeAxisProblem(EstimationOptions(joint_position=True))
    errors_axis, errors_joint = [], []
    for seed in range(6):
        sim = simulate_named("static_poses", seed=seed, sensor=SensorModel.typical_mems())
        truth = sim.truth
        a, b = axis_only.solve(sim.trial), joint.solve(sim.trial)
        assert b.axes_source == "joint_position"
        errors_axis += [axis_angle_deg(a.j1, truth.j1), axis_angle_deg(a.j2, truth.j2)]
        errors_joint += [axis_angle_deg(b.j1, truth.j1), axis_angle_deg(b.j2, truth.j2)]
    # Measured over 10 seeds: 0.067 deg RMS axis-only, 0.023 deg with the exact model; the noise-free
    # error of the axis-only model is 0.003 deg (unmodelled lever-arm accelerations), the joint one 1e-4.
    assert np.sqrt(np.mean(np.square(errors_joint))) < 0.6 * np.sqrt(np.mean(np.square(errors_axis)))


def test_noise_free_moderate_motion_is_fitted_exactly_by_the_joint_model():
    sim = simulate_named("static_poses", seed=0, sensor=SensorModel.noise_free())
    truth = sim.truth
    a = identify(sim.trial)
    b = identify(sim.trial, EstimationOptions(joint_position=True))
    error_axis = max(axis_angle_deg(a.j1, truth.j1), axis_angle_deg(a.j2, truth.j2))
    error_joint = max(axis_angle_deg(b.j1, truth.j1), axis_angle_deg(b.j2, truth.j2))
    # Measured 2.7e-3 deg (lever arms the axis-only model cannot describe) and 9e-5 deg: model-exact
    # accuracy is kept, and here gained.
    assert error_joint < 5e-4
    assert error_joint <= error_axis + 1e-4
