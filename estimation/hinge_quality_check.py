"""How hinge-like is this joint? Off-axis relative rotation and constraint residuals against the noise.

Three numbers, each for the given axes (see ``docs/crosscheck.md``):

(a) **Off-axis rotation.** The relative angular velocity in the frame of IMU 2,
    ``w_rel = w2 - R21(t) w1``, is ``d(alpha)/dt j2`` for a hinge. ``R21`` comes from the VQF
    orientations of both sensors and the heading offset between their earth frames of the hinge that
    best fits the relative orientation (:func:`estimation.crosscheck.fit_orientation_hinge`), so that
    a wrong axis does not distort it. The part of ``w_rel`` perpendicular to ``j2`` is what a
    hinge cannot do: its RMS (rad/s) and its share of the RMS relative rate (percent), both with the
    white-noise contribution removed (``4 s_g^2`` perpendicular, ``6 s_g^2`` in total).
(b) **Gyroscope residual against the noise.** ``h1 = |w1 x j1| - |w2 x j2|``: its RMS over the RMS
    expected from white gyroscope noise alone. Under a hinge both norms are Rice-distributed about the
    same perpendicular rate ``m``, so ``E[h1^2] = 2 var_Rice(m, s_g) + 2 (e m)^2`` (``e`` the relative
    gyroscope error of the noise model): about ``2 s_g^2`` (the ``s1^2 + s2^2`` of the linearised residual)
    when the perpendicular rate is large, ``(4 - pi) s_g^2`` where it vanishes.
(c) **Accelerometer residual against the noise.** ``h2 = j1'a1 - j2'a2`` (its mean, the projected
    accelerometer biases, removed within the bound of the noise model) over ``sqrt(2) s_a`` on the
    *slow moving* samples: both sensors moving (not at rest), the unmodelled acceleration bound
    ``L (|dw/dt| + |w|^2)`` of each sensor below its accelerometer noise, and ``|a|`` within
    ``3 s_a + acc_bias_m_s2`` of g.

The verdict uses (a), the only scale-free number; (b) and (c) are reported with it.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from typing import Any

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.special import i0e, i1e

from estimation.crosscheck import _check_axis
from estimation.crosscheck_options import OrientationOptions, _check_number
from estimation.exceptions import HingeAxisError, OptionsError
from estimation.frame_check import mirrored, shared_fusion_inputs
from estimation.noise import NoiseModel
from estimation.orientation_hinge import fit_orientation_hinge
from estimation.preprocessing import detect_rest
from estimation.saturation import REACH_UNFILTERED, find_saturation
from estimation.sensor_orientations import _check_trial, resolve_gyro_biases, sensor_orientations
from estimation.serialization import fields_as_dict
from estimation.trial import GRAVITY_M_S2, Trial

#: The channel of the hinge quality check (named after the public function, not this file).
logger = logging.getLogger("estimation.hinge_quality")

HINGE = "hinge"
APPROXIMATE = "approximate"
NOT_HINGE = "not_hinge"
UNDETERMINED = "undetermined"
QUALITY_VERDICTS = (HINGE, APPROXIMATE, NOT_HINGE, UNDETERMINED)

#: Moving-average window of the squared perpendicular rates that estimate the noise-free ``m``, s.
_RICE_WINDOW_S = 0.05


@dataclasses.dataclass(frozen=True, kw_only=True)
class HingeQualityOptions:
    """Thresholds of :func:`hinge_quality`.

    Parameters
    ----------
    orientation : OrientationOptions
        Sensor fusion and heading-offset model (shared with the cross-check).
    hinge_max_off_axis_percent : float, default 10.0
        Up to this off-axis share of the relative rotation the joint "behaves like a hinge", percent.
        Rigidly mounted IMUs on a mechanical hinge give 1-5 %, noise-only simulations about 0 %.
    approximate_max_off_axis_percent : float, default 30.0
        Up to this it is "approximately a hinge"; above it "not hinge-like", percent. An axis 30 deg
        off gives about 50 %; IMUs on foam about 40-55 %.
    min_relative_rms_rad_s : float, default 0.05
        Least RMS relative rotation rate (noise removed), rad/s; below it the segments hardly rotated
        relative to each other and the verdict is "undetermined".
    residual_ratio_warn : float, default 3.0
        A residual-to-noise ratio above this is named in the reasons.
    smoothing_s : float, default 0.2
        Moving-average window for the rates and angular accelerations that select slow samples, s.
    min_slow_samples : int, default 20
        Fewest slow moving samples for the accelerometer ratio (None with fewer).
    """

    orientation: OrientationOptions = dataclasses.field(default_factory=OrientationOptions)
    hinge_max_off_axis_percent: float = 10.0
    approximate_max_off_axis_percent: float = 30.0
    min_relative_rms_rad_s: float = 0.05
    residual_ratio_warn: float = 3.0
    smoothing_s: float = 0.2
    min_slow_samples: int = 20

    def __post_init__(self) -> None:
        owner = "HingeQualityOptions"
        if not isinstance(self.orientation, OrientationOptions):
            raise OptionsError(
                f"{owner}.orientation must be an OrientationOptions; got {type(self.orientation).__name__}"
            )
        for name in (
            "hinge_max_off_axis_percent",
            "approximate_max_off_axis_percent",
            "min_relative_rms_rad_s",
            "residual_ratio_warn",
            "smoothing_s",
        ):
            object.__setattr__(self, name, _check_number(owner, name, getattr(self, name)))
        if self.approximate_max_off_axis_percent < self.hinge_max_off_axis_percent:
            raise OptionsError(
                f"{owner}.approximate_max_off_axis_percent must be >= hinge_max_off_axis_percent "
                f"({self.hinge_max_off_axis_percent:g}); got {self.approximate_max_off_axis_percent:g}"
            )
        count = self.min_slow_samples
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise OptionsError(f"{owner}.min_slow_samples must be an integer >= 1; got {count!r}")


@dataclasses.dataclass(frozen=True)
class HingeQuality:
    """How well one hinge with the given axes explains the data.

    Attributes
    ----------
    verdict : {"hinge", "approximate", "not_hinge", "undetermined"}
        Category from the off-axis share (thresholds in :class:`HingeQualityOptions`).
    message : str
        The verdict in words: "behaves like a hinge", "approximately a hinge: X % of the relative
        rotation is off-axis", "not hinge-like: ...", or why it is undetermined.
    reasons : tuple of str
        The numbers behind it, in plain words.
    off_axis_percent : float or None
        RMS of the relative angular velocity perpendicular to j2 over the RMS relative angular
        velocity, noise removed, percent; None when the segments hardly rotated relative to each other.
    off_axis_rms_rad_s : float
        RMS of the perpendicular part, noise removed, rad/s.
    relative_rms_rad_s : float
        RMS relative angular velocity, noise removed, rad/s.
    alignment_rms_deg : float
        RMS angle between the axis seen from both sensors in the earth frame (``R1 j1`` against
        ``Rz(delta) R2 j2``, with the heading offset of the best-fitting orientation hinge), degrees;
        sign-blind (``j2`` takes that hinge's pairing; the accelerometer ratio sees a wrong pairing).
    gyr_residual_rms_rad_s : float
        RMS of ``|w1 x j1| - |w2 x j2|``, rad/s.
    gyr_expected_rms_rad_s : float
        Its RMS expected from white gyroscope noise (and the noise model's relative error), rad/s.
    gyr_residual_ratio : float
        ``gyr_residual_rms_rad_s / gyr_expected_rms_rad_s``: about 1 when the hinge and the noise model fit.
    acc_residual_rms_m_s2 : float or None
        RMS of ``j1'a1 - j2'a2`` minus its (bounded) mean over the slow moving samples, m/s^2.
    acc_expected_rms_m_s2 : float
        ``sqrt(2) s_a``, m/s^2.
    acc_residual_ratio : float or None
        Their ratio; None with fewer than ``min_slow_samples`` slow moving samples.
    acc_offset_m_s2 : float or None
        The removed mean of the accelerometer residual, m/s^2.
    n_slow_samples : int
        Slow moving samples used for the accelerometer ratio.
    gyr1_bias_rad_s, gyr2_bias_rad_s : ndarray, shape (3,)
        Biases removed from the rates, rad/s (given, estimated from the rest phases, or VQF's
        median estimate).
    bias_source : {"given", "rest", "vqf"}
        Where the biases come from: ``"given"`` when both were passed to :func:`hinge_quality`;
        ``"rest"`` when they were omitted and estimated from the trial's rest phases
        (:func:`estimation.preprocessing.estimate_gyro_bias`, via
        :func:`estimation.sensor_orientations.resolve_gyro_biases`); ``"vqf"`` when they were omitted
        and the trial has too little rest, so the median of VQF's own bias estimate is removed.
    noise : NoiseModel
        The noise model of the ratios.
    wall_time_s : float
        Time spent, s.
    """

    verdict: str
    message: str
    reasons: tuple[str, ...]
    off_axis_percent: float | None
    off_axis_rms_rad_s: float
    relative_rms_rad_s: float
    alignment_rms_deg: float
    gyr_residual_rms_rad_s: float
    gyr_expected_rms_rad_s: float
    gyr_residual_ratio: float
    acc_residual_rms_m_s2: float | None
    acc_expected_rms_m_s2: float
    acc_residual_ratio: float | None
    acc_offset_m_s2: float | None
    n_slow_samples: int
    gyr1_bias_rad_s: np.ndarray
    gyr2_bias_rad_s: np.ndarray
    bias_source: str
    noise: NoiseModel
    wall_time_s: float

    @property
    def off_axis_rms_deg_s(self) -> float:
        """The off-axis RMS rate in deg/s (for reports)."""
        return math.degrees(self.off_axis_rms_rad_s)

    def summary(self) -> str:
        """A short human-readable report."""
        lines = [f"Hinge quality: {self.message}"]
        if self.off_axis_percent is not None:
            lines.append(
                f"  Off-axis relative rotation: {self.off_axis_percent:.1f} % ({self.off_axis_rms_deg_s:.2f} "
                f"deg/s RMS of {math.degrees(self.relative_rms_rad_s):.1f} deg/s)"
            )
        lines.append(f"  Axis alignment in the earth frame: {self.alignment_rms_deg:.2f} deg RMS")
        lines.append(
            f"  Gyroscope residual: {self.gyr_residual_rms_rad_s:.4g} rad/s RMS, "
            f"{self.gyr_residual_ratio:.3g} x the white-noise level {self.gyr_expected_rms_rad_s:.3g} rad/s"
        )
        if self.acc_residual_ratio is None:
            lines.append(f"  Accelerometer residual: too few slow moving samples ({self.n_slow_samples})")
        else:
            lines.append(
                f"  Accelerometer residual ({self.n_slow_samples} slow moving samples): "
                f"{self.acc_residual_rms_m_s2:.4g} m/s^2 RMS, {self.acc_residual_ratio:.3g} x the "
                f"white-noise level {self.acc_expected_rms_m_s2:.3g} m/s^2 (offset "
                f"{self.acc_offset_m_s2:+.3g} m/s^2 removed)"
            )
        lines.extend(f"    - {reason}" for reason in self.reasons)
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """All fields as JSON-serialisable values (arrays become lists, the noise model a dict)."""
        out = fields_as_dict(self)
        out["off_axis_rms_deg_s"] = self.off_axis_rms_deg_s
        return out


def rice_variance(m: np.ndarray, sigma: float) -> np.ndarray:
    """Variance of the norm of a 2D vector ``m + n``, ``n ~ N(0, sigma^2 I)``, per sample (Rice).

    Parameters
    ----------
    m : ndarray
        Norm of the noise-free vector (any unit, e.g. rad/s).
    sigma : float
        Standard deviation of each noise component, same unit.

    Returns
    -------
    ndarray
        ``m^2 + 2 sigma^2 - E[|m + n|]^2`` in the unit squared: ``(2 - pi/2) sigma^2`` at ``m = 0``,
        tending to ``sigma^2`` for ``m >> sigma``.
    """
    m = np.asarray(m, dtype=np.float64)
    s2 = sigma * sigma
    x = m * m / (2.0 * s2)
    half = 0.5 * x
    # Laguerre L_1/2(-x) e^{-x/2} = (1 + x) I0(x/2) e^{-x/2} + x I1(x/2) e^{-x/2}
    laguerre = (1.0 + x) * i0e(half) + x * i1e(half)
    mean = sigma * math.sqrt(math.pi / 2.0) * laguerre
    var = m * m + 2.0 * s2 - mean * mean
    return np.where(m > 20.0 * sigma, s2, np.maximum(var, 0.0))


def _relative_rate_ms(rates12: np.ndarray, gyr2: np.ndarray, j2: np.ndarray, noise: NoiseModel):
    """Mean squares of ``w_rel = w2 - R21 w1`` across ``j2`` and in all, white noise removed, rad^2/s^2.

    A function of its own so that its (N, 3) temporaries go before (b) and (c) start.
    """
    w_rel = gyr2 - rates12
    del rates12
    along = w_rel @ j2
    perp = w_rel - along[:, None] * j2
    s2 = noise.gyr_noise_rad_s**2
    perp_ms = max(float(np.mean(np.einsum("ij,ij->i", perp, perp))) - 4.0 * s2, 0.0)
    total_ms = max(float(np.mean(np.einsum("ij,ij->i", w_rel, w_rel))) - 6.0 * s2, 0.0)
    return perp_ms, total_ms


def _perp_norm(w: np.ndarray, j: np.ndarray) -> np.ndarray:
    return np.sqrt(np.maximum(np.einsum("ij,ij->i", w, w) - (w @ j) ** 2, 0.0))


def _gyro_ratio(gyr1, gyr2, j1, j2, noise: NoiseModel, window: int) -> tuple[float, float, float]:
    x1, x2 = _perp_norm(gyr1, j1), _perp_norm(gyr2, j2)
    h1 = x1 - x2
    s = noise.gyr_noise_rad_s
    # E[x^2] = m^2 + 2 s^2; a short moving average keeps the clipping at zero from biasing m upwards
    mean_square = uniform_filter1d(0.5 * (x1 * x1 + x2 * x2), window, mode="nearest")
    m2 = np.maximum(mean_square - 2.0 * s * s, 0.0)
    m = np.sqrt(m2)
    expected = 2.0 * rice_variance(m, s) + 2.0 * (noise.gyr_relative_error**2) * m2
    rms = math.sqrt(float(np.mean(h1 * h1)))
    expected_rms = math.sqrt(float(np.mean(expected)))
    return rms, expected_rms, rms / expected_rms


def _acc_ratio(trial: Trial, gyr1, gyr2, j1, j2, noise: NoiseModel, options: HingeQualityOptions):
    size = max(1, int(round(options.smoothing_s * trial.sampling_rate_hz)))
    period = 1.0 / trial.sampling_rate_hz
    slow = ~detect_rest(trial)
    tol = 3.0 * noise.acc_noise_m_s2 + noise.acc_bias_m_s2
    for acc, gyr in ((trial.acc1, gyr1), (trial.acc2, gyr2)):
        smooth = uniform_filter1d(gyr, size, axis=0, mode="nearest")
        dsmooth = np.gradient(smooth, period, axis=0)
        bound = noise.lever_arm_m * (np.linalg.norm(dsmooth, axis=1) + np.einsum("ij,ij->i", smooth, smooth))
        slow &= bound <= noise.acc_noise_m_s2
        slow &= np.abs(np.linalg.norm(acc, axis=1) - GRAVITY_M_S2) <= tol
    n_slow = int(slow.sum())
    expected = math.sqrt(2.0) * noise.acc_noise_m_s2
    if n_slow < options.min_slow_samples:
        return None, expected, None, None, n_slow
    h2 = trial.acc1[slow] @ j1 - trial.acc2[slow] @ j2
    offset = float(np.clip(np.mean(h2), -noise.max_acc_offset_m_s2, noise.max_acc_offset_m_s2))
    rms = math.sqrt(float(np.mean((h2 - offset) ** 2)))
    return rms, expected, rms / expected, offset, n_slow


def _verdict(off_axis: float | None, relative_rms: float, options: HingeQualityOptions) -> tuple[str, str]:
    if off_axis is None:
        return UNDETERMINED, (
            f"undetermined: the segments hardly rotated relative to each other (RMS relative rate "
            f"{relative_rms:.3g} rad/s, at least {options.min_relative_rms_rad_s:g} rad/s needed)"
        )
    if off_axis <= options.hinge_max_off_axis_percent:
        return HINGE, f"behaves like a hinge ({off_axis:.1f} % of the relative rotation is off-axis)"
    if off_axis <= options.approximate_max_off_axis_percent:
        return APPROXIMATE, f"approximately a hinge: {off_axis:.0f} % of the relative rotation is off-axis"
    return NOT_HINGE, (
        f"not hinge-like: {off_axis:.0f} % of the relative rotation is off-axis (non-rigid mounting, a "
        "joint with more than one degree of freedom, or axes far from the true ones)"
    )


def hinge_quality(
    trial: Trial,
    j1: np.ndarray,
    j2: np.ndarray,
    *,
    gyr1_bias_rad_s: np.ndarray | None = None,
    gyr2_bias_rad_s: np.ndarray | None = None,
    noise: NoiseModel | None = None,
    options: HingeQualityOptions | None = None,
) -> HingeQuality:
    """Judge how hinge-like the joint is at the axes (j1, j2).

    Parameters
    ----------
    trial : Trial
    j1, j2 : array_like, shape (3,)
        Axes in the frames of IMU 1 and IMU 2, same physical direction (e.g. an estimate).
    gyr1_bias_rad_s, gyr2_bias_rad_s : array_like, shape (3,), optional
        Gyroscope biases to subtract, rad/s. When both are omitted they are estimated from the rest
        phases (:func:`estimation.crosscheck.resolve_gyro_biases`), and without rest the median of
        VQF's own bias estimate is subtracted.
    noise : NoiseModel, optional
        White-noise model of the ratios (default ``NoiseModel()``).
    options : HingeQualityOptions, optional

    Returns
    -------
    HingeQuality

    Raises
    ------
    HingeAxisError
        A non-Trial argument, axes that are not 3 finite non-zero numbers, biases that are not None or 3
        finite numbers, or only one of the two biases given.
    """
    start = time.perf_counter()
    trial = _check_trial(trial)
    options = HingeQualityOptions() if options is None else options
    if not isinstance(options, HingeQualityOptions):
        raise HingeAxisError(f"options must be a HingeQualityOptions; got {type(options).__name__}")
    noise = NoiseModel() if noise is None else noise
    if not isinstance(noise, NoiseModel):
        raise HingeAxisError(f"noise must be an estimation.NoiseModel; got {type(noise).__name__}")
    j1, j2 = _check_axis("j1", j1), _check_axis("j2", j2)
    bias1, bias2, source = resolve_gyro_biases(trial, gyr1_bias_rad_s, gyr2_bias_rad_s)
    variants = shared_fusion_inputs(trial)
    if len(variants) > 1:
        # A sensor-fusion orientation needs right-handed frames; every figure is a length, an angle or
        # a ratio, which every reading keeps (estimation.frame_check). The best hinge fit is kept.
        judged = []
        for variant in variants:
            (a1, a2), (r1, r2) = variant.axis_maps, variant.rate_maps
            read = (mirrored(bias1, r1), mirrored(bias2, r2), source if bias1 is not None else None)
            judged.append(
                _recorded_quality(
                    variant.trial, mirrored(j1, a1), mirrored(j2, a2), read,
                    noise=noise, options=options, start=time.perf_counter(),
                )
            )  # fmt: skip
        return min(judged, key=lambda q: q.alignment_rms_deg)
    return _recorded_quality(trial, j1, j2, (bias1, bias2, source), noise=noise, options=options, start=start)


def _recorded_quality(
    trial: Trial,
    j1: np.ndarray,
    j2: np.ndarray,
    biases: tuple[np.ndarray | None, np.ndarray | None, str | None],
    *,
    noise: NoiseModel,
    options: HingeQualityOptions,
    start: float,
) -> HingeQuality:
    """:func:`hinge_quality` of the data as they are, their frames taken as right-handed.

    ``biases``: each gyroscope's bias to subtract (rad/s) and where they came from
    (:func:`estimation.crosscheck.resolve_gyro_biases`); ``start``: ``time.perf_counter()`` when the
    judgement began.
    """
    bias1, bias2, source = biases
    orient = sensor_orientations(
        trial, gyr1_bias_rad_s=bias1, gyr2_bias_rad_s=bias2, options=options.orientation
    )
    gyr1, gyr2 = orient.gyr1, orient.gyr2
    if bias1 is None:
        bias1, bias2, source = orient.vqf_bias1_rad_s, orient.vqf_bias2_rad_s, "vqf"
        gyr1, gyr2 = gyr1 - bias1, gyr2 - bias2

    # (a) relative angular velocity in the frame of IMU 2, w_rel = w2 - R21 w1, with R21 from the
    # hinge that best fits the relative orientation (so a wrong axis does not distort R21)
    hinge = fit_orientation_hinge(orient, options.orientation)
    rates12 = hinge.relative_rates(orient, gyr1)
    rates1, rates2 = gyr1, gyr2
    saturation = find_saturation(trial.stacked_signals)
    if saturation is not None:
        # A rate at the sensor's range limit is not the segment's: it would count as off-axis rotation.
        kept = ~saturation.excluded(REACH_UNFILTERED)
        rates12, rates1, rates2 = rates12[kept], gyr1[kept], gyr2[kept]
    perp_ms, total_ms = _relative_rate_ms(rates12, rates2, j2, noise)
    relative_rms = math.sqrt(total_ms)
    off_axis = None
    if relative_rms >= options.min_relative_rms_rad_s:
        off_axis = 100.0 * math.sqrt(min(perp_ms / total_ms, 1.0))
    matched = j2 if float(hinge.j1 @ j1) * float(hinge.j2 @ j2) >= 0.0 else -j2
    alignment_deg = hinge.alignment_rms_deg(orient, j1, matched)

    # (b), (c) constraint residuals against the white-noise model
    window = max(1, int(round(_RICE_WINDOW_S * trial.sampling_rate_hz)))
    gyr_rms, gyr_expected, gyr_ratio = _gyro_ratio(rates1, rates2, j1, j2, noise, window)
    acc_rms, acc_expected, acc_ratio, acc_offset, n_slow = _acc_ratio(
        trial, gyr1, gyr2, j1, j2, noise, options
    )

    verdict, message = _verdict(off_axis, relative_rms, options)
    reasons = []
    if saturation is not None:
        reasons.append(
            f"values at a sensor's range limit ({saturation.describe()}): left out of the rates, but the "
            "sensor-fusion orientations miss the rotation beyond the limit, so the off-axis share and the "
            "alignment overstate how far the joint is from a hinge"
        )
    if off_axis is not None:
        reasons.append(
            f"{off_axis:.1f} % of the relative rotation rate ({math.degrees(math.sqrt(perp_ms)):.2f} of "
            f"{math.degrees(relative_rms):.1f} deg/s RMS) is perpendicular to the axis "
            f"(hinge up to {options.hinge_max_off_axis_percent:g} %, approximately up to "
            f"{options.approximate_max_off_axis_percent:g} %)"
        )
    reasons.append(
        f"seen from both sensors, the axis is aligned to {alignment_deg:.2f} deg RMS in the earth frame"
    )
    if gyr_ratio > options.residual_ratio_warn:
        reasons.append(
            f"the gyroscope constraint residual is {gyr_ratio:.3g} x its white-noise level: model errors "
            "(non-rigid mounting, timing, scale factors) or a noise model that is too optimistic"
        )
    if acc_ratio is not None and acc_ratio > options.residual_ratio_warn:
        reasons.append(
            f"the accelerometer constraint residual on slow samples is {acc_ratio:.3g} x its white-noise "
            "level: unmodelled accelerations, accelerometer errors or a joint that is not a hinge"
        )
    logger.info("hinge quality: %s", message)
    return HingeQuality(
        verdict=verdict,
        message=message,
        reasons=tuple(reasons),
        off_axis_percent=off_axis,
        off_axis_rms_rad_s=math.sqrt(perp_ms),
        relative_rms_rad_s=relative_rms,
        alignment_rms_deg=alignment_deg,
        gyr_residual_rms_rad_s=gyr_rms,
        gyr_expected_rms_rad_s=gyr_expected,
        gyr_residual_ratio=gyr_ratio,
        acc_residual_rms_m_s2=acc_rms,
        acc_expected_rms_m_s2=acc_expected,
        acc_residual_ratio=acc_ratio,
        acc_offset_m_s2=acc_offset,
        n_slow_samples=n_slow,
        gyr1_bias_rad_s=np.array(bias1, dtype=np.float64),
        gyr2_bias_rad_s=np.array(bias2, dtype=np.float64),
        bias_source=source,
        noise=noise,
        wall_time_s=time.perf_counter() - start,
    )
