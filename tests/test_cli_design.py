"""The designer's commands (design/cli_design.py): design, simulate --protocol, check.

``design.cli`` wires them in later; here a small argparse parser built like its own (a ``-v`` parent,
subparsers, a ``simulate`` parser with the flags ``simulate_protocol`` reads) calls the handlers, so
the tests do not depend on that wiring. Designs use 2 mountings and a few Monte Carlo trials.
"""

from __future__ import annotations

import argparse
import base64
import html.parser
import json
import time
from pathlib import Path

import pytest

from design import cli_design
from design.cli import main
from design.primitives import Rest, SequentialRotation
from design.protocol import Protocol
from design.simulator import SensorModel, simulate_named
from estimation import read_trial, read_truth, truth_path, write_trial


def build_parser() -> argparse.ArgumentParser:
    verbosity = argparse.ArgumentParser(add_help=False)
    verbosity.add_argument("-v", "--verbose", action="count", default=0, dest="verbose_sub")
    parser = argparse.ArgumentParser(prog="hingeaxis")
    commands = parser.add_subparsers(dest="command")
    cli_design.add_commands(commands, parents=[verbosity])
    sim = commands.add_parser("simulate", parents=[verbosity])
    sim.add_argument("motion", nargs="?")
    sim.add_argument("--list", action="store_true")
    sim.add_argument("--out", type=Path)
    sim.add_argument("--seed", type=int, default=0)
    sim.add_argument("--duration-s", type=float)
    sim.add_argument("--rest-s", type=float)
    sim.add_argument("--noise-free", action="store_true")
    sim.add_argument("--overwrite", action="store_true")
    cli_design.add_simulate_protocol_argument(sim)
    sim.set_defaults(run=cli_design.simulate_protocol)
    return parser


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    args = build_parser().parse_args(list(argv))
    code = args.run(args)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def assert_one_line_error(err: str, *fragments: str) -> None:
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("hingeaxis: error: "), err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, err)


