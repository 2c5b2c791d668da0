"""The report itself (:class:`Report`), its strict-JSON content and its files (:class:`ReportPaths`).

Split from :mod:`analysis.report`, which builds and writes it; import them from there.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from analysis.debiased import debiased_gyros
from analysis.fisher import FisherReport
from analysis.identifiability_findings import IdentifiabilityReport
from analysis.landscape import Landscape
from analysis.report_constraints import ReportResiduals
from analysis.report_html import render_html
from analysis.report_plots import rest_runs
from analysis.report_truth import TruthErrors
from estimation import AxisEstimate, Trial

#: ``report.json["report"]["format"]`` and its version (raised when the layout changes).
REPORT_FORMAT = "hingeaxis-report"
REPORT_VERSION = 1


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
        The :func:`analysis.sensitivity` report; None when skipped or unavailable.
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
        gyr1, gyr2 = debiased_gyros(trial, self.estimate)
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
