"""Building the report: every analysis of one trial and the figures (:func:`build_report`).

Split from :mod:`analysis.report`; import :func:`build_report` from there. Logs as ``analysis.report``.
"""

from __future__ import annotations

import datetime
import importlib
import importlib.util
import logging
import time
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from analysis.aligned import aligned_problem, aligned_trial
from analysis.debiased import debiased_gyros
from analysis.fisher import FisherReport, fisher_information
from analysis.identifiability_findings import identifiability
from analysis.landscape import Landscape, error_landscape
from analysis.report_constraints import ReportResiduals, report_residuals
from analysis.report_plots import (
    figure_png,
    information_figure,
    landscape_figure,
    report_style,
    residuals_figure,
    signals_figure,
)
from analysis.report_result import Report
from analysis.report_truth import truth_errors
from estimation import AxisEstimate, EstimationOptions, HingeAxisProblem, Trial
from estimation.exceptions import HingeAxisError
from estimation.preprocessing import detect_rest

logger = logging.getLogger("analysis.report")

#: Bootstrap resamples of the sensitivity analysis when ``n_bootstrap`` is not given.
DEFAULT_N_BOOTSTRAP = 50

#: Block length of the sensitivity analysis's bootstrap, s (:func:`analysis.sensitivity`'s
#: default). A trial shorter than one block gets the derivatives without the bootstrap.
BOOTSTRAP_BLOCK_S = 2.0


def _sensitivity_function() -> Callable[..., Any] | None:
    """:func:`analysis.sensitivity_study.sensitivity` when that module exists (it is optional)."""
    if importlib.util.find_spec("analysis.sensitivity_study") is None:
        return None
    module = importlib.import_module("analysis.sensitivity_study")
    return getattr(module, "sensitivity", None)


#: ``extra`` of the INFO records that tell the progress (the command line shows them by default).
_PROGRESS = {"progress": True}


class _Steps:
    """Log each long step: a progress record as it starts (``report: ... (2/4) ...``), its duration after."""

    def __init__(self, total: int) -> None:
        self.started = time.perf_counter()
        self.total = total
        self.count = 0

    def start(self, what: str) -> None:
        self.count += 1
        logger.info("report: %s (%d/%d) ...", what, self.count, self.total, extra=_PROGRESS)
        self.started = time.perf_counter()

    def __call__(self, what: str) -> None:
        logger.info("report: %s (%.2f s)", what, time.perf_counter() - self.started)
        self.started = time.perf_counter()


