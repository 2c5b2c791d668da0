"""The CSV header and its columns: the standard column names, the column map and where each column is.

:data:`CSV_COLUMNS` are the names of the CSV format; :func:`_resolve_column_map` maps them to a
file's own names, :func:`_read_csv_header` finds the header line and :func:`_locate_columns` the
field of every column read (each error names the file, the line and the column).
"""

from __future__ import annotations

import csv
import logging
import re
from collections.abc import Callable, Mapping
from pathlib import Path

from estimation.exceptions import TrialFormatError

# The file formats log under the name of the public module that documents them, where users filter it.
logger = logging.getLogger("estimation.formats")

__all__ = ["CSV_COLUMNS", "IMU_CSV_COLUMNS"]

#: Column names of the CSV format, in the order :func:`write_csv` writes them. ``t`` is in s,
#: ``acc*`` in m/s^2, ``gyr*`` in rad/s; axes x, y, z of each sensor's own frame.
CSV_COLUMNS = (
    "t",
    "acc1_x", "acc1_y", "acc1_z",
    "gyr1_x", "gyr1_y", "gyr1_z",
    "acc2_x", "acc2_y", "acc2_z",
    "gyr2_x", "gyr2_y", "gyr2_z",
)  # fmt: skip


#: Field delimiters a CSV file may use; :func:`read_csv` detects one of them from the header.
_DELIMITERS = (",", ";", "\t")

#: How the messages and the log name each delimiter.
_DELIMITER_NAMES = {",": "',' (comma)", ";": "';' (semicolon)", "\t": "'\\t' (tab)"}

#: A header name followed by a unit in brackets or parentheses: ``gyr1_x [rad/s]``, ``t (ms)``.
_UNIT_DECORATION = re.compile(r"^(?P<name>.*?)\s*(?:\[(?P<bracket>[^\[\]]*)\]|\((?P<paren>[^()]*)\))$")

#: Column names of one IMU's CSV file (:func:`~estimation.imu_pair.read_imu_csv`): ``t`` in s,
#: ``acc_*`` in m/s^2, ``gyr_*`` in rad/s, axes x, y, z of the sensor's frame.
IMU_CSV_COLUMNS = ("t", "acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z")


def _signal_columns(columns: tuple[str, ...]) -> dict[str, tuple[str, ...]]:
    """The signals of a column layout and their three axis columns: ``{"acc1": ("acc1_x", ...), ...}``."""
    signals: dict[str, tuple[str, ...]] = {}
    for name in columns[1:]:
        signal, _ = name.rsplit("_", 1)
        signals[signal] = (*signals.get(signal, ()), name)
    return signals


#: A ``column_map`` value starting with this sign reads the named file column negated.
NEGATION_PREFIX = "-"


