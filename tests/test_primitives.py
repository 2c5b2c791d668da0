"""Tests of the reference shaping (design.shaping) and the motion primitives (design.primitives).

Finite differences. For the central difference ``(f(t+h) - f(t-h)) / 2h`` of a C^2 function whose
third derivative is bounded by ``M3`` the truncation error is at most ``h^2 M3 / 6``, and rounding adds
about ``eps |f| / h``. The shaped signals are piecewise quintics matching the filter's exact states,
so ``M3`` (``M4`` for the second derivative) is bounded by the filter's own third (fourth) state
derivative, read off its state-space model; the tests allow twice the truncation bound (the
interpolant may exceed the filter's derivative a little between grid nodes) plus 100 eps / h.

Physics. Every primitive is simulated noise-free (``design.simulator.simulate``), with mountings at
exactly ``Limits.lever_arm_m`` from the joint centre for the limit checks.
"""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import gammainc, gammaincc

from design import shaping as sh
from design.primitives import (
    FIT_MARGIN,
    AxisTilt,
    JointNames,
    Limits,
    Pose,
    Rest,
    SequentialRotation,
    SimultaneousPlanar,
    StaticPoses,
    measure_profile,
    primitive_from_dict,
)
from design.simulator import random_mounting, simulate
from estimation.exceptions import OptionsError
from estimation.trial import GRAVITY_M_S2

H_S = 1e-4
EPS = np.finfo(float).eps


# ------------------------------------------------------------------------------------------------
# filters and shaping


@pytest.mark.parametrize("order", [3, 4, 6])
def test_filter_is_a_chain_of_integrators_equal_to_the_transfer_function(order: int) -> None:
    wn = 5.0
    ss = sh.reference_filter(wn, order)
    assert ss.nstates == order and ss.noutputs == order and ss.ninputs == 1
    np.testing.assert_array_equal(ss.A[:-1, 1:], np.eye(order - 1))  # x_k' = x_k+1
    np.testing.assert_allclose(np.sort_complex(ss.poles()), np.full(order, -wn), atol=1e-2 * wn)
    tf = sh.reference_transfer_function(wn, order)
    freqs = np.array([0.1, 1.0, 5.0, 20.0])
    position = ss[0, 0]
    np.testing.assert_allclose(position(1j * freqs), tf(1j * freqs), rtol=1e-9)
    assert float(np.real(tf.dcgain())) == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("order", [3, 4])
def test_step_through_filter_settles_to_the_command(order: int) -> None:
    wn = 6.0
    kappa = sh.settle_factor(order)
    t = np.linspace(0.0, 3.0 * kappa / wn, 3001)
    step = control.step_response(sh.reference_filter(wn, order), timepts=t)
    position = step.outputs[0, 0]
    assert position[-1] == pytest.approx(1.0, abs=1e-6)
    k = np.searchsorted(t, kappa / wn)
    assert 1.0 - position[k] == pytest.approx(sh.SETTLE_FRACTION, rel=2e-2)
    np.testing.assert_allclose(step.outputs[1, 0, -1], 0.0, atol=1e-6)


def test_shape_commands_returns_the_filter_states_of_forced_response() -> None:
    wn, stop = 7.0, 4.0
    response = sh.shape_commands([0.0, 1.5], [0.8, -0.2], natural_frequency_rad_s=wn, stop_s=stop)
    assert response.states.shape == (response.time_s.size, sh.DEFAULT_ORDER)
    direct = control.forced_response(sh.reference_filter(wn), response.time_s, response.command)
    np.testing.assert_array_equal(response.states, np.asarray(direct.states).T)
    # without a settle window the trajectory is the first three states
    np.testing.assert_array_equal(response.value, response.states[:, 0])
    np.testing.assert_array_equal(response.first, response.states[:, 1])
    np.testing.assert_array_equal(response.second, response.states[:, 2])
    # the command is piecewise constant on the grid
    assert response.command[0] == 0.8 and response.command[-1] == -0.2


