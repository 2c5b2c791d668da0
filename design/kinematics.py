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

from estimation.geometry import axis_angle_matrix, cross

__all__ = ["compose_motion", "product_kinematics"]


def product_kinematics(
    axes: np.ndarray,
    angles: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
    base: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orientation, body rate and body acceleration of ``B Rot(u_0, theta_0) ... Rot(u_m-1, theta_m-1)``.

    Parameters
    ----------
    axes : array_like, shape (m, 3)
        Unit rotation axes, each in the frame after the rotations to its left.
    angles : sequence of (theta, dtheta, ddtheta), length m
        Each an (N,) array: angle (rad), rate (rad/s), acceleration (rad/s^2).
    base : array_like, shape (3, 3), optional
        Constant rotation ``B`` applied first (leftmost; it changes no body rate); identity by default.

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
    ``dw = sum_k (c_k theta_k'' - w_k x c_k theta_k')``. The product is built from the right, with
    ``B`` folded into the leftmost factor: ``m - 1`` products of (N, 3, 3) stacks.
    """
    axes = np.asarray(axes, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(angles[0][0]).shape[0]
    base = np.eye(3) if base is None else np.asarray(base, dtype=np.float64)
    rate = np.zeros((n, 3))
    acceleration = np.zeros((n, 3))
    tail = None
    pairs = list(zip(axes[::-1], list(angles)[::-1], strict=True))
    for index, (axis, (theta, dtheta, ddtheta)) in enumerate(pairs):
        if tail is None:  # the rightmost factor: c = u, and no tail rate yet
            rate = np.multiply.outer(dtheta, axis)
            acceleration = np.multiply.outer(ddtheta, axis)
        else:
            c = np.einsum("nji,j->ni", tail, axis)
            acceleration += c * ddtheta[:, None] - cross(rate, c * dtheta[:, None])
            rate += c * dtheta[:, None]
        factor = axis_angle_matrix(axis, theta, left=base if index == len(pairs) - 1 else None)
        tail = factor if tail is None else factor @ tail
    if tail is None:
        tail = np.broadcast_to(base, (n, 3, 3)).copy()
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
        - cross(relative_rate, carried)
        + relative_acceleration
    )
    return rotation @ relative, out_rate, out_acc
