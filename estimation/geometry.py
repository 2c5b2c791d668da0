"""Rotations, unit vectors and angles.

Quaternions are scalar-first ``[w, x, y, z]`` and unit-norm. A rotation matrix ``R`` maps
coordinates in a body frame to coordinates in the reference frame: ``v_ref = R @ v_body``.
Arrays of vectors have shape (N, 3); arrays of matrices (N, 3, 3).
"""

from __future__ import annotations

import math

import numpy as np


def normalize(v: np.ndarray) -> np.ndarray:
    """Return ``v`` divided by its Euclidean norm along the last axis.

    Parameters
    ----------
    v : ndarray, shape (..., 3)
        Non-zero vectors.

    Returns
    -------
    ndarray, shape (..., 3)
        Unit vectors.

    Raises
    ------
    ValueError
        If any vector has zero (or non-finite) norm.
    """
    v = np.asarray(v, dtype=np.float64)
    if v.shape == (3,):
        # One vector: the same arithmetic without the array machinery (several times faster).
        norm = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if not (math.isfinite(norm) and norm):
            raise ValueError(f"cannot normalise a zero or non-finite vector; got {v!r}")
        return v / norm
    norm = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
    if not (np.isfinite(norm).all() and norm.all()):
        raise ValueError(f"cannot normalise a zero or non-finite vector; got {v!r}")
    return v / norm


def skew(v: np.ndarray) -> np.ndarray:
    """Return the cross-product matrix ``[v]x`` with ``[v]x @ u = v x u``.

    Parameters
    ----------
    v : ndarray, shape (3,) or (N, 3)

    Returns
    -------
    ndarray, shape (3, 3) or (N, 3, 3)
    """
    v = np.asarray(v, dtype=np.float64)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def axis_angle_matrix(
    axis: np.ndarray, angle_rad: np.ndarray | float, left: np.ndarray | None = None
) -> np.ndarray:
    """Rotation matrices about a fixed unit axis (Rodrigues' formula), optionally premultiplied.

    ``R = cos(angle) I + sin(angle) [u]x + (1 - cos(angle)) u u'``, evaluated for all angles as one
    matrix product of the (N, 3) coefficients with the three fixed (3, 3) terms (each entry is
    written once; zero angles give the identity exactly).

    Parameters
    ----------
    axis : ndarray, shape (3,)
        Rotation axis (normalised internally).
    angle_rad : float or ndarray, shape (N,)
        Rotation angle(s) in rad, right-handed about ``axis``.
    left : ndarray, shape (3, 3), optional
        A constant matrix ``L``: the result is then ``L @ R`` (the fixed terms premultiplied, at no
        extra cost per angle).

    Returns
    -------
    ndarray, shape (3, 3) or (N, 3, 3)
    """
    u = normalize(axis)
    angle = np.asarray(angle_rad, dtype=np.float64)
    terms = np.stack([_IDENTITY, skew(u), np.outer(u, u)])
    if left is not None:
        terms = np.asarray(left, dtype=np.float64) @ terms
    c = np.cos(angle)
    coefficients = np.stack([c, np.sin(angle), 1.0 - c], axis=-1)
    return (coefficients @ terms.reshape(3, 9)).reshape(angle.shape + (3, 3))


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Convert scalar-first unit quaternions to rotation matrices.

    Parameters
    ----------
    q : ndarray, shape (4,) or (N, 4)
        ``[w, x, y, z]``; normalised internally.

    Returns
    -------
    ndarray, shape (3, 3) or (N, 3, 3)
    """
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """Convert rotation matrices to scalar-first unit quaternions with ``w >= 0``.

    Parameters
    ----------
    r : ndarray, shape (3, 3) or (N, 3, 3)

    Returns
    -------
    ndarray, shape (4,) or (N, 4)
    """
    r = np.asarray(r, dtype=np.float64)
    flat = r.reshape(-1, 3, 3)
    q = np.empty((flat.shape[0], 4))
    for i, m in enumerate(flat):
        tr = np.trace(m)
        if tr > 0:
            s = 2.0 * np.sqrt(tr + 1.0)
            q[i] = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
        else:
            k = int(np.argmax(np.diag(m)))
            a, b = (k + 1) % 3, (k + 2) % 3
            s = 2.0 * np.sqrt(1.0 + m[k, k] - m[a, a] - m[b, b])
            vec = np.empty(3)
            vec[k] = 0.25 * s
            vec[a] = (m[a, k] + m[k, a]) / s
            vec[b] = (m[b, k] + m[k, b]) / s
            q[i] = [(m[b, a] - m[a, b]) / s, *vec]
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q.reshape(r.shape[:-2] + (4,))


def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p * q`` of scalar-first quaternions (broadcasting over leading axes)."""
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """Draw a rotation matrix uniformly from SO(3).

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness (pass ``np.random.default_rng(seed)``).

    Returns
    -------
    ndarray, shape (3, 3)
    """
    q = rng.standard_normal(4)
    return quat_to_matrix(q / np.linalg.norm(q))