def test_shaped_step_matches_the_closed_form_response() -> None:
    """A step at t = 0: y = A P(n, wn t), y' = A wn f1, y'' = A wn^2 f2 (module docstring of shaping)."""
    wn, amp, n = 8.0, 0.7, sh.DEFAULT_ORDER
    response = sh.shape_commands([0.0], [amp], natural_frequency_rad_s=wn, stop_s=4.0)
    signal = response.signal()
    t = np.random.default_rng(1).uniform(0.0, 4.0, 500)  # between the grid nodes
    tau = wn * t
    fact = math.factorial(n - 1)
    f1 = tau ** (n - 1) * np.exp(-tau) / fact
    f2 = tau ** (n - 2) * (n - 1 - tau) * np.exp(-tau) / fact
    value, first, second = signal.evaluate(t)
    np.testing.assert_allclose(value, amp * gammainc(n, tau), atol=1e-10)
    np.testing.assert_allclose(first, amp * wn * f1, atol=1e-9)
    np.testing.assert_allclose(second, amp * wn**2 * f2, atol=1e-7)
    c1, c2 = sh.step_peak_factors(n)
    # sampled peaks: off by at most (wn dt)^2 / 2 ~ 3e-5 relative on the 1 ms grid
    assert np.max(response.first) == pytest.approx(c1 * amp * wn, rel=1e-4)
    assert np.max(np.abs(response.second)) == pytest.approx(c2 * amp * wn**2, rel=1e-4)


def _derivative_bounds(response: sh.ShapedResponse) -> tuple[float, float]:
    """max |y'''| and max |y''''| of the filter trajectory (states and the state equation)."""
    system = response.filter
    dx = response.states @ system.A.T + np.outer(response.command, system.B[:, 0])
    return float(np.max(np.abs(response.states[:, 3]))), float(np.max(np.abs(dx[:, 3])))


@pytest.mark.parametrize("wn", [3.0, 12.0])
def test_shaped_signal_derivatives_match_central_differences(wn: float) -> None:
    response = sh.shape_commands(
        [0.0, 1.0, 1.7], [1.0, -0.5, 0.3], natural_frequency_rad_s=wn, stop_s=6.0, settle_window_s=(4.0, 5.5)
    )
    signal = response.signal(offset_s=2.0)
    m3, m4 = _derivative_bounds(response)
    t = np.concatenate([np.random.default_rng(7).uniform(1.9, 8.1, 400), [2.0, 3.0, 6.0, 7.5, 8.0]])
    v, d, dd = signal.evaluate(t)
    vp, dp, _ = signal.evaluate(t + H_S)
    vm, dm, _ = signal.evaluate(t - H_S)
    tol1 = 2.0 * H_S**2 * m3 / 6.0 + 100.0 * EPS * (1.0 + np.max(np.abs(v))) / H_S
    tol2 = 2.0 * H_S**2 * m4 / 6.0 + 100.0 * EPS * (1.0 + np.max(np.abs(d))) / H_S
    np.testing.assert_allclose((vp - vm) / (2.0 * H_S), d, rtol=0, atol=tol1)
    np.testing.assert_allclose((dp - dm) / (2.0 * H_S), dd, rtol=0, atol=tol2)
    # the tolerance is small against the derivatives it checks
    assert tol1 < 1e-4 * np.max(np.abs(d)) and tol2 < 1e-3 * np.max(np.abs(dd))


def test_shaped_signal_gives_the_same_bits_in_pieces_and_keeps_no_coefficient_table() -> None:
    """Each interval's quintic comes from its two nodes alone, so how the times are grouped (the
    simulator evaluates a whole trial at once, a design evaluates pieces) changes no bit; and no table
    of all intervals is kept (136 bytes per 1 ms node, 1.4 kB per sample of a 100 Hz protocol)."""
    response = sh.shape_commands(
        [0.0, 1.0, 1.7], [1.0, -0.5, 0.3], natural_frequency_rad_s=6.0, stop_s=6.0, settle_window_s=(4.0, 5.5)
    )
    signal = response.signal(offset_s=2.0)
    rng = np.random.default_rng(11)
    t = np.concatenate([rng.uniform(1.0, 9.0, 3000), signal.time_s[[0, 1, -2, -1]], [0.5, 9.5]])
    whole = signal.evaluate(t)
    order = rng.permutation(t.size)
    pieces = [signal.evaluate(t[part]) for part in np.array_split(order, 37)]
    for k in range(3):
        again = np.empty(t.size)
        again[order] = np.concatenate([piece[k] for piece in pieces])
        np.testing.assert_array_equal(again, whole[k])
    # the nodes come back exactly, the ends hold outside
    nodes = signal.evaluate(signal.time_s)
    for got, expected in zip(nodes, (signal.value, signal.first, signal.second), strict=True):
        np.testing.assert_array_equal(got, expected)
    assert whole[0][-2] == signal.value[0] and whole[0][-1] == signal.value[-1]
    assert set(vars(signal)) == {"time_s", "value", "first", "second"}


