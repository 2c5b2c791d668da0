"""Figures of the hinge-axis report: signals, rest phases, residuals and information over time.

Plotting is separate from computing: every ``plot_*`` function takes the numbers to draw and an
optional ``ax`` (a new figure is made when it is None), imports matplotlib inside the function and
returns the artists it drew. The ``*_figure`` functions compose the report's multi-panel figures and
return a :class:`matplotlib.figure.Figure`. Nothing here touches pyplot or the global rcParams: figures
are created with :class:`matplotlib.figure.Figure` (rendered by Agg) and :func:`report_style` sets the
report's fonts only inside a ``with`` block.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from analysis.fisher import FisherReport
    from analysis.landscape import Landscape
    from estimation import Trial

__all__ = [
    "REPORT_RC",
    "figure_png",
    "information_figure",
    "landscape_figure",
    "plot_acc_residual",
    "plot_gyro_residual",
    "plot_information",
    "plot_rest_phases",
    "plot_signal",
    "report_style",
    "residuals_figure",
    "rest_runs",
    "signals_figure",
]

#: Matplotlib settings of the report's figures (readable at print size), applied by :func:`report_style`.
REPORT_RC: dict[str, Any] = {
    "font.size": 10.0,
    "axes.titlesize": 11.0,
    "axes.labelsize": 10.0,
    "xtick.labelsize": 9.0,
    "ytick.labelsize": 9.0,
    "legend.fontsize": 8.5,
    "legend.framealpha": 0.9,
    "lines.linewidth": 1.0,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "grid.linewidth": 0.6,
    "figure.dpi": 100.0,
    "savefig.dpi": 130.0,
}

#: Colours of the x, y, z components.
AXIS_COLOURS = ("tab:red", "tab:green", "tab:blue")

#: Shading of the rest phases.
REST_COLOUR = "0.82"

_SIGNAL_LABELS = {
    "gyr1": ("IMU 1 gyroscope", "angular rate (rad/s)"),
    "gyr2": ("IMU 2 gyroscope", "angular rate (rad/s)"),
    "acc1": ("IMU 1 accelerometer", "specific force (m/s$^2$)"),
    "acc2": ("IMU 2 accelerometer", "specific force (m/s$^2$)"),
}


@contextlib.contextmanager
def report_style() -> Iterator[None]:
    """Apply :data:`REPORT_RC` inside a ``with`` block; the global rcParams are restored afterwards."""
    import matplotlib

    with matplotlib.rc_context(REPORT_RC):
        yield


def _new_axes(ax: Axes | None, figsize: tuple[float, float]) -> Axes:
    """``ax`` itself, or the axes of a new Agg-rendered figure of ``figsize`` inches."""
    if ax is not None:
        return ax
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained").add_subplot()


def figure_png(figure: Figure, dpi: float | None = None) -> bytes:
    """Render a figure to PNG bytes (Agg; no metadata, so equal figures give equal bytes).

    Parameters
    ----------
    figure : matplotlib.figure.Figure
    dpi : float, optional
        Resolution, dots per inch; ``savefig.dpi`` of :data:`REPORT_RC` when omitted.
    """
    buffer = io.BytesIO()
    dpi = REPORT_RC["savefig.dpi"] if dpi is None else dpi
    figure.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
    return buffer.getvalue()


def rest_runs(rest_mask: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous runs of True in a boolean mask, as ``(start, stop)`` sample indices (stop exclusive)."""
    mask = np.asarray(rest_mask, dtype=bool).astype(np.int8)
    edges = np.diff(np.concatenate([[0], mask, [0]]))
    return [
        (int(a), int(b)) for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True)
    ]


