"""Motion primitives of calibration protocols, with physical parameters, limits and instructions.

Each primitive is a frozen dataclass that moves the hinge set-up from a :class:`Pose` through a few
shaped steps (:mod:`design.shaping`) and ends exactly at rest. Which identifiability result of
docs/theory.md section 4 it provides:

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

The pieces live in modules of their own and are re-exported here: :mod:`design.primitive_params`
(limits, poses, names), :mod:`design.primitive_profile` (measured peaks), :mod:`design.primitive_base`
(the base class and fitting), :mod:`design.primitive_words` (instruction wording) and
:mod:`design.held_poses` (:class:`StaticPoses`). This module holds the moving primitives and the
registry of primitive types.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, ClassVar

from design.held_poses import StaticPoses
from design.primitive_base import FIT_MARGIN, MIN_TIME_S, REFERENCE_TIME_S, TIME_QUANTUM_S, Primitive
from design.primitive_params import JointNames, Limits, Pose, _integer, _number, _positive
from design.primitive_profile import PrimitiveProfile, acceleration_per_lever_arm, measure_profile
from design.primitive_words import _axis_name, _axis_words, _degrees, _seconds, _the, _times
from design.shaping import Move
from estimation.exceptions import OptionsError

__all__ = [
    "FIT_MARGIN",
    "MIN_TIME_S",
    "PRIMITIVE_TYPES",
    "REFERENCE_TIME_S",
    "TIME_QUANTUM_S",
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


@dataclasses.dataclass(frozen=True)
class Rest(Primitive):
    """Both segments completely still (gyroscope bias, gravity; docs/theory.md, R1: no information alone).

    Parameters
    ----------
    duration_s : float, default 10
        Length of the rest, s.
    """

    duration_s: float = 10.0  # type: ignore[assignment]

    def __post_init__(self) -> None:
        object.__setattr__(self, "duration_s", _positive("Rest", "duration_s", self.duration_s))

    def moves(self, start: Pose) -> tuple[Move, ...]:
        """One move without steps.

        Parameters
        ----------
        start : Pose
            Pose the primitive starts from (not used: the steps are the same from any pose).

        Returns
        -------
        tuple of Move
        """
        return (Move((), self.duration_s, self.duration_s),)

    def label(self, names: JointNames | None = None) -> str:
        """Short name.

        Parameters
        ----------
        names : JointNames, optional
            Words for the segments and the joint (not used: the label names no segment).

        Returns
        -------
        str
        """
        return "rest"

    def instruction(self, names: JointNames | None = None, start: Pose | None = None) -> str:
        """Plain-language step.

        Parameters
        ----------
        names : JointNames, optional
            Words for the segments and the joint; ``JointNames()`` by default.
        start : Pose, optional
            Pose the primitive starts from (not used: the instruction does not depend on it).

        Returns
        -------
        str
        """
        n = names or JointNames()
        return (
            f"Rest: keep both {_the(n.segment1)} and {_the(n.segment2)} completely still for "
            f"{_seconds(self.duration_s)}. Do not touch the sensors."
        )


@dataclasses.dataclass(frozen=True)
class SequentialRotation(Primitive):
    """One segment rotates about the hinge while the other is held still (docs/theory.md, R3).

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
        """``2 repetitions`` steps of the moving segment's channel (segment 1 turns the other way).

        Parameters
        ----------
        start : Pose
            Pose the primitive starts from (not used: the steps are the same from any pose).

        Returns
        -------
        tuple of Move
        """
        amp = math.radians(self.amplitude_deg)
        step = (0.0, -amp, 0.0) if self.moving_segment == 1 else (0.0, 0.0, amp)
        back = tuple(-v for v in step)
        increments = (step, back) * self.repetitions
        return (Move(increments, self.seconds_per_way, self.seconds_per_way),)

    def label(self, names: JointNames | None = None) -> str:
        """Short name.

        Parameters
        ----------
        names : JointNames, optional
            Words for the segments; ``JointNames()`` by default (the label names the moving segment).

        Returns
        -------
        str
        """
        n = names or JointNames()
        return f"move {n.segment1 if self.moving_segment == 1 else n.segment2} only"

    def instruction(self, names: JointNames | None = None, start: Pose | None = None) -> str:
        """Plain-language step.

        Parameters
        ----------
        names : JointNames, optional
            Words for the segments and the joint; ``JointNames()`` by default.
        start : Pose, optional
            Pose the primitive starts from (not used: the instruction does not depend on it).

        Returns
        -------
        str
        """
        n = names or JointNames()
        moving, still = (n.segment1, n.segment2) if self.moving_segment == 1 else (n.segment2, n.segment1)
        way = _seconds(self.seconds_per_way)
        if self.moving_segment == 2:
            action = f"bend the {n.joint} by about {_degrees(self.amplitude_deg)} and stretch it back"
        else:
            action = (
                f"move {_the(moving)} so that the {n.joint} bends by about {_degrees(self.amplitude_deg)} "
                "and stretches back"
            )
        return (
            f"Move only {_the(moving)}: hold {_the(still)} still and {action}, {_times(self.repetitions)}, "
            f"taking about {way} each way; then keep still for {way}. Avoid moving {_the(still)}."
        )


