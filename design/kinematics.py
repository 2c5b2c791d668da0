"""Exact rotation kinematics on sampled angles: products of elementary rotations and frame composition.

The same formulas as :class:`design.trajectory.RotationProduct`, for angles given as arrays (value,
first and second derivative per sample) instead of :class:`~design.trajectory.ScalarSignal` objects, so
that numerically integrated angles (a mount oscillator) get exact, mutually consistent rates and
accelerations. Rotation matrices map body to reference coordinates; rates are body rates
(``R' dR/dt = [w]x``) in rad/s, accelerations their time derivatives in rad/s^2.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from estimation.geometry import axis_angle_matrix

__all__ = ["compose_motion", "product_kinematics"]


def product_kinematics(
    axes: np.ndarray, angles: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orientation, body rate and body acceleration of ``Rot(u_0, theta_0) ... Rot(u_m-1, theta_m-1)``.

    Parameters
    ----------
    axes : array_like, shape (m, 3)
        Unit rotation axes, each in the frame after the rotations to its left.
    angles : sequence of (theta, dtheta, ddtheta), length m
        Each an (N,) array: angle (rad), rate (rad/s), acceleration (rad/s^2).

    Returns
    -------
    rotation : ndarray, shape (N, 3, 3)
    rate : ndarray, shape (N, 3)
        Body rate, rad/s.
    acceleration : ndarray, shape (N, 3)
        Body angular acceleration, rad/s^2.

    Notes
    -----
    With the tail products ``Q_k = F_{k+1} ... F_m``, ``c_k = Q_k' u_k`` and the tail rate
    ``w_k = sum_{l>k} c_l theta_l'``: ``w = sum_k c_k theta_k'`` and
    ``dw = sum_k (c_k theta_k'' - w_k x c_k theta_k')``.
    """
    axes = np.asarray(axes, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(angles[0][0]).shape[0]
    tail = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    rate = np.zeros((n, 3))
    acceleration = np.zeros((n, 3))
    for axis, (theta, dtheta, ddtheta) in zip(axes[::-1], list(angles)[::-1], strict=True):
        c = np.einsum("nji,j->ni", tail, axis)
        acceleration += c * ddtheta[:, None] - np.cross(rate, c * dtheta[:, None])
        rate += c * dtheta[:, None]
        tail = axis_angle_matrix(axis, theta) @ tail
    return tail, rate, acceleration


def compose_motion(
    rotation: np.ndarray,
    rate: np.ndarray,
    acceleration: np.ndarray,
    relative: np.ndarray,
    relative_rate: np.ndarray,
    relative_acceleration: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kinematics of the frame ``B = A C``: frame A moving, C relative to it.

    Parameters
    ----------
    rotation, rate, acceleration : ndarray, shapes (N, 3, 3), (N, 3), (N, 3)
        Frame A: orientation, body rate (rad/s) and body acceleration (rad/s^2) in A coordinates.
    relative, relative_rate, relative_acceleration : ndarray, shapes (N, 3, 3), (N, 3), (N, 3)
        ``C`` (B to A coordinates) and its body rate and acceleration (B coordinates).

    Returns
    -------
    rotation : ndarray, shape (N, 3, 3)
        ``A C``.
    rate : ndarray, shape (N, 3)
        ``C' w_A + w_C`` (B coordinates), rad/s.
    acceleration : ndarray, shape (N, 3)
        ``C' dw_A - w_C x (C' w_A) + dw_C``, rad/s^2.
    """
    carried = np.einsum("nji,nj->ni", relative, rate)
    out_rate = carried + relative_rate
    out_acc = (
        np.einsum("nji,nj->ni", relative, acceleration)
        - np.cross(relative_rate, carried)
        + relative_acceleration
    )
    return rotation @ relative, out_rate, out_acc
