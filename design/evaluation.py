"""Monte Carlo evaluation of a calibration protocol: simulate, identify, compare with the truth.

Each trial draws a random set-up (both sensor mountings: uniform rotations and lever arms, the
heading, the gyroscope and accelerometer biases and the white noise), simulates one recording of the
protocol with :func:`design.simulate`, solves it with one reused :class:`estimation.HingeAxisProblem`
per process and compares the axes with the truth (sign-agnostic angle errors and the sign pairing).
Trial ``i`` draws everything from ``np.random.SeedSequence(seed).spawn(n_trials)[i]``, so the result
is the same for any number of worker processes.

:class:`TrialPool` runs such trials in this process or in a pool of worker processes; the designer
(:mod:`design.designer`) uses it for its predictions too.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import multiprocessing
import numbers
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from design.mounting import MountModel, MountSpec, mount_phrase, resolve_mounts
from design.protocol import Protocol
from design.simulator import DEFAULT_LEVER_ARM_M, Mounting, SensorModel, random_mounting, simulate
from design.trajectory import Motion
from estimation import EstimationOptions, HingeAxisProblem, NoiseModel, SolverError
from estimation.exceptions import ConvergenceWarning, OptionsError, estimate_warnings_ignored, warn
from estimation.geometry import axis_angle_deg
from estimation.verdict import UNIQUE

__all__ = [
    "LEVER_ARM_RANGE",
    "TARGET_FRACTION",
    "Evaluation",
    "TrialDraw",
    "TrialOutcome",
    "TrialPool",
    "default_sensor",
    "draw_trial",
    "evaluate",
    "resolve_jobs",
]

logger = logging.getLogger(__name__)

#: Start method of the worker processes: clean interpreters, no fork of a process holding IPOPT or
#: BLAS threads. Scripts calling :func:`evaluate` with ``n_jobs > 1`` need ``if __name__ == "__main__"``.
MP_START_METHOD = "spawn"

#: The Monte Carlo draws each lever arm's length uniformly in this range times the protocol's
#: ``Limits.lever_arm_m`` (plus the random offset of :func:`design.simulator.random_mounting`).
LEVER_ARM_RANGE = (0.5, 1.5)

#: A protocol meets its target when at least this fraction of the trials have both axis errors at or
#: below it.
TARGET_FRACTION = 0.95

#: Verdict recorded for a trial whose solve raised :class:`estimation.SolverError`.
FAILED = "failed"


def default_sensor(noise: NoiseModel | None = None) -> SensorModel:
    """``SensorModel.typical_mems()`` (noise, biases, ranges) with the white-noise levels of ``noise``.

    Parameters
    ----------
    noise : NoiseModel, optional
        Supplies ``gyr_noise_rad_s`` (rad/s) and ``acc_noise_m_s2`` (m/s^2); the defaults of
        :class:`estimation.NoiseModel` when omitted.
    """
    noise = NoiseModel() if noise is None else noise
    return dataclasses.replace(
        SensorModel.typical_mems(),
        gyr_noise_rad_s=noise.gyr_noise_rad_s,
        acc_noise_m_s2=noise.acc_noise_m_s2,
    )


@dataclasses.dataclass(frozen=True, eq=False)
class TrialDraw:
    """The random set-up of one simulated recording.

    Attributes
    ----------
    mounting1, mounting2 : Mounting
        Sensor mountings (rotation, lever arm in m).
    seed : int
        Seed of the simulation (biases and noise) and of the protocol's heading.
    """

    mounting1: Mounting
    mounting2: Mounting
    seed: int


def draw_trial(seed: np.random.SeedSequence, lever_arm_m: float, *, vary_lever_arm: bool) -> TrialDraw:
    """Draw a set-up from one seed sequence.

    Parameters
    ----------
    seed : numpy.random.SeedSequence
        The trial's own seed sequence.
    lever_arm_m : float
        Nominal distance of each sensor from the joint centre, m.
    vary_lever_arm : bool
        Draw each length uniformly in :data:`LEVER_ARM_RANGE` times ``lever_arm_m`` (Monte Carlo); else
        use ``lever_arm_m`` (the designer's mountings). Either way
        :func:`~design.simulator.random_mounting` adds its random offset.
    """
    rng = np.random.default_rng(seed)
    if vary_lever_arm:
        lengths = lever_arm_m * rng.uniform(*LEVER_ARM_RANGE, size=2)
    else:
        lengths = np.array([lever_arm_m, lever_arm_m])
    mounting1 = random_mounting(rng, segment=1, lever_arm_m=float(lengths[0]))
    mounting2 = random_mounting(rng, segment=2, lever_arm_m=float(lengths[1]))
    return TrialDraw(mounting1, mounting2, int(rng.integers(0, 2**31 - 1)))


@dataclasses.dataclass(frozen=True)
class TrialOutcome:
    """What one simulated recording gave.

    Attributes
    ----------
    errors_deg : (float, float)
        Sign-agnostic angle between estimated and true j1 and j2, degrees (nan if the solve failed).
    std_deg : (float, float)
        The estimator's Cramer-Rao standard deviations, degrees (nan when it reports none).
    verdict : str
        ``"unique"``, ``"up_to_sign"``, ``"not_identifiable"``, or ``"failed"`` (solver error).
    pairing_right : bool
        The estimate pairs the signs of j1 and j2 as the truth does.
    rest_s : float
        Rest the estimator detected (and removed the gyroscope bias from), s.
    bias_removed : bool
        The gyroscope biases were estimated from rest phases.
    success : bool
        IPOPT converged.
    """

    errors_deg: tuple[float, float]
    std_deg: tuple[float, float]
    verdict: str
    pairing_right: bool
    rest_s: float
    bias_removed: bool
    success: bool


class _Runner:
    """Simulates and solves recordings with one reused problem."""

    def __init__(
        self, options: EstimationOptions, sensor: SensorModel, mounts: tuple[MountModel, MountModel]
    ) -> None:
        self.problem = HingeAxisProblem(options)
        self.sensor = sensor
        self.mounts = mounts

    def run(self, subject: Protocol | Motion, draw: TrialDraw) -> TrialOutcome:
        motion = subject.to_motion(seed=draw.seed) if isinstance(subject, Protocol) else subject
        sim = simulate(
            motion,
            mounting1=draw.mounting1,
            mounting2=draw.mounting2,
            sensor=self.sensor,
            seed=draw.seed,
            mount=self.mounts,
        )
        try:
            with estimate_warnings_ignored():
                est = self.problem.solve(sim.trial)
        except SolverError as exc:
            logger.debug("trial with seed %d failed: %s", draw.seed, exc)
            nan = (math.nan, math.nan)
            return TrialOutcome(nan, nan, FAILED, False, 0.0, False, False)
        truth = sim.truth
        std = tuple(math.nan if s is None else float(s) for s in (est.j1_std_deg, est.j2_std_deg))
        return TrialOutcome(
            errors_deg=(axis_angle_deg(est.j1, truth.j1), axis_angle_deg(est.j2, truth.j2)),
            std_deg=std,  # type: ignore[arg-type]
            verdict=est.identifiability,
            pairing_right=bool(float(est.j1 @ truth.j1) * float(est.j2 @ truth.j2) > 0.0),
            rest_s=float(est.rest_s),
            bias_removed=est.bias_source in ("rest", "sensor_rest"),
            success=bool(est.success),
        )


_WORKER: _Runner | None = None


def _init_worker(
    options: EstimationOptions, sensor: SensorModel, mounts: tuple[MountModel, MountModel]
) -> None:
    global _WORKER
    _WORKER = _Runner(options, sensor, mounts)


def _run_in_worker(subject: Protocol | Motion, draw: TrialDraw) -> TrialOutcome:
    if _WORKER is None:
        raise RuntimeError("trial worker used before its initializer ran")
    return _WORKER.run(subject, draw)


class TrialPool:
    """Run simulated recordings in this process or in worker processes, one problem per process.

    Parameters
    ----------
    options : EstimationOptions
        Options of the estimator (one :class:`estimation.HingeAxisProblem` per process).
    sensor : SensorModel
        Sensor error model of the simulations.
    n_jobs : int, default 1
        Worker processes; 1 runs in this process (so do tasks whose subject is a Motion, which does
        not pickle). Use as a context manager to shut the pool down.
    mount : str, MountModel or pair of them, default "rigid"
        How the sensors are attached in the simulations (:func:`design.mounting.resolve_mounts`).
    """

    def __init__(
        self,
        options: EstimationOptions,
        sensor: SensorModel,
        n_jobs: int = 1,
        mount: MountSpec | tuple[MountSpec, MountSpec] = "rigid",
    ) -> None:
        self.options = options
        self.sensor = sensor
        self.mounts = resolve_mounts(mount)
        self.n_jobs = int(n_jobs)
        self._local: _Runner | None = None
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> TrialPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Shut the worker processes down (if any were started)."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def run(
        self,
        tasks: Sequence[tuple[Protocol | Motion, TrialDraw]],
        done: Callable[[int], None] | None = None,
    ) -> list[TrialOutcome]:
        """Outcomes of ``(subject, draw)`` tasks, in order; ``done(k)`` after each finished task."""
        results: list[TrialOutcome | None] = [None] * len(tasks)
        # a Motion holds read-only mappings that do not pickle: it runs in this process
        local = self.n_jobs == 1 or len(tasks) == 1 or not all(isinstance(t[0], Protocol) for t in tasks)
        if local:
            if self._local is None:
                self._local = _Runner(self.options, self.sensor, self.mounts)
            for k, (subject, draw) in enumerate(tasks):
                results[k] = self._local.run(subject, draw)
                if done is not None:
                    done(k + 1)
        else:
            if self._pool is None:
                self._pool = ProcessPoolExecutor(
                    max_workers=self.n_jobs,
                    mp_context=multiprocessing.get_context(MP_START_METHOD),
                    initializer=_init_worker,
                    initargs=(self.options, self.sensor, self.mounts),
                )
            futures = [self._pool.submit(_run_in_worker, subject, draw) for subject, draw in tasks]
            for k, future in enumerate(futures):
                results[k] = future.result()
                if done is not None:
                    done(k + 1)
        return results  # type: ignore[return-value]


# ------------------------------------------------------------------------------------------------
# the evaluation


def _rms(values: np.ndarray) -> float | None:
    ok = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(ok * ok))) if ok.size else None


def _p95(values: np.ndarray) -> float:
    """95th percentile with failed trials (nan) counted as infinitely wrong."""
    bad = np.where(np.isfinite(values), values, np.inf)
    if np.all(np.isfinite(bad)):
        return float(np.percentile(bad, 95.0))
    return float(np.percentile(bad, 95.0, method="higher"))


def _fmt(value: float | None, digits: int = 3) -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


@dataclasses.dataclass(frozen=True, eq=False)
class Evaluation:
    """Monte Carlo accuracy of a protocol over random mountings, lever arms, biases and noise.

    Attributes
    ----------
    name : str
        The protocol's (or motion's) name.
    duration_s : float
        Length of one recording, s.
    n_trials : int
    seed : int
        Root seed (trial ``i`` uses ``np.random.SeedSequence(seed).spawn(n_trials)[i]``).
    target_deg : float or None
        The accuracy target, degrees.
    errors_deg : ndarray, shape (n_trials, 2)
        Sign-agnostic angle errors of j1 and j2, degrees (nan for a failed solve).
    predicted_std_deg : ndarray, shape (n_trials, 2)
        The estimator's Cramer-Rao standard deviations of each trial, degrees (nan when none).
    verdicts : tuple of str
        Each trial's verdict (``"failed"`` for a solver error).
    pairing_right : ndarray of bool, shape (n_trials,)
        Whether the estimate's sign pairing matches the truth's.
    rest_s : ndarray, shape (n_trials,)
        Rest the estimator detected in each recording, s.
    error_p95_deg : (float, float)
        95th percentile of the error of j1 and j2, degrees (failed trials count as infinite).
    fraction_within_target : float or None
        Fraction of trials with both errors at or below ``target_deg`` (None without a target).
    rms_error_deg : (float or None, float or None)
        RMS error of j1 and j2, degrees.
    rms_predicted_std_deg : (float or None, float or None)
        RMS of the predicted standard deviations, degrees (compare with ``rms_error_deg``).
    wall_time_s : float
        Time the evaluation took, s.
    n_jobs : int
        Processes used.
    mounts : (str, str)
        Names of the simulated mounts of IMU 1 and IMU 2 (``"rigid"`` unless asked otherwise).
    """

    name: str
    duration_s: float
    n_trials: int
    seed: int
    target_deg: float | None
    errors_deg: np.ndarray
    predicted_std_deg: np.ndarray
    verdicts: tuple[str, ...]
    pairing_right: np.ndarray
    rest_s: np.ndarray
    error_p95_deg: tuple[float, float]
    fraction_within_target: float | None
    rms_error_deg: tuple[float | None, float | None]
    rms_predicted_std_deg: tuple[float | None, float | None]
    wall_time_s: float
    n_jobs: int
    mounts: tuple[str, str] = ("rigid", "rigid")

    @property
    def unique_fraction(self) -> float:
        """Fraction of trials with the verdict ``"unique"``."""
        return sum(v == UNIQUE for v in self.verdicts) / self.n_trials

    @property
    def target_met(self) -> bool | None:
        """At least :data:`TARGET_FRACTION` of the trials within the target and every verdict unique."""
        if self.fraction_within_target is None:
            return None
        return self.fraction_within_target >= TARGET_FRACTION and self.unique_fraction == 1.0

    def summary(self) -> str:
        """A few lines for people."""
        n = self.n_trials
        counts = {v: self.verdicts.count(v) for v in dict.fromkeys(self.verdicts)}
        verdicts = ", ".join(f"{v} {c}" for v, c in counts.items())
        e1, e2 = self.error_p95_deg
        r1, r2 = self.rms_error_deg
        s1, s2 = self.rms_predicted_std_deg
        lines = [
            f"Monte Carlo evaluation of {self.name!r} ({self.duration_s:.1f} s per recording): {n} trials, "
            f"seed {self.seed}, {self.n_jobs} process(es), {self.wall_time_s:.1f} s"
            f"{', ' + mount_phrase(self.mounts) if mount_phrase(self.mounts) else ''}",
            f"  verdicts: {verdicts}; sign pairing right in {int(self.pairing_right.sum())} of {n}",
            f"  angle error (sign-agnostic): 95th percentile j1 {_fmt(e1)} deg, j2 {_fmt(e2)} deg; "
            f"RMS j1 {_fmt(r1)} deg, j2 {_fmt(r2)} deg",
            f"  predicted std (Cramer-Rao{' and axis wander' if mount_phrase(self.mounts) else ''}): "
            f"RMS j1 {_fmt(s1)} deg, j2 {_fmt(s2)} deg",
        ]
        if self.target_deg is not None and self.fraction_within_target is not None:
            met = "meets" if self.target_met else "does NOT meet"
            lines.append(
                f"  target {self.target_deg:g} deg: {100.0 * self.fraction_within_target:.1f} % of the "
                f"trials have both axes at or below it; the protocol {met} the target "
                f"(needs {100.0 * TARGET_FRACTION:g} % and every verdict unique)"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (nan and inf become None)."""

        def clean(values: Any) -> Any:
            if isinstance(values, np.ndarray):
                values = values.tolist()
            if isinstance(values, (list, tuple)):
                return [clean(v) for v in values]
            if isinstance(values, float) and not math.isfinite(values):
                return None
            return values

        return {
            "name": self.name,
            "mounts": list(self.mounts),
            "duration_s": self.duration_s,
            "n_trials": self.n_trials,
            "seed": self.seed,
            "target_deg": self.target_deg,
            "target_fraction": TARGET_FRACTION,
            "target_met": self.target_met,
            "unique_fraction": self.unique_fraction,
            "error_p95_deg": clean(self.error_p95_deg),
            "fraction_within_target": self.fraction_within_target,
            "rms_error_deg": clean(self.rms_error_deg),
            "rms_predicted_std_deg": clean(self.rms_predicted_std_deg),
            "wall_time_s": self.wall_time_s,
            "n_jobs": self.n_jobs,
            "trials": {
                "errors_deg": clean(self.errors_deg),
                "predicted_std_deg": clean(self.predicted_std_deg),
                "verdicts": list(self.verdicts),
                "pairing_right": self.pairing_right.tolist(),
                "rest_s": clean(self.rest_s),
            },
        }


