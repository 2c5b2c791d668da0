"""An independent second estimate of the hinge axes from 6D sensor-fusion orientations.

The constraint-based estimator (:mod:`estimation.problem`) uses the gyroscope constraint
``|w1 x j1| = |w2 x j2|`` and the accelerometer constraint ``j1'a1 = j2'a2`` sample by sample. This
module checks its answer with different information: the orientation of each IMU estimated by the VQF
filter (D. Laidig and T. Seel, Information Fusion 91, 2023) from its own gyroscope and accelerometer,
and a hinge fitted to the *relative orientation* of the two sensors.

The model (see ``docs/crosscheck.md``)
--------------------------------------
VQF returns, for each IMU, the rotation ``R_i(t)`` from sensor frame S_i to an "earth" frame E_i whose
z axis points up. Without a magnetometer the heading of E_i is arbitrary and drifts slowly and
independently for the two sensors, so ``E_1`` and ``E_2`` differ by a rotation ``Rz(delta(t))`` about
the vertical. For a hinge, the axis seen in the earth frame is the same line from both segments:

``R1(t) j1 = Rz(delta(t)) R2(t) j2`` at every t,

so the cross-check minimises ``sum_t |R1 j1 - Rz(delta) R2 j2|^2`` over the unit axes and a slowly
varying heading offset ``delta(t)`` (piecewise linear, knots every ``heading_knot_s``, a weak penalty on
changes of its drift rate). The vertical component of the equation is an inclination constraint
with the filtered gravity direction (valid at any speed); the horizontal part demands that the axis
keep its heading relative to both sensors, which a wrong axis cannot do while the joint bends faster
than ``delta(t)`` may drift. The fitted pair has matched signs (``j1' R12 j2 = +1``).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from typing import Any, NamedTuple

import numpy as np

from estimation.crosscheck_options import (
    ORIENTATION_ERROR_RAD,
    CrossCheckOptions,
    OrientationOptions,
)
from estimation.crosscheck_result import CrossCheck, _message, _unavailable, prefers_other_pairing
from estimation.exceptions import HingeAxisError
from estimation.frame_check import ALIKE_RESIDUAL_DEG, ALIKE_RESIDUAL_RATIO, mirrored, shared_fusion_inputs
from estimation.geometry import axis_angle_deg, normalize, tangent_basis
from estimation.orientation_hinge import (
    MAX_FIT_SAMPLES,
    MAX_HEADING_KNOTS,
    OrientationHinge,
    _angle_of_misalignment,
    _fit,
    _hinge_residual,
    _HingeFit,
    _thin_indices,
    fit_orientation_hinge,
)
from estimation.preprocessing import detect_rest
from estimation.sensor_orientations import (
    SensorOrientations,
    _check_trial,
    resolve_gyro_biases,
    sensor_orientations,
    shared_fusion,
    shared_result,
)
from estimation.trial import Trial

#: Window of :attr:`CrossCheck.window_misalignment_deg`, s (that of :mod:`estimation.unfit_ends`).
MISALIGNMENT_WINDOW_S = 2.0

__all__ = [
    "MAX_FIT_SAMPLES",
    "MAX_HEADING_KNOTS",
    "MISALIGNMENT_WINDOW_S",
    "ORIENTATION_ERROR_RAD",
    "CrossCheck",
    "CrossCheckOptions",
    "OrientationHinge",
    "OrientationOptions",
    "SensorOrientations",
    "fit_orientation_hinge",
    "orientation_crosscheck",
    "prefers_other_pairing",
    "resolve_gyro_biases",
    "sensor_orientations",
]

logger = logging.getLogger(__name__)

#: Relative cost gain per step below which the fit of the other sign pairing stops.
PAIRING_FTOL = 1e-4


def _check_axis(name: str, value: Any) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise HingeAxisError(f"{name} must be 3 finite numbers; got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or float(np.linalg.norm(arr)) == 0.0:
        raise HingeAxisError(f"{name} must be a non-zero vector of 3 finite numbers; got {value!r}")
    return arr / np.linalg.norm(arr)


def _check_std(name: str, value: Any) -> float | None:
    if value is None:
        return None
    ok = isinstance(value, (int, float, np.floating)) and not isinstance(value, bool)
    if not ok or not math.isfinite(float(value)) or float(value) < 0.0:
        raise HingeAxisError(f"{name} must be None or a finite number >= 0 (degrees); got {value!r}")
    return float(value)


# --------------------------------------------------------------------------------------------------
class _Checked(NamedTuple):
    """The resolved inputs of :func:`orientation_crosscheck`: the estimate, its stds and the biases."""

    je1: np.ndarray
    je2: np.ndarray
    std_e1: float | None
    std_e2: float | None
    bias1: np.ndarray | None
    bias2: np.ndarray | None
    bias_source: str
    options: CrossCheckOptions

    def mapped(self, axis_maps, rate_maps) -> _Checked:
        """The same inputs in a reading's frames (:class:`estimation.frame_check.FusionInput`)."""
        (a1, a2), (r1, r2) = axis_maps, rate_maps
        return self._replace(
            je1=mirrored(self.je1, a1),
            je2=mirrored(self.je2, a2),
            bias1=mirrored(self.bias1, r1),
            bias2=mirrored(self.bias2, r2),
        )


