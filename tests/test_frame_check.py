"""A left-handed IMU frame is recognised from its kinematics and fused as its mirror image."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

import estimation.crosscheck as crosscheck_module
from design import SensorModel, simulate_named
from design.joints import ApproximateHinge
from estimation import EstimationOptions, HingeAxisProblem, identify
from estimation.crosscheck import orientation_crosscheck
from estimation.exceptions import DataWarning, ExcitationWarning, HingeAxisWarning
from estimation.formats import read_trial, write_trial
from estimation.frame_check import (
    EXCHANGED_GYROSCOPES,
    MIN_MAP_CONDITION,
    MIN_TILT_RATE_RAD_S,
    _imu_means,
    _kinematics,
    frame_agreement,
    frame_map,
    fusion_inputs,
    mismatch_reasons,
    shared_fusion_inputs,
    swapped_gyroscopes,
    trial_frame_agreements,
    trial_frame_maps,
)
from estimation.geometry import axis_angle_deg
from estimation.hinge_quality_check import hinge_quality
from estimation.prepared import prepare_trial
from estimation.problem import _frame_suspected
from estimation.sensor_orientations import shared_fusion

FLIP_Y = np.diag([1.0, -1.0, 1.0])


@pytest.fixture(scope="module")
def sim():
    return simulate_named("sequential_tilted", seed=3, sensor=SensorModel.typical_mems())


@pytest.fixture(scope="module")
def rich():
    return simulate_named("random_3d", seed=1, sensor=SensorModel.typical_mems())


def _left_handed(trial):
    """IMU 2's y axis flipped on both sensors: a left-handed frame (vectors v become FLIP_Y v)."""
    return trial.replace(gyr2=trial.gyr2 @ FLIP_Y, acc2=trial.acc2 @ FLIP_Y)


def test_the_specific_force_turns_with_the_rates_in_a_right_handed_frame_and_against_them_mirrored(sim):
    trial = sim.trial
    for gyr, acc in ((trial.gyr1, trial.acc1), (trial.gyr2, trial.acc2)):
        right = frame_agreement(gyr, acc, trial.sampling_rate_hz)
        left = frame_agreement(gyr @ FLIP_Y, acc @ FLIP_Y, trial.sampling_rate_hz)
        assert right.agreement == pytest.approx(1.0, abs=0.15)
        # The reflection turns f x w into -(f x w) exactly, so the coefficient changes sign exactly.
        assert left.agreement == pytest.approx(-right.agreement, rel=1e-9)
        assert left.tilt_rate_rad_s == pytest.approx(right.tilt_rate_rad_s, rel=1e-9)
        assert not right.left_handed and left.left_handed


def test_motion_about_the_vertical_alone_does_not_decide():
    horizontal = simulate_named("horizontal_plane_sequential", seed=0, sensor=SensorModel.typical_mems())
    trial = horizontal.trial
    check = frame_agreement(trial.gyr1 @ FLIP_Y, trial.acc1 @ FLIP_Y, trial.sampling_rate_hz)
    assert check.tilt_rate_rad_s < MIN_TILT_RATE_RAD_S and not check.left_handed


def test_right_handed_trials_are_fused_as_they_are(sim):
    (only,) = fusion_inputs(sim.trial)
    assert only.trial is sim.trial and only.axis_maps == (None, None) and only.note == ""
    left = _left_handed(sim.trial)
    mirror, negated, recorded = fusion_inputs(left)
    assert mirror.axis_maps[0] is None and mirror.axis_maps[1] is not None and "IMU 2" in mirror.note
    np.testing.assert_array_equal(negated.trial.gyr2, -left.gyr2)
    assert negated.axis_maps == (None, None) and "other way round" in negated.note
    # the third reading: the agreement misled by the motion's linear accelerations
    assert recorded.trial is left and recorded.rate_maps == (None, None) and recorded.note == ""
    for variant in (mirror, negated):
        right = variant.trial
        assert frame_agreement(right.gyr2, right.acc2, right.sampling_rate_hz).agreement > 0.5


