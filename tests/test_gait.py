"""The ``gait`` motion: level walking with turns, and what the estimator makes of it."""

from __future__ import annotations

import numpy as np
import pytest

from design.gait import gait
from design.joints import ApproximateHinge
from design.motions import make_motion
from design.simulator import SensorModel, simulate_named
from estimation import UNIQUE, UP_TO_SIGN, ImuRecording, OptionsError, find_clock_offset, identify
from estimation.geometry import axis_angle_deg


@pytest.fixture(scope="module")
def walk():
    motion = make_motion("gait", seed=0)
    t = np.arange(0.0, motion.total_duration_s, 0.005)
    return motion, t, motion.evaluate(t)


def test_the_walker_stands_upright_with_the_knee_axis_lateral_and_horizontal(walk):
    motion, t, state = walk
    thigh = state.R1[0] @ np.array([-1.0, 0.0, 0.0])  # the thigh points from the knee along -x
    np.testing.assert_allclose(thigh, [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(state.R1[0] @ motion.joint_axis, [0.0, 1.0, 0.0], atol=1e-12)
    assert np.degrees(state.alpha[0]) == pytest.approx(3.0, abs=1e-9)


def test_the_knee_and_the_hip_move_through_the_ranges_of_level_walking(walk):
    """Knee 0-65 deg (60 deg in swing, as the normative curve), the thigh within 40 deg of the vertical
    (30 deg flexion, 10 deg extension, a few degrees of deviation and ab/adduction)."""
    motion, t, state = walk
    walking = (t > motion.rest_s + 2.0) & (t < motion.rest_s + motion.duration_s - 2.0)
    knee = np.degrees(state.alpha[walking])
    assert knee.min() >= 0.0 and 50.0 < knee.max() < 65.0
    thigh = state.R1[walking] @ np.array([-1.0, 0.0, 0.0])
    tilt = np.degrees(np.arccos(np.clip(thigh[:, 2], -1.0, 1.0)))
    assert 25.0 < tilt.max() < 40.0


def test_the_knee_bends_once_per_stride_and_no_two_strides_are_alike(walk):
    motion, t, state = walk
    walking = (t > motion.rest_s + 2.0) & (t < motion.rest_s + motion.duration_s - 2.0)
    knee = state.alpha[walking] - state.alpha[walking].mean()
    spectrum = np.abs(np.fft.rfft(knee * np.hanning(knee.size)))
    frequencies = np.fft.rfftfreq(knee.size, 0.005)
    peak = frequencies[np.argmax(spectrum)]
    assert peak == pytest.approx(motion.parameters["stride_hz"], abs=1.0 / (knee.size * 0.005))
    # one stride later the knee is not where it was: the slow deviations (up to 4 deg) make walking
    # aperiodic, which lets the clock-offset search tell strides apart
    stride = int(round(motion.parameters["stride_period_s"] / 0.005))
    later = np.degrees(np.abs(state.alpha[walking][stride:] - state.alpha[walking][:-stride]))
    assert later.max() > 1.0


def test_the_walker_turns_at_the_end_of_each_walkway(walk):
    """Every 8 s the heading turns by 180 deg: the knee axis points to the other side in the world."""
    motion, t, state = walk
    assert motion.parameters["turns"] == 4
    lateral = (state.R1 @ motion.joint_axis)[:, 1]
    for k in range(5):  # the middle of each walkway, between the turns
        middle = motion.rest_s + 4.0 + 10.0 * k - 2.0 * k
        on = np.abs(t - middle) < 1.0
        assert np.sign(lateral[on].mean()) == (-1.0) ** k
        assert abs(lateral[on].mean()) > 0.9


def test_gait_options_are_checked():
    with pytest.raises(OptionsError, match="stride_hz must be at most 2"):
        gait(stride_hz=2.5)
    with pytest.raises(OptionsError, match="turn_s=8 must be shorter than walkway_s=8"):
        gait(walkway_s=8.0, turn_s=8.0)
    with pytest.raises(OptionsError, match="duration_s must be at least 6 s"):
        gait(duration_s=5.0)
    with pytest.raises(OptionsError, match="stride_hz must be a positive number"):
        gait(stride_hz=True)


def test_on_rigid_mounts_walking_leaves_the_sign_pairing_open():
    """The knee axis stays within a few degrees of the horizontal: the axes come out to 0.05 deg, but
    the accelerometer hardly separates (j1, j2) from (j1, -j2) (THEORY.md R4), and that is said."""
    sim = simulate_named("gait", seed=1, sensor=SensorModel.typical_mems())
    estimate = identify(sim.trial)
    assert estimate.identifiability == UP_TO_SIGN
    assert axis_angle_deg(estimate.j1, sim.truth.j1) < 0.05
    assert axis_angle_deg(estimate.j2, sim.truth.j2) < 0.05


@pytest.mark.parametrize(("mount", "joint"), [("rigid", ApproximateHinge()), ("skin", None)])
def test_a_knee_or_skin_mounts_give_the_right_pairing_within_the_reported_std(mount, joint):
    """A knee's screw-home rotation tilts the axis enough to fix the pairing (6 of 6 seeds `unique`,
    0.1-0.4 deg off); on skin the axes come out 1-3.3 deg off at stds of 2-3.5 deg, the pairing right in
    all 12 seeds tried (`unique` or `up_to_sign`)."""
    sim = simulate_named("gait", seed=2, sensor=SensorModel.typical_mems(), mount=mount, joint=joint)
    estimate = identify(sim.trial)
    assert estimate.identifiability in (UNIQUE, UP_TO_SIGN)
    assert joint is None or estimate.identifiability == UNIQUE
    assert np.sign(estimate.j1 @ sim.truth.j1) == np.sign(estimate.j2 @ sim.truth.j2)
    assert axis_angle_deg(estimate.j1, sim.truth.j1) < 3.0 * estimate.j1_std_deg
    assert axis_angle_deg(estimate.j2, sim.truth.j2) < 3.0 * estimate.j2_std_deg


def test_the_clock_offset_of_two_walking_imus_is_found():
    """Turns and the strides' deviations tell the strides apart: the offset is found to 0.01 s."""
    trial = simulate_named("gait", seed=0, sensor=SensorModel.typical_mems()).trial
    time = np.asarray(trial.time_s)
    thigh = ImuRecording(
        acc=trial.acc1[200:], gyr=trial.gyr1[200:], sampling_rate_hz=100.0, time_s=time[200:]
    )
    shank = ImuRecording(
        acc=trial.acc2[:-300], gyr=trial.gyr2[:-300], sampling_rate_hz=100.0, time_s=time[:-300] + 77.7
    )
    found = find_clock_offset(thigh, shank)
    assert found.found, found.reason
    assert found.offset_s == pytest.approx(77.7, abs=0.01)
