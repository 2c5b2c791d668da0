"""One file per IMU: read each IMU's recording and pair the two on IMU 1's time stamps (a Trial).

Many IMUs and their apps write one file per sensor, each with its own time stamps.
:func:`read_imu_csv` reads one (the columns :data:`~estimation.csv_columns.IMU_CSV_COLUMNS`, ``t``,
``acc_x`` .. ``gyr_z``, with every option of :func:`~estimation.formats.read_csv`), and
:func:`pair_imus` makes the trial: IMU 1's samples where both recorded, with IMU 2's signals
interpolated at IMU 1's time stamps (shifted by a known clock offset) by a not-a-knot cubic spline
(:class:`scipy.interpolate.CubicSpline`) through IMU 2's own time stamps. Both must run at one
sampling rate (within 1 %): interpolating a slower IMU onto a faster grid would make its noise
correlated from sample to sample, which the estimator's white-noise weights do not allow for. See
docs/data_model.md, "One file per IMU".
"""

from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from estimation.csv_columns import IMU_CSV_COLUMNS
from estimation.csv_format import _read_columns
from estimation.exceptions import TrialError
from estimation.imu_clock_offset import ClockOffset, search_clock_offset
from estimation.plausibility import check_constant_signals
from estimation.trial import MIN_SAMPLES, SAMPLING_RATE_TOLERANCE, Trial, _as_signal, _bad_rows, _format_rows

logger = logging.getLogger("estimation.formats")

__all__ = ["IMU_CSV_COLUMNS", "ClockOffset", "ImuRecording", "find_clock_offset", "pair_imus", "read_imu_csv"]

#: Metadata key of a paired trial: the sources, the clock offset and the rows of each IMU used.
PAIRED_KEY = "paired_imus"

#: The clock-offset search of recordings this long or longer says it started (it takes seconds:
#: 3.6 s at 256,000 samples, benchmarks/pairing_timing.py).
PROGRESS_SAMPLES = 100_000

#: Marker of a progress record (shown by the command line unless -q).
_PROGRESS = {"progress": True}


@dataclasses.dataclass(frozen=True, eq=False)
class ImuRecording:
    """One IMU's samples, with its own time stamps.

    Parameters
    ----------
    acc : array_like, shape (N, 3)
        Specific force in the sensor's frame, m/s^2.
    gyr : array_like, shape (N, 3)
        Angular rate in the same frame, rad/s.
    sampling_rate_hz : float
        Sampling rate, Hz, in [1, 100000].
    time_s : array_like, shape (N,), optional
        Strictly increasing time stamps, s (``arange(N) / sampling_rate_hz`` when omitted); their
        median step must agree with the rate within 1 %.
    source : str, optional
        Where the samples come from (a file name), for the messages.

    Raises
    ------
    TrialError
        Wrong shapes, unequal lengths, non-finite values, fewer than ``MIN_SAMPLES`` samples, an
        implausible rate or time stamps that do not increase or disagree with it.
    """

    acc: np.ndarray
    gyr: np.ndarray
    sampling_rate_hz: float
    time_s: np.ndarray | None = None
    source: str | None = None

    def __post_init__(self) -> None:
        prefix = "" if self.source is None else f"{self.source}: "
        try:
            acc, gyr = _as_signal("acc", self.acc), _as_signal("gyr", self.gyr)
            if acc.shape[0] != gyr.shape[0]:
                raise TrialError(
                    f"acc and gyr must have the same number of samples; got {acc.shape[0]} and {gyr.shape[0]}"
                )
            if acc.shape[0] < MIN_SAMPLES:
                raise TrialError(f"a recording needs at least {MIN_SAMPLES} samples; got {acc.shape[0]}")
            for name, signal in (("acc", acc), ("gyr", gyr)):
                rows = _bad_rows(signal)
                if rows.size:
                    raise TrialError(
                        f"{name} holds NaN or inf in {rows.size} row(s) (0-based): {_format_rows(rows)}; "
                        "remove or interpolate those samples"
                    )
            rate = Trial._check_rate(self.sampling_rate_hz)
            time = Trial._check_time(self.time_s, acc.shape[0], rate)
        except TrialError as exc:
            raise TrialError(f"{prefix}{exc}") from None
        for name, value in (("acc", acc), ("gyr", gyr), ("time_s", time)):
            value = np.array(value, dtype=np.float64)
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        object.__setattr__(self, "sampling_rate_hz", rate)

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.acc.shape[0])


