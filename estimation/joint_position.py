"""Joint position with the exact accelerometer constraint (THEORY.md section 2, third bullet).

With ``o_i`` the joint centre relative to sensor i, in the frame of sensor i (m), the specific force of
the joint centre seen from sensor i is ``a_i + K_i o_i`` with ``K_i = [dw_i/dt]x + [w_i]x^2`` (tangential
and centripetal terms). Both sensors see the same point, so its projections on the axis agree at any
speed::

    e = j1'(a1 + K1 o1) - j2'(a2 + K2 o2) - c = 0.

(THEORY.md writes the correction with a minus sign; that form holds for the sensor position relative
to the joint, ``-o_i``.) The residual is linear in ``u = [j1, j2, vec(j1 o1'), vec(j2 o2')]`` because
``j'K o = vec(K) . vec(j o')``, so with fixed weights its weighted sum of squares is again a fixed-size
moment form (24 x 24), and one CasADi NLP in ``(j1, j2, o1, o2, c)`` serves every trial. The point is
determined only up to a shift along the axis (``o_i + t j_i`` for a common ``t``); the gauge
``j1'o1 + j2'o2 = 0`` picks the point closest to both sensors.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from estimation.exceptions import SolverError
from estimation.geometry import skew
from estimation.moments import LIFTED_SIZE, SQRT2
from estimation.nlp import DEFAULT_IPOPT_OPTIONS

logger = logging.getLogger(__name__)

#: Length of the lifted vector of the exact accelerometer residual.
EXACT_SIZE = 24

#: Floor of the exact residual's standard deviation for model errors (mount motion, timing), m/s^2.
EXACT_MODEL_FLOOR_M_S2 = 0.05


def _monomials(j: ca.SX) -> ca.SX:
    return ca.vertcat(
        j[0] ** 2, j[1] ** 2, j[2] ** 2, SQRT2 * j[0] * j[1], SQRT2 * j[0] * j[2], SQRT2 * j[1] * j[2]
    )


def exact_features(
    acc1: np.ndarray,
    gyr1: np.ndarray,
    dgyr1: np.ndarray,
    acc2: np.ndarray,
    gyr2: np.ndarray,
    dgyr2: np.ndarray,
) -> np.ndarray:
    """Rows ``d_k = [a1, -a2, vec(K1), -vec(K2)]`` of the exact residual, shape (24, N).

    Parameters
    ----------
    acc1, acc2 : ndarray, shape (N, 3)
        Specific forces, m/s^2.
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rates, rad/s.
    dgyr1, dgyr2 : ndarray, shape (N, 3)
        Angular accelerations, rad/s^2.
    """
    out = np.empty((EXACT_SIZE, acc1.shape[0]))
    out[0:3] = acc1.T
    out[3:6] = -acc2.T
    for offset, gyr, dgyr, sign in ((6, gyr1, dgyr1, 1.0), (15, gyr2, dgyr2, -1.0)):
        w = skew(gyr)
        kernel = skew(dgyr) + w @ w
        out[offset : offset + 9] = sign * kernel.reshape(-1, 9).T
    return out


def lifted_exact(j1: np.ndarray, j2: np.ndarray, o1: np.ndarray, o2: np.ndarray) -> np.ndarray:
    """``u = [j1, j2, vec(j1 o1'), vec(j2 o2')]`` (row-major outer products), shape (24,)."""
    return np.concatenate([j1, j2, np.outer(j1, o1).ravel(), np.outer(j2, o2).ravel()])


@dataclasses.dataclass(frozen=True)
class JointPosition:
    """Axes and joint position from the exact accelerometer constraint.

    Attributes
    ----------
    j1, j2 : ndarray, shape (3,)
        Unit axes (refined jointly with the position), each in its sensor's frame.
    o1_m, o2_m : ndarray, shape (3,)
        Joint centre relative to IMU 1 (IMU 2), in that sensor's frame, m; the point on the axis
        closest to both sensors (``j1'o1 + j2'o2 = 0``).
    o1_std_m, o2_std_m : float or None
        Cramer-Rao standard deviation of the position perpendicular to the axis (root of the trace of
        its covariance block), m; None when not determined.
    acc_offset_m_s2 : float
        Constant offset of the exact residual, m/s^2.
    exact_rms_m_s2 : float
        RMS of the exact accelerometer residual at the solution, m/s^2.
    slow_rms_m_s2 : float
        RMS of the slow-motion residual ``j1'a1 - j2'a2 - c`` at the same axes, for comparison, m/s^2.
    success : bool
    status : str
        IPOPT's return status.
    """

    j1: np.ndarray
    j2: np.ndarray
    o1_m: np.ndarray
    o2_m: np.ndarray
    o1_std_m: float | None
    o2_std_m: float | None
    acc_offset_m_s2: float
    exact_rms_m_s2: float
    slow_rms_m_s2: float
    success: bool
    status: str

    def summary(self) -> str:
        """One paragraph for people."""
        std = (
            "not determined"
            if self.o1_std_m is None or self.o2_std_m is None
            else f"+- {1e3 * self.o1_std_m:.1f} mm / {1e3 * self.o2_std_m:.1f} mm"
        )
        return (
            f"Joint centre: o1 = {np.array2string(1e3 * self.o1_m, precision=1)} mm (IMU 1 frame), "
            f"o2 = {np.array2string(1e3 * self.o2_m, precision=1)} mm (IMU 2 frame), {std} perpendicular "
            f"to the axis; exact accelerometer residual {self.exact_rms_m_s2:.3g} m/s^2 RMS "
            f"(slow-motion model {self.slow_rms_m_s2:.3g})"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values."""
        out = dataclasses.asdict(self)
        for key in ("j1", "j2", "o1_m", "o2_m"):
            out[key] = [float(v) for v in out[key]]
        return out


