"""Reading and writing trials (estimation/formats.py): round trips, options, and every error."""

from __future__ import annotations

import inspect
import json
import logging
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from synthetic_trials import assert_same_data, make_trial

from estimation import csv_format
from estimation.exceptions import DataWarning, TrialError, TrialFormatError, UnitError
from estimation.formats import (
    CSV_COLUMNS,
    NPZ_KEYS,
    SUPPORTED_SUFFIXES,
    read_csv,
    read_npz,
    read_trial,
    read_truth,
    truth_path,
    write_csv,
    write_npz,
    write_trial,
    write_truth,
)
from estimation.trial import GRAVITY_M_S2, MIN_SAMPLES, Trial

RATE_HZ = 100.0
REAL_DATA_HEADER = "t,acc1_x,acc1_y,acc1_z,gyr1_x,gyr1_y,gyr1_z,acc2_x,acc2_y,acc2_z,gyr2_x,gyr2_y,gyr2_z"
SIGNALS = ("acc1", "gyr1", "acc2", "gyr2")


def table_of(trial: Trial) -> np.ndarray:
    """The trial as an (N, 13) table in the order of CSV_COLUMNS."""
    return np.column_stack([trial.time_s, trial.acc1, trial.gyr1, trial.acc2, trial.gyr2])


def write_table(path: Path, header: list[str] | str, rows, *, preamble: str = "") -> Path:
    """Write a CSV by hand: ``rows`` is an array (written with repr) or a list of ready lines."""
    if not isinstance(header, str):
        header = ",".join(header)
    if isinstance(rows, np.ndarray):
        lines = [",".join(map(repr, row)) for row in rows.tolist()]
    else:
        lines = list(rows)
    path.write_text(preamble + header + "\n" + "".join(line + "\n" for line in lines), encoding="utf-8")
    return path


def csv_lines(trial: Trial) -> list[str]:
    return [",".join(map(repr, row)) for row in table_of(trial).tolist()]


@pytest.fixture
def trial() -> Trial:
    return make_trial()


@pytest.fixture
def csv_file(tmp_path: Path, trial: Trial) -> Path:
    return write_table(tmp_path / "trial.csv", list(CSV_COLUMNS), table_of(trial))


# ------------------------------------------------------------------------------------------------
# Round trips
# ------------------------------------------------------------------------------------------------


def test_csv_round_trip_is_exact(tmp_path, trial):
    path = write_trial(trial, tmp_path / "trial.csv")
    assert path == tmp_path / "trial.csv"
    back = read_trial(path)
    assert_same_data(trial, back)
    assert back.sampling_rate_hz == RATE_HZ
    assert dict(back.metadata) == {"source_file": str(path)}


def test_csv_written_header_and_precision(tmp_path, trial):
    path = write_csv(trial, tmp_path / "trial.csv")
    lines = path.read_text(encoding="utf-8").split("\n")
    assert lines[0] == REAL_DATA_HEADER
    assert len(lines) == trial.n_samples + 2 and lines[-1] == ""
    first = [float(cell) for cell in lines[1].split(",")]
    assert first == table_of(trial)[0].tolist()
    assert "\r" not in path.read_text(encoding="utf-8")


def test_csv_round_trip_of_awkward_values(tmp_path):
    n = 50
    rng = np.random.default_rng(7)
    signals = {name: rng.standard_normal((n, 3)) for name in SIGNALS}
    signals["acc1"][0] = [-0.0, 1e-300, 5e-324]
    signals["gyr2"][1] = [1.0 / 3.0, 0.1 + 0.2, -1e300]
    time_s = 12345.678 + np.cumsum(rng.uniform(0.0099, 0.0101, n))
    trial = Trial(**signals, sampling_rate_hz=RATE_HZ, time_s=time_s, check_units=False)
    back = read_csv(write_csv(trial, tmp_path / "a.csv"), sampling_rate_hz=RATE_HZ, check_units=False)
    assert_same_data(trial, back)
    assert np.signbit(back.acc1[0, 0])


@settings(max_examples=25, deadline=None)
@given(
    values=hnp.arrays(
        np.float64,
        (MIN_SAMPLES, 12),
        elements=st.floats(allow_nan=False, allow_infinity=False, width=64),
    )
)
def test_csv_round_trip_of_any_finite_floats(values):
    signals = {name: values[:, 3 * k : 3 * k + 3] for k, name in enumerate(SIGNALS)}
    trial = Trial(**signals, sampling_rate_hz=RATE_HZ, check_units=False)
    with tempfile.TemporaryDirectory() as folder:
        back = read_csv(write_csv(trial, Path(folder) / "h.csv"), check_units=False)
    assert_same_data(trial, back)


def test_npz_round_trip_is_exact(tmp_path):
    metadata = {"subject": "S01", "j1": [0.0, 0.0, 1.0], "nested": {"a": 1, "b": None}, "ok": True}
    rng = np.random.default_rng(3)
    time_s = 3.0 + np.arange(120) / 40.0 + rng.uniform(-1e-4, 1e-4, 120)
    trial = make_trial(120, rate_hz=40.0, time_s=time_s, metadata=metadata)
    path = write_trial(trial, tmp_path / "trial.npz")
    back = read_trial(path)
    assert_same_data(trial, back)
    assert back.sampling_rate_hz == 40.0
    assert dict(back.metadata) == {**metadata, "source_file": str(path)}


def test_npz_file_layout(tmp_path, trial):
    path = write_npz(trial, tmp_path / "trial.npz")
    with np.load(path, allow_pickle=False) as archive:
        assert sorted(archive.files) == sorted(NPZ_KEYS)
        for name in SIGNALS:
            assert archive[name].shape == (trial.n_samples, 3)
            assert archive[name].dtype == np.float64
        assert archive["time_s"].shape == (trial.n_samples,)
        assert archive["sampling_rate_hz"].shape == ()
        assert json.loads(str(archive["metadata_json"])) == {}


def test_npz_read_replaces_a_stored_source_file(tmp_path, csv_file):
    from_csv = read_trial(csv_file)
    path = write_trial(from_csv, tmp_path / "copy.npz")
    assert read_trial(path).metadata["source_file"] == str(path)


