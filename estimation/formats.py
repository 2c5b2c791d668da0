"""Reading and writing trials: the CSV and NPZ file formats (see ``docs/data_model.md``).

Two formats are supported, chosen by the file suffix:

``.csv``
    A text table: optional ``#`` comment lines, one header line, then one comma-separated row of
    numbers per sample. The columns are :data:`CSV_COLUMNS` (SI units, ``t`` in s) in any order;
    extra columns are ignored. Other names and units are read through ``column_map`` and the
    ``*_unit`` options.
``.npz``
    A NumPy archive with the arrays :data:`NPZ_KEYS`, read with ``allow_pickle=False``. It keeps the
    sampling rate and the metadata (as JSON) exactly.

Unit conversions happen only when asked for (``gyr_unit="deg/s"``, ``acc_unit="g"``,
``time_unit="ms"``); data are never converted silently. The unit sanity checks of
:class:`~estimation.trial.Trial` still run after the conversion, so a deg/s file read as rad/s
raises :class:`~estimation.exceptions.UnitError`.
"""

from __future__ import annotations

import csv
import json
import logging
import os
import zipfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from types import MappingProxyType
from typing import IO, Any

import numpy as np

from estimation.exceptions import TrialError, TrialFormatError
from estimation.trial import (
    GRAVITY_M_S2,
    MAX_SAMPLING_RATE_HZ,
    MIN_SAMPLES,
    MIN_SAMPLING_RATE_HZ,
    Trial,
)

logger = logging.getLogger(__name__)

#: Column names of the CSV format, in the order :func:`write_csv` writes them. ``t`` is in s,
#: ``acc*`` in m/s^2, ``gyr*`` in rad/s; axes x, y, z of each sensor's own frame.
CSV_COLUMNS = (
    "t",
    "acc1_x", "acc1_y", "acc1_z",
    "gyr1_x", "gyr1_y", "gyr1_z",
    "acc2_x", "acc2_y", "acc2_z",
    "gyr2_x", "gyr2_y", "gyr2_z",
)  # fmt: skip

#: Arrays stored in the NPZ format: four (N, 3) signals, ``time_s`` (N,), a scalar
#: ``sampling_rate_hz`` and ``metadata_json`` (a JSON object as a 0-d string array).
NPZ_KEYS = ("acc1", "gyr1", "acc2", "gyr2", "time_s", "sampling_rate_hz", "metadata_json")

#: File suffixes understood by :func:`read_trial` and :func:`write_trial` (case-insensitive).
SUPPORTED_SUFFIXES = (".csv", ".npz")

_SIGNAL_COLUMNS = {
    signal: tuple(f"{signal}_{axis}" for axis in "xyz") for signal in ("acc1", "gyr1", "acc2", "gyr2")
}

#: Number of rows formatted at a time when writing CSV (bounds the memory of one text chunk).
_CSV_WRITE_CHUNK_ROWS = 20_000

#: Significant digits kept of a sampling rate inferred from time stamps (so that time stamps 0.01 s
#: apart give exactly 100.0 Hz, not 99.99999999999991 Hz).
_INFERRED_RATE_DIGITS = 10


def _identity(x: np.ndarray) -> np.ndarray:
    return x


def _g_to_m_s2(x: np.ndarray) -> np.ndarray:
    return x * GRAVITY_M_S2


def _ms_to_s(x: np.ndarray) -> np.ndarray:
    return x / 1000.0


#: Unit option -> accepted unit -> conversion to SI (rad/s, m/s^2, s). The first unit of each is SI.
_UNIT_CONVERSIONS: Mapping[str, Mapping[str, Callable[[np.ndarray], np.ndarray]]] = MappingProxyType(
    {
        "gyr_unit": MappingProxyType({"rad/s": _identity, "deg/s": np.deg2rad}),
        "acc_unit": MappingProxyType({"m/s^2": _identity, "g": _g_to_m_s2}),
        "time_unit": MappingProxyType({"s": _identity, "ms": _ms_to_s}),
    }
)


# --------------------------------------------------------------------------------------------------
# Dispatch
# --------------------------------------------------------------------------------------------------


