"""The ``hingeaxis pair`` command: one file per IMU in, one trial file out.

``hingeaxis pair IMU1.csv IMU2.csv --out trial.csv`` reads each IMU's recording
(:func:`estimation.read_imu_csv`, the columns ``t, acc_x .. gyr_z``), pairs them on IMU 1's time
stamps (:func:`estimation.pair_imus`) and writes the trial (CSV or NPZ by the suffix), which
``hingeaxis solve`` then reads. This module and :mod:`design.cli` are the only ones that print.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from design.cli_support import (
    CommandUsageError,
    add_reading_arguments,
    add_unit_arguments,
    check_trial_suffix,
    ensure_writable,
    finite_float,
    parse_column_map,
    trial_line,
)
from estimation import IMU_CSV_COLUMNS, TrialError, find_clock_offset, pair_imus, read_imu_csv, write_trial

__all__ = ["add_command"]


def add_command(
    subparsers: argparse._SubParsersAction, parents: Sequence[argparse.ArgumentParser] = ()
) -> None:
    """Add the ``pair`` command to the ``hingeaxis`` subparsers (``parents``: the ``-v`` parser)."""
    p = subparsers.add_parser(
        "pair",
        parents=list(parents),
        help="pair two IMUs recorded in separate files into one trial file",
        description=(
            "Read one CSV file per IMU (columns t, acc_x, acc_y, acc_z, gyr_x, gyr_y, gyr_z, units in the "
            "header or given by the flags), keep IMU 1's samples where IMU 2 recorded too, interpolate "
            "IMU 2's signals at IMU 1's time stamps (cubic spline) and write the trial for "
            "'hingeaxis solve'. Both IMUs must run at one sampling rate (within 1 %)."
        ),
    )
    p.add_argument("imu1", type=Path, metavar="IMU1", help="the IMU on segment 1: NAME.csv")
    p.add_argument("imu2", type=Path, metavar="IMU2", help="the IMU on segment 2: NAME.csv")
    p.add_argument(
        "--out", type=Path, required=True, metavar="FILE", help="the trial to write: NAME.csv or NAME.npz"
    )
    p.add_argument(
        "--time-offset-s", type=_offset, default=0.0, metavar="T|auto",
        help="IMU 2's time stamps lag IMU 1's by T s for the same instant (default 0: one clock); 'auto' "
        "searches every offset that leaves half of the shorter recording overlapping (separate clocks)",
    )  # fmt: skip
    p.add_argument(
        "--clock-drift-ppm", type=finite_float, default=None, metavar="D",
        help="IMU 2's clock runs D ppm faster than IMU 1's (its offset grows by D * 1e-6 s per s); with "
        "--time-offset-s auto it is measured",
    )  # fmt: skip
    p.add_argument(
        "--offset-range-s", type=finite_float, nargs=2, default=None, metavar=("LOW", "HIGH"),
        help="with --time-offset-s auto: search only offsets from LOW to HIGH s",
    )  # fmt: skip
    add_reading_arguments(
        p.add_argument_group("reading the files (both, but for what is given for IMU 2 below)"),
        column_map_help=f"the files' names of the columns {', '.join(IMU_CSV_COLUMNS)}, inline JSON or a "
        "JSON file",
    )
    imu2 = p.add_argument_group("IMU 2's file, where it differs from IMU 1's (default: the flags above)")
    imu2.add_argument(
        "--imu2-column-map", metavar="JSON_OR_FILE",
        help="IMU 2's column names where they differ from IMU 1's (default: --column-map for both)",
    )  # fmt: skip
    add_unit_arguments(imu2, prefix="imu2-", whose="IMU 2's ")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    p.set_defaults(run=run_pair)


def _offset(text: str) -> float | str:
    """Argparse type of ``--time-offset-s``: ``auto`` or a finite offset in s."""
    return "auto" if text.strip().lower() == "auto" else finite_float(text)


def run_pair(args: argparse.Namespace) -> int:
    """Run ``hingeaxis pair``; returns the exit code (errors propagate to :func:`design.cli.main`)."""
    check_trial_suffix("--out", args.out)
    for flag, path in (("IMU1", args.imu1), ("IMU2", args.imu2)):
        if path.suffix.lower() != ".csv":
            raise CommandUsageError(f"{flag} {path}: pair reads one IMU's CSV file (NAME.csv)")
    if args.offset_range_s is not None and args.time_offset_s != "auto":
        raise CommandUsageError("--offset-range-s bounds the search of --time-offset-s auto")
    if args.clock_drift_ppm is not None and args.time_offset_s == "auto":
        raise CommandUsageError(
            "--time-offset-s auto measures the clocks' drift; leave --clock-drift-ppm out"
        )
    ensure_writable([args.out], args.overwrite)
    maps = [
        None if text is None else parse_column_map(text) for text in (args.column_map, args.imu2_column_map)
    ]
    options = {
        "gyr_unit": args.gyr_unit,
        "acc_unit": args.acc_unit,
        "time_unit": args.time_unit,
        "sampling_rate_hz": args.sampling_rate_hz,
        "check_units": not args.no_unit_check,
        "fill_gaps_s": args.fill_gaps_s,
    }
    imu1 = read_imu_csv(args.imu1, column_map=maps[0], **options)
    for unit in ("gyr_unit", "acc_unit", "time_unit"):
        own = getattr(args, f"imu2_{unit}")
        options[unit] = options[unit] if own is None else own
    imu2 = read_imu_csv(args.imu2, column_map=maps[0] if maps[1] is None else maps[1], **options)
    offset, drift = args.time_offset_s, args.clock_drift_ppm
    if offset == "auto":
        search = find_clock_offset(imu1, imu2, offset_range_s=args.offset_range_s)
        if not search.found:
            raise TrialError(f"{args.imu1}, {args.imu2}: {search.reason}")
        print(search.summary())
        offset, drift = search.offset_s, search.drift_ppm
    trial = pair_imus(
        imu1, imu2, time_offset_s=offset, clock_drift_ppm=drift, check_units=options["check_units"]
    )
    written = write_trial(trial, args.out, overwrite=args.overwrite)
    first, last = trial.metadata["paired_imus"]["imu1_rows"]
    print(
        f"Paired {args.imu1} (IMU 1, {imu1.n_samples} samples) and {args.imu2} (IMU 2, {imu2.n_samples} "
        f"samples, time stamps + {offset:g} s{'' if not drift else f', drifting {drift:+g} ppm'}): IMU 1's "
        f"rows {first}..{last} kept"
    )
    print(trial_line(written, trial))
    print(f"wrote {written}")
    print(f"next: hingeaxis solve {written}")
    return 0
