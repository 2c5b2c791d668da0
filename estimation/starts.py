"""Start values of the NLP without a user guess (docs/estimation.md, "Global by construction")."""

from __future__ import annotations

import logging

import numpy as np

from estimation.geometry import normalize, vector_angle_deg
from estimation.lifted import acc_kernel_solution, lifted_gyro_solution
from estimation.moments import Moments, grid_costs
from estimation.nlp import NLPSolution
from estimation.options import EstimationOptions

logger = logging.getLogger("estimation.problem")

#: Two solutions closer than this (degrees, on both axes) are the same start.
DISTINCT_DEG = 15.0

#: Most grid points polished in addition to the closed-form starts.
MAX_GRID_STARTS = 3

#: Most starts :func:`start_values` returns: the lifted solution, the accelerometer kernel, the grid.
MAX_STARTS = 2 + MAX_GRID_STARTS

#: The lifted solution is trusted as a start only if its matrices are this close to rank one.
MAX_LIFTED_RANK1_RATIO = 0.2


def pair_distance_deg(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> float:
    """Distance between two axis pairs up to a common sign flip, degrees (sign pairing matters)."""
    return min(max(vector_angle_deg(a[0], s * b[0]), vector_angle_deg(a[1], s * b[1])) for s in (1.0, -1.0))


def distinct_pairs(
    a1: np.ndarray, a2: np.ndarray, b1: np.ndarray, b2: np.ndarray, threshold_deg: float = DISTINCT_DEG
) -> np.ndarray:
    """Whether each pair ``(a1[m], a2[m])`` is farther than ``threshold_deg`` from each ``(b1[p], b2[p])``.

    :func:`pair_distance_deg` ``> threshold_deg`` for all M x P combinations at once, from cosines: the
    pairs differ unless both axes lie within the threshold, either with the same signs or both flipped.

    Parameters
    ----------
    a1, a2 : ndarray, shape (M, 3)
    b1, b2 : ndarray, shape (P, 3)
        Axes (normalised internally).

    Returns
    -------
    ndarray of bool, shape (M, P)
    """
    a1, a2, b1, b2 = (normalize(np.atleast_2d(v)) for v in (a1, a2, b1, b2))
    cos1, cos2 = a1 @ b1.T, a2 @ b2.T
    limit = np.cos(np.radians(threshold_deg))
    return (np.minimum(cos1, cos2) < limit) & (np.maximum(cos1, cos2) > -limit)


def start_values(
    moments: Moments,
    opts: EstimationOptions,
    grid1: np.ndarray,
    grid2: np.ndarray,
    max_offset: float,
) -> tuple[list[tuple[np.ndarray, np.ndarray]], int, float]:
    """Start values without an initial guess, and the lifted system's rank and rank-one ratio.

    The closed-form lifted gyroscope solution with the sign pairing the accelerometer prefers
    (profiled offset within ``max_offset``), the accelerometer kernel, and, when the lifted system is
    rank deficient or not rank one, the best distinct points of the grid ``grid1 x grid2`` (unit
    vectors, (K1, 3) and (K2, 3)).
    """
    starts: list[tuple[np.ndarray, np.ndarray]] = []
    lifted_rank, rank1_ratio = 0, 1.0
    if opts.use_gyroscope:
        lifted = lifted_gyro_solution(moments, rank_rtol=opts.rank_rtol)
        lifted_rank, rank1_ratio = lifted.rank, lifted.rank1_ratio
        pairings = [(lifted.j1, lifted.j2), (lifted.j1, -lifted.j2)]
        starts.append(min(pairings, key=lambda p: moments.profiled_cost(*p, max_offset)))
    if opts.use_accelerometer:
        kernel = acc_kernel_solution(moments)
        if kernel is not None:
            candidate = (kernel[0], kernel[1])
            if all(pair_distance_deg(candidate, s) > DISTINCT_DEG for s in starts):
                starts.append(candidate)
    need_grid = lifted_rank < 10 or rank1_ratio > MAX_LIFTED_RANK1_RATIO or not opts.use_gyroscope
    if need_grid:
        costs = grid_costs(moments, grid1, grid2)
        flat = costs.ravel()
        best = np.arange(flat.size)
        if flat.size > 50 * MAX_GRID_STARTS:
            best = np.argpartition(flat, 50 * MAX_GRID_STARTS - 1)[: 50 * MAX_GRID_STARTS]
        rows, cols = np.unravel_index(best[np.argsort(flat[best], kind="stable")], costs.shape)
        c1, c2 = grid1[rows], grid2[cols]
        # The best grid points in order of cost, each kept if distinct from every start kept before.
        fresh = np.ones(rows.size, dtype=bool)
        if starts:
            fresh = distinct_pairs(c1, c2, np.array([s[0] for s in starts]), np.array([s[1] for s in starts]))
            fresh = fresh.all(axis=1)
        apart = distinct_pairs(c1, c2, c1, c2)
        kept: list[int] = []
        for m in np.flatnonzero(fresh):
            if apart[m, kept].all():
                kept.append(int(m))
                if len(kept) == MAX_GRID_STARTS:
                    break
        starts.extend((grid1[rows[m]], grid2[cols[m]]) for m in kept)
        added = len(kept)
        logger.debug(
            "lifted rank %d, rank-one ratio %.3g: %d grid starts added", lifted_rank, rank1_ratio, added
        )
    return starts, lifted_rank, rank1_ratio


def start_solution(moments: Moments, start: tuple[np.ndarray, np.ndarray], max_offset: float) -> NLPSolution:
    """A start as an (unpolished) solution: its costs under ``moments``, no IPOPT iterations."""
    offset = moments.best_offset(start[0], start[1], max_offset)
    return NLPSolution(
        j1=start[0],
        j2=start[1],
        offset_m_s2=offset,
        cost=moments.cost(start[0], start[1], offset),
        corrected_cost=moments.corrected_cost(start[0], start[1], offset),
        success=True,
        status="start",
        iterations=0,
        stats={},
    )


def single_trusted_start(starts: list, lifted_rank: int, rank1_ratio: float) -> bool:
    """Whether the only start is a full-rank, nearly rank-one lifted solution (no coarse polish needed)."""
    return len(starts) == 1 and lifted_rank == 10 and rank1_ratio <= MAX_LIFTED_RANK1_RATIO
