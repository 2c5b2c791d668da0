"""The paper's error landscape (docs/theory.md section 5): readings, exactness, validation, plotting."""

from __future__ import annotations

import itertools
import json
import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from analysis.debiased import debiased_gyros  # noqa: E402
from analysis.landscape import (  # noqa: E402
    FLAT,
    SIGN_PAIRING,
    SINGLE_MINIMUM,
    Landscape,
    axis_pair_distance_deg,
    error_landscape,
)
from analysis.landscape_plot import LandscapeArtists, display_phi2, plot_landscape  # noqa: E402
from design.simulator import SensorModel, simulate_named  # noqa: E402
from estimation import ExcitationWarning, OptionsError, Trial, identify  # noqa: E402
from estimation.geometry import axis_angle_deg, spherical_to_unit  # noqa: E402
from estimation.residuals import acc_residual, gyro_residual_norm  # noqa: E402

GRID_DEG = 10.0
SEEDS = (3, 11)  # realistic noise (the simulator's default SensorModel), different mountings


def _landscape(name: str, seed: int) -> tuple[Landscape, object]:
    sim = simulate_named(name, seed=seed)
    return error_landscape(sim.trial, j1=sim.truth.j1, j2=sim.truth.j2), sim


@pytest.fixture(scope="module", params=SEEDS)
def paper(request):
    """The paper's three experiments (fixed, vertical plane, horizontal sequential) at one seed."""
    return {
        name: _landscape(name, request.param)
        for name in ("fixed", "vertical_plane", "horizontal_plane_sequential")
    }


# ------------------------------------------------------------------------------------------------
# the paper's three readings


def test_fixed_joint_is_flat(paper):
    land, _ = paper["fixed"]
    assert land.verdict_hint == FLAT
    assert land.minima == ()
    assert land.flatness < land.flat_threshold


@pytest.mark.parametrize("seed", [0, 1])
def test_fixed_joint_with_mems_biases_is_flat_once_de_biased(seed):
    """A typical MEMS gyroscope's biases (0.01-0.02 rad/s) break the rigid-body symmetry the flat map
    rests on: these two seeds read as a single minimum with the biases left in. Removed as the report
    removes them (the estimator's rest-phase biases), the map is flat."""
    sim = simulate_named("fixed", seed=seed, sensor=SensorModel.typical_mems())
    with pytest.warns(ExcitationWarning, match="did not move"):
        estimate = identify(sim.trial)
    gyr1, gyr2 = debiased_gyros(sim.trial, estimate)
    raw = error_landscape(sim.trial, grid_deg=GRID_DEG)
    land = error_landscape(sim.trial.replace(gyr1=gyr1, gyr2=gyr2), grid_deg=GRID_DEG)
    assert raw.flatness > land.flatness
    assert land.verdict_hint == FLAT


def test_vertical_plane_has_two_minima_half_a_turn_apart_in_phi2(paper):
    land, sim = paper["vertical_plane"]
    assert land.verdict_hint == SIGN_PAIRING
    assert len(land.minima) == 2
    a, b = land.minima
    step = math.radians(GRID_DEG)
    dphi = abs((b.phi2_rad - a.phi2_rad + math.pi) % (2 * math.pi) - math.pi)
    assert abs(dphi - math.pi) <= 2 * step
    assert abs(a.theta2_rad + b.theta2_rad - math.pi) <= 2 * step  # -j2 = (pi - theta2, phi2 + pi)
    # both are the true axis (up to sign) with the same j1: (j1, j2) and (j1, -j2)
    for m in (a, b):
        assert axis_angle_deg(m.j2, sim.truth.j2) <= GRID_DEG
        assert axis_angle_deg(m.j1, sim.truth.j1) <= GRID_DEG
    assert axis_pair_distance_deg(a.j1, a.j2, b.j1, -b.j2) <= 2 * GRID_DEG
    assert abs(a.value - b.value) <= 0.15 * float(np.ptp(land.e_min))


