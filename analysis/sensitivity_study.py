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

This module holds :func:`sensitivity`, which composes the pieces, and re-exports the public names of
the modules that hold them: :mod:`analysis.sensitivity_inputs` (argument checks, perturbation sizes,
the estimator held fixed), :mod:`analysis.sensitivity_derivatives` (perturbation models and the
linearisation), :mod:`analysis.sensitivity_results` (the result objects) and :mod:`analysis.bootstrap`
(the block bootstrap).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from analysis.aligned import aligned_trial
from analysis.bootstrap import MP_START_METHOD, QUANTILES, _bootstrap, block_bootstrap, circular_block_indices
from analysis.sensitivity_derivatives import (
    _AXES,
    _bias_jacobian,
    _bias_maker,
    _Linearisation,
    _noise_sensitivity,
    _row,
    delayed_trial,
)
from analysis.sensitivity_inputs import (
    PerturbationSizes,
    SensitivityArgumentError,
    _block_samples,
    _check_common,
    _check_positive_int,
    _debiased,
    _frozen_options,
    _handling,
    _resolve_problem,
)
from analysis.sensitivity_results import (
    BiasJacobian,
    BootstrapResult,
    Derivative,
    NoiseSensitivity,
    SensitivityReport,
)
from estimation import AxisEstimate, EstimationOptions, HingeAxisProblem, Trial
from estimation.exceptions import ExcitationWarning, warn

#: The channel of the sensitivity analysis, shared with :mod:`analysis.bootstrap` (named after the
#: public function, not this file).
logger = logging.getLogger("analysis.sensitivity")

__all__ = [
    "MP_START_METHOD",
    "QUANTILES",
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
    >>> from analysis import sensitivity
    >>> sim = simulate_named("random_3d", seed=1)
    >>> problem = HingeAxisProblem()
    >>> estimate = problem.solve(sim.trial)
    >>> report = sensitivity(sim.trial, estimate, problem=problem, n_bootstrap=None)
    >>> report.derivative("delay").unit
    'ms'
    """
    n_jobs = _check_common(trial, estimate, seed, n_jobs, progress)
    trial = aligned_trial(trial, estimate)  # the samples the estimate was fitted to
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
        message = (
            f"the Hessian at the estimate is not positive definite (eigenvalues {lin.eigenvalues}): "
            "no derivatives"
        )
        warn(message, ExcitationWarning)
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
