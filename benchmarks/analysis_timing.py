"""Timing of the analysis layer: Fisher information at N = 64,000 and the paper's error landscape.

Run from the repository root::

    python benchmarks/analysis_timing.py

Targets of the analysis issue: Fisher information for N = 64,000 samples in under 50 ms; the paper's
10-degree landscape grid on a 40 s trial (about 440-600 samples after decimation by 10) in at most 1 s.
Both are timed after a warm-up call, as medians over repeats, in one process, next to a baseline: the
time of one estimator solve of the same trial.
"""

from __future__ import annotations

import os

from timing_support import median_ms, timing_arguments


def main() -> None:
    args = timing_arguments(__doc__.splitlines()[0], repeats=7)

    from analysis import error_landscape, fisher_information
    from design.simulator import SensorModel, simulate_named
    from estimation import HingeAxisProblem

    print(f"analysis timing: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    problem = HingeAxisProblem()
    sim = simulate_named(
        "random_3d", seed=1, duration_s=512.0, rest_s=64.0, sensor=SensorModel.typical_mems()
    )
    trial = sim.trial
    # Fresh Trial objects defeat the problem's per-trial preprocessing cache: standalone timings.
    solve_ms = median_ms(problem.solve, args.repeats, trial.replace)
    fisher_ms = median_ms(
        lambda t: fisher_information(t, sim.truth.j1, sim.truth.j2, problem=problem),
        args.repeats,
        trial.replace,
    )
    problem.solve(trial)
    cached_ms = median_ms(
        lambda t: fisher_information(t, sim.truth.j1, sim.truth.j2, problem=problem),
        args.repeats,
        lambda: trial,
    )
    print(
        f"N = {trial.n_samples}: Fisher information {fisher_ms:.1f} ms standalone (target < 50 ms), "
        f"{cached_ms:.1f} ms after a solve of the same trial (preprocessing reused); "
        f"one solve {solve_ms:.1f} ms"
    )

    paper = simulate_named("horizontal_plane_sequential", seed=1)
    landscape_ms = median_ms(lambda t: error_landscape(t, grid_deg=10, decimate=10), 3, lambda: paper.trial)
    samples = -(-paper.trial.n_samples // 10)
    print(
        f"paper landscape: 10 deg grid, {samples} samples after decimation by 10: {landscape_ms:.0f} ms "
        "(target <= 1000 ms)"
    )


if __name__ == "__main__":
    main()
