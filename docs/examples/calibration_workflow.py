"""The whole workflow on simulated data: design a protocol, record it, estimate, analyse.

Run: ``python docs/examples/calibration_workflow.py [--out protocol.png]``. It

1. proposes the shortest calibration protocol that identifies the axes to 1 deg (1 sigma) for any
   sensor mounting (``design.propose``),
2. simulates one recording of it with realistic MEMS sensors (noise, biases, lever arms),
3. estimates the axes (``estimation.HingeAxisProblem``), and
4. asks the analysis why the result can be trusted (``analysis.identifiability``,
   ``analysis.fisher_information``),

and ends with a sanity check against the simulator's truth. With ``--out`` it saves the figure of the
protocol's expected signals.
"""

from __future__ import annotations

import argparse

import numpy as np

from analysis import fisher_information, identifiability
from design import plot_protocol, propose, simulate
from design.simulator import SensorModel
from estimation import HingeAxisProblem
from estimation.geometry import axis_angle_deg


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="save the protocol figure here (PNG)")
    args = parser.parse_args()

    proposal = propose(target_deg=1.0, n_mountings=4, seed=0)
    print(proposal.summary())
    print(proposal.protocol.instructions())

    sim = simulate(proposal.protocol.to_motion(seed=3), sensor=SensorModel.typical_mems(), seed=3)
    problem = HingeAxisProblem()
    estimate = problem.solve(sim.trial)
    print(estimate.summary())
    print(identifiability(sim.trial, estimate, problem=problem).summary())
    print(fisher_information(sim.trial, estimate.j1, estimate.j2, problem=problem).summary())

    errors = [axis_angle_deg(estimate.j1, sim.truth.j1), axis_angle_deg(estimate.j2, sim.truth.j2)]
    print(f"errors against the truth: j1 {errors[0]:.3f} deg, j2 {errors[1]:.3f} deg")

    if args.out:
        import matplotlib

        matplotlib.use("Agg")
        artists = plot_protocol(proposal.protocol)
        figure = artists["axes"][0].figure
        figure.savefig(args.out, dpi=100)
        matplotlib.pyplot.close(figure)

    # Sanity check: the designed recording is unique with the right sign pairing and meets the target.
    assert proposal.feasible
    assert estimate.identifiability == "unique"
    assert np.sign(estimate.j1 @ sim.truth.j1) == np.sign(estimate.j2 @ sim.truth.j2)
    assert max(errors) < 1.0


if __name__ == "__main__":
    main()
