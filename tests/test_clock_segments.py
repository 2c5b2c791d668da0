"""An offset between the IMUs' clocks that changes during the recording is found and removed in segments."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from analysis import aligned_trial, report_residuals
from design import SensorModel, simulate_named
from estimation import EstimationOptions, identify
from estimation.clock_segments import WINDOW_S, find_clock_segments
from estimation.exceptions import DataWarning, HingeAxisError, HingeAxisWarning
from estimation.geometry import axis_angle_deg
from estimation.time_offset import repaired_trial, shifted_trial

RATE_HZ = 100.0


def _error_deg(estimate, truth) -> float:
    return max(axis_angle_deg(estimate.j1, truth.j1), axis_angle_deg(estimate.j2, truth.j2))


def _dropped(trial, row: int, lost: int):
    """IMU 2 loses ``lost`` samples at ``row`` (merged by sample number: its later samples come early)."""
    n = trial.n_samples
    kept = np.r_[np.arange(row), np.arange(row + lost, n), np.full(lost, n - 1)]
    return trial.replace(gyr2=trial.gyr2[kept], acc2=trial.acc2[kept])


@pytest.fixture(scope="module")
def rich_sim():
    return simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems())


def test_repaired_trial_pairs_each_segment_with_its_shift(rich_sim):
    trial = rich_sim.trial.replace(metadata={"filled_samples": [5, 1000]})
    segments = ((0, 2), (500, -1), (800, 0))
    repaired = repaired_trial(trial, segments)
    n = trial.n_samples
    assert repaired.n_samples == n  # no partner falls outside the trial
    for k, shift in ((0, 2), (499, 2), (500, -1), (799, -1), (800, 0), (n - 1, 0)):
        np.testing.assert_array_equal(repaired.gyr2[k], trial.gyr2[k + shift])
        np.testing.assert_array_equal(repaired.gyr1[k], trial.gyr1[k])
    # IMU 2's row 5 is paired with IMU 1's row 3; row 1000 with row 1000.
    assert repaired.metadata["filled_samples"] == [3, 5, 1000]
    assert shifted_trial(trial, 3).n_samples == n - 3
    np.testing.assert_array_equal(repaired_trial(trial, ((0, 3),)).gyr2, shifted_trial(trial, 3).gyr2)
    for bad in ((), ((1, 0),), ((0, 0), (0, 1)), ((0, 0), (n, 1)), ((0, 0), (100, -500))):
        with pytest.raises(HingeAxisError, match="segments"):
            repaired_trial(trial, bad)


def test_dropped_samples_are_found_and_each_segment_re_paired():
    """IMU 2 loses 4 samples 20 s in (a radio link): no single shift removes that."""
    sim = simulate_named("fast", seed=0, sensor=SensorModel.typical_mems())
    row = 2000
    broken = _dropped(sim.trial, row, 4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        ignored = identify(broken, EstimationOptions(time_offset_s=None))
    with pytest.warns(DataWarning, match="not paired by one shift"):
        estimate = identify(broken)
    (start, first), (change, after) = estimate.time_offset_segments
    assert (start, first, after) == (0, 0, -4)
    # From row + 4 on, IMU 2's samples are 4 early (rows row .. row + 3 have no partner); placed within
    # 0.1 s (where the rates change slowly, the two pairings fit alike).
    assert abs(change - (row + 4)) <= 10
    assert estimate.time_offset_s is None
    # Ignored, the drop moves the axes by 3.5 deg; re-paired, by 0.08 deg.
    assert _error_deg(ignored, sim.truth) > 2.0
    assert _error_deg(estimate, sim.truth) < 0.2
    assert any("not paired by one shift" in reason for reason in estimate.reasons)
    assert "Changing clock offset removed" in estimate.summary()
    assert json.loads(json.dumps(estimate.to_dict()))["time_offset_segments"] == [[0, 0], [change, -4]]
    # The analyses see the samples the estimate was fitted to.
    aligned = aligned_trial(broken, estimate)
    np.testing.assert_array_equal(aligned.gyr2, repaired_trial(broken, estimate.time_offset_segments).gyr2)
    # Re-pairing keeps the number of samples: applied again, the aligned trial is left as it is.
    assert aligned.n_samples == broken.n_samples and aligned_trial(aligned, estimate) is aligned
    residuals = report_residuals(aligned, estimate)
    assert np.sqrt(np.mean(residuals.gyro_rad_s**2)) == pytest.approx(estimate.gyr_rms_rad_s, rel=1e-9)


def test_one_shift_throughout_gives_no_segments(rich_sim):
    truth = rich_sim.truth
    gyr1, gyr2 = rich_sim.trial.gyr1 - truth.gyr1_bias_rad_s, rich_sim.trial.gyr2 - truth.gyr2_bias_rad_s
    assert find_clock_segments(gyr1, gyr2, truth.j1, truth.j2, 0.005, RATE_HZ) is None
    late = np.roll(gyr2, 3, axis=0)  # one offset: the single-offset search's job, not segments'
    assert find_clock_segments(gyr1, late, truth.j1, truth.j2, 0.005, RATE_HZ) is None
    dropped = _dropped(rich_sim.trial, 2000, 4).gyr2 - truth.gyr2_bias_rad_s
    found = find_clock_segments(gyr1, dropped, truth.j1, truth.j2, 0.005, RATE_HZ)
    assert found.segments == ((0, 0), (2004, -4))  # to the sample, at the true axes
    assert found.cost_ratio < 0.5
    # Too short to split: fewer than four windows.
    short = slice(0, int(3.5 * WINDOW_S * RATE_HZ))
    assert find_clock_segments(gyr1[short], dropped[short], truth.j1, truth.j2, 0.005, RATE_HZ) is None


def test_no_segments_on_soft_mounts_without_a_clock_error():
    """Soft mounts and skin make the residuals of some windows fit better at another shift by chance:
    none is re-paired (0 of 72 simulated trials, docs/estimation.md)."""
    for mount in ("foam", "skin"):
        sim = simulate_named("random_3d", seed=2, sensor=SensorModel.typical_mems(), mount=mount)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HingeAxisWarning)
            estimate = identify(sim.trial)
        assert estimate.time_offset_segments is None and estimate.time_offset_s is None


def test_a_shift_that_undoes_itself_within_a_window_is_not_a_clock_error():
    """Four samples early for 4 s only (less than one 5 s window), then paired again: no segments."""
    sim = simulate_named("fast", seed=0, sensor=SensorModel.typical_mems())
    truth = sim.truth
    gyr1, gyr2 = sim.trial.gyr1 - truth.gyr1_bias_rad_s, sim.trial.gyr2 - truth.gyr2_bias_rad_s
    excursion = gyr2.copy()
    excursion[2500:2900] = gyr2[2504:2904]
    assert find_clock_segments(gyr1, excursion, truth.j1, truth.j2, 0.005, RATE_HZ) is None
    lasting = gyr2.copy()
    lasting[2500:-4] = gyr2[2504:]
    found = find_clock_segments(gyr1, lasting, truth.j1, truth.j2, 0.005, RATE_HZ)
    assert [shift for _, shift in found.segments] == [0, -4]  # IMU 1 row k pairs with IMU 2 row k - 4
