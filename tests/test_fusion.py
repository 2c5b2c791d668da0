"""The random-effects combination of the constraint estimate with the orientation cross-check.

Known truth two ways: the combination formulas against closed forms for isotropic, independent
inputs (replicates built with exactly known jackknife covariances), and whole estimates against the
simulator's ground truth (exact hinge: untouched; foam mounts: closer to the truth, honest std).
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from design.simulator import SensorModel, simulate_named
from estimation import EstimationOptions, ExcitationWarning, HingeAxisProblem, identify
from estimation.exceptions import OptionsError
from estimation.fusion import MAX_STEP_RADII, combine
from estimation.geometry import axis_angle_deg

N_BLOCKS = 10


def _replicates(stds_rad: np.ndarray) -> np.ndarray:
    """(N_BLOCKS, k) replicates whose jackknife covariance is exactly ``diag(stds^2)``.

    Columns are zero-mean, mutually orthogonal cosines (a DCT-II basis without its constant term).
    """
    k = stds_rad.size
    n = np.arange(N_BLOCKS)
    cols = np.stack([np.cos(np.pi * (n + 0.5) * (m + 1) / N_BLOCKS) for m in range(k)], axis=1)
    cols /= np.linalg.norm(cols, axis=0)
    scale = math.sqrt(N_BLOCKS / (N_BLOCKS - 1))
    return cols * stds_rad * scale


def _split(sc: float, so: float) -> tuple[np.ndarray, np.ndarray]:
    z = _replicates(np.radians([sc] * 4 + [so] * 4))
    return z[:, :4], z[:, 4:]


def test_replicates_have_the_intended_jackknife_covariance():
    z = _replicates(np.radians([1.0, 2.0, 3.0]))
    centred = z - z.mean(axis=0)
    cov = (N_BLOCKS - 1) / N_BLOCKS * centred.T @ centred
    np.testing.assert_allclose(cov, np.diag(np.radians([1.0, 2.0, 3.0]) ** 2), atol=1e-15)


def test_agreeing_estimates_are_weighted_by_inverse_variance_without_heterogeneity():
    sc, so = 0.2, 0.8  # per tangent direction, degrees
    rc, ro = _split(sc, so)
    d = np.radians([0.3, -0.2, 0.1, 0.4])  # |d|^2 below its expectation tr S on both axes
    step, std, used_c, used_o, tau = combine(rc, d, ro, (None, None), (None, None))
    assert tau == (0.0, 0.0)
    share = sc**2 / (sc**2 + so**2)
    np.testing.assert_allclose(step, share * d, rtol=1e-12)
    # the std holds for any correlation of the two errors (Minkowski): the weighted sum of the trace
    # stds sqrt(2) sc and sqrt(2) so, not the independent inputs' sqrt(2 sc^2 so^2 / (sc^2 + so^2))
    expected = math.sqrt(2.0) * ((1.0 - share) * sc + share * so)
    np.testing.assert_allclose(std, (expected, expected), rtol=1e-12)
    assert expected > math.sqrt(2.0 * sc**2 * so**2 / (sc**2 + so**2))
    np.testing.assert_allclose(used_c, (sc * math.sqrt(2),) * 2, rtol=1e-12)
    np.testing.assert_allclose(used_o, (so * math.sqrt(2),) * 2, rtol=1e-12)


def test_disagreement_beyond_its_spread_adds_heterogeneity_to_both_estimates():
    sc, so = 0.2, 0.8
    rc, ro = _split(sc, so)
    d = np.radians([4.0, 0.0, 0.0, 0.5])  # j1 disagrees by 4 deg (> 3 x 1.17 deg), j2 agrees
    step, std, _, _, tau = combine(rc, d, ro, (None, None), (None, None))
    trace_spread = 2.0 * (sc**2 + so**2)
    tau2 = (4.0**2 - trace_spread) / 4.0
    assert tau[0] == pytest.approx(math.sqrt(tau2), rel=1e-12)
    assert tau[1] == 0.0
    vc, vo = sc**2 + tau2, so**2 + tau2
    share = vc / (vc + vo)
    assert math.degrees(step[0]) == pytest.approx(4.0 * share, rel=1e-12)
    stat = math.sqrt(2.0) * ((1.0 - share) * sc + share * so)
    expected = math.sqrt(stat**2 + 2.0 * tau2 * ((1.0 - share) ** 2 + share**2))
    assert std[0] == pytest.approx(expected, rel=1e-12)
    # the uncertainty now covers the unexplained disagreement: the midpoint is ~1.6 deg from both ends
    assert std[0] > 0.4 * 4.0


def test_a_disagreement_is_heterogeneity_however_wide_the_jackknife():
    """Both spreads are tried and the larger tau counts: a jackknife from a few blocks that came out
    wide must not call a disagreement the reported stds do not explain "within the statistical
    errors"."""
    rc, ro = _split(0.2, 5.0)  # the cross-check's jackknife: 5 deg per direction
    d = np.radians([8.0, 0.0, 0.0, 0.0])  # j1 only
    jackknife_trace = 2.0 * (0.2**2 + 5.0**2)  # deg^2
    _, _, _, _, tau_jackknife = combine(rc, d, ro, (None, None), (None, None))
    assert tau_jackknife[0] == pytest.approx(math.sqrt((8.0**2 - jackknife_trace) / 4.0), rel=1e-9)
    assert tau_jackknife[1] == 0.0
    reported = (0.5, 2.0)  # constraint and cross-check std per axis, degrees
    _, std, _, _, tau = combine(rc, d, ro, (reported[0], reported[0]), (reported[1], reported[1]))
    assert tau[0] == pytest.approx(math.sqrt((8.0**2 - math.hypot(*reported) ** 2) / 4.0), rel=1e-9)
    assert tau[0] > 2.0 * tau_jackknife[0] and tau[1] == 0.0
    assert std[0] > 8.0 / 2.0  # the uncertainty now covers half the disagreement and more


