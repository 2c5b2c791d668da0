"""The protocol designer: the shortest protocol that identifies the hinge axes to a target accuracy.

:func:`propose` searches a small set of candidate structures that THEORY section 4 guarantees to be
unique (each with rest for the gyroscope bias):

============== ================================================================ =================
structure      informative steps                                                theory
============== ================================================================ =================
sequential     segment 1 alone, segment 2 alone, tilt the hinge 45 deg           R3 + sign pairing
planar         both segments at once with a varying rate ratio, tilt 45 deg      R4 + sign pairing
static_poses   six held poses                                                    R2
============== ================================================================ =================

(The tilt is left out when the start pose already inclines the hinge by :data:`MIN_TILT_DEG` or more.)
For each structure and each swing amplitude of :data:`AMPLITUDES_DEG` the search picks the rest
layout (none, leading, trailing or both, and the shortest duration of :data:`REST_LADDER_S`) that
lets the estimator remove the gyroscope bias, then the smallest *level* (repetitions of the swings,
or hold time of the poses) whose predicted accuracy meets the target: the Cramer-Rao standard
deviation scales roughly with ``1 / sqrt(level)``, so a 1-D search that extrapolates with that law
and bisects converges in a few predictions. Every step is fitted to the limits at its fastest
admissible speed (:meth:`design.primitives.Primitive.fit_to` with ``allow_shrink=True``). Finally
each step of the winner is removed in turn and the rest re-predicted; a removal that keeps every
requirement is accepted (:attr:`Proposal.minimality` records the final checks).

A *prediction* simulates the protocol for ``n_mountings`` random sensor mountings (fixed by the seed:
common random numbers for every candidate) with a noisy sensor model and solves each recording with
one reused :class:`estimation.HingeAxisProblem`. The requirements, for every mounting: the verdict is
``"unique"``, the estimator found at least ``min_rest_s`` of rest (and removed the gyroscope bias from
it; the Cramer-Rao bound leaves bias out), and the worst (or ``quantile``) Cramer-Rao standard
deviation of each axis is at most ``target_deg``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import numbers
import time
from typing import Any

import numpy as np

from design.evaluation import TrialPool, default_sensor, draw_trial, resolve_jobs
from design.primitives import (
    FIT_MARGIN,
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
from design.simulator import DEFAULT_LEVER_ARM_M, SensorModel, simulate
from design.trajectory import Motion
from estimation import EstimationOptions, NoiseModel
from estimation.exceptions import OptionsError
from estimation.preprocessing import detect_rest
from estimation.verdict import UNIQUE

__all__ = [
    "AMPLITUDES_DEG",
    "REST_LADDER_S",
    "STRUCTURES",
    "TILT_DEG",
    "Candidate",
    "DesignSettings",
    "Prediction",
    "Proposal",
    "RemovalCheck",
    "is_minimal",
    "predict",
    "propose",
]

logger = logging.getLogger(__name__)

#: Candidate structures and what guarantees their uniqueness (THEORY section 4).
STRUCTURES = {
    "sequential": "segment 1 alone, segment 2 alone, tilt the hinge (R3, sign pairing from the tilt)",
    "planar": "both segments at once with a varying rate ratio, tilt the hinge (R4, sign from the tilt)",
    "static_poses": "six clearly different held poses (R2)",
}

#: Swing amplitudes tried for the rotations about the hinge, degrees. Smaller swings are hard to
#: perform with the other segment still and fall below the check's thresholds (0.3 rad/s for 1 s).
AMPLITUDES_DEG = (30.0, 45.0, 60.0, 90.0)

#: Inclination the hinge is tilted to for the sign pairing, degrees.
TILT_DEG = 45.0

#: A start pose whose hinge is inclined at least this much (degrees) needs no :class:`AxisTilt`: gravity
#: already has a component along the axis (the analysis asks for 20-30 deg).
MIN_TILT_DEG = 20.0

#: Rest durations tried, s.
REST_LADDER_S = (1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 7.5, 10.0)

#: Where the rest goes: nowhere, before, after, or before and after the informative steps.
REST_LAYOUTS = ("none", "leading", "trailing", "both")

#: Largest level per structure (the primitives' repetition limits).
MAX_LEVEL = {"sequential": 50, "planar": 25, "static_poses": 50}

#: Exponent ``p`` of the first extrapolation ``std ~ level^-p`` of the level search: 0.5 if all the
#: information grew with the level; measured 0.6-0.7 on these structures, whose tilt and rest add
#: steps of fixed length.
FIRST_EXPONENT = 0.6

#: Extra factor on that first extrapolation.
LEVEL_MARGIN = 1.05

#: Predictions per level search at most.
MAX_LEVEL_STEPS = 8

#: Tag mixed into the designer's seed sequence, so its mountings differ from :func:`design.evaluate`'s.
DESIGN_STREAM = 0x68696E67


# ------------------------------------------------------------------------------------------------
# settings and results


@dataclasses.dataclass(frozen=True)
class DesignSettings:
    """How predictions are made and judged (see :func:`propose` for the meaning of each field)."""

    target_deg: float = 1.0
    quantile: float | None = None
    n_mountings: int = 8
    seed: int = 0
    noise: NoiseModel = dataclasses.field(default_factory=NoiseModel)
    sensor: SensorModel = dataclasses.field(default_factory=default_sensor)
    min_rest_s: float = 1.5
    max_duration_s: float = 300.0
    start: Pose = Pose()
    joint: JointNames = JointNames()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True, eq=False)
class Prediction:
    """Predicted behaviour of one protocol over the design mountings.

    Attributes
    ----------
    std_deg : ndarray, shape (n_mountings, 2)
        Cramer-Rao standard deviation of j1 and j2 per mounting, degrees (nan when none).
    verdicts : tuple of str
        The estimator's verdict per mounting.
    rest_s : ndarray, shape (n_mountings,)
        Rest the estimator detected per mounting, s.
    bias_removed : ndarray of bool, shape (n_mountings,)
        Whether the gyroscope biases were estimated from rest.
    predicted_std_deg : (float or None, float or None)
        Worst case (or quantile) over the mountings per axis, degrees; None if a mounting has none.
    unique : bool
        Every verdict is ``"unique"``.
    rest_ok : bool
        Every recording had at least the required rest (or no rest is required).
    accurate : bool
        Both predicted standard deviations are at most the target.
    """

    std_deg: np.ndarray
    verdicts: tuple[str, ...]
    rest_s: np.ndarray
    bias_removed: np.ndarray
    predicted_std_deg: tuple[float | None, float | None]
    unique: bool
    rest_ok: bool
    accurate: bool

    @property
    def feasible(self) -> bool:
        """All three requirements hold."""
        return self.unique and self.rest_ok and self.accurate

    @property
    def worst_std_deg(self) -> float | None:
        """The larger of the two predicted standard deviations, degrees (None if unavailable)."""
        a, b = self.predicted_std_deg
        return None if a is None or b is None else max(a, b)

    def failures(self, target_deg: float) -> tuple[str, ...]:
        """Which requirements fail, in words."""
        out = []
        if not self.unique:
            counts = {v: self.verdicts.count(v) for v in dict.fromkeys(self.verdicts) if v != UNIQUE}
            out.append(
                "verdict not unique for "
                + ", ".join(f"{c} of {len(self.verdicts)} mountings ({v})" for v, c in counts.items())
            )
        if not self.rest_ok:
            least = float(self.rest_s.min())
            out.append(f"too little rest to remove the gyroscope bias (least detected {least:.1f} s)")
        worst = self.worst_std_deg
        if worst is None:
            out.append("no Cramer-Rao bound (not identifiable for some mounting)")
        elif worst > target_deg:
            out.append(f"predicted std {worst:.3g} deg above the target {target_deg:g} deg")
        return tuple(out)


@dataclasses.dataclass(frozen=True, eq=False)
class Candidate:
    """One row of the designer's table: a structure with its parameters and its prediction.

    Attributes
    ----------
    structure : str
        A key of :data:`STRUCTURES` (or ``"pruned"`` for a winner with a step removed).
    amplitude_deg : float or None
        Swing amplitude, degrees (None for ``static_poses``).
    level : int
        Repetitions of the swings (sequential), pairs of swings (planar) or hold time in units of
        2 s (static poses).
    rests : str
        Rest layout: ``"none"``, ``"leading"``, ``"trailing"`` or ``"both"``.
    rest_s : float
        Duration of each rest, s.
    duration_s : float
        Length of the protocol, s.
    prediction : Prediction or None
        None when the candidate was not predicted (``note`` says why).
    feasible : bool
    note : str
    protocol : Protocol or None
    """

    structure: str
    amplitude_deg: float | None
    level: int
    rests: str
    rest_s: float
    duration_s: float
    prediction: Prediction | None
    feasible: bool
    note: str
    protocol: Protocol | None

    def row(self) -> str:
        """One line of the table."""
        amp = "-" if self.amplitude_deg is None else f"{self.amplitude_deg:g}"
        if self.prediction is None:
            std, unique = "-", "-"
        else:
            a, b = self.prediction.predicted_std_deg
            std = "n/a" if a is None or b is None else f"{a:.3g}/{b:.3g}"
            unique = f"{self.prediction.verdicts.count(UNIQUE)}/{len(self.prediction.verdicts)}"
        rest = self.rests if self.rests in ("none", "-") else f"{self.rests} {self.rest_s:g} s"
        return (
            f"{self.structure:<13} {amp:>5} {self.level:>5}  {rest:<15} {self.duration_s:>7.1f}  {std:>15}  "
            f"{unique:>6}  {'yes' if self.feasible else 'no':<4} {self.note}"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        pred, p = self.prediction, self.protocol
        return {
            "structure": self.structure,
            "amplitude_deg": self.amplitude_deg,
            "level": self.level,
            "rests": self.rests,
            "rest_s": self.rest_s,
            "duration_s": self.duration_s,
            "predicted_std_deg": None if pred is None else list(pred.predicted_std_deg),
            "unique_mountings": None if pred is None else pred.verdicts.count(UNIQUE),
            "rest_ok": None if pred is None else pred.rest_ok,
            "feasible": self.feasible,
            "note": self.note,
            "steps": None if p is None else [step.label(p.names) for step in p.primitives],
        }


@dataclasses.dataclass(frozen=True, eq=False)
class RemovalCheck:
    """What happens when one step is left out of a protocol.

    Attributes
    ----------
    index : int
        Position of the step (0-based).
    step : str
        Its label.
    breaks : bool
        True if the protocol without it fails a requirement.
    reasons : tuple of str
        The failing requirements.
    prediction : Prediction or None
        The prediction without the step (None when nothing would be left).
    """

    index: int
    step: str
    breaks: bool
    reasons: tuple[str, ...]
    prediction: Prediction | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        pred = self.prediction
        return {
            "index": self.index,
            "step": self.step,
            "breaks": self.breaks,
            "reasons": list(self.reasons),
            "predicted_std_deg": None if pred is None else list(pred.predicted_std_deg),
            "unique_mountings": None if pred is None else pred.verdicts.count(UNIQUE),
            "least_rest_s": None if pred is None else float(pred.rest_s.min()),
        }


@dataclasses.dataclass(frozen=True, eq=False)
class Proposal:
    """The designer's answer.

    Attributes
    ----------
    protocol : Protocol
        The shortest protocol found that meets every requirement, or (``feasible=False``) the best
        achievable one.
    feasible : bool
        Whether ``protocol`` meets the target with a unique verdict and enough rest for every mounting.
    predicted_std_deg : (float or None, float or None)
        Worst-case (or ``quantile``) Cramer-Rao standard deviation of j1 and j2 over the mountings,
        degrees.
    verdicts : tuple of str
        The verdict for each mounting.
    candidates : tuple of Candidate
        Every structure and level tried, in order, with duration and predicted accuracy.
    message : str
        The answer in one or two sentences.
    settings : DesignSettings
    structure : str
        The winning structure.
    minimality : tuple of RemovalCheck
        For each step of ``protocol``: what breaks without it (empty when infeasible).
    wall_time_s : float
    n_predictions : int
        Protocols predicted (each simulated and solved for every mounting).
    """

    protocol: Protocol
    feasible: bool
    predicted_std_deg: tuple[float | None, float | None]
    verdicts: tuple[str, ...]
    candidates: tuple[Candidate, ...]
    message: str
    settings: DesignSettings
    structure: str
    minimality: tuple[RemovalCheck, ...]
    wall_time_s: float
    n_predictions: int

    @property
    def minimal(self) -> bool | None:
        """Removing any step breaks a requirement (None when not checked)."""
        return all(c.breaks for c in self.minimality) if self.minimality else None

    def summary(self) -> str:
        """The answer, the steps, the minimality checks and the table of candidates."""
        s = self.settings
        p = self.protocol
        over = "worst case" if s.quantile is None else f"{100 * s.quantile:g} % quantile"
        a, b = self.predicted_std_deg
        std = "n/a" if a is None or b is None else f"j1 {a:.3g} deg, j2 {b:.3g} deg"
        lines = [
            f"Proposed protocol ({p.duration_s:.1f} s, {self.structure}): "
            + ("meets the target" if self.feasible else "does NOT meet the target"),
            f"  {self.message}",
            f"  predicted Cramer-Rao std ({over} over {s.n_mountings} mountings): {std}; target "
            f"{s.target_deg:g} deg; verdict unique for {self.verdicts.count(UNIQUE)} of {len(self.verdicts)} "
            "mountings",
            "  steps:",
        ]
        for k, (step, (t0, t1)) in enumerate(zip(p.primitives, p.step_times_s(), strict=True), start=1):
            lines.append(f"    {k}. {step.label(p.names)} ({t1 - t0:.2f} s)")
        if self.minimality:
            lines.append("  minimality (each step left out in turn):")
            for c in self.minimality:
                why = "; ".join(c.reasons) if c.reasons else "still meets every requirement"
                lines.append(f"    without step {c.index + 1} ({c.step}): {why}")
        lines.append("  candidates:")
        lines.append(
            f"    {'structure':<13} {'amp':>5} {'level':>5}  {'rests':<15} {'dur (s)':>7}  "
            f"{'std j1/j2 (deg)':>15}  {'unique':>6}  {'ok':<4} note"
        )
        lines.extend("    " + c.row() for c in self.candidates)
        lines.append(f"  {self.n_predictions} predictions in {self.wall_time_s:.1f} s")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        return {
            "protocol": self.protocol.to_dict(),
            "feasible": self.feasible,
            "predicted_std_deg": list(self.predicted_std_deg),
            "verdicts": list(self.verdicts),
            "message": self.message,
            "structure": self.structure,
            "minimal": self.minimal,
            "minimality": [c.to_dict() for c in self.minimality],
            "candidates": [c.to_dict() for c in self.candidates],
            "settings": self.settings.to_dict(),
            "wall_time_s": self.wall_time_s,
            "n_predictions": self.n_predictions,
        }


# ------------------------------------------------------------------------------------------------
# building candidate protocols


def _informative(
    structure: str, level: int, amplitude_deg: float | None, tilt: bool = True
) -> tuple[Primitive, ...]:
    """The informative steps of a structure at a level (before fitting to the limits).

    ``tilt=False`` leaves out the :class:`AxisTilt` (the start pose already tilts the hinge).
    """
    tilted = (AxisTilt(TILT_DEG),) if tilt else ()
    if structure == "sequential":
        return (
            SequentialRotation(moving_segment=1, amplitude_deg=amplitude_deg, repetitions=level),
            SequentialRotation(moving_segment=2, amplitude_deg=amplitude_deg, repetitions=level),
            *tilted,
        )
    if structure == "planar":
        return (SimultaneousPlanar(amplitude_deg=amplitude_deg, repetitions=2 * level), *tilted)
    if structure == "static_poses":
        return (StaticPoses(n_poses=6, seconds_per_move=1.0, hold_s=2.0 * level),)
    raise OptionsError(f"unknown structure {structure!r}; valid: {', '.join(STRUCTURES)}")


def _with_rests(steps: tuple[Primitive, ...], layout: str, rest_s: float) -> tuple[Primitive, ...]:
    lead = (Rest(rest_s),) if layout in ("leading", "both") else ()
    trail = (Rest(rest_s),) if layout in ("trailing", "both") else ()
    return lead + steps + trail


def _rest_total(layout: str, rest_s: float) -> float:
    return {"none": 0.0, "leading": rest_s, "trailing": rest_s, "both": 2.0 * rest_s}[layout]


class _Predictor:
    """Predicts protocols over the design mountings (cached by protocol)."""

    def __init__(self, settings: DesignSettings, limits: Limits, pool: TrialPool) -> None:
        self.settings = settings
        self.limits = limits
        self.pool = pool
        self.options = pool.options
        children = np.random.SeedSequence([DESIGN_STREAM, settings.seed]).spawn(settings.n_mountings)
        self.draws = [draw_trial(c, limits.lever_arm_m, vary_lever_arm=False) for c in children]
        self.tilt = abs(settings.start.inclination_deg) < MIN_TILT_DEG
        detector_min = self.options.rest_detection.min_rest_s
        self.rest_needed = 0.0 if settings.min_rest_s <= 0.0 else max(settings.min_rest_s, detector_min)
        self._cache: dict[str, Prediction] = {}
        self.count = 0

    def protocol(self, steps: tuple[Primitive, ...], description: str = "") -> Protocol:
        s = self.settings
        return Protocol.fitted(
            steps,
            limits=self.limits,
            start=s.start,
            allow_shrink=True,
            names=s.joint,
            name="designed",
            description=description,
        )

    def detected_rest_s(self, protocol: Protocol) -> float:
        """Least rest the estimator's detector finds over the mountings, s (simulation only, no solve)."""
        rest_opts = self.options.rest_detection
        least = math.inf
        for draw in self.draws:
            sim = simulate(
                protocol.to_motion(seed=draw.seed),
                mounting1=draw.mounting1,
                mounting2=draw.mounting2,
                sensor=self.settings.sensor,
                seed=draw.seed,
            )
            least = min(least, float(detect_rest(sim.trial, rest_opts).sum() / sim.trial.sampling_rate_hz))
            if least < self.rest_needed:
                break
        return least

    def predict(self, protocol: Protocol | Motion) -> Prediction:
        key = protocol.to_json(indent=None) if isinstance(protocol, Protocol) else f"motion {id(protocol)}"
        if key in self._cache:
            return self._cache[key]
        outcomes = self.pool.run([(protocol, d) for d in self.draws])
        self.count += 1
        s = self.settings
        std = np.array([o.std_deg for o in outcomes], dtype=np.float64)
        per_axis: list[float | None] = []
        for axis in range(2):
            column = std[:, axis]
            if not np.all(np.isfinite(column)):
                per_axis.append(None)
            elif s.quantile is None:
                per_axis.append(float(column.max()))
            else:
                per_axis.append(float(np.quantile(column, s.quantile)))
        rest = np.array([o.rest_s for o in outcomes], dtype=np.float64)
        removed = np.array([o.bias_removed for o in outcomes], dtype=bool)
        verdicts = tuple(o.verdict for o in outcomes)
        rest_ok = self.rest_needed == 0.0 or bool(np.all(removed & (rest >= self.rest_needed)))
        accurate = all(v is not None and v <= s.target_deg for v in per_axis)
        prediction = Prediction(
            std_deg=std,
            verdicts=verdicts,
            rest_s=rest,
            bias_removed=removed,
            predicted_std_deg=(per_axis[0], per_axis[1]),
            unique=all(v == UNIQUE for v in verdicts),
            rest_ok=rest_ok,
            accurate=accurate,
        )
        logger.debug("predicted %r: %s", protocol.name, prediction.predicted_std_deg)
        self._cache[key] = prediction
        return prediction


