"""Benchmark hingeaxis against qmt's Olsson hinge-axis estimator: accuracy, speed, scaling, CRLB.

Run from the repository root::

    python benchmarks/run.py              # full run (a few minutes on 2 cores)
    python benchmarks/run.py --quick      # smoke run (under 2 minutes)
    python benchmarks/run.py --seeds 10   # more seeds per motion in section 1

Sections (see benchmarks/README.md):

1. Accuracy per motion with realistic sensor errors (``SensorModel.typical_mems()``: noise, gyroscope
   and accelerometer biases, 10 s rest before and after, default lever arms): RMS axis error per
   sensor over seeds, sign pairing, verdicts, median time per solve, RMS ratio hingeaxis / qmt.
2. Time per solve versus the number of samples N (random_3d at 100 Hz).
3. Monte Carlo accuracy versus the Cramer-Rao bound the estimator reports (noise only, zero lever arms).
4. One line comparing the measurements with the targets.
5. Gyroscope bias without clean rest phases (a sequential motion without rest, random motion with a
   drifting bias, random motion without rest): errors, reported std and their ratio, against qmt.

qmt (``pip install '.[benchmarks]'``) is only called, never copied. It removes no gyroscope bias, so
it is run twice in section 1: on the raw trial ("qmt raw") and on gyroscopes from which the same
rest-phase bias estimate hingeaxis uses has been subtracted ("qmt"; the fair comparison, used for the
ratios). The bias subtraction is not counted in qmt's time; hingeaxis' time includes its own
preprocessing. Both methods are timed with ``time.perf_counter`` in the same process, interleaved.

BLAS is pinned to one thread by default (``--blas-threads 1``, set through ``OPENBLAS_NUM_THREADS``,
``OMP_NUM_THREADS`` and ``MKL_NUM_THREADS`` before NumPy is imported): on a shared 2-core machine a
2-thread BLAS slows both methods 2-4x as soon as another process runs. ``--blas-threads 0`` leaves the
environment as it is.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import importlib.metadata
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


def pin_blas_threads(argv: list[str]) -> int:
    """Apply ``--blas-threads`` (default 1; 0 = leave the environment) before NumPy is imported."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--blas-threads", type=int, default=1)
    known, _ = pre.parse_known_args(argv)
    if known.blas_threads > 0:
        for variable in BLAS_THREAD_VARIABLES:
            os.environ[variable] = str(known.blas_threads)
    return known.blas_threads


if __name__ == "__main__":
    pin_blas_threads(sys.argv[1:])

import numpy as np  # noqa: E402  (after the BLAS thread pinning)

try:
    import estimation
except ImportError:  # running from a checkout that is not installed
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

    import estimation

from design.motions import make_motion  # noqa: E402
from design.simulator import Mounting, SensorModel, simulate, simulate_named  # noqa: E402
from estimation import NOT_IDENTIFIABLE, UNIQUE, UP_TO_SIGN, HingeAxisProblem, HingeAxisWarning, Trial  # noqa: E402
from estimation.geometry import axis_angle_deg, random_rotation  # noqa: E402
from estimation.preprocessing import estimate_gyro_bias  # noqa: E402

try:
    import qmt
except ImportError:
    qmt = None


def qmt_version() -> str:
    try:
        return importlib.metadata.version("qmt")
    except importlib.metadata.PackageNotFoundError:
        return getattr(qmt, "__version__", "?")


#: The paper's motions, then the generic and the fast one, with the verdict the theory predicts.
MOTIONS = (
    ("fixed", NOT_IDENTIFIABLE),
    ("vertical_plane", UP_TO_SIGN),
    ("horizontal_plane_sequential", UNIQUE),
    ("sequential_tilted", UNIQUE),
    ("static_poses", UNIQUE),
    ("random_3d", UNIQUE),
    ("fast", UNIQUE),
)

SIZES = (1_000, 4_000, 16_000, 64_000)
SAMPLING_RATE_HZ = 100.0

#: Seed offsets per section, so that the sections never share a trial.
SEED_TIMING = 1_000
SEED_CRLB = 2_000

