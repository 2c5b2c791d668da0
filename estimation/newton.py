"""Newton steps of the NLP's objective on the two spheres, from a point IPOPT has polished.

The objective is :meth:`estimation.moments.Moments.corrected_cost` with the accelerometer offset
profiled out while it lies inside its bounds; its tangent gradient and Riemannian Hessian come from
:func:`estimation.information.objective_derivatives`. :func:`newton_step` predicts how far a polish
would still move the axes (the reweighting loop's convergence test); :func:`newton_refine` takes such
steps while they lower the objective.

Why the refinement: where the true axis lies at the kink of the gyroscope constraint (one segment
rotating alone about the axis, docs/theory.md section 6), the squared-norm residual is quadratic in the
axis error and the cost quartic. On noise-free data IPOPT then stops as soon as the gradient, cubic in
the error, is below its tolerance, which leaves about 1e-5 rad; each Newton step on a quartic shrinks
the error by a third, so a few dozen steps, each of fixed cost on the moment matrices, reach 1e-8 rad.
Near an ordinary (quadratic) minimum IPOPT has converged and the first step is already negligible.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from estimation.geometry import normalize
from estimation.information import geodesic_step, objective_derivatives
from estimation.moments import Moments
from estimation.nlp import NLPSolution

#: Most Newton steps :func:`newton_refine` takes (a quartic floor loses a third per step:
#: 1e-5 rad -> 1e-8 rad in 17 steps).
MAX_REFINEMENT_STEPS = 40

#: Steps shorter than this stop the refinement, rad.
REFINEMENT_STOP_RAD = 1e-10


@dataclasses.dataclass(frozen=True)
class NewtonStep:
    """One Newton step of the objective on the spheres.

    Attributes
    ----------
    step : ndarray, shape (4,)
        The step in the tangent coordinates of ``basis``, rad (``step[:2]`` turns j1, ``step[2:]`` j2).
    basis : ndarray, shape (6, 4)
        ``diag(T1, T2)``, the tangent frame at the point.
    covariance : ndarray, shape (4, 4)
        ``2 H^-1``: the Cramer-Rao covariance the local curvature implies, rad^2.
    """

    step: np.ndarray
    basis: np.ndarray
    covariance: np.ndarray

    @property
    def move_rad(self) -> float:
        """The larger of the two axes' turns, rad."""
        return float(max(np.linalg.norm(self.step[:2]), np.linalg.norm(self.step[2:])))

    def axis_std_deg(self) -> tuple[float, float]:
        """Standard deviations of j1 and j2 from :attr:`covariance`, degrees."""
        return (
            float(np.degrees(np.sqrt(np.trace(self.covariance[:2, :2])))),
            float(np.degrees(np.sqrt(np.trace(self.covariance[2:, 2:])))),
        )


def newton_step(moments: Moments, at: NLPSolution, max_offset_m_s2: float) -> NewtonStep | None:
    """The Newton step of the objective from ``at``; None unless the Hessian is positive definite.

    The accelerometer offset is profiled out (its Schur complement taken) when it lies inside
    ``[-max_offset_m_s2, max_offset_m_s2]``.
    """
    offset = moments.best_offset(at.j1, at.j2, max_offset_m_s2)
    gradient, hessian, basis = objective_derivatives(moments, at.j1, at.j2, offset)
    if moments.acc_weight_sum > 0.0 and abs(offset) < 0.999 * max_offset_m_s2:
        coupling = basis.T @ moments.acc_sum
        hessian = hessian - 2.0 * np.outer(coupling, coupling) / moments.acc_weight_sum
    eigenvalues, eigenvectors = np.linalg.eigh(hessian)
    if not eigenvalues[0] > 0.0:
        return None
    inverse = (eigenvectors / eigenvalues) @ eigenvectors.T
    return NewtonStep(step=-inverse @ gradient, basis=basis, covariance=2.0 * inverse)


def newton_refine(
    moments: Moments, solution: NLPSolution, max_offset_m_s2: float, first: NewtonStep | None = None
) -> NLPSolution:
    """Newton steps from ``solution`` while each lowers the objective; the last point that did.

    ``first``: the Newton step at ``solution`` on these moments, when the caller has it already.

    At most :data:`MAX_REFINEMENT_STEPS`; it stops at a step shorter than
    :data:`REFINEMENT_STOP_RAD`, a Hessian that is not positive definite, or a step that does not
    lower :meth:`~estimation.moments.Moments.corrected_cost`. IPOPT's status, iterations and
    statistics are kept. ``solution`` itself (its costs possibly from other moments) is returned
    when no step is taken, the refined point with its costs on ``moments`` otherwise.
    """
    offset = moments.best_offset(solution.j1, solution.j2, max_offset_m_s2)
    start_objective = moments.corrected_cost(solution.j1, solution.j2, offset)
    best = dataclasses.replace(solution, corrected_cost=start_objective)
    moved = False
    for iteration in range(MAX_REFINEMENT_STEPS):
        given = first if iteration == 0 else None
        newton = given if given is not None else newton_step(moments, best, max_offset_m_s2)
        if newton is None:
            break
        size = float(np.linalg.norm(newton.step))
        if not (np.isfinite(size) and size > 0.0):
            break
        j1, j2 = geodesic_step(best.j1, best.j2, newton.basis, newton.step / size, size)
        j1, j2 = normalize(j1), normalize(j2)
        offset = moments.best_offset(j1, j2, max_offset_m_s2)
        corrected = moments.corrected_cost(j1, j2, offset)
        if not corrected < best.corrected_cost:
            break
        best = dataclasses.replace(
            best,
            j1=j1,
            j2=j2,
            offset_m_s2=offset,
            cost=moments.cost(j1, j2, offset),
            corrected_cost=corrected,
        )
        moved = True
        if newton.move_rad < REFINEMENT_STOP_RAD:
            break
    return best if moved else solution


def flat_minimum(moments: Moments, at: NLPSolution, max_offset_m_s2: float, probe_rad: float) -> bool:
    """Whether ``at`` is a minimum where the Hessian is not positive definite only for flatness.

    At the exact point of noise-free data at the gyroscope constraint's kink the cost is quartic,
    its curvature vanishes and the errors-in-variables correction can even make it slightly
    negative: :func:`newton_step` then has no step. The point counts as a minimum when the objective
    is lower nowhere at ``probe_rad`` to either side along the Hessian's eigenvectors (the offset
    re-profiled at each probe). A slope or a saddle shows a lower side; a point near a quartic
    minimum does not, as soon as the quartic rise over ``probe_rad`` outweighs the remaining
    gradient.
    """
    offset = moments.best_offset(at.j1, at.j2, max_offset_m_s2)
    _, hessian, basis = objective_derivatives(moments, at.j1, at.j2, offset)
    objective = moments.corrected_cost(at.j1, at.j2, offset)
    if not (np.isfinite(objective) and np.all(np.isfinite(hessian))):
        return False
    _, eigenvectors = np.linalg.eigh(hessian)
    for direction in eigenvectors.T:
        for sign in (1.0, -1.0):
            j1, j2 = geodesic_step(at.j1, at.j2, basis, sign * direction, probe_rad)
            j1, j2 = normalize(j1), normalize(j2)
            if moments.corrected_cost(j1, j2, moments.best_offset(j1, j2, max_offset_m_s2)) < objective:
                return False
    return True