# ------------------------------------------------------------------------------------------------
# the search


class _Search:
    def __init__(self, predictor: _Predictor) -> None:
        self.pred = predictor
        self.settings = predictor.settings
        self.rows: list[Candidate] = []
        self.best: Candidate | None = None

    # -- helpers ----------------------------------------------------------------------------------
    def _steps(self, structure: str, level: int, amplitude: float | None, layout: str, rest: float):
        return _with_rests(_informative(structure, level, amplitude, self.pred.tilt), layout, rest)

    def _build(
        self, structure: str, level: int, amplitude: float | None, layout: str, rest: float
    ) -> Protocol:
        description = f"designed ({structure}): {STRUCTURES[structure]}"
        return self.pred.protocol(self._steps(structure, level, amplitude, layout, rest), description)

    def _record(self, structure, amplitude, level, layout, rest, protocol, prediction, note="") -> Candidate:
        feasible = prediction is not None and prediction.feasible
        row = Candidate(
            structure, amplitude, level, layout, rest, protocol.duration_s, prediction, feasible, note,
            protocol,
        )  # fmt: skip
        self.rows.append(row)
        if feasible and (self.best is None or row.duration_s < self.best.duration_s):
            self.best = row
        return row

    def _rest_plan(self, structure: str, amplitude: float | None) -> tuple[str, float]:
        """Shortest rest layout with which the detector finds the required rest for every mounting."""
        if self.pred.rest_needed == 0.0:
            return "none", 0.0
        best: tuple[str, float, float] | None = None
        for layout in REST_LAYOUTS:
            for rest in (0.0,) if layout == "none" else REST_LADDER_S:
                total = _rest_total(layout, rest)
                if best is not None and total >= best[2]:
                    break
                protocol = self._build(structure, 1, amplitude, layout, rest)
                if self.pred.detected_rest_s(protocol) >= self.pred.rest_needed:
                    best = (layout, rest, total)
                    break
        if best is None:
            return "both", REST_LADDER_S[-1]
        return best[0], best[1]

    def _max_level(self, structure: str, amplitude: float | None, layout: str, rest: float) -> int:
        """Largest level within ``max_duration_s`` and the primitives' limits."""
        cap = MAX_LEVEL[structure]
        budget = self.settings.max_duration_s
        d1 = self._build(structure, 1, amplitude, layout, rest).duration_s
        if cap == 1 or d1 > budget:
            return 1
        slope = self._build(structure, 2, amplitude, layout, rest).duration_s - d1
        level = cap if slope <= 0 else int(min(cap, max(1, math.floor((budget - d1) / slope) + 1)))
        while level > 1 and self._build(structure, level, amplitude, layout, rest).duration_s > budget:
            level -= 1
        return level

    # -- one structure at one amplitude -----------------------------------------------------------
    def explore(self, structure: str, amplitude: float | None) -> None:
        s = self.settings
        bare = self.pred.protocol(_informative(structure, 1, amplitude, self.pred.tilt))
        lower = bare.duration_s + (REST_LADDER_S[0] if self.pred.rest_needed > 0 else 0.0)
        if self.best is not None and lower >= self.best.duration_s:
            note = "skipped: cannot be shorter than the best"
            self._record(structure, amplitude, 1, "-", 0.0, bare, None, note)
            return
        if lower > s.max_duration_s:
            self._record(structure, amplitude, 1, "-", 0.0, bare, None, "skipped: longer than max_duration_s")
            return
        layout, rest = self._rest_plan(structure, amplitude)

        def run(level: int, note: str) -> Prediction:
            protocol = self._build(structure, level, amplitude, layout, rest)
            prediction = self.pred.predict(protocol)
            self._record(structure, amplitude, level, layout, rest, protocol, prediction, note)
            return prediction

        first = run(1, "")
        if first.feasible or not _accuracy_limited(first):
            return
        durations: dict[int, float] = {}

        def duration(level: int) -> float:
            if level not in durations:
                durations[level] = self._build(structure, level, amplitude, layout, rest).duration_s
            return durations[level]

        top_level = self._max_level(structure, amplitude, layout, rest)
        stds = {1: first.worst_std_deg}
        lo, hi = 1, None
        for _ in range(MAX_LEVEL_STEPS):
            top = top_level if hi is None else hi - 1
            if self.best is not None:
                top = _last_below(duration, lo, top, self.best.duration_s)
            # the standard deviation cannot fall faster than 1 / level: no level below this can do
            optimistic = max(lo + 1, math.ceil(lo * stds[lo] / s.target_deg))  # type: ignore[operator]
            if optimistic > top:
                if self.best is None and hi is None and top > lo:
                    # out of reach: the longest admissible level tells the best achievable accuracy
                    stds[top] = run(top, "longest within max_duration_s").worst_std_deg
                break
            guess = min(max(optimistic, _level_guess(stds, lo, hi, s.target_deg)), top)
            prediction = run(guess, "level search")
            stds[guess] = prediction.worst_std_deg
            if prediction.feasible:
                hi = guess
            elif _accuracy_limited(prediction):
                lo = guess
            else:
                break

    # -- removing steps -----------------------------------------------------------------------------
    def minimise(self, protocol: Protocol, prediction: Prediction) -> tuple[Protocol, Prediction, tuple]:
        """Drop steps whose removal keeps every requirement (longest first), then record the checks."""
        while True:
            steps = protocol.primitives
            order = sorted(range(len(steps)), key=lambda k: -steps[k].duration_s)
            checks: dict[int, RemovalCheck] = {}
            for k in order:
                check = _removal_check(self.pred, protocol, k)
                checks[k] = check
                if not check.breaks and check.prediction is not None:
                    reduced = _without(self.pred, protocol, k)
                    self.rows.append(
                        Candidate(
                            "pruned", None, 0, "-", 0.0, reduced.duration_s, check.prediction, True,
                            f"step {k + 1} ({check.step}) removed", reduced,
                        )
                    )  # fmt: skip
                    protocol, prediction = reduced, check.prediction
                    break
            else:
                return protocol, prediction, tuple(checks[k] for k in range(len(steps)))