def test_horizontal_sequential_has_one_minimum_at_the_truth(paper):
    land, sim = paper["horizontal_plane_sequential"]
    assert land.verdict_hint == SINGLE_MINIMUM
    assert len(land.minima) == 1
    (m,) = land.minima
    assert m.index == land.global_min.index
    # sign-aware: the minimum is (j1, j2) up to the global sign, not the sign-flipped pairing
    assert axis_pair_distance_deg(m.j1, m.j2, sim.truth.j1, sim.truth.j2) <= GRID_DEG
    assert land.truth_offset_deg <= GRID_DEG


@pytest.mark.parametrize("name", ["horizontal_plane_sequential", "vertical_plane"])
def test_truth_is_at_least_as_low_as_the_grid_minimum(paper, name):
    land, _ = paper[name]
    assert land.e_true is not None
    assert land.e_true <= land.global_min.value + 1e-12


@pytest.mark.parametrize("name", ["fixed", "vertical_plane", "horizontal_plane_sequential"])
def test_e_is_normalised(paper, name):
    land, _ = paper[name]
    assert land.e.shape == (18, 18, 18, 36)
    assert land.e_min.shape == (18, 36)
    assert land.e.min() >= 0.0
    assert land.e.max() == pytest.approx(1.0, abs=1e-15)
    assert np.array_equal(land.e_min, land.e.min(axis=(0, 1)))
    assert land.n_samples == 601  # 60 s at 100 Hz, every tenth sample


def test_argmin_is_consistent(paper):
    land, _ = paper["horizontal_plane_sequential"]
    i_t1 = np.rint(land.argmin_theta1_rad / math.radians(GRID_DEG)).astype(int)
    i_p1 = np.rint(land.argmin_phi1_rad / math.radians(GRID_DEG)).astype(int)
    i_t2, i_p2 = np.indices(land.e_min.shape)
    assert np.array_equal(land.e[i_t1, i_p1, i_t2, i_p2], land.e_min)
    g = land.global_min
    assert land.e[g.index1 + g.index] == g.value == land.e_min.min()
    assert np.allclose(g.j2, spherical_to_unit(g.theta2_rad, g.phi2_rad))


def test_truth_is_moved_into_the_j1_hemisphere():
    sim = simulate_named("random_3d", seed=3, duration_s=4.0, rest_s=1.0)
    j1, j2 = sim.truth.j1, sim.truth.j2
    a = error_landscape(sim.trial, grid_deg=30, j1=j1, j2=j2)
    b = error_landscape(sim.trial, grid_deg=30, j1=-j1, j2=-j2)
    assert np.allclose(a.true_j1, b.true_j1) and np.allclose(a.true_j2, b.true_j2)
    assert a.true_j1[1] >= 0.0
    assert a.e_true == pytest.approx(b.e_true, abs=1e-14)


# ------------------------------------------------------------------------------------------------
# exactness: the vectorised computation against a plain loop over docs/theory.md section 5


def _reference(trial: Trial, grid_deg: float, decimate: int) -> tuple[np.ndarray, float, float]:
    n = round(180 / grid_deg)
    step = math.radians(grid_deg)
    t = np.arange(n) * step
    w1, w2 = trial.gyr1[::decimate], trial.gyr2[::decimate]
    a1, a2 = trial.acc1[::decimate], trial.acc2[::decimate]
    h1 = {}
    h2 = {}
    for it1, ip1, it2, ip2 in itertools.product(range(n), range(n), range(n), range(2 * n)):
        j1 = spherical_to_unit(t[it1], t[ip1])
        j2 = spherical_to_unit(t[it2], ip2 * step)
        h1[it1, ip1, it2, ip2] = np.abs(gyro_residual_norm(w1, w2, j1, j2))
        h2[it1, ip1, it2, ip2] = np.abs(acc_residual(a1, a2, j1, j2))
    scale1 = max(float(v.max()) for v in h1.values())  # max over samples and grid
    scale2 = max(float(v.max()) for v in h2.values())
    e_tilde = np.zeros((n, n, n, 2 * n))
    for key in h1:
        e_tilde[key] = np.sum(h1[key] / scale1 + h2[key] / scale2)
    return e_tilde / e_tilde.max(), scale1, scale2


