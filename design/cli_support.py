"""Helpers of the command-line interface (:mod:`design.cli`) that compute or format, but never print.

Everything here returns values or strings; :mod:`design.cli` is the only module that writes to the
terminal.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import functools
import json
import math
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from design.simulator import MAX_SIMULATION_SAMPLES, SimulationSizeError, simulation_samples
from estimation.exceptions import HingeAxisError
from estimation.format_units import UNIT_CHOICES
from estimation.formats import SUPPORTED_SUFFIXES
from estimation.geometry import axis_angle_deg
from estimation.verdict import UP_TO_SIGN

__all__ = [
    "BYTES_PER_SAMPLE",
    "COMMAND_FLAGS",
    "CommandUsageError",
    "TruthComparison",
    "add_bias_arguments",
    "add_reading_arguments",
    "add_unit_arguments",
    "check_recording_size",
    "check_trial_suffix",
    "compare_with_truth",
    "duration_words",
    "ensure_writable",
    "finite_float",
    "flag_wording",
    "format_comparison",
    "format_vector",
    "known_biases",
    "landscape_grid_deg",
    "non_negative_int",
    "one_line",
    "parse_column_map",
    "positive_float",
    "positive_int",
    "size_words",
    "time_offset",
    "to_strict_json",
    "write_json",
]


class CommandUsageError(HingeAxisError):
    """A bad combination of a command's arguments (exit code 2, shown as one line)."""


#: Library wording of an option -> the command-line flag that does the same (applied to error messages,
#: so that a message suggesting ``gyr_unit='deg/s'`` tells a command-line user to pass ``--gyr-unit deg/s``).
_FLAG_WORDING: tuple[tuple[re.Pattern[str], str], ...] = (
    (re.compile(r"gyr_unit\s*=\s*'deg/s'"), "--gyr-unit deg/s"),
    (re.compile(r"acc_unit\s*=\s*'g'"), "--acc-unit g"),
    (re.compile(r"acc_unit\s*=\s*'mg'"), "--acc-unit mg"),
    (re.compile(r"time_unit\s*=\s*'(ms|us|ns)'"), r"--time-unit \1"),
    (re.compile(r"check_units\s*=\s*False"), "--no-unit-check"),
    (re.compile(r"overwrite\s*=\s*True"), "--overwrite"),
    (re.compile(r"(?<![\w.])sampling_rate_hz(?![\w=])"), "--sampling-rate-hz"),
    (re.compile(r"(?<![\w.])column_map(?=\s*=)\s*="), "--column-map "),
    (re.compile(r"(?<![\w.])column_map(?![\w\[=])"), "--column-map"),
    (re.compile(r"(?<![\w.])fill_gaps_s\s*=(?!=)\s*"), "--fill-gaps-s "),
    (re.compile(r"(?<![\w.])fill_gaps_s(?![\w\[(=])"), "--fill-gaps-s"),
    (re.compile(r"(?<![\w.])duration_s\s*="), "--duration-s "),
    (re.compile(r"(?<![\w.])rest_s\s*="), "--rest-s "),
)

#: ``column_map={'t': ...}`` in a library message: shown as the JSON the shell needs, in single quotes.
_COLUMN_MAP_LITERAL = re.compile(r"(?<![\w.])column_map\s*=\s*(\{[^{}]*\})")

#: Objects whose field names prefix a field in library messages (``EstimationOptions.j1_hint``).
_OWNERS = r"(?:(?:EstimationOptions|NoiseModel|Limits|noise)\.)?"

_NOISE_FLAGS = {
    "gyr_noise_rad_s": "--gyr-noise-rad-s",
    "acc_noise_m_s2": "--acc-noise-m-s2",
    "gyr1_bias_rad_s": "--gyr1-bias-rad-s",
    "gyr2_bias_rad_s": "--gyr2-bias-rad-s",
}
_ESTIMATION_FLAGS = {
    **_NOISE_FLAGS,
    "j1_hint": "--j1-hint",
    "robust_loss": "--robust-loss",
    "time_offset_s": "--time-offset-s",
    "n_bootstrap": "--bootstrap",
    "landscape_grid_deg": "--grid-deg",
    "n_jobs": "--jobs",
}

