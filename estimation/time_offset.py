"""A clock offset between the two IMUs, found from the gyroscope constraint and removed by shifting.

The constraints compare the two IMUs sample by sample, so their samples must be taken at the same
time. IMUs on separate loggers or radio links are often offset by tens of milliseconds; one sample at
40 Hz (25 ms) moved the axes of the development recordings by up to 3.8 deg, three samples by up to
8 deg.

The offset is found at the estimated axes: the gyroscope cost (THEORY.md section 2, each sample's
squared residual over its variance at the unshifted pairing) is evaluated with IMU 2's samples
shifted by ``s = -S .. S`` whole samples against IMU 1's (``S`` covers :data:`MAX_TIME_OFFSET_S`),
as four cross-correlations by FFT. A shift counts when it lowers that cost to
:data:`OFFSET_COST_RATIO` of the unshifted one or less: a clock offset makes the cost rise steeply on
both sides of it (100-700 times within three samples on the rigid development recordings), while a
soft mount, which lags its segment a little, lowers it by 10-40 % at most at a shift of one sample.
The offset quoted is the vertex of a parabola through the best shift and its neighbours.
:func:`continuous_offset` then places the offset to a fraction of a sample, at the cost with each
pair's own variance and IMU 2's rates delayed by the fraction; :func:`delayed_trial` re-pairs the
whole samples and records the fraction, which the preparation for the solver applies
(:mod:`estimation.pairing` decides when; docs/estimation.md, "Clock offset between the IMUs").

Beyond :data:`MAX_TIME_OFFSET_S`, the axes of the unshifted fit are wrong (by 15-50 deg at 0.3 s on the
development recordings), and a cost at those axes no longer shows the offset. Offsets up to
:data:`MAX_LARGE_TIME_OFFSET_S` (and a quarter of the trial) are searched for without axes first:
at each shift, the least gyroscope cost over all axes of the lifted problem (THEORY.md section 6,
``z'G(s) z`` with ``trace X1 = trace X2 = 1``), whose moment matrix ``G(s)`` is a fixed combination
of the two IMUs' own moments and 36 cross-correlations of their rates' quadratic monomials
(:func:`lifted_shift_costs`). A shift beyond the axis search's range that lowers it to
:data:`OFFSET_COST_RATIO` or less is applied, the trial solved again, and the axis search run on the
result to place the offset to the sample; the shift is kept when the fit with it leaves half the
mean squared gyroscope residual of the fit without it, or less.
A shift that lowers the cost to :data:`SUSPECT_COST_RATIO` but not to half is only mentioned in the
reasons: one sample of offset at 100 Hz on simulated rigid ``random_3d`` lowers it to 0.77 and moves
the axes by 0.2-0.8 deg, but the foam development recording of the ``rx`` joint, without an offset,
lowers it to 0.89 at one sample.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import fft as sp_fft

from estimation.exceptions import HingeAxisError
from estimation.fractional_delay import Delays
from estimation.geometry import cross
from estimation.lifted import reduced_constraint_basis
from estimation.moments import quadratic_monomials
from estimation.trial import FILLED_SAMPLES_KEY, Trial

#: Largest clock offset searched for at the estimated axes, s.
MAX_TIME_OFFSET_S = 0.2

#: Largest clock offset searched for without axes (:func:`lifted_shift_costs`), s; at most a quarter
#: of the trial. IMUs on loggers started by hand are often a second or more apart.
MAX_LARGE_TIME_OFFSET_S = 5.0

#: Longer trials are searched without axes on every k-th sample (:func:`find_large_time_offset`).
LARGE_SEARCH_SAMPLES = 250_000

#: A shift counts as a clock offset, and is applied, when it lowers the gyroscope cost to this
#: fraction or less.
OFFSET_COST_RATIO = 0.5

#: A shift that lowers the cost to this fraction or less (but not to ``OFFSET_COST_RATIO``) is only
#: mentioned in the reasons: a clock offset of about one sample, or a soft mount's lag.
SUSPECT_COST_RATIO = 0.8

#: A shift beyond :data:`MAX_TIME_OFFSET_S` is kept only when the fit with it leaves this fraction of
#: the mean squared gyroscope residual of the fit without it, or less. The development recordings
#: delayed by 0.3-3.75 s left 0.001-0.18; a motion that pairs with itself left 0.44-0.48: the two
#: equal swings of a designed sequential protocol on foam mounts 2.25 s apart (the estimate came out
#: 89 deg off, `unique`, in 12 of 100 simulated recordings), a skin-mounted motion repeating itself
#: 2.5 s later.
LARGE_OFFSET_COST_RATIO = 0.25


#: A shift within :data:`MAX_TIME_OFFSET_S` is a candidate of the search without axes
#: (:func:`find_time_offset_without_axes`) when it lowers the lifted cost to this fraction or less:
#: 0.00-0.05 with 100 ms of offset on short rigid trials, while without an offset the lowest lifted
#: cost of simulated soft-mount trials of 5-8 s fell to 0.47 at most, at shifts of 9-15 samples.
DECISIVE_LIFTED_COST_RATIO = 0.25


#: ``Trial.metadata`` key of the fraction of a sample by which IMU 2 is re-paired beyond its whole
#: samples (:func:`delayed_trial`), applied when the trial is prepared.
FRACTIONAL_SHIFT_KEY = "imu2_fractional_shift_samples"

#: A fraction of a sample below this is not recorded (the whole-sample pairing is exact enough).
FRACTION_FLOOR_SAMPLES = 1e-3

#: Tolerance of the continuous offset (:func:`continuous_offset`), samples.
CONTINUOUS_OFFSET_TOL_SAMPLES = 0.01

#: Longest block of samples :func:`continuous_offset` searches (a longer trial: its busiest block).
CONTINUOUS_SAMPLES = 250_000

#: Whole shifts on the grid of :func:`continuous_offset`, at most (one every sample up to this).
CONTINUOUS_GRID_SHIFTS = 32


@dataclasses.dataclass(frozen=True)
class TimeOffset:
    """A clock offset between the two IMUs.

    Attributes
    ----------
    shift_samples : int
        IMU 2's sample ``k + shift_samples`` belongs with IMU 1's sample ``k`` (positive: IMU 2's
        samples lag).
    offset_s : float
        The offset to a fraction of a sample (parabola vertex), s; positive when IMU 2 lags.
    cost_ratio : float
        Gyroscope cost at the best whole shift over the cost unshifted, at the estimated axes; for an
        offset beyond :data:`MAX_TIME_OFFSET_S`, the mean squared gyroscope residual of the fit with
        the shift over that of the fit without it, each at its own axes.
    """

    shift_samples: int
    offset_s: float
    cost_ratio: float

    @property
    def corrected(self) -> bool:
        """Whether the shift is applied (``cost_ratio <= OFFSET_COST_RATIO``) or only mentioned."""
        return self.cost_ratio <= OFFSET_COST_RATIO


def perpendicular_rates(
    gyr1: np.ndarray, gyr2: np.ndarray, j1: np.ndarray, j2: np.ndarray, gyr_noise_rad_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``|w1 x j1|^2``, ``|w2 x j2|^2`` (rad^2/s^2) and the weight of their difference, per sample (N,).

    The weight is one over the variance of the squared gyroscope residual at the unshifted pairing,
    ``4 s^2 (|P1 w1|^2 + |P2 w2|^2) + 4 s^4`` (THEORY.md section 3), s^4/rad^4.
    """
    a, b = _squared_perpendicular(gyr1, j1), _squared_perpendicular(gyr2, j2)
    return a, b, 1.0 / (4.0 * gyr_noise_rad_s**2 * (a + b) + 4.0 * gyr_noise_rad_s**4)


