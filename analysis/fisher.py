"""Fisher information and Cramer-Rao bounds of the hinge axes (docs/theory.md section 6).

The information lives on the tangent space of the two unit spheres: each axis is perturbed as
``j_i + T_i d_i`` with two orthonormal vectors ``T_i`` perpendicular to it, so the matrix is 4 x 4 in
``d = [d1, d2]`` (radians). A 6 x 6 Euclidean matrix would be rank deficient by construction.

The residual variances come from an explicit white-noise model (:class:`estimation.NoiseModel`). The
model leaves out gyroscope bias (removed from rest phases before the analysis), accelerometer bias
(a bounded offset of the accelerometer residual is treated as a nuisance parameter), lever-arm
accelerations beyond the down-weighting bound, soft-tissue and mounting motion, and timing errors:
the bounds describe what white sensor noise alone allows.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from estimation import AxisEstimate, EstimationOptions, HingeAxisProblem, NoiseModel, Trial
from estimation.exceptions import HingeAxisError
from estimation.joint_information import JointInformation
from estimation.problem import AxisEvaluation


def d_criterion(fisher: np.ndarray) -> float:
    """D-criterion ``log det F`` (larger is better); ``-inf`` for a singular matrix.

    Parameters
    ----------
    fisher : ndarray, shape (K, K)
        Symmetric Fisher information matrix, e.g. the 4 x 4 tangent-space matrix of
        :class:`FisherReport` (rad^-2).

    Returns
    -------
    float
        ``log det F`` (of a 4 x 4 matrix in rad^-2: the log of rad^-8); ``-inf`` unless the
        determinant is positive.
    """
    sign, logdet = np.linalg.slogdet(fisher)
    return float(logdet) if sign > 0 else float("-inf")


def a_criterion(fisher: np.ndarray) -> float:
    """A-criterion ``trace F^-1`` in rad^2 (smaller is better); ``inf`` for a singular matrix.

    Parameters
    ----------
    fisher : ndarray, shape (K, K)
        Symmetric Fisher information matrix, e.g. the 4 x 4 tangent-space matrix of
        :class:`FisherReport` (rad^-2).

    Returns
    -------
    float
        ``trace F^-1``, rad^2 (the sum of the Cramer-Rao variances); ``inf`` when the smallest
        eigenvalue is not positive.
    """
    evals = np.linalg.eigvalsh(fisher)
    return float(np.sum(1.0 / evals)) if evals[0] > 0 else float("inf")


def e_criterion(fisher: np.ndarray) -> float:
    """E-criterion: the smallest eigenvalue of ``F`` in rad^-2 (larger is better).

    Parameters
    ----------
    fisher : ndarray, shape (K, K)
        Symmetric Fisher information matrix, e.g. the 4 x 4 tangent-space matrix of
        :class:`FisherReport` (rad^-2).

    Returns
    -------
    float
        The smallest eigenvalue, rad^-2 (0 or below for a singular matrix).
    """
    return float(np.linalg.eigvalsh(fisher)[0])


@dataclasses.dataclass(frozen=True)
class FisherReport:
    """Fisher information of (j1, j2) for one trial, and what follows from it.

    Attributes
    ----------
    j1, j2 : ndarray, shape (3,)
        Axes at which the information is evaluated (unit, each in its own sensor frame).
    fisher : ndarray, shape (4, 4)
        Information matrix, rad^-2, in the tangent coordinates of ``basis``.
    basis : ndarray, shape (6, 4)
        ``diag(T1, T2)``: tangent directions of j1 (columns 0-1) and j2 (columns 2-3).
    gyro_fisher, acc_fisher : ndarray, shape (4, 4)
        Contributions of the gyroscope and accelerometer constraints, rad^-2.
    eigenvalues : ndarray, shape (4,)
        Ascending eigenvalues of ``fisher``, rad^-2.
    eigenvectors : ndarray, shape (4, 4)
        Matching eigenvectors (columns).
    crlb_deg : tuple of 2 floats or None
        Cramer-Rao bound on the angle error (standard deviation) of j1 and of j2, degrees; None when the
        information is singular.
    condition_number : float or None
        Largest over smallest eigenvalue; None when singular.
    d_criterion, a_criterion, e_criterion : float
        ``log det F``, ``trace F^-1`` (rad^2) and ``lambda_min`` (rad^-2).
    least_informed_direction : ndarray, shape (6,)
        ``[dj1, dj2]`` of the eigenvector with the smallest eigenvalue (unit norm).
    least_informed_std_deg : float or None
        Standard deviation along that direction, degrees.
    window_start_s : ndarray, shape (W,)
        Start times of the windows of :attr:`window_share`, s.
    window_share : ndarray, shape (W,)
        Fraction of the information carried by each window, ``trace(F_w F_sum^-1) / 4`` with
        ``F_sum = sum_w F_w`` (the information before the accelerometer-offset correction), so the
        shares sum to one; NaN when ``F_sum`` is singular.
    window_s : float
        Window length, s: the requested length rounded to whole samples of the (decimated) trial.
    noise : NoiseModel
        The noise model behind the weights.
    """

    j1: np.ndarray
    j2: np.ndarray
    fisher: np.ndarray
    basis: np.ndarray
    gyro_fisher: np.ndarray
    acc_fisher: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    crlb_deg: tuple[float, float] | None
    condition_number: float | None
    d_criterion: float
    a_criterion: float
    e_criterion: float
    least_informed_direction: np.ndarray
    least_informed_std_deg: float | None
    window_start_s: np.ndarray
    window_share: np.ndarray
    window_s: float
    noise: NoiseModel

    def least_informed_in_words(self) -> str:
        """The least-informed direction described for people."""
        d1, d2 = self.least_informed_direction[:3], self.least_informed_direction[3:]
        share1 = float(d1 @ d1)
        parts = []
        for name, frame, d, share in (("j1", "IMU 1", d1, share1), ("j2", "IMU 2", d2, 1.0 - share1)):
            if share > 0.05:
                u = d / np.linalg.norm(d)
                parts.append(f"{name} tilting toward [{u[0]:.2f}, {u[1]:.2f}, {u[2]:.2f}] ({frame} frame)")
        motion = " together with ".join(parts)
        std = (
            "carries no information"
            if self.least_informed_std_deg is None
            else f"is known to {self.least_informed_std_deg:.3g} deg (1 sigma)"
        )
        return f"the least-informed change of the axes, {motion}, {std}"

    def summary(self) -> str:
        """A short report for people."""
        if self.crlb_deg is None:
            bound = "Cramer-Rao bound: none (the information matrix is singular)"
        else:
            bound = (
                f"Cramer-Rao bound: j1 {self.crlb_deg[0]:.3g} deg, j2 {self.crlb_deg[1]:.3g} deg (1 sigma)"
            )
        cond = "inf" if self.condition_number is None else f"{self.condition_number:.3g}"
        top = np.argsort(np.nan_to_num(self.window_share, nan=0.0))[::-1][:3]
        busiest = ", ".join(
            f"{self.window_start_s[k]:.1f}-{self.window_start_s[k] + self.window_s:.1f} s "
            f"({100 * self.window_share[k]:.0f} %)"
            for k in top
            if np.isfinite(self.window_share[k])
        )
        return "\n".join(
            [
                "Fisher information of the hinge axes (tangent space, rad^-2)",
                f"  eigenvalues: {np.array2string(self.eigenvalues, precision=3)}",
                f"  condition number {cond}; D = {self.d_criterion:.4g}, A = {self.a_criterion:.3g} rad^2, "
                f"E = {self.e_criterion:.3g} rad^-2",
                f"  {bound}",
                f"  {self.least_informed_in_words()}",
                f"  most informative windows: {busiest or 'none'}",
            ]
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values."""
        return {
            "j1": self.j1.tolist(),
            "j2": self.j2.tolist(),
            "fisher": self.fisher.tolist(),
            "gyro_fisher": self.gyro_fisher.tolist(),
            "acc_fisher": self.acc_fisher.tolist(),
            "eigenvalues": self.eigenvalues.tolist(),
            "crlb_deg": None if self.crlb_deg is None else list(self.crlb_deg),
            "condition_number": self.condition_number,
            "d_criterion": self.d_criterion,
            "a_criterion": self.a_criterion,
            "e_criterion": self.e_criterion,
            "least_informed_direction": self.least_informed_direction.tolist(),
            "least_informed_std_deg": self.least_informed_std_deg,
            "least_informed_in_words": self.least_informed_in_words(),
            "window_s": self.window_s,
            "window_start_s": self.window_start_s.tolist(),
            "window_share": [None if not np.isfinite(v) else float(v) for v in self.window_share],
            "noise": dataclasses.asdict(self.noise),
        }


