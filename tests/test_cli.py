"""The command line (design/cli.py): every promised command and flag, outputs, and the error paths.

Most tests call ``design.cli.main([...])`` in-process and read stdout/stderr with capsys; one runs
``python -m design.cli`` in a subprocess to check the real exit code and that no traceback escapes.
Trials are short (10 s of motion, 2 s rest) so the whole file runs in seconds.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import html.parser
import importlib.metadata
import json
import logging
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from design import cli
from design.cli import main
from design.cli_support import compare_with_truth, one_line, parse_column_map, to_strict_json
from design.motions import list_motions
from design.simulator import SensorModel, simulate_named
from estimation import (
    CSV_COLUMNS,
    DataWarning,
    EstimationOptions,
    ExcitationWarning,
    HingeAxisError,
    NoiseModel,
    SolverError,
    identify,
    read_trial,
    read_truth,
    truth_path,
    write_trial,
)
from estimation.reasons import EXACT_HINGE_RESIDUAL_DEG
from estimation.trial import GRAVITY_M_S2

SHORT = ["--duration-s", "10", "--rest-s", "2"]
MOTION = "random_3d"  # unique at 10 s of motion (sequential_tilted needs >= 12.5 s)


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def assert_only_progress(err: str, stage: str) -> None:
    """stderr holds progress lines of ``stage`` only: no warning, no error (they are shown by default)."""
    assert all(line.startswith(f"hingeaxis: {stage}: ") for line in err.splitlines()), err


def assert_one_line_error(err: str, *fragments: str) -> None:
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("hingeaxis: error: "), err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, err)


@pytest.fixture(scope="module")
def trial_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A simulated trial (random_3d, seed 3, realistic sensors) with its truth sidecar."""
    path = tmp_path_factory.mktemp("sim") / "knee.csv"
    assert main(["simulate", MOTION, "--out", str(path), "--seed", "3", *SHORT]) == 0
    return path


# --------------------------------------------------------------------------------------------------
# help, version, usage errors


def test_help_lists_commands(capsys):
    code, out, err = run(capsys, "--help")
    assert code == 0 and err == ""
    for command in ("simulate", "solve", "report", "demo", "--version", "--verbose"):
        assert command in out


@pytest.mark.parametrize(
    ("command", "flags"),
    [
        ("simulate", ["MOTION", "--out", "--seed", "--duration-s", "--rest-s", "--noise-free", "--overwrite",
                      "--list"]),
        ("solve", ["FILE", "--json", "--gyr-unit", "--acc-unit", "--time-unit", "--sampling-rate-hz",
                   "--column-map", "--j1-hint", "--no-bias-removal", "--gyr-noise-rad-s", "--acc-noise-m-s2",
                   "--robust-loss", "--overwrite", "--report", "--no-landscape", "--no-sensitivity",
                   "--bootstrap", "--seed", "--grid-deg", "--jobs"]),
        ("report", ["FILE", "--out", "--gyr-unit", "--acc-unit", "--time-unit", "--sampling-rate-hz",
                    "--column-map", "--no-landscape", "--no-sensitivity", "--bootstrap", "--seed",
                    "--overwrite", "--grid-deg", "--jobs", "--j1-hint", "--robust-loss"]),
        ("demo", ["--seed"]),
    ],
)  # fmt: skip
def test_subcommand_help_documents_every_promised_flag(capsys, command, flags):
    code, out, _ = run(capsys, command, "--help")
    assert code == 0
    for flag in flags:
        assert flag in out, flag
    assert "--verbose" in out


def test_version(capsys):
    code, out, _ = run(capsys, "--version")
    assert code == 0
    assert out.strip() == f"hingeaxis {importlib.metadata.version('hingeaxis')}"


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        ([], "a command is required"),
        (["frobnicate"], "invalid choice"),
        (["solve"], "FILE"),
        (["solve", "x.csv", "--robust-loss", "l1"], "--robust-loss"),
        (["solve", "x.csv", "--gyr-unit", "degs"], "--gyr-unit"),
        (["solve", "x.csv", "--sampling-rate-hz", "-5"], "--sampling-rate-hz"),
        (["solve", "x.csv", "--j1-hint", "1", "0"], "--j1-hint"),
        (["simulate"], "MOTION"),
        (["simulate", MOTION], "--out"),
        (["simulate", MOTION, "--out", "x.txt"], ".csv, .npz"),
        (["simulate", "--list", MOTION], "--list"),
        (["simulate", "nomotion", "--out", "x.csv"], "unknown motion 'nomotion'"),
        (["simulate", MOTION, "--out", "x.csv", "--duration-s", "nan"], "finite"),
        (["demo", "--seed", "-1"], "--seed"),
        (["report", "x.csv"], "--out"),
        (["report", "x.csv", "--out", "r", "--bootstrap", "0"], "--bootstrap"),
        (["report", "x.csv", "--out", "r", "--grid-deg", "7"], "divides 180"),
        (["report", "x.csv", "--out", "r", "--seed", "-2"], "--seed"),
        (["report", "missing.csv", "--out", "r"], "No such file or directory: 'missing.csv'"),
        (["solve", "missing.csv", "--report", "r", "--jobs", "0"], "--jobs"),
    ],
)
def test_usage_errors_are_one_line_with_exit_code_2(capsys, tmp_path, monkeypatch, argv, fragment):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert_one_line_error(err, fragment)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------------------
# simulate


