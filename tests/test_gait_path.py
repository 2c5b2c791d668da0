"""The signals the walker's path is built from: Cosine, Sine, Antiderivative, PulseTrain, BodyFixedPoint."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from design.trajectory import (
    E_X,
    E_Y,
    E_Z,
    PULSE_PEAK_CURVATURE,
    Antiderivative,
    BodyFixedPoint,
    Constant,
    Cosine,
    Motion,
    PulseTrain,
    RotationProduct,
    Sine,
    SinusoidSum,
    VectorSignal,
    Window,
    hold_sequence,
)
from estimation import OptionsError
from estimation.geometry import axis_angle_matrix, cross

#: Central differences at this step (s) err by h^2/6 times the next derivative plus eps/h rounding.
H_S = 1e-5


def _check_derivatives(signal, t, atol, atol_second=None):
    """Central differences of the value and the first derivative against the first and second
    derivative (tolerances ``atol`` and ``atol_second``, which defaults to ``atol``); returns
    ``signal.evaluate(t)``."""
    v, d, dd = signal.evaluate(t)
    vp, dp, _ = signal.evaluate(t + H_S)
    vm, dm, _ = signal.evaluate(t - H_S)
    np.testing.assert_allclose((vp - vm) / (2.0 * H_S), d, rtol=0, atol=atol)
    second = atol if atol_second is None else atol_second
    np.testing.assert_allclose((dp - dm) / (2.0 * H_S), dd, rtol=0, atol=second)
    return v, d, dd


def test_cosine_and_sine_of_a_signal_follow_the_chain_rule():
    """A heading turning by pi over 2 s (h' up to 3.4 rad/s): truncation below 1e-8 at h = 1e-5 s."""
    angle = hold_sequence([0.0, math.pi], [1.0], 2.0) + SinusoidSum((0.3,), (0.7,), (0.1,))
    t = np.linspace(0.0, 4.0, 301)
    a = angle(t)
    np.testing.assert_allclose(_check_derivatives(Cosine(angle), t, 1e-7)[0], np.cos(a), atol=1e-15)
    np.testing.assert_allclose(_check_derivatives(Sine(angle), t, 1e-7)[0], np.sin(a), atol=1e-15)


def _turning_walk():
    window = Window(1.0, 9.0, 1.5)
    heading = hold_sequence([0.0, math.pi], [4.0], 2.0)
    return window * Cosine(heading), (2.5, 4.0, 6.0, 7.5)


def test_an_antiderivative_is_the_integral_of_its_integrand():
    """Against adaptive quadrature (to 1e-13), inside, before and after the limits, within the bound
    h^6 max|f^(5)| / 46080 = 1.8e-12 (the ramps' f^(5) reaches 10080 / 1.5^5 = 1.3e3 per s^5); the
    derivatives are the integrand's own."""
    integrand, breaks = _turning_walk()
    signal = Antiderivative(integrand, 1.0, 9.0, breakpoints_s=breaks)
    t = np.array([0.0, 1.0, 1.7, 2.5, 3.3, 4.9, 5.0, 6.6, 8.0, 8.99, 9.0, 12.0])

    def exact(upper):
        points = [b for b in breaks if 1.0 < b < upper]
        return quad(
            lambda u: integrand(u)[0], 1.0, upper, points=points or None, epsabs=1e-13, epsrel=0.0, limit=200
        )[0]

    reference = np.array([exact(min(max(x, 1.0), 9.0)) if x > 1.0 else 0.0 for x in t])
    value, rate, slope = signal.evaluate(t)
    np.testing.assert_allclose(value, reference, rtol=0, atol=2e-12)
    f, df, _ = integrand.evaluate(t)
    np.testing.assert_array_equal(rate, f)
    np.testing.assert_array_equal(slope, df)
    assert value[0] == 0.0 and value[-1] == value[-2]


def test_an_antiderivative_meets_its_interpolation_bound():
    """Knots 0.5 s apart, no breakpoints across a smooth integrand: the error is below h^6 max|f^(5)|
    / 46080 and falls by 2^6 when the step halves."""
    integrand = SinusoidSum((1.0,), (0.6,), (0.2,))
    bound = 0.5**6 * (2.0 * math.pi * 0.6) ** 5 / 46080.0
    t = np.linspace(0.0, 6.0, 241)
    exact = (math.cos(0.2) - np.cos(2.0 * math.pi * 0.6 * t + 0.2)) / (2.0 * math.pi * 0.6)
    coarse = np.max(np.abs(Antiderivative(integrand, 0.0, 6.0, step_s=0.5)(t) - exact))
    fine = np.max(np.abs(Antiderivative(integrand, 0.0, 6.0, step_s=0.25)(t) - exact))
    assert 1e-3 * bound < coarse < bound
    assert coarse / fine == pytest.approx(64.0, rel=0.15)


def test_an_antiderivative_is_evaluated_point_by_point():
    integrand, breaks = _turning_walk()
    signal = Antiderivative(integrand, 1.0, 9.0, breakpoints_s=breaks)
    t = np.random.default_rng(1).uniform(0.0, 10.0, 500)
    whole = signal.evaluate(t)
    parts = [signal.evaluate(chunk) for chunk in np.array_split(t, 7)]
    for k in range(3):
        np.testing.assert_array_equal(np.concatenate([p[k] for p in parts]), whole[k])


def test_antiderivative_arguments_are_checked():
    integrand, _ = _turning_walk()
    with pytest.raises(OptionsError, match="needs finite start_s < stop_s; got start_s=2.0, stop_s=1.0"):
        Antiderivative(integrand, 2.0, 1.0)
    with pytest.raises(OptionsError, match="step_s must be a positive number of s; got 0.0"):
        Antiderivative(integrand, 0.0, 1.0, step_s=0.0)
    with pytest.raises(OptionsError, match="more than 10000000; take a longer step_s"):
        Antiderivative(integrand, 0.0, 1e6, step_s=1e-3)
    with pytest.raises(OptionsError, match="integrand must be a ScalarSignal; got 1.0"):
        Antiderivative(1.0, 0.0, 1.0)
    with pytest.raises(OptionsError, match="breakpoints_s must be finite"):
        Antiderivative(integrand, 0.0, 1.0, breakpoints_s=(float("nan"),))


def test_a_pulse_train_peaks_at_its_centres_and_vanishes_between_them():
    train = PulseTrain((1.0, 2.0, 3.5), (2e-3, -1e-3, 4e-3), 0.045)
    centres = np.array(train.centres_s)
    value, rate, curvature = train.evaluate(centres)
    np.testing.assert_allclose(value, train.amplitudes, rtol=1e-15)
    np.testing.assert_array_equal(rate, 0.0)
    np.testing.assert_allclose(curvature, -PULSE_PEAK_CURVATURE * value / 0.045**2, rtol=1e-13)
    # side lobes of 160/27 at |x| = 1/sqrt(3), the sign change at |x| = 1/3
    lobe = train.evaluate(1.0 + 0.045 / math.sqrt(3.0))[2][0]
    assert lobe * 0.045**2 / 2e-3 == pytest.approx(160.0 / 27.0, rel=1e-12)
    assert abs(train.evaluate(1.0 + 0.015)[2][0]) < 1e-9
    t = np.linspace(0.0, 4.0, 40_001)
    v, d, dd = train.evaluate(t)
    outside = np.min(np.abs(t[:, None] - centres[None, :]), axis=1) >= 0.045
    for part in (v, d, dd):
        np.testing.assert_array_equal(part[outside], 0.0)
    # no net change: the pulse's integral of the rate and of the curvature vanish
    assert abs(np.sum(d) * 1e-4) < 1e-12 and abs(np.sum(dd) * 1e-4) < 1e-9
    # derivatives: the curvature's next derivatives reach 240 a / w^4 = 1e5 per s^2, truncation < 2e-6
    inside = np.linspace(0.95, 1.05, 201)
    _check_derivatives(train, inside, 5e-6)


def test_pulse_train_arguments_are_checked():
    with pytest.raises(OptionsError, match="must not overlap: centres 1 and 1.05 s"):
        PulseTrain((1.0, 1.05), (1.0, 1.0), 0.045)
    with pytest.raises(OptionsError, match="one amplitude per centre; got 2 centres and 1 amplitudes"):
        PulseTrain((1.0, 2.0), (1.0,), 0.045)
    with pytest.raises(OptionsError, match="half_width_s must be a positive number of s; got 0"):
        PulseTrain((1.0,), (1.0,), 0)
    with pytest.raises(OptionsError, match="must be finite"):
        PulseTrain((float("nan"),), (1.0,), 0.1)
    empty = PulseTrain((), (), 0.1)
    np.testing.assert_array_equal(np.stack(empty.evaluate(np.linspace(0.0, 1.0, 5))), 0.0)


def _swinging_thigh():
    """A thigh turning through pi about the vertical while it swings and rolls (rates up to 3 rad/s),
    its hip bobbing and swaying, and the knee 0.45 m along it (a few cm off its axis)."""
    rotation = RotationProduct(
        axes=(E_Z, E_Y, E_X),
        angles=(
            hold_sequence([0.0, math.pi], [1.0], 2.0) + SinusoidSum((0.3,), (0.7,), (0.1,)),
            SinusoidSum((0.6, 0.1), (0.9, 2.7), (0.0, 1.0)),
            SinusoidSum((0.2,), (1.3,), (0.5,)),
        ),
        base=axis_angle_matrix(np.array([1.0, 2.0, 2.0]) / 3.0, 0.7),
    )
    bob, sway = SinusoidSum((0.05,), (1.8,), (0.0,)), SinusoidSum((0.02,), (0.9,), (1.0,))
    hip = VectorSignal((bob, sway, Constant(0.9)))
    return hip, rotation, BodyFixedPoint(hip, rotation, (0.45, -0.05, 0.1))


def test_a_body_fixed_point_has_the_derivatives_of_its_value():
    """Central differences at H_S = 1e-5 s err by H_S^2/6 max|p'''| = 5.9e-9 m/s and H_S^2/6 max|p''''|
    = 1.05e-7 m/s^2 (max|p'''| = 354 m/s^3 and max|p''''| = 6.3e3 m/s^4, from differencing the exact
    acceleration on a 0.1 ms grid); rounding adds eps |p| / H_S < 1e-10. Tolerances: twice the bound."""
    _, _, knee = _swinging_thigh()
    _, _, a = _check_derivatives(knee, np.linspace(0.0, 4.0, 401), 1.2e-8, 2.1e-7)
    assert np.max(np.linalg.norm(a, axis=1)) > 10.0  # a swing worth checking


def test_a_body_fixed_point_keeps_its_distance_and_moves_as_the_world_frame_formulas_say():
    """``p - o = R r`` at ``|r|``, ``p' - o' = W x (R r)`` and ``p'' - o'' = A x (R r) + W x (W x (R r))``
    with the world-frame rate ``W = R w`` and acceleration ``A = R dw``: to rounding."""
    hip, rotation, knee = _swinging_thigh()
    t = np.linspace(0.0, 4.0, 801)
    p, v, a = knee.evaluate(t)
    o, do, ddo = hip.evaluate(t)
    rot, w, dw = rotation.evaluate(t)
    lever = np.einsum("nij,j->ni", rot, knee.offset_m)
    world_rate, world_acceleration = np.einsum("nij,nj->ni", rot, w), np.einsum("nij,nj->ni", rot, dw)
    np.testing.assert_allclose(np.linalg.norm(p - o, axis=1), np.linalg.norm(knee.offset_m), rtol=1e-14)
    np.testing.assert_allclose(p - o, lever, rtol=0, atol=1e-15)
    np.testing.assert_allclose(v - do, cross(world_rate, lever), rtol=0, atol=1e-14)
    swing = cross(world_acceleration, lever) + cross(world_rate, cross(world_rate, lever))
    np.testing.assert_allclose(a - ddo, swing, rtol=0, atol=1e-13)


def test_a_point_of_a_point_chains_the_rotations():
    """An ankle 0.4 m down a shank hinged at the knee: ``p = o + R1 r1 + R2 r2``, with the derivatives
    of its value (max|p'''| = 635 m/s^3 and max|p''''| = 1.15e4 m/s^4, measured as for the knee: the
    truncation is 1.06e-8 m/s and 1.9e-7 m/s^2; the tolerances twice that)."""
    hip, thigh, knee = _swinging_thigh()
    flexion = SinusoidSum((0.5, 0.5), (0.0, 0.9), (math.pi / 2.0, 0.3))
    shank = RotationProduct(axes=(*thigh.axes, E_Z), angles=(*thigh.angles, flexion), base=thigh.base)
    ankle = BodyFixedPoint(knee, shank, (0.4, 0.0, 0.0))
    t = np.linspace(0.0, 4.0, 401)
    leg = thigh.evaluate(t)[0] @ knee.offset_m + shank.evaluate(t)[0] @ ankle.offset_m
    np.testing.assert_allclose(ankle.evaluate(t)[0] - hip.evaluate(t)[0], leg, rtol=0, atol=1e-15)
    _check_derivatives(ankle, t, 2.1e-8, 3.8e-7)


def test_a_point_at_the_origin_of_the_body_is_the_origin_exactly():
    hip, rotation, _ = _swinging_thigh()
    t = np.linspace(0.0, 4.0, 101)
    at_origin = BodyFixedPoint(hip, rotation, (0.0, 0.0, 0.0))
    for here, there in zip(at_origin.evaluate(t), hip.evaluate(t), strict=True):
        np.testing.assert_array_equal(here, there)


def test_body_fixed_point_arguments_are_checked():
    hip, rotation, _ = _swinging_thigh()
    with pytest.raises(OptionsError, match="origin must be a VectorSignal or a BodyFixedPoint; got 1.0"):
        BodyFixedPoint(1.0, rotation, (0.45, 0.0, 0.0))
    with pytest.raises(OptionsError, match="rotation must be a RotationProduct; got"):
        BodyFixedPoint(hip, np.eye(3), (0.45, 0.0, 0.0))
    for offset in ((0.45, 0.0), (float("nan"), 0.0, 0.0)):
        with pytest.raises(OptionsError, match="offset_m must be a finite vector of shape"):
            BodyFixedPoint(hip, rotation, offset)


def test_a_motion_takes_a_body_fixed_point_as_its_position_and_nothing_that_is_not_one():
    hip, rotation, _ = _swinging_thigh()
    knee = BodyFixedPoint(hip, rotation, (0.45, 0.0, 0.0))
    motion = Motion("knee", "", rotation, Constant(0.3), duration_s=2.0, position=knee)
    t = np.array([0.5, 1.0])
    np.testing.assert_array_equal(motion.evaluate(t).p, knee.evaluate(t)[0])
    with pytest.raises(OptionsError, match=r"position must be a VectorSignal or a BodyFixedPoint \(m\); got"):
        Motion("knee", "", rotation, Constant(0.3), duration_s=2.0, position=(0.0, 0.0, 0.0))
