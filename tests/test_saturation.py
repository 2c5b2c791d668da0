"""Values at a sensor's range limit are found and the samples around them left out of the fit."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from design import SensorModel, simulate_named
from estimation import EstimationOptions, HingeAxisError, HingeAxisProblem, identify
from estimation.exceptions import DataWarning, OptionsError
from estimation.geometry import axis_angle_deg
from estimation.saturation import (
    MIN_ACC_LIMIT_M_S2,
    column_extremes,
    exclusion_reach,
    find_saturation,
)


def _stacked(seed: int = 0, n: int = 500) -> np.ndarray:
    rng = np.random.default_rng(seed)
    stacked = rng.normal(0.0, 1.0, (n, 12))
    stacked[:, 6:] += 9.81 / np.sqrt(3.0)
    return stacked


def test_a_repeated_extreme_beyond_the_floor_is_a_range_limit():
    stacked = _stacked()
    assert find_saturation(stacked) is None  # continuous values: every extreme is reached once
    stacked[[10, 11, 12, 200], 2] = 3.5  # gyr1_z at +3.5 rad/s in four samples
    stacked[[40, 41], 9] = -2.0 * 9.81  # acc2_x at -2 g in two
    found = find_saturation(stacked)
    assert found.columns == (("gyr1_z", 3.5, 4), ("acc2_x", -2.0 * 9.81, 2))
    np.testing.assert_array_equal(np.flatnonzero(found.mask), [10, 11, 12, 40, 41, 200])
    assert found.describe() == "gyr1_z at +3.5 rad/s (4 values); acc2_x at -19.62 m/s^2 (2 values)"


def test_repeated_small_extremes_are_not_range_limits():
    stacked = _stacked()
    stacked[[10, 11], 0] = 1.9  # below the smallest gyroscope range (2 rad/s)
    stacked[[20, 21], 6] = 0.99 * MIN_ACC_LIMIT_M_S2
    assert find_saturation(stacked) is None


def test_the_samples_left_out_reach_around_each_saturated_one():
    stacked = _stacked()
    stacked[[100, 300], 4] = -3.0
    found = find_saturation(stacked)
    np.testing.assert_array_equal(
        np.flatnonzero(found.excluded(2)), [98, 99, 100, 101, 102, 298, 299, 300, 301, 302]
    )
    np.testing.assert_array_equal(found.excluded(0), found.mask)
    assert exclusion_reach(100.0, 4.0) == 50  # two periods of the cutoff
    assert exclusion_reach(100.0, None) == 1


@pytest.fixture(scope="module")
def saturated_sim():
    """`fast` motion whose gyroscopes saturate at the 99th percentile of its rates (about 1 % of values)."""
    sensor = SensorModel.typical_mems()
    unclipped = simulate_named("fast", seed=0, sensor=sensor)
    rates = np.abs(np.concatenate([unclipped.trial.gyr1, unclipped.trial.gyr2]))
    limit = float(np.percentile(rates, 99))
    assert limit > 2.0
    return simulate_named("fast", seed=0, sensor=dataclasses.replace(sensor, gyr_range_rad_s=limit)), limit


def _error_deg(estimate, truth) -> float:
    return max(axis_angle_deg(estimate.j1, truth.j1), axis_angle_deg(estimate.j2, truth.j2))


def test_saturated_gyroscopes_no_longer_bias_the_axes(saturated_sim):
    sim, limit = saturated_sim
    with pytest.warns(DataWarning, match="range limit"):
        estimate = identify(sim.trial)
    kept = identify(sim.trial, EstimationOptions(exclude_saturated=False))
    # Used, the clipped rates move the axes by 1.4 deg; left out, the error is that of the unclipped
    # trial (0.03 deg), within its reported std.
    assert _error_deg(kept, sim.truth) > 0.5
    assert _error_deg(estimate, sim.truth) < 0.1
    assert _error_deg(estimate, sim.truth) < 3.0 * max(estimate.j1_std_deg, estimate.j2_std_deg)
    reason = next(r for r in estimate.reasons if "range limit" in r)
    assert f"{limit:.4g} rad/s" in reason and "left out" in reason
    assert not any("range limit" in r for r in kept.reasons)
    assert estimate.n_samples_used < kept.n_samples_used
    # the estimate names what it left out, in its fields and its JSON
    assert {name[:3] for name, _, _ in estimate.saturated_columns} == {"gyr"}
    as_json = json.loads(json.dumps(estimate.to_dict()))
    assert as_json["saturation_excluded_s"] == pytest.approx(estimate.saturation_excluded_s)
    assert len(as_json["saturated_columns"]) == len(estimate.saturated_columns)
    assert kept.saturated_columns is None and kept.saturation_excluded_s is None


def test_a_trial_at_its_range_limit_throughout_is_refused(saturated_sim):
    sim, _ = saturated_sim
    gyr1 = np.array(sim.trial.gyr1)
    gyr1[:, 0] = 2.5
    with pytest.raises(HingeAxisError, match="exclude_saturated=False"):
        HingeAxisProblem().solve(sim.trial.replace(gyr1=gyr1))


def test_the_option_is_strict():
    with pytest.raises(OptionsError, match="exclude_saturated"):
        EstimationOptions(exclude_saturated="yes")


@pytest.mark.parametrize("n", [1, 63, 64, 65, 1000, 64001])
def test_column_extremes_are_the_column_maxima_and_minima(n):
    x = np.random.default_rng(n).normal(size=(n, 12))
    top, bottom = column_extremes(x)
    np.testing.assert_array_equal(top, x.max(axis=0))
    np.testing.assert_array_equal(bottom, x.min(axis=0))
