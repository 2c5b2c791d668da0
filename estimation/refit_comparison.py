"""Two fits of one trial compared axis by axis, against their combined standard deviations.

The band check (:mod:`estimation.band_check`) and the pairing check (:mod:`estimation.pairing_check`)
fit a trial a second time, changed in one respect, and ask whether the axes move by more than the two
fits' statistical errors explain. This module holds the comparison they share.
"""

from __future__ import annotations

import dataclasses
import math

from estimation.geometry import axis_angle_deg
from estimation.result import AxisEstimate
from estimation.verdict import NOT_IDENTIFIABLE, UP_TO_SIGN


@dataclasses.dataclass(frozen=True)
class AxisMove:
    """How far the axes move from one fit to another.

    Attributes
    ----------
    angle_deg : tuple of 2 floats
        Angle between the two fits' j1 and between their j2, degrees (sign-agnostic).
    limit_deg : tuple of 2 floats or None
        ``k_sigma`` times each axis' combined standard deviation, degrees; None when the second fit
        does not identify the axes.
    exceeds : bool
        Whether an angle exceeds its limit and the least angle that counts (or, where the second fit
        does not identify the axes, ``k_sigma`` times the first fit's own std and that least angle).
    """

    angle_deg: tuple[float, float]
    limit_deg: tuple[float, float] | None
    exceeds: bool


def compare_fits(estimate: AxisEstimate, other: AxisEstimate, k_sigma: float, min_deg: float) -> AxisMove:
    """:class:`AxisMove` from ``estimate`` to ``other``, a second fit of the same trial.

    Where either is ``"up_to_sign"``, ``other``'s other pairing counts too (a knee's two pairings are
    distinct minima up to 20 deg apart, and the two fits may report different ones): the nearer.

    Parameters
    ----------
    estimate, other : AxisEstimate
    k_sigma : float
        Combined standard deviations an angle must exceed.
    min_deg : float
        Least angle that counts, degrees.
    """
    candidates = [(other.j1, other.j2)]
    if UP_TO_SIGN in (estimate.identifiability, other.identifiability) and other.alternative is not None:
        candidates.append((other.alternative.j1, other.alternative.j2))
    pairs = [(axis_angle_deg(estimate.j1, j1), axis_angle_deg(estimate.j2, j2)) for j1, j2 in candidates]
    angles = min(pairs, key=max)
    own = (estimate.j1_std_deg or 0.0, estimate.j2_std_deg or 0.0)
    if other.identifiability == NOT_IDENTIFIABLE or other.j1_std_deg is None or other.j2_std_deg is None:
        limits = None
        bounds = [max(k_sigma * s, min_deg) for s in own]
    else:
        second = (other.j1_std_deg, other.j2_std_deg)
        limits = tuple(k_sigma * math.hypot(s, t) for s, t in zip(own, second, strict=True))
        bounds = [max(limit, min_deg) for limit in limits]
    exceeds = any(a > bound for a, bound in zip(angles, bounds, strict=True))
    return AxisMove(
        angle_deg=(float(angles[0]), float(angles[1])),
        limit_deg=None if limits is None else (float(limits[0]), float(limits[1])),
        exceeds=bool(exceeds),
    )
