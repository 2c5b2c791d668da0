"""Sufficient statistics of the weighted hinge objective (docs/theory.md section 6, lifting and moments).

For unit axes, ``(w'j)^2 = f(w)'q(j)`` with the scaled quadratic monomials
``q(j) = [x^2, y^2, z^2, sqrt2 xy, sqrt2 xz, sqrt2 yz]`` and the matching data features ``f(w)``
(the scaling makes ``|q(j)|`` the Frobenius norm of ``j j'``). The squared gyroscope residual is then
linear in the lifted vector ``z = [1, q(j1), q(j2)]``:

    r_k = g_k'z,   g_k = [|w1|^2 - |w2|^2, -f(w1), f(w2)],

and the accelerometer residual is linear in ``y = [j1, j2]``: ``e_k = d_k'y`` with ``d_k = [a1, -a2]``.
A weighted least-squares objective is therefore ``z'G z + y'A y`` with the 13 x 13 and 6 x 6 moment
matrices ``G = sum_k g_k g_k' / var(r_k)`` and ``A = sum_k d_k d_k' / var(e_k)``: one O(N) pass, then
every evaluation of the cost, gradient and Hessian is O(1) in N.
"""

from __future__ import annotations

import dataclasses

import numpy as np

SQRT2 = float(np.sqrt(2.0))

#: Length of the lifted vector ``z = [1, q(j1), q(j2)]``.
LIFTED_SIZE = 13


def quadratic_monomials(j: np.ndarray) -> np.ndarray:
    """Scaled quadratic monomials ``q(j)`` of unit vectors, shape (..., 6)."""
    x, y, z = j[..., 0], j[..., 1], j[..., 2]
    out = np.empty(j.shape[:-1] + (6,))
    out[..., 0] = x * x
    out[..., 1] = y * y
    out[..., 2] = z * z
    out[..., 3] = SQRT2 * x * y
    out[..., 4] = SQRT2 * x * z
    out[..., 5] = SQRT2 * y * z
    return out


def monomial_jacobian(j: np.ndarray) -> np.ndarray:
    """Derivative of :func:`quadratic_monomials` with respect to ``j``, shape (..., 6, 3)."""
    x, y, z = j[..., 0], j[..., 1], j[..., 2]
    out = np.zeros(j.shape[:-1] + (6, 3))
    out[..., 0, 0] = 2 * x
    out[..., 1, 1] = 2 * y
    out[..., 2, 2] = 2 * z
    out[..., 3, 0], out[..., 3, 1] = SQRT2 * y, SQRT2 * x
    out[..., 4, 0], out[..., 4, 2] = SQRT2 * z, SQRT2 * x
    out[..., 5, 1], out[..., 5, 2] = SQRT2 * z, SQRT2 * y
    return out


def lifted_vector(j1: np.ndarray, j2: np.ndarray) -> np.ndarray:
    """The lifted vector ``z = [1, q(j1), q(j2)]``, shape (..., 13) for axes of shape (..., 3)."""
    out = np.empty(j1.shape[:-1] + (LIFTED_SIZE,))
    out[..., 0] = 1.0
    out[..., 1:7] = quadratic_monomials(j1)
    out[..., 7:13] = quadratic_monomials(j2)
    return out


