"""The band check: a soft-mount fit that depends on the low-pass cutoff is not trusted (known truth)."""

from __future__ import annotations

import dataclasses
import json
import warnings

import numpy as np
import pytest

from design import SensorModel, simulate_named
from estimation import EstimationOptions, HingeAxisProblem, HingeAxisWarning
from estimation.band_check import BAND_K_SIGMA, MIN_LOW_CUTOFF_HZ, compare_bands, low_cutoff_hz
from estimation.exceptions import OptionsError
from estimation.geometry import axis_angle_deg


def _solve(problem: HingeAxisProblem, sim):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        return problem.solve(sim.trial)


def _error_deg(estimate, truth) -> float:
    """The larger sign-agnostic axis error, degrees."""
    return max(axis_angle_deg(estimate.j1, truth.j1), axis_angle_deg(estimate.j2, truth.j2))


@pytest.fixture(scope="module")
def problems():
    return HingeAxisProblem(), HingeAxisProblem(EstimationOptions(band_check=False))


def test_a_short_skin_trial_fitted_to_the_mounts_motion_is_not_identifiable(problems):
    """8 s of `random_3d` on skin: the 5 Hz rotation of the sensors on the skin outweighs the joint's,
    and the fit at the automatic 6 Hz cutoff came out `unique`, 82 deg off at a std of 2.3 deg (36
    stds). At 3 Hz the axes move by more than 60 deg: the estimate depends on the band."""
    sim = simulate_named("random_3d", seed=0, duration_s=8.0, mount="skin", sensor=SensorModel.typical_mems())
    checked, unchecked = (_solve(p, sim) for p in problems)
    assert unchecked.identifiability == "unique" and unchecked.band_check is None
    assert _error_deg(unchecked, sim.truth) > 20.0 * max(unchecked.j1_std_deg, unchecked.j2_std_deg)
    assert checked.identifiability == "not_identifiable"
    band = checked.band_check
    assert band.depends and band.low_cutoff_hz == pytest.approx(0.5 * band.cutoff_hz)
    assert min(band.angle_deg) > 3.0 * max(band.limit_deg)  # far beyond the limit, not at its edge
    assert "depends on the frequency band" in checked.reasons[1]
    assert "dependence on the frequency band" in checked.reasons[0]
    assert checked.j1_std_deg is None and checked.alternative is None


def test_a_good_soft_mount_trial_is_checked_and_left_as_it_is(problems):
    """40 s of `random_3d` on foam: the hinge model is violated (the wobble), so the check runs; the
    fits at 6 and 3 Hz agree within a fraction of their stds and nothing else changes."""
    sim = simulate_named("random_3d", seed=0, mount="foam", sensor=SensorModel.typical_mems())
    checked, unchecked = (_solve(p, sim) for p in problems)
    band = checked.band_check
    assert band is not None and not band.depends
    assert max(a / limit for a, limit in zip(band.angle_deg, band.limit_deg, strict=True)) < 0.5
    assert checked.identifiability == unchecked.identifiability == "unique"
    np.testing.assert_array_equal(checked.j1, unchecked.j1)
    assert checked.j1_std_deg == unchecked.j1_std_deg and checked.reasons == unchecked.reasons
    assert _error_deg(checked, sim.truth) < 3.0 * max(checked.j1_std_deg, checked.j2_std_deg)
    data = json.loads(json.dumps(checked.to_dict()))
    assert data["band_check"]["angle_deg"] == pytest.approx(list(band.angle_deg))
    assert "Band check: fitted again at 3 Hz" in checked.summary()


def test_data_that_fit_the_hinge_model_are_not_checked(problems):
    sim = simulate_named("sequential_tilted", seed=1, duration_s=20.0, rest_s=3.0)
    estimate = _solve(problems[0], sim)
    assert estimate.band_check is None and estimate.identifiability == "unique"