def test_the_candidate_copies_are_made_once_per_trial_in_a_block_of_shared_fusion(sim, monkeypatch):
    """Inside ``shared_fusion`` the cross-check, the hinge quality and the band check's second fit
    get the same copies, so the fusions and hinge fits keyed by the copies' identity are shared. A
    solve of a left-handed skin-mounted trial whose band check runs fits each copy's relative
    orientation once and makes the other pairing's fit and the jackknife for the best copy only
    (before: all three, nine times in all, as each call made new copies)."""
    left = _left_handed(sim.trial)
    with shared_fusion():
        first = shared_fusion_inputs(left)
        assert shared_fusion_inputs(left) is first and len(first) == 3
    assert shared_fusion_inputs(left) is not first  # outside a block: made anew
    calls = {"_fitted_hinge": [], "_relative_fit": []}
    for name, seen in calls.items():
        original = getattr(crosscheck_module, name)
        monkeypatch.setattr(
            crosscheck_module,
            name,
            lambda trial, *args, _seen=seen, _original=original: (
                _seen.append(id(trial)) or _original(trial, *args)
            ),
        )
    skin = simulate_named(
        "random_3d", seed=0, mount="skin", duration_s=20.0, sensor=SensorModel.typical_mems()
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        estimate = HingeAxisProblem().solve(_left_handed(skin.trial))
    assert estimate.band_check is not None  # the trial was fitted twice
    assert len(calls["_fitted_hinge"]) == len(set(calls["_fitted_hinge"])) == 3
    assert len(calls["_relative_fit"]) == 1 and calls["_relative_fit"][0] in calls["_fitted_hinge"]
    assert estimate.crosscheck.available and "mirror image" in estimate.crosscheck.frame_note


def test_the_crosscheck_of_a_left_handed_imu_is_that_of_its_right_handed_original(rich):
    sim = rich
    truth = sim.truth
    original = orientation_crosscheck(sim.trial, truth.j1, truth.j2)
    left = orientation_crosscheck(_left_handed(sim.trial), truth.j1, FLIP_Y @ truth.j2)
    # Fused in a left-handed frame the orientation was wrong (axis wander of about 27 deg on the real
    # recordings); as a mirror image it is the original's in a frame turned by 180 deg about x.
    assert (
        left.available and left.agrees and "a left-handed frame, fused as its mirror image" in left.frame_note
    )
    assert left.residual_rms_deg == pytest.approx(original.residual_rms_deg, abs=0.02)
    assert axis_angle_deg(left.j2, FLIP_Y @ original.j2) < 0.05
    assert axis_angle_deg(left.j1, original.j1) < 0.05
    np.testing.assert_allclose(left.jackknife_j2, original.jackknife_j2 @ FLIP_Y, atol=2e-3)
    assert "left-handed" in left.summary()
    quality = hinge_quality(_left_handed(sim.trial), truth.j1, FLIP_Y @ truth.j2)
    reference = hinge_quality(sim.trial, truth.j1, truth.j2)
    assert quality.verdict == reference.verdict
    assert quality.alignment_rms_deg == pytest.approx(reference.alignment_rms_deg, abs=0.02)


def test_the_estimate_says_so_and_keeps_its_axes(rich):
    sim = rich
    options = EstimationOptions(crosscheck=True)
    original = identify(sim.trial, options)
    left = identify(_left_handed(sim.trial), options)
    assert left.identifiability == original.identifiability == "unique"
    assert axis_angle_deg(left.j2, FLIP_Y @ original.j2) < 1e-4
    assert axis_angle_deg(left.j1, original.j1) < 1e-4
    assert any("left-handed" in reason for reason in left.reasons)
    assert not any("left-handed" in reason for reason in original.reasons)


def test_the_frame_map_of_one_right_handed_frame_is_the_identity(rich):
    trial = rich.trial
    mapped = frame_map(trial.gyr2, trial.acc2, trial.sampling_rate_hz)
    assert mapped.condition > MIN_MAP_CONDITION
    np.testing.assert_allclose(mapped.matrix, np.eye(3), atol=0.25)  # the fit's error: up to 0.17 here
    np.testing.assert_array_equal(mapped.permutation, np.eye(3))
    assert not mapped.mismatched and mapped.gyroscope_axes() == "[x, y, z]"
    # Both sensors reflected (a left-handed frame) turn f x w round: -I, not a mismatch.
    left = frame_map(trial.gyr2 @ FLIP_Y, trial.acc2 @ FLIP_Y, trial.sampling_rate_hz)
    np.testing.assert_array_equal(left.permutation, -np.eye(3))
    assert not left.mismatched


@pytest.mark.parametrize(
    ("remap", "words"),
    [(FLIP_Y, "[x, -y, z]"), (np.eye(3)[[1, 0, 2]], "[y, x, z]"), (np.eye(3)[[2, 0, 1]], "[z, x, y]")],
)
def test_gyroscope_axes_that_disagree_with_the_accelerometers_are_named(rich, remap, words):
    trial = rich.trial
    mapped = frame_map(trial.gyr2 @ remap.T, trial.acc2, trial.sampling_rate_hz)
    assert mapped.mismatched and mapped.gyroscope_axes() == words
    np.testing.assert_allclose(mapped.matrix, remap.T, atol=0.25)  # M maps the stored rates back


@pytest.mark.parametrize(
    ("remap", "fix"),
    [
        (FLIP_Y, {"gyr2_y": "-gyr2_y"}),
        (np.eye(3)[[1, 0, 2]], {"gyr2_x": "gyr2_y", "gyr2_y": "gyr2_x"}),
        (np.diag([1.0, -1.0, 1.0])[[2, 0, 1]], {"gyr2_x": "gyr2_y", "gyr2_y": "-gyr2_z", "gyr2_z": "gyr2_x"}),
    ],
)
def test_the_corrective_column_map_reads_the_gyroscope_back_in_the_accelerometers_axes(
    rich, tmp_path, remap, fix
):
    """Closed loop: the map the reason gives, applied to the file, restores the simulated rates."""
    trial = rich.trial
    stored = trial.replace(gyr2=trial.gyr2 @ remap.T)
    mapped = frame_map(stored.gyr2, stored.acc2, stored.sampling_rate_hz)
    assert mapped.corrective_column_map(2) == fix
    path = write_trial(stored, tmp_path / "remapped.csv")
    read = read_trial(path, column_map=fix)
    np.testing.assert_array_equal(read.gyr2, trial.gyr2)
    np.testing.assert_array_equal(read.gyr1, trial.gyr1)
    assert frame_map(read.gyr2, read.acc2, read.sampling_rate_hz).corrective_column_map(2) == {}


def test_the_reasons_give_the_column_map_that_fixes_the_file(rich, tmp_path):
    trial = rich.trial
    flipped = trial.replace(gyr2=trial.gyr2 @ FLIP_Y)
    (reason,) = mismatch_reasons(flipped)
    assert "column_map={'gyr2_y': '-gyr2_y'}" in reason
    (reason,) = mismatch_reasons(_exchanged(trial))
    assert f"column_map={EXCHANGED_GYROSCOPES!r}" in reason
    path = write_trial(_exchanged(trial), tmp_path / "exchanged.csv")
    read = read_trial(path, column_map=EXCHANGED_GYROSCOPES)
    np.testing.assert_array_equal(read.gyr1, trial.gyr1)
    np.testing.assert_array_equal(read.gyr2, trial.gyr2)
    assert mismatch_reasons(read) == ()


def test_rotation_about_one_axis_at_a_time_does_not_determine_the_map():
    sequential = simulate_named("sequential_tilted", seed=0, sensor=SensorModel.typical_mems()).trial
    mapped = frame_map(sequential.gyr2 @ FLIP_Y, sequential.acc2, sequential.sampling_rate_hz)
    assert mapped.condition < MIN_MAP_CONDITION and mapped.permutation is None and not mapped.mismatched


def test_the_estimate_names_gyroscope_axes_that_disagree(rich):
    flipped = rich.trial.replace(gyr2=rich.trial.gyr2 @ FLIP_Y)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExcitationWarning)  # the axes are not identifiable from it either
        with pytest.warns(
            DataWarning, match=r"as if the gyroscope's x, y, z were the accelerometer's \[x, -y, z\]"
        ):
            estimate = identify(flipped)
    assert "[x, -y, z]" in estimate.reasons[1]
    assert not any("disagree:" in reason for reason in identify(rich.trial).reasons)


