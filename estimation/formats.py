"""Reading and writing trials: the CSV and NPZ file formats (see ``docs/data_model.md``).

Two formats are supported, chosen by the file suffix:

``.csv``
    A text table: one header line, then one row of numbers per sample, separated by commas (or
    semicolons or tabs, detected from the header); ``#`` comment lines and empty lines may come
    anywhere. The columns are :data:`CSV_COLUMNS` (SI units, ``t`` in s) in any order, matched
    ignoring case, optionally with a unit in brackets (``gyr1_x [deg/s]``); extra columns are
    ignored. Other names and units are read through ``column_map`` and the ``*_unit`` options.
``.npz``
    A NumPy archive with the arrays :data:`NPZ_KEYS`, read with ``allow_pickle=False``. It keeps the
    sampling rate and the metadata (as JSON) exactly.

Unit conversions happen only when asked for (``gyr_unit="deg/s"``, ``acc_unit="g"``,
``time_unit="ms"``, or a unit in a CSV header such as ``gyr1_x [deg/s]``, which is logged); data are
never converted silently. The unit sanity checks of
:class:`~estimation.trial.Trial` still run after the conversion, so a deg/s file read as rad/s
raises :class:`~estimation.exceptions.UnitError`. Files are also checked as recordings
(:mod:`estimation.plausibility`): no signal column may be constant over the whole file, and the
time stamps must sample uniformly (a single dropped sample is only logged), unless ``fill_gaps_s``
fills the samples missing in short gaps by interpolation.

This module reads and writes by suffix (:func:`read_trial`, :func:`write_trial`) and re-exports the
formats' public names from the modules that hold them: :mod:`estimation.csv_format` and
:mod:`estimation.csv_columns` (CSV), :mod:`estimation.npz_format` (NPZ) and
:mod:`estimation.truth_sidecar` (the ground-truth sidecar); :mod:`estimation.format_units` and
:mod:`estimation.format_io` hold what they share.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from estimation.csv_columns import CSV_COLUMNS
from estimation.csv_format import read_csv, write_csv
from estimation.exceptions import TrialFormatError
from estimation.npz_format import NPZ_KEYS, read_npz, write_npz
from estimation.trial import Trial
from estimation.truth_sidecar import TRUTH_SUFFIX, read_truth, truth_path, write_truth

__all__ = [
    "CSV_COLUMNS",
    "NPZ_KEYS",
    "SUPPORTED_SUFFIXES",
    "TRUTH_SUFFIX",
    "read_csv",
    "read_npz",
    "read_trial",
    "read_truth",
    "truth_path",
    "write_csv",
    "write_npz",
    "write_trial",
    "write_truth",
]

#: File suffixes understood by :func:`read_trial` and :func:`write_trial` (case-insensitive).
SUPPORTED_SUFFIXES = (".csv", ".npz")


# --------------------------------------------------------------------------------------------------
# Dispatch
# --------------------------------------------------------------------------------------------------


def read_trial(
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
) -> Trial:
    r"""Read a trial from a ``.csv`` or ``.npz`` file, chosen by the suffix.

    Parameters
    ----------
    path : str or path-like
        File to read; the suffix (case-insensitive) must be one of :data:`SUPPORTED_SUFFIXES`.
    column_map : mapping of str to str, optional
        CSV only: maps hingeaxis column names (:data:`CSV_COLUMNS`) to the file's column names, e.g.
        ``{"gyr1_x": "GyrX_thigh"}``; a value starting with ``-`` reads that column negated
        (``{"gyr1_y": "-GyrY"}``). Unmapped columns keep their own names.
    gyr_unit : {"rad/s", "deg/s"}, optional
        Unit of the angular rates in the file; converted to rad/s with ``np.deg2rad``. When omitted
        (None), the unit a CSV header gives (``gyr1_x [deg/s]``), else rad/s; when given, a unit in
        a CSV header must agree with it.
    acc_unit : {"m/s^2", "g", "mg"}, optional
        Unit of the specific force in the file; "g" is multiplied by ``GRAVITY_M_S2`` (9.81 m/s^2),
        "mg" (milli-g) by ``GRAVITY_M_S2 / 1000``. When omitted, the CSV header's unit, else m/s^2.
    time_unit : {"s", "ms", "us", "ns"}, optional
        Unit of the time stamps in the file ("us": microseconds); "ms" is divided by 1000, "us" by
        10^6, "ns" by 10^9. When omitted, the CSV header's unit (``t [ms]``), else s.
    sampling_rate_hz : float, optional
        CSV only: sampling rate in Hz. Required when the file has no ``t`` column; otherwise
        inferred from the median time step when omitted, or checked against it (within 1 %) when
        given (NPZ files store it).
    check_units : bool, default True
        Run the plausibility checks on the converted data: no signal column constant over the whole
        file (a frozen or disconnected sensor), then the unit checks of
        :class:`~estimation.trial.Trial` (deg/s, g, mg, converted twice, an accelerometer reading
        zero).
    delimiter : {None, ",", ";", "\t"}, default None
        CSV only: the character between the fields. None detects it from the header: the one of
        ``,``, ``;`` and tab that occurs there, or of several the one that splits the header into
        the required columns (see :func:`read_csv`). With ``;`` or tab the numbers may be written
        with a decimal comma (``-0,0957``).
    fill_gaps_s : float, optional
        Fill in the samples missing from the uniform time grid (median step ``h``), in every gap whose
        missing samples span at most this many seconds (``m`` missing samples span ``m h``; with
        jitter ``m`` is the step over ``h`` rounded, minus one). The filled rows get the grid's time
        stamps and every column a cubic-spline interpolation of the existing samples around the gap;
        the existing rows keep their time stamps (:func:`~estimation.plausibility.fill_gaps`). A
        longer gap, a change of the sampling rate or samples that crowd together still raise. How
        many samples were filled is logged at INFO and issued as one
        :class:`~estimation.exceptions.DataWarning`. None (the default) fills nothing.

    Returns
    -------
    Trial
        The data in SI units; ``metadata["source_file"]`` is ``str(path)``. With ``fill_gaps_s``,
        ``metadata["filled_samples"]`` lists the 0-based rows of the returned trial that were
        filled (empty when none was missing). It survives :func:`write_trial` to NPZ and
        :func:`read_trial`, but not CSV, which stores no metadata.

    Raises
    ------
    TrialFormatError
        An unsupported suffix, an unknown unit, ``column_map`` key or ``delimiter``, CSV-only
        options for an NPZ file, a unit in a CSV header that is unsupported or disagrees with the
        option or another column's, or a file that cannot be parsed (the message names the file, line
        and column).
    TrialError
        Valid syntax but invalid data (non-finite values, time stamps that do not increase or have a
        gap (longer than ``fill_gaps_s``) or a change of rate, too few samples, an implausible
        sampling rate or one that disagrees with the time stamps, a constant signal column); the
        message names the file (and the line).
    UnitError
        Data that look like deg/s, g or mg, or a median specific force outside 0.5 g to 3 g, after
        the requested conversion.
    FileNotFoundError
        If ``path`` does not exist.

    See Also
    --------
    read_csv, read_npz, write_trial

    Examples
    --------
    >>> trial = read_trial("knee.csv")  # doctest: +SKIP
    >>> trial = read_trial("knee_export.csv", gyr_unit="deg/s", acc_unit="g", time_unit="ms",
    ...                    column_map={"t": "Timestamp"})  # doctest: +SKIP
    >>> trial = read_trial("knee.npz")  # doctest: +SKIP
    >>> trial = read_trial("wireless.csv", fill_gaps_s=0.2)  # doctest: +SKIP
    >>> trial.metadata["filled_samples"]  # doctest: +SKIP
    [412, 413, 414, 1290]
    """
    path = Path(path)
    suffix = _checked_suffix(path)
    if suffix == ".csv":
        return read_csv(
            path,
            column_map=column_map,
            gyr_unit=gyr_unit,
            acc_unit=acc_unit,
            time_unit=time_unit,
            sampling_rate_hz=sampling_rate_hz,
            check_units=check_units,
            delimiter=delimiter,
            fill_gaps_s=fill_gaps_s,
        )
    csv_only = [
        name
        for name, value in (
            ("column_map", column_map),
            ("sampling_rate_hz", sampling_rate_hz),
            ("delimiter", delimiter),
        )
        if value is not None
    ]
    if csv_only:
        stores = {
            "column_map": "array names",
            "sampling_rate_hz": "sampling rate",
            "delimiter": "arrays in binary",
        }
        raise TrialFormatError(
            f"{path}: {' and '.join(csv_only)} {'apply' if len(csv_only) > 1 else 'applies'} to .csv "
            f"files only; an .npz file stores its {' and '.join(stores[name] for name in csv_only)}"
        )
    return read_npz(
        path,
        gyr_unit=gyr_unit,
        acc_unit=acc_unit,
        time_unit=time_unit,
        check_units=check_units,
        fill_gaps_s=fill_gaps_s,
    )


def write_trial(trial: Trial, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write a trial to a ``.csv`` or ``.npz`` file, chosen by the suffix.

    Missing parent directories are created. CSV keeps the signals and time stamps (in SI units, full
    precision) but not the metadata (so not ``metadata["filled_samples"]`` either: the filled rows
    become ordinary rows); NPZ keeps everything, the metadata as JSON.

    Parameters
    ----------
    trial : Trial
        The trial to write (SI units: m/s^2, rad/s, s).
    path : str or path-like
        Target file; the suffix (case-insensitive) must be one of :data:`SUPPORTED_SUFFIXES`.
    overwrite : bool, default False
        Replace an existing file. Without it an existing file is never touched.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    TrialFormatError
        An unsupported suffix, or (NPZ) metadata that is not JSON-serialisable.
    FileExistsError
        If ``path`` exists and ``overwrite`` is False.
    TypeError
        If ``trial`` is not a :class:`~estimation.trial.Trial`.

    See Also
    --------
    write_csv, write_npz, read_trial

    Examples
    --------
    >>> path = write_trial(trial, "out/knee.npz")  # doctest: +SKIP
    >>> read_trial(path).metadata["source_file"]  # doctest: +SKIP
    'out/knee.npz'
    """
    path = Path(path)
    suffix = _checked_suffix(path)
    if suffix == ".csv":
        return write_csv(trial, path, overwrite=overwrite)
    return write_npz(trial, path, overwrite=overwrite)


def _checked_suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        found = f"unsupported file suffix {path.suffix!r}" if path.suffix else "no file suffix"
        raise TrialFormatError(f"{path}: {found}; supported suffixes are {', '.join(SUPPORTED_SUFFIXES)}")
    return suffix