def read_imu_csv(
    path: str | os.PathLike[str],
    *,
    column_map: Mapping[str, str] | None = None,
    gyr_unit: str | None = None,
    acc_unit: str | None = None,
    time_unit: str | None = None,
    sampling_rate_hz: float | None = None,
    check_units: bool = True,
    delimiter: str | None = None,
    fill_gaps_s: float | None = None,
) -> ImuRecording:
    """Read one IMU's recording from a CSV file with the columns ``t, acc_x .. acc_z, gyr_x .. gyr_z``.

    The file is read as :func:`~estimation.formats.read_csv` reads a trial (header, units in the
    header, delimiter and decimal comma, comments, the checks of the values and time stamps, filling
    gaps), with :data:`IMU_CSV_COLUMNS` as the column names: ``column_map`` maps those to the file's
    (``{"gyr_x": "Gyr_X", "t": "SampleTimeFine"}``; a leading ``-`` reads a column negated).

    Parameters
    ----------
    path : str or path-like
    column_map, gyr_unit, acc_unit, time_unit, sampling_rate_hz, delimiter, fill_gaps_s
        As for :func:`~estimation.formats.read_csv`; the keys of ``column_map`` are
        :data:`IMU_CSV_COLUMNS`.
    check_units : bool, default True
        Reject a column constant over the whole file (a frozen or disconnected sensor). The unit
        checks (deg/s, g) run when the two recordings are paired (:func:`pair_imus`).

    Returns
    -------
    ImuRecording
        ``source`` is ``str(path)``.

    Raises
    ------
    TrialFormatError, TrialError, FileNotFoundError
        As :func:`~estimation.formats.read_csv` (the messages name the file, line and column).
    """
    path = Path(path)
    read = _read_columns(
        path,
        IMU_CSV_COLUMNS,
        column_map=column_map,
        gyr_unit=gyr_unit,
        acc_unit=acc_unit,
        time_unit=time_unit,
        sampling_rate_hz=sampling_rate_hz,
        delimiter=delimiter,
        fill_gaps_s=fill_gaps_s,
    )
    if check_units:
        try:
            check_constant_signals(read.signals, read.labels)
        except TrialError as exc:
            raise TrialError(f"{path}: {exc}") from None
    return ImuRecording(
        acc=read.signals["acc"],
        gyr=read.signals["gyr"],
        sampling_rate_hz=read.sampling_rate_hz,
        time_s=read.time_s,
        source=str(path),
    )


def find_clock_offset(
    imu1: ImuRecording,
    imu2: ImuRecording,
    *,
    offset_range_s: tuple[float, float] | None = None,
    min_overlap_s: float | None = None,
) -> ClockOffset:
    """Search every clock offset between two recordings for the one that pairs them as a hinge.

    For IMUs on separate clocks (the search, its statistics and when an offset counts as found:
    :mod:`estimation.imu_clock_offset`). The result's ``offset_s`` is the ``time_offset_s`` of
    :func:`pair_imus`; ``pair_imus(imu1, imu2, time_offset_s="auto")`` runs this search and pairs at
    its offset.

    Parameters
    ----------
    imu1, imu2 : ImuRecording
        At one sampling rate (within 1 %).
    offset_range_s : (float, float), optional
        Search only offsets from the first to the second, s (default: every offset that leaves
        ``min_overlap_s``).
    min_overlap_s : float, optional
        Least overlap of the two recordings at an offset searched, s (default: half of the shorter).

    Returns
    -------
    ClockOffset
        ``found`` says whether the offset is clear, ``reason`` why not.

    Raises
    ------
    TrialError
        Recordings at different rates, bad ``offset_range_s`` or ``min_overlap_s``.
    """
    names = _names(imu1, imu2)
    rate = _common_rate(imu1, imu2, names)
    if max(imu1.n_samples, imu2.n_samples) >= PROGRESS_SAMPLES:
        logger.info(
            "searching the clock offset of %s (%d samples) and %s (%d samples) ...",
            names[1], imu1.n_samples, names[2], imu2.n_samples, extra=_PROGRESS,
        )  # fmt: skip
    biases = [_rest_bias(imu) for imu in (imu1, imu2)]
    rates = [
        imu.gyr if bias is None else imu.gyr - bias for imu, bias in zip((imu1, imu2), biases, strict=True)
    ]
    try:
        found = search_clock_offset(
            rates[0], imu1.time_s, rates[1], imu2.time_s, rate,
            offset_range_s=offset_range_s, min_overlap_s=min_overlap_s,
        )  # fmt: skip
    except TrialError as exc:
        raise TrialError(f"{_sources(imu1, imu2)}{exc}") from None
    return dataclasses.replace(
        found,
        gyr1_bias_rad_s=None if biases[0] is None else tuple(float(b) for b in biases[0]),
        gyr2_bias_rad_s=None if biases[1] is None else tuple(float(b) for b in biases[1]),
    )


