"""The ``gait`` motion: level walking with turns, and what the estimator makes of it."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from design.gait import POSITION_ERROR_BOUND_M, gait
from design.joints import ApproximateHinge
from design.simulator import SensorModel, simulate_named
from estimation import UNIQUE, UP_TO_SIGN, ImuRecording, OptionsError, find_clock_offset, identify
from estimation.exceptions import HingeAxisWarning
from estimation.geometry import axis_angle_deg

#: An adult's thigh, hip to knee centre, m.
THIGH_M = 0.45


@pytest.fixture(scope="module")
def walk():
    """The walk of the hip (the knee on the hip's path: no thigh)."""
    motion = gait(seed=0, thigh_length_m=0.0)
    t = np.arange(0.0, motion.total_duration_s, 0.005)
    return motion, t, motion.evaluate(t)


@pytest.fixture(scope="module")
def swinging():
    """The same walk with the knee swinging about the hip at the end of a 0.45 m thigh."""
    motion = gait(seed=0, thigh_length_m=THIGH_M)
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
    for speed in (0.0, -1.2, float("nan"), True, "1.2"):
        with pytest.raises(OptionsError, match="speed_m_s must be a positive number; got"):
            gait(speed_m_s=speed)
    with pytest.raises(OptionsError, match=r"speed_m_s must be at most 2.5 m/s .*got 3.0"):
        gait(speed_m_s=3.0)
    for peak in (-1.0, float("inf"), None):
        with pytest.raises(OptionsError, match="heel_strike_m_s2 must be a non-negative number; got"):
            gait(heel_strike_m_s2=peak)
    with pytest.raises(OptionsError, match=r"heel_strike_m_s2 must be at most 50 m/s\^2 .*got 60"):
        gait(heel_strike_m_s2=60)
    with pytest.raises(OptionsError, match="alternate_turns must be True or False; got 'yes'"):
        gait(alternate_turns="yes")
    with pytest.raises(OptionsError, match="turn_s=8 must be shorter than walkway_s=8"):
        gait(walkway_s=8.0, turn_s=8.0)
    with pytest.raises(OptionsError, match="duration_s must be at least 6 s"):
        gait(duration_s=5.0)
    with pytest.raises(OptionsError, match="stride_hz must be a positive number"):
        gait(stride_hz=True)
    for length in (-0.45, float("nan"), True, "0.45"):
        with pytest.raises(OptionsError, match="thigh_length_m must be a non-negative number; got"):
            gait(thigh_length_m=length)
    with pytest.raises(OptionsError, match=r"thigh_length_m must be at most 1 m \(a human thigh\); got 1.5"):
        gait(thigh_length_m=1.5)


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


@pytest.mark.parametrize(
    ("mount", "joint"),
    [("foam", None), ("rigid", ApproximateHinge(axial_deg_per_rad=10.0, abduction_deg_per_rad=1.0))],
)
def test_the_knee_swinging_about_the_hip_does_not_mislead_the_cross_check(mount, joint):
    """Seed 0 with the swing: its accelerations turn the specific force against the rates as in a
    left-handed frame (agreement -0.3 to -0.5), and the cross-check's mirror-image and negated-rate
    readings fitted a hinge 15-89 deg off, which made the estimate `not_identifiable` (6-33 deg off).
    The data as recorded, the third reading, fit best."""
    sim = simulate_named("gait", seed=0, sensor=SensorModel.typical_mems(), mount=mount, joint=joint)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        estimate = identify(sim.trial)
    assert estimate.identifiability == UNIQUE
    assert np.sign(estimate.j1 @ sim.truth.j1) == np.sign(estimate.j2 @ sim.truth.j2)
    assert axis_angle_deg(estimate.j1, sim.truth.j1) < 3.0 * estimate.j1_std_deg
    assert axis_angle_deg(estimate.j2, sim.truth.j2) < 3.0 * estimate.j2_std_deg
    assert estimate.crosscheck is not None and estimate.crosscheck.frame_note == ""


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


# ----------------------------------------------------------------------------------------------------
# the walker's path: progression along the heading, bob/sway/surge in the walker's frame, heel strikes
# (of the hip: the knee's path with thigh_length_m=0, the ``walk`` fixture)

#: Central-difference step, s. Truncation is at most H^2/6 max|p^(3)| = 3e-8 m/s for the velocity and
#: H^2/6 max|p^(4)| = 4e-6 m/s^2 for the acceleration (the heel strikes' pulses dominate: about 500
#: m/s^3 and 6e4 m/s^4 at 5 m/s^2 over 45 ms); rounding adds eps |p| / H < 1e-9 m/s (|p| < 10 m).
#: The tolerances, 1e-7 m/s and 1e-5 m/s^2, leave a factor 2.5-3 (measured: 3.1e-8 and 3.8e-6).
H_S = 2e-5


def _heading(motion, t):
    """The walker's heading (rad) and its rate (rad/s): the first angle of the thigh's rotation."""
    h, rate, _ = motion.rotation.angles[0].evaluate(t)
    return h, rate


def _strike_times(motion):
    period = motion.parameters["stride_period_s"]
    return motion.rest_s + period * np.arange(1, int(motion.duration_s / period) + 1)


def test_the_position_derivatives_are_those_of_its_value(swinging):
    """At random times and densely through a heel strike, a turn and the walk's start and stop, with
    the knee swinging about the hip (the swing's third and fourth derivatives, up to 150 m/s^3 and
    1.9e3 m/s^4, stay below the heel strikes')."""
    motion, _, _ = swinging
    start, stop = motion.rest_s, motion.rest_s + motion.duration_s
    strike = _strike_times(motion)[3]
    t = np.concatenate(
        [
            np.random.default_rng(7).uniform(start - 1.0, stop + 1.0, 200),
            np.linspace(strike - 0.05, strike + 0.05, 41),
            np.linspace(start + 7.9, start + 10.1, 41),
            np.linspace(start - 0.1, start + 1.6, 41),
            np.linspace(stop - 1.6, stop + 0.1, 41),
        ]
    )
    now, plus, minus = (motion.evaluate(t + d) for d in (0.0, H_S, -H_S))
    np.testing.assert_allclose((plus.p - minus.p) / (2.0 * H_S), now.p_dot, rtol=0, atol=1e-7)
    np.testing.assert_allclose((plus.p_dot - minus.p_dot) / (2.0 * H_S), now.p_ddot, rtol=0, atol=1e-5)


def test_the_position_is_the_integral_of_the_velocity_to_its_stated_bound(swinging):
    """Against a composite 5-point Gauss-Legendre quadrature of the exact velocity on 5 ms panels that
    break at the ramps, the turns and the heel strikes' pulses (a pulse's velocity is a polynomial of
    degree 9, integrated exactly; elsewhere the rule errs by less than 1e-20 m per panel), with the
    knee swinging about the hip (its part of the position is closed-form)."""
    motion, _, _ = swinging
    start, stop = motion.rest_s, motion.rest_s + motion.duration_s
    turns = start + motion.parameters["walkway_s"] * np.arange(1, motion.parameters["turns"] + 1)
    strikes = _strike_times(motion)
    edges = np.unique(
        np.concatenate(
            [
                np.arange(start, stop, 0.005),
                [start + 1.5, stop - 1.5, stop],
                turns,
                turns + motion.parameters["turn_s"],
                strikes - 0.045,
                strikes + 0.045,
            ]
        )
    )
    edges = edges[(edges >= start) & (edges <= stop)]
    x, w = np.polynomial.legendre.leggauss(5)
    mid, half = 0.5 * (edges[1:] + edges[:-1]), 0.5 * np.diff(edges)
    nodes = (mid[:, None] + half[:, None] * x[None, :]).reshape(-1)
    velocity = motion.evaluate(nodes).p_dot.reshape(mid.size, 5, 3)
    panels = np.einsum("k,nkc->nc", w, velocity) * half[:, None]
    value = motion.evaluate(edges).p
    reference = value[0] + np.vstack([np.zeros(3), np.cumsum(panels, axis=0)])  # standing: L below the hip
    assert np.max(np.abs(value - reference)) < POSITION_ERROR_BOUND_M
    assert np.max(np.abs(value)) > 5.0  # it did travel


def test_the_walker_progresses_at_its_speed_along_the_heading(walk):
    """Over two whole strides of a straight walkway the bob, sway and surge come back and the heel
    strikes leave no net displacement: the knee moves speed * time along the heading, nothing else."""
    motion, _, _ = walk
    period = motion.parameters["stride_period_s"]
    a = _strike_times(motion)[10] + 0.5 * period  # mid-stride on the second walkway
    assert motion.rest_s + 10.0 < a < a + 2.0 * period < motion.rest_s + 16.0
    ends = motion.evaluate(np.array([a, a + 2.0 * period]))
    h, _ = _heading(motion, np.array([a]))
    travelled = ends.p[1] - ends.p[0]
    expected = motion.parameters["speed_m_s"] * 2.0 * period * np.array([np.cos(h[0]), np.sin(h[0]), 0.0])
    np.testing.assert_allclose(travelled, expected, rtol=0, atol=1e-10)


def test_a_walkway_is_covered_at_the_walking_speed(walk):
    """The first walkway (from the start, whose ramp covers half its length, to the first turn) and
    the second (between two turns), to the sway and surge at the ends (2.5 and 1 cm)."""
    motion, _, _ = walk
    speed, walkway, turn = (motion.parameters[k] for k in ("speed_m_s", "walkway_s", "turn_s"))
    start = motion.rest_s
    p = motion.evaluate(np.array([start, start + walkway, start + walkway + turn, start + 2 * walkway])).p
    h, _ = _heading(motion, np.array([start, start + walkway + turn]))
    forward = np.stack([np.cos(h), np.sin(h)], axis=1)
    assert (p[1] - p[0])[:2] @ forward[0] == pytest.approx(speed * (walkway - 0.75), abs=0.04)
    assert (p[3] - p[2])[:2] @ forward[1] == pytest.approx(speed * (walkway - turn), abs=0.04)
    # the turn takes the walker to the parallel walkway, 0.86 m to the side
    assert abs((p[2] - p[1])[1]) == pytest.approx(0.86, abs=0.05)


def test_a_turn_pulls_the_knee_towards_its_centre_at_speed_times_turn_rate(walk):
    """Averaged over a stride (the sway and surge average out), the acceleration to the walker's left
    is speed * h', the centripetal acceleration of the turn (3.1 m/s^2 at its largest, so averaged)."""
    motion, _, _ = walk
    step = 0.002
    t = np.arange(motion.rest_s + 7.0, motion.rest_s + 11.0, step)
    state = motion.evaluate(t)
    h, rate = _heading(motion, t)
    lateral = np.sum(state.p_ddot[:, :2] * np.stack([-np.sin(h), np.cos(h)], axis=1), axis=1)
    samples = int(round(motion.parameters["stride_period_s"] / step))
    stride = np.full(samples, 1.0 / samples)
    centripetal = np.convolve(motion.parameters["speed_m_s"] * rate, stride, "valid")
    assert 2.5 < np.max(np.abs(centripetal)) < 3.5
    np.testing.assert_allclose(np.convolve(lateral, stride, "valid"), centripetal, rtol=0, atol=0.2)


def test_sway_and_surge_turn_with_the_walker():
    """Walking back (heading pi) the knee sways along -y where it swayed along +y and surges along -x:
    seven strides apart, on the two walkways, the positions mirror each other about the progression."""
    motion = gait(seed=0, heel_strike_m_s2=0.0, thigh_length_m=0.0)
    period, speed = motion.parameters["stride_period_s"], motion.parameters["speed_m_s"]
    t = motion.rest_s + period * np.arange(3.0, 6.0, 0.01)
    later = t + 7 * period
    assert motion.rest_s + 1.5 < t.min() and t.max() < motion.rest_s + 8.0
    assert motion.rest_s + 10.0 < later.min() and later.max() < motion.rest_s + 16.0
    h_out, _ = _heading(motion, t)
    h_back, _ = _heading(motion, later)
    np.testing.assert_allclose(np.cos(h_out), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.cos(h_back), -1.0, atol=1e-12)
    out, back = motion.evaluate(t), motion.evaluate(later)
    np.testing.assert_allclose(back.p[:, 1] - back.p[0, 1], -(out.p[:, 1] - out.p[0, 1]), atol=1e-9)
    surge_out = out.p[:, 0] - out.p[0, 0] - speed * (t - t[0])
    surge_back = back.p[:, 0] - back.p[0, 0] + speed * (t - t[0])
    np.testing.assert_allclose(surge_back, -surge_out, atol=1e-9)
    np.testing.assert_allclose(back.p[:, 2], out.p[:, 2], atol=1e-12)
    assert np.ptp(out.p[:, 1]) > 0.04  # it does sway


def test_heel_strikes_decelerate_the_knee_once_per_stride_at_its_start(walk):
    """The impacts are what a walk without them lacks: exactly zero but within 45 ms of each heel
    strike (stride phase 0), peaking there at 5 m/s^2 upward and backward (1 : 0.3), upward for 30 ms."""
    motion, _, _ = walk
    quiet = gait(seed=0, heel_strike_m_s2=0.0, thigh_length_m=0.0)
    assert quiet.parameters["heel_strikes"] == 0
    t = np.arange(0.0, motion.total_duration_s, 0.001)
    impact = motion.evaluate(t).p_ddot - quiet.evaluate(t).p_ddot
    start, stop = motion.rest_s, motion.rest_s + motion.duration_s
    strikes = _strike_times(motion)
    strikes = strikes[(strikes > start + 0.045) & (strikes < stop - 0.045)]
    assert motion.parameters["heel_strikes"] == strikes.size == 36
    near = np.min(np.abs(t[:, None] - strikes[None, :]), axis=1) < 0.045
    np.testing.assert_array_equal(impact[~near], 0.0)
    # at each strike while the envelope is up: the stated peak and direction
    walking = strikes[(strikes > start + 1.5) & (strikes < stop - 1.5)]
    peak = motion.evaluate(walking).p_ddot - quiet.evaluate(walking).p_ddot
    np.testing.assert_allclose(np.linalg.norm(peak, axis=1), 5.0, rtol=1e-12)
    h, _ = _heading(motion, walking)
    backward = -(peak[:, 0] * np.cos(h) + peak[:, 1] * np.sin(h))
    np.testing.assert_allclose(backward / peak[:, 2], 0.3, rtol=1e-9)
    assert np.max(np.linalg.norm(impact, axis=1)) <= 5.0 + 1e-9
    # the upward lobe lasts 30 ms around the strike
    k = np.argmin(np.abs(t - walking[5]))
    assert np.sum(impact[k - 60 : k + 61, 2] > 0.0) in (29, 30, 31)
    # and a pulse leaves the walk where it was: no net displacement or velocity after it
    after = walking + 0.05
    np.testing.assert_array_equal(motion.evaluate(after).p_dot, quiet.evaluate(after).p_dot)
    np.testing.assert_allclose(motion.evaluate(after).p, quiet.evaluate(after).p, rtol=0, atol=1e-15)


def test_alternating_turns_walk_back_and_forth_stepping_aside():
    same, alternating = (
        gait(seed=0, thigh_length_m=0.0),
        gait(seed=0, alternate_turns=True, thigh_length_m=0.0),
    )
    middles = same.rest_s + np.arange(4.0, 40.0, 8.0)  # the middle of each walkway
    h_same, _ = _heading(same, middles)
    h_alt, _ = _heading(alternating, middles)
    np.testing.assert_allclose(np.cos(h_same), np.cos(h_alt), atol=1e-12)  # along the same walkway
    turned = np.diff(h_alt)
    np.testing.assert_allclose(np.abs(turned), np.pi)
    np.testing.assert_allclose(turned[1::2], -turned[::2])
    assert np.all(np.diff(h_same) == np.diff(h_same)[0])
    # the same-side loop comes back to its walkway, the alternating walk steps 0.86 m aside each turn
    y_same, y_alt = same.evaluate(middles).p[:, 1], alternating.evaluate(middles).p[:, 1]
    assert np.ptp(y_same[::2]) < 0.06 and np.ptp(y_same) == pytest.approx(0.86, abs=0.06)
    np.testing.assert_allclose(np.abs(np.diff(y_alt)), 0.86, atol=0.06)
    assert abs(y_alt[-1] - y_alt[0]) == pytest.approx(4 * 0.86, abs=0.12)
    assert alternating.parameters["alternate_turns"] is True


def test_the_walk_is_reproducible_from_its_seed():
    t = np.linspace(9.0, 52.0, 500)
    a, b, c = (gait(seed=s).evaluate(t) for s in (3, 3, 4))
    for field in ("p", "p_dot", "p_ddot", "R1", "alpha"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert not np.array_equal(a.p, c.p)
    assert gait(seed=3).parameters == gait(seed=3).parameters


# ----------------------------------------------------------------------------------------------------
# the knee swinging about the hip at the end of the thigh (thigh_length_m)

#: gait(seed=0) at three times (standing on the first walkway, in the second turn, on the fourth
#: walkway): position (m), velocity (m/s) and acceleration (m/s^2) as commit d459f2e (before the hip)
#: computed them; the tolerance allows for nothing but another libm's last bits.
_OLD_TIMES_S = (13.3, 27.1, 45.55)
_OLD_PATH = {
    "p": [
        [3.061542748009391, 0.0016759788824381003, 0.01913695939167512],
        [0.5283084651372585, 0.29764501445834113, 0.005992637327227516],
        [3.3525580993641664, 0.010186266408039362, 0.013359358506520425],
    ],
    "p_dot": [
        [1.3009091894434297, 0.14298552632271078, 0.011681481064726152],
        [0.3494110443165473, -1.2380404472677438, -0.21875779581338461],
        [1.2765800750169838, -0.13087269363960205, 0.1706373277377445],
    ],
    "p_ddot": [
        [-0.6313842715417753, -0.05507175390017065, -1.086624173985579],
        [4.375882007636257, 2.206165330535142, -0.787659203958351],
        [0.9781472181075196, -0.33471517013939284, -1.755924997968862],
    ],
}


def test_without_a_thigh_the_knee_walks_the_path_it_walked_before():
    t = np.array(_OLD_TIMES_S)
    state = gait(seed=0, thigh_length_m=0.0).evaluate(t)
    for name, values in _OLD_PATH.items():
        np.testing.assert_allclose(getattr(state, name), values, rtol=0, atol=1e-12)
    default = gait(seed=0).evaluate(t)  # the knee swings about the hip by default
    np.testing.assert_allclose(default.p - state.p, default.R1 @ [THIGH_M, 0.0, 0.0], rtol=0, atol=1e-14)


def test_the_knee_swings_about_the_hip_at_the_thigh_length(walk, swinging):
    """The hip is the path without a thigh (the same seed draws the same walk); the knee is
    ``R1 (L, 0, 0)`` from it, exactly ``L`` away, ``L`` below it while standing, and its velocity
    differs from the hip's by ``R1 (w x (L, 0, 0))``."""
    _, _, hip = walk
    motion, t, knee = swinging
    assert motion.parameters["thigh_length_m"] == THIGH_M
    thigh = np.array([THIGH_M, 0.0, 0.0])
    np.testing.assert_allclose(knee.p - hip.p, knee.R1 @ thigh, rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(knee.p - hip.p, axis=1), THIGH_M, rtol=0, atol=1e-14)
    np.testing.assert_allclose(knee.p[0] - hip.p[0], [0.0, 0.0, -THIGH_M], atol=1e-15)
    turning = np.cross(knee.omega1_b, thigh)
    np.testing.assert_allclose(knee.p_dot - hip.p_dot, np.einsum("nij,nj->ni", knee.R1, turning), atol=1e-14)
    np.testing.assert_array_equal(knee.R1, hip.R1)
    np.testing.assert_array_equal(knee.alpha, hip.alpha)


def test_the_swing_is_the_thigh_pendulum_about_the_hip(walk, swinging):
    """On a straight walkway the knee's extra acceleration is the sagittal pendulum's
    ``L sqrt(f''^2 + f'^4)`` of the hip flexion ``f`` to within 1 m/s^2 (ab/adduction, 5 deg at the
    stride frequency, adds up to ``L 0.087 (2 pi 0.9)^2`` = 1.3 m/s^2; measured 0.84): about 8 m/s^2 at
    its peak in late swing and 4.6 m/s^2 RMS. In a turn the heading's rate adds up to 12 m/s^2."""
    _, _, hip = walk
    motion, t, knee = swinging
    swing = np.linalg.norm(knee.p_ddot - hip.p_ddot, axis=1)
    walking = (t > motion.rest_s + 2.0) & (t < motion.rest_s + motion.duration_s - 2.0)
    _, heading_rate = _heading(motion, t)
    straight = walking & (heading_rate == 0.0)
    _, rate, acceleration = motion.rotation.angles[1].evaluate(t)  # -flexion
    pendulum = THIGH_M * np.hypot(acceleration, rate**2)
    assert np.max(np.abs(swing - pendulum)[straight]) < 1.0
    assert 7.0 < np.max(swing[straight]) < 9.0
    assert 4.0 < np.sqrt(np.mean(swing[straight] ** 2)) < 5.0
    assert 10.0 < np.max(swing[walking]) < 13.0