def _squared_perpendicular(gyr: np.ndarray, j: np.ndarray) -> np.ndarray:
    """``|w x j|^2`` per sample (N,), rad^2/s^2."""
    perpendicular = cross(gyr, j)
    return np.einsum("ij,ij->i", perpendicular, perpendicular)


def shift_costs(
    gyr1: np.ndarray,
    gyr2: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    gyr_noise_rad_s: float,
    max_shift: int,
) -> np.ndarray:
    """Mean normalised gyroscope cost with IMU 2 shifted by ``-max_shift .. max_shift`` samples.

    Parameters
    ----------
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rates with the biases removed, rad/s.
    j1, j2 : ndarray, shape (3,)
        Unit axes in each sensor's frame.
    gyr_noise_rad_s : float
        White-noise std of each rate component, rad/s (sets the variances, THEORY.md section 3:
        ``4 s^2 (|P1 w1|^2 + |P2 w2|^2)`` at the unshifted pairing).
    max_shift : int

    Returns
    -------
    ndarray, shape (2 max_shift + 1,)
        Entry ``max_shift + s``: the mean over the overlapping samples of
        ``(|w1_k x j1|^2 - |w2_(k+s) x j2|^2)^2 / v_k``.
    """
    a, b, weight = perpendicular_rates(gyr1, gyr2, j1, j2, gyr_noise_rad_s)
    ones = np.ones(a.size)
    # sum_k first[k] second[k + s] of each pair, for s = -max_shift .. max_shift
    firsts, seconds = (weight * a * a, weight * a, weight, ones), (ones, b, b * b, ones)
    squares, mixed, fourths, pairs = (
        _correlations(first[None], second[None], max_shift)[0, 0]
        for first, second in zip(firsts, seconds, strict=True)
    )
    total = squares - 2.0 * mixed + fourths
    # The expanded square cancels to about 1e-15 of its terms; a sum of squares is not negative.
    return np.maximum(total, 0.0) / np.maximum(pairs, 1.0)


