"""Plausibility checks of recorded trials: frozen sensors and uniformly sampled time stamps.

The file readers (:func:`~estimation.formats.read_csv`, :func:`~estimation.formats.read_npz`) run
them on every file, because the estimator takes the samples as uniformly spaced and a recording
from a working IMU always varies (noise alone moves every column). A :class:`~estimation.trial.Trial`
built from arrays does not run them: synthetic trials (a sensor at rest without noise, hand-made
time stamps) are legitimate there.

:func:`check_constant_signals`
    Rejects a column that holds one value over the whole file: a frozen or disconnected IMU (all
    six columns), a gyroscope or accelerometer that is off (its three columns), or a dead axis
    (one column). Real recordings and every simulated motion, noise-free or not, vary in all twelve
    columns.
:func:`check_uniform_sampling`
    Compares every time step with the median step ``h`` (see the rule there): jitter passes, a
    single dropped sample is logged as a warning, a gap or a change of the sampling rate raises
    :class:`~estimation.exceptions.TrialError` naming where it starts and what to do.
:func:`fill_gaps`
    The readers' ``fill_gaps_s`` option: fills the samples missing from the uniform grid (gaps of
    up to ``fill_gaps_s`` seconds) by cubic-spline interpolation, then applies the same rule.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Mapping

import numpy as np

from estimation.exceptions import DataWarning, TrialError, warn

# The file formats log under the name of the public module that documents them, where users filter it.
logger = logging.getLogger("estimation.formats")

__all__ = [
    "FILL_NEIGHBOURS",
    "FILL_SPAN_TOLERANCE",
    "GAP_STEP_RATIO",
    "MAX_SUGGESTED_FILL_S",
    "RATE_WINDOW_STEPS",
    "RATE_WINDOW_TOLERANCE",
    "REGULAR_STEP_RATIO",
    "check_constant_signals",
    "FilledGaps",
    "check_uniform_sampling",
    "fill_gaps",
    "spline_fill",
]

#: A time step up to this multiple of the median step is timing jitter (dimensionless).
REGULAR_STEP_RATIO = 1.5

#: A time step above this multiple of the median step is a gap (two or more samples missing); a
#: step between :data:`REGULAR_STEP_RATIO` and this is one dropped sample (dimensionless).
GAP_STEP_RATIO = 2.5

#: Number of consecutive time steps over which the local sampling rate is compared with the median.
RATE_WINDOW_STEPS = 100

#: Largest relative deviation of the mean step over :data:`RATE_WINDOW_STEPS` steps from the median
#: step (0.05 = 5 %): more is a change of the sampling rate, or more than 5 dropped samples in 100.
RATE_WINDOW_TOLERANCE = 0.05

#: Existing samples on each side of a gap that the interpolating cubic spline of :func:`fill_gaps`
#: passes through. A not-a-knot spline's dependence on a sample falls by a factor of about
#: 2 - sqrt(3) = 0.27 per sample between, so 8 samples reproduce the spline through the whole
#: recording to about 0.27**8 = 3e-5 of the signal's local variation, at a cost independent of N.
FILL_NEIGHBOURS = 8

#: Relative margin on ``fill_gaps_s`` (0.01 = 1 %): a gap of ``m`` missing samples is filled when
#: ``m h <= fill_gaps_s * 1.01``, so ``fill_gaps_s=0.075`` fills 3 samples at 40 Hz even when the
#: median step ``h`` is a hair over 25 ms (and a suggestion rounded to 3 digits always fits).
FILL_SPAN_TOLERANCE = 0.01

#: Longest missing span (s) that a message suggests filling with ``fill_gaps_s``. Over longer gaps a
#: human motion changes too much for an interpolation to stand in for it (at 40 Hz an 8-sample burst,
#: 0.2 s, is already interpolated with a gyroscope error of a third of the signal's spread; see
#: docs/data_model.md): such gaps should be split off.
MAX_SUGGESTED_FILL_S = 0.25

#: Largest number of spline values (samples x columns) :func:`fill_gaps` fits at once.
_SPLINE_CHUNK_VALUES = 2_000_000

_UNITS = {"gyr": "rad/s", "acc": "m/s^2"}
_KINDS = {"gyr": "gyroscope", "acc": "accelerometer"}
_ESCAPE = "pass check_units=False to load the data anyway"


def _vector(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{float(v):.6g}" for v in values) + "]"


def _imu(suffix: str) -> str:
    """How the messages name the IMU of a signal suffix: ``"IMU 1"``, or ``"the IMU"`` for one IMU's file."""
    return f"IMU {suffix}" if suffix else "the IMU"