def test_npz_path_is_written_as_given(tmp_path, trial):
    path = write_npz(trial, tmp_path / "archive.data")
    assert path.exists()
    assert not (tmp_path / "archive.data.npz").exists()
    assert_same_data(trial, read_npz(path))


def test_suffix_is_case_insensitive(tmp_path, trial):
    for name in ("UPPER.CSV", "UPPER.NPZ"):
        assert_same_data(trial, read_trial(write_trial(trial, tmp_path / name)))


def test_write_accepts_strings_and_returns_a_path(tmp_path, trial):
    path = write_trial(trial, str(tmp_path / "s.csv"))
    assert isinstance(path, Path)
    read_trial(str(path))


# ------------------------------------------------------------------------------------------------
# Reading CSV: layout, column_map, units, time
# ------------------------------------------------------------------------------------------------


def test_real_data_header_with_40_hz_time_stamps(tmp_path):
    trial = make_trial(200, rate_hz=40.0)
    path = write_table(tmp_path / "ring.csv", REAL_DATA_HEADER, csv_lines(trial))
    back = read_trial(path)
    assert back.sampling_rate_hz == 40.0
    assert_same_data(trial, back)


def test_the_rate_of_jittered_time_stamps_is_their_intervals_over_their_span(tmp_path):
    """Each stamp up to 5 ms off at 40 Hz (host time stamps): 1 / median(step) was 0.7 % off; the
    intervals over the span are off by about the jitter over the length (5 ms / 66 s)."""
    trial = make_trial(2650, rate_hz=40.0)
    table = table_of(trial)
    table[:, 0] += np.random.default_rng(0).uniform(-0.005, 0.005, trial.n_samples)
    back = read_trial(write_table(tmp_path / "jittered.csv", CSV_COLUMNS, table))
    step = np.median(np.diff(table[:, 0]))
    assert abs(1.0 / step / 40.0 - 1.0) > 3e-3  # the median alone
    assert back.sampling_rate_hz == pytest.approx(40.0, rel=2e-4)
    # A gap of three missing samples counts four intervals.
    gapped = np.delete(table, [100, 101, 102], axis=0)
    gapped[:, 0] = np.delete(trial.time_s, [100, 101, 102])
    with pytest.warns(DataWarning, match="filled 3 missing"):
        back = read_trial(write_table(tmp_path / "gap.csv", CSV_COLUMNS, gapped), fill_gaps_s=0.1)
    assert back.sampling_rate_hz == 40.0 and back.n_samples == trial.n_samples


def test_a_row_written_twice_is_dropped_and_later_lines_are_still_named_right(tmp_path):
    trial = make_trial(200)
    table = table_of(trial)
    lines = csv_lines(trial)
    twice = lines[:10] + [lines[9]] + lines[10:]  # data row 10 again: file line 12 (header on line 1)
    path = write_table(tmp_path / "twice.csv", CSV_COLUMNS, twice)
    with pytest.warns(DataWarning, match=r"dropped 1 row\(s\) that repeat the row before .* \(lines 12\)"):
        back = read_trial(path)
    assert_same_data(trial, back)
    # A repeated time stamp with other values is no copy: still refused, at its own line.
    later = table.copy()
    later[100, 0] = later[99, 0]
    rows = [",".join(map(repr, row)) for row in later.tolist()]
    path = write_table(tmp_path / "later.csv", CSV_COLUMNS, rows[:10] + [rows[9]] + rows[10:])
    with pytest.warns(DataWarning, match="lines 12"), pytest.raises(TrialError, match=r"line 103, column t"):
        read_trial(path)


def test_shuffled_columns_and_extra_columns(tmp_path, trial, caplog):
    table = table_of(trial)
    order = np.random.default_rng(0).permutation(len(CSV_COLUMNS))
    header = [CSV_COLUMNS[i] for i in order]
    header.insert(4, "temperature")
    rows = np.insert(table[:, order], 4, 21.5, axis=1)
    path = write_table(tmp_path / "shuffled.csv", header, rows)
    with caplog.at_level(logging.DEBUG, logger="estimation.formats"):
        back = read_csv(path)
    assert_same_data(trial, back)
    assert "ignoring column(s) 'temperature'" in caplog.text


def test_text_in_an_ignored_column_is_read_by_the_slow_path(tmp_path, trial):
    header = [*CSV_COLUMNS, "label"]
    lines = [line + ",walking" for line in csv_lines(trial)]
    back = read_csv(write_table(tmp_path / "labels.csv", header, lines))
    assert_same_data(trial, back)


def test_clean_file_is_parsed_in_one_numpy_pass(csv_file, trial, monkeypatch):
    def fail(*args, **kwargs):
        raise AssertionError("the row-by-row scan must not run for a clean file")

    monkeypatch.setattr(csv_format, "_scan_csv", fail)
    assert_same_data(trial, read_csv(csv_file))


def test_comments_blank_lines_bom_crlf_whitespace_and_quotes(tmp_path, trial):
    header = ",".join(f'"{name}"' for name in CSV_COLUMNS)
    lines = [" , ".join(row.split(",")) for row in csv_lines(trial)]
    text = "# exported by a logger\n\n#   rate: 100 Hz\n" + header + "\n" + "\n".join(lines) + "\n\n\n"
    path = tmp_path / "messy.csv"
    path.write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode("utf-8"))
    assert_same_data(trial, read_csv(path))


def test_column_map(tmp_path, trial):
    column_map = {name: f"{name.upper()}_thigh" for name in CSV_COLUMNS if name != "t"}
    column_map["t"] = "Timestamp"
    header = [column_map[name] for name in CSV_COLUMNS]
    path = write_table(tmp_path / "mapped.csv", header, table_of(trial))
    assert_same_data(trial, read_trial(path, column_map=column_map))


def test_column_map_may_cover_only_some_columns(tmp_path, trial):
    header = list(CSV_COLUMNS)
    header[CSV_COLUMNS.index("gyr1_x")] = "GyrX_thigh"
    path = write_table(tmp_path / "partial.csv", header, table_of(trial))
    assert_same_data(trial, read_csv(path, column_map={"gyr1_x": "GyrX_thigh"}))


