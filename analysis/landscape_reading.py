"""Reading the reduced map ``e_min``: prominences, the distinct minima and the flatness quantile.

The rules are described in :mod:`analysis.landscape` and ``docs/landscape.md``. Split from
:mod:`analysis.landscape`; import from there.
"""

from __future__ import annotations

import math

import numpy as np

from analysis.landscape_grid import _Grid
from analysis.landscape_result import LandscapeMinimum
from analysis.landscape_thresholds import MAX_LEVEL_FRACTION, MERGE_RADIUS_STEPS, MIN_PROMINENCE_FRACTION
from estimation.geometry import vector_angle_deg


def _weighted_quantile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    order = np.argsort(values, kind="stable")
    cum = np.cumsum(weights[order])
    k = int(np.searchsorted(cum, q * cum[-1]))
    return float(values[order][min(k, len(order) - 1)])


def _prominences(values: np.ndarray, neighbours: list[np.ndarray]) -> dict[int, float]:
    """Local minima of ``values`` on a graph and their prominences (union-find, lowest first).

    Nodes are added in increasing order of value (ties by index). A node none of whose neighbours
    has been added is a local minimum (the neighbourhood test) and starts a basin. When a node joins
    basins, all but the lowest die; a dying basin's prominence is the joining node's value minus its
    minimum (the saddle height). The lowest basin of each connected component gets
    ``max(values) - its minimum``.
    """
    n = len(values)
    parent = np.full(n, -1, dtype=np.int64)

    def find(i: int) -> int:
        root = i
        while parent[root] != root:
            root = int(parent[root])
        while parent[i] != root:
            parent[i], i = root, int(parent[i])
        return root

    prominence: dict[int, float] = {}
    top = float(values.max())
    for i in np.argsort(values, kind="stable"):
        i = int(i)
        roots = {find(int(j)) for j in neighbours[i] if parent[j] >= 0}
        parent[i] = i
        if not roots:
            continue
        ordered = sorted(roots, key=lambda r: (values[r], r))
        keep = ordered[0]
        for r in ordered[1:]:
            prominence[r] = float(values[i] - values[r])
            parent[r] = keep
        parent[i] = keep
    for i in range(n):
        if find(i) == i:
            prominence[i] = top - float(values[i])
    return prominence


def axis_pair_distance_deg(j1a: np.ndarray, j2a: np.ndarray, j1b: np.ndarray, j2b: np.ndarray) -> float:
    """Distance of two axis pairs up to the global sign, deg (in [0, 180]).

    ``min over s = +-1 of max(angle(j1a, s j1b), angle(j2a, s j2b))`` with sign-sensitive vector
    angles: ``(j1, j2)`` and ``(-j1, -j2)`` are the same pair (distance 0), while the sign pairing
    ``(j1, -j2)`` is 180 deg from ``(j1, j2)``.

    Parameters
    ----------
    j1a, j2a, j1b, j2b : ndarray, shape (3,)
        Axes in the frames of IMU 1 (``j1``) and IMU 2 (``j2``); normalised internally.
    """
    return min(max(vector_angle_deg(j1a, s * j1b), vector_angle_deg(j2a, s * j2b)) for s in (1.0, -1.0))


class _MinimumFactory:
    """Builds :class:`LandscapeMinimum` objects for cells of the ``j2`` grid."""

    def __init__(self, grid: _Grid, e: np.ndarray) -> None:
        self.grid = grid
        self.e = e
        self.e_min = e.min(axis=0)
        self.argmin = e.argmin(axis=0)

    def __call__(self, cell: int, prominence: float, j1_row: int | None = None) -> LandscapeMinimum:
        """The minimum at ``j2`` cell ``cell``, with the argmin ``j1`` or the given ``j1_row``."""
        grid = self.grid
        i_t, i_p = divmod(cell, grid.n_phi2)
        a = int(self.argmin[cell]) if j1_row is None else int(j1_row)
        i_t1, i_p1 = divmod(a, grid.n_theta)
        return LandscapeMinimum(
            theta2_rad=float(grid.theta[i_t]),
            phi2_rad=float(grid.phi2[i_p]),
            theta1_rad=float(grid.theta[i_t1]),
            phi1_rad=float(grid.phi1[i_p1]),
            j1=grid.axes1[a].copy(),
            j2=grid.axes2[cell].copy(),
            value=float(self.e[a, cell]),
            prominence=prominence,
            index=(int(i_t), int(i_p)),
            index1=(int(i_t1), int(i_p1)),
        )


