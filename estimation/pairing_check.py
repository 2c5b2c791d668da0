"""Does the estimate depend on how the two IMUs' samples are paired? (short trials, unsynchronised clocks).

Why
---
The constraints pair IMU 1's sample ``k`` with IMU 2's sample ``k``. Where the IMUs' clocks are
offset, the search for the offset (:mod:`estimation.pairing`) looks at the estimated axes, and on a
short trial on soft mounts the offset can turn those far from the truth while the mounts' motion
hides it from the search: with IMU 2 100 ms late, 8 of 24 simulated soft-mount `random_3d` trials of
5-8 s came out `unique` or `up_to_sign` 21-68 deg off at stds of 1.8-5.6 deg (30 ms: four, 8-31 deg
off at 1.5-3.9 deg), and no offset was found. On trials that short, the orientation cross-check does
not determine the axes either, so nothing checked them.

What
----
Where the hinge model is violated and the offset was searched for (``time_offset_s="auto"``) but no
re-pairing was kept, and the orientation cross-check does not check the axes (not available),
:class:`estimation.HingeAxisProblem` fits the trial again with IMU 2's samples
shifted, the pairing fixed: by :data:`PAIRING_STEP_S` either way, further step by step while
the fit improves, and at the shift where the least gyroscope cost over all axes is lowest
(:func:`check_pairing`). A shifted fit that explains the gyroscopes better than the
estimate (a lower RMS residual) with axes that move by more than :data:`PAIRING_K_SIGMA`
combined standard deviations and :data:`PAIRING_MIN_DEG` (:func:`estimation.refit_comparison.compare_fits`)
makes the estimate depend on the pairing: each std then includes that axis' angle (in quadrature),
and the verdict becomes ``"not_identifiable"`` where that exceeds ``max_std_deg``. Where the best
shifted fit leaves half the estimate's mean squared gyroscope residual or less
(:attr:`PairingCheck.candidate`), IMU 2 is re-paired near its shift instead, where that is kept
(:func:`estimation.pairing.repair_at_shift`); for an estimate that does not identify the axes,
which has no std to widen, only that re-pairing counts, where it identifies them. Measured in
docs/estimation.md ("A fit that depends on how the samples are paired").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from estimation.refit_comparison import compare_fits
from estimation.result import AxisEstimate
from estimation.time_offset import MAX_TIME_OFFSET_S, OFFSET_COST_RATIO, SUSPECT_COST_RATIO

#: Step of IMU 2's shift between the second fits, s (rounded to whole samples, at least one).
PAIRING_STEP_S = 0.02

#: Farthest shift tried either way, s (the reach of the search for an offset at the axes).
PAIRING_REACH_S = MAX_TIME_OFFSET_S

#: The estimate depends on the pairing when an axis moves by more than this many combined stds ...
PAIRING_K_SIGMA = 3.0

#: ... and by more than this, degrees (as :data:`estimation.band_check.BAND_MIN_DEG`).
PAIRING_MIN_DEG = 1.0


@dataclasses.dataclass(frozen=True)
class PairingProbe:
    """The estimate against one fit of the trial with IMU 2's samples shifted.

    Attributes
    ----------
    shift_s : float
        IMU 2's shift, s (positive: its samples paired later ones of IMU 1's, as a lagging clock's).
    gyr_rms_ratio : float
        The shifted fit's gyroscope RMS residual over the estimate's (below 1: it fits better).
    angle_deg : tuple of 2 floats
        Angle between the two fits' j1 and between their j2, degrees (sign-agnostic).
    limit_deg : tuple of 2 floats or None
        :data:`PAIRING_K_SIGMA` times each axis' combined std, degrees; None where the shifted fit
        does not identify the axes.
    identifiability : str
        The shifted fit's verdict.
    counts : bool
        Whether this fit makes the estimate depend on the pairing: it fits better and an angle exceeds
        its limit and :data:`PAIRING_MIN_DEG`.
    """

    shift_s: float
    gyr_rms_ratio: float
    angle_deg: tuple[float, float]
    limit_deg: tuple[float, float] | None
    identifiability: str
    counts: bool

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable values."""
        return {
            "shift_s": self.shift_s,
            "gyr_rms_ratio": self.gyr_rms_ratio,
            "angle_deg": list(self.angle_deg),
            "limit_deg": None if self.limit_deg is None else list(self.limit_deg),
            "identifiability": self.identifiability,
            "counts": self.counts,
        }


