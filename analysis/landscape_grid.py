"""The grid of candidate axis pairs and the normalised error ``e`` of the two constraints on it.

Split from :mod:`analysis.landscape` (formulas in its module docstring); import from there.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from analysis.landscape_thresholds import NEIGHBOUR_RADIUS_STEPS
from estimation.exceptions import ExcitationWarning, warn

logger = logging.getLogger("analysis.landscape")


def _cross_norms(vectors: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """``|v_k x j_a|`` for every axis ``a`` and sample ``k``: shape (n_axes, n_samples)."""
    wx, wy, wz = vectors[:, 0][None, :], vectors[:, 1][None, :], vectors[:, 2][None, :]
    jx, jy, jz = axes[:, 0][:, None], axes[:, 1][:, None], axes[:, 2][:, None]
    cx = jy * wz - jz * wy
    cy = jz * wx - jx * wz
    cz = jx * wy - jy * wx
    return np.sqrt(cx * cx + cy * cy + cz * cz)


def _max_abs_difference(x: np.ndarray, y: np.ndarray) -> float:
    """``max over k, a, b of |x[a, k] - y[b, k]|`` without forming the (a, b, k) array."""
    return float(max(np.max(x.max(axis=0) - y.min(axis=0)), np.max(y.max(axis=0) - x.min(axis=0))))


def _cell_areas(theta: np.ndarray, n_phi: int, step: float) -> np.ndarray:
    """Solid angle of each (theta, phi) cell, shape (n_theta, n_phi), sr (the pole row shares its cap)."""
    areas = np.sin(theta)[:, None] * step * step * np.ones((1, n_phi))
    areas[theta == 0.0, :] = 2.0 * math.pi * (1.0 - math.cos(step / 2.0)) / n_phi
    return areas


@dataclasses.dataclass(frozen=True, eq=False)
class _Grid:
    """The four angle grids (rad) and the unit axes: ``axes1`` row ``i_t1 * n_theta + i_p1``."""

    n_theta: int
    step: float
    theta: np.ndarray
    phi1: np.ndarray
    phi2: np.ndarray
    axes1: np.ndarray
    axes2: np.ndarray

    @property
    def n_phi2(self) -> int:
        return 2 * self.n_theta

    @property
    def cos_radius(self) -> float:
        """Cosine of the neighbourhood radius (with a rounding margin)."""
        return math.cos(NEIGHBOUR_RADIUS_STEPS * self.step) - 1e-12


def _grid_error(
    grid: _Grid, w1: np.ndarray, w2: np.ndarray, a1: np.ndarray, a2: np.ndarray
) -> tuple[np.ndarray, float, float, float]:
    """``e`` on the grid, shape (n_j1, n_j2), with ``H1`` (rad/s), ``H2`` (m/s^2) and ``max e~``."""
    from scipy.spatial.distance import cdist  # imported here: scipy.spatial adds 0.1 s to every CLI call

    g1, g2 = _cross_norms(w1, grid.axes1), _cross_norms(w2, grid.axes2)
    p1, p2 = grid.axes1 @ a1.T, grid.axes2 @ a2.T
    h1_scale = _max_abs_difference(g1, g2)
    h2_scale = _max_abs_difference(p1, p2)
    e_tilde = np.zeros((grid.axes1.shape[0], grid.axes2.shape[0]))
    for name, x, y, scale in (("gyroscope", g1, g2, h1_scale), ("accelerometer", p1, p2, h2_scale)):
        if scale > 0.0:
            e_tilde += cdist(x, y, metric="cityblock") / scale
        else:
            message = f"the {name} residual is zero on the whole grid; it is left out"
            warn(message, ExcitationWarning)
    e_tilde_max = float(e_tilde.max())
    e = e_tilde / e_tilde_max if e_tilde_max > 0.0 else e_tilde
    return e, h1_scale, h2_scale, e_tilde_max