def _correlations(first: np.ndarray, second: np.ndarray, max_shift: int) -> np.ndarray:
    """``sum_k first[i, k] second[j, k + s]`` for ``s = -max_shift .. max_shift``, (I, J, 2 max_shift + 1).

    ``first`` (I, N) and ``second`` (J, N); FFT cross-correlations, zero-padded so they do not wrap.
    """
    n = first.shape[1]
    length = sp_fft.next_fast_len(n + max_shift + 1, real=True)
    left = np.conj(sp_fft.rfft(first, length, axis=1))
    right = sp_fft.rfft(second, length, axis=1)
    out = np.empty((first.shape[0], second.shape[0], 2 * max_shift + 1))
    for i in range(first.shape[0]):  # one row at a time: (J, length) doubles, not (I, J, length)
        full = sp_fft.irfft(left[i] * right, length, axis=1)
        out[i, :, :max_shift] = full[:, length - max_shift :]
        out[i, :, max_shift:] = full[:, : max_shift + 1]
    return out


def _end_sums(x: np.ndarray, max_shift: int) -> tuple[np.ndarray, np.ndarray]:
    """Sums of ``x_k x_k'`` over the first and the last ``m`` samples of ``x`` (C, N), ``m = 0 .. max_shift``.

    Returns two arrays of shape (max_shift + 1, C, C).
    """
    zero = np.zeros((1, x.shape[0], x.shape[0]))
    ends = (x[:, :max_shift], x[:, x.shape[1] - max_shift :][:, ::-1])
    head, tail = (np.concatenate([zero, np.cumsum(np.einsum("ik,jk->kij", e, e), axis=0)]) for e in ends)
    return head, tail