def _variant_stage(variant, checked: _Checked) -> CrossCheck | _HingeStage:
    """:func:`_hinge_stage` of a :class:`estimation.frame_check.FusionInput` (in its own frames)."""
    mapped = checked.mapped(variant.axis_maps, variant.rate_maps)
    return _hinge_stage(variant.trial, mapped, time.perf_counter())


def _mapped_crosscheck(variant, checked: _Checked) -> CrossCheck:
    """:func:`orientation_crosscheck` of a :class:`estimation.frame_check.FusionInput`, mapped back."""
    a1, a2 = variant.axis_maps
    mapped = checked.mapped(variant.axis_maps, variant.rate_maps)
    check = _recorded_crosscheck(variant.trial, mapped, time.perf_counter())
    return dataclasses.replace(
        check,
        j1=mirrored(check.j1, a1),
        j2=mirrored(check.j2, a2),
        jackknife_j1=mirrored(check.jackknife_j1, a1),
        jackknife_j2=mirrored(check.jackknife_j2, a2),
        bias_source=checked.bias_source,
        frame_note=variant.note,
    )


def _one_step_start(rot1, rot2, basis, fit: _HingeFit, penalty: float):
    """Start of a leave-one-block-out fit: one Gauss-Newton step from the full fit on the kept samples.

    The full fit's gradient vanishes, so the kept samples' gradient is minus the left-out block's: the
    step is the linear (infinitesimal-jackknife) estimate of the block's influence, and the
    Levenberg-Marquardt refit from it needs a few evaluations instead of eight. Kept only if it lowers
    the cost. Returns ``(rot1, rot2, basis, j1, j2, delta)`` for :func:`_fit`.
    """
    unpack, model = _hinge_residual(rot1, rot2, basis, fit.j1, fit.j2, penalty)
    x0 = np.concatenate([np.zeros(4), fit.delta])
    r0, jtj, jtr = model(x0, True)
    try:
        x = x0 + np.linalg.solve(jtj, -jtr)
    except np.linalg.LinAlgError:
        return rot1, rot2, basis, fit.j1, fit.j2, fit.delta
    r, _, _ = model(x, False)
    if not float(r @ r) < float(r0 @ r0):
        return rot1, rot2, basis, fit.j1, fit.j2, fit.delta
    v1, v2, delta = unpack(x)
    return rot1, rot2, basis, normalize(v1), normalize(v2), delta