def read_trial(
    path: str | os.PathLike[str],
    *,
    column_map: Mapping[str, str] | None = None,
    gyr_unit: str = "rad/s",
    acc_unit: str = "m/s^2",
    time_unit: str = "s",
    sampling_rate_hz: float | None = None,
    check_units: bool = True,
) -> Trial:
    """Read a trial from a ``.csv`` or ``.npz`` file, chosen by the suffix.

    Parameters
    ----------
    path : str or path-like
        File to read; the suffix (case-insensitive) must be one of :data:`SUPPORTED_SUFFIXES`.
    column_map : mapping of str to str, optional
        CSV only: maps hingeaxis column names (:data:`CSV_COLUMNS`) to the file's column names, e.g.
        ``{"gyr1_x": "GyrX_thigh"}``. Unmapped columns keep their own names.
    gyr_unit : {"rad/s", "deg/s"}, default "rad/s"
        Unit of the angular rates in the file; converted to rad/s with ``np.deg2rad``.
    acc_unit : {"m/s^2", "g"}, default "m/s^2"
        Unit of the specific force in the file; "g" is multiplied by ``GRAVITY_M_S2`` (9.81 m/s^2).
    time_unit : {"s", "ms"}, default "s"
        Unit of the time stamps in the file; "ms" is divided by 1000.
    sampling_rate_hz : float, optional
        CSV only: sampling rate in Hz. Required when the file has no ``t`` column; otherwise
        inferred from the median time step when omitted (NPZ files store it).
    check_units : bool, default True
        Run the unit sanity checks of :class:`~estimation.trial.Trial` on the converted data.

    Returns
    -------
    Trial
        The data in SI units; ``metadata["source_file"]`` is ``str(path)``.

    Raises
    ------
    TrialFormatError
        An unsupported suffix, an unknown unit or ``column_map`` key, CSV-only options for an NPZ
        file, or a file that cannot be parsed (the message names the file, line and column).
    TrialError
        Valid syntax but invalid data (non-finite values, time stamps that do not increase, too few
        samples, an implausible sampling rate); the message names the file.
    UnitError
        Data that look like deg/s or g after the requested conversion.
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
        )
    csv_only = [
        name
        for name, value in (("column_map", column_map), ("sampling_rate_hz", sampling_rate_hz))
        if value is not None
    ]
    if csv_only:
        raise TrialFormatError(
            f"{path}: {' and '.join(csv_only)} apply to .csv files only; an .npz file stores its "
            "array names and sampling rate"
        )
    return read_npz(
        path,
        gyr_unit=gyr_unit,
        acc_unit=acc_unit,
        time_unit=time_unit,
        check_units=check_units,
    )


def write_trial(trial: Trial, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write a trial to a ``.csv`` or ``.npz`` file, chosen by the suffix.

    Missing parent directories are created. CSV keeps the signals and time stamps (in SI units, full
    precision) but not the metadata; NPZ keeps everything, the metadata as JSON.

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


# --------------------------------------------------------------------------------------------------
# Shared helpers
# --------------------------------------------------------------------------------------------------


def _converters(
    gyr_unit: str, acc_unit: str, time_unit: str
) -> tuple[Callable[[np.ndarray], np.ndarray], ...]:
    """Return the (gyr, acc, time) conversions to SI; raise on an unknown unit."""
    chosen = {"gyr_unit": gyr_unit, "acc_unit": acc_unit, "time_unit": time_unit}
    out = []
    for option, unit in chosen.items():
        table = _UNIT_CONVERSIONS[option]
        if not isinstance(unit, str) or unit not in table:
            valid = ", ".join(repr(u) for u in table)
            raise TrialFormatError(f"{option} must be one of {valid}; got {unit!r}")
        out.append(table[unit])
    return tuple(out)


def _build_trial(path: Path, check_units: bool, **fields: Any) -> Trial:
    """Construct a Trial, prefixing any validation error with the file name (keeping its type)."""
    try:
        return Trial(**fields, check_units=check_units)
    except TrialError as exc:
        raise type(exc)(f"{path}: {exc}") from None


def _check_trial(trial: Any) -> None:
    if not isinstance(trial, Trial):
        raise TypeError(f"expected a Trial to write; got {type(trial).__name__}")


@contextmanager
def _open_for_writing(path: Path, overwrite: bool) -> Iterator[IO[bytes]]:
    """Open ``path`` for binary writing; never replace a file unless ``overwrite``.

    Missing parent directories are created. Without ``overwrite`` the file is created exclusively
    (mode ``"xb"``), so an existing file is never truncated. A partly written file is removed when
    writing fails.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        handle = open(path, "wb" if overwrite else "xb")
    except FileExistsError:
        raise FileExistsError(f"{path} already exists; pass overwrite=True to replace it") from None
    try:
        with handle:
            yield handle
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    logger.debug("wrote %s", path)


