"""Levenberg-Marquardt for small nonlinear least-squares problems given by their normal equations.

For fits with a few dozen unknowns and thousands of residuals whose Jacobian has structure (the
orientation hinge of :mod:`estimation.orientation_hinge`: orthonormal rotations, a tridiagonal heading
block), ``J'J`` and ``J'r`` can be assembled in blocks far faster than ``J`` itself, and a step costs a
tiny dense solve instead of the QR of ``J`` that MINPACK's ``lmder`` (``scipy.optimize.least_squares``
with ``method="lm"``) performs. The damping is Marquardt's with Moré's scaling; the stopping rules are
lmder's, with the tolerances ``scipy.optimize.least_squares`` defaults to.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

#: Default tolerances: relative cost gain, relative step and scaled gradient (scipy's defaults).
FTOL = XTOL = GTOL = 1e-8

#: ``model(x, need_normal) -> (r, J'J, J'r)``, the last two None when ``need_normal`` is False.
NormalModel = Callable[[np.ndarray, bool], tuple[np.ndarray, np.ndarray | None, np.ndarray | None]]

_TINY = np.finfo(float).tiny


def levenberg_marquardt(
    model: NormalModel,
    x0: np.ndarray,
    *,
    max_nfev: int,
    ftol: float = FTOL,
    xtol: float = XTOL,
    gtol: float = GTOL,
) -> tuple[np.ndarray, int]:
    """Minimise ``|r(x)|^2`` from ``x0``; returns the solution and the number of residual evaluations.

    Each iteration solves ``(J'J + lambda D) s = -J'r`` with ``D`` the largest diagonal of ``J'J`` seen so
    far. A step that lowers the cost is taken and ``lambda`` shrinks by the gain ratio (Nielsen's rule);
    one that does not raises ``lambda`` fourfold. Stops when a taken step gains at most ``ftol`` of the
    cost and the linear model predicts no more, when a step is below ``xtol (xtol + |x|)``, when the
    scaled gradient ``max |J'r|_k / sqrt(D_k) / |r|`` is at most ``gtol``, or after ``max_nfev``
    evaluations of ``r``.

    Parameters
    ----------
    model : callable
        ``model(x, need_normal) -> (r, J'J, J'r)``: residual vector (any unit) and, when asked for, the
        normal-equation matrix and vector.
    x0 : ndarray, shape (P,)
    max_nfev : int
        Budget of residual evaluations (at least 1).
    ftol, xtol, gtol : float
        Tolerances as in ``scipy.optimize.least_squares``.

    Returns
    -------
    x : ndarray, shape (P,)
    nfev : int
    """
    x = np.array(x0, dtype=np.float64)
    r, jtj, jtr = model(x, True)
    cost = float(r @ r)
    nfev = 1
    scale = np.maximum(np.diag(jtj).copy(), _TINY)
    damping = 1e-3 * float(scale.max())
    while nfev < max_nfev:
        if float(np.max(np.abs(jtr) / np.sqrt(scale))) <= gtol * max(math.sqrt(cost), _TINY):
            break
        try:
            step = np.linalg.solve(jtj + damping * np.diag(scale), -jtr)
        except np.linalg.LinAlgError:
            damping *= 10.0
            continue
        trial = x + step
        r_new, _, _ = model(trial, False)
        nfev += 1
        cost_new = float(r_new @ r_new)
        predicted = -float(step @ (2.0 * jtr + jtj @ step))
        step_small = float(np.linalg.norm(step)) <= xtol * (xtol + float(np.linalg.norm(x)))
        if cost_new < cost:
            gain = (cost - cost_new) / predicted if predicted > 0.0 else 0.0
            converged = (cost - cost_new <= ftol * cost and predicted <= ftol * cost) or step_small
            x, cost = trial, cost_new
            damping *= max(1.0 / 3.0, 1.0 - (2.0 * gain - 1.0) ** 3) if gain > 0.0 else 2.0
            if converged:
                break
            r, jtj, jtr = model(x, True)
            scale = np.maximum(scale, np.diag(jtj))
        else:
            if step_small or predicted <= ftol * cost:
                break
            damping *= 4.0
    return x, nfev
