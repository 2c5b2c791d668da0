"""Simulate two 6D IMUs on a hinge joint: mounting, sensor model, exact forward model, truth.

Non-rigid mounts (``mount="foam"``, ``"skin"``, :class:`~design.mounting.MountModel`) and
approximate hinges (:class:`~design.joints.ApproximateHinge`) go through
:func:`design.realism.realistic_forward_model`; the defaults keep the rigid model below.

Frames: world (z up, gravity ``g_w = [0, 0, -9.81]`` m/s^2), segment i (see
:mod:`design.trajectory`) and sensor i. ``Mounting.rotation = M_i`` maps sensor-i to segment-i
coordinates and ``Mounting.lever_arm_m = r_i`` is the sensor position relative to the joint centre
in segment-i coordinates (m). With the segment kinematics ``R_i, w_i, dw_i`` (body coordinates)
and the joint-centre acceleration ``p''``:

- gyroscope ``gyr_i = M_i' w_i``;
- accelerometer ``acc_i = (R_i M_i)' (p'' + R_i (dw_i x r_i + w_i x (w_i x r_i)) - g_w)``
  (specific force);
- truth: ``j_i = M_i' j`` (matched signs) and ``o_i = -M_i' r_i`` (the joint centre in
  sensor-i frame).

Then biases (constant, or with a linear gyroscope drift), white noise and optional saturation are
added (:class:`SensorModel`).
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from design.clean_signals import GRAVITY_WORLD_M_S2, CleanSignals, forward_model
from design.joints import ApproximateHinge, HingeJoint, check_joint
from design.motions import Motion, make_motion, motion_timing
from design.mount_dynamics import internal_factor
from design.mounting import MountModel, MountSpec, resolve_mounts
from design.realism import MountTruth, realistic_forward_model
from design.seeding import check_seed
from design.sensor_model import SensorModel
from design.sensor_mounting import (
    DEFAULT_LEVER_ARM_M,
    DEFAULT_LEVER_OFFSET_STD_M,
    Mounting,
    random_mounting,
)
from design.simulation_result import GroundTruth, Simulation
from estimation.exceptions import OptionsError, UnitError
from estimation.trial import Trial, check_signal_units

__all__ = [
    "DEFAULT_LEVER_ARM_M",
    "DEFAULT_LEVER_OFFSET_STD_M",
    "GRAVITY_WORLD_M_S2",
    "MAX_SIMULATION_SAMPLES",
    "SIMULATION_MEMORY_BUDGET_BYTES",
    "CleanSignals",
    "GroundTruth",
    "Mounting",
    "SensorModel",
    "Simulation",
    "SimulationSizeError",
    "forward_model",
    "random_mounting",
    "simulate",
    "simulate_named",
    "simulation_samples",
]

logger = logging.getLogger(__name__)

#: :func:`simulate` refuses motions longer than this many samples (13.9 h at 100 Hz), before it
#: allocates anything. With rigid mounts on an exact hinge a simulation needs at its peak about
#: 640 bytes per sample, 3.2 GB at the limit (:data:`SIMULATION_MEMORY_BUDGET_BYTES`): 531 bytes are
#: the arrays it returns (the trial's signals and times 104, the clean signals and kinematics 424,
#: the masks 3), the rest mostly the trial's copy of the measured signals while it is built.
#: Measured with ``tracemalloc`` at 1e5, 5e5, 2e6 and 5e6 samples at 100 Hz (``random_3d``, ``fast``;
#: ``vertical_plane``, ``static_poses`` at 1e5 and 5e5): 3.20 GB at the limit; protocols 0.65 kB per
#: sample (their motion holds its 1 ms nodes besides, about 0.5-1 kB per sample).
#: Building a named motion adds at most about 30 MB at any length (its 2 ms rate grid is evaluated in
#: chunks; unchunked it took 0.56-0.68 kB per sample, 3.1 kB for ``fast``: 2.8-15 GB at the limit,
#: 6.2 GB measured for ``fast`` at 2e6 samples). With a non-rigid mount or an approximate hinge the
#: limit is lower (:func:`simulation_samples`).
MAX_SIMULATION_SAMPLES = 5_000_000

#: The memory one simulation may take at its peak, bytes: what :data:`MAX_SIMULATION_SAMPLES` samples
#: with rigid mounts on an exact hinge need (640 bytes per sample). :func:`simulation_samples` scales
#: the limit down for the costlier forward model of non-rigid mounts and approximate hinges.
SIMULATION_MEMORY_BUDGET_BYTES = 3_200_000_000

# Peak bytes per sample with design.realism's forward model (a non-rigid mount or an approximate
# hinge; measured 1370 with rigid mounts on an approximate hinge, 1540 with a skin mount on an
# approximate hinge at 1 kHz), and per point of the mounts' internal grid (design.mount_dynamics, at
# least 1 kHz, held whole; measured 210-250: foam, skin, with either joint), both rounded up. The
# peaks at the limits they give: 3.10 GB measured (skin, approximate hinge, 1 kHz); 2.74 GB (rigid,
# approximate hinge) and 2.92 GB (skin, approximate hinge) at 100 Hz from the peaks per sample
# measured at 2.1e6 and 7.6e5 samples.
_REALISTIC_BYTES_PER_SAMPLE = 1_600
_MOUNT_BYTES_PER_GRID_POINT = 270


class SimulationSizeError(OptionsError):
    """A simulation would have more samples than :func:`simulation_samples` allows."""


def _realistic_limit(
    sampling_rate_hz: float, mounts: tuple[MountModel, MountModel], joint: HingeJoint | ApproximateHinge
) -> tuple[int, str, str]:
    """Most samples within the memory budget, what makes them costly, and what to change."""
    rigid = mounts[0].is_rigid and mounts[1].is_rigid
    if rigid and isinstance(joint, HingeJoint):
        return MAX_SIMULATION_SAMPLES, "", ""
    per_sample = _REALISTIC_BYTES_PER_SAMPLE
    if rigid:
        what, change = "an approximate hinge (the forward model of design.realism)", "use the exact hinge"
    else:
        m = internal_factor(sampling_rate_hz)
        per_sample += m * _MOUNT_BYTES_PER_GRID_POINT
        names = (
            f"mount {mounts[0].name!r}"
            if mounts[0].name == mounts[1].name
            else f"mounts {mounts[0].name!r} and {mounts[1].name!r}"
        )
        what = (
            f"{names} (integrated on an internal grid of {m * sampling_rate_hz:g} Hz, {m} points per sample)"
        )
        change = "use rigid mounts"
    limit = min(MAX_SIMULATION_SAMPLES, SIMULATION_MEMORY_BUDGET_BYTES // per_sample)
    return int(limit), what, change


def simulation_samples(
    total_duration_s: float,
    sampling_rate_hz: float,
    *,
    mount: MountSpec | tuple[MountSpec, MountSpec] = "rigid",
    joint: HingeJoint | ApproximateHinge | None = None,
) -> int:
    """Return the number of samples :func:`simulate` draws, refusing more than fit the memory budget.

    With rigid mounts on an exact hinge the limit is :data:`MAX_SIMULATION_SAMPLES`. A non-rigid mount
    or an approximate hinge runs the forward model of :mod:`design.realism`, about 1.6 kB per sample,
    and a non-rigid mount integrates its oscillators on an internal grid of at least 1 kHz
    (:func:`design.mount_dynamics.internal_factor` points per sample, about 0.27 kB each); the limit is
    then the number of samples that fit :data:`SIMULATION_MEMORY_BUDGET_BYTES`: 744,186 samples
    (2.1 h) at 100 Hz with a non-rigid mount, 2,000,000 (5.6 h) with rigid mounts on an approximate
    hinge.

    Parameters
    ----------
    total_duration_s : float
        The whole motion, rests included, s.
    sampling_rate_hz : float
        Sampling rate of the sensors, Hz.
    mount : str, MountModel or pair of them, default "rigid"
        The mounts, as for :func:`simulate`.
    joint : HingeJoint or ApproximateHinge, optional
        The joint model, as for :func:`simulate`; an exact hinge by default.

    Returns
    -------
    int
        ``round(total_duration_s * sampling_rate_hz) + 1`` (samples at ``k / sampling_rate_hz``).

    Raises
    ------
    SimulationSizeError
        If that is more than the limit; the message names the duration, the rate, the number of
        samples, the limit (in samples and in s) and what to change.
    OptionsError
        For an invalid ``mount`` or ``joint``.
    """
    product = float(total_duration_s) * float(sampling_rate_hz)
    n_samples: float = int(round(product)) + 1 if math.isfinite(product) else math.inf
    count = str(n_samples) if n_samples < 1e15 else f"{n_samples:.3g}"
    asked = (
        f"a motion of {total_duration_s:g} s (rests included) at {sampling_rate_hz:g} Hz would be "
        f"{count} samples"
    )
    if n_samples > MAX_SIMULATION_SAMPLES:
        longest_s = (MAX_SIMULATION_SAMPLES - 1) / sampling_rate_hz
        raise SimulationSizeError(
            f"{asked}; simulate makes at most MAX_SIMULATION_SAMPLES = {MAX_SIMULATION_SAMPLES} "
            f"samples ({longest_s:g} s at {sampling_rate_hz:g} Hz): shorten the motion or its rests"
        )
    limit, what, change = _realistic_limit(sampling_rate_hz, resolve_mounts(mount), check_joint(joint))
    if n_samples > limit:
        longest_s = (limit - 1) / sampling_rate_hz
        raise SimulationSizeError(
            f"{asked}; with {what} simulate makes at most {limit} samples ({longest_s:g} s at "
            f"{sampling_rate_hz:g} Hz), the memory of MAX_SIMULATION_SAMPLES = {MAX_SIMULATION_SAMPLES} "
            f"samples with rigid mounts on an exact hinge (SIMULATION_MEMORY_BUDGET_BYTES = "
            f"{SIMULATION_MEMORY_BUDGET_BYTES / 1e9:g} GB): shorten the motion or its rests, or {change}"
        )
    return int(n_samples)


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def _units_plausible(measured: dict[str, np.ndarray]) -> bool:
    """Whether the Trial's deg/s and g heuristics accept the data (SI by construction).

    A very fast motion (rates above ~35 rad/s) or a near free fall (|a| ~ 1-2 m/s^2) trips them;
    then the trial is built with ``check_units=False``, since the simulator's units are right by
    construction.
    """
    try:
        check_signal_units(measured["acc1"], measured["gyr1"], measured["acc2"], measured["gyr2"])
    except UnitError as exc:
        logger.info("simulated data trip the unit heuristics (%s); building the trial unchecked", exc)
        return False
    return True


def _saturate(signal: np.ndarray, limit: float | None) -> tuple[np.ndarray, np.ndarray]:
    if limit is None:
        return signal, np.zeros(signal.shape[0], dtype=bool)
    clipped = np.abs(signal) > limit
    return np.clip(signal, -limit, limit), clipped.any(axis=1)


def simulate(
    motion: Motion,
    *,
    mounting1: Mounting | None = None,
    mounting2: Mounting | None = None,
    sensor: SensorModel | None = None,
    seed: int = 0,
    noise_free: bool = False,
    mount: MountSpec | tuple[MountSpec, MountSpec] = "rigid",
    joint: HingeJoint | ApproximateHinge | None = None,
) -> Simulation:
    """Simulate both IMUs during a motion.

    Parameters
    ----------
    motion : Motion
        The motion; sampled at ``k / sampling_rate_hz`` for ``k = 0 .. round(total_duration_s *
        rate)``.
    mounting1, mounting2 : Mounting, optional
        Sensor mountings; drawn with :func:`random_mounting` (defaults) from the seed when omitted.
    sensor : SensorModel, optional
        Error model; ``SensorModel()`` by default.
    seed : int, default 0
        Seeds independent child generators (``np.random.SeedSequence(seed).spawn``) for mounting 1,
        mounting 2, the biases and the noise, so a noise-free and a noisy run with the same seed
        share mountings and motion. The same seed gives identical output.
    noise_free : bool, default False
        Apply ``sensor.without_errors()``: no noise and no bias (saturation still applies).
    mount : str, MountModel or pair of them, default "rigid"
        How the sensors are attached (:mod:`design.mounting`): ``"rigid"``, ``"foam"``, ``"skin"``
        or a :class:`~design.mounting.MountModel`, for both sensors, or a pair (IMU 1, IMU 2). Its
        randomness comes from two further children of the seed (spawned after the four above, so a
        rigid run and the rigid sensor of a mixed run keep their mountings, biases and noise).
    joint : HingeJoint or ApproximateHinge, optional
        The joint model (:mod:`design.joints`); an exact hinge by default. For an approximate hinge
        the truth axes are the best-fit hinge of the relative orientation over the moving part.

    Returns
    -------
    Simulation

    Raises
    ------
    SimulationSizeError
        If the motion would be more samples than :func:`simulation_samples` allows (at most
        :data:`MAX_SIMULATION_SAMPLES`, fewer with a non-rigid mount or an approximate hinge; checked
        before anything is allocated).

    Notes
    -----
    With a rigid mount on both sensors and an exact hinge (the defaults) the output is that of
    :func:`forward_model` plus the sensor errors, bit for bit as before mounts and joints existed.
    """
    if not isinstance(motion, Motion):
        raise OptionsError(
            f"motion must be a Motion (see design.motions.make_motion); got {type(motion).__name__}"
        )
    sensor = SensorModel() if sensor is None else sensor
    if not isinstance(sensor, SensorModel):
        raise OptionsError(f"sensor must be a SensorModel; got {type(sensor).__name__}")
    mounts = resolve_mounts(mount)
    joint = check_joint(joint)
    n = simulation_samples(motion.total_duration_s, sensor.sampling_rate_hz, mount=mounts, joint=joint)
    if noise_free:
        sensor = sensor.without_errors()
    # Children 0-3 are the original streams; 4 and 5 (mount 1, mount 2) and 6 (bias drift) were added
    # after them, which leaves 0-3 unchanged (SeedSequence children depend only on the seed and their
    # index).
    seed = check_seed(seed, "simulate")
    children = np.random.SeedSequence(seed).spawn(7)
    rng_m1, rng_m2, rng_bias, rng_noise = (np.random.default_rng(child) for child in children[:4])
    if mounting1 is None:
        mounting1 = random_mounting(rng_m1, segment=1)
    if mounting2 is None:
        mounting2 = random_mounting(rng_m2, segment=2)

    rate = sensor.sampling_rate_hz
    time_s = np.arange(n, dtype=np.float64) / rate
    mount_truths: tuple[MountTruth | None, MountTruth | None] = (None, None)
    joint_truth = None
    if mounts[0].is_rigid and mounts[1].is_rigid and isinstance(joint, HingeJoint):
        clean = forward_model(motion, time_s, mounting1, mounting2)
        axis1 = axis2 = motion.joint_axis
    else:
        signals, mount_truths, joint_truth = realistic_forward_model(
            motion, time_s, (mounting1, mounting2), mounts, joint, (children[4], children[5]), rate
        )
        clean = CleanSignals(**signals)
        axis1 = axis2 = motion.joint_axis
        if joint_truth is not None:
            axis1, axis2 = joint_truth.axis_segment1, joint_truth.axis_segment2

    bias_draw = rng_bias.standard_normal((4, 3))
    biases = {
        "gyr1": np.array(sensor.gyr1_bias_rad_s) + sensor.gyr_bias_std_rad_s * bias_draw[0],
        "gyr2": np.array(sensor.gyr2_bias_rad_s) + sensor.gyr_bias_std_rad_s * bias_draw[1],
        "acc1": np.array(sensor.acc1_bias_m_s2) + sensor.acc_bias_std_m_s2 * bias_draw[2],
        "acc2": np.array(sensor.acc2_bias_m_s2) + sensor.acc_bias_std_m_s2 * bias_draw[3],
    }
    drift_draw = np.random.default_rng(children[6]).standard_normal((2, 3))
    drifts = {
        "gyr1": sensor.gyr_bias_drift_std_rad_s2 * drift_draw[0],
        "gyr2": sensor.gyr_bias_drift_std_rad_s2 * drift_draw[1],
    }
    noise_std = {"gyr": sensor.gyr_noise_rad_s, "acc": sensor.acc_noise_m_s2}
    limits = {"gyr": sensor.gyr_range_rad_s, "acc": sensor.acc_range_m_s2}
    measured: dict[str, np.ndarray] = {}
    saturated = {1: np.zeros(n, dtype=bool), 2: np.zeros(n, dtype=bool)}
    for name in ("gyr1", "acc1", "gyr2", "acc2"):
        kind, i = name[:3], int(name[3])
        signal = getattr(clean, name) + biases[name]
        if name in drifts and sensor.gyr_bias_drift_std_rad_s2 > 0.0:
            signal = signal + time_s[:, None] * drifts[name]
        if noise_std[kind] > 0.0:
            signal = signal + noise_std[kind] * rng_noise.standard_normal((n, 3))
        measured[name], clipped = _saturate(signal, limits[kind])
        saturated[i] |= clipped

    truth = GroundTruth(
        j1=_readonly(mounting1.axis_in_sensor(axis1)),
        j2=_readonly(mounting2.axis_in_sensor(axis2)),
        joint_axis_segment=motion.joint_axis,
        mounting1=mounting1,
        mounting2=mounting2,
        o1=_readonly(mounting1.joint_centre_in_sensor_m),
        o2=_readonly(mounting2.joint_centre_in_sensor_m),
        gyr1_bias_rad_s=_readonly(biases["gyr1"]),
        gyr2_bias_rad_s=_readonly(biases["gyr2"]),
        acc1_bias_m_s2=_readonly(biases["acc1"]),
        acc2_bias_m_s2=_readonly(biases["acc2"]),
        gyr1_bias_drift_rad_s2=_readonly(drifts["gyr1"]),
        gyr2_bias_drift_rad_s2=_readonly(drifts["gyr2"]),
        clean=clean,
        rest_mask=_readonly(motion.rest_mask(time_s)),
        saturated1=_readonly(saturated[1]),
        saturated2=_readonly(saturated[2]),
        motion_name=motion.name,
        motion_parameters=dict(motion.parameters),
        seed=int(seed),
        duration_s=float(motion.duration_s),
        rest_s=float(motion.rest_s),
        sensor=sensor,
        noise_free=bool(noise_free),
        mount1=mount_truths[0],
        mount2=mount_truths[1],
        joint=joint_truth,
    )
    if truth.saturated_rows.size:
        logger.info("%s: %d of %d rows saturated", motion.name, truth.saturated_rows.size, n)
    metadata: dict[str, Any] = {
        "source": "hingeaxis simulator",
        "motion": motion.name,
        "seed": int(seed),
        "noise_free": bool(noise_free),
    }
    if not (mounts[0].is_rigid and mounts[1].is_rigid):
        metadata["mount1"], metadata["mount2"] = mounts[0].name, mounts[1].name
    if not isinstance(joint, HingeJoint):
        metadata["joint"] = joint.name
    trial = Trial(
        acc1=measured["acc1"],
        gyr1=measured["gyr1"],
        acc2=measured["acc2"],
        gyr2=measured["gyr2"],
        sampling_rate_hz=rate,
        metadata=metadata,
        check_units=_units_plausible(measured),
    )
    logger.debug("simulated %r: %d samples at %g Hz, seed %d", motion, n, rate, seed)
    return Simulation(trial=trial, truth=truth, motion=motion)


def simulate_named(
    name: str,
    *,
    seed: int = 0,
    duration_s: float | None = None,
    rest_s: float | None = None,
    noise_free: bool = False,
    sensor: SensorModel | None = None,
    mount: MountSpec | tuple[MountSpec, MountSpec] = "rigid",
    joint: HingeJoint | ApproximateHinge | None = None,
) -> Simulation:
    """Simulate a named motion (see :func:`design.motions.list_motions`).

    The seed drives both the motion and the simulation (mountings, biases, noise).

    Parameters
    ----------
    name : str
        A key of ``design.motions.MOTIONS``.
    seed : int, default 0
    duration_s, rest_s : float, optional
        Moving part and rest in s; the motion's defaults when omitted.
    noise_free : bool, default False
    sensor : SensorModel, optional
    mount : str, MountModel or pair of them, default "rigid"
        ``"rigid"``, ``"foam"``, ``"skin"`` or a :class:`~design.mounting.MountModel` (see
        :func:`simulate`).
    joint : HingeJoint or ApproximateHinge, optional
        The joint model; an exact hinge by default.

    Raises
    ------
    SimulationSizeError
        If the motion would be more samples than :func:`simulation_samples` allows for these mounts
        and this joint (checked before the motion is built).
    """
    duration, rest = motion_timing(name, duration_s=duration_s, rest_s=rest_s)
    sensor = SensorModel() if sensor is None else sensor
    if isinstance(sensor, SensorModel):  # otherwise simulate() says what is wrong
        simulation_samples(duration + 2.0 * rest, sensor.sampling_rate_hz, mount=mount, joint=joint)
    motion = make_motion(name, duration_s=duration_s, rest_s=rest_s, seed=seed)
    return simulate(motion, sensor=sensor, seed=seed, noise_free=noise_free, mount=mount, joint=joint)