def plot_rest_phases(
    time_s: np.ndarray,
    rest_mask: np.ndarray,
    ax: Axes | None = None,
    *,
    label: str | None = "rest (detected)",
) -> list:
    """Shade the rest phases of a trial.

    Parameters
    ----------
    time_s : ndarray, shape (N,)
        Sample times, s (as plotted on the x axis).
    rest_mask : ndarray of bool, shape (N,)
        True where both sensors are at rest (:func:`estimation.preprocessing.detect_rest`).
    ax : matplotlib.axes.Axes, optional
    label : str or None
        Legend entry of the first shaded span (the others are unlabelled).

    Returns
    -------
    list of matplotlib.patches.Polygon
        One span per rest phase.
    """
    ax = _new_axes(ax, (8.0, 2.5))
    time_s = np.asarray(time_s, dtype=np.float64)
    spans = []
    for k, (start, stop) in enumerate(rest_runs(rest_mask)):
        spans.append(
            ax.axvspan(
                time_s[start],
                time_s[stop - 1],
                color=REST_COLOUR,
                alpha=0.6,
                lw=0,
                zorder=0,
                label=label if k == 0 else None,
            )
        )
    return spans


def plot_signal(
    time_s: np.ndarray,
    values: np.ndarray,
    ax: Axes | None = None,
    *,
    ylabel: str,
    title: str | None = None,
    rest_mask: np.ndarray | None = None,
    components: Sequence[str] = ("x", "y", "z"),
) -> list:
    """Plot the three components of one sensor signal over time, rest phases shaded.

    Parameters
    ----------
    time_s : ndarray, shape (N,)
        Sample times, s.
    values : ndarray, shape (N, 3)
        The signal in its sensor frame (rad/s or m/s^2; the unit belongs in ``ylabel``).
    ax : matplotlib.axes.Axes, optional
    ylabel : str
        y-axis label with unit.
    title : str, optional
    rest_mask : ndarray of bool, shape (N,), optional
        Rest phases to shade.
    components : sequence of 3 str
        Legend entries of the columns.

    Returns
    -------
    list
        The three lines, then the rest spans.
    """
    ax = _new_axes(ax, (8.0, 2.5))
    values = np.asarray(values, dtype=np.float64)
    lines = [ax.plot(time_s, values[:, k], color=AXIS_COLOURS[k], label=components[k])[0] for k in range(3)]
    spans = [] if rest_mask is None else plot_rest_phases(time_s, rest_mask, ax)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.set_xlim(float(time_s[0]), float(time_s[-1]))
    return lines + spans


