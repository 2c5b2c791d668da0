"""Fisher information, Cramer-Rao bounds and the identifiability report against known truth."""

from __future__ import annotations

import json

import numpy as np
import pytest

from analysis import (
    a_criterion,
    d_criterion,
    e_criterion,
    fisher_information,
    identifiability,
    window_information,
)
from design.motions import make_motion
from design.simulator import Mounting, SensorModel, simulate, simulate_named
from estimation import HingeAxisError, HingeAxisProblem, NoiseModel
from estimation.geometry import axis_angle_deg, random_rotation
from estimation.information import tangent_information
from estimation.residuals import acc_residual, gyro_residual


@pytest.fixture(scope="module")
def problem() -> HingeAxisProblem:
    return HingeAxisProblem()


def _rich_noise_only(seed: int):
    rng = np.random.default_rng(2000 + seed)
    mounts = [Mounting(rotation=random_rotation(rng), lever_arm_m=np.zeros(3)) for _ in range(2)]
    motion = make_motion("random_3d", seed=seed, duration_s=20.0, rest_s=3.0)
    return simulate(motion, mounting1=mounts[0], mounting2=mounts[1], sensor=SensorModel(), seed=seed)


def test_criteria_are_the_textbook_formulas():
    fisher = np.diag([1.0, 2.0, 4.0, 8.0])
    assert d_criterion(fisher) == pytest.approx(np.log(64.0))
    assert a_criterion(fisher) == pytest.approx(1.0 + 0.5 + 0.25 + 0.125)
    assert e_criterion(fisher) == pytest.approx(1.0)
    singular = np.diag([0.0, 1.0, 1.0, 1.0])
    assert d_criterion(singular) == -np.inf
    assert a_criterion(singular) == np.inf


def test_windows_sum_to_the_information(problem):
    sim = simulate_named("sequential_tilted", seed=1, duration_s=20.0, rest_s=3.0)
    evaluation = problem.evaluate(sim.trial, sim.truth.j1, sim.truth.j2)
    plain = tangent_information(
        evaluation.moments, evaluation.j1, evaluation.j2, offset_m_s2=evaluation.acc_offset_m_s2
    )
    for size in (1, 37, 100, sim.trial.n_samples):
        total = window_information(evaluation, size).sum(axis=0)
        np.testing.assert_allclose(total, plain.fisher, rtol=1e-9, atol=1e-9 * np.abs(plain.fisher).max())


def test_information_equals_gauss_newton_on_noise_free_generic_motion(problem):
    """At the truth of noise-free generic motion the residuals vanish, so half the Hessian is J'WJ."""
    sim = _rich_noise_only(3)
    noise_free = simulate(
        make_motion("random_3d", seed=3, duration_s=20.0, rest_s=3.0),
        mounting1=sim.truth.mounting1,
        mounting2=sim.truth.mounting2,
        seed=3,
        noise_free=True,
    )
    trial, j1, j2 = noise_free.trial, sim.truth.j1, sim.truth.j2
    report = fisher_information(trial, j1, j2, problem=problem)
    evaluation = problem.evaluate(trial, j1, j2)
    basis = report.basis
    # Finite-difference Jacobian of both residuals along the tangent basis.
    h = 1e-6
    jac_g, jac_a = [], []
    for k in range(4):
        step = basis[:, k] * h
        plus = (j1 + step[:3], j2 + step[3:])
        minus = (j1 - step[:3], j2 - step[3:])
        jac_g.append(
            (gyro_residual(trial.gyr1, trial.gyr2, *plus) - gyro_residual(trial.gyr1, trial.gyr2, *minus))
            / (2 * h)
        )
        jac_a.append(
            (acc_residual(trial.acc1, trial.acc2, *plus) - acc_residual(trial.acc1, trial.acc2, *minus))
            / (2 * h)
        )
    jac_g, jac_a = np.array(jac_g).T, np.array(jac_a).T
    gauss_newton = jac_g.T @ (evaluation.gyro_weight[:, None] * jac_g) + jac_a.T @ (
        evaluation.acc_weight[:, None] * jac_a
    )
    plain = tangent_information(evaluation.moments, evaluation.j1, evaluation.j2)
    np.testing.assert_allclose(plain.fisher, gauss_newton, rtol=1e-5, atol=1e-6 * np.abs(gauss_newton).max())


def test_report_fields_and_json(problem):
    sim = simulate_named("sequential_tilted", seed=2, duration_s=20.0, rest_s=3.0)
    report = fisher_information(sim.trial, sim.truth.j1, sim.truth.j2, problem=problem)
    assert report.fisher.shape == (4, 4)
    assert np.all(report.eigenvalues > 0)
    assert report.crlb_deg is not None and all(0 < v < 1 for v in report.crlb_deg)
    assert report.condition_number >= 1.0
    assert np.nansum(report.window_share) == pytest.approx(1.0, abs=1e-9)
    # The most informative second lies in the moving part, not in the 3 s rest phases.
    peak = report.window_start_s[np.argmax(report.window_share)]
    assert 3.0 <= peak < 23.0
    assert "least-informed" in report.summary()
    data = json.loads(json.dumps(report.to_dict()))
    np.testing.assert_allclose(data["fisher"], report.fisher)
    assert np.linalg.norm(report.least_informed_direction) == pytest.approx(1.0)


