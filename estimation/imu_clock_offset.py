"""The clock offset between two IMUs recorded in separate files, searched for over their whole spans.

IMUs that log on their own clocks (two phones, loggers started by hand) stamp the same instant with
times that differ by anything from milliseconds to minutes. :func:`search_clock_offset` (for two
recordings: :func:`estimation.imu_pair.find_clock_offset`) finds that offset from the gyroscopes
alone, before any axis is known: for every lag that leaves the two recordings overlapping by at
least ``min_overlap_s``, the least gyroscope cost over all axes of the lifted problem (THEORY.md
section 6; :func:`estimation.time_offset.lifted_shift_costs` does the same within one trial, for
shifts of up to 5 s), relative to the rates' own power:

    c(L) = min_z sum_k (g_k(L)' z)^2 / sum_k (|w1_k|^2 + |w2_(k+L)|^2)^2,

where ``g_k(L)' z = |w1_k x j1|^2 - |w2_(k+L) x j2|^2`` for the lifted axes ``z`` (THEORY.md section 2,
the gyroscope constraint). At the lag that pairs the samples of a hinge, ``c`` is the noise's and the
mount's share of the rates' power (below 0.02 on the development recordings); at other lags it
stays near a level set by how richly the IMUs turn (0.003-0.07 on those recordings, 0.07-0.2 on
simulated random motion).

The rates are smoothed (:data:`SMOOTHING_S`), and every lag evaluated on every k-th smoothed
sample by FFT cross-correlations of their quadratic monomials; then every sample's lag near the
best on the smoothed rates at the full rate, on at most :data:`FINE_PAIRS` pairs. The offset is the
vertex of a parabola through the best lag and its neighbours; the estimator's
``time_offset_s="auto"`` places it more finely at the axes. The lag chosen is the deepest dip of the
cost below its running median over +-:data:`BASELINE_S` (the costs drift with the overlap's content,
by a factor 2 over a minute on the development recordings). It counts as found when the dip is
clear (:attr:`ClockOffset.found`): a hinge that fits badly at a typical lag, a deep dip, well above
the depth's spread over the other lags, and no other dip of half its depth; a motion that repeats
itself (gait, held poses) pairs almost as well one period later, and that is said rather than
guessed. Over long overlaps the first and last quarter are searched again for the clocks' drift
(:func:`_drift`). The rates given should have their biases removed
(:func:`estimation.imu_pair.find_clock_offset` does, from each recording's rest). See
docs/data_model.md, "Separate clocks".
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Any

import numpy as np
from scipy import fft as sp_fft

from estimation.exceptions import TrialError
from estimation.moments import quadratic_monomials
from estimation.time_offset import PAIR_MAPS, lifted_minimum

logger = logging.getLogger("estimation.formats")

__all__ = ["ClockOffset", "search_clock_offset"]

#: The rates are smoothed by two moving means of this length before the search, s: a soft mount's
#: wobble (10.5 Hz on foam) then keeps 0.2 % of its amplitude, a limb's motion below 3 Hz 74 % or more.
SMOOTHING_S = 0.1

#: The coarse stage takes every k-th smoothed sample, half the smoothing length apart, or more where
#: the recordings would otherwise exceed this many samples (an hour at 1 kHz: every 36th).
MAX_COARSE_SAMPLES = 100_000

#: Pairs the fine stage evaluates per lag (every k-th pair of the overlap where it holds more).
FINE_PAIRS = 50_000

#: Lags the coarse stage evaluates at once (bounds the (lags, 13, 13) moment matrices to 22 MB).
LAG_CHUNK = 16_384

#: Relative costs below this are rounding error (the lifted cost is a difference of terms of order 1).
ROUNDING_COST = 1e-10

#: The clocks' drift is measured where the recordings overlap by at least this long, s (100 ppm
#: moves the pairing by 1.2 samples at 100 Hz over it) ...
MIN_DRIFT_OVERLAP_S = 120.0

#: ... from the lags of the overlap's first and last this much (a quarter each) ...
DRIFT_WINDOW_FRACTION = 0.25

#: ... each searched within what a drift of up to this allows, ppm (crystal clocks drift by 10-100
#: ppm; a 1 % difference of rates is refused before, as two sampling rates); two lags farther apart
#: than it allows are taken for a window that misled, and no drift is applied.
MAX_DRIFT_PPM = 2000.0

#: ... where each window's cost is this many times higher :data:`DRIFT_SHARPNESS_S` either side of
#: its lag (rigid mounts: 15-500 times; foam and skin: 1.02-1.6, the lag a few samples uncertain) ...
DRIFT_SHARPNESS = 2.0
DRIFT_SHARPNESS_S = 0.05

#: ... and applied where the two windows' lags differ by this many samples or more: each is found
#: to 0.3 samples or so, and a smaller drift moves the pairing by less than a sample over the whole
#: overlap (10 ppm over 10 min: 0.6 samples at 100 Hz).
MIN_DRIFT_SAMPLES = 1.0

#: Half-width of the running median the depth of a dip is measured from, s.
BASELINE_S = 5.0

#: An offset is found only where its dip is at least this deep: log(baseline / cost), a factor 2
#: (skin-mounted knees walking: 2.5-3.1, at 10 times the depth's noise).
MIN_DEPTH = math.log(2.0)

#: ... and at least this many times the spread of the depth over the other lags (1.4826 MAD).
MIN_DEPTH_OVER_NOISE = 6.0

#: ... and where no other dip reaches this fraction of its depth, or, if one does, where the best
#: cost lies this much deeper still (log 3: three times lower, relative to their baselines).
AMBIGUITY = 0.5
RUNNER_UP_DEPTH = math.log(3.0)

#: An offset is searched for only where a hinge fits the gyroscopes worse than this at a typical
#: lag: where each IMU turns about one axis of its own (a hinge moved one segment at a time), a
#: hinge fits them at any lag (the paper's sequential and planar motions: 2.3e-4 at most on soft
#: mounts, 1e-6 on rigid ones; walking: 1e-3 to 1e-2; the development recordings 2.6e-3 or more).
MIN_TYPICAL_COST = 5e-4

#: Dips closer than this to the best lag belong to its valley, s.
VALLEY_S = 0.25

#: The spread of the depth is taken over lags farther than this from the best one, s: the valley of
#: a limb's motion smoothed by :data:`SMOOTHING_S` is up to a second wide on each side.
NOISE_EXCLUDED_S = 1.0

#: Default least overlap of the two recordings, as a fraction of the shorter one.
MIN_OVERLAP_FRACTION = 0.5


@dataclasses.dataclass(frozen=True)
class ClockOffset:
    """The outcome of :func:`~estimation.imu_pair.find_clock_offset` (:func:`search_clock_offset`).

    Attributes
    ----------
    offset_s : float
        How far IMU 2's time stamps lag IMU 1's for the same instant, s: the ``time_offset_s`` of
        :func:`~estimation.imu_pair.pair_imus`. With a drift measured, the offset at IMU 1's first
        time stamp; without, the best single offset of the overlap (of its middle, where the clocks
        drift apart by less than the search measures).
    drift_ppm : float
        How much faster IMU 2's clock runs than IMU 1's, parts per million: the offset grows by
        ``drift_ppm * 1e-6`` s per s of IMU 1's time (the ``clock_drift_ppm`` of ``pair_imus``).
        0 where the overlap is shorter than :data:`MIN_DRIFT_OVERLAP_S` or does not show it.
    relative_cost : float
        The lifted gyroscope cost at that lag over the rates' power (module docstring), 0 .. 1.
    typical_relative_cost : float
        The median relative cost over all lags searched: how far apart the gyroscopes are at an
        offset that is wrong.
    depth : float
        How far that cost lies below the running median of the costs around it, ``log(median / cost)``.
    depth_noise : float
        The spread of the depth over the lags searched farther than :data:`NOISE_EXCLUDED_S` from the
        best one (1.4826 times its median absolute deviation).
    runner_up_offset_s : float or None
        The offset of the deepest other dip (beyond :data:`VALLEY_S`), s; None if none.
    runner_up_relative_cost, runner_up_depth : float or None
        Its relative cost and depth.
    overlap_s : float
        How long the two recordings overlap at the best lag, s.
    searched_s : tuple of float
        The least and the greatest offset searched, s.
    found : bool
        Whether the offset is clear: a depth of at least :data:`MIN_DEPTH` and
        :data:`MIN_DEPTH_OVER_NOISE` times ``depth_noise``, and no other dip of more than
        :data:`AMBIGUITY` times that depth.
    reason : str
        Why it is not found ("" when found), with what to do.
    gyr1_bias_rad_s, gyr2_bias_rad_s : tuple of float or None
        The gyroscope biases removed before the search (from each recording's rest phases), rad/s;
        None where a recording has no rest (:func:`~estimation.imu_pair.find_clock_offset`).
    """

    offset_s: float
    drift_ppm: float
    relative_cost: float
    typical_relative_cost: float
    depth: float
    depth_noise: float
    runner_up_offset_s: float | None
    runner_up_relative_cost: float | None
    runner_up_depth: float | None
    overlap_s: float
    searched_s: tuple[float, float]
    found: bool
    reason: str
    gyr1_bias_rad_s: tuple[float, float, float] | None = None
    gyr2_bias_rad_s: tuple[float, float, float] | None = None

    def summary(self) -> str:
        """A few lines for a person: the offset, how clearly it pairs the gyroscopes, the runner-up."""
        state = "found" if self.found else "not found"
        drift = (
            ""
            if self.drift_ppm == 0.0
            else f" at IMU 1's first sample, IMU 2's clock {self.drift_ppm:+.1f} ppm faster"
        )
        lines = [
            f"clock offset {state}: IMU 2's time stamps lag IMU 1's by {self.offset_s:.4f} s"
            f"{drift} (relative gyroscope cost {self.relative_cost:.3g}, "
            f"{np.exp(self.depth):.3g} times below the lags around it; {self.overlap_s:.1f} s "
            f"overlapping; searched {self.searched_s[0]:.1f} .. {self.searched_s[1]:.1f} s)"
        ]
        if self.runner_up_offset_s is not None:
            lines.append(
                f"next best: {self.runner_up_offset_s:.4f} s ({np.exp(self.runner_up_depth):.3g} times below "
                "the lags around it)"
            )
        if self.reason:
            lines.append(self.reason)
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready values."""
        out = dataclasses.asdict(self)
        for key in ("searched_s", "gyr1_bias_rad_s", "gyr2_bias_rad_s"):
            out[key] = None if out[key] is None else list(out[key])
        return out


def search_clock_offset(
    gyr1: np.ndarray,
    time1_s: np.ndarray,
    gyr2: np.ndarray,
    time2_s: np.ndarray,
    sampling_rate_hz: float,
    *,
    offset_range_s: tuple[float, float] | None = None,
    min_overlap_s: float | None = None,
) -> ClockOffset:
    """Search every clock offset between two gyroscope recordings for the one that pairs a hinge.

    Parameters
    ----------
    gyr1, gyr2 : ndarray, shape (N1, 3) and (N2, 3)
        The angular rates of IMU 1 and IMU 2, rad/s.
    time1_s, time2_s : ndarray, shape (N1,) and (N2,)
        Their increasing time stamps, s, each on its own IMU's clock.
    sampling_rate_hz : float
        The common sampling rate, Hz (both are put on grids of this rate from their first stamps).
    offset_range_s : (float, float), optional
        Search only offsets from the first to the second, s (default: every offset that leaves the
        overlap).
    min_overlap_s : float, optional
        Least overlap of the two recordings, s (default: half of the shorter one).

    Returns
    -------
    ClockOffset

    Raises
    ------
    TrialError
        Bad ``offset_range_s`` or ``min_overlap_s``, or no offset in ``offset_range_s`` that leaves the
        overlap.
    """
    rate = float(sampling_rate_hz)
    rates1, rates2 = _on_grid(gyr1, time1_s, rate), _on_grid(gyr2, time2_s, rate)
    n1, n2 = rates1.shape[0], rates2.shape[0]
    base_s = float(time2_s[0] - time1_s[0])  # the offset at lag 0: both grids' first samples together
    shorter = min(n1, n2)
    if min_overlap_s is None:
        overlap = max(2, int(math.ceil(MIN_OVERLAP_FRACTION * shorter)))
    else:
        overlap = int(math.ceil(_positive("min_overlap_s", min_overlap_s) * rate))
        if overlap > shorter:
            raise TrialError(
                f"min_overlap_s={min_overlap_s:g} s exceeds the shorter recording ({shorter / rate:.6g} s)"
            )
    lags = (-(n1 - overlap), n2 - overlap)  # IMU 1's sample k with IMU 2's k + L
    if offset_range_s is not None:
        low, high = _offset_range(offset_range_s)
        lags = (
            max(lags[0], math.ceil((low - base_s) * rate)),
            min(lags[1], math.floor((high - base_s) * rate)),
        )
        if lags[0] > lags[1]:
            raise TrialError(
                f"no offset in offset_range_s=({low:g}, {high:g}) s leaves {overlap / rate:.6g} s of "
                f"overlap: IMU 2's first time stamp minus IMU 1's is {base_s:.6g} s, and the recordings last "
                f"{n1 / rate:.6g} s and {n2 / rate:.6g} s"
            )
    width = max(1, int(round(SMOOTHING_S * rate)))
    step = max(1, width // 2, -(-max(n1, n2) // MAX_COARSE_SAMPLES))
    smooth1, smooth2 = _smoothed(rates1, width), _smoothed(rates2, width)
    first, last = -(-lags[0] // step), lags[1] // step  # coarse lags: multiples of step inside lags
    if first > last:
        first = last = int(round(0.5 * (lags[0] + lags[1]) / step))
    coarse = np.maximum(_relative_costs(smooth1[::step], smooth2[::step], first, last), ROUNDING_COST)
    baseline = _baseline(coarse, int(round(BASELINE_S * rate / step)))
    depth = np.log(baseline / coarse)
    typical = float(np.median(coarse))
    best = int(np.argmax(depth))
    valley = max(1, int(round(VALLEY_S * rate / step)))
    outside = depth[np.abs(np.arange(depth.size) - best) > NOISE_EXCLUDED_S * rate / step]
    outside = depth if outside.size < 2 else outside
    noise = float(1.4826 * np.median(np.abs(outside - np.median(outside))))
    lag, cost, vertex = _refined(smooth1, smooth2, (first + best) * step, step, lags)
    best_depth = float(np.log(baseline[best] / cost))
    runner = _runner_up(depth, best, valley)
    runner_offset = runner_cost = runner_depth = None
    if runner is not None:
        runner_lag, runner_cost, _ = _refined(smooth1, smooth2, (first + runner) * step, step, lags)
        runner_offset = base_s + runner_lag / rate
        runner_depth = float(np.log(baseline[runner] / runner_cost))
    at_first, drift = _drift(smooth1, smooth2, lag + vertex, step, lags, rate)
    offset = base_s + at_first / rate
    overlap_s = (min(n1, n2 - lag) - max(0, -lag)) / rate
    searched = (base_s + lags[0] / rate, base_s + lags[1] / rate)
    reason = _reason(offset, cost, typical, best_depth, noise, runner_offset, runner_depth)
    logger.info(
        "clock offset search: %d lags %d samples apart; best %.4f s (relative cost %.3g, depth "
        "%.2f, noise %.2f, drift %.1f ppm)%s",
        coarse.size, step, offset, cost, best_depth, noise, 1e6 * drift,
        "" if runner is None else f", next {runner_offset:.4f} s (depth {runner_depth:.2f})",
    )  # fmt: skip
    return ClockOffset(
        offset_s=float(offset),
        drift_ppm=float(1e6 * drift),
        relative_cost=cost,
        typical_relative_cost=typical,
        depth=best_depth,
        depth_noise=noise,
        runner_up_offset_s=runner_offset,
        runner_up_relative_cost=runner_cost,
        runner_up_depth=runner_depth,
        overlap_s=float(overlap_s),
        searched_s=(float(searched[0]), float(searched[1])),
        found=not reason,
        reason=reason,
    )


def _drift(
    smooth1: np.ndarray, smooth2: np.ndarray, lag: float, step: int, lags: tuple[int, int], rate: float
) -> tuple[float, float]:
    """The lag at IMU 1's first sample (samples, fractional) and the clocks' drift (samples per sample).

    The best lag of the whole overlap (``lag``) is the lag at its middle where the clocks drift
    apart. The overlap's first and last :data:`DRIFT_WINDOW_FRACTION` are searched again, each for
    its own lag within what :data:`MAX_DRIFT_PPM` allows; the drift is the change of lag between
    their middles over their distance. Where the overlap is shorter than
    :data:`MIN_DRIFT_OVERLAP_S`, where a window's dip is not a factor 2 below the costs 1-5 s away or
    not :data:`DRIFT_SHARPNESS` times deeper than :data:`DRIFT_SHARPNESS_S` either side, where the
    two lags differ by less than :data:`MIN_DRIFT_SAMPLES` or by more than
    :data:`MAX_DRIFT_PPM` allows, the drift is 0 and the lag the overall one at every sample.
    """
    whole = int(round(lag))
    first, stop = max(0, -whole), min(smooth1.shape[0], smooth2.shape[0] - whole)
    length = stop - first
    if length < MIN_DRIFT_OVERLAP_S * rate:
        return float(lag), 0.0
    width = int(DRIFT_WINDOW_FRACTION * length)
    reach = int(math.ceil(MAX_DRIFT_PPM * 1e-6 * length)) + 2 * step
    far = np.round(rate * np.arange(1.0, BASELINE_S + 0.25, 0.5)).astype(int)
    sharp = max(2, int(round(DRIFT_SHARPNESS_S * rate)))
    found = []
    for rows in ((first, first + width), (stop - width, stop)):
        candidates = np.arange(whole - reach, whole + reach + 1, step)
        costs = [_relative_cost_at(smooth1, smooth2, int(c), rows) for c in candidates]
        best = int(candidates[int(np.argmin(costs))])
        at, cost, vertex = _refined(smooth1, smooth2, best, step, lags, rows)
        # the window's dip against the costs 1-5 s away, as the whole overlap's against its baseline,
        # and sharp: a soft mount's wobble or slow motion leave a valley whose floor is samples wide
        around = [_relative_cost_at(smooth1, smooth2, int(whole + d), rows) for d in (*far, *-far)]
        sides = [_relative_cost_at(smooth1, smooth2, at + d, rows) for d in (-sharp, sharp)]
        if not (np.log(np.median(around) / cost) >= MIN_DEPTH and min(sides) >= DRIFT_SHARPNESS * cost):
            return float(lag), 0.0
        # The lag belongs where the window's information is: its centre weighted as the cost weights
        # the pairs (rest at the ends of a recording would pull a plain centre outwards).
        k = np.arange(*rows)
        power = (np.sum(smooth1[k] ** 2, axis=1) + np.sum(smooth2[k + whole] ** 2, axis=1)) ** 2
        found.append((float(np.sum(k * power) / np.sum(power)), at + vertex))
    (early, early_lag), (late, late_lag) = found
    drift = (late_lag - early_lag) / (late - early)
    if abs(late_lag - early_lag) < MIN_DRIFT_SAMPLES or abs(drift) > 1e-6 * MAX_DRIFT_PPM:
        return float(lag), 0.0
    return float(early_lag - drift * early), float(drift)


def _positive(name: str, value: float) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = float("nan")
    if isinstance(value, (bool, str, bytes)) or not (np.isfinite(number) and number > 0.0):
        raise TrialError(f"{name} must be a positive number of seconds; got {value!r}")
    return number


def _offset_range(value: Any) -> tuple[float, float]:
    try:
        low, high = (float(x) for x in value)
    except (TypeError, ValueError):
        low = high = float("nan")
    if isinstance(value, (str, bytes)) or not (np.isfinite(low) and np.isfinite(high) and low < high):
        raise TrialError(
            f"offset_range_s must be two finite offsets in s, the first below the second; got {value!r}"
        )
    return low, high


def _on_grid(gyr: np.ndarray, time_s: np.ndarray, rate: float) -> np.ndarray:
    """The rates at ``time_s[0] + k / rate`` within the recording (linear interpolation), (M, 3)."""
    gyr, time_s = np.asarray(gyr, dtype=np.float64), np.asarray(time_s, dtype=np.float64)
    grid = time_s[0] + np.arange(int(math.floor((time_s[-1] - time_s[0]) * rate + 1e-9)) + 1) / rate
    if grid.size == time_s.size and np.allclose(grid, time_s, rtol=0.0, atol=1e-6 / rate):
        return gyr
    return np.column_stack([np.interp(grid, time_s, column) for column in gyr.T])


def _smoothed(x: np.ndarray, width: int) -> np.ndarray:
    """Moving means of ``x`` over ``width`` samples, twice (a triangular window), (N, 3)."""
    from scipy.ndimage import uniform_filter1d  # deferred: scipy.ndimage loads slowly

    if width <= 1:
        return x
    return uniform_filter1d(uniform_filter1d(x, width, axis=0, mode="nearest"), width, axis=0, mode="nearest")


#: ``|w|^2`` as a combination of ``q(w)``.
_SQUARED_NORM = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])


def _relative_costs(rates1: np.ndarray, rates2: np.ndarray, first: int, last: int) -> np.ndarray:
    """Relative lifted cost (module docstring) at every lag ``first .. last``, (last - first + 1,)."""
    x, y = quadratic_monomials(rates1).T, quadratic_monomials(rates2).T  # (6, N1), (6, N2)
    n1, n2 = x.shape[1], y.shape[1]
    length = sp_fft.next_fast_len(n1 + n2, real=True)
    left = np.conj(sp_fft.rfft(x, length, axis=1))
    right = sp_fft.rfft(y, length, axis=1)
    lags = np.arange(first, last + 1)
    index = np.mod(lags, length)
    cross = np.empty((lags.size, 6, 6))  # sum_k x_k y_(k+L)'
    for i in range(6):
        cross[:, i, :] = sp_fft.irfft(left[i] * right, length, axis=1)[:, index].T
    prefix_x = _prefix_outer(x)
    prefix_y = _prefix_outer(y)
    start = np.maximum(0, -lags)  # IMU 1's first and last + 1 sample in the overlap
    stop = np.minimum(n1, n2 - lags)
    t1, t2 = PAIR_MAPS
    out = np.empty(lags.size)
    for chunk in range(0, lags.size, LAG_CHUNK):
        part = slice(chunk, chunk + LAG_CHUNK)
        own_x = prefix_x[stop[part]] - prefix_x[start[part]]
        own_y = prefix_y[stop[part] + lags[part]] - prefix_y[start[part] + lags[part]]
        mixed = t1 @ cross[part] @ t2.T
        g = t1 @ own_x @ t1.T + t2 @ own_y @ t2.T + mixed + np.swapaxes(mixed, 1, 2)
        e = _SQUARED_NORM
        power = e @ own_x @ e + e @ own_y @ e + 2.0 * (e @ cross[part] @ e)
        out[part] = lifted_minimum(g) / np.maximum(power, np.finfo(float).tiny)
    return out


def _prefix_outer(x: np.ndarray) -> np.ndarray:
    """``sum_(k < i) x_k x_k'`` for ``i = 0 .. N``, (N + 1, 6, 6), of ``x`` (6, N)."""
    out = np.zeros((x.shape[1] + 1, 6, 6))
    np.cumsum(np.einsum("ik,jk->kij", x, x), axis=0, out=out[1:])
    return out


def _relative_cost_at(
    rates1: np.ndarray, rates2: np.ndarray, lag: int, rows: tuple[int, int] | None = None
) -> float:
    """Relative lifted cost at one lag, on at most :data:`FINE_PAIRS` pairs of the overlap.

    ``rows``: only IMU 1's rows ``rows[0] .. rows[1] - 1`` of it.
    """
    start, stop = max(0, -lag), min(rates1.shape[0], rates2.shape[0] - lag)
    if rows is not None:
        start, stop = max(start, rows[0]), min(stop, rows[1])
    if stop - start < 2:
        return 1.0
    step = max(1, -(-(stop - start) // FINE_PAIRS))
    k = np.arange(start, stop, step)
    q1, q2 = quadratic_monomials(rates1[k]), quadratic_monomials(rates2[k + lag])
    t1, t2 = PAIR_MAPS
    g = q1 @ t1.T + q2 @ t2.T  # (pairs, 13)
    power = np.sum((q1 @ _SQUARED_NORM + q2 @ _SQUARED_NORM) ** 2)
    return float(lifted_minimum(g.T @ g) / power) if power > 0.0 else 1.0


def _refined(
    rates1: np.ndarray,
    rates2: np.ndarray,
    centre: int,
    step: int,
    lags: tuple[int, int],
    rows: tuple[int, int] | None = None,
) -> tuple[int, float, float]:
    """The best whole lag near ``centre`` (within a step and one, inside ``lags``) and its cost.

    Returns the lag, its relative cost and the vertex of the parabola through it and its neighbours
    (-0.5 .. 0.5 samples).
    """
    around = np.arange(centre - step - 1, centre + step + 2)
    around = around[(around >= lags[0]) & (around <= lags[1])]
    costs = np.array([_relative_cost_at(rates1, rates2, int(lag), rows) for lag in around])
    at = int(np.argmin(costs))
    vertex = 0.0
    if 0 < at < costs.size - 1:
        left, mid, right = costs[at - 1 : at + 2]
        curvature = left - 2.0 * mid + right
        vertex = float(np.clip(0.5 * (left - right) / curvature, -0.5, 0.5)) if curvature > 0.0 else 0.0
    return int(around[at]), float(max(costs[at], ROUNDING_COST)), vertex


def _baseline(costs: np.ndarray, half_width: int) -> np.ndarray:
    """Running median of ``costs`` over ``2 half_width + 1`` lags: the level a dip is measured from."""
    from scipy.ndimage import median_filter  # deferred: scipy.ndimage loads slowly

    return median_filter(costs, size=2 * max(1, half_width) + 1, mode="nearest")


def _runner_up(depth: np.ndarray, best: int, valley: int) -> int | None:
    """The deepest local dip of ``depth`` farther than ``valley`` lags from ``best``; None if none."""
    inner = np.flatnonzero((depth[1:-1] >= depth[:-2]) & (depth[1:-1] >= depth[2:])) + 1
    inner = inner[np.abs(inner - best) > valley]
    if inner.size == 0:
        return None
    return int(inner[np.argmax(depth[inner])])


def _reason(
    offset_s: float,
    cost: float,
    typical: float,
    depth: float,
    noise: float,
    runner_s: float | None,
    runner_depth: float | None,
) -> str:
    """Why the offset is not clear ("" when it is), with what to do."""
    give = "give the offset as time_offset_s (hingeaxis pair --time-offset-s)"
    if typical < MIN_TYPICAL_COST:
        return (
            "the gyroscopes hold no clock offset: a hinge fits them at almost any offset (relative cost "
            f"{typical:.2g} at a typical one), as where each segment turns about one axis of its own, one "
            f"at a time about the hinge; {give}, or record a few swings that turn both segments together"
        )
    if depth < MIN_DEPTH:
        return (
            f"the gyroscopes show no clock offset: the best ({offset_s:.4f} s, relative cost {cost:.2g}) "
            f"lies only {np.exp(depth):.2g} times below the costs of the lags around it; are the "
            f"recordings of one session? Otherwise {give}"
        )
    if runner_s is not None and runner_depth > AMBIGUITY * depth and depth - runner_depth < RUNNER_UP_DEPTH:
        return (
            f"the clock offset is ambiguous: {offset_s:.4f} s and {runner_s:.4f} s pair the gyroscopes "
            f"almost alike ({np.exp(depth):.2g} and {np.exp(runner_depth):.2g} times below the costs around "
            f"them), as a motion that repeats itself does (or two recordings not of one session); {give}, "
            "bound the search with offset_range_s (--offset-range-s), or record a motion that does not "
            "repeat (a few irregular swings first)"
        )
    if depth < MIN_DEPTH_OVER_NOISE * noise:
        return (
            f"the gyroscopes show no clock offset clearly: the best ({offset_s:.4f} s, relative cost "
            f"{cost:.2g}) lies only {np.exp(depth):.2g} times below the costs of the lags around it, which "
            f"vary by a factor {np.exp(noise):.2g}; are the recordings of one session? Otherwise {give}"
        )
    return ""
