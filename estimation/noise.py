"""The sensor noise model and the residual variances it implies (docs/theory.md sections 2 and 6).

Every residual weight in hingeaxis is ``1 / variance`` with the variance propagated from this model,
so the objective is a chi-square-like sum: about one unit per sample at the truth.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from estimation.exceptions import OptionsError
from estimation.trial import GRAVITY_M_S2


def _check_positive(owner: str, name: str, value: float, *, allow_zero: bool = False) -> None:
    ok = np.isfinite(value) and (value >= 0.0 if allow_zero else value > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise OptionsError(f"{owner}.{name} must be finite and {bound}; got {value!r}")


@dataclasses.dataclass(frozen=True, kw_only=True)
class NoiseModel:
    """White-noise model of both IMUs and the bound on unmodelled accelerations.

    Defaults describe a typical consumer MEMS IMU sampled at 50-200 Hz.

    Parameters
    ----------
    gyr_noise_rad_s : float, default 0.005
        Standard deviation of the gyroscope white noise per sample and axis, rad/s (about 0.3 deg/s).
    acc_noise_m_s2 : float, default 0.03
        Standard deviation of the accelerometer white noise per sample and axis, m/s^2.
    lever_arm_m : float, default 0.25
        Typical distance of a sensor from the joint, m. It bounds the tangential and centripetal
        acceleration ``|dw/dt x r + w x (w x r)| <= L (|dw/dt| + |w|^2)`` that breaks the
        accelerometer constraint, and so down-weights accelerometer samples during fast motion.
    acc_bias_m_s2 : float, default 0.1
        Largest plausible accelerometer bias of one sensor, m/s^2. The accelerometer residual may carry a
        constant offset up to ``2 * acc_bias_m_s2`` at no cost (a bounded nuisance parameter), so biases
        neither tilt the axes nor fake a resolved sign pairing.
    gyr_relative_error : float, default 0.0
        Relative gyroscope error (scale factor, misalignment, non-rigid mounting), dimensionless; adds
        ``(2 e |P w|^2)^2`` to the gyroscope residual variance of each sensor.
    gyr_bias_rad_s : float, default 0.02
        Standard deviation per axis of a gyroscope bias left in the data when none could be removed
        (bias removal on, but no rest phase found), rad/s; 0.02 rad/s (about 1 deg/s) is a typical
        consumer MEMS turn-on bias. The axes' response to such a bias is added to the reported
        standard deviations (:mod:`estimation.bias_sensitivity`); 0 leaves them out.

    Notes
    -----
    The residual weights leave out gyroscope bias (removed separately from rest phases; what is left of
    it enters the reported standard deviations), accelerometer bias, soft-tissue motion and timing
    errors.
    """

    gyr_noise_rad_s: float = 0.005
    acc_noise_m_s2: float = 0.03
    lever_arm_m: float = 0.25
    acc_bias_m_s2: float = 0.1
    gyr_relative_error: float = 0.0
    gyr_bias_rad_s: float = 0.02

    @property
    def max_acc_offset_m_s2(self) -> float:
        """Bound on the constant offset of the accelerometer residual, ``2 * acc_bias_m_s2`` (m/s^2)."""
        return 2.0 * self.acc_bias_m_s2

    def __post_init__(self) -> None:
        _check_positive("NoiseModel", "gyr_noise_rad_s", self.gyr_noise_rad_s)
        _check_positive("NoiseModel", "acc_noise_m_s2", self.acc_noise_m_s2)
        _check_positive("NoiseModel", "lever_arm_m", self.lever_arm_m, allow_zero=True)
        _check_positive("NoiseModel", "acc_bias_m_s2", self.acc_bias_m_s2, allow_zero=True)
        _check_positive("NoiseModel", "gyr_relative_error", self.gyr_relative_error, allow_zero=True)
        _check_positive("NoiseModel", "gyr_bias_rad_s", self.gyr_bias_rad_s, allow_zero=True)


def gyro_variance_from_perpendicular(perp1: np.ndarray, perp2: np.ndarray, noise: NoiseModel) -> np.ndarray:
    """Variance of the squared gyroscope residual from ``|P1 w1|^2`` and ``|P2 w2|^2`` (rad^4/s^4).

    ``r = |w1|^2 - (w1'j1)^2 - |w2|^2 + (w2'j2)^2`` has derivative ``2 P_i w_i`` with respect to
    ``w_i`` (``P_i = I - j_i j_i'``), so to first order ``var r = 4 s^2 (|P1 w1|^2 + |P2 w2|^2)``;
    the quadratic noise term ``|P_i n_i|^2`` adds ``4 s^4`` per sensor, which keeps the variance positive
    where the rates are parallel to the axes (docs/theory.md section 6, weighting).

    ``perp1``, ``perp2`` are computed from measured rates, whose noise adds ``2 s^2`` to each on
    average (``E |P (w + n)|^2 = |P w|^2 + 2 s^2``); the first-order term uses ``max(perp - 2 s^2, 0)``,
    the unbiased estimate of the noise-free value. At the kink (a segment rotating about the axis
    itself, or at rest) the measured value is noise only, and the biased form would overstate the
    variance threefold (``24 s^4`` against the true ``8 s^4``).
    """
    s2 = noise.gyr_noise_rad_s**2
    true1 = np.maximum(perp1 - 2.0 * s2, 0.0)
    true2 = np.maximum(perp2 - 2.0 * s2, 0.0)
    var = 4.0 * s2 * (true1 + true2) + 8.0 * s2 * s2
    if noise.gyr_relative_error > 0.0:
        var = var + (2.0 * noise.gyr_relative_error) ** 2 * (true1**2 + true2**2)
    return var


def gyro_residual_variance(
    gyr1: np.ndarray, gyr2: np.ndarray, j1: np.ndarray, j2: np.ndarray, noise: NoiseModel
) -> np.ndarray:
    """Variance of the squared gyroscope residual at axes (j1, j2), rad^4/s^4, shape (N,).

    See :func:`gyro_variance_from_perpendicular`; ``gyr1, gyr2`` are (N, 3) rates in rad/s.
    """
    perp1 = np.maximum(np.einsum("ij,ij->i", gyr1, gyr1) - (gyr1 @ j1) ** 2, 0.0)
    perp2 = np.maximum(np.einsum("ij,ij->i", gyr2, gyr2) - (gyr2 @ j2) ** 2, 0.0)
    return gyro_variance_from_perpendicular(perp1, perp2, noise)


def gyro_prior_variance(gyr1: np.ndarray, gyr2: np.ndarray, noise: NoiseModel) -> np.ndarray:
    """Axis-free start value of :func:`gyro_residual_variance` (shape (N,)).

    Replaces ``|P_i w_i|^2`` by its average ``2/3 |w_i|^2`` over axes uniform on the sphere.
    """
    perp1 = 2.0 / 3.0 * np.einsum("ij,ij->i", gyr1, gyr1)
    perp2 = 2.0 / 3.0 * np.einsum("ij,ij->i", gyr2, gyr2)
    return gyro_variance_from_perpendicular(perp1, perp2, noise)


def acc_residual_variance(
    acc1: np.ndarray,
    gyr1: np.ndarray,
    dgyr1: np.ndarray,
    acc2: np.ndarray,
    gyr2: np.ndarray,
    dgyr2: np.ndarray,
    noise: NoiseModel,
) -> np.ndarray:
    """Variance of the accelerometer residual ``j1'a1 - j2'a2``, m^2/s^4, shape (N,).

    White noise contributes ``2 s_a^2``; the unmodelled acceleration of each sensor contributes the
    square of a bound on its magnitude: ``(|a_i| - g)^2`` (what the norm reveals) plus
    ``L^2 (|dw_i/dt| + |w_i|^2)^2`` (tangential and centripetal terms at lever arm L). Samples where the
    sensors accelerate are thereby down-weighted (Olsson et al. 2019; docs/theory.md section 6).

    Parameters
    ----------
    acc1, acc2 : ndarray, shape (N, 3)
        Specific forces, m/s^2.
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rates, rad/s.
    dgyr1, dgyr2 : ndarray, shape (N, 3)
        Angular accelerations, rad/s^2.
    noise : NoiseModel
    """
    var = np.full(acc1.shape[0], 2.0 * noise.acc_noise_m_s2**2)
    length2 = noise.lever_arm_m**2
    for acc, gyr, dgyr in ((acc1, gyr1, dgyr1), (acc2, gyr2, dgyr2)):
        dev = np.sqrt(np.einsum("ij,ij->i", acc, acc)) - GRAVITY_M_S2
        lever = np.sqrt(np.einsum("ij,ij->i", dgyr, dgyr)) + np.einsum("ij,ij->i", gyr, gyr)
        var += dev * dev + length2 * lever * lever
    return var


def mount_tilt_variance(acc: np.ndarray, tilt_rad: float) -> np.ndarray:
    """Variance the accelerometer residual gains from sensors tilting on their mounts, m^2/s^4, (N,).

    A sensor tilted by a small rotation ``d`` relative to its segment measures ``a - d x a``, so its
    projection on the axis errs by ``d'(a x j)``. With ``d`` isotropic, of variance ``c^2`` per
    component, that is ``c^2 |a x j|^2 <= c^2 |a|^2``; the axis in that sensor's frame then moves by
    ``d x j``, of mean square ``2 c^2``. Two sensors tilting independently turn the axis as the one sees
    it against the other by ``tilt_rad`` RMS where ``tilt_rad^2 = 4 c^2``: the residual ``j1'a1 - j2'a2``
    gains at most ``tilt_rad^2 (|a1|^2 + |a2|^2) / 4`` (docs/theory.md section 6, weighting). The bound
    needs no axes, as the other terms of :func:`acc_residual_variance` do not.

    Parameters
    ----------
    acc : ndarray, shape (6, N)
        Specific forces of IMU 1 and IMU 2 (either sign), one sample per column, m/s^2
        (:attr:`estimation.moments.Features.acc`).
    tilt_rad : float
        RMS angle between the axis as the two sensors see it (the axis wander), rad.
    """
    return 0.25 * tilt_rad**2 * np.einsum("ij,ij->j", acc, acc)


#: A sample counts as rotating for the model error where ``|P1 w1|^4 + |P2 w2|^4`` exceeds
#: ``(ROTATING_Q_FACTOR s^2)^2``: a perpendicular rate above about ten noise standard deviations.
ROTATING_Q_FACTOR = 100.0

#: Median of the chi-square distribution with one degree of freedom.
CHI2_1_MEDIAN = 0.454936

#: A model error counts only when this many standard deviations more rotating samples than half
#: exceed their white-noise median (a sign test; the count's variance is taken twice the binomial
#: n / 4, for the correlation the low-pass leaves between neighbouring samples: sigma = sqrt(n / 2)).
MODEL_ERROR_SIGMAS = 3.0


def estimate_relative_error(
    residual: np.ndarray,
    perp1: np.ndarray,
    perp2: np.ndarray,
    noise: NoiseModel,
) -> float:
    """Relative gyroscope model error implied by the squared-residual spread, dimensionless.

    If ``var r = v0 + (2 e)^2 (|P1 w1|^4 + |P2 w2|^4)`` with the white-noise part ``v0``, the median
    of ``r^2 / median(chi2_1)`` estimates the variance; ``e^2`` is the median over rotating samples of
    ``(r^2 / 0.455 - v0) / (4 q)`` with ``q = |P1 w1|^4 + |P2 w2|^4``. Medians make it robust to
    outliers. Under the white-noise model each of those n terms is positive with probability one half,
    so the error counts only when more than ``n / 2 + MODEL_ERROR_SIGMAS sqrt(n / 2)`` of them are (a
    sign test at about 0.1 % false alarms); otherwise it is zero. Without the test, the median's own
    scatter gave exact rigid hinges a spurious error of about 0.1 % in 12-25 % of simulated trials.

    Parameters
    ----------
    residual : ndarray, shape (N,)
        Squared gyroscope residual at the current axes, rad^2/s^2.
    perp1, perp2 : ndarray, shape (N,)
        ``|P1 w1|^2`` and ``|P2 w2|^2``, rad^2/s^2.
    noise : NoiseModel
        White-noise model of the samples (after any low-pass; its ``gyr_relative_error`` is ignored).
    """
    s2 = noise.gyr_noise_rad_s**2
    q = perp1**2 + perp2**2
    rotating = q > (ROTATING_Q_FACTOR * s2) ** 2
    if rotating.sum() < 10:
        return 0.0
    v0 = 4.0 * s2 * (perp1 + perp2)[rotating] + 8.0 * s2 * s2
    ratio = (residual[rotating] ** 2 / CHI2_1_MEDIAN - v0) / (4.0 * q[rotating])
    n = ratio.size
    if np.count_nonzero(ratio > 0.0) <= 0.5 * n + MODEL_ERROR_SIGMAS * np.sqrt(0.5 * n):
        return 0.0
    return float(np.sqrt(max(0.0, float(np.median(ratio)))))