def test_a_leading_minus_reads_a_column_negated(tmp_path, trial, caplog):
    """A gyroscope stored as (x, -z, y) of the sensor's axes: the map restores the trial exactly."""
    table = table_of(trial)
    x, y, z = (CSV_COLUMNS.index(f"gyr2_{axis}") for axis in "xyz")
    table[:, [y, z]] = np.column_stack([-trial.gyr2[:, 2], trial.gyr2[:, 1]])
    path = write_table(tmp_path / "remapped.csv", list(CSV_COLUMNS), table)
    with caplog.at_level(logging.INFO, logger="estimation.formats"):
        read = read_csv(path, column_map={"gyr2_y": "gyr2_z", "gyr2_z": " - gyr2_y "})
    assert_same_data(trial, read)
    assert "read negated, as the column map says: gyr2_z = -gyr2_y" in caplog.text
    assert not np.array_equal(read_csv(path).gyr2, trial.gyr2)


def test_a_negated_column_takes_its_unit_from_the_header(tmp_path, trial):
    header = [f"{name} [deg/s]" if name.startswith("gyr") else name for name in CSV_COLUMNS]
    table = table_of(trial)
    table[:, 4:7] = np.rad2deg(table[:, 4:7])
    table[:, 10:13] = np.rad2deg(table[:, 10:13])
    table[:, CSV_COLUMNS.index("gyr1_x")] *= -1.0
    read = read_csv(write_table(tmp_path / "deg.csv", header, table), column_map={"gyr1_x": "-gyr1_x"})
    np.testing.assert_allclose(read.gyr1, trial.gyr1, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(
    ("column_map", "words"),
    [
        ({"t": "-t"}, "the time column cannot be negated"),
        ({"gyr1_x": "-"}, "which names no column"),
        ({"gyr1_x": "-gyr1_y"}, "gyr1_x, gyr1_y -> 'gyr1_y'"),
    ],
)
def test_negations_that_name_no_column_or_time_are_errors(csv_file, column_map, words):
    with pytest.raises(TrialFormatError, match=re.escape(words)):
        read_csv(csv_file, column_map=column_map)


def test_a_missing_negated_column_is_named_with_its_sign(csv_file):
    with pytest.raises(TrialFormatError, match=re.escape("missing column(s) gyr1_x (mapped to '-GyrX')")):
        read_csv(csv_file, column_map={"gyr1_x": "-GyrX"})


def test_column_map_unknown_key_lists_the_valid_keys(csv_file):
    with pytest.raises(TrialFormatError, match=r"column_map has unknown key\(s\) 'GyrX_thigh'") as info:
        read_csv(csv_file, column_map={"GyrX_thigh": "gyr1_x"})
    assert ", ".join(CSV_COLUMNS) in str(info.value)


@pytest.mark.parametrize("column_map", [["t"], "t"])
def test_column_map_must_be_a_mapping(csv_file, column_map):
    with pytest.raises(TrialFormatError, match="column_map must be a mapping"):
        read_csv(csv_file, column_map=column_map)


def test_column_map_values_must_be_strings(csv_file):
    with pytest.raises(
        TrialFormatError,
        match=re.escape("column_map['gyr1_x'] must be a column name (str); got int 3"),
    ):
        read_csv(csv_file, column_map={"gyr1_x": 3})


def test_column_map_may_not_assign_one_column_twice(csv_file):
    with pytest.raises(TrialFormatError, match="acc1_x, gyr1_x -> 'acc1_x'"):
        read_csv(csv_file, column_map={"gyr1_x": "acc1_x"})


def test_missing_mapped_column_is_named_with_its_mapping(csv_file):
    with pytest.raises(
        TrialFormatError, match=re.escape("missing column(s) gyr1_x (mapped to 'GyrX_thigh')")
    ):
        read_csv(csv_file, column_map={"gyr1_x": "GyrX_thigh"})


def test_gyro_in_deg_per_s_is_converted_exactly(tmp_path, trial):
    table = table_of(trial)
    gyr = [CSV_COLUMNS.index(name) for name in CSV_COLUMNS if name.startswith("gyr")]
    table[:, gyr] = np.rad2deg(table[:, gyr])
    path = write_table(tmp_path / "deg.csv", list(CSV_COLUMNS), table)
    back = read_csv(path, gyr_unit="deg/s")
    np.testing.assert_array_equal(back.gyr1, np.deg2rad(table[:, 4:7]))
    np.testing.assert_array_equal(back.gyr2, np.deg2rad(table[:, 10:13]))
    np.testing.assert_array_equal(back.acc1, trial.acc1)
    np.testing.assert_allclose(back.gyr1, trial.gyr1, rtol=1e-15, atol=0.0)


def test_gyro_in_deg_per_s_without_the_option_raises_unit_error(tmp_path, trial):
    table = table_of(trial)
    table[:, 4:7] = np.rad2deg(table[:, 4:7])
    path = write_table(tmp_path / "deg.csv", list(CSV_COLUMNS), table)
    with pytest.raises(UnitError, match=f"{re.escape(str(path))}: gyr1 looks like deg/s") as info:
        read_csv(path)
    assert "gyr_unit='deg/s'" in str(info.value)
    read_csv(path, check_units=False)  # the explicit bypass


def test_accelerometer_in_g_is_converted_exactly(tmp_path, trial):
    table = table_of(trial)
    table[:, 1:4] /= GRAVITY_M_S2
    table[:, 7:10] /= GRAVITY_M_S2
    path = write_table(tmp_path / "g.csv", list(CSV_COLUMNS), table)
    back = read_csv(path, acc_unit="g")
    np.testing.assert_array_equal(back.acc1, table[:, 1:4] * GRAVITY_M_S2)
    np.testing.assert_array_equal(back.acc2, table[:, 7:10] * GRAVITY_M_S2)
    np.testing.assert_array_equal(back.gyr1, trial.gyr1)


def test_accelerometer_in_mg_is_converted_exactly(tmp_path, trial):
    table = table_of(trial)
    table[:, 1:4] *= 1000.0 / GRAVITY_M_S2
    table[:, 7:10] *= 1000.0 / GRAVITY_M_S2
    path = write_table(tmp_path / "mg.csv", list(CSV_COLUMNS), table)
    back = read_csv(path, acc_unit="mg")
    np.testing.assert_array_equal(back.acc1, table[:, 1:4] * (GRAVITY_M_S2 / 1000.0))
    np.testing.assert_array_equal(back.acc2, table[:, 7:10] * (GRAVITY_M_S2 / 1000.0))


def test_accelerometer_in_g_without_the_option_raises_unit_error(tmp_path, trial):
    table = table_of(trial)
    table[:, 7:10] /= GRAVITY_M_S2
    path = write_table(tmp_path / "g.csv", list(CSV_COLUMNS), table)
    with pytest.raises(UnitError, match="acc2 looks like it is in units of g") as info:
        read_csv(path)
    assert "acc_unit='g'" in str(info.value)


def test_time_in_ms_is_converted_and_the_rate_inferred(tmp_path, trial):
    table = table_of(trial)
    table[:, 0] = np.arange(trial.n_samples) * 10.0  # ms
    path = write_table(tmp_path / "ms.csv", list(CSV_COLUMNS), table)
    back = read_trial(path, time_unit="ms")
    np.testing.assert_array_equal(back.time_s, table[:, 0] / 1000.0)
    assert back.sampling_rate_hz == RATE_HZ


def test_time_in_ms_without_the_option_is_rejected_with_a_hint(tmp_path, trial):
    table = table_of(trial)
    table[:, 0] = np.arange(trial.n_samples) * 10.0
    path = write_table(tmp_path / "ms.csv", list(CSV_COLUMNS), table)
    with pytest.raises(
        TrialError, match=r"median step of 10 s, i\.e\. 0\.1 Hz, outside \[1, 100000\] Hz"
    ) as info:
        read_csv(path)
    assert "time_unit='ms'" in str(info.value)
    with pytest.raises(TrialError, match="time_unit='ms'"):
        read_csv(path, sampling_rate_hz=RATE_HZ)


@pytest.mark.parametrize(
    "option, valid",
    [
        ("gyr_unit", "'rad/s', 'deg/s'"),
        ("acc_unit", "'m/s^2', 'g', 'mg'"),
        ("time_unit", "'s', 'ms', 'us', 'ns'"),
    ],
)
@pytest.mark.parametrize("suffix", SUPPORTED_SUFFIXES)
def test_unknown_unit_lists_the_valid_ones(tmp_path, option, valid, suffix):
    # The unit is checked before the file is opened, so the file need not exist.
    with pytest.raises(TrialFormatError, match=re.escape(f"{option} must be one of {valid}; got 'dps'")):
        read_trial(tmp_path / f"absent{suffix}", **{option: "dps"})


@pytest.mark.parametrize("rate_hz", [40.0, 100.0, 128.0, 1000.0, 60.0, 1.0 / 0.007])
def test_inferred_sampling_rate(tmp_path, rate_hz):
    trial = make_trial(100, rate_hz=rate_hz)
    back = read_csv(write_csv(trial, tmp_path / "r.csv"))
    assert back.sampling_rate_hz == pytest.approx(rate_hz, rel=1e-9)
    if rate_hz in (40.0, 100.0, 128.0, 1000.0, 60.0):
        assert back.sampling_rate_hz == rate_hz  # rounded to 10 significant digits


def test_inferred_rate_uses_the_median_step(tmp_path, trial):
    table = np.delete(table_of(trial), 60, axis=0)  # one dropped sample does not change the median step
    path = write_table(tmp_path / "dropped.csv", list(CSV_COLUMNS), table)
    with pytest.warns(DataWarning, match="1 single dropped sample"):
        assert read_csv(path).sampling_rate_hz == RATE_HZ


def test_given_rate_must_agree_with_the_time_stamps(csv_file):
    assert read_csv(csv_file, sampling_rate_hz=RATE_HZ).sampling_rate_hz == RATE_HZ
    message = (
        f"{csv_file}: sampling_rate_hz=50 Hz (a step of 0.02 s) disagrees with the t column: its median "
        "step of 0.01 s means 100 Hz"
    )
    with pytest.raises(TrialError, match=re.escape(message)) as info:
        read_csv(csv_file, sampling_rate_hz=50.0)
    assert "omit sampling_rate_hz to use the rate of the time stamps" in str(info.value)


@pytest.mark.parametrize("rate_hz, accepted", [(100.9, True), (99.1, True), (101.2, False), (98.8, False)])
def test_given_rate_may_differ_from_the_time_stamps_by_one_percent(csv_file, rate_hz, accepted):
    if accepted:
        assert read_csv(csv_file, sampling_rate_hz=rate_hz).sampling_rate_hz == rate_hz
    else:
        with pytest.raises(TrialError, match=f"sampling_rate_hz={rate_hz:g} Hz .* means 100 Hz"):
            read_csv(csv_file, sampling_rate_hz=rate_hz)


def test_rate_message_depends_on_the_time_unit_given(tmp_path, trial):
    """A 100 Hz file with t in ms: the message names the real problem for what was passed."""
    table = table_of(trial)
    table[:, 0] = np.arange(trial.n_samples) * 10.0  # ms
    path = write_table(tmp_path / "ms.csv", list(CSV_COLUMNS), table)
    # time_unit='ms' given, the rate wrong: the rate is the problem, not the unit
    with pytest.raises(TrialError, match=r"sampling_rate_hz=40 Hz .* disagrees with the t column") as info:
        read_csv(path, time_unit="ms", sampling_rate_hz=40.0)
    message = str(info.value)
    assert "(t read in ms) means 100 Hz" in message
    assert "must be in seconds" not in message and "time_unit='ms'" not in message
    # the rate right but time_unit='ms' missing: the unit is the problem
    with pytest.raises(TrialError, match="the t column looks like milliseconds") as info:
        read_csv(path, sampling_rate_hz=RATE_HZ)
    assert "load the file with time_unit='ms'" in str(info.value)
    # stamps in s read with time_unit='ms'
    seconds = write_table(tmp_path / "s.csv", list(CSV_COLUMNS), table_of(trial))
    with pytest.raises(TrialError, match="the t column looks like seconds") as info:
        read_csv(seconds, time_unit="ms", sampling_rate_hz=RATE_HZ)
    assert "without time_unit='ms'" in str(info.value)
    assert read_csv(path, time_unit="ms", sampling_rate_hz=RATE_HZ).sampling_rate_hz == RATE_HZ


def test_rate_message_reads_right_on_the_command_line(tmp_path, trial):
    from design.cli_support import one_line

    table = table_of(trial)
    table[:, 0] = np.arange(trial.n_samples) * 10.0
    path = write_table(tmp_path / "ms.csv", list(CSV_COLUMNS), table)
    with pytest.raises(TrialError) as info:
        read_csv(path, time_unit="ms", sampling_rate_hz=40.0)
    assert "omit --sampling-rate-hz to use the rate of the time stamps" in one_line(str(info.value))


def test_no_time_column_with_a_sampling_rate(tmp_path, trial):
    path = write_table(tmp_path / "no_t.csv", list(CSV_COLUMNS[1:]), table_of(trial)[:, 1:])
    back = read_trial(path, sampling_rate_hz=RATE_HZ)
    np.testing.assert_array_equal(back.time_s, np.arange(trial.n_samples) / RATE_HZ)
    np.testing.assert_array_equal(back.gyr2, trial.gyr2)


def test_no_time_column_and_no_sampling_rate(tmp_path, trial):
    path = write_table(tmp_path / "no_t.csv", list(CSV_COLUMNS[1:]), table_of(trial)[:, 1:])
    with pytest.raises(
        TrialFormatError, match=r"no_t\.csv: no time column 't' in the header on line 1"
    ) as info:
        read_csv(path)
    assert "pass sampling_rate_hz" in str(info.value)


def test_explicitly_mapped_time_column_is_required(tmp_path, trial):
    path = write_table(tmp_path / "no_t.csv", list(CSV_COLUMNS[1:]), table_of(trial)[:, 1:])
    with pytest.raises(TrialFormatError, match=re.escape("missing column(s) t (mapped to 'time')")):
        read_csv(path, column_map={"t": "time"}, sampling_rate_hz=RATE_HZ)


# ------------------------------------------------------------------------------------------------
# Malformed CSV: the message names the file, the 1-based line and the column
# ------------------------------------------------------------------------------------------------


def corrupt(path: Path, trial: Trial, row: int, column: str, cell: str, *, preamble: str = "") -> Path:
    lines = csv_lines(trial)
    cells = lines[row].split(",")
    cells[CSV_COLUMNS.index(column)] = cell
    lines[row] = ",".join(cells)
    return write_table(path, list(CSV_COLUMNS), lines, preamble=preamble)


def test_non_numeric_cell_message_matches_the_documented_form(tmp_path, trial):
    path = corrupt(tmp_path / "trial.csv", trial, 15, "gyr1_y", "abc")  # data row 15 is line 17
    message = f"{path}, line 17, column gyr1_y: could not parse 'abc' as a number"
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_trial(path)


@pytest.mark.parametrize("cell", ["abc", "", "1;5", "1_000", "0x10", "# note", "--1", "1.2.3", " "])
def test_unparseable_cells(tmp_path, trial, cell):
    path = corrupt(tmp_path / "trial.csv", trial, 3, "acc2_z", cell)
    message = f"trial.csv, line 5, column acc2_z: could not parse {cell.strip()!r} as a number"
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_csv(path)


def test_line_numbers_count_comments_and_blank_lines(tmp_path, trial):
    path = corrupt(tmp_path / "c.csv", trial, 0, "t", "x", preamble="# one\n\n# three\n")
    with pytest.raises(TrialFormatError, match=re.escape("c.csv, line 5, column t: could not parse 'x'")):
        read_csv(path)


def test_blank_lines_in_the_data_are_counted(tmp_path, trial):
    lines = csv_lines(trial)
    lines[10:10] = ["", ""]
    lines[20] = lines[20].replace(",", ",oops", 1)  # data row 18, line 22
    path = write_table(tmp_path / "b.csv", list(CSV_COLUMNS), lines)
    with pytest.raises(
        TrialFormatError, match=re.escape("b.csv, line 22, column acc1_x: could not parse 'oops")
    ):
        read_csv(path)


def test_bad_cell_is_labelled_with_the_mapped_name(tmp_path, trial):
    lines = csv_lines(trial)
    header = list(CSV_COLUMNS)
    header[CSV_COLUMNS.index("gyr1_y")] = "GyrY"
    cells = lines[0].split(",")
    cells[CSV_COLUMNS.index("gyr1_y")] = "n/a"
    lines[0] = ",".join(cells)
    path = write_table(tmp_path / "m.csv", header, lines)
    with pytest.raises(
        TrialFormatError,
        match=re.escape("m.csv, line 2, column GyrY (gyr1_y): could not parse 'n/a'"),
    ):
        read_csv(path, column_map={"gyr1_y": "GyrY"})


def test_short_row(tmp_path, trial):
    lines = csv_lines(trial)
    lines[7] = ",".join(lines[7].split(",")[:11])
    path = write_table(tmp_path / "short.csv", list(CSV_COLUMNS), lines)
    message = "short.csv, line 9, column gyr2_y: the row ends after 11 of the header's 13 fields"
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_csv(path)


def test_long_row(tmp_path, trial):
    lines = csv_lines(trial)
    lines[30] += ",0.5"
    path = write_table(tmp_path / "long.csv", list(CSV_COLUMNS), lines)
    message = "long.csv, line 32, column gyr2_z: the row has 14 fields but the header has 13"
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_csv(path)


def test_every_row_longer_than_the_header(tmp_path, trial):
    lines = [line + ",1" for line in csv_lines(trial)]
    path = write_table(tmp_path / "wide.csv", list(CSV_COLUMNS), lines)
    with pytest.raises(TrialFormatError, match=r"wide\.csv, line 2, column gyr2_z: the row has 14 fields"):
        read_csv(path)


@pytest.mark.parametrize("cell", ["nan", "NaN", "inf", "-inf"])
def test_non_finite_cell_names_line_and_column(tmp_path, trial, cell):
    path = corrupt(tmp_path / "nan.csv", trial, 40, "gyr2_x", cell)
    with pytest.raises(
        TrialError, match=r"nan\.csv, line 42, column gyr2_x: -?(nan|inf) is not a finite number"
    ):
        read_csv(path)


def test_non_finite_value_in_an_ignored_column_is_fine(tmp_path, trial):
    lines = [line + ",nan" for line in csv_lines(trial)]
    assert_same_data(trial, read_csv(write_table(tmp_path / "x.csv", [*CSV_COLUMNS, "spare"], lines)))


def test_time_stamps_that_do_not_increase(tmp_path, trial):
    table = table_of(trial)
    table[50, 0] = table[49, 0]
    path = write_table(tmp_path / "t.csv", list(CSV_COLUMNS), table)
    message = "t.csv, line 52, column t: time stamps must increase strictly; 0.49 s follows 0.49 s on line 51"
    with pytest.raises(TrialError, match=re.escape(message)):
        read_csv(path)


def test_missing_columns_name_file_missing_and_found(tmp_path, trial):
    keep = [i for i, name in enumerate(CSV_COLUMNS) if name not in ("gyr2_x", "acc1_z")]
    path = write_table(tmp_path / "few.csv", [CSV_COLUMNS[i] for i in keep], table_of(trial)[:, keep])
    with pytest.raises(
        TrialFormatError, match=r"few\.csv: missing column\(s\) acc1_z, gyr2_x; the header"
    ) as info:
        read_csv(path)
    message = str(info.value)
    assert "on line 1 has 11 column(s): 't', 'acc1_x'" in message
    assert "column_map" in message


def test_semicolon_separated_file_is_detected_or_gets_a_hint(tmp_path, trial):
    path = write_table(
        tmp_path / "semi.csv",
        ";".join(CSV_COLUMNS),
        [line.replace(",", ";") for line in csv_lines(trial)],
    )
    assert_same_data(trial, read_csv(path))  # more dialects in test_csv_dialects.py
    with pytest.raises(TrialFormatError, match=re.escape("it has them: pass delimiter=';'")):
        read_csv(path, delimiter=",")


def test_duplicated_column(tmp_path, trial):
    header = [*CSV_COLUMNS, "gyr1_x"]
    lines = [line + ",0" for line in csv_lines(trial)]
    path = write_table(tmp_path / "dup.csv", header, lines)
    with pytest.raises(
        TrialFormatError,
        match=re.escape("column 'gyr1_x' appears 2 times in the header on line 1 (fields 5, 14)"),
    ):
        read_csv(path)


def test_duplicated_ignored_columns_are_fine(tmp_path, trial):
    lines = [line + ",1,2" for line in csv_lines(trial)]
    assert_same_data(trial, read_csv(write_table(tmp_path / "d.csv", [*CSV_COLUMNS, "x", "x"], lines)))


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n"])
def test_file_without_header(tmp_path, text):
    path = tmp_path / "empty.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(TrialFormatError, match=r"empty\.csv: no header line"):
        read_csv(path)


@pytest.mark.parametrize("tail", ["", "\n", "\n  \n\n"])
def test_header_without_data(tmp_path, tail):
    path = tmp_path / "header_only.csv"
    path.write_text(REAL_DATA_HEADER + tail, encoding="utf-8")
    with pytest.raises(TrialFormatError, match=r"header_only\.csv: no data rows after the header on line 1"):
        read_csv(path)


def test_too_few_rows(tmp_path):
    trial = make_trial(MIN_SAMPLES)
    lines = csv_lines(trial)[: MIN_SAMPLES - 1]
    path = write_table(tmp_path / "few.csv", list(CSV_COLUMNS), lines)
    with pytest.raises(
        TrialError,
        match=f"few.csv: a trial needs at least {MIN_SAMPLES} samples; got {MIN_SAMPLES - 1}",
    ):
        read_csv(path)


def test_not_utf8_text(tmp_path):
    path = tmp_path / "binary.csv"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00\x00")
    with pytest.raises(TrialFormatError, match=r"binary\.csv, line 1: the header is not UTF-8 text"):
        read_csv(path)


def test_bad_utf8_in_a_data_row(tmp_path, trial):
    lines = csv_lines(trial)
    path = tmp_path / "latin.csv"
    body = (REAL_DATA_HEADER + "\n" + "\n".join(lines[:5]) + "\n").encode("utf-8")
    bad = lines[5].replace(",", ",\xb0", 1).encode("latin-1")
    path.write_bytes(body + bad + b"\n" + ("\n".join(lines[6:]) + "\n").encode("utf-8"))
    with pytest.raises(TrialFormatError, match=r"latin\.csv, line 7, column acc1_x: could not parse"):
        read_csv(path)


def test_missing_file(tmp_path):
    for name in ("absent.csv", "absent.npz"):
        with pytest.raises(FileNotFoundError):
            read_trial(tmp_path / name)


# ------------------------------------------------------------------------------------------------
# Suffixes, overwriting
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name, found", [("trial.txt", "'.txt'"), ("trial.csv.gz", "'.gz'"), ("trial", None)])
def test_unsupported_suffix(tmp_path, trial, name, found):
    expected = f"unsupported file suffix {found}" if found else "no file suffix"
    for call in (lambda p: read_trial(p), lambda p: write_trial(trial, p)):
        with pytest.raises(
            TrialFormatError,
            match=re.escape(f"{name}: {expected}; supported suffixes are .csv, .npz"),
        ):
            call(tmp_path / name)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", SUPPORTED_SUFFIXES)
def test_existing_file_is_never_overwritten_by_default(tmp_path, trial, suffix):
    path = tmp_path / f"trial{suffix}"
    path.write_bytes(b"precious")
    with pytest.raises(FileExistsError, match="already exists; pass overwrite=True to replace it"):
        write_trial(trial, path)
    assert path.read_bytes() == b"precious"
    write_trial(trial, path, overwrite=True)
    assert_same_data(trial, read_trial(path))


def test_overwrite_replaces_a_longer_file(tmp_path, trial):
    path = write_trial(make_trial(300), tmp_path / "t.csv")
    write_trial(trial, path, overwrite=True)
    assert read_trial(path).n_samples == trial.n_samples


def test_missing_parent_directories_are_created(tmp_path, trial):
    path = write_trial(trial, tmp_path / "a" / "b" / "trial.npz")
    assert path.is_file()


def test_failed_write_leaves_no_partial_file(tmp_path, trial, monkeypatch):
    def broken_savez(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken_savez)
    with pytest.raises(OSError, match="disk full"):
        write_npz(trial, tmp_path / "t.npz")
    assert not (tmp_path / "t.npz").exists()


@pytest.mark.parametrize("writer", [write_trial, write_csv, write_npz])
def test_writing_something_that_is_not_a_trial(tmp_path, writer):
    with pytest.raises(TypeError, match="expected a Trial to write; got ndarray"):
        writer(np.zeros((30, 12)), tmp_path / "x.csv")


# ------------------------------------------------------------------------------------------------
# NPZ errors
# ------------------------------------------------------------------------------------------------


def npz_arrays(trial: Trial) -> dict[str, np.ndarray]:
    return {
        "acc1": trial.acc1, "gyr1": trial.gyr1, "acc2": trial.acc2, "gyr2": trial.gyr2,
        "time_s": trial.time_s, "sampling_rate_hz": np.float64(trial.sampling_rate_hz),
        "metadata_json": np.str_("{}"),
    }  # fmt: skip


@pytest.mark.parametrize("key", NPZ_KEYS)
def test_npz_missing_key(tmp_path, trial, key):
    from design.cli_support import one_line

    arrays = npz_arrays(trial)
    del arrays[key]
    path = tmp_path / "partial.npz"
    np.savez(path, **arrays)
    with pytest.raises(TrialFormatError, match=rf"partial\.npz: missing key\(s\) {key}=\(") as info:
        read_trial(path)
    message = str(info.value)
    held = {
        "acc1": "acc1=(120, 3) float64", "time_s": "time_s=(120,) float64",
        "sampling_rate_hz": "sampling_rate_hz=() float64", "metadata_json": "metadata_json=() <U2",
    }  # fmt: skip
    for other, text in held.items():
        if other != key:
            assert text in message, (text, message)
    # The key names survive the command line's rewording of option names into flags.
    assert "--sampling-rate-hz" not in one_line(message)
    assert "sampling_rate_hz=()" in one_line(message)


def test_npz_extra_keys_are_ignored(tmp_path, trial):
    path = tmp_path / "extra.npz"
    np.savez(path, **npz_arrays(trial), notes=np.arange(3))
    assert_same_data(trial, read_npz(path))


def test_npz_object_arrays_are_refused(tmp_path, trial):
    arrays = npz_arrays(trial)
    arrays["acc1"] = np.array([{"evil": 1}] * 3, dtype=object)
    path = tmp_path / "pickled.npz"
    np.savez(path, **arrays)
    with pytest.raises(TrialFormatError, match=r"pickled\.npz: cannot read key 'acc1'"):
        read_npz(path)


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("sampling_rate_hz", np.array([100.0, 100.0]), "sampling_rate_hz must be a numeric scalar"),
        ("sampling_rate_hz", np.str_("100"), "sampling_rate_hz must be a numeric scalar"),
        ("metadata_json", np.str_("{not json"), "metadata_json is not valid JSON"),
        ("metadata_json", np.str_("[1, 2]"), "metadata_json must hold a JSON object; got list"),
        ("metadata_json", np.array([1.0]), "metadata_json must be a scalar string"),
    ],
)
def test_npz_bad_scalars(tmp_path, trial, key, value, message):
    arrays = npz_arrays(trial)
    arrays[key] = value
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_npz(path)