def _accuracy_limited(prediction: Prediction) -> bool:
    """Unique with enough rest, only the accuracy short: more of the same motion helps."""
    return prediction.unique and prediction.rest_ok and prediction.worst_std_deg is not None


def _last_below(duration: Any, lo: int, top: int, limit_s: float) -> int:
    """Largest level in ``[lo, top]`` shorter than ``limit_s`` (``lo`` if none): durations increase."""
    if top <= lo or duration(top) < limit_s:
        return max(lo, top)
    low, high = lo, top  # duration(high) >= limit
    while high - low > 1:
        mid = (low + high) // 2
        if duration(mid) < limit_s:
            low = mid
        else:
            high = mid
    return low


def _level_guess(stds: dict[int, float | None], lo: int, hi: int | None, target_deg: float) -> int:
    """Next level: the power law ``std ~ level^-p`` through two known levels (``p = 0.5`` from one)."""
    s_lo = stds[lo]
    others = [k for k, v in stds.items() if k != lo and v is not None and v > 0]
    if hi is not None and stds.get(hi):
        other = hi
    elif others:
        other = max(others)
    else:
        exponent = FIRST_EXPONENT
        return math.ceil(lo * (s_lo / target_deg) ** (1.0 / exponent) * LEVEL_MARGIN)  # type: ignore[operator]
    exponent = math.log(s_lo / stds[other]) / math.log(other / lo)  # type: ignore[operator]
    exponent = min(1.0, max(0.3, exponent))
    return math.ceil(lo * (s_lo / target_deg) ** (1.0 / exponent))  # type: ignore[operator]


