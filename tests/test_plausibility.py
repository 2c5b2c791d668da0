"""Recording checks of the file readers (estimation/plausibility.py): frozen sensors, uniform sampling.

The bad files are built in tmp_path from simulated trials (40 Hz like the real recordings, or the
simulator's 100 Hz), each with one known defect; the good ones are every named motion.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np
import pytest

from design.cli_support import one_line
from design.motions import MOTIONS
from design.sensor_model import SensorModel
from design.simulator import simulate_named
from estimation import DataWarning, read_csv, read_npz, read_trial, write_trial
from estimation.csv_columns import CSV_COLUMNS
from estimation.exceptions import TrialError, UnitError
from estimation.plausibility import (
    GAP_STEP_RATIO,
    RATE_WINDOW_STEPS,
    RATE_WINDOW_TOLERANCE,
    REGULAR_STEP_RATIO,
    check_constant_signals,
    check_uniform_sampling,
)
from estimation.trial import GRAVITY_M_S2, PLAUSIBLE_ACC_NORM_M_S2, Trial, check_signal_units

RATE_HZ = 40.0
COLUMN = {name: k for k, name in enumerate(CSV_COLUMNS)}
IMU_COLUMNS = {
    imu: [COLUMN[f"{s}{imu}_{a}"] for s in ("gyr", "acc") for a in "xyz"] for imu in (1, 2)
}  # fmt: skip


@pytest.fixture(scope="module")
def trial() -> Trial:
    """A noisy simulated 40 Hz trial, 30 s of motion and 2 s of rest: 1361 samples."""
    sensor = SensorModel(sampling_rate_hz=RATE_HZ)
    return simulate_named("random_3d", seed=4, duration_s=30.0, rest_s=2.0, sensor=sensor).trial


def table_of(trial: Trial) -> np.ndarray:
    return np.column_stack([trial.time_s, trial.acc1, trial.gyr1, trial.acc2, trial.gyr2])


def write_table(path: Path, table: np.ndarray, header: list[str] | None = None) -> Path:
    lines = [",".join(header or CSV_COLUMNS)] + [",".join(map(repr, row)) for row in table.tolist()]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def npz_from(trial: Trial, table: np.ndarray, path: Path) -> Path:
    """An NPZ archive of the table's columns, with the trial's rate (built without the Trial checks)."""
    np.savez(
        path,
        time_s=table[:, 0],
        acc1=table[:, 1:4], gyr1=table[:, 4:7], acc2=table[:, 7:10], gyr2=table[:, 10:13],
        sampling_rate_hz=np.float64(trial.sampling_rate_hz),
        metadata_json=np.str_("{}"),
    )  # fmt: skip
    return path


# ------------------------------------------------------------------------------------------------
# Every simulated motion loads (noise-free included); the thresholds have margin on it
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("noise_free", [True, False], ids=["noise_free", "noisy"])
@pytest.mark.parametrize("name", sorted(MOTIONS))
def test_every_simulated_motion_passes_the_recording_checks(tmp_path, name, noise_free):
    sim = simulate_named(name, seed=1, noise_free=noise_free)
    signals = {s: getattr(sim.trial, s) for s in ("acc1", "gyr1", "acc2", "gyr2")}
    check_constant_signals(signals)
    check_signal_units(**signals)
    assert check_uniform_sampling(sim.trial.time_s, source="sim", column="t").size == 0
    for suffix in (".csv", ".npz"):
        back = read_trial(write_trial(sim.trial, tmp_path / f"{name}{suffix}"))
        assert back.n_samples == sim.trial.n_samples


@pytest.mark.parametrize("seed", range(3))
def test_fast_motion_without_rest_keeps_the_accelerometer_median_well_inside_the_band(seed):
    sim = simulate_named("fast", seed=seed, rest_s=0.0)
    low, high = PLAUSIBLE_ACC_NORM_M_S2
    for acc in (sim.trial.acc1, sim.trial.acc2):
        median = float(np.median(np.linalg.norm(acc, axis=1)))
        # fast motion: 10-12 m/s^2; the band (4.9, 29.4) m/s^2 keeps a factor of 2 on both sides
        assert 2.0 * low < median < high / 2.0


# ------------------------------------------------------------------------------------------------
# Accelerometer scale through the readers (the checks of Trial, with the file named)
# ------------------------------------------------------------------------------------------------


def test_accelerometer_in_mg_is_rejected_with_the_fix(tmp_path, trial):
    table = table_of(trial)
    table[:, 1:4] *= 1000.0 / GRAVITY_M_S2
    table[:, 7:10] *= 1000.0 / GRAVITY_M_S2
    path = write_table(tmp_path / "mg.csv", table)
    with pytest.raises(UnitError, match=re.escape(f"{path}: acc1 looks like it is in mg")) as info:
        read_csv(path)
    assert "Load the file with --acc-unit mg" in one_line(str(info.value))
    back = read_csv(path, acc_unit="mg")  # the suggested fix reads the same specific force
    np.testing.assert_allclose(back.acc1, trial.acc1, rtol=1e-15, atol=1e-15)


def test_acc_unit_g_on_a_file_in_m_s2_is_rejected(tmp_path, trial):
    path = write_trial(trial, tmp_path / "si.csv")
    with pytest.raises(UnitError, match="acc1 looks converted from g to m/s\\^2 twice") as info:
        read_csv(path, acc_unit="g")
    assert "must not be loaded with --acc-unit g" in one_line(str(info.value))
    assert read_csv(path).n_samples == trial.n_samples


# ------------------------------------------------------------------------------------------------
# Frozen and disconnected sensors, dead axes
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("imu", [1, 2])
def test_frozen_imu_is_rejected_naming_it_and_its_columns(tmp_path, trial, imu):
    table = table_of(trial)
    table[:, IMU_COLUMNS[imu]] = table[0, IMU_COLUMNS[imu]]  # the last reading repeated
    path = write_table(tmp_path / "frozen.csv", table)
    with pytest.raises(
        TrialError, match=re.escape(f"gyr{imu}/acc{imu} constant over the whole file: sensor frozen")
    ) as info:
        read_csv(path)
    message = str(info.value)
    assert f"gyr{imu}_x, gyr{imu}_y, gyr{imu}_z, acc{imu}_x, acc{imu}_y, acc{imu}_z of IMU {imu}" in message
    assert "check_units=False" in message
    assert read_csv(path, check_units=False).n_samples == trial.n_samples  # the explicit bypass


def test_disconnected_imu_reading_zeros_is_called_frozen_not_a_unit_problem(tmp_path, trial):
    table = table_of(trial)
    table[:, IMU_COLUMNS[1]] = 0.0
    path = write_table(tmp_path / "zeros.csv", table)
    with pytest.raises(TrialError, match=r"gyr1/acc1 constant over the whole file") as info:
        read_csv(path)
    assert not isinstance(info.value, UnitError)
    assert "every sample is zero" in str(info.value)


def test_frozen_imu_in_an_npz_file(tmp_path, trial):
    table = table_of(trial)
    table[:, IMU_COLUMNS[2]] = table[0, IMU_COLUMNS[2]]
    path = npz_from(trial, table, tmp_path / "frozen.npz")
    with pytest.raises(TrialError, match=re.escape(f"{path}: gyr2/acc2 constant over the whole file")):
        read_npz(path)


def test_gyroscope_off_while_the_accelerometer_works(tmp_path, trial):
    table = table_of(trial)
    table[:, 4:7] = 0.0
    path = write_table(tmp_path / "gyr_off.csv", table)
    message = (
        "gyr1 (gyr1_x, gyr1_y, gyr1_z) is constant over the whole file ([0, 0, 0] rad/s in every sample)"
    )
    with pytest.raises(TrialError, match=re.escape(message)) as info:
        read_csv(path)
    assert "while acc1 varies" in str(info.value)


@pytest.mark.parametrize("column", ["gyr2_z", "acc1_y"])
def test_one_dead_axis_is_rejected(tmp_path, trial, column):
    table = table_of(trial)
    table[:, COLUMN[column]] = 0.25
    path = write_table(tmp_path / "dead_axis.csv", table)
    with pytest.raises(
        TrialError, match=re.escape(f"column(s) {column} constant over the whole file (0.25 ")
    ):
        read_csv(path)


def test_dead_axis_is_named_by_the_file_column(tmp_path, trial):
    table = table_of(trial)
    table[:, COLUMN["gyr2_z"]] = 0.0
    header = list(CSV_COLUMNS)
    header[COLUMN["gyr2_z"]] = "GyrZ_shank"
    path = write_table(tmp_path / "mapped.csv", table, header)
    with pytest.raises(TrialError, match=re.escape("column(s) GyrZ_shank (gyr2_z) constant")):
        read_csv(path, column_map={"gyr2_z": "GyrZ_shank"})


def test_an_axis_that_barely_varies_is_accepted(tmp_path, trial):
    table = table_of(trial)
    table[:, COLUMN["gyr2_z"]] = 0.0
    table[::500, COLUMN["gyr2_z"]] = 1e-6  # three samples differ: not frozen
    assert read_csv(write_table(tmp_path / "quiet.csv", table)).n_samples == trial.n_samples


def test_a_trial_built_from_arrays_may_hold_a_sensor_at_rest_without_noise():
    # Synthetic data are legitimate in a Trial: the frozen check belongs to the file readers.
    rest = np.tile([0.0, 0.0, GRAVITY_M_S2], (100, 1))
    trial = Trial(
        acc1=rest, gyr1=np.zeros((100, 3)), acc2=rest, gyr2=np.zeros((100, 3)), sampling_rate_hz=100.0
    )
    assert trial.n_samples == 100


# ------------------------------------------------------------------------------------------------
# Time stamps: jitter passes, a dropped sample warns, gaps and rate changes raise
# ------------------------------------------------------------------------------------------------


def test_jitter_of_forty_percent_of_a_step_passes_silently(tmp_path, trial, caplog):
    table = table_of(trial)
    rng = np.random.default_rng(0)
    table[:, 0] += rng.uniform(-0.2, 0.2, trial.n_samples) / RATE_HZ  # steps vary by up to +-40 %
    with caplog.at_level(logging.WARNING, logger="estimation.formats"):
        back = read_csv(write_table(tmp_path / "jitter.csv", table))
    assert back.sampling_rate_hz == pytest.approx(RATE_HZ, rel=0.01)
    assert caplog.records == []


def test_single_dropped_sample_warns_with_its_line_and_is_accepted(tmp_path, trial):
    table = np.delete(table_of(trial), 700, axis=0)  # data row 700 (line 702) is lost
    path = write_table(tmp_path / "dropped.csv", table)
    with pytest.warns(DataWarning) as record:
        back = read_csv(path)
    assert back.sampling_rate_hz == RATE_HZ
    assert back.n_samples == trial.n_samples - 1
    (warning,) = record
    assert "1 single dropped sample(s)" in str(warning.message)
    assert "before lines 702;" in str(warning.message)  # the sample after the skipped one


def test_five_dropped_samples_in_a_hundred_are_accepted_six_are_not(tmp_path, trial):
    rows = np.arange(400, 400 + 6 * 16, 16)  # 6 isolated dropped samples within 100 steps
    table = table_of(trial)
    with pytest.warns(DataWarning, match="5 single dropped sample"):
        assert read_csv(write_table(tmp_path / "five.csv", np.delete(table, rows[:5], axis=0))).n_samples
    with pytest.raises(
        TrialError, match=r"samples are missing: 6 of the 100 steps from line \d+ to line \d+"
    ):
        read_csv(write_table(tmp_path / "six.csv", np.delete(table, rows, axis=0)))


def test_gap_is_rejected_naming_its_line_size_and_fix(tmp_path, trial):
    table = np.delete(table_of(trial), np.arange(600, 1000), axis=0)  # 10 s lost after data row 599
    path = write_table(tmp_path / "gap.csv", table)
    with pytest.raises(TrialError) as info:
        read_csv(path)
    message = str(info.value)
    assert message.startswith(
        f"{path}, line 602, column t: a gap in the time stamps: 25.0 s follows 14.975 s on line 601"
    )
    assert "a step of 10.025 s, 401 times the median step of 0.025 s (about 400 samples missing" in message
    assert (
        "split the recording there" in message and "resample (interpolate) it to a uniform 40 Hz" in message
    )


def test_two_missing_samples_are_a_gap(tmp_path, trial):
    table = np.delete(table_of(trial), [300, 301], axis=0)
    with pytest.raises(TrialError, match=r"line 302, column t: a gap .*about 2 samples missing"):
        read_csv(write_table(tmp_path / "two.csv", table))


def test_rate_change_is_rejected_naming_where_and_both_rates(tmp_path, trial):
    table = table_of(trial)
    table = np.vstack([table[:600], table[600::2]])  # 40 Hz, then 20 Hz from data row 600
    path = write_table(tmp_path / "rate.csv", table)
    with pytest.raises(TrialError) as info:
        read_csv(path)
    message = str(info.value)
    assert message.startswith(f"{path}, line 603, column t: the sampling rate changes")
    assert "the time step becomes 0.05 s (20 Hz" in message and "median 0.025 s (40 Hz)" in message


def test_small_rate_change_is_rejected(tmp_path, trial):
    table = table_of(trial)
    table[700:, 0] = table[700, 0] + (table[700:, 0] - table[700, 0]) * 0.8  # 50 Hz after row 700
    with pytest.raises(
        TrialError,
        match=r"line 703, column t: the sampling rate changes: here the time step becomes 0\.02 s \(50 Hz",
    ):
        read_csv(write_table(tmp_path / "fifty.csv", table))


def test_gap_in_an_npz_file_names_the_row(tmp_path, trial):
    table = np.delete(table_of(trial), np.arange(600, 1000), axis=0)
    path = npz_from(trial, table, tmp_path / "gap.npz")
    with pytest.raises(
        TrialError, match=re.escape(f"{path}, time_s row 600 (0-based): a gap in the time stamps")
    ):
        read_npz(path)


def test_dropped_sample_in_an_npz_file_warns_with_the_row(tmp_path, trial):
    table = np.delete(table_of(trial), 700, axis=0)
    path = npz_from(trial, table, tmp_path / "dropped.npz")
    with pytest.warns(DataWarning, match="before rows 700;"):
        read_npz(path)


def test_file_without_time_column_is_uniform_by_construction(tmp_path, trial):
    path = write_table(tmp_path / "no_t.csv", table_of(trial)[:, 1:], list(CSV_COLUMNS[1:]))
    assert read_csv(path, sampling_rate_hz=RATE_HZ).sampling_rate_hz == RATE_HZ


# ------------------------------------------------------------------------------------------------
# check_uniform_sampling on its own: the rule's boundaries
# ------------------------------------------------------------------------------------------------


def _stamps(n: int = 400, step: float = 0.01) -> np.ndarray:
    return np.arange(n) * step


@pytest.mark.parametrize("ratio", [REGULAR_STEP_RATIO - 0.01, 1.25, 0.6])
def test_a_step_within_the_jitter_band_is_regular(ratio, caplog):
    t = _stamps()
    t[200:] += (ratio - 1.0) * 0.01
    with caplog.at_level(logging.WARNING, logger="estimation.formats"):
        assert check_uniform_sampling(t, source="x", column="t").size == 0
    assert caplog.records == []


@pytest.mark.parametrize("ratio", [REGULAR_STEP_RATIO + 0.01, 2.0, GAP_STEP_RATIO - 0.01])
def test_a_step_of_about_two_is_one_dropped_sample(ratio):
    t = _stamps()
    t[200:] += (ratio - 1.0) * 0.01
    with pytest.warns(DataWarning, match="1 single dropped sample"):
        np.testing.assert_array_equal(check_uniform_sampling(t, source="x", column="t"), [200])


def test_a_step_above_the_gap_ratio_is_a_gap():
    t = _stamps()
    t[200:] += (GAP_STEP_RATIO + 0.01 - 1.0) * 0.01
    with pytest.raises(TrialError, match=re.escape("x, t row 200 (0-based): a gap in the time stamps")):
        check_uniform_sampling(t, source="x", column="t")


def test_window_tolerance_boundary():
    # A slow drift: each window of 100 steps is off by just under / just over the tolerance.
    for factor, fails in (
        (1.0 + 0.9 * RATE_WINDOW_TOLERANCE, False),
        (1.0 + 1.2 * RATE_WINDOW_TOLERANCE, True),
    ):
        steps = np.full(3 * RATE_WINDOW_STEPS, 0.01)
        steps[2 * RATE_WINDOW_STEPS :] *= factor  # the last third at a slightly lower rate
        t = np.concatenate([[0.0], np.cumsum(steps)])
        if fails:
            with pytest.raises(TrialError, match="the sampling rate changes"):
                check_uniform_sampling(t, source="x", column="t")
        else:
            check_uniform_sampling(t, source="x", column="t")


def test_short_files_skip_the_window_test():
    t = _stamps(RATE_WINDOW_STEPS - 10)
    t[30:] += 0.01  # one dropped sample in 89 steps
    t[60:] += 0.01  # and another
    with pytest.warns(DataWarning, match="2 single dropped sample"):
        np.testing.assert_array_equal(check_uniform_sampling(t, source="x", column="t"), [30, 60])
