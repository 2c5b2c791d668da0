"""The pairing check: a short-trial fit that a clock offset the search missed decides is not trusted."""

from __future__ import annotations

import dataclasses
import json
import warnings

import numpy as np
import pytest

from design import SensorModel, simulate_named
from estimation import EstimationOptions, HingeAxisProblem, HingeAxisWarning
from estimation.exceptions import OptionsError
from estimation.geometry import axis_angle_deg
from estimation.pairing_check import PAIRING_K_SIGMA, PAIRING_STEP_S, check_pairing, lifted_probe_shift
from estimation.time_offset import SUSPECT_COST_RATIO

RATE_HZ = 100.0


def _late(trial, samples: int):
    """IMU 2's samples delayed by ``samples`` (its sample k is the true one of k - samples)."""
    return trial.replace(gyr2=np.roll(trial.gyr2, samples, axis=0), acc2=np.roll(trial.acc2, samples, axis=0))


def _solve(problem: HingeAxisProblem, trial):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        return problem.solve(trial)


def _error_deg(estimate, truth) -> float:
    """The larger sign-agnostic axis error, degrees."""
    return max(axis_angle_deg(estimate.j1, truth.j1), axis_angle_deg(estimate.j2, truth.j2))


@pytest.fixture(scope="module")
def short_foam():
    return simulate_named(
        "random_3d", seed=3, duration_s=5.0, mount="foam", sensor=SensorModel.typical_mems()
    )


def test_a_short_trial_turned_by_a_clock_offset_is_not_identifiable(short_foam):
    """5 s of foam-mounted `random_3d` with IMU 2 100 ms late: the search found no offset and the fit
    came out `unique`, 68 deg off at a std of 2.5 deg; the cross-check could not check it. With IMU 2
    20 ms later the fit explains the gyroscopes better (0.83 of the RMS residual) with axes 78 deg
    away: the estimate depends on the pairing. No shifted fit is clearly better (half the mean
    square), so nothing is re-paired."""
    late = _late(short_foam.trial, 10)
    unchecked = _solve(HingeAxisProblem(EstimationOptions(pairing_check=False)), late)
    assert unchecked.identifiability == "unique" and unchecked.time_offset_s is None
    assert _error_deg(unchecked, short_foam.truth) > 10.0 * max(unchecked.j1_std_deg, unchecked.j2_std_deg)
    checked = _solve(HingeAxisProblem(), late)
    check = checked.pairing_check
    assert checked.identifiability == "not_identifiable" and check.depends
    assert checked.time_offset_s is None and check.candidate is None
    decisive = check.decisive
    assert decisive.shift_s > 0.0 and decisive.gyr_rms_ratio < 1.0
    assert max(decisive.angle_deg) > PAIRING_K_SIGMA * max(unchecked.j1_std_deg, unchecked.j2_std_deg)
    assert "depends on how the two IMUs' samples are paired" in checked.reasons[1]
    assert "time_offset_s=0" in checked.reasons[1]
    assert "dependence on the pairing of the samples" in checked.reasons[0]
    assert checked.j1_std_deg is None and checked.alternative is None
    # The shifts tried: 20 ms either way, then on in 20 ms steps while the fits improve (to +40 ms),
    # and the shift where the least cost over all axes is lowest (+180 ms).
    shifts = [round(p.shift_s * RATE_HZ) for p in check.probes]
    assert shifts == [-2, 2, 4, 18]
    data = json.loads(json.dumps(checked.to_dict()))
    assert data["pairing_check"]["depends"] is True
    assert len(data["pairing_check"]["probes"]) == len(check.probes)
    assert "Pairing check: fitted again with IMU 2 shifted by" in checked.summary()


def test_a_shifted_fit_that_is_clearly_better_re_pairs_the_trial():
    """5 s of skin-mounted `random_3d` with IMU 2 100 ms late: `unique` 21 deg off at a std of 2.3
    deg unchecked. The fits with IMU 2 later explain the gyroscopes ever better, to 0.54 of the RMS
    residual at +120 ms (0.29 of the mean square): the offset is placed at those axes, kept, and the
    axes come out within their std of the truth."""
    sim = simulate_named("random_3d", seed=3, duration_s=5.0, mount="skin", sensor=SensorModel.typical_mems())
    late = _late(sim.trial, 10)
    unchecked = _solve(HingeAxisProblem(EstimationOptions(pairing_check=False)), late)
    assert _error_deg(unchecked, sim.truth) > 5.0 * max(unchecked.j1_std_deg, unchecked.j2_std_deg)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        repaired = HingeAxisProblem().solve(late)
    assert repaired.identifiability == "unique" and repaired.pairing_check is None
    assert repaired.time_offset_s == pytest.approx(0.1, abs=0.03)
    assert _error_deg(repaired, sim.truth) < max(repaired.j1_std_deg, repaired.j2_std_deg)
    messages = [str(w.message) for w in caught if issubclass(w.category, HingeAxisWarning)]
    assert sum("clocks are offset" in m for m in messages) == 1
    assert not any("depends on how" in m for m in messages)  # the check's own reason is not given


