"""The paper's error landscape over a grid of candidate axes (docs/theory.md section 5, its Figures 3-5).

:func:`error_landscape` evaluates the normalised error ``e(j1, j2)`` of the two kinematic constraints
(docs/theory.md section 2) on a regular grid of the four spherical angles of ``j1`` (a hemisphere) and
``j2`` (the full sphere), reduces it to ``e_min(t2, p2) = min over (t1, p1) of e`` and reads the
reduced map the way the paper does: flat (not identifiable), two minima a half turn apart in ``p2``
(unique up to sign pairing) or one distinct minimum (unique).

Formulas (docs/theory.md section 5), with ``j = [cos t, sin t sin p, sin t cos p]``::

    h1(t_k) = |w1(t_k) x j1| - |w2(t_k) x j2|                    gyroscope, rad/s
    h2(t_k) = j1' a1(t_k) - j2' a2(t_k)                          accelerometer, m/s^2
    e~(j1, j2) = sum_k ( |h1(t_k)| / H1 + |h2(t_k)| / H2 )
    e = e~ / max_grid e~                                         in [0, 1]
    e_min(t2, p2) = min over (t1, p1) of e

**Normalisation** (the choice this module makes, see ``docs/landscape.md``): ``H1`` and ``H2`` are
the maxima of ``|h1|`` and ``|h2|`` over the samples *and* over the whole grid of axis pairs, so they
are two constants per trial. The paper writes ``max_k |h1|``, which could also be read per axis pair;
that reading makes ``e~`` invariant to the size of the residuals (a pair whose residuals are pure
noise scores the same as a pair whose residuals are large but equally spread), destroys the minimum
at the true axis and, in our simulations, puts the global minimum of the paper's sequential
experiment a median 72 deg from the truth (10 seeds). With global constants the two normalisations
only balance the units (rad/s against m/s^2); the overall scale cancels in ``e = e~ / max e~``.

**Reading the map** (thresholds are the constants of :mod:`analysis.landscape_thresholds`, importable
from here too; ``docs/landscape.md`` explains how they were set): local minima of ``e_min`` on the
sphere of ``j2`` with enough prominence and a value close to the global minimum, after merging the
copies the hemisphere's rim creates, are the ``minima``; a small area-weighted lower quantile of
``e_min`` above its minimum means ``flat``.
The thresholds were calibrated for grids of 5 to 20 deg.
"""

from __future__ import annotations

import logging
import math
import numbers
import time
from typing import Any

import numpy as np

from analysis.landscape_grid import _cell_areas, _Grid, _grid_error
from analysis.landscape_reading import (
    _distinct_minima,
    _is_sign_pair,
    _MinimumFactory,
    _weighted_quantile,
    axis_pair_distance_deg,
)
from analysis.landscape_result import Landscape, LandscapeMinimum
from analysis.landscape_thresholds import (
    FLAT,
    FLAT_THRESHOLD_PER_DEG,
    FLATNESS_QUANTILE,
    MERGE_RADIUS_STEPS,
    MULTIPLE_MINIMA,
    SIGN_PAIRING,
    SINGLE_MINIMUM,
)
from analysis.landscape_thresholds import MAX_LEVEL_FRACTION as MAX_LEVEL_FRACTION
from analysis.landscape_thresholds import MIN_PROMINENCE_FRACTION as MIN_PROMINENCE_FRACTION
from analysis.landscape_thresholds import NEIGHBOUR_RADIUS_STEPS as NEIGHBOUR_RADIUS_STEPS
from estimation.exceptions import OptionsError
from estimation.geometry import spherical_to_unit, unit_to_spherical
from estimation.residuals import acc_residual, gyro_residual_norm
from estimation.trial import Trial

__all__ = [
    "FLAT",
    "MULTIPLE_MINIMA",
    "SIGN_PAIRING",
    "SINGLE_MINIMUM",
    "Landscape",
    "LandscapeMinimum",
    "axis_pair_distance_deg",
    "error_landscape",
]

logger = logging.getLogger(__name__)

#: Largest grid (number of axis pairs) accepted; bounds the memory to a few hundred MB.
MAX_AXIS_PAIRS = 10_000_000


# ------------------------------------------------------------------------------------------------
# validation


def _check_grid_deg(grid_deg: Any) -> int:
    """Return the number of ``theta`` values, ``180 / grid_deg``; raise OptionsError otherwise."""
    if (
        isinstance(grid_deg, bool)
        or not isinstance(grid_deg, numbers.Real)
        or not math.isfinite(grid_deg)
        or not 0.0 < grid_deg <= 90.0
    ):
        raise OptionsError(f"grid_deg must be a number in (0, 90] deg; got {grid_deg!r}")
    n = round(180.0 / float(grid_deg))
    if abs(n * float(grid_deg) - 180.0) > 1e-9:
        raise OptionsError(f"grid_deg must divide 180 deg evenly (e.g. 5, 10, 15, 45); got {grid_deg!r}")
    pairs = n * n * n * (2 * n)
    if pairs > MAX_AXIS_PAIRS:
        raise OptionsError(
            f"grid_deg={grid_deg!r} gives {pairs} axis pairs, more than the limit {MAX_AXIS_PAIRS}; "
            "use a coarser grid"
        )
    return n