#: Per command: library field names (of the options, arguments and settings it fills) -> its flags.
#: Only fields the command has a flag for are reworded, so a message never names a flag that the
#: command does not take.
COMMAND_FLAGS: dict[str, dict[str, str]] = {
    "simulate": {"duration_s": "--duration-s", "rest_s": "--rest-s"},
    "solve": _ESTIMATION_FLAGS,
    "report": _ESTIMATION_FLAGS,
    "check": {**_NOISE_FLAGS, "target_deg": "--target-deg"},
    "design": {
        "target_deg": "--target-deg",
        "max_duration_s": "--max-duration-s",
        "max_rate_rad_s": "--max-rate-rad-s",
        "max_acc_m_s2": "--max-acc-m-s2",
        "lever_arm_m": "--lever-arm-m",
        "quantile": "--quantile",
        "n_mountings": "--mountings",
        "n_trials": "--evaluate-trials",
        "n_jobs": "--jobs",
    },
}

#: Options of solve and report whose ``False`` is a flag: ``exclude_saturated=False`` is
#: ``--keep-saturated``.
_KEEP_FLAGS = {
    "exclude_saturated": "--keep-saturated",
    "fill_held_samples": "--keep-held-samples",
    "exclude_unfit_ends": "--keep-unfit-ends",
    "exclude_mount_shift": "--keep-mount-shift",
    "crosscheck_pairing": "--no-crosscheck-pairing",
}
_KEEP = tuple(
    (re.compile(rf"(?<![\w.]){_OWNERS}{field}\s*=\s*False(?:\s*\(EstimationOptions\))?"), flag)
    for field, flag in _KEEP_FLAGS.items()
)

#: ``NoiseModel.gyr_bias_rad_s`` is ``--gyr-bias-std-rad-s`` (the flag names the std it is).
_BIAS_STD = (re.compile(r"(?<![\w.])(?:NoiseModel|noise)\.gyr_bias_rad_s\b"), "--gyr-bias-std-rad-s")


@functools.cache
def _command_wording(command: str) -> tuple[tuple[re.Pattern[str], str], ...]:
    """Patterns that replace ``field=value``, ``Owner.field`` and ``field`` by the command's flag."""
    patterns = []
    if command in ("solve", "report", "check"):
        patterns.append(_BIAS_STD)
    if command in ("solve", "report"):
        patterns.extend(_KEEP)
    for field, flag in COMMAND_FLAGS.get(command, {}).items():
        patterns.append((re.compile(rf"(?<![\w.]){_OWNERS}{field}\s*=(?!=)\s*"), flag + " "))
        patterns.append((re.compile(rf"(?<![\w.]){_OWNERS}{field}(?![\w\[(])"), flag))
    return tuple(patterns)


def _column_map_json(match: re.Match[str]) -> str:
    """``column_map={'t': ...}`` -> ``--column-map '{"t": "NAME"}'`` (valid JSON, quoted for the shell)."""
    try:
        value = ast.literal_eval(match.group(1))
    except (ValueError, SyntaxError):
        return f"--column-map {match.group(1)}"
    if not isinstance(value, dict):
        return f"--column-map {match.group(1)}"
    mapping = {str(k): "NAME" if v is Ellipsis else str(v) for k, v in value.items()}
    return f"--column-map '{json.dumps(mapping)}'"


def flag_wording(text: str, command: str | None = None) -> str:
    """``text`` with the library's names of options replaced by the command-line flags.

    Parameters
    ----------
    text : str
        A message of the library (an error, a warning, a reason of an estimate).
    command : str, optional
        The command that runs (``"solve"``, ``"design"``, ...): also reword the fields that command
        has a flag for (:data:`COMMAND_FLAGS`), e.g. ``EstimationOptions.j1_hint`` -> ``--j1-hint``
        for ``solve``. Without it only the flags every reading command has are reworded.

    Returns
    -------
    str
        The text for a command-line user; line breaks are kept.
    """
    text = _COLUMN_MAP_LITERAL.sub(_column_map_json, text)
    for pattern, flag in (*_command_wording(command or ""), *_FLAG_WORDING):
        text = pattern.sub(flag, text)
    return text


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


