"""Derivatives of the hinge axes with respect to the data, by the implicit function theorem.

At the estimate the tangent gradient ``g`` of the objective vanishes; a perturbation of the data
(a sensor bias, a delay of IMU 2) changes it by ``dg`` and moves the solution by ``d = -H^-1 dg`` in
the tangent coordinates of the two unit spheres. This module holds the perturbation models
(:func:`delayed_trial`, the bias makers), the linearisation at the estimate, the table rows and bias
Jacobians built from it, and the Cramer-Rao bound's dependence on the noise levels.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from analysis.fisher import fisher_information
from analysis.sensitivity_results import BiasJacobian, Derivative, NoiseSensitivity
from estimation import EstimationOptions, HingeAxisProblem, Trial
from estimation.exceptions import estimate_warnings_ignored
from estimation.information import objective_derivatives
from estimation.problem import AxisEvaluation

__all__ = ["delayed_trial"]

_AXES = ("x", "y", "z")


# ---------------------------------------------------------------------------------------------- perturbations
def delayed_trial(trial: Trial, delay_s: float) -> Trial:
    """The trial with IMU 2 delayed by ``delay_s`` relative to IMU 1.

    IMU 2's samples at time ``t`` become its signals at ``t - delay_s``, linearly interpolated in the
    trial's time stamps (held constant beyond the ends). A positive delay models IMU 2's clock running
    behind.

    Parameters
    ----------
    trial : Trial
    delay_s : float
        Delay of IMU 2, s (negative: IMU 2 ahead).

    Returns
    -------
    Trial
    """
    t = trial.time_s
    query = t - float(delay_s)

    def shift(x: np.ndarray) -> np.ndarray:
        return np.column_stack([np.interp(query, t, x[:, k]) for k in range(3)])

    return trial.replace(gyr2=shift(trial.gyr2), acc2=shift(trial.acc2))


def _bias_maker(trial: Trial, signal: str, axis: int) -> Callable[[float], Trial]:
    base = getattr(trial, signal)

    def make(x: float) -> Trial:
        shifted = np.array(base, copy=True)
        shifted[:, axis] += x
        return trial.replace(**{signal: shifted})

    return make


# ---------------------------------------------------------------------------------------------- linearisation
def _log_map(j0: np.ndarray, tangent: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Tangent coordinates (2,) of the axis ``j`` (sign-aligned with ``j0``) seen from ``j0``, radians."""
    j = j if float(j @ j0) >= 0.0 else -j
    angle = float(np.arccos(np.clip(j @ j0, -1.0, 1.0)))
    v = tangent.T @ j
    norm = float(np.linalg.norm(v))
    return v * (angle / norm) if norm > 0.0 else np.zeros(2)


def _canonical(direction: np.ndarray) -> np.ndarray:
    return direction if direction[int(np.argmax(np.abs(direction)))] >= 0.0 else -direction