VERDICT_LETTER = {UNIQUE: "u", UP_TO_SIGN: "s", NOT_IDENTIFIABLE: "n"}

#: An error above this many reported standard deviations is listed as a case for the lead.
MAX_SIGMA = 5.0


def source_fingerprint() -> str:
    """Short hash of the estimation/ and design/ sources, to tie the numbers to a code version."""
    root = pathlib.Path(estimation.__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for package in ("estimation", "design"):
        for path in sorted((root / package).glob("*.py")):
            digest.update(path.name.encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def blas_threads() -> str:
    values = {os.environ.get(variable) for variable in BLAS_THREAD_VARIABLES}
    return values.pop() if len(values) == 1 and None not in values else "library default"


def load_average() -> str:
    try:
        return "/".join(f"{x:.2f}" for x in os.getloadavg()) + " (1/5/15 min)"
    except OSError:
        return "n/a"


def progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def rms(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values**2))) if values.size else math.nan


def pooled_rms(a, b) -> float:
    return rms(np.concatenate([np.asarray(a, float), np.asarray(b, float)]))


def ratio(a: float, b: float) -> float:
    return a / b if b > 0 and np.isfinite(a) and np.isfinite(b) else math.nan


def pairing_ok(j1: np.ndarray, j2: np.ndarray, truth) -> bool:
    """True when (j1, j2) equals +-(truth.j1, truth.j2) rather than +-(truth.j1, -truth.j2)."""
    return float(j1 @ truth.j1) * float(j2 @ truth.j2) > 0.0


# ---------------------------------------------------------------------- the two methods
def solve_hingeaxis(problem: HingeAxisProblem, trial: Trial):
    # A fresh Trial object each time: the problem caches the preprocessing of a trial it has seen, and
    # a repeated solve of the same object would time only the cached path.
    fresh = trial.replace()
    started = time.perf_counter()
    estimate = problem.solve(fresh)
    return estimate, time.perf_counter() - started


def qmt_inputs(trial: Trial, *, remove_bias: bool) -> tuple[np.ndarray, ...]:
    """(acc1, acc2, gyr1, gyr2), (N, 3) in m/s^2 and rad/s; gyroscope bias from the rest phases removed."""
    gyr1, gyr2 = trial.gyr1, trial.gyr2
    if remove_bias:
        bias1, bias2, _ = estimate_gyro_bias(trial)
        if bias1 is not None:
            gyr1, gyr2 = gyr1 - bias1, gyr2 - bias2
    return trial.acc1, trial.acc2, gyr1, gyr2


def solve_qmt(inputs: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray, float]:
    """qmt.jointAxisEstHingeOlsson: no sampling rate needed, default start x0 = 0 (deterministic)."""
    acc1, acc2, gyr1, gyr2 = inputs
    started = time.perf_counter()
    out = qmt.jointAxisEstHingeOlsson(acc1, acc2, gyr1, gyr2, estSettings={"quiet": True})
    elapsed = time.perf_counter() - started
    j1, j2 = np.ravel(out[0]), np.ravel(out[1])  # (3, 1) arrays; a debug dict only with debug=True
    return j1 / np.linalg.norm(j1), j2 / np.linalg.norm(j2), elapsed


# ---------------------------------------------------------------------- section 1
@dataclasses.dataclass
class MethodStats:
    err1: list = dataclasses.field(default_factory=list)
    err2: list = dataclasses.field(default_factory=list)
    pair_ok: int = 0
    pair_wrong: int = 0
    times: list = dataclasses.field(default_factory=list)

    def add(self, j1, j2, truth, elapsed, *, count_pairing=True):
        self.err1.append(axis_angle_deg(j1, truth.j1))
        self.err2.append(axis_angle_deg(j2, truth.j2))
        if count_pairing:
            if pairing_ok(j1, j2, truth):
                self.pair_ok += 1
            else:
                self.pair_wrong += 1
        self.times.append(elapsed)

    @property
    def rms1(self):
        return rms(self.err1)

    @property
    def rms2(self):
        return rms(self.err2)

    @property
    def rms(self):
        return pooled_rms(self.err1, self.err2)

    @property
    def median_ms(self):
        return 1e3 * statistics.median(self.times) if self.times else math.nan


