"""What a simulation returns: the trial with its :class:`Simulation` bundle and the :class:`GroundTruth`.

Split from :mod:`design.simulator`, which builds them; import them from there.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from design.clean_signals import CleanSignals
from design.joints import JointTruth
from design.motions import Motion
from design.realism import MountTruth
from design.sensor_model import SensorModel
from design.sensor_mounting import Mounting
from estimation.trial import Trial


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
        The biases that were added (sensor frames); for the gyroscopes their value at ``t = 0``.
    gyr1_bias_drift_rad_s2, gyr2_bias_drift_rad_s2 : ndarray, shape (3,)
        Linear drift of the gyroscope biases, rad/s per second (zeros without
        ``SensorModel.gyr_bias_drift_std_rad_s2``): the bias at time ``t`` is ``bias + drift * t``.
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
    gyr1_bias_drift_rad_s2: np.ndarray
    gyr2_bias_drift_rad_s2: np.ndarray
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
            "gyr1_bias_drift_rad_s2": self.gyr1_bias_drift_rad_s2.tolist(),
            "gyr2_bias_drift_rad_s2": self.gyr2_bias_drift_rad_s2.tolist(),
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
