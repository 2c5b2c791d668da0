"""Newton refinement and the flat-minimum test (estimation.newton) on moments of simulated trials."""

from __future__ import annotations

import numpy as np
import pytest

from design.motions import make_motion
from design.simulator import Mounting, SensorModel, simulate
from estimation import EstimationOptions, NoiseModel
from estimation.geometry import random_rotation
from estimation.information import geodesic_step
from estimation.newton import flat_minimum, newton_refine, newton_step
from estimation.prepared import prepare_trial
from estimation.starts import start_solution
from estimation.weighting import sample_weights, weighted_moments

NOISE_FREE_OPTIONS = EstimationOptions(
    noise=NoiseModel(gyr_noise_rad_s=1e-4, acc_noise_m_s2=1e-3), remove_gyro_bias=False, lowpass_hz=None
)


def _moments(name: str, seed: int, options: EstimationOptions, *, noise_free: bool):
    """Moments of a zero-lever-arm simulation weighted at the true axes, and the truth."""
    rng = np.random.default_rng(1000 + seed)
    mountings = [Mounting(rotation=random_rotation(rng), lever_arm_m=np.zeros(3)) for _ in range(2)]
    motion = make_motion(name, seed=seed, duration_s=20.0, rest_s=3.0)
    sensor = None if noise_free else SensorModel()
    sim = simulate(
        motion,
        mounting1=mountings[0],
        mounting2=mountings[1],
        sensor=sensor,
        seed=seed,
        noise_free=noise_free,
    )
    truth = (sim.truth.j1, sim.truth.j2)
    data = prepare_trial(sim.trial, options)
    moments = weighted_moments(data, sample_weights(data, truth, options), truth)
    return moments, truth, options.noise.max_acc_offset_m_s2


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), abs(a @ b)))


def _moved(truth, angle_rad: float, seed: int):
    """The true axes turned by ``angle_rad`` along a random tangent direction."""
    j1, j2 = truth
    rng = np.random.default_rng(seed)
    direction = rng.standard_normal(4)
    direction /= np.linalg.norm(direction)
    frame = np.zeros((6, 4))
    for k, j in enumerate((j1, j2)):
        helper = np.eye(3)[np.argmin(np.abs(j))]
        t1 = np.cross(j, helper)
        t1 /= np.linalg.norm(t1)
        frame[3 * k : 3 * k + 3, 2 * k : 2 * k + 2] = np.stack([t1, np.cross(j, t1)], axis=1)
    return geodesic_step(j1, j2, frame, direction, angle_rad)


def test_refinement_reaches_the_exact_point_of_a_quartic_floor() -> None:
    # Noise-free sequential motion in the horizontal plane: the true axes sit at the gyroscope
    # constraint's kink, the cost is quartic there, and IPOPT stops about 1e-5 rad away.
    moments, truth, max_offset = _moments(
        "horizontal_plane_sequential", 3, NOISE_FREE_OPTIONS, noise_free=True
    )
    start = start_solution(moments, _moved(truth, 3e-5, seed=1), max_offset)
    refined = newton_refine(moments, start, max_offset)
    before = max(_angle(start.j1, truth[0]), _angle(start.j2, truth[1]))
    after = max(_angle(refined.j1, truth[0]), _angle(refined.j2, truth[1]))
    assert before == pytest.approx(3e-5, rel=0.5)
    # each Newton step on a quartic keeps two thirds of the error: 40 steps would leave 3e-12 rad;
    # the errors-in-variables correction for the model's 1e-4 rad/s moves the minimum by ~1e-8 rad
    assert after < 1e-6
    assert refined.corrected_cost < start.corrected_cost
    assert refined.status == start.status and refined.iterations == start.iterations


def test_refinement_hardly_moves_a_converged_quadratic_minimum() -> None:
    # With noise the minimum is quadratic: Newton converges at once, to a point within the noise.
    options = EstimationOptions(remove_gyro_bias=False)
    moments, truth, max_offset = _moments("random_3d", 4, options, noise_free=False)
    start = start_solution(moments, truth, max_offset)
    once = newton_refine(moments, start, max_offset)
    twice = newton_refine(moments, once, max_offset)
    assert _angle(once.j1, truth[0]) < np.radians(0.5)
    # a second refinement starts at the minimum: it moves by rounding at most
    assert max(_angle(twice.j1, once.j1), _angle(twice.j2, once.j2)) < 1e-9
    step = newton_step(moments, once, max_offset)
    assert step is not None and step.move_rad < 1e-9


def test_flat_minimum_accepts_the_exact_point_and_rejects_a_slope() -> None:
    moments, truth, max_offset = _moments(
        "horizontal_plane_sequential", 5, NOISE_FREE_OPTIONS, noise_free=True
    )
    exact = newton_refine(
        moments, start_solution(moments, _moved(truth, 2e-6, seed=2), max_offset), max_offset
    )
    assert max(_angle(exact.j1, truth[0]), _angle(exact.j2, truth[1])) < 1e-6
    probe = np.radians(NOISE_FREE_OPTIONS.reweighting_tol_deg)
    assert flat_minimum(moments, exact, max_offset, probe)
    off = start_solution(moments, _moved(truth, 1e-3, seed=3), max_offset)
    assert not flat_minimum(moments, off, max_offset, probe)
