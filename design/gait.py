"""Level walking with turns: the knee of a gait-lab trial as a named motion (``gait``).

Segment 1 is the thigh, segment 2 the shank, and the hinge the knee, with the conventions of
:mod:`design.motions`: the axis ``[0, 0, 1]`` in both segment frames, the thigh pointing from the
knee along its -x axis (up when standing), the shank along its +x axis, the knee straight at
``alpha = 0`` and flexed for ``alpha > 0``. The thigh's orientation is the walker's heading (about
the vertical), then hip flexion (about the walker's lateral axis), ab/adduction (about the forward
axis) and rotation (about the thigh's long axis):

    R1(t) = Rz(heading) Ry(-flexion) Rx(abduction) Rz(rotation) C,

with ``C`` the standing thigh (segment x down, segment z lateral). Flexion and the knee angle follow
the mean sagittal curves of level walking at ``stride_hz`` strides per second as Fourier series of
four harmonics (hip 30 deg of flexion at heel strike to 10 deg of extension; knee 5 deg at heel
strike, 18 deg at loading, 60 deg in swing: Winter's normative data, rounded); ab/adduction and
rotation swing 5 deg once per stride. Walking is not periodic: each angle gets a slow random
deviation of a few degrees (0.1-0.4 Hz, drawn from the seed), and the walker turns by 180 deg over
``turn_s`` at the end of each walkway, every ``walkway_s``. The walk starts and stops over a second
and a half (the angles' envelope), from and to standing with the knee 3 deg flexed.

The hip's translation is the body's bob (2 cm up and down twice per stride), sway (2.5 cm once per
stride) and surge (1 cm twice per stride) about a point that does not progress: a constant walking
velocity is not sensed, and the turns' centripetal acceleration (about 1 m/s^2 at 1.2 m/s on a
1.5 m radius) is left out. Heel-strike impacts are not modelled (a soft mount adds its own, see
:mod:`design.mount_dynamics`). The knee is an exact hinge here; ``simulate(...,
joint=ApproximateHinge())`` adds its screw-home rotation.
"""

from __future__ import annotations

import math

import numpy as np

from design.trajectory import (
    E_X,
    E_Y,
    E_Z,
    Constant,
    Motion,
    RotationProduct,
    ScalarSignal,
    SinusoidSum,
    VectorSignal,
    Window,
    check_timing,
    hold_sequence,
)
from estimation.exceptions import OptionsError

__all__ = ["GAIT_DESCRIPTION", "gait"]

GAIT_DESCRIPTION = (
    "level walking with a 180 deg turn at the end of each walkway: the thigh swings, the knee flexes "
    "5-60 deg each stride; axis near horizontal (docs/theory.md, R4: close to up to sign pairing)"
)

#: Knee flexion over a stride (heel strike at 0), deg: (phase, angle) points of the mean curve.
_KNEE_CURVE = ((0.0, 5.0), (0.15, 18.0), (0.40, 5.0), (0.60, 38.0), (0.72, 60.0), (0.85, 30.0), (1.0, 5.0))

#: Hip flexion over a stride, deg (extension negative).
_HIP_CURVE = ((0.0, 30.0), (0.50, -10.0), (0.62, -5.0), (0.85, 30.0), (1.0, 30.0))

#: ``C``, the standing thigh: segment x down, y backward, z (the knee axis) to the walker's left, as
#: the rotation by 120 deg about (-1, 1, 1) / sqrt(3) (trace 0; the axis from C's antisymmetric part).
_STANDING_AXIS = (-1.0 / math.sqrt(3.0), 1.0 / math.sqrt(3.0), 1.0 / math.sqrt(3.0))
_STANDING_ANGLE_RAD = 2.0 * math.pi / 3.0

#: Harmonics of the stride frequency kept in each curve.
_HARMONICS = 4

#: Knee flexion while standing, rad.
_STANDING_KNEE_RAD = math.radians(3.0)

#: The walk's envelope rises and falls over this long, s.
_RAMP_S = 1.5

#: Amplitudes of ab/adduction and of rotation, rad (once per stride).
_SWING_RAD = math.radians(5.0)

#: Amplitudes of the slow random deviation of each angle, rad (two sinusoids of up to this much).
_DEVIATION_RAD = math.radians(2.0)

#: The hip's bob, sway and surge, m.
_BOB_M, _SWAY_M, _SURGE_M = 0.02, 0.025, 0.01


def _fourier(curve: tuple[tuple[float, float], ...], stride_hz: float, reference_s: float) -> SinusoidSum:
    """The curve (degrees over one stride, piecewise linear) as its mean and first harmonics, rad."""
    phase = np.linspace(0.0, 1.0, 1024, endpoint=False)
    points = np.array(curve)
    values = np.radians(np.interp(phase, points[:, 0], points[:, 1]))
    spectrum = np.fft.rfft(values) / phase.size
    amplitudes, frequencies, phases = [float(spectrum[0].real)], [0.0], [math.pi / 2.0]
    for k in range(1, _HARMONICS + 1):
        # 2 Re(c e^{i k phi}) = 2 |c| sin(k phi + arg c + pi/2)
        amplitudes.append(2.0 * abs(spectrum[k]))
        frequencies.append(k * stride_hz)
        phases.append(float(np.angle(spectrum[k])) + math.pi / 2.0)
    return SinusoidSum(tuple(amplitudes), tuple(frequencies), tuple(phases), reference_s)


