"""Fisher information of the axes on the tangent space of the two unit spheres (docs/theory.md section 6).

Each axis ``j_i`` is perturbed as ``j_i + T_i d_i`` with ``T_i`` two orthonormal vectors perpendicular
to it (:func:`estimation.geometry.tangent_basis`), so the information is a 4 x 4 matrix in
``d = [d1, d2]`` (radians). A 6 x 6 Euclidean matrix would be rank deficient by construction.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from estimation.geometry import tangent_basis
from estimation.moments import LIFTED_SIZE, Moments, lifted_vector, monomial_jacobian


@dataclasses.dataclass(frozen=True)
class TangentInformation:
    """Fisher information of (j1, j2) on the tangent space and what follows from it.

    Attributes
    ----------
    fisher : ndarray, shape (4, 4)
        Information matrix in rad^-2, coordinates ``[d1, d2]`` along ``basis``.
    basis : ndarray, shape (6, 4)
        Block-diagonal tangent basis ``diag(T1, T2)``.
    gyro_fisher, acc_fisher : ndarray, shape (4, 4)
        The gyroscope and accelerometer contributions (rad^-2).
    eigenvalues : ndarray, shape (4,)
        Eigenvalues of ``fisher``, ascending, rad^-2.
    eigenvectors : ndarray, shape (4, 4)
        Matching unit eigenvectors (columns) in tangent coordinates.
    """

    fisher: np.ndarray
    basis: np.ndarray
    gyro_fisher: np.ndarray
    acc_fisher: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray

    def covariance(self) -> np.ndarray | None:
        """Cramer-Rao bound of the tangent coordinates (4 x 4, rad^2), or None if ``fisher`` is singular."""
        if self.eigenvalues[0] <= 0.0:
            return None
        return (self.eigenvectors / self.eigenvalues) @ self.eigenvectors.T

    def axis_std_deg(self) -> tuple[float, float] | None:
        """Cramer-Rao bound on the angle error of j1 and of j2, degrees (root of the 2 x 2 block traces)."""
        cov = self.covariance()
        if cov is None:
            return None
        return (
            float(np.degrees(np.sqrt(np.trace(cov[:2, :2])))),
            float(np.degrees(np.sqrt(np.trace(cov[2:, 2:])))),
        )

    def least_informed_direction(self) -> np.ndarray:
        """Direction in R^6 (``[dj1, dj2]``) of the eigenvector with the smallest eigenvalue."""
        return self.basis @ self.eigenvectors[:, 0]


def _gyro_lifted_jacobian(j1: np.ndarray, j2: np.ndarray) -> np.ndarray:
    """Derivative of the lifted vector z in [j1, j2], shape (..., 13, 6) for axes of shape (..., 3)."""
    jac = np.zeros(j1.shape[:-1] + (LIFTED_SIZE, 6))
    jac[..., 1:7, :3] = monomial_jacobian(j1)
    jac[..., 7:13, 3:] = monomial_jacobian(j2)
    return jac


def _monomial_hessians() -> np.ndarray:
    """Constant Hessians of the six scaled monomials q(j) (shape (6, 3, 3))."""
    h = np.zeros((6, 3, 3))
    for m, (a, b) in enumerate(((0, 0), (1, 1), (2, 2))):
        h[m, a, b] = 2.0
    for m, (a, b) in zip(range(3, 6), ((0, 1), (0, 2), (1, 2)), strict=True):
        h[m, a, b] = h[m, b, a] = float(np.sqrt(2.0))
    return h


_MONOMIAL_HESSIANS = _monomial_hessians()


def cost_derivatives(
    moments: Moments, j1: np.ndarray, j2: np.ndarray, offset_m_s2: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Euclidean gradient (..., 6) and Hessian (..., 6, 6) of the moment-form cost at ``[j1, j2]``.

    ``j1, j2`` have shape (3,) or (K, 3) (K points at once); ``offset_m_s2`` is the constant offset of
    the accelerometer residual (held fixed).
    """
    return _cost_derivatives(moments, j1, j2, offset_m_s2)[:2]


