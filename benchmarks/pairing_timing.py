"""Timing of the clock-offset search between two IMUs recorded apart (``estimation.find_clock_offset``).

Run from the repository root::

    python benchmarks/pairing_timing.py

For ``random_3d`` recordings of 1,000 to 256,000 samples at 100 Hz (each motion as long as the
samples allow, 10 % rest each side, ``typical_mems`` sensors), IMU 2's clock 123.4 s behind and
200 ppm fast: the median time of the search over every offset that leaves half the recording
overlapping, next to one estimator solve of the same trial on one clock in the same process (the
baseline), with the offset's and the drift's errors. One line per N.
"""

from __future__ import annotations

import os

from timing_support import median_ms, timing_arguments

#: Samples per recording.
SIZES = (1_000, 4_000, 16_000, 64_000, 256_000)

#: IMU 2's clock: this far behind IMU 1's at the start, s, and this much faster, ppm.
CLOCK_S, DRIFT_PPM = -123.4, 200.0


def main() -> None:
    args = timing_arguments(__doc__.splitlines()[0], repeats=3)

    import numpy as np

    from design.simulator import SensorModel, simulate_named
    from estimation import HingeAxisProblem, ImuRecording, find_clock_offset

    print(f"pairing timing: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    print(
        f"{'N':>8} {'search ms':>10} {'solve ms':>9} {'ratio':>6} {'offset error ms':>16} {'drift ppm':>10}"
    )
    problem = HingeAxisProblem()
    for n in SIZES:
        rest = 0.1 * (n - 1) / 100.0
        sim = simulate_named(
            "random_3d",
            seed=2,
            sensor=SensorModel.typical_mems(),
            duration_s=0.8 * (n - 1) / 100.0,
            rest_s=rest,
        )
        trial = sim.trial
        time = np.asarray(trial.time_s)
        scale = 1.0 + 1e-6 * DRIFT_PPM
        imu1 = ImuRecording(acc=trial.acc1, gyr=trial.gyr1, sampling_rate_hz=100.0, time_s=time)
        imu2 = ImuRecording(
            acc=trial.acc2, gyr=trial.gyr2, sampling_rate_hz=100.0 * scale, time_s=time * scale + CLOCK_S
        )
        found = find_clock_offset(imu1, imu2)
        search_ms = median_ms(lambda a=imu1, b=imu2: find_clock_offset(a, b), args.repeats)
        solve_ms = median_ms(lambda t=trial: problem.solve(t.replace()), args.repeats)
        error_ms = 1e3 * (found.offset_s - CLOCK_S)
        print(
            f"{n:>8} {search_ms:>10.0f} {solve_ms:>9.0f} {search_ms / solve_ms:>6.1f} {error_ms:>16.2f} "
            f"{found.drift_ppm:>10.1f}{'' if found.found else '  (not found: ' + found.reason[:40] + ')'}"
        )


if __name__ == "__main__":
    main()
