"""Sensitivity of the hinge axes to sensor errors, and a block bootstrap of their spread.

Two complementary views of how well a recording pins the axes:

- **Derivatives by the implicit function theorem.** At the estimate the tangent gradient ``g`` of the
  objective the NLP minimises vanishes. If the data change by ``dp`` (a gyroscope or accelerometer
  bias, a delay of IMU 2) the gradient at the same axes changes by ``dg`` and, to first order, the
  solution moves by ``d = -H^-1 dg`` in the tangent coordinates of the two unit spheres, ``H`` being
  the Riemannian Hessian (:func:`estimation.information.objective_derivatives`). ``dg`` is a central
  difference of gradients of :meth:`estimation.HingeAxisProblem.evaluate` on perturbed trials, so
  every data-dependent weight moves with the data. The Cramer-Rao bound's dependence on the noise
  level comes from :func:`analysis.fisher.fisher_information` with scaled noise models.
- **Block bootstrap.** The recording is resampled in blocks of ``block_s`` seconds (circular block
  bootstrap) and re-solved; the spread of the replicates is an empirical standard error to set
  beside the Cramer-Rao bound.

See ``docs/sensitivity.md`` for the method, the perturbation models and the caveats.
"""

from __future__ import annotations

import dataclasses
import logging
import multiprocessing
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

import numpy as np

from analysis.fisher import fisher_information
from estimation import AxisEstimate, EstimationOptions, HingeAxisProblem, Trial
from estimation.exceptions import HingeAxisError, SolverError
from estimation.geometry import axis_angle_deg
from estimation.information import objective_derivatives
from estimation.problem import AxisEvaluation

logger = logging.getLogger(__name__)

__all__ = [
    "BiasJacobian",
    "BootstrapResult",
    "Derivative",
    "NoiseSensitivity",
    "PerturbationSizes",
    "SensitivityArgumentError",
    "SensitivityReport",
    "block_bootstrap",
    "circular_block_indices",
    "delayed_trial",
    "sensitivity",
]

#: Start method of the bootstrap's worker processes. ``"spawn"`` starts clean interpreters: no fork of a
#: process that holds BLAS or IPOPT threads (which can deadlock, and which Python >= 3.12 warns about).
#: Scripts that call :func:`sensitivity` with ``n_jobs > 1`` need the usual ``if __name__ == "__main__"``.
MP_START_METHOD = "spawn"

#: Quantiles of the bootstrap angle deviations that are reported.
QUANTILES = (0.05, 0.95)

_AXES = ("x", "y", "z")


class SensitivityArgumentError(HingeAxisError):
    """An argument of :func:`sensitivity` or :func:`block_bootstrap` is invalid (the message names it)."""


# ---------------------------------------------------------------------------------------------- options
@dataclasses.dataclass(frozen=True, kw_only=True)
class PerturbationSizes:
    """Finite perturbation sizes of the derivatives and of their check by re-solving.

    The derivatives are central differences ``(g(+h) - g(-h)) / 2h`` of the tangent gradient, whose
    dependence on the data is smooth, so the step only needs to stay clear of rounding. The same
    steps set the nonlinearity check (one Newton step on each perturbed objective) and, with
    ``verify=True``, the re-solves at ``+h`` and ``-h``. On generic (rich 3D) motion the defaults
    move the axes by hundredths of a degree, well inside the linear range and far above the solver's
    resolution; on sequential motion the response to gyroscope bias bends already at about 1e-4 rad/s
    (see :attr:`Derivative.nonlinearity`).

    Parameters
    ----------
    gyr_bias_rad_s : float, default 1e-3
        Gyroscope bias step per axis, rad/s.
    acc_bias_m_s2 : float, default 1e-2
        Accelerometer bias step per axis, m/s^2.
    delay_s : float, default 1e-3
        Delay step of IMU 2, s (below one sample period, where linear interpolation is exactly linear in
        the delay).
    noise_fraction : float, default 0.05
        Relative step of the noise standard deviations for the Cramer-Rao bound's derivatives.
    """

    gyr_bias_rad_s: float = 1e-3
    acc_bias_m_s2: float = 1e-2
    delay_s: float = 1e-3
    noise_fraction: float = 0.05

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
                raise SensitivityArgumentError(
                    f"PerturbationSizes.{field.name} must be a finite number > 0; got {value!r}"
                )
            if value <= 0:
                raise SensitivityArgumentError(
                    f"PerturbationSizes.{field.name} must be a finite number > 0; got {value!r}"
                )
        if self.noise_fraction >= 1.0:
            raise SensitivityArgumentError(
                f"PerturbationSizes.noise_fraction must lie in (0, 1); got {self.noise_fraction!r}"
            )


# ---------------------------------------------------------------------------------------------- results
def _floats(values: Any) -> list | None:
    return None if values is None else np.asarray(values, dtype=float).tolist()


def _opt(value: float | None) -> float | None:
    return None if value is None or not np.isfinite(value) else float(value)


