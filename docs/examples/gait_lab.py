"""A gait-lab trial: two IMUs on their own clocks, a walk, the knee axis.

Run: ``python docs/examples/gait_lab.py [--out estimate.json]``. It

1. simulates what a gait lab records: a subject stands, walks for 150 s with a turn at the end of
   each walkway, and stands again (``design`` motion ``gait``), with IMUs strapped to the thigh and
   the shank on skin (soft-tissue artefact) and a knee that is not an exact hinge (its screw-home
   rotation, ``ApproximateHinge``);
2. writes each IMU as its own logger would: its own CSV file, its own clock started when it was
   switched on (the shank's 7.3 s after the thigh's) and running 150 ppm fast, rates in deg/s;
3. reads both files, searches the clock offset and drift between them
   (``estimation.find_clock_offset``): over every offset (walking repeats itself, and the search may
   say the offset is ambiguous), then over what the lab knows (the shank's logger went on within
   30 s after the thigh's); pairs them there (``pair_imus`` with the offset and drift found)
   and solves the trial (``estimation.identify``);
4. prints the search, the estimate, the verdict and the errors against the simulator's truth and,
   with ``--out``, writes the estimate as JSON. It ends with a sanity check.

The same from the command line: ``hingeaxis pair thigh.csv shank.csv --time-offset-s auto
--offset-range-s -30 0 --out knee.csv`` and ``hingeaxis solve knee.csv``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from design.joints import ApproximateHinge
from design.simulator import SensorModel, simulate_named
from estimation import IMU_CSV_COLUMNS, find_clock_offset, identify, pair_imus, read_imu_csv
from estimation.geometry import axis_angle_deg

#: The shank's logger was switched on this long after the thigh's, s.
SHANK_STARTED_S = 7.3

#: The shank logger's clock runs this much faster than the thigh's, ppm.
SHANK_DRIFT_PPM = 150.0

#: What the lab knows: the shank's logger went on within 30 s after the thigh's (IMU 2's stamps lag
#: IMU 1's by -30 .. 0 s).
KNOWN_RANGE_S = (-30.0, 0.0)


def write_logger(path: Path, clock_s: np.ndarray, acc: np.ndarray, gyr: np.ndarray) -> Path:
    """One logger's file: its own time stamps, specific force in m/s^2, rates in deg/s."""
    header = ",".join(f"{name} [deg/s]" if name.startswith("gyr") else name for name in IMU_CSV_COLUMNS)
    rows = np.column_stack([clock_s, acc, np.rad2deg(gyr)])
    path.write_text(header + "\n" + "\n".join(",".join(map(repr, r)) for r in rows.tolist()) + "\n")
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="write the estimate (AxisEstimate.to_dict) to this JSON file")
    args = parser.parse_args()
    sim = simulate_named(
        "gait",
        seed=6,
        duration_s=150.0,
        sensor=SensorModel.typical_mems(),
        mount="skin",
        joint=ApproximateHinge(),
    )
    trial, truth = sim.trial, sim.truth
    true_time = np.asarray(trial.time_s)
    with tempfile.TemporaryDirectory(prefix="hingeaxis_") as temporary:
        directory = Path(temporary)
        # The shank's logger starts later, so its first samples are missing, and stamps in its own clock.
        late = true_time >= SHANK_STARTED_S
        shank_clock = (true_time[late] - SHANK_STARTED_S) * (1.0 + 1e-6 * SHANK_DRIFT_PPM)
        write_logger(directory / "thigh.csv", true_time, trial.acc1, trial.gyr1)
        write_logger(directory / "shank.csv", shank_clock, trial.acc2[late], trial.gyr2[late])
        thigh, shank = read_imu_csv(directory / "thigh.csv"), read_imu_csv(directory / "shank.csv")
    # Walking repeats itself walkway after walkway, so over every offset the search may find two
    # that pair the gyroscopes alike, and says so. What the lab knows bounds it: the shank's logger
    # was switched on within half a minute after the thigh's.
    print("every offset:", find_clock_offset(thigh, shank).summary(), sep="\n")
    search = find_clock_offset(thigh, shank, offset_range_s=KNOWN_RANGE_S)
    print(f"\noffsets from {KNOWN_RANGE_S[0]:g} to {KNOWN_RANGE_S[1]:g} s:", search.summary(), sep="\n")
    # Paired at what the search found (pair_imus(..., time_offset_s="auto") would search again).
    trial = pair_imus(thigh, shank, time_offset_s=search.offset_s, clock_drift_ppm=search.drift_ppm)
    estimate = identify(trial)
    print()
    print(estimate.summary())
    errors = (axis_angle_deg(estimate.j1, truth.j1), axis_angle_deg(estimate.j2, truth.j2))
    pairing_right = np.sign(estimate.j1 @ truth.j1) == np.sign(estimate.j2 @ truth.j2)
    print()
    print(
        f"against the simulator's truth: j1 {errors[0]:.2f} deg, j2 {errors[1]:.2f} deg off "
        f"(reported stds {estimate.j1_std_deg:.2f} and {estimate.j2_std_deg:.2f} deg); sign pairing "
        f"{'right' if pairing_right else 'wrong'}"
    )
    if args.out:
        Path(args.out).write_text(json.dumps(estimate.to_dict(), indent=2) + "\n", encoding="utf-8")
    # Sanity check: the clocks are found and the axes as reported. The offset is to 30 ms: on skin the
    # drift is too little sharp to measure (drift_ppm 0), and the single offset found is that of the
    # overlap's middle, 12 ms from the start's (the estimator pairs the drift out in segments).
    assert search.found, search.reason
    assert abs(search.offset_s + SHANK_STARTED_S) < 0.03
    assert search.drift_ppm == 0.0 or abs(search.drift_ppm - SHANK_DRIFT_PPM) < 0.2 * SHANK_DRIFT_PPM
    assert pairing_right and errors[0] < 3.0 * estimate.j1_std_deg and errors[1] < 3.0 * estimate.j2_std_deg


if __name__ == "__main__":
    main()
