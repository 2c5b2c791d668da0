"""Samples at a sensor's range limit (saturation): found in the data, left out of the fit.

A saturated gyroscope or accelerometer reports its range limit instead of the true value, and the
hinge constraints at those samples are then wrong by however far the true value lay beyond it. On
simulated ``fast`` motion with the gyroscope range at the 99th (95th) percentile of the rates, the
axis error grew from 0.02 deg to 1.0 (3.5) deg before these samples were left out.

A column counts as saturated at its largest (smallest) value when that value occurs in at least
:data:`MIN_SAMPLES_AT_LIMIT` samples and lies beyond the smallest range a MEMS sensor has
(:data:`MIN_GYR_LIMIT_RAD_S`, :data:`MIN_ACC_LIMIT_M_S2`): a saturated sensor repeats the same
full-scale code, while an unsaturated peak of a continuous signal is reached once. A smooth peak of a
finely quantised signal at a high sampling rate can repeat its largest value too; that leaves out
the samples around one peak, and the reasons say so.

The low-pass spreads each wrong value over its neighbours, so every sample within
:data:`REACH_PERIODS` periods of the cutoff of a saturated one is left out (both residuals: the
accelerometer constraint uses the rates too).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from estimation.trial import GRAVITY_M_S2

#: A column's extreme value counts as its range limit when at least this many samples reach it.
MIN_SAMPLES_AT_LIMIT = 2

#: No gyroscope's range ends below this (the smallest common MEMS range is 125 deg/s = 2.18 rad/s).
MIN_GYR_LIMIT_RAD_S = 2.0

#: No accelerometer's range ends below this (the smallest common MEMS range is 2 g).
MIN_ACC_LIMIT_M_S2 = 1.5 * GRAVITY_M_S2

#: Samples within this many cutoff periods of a saturated one are left out (after a low-pass).
REACH_PERIODS = 2.0

#: Samples within this many of a saturated one are left out without a low-pass (the finite
#: differences of the angular acceleration reach one sample on either side).
REACH_UNFILTERED = 1

#: Names of the columns of ``Trial.stacked_signals``.
COLUMN_NAMES = tuple(f"{signal}_{axis}" for signal in ("gyr1", "gyr2", "acc1", "acc2") for axis in "xyz")


@dataclasses.dataclass(frozen=True)
class Saturation:
    """The saturated values of a trial.

    Attributes
    ----------
    mask : ndarray of bool, shape (N,)
        Samples where at least one column is at its range limit.
    columns : tuple of (str, float, int)
        Each saturated column's name (``"gyr1_z"``), the limit it reached (rad/s or m/s^2, signed)
        and how many samples reached it.
    """

    mask: np.ndarray
    columns: tuple[tuple[str, float, int], ...]

    @property
    def n_saturated(self) -> int:
        """Samples with a value at a range limit."""
        return int(np.count_nonzero(self.mask))

    def excluded(self, reach: int) -> np.ndarray:
        """Samples within ``reach`` samples of a saturated one, bool mask (N,)."""
        if reach <= 0:
            return self.mask.copy()
        counts = np.convolve(self.mask.astype(np.int64), np.ones(2 * reach + 1, dtype=np.int64), mode="same")
        return counts > 0

    def describe(self) -> str:
        """The saturated columns in words (:func:`describe_columns`)."""
        return describe_columns(self.columns)


def describe_columns(columns: tuple[tuple[str, float, int], ...]) -> str:
    """Saturated columns in words, grouped by limit: ``"gyr1_x, gyr2_z at +-4.91 rad/s (58 values)"``.

    ``columns`` as :attr:`Saturation.columns` (name, signed limit in rad/s or m/s^2, count). Signs:
    ``+-`` when both ends of the range were reached, else the one that was.
    """
    groups: dict[tuple[str, float], list[tuple[str, float, int]]] = {}
    for name, limit, count in columns:
        groups.setdefault((name[:3], abs(limit)), []).append((name, limit, count))
    parts = []
    for (kind, size), members in groups.items():
        unit = "rad/s" if kind == "gyr" else "m/s^2"
        names = ", ".join(dict.fromkeys(name for name, _, _ in members))
        signs = {np.sign(limit) for _, limit, _ in members}
        sign = "+-" if len(signs) == 2 else ("+" if signs == {1.0} else "-")
        values = sum(count for _, _, count in members)
        parts.append(f"{names} at {sign}{size:.4g} {unit} ({values} values)")
    return "; ".join(parts)


def find_saturation(stacked: np.ndarray) -> Saturation | None:
    """The values of ``stacked`` (N, 12), ``[gyr1, gyr2, acc1, acc2]``, at a range limit; None if none.

    Parameters
    ----------
    stacked : ndarray, shape (N, 12)
        ``Trial.stacked_signals``: rad/s in columns 0-5, m/s^2 in 6-11.

    Returns
    -------
    Saturation or None
    """
    floors = np.repeat([MIN_GYR_LIMIT_RAD_S, MIN_ACC_LIMIT_M_S2], 6)
    top, bottom = column_extremes(stacked)
    candidates = [
        (column, value)
        for column in range(stacked.shape[1])
        for value in (top[column], bottom[column])
        if abs(value) >= floors[column]
    ]
    if not candidates:
        return None
    mask = np.zeros(stacked.shape[0], dtype=bool)
    columns = []
    for column, value in candidates:
        at_limit = stacked[:, column] == value
        count = int(np.count_nonzero(at_limit))
        if count >= MIN_SAMPLES_AT_LIMIT:
            mask |= at_limit
            columns.append((COLUMN_NAMES[column], float(value), count))
    if not columns:
        return None
    return Saturation(mask=mask, columns=tuple(columns))


#: Rows folded into one row of the reduction in :func:`column_extremes`.
_FOLD_ROWS = 64


def column_extremes(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest and smallest value of each column of a C-contiguous ``x`` (N, C).

    A reduction over the rows of an (N, 12) array walks 12 values at a time (1.5 ms for 64,000 rows);
    folded into rows of ``_FOLD_ROWS * C`` values, it runs along contiguous memory (0.25 ms).
    """
    n, c = x.shape
    whole = (n // _FOLD_ROWS) * _FOLD_ROWS
    if whole == 0:
        return x.max(axis=0), x.min(axis=0)
    folded = np.ascontiguousarray(x[:whole]).reshape(-1, _FOLD_ROWS * c)
    top = np.concatenate([folded.max(axis=0).reshape(_FOLD_ROWS, c), x[whole:]])
    bottom = np.concatenate([folded.min(axis=0).reshape(_FOLD_ROWS, c), x[whole:]])
    return top.max(axis=0), bottom.min(axis=0)


def exclusion_reach(sampling_rate_hz: float, cutoff_hz: float | None) -> int:
    """Samples on either side of a saturated one that are left out (module docstring)."""
    if cutoff_hz is None:
        return REACH_UNFILTERED
    return int(math.ceil(REACH_PERIODS * sampling_rate_hz / cutoff_hz))
