"""An offset between the IMUs' clocks that changes during the recording: found and removed in segments.

:mod:`estimation.time_offset` removes one shift for the whole recording. An IMU on a radio link that
drops samples, merged with the other by sample number, lags by more after each drop; an IMU whose
clock runs 0.2 % fast drifts by one sample every 500. On the development recordings, three samples
dropped half-way moved the axes by up to 3.1 deg, a 0.2 % fast clock by up to 5.6 deg, and no single
shift removes either.

At the estimated axes, each sample's normalised squared gyroscope residual is evaluated with IMU 2
shifted by ``s = -S .. S`` samples against IMU 1 (``S`` covers
:data:`estimation.time_offset.MAX_TIME_OFFSET_S`) and summed over windows of :data:`WINDOW_S`. A
window shows its own shift when it is the best single shift of the trial (a window at rest, whose
cost hardly changes with the shift, only where a window in motion shows that shift too: the best
single shift of a trial with two segments can lie between their shifts), or when it lowers the
window's cost to :data:`WINDOW_COST_RATIO` of the single shift's at a shift inside the range; every
other window (slow motion, where a sample of shift hardly shows) takes the shift of the window
before or after it that shows one, whichever fits it better. A one-window excursion that returns to
the shift before it is dropped: a clock error does not undo itself, while skin and soft mounts make
single windows fit better at another shift by chance. Each change is then placed to the sample
between its two windows, where the summed costs of the two shifts cross. IMU 2 is re-paired segment
by segment (:func:`estimation.time_offset.repaired_trial`): whole samples only, so no interpolation
alters the data; within a drifting segment the pairing is up to half a sample off, as with one
shift.

No simulated trial without a clock error (the six paper and rich motions, 4 seeds, rigid, foam and
skin mounts: 72 trials) gives segments at the true axes.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from estimation.time_offset import axis_search_samples, perpendicular_rates

#: Length of the windows that each get a shift, s.
WINDOW_S = 5.0

#: A window's own best shift replaces the best single shift when it lowers the window's gyroscope cost
#: to this fraction or less (as :data:`estimation.time_offset.OFFSET_COST_RATIO` for the whole trial).
WINDOW_COST_RATIO = 0.5

#: Fewer windows than this are not split.
MIN_WINDOWS = 4


@dataclasses.dataclass(frozen=True)
class ClockSegments:
    """Where IMU 2's shift against IMU 1 changes during a trial.

    Attributes
    ----------
    segments : tuple of (int, int)
        ``(first_row, shift_samples)``: from IMU 1's row ``first_row`` of the trial on (the first
        segment starts at 0), IMU 1's sample ``k`` belongs with IMU 2's sample ``k + shift_samples``.
    cost_ratio : float
        Gyroscope cost at the estimated axes with the segments' shifts over the cost with the best
        single shift.
    """

    segments: tuple[tuple[int, int], ...]
    cost_ratio: float

    def describe(self, sampling_rate_hz: float) -> str:
        """The segments in words: ``"+0 samples from 0 s, +3 from 33.1 s"``."""
        parts = [
            f"{shift:+d}" + (" samples" if i == 0 else "") + f" from {row / sampling_rate_hz:.4g} s"
            for i, (row, shift) in enumerate(self.segments)
        ]
        return ", ".join(parts)


def _sample_costs(a, b, weight, rows: slice, shift: int) -> np.ndarray:
    """``weight_k (a_k - b_(k+shift))^2`` for ``k`` in ``rows`` (all partners inside the trial)."""
    return weight[rows] * (a[rows] - b[rows.start + shift : rows.stop + shift]) ** 2


def find_clock_segments(
    gyr1: np.ndarray,
    gyr2: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    gyr_noise_rad_s: float,
    sampling_rate_hz: float,
) -> ClockSegments | None:
    """The segments of different shift that the gyroscope constraint shows at the axes; None if one shift.

    Parameters
    ----------
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rates with the biases removed, rad/s (IMU 2 already shifted by any single offset).
    j1, j2 : ndarray, shape (3,)
        Unit axes in each sensor's frame.
    gyr_noise_rad_s : float
        White-noise std of each rate component, rad/s (the residuals' variances, THEORY.md section 3).
    sampling_rate_hz : float

    Returns
    -------
    ClockSegments or None
        None when the windows that show their shift (the best single shift, or one inside the range
        that lowers their cost to :data:`WINDOW_COST_RATIO` of the single shift's) show one shift,
        when the segments would not lower the cost, or when the trial holds fewer than
        :data:`MIN_WINDOWS` windows beyond the search range at each end. Each other window takes the
        shift of the window before or after it that shows one, whichever fits it better.
    """
    n = gyr1.shape[0]
    max_shift = axis_search_samples(sampling_rate_hz)
    window = max(1, int(round(WINDOW_S * sampling_rate_hz)))
    n_windows = (n - 2 * max_shift) // window
    if n_windows < MIN_WINDOWS:
        return None
    a, b, weight = perpendicular_rates(gyr1, gyr2, j1, j2, gyr_noise_rad_s)
    rows = slice(max_shift, max_shift + n_windows * window)
    shifts = np.arange(-max_shift, max_shift + 1)
    costs = np.stack(
        [_sample_costs(a, b, weight, rows, int(s)).reshape(n_windows, window).sum(axis=1) for s in shifts],
        axis=1,
    )
    single = int(np.argmin(costs.sum(axis=0)))
    best = np.argmin(costs, axis=1)
    lowest = costs[np.arange(n_windows), best]
    # A best shift at the end of the range is no minimum: the cost may fall further beyond it.
    interior = (best > 0) & (best < shifts.size - 1)
    confident = interior & (lowest <= WINDOW_COST_RATIO * costs[:, single])
    # A window at rest fits every shift alike: it shows the single shift only where a window in motion
    # shows it too (the best single shift of a trial with two segments can lie between their shifts).
    informative = lowest <= WINDOW_COST_RATIO * np.median(costs, axis=1)
    at_single = best == single
    agrees = at_single & (informative | np.any(informative & at_single))
    anchors = np.flatnonzero(confident | agrees)
    if anchors.size == 0:
        return None
    # Each other window (slow motion, where a sample of shift hardly shows) takes the shift of the
    # window before or after it that shows one, whichever fits it better.
    windows = np.arange(n_windows)
    later = np.minimum(np.searchsorted(anchors, windows), anchors.size - 1)
    earlier = np.where(anchors[later] > windows, np.maximum(later - 1, 0), later)
    options = np.stack([best[anchors[earlier]], best[anchors[later]]], axis=1)
    choice = np.argmin(costs[windows[:, None], options], axis=1)
    path = options[windows, choice]
    # A clock error does not undo itself: a one-window excursion that returns to the shift before it
    # is an artifact of the data (skin or soft mounts), not a change of offset.
    excursion = np.flatnonzero((path[:-2] == path[2:]) & (path[1:-1] != path[:-2])) + 1
    path[excursion] = path[excursion - 1]
    if np.all(path == path[0]):
        return None  # one shift throughout: estimation.time_offset's
    segments = [(0, int(shifts[path[0]]))]
    for index in np.flatnonzero(np.diff(path)) + 1:
        before, after = int(shifts[path[index - 1]]), int(shifts[path[index]])
        # Between the two windows, after the change before (the changes stay in order).
        start = max(rows.start + (index - 1) * window, segments[-1][0] + 1)
        span = slice(start, rows.start + (index + 1) * window)
        first = _sample_costs(a, b, weight, span, before)
        second = _sample_costs(a, b, weight, span, after)
        # Change at offset c: first[:c] + second[c:], for c = 0 .. 2 windows.
        split = np.concatenate([[0.0], np.cumsum(first)]) + np.concatenate(
            [np.cumsum(second[::-1])[::-1], [0.0]]
        )
        segments.append((int(span.start + np.argmin(split)), after))
    ratio = float(costs[windows, path].sum()) / float(costs[:, single].sum())
    return ClockSegments(segments=tuple(segments), cost_ratio=ratio) if ratio < 1.0 else None