def test_npz_invalid_arrays_are_reported_with_the_file(tmp_path, trial):
    arrays = npz_arrays(trial)
    arrays["gyr1"] = trial.gyr1.T
    path = tmp_path / "t.npz"
    np.savez(path, **arrays)
    with pytest.raises(TrialError, match=re.escape(f"{path}: gyr1 must have shape (N, 3); got (3, 120)")):
        read_npz(path)


@pytest.mark.parametrize(
    "content, message",
    [
        (b"this is not a zip archive", "not a NumPy .npz archive but a text file (it starts with 'this is"),
        (REAL_DATA_HEADER.encode() + b"\n0,1,2\n", "not a NumPy .npz archive but a text file"),
        (b"", "the file is empty, not a NumPy .npz archive"),
        (b"\x89PNG\r\n\x1a\n\x00\x00", "not a NumPy .npz archive (it starts with the bytes b'\\x89PNG"),
        (b"PK\x03\x04 truncated zip", "not a readable .npz archive"),
    ],
)
def test_npz_not_an_archive(tmp_path, content, message):
    path = tmp_path / "junk.npz"
    path.write_bytes(content)
    with pytest.raises(TrialFormatError, match=re.escape(f"junk.npz: {message}")) as info:
        read_trial(path)
    assert "pickle" not in str(info.value)  # NumPy's fallback for unknown files is not the problem


