"""Result objects of the sensitivity analysis and of the block bootstrap, with their summaries.

:class:`SensitivityReport` holds the table of :class:`Derivative` rows, the per-sensor
:class:`BiasJacobian`, the :class:`NoiseSensitivity` of the Cramer-Rao bound and the
:class:`BootstrapResult`; each has ``to_dict()`` for JSON and the report a readable ``summary()``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from analysis.sensitivity_inputs import PerturbationSizes

__all__ = ["BiasJacobian", "BootstrapResult", "Derivative", "NoiseSensitivity", "SensitivityReport"]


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
        """The table row called ``name`` (e.g. ``"gyr1_bias_x"``, ``"delay"``).

        Parameters
        ----------
        name : str
            A row name: ``"gyr1_bias_x"`` ... ``"gyr2_bias_z"`` (a gyroscope bias, rad/s),
            ``"acc1_bias_x"`` ... ``"acc2_bias_z"`` (an accelerometer bias, m/s^2) or ``"delay"`` (a
            timing offset of IMU 2, ms).

        Returns
        -------
        Derivative
            The axes' angle change per unit of that perturbation, degrees per unit.

        Raises
        ------
        KeyError
            If there is no such row (the message lists the rows; there are none when the Hessian is
            not positive definite).
        """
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
