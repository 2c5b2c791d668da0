"""The designer's search: rest layout and level of each structure, and the pruning of the winner.

:class:`_Search` explores one structure at one swing amplitude: the shortest rest layout with which
the detector finds the required rest, then a 1-D search over the level that extrapolates with
``std ~ level^-p`` and bisects (:func:`_level_guess`, :func:`_last_below`); :meth:`_Search.minimise`
drops steps of the winner whose removal keeps every requirement (:func:`_removal_check`).
"""

from __future__ import annotations

import logging
import math
from typing import Any

from design.design_prediction import STRUCTURES, _informative, _Predictor, _rest_total, _with_rests
from design.design_results import Candidate, Prediction, RemovalCheck
from design.protocol import Protocol

__all__ = ["FIRST_EXPONENT", "LEVEL_MARGIN", "MAX_LEVEL", "MAX_LEVEL_STEPS", "REST_LADDER_S", "REST_LAYOUTS"]

logger = logging.getLogger("design.designer")

#: ``extra`` of the INFO records that tell the progress (the command line shows them by default).
_PROGRESS = {"progress": True}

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
        if prediction is not None:
            _log_candidate(len(self.rows), row, self.settings.target_deg)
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
                logger.info("design: minimality: predicting the protocol without step %d of %d (%s) ...",
                            k + 1, len(steps), steps[k].label(protocol.names), extra=_PROGRESS)  # fmt: skip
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


def _log_candidate(number: int, row: Candidate, target_deg: float) -> None:
    """A progress record for a predicted candidate: what it is, its predicted std, what it misses."""
    prediction = row.prediction
    assert prediction is not None
    a, b = prediction.predicted_std_deg
    std = "n/a" if a is None or b is None else f"j1 {a:.3g} / j2 {b:.3g} deg"
    amplitude = "" if row.amplitude_deg is None else f" {row.amplitude_deg:g} deg"
    verdict = "ok" if row.feasible else f"not ok ({'; '.join(prediction.failures(target_deg))})"
    logger.info("design: candidate %d (%s%s, level %d, %.1f s): std %s, %s", number, row.structure,
                amplitude, row.level, row.duration_s, std, verdict, extra=_PROGRESS)  # fmt: skip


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