def signals_figure(trial: Trial, rest_mask: np.ndarray | None = None) -> Figure:
    """The four signals of a trial (gyroscopes on top, accelerometers below), rest phases shaded.

    Parameters
    ----------
    trial : Trial
    rest_mask : ndarray of bool, shape (N,), optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10.0, 5.6), layout="constrained")
    axes = figure.subplots(2, 2, sharex=True)
    time_s = trial.time_s - trial.time_s[0]
    for ax, name in zip(axes.ravel(), ("gyr1", "gyr2", "acc1", "acc2"), strict=True):
        title, ylabel = _SIGNAL_LABELS[name]
        plot_signal(time_s, getattr(trial, name), ax, ylabel=ylabel, title=title, rest_mask=rest_mask)
        if name.startswith("gyr"):
            ax.set_xlabel("")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="outside upper center", ncol=len(handles), frameon=False)
    return figure


def _plot_residual(
    time_s: np.ndarray,
    residual: np.ndarray,
    ax: Axes | None,
    *,
    colour: str,
    label: str,
    ylabel: str,
    unit: str,
    raw: np.ndarray | None,
    raw_time_s: np.ndarray | None,
    lowpass_hz: float | None,
    rest_mask: np.ndarray | None,
) -> list:
    ax = _new_axes(ax, (8.0, 2.5))
    residual = np.asarray(residual, dtype=np.float64)
    rms = float(np.sqrt(np.mean(residual**2)))
    fitted = "as fitted" if lowpass_hz is None else f"as fitted, low-pass {lowpass_hz:.3g} Hz"
    artists = [ax.plot(time_s, residual, color=colour, label=f"{label} ({fitted}; RMS {rms:.3g} {unit})")[0]]
    if raw is not None:
        raw_rms = float(np.sqrt(np.mean(np.asarray(raw) ** 2)))
        raw_time_s = time_s if raw_time_s is None else raw_time_s
        label_raw = f"unfiltered (RMS {raw_rms:.3g} {unit})"
        artists.append(ax.plot(raw_time_s, raw, color="0.6", lw=0.6, zorder=1, label=label_raw)[0])
    full_time_s = time_s if raw_time_s is None else raw_time_s
    artists.append(ax.axhline(0.0, color="k", lw=0.6))
    if rest_mask is not None:
        artists.extend(plot_rest_phases(full_time_s, rest_mask, ax))
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.set_xlim(float(full_time_s[0]), float(full_time_s[-1]))
    return artists


def plot_gyro_residual(
    time_s: np.ndarray,
    residual_rad_s: np.ndarray,
    ax: Axes | None = None,
    *,
    unfiltered_rad_s: np.ndarray | None = None,
    unfiltered_time_s: np.ndarray | None = None,
    lowpass_hz: float | None = None,
    rest_mask: np.ndarray | None = None,
) -> list:
    """Plot the gyroscope residual ``|w1 x j1| - |w2 x j2|`` over time.

    Parameters
    ----------
    time_s : ndarray, shape (N,)
        Sample times, s.
    residual_rad_s : ndarray, shape (N,)
        The residual at the estimate on the signals the estimator fits, rad/s.
    ax : matplotlib.axes.Axes, optional
    unfiltered_rad_s : ndarray, shape (K,), optional
        The same on the unfiltered (bias-corrected) rates, drawn in grey behind it.
    unfiltered_time_s : ndarray, shape (K,), optional
        Times of ``unfiltered_rad_s`` when they differ from ``time_s`` (the estimator decimates after
        its low-pass), s.
    lowpass_hz : float, optional
        The estimator's low-pass cutoff, Hz (for the legend).
    rest_mask : ndarray of bool, optional
        Rest phases to shade, on the samples of ``unfiltered_time_s`` if given, else of ``time_s``.

    Returns
    -------
    list
        The residual line (its legend entry holds the RMS), the unfiltered line (if given), the zero
        line, the rest spans.
    """
    return _plot_residual(
        time_s,
        residual_rad_s,
        ax,
        colour="tab:purple",
        label=r"$|\omega_1 \times j_1| - |\omega_2 \times j_2|$",
        ylabel="gyroscope residual (rad/s)",
        unit="rad/s",
        raw=unfiltered_rad_s,
        raw_time_s=unfiltered_time_s,
        lowpass_hz=lowpass_hz,
        rest_mask=rest_mask,
    )


def plot_acc_residual(
    time_s: np.ndarray,
    residual_m_s2: np.ndarray,
    ax: Axes | None = None,
    *,
    offset_m_s2: float | None = None,
    unfiltered_m_s2: np.ndarray | None = None,
    unfiltered_time_s: np.ndarray | None = None,
    lowpass_hz: float | None = None,
    rest_mask: np.ndarray | None = None,
) -> list:
    """Plot the accelerometer residual ``j1'a1 - j2'a2`` over time.

    Parameters
    ----------
    time_s : ndarray, shape (N,)
        Sample times, s.
    residual_m_s2 : ndarray, shape (N,)
        The residual at the estimate on the signals the estimator fits, m/s^2 (before removing the
        estimator's constant offset).
    ax : matplotlib.axes.Axes, optional
    offset_m_s2 : float, optional
        The constant offset the estimator absorbed (projected accelerometer biases), m/s^2; drawn
        as a dashed line.
    unfiltered_m_s2 : ndarray, shape (K,), optional
        The same on the unfiltered specific forces, drawn in grey behind it.
    unfiltered_time_s : ndarray, shape (K,), optional
        Times of ``unfiltered_m_s2`` when they differ from ``time_s``, s.
    lowpass_hz : float, optional
        The estimator's low-pass cutoff, Hz (for the legend).
    rest_mask : ndarray of bool, optional
        Rest phases to shade, on the samples of ``unfiltered_time_s`` if given, else of ``time_s``.

    Returns
    -------
    list
        The residual line, the unfiltered line (if given), the offset line (if given), the zero line,
        the rest spans.
    """
    ax = _new_axes(ax, (8.0, 2.5))
    artists = _plot_residual(
        time_s,
        residual_m_s2,
        ax,
        colour="tab:orange",
        label=r"$j_1^\top a_1 - j_2^\top a_2$",
        ylabel=r"accelerometer residual (m/s$^2$)",
        unit="m/s$^2$",
        raw=unfiltered_m_s2,
        raw_time_s=unfiltered_time_s,
        lowpass_hz=lowpass_hz,
        rest_mask=rest_mask,
    )
    if offset_m_s2 is not None:
        line = ax.axhline(
            offset_m_s2, color="k", ls="--", lw=0.9, label=f"estimated offset {offset_m_s2:.3g} m/s$^2$"
        )
        artists.insert(1 if unfiltered_m_s2 is None else 2, line)
    return artists


def residuals_figure(
    time_s: np.ndarray,
    gyro_rad_s: np.ndarray,
    acc_m_s2: np.ndarray,
    *,
    offset_m_s2: float | None = None,
    rest_mask: np.ndarray | None = None,
    gyro_raw_rad_s: np.ndarray | None = None,
    acc_raw_m_s2: np.ndarray | None = None,
    raw_time_s: np.ndarray | None = None,
    lowpass_hz: float | None = None,
) -> Figure:
    """Both residuals over time, one panel each (shared time axis).

    Parameters
    ----------
    time_s : ndarray, shape (M,)
        Times of the fitted samples, s.
    gyro_rad_s, acc_m_s2 : ndarray, shape (M,)
        Gyroscope residual (rad/s) and accelerometer residual (m/s^2) at the estimate, as fitted.
    offset_m_s2 : float, optional
        The accelerometer offset absorbed by the estimator, m/s^2.
    rest_mask : ndarray of bool, optional
        Rest phases, on the samples of ``raw_time_s`` if given, else of ``time_s``.
    gyro_raw_rad_s, acc_raw_m_s2 : ndarray, shape (N,), optional
        The residuals on the unfiltered signals (grey).
    raw_time_s : ndarray, shape (N,), optional
        Times of the unfiltered residuals, s (``time_s`` when omitted).
    lowpass_hz : float, optional
        The estimator's low-pass cutoff, Hz.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10.0, 5.6), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    plot_gyro_residual(
        time_s, gyro_rad_s, top, unfiltered_rad_s=gyro_raw_rad_s, unfiltered_time_s=raw_time_s,
        lowpass_hz=lowpass_hz, rest_mask=rest_mask,
    )  # fmt: skip
    top.set_xlabel("")
    plot_acc_residual(
        time_s, acc_m_s2, bottom, offset_m_s2=offset_m_s2, unfiltered_m_s2=acc_raw_m_s2,
        unfiltered_time_s=raw_time_s, lowpass_hz=lowpass_hz, rest_mask=rest_mask,
    )  # fmt: skip
    for ax in (top, bottom):
        ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, frameon=False, borderaxespad=0.2)
    return figure


