"""What the command line says, and where: progress on stderr, results on stdout, flags in its messages.

The findings of a CLI audit, one block each: long work shows progress by default (``-q`` hides it);
``design`` says what is predicted before its Monte Carlo check and the check's outcome last; a closed
stdout (``| head``) loses no file and ends quietly with exit code 141; report-only flags need
``--report``; messages name the command's flags, not the library's fields; the rest advice agrees
everywhere. The commands run through ``design.cli.main`` in-process (as in ``tests/test_cli.py``) or,
where the real process matters (a closed pipe), in a subprocess.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from design.cli import MAX_SIMULATE_SAMPLES, main
from design.cli_support import parse_column_map
from estimation import read_trial, read_truth, write_trial

SHORT = ["--duration-s", "10", "--rest-s", "2"]
NO_REST = ["--duration-s", "10", "--rest-s", "0"]
MOTION = "random_3d"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def one_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hingeaxis: error: "), err
    return lines[0]


def progress_lines(err: str, stage: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith(f"hingeaxis: {stage}: ")]


@pytest.fixture(scope="module")
def trial_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short simulated trial with rest (random_3d, seed 3) and its truth sidecar."""
    path = tmp_path_factory.mktemp("sim") / "knee.csv"
    assert main(["simulate", MOTION, "--out", str(path), "--seed", "3", *SHORT]) == 0
    return path


