"""The estimate of a converged fit: verdict, standard deviations, reasons and checks.

:func:`assemble_estimate` turns the minimum :class:`estimation.HingeAxisProblem` found, and the
other sign pairing's, into the :class:`~estimation.result.AxisEstimate` it returns (docs/theory.md
section 4 for the verdict; docs/estimation.md for the cross-check, the fusion and the parts of the
standard deviations).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable

import numpy as np

from estimation.bias_sensitivity import bias_axis_std_deg, bias_sensitivity
from estimation.crosscheck import orientation_crosscheck
from estimation.crosscheck_result import CrossCheck
from estimation.exceptions import ConvergenceWarning, DataWarning, ExcitationWarning, ModelWarning, warn
from estimation.excitation import RelativeMotion
from estimation.fusion import AxisFusion, fuse_with_crosscheck, not_fused
from estimation.hinge_quality_check import APPROXIMATE, NOT_HINGE, hinge_quality
from estimation.information import profile_relaxation, tangent_information
from estimation.moments import Moments
from estimation.nlp import NLPSolution
from estimation.options import EstimationOptions
from estimation.prepared import PreparedTrial
from estimation.reasons import (
    LARGE_MODEL_ERROR,
    MIN_JOINT_ANGLE_RANGE_DEG,
    drift_reason,
    hinge_quality_reason,
    large_model_error_reason,
    mount_tilt_reason,
    no_rest_reason,
    saturation_reason,
    small_bend_reason,
    too_uncertain_reason,
    unit_hint_reason,
)
from estimation.result import AxisEstimate, SignCandidate
from estimation.trial import Trial
from estimation.uncertainty import hinge_model_violated, with_axis_wander, with_bias_part
from estimation.verdict import (
    NOT_IDENTIFIABLE,
    QUARTIC_RATIO,
    UNIQUE,
    UP_TO_SIGN,
    axis_std_deg,
    decide,
    effective_inverse,
    probe_flatness,
    unit_rise_curvature,
)
from estimation.weighting import SampleWeights, sample_weights

logger = logging.getLogger(__name__)


def warn_logged(message: str, category: type[Warning]) -> None:
    """Log the message at INFO and warn (:func:`estimation.exceptions.warn`: at the caller's line)."""
    logger.info("%s: %s", category.__name__, message)
    warn(message, category)


def sign_convention(j1: np.ndarray, hint: tuple[float, float, float] | None) -> float:
    """+1 or -1 so that ``sign * j1`` follows the hint, else has its largest-magnitude component positive."""
    if hint is not None:
        return 1.0 if float(j1 @ np.asarray(hint)) >= 0.0 else -1.0
    return 1.0 if j1[int(np.argmax(np.abs(j1)))] >= 0.0 else -1.0


@dataclasses.dataclass(frozen=True)
class FitContext:
    """The trial and what its fit was computed from, shared by the estimates of both sign pairings.

    Attributes
    ----------
    trial : Trial
        The trial as solved.
    data : PreparedTrial
        Its prepared samples.
    moments : Moments
        The moments of the last reweighting pass.
    weights : SampleWeights
        That pass's sample weights.
    lifted_rank : int
        Rank of the lifted gyroscope system (:func:`estimation.verdict.decide`).
    motion : RelativeMotion
        The relative motion of the thinned samples.
    started : float
        ``time.perf_counter()`` when the solve began, s (for ``wall_time_s``).
    """

    trial: Trial
    data: PreparedTrial
    moments: Moments
    weights: SampleWeights
    lifted_rank: int
    motion: RelativeMotion
    started: float


def assemble_estimate(
    context: FitContext,
    best: NLPSolution,
    alternative: NLPSolution,
    solves: list[NLPSolution],
    exact_cost: Callable[[np.ndarray, np.ndarray], np.ndarray],
    *,
    options: EstimationOptions,
    max_offset_m_s2: float,
    stationary: Callable[[NLPSolution], str | None],
    pairing_note: str | None = None,
) -> AxisEstimate:
    """The estimate of a converged fit: its verdict, standard deviations, reasons and checks.

    The verdict from the tangent-space information at ``best``, the flatness probes of
    ``exact_cost`` and the cost gap to ``alternative``, the other sign pairing's minimum
    (:func:`estimation.verdict.decide`); then the orientation cross-check, its fusion, the parts of
    the standard deviations the gyroscope biases and the axis wander add, and the reasons the data
    give (no rest, drift, saturation, mount tilt, the hinge quality).

    Parameters
    ----------
    context : FitContext
        The trial and what the fit was computed from.
    best, alternative : NLPSolution
        The reported sign pairing's minimum and the other one's.
    solves : list of NLPSolution
        Every IPOPT solve of the trial so far (counted in ``n_solves`` and ``iterations``).
    exact_cost : callable
        ``exact_cost(j1, j2)`` for K axis pairs of shape (K, 3): the K costs with the weights
        re-evaluated at the axes (:func:`estimation.weighting.exact_cost`; the flatness probes).
    options : EstimationOptions
    max_offset_m_s2 : float
        Bound of the accelerometer offset, m/s^2 (0 without the accelerometer term).
    stationary : callable
        ``stationary(solution)``: why a solution IPOPT did not call converged is a minimum, in
        words, or None (then the estimate's ``success`` is False).
    pairing_note : str, optional
        Why the reported pairing is the orientation cross-check's, for an ``up_to_sign`` verdict.
    """
    opts = options
    trial, data, moments, weights = context.trial, context.data, context.moments, context.weights
    lifted_rank, motion, started = context.lifted_rank, context.motion, context.started
    sign = sign_convention(best.j1, opts.j1_hint)
    alt_sign = sign_convention(alternative.j1, opts.j1_hint)
    j1, j2 = sign * best.j1, sign * best.j2
    alt1, alt2 = alt_sign * alternative.j1, alt_sign * alternative.j2
    n = data.features.n_samples
    reduced = best.cost / max(1.0, data.n_effective - 4.0)
    offset_free = abs(best.offset_m_s2) < 0.999 * max_offset_m_s2
    info = tangent_information(moments, j1, j2, offset_m_s2=sign * best.offset_m_s2, offset_free=offset_free)
    offset = sign * best.offset_m_s2
    relax = profile_relaxation(moments, offset)
    rises, ratios = probe_flatness(exact_cost, j1, j2, info, relax=relax)
    steep = np.asarray(ratios) > QUARTIC_RATIO
    unit_rise = unit_rise_curvature(exact_cost, j1, j2, info, steep, relax=relax) if steep.any() else None
    sign_gap = alternative.cost - best.cost if opts.use_accelerometer else None
    verdict, evidence, reasons = decide(
        info,
        probe_rises=rises,
        flatness_ratios=ratios,
        n_samples=int(round(data.n_effective)),
        lifted_rank=lifted_rank,
        sign_cost_gap=sign_gap,
        sign_z_threshold=opts.sign_z_threshold,
        relative_rate_rad_s=motion.peak_relative_rate_rad_s,
        min_relative_rate_rad_s=opts.min_relative_rate_rad_s,
        reduced_chi_square=reduced,
        max_std_deg=opts.max_std_deg,
        sign_threshold=opts.sign_threshold,
        rank_rtol=opts.rank_rtol,
        unit_rise_eigenvalues=unit_rise,
    )
    if pairing_note is not None and verdict == UP_TO_SIGN:
        reasons = (*reasons, pairing_note)
    stds = axis_std_deg(info, evidence) if verdict != NOT_IDENTIFIABLE else None
    crosscheck, quality, fusion = None, None, None
    violated = verdict != NOT_IDENTIFIABLE and hinge_model_violated(data, opts, reduced)
    fuse = verdict != NOT_IDENTIFIABLE and (opts.fusion == "always" or (opts.fusion == "auto" and violated))
    # Accelerometer weights that allow for a mount tilt the axis wander showed (not a given one)
    # assume the sensors tilt against each other by it: the wander counts in the stds as well,
    # also where the fit with those weights no longer looks violated.
    wander_counts = verdict != NOT_IDENTIFIABLE and (
        violated or (bool(data.acc_tilt_deg) and opts.acc_tilt_deg is None)
    )
    biases = {"gyr1_bias_rad_s": data.bias1, "gyr2_bias_rad_s": data.bias2}
    if opts.crosscheck or fuse or (wander_counts and opts.axis_wander):
        std1, std2 = (None, None) if stds is None else stds
        crosscheck = orientation_crosscheck(trial, j1, j2, j1_std_deg=std1, j2_std_deg=std2, **biases)
    if crosscheck is not None and crosscheck.frame_note:
        reasons = (*reasons, crosscheck.frame_note)
    bend = None if crosscheck is None else crosscheck.joint_angle_range_deg
    if violated and bend is not None and bend < MIN_JOINT_ANGLE_RANGE_DEG:
        # What looked like a hinge is the sensors moving on their mounts (docs/theory.md, R1).
        verdict, stds, fuse = NOT_IDENTIFIABLE, None, False
        reasons = (small_bend_reason(bend),)
    r_gyro, r_acc = data.features.residuals(j1, j2)
    bias_std, bias_axis = data.bias_std_rad_s, None
    if stds is not None and np.any(bias_std > 0.0) and opts.use_gyroscope:
        # What is left of the gyroscope biases moves the axes too (estimation.bias_sensitivity).
        sensitivity = bias_sensitivity(data.features, weights.gyro, j1, j2, info.basis, r_gyro)
        bias_axis = bias_axis_std_deg(sensitivity, effective_inverse(info, evidence), bias_std)
    if data.bias_source == "none" and opts.remove_gyro_bias:
        reasons = (*reasons, no_rest_reason(data, opts, bias_axis))
        warn_logged(reasons[-1], DataWarning)
    if data.bias_source == "sensor_rest":
        reasons = (
            *reasons,
            "the two segments were never still together: each gyroscope's bias was estimated from "
            f"the time its own sensor was still (at least {data.rest_s:.1f} s)",
        )
    drift = drift_reason(data)
    if drift is not None:
        reasons = (*reasons, drift)
    saturated = saturation_reason(data)
    if saturated is not None:
        reasons = (*reasons, saturated)
        warn_logged(saturated, DataWarning)
    p1, p2 = data.features.rate_components(j1, j2)
    gyr_rms = float(np.sqrt(np.mean((np.sqrt(p1) - np.sqrt(p2)) ** 2)))
    acc_rms = float(np.sqrt(np.mean(r_acc**2)))
    # The cross-check and the fusion compare statistical spreads (Cramer-Rao and jackknife); the
    # bias part is systematic, shared by every block, and enters the reported std afterwards.
    share = (0.0, 0.0)
    if fuse:
        fusion = _fuse(opts, trial, data, j1, j2, offset, stds, crosscheck)
        if fusion.applied:
            j1, j2, stds = fusion.j1, fusion.j2, (fusion.j1_std_deg, fusion.j2_std_deg)
            share = fusion.crosscheck_share
            if max(fusion.heterogeneity_deg) > 0.0:
                reasons = (*reasons, fusion.message)
    if bias_axis is not None:
        stds, bias_axis = with_bias_part(stds, bias_axis, share)
    wander = None
    if wander_counts and opts.axis_wander and stds is not None:
        # The hinge fit's residual measures the wander even where its jackknife is too wide for a
        # cross-check of the axes (estimation.uncertainty); shared by both estimators and by every
        # block of the trial, it is added after the fusion. It is taken while the sensors move:
        # rest phases do not inform the axes and would dilute it (CrossCheck.motion_residual_rms_deg).
        moving = crosscheck.motion_residual_rms_deg
        stds, wander, reason = with_axis_wander(
            stds,
            crosscheck.residual_rms_deg if moving is None else moving,
            data.noise.gyr_relative_error,
            crosscheck.reason,
            biases_removed=data.bias_source != "none",
        )
        if reason is not None:
            reasons = (*reasons, reason)
    if data.acc_tilt_deg:
        reasons = (*reasons, mount_tilt_reason(data.acc_tilt_deg, given=opts.acc_tilt_deg is not None))
    if stds is not None and max(stds) > opts.max_std_deg:
        # The verdict's own test covers the Cramer-Rao part; the bias and the wander count too.
        reasons = (too_uncertain_reason(stds, opts.max_std_deg), *reasons[1:])
        verdict, stds, bias_axis, wander = NOT_IDENTIFIABLE, None, None, None
    success, accepted = True, []
    for sol in (best, alternative):
        if not sol.success:
            why = stationary(sol)
            success = success and why is not None
            if why is not None:
                accepted.append(f"{sol.status} {why}")
    message = {
        UNIQUE: "hinge axes identified uniquely",
        UP_TO_SIGN: "hinge axes identified up to the sign pairing; the other pairing is in `alternative`",
        NOT_IDENTIFIABLE: "the motion does not identify the hinge axes; see `reasons`",
    }[verdict]
    if not success:
        message = f"IPOPT did not converge ({best.status}); the estimate may be inaccurate. " + message
        warn_logged(f"IPOPT did not converge ({best.status} / {alternative.status})", ConvergenceWarning)
    elif accepted:
        logger.info("IPOPT stopped with %s: accepted", "; ".join(accepted))
        message = f"{message}; IPOPT stopped with {'; '.join(accepted)}, accepted"
    if verdict == NOT_IDENTIFIABLE:
        warn_logged(f"hinge axes not identifiable: {reasons[0]}", ExcitationWarning)
        error = data.noise.gyr_relative_error
        if error > max(opts.noise.gyr_relative_error, LARGE_MODEL_ERROR):
            reasons = (*reasons, large_model_error_reason(error))
        f = data.features
        peak = max(float(np.percentile(np.linalg.norm(g, axis=0), 99.0)) for g in (f.gyr1, f.gyr2))
        hint = unit_hint_reason(peak)
        if hint is not None:
            reasons = (*reasons, hint)
    if opts.crosscheck:
        quality = hinge_quality(trial, j1, j2, noise=opts.noise, **biases)
        fused = fusion is not None and fusion.applied
        if crosscheck.available and crosscheck.agrees is False and not fused:
            warn_logged(crosscheck.message, ModelWarning)
            reasons = (*reasons, crosscheck.message)
        if quality.verdict in (APPROXIMATE, NOT_HINGE) and data.saturation is None:
            # (With saturated rates the orientations miss rotation: the hinge quality says so.)
            reasons = (*reasons, hinge_quality_reason(quality.message, wander))
    return AxisEstimate(
        j1=j1,
        j2=j2,
        identifiability=verdict,
        evidence=evidence,
        reasons=reasons,
        alternative=SignCandidate(alt1, alt2, alternative.cost) if verdict == UP_TO_SIGN else None,
        success=success,
        status=best.status,
        message=message,
        cost=best.cost,
        gyr_rms_rad_s=gyr_rms,
        acc_rms_m_s2=acc_rms,
        j1_std_deg=None if stds is None else float(stds[0]),
        j2_std_deg=None if stds is None else float(stds[1]),
        fisher=info.fisher,
        iterations=sum(s.iterations for s in solves),
        n_solves=len(solves),
        wall_time_s=time.perf_counter() - started,
        gyr1_bias_rad_s=data.bias1,
        gyr2_bias_rad_s=data.bias2,
        bias_source=data.bias_source,
        rest_s=data.rest_s,
        acc_offset_m_s2=sign * best.offset_m_s2,
        lowpass_hz=data.lowpass_hz,
        gyr_model_error=data.noise.gyr_relative_error,
        gyr_bias_std_rad_s=float(np.sqrt(np.mean(bias_std**2))),
        gyr_bias_change_rad_s=data.bias_change_rad_s.copy() if np.any(data.bias_change_rad_s) else None,
        gyr_bias_knot_time_s=None if data.bias_knot_time_s is None else data.bias_knot_time_s.copy(),
        gyr_bias_knot_rad_s=None if data.bias_knot_rad_s is None else data.bias_knot_rad_s.copy(),
        bias_axis_std_deg=None if bias_axis is None else (float(bias_axis[0]), float(bias_axis[1])),
        axis_wander_deg=wander,
        n_samples=trial.n_samples,
        n_samples_used=n,
        crosscheck=crosscheck,
        hinge_quality=quality,
        fusion=fusion,
        solver_stats=best.stats,
        acc_tilt_deg=data.acc_tilt_deg or None,
        saturated_columns=None if data.saturation is None else data.saturation.columns,
        saturation_excluded_s=None if data.saturation is None else data.saturation_excluded_s,
    )


def _fuse(
    options: EstimationOptions,
    trial: Trial,
    data: PreparedTrial,
    j1: np.ndarray,
    j2: np.ndarray,
    offset: float,
    stds: tuple[float, float] | None,
    crosscheck: CrossCheck | None,
) -> AxisFusion:
    """Combine the estimate with the orientation cross-check (:mod:`estimation.fusion`)."""
    if crosscheck is None:
        return not_fused(j1, j2, "no cross-check")
    weights = sample_weights(data, (j1, j2), options)
    n = data.features.n_samples
    time_s = np.asarray(trial.time_s)[:: data.decimation][:n]
    noise_var = data.noise.gyr_noise_rad_s**2
    return fuse_with_crosscheck(
        data.features, (weights.gyro, weights.acc, weights.correction), noise_var, time_s, j1, j2,
        offset, stds, crosscheck, require_evidence=options.fusion == "auto",
    )  # fmt: skip
