"""Identifiability with reasons and advice: what the motion contained (docs/theory.md section 4, R1-R4).

The verdict itself is the estimator's (:func:`estimation.verdict.decide`, reached inside
:meth:`estimation.HingeAxisProblem.solve`), so the report and :class:`estimation.AxisEstimate` can
never disagree. This module adds the evidence a person needs to act on it: the paper's rank conditions
and what the motion did (sequential phases, planar phases, rate ratios, axis inclination), each with
advice on which motion to add.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from analysis.aligned import aligned_trial
from analysis.debiased import debiased_gyros
from analysis.finding import Finding
from analysis.recording_advice import recording_findings
from estimation import AxisEstimate, EstimationOptions, HingeAxisProblem, NoiseModel, Trial
from estimation.exceptions import HingeAxisError, estimate_warnings_ignored
from estimation.joint_information import POSITION_IDENTIFIED
from estimation.reasons import MIN_JOINT_ANGLE_RANGE_DEG
from estimation.trial import GRAVITY_M_S2
from estimation.verdict import NOT_IDENTIFIABLE, UNIQUE, UP_TO_SIGN

#: A segment counts as rotating above this rate and as still below the lower one, rad/s.
MOVING_RATE_RAD_S = 0.3
STILL_RATE_RAD_S = 0.05

#: Least duration of a sequential phase (one segment moving alone) that pins its axis, s.
MIN_SEQUENTIAL_S = 1.0

#: A segment's rotation counts as planar when this fraction of its squared rate lies along one axis.
PLANAR_FRACTION = 0.98

#: The rate ratio |w1|/|w2| counts as constant below this coefficient of variation.
CONSTANT_RATIO_CV = 0.05

#: Samples enter the accelerometer matrix of R2 when both norms are within this of g (m/s^2) and both
#: rates below this (rad/s): the slow-motion assumption of the accelerometer constraint.
SLOW_GRAVITY_ERROR_M_S2 = 0.3
SLOW_RATE_RAD_S = 0.5

#: Relative tolerance multiplier of the R2 rank: a singular value counts if it exceeds this many times
#: the noise level ``s_a sqrt(2 M)`` of an M x 6 matrix of white noise of standard deviation s_a.
ACC_RANK_NOISE_FACTOR = 5.0

#: The axis counts as horizontal if its elevation never exceeds this, degrees; the sign pairing is then
#: not resolvable (the accelerometer sees no component of gravity along the axis).
HORIZONTAL_DEG = 3.0


@dataclasses.dataclass(frozen=True)
class MotionContent:
    """What the motion contained, measured on the bias-corrected gyroscopes and the accelerometers.

    Attributes
    ----------
    duration_s : float
        Trial duration, s.
    only_segment1_s, only_segment2_s : float
        Time during which only segment 1 (only segment 2) rotated, s (R3).
    both_moving_s : float
        Time during which both segments rotated, s.
    planar1, planar2 : float
        Fraction of each segment's squared rate about its dominant rotation axis (1 = planar, R4).
    rate_ratio_cv : float or None
        Coefficient of variation of |w1|/|w2| while both rotate; None if they never rotate together.
    relative_rate_rad_s : float
        Peak relative rotation rate between the segments (R1), rad/s.
    acc_singular_values : ndarray, shape (6,)
        Singular values of the slow-sample accelerometer matrix ``[a1', -a2']`` (R2), m/s^2.
    acc_rank : int
        Its numerical rank (5 = the slow poses alone determine the axes).
    acc_rank_tolerance : float
        The singular-value threshold used, m/s^2.
    acc_rows : int
        Number of slow samples in that matrix.
    max_elevation_deg : float or None
        Largest elevation of the estimated axis above the horizontal plane during slow samples,
        degrees; None without slow samples.
    """

    duration_s: float
    only_segment1_s: float
    only_segment2_s: float
    both_moving_s: float
    planar1: float
    planar2: float
    rate_ratio_cv: float | None
    relative_rate_rad_s: float
    acc_singular_values: np.ndarray
    acc_rank: int
    acc_rank_tolerance: float
    acc_rows: int
    max_elevation_deg: float | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values."""
        out = dataclasses.asdict(self)
        out["acc_singular_values"] = self.acc_singular_values.tolist()
        return out