def lifted_shift_costs(gyr1: np.ndarray, gyr2: np.ndarray, max_shift: int) -> np.ndarray:
    """Least mean squared gyroscope residual over all axes of the lifted problem, per shift of IMU 2.

    For unit axes the squared gyroscope residual ``|w1 x j1|^2 - |w2 x j2|^2`` is ``g_k'z`` with
    ``z = [1, q(j1), q(j2)]`` (THEORY.md section 6, :mod:`estimation.moments`); here
    ``g_k = T1 q(w1_k) + T2 q(w2_(k+s))`` pairs IMU 1's sample ``k`` with IMU 2's ``k + s``. The lifted
    cost ``min z'G(s) z`` under ``trace X1 = trace X2 = 1`` (no rank-one constraint) is a lower bound
    of the hinge fit's gyroscope cost at any axes, and zero at the shift that pairs the samples of an
    exact hinge. ``G(s)`` needs the two IMUs' own moments, less their ends, and 36 cross-correlations.

    Parameters
    ----------
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rates with the biases removed, rad/s.
    max_shift : int
        Shifts ``-max_shift .. max_shift`` samples (at most ``N - 1``).

    Returns
    -------
    ndarray, shape (2 max_shift + 1,)
        Entry ``max_shift + s``: the cost over the ``N - |s|`` overlapping pairs, divided by their
        number, rad^4/s^4.
    """
    x = quadratic_monomials(np.asarray(gyr1, dtype=np.float64)).T
    y = quadratic_monomials(np.asarray(gyr2, dtype=np.float64)).T
    n = x.shape[1]
    shifts = np.arange(-max_shift, max_shift + 1)
    cross_sums = np.moveaxis(_correlations(x, y, max_shift), 2, 0)
    head_x, tail_x = _end_sums(x, max_shift)
    head_y, tail_y = _end_sums(y, max_shift)
    total_x, total_y = x @ x.T, y @ y.T
    m = np.abs(shifts)
    later = shifts[:, None, None] > 0  # IMU 1 loses its last s samples, IMU 2 its first s
    own_x = total_x - np.where(later, tail_x[m], head_x[m])
    own_y = total_y - np.where(later, head_y[m], tail_y[m])
    t1, t2 = PAIR_MAPS
    mixed = t1 @ cross_sums @ t2.T
    g = t1 @ own_x @ t1.T + t2 @ own_y @ t2.T + mixed + np.swapaxes(mixed, 1, 2)
    g /= (n - m)[:, None, None]
    return lifted_minimum(g)


def _pair_maps() -> tuple[np.ndarray, np.ndarray]:
    # g = T1 q(w1) + T2 q(w2): [|w1|^2 - |w2|^2, -q(w1), q(w2)], and |w|^2 is the sum of q's first three.
    t1 = np.zeros((13, 6))
    t1[0, :3], t1[1:7] = 1.0, -np.eye(6)
    t2 = np.zeros((13, 6))
    t2[0, :3], t2[7:13] = -1.0, np.eye(6)
    t1.flags.writeable = t2.flags.writeable = False
    return t1, t2


#: ``T1``, ``T2`` (13, 6): a pair's lifted gyroscope residual is ``g_k'z`` with
#: ``g_k = T1 q(w1_k) + T2 q(w2_k)`` (:func:`lifted_shift_costs`, :mod:`estimation.imu_clock_offset`).
PAIR_MAPS = _pair_maps()


def lifted_minimum(g: np.ndarray) -> np.ndarray:
    """``min z'G z`` over the lifted vectors with ``trace X1 = trace X2 = 1``, for ``g`` (..., 13, 13).

    The minimum of THEORY.md section 6's lifted gyroscope cost without the rank-one constraint,
    clipped at 0 (rounding), one per leading index.
    """
    particular, null = reduced_constraint_basis()
    h = null.T @ g @ null
    b = null.T @ g @ particular
    c0 = particular @ g @ particular
    reduced = np.linalg.pinv(h, rcond=1e-9, hermitian=True)
    return np.maximum(c0 - np.einsum("...i,...ij,...j->...", b, reduced, b), 0.0)