def add_unit_arguments(group: argparse._ArgumentGroup, *, prefix: str = "", whose: str = "") -> None:
    """``--gyr-unit``, ``--acc-unit`` and ``--time-unit`` (default None: the header's unit, else SI).

    ``prefix`` goes before the flags' names (``--imu2-gyr-unit`` for ``"imu2-"``), ``whose`` before
    their help (``"IMU 2's "``).
    """
    group.add_argument(
        f"--{prefix}gyr-unit", choices=UNIT_CHOICES["gyr_unit"],
        help=f"{whose}gyroscope unit (the header's, e.g. gyr1_x [deg/s], else rad/s)",
    )  # fmt: skip
    group.add_argument(
        f"--{prefix}acc-unit", choices=UNIT_CHOICES["acc_unit"],
        help=f"{whose}accelerometer unit (the header's, else m/s^2)",
    )  # fmt: skip
    group.add_argument(
        f"--{prefix}time-unit", choices=UNIT_CHOICES["time_unit"],
        help=f"{whose}unit of the t column (the header's, else s)",
    )  # fmt: skip


def add_reading_arguments(group: argparse._ArgumentGroup, *, column_map_help: str) -> None:
    """The flags of reading a CSV file: the units, the rate, the column map, filling gaps, the unit check.

    ``column_map_help`` says whose column names the map's keys are; the help adds the negation.
    """
    add_unit_arguments(group)
    group.add_argument(
        "--sampling-rate-hz", type=positive_float, metavar="F",
        help="CSV: sampling rate, Hz (required without a t column; else inferred)",
    )  # fmt: skip
    group.add_argument(
        "--column-map",
        metavar="JSON_OR_FILE",
        help=f"{column_map_help}; a leading '-' reads a column negated",
    )
    group.add_argument(
        "--fill-gaps-s", type=positive_float, metavar="T",
        help="interpolate (cubic spline) the samples missing in gaps of up to T s onto the uniform grid, "
        "instead of refusing the file",
    )  # fmt: skip
    group.add_argument(
        "--no-unit-check", action="store_true",
        help="skip the checks that reject data looking like deg/s or g (for truly extreme data)",
    )  # fmt: skip


def time_offset(text: str) -> float | str | None:
    """Argparse type of ``--time-offset-s``: ``auto``, ``none`` or an offset in s (IMU 2 lagging positive)."""
    word = text.strip().lower()
    if word == "auto":
        return "auto"
    if word == "none":
        return None
    try:
        return finite_float(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected auto, none or an offset in s (IMU 2 lagging positive); got {text!r}"
        ) from None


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


def one_line(exc: BaseException, command: str | None = None) -> str:
    """The message of an exception as one line, worded for command-line users.

    OS errors show their reason and file (``No such file or directory: 'knee.csv'``); library
    wording of options (``gyr_unit='deg/s'``, ``overwrite=True``, with ``command`` also the fields
    that command has flags for) is replaced by the equivalent flag (:func:`flag_wording`).
    """
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        text = f"{exc.strerror}: {os.fsdecode(exc.filename)!r}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(flag_wording(text, command).split())


# --------------------------------------------------------------------------------------------------
# Size of a simulation
# --------------------------------------------------------------------------------------------------

#: Approximate bytes per sample of a trial file (13 columns), to say how large a file will be.
BYTES_PER_SAMPLE = {".csv": 245, ".npz": 105}


def duration_words(seconds: float) -> str:
    """``"40 s"`` below an hour, ``"27.8 h"`` from an hour on (``"2.78e+11 h"`` for absurd lengths)."""
    if seconds < 3600.0:
        return f"{seconds:g} s"
    hours = seconds / 3600.0
    return f"{hours:.1f} h" if hours < 1e5 else f"{hours:.3g} h"


def size_words(n_bytes: float) -> str:
    """``"2.4 GB"``, ``"10.5 MB"``, ``"3.1 kB"`` or ``"512 bytes"`` (``"2.45e+04 TB"`` for absurd sizes)."""
    if n_bytes >= 1e13:
        return f"{n_bytes / 1e12:.3g} TB"
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= size:
            return f"{n_bytes / size:.1f} {unit}"
    return f"{n_bytes:.0f} bytes"