class JointPositionNLP:
    """The joint NLP in ``(j1, j2, o1, o2, c)``, built once; data enter as moment parameters.

    Parameters
    ----------
    ipopt_options : mapping, optional
        IPOPT options merged over :data:`estimation.nlp.DEFAULT_IPOPT_OPTIONS`.
    """

    def __init__(self, ipopt_options: Mapping[str, Any] | None = None) -> None:
        x = ca.SX.sym("x", 13)
        j1, j2, o1, o2, offset = x[0:3], x[3:6], x[6:9], x[9:12], x[12]
        sizes = (LIFTED_SIZE * LIFTED_SIZE, LIFTED_SIZE, LIFTED_SIZE, 1, LIFTED_SIZE,
                 EXACT_SIZE * EXACT_SIZE, EXACT_SIZE, EXACT_SIZE, 1, EXACT_SIZE, 1, 1)  # fmt: skip
        p = ca.SX.sym("p", int(sum(sizes)))
        edges = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        g_mat, z0, b_g, c_g, kappa, a_mat, u0, b_a, c_a, s_a, w_a, scale = (
            p[edges[i] : edges[i + 1]] for i in range(len(sizes))
        )
        g_mat = ca.reshape(g_mat, LIFTED_SIZE, LIFTED_SIZE)
        a_mat = ca.reshape(a_mat, EXACT_SIZE, EXACT_SIZE)
        dz = ca.vertcat(1, _monomials(j1), _monomials(j2)) - z0
        gyro = c_g + 2.0 * ca.dot(b_g, dz) + ca.dot(dz, ca.mtimes(g_mat, dz)) - ca.dot(kappa, dz)
        u = ca.vertcat(j1, j2, ca.reshape(ca.mtimes(o1, j1.T), 9, 1), ca.reshape(ca.mtimes(o2, j2.T), 9, 1))
        du = u - u0
        acc = c_a + 2.0 * ca.dot(b_a, du) + ca.dot(du, ca.mtimes(a_mat, du))
        acc = acc - 2.0 * offset * ca.dot(s_a, u) + offset**2 * w_a
        constraints = ca.vertcat(ca.dot(j1, j1) - 1.0, ca.dot(j2, j2) - 1.0, ca.dot(j1, o1) + ca.dot(j2, o2))
        merged = dict(DEFAULT_IPOPT_OPTIONS)
        merged.update(dict(ipopt_options or {}))
        self._solver = ca.nlpsol(
            "hinge_joint_position", "ipopt",
            {"x": x, "p": p, "f": scale * (gyro + acc), "g": constraints},
            {"ipopt": merged, "print_time": False, "error_on_fail": False},
        )  # fmt: skip
        self._sizes = sizes

    def solve(
        self, params: np.ndarray, x0: np.ndarray, max_offset_m_s2: float
    ) -> tuple[np.ndarray, str, bool]:
        """Polish ``x0``; returns the solution (13,), IPOPT's status and success."""
        lbx = np.full(13, -np.inf)
        ubx = np.full(13, np.inf)
        lbx[12], ubx[12] = -max_offset_m_s2, max_offset_m_s2
        x0 = np.array(x0, dtype=np.float64)
        x0[12] = float(np.clip(x0[12], -max_offset_m_s2, max_offset_m_s2))
        sol = self._solver(x0=x0, p=params, lbg=0.0, ubg=0.0, lbx=lbx, ubx=ubx)
        stats = self._solver.stats()
        status = str(stats.get("return_status", "unknown"))
        success = bool(stats.get("success", False)) or status == "Solved_To_Acceptable_Level"
        return np.asarray(sol["x"]).ravel(), status, success


def exact_moments(
    features: np.ndarray, weight: np.ndarray, center: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, float]:
    """Centred moments ``(A, b, c, s, W)`` of the exact residual (see :class:`estimation.moments.Moments`)."""
    weighted = features * weight
    a_mat = weighted @ features.T
    residual = center @ features
    return (
        0.5 * (a_mat + a_mat.T),
        weighted @ residual,
        float(np.dot(weight * residual, residual)),
        features @ weight,
        float(weight.sum()),
    )


