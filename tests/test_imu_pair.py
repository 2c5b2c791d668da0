"""One file per IMU: reading each recording and pairing the two on IMU 1's time stamps."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from design.cli import EXIT_OK, EXIT_USAGE, main
from design.motions import make_motion
from design.simulator import SensorModel, simulate, simulate_named
from estimation import (
    IMU_CSV_COLUMNS,
    DataWarning,
    ImuRecording,
    Trial,
    TrialError,
    TrialFormatError,
    UnitError,
    identify,
    pair_imus,
    read_imu_csv,
    read_trial,
)
from estimation.geometry import axis_angle_deg

DEG_G_HEADER = "t [ms],acc_x [g],acc_y [g],acc_z [g],gyr_x [deg/s],gyr_y [deg/s],gyr_z [deg/s]"


@pytest.fixture(scope="module")
def fine():
    """A noise-free simulation at 200 Hz: its even rows are one 100 Hz grid, its odd rows another."""
    motion = make_motion("random_3d", seed=4)
    return simulate(motion, sensor=SensorModel(sampling_rate_hz=200.0), seed=4, noise_free=True)


def write_imu(path: Path, time_s, acc, gyr, header: str = ",".join(IMU_CSV_COLUMNS)) -> Path:
    rows = np.column_stack([time_s, acc, gyr])
    path.write_text(header + "\n" + "".join(",".join(map(repr, row)) + "\n" for row in rows.tolist()))
    return path


def halves(trial: Trial) -> tuple[ImuRecording, ImuRecording]:
    """IMU 1 on the even rows, IMU 2 on the odd rows: half a sample apart at 100 Hz."""
    even, odd = slice(0, None, 2), slice(1, None, 2)
    imu1 = ImuRecording(
        acc=trial.acc1[even], gyr=trial.gyr1[even], sampling_rate_hz=100.0, time_s=trial.time_s[even]
    )
    imu2 = ImuRecording(
        acc=trial.acc2[odd], gyr=trial.gyr2[odd], sampling_rate_hz=100.0, time_s=trial.time_s[odd]
    )
    return imu1, imu2


def test_imu_2_is_interpolated_at_imu_1s_time_stamps(fine):
    """Half a sample from its own samples, the spline gives the simulator's signals to 1e-5 of their range
    (the not-a-knot spline's error goes as h^4 times the fourth derivative: 1e-6 measured here), and the
    axes are those of a trial recorded on one grid."""
    trial = fine.trial
    imu1, imu2 = halves(trial)
    paired = pair_imus(imu1, imu2)
    first, last = paired.metadata["paired_imus"]["imu1_rows"]
    assert (first, last) == (1, imu1.n_samples - 2)  # IMU 2 starts 5 ms after IMU 1, ends 5 ms before
    np.testing.assert_array_equal(paired.time_s, imu1.time_s[first : last + 1])
    np.testing.assert_array_equal(paired.gyr1, imu1.gyr[first : last + 1])
    truth = slice(2 * first, 2 * last + 1, 2)
    for paired_signal, simulated in ((paired.gyr2, trial.gyr2[truth]), (paired.acc2, trial.acc2[truth])):
        assert np.abs(paired_signal - simulated).max() < 1e-5 * np.abs(simulated).max()
    one_grid = Trial(
        acc1=trial.acc1[truth], gyr1=trial.gyr1[truth], acc2=trial.acc2[truth], gyr2=trial.gyr2[truth],
        sampling_rate_hz=100.0,
    )  # fmt: skip
    estimate, reference = identify(paired), identify(one_grid)
    assert axis_angle_deg(estimate.j1, reference.j1) < 2e-3
    assert axis_angle_deg(estimate.j2, reference.j2) < 2e-3
    assert axis_angle_deg(estimate.j2, fine.truth.j2) < 0.02


def test_files_in_their_own_units_names_and_clocks_pair_to_the_original_trial(fine, tmp_path):
    """CSV in ms, g and deg/s; IMU 2 with its own names, a negated axis and a clock 1000 s ahead.

    Where the offset puts IMU 2's samples exactly on IMU 1's, the pair is the original trial (the
    spline passes through its nodes; only the unit conversions round)."""
    trial = fine.trial.segment(2100, 4100)  # in motion (the first 10 s are rest)
    write_imu(
        tmp_path / "thigh.csv", 1e3 * trial.time_s, trial.acc1 / 9.81, np.rad2deg(trial.gyr1), DEG_G_HEADER
    )
    header = "time,ax,ay,az,wx,wy,wz"
    shank = trial.segment(300, 2000)
    gyr = np.rad2deg(shank.gyr2) * [1.0, -1.0, 1.0]
    write_imu(tmp_path / "shank.csv", shank.time_s + 1000.0, shank.acc2, gyr, header)
    imu1 = read_imu_csv(tmp_path / "thigh.csv")
    names = {
        "t": "time",
        "acc_x": "ax",
        "acc_y": "ay",
        "acc_z": "az",
        "gyr_x": "wx",
        "gyr_y": "-wy",
        "gyr_z": "wz",
    }
    imu2 = read_imu_csv(tmp_path / "shank.csv", column_map=names, gyr_unit="deg/s")
    assert imu1.source == str(tmp_path / "thigh.csv") and imu1.sampling_rate_hz == 200.0
    paired = pair_imus(imu1, imu2, time_offset_s=1000.0)
    assert paired.n_samples == 1700 and paired.metadata["paired_imus"]["imu1_rows"] == [300, 1999]
    np.testing.assert_allclose(paired.gyr2, shank.gyr2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(paired.acc2, shank.acc2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(paired.gyr1, shank.gyr1, rtol=0, atol=1e-12)


def test_a_clock_offset_is_the_lag_of_imu_2s_stamps(fine):
    """IMU 2 stamped 0.1 s late: time_offset_s=0.1 pairs it back; without it the pair lags 20 samples."""
    imu1, imu2 = halves(fine.trial)
    late = ImuRecording(acc=imu2.acc, gyr=imu2.gyr, sampling_rate_hz=100.0, time_s=imu2.time_s + 0.1)
    back = pair_imus(imu1, late, time_offset_s=0.1)
    np.testing.assert_allclose(back.gyr2, pair_imus(imu1, imu2).gyr2, rtol=0, atol=1e-9)
    assert back.metadata["paired_imus"]["time_offset_s"] == 0.1


def test_recordings_at_two_rates_or_without_overlap_are_refused(fine):
    imu1, imu2 = halves(fine.trial)
    slow = ImuRecording(acc=imu2.acc[::2], gyr=imu2.gyr[::2], sampling_rate_hz=50.0, time_s=imu2.time_s[::2])
    with pytest.raises(TrialError, match=r"IMU 1 \(IMU 1\) samples at 100 Hz and IMU 2 \(IMU 2\) at 50 Hz"):
        pair_imus(imu1, slow)
    with pytest.raises(TrialError, match="overlap in 0 sample") as info:
        pair_imus(imu1, imu2, time_offset_s=-1e3)
    assert "Give the clock offset as time_offset_s" in str(info.value)
    with pytest.raises(TrialError, match="imu2 must be an ImuRecording"):
        pair_imus(imu1, fine.trial)
    for bad in ("soon", float("nan"), True):
        with pytest.raises(TrialError, match="time_offset_s must be a finite number of seconds"):
            pair_imus(imu1, imu2, time_offset_s=bad)


def test_a_recording_checks_its_own_samples():
    with pytest.raises(TrialError, match="thigh.csv: acc and gyr must have the same number of samples"):
        ImuRecording(acc=np.zeros((30, 3)), gyr=np.zeros((29, 3)), sampling_rate_hz=100.0, source="thigh.csv")
    with pytest.raises(TrialError, match="time_s must increase strictly"):
        ImuRecording(acc=np.ones((30, 3)), gyr=np.ones((30, 3)), sampling_rate_hz=100.0, time_s=np.zeros(30))


def test_a_frozen_imu_file_and_a_gyroscope_in_deg_s_are_named(fine, tmp_path):
    trial = fine.trial.segment(3000, 3400)
    frozen = write_imu(tmp_path / "frozen.csv", trial.time_s, np.tile(trial.acc1[0], (400, 1)), trial.gyr1)
    with pytest.raises(
        TrialError, match=r"frozen.csv: acc \(acc_x, acc_y, acc_z\) is constant .* of the IMU is off"
    ):
        read_imu_csv(frozen)
    imu1 = read_imu_csv(write_imu(tmp_path / "a.csv", trial.time_s, trial.acc1, trial.gyr1))
    imu2 = read_imu_csv(
        write_imu(tmp_path / "b.csv", trial.time_s, trial.acc2, np.rad2deg(trial.gyr2) * 20.0)
    )
    with pytest.raises(
        UnitError, match=re.escape(f"IMU 1 = {tmp_path / 'a.csv'}, IMU 2 = {tmp_path / 'b.csv'}: gyr2")
    ):
        pair_imus(imu1, imu2)
    with pytest.raises(TrialFormatError, match=r"column_map has unknown key\(s\) 'gyr1_x'.*t, acc_x"):
        read_imu_csv(tmp_path / "a.csv", column_map={"gyr1_x": "wx"})


def test_the_pair_command_writes_a_trial_that_solve_reads(capsys, fine, tmp_path):
    trial = fine.trial.segment(0, 3000)
    write_imu(
        tmp_path / "thigh.csv", 1e3 * trial.time_s, trial.acc1 / 9.81, np.rad2deg(trial.gyr1), DEG_G_HEADER
    )
    write_imu(
        tmp_path / "shank.csv",
        1e3 * trial.time_s + 2.0,
        trial.acc2 / 9.81,
        np.rad2deg(trial.gyr2),
        DEG_G_HEADER,
    )
    out = tmp_path / "knee.npz"
    argv = [
        "pair",
        str(tmp_path / "thigh.csv"),
        str(tmp_path / "shank.csv"),
        "--out",
        str(out),
        "--time-offset-s",
        "0.002",
    ]
    assert main(argv) == EXIT_OK
    printed = capsys.readouterr().out
    assert f"wrote {out}" in printed and f"next: hingeaxis solve {out}" in printed
    paired = read_trial(out)
    np.testing.assert_allclose(paired.gyr2, trial.gyr2, rtol=0, atol=1e-12)
    assert paired.metadata["paired_imus"]["imu2_source"] == str(tmp_path / "shank.csv")
    assert main(argv) == EXIT_USAGE  # the trial exists: not replaced without --overwrite
    assert "already exists; pass --overwrite" in capsys.readouterr().err
    assert (
        main(["pair", str(out), str(tmp_path / "shank.csv"), "--out", str(tmp_path / "x.csv")]) == EXIT_USAGE
    )
    assert "pair reads one IMU's CSV file" in capsys.readouterr().err


def test_an_app_export_with_a_preamble_and_its_own_columns_reads_with_a_column_map(fine, tmp_path):
    """As some IMU apps write: metadata lines, then a header with more columns than needed, time in us."""
    trial = fine.trial.segment(2100, 3100)
    names = {"t": "SampleTimeFine", **{f"{kind}_{axis}": f"{kind.capitalize()}_{axis.upper()}"
                                       for kind in ("acc", "gyr") for axis in "xyz"}}  # fmt: skip
    paths = []
    for k, (acc, gyr) in enumerate(((trial.acc1, trial.gyr1), (trial.acc2, trial.gyr2))):
        header = "PacketCounter,SampleTimeFine,Euler_X,Euler_Y,Euler_Z," + ",".join(
            names[c] for c in IMU_CSV_COLUMNS[1:]
        )
        rows = np.column_stack(
            [np.arange(1000), 1e6 * trial.time_s, np.zeros((1000, 3)), acc, np.rad2deg(gyr)]
        )
        preamble = f"DeviceTag:,{k + 1}\nFirmwareVersion:,2.1.0\nFilterProfile:,General\n"
        path = tmp_path / f"sensor{k + 1}.csv"
        path.write_text(
            preamble + header + "\n" + "".join(",".join(map(repr, r)) + "\n" for r in rows.tolist())
        )
        paths.append(path)
    imu1, imu2 = (read_imu_csv(p, column_map=names, time_unit="us", gyr_unit="deg/s") for p in paths)
    paired = pair_imus(imu1, imu2)
    np.testing.assert_allclose(paired.gyr2, trial.gyr2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(paired.acc1, trial.acc1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(paired.time_s, trial.time_s, rtol=1e-12)


def test_a_clock_offset_left_in_the_stamps_is_found_by_the_estimator():
    """IMU 2's clock 0.5034 s ahead, not given: the pair lags by 50.34 samples, which the estimator's
    search (time_offset_s="auto") finds to the fraction of a sample, with the axes as accurate as on
    the aligned trial (their stds are 0.05-0.06 deg)."""
    sim = simulate_named("random_3d", seed=1, sensor=SensorModel.typical_mems())
    trial = sim.trial
    imu1 = ImuRecording(acc=trial.acc1, gyr=trial.gyr1, sampling_rate_hz=100.0, time_s=trial.time_s)
    imu2 = ImuRecording(acc=trial.acc2, gyr=trial.gyr2, sampling_rate_hz=100.0, time_s=trial.time_s + 0.5034)
    with pytest.warns(DataWarning, match="IMU 2's samples lag IMU 1's by about 503 ms"):
        estimate = identify(pair_imus(imu1, imu2))
    assert estimate.time_offset_s == pytest.approx(0.5034, abs=0.001)
    assert axis_angle_deg(estimate.j1, sim.truth.j1) < 3.0 * estimate.j1_std_deg
    assert axis_angle_deg(estimate.j2, sim.truth.j2) < 3.0 * estimate.j2_std_deg


def test_the_pair_command_takes_imu_2s_own_column_names(capsys, fine, tmp_path):
    """Files that name their columns after the sensor: one map each (IMU 2's defaults to IMU 1's)."""
    trial = fine.trial.segment(2100, 2600)
    for k, (acc, gyr) in enumerate(((trial.acc1, trial.gyr1), (trial.acc2, trial.gyr2)), start=1):
        names = ["time"] + [f"{c}_S{k}" for c in IMU_CSV_COLUMNS[1:]]
        write_imu(tmp_path / f"s{k}.csv", trial.time_s, acc, gyr, ",".join(names))
    maps = [json.dumps({"t": "time", **{c: f"{c}_S{k}" for c in IMU_CSV_COLUMNS[1:]}}) for k in (1, 2)]
    out = tmp_path / "pair.csv"
    argv = [
        "pair",
        str(tmp_path / "s1.csv"),
        str(tmp_path / "s2.csv"),
        "--out",
        str(out),
        "--column-map",
        maps[0],
    ]
    assert main(argv) == EXIT_USAGE  # IMU 2's file has other names
    assert "missing column(s)" in capsys.readouterr().err
    assert main([*argv, "--imu2-column-map", maps[1]]) == EXIT_OK
    paired = read_trial(out)
    np.testing.assert_allclose(paired.gyr2, trial.gyr2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(paired.acc1, trial.acc1, rtol=0, atol=1e-12)


def test_the_pair_command_reads_imu_2_in_its_own_units(capsys, fine, tmp_path):
    """IMU 2 logs deg/s and ms with no units in the header: its own unit flags read it, IMU 1's stay SI."""
    trial = fine.trial.segment(2100, 2600)
    write_imu(tmp_path / "s1.csv", trial.time_s, trial.acc1, trial.gyr1)
    write_imu(tmp_path / "s2.csv", 1e3 * np.asarray(trial.time_s), trial.acc2, np.degrees(trial.gyr2))
    out = tmp_path / "pair.npz"
    argv = ["pair", str(tmp_path / "s1.csv"), str(tmp_path / "s2.csv"), "--out", str(out)]
    assert main(argv) == EXIT_USAGE  # IMU 2's values read as rad/s and s
    capsys.readouterr()
    assert main([*argv, "--imu2-gyr-unit", "deg/s", "--imu2-time-unit", "ms"]) == EXIT_OK
    paired = read_trial(out)
    np.testing.assert_allclose(paired.gyr2, trial.gyr2, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(paired.gyr1, trial.gyr1, rtol=0, atol=0)
