"""Filling the samples missing from a recording's uniform grid: ``read_trial(..., fill_gaps_s=...)``.

The files are simulated (:func:`design.simulate_named`) and written with :func:`estimation.write_trial`;
rows are then deleted from them, so the true values of the filled rows are known.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np
import pytest

from design.cli import main
from design.cli_support import flag_wording, one_line
from design.sensor_model import SensorModel
from design.simulator import simulate_named
from estimation import DataWarning, read_trial, write_trial
from estimation.exceptions import TrialError, TrialFormatError
from estimation.plausibility import fill_gaps
from estimation.trial import Trial

RATE_HZ = 40.0
STEP_S = 1.0 / RATE_HZ


@pytest.fixture(scope="module")
def noise_free(tmp_path_factory: pytest.TempPathFactory) -> tuple[Trial, list[str]]:
    """A noise-free simulated 40 Hz trial (30 s of motion, 2 s rest) and the lines of its CSV file."""
    sensor = SensorModel(sampling_rate_hz=RATE_HZ)
    trial = simulate_named(
        "random_3d", seed=4, duration_s=30.0, rest_s=2.0, sensor=sensor, noise_free=True
    ).trial
    path = write_trial(trial, tmp_path_factory.mktemp("fill") / "full.csv")
    return trial, path.read_text(encoding="utf-8").splitlines()


@pytest.fixture(scope="module")
def noisy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A simulated 40 Hz trial with realistic sensors (random_3d, 10 s of motion), as a CSV file."""
    sensor = SensorModel(sampling_rate_hz=RATE_HZ)
    trial = simulate_named("random_3d", seed=3, duration_s=10.0, rest_s=2.0, sensor=sensor).trial
    return write_trial(trial, tmp_path_factory.mktemp("fill") / "noisy.csv")


def without_rows(lines: list[str], rows, path: Path) -> Path:
    """The CSV of ``lines`` (header first) without the 0-based data ``rows``."""
    dropped = set(np.asarray(rows).tolist())
    kept = [line for k, line in enumerate(lines[1:]) if k not in dropped]
    path.write_text("\n".join([lines[0], *kept]) + "\n", encoding="utf-8")
    return path


def signals(trial: Trial) -> np.ndarray:
    return np.column_stack([trial.acc1, trial.gyr1, trial.acc2, trial.gyr2])


def spline_error_bound(truth: np.ndarray, rows: np.ndarray, span_steps: int) -> np.ndarray:
    """Per column, the error bound of cubic-spline interpolation over a knot spacing of ``span_steps``.

    ``|f - s| <= 5/384 max|f''''| H^4`` (Hall & Meyer, J. Approx. Theory 16, 1976, for the clamped
    spline; the not-a-knot spline used is within a small factor of it near the middle of the data),
    with ``H = span_steps * h`` the widest knot spacing and ``f''''`` estimated from fourth
    differences of the true signal around the gap; times 2 for that factor and the estimate.
    """
    around = truth[max(rows.min() - 10, 0) : rows.max() + 11]
    fourth = np.max(np.abs(np.diff(around, 4, axis=0)), axis=0) / STEP_S**4
    return 2.0 * 5.0 / 384.0 * fourth * (span_steps * STEP_S) ** 4


# ------------------------------------------------------------------------------------------------
# Filling: where, what values, which time stamps, the metadata, the warning
# ------------------------------------------------------------------------------------------------


