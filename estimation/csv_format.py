"""The CSV format of a trial: :func:`read_csv` and :func:`write_csv` (see ``docs/data_model.md``).

The data rows are parsed in one pass with :func:`numpy.loadtxt`; only when that fails (or an ignored
column holds text) are they scanned row by row (:func:`_scan_csv`), to read them or to report the
first problem by line and column. The header and the columns are found by :mod:`estimation.csv_columns`.
"""

from __future__ import annotations

import csv
import functools
import io
import logging
import os
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from estimation.csv_columns import (
    _DELIMITER_NAMES,
    _DELIMITERS,
    CSV_COLUMNS,
    _check_delimiter,
    _choose_delimiter,
    _holds_columns,
    _locate_columns,
    _read_csv_header,
    _resolve_column_map,
    _signal_columns,
    _split_header,
    _split_unit,
)
from estimation.exceptions import DataWarning, TrialError, TrialFormatError, warn
from estimation.format_io import (
    _build_trial,
    _check_or_fill,
    _check_trial,
    _checked_fill_gaps_s,
    _open_for_writing,
)
from estimation.format_units import (
    _TIME_UNIT_NAMES,
    _TIME_UNIT_S,
    _converters,
    _resolve_units,
    _time_unit_guess,
)
from estimation.trial import (
    FILLED_SAMPLES_KEY,
    MAX_SAMPLING_RATE_HZ,
    MIN_SAMPLES,
    MIN_SAMPLING_RATE_HZ,
    SAMPLING_RATE_TOLERANCE,
    Trial,
)

# The file formats log under the name of the public module that documents them, where users filter it.
logger = logging.getLogger("estimation.formats")

__all__ = ["read_csv", "write_csv"]

#: How the messages name a decimal mark.
_MARK_NAMES = {",": "comma", ".": "point"}

#: Number of rows formatted at a time when writing CSV (bounds the memory of one text chunk).
_CSV_WRITE_CHUNK_ROWS = 20_000

#: Significant digits kept of a sampling rate inferred from time stamps (so that time stamps 0.01 s
#: apart give exactly 100.0 Hz, not 99.99999999999991 Hz).
_INFERRED_RATE_DIGITS = 10