@pytest.fixture(scope="module")
def restless_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same motion without any rest: the gyroscope biases cannot be estimated."""
    path = tmp_path_factory.mktemp("sim") / "restless.csv"
    assert main(["simulate", MOTION, "--out", str(path), "--seed", "3", *NO_REST]) == 0
    return path


# --------------------------------------------------------------------------------------------------
# 1. progress on stderr by default, -q hides it, stdout unchanged


def test_report_shows_its_stages_and_the_bootstrap_count(capsys, trial_csv, tmp_path):
    out = tmp_path / "rep"
    code, stdout, err = run(capsys, "report", str(trial_csv), "--out", str(out), "--bootstrap", "4")
    assert code == 0, err
    lines = progress_lines(err, "report")
    assert lines == err.strip().splitlines()  # nothing else on stderr: no warnings, no INFO records
    assert lines[0].startswith("hingeaxis: report: estimating the hinge axes")
    stages = (
        "(1/4) ...",
        "error landscape on a 10 deg grid (2/4)",
        "sensitivity analysis with 4 bootstrap resamples (3/4)",
        "4 of 4 bootstrap replicates",
        "drawing the figures (4/4)",
    )
    for stage in stages:
        assert any(stage in line for line in lines), (stage, err)
    # -q: the same stdout, nothing on stderr
    code, quiet_stdout, quiet_err = run(capsys, "report", str(trial_csv), "--out", str(out), "--bootstrap",
                                        "4", "--overwrite", "-q")  # fmt: skip
    assert code == 0 and quiet_err == ""
    assert quiet_stdout == stdout
    assert "report:" not in stdout


def test_solve_report_counts_only_the_requested_stages(capsys, trial_csv, tmp_path):
    code, _, err = run(capsys, "solve", str(trial_csv), "--report", str(tmp_path / "r"), "--no-sensitivity",
                       "--no-landscape")  # fmt: skip
    assert code == 0
    lines = progress_lines(err, "report")
    assert any("(1/2)" in line for line in lines) and any("(2/2)" in line for line in lines), err
    # a bare solve takes seconds: no progress lines
    code, _, err = run(capsys, "solve", str(trial_csv))
    assert code == 0 and err == ""


def test_design_shows_each_candidate_and_the_evaluation(capsys, tmp_path):
    argv = ["design", "--mountings", "2", "--evaluate-trials", "4", "--out", str(tmp_path / "d")]
    code, stdout, err = run(capsys, *argv)
    assert code == 0, err
    lines = progress_lines(err, "design")
    assert lines[0].startswith("hingeaxis: design: searching for the shortest protocol")
    assert any(re.match(r"hingeaxis: design: candidate 1 \(planar 30 deg, level 1, [\d.]+ s\): std j1 ", line)
               for line in lines), err  # fmt: skip
    assert any("minimality: predicting the protocol without step" in line for line in lines)
    assert any(line.startswith("hingeaxis: design: found: planar protocol") for line in lines)
    assert "hingeaxis: evaluation: 4 of 4 trials (100 %" in err
    assert "design:" not in stdout and "evaluation:" not in stdout
    code, _, quiet_err = run(capsys, *argv, "--overwrite", "--quiet")
    assert code == 0 and quiet_err == ""


def test_long_simulation_shows_progress_and_absurd_sizes_are_refused(capsys, tmp_path):
    path = tmp_path / "long.npz"
    code, stdout, err = run(capsys, "simulate", "vertical_plane", "--out", str(path), "--duration-s", "1000",
                            "--rest-s", "0", "--noise-free")  # fmt: skip
    assert code == 0, err
    assert progress_lines(err, "simulate") == [
        "hingeaxis: simulate: 'vertical_plane', 100001 samples (1000 s at 100 Hz) ...",
        f"hingeaxis: simulate: writing {path} (about 10.5 MB) ...",
    ]
    assert str(path) in stdout and "simulate:" not in stdout
    # a short one is done before a progress line would help
    code, _, err = run(capsys, "simulate", MOTION, "--out", str(tmp_path / "short.csv"), *SHORT)
    assert code == 0 and err == ""
    # 27.8 h of data (2.4 GB of CSV): refused at once, nothing written
    huge = tmp_path / "huge.csv"
    code, stdout, err = run(capsys, "simulate", "vertical_plane", "--out", str(huge), "--duration-s", "1e5")
    assert code == 2 and stdout == ""
    line = one_error(err)
    assert "27.8 h" in line and "10002001 samples" in line and "GB" in line
    assert f"at most {MAX_SIMULATE_SAMPLES} samples" in line and "--duration-s" in line
    assert not huge.exists()


def test_a_long_foam_simulation_is_refused_before_the_motion_is_built(capsys, tmp_path, monkeypatch):
    """A foam mount lowers the limit (744,186 samples at 100 Hz): refused from the flags alone."""

    def build_motion(*args, **kwargs):
        raise AssertionError("the motion was built before the size was checked")

    monkeypatch.setattr("design.cli.make_motion", build_motion)
    monkeypatch.setattr("design.cli.simulate", build_motion)
    out = tmp_path / "foam.csv"
    code, stdout, err = run(
        capsys, "simulate", "random_3d", "--out", str(out), "--duration-s", "9000", "--mount", "foam"
    )
    assert code == 2 and stdout == ""
    line = one_error(err)
    assert "foam" in line and "744186" in line and "rigid mounts" in line
    assert not out.exists()


@pytest.mark.parametrize(("flags", "length", "samples"), [
    (["--duration-s", "60000"], "16.7 h", "6002001"),  # took 46 s and 4 GB before it was refused
    (["--duration-s", "1e9"], "2.78e+05 h", "100000002001"),  # was a numpy MemoryError traceback
    (["--duration-s", "10", "--rest-s", "1e6"], "555.6 h", "200001001"),
])  # fmt: skip
def test_absurd_simulation_is_refused_before_the_motion_is_built(capsys, tmp_path, monkeypatch, flags, length,
                                                                 samples):  # fmt: skip
    """The size is checked from the duration and the rests alone: the motion is never built."""

    def build_motion(*args, **kwargs):
        raise AssertionError("the motion was built before the size was checked")

    monkeypatch.setattr("design.cli.make_motion", build_motion)
    monkeypatch.setattr("design.cli.simulate", build_motion)
    out = tmp_path / "huge.csv"
    start = time.perf_counter()
    code, stdout, err = run(capsys, "simulate", "random_3d", "--out", str(out), *flags)
    assert time.perf_counter() - start < 5.0
    assert code == 2 and stdout == ""
    line = one_error(err)
    assert f"{length} long, {samples} samples at 100 Hz" in line, line
    assert f"at most {MAX_SIMULATE_SAMPLES} samples" in line and "shorten --duration-s or --rest-s" in line
    assert not out.exists()


def test_quiet_and_verbose_contradict(capsys, trial_csv):
    code, stdout, err = run(capsys, "-q", "solve", str(trial_csv), "-v")
    assert code == 2 and stdout == ""
    assert "-q/--quiet and -v/--verbose" in one_error(err)


# --------------------------------------------------------------------------------------------------
# 2. design: the prediction first, the Monte Carlo check last, never contradicting each other


def test_design_not_confirmed_by_monte_carlo_says_so_without_contradiction(capsys, tmp_path):
    out = tmp_path / "d"
    # One round: designed again (the default), the tighter proposal is confirmed.
    code, stdout, err = run(capsys, "design", "--target-deg", "0.08", "--mountings", "1",
                            "--evaluate-trials", "10", "--confirm-rounds", "1",
                            "--out", str(out), "-q")  # fmt: skip
    assert code == 3
    assert err == ""  # an answer, not an error: no "hingeaxis: error:"
    lines = stdout.strip().splitlines()
    headline = next(line for line in lines if line.startswith("Proposed protocol"))
    assert headline.endswith("predicted to meet the target; the Monte Carlo check below decides")
    assert "the protocol does NOT meet the target" in stdout  # the evaluation summary
    assert lines[-1].startswith("Result: the protocol (")
    assert "does NOT meet the target of 0.08 deg" in lines[-1]
    assert "it is predicted to, but the Monte Carlo check does not confirm it" in lines[-1]
    # nowhere does the output claim the target is met
    assert "meets the target" not in stdout
    page = (out / "protocol.html").read_text(encoding="utf-8")
    assert 'class="bad"' in page and "does not confirm it" in page
    assert json.loads((out / "evaluation.json").read_text(encoding="utf-8"))["target_met"] is False


def test_design_confirmed_and_infeasible_outcomes(capsys, tmp_path):
    code, stdout, err = run(capsys, "design", "--mountings", "2", "--evaluate-trials", "4", "--out",
                            str(tmp_path / "ok"), "-q")  # fmt: skip
    assert code == 0 and err == ""
    lines = stdout.strip().splitlines()
    assert lines[1].endswith("predicted to meet the target; the Monte Carlo check below decides")
    assert lines[-1].startswith("Result: the protocol (") and "meets the target of 1 deg: predicted, and " \
        "confirmed by the Monte Carlo check" in lines[-1]  # fmt: skip

    tight = ["--target-deg", "0.001", "--mountings", "1", "--max-duration-s", "12", "--evaluate-trials", "0"]
    code, stdout, err = run(capsys, "design", *tight, "--out", str(tmp_path / "tight"), "-q")
    assert code == 3 and err == ""
    lines = stdout.strip().splitlines()
    assert lines[1].endswith("predicted NOT to meet the target (the best achievable within the limits)")
    assert lines[-1].startswith("Result: the target of 0.001 deg is NOT met")
    assert "best achievable" in lines[-1]


# --------------------------------------------------------------------------------------------------
# 3. a closed stdout: files first, then a quiet exit 141


def run_with_closed_stdout(*argv: str) -> subprocess.CompletedProcess[str]:
    """Run the CLI with stdout a pipe nobody reads (as after ``| head`` exits): every write fails."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        return subprocess.run(
            [sys.executable, "-m", "design.cli", *argv],
            stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=300, check=False,
        )  # fmt: skip
    finally:
        os.close(write_end)