def test_long_command_sequences_superpose_python_control_unit_responses() -> None:
    # Longer than the settling time, the states are assembled from two unit responses; they must
    # equal python-control simulating the whole grid (which accumulates its own rounding over the
    # 60,000 steps: 1e-13 of each state's range).
    from design.command_shaping import _block_filter, settling_steps

    rng = np.random.default_rng(5)
    times = np.sort(np.concatenate([[0.0, 30.0, 30.0], rng.uniform(0.0, 55.0, 40)]))
    levels = rng.uniform(-1.0, 1.0, (times.size, 2))
    wn, stop_s = 6.0, 60.0
    assert settling_steps(wn, 4, 1e-3) + 2 < 60_001  # the superposed path
    response = sh.shape_commands(
        times, levels, natural_frequency_rad_s=wn, stop_s=stop_s, initial_level=[0.3, -0.2]
    )
    grid = response.time_s
    x0 = np.zeros((2, 4))
    x0[:, 0] = [0.3, -0.2]
    direct = control.forced_response(
        _block_filter(wn, 4, 2), grid, response.command.T, initial_state=x0.ravel()
    )
    expected = np.asarray(direct.states).T.reshape(grid.size, 2, 4)
    scale = np.max(np.abs(expected), axis=(0, 1))
    assert np.all(np.max(np.abs(response.states - expected), axis=(0, 1)) < 1e-12 * scale)
    # the command holds the last level given at a grid point (two commands at 30 s: the second)
    np.testing.assert_array_equal(response.command[30_000], levels[np.flatnonzero(times == 30.0)[-1]])
    np.testing.assert_array_equal(response.command[0], levels[0])


@pytest.mark.parametrize("order", [3, 4, 8])
def test_a_unit_step_has_settled_to_rounding_after_settling_steps(order) -> None:
    from design.command_shaping import SETTLED_FRACTION, settling_steps

    # The step response of (wn / (s + wn))^n is the regularised incomplete gamma P(n, wn t), its
    # rate wn times the Erlang density x^(n-1) exp(-x) / (n-1)!: both transients, at the settling
    # time, are below the settled fraction.
    wn, step = 7.0, 1e-3
    x = wn * step * settling_steps(wn, order, step)
    density = math.exp((order - 1) * math.log(x) - x - math.lgamma(order))
    assert gammaincc(order, x) < SETTLED_FRACTION
    assert density < SETTLED_FRACTION
    # and the bound is not loose by orders of magnitude: at a third of that time it has not settled
    assert gammaincc(order, x / 3.0) > 1e3 * SETTLED_FRACTION


def test_settle_window_ends_exactly_at_rest_and_signal_holds_outside_its_grid() -> None:
    response = sh.shape_commands(
        [0.0], [1.2], natural_frequency_rad_s=4.0, stop_s=8.0, settle_window_s=(3.5, 5.0)
    )
    signal = response.signal()
    v, d, dd = signal.evaluate(np.array([-1.0, 5.0, 6.0, 8.0, 9.0]))
    np.testing.assert_array_equal(v, [0.0, 1.2, 1.2, 1.2, 1.2])
    np.testing.assert_array_equal(d, 0.0)
    np.testing.assert_array_equal(dd, 0.0)
    # the blend corrects only the small remainder of the step
    raw = response.states[:, 0]
    assert np.max(np.abs(response.value - raw)) <= sh.missing_fraction(4.0 * 3.5) * 1.2 + 1e-12


def test_shape_moves_joins_moves_exactly_at_rest() -> None:
    move = sh.Move(((0.0, 0.5, 0.0), (0.0, -0.5, 0.2)), 1.0, 1.0)
    channels = sh.shape_moves([move, sh.Move((), 1.0, 2.0), move], start=(0.1, 0.2, 0.3))
    tilt, theta1, theta2 = channels
    np.testing.assert_array_equal(tilt.evaluate(np.linspace(0, 8, 50))[0], 0.1)  # never moves
    assert theta1.stop_s == pytest.approx(2 * move.duration_s + 2.0)
    v, d, dd = theta2.evaluate(np.array([3.0, 3.5, 5.0, 8.0]))
    np.testing.assert_allclose(v, [0.5, 0.5, 0.5, 0.7], atol=1e-15)
    np.testing.assert_array_equal(d, 0.0)
    np.testing.assert_array_equal(dd, 0.0)


