"""The identifiability verdict from the problem's own information at the solution (docs/theory.md, R1-R4).

One function decides; both :class:`estimation.AxisEstimate` and the analysis report call it, so the
two can never disagree.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from estimation.information import TangentInformation, geodesic_step

UNIQUE = "unique"
UP_TO_SIGN = "up_to_sign"
NOT_IDENTIFIABLE = "not_identifiable"
VERDICTS = (UNIQUE, UP_TO_SIGN, NOT_IDENTIFIABLE)

#: Angle of the flatness probes along each eigen-direction of the information, degrees.
PROBE_ANGLE_DEG = 30.0

#: A direction is flat when the exact cost grows by less than this fraction of what the local
#: curvature predicts at the probe angle ...
FLAT_RATIO = 0.25

#: ... while the rise stays below this many units ``sqrt(2 N)`` of chi-square fluctuation between
#: points of a flat valley. There the cost difference of two points is a sum of N differences of two
#: (non-negatively correlated) chi-square(1) terms, whose standard deviation is at most ``2 sqrt(N)``:
#: 7 units are 4.9 of those, so a flat valley exceeds it with probability below 1e-6, while a curved
#: direction of a short trial with a model error (10 % on skin-mounted fast motion rises about 9
#: units at the probe) is no longer taken for a valley ...
FLAT_FLUCTUATIONS = 7.0

#: ... or when the rise is below this many chi-square units in absolute terms.
FLAT_RISE = 25.0

#: Above this ratio of probe rise to local prediction the local curvature is not representative.
QUARTIC_RATIO = 10.0


def _two_sided(
    j1: np.ndarray, j2: np.ndarray, info: TangentInformation, rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Probe directions ``+-`` each selected eigenvector (in that order), basis and centres to match.

    The tangent basis and the two axes are broadcast to one row per direction, as
    :func:`geodesic_step` takes them.
    """
    directions = np.repeat(info.eigenvectors.T[rows], 2, axis=0) * np.tile([1.0, -1.0], rows.size)[:, None]
    count = directions.shape[0]
    basis = np.broadcast_to(info.basis, (count, 6, 4))
    return directions, basis, np.broadcast_to(j1, (count, 3)), np.broadcast_to(j2, (count, 3))