@pytest.mark.parametrize("name", ["random_3d", "vertical_plane"])
def test_vectorised_equals_reference_loop(name):
    sim = simulate_named(name, seed=5, duration_s=6.0, rest_s=1.0)
    land = error_landscape(sim.trial, grid_deg=45, decimate=7)
    e_ref, scale1, scale2 = _reference(sim.trial, 45, 7)
    assert land.e.shape == e_ref.shape == (4, 4, 4, 8)
    assert np.max(np.abs(land.e - e_ref)) <= 1e-12
    assert land.gyro_scale_rad_s == pytest.approx(scale1, rel=1e-12)
    assert land.acc_scale_m_s2 == pytest.approx(scale2, rel=1e-12)
    assert np.max(np.abs(land.e_min - e_ref.min(axis=(0, 1)))) <= 1e-12


def test_e_true_matches_the_formula():
    sim = simulate_named("random_3d", seed=2, duration_s=6.0, rest_s=1.0)
    j1, j2 = sim.truth.j1, sim.truth.j2
    land = error_landscape(sim.trial, grid_deg=30, decimate=3, j1=j1, j2=j2)
    w1, w2, a1, a2 = (x[::3] for x in (sim.trial.gyr1, sim.trial.gyr2, sim.trial.acc1, sim.trial.acc2))
    e_tilde = (
        np.sum(np.abs(gyro_residual_norm(w1, w2, j1, j2))) / land.gyro_scale_rad_s
        + np.sum(np.abs(acc_residual(a1, a2, j1, j2))) / land.acc_scale_m_s2
    )
    assert land.e_true == pytest.approx(e_tilde / land.e_tilde_max, rel=1e-12)


def test_no_rotation_leaves_the_gyroscope_term_out():
    rng = np.random.default_rng(0)
    n = 200
    acc1 = np.tile([0.0, 0.0, 9.81], (n, 1)) + 0.01 * rng.standard_normal((n, 3))
    acc2 = np.tile([0.0, 9.81, 0.0], (n, 1)) + 0.01 * rng.standard_normal((n, 3))
    zeros = np.zeros((n, 3))
    trial = Trial(acc1=acc1, gyr1=zeros, acc2=acc2, gyr2=zeros, sampling_rate_hz=100.0)
    with pytest.warns(ExcitationWarning, match="gyroscope residual is zero"):
        land = error_landscape(trial, grid_deg=30)
    assert land.gyro_scale_rad_s == 0.0
    assert np.isfinite(land.e).all() and land.e.max() == pytest.approx(1.0)


# ------------------------------------------------------------------------------------------------
# validation


@pytest.fixture(scope="module")
def short_trial():
    return simulate_named("random_3d", seed=0, duration_s=2.0, rest_s=0.5).trial


@pytest.mark.parametrize("grid_deg", [0, -10, 7, 100, 1, "10", True, float("nan"), None])
def test_bad_grid_deg_is_rejected(short_trial, grid_deg):
    with pytest.raises(OptionsError, match="grid_deg"):
        error_landscape(short_trial, grid_deg=grid_deg)


@pytest.mark.parametrize("decimate", [0, -1, 2.5, True, "10", None, 10_000])
def test_bad_decimate_is_rejected(short_trial, decimate):
    with pytest.raises(OptionsError, match="decimate"):
        error_landscape(short_trial, grid_deg=45, decimate=decimate)


