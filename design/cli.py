"""The ``hingeaxis`` command line: simulate a trial, solve a trial file, write a report, run the demo.

Examples::

    hingeaxis demo
    hingeaxis simulate --list
    hingeaxis simulate sequential_tilted --out knee.csv
    hingeaxis solve knee.csv --json knee.estimate.json
    hingeaxis report knee.csv --out knee_report

Exit codes: 0 success; 1 solver failure (or a failed demo check); 2 usage or input error; 3 (design,
check) the request is not met; 130 interrupted; 141 stdout closed early (``hingeaxis solve F | head``:
the output files are written first, the rest of the printed output is dropped). Errors are one line on
stderr, ``hingeaxis: error: ...``, never a traceback. The library logs through :mod:`logging`; the
command shows its warnings and its progress records (INFO records marked ``extra={"progress": True}``)
on stderr, ``-q`` hides the progress, ``-v`` adds every INFO message and ``-vv`` DEBUG. Results go to
stdout, printed after the files are written. This module is the only one that prints. See
``docs/cli.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import contextvars
import importlib.metadata
import io
import logging
import os
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np

from analysis.report import HTML_NAME, JSON_NAME, write_report
from design import cli_design, cli_pair
from design.cli_batch import JSON_SUFFIX, OUTCOMES, ResultTable, error_row, estimate_row, json_outputs
from design.cli_support import (
    BYTES_PER_SAMPLE,
    add_bias_arguments,
    add_reading_arguments,
    check_recording_size,
    compare_with_truth,
    duration_words,
    ensure_writable,
    finite_float,
    flag_wording,
    format_comparison,
    format_vector,
    known_biases,
    landscape_grid_deg,
    non_negative_float,
    non_negative_int,
    one_line,
    positive_float,
    positive_int,
    read_trial_from_args,
    size_words,
    time_offset,
    trial_line,
    write_json,
    write_trial_and_truth,
)
from design.cli_workers import FileSolve, solved_in_processes
from design.joints import ApproximateHinge
from design.motions import list_motions, make_motion, motion_timing
from design.simulator import MAX_SIMULATION_SAMPLES, SensorModel, simulate, simulate_named
from estimation import (
    NOT_IDENTIFIABLE,
    UNIQUE,
    UP_TO_SIGN,
    AxisEstimate,
    EstimationOptions,
    HingeAxisError,
    HingeAxisProblem,
    HingeAxisWarning,
    NoiseModel,
    SolverError,
    identify,
    read_truth,
    truth_path,
)
from estimation.formats import SUPPORTED_SUFFIXES
from estimation.options import FUSION_MODES

__all__ = ["EXIT_FAILURE", "EXIT_OK", "EXIT_USAGE", "UsageError", "build_parser", "main"]

PROG = "hingeaxis"

#: Exit codes: success, solver failure (or failed demo check), usage or input error.
EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2

#: Exit code after Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130

#: Exit code when stdout is closed before the output is printed (``| head``): 128 + SIGPIPE, what a shell
#: reports for a program killed by a broken pipe. The output files are written before any printing.
EXIT_BROKEN_PIPE = 141

#: ``simulate`` refuses recordings longer than this many samples (13.9 h at 100 Hz, about 1.2 GB as CSV):
#: the simulator's own limit, checked before the motion is built.
MAX_SIMULATE_SAMPLES = MAX_SIMULATION_SAMPLES

#: ``simulate`` shows its progress from this many samples on (about a second of work; shorter ones are
#: done before a progress line would help).
SIMULATE_PROGRESS_SAMPLES = 100_000

#: Marker of the library's progress records: ``logger.info(..., extra=PROGRESS)``; shown unless -q.
PROGRESS = {"progress": True}

#: Logger of the command line's own progress records (a child of ``design``, shown like the library's).
logger = logging.getLogger(__name__)

#: The demo's calibration motion: sequential single-segment rotations about a tilted axis
#: (docs/theory.md, R3).
DEMO_MOTION = "sequential_tilted"

#: The demo fails its self-check if either axis is off by more than this, degrees (it is ~0.02 deg).
DEMO_MAX_ERROR_DEG = 1.0

#: Bootstrap replicates of the report's sensitivity analysis (a few seconds on a minute of data).
REPORT_BOOTSTRAP = 50

#: Defaults of the report-contents flags (the parser leaves them None to see which were given).
_REPORT_DEFAULTS = {"grid_deg": 10.0, "bootstrap": REPORT_BOOTSTRAP, "jobs": 1, "seed": 0}

#: Top-level packages whose loggers the CLI shows on stderr.
_LIBRARY_LOGGERS = ("estimation", "analysis", "design")

_ROBUST_LOSSES = ("none", "huber", "cauchy")
_DEFAULT_NOISE = NoiseModel()


class UsageError(Exception):
    """Bad command-line arguments (exit code 2); the message is shown as one line."""


class _ArgumentParser(argparse.ArgumentParser):
    """An argument parser that raises :class:`UsageError` instead of printing usage and exiting."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see '{self.prog} --help')")


# --------------------------------------------------------------------------------------------------
# Output helpers (the only printing in hingeaxis)
# --------------------------------------------------------------------------------------------------


def _error(message: str) -> None:
    print(f"{PROG}: error: {message}", file=sys.stderr)


def _warn(message: str) -> None:
    print(f"{PROG}: warning: {message}", file=sys.stderr)


def _is_progress(record: logging.LogRecord) -> bool:
    return getattr(record, "progress", False) is True