def test_closed_stdout_writes_the_files_and_exits_141_quietly(trial_csv, tmp_path):
    out_json = tmp_path / "pipe.json"
    result = run_with_closed_stdout("solve", str(trial_csv), "--json", str(out_json))
    assert result.returncode == 141, result.stderr
    assert result.stderr == ""
    assert json.loads(out_json.read_text(encoding="utf-8"))["identifiability"] == "unique"

    result = run_with_closed_stdout("demo")
    assert result.returncode == 141 and result.stderr == ""


def test_help_documents_the_exit_code_of_a_closed_stdout(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "141 stdout closed early" in " ".join(out.split())


# --------------------------------------------------------------------------------------------------
# 4. report-only flags need --report


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (["--no-sensitivity", "--bootstrap", "10", "--seed", "3"],
         ["--no-sensitivity, --bootstrap, --seed only apply to the report", "--report DIR"]),
        (["--no-landscape", "--grid-deg", "5"], ["--no-landscape, --grid-deg only apply", "--report DIR"]),
        (["--jobs", "2"], ["--jobs only applies to the report", "--report DIR"]),
        (["--report", "REPORT", "--no-landscape", "--grid-deg", "5"],
         ["--grid-deg has no effect with --no-landscape"]),
        (["--report", "REPORT", "--no-sensitivity", "--bootstrap", "3"],
         ["--bootstrap has no effect with --no-sensitivity"]),
    ],
)  # fmt: skip
def test_report_only_flags_without_their_report_are_usage_errors(capsys, trial_csv, tmp_path, argv,
                                                                 fragments):  # fmt: skip
    argv = [str(tmp_path / "rep") if a == "REPORT" else a for a in argv]
    code, stdout, err = run(capsys, "solve", str(trial_csv), *argv)
    assert code == 2 and stdout == ""
    line = one_error(err)
    for fragment in fragments:
        assert fragment in line, (fragment, line)
    assert list(tmp_path.iterdir()) == []


