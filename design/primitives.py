"""Motion primitives of calibration protocols, with physical parameters, limits and instructions.

Each primitive is a frozen dataclass that moves the hinge set-up from a :class:`Pose` through a few
shaped steps (:mod:`design.shaping`) and ends exactly at rest. Which identifiability result of
THEORY section 4 it provides:

========================  ============================================================  ========
primitive                 what moves                                                    result
========================  ============================================================  ========
:class:`Rest`             nothing (gyroscope bias, gravity rows)                        R1 alone
:class:`SequentialRotation`  one segment about the hinge, the other held still          R3
:class:`SimultaneousPlanar`  both segments about the hinge, rate ratio varying          R4
:class:`AxisTilt`         both segments together: the hinge's inclination changes       sign (R3/R4)
:class:`StaticPoses`      slow moves between held poses                                 R2
========================  ============================================================  ========

Every primitive knows its duration (s), peak angular rate (rad/s, the faster segment) and peak
linear acceleration of a sensor at a lever arm (m/s^2): the largest ``|dw x r + w x (w x r)|`` over
all sensor positions ``r`` at that distance from the joint centre, i.e. ``L`` times the spectral norm
of ``[dw]x + [w]x^2``, so it bounds every mounting. :meth:`Primitive.check` raises
:class:`~estimation.exceptions.OptionsError` naming the parameter and the limit when a primitive
exceeds :class:`Limits`; :meth:`Primitive.fit_to` stretches (or, with ``allow_shrink``, shortens)
its time parameter so its peaks sit at ``FIT_MARGIN`` of the binding limit. Because a primitive's
trajectory is a function of ``t / T`` for its time parameter ``T``, its peak rate scales exactly with
``1 / T`` and its peak acceleration with ``1 / T^2``: one measurement fixes the duration.

Angles are in degrees in the user-facing parameters (rad inside), times in s.
"""

from __future__ import annotations

import abc
import dataclasses
import functools
import logging
import math
import numbers
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from design.shaping import GRID_STEP_S, Move, ShapedSignal, hinge_motion, shape_moves
from design.trajectory import Motion
from estimation.exceptions import OptionsError
from estimation.geometry import skew

__all__ = [
    "FIT_MARGIN",
    "PRIMITIVE_TYPES",
    "REFERENCE_TIME_S",
    "AxisTilt",
    "JointNames",
    "Limits",
    "Pose",
    "Primitive",
    "PrimitiveProfile",
    "Rest",
    "SequentialRotation",
    "SimultaneousPlanar",
    "StaticPoses",
    "acceleration_per_lever_arm",
    "measure_profile",
    "primitive_from_dict",
]

logger = logging.getLogger(__name__)

#: ``fit_to`` puts the binding peak at this fraction of its limit.
FIT_MARGIN = 0.95

#: ``fit_to`` rounds stretched times up to a multiple of this, s.
TIME_QUANTUM_S = 0.01

#: Shortest time parameter ``fit_to`` proposes, s.
MIN_TIME_S = 0.2

#: Time parameter at which :meth:`Primitive.profile` measures (and caches) the peaks, s.
REFERENCE_TIME_S = 1.0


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
        """The pose of channel values (rad); the inclination is wrapped into [-90, 90] degrees."""
        tilt, theta1, theta2 = (float(c) for c in channels)
        elevation = math.degrees(math.asin(max(-1.0, min(1.0, math.cos(tilt)))))
        return cls(
            round(elevation, 9), round(math.degrees(theta1), 9), round(math.degrees(theta2 - theta1), 9)
        )


@dataclasses.dataclass(frozen=True)
class JointNames:
    """Words for the instructions: the two segments and the joint ("upper arm", "forearm", "elbow")."""

    segment1: str = "segment 1"
    segment2: str = "segment 2"
    joint: str = "joint"

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            object.__setattr__(self, field.name, _text("JointNames", field.name, getattr(self, field.name)))


@dataclasses.dataclass(frozen=True)
class PrimitiveProfile:
    """Measured peaks of a primitive (on the 1 kHz grid of its shaped trajectories).

    Attributes
    ----------
    duration_s : float
    peak_rate_rad_s : float
        Largest ``|w1|`` or ``|w2|``, rad/s.
    peak_rate1_rad_s, peak_rate2_rad_s : float
        Largest ``|w1|`` and ``|w2|``, rad/s.
    peak_angular_acc_rad_s2 : float
        Largest ``|dw1/dt|`` or ``|dw2/dt|``, rad/s^2.
    peak_acc_per_m_s2 : float
        Largest spectral norm of ``[dw]x + [w]x^2`` over both segments, 1/s^2: times a lever arm (m)
        it is the worst-case sensor acceleration (m/s^2).
    """

    duration_s: float
    peak_rate_rad_s: float
    peak_rate1_rad_s: float
    peak_rate2_rad_s: float
    peak_angular_acc_rad_s2: float
    peak_acc_per_m_s2: float

    def peak_acc_m_s2(self, lever_arm_m: float = 0.15) -> float:
        """Worst-case linear acceleration of a sensor ``lever_arm_m`` (m) from the joint centre, m/s^2."""
        return self.peak_acc_per_m_s2 * _positive("PrimitiveProfile", "lever_arm_m", lever_arm_m)


