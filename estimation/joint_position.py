"""Joint position with the exact accelerometer constraint (docs/theory.md section 2, third bullet).

With ``o_i`` the joint centre relative to sensor i, in the frame of sensor i (m), the specific force of
the joint centre seen from sensor i is ``a_i + K_i o_i`` with ``K_i = [dw_i/dt]x + [w_i]x^2`` (tangential
and centripetal terms). Both sensors see the same point, so its projections on the axis agree at any
speed::

    e = j1'(a1 + K1 o1) - j2'(a2 + K2 o2) - c = 0.

(docs/theory.md, section 2, has this form; with a minus sign it holds for the sensor position
relative to the joint, ``-o_i``.) The residual is linear in ``u = [j1, j2, vec(j1 o1'), vec(j2 o2')]`` because
``j'K o = vec(K) . vec(j o')``, so with fixed weights its weighted sum of squares is again a fixed-size
moment form (24 x 24), and one CasADi NLP in ``(j1, j2, o1, o2, c)`` serves every trial. The point is
determined only up to a shift along the axis (``o_i + t j_i`` for a common ``t``); the gauge
``j1'o1 + j2'o2 = 0`` picks the point closest to both sensors.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Mapping
from typing import Any

import casadi as ca
import numpy as np

from estimation.exceptions import ConvergenceWarning, SolverError, warn
from estimation.geometry import axis_angle_deg, skew
from estimation.joint_information import (
    POSITION_NOT_IDENTIFIABLE,
    JointInformation,
    joint_information,
)
from estimation.moments import LIFTED_SIZE, SQRT2
from estimation.nlp import DEFAULT_IPOPT_OPTIONS
from estimation.noise import CHI2_1_MEDIAN

logger = logging.getLogger(__name__)

#: Length of the lifted vector of the exact accelerometer residual.
EXACT_SIZE = 24

#: Least model-error floor of the exact residual's standard deviation (mount motion, timing, the
#: low-pass acting on the nonlinear centripetal term), m/s^2; the floor itself is estimated from the
#: residuals (:func:`exact_model_floor`).
EXACT_MODEL_FLOOR_M_S2 = 0.005

#: Model floor assumed before any residuals are known (the first closed-form position), m/s^2.
INITIAL_MODEL_FLOOR_M_S2 = 0.05

#: Reweighting passes of the joint NLP (variances evaluated at the latest solution).
JOINT_REWEIGHTING_PASSES = 3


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
        its covariance, axes and offset marginalised), m; None when not determined.
    acc_offset_m_s2 : float
        Constant offset of the exact residual, m/s^2.
    exact_rms_m_s2 : float
        RMS of the exact accelerometer residual at the solution, m/s^2.
    slow_rms_m_s2 : float
        RMS of the slow-motion residual ``j1'a1 - j2'a2 - c`` at the same axes, for comparison, m/s^2.
    success : bool
    status : str
        IPOPT's return status (of the last reweighting pass).
    verdict : str
        Joint-position verdict, ``"identified"``, ``"partly_identified"`` or ``"not_identifiable"``
        (:mod:`estimation.joint_information`).
    information : JointInformation or None
        Fisher information of axes and position under the exact model, per-direction standard
        deviations and the verdict's evidence.
    model_floor_m_s2 : float
        Model-error floor of the exact residual's standard deviation, estimated from the residuals
        (:func:`exact_model_floor`), m/s^2.
    axis_only_j1, axis_only_j2 : ndarray, shape (3,) or None
        The axis-only estimate the joint solve started from.
    axis_only_std_deg : (float, float) or None
        Its Cramer-Rao bounds, degrees.
    axes_adopted : bool
        Whether :meth:`estimation.HingeAxisProblem.solve` reports these axes as the estimate
        (:func:`adopt_joint_axes`).
    axes_reason : str
        Why they were (or were not) adopted.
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
    verdict: str = POSITION_NOT_IDENTIFIABLE
    information: JointInformation | None = None
    model_floor_m_s2: float = 0.0
    axis_only_j1: np.ndarray | None = None
    axis_only_j2: np.ndarray | None = None
    axis_only_std_deg: tuple[float, float] | None = None
    axes_adopted: bool = False
    axes_reason: str = ""

    def summary(self) -> str:
        """One paragraph for people."""
        std = (
            "not determined"
            if self.o1_std_m is None or self.o2_std_m is None
            else f"+- {1e3 * self.o1_std_m:.2g} mm / {1e3 * self.o2_std_m:.2g} mm"
        )
        text = (
            f"Joint centre: o1 = {np.array2string(1e3 * self.o1_m, precision=1)} mm "
            f"(IMU 1 frame), o2 = {np.array2string(1e3 * self.o2_m, precision=1)} mm (IMU 2 frame), "
            f"{std} perpendicular to the axis; exact accelerometer residual {self.exact_rms_m_s2:.3g} m/s^2 "
            f"RMS (slow-motion model {self.slow_rms_m_s2:.3g}, model floor {self.model_floor_m_s2:.3g})"
        )
        if self.information is not None:
            text += f"; position {self.verdict}: {self.information.message}"
        if self.axes_reason:
            text += f"; axes: {self.axes_reason}"
        return text

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values."""
        out = {
            f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in ("information",)
        }
        for key in ("j1", "j2", "o1_m", "o2_m", "axis_only_j1", "axis_only_j2"):
            if out[key] is not None:
                out[key] = [float(v) for v in out[key]]
        if out["axis_only_std_deg"] is not None:
            out["axis_only_std_deg"] = [float(v) for v in out["axis_only_std_deg"]]
        out["information"] = None if self.information is None else self.information.to_dict()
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
        plain = c_g + 2.0 * ca.dot(b_g, dz) + ca.dot(dz, ca.mtimes(g_mat, dz)) + acc
        hessian, gradient = ca.hessian(plain, x)
        self._derivatives = ca.Function("hinge_joint_position_derivatives", [x, p], [gradient, hessian])
        self._sizes = sizes

    def derivatives(self, params: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradient (13,) and Hessian (13, 13) of the unscaled objective without the gyroscope correction."""
        gradient, hessian = self._derivatives(x, params)
        return np.asarray(gradient).ravel(), np.asarray(hessian)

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


@dataclasses.dataclass(frozen=True)
class ExactNoise:
    """White-noise levels entering the exact residual's variance (:func:`exact_residual_variance`).

    Attributes
    ----------
    acc_variance_m2_s4 : float
        Accelerometer white-noise variance per axis of the (filtered) samples, m^2/s^4.
    gyr_variance_rad2_s2 : float
        Gyroscope white-noise variance per axis of the (filtered) samples, rad^2/s^2.
    dgyr_variance_rad2_s4 : float
        Variance per axis of the noise in the numerical angular acceleration, rad^2/s^4
        (:func:`derivative_noise_variance`).
    gyr_relative_error : float
        Relative gyroscope model error (scale factor, mounting), dimensionless.
    weight_scale : float
        Factor on every weight ``1 / variance`` (decimation times the low-pass noise fraction).
    """

    acc_variance_m2_s4: float
    gyr_variance_rad2_s2: float
    dgyr_variance_rad2_s4: float
    gyr_relative_error: float = 0.0
    weight_scale: float = 1.0


def derivative_noise_variance(gyr_noise_rad_s: float, sampling_rate_hz: float) -> float:
    """Variance of white gyroscope noise after the central difference ``(x[k+1] - x[k-1]) / (2 dt)``.

    The difference has gain ``fs sin(2 pi f / fs)``, so white noise of variance ``s^2`` gives
    ``s^2 fs^2 / 2`` (rad^2/s^4). After the estimator's low-pass the derivative is spectral and its
    variance is ``s^2`` times :attr:`estimation.spectral.BandLimited.derivative_noise_gain_s2`.

    Parameters
    ----------
    gyr_noise_rad_s : float
        Gyroscope white-noise standard deviation per axis, rad/s.
    sampling_rate_hz : float
        Sampling rate, Hz.
    """
    return gyr_noise_rad_s**2 * sampling_rate_hz**2 / 2.0


def _lever_gradient(gyr: np.ndarray, j: np.ndarray, o: np.ndarray) -> np.ndarray:
    """Derivative of ``j'(w x (w x o)) = (j'w)(w'o) - |w|^2 (j'o)`` with respect to ``w``, shape (N, 3)."""
    return (gyr @ j)[:, None] * o + (gyr @ o)[:, None] * j - 2.0 * float(j @ o) * gyr


def exact_residual_variance(
    gyr1: np.ndarray,
    dgyr1: np.ndarray,
    gyr2: np.ndarray,
    dgyr2: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    o1: np.ndarray,
    o2: np.ndarray,
    noise: ExactNoise,
    floor_m_s2: float,
) -> np.ndarray:
    """Variance of the exact residual ``e = j1'(a1 + K1 o1) - j2'(a2 + K2 o2) - c``, m^2/s^4, shape (N,).

    First-order propagation of the noise model: ``s_a^2 (|j1|^2 + |j2|^2)`` from the accelerometers,
    ``s_w^2 |d/dw_i j_i'(w_i x (w_i x o_i))|^2`` from the rates in the centripetal term,
    ``s_dw^2 |o_i x j_i|^2`` from the numerical angular acceleration (``j'(dw x o) = dw'(o x j)``), a
    relative gyroscope error ``e_g`` on both terms, and the model floor squared. Unlike the axis-only
    accelerometer variance (:func:`estimation.noise.acc_residual_variance`), fast samples are not
    down-weighted: their lever-arm accelerations are modelled.
    """
    var = np.full(gyr1.shape[0], 2.0 * noise.acc_variance_m2_s4 + floor_m_s2**2)
    for gyr, dgyr, j, o in ((gyr1, dgyr1, j1, o1), (gyr2, dgyr2, j2, o2)):
        grad = _lever_gradient(gyr, j, o)
        var += noise.gyr_variance_rad2_s2 * np.einsum("ij,ij->i", grad, grad)
        var += noise.dgyr_variance_rad2_s4 * float(np.sum(np.cross(o, j) ** 2))
        if noise.gyr_relative_error > 0.0:
            tangential = dgyr @ np.cross(o, j)
            centripetal = (gyr @ j) * (gyr @ o) - np.einsum("ij,ij->i", gyr, gyr) * float(j @ o)
            var += noise.gyr_relative_error**2 * (tangential**2 + 4.0 * centripetal**2)
    return var


def exact_model_floor(residual: np.ndarray, noise_variance: np.ndarray) -> float:
    """Model-error floor of the exact residual, m/s^2: what the noise model leaves unexplained.

    ``sqrt(median(e^2 / median(chi2_1) - v0))`` over the samples (as
    :func:`estimation.noise.estimate_relative_error` does for the gyroscope), at least
    :data:`EXACT_MODEL_FLOOR_M_S2`. Medians keep it robust to a few bad samples.
    """
    excess = float(np.median(residual**2 / CHI2_1_MEDIAN - noise_variance))
    return float(max(EXACT_MODEL_FLOOR_M_S2, np.sqrt(max(excess, 0.0))))


def lever_excitation(features: np.ndarray, j1: np.ndarray, j2: np.ndarray) -> tuple[float, float]:
    """RMS over samples of ``|K_i' j_i|``, the coefficient of ``o_i`` in the exact residual, 1/s^2."""
    out = []
    for rows, j in ((features[6:15], j1), (features[15:24], j2)):
        coefficient = np.einsum("a,abn->bn", j, rows.reshape(3, 3, -1))
        out.append(float(np.sqrt(np.mean(np.sum(coefficient**2, axis=0)))))
    return out[0], out[1]