def _profiled_derivatives(evaluation: AxisEvaluation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tangent gradient (4,), Hessian (4, 4) and basis (6, 4) of the objective with the offset profiled.

    The accelerometer offset ``c`` is a nuisance parameter the solver optimises jointly with the axes.
    The gradient is taken at the evaluation's own best offset; when that offset is free (inside its
    bounds) the Hessian is the Schur complement ``H - H_jc H_cc^-1 H_cj`` with ``H_jc = -2 T's`` and
    ``H_cc = 2 W`` (the moment sums of :class:`estimation.moments.Moments`).
    """
    moments = evaluation.moments
    gradient, hessian, basis = objective_derivatives(
        moments, evaluation.j1, evaluation.j2, evaluation.acc_offset_m_s2
    )
    if evaluation.offset_free and moments.acc_weight_sum > 0.0:
        projected = basis.T @ moments.acc_sum
        hessian = hessian - 2.0 * np.outer(projected, projected) / moments.acc_weight_sum
    return gradient, 0.5 * (hessian + hessian.T), basis


class _Linearisation:
    """The objective's tangent gradient as a function of perturbed data, at the estimate's axes."""

    def __init__(self, problem: HingeAxisProblem, trial: Trial, j1: np.ndarray, j2: np.ndarray) -> None:
        self.problem = problem
        self.trial = trial
        evaluation = problem.evaluate(trial, j1, j2)
        self.j1, self.j2 = evaluation.j1, evaluation.j2
        self.gradient0, self.hessian, self.basis = _profiled_derivatives(evaluation)
        self.eigenvalues = np.linalg.eigvalsh(self.hessian)
        if self.positive_definite:
            # Where one Newton step from the estimate lands on the unperturbed data (close to zero).
            self.newton0 = -np.linalg.solve(self.hessian, self.gradient0)

    @property
    def positive_definite(self) -> bool:
        return bool(self.eigenvalues[0] > 0.0)

    def state(self, trial: Trial) -> tuple[np.ndarray, np.ndarray]:
        """Tangent gradient (4,) and profiled Hessian (4, 4) at the estimate for a perturbed trial."""
        gradient, hessian, _ = _profiled_derivatives(self.problem.evaluate(trial, self.j1, self.j2))
        return gradient, hessian

    def move(self, make: Callable[[float], Trial], step: float) -> tuple[np.ndarray, float]:
        """Tangent move per unit perturbation (4,) and the response's nonlinearity at ``+-step``.

        The move is ``-H^-1 (g(+h) - g(-h)) / 2h``. The nonlinearity compares one Newton step on each
        perturbed objective (``d+-  = -H(+-h)^-1 g(+-h)``, its own Hessian, relative to the step on
        the unperturbed data): ``|d+ + d-| / |d+ - d-|`` is 0 for a response linear in the perturbation
        and grows with the part even in it, which the Hessian's dependence on the data carries.
        """
        plus, minus = self.state(make(step)), self.state(make(-step))
        move = -np.linalg.solve(self.hessian, (plus[0] - minus[0]) / (2.0 * step))
        newton = [-np.linalg.solve(h, g) - self.newton0 for g, h in (plus, minus)]
        spread = float(np.linalg.norm(newton[0] - newton[1]))
        nonlinearity = float(np.linalg.norm(newton[0] + newton[1]) / spread) if spread > 0.0 else 0.0
        return move, nonlinearity

    def resolve_move(self, make: Callable[[float], Trial], step: float) -> np.ndarray:
        """Tangent move per unit perturbation from re-solves at ``+-step`` (central difference)."""
        t1, t2 = self.basis[:3, :2], self.basis[3:, 2:]
        logs = []
        for h in (step, -step):
            with estimate_warnings_ignored():
                solved = self.problem.solve(make(h))
            logs.append(np.concatenate([_log_map(self.j1, t1, solved.j1), _log_map(self.j2, t2, solved.j2)]))
        return (logs[0] - logs[1]) / (2.0 * step)


# ---------------------------------------------------------------------------------------------- rows
def _row(
    lin: _Linearisation,
    name: str,
    unit: str,
    make: Callable[[float], Trial],
    step: float,
    unit_scale: float,
    verify: bool,
) -> Derivative:
    """One table row; ``unit_scale`` converts per-SI-unit to per-``unit`` (1e-3 for ms)."""
    move, nonlinearity = lin.move(make, step)
    ratio1 = ratio2 = error = None
    if verify:
        resolved = lin.resolve_move(make, step)
        n1, n2 = np.linalg.norm(move[:2]), np.linalg.norm(move[2:])
        ratio1 = float(np.linalg.norm(resolved[:2]) / n1) if n1 > 0 else None
        ratio2 = float(np.linalg.norm(resolved[2:]) / n2) if n2 > 0 else None
        total = np.linalg.norm(move)
        error = float(np.linalg.norm(resolved - move) / total) if total > 0 else None
    scaled = move * unit_scale
    return Derivative(
        name=name,
        unit=unit,
        step=step / unit_scale,
        j1_deg_per_unit=float(np.degrees(np.linalg.norm(scaled[:2]))),
        j2_deg_per_unit=float(np.degrees(np.linalg.norm(scaled[2:]))),
        tangent_rad_per_unit=scaled,
        nonlinearity=nonlinearity,
        resolve_ratio_j1=ratio1,
        resolve_ratio_j2=ratio2,
        resolve_error=error,
    )


def _bias_jacobian(lin: _Linearisation, sensor: str, unit: str, rows: list[Derivative]) -> BiasJacobian:
    tangent = np.column_stack([r.tangent_rad_per_unit for r in rows])
    t1, t2 = lin.basis[:3, :2], lin.basis[3:, 2:]
    _, singular, vt = np.linalg.svd(tangent)
    return BiasJacobian(
        sensor=sensor,
        unit=unit,
        tangent_rad_per_unit=tangent,
        j1_jacobian_deg=np.degrees(t1 @ tangent[:2]),
        j2_jacobian_deg=np.degrees(t2 @ tangent[2:]),
        j1_deg_per_unit=np.degrees(np.linalg.norm(tangent[:2], axis=0)),
        j2_deg_per_unit=np.degrees(np.linalg.norm(tangent[2:], axis=0)),
        j1_worst_deg_per_unit=float(np.degrees(np.linalg.norm(tangent[:2], 2))),
        j2_worst_deg_per_unit=float(np.degrees(np.linalg.norm(tangent[2:], 2))),
        worst_deg_per_unit=float(np.degrees(singular[0])),
        worst_direction=_canonical(vt[0]),
        harmless_deg_per_unit=float(np.degrees(singular[-1])),
        harmless_direction=_canonical(vt[-1]),
    )


def _noise_sensitivity(
    trial: Trial, j1: np.ndarray, j2: np.ndarray, options: EstimationOptions, fraction: float
) -> NoiseSensitivity | None:
    noise = options.noise
    nominal = fisher_information(trial, j1, j2, options=options).crlb_deg
    if nominal is None:
        return None
    rates, elasticities = [], []
    for field in ("gyr_noise_rad_s", "acc_noise_m_s2"):
        sigma = getattr(noise, field)
        bounds = []
        for factor in (1.0 + fraction, 1.0 - fraction):
            scaled = dataclasses.replace(noise, **{field: sigma * factor})
            crlb = fisher_information(
                trial, j1, j2, options=dataclasses.replace(options, noise=scaled)
            ).crlb_deg
            if crlb is None:
                return None
            bounds.append(np.asarray(crlb))
        rate = (bounds[0] - bounds[1]) / (2.0 * fraction * sigma)
        rates.append((float(rate[0]), float(rate[1])))
        elasticities.append((float(rate[0] * sigma / nominal[0]), float(rate[1] * sigma / nominal[1])))
    return NoiseSensitivity(
        gyr_noise_rad_s=noise.gyr_noise_rad_s,
        acc_noise_m_s2=noise.acc_noise_m_s2,
        crlb_deg=(float(nominal[0]), float(nominal[1])),
        crlb_per_gyr_noise=rates[0],
        crlb_per_acc_noise=rates[1],
        gyr_elasticity=elasticities[0],
        acc_elasticity=elasticities[1],
    )
