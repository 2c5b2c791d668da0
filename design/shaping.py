"""Reference shaping with python-control: step commands -> smooth, feasible joint trajectories.

A step command (a piecewise-constant reference) is passed through a critically damped low-pass
filter of order ``n``,

``H(s) = wn^n / (s + wn)^n``,

realised as a chain of integrators (:func:`reference_filter`): the states are the output and its
first ``n - 1`` time derivatives, so :func:`control.forced_response` returns the position, velocity
and acceleration of the shaped trajectory exactly at every grid point. :class:`ShapedSignal`
interpolates those samples (value, first and second derivative) by quintic Hermite polynomials, a C^2
function of time with mutually consistent derivatives, usable wherever a
:class:`design.trajectory.ScalarSignal` is.

Bandwidth from the limits
-------------------------
The response of ``H`` to a step of height ``A`` is ``y = A P(n, tau)`` with ``tau = wn t`` and ``P``
the regularised lower incomplete gamma function, so

``y'(t) = A wn f1(tau)``, ``f1 = tau^(n-1) e^-tau / (n-1)!``,
``y''(t) = A wn^2 f2(tau)``, ``f2 = tau^(n-2) (n - 1 - tau) e^-tau / (n-1)!``.

``f1`` peaks at ``tau = n - 1`` and ``|f2|`` at ``tau = n - 1 - sqrt(n - 1)``
(:func:`step_peak_factors`; for ``n = 4``: 0.2240 and 0.1306). A rotation about a fixed axis
with angle ``y`` has the rate ``|y'|`` and moves a sensor at the lever arm ``L`` with the acceleration
``L sqrt(y''^2 + y'^4)`` (tangential and centripetal parts). Both scale with ``wn`` (rate as
``A wn``, acceleration as ``A wn^2``, the centripetal part as ``A^2 wn^2``), so the largest admissible
bandwidth is (:func:`bandwidth_for_limits`)

``wn = min( w_max / (c1 A),  sqrt(a_max / (L A g(A))) )``, ``g(A) = max_tau sqrt(f2^2 + A^2 f1^4)``.

A step is (1 - ``SETTLE_FRACTION``) complete after ``tau = settle_factor(n)`` (10.05 for ``n = 4``),
so a move given ``T`` seconds uses ``wn = settle_factor(n) / T``. Rescaling ``T`` rescales time:
peak rates scale exactly with ``1 / T`` and peak accelerations with ``1 / T^2``, which the
primitives use to fit their durations to the limits after measuring the peaks numerically.

Exact settling
--------------
A linear filter never settles exactly. :func:`shape_commands` can blend the response into the final
command over a settle window with a septic smoothstep ``S`` (``y + S (c - y)``, derivatives by the
product rule), so that after the window the trajectory is exactly at rest: segments that should be
still are still to the last bit. Started ``0.4 T`` after the last move (``tau = 1.4 settle_factor``
past its command) the blend corrects less than 5e-4 of the step.

Time in s, angles in rad (rates rad/s, accelerations rad/s^2).

This module holds the moves of the three channels (:class:`Move`, :func:`shape_moves`,
:func:`hinge_motion`) and re-exports the pieces: :mod:`design.shaping_filter` (the filter and its
factors), :mod:`design.shaped_signal` (:class:`ShapedSignal`) and :mod:`design.command_shaping`
(:func:`shape_commands`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from design.command_shaping import GRID_STEP_S, ShapedResponse, shape_commands
from design.shaped_signal import ShapedSignal
from design.shaping_filter import (
    DEFAULT_ORDER,
    SETTLE_FRACTION,
    _check_positive,
    bandwidth_for_limits,
    missing_fraction,
    reference_filter,
    reference_transfer_function,
    settle_factor,
    step_peak_factors,
)
from design.trajectory import E_X, E_Z, Motion, RotationProduct, ScalarSignal, VectorSignal
from estimation.exceptions import OptionsError
from estimation.geometry import axis_angle_matrix

__all__ = [
    "CHANNELS",
    "DEFAULT_ORDER",
    "GRID_STEP_S",
    "SETTLE_FRACTION",
    "Move",
    "ShapedResponse",
    "ShapedSignal",
    "bandwidth_for_limits",
    "hinge_motion",
    "missing_fraction",
    "reference_filter",
    "reference_transfer_function",
    "settle_factor",
    "shape_commands",
    "shape_moves",
    "step_peak_factors",
]

#: The trajectory channels, in rad: tilt ``phi`` of the hinge (its inclination is ``pi/2 - phi``),
#: rotation ``theta1`` of segment 1 about the hinge and ``theta2 = theta1 + alpha`` of segment 2.
CHANNELS = ("tilt", "segment1", "segment2")

#: Settle window of a move, in units of its move time after the last move ends.
_BLEND_WINDOW = (0.4, 1.0)


@dataclasses.dataclass(frozen=True)
class Move:
    """A run of steps of the three channels (:data:`CHANNELS`) ending exactly at rest.

    Step ``k`` (``k = 0 .. len(increments) - 1``) is commanded at ``k way_s`` and adds
    ``increments[k]`` (rad per channel) to the reference; all channels share the filter with
    ``wn = settle_factor(order) / way_s``. After the last step's ``way_s`` the move rests for
    ``tail_s``; the settle blend acts in ``[0.4, 1.0] way_s`` of that tail, so ``tail_s >= way_s``.
    Without increments (``()``) the move is ``tail_s`` of rest.

    Parameters
    ----------
    increments : tuple of (float, float, float)
        Reference steps of (tilt, segment1, segment2), rad.
    way_s : float
        Time given to each step, s.
    tail_s : float
        Rest after the last step, s.
    """

    increments: tuple[tuple[float, float, float], ...]
    way_s: float
    tail_s: float

    def __post_init__(self) -> None:
        steps = tuple(tuple(float(v) for v in inc) for inc in self.increments)
        if any(len(inc) != len(CHANNELS) or not all(math.isfinite(v) for v in inc) for inc in steps):
            raise OptionsError(
                f"Move increments must be finite triples (tilt, segment1, segment2); got {steps}"
            )
        object.__setattr__(self, "increments", steps)
        object.__setattr__(self, "way_s", _check_positive("Move.way_s", self.way_s))
        object.__setattr__(self, "tail_s", _check_positive("Move.tail_s", self.tail_s))
        if steps and self.tail_s < self.way_s * _BLEND_WINDOW[1] - 1e-12:
            raise OptionsError(f"Move.tail_s={self.tail_s} must be at least way_s={self.way_s} (settling)")

    @property
    def duration_s(self) -> float:
        """``len(increments) way_s + tail_s``, s."""
        return len(self.increments) * self.way_s + self.tail_s

    @property
    def net(self) -> np.ndarray:
        """Net change of the three channels, rad."""
        return np.sum(np.array(self.increments).reshape(-1, len(CHANNELS)), axis=0)


def shape_moves(
    moves: Sequence[Move],
    start: Sequence[float] = (0.0, 0.0, 0.0),
    *,
    start_s: float = 0.0,
    order: int = DEFAULT_ORDER,
    grid_step_s: float = GRID_STEP_S,
) -> tuple[ShapedSignal, ShapedSignal, ShapedSignal]:
    """Shape consecutive moves into one C^2 trajectory per channel.

    Each move's moving channels are simulated together (one block-diagonal filter, one
    :func:`control.forced_response` call) up to the end of its settle window; the rest of the move
    and the channels that do not move are exactly constant.

    Parameters
    ----------
    moves : sequence of Move
    start : (float, float, float), default zeros
        Channel levels (rad) at ``start_s``.
    start_s : float, default 0
        Start time, s.
    order : int, default 4
    grid_step_s : float, default 1e-3

    Returns
    -------
    (ShapedSignal, ShapedSignal, ShapedSignal)
        Tilt, segment-1 and segment-2 angles (rad), each spanning the moves and at rest between them.
    """
    if not moves:
        raise OptionsError("shape_moves needs at least one Move")
    kappa = settle_factor(order)
    levels = np.array([float(v) for v in start])
    t0 = float(start_s)
    pieces: list[list[ShapedSignal]] = [[] for _ in CHANNELS]
    for move in moves:
        duration = move.duration_s
        increments = np.array(move.increments).reshape(-1, len(CHANNELS))
        moving = [c for c in range(len(CHANNELS)) if np.any(increments[:, c] != 0.0)]
        for c in range(len(CHANNELS)):
            if c not in moving:
                pieces[c].append(ShapedSignal.constant(levels[c], t0, t0 + duration))
        if moving:
            end_ways = increments.shape[0] * move.way_s
            settled = end_ways + _BLEND_WINDOW[1] * move.way_s
            response = shape_commands(
                np.arange(increments.shape[0]) * move.way_s,
                levels[moving] + np.cumsum(increments[:, moving], axis=0),
                natural_frequency_rad_s=kappa / move.way_s,
                stop_s=settled,
                order=order,
                initial_level=levels[moving],
                grid_step_s=grid_step_s,
                settle_window_s=(end_ways + _BLEND_WINDOW[0] * move.way_s, settled),
            )
            for k, c in enumerate(moving):
                pieces[c].append(response.signal(t0, channel=k))
                levels[c] = float(response.value[-1, k])
                if duration > settled + 1e-9:
                    pieces[c].append(ShapedSignal.constant(levels[c], t0 + settled, t0 + duration))
        t0 += duration
    return tuple(ShapedSignal.concatenate(p) for p in pieces)  # type: ignore[return-value]


def hinge_motion(
    channels: tuple[ScalarSignal, ScalarSignal, ScalarSignal],
    *,
    duration_s: float,
    rest_s: float = 0.0,
    heading_rad: float = 0.0,
    name: str = "protocol",
    description: str = "",
    parameters: dict | None = None,
) -> Motion:
    """The :class:`design.trajectory.Motion` of the three channels.

    ``R1 = Rz(heading) Rx(tilt) Rz(theta1)`` and ``alpha = theta2 - theta1`` with the hinge along
    segment z (``JOINT_AXIS_SEGMENT``): the hinge points along ``Rz(heading) [0, -sin tilt, cos tilt]``
    in the world, so its angle above the horizontal plane is ``pi/2 - tilt`` for ``tilt`` in
    ``[0, pi]``; ``Rx`` turns about a horizontal axis perpendicular to the hinge.

    Parameters
    ----------
    channels : (tilt, theta1, theta2)
        Angles in rad.
    duration_s, rest_s : float
        The Motion's moving part and its exact rest before and after, s.
    heading_rad : float, default 0
        Rotation of the whole set-up about the vertical, rad (does not change the IMU signals).
    name, description : str
    parameters : dict, optional
        Recorded in ``Motion.parameters``.
    """
    tilt, theta1, theta2 = channels
    rotation = RotationProduct(
        axes=(E_X, E_Z), angles=(tilt, theta1), base=axis_angle_matrix(np.asarray(E_Z), float(heading_rad))
    )
    return Motion(
        name=name,
        description=description,
        rotation=rotation,
        joint_angle=theta2 - theta1,
        duration_s=float(duration_s),
        rest_s=float(rest_s),
        position=VectorSignal(),
        parameters=dict(parameters or {}),
    )
