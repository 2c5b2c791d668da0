"""``hingeaxis solve`` on several files: one problem for all, a table of the results, failures reported."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from design.cli import EXIT_FAILURE, EXIT_OK, EXIT_USAGE, main
from design.cli_batch import TABLE_FIELDS, ResultTable, error_row, json_outputs
from design.cli_support import CommandUsageError, compare_with_truth
from estimation import (
    HingeAxisProblem,
    SolverError,
    identify,
    read_trial,
    read_truth,
    truth_path,
    write_trial,
)
from estimation.result import ROW_FIELDS

SHORT = ["--duration-s", "15", "--rest-s", "2"]


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def trials(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Two simulated trials with their truth sidecars, in one directory."""
    directory = tmp_path_factory.mktemp("batch")
    paths = []
    for name, seed in (("sequential_tilted", "1"), ("random_3d", "2")):
        path = directory / f"{name}.csv"
        assert main(["simulate", name, "--out", str(path), "--seed", seed, *SHORT, "-q"]) == 0
        paths.append(path)
    return paths


def read_table(path: Path) -> list[dict[str, str]]:
    with open(path, encoding="utf-8", newline="") as handle:
        reader = csv.DictReader(handle)
        assert tuple(reader.fieldnames) == TABLE_FIELDS
        return list(reader)


def test_several_files_give_one_row_each_and_the_errors_against_their_truth(capsys, trials, tmp_path):
    broken = tmp_path / "broken.csv"
    broken.write_text("t,acc1_x\n", encoding="utf-8")
    files = [*trials, broken]
    code, out, err = run(capsys, "solve", *map(str, files), "--table", str(tmp_path / "t.csv"),
                         "--json", str(tmp_path / "estimates"))  # fmt: skip
    # A file that cannot be read is an input error (exit 2), but the others are solved and written.
    assert code == EXIT_USAGE
    assert f"hingeaxis: error: {broken}: no data rows after the header" in err
    assert [f"solve: file {k} of 3" in err for k in (1, 2, 3)] == [True] * 3
    assert "Solved 2 of 3 files (2 unique, 0 up to the sign pairing, 0 not identifiable)" in out
    assert "1 could not be read or solved" in out
    rows = read_table(tmp_path / "t.csv")
    assert [row["file"] for row in rows] == [str(path) for path in files]
    assert [row["outcome"] for row in rows] == ["solved", "solved", "error"]
    assert rows[2]["error"].startswith(f"{broken}: no data rows") and rows[2]["j1_x"] == ""
    for path, row in zip(trials, rows, strict=False):
        saved = json.loads(
            (tmp_path / "estimates" / f"{path.stem}.estimate.json").read_text(encoding="utf-8")
        )
        # The table holds the estimate's own numbers, exactly (repr round trip) ...
        assert [float(row[f"j1_{axis}"]) for axis in "xyz"] == saved["j1"]
        assert [float(row[f"j2_{axis}"]) for axis in "xyz"] == saved["j2"]
        assert float(row["j1_std_deg"]) == saved["j1_std_deg"] and row["identifiability"] == "unique"
        # ... and its error against the sidecar's truth.
        truth = read_truth(truth_path(path))
        comparison = compare_with_truth(
            np.array(saved["j1"]), np.array(saved["j2"]), truth["j1"], truth["j2"]
        )
        assert float(row["j1_error_deg"]) == comparison.j1_error_deg
        assert float(row["j2_error_deg"]) == comparison.j2_error_deg
        assert comparison.j1_error_deg < 4.0 * saved["j1_std_deg"] + 0.05


def test_one_problem_for_all_files_gives_each_file_its_own_estimate(capsys, trials, tmp_path):
    """The shared problem changes nothing: each estimate is that of identify() on the file alone."""
    code, _, _ = run(capsys, "solve", *map(str, trials), "--json", str(tmp_path / "e"), "-q")
    assert code == EXIT_OK
    for path in trials:
        saved = json.loads((tmp_path / "e" / f"{path.stem}.estimate.json").read_text(encoding="utf-8"))
        alone = identify(read_trial(path))
        np.testing.assert_allclose(saved["j1"], alone.j1, rtol=0, atol=1e-12)
        np.testing.assert_allclose(saved["j2"], alone.j2, rtol=0, atol=1e-12)


def test_one_file_with_a_table_prints_as_before_and_writes_one_row(capsys, trials, tmp_path):
    code, out, _ = run(capsys, "solve", str(trials[0]), "--table", str(tmp_path / "one.csv"))
    assert code == EXIT_OK and "Solved" not in out and out.startswith(f"Trial {trials[0]}")
    (row,) = read_table(tmp_path / "one.csv")
    assert row["outcome"] == "solved" and row["file"] == str(trials[0])


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--report", "REPORT"], "--report writes the report of one file; got 2 files"),
        (["--json", "EXISTING"], "is a file; with 2 files --json names a directory"),
        (["--table", "EXISTING"], "already exists; pass --overwrite to replace it"),
    ],
)
def test_output_flags_that_do_not_fit_are_refused_before_any_work(capsys, trials, tmp_path, extra, words):
    existing = tmp_path / "existing.json"
    existing.write_text("{}", encoding="utf-8")
    argv = [str(existing) if a == "EXISTING" else str(tmp_path / "r") if a == "REPORT" else a for a in extra]
    code, out, err = run(capsys, "solve", *map(str, trials), *argv)
    assert code == EXIT_USAGE and words in err and out == ""
    assert existing.read_text(encoding="utf-8") == "{}" and not (tmp_path / "r").exists()