def initial_position(
    features: np.ndarray, weight: np.ndarray, j1: np.ndarray, j2: np.ndarray, max_offset_m_s2: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """Closed-form ``o1, o2, c`` for fixed axes: weighted least squares under the gauge constraint."""
    base = np.concatenate([j1, j2]) @ features[:6]
    rows = np.vstack([j1 @ features[6:15].reshape(3, 3, -1), j2 @ features[15:24].reshape(3, 3, -1)])
    design = np.vstack([rows, -np.ones((1, features.shape[1]))])
    normal = (design * weight) @ design.T
    rhs = -(design * weight) @ base
    gauge = np.concatenate([j1, j2, [0.0]])
    kkt = np.block([[normal, gauge[:, None]], [gauge[None, :], np.zeros((1, 1))]])
    solution = np.linalg.lstsq(kkt, np.concatenate([rhs, [0.0]]), rcond=None)[0]
    offset = float(np.clip(solution[6], -max_offset_m_s2, max_offset_m_s2))
    return solution[:3], solution[3:6], offset


def position_std(
    features: np.ndarray, weight: np.ndarray, j1: np.ndarray, j2: np.ndarray
) -> tuple[float | None, float | None]:
    """Cramer-Rao standard deviations of ``o1, o2`` perpendicular to their axes (fixed axes), m."""
    rows = np.vstack([j1 @ features[6:15].reshape(3, 3, -1), j2 @ features[15:24].reshape(3, 3, -1)])
    info = (rows * weight) @ rows.T
    gauge = np.concatenate([j1, j2]) / np.sqrt(2.0)
    projector = np.eye(6) - np.outer(gauge, gauge)
    covariance = np.linalg.pinv(projector @ info @ projector, rcond=1e-10)
    perpendicular = []
    for block, j in ((slice(0, 3), j1), (slice(3, 6), j2)):
        p = np.eye(3) - np.outer(j, j)
        value = float(np.trace(p @ covariance[block, block] @ p))
        perpendicular.append(np.sqrt(value) if np.isfinite(value) and value >= 0 else None)
    if not np.all(np.isfinite(covariance)):
        return None, None
    return perpendicular[0], perpendicular[1]


def solve_joint_position(
    nlp: JointPositionNLP,
    gyro_params: tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray],
    features: np.ndarray,
    weight: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    max_offset_m_s2: float,
    n_samples: int,
) -> JointPosition:
    """Refine the axes jointly with the joint position from a closed-form start at ``(j1, j2)``.

    Parameters
    ----------
    nlp : JointPositionNLP
    gyro_params : tuple
        ``(G, z0, b_g, c_g, kappa)`` of the gyroscope moments centred at the start.
    features : ndarray, shape (24, N)
        :func:`exact_features` of the (preprocessed) trial.
    weight : ndarray, shape (N,)
        Weights ``1 / variance`` of the exact residual.
    j1, j2 : ndarray, shape (3,)
        Start axes (the axis-only estimate).
    max_offset_m_s2 : float
        Bound of the residual's constant offset, m/s^2.
    n_samples : int
        Objective scale (samples).
    """
    o1, o2, offset = initial_position(features, weight, j1, j2, max_offset_m_s2)
    center = lifted_exact(j1, j2, o1, o2)
    a_mat, b_a, c_a, s_a, w_a = exact_moments(features, weight, center)
    g_mat, z0, b_g, c_g, kappa = gyro_params
    params = np.concatenate(
        [g_mat.ravel(order="F"), z0, b_g, [c_g], kappa, a_mat.ravel(order="F"), center, b_a, [c_a], s_a,
         [w_a], [1.0 / max(1.0, float(n_samples))]]
    )  # fmt: skip
    x0 = np.concatenate([j1, j2, o1, o2, [offset]])
    x, status, success = nlp.solve(params, x0, max_offset_m_s2)
    if not np.all(np.isfinite(x)):
        raise SolverError(f"the joint-position NLP returned non-finite values ({status})")
    nj1, nj2 = x[0:3] / np.linalg.norm(x[0:3]), x[3:6] / np.linalg.norm(x[3:6])
    no1, no2, noffset = x[6:9], x[9:12], float(x[12])
    exact = lifted_exact(nj1, nj2, no1, no2) @ features - noffset
    slow = np.concatenate([nj1, nj2]) @ features[:6] - noffset
    std1, std2 = position_std(features, weight, nj1, nj2)
    if not success:
        logger.warning("joint-position NLP did not converge: %s", status)
    return JointPosition(
        j1=nj1, j2=nj2, o1_m=no1, o2_m=no2, o1_std_m=std1, o2_std_m=std2, acc_offset_m_s2=noffset,
        exact_rms_m_s2=float(np.sqrt(np.mean(exact**2))), slow_rms_m_s2=float(np.sqrt(np.mean(slow**2))),
        success=success, status=status,
    )  # fmt: skip