def _cell(grid: _Grid, m: LandscapeMinimum) -> int:
    return m.index[0] * grid.n_phi2 + m.index[1]


def _row1(grid: _Grid, m: LandscapeMinimum) -> int:
    return m.index1[0] * grid.n_theta + m.index1[1]


def _is_sign_pair(a: LandscapeMinimum, b: LandscapeMinimum, tol_deg: float) -> bool:
    """``b`` is ``(j1, -j2)`` of ``a``: the same ``j1`` and antipodal ``j2``, within ``tol_deg``."""
    return vector_angle_deg(a.j1, b.j1) <= tol_deg and vector_angle_deg(a.j2, -b.j2) <= tol_deg


def _slopes_across_rim(grid: _Grid, e: np.ndarray, m: LandscapeMinimum) -> bool:
    """Whether the axis pair of ``m`` is lower just beyond the rim of the ``j1`` hemisphere.

    The neighbours of ``j1`` beyond the rim are on the grid as ``-j1'``, paired with ``-j2'`` (the
    same axis pairs up to the global sign). If one of those pairs is lower, ``e_min`` has a minimum
    here only because the rim cuts off a slope, not because the axis pair is a minimum.
    """
    near1 = np.flatnonzero(grid.axes1 @ -m.j1 >= grid.cos_radius)
    if near1.size == 0:
        return False
    near2 = np.flatnonzero(grid.axes2 @ -m.j2 >= grid.cos_radius)
    return bool(e[np.ix_(near1, near2)].min() < m.value)


def _distinct_minima(grid: _Grid, e: np.ndarray, minimum: _MinimumFactory) -> tuple[LandscapeMinimum, ...]:
    """The distinct minima of ``e_min``, lowest first (see :class:`Landscape` and the module notes).

    1. Local minima of ``e_min`` on the ``j2`` sphere (cells with the same direction, the
       ``theta2 = 0`` row, are one node; neighbours within ``NEIGHBOUR_RADIUS_STEPS`` grid steps)
       with a prominence of at least ``MIN_PROMINENCE_FRACTION`` of the range.
    2. Lowest first, each candidate is kept when it is the sign partner ``(j1, -j2)`` of a kept
       minimum (antipodal ``j2``, and that minimum's ``j1`` with this ``j2`` is within the level
       threshold); it is then reported with that ``j1``. Otherwise it is dropped when it only
       slopes across the rim of the ``j1`` hemisphere or lies within ``MERGE_RADIUS_STEPS`` grid
       steps of a kept pair up to the global sign (the rim shows an axis pair twice).
    3. Only minima at most ``MAX_LEVEL_FRACTION`` of the range above the global minimum remain.
    """
    e_min = minimum.e_min
    lowest = float(e_min.min())
    value_range = float(e_min.max()) - lowest
    level = MAX_LEVEL_FRACTION * value_range
    merge_deg = MERGE_RADIUS_STEPS * math.degrees(grid.step)

    _, first = np.unique(np.round(grid.axes2, 12), axis=0, return_index=True)
    directions = grid.axes2[first]
    close = directions @ directions.T >= grid.cos_radius
    np.fill_diagonal(close, False)
    prominence = _prominences(e_min[first], [np.flatnonzero(row) for row in close])
    deep = [node for node, p in prominence.items() if p >= MIN_PROMINENCE_FRACTION * value_range]
    candidates = sorted(
        (minimum(int(first[node]), prominence[node]) for node in deep), key=lambda m: (m.value, m.index)
    )

    kept: list[LandscapeMinimum] = []
    for m in candidates:
        cell = _cell(grid, m)
        partner = next(
            (
                k
                for k in kept
                if vector_angle_deg(k.j2, -m.j2) <= merge_deg
                and float(e[_row1(grid, k), cell]) - lowest <= level
            ),
            None,
        )
        if partner is not None:
            if vector_angle_deg(partner.j1, m.j1) > merge_deg:
                m = minimum(cell, m.prominence, j1_row=_row1(grid, partner))
            kept.append(m)
        elif not _slopes_across_rim(grid, e, m) and all(
            axis_pair_distance_deg(m.j1, m.j2, k.j1, k.j2) > merge_deg for k in kept
        ):
            kept.append(m)
    return tuple(sorted((m for m in kept if m.value - lowest <= level), key=lambda m: m.value))