class _LogFormatter(logging.Formatter):
    """``hingeaxis: warning: message``; below WARNING the logger name is shown too.

    Progress records read ``hingeaxis: report: sensitivity analysis (3/4) ...``; the library's names of
    options are worded as the flags of ``command`` (:func:`design.cli_support.flag_wording`).
    """

    def __init__(self, command: str | None = None) -> None:
        super().__init__()
        self.command = command

    def format(self, record: logging.LogRecord) -> str:
        message = flag_wording(record.getMessage(), self.command)
        if _is_progress(record) and record.levelno < logging.WARNING:
            text = f"{PROG}: {message}"
        else:
            level = record.levelname.lower()
            where = "" if record.levelno >= logging.WARNING else f"{record.name}: "
            text = f"{PROG}: {level}: {where}{message}"
        if record.exc_info:
            text += "\n" + self.formatException(record.exc_info)
        return text


class _ShownRecords(logging.Filter):
    """Without -v: warnings and errors, plus the progress records unless -q."""

    def __init__(self, progress: bool) -> None:
        super().__init__()
        self.progress = progress

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.WARNING or (self.progress and _is_progress(record))


@contextlib.contextmanager
def _library_logging(verbosity: int, quiet: bool = False, command: str | None = None) -> Iterator[None]:
    """Show the library's log records on stderr while a command runs.

    By default WARNING and above plus the progress records (INFO records with ``extra=PROGRESS``);
    ``quiet`` hides the progress; verbosity 1 (-v) shows every INFO record, 2 (-vv) DEBUG.
    """
    if verbosity >= 2:
        level = logging.DEBUG
    elif verbosity == 1 or not quiet:
        level = logging.INFO
    else:
        level = logging.WARNING
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_LogFormatter(command))
    if verbosity <= 0:
        handler.addFilter(_ShownRecords(progress=not quiet))
    saved = []
    for name in _LIBRARY_LOGGERS:
        logger = logging.getLogger(name)
        saved.append((logger, logger.level))
        logger.setLevel(level)
        logger.addHandler(handler)
    try:
        yield
    finally:
        for logger, previous in saved:
            logger.removeHandler(handler)
            logger.setLevel(previous)


#: The file a batch of ``solve`` is at: its warnings name it (None for one file).
_WARNING_SOURCE: contextvars.ContextVar[str | None] = contextvars.ContextVar("warning_source", default=None)


