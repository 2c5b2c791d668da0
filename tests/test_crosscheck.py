"""The orientation-based cross-check: known-truth recovery, agreement logic, degradation, API."""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

import estimation.crosscheck as crosscheck_module
from design.simulator import SensorModel, simulate_named
from estimation import HingeAxisError, OptionsError, Trial
from estimation.crosscheck import (
    CrossCheck,
    CrossCheckOptions,
    OrientationOptions,
    SensorOrientations,
    fit_orientation_hinge,
    orientation_crosscheck,
    resolve_gyro_biases,
)
from estimation.geometry import (
    axis_angle_deg,
    axis_angle_matrix,
    matrix_to_quat,
    tangent_basis,
    vector_angle_deg,
)


@functools.cache
def _sim(name: str, seed: int = 0, mems: bool = False, duration_s: float | None = 30.0):
    sensor = SensorModel.typical_mems() if mems else SensorModel()
    return simulate_named(name, seed=seed, sensor=sensor, duration_s=duration_s)


def _rotated(j: np.ndarray, angle_deg: float) -> np.ndarray:
    return axis_angle_matrix(tangent_basis(j)[:, 0], np.radians(angle_deg)) @ j


@functools.cache
def _check_truth(name: str, seed: int = 0) -> CrossCheck:
    sim = _sim(name, seed)
    return orientation_crosscheck(sim.trial, sim.truth.j1, sim.truth.j2)


def test_noise_free_orientations_with_drifting_heading_give_the_exact_hinge():
    """Exact orientations, the second earth frame turning by 40 deg: the fit recovers axes and drift."""
    sim = simulate_named("random_3d", seed=3, noise_free=True, duration_s=20.0)
    truth = sim.truth
    time_s = sim.trial.time_s
    drift = 1.0 + np.radians(40.0) * time_s / time_s[-1]
    rot1 = truth.clean.R1 @ truth.mounting1.rotation
    rot2 = axis_angle_matrix(np.array([0.0, 0.0, 1.0]), drift) @ truth.clean.R2 @ truth.mounting2.rotation
    orientations = SensorOrientations(
        quat1=matrix_to_quat(rot1),
        quat2=matrix_to_quat(rot2),
        gyr1=np.array(sim.trial.gyr1),
        gyr2=np.array(sim.trial.gyr2),
        vqf_bias1_rad_s=np.zeros(3),
        vqf_bias2_rad_s=np.zeros(3),
        time_s=np.array(time_s),
    )
    hinge = fit_orientation_hinge(orientations)
    sign = 1.0 if hinge.j1 @ truth.j1 > 0 else -1.0
    assert vector_angle_deg(sign * hinge.j1, truth.j1) < 1e-6
    assert vector_angle_deg(sign * hinge.j2, truth.j2) < 1e-6  # matched signs
    assert hinge.residual_rms_deg < 1e-6
    heading_error = np.angle(np.exp(1j * (hinge.heading_rad + drift)))
    assert np.max(np.abs(heading_error - heading_error[0])) < 1e-8


@pytest.mark.parametrize("name", ["random_3d", "horizontal_plane_sequential", "sequential_tilted"])
def test_recovers_true_axes_and_agrees(name):
    sim = _sim(name)
    check = _check_truth(name)
    assert check.available and check.reason == ""
    assert check.j1_angle_deg < 1.0 and check.j2_angle_deg < 1.0
    assert axis_angle_deg(check.j1, sim.truth.j1) < 1.0
    assert check.agrees is True
    assert check.pairing_resolved is True and check.pairing_agrees is True
    assert vector_angle_deg(check.j2, sim.truth.j2) < 1.0  # matched to the estimate's signs
    assert 0.5 <= check.j1_std_deg < 2.0  # jackknife plus the systematic floor
    assert check.j1_combined_std_deg == pytest.approx(check.j1_std_deg)  # the truth has no std
    assert "agrees within" in check.message
    assert check.wall_time_s < 5.0


def test_realistic_sensor_with_biases_agrees():
    sim = _sim("random_3d", seed=1, mems=True)
    truth = sim.truth
    check = orientation_crosscheck(
        sim.trial,
        truth.j1,
        truth.j2,
        gyr1_bias_rad_s=truth.gyr1_bias_rad_s,
        gyr2_bias_rad_s=truth.gyr2_bias_rad_s,
    )
    assert check.agrees is True
    assert max(check.j1_angle_deg, check.j2_angle_deg) < 2.0
    assert check.bias_source == "given"