def _check_int(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise OptionsError(f"{name} must be an integer >= {low}; got {value!r}")
    return int(value)


def _check_target(value: Any) -> float | None:
    if value is None:
        return None
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not (math.isfinite(value) and value > 0)
    ):
        raise OptionsError(f"target_deg must be None or a finite number > 0 (degrees); got {value!r}")
    return float(value)


def resolve_jobs(n_jobs: Any) -> int:
    """``n_jobs`` checked: None means ``os.cpu_count()``; otherwise an integer >= 1."""
    if n_jobs is None:
        return max(1, os.cpu_count() or 1)
    return _check_int("n_jobs", n_jobs, 1)


def evaluate(
    protocol: Protocol | Motion,
    n_trials: int = 100,
    seed: int = 0,
    *,
    sensor: SensorModel | None = None,
    noise: NoiseModel | None = None,
    target_deg: float | None = None,
    n_jobs: int | None = None,
    progress: Callable[[int, int], Any] | None = None,
    mount: MountSpec | tuple[MountSpec, MountSpec] = "rigid",
) -> Evaluation:
    """Monte Carlo accuracy of a protocol: simulate random recordings, identify, compare with the truth.

    Each trial draws both mountings (uniform random rotations; lever arms of length uniform in
    :data:`LEVER_ARM_RANGE` times ``protocol.limits.lever_arm_m``, plus a random offset), the heading,
    the biases and the noise, simulates one recording (:func:`design.simulate`) and solves it with one
    :class:`estimation.HingeAxisProblem` per process. The estimator's own warnings are silenced while
    trials run (the evaluation reports every verdict).

    Parameters
    ----------
    protocol : Protocol or Motion
        What the subject does; a :class:`~design.trajectory.Motion` (e.g. one of the paper's motions
        from :func:`design.motions.make_motion`) is simulated as given, with 0.15 m lever arms, in this
        process.
    n_trials : int, default 100
        Number of simulated recordings, >= 1.
    seed : int, default 0
        Root seed; trial ``i`` draws from ``np.random.SeedSequence(seed).spawn(n_trials)[i]``, so the
        result does not depend on ``n_jobs``.
    sensor : SensorModel, optional
        Sensor errors; default :func:`default_sensor` of ``noise`` (typical MEMS: noise, biases).
    noise : NoiseModel, optional
        The estimator's noise model (and the default sensor's noise levels); ``NoiseModel()`` by default.
    target_deg : float, optional
        Accuracy target, degrees: reports the fraction of trials with both errors at or below it.
    n_jobs : int, optional
        Worker processes; None means ``os.cpu_count()``, 1 runs in this process.
    progress : callable, optional
        Called as ``progress(done, total)`` after each trial (in this process); INFO log records
        follow the progress every ~10 %.
    mount : str, MountModel or pair of them, default "rigid"
        How the sensors are attached (:mod:`design.mounting`: ``"rigid"``, ``"foam"``, ``"skin"``, a
        :class:`~design.mounting.MountModel`, or one per IMU); the errors are against the nominal
        mounting, and on soft mounts the estimator's std includes its axis wander.

    Returns
    -------
    Evaluation

    Raises
    ------
    OptionsError
        For an invalid argument (the message names it).

    Examples
    --------
    >>> from design.protocol import example_protocol
    >>> result = evaluate(example_protocol(), n_trials=4, n_jobs=1, target_deg=1.0)
    >>> result.target_met
    True
    """
    if not isinstance(protocol, (Protocol, Motion)):
        raise OptionsError(f"protocol must be a Protocol or a Motion; got {type(protocol).__name__}")
    n_trials = _check_int("n_trials", n_trials, 1)
    seed = _check_int("seed", seed, 0)
    target_deg = _check_target(target_deg)
    workers = min(resolve_jobs(n_jobs), n_trials)
    noise = NoiseModel() if noise is None else noise
    if not isinstance(noise, NoiseModel):
        raise OptionsError(f"noise must be a NoiseModel; got {type(noise).__name__}")
    sensor = default_sensor(noise) if sensor is None else sensor
    if not isinstance(sensor, SensorModel):
        raise OptionsError(f"sensor must be a SensorModel; got {type(sensor).__name__}")
    if progress is not None and not callable(progress):
        raise OptionsError(f"progress must be None or a callable progress(done, total); got {progress!r}")
    mounts = resolve_mounts(mount)
    if isinstance(protocol, Protocol):
        lever, name, duration = protocol.limits.lever_arm_m, protocol.name, protocol.duration_s
    else:
        lever, name, duration = DEFAULT_LEVER_ARM_M, protocol.name, protocol.total_duration_s
    draws = [
        draw_trial(child, lever, vary_lever_arm=True)
        for child in np.random.SeedSequence(seed).spawn(n_trials)
    ]
    started = time.perf_counter()
    log_every = max(1, n_trials // 10)
    logger.info("evaluation: %r, %d simulated recordings on %d process(es) ...", name, n_trials, workers,
                extra={"progress": True})  # fmt: skip

    def done(k: int) -> None:
        if progress is not None:
            progress(k, n_trials)
        if k % log_every == 0 or k == n_trials:
            logger.info(
                "evaluation: %d of %d trials (%.0f %%, %.1f s)",
                k,
                n_trials,
                100.0 * k / n_trials,
                time.perf_counter() - started,
                extra={"progress": True},
            )

    options = EstimationOptions(noise=noise)
    with TrialPool(options, sensor, workers, mounts) as pool:
        outcomes = pool.run([(protocol, d) for d in draws], done)
    elapsed = time.perf_counter() - started
    evaluation = _summarise(outcomes, name, duration, seed, target_deg, elapsed, workers)
    return dataclasses.replace(evaluation, mounts=(mounts[0].name, mounts[1].name))


def _summarise(
    outcomes: list[TrialOutcome],
    name: str,
    duration_s: float,
    seed: int,
    target_deg: float | None,
    wall_time_s: float,
    n_jobs: int,
) -> Evaluation:
    errors = np.array([o.errors_deg for o in outcomes], dtype=np.float64)
    stds = np.array([o.std_deg for o in outcomes], dtype=np.float64)
    within = None
    if target_deg is not None:
        ok = np.all(np.isfinite(errors) & (errors <= target_deg), axis=1)
        within = float(ok.mean())
    failed = sum(o.verdict == FAILED for o in outcomes)
    if failed:
        message = f"evaluation: {failed} of {len(outcomes)} trials failed to solve"
        warn(message, ConvergenceWarning)
    return Evaluation(
        name=name,
        duration_s=float(duration_s),
        n_trials=len(outcomes),
        seed=seed,
        target_deg=target_deg,
        errors_deg=errors,
        predicted_std_deg=stds,
        verdicts=tuple(o.verdict for o in outcomes),
        pairing_right=np.array([o.pairing_right for o in outcomes], dtype=bool),
        rest_s=np.array([o.rest_s for o in outcomes], dtype=np.float64),
        error_p95_deg=(_p95(errors[:, 0]), _p95(errors[:, 1])),
        fraction_within_target=within,
        rms_error_deg=(_rms(errors[:, 0]), _rms(errors[:, 1])),
        rms_predicted_std_deg=(_rms(stds[:, 0]), _rms(stds[:, 1])),
        wall_time_s=float(wall_time_s),
        n_jobs=n_jobs,
    )