def test_numpy_integers_are_accepted(short_trial):
    land = error_landscape(short_trial, grid_deg=np.int64(45), decimate=np.int32(5))
    assert land.decimate == 5 and land.grid_deg == 45.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"j1": [0.0, 0.0, 1.0]}, "j2 is missing"),
        ({"j2": [0.0, 0.0, 1.0]}, "j1 is missing"),
        ({"j1": [0.0, 1.0], "j2": [0.0, 0.0, 1.0]}, "j1"),
        ({"j1": [0.0, 0.0, 1.0], "j2": [0.0, 0.0, 0.0]}, "j2"),
        ({"j1": [0.0, np.nan, 1.0], "j2": [0.0, 0.0, 1.0]}, "j1"),
        ({"j1": [0.0, 0.0, 1.0], "j2": "z"}, "j2"),
    ],
)
def test_bad_true_axes_are_rejected(short_trial, kwargs, match):
    with pytest.raises(OptionsError, match=match):
        error_landscape(short_trial, grid_deg=45, **kwargs)


def test_trial_must_be_a_trial():
    with pytest.raises(TypeError, match="trial"):
        error_landscape(np.zeros((100, 12)))


def test_results_are_read_only_and_serialisable(paper):
    land, _ = paper["vertical_plane"]
    with pytest.raises(ValueError):
        land.e_min[0, 0] = 0.0
    with pytest.raises(ValueError):
        land.minima[0].j2[0] = 0.0
    data = json.loads(json.dumps(land.to_dict()))
    assert data["verdict_hint"] == SIGN_PAIRING
    assert len(data["minima"]) == 2
    assert np.array_equal(np.array(data["e_min"]), land.e_min)
    text = land.summary()
    assert "two minima (sign pairing)" in text and "minimum 2" in text and "truth" in text


# ------------------------------------------------------------------------------------------------
# plotting (headless)


def test_display_phi2_range():
    phi = np.linspace(-10.0, 10.0, 1001)
    shown = display_phi2(phi)
    assert shown.min() >= -math.pi / 4 and shown.max() < 7 * math.pi / 4
    assert np.allclose(np.cos(shown), np.cos(phi)) and np.allclose(np.sin(shown), np.sin(phi))
    assert display_phi2(7 * math.pi / 4) == pytest.approx(-math.pi / 4)


def test_plot_landscape_headless(paper, tmp_path):
    land, _ = paper["vertical_plane"]
    artists = plot_landscape(land, title="vertical plane")
    try:
        assert isinstance(artists, LandscapeArtists)
        assert artists.colorbar is not None and "e_min" in artists.colorbar.ax.get_ylabel()
        assert len(artists.minima) == 3  # two distinct minima and the global-minimum cross
        assert len(artists.truth) == 4  # dashed lines through j2 and -j2
        labels = [t.get_text() for t in artists.legend.get_texts()]
        assert "true j2" in labels and any("-j2" in label for label in labels)
        ax = artists.ax
        assert "deg" in ax.get_xlabel() and "deg" in ax.get_ylabel()
        assert ax.get_xlim() == pytest.approx((-45.0, 315.0))
        x, y = artists.minima[0].get_data()
        assert -45.0 <= x[0] < 315.0 and 0.0 <= y[0] < 180.0
        out = tmp_path / "landscape.png"
        ax.figure.savefig(out)
        assert out.stat().st_size > 1000
    finally:
        plt.close("all")


def test_plot_into_given_axes_with_shared_scale(paper):
    land, _ = paper["fixed"]
    fig, ax = plt.subplots()
    try:
        artists = plot_landscape(
            land, ax=ax, true_j2=[0.0, 0.0, 1.0], vmin=0.0, vmax=1.0, colorbar=False, legend=False
        )
        assert artists.ax is ax and artists.colorbar is None and artists.legend is None
        assert artists.mesh.get_clim() == (0.0, 1.0)
        assert len(artists.minima) == 1  # flat: only the global-minimum cross
        assert len(artists.truth) == 4
    finally:
        plt.close(fig)


def test_plot_rejects_other_objects():
    with pytest.raises(TypeError, match="landscape"):
        plot_landscape(np.zeros((18, 36)))
