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
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping

import numpy as np

from estimation.exceptions import DataWarning, TrialError, warn

# The file formats log under the name of the public module that documents them, where users filter it.
logger = logging.getLogger("estimation.formats")

__all__ = [
    "GAP_STEP_RATIO",
    "RATE_WINDOW_STEPS",
    "RATE_WINDOW_TOLERANCE",
    "REGULAR_STEP_RATIO",
    "check_constant_signals",
    "check_uniform_sampling",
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

_UNITS = {"gyr": "rad/s", "acc": "m/s^2"}
_KINDS = {"gyr": "gyroscope", "acc": "accelerometer"}
_ESCAPE = "pass check_units=False to load the data anyway"


def _vector(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{float(v):.6g}" for v in values) + "]"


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
        ``acc1``, ``gyr1``, ``acc2``, ``gyr2``: specific force in m/s^2 and angular rate in rad/s.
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
    for imu in ("1", "2"):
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
                f"{names(gyr, everything)}, {names(acc, everything)} of IMU {imu} never change ({held}), "
                f"but a working IMU's readings always vary with its noise. Check the sensor and the "
                f"export; {_ESCAPE}."
            )
    for imu in ("1", "2"):
        for signal, other in ((f"gyr{imu}", f"acc{imu}"), (f"acc{imu}", f"gyr{imu}")):
            axes = constant[signal]
            if not axes.any():
                continue
            kind, unit = signal[:3], _UNITS[signal[:3]]
            if axes.all():
                raise TrialError(
                    f"{signal} ({names(signal, axes)}) is constant over the whole file "
                    f"({_vector(signals[signal][0])} {unit} in every sample) while {other} varies: the "
                    f"{_KINDS[kind]} of IMU {imu} is off, or the export filled its columns. Check the "
                    f"sensor and the export; {_ESCAPE}."
                )
            values = ", ".join(f"{float(v):.6g}" for v in signals[signal][0][axes])
            raise TrialError(
                f"column(s) {names(signal, axes)} constant over the whole file ({values} {unit} in every "
                f"sample) while the other columns of IMU {imu} vary: a dead sensor axis, or a column the "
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
        one uniform rate.
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    steps = np.diff(time_s)
    if steps.size < 2:
        return np.zeros(0, dtype=np.int64)
    step = float(np.median(steps))
    ratio = steps / step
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

    rate = 1.0 / step
    window = RATE_WINDOW_STEPS
    gaps = np.flatnonzero(ratio > GAP_STEP_RATIO)
    first_gap = int(gaps[0]) if gaps.size else steps.size
    # The first window of `window` steps whose mean step is off the median, and its first odd step.
    first_window = steps.size
    if steps.size >= window:
        mean_ratio = (time_s[window:] - time_s[:-window]) / (window * step)
        # (the margin keeps exactly 5 dropped samples in 100 inside the tolerance despite rounding)
        off = np.flatnonzero(np.abs(mean_ratio - 1.0) > RATE_WINDOW_TOLERANCE + 1e-9)
        if off.size:
            k = int(off[0])
            odd = np.flatnonzero(np.abs(ratio[k : k + window] - 1.0) > RATE_WINDOW_TOLERANCE)
            first_window = k + int(odd[0]) if odd.size else k
    if first_gap == first_window == steps.size:
        _warn_dropped(ratio, step, source, lines is not None, number)
        return np.flatnonzero(ratio > REGULAR_STEP_RATIO) + 1
    start = min(first_gap, first_window)
    following = steps[start : start + window]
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
            f"missing; {gaps.size} gap(s) of more than {GAP_STEP_RATIO:g} steps in the file). {fix}"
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
            "each dropped sample shifts the later ones by one step"
        )
        logger.info("%s", message)
        warn(message, DataWarning)