def section_accuracy(problem, seeds, issues):
    print(
        "\n== 1. Accuracy per motion: SensorModel.typical_mems() (noise + gyro/acc bias), 10 s rest, "
        f"default lever arms; seeds 0..{len(seeds) - 1} =="
    )
    print(
        "RMS axis error over seeds per sensor (deg, sign-agnostic); pairing = right/wrong (hingeaxis: "
        "only on 'unique' verdicts); std = RMS of hingeaxis' reported Cramer-Rao std;\nverdicts u/s/n = "
        "unique/up_to_sign/not_identifiable; ms = median time per solve; ratio = hingeaxis/qmt RMS "
        "per sensor."
    )
    if qmt is not None:
        print(
            "qmt = qmt given gyroscopes with the rest-phase bias removed (fair); qmt raw = qmt on the raw "
            "biased trial (RMS only)."
        )
    header = (
        f"{'motion':<28} {'expect':<6} {'verdicts':<9} {'hingeaxis j1/j2':>16} {'std j1/j2':>13} "
        f"{'pair':>5} {'ms':>6} {'solves':>6}"
    )
    if qmt is not None:
        header += f" | {'qmt j1/j2':>14} {'pair':>5} {'ms':>7} | {'qmt raw j1/j2':>14} | {'ratio j1/j2':>11}"
    print(header)
    rows = {}
    for name, expected in MOTIONS:
        ha, q, q_raw = MethodStats(), MethodStats(), MethodStats()
        verdicts, solves, std1, std2 = [], [], [], []
        for seed in seeds:
            progress(f"[1] {name} seed {seed}")
            sim = simulate_named(name, seed=seed, sensor=SensorModel.typical_mems())
            trial, truth = sim.trial, sim.truth
            est, elapsed = solve_hingeaxis(problem, trial)
            verdicts.append(est.identifiability)
            solves.append(est.n_solves)
            if est.j1_std_deg is not None and est.j2_std_deg is not None:
                std1.append(est.j1_std_deg)
                std2.append(est.j2_std_deg)
            unique = est.identifiability == UNIQUE
            ha.add(est.j1, est.j2, truth, elapsed, count_pairing=unique)
            e1, e2 = ha.err1[-1], ha.err2[-1]
            std = (
                "none"
                if est.j1_std_deg is None or est.j2_std_deg is None
                else f"{est.j1_std_deg:.3f}/{est.j2_std_deg:.3f} deg"
            )
            case = (
                f"{name} seed {seed}: verdict {est.identifiability}, errors {e1:.3f}/{e2:.3f} deg, "
                f"reported std {std}, {1e3 * elapsed:.0f} ms, {est.n_solves} solves"
            )
            if est.identifiability != expected:
                issues.append(f"wrong verdict (expected {expected}): {case}")
            if unique and not pairing_ok(est.j1, est.j2, truth):
                issues.append(f"wrong sign pairing on a 'unique' verdict: {case}")
            if not est.success:
                issues.append(f"IPOPT did not converge ({est.status}): {case}")
            if (
                est.j1_std_deg is not None
                and expected != NOT_IDENTIFIABLE
                and (e1 > MAX_SIGMA * est.j1_std_deg or e2 > MAX_SIGMA * est.j2_std_deg)
            ):
                issues.append(f"error above {MAX_SIGMA:g} reported std: {case}")
            if qmt is not None:
                j1, j2, t_q = solve_qmt(qmt_inputs(trial, remove_bias=True))
                q.add(j1, j2, truth, t_q)
                j1, j2, t_q = solve_qmt(qmt_inputs(trial, remove_bias=False))
                q_raw.add(j1, j2, truth, t_q)
        counts = "/".join(str(verdicts.count(v)) for v in (UNIQUE, UP_TO_SIGN, NOT_IDENTIFIABLE))
        stds = f"{rms(std1):.3f}/{rms(std2):.3f}" if std1 else "-"
        line = (
            f"{name:<28} {VERDICT_LETTER[expected]:<6} {counts:<9} {ha.rms1:>7.3f}/{ha.rms2:<8.3f} "
            f"{stds:>13} {ha.pair_ok:>2}/{ha.pair_wrong:<2} {ha.median_ms:>6.1f} "
            f"{statistics.median(solves):>6g}"
        )
        if qmt is not None:
            line += (
                f" | {q.rms1:>6.3f}/{q.rms2:<7.3f} {q.pair_ok:>2}/{q.pair_wrong:<2} {q.median_ms:>7.1f}"
                f" | {q_raw.rms1:>6.3f}/{q_raw.rms2:<7.3f} | {ratio(ha.rms1, q.rms1):>5.2f}/"
                f"{ratio(ha.rms2, q.rms2):<5.2f}"
            )
        print(line, flush=True)
        rows[name] = (ha, q, q_raw)
    identifiable = [name for name, expected in MOTIONS if expected != NOT_IDENTIFIABLE]
    pooled = {}
    for k, label in ((0, "hingeaxis"), (1, "qmt"), (2, "qmt raw")):
        errs = [e for name in identifiable for s in (rows[name][k],) for e in s.err1 + s.err2]
        pooled[label] = rms(errs)
    print("('fixed' is not identifiable: its errors are arbitrary and left out of the pooled numbers.)")
    if qmt is None:
        print(
            "pooled RMS over the identifiable motions, both sensors: "
            f"hingeaxis {pooled['hingeaxis']:.3f} deg (qmt not installed: pip install '.[benchmarks]')"
        )
        return rows, math.nan, math.nan
    w = ratio(pooled["hingeaxis"], pooled["qmt"])
    w_raw = ratio(pooled["hingeaxis"], pooled["qmt raw"])
    per_motion = {name: ratio(rows[name][0].rms, rows[name][1].rms) for name in identifiable}
    worst = max(per_motion, key=per_motion.get)
    print(
        f"pooled RMS over the identifiable motions, both sensors: hingeaxis {pooled['hingeaxis']:.3f} deg, "
        f"qmt {pooled['qmt']:.3f} deg, qmt raw {pooled['qmt raw']:.3f} deg; ratio hingeaxis/qmt {w:.3f} "
        f"(vs qmt raw {w_raw:.3f}); worst motion {worst} {per_motion[worst]:.3f}"
    )
    return rows, w, w_raw