def _jackknife(
    rot1, rot2, basis, fit: _HingeFit, penalty: float, n_blocks: int
) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray]:
    """Block jackknife of the orientation hinge.

    Returns each axis' standard deviation (degrees, root of the 2 x 2 trace), the block edges (indices
    into the thinned samples) and the leave-one-block-out axes (rows, the fit's signs).
    """
    n = rot1.shape[0]
    edges = np.linspace(0, n, n_blocks + 1).astype(int)
    t1, t2 = tangent_basis(fit.j1), tangent_basis(fit.j2)
    devs = np.empty((n_blocks, 4))
    sub1, sub2 = np.empty((n_blocks, 3)), np.empty((n_blocks, 3))
    for k in range(n_blocks):
        keep = np.ones(n, dtype=bool)
        keep[edges[k] : edges[k + 1]] = False
        sub = _fit(*_one_step_start(rot1[keep], rot2[keep], basis[keep], fit, penalty), penalty, max_nfev=200)
        sub1[k], sub2[k] = sub.j1, sub.j2
        devs[k, :2] = t1.T @ sub.j1
        devs[k, 2:] = t2.T @ sub.j2
    centred = devs - devs.mean(axis=0)
    cov = (n_blocks - 1) / n_blocks * centred.T @ centred
    return (
        math.degrees(math.sqrt(max(np.trace(cov[:2, :2]), 0.0))),
        math.degrees(math.sqrt(max(np.trace(cov[2:, 2:]), 0.0))),
        edges,
        sub1,
        sub2,
    )


class _RelativeFit(NamedTuple):
    """What :func:`_relative_fit` finds when the cross-check is available."""

    fit: _HingeFit  # the hinge fitted to the relative orientation
    std1_deg: float  # jackknife std of j1, the systematic floor included
    std2_deg: float
    jackknife1: np.ndarray  # jackknife replicates of j1 (B, 3)
    jackknife2: np.ndarray
    known: dict[str, Any]  # the cross-check's fields known so far
    n_used: int  # orientation samples after thinning


class _HingeStage(NamedTuple):
    """The hinge fitted to the relative orientation, before the other pairing and the jackknife."""

    fit: _HingeFit
    basis: np.ndarray  # the heading spline's hat basis at the thinned samples (n, K)
    rot1: np.ndarray  # the thinned orientations, (n, 3, 3) each
    rot2: np.ndarray
    block_times_s: np.ndarray  # time of each thinned sample, s
    end_time_s: float  # the trial's last orientation time, s
    n_blocks: int
    known: dict[str, Any]  # the cross-check's fields known so far
    n_used: int  # orientation samples after thinning


def _fit_key(trial: Trial, checked: _Checked) -> tuple:
    """What the relative orientation's fits of ``trial`` depend on (for ``shared_result``)."""
    biases = (None if b is None else b.tobytes() for b in (checked.bias1, checked.bias2))
    return (id(trial), *biases, repr(checked.options))


def _hinge_stage(trial: Trial, checked: _Checked, start: float) -> CrossCheck | _HingeStage:
    """The hinge fitted to the relative orientation and what follows from it alone.

    Shared inside :func:`estimation.sensor_orientations.shared_fusion`. Enough to rank the readings
    of a trial (:func:`estimation.frame_check.fusion_inputs`) by their residual, before the costlier
    other pairing and jackknife of :func:`_relative_fit` are made for the one kept. Or the unavailable
    :class:`CrossCheck`. Only the biases, their source and the options of ``checked`` count.
    """
    key = ("orientation_hinge_stage", *_fit_key(trial, checked))
    return shared_result(key, lambda: _fitted_hinge(trial, checked, start))


def _stage_residual_deg(stage: CrossCheck | _HingeStage) -> float:
    """The residual a reading is ranked by (infinite where the fit was not made)."""
    residual = stage.residual_rms_deg if isinstance(stage, CrossCheck) else stage.known["residual_rms_deg"]
    return math.inf if residual is None else residual


