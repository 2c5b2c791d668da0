"""The curvature at the one-chi-square rise (estimation.verdict.unit_rise_curvature) and the stds it gives."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from design.motions import make_motion
from design.simulator import SensorModel, simulate
from estimation import HingeAxisProblem
from estimation.geometry import axis_angle_deg, tangent_basis
from estimation.information import TangentInformation
from estimation.verdict import PROBE_ANGLE_DEG, QUARTIC_RATIO, unit_rise_curvature


def _information(j1: np.ndarray, j2: np.ndarray, eigenvalues) -> TangentInformation:
    basis = np.zeros((6, 4))
    basis[:3, :2] = tangent_basis(j1)
    basis[3:, 2:] = tangent_basis(j2)
    fisher = np.diag(eigenvalues).astype(float)
    return TangentInformation(
        fisher=fisher,
        basis=basis,
        gyro_fisher=fisher,
        acc_fisher=np.zeros((4, 4)),
        eigenvalues=np.asarray(eigenvalues, dtype=float),
        eigenvectors=np.eye(4),
    )


def _cost(j1: np.ndarray, j2: np.ndarray, a: float, c: float):
    """``a t^2 + c t^4`` with ``t`` the combined angle of both axes from (j1, j2), rad."""

    def cost(p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
        t1 = np.arccos(np.clip(p1 @ j1, -1.0, 1.0))
        t2 = np.arccos(np.clip(p2 @ j2, -1.0, 1.0))
        t = np.hypot(t1, t2)
        return a * t**2 + c * t**4

    return cost


@pytest.mark.parametrize(("a", "c"), [(1e4, 0.0), (1e2, 1e9), (0.0, 1e12)])
def test_unit_rise_curvature_matches_the_closed_form(a, c) -> None:
    j1, j2 = np.array([0.0, 0.0, 1.0]), np.array([0.6, 0.8, 0.0])
    info = _information(j1, j2, [a, 2 * a + 1, 3 * a + 1, 4 * a + 1])
    which = np.array([True, False, True, False])
    out = unit_rise_curvature(_cost(j1, j2, a, c), j1, j2, info, which)
    # a s^2 + c s^4 = 1
    s2 = 1.0 / a if c == 0.0 else (-a + np.sqrt(a * a + 4.0 * c)) / (2.0 * c)
    np.testing.assert_allclose(out[which], 1.0 / s2, rtol=3e-3)
    assert np.all(np.isnan(out[~which]))
    if c == 0.0:  # a quadratic cost: the Cramer-Rao curvature itself
        np.testing.assert_allclose(out[0], a, rtol=3e-3)


def test_a_cost_below_one_unit_at_the_probe_gives_the_secant() -> None:
    j1, j2 = np.array([0.0, 0.0, 1.0]), np.array([0.6, 0.8, 0.0])
    info = _information(j1, j2, [1.0, 1.0, 1.0, 1.0])
    out = unit_rise_curvature(_cost(j1, j2, 1.0, 0.0), j1, j2, info, np.ones(4, dtype=bool))
    angle = np.radians(PROBE_ANGLE_DEG)
    np.testing.assert_allclose(out, 1.0, rtol=1e-9)  # the rise at the probe over angle^2
    assert angle**2 * out[0] < 1.0


def test_short_trials_whose_cost_is_steeper_than_quadratic_get_honest_stds() -> None:
    # 3 s of random_3d at 100 Hz: on 5 of 12 seeds the probe's rise at 30 deg is more than ten times
    # the local curvature's prediction. The secant over 30 deg made those stds 2x too small (RMS of
    # error / std 2.02); the curvature at the one-chi-square rise gives 1.01 (1.02 elsewhere).
    problem = HingeAxisProblem()
    steep, other = [], []
    for seed in range(12):
        motion = make_motion("random_3d", seed=seed, duration_s=3.0, rest_s=3.0)
        sim = simulate(motion, sensor=SensorModel.typical_mems(), seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            estimate = problem.solve(sim.trial)
        assert estimate.identifiability != "not_identifiable"
        z = []
        for j, truth, std in (
            (estimate.j1, sim.truth.j1, estimate.j1_std_deg),
            (estimate.j2, sim.truth.j2, estimate.j2_std_deg),
        ):
            angle = axis_angle_deg(j, truth)
            z.append(min(angle, 180.0 - angle) / std)
        fired = max(estimate.evidence.flatness_ratios) > QUARTIC_RATIO
        (steep if fired else other).extend(z)
    assert len(steep) >= 6 and len(other) >= 6
    assert np.sqrt(np.mean(np.square(steep))) < 1.5
    assert np.sqrt(np.mean(np.square(other))) < 1.5