def random_unit_vector(rng: np.random.Generator) -> np.ndarray:
    """Draw a unit vector uniformly from the sphere S^2 (shape (3,))."""
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def axis_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two axes in degrees, ignoring their signs (result in [0, 90]).

    Parameters
    ----------
    a, b : ndarray, shape (3,)
        Axis directions (normalised internally).
    """
    angle = vector_angle_deg(a, b)
    return min(angle, 180.0 - angle)


def vector_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two directions in degrees, sign-sensitive (result in [0, 180]).

    ``atan2(|a x b|, a'b)``: accurate for nearly parallel directions too, where ``arccos`` of the cosine
    loses half the digits.
    """
    a, b = normalize(a), normalize(b)
    return float(np.degrees(np.arctan2(np.linalg.norm(cross(a, b)), float(np.dot(a, b)))))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of 3-vectors along the last axis (``np.cross`` without its generality, much faster)."""
    if a.shape == b.shape == (3,):
        a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
        b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
        return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


_IDENTITY = np.eye(3)
_IDENTITY.flags.writeable = False


def tangent_basis(j: np.ndarray) -> np.ndarray:
    """Two orthonormal vectors spanning the plane perpendicular to a unit vector.

    The basis is a smooth, deterministic function of ``j`` away from the pole ``j = -e_k``
    of the reference axis ``e_k`` chosen as the coordinate axis least aligned with ``j``.

    Parameters
    ----------
    j : ndarray, shape (..., 3)
        Unit vectors.

    Returns
    -------
    ndarray, shape (..., 3, 2)
        Columns ``u, v`` with ``u'j = v'j = u'v = 0`` and ``|u| = |v| = 1``; ``(u, v, j)`` is right-handed.
    """
    j = normalize(j)
    if j.shape == (3,):
        # One vector: the same choice of reference axis (the first smallest |component|) and the same
        # arithmetic without the array machinery.
        size = np.abs(j)
        k = 0 if size[0] <= size[1] and size[0] <= size[2] else (1 if size[1] <= size[2] else 2)
        u = normalize(cross(j, _IDENTITY[k]))
        v = cross(j, u)
        return np.array([[u[0], v[0]], [u[1], v[1]], [u[2], v[2]]])
    ref = _IDENTITY[np.argmin(np.abs(j), axis=-1)]
    u = normalize(cross(j, ref))
    v = cross(j, u)
    return np.stack([u, v], axis=-1)


def spherical_to_unit(theta_rad: np.ndarray, phi_rad: np.ndarray) -> np.ndarray:
    """The paper's spherical coordinates ``j = [cos t, sin t sin p, sin t cos p]`` (docs/theory.md section 5).

    Parameters
    ----------
    theta_rad, phi_rad : ndarray
        Angles in rad, broadcast together.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    t = np.asarray(theta_rad, dtype=np.float64)
    p = np.asarray(phi_rad, dtype=np.float64)
    t, p = np.broadcast_arrays(t, p)
    return np.stack([np.cos(t), np.sin(t) * np.sin(p), np.sin(t) * np.cos(p)], axis=-1)


def unit_to_spherical(j: np.ndarray) -> tuple[float, float]:
    """Inverse of :func:`spherical_to_unit`: ``(theta, phi)`` in rad, theta in [0, pi], phi in [0, 2 pi)."""
    j = normalize(j)
    theta = float(np.arccos(np.clip(j[0], -1.0, 1.0)))
    phi = float(np.mod(np.arctan2(j[1], j[2]), 2.0 * np.pi))
    return theta, phi
