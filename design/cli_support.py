"""Helpers of the command-line interface (:mod:`design.cli`) that compute or format, but never print.

Everything here returns values or strings; :mod:`design.cli` is the only module that writes to the
terminal.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from estimation.exceptions import HingeAxisError
from estimation.geometry import axis_angle_deg
from estimation.verdict import UP_TO_SIGN

__all__ = [
    "TruthComparison",
    "compare_with_truth",
    "ensure_writable",
    "finite_float",
    "format_comparison",
    "format_vector",
    "landscape_grid_deg",
    "non_negative_int",
    "one_line",
    "parse_column_map",
    "positive_float",
    "positive_int",
    "to_strict_json",
    "write_json",
]

#: Library wording of an option -> the command-line flag that does the same (applied to error messages,
#: so that a message suggesting ``gyr_unit='deg/s'`` tells a command-line user to pass ``--gyr-unit deg/s``).
_FLAG_WORDING: tuple[tuple[re.Pattern[str], str], ...] = (
    (re.compile(r"gyr_unit\s*=\s*'deg/s'"), "--gyr-unit deg/s"),
    (re.compile(r"acc_unit\s*=\s*'g'"), "--acc-unit g"),
    (re.compile(r"time_unit\s*=\s*'ms'"), "--time-unit ms"),
    (re.compile(r"check_units\s*=\s*False"), "--no-unit-check"),
    (re.compile(r"overwrite\s*=\s*True"), "--overwrite"),
    (re.compile(r"(?<![\w.])sampling_rate_hz(?![\w=])"), "--sampling-rate-hz"),
    (re.compile(r"(?<![\w.])column_map(?=\s*=)\s*="), "--column-map "),
    (re.compile(r"(?<![\w.])duration_s\s*="), "--duration-s "),
    (re.compile(r"(?<![\w.])rest_s\s*="), "--rest-s "),
)


# --------------------------------------------------------------------------------------------------
# Argument types
# --------------------------------------------------------------------------------------------------


def finite_float(text: str) -> float:
    """Argparse type: a finite number (``nan`` and ``inf`` are rejected)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number; got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number; got {text!r}")
    return value


def non_negative_int(text: str) -> int:
    """Argparse type: an integer >= 0 (a random seed)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0; got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0; got {text!r}")
    return value


def positive_float(text: str) -> float:
    """Argparse type: a finite number > 0."""
    value = finite_float(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f"expected a number > 0; got {text!r}")
    return value


def non_negative_float(text: str) -> float:
    """Argparse type: a finite number >= 0."""
    value = finite_float(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0; got {text!r}")
    return value


def positive_int(text: str) -> int:
    """Argparse type: an integer >= 1 (a count)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1; got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1; got {text!r}")
    return value


def landscape_grid_deg(text: str) -> float:
    """Argparse type: a landscape grid step in degrees, in (0, 90], that divides 180 evenly."""
    value = positive_float(text)
    steps = round(180.0 / value)
    if value > 90.0 or abs(steps * value - 180.0) > 1e-9:
        raise argparse.ArgumentTypeError(
            f"expected a step in (0, 90] deg that divides 180 (e.g. 5, 10, 15); got {text!r}"
        )
    return value


def parse_column_map(text: str) -> dict[str, str]:
    """Read ``--column-map``: a JSON object given inline, or the path of a file holding one.

    Parameters
    ----------
    text : str
        Inline JSON when it starts with ``{`` or ``[`` (after leading blanks), otherwise a file name.

    Returns
    -------
    dict of str to str
        hingeaxis column names (keys) to the file's column names (values); the keys are checked by
        :func:`estimation.read_trial`.

    Raises
    ------
    HingeAxisError
        If the JSON does not parse or is not an object of strings.
    FileNotFoundError
        If ``text`` names a file that does not exist.
    """
    if text.lstrip().startswith(("{", "[")):
        source, content = "--column-map", text
    else:
        path = Path(text)
        if not path.is_file():
            raise FileNotFoundError(
                f"--column-map {text!r} is neither inline JSON (starting with '{{') nor an existing file"
            )
        source, content = f"--column-map file {path}", path.read_text(encoding="utf-8")
    try:
        mapping = json.loads(content)
    except json.JSONDecodeError as exc:
        raise HingeAxisError(f"{source}: not valid JSON ({exc})") from None
    if not isinstance(mapping, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in mapping.items()
    ):
        raise HingeAxisError(
            f"{source} must be a JSON object of column names, e.g. "
            f'{{"t": "Timestamp", "gyr1_x": "GyrX_thigh"}}; got {content.strip()[:80]!r}'
        )
    return mapping


# --------------------------------------------------------------------------------------------------
# Messages
# --------------------------------------------------------------------------------------------------


def one_line(exc: BaseException) -> str:
    """The message of an exception as one line, worded for command-line users.

    OS errors show their reason and file (``No such file or directory: 'knee.csv'``); library
    wording of options (``gyr_unit='deg/s'``, ``overwrite=True``) is replaced by the equivalent flag.
    """
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        text = f"{exc.strerror}: {os.fsdecode(exc.filename)!r}"
    else:
        text = str(exc) or type(exc).__name__
    for pattern, flag in _FLAG_WORDING:
        text = pattern.sub(flag, text)
    return " ".join(text.split())


# --------------------------------------------------------------------------------------------------
# Output files
# --------------------------------------------------------------------------------------------------