# ---------------------------------------------------------------------- section 2
def timing_trial(n_samples: int, seed: int) -> Trial:
    """random_3d at 100 Hz with exactly n_samples rows: 10 % rest before and after, 80 % motion."""
    total_s = (n_samples - 1) / SAMPLING_RATE_HZ
    rest_s = 0.1 * total_s
    motion = make_motion("random_3d", duration_s=total_s - 2.0 * rest_s, rest_s=rest_s, seed=seed)
    trial = simulate(motion, sensor=SensorModel.typical_mems(SAMPLING_RATE_HZ), seed=seed).trial
    if trial.n_samples != n_samples:
        raise RuntimeError(f"timing trial has {trial.n_samples} samples, wanted {n_samples}")
    return trial


def section_timing(problem, n_trials, ha_repeats, qmt_repeats):
    print(
        f"\n== 2. Time per solve vs N: random_3d at 100 Hz (10 % rest each side), typical_mems; "
        f"{n_trials} trial(s) per N, one warm-up call per trial, then median over {ha_repeats} (hingeaxis) "
        f"and {qmt_repeats} (qmt) interleaved repeats =="
    )
    header = f"{'N':>7} {'duration s':>10} {'hingeaxis ms':>12} {'min ms':>7} {'solves':>6} {'verdicts':<8}"
    if qmt is not None:
        header += f" {'qmt ms':>9} {'min ms':>9} {'qmt/hingeaxis':>13}"
    print(header)
    medians = {}
    for n in SIZES:
        ha_times, q_times, solves, verdicts = [], [], [], []
        for k in range(n_trials):
            seed = SEED_TIMING + k
            progress(f"[2] N={n} trial {k + 1}/{n_trials}")
            trial = timing_trial(n, seed)
            inputs = qmt_inputs(trial, remove_bias=True) if qmt is not None else None
            est, _ = solve_hingeaxis(problem, trial)  # warm-up
            solves.append(est.n_solves)
            verdicts.append(est.identifiability)
            if qmt is not None:
                solve_qmt(inputs)  # warm-up
            for r in range(max(ha_repeats, qmt_repeats if qmt is not None else 0)):
                if r < ha_repeats:
                    ha_times.append(solve_hingeaxis(problem, trial)[1])
                if qmt is not None and r < qmt_repeats:
                    q_times.append(solve_qmt(inputs)[2])
        ha_ms = 1e3 * statistics.median(ha_times)
        q_ms = 1e3 * statistics.median(q_times) if q_times else math.nan
        medians[n] = (ha_ms, q_ms)
        counts = "/".join(str(verdicts.count(v)) for v in (UNIQUE, UP_TO_SIGN, NOT_IDENTIFIABLE))
        line = (
            f"{n:>7} {(n - 1) / SAMPLING_RATE_HZ:>10.2f} {ha_ms:>12.1f} {1e3 * min(ha_times):>7.1f} "
            f"{statistics.median(solves):>6g} {counts:<8}"
        )
        if qmt is not None:
            line += f" {q_ms:>9.1f} {1e3 * min(q_times):>9.1f} {ratio(q_ms, ha_ms):>13.1f}"
        print(line, flush=True)
    first, last = SIZES[0], SIZES[-1]
    growth_ha = ratio(medians[last][0], medians[first][0])
    growth_q = ratio(medians[last][1], medians[first][1])
    text = f"growth N={first} -> {last} ({last // first}x samples): hingeaxis {growth_ha:.2f}x"
    if qmt is not None:
        text += f", qmt {growth_q:.2f}x"
    else:
        text += " (qmt not installed: pip install '.[benchmarks]')"
    print(text)
    return medians, growth_ha, growth_q


