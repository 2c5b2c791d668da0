"""The paper's three error landscapes (Nowka, Kok, Seel, ECC 2019, Figures 3-5; docs/theory.md section 5).

Simulates the three experiments at 100 Hz with realistic sensor noise (40 s of motion with 10 s of
rest before and after, angular rates below 2 rad/s, accelerations below 2 m/s^2):

1. fixed joint: both segments move as one rigid body (docs/theory.md, R1) -> flat map;
2. simultaneous motion in a vertical plane, axis horizontal (R4) -> two minima, j2 and -j2, a half
   turn apart in phi2;
3. sequential motion in a horizontal plane, axis vertical (R3) -> one distinct minimum at the truth.

computes the landscapes on the paper's 10-degree grid with every tenth sample, draws them side by
side with a shared colour scale, saves the figure and checks the three readings.

Run from the repository root::

    python docs/examples/paper_figures.py --out docs/images/paper_landscapes.png
"""

from __future__ import annotations

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")  # the example only writes a file

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.landscape import (  # noqa: E402
    FLAT,
    SIGN_PAIRING,
    SINGLE_MINIMUM,
    axis_pair_distance_deg,
    error_landscape,
)
from analysis.landscape_plot import plot_landscape  # noqa: E402
from design.simulator import simulate_named  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[2]
DEFAULT_OUT = REPO / "docs" / "images" / "paper_landscapes.png"
SEED = 1
EXPERIMENTS = (
    ("fixed", "fixed joint"),
    ("vertical_plane", "simultaneous, vertical plane"),
    ("horizontal_plane_sequential", "sequential, horizontal plane"),
)


def check_paper_conditions(sim) -> None:
    """The simulated trial matches the paper's protocol (100 Hz, 10 + 40 + 10 s, slow)."""
    trial, clean = sim.trial, sim.truth.clean
    assert trial.sampling_rate_hz == 100.0
    assert sim.truth.duration_s == 40.0 and sim.truth.rest_s == 10.0
    for gyr in (clean.gyr1, clean.gyr2):
        assert np.linalg.norm(gyr, axis=1).max() < 2.0  # rad/s
    for acc in (clean.sensor_acceleration1_m_s2, clean.sensor_acceleration2_m_s2):
        assert np.linalg.norm(acc, axis=1).max() < 2.0  # m/s^2, without gravity


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=DEFAULT_OUT, help="output image (PNG)")
    args = parser.parse_args(argv)

    landscapes = []
    for name, label in EXPERIMENTS:
        sim = simulate_named(name, seed=SEED)
        check_paper_conditions(sim)
        land = error_landscape(sim.trial, grid_deg=10, decimate=10, j1=sim.truth.j1, j2=sim.truth.j2)
        landscapes.append(land)
        offsets = [axis_pair_distance_deg(m.j1, m.j2, land.true_j1, land.true_j2) for m in land.minima]
        nearest = f"nearest {min(offsets):.1f} deg from the truth" if offsets else "no minimum to compare"
        count = f"{len(land.minima)} distinct minim{'um' if len(land.minima) == 1 else 'a'}"
        print(
            f"{label}: {count} ({land.verdict_hint}), flatness {land.flatness:.3f}, {nearest}; "
            f"{land.n_axis_pairs} axis pairs x {land.n_samples} samples in {land.elapsed_s:.2f} s"
        )

    vmin = min(float(land.e_min.min()) for land in landscapes)
    vmax = max(float(land.e_min.max()) for land in landscapes)
    fig, axes = plt.subplots(1, 3, figsize=(14.0, 4.4), sharey=True, layout="constrained")
    for ax, land, (_, label) in zip(axes, landscapes, EXPERIMENTS, strict=True):
        artists = plot_landscape(
            land, ax=ax, title=f"{label}\n{land.verdict_hint}", vmin=vmin, vmax=vmax, colorbar=False
        )
    for ax in axes[1:]:
        ax.set_ylabel("")
    bar = fig.colorbar(artists.mesh, ax=axes, shrink=0.9, fraction=0.03, pad=0.01)
    bar.set_label("reduced error e_min (dimensionless)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    plt.close(fig)
    print(f"saved {args.out}")

    # sanity check: the paper's three readings
    fixed, vertical, sequential = landscapes
    assert fixed.verdict_hint == FLAT and not fixed.minima, fixed.summary()
    assert vertical.verdict_hint == SIGN_PAIRING and len(vertical.minima) == 2, vertical.summary()
    a, b = vertical.minima
    dphi = abs((b.phi2_rad - a.phi2_rad + np.pi) % (2.0 * np.pi) - np.pi)  # wrapped to [0, pi]
    assert abs(dphi - np.pi) <= np.radians(2.0 * vertical.grid_deg), np.degrees(dphi)
    assert min(axis_pair_distance_deg(m.j1, m.j2, vertical.true_j1, vertical.true_j2) for m in (a, b)) <= 10.0
    assert sequential.verdict_hint == SINGLE_MINIMUM and len(sequential.minima) == 1, sequential.summary()
    assert sequential.truth_offset_deg <= sequential.grid_deg, sequential.truth_offset_deg
    assert args.out.stat().st_size > 10_000


if __name__ == "__main__":
    main()
