"""An IMU that turns on its segment during the recording is found, and the longer part is fitted."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from analysis import aligned_trial
from design import SensorModel, simulate_named
from design.cli import main
from estimation import EstimationOptions, OptionsError, identify, write_trial
from estimation.exceptions import DataWarning, HingeAxisWarning
from estimation.fractional_delay import delayed_columns
from estimation.geometry import axis_angle_deg, axis_angle_matrix
from estimation.mount_shift import MIN_AXIS_Z, orientation_step

SLIP_FRACTION = 0.43
SLIP_DEG = 8.0


@pytest.fixture(scope="module")
def sim():
    return simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems())


@pytest.fixture(scope="module")
def slipped(sim):
    """IMU 2 turned by 8 deg on its segment after 43 % of the trial (its frame: R' maps readings)."""
    turn = axis_angle_matrix(np.array([0.6, 0.0, 0.8]), math.radians(SLIP_DEG))
    row = int(SLIP_FRACTION * sim.trial.n_samples)
    gyr2, acc2 = sim.trial.gyr2.copy(), sim.trial.acc2.copy()
    gyr2[row:], acc2[row:] = sim.trial.gyr2[row:] @ turn.T, sim.trial.acc2[row:] @ turn.T
    return sim.trial.replace(gyr2=gyr2, acc2=acc2), row, turn


@pytest.fixture(scope="module")
def estimates(slipped):
    trial, _, _ = slipped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        found = identify(trial)
        whole = identify(trial, EstimationOptions(exclude_mount_shift=False))
    return found, whole, [str(w.message) for w in caught if issubclass(w.category, DataWarning)]


def test_the_shift_is_found_where_and_as_large_as_it_is(sim, slipped, estimates):
    trial, row, turn = slipped
    found, whole, messages = estimates
    shift = found.mount_shift
    assert whole.mount_shift is None
    # Placed where the two parts' costs cross: within half a second of the true row here.
    assert abs(shift.row - row) <= 0.5 * trial.sampling_rate_hz
    assert shift.time_s == pytest.approx(trial.time_s[shift.row])
    true_turn = axis_angle_deg(sim.truth.j2, turn @ sim.truth.j2)
    assert shift.angle_deg[1] == pytest.approx(true_turn, abs=0.5)
    assert shift.angle_deg[0] < 1.0 and shift.moved == 2 and shift.axis_z[1] >= MIN_AXIS_Z
    assert shift.cost_ratio < 0.1
    # Both parts' axes are the truth of their part.
    assert axis_angle_deg(shift.before_j2, sim.truth.j2) < 0.5
    assert axis_angle_deg(shift.after_j2, turn @ sim.truth.j2) < 0.5
    assert axis_angle_deg(shift.before_j1, sim.truth.j1) < 0.5
    assert any("IMU 2 moved on its segment" in m for m in messages)


def test_the_estimate_fits_the_longer_part(sim, slipped, estimates):
    trial, row, turn = slipped
    found, whole, _ = estimates
    start, stop = found.fitted_rows
    assert (start, stop) == (found.mount_shift.row, trial.n_samples)  # after the shift: 57 %
    assert found.n_samples == trial.n_samples
    errors = (axis_angle_deg(found.j1, sim.truth.j1), axis_angle_deg(found.j2, turn @ sim.truth.j2))
    assert errors[0] < 3.0 * found.j1_std_deg and errors[1] < 3.0 * found.j2_std_deg
    # The whole trial's fit is a compromise between the two poses, far from either.
    assert axis_angle_deg(whole.j2, turn @ sim.truth.j2) > 10.0 * errors[1]
    assert axis_angle_deg(whole.j2, sim.truth.j2) > 10.0 * errors[1]
    assert "Mount shift: at row" in found.summary()
    assert "IMU 2 (found in the gyroscope cost)" in found.summary()
    content = json.loads(json.dumps(found.to_dict()))
    assert content["mount_shift"]["row"] == found.mount_shift.row
    assert content["fitted_rows"] == [start, stop]
    aligned = aligned_trial(trial, found)
    np.testing.assert_array_equal(aligned.gyr2, trial.gyr2[start:stop])


@pytest.mark.parametrize("mount", ["rigid", "foam", "skin"])
@pytest.mark.parametrize("name", ["random_3d", "static_poses"])
def test_no_shift_is_found_on_trials_without_one(mount, name):
    # Foam and skin show the hinge model violated, so the search runs there; nothing is found.
    trial = simulate_named(name, seed=2, sensor=SensorModel.typical_mems(), mount=mount).trial
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        estimate = identify(trial)
    assert estimate.mount_shift is None and estimate.fitted_rows is None


def test_the_option_is_strict():
    with pytest.raises(OptionsError, match="exclude_mount_shift must be True or False"):
        EstimationOptions(exclude_mount_shift="no")


def test_the_command_line_flag_fits_the_whole_trial(slipped, tmp_path, capsys):
    trial, _, _ = slipped
    path = tmp_path / "slipped.csv"
    write_trial(trial, path)
    outputs = {}
    for flags in ((), ("--keep-mount-shift",)):
        out_json = tmp_path / f"estimate{len(flags)}.json"
        assert main(["solve", str(path), "--json", str(out_json), "--no-crosscheck", *flags]) == 0
        outputs[flags] = (json.loads(out_json.read_text(encoding="utf-8")), capsys.readouterr())
    found, captured = outputs[()]
    kept, _ = outputs[("--keep-mount-shift",)]
    assert found["mount_shift"] is not None and kept["mount_shift"] is None
    # The reason names the command's flag, not the library's option.
    assert "--keep-mount-shift" in captured.out + captured.err
    assert "exclude_mount_shift" not in captured.out + captured.err


def test_the_shift_is_found_without_the_clock_search_too(slipped, estimates):
    trial, _, _ = slipped
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        unsynchronised = identify(trial, EstimationOptions(time_offset_s=None))
    assert unsynchronised.mount_shift.row == estimates[0].mount_shift.row
    np.testing.assert_allclose(unsynchronised.j2, estimates[0].j2, atol=1e-9)


def test_the_shift_is_found_where_the_clocks_are_offset_too(sim, slipped):
    """IMU 2 also 15 ms late (1.5 samples): the offset is removed, the shift found in the re-paired
    samples and placed in the trial's rows, and the longer part fitted with the offset found again."""
    trial, row, turn = slipped
    late = trial.replace(
        gyr2=delayed_columns(trial.gyr2, 1.5), acc2=delayed_columns(trial.acc2, 1.5)
    ).segment(16, trial.n_samples - 16)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        found = identify(late)
    assert abs(found.mount_shift.row - (row - 16)) <= 0.5 * trial.sampling_rate_hz
    assert found.time_offset_s * trial.sampling_rate_hz == pytest.approx(1.5, abs=0.05)
    errors = (axis_angle_deg(found.j1, sim.truth.j1), axis_angle_deg(found.j2, turn @ sim.truth.j2))
    assert errors[0] < 3.0 * found.j1_std_deg and errors[1] < 3.0 * found.j2_std_deg


# ---------------------------------------------------------------------- in the relative orientation
def test_a_step_in_one_frames_misalignment_is_placed_and_its_imu_named():
    rng = np.random.default_rng(4)
    edges = 2.0 * np.arange(31, dtype=float)
    noise = lambda: rng.normal(0.0, np.radians(0.3), (30, 3))  # noqa: E731
    step = np.radians(6.0) * np.array([0.6, 0.0, 0.8])
    means2 = noise() + np.where(np.arange(30)[:, None] < 13, 0.5, -0.5) * step
    means1 = noise()
    time_s, imu, explained, step_deg = orientation_step(edges, means1, means2)
    assert (time_s, imu) == (26.0, 2)
    assert explained > 0.9 and step_deg == pytest.approx(6.0, abs=0.5)
    # the same step in IMU 1's frame names IMU 1
    assert orientation_step(edges, means2, means1)[1] == 1


def test_no_step_without_one_nor_in_a_short_trial():
    rng = np.random.default_rng(5)
    edges = 2.0 * np.arange(31, dtype=float)
    quiet = [rng.normal(0.0, np.radians(0.5), (30, 3)) for _ in range(2)]
    assert orientation_step(edges, *quiet) is None
    # a clear step, but too small to matter: below MIN_ORIENTATION_STEP_DEG
    small = np.where(np.arange(30)[:, None] < 15, 0.5, -0.5) * np.radians(1.0) * np.array([1.0, 0.0, 0.0])
    assert orientation_step(edges, quiet[0] * 0.01, small) is None
    # fewer than 2 x MIN_STEP_WINDOWS windows: a short trial's few windows split well by chance
    big = np.where(np.arange(8)[:, None] < 4, 0.5, -0.5) * np.radians(8.0) * np.array([1.0, 0.0, 0.0])
    assert orientation_step(edges[:9], np.zeros((8, 3)), big) is None


def test_a_soft_mounted_shift_the_gyroscope_cost_hides_is_found_in_the_orientation():
    """Foam mounts, IMU 2 turned by 10 deg after 43 % of random_3d: the parts' gyroscope fits leave
    most of the foam's own misfit, but the relative orientation steps there."""
    sim = simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems(), mount="foam")
    turn = axis_angle_matrix(np.array([0.6, 0.0, 0.8]), math.radians(10.0))
    row = int(SLIP_FRACTION * sim.trial.n_samples)
    gyr2, acc2 = sim.trial.gyr2.copy(), sim.trial.acc2.copy()
    gyr2[row:], acc2[row:] = sim.trial.gyr2[row:] @ turn.T, sim.trial.acc2[row:] @ turn.T
    trial = sim.trial.replace(gyr2=gyr2, acc2=acc2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        found = identify(trial)
        whole = identify(trial, EstimationOptions(exclude_mount_shift=False))
    shift = found.mount_shift
    assert shift is not None and shift.evidence == "relative orientation" and shift.moved == 2
    assert abs(shift.row - row) <= 2.0 * sim.trial.sampling_rate_hz  # within the orientation's window
    assert found.fitted_rows == (shift.row, trial.n_samples)
    error = axis_angle_deg(found.j2, turn @ sim.truth.j2)
    # 3.3 deg against a std of 2.8 (2.1 deg where the accelerometer weights leave the foam's tilt out)
    assert error < 3.0 * found.j2_std_deg and error < 4.0
    # one fit of the whole trial: a compromise far from both poses
    assert min(axis_angle_deg(whole.j2, turn @ sim.truth.j2), axis_angle_deg(whole.j2, sim.truth.j2)) > 5.0
    assert any("relative orientation shows a step" in reason for reason in found.reasons)
    assert "IMU 2 (found in the relative orientation)" in found.summary()
    assert found.to_dict()["mount_shift"]["evidence"] == "relative orientation"
