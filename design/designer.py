"""The protocol designer: the shortest protocol that identifies the hinge axes to a target accuracy.

:func:`propose` searches a small set of candidate structures that docs/theory.md section 4 guarantees to be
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

import logging
import time

from design.design_prediction import (
    DESIGN_STREAM,
    MIN_TILT_DEG,
    STRUCTURES,
    TILT_DEG,
    _informative,
    _Predictor,
)
from design.design_results import (
    Candidate,
    DesignSettings,
    Prediction,
    Proposal,
    RemovalCheck,
    _instance,
    _settings,
)
from design.design_search import (
    FIRST_EXPONENT,
    LEVEL_MARGIN,
    MAX_LEVEL,
    MAX_LEVEL_STEPS,
    REST_LADDER_S,
    REST_LAYOUTS,
    _accuracy_limited,
    _removal_check,
    _Search,
)
from design.evaluation import TrialPool, resolve_jobs
from design.mounting import MountSpec
from design.primitives import FIT_MARGIN, JointNames, Limits, Pose
from design.protocol import Protocol
from design.simulator import DEFAULT_LEVER_ARM_M, SensorModel
from design.trajectory import Motion
from estimation import EstimationOptions, NoiseModel
from estimation.exceptions import OptionsError

__all__ = [
    "AMPLITUDES_DEG",
    "DESIGN_STREAM",
    "FIRST_EXPONENT",
    "LEVEL_MARGIN",
    "MAX_LEVEL",
    "MAX_LEVEL_STEPS",
    "MIN_TILT_DEG",
    "REST_LADDER_S",
    "REST_LAYOUTS",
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

#: Swing amplitudes tried for the rotations about the hinge, degrees. Smaller swings are hard to
#: perform with the other segment still and fall below the check's thresholds (0.3 rad/s for 1 s).
AMPLITUDES_DEG = (30.0, 45.0, 60.0, 90.0)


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
    mount: MountSpec | tuple[MountSpec, MountSpec] = "rigid",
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
    mount : str, MountModel or pair of them, default "rigid"
        How the sensors will be attached (:mod:`design.mounting`: ``"rigid"``, ``"foam"``, ``"skin"``, a
        :class:`~design.mounting.MountModel`, or one per IMU). On soft mounts the predictions simulate
        the mount's motion and the estimator's std includes the axis wander, which no protocol averages
        out: a target below it is reported as not achievable.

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
        target_deg, noise, joint, quantile, n_mountings, sensor, seed, max_duration_s, min_rest_s, start,
        mount,
    )  # fmt: skip
    limits = _instance("limits", limits, Limits)
    workers = min(resolve_jobs(n_jobs), settings.n_mountings)
    logger.info(
        "design: searching for the shortest protocol with a std within %g deg (%d mountings per "
        "prediction) ...", settings.target_deg, settings.n_mountings, extra={"progress": True},
    )  # fmt: skip
    options = EstimationOptions(noise=settings.noise)
    with TrialPool(options, settings.sensor, workers, settings.mounts) as pool:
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
    a, b = prediction.predicted_std_deg  # type: ignore[union-attr]
    logger.info(
        "design: %s: %s protocol of %.1f s, predicted std j1 %s / j2 %s deg (target %g deg), %d predictions",
        "found" if feasible else "target not reachable, best achievable", structure, protocol.duration_s,
        "n/a" if a is None else f"{a:.3g}", "n/a" if b is None else f"{b:.3g}", settings.target_deg, count,
        extra={"progress": True},
    )  # fmt: skip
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
    where = f"over {settings.n_mountings} random mountings{settings.mount_words}"
    kind = "Cramer-Rao std" if settings.rigid else "std (Cramer-Rao and axis wander)"
    a, b = prediction.predicted_std_deg
    if feasible:
        return (
            f"the shortest protocol found ({structure}, {protocol.duration_s:.1f} s) identifies the axes "
            f"uniquely for every mounting with a predicted {kind} ({over} {where}) of j1 {a:.3g} "
            f"deg and j2 {b:.3g} deg, within the target of {settings.target_deg:g} deg"
        )
    bounds = (
        f"the limits (rate {limits.max_rate_rad_s:g} rad/s, acceleration {limits.max_acc_m_s2:g} m/s^2 at "
        f"{limits.lever_arm_m:g} m) and max_duration_s={settings.max_duration_s:g} s"
    )
    if prediction.worst_std_deg is not None and prediction.unique and prediction.rest_ok:
        return (
            f"the target of {settings.target_deg:g} deg cannot be met within {bounds}: the best achievable "
            f"predicted {kind} ({over} {where}) is {prediction.worst_std_deg:.3g} deg (j1 {a:.3g}, j2 "
            f"{b:.3g} deg) with the {protocol.duration_s:.1f} s {structure} protocol returned"
            + (
                ""
                if settings.rigid
                else "; the axis wander of the mounts does not average out: mount the IMUs more rigidly"
            )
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
            f"relative rate of {least_rate:g} rad/s (EstimationOptions.min_relative_rate_rad_s; "
            "docs/theory.md, R1)"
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
    mount: MountSpec | tuple[MountSpec, MountSpec] = "rigid",
) -> Prediction:
    """Predict a protocol exactly as :func:`propose` judges its candidates.

    Parameters
    ----------
    protocol : Protocol or Motion
        A protocol (its mountings at ``protocol.limits.lever_arm_m``) or a motion such as the paper's
        (:func:`design.motions.make_motion`; mountings at 0.15 m).
    target_deg, noise, quantile, n_mountings, sensor, seed, min_rest_s, n_jobs, mount
        As for :func:`propose` (same seed: same mountings, biases and noise).

    Returns
    -------
    Prediction
    """
    if not isinstance(protocol, (Protocol, Motion)):
        raise OptionsError(f"protocol must be a Protocol or a Motion; got {type(protocol).__name__}")
    settings = _settings(
        target_deg, noise, None, quantile, n_mountings, sensor, seed, 1.0, min_rest_s, None, mount
    )
    limits = protocol.limits if isinstance(protocol, Protocol) else Limits(lever_arm_m=DEFAULT_LEVER_ARM_M)
    options = EstimationOptions(noise=settings.noise)
    workers = min(resolve_jobs(n_jobs), settings.n_mountings)
    with TrialPool(options, settings.sensor, workers, settings.mounts) as pool:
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
    with TrialPool(options, s.sensor, min(resolve_jobs(n_jobs), s.n_mountings), s.mounts) as pool:
        predictor = _Predictor(s, proposal.protocol.limits, pool)
        checks = tuple(
            _removal_check(predictor, proposal.protocol, k) for k in range(len(proposal.protocol.primitives))
        )
    return all(c.breaks for c in checks), checks
