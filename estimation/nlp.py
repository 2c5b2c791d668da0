"""The CasADi NLP of the hinge axes, solved with IPOPT (docs/theory.md section 3).

Decision variables ``x = [j1, j2]`` in R^6 (Cartesian), equality constraints ``j1'j1 = j2'j2 = 1``,
objective ``s (z(x)'G z(x) + x'A x - kappa'z(x))`` (the corrected least-squares cost of
:meth:`estimation.moments.Moments.corrected_cost`) with the moment matrices ``G``, ``A`` of
:mod:`estimation.moments` entering as NLP parameters: the solver is built once and serves every trial,
and an IPOPT iteration costs the same for 10^3 or 10^6 samples.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import threading
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from estimation.exceptions import OptionsError
from estimation.moments import LIFTED_SIZE, SQRT2, Moments

logger = logging.getLogger(__name__)

#: Looser settings of the first polish of each start (its moments are centred far from the start).
COARSE_IPOPT_OPTIONS: Mapping[str, Any] = {"tol": 1e-7, "acceptable_tol": 1e-5, "max_iter": 100}

#: IPOPT settings used unless overridden: silent, tight tolerances, exact Hessian.
DEFAULT_IPOPT_OPTIONS: Mapping[str, Any] = {
    "print_level": 0,
    "sb": "yes",
    "tol": 1e-9,
    "acceptable_tol": 1e-5,
    "acceptable_iter": 2,
    "max_iter": 200,
    "hessian_approximation": "exact",
}

#: Parameter layout (:meth:`estimation.moments.Moments.parameter_vector`): G (13 x 13), A (6 x 6),
#: z0 (13), b_g (13), c_g, y0 (6), b_a (6), c_a, s (6), W, the errors-in-variables correction (13);
#: then one objective scale per copy of the decision variables.
_SIZES = (LIFTED_SIZE * LIFTED_SIZE, 36, LIFTED_SIZE, LIFTED_SIZE, 1, 6, 6, 1, 6, 1, LIFTED_SIZE)
N_PARAMETERS = sum(_SIZES)


def _monomials(j: ca.SX) -> ca.SX:
    return ca.vertcat(
        j[0] ** 2, j[1] ** 2, j[2] ** 2, SQRT2 * j[0] * j[1], SQRT2 * j[0] * j[2], SQRT2 * j[1] * j[2]
    )


@dataclasses.dataclass(frozen=True)
class NLPSolution:
    """One IPOPT solve.

    Attributes
    ----------
    j1, j2 : ndarray, shape (3,)
        Unit axes at the solution (renormalised).
    offset_m_s2 : float
        Constant offset of the accelerometer residual at the solution, m/s^2.
    cost : float
        Weighted sum of squared residuals at the solution (dimensionless, chi-square-like; without the
        errors-in-variables correction, which is what IPOPT minimises).
    corrected_cost : float
        The objective IPOPT minimised, :meth:`estimation.moments.Moments.corrected_cost`.
    success : bool
    status : str
        IPOPT's return status.
    iterations : int
    stats : dict
        CasADi's solver statistics (timings, return status).
    """

    j1: np.ndarray
    j2: np.ndarray
    offset_m_s2: float
    cost: float
    corrected_cost: float
    success: bool
    status: str
    iterations: int
    stats: dict


def _block_objective(w: ca.SX, p: ca.SX, scale: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Objective and norm constraints of one copy of the decision variables ``w = [j1, j2, offset]``."""
    x, offset = w[:6], w[6]
    bounds = np.concatenate([[0], np.cumsum(_SIZES)])
    g_mat, a_mat, z0, b_g, c_g, y0, b_a, c_a, s_a, w_a, kappa = (
        p[int(bounds[i]) : int(bounds[i + 1])] for i in range(len(_SIZES))
    )
    g_mat = ca.reshape(g_mat, LIFTED_SIZE, LIFTED_SIZE)
    a_mat = ca.reshape(a_mat, 6, 6)
    dz = ca.vertcat(1, _monomials(x[:3]), _monomials(x[3:])) - z0
    dy = x - y0
    gyro = c_g + 2.0 * ca.dot(b_g, dz) + ca.dot(dz, ca.mtimes(g_mat, dz)) - ca.dot(kappa, dz)
    acc = c_a + 2.0 * ca.dot(b_a, dy) + ca.dot(dy, ca.mtimes(a_mat, dy))
    acc = acc - 2.0 * offset * ca.dot(s_a, x) + offset**2 * w_a
    constraints = ca.vertcat(ca.dot(x[:3], x[:3]) - 1.0, ca.dot(x[3:], x[3:]) - 1.0)
    return scale * (gyro + acc), constraints