def check_constant_signals(
    signals: Mapping[str, np.ndarray], labels: Mapping[str, str] | None = None
) -> None:
    """Raise :class:`TrialError` when a signal column holds one value over the whole recording.

    A working MEMS IMU never repeats a reading exactly for a whole motion recording: white noise
    alone changes every axis from sample to sample. A constant column is therefore a sensor that is
    frozen or disconnected (all six columns of one IMU), a gyroscope or accelerometer that is off
    (its three columns), or a dead axis or a column the export filled with a constant (one column).
    Even a sensor held still varies by its noise, and a noise-free simulation with a randomly
    mounted sensor varies in every axis; only hand-made data (zeros, a noise-free sensor whose axis
    is exactly aligned with the motion) can hold a constant column, and those need the bypass.

    Parameters
    ----------
    signals : mapping of str to ndarray, shape (N, 3)
        ``acc1``, ``gyr1``, ``acc2``, ``gyr2`` (or one IMU's ``acc``, ``gyr``): specific force in m/s^2
        and angular rate in rad/s.
    labels : mapping of str to str, optional
        How to name each column in the message, keyed by hingeaxis column name (``"gyr1_x"``);
        e.g. ``"GyrX (gyr1_x)"`` for a mapped CSV column. Unlisted columns keep their names.

    Raises
    ------
    TrialError
        Naming the IMU, the constant columns and their value, with the likely cause and the bypass
        (``check_units=False``).
    """
    labels = labels or {}

    def names(signal: str, axes: np.ndarray) -> str:
        return ", ".join(
            labels.get(f"{signal}_{a}", f"{signal}_{a}") for a, keep in zip("xyz", axes, strict=True) if keep
        )

    everything = np.ones(3, dtype=bool)
    constant = {name: np.all(array == array[0], axis=0) for name, array in signals.items()}
    imus = sorted({name[3:] for name in signals})  # "1", "2"; "" for one IMU's acc and gyr
    for imu in imus:
        gyr, acc = f"gyr{imu}", f"acc{imu}"
        if constant[gyr].all() and constant[acc].all():
            if not np.any(signals[gyr][0]) and not np.any(signals[acc][0]):
                held = "every sample is zero"
            else:
                held = (
                    f"{gyr} = {_vector(signals[gyr][0])} rad/s and {acc} = {_vector(signals[acc][0])} m/s^2 "
                    "in every sample"
                )
            raise TrialError(
                f"{gyr}/{acc} constant over the whole file: sensor frozen or disconnected? The columns "
                f"{names(gyr, everything)}, {names(acc, everything)} of {_imu(imu)} never change ({held}), "
                f"but a working IMU's readings always vary with its noise. Check the sensor and the "
                f"export; {_ESCAPE}."
            )
    for imu in imus:
        for signal, other in ((f"gyr{imu}", f"acc{imu}"), (f"acc{imu}", f"gyr{imu}")):
            axes = constant[signal]
            if not axes.any():
                continue
            kind, unit = signal[:3], _UNITS[signal[:3]]
            if axes.all():
                raise TrialError(
                    f"{signal} ({names(signal, axes)}) is constant over the whole file "
                    f"({_vector(signals[signal][0])} {unit} in every sample) while {other} varies: the "
                    f"{_KINDS[kind]} of {_imu(imu)} is off, or the export filled its columns. Check the "
                    f"sensor and the export; {_ESCAPE}."
                )
            values = ", ".join(f"{float(v):.6g}" for v in signals[signal][0][axes])
            raise TrialError(
                f"column(s) {names(signal, axes)} constant over the whole file ({values} {unit} in every "
                f"sample) while the other columns of {_imu(imu)} vary: a dead sensor axis, or a column the "
                f"export filled with a constant? A working axis always varies with its noise. Check the "
                f"sensor and the export; {_ESCAPE}."
            )


