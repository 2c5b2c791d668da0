"""Benchmark hingeaxis and qmt on real recordings and on the simulator's mount presets.

Run from the repository root::

    python benchmarks/real_data.py                       # --data defaults to ../shared/realdata
    python benchmarks/real_data.py --data DIR --seeds 5
    python benchmarks/real_data.py --no-presets          # real recordings only
    python benchmarks/real_data.py --windows-s 15        # short windows of 15 s only

Part 1, real recordings: every ``NAME.csv`` in ``--data`` that has a ``NAME.reference.json`` (keys
``j1``, ``j2``: unit axes in each IMU's frame, same physical direction; ``tolerance_deg``: how far the
reference can be trusted). hingeaxis runs with DEFAULT settings (``estimation.read_trial``,
``estimation.identify``; no per-file tuning); qmt (``qmt.jointAxisEstHingeOlsson``, defaults) gets the
same gyroscopes with the rest-phase bias removed when a rest phase is detected
(``estimation.preprocessing.estimate_gyro_bias``, as ``benchmarks/run.py`` does). Printed per file:
sign-agnostic axis error per sensor (deg), the tolerance, pass/fail (both errors within it),
hingeaxis' verdict, each of its errors over its reported std (err/std; the reference's own error is
in the numerator too) and the wall time of each method. A missing directory is reported and skipped.

Part 2, simulator presets: ``rigid``, ``foam`` and ``skin`` mounts (``design.mounting``) on a few
motions and seeds, with ``SensorModel.typical_mems()`` errors, against the simulator's truth (the
nominal mount); tolerances 3 deg (rigid) and 6 deg (foam, skin), as for the real references. Then
``knee``: rigid mounts on a knee-like joint (``design.joints.ApproximateHinge``, 10 deg of axial
rotation per radian of flexion) on ``KNEE_MOTIONS``, against the best-fit hinge, tolerance 3 deg.

Part 3, short windows of the real recordings: each recording cut into windows of ``--windows-s``
seconds (default 10, 15 and 30) every half window, each solved on its own with default settings
against the same reference. Calibration trials are often this short, and a short trial on a soft
mount is where the reported std is most at risk (the mount's deflection averages out less); the
windows measure it on real mounts, not only on the simulator's. Printed per window length and mount
(rigid or foam, by the reference's tolerance, 3 or 6 deg): windows, verdicts, RMS error, RMS
error/std and the axes beyond 3 std.

Exit status 0 unless an argument is wrong. qmt is optional: without it its columns are skipped.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.metadata
import json
import logging
import math
import os
import pathlib
import platform
import statistics
import sys
import time
import warnings

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
ROOT = pathlib.Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT.parent / "shared" / "realdata"


def pin_blas_threads(argv: list[str]) -> None:
    """Apply ``--blas-threads`` (default 1; 0 leaves the environment) before NumPy is imported."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--blas-threads", type=int, default=1)
    known, _ = pre.parse_known_args(argv)
    if known.blas_threads > 0:
        for variable in BLAS_THREAD_VARIABLES:
            os.environ[variable] = str(known.blas_threads)


if __name__ == "__main__":
    pin_blas_threads(sys.argv[1:])

import numpy as np  # noqa: E402  (after the BLAS thread pinning)

# The checkout's packages come first: an installed copy of another checkout must not be benchmarked.
sys.path.insert(0, str(ROOT))
import estimation  # noqa: E402, F401
from design.joints import ApproximateHinge  # noqa: E402
from design.motions import MOTIONS  # noqa: E402
from design.simulator import SensorModel, simulate_named  # noqa: E402
from estimation import HingeAxisWarning, identify, read_trial  # noqa: E402
from estimation.geometry import axis_angle_deg  # noqa: E402
from estimation.preprocessing import estimate_gyro_bias  # noqa: E402

try:
    import qmt
except ImportError:
    qmt = None

#: Simulator part: presets with their tolerance (deg), motions and default seeds.
PRESETS = (("rigid", 3.0), ("foam", 6.0), ("skin", 6.0))
#: The motions of part 2: calibration motions, and a walk (`gait`, 60 s), the motion a gait lab records.
PRESET_MOTIONS = ("sequential_tilted", "random_3d", "static_poses", "fast", "gait")

#: The knee row of part 2: rigid mounts on a knee-like joint (axial rotation and ab/adduction coupled
#: to flexion, deg per rad), truth = the best-fit hinge, on the planar motions a knee is calibrated
#: with and two rich ones.
KNEE = ApproximateHinge(axial_deg_per_rad=10.0, abduction_deg_per_rad=1.0)
KNEE_MOTIONS = ("vertical_plane", "horizontal_plane_sequential", "sequential_tilted", "random_3d")
KNEE_TOLERANCE_DEG = 3.0
DEFAULT_SEEDS = 3
#: Window lengths of part 3, s: calibration trials of people are often 10-30 s long.
WINDOWS_S = (10.0, 15.0, 30.0)


