"""The hinge-axis report: one trial's estimate, verdict, information, landscape and sensitivity.

:func:`build_report` runs every analysis on one trial and keeps the results and the figures in a
:class:`Report`; :func:`write_report` writes it as ``report.html`` (self-contained: the figures are
embedded as base64 PNG data URIs, the style sheet is inline, nothing is fetched) and ``report.json``
(the same numbers: the ``to_dict()`` of every result). The HTML is rendered from the very dictionary
that is written as JSON (:mod:`analysis.report_html`), so the two cannot disagree. See ``docs/report.md``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import importlib
import importlib.metadata
import importlib.util
import json
import logging
import math
import os
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from analysis.fisher import FisherReport, fisher_information
from analysis.identifiability import IdentifiabilityReport, identifiability
from analysis.landscape import Landscape, error_landscape
from analysis.report_html import render_html
from analysis.report_plots import (
    figure_png,
    information_figure,
    landscape_figure,
    report_style,
    residuals_figure,
    rest_runs,
    signals_figure,
)
from estimation import AxisEstimate, EstimationOptions, HingeAxisProblem, Trial
from estimation.exceptions import HingeAxisError
from estimation.geometry import axis_angle_deg
from estimation.preprocessing import detect_rest
from estimation.residuals import acc_residual, gyro_residual_norm

__all__ = [
    "FIGURE_IDS",
    "HTML_NAME",
    "JSON_NAME",
    "REPORT_FORMAT",
    "REPORT_VERSION",
    "Report",
    "ReportPaths",
    "ReportResiduals",
    "TruthErrors",
    "build_report",
    "report_residuals",
    "truth_errors",
    "write_report",
]

logger = logging.getLogger(__name__)

#: ``report.json["report"]["format"]`` and its version (raised when the layout changes).
REPORT_FORMAT = "hingeaxis-report"
REPORT_VERSION = 1

#: File names inside the report directory.
HTML_NAME = "report.html"
JSON_NAME = "report.json"
FIGURES_DIR = "figures"

#: Every figure the report can hold, in order (``landscape`` is left out when it is skipped).
FIGURE_IDS = ("signals", "information", "landscape", "residuals")

#: Bootstrap resamples of the sensitivity analysis when ``n_bootstrap`` is not given.
DEFAULT_N_BOOTSTRAP = 50


# --------------------------------------------------------------------------------------------------
# Small results
# --------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class TruthErrors:
    """An estimate against known axes (e.g. a simulation's truth sidecar).

    Attributes
    ----------
    truth_j1, truth_j2 : ndarray, shape (3,)
        The true axes (frames of IMU 1 and IMU 2), their global sign flipped to agree with the
        estimated j1.
    j1_error_deg, j2_error_deg : float
        Sign-agnostic angle between estimated and true axis, degrees in [0, 90].
    sign_pairing_matches : bool
        True when the estimate pairs the signs as the truth does, ``(j1 . t1)(j2 . t2) > 0``.
    """

    truth_j1: np.ndarray
    truth_j2: np.ndarray
    j1_error_deg: float
    j2_error_deg: float
    sign_pairing_matches: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values."""
        return {
            "truth_j1": self.truth_j1.tolist(),
            "truth_j2": self.truth_j2.tolist(),
            "j1_error_deg": self.j1_error_deg,
            "j2_error_deg": self.j2_error_deg,
            "sign_pairing_matches": self.sign_pairing_matches,
        }


def _unit_axis(name: str, value: Any) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise HingeAxisError(f"truth[{name!r}] must be 3 numbers; got {value!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) == 0.0:
        raise HingeAxisError(f"truth[{name!r}] must be a finite non-zero 3-vector; got {value!r}")
    return v / np.linalg.norm(v)


def truth_errors(estimate: AxisEstimate, truth: Mapping[str, Any]) -> TruthErrors:
    """Compare an estimate with known axes.

    Parameters
    ----------
    estimate : AxisEstimate
    truth : mapping
        Holds ``j1`` and ``j2``: the true axes (frames of IMU 1 and IMU 2, matched signs), e.g.
        :func:`estimation.read_truth` of a simulated trial. Other keys are ignored.

    Returns
    -------
    TruthErrors

    Raises
    ------
    HingeAxisError
        If ``truth`` is not a mapping with ``j1`` and ``j2`` as finite non-zero 3-vectors.
    """
    if not isinstance(truth, Mapping) or "j1" not in truth or "j2" not in truth:
        raise HingeAxisError(f"truth must be a mapping with 'j1' and 'j2'; got {type(truth).__name__}")
    t1, t2 = _unit_axis("j1", truth["j1"]), _unit_axis("j2", truth["j2"])
    sign = -1.0 if float(estimate.j1 @ t1) < 0.0 else 1.0
    return TruthErrors(
        truth_j1=sign * t1,
        truth_j2=sign * t2,
        j1_error_deg=axis_angle_deg(estimate.j1, t1),
        j2_error_deg=axis_angle_deg(estimate.j2, t2),
        sign_pairing_matches=float(estimate.j1 @ t1) * float(estimate.j2 @ t2) > 0.0,
    )


@dataclasses.dataclass(frozen=True, eq=False)
class ReportResiduals:
    """The two kinematic constraints evaluated at the estimate, sample by sample.

    Attributes
    ----------
    time_s : ndarray, shape (N,)
        Sample times from the start of the trial, s.
    fitted_time_s : ndarray, shape (M,)
        Times of the samples the estimator fits, s (after a low-pass it keeps every k-th sample, so
        M is about N / k).
    gyro_rad_s : ndarray, shape (M,)
        ``|w1 x j1| - |w2 x j2|`` on the signals the estimator fits (gyroscope biases removed, then its
        despiking, low-pass and decimation), rad/s; its RMS is ``estimate.gyr_rms_rad_s``.
    acc_m_s2 : ndarray, shape (M,)
        ``j1'a1 - j2'a2`` on the signals the estimator fits, m/s^2 (the constant offset not removed);
        its RMS is ``estimate.acc_rms_m_s2``.
    gyro_raw_rad_s, acc_raw_m_s2 : ndarray, shape (N,)
        The same on the recorded signals at every sample (gyroscope biases removed, nothing filtered).
    acc_offset_m_s2 : float
        The constant accelerometer offset the estimator absorbs at these axes (the weighted mean of
        ``acc_m_s2`` within its bounds), m/s^2.
    lowpass_hz : float or None
        Cutoff of the estimator's low-pass, Hz; None when it did not filter.
    """

    time_s: np.ndarray
    fitted_time_s: np.ndarray
    gyro_rad_s: np.ndarray
    acc_m_s2: np.ndarray
    gyro_raw_rad_s: np.ndarray
    acc_raw_m_s2: np.ndarray
    acc_offset_m_s2: float
    lowpass_hz: float | None

    def to_dict(self) -> dict[str, Any]:
        """Statistics of the residuals (the series themselves are not stored)."""

        def rms(x: np.ndarray) -> float:
            return float(np.sqrt(np.mean(x**2)))

        return {
            "gyro_rms_rad_s": rms(self.gyro_rad_s),
            "gyro_max_abs_rad_s": float(np.max(np.abs(self.gyro_rad_s))),
            "gyro_raw_rms_rad_s": rms(self.gyro_raw_rad_s),
            "acc_rms_m_s2": rms(self.acc_m_s2),
            "acc_max_abs_m_s2": float(np.max(np.abs(self.acc_m_s2))),
            "acc_rms_about_offset_m_s2": rms(self.acc_m_s2 - self.acc_offset_m_s2),
            "acc_raw_rms_m_s2": rms(self.acc_raw_m_s2),
            "acc_offset_m_s2": self.acc_offset_m_s2,
            "lowpass_hz": self.lowpass_hz,
            "n_fitted_samples": int(self.fitted_time_s.size),
        }


def report_residuals(
    trial: Trial, estimate: AxisEstimate, problem: HingeAxisProblem | None = None
) -> ReportResiduals:
    """Evaluate both constraints at the estimate (:mod:`estimation.residuals`).

    The fitted residuals use the signals exactly as the estimator prepares them
    (:meth:`estimation.HingeAxisProblem.evaluate`: gyroscope biases removed, despiked, low-passed), so
    their RMS values equal ``estimate.gyr_rms_rad_s`` and ``estimate.acc_rms_m_s2``; the raw residuals
    use the recorded signals with only the estimator's gyroscope biases removed.

    Parameters
    ----------
    trial : Trial
    estimate : AxisEstimate
        The estimate of this trial.
    problem : HingeAxisProblem, optional
        The problem of the estimate (a default problem when omitted).

    Returns
    -------
    ReportResiduals
    """
    problem = problem or HingeAxisProblem()
    j1, j2 = estimate.j1, estimate.j2
    evaluation = problem.evaluate(trial, j1, j2)
    f = evaluation.features
    time_s = trial.time_s - trial.time_s[0]
    step = max(1, round(trial.sampling_rate_hz / evaluation.sampling_rate_hz))
    fitted_time_s = time_s[::step]
    if fitted_time_s.size != f.n_samples:
        raise HingeAxisError(
            f"the estimator fits {f.n_samples} of {trial.n_samples} samples at "
            f"{evaluation.sampling_rate_hz:g} Hz, which is not every {step}-th sample"
        )
    gyr1, gyr2 = _debiased_gyros(trial, estimate)
    return ReportResiduals(
        time_s=time_s,
        fitted_time_s=fitted_time_s,
        gyro_rad_s=gyro_residual_norm(f.gyr1.T, f.gyr2.T, j1, j2),
        acc_m_s2=acc_residual(f.acc[:3].T, -f.acc[3:].T, j1, j2),
        gyro_raw_rad_s=gyro_residual_norm(gyr1, gyr2, j1, j2),
        acc_raw_m_s2=acc_residual(trial.acc1, trial.acc2, j1, j2),
        acc_offset_m_s2=float(evaluation.acc_offset_m_s2),
        lowpass_hz=estimate.lowpass_hz,
    )


def _debiased_gyros(trial: Trial, estimate: AxisEstimate) -> tuple[np.ndarray, np.ndarray]:
    gyr1 = trial.gyr1 if estimate.gyr1_bias_rad_s is None else trial.gyr1 - estimate.gyr1_bias_rad_s
    gyr2 = trial.gyr2 if estimate.gyr2_bias_rad_s is None else trial.gyr2 - estimate.gyr2_bias_rad_s
    return gyr1, gyr2


# --------------------------------------------------------------------------------------------------
# JSON
# --------------------------------------------------------------------------------------------------


def _strict(value: Any) -> Any:
    """Strict-JSON values: NumPy to Python, non-finite floats to None, tuples to lists, recursively."""
    if isinstance(value, np.ndarray):
        return _strict(value.tolist())
    if isinstance(value, np.generic):
        return _strict(value.item())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(key): _strict(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(item) for item in value]
    if value is None or isinstance(value, (bool, int, str)):
        return value
    return str(value)


def _version() -> str | None:
    try:
        return importlib.metadata.version("hingeaxis")
    except importlib.metadata.PackageNotFoundError:
        return None


# --------------------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True, eq=False)
class Report:
    """Everything the report shows, computed once (:func:`build_report`).

    Attributes
    ----------
    title : str
        Heading of the HTML page.
    trial : Trial
    estimate : AxisEstimate
    identifiability : IdentifiabilityReport
        Verdict, findings with advice, and the motion content.
    fisher : FisherReport
        Information and Cramer-Rao bounds at the estimate, with the information over time.
    landscape : Landscape or None
        The paper's error landscape of the bias-corrected trial; None when skipped.
    sensitivity : object or None
        The :func:`analysis.sensitivity.sensitivity` report; None when skipped or unavailable.
    truth : TruthErrors or None
        The estimate against known axes; None without a truth.
    residuals : ReportResiduals
    rest_mask : ndarray of bool, shape (N,)
        Samples where both sensors are at rest (the estimator's rest detection).
    figures : mapping of str to bytes
        PNG images by figure id (a subset of :data:`FIGURE_IDS`, in that order).
    skipped : mapping of str to str
        Parts left out, with the reason.
    created_utc : str
        ISO 8601 time of creation.
    """

    title: str
    trial: Trial
    estimate: AxisEstimate
    identifiability: IdentifiabilityReport
    fisher: FisherReport
    landscape: Landscape | None
    sensitivity: Any | None
    truth: TruthErrors | None
    residuals: ReportResiduals
    rest_mask: np.ndarray
    figures: Mapping[str, bytes]
    skipped: Mapping[str, str]
    created_utc: str

    @property
    def figure_ids(self) -> tuple[str, ...]:
        """Ids of the figures held, in report order."""
        return tuple(self.figures)

    def _trial_dict(self) -> dict[str, Any]:
        trial, rate = self.trial, self.trial.sampling_rate_hz
        time_s = trial.time_s - trial.time_s[0]
        gyr1, gyr2 = _debiased_gyros(trial, self.estimate)
        return {
            "n_samples": trial.n_samples,
            "sampling_rate_hz": rate,
            "duration_s": trial.duration_s,
            "rest_s": float(self.rest_mask.sum() / rate),
            "rest_phases_s": [[float(time_s[a]), float(time_s[b - 1])] for a, b in rest_runs(self.rest_mask)],
            "peak_rate1_rad_s": float(np.linalg.norm(gyr1, axis=1).max()),
            "peak_rate2_rad_s": float(np.linalg.norm(gyr2, axis=1).max()),
            "metadata": dict(trial.metadata),
        }

    def to_dict(self) -> dict[str, Any]:
        """The content of ``report.json``: strict-JSON values (non-finite numbers become null)."""
        return _strict(
            {
                "report": {
                    "format": REPORT_FORMAT,
                    "version": REPORT_VERSION,
                    "title": self.title,
                    "created_utc": self.created_utc,
                    "hingeaxis_version": _version(),
                },
                "trial": self._trial_dict(),
                "estimate": self.estimate.to_dict(),
                "identifiability": self.identifiability.to_dict(),
                "fisher": self.fisher.to_dict(),
                "landscape": None if self.landscape is None else self.landscape.to_dict(),
                "sensitivity": None if self.sensitivity is None else self.sensitivity.to_dict(),
                "truth": None if self.truth is None else self.truth.to_dict(),
                "residuals": self.residuals.to_dict(),
                "figures": list(self.figure_ids),
                "skipped": dict(self.skipped),
            }
        )

    def to_html(self) -> str:
        """The self-contained HTML page (rendered from :meth:`to_dict` and :attr:`figures`)."""
        return render_html(self.to_dict(), self.figures)

    def summary(self) -> str:
        """A few lines for people: verdict, axes, bounds, figures, what was skipped."""
        lines = [self.title, self.estimate.summary()]
        if self.truth is not None:
            t = self.truth
            pairing = "right" if t.sign_pairing_matches else "WRONG"
            lines.append(
                f"  vs truth: j1 {t.j1_error_deg:.3g} deg, j2 {t.j2_error_deg:.3g} deg, "
                f"sign pairing {pairing}"
            )
        if self.landscape is not None:
            lines.append(f"  landscape: {self.landscape.verdict_hint}")
        lines.append(f"  figures: {', '.join(self.figure_ids)}")
        lines.extend(f"  skipped {part}: {reason}" for part, reason in self.skipped.items())
        return "\n".join(lines)


@dataclasses.dataclass(frozen=True)
class ReportPaths:
    """Where :func:`write_report` wrote the report.

    Attributes
    ----------
    out_dir : Path
    html : Path
        ``out_dir / "report.html"``.
    json : Path
        ``out_dir / "report.json"``.
    figures : tuple of Path
        PNG files under ``out_dir / "figures"`` (empty unless ``save_figures``).
    """

    out_dir: Path
    html: Path
    json: Path
    figures: tuple[Path, ...] = ()


def _sensitivity_function() -> Callable[..., Any] | None:
    """:func:`analysis.sensitivity.sensitivity` when that module exists (it is optional)."""
    if importlib.util.find_spec("analysis.sensitivity") is None:
        return None
    module = importlib.import_module("analysis.sensitivity")
    return getattr(module, "sensitivity", None)


class _Steps:
    """Log each long step with its duration."""

    def __init__(self) -> None:
        self.started = time.perf_counter()

    def __call__(self, what: str) -> None:
        logger.info("report: %s (%.2f s)", what, time.perf_counter() - self.started)
        self.started = time.perf_counter()


class _DropWarnings(logging.Filter):
    """Drop WARNING records (and count them); let errors through."""

    def __init__(self) -> None:
        super().__init__()
        self.dropped = 0

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno == logging.WARNING:
            self.dropped += 1
            return False
        return True


@contextlib.contextmanager
def _quiet_replicates() -> Iterator[None]:
    """Silence the estimator's per-solve warnings during the bootstrap (its verdicts are tabulated)."""
    solver_logger = logging.getLogger("estimation.problem")
    drop = _DropWarnings()
    solver_logger.addFilter(drop)
    try:
        yield
    finally:
        solver_logger.removeFilter(drop)
        if drop.dropped:
            logger.info("report: %d estimator warnings of bootstrap replicates not shown", drop.dropped)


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
        Run the bootstrap sensitivity analysis (when :mod:`analysis.sensitivity` is available).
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
    step = _Steps()
    problem = problem or HingeAxisProblem(EstimationOptions(crosscheck=True))
    if estimate is None:
        estimate = problem.solve(trial)
        step(f"solved: {estimate.identifiability}")
    errors = None if truth is None else truth_errors(estimate, truth)
    ident = identifiability(trial, estimate, problem=problem)
    fisher = fisher_information(trial, estimate.j1, estimate.j2, problem=problem)
    rest_mask = detect_rest(trial, problem.options.rest_detection)
    residuals = report_residuals(trial, estimate, problem)
    step("identifiability, Fisher information and residuals")
    skipped: dict[str, str] = {}

    land = None
    if landscape:
        gyr1, gyr2 = _debiased_gyros(trial, estimate)
        true_axes = {} if errors is None else {"j1": errors.truth_j1, "j2": errors.truth_j2}
        land = error_landscape(
            trial.replace(gyr1=gyr1, gyr2=gyr2), grid_deg=landscape_grid_deg, decimate=landscape_decimate,
            **true_axes,
        )  # fmt: skip
        step(f"error landscape on a {landscape_grid_deg:g} deg grid: {land.verdict_hint}")
    else:
        skipped["landscape"] = "not requested"

    sens = None
    function = _sensitivity_function() if sensitivity else None
    if not sensitivity:
        skipped["sensitivity"] = "not requested"
    elif function is None:
        skipped["sensitivity"] = "analysis.sensitivity is not available in this installation"
    else:
        n = DEFAULT_N_BOOTSTRAP if n_bootstrap is None else n_bootstrap
        logger.info("report: sensitivity analysis with %d bootstrap resamples ...", n)
        with _quiet_replicates():
            sens = function(trial, estimate, problem=problem, n_bootstrap=n, seed=seed, n_jobs=n_jobs)
        step("sensitivity analysis")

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


# --------------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------------


def _check_out_dir(out_dir: Path, overwrite: bool, save_figures: bool) -> tuple[Path, Path]:
    if out_dir.exists() and not out_dir.is_dir():
        raise NotADirectoryError(f"{out_dir} exists and is not a directory; name a directory for the report")
    html_path, json_path = out_dir / HTML_NAME, out_dir / JSON_NAME
    if not overwrite:
        figures = (
            [out_dir / FIGURES_DIR / f"report_{name}.png" for name in FIGURE_IDS] if save_figures else []
        )
        for path in (html_path, json_path, *figures):
            if path.exists():
                raise FileExistsError(f"{path} already exists; pass overwrite=True to replace the report")
    return html_path, json_path


def _write_text(path: Path, text: str, overwrite: bool) -> None:
    try:
        with open(path, "w" if overwrite else "x", encoding="utf-8") as handle:
            handle.write(text)
    except FileExistsError:
        raise FileExistsError(f"{path} already exists; pass overwrite=True to replace the report") from None


def write_report(
    trial: Trial,
    out_dir: str | os.PathLike[str],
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
    overwrite: bool = False,
    save_figures: bool = False,
) -> ReportPaths:
    """Build the report of one trial and write ``report.html`` and ``report.json`` into ``out_dir``.

    Parameters
    ----------
    trial : Trial
    out_dir : str or path-like
        Directory of the report; created when missing.
    estimate, problem, truth, landscape, sensitivity, n_bootstrap, seed, n_jobs, landscape_grid_deg, \
landscape_decimate, title
        As in :func:`build_report`.
    overwrite : bool, default False
        Replace an existing report in ``out_dir``. Without it nothing is computed when
        ``report.html`` or ``report.json`` exists.
    save_figures : bool, default False
        Also write each figure as ``out_dir/figures/report_<id>.png`` (e.g. for a paper).

    Returns
    -------
    ReportPaths

    Raises
    ------
    FileExistsError
        If the report exists and ``overwrite`` is False (the message names ``overwrite=True``).
    NotADirectoryError
        If ``out_dir`` is an existing file.
    HingeAxisError
        As :func:`build_report`.
    """
    _check_flag("overwrite", overwrite)
    _check_flag("save_figures", save_figures)
    out_dir = Path(out_dir)
    html_path, json_path = _check_out_dir(out_dir, overwrite, save_figures)
    report = build_report(
        trial, estimate=estimate, problem=problem, truth=truth, landscape=landscape,
        sensitivity=sensitivity, n_bootstrap=n_bootstrap, seed=seed, n_jobs=n_jobs,
        landscape_grid_deg=landscape_grid_deg, landscape_decimate=landscape_decimate, title=title,
    )  # fmt: skip
    content = report.to_dict()
    out_dir.mkdir(parents=True, exist_ok=True)
    _write_text(json_path, json.dumps(content, indent=2, allow_nan=False) + "\n", overwrite)
    _write_text(html_path, render_html(content, report.figures), overwrite)
    figure_paths = []
    if save_figures:
        (out_dir / FIGURES_DIR).mkdir(exist_ok=True)
        for name, png in report.figures.items():
            path = out_dir / FIGURES_DIR / f"report_{name}.png"
            path.write_bytes(png)
            figure_paths.append(path)
    logger.info("report written to %s", html_path)
    return ReportPaths(out_dir=out_dir, html=html_path, json=json_path, figures=tuple(figure_paths))
