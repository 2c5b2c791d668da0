"""Plot of the reduced error landscape ``e_min(theta2, phi2)``, like the paper's Figures 3-5.

Computing lives in :mod:`analysis.landscape`; this module only draws. Matplotlib is imported inside
the function, so importing :mod:`analysis` never needs a display (docs/theory.md section 5).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from analysis.landscape import Landscape
from estimation.geometry import unit_to_spherical

__all__ = ["PHI2_DISPLAY_START_RAD", "LandscapeArtists", "display_phi2", "plot_landscape"]

#: Left edge of the displayed ``phi2`` range, rad: the paper shows ``phi2`` on [-pi/4, 7 pi/4).
PHI2_DISPLAY_START_RAD = -math.pi / 4.0


def display_phi2(phi2_rad: np.ndarray | float) -> np.ndarray | float:
    """Map ``phi2`` (rad, any value) to the displayed range [-pi/4, 7 pi/4) (periodic shift).

    Parameters
    ----------
    phi2_rad : float or ndarray
        Azimuth of ``j2`` in rad.

    Returns
    -------
    float or ndarray
        The same azimuth in [-pi/4, 7 pi/4), rad.
    """
    shifted = np.mod(np.asarray(phi2_rad, dtype=np.float64) - PHI2_DISPLAY_START_RAD, 2.0 * math.pi)
    out = shifted + PHI2_DISPLAY_START_RAD
    return float(out) if np.ndim(out) == 0 else out


@dataclasses.dataclass(frozen=True, eq=False)
class LandscapeArtists:
    """What :func:`plot_landscape` drew.

    Attributes
    ----------
    ax : matplotlib.axes.Axes
        The axes drawn into.
    mesh : matplotlib.collections.QuadMesh
        The colour map of ``e_min`` (pass it to ``fig.colorbar`` for a shared colour bar).
    colorbar : matplotlib.colorbar.Colorbar or None
        The colour bar, or None when ``colorbar=False``.
    minima : tuple of matplotlib.lines.Line2D
        Markers of the distinct minima (open circles) and of the global minimum (cross).
    truth : tuple of matplotlib.lines.Line2D
        Dashed lines through the true ``j2`` and through ``-j2``; empty without a truth.
    legend : matplotlib.legend.Legend or None
        The legend, or None when there is nothing to label or ``legend=False``.
    """

    ax: Any
    mesh: Any
    colorbar: Any | None
    minima: tuple[Any, ...]
    truth: tuple[Any, ...]
    legend: Any | None


def plot_landscape(
    landscape: Landscape,
    ax: Any | None = None,
    true_j2: np.ndarray | None = None,
    title: str | None = None,
    *,
    vmin: float | None = None,
    vmax: float | None = None,
    colorbar: bool = True,
    legend: bool = True,
    cmap: str = "viridis",
) -> LandscapeArtists:
    """Draw ``e_min(theta2, phi2)`` with its minima and the true axis (the paper's Figures 3-5).

    Parameters
    ----------
    landscape : Landscape
        From :func:`analysis.landscape.error_landscape`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure when omitted.
    true_j2 : array_like, shape (3,), optional
        The true ``j2`` (frame of IMU 2) to mark; defaults to ``landscape.true_j2``, which is
        already the sign that pairs with a ``j1`` in the grid's hemisphere. Both ``j2`` (dashed
        white lines, "true j2") and ``-j2`` (dashed grey lines, "-j2: sign-flipped pairing") are
        drawn, since the map covers the whole sphere of ``j2``.
    title : str, optional
        Axes title.
    vmin, vmax : float, optional
        Colour range (dimensionless); give the same values to several panels for a shared scale.
    colorbar : bool, default True
        Add a colour bar labelled with the quantity.
    legend : bool, default True
        Add a legend for the markers and lines.
    cmap : str, default "viridis"
        Matplotlib colour map name.

    Returns
    -------
    LandscapeArtists
        The axes, mesh, colour bar, minimum markers, truth lines and legend.

    Raises
    ------
    TypeError
        If ``landscape`` is not a :class:`Landscape`.

    Notes
    -----
    ``phi2`` is shown on [-pi/4, 7 pi/4) in deg (x axis) and ``theta2`` on [0, pi) in deg (y axis);
    each grid value is the centre of its cell. ``-j2`` sits at ``(180 deg - theta2, phi2 + 180 deg)``.
    """
    import matplotlib.pyplot as plt

    if not isinstance(landscape, Landscape):
        raise TypeError(f"landscape must be an analysis.Landscape; got {type(landscape).__name__}")
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 3.6))

    phi_disp = np.asarray(display_phi2(landscape.phi2_rad))
    order = np.argsort(phi_disp)
    x_deg = np.degrees(phi_disp[order])
    y_deg = np.degrees(landscape.theta2_rad)
    values = landscape.e_min[:, order]
    mesh = ax.pcolormesh(x_deg, y_deg, values, shading="nearest", cmap=cmap, vmin=vmin, vmax=vmax)
    half = landscape.grid_deg / 2.0
    start = math.degrees(PHI2_DISPLAY_START_RAD)
    ax.set_xlim(start, start + 360.0)
    ax.set_ylim(-half, 180.0 - half)
    ax.set_xticks(np.arange(-45.0, 316.0, 45.0))
    ax.set_yticks(np.arange(0.0, 181.0, 45.0))
    ax.set_xlabel("phi2 (deg)")
    ax.set_ylabel("theta2 (deg)")
    if title is not None:
        ax.set_title(title)

    bar = None
    if colorbar:
        bar = ax.figure.colorbar(mesh, ax=ax)
        bar.set_label("reduced error e_min (dimensionless)")

    markers = []
    for k, m in enumerate(landscape.minima):
        (line,) = ax.plot(
            math.degrees(display_phi2(m.phi2_rad)),
            math.degrees(m.theta2_rad),
            "o",
            markersize=9,
            markerfacecolor="none",
            markeredgecolor="tab:red",
            markeredgewidth=1.5,
            label="distinct minima" if k == 0 else None,
        )
        markers.append(line)
    g = landscape.global_min
    (line,) = ax.plot(
        math.degrees(display_phi2(g.phi2_rad)),
        math.degrees(g.theta2_rad),
        "x",
        color="tab:red",
        markersize=6,
        label="global minimum",
    )
    markers.append(line)

    truth_lines = []
    j2 = landscape.true_j2 if true_j2 is None else np.asarray(true_j2, dtype=np.float64)
    if j2 is not None:
        for vector, colour, label in ((j2, "white", "true j2"), (-j2, "0.6", "-j2: sign-flipped pairing")):
            theta, phi = unit_to_spherical(vector)
            x, y = math.degrees(display_phi2(phi)), math.degrees(theta)
            truth_lines.append(ax.axvline(x, color=colour, linestyle="--", linewidth=1.0, label=label))
            truth_lines.append(ax.axhline(y, color=colour, linestyle="--", linewidth=1.0))

    leg = None
    if legend:
        leg = ax.legend(
            loc="upper right", fontsize="x-small", facecolor="0.25", labelcolor="white", framealpha=0.85
        )
    return LandscapeArtists(
        ax=ax, mesh=mesh, colorbar=bar, minima=tuple(markers), truth=tuple(truth_lines), legend=leg
    )