def test_a_gyroscope_that_counts_rotation_the_other_way_round_is_fused_with_its_rates_negated(rich):
    """Its specific force turns against its rates like a left-handed frame's, but its mirror image does
    not fit a hinge with the other IMU (16.5 deg of hinge residual here, 14-27 deg on the development
    recordings)."""
    truth = rich.truth
    original = orientation_crosscheck(rich.trial, truth.j1, truth.j2)
    check = orientation_crosscheck(rich.trial.replace(gyr2=-rich.trial.gyr2), truth.j1, truth.j2)
    assert "counts rotation the other way round, so the sensor fusion took" in check.frame_note
    assert check.agrees
    assert check.residual_rms_deg == pytest.approx(original.residual_rms_deg, abs=0.02)
    assert axis_angle_deg(check.j2, original.j2) < 0.05


def test_a_motion_that_fits_a_hinge_either_way_says_both(sim):
    """One segment rotating at a time: both readings leave 0.05 deg of hinge residual."""
    truth = sim.truth
    check = orientation_crosscheck(_left_handed(sim.trial), truth.j1, FLIP_Y @ truth.j2)
    assert "cannot tell which" in check.frame_note and check.agrees


def test_the_trial_level_checks_are_those_of_each_imu(rich):
    trial = rich.trial
    rate = trial.sampling_rate_hz
    for imu, (agreement, mapped) in enumerate(
        zip(trial_frame_agreements(trial), trial_frame_maps(trial), strict=True)
    ):
        gyr, acc = (trial.gyr1, trial.acc1) if imu == 0 else (trial.gyr2, trial.acc2)
        # One matrix product over the stacked samples against per-IMU sums of strided slices: rounding.
        assert agreement.agreement == pytest.approx(frame_agreement(gyr, acc, rate).agreement, rel=1e-9)
        np.testing.assert_allclose(mapped.matrix, frame_map(gyr, acc, rate).matrix, rtol=0, atol=1e-9)