def acceleration_per_lever_arm(omega: np.ndarray, domega: np.ndarray) -> np.ndarray:
    """Worst-case sensor acceleration per metre of lever arm, 1/s^2.

    The acceleration of a point at ``r`` from a fixed joint centre is ``(dw x r) + w x (w x r) =
    ([dw]x + [w]x^2) r``; its largest norm over ``|r| = 1`` is the spectral norm of that matrix.

    Parameters
    ----------
    omega : ndarray, shape (N, 3)
        Angular rate, rad/s (any frame, the same as ``domega``).
    domega : ndarray, shape (N, 3)
        Angular acceleration, rad/s^2.

    Returns
    -------
    ndarray, shape (N,)
    """
    w = skew(omega)
    dw = skew(domega)
    return np.linalg.norm(dw + w @ w, ord=2, axis=(-2, -1))


@functools.lru_cache(maxsize=64)  # about 1 MB per primitive of 10 s
def _channels(primitive: Primitive, start: Pose) -> tuple[ShapedSignal, ShapedSignal, ShapedSignal]:
    return shape_moves(primitive.moves(start), start.channels())


def measure_profile(primitive: Primitive, start: Pose | None = None) -> PrimitiveProfile:
    """Measure a primitive's peaks on its shaped trajectories (1 kHz grid), without any scaling.

    :meth:`Primitive.profile` gives the same numbers (to the grid's resolution) from one cached
    measurement at ``REFERENCE_TIME_S`` and the exact time-scaling law.

    Parameters
    ----------
    primitive : Primitive
    start : Pose, optional
        Pose at the start; ``Pose()`` by default.
    """
    start = Pose() if start is None else start
    if not any(np.any(np.asarray(move.increments) != 0.0) for move in primitive.moves(start)):
        return PrimitiveProfile(primitive.duration_s, 0.0, 0.0, 0.0, 0.0, 0.0)
    motion = primitive.to_motion(start)
    grid = np.arange(0.0, motion.total_duration_s + 0.5 * GRID_STEP_S, GRID_STEP_S)
    state = motion.evaluate(grid)
    _, omega2, domega2 = state.segment2()
    rate1 = np.linalg.norm(state.omega1_b, axis=1)
    rate2 = np.linalg.norm(omega2, axis=1)
    angular = max(np.max(np.linalg.norm(state.domega1_b, axis=1)), np.max(np.linalg.norm(domega2, axis=1)))
    moving1 = rate1 > 0.0
    moving2 = rate2 > 0.0
    lever = max(
        np.max(acceleration_per_lever_arm(state.omega1_b[moving1], state.domega1_b[moving1]), initial=0.0),
        np.max(acceleration_per_lever_arm(omega2[moving2], domega2[moving2]), initial=0.0),
    )
    return PrimitiveProfile(
        duration_s=primitive.duration_s,
        peak_rate_rad_s=float(max(rate1.max(), rate2.max())),
        peak_rate1_rad_s=float(rate1.max()),
        peak_rate2_rad_s=float(rate2.max()),
        peak_angular_acc_rad_s2=float(angular),
        peak_acc_per_m_s2=float(lever),
    )


@functools.lru_cache(maxsize=4096)
def _reference_profile(canonical: Primitive, start: Pose) -> PrimitiveProfile:
    return measure_profile(canonical, start)


# ------------------------------------------------------------------------------------------------
# wording helpers


def _seconds(value: float) -> str:
    """Duration rounded for a person: to 0.5 s below 3 s, to 1 s below 60 s, else to 5 s."""
    step = 0.5 if value < 3.0 else 1.0 if value < 60.0 else 5.0
    rounded = max(step, round(value / step) * step)
    return f"{rounded:g} s"


def _degrees(value: float) -> str:
    """An angle rounded to 5 degrees (at least 5 when non-zero)."""
    rounded = round(abs(value) / 5.0) * 5.0
    if abs(value) > 0.0:
        rounded = max(rounded, 5.0)
    return f"{rounded:g}°"


def _times(count: int) -> str:
    return "once" if count == 1 else "twice" if count == 2 else f"{count} times"