def test_heterogeneity_grows_continuously_from_the_expected_spread():
    """The moment estimate truncated at zero: no jump where the cross-check's 3-sigma agreement test
    flips (before the twelfth session tau stayed zero below it and jumped to (9 - 1) tr S / 4)."""
    sc, so = 0.5, 0.5
    rc, ro = _split(sc, so)
    trace = 2.0 * (sc**2 + so**2)  # deg^2: tr S of each axis
    taus = []
    for sigmas in (0.9, 1.5, 2.9, 3.1):
        d = np.radians([sigmas * math.sqrt(trace), 0.0, 0.0, 0.0])
        tau = combine(rc, d, ro, (None, None), (None, None))[4][0]
        assert tau == pytest.approx(math.sqrt(max(0.0, (sigmas**2 - 1.0) * trace / 4.0)), rel=1e-9, abs=1e-12)
        taus.append(tau)
    assert taus[0] == 0.0 and taus[3] / taus[2] < 1.1


def test_floors_raise_a_too_small_jackknife_to_the_reported_std():
    rc, ro = _split(0.01, 0.01)
    d = np.zeros(4)
    _, std, used_c, used_o, _ = combine(rc, d, ro, (0.5, 0.5), (1.0, 1.0))
    np.testing.assert_allclose(used_c, (0.5, 0.5), rtol=1e-12)
    np.testing.assert_allclose(used_o, (1.0, 1.0), rtol=1e-12)
    share = 0.25 / (0.25 + 1.0)
    assert std[0] == pytest.approx((1.0 - share) * 0.5 + share * 1.0, rel=1e-12)


def test_crossed_nearly_singular_jackknives_do_not_make_the_combination_more_certain():
    """Covariances from few blocks are nearly singular: the constraint's well determined about one
    tangent direction, the cross-check's about the other. Taken at face value they combine into a
    std of 0.1 deg although each estimate is uncertain by 4 deg about one direction; the cross-check
    counts with its trace only, and the combined std stays above half the smaller input."""
    big, small = 4.0, 0.1  # deg per direction
    z = _replicates(np.radians([big, small, big, small, small, big, small, big]))
    step, std, used_c, used_o, tau = combine(z[:, :4], np.zeros(4), z[:, 4:], (None, None), (None, None))
    assert tau == (0.0, 0.0)
    for axis in range(2):
        assert std[axis] > 0.5 * min(used_c[axis], used_o[axis])
        assert used_c[axis] == pytest.approx(math.hypot(big, small), rel=1e-12)


def test_correlated_replicates_never_move_beyond_either_estimate():
    rng = np.random.default_rng(3)
    for _ in range(20):
        base = rng.normal(size=(N_BLOCKS, 4)) * 0.01
        rc = base + rng.normal(size=(N_BLOCKS, 4)) * 0.002
        ro = 1.5 * base + rng.normal(size=(N_BLOCKS, 4)) * 0.004  # strongly correlated
        d = rng.normal(size=4) * 0.05
        step, std, *_ = combine(rc, d, ro, (None, None), (None, None))
        for a in (slice(0, 2), slice(2, 4)):
            share = float(step[a] @ d[a] / (d[a] @ d[a]))
            assert -1e-9 <= share <= 1.0 + 1e-9
        assert all(np.isfinite(std))


