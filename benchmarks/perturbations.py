"""Robustness of hingeaxis to what real recordings go through: the development recordings, perturbed.

Run from the repository root::

    python benchmarks/perturbations.py                  # --data defaults to ../shared/realdata
    python benchmarks/perturbations.py --only glitches lag-3

Each recording in ``--data`` with a ``NAME.reference.json`` (as for ``benchmarks/real_data.py``) is
solved with default settings (``estimation.identify``) as recorded and after each perturbation, against
its reference (mapped into the perturbed frame where the perturbation changes it). Printed per
perturbation: RMS axis error over the recordings and both sensors (deg), RMS error over the reported
std, the verdicts (u/s/n), and what the estimator did about it (recordings with a clock offset
removed, with saturated values left out, with a left-handed frame named in the reasons). Every
perturbation is seeded (``--seed``), so two runs on the same code print the same numbers.

- ``glitches``: ten samples per signal replaced by +-10..30 (rad/s or m/s^2): data-link glitches.
- ``bias-0.02``, ``bias-0.05``: a constant gyroscope bias of that std per axis, rad/s (the recordings
  have no rest phase to remove it from).
- ``lag-1``, ``lag-3``, ``lag-12``, ``lag-40``: IMU 2's samples delayed by 1, 3, 12 or 40 samples
  (25 ms, 75 ms, 0.3 s or 1 s at 40 Hz).
- ``drop-3``: IMU 2 loses 3 samples half-way through (a radio link's dropped packets, merged by
  sample number): its second half lags by 3 samples.
- ``drift-0.2pct``: IMU 2's clock runs 0.2 % fast (linear interpolation), so its lag grows from 0 to
  0.13 s over a 66 s recording.
- ``held-2``: IMU 2's rows repeated in pairs (an IMU at 20 Hz in the 40 Hz file, each sample held
  for the next row).
- ``unmounted-10s``: IMU 2's first 10 s replaced by its motion of 25-35 s with white noise (the
  sensor handled before it was put on its segment).
- ``saturation``: both gyroscopes clipped at the 99th percentile of their rates (when that exceeds the
  smallest MEMS range; otherwise skipped).
- ``left-handed``: IMU 2's y axis flipped on both sensors (a left-handed frame).
- ``gyro-negated``: IMU 2's gyroscope counts rotation the other way round (its rates negated).
- ``gyro-y-flipped``: IMU 2's gyroscope y axis flipped, its accelerometer's not (axes that disagree: the
  estimate cannot be right, and should say why).
- ``gyro-exchanged``: the gyroscope columns of the two IMUs exchanged (a column map that mixes the
  IMUs: the estimate cannot be right, and should say why).
- ``rotated``: each IMU's frame rotated at random (the axes rotate with it).
- ``swapped``: the two IMUs exchanged (so are the axes).
- ``reversed``: the recording played backwards (rates negated).
- ``scale-5pct``: IMU 2's gyroscope reads 5 % high.
- ``lag-0.5``, ``lag-1.5``, ``lag-2.5``: IMU 2 delayed by a fraction of a sample more than whole
  samples (12.5, 37.5 and 62.5 ms at 40 Hz; band-limited interpolation,
  :func:`estimation.fractional_delay.delayed_columns`), both IMUs' first and last 16 rows left out
  (where the interpolation extrapolates).
- ``slip-10deg``: IMU 2 turned on its segment by 10 deg about a random axis after 43 % of the
  recording (a strap that slipped); the reference is IMU 2's axis after the slip (the longer part).

Exit status 0 unless an argument is wrong. A missing data directory is reported and skipped.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import pathlib
import sys
import time
import warnings

import numpy as np
from scipy.spatial.transform import Rotation

ROOT = pathlib.Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT.parent / "shared" / "realdata"

# The checkout's packages come first: an installed copy of another checkout must not be benchmarked.
sys.path.insert(0, str(ROOT))
from estimation import HingeAxisWarning, identify, read_trial  # noqa: E402
from estimation.fractional_delay import delayed_columns  # noqa: E402
from estimation.geometry import axis_angle_deg, random_rotation  # noqa: E402

FLIP_Y = np.diag([1.0, -1.0, 1.0])
#: Rows left out at each end of a trial delayed by a fraction of a sample.
FRACTIONAL_CROP_ROWS = 16
#: The smallest MEMS gyroscope range (125 deg/s); clipping below it is not a saturation a sensor shows.
SMALLEST_RANGE_RAD_S = math.radians(125.0)


def _glitches(signals, rng):
    out = {}
    for name, x in signals.items():
        y = np.array(x)
        rows = rng.choice(y.shape[0], 10, replace=False)
        y[rows, rng.integers(0, 3, 10)] = rng.choice([-1.0, 1.0], 10) * rng.uniform(10.0, 30.0, 10)
        out[name] = y
    return out


def perturb(name: str, trial, j1: np.ndarray, j2: np.ndarray, rng: np.random.Generator):
    """The perturbed trial and the reference axes in its frames; None when it does not apply."""
    signals = {"acc1": trial.acc1, "gyr1": trial.gyr1, "acc2": trial.acc2, "gyr2": trial.gyr2}
    if name == "none":
        return trial, j1, j2
    if name == "glitches":
        return trial.replace(**_glitches(signals, rng)), j1, j2
    if name.startswith("bias-"):
        std = float(name.split("-")[1])
        return (
            trial.replace(gyr1=trial.gyr1 + rng.normal(0, std, 3), gyr2=trial.gyr2 + rng.normal(0, std, 3)),
            j1,
            j2,
        )
    if name.startswith("lag-") and "." in name:
        lag = float(name.split("-")[1])
        delayed = trial.replace(gyr2=delayed_columns(trial.gyr2, lag), acc2=delayed_columns(trial.acc2, lag))
        return delayed.segment(FRACTIONAL_CROP_ROWS, trial.n_samples - FRACTIONAL_CROP_ROWS), j1, j2
    if name.startswith("lag-"):
        lag = int(name.split("-")[1])
        return (
            trial.replace(gyr2=np.roll(trial.gyr2, lag, axis=0), acc2=np.roll(trial.acc2, lag, axis=0)),
            j1,
            j2,
        )
    if name == "drop-3":
        half, lost = trial.n_samples // 2, 3
        kept = np.r_[
            np.arange(half), np.arange(half + lost, trial.n_samples), np.full(lost, trial.n_samples - 1)
        ]
        return trial.replace(gyr2=trial.gyr2[kept], acc2=trial.acc2[kept]), j1, j2
    if name == "drift-0.2pct":
        t = np.arange(trial.n_samples, dtype=float)
        late = np.minimum(t * 1.002, t[-1])
        resampled = {
            key: np.stack([np.interp(late, t, x[:, k]) for k in range(3)], axis=1)
            for key, x in (("gyr2", trial.gyr2), ("acc2", trial.acc2))
        }
        return trial.replace(**resampled), j1, j2
    if name == "held-2":
        rows = (np.arange(trial.n_samples) // 2) * 2
        return trial.replace(gyr2=trial.gyr2[rows], acc2=trial.acc2[rows]), j1, j2
    if name == "unmounted-10s":
        rows = int(round(10.0 * trial.sampling_rate_hz))
        other = slice(
            int(round(25.0 * trial.sampling_rate_hz)), int(round(25.0 * trial.sampling_rate_hz)) + rows
        )
        gyr2, acc2 = trial.gyr2.copy(), trial.acc2.copy()
        # With white noise of a MEMS sensor's size, so that no value repeats (it would pass for saturation).
        gyr2[:rows] = trial.gyr2[other] + rng.normal(0.0, 0.005, (rows, 3))
        acc2[:rows] = trial.acc2[other] + rng.normal(0.0, 0.03, (rows, 3))
        return trial.replace(gyr2=gyr2, acc2=acc2), j1, j2
    if name == "saturation":
        limit = float(np.percentile(np.abs(np.concatenate([trial.gyr1, trial.gyr2])), 99))
        if limit < SMALLEST_RANGE_RAD_S:
            return None
        return (
            trial.replace(gyr1=np.clip(trial.gyr1, -limit, limit), gyr2=np.clip(trial.gyr2, -limit, limit)),
            j1,
            j2,
        )
    if name == "left-handed":
        return trial.replace(gyr2=trial.gyr2 @ FLIP_Y, acc2=trial.acc2 @ FLIP_Y), j1, FLIP_Y @ j2
    if name == "gyro-negated":
        return trial.replace(gyr2=-trial.gyr2), j1, j2
    if name == "gyro-y-flipped":
        return trial.replace(gyr2=trial.gyr2 @ FLIP_Y), j1, j2
    if name == "gyro-exchanged":
        return trial.replace(gyr1=trial.gyr2, gyr2=trial.gyr1), j1, j2
    if name == "rotated":
        r1, r2 = random_rotation(rng), random_rotation(rng)
        moved = trial.replace(
            acc1=trial.acc1 @ r1.T, gyr1=trial.gyr1 @ r1.T, acc2=trial.acc2 @ r2.T, gyr2=trial.gyr2 @ r2.T
        )
        return moved, r1 @ j1, r2 @ j2
    if name == "swapped":
        return trial.swapped(), j2, j1
    if name == "reversed":
        return (
            trial.replace(
                acc1=trial.acc1[::-1], gyr1=-trial.gyr1[::-1], acc2=trial.acc2[::-1], gyr2=-trial.gyr2[::-1]
            ),
            j1,
            j2,
        )
    if name == "scale-5pct":
        return trial.replace(gyr2=1.05 * trial.gyr2), j1, j2
    if name == "slip-10deg":
        turn = rng.normal(size=3)
        rot = Rotation.from_rotvec(math.radians(10.0) * turn / np.linalg.norm(turn)).as_matrix()
        row = int(0.43 * trial.n_samples)
        gyr2, acc2 = trial.gyr2.copy(), trial.acc2.copy()
        gyr2[row:], acc2[row:] = trial.gyr2[row:] @ rot.T, trial.acc2[row:] @ rot.T
        return trial.replace(gyr2=gyr2, acc2=acc2), j1, rot @ j2
    raise ValueError(name)


PERTURBATIONS = (
    "none", "glitches", "bias-0.02", "bias-0.05", "lag-1", "lag-3", "lag-12", "lag-40", "drop-3",
    "drift-0.2pct", "held-2", "unmounted-10s", "saturation", "left-handed",
    "gyro-negated", "gyro-y-flipped", "gyro-exchanged", "rotated", "swapped", "reversed", "scale-5pct",
    "slip-10deg", "lag-0.5", "lag-1.5", "lag-2.5",
)  # fmt: skip


#: One line of the table.
ROW = "{:<14} {:>2} {:>9} {:>6} {:>7} {:>7} {:>7} {:>9} {:>11} {:>9} {:>7} {:>5}"


def rms(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values**2))) if values.size else math.nan


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--data", type=pathlib.Path, default=DEFAULT_DATA, help=f"recordings (default {DEFAULT_DATA})"
    )
    parser.add_argument("--only", nargs="+", choices=PERTURBATIONS, help="these perturbations only")
    parser.add_argument("--seed", type=int, default=0, help="seed of the perturbations (default 0)")
    args = parser.parse_args(argv)
    logging.getLogger("estimation").setLevel(logging.ERROR)
    warnings.simplefilter("ignore", HingeAxisWarning)
    if not args.data.is_dir():
        print(f"data directory {args.data} does not exist: nothing to do (pass --data DIR)")
        return 0
    files = [
        (csv, json.loads(csv.with_name(csv.stem + ".reference.json").read_text(encoding="utf-8")))
        for csv in sorted(args.data.glob("*.csv"))
        if csv.with_name(csv.stem + ".reference.json").is_file()
    ]
    trials = [
        (read_trial(csv), np.asarray(ref["j1"], float), np.asarray(ref["j2"], float)) for csv, ref in files
    ]
    print(f"hingeaxis perturbation benchmark: {len(trials)} recordings in {args.data}, seed {args.seed}")
    print("RMS error over the recordings and both sensors (deg); err/std = RMS of error over reported std;")
    print("shifted / saturated / handedness / axes diff: recordings where the estimator removed a clock")
    print("offset, left out saturated values, named a left-handed frame or reversed rates, or named")
    print("gyroscope axes that disagree with the accelerometer's (or the IMUs' gyroscope columns exchanged);")
    print("moved: recordings where it found an IMU that moved on its segment and fitted the longer part.")
    columns = (
        "perturbation",
        "n",
        "RMS error",
        "max",
        "err/std",
        "u/s/n",
        "shifted",
        "saturated",
        "handedness",
        "axes diff",
        "moved",
        "s",
    )
    print(ROW.format(*columns))
    started = time.perf_counter()
    for name in args.only or PERTURBATIONS:
        index = PERTURBATIONS.index(name)  # the seed of a row does not depend on which rows run
        errors, z, verdicts = [], [], []
        shifted = saturated = left = mismatched = remounted = 0
        clock = time.perf_counter()
        for number, (trial, j1, j2) in enumerate(trials):
            rng = np.random.default_rng([args.seed, index, number])
            case = perturb(name, trial, j1, j2, rng)
            if case is None:
                continue
            moved, k1, k2 = case
            est = identify(moved)
            e = [axis_angle_deg(est.j1, k1), axis_angle_deg(est.j2, k2)]
            errors += e
            verdicts.append(est.identifiability)
            if est.j1_std_deg is not None:
                z += [e[0] / est.j1_std_deg, e[1] / est.j2_std_deg]
            shifted += est.time_offset_s is not None or est.time_offset_segments is not None
            remounted += est.mount_shift is not None
            saturated += any("range limit" in r for r in est.reasons)
            left += any("turns against the rates" in r for r in est.reasons)
            mismatched += any(
                ("accelerometer axes of IMU" in r and "disagree" in r) or "columns look exchanged" in r
                for r in est.reasons
            )
        counts = "/".join(str(verdicts.count(v)) for v in ("unique", "up_to_sign", "not_identifiable"))
        worst = max(errors, default=math.nan)
        numbers = (f"{rms(errors):.2f}", f"{worst:.2f}", f"{rms(z):.2f}")
        seconds = f"{time.perf_counter() - clock:.1f}"
        print(
            ROW.format(
                name,
                len(verdicts),
                *numbers,
                counts,
                shifted,
                saturated,
                left,
                mismatched,
                remounted,
                seconds,
            ),
            flush=True,
        )
    print(f"\ntotal time {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