def _resolve_column_map(
    column_map: Mapping[str, str] | None, columns: tuple[str, ...] = CSV_COLUMNS
) -> tuple[dict[str, str], frozenset[str]]:
    """Return hingeaxis column name -> file column name for every name in ``columns``.

    Also returns the hingeaxis names whose value starts with :data:`NEGATION_PREFIX`
    (``{"gyr1_y": "-GyrY"}``): those columns are read from the named file column with the sign
    changed, and the file name is given without the sign.
    """
    if column_map is None:
        column_map = {}
    if not isinstance(column_map, Mapping):
        raise TrialFormatError(
            "column_map must be a mapping from hingeaxis column names to the file's column names; "
            f"got {type(column_map).__name__}"
        )
    unknown = [key for key in column_map if key not in columns]
    if unknown:
        raise TrialFormatError(
            f"column_map has unknown key(s) {', '.join(map(repr, unknown))}; its keys are "
            "hingeaxis "
            f"column names ({', '.join(columns)}) and its values the file's column names"
        )
    for key, value in column_map.items():
        if not isinstance(value, str):
            raise TrialFormatError(
                f"column_map[{key!r}] must be a column name (str); got {type(value).__name__} {value!r}"
            )
    resolved = {ours: column_map.get(ours, ours).strip() for ours in columns}
    negated = frozenset(ours for ours, theirs in resolved.items() if theirs.startswith(NEGATION_PREFIX))
    for ours in sorted(negated, key=columns.index):
        theirs = resolved[ours][len(NEGATION_PREFIX) :].strip()
        if ours == "t":
            raise TrialFormatError(
                f"column_map['t'] is {column_map['t']!r}: a leading '-' negates a signal column, and the "
                "time column cannot be negated; map 't' to the time column's name"
            )
        if not theirs:
            raise TrialFormatError(
                f"column_map[{ours!r}] is {column_map[ours]!r}, which names no column; write '-' "
                "before a file column's name to read that column negated, e.g. {'gyr1_y': '-GyrY'}"
            )
        resolved[ours] = theirs
    claimed: dict[str, list[str]] = {}
    for ours, theirs in resolved.items():
        claimed.setdefault(theirs.casefold(), []).append(ours)  # header names match ignoring case
    clashes = [ours for ours in claimed.values() if len(ours) > 1]
    if clashes:
        listed = "; ".join(
            f"{', '.join(ours)} -> {' / '.join(dict.fromkeys(repr(resolved[o]) for o in ours))}"
            for ours in clashes
        )
        raise TrialFormatError(
            f"column_map assigns one file column to several columns (names match ignoring case): {listed}"
        )
    return resolved, negated


#: Lines from the top of a file searched for a header holding the required columns when the first
#: line that is neither empty nor a comment does not (a preamble of metadata lines, as some IMU apps
#: write before their header).
MAX_PREAMBLE_LINES = 200


def _read_csv_header(path: Path, fits: Callable[[str], bool] | None = None) -> tuple[str, int]:
    """Return the header line (without its line ending) and its 1-based line number.

    Empty lines and ``#`` comment lines are skipped; one data row must follow the header. The header
    is the first other line, unless that one does not ``fit`` (hold the required columns) and a
    later line within :data:`MAX_PREAMBLE_LINES` does: the lines before it are then a preamble
    (logged at INFO) and the data start after it.
    """
    lines: list[tuple[str, int]] = []  # the lines that are neither empty nor comments, with their numbers
    found: int | None = None  # which of them is the header
    with open(path, encoding="utf-8-sig", errors="replace", newline="") as handle:
        for line_number, line in enumerate(handle, start=1):
            stripped = line.strip()
            if not stripped or stripped.startswith("#"):
                continue
            lines.append((line.rstrip("\r\n"), line_number))
            if found is not None:
                break  # the first data row
            if fits is None or fits(lines[-1][0]):
                found = len(lines) - 1
            elif line_number >= MAX_PREAMBLE_LINES and len(lines) > 1:
                break  # no line fits: the first is the header, and its missing columns are reported
    if not lines:
        raise TrialFormatError(f"{path}: no header line (the file is empty or holds only comments)")
    index = 0 if found is None else found
    if index + 1 >= len(lines):
        raise TrialFormatError(f"{path}: no data rows after the header on line {lines[index][1]}")
    header, first = lines[index], lines[0]
    text, number = header
    # Undecodable bytes become U+FFFD: harmless in comments and a preamble, reported in the header,
    # and reported by line and column in a data row (by the row-by-row scan).
    if "\ufffd" in text:
        raise TrialFormatError(f"{path}, line {number}: the header is not UTF-8 text; is this a CSV file?")
    if number != first[1]:
        logger.info(
            "%s: the header is on line %d (it holds the required columns); lines %d-%d before it are a "
            "preamble and are skipped",
            path, number, first[1], number - 1,
        )  # fmt: skip
    return text, number