def _axis_words(inclination_deg: float) -> str:
    if abs(inclination_deg) >= 87.5:
        return "points straight up (vertical)"
    if abs(inclination_deg) <= 2.5:
        return "is horizontal"
    side = "" if inclination_deg > 0 else " the other way"
    return f"is tilted about {_degrees(inclination_deg)} from horizontal{side}"


def _axis_short(inclination_deg: float) -> str:
    if abs(inclination_deg) >= 87.5:
        return "vertical"
    if abs(inclination_deg) <= 2.5:
        return "horizontal"
    return f"about {_degrees(inclination_deg)} from horizontal"


def _axis_name(names: JointNames) -> str:
    return f"the {names.joint}'s turning axis (the line the {names.joint} bends about)"


# ------------------------------------------------------------------------------------------------
# the primitives


class Primitive(abc.ABC):
    """Base class of the motion primitives (subclasses are frozen dataclasses).

    Subclasses implement :meth:`moves`, :attr:`duration_s`, :meth:`instruction` and :meth:`label`, and
    name their time parameter in ``time_field`` (``None``: nothing to stretch).
    """

    #: The parameter :meth:`fit_to` stretches (s), or None.
    time_field: ClassVar[str | None] = None

    # -- what the primitive does ------------------------------------------------------------------
    @abc.abstractmethod
    def moves(self, start: Pose) -> tuple[Move, ...]:
        """The shaped steps of the channels from ``start`` (see :class:`design.shaping.Move`)."""

    @property
    def duration_s(self) -> float:
        """Length of the primitive, s."""
        return float(sum(move.duration_s for move in self.moves(Pose())))

    def end_pose(self, start: Pose | None = None) -> Pose:
        """The pose after the primitive, from ``start`` (default ``Pose()``)."""
        start = Pose() if start is None else start
        net = sum((move.net for move in self.moves(start)), np.zeros(3))
        return Pose.from_channels(tuple(np.asarray(start.channels()) + net))

    @abc.abstractmethod
    def label(self, names: JointNames | None = None) -> str:
        """A few words naming the primitive (for tables and plots)."""

    @abc.abstractmethod
    def instruction(self, names: JointNames | None = None, start: Pose | None = None) -> str:
        """One step of plain-language instructions (no numbering)."""

    def to_motion(self, start: Pose | None = None, *, seed: int = 0) -> Motion:
        """The primitive alone as a :class:`~design.trajectory.Motion` starting from ``start``.

        Parameters
        ----------
        start : Pose, optional
            Pose at ``t = 0``; ``Pose()`` by default.
        seed : int, default 0
            Draws the heading of the set-up about the vertical (it changes no IMU signal).
        """
        start = Pose() if start is None else start
        channels = self.channels(start)
        heading = np.random.default_rng(seed).uniform(-np.pi, np.pi)
        return hinge_motion(
            channels,
            duration_s=self.duration_s,
            heading_rad=heading,
            name=type(self).__name__,
            description=self.label(),
            parameters={"primitive": self.to_dict(), "start": dataclasses.asdict(start), "seed": seed},
        )

    def channels(self, start: Pose | None = None) -> tuple[ShapedSignal, ShapedSignal, ShapedSignal]:
        """Shaped (tilt, theta1, theta2) trajectories in rad from ``t = 0`` (cached per start pose)."""
        return _channels(self, Pose() if start is None else start)

    # -- limits -----------------------------------------------------------------------------------
    def profile(self, start: Pose | None = None) -> PrimitiveProfile:
        """Peaks of rate and acceleration of the shaped trajectories, from ``start``.

        Measured once (cached) at the time parameter ``REFERENCE_TIME_S`` and scaled exactly: a
        primitive is a function of ``t / T``, so its rates scale with ``1 / T`` and its
        accelerations with ``1 / T^2``.
        """
        start = Pose() if start is None else start
        if self.time_field is None:
            return measure_profile(self, start)
        ref = _reference_profile(self._canonical(), start)
        k = REFERENCE_TIME_S / float(getattr(self, self.time_field))
        return PrimitiveProfile(
            duration_s=self.duration_s,
            peak_rate_rad_s=ref.peak_rate_rad_s * k,
            peak_rate1_rad_s=ref.peak_rate1_rad_s * k,
            peak_rate2_rad_s=ref.peak_rate2_rad_s * k,
            peak_angular_acc_rad_s2=ref.peak_angular_acc_rad_s2 * k * k,
            peak_acc_per_m_s2=ref.peak_acc_per_m_s2 * k * k,
        )

    def _canonical(self) -> Primitive:
        """The primitive with its time parameter at ``REFERENCE_TIME_S`` (the profile's cache key)."""
        return self._with_time(REFERENCE_TIME_S)

    def peak_rate_rad_s(self, start: Pose | None = None) -> float:
        """Largest angular rate of either segment, rad/s."""
        return self.profile(start).peak_rate_rad_s

    def peak_acceleration_m_s2(self, lever_arm_m: float = 0.15, start: Pose | None = None) -> float:
        """Largest linear acceleration of a sensor ``lever_arm_m`` (m) from the joint centre, m/s^2."""
        return self.profile(start).peak_acc_m_s2(lever_arm_m)

    def _required_scale(self, limits: Limits, start: Pose | None) -> float:
        """Factor on the time parameter that brings the binding peak to ``FIT_MARGIN`` of its limit."""
        prof = self.profile(start)
        rate = prof.peak_rate_rad_s / (FIT_MARGIN * limits.max_rate_rad_s)
        acc = math.sqrt(prof.peak_acc_m_s2(limits.lever_arm_m) / (FIT_MARGIN * limits.max_acc_m_s2))
        return max(rate, acc)

    def check(self, limits: Limits, start: Pose | None = None) -> None:
        """Raise :class:`OptionsError` if the primitive exceeds ``limits``.

        The message names the parameter to change, the peak and the limit, and the value that fits.
        """
        if not isinstance(limits, Limits):
            raise OptionsError(f"limits must be a Limits; got {type(limits).__name__}")
        prof = self.profile(start)
        acc = prof.peak_acc_m_s2(limits.lever_arm_m)
        problems = []
        if prof.peak_rate_rad_s > limits.max_rate_rad_s:
            problems.append(
                f"peak angular rate {prof.peak_rate_rad_s:.3g} rad/s exceeds "
                f"Limits.max_rate_rad_s={limits.max_rate_rad_s:g}"
            )
        if acc > limits.max_acc_m_s2:
            problems.append(
                f"peak acceleration {acc:.3g} m/s^2 at lever_arm_m={limits.lever_arm_m:g} exceeds "
                f"Limits.max_acc_m_s2={limits.max_acc_m_s2:g}"
            )
        if not problems:
            return
        name = type(self).__name__
        field = self.time_field
        value = getattr(self, field) if field else None
        need = self.fit_to(limits, start)
        raise OptionsError(
            f"{name}.{field}={value:g} s is too fast: {'; '.join(problems)}; use {field} >= "
            f"{getattr(need, field):g} s (fit_to(limits) does this)"
        )

    def fit_to(self, limits: Limits, start: Pose | None = None, *, allow_shrink: bool = False) -> Primitive:
        """A copy that respects ``limits``, its time parameter putting the binding peak at ``FIT_MARGIN``.

        Parameters
        ----------
        limits : Limits
        start : Pose, optional
            Pose the primitive starts from (matters for :class:`AxisTilt`).
        allow_shrink : bool, default False
            Also shorten a primitive that is slower than needed (the fastest admissible version);
            by default only a too fast primitive is changed.

        Returns
        -------
        Primitive
            ``self`` when nothing changes.
        """
        field = self.time_field
        if field is None:
            return self
        scale = self._required_scale(limits, start)
        if scale == 0.0 or (scale * FIT_MARGIN <= 1.0 and not allow_shrink):
            return self
        value = float(getattr(self, field))
        target = max(MIN_TIME_S, math.ceil(value * scale / TIME_QUANTUM_S - 1e-9) * TIME_QUANTUM_S)
        candidate = self._with_time(round(target, 6))
        for _ in range(8):  # time scaling is exact, so this loop normally runs once
            if candidate._required_scale(limits, start) <= 1.0 / FIT_MARGIN:
                break
            target = round(target * 1.01 + TIME_QUANTUM_S, 6)
            candidate = self._with_time(target)
        logger.debug("%s: %s %.3g s -> %.3g s for %s", type(self).__name__, field, value, target, limits)
        return candidate

    def _with_time(self, value: float) -> Primitive:
        return dataclasses.replace(self, **{self.time_field: value})  # type: ignore[arg-type, type-var]

    # -- serialisation ----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready ``{"type": class name, field: value, ...}`` (tuples become lists)."""
        data: dict[str, Any] = {"type": type(self).__name__}
        for field in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, field.name)
            data[field.name] = list(value) if isinstance(value, tuple) else value
        return data


