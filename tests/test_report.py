"""The analysis report (analysis/report.py, report_html.py, report_plots.py).

One short simulated trial (random_3d, 10 s of motion, 2 s rest) is reported once per module with a
small bootstrap; the HTML is parsed with the standard library and every number in its tables is traced
back to report.json, whose numbers are compared with the API. Figures are drawn headless (Agg).
"""

from __future__ import annotations

import base64
import html.parser
import json
import logging
import math
import re
from pathlib import Path

import matplotlib
import numpy as np
import pytest

from analysis.fisher import fisher_information
from analysis.identifiability_findings import identifiability
from analysis.landscape import error_landscape
from analysis.report import (
    FIGURE_IDS,
    HTML_NAME,
    JSON_NAME,
    build_report,
    report_residuals,
    truth_errors,
    write_report,
)
from analysis.report_html import lookup
from analysis.report_plots import (
    REPORT_RC,
    figure_png,
    plot_acc_residual,
    plot_gyro_residual,
    plot_information,
    plot_rest_phases,
    plot_signal,
    report_style,
    rest_runs,
)
from design.simulator import SensorModel, simulate_named
from estimation import DataWarning, EstimationOptions, ExcitationWarning, HingeAxisError, HingeAxisProblem
from estimation.geometry import axis_angle_deg
from estimation.preprocessing import detect_rest

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
N_BOOTSTRAP = 8


class _ReportParser(html.parser.HTMLParser):
    """Collects the <img> tags and the table cells that carry a data-key."""

    def __init__(self) -> None:
        super().__init__()
        self.images: list[dict[str, str]] = []
        self.cells: list[tuple[str, str]] = []
        self.tags: set[str] = set()
        self._key: str | None = None
        self._text: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.add(tag)
        attributes = dict(attrs)
        if tag == "img":
            self.images.append(attributes)
        if tag == "td" and "data-key" in attributes:
            self._key, self._text = attributes["data-key"], []

    def handle_data(self, data):
        if self._key is not None:
            self._text.append(data)

    def handle_endtag(self, tag):
        if tag == "td" and self._key is not None:
            self.cells.append((self._key, "".join(self._text)))
            self._key = None


def parse(path: Path) -> _ReportParser:
    parser = _ReportParser()
    parser.feed(path.read_text(encoding="utf-8"))
    return parser


def shown_numbers(text: str) -> list[tuple[float, float] | None]:
    """The numbers of a cell (``1.23``, ``[1, 2, 3]``, ``5.9e+05``) with half a unit of their last digit."""
    out: list[tuple[float, float] | None] = []
    for token in text.strip("[]").split(", "):
        if token == "n/a":
            out.append(None)
            continue
        mantissa, _, exponent = token.partition("e")
        decimals = len(mantissa.partition(".")[2])
        out.append((float(token), 0.5 * 10.0 ** (int(exponent or 0) - decimals)))
    return out


@pytest.fixture(scope="module")
def simulation():
    return simulate_named("random_3d", seed=3, duration_s=10.0, rest_s=2.0, sensor=SensorModel.typical_mems())


@pytest.fixture(scope="module")
def solved(simulation):
    problem = HingeAxisProblem()
    return problem, problem.solve(simulation.trial)


@pytest.fixture(scope="module")
def written(tmp_path_factory, simulation, solved):
    problem, estimate = solved
    out = tmp_path_factory.mktemp("report") / "knee"
    paths = write_report(
        simulation.trial, out, estimate=estimate, problem=problem, truth=simulation.truth.to_dict(),
        n_bootstrap=N_BOOTSTRAP, n_jobs=1, save_figures=True,
    )  # fmt: skip
    return paths, json.loads(paths.json.read_text(encoding="utf-8")), parse(paths.html)


# --------------------------------------------------------------------------------------------------
# the files