def test_simulate_list_names_every_motion_with_its_description(capsys):
    code, out, _ = run(capsys, "simulate", "--list")
    assert code == 0
    lines = out.splitlines()
    assert len(lines) == len(list_motions())
    for line, (name, description) in zip(lines, list_motions(), strict=True):
        assert line.split()[0] == name
        assert line.endswith(description)


def test_simulate_writes_csv_and_truth_matching_the_simulator(capsys, tmp_path):
    path = tmp_path / "out" / "trial.csv"
    code, out, err = run(capsys, "simulate", MOTION, "--out", str(path), "--seed", "5", *SHORT)
    assert code == 0 and err == ""
    assert str(path) in out and str(truth_path(path)) in out
    expected = simulate_named(MOTION, seed=5, duration_s=10.0, rest_s=2.0, sensor=SensorModel.typical_mems())

    trial = read_trial(path)
    assert trial.n_samples == expected.trial.n_samples == 1401
    np.testing.assert_allclose(trial.gyr1, expected.trial.gyr1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(trial.acc2, expected.trial.acc2, rtol=0, atol=1e-12)

    truth = read_truth(path)
    for key in ("j1", "j2"):
        np.testing.assert_allclose(truth[key], getattr(expected.truth, key), rtol=0, atol=1e-15)
        assert abs(np.linalg.norm(truth[key]) - 1.0) < 1e-12
    assert truth["motion"] == MOTION and truth["seed"] == 5
    assert truth["duration_s"] == 10.0 and truth["rest_s"] == 2.0
    assert truth["noise_free"] is False
    # the default sensor is realistic: noise and a random gyroscope bias
    assert truth["sensor"] == json.loads(json.dumps(dataclasses.asdict(SensorModel.typical_mems())))
    assert np.linalg.norm(truth["gyr1_bias_rad_s"]) > 0.0


def test_simulate_refuses_to_overwrite_without_flag(capsys, tmp_path):
    path = tmp_path / "trial.csv"
    argv = ["simulate", MOTION, "--out", str(path), *SHORT]
    assert run(capsys, *argv)[0] == 0
    before = (path.read_bytes(), truth_path(path).read_bytes())

    code, _, err = run(capsys, *argv, "--seed", "1")
    assert code == 2
    assert_one_line_error(err, str(path), "already exists", "--overwrite")
    assert (path.read_bytes(), truth_path(path).read_bytes()) == before

    assert run(capsys, *argv, "--seed", "1", "--overwrite")[0] == 0
    assert path.read_bytes() != before[0]
    assert read_truth(path)["seed"] == 1


def test_simulate_refuses_when_only_the_truth_sidecar_exists(capsys, tmp_path):
    path = tmp_path / "trial.csv"
    truth_path(path).write_text("{}", encoding="utf-8")
    code, _, err = run(capsys, "simulate", MOTION, "--out", str(path), *SHORT)
    assert code == 2
    assert_one_line_error(err, "trial.truth.json", "already exists")
    assert not path.exists()


def test_simulate_npz_noise_free(capsys, tmp_path):
    path = tmp_path / "trial.npz"
    code, out, _ = run(capsys, "simulate", MOTION, "--out", str(path), "--noise-free", *SHORT)
    assert code == 0 and "noise-free" in out
    trial = read_trial(path)
    assert trial.metadata["noise_free"] is True and trial.metadata["motion"] == MOTION
    truth = read_truth(path)
    assert truth["noise_free"] is True
    assert truth["sensor"]["gyr_noise_rad_s"] == 0.0 and truth["gyr1_bias_rad_s"] == [0.0, 0.0, 0.0]
    expected = simulate_named(MOTION, seed=0, duration_s=10.0, rest_s=2.0, noise_free=True)
    np.testing.assert_array_equal(trial.gyr2, expected.trial.gyr2)


# --------------------------------------------------------------------------------------------------
# solve


def test_solve_prints_verdict_and_truth_errors_and_writes_matching_json(capsys, trial_csv, tmp_path):
    out_json = tmp_path / "estimate.json"
    code, out, err = run(capsys, "solve", str(trial_csv), "--json", str(out_json))
    assert code == 0 and err == ""
    api = identify(read_trial(trial_csv))
    assert api.identifiability == "unique"
    assert "Identifiability: unique" in out
    assert "Residual RMS" in out and "Solver:" in out and " ms" in out
    assert f"Comparison with the truth in {truth_path(trial_csv)}" in out
    assert "sign pairing: right" in out

    truth = read_truth(trial_csv)
    comparison = compare_with_truth(api.j1, api.j2, truth["j1"], truth["j2"])
    assert comparison.sign_pairing_matches and max(comparison.j1_error_deg, comparison.j2_error_deg) < 2.0
    assert f"{comparison.j1_error_deg:.4f} deg" in out and f"{comparison.j2_error_deg:.4f} deg" in out

    content = json.loads(out_json.read_text(encoding="utf-8"))
    assert content["identifiability"] == api.identifiability
    np.testing.assert_allclose(content["j1"], api.j1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(content["j2"], api.j2, rtol=0, atol=1e-12)
    assert set(content) == set(api.to_dict())

    code, _, err = run(capsys, "solve", str(trial_csv), "--json", str(out_json))
    assert code == 2
    assert_one_line_error(err, "already exists", "--overwrite")
    assert run(capsys, "solve", str(trial_csv), "--json", str(out_json), "--overwrite")[0] == 0


def test_solve_estimation_flags_reach_the_options(capsys, trial_csv, tmp_path):
    out_json = tmp_path / "estimate.json"
    argv = [
        "solve", str(trial_csv), "--json", str(out_json), "--j1-hint", "-1", "0", "0", "--no-bias-removal",
        "--gyr-noise-rad-s", "0.01", "--acc-noise-m-s2", "0.05", "--robust-loss", "huber",
    ]  # fmt: skip
    code, _, _ = run(capsys, *argv)
    assert code == 0
    options = EstimationOptions(
        noise=NoiseModel(gyr_noise_rad_s=0.01, acc_noise_m_s2=0.05),
        remove_gyro_bias=False,
        robust_loss="huber",
        j1_hint=(-1.0, 0.0, 0.0),
    )
    # With these noise options this short trial leaves one direction known to 10.4 deg, beyond
    # max_std_deg: not identifiable, said by a warning (the CLI printed it on stderr).
    with pytest.warns(ExcitationWarning, match="barely informs"):
        api = identify(read_trial(trial_csv), options)
    content = json.loads(out_json.read_text(encoding="utf-8"))
    np.testing.assert_allclose(content["j1"], api.j1, rtol=0, atol=1e-12)
    assert content["j1"][0] < 0.0  # the hint sets the global sign
    assert content["bias_source"] == "none"


def test_solve_gyr_bias_std_reaches_the_noise_model(capsys, trial_csv, tmp_path):
    """A trial cut to its moving part has no rest: the assumed bias std enters the reported std."""
    trial = read_trial(trial_csv)
    moving = tmp_path / "moving.csv"
    cut = trial.n_samples // 3
    signals = {name: getattr(trial, name)[cut:-cut] for name in ("acc1", "gyr1", "acc2", "gyr2")}
    part = trial.replace(**signals, time_s=trial.time_s[cut:-cut])
    write_trial(part, moving)
    stds = {}
    for value in ("0.01", "0"):
        out_json = tmp_path / f"estimate_{value}.json"
        code, out, _ = run(
            capsys, "solve", str(moving), "--json", str(out_json), "--gyr-bias-std-rad-s", value
        )
        assert code == 0
        content = json.loads(out_json.read_text(encoding="utf-8"))
        assert content["bias_source"] == "none" and content["gyr_bias_std_rad_s"] == float(value)
        assert "biases were not removed" in out
        stds[value] = content
    assert stds["0"]["bias_axis_std_deg"] is None
    assert all(b > 0.0 for b in stds["0.01"]["bias_axis_std_deg"])
    assert stds["0.01"]["j1_std_deg"] > stds["0"]["j1_std_deg"]
    code, _, err = run(capsys, "solve", str(moving), "--gyr-bias-std-rad-s", "-1")
    assert code != 0 and "expected a number >= 0" in err


def test_solve_reports_the_axis_wander_of_soft_mounts_and_can_leave_it_out(capsys, tmp_path):
    sim = simulate_named("sequential_tilted", seed=1, sensor=SensorModel.typical_mems(), mount="skin")
    path = tmp_path / "skin.csv"
    write_trial(sim.trial, path)
    content = {}
    cases = ((), ("--no-wander-acc-weights",), ("--no-wander-acc-weights", "--no-axis-wander"))
    for flags in cases:
        out_json = tmp_path / f"estimate{len(flags)}.json"
        code, out, _ = run(capsys, "solve", str(path), "--json", str(out_json), *flags)
        assert code == 0
        content[flags] = json.loads(out_json.read_text(encoding="utf-8"))
        assert ("axis wander" in out) == ("--no-axis-wander" not in flags)
        assert ("mount tilt" in out) == (not flags)
    tilted, with_wander, without = (content[flags] for flags in cases)
    assert without["axis_wander_deg"] is None and with_wander["axis_wander_deg"] > 0.3
    assert with_wander["j1_std_deg"] == pytest.approx(
        float(np.hypot(without["j1_std_deg"], with_wander["axis_wander_deg"]))
    )
    # by default the accelerometer weights allow for the tilt the first fit measured: the wander over
    # the whole trial (the std's wander is measured while the sensors move, and is larger)
    residual = with_wander["crosscheck"]["residual_rms_deg"]
    assert tilted["acc_tilt_deg"] == pytest.approx(math.sqrt(residual**2 - EXACT_HINGE_RESIDUAL_DEG**2))
    assert tilted["acc_tilt_deg"] < with_wander["axis_wander_deg"]
    assert with_wander["acc_tilt_deg"] is None and tilted["j1"] != with_wander["j1"]
    # a known tilt from the start reaches the same axes
    out_json = tmp_path / "given.json"
    tilt = str(tilted["acc_tilt_deg"])
    code, out, _ = run(capsys, "solve", str(path), "--json", str(out_json), "--acc-tilt-deg", tilt)
    given = json.loads(out_json.read_text(encoding="utf-8"))
    assert code == 0 and given["acc_tilt_deg"] == pytest.approx(tilted["acc_tilt_deg"])
    assert np.degrees(np.arccos(min(1.0, abs(np.dot(given["j1"], tilted["j1"]))))) < 0.05


def test_solve_fusion_flag_reaches_the_options(capsys, tmp_path):
    # A short rigid trial fits the hinge model: auto keeps the constraint estimate, always combines
    # it with the orientation cross-check, never does not; each as the library does.
    sim = simulate_named("random_3d", seed=2, duration_s=10.0, rest_s=3.0, sensor=SensorModel.typical_mems())
    path = tmp_path / "short.csv"
    write_trial(sim.trial, path)
    trial = read_trial(path)
    for mode in ("auto", "always", "never"):
        out_json = tmp_path / f"estimate_{mode}.json"
        code, _, _ = run(capsys, "solve", str(path), "--json", str(out_json), "--fusion", mode)
        assert code == 0
        content = json.loads(out_json.read_text(encoding="utf-8"))
        assert (content["fusion"] is not None and content["fusion"]["applied"]) == (mode == "always")
        api = identify(trial, EstimationOptions(fusion=mode))
        np.testing.assert_allclose(content["j1"], api.j1, rtol=0, atol=1e-12)
    code, _, err = run(capsys, "solve", str(path), "--fusion", "sometimes")
    assert code == 2 and "--fusion" in err


def test_solve_time_offset_and_saturation_flags_reach_the_options(capsys, tmp_path):
    # IMU 2 three samples late (30 ms): auto finds and removes it, none leaves it, a known offset
    # shifts by it; each as the library does.
    sim = simulate_named("random_3d", seed=0, sensor=SensorModel.typical_mems())
    late = sim.trial.replace(gyr2=np.roll(sim.trial.gyr2, 3, axis=0), acc2=np.roll(sim.trial.acc2, 3, axis=0))
    path = tmp_path / "late.csv"
    write_trial(late, path)
    trial = read_trial(path)
    for flag, option in (("auto", "auto"), ("none", None), ("0.03", 0.03)):
        out_json = tmp_path / f"estimate_{flag}.json"
        code, out, _ = run(capsys, "solve", str(path), "--json", str(out_json), "--time-offset-s", flag)
        assert code == 0
        content = json.loads(out_json.read_text(encoding="utf-8"))
        assert (content["time_offset_s"] is None) == (option is None)
        assert ("Clock offset removed" in out) == (option is not None)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DataWarning)  # the offset, and the bias as the CLI says
            api = identify(trial, EstimationOptions(time_offset_s=option))
        np.testing.assert_allclose(content["j1"], api.j1, rtol=0, atol=1e-12)
    code, _, err = run(capsys, "solve", str(path), "--time-offset-s", "soon")
    assert code == 2 and "--time-offset-s" in err and "auto, none or an offset" in err
    code, _, _ = run(capsys, "solve", str(path), "--json", str(tmp_path / "kept.json"), "--keep-saturated")
    assert code == 0  # (the saturation itself: tests/test_saturation.py)


def write_foreign_csv(source: Path, target: Path) -> dict[str, str]:
    """Rewrite a trial in deg/s, g and ms with other column names; return the column map."""
    trial = read_trial(source)
    names = {ours: f"X_{ours.upper()}" for ours in CSV_COLUMNS}
    columns = [1000.0 * trial.time_s]
    for signal in ("acc1", "gyr1", "acc2", "gyr2"):
        data = getattr(trial, signal)
        data = np.rad2deg(data) if signal.startswith("gyr") else data / GRAVITY_M_S2
        columns.extend(data.T)
    header = ",".join(names[c] for c in CSV_COLUMNS)
    np.savetxt(target, np.column_stack(columns), delimiter=",", header=header, comments="", fmt="%.17g")
    return names


def test_solve_reads_units_from_the_header_and_time_in_microseconds(capsys, trial_csv, tmp_path):
    # A semicolon-separated export with the units in the header (deg/s, g) and the time in us, which
    # only --time-unit us says: the flags default to the header's units.
    trial = read_trial(trial_csv)
    header = ["t"] + [f"{name} [{'deg/s' if name.startswith('gyr') else 'g'}]" for name in CSV_COLUMNS[1:]]
    columns = [1e6 * trial.time_s]
    for name in CSV_COLUMNS[1:]:
        signal, axis = name.split("_")
        values = getattr(trial, signal)[:, "xyz".index(axis)]
        columns.append(np.rad2deg(values) if signal.startswith("gyr") else values / GRAVITY_M_S2)
    export = tmp_path / "export.csv"
    np.savetxt(
        export, np.column_stack(columns), delimiter=";", header=";".join(header), comments="", fmt="%.17g"
    )
    reference = identify(trial)
    out_json = tmp_path / "estimate.json"
    code, _, err = run(capsys, "solve", str(export), "--time-unit", "us", "--json", str(out_json))
    assert code == 0, err
    content = json.loads(out_json.read_text(encoding="utf-8"))
    np.testing.assert_allclose(content["j1"], reference.j1, atol=1e-6)
    code, _, err = run(capsys, "solve", str(export), "--gyr-unit", "rad/s")
    assert code == 2 and "deg/s" in err  # a flag that contradicts the header is an error


def test_solve_column_map_and_units(capsys, trial_csv, tmp_path):
    foreign = tmp_path / "export.csv"
    names = write_foreign_csv(trial_csv, foreign)
    map_file = tmp_path / "columns.json"
    map_file.write_text(json.dumps(names), encoding="utf-8")
    reference = identify(read_trial(trial_csv))
    units = ["--gyr-unit", "deg/s", "--acc-unit", "g", "--time-unit", "ms"]
    for column_map in (json.dumps(names), str(map_file)):
        out_json = tmp_path / "estimate.json"
        argv = ["solve", str(foreign), "--column-map", column_map, *units, "--json", str(out_json)]
        code, _, err = run(capsys, *argv, "--overwrite")
        assert code == 0, err
        content = json.loads(out_json.read_text(encoding="utf-8"))
        np.testing.assert_allclose(content["j1"], reference.j1, atol=1e-6)
        np.testing.assert_allclose(content["j2"], reference.j2, atol=1e-6)


def test_solve_prints_the_column_map_that_reads_a_flipped_gyroscope_axis_back(capsys, tmp_path):
    """The remap found from the accelerometer (estimation.gyro_remap) reaches the command line as the
    flag to pass back; passed back, the trial fits as recorded and the warning goes."""
    import re

    sim = simulate_named("sequential_tilted", seed=0, sensor=SensorModel.typical_mems())
    path = write_trial(sim.trial.replace(gyr2=sim.trial.gyr2 @ np.diag([-1.0, 1.0, 1.0])), tmp_path / "f.csv")
    code, out, err = run(capsys, "solve", str(path))
    assert code == 0
    assert "gyroscope axis x of IMU 2 reads flipped" in err and "(DataWarning)" in err
    (flag,) = set(re.findall(r"--column-map '(\{[^']*\})'", out))
    assert json.loads(flag) == {"gyr2_x": "-gyr2_x"}
    code, out, err = run(capsys, "solve", str(path), "--column-map", flag)
    assert code == 0 and "reads flipped" not in out + err


def test_solve_deg_per_s_data_without_gyr_unit(capsys, trial_csv, tmp_path):
    foreign = tmp_path / "export.csv"
    names = write_foreign_csv(trial_csv, foreign)
    argv = ["solve", str(foreign), "--column-map", json.dumps(names), "--acc-unit", "g", "--time-unit", "ms"]
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert_one_line_error(err, "deg/s", "--gyr-unit deg/s")
    assert "gyr_unit=" not in err


def test_solve_missing_column(capsys, trial_csv, tmp_path):
    lines = trial_csv.read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    keep = [k for k, name in enumerate(header) if name != "gyr2_y"]
    bad = tmp_path / "bad.csv"
    bad.write_text(
        "\n".join(",".join(line.split(",")[k] for k in keep) for line in lines) + "\n", encoding="utf-8"
    )
    code, out, err = run(capsys, "solve", str(bad))
    assert code == 2 and out == ""
    assert_one_line_error(err, "bad.csv", "gyr2_y")


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["solve", "missing.csv"], "No such file or directory: 'missing.csv'"),
        (["solve", "data.txt"], "unsupported file suffix"),
        (["solve", "good.csv", "--column-map", "{not json"], "not valid JSON"),
        (["solve", "good.csv", "--column-map", '["t"]'], "must be a JSON object"),
        (["solve", "good.csv", "--column-map", "nofile.json"], "neither inline JSON"),
        (["solve", "good.csv", "--column-map", '{"gyr9_x": "a"}'], "gyr9_x"),
        (["solve", "good.csv", "--j1-hint", "0", "0", "0"], "--j1-hint must be a non-zero vector"),
        (["solve", "good.npz", "--sampling-rate-hz", "100"], ".csv files only"),
    ],
)
def test_solve_input_errors(capsys, trial_csv, tmp_path, monkeypatch, argv, fragment):
    monkeypatch.chdir(tmp_path)
    Path("good.csv").write_bytes(trial_csv.read_bytes())
    Path("data.txt").write_text("t\n", encoding="utf-8")
    assert main(["simulate", MOTION, "--out", "good.npz", *SHORT]) == 0
    capsys.readouterr()
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert_one_line_error(err, fragment)