@dataclasses.dataclass(frozen=True)
class Moments:
    """Weighted moment matrices of one trial under fixed per-sample weights, expanded about a centre.

    The cost is evaluated as ``c + 2 b'(z - z0) + (z - z0)'G(z - z0)`` (and likewise for the
    accelerometer part in ``y``), with the offset ``c`` and the linear term ``b`` accumulated directly
    from the residuals at the centre. This is the same polynomial as ``z'G z``, but free of the
    cancellation that ``z'G z`` suffers when the weights span many orders of magnitude (samples at the
    gyroscope constraint's kink weigh up to ``1 / (8 s^4)``).

    Attributes
    ----------
    gyro : ndarray, shape (13, 13)
        ``G = sum_k g_k g_k' / var(r_k)`` (dimensionless after weighting).
    acc : ndarray, shape (6, 6)
        ``A = sum_k d_k d_k' / var(e_k)``.
    gyro_center, acc_center : ndarray, shapes (13,) and (6,)
        Expansion points ``z0 = z(j1c, j2c)`` and ``y0 = [j1c, j2c]``.
    gyro_linear, acc_linear : ndarray, shapes (13,) and (6,)
        ``b = sum_k g_k r_k(z0) / var(r_k)`` and ``sum_k d_k e_k(y0) / var(e_k)``.
    gyro_offset, acc_offset : float
        Weighted sums of squared residuals at the centre.
    acc_sum : ndarray, shape (6,)
        ``s = sum_k d_k / var(e_k)``, for the constant offset ``c`` of the accelerometer residual:
        ``sum_k (e_k - c)^2 / var(e_k) = y'A y - 2 c s'y + c^2 W``.
    acc_weight_sum : float
        ``W = sum_k 1 / var(e_k)``.
    gyro_correction : ndarray, shape (13,)
        Gradient in ``z`` of ``sum_k var(r_k; j) / var(r_k)``: the part of the expected cost that the
        measurement noise adds and that depends on the axes. Subtracting it (corrected least squares)
        removes the errors-in-variables bias of the squared gyroscope residual; see :meth:`corrected_cost`.
    n_samples : int
        Number of samples accumulated.
    """

    gyro: np.ndarray
    acc: np.ndarray
    gyro_center: np.ndarray
    acc_center: np.ndarray
    gyro_linear: np.ndarray
    acc_linear: np.ndarray
    gyro_offset: float
    acc_offset: float
    acc_sum: np.ndarray
    acc_weight_sum: float
    gyro_correction: np.ndarray
    n_samples: int

    def gyro_cost(self, j1: np.ndarray, j2: np.ndarray) -> float:
        """Gyroscope part of :meth:`cost`."""
        dz = lifted_vector(j1, j2) - self.gyro_center
        return float(self.gyro_offset + 2.0 * self.gyro_linear @ dz + dz @ self.gyro @ dz)

    def acc_cost(self, j1: np.ndarray, j2: np.ndarray, offset_m_s2: float = 0.0) -> float:
        """Accelerometer part of :meth:`cost`, with the residual shifted by ``offset_m_s2``."""
        y = np.concatenate([j1, j2])
        dy = y - self.acc_center
        plain = self.acc_offset + 2.0 * self.acc_linear @ dy + dy @ self.acc @ dy
        c = offset_m_s2
        return float(plain - 2.0 * c * (self.acc_sum @ y) + c * c * self.acc_weight_sum)

    def best_offset(self, j1: np.ndarray, j2: np.ndarray, max_offset_m_s2: float) -> float:
        """The offset in ``[-max, max]`` that minimises :meth:`acc_cost` at (j1, j2), m/s^2."""
        if self.acc_weight_sum <= 0.0 or max_offset_m_s2 <= 0.0:
            return 0.0
        mean = float(self.acc_sum @ np.concatenate([j1, j2])) / self.acc_weight_sum
        return float(np.clip(mean, -max_offset_m_s2, max_offset_m_s2))

    def cost(self, j1: np.ndarray, j2: np.ndarray, offset_m_s2: float = 0.0) -> float:
        """Weighted sum of squared residuals at (j1, j2) (dimensionless, chi-square-like)."""
        return self.gyro_cost(j1, j2) + self.acc_cost(j1, j2, offset_m_s2)

    def corrected_cost(self, j1: np.ndarray, j2: np.ndarray, offset_m_s2: float = 0.0) -> float:
        """:meth:`cost` minus the axis-dependent noise contribution ``gyro_correction'(z - z0)``.

        With noisy rates, ``E[r_k(j)^2] = r_k,true(j)^2 + var(r_k; j)`` and the variance depends on the
        axes (``4 s^2 |P_i w_i|^2``), which biases a plain least-squares minimiser by O(s^2). The
        variance is linear in ``z``, so subtracting it keeps the moment form; the minimiser of the
        corrected cost is unbiased to that order. This is what the NLP minimises.
        """
        dz = lifted_vector(j1, j2) - self.gyro_center
        return self.cost(j1, j2, offset_m_s2) - float(self.gyro_correction @ dz)

    def profiled_cost(self, j1: np.ndarray, j2: np.ndarray, max_offset_m_s2: float) -> float:
        """:meth:`cost` at the best admissible accelerometer offset."""
        return self.cost(j1, j2, self.best_offset(j1, j2, max_offset_m_s2))

    def gyro_gradient_lifted(self, z: np.ndarray) -> np.ndarray:
        """``G z`` evaluated accurately as ``b + G (z - z0)``, shape (..., 13) (``G`` is symmetric)."""
        return self.gyro_linear + (z - self.gyro_center) @ self.gyro

    def acc_gradient(self, y: np.ndarray) -> np.ndarray:
        """``A y`` evaluated accurately as ``b + A (y - y0)``, shape (..., 6) (``A`` is symmetric)."""
        return self.acc_linear + (y - self.acc_center) @ self.acc

    def without_acc(self) -> Moments:
        """The gyroscope part alone."""
        zero = np.zeros(6)
        return dataclasses.replace(
            self, acc=np.zeros((6, 6)), acc_linear=zero, acc_offset=0.0, acc_sum=zero, acc_weight_sum=0.0
        )

    def without_gyro(self) -> Moments:
        """The accelerometer part alone."""
        zero = np.zeros(LIFTED_SIZE)
        return dataclasses.replace(
            self, gyro=np.zeros((LIFTED_SIZE, LIFTED_SIZE)), gyro_linear=zero, gyro_offset=0.0
        )

    def parameter_vector(self) -> np.ndarray:
        """The moments flattened as the NLP parameter vector (layout of :mod:`estimation.nlp`)."""
        return np.concatenate(
            [
                self.gyro.ravel(order="F"),
                self.acc.ravel(order="F"),
                self.gyro_center,
                self.gyro_linear,
                [self.gyro_offset],
                self.acc_center,
                self.acc_linear,
                [self.acc_offset],
                self.acc_sum,
                [self.acc_weight_sum],
                self.gyro_correction,
            ]
        )


