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

Then constant biases, white noise and optional saturation are added (:class:`SensorModel`).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Any

import numpy as np

from design.joints import ApproximateHinge, HingeJoint, JointTruth, check_joint
from design.motions import Motion, make_motion
from design.mounting import MountSpec, resolve_mounts
from design.realism import MountTruth, realistic_forward_model
from estimation.exceptions import OptionsError, UnitError
from estimation.geometry import random_rotation
from estimation.trial import (
    GRAVITY_M_S2,
    MAX_SAMPLING_RATE_HZ,
    MIN_SAMPLING_RATE_HZ,
    Trial,
    check_signal_units,
)

__all__ = [
    "DEFAULT_LEVER_ARM_M",
    "DEFAULT_LEVER_OFFSET_STD_M",
    "GRAVITY_WORLD_M_S2",
    "CleanSignals",
    "GroundTruth",
    "Mounting",
    "SensorModel",
    "Simulation",
    "forward_model",
    "random_mounting",
    "simulate",
    "simulate_named",
]

logger = logging.getLogger(__name__)

#: Gravity vector in the world frame (z up), m/s^2.
GRAVITY_WORLD_M_S2 = np.array([0.0, 0.0, -GRAVITY_M_S2])
GRAVITY_WORLD_M_S2.flags.writeable = False

#: Default distance of each sensor from the joint centre along its segment, m.
DEFAULT_LEVER_ARM_M = 0.15

#: Default standard deviation of the random lever-arm offset per axis, m.
DEFAULT_LEVER_OFFSET_STD_M = 0.02


def _non_negative(owner: str, name: str, value: Any) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value < 0
    ):
        raise OptionsError(f"{owner}.{name} must be a finite number >= 0; got {value!r}")
    return float(value)


