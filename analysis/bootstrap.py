"""The circular block bootstrap of the hinge axes: replicates drawn, solved and summarised.

The recording is resampled in blocks of ``block_s`` seconds (wrapping around the end) and each
replicate re-solved by one reused :class:`estimation.HingeAxisProblem` per process; the spread of the
replicates is an empirical standard error to set beside the Cramer-Rao bound (see
``docs/sensitivity.md``).
"""

from __future__ import annotations

import logging
import multiprocessing
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

import numpy as np

from analysis.sensitivity_inputs import (
    _block_samples,
    _check_common,
    _check_positive_int,
    _debiased,
    _frozen_options,
    _resolve_problem,
)
from analysis.sensitivity_results import BootstrapResult
from estimation import AxisEstimate, EstimationOptions, HingeAxisProblem, Trial
from estimation.exceptions import ConvergenceWarning, SolverError, estimate_warnings_ignored, warn
from estimation.geometry import axis_angle_deg

# The bootstrap logs under the name of the public module that documents it, where users filter it.
logger = logging.getLogger("analysis.sensitivity")

__all__ = ["MP_START_METHOD", "QUANTILES", "block_bootstrap", "circular_block_indices"]

#: Start method of the bootstrap's worker processes. ``"spawn"`` starts clean interpreters: no fork of a
#: process that holds BLAS or IPOPT threads (which can deadlock, and which Python >= 3.12 warns about).
#: Scripts that call :func:`sensitivity` with ``n_jobs > 1`` need the usual ``if __name__ == "__main__"``.
MP_START_METHOD = "spawn"

#: Quantiles of the bootstrap angle deviations that are reported.
QUANTILES = (0.05, 0.95)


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
            with estimate_warnings_ignored():
                estimate = self.problem.solve(replicate)
        except SolverError as exc:
            logger.debug("bootstrap replicate failed: %s", exc)
            return None
        return estimate.j1, estimate.j2, estimate.success, estimate.identifiability


_WORKER: _Replicator | None = None


def _init_worker(trial: Trial, options: EstimationOptions, block_samples: int) -> None:
    global _WORKER
    _WORKER = _Replicator(trial, HingeAxisProblem(options), block_samples)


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
    # spread is measured around its own full-data estimate, and the shift between the two is reported
    # (its verdict is the estimate's, whose warnings the caller has had).
    with estimate_warnings_ignored():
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
            initargs=(trial, problem.options, block),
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
        message = f"block bootstrap: {failed} of {n_bootstrap} replicates failed to solve"
        warn(message, ConvergenceWarning)
    if not_converged:
        message = f"block bootstrap: IPOPT did not converge on {not_converged} replicates"
        warn(message, ConvergenceWarning)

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