# ---------------------------------------------------------------------- section 3
def crlb_simulation(seed: int):
    """random_3d, noise only, both sensors at the joint centre with random rotations."""
    rng = np.random.default_rng(np.random.SeedSequence([SEED_CRLB, seed]))
    mounting1 = Mounting(rotation=random_rotation(rng), lever_arm_m=(0.0, 0.0, 0.0))
    mounting2 = Mounting(rotation=random_rotation(rng), lever_arm_m=(0.0, 0.0, 0.0))
    motion = make_motion("random_3d", seed=SEED_CRLB + seed)
    return simulate(
        motion, mounting1=mounting1, mounting2=mounting2, sensor=SensorModel(), seed=SEED_CRLB + seed
    )


def rms_with_se(errors: np.ndarray) -> tuple[float, float]:
    """RMS and its relative standard error, from the spread of the squared errors."""
    sq = np.asarray(errors, float) ** 2
    mean = float(sq.mean())
    rel = 0.5 * float(sq.std(ddof=1)) / (mean * math.sqrt(sq.size)) if sq.size > 1 and mean > 0 else math.nan
    return math.sqrt(mean), rel


def section_crlb(problem, n_seeds, issues):
    print(
        f"\n== 3. Monte Carlo accuracy vs Cramer-Rao bound: random_3d (40 s + 10 s rest each side), "
        f"SensorModel() noise only, zero lever arms, random rotations; {n_seeds} seeds =="
    )
    err1, err2, std1, std2, verdicts, times = [], [], [], [], [], []
    for k in range(n_seeds):
        if k % 25 == 0:
            progress(f"[3] seed {k}/{n_seeds}")
        sim = crlb_simulation(k)
        est, elapsed = solve_hingeaxis(problem, sim.trial)
        verdicts.append(est.identifiability)
        times.append(elapsed)
        if est.j1_std_deg is None or est.j2_std_deg is None:
            issues.append(f"CRLB section seed {k}: no std reported (verdict {est.identifiability})")
            continue
        if est.identifiability != UNIQUE:
            issues.append(f"CRLB section seed {k}: verdict {est.identifiability} on rich noise-only motion")
        err1.append(axis_angle_deg(est.j1, sim.truth.j1))
        err2.append(axis_angle_deg(est.j2, sim.truth.j2))
        std1.append(est.j1_std_deg)
        std2.append(est.j2_std_deg)
    counts = "/".join(str(verdicts.count(v)) for v in (UNIQUE, UP_TO_SIGN, NOT_IDENTIFIABLE))
    print(f"verdicts u/s/n {counts}; median time per solve {1e3 * statistics.median(times):.1f} ms")
    print(f"{'':<8} {'MC RMS error deg':>17} {'RMS reported std deg':>21} {'MC/CRLB':>8} {'+- (1 s.e.)':>11}")
    results = {}
    for label, e, s in (("j1", err1, std1), ("j2", err2, std2), ("pooled", err1 + err2, std1 + std2)):
        mc, rel = rms_with_se(np.array(e))
        bound = rms(s)
        v = ratio(mc, bound)
        results[label] = v
        print(f"{label:<8} {mc:>17.4f} {bound:>21.4f} {v:>8.3f} {v * rel:>11.3f}")
    return results["pooled"]


