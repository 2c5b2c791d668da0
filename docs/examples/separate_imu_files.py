"""Two IMUs recorded in separate files, as most IMU apps export them: pair, solve, tabulate.

Run: ``python docs/examples/separate_imu_files.py [--out results.csv]``. It

1. simulates three calibration recordings (``design.simulate_named``) and writes each IMU of each
   as an app would: its own CSV file with metadata lines before the header, more columns than
   needed, its own column names, time in microseconds, rates in deg/s, and IMU 2's clock 12.5 s
   ahead of IMU 1's;
2. reads each file (``estimation.read_imu_csv`` with a column map and the units) and pairs the two
   IMUs of a recording on IMU 1's time stamps (``estimation.pair_imus`` with the known offset);
3. solves the three trials with one problem (``estimation.HingeAxisProblem``, solvers built once),
   prints a line per recording and, with ``--out``, writes one row per recording
   (``AxisEstimate.to_row``) as CSV.

The same from the command line: ``hingeaxis pair thigh.csv shank.csv --out knee.csv ...``, then
``hingeaxis solve knee*.csv --table results.csv``. It ends with a sanity check against the
simulator's truth. The exported files live in a temporary directory, removed at the end.
"""

from __future__ import annotations

import argparse
import csv
import tempfile
from pathlib import Path

import numpy as np

from design import simulate_named
from design.simulator import SensorModel
from estimation import IMU_CSV_COLUMNS, HingeAxisProblem, pair_imus, read_imu_csv
from estimation.geometry import axis_angle_deg

#: The app's names of the columns hingeaxis reads (it also writes a packet counter and Euler angles).
APP_NAMES = {
    "t": "SampleTimeFine",
    **{f"{kind}_{axis}": f"{kind.capitalize()}_{axis.upper()}" for kind in ("acc", "gyr") for axis in "xyz"},
}

#: IMU 2's clock runs this far ahead of IMU 1's (its stamp for an instant is this much larger), s.
CLOCK_OFFSET_S = 12.5


def write_app_export(path: Path, device: int, time_s, acc, gyr) -> Path:
    """One IMU's recording as an app exports it: preamble, extra columns, us and deg/s."""
    header = ["PacketCounter", "SampleTimeFine", "Euler_X", "Euler_Y", "Euler_Z"]
    header += [APP_NAMES[name] for name in IMU_CSV_COLUMNS[1:]]
    n = time_s.size
    table = np.column_stack([np.arange(n), 1e6 * time_s, np.zeros((n, 3)), acc, np.rad2deg(gyr)])
    lines = [f"DeviceTag:,{device}", "FirmwareVersion:,2.1.0", "FilterProfile:,General", ",".join(header)]
    lines += [",".join(map(repr, row)) for row in table.tolist()]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="write one row per recording to this CSV file")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="hingeaxis_") as temporary:
        rows = solve_exports(Path(temporary))
    if args.out:
        with open(args.out, "w", encoding="utf-8", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)


def solve_exports(directory: Path) -> list[dict]:
    """Export, read, pair and solve the three recordings; returns their rows."""
    recordings = {}
    for name, seed in (("sequential_tilted", 1), ("random_3d", 2), ("static_poses", 3)):
        sim = simulate_named(name, seed=seed, sensor=SensorModel.typical_mems())
        trial = sim.trial
        write_app_export(directory / f"{name}_thigh.csv", 1, trial.time_s, trial.acc1, trial.gyr1)
        write_app_export(
            directory / f"{name}_shank.csv", 2, trial.time_s + CLOCK_OFFSET_S, trial.acc2, trial.gyr2
        )
        recordings[name] = sim.truth

    problem = HingeAxisProblem()
    columns = ("j1 error", "j2 error", "j1 std", "j2 std")
    print(f"{'recording':<18} {'verdict':<10} " + " ".join(f"{c:>9}" for c in columns) + "  (deg)")
    rows = []
    for name, truth in recordings.items():
        thigh, shank = (
            read_imu_csv(
                directory / f"{name}_{part}.csv", column_map=APP_NAMES, time_unit="us", gyr_unit="deg/s"
            )
            for part in ("thigh", "shank")
        )
        estimate = problem.solve(pair_imus(thigh, shank, time_offset_s=CLOCK_OFFSET_S))
        row = {"recording": name, **estimate.to_row()}
        errors = (axis_angle_deg(estimate.j1, truth.j1), axis_angle_deg(estimate.j2, truth.j2))
        print(
            f"{name:<18} {row['identifiability']:<10} {errors[0]:>9.3f} {errors[1]:>9.3f} "
            f"{row['j1_std_deg']:>9.3f} {row['j2_std_deg']:>9.3f}"
        )
        # Sanity check: each recording is identified, with errors its reported stds cover.
        assert row["identifiability"] == "unique"
        assert errors[0] < 4.0 * row["j1_std_deg"] + 0.01 and errors[1] < 4.0 * row["j2_std_deg"] + 0.01
        rows.append(row)
    return rows


if __name__ == "__main__":
    main()