@dataclasses.dataclass(frozen=True)
class IdentifiabilityReport:
    """Verdict, evidence, reasons and advice for one trial.

    Attributes
    ----------
    verdict : {"unique", "up_to_sign", "not_identifiable"}
        The estimator's verdict (shared logic, :func:`estimation.verdict.decide`).
    estimate : AxisEstimate
        The estimate the verdict belongs to.
    content : MotionContent
        What the motion contained.
    findings : tuple of Finding
        Reasons in plain words, each with advice where something is missing: first what the motion
        contained, then what the estimate's data checks found about the recording
        (:func:`analysis.recording_advice.recording_findings`).
    """

    verdict: str
    estimate: AxisEstimate
    content: MotionContent
    findings: tuple[Finding, ...]

    @property
    def jacobian_singular_values(self) -> np.ndarray:
        """Singular values of the weighted residual Jacobian on the tangent space, rad^-1, descending.

        The square roots of the information eigenvalues (``F = J'WJ`` for generic motion): four
        positive values mean the axes are locally identifiable.
        """
        evals = np.asarray(self.estimate.evidence.fisher_eigenvalues)
        return np.sqrt(np.clip(evals, 0.0, None))[::-1]

    @property
    def advice(self) -> tuple[str, ...]:
        """The advice of every finding that needs action."""
        return tuple(f.advice for f in self.findings if f.advice)

    def summary(self) -> str:
        """The verdict with its reasons and advice, for people."""
        words = {
            UNIQUE: "identifiable: one distinct solution",
            UP_TO_SIGN: "identifiable up to the sign pairing (j1, j2) vs (j1, -j2)",
            NOT_IDENTIFIABLE: "NOT identifiable from this motion",
        }[self.verdict]
        lines = [f"Identifiability: {words}"]
        lines.extend(f"  - {reason}" for reason in self.estimate.reasons)
        ev = self.estimate.evidence
        lines.append(
            f"Rank conditions: tangent Jacobian singular values "
            f"{np.array2string(self.jacobian_singular_values, precision=3)} rad^-1 (information rank "
            f"{ev.information_rank} of 4); lifted gyroscope system rank {ev.lifted_rank} of 10; slow-sample "
            f"accelerometer matrix rank {self.content.acc_rank} of 6 (R2 needs 5)"
        )
        lines.append("Findings:")
        for f in self.findings:
            lines.append(f"  [{'ok' if f.ok else '!!'}] {f.message}")
            if f.advice:
                lines.append(f"       advice: {f.advice}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values."""
        return {
            "verdict": self.verdict,
            "reasons": list(self.estimate.reasons),
            "evidence": self.estimate.evidence.to_dict(),
            "content": self.content.to_dict(),
            "findings": [f.to_dict() for f in self.findings],
            "jacobian_singular_values": self.jacobian_singular_values.tolist(),
            "advice": list(self.advice),
        }


def _planarity(gyr: np.ndarray, moving: np.ndarray) -> float:
    if moving.sum() < 3:
        return 0.0
    w = gyr[moving]
    evals = np.linalg.eigvalsh(w.T @ w)
    return float(evals[-1] / max(evals.sum(), np.finfo(float).tiny))


def motion_content(trial: Trial, estimate: AxisEstimate, noise: NoiseModel | None = None) -> MotionContent:
    """Measure what the motion contained (see :class:`MotionContent`).

    Parameters
    ----------
    trial : Trial
    estimate : AxisEstimate
        Supplies the gyroscope biases to remove and the axes for the elevation.
    noise : NoiseModel, optional
        Accelerometer noise level of the R2 rank tolerance.
    """
    noise = noise or NoiseModel()
    rate = trial.sampling_rate_hz
    gyr1, gyr2 = debiased_gyros(trial, estimate)
    n1 = np.linalg.norm(gyr1, axis=1)
    n2 = np.linalg.norm(gyr2, axis=1)
    moving1, moving2 = n1 > MOVING_RATE_RAD_S, n2 > MOVING_RATE_RAD_S
    still1, still2 = n1 < STILL_RATE_RAD_S, n2 < STILL_RATE_RAD_S
    both = moving1 & moving2
    ratio_cv = None
    if both.sum() >= 3:
        ratio = n1[both] / n2[both]
        ratio_cv = float(np.std(ratio) / np.mean(ratio))
    a1, a2 = trial.acc1, trial.acc2
    slow = (
        (np.abs(np.linalg.norm(a1, axis=1) - GRAVITY_M_S2) < SLOW_GRAVITY_ERROR_M_S2)
        & (np.abs(np.linalg.norm(a2, axis=1) - GRAVITY_M_S2) < SLOW_GRAVITY_ERROR_M_S2)
        & (n1 < SLOW_RATE_RAD_S)
        & (n2 < SLOW_RATE_RAD_S)
    )
    rows = int(slow.sum())
    if rows >= 6:
        matrix = np.hstack([a1[slow], -a2[slow]])
        singular = np.linalg.svd(matrix, compute_uv=False)
    else:
        singular = np.zeros(6)
    tolerance = ACC_RANK_NOISE_FACTOR * noise.acc_noise_m_s2 * np.sqrt(2.0 * max(rows, 1))
    elevation = None
    if rows:
        sines = np.concatenate(
            [
                a1[slow] @ estimate.j1 / np.linalg.norm(a1[slow], axis=1),
                a2[slow] @ estimate.j2 / np.linalg.norm(a2[slow], axis=1),
            ]
        )
        elevation = float(np.degrees(np.arcsin(np.clip(np.abs(sines).max(), 0.0, 1.0))))
    return MotionContent(
        duration_s=trial.duration_s,
        only_segment1_s=float((moving1 & still2).sum() / rate),
        only_segment2_s=float((moving2 & still1).sum() / rate),
        both_moving_s=float(both.sum() / rate),
        planar1=_planarity(gyr1, moving1),
        planar2=_planarity(gyr2, moving2),
        rate_ratio_cv=ratio_cv,
        relative_rate_rad_s=estimate.evidence.relative_rate_rad_s,
        acc_singular_values=singular,
        acc_rank=int(np.sum(singular > tolerance)),
        acc_rank_tolerance=float(tolerance),
        acc_rows=rows,
        max_elevation_deg=elevation,
    )


def _findings(content: MotionContent, estimate: AxisEstimate) -> tuple[Finding, ...]:
    ev = estimate.evidence
    out = []
    check = estimate.crosscheck
    bend = None if check is None else check.joint_angle_range_deg
    if estimate.identifiability == NOT_IDENTIFIABLE and bend is not None and bend < MIN_JOINT_ANGLE_RANGE_DEG:
        out.append(
            Finding(
                "R1_relative_motion",
                False,
                f"the joint bent by only {bend:.1f} deg: the relative rotation the gyroscopes see (peak "
                f"{content.relative_rate_rad_s:.3g} rad/s) is the sensors moving on their mounts (R1)",
                "bend and stretch the joint through a large range (tens of degrees) several times",
            )
        )
    elif content.relative_rate_rad_s < ev.min_relative_rate_rad_s:
        out.append(
            Finding(
                "R1_relative_motion",
                False,
                f"the segments did not move relative to each other (peak relative rate "
                f"{content.relative_rate_rad_s:.3g} rad/s): they moved as one rigid body (R1)",
                "bend and stretch the joint: move one segment relative to the other several times",
            )
        )
    else:
        out.append(
            Finding(
                "R1_relative_motion",
                True,
                f"the joint moved (peak relative rate {content.relative_rate_rad_s:.3g} rad/s)",
            )
        )
    seq1, seq2 = content.only_segment1_s, content.only_segment2_s
    if seq1 >= MIN_SEQUENTIAL_S and seq2 >= MIN_SEQUENTIAL_S:
        out.append(
            Finding(
                "R3_sequential",
                True,
                f"each segment rotated alone for a while (segment 1: {seq1:.1f} s, segment 2: {seq2:.1f} s), "
                "which pins each axis up to sign (R3)",
            )
        )
    else:
        missing = [name for name, s in (("segment 1", seq1), ("segment 2", seq2)) if s < MIN_SEQUENTIAL_S]
        needed = estimate.identifiability != UNIQUE
        out.append(
            Finding(
                "R3_sequential",
                not needed,
                f"no sequential phase for {' and '.join(missing)} (only segment 1 moving: {seq1:.1f} s, "
                f"only segment 2: {seq2:.1f} s)"
                + ("" if needed else "; not needed, the rest of the motion identifies the axes"),
                None
                if estimate.identifiability == UNIQUE
                else f"hold the other segment still and swing {' and then '.join(missing)} about the "
                "joint a few times",
            )
        )
    planar = content.planar1 > PLANAR_FRACTION and content.planar2 > PLANAR_FRACTION
    if planar and content.both_moving_s >= MIN_SEQUENTIAL_S:
        constant = content.rate_ratio_cv is not None and content.rate_ratio_cv < CONSTANT_RATIO_CV
        cv = "n/a" if content.rate_ratio_cv is None else f"{content.rate_ratio_cv:.3g}"
        out.append(
            Finding(
                "R4_planar",
                not constant,
                f"both segments rotated in one plane each (planarity {content.planar1:.3f}, "
                f"{content.planar2:.3f}); the rate ratio |w1|/|w2| varied with coefficient of variation {cv}"
                + (" - constant, so infinitely many axes fit (R4)" if constant else " (R4)"),
                "vary the speed of one segment relative to the other, or move one segment alone"
                if constant
                else None,
            )
        )
    if content.acc_rank >= 5:
        out.append(
            Finding(
                "R2_static_poses",
                True,
                f"the slow samples' accelerometer matrix has rank {content.acc_rank} of 6 "
                f"({content.acc_rows} samples): the poses alone determine the axes (R2)",
            )
        )
    else:
        out.append(
            Finding(
                "R2_static_poses",
                estimate.identifiability != NOT_IDENTIFIABLE,
                f"the slow samples' accelerometer matrix has rank {content.acc_rank} of 6 "
                f"(tolerance {content.acc_rank_tolerance:.3g} m/s^2, {content.acc_rows} samples): "
                "the static poses alone do not determine the axes (R2 needs rank 5)",
                None
                if estimate.identifiability != NOT_IDENTIFIABLE
                else "hold at least five clearly different poses (different joint angles and orientations), "
                "a few seconds each",
            )
        )
    if content.max_elevation_deg is not None:
        horizontal = content.max_elevation_deg < HORIZONTAL_DEG
        out.append(
            Finding(
                "sign_pairing",
                not horizontal,
                f"the joint axis rose at most {content.max_elevation_deg:.1f} deg above the horizontal plane"
                + (
                    ": gravity has no component along it, so the accelerometer cannot tell (j1, j2) from "
                    "(j1, -j2)"
                    if horizontal
                    else ", so gravity along the axis resolves the sign pairing"
                ),
                "tilt the joint axis at least 20-30 deg out of the horizontal plane and hold it there for a "
                "few seconds"
                if horizontal
                else None,
            )
        )
    if estimate.identifiability == NOT_IDENTIFIABLE and ev.flat_directions:
        out.append(
            Finding(
                "flat_directions",
                False,
                f"{ev.flat_directions} combination(s) of the axes leave the fit unchanged over a 30 deg step",
                "add motion of the kind the findings above mark as missing",
            )
        )
    if ev.least_informed_std_deg is not None:
        ok = ev.least_informed_std_deg <= ev.max_std_deg
        out.append(
            Finding(
                "accuracy",
                ok,
                f"the least-informed direction is known to {ev.least_informed_std_deg:.3g} deg (1 sigma)",
                None if ok else "record longer or with more varied motion",
            )
        )
    position = getattr(estimate, "joint_position", None)
    if position is not None and position.information is not None:
        info = position.information
        out.append(
            Finding(
                "joint_position",
                info.verdict == POSITION_IDENTIFIED,
                f"joint position {info.verdict.replace('_', ' ')}: {info.message}",
                None
                if info.verdict == POSITION_IDENTIFIED
                else "rotate the whole limb about axes other than the hinge, faster, with the sensors "
                "away from the joint: the joint centre is seen only through tangential and centripetal "
                "accelerations",
            )
        )
    return tuple(out)


def identifiability(
    trial: Trial,
    estimate: AxisEstimate | None = None,
    options: EstimationOptions | None = None,
    *,
    problem: HingeAxisProblem | None = None,
) -> IdentifiabilityReport:
    """Decide whether the trial identifies the hinge axes, and say why, with advice.

    Parameters
    ----------
    trial : Trial
    estimate : AxisEstimate, optional
        The estimate of this trial; computed with ``problem`` (or ``options``) when omitted.
    options : EstimationOptions, optional
    problem : HingeAxisProblem, optional
        A problem to reuse.

    Returns
    -------
    IdentifiabilityReport
        Its ``verdict`` equals ``estimate.identifiability`` by construction. The estimate it computes
        gives no warnings (:mod:`estimation.exceptions`): the report states the verdict and why.
    """
    if not isinstance(trial, Trial):
        raise HingeAxisError(f"identifiability() needs an estimation.Trial; got {type(trial).__name__}")
    if problem is None:
        problem = HingeAxisProblem(options)
    if estimate is None:
        # The verdict and its reasons are the report's subject: the estimator's warnings about them
        # would only repeat it.
        with estimate_warnings_ignored():
            estimate = problem.solve(trial)
    if not isinstance(estimate, AxisEstimate):
        raise HingeAxisError(f"estimate must be an AxisEstimate; got {type(estimate).__name__}")
    content = motion_content(aligned_trial(trial, estimate), estimate, problem.options.noise)
    return IdentifiabilityReport(
        verdict=estimate.identifiability,
        estimate=estimate,
        content=content,
        findings=(*_findings(content, estimate), *recording_findings(estimate)),
    )