# ---------------------------------------------------------------------- section 5
#: Section 5 scenarios: name, motion, seconds of motion, seconds of rest, gyroscope drift std (rad/s^2).
BIAS_SCENARIOS = (
    ("sequential, no rest phase", "sequential_tilted", 40.0, 0.0, 0.0),
    ("random_3d, bias drifting", "random_3d", 60.0, 10.0, 1e-4),
    ("random_3d, no rest phase", "random_3d", 40.0, 0.0, 0.0),
)


def section_bias(problem, seeds):
    print(
        f"\n== 5. Gyroscope bias without clean rest phases: typical_mems errors, seeds 0..{len(seeds) - 1} =="
    )
    print(
        "RMS axis error (deg, both sensors); std = RMS reported std; z = RMS of error/std (1 when the std "
        "is honest); bias = hingeaxis' bias_source; qmt gets the gyroscopes minus estimate_gyro_bias "
        "(as in section 1)"
    )
    header = f"{'scenario':<28} {'bias':<12} {'hingeaxis':>9} {'std':>7} {'z':>6} | {'qmt':>8}"
    print(header)
    for label, motion_name, duration_s, rest_s, drift in BIAS_SCENARIOS:
        progress(f"[5] {label}")
        sensor = dataclasses.replace(SensorModel.typical_mems(), gyr_bias_drift_std_rad_s2=drift)
        errors, stds, z, qmt_errors, sources = [], [], [], [], []
        for seed in seeds:
            motion = make_motion(motion_name, duration_s=duration_s, rest_s=rest_s, seed=seed)
            sim = simulate(motion, sensor=sensor, seed=seed)
            est, _ = solve_hingeaxis(problem, sim.trial)
            sources.append(est.bias_source)
            pair = (axis_angle_deg(est.j1, sim.truth.j1), axis_angle_deg(est.j2, sim.truth.j2))
            errors.extend(pair)
            if est.j1_std_deg is not None and est.j2_std_deg is not None:
                stds.extend((est.j1_std_deg, est.j2_std_deg))
                z.extend((pair[0] / est.j1_std_deg, pair[1] / est.j2_std_deg))
            if qmt is not None:
                j1, j2, _ = solve_qmt(qmt_inputs(sim.trial, remove_bias=True))
                qmt_errors.extend((axis_angle_deg(j1, sim.truth.j1), axis_angle_deg(j2, sim.truth.j2)))
        source = max(set(sources), key=sources.count)
        qmt_text = f"{rms(qmt_errors):>8.3f}" if qmt_errors else f"{'n/a':>8}"
        print(
            f"{label:<28} {source:<12} {rms(errors):>9.3f} {rms(stds) if stds else math.nan:>7.3f} "
            f"{rms(z) if z else math.nan:>6.2f} | {qmt_text}"
        )