def test_report_rejects_flags_its_left_out_parts_would_ignore(capsys, trial_csv, tmp_path):
    code, _, err = run(capsys, "report", str(trial_csv), "--out", str(tmp_path / "r"), "--no-sensitivity",
                       "--seed", "4")  # fmt: skip
    assert code == 2 and "--seed has no effect with --no-sensitivity" in one_error(err)


# --------------------------------------------------------------------------------------------------
# 5. messages name the command's flags


def test_missing_time_column_suggests_column_map_json_the_shell_can_take(capsys, trial_csv, tmp_path):
    lines = trial_csv.read_text(encoding="utf-8").splitlines()
    no_t = tmp_path / "no_t.csv"
    no_t.write_text("\n".join(line.split(",", 1)[1] for line in lines) + "\n", encoding="utf-8")
    code, _, err = run(capsys, "solve", str(no_t))
    assert code == 2
    line = one_error(err)
    match = re.search(r"--column-map '([^']*)'", line)
    assert match, line
    assert json.loads(match.group(1)) == {"t": "NAME"} == parse_column_map(match.group(1))
    assert "column_map" not in line

    renamed = tmp_path / "renamed.csv"
    header, *rows = lines
    renamed.write_text("\n".join([header.replace("gyr1", "GyrThigh"), *rows]) + "\n", encoding="utf-8")
    code, _, err = run(capsys, "solve", str(renamed))
    assert code == 2 and "use --column-map to map the file's column names" in one_error(err)


def test_a_flipped_gyroscope_axis_gets_the_column_map_that_reads_it_right(capsys, trial_csv, tmp_path):
    """Closed loop: the flag the warning gives, passed back, reads a file that fits a hinge again."""
    trial = read_trial(trial_csv)
    flipped = write_trial(trial.replace(gyr2=trial.gyr2 * [1.0, -1.0, 1.0]), tmp_path / "flipped.csv")
    code, out, err = run(capsys, "solve", str(flipped))
    assert code == 0 and "IMU 2 disagree" in err
    match = re.search(r"--column-map '([^']*)'", err)
    assert match and json.loads(match.group(1)) == {"gyr2_y": "-gyr2_y"}, err
    code, out, err = run(capsys, "solve", str(flipped), "--column-map", match.group(1), "--json",
                         str(tmp_path / "fixed.json"))  # fmt: skip
    assert code == 0 and "disagree" not in out + err and "not hinge-like" not in out
    code, _, _ = run(capsys, "solve", str(trial_csv), "--json", str(tmp_path / "original.json"))
    fixed, original = (json.loads((tmp_path / f"{name}.json").read_text()) for name in ("fixed", "original"))
    np.testing.assert_allclose(fixed["j2"], original["j2"], rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("argv", "flag", "field"),
    [
        (["solve", "TRIAL", "--j1-hint", "0", "0", "0"], "--j1-hint must be a non-zero vector", "j1_hint"),
        (["simulate", MOTION, "--out", "OUT", "--duration-s", "-5"], "--duration-s must be", "duration_s"),
        (["simulate", MOTION, "--out", "OUT", "--rest-s", "-1"], "--rest-s must be", "rest_s"),
        (["design", "-q", "--max-duration-s", "1", "--out", "OUT"], "--max-duration-s;", "max_duration_s"),
    ],
)
def test_errors_name_flags_not_library_fields(capsys, trial_csv, tmp_path, argv, flag, field):
    replace = {"TRIAL": str(trial_csv), "OUT": str(tmp_path / "out.csv")}
    code, _, err = run(capsys, *(replace.get(a, a) for a in argv))
    assert code == 2
    line = one_error(err)
    assert flag in line and field not in line and "EstimationOptions" not in line, line


