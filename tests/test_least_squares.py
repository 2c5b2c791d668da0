"""Levenberg-Marquardt on normal equations, and the orientation-hinge residual it solves."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from design.simulator import SensorModel, simulate_named
from estimation.geometry import axis_angle_matrix
from estimation.least_squares import levenberg_marquardt
from estimation.orientation_hinge import _fit, _HeadingModel, _hinge_residual


def _dense_model(fun, jac):
    def model(x, need_normal):
        r = fun(x)
        if not need_normal:
            return r, None, None
        j = jac(x)
        return r, j.T @ j, j.T @ r

    return model


def test_linear_least_squares_reaches_the_closed_form():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((200, 6))
    b = rng.standard_normal(200)
    x, nfev = levenberg_marquardt(_dense_model(lambda x: a @ x - b, lambda x: a), np.zeros(6), max_nfev=100)
    best = np.linalg.lstsq(a, b, rcond=None)[0]
    best_cost = float(np.sum((a @ best - b) ** 2))
    # The stopping rule: the last step gained at most ftol = 1e-8 of the cost, and for a linear problem a
    # (lightly damped) step gains nearly all the excess; 10x margin.
    assert float(np.sum((a @ x - b) ** 2)) - best_cost <= 1e-7 * best_cost
    np.testing.assert_allclose(x, best, rtol=0, atol=1e-5)
    assert nfev < 20


def _rosenbrock(p):
    """r = (10 (y - x^2), 1 - x): the curved valley with its only zero at (1, 1)."""
    return np.array([10.0 * (p[1] - p[0] ** 2), 1.0 - p[0]])


def _rosenbrock_jacobian(p):
    return np.array([[-20.0 * p[0], 10.0], [-1.0, 0.0]])


def test_rosenbrock_converges_to_its_minimum():
    model = _dense_model(_rosenbrock, _rosenbrock_jacobian)
    x, nfev = levenberg_marquardt(model, np.array([-1.2, 1.0]), max_nfev=200)
    np.testing.assert_allclose(x, [1.0, 1.0], atol=1e-8)
    assert nfev < 200


def test_budget_is_respected():
    start = np.array([-1.2, 1.0])
    x, nfev = levenberg_marquardt(_dense_model(_rosenbrock, _rosenbrock_jacobian), start, max_nfev=3)
    assert nfev == 3
    assert np.sum(_rosenbrock(x) ** 2) < np.sum(_rosenbrock(start) ** 2)  # every taken step descends


def _orientation_problem(seed: int = 2, drift_deg: float = 30.0):
    """Sensor orientations of a foam-mounted (not exactly hinge-like) trial, second earth frame drifting."""
    sim = simulate_named("random_3d", seed=seed, duration_s=20.0, mount="foam", sensor=SensorModel())
    truth = sim.truth
    time_s = np.asarray(sim.trial.time_s)[::8]
    drift = 0.3 + np.radians(drift_deg) * time_s / time_s[-1]
    rot1 = (truth.clean.R1 @ truth.mounting1.rotation)[::8]
    turn = axis_angle_matrix(np.array([0.0, 0.0, 1.0]), drift)
    rot2 = turn @ (truth.clean.R2 @ truth.mounting2.rotation)[::8]
    basis = _HeadingModel(time_s, 4.0).basis(time_s)
    return rot1, rot2, basis, truth.j1, truth.j2


@pytest.mark.parametrize("fit_axes", [True, False])
def test_hinge_normal_equations_match_finite_differences(fit_axes):
    """J'J and J'r assembled in blocks equal those of the central-difference Jacobian of the residual."""
    rot1, rot2, basis, j1, j2 = _orientation_problem()
    unpack, model = _hinge_residual(rot1, rot2, basis, j1, j2, 3.0, fit_axes=fit_axes)
    rng = np.random.default_rng(1)
    size = basis.shape[1] + (4 if fit_axes else 0)
    x = 0.05 * rng.standard_normal(size)
    r, jtj, jtr = model(x, True)
    h = 1e-6
    jac = np.column_stack(
        [(model(x + h * e, False)[0] - model(x - h * e, False)[0]) / (2 * h) for e in np.eye(size)]
    )
    # central differences: error O(h^2) ~ 1e-12 relative, rounding ~ eps / h ~ 1e-10
    np.testing.assert_allclose(jtj, jac.T @ jac, rtol=0, atol=1e-6 * np.abs(jac.T @ jac).max())
    np.testing.assert_allclose(jtr, jac.T @ r, rtol=0, atol=1e-6 * np.abs(jac.T @ r).max())


def test_hinge_fit_matches_scipy_least_squares():
    """The same minimum as MINPACK's lmder (scipy) on the same residual, from the same start."""
    rot1, rot2, basis, j1, j2 = _orientation_problem()
    start1 = j1 + np.array([0.05, -0.03, 0.02])
    start2 = j2 + np.array([-0.02, 0.04, 0.03])
    start1, start2 = start1 / np.linalg.norm(start1), start2 / np.linalg.norm(start2)
    delta0 = np.full(basis.shape[1], 0.3)
    fit = _fit(rot1, rot2, basis, start1, start2, delta0, 3.0)
    unpack, model = _hinge_residual(rot1, rot2, basis, start1, start2, 3.0)
    size = basis.shape[1] + 4

    def fun(x):
        return model(x, False)[0]

    def jac(x):
        h = 1e-7
        return np.column_stack([(fun(x + h * e) - fun(x - h * e)) / (2 * h) for e in np.eye(size)])

    reference = least_squares(fun, np.concatenate([np.zeros(4), delta0]), jac=jac, method="lm", xtol=1e-12)
    v1, v2, _ = unpack(reference.x)
    ref1, ref2 = v1 / np.linalg.norm(v1), v2 / np.linalg.norm(v2)
    assert np.degrees(np.arccos(min(1.0, abs(ref1 @ fit.j1)))) < 1e-5
    assert np.degrees(np.arccos(min(1.0, abs(ref2 @ fit.j2)))) < 1e-5
    penalty_cost = float(np.sum(fun(reference.x)[3 * basis.shape[0] :] ** 2))
    assert fit.cost == pytest.approx(2.0 * reference.cost - penalty_cost, rel=1e-7)