def test_bandwidth_formula_predicts_the_measured_peaks() -> None:
    """wn from the limits puts a single step's binding peak at its limit (rate or acceleration)."""
    for amp, lever in ((1.0, 0.15), (0.1, 0.6)):
        wn = sh.bandwidth_for_limits(amp, 2.0, 2.0, lever)
        r = sh.shape_commands([0.0], [amp], natural_frequency_rad_s=wn, stop_s=30.0 / wn)
        rate = np.max(np.abs(r.first))
        acc = lever * np.max(np.sqrt(r.second**2 + r.first**4))
        assert rate <= 2.0 * (1 + 1e-6) and acc <= 2.0 * (1 + 1e-3)
        assert max(rate / 2.0, acc / 2.0) == pytest.approx(1.0, rel=1e-3)
    assert sh.bandwidth_for_limits(0.0, 2.0, 2.0, 0.15) == math.inf


@pytest.mark.parametrize(
    "factory",
    [
        lambda: sh.reference_filter(-1.0),
        lambda: sh.reference_filter(1.0, order=2),
        lambda: sh.shape_commands([1.0, 0.5], [1.0, 2.0], natural_frequency_rad_s=1.0, stop_s=2.0),
        lambda: sh.shape_commands([0.0], [1.0, 2.0], natural_frequency_rad_s=1.0, stop_s=2.0),
        lambda: sh.ShapedSignal([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], [0.0, 0.0]),  # not at rest at the end
        lambda: sh.ShapedSignal([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]),
        lambda: sh.Move(((0.0, 1.0),), 1.0, 1.0),
        lambda: sh.Move(((0.0, 1.0, 0.0),), 1.0, 0.5),
    ],
)
def test_shaping_rejects_bad_arguments(factory) -> None:
    with pytest.raises(OptionsError):
        factory()


# ------------------------------------------------------------------------------------------------
# primitives: what each one does


def _simulate(primitive, start: Pose | None = None, seed: int = 0, lever_m: float | None = None):
    motion = primitive.to_motion(start, seed=seed)
    kwargs = {}
    if lever_m is not None:
        rng = np.random.default_rng(seed + 100)
        kwargs = {
            "mounting1": random_mounting(rng, segment=1, lever_arm_m=lever_m, offset_std_m=0.0),
            "mounting2": random_mounting(rng, segment=2, lever_arm_m=lever_m, offset_std_m=0.0),
        }
    return simulate(motion, seed=seed, noise_free=True, **kwargs)


def _cross_norm(w: np.ndarray, j: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.cross(w, j), axis=1)


def test_rest_reads_zero_rate_and_gravity() -> None:
    sim = _simulate(Rest(3.0))
    for i in (1, 2):
        assert np.all(getattr(sim.trial, f"gyr{i}") == 0.0)
        np.testing.assert_allclose(
            np.linalg.norm(getattr(sim.trial, f"acc{i}"), axis=1), GRAVITY_M_S2, rtol=1e-14
        )


@pytest.mark.parametrize("moving", [1, 2])
def test_sequential_rotation_keeps_the_other_segment_still(moving: int) -> None:
    sim = _simulate(SequentialRotation(moving_segment=moving, repetitions=2), seed=moving)
    still = 3 - moving
    gyr_still = getattr(sim.trial, f"gyr{still}")
    gyr_moving = getattr(sim.trial, f"gyr{moving}")
    j_moving = getattr(sim.truth, f"j{moving}")
    assert np.max(np.abs(gyr_still)) < 1e-9
    assert np.max(np.linalg.norm(gyr_moving, axis=1)) > 1.0
    assert np.max(_cross_norm(gyr_moving, j_moving)) < 1e-9  # w parallel to j


def test_simultaneous_planar_rates_are_parallel_to_the_axes_with_varying_ratio() -> None:
    sim = _simulate(SimultaneousPlanar(), seed=4)
    rates = []
    for i in (1, 2):
        gyr = getattr(sim.trial, f"gyr{i}")
        assert np.max(_cross_norm(gyr, getattr(sim.truth, f"j{i}"))) < 1e-9
        rates.append(np.linalg.norm(gyr, axis=1))
    both = (rates[0] > 0.1 * rates[0].max()) & (rates[1] > 0.1 * rates[1].max())
    ratio = rates[0][both] / rates[1][both]
    assert np.std(ratio) / np.mean(ratio) > 0.1
    # the commanded ratios are reached (the 1 % left of the previous way blurs them a little)
    for commanded in SimultaneousPlanar().rate_ratios:
        assert np.min(np.abs(ratio / commanded - 1.0)) < 1e-3


