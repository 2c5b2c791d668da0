"""What the sensitivity analysis and the block bootstrap take, checked, and the estimator they hold fixed.

The argument checks shared by :func:`analysis.sensitivity` and
:func:`analysis.bootstrap.block_bootstrap` (each error names the argument), the finite perturbation sizes
of the derivatives, and the estimator with the estimate's data-dependent preprocessing choices held
fixed: the trial debiased once with the estimate's gyroscope biases, the low-pass cutoff and the
gyroscope model error at the estimate's.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any

import numpy as np

from estimation import AxisEstimate, EstimationOptions, HingeAxisProblem, Trial
from estimation.exceptions import HingeAxisError

__all__ = ["PerturbationSizes", "SensitivityArgumentError"]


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


# ---------------------------------------------------------------------------------------- the fixed estimator
def _frozen_options(
    options: EstimationOptions, estimate: AxisEstimate, *, lowpass: bool
) -> EstimationOptions:
    """The estimator with the estimate's data-dependent preprocessing choices held fixed.

    Gyroscope bias estimation is switched off (the trial is debiased once by :func:`_debiased`), the
    relative gyroscope model error and the accelerometer weights' mount tilt (none where the estimate
    allowed for none) are fixed at the estimate's and the low-pass cutoff at the estimate's
    (``lowpass=True``, for the derivatives: a data-chosen cutoff or model error could jump between two
    perturbed trials) or switched off (``lowpass=False``, for the bootstrap: the filter would ring at
    every block join).
    """
    changes: dict[str, Any] = {"remove_gyro_bias": False, "gyr1_bias_rad_s": None, "gyr2_bias_rad_s": None}
    names = {field.name for field in dataclasses.fields(EstimationOptions)}
    if "lowpass_hz" in names:
        changes["lowpass_hz"] = getattr(estimate, "lowpass_hz", None) if lowpass else None
    if "time_offset_s" in names:
        changes["time_offset_s"] = None  # the trial is the aligned one (analysis.aligned)
    if "acc_tilt_deg" in names:
        # A mount tilt found from the axis wander could jump between two perturbed trials too.
        changes["acc_tilt_deg"] = getattr(estimate, "acc_tilt_deg", None)
        changes["wander_acc_weights"] = False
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


# -------------------------------------------------------------------------------------------- argument checks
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
