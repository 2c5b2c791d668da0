"""NumPy reference implementations of the kinematic hinge constraints (docs/theory.md section 2).

These are the ground truth against which the CasADi functions and the moment-matrix form of the
objective are tested. All take (N, 3) arrays in SI units and unit axes of shape (3,), and return
one residual per sample, shape (N,).
"""

from __future__ import annotations

import numpy as np


def gyro_residual_norm(gyr1: np.ndarray, gyr2: np.ndarray, j1: np.ndarray, j2: np.ndarray) -> np.ndarray:
    """Gyroscope constraint in its original form ``h1 = |w1 x j1| - |w2 x j2|`` (docs/theory.md section 2).

    Parameters
    ----------
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rates in rad/s, each in its own sensor frame.
    j1, j2 : ndarray, shape (3,)
        Unit axis in the frame of IMU 1 and IMU 2.

    Returns
    -------
    ndarray, shape (N,)
        Residual in rad/s. Blind to the signs of j1 and j2; has a kink where ``w x j = 0``.
    """
    return np.linalg.norm(np.cross(gyr1, j1), axis=1) - np.linalg.norm(np.cross(gyr2, j2), axis=1)


def gyro_residual(gyr1: np.ndarray, gyr2: np.ndarray, j1: np.ndarray, j2: np.ndarray) -> np.ndarray:
    """Squared gyroscope constraint ``|w1|^2 - (w1'j1)^2 - |w2|^2 + (w2'j2)^2`` (docs/theory.md section 2).

    For unit axes it equals ``|w1 x j1|^2 - |w2 x j2|^2``: a smooth polynomial of degree 2 in each axis.

    Parameters
    ----------
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rates in rad/s.
    j1, j2 : ndarray, shape (3,)
        Unit axes in the frames of IMU 1 and IMU 2.

    Returns
    -------
    ndarray, shape (N,)
        Residual in rad^2/s^2.
    """
    p1 = gyr1 @ j1
    p2 = gyr2 @ j2
    return np.einsum("ij,ij->i", gyr1, gyr1) - p1 * p1 - np.einsum("ij,ij->i", gyr2, gyr2) + p2 * p2


def acc_residual(acc1: np.ndarray, acc2: np.ndarray, j1: np.ndarray, j2: np.ndarray) -> np.ndarray:
    """Accelerometer constraint ``h2 = j1'a1 - j2'a2`` (docs/theory.md section 2, slow motion).

    Parameters
    ----------
    acc1, acc2 : ndarray, shape (N, 3)
        Specific forces in m/s^2.
    j1, j2 : ndarray, shape (3,)
        Unit axes pointing along the same physical direction.

    Returns
    -------
    ndarray, shape (N,)
        Residual in m/s^2; sign-sensitive: it separates (j1, j2) from (j1, -j2).
    """
    return acc1 @ j1 - acc2 @ j2


def gyro_residual_gradient(gyr1: np.ndarray, gyr2: np.ndarray, j1: np.ndarray, j2: np.ndarray) -> np.ndarray:
    """Derivative of :func:`gyro_residual` with respect to ``[j1, j2]`` (shape (N, 6)).

    Uses the homogeneous form ``j1'(|w1|^2 I - w1 w1')j1 - j2'(|w2|^2 I - w2 w2')j2``, which agrees with
    :func:`gyro_residual` on the unit spheres and whose gradient is tangent to them.
    """
    n1 = np.einsum("ij,ij->i", gyr1, gyr1)
    n2 = np.einsum("ij,ij->i", gyr2, gyr2)
    g1 = 2.0 * (n1[:, None] * j1[None, :] - (gyr1 @ j1)[:, None] * gyr1)
    g2 = -2.0 * (n2[:, None] * j2[None, :] - (gyr2 @ j2)[:, None] * gyr2)
    return np.hstack([g1, g2])


def acc_residual_gradient(acc1: np.ndarray, acc2: np.ndarray) -> np.ndarray:
    """Derivative of :func:`acc_residual` with respect to ``[j1, j2]`` (shape (N, 6))."""
    return np.hstack([acc1, -acc2])