def test_npz_holding_a_single_npy_array(tmp_path):
    path = tmp_path / "single.npz"
    with open(path, "wb") as handle:
        np.save(handle, np.zeros(3))
    with pytest.raises(TrialFormatError, match="holds a single .npy array"):
        read_trial(path)


def test_npz_units_are_converted_on_request(tmp_path, trial):
    arrays = npz_arrays(trial)
    arrays["gyr1"] = np.rad2deg(trial.gyr1)
    path = tmp_path / "deg.npz"
    np.savez(path, **arrays)
    np.testing.assert_array_equal(read_trial(path, gyr_unit="deg/s").gyr1, np.deg2rad(arrays["gyr1"]))
    with pytest.raises(UnitError, match="gyr_unit='deg/s'"):
        read_trial(path)


@pytest.mark.parametrize(
    "option, message",
    [
        (
            {"column_map": {"t": "time"}},
            "column_map applies to .csv files only; an .npz file stores its array names",
        ),
        (
            {"sampling_rate_hz": 100.0},
            "sampling_rate_hz applies to .csv files only; an .npz file stores its sampling",
        ),
        (
            {"column_map": {"t": "time"}, "sampling_rate_hz": 100.0},
            "column_map and sampling_rate_hz apply to .csv files only",
        ),
    ],
)
def test_csv_only_options_are_refused_for_npz(tmp_path, trial, option, message):
    path = write_npz(trial, tmp_path / "t.npz")
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_trial(path, **option)


