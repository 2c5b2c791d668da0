"""The search for the clock offset between two IMUs recorded on separate clocks."""

from __future__ import annotations

import json
import logging
import re
import warnings

import numpy as np
import pytest

from design.cli import EXIT_OK, EXIT_USAGE, main
from design.simulator import SensorModel, simulate_named
from estimation import (
    IMU_CSV_COLUMNS,
    ClockOffset,
    DataWarning,
    ImuRecording,
    Trial,
    TrialError,
    find_clock_offset,
    identify,
    pair_imus,
    read_trial,
)
from estimation.geometry import axis_angle_deg
from estimation.imu_clock_offset import MIN_TYPICAL_COST

#: IMU 2's clock, s behind IMU 1's: the offset to find is this (IMU 1's t is IMU 2's t + CLOCK_S).
CLOCK_S = -187.25


def recordings(
    trial: Trial, rows1: slice, rows2: slice, clock2_s: float
) -> tuple[ImuRecording, ImuRecording]:
    """IMU 1 on ``rows1`` of the trial, IMU 2 on ``rows2`` with its time stamps moved by ``clock2_s``."""
    time = np.asarray(trial.time_s)
    imu1 = ImuRecording(
        acc=trial.acc1[rows1], gyr=trial.gyr1[rows1], sampling_rate_hz=100.0, time_s=time[rows1]
    )
    imu2 = ImuRecording(
        acc=trial.acc2[rows2], gyr=trial.gyr2[rows2], sampling_rate_hz=100.0, time_s=time[rows2] + clock2_s
    )
    return imu1, imu2


@pytest.fixture(scope="module")
def rich():
    return simulate_named("random_3d", seed=1, sensor=SensorModel.typical_mems())


def test_an_offset_of_minutes_is_found_and_the_paired_trial_solves_as_the_original(rich):
    """IMU 2 started 3 s earlier and stopped 2 s earlier, on a clock 187.25 s behind: the search finds
    the offset to half a sample (0.07 samples at most on rigid `random_3d` once the biases are
    removed), the estimator places the rest to 0.1 sample at the axes, and the axes come out within
    3 stds of the truth (the stds are 0.05-0.06 deg)."""
    imu1, imu2 = recordings(rich.trial, slice(300, None), slice(0, -200), CLOCK_S)
    found = find_clock_offset(imu1, imu2)
    assert isinstance(found, ClockOffset)
    assert found.found, found.reason
    assert found.offset_s == pytest.approx(CLOCK_S, abs=0.005)
    assert found.overlap_s == pytest.approx((rich.trial.n_samples - 500) / 100.0, abs=0.02)
    assert found.relative_cost < 0.01 < found.typical_relative_cost
    assert found.runner_up_offset_s is None or abs(found.runner_up_offset_s - CLOCK_S) > 0.25
    trial = pair_imus(imu1, imu2, time_offset_s="auto")
    search = trial.metadata["paired_imus"]["clock_offset_search"]
    assert search == json.loads(json.dumps(found.to_dict()))
    assert trial.metadata["paired_imus"]["time_offset_s"] == found.offset_s
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DataWarning)
        estimate = identify(trial)
    # What the search leaves (a fraction of a sample) the estimator finds at the axes and says so.
    assert all("clocks are offset" in str(w.message) for w in caught)
    assert found.offset_s + (estimate.time_offset_s or 0.0) == pytest.approx(CLOCK_S, abs=0.001)
    assert axis_angle_deg(estimate.j1, rich.truth.j1) < 3.0 * estimate.j1_std_deg
    assert axis_angle_deg(estimate.j2, rich.truth.j2) < 3.0 * estimate.j2_std_deg


def test_on_foam_mounts_the_offset_is_found_within_the_estimators_own_search():
    """A foam pad's 10.5 Hz wobble dominates the rates' power; the smoothing takes it out. Found to
    within 0.1 s, inside the 0.2 s the
    estimator's time_offset_s="auto" searches at the axes (all 112 offsets found in the scan of
    docs/data_model.md lay within 0.09 s)."""
    sim = simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems(), mount="foam")
    imu1, imu2 = recordings(sim.trial, slice(0, -400), slice(250, None), 42.0)
    found = find_clock_offset(imu1, imu2)
    assert found.found, found.reason
    assert found.offset_s == pytest.approx(42.0, abs=0.1)