def test_simultaneous_planar_needs_a_varying_ratio() -> None:
    with pytest.raises(OptionsError, match="rate_ratios"):
        SimultaneousPlanar(rate_ratios=(0.5,))
    with pytest.raises(OptionsError, match="rate_ratios"):
        SimultaneousPlanar(rate_ratios=(0.5, 0.5))
    assert SimultaneousPlanar(rate_ratios=(0.5, 2.0, 0.5), repetitions=2).rate_ratios == (0.5, 2.0, 0.5)


@pytest.mark.parametrize(("start_deg", "target_deg"), [(0.0, 45.0), (90.0, 20.0), (10.0, -30.0)])
def test_axis_tilt_reaches_the_commanded_inclination(start_deg: float, target_deg: float) -> None:
    tilt = AxisTilt(target_deg)
    start = Pose(inclination_deg=start_deg)
    sim = _simulate(tilt, start=start, seed=5)
    hinge_world = sim.truth.clean.R1 @ sim.motion.joint_axis
    elevation = np.degrees(np.arcsin(hinge_world[:, 2]))
    assert elevation[0] == pytest.approx(start_deg, abs=1e-6)
    assert elevation[-1] == pytest.approx(target_deg, abs=1.0)
    # the accelerometer sees it too: at rest a1 is "up" in sensor 1, so j1'a1 = g sin(elevation)
    acc = sim.trial.acc1[-1]
    assert np.degrees(np.arcsin(sim.truth.j1 @ acc / np.linalg.norm(acc))) == pytest.approx(
        target_deg, abs=1.0
    )
    assert tilt.end_pose(start).inclination_deg == pytest.approx(target_deg, abs=1e-9)
    # the joint angle does not change
    np.testing.assert_allclose(sim.truth.joint_angle_rad, math.radians(start.joint_deg), atol=1e-12)


def _still_runs(still: np.ndarray, rate_hz: float, min_s: float) -> list[slice]:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
    runs = [slice(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True)]
    return [r for r in runs if (r.stop - r.start) / rate_hz >= min_s]


@pytest.mark.parametrize(("n_poses", "inclination_deg"), [(6, 0.0), (5, 90.0), (8, 30.0)])
def test_static_poses_have_distinct_holds_with_rank_five(n_poses: int, inclination_deg: float) -> None:
    poses = StaticPoses(n_poses=n_poses, seconds_per_move=2.0, hold_s=2.5)
    sim = _simulate(poses, start=Pose(inclination_deg=inclination_deg), seed=n_poses)
    trial = sim.trial
    still = (np.max(np.abs(trial.gyr1), axis=1) < 1e-12) & (np.max(np.abs(trial.gyr2), axis=1) < 1e-12)
    holds = _still_runs(still, trial.sampling_rate_hz, 0.3)
    assert len(holds) == n_poses
    rows = np.concatenate([np.hstack([trial.acc1[h], -trial.acc2[h]]) for h in holds])
    s = np.linalg.svd(rows, compute_uv=False)
    # five well-separated directions (the pose table's worst case over start inclinations is ~0.01)
    assert s[4] / s[0] > 5e-3
    assert s[5] / s[0] < 1e-12  # the axes span the kernel
    np.testing.assert_allclose(rows @ np.concatenate([sim.truth.j1, sim.truth.j2]), 0.0, atol=1e-12)


# ------------------------------------------------------------------------------------------------
# limits

ALL = (
    Rest(2.0),
    SequentialRotation(moving_segment=1, amplitude_deg=80.0),
    SequentialRotation(moving_segment=2),
    SimultaneousPlanar(amplitude_deg=70.0),
    AxisTilt(60.0),
    StaticPoses(n_poses=5),
)


