"""The :class:`StaticPoses` primitive: slow moves through held poses (docs/theory.md, R2); its pose table."""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np

from design.primitive_base import REFERENCE_TIME_S, Primitive
from design.primitive_params import JointNames, Pose, _integer, _number, _positive
from design.primitive_words import _axis_short, _degrees, _seconds, _the
from design.shaping import Move
from estimation.exceptions import OptionsError

__all__ = ["StaticPoses"]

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
    """Slow moves through ``n_poses`` held poses, then back to the start (docs/theory.md, R2).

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
        """One move per pose (rest ``hold_s`` after it) and the return to ``start``.

        Parameters
        ----------
        start : Pose
            Pose the primitive starts from (angles in degrees); the poses are offsets from it.

        Returns
        -------
        tuple of Move
        """
        levels = self._levels(start)
        levels.append(levels[0])
        moves = []
        for k in range(1, len(levels)):
            last = k == len(levels) - 1
            tail = self.seconds_per_move if last else self.hold_s
            moves.append(Move((tuple(levels[k] - levels[k - 1]),), self.seconds_per_move, tail))
        return tuple(moves)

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
        return f"{self.n_poses} still poses"

    def instruction(self, names: JointNames | None = None, start: Pose | None = None) -> str:
        """Plain-language step.

        Parameters
        ----------
        names : JointNames, optional
            Words for the segments and the joint; ``JointNames()`` by default.
        start : Pose, optional
            Pose the primitive starts from (the poses are offsets from it); ``Pose()`` by default.

        Returns
        -------
        str
        """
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
            f"different poses of {_the(n.segment1)} and {_the(n.segment2)} (each described relative to the "
            f"starting position), taking about {move} for each change "
            f"and holding each pose completely still for {_seconds(self.hold_s)}: {'; '.join(items)}. Then "
            f"return to the starting position in about {move} and keep still for {move}. Avoid any movement "
            "while holding a pose."
        )