class AxisNLP:
    """The hinge-axis NLP, built once.

    Parameters
    ----------
    ipopt_options : mapping, optional
        IPOPT options merged over :data:`DEFAULT_IPOPT_OPTIONS` (names as in the IPOPT manual, without
        the ``ipopt.`` prefix).
    coarse : bool, default False
        Merge :data:`COARSE_IPOPT_OPTIONS` too (before ``ipopt_options``), for first polishes.
    copies : int, default 1
        Independent copies of the decision variables in one NLP, objective the sum of theirs: one IPOPT
        call polishes that many starts (:meth:`solve_many`). The KKT system is block diagonal, so every
        copy ends at a local minimum of its own; IPOPT's fixed cost per call (about 1 ms, several times
        a cheap iteration) is paid once. Each copy has its own objective scale, the one it would have
        alone, so IPOPT's tolerances mean the same for each copy as in a solve of its own.
    """

    def __init__(
        self, ipopt_options: Mapping[str, Any] | None = None, *, coarse: bool = False, copies: int = 1
    ) -> None:
        if not (isinstance(copies, int) and copies >= 1):
            raise OptionsError(f"copies must be an integer >= 1; got {copies!r}")
        w = ca.SX.sym("w", 7 * copies)
        p = ca.SX.sym("p", N_PARAMETERS + copies)
        parts = [
            _block_objective(w[7 * k : 7 * k + 7], p[:N_PARAMETERS], p[N_PARAMETERS + k])
            for k in range(copies)
        ]
        objective = sum((f for f, _ in parts[1:]), parts[0][0])
        constraints = ca.vertcat(*(g for _, g in parts))
        merged = dict(DEFAULT_IPOPT_OPTIONS)
        if coarse:
            merged.update(COARSE_IPOPT_OPTIONS)
        merged.update(dict(ipopt_options or {}))
        opts = {"ipopt": merged, "print_time": False, "error_on_fail": False}
        try:
            self._solver = ca.nlpsol(
                "hinge_axis", "ipopt", {"x": w, "p": p, "f": objective, "g": constraints}, opts
            )
        except RuntimeError as exc:
            raise OptionsError(f"IPOPT rejected the options {dict(ipopt_options or {})}: {exc}") from None
        self.ipopt_options: Mapping[str, Any] = merged
        self.copies = copies

    def solve(
        self, moments: Moments, j1: np.ndarray, j2: np.ndarray, *, max_offset_m_s2: float = 0.0
    ) -> NLPSolution:
        """Polish the start (j1, j2) to a local minimum of the objective.

        Parameters
        ----------
        moments : Moments
            The trial's moment matrices (weights fixed).
        j1, j2 : ndarray, shape (3,)
            Start values (unit vectors).
        max_offset_m_s2 : float, default 0
            Bound on the free constant offset of the accelerometer residual, m/s^2.
        """
        return self.solve_many(moments, [(j1, j2)], max_offset_m_s2=max_offset_m_s2)[0]

    def solve_many(
        self,
        moments: Moments,
        starts: Sequence[tuple[np.ndarray, np.ndarray]],
        *,
        max_offset_m_s2: float = 0.0,
    ) -> list[NLPSolution]:
        """Polish up to ``copies`` starts in one IPOPT call; one solution per start.

        Unused copies repeat the first start. The solutions share IPOPT's status, iteration count and
        statistics. Each copy's objective is scaled by ``1 / max(N, |its start objective|)``.

        Raises
        ------
        OptionsError
            If there are no starts or more than ``copies``.
        """
        if not 1 <= len(starts) <= self.copies:
            raise OptionsError(f"solve_many takes 1 to {self.copies} starts; got {len(starts)}")
        offsets = [moments.best_offset(j1, j2, max_offset_m_s2) for j1, j2 in starts]
        pairs = list(zip(starts, offsets, strict=True))
        padded = pairs + [pairs[0]] * (self.copies - len(starts))
        scales = [
            1.0 / max(float(moments.n_samples), abs(moments.corrected_cost(j1, j2, c)))
            for (j1, j2), c in pairs
        ]
        params = np.concatenate(
            [moments.parameter_vector(), scales, [scales[0]] * (self.copies - len(starts))]
        )
        x0 = np.concatenate([np.concatenate([j1, j2, [c]]) for (j1, j2), c in padded])
        lbx = np.tile(np.concatenate([np.full(6, -np.inf), [-max_offset_m_s2]]), self.copies)
        ubx = np.tile(np.concatenate([np.full(6, np.inf), [max_offset_m_s2]]), self.copies)
        try:
            sol = self._solver(x0=x0, p=params, lbg=0.0, ubg=0.0, lbx=lbx, ubx=ubx)
        except RuntimeError as exc:
            logger.info("IPOPT raised: %s", exc)
            return [
                NLPSolution(
                    j1,
                    j2,
                    c,
                    moments.cost(j1, j2, c),
                    moments.corrected_cost(j1, j2, c),
                    False,
                    f"exception: {exc}",
                    0,
                    {},
                )  # fmt: skip
                for (j1, j2), c in pairs
            ]
        stats = dict(self._solver.stats())
        x = np.asarray(sol["x"]).ravel()
        status = str(stats.get("return_status", "unknown"))
        success = bool(stats.get("success", False)) or status == "Solved_To_Acceptable_Level"
        iterations = int(stats.get("iter_count", 0))
        out = []
        for k in range(len(starts)):
            block = x[7 * k : 7 * k + 7]
            j1_out = block[:3] / np.linalg.norm(block[:3])
            j2_out = block[3:6] / np.linalg.norm(block[3:6])
            offset = float(np.clip(block[6], -max_offset_m_s2, max_offset_m_s2))
            cost = moments.cost(j1_out, j2_out, offset)
            corrected = moments.corrected_cost(j1_out, j2_out, offset)
            out.append(
                NLPSolution(j1_out, j2_out, offset, cost, corrected, success, status, iterations, stats)
            )
        return out


#: Solvers :func:`shared_nlp` keeps per thread (least recently used first out).
SHARED_NLPS_PER_THREAD = 8

_shared = threading.local()


def shared_nlp(
    ipopt_options: Mapping[str, Any] | None = None, *, coarse: bool = False, copies: int = 1
) -> AxisNLP:
    """An :class:`AxisNLP` built once per thread for these settings and reused by every caller.

    Building the NLP (CasADi's derivatives, IPOPT's set-up) takes 10-35 ms, more than a whole solve of
    a typical trial, so :class:`estimation.HingeAxisProblem` instances, and with them ``identify``,
    share solvers. The cache is per thread: a CasADi/IPOPT solver must not run in two threads at once.
    """
    cache = getattr(_shared, "nlps", None)
    if cache is None:
        cache = _shared.nlps = collections.OrderedDict()
    key = (repr(sorted(dict(ipopt_options or {}).items())), bool(coarse), copies)
    nlp = cache.get(key)
    if nlp is None:
        nlp = AxisNLP(ipopt_options, coarse=coarse, copies=copies)
        cache[key] = nlp
        if len(cache) > SHARED_NLPS_PER_THREAD:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
    return nlp