@dataclasses.dataclass(frozen=True)
class Rest(Primitive):
    """Both segments completely still (gyroscope bias, gravity; THEORY R1: no information alone).

    Parameters
    ----------
    duration_s : float, default 10
        Length of the rest, s.
    """

    duration_s: float = 10.0  # type: ignore[assignment]

    def __post_init__(self) -> None:
        object.__setattr__(self, "duration_s", _positive("Rest", "duration_s", self.duration_s))

    def moves(self, start: Pose) -> tuple[Move, ...]:
        """One move without steps."""
        return (Move((), self.duration_s, self.duration_s),)

    def label(self, names: JointNames | None = None) -> str:
        """Short name."""
        return "rest"

    def instruction(self, names: JointNames | None = None, start: Pose | None = None) -> str:
        """Plain-language step."""
        n = names or JointNames()
        return (
            f"Rest: keep both the {n.segment1} and the {n.segment2} completely still for "
            f"{_seconds(self.duration_s)}. Do not touch the sensors."
        )


@dataclasses.dataclass(frozen=True)
class SequentialRotation(Primitive):
    """One segment rotates about the hinge while the other is held still (THEORY R3).

    The joint bends by ``amplitude_deg`` and stretches back ``repetitions`` times, ``seconds_per_way``
    each way, then the moving segment rests for one more ``seconds_per_way``. The still segment's
    gyroscope reads exactly zero and the moving one's rate is parallel to the axis, which pins its
    axis coordinates up to sign.

    Parameters
    ----------
    moving_segment : {1, 2}, default 2
        The segment that moves.
    amplitude_deg : float, default 60
        Bend of the joint per way, degrees, in (0, 180].
    repetitions : int, default 3
        Bend-and-stretch cycles, 1 to 50.
    seconds_per_way : float, default 1.5
        Time for each bend and each stretch, s.
    """

    moving_segment: int = 2
    amplitude_deg: float = 60.0
    repetitions: int = 3
    seconds_per_way: float = 1.5

    time_field: ClassVar[str | None] = "seconds_per_way"

    def __post_init__(self) -> None:
        owner = "SequentialRotation"
        if isinstance(self.moving_segment, bool) or self.moving_segment not in (1, 2):
            raise OptionsError(f"{owner}.moving_segment must be 1 or 2; got {self.moving_segment!r}")
        object.__setattr__(self, "moving_segment", int(self.moving_segment))
        amplitude = _number(owner, "amplitude_deg", self.amplitude_deg, 0.0, 180.0)
        if amplitude == 0.0:
            raise OptionsError(f"{owner}.amplitude_deg must be positive; got {self.amplitude_deg!r}")
        object.__setattr__(self, "amplitude_deg", amplitude)
        object.__setattr__(self, "repetitions", _integer(owner, "repetitions", self.repetitions, 1, 50))
        object.__setattr__(self, "seconds_per_way", _positive(owner, "seconds_per_way", self.seconds_per_way))

    def moves(self, start: Pose) -> tuple[Move, ...]:
        """``2 repetitions`` steps of the moving segment's channel (segment 1 turns the other way)."""
        amp = math.radians(self.amplitude_deg)
        step = (0.0, -amp, 0.0) if self.moving_segment == 1 else (0.0, 0.0, amp)
        back = tuple(-v for v in step)
        increments = (step, back) * self.repetitions
        return (Move(increments, self.seconds_per_way, self.seconds_per_way),)

    def label(self, names: JointNames | None = None) -> str:
        """Short name."""
        n = names or JointNames()
        return f"move {n.segment1 if self.moving_segment == 1 else n.segment2} only"

    def instruction(self, names: JointNames | None = None, start: Pose | None = None) -> str:
        """Plain-language step."""
        n = names or JointNames()
        moving, still = (n.segment1, n.segment2) if self.moving_segment == 1 else (n.segment2, n.segment1)
        way = _seconds(self.seconds_per_way)
        if self.moving_segment == 2:
            action = f"bend the {n.joint} by about {_degrees(self.amplitude_deg)} and stretch it back"
        else:
            action = (
                f"move the {moving} so that the {n.joint} bends by about {_degrees(self.amplitude_deg)} "
                "and stretches back"
            )
        return (
            f"Move only the {moving}: hold the {still} still and {action}, {_times(self.repetitions)}, "
            f"taking about {way} each way; then keep still for {way}. Avoid moving the {still}."
        )


