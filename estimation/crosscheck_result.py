"""The result of the orientation-based cross-check (:class:`CrossCheck`) and its messages.

Split from :mod:`estimation.crosscheck`, which computes it; import it from there.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from typing import Any

import numpy as np

from estimation.geometry import axis_angle_deg
from estimation.serialization import fields_as_dict

logger = logging.getLogger("estimation.crosscheck")


def _fmt_vec(v: np.ndarray) -> str:
    return f"[{v[0]: .4f}, {v[1]: .4f}, {v[2]: .4f}]"


@dataclasses.dataclass(frozen=True)
class CrossCheck:
    """The orientation-based cross-check of a hinge-axis estimate.

    Attributes
    ----------
    available : bool
        False when the data do not allow the cross-check (``reason`` says why); the axis fields are
        then None.
    reason : str
        Why it is not available (empty when available).
    message : str
        One line for people: agreement or disagreement and by how much, or why it is not available.
    agrees : bool or None
        True when each axis' angle to the estimate is at most ``k_sigma`` combined standard deviations
        and the sign pairing does not contradict the estimate's; None when not available.
    j1, j2 : ndarray, shape (3,), or None
        Cross-check axes in the frames of IMU 1 and IMU 2 (matched signs), with the global sign of the
        estimate (``j1 . j1_estimate >= 0``).
    j1_angle_deg, j2_angle_deg : float or None
        Angle between the cross-check's and the estimate's axis, sign-blind, degrees.
    j1_std_deg, j2_std_deg : float or None
        Standard deviation of the cross-check's angle error (block jackknife plus
        ``systematic_std_deg`` in quadrature), degrees.
    j1_combined_std_deg, j2_combined_std_deg : float or None
        ``sqrt(std_estimate^2 + std_crosscheck^2)``, degrees (the estimate's std counts as 0 when not given).
    k_sigma : float
        Agreement threshold in combined standard deviations.
    pairing_resolved : bool or None
        Whether the relative orientation tells ``(j1, j2)`` from ``(j1, -j2)`` (False when the axis
        stays horizontal).
    pairing_agrees : bool or None
        Whether the cross-check's sign pairing equals the estimate's (None when not resolved).
    residual_rms_deg : float or None
        RMS of ``|R1 j1 - Rz(delta) R2 j2|`` at the fitted hinge, as an angle in degrees: how well one
        hinge explains the relative orientation.
    other_pairing_rms_deg : float or None
        The same for the refitted other pairing ``(j1, -j2)``, degrees.
    joint_angle_range_deg : float or None
        2.5 to 97.5 percentile range of the fitted joint angle, degrees.
    heading_drift_deg : float or None
        Range of the fitted heading offset between the sensors' earth frames over the trial, degrees.
    n_blocks : int
        Blocks of the jackknife.
    n_samples_used : int
        Samples in the fit (after thinning).
    bias_source : str
        Gyroscope biases removed before the fusion: ``"given"``, ``"rest"`` (estimated from rest phases)
        or ``"none"`` (VQF's own bias estimation only).
    wall_time_s : float
        Time spent, s.
    block_edges_s : ndarray, shape (n_blocks + 1,), or None
        Time stamps where the jackknife blocks start, s, and the trial's last time stamp (block k holds
        ``block_edges_s[k] <= t < block_edges_s[k + 1]``, the last block including its end).
    jackknife_j1, jackknife_j2 : ndarray, shape (n_blocks, 3), or None
        The axes refitted with one block left out (row k: block k), with the signs of ``j1``, ``j2``;
        :mod:`estimation.fusion` combines them with the estimate's own leave-one-block-out replicates.
    frame_note : str
        Set when an IMU's gyroscope and accelerometer axes form a left-handed frame, which the sensor
        fusion took as its mirror image (:mod:`estimation.frame_check`); empty otherwise.
    window_edges_s : ndarray, shape (K + 1,), or None
        Edges of windows of ``MISALIGNMENT_WINDOW_S`` (2 s) from the first time stamp, s (the last
        window ends at the last stamp); None where no hinge was fitted.
    window_misalignment_deg : ndarray, shape (K,), or None
        Per window, the median angle between ``R1 j1`` and ``Rz(delta) R2 j2`` at the fitted hinge,
        degrees: where a stretch of the trial does not fit the hinge of the rest (an IMU put on late,
        :mod:`estimation.unfit_ends`).
    window_misalignment_imu1, window_misalignment_imu2 : ndarray, shape (K, 3), or None
        Per window, the mean misalignment vector ``R1 j1 - Rz(delta) R2 j2`` (a chord, about
        radians) in IMU 1's and in IMU 2's frame: an IMU that turned on its segment shows as a step
        in its own frame (:func:`estimation.mount_shift.orientation_step`).
    motion_residual_rms_deg : float or None
        RMS of ``|R1 j1 - Rz(delta) R2 j2|`` at the fitted hinge as ``residual_rms_deg``, but over
        the samples where the sensors move (all but those :func:`estimation.preprocessing.detect_rest`
        calls rest, default options), degrees: the axis wander an estimate averages. Its information
        comes from the motion, and a mount does not move on its segment at rest, so rest phases
        dilute the RMS over the trial by about ``sqrt(T_motion / T)`` (0.65 for 15 s of motion
        between rests of 10 s). None where every sample is at rest or no hinge was fitted.
    """

    available: bool
    reason: str
    message: str
    agrees: bool | None
    j1: np.ndarray | None
    j2: np.ndarray | None
    j1_angle_deg: float | None
    j2_angle_deg: float | None
    j1_std_deg: float | None
    j2_std_deg: float | None
    j1_combined_std_deg: float | None
    j2_combined_std_deg: float | None
    k_sigma: float
    pairing_resolved: bool | None
    pairing_agrees: bool | None
    residual_rms_deg: float | None
    other_pairing_rms_deg: float | None
    joint_angle_range_deg: float | None
    heading_drift_deg: float | None
    n_blocks: int
    n_samples_used: int
    bias_source: str
    wall_time_s: float
    block_edges_s: np.ndarray | None = None
    jackknife_j1: np.ndarray | None = None
    jackknife_j2: np.ndarray | None = None
    frame_note: str = ""
    window_edges_s: np.ndarray | None = None
    window_misalignment_deg: np.ndarray | None = None
    window_misalignment_imu1: np.ndarray | None = None
    window_misalignment_imu2: np.ndarray | None = None
    motion_residual_rms_deg: float | None = None

    def summary(self) -> str:
        """A short human-readable report."""
        lines = ["Orientation cross-check (VQF 6D orientations, hinge with drifting heading offset)"]
        if not self.available:
            lines.append(f"  not available: {self.reason}")
            return "\n".join(lines)
        for i, (axis, angle, std, comb) in enumerate(
            (
                (self.j1, self.j1_angle_deg, self.j1_std_deg, self.j1_combined_std_deg),
                (self.j2, self.j2_angle_deg, self.j2_std_deg, self.j2_combined_std_deg),
            ),
            start=1,
        ):
            lines.append(
                f"  j{i} (IMU {i} frame): {_fmt_vec(axis)}  {angle:.2f} deg from the estimate "
                f"(cross-check std {std:.2g} deg, combined {comb:.2g} deg)"
            )
        pairing = (
            "not resolved (axis near horizontal)"
            if not self.pairing_resolved
            else (
                "resolved, same as the estimate"
                if self.pairing_agrees
                else "resolved, OPPOSITE to the estimate"
            )
        )
        lines.append(f"  Sign pairing: {pairing}")
        lines.append(
            f"  Hinge fit residual {self.residual_rms_deg:.2f} deg RMS (other pairing "
            f"{self.other_pairing_rms_deg:.2f} deg), joint angle range {self.joint_angle_range_deg:.0f} deg, "
            f"heading drift {self.heading_drift_deg:.1f} deg"
        )
        lines.append(f"  {self.message}")
        if self.frame_note:
            lines.append(f"  Note: {self.frame_note}")
        lines.append(
            f"  {self.n_samples_used} samples, {self.n_blocks} jackknife blocks, gyroscope bias "
            f"{self.bias_source}, {1e3 * self.wall_time_s:.0f} ms"
        )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """All fields as JSON-serialisable values (arrays become lists)."""
        return fields_as_dict(self)


def _unavailable(reason: str, k_sigma: float, n_used: int, start: float, **known: Any) -> CrossCheck:
    logger.info("orientation cross-check not available: %s", reason)
    fields = {
        "j1": None,
        "j2": None,
        "j1_angle_deg": None,
        "j2_angle_deg": None,
        "j1_std_deg": None,
        "j2_std_deg": None,
        "j1_combined_std_deg": None,
        "j2_combined_std_deg": None,
        "pairing_resolved": None,
        "pairing_agrees": None,
        "residual_rms_deg": None,
        "other_pairing_rms_deg": None,
        "joint_angle_range_deg": None,
        "heading_drift_deg": None,
        "n_blocks": 0,
    }
    fields.update(known)
    return CrossCheck(
        available=False,
        reason=reason,
        message=f"orientation cross-check not available: {reason}",
        agrees=None,
        k_sigma=k_sigma,
        n_samples_used=n_used,
        wall_time_s=time.perf_counter() - start,
        **fields,
    )


def _message(
    agrees: bool,
    within: bool,
    pairing_agrees: bool | None,
    angles: tuple[float, float],
    combined: tuple[float, float],
    k_sigma: float,
) -> str:
    worst = int(np.argmax([a / max(c, 1e-12) for a, c in zip(angles, combined, strict=True)]))
    largest = max(angles)
    if agrees:
        return f"the orientation-based cross-check agrees within {largest:.2g} deg"
    if within and pairing_agrees is False:
        return (
            f"the orientation-based cross-check finds the same axes (within {largest:.2g} deg) but the other "
            "sign pairing (j1, -j2): the estimate's pairing is contradicted by the relative orientation"
        )
    return (
        f"the orientation-based cross-check disagrees by {angles[worst]:.2g} deg (j{worst + 1}), more than "
        f"{k_sigma:g} x the combined uncertainty {combined[worst]:.2g} deg: the hinge model may be violated "
        "(non-rigid mounting, joint not a hinge) or the motion poorly excites the axis"
    )


def prefers_other_pairing(
    crosscheck: CrossCheck | None,
    estimate: tuple[np.ndarray, np.ndarray],
    other: tuple[np.ndarray, np.ndarray],
) -> bool:
    """Whether the cross-check supports the other pairing's candidate ``other`` over ``estimate``.

    The cross-check's axes must agree with ``other`` (each axis' angle, sign-blind, at most
    ``k_sigma`` combined standard deviations), and either resolve the sign pairing against the
    estimate's (its refitted other pairing leaves a residual at least ``pairing_ratio`` times its
    own) or, not resolving it, disagree with ``estimate`` beyond ``k_sigma`` on an axis.

    Parameters
    ----------
    crosscheck : CrossCheck or None
    estimate, other : (ndarray, ndarray)
        The estimate's axes and the other pairing's candidate, IMU 1 and IMU 2 frames.
    """
    if crosscheck is None or not crosscheck.available or crosscheck.pairing_agrees is True:
        return False
    if max(axis_disagreement(crosscheck, other)[1]) > crosscheck.k_sigma:
        return False
    return (
        crosscheck.pairing_agrees is False
        or max(axis_disagreement(crosscheck, estimate)[1]) > crosscheck.k_sigma
    )


def axis_disagreement(
    crosscheck: CrossCheck, pair: tuple[np.ndarray, np.ndarray]
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Sign-blind angles between the cross-check's axes and ``pair`` (degrees), and in combined stds.

    The combined standard deviations are the cross-check's (``j1_combined_std_deg``,
    ``j2_combined_std_deg``), computed with the estimate's own.
    """
    angles = tuple(axis_angle_deg(c, v) for c, v in zip((crosscheck.j1, crosscheck.j2), pair, strict=True))
    combined = (crosscheck.j1_combined_std_deg, crosscheck.j2_combined_std_deg)
    z = tuple(a / max(std, 1e-12) for a, std in zip(angles, combined, strict=True))
    return angles, z  # type: ignore[return-value]