def check_uniform_sampling(
    time_s: np.ndarray,
    *,
    source: str,
    column: str,
    lines: Callable[[], np.ndarray] | None = None,
) -> np.ndarray:
    """Check that strictly increasing time stamps are uniformly sampled; warn on dropped samples.

    The rule, with ``h`` the median step and ``r = step / h`` each step's ratio to it:

    - ``r <= 1.5`` (:data:`REGULAR_STEP_RATIO`): timing jitter, accepted;
    - ``1.5 < r <= 2.5`` (:data:`GAP_STEP_RATIO`): one dropped sample; a
      :class:`~estimation.DataWarning` names where, and the file is accepted: the samples are then
      treated as uniformly spaced, so the samples after it are one step ``h`` early;
    - ``r > 2.5``: a gap of two or more missing samples: :class:`TrialError`;
    - over any :data:`RATE_WINDOW_STEPS` (100) consecutive steps the mean step must lie within
      :data:`RATE_WINDOW_TOLERANCE` (5 %) of ``h``: otherwise the sampling rate changes there, or
      more than 5 samples in 100 are missing: :class:`TrialError`. Jitter does not accumulate over a
      window (its mean step is the time between its end points divided by 100), so even stamps
      jittering by half a step move it by 1 % at most. Files with fewer steps skip this test.

    :func:`fill_gaps` applies the same rule after filling the missing samples it may fill.

    Parameters
    ----------
    time_s : ndarray, shape (N,)
        Strictly increasing, finite time stamps in s.
    source : str
        The file, to start the messages with.
    column : str
        How to name the time column (``"t"``, ``"Timestamp (t)"``, ``"time_s"``).
    lines : callable returning ndarray of int, shape (N,), optional
        The 1-based file line of each sample, computed only when a message needs it. Without it,
        samples are named by their 0-based row.

    Returns
    -------
    ndarray of int
        The 0-based indices of the samples that follow a single dropped sample (empty if none).

    Raises
    ------
    TrialError
        The first gap (its line, the two time stamps, the step in s and in median steps, how many
        samples are missing, how many gaps there are), or the first change of the sampling rate
        (where, both rates in Hz), each with the fix: split the recording there, or resample it to
        one uniform rate; for a gap (or too many dropped samples) of at most
        :data:`MAX_SUGGESTED_FILL_S` also the ``fill_gaps_s`` that would interpolate it.
    """
    sampling = _check_sampling(time_s, source=source, column=column, lines=lines, fill_gaps_s=None)
    if sampling is None:
        return np.zeros(0, dtype=np.int64)
    _warn_dropped(sampling.ratio, sampling.step_s, source, lines is not None, sampling.number)
    return np.flatnonzero(sampling.ratio > REGULAR_STEP_RATIO) + 1


@dataclasses.dataclass(frozen=True, eq=False)
class FilledGaps:
    """A recording with the samples missing from its uniform time grid filled in (see :func:`fill_gaps`).

    Attributes
    ----------
    time_s : ndarray, shape (M,)
        The time stamps, s: the existing ones unchanged, the filled ones on the grid.
    values : ndarray, shape (M, C)
        The signal columns; the filled rows are interpolated.
    filled_rows : ndarray of int, shape (M - N,)
        The 0-based rows of ``time_s`` and ``values`` that were filled, in increasing order.
    kept_rows : ndarray of int, shape (N,)
        The row each of the N existing samples moved to.
    n_gaps : int
        How many gaps were filled.
    """

    time_s: np.ndarray
    values: np.ndarray
    filled_rows: np.ndarray
    kept_rows: np.ndarray
    n_gaps: int