# --------------------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------------------


def read_csv(
    path: str | os.PathLike[str],
    *,
    column_map: Mapping[str, str] | None = None,
    gyr_unit: str = "rad/s",
    acc_unit: str = "m/s^2",
    time_unit: str = "s",
    sampling_rate_hz: float | None = None,
    check_units: bool = True,
) -> Trial:
    """Read a trial from a CSV file.

    The file is UTF-8 text (a byte-order mark is allowed). Empty lines and lines starting with ``#``
    before the header are skipped. The header names the columns, separated by commas; the 12 signal
    columns of :data:`CSV_COLUMNS` are required, ``t`` is required unless ``sampling_rate_hz`` is
    given, and any other column is ignored. After the header every non-empty line is a data row with
    exactly as many fields as the header; cells of the columns read must be numbers (``nan``/``inf``
    parse but are rejected as data). Comments are not allowed after the header.

    The data are parsed in one pass with :func:`numpy.loadtxt`; only when that fails (or when an
    ignored column holds text) is the file scanned row by row, to read it or to report the first
    problem by line and column.

    Parameters
    ----------
    path : str or path-like
        The CSV file (any suffix).
    column_map : mapping of str to str, optional
        Maps hingeaxis column names (keys, from :data:`CSV_COLUMNS`) to the file's column names
        (values), e.g. ``{"t": "time", "gyr1_x": "GyrX_thigh"}``. Unmapped columns keep their names.
    gyr_unit : {"rad/s", "deg/s"}, default "rad/s"
        Unit of the ``gyr*`` columns; deg/s is converted with ``np.deg2rad``.
    acc_unit : {"m/s^2", "g"}, default "m/s^2"
        Unit of the ``acc*`` columns; g is multiplied by ``GRAVITY_M_S2`` (9.81 m/s^2).
    time_unit : {"s", "ms"}, default "s"
        Unit of the ``t`` column; ms is divided by 1000.
    sampling_rate_hz : float, optional
        Sampling rate in Hz. When omitted it is ``1 / median(diff(t))`` (after the time unit
        conversion), rounded to 10 significant digits. When given together with a ``t`` column,
        the two must agree (checked by :class:`~estimation.trial.Trial`); without a ``t`` column the
        time stamps are ``arange(N) / sampling_rate_hz``.
    check_units : bool, default True
        Run the unit sanity checks of :class:`~estimation.trial.Trial` on the converted data.

    Returns
    -------
    Trial
        The data in SI units, with ``metadata == {"source_file": str(path)}``.

    Raises
    ------
    TrialFormatError
        An unknown unit or ``column_map`` key; no header or no data rows; missing or duplicated
        columns; a cell that is not a number or a row with too few or too many fields (the message
        names the file, the 1-based line number and the column).
    TrialError
        Non-finite values or time stamps that do not increase (naming file, line and column), an
        inferred sampling rate outside [1, 100000] Hz, or any other rejection by
        :class:`~estimation.trial.Trial` (prefixed with the file name).
    UnitError
        Data that look like deg/s or g after the requested conversion.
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
    gyr_to_si, acc_to_si, time_to_si = _converters(gyr_unit, acc_unit, time_unit)
    file_names = _resolve_column_map(column_map)
    header, header_line = _read_csv_header(path)
    wanted = _locate_columns(path, header, header_line, file_names, column_map, sampling_rate_hz)

    values = _parse_csv_values(path, header, header_line, wanted)
    if values.shape[0] < MIN_SAMPLES:
        raise TrialError(
            f"{path}: a trial needs at least {MIN_SAMPLES} samples; got {values.shape[0]} data row(s)"
        )
    _check_finite(path, header, header_line, wanted, values)
    column = {ours: values[:, k] for k, ours in enumerate(wanted)}

    signals = {
        signal: (gyr_to_si if signal.startswith("gyr") else acc_to_si)(
            np.column_stack([column[c] for c in names])
        )
        for signal, names in _SIGNAL_COLUMNS.items()
    }
    time_s = None
    if "t" in column:
        time_s = time_to_si(column["t"])
        _check_increasing(path, header, header_line, wanted, time_s)
        if sampling_rate_hz is None:
            sampling_rate_hz = _infer_rate(path, time_s, time_unit)
    return _build_trial(
        path,
        check_units,
        **signals,
        sampling_rate_hz=sampling_rate_hz,
        time_s=time_s,
        metadata={"source_file": str(path)},
    )


def write_csv(trial: Trial, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write a trial to a CSV file with the header :data:`CSV_COLUMNS`.

    Values are written with Python's shortest round-trip representation (``repr``), so
    :func:`read_csv` reproduces ``time_s`` and the signals exactly. The sampling rate is not stored
    (it is inferred from ``t`` on reading) and neither is the metadata; use NPZ to keep them.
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


def _resolve_column_map(column_map: Mapping[str, str] | None) -> dict[str, str]:
    """Return hingeaxis column name -> file column name for every name in :data:`CSV_COLUMNS`."""
    if column_map is None:
        column_map = {}
    if not isinstance(column_map, Mapping):
        raise TrialFormatError(
            "column_map must be a mapping from hingeaxis column names to the file's column names; "
            f"got {type(column_map).__name__}"
        )
    unknown = [key for key in column_map if key not in CSV_COLUMNS]
    if unknown:
        raise TrialFormatError(
            f"column_map has unknown key(s) {', '.join(map(repr, unknown))}; its keys are "
            "hingeaxis "
            f"column names ({', '.join(CSV_COLUMNS)}) and its values the file's column names"
        )
    for key, value in column_map.items():
        if not isinstance(value, str):
            raise TrialFormatError(
                f"column_map[{key!r}] must be a column name (str); got {type(value).__name__} {value!r}"
            )
    resolved = {ours: column_map.get(ours, ours).strip() for ours in CSV_COLUMNS}
    claimed: dict[str, list[str]] = {}
    for ours, theirs in resolved.items():
        claimed.setdefault(theirs, []).append(ours)
    clashes = {theirs: ours for theirs, ours in claimed.items() if len(ours) > 1}
    if clashes:
        listed = "; ".join(f"{', '.join(ours)} -> {theirs!r}" for theirs, ours in clashes.items())
        raise TrialFormatError(f"column_map assigns one file column to several columns: {listed}")
    return resolved


def _read_csv_header(path: Path) -> tuple[list[str], int]:
    """Return the header names and the header's 1-based line number; require one data row."""
    header: list[str] | None = None
    header_line = 0
    # Undecodable bytes become U+FFFD: harmless in comments, reported in the header, and reported
    # by line and column in a data row (by the row-by-row scan).
    with open(path, encoding="utf-8-sig", errors="replace", newline="") as handle:
        for line_number, line in enumerate(handle, start=1):
            stripped = line.strip()
            if header is None:
                if stripped and not stripped.startswith("#"):
                    if "\ufffd" in line:
                        raise TrialFormatError(
                            f"{path}, line {line_number}: the header is not UTF-8 text; is this a CSV file?"
                        )
                    header = [name.strip() for name in next(csv.reader([line]))]
                    header_line = line_number
            elif stripped:
                return header, header_line
    if header is None:
        raise TrialFormatError(f"{path}: no header line (the file is empty or holds only comments)")
    raise TrialFormatError(f"{path}: no data rows after the header on line {header_line}")