def _vector3(owner: str, name: str, value: Any) -> tuple[float, float, float]:
    try:
        arr = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise OptionsError(f"{owner}.{name} must be 3 finite numbers; got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise OptionsError(f"{owner}.{name} must be 3 finite numbers; got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclasses.dataclass(frozen=True)
class SensorModel:
    """Error model of the two IMUs (both sensors share it).

    Each signal is ``clean + bias + noise``, then clipped to the range. The bias of each sensor axis
    is constant during a trial: ``fixed + N(0, std^2)``, the random part drawn from the simulation
    seed.

    Parameters
    ----------
    sampling_rate_hz : float, default 100
        Sampling rate in Hz, in [1, 100000].
    gyr_noise_rad_s : float, default 0.005
        Standard deviation of the white gyroscope noise per sample and axis, rad/s.
    acc_noise_m_s2 : float, default 0.03
        Standard deviation of the white accelerometer noise per sample and axis, m/s^2.
    gyr_bias_std_rad_s : float, default 0
        Standard deviation of the random constant gyroscope bias per axis, rad/s.
    acc_bias_std_m_s2 : float, default 0
        Standard deviation of the random constant accelerometer bias per axis, m/s^2.
    gyr1_bias_rad_s, gyr2_bias_rad_s : (float, float, float), default (0, 0, 0)
        Fixed gyroscope bias of IMU 1 and IMU 2 in their own frames, rad/s.
    acc1_bias_m_s2, acc2_bias_m_s2 : (float, float, float), default (0, 0, 0)
        Fixed accelerometer bias of IMU 1 and IMU 2, m/s^2.
    gyr_range_rad_s : float or None, default None
        Gyroscope saturation: each axis is clipped to +-range (rad/s); None means no saturation.
    acc_range_m_s2 : float or None, default None
        Accelerometer saturation, m/s^2; None means no saturation.

    Raises
    ------
    OptionsError
        A value out of range (the message names the field and the value). An unknown field raises
        ``TypeError``.
    """

    sampling_rate_hz: float = 100.0
    gyr_noise_rad_s: float = 0.005
    acc_noise_m_s2: float = 0.03
    gyr_bias_std_rad_s: float = 0.0
    acc_bias_std_m_s2: float = 0.0
    gyr1_bias_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gyr2_bias_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    acc1_bias_m_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    acc2_bias_m_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gyr_range_rad_s: float | None = None
    acc_range_m_s2: float | None = None

    def __post_init__(self) -> None:
        owner = "SensorModel"
        rate = self.sampling_rate_hz
        if (
            isinstance(rate, bool)
            or not isinstance(rate, (int, float))
            or not math.isfinite(rate)
            or not MIN_SAMPLING_RATE_HZ <= rate <= MAX_SAMPLING_RATE_HZ
        ):
            raise OptionsError(
                f"{owner}.sampling_rate_hz must lie in "
                f"[{MIN_SAMPLING_RATE_HZ:g}, {MAX_SAMPLING_RATE_HZ:g}] Hz; got {rate!r}"
            )
        object.__setattr__(self, "sampling_rate_hz", float(rate))
        for name in (
            "gyr_noise_rad_s",
            "acc_noise_m_s2",
            "gyr_bias_std_rad_s",
            "acc_bias_std_m_s2",
        ):
            object.__setattr__(self, name, _non_negative(owner, name, getattr(self, name)))
        for name in ("gyr1_bias_rad_s", "gyr2_bias_rad_s", "acc1_bias_m_s2", "acc2_bias_m_s2"):
            object.__setattr__(self, name, _vector3(owner, name, getattr(self, name)))
        for name in ("gyr_range_rad_s", "acc_range_m_s2"):
            value = getattr(self, name)
            if value is not None:
                value = _non_negative(owner, name, value)
                if value == 0.0:
                    raise OptionsError(f"{owner}.{name} must be positive or None; got {value!r}")
                object.__setattr__(self, name, value)

    @classmethod
    def noise_free(cls, sampling_rate_hz: float = 100.0) -> SensorModel:
        """Ideal sensors: no noise, no bias, no saturation."""
        return cls(sampling_rate_hz=sampling_rate_hz, gyr_noise_rad_s=0.0, acc_noise_m_s2=0.0)

    @classmethod
    def typical_mems(cls, sampling_rate_hz: float = 100.0) -> SensorModel:
        """Return a typical consumer MEMS IMU.

        Noise 0.005 rad/s and 0.03 m/s^2 per sample, random constant biases of std 0.02 rad/s and
        0.05 m/s^2 per axis, ranges of 2000 deg/s (34.9 rad/s) and 16 g (156.96 m/s^2).
        """
        return cls(
            sampling_rate_hz=sampling_rate_hz,
            gyr_bias_std_rad_s=0.02,
            acc_bias_std_m_s2=0.05,
            gyr_range_rad_s=float(np.deg2rad(2000.0)),
            acc_range_m_s2=16.0 * GRAVITY_M_S2,
        )

    def without_errors(self) -> SensorModel:
        """Return the same sampling rate and ranges with zero noise and zero biases."""
        zero = (0.0, 0.0, 0.0)
        return dataclasses.replace(
            self,
            gyr_noise_rad_s=0.0,
            acc_noise_m_s2=0.0,
            gyr_bias_std_rad_s=0.0,
            acc_bias_std_m_s2=0.0,
            gyr1_bias_rad_s=zero,
            gyr2_bias_rad_s=zero,
            acc1_bias_m_s2=zero,
            acc2_bias_m_s2=zero,
        )


@dataclasses.dataclass(frozen=True, eq=False)
class Mounting:
    """How an IMU is attached to its segment.

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        ``M``: sensor-frame to segment-frame coordinates; orthonormal with determinant +1.
    lever_arm_m : array_like, shape (3,), default zeros
        Sensor position relative to the joint centre in segment coordinates, m.
    """

    rotation: np.ndarray
    lever_arm_m: np.ndarray = (0.0, 0.0, 0.0)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        m = np.array(self.rotation, dtype=np.float64)
        if m.shape != (3, 3) or not np.all(np.isfinite(m)):
            raise OptionsError(f"Mounting.rotation must be a finite (3, 3) matrix; got shape {m.shape}")
        err = float(np.max(np.abs(m.T @ m - np.eye(3))))
        if err > 1e-9:
            raise OptionsError(
                f"Mounting.rotation must be orthonormal (max |M'M - I| = {err:.3g}); got {m.tolist()}"
            )
        if np.linalg.det(m) < 0.0:
            raise OptionsError(
                f"Mounting.rotation must have determinant +1 (a rotation); got {np.linalg.det(m):.3g}"
            )
        r = np.array(_vector3("Mounting", "lever_arm_m", self.lever_arm_m))
        m.flags.writeable = False
        r.flags.writeable = False
        object.__setattr__(self, "rotation", m)
        object.__setattr__(self, "lever_arm_m", r)

    def axis_in_sensor(self, axis_segment: np.ndarray) -> np.ndarray:
        """Return ``M' v``: a vector given in segment coordinates, in the sensor frame."""
        return self.rotation.T @ np.asarray(axis_segment, dtype=np.float64)

    @property
    def joint_centre_in_sensor_m(self) -> np.ndarray:
        """Position of the joint centre in the sensor frame, ``o = -M' r`` (m)."""
        return -(self.rotation.T @ self.lever_arm_m)

    def to_dict(self) -> dict[str, Any]:
        """Plain lists for JSON: rotation (row-major 3x3) and lever arm (m)."""
        return {"rotation": self.rotation.tolist(), "lever_arm_m": self.lever_arm_m.tolist()}


def random_mounting(
    rng: np.random.Generator,
    *,
    segment: int = 1,
    lever_arm_m: float = DEFAULT_LEVER_ARM_M,
    offset_std_m: float = DEFAULT_LEVER_OFFSET_STD_M,
) -> Mounting:
    """Draw a mounting: a uniform random rotation and a lever arm along the segment.

    Segment 1 points from the joint along its -x axis and segment 2 along +x, so the lever arm is
    ``-lever_arm_m e_x`` (segment 1) or ``+lever_arm_m e_x`` (segment 2) plus a random offset of std
    ``offset_std_m`` per axis.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness.
    segment : {1, 2}, default 1
        Which segment the sensor sits on.
    lever_arm_m : float, default 0.15
        Distance along the segment from the joint centre, m (>= 0).
    offset_std_m : float, default 0.02
        Standard deviation of the random offset per axis, m (>= 0; 0 puts the sensor on the segment
        line).
    """
    if segment not in (1, 2):
        raise OptionsError(f"segment must be 1 or 2; got {segment!r}")
    length = _non_negative("random_mounting", "lever_arm_m", lever_arm_m)
    spread = _non_negative("random_mounting", "offset_std_m", offset_std_m)
    rotation = random_rotation(rng)
    direction = -1.0 if segment == 1 else 1.0
    lever = np.array([direction * length, 0.0, 0.0]) + spread * rng.standard_normal(3)
    return Mounting(rotation=rotation, lever_arm_m=lever)


@dataclasses.dataclass(frozen=True, eq=False)
class CleanSignals:
    """Exact noise-free sensor signals and the kinematics behind them (all (N, ...) float64, SI).

    Attributes
    ----------
    time_s : ndarray, shape (N,)
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rate of each sensor in its own frame, rad/s.
    acc1, acc2 : ndarray, shape (N, 3)
        Specific force of each sensor in its own frame, m/s^2.
    dgyr1, dgyr2 : ndarray, shape (N, 3)
        Angular acceleration of each sensor in its own frame, rad/s^2.
    R1, R2 : ndarray, shape (N, 3, 3)
        Segment orientations (segment to world).
    sensor_position1_m, sensor_position2_m : ndarray, shape (N, 3)
        Sensor positions in the world frame, m.
    sensor_acceleration1_m_s2, sensor_acceleration2_m_s2 : ndarray, shape (N, 3)
        Sensor accelerations in the world frame (without gravity), m/s^2.
    joint_angle_rad : ndarray, shape (N,)
    joint_position_m : ndarray, shape (N, 3)
        Joint centre in the world frame, m.
    """

    time_s: np.ndarray
    gyr1: np.ndarray
    gyr2: np.ndarray
    acc1: np.ndarray
    acc2: np.ndarray
    dgyr1: np.ndarray
    dgyr2: np.ndarray
    R1: np.ndarray
    R2: np.ndarray
    sensor_position1_m: np.ndarray
    sensor_position2_m: np.ndarray
    sensor_acceleration1_m_s2: np.ndarray
    sensor_acceleration2_m_s2: np.ndarray
    joint_angle_rad: np.ndarray
    joint_position_m: np.ndarray

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            getattr(self, field.name).flags.writeable = False


def forward_model(
    motion: Motion, time_s: np.ndarray, mounting1: Mounting, mounting2: Mounting
) -> CleanSignals:
    """Exact noise-free IMU signals of a motion at the times ``time_s`` (s).

    Parameters
    ----------
    motion : Motion
        Segment and joint kinematics.
    time_s : ndarray, shape (N,)
        Sample times in s.
    mounting1, mounting2 : Mounting
        Sensor mountings on segment 1 and segment 2.

    Returns
    -------
    CleanSignals
    """
    state = motion.evaluate(time_s)
    rot2, omega2, domega2 = state.segment2()
    out: dict[str, np.ndarray] = {}
    for i, rot, omega, domega, mount in (
        (1, state.R1, state.omega1_b, state.domega1_b, mounting1),
        (2, rot2, omega2, domega2, mounting2),
    ):
        m, r = mount.rotation, mount.lever_arm_m
        lever_b = np.cross(domega, r) + np.cross(omega, np.cross(omega, r))  # segment coordinates
        acc_world = state.p_ddot + np.einsum("nij,nj->ni", rot, lever_b)
        specific_b = np.einsum("nji,nj->ni", rot, state.p_ddot - GRAVITY_WORLD_M_S2) + lever_b
        out[f"gyr{i}"] = omega @ m
        out[f"dgyr{i}"] = domega @ m
        out[f"acc{i}"] = specific_b @ m
        out[f"sensor_position{i}_m"] = state.p + rot @ r
        out[f"sensor_acceleration{i}_m_s2"] = acc_world
    return CleanSignals(
        time_s=state.time_s,
        R1=state.R1,
        R2=rot2,
        joint_angle_rad=state.alpha,
        joint_position_m=state.p,
        **out,
    )


@dataclasses.dataclass(frozen=True, eq=False)
class GroundTruth:
    """What the simulator knows and an estimator should recover.

    Attributes
    ----------
    j1, j2 : ndarray, shape (3,)
        Unit hinge axis in the frames of IMU 1 and IMU 2, same physical direction (matched signs).
    joint_axis_segment : ndarray, shape (3,)
        The hinge axis in segment coordinates.
    mounting1, mounting2 : Mounting
        Sensor mountings (rotation sensor to segment, lever arm in m).
    o1, o2 : ndarray, shape (3,)
        Joint centre in the frames of IMU 1 and IMU 2, m (``-M_i' r_i``).
    gyr1_bias_rad_s, gyr2_bias_rad_s, acc1_bias_m_s2, acc2_bias_m_s2 : ndarray, shape (3,)
        The constant biases that were added (sensor frames).
    clean : CleanSignals
        Noise-free signals and kinematics (``clean.R1``, ``clean.joint_angle_rad``, ``clean.dgyr1``,
        ...).
    rest_mask : ndarray of bool, shape (N,)
        Samples in the rest phases before and after the motion.
    saturated1, saturated2 : ndarray of bool, shape (N,)
        Rows where any axis of IMU 1 (IMU 2) was clipped by the sensor range.
    motion_name : str
    motion_parameters : dict
    seed : int
    duration_s, rest_s : float
        The motion's moving part and rest, s.
    sensor : SensorModel
        The sensor model actually applied (error-free if ``noise_free``).
    noise_free : bool
    mount1, mount2 : MountTruth or None
        How each sensor moved relative to its segment (:mod:`design.realism`); None for a rigid
        mount. ``j1``, ``j2``, ``o1``, ``o2`` refer to the nominal mounting (the mount at rest).
    joint : JointTruth or None
        The best-fit hinge of a non-hinge joint (:class:`design.joints.ApproximateHinge`) and the
        deviation from it; None for an exact hinge. ``j1``, ``j2`` are then the best-fit axes.
    """

    j1: np.ndarray
    j2: np.ndarray
    joint_axis_segment: np.ndarray
    mounting1: Mounting
    mounting2: Mounting
    o1: np.ndarray
    o2: np.ndarray
    gyr1_bias_rad_s: np.ndarray
    gyr2_bias_rad_s: np.ndarray
    acc1_bias_m_s2: np.ndarray
    acc2_bias_m_s2: np.ndarray
    clean: CleanSignals
    rest_mask: np.ndarray
    saturated1: np.ndarray
    saturated2: np.ndarray
    motion_name: str
    motion_parameters: dict[str, Any]
    seed: int
    duration_s: float
    rest_s: float
    sensor: SensorModel
    noise_free: bool
    mount1: MountTruth | None = None
    mount2: MountTruth | None = None
    joint: JointTruth | None = None

    @property
    def joint_angle_rad(self) -> np.ndarray:
        """Joint angle at each sample, rad (shape (N,))."""
        return self.clean.joint_angle_rad

    @property
    def R1(self) -> np.ndarray:  # noqa: N802
        """Orientation of segment 1 at each sample (segment 1 to world), shape (N, 3, 3)."""
        return self.clean.R1

    @property
    def lever_arm1_m(self) -> np.ndarray:
        """Lever arm of IMU 1 in segment-1 coordinates, m."""
        return self.mounting1.lever_arm_m

    @property
    def lever_arm2_m(self) -> np.ndarray:
        """Lever arm of IMU 2 in segment-2 coordinates, m."""
        return self.mounting2.lever_arm_m

    @property
    def lever_arm1_sensor_m(self) -> np.ndarray:
        """Position of IMU 1 relative to the joint centre in the IMU-1 frame, ``M1' r1 = -o1`` (m)."""
        return self.mounting1.rotation.T @ self.mounting1.lever_arm_m

    @property
    def lever_arm2_sensor_m(self) -> np.ndarray:
        """Position of IMU 2 relative to the joint centre in the IMU-2 frame, ``M2' r2 = -o2`` (m)."""
        return self.mounting2.rotation.T @ self.mounting2.lever_arm_m

    @property
    def saturated_rows(self) -> np.ndarray:
        """Indices (0-based) of the rows where either IMU saturated."""
        return np.flatnonzero(self.saturated1 | self.saturated2)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the sidecar of a simulated trial file).

        The keys ``mount1``, ``mount2`` and ``joint`` appear only for a non-rigid mount or a
        non-hinge joint, so a rigid hinge gives the same sidecar as before they existed.
        """
        out = {
            "j1": self.j1.tolist(),
            "j2": self.j2.tolist(),
            "joint_axis_segment": self.joint_axis_segment.tolist(),
            "o1_m": self.o1.tolist(),
            "o2_m": self.o2.tolist(),
            "motion": self.motion_name,
            "motion_parameters": dict(self.motion_parameters),
            "seed": int(self.seed),
            "duration_s": float(self.duration_s),
            "rest_s": float(self.rest_s),
            "n_samples": int(self.rest_mask.size),
            "noise_free": bool(self.noise_free),
            "sensor": dataclasses.asdict(self.sensor),
            "mounting1": self.mounting1.to_dict(),
            "mounting2": self.mounting2.to_dict(),
            "gyr1_bias_rad_s": self.gyr1_bias_rad_s.tolist(),
            "gyr2_bias_rad_s": self.gyr2_bias_rad_s.tolist(),
            "acc1_bias_m_s2": self.acc1_bias_m_s2.tolist(),
            "acc2_bias_m_s2": self.acc2_bias_m_s2.tolist(),
            "n_saturated_rows": int(self.saturated_rows.size),
        }
        for key in ("mount1", "mount2", "joint"):
            value = getattr(self, key)
            if value is not None:
                out[key] = value.to_dict()
        return out


@dataclasses.dataclass(frozen=True, eq=False)
class Simulation:
    """A simulated trial with its ground truth.

    Attributes
    ----------
    trial : estimation.Trial
        The measured (noisy) data; ``trial.metadata`` names the motion and the seed.
    truth : GroundTruth
    motion : Motion
    """

    trial: Trial
    truth: GroundTruth
    motion: Motion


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
    if noise_free:
        sensor = sensor.without_errors()
    mounts = resolve_mounts(mount)
    joint = check_joint(joint)
    # Children 0-3 are the original streams; 4 and 5 (mount 1, mount 2) were added after them,
    # which leaves 0-3 unchanged (SeedSequence children depend only on the seed and their index).
    children = np.random.SeedSequence(seed).spawn(6)
    rng_m1, rng_m2, rng_bias, rng_noise = (np.random.default_rng(child) for child in children[:4])
    if mounting1 is None:
        mounting1 = random_mounting(rng_m1, segment=1)
    if mounting2 is None:
        mounting2 = random_mounting(rng_m2, segment=2)

    rate = sensor.sampling_rate_hz
    n = int(round(motion.total_duration_s * rate)) + 1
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
    noise_std = {"gyr": sensor.gyr_noise_rad_s, "acc": sensor.acc_noise_m_s2}
    limits = {"gyr": sensor.gyr_range_rad_s, "acc": sensor.acc_range_m_s2}
    measured: dict[str, np.ndarray] = {}
    saturated = {1: np.zeros(n, dtype=bool), 2: np.zeros(n, dtype=bool)}
    for name in ("gyr1", "acc1", "gyr2", "acc2"):
        kind, i = name[:3], int(name[3])
        signal = getattr(clean, name) + biases[name]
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
    """
    motion = make_motion(name, duration_s=duration_s, rest_s=rest_s, seed=seed)
    return simulate(motion, sensor=sensor, seed=seed, noise_free=noise_free, mount=mount, joint=joint)