def _exchanged(trial):
    """The gyroscope columns of the two IMUs exchanged (a column map that mixes the IMUs)."""
    return trial.replace(gyr1=trial.gyr2, gyr2=trial.gyr1)


@pytest.mark.parametrize("mount", ["rigid", "foam"])
def test_gyroscope_columns_exchanged_between_the_imus_are_recognised(rich, sim, mount):
    """Each accelerometer turns with its own IMU's rates (agreement about 1), the other's by -0.2..0.4."""
    for trial in (
        (rich.trial, sim.trial)
        if mount == "rigid"
        else (simulate_named("random_3d", seed=1, sensor=SensorModel.typical_mems(), mount=mount).trial,)
    ):
        assert not swapped_gyroscopes(trial).swapped
        found = swapped_gyroscopes(_exchanged(trial))
        assert found.swapped
        assert min(found.crossed) > 0.9 and max(found.own) < 0.5


def test_the_estimate_names_gyroscope_columns_exchanged_between_the_imus(rich):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExcitationWarning)
        with pytest.warns(DataWarning, match="gyroscope columns look exchanged between the IMUs"):
            estimate = identify(_exchanged(rich.trial))
    assert "exchanged" in estimate.reasons[1] and "column_map" in estimate.reasons[1]
    # Only that: each IMU's frame map would describe the other IMU's rates.
    assert not any("disagree:" in reason for reason in estimate.reasons)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        assert not any("exchanged" in reason for reason in identify(rich.trial).reasons)