@dataclasses.dataclass(frozen=True)
class SimultaneousPlanar(Primitive):
    """Both segments rotate about the hinge at once, with a rate ratio that varies (THEORY R4).

    Swing ``k`` moves segment 1 and segment 2 out and back; the ratio of their swings (and of their
    rates, ``|w1| / |w2|``) is ``rate_ratios[k % len(rate_ratios)]``, the larger of the two swinging
    ``amplitude_deg``. Both rates stay parallel to the axis. A constant ratio would leave infinitely
    many solutions, so at least two different ratios are required.

    Parameters
    ----------
    amplitude_deg : float, default 60
        Swing of the faster segment, degrees, in (0, 180].
    repetitions : int, default 4
        Out-and-back swings, 2 to 50.
    seconds_per_way : float, default 1.5
        Time for each way, s.
    rate_ratios : tuple of float, default (0.4, 2.5)
        Segment-1 swing over segment-2 swing for the successive swings (non-zero; positive: both
        turn the same way).
    """

    amplitude_deg: float = 60.0
    repetitions: int = 4
    seconds_per_way: float = 1.5
    rate_ratios: tuple[float, ...] = (0.4, 2.5)

    time_field: ClassVar[str | None] = "seconds_per_way"

    def __post_init__(self) -> None:
        owner = "SimultaneousPlanar"
        amplitude = _number(owner, "amplitude_deg", self.amplitude_deg, 0.0, 180.0)
        if amplitude == 0.0:
            raise OptionsError(f"{owner}.amplitude_deg must be positive; got {self.amplitude_deg!r}")
        object.__setattr__(self, "amplitude_deg", amplitude)
        object.__setattr__(self, "repetitions", _integer(owner, "repetitions", self.repetitions, 2, 50))
        object.__setattr__(self, "seconds_per_way", _positive(owner, "seconds_per_way", self.seconds_per_way))
        raw = self.rate_ratios
        if isinstance(raw, (str, bytes)) or not hasattr(raw, "__iter__"):
            raise OptionsError(f"{owner}.rate_ratios must be a sequence of numbers; got {raw!r}")
        ratios = tuple(_number(owner, "rate_ratios", r) for r in raw)
        if not ratios or any(r == 0.0 for r in ratios):
            raise OptionsError(f"{owner}.rate_ratios must be non-zero numbers; got {raw!r}")
        used = {ratios[k % len(ratios)] for k in range(self.repetitions)}
        if len(used) < 2:
            raise OptionsError(
                f"{owner}.rate_ratios must give at least two different ratios over the repetitions "
                f"(a constant ratio leaves the axis unidentifiable, THEORY R4); got {raw!r}"
            )
        object.__setattr__(self, "rate_ratios", ratios)

    def swings_deg(self) -> tuple[tuple[float, float], ...]:
        """(segment-1, segment-2) swing of each repetition, degrees."""
        out = []
        for k in range(self.repetitions):
            r = self.rate_ratios[k % len(self.rate_ratios)]
            scale = self.amplitude_deg / max(1.0, abs(r))
            out.append((r * scale, scale))
        return tuple(out)

    def moves(self, start: Pose) -> tuple[Move, ...]:
        """Out and back per swing on both hinge channels."""
        increments: list[tuple[float, float, float]] = []
        for a1, a2 in self.swings_deg():
            step = (0.0, math.radians(a1), math.radians(a2))
            increments += [step, (0.0, -step[1], -step[2])]
        return (Move(tuple(increments), self.seconds_per_way, self.seconds_per_way),)

    def label(self, names: JointNames | None = None) -> str:
        """Short name."""
        return "move both at once"

    def instruction(self, names: JointNames | None = None, start: Pose | None = None) -> str:
        """Plain-language step."""
        n = names or JointNames()
        way = _seconds(self.seconds_per_way)
        cycle = min(len(self.rate_ratios), self.repetitions)
        parts = []
        for k, (a1, a2) in enumerate(self.swings_deg()[:cycle], start=1):
            same = "the same way" if a1 * a2 > 0 else "the opposite way"
            parts.append(
                f"swing {k}: the {n.segment1} about {_degrees(a1)}, "
                f"the {n.segment2} about {_degrees(a2)} {same}"
            )
        pattern = "; ".join(parts)
        if self.repetitions > cycle:
            pattern += " (then repeat in this order)"
        return (
            f"Move both at once: swing the {n.segment1} and the {n.segment2} at the same time, both turning "
            f"about the {n.joint} in one plane, out and back {_times(self.repetitions)}, taking about {way} "
            f"each way. {pattern[0].upper()}{pattern[1:]}. Then keep still for {way}. Keep the movement in "
            "one plane (do not twist), and make the swings differ as described."
        )