def test_html_is_self_contained_and_embeds_every_figure_as_png(written):
    paths, content, page = written
    assert paths.html == paths.out_dir / HTML_NAME and paths.json == paths.out_dir / JSON_NAME
    ids = [img.get("id") for img in page.images]
    assert ids == list(FIGURE_IDS) == content["figures"]
    for img in page.images:
        prefix = "data:image/png;base64,"
        assert img["src"].startswith(prefix), img["id"]
        png = base64.b64decode(img["src"][len(prefix) :], validate=True)
        assert png.startswith(PNG_SIGNATURE)
        width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
        assert width >= 600 and height >= 300, (img["id"], width, height)
        assert img.get("alt")
    text = paths.html.read_text(encoding="utf-8")
    assert not {"script", "link", "iframe"} & page.tags
    assert not re.search(r"(src|href)=\"(https?:|//)", text) and "@import" not in text and "url(" not in text
    # save_figures writes the same PNGs next to the report
    assert [p.name for p in paths.figures] == [f"report_{name}.png" for name in FIGURE_IDS]
    for path, img in zip(paths.figures, page.images, strict=True):
        assert base64.b64encode(path.read_bytes()).decode() == img["src"].split(",", 1)[1]


def test_json_numbers_match_the_api(written, simulation, solved):
    _, content, _ = written
    problem, estimate = solved
    trial = simulation.trial
    assert content["report"]["format"] == "hingeaxis-report"
    np.testing.assert_allclose(content["estimate"]["j1"], estimate.j1, rtol=0, atol=1e-15)
    np.testing.assert_allclose(content["estimate"]["j2"], estimate.j2, rtol=0, atol=1e-15)
    assert set(content["estimate"]) == set(estimate.to_dict())

    verdict = identifiability(trial, estimate, problem=problem)
    assert content["identifiability"]["verdict"] == verdict.verdict == estimate.identifiability
    assert [f["code"] for f in content["identifiability"]["findings"]] == [f.code for f in verdict.findings]

    fisher = fisher_information(trial, estimate.j1, estimate.j2, problem=problem)
    assert fisher.crlb_deg is not None
    np.testing.assert_allclose(content["fisher"]["crlb_deg"], fisher.crlb_deg, rtol=1e-12)
    np.testing.assert_allclose(content["fisher"]["eigenvalues"], fisher.eigenvalues, rtol=1e-12)
    assert content["fisher"]["least_informed_in_words"] == fisher.least_informed_in_words()

    truth = simulation.truth
    assert content["truth"]["j1_error_deg"] == pytest.approx(axis_angle_deg(estimate.j1, truth.j1), abs=1e-12)
    assert content["truth"]["j2_error_deg"] == pytest.approx(axis_angle_deg(estimate.j2, truth.j2), abs=1e-12)
    assert content["truth"]["j1_error_deg"] < 2.0 and content["truth"]["sign_pairing_matches"] is True

    land = content["landscape"]
    assert land["grid_deg"] == 10.0 and land["true_j2"] is not None
    assert land["truth_offset_deg"] <= 2 * land["grid_deg"]

    boot = content["sensitivity"]["bootstrap"]
    assert boot["n_bootstrap"] == N_BOOTSTRAP and boot["seed"] == 0 and boot["n_jobs"] == 1

    assert content["trial"]["n_samples"] == trial.n_samples
    assert content["trial"]["rest_s"] == pytest.approx(detect_rest(trial).sum() / trial.sampling_rate_hz)
    assert content["skipped"] == {}


def test_every_number_in_the_html_tables_comes_from_the_json(written):
    _, content, page = written
    assert len(page.cells) > 80
    keys = {key for key, _ in page.cells}
    needed = {
        "estimate/j1", "estimate/j2", "fisher/crlb_deg", "fisher/eigenvalues/0", "truth/j1_error_deg",
        "identifiability/findings/0/ok", "landscape/verdict_hint", "sensitivity/bootstrap/j1_rms_deg",
        "identifiability/content/acc_rank", "residuals/gyro_rms_rad_s", "estimate/identifiability",
    }  # fmt: skip
    assert needed - keys == {"estimate/identifiability"}  # the verdict is in a heading, not a cell
    for key, text in page.cells:
        value = lookup(content, key)
        if isinstance(value, bool):
            assert text in ("ok", "!!", "yes", "no"), (key, text)
            assert (text in ("ok", "yes")) == value, (key, text)
        elif isinstance(value, str):
            assert text == value, key
        elif value is None or isinstance(value, (int, float, list)):
            values = value if isinstance(value, list) else [value]
            shown = shown_numbers(text)
            assert len(shown) == len(values), (key, text)
            for number, exact in zip(shown, values, strict=True):
                if exact is None:
                    assert number is None, (key, text)
                else:
                    assert number is not None, (key, text)
                    assert abs(number[0] - exact) <= 1.0001 * number[1], (key, text, exact)