def _locate_columns(
    path: Path,
    header: list[str],
    header_line: int,
    file_names: dict[str, str],
    column_map: Mapping[str, str] | None,
    sampling_rate_hz: float | None,
) -> dict[str, int]:
    """Return hingeaxis column name -> 0-based field index of the columns to read, ``t`` first."""
    positions: dict[str, list[int]] = {}
    for index, name in enumerate(header):
        positions.setdefault(name, []).append(index)
    mapped = column_map or {}
    t_optional = sampling_rate_hz is not None and "t" not in mapped

    def describe(ours: str) -> str:
        return f"{ours} (mapped to {file_names[ours]!r})" if ours in mapped else ours

    missing = [
        ours for ours in CSV_COLUMNS if file_names[ours] not in positions and not (ours == "t" and t_optional)
    ]
    if missing:
        found = ", ".join(repr(name) for name in header)
        if missing == ["t"] and "t" not in mapped:
            raise TrialFormatError(
                f"{path}: no time column 't' in the header on line {header_line} (found {found}); "
                "pass sampling_rate_hz to read a file without time stamps, or map the time column "
                "with column_map={'t': ...}"
            )
        hint = ""
        if len(header) == 1 and any(sep in header[0] for sep in ";\t"):
            hint = "; columns must be separated by commas"
        elif not mapped:
            hint = "; use column_map to map the file's column names"
        raise TrialFormatError(
            f"{path}: missing column(s) {', '.join(describe(ours) for ours in missing)}; "
            f"the header on line {header_line} has {len(header)} column(s): {found}{hint}"
        )
    wanted: dict[str, int] = {}
    for ours in CSV_COLUMNS:
        where = positions.get(file_names[ours])
        if where is None:
            continue
        if len(where) > 1:
            raise TrialFormatError(
                f"{path}: column {file_names[ours]!r} appears {len(where)} times in the header on "
                f"line {header_line} (fields {', '.join(str(i + 1) for i in where)})"
            )
        wanted[ours] = where[0]
    used = set(wanted.values())
    extra = [name for index, name in enumerate(header) if index not in used]
    if extra:
        logger.debug("%s: ignoring column(s) %s", path, ", ".join(map(repr, extra)))
    return wanted