def test_a_motion_about_the_hinge_one_segment_at_a_time_holds_no_offset():
    """Each IMU turns about the hinge, one at a time: a hinge fits the gyroscopes at any lag (a
    relative cost of 1e-7..1e-6 at a typical one), and no offset is claimed."""
    sim = simulate_named("sequential_tilted", seed=0, sensor=SensorModel.typical_mems())
    imu1, imu2 = recordings(sim.trial, slice(0, None), slice(0, None), CLOCK_S)
    found = find_clock_offset(imu1, imu2)
    assert not found.found
    assert found.typical_relative_cost < MIN_TYPICAL_COST
    assert "hold no clock offset" in found.reason
    with pytest.raises(TrialError, match="hold no clock offset.*time_offset_s"):
        pair_imus(imu1, imu2, time_offset_s="auto")


def test_a_motion_that_repeats_itself_is_ambiguous_until_the_search_is_bounded(rich):
    """Eight copies of one 5 s piece: every 5 s pairs the gyroscopes alike, and that is said; bounded to
    one period around the truth (40 s), the offset is found."""
    piece = rich.trial.segment(3500, 4000)
    tiled = [np.tile(np.asarray(x), (8, 1)) for x in (piece.acc1, piece.gyr1, piece.acc2, piece.gyr2)]
    time = np.arange(4000) / 100.0
    imu1 = ImuRecording(acc=tiled[0], gyr=tiled[1], sampling_rate_hz=100.0, time_s=time)
    imu2 = ImuRecording(acc=tiled[2], gyr=tiled[3], sampling_rate_hz=100.0, time_s=time + 40.0)
    found = find_clock_offset(imu1, imu2)
    assert not found.found
    assert "ambiguous" in found.reason and "offset_range_s" in found.reason
    assert abs((found.offset_s - 40.0 + 2.5) % 5.0 - 2.5) < 0.1  # a whole number of periods off
    assert abs((found.runner_up_offset_s - found.offset_s + 2.5) % 5.0 - 2.5) < 0.1
    bounded = find_clock_offset(imu1, imu2, offset_range_s=(38.0, 42.0))
    assert bounded.searched_s == pytest.approx((38.0, 42.0), abs=0.011)
    assert bounded.found, bounded.reason
    assert bounded.offset_s == pytest.approx(40.0, abs=0.1)


def test_recordings_of_two_sessions_get_no_offset(rich):
    """IMU 1 of one simulated session and IMU 2 of another: no lag pairs them as a hinge."""
    other = simulate_named("random_3d", seed=2, sensor=SensorModel.typical_mems())
    imu1, _ = recordings(rich.trial, slice(0, None), slice(0, None), 0.0)
    _, imu2 = recordings(other.trial, slice(0, None), slice(0, None), 0.0)
    found = find_clock_offset(imu1, imu2)
    assert not found.found
    assert "one session" in found.reason  # "no offset shows", or "ambiguous" between chance dips
    assert found.relative_cost > 0.01


def test_bad_bounds_and_mixed_offsets_are_refused(rich):
    imu1, imu2 = recordings(rich.trial, slice(0, None), slice(0, None), CLOCK_S)
    for bad in ((1.0, -1.0), (0.0, 0.0), (float("nan"), 1.0), "ab", 3.0, (1.0, 2.0, 3.0)):
        with pytest.raises(TrialError, match="offset_range_s must be two finite offsets in s"):
            find_clock_offset(imu1, imu2, offset_range_s=bad)
    for bad in (-1.0, 0.0, float("nan"), "3", True):
        with pytest.raises(TrialError, match="min_overlap_s must be a positive number of seconds"):
            find_clock_offset(imu1, imu2, min_overlap_s=bad)
    with pytest.raises(TrialError, match="min_overlap_s=100 s exceeds the shorter recording"):
        find_clock_offset(imu1, imu2, min_overlap_s=100.0)
    with pytest.raises(
        TrialError, match=r"no offset in offset_range_s=\(0, 10\) s leaves 30.01 s of overlap"
    ):
        find_clock_offset(imu1, imu2, offset_range_s=(0.0, 10.0))
    with pytest.raises(TrialError, match="offset_range_s bounds the search of time_offset_s='auto'"):
        pair_imus(imu1, imu2, time_offset_s=CLOCK_S, offset_range_s=(-200.0, 0.0))
    with pytest.raises(TrialError, match="finite number of seconds or 'auto'"):
        pair_imus(imu1, imu2, time_offset_s="later")
    slower = ImuRecording(
        acc=imu2.acc[::2], gyr=imu2.gyr[::2], sampling_rate_hz=50.0, time_s=imu2.time_s[::2]
    )
    with pytest.raises(TrialError, match="at 100 Hz and IMU 2 .* at 50 Hz"):
        find_clock_offset(imu1, slower)