def test_verdict_reasons_and_findings_appear_in_words(written, solved):
    paths, content, _ = written
    _, estimate = solved
    text = paths.html.read_text(encoding="utf-8")
    assert f'class="verdict v-{estimate.identifiability}"' in text
    for reason in estimate.reasons:
        assert html.escape(reason) in text
    for finding in content["identifiability"]["findings"]:
        assert html.escape(finding["message"]) in text


# --------------------------------------------------------------------------------------------------
# the numbers behind the figures


def test_residuals_use_the_estimators_bias_correction(simulation, solved):
    problem, estimate = solved
    residuals = report_residuals(simulation.trial, estimate, problem)
    assert estimate.gyr1_bias_rad_s is not None  # the trial has rest phases: the bias was removed
    assert math.sqrt(np.mean(residuals.gyro_rad_s**2)) == pytest.approx(estimate.gyr_rms_rad_s, rel=1e-9)
    assert math.sqrt(np.mean(residuals.acc_m_s2**2)) == pytest.approx(estimate.acc_rms_m_s2, rel=1e-9)
    offset = problem.evaluate(simulation.trial, estimate.j1, estimate.j2).acc_offset_m_s2
    assert residuals.acc_offset_m_s2 == pytest.approx(offset, abs=1e-12)
    # without the bias correction the gyroscope residual is larger
    raw = np.linalg.norm(np.cross(simulation.trial.gyr1, estimate.j1), axis=1) - np.linalg.norm(
        np.cross(simulation.trial.gyr2, estimate.j2), axis=1
    )
    assert np.sqrt(np.mean(raw**2)) > 1.5 * estimate.gyr_rms_rad_s


def test_truth_errors_match_the_sign_and_reject_bad_input(solved):
    _, estimate = solved
    errors = truth_errors(estimate, {"j1": -estimate.j1, "j2": -estimate.j2})
    assert errors.j1_error_deg == pytest.approx(0.0, abs=1e-6) and errors.sign_pairing_matches
    np.testing.assert_allclose(errors.truth_j1, estimate.j1, atol=1e-12)
    mirrored = truth_errors(estimate, {"j1": estimate.j1, "j2": -estimate.j2})
    assert not mirrored.sign_pairing_matches
    for bad in ({"j1": [1, 0, 0]}, {"j1": [1, 0], "j2": [0, 0, 1]}, {"j1": [0, 0, 0], "j2": [0, 0, 1]}):
        with pytest.raises(HingeAxisError, match="j1|j2"):
            truth_errors(estimate, bad)


@pytest.mark.parametrize(
    ("truth", "message"),
    [
        # a dict was called "not a mapping with 'j1' and 'j2'; got dict"
        ({"j1": [1, 0]},
         "truth has no 'j2': it needs 'j1' and 'j2', the unit axes in the frames of IMU 1 and IMU 2; "
         "got keys ['j1']"),
        ({"axis": [0, 0, 1]}, "truth has no 'j1' and no 'j2'"),
        ([[1, 0, 0], [0, 0, 1]],
         "truth must be a mapping with 'j1' and 'j2' (e.g. from estimation.read_truth); got list"),
        ({"j1": [1, 0], "j2": [0, 0, 1]},
         "truth['j1'] must be 3 numbers, shape (3,); got shape (2,): [1, 0]"),
        ({"j1": [1, 0, 0], "j2": [[0, 0, 1]]}, "truth['j2'] must be 3 numbers, shape (3,); got shape (1, 3)"),
        ({"j1": [1, 0, float("nan")], "j2": [0, 0, 1]}, "truth['j1'] must be 3 finite numbers"),
        # a norm of 2 was accepted silently, though estimation.read_truth checks the unit norm
        ({"j1": [2, 0, 0], "j2": [0, 0, 1]}, "truth['j1'] must be a unit vector (as estimation.read_truth "
         "requires); its norm is 2: divide it by its norm"),
        ({"j1": [1, 0, 0], "j2": [0, 0, 0]}, "truth['j2'] must be a unit vector"),
    ],
)  # fmt: skip
def test_truth_errors_say_which_key_is_wrong_and_how(solved, truth, message):
    _, estimate = solved
    with pytest.raises(HingeAxisError) as excinfo:
        truth_errors(estimate, truth)
    assert message in str(excinfo.value)