@pytest.mark.parametrize(
    "metadata, message",
    [
        (
            {"j1": np.array([0.0, 0.0, 1.0])},
            r"metadata\['j1'\] \(a ndarray\) is not JSON-serialisable",
        ),
        ({"tags": {"a", "b"}}, r"metadata\['tags'\] \(a set\) is not JSON-serialisable"),
        ({"n": np.int64(3)}, r"metadata\['n'\] \(a int64\) is not JSON-serialisable"),
        ({1: "one"}, r"metadata keys must be strings to be stored as JSON; got int 1"),
    ],
)
def test_npz_metadata_must_be_json(tmp_path, metadata, message):
    trial = make_trial(metadata=metadata)
    path = tmp_path / "meta.npz"
    with pytest.raises(TrialFormatError, match=message):
        write_trial(trial, path)
    assert not path.exists()


def test_csv_does_not_store_metadata(tmp_path):
    trial = make_trial(metadata={"j1": np.zeros(3)})  # not JSON, but CSV ignores metadata
    back = read_trial(write_trial(trial, tmp_path / "t.csv"))
    assert dict(back.metadata) == {"source_file": str(tmp_path / "t.csv")}


# ------------------------------------------------------------------------------------------------
# Ground-truth sidecar
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "given, expected",
    [
        ("data/knee.csv", "data/knee.truth.json"),
        ("data/knee.npz", "data/knee.truth.json"),
        ("data/knee.v2.csv", "data/knee.v2.truth.json"),
        ("data/knee.truth.json", "data/knee.truth.json"),
    ],
)
def test_truth_path(given, expected):
    assert truth_path(given) == Path(expected)