@dataclasses.dataclass(frozen=True)
class Derivative:
    """How far the axes move per unit of one perturbation (one row of the sensitivity table).

    Attributes
    ----------
    name : str
        Perturbation, e.g. ``"gyr1_bias_x"`` (bias of IMU 1's gyroscope along its x axis) or
        ``"delay"`` (IMU 2 delayed relative to IMU 1).
    unit : str
        Unit of the perturbation: ``"rad/s"``, ``"m/s^2"`` or ``"ms"``.
    step : float
        Central-difference step, in ``unit``.
    j1_deg_per_unit, j2_deg_per_unit : float
        Angle change of j1 and of j2 per unit of the perturbation, degrees per ``unit``.
    tangent_rad_per_unit : ndarray, shape (4,)
        The move ``d = -H^-1 dg`` in tangent coordinates ``[d1, d2]`` (radians per ``unit``).
    nonlinearity : float
        Even (quadratic) part of the response at ``+-step`` relative to its odd part, from one Newton
        step on each perturbed objective (0 for a linear response; above about 0.1 the derivative
        describes only perturbations smaller than ``step``).
    resolve_ratio_j1, resolve_ratio_j2 : float or None
        Angle change of re-solved axes (central difference of re-solves at ``+-h``) over the
        derivative's; None when not verified.
    resolve_error : float or None
        ``|d_resolve - d| / |d|`` of the tangent vectors; None when not verified.
    """

    name: str
    unit: str
    step: float
    j1_deg_per_unit: float
    j2_deg_per_unit: float
    tangent_rad_per_unit: np.ndarray
    nonlinearity: float
    resolve_ratio_j1: float | None = None
    resolve_ratio_j2: float | None = None
    resolve_error: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values."""
        return {
            "name": self.name,
            "unit": self.unit,
            "step": self.step,
            "j1_deg_per_unit": self.j1_deg_per_unit,
            "j2_deg_per_unit": self.j2_deg_per_unit,
            "tangent_rad_per_unit": _floats(self.tangent_rad_per_unit),
            "nonlinearity": _opt(self.nonlinearity),
            "resolve_ratio_j1": _opt(self.resolve_ratio_j1),
            "resolve_ratio_j2": _opt(self.resolve_ratio_j2),
            "resolve_error": _opt(self.resolve_error),
        }


@dataclasses.dataclass(frozen=True)
class BiasJacobian:
    """First-order response of the axes to a constant bias of one sensor (3 components).

    Attributes
    ----------
    sensor : str
        ``"gyr1"``, ``"gyr2"``, ``"acc1"`` or ``"acc2"``; the bias is in that sensor's own frame.
    unit : str
        ``"rad/s"`` or ``"m/s^2"``.
    tangent_rad_per_unit : ndarray, shape (4, 3)
        ``d[d1, d2] / d bias``: column k is the tangent move per unit bias along axis k, radians per
        ``unit``.
    j1_jacobian_deg, j2_jacobian_deg : ndarray, shape (3, 3)
        ``d j1 / d bias`` (in IMU 1's frame) and ``d j2 / d bias`` (in IMU 2's frame), degrees per
        ``unit`` (a unit-vector change of 1 rad counts as 57.3 deg).
    j1_deg_per_unit, j2_deg_per_unit : ndarray, shape (3,)
        Angle change of j1 and of j2 per unit bias along each axis (column norms), degrees per ``unit``.
    j1_worst_deg_per_unit, j2_worst_deg_per_unit : float
        Largest angle change of j1 (of j2) per unit bias over all bias directions, degrees per ``unit``.
    worst_deg_per_unit : float
        Largest singular value of ``tangent_rad_per_unit``: the combined move ``sqrt(|d1|^2 + |d2|^2)``
        per unit bias along :attr:`worst_direction`, degrees per ``unit``.
    worst_direction : ndarray, shape (3,)
        Unit bias direction (sensor frame) that moves the axes most.
    harmless_deg_per_unit : float
        Smallest singular value: the combined move along :attr:`harmless_direction`.
    harmless_direction : ndarray, shape (3,)
        Unit bias direction that moves the axes least (for a gyroscope typically close to its own axis:
        a rate along ``j_i`` leaves ``|w_i x j_i|`` unchanged).
    """

    sensor: str
    unit: str
    tangent_rad_per_unit: np.ndarray
    j1_jacobian_deg: np.ndarray
    j2_jacobian_deg: np.ndarray
    j1_deg_per_unit: np.ndarray
    j2_deg_per_unit: np.ndarray
    j1_worst_deg_per_unit: float
    j2_worst_deg_per_unit: float
    worst_deg_per_unit: float
    worst_direction: np.ndarray
    harmless_deg_per_unit: float
    harmless_direction: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values."""
        out: dict[str, Any] = {}
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            out[field.name] = _floats(value) if isinstance(value, np.ndarray) else value
        return out


