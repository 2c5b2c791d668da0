"""Per-sample weights of the two residuals and the objectives built from them (docs/theory.md section 6).

Weights are ``1 / variance`` from the noise model (the gyroscope variance evaluated at the axes),
times robust IRLS factors, times the prepared trial's ``weight_scale``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from estimation.moments import Moments, accumulate_moments
from estimation.noise import gyro_prior_variance, gyro_variance_from_perpendicular
from estimation.options import EstimationOptions
from estimation.prepared import PreparedTrial

#: Samples enter the errors-in-variables correction only where ``|P1 w1|^2 + |P2 w2|^2`` exceeds this
#: many gyroscope noise variances (the first-order noise term then dominates the residual variance).
CORRECTION_GATE = 50.0


@dataclasses.dataclass(frozen=True)
class SampleWeights:
    """Per-sample weights at given axes, shape (N,) each.

    Attributes
    ----------
    gyro, acc : ndarray
        ``1 / variance`` of the squared gyroscope residual (s^4/rad^4) and of the accelerometer
        residual (s^4/m^2), times the robust factors and the trial's ``weight_scale``.
    robust_gyro, robust_acc : ndarray
        The robust factors alone (ones without a robust loss).
    correction : ndarray
        Weights of the errors-in-variables correction (:attr:`estimation.moments.Moments.gyro_correction`).
    """

    gyro: np.ndarray
    acc: np.ndarray
    robust_gyro: np.ndarray
    robust_acc: np.ndarray
    correction: np.ndarray


def sample_weights(
    data: PreparedTrial, j: tuple[np.ndarray, np.ndarray] | None, opts: EstimationOptions
) -> SampleWeights:
    """Per-sample weights at the axes ``j`` (None: axis-free).

    See :class:`SampleWeights`; the errors-in-variables correction keeps the gyroscope weights where
    the first-order noise term dominates the residual variance (``|P1 w1|^2 + |P2 w2|^2 >``
    :data:`CORRECTION_GATE` ``s^2``) and is zero near the constraint's kink, where the linearised
    correction does not hold.
    """
    features = data.features
    n = features.n_samples
    correction = np.zeros(n)
    if not opts.use_gyroscope:
        gyro_var = np.full(n, np.inf)
    elif j is None:
        gyro_var = gyro_prior_variance(features.gyr1.T, features.gyr2.T, data.noise)
    else:
        perp1, perp2 = features.rate_components(j[0], j[1])
        gyro_var = gyro_variance_from_perpendicular(perp1, perp2, data.noise)
        gate = perp1 + perp2 > CORRECTION_GATE * data.noise.gyr_noise_rad_s**2
        correction = gate * (data.weight_scale / gyro_var)
    gyro_w = data.weight_scale / gyro_var
    acc_w = data.weight_scale / data.acc_variance if opts.use_accelerometer else np.zeros(n)
    robust_gyro = np.ones(n)
    robust_acc = np.ones(n)
    if j is not None and opts.robust_loss != "none":
        r_gyro, r_acc = features.residuals(j[0], j[1])
        robust_gyro = robust_weights(r_gyro * np.sqrt(gyro_w), opts.robust_loss, opts.robust_scale)
        robust_acc = robust_weights(r_acc * np.sqrt(acc_w), opts.robust_loss, opts.robust_scale)
    return SampleWeights(
        gyro_w * robust_gyro, acc_w * robust_acc, robust_gyro, robust_acc, correction * robust_gyro
    )


def weighted_moments(
    data: PreparedTrial, weights: SampleWeights, center: tuple[np.ndarray, np.ndarray]
) -> Moments:
    """Moments of all samples under ``weights`` (:func:`sample_weights`), centred at ``center``."""
    return accumulate_moments(
        data.features,
        weights.gyro,
        weights.acc,
        center,
        gyr_noise_var=data.noise.gyr_noise_rad_s**2,
        correction_weight=weights.correction,
    )


def exact_cost(
    data: PreparedTrial,
    weights: SampleWeights,
    opts: EstimationOptions,
    max_offset: float,
    at: tuple[np.ndarray, np.ndarray] | None = None,
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The objective with the gyroscope variances evaluated at the axes themselves.

    Evaluated on ``data`` (possibly thinned) and scaled by its ``step`` to the size of the trial, with
    the robust factors of ``weights`` (from all samples) and the accelerometer offset profiled within
    ``max_offset`` (m/s^2); the returned function takes K axis pairs of shape (K, 3) and returns the K
    costs.

    With ``at`` (the estimate's axes) the relative-model-error part of the variance,
    ``(2 e)^2 (|P1 w1|^4 + |P2 w2|^4)``, stays that of the estimate: the model error is a property of the
    data, measured there. Re-evaluated at a distant axis pair it would grow with the perpendicular rates
    as fast as the squared residual does, and every axis would fit about equally well.
    """
    features = data.features
    step = data.step
    noise = data.noise
    frozen = 0.0
    if at is not None and noise.gyr_relative_error > 0.0:
        s2 = noise.gyr_noise_rad_s**2
        perp1, perp2 = features.rate_components(*at)
        true1, true2 = np.maximum(perp1 - 2.0 * s2, 0.0), np.maximum(perp2 - 2.0 * s2, 0.0)
        frozen = (2.0 * noise.gyr_relative_error) ** 2 * (true1**2 + true2**2)
        noise = dataclasses.replace(noise, gyr_relative_error=0.0)
    robust_gyro = weights.robust_gyro[::step]
    robust_acc = weights.robust_acc[::step]
    acc_w = robust_acc / data.acc_variance if opts.use_accelerometer else np.zeros(features.n_samples)
    acc_w_sum = max(float(acc_w.sum()), np.finfo(float).tiny)

    def cost(j1: np.ndarray, j2: np.ndarray) -> np.ndarray:
        r_gyro, r_acc = features.residuals(j1, j2)
        offset = np.clip(r_acc @ acc_w / acc_w_sum, -max_offset, max_offset)
        r_acc -= offset[:, None]
        r_acc *= r_acc
        total = r_acc @ acc_w
        if opts.use_gyroscope:
            var = gyro_variance_from_perpendicular(*features.rate_components(j1, j2), noise) + frozen
            r_gyro *= r_gyro
            r_gyro /= var
            total += r_gyro @ robust_gyro
        return step * data.weight_scale * total

    return cost


def robust_weights(normalised: np.ndarray, loss: str, scale: float) -> np.ndarray:
    """IRLS factors of normalised residuals: Huber ``min(1, scale/|u|)``, Cauchy ``1 / (1 + (u/scale)^2)``."""
    u = np.abs(normalised) / scale
    if loss == "huber":
        return np.where(u <= 1.0, 1.0, 1.0 / np.maximum(u, 1.0))
    if loss == "cauchy":
        return 1.0 / (1.0 + u * u)
    return np.ones_like(u)