def _fitted_hinge(trial: Trial, checked: _Checked, start: float) -> CrossCheck | _HingeStage:
    """:func:`_hinge_stage`, computed."""
    bias1, bias2, bias_source, options = checked.bias1, checked.bias2, checked.bias_source, checked.options
    orient = options.orientation
    orientations = sensor_orientations(trial, gyr1_bias_rad_s=bias1, gyr2_bias_rad_s=bias2, options=orient)
    n_used = int(_thin_indices(orientations.time_s, orient.fit_rate_hz).size)
    n_blocks = int(min(options.max_blocks, max(4, math.floor(trial.duration_s / options.min_block_s))))
    if n_used < 10 * n_blocks:
        return _unavailable(
            f"too few samples for the fit ({n_used} after thinning to {orient.fit_rate_hz:g} Hz; "
            f"{10 * n_blocks} needed)",
            options.k_sigma,
            n_used,
            start,
            bias_source=bias_source,
        )
    hinge = fit_orientation_hinge(orientations, orient)
    fit, basis = hinge._lsq, hinge._basis
    rot1, rot2 = orientations.rotations(hinge._thin)
    residual_deg = hinge.residual_rms_deg
    moving = ~detect_rest(trial)
    motion_deg = hinge.alignment_rms_deg(orientations, fit.j1, fit.j2, moving) if moving.any() else None
    angle_range = hinge.joint_angle_range_deg
    drift_deg = math.degrees(float(hinge.heading_rad.max() - hinge.heading_rad.min()))
    edges, medians, means1, means2 = hinge.window_misalignment(orientations, MISALIGNMENT_WINDOW_S)
    known = {
        "bias_source": bias_source,
        "residual_rms_deg": residual_deg,
        "motion_residual_rms_deg": motion_deg,
        "joint_angle_range_deg": angle_range,
        "heading_drift_deg": drift_deg,
        "window_edges_s": edges,
        "window_misalignment_deg": medians,
        "window_misalignment_imu1": means1,
        "window_misalignment_imu2": means2,
    }
    if angle_range < options.min_joint_angle_range_deg:
        return _unavailable(
            f"the joint bent by only {angle_range:.1f} deg (2.5-97.5 percentile range of the fitted joint "
            f"angle; at least {options.min_joint_angle_range_deg:g} deg needed): every axis fits a joint "
            "that does not bend (docs/theory.md, R1)",
            options.k_sigma,
            n_used,
            start,
            **known,
        )
    thin_time = orientations.time_s[hinge._thin]
    return _HingeStage(
        fit, basis, rot1, rot2, thin_time, float(orientations.time_s[-1]), n_blocks, known, n_used
    )


def _relative_fit(trial: Trial, checked: _Checked, start: float) -> CrossCheck | _RelativeFit:
    """The part of :func:`orientation_crosscheck` that does not depend on the estimate.

    The hinge fitted to the relative orientation (:func:`_hinge_stage`), the other pairing's fit and
    the block jackknife (:class:`_RelativeFit`), or the unavailable :class:`CrossCheck`. Kept inside
    :func:`estimation.sensor_orientations.shared_fusion` for a second estimate of the same trial.
    Only the biases, their source and the options of ``checked`` count.
    """
    options = checked.options
    stage = _hinge_stage(trial, checked, start)
    if isinstance(stage, CrossCheck):
        return stage
    fit, basis, rot1, rot2 = stage.fit, stage.basis, stage.rot1, stage.rot2
    penalty, n_blocks, n_used = options.orientation.heading_penalty, stage.n_blocks, stage.n_used
    known = dict(stage.known)
    residual_deg = known["residual_rms_deg"]

    # The other sign pairing (j1, -j2): heading first (exact for a horizontal axis), then all.
    # Its residual only decides whether the pairing is resolved (a ratio test), so its fit stops once a
    # step gains less than PAIRING_FTOL of the cost: the wrong pairing often ends in a long, nearly flat
    # valley of the heading knots where the tight tolerance takes the whole budget for a 0.2 % change.
    alt = _fit(
        rot1, rot2, basis, fit.j1, -fit.j2, fit.delta + np.pi, penalty, fit_axes=False, max_nfev=200,
        ftol=PAIRING_FTOL,
    )  # fmt: skip
    alt = _fit(rot1, rot2, basis, alt.j1, alt.j2, alt.delta, penalty, max_nfev=200, ftol=PAIRING_FTOL)
    alt_deg = _angle_of_misalignment(alt.rms_rad)
    pairing_resolved = alt_deg >= options.pairing_ratio * residual_deg and (
        alt_deg - residual_deg >= options.pairing_min_deg
    )
    known["other_pairing_rms_deg"] = alt_deg
    known["pairing_resolved"] = bool(pairing_resolved)
    known["n_blocks"] = n_blocks

    jk1, jk2, edges, sub1, sub2 = _jackknife(rot1, rot2, basis, fit, penalty, n_blocks)
    known["block_edges_s"] = np.append(stage.block_times_s[edges[:-1]], stage.end_time_s)
    std1 = math.hypot(jk1, options.systematic_std_deg)
    std2 = math.hypot(jk2, options.systematic_std_deg)
    if not (math.isfinite(std1) and math.isfinite(std2)) or max(std1, std2) > options.max_std_deg:
        return _unavailable(
            f"the relative orientation does not determine the axes (jackknife std {std1:.2g} deg for j1, "
            f"{std2:.2g} deg for j2; at most {options.max_std_deg:g} deg accepted)",
            options.k_sigma,
            n_used,
            start,
            **known,
        )

    return _RelativeFit(fit, std1, std2, sub1, sub2, known, n_used)