def window_information(evaluation: AxisEvaluation, window_samples: int) -> np.ndarray:
    """Contribution of consecutive windows of samples to the observed information, (W, 4, 4), rad^-2.

    For a weighted squared residual ``w r^2`` the contribution to half the Riemannian Hessian is
    ``w (g g' + r H)`` with the tangent gradient ``g`` and the Riemannian Hessian ``H`` of ``r``. For the
    squared gyroscope residual: ``g = [-2 (w1'j1) T1'w1, 2 (w2'j2) T2'w2]``,
    ``H = diag(-2 T1'w1 w1'T1 + 2 (w1'j1)^2 I, 2 T2'w2 w2'T2 - 2 (w2'j2)^2 I)``; for the accelerometer
    residual ``e``: ``g = [T1'a1, -T2'a2]``, ``H = diag(-(j1'a1) I, (j2'a2) I)``. The windows sum exactly to
    the information of :meth:`estimation.HingeAxisProblem.evaluate` before its accelerometer-offset
    Schur complement. Window ``k`` holds samples ``k * window_samples`` up to the next window.

    Parameters
    ----------
    evaluation : AxisEvaluation
        The objective at the axes, from :meth:`estimation.HingeAxisProblem.evaluate` (its samples,
        weights, residuals and tangent basis).
    window_samples : int
        Samples per window, >= 1 (of the evaluated, possibly decimated, trial: divide by its
        sampling rate for seconds). The last window holds the remaining samples and may be shorter.

    Returns
    -------
    ndarray, shape (W, 4, 4)
        One information matrix per window, rad^-2, in the tangent coordinates of
        ``evaluation.information.basis``; ``W = ceil(N / window_samples)``.
    """
    f = evaluation.features
    n = f.n_samples
    size = int(window_samples)
    n_windows = -(-n // size)
    pad = n_windows * size - n
    t1 = evaluation.information.basis[:3, :2]
    t2 = evaluation.information.basis[3:, 2:]
    j1, j2 = evaluation.j1, evaluation.j2
    w1, w2 = f.gyr1.T, f.gyr2.T
    a1, a2 = f.acc[:3].T, -f.acc[3:].T
    r_gyro, r_acc = f.residuals(j1, j2)
    r_acc = r_acc - evaluation.acc_offset_m_s2

    def blocks(x: np.ndarray) -> np.ndarray:
        x = np.concatenate([x, np.zeros((pad,) + x.shape[1:])]) if pad else x
        return x.reshape((n_windows, size) + x.shape[1:])

    wg, wa = blocks(evaluation.gyro_weight), blocks(evaluation.acc_weight)
    p1, p2 = blocks(w1 @ j1), blocks(w2 @ j2)
    tw1, tw2 = blocks(w1 @ t1), blocks(w2 @ t2)
    rg, ra = blocks(r_gyro), blocks(r_acc)
    g = np.concatenate([-2.0 * p1[..., None] * tw1, 2.0 * p2[..., None] * tw2], axis=-1)
    out = np.einsum("ws,wsi,wsj->wij", wg, g, g)
    eye = np.eye(2)
    coef = wg * rg
    out[:, :2, :2] += -2.0 * np.einsum("ws,wsi,wsj->wij", coef, tw1, tw1)
    out[:, :2, :2] += 2.0 * np.einsum("ws,ws->w", coef, p1 * p1)[:, None, None] * eye
    out[:, 2:, 2:] += 2.0 * np.einsum("ws,wsi,wsj->wij", coef, tw2, tw2)
    out[:, 2:, 2:] -= 2.0 * np.einsum("ws,ws->w", coef, p2 * p2)[:, None, None] * eye
    ga = np.concatenate([blocks(a1 @ t1), -blocks(a2 @ t2)], axis=-1)
    out += np.einsum("ws,wsi,wsj->wij", wa, ga, ga)
    coef_a = wa * ra
    out[:, :2, :2] -= np.einsum("ws,ws->w", coef_a, blocks(a1 @ j1))[:, None, None] * eye
    out[:, 2:, 2:] += np.einsum("ws,ws->w", coef_a, blocks(a2 @ j2))[:, None, None] * eye
    return out


def fisher_information(
    trial: Trial,
    j1: np.ndarray,
    j2: np.ndarray,
    noise: NoiseModel | None = None,
    *,
    options: EstimationOptions | None = None,
    window_s: float = 1.0,
    problem: HingeAxisProblem | None = None,
) -> FisherReport:
    """Fisher information of the hinge axes on the tangent space of the two unit spheres.

    Parameters
    ----------
    trial : Trial
        Raw data of the two IMUs (SI units).
    j1, j2 : array_like, shape (3,)
        Axes in the frames of IMU 1 and IMU 2 at which to evaluate the information (e.g. an estimate or
        the truth of a simulation).
    noise : NoiseModel, optional
        Sensor white-noise model; overrides ``options.noise``.
    options : EstimationOptions, optional
        Preprocessing and weighting as in the estimator (gyroscope bias removal, down-weighting).
    window_s : float, default 1.0
        Window length of the information over time, s; rounded to whole samples of the trial after
        the estimator's decimation (the report's ``window_s`` holds the length used).
    problem : HingeAxisProblem, optional
        A problem to reuse (its options win over ``options`` and ``noise``).

    Returns
    -------
    FisherReport

    Notes
    -----
    The information is the observed one, half the Riemannian Hessian of the weighted objective
    (:func:`estimation.information.tangent_information`): for generic motion it equals ``J'WJ`` of
    docs/theory.md section 6, and it stays meaningful where the squared gyroscope residual's Jacobian
    vanishes (one segment rotating alone about the hinge).
    """
    if not (np.isfinite(window_s) and window_s > 0):
        raise HingeAxisError(f"window_s must be a positive number of seconds; got {window_s!r}")
    if problem is None:
        options = options or EstimationOptions()
        if noise is not None:
            options = dataclasses.replace(options, noise=noise)
        problem = HingeAxisProblem(options)
    evaluation = problem.evaluate(trial, j1, j2)
    info = evaluation.information
    fisher = info.fisher
    evals, evecs = info.eigenvalues, info.eigenvectors
    crlb = info.axis_std_deg()
    smallest = float(evals[0])
    rate = evaluation.sampling_rate_hz
    size = max(1, int(round(window_s * rate)))
    windows = window_information(evaluation, size)
    starts = np.arange(windows.shape[0]) * size
    total = windows.sum(axis=0)
    total_evals, total_evecs = np.linalg.eigh(0.5 * (total + total.T))
    if total_evals[0] > 0:
        inverse = (total_evecs / total_evals) @ total_evecs.T
        share = np.einsum("wij,ji->w", windows, inverse) / 4.0
    else:
        share = np.full(starts.size, np.nan)
    return FisherReport(
        j1=evaluation.j1,
        j2=evaluation.j2,
        fisher=fisher,
        basis=info.basis,
        gyro_fisher=info.gyro_fisher,
        acc_fisher=info.acc_fisher,
        eigenvalues=evals,
        eigenvectors=evecs,
        crlb_deg=crlb,
        condition_number=float(evals[-1] / smallest) if smallest > 0 else None,
        d_criterion=d_criterion(fisher),
        a_criterion=a_criterion(fisher),
        e_criterion=e_criterion(fisher),
        least_informed_direction=info.least_informed_direction(),
        least_informed_std_deg=float(np.degrees(1.0 / np.sqrt(smallest))) if smallest > 0 else None,
        window_start_s=starts / rate,
        window_share=share,
        window_s=size / rate,
        noise=problem.options.noise,
    )


def joint_position_information(
    trial: Trial,
    estimate: AxisEstimate,
    *,
    options: EstimationOptions | None = None,
    problem: HingeAxisProblem | None = None,
) -> JointInformation:
    """Fisher information of the joint position and the axes under the exact accelerometer constraint.

    The information of ``(j1, j2, o1, o2)`` on the tangent space of the unit spheres and the gauge
    ``j1'o1 + j2'o2 = 0``, the offset of the exact residual a nuisance, at the joint solution
    (:mod:`estimation.joint_information`): per-direction Cramer-Rao standard deviations of the joint
    centre perpendicular to the axis (m), the axes' bound under the exact model, and the joint-position
    verdict with its message.

    Parameters
    ----------
    trial : Trial
    estimate : AxisEstimate
        The estimate of this trial. If it carries a joint position
        (``EstimationOptions(joint_position=True)``) its information is returned; otherwise the joint
        position is solved here from the estimate's axes.
    options : EstimationOptions, optional
        Preprocessing and weighting (ignored when ``problem`` is given).
    problem : HingeAxisProblem, optional
        A problem to reuse.

    Returns
    -------
    JointInformation
    """
    if not isinstance(estimate, AxisEstimate):
        raise HingeAxisError(f"estimate must be an AxisEstimate; got {type(estimate).__name__}")
    position = estimate.joint_position
    if position is not None and position.information is not None:
        return position.information
    if problem is None:
        problem = HingeAxisProblem(options or EstimationOptions())
    return problem.joint_position(trial, estimate).information