def check_recording_size(
    total_s: float, rate_hz: float, out: Path, shorten: str, *, mount: Any = "rigid", joint: Any = None
) -> int:
    """Return the samples of the recording ``simulate`` would write, refusing more than the simulator does.

    Called before anything is built, so that an absurd length is refused at once, also where a
    non-rigid mount or an approximate hinge lowers the limit (:func:`design.simulator.simulation_samples`).

    Parameters
    ----------
    total_s : float
        The whole recording, rests included, s.
    rate_hz : float
        Sampling rate, Hz.
    out : Path
        The trial file to write (its suffix gives the file size in the message).
    shorten : str
        How to shorten the recording, the end of the message (``"shorten --duration-s or --rest-s"``).
    mount, joint : optional
        The mounts and the joint model, as for :func:`design.simulate`.

    Raises
    ------
    SimulationSizeError
        Above :data:`design.simulator.MAX_SIMULATION_SAMPLES`, naming the length, the number of
        samples, the file size and the limit; or above the lower limit of the mount or joint.
    """
    product = total_s * rate_hz
    n_samples: float = int(round(product)) + 1 if math.isfinite(product) else math.inf
    if n_samples > MAX_SIMULATION_SAMPLES:
        size = size_words(n_samples * BYTES_PER_SAMPLE[out.suffix.lower()])
        count = str(n_samples) if n_samples < 1e15 else f"{n_samples:.3g}"
        longest = duration_words((MAX_SIMULATION_SAMPLES - 1) / rate_hz)
        raise SimulationSizeError(
            f"that recording would be {duration_words(total_s)} long, {count} samples at "
            f"{rate_hz:g} Hz "
            f"(a file of about {size}); simulate writes at most {MAX_SIMULATION_SAMPLES} samples "
            f"({longest}): {shorten}"
        )
    simulation_samples(total_s, rate_hz, mount=mount, joint=joint)
    return int(n_samples)


# --------------------------------------------------------------------------------------------------
# Output files
# --------------------------------------------------------------------------------------------------


def check_trial_suffix(flag: str, path: Path) -> None:
    """Refuse a trial file to write whose suffix is not one of ``SUPPORTED_SUFFIXES`` (``--out``)."""
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise CommandUsageError(f"{flag} {path}: the suffix must be one of {', '.join(SUPPORTED_SUFFIXES)}")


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


def add_bias_arguments(group: argparse._ArgumentGroup) -> None:
    """Add ``--gyr1-bias-rad-s X Y Z`` and ``--gyr2-bias-rad-s X Y Z`` (read by :func:`known_biases`)."""
    for imu in (1, 2):
        group.add_argument(
            f"--gyr{imu}-bias-rad-s", type=finite_float, nargs=3, metavar=("X", "Y", "Z"),
            help=f"known gyroscope bias of IMU {imu}, rad/s (IMU-{imu} frame), subtracted instead of "
            "estimated from rest phases; give both IMUs' biases",
        )  # fmt: skip


def known_biases(args: argparse.Namespace) -> dict[str, tuple[float, float, float]]:
    """The ``EstimationOptions`` fields of ``--gyr1-bias-rad-s`` and ``--gyr2-bias-rad-s`` ({} without them).

    Raises
    ------
    HingeAxisError
        If only one of the two is given (the other IMU's bias would silently be taken as zero), or
        together with ``--no-bias-removal``.
    """
    b1, b2 = getattr(args, "gyr1_bias_rad_s", None), getattr(args, "gyr2_bias_rad_s", None)
    if b1 is None and b2 is None:
        return {}
    if b1 is None or b2 is None:
        given, missing = ("--gyr1-bias-rad-s", "--gyr2-bias-rad-s")[:: 1 if b2 is None else -1]
        raise HingeAxisError(
            f"{given} needs {missing} too: known biases replace the estimated ones for both IMUs (pass "
            f"{missing} 0 0 0 for a sensor without bias)"
        )
    if getattr(args, "no_bias_removal", False):
        raise HingeAxisError(
            "--no-bias-removal contradicts --gyr1-bias-rad-s/--gyr2-bias-rad-s (known biases are always "
            "subtracted); leave out one of them"
        )
    return {"gyr1_bias_rad_s": tuple(b1), "gyr2_bias_rad_s": tuple(b2)}


def read_trial_from_args(args: argparse.Namespace, path: Path | None = None):  # type: ignore[no-untyped-def]
    """Read ``path`` (default ``args.file``) with the flags of the "reading the file" group (no printing)."""
    from estimation import read_trial

    column_map = None if args.column_map is None else parse_column_map(args.column_map)
    return read_trial(
        args.file if path is None else path,
        column_map=column_map,
        gyr_unit=args.gyr_unit,
        acc_unit=args.acc_unit,
        time_unit=args.time_unit,
        sampling_rate_hz=args.sampling_rate_hz,
        check_units=not args.no_unit_check,
        fill_gaps_s=args.fill_gaps_s,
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