def _parse_csv_values(path: Path, header: list[str], header_line: int, wanted: dict[str, int]) -> np.ndarray:
    """Return the wanted columns as an (N, len(wanted)) float64 array, ordered like ``wanted``."""
    indices = list(wanted.values())
    try:
        table = np.loadtxt(
            path,
            delimiter=",",
            skiprows=header_line,
            comments=None,
            ndmin=2,
            dtype=np.float64,
            encoding="utf-8",
        )
    except ValueError as exc:  # a bad cell, a ragged row, text in an ignored column, bad UTF-8
        logger.debug("%s: fast parse failed (%s); scanning row by row", path, exc)
    else:
        if table.shape[1] == len(header):
            return table[:, indices]
        logger.debug("%s: rows have %d fields, header %d; scanning", path, table.shape[1], len(header))
    values, _ = _scan_csv(path, header, header_line, wanted)
    return values


def _parse_cell(cell: str) -> float:
    """Parse one cell like :func:`numpy.loadtxt` does (``float`` but without digit separators)."""
    if "_" in cell:
        raise ValueError(cell)
    return float(cell)


def _scan_csv(
    path: Path, header: list[str], header_line: int, wanted: dict[str, int]
) -> tuple[np.ndarray, np.ndarray]:
    """Read the data rows one by one; raise on the first bad row, naming its line and column.

    Returns the wanted columns, shape (N, len(wanted)), and the 1-based line number of each row.
    """
    n_fields = len(header)
    items = list(wanted.items())
    rows: list[list[float]] = []
    lines: list[int] = []
    with open(path, encoding="utf-8-sig", errors="replace", newline="") as handle:
        for _ in range(header_line):
            handle.readline()
        reader = csv.reader(handle)
        for row in reader:
            line = header_line + reader.line_num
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
                try:
                    parsed.append(_parse_cell(cell))
                except ValueError:
                    raise TrialFormatError(
                        f"{path}, line {line}, column {_column_label(ours, header[index])}: "
                        f"could not parse {cell!r} as a number"
                    ) from None
            rows.append(parsed)
            lines.append(line)
    values = np.array(rows, dtype=np.float64).reshape(len(rows), len(items))
    return values, np.array(lines, dtype=np.int64)


def _column_label(ours: str, theirs: str) -> str:
    return ours if ours == theirs else f"{theirs} ({ours})"


def _check_finite(
    path: Path, header: list[str], header_line: int, wanted: dict[str, int], values: np.ndarray
) -> None:
    bad = ~np.isfinite(values)
    if not bad.any():
        return
    rows, cols = np.nonzero(bad)
    _, lines = _scan_csv(path, header, header_line, wanted)
    ours = list(wanted)[cols[0]]
    label = _column_label(ours, header[wanted[ours]])
    value = float(values[rows[0], cols[0]])
    raise TrialError(
        f"{path}, line {lines[rows[0]]}, column {label}: {value!r} is not "
        f"a finite number ({rows.size} non-finite value(s) in the columns read); remove or "
        "interpolate those samples"
    )


