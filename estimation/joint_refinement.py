"""The joint-position refinement of an axis estimate, on the moments and features of a prepared trial.

:meth:`estimation.HingeAxisProblem.joint_position` documents the method; this module holds its work:
the exact accelerometer constraint's features and noise for the prepared trial (angular accelerations
from the band-limited rates, or a Savitzky-Golay derivative where the rates were not filtered), and
the one CasADi/IPOPT NLP in the axes and the joint position of :mod:`estimation.joint_position`.
"""

from __future__ import annotations

import dataclasses
import functools
import logging

import numpy as np

from estimation.joint_position import (
    EXACT_MODEL_FLOOR_M_S2,
    ExactNoise,
    JointPosition,
    JointPositionNLP,
    adopt_joint_axes,
    derivative_noise_variance,
    exact_features,
    smoothed_angular_acceleration,
    solve_joint_position,
)
from estimation.options import EstimationOptions
from estimation.prepared import PreparedTrial
from estimation.weighting import robust_weights, sample_weights, weighted_moments

__all__ = ["fit_joint_position"]

logger = logging.getLogger(__name__)


def fit_joint_position(
    nlp: JointPositionNLP,
    data: PreparedTrial,
    opts: EstimationOptions,
    j1: np.ndarray,
    j2: np.ndarray,
    *,
    axis_only_std: tuple[float, float] | None,
    max_offset_m_s2: float,
) -> JointPosition:
    """Joint centre and refined axes from the exact accelerometer constraint, starting at (j1, j2).

    Parameters
    ----------
    nlp : JointPositionNLP
        The joint-position NLP, built once per problem.
    data : PreparedTrial
        The prepared trial with the model error at (j1, j2).
    opts : EstimationOptions
    j1, j2 : ndarray, shape (3,)
        The axis-only estimate, unit vectors in the frames of IMU 1 and IMU 2.
    axis_only_std : tuple of 2 floats or None
        The axis-only estimate's standard deviations, degrees (None: not identified); the refined axes
        are adopted only where they are better (:func:`estimation.joint_position.adopt_joint_axes`).
    max_offset_m_s2 : float
        Bound of the accelerometer offset, m/s^2 (0 without the accelerometer).

    Returns
    -------
    JointPosition
    """
    weights = sample_weights(data, (j1, j2), opts)
    moments = weighted_moments(data, weights, (j1, j2))
    f = data.features
    gyr1, gyr2 = f.gyr1.T, f.gyr2.T
    raw_rate = data.sampling_rate_hz * data.decimation
    dgyr1, dgyr2 = data.dgyr1, data.dgyr2
    if data.lowpass_hz is None:
        dgyr_variance = derivative_noise_variance(opts.noise.gyr_noise_rad_s, raw_rate)
    else:
        dgyr_variance = opts.noise.gyr_noise_rad_s**2 * data.derivative_noise_gain_s2
    smoothed = None
    if data.lowpass_hz is None:
        smoothed = smoothed_angular_acceleration(gyr1, gyr2, raw_rate, opts.noise.gyr_noise_rad_s)
    if smoothed is not None:
        dgyr1, dgyr2, dgyr_variance = smoothed
    features = exact_features(f.acc[:3].T, gyr1, dgyr1, -f.acc[3:].T, gyr2, dgyr2)
    noise = ExactNoise(
        acc_variance_m2_s4=data.noise.acc_noise_m_s2**2,
        gyr_variance_rad2_s2=data.noise.gyr_noise_rad_s**2,
        dgyr_variance_rad2_s4=dgyr_variance,
        gyr_relative_error=data.noise.gyr_relative_error,
        weight_scale=data.weight_scale,
    )
    robust = None
    if opts.robust_loss != "none":
        robust = functools.partial(robust_weights, loss=opts.robust_loss, scale=opts.robust_scale)
    gyro_params = (
        moments.gyro, moments.gyro_center, moments.gyro_linear, moments.gyro_offset,
        moments.gyro_correction,
    )  # fmt: skip
    position = solve_joint_position(
        nlp, gyro_params, features, (gyr1, dgyr1, gyr2, dgyr2), noise, j1, j2,
        max_offset_m_s2, f.n_samples, max_std_m=opts.joint_position_max_std_m, robust=robust,
    )  # fmt: skip
    adopted, reason = adopt_joint_axes(position, axis_only_std)
    if position.model_floor_m_s2 > EXACT_MODEL_FLOOR_M_S2:
        logger.debug("exact-model floor estimated at %.3g m/s^2", position.model_floor_m_s2)
    return dataclasses.replace(
        position, axis_only_std_deg=axis_only_std, axes_adopted=adopted, axes_reason=reason
    )