def test_known_gyroscope_biases_from_the_command_line(capsys, restless_csv, tmp_path):
    # without rest and without known biases, the advice names the flags
    code, stdout, err = run(capsys, "solve", str(restless_csv))
    assert code == 0
    for text in (stdout, err):
        assert "--gyr1-bias-rad-s and --gyr2-bias-rad-s" in text and "--gyr-bias-std-rad-s" in text
        assert "EstimationOptions" not in text and "NoiseModel" not in text
    # the flags: the true biases are subtracted instead of estimated
    truth = read_truth(restless_csv)
    out_json = tmp_path / "given.json"
    b1, b2 = ([f"{v:.17g}" for v in truth[f"gyr{k}_bias_rad_s"]] for k in (1, 2))
    code, stdout, err = run(capsys, "solve", str(restless_csv), "--gyr1-bias-rad-s", *b1, "--gyr2-bias-rad-s",
                            *b2, "--json", str(out_json))  # fmt: skip
    assert code == 0 and "no rest phase" not in stdout + err
    estimate = json.loads(out_json.read_text(encoding="utf-8"))
    assert estimate["bias_source"] == "given"
    assert estimate["gyr1_bias_rad_s"] == pytest.approx(truth["gyr1_bias_rad_s"], abs=1e-15)
    assert estimate["gyr2_bias_rad_s"] == pytest.approx(truth["gyr2_bias_rad_s"], abs=1e-15)
    # both or neither, and not with --no-bias-removal
    code, _, err = run(capsys, "solve", str(restless_csv), "--gyr1-bias-rad-s", *b1)
    assert code == 2 and "--gyr1-bias-rad-s needs --gyr2-bias-rad-s too" in one_error(err)
    code, _, err = run(capsys, "report", str(restless_csv), "--out", str(tmp_path / "r"), "--gyr1-bias-rad-s",
                       *b1, "--gyr2-bias-rad-s", *b2, "--no-bias-removal")  # fmt: skip
    assert code == 2 and "--no-bias-removal contradicts" in one_error(err)
    code, out, _ = run(capsys, "report", "--help")
    assert "--gyr1-bias-rad-s" in out and "--gyr2-bias-rad-s" in out


# --------------------------------------------------------------------------------------------------
# 6. one rest advice: what the detector needs, what to record


def test_rest_advice_agrees_between_solve_and_check(capsys, restless_csv):
    code, stdout, _ = run(capsys, "solve", str(restless_csv), "-q")
    assert code == 0
    solve_text = " ".join(stdout.split())
    assert "Record 3 s of rest (both segments still) at the start and at the end" in solve_text
    assert "needs at least 1 s of detected rest" in solve_text and "drops the edges" in solve_text
    assert "Record at least 2 s" not in solve_text

    code, stdout, _ = run(capsys, "check", str(restless_csv), "-q")
    assert code == 3
    check_text = " ".join(stdout.split())
    assert "less than the 1 s of detected rest the bias estimate needs" in check_text
    assert "record 3 s of rest, because the detector drops the edges" in check_text
    assert "completely still for 3 s" in check_text  # the instruction of the rest to add