def test_a_burst_of_missing_rows_is_filled_close_to_the_true_values(tmp_path, noise_free):
    trial, lines = noise_free
    burst = np.arange(600, 603)  # 3 rows (0.075 s) lost
    path = without_rows(lines, burst, tmp_path / "burst.csv")
    with pytest.warns(
        DataWarning, match=r"filled 3 missing sample\(s\) in 1 gap \(0\.075 s\) before line 602"
    ):
        back = read_trial(path, fill_gaps_s=0.2)
    assert back.metadata["filled_samples"] == [600, 601, 602]
    assert back.n_samples == trial.n_samples and back.sampling_rate_hz == RATE_HZ
    # The filled rows sit on the grid; the existing rows keep their time stamps and values exactly.
    np.testing.assert_allclose(back.time_s, trial.time_s, rtol=0, atol=1e-12)
    kept = np.setdiff1d(np.arange(trial.n_samples), burst)
    np.testing.assert_array_equal(back.time_s[kept], trial.time_s[kept])
    np.testing.assert_array_equal(signals(back)[kept], signals(trial)[kept])
    # The filled values are those deleted, up to the interpolation error of a cubic spline whose
    # knots are 4 steps apart across the gap.
    error = np.abs(signals(back)[burst] - signals(trial)[burst])
    bound = spline_error_bound(signals(trial), burst, span_steps=4)
    assert np.all(error <= bound), (error.max(axis=0), bound)
    # ... which is far better than not knowing them: the signals move much more across the gap.
    moves = np.ptp(signals(trial)[burst[0] - 1 : burst[-1] + 2], axis=0)
    assert np.all(error.max(axis=0) <= 0.05 * moves + 1e-9)


