"""Self-checks of the simulator (design.simulator): the physics must be exact, so these can fail.

Tolerances: identities that hold algebraically (rest norms, constraints at the truth) are checked to
1e-12 relative or 1e-9 absolute (rounding in float64 is ~1e-15 of the signal size). Finite-difference
checks of accelerations use the central second difference (x(t+h) - 2x(t) + x(t-h)) / h^2 with
truncation error h^2/12 max|x''''| and rounding about 4 eps |x| / h^2. The motions are C^3 (septic
ramps), so |x''''| is bounded piecewise: ~20 m/s^4 for the slow motions at 0.3 m lever arms, ~3e3
for the fast one (|w|^4 |r|). With h = 2.5e-4 s the truncation is ~1e-7 (slow) and ~2e-5 (fast)
and the rounding ~1e-8: tolerances 1e-6 and 1e-4. Rates use first differences with k = 1e-4 s.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from functools import cache

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from design import motions
from design.joints import ApproximateHinge
from design.motions import MOTIONS, make_motion, motion_timing, sequential_tilted
from design.simulator import (
    DEFAULT_LEVER_ARM_M,
    GRAVITY_WORLD_M_S2,
    MAX_SIMULATION_SAMPLES,
    SIMULATION_MEMORY_BUDGET_BYTES,
    Mounting,
    SensorModel,
    Simulation,
    SimulationSizeError,
    forward_model,
    random_mounting,
    simulate,
    simulate_named,
    simulation_samples,
)
from design.trajectory import E_Z, Motion, RotationProduct, SinusoidSum, Window
from estimation.exceptions import OptionsError
from estimation.geometry import matrix_to_quat, quat_multiply, quat_to_matrix, random_rotation
from estimation.residuals import acc_residual, gyro_residual, gyro_residual_norm
from estimation.trial import GRAVITY_M_S2, Trial

PAPER_MOTIONS = [name for name in MOTIONS if name not in ("fast", "gait")]


@cache
def noise_free(name: str, seed: int = 0) -> Simulation:
    return simulate_named(name, seed=seed, noise_free=True)


def zero_lever_mountings(seed: int) -> tuple[Mounting, Mounting]:
    rng = np.random.default_rng(seed)
    return Mounting(random_rotation(rng)), Mounting(random_rotation(rng))


def large_lever_mountings(seed: int) -> tuple[Mounting, Mounting]:
    rng = np.random.default_rng(seed)
    return (
        random_mounting(rng, segment=1, lever_arm_m=0.3, offset_std_m=0.05),
        random_mounting(rng, segment=2, lever_arm_m=0.3, offset_std_m=0.05),
    )


def lever_term(gyr: np.ndarray, dgyr: np.ndarray, point: np.ndarray) -> np.ndarray:
    """dw x q + w x (w x q) in sensor coordinates (the G_i q of docs/theory.md section 2)."""
    return np.cross(dgyr, point) + np.cross(gyr, np.cross(gyr, point))


# ----------------------------------------------------------------------------------------------------
# options and mountings


def test_sensor_model_defaults_and_presets() -> None:
    model = SensorModel()
    assert model.sampling_rate_hz == 100.0
    assert model.gyr_noise_rad_s == 0.005 and model.acc_noise_m_s2 == 0.03
    assert model.gyr_bias_std_rad_s == 0.0 and model.acc_bias_std_m_s2 == 0.0
    assert model.gyr_range_rad_s is None and model.acc_range_m_s2 is None
    ideal = SensorModel.noise_free(200.0)
    assert ideal.sampling_rate_hz == 200.0 and ideal.gyr_noise_rad_s == ideal.acc_noise_m_s2 == 0.0
    mems = SensorModel.typical_mems()
    assert mems.gyr_bias_std_rad_s == 0.02 and mems.gyr_range_rad_s == pytest.approx(34.906585)
    assert mems.without_errors() == dataclasses.replace(
        mems, gyr_noise_rad_s=0.0, acc_noise_m_s2=0.0, gyr_bias_std_rad_s=0.0, acc_bias_std_m_s2=0.0
    )


def test_sensor_model_rejects_unknown_field() -> None:
    with pytest.raises(TypeError):
        SensorModel(gyro_noise=0.1)  # type: ignore[call-arg]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("sampling_rate_hz", 0.5),
        ("sampling_rate_hz", float("nan")),
        ("gyr_noise_rad_s", -0.1),
        ("acc_noise_m_s2", float("inf")),
        ("gyr_bias_std_rad_s", -1.0),
        ("acc_bias_std_m_s2", "0.1"),
        ("gyr1_bias_rad_s", (0.1, 0.2)),
        ("acc2_bias_m_s2", (0.0, float("nan"), 0.0)),
        ("gyr_range_rad_s", 0.0),
        ("acc_range_m_s2", -5.0),
    ],
)
def test_sensor_model_range_checks_name_field_and_value(field: str, value: object) -> None:
    with pytest.raises(OptionsError, match=field) as info:
        SensorModel(**{field: value})
    assert repr(value)[:3] in str(info.value)


def test_mounting_validation() -> None:
    with pytest.raises(OptionsError, match="orthonormal"):
        Mounting(np.diag([1.0, 1.0, 1.1]))
    with pytest.raises(OptionsError, match="determinant"):
        Mounting(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(OptionsError, match="lever_arm_m"):
        Mounting(np.eye(3), lever_arm_m=(0.1, 0.2))
    m = Mounting(np.eye(3), lever_arm_m=[0.1, 0.0, 0.0])
    with pytest.raises(ValueError):
        m.rotation[0, 0] = 2.0


def test_random_mounting_points_along_the_segment() -> None:
    rng = np.random.default_rng(0)
    m1 = random_mounting(rng, segment=1, offset_std_m=0.0)
    m2 = random_mounting(rng, segment=2, lever_arm_m=0.25, offset_std_m=0.0)
    np.testing.assert_array_equal(m1.lever_arm_m, [-DEFAULT_LEVER_ARM_M, 0.0, 0.0])
    np.testing.assert_array_equal(m2.lever_arm_m, [0.25, 0.0, 0.0])
    np.testing.assert_allclose(m1.rotation.T @ m1.rotation, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(m2.joint_centre_in_sensor_m, -m2.rotation.T @ m2.lever_arm_m)
    with pytest.raises(OptionsError, match="segment"):
        random_mounting(rng, segment=3)


# ----------------------------------------------------------------------------------------------------
# exact physics


@pytest.mark.parametrize("name", list(MOTIONS))
def test_rest_phases_measure_gravity_only(name: str) -> None:
    sim = noise_free(name)
    rest = sim.truth.rest_mask
    assert rest.sum() > 1000
    for gyr, acc in ((sim.trial.gyr1, sim.trial.acc1), (sim.trial.gyr2, sim.trial.acc2)):
        np.testing.assert_array_equal(gyr[rest], 0.0)
        norm = np.linalg.norm(acc[rest], axis=1)
        assert np.max(np.abs(norm - GRAVITY_M_S2)) < 1e-12 * GRAVITY_M_S2
    # and the specific force does change while moving
    assert max(np.max(np.abs(acc - acc[0])) for acc in (sim.trial.acc1, sim.trial.acc2)) > 0.1


def _integrate_rk4(gyr: np.ndarray, q0: np.ndarray, rate_hz: float) -> np.ndarray:
    """RK4 on dq/dt = q * [0, w] / 2 with step 2 / rate (samples k, k+1, k+2 as start, mid, end)."""
    step = 2.0 / rate_hz
    pure = np.hstack([np.zeros((gyr.shape[0], 1)), gyr])
    # right multiplication by [0, w] as a 4 x 4 matrix per sample, built with the project's product
    omega = 0.5 * np.stack([quat_multiply(np.eye(4)[k], pure) for k in range(4)], axis=-1)
    quats = [q0]
    q = q0
    for k in range(0, gyr.shape[0] - 2, 2):
        k1 = omega[k] @ q
        k2 = omega[k + 1] @ (q + 0.5 * step * k1)
        k3 = omega[k + 1] @ (q + 0.5 * step * k2)
        k4 = omega[k + 2] @ (q + step * k3)
        q = q + step / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        q = q / np.linalg.norm(q)
        quats.append(q)
    return np.array(quats)


@pytest.mark.parametrize("name", ["random_3d", "sequential_tilted"])
def test_integrated_gyroscope_reproduces_sensor_orientation(name: str) -> None:
    # 10 s at 1000 Hz. RK4 with step H = 2 ms has a global error ~ T H^4 max|d^5 q / dt^5| / 2880,
    # ~1e-12 rad for rates below 2 rad/s (observed: 1e-11 at most), and rounding adds ~5000 eps; a
    # bound of 1e-9 rad leaves margin yet catches any error in the rates (a 1e-6 relative scale
    # error alone gives ~1e-5 rad) or a frame mix-up (~1 rad).
    if name == "sequential_tilted":
        motion = sequential_tilted(duration_s=8.0, rest_s=1.0, seed=2, n_repeats=1)
    else:
        motion = make_motion(name, duration_s=8.0, rest_s=1.0, seed=2)
    sim = simulate(motion, sensor=SensorModel.noise_free(1000.0), seed=2)
    truth = sim.truth
    for gyr, rot, mount in (
        (sim.trial.gyr1, truth.clean.R1, truth.mounting1),
        (sim.trial.gyr2, truth.clean.R2, truth.mounting2),
    ):
        sensor_rot = rot @ mount.rotation
        quats = _integrate_rk4(gyr, matrix_to_quat(sensor_rot[0]), 1000.0)
        reference = sensor_rot[0 : 2 * len(quats) : 2]
        error = np.einsum("nji,njk->nik", quat_to_matrix(quats), reference)
        angle = np.linalg.norm(Rotation.from_matrix(error).as_rotvec(), axis=1)
        assert np.max(angle) < 1e-9
        travelled = np.einsum("ji,njk->nik", sensor_rot[0], sensor_rot)
        assert np.max(Rotation.from_matrix(travelled).magnitude()) > 0.1  # it did move


@pytest.mark.parametrize(("name", "tol"), [("random_3d", 1e-6), ("static_poses", 1e-6), ("fast", 1e-4)])
def test_sensor_signals_match_finite_differences(name: str, tol: float) -> None:
    motion = make_motion(name, seed=4)
    m1, m2 = large_lever_mountings(4)
    t = np.random.default_rng(4).uniform(motion.rest_s, motion.rest_s + motion.duration_s, 20)
    h = 2.5e-4  # second differences of positions
    k = 1e-4  # first differences of rates: truncation k^2/6 |d3w/dt3| < 1e-7 (slow), 1e-5 (fast)
    now, plus, minus = (forward_model(motion, t + d, m1, m2) for d in (0.0, h, -h))
    plus_k, minus_k = (forward_model(motion, t + d, m1, m2) for d in (k, -k))
    for i, mount in ((1, m1), (2, m2)):
        position = [getattr(s, f"sensor_position{i}_m") for s in (now, plus, minus)]
        fd_acc = (position[1] - 2.0 * position[0] + position[2]) / (h * h)
        acc_world = getattr(now, f"sensor_acceleration{i}_m_s2")
        np.testing.assert_allclose(fd_acc, acc_world, atol=tol)
        # the accelerometer is the specific force of that acceleration, in the sensor frame
        sensor_rot = getattr(now, f"R{i}") @ mount.rotation
        specific = np.einsum("nij,nj->ni", sensor_rot, getattr(now, f"acc{i}"))
        np.testing.assert_allclose(specific + GRAVITY_WORLD_M_S2, acc_world, atol=1e-12)
        # gyroscope: body rate of the sensor orientation; dgyr: its derivative (central differences)
        rot_p = getattr(plus_k, f"R{i}") @ mount.rotation
        rot_m = getattr(minus_k, f"R{i}") @ mount.rotation
        relative = np.einsum("nji,njk->nik", rot_m, rot_p)
        fd_rate = Rotation.from_matrix(relative).as_rotvec() / (2.0 * k)
        np.testing.assert_allclose(fd_rate, getattr(now, f"gyr{i}"), atol=tol)
        fd_dgyr = (getattr(plus_k, f"gyr{i}") - getattr(minus_k, f"gyr{i}")) / (2.0 * k)
        np.testing.assert_allclose(fd_dgyr, getattr(now, f"dgyr{i}"), atol=tol)


@pytest.mark.parametrize("name", list(MOTIONS))
def test_gyroscope_constraint_holds_at_the_truth(name: str) -> None:
    sim = noise_free(name)
    j1, j2 = sim.truth.j1, sim.truth.j2
    trial = sim.trial
    assert np.max(np.abs(gyro_residual_norm(trial.gyr1, trial.gyr2, j1, j2))) < 1e-9
    assert np.max(np.abs(gyro_residual(trial.gyr1, trial.gyr2, j1, j2))) < 1e-9
    # the constraint is informative: a wrong axis violates it (except for the rigid 'fixed' motion)
    if name != "fixed":
        wrong = np.array([1.0, 0.0, 0.0]) if abs(j1[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        assert np.max(np.abs(gyro_residual(trial.gyr1, trial.gyr2, wrong, j2))) > 1e-2


@pytest.mark.parametrize("name", list(MOTIONS))
def test_accelerometer_constraint_is_exact_with_zero_lever_arms(name: str) -> None:
    # Both sensors sit at the joint centre, so they see the same acceleration: h2 = 0 at any speed,
    # even with a moving joint centre (random_3d and fast translate it).
    m1, m2 = zero_lever_mountings(5)
    sim = simulate(make_motion(name, seed=5), mounting1=m1, mounting2=m2, noise_free=True, seed=5)
    residual = acc_residual(sim.trial.acc1, sim.trial.acc2, sim.truth.j1, sim.truth.j2)
    assert np.max(np.abs(residual)) < 1e-9
    # sign-sensitive: the flipped pairing violates it whenever the axis is not horizontal
    if name != "vertical_plane":
        flipped = acc_residual(sim.trial.acc1, sim.trial.acc2, sim.truth.j1, -sim.truth.j2)
        assert np.max(np.abs(flipped)) > 1.0


def test_fast_motion_with_lever_arms_breaks_h2_exactly_as_predicted() -> None:
    m1, m2 = large_lever_mountings(6)
    sim = simulate(make_motion("fast", seed=6), mounting1=m1, mounting2=m2, noise_free=True, seed=6)
    truth, trial = sim.truth, sim.trial
    residual = acc_residual(trial.acc1, trial.acc2, truth.j1, truth.j2)
    # prediction from sensor-frame quantities only: lever arm r_i' = M_i' r_i in sensor i
    r1 = m1.rotation.T @ m1.lever_arm_m
    r2 = m2.rotation.T @ m2.lever_arm_m
    predicted = (
        lever_term(trial.gyr1, truth.clean.dgyr1, r1) @ truth.j1
        - lever_term(trial.gyr2, truth.clean.dgyr2, r2) @ truth.j2
    )
    np.testing.assert_allclose(residual, predicted, rtol=0, atol=1e-9)
    assert np.sqrt(np.mean(residual**2)) > 1.0


def test_exact_accelerometer_constraint_with_joint_positions_holds_on_fast_motion() -> None:
    # The joint centre sits at o_i (sensor-i frame) relative to sensor i, so its specific force in
    # sensor-i coordinates is a_i + G_i o_i; both sensors see the same point, so the projections on
    # the axis agree. (docs/theory.md section 2 writes a_i - G_i o_i: that form holds with o_i replaced by the
    # sensor position relative to the joint, M_i' r_i = -o_i; checked below.)
    m1, m2 = large_lever_mountings(7)
    sim = simulate(make_motion("fast", seed=7), mounting1=m1, mounting2=m2, noise_free=True, seed=7)
    truth, trial = sim.truth, sim.trial
    g1, g2 = trial.gyr1, trial.gyr2
    dg1, dg2 = truth.clean.dgyr1, truth.clean.dgyr2

    def violation(o1: np.ndarray, o2: np.ndarray) -> np.ndarray:
        joint1 = trial.acc1 + lever_term(g1, dg1, o1)
        joint2 = trial.acc2 + lever_term(g2, dg2, o2)
        return joint1 @ truth.j1 - joint2 @ truth.j2

    assert np.max(np.abs(violation(truth.o1, truth.o2))) < 1e-9
    # The sign convention of docs/theory.md, section 2: a_i - G_i q_i with q_i = M_i' r_i = -o_i
    np.testing.assert_allclose(truth.lever_arm1_sensor_m, -truth.o1, atol=1e-15)
    theory = (trial.acc1 - lever_term(g1, dg1, truth.lever_arm1_sensor_m)) @ truth.j1 - (
        trial.acc2 - lever_term(g2, dg2, truth.lever_arm2_sensor_m)
    ) @ truth.j2
    assert np.max(np.abs(theory)) < 1e-9
    # the point is determined only up to a common shift along the axis (given the gyro constraint) ...
    shift = 0.37
    assert np.max(np.abs(violation(truth.o1 + shift * truth.j1, truth.o2 + shift * truth.j2))) < 1e-9
    # ... but a shift off the axis, or the opposite sign of o, breaks it
    off_axis = np.cross(truth.j1, [1.0, 0.0, 0.0])
    assert np.max(np.abs(violation(truth.o1 + 0.05 * off_axis, truth.o2))) > 0.1
    assert np.max(np.abs(violation(-truth.o1, -truth.o2))) > 1.0


# ----------------------------------------------------------------------------------------------------
# motions seen by the sensors


@pytest.mark.parametrize("name", PAPER_MOTIONS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_paper_motions_stay_below_2_rad_s_and_2_m_s2(name: str, seed: int) -> None:
    truth = noise_free(name, seed).truth
    clean = truth.clean
    for gyr, acc in (
        (clean.gyr1, clean.sensor_acceleration1_m_s2),
        (clean.gyr2, clean.sensor_acceleration2_m_s2),
    ):
        assert np.max(np.linalg.norm(gyr, axis=1)) < 2.0
        assert np.max(np.linalg.norm(acc, axis=1)) < 2.0


def test_vertical_plane_rates_are_parallel_to_the_axes() -> None:
    sim = noise_free("vertical_plane")
    for gyr, j in ((sim.trial.gyr1, sim.truth.j1), (sim.trial.gyr2, sim.truth.j2)):
        assert np.max(np.linalg.norm(np.cross(gyr, j), axis=1)) < 1e-12
        assert np.max(np.abs(sim.trial.acc1 @ sim.truth.j1)) < 1e-9  # axis horizontal: j'a = 0
    world_axis = sim.truth.R1 @ sim.truth.joint_axis_segment
    assert np.max(np.abs(world_axis[:, 2])) < 1e-12


@pytest.mark.parametrize("name", ["horizontal_plane_sequential", "sequential_tilted"])
def test_sequential_motions_move_one_sensor_at_a_time(name: str) -> None:
    sim = noise_free(name)
    n1 = np.linalg.norm(sim.trial.gyr1, axis=1)
    n2 = np.linalg.norm(sim.trial.gyr2, axis=1)
    assert np.sum((n2 == 0.0) & (n1 > 0.2)) > 500
    assert np.sum((n1 == 0.0) & (n2 > 0.2)) > 500
    world_axis = sim.truth.R1 @ sim.truth.joint_axis_segment
    if name == "horizontal_plane_sequential":
        np.testing.assert_allclose(world_axis - [0.0, 0.0, 1.0], 0.0, atol=1e-12)
        # vertical axis: j'a = g for both sensors at every sample (no lever-arm term along the axis)
        np.testing.assert_allclose(sim.trial.acc1 @ sim.truth.j1, GRAVITY_M_S2, atol=1e-9)


def test_fixed_motion_moves_both_sensors_as_one_body() -> None:
    sim = noise_free("fixed")
    np.testing.assert_array_equal(sim.truth.joint_angle_rad, sim.truth.joint_angle_rad[0])
    # w2 = R w1 with a constant relative rotation R = M2' A' M1
    relative = sim.truth.mounting2.rotation.T @ sim.truth.clean.R2[0].T @ sim.truth.R1[0]
    relative = relative @ sim.truth.mounting1.rotation
    np.testing.assert_allclose(sim.trial.gyr2, sim.trial.gyr1 @ relative.T, atol=1e-12)


# ----------------------------------------------------------------------------------------------------
# randomness, noise, bias, saturation, outputs


def test_same_seed_gives_identical_output_and_other_seeds_differ() -> None:
    a = simulate_named("random_3d", seed=11, duration_s=10.0, rest_s=2.0)
    b = simulate_named("random_3d", seed=11, duration_s=10.0, rest_s=2.0)
    c = simulate_named("random_3d", seed=12, duration_s=10.0, rest_s=2.0)
    for name in ("acc1", "gyr1", "acc2", "gyr2"):
        np.testing.assert_array_equal(getattr(a.trial, name), getattr(b.trial, name))
        assert not np.array_equal(getattr(a.trial, name), getattr(c.trial, name))
    np.testing.assert_array_equal(a.truth.j1, b.truth.j1)
    assert a.truth.to_dict() == b.truth.to_dict()


def test_noise_free_and_noisy_runs_share_mountings_and_motion() -> None:
    motion = make_motion("random_3d", duration_s=20.0, rest_s=5.0, seed=3)
    sensor = SensorModel(gyr_bias_std_rad_s=0.02, acc_bias_std_m_s2=0.05)
    noisy = simulate(motion, sensor=sensor, seed=3)
    clean = simulate(motion, sensor=sensor, seed=3, noise_free=True)
    np.testing.assert_array_equal(noisy.truth.j1, clean.truth.j1)
    np.testing.assert_array_equal(noisy.truth.o2, clean.truth.o2)
    np.testing.assert_array_equal(noisy.truth.clean.gyr1, clean.trial.gyr1)
    np.testing.assert_array_equal(clean.truth.gyr1_bias_rad_s, 0.0)
    for name, std, bias in (
        ("gyr1", 0.005, noisy.truth.gyr1_bias_rad_s),
        ("acc2", 0.03, noisy.truth.acc2_bias_m_s2),
    ):
        error = getattr(noisy.trial, name) - getattr(clean.trial, name)
        # 3001 samples per axis: the std estimate is good to ~1.3 %, the mean to ~std / 55
        np.testing.assert_allclose(np.std(error - bias, axis=0), std, rtol=0.08)
        np.testing.assert_allclose(np.mean(error, axis=0), bias, atol=5 * std / np.sqrt(error.shape[0]))
        assert np.linalg.norm(bias) > 0.0


def test_fixed_biases_are_added_in_the_sensor_frame() -> None:
    sensor = SensorModel.noise_free()
    sensor = dataclasses.replace(sensor, gyr1_bias_rad_s=(0.01, -0.02, 0.03), acc2_bias_m_s2=(0.1, 0, 0))
    sim = simulate(make_motion("fixed", duration_s=5.0, rest_s=1.0), sensor=sensor, seed=1)
    np.testing.assert_allclose(sim.trial.gyr1 - sim.truth.clean.gyr1, [[0.01, -0.02, 0.03]] * 701, atol=1e-15)
    np.testing.assert_allclose(sim.trial.acc2 - sim.truth.clean.acc2, [[0.1, 0.0, 0.0]] * 701, atol=1e-14)
    np.testing.assert_array_equal(sim.trial.gyr2, sim.truth.clean.gyr2)


def test_gyroscope_bias_drift_is_linear_in_time_and_leaves_the_other_streams_alone() -> None:
    motion = make_motion("random_3d", duration_s=20.0, rest_s=5.0, seed=2)
    steady = SensorModel(gyr_noise_rad_s=0.0, acc_noise_m_s2=0.0, gyr_bias_std_rad_s=0.02)
    drifting = dataclasses.replace(steady, gyr_bias_drift_std_rad_s2=1e-4)
    a, b = simulate(motion, sensor=steady, seed=4), simulate(motion, sensor=drifting, seed=4)
    t = b.trial.time_s[:, None]
    assert np.all(b.truth.gyr1_bias_drift_rad_s2 != 0.0) and np.all(b.truth.gyr2_bias_drift_rad_s2 != 0.0)
    np.testing.assert_array_equal(a.truth.gyr1_bias_drift_rad_s2, 0.0)
    # the same constant biases, mountings and clean signals; the gyroscopes gain exactly b_drift * t
    np.testing.assert_array_equal(a.truth.gyr1_bias_rad_s, b.truth.gyr1_bias_rad_s)
    np.testing.assert_allclose(b.trial.gyr1 - a.trial.gyr1, t * b.truth.gyr1_bias_drift_rad_s2, atol=1e-15)
    np.testing.assert_allclose(b.trial.gyr2 - a.trial.gyr2, t * b.truth.gyr2_bias_drift_rad_s2, atol=1e-15)
    np.testing.assert_array_equal(b.trial.acc1, a.trial.acc1)
    assert b.truth.to_dict()["gyr1_bias_drift_rad_s2"] == list(b.truth.gyr1_bias_drift_rad_s2)
    np.testing.assert_array_equal(drifting.without_errors().gyr_bias_drift_std_rad_s2, 0.0)
    with pytest.raises(OptionsError, match="gyr_bias_drift_std_rad_s2"):
        SensorModel(gyr_bias_drift_std_rad_s2=-1.0)


def test_saturation_clips_and_records_rows() -> None:
    sensor = SensorModel(gyr_noise_rad_s=0.0, acc_noise_m_s2=0.0, gyr_range_rad_s=1.0, acc_range_m_s2=9.0)
    sim = simulate(make_motion("horizontal_plane_sequential", seed=0), sensor=sensor, seed=0)
    clean = sim.truth.clean
    assert np.max(np.abs(sim.trial.gyr2)) == 1.0
    expected1 = (np.abs(clean.gyr1) > 1.0).any(axis=1) | (np.abs(clean.acc1) > 9.0).any(axis=1)
    expected2 = (np.abs(clean.gyr2) > 1.0).any(axis=1) | (np.abs(clean.acc2) > 9.0).any(axis=1)
    np.testing.assert_array_equal(sim.truth.saturated1, expected1)
    np.testing.assert_array_equal(sim.truth.saturated2, expected2)
    assert 0 < sim.truth.saturated_rows.size < sim.trial.n_samples
    unclipped = ~sim.truth.saturated2
    np.testing.assert_array_equal(sim.trial.gyr2[unclipped], clean.gyr2[unclipped])
    assert sim.truth.to_dict()["n_saturated_rows"] == sim.truth.saturated_rows.size


def test_trial_sampling_metadata_and_sidecar() -> None:
    sim = simulate_named("static_poses", seed=9, rest_s=2.0, noise_free=True)
    trial, truth = sim.trial, sim.truth
    assert isinstance(trial, Trial)
    assert trial.n_samples == round(sim.motion.total_duration_s * 100.0) + 1
    assert trial.time_s[-1] == pytest.approx(sim.motion.total_duration_s)
    assert trial.metadata["motion"] == "static_poses" and trial.metadata["seed"] == 9
    assert truth.joint_angle_rad.shape == (trial.n_samples,)
    assert truth.R1.shape == (trial.n_samples, 3, 3)
    np.testing.assert_allclose(truth.j1, truth.mounting1.rotation.T @ [0.0, 0.0, 1.0])
    np.testing.assert_allclose(np.linalg.norm(truth.j2), 1.0)
    np.testing.assert_allclose(truth.o1, -truth.mounting1.rotation.T @ truth.lever_arm1_m)
    sidecar = json.loads(json.dumps(truth.to_dict()))
    assert sidecar["motion"] == "static_poses" and sidecar["seed"] == 9
    np.testing.assert_allclose(sidecar["j1"], truth.j1)
    assert sidecar["sensor"]["sampling_rate_hz"] == 100.0
    assert sidecar["mounting2"]["lever_arm_m"] == truth.lever_arm2_m.tolist()
    assert sidecar["duration_s"] == sim.motion.duration_s and sidecar["rest_s"] == 2.0


def test_fast_motion_builds_a_trial() -> None:
    sim = noise_free("fast")
    assert sim.trial.metadata["motion"] == "fast"
    assert np.max(np.linalg.norm(sim.trial.gyr2, axis=1)) > 5.0


def test_implausible_but_correct_rates_do_not_raise_unit_errors() -> None:
    # 40 rad/s spin: above the Trial's deg/s heuristic, yet SI by construction
    spin = Window(1.0, 9.0, 1.0) * SinusoidSum((40.0 / (2 * np.pi * 0.5),), (0.5,), (0.0,))
    motion = Motion("spin", "test", RotationProduct(axes=[E_Z], angles=(spin,)), spin, 8.0, 1.0)
    sim = simulate(motion, noise_free=True)
    assert np.percentile(np.linalg.norm(sim.trial.gyr2, axis=1), 99) > 35.0


def test_simulate_rejects_bad_arguments() -> None:
    with pytest.raises(OptionsError, match="Motion"):
        simulate("random_3d")  # type: ignore[arg-type]
    with pytest.raises(OptionsError, match="SensorModel"):
        simulate(make_motion("fixed"), sensor={"sampling_rate_hz": 100.0})  # type: ignore[arg-type]
    with pytest.raises(OptionsError, match="valid motions"):
        simulate_named("walk")


SWING = SinusoidSum((0.3,), (0.5,), (0.0,))


@pytest.mark.parametrize(
    ("build", "fragment"),
    [
        # Motion objects are cheap to make; simulate() refuses them before its time grid
        (
            lambda: simulate(Motion("long", "", RotationProduct(axes=[E_Z], angles=(SWING,)), SWING, 1e9)),
            "1e+09 s",
        ),
        # simulate_named() refuses before the motion (evaluated on a 2 ms grid) is built
        (lambda: simulate_named("random_3d", duration_s=1e9), "1e+09 s"),
        (lambda: simulate_named("fast", rest_s=1e9), "2e+09 s"),
        (
            lambda: simulate_named("fixed", sensor=SensorModel(sampling_rate_hz=1000.0), duration_s=1e9),
            "at 1000 Hz would be 1000000020001 samples",
        ),
    ],
)
def test_absurd_simulations_are_refused_before_anything_is_allocated(build, fragment: str) -> None:
    """Each of these was a numpy MemoryError (terabytes asked for) before the size check."""
    start = time.perf_counter()
    with pytest.raises(SimulationSizeError, match="shorten the motion or its rests") as excinfo:
        build()
    assert time.perf_counter() - start < 2.0
    message = str(excinfo.value)
    assert fragment in message and f"at most MAX_SIMULATION_SAMPLES = {MAX_SIMULATION_SAMPLES}" in message
    assert isinstance(excinfo.value, OptionsError)


def test_simulation_at_the_size_limit_is_allowed() -> None:
    assert simulation_samples(49_999.99, 100.0) == MAX_SIMULATION_SAMPLES
    with pytest.raises(SimulationSizeError, match="5000001 samples"):
        simulation_samples(50_000.0, 100.0)


# --------------------------------------------------------------------------------------------------
# Memory: the motions' 2 ms rate grid is evaluated in chunks, and the costlier forward models of
# design.realism have a lower sample limit (the measurements are in the docstring of
# MAX_SIMULATION_SAMPLES; no test here allocates more than a few MB).


@pytest.mark.parametrize(("start_s", "stop_s"), [(0.0, 1.0), (10.0, 50.0), (3.7, 3.7), (12.345, 99.9)])
@pytest.mark.parametrize("chunk", [1, 2, 97, 50_000])
def test_rate_grid_chunks_are_exactly_the_points_of_numpy_arange(
    monkeypatch: pytest.MonkeyPatch, start_s: float, stop_s: float, chunk: int
) -> None:
    monkeypatch.setattr(motions, "_RATE_GRID_CHUNK", chunk)
    step = motions._RATE_GRID_S
    chunks = list(motions._rate_grid(start_s, stop_s))
    assert all(0 < c.size <= chunk for c in chunks)
    np.testing.assert_array_equal(np.concatenate(chunks), np.arange(start_s, stop_s + step, step))


@pytest.mark.parametrize("name", list(MOTIONS))
def test_chunking_the_rate_grid_leaves_every_named_motion_unchanged(
    monkeypatch: pytest.MonkeyPatch, name: str
) -> None:
    """Bit for bit: each grid point is evaluated on its own, and a maximum does not depend on grouping."""
    duration, _ = motion_timing(name)
    grid_points = math.ceil((duration + motions._RATE_GRID_S) / motions._RATE_GRID_S)
    assert grid_points <= motions._RATE_GRID_CHUNK  # so the default is the unchunked evaluation
    whole = simulate_named(name, seed=5)
    monkeypatch.setattr(motions, "_RATE_GRID_CHUNK", 97)  # 100-200 chunks, none aligned to anything
    chunked = simulate_named(name, seed=5)
    assert chunked.motion.parameters == whole.motion.parameters
    for field in ("acc1", "gyr1", "acc2", "gyr2"):
        np.testing.assert_array_equal(getattr(chunked.trial, field), getattr(whole.trial, field))
    for field in dataclasses.fields(whole.truth.clean):
        np.testing.assert_array_equal(
            getattr(chunked.truth.clean, field.name), getattr(whole.truth.clean, field.name)
        )


@pytest.mark.parametrize(
    ("kwargs", "words", "limit"),
    [
        # SIMULATION_MEMORY_BUDGET_BYTES // (1600 + 10 * 270): a 1 kHz mount grid, 10 points per sample
        (
            {"mount": "foam"},
            "with mount 'foam' (integrated on an internal grid of 1000 Hz, 10 points",
            744_186,
        ),
        ({"mount": ("rigid", "skin")}, "with mounts 'rigid' and 'skin'", 744_186),
        # SIMULATION_MEMORY_BUDGET_BYTES // 1600: the forward model of design.realism, no grid
        ({"joint": ApproximateHinge()}, "with an approximate hinge", 2_000_000),
    ],
)
def test_costlier_forward_models_have_a_lower_sample_limit(kwargs: dict, words: str, limit: int) -> None:
    assert SIMULATION_MEMORY_BUDGET_BYTES == MAX_SIMULATION_SAMPLES * 640  # as documented
    longest_s = (limit - 1) / 100.0
    assert simulation_samples(longest_s, 100.0, **kwargs) == limit
    assert simulation_samples(longest_s, 100.0) == limit  # rigid mounts on an exact hinge: no new limit
    with pytest.raises(SimulationSizeError, match="shorten the motion or its rests, or use") as excinfo:
        simulation_samples(longest_s + 0.01, 100.0, **kwargs)
    message = str(excinfo.value)
    assert (
        f"a motion of {longest_s + 0.01:g} s (rests included) at 100 Hz would be {limit + 1} samples"
        in message
    )
    assert words in message
    assert f"at most {limit} samples ({longest_s:g} s at 100 Hz)" in message
    assert f"MAX_SIMULATION_SAMPLES = {MAX_SIMULATION_SAMPLES}" in message
    assert isinstance(excinfo.value, OptionsError)


def test_the_mount_grid_limit_follows_the_sampling_rate() -> None:
    """At 40 Hz the mount grid has 25 points per sample, at 1 kHz and above one."""
    for rate, points in ((40.0, 25), (250.0, 4), (1000.0, 1), (2000.0, 1)):
        limit = SIMULATION_MEMORY_BUDGET_BYTES // (1600 + 270 * points)
        assert simulation_samples((limit - 1) / rate, rate, mount="skin") == limit
        with pytest.raises(SimulationSizeError, match=f"{points} points per sample") as excinfo:
            simulation_samples(limit / rate, rate, mount="skin")
        assert f"at most {limit} samples" in str(excinfo.value)


def test_long_non_rigid_simulations_are_refused_before_anything_is_built() -> None:
    start = time.perf_counter()
    with pytest.raises(SimulationSizeError, match="with mount 'foam'"):
        simulate_named("fast", duration_s=9_000.0, mount="foam")  # the motion would take 20 s to build
    long_motion = Motion("long", "", RotationProduct(axes=[E_Z], angles=(SWING,)), SWING, 3e4)
    with pytest.raises(SimulationSizeError, match="with an approximate hinge"):
        simulate(long_motion, joint=ApproximateHinge())
    with pytest.raises(SimulationSizeError, match="with mounts 'foam' and 'rigid'"):
        simulate(long_motion, mount=("foam", "rigid"))
    assert time.perf_counter() - start < 2.0
    with pytest.raises(OptionsError, match="mount"):
        simulation_samples(10.0, 100.0, mount="jelly")