@dataclasses.dataclass(frozen=True)
class PairingCheck:
    """The estimate against the trial fitted with IMU 2's samples shifted either way.

    Attributes
    ----------
    probes : tuple of PairingProbe
        One per shift fitted, in ascending order of the shift.
    depends : bool
        Whether any probe counts: the estimate depends on how the samples are paired.
    """

    probes: tuple[PairingProbe, ...]
    depends: bool

    @property
    def decisive(self) -> PairingProbe | None:
        """The counting probe whose axes moved furthest; None where none counts."""
        counting = [probe for probe in self.probes if probe.counts]
        return max(counting, key=lambda probe: max(probe.angle_deg)) if counting else None

    @property
    def candidate(self) -> PairingProbe | None:
        """A clock offset to try: the best-fitting probe, where it fits clearly better.

        Clearly: it leaves :data:`estimation.time_offset.OFFSET_COST_RATIO` of the estimate's mean
        squared gyroscope residual or less. None otherwise.
        """
        if not self.probes:
            return None
        best = min(self.probes, key=lambda probe: probe.gyr_rms_ratio)
        return best if best.gyr_rms_ratio**2 <= OFFSET_COST_RATIO else None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable values."""
        return {"probes": [probe.to_dict() for probe in self.probes], "depends": self.depends}


def check_pairing(
    estimate: AxisEstimate,
    fit_shifted: Callable[[int], AxisEstimate],
    sampling_rate_hz: float,
    n_samples: int,
    lifted_shift: int | None = None,
) -> PairingCheck:
    """:class:`PairingCheck` of ``estimate`` against fits of its trial with IMU 2 shifted.

    Each way, IMU 2 is shifted by :data:`PAIRING_STEP_S`, then further step by step while the fit
    explains the gyroscopes better than the one before (a lower RMS residual), up to
    :data:`PAIRING_REACH_S` and a quarter of the trial (as the search at the axes). ``lifted_shift``,
    the shift where the least gyroscope cost over all axes is lowest (:func:`lifted_probe_shift`), is
    fitted too where it lies within that reach and the steps did not reach it: the residual at the
    estimate's pairing can first rise with the shift and fall only beyond (a 5 s skin-mount trial
    with IMU 2 100 ms late fitted worse at 20 ms either way, and better at the lifted cost's 80 ms).
    A fit that explains them better than ``estimate`` and whose axes move beyond their limits
    (:func:`estimation.refit_comparison.compare_fits` with :data:`PAIRING_K_SIGMA` and
    :data:`PAIRING_MIN_DEG`) counts. A trial too short for one step gets no probes.

    Parameters
    ----------
    estimate : AxisEstimate
    fit_shifted : callable
        ``fit_shifted(k)``: the trial fitted with IMU 1's sample ``i`` paired with IMU 2's ``i + k``.
    sampling_rate_hz : float
    n_samples : int
        Samples of the trial.
    lifted_shift : int, optional
        IMU 2's shift in samples (positive: its samples lag) to fit as well.
    """
    step = max(1, int(round(PAIRING_STEP_S * sampling_rate_hz)))
    reach = pairing_reach_samples(sampling_rate_hz, n_samples)
    probes = []
    fitted = set()
    for way in (-1, 1):
        previous, shift = estimate.gyr_rms_rad_s, way * step
        while abs(shift) <= reach:
            fit = fit_shifted(shift)
            fitted.add(shift)
            probes.append(_probe(estimate, fit, shift / sampling_rate_hz))
            if not fit.gyr_rms_rad_s < previous:
                break
            previous, shift = fit.gyr_rms_rad_s, shift + way * step
    if lifted_shift is not None and 0 < abs(lifted_shift) <= reach and lifted_shift not in fitted:
        probes.append(_probe(estimate, fit_shifted(lifted_shift), lifted_shift / sampling_rate_hz))
    probes.sort(key=lambda probe: probe.shift_s)
    return PairingCheck(probes=tuple(probes), depends=any(probe.counts for probe in probes))


def pairing_reach_samples(sampling_rate_hz: float, n_samples: int) -> int:
    """Farthest shift of IMU 2 the check fits, samples: :data:`PAIRING_REACH_S`, a quarter of the trial."""
    return min(int(round(PAIRING_REACH_S * sampling_rate_hz)), n_samples // 4)


def lifted_probe_shift(lifted_costs: np.ndarray) -> int | None:
    """The shift to fit besides the steps, from the least cost over all axes at each shift.

    ``lifted_costs`` (2 S + 1,): :func:`estimation.time_offset.lifted_shift_costs` at shifts
    ``-S .. S``. Its lowest entry, where that lies inside the span and lowers the cost to
    :data:`estimation.time_offset.SUSPECT_COST_RATIO` of the unshifted one or less; None otherwise.
    """
    reach = (lifted_costs.size - 1) // 2
    best = int(np.argmin(lifted_costs))
    inside = 0 < best < lifted_costs.size - 1 and best != reach
    if not inside or not lifted_costs[best] <= SUSPECT_COST_RATIO * lifted_costs[reach]:
        return None
    return best - reach


def _probe(estimate: AxisEstimate, fit: AxisEstimate, shift_s: float) -> PairingProbe:
    move = compare_fits(estimate, fit, PAIRING_K_SIGMA, PAIRING_MIN_DEG)
    ratio = fit.gyr_rms_rad_s / estimate.gyr_rms_rad_s if estimate.gyr_rms_rad_s > 0.0 else 1.0
    return PairingProbe(
        shift_s=float(shift_s),
        gyr_rms_ratio=float(ratio),
        angle_deg=move.angle_deg,
        limit_deg=move.limit_deg,
        identifiability=fit.identifiability,
        counts=bool(move.exceeds and ratio < 1.0),
    )


def pairing_reason(check: PairingCheck) -> str:
    """What the estimate says when it depends on how the samples are paired (``check.depends``)."""
    probe = check.decisive
    a1, a2 = probe.angle_deg
    limits = (
        "while that fit does not identify the axes"
        if probe.limit_deg is None
        else f"more than {PAIRING_K_SIGMA:g} times their combined standard deviations "
        f"({probe.limit_deg[0]:.2g} / {probe.limit_deg[1]:.2g} deg)"
    )
    return (
        f"the estimate depends on how the two IMUs' samples are paired: with IMU 2's samples shifted "
        f"by {1e3 * probe.shift_s:+.3g} ms, the gyroscopes fit better (RMS residual "
        f"{probe.gyr_rms_ratio:.2f} times this fit's) and j1 and j2 move by {a1:.2g} and {a2:.2g} deg, "
        f"{limits}. A clock offset between the IMUs that the search could not place may have turned the "
        "axes, and the orientation cross-check could not check them; the standard deviations include "
        "the difference. If the clocks are synchronised, pass "
        "EstimationOptions.time_offset_s=0 (CLI --time-offset-s 0); otherwise synchronise them or "
        "record a longer motion"
    )
