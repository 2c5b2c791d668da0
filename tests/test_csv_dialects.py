"""CSV dialects (estimation/csv_format.py, estimation/csv_columns.py): delimiters and decimal marks.

Known truth: a synthetic trial written in the standard comma format, rewritten by hand in the dialect
under test; reading the rewritten file must give the same numbers bit for bit (a decimal comma only
replaces the point of Python's shortest repr, so nothing is rounded).
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np
import pytest
from synthetic_trials import assert_same_data, make_trial

from estimation import csv_format
from estimation.exceptions import TrialError, TrialFormatError
from estimation.formats import CSV_COLUMNS, read_csv, read_trial, write_npz
from estimation.trial import GRAVITY_M_S2, Trial

RATE_HZ = 100.0
SIGNALS = ("acc1", "gyr1", "acc2", "gyr2")


def rows_of(trial: Trial) -> list[list[str]]:
    """The trial's cells in the order of CSV_COLUMNS, each in Python's shortest repr."""
    table = np.column_stack([trial.time_s, trial.acc1, trial.gyr1, trial.acc2, trial.gyr2])
    return [[repr(value) for value in row] for row in table.tolist()]


def write_dialect(
    path: Path,
    rows: list[list[str]],
    *,
    delimiter: str = ",",
    decimal: str = ".",
    header: list[str] | None = None,
    preamble: str = "",
) -> Path:
    """Write ``rows`` with the given delimiter and decimal mark (the header is not touched)."""
    names = list(CSV_COLUMNS) if header is None else header
    lines = [delimiter.join(cell.replace(".", decimal) for cell in row) for row in rows]
    path.write_text(preamble + delimiter.join(names) + "\n" + "\n".join(lines) + "\n", encoding="utf-8")
    return path


@pytest.fixture
def trial() -> Trial:
    return make_trial()


# ------------------------------------------------------------------------------------------------
# Delimiters and decimal marks
# ------------------------------------------------------------------------------------------------

DIALECTS = [(";", ","), (";", "."), ("\t", ","), ("\t", "."), (",", ".")]


@pytest.mark.parametrize("delimiter, decimal", DIALECTS, ids=lambda v: repr(v))
def test_each_dialect_reads_the_same_numbers_in_one_numpy_pass(
    tmp_path, trial, monkeypatch, delimiter, decimal
):
    path = write_dialect(tmp_path / "d.csv", rows_of(trial), delimiter=delimiter, decimal=decimal)

    def fail(*args, **kwargs):
        raise AssertionError("the row-by-row scan must not run for a clean file")

    monkeypatch.setattr(csv_format, "_scan_csv", fail)
    assert_same_data(trial, read_trial(path))


@pytest.mark.parametrize("delimiter, decimal", DIALECTS, ids=lambda v: repr(v))
def test_each_dialect_reads_the_same_numbers_row_by_row(tmp_path, trial, delimiter, decimal):
    """A text column (ignored) sends the file to the row-by-row scan, which must agree."""
    rows = [[*row, "walking, slowly"] for row in rows_of(trial)]
    if delimiter == ",":
        rows = [[*row[:-1], '"walking, slowly"'] for row in rows]
    header = [*CSV_COLUMNS, "label"]
    path = write_dialect(tmp_path / "d.csv", rows, delimiter=delimiter, decimal=decimal, header=header)
    assert_same_data(trial, read_csv(path))


def test_explicit_delimiter_reads_the_file(tmp_path, trial):
    path = write_dialect(tmp_path / "s.csv", rows_of(trial), delimiter=";", decimal=",")
    assert_same_data(trial, read_trial(path, delimiter=";"))
    tab = write_dialect(tmp_path / "t.csv", rows_of(trial), delimiter="\t")
    assert_same_data(trial, read_csv(tab, delimiter="\t"))


def test_the_detected_dialect_is_logged_at_info(tmp_path, trial, caplog):
    path = write_dialect(tmp_path / "s.csv", rows_of(trial), delimiter=";", decimal=",")
    with caplog.at_level(logging.INFO, logger="estimation.formats"):
        read_trial(path)
    records = [r for r in caplog.records if r.levelno == logging.INFO and r.name == "estimation.formats"]
    assert len(records) == 1
    assert records[0].getMessage() == (
        f"{path}: fields separated by ';' (semicolon) (detected from the header on line 1), decimal comma"
    )
    comma = write_dialect(tmp_path / "c.csv", rows_of(trial))
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="estimation.formats"):
        read_trial(comma, delimiter=",")
    assert f"{comma}: fields separated by ',' (comma) (as given), decimal point" in caplog.text


def test_of_several_delimiters_in_the_header_the_one_giving_the_columns_wins(tmp_path, trial):
    # A comma file with a semicolon in the name of an ignored column ...
    rows = [[*row, "1"] for row in rows_of(trial)]
    comma = write_dialect(tmp_path / "c.csv", rows, header=[*CSV_COLUMNS, "note;x"])
    assert_same_data(trial, read_csv(comma))
    # ... and a semicolon file with a comma in one.
    semi = write_dialect(
        tmp_path / "s.csv", rows, delimiter=";", decimal=",", header=[*CSV_COLUMNS, "Temp, C"]
    )
    assert_same_data(trial, read_csv(semi))


def test_a_header_that_fits_two_delimiters_is_refused(tmp_path):
    # Split at ',' the last field is 'a;t;acc1_x;...;b'; split at ';' the first is 't,acc1_x,...,a'.
    header = ",".join(CSV_COLUMNS) + ",a;" + ";".join(CSV_COLUMNS) + ";b"
    path = tmp_path / "both.csv"
    path.write_text(header + "\n" + "1\n" * 30, encoding="utf-8")
    message = (
        "both.csv, line 1: the header holds the required columns both when split at ',' (comma) "
        "and at ';' (semicolon); pass delimiter= one of ',', ';' to say which separates the fields"
    )
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_csv(path)


def test_a_wrong_explicit_delimiter_names_the_one_that_fits(tmp_path, trial):
    path = write_dialect(tmp_path / "s.csv", rows_of(trial), delimiter=";", decimal=",")
    with pytest.raises(
        TrialFormatError,
        match=re.escape("split at ';' (semicolon) it has them: pass delimiter=';', or delimiter=None"),
    ):
        read_csv(path, delimiter=",")


@pytest.mark.parametrize("delimiter", ["|", " ", ",;", "tab", 1])
def test_an_unsupported_delimiter_lists_the_supported_ones(tmp_path, delimiter):
    # Checked before the file is opened, so the file need not exist.
    message = f"delimiter must be None (detect it from the header), ',', ';', '\\t'; got {delimiter!r}"
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_trial(tmp_path / "absent.csv", delimiter=delimiter)


def test_delimiter_is_refused_for_npz(tmp_path, trial):
    path = write_npz(trial, tmp_path / "t.npz")
    with pytest.raises(TrialFormatError, match=re.escape("delimiter applies to .csv files only")):
        read_trial(path, delimiter=";")


def test_mixed_decimal_marks_name_both_places(tmp_path, trial):
    rows = [[cell.replace(".", ",") for cell in row] for row in rows_of(trial)]
    rows[7][4] = rows[7][4].replace(",", ".")  # line 9, gyr1_x
    path = write_dialect(tmp_path / "mixed.csv", rows, delimiter=";")
    message = (
        f"mixed.csv, line 9, column gyr1_x: {rows[7][4]!r} has a decimal point but line 2 has a "
        f"decimal comma (column t: {rows[0][0]!r}); write every number with the same decimal mark"
    )
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_csv(path)


@pytest.mark.parametrize("cell", ["1.234,5", "1,234,5", "1,2.3"])
def test_digit_group_separators_are_not_numbers(tmp_path, trial, cell):
    rows = [[c.replace(".", ",") for c in row] for row in rows_of(trial)]
    rows[3][6] = cell  # line 5, gyr1_z
    path = write_dialect(tmp_path / "g.csv", rows, delimiter=";")
    with pytest.raises(
        TrialFormatError,
        match=re.escape(f"g.csv, line 5, column gyr1_z: could not parse {cell!r} as a number"),
    ):
        read_csv(path)


def test_a_comma_file_does_not_take_decimal_commas(tmp_path, trial):
    rows = rows_of(trial)
    rows[2][1] = '"' + rows[2][1].replace(".", ",") + '"'  # a quoted decimal comma, line 4
    path = write_dialect(tmp_path / "c.csv", rows)
    with pytest.raises(TrialFormatError, match=r"c\.csv, line 4, column acc1_x: could not parse '-?\d+,\d+'"):
        read_csv(path)


def test_errors_in_a_semicolon_file_name_line_and_column(tmp_path, trial):
    rows = [[c.replace(".", ",") for c in row] for row in rows_of(trial)]
    rows[10] = rows[10][:9]
    path = write_dialect(tmp_path / "short.csv", rows, delimiter=";", preamble="# export\n")
    with pytest.raises(
        TrialFormatError, match=re.escape("short.csv, line 13, column acc2_z: the row ends after 9 of")
    ):
        read_csv(path)


# ------------------------------------------------------------------------------------------------
# Header names: case, surrounding spaces, and units in brackets
# ------------------------------------------------------------------------------------------------

UNIT_OF = {"t": "s", "acc": "m/s^2", "gyr": "rad/s"}


def decorated(unit_of: dict[str, str], style: str = "[]") -> list[str]:
    """The standard header with ``unit_of[kind]`` after each name (a kind missing: no unit)."""
    names = []
    for name in CSV_COLUMNS:
        unit = unit_of.get(name[:3] if name != "t" else "t")
        names.append(name if unit is None else f"{name} {style[0]}{unit}{style[1]}")
    return names


@pytest.mark.parametrize(
    "header",
    [
        [name.upper() for name in CSV_COLUMNS],
        [f"  {name.title()} " for name in CSV_COLUMNS],
        decorated(UNIT_OF),
        decorated(UNIT_OF, "()"),
        [name.upper() for name in decorated(UNIT_OF)],  # 'ACC1_X [M/S^2]' is not a unit we know ...
    ],
    ids=["upper", "title-and-spaces", "brackets", "parentheses", "upper-units"],
)
def test_header_names_match_ignoring_case_spaces_and_units(tmp_path, trial, header):
    path = write_dialect(tmp_path / "h.csv", rows_of(trial), header=header)
    if "[M/S^2]" in header[1]:  # ... units keep their case: M/S^2 is refused, not guessed
        with pytest.raises(
            TrialFormatError, match=re.escape("GYR1_X [RAD/S] (gyr1_x): the unit 'RAD/S' is not")
        ):
            read_csv(path)
        return
    assert_same_data(trial, read_csv(path))


def test_units_in_the_header_set_the_units(tmp_path, trial, caplog):
    rows = rows_of(trial)
    for row in rows:
        row[0] = repr(float(row[0]) * 1000.0)  # ms
        for k in (4, 5, 6, 10, 11, 12):
            row[k] = repr(float(np.rad2deg(float(row[k]))))
        for k in (1, 2, 3, 7, 8, 9):
            row[k] = repr(float(row[k]) / GRAVITY_M_S2)
    header = decorated({"t": "ms", "acc": "g", "gyr": "deg/s"})
    path = write_dialect(tmp_path / "u.csv", rows, header=header)
    with caplog.at_level(logging.INFO, logger="estimation.formats"):
        back = read_csv(path)
    expected = read_csv(
        write_dialect(tmp_path / "plain.csv", rows), gyr_unit="deg/s", acc_unit="g", time_unit="ms"
    )
    assert_same_data(expected, back)
    np.testing.assert_allclose(back.gyr1, trial.gyr1, rtol=1e-12)
    assert back.sampling_rate_hz == RATE_HZ
    assert "unit(s) from the header on line 1: gyr_unit='deg/s', acc_unit='g', time_unit='ms'" in caplog.text
    # The same units given explicitly agree with the header.
    assert_same_data(back, read_trial(path, gyr_unit="deg/s", acc_unit="g", time_unit="ms"))


@pytest.mark.parametrize("spelling, unit", [("m/s²", "m/s^2"), ("m/s2", "m/s^2"), ("°/s", "deg/s")])
def test_other_spellings_of_a_unit(tmp_path, trial, spelling, unit):
    rows = rows_of(trial)
    if unit == "deg/s":
        for row in rows:
            for k in (4, 5, 6, 10, 11, 12):
                row[k] = repr(float(np.rad2deg(float(row[k]))))
        header = decorated({"gyr": spelling})
    else:
        header = decorated({"acc": spelling})
    back = read_csv(write_dialect(tmp_path / "s.csv", rows, header=header))
    np.testing.assert_allclose(back.gyr2, trial.gyr2, rtol=1e-12)
    np.testing.assert_array_equal(back.acc2, trial.acc2)


def test_a_header_unit_must_agree_with_the_option_given(tmp_path, trial):
    path = write_dialect(tmp_path / "a.csv", rows_of(trial), header=decorated({"gyr": "rad/s"}))
    message = (
        "a.csv, line 1, column gyr1_x [rad/s]: the header gives the unit 'rad/s' but gyr_unit='deg/s' "
        "was passed; pass gyr_unit='rad/s' or omit gyr_unit to use the header's unit"
    )
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_trial(path, gyr_unit="deg/s")
    assert_same_data(trial, read_trial(path, gyr_unit="rad/s"))


@pytest.mark.parametrize(
    "unit_of, column, unit, kind",
    [
        ({"gyr": "dps"}, "gyr1_x [dps]", "dps", "gyroscope (gyr*)"),
        ({"acc": "m/s"}, "acc1_x [m/s]", "m/s", "accelerometer (acc*)"),
        ({"t": "min"}, "t [min]", "min", "time (t)"),
        ({"gyr": ""}, "gyr1_x []", "", "gyroscope (gyr*)"),
    ],
)
def test_an_unsupported_header_unit_names_the_column_and_the_unit(
    tmp_path, trial, unit_of, column, unit, kind
):
    path = write_dialect(tmp_path / "bad.csv", rows_of(trial), header=decorated(unit_of))
    message = f"bad.csv, line 1, column {column}: the unit {unit!r} is not supported for {kind} columns"
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_csv(path)


def test_different_units_within_one_kind_are_refused(tmp_path, trial):
    header = decorated({"gyr": "rad/s"})
    header[CSV_COLUMNS.index("gyr2_y")] = "gyr2_y [deg/s]"
    path = write_dialect(tmp_path / "mix.csv", rows_of(trial), header=header)
    message = (
        "mix.csv, line 1: the header gives the gyroscope (gyr*) columns different units: column "
        "gyr1_x [rad/s] is in rad/s, column gyr2_y [deg/s] in deg/s"
    )
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_csv(path)
    with pytest.raises(TrialFormatError, match=re.escape(message)):  # an option does not hide it
        read_csv(path, gyr_unit="rad/s")


def test_a_unit_on_only_some_columns_of_a_kind_needs_the_option(tmp_path, trial):
    header = list(CSV_COLUMNS)
    header[CSV_COLUMNS.index("acc1_x")] = "acc1_x [m/s^2]"
    path = write_dialect(tmp_path / "some.csv", rows_of(trial), header=header)
    with pytest.raises(
        TrialFormatError,
        match=re.escape(
            "the header gives column acc1_x [m/s^2] the unit m/s^2 but no unit to column(s) acc1_y,"
        ),
    ):
        read_csv(path)
    assert_same_data(trial, read_csv(path, acc_unit="m/s^2"))


@pytest.mark.parametrize("second", ["GYR1_X", "gyr1_x [rad/s]", " Gyr1_X (rad/s) "])
def test_two_fields_matching_one_column_are_named(tmp_path, trial, second):
    rows = [[*row, "0.5"] for row in rows_of(trial)]
    path = write_dialect(tmp_path / "two.csv", rows, header=[*CSV_COLUMNS, second])
    message = (
        f"two.csv: column 'gyr1_x' appears 2 times in the header on line 1 (fields 5, 14: 'gyr1_x', "
        f"{second.strip()!r})"
    )
    with pytest.raises(TrialFormatError, match=re.escape(message)):
        read_csv(path)


def test_column_map_matches_ignoring_case_and_reads_the_unit(tmp_path, trial):
    header = list(CSV_COLUMNS)
    header[CSV_COLUMNS.index("gyr1_x")] = "GyrX_Thigh [rad/s]"
    header[CSV_COLUMNS.index("t")] = "Time (s) [s]"
    path = write_dialect(tmp_path / "m.csv", rows_of(trial), header=header)
    # The unit after a mapped name is read; a full mapped name keeps its brackets as part of the name.
    back = read_csv(path, column_map={"gyr1_x": "gyrx_thigh", "t": "time (s)"}, gyr_unit="rad/s")
    assert_same_data(trial, back)
    with pytest.raises(
        TrialFormatError, match=re.escape("column GyrX_Thigh [rad/s] (gyr1_x): the header gives")
    ):
        read_csv(path, column_map={"gyr1_x": "gyrx_thigh", "t": "time (s)"}, gyr_unit="deg/s")


def test_column_map_may_not_name_one_field_twice_ignoring_case(tmp_path):
    with pytest.raises(
        TrialFormatError,
        match=re.escape(
            "column_map assigns one file column to several columns (names match ignoring case): t, acc1_x"
        ),
    ):
        read_csv(tmp_path / "absent.csv", column_map={"t": "ACC1_X"})


def test_errors_name_a_decorated_column_by_its_header_field(tmp_path, trial):
    rows = rows_of(trial)
    rows[4][CSV_COLUMNS.index("gyr2_z")] = "n/a"
    header = [name.upper() for name in decorated({"gyr": "rad/s"})]
    header = [h.replace("[RAD/S]", "[rad/s]") for h in header]
    path = write_dialect(tmp_path / "e.csv", rows, header=header)
    with pytest.raises(
        TrialFormatError,
        match=re.escape("e.csv, line 6, column GYR2_Z [rad/s] (gyr2_z): could not parse 'n/a'"),
    ):
        read_csv(path)


# ------------------------------------------------------------------------------------------------
# Time stamps in ms, us and ns
# ------------------------------------------------------------------------------------------------

TICKS_PER_S = {"ms": 1_000, "us": 1_000_000, "ns": 1_000_000_000}


def in_ticks(trial: Trial, unit: str, rate_hz: float = RATE_HZ) -> list[list[str]]:
    """The trial's rows with integer time stamps in ``unit`` (as loggers write them)."""
    rows = rows_of(trial)
    step = TICKS_PER_S[unit] // int(rate_hz)
    for i, row in enumerate(rows):
        row[0] = str(i * step)
    return rows