def test_a_flip_that_fits_the_gyroscope_residuals_is_named_with_and_without_the_hinge_quality():
    """A reflected axis fits the gyroscope residuals as well as the right one: the fit looks fine
    (reduced chi-square about 0.9, verdict ``unique``). The hinge-quality check finds the relative
    rotation not hinge-like; without it (the library's default) the screen of the prepared samples
    calls for the frame check. Before the screen the default path said nothing."""
    trial = simulate_named("random_3d", seed=3, duration_s=20.0, sensor=SensorModel.typical_mems()).trial
    flipped = trial.replace(gyr2=trial.gyr2 @ FLIP_Y)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExcitationWarning)
        with pytest.warns(DataWarning, match=r"accelerometer's \[x, -y, z\]"):
            without = identify(flipped)
        with pytest.warns(DataWarning, match=r"accelerometer's \[x, -y, z\]"):
            estimate = identify(flipped, EstimationOptions(crosscheck=True))
    assert without.evidence.reduced_chi_square < 1.1 and without.identifiability == "unique"
    assert any("column_map={'gyr2_y': '-gyr2_y'}" in reason for reason in without.reasons)
    assert estimate.hinge_quality.verdict == "not_hinge"
    assert any("column_map={'gyr2_y': '-gyr2_y'}" in reason for reason in estimate.reasons)


def test_a_gyroscope_axis_that_disagrees_on_one_axis_motion_is_named_without_its_map():
    """One segment turning at a time does not determine the frame map, but its specific force turns
    with the exchanged rates by only +0.41 (one frame: +0.9 to +1.1). The estimate was 88 deg off,
    `unique`, 14 stds, with nothing said; now a reason says the axes do not belong together."""
    sim = simulate_named("sequential_tilted", seed=2, sensor=SensorModel.typical_mems())
    exchanged = sim.trial.replace(gyr2=sim.trial.gyr2 @ np.eye(3)[[1, 0, 2]])
    mapped = trial_frame_maps(exchanged)[1]
    agreement = trial_frame_agreements(exchanged)[1]
    assert mapped.permutation is None and agreement.turns_apart
    assert agreement.agreement == pytest.approx(0.41, abs=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        estimate = identify(exchanged)
    assert any("axes of IMU 2 do not seem to belong together" in reason for reason in estimate.reasons)


@pytest.mark.parametrize(
    ("name", "joint", "why"),
    [
        ("sequential_tilted", None, "one frame: agreement about +1"),
        ("horizontal_plane_sequential", None, "one frame"),
        ("horizontal_plane_sequential", "knee", "gravity turns below 0.15 rad/s, by lever arms"),
        ("fast", None, "fast: the specific force's norm varies by 0.1 g"),
    ],
)
def test_one_frame_does_not_turn_apart(name, joint, why):
    knee = ApproximateHinge(axial_deg_per_rad=10.0, abduction_deg_per_rad=1.0) if joint else None
    for seed in range(3):
        trial = simulate_named(name, seed=seed, sensor=SensorModel.typical_mems(), joint=knee).trial
        assert not any(found.turns_apart for found in trial_frame_agreements(trial)), why


def _screened(trial):
    """:func:`mismatch_suspected` of a trial's prepared samples, as the solve screens them."""
    data = prepare_trial(trial, EstimationOptions())
    return _frame_suspected(data)[0]


@pytest.mark.parametrize(
    ("seed", "remap", "words"),
    [
        (3, FLIP_Y, "[x, -y, z]"),
        (9, np.diag([-1.0, 1.0, 1.0]), "[-x, y, z]"),
        (7, np.eye(3)[[2, 1, 0]], "[z, y, x]"),
    ],
)
def test_the_default_path_names_gyroscope_axes_that_fit_the_residuals(seed, remap, words):
    """20 s of ``random_3d`` on rigid mounts: with a flipped or exchanged gyroscope axis the fit looks
    fine (reduced chi-square 0.81-0.88, verdict ``unique``), and the default path used to return the
    axes with no word said. The screen of the prepared samples now calls for the frame check, which
    names the axes; the column map it gives reads the simulated rates back."""
    trial = simulate_named("random_3d", seed=seed, duration_s=20.0, sensor=SensorModel.typical_mems()).trial
    stored = trial.replace(gyr2=trial.gyr2 @ remap.T)
    assert _screened(stored)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExcitationWarning)
        with pytest.warns(DataWarning, match=re.escape(f"accelerometer's {words}")):
            estimate = identify(stored)
    assert estimate.evidence.reduced_chi_square < 1.1 and estimate.identifiability == "unique"
    (reason,) = (r for r in estimate.reasons if "disagree:" in r)
    fix = trial_frame_maps(stored)[1].corrective_column_map(2)
    assert f"column_map={fix!r}" in reason
    for target, source in fix.items():  # the file's column `source` read as `target` gives the truth
        column = stored.gyr2[:, "xyz".index(source[-1])]
        read = -column if source.startswith("-") else column
        np.testing.assert_array_equal(read, trial.gyr2[:, "xyz".index(target[-1])])