def test_solve_not_identifiable_is_an_answer_not_an_error(capsys, tmp_path):
    path = tmp_path / "fixed.csv"
    assert main(["simulate", "fixed", "--out", str(path), *SHORT]) == 0
    code, out, err = run(capsys, "solve", str(path))
    assert code == 0
    assert "NOT identifiable" in out
    assert "hingeaxis: warning: hinge axes not identifiable" in err and "Traceback" not in err


def test_solve_broken_truth_sidecar_is_only_a_warning(capsys, trial_csv, tmp_path):
    path = tmp_path / "trial.csv"
    path.write_bytes(trial_csv.read_bytes())
    truth_path(path).write_text('{"j1": [1, 0]}', encoding="utf-8")
    code, out, err = run(capsys, "solve", str(path))
    assert code == 0
    assert "Identifiability: unique" in out and "Comparison with the truth" not in out
    assert err.startswith("hingeaxis: warning: ignoring the truth sidecar:") and "j1" in err


def test_solve_without_sidecar_prints_no_comparison(capsys, trial_csv, tmp_path):
    path = tmp_path / "trial.csv"
    path.write_bytes(trial_csv.read_bytes())
    code, out, _ = run(capsys, "solve", str(path))
    assert code == 0 and "Comparison with the truth" not in out