def test_scattered_drops_beyond_five_in_a_hundred_are_filled(tmp_path, noise_free):
    trial, lines = noise_free
    rng = np.random.default_rng(0)
    dropped = np.sort(rng.choice(np.arange(1, trial.n_samples - 1), trial.n_samples // 10, replace=False))
    path = without_rows(lines, dropped, tmp_path / "ten_percent.csv")
    with pytest.raises(TrialError, match=r"samples are missing: .*Or pass fill_gaps_s=0\.\d+ to interpolate"):
        read_trial(path)
    with pytest.warns(DataWarning, match=rf"filled {dropped.size} missing sample\(s\) in \d+ gaps"):
        back = read_trial(path, fill_gaps_s=0.1)
    assert back.metadata["filled_samples"] == dropped.tolist()
    np.testing.assert_allclose(back.time_s, trial.time_s, rtol=0, atol=1e-12)
    # Isolated samples are interpolated between knots 2 steps apart (3 where two neighbours are lost).
    error = np.abs(signals(back)[dropped] - signals(trial)[dropped])
    assert np.all(error <= spline_error_bound(signals(trial), dropped, span_steps=4))


def test_a_single_dropped_sample_is_filled_instead_of_shifting_the_later_ones(tmp_path, noise_free):
    trial, lines = noise_free
    path = without_rows(lines, [700], tmp_path / "one.csv")
    with pytest.warns(DataWarning, match="single dropped sample"):
        assert read_trial(path).n_samples == trial.n_samples - 1
    with pytest.warns(DataWarning) as record:
        back = read_trial(path, fill_gaps_s=0.2)
    (warning,) = record  # the fill, and no "single dropped sample" warning any more
    assert "filled 1 missing sample(s) in 1 gap (0.025 s) before line 702" in str(warning.message)
    assert back.metadata["filled_samples"] == [700]
    np.testing.assert_array_equal(back.time_s[701:], trial.time_s[701:])


def test_the_fill_is_logged_at_info(tmp_path, noise_free, caplog):
    _, lines = noise_free
    path = without_rows(lines, [100, 101, 900], tmp_path / "two_gaps.csv")
    with caplog.at_level(logging.INFO, logger="estimation.formats"), pytest.warns(DataWarning):
        read_trial(path, fill_gaps_s=0.2)
    (record,) = [r for r in caplog.records if "filled" in r.getMessage()]
    assert record.levelno == logging.INFO
    assert "filled 3 missing sample(s) in 2 gaps before lines 102, 900" in record.getMessage()


def test_a_file_without_gaps_records_that_nothing_was_filled(tmp_path, noise_free):
    trial, lines = noise_free
    path = without_rows(lines, [], tmp_path / "whole.csv")
    back = read_trial(path, fill_gaps_s=0.2)  # no warning (the tests turn warnings into errors)
    assert back.metadata["filled_samples"] == []
    assert "filled_samples" not in read_trial(path).metadata
    np.testing.assert_array_equal(signals(back), signals(trial))


def test_the_filled_rows_survive_npz_but_not_csv(tmp_path, noise_free):
    trial, lines = noise_free
    path = without_rows(lines, [300, 301], tmp_path / "gappy.csv")
    with pytest.warns(DataWarning):
        filled = read_trial(path, fill_gaps_s=0.2)
    npz = read_trial(write_trial(filled, tmp_path / "filled.npz"))
    assert npz.metadata["filled_samples"] == [300, 301]
    np.testing.assert_array_equal(signals(npz), signals(filled))
    # CSV stores no metadata: the filled rows become ordinary rows of a uniform file.
    csv = read_trial(write_trial(filled, tmp_path / "filled.csv"), fill_gaps_s=0.2)
    assert csv.metadata["filled_samples"] == []
    np.testing.assert_array_equal(signals(csv), signals(filled))


def test_an_npz_file_is_filled_and_its_stored_filled_rows_move_with_the_samples(tmp_path, noise_free):
    trial, _ = noise_free
    gappy = np.delete(np.arange(trial.n_samples), [50, 51, 400])
    stored = trial.replace(
        acc1=trial.acc1[gappy], gyr1=trial.gyr1[gappy], acc2=trial.acc2[gappy], gyr2=trial.gyr2[gappy],
        time_s=trial.time_s[gappy], metadata={"filled_samples": [10, 60]},  # rows 10 and 62 of the trial
    )  # fmt: skip
    path = write_trial(stored, tmp_path / "gappy.npz")
    with pytest.warns(DataWarning, match=r"filled 3 missing sample\(s\) in 2 gaps before rows 50, 398"):
        back = read_trial(path, fill_gaps_s=0.2)
    assert back.metadata["filled_samples"] == [10, 50, 51, 62, 400]
    np.testing.assert_allclose(back.time_s, trial.time_s, rtol=0, atol=1e-12)


def test_segment_keeps_the_filled_rows_pointing_at_the_same_samples(tmp_path, noise_free):
    _, lines = noise_free
    path = without_rows(lines, [100, 600, 601], tmp_path / "three.csv")
    with pytest.warns(DataWarning):
        trial = read_trial(path, fill_gaps_s=0.2)
    part = trial.segment(500, 1000)
    assert part.metadata["filled_samples"] == [100, 101]
    np.testing.assert_array_equal(part.acc1[100], trial.acc1[600])


# ------------------------------------------------------------------------------------------------
# What filling does not repair still raises
# ------------------------------------------------------------------------------------------------


def test_a_longer_gap_still_raises_and_names_the_option(tmp_path, noise_free):
    _, lines = noise_free
    path = without_rows(lines, np.arange(600, 610), tmp_path / "gap.csv")  # 10 rows: 0.25 s
    with pytest.raises(TrialError) as info:
        read_trial(path, fill_gaps_s=0.2)
    message = str(info.value)
    assert message.startswith(f"{path}, line 602, column t: a gap in the time stamps")
    assert "about 10 samples missing" in message and "split the recording there" in message
    assert "exceed fill_gaps_s=0.2; pass fill_gaps_s=0.25 to interpolate gaps of up to 0.25 s" in message
    with pytest.raises(TrialError, match=r"Or pass fill_gaps_s=0\.25 to interpolate gaps of up to 0\.25 s"):
        read_trial(path)


def test_a_gap_too_long_to_interpolate_is_not_suggested_for_filling(tmp_path, noise_free):
    _, lines = noise_free
    path = without_rows(lines, np.arange(600, 1000), tmp_path / "ten_s.csv")
    for option in ({}, {"fill_gaps_s": 0.2}):
        with pytest.raises(TrialError) as info:
            read_trial(path, **option)
        message = str(info.value)
        assert "The 10 s missing here are too long to interpolate reliably" in message
        assert "pass fill_gaps_s=" not in message and "Or pass" not in message


def test_a_change_of_the_sampling_rate_is_not_filled(tmp_path, noise_free):
    trial, lines = noise_free
    halved = np.arange(601, trial.n_samples, 2)  # 40 Hz, then 20 Hz from data row 600
    path = without_rows(lines, halved, tmp_path / "rate.csv")
    with pytest.raises(TrialError, match=r"line 603, column t: the sampling rate changes, or most samples"):
        read_trial(path, fill_gaps_s=0.2)


def test_samples_that_crowd_together_still_raise(tmp_path, noise_free):
    _, lines = noise_free
    rows = lines[1:]
    # Ten extra samples, each halfway between two of the data rows 600 to 610 (a copy of the later one).
    extra = [",".join([repr((k + 0.5) * STEP_S), *rows[k + 1].split(",")[1:]]) for k in range(600, 610)]
    table = sorted(rows + extra, key=lambda line: float(line.split(",")[0]))
    path = tmp_path / "crowded.csv"
    path.write_text("\n".join([lines[0], *table]) + "\n", encoding="utf-8")
    with pytest.raises(TrialError, match="the samples crowd together"):
        read_trial(path, fill_gaps_s=0.2)


@pytest.mark.parametrize(
    ("ratio", "missing"), [(1.6, 1), (2.45, 1), (2.55, 2), (3.4, 2), (3.45, 2), (3.55, 3), (4.3, 3)]
)  # fmt: skip
def test_the_number_missing_in_a_jittered_gap_is_the_rounded_step(ratio, missing):
    step = 0.01
    t = np.arange(300) * step
    t[201:] += (ratio - 1.0) * step  # one step of `ratio` median steps after row 200
    values = np.column_stack([np.sin(t), np.cos(t)])
    with pytest.warns(DataWarning, match=rf"filled {missing} missing sample"):
        filled = fill_gaps(t, values, 0.1, source="x", column="t")
    np.testing.assert_array_equal(filled.filled_rows, np.arange(201, 201 + missing))
    # The filled samples continue the grid from the sample before the gap.
    np.testing.assert_allclose(filled.time_s[201 : 201 + missing], t[200] + step * np.arange(1, missing + 1))
    np.testing.assert_array_equal(filled.time_s[filled.kept_rows], t)


@pytest.mark.parametrize("value", [0.0, -0.2, float("nan"), float("inf"), "0.2", True])
def test_an_invalid_fill_gaps_s_is_refused(tmp_path, noise_free, value):
    _, lines = noise_free
    path = without_rows(lines, [], tmp_path / "whole.csv")
    with pytest.raises(
        TrialFormatError, match=re.escape("fill_gaps_s must be a finite number of seconds > 0")
    ):
        read_trial(path, fill_gaps_s=value)


# ------------------------------------------------------------------------------------------------
# The command line
# ------------------------------------------------------------------------------------------------


def test_flag_wording_names_the_command_line_flag():
    text = "or pass fill_gaps_s=0.2 to interpolate gaps of up to 0.2 s (fill_gaps_s is meant for short gaps)"
    assert flag_wording(text) == (
        "or pass --fill-gaps-s 0.2 to interpolate gaps of up to 0.2 s (--fill-gaps-s is meant for short gaps)"
    )
    assert one_line(TrialError("exceed fill_gaps_s=0.1; pass fill_gaps_s=0.3"), "solve") == (
        "exceed --fill-gaps-s 0.1; pass --fill-gaps-s 0.3"
    )


def test_solve_fills_gaps_with_the_flag_and_names_it_without(capsys, tmp_path, noisy):
    lines = noisy.read_text(encoding="utf-8").splitlines()
    path = without_rows(lines, np.arange(200, 205), tmp_path / "gappy.csv")  # 5 rows: 0.125 s
    assert main(["solve", str(path)]) == 2
    err = capsys.readouterr().err
    assert "a gap in the time stamps" in err and "Or pass --fill-gaps-s 0.125 to interpolate" in err
    assert main(["solve", str(path), "--fill-gaps-s", "0.2"]) == 0
    captured = capsys.readouterr()
    assert "filled 5 missing sample(s) in 1 gap (0.125 s) before line 202" in captured.err
    assert "(--fill-gaps-s 0.2)" in captured.err and "(DataWarning)" in captured.err
    assert "Hinge axis estimate" in captured.out


@pytest.mark.parametrize("command", ["solve", "report", "check"])
def test_every_reading_command_takes_the_flag(capsys, command):
    assert main([command, "--help"]) == 0
    assert "--fill-gaps-s T" in capsys.readouterr().out
