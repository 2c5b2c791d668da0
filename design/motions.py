"""The named hinge-joint motions (generators of :class:`design.trajectory.Motion`) and a registry.

Every generator uses the hinge axis ``JOINT_AXIS_SEGMENT = [0, 0, 1]`` in both segment frames and
the geometry: segment 1 points from the joint along its -x axis, segment 2 along its +x axis
(straight at ``alpha = 0``). Each takes ``duration_s`` (the moving part), ``rest_s`` (exact rest
before and after; 0 is allowed) and ``seed`` (its only source of randomness), and keeps both
segments' angular rates below ``max_rate_rad_s`` (default 1.8 rad/s, below the paper's 2 rad/s;
``fast`` peaks at 9 rad/s, ``gait`` (:mod:`design.gait`) at 4.0-4.7 (thigh) and 6.2-7.3 rad/s (shank)).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Iterator, Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from design.gait import GAIT_DESCRIPTION, gait
from design.seeding import check_seed
from design.trajectory import (
    E_X,
    E_Y,
    E_Z,
    JOINT_AXIS_SEGMENT,
    SMOOTHSTEP_MAX_SLOPE,
    Constant,
    Motion,
    MotionState,
    RotationProduct,
    ScalarSignal,
    SinusoidSum,
    VectorSignal,
    Window,
    check_timing,
    hold_sequence,
)
from estimation.exceptions import OptionsError
from estimation.geometry import axis_angle_matrix, random_rotation

__all__ = [
    "JOINT_AXIS_SEGMENT",
    "MOTIONS",
    "Motion",
    "MotionState",
    "fast",
    "fixed",
    "gait",
    "horizontal_plane_sequential",
    "list_motions",
    "make_motion",
    "motion_timing",
    "random_3d",
    "sequential_tilted",
    "static_poses",
    "vertical_plane",
]

#: Default length of the moving part in s (the paper's trials: about 40 s of motion).
DEFAULT_DURATION_S = 40.0

#: Default rest before and after the motion in s (the paper: about 10 s).
DEFAULT_REST_S = 10.0

#: Default bound on both segments' angular rates for the slow (paper) motions, rad/s.
DEFAULT_MAX_RATE_RAD_S = 1.8

#: Time step of the grid on which the rate bound is enforced, s.
_RATE_GRID_S = 0.002

#: Points of that grid evaluated at once. The grid has 5 points per sample at 100 Hz, and a probe of
#: the fast motion costs about 0.6 kB per point (the rate bound about 0.15 kB), so this bounds the
#: memory of building a motion to about 30 MB at any length (unchunked, a 13.9 h motion took 3.4 GB,
#: and 15 GB for ``fast``). The chunks change no value: every point is evaluated on its own.
_RATE_GRID_CHUNK = 50_000

#: Rescaling steps that make the fast motion's peak rate match its target.
_PEAK_ITERATIONS = 4


# ------------------------------------------------------------------------------------------------
# helpers


def _check_positive(name: str, value: float) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
        raise OptionsError(f"{name} must be a positive number; got {value!r}")
    return float(value)


def _check_band(name: str, band: tuple[float, float]) -> tuple[float, float]:
    low, high = (float(v) for v in band)
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 < low <= high):
        raise OptionsError(f"{name} must be (low, high) in Hz with 0 < low <= high; got {band!r}")
    return low, high


def _random_sum(
    rng: np.random.Generator, n_terms: int, band_hz: tuple[float, float], reference_s: float
) -> SinusoidSum:
    """Random sinusoids with frequencies in ``band_hz`` and rate contributions of similar size."""
    freqs = rng.uniform(band_hz[0], band_hz[1], n_terms)
    amplitudes = rng.uniform(0.5, 1.0, n_terms) / (2.0 * np.pi * freqs)
    phases = rng.uniform(0.0, 2.0 * np.pi, n_terms)
    return SinusoidSum(tuple(amplitudes), tuple(freqs), tuple(phases), reference_s)


def _rate_grid(start_s: float, stop_s: float) -> Iterator[np.ndarray]:
    """The points of ``np.arange(start_s, stop_s + _RATE_GRID_S, _RATE_GRID_S)``, in chunks.

    At most ``_RATE_GRID_CHUNK`` points at a time, each exactly the value ``np.arange`` gives it
    (``start``, ``start + step``, then ``start + i ((start + step) - start)``, as NumPy fills a
    range), so a maximum over the chunks is the maximum over the whole grid, bit for bit.

    Parameters
    ----------
    start_s, stop_s : float
        First point and end of the grid, s.

    Yields
    ------
    ndarray, shape (M,)
        Consecutive grid points, s (``M <= _RATE_GRID_CHUNK``).
    """
    start, step = float(start_s), _RATE_GRID_S
    size = max(0, math.ceil((float(stop_s) + step - start) / step))
    delta = (start + step) - start
    for lo in range(0, size, _RATE_GRID_CHUNK):
        hi = min(size, lo + _RATE_GRID_CHUNK)
        grid = start + np.arange(lo, hi, dtype=np.float64) * delta
        if lo <= 1 < hi:
            grid[1 - lo] = start + step
        yield grid


def _rate_scale(moving: list[ScalarSignal], max_rate_rad_s: float, start_s: float, stop_s: float) -> float:
    """Factor that makes ``sum_k |d/dt moving_k|`` peak at ``max_rate_rad_s`` on a fine grid.

    Since ``|w1| <= sum |theta_k'|`` and ``|w2| <= |w1| + |alpha'|``, passing every segment-1 angle
    and the joint angle bounds the angular rates of both segments. The grid (step ``_RATE_GRID_S``)
    is evaluated in chunks (:func:`_rate_grid`), so the memory does not grow with the motion.
    """
    peak = 0.0
    for grid in _rate_grid(start_s, stop_s):
        bound = sum(np.abs(signal.evaluate(grid)[1]) for signal in moving)
        peak = max(peak, float(np.max(bound)))
    return max_rate_rad_s / peak if peak > 0.0 else 1.0


def _window(rest_s: float, duration_s: float, ramp_s: float) -> Window:
    return Window(rest_s, rest_s + duration_s, min(ramp_s, duration_s / 4.0))


def _rot(axis: tuple[float, float, float], angle_rad: float) -> np.ndarray:
    return axis_angle_matrix(np.asarray(axis), angle_rad)


# ------------------------------------------------------------------------------------------------
# generators

_DESCRIPTIONS = {
    "fixed": "joint angle constant, segment 1 rotates about several axes: both segments move "
    "as one rigid body (docs/theory.md, R1: not identifiable)",
    "vertical_plane": "simultaneous swing of both segments in a vertical plane, axis horizontal, "
    "varying rate ratio (docs/theory.md, R4: unique up to sign pairing)",
    "horizontal_plane_sequential": "axis vertical; segment 1 alone, then segment 2 alone, "
    "repeated (docs/theory.md, R3, paper's third experiment: unique)",
    "sequential_tilted": "sequential single-segment rotations, axis tilted ~35 deg from vertical, "
    "tilt changing between phases (docs/theory.md, R3: unique)",
    "static_poses": "slow transitions between 8 well-separated static poses "
    "(docs/theory.md, R2: rank 5, unique)",
    "random_3d": "rich random 3D rotation of segment 1 plus joint-angle motion and small "
    "translation (unique)",
    "fast": "fast random 3D motion, rates up to 9 rad/s: the accelerometer constraint h2 breaks "
    "at large lever arms",
    "gait": GAIT_DESCRIPTION,
}


def fixed(
    duration_s: float = DEFAULT_DURATION_S,
    rest_s: float = DEFAULT_REST_S,
    seed: int = 0,
    *,
    max_rate_rad_s: float = DEFAULT_MAX_RATE_RAD_S,
    joint_angle_rad: float = 0.8,
) -> Motion:
    """Rigid-body motion: segment 1 rotates about three axes, the joint angle stays constant.

    Illustrates docs/theory.md, R1: the segments do not move relative to each other, so the axis is not
    identifiable.

    Parameters
    ----------
    duration_s : float, default 40
        Moving part in s.
    rest_s : float, default 10
        Rest before and after in s.
    seed : int, default 0
        Seeds the random sinusoids and the heading.
    max_rate_rad_s : float, default 1.8
        Bound on the angular rate of both segments, rad/s.
    joint_angle_rad : float, default 0.8
        The constant joint angle in rad.
    """
    check_timing(duration_s, rest_s)
    max_rate_rad_s = _check_positive("max_rate_rad_s", max_rate_rad_s)
    rng = np.random.default_rng(seed)
    window = _window(rest_s, duration_s, 2.0)
    moving = [window * _random_sum(rng, 3, (0.1, 0.35), rest_s) for _ in range(3)]
    c = _rate_scale(moving, max_rate_rad_s, rest_s, rest_s + duration_s)
    rotation = RotationProduct(
        axes=(E_Z, E_Y, E_X),
        angles=tuple(c * m for m in moving),
        base=_rot(E_Z, rng.uniform(-np.pi, np.pi)),
    )
    return Motion(
        name="fixed",
        description=_DESCRIPTIONS["fixed"],
        rotation=rotation,
        joint_angle=Constant(float(joint_angle_rad)),
        duration_s=float(duration_s),
        rest_s=float(rest_s),
        parameters={
            "seed": seed,
            "max_rate_rad_s": max_rate_rad_s,
            "joint_angle_rad": joint_angle_rad,
        },
    )


def vertical_plane(
    duration_s: float = DEFAULT_DURATION_S,
    rest_s: float = DEFAULT_REST_S,
    seed: int = 0,
    *,
    max_rate_rad_s: float = DEFAULT_MAX_RATE_RAD_S,
    joint_angle_rad: float = 1.2,
) -> Motion:
    """Simultaneous planar motion in a vertical plane; the hinge axis stays horizontal.

    Segment 1 swings about the (horizontal) hinge axis while the joint angle changes at the same
    time; the two use different random frequencies, so the rate ratio ``|w1| / |w2|`` varies.
    Illustrates docs/theory.md, R4 (and the paper's second experiment): unique up to sign pairing, since
    ``j'a = 0``.

    Parameters
    ----------
    duration_s, rest_s, seed, max_rate_rad_s
        As for :func:`fixed`.
    joint_angle_rad : float, default 1.2
        Joint angle at rest in rad (the motion oscillates about it).
    """
    check_timing(duration_s, rest_s)
    max_rate_rad_s = _check_positive("max_rate_rad_s", max_rate_rad_s)
    rng = np.random.default_rng(seed)
    window = _window(rest_s, duration_s, 2.0)
    swing = window * _random_sum(rng, 2, (0.1, 0.3), rest_s)
    bend = window * _random_sum(rng, 2, (0.15, 0.35), rest_s)
    c = _rate_scale([swing, bend], max_rate_rad_s, rest_s, rest_s + duration_s)
    # base maps the segment z axis (the hinge) to a horizontal world direction with a random heading
    base = _rot(E_Z, rng.uniform(-np.pi, np.pi)) @ _rot(E_X, -np.pi / 2.0)
    rotation = RotationProduct(axes=(E_Z,), angles=(c * swing + rng.uniform(-0.5, 0.5),), base=base)
    return Motion(
        name="vertical_plane",
        description=_DESCRIPTIONS["vertical_plane"],
        rotation=rotation,
        joint_angle=c * bend + float(joint_angle_rad),
        duration_s=float(duration_s),
        rest_s=float(rest_s),
        parameters={
            "seed": seed,
            "max_rate_rad_s": max_rate_rad_s,
            "joint_angle_rad": joint_angle_rad,
        },
    )


def _sequential(
    name: str,
    duration_s: float,
    rest_s: float,
    seed: int,
    max_rate_rad_s: float,
    joint_angle_rad: float,
    n_repeats: int,
    pause_s: float,
    tilt_deg: float,
    tilt_variation_deg: float,
) -> Motion:
    check_timing(duration_s, rest_s)
    max_rate_rad_s = _check_positive("max_rate_rad_s", max_rate_rad_s)
    if not (isinstance(n_repeats, int) and n_repeats >= 1):
        raise OptionsError(f"n_repeats must be a positive integer; got {n_repeats!r}")
    if not (math.isfinite(pause_s) and pause_s >= 0.0):
        raise OptionsError(f"pause_s must be a non-negative number of seconds; got {pause_s!r}")
    n_phases = 2 * n_repeats
    phase_s = (duration_s - (n_phases - 1) * pause_s) / n_phases
    if phase_s < 2.0:
        raise OptionsError(
            f"duration_s={duration_s!r} is too short for {n_phases} phases of at least 2 s with "
            f"pause_s={pause_s!r}; use at least {n_phases * 2.0 + (n_phases - 1) * pause_s:g} s"
        )
    rng = np.random.default_rng(seed)
    starts = [rest_s + k * (phase_s + pause_s) for k in range(n_phases)]
    parts = [
        Window(s, s + phase_s, min(2.0, phase_s / 4.0)) * _random_sum(rng, 2, (0.2, 0.35), s) for s in starts
    ]
    segment1 = sum(parts[0::2], Constant())  # phases 0, 2, ...: only segment 1 rotates
    segment2 = sum(parts[1::2], Constant())  # phases 1, 3, ...: only segment 2 rotates
    c = _rate_scale([segment1, segment2], max_rate_rad_s, rest_s, rest_s + duration_s)
    theta1 = c * segment1
    # R2 = R1 Rot(z, alpha) = B Rot(z, theta1 + alpha): alpha = alpha0 + theta2 - theta1 keeps
    # segment 2 still while segment 1 moves, and R1 is constant while theta2 moves.
    alpha = float(joint_angle_rad) + c * segment2 - theta1
    heading = _rot(E_Z, rng.uniform(-np.pi, np.pi))
    if tilt_deg == 0.0 and tilt_variation_deg == 0.0:
        rotation = RotationProduct(axes=(E_Z,), angles=(theta1,), base=heading)
    else:
        tilts = np.deg2rad(tilt_deg + tilt_variation_deg * rng.uniform(-1.0, 1.0, n_phases))
        tilts[0] = np.deg2rad(tilt_deg)
        switches = [s + phase_s for s in starts[:-1]]
        tilt = hold_sequence(tilts, switches, pause_s) if pause_s > 0.0 else Constant(tilts[0])
        rotation = RotationProduct(axes=(E_X, E_Z), angles=(tilt, theta1), base=heading)
    return Motion(
        name=name,
        description=_DESCRIPTIONS[name],
        rotation=rotation,
        joint_angle=alpha,
        duration_s=float(duration_s),
        rest_s=float(rest_s),
        parameters={
            "seed": seed,
            "max_rate_rad_s": max_rate_rad_s,
            "joint_angle_rad": joint_angle_rad,
            "n_repeats": n_repeats,
            "pause_s": pause_s,
            "tilt_deg": tilt_deg,
            "tilt_variation_deg": tilt_variation_deg,
        },
    )


def horizontal_plane_sequential(
    duration_s: float = DEFAULT_DURATION_S,
    rest_s: float = DEFAULT_REST_S,
    seed: int = 0,
    *,
    max_rate_rad_s: float = DEFAULT_MAX_RATE_RAD_S,
    joint_angle_rad: float = 1.0,
    n_repeats: int = 2,
    pause_s: float = 1.0,
) -> Motion:
    """Sequential motion in a horizontal plane: the hinge axis stays vertical.

    The moving part is ``2 n_repeats`` phases separated by still pauses: in even phases only segment
    1 rotates about the axis (the joint angle changes so that segment 2 stays still, ``alpha =
    -theta1``), in odd phases only segment 2 rotates (segment 1 still). Illustrates docs/theory.md, R3 and
    the paper's third experiment: unique, since the axis is not horizontal.

    Parameters
    ----------
    duration_s, rest_s, seed, max_rate_rad_s
        As for :func:`fixed`.
    joint_angle_rad : float, default 1.0
        Joint angle at rest in rad.
    n_repeats : int, default 2
        Number of (segment 1, segment 2) phase pairs.
    pause_s : float, default 1
        Still time between phases in s.
    """
    return _sequential(
        "horizontal_plane_sequential",
        duration_s,
        rest_s,
        seed,
        max_rate_rad_s,
        joint_angle_rad,
        n_repeats,
        pause_s,
        0.0,
        0.0,
    )


def sequential_tilted(
    duration_s: float = DEFAULT_DURATION_S,
    rest_s: float = DEFAULT_REST_S,
    seed: int = 0,
    *,
    max_rate_rad_s: float = DEFAULT_MAX_RATE_RAD_S,
    joint_angle_rad: float = 1.0,
    n_repeats: int = 2,
    pause_s: float = 1.5,
    tilt_deg: float = 35.0,
    tilt_variation_deg: float = 5.0,
) -> Motion:
    """Sequential single-segment motion with the hinge axis tilted from the vertical.

    Like :func:`horizontal_plane_sequential`, but the axis is tilted by ``tilt_deg`` about a
    horizontal direction; during each pause the tilt changes smoothly (both segments rotate
    together) to ``tilt_deg + U(-1, 1) tilt_variation_deg``. The accelerometer sees the axis (``j'a
    != 0``), so the solution is unique (docs/theory.md, R3).

    Parameters
    ----------
    duration_s, rest_s, seed, max_rate_rad_s, joint_angle_rad, n_repeats
        As for :func:`horizontal_plane_sequential`.
    pause_s : float, default 1.5
        Time between phases in s, during which the tilt changes.
    tilt_deg : float, default 35
        Tilt of the axis from the vertical at rest, degrees.
    tilt_variation_deg : float, default 5
        Largest change of the tilt between phases, degrees.
    """
    return _sequential(
        "sequential_tilted",
        duration_s,
        rest_s,
        seed,
        max_rate_rad_s,
        joint_angle_rad,
        n_repeats,
        pause_s,
        tilt_deg,
        tilt_variation_deg,
    )


#: Base poses (tilt about y, tilt about x, joint angle), degrees; the seed adds up to +-5 deg.
_POSES_DEG = np.array(
    [
        [0.0, 0.0, 30.0],
        [40.0, 0.0, 90.0],
        [-30.0, 35.0, 60.0],
        [20.0, -45.0, 120.0],
        [-45.0, -20.0, 20.0],
        [10.0, 50.0, 100.0],
        [50.0, 30.0, 45.0],
        [-20.0, -40.0, 80.0],
        [35.0, -15.0, 10.0],
        [-50.0, 10.0, 110.0],
        [0.0, 60.0, 70.0],
        [25.0, 25.0, 135.0],
    ]
)


def static_poses(
    duration_s: float = DEFAULT_DURATION_S,
    rest_s: float = DEFAULT_REST_S,
    seed: int = 0,
    *,
    n_poses: int = 8,
    max_rate_rad_s: float = DEFAULT_MAX_RATE_RAD_S,
    min_hold_s: float = 1.0,
) -> Motion:
    """Slow movement through ``n_poses`` well-separated static poses.

    Segment 1 tilts about two horizontal axes and the joint angle changes between holds (septic
    transitions, each as long as the rate bound requires; the remaining time is split evenly into
    holds). The first pose is held during the rest before, the last during the rest after.
    Illustrates docs/theory.md, R2: the accelerometer rows of the holds have rank 5, so the axes are unique.

    Parameters
    ----------
    duration_s, rest_s, seed
        As for :func:`fixed`.
    n_poses : int, default 8
        Number of poses, 6 to 12.
    max_rate_rad_s : float, default 1.8
        Bound on both segments' angular rates during transitions, rad/s.
    min_hold_s : float, default 1
        Shortest hold in s; a too short ``duration_s`` raises.
    """
    check_timing(duration_s, rest_s)
    max_rate_rad_s = _check_positive("max_rate_rad_s", max_rate_rad_s)
    if not (isinstance(n_poses, int) and 6 <= n_poses <= len(_POSES_DEG)):
        raise OptionsError(f"n_poses must be an integer from 6 to {len(_POSES_DEG)}; got {n_poses!r}")
    rng = np.random.default_rng(seed)
    poses = np.deg2rad(_POSES_DEG[:n_poses] + rng.uniform(-5.0, 5.0, (n_poses, 3)))
    steps = np.abs(np.diff(poses, axis=0)).sum(axis=1)
    transitions = SMOOTHSTEP_MAX_SLOPE * steps / max_rate_rad_s
    hold_s = (duration_s - transitions.sum()) / (n_poses - 1)
    if hold_s < min_hold_s:
        need = transitions.sum() + (n_poses - 1) * min_hold_s
        raise OptionsError(
            f"duration_s={duration_s!r} is too short for {n_poses} poses at max_rate_rad_s="
            f"{max_rate_rad_s!r}; need at least {need:.1f} s"
        )
    switches = rest_s + np.concatenate([[0.0], np.cumsum(transitions[:-1] + hold_s)])
    angles = [hold_sequence(poses[:, k], switches, transitions) for k in range(3)]
    rotation = RotationProduct(
        axes=(E_Y, E_X), angles=(angles[0], angles[1]), base=_rot(E_Z, rng.uniform(-np.pi, np.pi))
    )
    return Motion(
        name="static_poses",
        description=_DESCRIPTIONS["static_poses"],
        rotation=rotation,
        joint_angle=angles[2],
        duration_s=float(duration_s),
        rest_s=float(rest_s),
        parameters={
            "seed": seed,
            "n_poses": n_poses,
            "max_rate_rad_s": max_rate_rad_s,
            "min_hold_s": min_hold_s,
            "hold_s": float(hold_s),
        },
    )


def _random_motion(
    name: str,
    duration_s: float,
    rest_s: float,
    seed: int,
    max_rate_rad_s: float,
    frequency_band_hz: tuple[float, float],
    translation_m: float,
    ramp_s: float,
    peak_rate: bool,
) -> Motion:
    check_timing(duration_s, rest_s)
    max_rate_rad_s = _check_positive("max_rate_rad_s", max_rate_rad_s)
    band = _check_band("frequency_band_hz", frequency_band_hz)
    if not (math.isfinite(translation_m) and translation_m >= 0.0):
        raise OptionsError(f"translation_m must be a non-negative length in m; got {translation_m!r}")
    rng = np.random.default_rng(seed)
    window = _window(rest_s, duration_s, ramp_s)
    moving = [window * _random_sum(rng, 3, band, rest_s) for _ in range(4)]
    base = random_rotation(rng)
    alpha0 = rng.uniform(0.5, 1.5)

    def build(c: float) -> tuple[RotationProduct, ScalarSignal]:
        angles = tuple(c * m for m in moving[:3])
        return RotationProduct(axes=(E_Z, E_Y, E_X), angles=angles, base=base), c * moving[3] + alpha0

    c = _rate_scale(moving, max_rate_rad_s, rest_s, rest_s + duration_s)
    if peak_rate:
        # the bound sum |theta_k'| + |alpha'| is loose: rescale until the faster segment peaks
        # at max_rate_rad_s (a fixed-point iteration; the rates grow almost linearly with c)
        # (on the rate grid, in chunks: a probe holds about 0.6 kB per grid point)
        for _ in range(_PEAK_ITERATIONS):
            rotation, alpha = build(c)
            probe = Motion(name, "", rotation, alpha, float(duration_s), float(rest_s))
            peak = -math.inf
            for grid in _rate_grid(rest_s, rest_s + duration_s):
                state = probe.evaluate(grid)
                peak = max(
                    peak,
                    np.max(np.linalg.norm(state.omega1_b, axis=1)),
                    np.max(np.linalg.norm(state.segment2()[1], axis=1)),
                )
            c *= max_rate_rad_s / peak
    rotation, alpha = build(c)
    components = []
    for _ in range(3):
        path = SinusoidSum(
            tuple(0.5 * translation_m * rng.uniform(0.5, 1.0, 2)),
            tuple(rng.uniform(*band, 2)),
            tuple(rng.uniform(0.0, 2.0 * np.pi, 2)),
            rest_s,
        )
        components.append(window * path)
    return Motion(
        name=name,
        description=_DESCRIPTIONS[name],
        rotation=rotation,
        joint_angle=alpha,
        duration_s=float(duration_s),
        rest_s=float(rest_s),
        position=VectorSignal(tuple(components)),
        parameters={
            "seed": seed,
            "max_rate_rad_s": max_rate_rad_s,
            "frequency_band_hz": list(band),
            "translation_m": translation_m,
        },
    )


def random_3d(
    duration_s: float = DEFAULT_DURATION_S,
    rest_s: float = DEFAULT_REST_S,
    seed: int = 0,
    *,
    max_rate_rad_s: float = DEFAULT_MAX_RATE_RAD_S,
    frequency_band_hz: tuple[float, float] = (0.1, 0.4),
    translation_m: float = 0.05,
) -> Motion:
    """Rich random 3D motion: segment 1 rotates about three axes, the joint bends, the centre moves.

    Each angle (three for segment 1, the joint angle) and each position component is a windowed sum
    of random sinusoids drawn from the seed. Generic excitation: the axes are unique.

    Parameters
    ----------
    duration_s, rest_s, seed, max_rate_rad_s
        As for :func:`fixed`.
    frequency_band_hz : (float, float), default (0.1, 0.4)
        Range of the random frequencies, Hz.
    translation_m : float, default 0.05
        Scale of the joint-centre translation in m (each axis: two sinusoids of amplitude up to half
        this).
    """
    return _random_motion(
        "random_3d",
        duration_s,
        rest_s,
        seed,
        max_rate_rad_s,
        frequency_band_hz,
        translation_m,
        2.0,
        False,
    )


def fast(
    duration_s: float = 20.0,
    rest_s: float = DEFAULT_REST_S,
    seed: int = 0,
    *,
    max_rate_rad_s: float = 9.0,
    frequency_band_hz: tuple[float, float] = (0.6, 1.6),
    translation_m: float = 0.1,
) -> Motion:
    """Fast random 3D motion (rates up to ``max_rate_rad_s``, accelerations of tens of m/s^2).

    Built like :func:`random_3d` with higher frequencies and rates. With large lever arms the
    sensors' tangential and centripetal accelerations break the slow-motion accelerometer constraint
    h2, while the exact constraint with the joint positions ``o_i`` still holds (docs/theory.md section 2).

    Parameters
    ----------
    duration_s : float, default 20
        Moving part in s.
    rest_s, seed
        As for :func:`fixed`.
    max_rate_rad_s : float, default 9
        Peak angular rate of the faster segment, rad/s (matched on a 2 ms grid to about 0.1 %).
    frequency_band_hz : (float, float), default (0.6, 1.6)
        Range of the random frequencies, Hz.
    translation_m : float, default 0.1
        Scale of the joint-centre translation in m.
    """
    return _random_motion(
        "fast",
        duration_s,
        rest_s,
        seed,
        max_rate_rad_s,
        frequency_band_hz,
        translation_m,
        1.0,
        True,
    )


#: The named motion generators, for ``make_motion`` and the CLI (``simulate --list``).
MOTIONS: Mapping[str, Callable[..., Motion]] = MappingProxyType(
    {
        "fixed": fixed,
        "vertical_plane": vertical_plane,
        "horizontal_plane_sequential": horizontal_plane_sequential,
        "sequential_tilted": sequential_tilted,
        "static_poses": static_poses,
        "random_3d": random_3d,
        "fast": fast,
        "gait": gait,
    }
)


def list_motions() -> list[tuple[str, str]]:
    """Return ``(name, description)`` of every named motion, in registry order."""
    return [(name, _DESCRIPTIONS[name]) for name in MOTIONS]


def _generator(name: str) -> Callable[..., Motion]:
    try:
        return MOTIONS[name]
    except (KeyError, TypeError):
        raise OptionsError(f"unknown motion {name!r}; valid motions are: {', '.join(MOTIONS)}") from None


def motion_timing(
    name: str, *, duration_s: float | None = None, rest_s: float | None = None
) -> tuple[float, float]:
    """Return the moving part and the rest that :func:`make_motion` would give a motion, without building it.

    Building a motion evaluates it on a 2 ms grid (in chunks, so in bounded memory, but in time
    proportional to its length: about 1 s per hour of motion, 9 s for ``fast``), so a caller that
    limits the length of a simulation (:func:`design.simulator.simulate_named`, the ``simulate``
    command) checks the length first.

    Parameters
    ----------
    name : str
        One of ``MOTIONS``.
    duration_s : float, optional
        Moving part in s; the generator's default when omitted.
    rest_s : float, optional
        Rest before and after in s; the generator's default when omitted.

    Returns
    -------
    duration_s, rest_s : float
        In s; the motion spans ``duration_s + 2 rest_s``.

    Raises
    ------
    OptionsError
        For an unknown name or invalid times (as :func:`make_motion`).
    """
    defaults = inspect.signature(_generator(name)).parameters
    duration = defaults["duration_s"].default if duration_s is None else duration_s
    rest = defaults["rest_s"].default if rest_s is None else rest_s
    check_timing(duration, rest)
    return float(duration), float(rest)


def make_motion(
    name: str, *, duration_s: float | None = None, rest_s: float | None = None, seed: int = 0
) -> Motion:
    """Build a named motion with its default parameters.

    Parameters
    ----------
    name : str
        One of ``MOTIONS``.
    duration_s : float, optional
        Moving part in s; the generator's default when omitted.
    rest_s : float, optional
        Rest before and after in s; the generator's default (10 s) when omitted.
    seed : int, default 0
        Seed of the motion's randomness.

    Raises
    ------
    OptionsError
        For an unknown name (the message lists the valid ones), invalid times or a seed that is not an
        integer >= 0.
    """
    generator = _generator(name)
    kwargs: dict[str, Any] = {"seed": check_seed(seed, f"make_motion({name!r})")}
    if duration_s is not None:
        kwargs["duration_s"] = duration_s
    if rest_s is not None:
        kwargs["rest_s"] = rest_s
    return generator(**kwargs)