@dataclasses.dataclass(frozen=True)
class Features:
    """Per-sample features of one trial, stored transposed (features x samples) for fast reductions.

    Built once per trial (O(N) memory: 25 floats per sample); every reweighting pass reuses them.

    Attributes
    ----------
    stacked : ndarray, shape (19, N)
        The gyroscope features ``g_k`` (rows 0-12) above the bias-corrected rates of IMU 1 and IMU 2
        (rows 13-18, rad/s), which the axis-dependent variances need.
    acc : ndarray, shape (6, N)
        Columns ``d_k`` (m/s^2).
    """

    stacked: np.ndarray
    acc: np.ndarray

    @property
    def gyro(self) -> np.ndarray:
        """Columns ``g_k`` of the squared gyroscope residual, shape (13, N), rad^2/s^2."""
        return self.stacked[:LIFTED_SIZE]

    @property
    def gyr1(self) -> np.ndarray:
        """Bias-corrected rates of IMU 1, shape (3, N), rad/s."""
        return self.stacked[LIFTED_SIZE : LIFTED_SIZE + 3]

    @property
    def gyr2(self) -> np.ndarray:
        """Bias-corrected rates of IMU 2, shape (3, N), rad/s."""
        return self.stacked[LIFTED_SIZE + 3 :]

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.gyro.shape[1])

    @classmethod
    def from_signals(cls, gyr1: np.ndarray, gyr2: np.ndarray, acc1: np.ndarray, acc2: np.ndarray) -> Features:
        """Build the features from (N, 3) rates (rad/s) and specific forces (m/s^2)."""
        n = gyr1.shape[0]
        stacked = np.empty((LIFTED_SIZE + 6, n))
        gyro = stacked[:LIFTED_SIZE]
        w1 = stacked[LIFTED_SIZE : LIFTED_SIZE + 3]
        w2 = stacked[LIFTED_SIZE + 3 :]
        w1[...] = gyr1.T
        w2[...] = gyr2.T
        for offset, w, sign in ((1, w1, -1.0), (7, w2, 1.0)):
            np.multiply(w[0], w[0], out=gyro[offset])
            np.multiply(w[1], w[1], out=gyro[offset + 1])
            np.multiply(w[2], w[2], out=gyro[offset + 2])
            np.multiply(w[0], w[1], out=gyro[offset + 3])
            np.multiply(w[0], w[2], out=gyro[offset + 4])
            np.multiply(w[1], w[2], out=gyro[offset + 5])
            gyro[offset + 3 : offset + 6] *= SQRT2
            gyro[offset : offset + 6] *= sign
        gyro[0] = -gyro[1:4].sum(axis=0) - gyro[7:10].sum(axis=0)
        acc = np.empty((6, n))
        acc[:3] = acc1.T
        acc[3:] = -acc2.T
        return cls(stacked=stacked, acc=acc)

    def rate_components(self, j1: np.ndarray, j2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``|P1 w1|^2`` and ``|P2 w2|^2`` per sample (rad^2/s^2), with ``P_i = I - j_i j_i'``."""
        n1 = -self.gyro[1:4].sum(axis=0)
        n2 = self.gyro[7:10].sum(axis=0)
        p1 = j1 @ self.gyr1
        p2 = j2 @ self.gyr2
        return np.maximum(n1 - p1 * p1, 0.0), np.maximum(n2 - p2 * p2, 0.0)

    def subset(self, max_samples: int) -> tuple[Features, int]:
        """Every k-th sample, with the smallest k that leaves at most ``max_samples``; returns (subset, k)."""
        step = max(1, -(-self.n_samples // max_samples))
        if step == 1:
            return self, 1
        return Features(
            stacked=np.ascontiguousarray(self.stacked[:, ::step]),
            acc=np.ascontiguousarray(self.acc[:, ::step]),
        ), step

    def residuals(self, j1: np.ndarray, j2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Squared gyroscope residual (rad^2/s^2) and accelerometer residual (m/s^2) per sample (..., N)."""
        return lifted_vector(j1, j2) @ self.gyro, np.concatenate([j1, j2], axis=-1) @ self.acc


def accumulate_moments(
    features: Features,
    gyro_weight: np.ndarray,
    acc_weight: np.ndarray,
    center: tuple[np.ndarray, np.ndarray] | None = None,
    gyr_noise_var: float = 0.0,
    correction_weight: np.ndarray | None = None,
) -> Moments:
    """One O(N) pass building :class:`Moments` from :class:`Features` and per-sample weights.

    Parameters
    ----------
    features : Features
    gyro_weight, acc_weight : ndarray, shape (N,)
        Per-sample weights ``1 / variance`` of the gyroscope and accelerometer residuals (zero drops a
        sample).
    center : (j1, j2), optional
        Expansion point; the cost is most accurate near it. Defaults to ``j1 = j2 = [1, 0, 0]``.
    gyr_noise_var : float, default 0
        Gyroscope white-noise variance ``s^2`` (rad^2/s^2) behind :attr:`Moments.gyro_correction`.
    correction_weight : ndarray, shape (N,), optional
        Per-sample weights of that correction; ``gyro_weight`` when omitted.
    """
    if center is None:
        center = (np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    gyro_rows = features.gyro
    weighted = gyro_rows * gyro_weight
    gyro = weighted @ gyro_rows.T
    z0 = lifted_vector(*center)
    r = z0 @ gyro_rows
    weighted_acc = features.acc * acc_weight
    acc = weighted_acc @ features.acc.T
    y0 = np.concatenate(center)
    e = y0 @ features.acc
    return Moments(
        gyro=0.5 * (gyro + gyro.T),
        acc=0.5 * (acc + acc.T),
        gyro_center=z0,
        acc_center=y0,
        gyro_linear=weighted @ r,
        acc_linear=weighted_acc @ e,
        gyro_offset=float(np.dot(gyro_weight * r, r)),
        acc_offset=float(np.dot(acc_weight * e, e)),
        acc_sum=features.acc @ acc_weight,
        acc_weight_sum=float(acc_weight.sum()),
        gyro_correction=_gyro_correction(
            gyro_rows @ (gyro_weight if correction_weight is None else correction_weight), gyr_noise_var
        ),
        n_samples=features.n_samples,
    )


def _gyro_correction(weighted_feature_sum: np.ndarray, gyr_noise_var: float) -> np.ndarray:
    """``4 s^2 d(|P1 w1|^2 + |P2 w2|^2)/dz`` summed with the weights (docs/theory.md section 6, weighting).

    ``|P1 w1|^2 = |w1|^2 - f(w1)'q(j1)`` and rows 1-6 of ``g_k`` hold ``-f(w1)``; rows 7-12 hold ``+f(w2)``.
    """
    out = np.zeros(LIFTED_SIZE)
    out[1:7] = 4.0 * gyr_noise_var * weighted_feature_sum[1:7]
    out[7:13] = -4.0 * gyr_noise_var * weighted_feature_sum[7:13]
    return out


def grid_costs(moments: Moments, j1_grid: np.ndarray, j2_grid: np.ndarray) -> np.ndarray:
    """Cost of every pair of candidate axes, vectorised (shape (M1, M2)).

    Parameters
    ----------
    moments : Moments
    j1_grid : ndarray, shape (M1, 3)
        Unit candidates for j1.
    j2_grid : ndarray, shape (M2, 3)
        Unit candidates for j2.
    """
    g = moments.gyro
    a = moments.acc
    q1 = quadratic_monomials(j1_grid)
    q2 = quadratic_monomials(j2_grid)
    only1 = g[0, 0] + 2.0 * q1 @ g[0, 1:7] + np.einsum("ij,jk,ik->i", q1, g[1:7, 1:7], q1)
    only1 += np.einsum("ij,jk,ik->i", j1_grid, a[:3, :3], j1_grid)
    only2 = 2.0 * q2 @ g[0, 7:13] + np.einsum("ij,jk,ik->i", q2, g[7:13, 7:13], q2)
    only2 += np.einsum("ij,jk,ik->i", j2_grid, a[3:, 3:], j2_grid)
    # Both cross terms as one product of [q1, j1] (M1, 9) with [q2, j2] (M2, 9), added to in place.
    coupling = np.zeros((9, 9))
    coupling[:6, :6] = 2.0 * g[1:7, 7:13]
    coupling[6:, 6:] = 2.0 * a[:3, 3:]
    out = np.hstack([q1, j1_grid]) @ coupling @ np.hstack([q2, j2_grid]).T
    out += only1[:, None]
    out += only2[None, :]
    return out


def fibonacci_sphere(n_points: int, *, hemisphere: bool = False) -> np.ndarray:
    """Nearly uniform deterministic points on the unit sphere (or the hemisphere ``z >= 0``), shape (n, 3)."""
    i = np.arange(n_points) + 0.5
    z = 1.0 - i / n_points if hemisphere else 1.0 - 2.0 * i / n_points
    radius = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    angle = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.column_stack([radius * np.cos(angle), radius * np.sin(angle), z])
