"""Helpers of ``hingeaxis solve`` on several files: where each estimate goes and the table of all.

Nothing here prints; :mod:`design.cli` runs the files one after the other with one
:class:`~estimation.HingeAxisProblem` (its solvers are built once) and reports each as ``solve`` does
for one file. A file that cannot be read or solved is a row of the table with its error, and the
others are still solved.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from design.cli_support import CommandUsageError, compare_with_truth
from estimation.result import ROW_FIELDS, AxisEstimate

__all__ = ["OUTCOMES", "TABLE_FIELDS", "ResultTable", "error_row", "estimate_row", "json_outputs"]

#: What became of a file: solved, solved but IPOPT did not converge, or not solved (read or input error).
OUTCOMES = ("solved", "not_converged", "error")

#: Columns of the ``--table`` CSV, in order: the file and its outcome, :data:`estimation.result.ROW_FIELDS`,
#: the angle errors against a truth sidecar (empty without one) and the error of a file not solved.
TABLE_FIELDS = ("file", "outcome", *ROW_FIELDS, "j1_error_deg", "j2_error_deg", "error")

#: Name of each file's estimate inside the ``--json`` directory of several files.
JSON_SUFFIX = ".estimate.json"


def json_outputs(files: Sequence[Path], json_out: Path | None) -> list[Path | None]:
    """Where ``--json`` writes each estimate: OUT for one file, ``OUT/<stem>.estimate.json`` for several.

    Raises
    ------
    CommandUsageError
        With several files, if OUT is an existing file or two files share a stem (they would write
        one estimate file).
    """
    if json_out is None:
        return [None] * len(files)
    if len(files) == 1:
        return [json_out]
    if json_out.exists() and not json_out.is_dir():
        raise CommandUsageError(
            f"--json {json_out} is a file; with {len(files)} files --json names a directory, which gets "
            f"one NAME{JSON_SUFFIX} per file"
        )
    by_stem: dict[str, list[Path]] = {}
    for path in files:
        by_stem.setdefault(path.stem, []).append(path)
    shared = [paths for paths in by_stem.values() if len(paths) > 1]
    if shared:
        listed = "; ".join(" and ".join(map(str, paths)) for paths in shared)
        raise CommandUsageError(
            f"--json {json_out}: files with the same name would write the same estimate file ({listed}); "
            "solve them in separate runs with different --json directories"
        )
    return [json_out / f"{path.stem}{JSON_SUFFIX}" for path in files]


def estimate_row(
    path: Path, estimate: AxisEstimate, truth: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The table row of a solved file (:data:`TABLE_FIELDS`); ``truth`` is its sidecar, if any."""
    errors: dict[str, Any] = {"j1_error_deg": None, "j2_error_deg": None}
    if truth is not None:
        comparison = compare_with_truth(estimate.j1, estimate.j2, truth["j1"], truth["j2"])
        errors = {"j1_error_deg": comparison.j1_error_deg, "j2_error_deg": comparison.j2_error_deg}
    outcome = OUTCOMES[0] if estimate.success else OUTCOMES[1]
    return {"file": str(path), "outcome": outcome, **estimate.to_row(), **errors, "error": None}


def error_row(path: Path, message: str) -> dict[str, Any]:
    """The table row of a file that was not solved: its error message, every estimate column empty."""
    row: dict[str, Any] = dict.fromkeys(TABLE_FIELDS)
    row.update(file=str(path), outcome=OUTCOMES[2], error=message)
    return row


class ResultTable:
    """The ``--table`` CSV, written row by row as the files are solved (an interrupted run keeps its rows).

    Opened with the header :data:`TABLE_FIELDS` (missing parent directories are created); each
    :meth:`add` writes and flushes one row, None as an empty cell and floats with ``repr`` (they read
    back exactly). Use as a context manager.

    Raises
    ------
    FileExistsError
        On opening, if ``path`` exists and ``overwrite`` is False.
    """

    def __init__(self, path: Path, overwrite: bool) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._handle = open(path, "w" if overwrite else "x", encoding="utf-8", newline="")  # noqa: SIM115
        except FileExistsError:
            raise FileExistsError(f"{path} already exists; pass --overwrite to replace it") from None
        self._writer = csv.writer(self._handle, lineterminator="\n")
        self._writer.writerow(TABLE_FIELDS)

    def add(self, row: Mapping[str, Any]) -> None:
        """Write one row (keys :data:`TABLE_FIELDS`)."""
        self._writer.writerow(_cell(row[name]) for name in TABLE_FIELDS)
        self._handle.flush()

    def close(self) -> None:
        """Close the file."""
        self._handle.close()

    def __enter__(self) -> ResultTable:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)
