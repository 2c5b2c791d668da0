"""Joint models for the simulator: the exact hinge and an approximate (knee-like) hinge.

A joint model maps the motion's joint angle ``alpha(t)`` to the relative orientation ``A(t)``
(segment-2 to segment-1 coordinates, ``R2 = R1 A``) with exact rates and accelerations:

- :class:`HingeJoint` (default): ``A = Rot(j, alpha)``, the simulator's original model;
- :class:`ApproximateHinge`: ``A = Rot(j, alpha) Rot(b, beta) Rot(a, gamma)`` in the order of a
  Grood-Suntay joint coordinate system, with flexion ``alpha`` about the axis ``j`` fixed in
  segment 1, ab/adduction ``beta`` about the floating axis ``b = a x j`` and axial rotation
  ``gamma`` about segment 2's long axis ``a`` (its x axis, made perpendicular to ``j``); both are
  proportional to the flexion: ``beta = abduction_deg_per_rad (alpha - reference_angle_rad)``,
  ``gamma = axial_deg_per_rad (alpha - reference_angle_rad)`` (converted to rad).

The relative motion of an approximate hinge is not a rotation about a fixed axis. The ground truth
reports the best-fit hinge (:func:`fit_hinge_axis`): the unit axes ``j1`` (segment 1) and ``j2``
(segment 2) that minimise ``sum_k |A_k j2 - j1|^2`` over the moving samples, which is what an axis
fitted to motion-capture orientations gives and what an estimator should find.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Any

import numpy as np

from design.kinematics import compose_motion, product_kinematics
from design.mounting import _number
from design.trajectory import MotionState
from estimation.exceptions import OptionsError
from estimation.geometry import axis_angle_matrix

__all__ = ["ApproximateHinge", "HingeJoint", "JointTruth", "fit_hinge_axis"]

logger = logging.getLogger(__name__)

#: Relative gap between the two largest singular values below which the hinge fit is undetermined.
_FIT_GAP = 1e-10


@dataclasses.dataclass(frozen=True)
class HingeJoint:
    """An exact hinge: ``A = Rot(j, alpha)`` (the simulator's default, bit for bit)."""

    @property
    def name(self) -> str:
        """``"hinge"``."""
        return "hinge"

    def segment2(self, state: MotionState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``R2``, ``w2``, ``dw2`` of segment 2 (:meth:`MotionState.segment2`).

        Parameters
        ----------
        state : MotionState
            Kinematics of segment 1 and the joint angle at N times (from
            :meth:`design.trajectory.Motion.evaluate`; rad, rad/s, rad/s^2).

        Returns
        -------
        R2 : ndarray, shape (N, 3, 3)
            Orientation of segment 2 (segment-2 frame to world).
        w2, dw2 : ndarray, shape (N, 3)
            Angular rate (rad/s) and angular acceleration (rad/s^2) of segment 2 in segment-2
            coordinates.
        """
        return state.segment2()

    def relative_motion(self, state: MotionState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``A = Rot(j, alpha)`` (N, 3, 3), its body rate and acceleration (segment-2 coordinates).

        Parameters
        ----------
        state : MotionState
            Kinematics of segment 1 and the joint angle at N times (from
            :meth:`design.trajectory.Motion.evaluate`; rad, rad/s, rad/s^2).

        Returns
        -------
        A : ndarray, shape (N, 3, 3)
            Relative orientation, segment-2 to segment-1 coordinates (``R2 = R1 A``).
        rate, acc : ndarray, shape (N, 3)
            Its body angular rate (rad/s) and angular acceleration (rad/s^2), segment-2 coordinates.
        """
        j = state.joint_axis
        rate = state.alpha_dot[:, None] * j[None, :]
        return axis_angle_matrix(j, state.alpha), rate, state.alpha_ddot[:, None] * j[None, :]

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON."""
        return {"name": self.name}


@dataclasses.dataclass(frozen=True)
class ApproximateHinge:
    """A joint that is only approximately a hinge (knee-like coupled motion).

    Parameters
    ----------
    axial_deg_per_rad : float, default 4
        Axial rotation about segment 2's long axis per rad of flexion, deg/rad, in [-30, 30] (the
        knee's screw-home rotation: about 5-10 deg over 0-90 deg of flexion).
    abduction_deg_per_rad : float, default 1
        Ab/adduction per rad of flexion, deg/rad, in [-30, 30] (1-2 deg over the range).
    reference_angle_rad : float, default 0
        Flexion angle at which both couplings vanish, rad, in [-2 pi, 2 pi] (0: segments aligned).
    """

    axial_deg_per_rad: float = 4.0
    abduction_deg_per_rad: float = 1.0
    reference_angle_rad: float = 0.0

    def __post_init__(self) -> None:
        owner = "ApproximateHinge"
        for name, low, high in (
            ("axial_deg_per_rad", -30.0, 30.0),
            ("abduction_deg_per_rad", -30.0, 30.0),
            ("reference_angle_rad", -2.0 * math.pi, 2.0 * math.pi),
        ):
            object.__setattr__(self, name, _number(owner, name, getattr(self, name), low, high))

    @property
    def name(self) -> str:
        """``"approximate_hinge"``."""
        return "approximate_hinge"

    @staticmethod
    def axes(joint_axis: np.ndarray) -> np.ndarray:
        """Rows ``j`` (flexion), ``b = a x j`` (ab/adduction), ``a`` (axial), unit vectors.

        ``a`` is segment 2's x axis made perpendicular to ``j`` (its y axis if ``j`` is along x).

        Parameters
        ----------
        joint_axis : array_like, shape (3,)
            The flexion axis ``j`` in segment coordinates (normalised here; must be non-zero).

        Returns
        -------
        ndarray, shape (3, 3)
            The rows ``j``, ``b``, ``a``: an orthonormal, right-handed basis.
        """
        j = np.asarray(joint_axis, dtype=np.float64)
        j = j / np.linalg.norm(j)
        long_axis = np.array([1.0, 0.0, 0.0]) if abs(j[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        a = long_axis - (long_axis @ j) * j
        a /= np.linalg.norm(a)
        return np.stack([j, np.cross(a, j), a])

    def relative_motion(self, state: MotionState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``A(t)`` (N, 3, 3), its body rate (rad/s) and acceleration (rad/s^2), segment-2 coordinates.

        Parameters
        ----------
        state : MotionState
            Kinematics of segment 1 and the joint angle at N times (from
            :meth:`design.trajectory.Motion.evaluate`; rad, rad/s, rad/s^2).

        Returns
        -------
        A : ndarray, shape (N, 3, 3)
            Relative orientation, segment-2 to segment-1 coordinates (``R2 = R1 A``).
        rate, acc : ndarray, shape (N, 3)
            Its body angular rate (rad/s) and angular acceleration (rad/s^2), segment-2 coordinates.
        """
        axes = self.axes(state.joint_axis)
        k = np.pi / 180.0
        offset = state.alpha - self.reference_angle_rad
        angles = [(state.alpha, state.alpha_dot, state.alpha_ddot)]
        for coupling in (self.abduction_deg_per_rad * k, self.axial_deg_per_rad * k):
            angles.append((coupling * offset, coupling * state.alpha_dot, coupling * state.alpha_ddot))
        return product_kinematics(axes, angles)

    def segment2(self, state: MotionState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``R2 = R1 A``, ``w2`` (rad/s) and ``dw2`` (rad/s^2) in segment-2 coordinates.

        Parameters
        ----------
        state : MotionState
            Kinematics of segment 1 and the joint angle at N times (from
            :meth:`design.trajectory.Motion.evaluate`; rad, rad/s, rad/s^2).

        Returns
        -------
        R2 : ndarray, shape (N, 3, 3)
            Orientation of segment 2 (segment-2 frame to world).
        w2, dw2 : ndarray, shape (N, 3)
            Angular rate (rad/s) and angular acceleration (rad/s^2) of segment 2 in segment-2
            coordinates.
        """
        return compose_motion(state.R1, state.omega1_b, state.domega1_b, *self.relative_motion(state))

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON."""
        return {"name": self.name, **dataclasses.asdict(self)}


JointModel = HingeJoint | ApproximateHinge


def fit_hinge_axis(
    relative: np.ndarray, reference_axis: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best-fit hinge of relative orientations: ``max j1' (sum_k A_k) j2`` over unit ``j1``, ``j2``.

    Equivalent to minimising ``sum_k |A_k j2 - j1|^2``; the solution is the top singular pair of
    ``S = sum_k A_k``.

    Parameters
    ----------
    relative : ndarray, shape (N, 3, 3)
        ``A_k``: segment-2 to segment-1 coordinates.
    reference_axis : ndarray, shape (3,)
        Sign reference in segment 1 (``j1' reference > 0``); also the answer when the fit is
        undetermined (a constant relative orientation), with ``j2 = A' j1`` then.

    Returns
    -------
    j1 : ndarray, shape (3,)
        Axis in segment-1 coordinates.
    j2 : ndarray, shape (3,)
        Axis in segment-2 coordinates, same physical direction.
    deviation_deg : ndarray, shape (N,)
        Angle between ``A_k j2`` and ``j1`` per sample, deg.
    """
    relative = np.asarray(relative, dtype=np.float64)
    if relative.ndim != 3 or relative.shape[1:] != (3, 3) or relative.shape[0] == 0:
        raise OptionsError(f"relative must have shape (N, 3, 3) with N >= 1; got {relative.shape}")
    ref = np.asarray(reference_axis, dtype=np.float64)
    total = relative.sum(axis=0)
    u, s, vt = np.linalg.svd(total)
    if s[0] - s[1] <= _FIT_GAP * s[0]:
        logger.info("constant relative orientation: the hinge fit is undetermined; using the nominal axis")
        j1 = ref / np.linalg.norm(ref)
        j2 = total.T @ j1
        j2 /= np.linalg.norm(j2)
    else:
        j1, j2 = u[:, 0], vt[0]
        if j1 @ ref < 0.0:
            j1, j2 = -j1, -j2
    mapped = np.einsum("nij,j->ni", relative, j2)
    cos = np.clip(mapped @ j1, -1.0, 1.0)
    return j1, j2, np.degrees(np.arccos(cos))


@dataclasses.dataclass(frozen=True, eq=False)
class JointTruth:
    """The best-fit hinge of a non-hinge joint and how far the joint deviates from it.

    Attributes
    ----------
    model : ApproximateHinge
    axis_segment1, axis_segment2 : ndarray, shape (3,)
        Best-fit hinge axis in segment-1 and segment-2 coordinates (same physical direction).
    nominal_axis : ndarray, shape (3,)
        The flexion axis ``j`` of the motion (both segment frames).
    deviation_deg : ndarray, shape (N,)
        Per sample, the angle between ``A_k j2`` and ``j1`` (deg).
    fit_mask : ndarray of bool, shape (N,)
        Samples used in the fit (the moving part).
    """

    model: ApproximateHinge
    axis_segment1: np.ndarray
    axis_segment2: np.ndarray
    nominal_axis: np.ndarray
    deviation_deg: np.ndarray
    fit_mask: np.ndarray

    @property
    def rms_deviation_deg(self) -> float:
        """RMS deviation from the best-fit hinge over the fitted samples, deg."""
        return float(np.sqrt(np.mean(self.deviation_deg[self.fit_mask] ** 2)))

    @property
    def max_deviation_deg(self) -> float:
        """Largest deviation from the best-fit hinge over the fitted samples, deg."""
        return float(np.max(self.deviation_deg[self.fit_mask]))

    @property
    def offset_from_nominal_deg(self) -> tuple[float, float]:
        """Angles between the best-fit axes and the nominal flexion axis in segments 1 and 2, deg."""
        return tuple(  # type: ignore[return-value]
            float(np.degrees(np.arccos(np.clip(axis @ self.nominal_axis, -1.0, 1.0))))
            for axis in (self.axis_segment1, self.axis_segment2)
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "model": self.model.to_dict(),
            "axis_segment1": self.axis_segment1.tolist(),
            "axis_segment2": self.axis_segment2.tolist(),
            "rms_deviation_deg": self.rms_deviation_deg,
            "max_deviation_deg": self.max_deviation_deg,
            "offset_from_nominal_deg": list(self.offset_from_nominal_deg),
        }


def check_joint(joint: Any) -> JointModel:
    """Return ``joint`` (``HingeJoint()`` for None) or raise :class:`OptionsError`."""
    if joint is None:
        return HingeJoint()
    if not isinstance(joint, (HingeJoint, ApproximateHinge)):
        raise OptionsError(f"joint must be a HingeJoint or an ApproximateHinge; got {type(joint).__name__}")
    return joint