@dataclasses.dataclass(frozen=True)
class NoiseSensitivity:
    """How the Cramer-Rao bound scales with the noise levels of the model.

    Attributes
    ----------
    gyr_noise_rad_s, acc_noise_m_s2 : float
        Nominal white-noise standard deviations of the noise model, rad/s and m/s^2.
    crlb_deg : tuple of 2 floats
        Cramer-Rao bound (1 sigma) of j1 and j2 at the nominal noise, degrees.
    crlb_per_gyr_noise : tuple of 2 floats
        ``d CRLB / d gyr_noise_rad_s`` of j1 and j2, degrees per (rad/s).
    crlb_per_acc_noise : tuple of 2 floats
        ``d CRLB / d acc_noise_m_s2`` of j1 and j2, degrees per (m/s^2).
    gyr_elasticity, acc_elasticity : tuple of 2 floats
        The same as relative rates ``d log CRLB / d log sigma`` (dimensionless). For white noise alone the
        two elasticities of an axis add up to about one; the rest is the unmodelled-acceleration part of
        the accelerometer variance, which does not scale with the noise.
    """

    gyr_noise_rad_s: float
    acc_noise_m_s2: float
    crlb_deg: tuple[float, float]
    crlb_per_gyr_noise: tuple[float, float]
    crlb_per_acc_noise: tuple[float, float]
    gyr_elasticity: tuple[float, float]
    acc_elasticity: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values."""
        return {
            f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
            for f in dataclasses.fields(self)
        }


@dataclasses.dataclass(frozen=True)
class BootstrapResult:
    """Spread of the axes over block-bootstrap replicates of the recording.

    Attributes
    ----------
    method : str
        ``"circular block bootstrap"``.
    n_bootstrap : int
        Replicates requested.
    n_failed : int
        Replicates whose solve raised :class:`estimation.SolverError` (left out of the statistics).
    n_not_converged : int
        Replicates on which IPOPT reported no convergence (kept).
    verdicts : dict
        How often each identifiability verdict occurred.
    block_s : float
        Block length, s.
    block_samples : int
        Block length in samples.
    seed : int
        Root seed; replicate ``i`` uses ``np.random.SeedSequence(seed).spawn(n_bootstrap)[i]``.
    j1_deviation_deg, j2_deviation_deg : ndarray, shape (n_bootstrap,)
        Sign-agnostic angle of each replicate's axis from the full-data estimate of the same estimator,
        degrees (NaN for a failed replicate).
    j1_rms_deg, j2_rms_deg : float
        Root mean square of those deviations, degrees: comparable to the Cramer-Rao standard deviation.
    j1_quantiles_deg, j2_quantiles_deg : tuple of 2 floats
        5 % and 95 % quantiles of the deviations, degrees.
    j1_crlb_deg, j2_crlb_deg : float or None
        The estimate's Cramer-Rao standard deviations (``estimate.j1_std_deg``), degrees.
    reference_shift_deg : tuple of 2 floats
        Angle of j1 and j2 between the given estimate and the full-data solve of the replicates'
        estimator (no bias estimation, no low-pass), degrees: the deviations are measured from the
        latter; a shift comparable to the spread means the two estimators differ materially.
    reference_std_deg : tuple of 2 floats or None
        Cramer-Rao standard deviations that the replicates' estimator reports on all data, degrees: the
        like-for-like bound (the low-pass changes the reported bound; see ``docs/sensitivity.md``).
    n_jobs : int
        Processes used.
    wall_time_s : float
        Time spent, s.
    """

    method: str
    n_bootstrap: int
    n_failed: int
    n_not_converged: int
    verdicts: dict
    block_s: float
    block_samples: int
    seed: int
    j1_deviation_deg: np.ndarray
    j2_deviation_deg: np.ndarray
    j1_rms_deg: float
    j2_rms_deg: float
    j1_quantiles_deg: tuple[float, float]
    j2_quantiles_deg: tuple[float, float]
    j1_crlb_deg: float | None
    j2_crlb_deg: float | None
    reference_shift_deg: tuple[float, float]
    reference_std_deg: tuple[float, float] | None
    n_jobs: int
    wall_time_s: float

    @property
    def ratio_to_crlb(self) -> tuple[float | None, float | None]:
        """Bootstrap RMS over the Cramer-Rao standard deviation for j1 and j2 (None without a bound)."""
        return (
            None if not self.j1_crlb_deg else self.j1_rms_deg / self.j1_crlb_deg,
            None if not self.j2_crlb_deg else self.j2_rms_deg / self.j2_crlb_deg,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values (NaN deviations become None)."""

        def devs(values: np.ndarray) -> list:
            return [None if not np.isfinite(v) else float(v) for v in values]

        ratios = self.ratio_to_crlb
        return {
            "method": self.method,
            "n_bootstrap": self.n_bootstrap,
            "n_failed": self.n_failed,
            "n_not_converged": self.n_not_converged,
            "verdicts": dict(self.verdicts),
            "block_s": self.block_s,
            "block_samples": self.block_samples,
            "seed": self.seed,
            "j1_deviation_deg": devs(self.j1_deviation_deg),
            "j2_deviation_deg": devs(self.j2_deviation_deg),
            "j1_rms_deg": _opt(self.j1_rms_deg),
            "j2_rms_deg": _opt(self.j2_rms_deg),
            "j1_quantiles_deg": [_opt(v) for v in self.j1_quantiles_deg],
            "j2_quantiles_deg": [_opt(v) for v in self.j2_quantiles_deg],
            "j1_crlb_deg": self.j1_crlb_deg,
            "j2_crlb_deg": self.j2_crlb_deg,
            "reference_shift_deg": list(self.reference_shift_deg),
            "reference_std_deg": None if self.reference_std_deg is None else list(self.reference_std_deg),
            "ratio_to_crlb": [_opt(r) for r in ratios],
            "n_jobs": self.n_jobs,
            "wall_time_s": self.wall_time_s,
        }


