"""The paper's error landscape over a grid of candidate axes (THEORY.md section 5, its Figures 3-5).

:func:`error_landscape` evaluates the normalised error ``e(j1, j2)`` of the two kinematic constraints
(THEORY.md section 2) on a regular grid of the four spherical angles of ``j1`` (a hemisphere) and
``j2`` (the full sphere), reduces it to ``e_min(t2, p2) = min over (t1, p1) of e`` and reads the
reduced map the way the paper does: flat (not identifiable), two minima a half turn apart in ``p2``
(unique up to sign pairing) or one distinct minimum (unique).

Formulas (THEORY.md section 5), with ``j = [cos t, sin t sin p, sin t cos p]``::

    h1(t_k) = |w1(t_k) x j1| - |w2(t_k) x j2|                    gyroscope, rad/s
    h2(t_k) = j1' a1(t_k) - j2' a2(t_k)                          accelerometer, m/s^2
    e~(j1, j2) = sum_k ( |h1(t_k)| / H1 + |h2(t_k)| / H2 )
    e = e~ / max_grid e~                                         in [0, 1]
    e_min(t2, p2) = min over (t1, p1) of e

**Normalisation** (the choice this module makes, see ``docs/landscape.md``): ``H1`` and ``H2`` are
the maxima of ``|h1|`` and ``|h2|`` over the samples *and* over the whole grid of axis pairs, so they
are two constants per trial. THEORY writes ``max_k |h1|``, which could also be read per axis pair;
that reading makes ``e~`` invariant to the size of the residuals (a pair whose residuals are pure
noise scores the same as a pair whose residuals are large but equally spread), destroys the minimum
at the true axis and, in our simulations, puts the global minimum of the paper's sequential
experiment a median 72 deg from the truth (10 seeds). With global constants the two normalisations
only balance the units (rad/s against m/s^2); the overall scale cancels in ``e = e~ / max e~``.

**Reading the map** (thresholds are the module constants below; ``docs/landscape.md`` explains
how they were set): local minima of ``e_min`` on the sphere of ``j2`` with enough prominence and a
value close to the global minimum, after merging the copies the hemisphere's rim creates, are the
``minima``; a small area-weighted lower quantile of ``e_min`` above its minimum means ``flat``.
The thresholds were calibrated for grids of 5 to 20 deg.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import numbers
import time
from typing import Any

import numpy as np
from scipy.spatial.distance import cdist

from estimation.exceptions import OptionsError
from estimation.geometry import spherical_to_unit, unit_to_spherical, vector_angle_deg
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

#: ``verdict_hint``: no distinct minimum; every ``j2`` in a large region has a matching ``j1`` (R1).
FLAT = "flat"
#: ``verdict_hint``: two minima at ``j2`` and ``-j2`` with the same ``j1`` (R4: unique up to sign pairing).
SIGN_PAIRING = "two minima (sign pairing)"
#: ``verdict_hint``: one distinct minimum (unique).
SINGLE_MINIMUM = "single minimum"
#: ``verdict_hint``: two or more minima that are not a sign pair (an unusual map; inspect it).
MULTIPLE_MINIMA = "multiple minima"

#: Two ``j2`` grid cells are neighbours when their directions are at most this many grid steps apart.
NEIGHBOUR_RADIUS_STEPS = 1.5
#: A local minimum of ``e_min`` counts when its prominence is at least this fraction of the map's range.
MIN_PROMINENCE_FRACTION = 0.2
#: ... and its value is at most this fraction of the range above the global minimum.
MAX_LEVEL_FRACTION = 0.15
#: Minima whose axis pairs agree up to a global sign within this many grid steps are one minimum.
MERGE_RADIUS_STEPS = 2.0
#: Flatness is the area-weighted ``FLATNESS_QUANTILE`` quantile of ``e_min`` minus its minimum.
FLATNESS_QUANTILE = 0.25
#: A map is flat when its flatness is below this value times ``grid_deg`` (deg^-1; 0.03 at 10 deg).
#: The grid sets the floor: during rigid-body motion (THEORY R1) every ``j2`` has an exact partner
#: ``j1`` that lies between grid points, so ``e_min`` there is as large as the distance to the nearest
#: grid ``j1`` makes it, which is proportional to the grid step.
FLAT_THRESHOLD_PER_DEG = 0.003
#: Largest grid (number of axis pairs) accepted; bounds the memory to a few hundred MB.
MAX_AXIS_PAIRS = 10_000_000


def _freeze_arrays(obj: object) -> None:
    """Make every ndarray field of a frozen dataclass read-only."""
    for field in dataclasses.fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, field.name)
        if isinstance(value, np.ndarray):
            value.flags.writeable = False


# ------------------------------------------------------------------------------------------------
# results


@dataclasses.dataclass(frozen=True, eq=False)
class LandscapeMinimum:
    """One minimum of the reduced error ``e_min`` (THEORY.md section 5).

    Attributes
    ----------
    theta2_rad, phi2_rad : float
        Grid angles of ``j2`` in rad (``phi2`` in [0, 2 pi)).
    theta1_rad, phi1_rad : float
        Grid angles of the best ``j1`` for this ``j2`` (the argmin over the hemisphere), rad.
    j1, j2 : ndarray, shape (3,)
        The axis pair: ``j1`` in the frame of IMU 1, ``j2`` in the frame of IMU 2.
    value : float
        ``e_min`` at this cell (dimensionless, in [0, 1]).
    prominence : float
        How far ``e_min`` must rise from this minimum before a path on the ``j2`` sphere reaches a
        lower one; for the global minimum the range ``max e_min - min e_min``. Dimensionless.
    index : tuple of int
        ``(i_theta2, i_phi2)`` of ``j2`` in the ``e_min`` array.
    index1 : tuple of int
        ``(i_theta1, i_phi1)`` of ``j1`` in the grid; ``e[index1 + index] == value``.
    """

    theta2_rad: float
    phi2_rad: float
    theta1_rad: float
    phi1_rad: float
    j1: np.ndarray
    j2: np.ndarray
    value: float
    prominence: float
    index: tuple[int, int]
    index1: tuple[int, int]

    def __post_init__(self) -> None:
        _freeze_arrays(self)

    def to_dict(self) -> dict[str, Any]:
        """Plain Python types for JSON (angles in rad and deg)."""
        return {
            "theta1_rad": self.theta1_rad,
            "phi1_rad": self.phi1_rad,
            "theta2_rad": self.theta2_rad,
            "phi2_rad": self.phi2_rad,
            "theta2_deg": math.degrees(self.theta2_rad),
            "phi2_deg": math.degrees(self.phi2_rad),
            "j1": self.j1.tolist(),
            "j2": self.j2.tolist(),
            "value": self.value,
            "prominence": self.prominence,
            "index": list(self.index),
            "index1": list(self.index1),
        }


@dataclasses.dataclass(frozen=True, eq=False)
class Landscape:
    """The error landscape of one trial (THEORY.md section 5). Built by :func:`error_landscape`.

    Attributes
    ----------
    theta1_rad, phi1_rad : ndarray, shapes (n_t1,), (n_p1,)
        Grid of ``j1`` (hemisphere): ``theta1`` in [0, pi), ``phi1`` in [0, pi), rad.
    theta2_rad, phi2_rad : ndarray, shapes (n_t2,), (n_p2,)
        Grid of ``j2`` (full sphere): ``theta2`` in [0, pi), ``phi2`` in [0, 2 pi), rad.
    e : ndarray, shape (n_t1, n_p1, n_t2, n_p2)
        Normalised error ``e = e~ / max e~`` on the grid, in [0, 1] (dimensionless).
    e_min : ndarray, shape (n_t2, n_p2)
        Reduced error ``min over (theta1, phi1) of e``.
    argmin_theta1_rad, argmin_phi1_rad : ndarray, shape (n_t2, n_p2)
        The ``(theta1, phi1)`` attaining ``e_min`` in each cell, rad.
    global_min : LandscapeMinimum
        The smallest ``e_min`` on the grid.
    minima : tuple of LandscapeMinimum
        The distinct minima, lowest first: local minima of ``e_min`` on the sphere of ``j2``
        (neighbours within ``NEIGHBOUR_RADIUS_STEPS`` grid steps), with a prominence of at least
        ``MIN_PROMINENCE_FRACTION`` of the range, at most ``MAX_LEVEL_FRACTION`` of the range above
        the global minimum, copies of the same axis pair up to a global sign merged and slopes cut
        by the rim of the ``j1`` hemisphere dropped. The second minimum of a sign pair is reported
        with the first one's ``j1``, i.e. as ``(j1, -j2)``. Empty when the map is flat.
    flatness : float
        Area-weighted ``FLATNESS_QUANTILE`` quantile of ``e_min`` minus its minimum (dimensionless);
        small means flat (below ``flat_threshold``).
    flat_threshold : float
        ``FLAT_THRESHOLD_PER_DEG * grid_deg``, the flatness below which the map reads as flat.
    verdict_hint : str
        ``FLAT``, ``SIGN_PAIRING``, ``SINGLE_MINIMUM`` or ``MULTIPLE_MINIMA``: how the map reads, as in
        the paper's Figures 3-5. A hint from a 10-degree picture, not an identifiability test.
    grid_deg : float
        Grid step of all four angles, deg.
    decimate : int
        Every ``decimate``-th sample was used.
    n_samples : int
        Number of samples used.
    gyro_scale_rad_s : float
        ``H1``: the maximum of ``|h1|`` over the samples and the grid, rad/s.
    acc_scale_m_s2 : float
        ``H2``: the maximum of ``|h2|`` over the samples and the grid, m/s^2.
    e_tilde_max : float
        ``max e~`` over the grid (dimensionless), the divisor of ``e``.
    true_j1, true_j2 : ndarray, shape (3,), or None
        The true axes if given, sign-flipped together when needed so that ``true_j1`` lies in the
        grid's hemisphere (then ``true_j2`` is where the truth appears on the map; ``-true_j2`` is
        the sign-flipped pairing).
    e_true : float or None
        ``e`` at the true axis pair (off the grid; the same normalisation), or None.
    truth_offset_deg : float or None
        Distance of the global minimum's axis pair from the truth, deg: the larger of the two
        vector angles, minimised over a global sign flip; None without a truth.
    elapsed_s : float
        Wall-clock time of the computation, s.
    """

    theta1_rad: np.ndarray
    phi1_rad: np.ndarray
    theta2_rad: np.ndarray
    phi2_rad: np.ndarray
    e: np.ndarray
    e_min: np.ndarray
    argmin_theta1_rad: np.ndarray
    argmin_phi1_rad: np.ndarray
    global_min: LandscapeMinimum
    minima: tuple[LandscapeMinimum, ...]
    flatness: float
    flat_threshold: float
    verdict_hint: str
    grid_deg: float
    decimate: int
    n_samples: int
    gyro_scale_rad_s: float
    acc_scale_m_s2: float
    e_tilde_max: float
    true_j1: np.ndarray | None = None
    true_j2: np.ndarray | None = None
    e_true: float | None = None
    truth_offset_deg: float | None = None
    elapsed_s: float = 0.0

    def __post_init__(self) -> None:
        _freeze_arrays(self)

    @property
    def n_axis_pairs(self) -> int:
        """Number of ``(j1, j2)`` grid pairs evaluated."""
        return int(self.e.size)

    def summary(self) -> str:
        """Multi-line text report (angles in deg)."""
        g = self.global_min
        lines = [
            f"error landscape: {self.grid_deg:g} deg grid, {self.n_axis_pairs} axis pairs, "
            f"{self.n_samples} samples (every {self.decimate}th), {self.elapsed_s:.2f} s",
            f"  normalisation: H1 = {self.gyro_scale_rad_s:.4g} rad/s, H2 = {self.acc_scale_m_s2:.4g} m/s^2 "
            "(max over samples and grid)",
            f"  e_min in [{float(self.e_min.min()):.4f}, {float(self.e_min.max()):.4f}], "
            f"flatness {self.flatness:.4f} (flat below {self.flat_threshold:.3g})",
            f"  verdict hint: {self.verdict_hint} ({len(self.minima)} distinct minima)",
            f"  global minimum e = {g.value:.4f} at theta2 = {math.degrees(g.theta2_rad):.0f} deg, "
            f"phi2 = {math.degrees(g.phi2_rad):.0f} deg, j2 = {np.array2string(g.j2, precision=3)}",
        ]
        for k, m in enumerate(self.minima, start=1):
            lines.append(
                f"  minimum {k}: e = {m.value:.4f}, prominence {m.prominence:.4f}, "
                f"theta2 = {math.degrees(m.theta2_rad):.0f} deg, phi2 = {math.degrees(m.phi2_rad):.0f} deg, "
                f"j1 = {np.array2string(m.j1, precision=3)}, j2 = {np.array2string(m.j2, precision=3)}"
            )
        if self.true_j2 is not None:
            lines.append(
                f"  truth: e = {self.e_true:.4f}, global minimum {self.truth_offset_deg:.1f} deg from it"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """Plain Python types for JSON. The 4D ``e`` is omitted (``e_min`` and the argmin are kept)."""

        def opt(v: np.ndarray | None) -> list[float] | None:
            return None if v is None else v.tolist()

        return {
            "grid_deg": self.grid_deg,
            "decimate": self.decimate,
            "n_samples": self.n_samples,
            "n_axis_pairs": self.n_axis_pairs,
            "theta1_rad": self.theta1_rad.tolist(),
            "phi1_rad": self.phi1_rad.tolist(),
            "theta2_rad": self.theta2_rad.tolist(),
            "phi2_rad": self.phi2_rad.tolist(),
            "e_min": self.e_min.tolist(),
            "argmin_theta1_rad": self.argmin_theta1_rad.tolist(),
            "argmin_phi1_rad": self.argmin_phi1_rad.tolist(),
            "global_min": self.global_min.to_dict(),
            "minima": [m.to_dict() for m in self.minima],
            "flatness": self.flatness,
            "flat_threshold": self.flat_threshold,
            "verdict_hint": self.verdict_hint,
            "gyro_scale_rad_s": self.gyro_scale_rad_s,
            "acc_scale_m_s2": self.acc_scale_m_s2,
            "e_tilde_max": self.e_tilde_max,
            "true_j1": opt(self.true_j1),
            "true_j2": opt(self.true_j2),
            "e_true": self.e_true,
            "truth_offset_deg": self.truth_offset_deg,
            "elapsed_s": self.elapsed_s,
            "thresholds": {
                "neighbour_radius_steps": NEIGHBOUR_RADIUS_STEPS,
                "min_prominence_fraction": MIN_PROMINENCE_FRACTION,
                "max_level_fraction": MAX_LEVEL_FRACTION,
                "merge_radius_steps": MERGE_RADIUS_STEPS,
                "flatness_quantile": FLATNESS_QUANTILE,
                "flat_threshold_per_deg": FLAT_THRESHOLD_PER_DEG,
            },
        }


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


# ------------------------------------------------------------------------------------------------
# computation


def _cross_norms(vectors: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """``|v_k x j_a|`` for every axis ``a`` and sample ``k``: shape (n_axes, n_samples)."""
    wx, wy, wz = vectors[:, 0][None, :], vectors[:, 1][None, :], vectors[:, 2][None, :]
    jx, jy, jz = axes[:, 0][:, None], axes[:, 1][:, None], axes[:, 2][:, None]
    cx = jy * wz - jz * wy
    cy = jz * wx - jx * wz
    cz = jx * wy - jy * wx
    return np.sqrt(cx * cx + cy * cy + cz * cz)


def _max_abs_difference(x: np.ndarray, y: np.ndarray) -> float:
    """``max over k, a, b of |x[a, k] - y[b, k]|`` without forming the (a, b, k) array."""
    return float(max(np.max(x.max(axis=0) - y.min(axis=0)), np.max(y.max(axis=0) - x.min(axis=0))))


def _cell_areas(theta: np.ndarray, n_phi: int, step: float) -> np.ndarray:
    """Solid angle of each (theta, phi) cell, shape (n_theta, n_phi), sr (the pole row shares its cap)."""
    areas = np.sin(theta)[:, None] * step * step * np.ones((1, n_phi))
    areas[theta == 0.0, :] = 2.0 * math.pi * (1.0 - math.cos(step / 2.0)) / n_phi
    return areas


def _weighted_quantile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    order = np.argsort(values, kind="stable")
    cum = np.cumsum(weights[order])
    k = int(np.searchsorted(cum, q * cum[-1]))
    return float(values[order][min(k, len(order) - 1)])


def _prominences(values: np.ndarray, neighbours: list[np.ndarray]) -> dict[int, float]:
    """Local minima of ``values`` on a graph and their prominences (union-find, lowest first).

    Nodes are added in increasing order of value (ties by index). A node none of whose neighbours
    has been added is a local minimum (the neighbourhood test) and starts a basin. When a node joins
    basins, all but the lowest die; a dying basin's prominence is the joining node's value minus its
    minimum (the saddle height). The lowest basin of each connected component gets
    ``max(values) - its minimum``.
    """
    n = len(values)
    parent = np.full(n, -1, dtype=np.int64)

    def find(i: int) -> int:
        root = i
        while parent[root] != root:
            root = int(parent[root])
        while parent[i] != root:
            parent[i], i = root, int(parent[i])
        return root

    prominence: dict[int, float] = {}
    top = float(values.max())
    for i in np.argsort(values, kind="stable"):
        i = int(i)
        roots = {find(int(j)) for j in neighbours[i] if parent[j] >= 0}
        parent[i] = i
        if not roots:
            continue
        ordered = sorted(roots, key=lambda r: (values[r], r))
        keep = ordered[0]
        for r in ordered[1:]:
            prominence[r] = float(values[i] - values[r])
            parent[r] = keep
        parent[i] = keep
    for i in range(n):
        if find(i) == i:
            prominence[i] = top - float(values[i])
    return prominence


def axis_pair_distance_deg(j1a: np.ndarray, j2a: np.ndarray, j1b: np.ndarray, j2b: np.ndarray) -> float:
    """Distance of two axis pairs up to the global sign, deg (in [0, 180]).

    ``min over s = +-1 of max(angle(j1a, s j1b), angle(j2a, s j2b))`` with sign-sensitive vector
    angles: ``(j1, j2)`` and ``(-j1, -j2)`` are the same pair (distance 0), while the sign pairing
    ``(j1, -j2)`` is 180 deg from ``(j1, j2)``.

    Parameters
    ----------
    j1a, j2a, j1b, j2b : ndarray, shape (3,)
        Axes in the frames of IMU 1 (``j1``) and IMU 2 (``j2``); normalised internally.
    """
    return min(max(vector_angle_deg(j1a, s * j1b), vector_angle_deg(j2a, s * j2b)) for s in (1.0, -1.0))


@dataclasses.dataclass(frozen=True, eq=False)
class _Grid:
    """The four angle grids (rad) and the unit axes: ``axes1`` row ``i_t1 * n_theta + i_p1``."""

    n_theta: int
    step: float
    theta: np.ndarray
    phi1: np.ndarray
    phi2: np.ndarray
    axes1: np.ndarray
    axes2: np.ndarray

    @property
    def n_phi2(self) -> int:
        return 2 * self.n_theta

    @property
    def cos_radius(self) -> float:
        """Cosine of the neighbourhood radius (with a rounding margin)."""
        return math.cos(NEIGHBOUR_RADIUS_STEPS * self.step) - 1e-12


def _grid_error(
    grid: _Grid, w1: np.ndarray, w2: np.ndarray, a1: np.ndarray, a2: np.ndarray
) -> tuple[np.ndarray, float, float, float]:
    """``e`` on the grid, shape (n_j1, n_j2), with ``H1`` (rad/s), ``H2`` (m/s^2) and ``max e~``."""
    g1, g2 = _cross_norms(w1, grid.axes1), _cross_norms(w2, grid.axes2)
    p1, p2 = grid.axes1 @ a1.T, grid.axes2 @ a2.T
    h1_scale = _max_abs_difference(g1, g2)
    h2_scale = _max_abs_difference(p1, p2)
    e_tilde = np.zeros((grid.axes1.shape[0], grid.axes2.shape[0]))
    for name, x, y, scale in (("gyroscope", g1, g2, h1_scale), ("accelerometer", p1, p2, h2_scale)):
        if scale > 0.0:
            e_tilde += cdist(x, y, metric="cityblock") / scale
        else:
            logger.warning("the %s residual is zero on the whole grid; it is left out", name)
    e_tilde_max = float(e_tilde.max())
    e = e_tilde / e_tilde_max if e_tilde_max > 0.0 else e_tilde
    return e, h1_scale, h2_scale, e_tilde_max


class _MinimumFactory:
    """Builds :class:`LandscapeMinimum` objects for cells of the ``j2`` grid."""

    def __init__(self, grid: _Grid, e: np.ndarray) -> None:
        self.grid = grid
        self.e = e
        self.e_min = e.min(axis=0)
        self.argmin = e.argmin(axis=0)

    def __call__(self, cell: int, prominence: float, j1_row: int | None = None) -> LandscapeMinimum:
        """The minimum at ``j2`` cell ``cell``, with the argmin ``j1`` or the given ``j1_row``."""
        grid = self.grid
        i_t, i_p = divmod(cell, grid.n_phi2)
        a = int(self.argmin[cell]) if j1_row is None else int(j1_row)
        i_t1, i_p1 = divmod(a, grid.n_theta)
        return LandscapeMinimum(
            theta2_rad=float(grid.theta[i_t]),
            phi2_rad=float(grid.phi2[i_p]),
            theta1_rad=float(grid.theta[i_t1]),
            phi1_rad=float(grid.phi1[i_p1]),
            j1=grid.axes1[a].copy(),
            j2=grid.axes2[cell].copy(),
            value=float(self.e[a, cell]),
            prominence=prominence,
            index=(int(i_t), int(i_p)),
            index1=(int(i_t1), int(i_p1)),
        )


def _cell(grid: _Grid, m: LandscapeMinimum) -> int:
    return m.index[0] * grid.n_phi2 + m.index[1]


def _row1(grid: _Grid, m: LandscapeMinimum) -> int:
    return m.index1[0] * grid.n_theta + m.index1[1]


def _is_sign_pair(a: LandscapeMinimum, b: LandscapeMinimum, tol_deg: float) -> bool:
    """``b`` is ``(j1, -j2)`` of ``a``: the same ``j1`` and antipodal ``j2``, within ``tol_deg``."""
    return vector_angle_deg(a.j1, b.j1) <= tol_deg and vector_angle_deg(a.j2, -b.j2) <= tol_deg


def _slopes_across_rim(grid: _Grid, e: np.ndarray, m: LandscapeMinimum) -> bool:
    """Whether the axis pair of ``m`` is lower just beyond the rim of the ``j1`` hemisphere.

    The neighbours of ``j1`` beyond the rim are on the grid as ``-j1'``, paired with ``-j2'`` (the
    same axis pairs up to the global sign). If one of those pairs is lower, ``e_min`` has a minimum
    here only because the rim cuts off a slope, not because the axis pair is a minimum.
    """
    near1 = np.flatnonzero(grid.axes1 @ -m.j1 >= grid.cos_radius)
    if near1.size == 0:
        return False
    near2 = np.flatnonzero(grid.axes2 @ -m.j2 >= grid.cos_radius)
    return bool(e[np.ix_(near1, near2)].min() < m.value)


def _distinct_minima(grid: _Grid, e: np.ndarray, minimum: _MinimumFactory) -> tuple[LandscapeMinimum, ...]:
    """The distinct minima of ``e_min``, lowest first (see :class:`Landscape` and the module notes).

    1. Local minima of ``e_min`` on the ``j2`` sphere (cells with the same direction, the
       ``theta2 = 0`` row, are one node; neighbours within ``NEIGHBOUR_RADIUS_STEPS`` grid steps)
       with a prominence of at least ``MIN_PROMINENCE_FRACTION`` of the range.
    2. Lowest first, each candidate is kept when it is the sign partner ``(j1, -j2)`` of a kept
       minimum (antipodal ``j2``, and that minimum's ``j1`` with this ``j2`` is within the level
       threshold); it is then reported with that ``j1``. Otherwise it is dropped when it only
       slopes across the rim of the ``j1`` hemisphere or lies within ``MERGE_RADIUS_STEPS`` grid
       steps of a kept pair up to the global sign (the rim shows an axis pair twice).
    3. Only minima at most ``MAX_LEVEL_FRACTION`` of the range above the global minimum remain.
    """
    e_min = minimum.e_min
    lowest = float(e_min.min())
    value_range = float(e_min.max()) - lowest
    level = MAX_LEVEL_FRACTION * value_range
    merge_deg = MERGE_RADIUS_STEPS * math.degrees(grid.step)

    _, first = np.unique(np.round(grid.axes2, 12), axis=0, return_index=True)
    directions = grid.axes2[first]
    close = directions @ directions.T >= grid.cos_radius
    np.fill_diagonal(close, False)
    prominence = _prominences(e_min[first], [np.flatnonzero(row) for row in close])
    deep = [node for node, p in prominence.items() if p >= MIN_PROMINENCE_FRACTION * value_range]
    candidates = sorted(
        (minimum(int(first[node]), prominence[node]) for node in deep), key=lambda m: (m.value, m.index)
    )

    kept: list[LandscapeMinimum] = []
    for m in candidates:
        cell = _cell(grid, m)
        partner = next(
            (
                k
                for k in kept
                if vector_angle_deg(k.j2, -m.j2) <= merge_deg
                and float(e[_row1(grid, k), cell]) - lowest <= level
            ),
            None,
        )
        if partner is not None:
            if vector_angle_deg(partner.j1, m.j1) > merge_deg:
                m = minimum(cell, m.prominence, j1_row=_row1(grid, partner))
            kept.append(m)
        elif not _slopes_across_rim(grid, e, m) and all(
            axis_pair_distance_deg(m.j1, m.j2, k.j1, k.j2) > merge_deg for k in kept
        ):
            kept.append(m)
    return tuple(sorted((m for m in kept if m.value - lowest <= level), key=lambda m: m.value))


def error_landscape(
    trial: Trial,
    grid_deg: float = 10,
    decimate: int = 10,
    j1: np.ndarray | None = None,
    j2: np.ndarray | None = None,
) -> Landscape:
    """Compute the paper's error landscape of a trial (THEORY.md section 5).

    Parameters
    ----------
    trial : Trial
        The two IMUs' data (rad/s, m/s^2), used as given (crop or de-bias it beforehand).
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
    ``(j1, j2)``, ``(j1, -j2)`` of THEORY R4.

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
