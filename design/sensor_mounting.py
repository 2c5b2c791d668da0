"""How a simulated IMU is attached to its segment (rotation and lever arm) and how one is drawn.

Non-rigid mounts are :mod:`design.mounting`. Split from :mod:`design.simulator`; import from there.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from design.seeding import check_generator
from design.sensor_model import _non_negative, _vector3
from estimation.exceptions import OptionsError
from estimation.geometry import random_rotation

#: Default distance of each sensor from the joint centre along its segment, m.
DEFAULT_LEVER_ARM_M = 0.15

#: Default standard deviation of the random lever-arm offset per axis, m.
DEFAULT_LEVER_OFFSET_STD_M = 0.02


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
        """Return ``M' v``: a vector given in segment coordinates, in the sensor frame.

        Parameters
        ----------
        axis_segment : array_like, shape (3,)
            The vector ``v`` in segment coordinates, e.g. the hinge axis ``JOINT_AXIS_SEGMENT`` (any
            unit; a unit vector stays a unit vector).

        Returns
        -------
        ndarray, shape (3,)
            The same vector in the sensor frame.
        """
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
    check_generator(rng, "random_mounting")
    if segment not in (1, 2):
        raise OptionsError(f"segment must be 1 or 2; got {segment!r}")
    length = _non_negative("random_mounting", "lever_arm_m", lever_arm_m)
    spread = _non_negative("random_mounting", "offset_std_m", offset_std_m)
    rotation = random_rotation(rng)
    direction = -1.0 if segment == 1 else 1.0
    lever = np.array([direction * length, 0.0, 0.0]) + spread * rng.standard_normal(3)
    return Mounting(rotation=rotation, lever_arm_m=lever)
