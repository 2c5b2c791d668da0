"""A start or an end of a recording that does not fit the hinge at all (IMUs put on or taken off).

Recordings often begin before the IMUs sit on their segments and end after they come off; in
between the calibration motion fits a hinge. The handling in those ends pairs two motions that have
nothing to do with each other, and their gyroscope residuals are hundreds of times those of the
motion itself: on the rigid development recordings with IMU 2's first 10 s replaced by its motion of
another time, the per-window median of ``(|P1 w1| - |P2 w2|)^2`` rose to 790-8,600 times the
trial's median window (THEORY.md section 2), against at most 8.4 times anywhere in the recordings
as they are, with glitches, or with a clock that runs fast. That part turned the verdict to "not
identifiable".

At the estimated axes, the trial is cut into windows of :data:`WINDOW_S`; the leading and trailing
runs of windows whose median squared gyroscope residual exceeds :data:`UNFIT_RATIO` times the median
window's are the unfit ends, when together they hold at most :data:`MAX_UNFIT_FRACTION` of the
trial. Medians, so that a glitch or a knock does not make a window unfit.

On soft mounts and on joints whose rate magnitudes repeat, the gyroscope residual of such an end
can stay within a few times the typical window's (2-14 times on the foam development recordings
with the same 10 s replaced). The relative orientation still shows it:
:func:`find_unfit_ends_in_orientation` takes the per-window median angle between the axis as the two
sensors see it at the orientation cross-check's hinge (:attr:`CrossCheck.window_misalignment_deg`).
There the replaced start is 3.3-24 times the median window, against at most 2.3 times anywhere in
the six recordings as they are. A run starts at the trial's first (last) window, above
:data:`ORIENTATION_UNFIT_RATIO`, and goes on while the windows stay above
:data:`ORIENTATION_FIT_RATIO`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from estimation.geometry import cross

#: Length of the windows, s.
WINDOW_S = 2.0

#: A window is unfit when its median squared gyroscope residual exceeds this multiple of the median
#: window's.
UNFIT_RATIO = 30.0

#: Unfit ends that hold more of the trial than this are not left out: the trial as a whole does not
#: fit a hinge.
MAX_UNFIT_FRACTION = 0.4

#: Fewer windows than this are not examined.
MIN_WINDOWS = 5

#: An unfit end in the relative orientation starts at a window whose median misalignment exceeds this
#: multiple of the median window's ...
ORIENTATION_UNFIT_RATIO = 4.0

#: ... and goes on while it exceeds this multiple (at most 2.3 in the development recordings as they
#: are; 3.3-21.8 in the stretch replaced by another time's motion, on the recordings and simulated).
ORIENTATION_FIT_RATIO = 2.5


@dataclasses.dataclass(frozen=True)
class UnfitEnds:
    """The rows of a trial that fit the hinge: ``start .. stop - 1``.

    Attributes
    ----------
    start, stop : int
        First row kept and one past the last.
    ratio : float
        Least window ratio in the unfit ends (median squared residual over the median window's).
    measure : str
        What the ratio compares: ``"gyroscope residual"`` or ``"orientation misalignment"``.
    """

    start: int
    stop: int
    ratio: float
    measure: str = "gyroscope residual"


def find_unfit_ends(
    gyr1: np.ndarray, gyr2: np.ndarray, j1: np.ndarray, j2: np.ndarray, sampling_rate_hz: float
) -> UnfitEnds | None:
    """The unfit start and end of a trial at the axes (module docstring); None without them.

    Parameters
    ----------
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rates with the biases removed, rad/s.
    j1, j2 : ndarray, shape (3,)
        Unit axes in each sensor's frame.
    sampling_rate_hz : float
    """
    n = gyr1.shape[0]
    window = max(1, int(round(WINDOW_S * sampling_rate_hz)))
    n_windows = n // window
    if n_windows < MIN_WINDOWS:
        return None
    p1 = np.linalg.norm(cross(gyr1[: n_windows * window], j1), axis=1)
    p2 = np.linalg.norm(cross(gyr2[: n_windows * window], j2), axis=1)
    medians = np.median(((p1 - p2) ** 2).reshape(n_windows, window), axis=1)
    typical = float(np.median(medians))
    if not typical > 0.0:
        return None
    unfit = medians > UNFIT_RATIO * typical
    leading = int(np.argmin(unfit)) if not unfit.all() else n_windows
    trailing = int(np.argmin(unfit[::-1])) if not unfit.all() else n_windows
    if leading == 0 and trailing == 0:
        return None
    start = leading * window
    stop = n if trailing == 0 else (n_windows - trailing) * window
    if stop - start < (1.0 - MAX_UNFIT_FRACTION) * n:
        return None
    ends = np.r_[medians[:leading], medians[n_windows - trailing :]] if trailing else medians[:leading]
    return UnfitEnds(start=start, stop=stop, ratio=float(ends.min() / typical))


def _leading_run(ratios: np.ndarray) -> int:
    """How many windows from the first form an unfit run (hysteresis).

    The run starts above :data:`ORIENTATION_UNFIT_RATIO` and goes on while the ratio stays above
    :data:`ORIENTATION_FIT_RATIO`.
    """
    if ratios.size == 0 or not ratios[0] > ORIENTATION_UNFIT_RATIO:
        return 0
    below = np.flatnonzero(ratios <= ORIENTATION_FIT_RATIO)
    return int(below[0]) if below.size else ratios.size


def find_unfit_ends_in_orientation(
    edges_s: np.ndarray, misalignment_deg: np.ndarray, time_s: np.ndarray
) -> UnfitEnds | None:
    """The unfit start and end in the relative orientation (module docstring); None without them.

    Parameters
    ----------
    edges_s : ndarray, shape (K + 1,)
        Window edges, s (:attr:`CrossCheck.window_edges_s`).
    misalignment_deg : ndarray, shape (K,)
        Median misalignment per window, degrees (:attr:`CrossCheck.window_misalignment_deg`).
    time_s : ndarray, shape (N,)
        The trial's time stamps, s: the rows of the kept part.
    """
    medians = np.asarray(misalignment_deg, dtype=np.float64)
    n_windows = medians.size
    if n_windows < MIN_WINDOWS:
        return None
    typical = float(np.median(medians))
    if not typical > 0.0:
        return None
    ratios = medians / typical
    leading, trailing = _leading_run(ratios), _leading_run(ratios[::-1])
    if leading == 0 and trailing == 0 or leading + trailing >= n_windows:
        return None
    time_s = np.asarray(time_s, dtype=np.float64)
    start = int(np.searchsorted(time_s, edges_s[leading], side="left")) if leading else 0
    stop = (
        int(np.searchsorted(time_s, edges_s[n_windows - trailing], side="left")) if trailing else time_s.size
    )
    if stop - start < (1.0 - MAX_UNFIT_FRACTION) * time_s.size:
        return None
    flagged = np.r_[ratios[:leading], ratios[n_windows - trailing :]]
    return UnfitEnds(start=start, stop=stop, ratio=float(flagged.min()), measure="orientation misalignment")