def plot_information(
    report: FisherReport, ax: Axes | None = None, *, rest_mask: np.ndarray | None = None,
    time_s: np.ndarray | None = None,
) -> list:  # fmt: skip
    """Plot where the information came from: each window's share of the Fisher information.

    Bars show ``window_share`` (per cent of ``trace(F_w F^-1) / 4``, summing to 100 %); a line on a
    second y axis shows the cumulative share.

    Parameters
    ----------
    report : FisherReport
        From :func:`analysis.fisher_information`.
    ax : matplotlib.axes.Axes, optional
    rest_mask : ndarray of bool, shape (N,), optional
        Rest phases to shade (needs ``time_s``).
    time_s : ndarray, shape (N,), optional
        Sample times from the start of the trial, s.

    Returns
    -------
    list
        The bar container, the cumulative line (or a text saying the information is singular), the
        rest spans.
    """
    ax = _new_axes(ax, (10.0, 3.2))
    starts = np.asarray(report.window_start_s, dtype=np.float64)
    share = np.asarray(report.window_share, dtype=np.float64)
    width = float(report.window_s)
    end = float(starts[-1] + width) if time_s is None else float(time_s[-1])
    ends = np.minimum(starts + width, max(end, float(starts[-1])))
    artists: list = []
    if np.all(np.isfinite(share)):
        artists.append(
            ax.bar(starts, 100.0 * share, width=0.92 * (ends - starts), align="edge", color="tab:blue",
                   label=f"share of each {width:g} s window")
        )  # fmt: skip
        twin = ax.twinx()
        twin.grid(False)
        artists.append(
            twin.plot(np.concatenate([starts[:1], ends]), 100.0 * np.concatenate([[0.0], np.cumsum(share)]),
                      color="tab:red", marker=".", markersize=3, label="cumulative share")[0]
        )  # fmt: skip
        twin.set_ylabel("cumulative share (%)", color="tab:red")
        twin.set_ylim(0.0, 105.0)
        handles = [artists[0], artists[1]]
    else:
        artists.append(
            ax.text(0.5, 0.5, "the summed information is singular: no shares", transform=ax.transAxes,
                    ha="center", va="center")
        )  # fmt: skip
        handles = []
    if rest_mask is not None and time_s is not None:
        spans = plot_rest_phases(time_s, rest_mask, ax)
        artists.extend(spans)
        handles.extend(spans[:1])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("share of the information (%)")
    ax.set_xlim(float(starts[0]), end)
    if handles:
        ax.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=3, frameon=False,
                  borderaxespad=0.2)  # fmt: skip
    return artists