def _check_increasing(
    path: Path, header: list[str], header_line: int, wanted: dict[str, int], time_s: np.ndarray
) -> None:
    bad = np.flatnonzero(np.diff(time_s) <= 0.0)
    if not bad.size:
        return
    _, lines = _scan_csv(path, header, header_line, wanted)
    k = int(bad[0])
    raise TrialError(
        f"{path}, line {lines[k + 1]}, column {_column_label('t', header[wanted['t']])}: "
        f"time stamps must increase strictly; {float(time_s[k + 1])!r} s follows "
        f"{float(time_s[k])!r} s "
        f"on line {lines[k]} ({bad.size} such step(s) in total)"
    )


def _infer_rate(path: Path, time_s: np.ndarray, time_unit: str) -> float:
    step_s = float(np.median(np.diff(time_s)))
    rate = float(f"{1.0 / step_s:.{_INFERRED_RATE_DIGITS}g}")
    if not (MIN_SAMPLING_RATE_HZ <= rate <= MAX_SAMPLING_RATE_HZ):
        other = "ms (pass time_unit='ms')" if time_unit == "s" else "s (pass time_unit='s')"
        raise TrialError(
            f"{path}: the time stamps have a median step of {step_s:.6g} s, i.e. {rate:.6g} Hz, "
            f"outside [{MIN_SAMPLING_RATE_HZ:g}, {MAX_SAMPLING_RATE_HZ:g}] Hz; are they in {other}?"
        )
    logger.debug("%s: sampling rate %g Hz inferred from the time stamps", path, rate)
    return rate


# --------------------------------------------------------------------------------------------------
# NPZ
# --------------------------------------------------------------------------------------------------


def read_npz(
    path: str | os.PathLike[str],
    *,
    gyr_unit: str = "rad/s",
    acc_unit: str = "m/s^2",
    time_unit: str = "s",
    check_units: bool = True,
) -> Trial:
    """Read a trial from an NPZ archive written by :func:`write_npz`.

    The archive must hold every key of :data:`NPZ_KEYS`; other keys are ignored. It is opened with
    ``allow_pickle=False``, so object arrays are rejected. Files written by :func:`write_npz` are in
    SI units; the unit options exist to read archives made elsewhere.

    Parameters
    ----------
    path : str or path-like
        The NPZ file (any suffix).
    gyr_unit : {"rad/s", "deg/s"}, default "rad/s"
        Unit of ``gyr1`` and ``gyr2`` in the file.
    acc_unit : {"m/s^2", "g"}, default "m/s^2"
        Unit of ``acc1`` and ``acc2`` in the file.
    time_unit : {"s", "ms"}, default "s"
        Unit of ``time_s`` in the file.
    check_units : bool, default True
        Run the unit sanity checks of :class:`~estimation.trial.Trial` on the converted data.

    Returns
    -------
    Trial
        The stored trial; its metadata is the stored metadata with ``source_file`` set to
        ``str(path)`` (replacing a stored ``source_file``).

    Raises
    ------
    TrialFormatError
        An unknown unit; a file that is not an NPZ archive; a missing key (named), an object
        array, a ``sampling_rate_hz`` that is not a numeric scalar, or ``metadata_json`` that is
        not a JSON object.
    TrialError
        Invalid arrays (rejected by :class:`~estimation.trial.Trial`; the message names the file).
    UnitError
        Data that look like deg/s or g after the requested conversion.
    FileNotFoundError
        If ``path`` does not exist.

    Examples
    --------
    >>> trial = read_npz("knee.npz")  # doctest: +SKIP
    """
    path = Path(path)
    gyr_to_si, acc_to_si, time_to_si = _converters(gyr_unit, acc_unit, time_unit)
    arrays = _load_npz(path)
    rate = arrays["sampling_rate_hz"]
    if rate.shape != () or rate.dtype.kind not in "iuf":
        raise TrialFormatError(
            f"{path}: sampling_rate_hz must be a numeric scalar (in Hz); got dtype {rate.dtype} "
            f"and shape {rate.shape}"
        )
    text = arrays["metadata_json"]
    if text.shape != () or text.dtype.kind != "U":
        raise TrialFormatError(
            f"{path}: metadata_json must be a scalar string; got dtype {text.dtype} and shape {text.shape}"
        )
    try:
        metadata = json.loads(str(text))
    except json.JSONDecodeError as exc:
        raise TrialFormatError(f"{path}: metadata_json is not valid JSON: {exc}") from None
    if not isinstance(metadata, dict):
        raise TrialFormatError(
            f"{path}: metadata_json must hold a JSON object; got {type(metadata).__name__}"
        )
    metadata["source_file"] = str(path)
    return _build_trial(
        path,
        check_units,
        acc1=acc_to_si(arrays["acc1"]),
        gyr1=gyr_to_si(arrays["gyr1"]),
        acc2=acc_to_si(arrays["acc2"]),
        gyr2=gyr_to_si(arrays["gyr2"]),
        sampling_rate_hz=float(rate),
        time_s=time_to_si(arrays["time_s"]),
        metadata=metadata,
    )


