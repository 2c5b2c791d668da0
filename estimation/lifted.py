"""Closed-form start values: the lifted gyroscope solve and the accelerometer kernel.

docs/theory.md section 6: the squared gyroscope residual is linear in ``X_i = j_i j_i'``; a least-squares
solve for the two symmetric matrices under ``trace X_i = 1`` and their top eigenvectors give j1 and j2
up to sign with no initial guess. The rank of that linear system is itself an identifiability test.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from estimation.moments import LIFTED_SIZE, SQRT2, Moments


@dataclasses.dataclass(frozen=True)
class LiftedSolution:
    """Result of the lifted least-squares solve.

    Attributes
    ----------
    j1, j2 : ndarray, shape (3,)
        Top eigenvectors of the recovered ``X1``, ``X2`` (signs arbitrary).
    rank : int
        Numerical rank of the reduced 10 x 10 normal matrix (10 = the lifted system determines
        ``X1, X2`` uniquely).
    eigenvalues : ndarray, shape (10,)
        Eigenvalues of the reduced normal matrix, descending (dimensionless).
    rank1_ratio : float
        Second over first eigenvalue of ``X1`` and ``X2`` (the larger of the two); near 0 when the
        lifted solution is the rank-one ``j j'`` it should be.
    """

    j1: np.ndarray
    j2: np.ndarray
    rank: int
    eigenvalues: np.ndarray
    rank1_ratio: float


def _constraint_matrix() -> tuple[np.ndarray, np.ndarray]:
    aeq = np.zeros((3, LIFTED_SIZE))
    aeq[0, 0] = 1.0
    aeq[1, 1:4] = 1.0
    aeq[2, 7:10] = 1.0
    return aeq, np.ones(3)


def reduced_constraint_basis() -> tuple[np.ndarray, np.ndarray]:
    """The lifted vectors that meet ``trace X1 = trace X2 = 1`` (and ``z_0 = 1``): ``z = z_p + N c``.

    Returns ``z_p`` (13,), the least-norm one, and ``N`` (13, 10), an orthonormal basis of the rest.
    """
    aeq, beq = _constraint_matrix()
    _, _, vt = np.linalg.svd(aeq)
    return np.linalg.pinv(aeq) @ beq, vt[3:].T


def _symmetric_from_monomials(q: np.ndarray) -> np.ndarray:
    return np.array(
        [
            [q[0], q[3] / SQRT2, q[4] / SQRT2],
            [q[3] / SQRT2, q[1], q[5] / SQRT2],
            [q[4] / SQRT2, q[5] / SQRT2, q[2]],
        ]
    )


def lifted_gyro_solution(moments: Moments, *, rank_rtol: float = 1e-6) -> LiftedSolution:
    """Solve the lifted gyroscope least-squares problem in closed form.

    Minimises ``z'G z`` over ``z = [1, vech(X1), vech(X2)]`` subject to ``trace X1 = trace X2 = 1``
    (no positivity constraint). Directions of the reduced normal matrix with eigenvalues below
    ``rank_rtol`` times the largest are left at their minimum-norm value, which for sequential and
    planar motions (rank-deficient lifted systems) is the rank-one solution itself.

    Parameters
    ----------
    moments : Moments
    rank_rtol : float, default 1e-6
        Relative eigenvalue tolerance of the numerical rank.

    Returns
    -------
    LiftedSolution
    """
    z_p, null = reduced_constraint_basis()
    h = null.T @ moments.gyro @ null
    b = null.T @ moments.gyro @ z_p
    evals, evecs = np.linalg.eigh(0.5 * (h + h.T))
    order = np.argsort(evals)[::-1]
    evals, evecs = evals[order], evecs[:, order]
    top = max(float(evals[0]), np.finfo(float).tiny)
    keep = evals > rank_rtol * top
    coeff = np.zeros_like(evals)
    coeff[keep] = -(evecs[:, keep].T @ b) / evals[keep]
    z = z_p + null @ (evecs @ coeff)
    axes = []
    ratios = []
    for block in (z[1:7], z[7:13]):
        w, v = np.linalg.eigh(_symmetric_from_monomials(block))
        axes.append(v[:, -1])
        ratios.append(abs(w[-2]) / max(abs(w[-1]), np.finfo(float).tiny))
    return LiftedSolution(
        j1=axes[0], j2=axes[1], rank=int(keep.sum()), eigenvalues=evals, rank1_ratio=float(max(ratios))
    )


def acc_kernel_solution(moments: Moments) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Axes from the accelerometer system alone (docs/theory.md, result R2).

    The smallest eigenvector of the 6 x 6 accelerometer moment matrix spans ker(A) when the slow-motion
    rank condition holds; its halves, normalised, are j1 and j2 with matched signs.

    Returns
    -------
    (j1, j2, gap) or None
        ``gap`` is the ratio of the second-smallest to the smallest eigenvalue (large = well-defined
        kernel). None if either half of the eigenvector vanishes.
    """
    evals, evecs = np.linalg.eigh(moments.acc)
    v = evecs[:, 0]
    n1, n2 = np.linalg.norm(v[:3]), np.linalg.norm(v[3:])
    if n1 < 1e-6 or n2 < 1e-6:
        return None
    gap = float(evals[1] / evals[0]) if evals[0] > 1e-300 * max(1.0, abs(evals[1])) else float("inf")
    return v[:3] / n1, v[3:] / n2, gap