def test_truth_round_trip(tmp_path, trial):
    data = write_trial(trial, tmp_path / "sim.csv")
    j1 = np.array([0.0, 0.6, 0.8])
    truth = {"j1": j1, "j2": [1.0, 0.0, 0.0], "seed": 7, "sensor": {"noise": 0.01}}
    path = write_truth(truth, data)
    assert path == tmp_path / "sim.truth.json"
    back = read_truth(data)
    np.testing.assert_array_equal(back["j1"], j1)
    assert back["j2"].dtype == np.float64
    assert back["seed"] == 7 and back["sensor"] == {"noise": 0.01}
    assert read_truth(path)["seed"] == 7
    with pytest.raises(FileExistsError, match="overwrite=True"):
        write_truth(truth, data)
    write_truth({**truth, "seed": 8}, data, overwrite=True)
    assert read_truth(data)["seed"] == 8


@pytest.mark.parametrize(
    "truth, message",
    [
        ({"j2": [1.0, 0.0, 0.0]}, "the truth needs 'j1'"),
        ({"j1": [1.0, 0.0], "j2": [1.0, 0.0, 0.0]}, "j1 must be 3 finite numbers"),
        ({"j1": [1.0, 0.0, 0.0], "j2": [2.0, 0.0, 0.0]}, "j2 must be a unit vector; its norm is 2"),
        ({"j1": [1.0, 0.0, 0.0], "j2": [1.0, 0.0, 0.0], "rng": object()}, r"truth\['rng'\]"),
    ],
)
def test_truth_is_validated_on_writing(tmp_path, truth, message):
    with pytest.raises(TrialFormatError, match=message):
        write_truth(truth, tmp_path / "t.csv")
    assert not (tmp_path / "t.truth.json").exists()


