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


def test_the_profiled_search_follows_a_curved_valley() -> None:
    """A ring valley: j1 at 10 deg from z, the cost ``K (theta - r)^2`` across the ring and
    ``a arc^2`` along it. A straight step along the ring's tangent leaves the ring and rises by one
    unit within 0.1 deg (curvature ~30 a); re-minimised across the ring (the ``relax`` contract:
    the point moved in the directions orthogonal to its heading), the one-unit rise is at
    ``arc = 1 / sqrt(a)``, the curvature ``a`` along the valley."""
    r, big, a, b = np.radians(10.0), 1e10, 1e4, 1e6
    j1, j2 = np.array([np.sin(r), 0.0, np.cos(r)]), np.array([0.6, 0.8, 0.0])
    along, across = np.array([0.0, 1.0, 0.0]), np.array([np.cos(r), 0.0, -np.sin(r)])
    basis = np.zeros((6, 4))
    basis[:3, :2] = np.column_stack([along, across])
    basis[3:, 2:] = tangent_basis(j2)
    fisher = np.diag([a, big, b, b])
    info = TangentInformation(
        fisher=fisher, basis=basis, gyro_fisher=fisher, acc_fisher=np.zeros((4, 4)),
        eigenvalues=np.diag(fisher).copy(), eigenvectors=np.eye(4),
    )  # fmt: skip

    def cost(p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
        theta = np.arccos(np.clip(p1[:, 2], -1.0, 1.0))
        arc = np.sin(r) * np.arctan2(p1[:, 1], p1[:, 0])
        return big * (theta - r) ** 2 + a * arc**2 + b * np.arccos(np.clip(p2 @ j2, -1.0, 1.0)) ** 2

    def onto_ring(p1: np.ndarray, p2: np.ndarray, headings: np.ndarray):
        phi = np.arctan2(p1[:, 1], p1[:, 0])
        ring = np.column_stack(
            [np.sin(r) * np.cos(phi), np.sin(r) * np.sin(phi), np.full(phi.size, np.cos(r))]
        )
        return ring, p2

    which = np.array([True, False, False, False])
    straight = unit_rise_curvature(cost, j1, j2, info, which)[0]
    profiled = unit_rise_curvature(cost, j1, j2, info, which, relax=onto_ring)[0]
    assert straight > 10.0 * a
    np.testing.assert_allclose(profiled, a, rtol=0.01)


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


def test_a_knee_whose_j1_lies_on_a_ring_is_not_called_unique() -> None:
    """Knee-like joint (10 deg of axial rotation per radian of flexion) on
    ``horizontal_plane_sequential``: j1 lies on a ring about segment 1's vertical rotation axis and
    ends 19.6 deg from the truth. The straight search reported ``unique`` with a j1 std of 2.0 deg;
    along the ring the least-informed std exceeds the 10 deg limit."""
    from design.joints import ApproximateHinge
    from design.simulator import simulate_named
    from estimation import NOT_IDENTIFIABLE, identify

    knee = ApproximateHinge(axial_deg_per_rad=10.0, abduction_deg_per_rad=1.0)
    sim = simulate_named("horizontal_plane_sequential", seed=1, sensor=SensorModel.typical_mems(), joint=knee)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        estimate = identify(sim.trial)
    assert axis_angle_deg(estimate.j1, sim.truth.j1) > 10.0
    assert estimate.identifiability == NOT_IDENTIFIABLE
    assert estimate.evidence.least_informed_std_deg > 10.0
    # the same motion on an exact hinge stays unique and accurate
    exact = simulate_named("horizontal_plane_sequential", seed=1, sensor=SensorModel.typical_mems())
    hinge = identify(exact.trial)
    assert hinge.identifiability == "unique"
    assert axis_angle_deg(hinge.j1, exact.truth.j1) < 3.0 * hinge.j1_std_deg