def fill_gaps(
    time_s: np.ndarray,
    values: np.ndarray,
    fill_gaps_s: float,
    *,
    source: str,
    column: str,
    lines: Callable[[], np.ndarray] | None = None,
) -> FilledGaps:
    """Fill the samples missing from a recording's uniform time grid, for gaps of up to ``fill_gaps_s``.

    With ``h`` the median step, a step of ``r = step / h`` median steps has ``n = ceil(r - 0.5)``
    grid steps: ``r`` rounded to the nearest integer, a half rounded down, so that the boundaries
    agree with :func:`check_uniform_sampling` (``r <= 1.5`` is jitter, ``1.5 < r <= 2.5`` one missing
    sample). Its ``m = n - 1`` missing samples span ``m h`` s. A gap whose span is at most
    ``fill_gaps_s`` (with 1 % margin, :data:`FILL_SPAN_TOLERANCE`) is filled:

    - the filled samples get the grid's time stamps ``t_k + j h`` (``j = 1 .. m``), continuing the
      grid from the sample ``t_k`` before the gap; on a file sampled at ``t0 + k h`` these are
      exactly the missing grid points, and on a drifting clock the grid never runs away from the
      existing samples. Existing samples keep their time stamps;
    - every column is interpolated by a not-a-knot cubic spline
      (:class:`scipy.interpolate.CubicSpline`) through the :data:`FILL_NEIGHBOURS` (8) existing samples
      on each side of the gap (nearby gaps share one spline).

    The filled time stamps then pass the rule of :func:`check_uniform_sampling`; a longer gap, a
    change of the sampling rate (more than half of the :data:`RATE_WINDOW_STEPS` recorded steps from
    a filled gap, or the last ones near the end, skip samples: a rate that halves is never filled as
    if every other sample had been dropped) and samples that crowd together raise as there, the
    gap's message naming ``fill_gaps_s``. With jitter the grid step ``h`` is the median of the
    regular steps (up to :data:`REGULAR_STEP_RATIO` times the median step), which the gaps do not
    pull up. How many samples were filled in how many gaps is logged at
    INFO on the ``estimation.formats`` logger and issued as one :class:`~estimation.DataWarning`.

    Parameters
    ----------
    time_s : ndarray, shape (N,)
        Strictly increasing, finite time stamps in s.
    values : ndarray, shape (N, C)
        The signal columns (any units; interpolated column by column).
    fill_gaps_s : float
        The longest missing span to fill, s (> 0). Single dropped samples are filled when it is at
        least one step ``h``.
    source, column, lines
        As for :func:`check_uniform_sampling`: the file, the time column and the file line of each
        sample, for the messages.

    Returns
    -------
    FilledGaps
        The filled time stamps and columns, and which rows were filled (none: the inputs as given).

    Raises
    ------
    TrialError
        As :func:`check_uniform_sampling`, for what filling does not repair.

    Examples
    --------
    >>> t = np.delete(np.arange(100) * 0.025, [40, 41, 42])  # a burst of 3 rows lost at 40 Hz
    >>> filled = fill_gaps(t, np.sin(t)[:, None], 0.1, source="x.csv", column="t")  # doctest: +SKIP
    >>> filled.filled_rows  # doctest: +SKIP
    array([40, 41, 42])
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    sampling = _check_sampling(time_s, source=source, column=column, lines=lines, fill_gaps_s=fill_gaps_s)
    if sampling is None or not np.any(sampling.counts > 1):
        if sampling is not None:
            _warn_dropped(sampling.ratio, sampling.step_s, source, lines is not None, sampling.number)
        n = time_s.size
        return FilledGaps(time_s, values, np.zeros(0, dtype=np.int64), np.arange(n, dtype=np.int64), 0)
    counts, step = sampling.counts, sampling.step_s
    kept = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    size = int(kept[-1]) + 1
    filled_rows = np.setdiff1d(np.arange(size, dtype=np.int64), kept, assume_unique=True)
    before = np.searchsorted(kept, filled_rows, side="right") - 1  # the existing sample before each
    new_time = np.empty(size)
    new_time[kept] = time_s
    new_time[filled_rows] = time_s[before] + (filled_rows - kept[before]) * step
    new_values = np.empty((size, values.shape[1]))
    new_values[kept] = values
    _interpolate(
        time_s, values, np.flatnonzero(counts > 1), before, new_time[filled_rows], filled_rows, new_values
    )
    filled = FilledGaps(new_time, new_values, filled_rows, kept, int(np.count_nonzero(counts > 1)))
    _warn_dropped(sampling.ratio, step, source, lines is not None, sampling.number)
    _report_filled(filled, counts, step, fill_gaps_s, source, lines is not None, sampling.number)
    return filled


def spline_fill(time_s: np.ndarray, values: np.ndarray, missing: np.ndarray) -> np.ndarray:
    """``values`` with the rows ``missing`` replaced by cubic splines through the other rows.

    As :func:`fill_gaps` fills a gap: a not-a-knot cubic spline through the :data:`FILL_NEIGHBOURS`
    rows on each side, evaluated at the missing rows' own time stamps.

    Parameters
    ----------
    time_s : ndarray, shape (N,)
        Strictly increasing time stamps, s.
    values : ndarray, shape (N, C)
    missing : ndarray of bool, shape (N,)
        Rows to replace; each must have a kept row before it and one after it.

    Returns
    -------
    ndarray, shape (N, C)
        A copy.
    """
    kept = np.flatnonzero(~missing)
    rows = np.flatnonzero(missing)
    out = np.array(values, dtype=np.float64)
    if rows.size == 0:
        return out
    before = np.searchsorted(kept, rows) - 1
    if before[0] < 0 or before[-1] >= kept.size - 1:
        raise ValueError("spline_fill needs a kept row before and after every missing one")
    _interpolate(time_s[kept], out[kept], np.unique(before), before, time_s[rows], rows, out)
    return out


def _interpolate(
    time_s: np.ndarray,
    values: np.ndarray,
    gaps: np.ndarray,
    before: np.ndarray,
    times: np.ndarray,
    rows: np.ndarray,
    out: np.ndarray,
) -> None:
    """Write into ``out[rows]`` the cubic splines through the existing samples around each gap.

    ``gaps`` are the existing samples after which samples are missing, ``before`` the existing
    sample before each filled row, ``times`` the filled rows' time stamps. Gaps whose
    :data:`FILL_NEIGHBOURS` neighbourhoods overlap share one spline; a long shared stretch (a file
    with dropped samples all over) is interpolated a few columns at a time, to bound the memory of the
    spline coefficients.
    """
    from scipy.interpolate import CubicSpline

    n = time_s.size
    lo = np.maximum(gaps - FILL_NEIGHBOURS + 1, 0)
    hi = np.minimum(gaps + FILL_NEIGHBOURS, n - 1)
    # Merge overlapping neighbourhoods into stretches [first, last] of existing samples.
    starts = np.concatenate([[True], lo[1:] > np.maximum.accumulate(hi)[:-1]])
    first = lo[starts]
    last = np.maximum.reduceat(hi, np.flatnonzero(starts))
    stretch_of_row = np.searchsorted(first, before, side="right") - 1
    for s, (a, b) in enumerate(zip(first.tolist(), last.tolist(), strict=True)):
        mine = np.flatnonzero(stretch_of_row == s)
        width = max(1, _SPLINE_CHUNK_VALUES // (b - a + 1))
        for c in range(0, values.shape[1], width):
            spline = CubicSpline(time_s[a : b + 1], values[a : b + 1, c : c + width], axis=0)
            out[rows[mine], c : c + width] = spline(times[mine])


def _report_filled(
    filled: FilledGaps,
    counts: np.ndarray,
    step: float,
    fill_gaps_s: float,
    source: str,
    by_line: bool,
    number: Callable[[int], int],
) -> None:
    """Log at INFO and warn once: how many samples were filled in how many gaps, and where."""
    gaps = np.flatnonzero(counts > 1)
    longest = int(gaps[np.argmax(counts[gaps])])
    kind = "lines" if by_line else "rows"
    n_filled = filled.filled_rows.size
    if gaps.size == 1:
        where = f"1 gap ({(int(counts[longest]) - 1) * step:.6g} s) before {kind[:-1]} {number(longest + 1)}"
    else:
        shown = ", ".join(str(number(int(k) + 1)) for k in gaps[:5])
        more = f" and {gaps.size - 5} more" if gaps.size > 5 else ""
        where = (
            f"{gaps.size} gaps before {kind} {shown}{more} (the longest {int(counts[longest]) - 1} "
            f"samples, {(int(counts[longest]) - 1) * step:.6g} s, before {kind[:-1]} {number(longest + 1)})"
        )
    message = (
        f"{source}: filled {n_filled} missing sample(s) in {where} by cubic-spline interpolation on "
        f"the {1.0 / step:.6g} Hz grid (fill_gaps_s={fill_gaps_s:g}); {n_filled / filled.time_s.size:.1%} "
        "of the samples are interpolated, and metadata['filled_samples'] lists their rows"
    )
    logger.info("%s", message)
    warn(message, DataWarning)


@dataclasses.dataclass(frozen=True, eq=False)
class _Sampling:
    """What :func:`_check_sampling` found: the steps' ratios, the grid steps of each, the median step."""

    ratio: np.ndarray  # each step over the grid steps it spans (1 unless filled), in median steps
    counts: np.ndarray  # grid steps each time step spans: 1, or 1 + the samples filled in it
    step_s: float
    number: Callable[[int], int]