def _rest_bias(imu: ImuRecording) -> np.ndarray | None:
    """The gyroscope bias of one recording from its rest phases, rad/s; None where it has none.

    A gyroscope bias violates the gyroscope constraint by a term that moves with the motion, and
    a lag can trade against it: with biases of 0.02 rad/s the lag of a minute of slow motion came
    out 3 samples off, without them exact. The rest phases are those of
    :func:`estimation.preprocessing.estimate_gyro_bias`, on a trial of the recording with itself.
    """
    from estimation.preprocessing import estimate_gyro_bias  # deferred: preprocessing loads scipy.signal

    alone = Trial(
        acc1=imu.acc, gyr1=imu.gyr, acc2=imu.acc, gyr2=imu.gyr,
        sampling_rate_hz=imu.sampling_rate_hz, time_s=imu.time_s, check_units=False,
    )  # fmt: skip
    bias, _, _ = estimate_gyro_bias(alone)
    return bias


def _drift_ppm(value: float | None) -> float:
    """A given ``clock_drift_ppm``: finite and below the 1 % two rates may differ by."""
    if value is None:
        return 0.0
    try:
        drift = float(value)
    except (TypeError, ValueError):
        drift = float("nan")
    if isinstance(value, (bool, str)) or not (np.isfinite(drift) and abs(drift) < 1e4):
        raise TrialError(f"clock_drift_ppm must be a finite number of ppm below 10000 (1 %); got {value!r}")
    return drift


def _sources(imu1: ImuRecording, imu2: ImuRecording) -> str:
    """``"IMU 1 = a.csv, IMU 2 = b.csv: "`` for the messages; "" for recordings without sources."""
    if imu1.source is None and imu2.source is None:
        return ""
    return f"IMU 1 = {imu1.source or 'unnamed'}, IMU 2 = {imu2.source or 'unnamed'}: "


def _names(imu1: ImuRecording, imu2: ImuRecording) -> dict[int, str]:
    """Each recording's name for the messages, after checking both are recordings."""
    for name, imu in (("imu1", imu1), ("imu2", imu2)):
        if not isinstance(imu, ImuRecording):
            raise TrialError(f"{name} must be an ImuRecording (read_imu_csv); got {type(imu).__name__}")
    return {1: imu1.source or "IMU 1", 2: imu2.source or "IMU 2"}


def _common_rate(imu1: ImuRecording, imu2: ImuRecording, names: Mapping[int, str]) -> float:
    """IMU 1's sampling rate, Hz, where IMU 2's agrees with it within 1 %."""
    rate1, rate2 = imu1.sampling_rate_hz, imu2.sampling_rate_hz
    if abs(rate2 - rate1) > SAMPLING_RATE_TOLERANCE * rate1:
        raise TrialError(
            f"IMU 1 ({names[1]}) samples at {rate1:g} Hz and IMU 2 ({names[2]}) at {rate2:g} Hz: pairing "
            "puts IMU 2 on IMU 1's time stamps and needs one rate (within 1 %); resample the faster one "
            "to the slower one's rate first (e.g. scipy.signal.resample_poly)"
        )
    return rate1