def test_windows_report_the_length_they_have_after_decimation(problem):
    """Windows hold whole samples of the decimated trial: 0.3 s at 25 Hz is 7.5 samples, the windows
    hold 8 (0.32 s), and the report says so; the start times step by that length and the summary
    names the busiest windows apart."""
    sim = simulate_named("sequential_tilted", seed=2, duration_s=20.0, rest_s=3.0)
    report = fisher_information(sim.trial, sim.truth.j1, sim.truth.j2, window_s=0.3, problem=problem)
    rate = problem.evaluate(sim.trial, sim.truth.j1, sim.truth.j2).sampling_rate_hz
    assert rate == pytest.approx(25.0)
    assert report.window_s == pytest.approx(8 / 25.0, rel=1e-12)
    np.testing.assert_allclose(np.diff(report.window_start_s), report.window_s, rtol=1e-12)
    busiest = report.summary().split("most informative windows:")[1].split(",")
    spans = [part.split("(")[0].strip() for part in busiest]
    assert len(spans) == 3 and len(set(spans)) == 3


def test_fixed_joint_information_is_singular(problem):
    sim = simulate_named("fixed", seed=1, sensor=SensorModel.noise_free())
    report = fisher_information(sim.trial, sim.truth.j1, sim.truth.j2, problem=problem)
    # Two flat directions (j1 and j2 turning together): relative eigenvalues at round-off level.
    assert report.eigenvalues[1] < 1e-9 * report.eigenvalues[-1]


def test_bad_window_is_rejected(problem):
    sim = simulate_named("random_3d", seed=1, duration_s=5.0, rest_s=1.0)
    with pytest.raises(HingeAxisError, match="window_s"):
        fisher_information(sim.trial, sim.truth.j1, sim.truth.j2, window_s=0.0, problem=problem)
    with pytest.raises(HingeAxisError, match="j1"):
        fisher_information(sim.trial, [0.0, 0.0, 0.0], sim.truth.j2, problem=problem)


def test_noise_model_scales_the_bound():
    sim = _rich_noise_only(4)
    low = fisher_information(sim.trial, sim.truth.j1, sim.truth.j2, NoiseModel(gyr_noise_rad_s=0.005))
    high = fisher_information(sim.trial, sim.truth.j1, sim.truth.j2, NoiseModel(gyr_noise_rad_s=0.01))
    assert high.crlb_deg[0] > low.crlb_deg[0]


@pytest.mark.slow
def test_cramer_rao_bound_matches_monte_carlo_rms(problem):
    """Noise-only rich motion: the CRLB at the truth agrees with the Monte Carlo RMS error within 20 %."""
    errors, bounds = [], []
    for seed in range(40):
        sim = _rich_noise_only(seed)
        est = problem.solve(sim.trial)
        report = fisher_information(sim.trial, sim.truth.j1, sim.truth.j2, problem=problem)
        errors.append(
            np.radians([axis_angle_deg(est.j1, sim.truth.j1), axis_angle_deg(est.j2, sim.truth.j2)])
        )
        bounds.append(np.radians(report.crlb_deg))
    ratio = np.sqrt(np.mean(np.square(errors))) / np.sqrt(np.mean(np.square(bounds)))
    # 80 two-dof angle errors: the RMS has a relative standard error of ~6 %; +-20 % is > 3 of them.
    assert 0.8 < ratio < 1.2


# --------------------------------------------------------------------------- identifiability


@pytest.mark.parametrize(
    ("name", "verdict", "failing", "passing"),
    [
        ("fixed", "not_identifiable", {"R1_relative_motion"}, set()),
        ("vertical_plane", "up_to_sign", {"sign_pairing"}, {"R1_relative_motion", "R4_planar"}),
        ("horizontal_plane_sequential", "unique", set(), {"R3_sequential", "sign_pairing"}),
        ("sequential_tilted", "unique", set(), {"R3_sequential", "sign_pairing"}),
        ("static_poses", "unique", set(), {"R2_static_poses"}),
    ],
)
def test_verdicts_reasons_and_advice_on_paper_motions(problem, name, verdict, failing, passing):
    sim = simulate_named(name, seed=3, sensor=SensorModel.typical_mems())
    report = identifiability(sim.trial, problem=problem)
    assert report.verdict == verdict == report.estimate.identifiability
    by_code = {f.code: f for f in report.findings}
    for code in failing:
        assert not by_code[code].ok and by_code[code].advice, report.summary()
    for code in passing:
        assert by_code[code].ok, report.summary()
    if verdict == "unique":
        assert not report.advice or all("record longer" not in a for a in report.advice)
    else:
        assert report.advice


def test_a_fixed_joint_on_foam_mounts_is_told_to_bend(problem):
    """The mounts' wobble passes the relative-rate test; the finding names the small bend instead."""
    sim = simulate_named("fixed", seed=0, sensor=SensorModel.typical_mems(), mount="foam")
    report = identifiability(sim.trial, problem=problem)
    assert report.verdict == "not_identifiable"
    r1 = {f.code: f for f in report.findings}["R1_relative_motion"]
    assert not r1.ok and "bent by only" in r1.message and "mounts" in r1.message and r1.advice


def test_report_uses_the_given_estimate(problem):
    sim = simulate_named("vertical_plane", seed=4)
    estimate = problem.solve(sim.trial)
    report = identifiability(sim.trial, estimate, problem=problem)
    assert report.estimate is estimate
    data = json.loads(json.dumps(report.to_dict()))
    assert data["verdict"] == estimate.identifiability
    assert "Findings" in report.summary()


def test_sequential_durations_match_the_simulated_phases(problem):
    sim = simulate_named("horizontal_plane_sequential", seed=5, sensor=SensorModel())
    report = identifiability(sim.trial, problem=problem)
    clean = sim.truth.clean
    rate = sim.trial.sampling_rate_hz
    n1 = np.linalg.norm(clean.gyr1, axis=1)
    n2 = np.linalg.norm(clean.gyr2, axis=1)
    expected = ((n1 > 0.3) & (n2 < 0.05)).sum() / rate
    assert report.content.only_segment1_s == pytest.approx(expected, abs=0.5)
    assert report.content.planar1 > 0.999