def test_a_gain_from_few_blocks_never_lands_far_beyond_both_estimates():
    """Four blocks give nearly singular 2 x 2 covariances; their matrix gain can throw the combined
    axis far off the arc between the two estimates. It never lands more than MAX_STEP_RADII radii of
    the disc joining them from its centre, and where it would, it lies on the arc."""
    rng = np.random.default_rng(7)
    guarded = 0
    for _ in range(200):
        rc = rng.normal(size=(4, 4)) * rng.uniform(0.001, 0.05, size=4)
        ro = rng.normal(size=(4, 4)) * rng.uniform(0.001, 0.05, size=4)
        d = rng.normal(size=4) * 0.03
        step, std, *_ = combine(rc, d, ro, (None, None), (None, None))
        for a in (slice(0, 2), slice(2, 4)):
            radius = 0.5 * float(np.linalg.norm(d[a]))
            assert np.linalg.norm(step[a] - 0.5 * d[a]) <= MAX_STEP_RADII * radius * (1.0 + 1e-9)
            across = step[a] - float(step[a] @ d[a]) / float(d[a] @ d[a]) * d[a]
            guarded += bool(np.linalg.norm(across) <= 1e-12 * radius)  # on the arc: the guard's step
        assert all(np.isfinite(std))
    assert guarded > 0  # the guard was exercised


def test_fusion_option_is_checked():
    with pytest.raises(OptionsError, match="fusion"):
        EstimationOptions(fusion="sometimes")


def test_exact_hinge_keeps_the_constraint_estimate_untouched():
    # White noise only: no model error in the residuals, "auto" does not even run the cross-check.
    # The same trial with a 1 % scale-factor error on IMU 2's gyroscope: the model error (about 1 %)
    # opens the gate, but the two estimates agree and the jackknife matches the Cramer-Rao bound, so
    # the efficient estimate is kept.
    sim = simulate_named("random_3d", seed=1, sensor=SensorModel())
    auto = identify(sim.trial)
    assert auto.fusion is None and auto.crosscheck is None and auto.gyr_model_error == 0.0
    scaled = sim.trial.replace(gyr2=sim.trial.gyr2 * 1.01)
    auto = identify(scaled)
    never = identify(scaled, EstimationOptions(fusion="never"))
    assert auto.gyr_model_error > 0.005
    assert auto.fusion is not None and not auto.fusion.applied and "kept" in auto.fusion.reason
    np.testing.assert_array_equal(auto.j1, never.j1)
    np.testing.assert_array_equal(auto.j2, never.j2)
    assert auto.j1_std_deg == never.j1_std_deg


def test_always_on_an_exact_hinge_finds_agreement_and_keeps_the_efficient_estimate():
    sim = simulate_named("random_3d", seed=1, sensor=SensorModel.typical_mems())
    est = identify(sim.trial, EstimationOptions(fusion="always"))
    fusion = est.fusion
    assert fusion.applied and fusion.heterogeneity_deg == (0.0, 0.0)
    # the cross-check's std (>= 0.5 deg systematic) is several times the Cramer-Rao one
    assert max(fusion.crosscheck_share) < 0.1
    for axis, truth, std in ((est.j1, sim.truth.j1, est.j1_std_deg), (est.j2, sim.truth.j2, est.j2_std_deg)):
        assert axis_angle_deg(axis, truth) <= 4.0 * std
    json.dumps(est.to_dict())
    assert "Fusion" in est.summary()


def test_foam_mounts_fused_estimate_is_closer_to_the_truth_with_an_honest_std():
    # Foam wobble: a model error the residuals reveal, so "auto" combines the two estimates.
    problem = HingeAxisProblem()
    never = HingeAxisProblem(EstimationOptions(fusion="never"))
    fused_err, constraint_err, z = [], [], []
    for seed in range(3):
        sim = simulate_named("random_3d", seed=seed, sensor=SensorModel.typical_mems(), mount="foam")
        est = problem.solve(sim.trial)
        plain = never.solve(sim.trial)
        assert est.fusion is not None and est.fusion.applied
        np.testing.assert_allclose(est.fusion.constraint_j1, plain.j1, atol=1e-12)
        for axis, ref, truth, std in (
            (est.j1, plain.j1, sim.truth.j1, est.j1_std_deg),
            (est.j2, plain.j2, sim.truth.j2, est.j2_std_deg),
        ):
            fused_err.append(axis_angle_deg(axis, truth))
            constraint_err.append(axis_angle_deg(ref, truth))
            z.append(fused_err[-1] / std)
    rms = lambda v: math.sqrt(float(np.mean(np.square(v))))  # noqa: E731
    # The cross-check's orientation fit is far less sensitive to the wobble's rates: the combination
    # must be clearly better (pooled RMS 2.4 -> 1.7 deg on these seeds; require 15 %).
    assert rms(fused_err) < 0.85 * rms(constraint_err)
    # honest uncertainty: no error beyond 3 reported standard deviations
    assert max(z) < 3.0