def test_truth_errors_accept_what_read_truth_accepts(solved):
    _, estimate = solved
    nearly_unit = np.array([0.6, 0.8, 0.0]) * (1.0 + 5e-7)
    errors = truth_errors(estimate, {"j1": nearly_unit, "j2": (0.0, 0.0, 1.0)})
    np.testing.assert_allclose(np.linalg.norm(errors.truth_j1), 1.0, atol=1e-15)


# --------------------------------------------------------------------------------------------------
# options, protection, the not-identifiable case


def test_never_overwrites_without_the_flag(written, simulation, solved):
    paths, _, _ = written
    problem, estimate = solved
    before = (paths.html.read_bytes(), paths.json.read_bytes())
    with pytest.raises(FileExistsError, match=r"report\.html already exists; pass overwrite=True"):
        write_report(simulation.trial, paths.out_dir, estimate=estimate, problem=problem)
    assert (paths.html.read_bytes(), paths.json.read_bytes()) == before
    paths.html.unlink()  # one of the two files is enough to refuse
    with pytest.raises(FileExistsError, match=r"report\.json already exists"):
        write_report(simulation.trial, paths.out_dir, estimate=estimate, problem=problem)
    assert not paths.html.exists()


def test_overwrite_and_skipped_parts(tmp_path, simulation, solved):
    problem, estimate = solved
    kwargs = {"estimate": estimate, "problem": problem, "landscape": False, "sensitivity": False}
    write_report(simulation.trial, tmp_path, **kwargs)
    paths = write_report(simulation.trial, tmp_path, overwrite=True, **kwargs)
    content = json.loads(paths.json.read_text(encoding="utf-8"))
    assert content["landscape"] is None and content["sensitivity"] is None and content["truth"] is None
    assert content["skipped"] == {"landscape": "not requested", "sensitivity": "not requested"}
    assert content["figures"] == [name for name in FIGURE_IDS if name != "landscape"]
    page = parse(paths.html)
    assert [img["id"] for img in page.images] == content["figures"]
    assert paths.html.read_text(encoding="utf-8").count("Skipped: not requested.") == 2
    assert paths.figures == ()


def test_a_trial_shorter_than_a_bootstrap_block_gets_the_derivatives_and_a_note(tmp_path, simulation):
    """A 50-sample trial: the report used to fail after solving ('block_s=2.0 s ... is longer than the
    trial'), naming a setting the report has no way to change. (25 samples, used before, are
    ``not_identifiable`` since the unit-rise probe follows curved valleys: 60 deg off, std 13.6 deg.)"""
    short = simulation.trial.segment(300, 350)
    problem = HingeAxisProblem()
    with pytest.warns(DataWarning, match="no rest phase"):
        estimate = problem.solve(short)
    paths = write_report(short, tmp_path, estimate=estimate, problem=problem, landscape=False, n_bootstrap=5)
    content = json.loads(paths.json.read_text(encoding="utf-8"))
    note = (
        "the trial (50 samples, 0.49 s) is shorter than one bootstrap block (2 s, 200 samples); "
        "the derivatives are computed without the bootstrap"
    )
    assert content["skipped"] == {"landscape": "not requested", "bootstrap": note}
    assert content["sensitivity"]["bootstrap"] is None and len(content["sensitivity"]["derivatives"]) == 13
    text = paths.html.read_text(encoding="utf-8")
    assert f'<h3>Block bootstrap</h3><p class="skipped">Skipped: {note}.</p>' in text
    assert "Derivatives (implicit function theorem" in text