def _without(predictor: _Predictor, protocol: Protocol, index: int) -> Protocol:
    steps = protocol.primitives[:index] + protocol.primitives[index + 1 :]
    return predictor.protocol(steps, protocol.description)


def _removal_check(predictor: _Predictor, protocol: Protocol, index: int) -> RemovalCheck:
    label = protocol.primitives[index].label(protocol.names)
    if len(protocol.primitives) == 1:
        return RemovalCheck(index, label, True, ("nothing would be left",), None)
    prediction = predictor.predict(_without(predictor, protocol, index))
    reasons = prediction.failures(predictor.settings.target_deg)
    return RemovalCheck(index, label, bool(reasons), reasons, prediction)


# ------------------------------------------------------------------------------------------------
# validation


def _real(name: str, value: Any, *, low: float, strict: bool = True) -> float:
    bad = isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value)
    if bad or (value <= low if strict else value < low):
        raise OptionsError(f"{name} must be a finite number {'>' if strict else '>='} {low:g}; got {value!r}")
    return float(value)


def _integer(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise OptionsError(f"{name} must be an integer >= {low}; got {value!r}")
    return int(value)


def _instance(name: str, value: Any, cls: type) -> Any:
    if not isinstance(value, cls):
        raise OptionsError(f"{name} must be a {cls.__name__}; got {type(value).__name__}")
    return value


def _settings(
    target_deg: Any,
    noise: Any,
    joint: Any,
    quantile: Any,
    n_mountings: Any,
    sensor: Any,
    seed: Any,
    max_duration_s: Any,
    min_rest_s: Any,
    start: Any,
) -> DesignSettings:
    noise = _instance("noise", NoiseModel() if noise is None else noise, NoiseModel)
    if quantile is not None:
        quantile = _real("quantile", quantile, low=0.0)
        if quantile > 1.0:
            raise OptionsError(f"quantile must be None or in (0, 1]; got {quantile!r}")
    return DesignSettings(
        target_deg=_real("target_deg", target_deg, low=0.0),
        quantile=quantile,
        n_mountings=_integer("n_mountings", n_mountings, 1),
        seed=_integer("seed", seed, 0),
        noise=noise,
        sensor=_instance("sensor", default_sensor(noise) if sensor is None else sensor, SensorModel),
        min_rest_s=_real("min_rest_s", min_rest_s, low=0.0, strict=False),
        max_duration_s=_real("max_duration_s", max_duration_s, low=0.0),
        start=_instance("start", Pose() if start is None else start, Pose),
        joint=_instance("joint", JointNames() if joint is None else joint, JointNames),
    )


# ------------------------------------------------------------------------------------------------
# public functions


def propose(
    target_deg: float = 1.0,
    limits: Limits = Limits(),  # noqa: B008 - frozen, immutable default
    noise: NoiseModel | None = None,
    joint: JointNames | None = None,
    *,
    quantile: float | None = None,
    n_mountings: int = 8,
    sensor: SensorModel | None = None,
    seed: int = 0,
    max_duration_s: float = 300.0,
    min_rest_s: float = 1.5,
    start: Pose | None = None,
    n_jobs: int | None = 1,
) -> Proposal:
    """Find the shortest protocol that identifies the hinge axes uniquely to ``target_deg``.

    Parameters
    ----------
    target_deg : float, default 1.0
        Largest admissible Cramer-Rao standard deviation of each axis, degrees (a 1-sigma bound; the
        95th percentile of the angle error is about 1.7-2 times the standard deviation).
    limits : Limits, default Limits()
        Rate (rad/s) and acceleration (m/s^2 at ``lever_arm_m``) bounds of every step.
    noise : NoiseModel, optional
        Noise levels of the simulated sensors and the estimator's noise model; ``NoiseModel()``.
    joint : JointNames, optional
        Words for the instructions.
    quantile : float, optional
        Judge the ``quantile`` (in (0, 1], e.g. 0.95) of the standard deviation over the mountings
        instead of the worst case. The verdict must be unique for every mounting either way.
    n_mountings : int, default 8
        Random sensor mountings per prediction (drawn from ``seed``, lever arms ``limits.lever_arm_m``).
    sensor : SensorModel, optional
        Sensor errors of the predictions; default ``SensorModel.typical_mems()`` (gyroscope biases of
        0.02 rad/s std) with the noise levels of ``noise``. The Cramer-Rao bound needs noisy data (at the
        gyroscope constraint's kink the information comes from the noise-induced curvature), so every
        prediction is a seeded noisy simulation.
    seed : int, default 0
        Seed of the mountings, biases and noise of the predictions.
    max_duration_s : float, default 300
        Longest protocol considered, s.
    min_rest_s : float, default 1.5
        Least rest, s, the estimator must detect in every predicted recording (its detector needs 1 s
        to remove the gyroscope bias, which the Cramer-Rao bound leaves out; the margin absorbs a
        restless subject). 0 drops the requirement (for bias-free sensors).
    start : Pose, optional
        Start pose of the protocol (default ``Pose()``: hinge horizontal, joint bent 90 deg).
    n_jobs : int, optional, default 1
        Worker processes for the predictions; None means ``os.cpu_count()``.

    Returns
    -------
    Proposal
        ``feasible=False`` with the best achievable protocol and accuracy when the target cannot be
        met within the limits and ``max_duration_s``.

    Raises
    ------
    OptionsError
        For an invalid argument (the message names it).

    Notes
    -----
    The search is discrete over structures, amplitudes and rest layouts and 1-D over the level (see
    the module docstring). No gradient-based optimisation is used: the prediction is a simulation
    plus the estimator's own bound and verdict (not a smooth function of the parameters), the levels
    are integers, and the ``1 / sqrt(level)`` law makes the 1-D search converge in a few predictions.

    Examples
    --------
    >>> proposal = propose(1.0, n_mountings=2)
    >>> proposal.feasible, proposal.protocol.duration_s < 60.0
    (True, True)
    """
    started = time.perf_counter()
    settings = _settings(
        target_deg, noise, joint, quantile, n_mountings, sensor, seed, max_duration_s, min_rest_s, start
    )
    limits = _instance("limits", limits, Limits)
    workers = min(resolve_jobs(n_jobs), settings.n_mountings)
    options = EstimationOptions(noise=settings.noise)
    with TrialPool(options, settings.sensor, workers) as pool:
        predictor = _Predictor(settings, limits, pool)
        search = _Search(predictor)
        variants = [(name, a) for name in ("planar", "sequential") for a in AMPLITUDES_DEG]
        variants.append(("static_poses", None))
        bare = {
            v: predictor.protocol(_informative(v[0], 1, v[1], predictor.tilt)).duration_s for v in variants
        }
        for variant in sorted(variants, key=lambda v: bare[v]):
            search.explore(*variant)
        if search.best is not None:
            best = search.best
            protocol, prediction, checks = search.minimise(best.protocol, best.prediction)  # type: ignore[arg-type]
            structure, feasible = best.structure, True
        else:
            best = _best_achievable(search.rows)
            protocol, prediction, checks = best.protocol, best.prediction, ()
            structure, feasible = best.structure, False
        count = predictor.count
    message = _message(settings, limits, options, protocol, prediction, feasible, structure)
    logger.info("design: %s", message)
    return Proposal(
        protocol=protocol,  # type: ignore[arg-type]
        feasible=feasible,
        predicted_std_deg=prediction.predicted_std_deg,  # type: ignore[union-attr]
        verdicts=prediction.verdicts,  # type: ignore[union-attr]
        candidates=tuple(search.rows),
        message=message,
        settings=settings,
        structure=structure,
        minimality=checks,
        wall_time_s=time.perf_counter() - started,
        n_predictions=count,
    )


def _best_achievable(rows: list[Candidate]) -> Candidate:
    """The most accurate unique candidate (else the shortest predicted one)."""
    predicted = [r for r in rows if r.prediction is not None]
    if not predicted:
        raise OptionsError("no candidate protocol fits into max_duration_s; increase it or relax the limits")
    good = [r for r in predicted if _accuracy_limited(r.prediction)]  # type: ignore[arg-type]
    if good:
        return min(good, key=lambda r: (r.prediction.worst_std_deg, r.duration_s))  # type: ignore[union-attr]
    return min(predicted, key=lambda r: r.duration_s)


def _message(
    settings: DesignSettings,
    limits: Limits,
    options: EstimationOptions,
    protocol: Protocol,
    prediction: Prediction,
    feasible: bool,
    structure: str,
) -> str:
    over = "worst case" if settings.quantile is None else f"{100 * settings.quantile:g} % quantile"
    where = f"over {settings.n_mountings} random mountings"
    a, b = prediction.predicted_std_deg
    if feasible:
        return (
            f"the shortest protocol found ({structure}, {protocol.duration_s:.1f} s) identifies the axes "
            f"uniquely for every mounting with a predicted Cramer-Rao std ({over} {where}) of j1 {a:.3g} "
            f"deg and j2 {b:.3g} deg, within the target of {settings.target_deg:g} deg"
        )
    bounds = (
        f"the limits (rate {limits.max_rate_rad_s:g} rad/s, acceleration {limits.max_acc_m_s2:g} m/s^2 at "
        f"{limits.lever_arm_m:g} m) and max_duration_s={settings.max_duration_s:g} s"
    )
    if prediction.worst_std_deg is not None and prediction.unique and prediction.rest_ok:
        return (
            f"the target of {settings.target_deg:g} deg cannot be met within {bounds}: the best achievable "
            f"predicted std ({over} {where}) is {prediction.worst_std_deg:.3g} deg (j1 {a:.3g}, j2 {b:.3g} "
            f"deg) with the {protocol.duration_s:.1f} s {structure} protocol returned"
        )
    text = (
        f"no candidate protocol identifies the axes uniquely within {bounds} "
        f"({'; '.join(prediction.failures(settings.target_deg))} for the {protocol.duration_s:.1f} s "
        f"{structure} protocol returned)"
    )
    least_rate = options.min_relative_rate_rad_s
    if FIT_MARGIN * limits.max_rate_rad_s < least_rate:
        text += (
            f"; the rate limit {limits.max_rate_rad_s:g} rad/s keeps the joint below the estimator's least "
            f"relative rate of {least_rate:g} rad/s (EstimationOptions.min_relative_rate_rad_s, THEORY R1)"
        )
    return text


def predict(
    protocol: Protocol | Motion,
    target_deg: float = 1.0,
    noise: NoiseModel | None = None,
    *,
    quantile: float | None = None,
    n_mountings: int = 8,
    sensor: SensorModel | None = None,
    seed: int = 0,
    min_rest_s: float = 1.5,
    n_jobs: int | None = 1,
) -> Prediction:
    """Predict a protocol exactly as :func:`propose` judges its candidates.

    Parameters
    ----------
    protocol : Protocol or Motion
        A protocol (its mountings at ``protocol.limits.lever_arm_m``) or a motion such as the paper's
        (:func:`design.motions.make_motion`; mountings at 0.15 m).
    target_deg, noise, quantile, n_mountings, sensor, seed, min_rest_s, n_jobs
        As for :func:`propose` (same seed: same mountings, biases and noise).

    Returns
    -------
    Prediction
    """
    if not isinstance(protocol, (Protocol, Motion)):
        raise OptionsError(f"protocol must be a Protocol or a Motion; got {type(protocol).__name__}")
    settings = _settings(target_deg, noise, None, quantile, n_mountings, sensor, seed, 1.0, min_rest_s, None)
    limits = protocol.limits if isinstance(protocol, Protocol) else Limits(lever_arm_m=DEFAULT_LEVER_ARM_M)
    options = EstimationOptions(noise=settings.noise)
    with TrialPool(options, settings.sensor, min(resolve_jobs(n_jobs), settings.n_mountings)) as pool:
        return _Predictor(settings, limits, pool).predict(protocol)


def is_minimal(proposal: Proposal, *, n_jobs: int | None = 1) -> tuple[bool, tuple[RemovalCheck, ...]]:
    """Check afresh that leaving out any one step of a proposal breaks a requirement.

    Each step is removed in turn, the remaining steps re-fitted to the limits from the start pose
    and the protocol re-predicted with the proposal's settings (same mountings).

    Parameters
    ----------
    proposal : Proposal
    n_jobs : int, optional, default 1

    Returns
    -------
    minimal : bool
        True if every removal breaks uniqueness, the accuracy target or the rest requirement.
    details : tuple of RemovalCheck
        One per step.
    """
    proposal = _instance("proposal", proposal, Proposal)
    s = proposal.settings
    options = EstimationOptions(noise=s.noise)
    with TrialPool(options, s.sensor, min(resolve_jobs(n_jobs), s.n_mountings)) as pool:
        predictor = _Predictor(s, proposal.protocol.limits, pool)
        checks = tuple(
            _removal_check(predictor, proposal.protocol, k) for k in range(len(proposal.protocol.primitives))
        )
    return all(c.breaks for c in checks), checks