@pytest.mark.parametrize("unit", ["ms", "us", "ns"])
def test_time_in_ms_us_ns_is_converted(tmp_path, trial, unit):
    path = write_dialect(tmp_path / f"{unit}.csv", in_ticks(trial, unit))
    back = read_trial(path, time_unit=unit)
    ticks = np.arange(trial.n_samples) * (TICKS_PER_S[unit] // int(RATE_HZ))
    np.testing.assert_array_equal(back.time_s, ticks / float(TICKS_PER_S[unit]))
    assert back.sampling_rate_hz == RATE_HZ
    np.testing.assert_array_equal(back.gyr1, trial.gyr1)


@pytest.mark.parametrize("unit, step", [("ms", "10"), ("us", "10000"), ("ns", "1e+07")])
def test_an_implausible_rate_suggests_the_time_unit_that_fits(tmp_path, trial, unit, step):
    path = write_dialect(tmp_path / "t.csv", in_ticks(trial, unit))
    message = (
        f"the time stamps have a median step of {step} s, i.e. {1.0 / float(step):.6g} Hz, outside "
        f"[1, 100000] Hz; are they in {unit} (pass time_unit={unit!r}, which gives 100 Hz)?"
    )
    with pytest.raises(TrialError, match=re.escape(message)):
        read_csv(path)


def test_the_suggestion_prefers_the_usual_imu_rate_when_two_units_fit(tmp_path):
    # 40 Hz in us: read as ns it would be 40 kHz, also inside [1, 100000] Hz; 40 Hz is the likely one.
    trial = make_trial(200)
    rows = rows_of(trial)
    for i, row in enumerate(rows):
        row[0] = str(i * 25_000)
    path = write_dialect(tmp_path / "us40.csv", rows)
    with pytest.raises(
        TrialError, match=re.escape("are they in us (pass time_unit='us', which gives 40 Hz)?")
    ):
        read_csv(path)
    with pytest.raises(
        TrialError, match=re.escape("are they in us (pass time_unit='us', which gives 40 Hz)?")
    ):
        read_csv(path, time_unit="ms")


def test_no_time_unit_fits(tmp_path, trial):
    rows = rows_of(trial)
    for i, row in enumerate(rows):
        row[0] = repr(i * 1e13)
    path = write_dialect(tmp_path / "huge.csv", rows)
    with pytest.raises(
        TrialError, match=re.escape("no time unit (s, ms, us, ns) brings the rate into that range")
    ):
        read_csv(path)


@pytest.mark.parametrize(
    "unit, read_as, message",
    [
        (
            "us",
            "s",
            "the t column looks like microseconds: read in s its median step is 10000 s, 1000000 times",
        ),
        (
            "ns",
            "ms",
            "the t column looks like nanoseconds: read in ms its median step is 10000 s, 1000000 times",
        ),
        (
            "ms",
            "us",
            "the t column looks like milliseconds: read in us its median step is 1e-05 s, 1/1000 of",
        ),
    ],
)
def test_a_given_rate_names_the_time_unit_that_fits(tmp_path, trial, unit, read_as, message):
    path = write_dialect(tmp_path / "r.csv", in_ticks(trial, unit))
    with pytest.raises(TrialError, match=re.escape(message)) as info:
        read_csv(path, time_unit=read_as, sampling_rate_hz=RATE_HZ)
    assert f"load the file with time_unit={unit!r}" in str(info.value)
    assert read_csv(path, time_unit=unit, sampling_rate_hz=RATE_HZ).sampling_rate_hz == RATE_HZ


@pytest.mark.parametrize("written", ["us", "\u00b5s", "\u03bcs"])
def test_a_header_gives_the_time_unit(tmp_path, trial, written):
    header = decorated({"t": written})
    path = write_dialect(tmp_path / "h.csv", in_ticks(trial, "us"), header=header)
    back = read_csv(path)
    assert back.sampling_rate_hz == RATE_HZ
    np.testing.assert_array_equal(back.time_s, read_csv(path, time_unit="us").time_s)


def test_a_wrong_header_time_unit_is_blamed_on_the_header(tmp_path, trial):
    path = write_dialect(tmp_path / "h.csv", in_ticks(trial, "us"), header=decorated({"t": "ms"}))
    with pytest.raises(
        TrialError,
        match=re.escape(
            "are they in us, which gives 100 Hz? The header gives t in ms: correct the header's unit to [us]"
        ),
    ):
        read_csv(path)


# ------------------------------------------------------------------------------------------------
# Comment lines after the header
# ------------------------------------------------------------------------------------------------


def with_comments(lines: list[str], at: dict[int, str]) -> list[str]:
    """Insert comment lines: ``at`` maps a data row (0-based, before which to insert) to the text."""
    out = []
    for k, line in enumerate(lines):
        if k in at:
            out.append(at[k])
        out.append(line)
    return out


COMMENTS = {0: "# units: SI, rad/s and m/s^2.", 30: "   # marker: start of motion", 119: "#"}


@pytest.mark.parametrize("delimiter, decimal", [(",", "."), (";", ","), ("\t", ".")], ids=repr)
def test_comment_lines_after_the_header_are_skipped_in_one_numpy_pass(
    tmp_path, trial, monkeypatch, delimiter, decimal
):
    path = write_dialect(tmp_path / "c.csv", rows_of(trial), delimiter=delimiter, decimal=decimal)
    lines = path.read_text(encoding="utf-8").splitlines()
    text = "\n".join([lines[0], *with_comments(lines[1:], COMMENTS), "# the end"]) + "\n"
    path.write_text(text, encoding="utf-8")

    def fail(*args, **kwargs):
        raise AssertionError("the row-by-row scan must not run for a clean file")

    monkeypatch.setattr(csv_format, "_scan_csv", fail)
    assert_same_data(trial, read_trial(path))


def test_comment_lines_after_the_header_are_skipped_row_by_row(tmp_path, trial):
    rows = [[*row, "walk #1"] for row in rows_of(trial)]  # a '#' inside a row is not a comment
    path = write_dialect(tmp_path / "c.csv", rows, header=[*CSV_COLUMNS, "label"])
    lines = path.read_text(encoding="utf-8").splitlines()
    path.write_text("\n".join([lines[0], *with_comments(lines[1:], COMMENTS)]) + "\n", encoding="utf-8")
    assert_same_data(trial, read_csv(path))


def comment_file(tmp_path: Path, rows: list[list[str]]) -> Path:
    """Rows with a comment on line 2 and another before data row 50: row k is on line k + 3 up to
    row 49, and on line k + 4 from row 50."""
    lines = [",".join(row) for row in rows]
    body = with_comments(lines, {0: "# units: SI", 50: "# resumed"})
    path = tmp_path / "lines.csv"
    path.write_text(",".join(CSV_COLUMNS) + "\n" + "\n".join(body) + "\n", encoding="utf-8")
    return path


def test_a_bad_cell_after_comments_names_its_line(tmp_path, trial):
    rows = rows_of(trial)
    rows[60][2] = "oops"
    with pytest.raises(
        TrialFormatError, match=re.escape("lines.csv, line 64, column acc1_y: could not parse 'oops'")
    ):
        read_csv(comment_file(tmp_path, rows))


def test_a_non_finite_value_after_comments_names_its_line(tmp_path, trial):
    rows = rows_of(trial)
    rows[70][5] = "nan"  # parsed by numpy; the line is found by the scan
    with pytest.raises(TrialError, match=re.escape("lines.csv, line 74, column gyr1_y: nan is not a finite")):
        read_csv(comment_file(tmp_path, rows))


def test_time_stamps_that_do_not_increase_after_comments_name_their_lines(tmp_path, trial):
    rows = rows_of(trial)
    rows[50][0] = rows[49][0]
    message = (
        "lines.csv, line 54, column t: time stamps must increase strictly; 0.49 s follows 0.49 s on line 52"
    )
    with pytest.raises(TrialError, match=re.escape(message)):
        read_csv(comment_file(tmp_path, rows))


def test_a_gap_after_comments_names_its_line(tmp_path):
    trial = make_trial(300)
    rows = rows_of(trial)
    del rows[80:83]  # row 80 is now the sample 83
    with pytest.raises(TrialError, match=re.escape("lines.csv, line 84, column t: a gap in the time stamps")):
        read_csv(comment_file(tmp_path, rows))


def test_a_header_followed_only_by_comments_has_no_data(tmp_path):
    path = tmp_path / "none.csv"
    path.write_text(",".join(CSV_COLUMNS) + "\n# nothing recorded\n\n#\n", encoding="utf-8")
    with pytest.raises(TrialFormatError, match=r"none\.csv: no data rows after the header on line 1"):
        read_csv(path)


# ------------------------------------------------------------------------------------------------
# A preamble of metadata lines before the header
# ------------------------------------------------------------------------------------------------

PREAMBLE = "Device: IMU-A12\nFirmware,1.6.0\nSampling rate:;100 Hz\n\n"


@pytest.mark.parametrize(("delimiter", "decimal"), [(",", "."), (";", ",")])
def test_metadata_lines_before_the_header_are_skipped(tmp_path, trial, caplog, delimiter, decimal):
    """The header is the first line that holds the required columns; line numbers still count every line."""
    rows = rows_of(trial)
    path = write_dialect(
        tmp_path / "export.csv", rows, delimiter=delimiter, decimal=decimal, preamble=PREAMBLE
    )
    with caplog.at_level(logging.INFO, logger="estimation.formats"):
        assert_same_data(trial, read_csv(path))
    assert "the header is on line 5 (it holds the required columns); lines 1-4 before it are a preamble" in (
        caplog.text
    )
    rows[2][4] = "oops"
    bad = write_dialect(tmp_path / "bad.csv", rows, delimiter=delimiter, decimal=decimal, preamble=PREAMBLE)
    with pytest.raises(TrialFormatError, match=r"bad.csv, line 8, column gyr1_x: could not parse 'oops'"):
        read_csv(bad)


def test_a_first_line_without_the_columns_and_no_later_header_is_reported_as_the_header(tmp_path, trial):
    header = [name.replace("gyr2", "rate2") for name in CSV_COLUMNS]
    path = write_dialect(tmp_path / "renamed.csv", rows_of(trial), header=header, preamble=PREAMBLE)
    with pytest.raises(TrialFormatError, match=r"missing column\(s\) .*the header on line 1 has 1 column"):
        read_csv(path)
    mapped = {f"gyr2_{axis}": f"rate2_{axis}" for axis in "xyz"}
    assert_same_data(trial, read_csv(path, column_map=mapped))  # the map makes line 5 the header