@dataclasses.dataclass(frozen=True)
class SimultaneousPlanar(Primitive):
    """Both segments rotate about the hinge at once, with a rate ratio that varies (docs/theory.md, R4).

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
                f"(a constant ratio leaves the axis unidentifiable, docs/theory.md, R4); got {raw!r}"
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
        """Out and back per swing on both hinge channels.

        Parameters
        ----------
        start : Pose
            Pose the primitive starts from (not used: the steps are the same from any pose).

        Returns
        -------
        tuple of Move
        """
        increments: list[tuple[float, float, float]] = []
        for a1, a2 in self.swings_deg():
            step = (0.0, math.radians(a1), math.radians(a2))
            increments += [step, (0.0, -step[1], -step[2])]
        return (Move(tuple(increments), self.seconds_per_way, self.seconds_per_way),)

    def label(self, names: JointNames | None = None) -> str:
        """Short name.

        Parameters
        ----------
        names : JointNames, optional
            Words for the segments and the joint (not used: the label names no segment).

        Returns
        -------
        str
        """
        return "move both at once"

    def instruction(self, names: JointNames | None = None, start: Pose | None = None) -> str:
        """Plain-language step.

        Parameters
        ----------
        names : JointNames, optional
            Words for the segments and the joint; ``JointNames()`` by default.
        start : Pose, optional
            Pose the primitive starts from (not used: the instruction does not depend on it).

        Returns
        -------
        str
        """
        n = names or JointNames()
        way = _seconds(self.seconds_per_way)
        cycle = min(len(self.rate_ratios), self.repetitions)
        parts = []
        for k, (a1, a2) in enumerate(self.swings_deg()[:cycle], start=1):
            same = "the same way" if a1 * a2 > 0 else "the opposite way"
            parts.append(
                f"swing {k}: {_the(n.segment1)} about {_degrees(a1)}, "
                f"{_the(n.segment2)} about {_degrees(a2)} {same}"
            )
        pattern = "; ".join(parts)
        if self.repetitions > cycle:
            pattern += " (then repeat in this order)"
        return (
            f"Move both at once: swing {_the(n.segment1)} and {_the(n.segment2)} at the same time, both "
            f"turning about the {n.joint} in one plane, out and back {_times(self.repetitions)}, taking "
            f"about {way} each way. {pattern[0].upper()}{pattern[1:]}. Then keep still for {way}. Keep the "
            "movement in one plane (do not twist), and make the swings differ as described."
        )


@dataclasses.dataclass(frozen=True)
class AxisTilt(Primitive):
    """Both segments turn together so the hinge axis reaches ``inclination_deg`` above horizontal.

    The joint angle stays fixed (the segments move as one rigid body); the move takes ``seconds`` and
    is followed by ``seconds`` of rest. A hinge that is not horizontal makes the accelerometer see the
    axis (``j'a != 0``), which resolves the sign pairing left by horizontal-axis motions (docs/theory.md, R3,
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
        """One step of the tilt channel (tilt = 90 deg - inclination).

        Parameters
        ----------
        start : Pose
            Pose the primitive starts from (angles in degrees); the tilt goes from
            ``start.inclination_deg`` to ``inclination_deg``.

        Returns
        -------
        tuple of Move
        """
        change = math.radians(self.inclination_deg - start.inclination_deg)
        return (Move(((-change, 0.0, 0.0),), self.seconds, self.seconds),)

    def label(self, names: JointNames | None = None) -> str:
        """Short name.

        Parameters
        ----------
        names : JointNames, optional
            Words for the segments and the joint (not used: the label names no segment).

        Returns
        -------
        str
        """
        return f"tilt axis to {self.inclination_deg:g}°"

    def instruction(self, names: JointNames | None = None, start: Pose | None = None) -> str:
        """Plain-language step.

        Parameters
        ----------
        names : JointNames, optional
            Words for the segments and the joint; ``JointNames()`` by default.
        start : Pose, optional
            Pose the primitive starts from (the instruction names its inclination); ``Pose()`` by
            default.

        Returns
        -------
        str
        """
        n = names or JointNames()
        start = Pose() if start is None else start
        time = _seconds(self.seconds)
        return (
            f"Tilt the {n.joint}: keeping the {n.joint} angle unchanged, slowly tilt {_the(n.segment1)} and "
            f"{_the(n.segment2)} together until {_axis_name(n)} {_axis_words(self.inclination_deg)} (now it "
            f"{_axis_words(start.inclination_deg)}), taking about {time}; then keep still for {time}. "
            f"Avoid bending the {n.joint}."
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