def _check_decimate(decimate: Any, n_rows: int) -> int:
    if isinstance(decimate, bool) or not isinstance(decimate, numbers.Integral) or decimate < 1:
        raise OptionsError(f"decimate must be a positive integer; got {decimate!r}")
    decimate = int(decimate)
    kept = -(-n_rows // decimate)
    if kept < 2:
        raise OptionsError(
            f"decimate={decimate} keeps {kept} of the trial's {n_rows} samples; need at least 2"
        )
    return decimate


def _check_axis(name: str, value: Any) -> np.ndarray:
    try:
        v = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise OptionsError(f"{name} must be a (3,) axis; got {value!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise OptionsError(f"{name} must be a finite (3,) axis; got shape {v.shape}: {value!r}")
    norm = float(np.linalg.norm(v))
    if norm == 0.0:
        raise OptionsError(f"{name} must be non-zero; got {value!r}")
    return v / norm


def _in_grid_hemisphere(j: np.ndarray) -> bool:
    """Whether ``j`` has ``theta in [0, pi)`` and ``phi in [0, pi)`` (the grid's half of the sphere)."""
    theta, phi = unit_to_spherical(j)
    return theta < math.pi and phi < math.pi


def error_landscape(
    trial: Trial,
    grid_deg: float = 10,
    decimate: int = 10,
    j1: np.ndarray | None = None,
    j2: np.ndarray | None = None,
) -> Landscape:
    """Compute the paper's error landscape of a trial (docs/theory.md section 5).

    Parameters
    ----------
    trial : Trial
        The two IMUs' data (rad/s, m/s^2), used as given: crop it and remove the gyroscope biases
        beforehand (e.g. with :func:`analysis.debiased.debiased_gyros` and an estimate, as
        :func:`analysis.build_report` does). The paper's map has no bias term: a fixed joint with the
        0.01-0.02 rad/s biases of a typical MEMS gyroscope left in can read as a single minimum (2 of 8
        simulated seeds did; all 8 read flat once de-biased).
    grid_deg : float, default 10
        Grid step of all four spherical angles in deg; must divide 180. The paper's 10 deg gives
        18 x 18 x 18 x 36 = 209,952 axis pairs.
    decimate : int, default 10
        Use every ``decimate``-th sample (starting with the first), as the paper does at 100 Hz.
    j1, j2 : array_like, shape (3,), optional
        The true axes (in the frames of IMU 1 and IMU 2, matching signs), for ``e_true``,
        ``truth_offset_deg`` and the figure. Give both or neither.

    Returns
    -------
    Landscape
        The 4D ``e``, the reduced ``e_min(theta2, phi2)``, its minima, flatness and a verdict hint.

    Raises
    ------
    TypeError
        If ``trial`` is not a :class:`estimation.Trial`.
    OptionsError
        If ``grid_deg`` does not divide 180 (or the grid is too large), ``decimate`` is not a
        positive integer or leaves fewer than two samples, or ``j1``/``j2`` are not non-zero finite
        (3,) vectors or only one of them is given.

    Notes
    -----
    With ``n_a`` grid axes for ``j1``, ``n_b`` for ``j2`` and ``N`` samples, ``G1[a, k] = |w1_k x j1_a|``
    and ``A1[a, k] = j1_a' a1_k`` (likewise ``G2``, ``A2``) are small matrices; then
    ``sum_k |h1| = sum_k |G1[a, k] - G2[b, k]|`` and ``sum_k |h2|`` are L1 distances between their rows,
    computed in float64 by :func:`scipy.spatial.distance.cdist`. ``H1 = max_{k,a,b} |G1[a, k] - G2[b, k]|``
    is ``max_k max(max_a G1 - min_b G2, max_b G2 - min_a G1)``, likewise ``H2``. A residual type with
    ``H = 0`` (no rotation at all) carries no information and is left out.

    The minima are read on the sphere of ``j2`` (see :func:`_distinct_minima`): grid cells with the
    same direction (the ``theta2 = 0`` row) are one node, and cells are neighbours when their
    directions are within ``NEIGHBOUR_RADIUS_STEPS`` grid steps, which makes ``phi2`` periodic and
    handles the poles. Local minima need a prominence of ``MIN_PROMINENCE_FRACTION`` of the range of
    ``e_min`` and a value within ``MAX_LEVEL_FRACTION`` of the range of the global minimum. Since
    ``j1`` covers only a hemisphere, an axis pair near its rim appears twice, as ``(j1, j2)`` and
    ``(-j1, -j2)``, and the rim can cut a slope into a spurious minimum; such copies are merged
    (within ``MERGE_RADIUS_STEPS`` grid steps up to the global sign) or dropped. Two remaining
    minima with the same ``j1`` and antipodal ``j2`` (``-j2`` has the angles
    ``(pi - theta2, phi2 + pi)``, a half turn away in ``phi2``) are the sign pairing
    ``(j1, j2)``, ``(j1, -j2)`` of docs/theory.md, R4.

    Examples
    --------
    >>> from design.simulator import simulate_named
    >>> sim = simulate_named("horizontal_plane_sequential", seed=1)
    >>> land = error_landscape(sim.trial, j1=sim.truth.j1, j2=sim.truth.j2)
    >>> land.verdict_hint
    'single minimum'
    """
    start = time.perf_counter()
    if not isinstance(trial, Trial):
        raise TypeError(f"trial must be an estimation.Trial; got {type(trial).__name__}")
    n_theta = _check_grid_deg(grid_deg)
    decimate = _check_decimate(decimate, trial.gyr1.shape[0])
    if (j1 is None) != (j2 is None):
        missing = "j2" if j2 is None else "j1"
        raise OptionsError(f"give both true axes j1 and j2 or neither; {missing} is missing")
    true_j1 = true_j2 = None
    if j1 is not None:
        true_j1, true_j2 = _check_axis("j1", j1), _check_axis("j2", j2)
        if not _in_grid_hemisphere(true_j1):
            true_j1, true_j2 = -true_j1, -true_j2

    step = math.pi / n_theta
    theta = np.arange(n_theta) * step
    phi1 = np.arange(n_theta) * step
    phi2 = np.arange(2 * n_theta) * step
    grid = _Grid(
        n_theta=n_theta,
        step=step,
        theta=theta,
        phi1=phi1,
        phi2=phi2,
        axes1=spherical_to_unit(theta[:, None], phi1[None, :]).reshape(-1, 3),
        axes2=spherical_to_unit(theta[:, None], phi2[None, :]).reshape(-1, 3),
    )
    w1, w2 = trial.gyr1[::decimate], trial.gyr2[::decimate]
    a1, a2 = trial.acc1[::decimate], trial.acc2[::decimate]
    e, h1_scale, h2_scale, e_tilde_max = _grid_error(grid, w1, w2, a1, a2)
    minimum = _MinimumFactory(grid, e)
    e_min_flat = minimum.e_min
    value_range = float(e_min_flat.max() - e_min_flat.min())
    global_min = minimum(int(np.argmin(e_min_flat)), value_range)
    areas = _cell_areas(theta, grid.n_phi2, step).ravel()
    flatness = _weighted_quantile(e_min_flat, areas, FLATNESS_QUANTILE) - float(e_min_flat.min())
    flat_threshold = FLAT_THRESHOLD_PER_DEG * float(grid_deg)
    minima = _distinct_minima(grid, e, minimum)
    if flatness < flat_threshold or not minima:
        verdict, minima = FLAT, ()
    elif len(minima) == 1:
        verdict = SINGLE_MINIMUM
    elif len(minima) == 2 and _is_sign_pair(minima[0], minima[1], MERGE_RADIUS_STEPS * math.degrees(step)):
        verdict = SIGN_PAIRING
    else:
        verdict = MULTIPLE_MINIMA

    e_true = truth_offset = None
    if true_j1 is not None and true_j2 is not None:
        e_true_tilde = 0.0
        if h1_scale > 0.0:
            e_true_tilde += float(np.sum(np.abs(gyro_residual_norm(w1, w2, true_j1, true_j2)))) / h1_scale
        if h2_scale > 0.0:
            e_true_tilde += float(np.sum(np.abs(acc_residual(a1, a2, true_j1, true_j2)))) / h2_scale
        e_true = e_true_tilde / e_tilde_max if e_tilde_max > 0.0 else e_true_tilde
        truth_offset = axis_pair_distance_deg(true_j1, true_j2, global_min.j1, global_min.j2)

    elapsed = time.perf_counter() - start
    logger.debug(
        "error landscape: %d axis pairs x %d samples in %.3f s; verdict %r",
        e.size,
        w1.shape[0],
        elapsed,
        verdict,
    )
    arg = minimum.argmin
    return Landscape(
        theta1_rad=theta.copy(),
        phi1_rad=phi1,
        theta2_rad=theta.copy(),
        phi2_rad=phi2,
        e=e.reshape(n_theta, n_theta, n_theta, grid.n_phi2),
        e_min=e_min_flat.reshape(n_theta, grid.n_phi2),
        argmin_theta1_rad=theta[arg // n_theta].reshape(n_theta, grid.n_phi2),
        argmin_phi1_rad=phi1[arg % n_theta].reshape(n_theta, grid.n_phi2),
        global_min=global_min,
        minima=minima,
        flatness=float(flatness),
        flat_threshold=flat_threshold,
        verdict_hint=verdict,
        grid_deg=float(grid_deg),
        decimate=decimate,
        n_samples=int(w1.shape[0]),
        gyro_scale_rad_s=h1_scale,
        acc_scale_m_s2=h2_scale,
        e_tilde_max=e_tilde_max,
        true_j1=true_j1,
        true_j2=true_j2,
        e_true=e_true,
        truth_offset_deg=truth_offset,
        elapsed_s=elapsed,
    )