def test_files_of_one_name_cannot_share_the_json_directory(trials, tmp_path):
    twin = tmp_path / "elsewhere" / trials[0].name
    with pytest.raises(
        CommandUsageError, match="files with the same name would write the same estimate file"
    ):
        json_outputs([trials[0], twin], tmp_path / "out")
    assert json_outputs([trials[0]], tmp_path / "x.json") == [tmp_path / "x.json"]
    assert json_outputs(list(trials), None) == [None, None]


def test_the_row_of_an_estimate_is_flat_and_in_the_documented_order(trials):
    estimate = identify(read_trial(trials[0]))
    row = estimate.to_row()
    assert tuple(row) == ROW_FIELDS
    assert [row[f"j1_{axis}"] for axis in "xyz"] == estimate.j1.tolist()
    assert row["reduced_chi_square"] == estimate.evidence.reduced_chi_square
    assert row["reasons"] == " | ".join(estimate.reasons)
    assert all(value is None or isinstance(value, (str, int, float, bool)) for value in row.values())


def test_each_row_is_on_disk_as_soon_as_it_is_added(tmp_path):
    """An interrupted batch keeps the rows of the files done."""
    path = tmp_path / "partial.csv"
    with ResultTable(path, overwrite=False) as table:
        table.add(error_row(Path("a.csv"), "a.csv: no data rows"))
        (row,) = read_table(path)
        assert row["file"] == "a.csv" and row["error"] == "a.csv: no data rows" and row["j1_x"] == ""
    with pytest.raises(FileExistsError, match="pass --overwrite"):
        ResultTable(path, overwrite=False)


def test_each_file_gets_its_own_warnings_and_they_name_it(capsys, trials, tmp_path):
    """Two copies of one file give the same warning twice (shown once per place for each file, not
    once for the whole batch), and each names its file."""
    trial = read_trial(trials[1])
    flipped = trial.replace(gyr2=trial.gyr2 * [1.0, -1.0, 1.0])
    copies = [write_trial(flipped, tmp_path / name) for name in ("a.csv", "b.csv")]
    code, _, err = run(capsys, "solve", *map(str, copies), "-q")
    assert code == EXIT_OK
    warned = [line for line in err.splitlines() if "IMU 2 disagree" in line]
    assert [line.split(": ")[2] for line in warned] == [str(path) for path in copies]


def test_several_files_in_processes_give_what_one_process_gives(capsys, trials, tmp_path):
    """--jobs 2: the same estimates, rows, warnings and errors in the same order; only the times differ."""
    trial = read_trial(trials[1])
    flipped = write_trial(trial.replace(gyr2=trial.gyr2 * [1.0, -1.0, 1.0]), tmp_path / "flipped.csv")
    broken = tmp_path / "broken.csv"
    broken.write_text("t,acc1_x\n", encoding="utf-8")
    files = list(map(str, [*trials, flipped, broken]))
    outputs = {}
    for jobs in ("1", "2"):
        table, estimates = tmp_path / f"t{jobs}.csv", tmp_path / f"e{jobs}"
        code, out, err = run(capsys, "solve", *files, "--jobs", jobs, "--table", str(table),
                             "--json", str(estimates), "-q")  # fmt: skip
        assert code == EXIT_USAGE  # the broken file
        untimed = [{k: v for k, v in row.items() if "time" not in k} for row in read_table(table)]
        saved = {p.name: json.loads(p.read_text(encoding="utf-8"))["j1"] for p in sorted(estimates.iterdir())}
        lines = [line for line in out.splitlines() if line.startswith(("Trial ", "Solved ", "Identifiab"))]
        outputs[jobs] = (untimed, saved, lines, err.splitlines())
    assert outputs["2"] == outputs["1"]
    untimed, saved, lines, err = outputs["2"]
    assert [row["outcome"] for row in untimed] == ["solved", "solved", "solved", "error"]
    assert len(saved) == 3 and lines[-1].startswith("Solved 3 of 4 files")
    assert any(str(flipped) in line and "IMU 2 disagree" in line for line in err)
    assert any(f"error: {broken}: no data rows" in line for line in err)


def test_a_solver_failure_on_one_file_is_reported_and_the_others_go_on(capsys, trials, monkeypatch):
    solve, calls = HingeAxisProblem.solve, []

    def fails_first(problem, trial):
        calls.append(trial)
        if len(calls) == 1:
            raise SolverError("no start gave a finite solution")
        return solve(problem, trial)

    monkeypatch.setattr(HingeAxisProblem, "solve", fails_first)
    code, out, err = run(capsys, "solve", *map(str, trials), "-q")
    assert code == EXIT_FAILURE
    assert f"hingeaxis: error: {trials[0]}: solver failed: no start gave a finite solution" in err
    assert "Solved 1 of 2 files" in out and len(calls) == 2