def test_a_combined_estimate_keeps_its_axes_when_the_joint_position_is_estimated_too():
    """The joint model is a hinge model as well: it must not undo a combination with the cross-check."""
    sim = simulate_named("fast", seed=2, sensor=SensorModel.typical_mems(), mount="foam")
    fused = HingeAxisProblem(EstimationOptions(fusion="always")).solve(sim.trial)
    both = HingeAxisProblem(EstimationOptions(fusion="always", joint_position=True)).solve(sim.trial)
    assert fused.fusion.applied and both.fusion.applied
    assert both.joint_position is not None and not both.joint_position.axes_adopted
    assert "combined" in both.joint_position.axes_reason
    assert both.axes_source == "axis_only"
    np.testing.assert_array_equal(both.j1, fused.j1)
    np.testing.assert_array_equal(both.j2, fused.j2)


def test_a_fit_far_worse_than_the_noise_triggers_the_combination():
    """A knee-like joint whose off-axis rotations follow the flexion angle shows them at the kink of the
    gyroscope constraint, where no relative model error is estimated: the chi-square test catches it,
    and the combined uncertainty then covers the error the Cramer-Rao bound alone understated."""
    from design.joints import ApproximateHinge

    sim = simulate_named(
        "sequential_tilted", seed=4, sensor=SensorModel.typical_mems(), joint=ApproximateHinge()
    )
    plain = identify(sim.trial, EstimationOptions(fusion="never", axis_wander=False))
    auto = identify(sim.trial)
    assert plain.gyr_model_error == 0.0 and plain.evidence.reduced_chi_square > 10.0
    plain_error = axis_angle_deg(plain.j1, sim.truth.j1)
    # overconfident without the combination (4.1x; 8x before the kink's std used the curvature at
    # the one-chi-square rise instead of the 30 deg probe's secant)
    assert plain_error > 3.0 * plain.j1_std_deg
    assert auto.fusion is not None and auto.fusion.applied
    error = axis_angle_deg(auto.j1, sim.truth.j1)
    assert error < plain_error and error < 3.0 * auto.j1_std_deg


def test_exact_hinges_with_the_default_noise_do_not_trigger_the_combination():
    for name in ("sequential_tilted", "random_3d", "static_poses"):
        estimate = identify(simulate_named(name, seed=0, sensor=SensorModel.typical_mems()).trial)
        assert estimate.fusion is None, name


@pytest.mark.slow
def test_short_soft_mount_trials_get_a_std_that_covers_the_error():
    """15 s of motion (10 s rests) on foam and skin mounts, seeds 0-5 of ``random_3d`` and
    ``sequential_tilted``: 48 axis errors over their reported stds against the simulator's truth.

    Before the combined std bounded any correlation of the two estimates and the wander was measured
    while the sensors move, their RMS was 1.68 with 5 axes beyond 3 std (up to 4.4); now 1.16 with 2
    (up to 3.7: ``random_3d`` seed 3, where both estimates agree on an error of 5-9 deg that no
    statistic of the trial shows), and one foam ``random_3d`` trial (errors 4.2 / 2.2 deg, both
    estimates uncertain by 9-11 deg) is too uncertain. For honest stds the RMS is one, within about
    0.1 for 46 values; 1.4 admits that heavy tail, and the old stds fail all three bounds."""
    problem = HingeAxisProblem()
    z = []
    for mount in ("foam", "skin"):
        for motion in ("random_3d", "sequential_tilted"):
            for seed in range(6):
                sim = simulate_named(
                    motion, seed=seed, duration_s=15.0, sensor=SensorModel.typical_mems(), mount=mount
                )
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ExcitationWarning)  # "too uncertain": no std
                    est = problem.solve(sim.trial)
                if est.j1_std_deg is None:
                    continue
                z.append(axis_angle_deg(est.j1, sim.truth.j1) / est.j1_std_deg)
                z.append(axis_angle_deg(est.j2, sim.truth.j2) / est.j2_std_deg)
    assert len(z) >= 44
    assert math.sqrt(float(np.mean(np.square(z)))) < 1.4
    assert sum(v > 3.0 for v in z) <= 3 and max(z) < 4.0