def probe_flatness(
    exact_cost: Callable[[np.ndarray, np.ndarray], np.ndarray],
    j1: np.ndarray,
    j2: np.ndarray,
    info: TangentInformation,
    *,
    angle_deg: float = PROBE_ANGLE_DEG,
    relax: Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Global check of the local curvature along each eigen-direction of the information.

    Steps ``angle_deg`` both ways along each eigenvector (on the two spheres) and compares the mean
    increase of the exact objective (variances re-evaluated at the probe; the mean of both sides cancels
    any slope) with the increase the local information predicts, ``lambda * angle^2``. A genuinely
    curved direction gives a ratio near one (or far above where the cost grows faster than
    quadratically, as at the gyroscope constraint's kink); the valley of a non-identifiable motion,
    whose local curvature is only noise, gives a ratio near zero. With ``relax(j1, j2, headings)``,
    each probe point is first re-minimised in the directions orthogonal to its step (a profile along
    the direction), so a curved valley, which a straight step leaves, is followed and found flat.

    Parameters
    ----------
    exact_cost : callable
        ``exact_cost(j1, j2)`` for axes of shape (K, 3), returning the K costs (chi-square units).
    j1, j2 : ndarray, shape (3,)
        The solution.
    info : TangentInformation
        Information at the solution.
    angle_deg : float
    relax : callable, optional
        ``relax(j1, j2, headings)`` for K points (axes (K, 3), headings (K, 6) in R^6), returning the
        relaxed axes.

    Returns
    -------
    rises : ndarray, shape (4,)
        Mean rise of the exact cost at the probes (chi-square units), one per eigenvalue (ascending).
    ratios : ndarray, shape (4,)
        ``rise / (lambda angle^2)``; ``inf`` where the eigenvalue is not positive.
    """
    angle = np.radians(angle_deg)
    # Eight probes: +-angle along each eigenvector, in that order.
    directions, basis, centre1, centre2 = _two_sided(j1, j2, info, np.arange(4))
    p1, p2 = geodesic_step(centre1, centre2, basis, directions, angle)
    costs = exact_cost(np.vstack([j1[None], p1]), np.vstack([j2[None], p2]))
    base, costs = costs[0], costs[1:]
    if relax is not None:
        a1, a2 = geodesic_step(centre1, centre2, basis, directions, angle * 1.001)
        r1, r2 = relax(p1, p2, np.hstack([a1 - p1, a2 - p2]))
        costs = np.minimum(costs, exact_cost(r1, r2))
    rises = 0.5 * (costs[0::2] + costs[1::2]) - base
    ratios = np.full(4, np.inf)
    positive = info.eigenvalues > 0.0
    ratios[positive] = rises[positive] / (info.eigenvalues[positive] * angle * angle)
    return rises, ratios


#: Bisection steps of :func:`unit_rise_curvature` (in log angle between 1e-9 rad and the probe
#: angle: 0.1 % of the angle).
UNIT_RISE_STEPS = 14

#: Where re-minimising the other directions at the straight one-unit step leaves a rise below this,
#: the step lies in a curved valley and :func:`unit_rise_curvature` follows its profile.
VALLEY_RISE = 0.5


def unit_rise_curvature(
    exact_cost: Callable[[np.ndarray, np.ndarray], np.ndarray],
    j1: np.ndarray,
    j2: np.ndarray,
    info: TangentInformation,
    which: np.ndarray,
    *,
    angle_deg: float = PROBE_ANGLE_DEG,
    relax: Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
) -> np.ndarray:
    """Curvature ``1 / s^2`` where the exact cost has risen by one chi-square unit, per eigen-direction.

    Along each eigenvector selected by ``which`` (4 booleans, ascending eigenvalues), ``s`` is the
    step (rad, both ways on the two spheres, mean of the two sides) at which the exact cost has risen
    by 1: the likelihood-ratio one-sigma scale of that direction, which for a quadratic cost is the
    Cramer-Rao standard deviation ``1 / sqrt(lambda)``. Where the cost rises far faster than its
    local curvature predicts (the quartic floor at the gyroscope constraint's kink, or the
    nonlinearity of a short trial's cost over ``angle_deg``), this is the curvature at the scale of
    the errors, where the probe's secant over ``angle_deg`` would overstate it. Found by bisection in
    log angle between 1e-9 rad and ``angle_deg``; nan where not selected, and the secant over
    ``angle_deg`` where even that step rises by less than 1. With ``relax`` (as for
    :func:`probe_flatness`), a step where re-minimising the other three directions leaves a rise
    below :data:`VALLEY_RISE` lies in a curved valley, which a straight step leaves: there the
    crossing is searched again, beyond the straight one, on the profile (the lower of the straight
    and the re-minimised cost).
    """
    out = np.full(4, np.nan)
    rows = np.flatnonzero(np.asarray(which, dtype=bool))
    if rows.size == 0:
        return out
    directions, basis, centre1, centre2 = _two_sided(j1, j2, info, rows)
    base = float(exact_cost(j1[None], j2[None])[0])

    def rise(angles: np.ndarray, profiled: bool = False) -> np.ndarray:
        steps = np.repeat(angles, 2)
        p1, p2 = geodesic_step(centre1, centre2, basis, directions, steps)
        costs = exact_cost(p1, p2)
        if profiled:
            a1, a2 = geodesic_step(centre1, centre2, basis, directions, steps * 1.001)
            r1, r2 = relax(p1, p2, np.hstack([a1 - p1, a2 - p2]))
            costs = np.minimum(costs, exact_cost(r1, r2))
        return 0.5 * (costs[0::2] + costs[1::2]) - base

    def crossing(low: np.ndarray, high: np.ndarray, profiled: bool) -> np.ndarray:
        """Bisection in log angle for the step where the rise reaches 1 (``rise(high) >= 1``)."""
        for _ in range(UNIT_RISE_STEPS):
            middle = 0.5 * (low + high)
            above = rise(np.exp(middle), profiled) >= 1.0
            high = np.where(above, middle, high)
            low = np.where(above, low, middle)
        return 0.5 * (low + high)

    widest = np.log(np.radians(angle_deg))
    top = rise(np.full(rows.size, np.exp(widest)))
    reached = top >= 1.0
    scale = crossing(np.full(rows.size, np.log(1e-9)), np.full(rows.size, widest), False)
    if relax is not None and reached.any():
        # A straight step leaves a curved valley: where re-minimising in the three other directions
        # at the straight crossing lowers the rise below VALLEY_RISE, the crossing is searched again
        # along that profile, beyond the straight one (the profile never rises faster).
        valley = reached & (rise(np.exp(scale), True) < VALLEY_RISE)
        if valley.any():
            picked = np.flatnonzero(valley)
            keep = (directions, basis, centre1, centre2)
            pairs = np.repeat(picked, 2) * 2 + np.tile([0, 1], picked.size)
            directions, basis, centre1, centre2 = (a[pairs] for a in keep)
            scale[picked] = crossing(scale[picked], np.full(picked.size, widest), True)
    curvature = 1.0 / np.exp(scale) ** 2
    secant = np.maximum(top, 0.0) / np.radians(angle_deg) ** 2
    out[rows] = np.where(reached, curvature, secant)
    return out


@dataclasses.dataclass(frozen=True)
class Evidence:
    """What the verdict rests on.

    Attributes
    ----------
    fisher_eigenvalues : tuple of 4 floats
        Eigenvalues of the tangent-space information, ascending, rad^-2.
    effective_eigenvalues : tuple of 4 floats
        The same after the global probes: zero along flat directions, the probe's secant curvature where
        the cost rises far faster than the local curvature predicts (rad^-2). The Cramer-Rao bounds use
        these.
    information_rank : int
        Eigenvalues above ``rank_rtol`` times the largest (4 = locally identifiable).
    least_informed_std_deg : float or None
        Cramer-Rao standard deviation along the least-informed direction, degrees (scaled by the reduced
        chi-square when that exceeds 1); None when that direction carries no information.
    least_informed_direction : tuple of 6 floats
        That direction as ``[dj1, dj2]`` (unit norm).
    condition_number : float or None
        Largest over smallest eigenvalue; None when the smallest is not positive.
    probe_rises : tuple of 4 floats
        Rise of the exact cost at the flatness probes (:func:`probe_flatness`), chi-square units.
    flatness_ratios : tuple of 4 floats
        The rises over the local prediction; a direction is flat below ``FLAT_RATIO`` or when its rise
        is below ``FLAT_RISE`` (times the reduced chi-square when that exceeds 1).
    flat_directions : int
        How many eigen-directions are flat.
    lifted_rank : int
        Rank of the lifted gyroscope system (10 = determines j1 j1', j2 j2' uniquely).
    relative_rate_rad_s : float
        Peak rate of rotation between the segments (:func:`estimation.excitation.relative_motion`), rad/s.
    min_relative_rate_rad_s : float
        Below this the segments count as one rigid body (R1).
    sign_cost_gap : float or None
        Cost of the other sign pairing minus the cost of the chosen one (chi-square units); None when the
        accelerometer was not used.
    sign_z : float or None
        That difference over its spread ``2 sqrt(N_eff)`` under the null of equally good pairings (times
        the reduced chi-square when that exceeds 1).
    sign_z_threshold : float
        Least ``sign_z`` for a resolved pairing.
    reduced_chi_square : float
        Cost per sample at the solution; about 1 when the noise model fits.
    max_std_deg, sign_threshold : float
        The thresholds applied.
    """

    fisher_eigenvalues: tuple[float, ...]
    effective_eigenvalues: tuple[float, ...]
    information_rank: int
    least_informed_std_deg: float | None
    least_informed_direction: tuple[float, ...]
    condition_number: float | None
    probe_rises: tuple[float, ...]
    flatness_ratios: tuple[float, ...]
    flat_directions: int
    lifted_rank: int
    relative_rate_rad_s: float
    min_relative_rate_rad_s: float
    sign_cost_gap: float | None
    sign_z: float | None
    sign_z_threshold: float
    reduced_chi_square: float
    max_std_deg: float
    sign_threshold: float

    def to_dict(self) -> dict:
        """Plain JSON-serialisable values."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(self).items()}


def decide(
    info: TangentInformation,
    *,
    probe_rises: np.ndarray,
    flatness_ratios: np.ndarray,
    n_samples: int,
    lifted_rank: int,
    relative_rate_rad_s: float,
    min_relative_rate_rad_s: float,
    sign_cost_gap: float | None,
    reduced_chi_square: float,
    max_std_deg: float,
    sign_threshold: float,
    sign_z_threshold: float,
    rank_rtol: float,
    unit_rise_eigenvalues: np.ndarray | None = None,
) -> tuple[str, Evidence, tuple[str, ...]]:
    """Decide ``"unique"``, ``"up_to_sign"`` or ``"not_identifiable"`` and say why.

    ``unit_rise_eigenvalues`` (:func:`unit_rise_curvature`, for the directions whose flatness ratio
    exceeds ``QUARTIC_RATIO``) replace the local eigenvalues there; without them the probe's secant
    over ``PROBE_ANGLE_DEG`` does.

    Rules, in order:

    0. not identifiable if the segments did not rotate relative to each other (R1);
    1. not identifiable if the information matrix has rank below 4 (``rank_rtol``), a direction is
       flat under the global probe (:func:`probe_flatness`: the exact cost rises by less than
       ``FLAT_RISE``, or by less than ``FLAT_RATIO`` of the local prediction while staying within
       ``FLAT_FLUCTUATIONS`` chi-square fluctuations ``sqrt(2 N)``; each probe point is re-minimised
       in the other directions first, so curved valleys such as the cone of simultaneous motion at
       a constant rate ratio are followed), or the least-informed direction's
       standard deviation exceeds ``max_std_deg`` (R1, R4 with a constant rate ratio: a flat valley of
       the cost);
    2. up to sign unless the other pairing costs at least ``sign_threshold`` more (chi-square units,
       scaled by the reduced chi-square when that exceeds 1) and that difference is at least
       ``sign_z_threshold`` times its spread under the null hypothesis that both pairings fit equally
       (``sign_z``): otherwise the accelerometer cannot tell (j1, j2) from (j1, -j2), as when the axis
       stays horizontal (R3, R4). Under that null, each sample's cost difference is
       ``w (e_A^2 - e_B^2) = -4 w u v`` with the two sensors' independent axis projections ``u, v`` of
       variance about ``1 / (2 w)`` each, so it has variance about 4 and the sum a spread of
       ``2 sqrt(N_eff)`` (``N_eff`` the effectively independent samples after a low-pass);
    3. unique otherwise.

    Returns
    -------
    verdict : str
    evidence : Evidence
    reasons : tuple of str
        Plain-language reasons.
    """
    evals = info.eigenvalues
    top = float(evals[-1])
    rises = np.asarray(probe_rises, dtype=np.float64)
    inflation = max(1.0, reduced_chi_square)
    ratios = np.asarray(flatness_ratios, dtype=np.float64)
    fluctuation = FLAT_FLUCTUATIONS * np.sqrt(2.0 * max(n_samples, 1)) * inflation
    flat = (rises < FLAT_RISE * inflation) | ((ratios < FLAT_RATIO) & (rises < fluctuation))
    angle = np.radians(PROBE_ANGLE_DEG)
    # Where the cost rises far more than the local curvature predicts (the quartic floor of
    # noise-free data at the gyroscope constraint's kink, where the curvature vanishes, or a short
    # trial's nonlinear cost), the curvature at the scale of the errors, where the cost has risen by
    # one chi-square unit, stands in for the local one (the probe's secant if not given).
    secant = np.maximum(rises, 0.0) / angle**2
    if unit_rise_eigenvalues is not None:
        given = np.asarray(unit_rise_eigenvalues, dtype=np.float64)
        secant = np.where(np.isfinite(given), given, secant)
    effective = np.where(np.asarray(flatness_ratios) > QUARTIC_RATIO, secant, evals)
    effective = np.where(flat, 0.0, effective)
    top = float(max(top, effective.max()))
    rank = int(np.sum(effective > rank_rtol * max(top, np.finfo(float).tiny)))
    smallest = float(effective.min())
    std_deg = float(np.degrees(np.sqrt(inflation / smallest))) if smallest > 0.0 else None
    condition = top / smallest if smallest > 0.0 else None
    direction = info.least_informed_direction()
    sign_z = None
    if sign_cost_gap is not None:
        sign_z = sign_cost_gap / (2.0 * np.sqrt(max(n_samples, 1)) * inflation)
    evidence = Evidence(
        fisher_eigenvalues=tuple(float(v) for v in evals),
        effective_eigenvalues=tuple(float(v) for v in effective),
        information_rank=rank,
        least_informed_std_deg=std_deg,
        least_informed_direction=tuple(float(v) for v in direction),
        condition_number=condition,
        probe_rises=tuple(float(v) for v in rises),
        flatness_ratios=tuple(float(v) for v in flatness_ratios),
        flat_directions=int(flat.sum()),
        lifted_rank=int(lifted_rank),
        relative_rate_rad_s=float(relative_rate_rad_s),
        min_relative_rate_rad_s=float(min_relative_rate_rad_s),
        sign_cost_gap=None if sign_cost_gap is None else float(sign_cost_gap),
        sign_z=None if sign_z is None else float(sign_z),
        sign_z_threshold=float(sign_z_threshold),
        reduced_chi_square=float(reduced_chi_square),
        max_std_deg=float(max_std_deg),
        sign_threshold=float(sign_threshold),
    )
    if relative_rate_rad_s < min_relative_rate_rad_s:
        reasons = (
            f"the segments did not move relative to each other: after fitting one constant rotation between "
            f"the gyroscopes the peak relative rate is {relative_rate_rad_s:.3g} rad/s, below "
            f"{min_relative_rate_rad_s:g} rad/s (docs/theory.md, R1): every axis fits a joint that does not "
            "bend",
        )
        return NOT_IDENTIFIABLE, evidence, reasons
    if rank < 4:
        reasons = (
            f"the cost is flat along {4 - rank} combination(s) of the axes (information rank {rank} of 4; "
            f"a {PROBE_ANGLE_DEG:g} deg step along them leaves the fit unchanged): many axis pairs explain "
            "the data equally well",
        )
        return NOT_IDENTIFIABLE, evidence, reasons
    if std_deg is None or std_deg > max_std_deg:
        shown = "no information" if std_deg is None else f"a standard deviation of {std_deg:.3g} deg"
        reasons = (
            f"the motion barely informs one combination of the axes: the least-informed direction has "
            f"{shown}, above the {max_std_deg:g} deg limit",
        )
        return NOT_IDENTIFIABLE, evidence, reasons
    resolved = (
        sign_cost_gap is not None
        and sign_z is not None
        and sign_cost_gap / inflation >= sign_threshold
        and sign_z >= sign_z_threshold
    )
    if not resolved:
        gap = (
            "not evaluated (no accelerometer)"
            if sign_cost_gap is None
            else f"{abs(sign_cost_gap):.3g}, {0.0 if sign_z is None else abs(sign_z):.2g} standard deviations"
            + (" in favour of the pairing in `alternative`" if sign_cost_gap < 0.0 else "")
        )
        reasons = (
            f"the axes are locally well determined (least-informed direction {std_deg:.3g} deg), but the "
            f"two sign pairings (j1, j2) and (j1, -j2) fit almost equally well (cost difference {gap}; "
            f"needs {sign_threshold:g} and {sign_z_threshold:g} standard deviations): the accelerometer "
            "does not separate them, as when the axis stays horizontal",
        )
        return UP_TO_SIGN, evidence, reasons
    reasons = (
        f"one distinct minimum: the least-informed direction is known to {std_deg:.3g} deg and the other "
        f"sign pairing costs {sign_cost_gap:.3g} more ({sign_z:.3g} times its spread if both pairings "
        "fitted equally)",
    )
    return UNIQUE, evidence, reasons


def effective_inverse(info: TangentInformation, evidence: Evidence) -> np.ndarray | None:
    """Inverse of the information with its effective eigenvalues (4 x 4, rad^2); None if one is flat."""
    effective = np.asarray(evidence.effective_eigenvalues)
    if np.any(effective <= 0.0):
        return None
    return (info.eigenvectors / effective) @ info.eigenvectors.T


def axis_std_deg(info: TangentInformation, evidence: Evidence) -> tuple[float, float] | None:
    """Cramer-Rao standard deviations of the angle errors of j1 and j2, degrees.

    Built from the effective eigenvalues (:func:`effective_inverse`) and scaled by the reduced
    chi-square when that exceeds 1; None if any direction is flat.
    """
    inverse = effective_inverse(info, evidence)
    if inverse is None:
        return None
    cov = inverse * max(1.0, evidence.reduced_chi_square)
    return (
        float(np.degrees(np.sqrt(np.trace(cov[:2, :2])))),
        float(np.degrees(np.sqrt(np.trace(cov[2:, 2:])))),
    )