@dataclasses.dataclass(frozen=True)
class AxisTilt(Primitive):
    """Both segments turn together so the hinge axis reaches ``inclination_deg`` above horizontal.

    The joint angle stays fixed (the segments move as one rigid body); the move takes ``seconds`` and
    is followed by ``seconds`` of rest. A hinge that is not horizontal makes the accelerometer see the
    axis (``j'a != 0``), which resolves the sign pairing left by horizontal-axis motions (THEORY R3,
    R4).

    Parameters
    ----------
    inclination_deg : float, default 45
        Target angle of the hinge axis above the horizontal plane, degrees, in [-90, 90].
    seconds : float, default 3
        Time of the tilt, s.
    """

    inclination_deg: float = 45.0
    seconds: float = 3.0

    time_field: ClassVar[str | None] = "seconds"

    def __post_init__(self) -> None:
        owner = "AxisTilt"
        object.__setattr__(
            self, "inclination_deg", _number(owner, "inclination_deg", self.inclination_deg, -90.0, 90.0)
        )
        object.__setattr__(self, "seconds", _positive(owner, "seconds", self.seconds))

    def moves(self, start: Pose) -> tuple[Move, ...]:
        """One step of the tilt channel (tilt = 90 deg - inclination)."""
        change = math.radians(self.inclination_deg - start.inclination_deg)
        return (Move(((-change, 0.0, 0.0),), self.seconds, self.seconds),)

    def label(self, names: JointNames | None = None) -> str:
        """Short name."""
        return f"tilt axis to {self.inclination_deg:g}°"

    def instruction(self, names: JointNames | None = None, start: Pose | None = None) -> str:
        """Plain-language step."""
        n = names or JointNames()
        start = Pose() if start is None else start
        time = _seconds(self.seconds)
        return (
            f"Tilt the {n.joint}: keeping the {n.joint} angle unchanged, slowly tilt the {n.segment1} and "
            f"the {n.segment2} together until {_axis_name(n)} {_axis_words(self.inclination_deg)} (now it "
            f"{_axis_words(start.inclination_deg)}), taking about {time}; then keep still for {time}. "
            f"Avoid bending the {n.joint}."
        )


