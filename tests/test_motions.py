"""Tests of the trajectory building blocks and the named motions (design.trajectory, design.motions).

Derivative checks use central differences. For a step h the first difference
(f(t+h) - f(t-h)) / 2h has truncation error h^2/6 max|f'''| and rounding error about eps |f| / h.
With h = 1e-4 s and the smooth signals here (|f'''| well below 1e3 in their units) the truncation is
below 2e-6 and the rounding below 1e-11, so a tolerance of 1e-5 (times the signal's scale) is
safe and still catches any wrong factor or sign (errors of order |f'| or |f''|).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from design import trajectory as tr
from design.motions import MOTIONS, list_motions, make_motion, static_poses
from estimation.exceptions import OptionsError
from estimation.geometry import axis_angle_matrix

H_S = 1e-4
FD_TOL = 1e-5
PAPER_MOTIONS = [name for name in MOTIONS if name not in ("fast", "gait")]


def _first_difference(values_plus: np.ndarray, values_minus: np.ndarray, h: float) -> np.ndarray:
    return (values_plus - values_minus) / (2.0 * h)


def _check_signal(signal: tr.ScalarSignal, t: np.ndarray) -> None:
    v, d, dd = signal.evaluate(t)
    vp, dp, _ = signal.evaluate(t + H_S)
    vm, dm, _ = signal.evaluate(t - H_S)
    scale = 1.0 + np.max(np.abs(dd))
    np.testing.assert_allclose(_first_difference(vp, vm, H_S), d, rtol=0, atol=FD_TOL * scale)
    np.testing.assert_allclose(_first_difference(dp, dm, H_S), dd, rtol=0, atol=FD_TOL * scale)
    assert v.shape == d.shape == dd.shape == t.shape


def _log_rate(rot_minus: np.ndarray, rot_plus: np.ndarray, h: float) -> np.ndarray:
    """Body rate from log(R(t-h)' R(t+h)) / 2h; the h^2 terms cancel (error O(h^2))."""
    relative = np.einsum("nji,njk->nik", rot_minus, rot_plus)
    return Rotation.from_matrix(relative).as_rotvec() / (2.0 * h)


RNG_TIMES = np.random.default_rng(12345)
SIGNAL_TIMES = np.concatenate([RNG_TIMES.uniform(-1.0, 12.0, 40), [0.0, 1.0, 2.0, 5.0, 9.5]])

SIGNALS = {
    "constant": tr.Constant(1.5),
    "sinusoids": tr.SinusoidSum((0.3, -0.2), (0.4, 1.3), (0.1, 2.0), 0.5),
    "smoothstep": tr.SmoothStep(1.0, 3.5, -2.0),
    "window": tr.Window(0.5, 9.5, 2.0),
    "windowed_sum": tr.Window(0.0, 10.0, 1.5) * tr.SinusoidSum((0.5, 0.1), (0.3, 0.9), (0.0, 1.0)),
    "scaled_sum": 2.5 * tr.SmoothStep(0.0, 2.0) - tr.SinusoidSum((1.0,), (0.2,), (0.3,)) + 0.7,
    "product": tr.SinusoidSum((1.0,), (0.5,), (0.0,)) * tr.SinusoidSum((2.0,), (0.25,), (1.0,)),
    "hold_sequence": tr.hold_sequence([0.0, 1.0, -0.5, 0.2], [1.0, 4.0, 7.0], [2.0, 1.5, 2.5]),
}


@pytest.mark.parametrize("name", SIGNALS)
def test_signal_derivatives_match_finite_differences(name: str) -> None:
    _check_signal(SIGNALS[name], SIGNAL_TIMES)


def test_septic_smoothstep_is_c3_with_known_peak_slope() -> None:
    s, ds, dds = tr.septic_smoothstep(np.array([-1.0, 0.0, 0.5, 1.0, 2.0]))
    np.testing.assert_array_equal(s, [0.0, 0.0, 0.5, 1.0, 1.0])
    np.testing.assert_array_equal(ds[[0, 1, 3, 4]], 0.0)
    np.testing.assert_array_equal(dds[[0, 1, 3, 4]], 0.0)
    assert ds[2] == pytest.approx(tr.SMOOTHSTEP_MAX_SLOPE, rel=1e-15)
    # third derivative vanishes at the ends: s''(h) = 420 h^2 + O(h^3), so s''(h) / h -> 0
    h = 1e-4
    _, _, dds_near = tr.septic_smoothstep(np.array([h, 1.0 - h]))
    np.testing.assert_allclose(np.abs(dds_near), 420.0 * h * h, rtol=1e-3)


def test_window_is_exactly_zero_outside_and_one_on_plateau() -> None:
    window = tr.Window(2.0, 10.0, 1.5)
    v, d, dd = window.evaluate(np.array([0.0, 2.0, 4.0, 8.0, 10.0, 11.0]))
    np.testing.assert_array_equal(v, [0.0, 0.0, 1.0, 1.0, 0.0, 0.0])
    np.testing.assert_array_equal(d, 0.0)
    np.testing.assert_array_equal(dd, 0.0)


@pytest.mark.parametrize(
    "factory",
    [
        lambda: tr.Window(0.0, 1.0, 0.6),
        lambda: tr.SmoothStep(2.0, 1.0),
        lambda: tr.SinusoidSum((1.0, 2.0), (0.1,), (0.0, 0.0)),
        lambda: tr.SinusoidSum((1.0,), (-0.1,), (0.0,)),
        lambda: tr.hold_sequence([0.0, 1.0], [1.0, 2.0], 1.0),
        lambda: tr.RotationProduct(axes=[(1.0, 0.0, 0.0)], angles=()),
        lambda: tr.RotationProduct(axes=[(0.0, 0.0, 0.0)], angles=(tr.Constant(),)),
        lambda: tr.RotationProduct(axes=[tr.E_X], angles=(tr.Constant(),), base=-np.eye(3)),
    ],
)
def test_building_blocks_reject_bad_arguments(factory) -> None:
    with pytest.raises(OptionsError):
        factory()


def _random_product(seed: int) -> tr.RotationProduct:
    rng = np.random.default_rng(seed)
    axes = rng.standard_normal((4, 3))
    angles = tuple(
        tr.SinusoidSum(
            tuple(rng.uniform(0.2, 1.0, 2)), tuple(rng.uniform(0.1, 0.6, 2)), tuple(rng.uniform(0, 6, 2))
        )
        + rng.uniform(-1, 1)
        for _ in range(4)
    )
    base = Rotation.random(random_state=seed).as_matrix()
    return tr.RotationProduct(axes=axes, angles=angles, base=base)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rotation_product_rate_and_acceleration_are_exact(seed: int) -> None:
    product = _random_product(seed)
    t = np.random.default_rng(seed).uniform(0.0, 10.0, 25)
    rot, rate, acc = product.evaluate(t)
    rot_p, rate_p, _ = product.evaluate(t + H_S)
    rot_m, rate_m, _ = product.evaluate(t - H_S)
    np.testing.assert_allclose(
        np.einsum("nji,njk->nik", rot, rot), np.broadcast_to(np.eye(3), rot.shape), atol=1e-14
    )
    np.testing.assert_allclose(_log_rate(rot_m, rot_p, H_S), rate, atol=FD_TOL)
    np.testing.assert_allclose(_first_difference(rate_p, rate_m, H_S), acc, atol=FD_TOL)


def test_rotation_product_matches_direct_matrix_product() -> None:
    product = _random_product(7)
    t = np.array([0.3, 4.2])
    rot, _, _ = product.evaluate(t)
    for n, time in enumerate(t):
        direct = product.base.copy()
        for axis, angle in zip(product.axes, product.angles, strict=True):
            direct = direct @ Rotation.from_rotvec(axis * angle(time)[0]).as_matrix()
        np.testing.assert_allclose(rot[n], direct, atol=1e-14)


# ----------------------------------------------------------------------------------------------------
# named motions


@pytest.fixture(scope="module")
def motions() -> dict[str, tr.Motion]:
    return {name: make_motion(name, seed=0) for name in MOTIONS}


def _grid(motion: tr.Motion, step_s: float = 0.01) -> np.ndarray:
    return np.arange(0.0, motion.total_duration_s + step_s / 2, step_s)


@pytest.mark.parametrize("name", list(MOTIONS))
def test_motion_is_exactly_at_rest_during_rest_phases(name: str, motions) -> None:
    motion = motions[name]
    t = _grid(motion)
    state = motion.evaluate(t)
    rest = motion.rest_mask(t)
    assert rest.sum() >= 2 * int(motion.rest_s / 0.01) - 2
    for field in ("omega1_b", "domega1_b", "alpha_dot", "alpha_ddot", "p_dot", "p_ddot"):
        np.testing.assert_array_equal(getattr(state, field)[rest], 0.0, err_msg=field)
    _, omega2, domega2 = state.segment2()
    np.testing.assert_array_equal(omega2[rest], 0.0)
    np.testing.assert_array_equal(domega2[rest], 0.0)
    before = t <= motion.rest_s
    np.testing.assert_array_equal(state.R1[before], np.broadcast_to(state.R1[0], state.R1[before].shape))
    # and it does move in between
    assert np.max(np.linalg.norm(state.omega1_b, axis=1) + np.abs(state.alpha_dot)) > 0.3


@pytest.mark.parametrize("name", list(MOTIONS))
def test_motion_derivatives_match_finite_differences(name: str, motions) -> None:
    motion = motions[name]
    t = np.random.default_rng(3).uniform(motion.rest_s - 1.0, motion.rest_s + motion.duration_s, 30)
    s, sp, sm = motion.evaluate(t), motion.evaluate(t + H_S), motion.evaluate(t - H_S)
    scale = 1.0 + np.max(np.abs(s.domega1_b)) + np.max(np.abs(s.alpha_ddot)) + np.max(np.abs(s.p_ddot))
    tol = FD_TOL * scale
    np.testing.assert_allclose(_log_rate(sm.R1, sp.R1, H_S), s.omega1_b, atol=tol)
    np.testing.assert_allclose(_first_difference(sp.omega1_b, sm.omega1_b, H_S), s.domega1_b, atol=tol)
    np.testing.assert_allclose(_first_difference(sp.alpha, sm.alpha, H_S), s.alpha_dot, atol=tol)
    np.testing.assert_allclose(_first_difference(sp.alpha_dot, sm.alpha_dot, H_S), s.alpha_ddot, atol=tol)
    np.testing.assert_allclose(_first_difference(sp.p, sm.p, H_S), s.p_dot, atol=tol)
    np.testing.assert_allclose(_first_difference(sp.p_dot, sm.p_dot, H_S), s.p_ddot, atol=tol)
    rot2, omega2, domega2 = s.segment2()
    rot2_p, omega2_p, _ = sp.segment2()
    rot2_m, omega2_m, _ = sm.segment2()
    np.testing.assert_allclose(_log_rate(rot2_m, rot2_p, H_S), omega2, atol=tol)
    np.testing.assert_allclose(_first_difference(omega2_p, omega2_m, H_S), domega2, atol=tol)
    # the hinge axis has the same world direction for both segments
    j = motion.joint_axis
    np.testing.assert_allclose(s.R1 @ j, rot2 @ j, atol=1e-14)


@pytest.mark.parametrize("name", PAPER_MOTIONS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_paper_motions_keep_rates_below_2_rad_s(name: str, seed: int) -> None:
    motion = make_motion(name, seed=seed)
    state = motion.evaluate(_grid(motion, 0.005))
    _, omega2, _ = state.segment2()
    assert np.max(np.linalg.norm(state.omega1_b, axis=1)) < 2.0
    assert np.max(np.linalg.norm(omega2, axis=1)) < 2.0


@pytest.mark.parametrize("seed", [0, 1])
def test_fast_motion_reaches_its_peak_rate(seed: int) -> None:
    motion = make_motion("fast", seed=seed)
    state = motion.evaluate(_grid(motion, 0.002))
    _, omega2, _ = state.segment2()
    peak = max(np.max(np.linalg.norm(state.omega1_b, axis=1)), np.max(np.linalg.norm(omega2, axis=1)))
    assert 8.0 < peak < 10.0
    assert np.max(np.linalg.norm(state.p_ddot, axis=1)) > 2.0


def test_fixed_motion_keeps_joint_angle_constant(motions) -> None:
    state = motions["fixed"].evaluate(_grid(motions["fixed"]))
    np.testing.assert_array_equal(state.alpha, state.alpha[0])
    np.testing.assert_array_equal(state.alpha_dot, 0.0)
    # several axes: the rotation axis of segment 1 wanders
    moving = np.linalg.norm(state.omega1_b, axis=1) > 0.2
    directions = state.omega1_b[moving] / np.linalg.norm(state.omega1_b[moving], axis=1)[:, None]
    assert np.linalg.svd(directions, compute_uv=False)[2] > 0.1 * np.sqrt(moving.sum())


def test_vertical_plane_keeps_axis_horizontal_and_rates_parallel(motions) -> None:
    motion = motions["vertical_plane"]
    state = motion.evaluate(_grid(motion))
    j = motion.joint_axis
    _, omega2, _ = state.segment2()
    assert np.max(np.abs((state.R1 @ j)[:, 2])) < 1e-12
    assert np.max(np.linalg.norm(np.cross(state.omega1_b, j), axis=1)) < 1e-12
    assert np.max(np.linalg.norm(np.cross(omega2, j), axis=1)) < 1e-12
    # the rate ratio varies (a constant ratio would leave infinitely many solutions, docs/theory.md, R4)
    both = (np.abs(state.omega1_b @ j) > 0.2) & (np.abs(omega2 @ j) > 0.2)
    ratio = (state.omega1_b @ j)[both] / (omega2 @ j)[both]
    assert np.ptp(ratio) > 1.0


def _single_segment_phases(omega1: np.ndarray, omega2: np.ndarray) -> tuple[int, int]:
    n1 = np.linalg.norm(omega1, axis=1)
    n2 = np.linalg.norm(omega2, axis=1)
    only1 = int(np.sum((n2 == 0.0) & (n1 > 0.2)))
    only2 = int(np.sum((n1 == 0.0) & (n2 > 0.2)))
    return only1, only2


@pytest.mark.parametrize("name", ["horizontal_plane_sequential", "sequential_tilted"])
def test_sequential_motions_have_single_segment_phases(name: str, motions) -> None:
    motion = motions[name]
    state = motion.evaluate(_grid(motion))
    _, omega2, _ = state.segment2()
    only1, only2 = _single_segment_phases(state.omega1_b, omega2)
    assert only1 > 500 and only2 > 500  # more than 5 s each at 100 Hz
    j = motion.joint_axis
    tilt_deg = np.degrees(np.arccos(np.clip((state.R1 @ j)[:, 2], -1.0, 1.0)))
    if name == "horizontal_plane_sequential":
        assert np.max(tilt_deg) < 1e-6
        np.testing.assert_allclose(state.R1 @ j - [0.0, 0.0, 1.0], 0.0, atol=1e-12)
    else:
        assert 25.0 < np.min(tilt_deg) and np.max(tilt_deg) < 50.0
        assert np.ptp(tilt_deg) > 1.0


def test_static_poses_hold_well_separated_poses_of_rank_5(motions) -> None:
    motion = motions["static_poses"]
    t = _grid(motion)
    state = motion.evaluate(t)
    _, omega2, _ = state.segment2()
    still = (np.linalg.norm(state.omega1_b, axis=1) == 0.0) & (np.linalg.norm(omega2, axis=1) == 0.0)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
    holds = [(a, b) for a, b in zip(edges[0::2], edges[1::2], strict=True) if (b - a) * 0.01 >= 1.0]
    assert len(holds) >= 6
    mid = np.array([(a + b) // 2 for a, b in holds])
    up = np.array([0.0, 0.0, 1.0])
    hinge = axis_angle_matrix(motion.joint_axis, state.alpha[mid])
    gravity1 = np.einsum("nji,j->ni", state.R1[mid], up)
    gravity2 = np.einsum("nji,nj->ni", hinge, gravity1)
    cosines = np.clip(gravity1 @ gravity1.T, -1.0, 1.0)
    separation = np.degrees(np.arccos(cosines[np.triu_indices(len(mid), 1)]))
    assert np.min(separation) > 15.0
    sv = np.linalg.svd(np.hstack([gravity1, -gravity2]), compute_uv=False)
    assert sv[4] / sv[0] > 0.05  # docs/theory.md, R2: rank 5 ...
    assert sv[5] / sv[0] < 1e-12  # ... with the true axis pair in the kernel


def test_static_poses_rejects_too_short_duration() -> None:
    with pytest.raises(OptionsError, match="too short"):
        static_poses(duration_s=5.0)


@pytest.mark.parametrize("name", list(MOTIONS))
def test_motion_is_deterministic_in_its_seed(name: str) -> None:
    t = np.linspace(0.0, 50.0, 200)
    a, b, c = (make_motion(name, seed=s).evaluate(t) for s in (5, 5, 6))
    for field in ("R1", "omega1_b", "alpha", "p"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert not np.array_equal(a.R1, c.R1)


@pytest.mark.parametrize("name", list(MOTIONS))
def test_make_motion_passes_duration_and_zero_rest(name: str) -> None:
    duration = 36.0 if name == "static_poses" else 16.0
    motion = make_motion(name, duration_s=duration, rest_s=0.0, seed=1)
    assert motion.duration_s == duration and motion.rest_s == 0.0
    assert motion.total_duration_s == duration
    assert not motion.rest_mask(np.array([0.0, duration])).any()
    state = motion.evaluate(np.array([0.0, duration]))
    np.testing.assert_array_equal(state.omega1_b, 0.0)


def test_unknown_motion_names_the_valid_ones() -> None:
    with pytest.raises(OptionsError) as info:
        make_motion("walking")
    for name in MOTIONS:
        assert name in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"duration_s": -1.0}, "duration_s"),
        ({"duration_s": float("nan")}, "duration_s"),
        ({"rest_s": -0.5}, "rest_s"),
    ],
)
def test_make_motion_rejects_bad_times(kwargs: dict, field: str) -> None:
    with pytest.raises(OptionsError, match=field):
        make_motion("random_3d", **kwargs)


def test_list_motions_covers_registry() -> None:
    listed = list_motions()
    assert [name for name, _ in listed] == list(MOTIONS)
    assert all(len(description) > 20 for _, description in listed)
    for name, description in listed:
        assert make_motion(name).description == description


def test_motion_validates_joint_axis() -> None:
    rotation = tr.RotationProduct(axes=[tr.E_Z], angles=(tr.Constant(),))
    with pytest.raises(OptionsError, match="joint_axis"):
        tr.Motion("m", "", rotation, tr.Constant(), 1.0, joint_axis=(0.0, 0.0, 0.0))
    motion = tr.Motion("m", "", rotation, tr.Constant(), 1.0, joint_axis=(0.0, 2.0, 0.0))
    np.testing.assert_array_equal(motion.joint_axis, [0.0, 1.0, 0.0])


def test_axis_angle_matrix_matches_scipy_and_premultiplies() -> None:
    rng = np.random.default_rng(11)
    axis = rng.standard_normal(3)
    angles = np.concatenate([[0.0, np.pi, -np.pi / 2], rng.uniform(-4.0, 4.0, 50)])
    got = axis_angle_matrix(axis, angles)
    unit = axis / np.linalg.norm(axis)
    expected = Rotation.from_rotvec(angles[:, None] * unit).as_matrix()
    np.testing.assert_allclose(got, expected, atol=1e-15)
    np.testing.assert_array_equal(got[0], np.eye(3))  # a zero angle gives the identity exactly
    left = Rotation.from_rotvec(rng.standard_normal(3)).as_matrix()
    np.testing.assert_allclose(axis_angle_matrix(axis, angles, left=left), left @ got, atol=1e-15)
    assert axis_angle_matrix(axis, 0.3).shape == (3, 3)


def test_product_kinematics_base_rotates_the_orientation_only() -> None:
    from design.kinematics import product_kinematics

    rng = np.random.default_rng(12)
    axes = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.6, 0.8]])
    angles = [tuple(rng.standard_normal(40) for _ in range(3)) for _ in range(3)]
    base = Rotation.from_rotvec([0.2, -0.4, 0.9]).as_matrix()
    rot, rate, acc = product_kinematics(axes, angles)
    rot_b, rate_b, acc_b = product_kinematics(axes, angles, base=base)
    np.testing.assert_allclose(rot_b, base @ rot, atol=1e-15)
    np.testing.assert_allclose(rate_b, rate, atol=1e-15)
    np.testing.assert_allclose(acc_b, acc, atol=1e-15)
    # the orientation is the product of the elementary rotations, left to right
    product = np.eye(3)
    for axis, (theta, _, _) in zip(axes, angles, strict=True):
        product = product @ axis_angle_matrix(axis, theta[7])
    np.testing.assert_allclose(rot[7], product, atol=1e-15)