def test_the_default_path_names_gyroscope_columns_exchanged_between_the_imus():
    """Motion in the horizontal plane on rigid mounts: the exchanged columns fit the residuals
    (reduced chi-square 0.52, verdict ``unique``), unnamed before the screen. Gravity does not turn
    in either frame, but each IMU's rates say it should (0.48 rad/s): neither IMU's axes belong
    together."""
    trial = simulate_named("horizontal_plane_sequential", seed=0, sensor=SensorModel.typical_mems()).trial
    exchanged = _exchanged(trial)
    assert _screened(exchanged)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExcitationWarning)
        with pytest.warns(DataWarning, match="do not seem to belong together"):
            estimate = identify(exchanged)
    assert estimate.evidence.reduced_chi_square < 1.1 and estimate.identifiability == "unique"
    for imu in (1, 2):
        assert any(f"axes of IMU {imu} do not seem to belong together" in r for r in estimate.reasons)


@pytest.mark.parametrize("mount", ["rigid", "foam", "skin"])
def test_the_screen_opens_wherever_the_frame_check_names_a_gyroscope_error(mount):
    """One gyroscope error in IMU 2 (a flip, an exchange, a cycle, the IMUs' columns exchanged) on
    the paper's tilting motions and ``random_3d``: wherever the full check names it, the screen of
    the prepared samples calls for it (with margin: on the 400 of 567 simulated errors the full
    check names, the screen's statistics lie at least 0.04 inside its thresholds)."""
    errors = (FLIP_Y, np.eye(3)[[1, 0, 2]], np.eye(3)[[2, 0, 1]])
    named = 0
    for name in ("sequential_tilted", "static_poses", "random_3d"):
        trial = simulate_named(name, seed=1, sensor=SensorModel.typical_mems(), mount=mount).trial
        for stored in (*(trial.replace(gyr2=trial.gyr2 @ e.T) for e in errors), _exchanged(trial)):
            if mismatch_reasons(stored):
                named += 1
                assert _screened(stored), name
    assert named >= 10


@pytest.mark.parametrize(
    ("name", "mount", "joint"),
    [
        ("sequential_tilted", "rigid", None),
        ("random_3d", "foam", None),
        ("static_poses", "skin", None),
        ("vertical_plane", "rigid", None),
        ("horizontal_plane_sequential", "foam", None),
        ("fast", "rigid", None),
        ("random_3d", "rigid", "knee"),
    ],
)
def test_a_trial_as_recorded_gets_no_mismatch(name, mount, joint):
    """The screen stays shut on trials as recorded (rigid, foam, skin, knee-like) and the default
    solve names no mismatch (the DataWarning would fail the test: warnings are errors here)."""
    knee = ApproximateHinge(axial_deg_per_rad=10.0, abduction_deg_per_rad=1.0) if joint else None
    for seed in range(2):
        trial = simulate_named(
            name, seed=seed, sensor=SensorModel.typical_mems(), mount=mount, joint=knee
        ).trial
        assert not _screened(trial) and mismatch_reasons(trial) == ()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HingeAxisWarning)
            warnings.simplefilter("error", DataWarning)
            estimate = identify(trial)
        words = ("axes of IMU", "columns look exchanged")
        assert not any(word in reason for word in words for reason in estimate.reasons)


