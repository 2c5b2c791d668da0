"""The results of the error landscape: :class:`Landscape` and its minima (:class:`LandscapeMinimum`).

Split from :mod:`analysis.landscape`, which computes them; import them from there.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from analysis.landscape_thresholds import (
    FLAT_THRESHOLD_PER_DEG,
    FLATNESS_QUANTILE,
    MAX_LEVEL_FRACTION,
    MERGE_RADIUS_STEPS,
    MIN_PROMINENCE_FRACTION,
    NEIGHBOUR_RADIUS_STEPS,
)


def _freeze_arrays(obj: object) -> None:
    """Make every ndarray field of a frozen dataclass read-only."""
    for field in dataclasses.fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, field.name)
        if isinstance(value, np.ndarray):
            value.flags.writeable = False


@dataclasses.dataclass(frozen=True, eq=False)
class LandscapeMinimum:
    """One minimum of the reduced error ``e_min`` (docs/theory.md section 5).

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
    """The error landscape of one trial (docs/theory.md section 5). Built by :func:`error_landscape`.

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