def test_a_bounded_search_finds_the_offset_inside_its_range(rich):
    imu1, imu2 = recordings(rich.trial, slice(0, None), slice(0, None), 2.5)
    found = find_clock_offset(imu1, imu2, offset_range_s=(-4.0, 4.0))
    assert found.searched_s == pytest.approx((-4.0, 4.0), abs=0.011)
    assert found.found and found.offset_s == pytest.approx(2.5, abs=0.005)


def write_imus(directory, *imus: ImuRecording) -> list[str]:
    """Each recording as ``imuK.csv`` in SI units; returns the paths."""
    paths = []
    for k, imu in enumerate(imus, start=1):
        rows = np.column_stack([imu.time_s, imu.acc, imu.gyr])
        path = directory / f"imu{k}.csv"
        path.write_text(
            ",".join(IMU_CSV_COLUMNS) + "\n" + "".join(",".join(map(repr, r)) + "\n" for r in rows.tolist())
        )
        paths.append(str(path))
    return paths


def test_the_pair_command_searches_the_offset(capsys, rich, tmp_path):
    imu1, imu2 = recordings(rich.trial, slice(300, None), slice(0, -200), CLOCK_S)
    paths = write_imus(tmp_path, imu1, imu2)
    out = tmp_path / "trial.csv"
    assert main(["pair", *paths, "--out", str(out), "--offset-range-s", "-3", "3"]) == EXIT_USAGE
    assert "--offset-range-s bounds the search of --time-offset-s auto" in capsys.readouterr().err
    assert main(["pair", *paths, "--out", str(out), "--time-offset-s", "auto"]) == EXIT_OK
    printed = capsys.readouterr().out
    assert re.search(r"clock offset found: IMU 2's time stamps lag IMU 1's by -187\.2[45]\d* s \(", printed)
    paired, expected = read_trial(out), pair_imus(imu1, imu2, time_offset_s="auto")
    # IMU 1's rows whose partner lies inside IMU 2's recording (the last may fall a fraction beyond)
    assert (
        paired.n_samples == expected.n_samples and abs(paired.n_samples - (rich.trial.n_samples - 500)) <= 1
    )
    np.testing.assert_allclose(paired.gyr1, rich.trial.gyr1[300 : 300 + paired.n_samples], rtol=0, atol=1e-12)
    np.testing.assert_allclose(paired.gyr2, expected.gyr2, rtol=0, atol=1e-12)