def nlp_parameters(gyro_params: tuple, features: np.ndarray, weight: np.ndarray, center: np.ndarray,
                   n_samples: int) -> np.ndarray:  # fmt: skip
    """Parameter vector of :class:`JointPositionNLP`.

    The gyroscope moments ``gyro_params``, the exact moments of ``features`` under ``weight`` centred
    at ``center`` (:func:`lifted_exact`), and the objective scale ``1 / n_samples``.
    """
    a_mat, b_a, c_a, s_a, w_a = exact_moments(features, weight, center)
    g_mat, z0, b_g, c_g, kappa = gyro_params
    return np.concatenate(
        [g_mat.ravel(order="F"), z0, b_g, [c_g], kappa, a_mat.ravel(order="F"), center, b_a, [c_a], s_a,
         [w_a], [1.0 / max(1.0, float(n_samples))]]
    )  # fmt: skip


def solve_joint_position(
    nlp: JointPositionNLP,
    gyro_params: tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray],
    features: np.ndarray,
    rates: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    noise: ExactNoise,
    j1: np.ndarray,
    j2: np.ndarray,
    max_offset_m_s2: float,
    n_samples: int,
    *,
    max_std_m: float,
    robust: Callable[[np.ndarray], np.ndarray] | None = None,
) -> JointPosition:
    """Refine the axes jointly with the joint position, reweighting at the solution.

    A closed-form position at the start axes, then :data:`JOINT_REWEIGHTING_PASSES` solves of the
    joint NLP, each with the exact residual's variances (:func:`exact_residual_variance`) and model
    floor (:func:`exact_model_floor`) evaluated at the previous solution (iteratively reweighted least
    squares). The information and verdict come from the last pass
    (:func:`estimation.joint_information.joint_information`).

    Parameters
    ----------
    nlp : JointPositionNLP
    gyro_params : tuple
        ``(G, z0, b_g, c_g, kappa)`` of the gyroscope moments centred at the start.
    features : ndarray, shape (24, N)
        :func:`exact_features` of the (preprocessed) trial.
    rates : tuple of 4 ndarrays, shape (N, 3)
        ``(gyr1, dgyr1, gyr2, dgyr2)``: rates (rad/s) and angular accelerations (rad/s^2).
    noise : ExactNoise
    j1, j2 : ndarray, shape (3,)
        Start axes (the axis-only estimate).
    max_offset_m_s2 : float
        Bound of the residual's constant offset, m/s^2.
    n_samples : int
        Objective scale (samples).
    max_std_m : float
        Standard deviation up to which a position direction counts as identified, m.
    robust : callable, optional
        Robust factor of each sample from its normalised exact residual ``e sqrt(w)``.
    """
    start1, start2 = j1, j2
    gyr1, dgyr1, gyr2, dgyr2 = rates
    zero = np.zeros(3)

    def weights(j1, j2, o1, o2, floor):
        var = exact_residual_variance(gyr1, dgyr1, gyr2, dgyr2, j1, j2, o1, o2, noise, floor)
        return noise.weight_scale / var, var - floor**2

    weight, _ = weights(j1, j2, zero, zero, INITIAL_MODEL_FLOOR_M_S2)
    o1, o2, offset = initial_position(features, weight, j1, j2, max_offset_m_s2)
    status, success = "not run", False
    x = np.concatenate([j1, j2, o1, o2, [offset]])
    for _ in range(JOINT_REWEIGHTING_PASSES):
        _, v0 = weights(j1, j2, o1, o2, 0.0)
        floor = exact_model_floor(lifted_exact(j1, j2, o1, o2) @ features - offset, v0)
        weight, _ = weights(j1, j2, o1, o2, floor)
        if robust is not None:
            weight = weight * robust((lifted_exact(j1, j2, o1, o2) @ features - offset) * np.sqrt(weight))
        params = nlp_parameters(gyro_params, features, weight, lifted_exact(j1, j2, o1, o2), n_samples)
        x, status, success = nlp.solve(params, np.concatenate([j1, j2, o1, o2, [offset]]), max_offset_m_s2)
        if not np.all(np.isfinite(x)):
            raise SolverError(f"the joint-position NLP returned non-finite values ({status})")
        j1, j2 = x[0:3] / np.linalg.norm(x[0:3]), x[3:6] / np.linalg.norm(x[3:6])
        o1, o2, offset = x[6:9], x[9:12], float(x[12])
        logger.debug("joint-position pass: floor %.3g m/s^2, %s", floor, status)
    x = np.concatenate([j1, j2, o1, o2, [offset]])
    gradient, hessian = nlp.derivatives(params, x)
    info = joint_information(
        x, gradient, hessian,
        offset_free=abs(offset) < 0.999 * max_offset_m_s2,
        lever_excitation_s2=lever_excitation(features, j1, j2),
        max_std_m=max_std_m,
    )  # fmt: skip
    exact = lifted_exact(j1, j2, o1, o2) @ features - offset
    slow = np.concatenate([j1, j2]) @ features[:6] - offset
    if not success:
        warn(f"joint-position NLP did not converge: {status}", ConvergenceWarning)
    return JointPosition(
        j1=j1, j2=j2, o1_m=o1, o2_m=o2, o1_std_m=info.perpendicular_std_m(1),
        o2_std_m=info.perpendicular_std_m(2), acc_offset_m_s2=offset,
        exact_rms_m_s2=float(np.sqrt(np.mean(exact**2))), slow_rms_m_s2=float(np.sqrt(np.mean(slow**2))),
        success=success, status=status, verdict=info.verdict, information=info, model_floor_m_s2=floor,
        axis_only_j1=start1, axis_only_j2=start2,
    )  # fmt: skip