def _check_delimiter(delimiter: object) -> None:
    """Reject a ``delimiter`` option that is neither None nor one of :data:`_DELIMITERS`."""
    if delimiter is not None and (not isinstance(delimiter, str) or delimiter not in _DELIMITERS):
        valid = ", ".join(repr(d) for d in _DELIMITERS)
        raise TrialFormatError(
            f"delimiter must be None (detect it from the header), {valid}; got {delimiter!r}"
        )


def _split_header(line: str, delimiter: str) -> list[str]:
    """Split the header line at ``delimiter`` (names may be quoted) and strip each name."""
    return [name.strip() for name in next(csv.reader([line], delimiter=delimiter))]


def _candidate_delimiters(line: str) -> list[str]:
    """The delimiters of :data:`_DELIMITERS` that occur in a header line (a comma when none does)."""
    return [d for d in _DELIMITERS if d in line] or [","]


def _choose_delimiter(
    path: Path,
    line: str,
    header_line: int,
    file_names: dict[str, str],
    column_map: Mapping[str, str] | None,
    sampling_rate_hz: float | None,
    delimiter: str | None,
) -> tuple[str, list[str]]:
    """Return the field delimiter and the header split at it.

    A given ``delimiter`` is used as it is. Otherwise the candidates are those of
    :data:`_DELIMITERS` that occur in the header line (a comma when none does); of several, the one
    that splits the header into the required columns wins, and two that both do are an error.
    """
    if delimiter is not None:
        return delimiter, _split_header(line, delimiter)
    candidates = _candidate_delimiters(line)
    if len(candidates) == 1:
        return candidates[0], _split_header(line, candidates[0])
    splits = {d: _split_header(line, d) for d in candidates}
    fitting = [
        d for d, names in splits.items() if not _missing(names, file_names, column_map, sampling_rate_hz)
    ]
    if len(fitting) > 1:
        raise TrialFormatError(
            f"{path}, line {header_line}: the header holds the required columns both when split at "
            f"{' and at '.join(_DELIMITER_NAMES[d] for d in fitting)}; pass delimiter= one of "
            f"{', '.join(repr(d) for d in fitting)} to say which separates the fields"
        )
    if fitting:
        return fitting[0], splits[fitting[0]]
    # None fits: report the missing columns for the split with the most fields.
    best = max(candidates, key=lambda d: len(splits[d]))
    return best, splits[best]


def _holds_columns(
    file_names: dict[str, str],
    column_map: Mapping[str, str] | None,
    sampling_rate_hz: float | None,
    delimiter: str | None,
    line: str,
) -> bool:
    """Whether ``line``, split at ``delimiter`` (or at a delimiter it holds), names every required column."""
    candidates = [delimiter] if delimiter is not None else _candidate_delimiters(line)
    try:
        splits = [_split_header(line, d) for d in candidates]
    except csv.Error:
        return False
    return any(not _missing(names, file_names, column_map, sampling_rate_hz) for names in splits)


def _missing(
    header: list[str],
    file_names: dict[str, str],
    column_map: Mapping[str, str] | None,
    sampling_rate_hz: float | None,
) -> list[str]:
    """Return the hingeaxis names of the required columns (those of ``file_names``) that ``header`` lacks."""
    positions, _ = _match_header(header, file_names)
    t_optional = sampling_rate_hz is not None and "t" not in (column_map or {})
    return [ours for ours in file_names if ours not in positions and not (ours == "t" and t_optional)]


def _split_unit(cell: str) -> tuple[str, str | None]:
    """Split ``"gyr1_x [rad/s]"`` or ``"acc1_x (m/s^2)"`` into the name and the unit (None if none)."""
    match = _UNIT_DECORATION.match(cell)
    if match is None or not match["name"].strip():
        return cell, None
    unit = match["bracket"] if match["bracket"] is not None else match["paren"]
    return match["name"].strip(), unit.strip()