#: Pose offsets of :class:`StaticPoses` in units of its ranges: (tilt, turn about the hinge, joint).
#: Chosen by a search over {-1, -0.5, 0, 0.5, 1}: the first five tilts differ, and the smallest ratio
#: of the fifth to the first singular value of the hold rows [g1', -g2'] over start inclinations
#: -90..90 deg and 5..8 poses is about 0.01 (median 0.07) for ranges (30, 45, 30) and (45, 60, 45).
_POSE_TABLE = (
    (1.0, -1.0, -1.0),
    (0.0, -1.0, 1.0),
    (0.5, -0.5, -1.0),
    (-0.5, 0.0, 1.0),
    (-1.0, 1.0, 0.5),
    (1.0, 1.0, -1.0),
    (-1.0, 0.0, -0.5),
    (-1.0, -1.0, 0.5),
)


@dataclasses.dataclass(frozen=True)
class StaticPoses(Primitive):
    """Slow moves through ``n_poses`` held poses, then back to the start (THEORY R2).

    The poses differ in the tilt of both segments together (about a horizontal line perpendicular to
    the hinge), the rotation of both segments about the hinge and the joint angle: a fixed table
    scaled by the three ranges, relative to the start pose (:meth:`offsets_deg`). Each move takes
    ``seconds_per_move`` and each hold ``hold_s`` (exactly still after settling, one
    ``seconds_per_move`` into it); the accelerometer rows ``[a1', -a2']`` of the holds have rank 5.

    Parameters
    ----------
    n_poses : int, default 6
        Number of held poses, 5 to 8.
    seconds_per_move : float, default 2.5
        Time of each move, s.
    hold_s : float, default 3
        Time each pose is held, s (at least ``seconds_per_move``).
    tilt_range_deg : float, default 30
        Largest change of the hinge inclination, degrees, in [0, 90].
    segment_range_deg : float, default 45
        Largest rotation of both segments about the hinge, degrees, in [0, 180].
    joint_range_deg : float, default 30
        Largest change of the joint angle, degrees, in [0, 90].
    """

    n_poses: int = 6
    seconds_per_move: float = 2.5
    hold_s: float = 3.0
    tilt_range_deg: float = 30.0
    segment_range_deg: float = 45.0
    joint_range_deg: float = 30.0

    time_field: ClassVar[str | None] = "seconds_per_move"

    def __post_init__(self) -> None:
        owner = "StaticPoses"
        object.__setattr__(self, "n_poses", _integer(owner, "n_poses", self.n_poses, 5, len(_POSE_TABLE)))
        object.__setattr__(
            self, "seconds_per_move", _positive(owner, "seconds_per_move", self.seconds_per_move)
        )
        object.__setattr__(self, "hold_s", _positive(owner, "hold_s", self.hold_s))
        if self.hold_s < self.seconds_per_move:
            raise OptionsError(
                f"{owner}.hold_s={self.hold_s:g} must be at least seconds_per_move={self.seconds_per_move:g} "
                "(the first part of each hold lets the move settle)"
            )
        for name, high in (("tilt_range_deg", 90.0), ("segment_range_deg", 180.0), ("joint_range_deg", 90.0)):
            object.__setattr__(self, name, _number(owner, name, getattr(self, name), 0.0, high))
        if self.tilt_range_deg == 0.0 and self.segment_range_deg == 0.0:
            raise OptionsError(
                f"{owner}: tilt_range_deg and segment_range_deg cannot both be 0 (no distinct poses)"
            )

    def _with_time(self, value: float) -> Primitive:
        return dataclasses.replace(self, seconds_per_move=value, hold_s=max(self.hold_s, value))

    def _canonical(self) -> Primitive:
        return dataclasses.replace(self, seconds_per_move=REFERENCE_TIME_S, hold_s=REFERENCE_TIME_S)

    def offsets_deg(self) -> tuple[tuple[float, float, float], ...]:
        """Each held pose relative to the start: (tilt, turn about the hinge, joint change), degrees.

        A positive tilt raises the inclination (from a horizontal hinge), a turn rotates both
        segments together about the hinge, a positive joint change bends the joint.
        """
        return tuple(
            (t * self.tilt_range_deg, s * self.segment_range_deg, j * self.joint_range_deg)
            for t, s, j in _POSE_TABLE[: self.n_poses]
        )

    def _levels(self, start: Pose) -> list[np.ndarray]:
        base = np.asarray(start.channels())
        out = [base]
        for tilt, turn, bend in self.offsets_deg():
            out.append(base + np.radians([-tilt, turn, turn + bend]))
        return out

    def moves(self, start: Pose) -> tuple[Move, ...]:
        """One move per pose (rest ``hold_s`` after it) and the return to ``start``."""
        levels = self._levels(start)
        levels.append(levels[0])
        moves = []
        for k in range(1, len(levels)):
            last = k == len(levels) - 1
            tail = self.seconds_per_move if last else self.hold_s
            moves.append(Move((tuple(levels[k] - levels[k - 1]),), self.seconds_per_move, tail))
        return tuple(moves)

    def label(self, names: JointNames | None = None) -> str:
        """Short name."""
        return f"{self.n_poses} still poses"

    def instruction(self, names: JointNames | None = None, start: Pose | None = None) -> str:
        """Plain-language step."""
        n = names or JointNames()
        start = Pose() if start is None else start
        move = _seconds(self.seconds_per_move)
        items = []
        for k, ((tilt, turn, bend), level) in enumerate(
            zip(self.offsets_deg(), self._levels(start)[1:], strict=True), start=1
        ):
            elevation = math.degrees(math.asin(max(-1.0, min(1.0, math.cos(level[0])))))
            words = []
            if abs(tilt) >= 2.5:
                side = "one way" if tilt > 0 else "the other way"
                words.append(
                    f"both tilted about {_degrees(tilt)} {side} (turning axis {_axis_short(elevation)})"
                )
            if abs(turn) >= 2.5:
                side = "one way" if turn > 0 else "the other way"
                words.append(f"both turned about {_degrees(turn)} {side} about the {n.joint}")
            if abs(bend) >= 2.5:
                words.append(f"{n.joint} {'bent' if bend > 0 else 'straightened'} about {_degrees(bend)}")
            items.append(f"({k}) " + (", ".join(words) if words else "as at the start"))
        return (
            f"Still poses: starting from the current position, move slowly through {self.n_poses} "
            f"different poses of the {n.segment1} and the {n.segment2} (each described relative to the "
            f"starting position), taking about {move} for each change "
            f"and holding each pose completely still for {_seconds(self.hold_s)}: {'; '.join(items)}. Then "
            f"return to the starting position in about {move} and keep still for {move}. Avoid any movement "
            "while holding a pose."
        )