#: The joint axes must agree with the axis-only ones within this many combined standard deviations.
ADOPTION_AGREEMENT_SIGMA = 4.0


def adopt_joint_axes(
    position: JointPosition, axis_only_std_deg: tuple[float, float] | None
) -> tuple[bool, str]:
    """Whether the joint model's axes are better supported than the axis-only ones, and why.

    They are adopted when (1) the joint NLP converged, (2) the joint position is at least partly
    identified (otherwise the exact model adds no lever-arm information and the axis-only weighting
    is the tested one), (3) their Cramer-Rao bound under the exact model is below the axis-only bound
    for both axes, and (4) each joint axis lies within :data:`ADOPTION_AGREEMENT_SIGMA` combined
    standard deviations of its axis-only counterpart (a larger gap means one of the two models is
    wrong, e.g. a moving joint centre, and the simpler model is kept).

    Parameters
    ----------
    position : JointPosition
    axis_only_std_deg : (float, float) or None
        Cramer-Rao bounds of the axis-only estimate, degrees.
    """
    info = position.information
    if not position.success:
        return False, f"kept the axis-only axes: the joint NLP did not converge ({position.status})"
    if info is None or position.verdict == POSITION_NOT_IDENTIFIABLE:
        return False, "kept the axis-only axes: the joint position is not identifiable"
    if info.axis_std_deg is None or axis_only_std_deg is None:
        return False, "kept the axis-only axes: no Cramer-Rao bound to compare"
    joint_std, only_std = info.axis_std_deg, axis_only_std_deg
    if any(a >= b for a, b in zip(joint_std, only_std, strict=True)):
        return False, (
            f"kept the axis-only axes: the exact model does not lower the bound ({joint_std[0]:.3g}/"
            f"{joint_std[1]:.3g} deg vs {only_std[0]:.3g}/{only_std[1]:.3g} deg)"
        )
    gaps = (
        axis_angle_deg(position.j1, position.axis_only_j1),
        axis_angle_deg(position.j2, position.axis_only_j2),
    )
    for gap, a, b in zip(gaps, joint_std, only_std, strict=True):
        if gap > ADOPTION_AGREEMENT_SIGMA * np.hypot(a, b):
            return False, (
                f"kept the axis-only axes: the joint axes differ by {gap:.3g} deg, more than "
                f"{ADOPTION_AGREEMENT_SIGMA:g} combined standard deviations (model error suspected)"
            )
    return True, (
        f"adopted the joint model's axes: Cramer-Rao bound {joint_std[0]:.3g}/{joint_std[1]:.3g} deg vs "
        f"{only_std[0]:.3g}/{only_std[1]:.3g} deg axis-only, consistent within "
        f"{ADOPTION_AGREEMENT_SIGMA:g} sigma"
    )