@dataclasses.dataclass(frozen=True)
class SensitivityReport:
    """Sensitivity of the hinge axes to sensor errors and their bootstrap spread.

    Attributes
    ----------
    j1, j2 : ndarray, shape (3,)
        The estimate the analysis is about (IMU 1 and IMU 2 frames).
    derivatives : tuple of Derivative
        The table: one row per bias component of each sensor and one for the delay of IMU 2. Empty when
        the Hessian is not positive definite (the axes are not locally identified).
    gyro_bias, acc_bias : tuple of BiasJacobian
        Per-sensor bias Jacobians with their worst and harmless directions (IMU 1, IMU 2); empty like
        :attr:`derivatives`.
    noise : NoiseSensitivity or None
        The Cramer-Rao bound's dependence on the noise levels; None when the information is singular.
    bootstrap : BootstrapResult or None
        None when not requested (``n_bootstrap=None``).
    hessian_eigenvalues : ndarray, shape (4,)
        Ascending eigenvalues of the Riemannian Hessian used by the derivatives, rad^-2.
    preprocessing : str
        How the estimate's data-dependent preprocessing was held fixed: its gyroscope biases removed
        from the trial once with bias estimation off, its low-pass cutoff and gyroscope model error
        fixed (the low-pass off for the bootstrap).
    verified : bool
        Whether the derivatives were checked against re-solves.
    sizes : PerturbationSizes
        The perturbation sizes used.
    """

    j1: np.ndarray
    j2: np.ndarray
    derivatives: tuple[Derivative, ...]
    gyro_bias: tuple[BiasJacobian, ...]
    acc_bias: tuple[BiasJacobian, ...]
    noise: NoiseSensitivity | None
    bootstrap: BootstrapResult | None
    hessian_eigenvalues: np.ndarray
    preprocessing: str
    verified: bool
    sizes: PerturbationSizes

    def derivative(self, name: str) -> Derivative:
        """The table row called ``name`` (e.g. ``"gyr1_bias_x"``, ``"delay"``)."""
        for row in self.derivatives:
            if row.name == name:
                return row
        raise KeyError(f"no derivative {name!r}; rows are {[r.name for r in self.derivatives]}")

    def summary(self) -> str:
        """A readable table of the derivatives, worst-case bias directions, noise scaling and bootstrap."""
        lines = [
            "Sensitivity of the hinge axes (implicit function theorem at the estimate, fixed weights)",
            f"  j1 [{self.j1[0]: .4f}, {self.j1[1]: .4f}, {self.j1[2]: .4f}] (IMU 1), "
            f"j2 [{self.j2[0]: .4f}, {self.j2[1]: .4f}, {self.j2[2]: .4f}] (IMU 2)",
            f"  preprocessing: {self.preprocessing}",
        ]
        if not self.derivatives:
            lines.append("  derivatives: none (the Hessian is not positive definite: axes not identified)")
        else:
            header = (
                f"  {'perturbation':<14} {'unit':<6} {'j1 deg/unit':>12} {'j2 deg/unit':>12} {'nonlin.':>8}"
            )
            if self.verified:
                header += f" {'re-solve j1':>11} {'re-solve j2':>11}"
            lines.append(header)
            for row in self.derivatives:
                text = (
                    f"  {row.name:<14} {row.unit:<6} {row.j1_deg_per_unit:>12.4g} "
                    f"{row.j2_deg_per_unit:>12.4g} {row.nonlinearity:>8.2g}"
                )
                if self.verified:
                    text += f" {_fmt(row.resolve_ratio_j1):>11} {_fmt(row.resolve_ratio_j2):>11}"
                lines.append(text)
            lines.append("  worst and harmless bias directions (sensor frame; combined move of both axes):")
            for jac in (*self.gyro_bias, *self.acc_bias):
                w, h = jac.worst_direction, jac.harmless_direction
                lines.append(
                    f"    {jac.sensor}: worst {jac.worst_deg_per_unit:.4g} deg per {jac.unit} along "
                    f"[{w[0]: .2f}, {w[1]: .2f}, {w[2]: .2f}] (j1 {jac.j1_worst_deg_per_unit:.3g}, "
                    f"j2 {jac.j2_worst_deg_per_unit:.3g}); least {jac.harmless_deg_per_unit:.3g} along "
                    f"[{h[0]: .2f}, {h[1]: .2f}, {h[2]: .2f}]"
                )
        if self.noise is None:
            lines.append("  Cramer-Rao bound vs noise: none (singular information)")
        else:
            n = self.noise
            lines.append(
                f"  Cramer-Rao bound {n.crlb_deg[0]:.3g} / {n.crlb_deg[1]:.3g} deg (j1 / j2) at "
                f"gyr noise {n.gyr_noise_rad_s:g} rad/s, acc noise {n.acc_noise_m_s2:g} m/s^2"
            )
            lines.append(
                f"    d CRLB / d gyr noise: {n.crlb_per_gyr_noise[0]:.4g} / {n.crlb_per_gyr_noise[1]:.4g} "
                f"deg per rad/s (elasticity {n.gyr_elasticity[0]:.2f} / {n.gyr_elasticity[1]:.2f})"
            )
            lines.append(
                f"    d CRLB / d acc noise: {n.crlb_per_acc_noise[0]:.4g} / {n.crlb_per_acc_noise[1]:.4g} "
                f"deg per m/s^2 (elasticity {n.acc_elasticity[0]:.2f} / {n.acc_elasticity[1]:.2f})"
            )
        b = self.bootstrap
        if b is None:
            lines.append("  Block bootstrap: not run")
        else:
            r1, r2 = b.ratio_to_crlb
            lines.append(
                f"  Block bootstrap ({b.method}, {b.block_s:g} s blocks, {b.n_bootstrap} replicates, "
                f"{b.n_failed} failed, {b.n_jobs} process(es), {b.wall_time_s:.1f} s)"
            )
            lines.append(
                f"    replicates' estimator (no bias estimation, no low-pass) on all data: "
                f"{b.reference_shift_deg[0]:.2g} / {b.reference_shift_deg[1]:.2g} deg from the estimate, "
                f"Cramer-Rao {_pair(b.reference_std_deg)} deg"
            )
            for name, rms, q, crlb, ratio in (
                ("j1", b.j1_rms_deg, b.j1_quantiles_deg, b.j1_crlb_deg, r1),
                ("j2", b.j2_rms_deg, b.j2_quantiles_deg, b.j2_crlb_deg, r2),
            ):
                lines.append(
                    f"    {name}: RMS {rms:.3g} deg (5-95 %: {q[0]:.3g}-{q[1]:.3g} deg); "
                    f"Cramer-Rao {_fmt(crlb)} deg; ratio {_fmt(ratio)}"
                )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values."""
        return {
            "j1": _floats(self.j1),
            "j2": _floats(self.j2),
            "derivatives": [row.to_dict() for row in self.derivatives],
            "gyro_bias": [jac.to_dict() for jac in self.gyro_bias],
            "acc_bias": [jac.to_dict() for jac in self.acc_bias],
            "noise": None if self.noise is None else self.noise.to_dict(),
            "bootstrap": None if self.bootstrap is None else self.bootstrap.to_dict(),
            "hessian_eigenvalues": _floats(self.hessian_eigenvalues),
            "preprocessing": self.preprocessing,
            "verified": self.verified,
            "sizes": dataclasses.asdict(self.sizes),
        }


def _pair(values: tuple[float, float] | None) -> str:
    return "n/a" if values is None else f"{values[0]:.3g} / {values[1]:.3g}"


def _fmt(value: float | None) -> str:
    return "n/a" if value is None or not np.isfinite(value) else f"{value:.3g}"


# ---------------------------------------------------------------------------------------------- helpers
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


def circular_block_indices(n_samples: int, block_samples: int, rng: np.random.Generator) -> np.ndarray:
    """Sample indices of one circular block-bootstrap replicate (shape (n_samples,)).

    ``ceil(n / b)`` blocks of ``b`` consecutive samples start at uniformly drawn positions; a block
    running past the end wraps around to the start (so every sample is equally likely to be drawn), and
    the concatenation is cut to ``n_samples``.
    """
    n_blocks = -(-n_samples // block_samples)
    starts = rng.integers(0, n_samples, size=n_blocks)
    idx = (starts[:, None] + np.arange(block_samples)[None, :]) % n_samples
    return idx.reshape(-1)[:n_samples]


def _frozen_options(
    options: EstimationOptions, estimate: AxisEstimate, *, lowpass: bool
) -> EstimationOptions:
    """The estimator with the estimate's data-dependent preprocessing choices held fixed.

    Gyroscope bias estimation is switched off (the trial is debiased once by :func:`_debiased`), the
    relative gyroscope model error is fixed at the estimate's and the low-pass cutoff at the estimate's
    (``lowpass=True``, for the derivatives: a data-chosen cutoff or model error could jump between two
    perturbed trials) or switched off (``lowpass=False``, for the bootstrap: the filter would ring at
    every block join).
    """
    changes: dict[str, Any] = {"remove_gyro_bias": False, "gyr1_bias_rad_s": None, "gyr2_bias_rad_s": None}
    names = {field.name for field in dataclasses.fields(EstimationOptions)}
    if "lowpass_hz" in names:
        changes["lowpass_hz"] = getattr(estimate, "lowpass_hz", None) if lowpass else None
    if "estimate_model_error" in names:
        changes["estimate_model_error"] = False
        error = getattr(estimate, "gyr_model_error", None)
        if error is not None and error > options.noise.gyr_relative_error:
            changes["noise"] = dataclasses.replace(options.noise, gyr_relative_error=float(error))
    return dataclasses.replace(options, **changes)


def _debiased(trial: Trial, estimate: AxisEstimate) -> tuple[Trial, str]:
    """The trial with the estimate's gyroscope biases subtracted, and a sentence saying so."""
    b1, b2 = estimate.gyr1_bias_rad_s, estimate.gyr2_bias_rad_s
    if b1 is None and b2 is None:
        return trial, "none removed by the estimate; bias estimation off"
    z = np.zeros(3)
    b1 = z if b1 is None else np.asarray(b1, dtype=float)
    b2 = z if b2 is None else np.asarray(b2, dtype=float)
    text = (
        f"the estimate's biases ({estimate.bias_source}: {np.array2string(b1, precision=3)}, "
        f"{np.array2string(b2, precision=3)} rad/s) removed once, bias estimation off"
    )
    return trial.replace(gyr1=trial.gyr1 - b1, gyr2=trial.gyr2 - b2), text