def _match_header(
    header: list[str], file_names: dict[str, str]
) -> tuple[dict[str, list[int]], dict[int, str]]:
    """Find the header fields of each column; return them and the unit each field names.

    A field matches a column when, ignoring case, it equals the column's file name (then any
    brackets are part of the name), or it is that name followed by a unit in brackets or
    parentheses (``gyr1_x [rad/s]``). Returns hingeaxis name -> 0-based field indices (several
    when the name is repeated) and field index -> the unit as written, for the fields with one.
    """
    by_name = {theirs.casefold(): ours for ours, theirs in file_names.items()}  # unique: column_map
    positions: dict[str, list[int]] = {}
    units: dict[int, str] = {}
    for index, cell in enumerate(header):
        ours = by_name.get(cell.casefold())
        if ours is None:
            name, unit = _split_unit(cell)
            ours = by_name.get(name.casefold()) if unit is not None else None
            if ours is None:
                continue
            units[index] = unit
        positions.setdefault(ours, []).append(index)
    return positions, units


def _locate_columns(
    path: Path,
    header: list[str],
    header_line: int,
    file_names: dict[str, str],
    column_map: Mapping[str, str] | None,
    sampling_rate_hz: float | None,
    other_splits: Mapping[str, list[str]] | None = None,
) -> tuple[dict[str, int], dict[str, str]]:
    """Return the 0-based field index of each column to read (``t`` first) and the header's units.

    Both map hingeaxis column names: to the field, and (for the fields that carry one, e.g.
    ``gyr1_x [deg/s]``) to the unit as written. Names match ignoring case (:func:`_match_header`);
    two fields that match one column are an error naming both. ``other_splits`` (delimiter ->
    header split at it) are the splits not chosen; when one of them holds the required columns,
    the missing-column message says to pass that delimiter.
    """
    positions, field_units = _match_header(header, file_names)
    mapped = column_map or {}

    def describe(ours: str) -> str:
        return f"{ours} (mapped to {mapped[ours].strip()!r})" if ours in mapped else ours

    missing = _missing(header, file_names, column_map, sampling_rate_hz)
    if missing:
        found = ", ".join(repr(name) for name in header)
        if missing == ["t"] and "t" not in mapped:
            raise TrialFormatError(
                f"{path}: no time column 't' in the header on line {header_line} (found {found}); "
                "pass sampling_rate_hz to read a file without time stamps, or map the time column "
                "with column_map={'t': ...}"
            )
        hint = ""
        fitting = [
            d
            for d, names in (other_splits or {}).items()
            if not _missing(names, file_names, column_map, sampling_rate_hz)
        ]
        if fitting:
            hint = (
                f"; split at {_DELIMITER_NAMES[fitting[0]]} it has them: pass delimiter={fitting[0]!r}, "
                "or delimiter=None to detect the delimiter"
            )
        elif not mapped:
            hint = "; use column_map to map the file's column names"
        raise TrialFormatError(
            f"{path}: missing column(s) {', '.join(describe(ours) for ours in missing)}; "
            f"the header on line {header_line} has {len(header)} column(s): {found}{hint}"
        )
    wanted: dict[str, int] = {}
    for ours in file_names:
        where = positions.get(ours)
        if where is None:
            continue
        if len(where) > 1:
            cells = [header[i] for i in where]
            named = "" if len(set(cells)) == 1 else ": " + ", ".join(map(repr, cells))
            raise TrialFormatError(
                f"{path}: column {file_names[ours]!r} appears {len(where)} times in the header on "
                f"line {header_line} (fields {', '.join(str(i + 1) for i in where)}{named}); names "
                "match ignoring case and a unit in brackets, so rename or remove all but one"
            )
        wanted[ours] = where[0]
    used = set(wanted.values())
    extra = [name for index, name in enumerate(header) if index not in used]
    if extra:
        logger.debug("%s: ignoring column(s) %s", path, ", ".join(map(repr, extra)))
    units = {ours: field_units[index] for ours, index in wanted.items() if index in field_units}
    return wanted, units