def test_biases_default_to_the_rest_phases():
    sim = _sim("random_3d", seed=1, mems=True)
    bias1, bias2, source = resolve_gyro_biases(sim.trial, None, None)
    assert source == "rest"
    np.testing.assert_allclose(bias1, sim.truth.gyr1_bias_rad_s, atol=2e-3)
    np.testing.assert_allclose(bias2, sim.truth.gyr2_bias_rad_s, atol=2e-3)


def test_wrong_axis_disagrees():
    sim = _sim("random_3d")
    wrong = _rotated(sim.truth.j2, 20.0)
    check = orientation_crosscheck(sim.trial, sim.truth.j1, wrong, j1_std_deg=0.5, j2_std_deg=0.5)
    assert check.available and check.agrees is False
    assert check.j2_angle_deg == pytest.approx(20.0, abs=1.0)
    assert check.j1_angle_deg < 1.0
    assert "disagrees by" in check.message and "(j2)" in check.message
    assert check.j2_combined_std_deg == pytest.approx(np.hypot(check.j2_std_deg, 0.5))


def test_estimate_uncertainty_widens_the_tolerance():
    sim = _sim("random_3d")
    off = _rotated(sim.truth.j1, 2.5)
    strict = orientation_crosscheck(sim.trial, off, sim.truth.j2)
    lenient = orientation_crosscheck(sim.trial, off, sim.truth.j2, j1_std_deg=2.0, j2_std_deg=2.0)
    assert strict.agrees is False
    assert lenient.agrees is True


def test_wrong_sign_pairing_is_reported():
    sim = _sim("random_3d")
    check = orientation_crosscheck(sim.trial, sim.truth.j1, -sim.truth.j2)
    assert check.pairing_resolved is True and check.pairing_agrees is False
    assert check.j2_angle_deg < 1.0  # the same line, sign-blind
    assert check.agrees is False
    assert "other sign pairing" in check.message
    assert vector_angle_deg(check.j2, sim.truth.j2) < 1.0  # the cross-check keeps its own pairing


def test_horizontal_axis_leaves_the_pairing_unresolved():
    """A vertical-plane motion (axis horizontal, docs/theory.md, R4): (j1, j2) and (j1, -j2) fit equally."""
    sim = _sim("vertical_plane")
    check = _check_truth("vertical_plane")
    assert check.available and check.pairing_resolved is False and check.pairing_agrees is None
    assert check.other_pairing_rms_deg < 3.0 * check.residual_rms_deg + 1.0
    mirrored = orientation_crosscheck(sim.trial, sim.truth.j1, -sim.truth.j2)
    assert check.agrees is True and mirrored.agrees is True
    assert vector_angle_deg(mirrored.j2, -sim.truth.j2) < 1.0  # follows the estimate's pairing


def test_global_sign_follows_the_estimate():
    sim = _sim("random_3d")
    check = orientation_crosscheck(sim.trial, -sim.truth.j1, -sim.truth.j2)
    assert check.agrees is True
    assert vector_angle_deg(check.j1, -sim.truth.j1) < 1.0
    assert vector_angle_deg(check.j2, -sim.truth.j2) < 1.0


def test_swapping_the_imus_swaps_the_axes():
    sim = _sim("sequential_tilted")
    check = orientation_crosscheck(sim.trial.swapped(), sim.truth.j2, sim.truth.j1)
    assert check.agrees is True
    assert axis_angle_deg(check.j1, sim.truth.j2) < 1.0
    assert axis_angle_deg(check.j2, sim.truth.j1) < 1.0


def test_fixed_joint_is_not_available():
    check = _check_truth("fixed")
    assert check.available is False and check.agrees is None
    assert "bent by only" in check.reason
    assert check.j1 is None and check.j1_std_deg is None
    assert check.joint_angle_range_deg < 10.0
    assert "not available" in check.message and "not available" in check.summary()
    json.dumps(check.to_dict())


def test_short_trial_is_not_available():
    sim = _sim("random_3d")
    short = sim.trial.segment(0, 150)
    check = orientation_crosscheck(short, sim.truth.j1, sim.truth.j2)
    assert check.available is False
    assert "too few samples" in check.reason