def test_build_report_holds_the_pieces_without_writing(tmp_path, simulation, solved, monkeypatch):
    problem, estimate = solved
    monkeypatch.chdir(tmp_path)
    report = build_report(
        simulation.trial, estimate=estimate, problem=problem, truth=simulation.truth.to_dict(),
        landscape=False, sensitivity=False, title="knee",
    )  # fmt: skip
    assert list(tmp_path.iterdir()) == []
    assert report.figure_ids == ("signals", "information", "residuals")
    assert report.estimate is estimate and report.landscape is None and report.truth is not None
    content = report.to_dict()
    json.dumps(content, allow_nan=False)
    assert content["report"]["title"] == "knee" and content["figures"] == list(report.figure_ids)
    page = _ReportParser()
    page.feed(report.to_html())
    assert [img["id"] for img in page.images] == list(report.figure_ids)
    text = report.summary()
    assert text.startswith("knee\nHinge axis estimate") and "vs truth: j1" in text
    assert "skipped landscape: not requested" in text


def test_saved_figures_are_protected_too(tmp_path, simulation, solved):
    problem, estimate = solved
    kwargs = {"estimate": estimate, "problem": problem, "landscape": False, "sensitivity": False}
    paths = write_report(simulation.trial, tmp_path, save_figures=True, **kwargs)
    paths.html.unlink()
    paths.json.unlink()
    with pytest.raises(FileExistsError, match=r"report_signals\.png already exists; pass overwrite=True"):
        write_report(simulation.trial, tmp_path, save_figures=True, **kwargs)
    assert write_report(simulation.trial, tmp_path, **kwargs).figures == ()  # not saving: no conflict


def test_out_dir_must_not_be_a_file(tmp_path, simulation, solved):
    problem, estimate = solved
    target = tmp_path / "file.txt"
    target.write_text("x", encoding="utf-8")
    with pytest.raises(NotADirectoryError, match="not a directory"):
        write_report(simulation.trial, target, estimate=estimate, problem=problem)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"trial": "knee.csv"}, "trial must be an estimation.Trial"),
        ({"estimate": "x"}, "estimate must be an AxisEstimate"),
        ({"problem": object()}, "problem must be a HingeAxisProblem"),
        ({"landscape": "yes"}, "landscape must be True or False"),
        ({"sensitivity": 1}, "sensitivity must be True or False"),
        ({"n_bootstrap": 0}, "n_bootstrap must be a positive integer"),
    ],
)
def test_arguments_are_validated(simulation, kwargs, fragment):
    arguments = {"trial": simulation.trial, **kwargs}
    with pytest.raises(HingeAxisError, match=fragment):
        build_report(arguments.pop("trial"), **arguments)


def test_fixed_motion_reports_not_identifiable_with_advice(tmp_path, caplog):
    sim = simulate_named("fixed", seed=1, duration_s=10.0, rest_s=2.0, sensor=SensorModel.typical_mems())
    # The estimate is not identifiable, and so the sensitivity has no derivatives: both warn.
    with caplog.at_level(logging.INFO, logger="analysis"), pytest.warns(ExcitationWarning) as record:
        paths = write_report(sim.trial, tmp_path, truth=sim.truth.to_dict(), n_bootstrap=4)
    assert any(r.name == "analysis.report" and r.getMessage().startswith("report:") for r in caplog.records)
    content = json.loads(paths.json.read_text(encoding="utf-8"))
    assert (
        content["estimate"]["identifiability"] == content["identifiability"]["verdict"] == "not_identifiable"
    )
    assert content["estimate"]["j1_std_deg"] is None
    assert content["landscape"]["verdict_hint"] == "flat"
    advice = content["identifiability"]["advice"]
    assert advice and any("bend and stretch" in a for a in advice)
    text = paths.html.read_text(encoding="utf-8")
    assert 'class="verdict v-not_identifiable"' in text and "NOT identifiable from this motion" in text
    assert "<h3>What to do</h3><ul>" in text
    for line in advice:
        assert html.escape(line) in text
    page = parse(paths.html)
    marks = [
        cell
        for key, cell in page.cells
        if key.startswith("identifiability/findings/") and key.endswith("/ok")
    ]
    assert "!!" in marks
    assert "these errors say nothing about the method" in text
    # the bootstrap's per-replicate warnings are summarised, not repeated
    messages = [str(w.message) for w in record]
    assert sum(m.startswith("hinge axes not identifiable") for m in messages) == 1, messages