def test_the_frame_map_is_the_least_squares_fit_of_its_regression(rich):
    """The normal equations of the fit against a NumPy least-squares solve of the regression itself,
    on the smoothed signals (a right frame, a flipped axis, a rank-deficient motion)."""
    sequential = simulate_named("sequential_tilted", seed=0, sensor=SensorModel.typical_mems()).trial
    for trial in (rich.trial, rich.trial.replace(gyr2=rich.trial.gyr2 @ FLIP_Y), sequential):
        means, rate = _imu_means(trial.gyr2, trial.acc2, trial.sampling_rate_hz)
        (w,), (f,), (change,) = _kinematics(means, rate)
        skew = np.zeros((f.shape[1], 3, 3))
        skew[:, 0, 1], skew[:, 0, 2] = -f[2], f[1]
        skew[:, 1, 0], skew[:, 1, 2] = f[2], -f[0]
        skew[:, 2, 0], skew[:, 2, 1] = -f[1], f[0]
        design = np.einsum("nij,nk->nijk", skew, w.T).reshape(-1, 9)
        solution, _, _, singular = np.linalg.lstsq(design, change.T.reshape(-1), rcond=None)
        mapped = frame_map(trial.gyr2, trial.acc2, trial.sampling_rate_hz)
        assert mapped.condition == pytest.approx(singular[-1] / singular[0], rel=1e-6, abs=1e-9)
        if mapped.condition > MIN_MAP_CONDITION:
            np.testing.assert_allclose(mapped.matrix, solution.reshape(3, 3), rtol=0, atol=1e-9)
        # The agreement is the fit of the one regressor f x w.
        turning = np.cross(f.T, w.T)
        reference = np.sum(change.T * turning) / np.sum(turning * turning)
        found = frame_agreement(trial.gyr2, trial.acc2, trial.sampling_rate_hz)
        assert found.agreement == pytest.approx(reference, rel=1e-9)
        tilt = np.sqrt(np.mean(np.sum(turning * turning, axis=1) / np.sum(f * f, axis=0)))
        assert found.tilt_rate_rad_s == pytest.approx(tilt, rel=1e-9)


def test_one_flipped_axis_that_looks_like_a_mirror_image_is_named():
    """Motion about one axis at a time with IMU 2's y gyroscope axis flipped: its specific force turns
    against its rates (-0.94) as for a mirror image, which the estimator accepts, and the fit came out
    `unique`, 67 deg off at a std of 0.03 deg, with no word. Negating each axis back in turn, one fit
    leaves 0.025 of the accelerometer residual (the others 0.6-0.8): it is named with the map that
    reads it back, which restores the axes."""
    sim = simulate_named("sequential_tilted", seed=0, sensor=SensorModel.typical_mems())
    flipped = sim.trial.replace(gyr2=sim.trial.gyr2 @ FLIP_Y)
    with pytest.warns(DataWarning, match="gyroscope axis y of IMU 2 reads flipped"):
        estimate = identify(flipped)
    (reason,) = [r for r in estimate.reasons if "reads flipped" in r]
    assert "column_map={'gyr2_y': '-gyr2_y'}" in reason
    assert axis_angle_deg(estimate.j2, sim.truth.j2) > 30.0  # the estimate itself is of the data as given
    fixed = identify(flipped.replace(gyr2=flipped.gyr2 @ FLIP_Y))
    assert not any("reads flipped" in r for r in fixed.reasons)
    assert axis_angle_deg(fixed.j2, sim.truth.j2) < 3.0 * fixed.j2_std_deg


@pytest.mark.parametrize("name", ["sequential_tilted", "random_3d"])
def test_a_mirror_image_or_rates_counted_the_other_way_round_are_not_named_flipped(name):
    """Both fit a hinge as recorded, so no single axis negated fits better."""
    sim = simulate_named(name, seed=0, sensor=SensorModel.typical_mems())
    for variant in (_left_handed(sim.trial), sim.trial.replace(gyr2=-sim.trial.gyr2)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HingeAxisWarning)
            estimate = identify(variant)
        assert not any("reads flipped" in r for r in estimate.reasons)