def test_summary_and_to_dict():
    check = _check_truth("random_3d")
    text = check.summary()
    assert "j1 (IMU 1 frame)" in text and "j2 (IMU 2 frame)" in text and "Sign pairing" in text
    assert check.message in text
    data = json.loads(json.dumps(check.to_dict()))
    assert data["agrees"] is True and len(data["j1"]) == 3
    assert {f for f in data} >= {"j1_angle_deg", "j2_std_deg", "pairing_resolved", "bias_source", "k_sigma"}


def test_input_validation():
    sim = _sim("random_3d")
    trial, j1, j2 = sim.trial, sim.truth.j1, sim.truth.j2
    with pytest.raises(HingeAxisError, match="estimation.Trial"):
        orientation_crosscheck("trial.csv", j1, j2)
    with pytest.raises(HingeAxisError, match="j1 must be"):
        orientation_crosscheck(trial, [1.0, 0.0], j2)
    with pytest.raises(HingeAxisError, match="j2 must be"):
        orientation_crosscheck(trial, j1, [0.0, 0.0, 0.0])
    with pytest.raises(HingeAxisError, match="j2_std_deg"):
        orientation_crosscheck(trial, j1, j2, j2_std_deg=-1.0)
    with pytest.raises(HingeAxisError, match="both"):
        orientation_crosscheck(trial, j1, j2, gyr1_bias_rad_s=np.zeros(3))
    with pytest.raises(HingeAxisError, match="gyr2_bias_rad_s"):
        orientation_crosscheck(trial, j1, j2, gyr1_bias_rad_s=np.zeros(3), gyr2_bias_rad_s=np.zeros(2))
    with pytest.raises(HingeAxisError, match="CrossCheckOptions"):
        orientation_crosscheck(trial, j1, j2, options=OrientationOptions())
    assert isinstance(trial, Trial)


def test_options_are_strict():
    with pytest.raises(TypeError):
        CrossCheckOptions(k_sigmaa=3.0)
    with pytest.raises(OptionsError, match="did you mean 'tauAcc'"):
        OrientationOptions(vqf_params={"tauAc": 2.0})
    with pytest.raises(OptionsError, match="heading_knot_s"):
        OrientationOptions(heading_knot_s=0.0)
    with pytest.raises(OptionsError, match="max_blocks"):
        CrossCheckOptions(max_blocks=2)
    with pytest.raises(OptionsError, match="k_sigma"):
        CrossCheckOptions(k_sigma=float("nan"))
    with pytest.raises(OptionsError, match="orientation"):
        CrossCheckOptions(orientation={"heading_knot_s": 5.0})
    options = CrossCheckOptions(orientation=OrientationOptions(vqf_params={"tauAcc": 2.0}))
    assert options.orientation.vqf_params["tauAcc"] == 2.0


def test_estimate_reasons_mention_a_joint_that_is_not_hinge_like():
    from design.simulator import SensorModel, simulate_named
    from estimation import EstimationOptions, identify

    sim = simulate_named("sequential_tilted", seed=2, sensor=SensorModel(), mount="foam")
    est = identify(sim.trial, EstimationOptions(crosscheck=True))
    assert est.hinge_quality is not None and est.crosscheck is not None
    # A foam mount wobbles: much of the relative rotation is off the hinge axis.
    assert est.hinge_quality.verdict in ("approximate", "not_hinge")
    [quality] = [reason for reason in est.reasons if "ideal hinge" in reason]
    # ... which the foam's own motion explains as well as the joint: the wander says so
    assert est.axis_wander_deg is not None and "move on their mounts" in quality
    assert f"{est.axis_wander_deg:.2f} deg" in quality
    data = est.to_dict()
    assert data["hinge_quality"]["verdict"] == est.hinge_quality.verdict
    assert "Hinge quality" in est.summary()


# ------------------------------------------------------------------------------------------------
# one sensor fusion per estimate