@dataclasses.dataclass
class Outcome:
    """One method on one trial: errors per sensor (deg), wall time (s), verdict, reported stds (deg)."""

    err1: float
    err2: float
    seconds: float
    verdict: str = ""
    std1: float | None = None
    std2: float | None = None

    def passed(self, tolerance_deg: float) -> bool:
        return self.err1 <= tolerance_deg and self.err2 <= tolerance_deg

    @property
    def z(self) -> list[float]:
        """Each error over its reported std (empty without stds)."""
        if self.std1 is None or self.std2 is None:
            return []
        return [self.err1 / self.std1, self.err2 / self.std2]


def progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def qmt_version() -> str:
    try:
        return importlib.metadata.version("qmt")
    except importlib.metadata.PackageNotFoundError:
        return getattr(qmt, "__version__", "?")


def run_hingeaxis(trial, j1_ref: np.ndarray, j2_ref: np.ndarray) -> Outcome:
    started = time.perf_counter()
    est = identify(trial)
    elapsed = time.perf_counter() - started
    return Outcome(
        axis_angle_deg(est.j1, j1_ref),
        axis_angle_deg(est.j2, j2_ref),
        elapsed,
        est.identifiability,
        est.j1_std_deg,
        est.j2_std_deg,
    )


def run_qmt(trial, j1_ref: np.ndarray, j2_ref: np.ndarray) -> Outcome | None:
    """qmt with the rest-phase gyroscope bias removed (if a rest phase exists); not timed: the removal."""
    if qmt is None:
        return None
    gyr1, gyr2 = trial.gyr1, trial.gyr2
    bias1, bias2, _ = estimate_gyro_bias(trial)
    if bias1 is not None:
        gyr1, gyr2 = gyr1 - bias1, gyr2 - bias2
    started = time.perf_counter()
    out = qmt.jointAxisEstHingeOlsson(trial.acc1, trial.acc2, gyr1, gyr2, estSettings={"quiet": True})
    elapsed = time.perf_counter() - started
    j1, j2 = np.ravel(out[0]), np.ravel(out[1])  # two (3, 1) arrays
    return Outcome(axis_angle_deg(j1, j1_ref), axis_angle_deg(j2, j2_ref), elapsed)


def mark(ok: bool) -> str:
    return "pass" if ok else "FAIL"


def rms(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values**2))) if values.size else math.nan


# ---------------------------------------------------------------------- part 1
def recordings(data: pathlib.Path) -> list[tuple[pathlib.Path, dict]]:
    found = []
    for csv in sorted(data.glob("*.csv")):
        ref = csv.with_name(csv.stem + ".reference.json")
        if ref.is_file():
            found.append((csv, json.loads(ref.read_text(encoding="utf-8"))))
    return found


def section_real(data: pathlib.Path) -> None:
    print(f"\n== 1. Real recordings in {data} ==")
    if not data.is_dir():
        print(f"data directory {data} does not exist: skipping the real recordings (pass --data DIR)")
        return
    files = recordings(data)
    if not files:
        print(f"no NAME.csv with NAME.reference.json in {data}: nothing to do")
        return
    print(
        "axis error per sensor j1/j2 in deg (sign-agnostic) against the reference; pass = both within the "
        "reference's tolerance;\nhingeaxis: read_trial + identify, default settings; qmt: "
        "jointAxisEstHingeOlsson defaults, gyroscopes bias-corrected from rest phases if any."
    )
    header = f"{'recording':<36} {'N':>5} {'Hz':>5} {'tol':>4} | "
    header += f"{'hingeaxis j1/j2':>15} {'':>4} {'verdict':<16} {'err/std':>11} {'ms':>6}"
    if qmt is not None:
        header += f" | {'qmt j1/j2':>13} {'':>4} {'ms':>6}"
    print(header)
    ha_pass = q_pass = 0
    ha_z: list[float] = []
    ha_err: list[float] = []
    q_err: list[float] = []
    for csv, ref in files:
        progress(f"[1] {csv.name}")
        trial = read_trial(csv)
        j1_ref, j2_ref = np.asarray(ref["j1"], float), np.asarray(ref["j2"], float)
        tol = float(ref["tolerance_deg"])
        ha = run_hingeaxis(trial, j1_ref, j2_ref)
        ha_pass += ha.passed(tol)
        ha_err += [ha.err1, ha.err2]
        ha_z += ha.z
        z_text = "/".join(f"{z:.1f}" for z in ha.z) or "n/a"
        line = (
            f"{csv.stem:<36} {trial.n_samples:>5} {trial.sampling_rate_hz:>5g} {tol:>4g} | "
            f"{ha.err1:>7.2f}/{ha.err2:<7.2f} {mark(ha.passed(tol)):>4} {ha.verdict:<16} "
            f"{z_text:>11} {1e3 * ha.seconds:>6.0f}"
        )
        q = run_qmt(trial, j1_ref, j2_ref)
        if q is not None:
            q_pass += q.passed(tol)
            q_err += [q.err1, q.err2]
            line += f" | {q.err1:>6.2f}/{q.err2:<6.2f} {mark(q.passed(tol)):>4} {1e3 * q.seconds:>6.0f}"
        print(line, flush=True)
    text = f"within tolerance: hingeaxis {ha_pass}/{len(files)}"
    text += f" (RMS error {rms(ha_err):.2f} deg; RMS error/std {rms(ha_z):.2f})"
    if qmt is not None:
        text += f", qmt {q_pass}/{len(files)} (RMS error {rms(q_err):.2f} deg)"
    print(text)