@pytest.mark.parametrize(
    "limits",
    [Limits(), Limits(max_rate_rad_s=1.0, max_acc_m_s2=0.5, lever_arm_m=0.3)],
    ids=["paper", "tight"],
)
@pytest.mark.parametrize("primitive", ALL[1:], ids=lambda p: type(p).__name__)
def test_fitted_primitives_stay_within_the_limits_in_simulation(primitive, limits: Limits) -> None:
    fitted = primitive.fit_to(limits, allow_shrink=True)
    sim = _simulate(fitted, seed=11, lever_m=limits.lever_arm_m)
    rate = max(np.max(np.linalg.norm(getattr(sim.trial, f"gyr{i}"), axis=1)) for i in (1, 2))
    acc = max(
        np.max(np.linalg.norm(getattr(sim.truth.clean, f"sensor_acceleration{i}_m_s2"), axis=1))
        for i in (1, 2)
    )
    assert rate < limits.max_rate_rad_s and acc < limits.max_acc_m_s2
    profile = fitted.profile()
    assert rate <= profile.peak_rate_rad_s * (1 + 1e-4)  # peaks sampled on different grids
    assert acc <= profile.peak_acc_m_s2(limits.lever_arm_m) * (1 + 1e-4)  # peaks sampled on different grids
    # not absurdly conservative: the binding limit is used to FIT_MARGIN, the rate to more than half
    binding = max(
        profile.peak_rate_rad_s / limits.max_rate_rad_s,
        profile.peak_acc_m_s2(limits.lever_arm_m) / limits.max_acc_m_s2,
    )
    assert binding == pytest.approx(FIT_MARGIN, abs=0.02)
    if limits == Limits():
        assert rate > 0.5 * limits.max_rate_rad_s


@pytest.mark.parametrize("primitive", ALL[1:], ids=lambda p: type(p).__name__)
def test_peaks_scale_exactly_with_the_time_parameter(primitive) -> None:
    """profile() scales one cached measurement; a direct measurement at another time agrees."""
    start = Pose(inclination_deg=15.0)
    for value in (0.7, 2.3):
        changed = primitive._with_time(value)
        direct = measure_profile(changed, start)
        scaled = changed.profile(start)
        # up to the sampling of the peaks on the 1 ms grid
        assert scaled.peak_rate_rad_s == pytest.approx(direct.peak_rate_rad_s, rel=1e-4)
        assert scaled.peak_acc_per_m_s2 == pytest.approx(direct.peak_acc_per_m_s2, rel=1e-4)
        assert scaled.peak_angular_acc_rad_s2 == pytest.approx(direct.peak_angular_acc_rad_s2, rel=1e-4)


def test_peak_rate_of_a_sequential_rotation_follows_the_filter_formula() -> None:
    c1, _ = sh.step_peak_factors()
    profile = SequentialRotation(amplitude_deg=60.0, seconds_per_way=1.0).profile()
    assert profile.peak_rate_rad_s == pytest.approx(c1 * math.radians(60.0) * sh.settle_factor(), rel=1e-3)


def test_too_fast_primitive_raises_naming_the_parameter_and_the_limit() -> None:
    fast = SequentialRotation(amplitude_deg=90.0, seconds_per_way=0.5)
    with pytest.raises(OptionsError, match=r"seconds_per_way.*max_rate_rad_s") as info:
        fast.check(Limits())
    fitted = fast.fit_to(Limits())
    assert fitted.seconds_per_way > 0.5
    assert f"{fitted.seconds_per_way:g}" in str(info.value)
    fitted.check(Limits())
    with pytest.raises(OptionsError, match="max_acc_m_s2"):
        AxisTilt(60.0, seconds=0.5).check(Limits(max_rate_rad_s=100.0, lever_arm_m=1.0))
    # fit_to leaves a feasible primitive alone unless asked to shrink it
    slow = SequentialRotation(seconds_per_way=3.0)
    assert slow.fit_to(Limits()) is slow
    assert slow.fit_to(Limits(), allow_shrink=True).seconds_per_way < 3.0
    assert Rest(5.0).fit_to(Limits(), allow_shrink=True) == Rest(5.0)
    # stretching the moves of StaticPoses keeps the holds long enough
    poses = StaticPoses(seconds_per_move=0.5, hold_s=0.5).fit_to(Limits())
    assert poses.hold_s >= poses.seconds_per_move > 0.5


