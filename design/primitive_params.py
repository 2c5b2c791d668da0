"""What every motion primitive is set in: the limits, the pose between primitives and the joint's names.

:class:`Limits` bounds a protocol (rates in rad/s, accelerations in m/s^2 at a lever arm in m),
:class:`Pose` is the posture of the hinge set-up between primitives (degrees), :class:`JointNames`
gives the words of the instructions. The checks of user-facing numbers and strings here raise
:class:`~estimation.exceptions.OptionsError` naming the owner and the parameter; the primitives use
them too.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any

from estimation.exceptions import OptionsError

__all__ = ["JointNames", "Limits", "Pose"]


# ------------------------------------------------------------------------------------------------
# validation helpers


def _number(owner: str, name: str, value: Any, low: float | None = None, high: float | None = None) -> float:
    """``value`` as a finite float in ``[low, high]`` (numpy scalars accepted, bools rejected)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise OptionsError(f"{owner}.{name} must be a finite number; got {value!r}")
    if (low is not None and value < low) or (high is not None and value > high):
        raise OptionsError(f"{owner}.{name} must lie in [{low}, {high}]; got {value!r}")
    return float(value)


def _positive(owner: str, name: str, value: Any) -> float:
    value = _number(owner, name, value)
    if value <= 0.0:
        raise OptionsError(f"{owner}.{name} must be positive; got {value!r}")
    return value


def _integer(owner: str, name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not low <= value <= high:
        raise OptionsError(f"{owner}.{name} must be an integer from {low} to {high}; got {value!r}")
    return int(value)


def _text(owner: str, name: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise OptionsError(f"{owner}.{name} must be a non-empty string; got {value!r}")
    return value.strip()


# ------------------------------------------------------------------------------------------------
# limits, poses and names


@dataclasses.dataclass(frozen=True)
class Limits:
    """Bounds a protocol must respect (defaults: the paper's slow motions).

    Parameters
    ----------
    max_rate_rad_s : float, default 2.0
        Largest angular rate of either segment, rad/s.
    max_acc_m_s2 : float, default 2.0
        Largest linear acceleration (without gravity) of a sensor at ``lever_arm_m`` from the joint
        centre, in the worst direction, m/s^2.
    lever_arm_m : float, default 0.15
        Sensor distance from the joint centre used for the acceleration limit, m.
    """

    max_rate_rad_s: float = 2.0
    max_acc_m_s2: float = 2.0
    lever_arm_m: float = 0.15

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            object.__setattr__(self, field.name, _positive("Limits", field.name, getattr(self, field.name)))


@dataclasses.dataclass(frozen=True)
class Pose:
    """Posture of the hinge set-up between primitives.

    Parameters
    ----------
    inclination_deg : float, default 0
        Angle of the hinge axis above the horizontal plane, degrees, in [-90, 90] (0: horizontal,
        90: vertical; the sign tells which end of the axis, segment +z, points up).
    segment1_deg : float, default 0
        Rotation of segment 1 about the hinge axis from its reference direction, degrees.
    joint_deg : float, default 90
        Joint angle, degrees (0: straight).
    """

    inclination_deg: float = 0.0
    segment1_deg: float = 0.0
    joint_deg: float = 90.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "inclination_deg", _number("Pose", "inclination_deg", self.inclination_deg, -90.0, 90.0)
        )
        object.__setattr__(self, "segment1_deg", _number("Pose", "segment1_deg", self.segment1_deg))
        object.__setattr__(self, "joint_deg", _number("Pose", "joint_deg", self.joint_deg))

    def channels(self) -> tuple[float, float, float]:
        """The trajectory channels (tilt, theta1, theta2) in rad (see :data:`design.shaping.CHANNELS`)."""
        theta1 = math.radians(self.segment1_deg)
        return math.radians(90.0 - self.inclination_deg), theta1, theta1 + math.radians(self.joint_deg)

    @classmethod
    def from_channels(cls, channels: tuple[float, float, float]) -> Pose:
        """The pose of channel values (rad); the inclination is wrapped into [-90, 90] degrees.

        Parameters
        ----------
        channels : tuple of 3 float
            The channel values ``(tilt, theta1, theta2)``, rad (see :data:`design.shaping.CHANNELS`);
            the inverse of :meth:`channels`.

        Returns
        -------
        Pose
        """
        tilt, theta1, theta2 = (float(c) for c in channels)
        elevation = math.degrees(math.asin(max(-1.0, min(1.0, math.cos(tilt)))))
        return cls(
            round(elevation, 9), round(math.degrees(theta1), 9), round(math.degrees(theta2 - theta1), 9)
        )


@dataclasses.dataclass(frozen=True)
class JointNames:
    """Words for the instructions: the two segments and the joint ("upper arm", "forearm", "elbow").

    Parameters
    ----------
    segment1 : str, default "segment 1"
        Name of segment 1 (the segment IMU 1 is on), e.g. "upper arm".
    segment2 : str, default "segment 2"
        Name of segment 2 (the segment IMU 2 is on), e.g. "forearm".
    joint : str, default "joint"
        Name of the hinge joint, e.g. "elbow".

    Each must be a non-empty string (surrounding whitespace is stripped); otherwise ``OptionsError``.
    """

    segment1: str = "segment 1"
    segment2: str = "segment 2"
    joint: str = "joint"

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            object.__setattr__(self, field.name, _text("JointNames", field.name, getattr(self, field.name)))
