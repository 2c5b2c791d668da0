"""Does the estimate depend on the frequency band it is fitted in? (soft mounts, short trials).

Why
---
A sensor on a soft mount turns on it (:mod:`design.mounting`: skin at about 5 Hz, foam at 10 Hz, and
slow drift), and on a short trial whose joint moves little, that relative rotation of the two sensors
can outweigh the joint's. The constraint estimate then fits a "hinge" to the mounts' motion: on 5-8 s
of soft-mount `random_3d` it came out `unique` 30-82 deg off at stds of 2-4 deg (error over std up to
36), and no statistic of the fit showed it. Their own block jackknife, the orientation cross-check's
residual and the hinge quality were all alike on such trials and on good ones. The mounts' motion is
not that of the joint in one respect: its rates lie higher in frequency. Fitted again with the
low-pass cutoff halved, those trials moved by 46-67 deg (and came out 5-21 deg off), while good trials
moved by a fraction of their standard deviations.

What
----
Where the axis wander counts in the stds (the residuals show the hinge model violated and the
orientation cross-check sees the sensors move on their mounts) and the axes are identified, the
trial is solved again with half the cutoff (:meth:`estimation.HingeAxisProblem.solve`; no check
below :data:`MIN_LOW_CUTOFF_HZ`). Each axis' angle between the two estimates is compared with
:data:`BAND_K_SIGMA` times the two estimates' combined standard deviation, and with
:data:`BAND_MIN_DEG`. Where it exceeds both on either axis, the estimate is taken to depend on the
band: each standard deviation then includes that axis' angle (added in quadrature), and the verdict
becomes ``"not_identifiable"`` where that exceeds ``max_std_deg``. Measured in docs/estimation.md
("A fit that depends on the frequency band").
"""

from __future__ import annotations

import dataclasses
from typing import Any

from estimation.refit_comparison import compare_fits
from estimation.result import AxisEstimate

#: Cutoffs below which no band check runs: half of it would be below this, Hz.
MIN_LOW_CUTOFF_HZ = 1.5

#: The estimates differ when an axis moves by more than this many combined standard deviations.
BAND_K_SIGMA = 3.0

#: ... and by more than this, degrees: a joint that is not an exact hinge moves between the bands too
#: (0.1-0.2 deg for the knee-like joint of :mod:`design.joints` on rigid mounts, at stds of 0.03-0.1
#: deg), the fits to the mounts' motion by 12-67 deg.
BAND_MIN_DEG = 1.0


@dataclasses.dataclass(frozen=True)
class BandCheck:
    """The estimate compared with the same trial fitted at half the low-pass cutoff.

    Attributes
    ----------
    cutoff_hz : float
        The estimate's low-pass cutoff, Hz.
    low_cutoff_hz : float
        The cutoff of the second fit, Hz.
    angle_deg : tuple of 2 floats
        Angle between the two fits' j1 and between their j2, degrees (sign-agnostic).
    limit_deg : tuple of 2 floats or None
        :data:`BAND_K_SIGMA` times the combined standard deviation of each axis, degrees; None when
        the second fit did not identify the axes.
    depends : bool
        Whether the estimate depends on the band (an angle above its limit, or a second fit that does
        not identify the axes while the angles exceed the estimate's own limit).
    low_identifiability : str
        The second fit's verdict.
    """

    cutoff_hz: float
    low_cutoff_hz: float
    angle_deg: tuple[float, float]
    limit_deg: tuple[float, float] | None
    depends: bool
    low_identifiability: str

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable values."""
        return {
            "cutoff_hz": self.cutoff_hz,
            "low_cutoff_hz": self.low_cutoff_hz,
            "angle_deg": list(self.angle_deg),
            "limit_deg": None if self.limit_deg is None else list(self.limit_deg),
            "depends": self.depends,
            "low_identifiability": self.low_identifiability,
        }


def low_cutoff_hz(cutoff_hz: float | None) -> float | None:
    """Half the estimate's cutoff, Hz; None where there is none or half would be below the floor."""
    if cutoff_hz is None or 0.5 * cutoff_hz < MIN_LOW_CUTOFF_HZ:
        return None
    return 0.5 * cutoff_hz


def compare_bands(estimate: AxisEstimate, low: AxisEstimate, low_cutoff: float) -> BandCheck:
    """:class:`BandCheck` of ``estimate`` against ``low``, the same trial fitted at ``low_cutoff`` Hz.

    :func:`estimation.refit_comparison.compare_fits` with :data:`BAND_K_SIGMA` and
    :data:`BAND_MIN_DEG` (the nearer pairing counts where either fit is ``"up_to_sign"``).
    """
    move = compare_fits(estimate, low, BAND_K_SIGMA, BAND_MIN_DEG)
    return BandCheck(
        cutoff_hz=float(estimate.lowpass_hz),
        low_cutoff_hz=float(low_cutoff),
        angle_deg=move.angle_deg,
        limit_deg=move.limit_deg,
        depends=move.exceeds,
        low_identifiability=low.identifiability,
    )


def band_reason(check: BandCheck) -> str:
    """What the estimate says when it depends on the band it is fitted in."""
    a1, a2 = check.angle_deg
    limits = (
        "while the second fit does not identify the axes"
        if check.limit_deg is None
        else f"more than {BAND_K_SIGMA:g} times their combined standard deviations "
        f"({check.limit_deg[0]:.2g} / {check.limit_deg[1]:.2g} deg)"
    )
    return (
        f"the estimate depends on the frequency band it is fitted in: low-passed at "
        f"{check.low_cutoff_hz:.3g} Hz instead of {check.cutoff_hz:.3g} Hz, j1 and j2 move by {a1:.2g} "
        f"and {a2:.2g} deg, {limits}. The sensors' motion on their mounts, whose rates lie above the "
        "joint's, rather than the joint seems to drive the fit (a short trial on soft mounts with "
        "little joint motion); the standard deviations include the difference. Record a longer motion "
        "with more flexion of the joint, or fix the sensors more rigidly"
    )