def write_npz(trial: Trial, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write a trial to an uncompressed NPZ archive with the keys :data:`NPZ_KEYS`.

    Everything round-trips exactly: the signals, ``time_s``, ``sampling_rate_hz`` and the metadata
    (stored as a JSON object; JSON turns tuples into lists). Missing parent directories are created.
    The file is written to ``path`` as given (NumPy's habit of appending ``.npz`` does not apply).

    Parameters
    ----------
    trial : Trial
        The trial (SI units).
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
    TrialFormatError
        If the metadata is not JSON-serialisable (a key that is not a string, an array, a set, ...);
        checked before any file is touched.
    FileExistsError
        If ``path`` exists and ``overwrite`` is False.
    TypeError
        If ``trial`` is not a :class:`~estimation.trial.Trial`.

    Examples
    --------
    >>> write_npz(trial, "knee.npz", overwrite=True)  # doctest: +SKIP
    PosixPath('knee.npz')
    """
    _check_trial(trial)
    path = Path(path)
    metadata_json = _to_json(trial.metadata)
    with _open_for_writing(path, overwrite) as handle:
        np.savez(
            handle,
            acc1=trial.acc1,
            gyr1=trial.gyr1,
            acc2=trial.acc2,
            gyr2=trial.gyr2,
            time_s=trial.time_s,
            sampling_rate_hz=np.float64(trial.sampling_rate_hz),
            metadata_json=np.str_(metadata_json),
        )
    return path


def _to_json(content: Mapping[str, Any], what: str = "metadata", indent: int | None = None) -> str:
    """Serialise a mapping as a JSON object, naming the first key that cannot be stored."""
    for key, value in content.items():
        if not isinstance(key, str):
            raise TrialFormatError(
                f"{what} keys must be strings to be stored as JSON; got {type(key).__name__} {key!r}"
            )
        try:
            json.dumps(value)
        except (TypeError, ValueError) as exc:
            raise TrialFormatError(
                f"{what}[{key!r}] (a {type(value).__name__}) is not JSON-serialisable: {exc}; "
                "store numbers, strings, booleans, None, lists and dicts "
                "(convert arrays with .tolist())"
            ) from None
    return json.dumps(dict(content), sort_keys=True, indent=indent)


def _load_npz(path: Path) -> dict[str, np.ndarray]:
    """Load the :data:`NPZ_KEYS` arrays of an archive, with clear errors."""
    try:
        archive = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise TrialFormatError(f"{path}: not a readable .npz archive ({exc})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise TrialFormatError(f"{path}: holds a single .npy array, not an .npz archive of named arrays")
    with archive:
        found = list(archive.files)
        missing = [key for key in NPZ_KEYS if key not in found]
        if missing:
            raise TrialFormatError(
                f"{path}: missing key(s) {', '.join(map(repr, missing))}; the archive holds "
                f"{', '.join(map(repr, found)) or 'no arrays'}"
            )
        extra = [key for key in found if key not in NPZ_KEYS]
        if extra:
            logger.debug("%s: ignoring key(s) %s", path, ", ".join(map(repr, extra)))
        arrays = {}
        for key in NPZ_KEYS:
            try:
                arrays[key] = archive[key]
            except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
                raise TrialFormatError(f"{path}: cannot read key {key!r}: {exc}") from None
    return arrays


# --------------------------------------------------------------------------------------------------
# Ground-truth sidecar
# --------------------------------------------------------------------------------------------------

#: Suffix of the ground-truth sidecar: ``NAME.csv`` / ``NAME.npz`` -> ``NAME.truth.json``.
TRUTH_SUFFIX = ".truth.json"

#: Largest deviation of ``|j1|`` and ``|j2|`` from 1 accepted in a sidecar.
_TRUTH_UNIT_TOL = 1e-6


def truth_path(path: str | os.PathLike[str]) -> Path:
    """Return the ground-truth sidecar of a trial file: ``NAME.csv`` -> ``NAME.truth.json``.

    Parameters
    ----------
    path : str or path-like
        A trial file (its last suffix is replaced), or a sidecar path (returned unchanged).

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> truth_path("data/knee.csv").as_posix()
    'data/knee.truth.json'
    """
    path = Path(path)
    if path.name.endswith(TRUTH_SUFFIX):
        return path
    return path.with_name(path.stem + TRUTH_SUFFIX)


def write_truth(truth: Mapping[str, Any], path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write the ground-truth sidecar of a trial file (see ``docs/conventions.md``).

    Parameters
    ----------
    truth : mapping
        JSON-serialisable; must hold ``j1`` and ``j2``: unit axes (3 numbers each) in the frames of
        IMU 1 and IMU 2, describing the same physical direction (matched signs). Arrays are
        converted with ``tolist()``; other keys (simulation settings) are stored as given.
    path : str or path-like
        The trial file (the sidecar goes to :func:`truth_path` of it) or the sidecar path.
    overwrite : bool, default False
        Replace an existing sidecar.

    Returns
    -------
    pathlib.Path
        The sidecar written.

    Raises
    ------
    TrialFormatError
        If ``j1`` or ``j2`` is missing or not a unit 3-vector, or the content is not JSON-serialisable.
    FileExistsError
        If the sidecar exists and ``overwrite`` is False.
    TypeError
        If ``truth`` is not a mapping.

    Examples
    --------
    >>> write_truth(simulation.truth.to_dict(), "sim/knee.csv")  # doctest: +SKIP
    PosixPath('sim/knee.truth.json')
    """
    if not isinstance(truth, Mapping):
        raise TypeError(f"truth must be a mapping such as GroundTruth.to_dict(); got {type(truth).__name__}")
    target = truth_path(path)
    content = {
        key: value.tolist() if isinstance(value, np.ndarray) else value for key, value in truth.items()
    }
    _check_truth_axes(target, content)
    text = _to_json(content, what="truth", indent=2) + "\n"
    with _open_for_writing(target, overwrite) as handle:
        handle.write(text.encode("utf-8"))
    return target


def read_truth(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read the ground-truth sidecar of a trial file.

    Parameters
    ----------
    path : str or path-like
        The trial file (the sidecar is :func:`truth_path` of it) or the sidecar path.

    Returns
    -------
    dict
        The stored content, with ``j1`` and ``j2`` as float64 arrays of shape (3,).

    Raises
    ------
    TrialFormatError
        If the sidecar is not a JSON object, or ``j1``/``j2`` is missing or not a unit 3-vector.
    FileNotFoundError
        If the sidecar does not exist.
    """
    target = truth_path(path)
    try:
        content = json.loads(target.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise TrialFormatError(f"{target}: not a JSON file ({exc})") from None
    if not isinstance(content, dict):
        raise TrialFormatError(f"{target}: must hold a JSON object; got {type(content).__name__}")
    _check_truth_axes(target, content)
    content["j1"] = np.asarray(content["j1"], dtype=np.float64)
    content["j2"] = np.asarray(content["j2"], dtype=np.float64)
    return content


def _check_truth_axes(target: Path, content: Mapping[str, Any]) -> None:
    for key in ("j1", "j2"):
        if key not in content:
            raise TrialFormatError(f"{target}: the truth needs {key!r} (a unit 3-vector)")
        try:
            axis = np.asarray(content[key], dtype=np.float64)
        except (TypeError, ValueError):
            axis = np.empty(0)
        if axis.shape != (3,) or not np.all(np.isfinite(axis)):
            raise TrialFormatError(f"{target}: {key} must be 3 finite numbers; got {content[key]!r}")
        norm = float(np.linalg.norm(axis))
        if abs(norm - 1.0) > _TRUTH_UNIT_TOL:
            raise TrialFormatError(f"{target}: {key} must be a unit vector; its norm is {norm:.9g}")