def _bootstrap_progress(n: int) -> Callable[[int, int], None]:
    """``progress(done, total)`` of the bootstrap: a progress record every tenth of the replicates."""
    every = max(1, n // 10)
    started = time.perf_counter()

    def progress(done: int, total: int) -> None:
        if done % every == 0 or done == total:
            elapsed = time.perf_counter() - started
            logger.info("report: sensitivity: %d of %d bootstrap replicates (%.0f s)", done, total, elapsed,
                        extra=_PROGRESS)  # fmt: skip

    return progress


def _check_flag(name: str, value: Any) -> None:
    if not isinstance(value, bool):
        raise HingeAxisError(f"{name} must be True or False; got {value!r}")


def build_report(
    trial: Trial,
    *,
    estimate: AxisEstimate | None = None,
    problem: HingeAxisProblem | None = None,
    truth: Mapping[str, Any] | None = None,
    landscape: bool = True,
    sensitivity: bool = True,
    n_bootstrap: int | None = None,
    seed: int = 0,
    n_jobs: int = 1,
    landscape_grid_deg: float = 10.0,
    landscape_decimate: int = 10,
    title: str | None = None,
) -> Report:
    """Run every analysis of one trial and draw the report's figures.

    Parameters
    ----------
    trial : Trial
        Raw data of the two IMUs (SI units).
    estimate : AxisEstimate, optional
        The estimate of this trial; solved with ``problem`` when omitted.
    problem : HingeAxisProblem, optional
        The problem (options) of the estimate; a default one when omitted. Give the one that produced
        ``estimate`` so that the Fisher information uses the same preprocessing and noise model.
    truth : mapping, optional
        Known axes ``{"j1": ..., "j2": ...}`` (frames of IMU 1 and IMU 2, matched signs), e.g.
        :func:`estimation.read_truth`; adds the angle errors and marks the truth on the landscape.
    landscape : bool, default True
        Compute the paper's error landscape (on the bias-corrected trial).
    sensitivity : bool, default True
        Run the bootstrap sensitivity analysis (when :mod:`analysis.sensitivity_study` is available). On a
        trial shorter than one bootstrap block (:data:`BOOTSTRAP_BLOCK_S`) only its derivatives are
        computed, and ``skipped["bootstrap"]`` says why.
    n_bootstrap : int, optional
        Bootstrap resamples of the sensitivity analysis (:data:`DEFAULT_N_BOOTSTRAP` when omitted).
    seed : int, default 0
        Seed of the bootstrap.
    n_jobs : int, default 1
        Parallel workers of the bootstrap.
    landscape_grid_deg : float, default 10
        Grid step of the landscape's four angles, deg (must divide 180).
    landscape_decimate : int, default 10
        The landscape uses every ``landscape_decimate``-th sample.
    title : str, optional
        Heading of the page; ``"Hinge-axis report"`` when omitted.

    Returns
    -------
    Report

    Raises
    ------
    HingeAxisError
        If an argument is of the wrong kind (the message names it), or an analysis rejects it.
    """
    if not isinstance(trial, Trial):
        raise HingeAxisError(f"trial must be an estimation.Trial; got {type(trial).__name__}")
    if estimate is not None and not isinstance(estimate, AxisEstimate):
        raise HingeAxisError(f"estimate must be an AxisEstimate or None; got {type(estimate).__name__}")
    if problem is not None and not isinstance(problem, HingeAxisProblem):
        raise HingeAxisError(f"problem must be a HingeAxisProblem or None; got {type(problem).__name__}")
    _check_flag("landscape", landscape)
    _check_flag("sensitivity", sensitivity)
    if n_bootstrap is not None and (isinstance(n_bootstrap, bool) or not isinstance(n_bootstrap, int)
                                    or n_bootstrap < 1):  # fmt: skip
        raise HingeAxisError(f"n_bootstrap must be a positive integer or None; got {n_bootstrap!r}")
    function = _sensitivity_function() if sensitivity else None
    step = _Steps(2 + (estimate is None) + landscape + (function is not None))
    problem = problem or HingeAxisProblem(EstimationOptions(crosscheck=True))
    if estimate is None:
        step.start("estimating the hinge axes")
        estimate = problem.solve(trial)
        step(f"solved: {estimate.identifiability}")
    # Every analysis sees the samples the estimate was fitted to (a removed clock offset shifts IMU 2).
    trial = aligned_trial(trial, estimate)
    step.start("identifiability, Fisher information and residuals")
    errors = None if truth is None else truth_errors(estimate, truth)
    ident = identifiability(trial, estimate, problem=problem)
    # ... and weighted as its fit weighted them (a mount tilt the accelerometer weights allowed for).
    weighted = aligned_problem(problem, estimate)
    fisher = fisher_information(trial, estimate.j1, estimate.j2, problem=weighted)
    rest_mask = detect_rest(trial, problem.options.rest_detection)
    residuals = report_residuals(trial, estimate, weighted)
    step("identifiability, Fisher information and residuals")
    skipped: dict[str, str] = {}

    land = None
    if landscape:
        gyr1, gyr2 = debiased_gyros(trial, estimate)
        true_axes = {} if errors is None else {"j1": errors.truth_j1, "j2": errors.truth_j2}
        step.start(f"error landscape on a {landscape_grid_deg:g} deg grid")
        land = error_landscape(
            trial.replace(gyr1=gyr1, gyr2=gyr2), grid_deg=landscape_grid_deg, decimate=landscape_decimate,
            **true_axes,
        )  # fmt: skip
        step(f"error landscape on a {landscape_grid_deg:g} deg grid: {land.verdict_hint}")
    else:
        skipped["landscape"] = "not requested"

    sens = None
    if not sensitivity:
        skipped["sensitivity"] = "not requested"
    elif function is None:
        skipped["sensitivity"] = "analysis.sensitivity_study is not available in this installation"
    else:
        n: int | None = DEFAULT_N_BOOTSTRAP if n_bootstrap is None else n_bootstrap
        block = int(round(BOOTSTRAP_BLOCK_S * trial.sampling_rate_hz))
        if block > trial.n_samples:
            skipped["bootstrap"] = (
                f"the trial ({trial.n_samples} samples, {trial.duration_s:g} s) is shorter than one "
                f"bootstrap block ({BOOTSTRAP_BLOCK_S:g} s, {block} samples); the derivatives are computed "
                "without the bootstrap"
            )
            n = None
            step.start("sensitivity analysis without the bootstrap (the trial is shorter than one block)")
        else:
            step.start(f"sensitivity analysis with {n} bootstrap resamples")
        # The bootstrap's replicates give no warnings of their own (their verdicts are tabulated).
        sens = function(trial, estimate, problem=problem, n_bootstrap=n, block_s=BOOTSTRAP_BLOCK_S, seed=seed,
                        n_jobs=n_jobs, progress=None if n is None else _bootstrap_progress(n))  # fmt: skip
        step("sensitivity analysis")

    step.start("drawing the figures")
    figures = _draw_figures(trial, estimate, fisher, land, residuals, rest_mask)
    step(f"{len(figures)} figures drawn")
    return Report(
        title=title or "Hinge-axis report",
        trial=trial,
        estimate=estimate,
        identifiability=ident,
        fisher=fisher,
        landscape=land,
        sensitivity=sens,
        truth=errors,
        residuals=residuals,
        rest_mask=rest_mask,
        figures=MappingProxyType(figures),
        skipped=MappingProxyType(skipped),
        created_utc=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    )


def _draw_figures(
    trial: Trial,
    estimate: AxisEstimate,
    fisher: FisherReport,
    land: Landscape | None,
    residuals: ReportResiduals,
    rest_mask: np.ndarray,
) -> dict[str, bytes]:
    time_s = residuals.time_s
    with report_style():
        figures = {
            "signals": signals_figure(trial, rest_mask),
            "information": information_figure(fisher, rest_mask=rest_mask, time_s=time_s),
        }
        if land is not None:
            figures["landscape"] = landscape_figure(land, estimate_j1=estimate.j1, estimate_j2=estimate.j2)
        figures["residuals"] = residuals_figure(
            residuals.fitted_time_s, residuals.gyro_rad_s, residuals.acc_m_s2, raw_time_s=time_s,
            offset_m_s2=residuals.acc_offset_m_s2, rest_mask=rest_mask,
            gyro_raw_rad_s=residuals.gyro_raw_rad_s, acc_raw_m_s2=residuals.acc_raw_m_s2,
            lowpass_hz=residuals.lowpass_hz,
        )  # fmt: skip
        return {name: figure_png(figure) for name, figure in figures.items()}
