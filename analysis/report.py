"""The hinge-axis report: one trial's estimate, verdict, information, landscape and sensitivity.

:func:`build_report` runs every analysis on one trial and keeps the results and the figures in a
:class:`Report`; :func:`write_report` writes it as ``report.html`` (self-contained: the figures are
embedded as base64 PNG data URIs, the style sheet is inline, nothing is fetched) and ``report.json``
(the same numbers: the ``to_dict()`` of every result). The HTML is rendered from the very dictionary
that is written as JSON (:mod:`analysis.report_html`), so the two cannot disagree. See ``docs/report.md``.

This module writes the files and re-exports the parts: :mod:`analysis.report_build` (building),
:mod:`analysis.report_result` (:class:`Report`, its JSON), :mod:`analysis.report_truth` and
:mod:`analysis.report_constraints` (two of its results).
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from analysis.report_build import DEFAULT_N_BOOTSTRAP as DEFAULT_N_BOOTSTRAP
from analysis.report_build import _check_flag, build_report
from analysis.report_constraints import ReportResiduals, report_residuals
from analysis.report_html import render_html
from analysis.report_result import REPORT_FORMAT, REPORT_VERSION, Report, ReportPaths
from analysis.report_truth import TruthErrors, truth_errors
from estimation import AxisEstimate, HingeAxisProblem, Trial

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

#: File names inside the report directory.
HTML_NAME = "report.html"
JSON_NAME = "report.json"
FIGURES_DIR = "figures"

#: Every figure the report can hold, in order (``landscape`` is left out when it is skipped).
FIGURE_IDS = ("signals", "information", "landscape", "residuals")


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