def read_csv(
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
    r"""Read a trial from a CSV file.

    The file is UTF-8 text (a byte-order mark is allowed). Empty lines and comment lines (whose
    first character other than white space is ``#``) are skipped anywhere in the file; line numbers
    in messages count them. The first other line is the header (or, when it lacks the required
    columns, the first line within ``MAX_PREAMBLE_LINES`` that holds them: the lines before it are a
    preamble of metadata, skipped): it names the columns, separated by
    a comma, a semicolon or a tab (the ``delimiter``); the 12 signal columns of :data:`CSV_COLUMNS`
    are required, ``t`` is required unless ``sampling_rate_hz`` is given, and any other column is
    ignored. After the header every other line is a data row with exactly as many fields as the
    header (a ``#`` inside a row is not a comment); cells of the columns read must be numbers
    (``nan``/``inf`` parse but are rejected as data).

    Header names match the column names (or the ``column_map`` values) ignoring case and
    surrounding spaces, and may carry a unit in brackets or parentheses: ``GYR1_X [deg/s]``,
    ``acc1_x (m/s^2)``, ``t [ms]`` (also ``m/s²``, ``m/s2``, ``°/s`` and ``µs``). A unit in the
    header sets the unit option when that is omitted and must agree with it when it is given; all
    the columns of one option must then carry the same unit (or, when the option is given, none).
    Two header fields that match one column are an error naming both.

    Unless ``delimiter`` is given it is detected from the header: the one of ``,``, ``;`` and tab
    that occurs there (a comma when none does); when several occur, the one that splits the header
    into the required columns. In a ``;``- or tab-separated file the numbers may use a decimal comma
    (``-0,0957``, as European spreadsheets write them); the first number read that has a decimal
    mark sets it for the whole file, and a number with the other mark is an error. The delimiter
    and the decimal mark are logged at INFO on the ``estimation.formats`` logger.

    The data are parsed in one pass with :func:`numpy.loadtxt` (for a ``;``- or tab-separated file,
    or a file with comment lines after the header, after reading the rows into memory to drop the
    comments and turn decimal commas into points); only when that fails (or when an ignored column
    holds text) is the file scanned row by row, to read it or to report the first problem by line
    and column.

    The ``t`` column must increase strictly and sample uniformly, since the estimator takes the
    samples as equally spaced (:func:`~estimation.plausibility.check_uniform_sampling`). With ``h``
    the median step: a step up to 1.5 h is timing jitter; a step of 1.5 h to 2.5 h is one dropped
    sample, logged as a warning on the ``estimation.formats`` logger (naming its line) and
    accepted; a longer step is a gap, and any 100 consecutive steps whose mean differs from ``h`` by
    more than 5 % are a change of the sampling rate (or more than 5 dropped samples in 100): both
    raise :class:`~estimation.exceptions.TrialError` naming the line where it starts, with the fix
    (split the file there, or resample it to one rate, or for a short gap ``fill_gaps_s``).

    With ``fill_gaps_s`` the samples missing from the uniform grid are filled in instead, for every
    gap (single dropped samples included) whose missing samples span at most ``fill_gaps_s``
    seconds (:func:`~estimation.plausibility.fill_gaps`): the filled rows get the grid's time stamps
    and cubic-spline values of every column; the existing rows keep theirs. A longer gap, a change
    of the sampling rate and samples that crowd together still raise. The filled rows are logged and
    issued as one :class:`~estimation.exceptions.DataWarning`, and listed in
    ``metadata["filled_samples"]``.

    Parameters
    ----------
    path : str or path-like
        The CSV file (any suffix).
    column_map : mapping of str to str, optional
        Maps hingeaxis column names (keys, from :data:`CSV_COLUMNS`) to the file's column names
        (values), e.g. ``{"t": "time", "gyr1_x": "GyrX_thigh"}``. Unmapped columns keep their names.
        A value starting with ``-`` reads that file column negated (``{"gyr1_y": "-GyrY"}``), so
        together with exchanged names any order and sign of a sensor's axes can be mapped; the
        time column cannot be negated. The negated columns are logged at INFO.
    gyr_unit : {"rad/s", "deg/s"}, optional
        Unit of the ``gyr*`` columns; deg/s is converted with ``np.deg2rad``. When omitted (None),
        the unit the header gives (see above), else rad/s.
    acc_unit : {"m/s^2", "g", "mg"}, optional
        Unit of the ``acc*`` columns; g is multiplied by ``GRAVITY_M_S2`` (9.81 m/s^2), mg by
        ``GRAVITY_M_S2 / 1000``. When omitted, the header's unit, else m/s^2.
    time_unit : {"s", "ms", "us", "ns"}, optional
        Unit of the ``t`` column (us: microseconds); ms is divided by 1000, us by 10^6, ns by 10^9.
        When omitted, the header's unit, else s. When the inferred or given rate does not fit, the
        message names the time unit that would make it fit.
    sampling_rate_hz : float, optional
        Sampling rate in Hz. When omitted it is the number of sample intervals over the time the
        stamps span (each step counted in median steps, so a gap of ``m`` missing samples counts
        ``m + 1``; after the time unit conversion), rounded to 10 significant digits. When given
        together with a ``t`` column,
        the two must agree within ``SAMPLING_RATE_TOLERANCE`` (1 %; jitter hardly moves the median
        step); without a ``t`` column the time stamps are ``arange(N) / sampling_rate_hz``.
    check_units : bool, default True
        Run the plausibility checks on the converted data: no signal column constant over the whole
        file (:func:`~estimation.plausibility.check_constant_signals`: a frozen or disconnected
        sensor), then the unit checks of :class:`~estimation.trial.Trial` (deg/s, g, mg, an
        accelerometer converted twice or reading zero).
    delimiter : {None, ",", ";", "\t"}, default None
        The character between the fields, or None to detect it from the header (see above).
    fill_gaps_s : float, optional
        Fill the samples missing from the uniform time grid, in every gap whose missing samples span
        at most this many seconds (a gap of ``m`` samples at the median step ``h`` spans ``m h``;
        ``fill_gaps_s=0.2`` fills up to 8 samples at 40 Hz). None (the default) fills nothing.

    Returns
    -------
    Trial
        The data in SI units, with ``metadata == {"source_file": str(path)}``; with ``fill_gaps_s``
        also ``metadata["filled_samples"]``, the 0-based rows of the trial that were filled (a list,
        empty when nothing was missing).

    Raises
    ------
    TrialFormatError
        An unknown unit, ``column_map`` key or ``delimiter``; no header or no data rows; missing or
        duplicated columns; a unit in the header that the option does not support, that differs
        from the option given or from another column's of the same option, or that only some of an
        option's columns carry when the option is omitted (naming the column and the unit); a
        header that holds the required columns when split at two of the delimiters; a cell that is
        not a number, a number with the other decimal mark than the first one, or a row with too
        few or too many fields (the message names the file, the 1-based line number and the
        column).
    TrialError
        Non-finite values, time stamps that do not increase, a gap (longer than ``fill_gaps_s``) or a
        change of the sampling rate (naming file, line and column), an inferred sampling rate
        outside [1, 100000] Hz, a given ``sampling_rate_hz`` that disagrees with ``t`` (naming both
        rates), a constant signal column, or any other rejection by :class:`~estimation.trial.Trial`
        (prefixed with the file name).
    UnitError
        Data that look like deg/s, g or mg, or a median specific force outside 0.5 g to 3 g, after
        the requested conversion.
    FileNotFoundError
        If ``path`` does not exist.

    Examples
    --------
    A file with the standard header needs no options::

        t,acc1_x,acc1_y,acc1_z,gyr1_x,gyr1_y,gyr1_z,acc2_x,acc2_y,acc2_z,gyr2_x,gyr2_y,gyr2_z
        0,0.12,-0.03,9.80,0.5,-1.25,0.02,0.31,0.05,9.79,0.48,-1.3,0.01

    >>> trial = read_csv("knee.csv")  # doctest: +SKIP

    An export in deg/s and g, time in ms, with its own column names:

    >>> names = {f"{s}_{a}": f"{s.upper()}{a.upper()}" for s in ("acc1", "gyr1", "acc2", "gyr2")
    ...          for a in "xyz"}
    >>> trial = read_csv("export.csv", column_map={"t": "ms", **names}, gyr_unit="deg/s",
    ...                  acc_unit="g", time_unit="ms")  # doctest: +SKIP
    """
    path = Path(path)
    read = _read_columns(
        path,
        CSV_COLUMNS,
        column_map=column_map,
        gyr_unit=gyr_unit,
        acc_unit=acc_unit,
        time_unit=time_unit,
        sampling_rate_hz=sampling_rate_hz,
        delimiter=delimiter,
        fill_gaps_s=fill_gaps_s,
    )
    signals, time_s, sampling_rate_hz, filled_rows, labels = read
    metadata: dict[str, Any] = {"source_file": str(path)}
    if filled_rows is not None:
        metadata[FILLED_SAMPLES_KEY] = filled_rows.tolist()
    return _build_trial(
        path,
        check_units,
        column_labels=labels,
        **signals,
        sampling_rate_hz=sampling_rate_hz,
        time_s=time_s,
        metadata=metadata,
    )


class _Columns(NamedTuple):
    """The columns :func:`_read_columns` read, in SI units."""

    signals: dict[str, np.ndarray]  # signal name (acc1, gyr1, ... or acc, gyr) -> (N, 3)
    time_s: np.ndarray | None  # None without a t column
    sampling_rate_hz: float | None  # inferred from t when not given
    filled_rows: np.ndarray | None  # rows filled with fill_gaps_s (None without it)
    labels: dict[str, str]  # hingeaxis name -> how the messages name its column


def _read_columns(
    path: Path,
    columns: tuple[str, ...],
    *,
    column_map: Mapping[str, str] | None,
    gyr_unit: str | None,
    acc_unit: str | None,
    time_unit: str | None,
    sampling_rate_hz: float | None,
    delimiter: str | None,
    fill_gaps_s: float | None,
) -> _Columns:
    """Read the columns ``columns`` (``t`` first, then signals in threes) of a CSV file, as :func:`read_csv`.

    The header, the column map, the units, the delimiter, the parsing, the checks of the values
    and the time stamps and the filling of gaps are those :func:`read_csv` documents; the caller
    builds the object (a :class:`Trial`, or one IMU's recording) and checks the signals.
    """
    _converters(gyr_unit, acc_unit, time_unit)  # reject an unknown unit before opening the file
    fill_gaps_s = _checked_fill_gaps_s(fill_gaps_s)
    _check_delimiter(delimiter)
    file_names, negated = _resolve_column_map(column_map, columns)
    header_text, header_line = _read_csv_header(
        path, functools.partial(_holds_columns, file_names, column_map, sampling_rate_hz, delimiter)
    )
    delimiter_given = delimiter is not None
    delimiter, header = _choose_delimiter(
        path, header_text, header_line, file_names, column_map, sampling_rate_hz, delimiter
    )
    others = {d: _split_header(header_text, d) for d in _DELIMITERS if d != delimiter and d in header_text}
    wanted, header_units = _locate_columns(
        path, header, header_line, file_names, column_map, sampling_rate_hz, others
    )
    labels = {ours: _column_label(ours, header[index]) for ours, index in wanted.items()}
    given = {"gyr_unit": gyr_unit, "acc_unit": acc_unit, "time_unit": time_unit}
    units = _resolve_units(f"{path}, line {header_line}", given, header_units, labels, list(wanted))
    from_header = {
        option: unit for option, unit in units.items() if given[option] is None and unit is not None
    }
    if from_header:
        logger.info(
            "%s: unit(s) from the header on line %d: %s",
            path,
            header_line,
            ", ".join(f"{option}={unit!r}" for option, unit in from_header.items()),
        )
    gyr_to_si, acc_to_si, time_to_si = _converters(units["gyr_unit"], units["acc_unit"], units["time_unit"])
    time_unit = units["time_unit"] or "s"
    time_unit_from_header = given["time_unit"] is None and "t" in header_units

    values, decimal_comma = _parse_csv_values(path, header, header_line, wanted, delimiter)
    logger.info(
        "%s: fields separated by %s (%s), decimal %s",
        path,
        _DELIMITER_NAMES[delimiter],
        "as given" if delimiter_given else f"detected from the header on line {header_line}",
        "comma" if decimal_comma else "point",
    )
    if values.shape[0] < MIN_SAMPLES:
        raise TrialError(
            f"{path}: a {'trial' if columns == CSV_COLUMNS else 'recording'} needs at least {MIN_SAMPLES} "
            f"samples; got {values.shape[0]} data row(s)"
        )
    _check_finite(path, header, header_line, wanted, delimiter, values)

    def lines() -> np.ndarray:
        return _scan_csv(path, header, header_line, wanted, delimiter)[1]

    if "t" in wanted:
        values, lines = _without_repeated_rows(path, values, lines)
    column = {ours: values[:, k] for k, ours in enumerate(wanted)}
    if negated:
        logger.info(
            "%s: read negated, as the column map says: %s",
            path,
            ", ".join(f"{ours} = -{header[wanted[ours]]}" for ours in columns if ours in negated),
        )
        column.update({ours: -column[ours] for ours in negated})

    signals = {
        signal: (gyr_to_si if signal.startswith("gyr") else acc_to_si)(
            np.column_stack([column[c] for c in names])
        )
        for signal, names in _signal_columns(columns).items()
    }
    time_s = None
    if "t" in column:
        time_s = np.ascontiguousarray(time_to_si(column["t"]))  # a copy: no view keeps `values` alive
        _check_increasing(path, header, wanted, time_s, lines)
        rate_inferred = sampling_rate_hz is None
        if rate_inferred:
            sampling_rate_hz = _infer_rate(path, time_s, time_unit, time_unit_from_header)
        else:
            _check_given_rate(path, time_s, time_unit, sampling_rate_hz, time_unit_from_header)
        signals, time_s, filled_rows, _ = _check_or_fill(
            signals,
            time_s,
            fill_gaps_s,
            source=str(path),
            column=_column_label("t", header[wanted["t"]]),
            lines=lines,
        )
        if rate_inferred and filled_rows is not None and filled_rows.size:
            sampling_rate_hz = _infer_rate(path, time_s, time_unit, time_unit_from_header)  # the grid's
    else:
        filled_rows = None if fill_gaps_s is None else np.zeros(0, dtype=np.int64)  # uniform by construction
    del values, column  # the signals and times are copies: the parsed table goes before the Trial's own
    return _Columns(signals, time_s, sampling_rate_hz, filled_rows, labels)


def write_csv(trial: Trial, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write a trial to a CSV file with the header :data:`CSV_COLUMNS`.

    Values are written with Python's shortest round-trip representation (``repr``), so
    :func:`read_csv` reproduces ``time_s`` and the signals exactly. The sampling rate is not stored
    (it is inferred from ``t`` on reading) and neither is the metadata; use NPZ to keep them. So the
    rows a reader filled (``metadata["filled_samples"]``) become ordinary rows of the file: read back,
    it is uniform and nothing is marked as filled.
    Missing parent directories are created; lines end with a line feed.

    Parameters
    ----------
    trial : Trial
        The trial (SI units: ``t`` in s, acc in m/s^2, gyr in rad/s).
    path : str or path-like
        Target file (any suffix).
    overwrite : bool, default False
        Replace an existing file. Without it an existing file is never touched.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    FileExistsError
        If ``path`` exists and ``overwrite`` is False.
    TypeError
        If ``trial`` is not a :class:`~estimation.trial.Trial`.

    Examples
    --------
    >>> write_csv(trial, "knee.csv")  # doctest: +SKIP
    PosixPath('knee.csv')
    """
    _check_trial(trial)
    path = Path(path)
    table = np.column_stack([trial.time_s, trial.acc1, trial.gyr1, trial.acc2, trial.gyr2])
    with _open_for_writing(path, overwrite) as handle:
        handle.write((",".join(CSV_COLUMNS) + "\n").encode("utf-8"))
        for start in range(0, table.shape[0], _CSV_WRITE_CHUNK_ROWS):
            rows = table[start : start + _CSV_WRITE_CHUNK_ROWS].tolist()  # Python floats: repr is exact
            text = "".join(",".join(map(repr, row)) + "\n" for row in rows)
            handle.write(text.encode("utf-8"))
    return path


def _parse_csv_values(
    path: Path, header: list[str], header_line: int, wanted: dict[str, int], delimiter: str
) -> tuple[np.ndarray, bool]:
    """Return the wanted columns as an (N, len(wanted)) float64 array, ordered like ``wanted``.

    Also returns whether the numbers are written with a decimal comma (only with ``;`` or tab as
    the delimiter). A comma-separated file is read by :func:`numpy.loadtxt` from the path; only if
    that fails are its rows read into memory, and parsed again without their comment lines.
    """
    indices = list(wanted.values())
    decimal_comma = False
    try:
        if delimiter == ",":
            try:
                table = _load_table(path, delimiter, header_line)  # the common case, and the fastest
            except ValueError:
                text, dropped, _ = _data_text(path, header_line, delimiter)
                if not dropped:
                    raise
                table = _load_table(io.StringIO(text), delimiter, 0)
        else:
            text, _, decimal_comma = _data_text(path, header_line, delimiter)
            table = _load_table(io.StringIO(text), delimiter, 0)
    except ValueError as exc:  # a bad cell, a ragged row, text in an ignored column, bad UTF-8
        logger.debug("%s: fast parse failed (%s); scanning row by row", path, exc)
    else:
        if table.shape[1] == len(header):
            # The file's own column order needs no copy (at 10^6 rows the table alone is 104 MB).
            return (table if indices == list(range(table.shape[1])) else table[:, indices]), decimal_comma
        logger.debug("%s: rows have %d fields, header %d; scanning", path, table.shape[1], len(header))
    values, _, decimal_comma = _scan_csv(path, header, header_line, wanted, delimiter)
    return values, decimal_comma


def _load_table(source: Any, delimiter: str, skiprows: int) -> np.ndarray:
    """Parse numbers with :func:`numpy.loadtxt` (``ValueError`` on a bad cell or a ragged row)."""
    return np.loadtxt(
        source,
        delimiter=delimiter,
        skiprows=skiprows,
        comments=None,
        ndmin=2,
        dtype=np.float64,
        encoding="utf-8",
    )


def _is_comment(line: str) -> bool:
    """Whether a line is a comment: ``#`` is its first character other than white space."""
    return line.lstrip().startswith("#")


def _data_text(path: Path, header_line: int, delimiter: str) -> tuple[str, bool, bool]:
    """Return the text after the header without comment lines, for :func:`numpy.loadtxt`.

    Also returns whether comment lines were dropped and whether the numbers use a decimal comma,
    which then become points. That is only for ``;`` or tab as the delimiter, and only when the
    rows hold a comma and no point: rows holding both (mixed marks, digit group separators, or text
    in an ignored column) raise ``ValueError``, which sends them to the row-by-row scan, as does
    text that is not UTF-8.
    """
    try:
        with open(path, encoding="utf-8-sig") as handle:
            for _ in range(header_line):
                handle.readline()
            text = handle.read()
    except UnicodeDecodeError as exc:
        raise ValueError(f"not UTF-8 text: {exc}") from None
    dropped = False
    if "#" in text:
        lines = text.split("\n")
        kept = [line for line in lines if not _is_comment(line)]
        dropped = len(kept) < len(lines)
        text = "\n".join(kept)
    decimal_comma = delimiter != "," and "," in text
    if decimal_comma:
        if "." in text:
            raise ValueError("the rows hold both commas and points")
        text = text.replace(",", ".")
    return text, dropped, decimal_comma


def _parse_cell(cell: str) -> float:
    """Parse one cell like :func:`numpy.loadtxt` does (``float`` but without digit separators)."""
    if "_" in cell:
        raise ValueError(cell)
    return float(cell)


def _scan_csv(
    path: Path, header: list[str], header_line: int, wanted: dict[str, int], delimiter: str
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Read the data rows one by one; raise on the first bad row, naming its line and column.

    Returns the wanted columns, shape (N, len(wanted)), the 1-based line number of each row, and
    whether the numbers use a decimal comma. With ``;`` or tab as the delimiter a cell may use a
    decimal comma, but the first cell read that has a decimal mark sets it for the whole file.
    """
    n_fields = len(header)
    items = list(wanted.items())
    rows: list[list[float]] = []
    lines: list[int] = []
    first_mark: tuple[str, int, str, str] | None = None  # mark, line, column label, cell
    line = header_line  # the physical line the reader has reached, counting comment lines

    def data_lines(handle: Any) -> Iterator[str]:
        nonlocal line
        for number, text in enumerate(handle, start=header_line + 1):
            line = number
            if not _is_comment(text):
                yield text

    with open(path, encoding="utf-8-sig", errors="replace", newline="") as handle:
        for _ in range(header_line):
            handle.readline()
        reader = csv.reader(data_lines(handle), delimiter=delimiter)
        for row in reader:
            if not row or (len(row) == 1 and not row[0].strip()):
                continue
            if len(row) < n_fields:
                raise TrialFormatError(
                    f"{path}, line {line}, column {header[len(row)]}: the row ends after "
                    f"{len(row)} of the header's {n_fields} fields"
                )
            if len(row) > n_fields:
                raise TrialFormatError(
                    f"{path}, line {line}, column {header[-1]}: the row has {len(row)} fields "
                    f"but the header has {n_fields}; extra field(s) after the last column"
                )
            parsed = []
            for ours, index in items:
                cell = row[index].strip()
                text = cell
                if delimiter != "," and ("," in cell) != ("." in cell):  # one decimal mark
                    mark = "," if "," in cell else "."
                    if first_mark is None:
                        first_mark = (mark, line, _column_label(ours, header[index]), cell)
                    elif mark != first_mark[0]:
                        raise TrialFormatError(
                            f"{path}, line {line}, column {_column_label(ours, header[index])}: "
                            f"{cell!r} has a decimal {_MARK_NAMES[mark]} but line {first_mark[1]} has a "
                            f"decimal {_MARK_NAMES[first_mark[0]]} (column {first_mark[2]}: "
                            f"{first_mark[3]!r}); write every number with the same decimal mark"
                        )
                    text = cell.replace(",", ".")
                try:
                    parsed.append(_parse_cell(text))
                except ValueError:
                    raise TrialFormatError(
                        f"{path}, line {line}, column {_column_label(ours, header[index])}: "
                        f"could not parse {cell!r} as a number"
                    ) from None
            rows.append(parsed)
            lines.append(line)
    values = np.array(rows, dtype=np.float64).reshape(len(rows), len(items))
    return values, np.array(lines, dtype=np.int64), first_mark is not None and first_mark[0] == ","


def _column_label(ours: str, theirs: str) -> str:
    """Name a column in messages: its header field, and our name when that is not plain in it."""
    return theirs if ours == theirs or _split_unit(theirs)[0] == ours else f"{theirs} ({ours})"


def _check_finite(
    path: Path,
    header: list[str],
    header_line: int,
    wanted: dict[str, int],
    delimiter: str,
    values: np.ndarray,
) -> None:
    bad = ~np.isfinite(values)
    if not bad.any():
        return
    rows, cols = np.nonzero(bad)
    _, lines, _ = _scan_csv(path, header, header_line, wanted, delimiter)
    ours = list(wanted)[cols[0]]
    label = _column_label(ours, header[wanted[ours]])
    value = float(values[rows[0], cols[0]])
    raise TrialError(
        f"{path}, line {lines[rows[0]]}, column {label}: {value!r} is not "
        f"a finite number ({rows.size} non-finite value(s) in the columns read); remove or "
        "interpolate those samples"
    )


def _without_repeated_rows(
    path: Path, values: np.ndarray, lines: Callable[[], np.ndarray]
) -> tuple[np.ndarray, Callable[[], np.ndarray]]:
    """The rows that do not repeat the row before in every column read (time stamp included).

    A logger that writes a line twice repeats its time stamp and every value: the copy is no sample,
    and it would stop the file at the time stamps' strict increase. Such copies are dropped with one
    :class:`~estimation.DataWarning`. Returns the kept rows and the file line of each.
    """
    repeated = np.zeros(values.shape[0], dtype=bool)
    repeated[1:] = np.all(values[1:] == values[:-1], axis=1)
    if not repeated.any():
        return values, lines
    all_lines = lines()
    dropped = all_lines[repeated]
    shown = ", ".join(str(int(line)) for line in dropped[:5]) + (", ..." if dropped.size > 5 else "")
    message = (
        f"{path}: dropped {dropped.size} row(s) that repeat the row before in every column read, time "
        f"stamp included (lines {shown}): a line the logger wrote twice"
    )
    logger.info("%s", message)
    warn(message, DataWarning)
    kept_lines = all_lines[~repeated]
    return values[~repeated], lambda: kept_lines


def _check_increasing(
    path: Path,
    header: list[str],
    wanted: dict[str, int],
    time_s: np.ndarray,
    lines: Callable[[], np.ndarray],
) -> None:
    bad = np.flatnonzero(np.diff(time_s) <= 0.0)
    if not bad.size:
        return
    lines = lines()
    k = int(bad[0])
    raise TrialError(
        f"{path}, line {lines[k + 1]}, column {_column_label('t', header[wanted['t']])}: "
        f"time stamps must increase strictly; {float(time_s[k + 1])!r} s follows "
        f"{float(time_s[k])!r} s "
        f"on line {lines[k]} ({bad.size} such step(s) in total)"
    )


def _check_given_rate(
    path: Path, time_s: np.ndarray, time_unit: str, sampling_rate_hz: Any, unit_from_header: bool = False
) -> None:
    """Require a given sampling rate to agree with the time stamps within ``SAMPLING_RATE_TOLERANCE``.

    The message depends on what was given: time stamps that look like another time unit than the
    one they were read in (ms read as s, s read as ms, us, ns, ...), or a rate that disagrees with
    correctly read time stamps. A rate that is not a positive number is left to
    :class:`~estimation.trial.Trial` to reject.
    """
    try:
        rate = float(sampling_rate_hz)
    except (TypeError, ValueError):
        return
    if isinstance(sampling_rate_hz, (bool, str, bytes)) or not (np.isfinite(rate) and rate > 0.0):
        return
    step_s = float(np.median(np.diff(time_s)))
    ratio = step_s * rate  # 1 when they agree
    if abs(ratio - 1.0) <= SAMPLING_RATE_TOLERANCE:
        return
    given = f"sampling_rate_hz={rate:g} Hz (a step of {1.0 / rate:.6g} s)"
    guess = _time_unit_guess(step_s, time_unit, rate / 1.1, rate * 1.1)
    if guess is not None:
        unit = guess[0]
        factor = _TIME_UNIT_S[time_unit] / _TIME_UNIT_S[unit]  # the step read in time_unit / in unit
        times = f"{factor:.0f} times" if factor > 1.0 else f"1/{1.0 / factor:.0f} of"
        raise TrialError(
            f"{path}: the t column looks like {_TIME_UNIT_NAMES[unit]}: read in {time_unit} its median "
            f"step is {step_s:.6g} s, {times} the step of {given}; "
            f"{_time_unit_fix(unit, time_unit, unit_from_header)}"
        )
    read_as = f" (t read in {time_unit})" if time_unit != "s" else ""
    raise TrialError(
        f"{path}: {given} disagrees with the t column: its median step of {step_s:.6g} s{read_as} "
        f"means {1.0 / step_s:.6g} Hz, {abs(ratio - 1.0):.1%} off (at most "
        f"{SAMPLING_RATE_TOLERANCE:.0%} is timing jitter); omit sampling_rate_hz to use the rate of "
        "the time stamps, or correct it"
    )


def _time_unit_fix(unit: str, time_unit: str, unit_from_header: bool) -> str:
    """Say how to read the t column in ``unit`` instead of ``time_unit``."""
    if unit_from_header:
        return f"the header gives t in {time_unit}: correct the header's unit to [{unit}]"
    if unit == "s":
        return f"load the file without time_unit={time_unit!r}"
    return f"load the file with time_unit={unit!r}"


def _infer_rate(path: Path, time_s: np.ndarray, time_unit: str, unit_from_header: bool = False) -> float:
    """The sampling rate of the time stamps, Hz: sample intervals over the time they span.

    The median step places the rate and counts the intervals of each step (a gap of ``m`` missing
    samples is ``m + 1``); the rate is their number over the whole time span, which timing jitter
    moves by about its size over the trial's length. ``1 / median`` alone was 0.7 % off on a 40 Hz
    recording with each stamp jittered by up to 5 ms (the median of 2,649 steps has a standard error
    of 0.1 ms there).
    """
    steps = np.diff(time_s)
    step_s = float(np.median(steps))
    rate = float(f"{1.0 / step_s:.{_INFERRED_RATE_DIGITS}g}")
    if MIN_SAMPLING_RATE_HZ <= rate <= MAX_SAMPLING_RATE_HZ:
        intervals = float(np.maximum(np.rint(steps / step_s), 1.0).sum())
        rate = float(f"{intervals / float(time_s[-1] - time_s[0]):.{_INFERRED_RATE_DIGITS}g}")
    if not (MIN_SAMPLING_RATE_HZ <= rate <= MAX_SAMPLING_RATE_HZ):
        guess = _time_unit_guess(step_s, time_unit, MIN_SAMPLING_RATE_HZ, MAX_SAMPLING_RATE_HZ)
        if guess is None:
            advice = (
                f"no time unit ({', '.join(_TIME_UNIT_S)}) brings the rate into that range; check the "
                "t column (or omit it and pass sampling_rate_hz)"
            )
        elif unit_from_header:
            advice = (
                f"are they in {guess[0]}, which gives {guess[1]:.6g} Hz? The header gives t in "
                f"{time_unit}: correct the header's unit to [{guess[0]}]"
            )
        else:
            advice = f"are they in {guess[0]} (pass time_unit={guess[0]!r}, which gives {guess[1]:.6g} Hz)?"
        raise TrialError(
            f"{path}: the time stamps have a median step of {step_s:.6g} s, i.e. {rate:.6g} Hz, "
            f"outside [{MIN_SAMPLING_RATE_HZ:g}, {MAX_SAMPLING_RATE_HZ:g}] Hz; {advice}"
        )
    logger.debug("%s: sampling rate %g Hz inferred from the time stamps", path, rate)
    return rate