def pair_imus(
    imu1: ImuRecording,
    imu2: ImuRecording,
    *,
    time_offset_s: float | str = 0.0,
    offset_range_s: tuple[float, float] | None = None,
    clock_drift_ppm: float | None = None,
    check_units: bool = True,
) -> Trial:
    """The trial of two IMUs recorded separately: IMU 1's time stamps, IMU 2 interpolated there.

    IMU 1's sample at time ``t`` is paired with IMU 2's signals at
    ``t + time_offset_s + clock_drift_ppm * 1e-6 * (t - t0)`` on IMU 2's clock (``t0``: IMU 1's first
    time stamp), interpolated by a not-a-knot cubic spline through IMU 2's samples; only IMU 1's samples
    whose partner lies within IMU 2's recording are kept. The interpolation passes the motion
    (below ~10 Hz at 100 Hz) unchanged and averages IMU 2's white noise a little (to 0.76 of its
    variance half-way between two samples, 0.87 a quarter of the way), so the estimator's noise
    model stays on the safe side.

    Parameters
    ----------
    imu1, imu2 : ImuRecording
        The IMU on segment 1 and the one on segment 2, at one sampling rate (within 1 %).
    time_offset_s : float or "auto", default 0
        How far IMU 2's time stamps lag IMU 1's for the same instant, s (the sign of
        ``EstimationOptions.time_offset_s``): 0 when both share one clock. An offset left in the data
        (up to 5 s) is found by the estimator's ``time_offset_s="auto"``. ``"auto"``: search every
        offset that leaves half of the shorter recording overlapping (:func:`find_clock_offset`), for
        IMUs on separate clocks; an offset that is not clear raises :class:`TrialError` with the
        reason.
    offset_range_s : (float, float), optional
        With ``time_offset_s="auto"``: search only offsets from the first to the second, s.
    clock_drift_ppm : float, optional
        How much faster IMU 2's clock runs than IMU 1's, ppm (its offset grows by this times 1e-6 s per
        s); 0 by default. With ``"auto"`` it is measured (over overlaps of 60 s or more) and must not
        be given.
    check_units : bool, default True
        Run the unit checks of :class:`~estimation.trial.Trial` (deg/s, g) on the pair.

    Returns
    -------
    Trial
        IMU 1's time stamps and sampling rate; ``metadata["paired_imus"]`` holds both sources, the
        offset, the first and last row (0-based) of IMU 1 used and, with ``"auto"``, the search's
        :meth:`ClockOffset.to_dict`.

    Raises
    ------
    TrialError
        Recordings at different rates, that overlap by fewer than ``MIN_SAMPLES`` samples (the
        message gives both time spans and the offset), or whose offset the search does not find.
    UnitError
        Data that look like deg/s or g (the message names acc1 .. gyr2: 1 is ``imu1``'s file).
    """
    names = _names(imu1, imu2)
    rate1 = _common_rate(imu1, imu2, names)
    search = None
    if isinstance(time_offset_s, str) and time_offset_s == "auto":
        if clock_drift_ppm is not None:
            raise TrialError("time_offset_s='auto' measures the clocks' drift; leave clock_drift_ppm out")
        search = find_clock_offset(imu1, imu2, offset_range_s=offset_range_s)
        if not search.found:
            raise TrialError(f"{_sources(imu1, imu2)}{search.reason}")
        offset, drift_ppm = search.offset_s, search.drift_ppm
    else:
        drift_ppm = _drift_ppm(clock_drift_ppm)
        if offset_range_s is not None:
            raise TrialError(
                "offset_range_s bounds the search of time_offset_s='auto'; give one or the other"
            )
        try:
            offset = float(time_offset_s)
        except (TypeError, ValueError):
            offset = float("nan")
        if isinstance(time_offset_s, bool) or not np.isfinite(offset):
            raise TrialError(
                f"time_offset_s must be a finite number of seconds or 'auto'; got {time_offset_s!r}"
            )
    partner = imu1.time_s + offset + 1e-6 * drift_ppm * (imu1.time_s - imu1.time_s[0])
    first, last = imu2.time_s[0], imu2.time_s[-1]
    kept = np.flatnonzero((partner >= first) & (partner <= last))
    if kept.size < MIN_SAMPLES:
        raise TrialError(
            f"IMU 1 ({names[1]}) spans {imu1.time_s[0]:.6g} .. {imu1.time_s[-1]:.6g} s and IMU 2 "
            f"({names[2]}) {first:.6g} .. {last:.6g} s on its clock; with time_offset_s={offset:g} they "
            f"overlap in {kept.size} sample(s), fewer than {MIN_SAMPLES}: are they of one session, with "
            "time stamps on one clock? Give the clock offset as time_offset_s, or 'auto' to search for it"
        )
    rows = slice(int(kept[0]), int(kept[-1]) + 1)
    from scipy.interpolate import CubicSpline  # deferred: it loads scipy.spatial (see fill_gaps)

    # One column at a time: the spline's coefficients (4 per sample) of all six would take 190 MB at
    # 10^6 samples.
    signals = np.hstack([imu2.acc, imu2.gyr])
    at = np.column_stack([CubicSpline(imu2.time_s, column)(partner[rows]) for column in signals.T])
    dropped = (rows.start, imu1.n_samples - rows.stop)
    logger.info(
        "paired %s (IMU 1) and %s (IMU 2): %d samples at %g Hz, IMU 2 interpolated at IMU 1's time "
        "stamps + %g s (drifting by %g ppm); %d samples of IMU 1 before and %d after IMU 2's recording "
        "left out",
        names[1], names[2], kept.size, rate1, offset, drift_ppm, *dropped,
    )  # fmt: skip
    metadata: dict[str, Any] = {
        PAIRED_KEY: {
            "imu1_source": imu1.source,
            "imu2_source": imu2.source,
            "time_offset_s": offset,
            "clock_drift_ppm": drift_ppm,
            "imu1_rows": [rows.start, rows.stop - 1],
        }
    }
    if search is not None:
        metadata[PAIRED_KEY]["clock_offset_search"] = search.to_dict()
    try:
        return Trial(
            acc1=imu1.acc[rows],
            gyr1=imu1.gyr[rows],
            acc2=at[:, :3],
            gyr2=at[:, 3:],
            sampling_rate_hz=rate1,
            time_s=imu1.time_s[rows],
            metadata=metadata,
            check_units=check_units,
        )
    except TrialError as exc:
        raise type(exc)(f"IMU 1 = {names[1]}, IMU 2 = {names[2]}: {exc}") from None
