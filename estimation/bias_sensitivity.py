"""How far a gyroscope bias left in the data moves the estimated axes (docs/estimation.md).

The gyroscope constraint uses the rates themselves, so a constant bias ``b_i`` not removed from IMU
``i`` changes every residual ``r = |P1 (w1 - b1)|^2 - |P2 (w2 - b2)|^2`` and moves the minimum. With the
weights ``W`` held fixed (as in the NLP), the implicit-function theorem on the tangent space gives the
linear response ``d theta = -H^-1 M db`` with ``H`` the Riemannian Hessian of the objective (twice the
Fisher information) and ``M = T' d(grad)/db`` the mixed derivative of the Euclidean gradient
``grad = 2 sum W r dr/dx``:

    d grad / db = 2 sum W (dr/dx (dr/db)' + r d^2 r / dx db)

    dr/dj1 = -2 (w1'j1) w1        dr/db1 = -2 P1 w1      d^2 r / dj1 db1 =  2 (w1 j1' + (w1'j1) I)
    dr/dj2 = +2 (w2'j2) w2        dr/db2 = +2 P2 w2      d^2 r / dj2 db2 = -2 (w2 j2' + (w2'j2) I)

A bias uncertain by ``sigma`` rad/s per axis and sensor (independent) then adds the covariance
``sigma^2 H^-1 M M' H^-1`` to the axes' Cramer-Rao covariance.
"""

from __future__ import annotations

import numpy as np

from estimation.moments import Features


def bias_sensitivity(
    features: Features,
    gyro_weight: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    basis: np.ndarray,
    gyro_residual: np.ndarray | None = None,
) -> np.ndarray:
    """Mixed derivative ``M = T' d(grad)/d[b1, b2]`` of the gyroscope objective, shape (4, 6), rad^-1 s.

    Parameters
    ----------
    features : Features
        The prepared samples (bias-corrected rates in ``gyr1``, ``gyr2``, rad/s).
    gyro_weight : ndarray, shape (N,)
        Weights of the squared gyroscope residuals (s^4/rad^4), as in the objective.
    j1, j2 : ndarray, shape (3,)
        The axes (unit).
    basis : ndarray, shape (6, 4)
        Tangent basis ``diag(T1, T2)`` of the Fisher information.
    gyro_residual : ndarray, shape (N,), optional
        ``features.residuals(j1, j2)[0]`` when the caller has it already (rad^2/s^2).
    """
    w1, w2 = features.gyr1, features.gyr2  # (3, N)
    r = features.residuals(j1, j2)[0] if gyro_residual is None else gyro_residual
    c1, c2 = j1 @ w1, j2 @ w2
    dr_dx = np.concatenate([-2.0 * c1 * w1, 2.0 * c2 * w2])  # (6, N)
    dr_db = np.concatenate([-2.0 * (w1 - np.outer(j1, c1)), 2.0 * (w2 - np.outer(j2, c2))])  # (6, N)
    weighted = gyro_weight * dr_dx
    mixed = 2.0 * weighted @ dr_db.T
    wr = gyro_weight * r
    s1, s2 = w1 @ wr, w2 @ wr  # sum W r w_i
    t1, t2 = float(wr @ c1), float(wr @ c2)  # sum W r (w_i'j_i)
    mixed[:3, :3] += 4.0 * (np.outer(s1, j1) + t1 * np.eye(3))
    mixed[3:, 3:] -= 4.0 * (np.outer(s2, j2) + t2 * np.eye(3))
    return basis.T @ mixed


def bias_axis_std_deg(
    sensitivity: np.ndarray, fisher_inverse: np.ndarray, bias_std_rad_s: float | np.ndarray
) -> np.ndarray:
    """Standard deviation of each axis' angle error caused by the bias uncertainty, degrees, shape (2,).

    ``d theta = -(2 F)^-1 M db`` with ``F`` the Fisher information (``fisher_inverse`` = ``F^-1``,
    4 x 4, rad^2), ``M`` from :func:`bias_sensitivity` and independent bias errors of std
    ``bias_std_rad_s`` (one value for all, or one per gyroscope axis ``[gyr1, gyr2]``, shape (6,)).
    """
    response = 0.5 * fisher_inverse @ sensitivity  # d theta / d b, rad per rad/s
    variance = np.broadcast_to(np.asarray(bias_std_rad_s, dtype=np.float64) ** 2, (6,))
    cov = (response * variance) @ response.T
    return np.degrees(np.sqrt([max(np.trace(cov[:2, :2]), 0.0), max(np.trace(cov[2:, 2:]), 0.0)]))