def axis_search_samples(sampling_rate_hz: float) -> int:
    """:data:`MAX_TIME_OFFSET_S` in whole samples at this rate, rounded up.

    The reach of the search at the axes, and the shifts the search without axes leaves to it unless
    they are decisive.
    """
    return int(math.ceil(MAX_TIME_OFFSET_S * sampling_rate_hz))


def find_large_time_offset(
    gyr1: np.ndarray, gyr2: np.ndarray, sampling_rate_hz: float, *, max_samples: int | None = None
) -> int | None:
    """A clock offset beyond the axis search's range, from :func:`lifted_shift_costs`; None if none.

    :func:`find_time_offset_without_axes` where the shift it finds lies beyond
    :data:`MAX_TIME_OFFSET_S`; parameters as there.
    """
    shift = find_time_offset_without_axes(gyr1, gyr2, sampling_rate_hz, max_samples=max_samples)
    near = axis_search_samples(sampling_rate_hz)
    return shift if shift is not None and abs(shift) > near else None


def find_time_offset_without_axes(
    gyr1: np.ndarray, gyr2: np.ndarray, sampling_rate_hz: float, *, max_samples: int | None = None
) -> int | None:
    """A clock offset from :func:`lifted_shift_costs`, the least cost over all axes; None if none.

    Returns IMU 2's shift in whole samples (positive: its samples lag): a candidate, which the
    caller checks at the axes solved with it (:func:`time_offset_at`).

    - Beyond :data:`MAX_TIME_OFFSET_S`, where the best shift lowers the lifted cost to
      :data:`SUSPECT_COST_RATIO` of the unshifted one or less. A soft mount's lag lowers the cost at
      small shifts only, but it also keeps the lifted cost from falling far: 0.66-0.70 with 0.3-1.5 s
      of offset on the foam ``ry`` development recording.
    - Within it, only where the best shift lowers the lifted cost to
      :data:`DECISIVE_LIFTED_COST_RATIO` or less. Elsewhere the search at the estimated axes
      (:func:`find_time_offset`) is left to find such shifts; but it fails where an offset has
      turned the first fit's axes far from the truth, as it does on short trials: 100 ms of offset
      on 5-8 s of simulated rigid ``random_3d`` gave fits 8-55 deg off, at whose axes the cost fell
      to 0.16-0.89 at shifts of 4-9 samples, while the lifted cost fell to 0.00-0.05 at the offset.

    A trial of more than ``max_samples`` samples (:data:`LARGE_SEARCH_SAMPLES` by default) is
    searched on every ``k``-th sample, the smallest ``k`` that leaves at most that many: the hinge
    constraint holds sample by sample, so the subsampled pairs keep it, and the shift is found to
    ``k`` samples, which the search at the axes then places to the sample. (At 10^6 samples the
    whole search took 0.9 s and 340 MB.)

    Parameters
    ----------
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rates with the biases removed, rad/s.
    sampling_rate_hz : float
    max_samples : int, optional
    """
    near = axis_search_samples(sampling_rate_hz)
    max_shift = min(int(math.ceil(MAX_LARGE_TIME_OFFSET_S * sampling_rate_hz)), gyr1.shape[0] // 4)
    if max_shift <= near:
        return None
    step = max(1, -(-gyr1.shape[0] // (max_samples or LARGE_SEARCH_SAMPLES)))
    reach = max_shift // step
    costs = lifted_shift_costs(gyr1[::step], gyr2[::step], reach)
    best = int(np.argmin(costs))
    shift = (best - reach) * step
    # A lowest cost at an end of the span is no minimum: it may lie beyond, or the cost falls towards
    # the end only because fewer samples overlap there (a motion moving one segment at a time gave
    # -5 s for a 0.3 s offset).
    at_end = best in (0, costs.size - 1)
    limit = DECISIVE_LIFTED_COST_RATIO if abs(shift) <= near else SUSPECT_COST_RATIO
    if at_end or shift == 0 or not costs[best] <= limit * costs[reach]:
        return None
    return shift


def find_time_offset(
    gyr1: np.ndarray,
    gyr2: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    gyr_noise_rad_s: float,
    sampling_rate_hz: float,
) -> TimeOffset | None:
    """The clock offset the gyroscope constraint shows at the axes (module docstring); None if none.

    A shift that lowers the cost to ``SUSPECT_COST_RATIO`` but not to ``OFFSET_COST_RATIO`` is
    returned too, with ``corrected`` False.

    The search spans ``MAX_TIME_OFFSET_S``. Where its lowest cost lies at an end of the span, the
    minimum may lie beyond (a motion whose lifted, axis-free cost hardly changes with the shift, as
    one segment moving at a time, leaves such offsets to this search): the span is doubled, up to
    ``MAX_LARGE_TIME_OFFSET_S`` and a quarter of the trial, until the lowest cost lies inside it; a
    lowest cost still at the end of the widest span is no offset found (None). Only a lowest cost
    at the end that lowers the cost to ``OFFSET_COST_RATIO`` or less widens the span (a weaker one
    would not be kept anyway, and widening on it cost the development recordings 20-70 % more time).
    Before, an offset of 0.3 s was reported as the span's 0.2 s.

    Parameters are those of :func:`shift_costs`, with the sampling rate in Hz.
    """
    quarter = max(0, gyr1.shape[0] // 4)
    max_shift = min(axis_search_samples(sampling_rate_hz), quarter)
    if max_shift < 1:
        return None
    widest = max(max_shift, min(int(math.ceil(MAX_LARGE_TIME_OFFSET_S * sampling_rate_hz)), quarter))
    while True:
        costs = shift_costs(gyr1, gyr2, j1, j2, gyr_noise_rad_s, max_shift)
        best = int(np.argmin(costs))
        if 0 < best < costs.size - 1 or not costs[best] <= OFFSET_COST_RATIO * costs[max_shift]:
            break  # inside the span, or at its end without an offset worth removing (then not kept)
        if max_shift >= widest:
            return None
        max_shift = min(2 * max_shift, widest)
    offset = _offset(costs, best, max_shift, sampling_rate_hz)
    if best == max_shift or not offset.cost_ratio <= SUSPECT_COST_RATIO:
        return None
    return offset


def time_offset_at(
    gyr1: np.ndarray,
    gyr2: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    gyr_noise_rad_s: float,
    sampling_rate_hz: float,
    shift_samples: int,
) -> TimeOffset:
    """The clock offset of a given whole shift, at the axes: its cost ratio and the parabola vertex.

    Parameters are those of :func:`find_time_offset`, and the shift of IMU 2 in samples (positive:
    its samples lag), at most ``N - 2``.
    """
    max_shift = abs(int(shift_samples)) + 1
    costs = shift_costs(gyr1, gyr2, j1, j2, gyr_noise_rad_s, max_shift)
    return _offset(costs, max_shift + int(shift_samples), max_shift, sampling_rate_hz)


def _offset(costs: np.ndarray, best: int, max_shift: int, sampling_rate_hz: float) -> TimeOffset:
    """The :class:`TimeOffset` of entry ``best`` of :func:`shift_costs` (``max_shift``: no shift)."""
    ratio = float(costs[best] / costs[max_shift]) if costs[max_shift] > 0.0 else 1.0
    vertex = 0.0
    if 0 < best < costs.size - 1:
        left, mid, right = costs[best - 1], costs[best], costs[best + 1]
        curvature = left - 2.0 * mid + right
        vertex = 0.5 * (left - right) / curvature if curvature > 0.0 else 0.0
    shift = best - max_shift
    return TimeOffset(shift_samples=shift, offset_s=(shift + vertex) / sampling_rate_hz, cost_ratio=ratio)


def continuous_offset(
    gyr1: np.ndarray,
    gyr2: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    gyr_noise_rad_s: float,
    sampling_rate_hz: float,
) -> tuple[float, float] | None:
    """The shift of IMU 2, to a fraction of a sample, that minimises the gyroscope cost at the axes.

    The cost is the mean over the overlapping samples of ``(|w1_k x j1|^2 - |w2(k+s) x j2|^2)^2 / v``,
    with the variance ``v = 4 s^2 (|P1 w1|^2 + |P2 w2|^2) + 4 s^4`` of the pair compared (THEORY.md
    section 3; :func:`shift_costs` keeps the unshifted pair's, which lets the few samples where both
    rates nearly vanish dominate it at other shifts). It is evaluated on a grid of whole shifts up to
    :data:`MAX_TIME_OFFSET_S` (every sample, at most 33 shifts), then minimised within a grid step of
    the best, with IMU 2's rates delayed by the fraction (:class:`estimation.fractional_delay.Delays`).
    A trial longer than :data:`CONTINUOUS_SAMPLES` is searched on its block of that many samples
    with the most rate.

    Parameters are those of :func:`find_time_offset`.

    Returns
    -------
    (float, float) or None
        The shift in samples (positive: IMU 2's samples lag) and the cost there over the cost
        unshifted; None when the trial is too short to search or its cost unshifted is zero.
    """
    from scipy import optimize  # deferred: it loads scipy.spatial, which starting the CLI does not need

    max_shift = min(axis_search_samples(sampling_rate_hz), max(0, gyr1.shape[0] // 4))
    if max_shift < 2:
        return None
    gyr1, gyr2 = _busiest_block(gyr1, gyr2, CONTINUOUS_SAMPLES)
    a, whole_b, _ = perpendicular_rates(gyr1, gyr2, j1, j2, gyr_noise_rad_s)
    s2 = gyr_noise_rad_s**2
    between = Delays(gyr2, 0.5)  # one transform of IMU 2's rates for all the fractions

    def cost(shift: float) -> float:
        whole = int(round(shift))
        b = whole_b
        if shift != whole:
            b = _squared_perpendicular(between(whole - shift), j2)  # IMU 2 at k + (shift - whole)
        first, last = max(0, -whole), min(a.size, a.size - whole)
        paired = b[first + whole : last + whole]
        residual = a[first:last] - paired
        return float(np.mean(residual * residual / (4.0 * s2 * (a[first:last] + paired) + 4.0 * s2 * s2)))

    unshifted = cost(0.0)
    if not unshifted > 0.0:
        return None
    step = max(1, max_shift // (CONTINUOUS_GRID_SHIFTS // 2))
    grid = np.arange(-max_shift, max_shift + 1, step)
    best = int(grid[int(np.argmin([cost(float(k)) for k in grid]))])
    found = optimize.minimize_scalar(
        cost, bounds=(max(-max_shift, best - step), min(max_shift, best + step)), method="bounded",
        options={"xatol": CONTINUOUS_OFFSET_TOL_SAMPLES},
    )  # fmt: skip
    return float(found.x), float(found.fun / unshifted)


def _busiest_block(gyr1: np.ndarray, gyr2: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``size`` consecutive samples of both rates (N, 3) with the largest sum of squared rates."""
    n = gyr1.shape[0]
    if n <= size:
        return gyr1, gyr2
    energy = np.concatenate(
        [[0.0], np.cumsum(np.einsum("ij,ij->i", gyr1, gyr1) + np.einsum("ij,ij->i", gyr2, gyr2))]
    )
    start = int(np.argmax(energy[size:] - energy[: n - size + 1]))
    return gyr1[start : start + size], gyr2[start : start + size]


def delayed_trial(trial: Trial, shift_samples: float) -> Trial:
    """The trial with IMU 2 re-paired by ``shift_samples``, a fraction of a sample included.

    The whole samples as :func:`shifted_trial` does; the rest (at most half a sample) is recorded in
    ``metadata[FRACTIONAL_SHIFT_KEY]``, added to a fraction already there, and applied to IMU 2's
    signals when the trial is prepared for the solver (:func:`estimation.prepared.prepare_trial`,
    by :func:`estimation.fractional_delay.delayed_columns`).

    Parameters
    ----------
    trial : Trial
    shift_samples : float
        IMU 1's sample ``k`` is paired with IMU 2's at ``k + shift_samples`` (positive: IMU 2's
        samples lagged).
    """
    total = float(shift_samples) + float(trial.metadata.get(FRACTIONAL_SHIFT_KEY, 0.0))
    whole = int(round(total))
    fraction = total - whole
    moved = shifted_trial(trial, whole)
    metadata = dict(moved.metadata)
    metadata.pop(FRACTIONAL_SHIFT_KEY, None)
    if abs(fraction) > FRACTION_FLOOR_SAMPLES:
        metadata[FRACTIONAL_SHIFT_KEY] = fraction
    if metadata == moved.metadata:
        return moved
    return moved.replace(metadata=metadata)


def shifted_trial(trial: Trial, shift_samples: int) -> Trial:
    """The trial with IMU 2's samples moved by ``shift_samples`` against IMU 1's (both trimmed).

    IMU 1's sample ``k`` is paired with IMU 2's sample ``k + shift_samples``: :func:`repaired_trial`
    with one segment.
    """
    if shift_samples == 0:
        return trial
    return repaired_trial(trial, ((0, int(shift_samples)),))


def repaired_trial(trial: Trial, segments: tuple[tuple[int, int], ...]) -> Trial:
    """The trial with IMU 2's samples re-paired with IMU 1's segment by segment.

    From IMU 1's row ``first_row`` of each ``(first_row, shift_samples)`` on (the first from row 0),
    IMU 1's sample ``k`` is paired with IMU 2's ``k + shift_samples``. IMU 1's samples whose partner
    lies outside the trial are dropped (at its ends); the time stamps are IMU 1's. Rows listed as
    interpolated (``metadata["filled_samples"]``) stay listed where either IMU's sample was.

    Parameters
    ----------
    trial : Trial
    segments : tuple of (int, int)
        Ascending first rows, the first 0.

    Returns
    -------
    Trial
    """
    n = trial.n_samples
    starts = [row for row, _ in segments]
    if not starts or starts[0] != 0 or starts[-1] >= n or np.any(np.diff(starts) <= 0):
        raise HingeAxisError(f"segments must start at row 0 and ascend below {n} rows; got {segments!r}")
    rows = np.arange(n)
    partner = rows + np.repeat([s for _, s in segments], np.diff([*starts, n]))
    inside = (partner >= 0) & (partner < n)
    first, stop = int(np.argmax(inside)), n - int(np.argmax(inside[::-1]))
    if not inside[first:stop].all():
        raise HingeAxisError(f"segments {segments!r} pair samples inside the trial with partners outside it")
    partner = partner[first:stop]
    moved = trial.segment(first, stop)
    metadata = dict(moved.metadata)
    filled = trial.metadata.get(FILLED_SAMPLES_KEY)
    if isinstance(metadata.get(FILLED_SAMPLES_KEY), list):
        # segment renumbered IMU 1's rows; IMU 2's filled rows land where their partners are.
        imu2 = np.flatnonzero(np.isin(partner, np.asarray(filled, dtype=np.int64)))
        metadata[FILLED_SAMPLES_KEY] = sorted({*metadata[FILLED_SAMPLES_KEY], *(int(k) for k in imu2)})
    return moved.replace(acc2=trial.acc2[partner], gyr2=trial.gyr2[partner], metadata=metadata)
