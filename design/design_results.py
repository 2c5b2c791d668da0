"""The protocol designer's settings and answers: what a prediction, a candidate and a proposal hold.

:class:`DesignSettings` (how predictions are made and judged, checked by :func:`_settings`),
:class:`Prediction` (one protocol over the design mountings), :class:`Candidate` (one row of the
designer's table), :class:`RemovalCheck` (one step left out) and :class:`Proposal` (the answer of
:func:`design.designer.propose`), each with ``to_dict()`` for JSON.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any

import numpy as np

from design.evaluation import default_sensor
from design.mounting import MOUNT_PRESETS, MountModel, mount_phrase, resolve_mounts
from design.primitives import JointNames, Pose
from design.protocol import Protocol
from design.simulator import SensorModel
from estimation import NoiseModel
from estimation.exceptions import OptionsError
from estimation.verdict import UNIQUE

__all__ = ["Candidate", "DesignSettings", "Prediction", "Proposal", "RemovalCheck"]


# ------------------------------------------------------------------------------------------------
# settings and results


@dataclasses.dataclass(frozen=True)
class DesignSettings:
    """How predictions are made and judged (see :func:`propose` for the meaning of each field).

    :func:`~design.designer.propose` and :func:`~design.designer.predict` build it from their
    arguments and check them (the class itself does not); :attr:`Proposal.settings` records it.

    Parameters
    ----------
    target_deg : float, default 1.0
        Largest admissible predicted standard deviation of each axis, degrees (a 1-sigma bound).
    quantile : float or None, default None
        Judge this quantile (in (0, 1]) of the standard deviation over the mountings; None: the
        worst case.
    n_mountings : int, default 8
        Random sensor mountings per prediction.
    seed : int, default 0
        Seed of the mountings, biases and noise of the predictions.
    noise : NoiseModel, default NoiseModel()
        The estimator's noise model (and the simulated sensors' white-noise levels).
    sensor : SensorModel, default default_sensor()
        Sensor errors of the simulated recordings: ``SensorModel.typical_mems()`` with the noise
        levels of ``NoiseModel()`` (rad/s, m/s^2).
    min_rest_s : float, default 1.5
        Least rest the estimator must detect in every predicted recording, s; 0 drops the requirement.
    max_duration_s : float, default 300
        Longest protocol considered, s.
    start : Pose, default Pose()
        Start pose of the protocol (degrees; hinge horizontal, joint bent 90 deg).
    joint : JointNames, default JointNames()
        Words for the instructions.
    mounts : tuple of 2 MountModel, default both rigid
        How IMU 1 and IMU 2 are attached (:mod:`design.mounting`).
    """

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
    mounts: tuple[MountModel, MountModel] = (MOUNT_PRESETS["rigid"], MOUNT_PRESETS["rigid"])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (each mount as :meth:`design.mounting.MountModel.to_dict`)."""
        out = dataclasses.asdict(self)
        out["mounts"] = [m.to_dict() for m in self.mounts]
        return out

    @property
    def rigid(self) -> bool:
        """Both sensors rigidly mounted (no wobble, no translation)."""
        return all(m.is_rigid for m in self.mounts)

    @property
    def mount_words(self) -> str:
        """``""`` for rigid mounts, else ``" with the IMUs on skin mounts"`` (each named if they differ)."""
        if self.rigid:
            return ""
        return " with " + (mount_phrase((self.mounts[0].name, self.mounts[1].name)) or "soft mounts")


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
        """Which requirements fail, in words.

        Parameters
        ----------
        target_deg : float
            The accuracy target the predicted standard deviations are compared with, degrees.

        Returns
        -------
        tuple of str
            One phrase per failed requirement (verdict not unique, too little rest, no bound or a
            bound above ``target_deg``); empty when all hold.
        """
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
        A key of :data:`design.designer.STRUCTURES` (or ``"pruned"`` for a winner with a step removed).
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
            f"  predicted {'Cramer-Rao' if s.rigid else 'Cramer-Rao and axis-wander'} std ({over} over "
            f"{s.n_mountings} mountings{s.mount_words}): {std}; target {s.target_deg:g} deg; verdict unique "
            f"for {self.verdicts.count(UNIQUE)} of {len(self.verdicts)} mountings",
        ]
        if not s.rigid:
            lines.append(
                "  (on soft mounts the std leaves out the part of the mounts' deflection that stays constant "
                "over a recording; on short protocols the Monte Carlo errors against the nominal mount can "
                "be about twice as large)"
            )
        lines.append("  steps:")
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
    mount: Any = "rigid",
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
        mounts=resolve_mounts(mount),
    )