def test_an_estimate_that_is_not_identifiable_is_re_paired_by_a_clearly_better_fit():
    """5 s of skin-mounted `fast` with IMU 2 100 ms late: `not_identifiable` without the check (no
    offset found). A fit with IMU 2 shifted explains the gyroscopes clearly better, the offset is
    placed at its axes and kept, and the axes come out within their std of the truth."""
    sim = simulate_named("fast", seed=1, duration_s=5.0, mount="skin", sensor=SensorModel.typical_mems())
    late = _late(sim.trial, 10)
    unchecked = _solve(HingeAxisProblem(EstimationOptions(pairing_check=False)), late)
    assert unchecked.identifiability == "not_identifiable" and unchecked.time_offset_s is None
    repaired = _solve(HingeAxisProblem(), late)
    assert repaired.identifiability != "not_identifiable"
    assert repaired.time_offset_s == pytest.approx(0.1, abs=0.01)
    assert _error_deg(repaired, sim.truth) < max(repaired.j1_std_deg, repaired.j2_std_deg)


def test_a_re_pairing_that_leaves_the_axes_unidentified_is_not_kept():
    """Rigid `gait` with gyroscope axes x and y of IMU 2 exchanged: `not_identifiable`. A fit with IMU
    2 shifted by 100 ms explains the gyroscopes clearly better but does not identify the axes either;
    re-pairing by it would only add an offset nothing confirms."""
    sim = simulate_named("gait", seed=0, sensor=SensorModel.typical_mems())
    exchanged = sim.trial.replace(gyr2=sim.trial.gyr2 @ np.eye(3)[[1, 0, 2]])
    estimate = _solve(HingeAxisProblem(), exchanged)
    assert estimate.identifiability == "not_identifiable"
    assert estimate.time_offset_s is None
    assert not any("clocks are offset" in reason for reason in estimate.reasons)


def test_synchronous_clocks_given_skip_the_check(short_foam):
    late = _late(short_foam.trial, 10)
    given = _solve(HingeAxisProblem(EstimationOptions(time_offset_s=0.0)), late)
    assert given.pairing_check is None and given.identifiability == "unique"


def test_a_good_short_trial_is_checked_and_left_as_it_is():
    """8 s of skin-mounted `random_3d` with synchronous clocks: 1.4 deg off at a std of 1.9 deg. The
    fits shifted by 20 ms explain the gyroscopes worse; nothing changes."""
    sim = simulate_named("random_3d", seed=4, duration_s=8.0, mount="skin", sensor=SensorModel.typical_mems())
    checked = _solve(HingeAxisProblem(), sim.trial)
    unchecked = _solve(HingeAxisProblem(EstimationOptions(pairing_check=False)), sim.trial)
    check = checked.pairing_check
    assert check is not None and not check.depends
    assert [p.shift_s for p in check.probes] == pytest.approx([-PAIRING_STEP_S, PAIRING_STEP_S])
    assert all(p.gyr_rms_ratio > 1.0 for p in check.probes)
    np.testing.assert_array_equal(checked.j1, unchecked.j1)
    assert checked.j1_std_deg == unchecked.j1_std_deg and checked.reasons == unchecked.reasons
    assert _error_deg(checked, sim.truth) < 3.0 * max(checked.j1_std_deg, checked.j2_std_deg)


def test_the_steps_follow_the_better_fits_and_stop_at_the_reach():
    """Constructed fits: the residual falls towards +60 ms and rises beyond; the other way it rises."""
    sim = simulate_named("sequential_tilted", seed=1, duration_s=20.0, rest_s=3.0)
    base = _solve(HingeAxisProblem(), sim.trial)
    base = dataclasses.replace(base, j1_std_deg=1.0, j2_std_deg=1.0)
    rms = {-2: 1.2, 2: 0.9, 4: 0.8, 6: 0.7, 8: 0.75}
    turned = np.cross(base.j1, [0.0, 0.0, 1.0])
    turned /= np.linalg.norm(turned)
    calls = []

    def fit_shifted(k: int):
        calls.append(k)
        # At +60 ms the axis has turned by 90 deg; elsewhere it stays.
        j1 = turned if k == 6 else base.j1
        return dataclasses.replace(base, j1=j1, gyr_rms_rad_s=rms[k] * base.gyr_rms_rad_s)

    check = check_pairing(base, fit_shifted, RATE_HZ, base.n_samples)
    assert calls == [-2, 2, 4, 6, 8]
    assert check.depends and check.decisive.shift_s == pytest.approx(0.06)
    assert check.decisive.limit_deg == pytest.approx((PAIRING_K_SIGMA * np.sqrt(2.0),) * 2)
    assert [p.counts for p in check.probes] == [False, False, False, True, False]
    # Ever better fits stop at the reach (0.2 s: ten steps of 20 ms).
    calls.clear()
    rms.update({k: 1.0 - 0.01 * k for k in range(2, 22, 2)})
    check_pairing(base, fit_shifted, RATE_HZ, base.n_samples)
    assert calls == [-2, *range(2, 22, 2)]
    # ... and at a quarter of a short trial; one too short for a step gets no probes.
    calls.clear()
    check_pairing(base, fit_shifted, RATE_HZ, 40)
    assert calls == [-2, 2, 4, 6, 8, 10]
    assert check_pairing(base, fit_shifted, RATE_HZ, 7).probes == ()