def test_the_crosscheck_and_the_hinge_quality_share_one_fusion_and_one_fit():
    """Inside shared_fusion a trial is fused once per biases and options and its hinge fitted once;
    outside, every call fuses afresh. The estimate's cross-check and hinge quality equal those computed
    on their own."""
    from estimation import EstimationOptions, HingeAxisProblem, hinge_quality, orientation_crosscheck
    from estimation.orientation_hinge import fit_orientation_hinge
    from estimation.sensor_orientations import sensor_orientations, shared_fusion

    trial = _sim("sequential_tilted", seed=1, mems=True).trial
    assert sensor_orientations(trial) is not sensor_orientations(trial)
    with shared_fusion():
        first = sensor_orientations(trial)
        assert sensor_orientations(trial) is first
        zero = {"gyr1_bias_rad_s": np.zeros(3), "gyr2_bias_rad_s": np.zeros(3)}
        assert sensor_orientations(trial, **zero) is not first
        assert fit_orientation_hinge(first) is fit_orientation_hinge(first)
        assert not first.quat1.flags.writeable and not first.rot1.flags.writeable
    estimate = HingeAxisProblem(EstimationOptions(crosscheck=True)).solve(trial)
    biases = {"gyr1_bias_rad_s": estimate.gyr1_bias_rad_s, "gyr2_bias_rad_s": estimate.gyr2_bias_rad_s}
    alone = orientation_crosscheck(
        trial, estimate.j1, estimate.j2, j1_std_deg=estimate.j1_std_deg, j2_std_deg=estimate.j2_std_deg,
        **biases,
    )  # fmt: skip
    np.testing.assert_array_equal(alone.j1, estimate.crosscheck.j1)
    assert alone.residual_rms_deg == estimate.crosscheck.residual_rms_deg
    quality = hinge_quality(trial, estimate.j1, estimate.j2, **biases)
    assert quality.off_axis_percent == estimate.hinge_quality.off_axis_percent
    assert quality.alignment_rms_deg == estimate.hinge_quality.alignment_rms_deg


def test_a_fractional_clock_offset_is_removed_from_the_orientations_too():
    """IMU 2 late by 1.5 samples, re-paired by the estimator's clock-offset search: two whole samples
    plus -0.5 in ``Trial.metadata``, which the solver's preparation applies to IMU 2's signals and the
    sensor fusion to its orientations and rates. The hinge fit then explains the relative orientation
    as well as on the synchronous trial; on the whole-sample pairing it does not."""
    from estimation.fractional_delay import delayed_columns
    from estimation.time_offset import FRACTIONAL_SHIFT_KEY, delayed_trial

    sim = simulate_named("random_3d", seed=1, sensor=SensorModel.typical_mems())
    trial, truth = sim.trial, sim.truth
    late = trial.replace(gyr2=delayed_columns(trial.gyr2, 1.5), acc2=delayed_columns(trial.acc2, 1.5))
    repaired = delayed_trial(late, 1.5)
    assert abs(repaired.metadata[FRACTIONAL_SHIFT_KEY]) == pytest.approx(0.5)
    whole = repaired.replace(metadata={})
    synchronous = orientation_crosscheck(trial, truth.j1, truth.j2).residual_rms_deg
    fractional = orientation_crosscheck(repaired, truth.j1, truth.j2).residual_rms_deg
    whole_only = orientation_crosscheck(whole, truth.j1, truth.j2).residual_rms_deg
    assert fractional == pytest.approx(synchronous, rel=0.03)
    assert whole_only > 1.08 * synchronous


def test_a_second_check_in_one_block_reuses_the_relative_fit(monkeypatch):
    """Inside shared_fusion the fit of the relative orientation (independent of the estimate) is made
    once; checks of different estimates then differ only where the estimate enters, and equal the
    checks made outside any block."""
    from estimation import sensor_orientations as so

    sim = _sim("random_3d", mems=True)
    truth = sim.truth
    other = _rotated(truth.j1, 2.0)
    alone = [orientation_crosscheck(sim.trial, j, truth.j2) for j in (truth.j1, other)]
    calls = []
    original = crosscheck_module._relative_fit

    def counted(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(crosscheck_module, "_relative_fit", counted)
    with so.shared_fusion():
        with so.shared_fusion():  # a nested block shares the outer one's results
            first = orientation_crosscheck(sim.trial, truth.j1, truth.j2)
        second = orientation_crosscheck(sim.trial, other, truth.j2)
    assert len(calls) == 1
    for shared, single in zip((first, second), alone, strict=True):
        np.testing.assert_array_equal(shared.j1, single.j1)
        assert shared.residual_rms_deg == single.residual_rms_deg
        assert (shared.j1_angle_deg, shared.agrees) == (single.j1_angle_deg, single.agrees)
    assert second.j1_angle_deg != first.j1_angle_deg
    assert so.shared_result(("outside",), lambda: calls.append(2) or 7) == 7 and calls[-1] == 2