def information_figure(
    report: FisherReport, *, rest_mask: np.ndarray | None = None, time_s: np.ndarray | None = None
) -> Figure:
    """The information over time as a figure (see :func:`plot_information`)."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10.0, 3.4), layout="constrained")
    plot_information(report, figure.add_subplot(), rest_mask=rest_mask, time_s=time_s)
    return figure


def landscape_figure(
    landscape: Landscape,
    *,
    estimate_j1: np.ndarray | None = None,
    estimate_j2: np.ndarray | None = None,
    title: str | None = None,
) -> Figure:
    """The reduced error map ``e_min(theta2, phi2)`` (:func:`analysis.landscape_plot.plot_landscape`).

    Parameters
    ----------
    landscape : Landscape
        From :func:`analysis.landscape.error_landscape` (its truth, if any, is drawn as dashed lines).
    estimate_j1, estimate_j2 : ndarray, shape (3,), optional
        The estimated axes (frames of IMU 1 and IMU 2); ``j2`` is marked with a star, with the global
        sign chosen so that ``j1`` lies in the grid's hemisphere (as the map pairs them).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    import math

    from matplotlib.figure import Figure

    from analysis.landscape_plot import display_phi2, plot_landscape
    from estimation.geometry import unit_to_spherical

    figure = Figure(figsize=(7.5, 4.2), layout="constrained")
    artists = plot_landscape(landscape, figure.add_subplot(), title=title, legend=False)
    ax = artists.ax
    if estimate_j1 is not None and estimate_j2 is not None:
        theta1, phi1 = unit_to_spherical(np.asarray(estimate_j1, dtype=np.float64))
        sign = 1.0 if (theta1 < math.pi and phi1 < math.pi) else -1.0
        theta2, phi2 = unit_to_spherical(sign * np.asarray(estimate_j2, dtype=np.float64))
        ax.plot(
            math.degrees(display_phi2(phi2)), math.degrees(theta2), "*", markersize=11,
            markerfacecolor="gold", markeredgecolor="k", markeredgewidth=0.7, label="estimate j2",
        )  # fmt: skip
    ax.legend(loc="upper right", fontsize="x-small", facecolor="0.25", labelcolor="white", framealpha=0.85)
    return figure