# --------------------------------------------------------------------------------------------------
# plotting, headless


def test_plot_functions_draw_headless_and_return_their_artists(simulation, solved):
    problem, estimate = solved
    trial = simulation.trial
    backend, rc_before = matplotlib.get_backend(), dict(matplotlib.rcParams)
    rest = detect_rest(trial)
    time_s = trial.time_s - trial.time_s[0]
    residuals = report_residuals(trial, estimate, problem)
    fisher = fisher_information(trial, estimate.j1, estimate.j2, problem=problem)
    with report_style():
        assert matplotlib.rcParams["font.size"] == REPORT_RC["font.size"]
        spans = plot_rest_phases(time_s, rest)
        assert len(spans) == len(rest_runs(rest)) == 2
        lines = plot_signal(time_s, trial.gyr1, ylabel="angular rate (rad/s)", rest_mask=rest)
        assert len(lines) == 5 and lines[0].axes.get_ylabel() == "angular rate (rad/s)"
        gyro = plot_gyro_residual(time_s, residuals.gyro_rad_s)
        assert "RMS" in gyro[0].get_label() and gyro[0].axes.get_xlabel() == "time (s)"
        acc = plot_acc_residual(time_s, residuals.acc_m_s2, offset_m_s2=0.1, rest_mask=rest)
        assert [a.get_label() for a in acc[:2]] == [acc[0].get_label(), "estimated offset 0.1 m/s$^2$"]
        info = plot_information(fisher, rest_mask=rest, time_s=time_s)
        assert len(info[0].patches) == len(fisher.window_share)
        shares = np.array([p.get_height() for p in info[0].patches])
        np.testing.assert_allclose(shares, 100.0 * fisher.window_share)
        assert info[1].get_ydata()[-1] == pytest.approx(100.0)
        png = figure_png(info[0].patches[0].axes.figure)
    assert png.startswith(PNG_SIGNATURE)
    assert matplotlib.get_backend() == backend
    assert dict(matplotlib.rcParams) == rc_before


def test_plot_functions_draw_into_a_given_axes():
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    time_s = np.arange(10) / 10.0
    artists = plot_signal(time_s, np.ones((10, 3)), ax, ylabel="specific force (m/s$^2$)", title="IMU 1")
    assert all(a.axes is ax for a in artists) and ax.get_title() == "IMU 1"
    assert rest_runs(np.array([0, 1, 1, 0, 1], dtype=bool)) == [(1, 3), (4, 5)]
    assert rest_runs(np.zeros(4, dtype=bool)) == []


def test_landscape_of_the_report_is_that_of_the_bias_corrected_trial(written, simulation, solved):
    _, content, _ = written
    _, estimate = solved
    trial = simulation.trial
    debiased = trial.replace(
        gyr1=trial.gyr1 - estimate.gyr1_bias_rad_s, gyr2=trial.gyr2 - estimate.gyr2_bias_rad_s
    )
    land = error_landscape(debiased, j1=simulation.truth.j1, j2=simulation.truth.j2)
    assert content["landscape"]["verdict_hint"] == land.verdict_hint
    np.testing.assert_allclose(content["landscape"]["e_min"], land.e_min, rtol=1e-12)


