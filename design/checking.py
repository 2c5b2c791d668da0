"""Check a recorded trial: does it hold the excitation the hinge axes need, and if not, what to add.

:func:`check_trial` solves the trial, reads the identifiability findings of
:func:`analysis.identifiability` (docs/theory.md section 4) and maps each failing one to the motion primitive
that supplies it:

=============================================  ==============================================
what fails                                     primitive to add
=============================================  ==============================================
R1 (no relative motion)                        :class:`SequentialRotation` of segment 1 and 2
verdict up to sign (axis stayed horizontal)    :class:`AxisTilt` (hinge 45 deg out of horizontal)
R4 (constant rate ratio), no R3 or R2 phases   :class:`SimultaneousPlanar` (varying ratio), even
                                               when the verdict is unique or up to sign
R3 missing, verdict not unique                 :class:`SequentialRotation` of the missing segment
otherwise not identifiable (flat directions)   :class:`SequentialRotation` of segment 1 and 2
accuracy above ``target_deg``                  more :class:`SequentialRotation` of that segment
no rest found (gyroscope bias not removed)     :class:`Rest`
=============================================  ==============================================

Given the protocol the recording should follow, the check also compares its duration and content
(time with only segment 1 moving, only segment 2, both, the hinge's tilt, the rest, the rank of the
held poses) with what the protocol plans, naming the step behind each difference, and it takes the
missing primitive from the protocol's own steps when one fits.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any

import numpy as np

from analysis import Finding, IdentifiabilityReport, identifiability
from analysis.identifiability_findings import (
    MIN_SEQUENTIAL_S,
    MOVING_RATE_RAD_S,
    SLOW_RATE_RAD_S,
    STILL_RATE_RAD_S,
)
from design.primitives import (
    AxisTilt,
    JointNames,
    Limits,
    Pose,
    Primitive,
    Rest,
    SequentialRotation,
    SimultaneousPlanar,
    StaticPoses,
)
from design.protocol import Protocol
from estimation import HingeAxisProblem, Trial
from estimation.exceptions import HingeAxisError, OptionsError
from estimation.verdict import NOT_IDENTIFIABLE, UNIQUE, UP_TO_SIGN

__all__ = ["CheckResult", "MissingExcitation", "PlannedContent", "check_trial", "planned_content"]

#: Inclination the hinge is tilted to when the sign pairing is missing, degrees.
TILT_DEG = 45.0

#: Fraction of a sequential swing spent above the analysis' moving-rate threshold (for the rough
#: count of extra repetitions an accuracy target needs).
MOVING_FRACTION = 0.7

#: A planned feature counts as missing from the recording below this fraction of its planned size.
PLANNED_FRACTION = 0.5

#: A recording shorter than this fraction of the protocol's duration is reported as cut short.
DURATION_FRACTION = 0.8


@dataclasses.dataclass(frozen=True)
class MissingExcitation:
    """A primitive to add to the recording, and why.

    Attributes
    ----------
    primitive : Primitive
        The step to add (fitted to the limits), e.g. ``AxisTilt(inclination_deg=45, seconds=0.94)``.
    reason : str
        What the recording lacks, in plain words with numbers.
    instruction : str
        One line telling the subject what to do (:meth:`Primitive.instruction`).
    finding : str
        Code of the finding behind it (``"R1_relative_motion"``, ``"sign_pairing"``, ``"R4_planar"``,
        ``"R3_sequential"``, ``"flat_directions"``, ``"accuracy"``, ``"rest"``).
    """

    primitive: Primitive
    reason: str
    instruction: str
    finding: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        return {
            "primitive": self.primitive.to_dict(),
            "reason": self.reason,
            "instruction": self.instruction,
            "finding": self.finding,
        }


@dataclasses.dataclass(frozen=True, eq=False)
class CheckResult:
    """Whether a recording holds the excitation needed, and what to add if not.

    Attributes
    ----------
    sufficient : bool
        The verdict is ``"unique"``, the gyroscope bias could be removed (or was given) and, with a
        ``target_deg``, both Cramer-Rao standard deviations are within it.
    verdict : str
        The estimator's verdict.
    missing : tuple of MissingExcitation
        What to add (empty when sufficient).
    findings : tuple of analysis.Finding
        The identifiability findings.
    std_deg : (float or None, float or None)
        Cramer-Rao standard deviations of j1 and j2, degrees.
    target_deg : float or None
    rest_s : float
        Rest found in the recording, s.
    duration_s : float
        Length of the recording, s.
    protocol : Protocol or None
        The protocol compared against.
    deviations : tuple of str
        Where the recording differs from the protocol (empty without a protocol).
    report : IdentifiabilityReport
        The full report (estimate, motion content, findings).
    """

    sufficient: bool
    verdict: str
    missing: tuple[MissingExcitation, ...]
    findings: tuple[Finding, ...]
    std_deg: tuple[float | None, float | None]
    target_deg: float | None
    rest_s: float
    duration_s: float
    protocol: Protocol | None
    deviations: tuple[str, ...]
    report: IdentifiabilityReport = dataclasses.field(repr=False)

    @property
    def protocol_followed(self) -> bool | None:
        """No deviation from the protocol (None without a protocol)."""
        return None if self.protocol is None else not self.deviations

    def summary(self) -> str:
        """The answer for people: sufficient or what to add, then the comparison with the protocol."""
        a, b = self.std_deg
        std = "" if a is None or b is None else f"; j1 known to {a:.3g} deg, j2 to {b:.3g} deg (1 sigma)"
        target = "" if self.target_deg is None else f", target {self.target_deg:g} deg"
        head = "SUFFICIENT" if self.sufficient else "NOT sufficient"
        lines = [
            f"Excitation check of a {self.duration_s:.1f} s recording: {head} "
            f"(verdict {self.verdict}{std}{target}; {self.rest_s:.1f} s of rest found)"
        ]
        if self.missing:
            lines.append("Add to the recording:")
            for k, m in enumerate(self.missing, start=1):
                lines.append(f"  {k}. {m.primitive.label()} ({type(m.primitive).__name__}): {m.reason}")
                lines.append(f"     instruction: {m.instruction}")
        if self.protocol is not None:
            p = self.protocol
            if self.deviations:
                lines.append(f"Compared with protocol {p.name!r} ({p.duration_s:.1f} s):")
                lines.extend(f"  - {d}" for d in self.deviations)
            else:
                lines.append(f"The recording contains what protocol {p.name!r} ({p.duration_s:.1f} s) plans.")
        lines.append("Findings:")
        for f in self.findings:
            lines.append(f"  [{'ok' if f.ok else '!!'}] {f.message}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        p = self.protocol
        return {
            "sufficient": self.sufficient,
            "verdict": self.verdict,
            "missing": [m.to_dict() for m in self.missing],
            "findings": [f.to_dict() for f in self.findings],
            "std_deg": list(self.std_deg),
            "target_deg": self.target_deg,
            "rest_s": self.rest_s,
            "duration_s": self.duration_s,
            "protocol": None if p is None else {"name": p.name, "duration_s": p.duration_s},
            "deviations": list(self.deviations),
            "protocol_followed": self.protocol_followed,
        }


# ------------------------------------------------------------------------------------------------
# what the protocol plans


@dataclasses.dataclass(frozen=True)
class PlannedContent:
    """What a protocol's kinematics contain, by the thresholds of :mod:`analysis.identifiability_findings`.

    Attributes
    ----------
    only_segment1_s, only_segment2_s, both_moving_s : float
        Planned time with only segment 1, only segment 2, and both rotating, s.
    max_inclination_deg : float
        Largest inclination of the hinge above horizontal while the segments move slowly, degrees.
    rest_s : float
        Total duration of the protocol's :class:`Rest` steps, s.
    static_poses : bool
        Whether the protocol holds static poses (R2).
    """

    only_segment1_s: float
    only_segment2_s: float
    both_moving_s: float
    max_inclination_deg: float
    rest_s: float
    static_poses: bool


def planned_content(protocol: Protocol, sampling_rate_hz: float = 100.0) -> PlannedContent:
    """Measure what a protocol plans (noise-free kinematics at ``sampling_rate_hz``, Hz)."""
    motion = protocol.to_motion(seed=0)
    t = np.arange(0.0, motion.total_duration_s, 1.0 / sampling_rate_hz)
    state = motion.evaluate(t)
    _, omega2, _ = state.segment2()
    n1 = np.linalg.norm(state.omega1_b, axis=1)
    n2 = np.linalg.norm(omega2, axis=1)
    moving1, moving2 = n1 > MOVING_RATE_RAD_S, n2 > MOVING_RATE_RAD_S
    still1, still2 = n1 < STILL_RATE_RAD_S, n2 < STILL_RATE_RAD_S
    slow = (n1 < SLOW_RATE_RAD_S) & (n2 < SLOW_RATE_RAD_S)
    up = np.abs(state.R1[:, 2, :] @ motion.joint_axis)
    inclination = float(np.degrees(np.arcsin(np.clip(up[slow].max(), 0.0, 1.0)))) if slow.any() else 0.0
    dt = 1.0 / sampling_rate_hz
    return PlannedContent(
        only_segment1_s=float((moving1 & still2).sum() * dt),
        only_segment2_s=float((moving2 & still1).sum() * dt),
        both_moving_s=float((moving1 & moving2).sum() * dt),
        max_inclination_deg=inclination,
        rest_s=float(sum(s.duration_s for s in protocol.primitives if isinstance(s, Rest))),
        static_poses=any(isinstance(s, StaticPoses) for s in protocol.primitives),
    )


def _steps_of(protocol: Protocol, kind: type, **fields: Any) -> str:
    ks = [
        k
        for k, s in enumerate(protocol.primitives, start=1)
        if isinstance(s, kind) and all(getattr(s, f) == v for f, v in fields.items())
    ]
    labels = ", ".join(f"{k} ({protocol.primitives[k - 1].label(protocol.names)})" for k in ks)
    return f"step{'s' if len(ks) > 1 else ''} {labels}" if ks else "no step"


def _deviations(report: IdentifiabilityReport, protocol: Protocol, duration_s: float) -> tuple[str, ...]:
    plan = planned_content(protocol)
    got = report.content
    out = []
    if duration_s < DURATION_FRACTION * protocol.duration_s:
        out.append(
            f"the recording lasts {duration_s:.1f} s, the protocol {protocol.duration_s:.1f} s: "
            "it may have been cut short or steps skipped"
        )
    seq1, seq2 = {"moving_segment": 1}, {"moving_segment": 2}
    features = (
        ("only segment 1 moving", got.only_segment1_s, plan.only_segment1_s, SequentialRotation, seq1),
        ("only segment 2 moving", got.only_segment2_s, plan.only_segment2_s, SequentialRotation, seq2),
        ("both segments moving", got.both_moving_s, plan.both_moving_s, SimultaneousPlanar, {}),
    )
    for what, recorded, planned, kind, fields in features:
        if planned >= MIN_SEQUENTIAL_S and recorded < PLANNED_FRACTION * planned:
            out.append(
                f"{what}: {recorded:.1f} s recorded, about {planned:.1f} s planned "
                f"({_steps_of(protocol, kind, **fields)}): the step was skipped or the other segment moved "
                "too"
            )
    elevation = got.max_elevation_deg
    if (
        report.verdict != NOT_IDENTIFIABLE
        and plan.max_inclination_deg >= 10.0
        and elevation is not None
        and elevation < PLANNED_FRACTION * plan.max_inclination_deg
    ):
        out.append(
            f"the hinge rose at most {elevation:.1f} deg above horizontal; the protocol tilts it to about "
            f"{plan.max_inclination_deg:.0f} deg ({_steps_of(protocol, AxisTilt)})"
        )
    if plan.rest_s >= 1.5 and report.estimate.rest_s < PLANNED_FRACTION * (plan.rest_s - 1.0):
        out.append(
            f"{report.estimate.rest_s:.1f} s of rest found, {plan.rest_s:.1f} s planned "
            f"({_steps_of(protocol, Rest)}): the subject moved during the rest"
        )
    if plan.static_poses and got.acc_rank < 5:
        out.append(
            f"the held poses give an accelerometer rank of {got.acc_rank} (5 needed; "
            f"{_steps_of(protocol, StaticPoses)}): the poses were not held still or not different enough"
        )
    return tuple(out)


# ------------------------------------------------------------------------------------------------
# what to add


class _Additions:
    """Collects the primitives to add, fitted to the limits, preferring the protocol's own steps."""

    def __init__(self, protocol: Protocol | None) -> None:
        self.protocol = protocol
        self.limits = protocol.limits if protocol is not None else Limits()
        self.names = protocol.names if protocol is not None else JointNames()
        self.items: list[MissingExcitation] = []

    def _from_protocol(self, primitive: Primitive) -> Primitive:
        if self.protocol is None:
            return primitive
        for step in self.protocol.primitives:
            same = type(step) is type(primitive)
            if same and isinstance(step, SequentialRotation):
                same = step.moving_segment == primitive.moving_segment  # type: ignore[attr-defined]
            if same and not isinstance(step, Rest):
                return step
        return primitive

    def add(self, primitive: Primitive, reason: str, finding: str, *, own: bool = True) -> None:
        step = self._from_protocol(primitive) if own else primitive
        step = step.fit_to(self.limits, Pose())
        text = " ".join(step.instruction(self.names, Pose()).split())
        self.items.append(MissingExcitation(step, reason, text, finding))


