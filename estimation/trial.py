"""The trial data model: the raw data of two 6D IMUs across a hinge joint.

Conventions (see ``docs/conventions.md``): float64 arrays, rows are samples, shape (N, 3),
SI units: specific force in m/s^2 (at rest it points up with norm g = 9.81 m/s^2), angular rate in
rad/s, time in s, sampling rate in Hz. IMU 1 sits on segment 1, IMU 2 on segment 2.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from estimation.exceptions import TrialError, UnitError

#: Standard gravity in m/s^2, used for unit sanity checks and rest detection.
GRAVITY_M_S2 = 9.81

#: Fewest samples a trial may hold.
MIN_SAMPLES = 20

#: Plausible sampling rates in Hz (inclusive).
MIN_SAMPLING_RATE_HZ = 1.0
MAX_SAMPLING_RATE_HZ = 100_000.0

#: A gyroscope whose 99th-percentile rate exceeds this is almost surely in deg/s (rad/s).
#: 35 rad/s is about 2000 deg/s, the largest range of common MEMS gyroscopes.
MAX_PLAUSIBLE_RATE_RAD_S = 35.0

#: An accelerometer whose median norm lies in this band (m/s^2) is almost surely in units of g.
G_UNIT_BAND_M_S2 = (0.5, 2.0)

#: Plausible median norm of an accelerometer's specific force over a trial, m/s^2: 0.5 g to 3 g.
#: At rest the norm is g; motion moves the median little (real recordings: 9.7-9.9 m/s^2, the
#: simulator's fast motion 10.2-11.7 m/s^2). Outside the band the data are in mg (~1000), were
#: converted from g twice (~96), come from a disconnected sensor (~0), or are in some other unit.
PLAUSIBLE_ACC_NORM_M_S2 = (0.5 * GRAVITY_M_S2, 3.0 * GRAVITY_M_S2)

#: Largest relative difference between a given sampling rate and the rate of the time stamps
#: (1 / their median step): 1 %. Timing jitter hardly moves the median of many steps.
SAMPLING_RATE_TOLERANCE = 0.01

SIGNAL_NAMES = ("acc1", "gyr1", "acc2", "gyr2")

#: Metadata key of the rows (0-based, increasing) that a reader filled in by interpolation
#: (``read_trial(..., fill_gaps_s=...)``); :meth:`Trial.segment` keeps it pointing at the same samples.
FILLED_SAMPLES_KEY = "filled_samples"

#: Column order of :attr:`Trial.stacked_signals`: the two rates, then the two specific forces.
STACKED_ORDER = ("gyr1", "gyr2", "acc1", "acc2")


def _as_signal(name: str, value: Any) -> np.ndarray:
    raw = np.asarray(value)
    if raw.dtype.kind not in "biuf":
        raise TrialError(
            f"{name} must be a real numeric array of shape (N, 3); got dtype {raw.dtype} "
            "(complex numbers, strings and objects are not converted)"
        )
    array = np.asarray(raw, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3:
        hint = ""
        if array.ndim == 2 and array.shape[0] == 3:
            hint = " (it looks transposed: pass rows as samples, e.g. array.T)"
        raise TrialError(f"{name} must have shape (N, 3); got {array.shape}{hint}")
    return array


def _bad_rows(array: np.ndarray) -> np.ndarray:
    """Rows of ``array`` (N, 3) holding NaN or inf (0-based); one flat test first, rows only if needed."""
    finite = np.isfinite(array)
    if finite.all():
        return np.empty(0, dtype=np.intp)
    return np.flatnonzero(~finite.all(axis=1))


def _format_rows(rows: np.ndarray, limit: int = 8) -> str:
    shown = ", ".join(str(int(r)) for r in rows[:limit])
    more = f" and {rows.size - limit} more" if rows.size > limit else ""
    return f"{shown}{more}"


def check_signal_units(acc1: np.ndarray, gyr1: np.ndarray, acc2: np.ndarray, gyr2: np.ndarray) -> None:
    """Raise :class:`UnitError` when a signal looks like it is in the wrong unit.

    Parameters
    ----------
    acc1, acc2 : ndarray, shape (N, 3)
        Specific force in m/s^2.
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rate in rad/s.

    Raises
    ------
    UnitError
        If a gyroscope's 99th-percentile rate exceeds ``MAX_PLAUSIBLE_RATE_RAD_S`` (deg/s data),
        an accelerometer's median norm lies in ``G_UNIT_BAND_M_S2`` (data in g) or outside
        ``PLAUSIBLE_ACC_NORM_M_S2`` (the message names the likely cause: mg, converted from g twice,
        a disconnected sensor).
    """
    for name, gyr in (("gyr1", gyr1), ("gyr2", gyr2)):
        rate = np.percentile(np.linalg.norm(gyr, axis=1), 99.0)
        if rate > MAX_PLAUSIBLE_RATE_RAD_S:
            raise UnitError(
                f"{name} looks like deg/s, not rad/s: its 99th-percentile rate is {rate:.1f}, "
                f"above the plausible {MAX_PLAUSIBLE_RATE_RAD_S:.0f} rad/s. Convert it "
                f"(np.deg2rad) or load the file with gyr_unit='deg/s'; pass check_units=False "
                f"if the rates are truly this large."
            )
    for name, acc in (("acc1", acc1), ("acc2", acc2)):
        norm = float(np.median(np.linalg.norm(acc, axis=1)))
        low, high = G_UNIT_BAND_M_S2
        if low <= norm <= high:
            raise UnitError(
                f"{name} looks like it is in units of g, not m/s^2: its median norm is {norm:.3f} "
                f"(gravity is {GRAVITY_M_S2} m/s^2). Multiply by {GRAVITY_M_S2} or load the file "
                f"with acc_unit='g'; pass check_units=False if this is intended."
            )
        low, high = PLAUSIBLE_ACC_NORM_M_S2
        if not low <= norm <= high:
            raise UnitError(_implausible_acc_message(name, norm))


def _implausible_acc_message(name: str, norm: float) -> str:
    """Why a median specific-force norm (m/s^2) outside ``PLAUSIBLE_ACC_NORM_M_S2`` is wrong, and the fix."""
    low, high = PLAUSIBLE_ACC_NORM_M_S2
    band = (
        f"a trial's median lies within [{low:.3g}, {high:.3g}] m/s^2, around gravity ({GRAVITY_M_S2} m/s^2)"
    )
    bypass = "pass check_units=False if this is intended."
    if norm < G_UNIT_BAND_M_S2[0]:
        return (
            f"{name} is close to zero: its median norm is {norm:.3g} m/s^2, but gravity alone gives "
            f"{GRAVITY_M_S2} m/s^2: is the sensor disconnected, or are its columns empty? Check the "
            f"sensor and the export; {bypass}"
        )
    if low <= norm * GRAVITY_M_S2 / 1000.0 <= high:
        return (
            f"{name} looks like it is in mg (milli-g), not m/s^2: its median norm is {norm:.1f}, about "
            f"{norm / 1000.0:.3g} g ({band}). Load the file with acc_unit='mg' (or multiply the "
            f"columns by {GRAVITY_M_S2 / 1000.0:g}); {bypass}"
        )
    if low <= norm / GRAVITY_M_S2 <= high:
        return (
            f"{name} looks converted from g to m/s^2 twice: its median norm is {norm:.1f} m/s^2, about "
            f"{norm / GRAVITY_M_S2:.3g} times gravity ({band}). Data already in m/s^2 must not be "
            f"loaded with acc_unit='g' (nor multiplied by {GRAVITY_M_S2}): load the file without it; "
            f"{bypass}"
        )
    return (
        f"{name} has an implausible median norm of {norm:.4g} m/s^2 ({band}). Check the unit and the "
        f"scale of its columns (acc_unit must name the file's unit: m/s^2 or g); {bypass}"
    )


@dataclasses.dataclass(frozen=True, eq=False)
class Trial:
    """Raw data of two 6D IMUs, one on each side of a hinge joint.

    Parameters
    ----------
    acc1 : array_like, shape (N, 3)
        Specific force measured by IMU 1 in its own frame, m/s^2 (points up at rest, norm 9.81).
    gyr1 : array_like, shape (N, 3)
        Angular rate measured by IMU 1 in its own frame, rad/s.
    acc2 : array_like, shape (N, 3)
        Specific force measured by IMU 2 in its own frame, m/s^2.
    gyr2 : array_like, shape (N, 3)
        Angular rate measured by IMU 2 in its own frame, rad/s.
    sampling_rate_hz : float
        Sampling rate in Hz; must lie in [1, 100000].
    time_s : array_like, shape (N,), optional
        Strictly increasing time stamps in s. When omitted, ``time_s`` is ``arange(N) / sampling_rate_hz``.
    metadata : mapping, optional
        Free-form information (file name, subject, joint); stored read-only.
    check_units : bool, default True
        Reject data that look like deg/s, g or mg, or an implausible specific force (see
        :func:`check_signal_units`). Nothing is ever converted.

    Raises
    ------
    TrialError
        Wrong shapes (a transpose is never guessed), unequal lengths, non-finite values (the rows are
        named), fewer than ``MIN_SAMPLES`` samples, an implausible sampling rate, or time stamps that do
        not increase strictly or disagree with the sampling rate (by more than
        ``SAMPLING_RATE_TOLERANCE``, 1 %).
    UnitError
        Data that look like deg/s or units of g, or a median specific force outside
        ``PLAUSIBLE_ACC_NORM_M_S2``.

    Examples
    --------
    >>> import numpy as np
    >>> from estimation import Trial
    >>> rest = np.tile([0.0, 0.0, 9.81], (100, 1))
    >>> trial = Trial(acc1=rest, gyr1=np.zeros((100, 3)), acc2=rest, gyr2=np.zeros((100, 3)),
    ...               sampling_rate_hz=100.0)
    >>> trial.n_samples, trial.duration_s
    (100, 0.99)
    """

    acc1: np.ndarray
    gyr1: np.ndarray
    acc2: np.ndarray
    gyr2: np.ndarray
    sampling_rate_hz: float
    time_s: np.ndarray | None = None
    metadata: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    check_units: dataclasses.InitVar[bool] = True

    def __post_init__(self, check_units: bool) -> None:
        signals = {name: _as_signal(name, getattr(self, name)) for name in SIGNAL_NAMES}
        lengths = {name: s.shape[0] for name, s in signals.items()}
        if len(set(lengths.values())) != 1:
            listed = ", ".join(f"{name}: {n}" for name, n in lengths.items())
            raise TrialError(f"all four signals must have the same number of samples; got {listed}")
        n = lengths["acc1"]
        if n < MIN_SAMPLES:
            raise TrialError(f"a trial needs at least {MIN_SAMPLES} samples; got {n}")
        for name, s in signals.items():
            rows = _bad_rows(s)
            if rows.size:
                raise TrialError(
                    f"{name} holds NaN or inf in {rows.size} row(s) (0-based): {_format_rows(rows)}; "
                    "remove or interpolate those samples before building the trial"
                )
        rate = self._check_rate(self.sampling_rate_hz)
        time = self._check_time(self.time_s, n, rate)
        if check_units:
            check_signal_units(signals["acc1"], signals["gyr1"], signals["acc2"], signals["gyr2"])
        # One read-only (N, 12) buffer holds the four signals (the order of STACKED_ORDER); the
        # attributes are views of it, so preprocessing gets all columns without another copy.
        stacked = np.empty((n, 12))
        for k, name in enumerate(STACKED_ORDER):
            stacked[:, 3 * k : 3 * k + 3] = signals[name]
        stacked.flags.writeable = False
        object.__setattr__(self, "_stacked", stacked)
        for k, name in enumerate(STACKED_ORDER):
            object.__setattr__(self, name, stacked[:, 3 * k : 3 * k + 3])
        object.__setattr__(self, "sampling_rate_hz", rate)
        object.__setattr__(self, "time_s", time)
        if not isinstance(self.metadata, Mapping):
            raise TrialError(f"metadata must be a mapping (e.g. a dict); got {type(self.metadata).__name__}")
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    def __reduce__(self) -> tuple:
        """Pickle support (the read-only metadata view itself cannot be pickled)."""
        return (
            _rebuild_trial,
            (
                self.acc1,
                self.gyr1,
                self.acc2,
                self.gyr2,
                self.sampling_rate_hz,
                self.time_s,
                dict(self.metadata),
            ),
        )

    @staticmethod
    def _check_rate(value: Any) -> float:
        if isinstance(value, (bool, str, bytes)):
            raise TrialError(f"sampling_rate_hz must be a number in Hz; got {value!r}")
        try:
            rate = float(value)
        except (TypeError, ValueError):
            raise TrialError(f"sampling_rate_hz must be a number in Hz; got {value!r}") from None
        if not (MIN_SAMPLING_RATE_HZ <= rate <= MAX_SAMPLING_RATE_HZ):
            raise TrialError(
                f"sampling_rate_hz must lie in [{MIN_SAMPLING_RATE_HZ:g}, {MAX_SAMPLING_RATE_HZ:g}] Hz; "
                f"got {value!r}"
            )
        return rate

    @staticmethod
    def _check_time(value: Any, n: int, rate: float) -> np.ndarray:
        if value is None:
            time = np.arange(n, dtype=np.float64) / rate
        else:
            try:
                time = np.array(value, dtype=np.float64, copy=True)
            except (TypeError, ValueError) as exc:
                raise TrialError(f"time_s must be a numeric array of shape (N,); {exc}") from None
            if time.shape != (n,):
                raise TrialError(f"time_s must have shape ({n},) like the signals; got {np.shape(value)}")
            bad = np.flatnonzero(~np.isfinite(time))
            if bad.size:
                raise TrialError(f"time_s holds NaN or inf at row(s) {_format_rows(bad)}")
            steps = np.diff(time)
            bad = np.flatnonzero(steps <= 0.0)
            if bad.size:
                raise TrialError(
                    f"time_s must increase strictly; it does not after row(s) {_format_rows(bad)} (0-based)"
                )
            median_step = float(np.median(steps))
            if abs(median_step * rate - 1.0) > SAMPLING_RATE_TOLERANCE:
                if abs(median_step * rate / 1000.0 - 1.0) <= 0.1:
                    hint = (
                        "time_s looks like milliseconds: time stamps must be in seconds, so divide "
                        "them by 1000 (load files with time_unit='ms')"
                    )
                else:
                    hint = (
                        f"the time stamps mean {1.0 / median_step:.6g} Hz, "
                        f"{abs(median_step * rate - 1.0):.1%} off the given rate (at most "
                        f"{SAMPLING_RATE_TOLERANCE:.0%} is timing jitter): pass the rate of the time "
                        "stamps, or time stamps in s that agree with the rate"
                    )
                raise TrialError(
                    f"time_s has a median step of {median_step:.6g} s but sampling_rate_hz={rate:g} "
                    f"implies {1.0 / rate:.6g} s; {hint}"
                )
        time.flags.writeable = False
        return time

    @property
    def stacked_signals(self) -> np.ndarray:
        """All four signals side by side, read-only, shape (N, 12): ``[gyr1, gyr2, acc1, acc2]``.

        Columns 0-5 in rad/s, 6-11 in m/s^2; ``acc1`` and the others are views of this array.
        """
        return self._stacked

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.acc1.shape[0])

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample, in s."""
        return float(self.time_s[-1] - self.time_s[0])

    def segment(self, start: int, stop: int) -> Trial:
        """Return the samples ``start:stop`` as a new trial (0-based, stop exclusive).

        Parameters
        ----------
        start : int
            Index of the first sample kept, ``0 <= start < stop``.
        stop : int
            Index one past the last sample kept, ``stop <= n_samples``.

        Returns
        -------
        Trial
            Same sampling rate (Hz) and metadata; its ``time_s`` (s) are the original time stamps of
            those samples (not shifted to start at 0). Units are not checked again. A list of rows under
            ``metadata["filled_samples"]`` (:data:`FILLED_SAMPLES_KEY`, the interpolated samples) keeps
            those inside the segment, renumbered from its start.

        Raises
        ------
        TrialError
            For indices outside ``0 <= start < stop <= n_samples``, or fewer than ``MIN_SAMPLES``
            samples.
        """
        if not (0 <= start < stop <= self.n_samples):
            raise TrialError(f"segment needs 0 <= start < stop <= {self.n_samples}; got {start}, {stop}")
        sl = slice(start, stop)
        metadata = dict(self.metadata)
        filled = metadata.get(FILLED_SAMPLES_KEY)
        if isinstance(filled, (list, tuple)) and all(
            isinstance(k, (int, np.integer)) and not isinstance(k, bool) for k in filled
        ):
            metadata[FILLED_SAMPLES_KEY] = [int(k) - start for k in filled if start <= k < stop]
        return Trial(
            acc1=self.acc1[sl],
            gyr1=self.gyr1[sl],
            acc2=self.acc2[sl],
            gyr2=self.gyr2[sl],
            sampling_rate_hz=self.sampling_rate_hz,
            time_s=self.time_s[sl],
            metadata=metadata,
            check_units=False,
        )

    def swapped(self) -> Trial:
        """Return the trial with IMU 1 and IMU 2 exchanged (their axes swap too)."""
        return Trial(
            acc1=self.acc2,
            gyr1=self.gyr2,
            acc2=self.acc1,
            gyr2=self.gyr1,
            sampling_rate_hz=self.sampling_rate_hz,
            time_s=self.time_s,
            metadata=dict(self.metadata),
            check_units=False,
        )

    def replace(self, **changes: Any) -> Trial:
        """Return a copy with some fields replaced (validated like a new trial, units unchecked).

        Parameters
        ----------
        **changes : array_like, float or mapping
            New values by field name: ``acc1``, ``acc2`` (m/s^2) and ``gyr1``, ``gyr2`` (rad/s), each
            of shape (N, 3); ``sampling_rate_hz`` (Hz); ``time_s`` (shape (N,), s); ``metadata``. A new
            ``sampling_rate_hz`` without a new ``time_s`` resets the time stamps to
            ``arange(N) / sampling_rate_hz``. The metadata are kept as they are unless given (so is
            ``metadata["filled_samples"]``): pass them where the rows change.

        Returns
        -------
        Trial

        Raises
        ------
        TrialError
            For an unknown field name, or values a new :class:`Trial` would reject.
        """
        fields = {name: getattr(self, name) for name in (*SIGNAL_NAMES, "sampling_rate_hz", "time_s")}
        fields["metadata"] = dict(self.metadata)
        unknown = set(changes) - set(fields)
        if unknown:
            raise TrialError(f"Trial has no field(s) {sorted(unknown)}; fields are {sorted(fields)}")
        fields.update(changes)
        if "sampling_rate_hz" in changes and "time_s" not in changes:
            fields["time_s"] = None
        return Trial(**fields, check_units=False)

    def __repr__(self) -> str:
        return (
            f"Trial(n_samples={self.n_samples}, sampling_rate_hz={self.sampling_rate_hz:g}, "
            f"duration_s={self.duration_s:.3f})"
        )


def _rebuild_trial(acc1, gyr1, acc2, gyr2, sampling_rate_hz, time_s, metadata) -> Trial:
    return Trial(
        acc1=acc1,
        gyr1=gyr1,
        acc2=acc2,
        gyr2=gyr2,
        sampling_rate_hz=sampling_rate_hz,
        time_s=time_s,
        metadata=metadata,
        check_units=False,
    )