def test_solver_error_exits_1(capsys, trial_csv, monkeypatch):
    def failing(trial, options=None):
        raise SolverError("no start gave a finite solution")

    monkeypatch.setattr(cli, "identify", failing)
    code, out, err = run(capsys, "solve", str(trial_csv))
    assert code == 1
    assert_one_line_error(err, "solver failed: no start gave a finite solution")


def test_unconverged_estimate_is_reported_and_exits_1(capsys, trial_csv, tmp_path, monkeypatch):
    def unconverged(trial, options=None):
        estimate = identify(trial, options)
        return dataclasses.replace(estimate, success=False, status="Maximum_Iterations_Exceeded")

    monkeypatch.setattr(cli, "identify", unconverged)
    out_json = tmp_path / "estimate.json"
    code, out, err = run(capsys, "solve", str(trial_csv), "--json", str(out_json))
    assert code == 1
    assert "FAILED" in out
    assert_one_line_error(err, "did not converge", "Maximum_Iterations_Exceeded")
    assert json.loads(out_json.read_text(encoding="utf-8"))["success"] is False


# --------------------------------------------------------------------------------------------------
# report, solve --report


class _Images(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.images: dict[str, str] = {}

    def handle_starttag(self, tag, attrs):
        attributes = dict(attrs)
        if tag == "img":
            self.images[attributes["id"]] = attributes["src"]


def report_images(path: Path) -> dict[str, bytes]:
    parser = _Images()
    parser.feed(path.read_text(encoding="utf-8"))
    prefix = "data:image/png;base64,"
    assert all(src.startswith(prefix) for src in parser.images.values())
    return {name: base64.b64decode(src[len(prefix) :]) for name, src in parser.images.items()}


def test_report_writes_html_and_json_with_the_truth_errors(capsys, trial_csv, tmp_path):
    out = tmp_path / "knee_report"
    code, stdout, err = run(capsys, "report", str(trial_csv), "--out", str(out), "--bootstrap", "8")
    assert code == 0
    assert_only_progress(err, "report")
    assert f"wrote {out / 'report.html'}" in stdout and f"wrote {out / 'report.json'}" in stdout
    api = identify(read_trial(trial_csv))
    words = {"unique": "unique", "up_to_sign": "unique up to the sign pairing", "not_identifiable": "NOT"}
    assert f"Identifiability: {words[api.identifiability]}" in stdout
    assert f"Comparison with the truth in {truth_path(trial_csv)}" in stdout

    content = json.loads((out / "report.json").read_text(encoding="utf-8"))
    np.testing.assert_allclose(content["estimate"]["j1"], api.j1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(content["estimate"]["j2"], api.j2, rtol=0, atol=1e-12)
    assert content["identifiability"]["verdict"] == api.identifiability
    truth = read_truth(trial_csv)
    comparison = compare_with_truth(api.j1, api.j2, truth["j1"], truth["j2"])
    assert content["truth"]["j1_error_deg"] == pytest.approx(comparison.j1_error_deg, abs=1e-12)
    assert content["truth"]["j2_error_deg"] == pytest.approx(comparison.j2_error_deg, abs=1e-12)
    assert content["sensitivity"]["bootstrap"]["n_bootstrap"] == 8
    assert content["report"]["title"] == f"Hinge-axis report: {trial_csv.name}"

    images = report_images(out / "report.html")
    assert list(images) == content["figures"] == ["signals", "information", "landscape", "residuals"]
    assert all(png.startswith(b"\x89PNG\r\n\x1a\n") for png in images.values())
    html_text = (out / "report.html").read_text(encoding="utf-8")
    assert f"{comparison.j1_error_deg:.4g}" in html_text


def test_report_refuses_to_overwrite_without_flag(capsys, trial_csv, tmp_path):
    out = tmp_path / "rep"
    argv = ["report", str(trial_csv), "--out", str(out), "--no-sensitivity", "--no-landscape"]
    assert run(capsys, *argv)[0] == 0
    before = (out / "report.json").read_bytes(), (out / "report.json").stat().st_mtime_ns
    code, stdout, err = run(capsys, *argv)
    assert code == 2 and stdout == ""  # refused before reading or solving anything
    assert_one_line_error(err, "report.html already exists", "--overwrite")
    assert ((out / "report.json").read_bytes(), (out / "report.json").stat().st_mtime_ns) == before
    code, _, err = run(capsys, *argv, "--overwrite", "-q")
    assert code == 0 and err == ""
    assert (out / "report.json").stat().st_mtime_ns > before[1]

    target = tmp_path / "file.txt"
    target.write_text("x", encoding="utf-8")
    code, stdout, err = run(capsys, "report", str(trial_csv), "--out", str(target))
    assert code == 2 and stdout == ""
    assert_one_line_error(err, "--out", "file.txt is a file")


def test_solve_report_writes_the_same_report(capsys, trial_csv, tmp_path):
    out = tmp_path / "rep"
    out_json = tmp_path / "estimate.json"
    argv = ["solve", str(trial_csv), "--json", str(out_json), "--report", str(out), "--no-sensitivity",
            "--grid-deg", "15"]  # fmt: skip
    code, stdout, err = run(capsys, *argv)
    assert code == 0
    assert_only_progress(err, "report")
    assert "Residual RMS" in stdout and f"wrote {out / 'report.html'}" in stdout
    estimate = json.loads(out_json.read_text(encoding="utf-8"))
    content = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert content["estimate"]["j1"] == estimate["j1"] and content["estimate"]["j2"] == estimate["j2"]
    assert content["landscape"]["grid_deg"] == 15.0
    assert content["sensitivity"] is None and content["skipped"] == {"sensitivity": "not requested"}
    assert content["truth"] is not None
    # an existing report stops solve before any work
    code, stdout, err = run(capsys, "solve", str(trial_csv), "--report", str(out))
    assert code == 2 and stdout == ""
    assert_one_line_error(err, "report.html already exists", "--overwrite")


def test_report_on_a_fixed_joint_says_not_identifiable_and_advises(capsys, tmp_path):
    path = tmp_path / "fixed.csv"
    assert main(["simulate", "fixed", "--out", str(path), *SHORT]) == 0
    capsys.readouterr()
    out = tmp_path / "rep"
    code, stdout, err = run(capsys, "report", str(path), "--out", str(out), "--bootstrap", "4")
    assert code == 0
    assert "NOT identifiable" in stdout
    # one warning from the estimate; the bootstrap replicates' warnings are not repeated
    assert err.count("hingeaxis: warning: hinge axes not identifiable") == 1 and "Traceback" not in err
    content = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert content["identifiability"]["verdict"] == "not_identifiable"
    html_text = (out / "report.html").read_text(encoding="utf-8")
    assert "NOT identifiable from this motion" in html_text
    for advice in content["identifiability"]["advice"]:
        assert html.escape(advice) in html_text


def test_report_without_truth_sidecar_shows_no_comparison(capsys, trial_csv, tmp_path):
    path = tmp_path / "trial.csv"
    path.write_bytes(trial_csv.read_bytes())
    out = tmp_path / "rep"
    code, stdout, _ = run(
        capsys, "report", str(path), "--out", str(out), "--no-sensitivity", "--no-landscape"
    )
    assert code == 0 and "Comparison with the truth" not in stdout
    content = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert content["truth"] is None and content["landscape"] is None


def test_report_on_a_trial_shorter_than_a_bootstrap_block_succeeds_with_a_note(capsys, trial_csv, tmp_path):
    """It failed after solving with 'block_s=2.0 s (200 samples) is longer than the trial', a setting
    the command has no flag for."""
    short = tmp_path / "short.csv"
    write_trial(read_trial(trial_csv).segment(300, 325), short)
    out = tmp_path / "rep"
    code, stdout, err = run(capsys, "report", str(short), "--out", str(out), "--no-landscape")
    assert code == 0, err
    assert "error" not in err and "sensitivity analysis without the bootstrap" in err
    assert f"wrote {out / 'report.html'}" in stdout
    content = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert "shorter than one bootstrap block (2 s, 200 samples)" in content["skipped"]["bootstrap"]
    assert content["sensitivity"]["derivatives"] and content["sensitivity"]["bootstrap"] is None


# --------------------------------------------------------------------------------------------------
# demo, logging, subprocess


def test_demo_reports_unique_and_right_sign_pairing(capsys):
    code, out, err = run(capsys, "demo")
    assert code == 0, err
    assert "sequential_tilted" in out
    assert "Identifiability: unique" in out and "verdict: unique" in out
    assert "sign pairing: right" in out
    assert "Demo check passed" in out
    assert "error (sign-agnostic)" in out


def test_demo_failed_check_exits_1(capsys, monkeypatch):
    def up_to_sign(trial, options=None):
        return dataclasses.replace(identify(trial, options), identifiability="up_to_sign")

    monkeypatch.setattr(cli, "identify", up_to_sign)
    code, _, err = run(capsys, "demo", "--seed", "1")
    assert code == 1
    assert_one_line_error(err, "demo check failed", "'up_to_sign'")


def test_verbosity_and_logging_state_is_restored(capsys, trial_csv):
    logger = logging.getLogger("estimation")
    handlers, level = list(logger.handlers), logger.level
    _, _, quiet = run(capsys, "solve", str(trial_csv))
    assert "hingeaxis: info:" not in quiet
    _, _, info = run(capsys, "solve", str(trial_csv), "-v")
    assert "hingeaxis: info: estimation." in info and "hingeaxis: debug:" not in info
    _, _, debug = run(capsys, "-v", "solve", str(trial_csv), "-v")
    assert "hingeaxis: debug: estimation." in debug
    assert logger.handlers == handlers and logger.level == level


def test_subprocess_exit_codes_and_no_traceback(tmp_path, trial_csv):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,acc1_x\n0,1\n", encoding="utf-8")
    result = subprocess.run(
        [sys.executable, "-m", "design.cli", "solve", str(bad)],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert result.returncode == 2
    assert result.stdout == ""
    assert_one_line_error(result.stderr, "bad.csv")

    result = subprocess.run(
        [sys.executable, "-m", "design.cli", "solve", str(trial_csv)],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "Identifiability: unique" in result.stdout


# --------------------------------------------------------------------------------------------------
# helpers


def test_one_line_rewords_library_options_as_flags():
    exc = ValueError("load\nwith gyr_unit='deg/s' or acc_unit='g'; pass check_units=False or overwrite=True")
    assert one_line(exc) == "load with --gyr-unit deg/s or --acc-unit g; pass --no-unit-check or --overwrite"
    assert one_line(FileNotFoundError(2, "No such file or directory", "x.csv")) == (
        "No such file or directory: 'x.csv'"
    )
    assert "Trial.sampling_rate_hz" in one_line(ValueError("Trial.sampling_rate_hz must be > 0"))


def test_parse_column_map_rejects_non_string_values():
    assert parse_column_map(' {"t": "time"}') == {"t": "time"}
    with pytest.raises(HingeAxisError, match="JSON object"):
        parse_column_map('{"t": 1}')


def test_to_strict_json_replaces_non_finite_floats():
    assert to_strict_json({"a": [1.0, float("inf")], "b": {"c": float("nan")}, "d": "x"}) == {
        "a": [1.0, None],
        "b": {"c": None},
        "d": "x",
    }


def test_compare_with_truth_is_sign_agnostic_and_checks_the_pairing():
    j1, j2 = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    same = compare_with_truth(j1, j2, -j1, -j2)
    assert same.j1_error_deg == 0.0 and same.j2_error_deg == 0.0 and same.sign_pairing_matches
    np.testing.assert_array_equal(same.truth_j1, j1)
    mirrored = compare_with_truth(j1, j2, j1, -j2)
    assert mirrored.j2_error_deg == 0.0 and not mirrored.sign_pairing_matches


def test_solve_joint_position_flag_prints_the_centre(tmp_path, capsys):
    from design.cli import main

    trial = tmp_path / "fast.csv"
    assert main(["simulate", "fast", "--out", str(trial), "--duration-s", "12", "--rest-s", "2"]) == 0
    capsys.readouterr()
    assert main(["solve", str(trial), "--joint-position", "--no-crosscheck"]) == 0
    out = capsys.readouterr().out
    assert "Joint centre: o1 =" in out and "mm" in out
