"""Combining the constraint estimate with the orientation cross-check when the hinge model is violated.

Why (see ``docs/estimation.md``, "Robustness: joints that are not exact hinges")
--------------------------------------------------------------------------------
For an exact hinge the constraint estimator (:mod:`estimation.problem`) and the orientation
cross-check (:mod:`estimation.crosscheck`) estimate the same axes, and the constraint estimate is
the efficient one (its Monte Carlo error matches the Cramer-Rao bound). A real joint is only
approximately a hinge: play in a mechanical joint, soft-tissue or foam motion of the mounts, the
coupled rotations of a knee. Its "axis" is then a best fit, and the two estimators fit different
things: the gyroscope constraint matches perpendicular *rates* (off-axis rotation enters in
proportion to its rate and to its correlation with the carried rotation), the cross-check matches
the relative *orientation* (off-axis rotation enters as an angle). Both are statistically
consistent over the trial (their block jackknives are small) and still differ systematically.

What
----
A random-effects combination of the two estimates, axis by axis, in the tangent plane of the
estimate (DerSimonian and Laird, Controlled Clinical Trials 7, 1986, for two "studies"):

1. Statistical covariances from one block jackknife over the same time blocks: the cross-check's
   leave-one-block-out refits (:attr:`CrossCheck.jackknife_j1`) and one Newton step of the
   constraint objective with each block's moments removed. The joint replicates also give the
   cross-covariance of the two (they share the data). Each axis' covariance is floored at the
   standard deviation its estimator reports (Cramer-Rao; jackknife plus systematic part).
2. A disagreement ``d`` that those covariances do not explain is a model error of unknown
   attribution: each estimate gets an isotropic extra variance ``tau^2``, the moment estimate
   ``tau^2 = max(0, (|d|^2 - tr S) / 4)`` (``S`` the covariance of ``d``; ``E|d|^2 = tr S + 4
   tau^2``), with ``S`` from the jackknife or from the reported standard deviations, whichever
   gives the larger ``tau`` (so a disagreement is never "explained" by a wide jackknife of a few
   blocks). Until the twelfth session ``tau`` stayed zero unless ``|d|`` exceeded three standard
   deviations of ``d`` (the cross-check's agreement test), so as not to dilute an efficient
   estimate with the chance excess of a consistent pair. The estimate that test kept was the less
   accurate on the development recordings: 1.31 deg RMS against 1.09 without it, and 1.51 / 2.07
   deg against 1.00 / 1.68 deg on their 10 s windows (rigid / foam). Its std also jumped at the
   gate: a 7.4 deg disagreement just inside it got a combined std of 1.0 deg
   (``docs/estimation.md``, "Robustness: joints that are not exact hinges").
3. The inverse-variance weighted mean with those covariances (the gain ignores the cross-covariance,
   whose estimate from 4-10 blocks is too noisy to extrapolate beyond either estimate with). Where
   the gain's step would land far outside the disc whose diameter joins the two estimates (more
   than ``MAX_STEP_RADII`` of its radii from its centre: nearly singular covariances of different
   orientation), the combined axis is the point of the arc between them as far along the
   disagreement. The
   reported standard deviation bounds that mean's error for any correlation of the two statistical
   errors (Minkowski's inequality, :func:`combined_variance`): the two see the same samples and the
   same drift of the mounts, a correlation the block jackknife cannot measure. In it the
   cross-check's covariance counts with its trace only, spread evenly over the two directions: from
   a few blocks its smaller eigenvalue comes out far too small. The std grows with the unexplained
   disagreement. Until the fifteenth session it was the trace of the mean's covariance with the
   jackknife's cross-covariance; on 15 s of soft-mount ``random_3d`` it came out at a quarter of the
   cross-check's own std where both estimates erred alike (``docs/estimation.md``, "The combined
   std").

When the estimates agree within their statistical errors ``tau = 0`` and the combination is the
ordinary one, dominated by the (more precise) constraint estimate.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Any

import numpy as np
from scipy.special import chdtri

from estimation.crosscheck_result import CrossCheck
from estimation.geometry import tangent_basis
from estimation.information import geodesic_step, objective_derivatives
from estimation.moments import Features, accumulate_moments
from estimation.serialization import fields_as_dict

logger = logging.getLogger(__name__)

#: ``EstimationOptions.fusion`` values: fuse when a model error is detected, whenever possible, never.
FUSION_MODES = ("auto", "always", "never")

#: Significance level of the test "jackknife variance above the Cramer-Rao variance" (``"auto"`` mode).
EVIDENCE_LEVEL = 0.01

#: Farthest the combined axis may lie from the midpoint of the two estimates, in half-disagreements
#: (1: the disc whose diameter joins them). Matrix gains from short trials' nearly singular jackknife
#: covariances leave that disc often, mostly harmlessly: of 20 such axes in 112 soft-mount trials
#: (foam and skin, 15 and 40 s, 16 seeds each of seven groups) the 17 within 2 radii erred by at most
#: 0.25 deg more than the worse of the two estimates (mean 3.0 deg against 3.5 and 3.1); the three
#: beyond (2.2, 2.3 and 5.4 radii) by 0.4-2.6 deg more (foam ``random_3d`` with 3 s rests, seed 7: j1
#: 3.6 deg off where both estimates were within 1 deg). Those get a scalar gain. Rigid mounts without
#: a rest phase (``benchmarks/run.py``, section 5) stay within 1.3 radii.
MAX_STEP_RADII = 2.0


@dataclasses.dataclass(frozen=True)
class AxisFusion:
    """The random-effects combination of the constraint estimate and the orientation cross-check.

    Attributes
    ----------
    applied : bool
        Whether the combined axes replaced the constraint estimate.
    reason : str
        Why not (empty when applied).
    j1, j2 : ndarray, shape (3,), or None
        Combined axes in the frames of IMU 1 and IMU 2 (the estimate's signs).
    j1_std_deg, j2_std_deg : float or None
        Standard deviation of each combined axis (root of the 2 x 2 trace, unexplained
        disagreement included; a bound for any correlation of the two estimates' errors, see
        :func:`combined_variance`), degrees.
    constraint_j1, constraint_j2 : ndarray, shape (3,)
        The constraint estimate before the combination.
    constraint_std_deg : tuple of float or None
        Its standard deviations used (block jackknife, floored at the reported Cramer-Rao values), deg.
    crosscheck_std_deg : tuple of float or None
        The cross-check's (jackknife, floored at its reported values), degrees.
    disagreement_deg : tuple of float or None
        Angle between the two estimates per axis, degrees.
    heterogeneity_deg : tuple of float or None
        ``tau`` per axis: the extra standard deviation per tangent direction that the disagreement
        beyond the statistical errors implies, degrees (0 when they agree).
    crosscheck_share : tuple of float or None
        How far each combined axis moved from the constraint estimate towards the cross-check, as a
        fraction of the disagreement (0: constraint estimate kept, 1: cross-check taken).
    n_blocks : int
        Jackknife blocks.
    """

    applied: bool
    reason: str
    j1: np.ndarray | None
    j2: np.ndarray | None
    j1_std_deg: float | None
    j2_std_deg: float | None
    constraint_j1: np.ndarray
    constraint_j2: np.ndarray
    constraint_std_deg: tuple[float, float] | None = None
    crosscheck_std_deg: tuple[float, float] | None = None
    disagreement_deg: tuple[float, float] | None = None
    heterogeneity_deg: tuple[float, float] | None = None
    crosscheck_share: tuple[float, float] | None = None
    n_blocks: int = 0

    @property
    def message(self) -> str:
        """One line for people."""
        if not self.applied:
            return f"not combined with the cross-check: {self.reason}"
        tau = max(self.heterogeneity_deg)
        if tau == 0.0:
            return (
                "combined with the orientation cross-check (the two agree within their statistical errors; "
                f"cross-check share {self.crosscheck_share[0]:.2f}/{self.crosscheck_share[1]:.2f})"
            )
        return (
            f"combined with the orientation cross-check: they disagree by {self.disagreement_deg[0]:.2g}/"
            f"{self.disagreement_deg[1]:.2g} deg (j1/j2), {tau:.2g} deg more than their statistical errors "
            "explain (the joint is not an exact hinge); the axes lie "
            f"{self.crosscheck_share[0]:.2f}/{self.crosscheck_share[1]:.2f} of the way to the cross-check "
            "and their uncertainty includes the disagreement"
        )

    def summary(self) -> str:
        """A short human-readable report."""
        lines = [f"Fusion with the orientation cross-check: {self.message}"]
        if self.applied:
            lines.append(
                f"  std j1/j2: constraint {self.constraint_std_deg[0]:.2g}/{self.constraint_std_deg[1]:.2g}, "
                f"cross-check {self.crosscheck_std_deg[0]:.2g}/{self.crosscheck_std_deg[1]:.2g}, "
                f"combined {self.j1_std_deg:.2g}/{self.j2_std_deg:.2g} deg ({self.n_blocks} jackknife blocks)"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """All fields as JSON-serialisable values (arrays and tuples become lists)."""
        out = fields_as_dict(self)
        out["message"] = self.message
        return out


def not_fused(j1: np.ndarray, j2: np.ndarray, reason: str) -> AxisFusion:
    """An :class:`AxisFusion` that leaves the constraint estimate as it is, with the reason."""
    logger.debug("no fusion with the cross-check: %s", reason)
    return AxisFusion(
        applied=False,
        reason=reason,
        j1=None,
        j2=None,
        j1_std_deg=None,
        j2_std_deg=None,
        constraint_j1=np.array(j1, dtype=np.float64),
        constraint_j2=np.array(j2, dtype=np.float64),
    )


def block_replicates(
    features: Features,
    weights: tuple[np.ndarray, np.ndarray, np.ndarray],
    gyr_noise_var: float,
    time_s: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    offset_m_s2: float,
    edges_s: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Leave-one-block-out deviations of the constraint estimate, one Newton step each.

    With the moments of block b removed, the objective's tangent gradient at the estimate is
    ``g - g_b`` and its Hessian ``H - H_b`` (the moments are sums over samples), so the refit moves
    by ``-(H - H_b)^-1 (g - g_b)`` to first order. Weights stay those of the full solution.

    Parameters
    ----------
    features : Features
        Per-sample features of the prepared trial.
    weights : (gyro_weight, acc_weight, correction_weight)
        Per-sample weights of the final objective, each shape (N,).
    gyr_noise_var : float
        Gyroscope white-noise variance of the features, rad^2/s^2 (errors-in-variables correction).
    time_s : ndarray, shape (N,)
        Time stamp of each feature sample, s.
    j1, j2 : ndarray, shape (3,)
        The estimate.
    offset_m_s2 : float
        Its accelerometer offset, m/s^2.
    edges_s : ndarray, shape (n_blocks + 1,)
        Block boundaries, s (:attr:`CrossCheck.block_edges_s`).

    Returns
    -------
    replicates : ndarray, shape (n_blocks, 4)
        Tangent deviations (rad) in ``basis``.
    basis : ndarray, shape (6, 4)
        ``diag(T1, T2)`` at (j1, j2).
    """
    gyro_w, acc_w, corr_w = weights
    center = (j1, j2)
    full = accumulate_moments(features, gyro_w, acc_w, center, gyr_noise_var, corr_w)
    grad, hess, basis = objective_derivatives(full, j1, j2, offset_m_s2)
    n_blocks = edges_s.size - 1
    block = np.clip(np.searchsorted(edges_s, time_s, side="right") - 1, 0, n_blocks - 1)
    replicates = np.zeros((n_blocks, 4))
    for b in range(n_blocks):
        mask = block == b
        if not mask.any():
            continue
        sub = Features(
            stacked=np.ascontiguousarray(features.stacked[:, mask]),
            acc=np.ascontiguousarray(features.acc[:, mask]),
        )
        moments = accumulate_moments(sub, gyro_w[mask], acc_w[mask], center, gyr_noise_var, corr_w[mask])
        g_b, h_b, _ = objective_derivatives(moments, j1, j2, offset_m_s2)
        replicates[b] = -np.linalg.pinv(hess - h_b, rcond=1e-10) @ (grad - g_b)
    return replicates, basis


def _floor(cov: np.ndarray, std_deg: float | None) -> np.ndarray:
    """``cov`` (2 x 2, rad^2) plus isotropic variance up to a trace of ``std_deg^2`` if it is smaller."""
    if std_deg is None:
        return cov
    missing = math.radians(std_deg) ** 2 - float(np.trace(cov))
    return cov + max(missing, 0.0) / 2.0 * np.eye(2)


def _heterogeneity(
    d2: float,
    spread_trace: float,
    constraint_std_deg: float | None,
    crosscheck_std_deg: float | None,
) -> float:
    """``tau^2`` of one axis (rad^2) from its squared disagreement ``d2`` (rad^2).

    The moment estimate ``max(0, (d2 - tr S) / 4)`` for two spreads ``S``: the joint jackknife's,
    and the reported standard deviations' ``std_c^2 + std_x^2``. The larger estimate counts: a
    disagreement is never called "within the statistical errors" because a jackknife from a few
    blocks came out wide (on 15 s soft-mount trials, four blocks).
    """
    candidates = [spread_trace]
    if constraint_std_deg is not None and crosscheck_std_deg is not None:
        candidates.append(math.radians(math.hypot(constraint_std_deg, crosscheck_std_deg)) ** 2)
    return max(0.0, *((d2 - trace) / 4.0 for trace in candidates))


def combined_variance(
    keep: np.ndarray, gain: np.ndarray, constraint_cov: np.ndarray, crosscheck_var: float, tau2: float
) -> float:
    """Trace variance (rad^2) of ``keep e_c + gain e_x`` whatever the correlation of ``e_c`` and ``e_x``.

    ``e_c`` is the statistical error of the constraint estimate (covariance ``constraint_cov``, 2 x 2,
    rad^2, in the tangent plane), ``e_x`` that of the cross-check, taken isotropic with its trace
    variance ``crosscheck_var`` (rad^2; ``C_x = crosscheck_var / 2 I``). Minkowski's inequality gives

        E|K e_c + G e_x|^2 <= (sqrt(tr K C_c K') + sqrt(tr G C_x G'))^2,

    with equality for fully correlated errors. The heterogeneity ``tau2`` (rad^2 per tangent
    direction) is each estimate's own model error, independent of the other's (the disagreement
    measures only that part), and adds ``tau2 tr(K K' + G G')``.

    Parameters
    ----------
    keep, gain : ndarray, shape (2, 2)
        ``K = I - G`` and ``G``: the combined deviation is ``K e_c + G e_x``.
    constraint_cov : ndarray, shape (2, 2)
        Statistical covariance of the constraint estimate, rad^2.
    crosscheck_var : float
        Trace of the cross-check's statistical covariance, rad^2.
    tau2 : float
        Heterogeneity variance per tangent direction, rad^2.

    Returns
    -------
    float
        The bound, rad^2 (the square of the std of the axis angle error).

    Notes
    -----
    Why a bound: the two estimators share the samples and the motion of the mounts, and a slow drift
    of a mount is common to every block of a trial, so the block jackknife cannot see the correlation
    it causes; its cross-covariance from 4-10 blocks is mostly noise. Why the cross-check's taken
    isotropic: from the few blocks that hold motion in a short trial its 2 x 2 covariance comes out
    nearly singular. With both, the combination came out far more certain than either input: on 15 s
    of foam-mounted ``random_3d`` (seed 1) a combined std of 1.1 deg for j1 (1.6 with the wander)
    against the cross-check's own 4.5 deg, where both estimates erred by 5.5 deg
    (``docs/estimation.md``, "The combined std").
    """
    stat = math.sqrt(max(float(np.trace(keep @ constraint_cov @ keep.T)), 0.0))
    stat += math.sqrt(max(0.5 * crosscheck_var * float(np.sum(gain * gain)), 0.0))
    return stat**2 + tau2 * float(np.sum(keep * keep) + np.sum(gain * gain))


def combine(
    constraint_replicates: np.ndarray,
    crosscheck_offset: np.ndarray,
    crosscheck_replicates: np.ndarray,
    constraint_std_deg: tuple[float | None, float | None],
    crosscheck_std_deg: tuple[float, float],
) -> tuple[np.ndarray, tuple[float, float], tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """Random-effects inverse-variance combination in tangent coordinates (module docstring).

    Parameters
    ----------
    constraint_replicates, crosscheck_replicates : ndarray, shape (n_blocks, 4)
        Leave-one-block-out deviations of each estimator (rad), same blocks, same tangent basis
        (j1 directions first).
    crosscheck_offset : ndarray, shape (4,)
        The cross-check minus the constraint estimate in that basis, rad.
    constraint_std_deg, crosscheck_std_deg : pairs of float (None: no floor)
        Reported standard deviations per axis, degrees: floors of the jackknife covariances.

    Returns
    -------
    step : ndarray, shape (4,)
        The combined estimate minus the constraint estimate, rad.
    std_deg : (float, float)
        Combined standard deviation per axis, degrees.
    used_constraint_deg, used_crosscheck_deg, tau_deg : tuples of float
        The standard deviations that entered and the heterogeneity per axis, degrees.
    """
    n_blocks = constraint_replicates.shape[0]
    joint = np.hstack([constraint_replicates, crosscheck_replicates])
    centred = joint - joint.mean(axis=0)
    cov = (n_blocks - 1) / n_blocks * centred.T @ centred
    step = np.zeros(4)
    std, used_c, used_o, taus = [], [], [], []
    for axis in range(2):
        a = slice(2 * axis, 2 * axis + 2)
        o = slice(4 + 2 * axis, 6 + 2 * axis)
        c_cc = _floor(cov[a, a], constraint_std_deg[axis])
        c_oo = _floor(cov[o, o], crosscheck_std_deg[axis])
        c_co = cov[a, o]
        d = crosscheck_offset[a]
        spread = c_cc + c_oo - c_co - c_co.T
        reported = (constraint_std_deg[axis], crosscheck_std_deg[axis])
        tau2 = _heterogeneity(float(d @ d), float(np.trace(spread)), *reported)
        # Inverse-variance gain (a weighted mean of the two): the cross-covariance from 4-10 blocks is
        # too noisy to extrapolate beyond either estimate with.
        with_tau_c = c_cc + tau2 * np.eye(2)
        with_tau_o = c_oo + tau2 * np.eye(2)
        gain = with_tau_c @ np.linalg.pinv(with_tau_c + with_tau_o, rcond=1e-12)
        move = gain @ d
        if float(np.linalg.norm(move - 0.5 * d)) > MAX_STEP_RADII * 0.5 * float(np.linalg.norm(d)):
            # Two nearly singular covariances of different orientation made a gain that extrapolates
            # far beyond both estimates: the combined axis goes to the point of the arc between them
            # as far along the disagreement (a scalar gain).
            share = min(max(float(move @ d) / float(d @ d), 0.0), 1.0)
            gain = share * np.eye(2)
            move = share * d
        step[a] = move
        keep = np.eye(2) - gain
        # In the std the cross-check's covariance counts with its trace only: from 4-10 blocks (of
        # which only those with motion count) its small eigenvalue comes out far too small, and with a
        # constraint covariance of another orientation it made the combination more certain than both
        # (module docstring, step 3). The constraint's keeps its shape: it is floored at the reported
        # Cramer-Rao std, and where leaving out a block loses a direction (sequential motions) the gain
        # keeps the constraint estimate only in the direction it determines.
        var_c, var_o = float(np.trace(c_cc)), float(np.trace(c_oo))
        std.append(math.degrees(math.sqrt(combined_variance(keep, gain, c_cc, var_o, tau2))))
        used_c.append(math.degrees(math.sqrt(var_c)))
        used_o.append(math.degrees(math.sqrt(var_o)))
        taus.append(math.degrees(math.sqrt(tau2)))
    return step, (std[0], std[1]), tuple(used_c), tuple(used_o), tuple(taus)


def fuse_with_crosscheck(
    features: Features,
    weights: tuple[np.ndarray, np.ndarray, np.ndarray],
    gyr_noise_var: float,
    time_s: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    offset_m_s2: float,
    std_deg: tuple[float, float] | None,
    crosscheck: CrossCheck,
    *,
    require_evidence: bool = False,
) -> AxisFusion:
    """Combine the constraint estimate (j1, j2) with an available cross-check of it.

    Parameters
    ----------
    features, weights, gyr_noise_var, time_s, offset_m_s2
        The estimate's final objective (see :func:`block_replicates`).
    j1, j2 : ndarray, shape (3,)
        The constraint estimate (unit axes, IMU 1 and IMU 2 frames).
    std_deg : (float, float) or None
        Its reported standard deviations, degrees (floors of its jackknife).
    crosscheck : CrossCheck
        :func:`estimation.crosscheck.orientation_crosscheck` of (j1, j2) on the same trial.
    require_evidence : bool, default False
        Combine only with evidence that the constraint estimate's own uncertainty is understated:
        a heterogeneity ``tau > 0`` on an axis, or its block-jackknife variance above its Cramer-Rao
        variance at the 1 % level (chi-square with ``2 (n_blocks - 1)`` degrees of freedom per axis).
        Otherwise the efficient estimate is kept (``applied=False``).

    Returns
    -------
    AxisFusion
        ``applied=False`` with a reason when the cross-check is not available or contradicts the sign
        pairing.
    """
    if not crosscheck.available:
        return not_fused(j1, j2, f"the cross-check is not available ({crosscheck.reason})")
    if crosscheck.pairing_agrees is False:
        return not_fused(j1, j2, "the cross-check contradicts the estimate's sign pairing")
    if crosscheck.jackknife_j1 is None or crosscheck.block_edges_s is None:
        return not_fused(j1, j2, "the cross-check carries no jackknife replicates")
    replicates, basis = block_replicates(
        features, weights, gyr_noise_var, time_s, j1, j2, offset_m_s2, crosscheck.block_edges_s
    )
    t1, t2 = tangent_basis(j1), tangent_basis(j2)

    def tangent(v1: np.ndarray, v2: np.ndarray) -> np.ndarray:
        return np.concatenate([v1 @ t1, v2 @ t2], axis=-1)

    offset = tangent(crosscheck.j1, crosscheck.j2)
    cross_reps = tangent(crosscheck.jackknife_j1, crosscheck.jackknife_j2)
    constraint_std = (None, None) if std_deg is None else std_deg
    step, std, used_c, used_o, taus = combine(
        replicates,
        offset,
        cross_reps,
        constraint_std,
        (crosscheck.j1_std_deg, crosscheck.j2_std_deg),
    )
    if require_evidence and max(taus) == 0.0 and std_deg is not None:
        dof = 2 * (replicates.shape[0] - 1)
        limit = float(chdtri(dof, EVIDENCE_LEVEL)) / dof
        centred = replicates - replicates.mean(axis=0)
        jk = (replicates.shape[0] - 1) / replicates.shape[0] * np.einsum("ki,ki->i", centred, centred)
        ratios = [math.degrees(math.sqrt(jk[0] + jk[1])) ** 2 / std_deg[0] ** 2]
        ratios.append(math.degrees(math.sqrt(jk[2] + jk[3])) ** 2 / std_deg[1] ** 2)
        if max(ratios) <= limit:
            return not_fused(
                j1,
                j2,
                "the two estimates agree and the constraint estimate's block-jackknife spread matches its "
                f"Cramer-Rao bound (variance ratios {ratios[0]:.2f}/{ratios[1]:.2f} <= {limit:.2f}): kept",
            )
    size = float(np.linalg.norm(step))
    f1, f2 = (j1, j2) if size == 0.0 else geodesic_step(j1, j2, basis, step / size, size)
    shares = []
    for a in (slice(0, 2), slice(2, 4)):
        d = offset[a]
        shares.append(float(step[a] @ d / (d @ d)) if float(d @ d) > 0.0 else 0.0)
    fusion = AxisFusion(
        applied=True,
        reason="",
        j1=f1,
        j2=f2,
        j1_std_deg=std[0],
        j2_std_deg=std[1],
        constraint_j1=np.array(j1, dtype=np.float64),
        constraint_j2=np.array(j2, dtype=np.float64),
        constraint_std_deg=(used_c[0], used_c[1]),
        crosscheck_std_deg=(used_o[0], used_o[1]),
        disagreement_deg=(crosscheck.j1_angle_deg, crosscheck.j2_angle_deg),
        heterogeneity_deg=(taus[0], taus[1]),
        crosscheck_share=(shares[0], shares[1]),
        n_blocks=int(replicates.shape[0]),
    )
    logger.info("fusion: %s", fusion.message)
    return fusion
