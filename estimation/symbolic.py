"""CasADi functions of the per-sample residuals (docs/theory.md section 2), as :mod:`estimation.residuals`.

The NLP itself uses the equivalent moment form (:mod:`estimation.moments`); these functions serve the
per-sample Jacobians of the analysis and the tests that tie the two forms together. Each function takes
column vectors; :func:`mapped` evaluates one over the rows of (N, 3) arrays with ``Function.map``.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np


@functools.cache
def gyro_residual_function() -> ca.Function:
    """``r(w1, w2, j1, j2) = |w1|^2 - (w1'j1)^2 - |w2|^2 + (w2'j2)^2`` (rad^2/s^2)."""
    w1, w2, j1, j2 = (ca.SX.sym(name, 3) for name in ("w1", "w2", "j1", "j2"))
    r = ca.dot(w1, w1) - ca.dot(w1, j1) ** 2 - ca.dot(w2, w2) + ca.dot(w2, j2) ** 2
    return ca.Function("gyro_residual", [w1, w2, j1, j2], [r], ["w1", "w2", "j1", "j2"], ["r"])


@functools.cache
def gyro_residual_norm_function() -> ca.Function:
    """``h1(w1, w2, j1, j2) = |w1 x j1| - |w2 x j2|`` (rad/s); not differentiable where ``w x j = 0``."""
    w1, w2, j1, j2 = (ca.SX.sym(name, 3) for name in ("w1", "w2", "j1", "j2"))
    h = ca.norm_2(ca.cross(w1, j1)) - ca.norm_2(ca.cross(w2, j2))
    return ca.Function("gyro_residual_norm", [w1, w2, j1, j2], [h], ["w1", "w2", "j1", "j2"], ["h"])


@functools.cache
def acc_residual_function() -> ca.Function:
    """``e(a1, a2, j1, j2) = j1'a1 - j2'a2`` (m/s^2)."""
    a1, a2, j1, j2 = (ca.SX.sym(name, 3) for name in ("a1", "a2", "j1", "j2"))
    e = ca.dot(j1, a1) - ca.dot(j2, a2)
    return ca.Function("acc_residual", [a1, a2, j1, j2], [e], ["a1", "a2", "j1", "j2"], ["e"])


def mapped(
    function: ca.Function, x1: np.ndarray, x2: np.ndarray, j1: np.ndarray, j2: np.ndarray
) -> np.ndarray:
    """Evaluate a residual function over the rows of (N, 3) signals with ``Function.map``.

    Parameters
    ----------
    function : casadi.Function
        One of the functions of this module.
    x1, x2 : ndarray, shape (N, 3)
        Signals of IMU 1 and IMU 2 (rad/s or m/s^2 as the function expects).
    j1, j2 : ndarray, shape (3,)
        Unit axes.

    Returns
    -------
    ndarray, shape (N,)
    """
    n = x1.shape[0]
    out = function.map(n)(x1.T, x2.T, np.tile(j1[:, None], (1, n)), np.tile(j2[:, None], (1, n)))
    return np.asarray(out).ravel()