def test_the_comparison_against_the_combined_stds():
    sim = simulate_named("sequential_tilted", seed=1, duration_s=20.0, rest_s=3.0)
    base = _solve(HingeAxisProblem(), sim)
    base = dataclasses.replace(base, lowpass_hz=6.0, j1_std_deg=1.0, j2_std_deg=1.0)
    turn = np.radians(3.0 * np.hypot(1.0, 2.0) + 0.1)  # just beyond the limit with a std of 2 deg
    axis = np.cross(base.j1, [0.0, 0.0, 1.0])
    axis /= np.linalg.norm(axis)
    moved = base.j1 * np.cos(turn) + np.cross(axis, base.j1) * np.sin(turn)
    low = dataclasses.replace(base, j1=moved, j1_std_deg=2.0, j2_std_deg=2.0)
    check = compare_bands(base, low, 3.0)
    assert check.depends and check.angle_deg[1] == pytest.approx(0.0, abs=1e-6)
    assert check.limit_deg == pytest.approx((BAND_K_SIGMA * np.hypot(1.0, 2.0),) * 2)
    assert not compare_bands(base, dataclasses.replace(low, j1_std_deg=2.2), 3.0).depends
    # A second fit that does not identify the axes: only the estimate's own std sets the limit.
    lost = dataclasses.replace(low, identifiability="not_identifiable", j1_std_deg=None, j2_std_deg=None)
    assert compare_bands(base, lost, 3.0).depends and compare_bands(base, lost, 3.0).limit_deg is None
    assert not compare_bands(base, dataclasses.replace(lost, j1=base.j1), 3.0).depends


def test_low_cutoff_and_option():
    assert low_cutoff_hz(None) is None
    assert low_cutoff_hz(2.0 * MIN_LOW_CUTOFF_HZ) == MIN_LOW_CUTOFF_HZ
    assert low_cutoff_hz(2.0 * MIN_LOW_CUTOFF_HZ - 0.01) is None
    with pytest.raises(OptionsError, match="band_check must be True or False"):
        EstimationOptions(band_check="yes")


def test_the_command_line_runs_the_check_and_turns_it_off(tmp_path):
    from design.cli import main
    from estimation import write_trial

    sim = simulate_named("random_3d", seed=0, duration_s=8.0, mount="skin", sensor=SensorModel.typical_mems())
    path = tmp_path / "short.csv"
    write_trial(sim.trial, path)
    results = {}
    for flags in ((), ("--no-band-check",)):
        out = tmp_path / f"estimate{len(flags)}.json"
        assert main(["-q", "solve", str(path), "--json", str(out), *flags]) == 0
        results[flags] = json.loads(out.read_text(encoding="utf-8"))
    assert results[()]["identifiability"] == "not_identifiable"
    assert results[()]["band_check"]["depends"] is True
    assert results[("--no-band-check",)]["band_check"] is None
    assert results[("--no-band-check",)]["identifiability"] != "not_identifiable"


def test_a_fit_re_paired_by_the_clock_offset_search_is_checked_as_with_the_offset_given(problems):
    """Skin-mounted `random_3d` with IMU 2 100 ms late: the search re-pairs it (to a fraction of a
    sample) and the re-paired fit, not the one of the samples as they came, is the one checked."""
    sim = simulate_named("random_3d", seed=0, mount="skin", sensor=SensorModel.typical_mems())
    late = sim.trial.replace(
        gyr2=np.roll(sim.trial.gyr2, 10, axis=0), acc2=np.roll(sim.trial.acc2, 10, axis=0)
    )
    found = _solve(problems[0], dataclasses.replace(sim, trial=late))
    assert found.time_offset_s == pytest.approx(0.1, abs=0.015)
    given = HingeAxisProblem(EstimationOptions(time_offset_s=found.time_offset_s))
    expected = _solve(given, dataclasses.replace(sim, trial=late))
    assert found.band_check is not None and not found.band_check.depends
    assert found.band_check == expected.band_check
    assert found.j1_std_deg == pytest.approx(expected.j1_std_deg, rel=1e-12)
