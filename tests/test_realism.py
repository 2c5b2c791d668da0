"""Non-rigid mounts and approximate hinges in the simulator (design.mounting, design.joints, design.realism).

What is checked: the rigid default is the original simulator bit for bit and the original random
streams are untouched; the mount kinematics are exact (finite differences converge, the gyroscope of a
still segment shows exactly the mount's rate); the presets have the documented wobble frequencies and
amplitudes; the approximate hinge's truth is the best-fit hinge of the relative orientation; the
estimator stays within a documented margin on the foam and skin presets.

Finite differences: with the smooth parts of a mount (drift, joint coupling, pivot) the kinematics are
C^3, so central differences at h = 2.5e-4 s are accurate to ~h^2 |f'''| (1e-6 relative). The oscillator
parts are forced by a piecewise-linear interpolant on the internal grid (kinks at every grid point), so
their differences converge more slowly; there the check is that halving h shrinks the error at least 2x
and that the error is below 0.3 % of the signal.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy import integrate, optimize, signal
from scipy.spatial.transform import Rotation

from design.joints import ApproximateHinge, HingeJoint, fit_hinge_axis
from design.motions import make_motion
from design.mount_dynamics import oscillator_filter
from design.mounting import MOUNT_PRESETS, MountModel, TranslationModel, WobbleModel, mount_preset
from design.simulator import (
    GRAVITY_WORLD_M_S2,
    SensorModel,
    forward_model,
    random_mounting,
    simulate,
    simulate_named,
)
from design.trajectory import E_Z, Constant, Motion, RotationProduct, SinusoidSum, Window
from estimation import identify
from estimation.exceptions import OptionsError
from estimation.geometry import axis_angle_deg
from estimation.trial import GRAVITY_M_S2

FOAM_NO_IMPACTS = dataclasses.replace(MountModel.foam(), impact_rate_hz=0.0)


def old_pipeline(motion: Motion, sensor: SensorModel, seed: int):
    """The simulator before mounts and joints existed: rigid forward model, then biases and noise."""
    rng_m1, rng_m2, rng_bias, rng_noise = (
        np.random.default_rng(c) for c in np.random.SeedSequence(seed).spawn(4)
    )
    m1, m2 = random_mounting(rng_m1, segment=1), random_mounting(rng_m2, segment=2)
    rate = sensor.sampling_rate_hz
    n = int(round(motion.total_duration_s * rate)) + 1
    clean = forward_model(motion, np.arange(n, dtype=np.float64) / rate, m1, m2)
    draw = rng_bias.standard_normal((4, 3))
    biases = {
        "gyr1": np.array(sensor.gyr1_bias_rad_s) + sensor.gyr_bias_std_rad_s * draw[0],
        "gyr2": np.array(sensor.gyr2_bias_rad_s) + sensor.gyr_bias_std_rad_s * draw[1],
        "acc1": np.array(sensor.acc1_bias_m_s2) + sensor.acc_bias_std_m_s2 * draw[2],
        "acc2": np.array(sensor.acc2_bias_m_s2) + sensor.acc_bias_std_m_s2 * draw[3],
    }
    std = {"gyr": sensor.gyr_noise_rad_s, "acc": sensor.acc_noise_m_s2}
    limit = {"gyr": sensor.gyr_range_rad_s, "acc": sensor.acc_range_m_s2}
    out = {}
    for name in ("gyr1", "acc1", "gyr2", "acc2"):
        x = getattr(clean, name) + biases[name]
        if std[name[:3]] > 0:
            x = x + std[name[:3]] * rng_noise.standard_normal((n, 3))
        out[name] = x if limit[name[:3]] is None else np.clip(x, -limit[name[:3]], limit[name[:3]])
    return out


def still_segment1_motion() -> Motion:
    """Segment 1 never moves; the joint swings segment 2 (10 s, 2 s rest)."""
    swing = SinusoidSum((0.5,), (0.4,), (0.0,), 2.0) * Window(2.0, 12.0, 2.0)
    return Motion(
        name="still_segment_1",
        description="segment 1 fixed, segment 2 swings",
        rotation=RotationProduct(axes=[E_Z], angles=(Constant(0.3),)),
        joint_angle=Constant(0.8) + swing,
        duration_s=10.0,
        rest_s=2.0,
    )


def band_rms(x: np.ndarray, rate_hz: float, band_hz: tuple[float, float]) -> np.ndarray:
    sos = signal.butter(4, band_hz, btype="band", fs=rate_hz, output="sos")
    return np.sqrt(np.mean(signal.sosfiltfilt(sos, x, axis=0) ** 2, axis=0))


def peak_frequency_hz(x: np.ndarray, rate_hz: float, low_hz: float = 2.0) -> float:
    f, p = signal.welch(x, fs=rate_hz, nperseg=512)
    keep = f >= low_hz
    return float(f[keep][np.argmax(p[keep])])


# ---------------------------------------------------------------------------------- compatibility
@pytest.mark.parametrize(
    ("name", "seed", "sensor"),
    [("sequential_tilted", 0, SensorModel.typical_mems()), ("fast", 3, SensorModel())],
)
def test_rigid_preset_is_the_old_simulator_bit_for_bit(name, seed, sensor):
    motion = make_motion(name, seed=seed)
    reference = old_pipeline(motion, sensor, seed)
    default = simulate(motion, sensor=sensor, seed=seed)
    explicit = simulate(motion, sensor=sensor, seed=seed, mount="rigid", joint=HingeJoint())
    pair = simulate(motion, sensor=sensor, seed=seed, mount=("rigid", MountModel.rigid()))
    for sim in (default, explicit, pair):
        for field in ("gyr1", "acc1", "gyr2", "acc2"):
            assert np.array_equal(getattr(sim.trial, field), reference[field]), field
        assert sim.truth.mount1 is None and sim.truth.mount2 is None and sim.truth.joint is None
        assert set(sim.trial.metadata) == {"source", "motion", "seed", "noise_free"}
        assert not {"mount1", "mount2", "joint"} & set(sim.truth.to_dict())


def test_rigid_output_matches_values_recorded_before_the_change():
    """Sums of squares recorded from the simulator before mounts and joints were added."""
    recorded = {
        ("sequential_tilted", 0, True): (
            1170.7025439366394,
            567841.1520870756,
            1403.690254610966,
            568395.7471637893,
        ),
        ("fast", 3, False): (21530.83755644224, 423958.19477222196, 28994.035930679274, 448884.56845776446),
    }
    for (name, seed, mems), sums in recorded.items():
        sim = simulate_named(name, seed=seed, sensor=SensorModel.typical_mems() if mems else None)
        got = [float(np.sum(getattr(sim.trial, f) ** 2)) for f in ("gyr1", "acc1", "gyr2", "acc2")]
        np.testing.assert_allclose(got, sums, rtol=1e-12)


def test_mount_streams_leave_the_original_streams_alone():
    old = np.random.SeedSequence(5).spawn(4)
    new = np.random.SeedSequence(5).spawn(6)[:4]
    for a, b in zip(old, new, strict=True):
        assert np.array_equal(np.random.default_rng(a).random(8), np.random.default_rng(b).random(8))
    motion = make_motion("random_3d", seed=5)
    rigid = simulate(motion, seed=5, sensor=SensorModel.typical_mems())
    foam = simulate(motion, seed=5, sensor=SensorModel.typical_mems(), mount="foam")
    mixed = simulate(motion, seed=5, sensor=SensorModel.typical_mems(), mount=("rigid", "skin"))
    for sim in (foam, mixed):
        for i in (1, 2):
            a, b = getattr(rigid.truth, f"mounting{i}"), getattr(sim.truth, f"mounting{i}")
            assert np.array_equal(a.rotation, b.rotation) and np.array_equal(a.lever_arm_m, b.lever_arm_m)
        for name in ("gyr1_bias_rad_s", "gyr2_bias_rad_s", "acc1_bias_m_s2", "acc2_bias_m_s2"):
            assert np.array_equal(getattr(rigid.truth, name), getattr(sim.truth, name))
        np.testing.assert_array_equal(sim.truth.j1, rigid.truth.j1)
        for f in ("gyr1", "acc2"):  # same noise realisation on top of different clean signals
            noise_rigid = getattr(rigid.trial, f) - getattr(rigid.truth.clean, f)
            noise_sim = getattr(sim.trial, f) - getattr(sim.truth.clean, f)
            np.testing.assert_allclose(noise_sim, noise_rigid, atol=1e-12)
    # the rigid sensor of a mixed run is the rigid run's sensor, exactly
    np.testing.assert_array_equal(mixed.truth.clean.gyr1, rigid.truth.clean.gyr1)
    assert mixed.truth.mount1 is None and mixed.truth.mount2 is not None


def test_same_seed_same_output_and_seeds_differ():
    a = simulate_named("sequential_tilted", seed=2, mount="foam")
    b = simulate_named("sequential_tilted", seed=2, mount="foam")
    c = simulate_named("sequential_tilted", seed=3, mount="foam")
    np.testing.assert_array_equal(a.trial.gyr1, b.trial.gyr1)
    np.testing.assert_array_equal(a.truth.mount1.deflection_angles_rad, b.truth.mount1.deflection_angles_rad)
    assert not np.allclose(a.truth.mount1.deflection_angles_rad, c.truth.mount1.deflection_angles_rad)


# ---------------------------------------------------------------------------------- options
def test_presets_and_their_magnitudes():
    assert set(MOUNT_PRESETS) == {"rigid", "foam", "skin"}
    assert mount_preset("rigid").is_rigid and MountModel().is_rigid
    foam, skin = mount_preset("foam"), mount_preset("skin")
    assert all(8.0 <= f <= 12.0 for f in foam.wobble.frequency_hz) and foam.translation is None
    assert 0.5 <= foam.wobble.motion_rms_deg <= 2.0 and foam.wobble.impact_peak_deg == 8.0
    assert all(3.0 <= f <= 8.0 for f in skin.wobble.frequency_hz + skin.translation.frequency_hz)
    with pytest.raises(OptionsError, match="valid presets: rigid, foam, skin"):
        mount_preset("jelly")


@pytest.mark.parametrize(
    ("factory", "kwargs", "match"),
    [
        (WobbleModel, {"frequency_hz": (10.0, 10.0, 90.0)}, "frequency_hz"),
        (WobbleModel, {"damping_ratio": 0.0}, "damping_ratio"),
        (WobbleModel, {"motion_rms_deg": -1.0}, "motion_rms_deg"),
        (WobbleModel, {"pivot_height_m": 0.5}, "pivot_height_m"),
        (WobbleModel, {"flexion_deg_per_rad": (1.0, 2.0)}, "flexion_deg_per_rad"),
        (WobbleModel, {"inertial_gain": True}, "inertial_gain"),
        (TranslationModel, {"impact_peak_mm": 80.0}, "impact_peak_mm"),
        (TranslationModel, {"motion_reference_rad_s": 0.0}, "motion_reference_rad_s"),
        (MountModel, {"impact_rate_hz": 20.0}, "impact_rate_hz"),
        (MountModel, {"wobble": "foam"}, "wobble"),
        (MountModel, {"name": ""}, "name"),
        (ApproximateHinge, {"axial_deg_per_rad": 45.0}, "axial_deg_per_rad"),
    ],
)
def test_out_of_range_options_raise_options_error(factory, kwargs, match):
    with pytest.raises(OptionsError, match=match):
        factory(**kwargs)


def test_unknown_fields_and_bad_arguments():
    with pytest.raises(TypeError):
        WobbleModel(frequency=10.0)
    motion = make_motion("random_3d", duration_s=4.0, rest_s=1.0)
    with pytest.raises(OptionsError, match="mount must be"):
        simulate(motion, mount=3)
    with pytest.raises(OptionsError, match="two entries"):
        simulate(motion, mount=("foam", "foam", "foam"))
    with pytest.raises(OptionsError, match="joint must be"):
        simulate(motion, joint="knee")
    model = MountModel.foam()
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.impact_rate_hz = 1.0  # type: ignore[misc]


# ---------------------------------------------------------------------------------- exactness
def test_oscillator_filter_is_exact_for_piecewise_linear_forcing():
    step = 1e-3
    t = np.arange(3001) * step
    u = np.interp(t, [0.0, 0.05, 0.3, 0.31, 3.0], [0.0, 40.0, 40.0, -25.0, -25.0])
    b_pos, b_vel, a = oscillator_filter(9.0, 0.2, step)
    w = 2.0 * np.pi * 9.0

    def rhs(time, x):
        return [x[1], np.interp(time, t, u) - 2.0 * 0.2 * w * x[1] - w * w * x[0]]

    ref = integrate.solve_ivp(rhs, (0.0, 3.0), [0.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-13, max_step=step)
    np.testing.assert_allclose(signal.lfilter(b_pos, a, u), ref.y[0], atol=1e-9 * np.abs(ref.y[0]).max())
    np.testing.assert_allclose(signal.lfilter(b_vel, a, u), ref.y[1], atol=1e-9 * np.abs(ref.y[1]).max())


def finite_difference_errors(sim, i: int, k: int) -> tuple[float, float, float]:
    """Max errors of gyro vs orientation, dgyr vs gyro and world acceleration vs position (step k samples)."""
    clean = sim.truth.clean
    h = k / sim.trial.sampling_rate_hz
    q = getattr(clean, f"R{i}") @ getattr(sim.truth, f"mount{i}").sensor_to_segment
    gyr, dgyr = getattr(clean, f"gyr{i}"), getattr(clean, f"dgyr{i}")
    x, a = getattr(clean, f"sensor_position{i}_m"), getattr(clean, f"sensor_acceleration{i}_m_s2")
    mid = slice(k, -k)
    rates = Rotation.from_matrix(np.einsum("nji,njk->nik", q[: -2 * k], q[2 * k :])).as_rotvec() / (2 * h)
    return (
        float(np.abs(rates - gyr[mid]).max()),
        float(np.abs((gyr[2 * k :] - gyr[: -2 * k]) / (2 * h) - dgyr[mid]).max()),
        float(np.abs((x[2 * k :] - 2 * x[mid] + x[: -2 * k]) / h**2 - a[mid]).max()),
    )


def check_specific_force(sim, i: int) -> None:
    clean = sim.truth.clean
    q = getattr(clean, f"R{i}") @ getattr(sim.truth, f"mount{i}").sensor_to_segment
    a = getattr(clean, f"sensor_acceleration{i}_m_s2")
    predicted = np.einsum("nji,nj->ni", q, a - GRAVITY_WORLD_M_S2)
    np.testing.assert_allclose(getattr(clean, f"acc{i}"), predicted, atol=1e-12 * GRAVITY_M_S2 * 10)


def test_smooth_mount_parts_are_exact_by_finite_differences():
    """Drift, joint coupling, pivot and translation (closed form): central differences to ~1e-6."""
    smooth = MountModel(
        wobble=WobbleModel(
            inertial_gain=0.0, drift_rms_deg=3.0, flexion_deg_per_rad=(3.0, 1.0, 2.0), pivot_height_m=0.03
        ),
        translation=TranslationModel(inertial_gain=0.0, drift_rms_mm=3.0, flexion_mm_per_rad=(4.0, 1.0, 2.0)),
    )
    motion = make_motion("random_3d", duration_s=4.0, rest_s=0.5, seed=4)
    sim = simulate(
        motion, sensor=SensorModel.noise_free(4000.0), seed=4, mount=smooth, joint=ApproximateHinge()
    )
    for i in (1, 2):
        fine = np.array(finite_difference_errors(sim, i, 1))
        coarse = np.array(finite_difference_errors(sim, i, 2))
        clean = sim.truth.clean
        scales = [
            np.abs(getattr(clean, f)).max() for f in (f"gyr{i}", f"dgyr{i}", f"sensor_acceleration{i}_m_s2")
        ]
        assert np.all(fine < 2e-6 * np.array(scales)), (fine, scales)
        np.testing.assert_allclose(coarse / fine, 4.0, rtol=0.1)  # O(h^2): the signals are the exact limit
        check_specific_force(sim, i)


@pytest.mark.parametrize("mount", ["foam", "skin"])
def test_oscillating_mounts_converge_by_finite_differences(mount):
    motion = make_motion("fast", duration_s=3.0, rest_s=0.5, seed=1)
    sim = simulate(
        motion, sensor=SensorModel.noise_free(4000.0), seed=1, mount=mount, joint=ApproximateHinge()
    )
    for i in (1, 2):
        fine, coarse = finite_difference_errors(sim, i, 1), finite_difference_errors(sim, i, 2)
        clean = sim.truth.clean
        scales = [
            np.abs(getattr(clean, f)).max() for f in (f"gyr{i}", f"dgyr{i}", f"sensor_acceleration{i}_m_s2")
        ]
        for e_fine, e_coarse, scale in zip(fine, coarse, scales, strict=True):
            assert e_fine < 3e-3 * scale and e_coarse > 2.0 * e_fine, (fine, coarse, scales)
        check_specific_force(sim, i)


def test_still_segment_gyro_shows_only_the_wobble():
    model = dataclasses.replace(MountModel.foam(), impact_rate_hz=1.0)
    flat = dataclasses.replace(model, wobble=dataclasses.replace(model.wobble, pivot_height_m=0.0))
    motion = still_segment1_motion()
    rate = 400.0
    for mount in (model, flat):
        sim = simulate(motion, sensor=SensorModel.noise_free(rate), seed=7, mount=mount)
        truth, clean = sim.truth, sim.truth.clean
        assert np.abs(np.diff(clean.R1, axis=0)).max() == 0.0  # the segment is still
        m1 = truth.mounting1.rotation
        np.testing.assert_allclose(clean.gyr1, truth.mount1.deflection_rate_rad_s @ m1, atol=1e-14)
        assert truth.mount1.impact_times_s.size >= 3
        assert np.abs(clean.gyr1).max() > 0.3  # rad/s: impacts of up to 8 deg at 10.5 Hz
        assert 9.5 <= peak_frequency_hz((clean.gyr1 @ m1.T)[:, 0], rate) <= 11.5
        assert np.all(clean.gyr1[clean.time_s < 2.0] == 0.0)  # nothing happens before the motion
    # no pivot: the sensor only turns, so the still sensor's specific force keeps the norm g
    np.testing.assert_allclose(np.linalg.norm(sim.trial.acc1, axis=1), GRAVITY_M_S2, rtol=1e-13)
    # and the gyroscope is the rate of the sensor's orientation R1 W1 M1 (differences converge to it)
    dense = simulate(motion, sensor=SensorModel.noise_free(4000.0), seed=7, mount=flat)
    fine, coarse = finite_difference_errors(dense, 1, 1)[0], finite_difference_errors(dense, 1, 2)[0]
    assert fine < 3e-3 * np.abs(dense.truth.clean.gyr1).max() and coarse > 3.0 * fine, (fine, coarse)


# ---------------------------------------------------------------------------------- magnitudes
def test_foam_wobble_frequency_and_amplitude():
    rate = 100.0
    sim = simulate_named("random_3d", seed=1, mount=FOAM_NO_IMPACTS, noise_free=True)
    moving = ~sim.truth.rest_mask
    wobble = FOAM_NO_IMPACTS.wobble
    state = sim.motion.evaluate(sim.truth.clean.time_s)
    for i, segment_rate in ((1, state.omega1_b), (2, state.segment2()[1])):
        angles = getattr(sim.truth, f"mount{i}").deflection_angles_rad[moving]
        level = np.sqrt(np.mean(np.sum(segment_rate[moving] ** 2, axis=1))) / wobble.motion_reference_rad_s
        expected = np.radians(wobble.motion_rms_deg) * level
        measured = band_rms(angles, rate, (5.0, 15.0))
        assert 0.75 * expected < measured[0] < 1.3 * expected, (measured, expected)
        np.testing.assert_allclose(measured[1:] / measured[0], [0.3, 0.2], rtol=0.35)
        assert 9.5 <= peak_frequency_hz(angles[:, 0], rate) <= 11.5
    preset = simulate_named("sequential_tilted", seed=0, mount="foam", noise_free=True)
    for mount in (preset.truth.mount1, preset.truth.mount2):
        stats = mount.summary()
        assert 1.0 <= stats["wobble_rms_deg"] <= 3.0 and 4.0 <= stats["wobble_max_deg"] <= 10.0, stats
        assert 8.0 <= peak_frequency_hz(mount.deflection_angles_rad[:, 0], rate) <= 12.0


def test_skin_magnitudes():
    sim = simulate_named("sequential_tilted", seed=0, mount="skin", noise_free=True)
    for mount in (sim.truth.mount1, sim.truth.mount2):
        stats = mount.summary()
        assert 0.5 <= stats["wobble_rms_deg"] <= 3.0 and stats["wobble_max_deg"] <= 8.0, stats
        assert 1.0 <= stats["translation_rms_mm"] <= 4.0 and stats["translation_max_mm"] <= 10.0, stats
        moving = mount.moving_mask
        assert 3.0 <= peak_frequency_hz(mount.deflection_angles_rad[moving, 0], 100.0) <= 8.0
        assert 3.0 <= peak_frequency_hz(mount.translation_m[moving, 0], 100.0) <= 8.0


def test_rest_before_the_motion_is_exact_and_ringing_after_it_is_small():
    sim = simulate_named("random_3d", seed=0, mount="foam", noise_free=True)
    t, rest = sim.truth.clean.time_s, sim.truth.rest_mask
    before, after = rest & (t < 10.0), rest & (t > 10.0)
    assert np.all(sim.trial.gyr1[before] == 0.0) and np.all(sim.trial.gyr2[before] == 0.0)
    assert np.abs(sim.trial.gyr1[after]).max() < 0.05  # rad/s, decays within ~0.5 s
    assert np.abs(sim.trial.gyr1[after & (t > t[after][0] + 1.0)]).max() < 1e-4


# ---------------------------------------------------------------------------------- joint
def test_approximate_hinge_truth_is_the_best_fit_hinge():
    joint = ApproximateHinge(axial_deg_per_rad=5.0, abduction_deg_per_rad=1.5)
    sim = simulate_named("sequential_tilted", seed=2, joint=joint, noise_free=True)
    truth, clean = sim.truth, sim.truth.clean
    moving = ~truth.rest_mask
    relative = np.einsum("nji,njk->nik", clean.R1, clean.R2)[moving]  # A = R1' R2
    j1 = truth.mounting1.rotation @ truth.j1  # back to segment coordinates
    j2 = truth.mounting2.rotation @ truth.j2

    def cost(x):
        a = np.array([np.cos(x[0]), np.sin(x[0]) * np.sin(x[1]), np.sin(x[0]) * np.cos(x[1])])
        b = np.array([np.cos(x[2]), np.sin(x[2]) * np.sin(x[3]), np.sin(x[2]) * np.cos(x[3])])
        return float(np.sum((relative @ b - a) ** 2))

    best = min(
        (
            optimize.minimize(
                cost, x0, method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 20000}
            )
            for x0 in ([1.4, 0.1, 1.4, 0.1], [0.2, 1.0, 0.3, 2.0], [2.5, 3.0, 2.0, 4.0])
        ),
        key=lambda r: r.fun,
    )
    x = best.x
    a = np.array([np.cos(x[0]), np.sin(x[0]) * np.sin(x[1]), np.sin(x[0]) * np.cos(x[1])])
    b = np.array([np.cos(x[2]), np.sin(x[2]) * np.sin(x[3]), np.sin(x[2]) * np.cos(x[3])])
    assert axis_angle_deg(a, j1) < 1e-3 and axis_angle_deg(b, j2) < 1e-3
    assert best.fun >= np.sum((relative @ j2 - j1) ** 2) - 1e-9
    # same physical direction, and the reported deviation is the per-sample misfit
    assert float(relative[0] @ j2 @ j1) > 0.99
    deviation = np.degrees(np.arccos(np.clip(relative @ j2 @ j1, -1, 1)))
    np.testing.assert_allclose(truth.joint.deviation_deg[moving], deviation, atol=1e-9)
    # the fit tilts away from the flexion axis by about the coupling: atan(sqrt(5^2 + 1.5^2) deg/rad)
    tilt = np.degrees(np.arctan(np.hypot(np.radians(5.0), np.radians(1.5))))
    offsets = truth.joint.offset_from_nominal_deg
    assert abs(offsets[0] - tilt) < 1.5 and abs(offsets[1] - tilt) < 3.0, (offsets, tilt)
    assert 0.1 < truth.joint.rms_deviation_deg < 2.0 and truth.joint.max_deviation_deg < 5.0
    json.dumps(truth.to_dict())
    assert sim.trial.metadata["joint"] == "approximate_hinge"


def test_zero_coupling_is_the_hinge_and_fit_handles_a_constant_orientation():
    motion = make_motion("random_3d", duration_s=6.0, rest_s=1.0, seed=3)
    hinge = simulate(motion, seed=3, noise_free=True)
    approx = simulate(motion, seed=3, noise_free=True, joint=ApproximateHinge(0.0, 0.0))
    np.testing.assert_allclose(approx.trial.gyr2, hinge.trial.gyr2, atol=1e-12)
    np.testing.assert_allclose(approx.trial.acc2, hinge.trial.acc2, atol=1e-11)
    np.testing.assert_allclose(approx.truth.j2, hinge.truth.j2, atol=1e-9)
    constant = np.broadcast_to(Rotation.from_rotvec([0.1, 0.2, 0.3]).as_matrix(), (5, 3, 3))
    j1, j2, deviation = fit_hinge_axis(constant, np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(j1, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(constant[0] @ j2, j1, atol=1e-12)
    assert np.all(deviation < 1e-6)


# ---------------------------------------------------------------------------------- truth records
def test_truth_records_and_metadata():
    sim = simulate_named("random_3d", seed=1, duration_s=12.0, rest_s=2.0, mount=("foam", "skin"))
    data = sim.truth.to_dict()
    assert data["mount1"]["model"]["name"] == "foam" and data["mount2"]["model"]["name"] == "skin"
    assert "joint" not in data
    json.dumps(data)
    assert sim.trial.metadata["mount1"] == "foam" and sim.trial.metadata["mount2"] == "skin"
    m = sim.truth.mount1
    n = sim.trial.n_samples
    assert m.sensor_to_segment.shape == (n, 3, 3) and m.axis_in_sensor.shape == (n, 3)
    np.testing.assert_allclose(np.linalg.norm(m.axis_in_sensor, axis=1), 1.0)
    rest = sim.truth.rest_mask & (sim.truth.clean.time_s < 2.0)
    np.testing.assert_allclose(
        m.axis_in_sensor[rest], np.broadcast_to(sim.truth.j1, (rest.sum(), 3)), atol=1e-15
    )


# ---------------------------------------------------------------------------------- estimator
#: Measured on 2026-12-13 with the estimator of that day (default settings, SensorModel()): largest
#: axis error over seeds 0-2 of sequential_tilted and random_3d: foam 4.2 deg, skin 2.7 deg (most
#: cases 1-3 deg; rigid 0.01-0.07 deg). The margin is the real foam recordings' reference tolerance.
ESTIMATOR_MARGIN_DEG = 6.0


@pytest.mark.parametrize("mount", ["foam", "skin"])
@pytest.mark.parametrize("name", ["sequential_tilted", "random_3d"])
def test_identify_is_within_margin_on_non_rigid_presets(name, mount):
    errors = []
    for seed in range(3):
        sim = simulate_named(name, seed=seed, mount=mount)
        estimate = identify(sim.trial)
        errors.append(
            max(axis_angle_deg(estimate.j1, sim.truth.j1), axis_angle_deg(estimate.j2, sim.truth.j2))
        )
    assert max(errors) < ESTIMATOR_MARGIN_DEG, errors