def test_residuals_follow_the_estimators_decimation_on_a_long_trial():
    """After its low-pass the estimator keeps every k-th sample; the fitted residuals follow it."""
    from analysis.report_plots import residuals_figure

    sim = simulate_named("sequential_tilted", seed=1, sensor=SensorModel.typical_mems())
    trial = sim.trial
    problem = HingeAxisProblem()
    estimate = problem.solve(trial)
    residuals = report_residuals(trial, estimate, problem)
    n_fitted = residuals.fitted_time_s.size
    assert n_fitted == residuals.gyro_rad_s.size == residuals.acc_m_s2.size == estimate.n_samples_used
    assert n_fitted < trial.n_samples // 2 and residuals.gyro_raw_rad_s.size == trial.n_samples
    step = round(trial.n_samples / n_fitted)
    np.testing.assert_allclose(residuals.fitted_time_s, residuals.time_s[::step])
    assert math.sqrt(np.mean(residuals.gyro_rad_s**2)) == pytest.approx(estimate.gyr_rms_rad_s, rel=1e-9)
    assert math.sqrt(np.mean(residuals.acc_m_s2**2)) == pytest.approx(estimate.acc_rms_m_s2, rel=1e-9)
    assert residuals.to_dict()["lowpass_hz"] == estimate.lowpass_hz is not None
    with report_style():
        figure = residuals_figure(
            residuals.fitted_time_s, residuals.gyro_rad_s, residuals.acc_m_s2, raw_time_s=residuals.time_s,
            gyro_raw_rad_s=residuals.gyro_raw_rad_s, acc_raw_m_s2=residuals.acc_raw_m_s2,
            rest_mask=detect_rest(trial), lowpass_hz=residuals.lowpass_hz,
        )  # fmt: skip
        assert figure_png(figure).startswith(PNG_SIGNATURE)
    top = figure.axes[0]
    assert top.get_xlim() == (0.0, pytest.approx(trial.duration_s))


def test_joint_position_and_fusion_tables_show_the_estimates_values():
    """The joint-position verdict and the fusion with the cross-check appear with the estimate's values."""
    sim = simulate_named("fast", seed=2, sensor=SensorModel.typical_mems(), mount="foam")
    problem = HingeAxisProblem(EstimationOptions(joint_position=True, fusion="always", crosscheck=True))
    estimate = problem.solve(sim.trial)
    assert estimate.joint_position is not None and estimate.fusion is not None
    report = build_report(sim.trial, estimate=estimate, problem=problem, landscape=False, sensitivity=False)
    page = _ReportParser()
    page.feed(report.to_html())
    cells = dict(page.cells)
    position = estimate.joint_position
    assert cells["estimate/joint_position/verdict"] == position.verdict
    assert cells["estimate/joint_position/information/message"] == position.information.message
    assert cells["estimate/fusion/message"] == estimate.fusion.message
    assert cells["estimate/fusion/applied"] == ("ok" if estimate.fusion.applied else "!!")


def test_the_report_shows_the_axis_wander_of_soft_mounts():
    sim = simulate_named("sequential_tilted", seed=1, sensor=SensorModel.typical_mems(), mount="skin")
    report = build_report(sim.trial, landscape=False, sensitivity=False)
    wander = report.estimate.axis_wander_deg
    assert wander is not None
    page = _ReportParser()
    page.feed(report.to_html())
    cells = dict(page.cells)
    assert float(cells["estimate/axis_wander_deg"]) == pytest.approx(wander, rel=1e-2)  # as printed
    assert report.to_dict()["estimate"]["axis_wander_deg"] == wander


def test_a_drifting_gyroscope_bias_is_removed_as_the_estimator_removed_it():
    """The report's unfiltered residuals use the interpolated bias, and its overview shows the drift."""
    sim = simulate_named("random_3d", seed=3, sensor=SensorModel.typical_mems())
    trial = sim.trial
    ramp = ((trial.time_s - trial.time_s[0]) / (trial.time_s[-1] - trial.time_s[0]))[:, None]
    drifting = trial.replace(gyr1=trial.gyr1 + ramp * np.array([0.008, -0.01, 0.006]))
    steady = build_report(trial, landscape=False, sensitivity=False)
    drifted = build_report(drifting, landscape=False, sensitivity=False)
    assert drifted.estimate.gyr_bias_change_rad_s is not None
    rms = [float(np.sqrt(np.mean(r.residuals.gyro_raw_rad_s**2))) for r in (steady, drifted)]
    # The constant pooled bias would leave up to 0.005 rad/s of drift in the residual of 0.006 rad/s.
    assert rms[1] == pytest.approx(rms[0], rel=0.02)
    page = drifted.to_html()
    assert re.search(r'data-key="estimate/gyr_bias_change_rad_s">\[0\.00', page)
    assert 'data-key="estimate/gyr_bias_change_rad_s">n/a' in steady.to_html()