def _segments_without_sequential(report: IdentifiabilityReport) -> list[int]:
    c = report.content
    return [k for k, s in ((1, c.only_segment1_s), (2, c.only_segment2_s)) if s < MIN_SEQUENTIAL_S]


def _structural(report: IdentifiabilityReport, add: _Additions) -> None:
    """Primitives for a verdict that is not unique."""
    found = {f.code: f for f in report.findings}
    if report.verdict != NOT_IDENTIFIABLE:
        if report.verdict == UP_TO_SIGN:
            sign = found.get("sign_pairing")
            reason = (
                sign.message
                if sign is not None and not sign.ok
                else "the two sign pairings (j1, j2) and (j1, -j2) fit equally well: hold the hinge tilted "
                "longer"
            )
            add.add(AxisTilt(TILT_DEG), reason, "sign_pairing")
        r4 = found.get("R4_planar")
        c = report.content
        guaranteed = (c.only_segment1_s >= MIN_SEQUENTIAL_S and c.only_segment2_s >= MIN_SEQUENTIAL_S) or (
            c.acc_rank >= 5
        )
        if r4 is not None and not r4.ok and not guaranteed:
            # the estimator's local probes can miss the cone of equally good axes a constant ratio leaves
            reason = f"{r4.message}; no sequential phases or held poses guarantee the axes instead"
            add.add(SimultaneousPlanar(), reason, "R4_planar")
        return
    r1 = found["R1_relative_motion"]
    if not r1.ok:
        for segment in (1, 2):
            add.add(SequentialRotation(moving_segment=segment), r1.message, "R1_relative_motion")
        return
    r4 = found.get("R4_planar")
    if r4 is not None and not r4.ok:
        add.add(SimultaneousPlanar(), r4.message, "R4_planar")
        return
    r3 = found["R3_sequential"]
    segments = _segments_without_sequential(report)
    if not r3.ok and segments:
        for segment in segments:
            add.add(SequentialRotation(moving_segment=segment), r3.message, "R3_sequential")
        return
    flat = found.get("flat_directions") or found.get("accuracy")
    reason = flat.message if flat is not None else "the motion does not determine the axes"
    for segment in (1, 2):
        add.add(SequentialRotation(moving_segment=segment), reason, "flat_directions", own=False)