class _Tags(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.sources: list[str] = []
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        values = dict(attrs)
        if tag in ("img", "script") and values.get("src"):
            self.sources.append(values["src"] or "")
        if tag == "link" and values.get("href"):
            self.links.append(values["href"] or "")


DESIGN = ["design", "--mountings", "2", "--evaluate-trials", "4"]
NAMES = ["--segment-names", "upper arm", "forearm", "--joint-name", "elbow"]


@pytest.fixture(scope="module")
def designed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One design run shared by the tests that read its files."""
    out = tmp_path_factory.mktemp("design") / "elbow"
    args = build_parser().parse_args([*DESIGN, *NAMES, "--out", str(out)])
    assert args.run(args) == cli_design.EXIT_OK
    return out


def test_design_writes_every_file(designed: Path) -> None:
    for name in cli_design.DESIGN_FILES:
        assert (designed / name).is_file(), name
    protocol = Protocol.from_json((designed / "protocol.json").read_text(encoding="utf-8"))
    assert protocol.names.joint == "elbow" and protocol.names.segment1 == "upper arm"
    assert protocol.duration_s < 60.0
    markdown = (designed / "instructions.md").read_text(encoding="utf-8")
    assert "## Instructions" in markdown and "forearm" in markdown
    evaluation = json.loads((designed / "evaluation.json").read_text(encoding="utf-8"))
    assert evaluation["n_trials"] == 4 and evaluation["target_met"] is True
    design = json.loads((designed / "design.json").read_text(encoding="utf-8"))
    assert design["feasible"] is True and design["candidates"]


def test_design_html_is_self_contained(designed: Path) -> None:
    text = (designed / "protocol.html").read_text(encoding="utf-8")
    tags = _Tags()
    tags.feed(text)
    assert tags.links == []
    assert len(tags.sources) == 1 and tags.sources[0].startswith("data:image/png;base64,")
    png = base64.b64decode(tags.sources[0].split(",", 1)[1])
    assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 10_000
    for fragment in ("Instructions", "Expected signals", "Predicted accuracy", "Monte Carlo evaluation",
                     "Candidates tried", "elbow", "95th percentile"):  # fmt: skip
        assert fragment in text, fragment
    assert "http://" not in text and "https://" not in text


def test_design_prints_the_answer(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, out, err = run(capsys, *DESIGN, "--out", str(tmp_path / "d"))
    assert code == 0 and err == ""
    for fragment in ("predicted to meet the target", "Monte Carlo evaluation", "wrote ", "protocol.html"):
        assert fragment in out, fragment
    assert out.strip().splitlines()[-1].startswith("Result: the protocol (")
    assert "meets the target of 1 deg: predicted, and confirmed by the Monte Carlo check" in out


def test_design_refuses_to_overwrite(capsys: pytest.CaptureFixture[str], designed: Path) -> None:
    code, _, err = run(capsys, *DESIGN, "--out", str(designed))
    assert code == cli_design.EXIT_USAGE
    assert_one_line_error(err, "already exists", "--overwrite")


def test_design_out_must_be_a_directory(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    target = tmp_path / "file.txt"
    target.write_text("x")
    code, _, err = run(capsys, *DESIGN, "--out", str(target))
    assert code == cli_design.EXIT_USAGE
    assert_one_line_error(err, "is a file")


def test_infeasible_design_exits_3_with_the_best_achievable(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out_dir = tmp_path / "tight"
    code, out, err = run(
        capsys, "design", "--target-deg", "0.001", "--mountings", "1", "--max-duration-s", "12",
        "--evaluate-trials", "0", "--out", str(out_dir),
    )  # fmt: skip
    assert code == cli_design.DESIGN_NOT_MET
    assert err == ""  # not meeting the target is an answer on stdout, not an error
    assert "predicted NOT to meet the target" in out and "cannot be met within the limits" in out
    last = out.strip().splitlines()[-1]
    assert last.startswith("Result: the target of 0.001 deg is NOT met") and "best achievable" in last
    assert (out_dir / "protocol.json").is_file() and not (out_dir / "evaluation.json").exists()


def test_design_for_skin_mounts(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out_dir = tmp_path / "skin"
    code, out, err = run(
        capsys, "design", "--mount", "skin", "--target-deg", "0.2", "--mountings", "1",
        "--max-duration-s", "15", "--evaluate-trials", "0", "--out", str(out_dir),
    )  # fmt: skip
    assert code == cli_design.DESIGN_NOT_MET
    assert "skin mounts" in out and "the axis wander of the mounts does not average out" in out
    design = json.loads((out_dir / "design.json").read_text(encoding="utf-8"))
    assert [m["name"] for m in design["settings"]["mounts"]] == ["skin", "skin"]
    assert "axis-wander standard deviation" in (out_dir / "protocol.html").read_text(encoding="utf-8")
    with pytest.raises(SystemExit) as excinfo:
        build_parser().parse_args(["design", "--mount", "velcro", "--out", str(tmp_path / "x")])
    assert excinfo.value.code == 2 and "velcro" in capsys.readouterr().err


def test_bad_option_values_are_parser_errors(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (["design", "--out", "x", "--quantile", "2"], ["design", "--out", "x", "--target-deg", "-1"],
                 ["design"]):  # fmt: skip
        with pytest.raises(SystemExit) as excinfo:
            build_parser().parse_args(argv)
        assert excinfo.value.code == 2
    capsys.readouterr()


def test_simulate_protocol_writes_trial_and_truth(
    capsys: pytest.CaptureFixture[str], designed: Path, tmp_path: Path
) -> None:
    trial_file = tmp_path / "rec.npz"
    code, out, err = run(capsys, "simulate", "--protocol", str(designed / "protocol.json"), "--seed", "5",
                         "--out", str(trial_file))  # fmt: skip
    assert code == 0 and err == ""
    assert "protocol 'designed'" in out and "typical MEMS" in out
    trial = read_trial(trial_file)
    truth = read_truth(truth_path(trial_file))
    assert truth["seed"] == 5 and truth["motion_parameters"]["protocol"]["name"] == "designed"
    assert trial.duration_s == pytest.approx(truth["duration_s"] + 2 * truth["rest_s"], abs=0.02)
    # the same seed gives the same recording
    again = tmp_path / "again.npz"
    run(capsys, "simulate", "--protocol", str(designed / "protocol.json"), "--seed", "5", "--out", str(again))
    assert (read_trial(again).gyr1 == trial.gyr1).all()


def test_simulate_protocol_takes_the_mount(
    capsys: pytest.CaptureFixture[str], designed: Path, tmp_path: Path
) -> None:
    """--mount and --approximate-hinge reach the simulation (they were ignored with --protocol)."""
    trial_file = tmp_path / "skin.npz"
    code = main(["simulate", "--protocol", str(designed / "protocol.json"), "--seed", "5",
                 "--mount", "skin", "--approximate-hinge", "--out", str(trial_file)])  # fmt: skip
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    assert "skin mounts" in out and "approximate" in out
    truth = read_truth(truth_path(trial_file))
    assert truth["mount1"]["model"]["name"] == "skin" and truth["mount2"]["model"]["name"] == "skin"
    assert truth["joint"] is not None


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["sequential_tilted"], "takes no MOTION"),
        (["--duration-s", "10"], "takes no --duration-s"),
        ([], "needs --out"),
    ],
)
def test_simulate_protocol_usage_errors(
    capsys: pytest.CaptureFixture[str], designed: Path, tmp_path: Path, extra: list[str], fragment: str
) -> None:
    argv = ["simulate", "--protocol", str(designed / "protocol.json"), *extra]
    if fragment != "needs --out":
        argv += ["--out", str(tmp_path / "t.csv")]
    code, _, err = run(capsys, *argv)
    assert code == cli_design.EXIT_USAGE
    assert_one_line_error(err, fragment)


def test_simulate_protocol_file_errors(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    missing = str(tmp_path / "none.json")
    code, _, err = run(capsys, "simulate", "--protocol", missing, "--out", str(tmp_path / "t.csv"))
    assert code == 2
    assert_one_line_error(err, "No such file", "none.json")
    broken = tmp_path / "broken.json"
    broken.write_text('{"primitives": [{"type": "Jump"}]}')
    code, _, err = run(capsys, "simulate", "--protocol", str(broken), "--out", str(tmp_path / "t.csv"))
    assert code == 2
    assert_one_line_error(err, "broken.json", "unknown type 'Jump'")
    code, _, err = run(capsys, "simulate", "--protocol", str(broken), "--out", str(tmp_path / "t.txt"))
    assert_one_line_error(err, "suffix")


def test_simulate_protocol_refuses_an_absurd_length_before_simulating(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """A protocol with ``Rest(1e9)`` had no size cap: it ended in numpy's MemoryError."""
    protocol_file = tmp_path / "long.json"
    protocol_file.write_text(Protocol((Rest(1e9), SequentialRotation(repetitions=1))).to_json())
    out = tmp_path / "t.csv"
    start = time.perf_counter()
    code, stdout, err = run(capsys, "simulate", "--protocol", str(protocol_file), "--out", str(out))
    assert time.perf_counter() - start < 5.0
    assert code == cli_design.EXIT_USAGE and stdout == ""
    assert_one_line_error(err, "that recording would be 2.78e+05 h long", "samples at 100 Hz",
                          "at most 5000000 samples", f"shorten the steps of {protocol_file}")  # fmt: skip
    assert not out.exists() and not truth_path(out).exists()


def test_check_sufficient_recording_exits_0(
    capsys: pytest.CaptureFixture[str], designed: Path, tmp_path: Path
) -> None:
    trial_file = tmp_path / "rec.csv"
    protocol = str(designed / "protocol.json")
    run(capsys, "simulate", "--protocol", protocol, "--seed", "2", "--out", str(trial_file))
    report = tmp_path / "check.json"
    code, out, err = run(capsys, "check", str(trial_file), "--protocol", str(designed / "protocol.json"),
                         "--target-deg", "1", "--json", str(report))  # fmt: skip
    assert code == 0, out + err
    assert "SUFFICIENT" in out and "contains what protocol 'designed'" in out
    data = json.loads(report.read_text(encoding="utf-8"))
    assert data["sufficient"] is True and data["protocol_followed"] is True


def test_check_fixed_joint_exits_3_and_names_the_primitive(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    trial_file = tmp_path / "fixed.csv"
    write_trial(simulate_named("fixed", seed=1, sensor=SensorModel.typical_mems()).trial, trial_file)
    code, out, _ = run(capsys, "check", str(trial_file))
    assert code == cli_design.CHECK_INSUFFICIENT
    assert "NOT sufficient" in out and "SequentialRotation" in out and "instruction: Move only" in out


def test_check_input_errors(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = run(capsys, "check", str(tmp_path / "missing.csv"))
    assert code == 2
    assert_one_line_error(err, "No such file", "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    code, _, err = run(capsys, "check", str(bad))
    assert code == 2 and "Traceback" not in err and err.startswith("hingeaxis: error: ")


def test_an_unconfirmed_soft_mount_design_says_to_mount_more_rigidly(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """On skin the axis wander sets a floor: more rounds or mountings would not help, firmer mounts would."""
    code, out, err = run(
        capsys, "design", "--mount", "skin", "--target-deg", "1.5", "--mountings", "1",
        "--max-duration-s", "15", "--evaluate-trials", "6", "--confirm-rounds", "1",
        "--out", str(tmp_path / "skin"),
    )  # fmt: skip
    assert code == cli_design.DESIGN_NOT_MET and "error" not in err
    last = out.strip().splitlines()[-1]
    assert "the Monte Carlo check does not confirm it" in last
    assert "mount the IMUs more rigidly" in last and "--confirm-rounds" not in last
