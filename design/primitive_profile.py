"""Peaks of a primitive's shaped trajectories: angular rate, angular and linear acceleration.

:func:`measure_profile` measures them on the 1 kHz grid of the shaped channels;
:func:`acceleration_per_lever_arm` is the worst-case sensor acceleration per metre of lever arm. The
shaped channels of a primitive and its profile at the reference time parameter are cached here, so
that :meth:`design.primitives.Primitive.profile` can scale one measurement exactly.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import TYPE_CHECKING

import numpy as np

from design.primitive_params import Pose, _positive
from design.shaping import GRID_STEP_S, ShapedSignal, shape_moves
from estimation.geometry import skew

if TYPE_CHECKING:
    from design.primitive_base import Primitive

__all__ = ["PrimitiveProfile", "acceleration_per_lever_arm", "measure_profile"]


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