#: Primitive classes by their ``"type"`` name in protocol files.
PRIMITIVE_TYPES: Mapping[str, type[Primitive]] = {
    cls.__name__: cls for cls in (Rest, SequentialRotation, SimultaneousPlanar, AxisTilt, StaticPoses)
}


def primitive_from_dict(data: Mapping[str, Any], where: str = "primitive") -> Primitive:
    """Build a primitive from :meth:`Primitive.to_dict` output.

    Parameters
    ----------
    data : mapping
        ``{"type": name, field: value, ...}``; omitted fields take their defaults.
    where : str
        Names the entry in error messages.

    Raises
    ------
    OptionsError
        Unknown type, unknown key (named) or invalid value.
    """
    if not isinstance(data, Mapping):
        raise OptionsError(f"{where} must be an object; got {type(data).__name__}")
    kind = data.get("type")
    if kind not in PRIMITIVE_TYPES:
        raise OptionsError(f"{where}: unknown type {kind!r}; valid types are: {', '.join(PRIMITIVE_TYPES)}")
    cls = PRIMITIVE_TYPES[kind]
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    for key in data:
        if key != "type" and key not in names:
            raise OptionsError(
                f"{where} ({kind}): unknown key {key!r}; valid keys are: {', '.join(sorted(names))}"
            )
    kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items() if k != "type"}
    return cls(**kwargs)
