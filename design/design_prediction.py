"""Candidate protocols of the designer and their prediction over the design mountings.

A candidate is a structure of :data:`STRUCTURES` at a level and swing amplitude, with a rest layout
(:func:`_informative`, :func:`_with_rests`); :class:`_Predictor` fits its steps to the limits and
predicts it: a seeded noisy simulation for each of the design mountings, solved by the estimator of
a :class:`design.evaluation.TrialPool`, judged against the settings (cached by protocol).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from design.design_results import DesignSettings, Prediction
from design.evaluation import TrialPool, draw_trial
from design.primitives import (
    AxisTilt,
    Limits,
    Primitive,
    Rest,
    SequentialRotation,
    SimultaneousPlanar,
    StaticPoses,
)
from design.protocol import Protocol
from design.simulator import simulate
from design.trajectory import Motion
from estimation.exceptions import OptionsError
from estimation.preprocessing import detect_rest
from estimation.verdict import UNIQUE

__all__ = ["DESIGN_STREAM", "MIN_TILT_DEG", "STRUCTURES", "TILT_DEG"]

# The designer's predictions log under the name of the public module that documents them.
logger = logging.getLogger("design.designer")

#: Candidate structures and what guarantees their uniqueness (docs/theory.md section 4).
STRUCTURES = {
    "sequential": "segment 1 alone, segment 2 alone, tilt the hinge (R3, sign pairing from the tilt)",
    "planar": "both segments at once with a varying rate ratio, tilt the hinge (R4, sign from the tilt)",
    "static_poses": "six clearly different held poses (R2)",
}

#: Inclination the hinge is tilted to for the sign pairing, degrees.
TILT_DEG = 45.0

#: A start pose whose hinge is inclined at least this much (degrees) needs no :class:`AxisTilt`: gravity
#: already has a component along the axis (the analysis asks for 20-30 deg).
MIN_TILT_DEG = 20.0

#: Tag mixed into the designer's seed sequence, so its mountings differ from :func:`design.evaluate`'s.
DESIGN_STREAM = 0x68696E67


# ------------------------------------------------------------------------------------------------
# building and predicting candidate protocols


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
                mount=self.settings.mounts,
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