def ensure_writable(paths: Iterable[Path], overwrite: bool) -> None:
    """Fail before any work is done if an output exists and ``overwrite`` is False.

    Raises
    ------
    FileExistsError
        Naming the first existing output and the ``--overwrite`` flag.
    IsADirectoryError
        If an output names a directory.
    """
    for path in paths:
        if path.is_dir():
            raise IsADirectoryError(f"{path} is a directory; name a file to write")
        if path.exists() and not overwrite:
            raise FileExistsError(f"{path} already exists; pass --overwrite to replace it")


def to_strict_json(value: Any) -> Any:
    """Replace non-finite floats (which strict JSON cannot hold) by None, recursively."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {key: to_strict_json(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_strict_json(item) for item in value]
    return value


def write_json(content: Mapping[str, Any], path: Path, overwrite: bool) -> Path:
    """Write a JSON object (strict JSON: non-finite floats become null); never replace unless ``overwrite``.

    Missing parent directories are created.

    Raises
    ------
    FileExistsError
        If ``path`` exists and ``overwrite`` is False.
    """
    text = json.dumps(to_strict_json(content), indent=2, allow_nan=False) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with open(path, "w" if overwrite else "x", encoding="utf-8") as handle:
            handle.write(text)
    except FileExistsError:
        raise FileExistsError(f"{path} already exists; pass --overwrite to replace it") from None
    return path


# --------------------------------------------------------------------------------------------------
# Comparison with a known truth
# --------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class TruthComparison:
    """How an estimate compares with known axes.

    Attributes
    ----------
    j1_error_deg, j2_error_deg : float
        Sign-agnostic angle between estimated and true axis (:func:`estimation.geometry.axis_angle_deg`),
        degrees in [0, 90].
    sign_pairing_matches : bool
        True when the estimate pairs the signs of j1 and j2 as the truth does, i.e.
        ``(j1 . j1_true) (j2 . j2_true) > 0``.
    truth_j1, truth_j2 : ndarray, shape (3,)
        The true axes with their global sign flipped to agree with the estimated j1 (the truth
        stores matched signs but any global sign).
    """

    j1_error_deg: float
    j2_error_deg: float
    sign_pairing_matches: bool
    truth_j1: np.ndarray
    truth_j2: np.ndarray


def compare_with_truth(
    j1: np.ndarray, j2: np.ndarray, truth_j1: np.ndarray, truth_j2: np.ndarray
) -> TruthComparison:
    """Compare estimated axes with true ones (all unit 3-vectors, j1 in IMU-1 frame, j2 in IMU-2 frame)."""
    j1, j2 = np.asarray(j1, dtype=np.float64), np.asarray(j2, dtype=np.float64)
    t1, t2 = np.asarray(truth_j1, dtype=np.float64), np.asarray(truth_j2, dtype=np.float64)
    sign = -1.0 if float(j1 @ t1) < 0.0 else 1.0
    return TruthComparison(
        j1_error_deg=axis_angle_deg(j1, t1),
        j2_error_deg=axis_angle_deg(j2, t2),
        sign_pairing_matches=float(j1 @ t1) * float(j2 @ t2) > 0.0,
        truth_j1=sign * t1,
        truth_j2=sign * t2,
    )


def format_vector(v: np.ndarray) -> str:
    """``[ 0.622776,  0.752023, -0.215898]``: the style of :meth:`estimation.AxisEstimate.summary`."""
    return "[" + ", ".join(f"{float(x): .6f}" for x in v) + "]"


def format_comparison(
    title: str, j1: np.ndarray, j2: np.ndarray, comparison: TruthComparison, identifiability: str
) -> str:
    """A block of text: estimate, truth and angle error per axis, then the sign pairing."""
    lines = [
        title,
        f"        {'estimate':<32}  {'truth':<32}  error (sign-agnostic)",
        f"  j1  {format_vector(j1)}  {format_vector(comparison.truth_j1)}  {comparison.j1_error_deg:.4f} deg",
        f"  j2  {format_vector(j2)}  {format_vector(comparison.truth_j2)}  {comparison.j2_error_deg:.4f} deg",
    ]
    if comparison.sign_pairing_matches:
        pairing = "right (j1 and j2 point along the same physical direction, as in the truth)"
    else:
        pairing = "WRONG (the estimate is the mirrored pairing (j1, -j2))"
    if identifiability == UP_TO_SIGN:
        pairing += "; the verdict says the data do not resolve the pairing"
    lines.append(f"  sign pairing: {pairing}")
    return "\n".join(lines)


def read_trial_from_args(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    """Read ``args.file`` with the flags of the "reading the file" group (no printing)."""
    from estimation import read_trial

    column_map = None if args.column_map is None else parse_column_map(args.column_map)
    return read_trial(
        args.file,
        column_map=column_map,
        gyr_unit=args.gyr_unit,
        acc_unit=args.acc_unit,
        time_unit=args.time_unit,
        sampling_rate_hz=args.sampling_rate_hz,
        check_units=not args.no_unit_check,
    )


def trial_line(path: object, trial) -> str:  # type: ignore[no-untyped-def]
    """One line describing a trial read from ``path``."""
    rate, duration = trial.sampling_rate_hz, trial.duration_s
    return f"Trial {path}: {trial.n_samples} samples at {rate:g} Hz ({duration:.2f} s)"


def write_trial_and_truth(trial, truth, out: Path, overwrite: bool) -> tuple[Path, Path]:  # type: ignore[no-untyped-def]
    """Write a simulated trial and its truth sidecar; never leave a trial without its truth."""
    from estimation import write_trial, write_truth

    written = write_trial(trial, out, overwrite=overwrite)
    try:
        truth_file = write_truth(truth.to_dict(), written, overwrite=overwrite)
    except BaseException:
        written.unlink(missing_ok=True)
        raise
    return written, truth_file