def test_the_lifted_minimum_is_fitted_where_the_steps_do_not_reach_it():
    """Constructed fits: worse at 20 ms either way, so the steps stop; the shift of the lifted cost's
    minimum is fitted as well (once, and only within the reach)."""
    sim = simulate_named("sequential_tilted", seed=1, duration_s=20.0, rest_s=3.0)
    base = _solve(HingeAxisProblem(), sim.trial)
    base = dataclasses.replace(base, j1_std_deg=1.0, j2_std_deg=1.0)
    turned = np.cross(base.j1, [0.0, 0.0, 1.0])
    turned /= np.linalg.norm(turned)
    calls = []

    def fit_shifted(k: int):
        calls.append(k)
        better = k == 8
        rms = (0.6 if better else 1.2) * base.gyr_rms_rad_s
        return dataclasses.replace(base, j1=turned if better else base.j1, gyr_rms_rad_s=rms)

    check = check_pairing(base, fit_shifted, RATE_HZ, base.n_samples, lifted_shift=8)
    assert calls == [-2, 2, 8]
    assert [p.shift_s for p in check.probes] == pytest.approx([-0.02, 0.02, 0.08])
    assert check.depends and check.decisive.shift_s == pytest.approx(0.08)
    calls.clear()
    check_pairing(base, fit_shifted, RATE_HZ, base.n_samples, lifted_shift=2)  # already fitted
    assert calls == [-2, 2]
    calls.clear()
    check_pairing(base, fit_shifted, RATE_HZ, 40, lifted_shift=12)  # beyond a quarter of the trial
    assert calls == [-2, 2]


def test_the_lifted_probe_is_a_clear_minimum_inside_the_span():
    costs = np.array([1.2, 1.1, 1.0, 0.9, 0.7, 0.75, 1.0, 1.3, 1.4])  # unshifted: entry 4 of -4 .. 4
    assert lifted_probe_shift(costs) is None  # the lowest is the unshifted cost
    costs[6] = 0.5
    assert lifted_probe_shift(costs) == 2
    costs[6] = SUSPECT_COST_RATIO * costs[4] + 1e-9
    assert lifted_probe_shift(costs) is None  # not low enough
    costs[6], costs[0] = 1.0, 0.1
    assert lifted_probe_shift(costs) is None  # at the end of the span: no minimum


def test_a_fit_that_first_worsens_with_the_shift_is_re_paired_at_the_lifted_minimum():
    """5 s of skin-mounted `random_3d` with IMU 2 100 ms late: `unique` 34 deg off at a std of 2.0
    deg without the check, and the fits 20 ms either way explain the gyroscopes worse (1.22 and 1.02
    times the RMS residual), so the steps stop. The least cost over all axes is lowest at +80 ms;
    the fit there is clearly better, the offset is placed at its axes and kept, and the axes come out
    within 1.5 stds of the truth."""
    sim = simulate_named("random_3d", seed=4, duration_s=5.0, mount="skin", sensor=SensorModel.typical_mems())
    late = _late(sim.trial, 10)
    unchecked = _solve(HingeAxisProblem(EstimationOptions(pairing_check=False)), late)
    assert unchecked.time_offset_s is None
    assert _error_deg(unchecked, sim.truth) > 10.0 * max(unchecked.j1_std_deg, unchecked.j2_std_deg)
    repaired = _solve(HingeAxisProblem(), late)
    assert repaired.identifiability != "not_identifiable"
    assert repaired.time_offset_s == pytest.approx(0.1, abs=0.01)
    assert _error_deg(repaired, sim.truth) < 1.5 * max(repaired.j1_std_deg, repaired.j2_std_deg)


def test_the_option_is_checked():
    with pytest.raises(OptionsError, match="pairing_check must be True or False"):
        EstimationOptions(pairing_check="yes")


def test_the_command_line_turns_the_check_off(tmp_path, short_foam):
    from design.cli import main
    from estimation import write_trial

    path = tmp_path / "late.csv"
    write_trial(_late(short_foam.trial, 10), path)
    results = {}
    for flags in ((), ("--no-pairing-check",)):
        out = tmp_path / f"estimate{len(flags)}.json"
        assert main(["-q", "solve", str(path), "--json", str(out), *flags]) == 0
        results[flags] = json.loads(out.read_text(encoding="utf-8"))
    assert results[()]["pairing_check"]["depends"] is True
    assert results[()]["identifiability"] == "not_identifiable"
    assert results[("--no-pairing-check",)]["pairing_check"] is None
    assert results[("--no-pairing-check",)]["identifiability"] == "unique"