def _handling(estimate: AxisEstimate, bias_text: str) -> str:
    lowpass = getattr(estimate, "lowpass_hz", None)
    cutoff = "off" if lowpass is None else f"fixed at {lowpass:.3g} Hz"
    error = getattr(estimate, "gyr_model_error", None)
    model = "" if error is None else f"; gyroscope model error fixed at {error:.3g}"
    return f"{bias_text}; low-pass {cutoff} for the derivatives, off for the bootstrap{model}"


def _log_map(j0: np.ndarray, tangent: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Tangent coordinates (2,) of the axis ``j`` (sign-aligned with ``j0``) seen from ``j0``, radians."""
    j = j if float(j @ j0) >= 0.0 else -j
    angle = float(np.arccos(np.clip(j @ j0, -1.0, 1.0)))
    v = tangent.T @ j
    norm = float(np.linalg.norm(v))
    return v * (angle / norm) if norm > 0.0 else np.zeros(2)


def _canonical(direction: np.ndarray) -> np.ndarray:
    return direction if direction[int(np.argmax(np.abs(direction)))] >= 0.0 else -direction


def _check_positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise SensitivityArgumentError(f"{name} must be an integer >= 1; got {value!r}")
    return int(value)


def _block_samples(trial: Trial, block_s: Any) -> int:
    if isinstance(block_s, bool) or not isinstance(block_s, (int, float)) or not np.isfinite(block_s):
        raise SensitivityArgumentError(f"block_s must be a finite number of seconds > 0; got {block_s!r}")
    if block_s <= 0:
        raise SensitivityArgumentError(f"block_s must be a finite number of seconds > 0; got {block_s!r}")
    size = int(round(block_s * trial.sampling_rate_hz))
    if size < 1:
        raise SensitivityArgumentError(
            f"block_s={block_s!r} s is shorter than one sample at {trial.sampling_rate_hz:g} Hz"
        )
    if size > trial.n_samples:
        raise SensitivityArgumentError(
            f"block_s={block_s!r} s ({size} samples) is longer than the trial "
            f"({trial.n_samples} samples, {trial.n_samples / trial.sampling_rate_hz:g} s)"
        )
    return size


def _check_common(trial: Any, estimate: Any, seed: Any, n_jobs: Any, progress: Any) -> int:
    if not isinstance(trial, Trial):
        raise SensitivityArgumentError(f"trial must be an estimation.Trial; got {type(trial).__name__}")
    if not isinstance(estimate, AxisEstimate):
        raise SensitivityArgumentError(f"estimate must be an AxisEstimate; got {type(estimate).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SensitivityArgumentError(f"seed must be an integer >= 0; got {seed!r}")
    if progress is not None and not callable(progress):
        raise SensitivityArgumentError(f"progress must be None or a callable(done, total); got {progress!r}")
    if n_jobs is None:
        return os.cpu_count() or 1
    return _check_positive_int("n_jobs", n_jobs)


def _resolve_problem(problem: Any, options: Any) -> HingeAxisProblem:
    if problem is not None and options is not None:
        raise SensitivityArgumentError("give problem or options, not both (a problem carries its options)")
    if problem is not None:
        if not isinstance(problem, HingeAxisProblem):
            raise SensitivityArgumentError(
                f"problem must be a HingeAxisProblem; got {type(problem).__name__}"
            )
        return problem
    if options is not None and not isinstance(options, EstimationOptions):
        raise SensitivityArgumentError(f"options must be an EstimationOptions; got {type(options).__name__}")
    return HingeAxisProblem(options)


# ---------------------------------------------------------------------------------------------- derivatives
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
            solved = self.problem.solve(make(h))
            logs.append(np.concatenate([_log_map(self.j1, t1, solved.j1), _log_map(self.j2, t2, solved.j2)]))
        return (logs[0] - logs[1]) / (2.0 * step)


def _bias_maker(trial: Trial, signal: str, axis: int) -> Callable[[float], Trial]:
    base = getattr(trial, signal)

    def make(x: float) -> Trial:
        shifted = np.array(base, copy=True)
        shifted[:, axis] += x
        return trial.replace(**{signal: shifted})

    return make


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


# ---------------------------------------------------------------------------------------------- bootstrap
class _Replicator:
    """Draws and solves bootstrap replicates of one (bias-free) trial with one reused problem."""

    def __init__(self, trial: Trial, problem: HingeAxisProblem, block_samples: int) -> None:
        self.trial = trial
        self.problem = problem
        self.block_samples = block_samples

    def run(self, seed: np.random.SeedSequence) -> tuple[np.ndarray, np.ndarray, bool, str] | None:
        rng = np.random.default_rng(seed)
        idx = circular_block_indices(self.trial.n_samples, self.block_samples, rng)
        t = self.trial
        replicate = t.replace(
            acc1=t.acc1[idx], gyr1=t.gyr1[idx], acc2=t.acc2[idx], gyr2=t.gyr2[idx], time_s=None
        )
        try:
            estimate = self.problem.solve(replicate)
        except SolverError as exc:
            logger.debug("bootstrap replicate failed: %s", exc)
            return None
        return estimate.j1, estimate.j2, estimate.success, estimate.identifiability


_WORKER: _Replicator | None = None


def _init_worker(trial: Trial, options: dict[str, Any], block_samples: int) -> None:
    global _WORKER
    # The parent aggregates the replicates' verdicts and convergence; per-replicate warnings of the
    # estimator would only reach the workers' stderr.
    logging.getLogger("estimation").setLevel(logging.ERROR)
    _WORKER = _Replicator(trial, HingeAxisProblem(EstimationOptions.from_dict(options)), block_samples)


def _run_in_worker(seed: np.random.SeedSequence) -> tuple[np.ndarray, np.ndarray, bool, str] | None:
    if _WORKER is None:
        raise RuntimeError("bootstrap worker used before its initializer ran")
    return _WORKER.run(seed)


def block_bootstrap(
    trial: Trial,
    estimate: AxisEstimate,
    *,
    problem: HingeAxisProblem | None = None,
    options: EstimationOptions | None = None,
    n_bootstrap: int = 200,
    block_s: float = 2.0,
    seed: int = 0,
    n_jobs: int | None = None,
    progress: Callable[[int, int], Any] | None = None,
) -> BootstrapResult:
    """Spread of the hinge axes over circular block-bootstrap replicates of a recording.

    The estimate's gyroscope biases are removed from the trial first; each replicate is then a
    concatenation of randomly placed blocks of ``block_s`` seconds (wrapping around the end), solved
    with bias removal switched off (resampling destroys the rest phases' placement), with the low-pass
    off (it would ring at every block join) and the gyroscope model error fixed at the estimate's, by
    one reused :class:`estimation.HingeAxisProblem` per process. The deviations are measured from that
    estimator's own full-data solve (:attr:`BootstrapResult.reference_shift_deg` says how far it lies
    from ``estimate``).

    Parameters
    ----------
    trial : Trial
        The recording the estimate came from.
    estimate : AxisEstimate
        The full-data estimate (its axes are the reference, its biases are removed first).
    problem : HingeAxisProblem, optional
        The problem that produced ``estimate`` (its options are used, with bias removal off).
    options : EstimationOptions, optional
        Options instead of ``problem`` (default options if neither is given).
    n_bootstrap : int, default 200
        Number of replicates, >= 1.
    block_s : float, default 2.0
        Block length, s (at least one sample, at most the trial).
    seed : int, default 0
        Root seed; replicate ``i`` draws from ``np.random.SeedSequence(seed).spawn(n_bootstrap)[i]``, so
        the result does not depend on ``n_jobs``.
    n_jobs : int, optional
        Worker processes; None means ``os.cpu_count()``, 1 runs in this process.
    progress : callable, optional
        Called as ``progress(done, total)`` after each replicate (in this process).

    Returns
    -------
    BootstrapResult

    Raises
    ------
    SensitivityArgumentError
        For an invalid argument (the message names it).
    """
    n_jobs = _check_common(trial, estimate, seed, n_jobs, progress)
    n_bootstrap = _check_positive_int("n_bootstrap", n_bootstrap)
    block = _block_samples(trial, block_s)
    base = _resolve_problem(problem, options)
    boot_options = _frozen_options(base.options, estimate, lowpass=False)
    debiased, _ = _debiased(trial, estimate)
    local = base if boot_options == base.options else HingeAxisProblem(boot_options)
    return _bootstrap(
        debiased, estimate, local, n_bootstrap, block, float(block_s), int(seed), n_jobs, progress
    )


def _bootstrap(
    trial: Trial,
    estimate: AxisEstimate,
    problem: HingeAxisProblem,
    n_bootstrap: int,
    block: int,
    block_s: float,
    seed: int,
    n_jobs: int,
    progress: Callable[[int, int], Any] | None,
) -> BootstrapResult:
    started = time.perf_counter()
    # The replicates' estimator differs from the estimate's (no bias estimation, no low-pass): their
    # spread is measured around its own full-data estimate, and the shift between the two is reported.
    reference = problem.solve(trial)
    shift = (axis_angle_deg(reference.j1, estimate.j1), axis_angle_deg(reference.j2, estimate.j2))
    children = np.random.SeedSequence(seed).spawn(n_bootstrap)
    results: list[Any] = [None] * n_bootstrap
    workers = min(n_jobs, n_bootstrap)
    log_every = max(1, n_bootstrap // 10)
    logger.info(
        "block bootstrap: %d replicates of %d samples in %d-sample blocks on %d process(es)",
        n_bootstrap,
        trial.n_samples,
        block,
        workers,
    )

    def done_one(done: int) -> None:
        if progress is not None:
            progress(done, n_bootstrap)
        if done % log_every == 0 or done == n_bootstrap:
            logger.info(
                "block bootstrap: %d of %d replicates (%.0f %%, %.1f s)",
                done,
                n_bootstrap,
                100.0 * done / n_bootstrap,
                time.perf_counter() - started,
            )

    if workers == 1:
        replicator = _Replicator(trial, problem, block)
        for i, child in enumerate(children):
            results[i] = replicator.run(child)
            done_one(i + 1)
    else:
        context = multiprocessing.get_context(MP_START_METHOD)
        with ProcessPoolExecutor(
            max_workers=workers,
            mp_context=context,
            initializer=_init_worker,
            initargs=(trial, problem.options.to_dict(), block),
        ) as pool:
            futures = {pool.submit(_run_in_worker, child): i for i, child in enumerate(children)}
            for done, future in enumerate(as_completed(futures), start=1):
                results[futures[future]] = future.result()
                done_one(done)

    dev1 = np.full(n_bootstrap, np.nan)
    dev2 = np.full(n_bootstrap, np.nan)
    verdicts: dict[str, int] = {}
    not_converged = 0
    for i, result in enumerate(results):
        if result is None:
            continue
        j1, j2, success, verdict = result
        dev1[i] = axis_angle_deg(j1, reference.j1)
        dev2[i] = axis_angle_deg(j2, reference.j2)
        verdicts[verdict] = verdicts.get(verdict, 0) + 1
        not_converged += 0 if success else 1
    failed = int(np.sum(~np.isfinite(dev1)))
    if failed:
        logger.warning("block bootstrap: %d of %d replicates failed to solve", failed, n_bootstrap)
    if not_converged:
        logger.warning("block bootstrap: IPOPT did not converge on %d replicates", not_converged)

    def stats(dev: np.ndarray) -> tuple[float, tuple[float, float]]:
        ok = dev[np.isfinite(dev)]
        if ok.size == 0:
            return float("nan"), (float("nan"), float("nan"))
        q = np.quantile(ok, QUANTILES)
        return float(np.sqrt(np.mean(ok * ok))), (float(q[0]), float(q[1]))

    rms1, q1 = stats(dev1)
    rms2, q2 = stats(dev2)
    return BootstrapResult(
        method="circular block bootstrap",
        n_bootstrap=n_bootstrap,
        n_failed=failed,
        n_not_converged=not_converged,
        verdicts=verdicts,
        block_s=block_s,
        block_samples=block,
        seed=seed,
        j1_deviation_deg=dev1,
        j2_deviation_deg=dev2,
        j1_rms_deg=rms1,
        j2_rms_deg=rms2,
        j1_quantiles_deg=q1,
        j2_quantiles_deg=q2,
        j1_crlb_deg=estimate.j1_std_deg,
        j2_crlb_deg=estimate.j2_std_deg,
        reference_shift_deg=(float(shift[0]), float(shift[1])),
        reference_std_deg=(
            None
            if reference.j1_std_deg is None or reference.j2_std_deg is None
            else (float(reference.j1_std_deg), float(reference.j2_std_deg))
        ),
        n_jobs=workers,
        wall_time_s=time.perf_counter() - started,
    )


# ---------------------------------------------------------------------------------------------- main
def sensitivity(
    trial: Trial,
    estimate: AxisEstimate,
    *,
    problem: HingeAxisProblem | None = None,
    options: EstimationOptions | None = None,
    n_bootstrap: int | None = 200,
    block_s: float = 2.0,
    seed: int = 0,
    n_jobs: int | None = None,
    progress: Callable[[int, int], Any] | None = None,
    verify: bool = False,
    sizes: PerturbationSizes | None = None,
) -> SensitivityReport:
    """Sensitivity of the hinge axes to biases, a timing offset and the noise level, plus a bootstrap.

    Parameters
    ----------
    trial : Trial
        The recording the estimate came from (SI units).
    estimate : AxisEstimate
        Its estimate, from ``problem`` (or from ``options``).
    problem : HingeAxisProblem, optional
        The problem that produced ``estimate``; its options define the objective. Bias removal is
        switched off for the analysis (see Notes), so a second problem is built when the given one
        removes biases.
    options : EstimationOptions, optional
        Options instead of ``problem`` (default options if neither is given).
    n_bootstrap : int or None, default 200
        Block-bootstrap replicates (>= 1); None skips the bootstrap.
    block_s : float, default 2.0
        Bootstrap block length, s.
    seed : int, default 0
        Root seed of the bootstrap (see :func:`block_bootstrap`).
    n_jobs : int, optional
        Bootstrap worker processes; None means ``os.cpu_count()``, 1 runs in this process.
    progress : callable, optional
        ``progress(done, total)`` after each bootstrap replicate.
    verify : bool, default False
        Also re-solve at ``+-h`` for every perturbation and report the ratio of the re-solved move to
        the derivative (26 extra solves).
    sizes : PerturbationSizes, optional
        Finite-difference and verification steps.

    Returns
    -------
    SensitivityReport

    Raises
    ------
    SensitivityArgumentError
        For an invalid argument (the message names it).

    Notes
    -----
    *Gyroscope bias.* :meth:`estimation.HingeAxisProblem.evaluate` would re-estimate the biases from the
    rest phases and so remove most of a constant perturbation. The analysis therefore removes the
    estimate's biases from the trial once and evaluates (and re-solves) with bias estimation off: a
    gyroscope-bias derivative is the effect of a bias error left after removal.

    The other data-dependent choices of the estimator are held fixed too, so that the derivatives are
    those of one smooth objective: the low-pass cutoff (``lowpass_hz``) at the estimate's and the
    relative gyroscope model error at the estimate's (``estimate_model_error`` off). The bootstrap
    uses the same estimator with the low-pass off (it would ring at every block join).

    *Derivatives.* With weights fixed at the estimate's axes (but recomputed from the perturbed data),
    ``d = -H^-1 dg`` in tangent coordinates, ``H`` the Riemannian Hessian of the corrected objective;
    when the accelerometer offset is a free nuisance parameter, ``H`` is its Schur complement and
    ``dg`` is taken at each perturbed trial's own profiled offset. The angle change of j1 is ``|d[:2]|``,
    of j2 ``|d[2:]|``. The derivative describes perturbations small enough for the response to stay
    linear; :attr:`Derivative.nonlinearity` says whether the chosen step already leaves that range
    (it does for gyroscope biases on sequential motion, where the information sits at the kink of the
    gyroscope constraint).

    Examples
    --------
    >>> from design import simulate_named
    >>> from estimation import HingeAxisProblem
    >>> from analysis.sensitivity import sensitivity
    >>> sim = simulate_named("random_3d", seed=1)
    >>> problem = HingeAxisProblem()
    >>> estimate = problem.solve(sim.trial)
    >>> report = sensitivity(sim.trial, estimate, problem=problem, n_bootstrap=None)
    >>> report.derivative("delay").unit
    'ms'
    """
    n_jobs = _check_common(trial, estimate, seed, n_jobs, progress)
    if n_bootstrap is not None:
        n_bootstrap = _check_positive_int("n_bootstrap", n_bootstrap)
        block = _block_samples(trial, block_s)
    if not isinstance(verify, bool):
        raise SensitivityArgumentError(f"verify must be True or False; got {verify!r}")
    if sizes is None:
        sizes = PerturbationSizes()
    elif not isinstance(sizes, PerturbationSizes):
        raise SensitivityArgumentError(f"sizes must be a PerturbationSizes; got {type(sizes).__name__}")
    base = _resolve_problem(problem, options)
    frozen_options = _frozen_options(base.options, estimate, lowpass=True)
    frozen = base if frozen_options == base.options else HingeAxisProblem(frozen_options)
    debiased, bias_text = _debiased(trial, estimate)

    lin = _Linearisation(frozen, debiased, estimate.j1, estimate.j2)
    derivatives: list[Derivative] = []
    gyro_bias: list[BiasJacobian] = []
    acc_bias: list[BiasJacobian] = []
    if lin.positive_definite:
        for kind, unit, step, out in (
            ("gyr", "rad/s", sizes.gyr_bias_rad_s, gyro_bias),
            ("acc", "m/s^2", sizes.acc_bias_m_s2, acc_bias),
        ):
            for imu in (1, 2):
                signal = f"{kind}{imu}"
                rows = [
                    _row(
                        lin,
                        f"{signal}_bias_{_AXES[k]}",
                        unit,
                        _bias_maker(debiased, signal, k),
                        step,
                        1.0,
                        verify,
                    )
                    for k in range(3)
                ]
                derivatives.extend(rows)
                out.append(_bias_jacobian(lin, signal, unit, rows))
        derivatives.append(
            _row(lin, "delay", "ms", lambda x: delayed_trial(debiased, x), sizes.delay_s, 1e-3, verify)
        )
    else:
        logger.warning(
            "the Hessian at the estimate is not positive definite (eigenvalues %s): no derivatives",
            lin.eigenvalues,
        )
    noise = _noise_sensitivity(debiased, lin.j1, lin.j2, frozen_options, sizes.noise_fraction)

    bootstrap = None
    if n_bootstrap is not None:
        boot_options = _frozen_options(base.options, estimate, lowpass=False)
        boot_problem = frozen if boot_options == frozen_options else HingeAxisProblem(boot_options)
        bootstrap = _bootstrap(
            debiased, estimate, boot_problem, n_bootstrap, block, float(block_s), int(seed), n_jobs, progress
        )
    return SensitivityReport(
        j1=np.array(estimate.j1, dtype=float),
        j2=np.array(estimate.j2, dtype=float),
        derivatives=tuple(derivatives),
        gyro_bias=tuple(gyro_bias),
        acc_bias=tuple(acc_bias),
        noise=noise,
        bootstrap=bootstrap,
        hessian_eigenvalues=lin.eigenvalues,
        preprocessing=_handling(estimate, bias_text),
        verified=verify,
        sizes=sizes,
    )
