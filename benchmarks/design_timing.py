"""Timing of the design layer's simulation path: command shaping, motion evaluation, soft-mount simulation.

Run from the repository root::

    python benchmarks/design_timing.py

Each line is a median over repeats after a warm-up call, next to a baseline measured in the same
process:

1. ``shape_commands`` of a 100 s, 100-command, 3-channel sequence (the long protocols of the
   designer's level search) against ``control.forced_response`` simulating the same grid directly,
   which the superposition replaces on grids longer than the settling time; and the largest
   difference between the two, relative to each state's range.
2. ``Motion.evaluate`` of the example protocol on the 1 kHz internal grid of the soft-mount
   simulator (``ShapedSignal`` by Horner's rule, ``product_kinematics``), against one estimator solve
   of a trial of the same protocol.
3. ``simulate`` of the example protocol on foam mounts (the designer's unit of work, eight per
   prediction), against the same solve.
"""

from __future__ import annotations

import os

from timing_support import median_ms, timing_arguments


def main() -> None:
    args = timing_arguments(__doc__.splitlines()[0], repeats=5)

    import control
    import numpy as np

    from design.command_shaping import _block_filter, shape_commands
    from design.mount_dynamics import internal_factor
    from design.protocol import example_protocol
    from design.simulator import simulate
    from estimation import HingeAxisProblem

    print(f"design timing: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    rng = np.random.default_rng(0)
    times = np.sort(np.concatenate([[0.0], rng.uniform(0.0, 95.0, 99)]))
    levels = rng.uniform(-1.0, 1.0, (times.size, 3))
    wn, initial = 10.0, np.array([0.1, 0.2, 0.3])

    def shaped():
        return shape_commands(times, levels, natural_frequency_rad_s=wn, stop_s=101.0, initial_level=initial)

    response = shaped()
    x0 = np.zeros((3, 4))
    x0[:, 0] = initial

    def direct():
        system = _block_filter(wn, 4, 3)
        return control.forced_response(system, response.time_s, response.command.T, initial_state=x0.ravel())

    states = np.asarray(direct().states).T.reshape(response.states.shape)
    scale = np.max(np.abs(states), axis=(0, 1))
    difference = float(np.max(np.max(np.abs(response.states - states), axis=(0, 1)) / scale))
    shaped_ms, direct_ms = median_ms(shaped, args.repeats), median_ms(direct, max(1, args.repeats // 2))
    print(
        f"shape_commands, 100 s, 100 commands, 3 channels: {shaped_ms:.0f} ms; control.forced_response "
        f"of the whole grid {direct_ms:.0f} ms (ratio {direct_ms / shaped_ms:.1f}x); largest difference "
        f"{difference:.1e} of a state's range"
    )

    protocol = example_protocol()
    motion = protocol.to_motion(seed=1)
    sim = simulate(motion, seed=1, mount="foam")
    problem = HingeAxisProblem()
    solve_ms = median_ms(lambda: problem.solve(sim.trial.replace()), args.repeats)
    rate = sim.trial.sampling_rate_hz
    fine = np.arange((sim.trial.n_samples - 1) * internal_factor(rate) + 1) / (rate * internal_factor(rate))
    evaluate_ms = median_ms(lambda: motion.evaluate(fine), args.repeats)
    simulate_ms = median_ms(lambda: simulate(motion, seed=1, mount="foam"), args.repeats)
    print(
        f"example protocol ({protocol.duration_s:.1f} s, {sim.trial.n_samples} samples at {rate:g} Hz): "
        f"one solve on foam mounts {solve_ms:.0f} ms (baseline)"
    )
    print(
        f"  Motion.evaluate on the {fine.size}-point internal grid: {evaluate_ms:.1f} ms "
        f"({evaluate_ms / solve_ms:.2f} solves)"
    )
    print(f"  simulate on foam mounts: {simulate_ms:.1f} ms ({simulate_ms / solve_ms:.2f} solves)")


if __name__ == "__main__":
    main()