def _deviation(rng: np.random.Generator, reference_s: float) -> SinusoidSum:
    """A slow random deviation: two sinusoids of 0.1-0.4 Hz and up to :data:`_DEVIATION_RAD`."""
    return SinusoidSum(
        tuple(_DEVIATION_RAD * rng.uniform(0.5, 1.0, 2)),
        tuple(rng.uniform(0.1, 0.4, 2)),
        tuple(rng.uniform(0.0, 2.0 * math.pi, 2)),
        reference_s,
    )


def _positive(name: str, value: float) -> float:
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (number and math.isfinite(value) and value > 0):
        raise OptionsError(f"{name} must be a positive number; got {value!r}")
    return float(value)


def gait(
    duration_s: float = 40.0,
    rest_s: float = 10.0,
    seed: int = 0,
    *,
    stride_hz: float = 0.9,
    walkway_s: float = 8.0,
    turn_s: float = 2.0,
) -> Motion:
    """Level walking, turning by 180 deg at the end of each walkway (module docstring).

    Parameters
    ----------
    duration_s, rest_s, seed
        As for :func:`design.motions.fixed` (the walk, the standing before and after, the seed of
        the deviations, the stride frequency's spread and the first turn's direction).
    stride_hz : float, default 0.9
        Strides (two steps) per second, Hz in (0, 2]; the seed moves it by up to +-5 %.
    walkway_s : float, default 8
        Time from the start of the walk, or of a turn, to the next turn, s.
    turn_s : float, default 2
        Length of each turn, s (less than ``walkway_s``).
    """
    check_timing(duration_s, rest_s)
    stride_hz = _positive("stride_hz", stride_hz)
    walkway_s, turn_s = _positive("walkway_s", walkway_s), _positive("turn_s", turn_s)
    if stride_hz > 2.0:
        raise OptionsError(f"stride_hz must be at most 2 (running is not walking); got {stride_hz!r}")
    if turn_s >= walkway_s:
        raise OptionsError(f"turn_s={turn_s:g} must be shorter than walkway_s={walkway_s:g}")
    if duration_s < 4.0 * _RAMP_S:
        raise OptionsError(f"duration_s must be at least {4.0 * _RAMP_S:g} s for a walk; got {duration_s!r}")
    rng = np.random.default_rng(seed)
    stride = stride_hz * rng.uniform(0.95, 1.05)
    start = float(rest_s)
    window = Window(start, start + duration_s, _RAMP_S)
    flexion = window * (_fourier(_HIP_CURVE, stride, start) + _deviation(rng, start))
    knee = window * (_fourier(_KNEE_CURVE, stride, start) - _STANDING_KNEE_RAD + _deviation(rng, start))
    abduction = window * (SinusoidSum((_SWING_RAD,), (stride,), (0.0,), start) + _deviation(rng, start))
    rotation = window * (
        SinusoidSum((_SWING_RAD,), (stride,), (math.pi / 2,), start) + _deviation(rng, start)
    )
    turns = np.arange(start + walkway_s, start + duration_s - _RAMP_S - turn_s, walkway_s)
    side = float(rng.choice([-1.0, 1.0]))
    heading: ScalarSignal = (
        hold_sequence(side * math.pi * np.arange(turns.size + 1), turns, turn_s)
        if turns.size
        else Constant(0.0)
    )
    thigh = RotationProduct(
        axes=(E_Z, E_Y, E_X, E_Z, _STANDING_AXIS),
        angles=(heading, -1.0 * flexion, abduction, rotation, Constant(_STANDING_ANGLE_RAD)),
    )
    period = 1.0 / stride
    position = VectorSignal(
        (
            window * SinusoidSum((_SURGE_M,), (2.0 * stride,), (0.0,), start),
            window * SinusoidSum((_SWAY_M,), (stride,), (0.0,), start),
            window * SinusoidSum((_BOB_M,), (2.0 * stride,), (math.pi / 2,), start),
        )
    )
    return Motion(
        name="gait",
        description=GAIT_DESCRIPTION,
        rotation=thigh,
        joint_angle=knee + _STANDING_KNEE_RAD,
        duration_s=float(duration_s),
        rest_s=float(rest_s),
        position=position,
        parameters={
            "seed": seed,
            "stride_hz": float(stride),
            "stride_period_s": float(period),
            "walkway_s": walkway_s,
            "turn_s": turn_s,
            "turns": int(turns.size),
        },
    )