def test_durations_and_end_poses() -> None:
    assert SequentialRotation(repetitions=3, seconds_per_way=1.5).duration_s == pytest.approx(10.5)
    assert SimultaneousPlanar(repetitions=2, seconds_per_way=1.0).duration_s == pytest.approx(5.0)
    assert AxisTilt(seconds=2.0).duration_s == pytest.approx(4.0)
    assert StaticPoses(n_poses=5, seconds_per_move=2.0, hold_s=3.0).duration_s == pytest.approx(29.0)
    start = Pose(inclination_deg=20.0, segment1_deg=10.0, joint_deg=45.0)
    for primitive in ALL:
        assert primitive.to_motion(start).total_duration_s == pytest.approx(primitive.duration_s)
        if not isinstance(primitive, AxisTilt):
            assert primitive.end_pose(start) == start


# ------------------------------------------------------------------------------------------------
# validation, serialisation, words


@pytest.mark.parametrize(
    ("factory", "field"),
    [
        (lambda: Limits(max_rate_rad_s=0.0), "max_rate_rad_s"),
        (lambda: Limits(lever_arm_m=float("nan")), "lever_arm_m"),
        (lambda: Pose(inclination_deg=120.0), "inclination_deg"),
        (lambda: JointNames(joint=""), "joint"),
        (lambda: Rest(-1.0), "duration_s"),
        (lambda: SequentialRotation(moving_segment=3), "moving_segment"),
        (lambda: SequentialRotation(repetitions=1.5), "repetitions"),
        (lambda: SequentialRotation(amplitude_deg=0.0), "amplitude_deg"),
        (lambda: SimultaneousPlanar(rate_ratios=(0.0, 2.0)), "rate_ratios"),
        (lambda: AxisTilt(inclination_deg=100.0), "inclination_deg"),
        (lambda: AxisTilt(seconds=True), "seconds"),
        (lambda: StaticPoses(n_poses=4), "n_poses"),
        (lambda: StaticPoses(seconds_per_move=3.0, hold_s=2.0), "hold_s"),
    ],
)
def test_options_name_the_field(factory, field: str) -> None:
    with pytest.raises(OptionsError, match=field):
        factory()


def test_unknown_field_is_a_type_error() -> None:
    with pytest.raises(TypeError):
        SequentialRotation(amplitude=30.0)  # type: ignore[call-arg]


@pytest.mark.parametrize("primitive", ALL, ids=lambda p: type(p).__name__)
def test_primitive_dict_round_trip(primitive) -> None:
    assert primitive_from_dict(primitive.to_dict()) == primitive


@settings(max_examples=40, deadline=None)
@given(
    moving=st.sampled_from([1, 2]),
    amplitude=st.floats(0.1, 180.0),
    repetitions=st.integers(1, 50),
    way=st.floats(0.05, 100.0),
    ratios=st.lists(
        st.floats(-5.0, 5.0).filter(lambda r: abs(r) > 1e-3), min_size=2, max_size=4, unique=True
    ),
)
def test_json_round_trip_of_random_primitives(moving, amplitude, repetitions, way, ratios) -> None:
    for primitive in (
        SequentialRotation(moving, amplitude, repetitions, way),
        SimultaneousPlanar(amplitude, max(repetitions, len(ratios)), way, tuple(ratios)),
    ):
        assert primitive_from_dict(json.loads(json.dumps(primitive.to_dict()))) == primitive


def test_pose_channels_round_trip() -> None:
    for pose in (Pose(), Pose(-45.0, 12.5, 0.0), Pose(90.0, -170.0, 150.0), Pose(-90.0, 0.0, 10.0)):
        again = Pose.from_channels(pose.channels())
        for name in ("inclination_deg", "segment1_deg", "joint_deg"):
            assert getattr(again, name) == pytest.approx(getattr(pose, name), abs=1e-9)


def test_primitive_from_dict_names_unknown_keys_and_types() -> None:
    with pytest.raises(OptionsError, match="'speed'"):
        primitive_from_dict({"type": "Rest", "speed": 1.0})
    with pytest.raises(OptionsError, match="'Jump'"):
        primitive_from_dict({"type": "Jump"})


def test_instructions_use_the_names_and_round_sensibly() -> None:
    names = JointNames("upper arm", "forearm", "elbow")
    text = SequentialRotation(moving_segment=2, repetitions=3, seconds_per_way=1.04).instruction(names)
    assert "hold the upper arm still" in text
    assert "3 times" in text and "about 1 s each way" in text and "elbow" in text
    assert "Avoid moving the upper arm" in text
    assert "10 s" in Rest(10.2).instruction(names)
    assert "about 45°" in AxisTilt(44.0).instruction(names)
    poses = StaticPoses().instruction(names)
    assert "(6)" in poses and "forearm" in poses
