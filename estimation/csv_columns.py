"""The CSV header and its columns: the standard column names, the column map and where each column is.

:data:`CSV_COLUMNS` are the names of the CSV format; :func:`_resolve_column_map` maps them to a
file's own names, :func:`_read_csv_header` finds the header line and :func:`_locate_columns` the
field of every column read (each error names the file, the line and the column).
"""

from __future__ import annotations

import csv
import logging
from collections.abc import Mapping
from pathlib import Path

from estimation.exceptions import TrialFormatError

# The file formats log under the name of the public module that documents them, where users filter it.
logger = logging.getLogger("estimation.formats")

__all__ = ["CSV_COLUMNS"]

#: Column names of the CSV format, in the order :func:`write_csv` writes them. ``t`` is in s,
#: ``acc*`` in m/s^2, ``gyr*`` in rad/s; axes x, y, z of each sensor's own frame.
CSV_COLUMNS = (
    "t",
    "acc1_x", "acc1_y", "acc1_z",
    "gyr1_x", "gyr1_y", "gyr1_z",
    "acc2_x", "acc2_y", "acc2_z",
    "gyr2_x", "gyr2_y", "gyr2_z",
)  # fmt: skip


_SIGNAL_COLUMNS = {
    signal: tuple(f"{signal}_{axis}" for axis in "xyz") for signal in ("acc1", "gyr1", "acc2", "gyr2")
}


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