# ---------------------------------------------------------------------- part 3
def section_windows(data: pathlib.Path, windows_s: list[float]) -> None:
    print(f"\n== 3. Short windows of the real recordings in {data}, every half window ==")
    files = recordings(data) if data.is_dir() else []
    if not files:
        print(f"no NAME.csv with NAME.reference.json in {data}: skipping the windows")
        return
    print(
        "each window solved on its own (read_trial, Trial.segment, identify; default settings) against "
        "the recording's reference;\nerr/std = RMS of each axis error over its reported std; > 3 std: "
        "axes (two per window) beyond 3 reported std."
    )
    print(
        f"{'window s':>8} {'mount':<6} {'windows':>7} {'u/s/n':>8} {'RMS error deg':>13} "
        f"{'err/std':>7} {'> 3 std':>8} {'ms':>5}"
    )
    trials = [(read_trial(csv), ref) for csv, ref in files]
    for window_s in windows_s:
        outcomes: dict[str, list[Outcome]] = {"rigid": [], "foam": []}
        for trial, ref in trials:
            mount = "rigid" if float(ref["tolerance_deg"]) <= 3.0 else "foam"
            size = int(round(window_s * trial.sampling_rate_hz))
            hop = max(size // 2, 1)
            j1_ref, j2_ref = np.asarray(ref["j1"], float), np.asarray(ref["j2"], float)
            for start in range(0, trial.n_samples - size + 1, hop):
                progress(f"[3] {window_s:g} s window at sample {start}")
                outcomes[mount].append(run_hingeaxis(trial.segment(start, start + size), j1_ref, j2_ref))
        for mount, found in outcomes.items():
            if not found:
                continue
            z = [v for o in found for v in o.z]
            verdicts = "/".join(
                str(sum(o.verdict == v for o in found)) for v in ("unique", "up_to_sign", "not_identifiable")
            )
            errors = [e for o in found for e in (o.err1, o.err2)]
            beyond = f"{sum(v > 3.0 for v in z)}/{len(z)}"
            ms = 1e3 * statistics.median(o.seconds for o in found)
            print(
                f"{window_s:>8g} {mount:<6} {len(found):>7} {verdicts:>8} {rms(errors):>13.2f} "
                f"{rms(z):>7.2f} {beyond:>8} {ms:>5.0f}",
                flush=True,
            )


# ---------------------------------------------------------------------- part 2
def section_presets(seeds: list[int], motions: tuple[str, ...]) -> None:
    print(
        f"\n== 2. Simulator presets: SensorModel.typical_mems(), seeds {seeds[0]}..{seeds[-1]}, "
        "truth = nominal mount =="
    )
    print(
        "RMS and max over seeds of the axis error (deg, both sensors); pass = both errors within tol; "
        "verdicts u/s/n = unique/up_to_sign/not_identifiable; err/std = RMS of each error over its "
        "reported std; ms = median."
    )
    header = f"{'preset':<6} {'motion':<27} {'tol':>4} | "
    header += f"{'hingeaxis rms/max':>17} {'pass':>5} {'u/s/n':<7} {'err/std':>7} {'ms':>5}"
    if qmt is not None:
        header += f" | {'qmt rms/max':>13} {'pass':>5} {'ms':>5}"
    print(header)
    cases = [(preset, tol, preset, None, motions) for preset, tol in PRESETS]
    cases.append(("knee", KNEE_TOLERANCE_DEG, "rigid", KNEE, KNEE_MOTIONS))
    for preset, tol, mount, joint, names in cases:
        pooled_ha: list[float] = []
        pooled_z: list[float] = []
        pooled_q: list[float] = []
        for name in names:
            ha_runs, q_runs = [], []
            for seed in seeds:
                progress(f"[2] {preset} {name} seed {seed}")
                sim = simulate_named(
                    name, seed=seed, sensor=SensorModel.typical_mems(), mount=mount, joint=joint
                )
                ha_runs.append(run_hingeaxis(sim.trial, sim.truth.j1, sim.truth.j2))
                q = run_qmt(sim.trial, sim.truth.j1, sim.truth.j2)
                if q is not None:
                    q_runs.append(q)
            errs = [e for r in ha_runs for e in (r.err1, r.err2)]
            z = [v for r in ha_runs for v in r.z]
            pooled_ha += errs
            pooled_z += z
            verdicts = [r.verdict for r in ha_runs]
            counts = "/".join(str(verdicts.count(v)) for v in ("unique", "up_to_sign", "not_identifiable"))
            line = (
                f"{preset:<6} {name:<27} {tol:>4g} | {rms(errs):>8.2f}/{max(errs):<8.2f} "
                f"{sum(r.passed(tol) for r in ha_runs):>2}/{len(ha_runs):<2} {counts:<7} {rms(z):>7.2f} "
                f"{1e3 * statistics.median(r.seconds for r in ha_runs):>5.0f}"
            )
            if q_runs:
                q_errs = [e for r in q_runs for e in (r.err1, r.err2)]
                pooled_q += q_errs
                line += (
                    f" | {rms(q_errs):>6.2f}/{max(q_errs):<6.2f} {sum(r.passed(tol) for r in q_runs):>2}/"
                    f"{len(q_runs):<2} {1e3 * statistics.median(r.seconds for r in q_runs):>5.0f}"
                )
            print(line, flush=True)
        text = f"{preset}: pooled RMS hingeaxis {rms(pooled_ha):.2f} deg (RMS error/std {rms(pooled_z):.2f})"
        if pooled_q:
            text += f", qmt {rms(pooled_q):.2f} deg"
        print(text)


# ---------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--data",
        type=pathlib.Path,
        default=DEFAULT_DATA,
        help=f"directory with NAME.csv + NAME.reference.json (default {DEFAULT_DATA})",
    )
    parser.add_argument(
        "--seeds", type=int, default=DEFAULT_SEEDS, help="seeds per preset and motion (default 3)"
    )
    parser.add_argument(
        "--motions",
        nargs="+",
        default=list(PRESET_MOTIONS),
        help=f"motions of the preset part (default {' '.join(PRESET_MOTIONS)})",
    )
    parser.add_argument("--no-presets", action="store_true", help="skip the simulator part")
    parser.add_argument(
        "--windows-s",
        type=float,
        nargs="*",
        default=list(WINDOWS_S),
        help="window lengths of part 3, s (default 10 15 30; none: skip it)",
    )
    parser.add_argument("--verbose", action="store_true", help="show the estimator's warnings")
    parser.add_argument(
        "--blas-threads", type=int, default=1, help="BLAS threads (default 1; 0 leaves the environment)"
    )
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error("--seeds must be >= 1")
    if any(not (math.isfinite(w) and w > 0) for w in args.windows_s):
        parser.error("--windows-s must be positive lengths in seconds")
    unknown = [m for m in args.motions if m not in MOTIONS]
    if unknown:
        parser.error(f"unknown motion(s) {', '.join(unknown)}; valid: {', '.join(MOTIONS)}")
    if not args.verbose:
        logging.getLogger("estimation").setLevel(logging.ERROR)
        warnings.simplefilter("ignore", HingeAxisWarning)
    started = time.perf_counter()
    threads = {os.environ.get(v) for v in BLAS_THREAD_VARIABLES}
    print(
        f"hingeaxis real-data benchmark: Python {platform.python_version()}, numpy {np.__version__}, "
        f"{platform.machine()}, {os.cpu_count()} CPUs; BLAS threads "
        f"{threads.pop() if len(threads) == 1 and None not in threads else 'library default'}; "
        + (f"qmt {qmt_version()}" if qmt is not None else "qmt not installed, its columns are skipped")
    )
    section_real(args.data)
    if not args.no_presets:
        section_presets(list(range(args.seeds)), tuple(args.motions))
    if args.windows_s:
        section_windows(args.data, args.windows_s)
    print(f"\ntotal time {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