@contextlib.contextmanager
def _library_warnings(command: str | None = None) -> Iterator[None]:
    """Show each hingeaxis warning once per place as ``hingeaxis: warning: ... (Category)`` on stderr."""
    with warnings.catch_warnings():
        warnings.simplefilter("default", HingeAxisWarning)
        default_show = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):  # type: ignore[no-untyped-def]
            if issubclass(category, HingeAxisWarning):
                source = _WARNING_SOURCE.get()
                prefix = "" if source is None else f"{source}: "
                _warn(f"{prefix}{one_line(message, command)} ({category.__name__})")
            else:
                default_show(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        yield


# --------------------------------------------------------------------------------------------------
# The parser
# --------------------------------------------------------------------------------------------------


def _version() -> str:
    try:
        return importlib.metadata.version("hingeaxis")
    except importlib.metadata.PackageNotFoundError:
        return "(version unknown: not installed)"


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of the ``hingeaxis`` command (its ``error`` raises :class:`UsageError`)."""
    verbosity = _ArgumentParser(add_help=False)
    verbosity.add_argument(
        "-v", "--verbose", action="count", default=0, dest="verbose_sub",
        help="show the library's log messages: -v INFO, -vv DEBUG",
    )  # fmt: skip
    verbosity.add_argument(
        "-q", "--quiet", action="store_true", dest="quiet_sub",
        help="no progress lines on stderr (warnings and errors are still shown)",
    )  # fmt: skip
    parser = _ArgumentParser(
        prog=PROG,
        description=(
            "Find the hinge-joint axis (j1 in the frame of IMU 1, j2 in the frame of IMU 2) from the data "
            "of two 6D IMUs, and say honestly whether the motion identifies it."
        ),
        epilog=(
            "examples:\n"
            "  hingeaxis demo\n"
            "  hingeaxis simulate --list\n"
            "  hingeaxis simulate sequential_tilted --out knee.csv\n"
            "  hingeaxis pair thigh.csv shank.csv --out knee.csv\n"
            "  hingeaxis solve knee.csv --json knee.estimate.json\n"
            "  hingeaxis report knee.csv --out knee_report\n"
            "  hingeaxis design --target-deg 1 --out protocol_dir\n"
            "  hingeaxis simulate --protocol protocol_dir/protocol.json --seed 3 --out take.csv\n"
            "  hingeaxis check take.csv --protocol protocol_dir/protocol.json\n\n"
            "Results go to stdout (written files first, then the printed output); progress, warnings and\n"
            "errors to stderr (-q hides the progress).\n\n"
            "exit codes: 0 success, 1 solver failure, 2 usage or input error, 3 (check) excitation\n"
            "insufficient or (design) target not met, 130 interrupted, 141 stdout closed early (e.g.\n"
            "piped into head; the output files are written, the rest of the printed output is dropped)"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0,
        help="show the library's log messages: -v INFO, -vv DEBUG",
    )  # fmt: skip
    parser.add_argument(
        "-q", "--quiet", action="store_true",
        help="no progress lines on stderr (warnings and errors are still shown)",
    )  # fmt: skip
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    _add_simulate_parser(commands, verbosity)
    cli_pair.add_command(commands, parents=[verbosity])
    _add_solve_parser(commands, verbosity)
    _add_report_parser(commands, verbosity)
    _add_demo_parser(commands, verbosity)
    cli_design.add_commands(commands, parents=[verbosity])
    return parser


def _add_simulate_parser(commands: argparse._SubParsersAction, verbosity: argparse.ArgumentParser) -> None:
    p = commands.add_parser(
        "simulate",
        parents=[verbosity],
        help="simulate a named motion and write a trial file with its ground-truth sidecar",
        description=(
            "Simulate two 6D IMUs on a hinge joint during a named motion and write the trial (.csv or "
            ".npz, by the suffix of --out) plus the ground truth NAME.truth.json next to it (j1, j2 with "
            "matched signs, and the simulation settings). The sensors are typical MEMS IMUs (white "
            "noise and random constant biases) unless --noise-free."
        ),
    )
    p.add_argument("motion", nargs="?", metavar="MOTION", help="a named motion (see --list)")
    p.add_argument("--list", action="store_true", help="list the named motions with their descriptions")
    p.add_argument("--out", type=Path, metavar="FILE", help="trial file to write: NAME.csv or NAME.npz")
    p.add_argument("--seed", type=non_negative_int, default=0, help="seed of everything random (default 0)")
    p.add_argument(
        "--duration-s", type=finite_float, metavar="T",
        help=f"moving part, s (motion default); at most {MAX_SIMULATE_SAMPLES} samples in all are simulated",
    )  # fmt: skip
    p.add_argument("--rest-s", type=finite_float, metavar="T", help="rest before and after, s (default 10)")
    p.add_argument("--noise-free", action="store_true", help="ideal sensors: no noise, no bias")
    p.add_argument(
        "--mount", choices=("rigid", "foam", "skin"), default="rigid",
        help="sensor mounting: rigid, foam (wobbling soft mount) or skin (soft-tissue artefact); rigid",
    )  # fmt: skip
    p.add_argument(
        "--approximate-hinge", action="store_true",
        help="a joint that is only approximately a hinge (axial rotation and ab/adduction coupled to "
        "flexion, as in a knee); the truth is the best-fit hinge axis",
    )  # fmt: skip
    p.add_argument("--overwrite", action="store_true", help="replace existing files")
    cli_design.add_simulate_protocol_argument(p)
    p.set_defaults(run=_run_simulate)


def _add_solve_parser(commands: argparse._SubParsersAction, verbosity: argparse.ArgumentParser) -> None:
    p = commands.add_parser(
        "solve",
        parents=[verbosity],
        help="estimate the hinge axes of a trial file (or of several, into one table)",
        description=(
            "Read a trial (.csv or .npz), estimate the hinge axes with the global CasADi/IPOPT solver and "
            "print the estimate, the verdict (unique / up to the sign pairing / not identifiable) with its "
            "reasons, the residuals and the timing. If NAME.truth.json lies next to FILE, the angle error "
            "of each axis against it is printed too. Several files are solved one after the other with "
            "the same flags; one that cannot be read or solved is reported and the others go on."
        ),
    )
    p.add_argument(
        "files", type=Path, nargs="+", metavar="FILE",
        help="the trial: NAME.csv or NAME.npz (several: each is solved in turn)",
    )  # fmt: skip
    _add_data_arguments(p)
    _add_estimation_arguments(p)
    out = p.add_argument_group("output")
    out.add_argument(
        "--json", type=Path, metavar="OUT",
        help="write the full estimate as JSON to OUT (several files: into the directory OUT, "
        f"NAME{JSON_SUFFIX} each)",
    )  # fmt: skip
    out.add_argument(
        "--table", type=Path, metavar="CSV",
        help="write one row per file (axes, stds, verdict, fit, errors against a truth sidecar) as CSV",
    )  # fmt: skip
    out.add_argument(
        "--report", type=Path, metavar="DIR",
        help=f"also write the analysis report ({HTML_NAME}, {JSON_NAME}) into DIR (see 'hingeaxis report')",
    )  # fmt: skip
    out.add_argument("--overwrite", action="store_true", help="replace existing output files")
    _add_report_arguments(
        p.add_argument_group("report contents (only with --report)"),
        jobs_help="processes: for the bootstrap of --report, or to solve several FILEs at once",
    )
    p.set_defaults(run=_run_solve)


def _add_data_arguments(p: argparse.ArgumentParser) -> None:
    add_reading_arguments(
        p.add_argument_group("reading the file"),
        column_map_help='CSV: hingeaxis names to the file\'s, inline JSON (\'{"t": "Timestamp"}\') '
        "or a JSON file",
    )


def _add_estimation_arguments(p: argparse.ArgumentParser) -> None:
    est = p.add_argument_group("estimation")
    est.add_argument(
        "--j1-hint", type=finite_float, nargs=3, metavar=("X", "Y", "Z"),
        help="global sign: report the j1 with j1 . hint > 0 (IMU-1 frame)",
    )  # fmt: skip
    est.add_argument(
        "--no-bias-removal", action="store_true",
        help="do not estimate and remove the gyroscope biases from the rest phases",
    )  # fmt: skip
    est.add_argument(
        "--no-crosscheck", action="store_true",
        help="skip the orientation-based cross-check and the hinge-quality figures (faster)",
    )  # fmt: skip
    est.add_argument(
        "--no-axis-wander", action="store_true",
        help="leave the axis wander (soft mounts, joints not exact hinges) out of the reported std",
    )  # fmt: skip
    est.add_argument(
        "--no-band-check", action="store_true",
        help="skip the fit at half the low-pass cutoff that tells a fit to the sensors' motion on soft "
        "mounts from one to the joint (run where the axis wander counts)",
    )  # fmt: skip
    est.add_argument(
        "--no-pairing-check", action="store_true",
        help="skip the fits with IMU 2 shifted in steps of 20 ms that tell whether a clock offset the "
        "search could not place decides the axes (run where the cross-check cannot check them)",
    )  # fmt: skip
    est.add_argument(
        "--no-wander-acc-weights", action="store_true",
        help="keep the accelerometer weights where the axis wander is measured (by default they allow "
        "for the tilt of sensors moving on their mounts, and the trial is fitted again)",
    )  # fmt: skip
    est.add_argument(
        "--acc-tilt-deg", type=non_negative_float, metavar="DEG",
        help="a known mount tilt, deg RMS, for the accelerometer weights to allow for from the start "
        "(instead of the one the axis wander shows)",
    )  # fmt: skip
    est.add_argument(
        "--no-crosscheck-pairing", action="store_true",
        help="where the verdict is up_to_sign, report the sign pairing of lower cost even where the "
        "orientation cross-check resolves the pairing the other way",
    )  # fmt: skip
    est.add_argument(
        "--fusion", choices=FUSION_MODES, default="auto",
        help="combine the estimate with the orientation cross-check: auto (when the data show the "
        "hinge model violated or the estimate overconfident), always (whenever the cross-check is "
        "available; lower errors on short and soft-mounted recordings, see docs/estimation.md) or "
        "never (auto)",
    )  # fmt: skip
    est.add_argument(
        "--joint-position", action="store_true",
        help="also estimate the joint centre (o1, o2) with the exact accelerometer constraint",
    )  # fmt: skip
    est.add_argument(
        "--time-offset-s", type=time_offset, default="auto", metavar="auto|none|T",
        help="clock offset of IMU 2 behind IMU 1, s: auto (find and remove one where the data show "
        "the hinge model violated), none (never shift) or a known offset (auto)",
    )  # fmt: skip
    est.add_argument(
        "--keep-saturated", action="store_true",
        help="use the samples next to values at a sensor's range limit (left out by default)",
    )  # fmt: skip
    est.add_argument(
        "--keep-unfit-ends", action="store_true",
        help="fit a start or end of the trial that does not fit a hinge at all (left out by default)",
    )  # fmt: skip
    est.add_argument(
        "--keep-mount-shift", action="store_true",
        help="fit the whole trial where an IMU moved on its segment during it (by default only the "
        "longer part before or after the move is fitted)",
    )  # fmt: skip
    est.add_argument(
        "--keep-held-samples", action="store_true",
        help="use the rows where an IMU repeats the row before while it moves as they are "
        "(interpolated from its fresh rows by default)",
    )  # fmt: skip
    est.add_argument(
        "--gyr-noise-rad-s", type=positive_float, metavar="F",
        help=f"gyroscope noise std per sample and axis, rad/s ({_DEFAULT_NOISE.gyr_noise_rad_s:g})",
    )  # fmt: skip
    est.add_argument(
        "--acc-noise-m-s2", type=positive_float, metavar="F",
        help=f"accelerometer noise std per sample and axis, m/s^2 ({_DEFAULT_NOISE.acc_noise_m_s2:g})",
    )  # fmt: skip
    est.add_argument(
        "--gyr-bias-std-rad-s", type=non_negative_float, metavar="F",
        help="std per axis of a gyroscope bias left in the data when no rest phase is found, rad/s; "
        f"its effect enters the reported std ({_DEFAULT_NOISE.gyr_bias_rad_s:g}; 0: leave it out)",
    )  # fmt: skip
    est.add_argument("--robust-loss", choices=_ROBUST_LOSSES, default="none", help="robust loss (none)")
    add_bias_arguments(est)


def _add_report_arguments(
    group: argparse._ArgumentGroup, jobs_help: str = "processes for the bootstrap"
) -> None:
    """The report-contents flags; the valued ones default to None (see :data:`_REPORT_DEFAULTS`)."""
    d = _REPORT_DEFAULTS
    group.add_argument("--no-landscape", action="store_true", help="leave out the error landscape")
    group.add_argument(
        "--grid-deg", type=landscape_grid_deg, metavar="DEG",
        help=f"grid step of the error landscape, deg; must divide 180 ({d['grid_deg']:g})",
    )  # fmt: skip
    group.add_argument(
        "--no-sensitivity", action="store_true", help="leave out the sensitivity analysis and its bootstrap"
    )
    group.add_argument(
        "--bootstrap", type=positive_int, metavar="N",
        help=f"bootstrap replicates of the sensitivity analysis ({d['bootstrap']})",
    )  # fmt: skip
    group.add_argument("--jobs", type=positive_int, metavar="N", help=f"{jobs_help} ({d['jobs']})")
    group.add_argument(
        "--seed", type=non_negative_int, metavar="S",
        help=f"seed of the bootstrap ({d['seed']}); the estimate itself uses no random numbers",
    )  # fmt: skip


#: Report-contents flags: (flag, attribute), in the order of ``--help``.
_REPORT_FLAGS = (
    ("--no-landscape", "no_landscape"),
    ("--grid-deg", "grid_deg"),
    ("--no-sensitivity", "no_sensitivity"),
    ("--bootstrap", "bootstrap"),
    ("--jobs", "jobs"),
    ("--seed", "seed"),
)


def _given(args: argparse.Namespace, attribute: str) -> bool:
    value = getattr(args, attribute)
    return value is not None and value is not False


def _check_report_flags(args: argparse.Namespace, with_report: bool, several_files: bool = False) -> None:
    """Reject report-contents flags that would be ignored: without a report, or with their part left out.

    ``several_files``: ``solve`` of several files, where ``--jobs`` solves them in that many processes.
    """
    if not with_report:
        given = [
            flag
            for flag, attribute in _REPORT_FLAGS
            if _given(args, attribute) and not (several_files and attribute == "jobs")
        ]
        if given:
            raise UsageError(
                f"{', '.join(given)} only {'applies' if len(given) == 1 else 'apply'} to the report: add "
                "--report DIR to write one, or leave them out"
            )
        return
    ignored = []
    if args.no_landscape and _given(args, "grid_deg"):
        ignored.append("--grid-deg has no effect with --no-landscape")
    if args.no_sensitivity:
        given = [flag for flag in ("--bootstrap", "--jobs", "--seed") if _given(args, flag[2:])]
        if given:
            ignored.append(f"{', '.join(given)} {'has' if len(given) == 1 else 'have'} no effect with "
                           "--no-sensitivity (they set up its bootstrap)")  # fmt: skip
    if ignored:
        raise UsageError("; ".join(ignored) + ": leave out one of them")


def _report_setting(args: argparse.Namespace, attribute: str):  # type: ignore[no-untyped-def]
    value = getattr(args, attribute)
    return _REPORT_DEFAULTS[attribute] if value is None else value


def _add_report_parser(commands: argparse._SubParsersAction, verbosity: argparse.ArgumentParser) -> None:
    p = commands.add_parser(
        "report",
        parents=[verbosity],
        help="estimate the hinge axes of a trial file and write an HTML + JSON analysis report",
        description=(
            f"Read a trial, estimate the hinge axes and write DIR/{HTML_NAME} (self-contained: open it in "
            f"any browser, offline) and DIR/{JSON_NAME} (the same numbers). The report holds the data with "
            "the detected rest phases, the estimate and the verdict with reasons and advice, the Fisher "
            "information and Cramer-Rao bounds, the information over time, the paper's error landscape, the "
            "residuals over time and a sensitivity analysis with a bootstrap. If NAME.truth.json lies next "
            "to FILE, the angle errors against it are shown too. See docs/report.md."
        ),
    )
    p.add_argument("file", type=Path, metavar="FILE", help="the trial: NAME.csv or NAME.npz")
    p.add_argument("--out", type=Path, metavar="DIR", required=True, help="directory of the report")
    p.add_argument("--overwrite", action="store_true", help="replace an existing report in DIR")
    _add_data_arguments(p)
    _add_estimation_arguments(p)
    _add_report_arguments(p.add_argument_group("report contents"))
    p.set_defaults(run=_run_report)


def _add_demo_parser(commands: argparse._SubParsersAction, verbosity: argparse.ArgumentParser) -> None:
    p = commands.add_parser(
        "demo",
        parents=[verbosity],
        help="simulate a good calibration motion, solve it and compare with the truth",
        description=(
            f"Simulate the calibration motion {DEMO_MOTION!r} (sequential single-segment rotations with "
            "rest phases) measured by typical MEMS IMUs (noise and gyroscope bias), estimate the hinge axes "
            "and print them next to the truth. Exits 1 unless the verdict is 'unique', the sign pairing is "
            f"right and both axes are within {DEMO_MAX_ERROR_DEG:g} deg."
        ),
    )
    p.add_argument("--seed", type=non_negative_int, default=0, help="seed of the simulation (default 0)")
    p.set_defaults(run=_run_demo)


# --------------------------------------------------------------------------------------------------
# Commands
# --------------------------------------------------------------------------------------------------


def _sensor_words(sensor: SensorModel, noise_free: bool) -> str:
    if noise_free:
        return "ideal (noise-free, no bias)"
    noise = f"{sensor.gyr_noise_rad_s:g} rad/s and {sensor.acc_noise_m_s2:g} m/s^2"
    bias = f"{sensor.gyr_bias_std_rad_s:g} rad/s and {sensor.acc_bias_std_m_s2:g} m/s^2"
    return f"typical MEMS: white noise {noise}, random constant biases of std {bias}"


def _run_simulate(args: argparse.Namespace) -> int:
    if args.protocol is not None:
        return cli_design.simulate_protocol(args)
    if args.list:
        if args.motion is not None or args.out is not None:
            raise UsageError("simulate --list takes no MOTION and no --out")
        motions = list_motions()
        width = max(len(name) for name, _ in motions)
        for name, description in motions:
            print(f"{name:<{width}}  {description}")
        return EXIT_OK
    if args.motion is None:
        raise UsageError("simulate needs a MOTION; list them with 'hingeaxis simulate --list'")
    if args.out is None:
        raise UsageError("simulate needs --out FILE (NAME.csv or NAME.npz)")
    if args.out.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise UsageError(f"--out {args.out}: the suffix must be one of {', '.join(SUPPORTED_SUFFIXES)}")
    sidecar = truth_path(args.out)
    ensure_writable([args.out, sidecar], args.overwrite)
    sensor = SensorModel.typical_mems()
    # what simulate_named does, with the size checked before anything is built (the motion too
    # is evaluated on a fine grid)
    duration_s, rest_s = motion_timing(args.motion, duration_s=args.duration_s, rest_s=args.rest_s)
    total_s = duration_s + 2.0 * rest_s
    joint = ApproximateHinge() if args.approximate_hinge else None
    n_samples = check_recording_size(
        total_s,
        sensor.sampling_rate_hz,
        args.out,
        "shorten --duration-s or --rest-s",
        mount=args.mount,
        joint=joint,
    )
    motion = make_motion(args.motion, duration_s=args.duration_s, rest_s=args.rest_s, seed=args.seed)
    suffix = args.out.suffix.lower()
    show = PROGRESS if n_samples >= SIMULATE_PROGRESS_SAMPLES else None
    logger.info(
        "simulate: %r, %d samples (%s at %g Hz) ...",
        args.motion, n_samples, duration_words(total_s), sensor.sampling_rate_hz, extra=show,
    )  # fmt: skip
    simulation = simulate(
        motion,
        sensor=sensor,
        seed=args.seed,
        noise_free=args.noise_free,
        mount=args.mount,
        joint=joint,
    )
    trial, truth = simulation.trial, simulation.truth
    logger.info(
        "simulate: writing %s (about %s) ...", args.out, size_words(n_samples * BYTES_PER_SAMPLE[suffix]),
        extra=show,
    )  # fmt: skip
    written, truth_file = write_trial_and_truth(trial, truth, args.out, args.overwrite)
    print(
        f"wrote {written}: motion {args.motion!r}, seed {args.seed}, {trial.n_samples} samples at "
        f"{trial.sampling_rate_hz:g} Hz ({truth.duration_s:g} s of motion, {truth.rest_s:g} s rest before "
        f"and after)"
    )
    print(f"  sensors: {_sensor_words(truth.sensor, args.noise_free)}")
    print(f"wrote {truth_file}: j1 {format_vector(truth.j1)}, j2 {format_vector(truth.j2)} (matched signs)")
    return EXIT_OK


def _estimation_options(args: argparse.Namespace) -> EstimationOptions:
    given = {
        "gyr_noise_rad_s": args.gyr_noise_rad_s,
        "acc_noise_m_s2": args.acc_noise_m_s2,
        "gyr_bias_rad_s": args.gyr_bias_std_rad_s,
    }
    noise = {name: value for name, value in given.items() if value is not None}
    return EstimationOptions(
        noise=NoiseModel(**noise),
        **known_biases(args),
        remove_gyro_bias=not args.no_bias_removal,
        robust_loss=args.robust_loss,
        j1_hint=None if args.j1_hint is None else tuple(args.j1_hint),
        crosscheck=not getattr(args, "no_crosscheck", False),
        axis_wander=not getattr(args, "no_axis_wander", False),
        band_check=not getattr(args, "no_band_check", False),
        pairing_check=not getattr(args, "no_pairing_check", False),
        wander_acc_weights=not getattr(args, "no_wander_acc_weights", False),
        acc_tilt_deg=getattr(args, "acc_tilt_deg", None),
        crosscheck_pairing=not getattr(args, "no_crosscheck_pairing", False),
        fusion=getattr(args, "fusion", "auto"),
        joint_position=getattr(args, "joint_position", False),
        time_offset_s=getattr(args, "time_offset_s", "auto"),
        exclude_saturated=not getattr(args, "keep_saturated", False),
        fill_held_samples=not getattr(args, "keep_held_samples", False),
        exclude_unfit_ends=not getattr(args, "keep_unfit_ends", False),
        exclude_mount_shift=not getattr(args, "keep_mount_shift", False),
    )


def _report_outputs(directory: Path, flag: str) -> list[Path]:
    """The files of a report in ``directory``; a usage error if ``directory`` is an existing file."""
    if directory.exists() and not directory.is_dir():
        raise UsageError(f"{flag} {directory} is a file; name a directory for the report")
    return [directory / HTML_NAME, directory / JSON_NAME]


def _solve_outputs(args: argparse.Namespace, json_paths: list[Path | None]) -> list[Path]:
    """Files ``solve`` will write; all are checked before the (slow) work starts."""
    outputs = [path for path in json_paths if path is not None]
    if args.table is not None:
        outputs.append(args.table)
    if args.report is not None:
        outputs += _report_outputs(args.report, "--report")
    return outputs


def _read_truth_sidecar(path: Path) -> dict | None:
    """The truth sidecar of ``path`` if there is one; a broken sidecar is only a warning."""
    sidecar = truth_path(path)
    if not sidecar.is_file():
        return None
    try:
        return read_truth(sidecar)
    except (HingeAxisError, OSError) as exc:
        _warn(f"ignoring the truth sidecar: {one_line(exc)}")
        return None


def _print_truth_comparison(path: Path, estimate: AxisEstimate, truth: dict | None) -> None:
    """Print the estimate against the truth read from the sidecar of ``path`` (nothing without one)."""
    if truth is None:
        return
    comparison = compare_with_truth(estimate.j1, estimate.j2, truth["j1"], truth["j2"])
    print()
    title = f"Comparison with the truth in {truth_path(path)} (its global sign matched to the estimate)"
    print(format_comparison(title, estimate.j1, estimate.j2, comparison, estimate.identifiability))


def _write_report(args: argparse.Namespace, directory: Path, trial, estimate: AxisEstimate,  # type: ignore[no-untyped-def]
                  options: EstimationOptions, truth: dict | None) -> list[Path]:  # fmt: skip
    """Write the report of ``estimate`` into ``directory`` with the flags of the report group."""
    paths = write_report(
        trial,
        directory,
        estimate=estimate,
        problem=HingeAxisProblem(options),
        truth=truth,
        landscape=not args.no_landscape,
        sensitivity=not args.no_sensitivity,
        n_bootstrap=_report_setting(args, "bootstrap"),
        seed=_report_setting(args, "seed"),
        n_jobs=_report_setting(args, "jobs"),
        landscape_grid_deg=_report_setting(args, "grid_deg"),
        title=f"Hinge-axis report: {args.file.name}",
        overwrite=args.overwrite,
    )
    return [paths.html, paths.json]


def _estimate(args: argparse.Namespace, options: EstimationOptions, report: bool):  # type: ignore[no-untyped-def]
    """Read ``args.file`` (flags of the "reading the file" group) and estimate the axes.

    Before a report (the long part) a progress record says so; a bare estimate takes seconds.
    """
    trial = read_trial_from_args(args)
    if report:
        logger.info(
            "report: estimating the hinge axes (%d samples, %.3g s of data) ...", trial.n_samples,
            trial.duration_s, extra=PROGRESS,
        )  # fmt: skip
    return trial, identify(trial, options)


def _run_solve(args: argparse.Namespace) -> int:
    files = args.files
    if len(files) > 1 and args.report is not None:
        raise UsageError(
            f"--report writes the report of one file; got {len(files)} files: solve one FILE with --report, "
            "or run 'hingeaxis report FILE --out DIR' for each"
        )
    args.file = files[0]  # the report's title and the single-file messages name it
    _check_report_flags(args, with_report=args.report is not None, several_files=len(files) > 1)
    json_paths = json_outputs(files, args.json)
    ensure_writable(_solve_outputs(args, json_paths), args.overwrite)
    options = _estimation_options(args)
    with contextlib.ExitStack() as stack:
        table = None if args.table is None else stack.enter_context(ResultTable(args.table, args.overwrite))
        if len(files) == 1:
            code, _ = _solve_one(args, options, files[0], json_paths[0], table)
        else:
            code = _solve_many(args, options, json_paths, table)
    if table is not None:
        print(f"wrote {table.path}")
    return code


def _solve_one(
    args: argparse.Namespace,
    options: EstimationOptions,
    path: Path,
    json_path: Path | None,
    table: ResultTable | None,
    problem: HingeAxisProblem | None = None,
    solved: FileSolve | None = None,
) -> tuple[int, dict]:
    """Solve one file, write its outputs and its row of ``table``, print it as ``solve`` does.

    Returns the exit code and the row. Without ``problem`` (a single file) the estimate is
    :func:`identify`'s, with the report's progress; ``solved``: the file was solved in a worker
    process (``--jobs``, no report).
    """
    if solved is not None:
        trial, line, estimate = None, solved.trial_line, solved.estimate
    else:
        if problem is None:
            trial, estimate = _estimate(args, options, report=args.report is not None)
        else:
            trial = read_trial_from_args(args, path)
            estimate = problem.solve(trial)
        line = trial_line(path, trial)
    truth = _read_truth_sidecar(path)
    # The outputs of the "output" group (each listed in _solve_outputs), written before any printing so
    # that a closed stdout (| head) cannot lose them.
    written = []
    if json_path is not None:
        written.append(write_json(estimate.to_dict(), json_path, args.overwrite))
    if args.report is not None:
        written += _write_report(args, args.report, trial, estimate, options, truth)
    row = estimate_row(path, estimate, truth)
    if table is not None:
        table.add(row)
    print(line)
    print(flag_wording(estimate.summary(), "solve"))
    _print_truth_comparison(path, estimate, truth)
    for written_path in written:
        print(f"wrote {written_path}")
    if not estimate.success:
        _error(f"the solver did not converge ({estimate.status}); the estimate may be inaccurate")
        return EXIT_FAILURE, row
    return EXIT_OK, row


def _solve_many(
    args: argparse.Namespace,
    options: EstimationOptions,
    json_paths: list[Path | None],
    table: ResultTable | None,
) -> int:
    """Solve the files with one problem, or in ``--jobs`` processes; a file that fails does not stop the rest.

    The files are printed in their order, and each file's row goes to ``table`` as soon as it is
    solved. The exit code is the worst of the files': 2 if one could not be read or solved (input
    error), else 1 if IPOPT did not converge on one, else 0.
    """
    files = args.files
    jobs = 1 if args.jobs is None else args.jobs
    problem = HingeAxisProblem(options) if jobs == 1 else None
    solves = solved_in_processes(args, options, files, jobs) if jobs > 1 else None
    codes, rows = [], []
    with contextlib.ExitStack() as stack:
        if solves is not None:
            stack.callback(solves.close)  # an interrupt shuts the pool down
        for k, (path, json_path) in enumerate(zip(files, json_paths, strict=True)):
            code, row = _solve_listed(args, options, k, path, json_path, table, problem, solves)
            codes.append(code)
            rows.append(row)
    counts = {outcome: sum(row["outcome"] == outcome for row in rows) for outcome in OUTCOMES}
    verdicts = [row["identifiability"] for row in rows if row["outcome"] != "error"]
    print()
    print(
        f"Solved {counts['solved'] + counts['not_converged']} of {len(files)} files "
        f"({verdicts.count(UNIQUE)} unique, {verdicts.count(UP_TO_SIGN)} up to the sign pairing, "
        f"{verdicts.count(NOT_IDENTIFIABLE)} not identifiable); {counts['not_converged']} did not converge, "
        f"{counts['error']} could not be read or solved"
    )
    return max(codes)


def _solve_listed(
    args: argparse.Namespace,
    options: EstimationOptions,
    k: int,
    path: Path,
    json_path: Path | None,
    table: ResultTable | None,
    problem: HingeAxisProblem | None,
    solves: Iterator[FileSolve] | None,
) -> tuple[int, dict]:
    """File ``k`` of a batch: solved with ``problem`` or taken from ``solves``; an error is its row."""
    logger.info("solve: file %d of %d: %s", k + 1, len(args.files), path, extra=PROGRESS)
    if k:
        print()
    token = _WARNING_SOURCE.set(str(path))
    try:
        # Each file's warnings are shown once per place, as for one file (a new filter context
        # forgets the places the file before warned from).
        with warnings.catch_warnings():
            warnings.simplefilter("default", HingeAxisWarning)
            solved = None if solves is None else next(solves)
            if solved is not None:
                for message, category in solved.warnings:
                    warnings.warn(message, category, stacklevel=1)
                if solved.error is not None:
                    raise solved.error
            return _solve_one(args, options, path, json_path, table, problem, solved)
    except (HingeAxisError, OSError, SolverError) as exc:
        message = one_line(exc, "solve")
        row = error_row(path, message)
        if table is not None:
            table.add(row)
        prefix = "" if str(path) in message else f"{path}: "
        _error(f"{prefix}{'solver failed: ' if isinstance(exc, SolverError) else ''}{message}")
        return (EXIT_FAILURE if isinstance(exc, SolverError) else EXIT_USAGE), row
    finally:
        _WARNING_SOURCE.reset(token)


def _run_report(args: argparse.Namespace) -> int:
    _check_report_flags(args, with_report=True)
    ensure_writable(_report_outputs(args.out, "--out"), args.overwrite)
    options = _estimation_options(args)
    trial, estimate = _estimate(args, options, report=True)
    truth = _read_truth_sidecar(args.file)
    written = _write_report(args, args.out, trial, estimate, options, truth)
    words = {
        UNIQUE: "unique",
        UP_TO_SIGN: "unique up to the sign pairing (j1, j2) vs (j1, -j2)",
        NOT_IDENTIFIABLE: "NOT identifiable from this motion",
    }[estimate.identifiability]
    print(trial_line(args.file, trial))
    print(f"Identifiability: {words}")
    print(f"  j1 (IMU 1 frame): {format_vector(estimate.j1)}")
    print(f"  j2 (IMU 2 frame): {format_vector(estimate.j2)}")
    _print_truth_comparison(args.file, estimate, truth)
    print()
    for path in written:
        print(f"wrote {path}")
    if not estimate.success:
        _error(f"the solver did not converge ({estimate.status}); the estimate may be inaccurate")
        return EXIT_FAILURE
    return EXIT_OK


def _run_demo(args: argparse.Namespace) -> int:
    sensor = SensorModel.typical_mems()
    simulation = simulate_named(DEMO_MOTION, seed=args.seed, sensor=sensor)
    trial, truth = simulation.trial, simulation.truth
    description = dict(list_motions())[DEMO_MOTION]
    print("hingeaxis demo: a simulated hinge-joint calibration")
    print(f"  motion: {DEMO_MOTION}: {description}")
    print(
        f"  {truth.duration_s:g} s of motion with {truth.rest_s:g} s rest before and after, "
        f"{trial.n_samples} samples at {trial.sampling_rate_hz:g} Hz, seed {args.seed}"
    )
    print(f"  sensors: {_sensor_words(truth.sensor, False)}")
    print(
        f"  true gyroscope biases: {np.array2string(truth.gyr1_bias_rad_s, precision=4)}, "
        f"{np.array2string(truth.gyr2_bias_rad_s, precision=4)} rad/s"
    )
    print()
    estimate = identify(trial)
    print(estimate.summary())
    print()
    comparison = compare_with_truth(estimate.j1, estimate.j2, truth.j1, truth.j2)
    title = "Estimate vs truth (the truth's global sign matched to the estimate)"
    print(format_comparison(title, estimate.j1, estimate.j2, comparison, estimate.identifiability))
    unique = estimate.identifiability == UNIQUE
    print(f"  verdict: {estimate.identifiability} ({'as expected' if unique else 'expected unique'})")

    worst_deg = max(comparison.j1_error_deg, comparison.j2_error_deg)
    problems = []
    if not unique:
        problems.append(f"the verdict is {estimate.identifiability!r}, not 'unique'")
    if not comparison.sign_pairing_matches:
        problems.append("the sign pairing is wrong")
    if worst_deg > DEMO_MAX_ERROR_DEG:
        problems.append(f"an axis is {worst_deg:.3g} deg off (more than {DEMO_MAX_ERROR_DEG:g} deg)")
    if not estimate.success:
        problems.append(f"the solver did not converge ({estimate.status})")
    print()
    if problems:
        _error("demo check failed: " + "; ".join(problems))
        return EXIT_FAILURE
    print(f"Demo check passed: verdict unique, sign pairing right, largest axis error {worst_deg:.3f} deg.")
    print("Next: hingeaxis simulate --list; hingeaxis simulate MOTION --out t.csv; hingeaxis solve t.csv")
    return EXIT_OK


# --------------------------------------------------------------------------------------------------
# Entry point
# --------------------------------------------------------------------------------------------------


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``hingeaxis`` command line.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name; ``sys.argv[1:]`` when omitted.

    Returns
    -------
    int
        The exit code: 0 success, 1 solver failure (or a failed demo check), 2 usage or input error,
        3 (design, check) the request is not met, 130 when interrupted, 141 when stdout was closed
        early. Errors are printed to stderr as one line ``hingeaxis: error: ...``.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        _error(one_line(exc))
        return EXIT_USAGE
    except SystemExit as exc:  # --help and --version print and exit 0
        return exc.code if isinstance(exc.code, int) else EXIT_OK
    if args.command is None:
        _error(
            "a command is required: simulate, pair, solve, report, demo, design or check "
            f"(see '{PROG} --help')"
        )
        return EXIT_USAGE
    run: Callable[[argparse.Namespace], int] = args.run
    verbosity, quiet = args.verbose + args.verbose_sub, args.quiet or args.quiet_sub
    if quiet and verbosity:
        _error(f"-q/--quiet and -v/--verbose contradict each other; give one of them (see '{PROG} --help')")
        return EXIT_USAGE
    command = args.command
    with _library_logging(verbosity, quiet, command), _library_warnings(command):
        try:
            code = run(args)
            sys.stdout.flush()  # a closed stdout shows here, not at the interpreter's exit
            return code
        except BrokenPipeError:
            return _stdout_closed()
        except SolverError as exc:
            _error(f"solver failed: {one_line(exc, command)}")
            return EXIT_FAILURE
        except (UsageError, HingeAxisError, OSError) as exc:
            _error(one_line(exc, command))
            return EXIT_USAGE
        except KeyboardInterrupt:
            _error("interrupted")
            return EXIT_INTERRUPTED


def _stdout_closed() -> int:
    """The reader of stdout went away (``hingeaxis demo | head -2``): stop quietly with exit code 141.

    stdout is pointed at the null device, so that flushing what is still buffered at the interpreter's
    exit does not fail again ("Exception ignored ... BrokenPipeError").
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        pass  # stdout without a file descriptor (in-process use): nothing is flushed at exit
    return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    raise SystemExit(main())