def _check_sampling(
    time_s: np.ndarray,
    *,
    source: str,
    column: str,
    lines: Callable[[], np.ndarray] | None,
    fill_gaps_s: float | None,
) -> _Sampling | None:
    """The rule of :func:`check_uniform_sampling`, with the gaps ``fill_gaps_s`` fills counted as filled.

    Returns None for fewer than 3 samples (nothing to compare).
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    steps = np.diff(time_s)
    if steps.size < 2:
        return None
    step = float(np.median(steps))
    if fill_gaps_s is not None:
        # The regular steps only: with jitter, the gaps would pull the median (the grid step) up.
        step = float(np.median(steps[steps <= REGULAR_STEP_RATIO * step]))
    raw_ratio = steps / step
    cached: list[np.ndarray] = []

    def number(k: int) -> int:
        """The file line of sample k, or its 0-based row."""
        if lines is None:
            return k
        if not cached:
            cached.append(np.asarray(lines()))
        return int(cached[0][k])

    def where(k: int) -> str:
        return f"{'row' if lines is None else 'line'} {number(k)}"

    def at(k: int) -> str:
        if lines is None:
            return f"{source}, {column} row {k} (0-based)"
        return f"{source}, {where(k)}, column {column}"

    # Grid steps of each step, and the span of the samples missing in it (0 for a regular step).
    grid_steps = np.where(raw_ratio > REGULAR_STEP_RATIO, np.ceil(raw_ratio - 0.5), 1.0)
    spans = (grid_steps - 1.0) * step
    if fill_gaps_s is None:
        fillable = np.zeros(steps.size, dtype=bool)
    else:
        fillable = (grid_steps > 1.0) & (spans <= fill_gaps_s * (1.0 + FILL_SPAN_TOLERANCE))
    counts = np.where(fillable, grid_steps, 1.0).astype(np.int64)
    ratio = raw_ratio / counts
    rate = 1.0 / step
    window = RATE_WINDOW_STEPS
    gaps = np.flatnonzero(ratio > GAP_STEP_RATIO)
    first_gap = int(gaps[0]) if gaps.size else steps.size
    # The first window of `window` steps whose mean step is off the median, and its first odd step.
    first_window = steps.size
    if steps.size >= window:
        grid = np.concatenate([[0], np.cumsum(counts)])
        mean_ratio = (time_s[window:] - time_s[:-window]) / ((grid[window:] - grid[:-window]) * step)
        # (the margin keeps exactly 5 dropped samples in 100 inside the tolerance despite rounding)
        off = np.flatnonzero(np.abs(mean_ratio - 1.0) > RATE_WINDOW_TOLERANCE + 1e-9)
        if off.size:
            k = int(off[0])
            odd = np.flatnonzero(np.abs(ratio[k : k + window] - 1.0) > RATE_WINDOW_TOLERANCE)
            first_window = k + int(odd[0]) if odd.size else k
    # Filled gaps must not hide a change of the sampling rate: the recorded steps around each are
    # mostly regular (a rate that halves would otherwise be "filled" back to the old rate).
    first_change = _first_rate_change(raw_ratio, np.flatnonzero(fillable), window)
    if first_gap == first_window == first_change == steps.size:
        return _Sampling(ratio=ratio, counts=counts, step_s=step, number=number)
    start = min(first_gap, first_window, first_change)
    if start == first_change:  # the steps as recorded, since filling them would hide the change
        recorded = _rate_window(start, steps.size, window)
        skipping = int(np.count_nonzero(raw_ratio[recorded] > REGULAR_STEP_RATIO))
        local = float(np.median(steps[recorded]))
        raise TrialError(
            f"{at(start + 1)}: the sampling rate changes, or most samples are missing: {skipping} of the "
            f"{recorded.stop - recorded.start} recorded steps from {where(recorded.start)} to "
            f"{where(recorded.stop)} skip samples (their median is {local:.6g} s, {1.0 / local:.6g} Hz, "
            f"instead of the file's {step:.6g} s, {rate:.6g} Hz), so filling them "
            f"(fill_gaps_s={fill_gaps_s:g}) would invent more samples than were recorded. The estimator "
            "assumes uniform sampling: split the recording where the rate changes and estimate each "
            "part, or resample (interpolate) it to one uniform rate."
        )
    following = (steps / counts)[start : start + window]
    local = float(np.median(following))
    if following.size > 1 and abs(local / step - 1.0) > RATE_WINDOW_TOLERANCE:
        raise TrialError(
            f"{at(start + 1)}: the sampling rate changes: here the time step becomes {local:.6g} s "
            f"({1.0 / local:.6g} Hz; the median of the next {following.size} steps) instead of the "
            f"file's median {step:.6g} s ({rate:.6g} Hz). The estimator assumes uniform "
            f"sampling: split the recording where the rate changes and estimate each part, or resample "
            f"(interpolate) it to one uniform rate."
        )
    fix = (
        "The estimator assumes uniform sampling: split the recording there and estimate each part, "
        f"or resample (interpolate) it to a uniform {rate:.6g} Hz."
    )
    if start == first_gap:
        k = first_gap
        missing = max(2, int(round(ratio[k])) - 1)
        raise TrialError(
            f"{at(k + 1)}: a gap in the time stamps: {float(time_s[k + 1])!r} s follows "
            f"{float(time_s[k])!r} s on {where(k)}, a step of {float(steps[k]):.6g} s, "
            f"{float(ratio[k]):.3g} times the median step of {step:.6g} s (about {missing} samples "
            f"missing; {gaps.size} gap(s) of more than {GAP_STEP_RATIO:g} steps in the file"
            f"{'' if fill_gaps_s is None else ' not filled'}). {fix}"
            f"{_fill_hint(float(spans[k]), spans[~fillable], fill_gaps_s)}"
        )
    k = int(off[0])
    mean_step = float(mean_ratio[k]) * step
    if mean_step < step:
        raise TrialError(
            f"{at(start + 1)}: the samples crowd together: the {window} steps from {where(k)} to "
            f"{where(k + window)} average {mean_step:.6g} s, {1.0 - mean_step / step:.0%} less than the "
            f"median step of {step:.6g} s (at most {RATE_WINDOW_TOLERANCE:.0%} is jitter): extra samples, "
            f"or a brief change of the sampling rate. {fix}"
        )
    dropped = int(np.count_nonzero(ratio[k : k + window] > REGULAR_STEP_RATIO))
    raise TrialError(
        f"{at(start + 1)}: samples are missing: {dropped} of the {window} steps from {where(k)} to "
        f"{where(k + window)} skip a sample, so they average {mean_step:.6g} s, "
        f"{mean_step / step - 1.0:.0%} more than the median step of {step:.6g} s (at most "
        f"{RATE_WINDOW_TOLERANCE:.0%}, i.e. {RATE_WINDOW_TOLERANCE * window:.0f} dropped samples in "
        f"{window} steps, is accepted). {fix}"
        f"{_fill_hint(float(np.max(spans[k : k + window])), spans[~fillable], fill_gaps_s)}"
    )


def _first_rate_change(raw_ratio: np.ndarray, filled: np.ndarray, window: int) -> int:
    """The first filled step in whose window more than half of the recorded steps skip samples.

    The window of a filled step ``k`` is :func:`_rate_window` (the ``window`` recorded steps from
    ``k``). A step skips samples when it is more than :data:`REGULAR_STEP_RATIO` median steps long,
    so jitter, however large, never counts. Returns ``raw_ratio.size`` when there is none.
    """
    n = raw_ratio.size
    if not filled.size:
        return n
    width = min(window, n)
    begin = np.minimum(filled, n - width)
    running = np.concatenate([[0], np.cumsum(raw_ratio > REGULAR_STEP_RATIO)])
    most = np.flatnonzero(2 * (running[begin + width] - running[begin]) > width)
    return int(filled[most[0]]) if most.size else n


def _rate_window(k: int, n: int, window: int) -> slice:
    """The ``window`` steps from step ``k``; near the end the last ``window``; all when fewer."""
    width = min(window, n)
    start = min(k, n - width)
    return slice(start, start + width)


def _fill_hint(span_s: float, unfilled_spans: np.ndarray, fill_gaps_s: float | None) -> str:
    """The sentence that says whether ``fill_gaps_s`` would fill a gap whose samples span ``span_s``."""
    if span_s <= 0.0:
        return ""
    longest = MAX_SUGGESTED_FILL_S * (1.0 + FILL_SPAN_TOLERANCE)
    if span_s > longest:
        reason = (
            f" The {span_s:.6g} s missing here are too long to interpolate reliably "
            f"(fill_gaps_s is meant for gaps of up to about {MAX_SUGGESTED_FILL_S:g} s)"
        )
        if fill_gaps_s is not None:
            reason += f"; fill_gaps_s={fill_gaps_s:g} fills only gaps of up to {fill_gaps_s:g} s"
        return reason + "."
    # Suggest a span that fills every gap of the file short enough to interpolate, so one retry does.
    short = unfilled_spans[unfilled_spans <= longest]
    suggested = float(f"{max(span_s, float(np.max(short, initial=0.0))):.3g}")
    if fill_gaps_s is None:
        return (
            f" Or pass fill_gaps_s={suggested:g} to interpolate gaps of up to {suggested:g} s "
            "(cubic spline onto the grid)."
        )
    return (
        f" The {span_s:.6g} s missing here exceed fill_gaps_s={fill_gaps_s:g}; pass "
        f"fill_gaps_s={suggested:g} to interpolate gaps of up to {suggested:g} s."
    )


def _warn_dropped(
    ratio: np.ndarray, step: float, source: str, by_line: bool, number: Callable[[int], int]
) -> None:
    """Log one warning listing the samples that follow a single dropped sample (if any)."""
    dropped = np.flatnonzero(ratio > REGULAR_STEP_RATIO) + 1
    if dropped.size:
        shown = ", ".join(str(number(int(k))) for k in dropped[:5])
        more = f" and {dropped.size - 5} more" if dropped.size > 5 else ""
        kind = "lines" if by_line else "rows"
        message = (
            f"{source}: {dropped.size} single dropped sample(s): the time stamps skip one step of "
            f"{step:.6g} s before {kind} {shown}{more}; the samples are treated as uniformly spaced, so "
            "each dropped sample shifts the later ones by one step (pass fill_gaps_s to interpolate "
            "them instead)"
        )
        logger.info("%s", message)
        warn(message, DataWarning)