# ---------------------------------------------------------------------- main
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--seeds", type=int, default=None, help="seeds per motion in section 1 (default 5; 2 with --quick)"
    )
    parser.add_argument(
        "--crlb-seeds",
        type=int,
        default=None,
        help="Monte Carlo seeds in section 3 (default 400; 20 with --quick)",
    )
    parser.add_argument("--quick", action="store_true", help="fewer seeds and repeats (under 2 minutes)")
    parser.add_argument("--verbose", action="store_true", help="show the estimator's warnings")
    parser.add_argument(
        "--blas-threads",
        type=int,
        default=1,
        help="BLAS threads for both methods (default 1; 0 leaves the environment as it is)",
    )
    args = parser.parse_args(argv)
    seeds = args.seeds if args.seeds is not None else (2 if args.quick else 5)
    crlb_seeds = args.crlb_seeds if args.crlb_seeds is not None else (20 if args.quick else 400)
    if seeds < 1 or crlb_seeds < 2:
        parser.error("--seeds must be >= 1 and --crlb-seeds >= 2")
    n_trials, ha_repeats, qmt_repeats = (1, 3, 1) if args.quick else (3, 7, 3)
    if not args.verbose:
        # Expected warnings (e.g. 'not identifiable' on the fixed motion) would drown the tables;
        # non-convergence is still counted from AxisEstimate.success.
        logging.getLogger("estimation").setLevel(logging.ERROR)
        warnings.simplefilter("ignore", HingeAxisWarning)

    started = time.perf_counter()
    print(
        f"hingeaxis benchmark ({'quick' if args.quick else 'full'}): Python {platform.python_version()}, "
        f"numpy {np.__version__}, {platform.machine()}, {os.cpu_count()} CPUs; "
        f"sources {source_fingerprint()}; BLAS threads {blas_threads()}; load average {load_average()}; "
        + (
            f"qmt {qmt_version()}"
            if qmt is not None
            else "qmt not installed, its columns are skipped (pip install '.[benchmarks]')"
        )
    )
    problem = HingeAxisProblem()  # built once, reused for every hingeaxis solve below
    issues: list[str] = []
    _, w, w_raw = section_accuracy(problem, list(range(seeds)), issues)
    medians, growth_ha, growth_q = section_timing(problem, n_trials, ha_repeats, qmt_repeats)
    v = section_crlb(problem, crlb_seeds, issues)

    last = SIZES[-1]
    ha_ms, q_ms = medians[last]
    speedup = ratio(q_ms, ha_ms)

    def fmt(value: float, spec: str) -> str:
        return "n/a" if not np.isfinite(value) else format(value, spec)

    def met(value: float, ok: bool) -> str:
        return "n/a (qmt not installed)" if not np.isfinite(value) else ("yes" if ok else "NO")

    print("\n== 4. Targets ==")
    print(
        f"N={last} median {ha_ms:.1f} ms (target <= 10 ms), {fmt(speedup, '.1f')} x faster than qmt "
        f"(target >= 40x), growth {growth_ha:.2f} x (target <= 10x), RMS error ratio vs qmt {fmt(w, '.3f')} "
        f"(target <= 0.5), MC/CRLB ratio {v:.3f} (target within 10%)"
    )
    checks = (
        ("time", met(ha_ms, ha_ms <= 10.0)),
        ("speed-up", met(speedup, speedup >= 40.0)),
        ("growth", met(growth_ha, growth_ha <= 10.0)),
        ("accuracy", met(w, w <= 0.5)),
        ("CRLB", met(v, abs(v - 1.0) <= 0.1)),
    )
    print(
        "met: "
        + ", ".join(f"{name} {verdict}" for name, verdict in checks)
        + (f" (RMS ratio vs qmt on raw biased gyroscopes: {w_raw:.3f})" if qmt is not None else "")
    )
    section_bias(problem, list(range(seeds)))
    print(f"\nCases for the estimator's authors ({len(issues)}):")
    for issue in issues or ["none"]:
        print(f"  - {issue}")
    print(
        f"\ntotal benchmark time {time.perf_counter() - started:.0f} s; "
        f"load average at the end {load_average()}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