def test_the_pair_command_names_why_no_offset_is_found(capsys, tmp_path):
    sim = simulate_named("sequential_tilted", seed=0, sensor=SensorModel.typical_mems())
    paths = write_imus(tmp_path, *recordings(sim.trial, slice(0, None), slice(0, None), CLOCK_S))
    assert main(["pair", *paths, "--out", str(tmp_path / "t.csv"), "--time-offset-s", "auto"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "imu1.csv" in err and "hold no clock offset" in err and "--time-offset-s" in err


@pytest.fixture(scope="module")
def long_walk():
    """200 s of walking: long enough for the clocks' drift to show (100 ppm: 2 samples)."""
    return simulate_named("gait", seed=1, sensor=SensorModel.typical_mems(), duration_s=200.0)


def drifting(trial: Trial, ppm: float, clock_s: float) -> tuple[ImuRecording, ImuRecording]:
    """IMU 2 on a clock ``ppm`` faster than IMU 1's: its sample at true time t is stamped
    ``t (1 + ppm 1e-6) + clock_s``, at a nominal rate that much higher."""
    time, scale = np.asarray(trial.time_s), 1.0 + 1e-6 * ppm
    imu1 = ImuRecording(acc=trial.acc1, gyr=trial.gyr1, sampling_rate_hz=100.0, time_s=time)
    imu2 = ImuRecording(
        acc=trial.acc2, gyr=trial.gyr2, sampling_rate_hz=100.0 * scale, time_s=time * scale + clock_s
    )
    return imu1, imu2


def test_a_drifting_clock_is_measured_and_paired_out(long_walk):
    """IMU 2's clock 250 ppm fast drifts 60 ms over the walk, beyond what one offset pairs: measured to
    3 % (the lags of the first and last quarter, each to a fraction of a sample), paired out, and the
    axes come out as on the trial with one clock (0.05 deg, up to sign: the knee axis stays level)."""
    imu1, imu2 = drifting(long_walk.trial, 250.0, -12.0)
    found = find_clock_offset(imu1, imu2)
    assert found.found, found.reason
    assert found.drift_ppm == pytest.approx(250.0, rel=0.03)
    assert found.offset_s == pytest.approx(-12.0, abs=0.002)
    trial = pair_imus(imu1, imu2, time_offset_s="auto")
    assert trial.metadata["paired_imus"]["clock_drift_ppm"] == found.drift_ppm
    given = pair_imus(imu1, imu2, time_offset_s=found.offset_s, clock_drift_ppm=found.drift_ppm)
    np.testing.assert_array_equal(given.gyr2, trial.gyr2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)  # what is left of the offset, found at the axes
        estimate = identify(trial)
    assert axis_angle_deg(estimate.j1, long_walk.truth.j1) < 0.05
    assert axis_angle_deg(estimate.j2, long_walk.truth.j2) < 0.05


def test_one_clock_gets_no_drift_and_the_biases_come_from_the_rest(long_walk):
    """No drift where there is none (the two quarters' lags agree to a sample); the biases removed are
    the simulator's to 1 mrad/s (each from 20 s of rest; a bias left in moved the lags of slow motion
    by 3 samples)."""
    imu1, imu2 = drifting(long_walk.trial, 0.0, 5.0)
    found = find_clock_offset(imu1, imu2)
    assert found.found and found.drift_ppm == 0.0
    np.testing.assert_allclose(found.gyr1_bias_rad_s, long_walk.truth.gyr1_bias_rad_s, atol=1e-3)
    np.testing.assert_allclose(found.gyr2_bias_rad_s, long_walk.truth.gyr2_bias_rad_s, atol=1e-3)
    assert json.loads(json.dumps(found.to_dict()))["gyr1_bias_rad_s"] == list(found.gyr1_bias_rad_s)


def test_a_given_drift_is_checked(rich):
    imu1, imu2 = recordings(rich.trial, slice(0, None), slice(0, None), 0.0)
    with pytest.raises(TrialError, match="measures the clocks' drift; leave clock_drift_ppm out"):
        pair_imus(imu1, imu2, time_offset_s="auto", clock_drift_ppm=10.0)
    for bad in (float("inf"), 2e4, "10", True):
        with pytest.raises(TrialError, match="clock_drift_ppm must be a finite number of ppm below 10000"):
            pair_imus(imu1, imu2, clock_drift_ppm=bad)


def test_a_long_search_says_it_started(rich, caplog, monkeypatch):
    """Searches of recordings of PROGRESS_SAMPLES or more (seconds of work) log a progress record."""
    import estimation.imu_pair as imu_pair

    imu1, imu2 = recordings(rich.trial, slice(0, None), slice(0, None), CLOCK_S)
    with caplog.at_level(logging.INFO, logger="estimation"):
        find_clock_offset(imu1, imu2)
    assert not [r for r in caplog.records if getattr(r, "progress", False)]
    monkeypatch.setattr(imu_pair, "PROGRESS_SAMPLES", imu1.n_samples)
    with caplog.at_level(logging.INFO, logger="estimation"):
        find_clock_offset(imu1, imu2)
    (record,) = [r for r in caplog.records if getattr(r, "progress", False)]
    assert "searching the clock offset" in record.getMessage() and "6001 samples" in record.getMessage()