def _accuracy(report: IdentifiabilityReport, target_deg: float, add: _Additions) -> None:
    """More rotation of each segment whose axis is known less well than the target."""
    est, content = report.estimate, report.content
    for segment, std in ((1, est.j1_std_deg), (2, est.j2_std_deg)):
        if std is None or std <= target_deg:
            continue
        factor = (std / target_deg) ** 2
        alone = content.only_segment1_s if segment == 1 else content.only_segment2_s
        extra_s = (factor - 1.0) * max(alone + content.both_moving_s, MIN_SEQUENTIAL_S)
        base = SequentialRotation(moving_segment=segment).fit_to(add.limits, Pose(), allow_shrink=True)
        reps = int(min(50, max(1, math.ceil(extra_s / (2.0 * base.seconds_per_way * MOVING_FRACTION)))))
        reason = (
            f"j{segment} is known to {std:.3g} deg (1 sigma), the target is {target_deg:g} deg: about "
            f"{factor:.2g} times the information, i.e. roughly {extra_s:.0f} s more rotation of segment "
            f"{segment} (the bound falls with the square root of the excitation time)"
        )
        add.add(dataclasses.replace(base, repetitions=reps), reason, "accuracy", own=False)


def check_trial(
    trial: Trial,
    protocol: Protocol | None = None,
    *,
    problem: HingeAxisProblem | None = None,
    target_deg: float | None = None,
) -> CheckResult:
    """Check whether a recording holds the excitation the hinge axes need; name what to add if not.

    Parameters
    ----------
    trial : Trial
        The recording (SI units).
    protocol : Protocol, optional
        The protocol the recording should follow: its duration and content are compared with the
        recording, and missing primitives are taken from its steps where one fits (with its limits
        and joint names).
    problem : HingeAxisProblem, optional
        The estimator to reuse (default options otherwise).
    target_deg : float, optional
        Accuracy target, degrees: a Cramer-Rao standard deviation above it makes the recording
        insufficient and asks for more rotation of that segment.

    Returns
    -------
    CheckResult

    Raises
    ------
    HingeAxisError
        If ``trial`` is not a Trial.
    OptionsError
        For an invalid ``protocol``, ``problem`` or ``target_deg``.
    """
    if not isinstance(trial, Trial):
        raise HingeAxisError(f"check_trial() needs an estimation.Trial; got {type(trial).__name__}")
    if protocol is not None and not isinstance(protocol, Protocol):
        raise OptionsError(f"protocol must be a Protocol or None; got {type(protocol).__name__}")
    if problem is not None and not isinstance(problem, HingeAxisProblem):
        raise OptionsError(f"problem must be a HingeAxisProblem or None; got {type(problem).__name__}")
    if target_deg is not None and (
        isinstance(target_deg, bool)
        or not isinstance(target_deg, numbers.Real)
        or not (math.isfinite(target_deg) and target_deg > 0)
    ):
        raise OptionsError(f"target_deg must be None or a finite number > 0 (degrees); got {target_deg!r}")
    problem = HingeAxisProblem() if problem is None else problem
    report = identifiability(trial, problem=problem)
    est = report.estimate
    add = _Additions(protocol)
    _structural(report, add)
    if target_deg is not None and report.verdict != NOT_IDENTIFIABLE:
        _accuracy(report, float(target_deg), add)
    opts = problem.options
    if opts.remove_gyro_bias and est.bias_source == "none":
        need, window = opts.rest_detection.min_rest_s, opts.rest_detection.window_s
        # the rest to record: what the detector needs plus what its windows trim (as estimation.reasons says)
        record = max(3.0, need + 2.0 * window)
        add.add(
            Rest(record),
            f"only {est.rest_s:.1f} s of rest found, less than the {need:g} s of detected rest the bias "
            "estimate needs: the gyroscope bias stays in the data and limits the accuracy (the reported "
            f"std includes its assumed size); record {record:g} s of rest, because the detector drops the "
            f"edges of each still phase (its {window:g} s windows must lie wholly in the rest)",
            "rest",
        )
    std = (est.j1_std_deg, est.j2_std_deg)
    sufficient = report.verdict == UNIQUE and not add.items
    return CheckResult(
        sufficient=sufficient,
        verdict=report.verdict,
        missing=tuple(add.items),
        findings=report.findings,
        std_deg=std,
        target_deg=None if target_deg is None else float(target_deg),
        rest_s=float(est.rest_s),
        duration_s=float(trial.duration_s),
        protocol=protocol,
        deviations=() if protocol is None else _deviations(report, protocol, trial.duration_s),
        report=report,
    )