def orientation_crosscheck(
    trial: Trial,
    j1: np.ndarray,
    j2: np.ndarray,
    *,
    j1_std_deg: float | None = None,
    j2_std_deg: float | None = None,
    gyr1_bias_rad_s: np.ndarray | None = None,
    gyr2_bias_rad_s: np.ndarray | None = None,
    options: CrossCheckOptions | None = None,
) -> CrossCheck:
    """Check a hinge-axis estimate against a hinge fitted to the VQF relative orientation.

    Each IMU's orientation is estimated by VQF from its own gyroscope and accelerometer (6D, no
    magnetometer, the given biases removed first, VQF's bias estimation on). A hinge is fitted to the
    relative orientation allowing a slowly drifting heading offset between the two sensors' earth
    frames (module docstring, ``docs/crosscheck.md``); the fit has no initial guess and does not use
    the estimate. Its uncertainty comes from a block jackknife over contiguous pieces of the trial.

    Parameters
    ----------
    trial : Trial
    j1, j2 : array_like, shape (3,)
        The estimate to check: axes in the frames of IMU 1 and IMU 2, same physical direction.
    j1_std_deg, j2_std_deg : float, optional
        The estimate's standard deviation of each axis' angle error, degrees (e.g. the Cramer-Rao
        values of :class:`estimation.AxisEstimate`); None counts as 0.
    gyr1_bias_rad_s, gyr2_bias_rad_s : array_like, shape (3,), optional
        Gyroscope biases to subtract before the sensor fusion, rad/s.
    options : CrossCheckOptions, optional

    Returns
    -------
    CrossCheck
        ``available=False`` with a reason when the joint hardly bent or the fit leaves the axes
        undetermined.

    Raises
    ------
    HingeAxisError
        A non-Trial argument, an axis that is not 3 finite numbers (or zero), a negative std, a
        bias that is not None or 3 finite numbers.

    Examples
    --------
    >>> from design.simulator import simulate_named            # doctest: +SKIP
    >>> sim = simulate_named("random_3d", seed=0)                # doctest: +SKIP
    >>> check = orientation_crosscheck(sim.trial, sim.truth.j1, sim.truth.j2)  # doctest: +SKIP
    >>> check.agrees                                             # doctest: +SKIP
    True
    """
    start = time.perf_counter()
    trial = _check_trial(trial)
    options = CrossCheckOptions() if options is None else options
    if not isinstance(options, CrossCheckOptions):
        raise HingeAxisError(f"options must be a CrossCheckOptions; got {type(options).__name__}")
    je1, je2 = _check_axis("j1", j1), _check_axis("j2", j2)
    std_e1, std_e2 = _check_std("j1_std_deg", j1_std_deg), _check_std("j2_std_deg", j2_std_deg)
    bias1, bias2, bias_source = resolve_gyro_biases(trial, gyr1_bias_rad_s, gyr2_bias_rad_s)
    checked = _Checked(je1, je2, std_e1, std_e2, bias1, bias2, bias_source, options)
    with shared_fusion():
        variants = shared_fusion_inputs(trial)
        if len(variants) == 1:
            return _recorded_crosscheck(trial, checked, start)
        # A sensor-fusion orientation needs right-handed frames (estimation.frame_check): of the
        # readings of the data, the one whose relative orientation fits a hinge best. They are ranked
        # by the hinge fit alone; the other pairing and the jackknife are made for the best only.
        residuals = [_stage_residual_deg(_variant_stage(variant, checked)) for variant in variants]
        first, second = sorted(range(len(variants)), key=residuals.__getitem__)[:2]
        best = _mapped_crosscheck(variants[first], checked)
        if math.isfinite(residuals[first]) and math.isfinite(residuals[second]):
            if residuals[second] <= ALIKE_RESIDUAL_RATIO * residuals[first] + ALIKE_RESIDUAL_DEG:
                best = dataclasses.replace(best, frame_note=variants[0].undecided_note)
        return best