#: Window of the Savitzky-Golay angular acceleration of unfiltered rates, s (cubic fit).
DERIVATIVE_WINDOW_S = 0.1


def smoothed_angular_acceleration(
    gyr1: np.ndarray, gyr2: np.ndarray, sampling_rate_hz: float, gyr_noise_rad_s: float
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Angular accelerations of unfiltered rates by a cubic Savitzky-Golay derivative, rad/s^2.

    Without a low-pass the central difference amplifies white rate noise to ``s fs / sqrt2`` per
    sample (0.35 rad/s^2 at 100 Hz), which swamps the tangential term ``dw x o`` at 0.15 m. A cubic fit
    over :data:`DERIVATIVE_WINDOW_S` keeps motion up to several Hz and has the noise variance
    ``s^2 sum_k c_k^2`` of its coefficients ``c_k``. Returns ``(dgyr1, dgyr2, variance)`` or None when
    the window would hold fewer than 7 samples.
    """
    from scipy.signal import savgol_coeffs, savgol_filter

    window = int(round(DERIVATIVE_WINDOW_S * sampling_rate_hz)) | 1
    if window < 7 or window > gyr1.shape[0]:
        return None
    delta = 1.0 / sampling_rate_hz
    coefficients = savgol_coeffs(window, 3, deriv=1, delta=delta)
    out = [savgol_filter(g, window, 3, deriv=1, delta=delta, axis=0) for g in (gyr1, gyr2)]
    return out[0], out[1], float(gyr_noise_rad_s**2 * np.sum(coefficients**2))
