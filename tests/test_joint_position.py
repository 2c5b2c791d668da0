"""Joint position with the exact accelerometer constraint, against the simulator's truth."""

from __future__ import annotations

import json

import numpy as np
import pytest

from design.simulator import SensorModel, simulate_named
from estimation import EstimationOptions, HingeAxisProblem, identify
from estimation.geometry import axis_angle_deg, random_unit_vector
from estimation.joint_position import exact_features, lifted_exact


def _perpendicular(o: np.ndarray, j: np.ndarray) -> np.ndarray:
    return o - (o @ j) * j


def test_lifted_form_equals_the_exact_residual():
    rng = np.random.default_rng(1)
    a1, w1, dw1, a2, w2, dw2 = (rng.standard_normal((20, 3)) for _ in range(6))
    j1, j2 = random_unit_vector(rng), random_unit_vector(rng)
    o1, o2 = rng.standard_normal(3), rng.standard_normal(3)
    features = exact_features(a1, w1, dw1, a2, w2, dw2)
    lifted = lifted_exact(j1, j2, o1, o2) @ features

    def point(a, w, dw, o):
        return a + np.cross(dw, o) + np.cross(w, np.cross(w, o))

    direct = point(a1, w1, dw1, o1) @ j1 - point(a2, w2, dw2, o2) @ j2
    np.testing.assert_allclose(lifted, direct, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1])
def test_joint_centre_recovered_on_fast_motion_with_lever_arms(seed):
    sim = simulate_named("fast", seed=seed, sensor=SensorModel())
    truth = sim.truth
    problem = HingeAxisProblem()
    estimate = problem.solve(sim.trial)
    position = problem.joint_position(sim.trial, estimate)
    assert position.success
    # Perpendicular to the axis the joint centre is identifiable: a few millimetres at most (measured
    # 0.1-0.4 mm), within three of its own standard deviations.
    for o_est, o_true, j, std in (
        (position.o1_m, truth.o1, truth.j1, position.o1_std_m),
        (position.o2_m, truth.o2, truth.j2, position.o2_std_m),
    ):
        error = np.linalg.norm(_perpendicular(o_est, j) - _perpendicular(o_true, j))
        assert error < 3e-3
        assert std is not None and error < 3 * std + 1e-4
    # The gauge: the point closest to both sensors.
    assert position.j1 @ position.o1_m + position.j2 @ position.o2_m == pytest.approx(0.0, abs=1e-6)
    # The exact constraint explains the fast motion's accelerations; the slow-motion model does not.
    assert position.exact_rms_m_s2 < 0.1 * position.slow_rms_m_s2
    assert axis_angle_deg(position.j1, truth.j1) < 0.1


def test_slow_sequential_motion_reports_an_undetermined_position():
    sim = simulate_named("sequential_tilted", seed=0, sensor=SensorModel())
    problem = HingeAxisProblem()
    position = problem.joint_position(sim.trial, problem.solve(sim.trial))
    # Rotation about the axis alone barely accelerates the sensors: the position is poorly determined
    # and says so with a large standard deviation (tens of centimetres).
    assert position.o1_std_m is None or position.o1_std_m > 0.05


def test_option_attaches_the_position_to_the_estimate():
    sim = simulate_named("fast", seed=2, sensor=SensorModel())
    estimate = identify(sim.trial, EstimationOptions(joint_position=True))
    assert estimate.joint_position is not None
    assert "Joint centre" in estimate.summary()
    data = json.loads(json.dumps(estimate.to_dict()))
    np.testing.assert_allclose(data["joint_position"]["o1_m"], estimate.joint_position.o1_m)