def _cost_derivatives(
    moments: Moments, j1: np.ndarray, j2: np.ndarray, offset_m_s2: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`cost_derivatives` and the transposed lifted Jacobian it used, shape (..., 6, 13)."""
    jac = _gyro_lifted_jacobian(j1, j2)
    jac_t = np.swapaxes(jac, -1, -2)
    z = lifted_vector(j1, j2)
    gz = moments.gyro_gradient_lifted(z)
    y = np.concatenate([j1, j2], axis=-1)
    grad = 2.0 * (jac_t @ gz[..., None])[..., 0] + 2.0 * moments.acc_gradient(y)
    grad -= 2.0 * offset_m_s2 * moments.acc_sum
    hess = 2.0 * (jac_t @ (moments.gyro @ jac)) + 2.0 * moments.acc
    _add_monomial_curvature(hess, 2.0 * gz)
    return grad, 0.5 * (hess + np.swapaxes(hess, -1, -2)), jac_t


def _add_monomial_curvature(hess: np.ndarray, weights: np.ndarray) -> None:
    """Add ``sum_m w_m d^2 q_m / dj^2`` for both axes (``w`` indexed like the lifted vector), in place."""
    hess[..., :3, :3] += np.einsum("...m,mab->...ab", weights[..., 1:7], _MONOMIAL_HESSIANS)
    hess[..., 3:, 3:] += np.einsum("...m,mab->...ab", weights[..., 7:13], _MONOMIAL_HESSIANS)


def _tangent_frame(j1: np.ndarray, j2: np.ndarray) -> np.ndarray:
    """Block-diagonal tangent basis ``diag(T1, T2)``, shape (..., 6, 4)."""
    basis = np.zeros(j1.shape[:-1] + (6, 4))
    basis[..., :3, :2] = tangent_basis(j1)
    basis[..., 3:, 2:] = tangent_basis(j2)
    return basis


def _riemannian(grad: np.ndarray, hess: np.ndarray, j1: np.ndarray, j2: np.ndarray, basis: np.ndarray):
    """``T'(H - diag((j1'g1) I, (j2'g2) I))T``, symmetrised (..., 4, 4)."""
    normal = np.array(hess)
    eye = np.eye(3)
    normal[..., :3, :3] -= np.einsum("...a,...a->...", j1, grad[..., :3])[..., None, None] * eye
    normal[..., 3:, 3:] -= np.einsum("...a,...a->...", j2, grad[..., 3:])[..., None, None] * eye
    riem = np.swapaxes(basis, -1, -2) @ normal @ basis
    return 0.5 * (riem + np.swapaxes(riem, -1, -2))


def riemannian_hessian(
    moments: Moments, j1: np.ndarray, j2: np.ndarray, offset_m_s2: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Hessian of the cost on the product of the two unit spheres at (j1, j2), tangent coordinates.

    ``T'(H - diag((j1'g1) I, (j2'g2) I))T`` with the Euclidean gradient ``g`` and Hessian ``H``: the
    Hessian of the Lagrangian with the multipliers of the norm constraints, projected on the tangent
    space. Returns it (4 x 4, rad^-2) with the 6 x 4 tangent basis.
    """
    grad, hess = cost_derivatives(moments, j1, j2, offset_m_s2)
    basis = _tangent_frame(j1, j2)
    return _riemannian(grad, hess, j1, j2, basis), basis


def tangent_information(
    moments: Moments,
    j1: np.ndarray,
    j2: np.ndarray,
    *,
    offset_m_s2: float = 0.0,
    offset_free: bool = False,
) -> TangentInformation:
    """Observed Fisher information of (j1, j2) on the tangent space, from the moment matrices.

    The objective is ``-2 log L`` of the residual model (weights ``1 / variance``), so the observed
    information is half its Riemannian Hessian (:func:`riemannian_hessian`). For generic motion this
    equals the Gauss-Newton matrix ``J'WJ`` of docs/theory.md section 6; unlike ``J'WJ`` it stays correct
    where the true axis lies at the kink of the gyroscope constraint (one segment rotating alone about
    the hinge, planar motion), where the squared residual's Jacobian vanishes and its information is
    carried by the curvature.

    Parameters
    ----------
    moments : Moments
        Moments accumulated with weights ``1 / variance`` evaluated at (j1, j2).
    j1, j2 : ndarray, shape (3,)
        Unit axes at which the information is evaluated.
    offset_m_s2 : float, default 0
        Constant offset of the accelerometer residual at the solution, m/s^2.
    offset_free : bool, default False
        The offset is a free nuisance parameter (strictly inside its bounds): its information is
        removed by the Schur complement ``A - s s'/W`` of the accelerometer part.

    Returns
    -------
    TangentInformation
    """
    gyro, basis = riemannian_hessian(moments.without_acc(), j1, j2)
    acc, _ = riemannian_hessian(moments.without_gyro(), j1, j2, offset_m_s2)
    gyro, acc = 0.5 * gyro, 0.5 * acc
    if offset_free and moments.acc_weight_sum > 0.0:
        projected = basis.T @ moments.acc_sum
        acc = acc - np.outer(projected, projected) / moments.acc_weight_sum
    fisher = gyro + acc
    evals, evecs = np.linalg.eigh(fisher)
    return TangentInformation(
        fisher=fisher, basis=basis, gyro_fisher=gyro, acc_fisher=acc, eigenvalues=evals, eigenvectors=evecs
    )


def geodesic_step(
    j1: np.ndarray, j2: np.ndarray, basis: np.ndarray, direction: np.ndarray, angle_rad: float | np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Move (j1, j2) by ``angle_rad`` along the unit tangent ``direction`` (4,) on both spheres.

    Each axis turns along its great circle by ``angle_rad`` times the norm of its part of ``direction``.
    Batched: axes (K, 3), bases (K, 6, 4), directions (K, 4) and angles (K,) move K points at once.
    """
    out = []
    angle = np.asarray(angle_rad, dtype=np.float64)[..., None]
    for j, t, d in (
        (j1, basis[..., :3, :2], direction[..., :2]),
        (j2, basis[..., 3:, 2:], direction[..., 2:]),
    ):
        norm = np.linalg.norm(d, axis=-1, keepdims=True)
        safe = np.where(norm > 0.0, norm, 1.0)
        step = angle * norm
        out.append(np.cos(step) * j + np.sin(step) * np.einsum("...ab,...b->...a", t, d) / safe)
    return out[0], out[1]


def objective_derivatives(
    moments: Moments, j1: np.ndarray, j2: np.ndarray, offset_m_s2: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tangent gradient and Riemannian Hessian of the objective the NLP minimises.

    The objective is :meth:`estimation.moments.Moments.corrected_cost` (the weighted squared residuals
    minus the errors-in-variables correction), at a fixed accelerometer offset. For the implicit
    function theorem: if data change by ``dp`` and the tangent gradient by ``dg``, the solution moves by
    ``-H^-1 dg`` in tangent coordinates. ``j1, j2`` of shape (K, 3) give K points at once (a leading K
    on every output).

    Returns
    -------
    gradient : ndarray, shape (4,)
        ``T'grad`` in the tangent coordinates of ``basis``.
    hessian : ndarray, shape (4, 4)
        Riemannian Hessian (tangent coordinates).
    basis : ndarray, shape (6, 4)
        ``diag(T1, T2)``.
    """
    grad, hess, jac_t = _cost_derivatives(moments, j1, j2, offset_m_s2)
    grad = grad - jac_t @ moments.gyro_correction
    _add_monomial_curvature(hess, -moments.gyro_correction)
    basis = _tangent_frame(j1, j2)
    tangent_gradient = np.einsum("...ia,...i->...a", basis, grad)
    return tangent_gradient, _riemannian(grad, hess, j1, j2, basis), basis


def profile_relaxation(
    moments: Moments, offset_m_s2: float, iterations: int = 3, max_step_rad: float = 0.2
) -> Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Newton steps on the moment-form objective with one tangent direction held fixed.

    Returns ``relax(j1, j2, headings)``, which re-minimises K points (axes of shape (K, 3)) in the
    tangent directions orthogonal to each point's heading (rows of the (K, 6) ``headings``), for
    profile probes along curved valleys.
    """

    def relax(j1: np.ndarray, j2: np.ndarray, headings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        active = np.ones(j1.shape[0], dtype=bool)
        for _ in range(iterations):
            gradient, hessian, basis = objective_derivatives(moments, j1, j2, offset_m_s2)
            v = np.einsum("kia,ki->ka", basis, headings)
            norm = np.linalg.norm(v, axis=1)
            active &= norm > 0.0
            v /= np.where(active, norm, 1.0)[:, None]
            projector = np.eye(4) - v[:, :, None] * v[:, None, :]
            reduced = projector @ hessian @ projector
            projected = np.einsum("kab,kb->ka", projector, gradient)
            step = -np.einsum("kab,kb->ka", np.linalg.pinv(reduced, rcond=1e-10), projected)
            size = np.linalg.norm(step, axis=1)
            active &= np.isfinite(size) & (size >= 1e-12)
            if not active.any():
                break
            unit = step / np.where(active, size, 1.0)[:, None]
            moved1, moved2 = geodesic_step(j1, j2, basis, unit, np.minimum(size, max_step_rad))
            j1 = np.where(active[:, None], moved1, j1)
            j2 = np.where(active[:, None], moved2, j2)
        return j1, j2

    return relax