@pytest.mark.parametrize(
    "text, message",
    [
        ("[1, 2]", "must hold a JSON object; got list"),
        ("{oops", "not a JSON file"),
        ('{"j1": [0, 0, 1], "j2": "up"}', "j2 must be 3 finite numbers"),
    ],
)
def test_truth_is_validated_on_reading(tmp_path, text, message):
    (tmp_path / "t.truth.json").write_text(text, encoding="utf-8")
    with pytest.raises(TrialFormatError, match=message):
        read_truth(tmp_path / "t.csv")


def test_truth_must_be_a_mapping(tmp_path):
    with pytest.raises(TypeError, match="truth must be a mapping"):
        write_truth([1, 2, 3], tmp_path / "t.csv")


# ------------------------------------------------------------------------------------------------
# API hygiene
# ------------------------------------------------------------------------------------------------

PUBLIC_FUNCTIONS = [
    read_trial, write_trial, read_csv, write_csv, read_npz, write_npz, truth_path, write_truth,
    read_truth,
]  # fmt: skip


@pytest.mark.parametrize("function", PUBLIC_FUNCTIONS, ids=lambda f: f.__name__)
def test_every_parameter_is_documented(function):
    doc = inspect.getdoc(function)
    assert doc is not None
    for section in ("Parameters", "Returns"):
        assert f"{section}\n----" in doc, f"{function.__name__} lacks a {section} section"
    for name in inspect.signature(function).parameters:
        assert re.search(rf"^{name}\b.* : ", doc, re.MULTILINE), f"{function.__name__}: {name}"


@pytest.mark.parametrize("function", [read_trial, read_csv, read_npz], ids=lambda f: f.__name__)
def test_options_are_keyword_only(function):
    parameters = list(inspect.signature(function).parameters.values())
    assert parameters[0].name == "path"
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in parameters[1:])


def test_read_functions_share_defaults():
    csv_parameters = inspect.signature(read_csv).parameters
    for name, parameter in inspect.signature(read_trial).parameters.items():
        assert csv_parameters[name].default == parameter.default
    # The CSV unit options default to None (the header's unit, else SI); read_npz's to the SI unit.
    si = {"gyr_unit": "rad/s", "acc_unit": "m/s^2", "time_unit": "s"}
    for name, parameter in inspect.signature(read_npz).parameters.items():
        expected = (
            si[name] if csv_parameters[name].default is None and name in si else csv_parameters[name].default
        )
        assert parameter.default == expected, name