def _recorded_crosscheck(trial: Trial, checked: _Checked, start: float) -> CrossCheck:
    """:func:`orientation_crosscheck` of the data as they are, their frames taken as right-handed.

    ``start``: the :func:`time.perf_counter` reading the reported wall time counts from.
    """
    je1, je2, std_e1, std_e2, _, _, _, options = checked
    key = ("orientation_crosscheck", *_fit_key(trial, checked))
    fitted = shared_result(key, lambda: _relative_fit(trial, checked, start))
    if isinstance(fitted, CrossCheck):
        return dataclasses.replace(fitted, wall_time_s=time.perf_counter() - start)
    fit, std1, std2 = fitted.fit, fitted.std1_deg, fitted.std2_deg
    sub1, sub2, n_used = fitted.jackknife1, fitted.jackknife2, fitted.n_used
    known = dict(fitted.known)
    pairing_resolved = known["pairing_resolved"]
    # Match the estimate's global sign; an unresolved pairing follows the estimate too.
    c1, c2 = fit.j1.copy(), fit.j2.copy()
    if float(c1 @ je1) < 0.0:
        c1, c2 = -c1, -c2
    same_pairing = float(c2 @ je2) >= 0.0
    pairing_agrees: bool | None = bool(same_pairing) if pairing_resolved else None
    if not pairing_resolved and not same_pairing:
        c2 = -c2
    known["jackknife_j1"] = sub1 * (1.0 if float(c1 @ fit.j1) >= 0.0 else -1.0)
    known["jackknife_j2"] = sub2 * (1.0 if float(c2 @ fit.j2) >= 0.0 else -1.0)
    angle1, angle2 = axis_angle_deg(c1, je1), axis_angle_deg(c2, je2)
    comb1 = math.hypot(std1, std_e1 or 0.0)
    comb2 = math.hypot(std2, std_e2 or 0.0)
    within = angle1 <= options.k_sigma * comb1 and angle2 <= options.k_sigma * comb2
    agrees = bool(within and pairing_agrees is not False)
    message = _message(agrees, within, pairing_agrees, (angle1, angle2), (comb1, comb2), options.k_sigma)
    logger.info("orientation cross-check: %s", message)
    return CrossCheck(
        available=True,
        reason="",
        message=message,
        agrees=agrees,
        j1=c1,
        j2=c2,
        j1_angle_deg=angle1,
        j2_angle_deg=angle2,
        j1_std_deg=std1,
        j2_std_deg=std2,
        j1_combined_std_deg=comb1,
        j2_combined_std_deg=comb2,
        k_sigma=options.k_sigma,
        pairing_agrees=pairing_agrees,
        n_samples_used=n_used,
        wall_time_s=time.perf_counter() - start,
        **known,
    )
