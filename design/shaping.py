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
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import control
import numpy as np
from scipy.special import gammaincc, gammainccinv

from design.trajectory import (
    E_X,
    E_Z,
    Motion,
    RotationProduct,
    ScalarSignal,
    VectorSignal,
    septic_smoothstep,
)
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

#: Default filter order: C^3 trajectories (continuous angular acceleration and jerk).
DEFAULT_ORDER = 4

#: Grid step of the filter simulation, s (1 kHz).
GRID_STEP_S = 1e-3

#: Fraction of a step still missing when a move's time is up.
SETTLE_FRACTION = 0.01

#: The trajectory channels, in rad: tilt ``phi`` of the hinge (its inclination is ``pi/2 - phi``),
#: rotation ``theta1`` of segment 1 about the hinge and ``theta2 = theta1 + alpha`` of segment 2.
CHANNELS = ("tilt", "segment1", "segment2")

#: Settle window of a move, in units of its move time after the last move ends.
_BLEND_WINDOW = (0.4, 1.0)

Derivatives = tuple[np.ndarray, np.ndarray, np.ndarray]


def _check_order(order: int) -> int:
    if isinstance(order, bool) or not isinstance(order, int) or not 3 <= order <= 8:
        raise OptionsError(f"order must be an integer from 3 to 8 (C^2 trajectories); got {order!r}")
    return order


def _check_positive(name: str, value: float) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value <= 0
    ):
        raise OptionsError(f"{name} must be a positive finite number; got {value!r}")
    return float(value)


def reference_filter(natural_frequency_rad_s: float, order: int = DEFAULT_ORDER) -> control.StateSpace:
    """Critically damped low-pass ``wn^n / (s + wn)^n`` in chain-of-integrators form.

    Parameters
    ----------
    natural_frequency_rad_s : float
        ``wn`` in rad/s (all ``n`` poles at ``-wn``).
    order : int, default 4
        ``n``, from 3 to 8.

    Returns
    -------
    control.StateSpace
        One input (the reference), ``n`` outputs equal to the states ``[y, y', ..., y^(n-1)]``;
        DC gain 1.
    """
    wn = _check_positive("natural_frequency_rad_s", natural_frequency_rad_s)
    n = _check_order(order)
    a = np.zeros((n, n))
    a[:-1, 1:] = np.eye(n - 1)
    a[-1, :] = [-math.comb(n, k) * wn ** (n - k) for k in range(n)]
    b = np.zeros((n, 1))
    b[-1, 0] = wn**n
    return control.ss(a, b, np.eye(n), np.zeros((n, 1)))


def reference_transfer_function(
    natural_frequency_rad_s: float, order: int = DEFAULT_ORDER
) -> control.TransferFunction:
    """The same filter as a transfer function ``wn^n / (s + wn)^n`` (input to position)."""
    wn = _check_positive("natural_frequency_rad_s", natural_frequency_rad_s)
    n = _check_order(order)
    return control.tf([wn**n], np.poly(np.full(n, -wn)))


def step_peak_factors(order: int = DEFAULT_ORDER) -> tuple[float, float]:
    """Peaks of the normalised rate and acceleration of the filter's unit step response.

    Parameters
    ----------
    order : int, default 4

    Returns
    -------
    rate_factor, acceleration_factor : float
        ``c1 = max |y'| / (A wn)`` at ``tau = n - 1`` and ``c2 = max |y''| / (A wn^2)`` at
        ``tau = n - 1 - sqrt(n - 1)``.
    """
    n = _check_order(order)
    fact = math.factorial(n - 1)
    tau1 = n - 1.0
    c1 = tau1 ** (n - 1) * math.exp(-tau1) / fact
    tau2 = n - 1.0 - math.sqrt(n - 1.0)
    c2 = tau2 ** (n - 2) * math.exp(-tau2) * math.sqrt(n - 1.0) / fact
    return c1, c2


def settle_factor(order: int = DEFAULT_ORDER, fraction: float = SETTLE_FRACTION) -> float:
    """``tau = wn t`` after which a step lacks only ``fraction`` of its height (``Q(n, tau) = fraction``)."""
    n = _check_order(order)
    if not 0.0 < fraction < 1.0:
        raise OptionsError(f"fraction must lie in (0, 1); got {fraction!r}")
    return float(gammainccinv(n, fraction))


def bandwidth_for_limits(
    amplitude_rad: float,
    max_rate_rad_s: float,
    max_acc_m_s2: float,
    lever_arm_m: float,
    order: int = DEFAULT_ORDER,
) -> float:
    """Largest ``wn`` (rad/s) keeping one shaped step about a fixed axis within the limits.

    Parameters
    ----------
    amplitude_rad : float
        Step height ``A`` in rad (its sign does not matter).
    max_rate_rad_s : float
        Bound on the angular rate, rad/s.
    max_acc_m_s2 : float
        Bound on the linear acceleration at ``lever_arm_m``, m/s^2.
    lever_arm_m : float
        Distance of the sensor from the axis, m.
    order : int, default 4

    Returns
    -------
    float
        ``min(w_max / (c1 A), sqrt(a_max / (L A g(A))))``, see the module docstring; ``inf`` for
        ``A = 0``.
    """
    n = _check_order(order)
    amp = abs(float(amplitude_rad))
    if amp == 0.0:
        return math.inf
    c1, _ = step_peak_factors(n)
    tau = np.linspace(0.0, 4.0 * n, 4001)
    fact = math.factorial(n - 1)
    f1 = tau ** (n - 1) * np.exp(-tau) / fact
    f2 = tau ** (n - 2) * (n - 1.0 - tau) * np.exp(-tau) / fact
    g = float(np.max(np.sqrt(f2**2 + amp**2 * f1**4)))
    wn_rate = _check_positive("max_rate_rad_s", max_rate_rad_s) / (c1 * amp)
    wn_acc = math.sqrt(
        _check_positive("max_acc_m_s2", max_acc_m_s2)
        / (_check_positive("lever_arm_m", lever_arm_m) * amp * g)
    )
    return min(wn_rate, wn_acc)


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=np.float64)
    array.flags.writeable = False
    return array


@dataclasses.dataclass(frozen=True, eq=False)
class ShapedSignal(ScalarSignal):
    """A C^2 signal through samples of its value and first two derivatives (quintic Hermite).

    On each grid interval ``[t_k, t_k+1]`` (length ``h``, ``s = (t - t_k) / h``) the signal is the
    quintic matching value, first and second derivative at both ends,

    ``y = y_k + (y_k+1 - y_k) H5(s) + h (d_k H1(s) + d_k+1 H4(s)) + h^2 (a_k H2(s) + a_k+1 H3(s))``

    with the quintic Hermite basis (``H5 = 10 s^3 - 15 s^4 + 6 s^5`` ...). Its first and second
    derivatives are the exact derivatives of that polynomial, so they are consistent with the value
    (C^2 across the nodes). Where the samples are constant with zero derivatives the signal is
    exactly constant with exactly zero derivatives. Outside the grid it holds the end values; the
    ends must therefore be at rest.

    Parameters
    ----------
    time_s : array_like, shape (N,)
        Strictly increasing node times in s (N >= 2).
    value, first, second : array_like, shape (N,)
        Value (the signal's unit), first (per s) and second (per s^2) derivative at the nodes.
    """

    time_s: np.ndarray
    value: np.ndarray
    first: np.ndarray
    second: np.ndarray

    def __post_init__(self) -> None:
        arrays = {
            name: _readonly(np.asarray(getattr(self, name), dtype=np.float64).reshape(-1))
            for name in ("time_s", "value", "first", "second")
        }
        shapes = {name: a.shape for name, a in arrays.items()}
        if len(set(shapes.values())) != 1 or arrays["time_s"].size < 2:
            raise OptionsError(f"ShapedSignal needs arrays of one shape (N,) with N >= 2; got {shapes}")
        if not all(np.all(np.isfinite(a)) for a in arrays.values()):
            raise OptionsError("ShapedSignal arrays must be finite")
        if np.any(np.diff(arrays["time_s"]) <= 0.0):
            raise OptionsError("ShapedSignal time_s must be strictly increasing")
        ends = np.abs(np.concatenate([arrays["first"][[0, -1]], arrays["second"][[0, -1]]]))
        scale = 1.0 + float(np.max(np.abs(arrays["first"])) + np.max(np.abs(arrays["second"])))
        if np.max(ends) > 1e-9 * scale:
            raise OptionsError(
                "ShapedSignal must start and end at rest (zero first and second derivative, it holds "
                f"its end values outside the grid); got end derivatives {ends.tolist()}"
            )
        for name, a in arrays.items():
            object.__setattr__(self, name, a)

    @property
    def start_s(self) -> float:
        """First node time, s."""
        return float(self.time_s[0])

    @property
    def stop_s(self) -> float:
        """Last node time, s."""
        return float(self.time_s[-1])

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        nodes = self.time_s
        k = np.clip(np.searchsorted(nodes, t, side="right") - 1, 0, nodes.size - 2)
        h = nodes[k + 1] - nodes[k]
        s = np.clip((t - nodes[k]) / h, 0.0, 1.0)
        outside = (t < nodes[0]) | (t > nodes[-1])
        y0, y1 = self.value[k], self.value[k + 1]
        d0, d1 = self.first[k], self.first[k + 1]
        a0, a1 = self.second[k], self.second[k + 1]
        dy = y1 - y0
        s2 = s * s
        s3 = s2 * s
        s4 = s3 * s
        s5 = s4 * s
        h5 = 10.0 * s3 - 15.0 * s4 + 6.0 * s5
        h1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5
        h4 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5
        h2 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5
        h3 = 0.5 * s3 - s4 + 0.5 * s5
        dh5 = 30.0 * s2 - 60.0 * s3 + 30.0 * s4
        dh1 = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4
        dh4 = -12.0 * s2 + 28.0 * s3 - 15.0 * s4
        dh2 = s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4
        dh3 = 1.5 * s2 - 4.0 * s3 + 2.5 * s4
        ddh5 = 60.0 * s - 180.0 * s2 + 120.0 * s3
        ddh1 = -36.0 * s + 96.0 * s2 - 60.0 * s3
        ddh4 = -24.0 * s + 84.0 * s2 - 60.0 * s3
        ddh2 = 1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s3
        ddh3 = 3.0 * s - 12.0 * s2 + 10.0 * s3
        value = y0 + dy * h5 + h * (d0 * h1 + d1 * h4) + h * h * (a0 * h2 + a1 * h3)
        first = dy * dh5 / h + d0 * dh1 + d1 * dh4 + h * (a0 * dh2 + a1 * dh3)
        second = dy * ddh5 / (h * h) + (d0 * ddh1 + d1 * ddh4) / h + a0 * ddh2 + a1 * ddh3
        if np.any(outside):
            before = t < nodes[0]
            value = np.where(outside, np.where(before, self.value[0], self.value[-1]), value)
            first = np.where(outside, 0.0, first)
            second = np.where(outside, 0.0, second)
        return value, first, second

    def shifted(self, offset_s: float, start_value: float | None = None) -> ShapedSignal:
        """The same signal delayed by ``offset_s`` (s), optionally starting exactly at ``start_value``.

        With ``start_value`` the values become ``(value - value[0]) + start_value``: equal nodes stay
        equal (so still stretches stay exactly still) and the first node is exactly ``start_value``,
        which lets :meth:`concatenate` join pieces computed separately without a rounding step.
        """
        value = self.value if start_value is None else (self.value - self.value[0]) + float(start_value)
        return ShapedSignal(self.time_s + float(offset_s), value, self.first, self.second)

    @classmethod
    def constant(cls, value: float, start_s: float, stop_s: float) -> ShapedSignal:
        """A signal holding ``value`` on ``[start_s, stop_s]`` (two nodes, exact zeros)."""
        return cls(np.array([start_s, stop_s]), np.full(2, float(value)), np.zeros(2), np.zeros(2))

    @classmethod
    def concatenate(cls, pieces: Sequence[ShapedSignal]) -> ShapedSignal:
        """Join signals end to start (each must start at the previous one's stop time and value)."""
        if not pieces:
            raise OptionsError("ShapedSignal.concatenate needs at least one piece")
        parts = [pieces[0]]
        for k, piece in enumerate(pieces[1:], start=1):
            prev = parts[-1]
            if abs(piece.start_s - prev.stop_s) > 1e-9 or abs(piece.value[0] - prev.value[-1]) > 1e-9:
                raise OptionsError(
                    f"ShapedSignal.concatenate: piece {k} starts at {piece.start_s} s with value "
                    f"{piece.value[0]}; the previous one ends at {prev.stop_s} s with value {prev.value[-1]}"
                )
            parts.append(piece)
        columns = [
            np.concatenate([getattr(parts[0], name)] + [getattr(q, name)[1:] for q in parts[1:]])
            for name in ("time_s", "value", "first", "second")
        ]
        return cls(*columns)


@dataclasses.dataclass(frozen=True, eq=False)
class ShapedResponse:
    """Commands shaped by :func:`reference_filter` and simulated by :func:`control.forced_response`.

    With ``m`` channels (one filter each, the same bandwidth) the arrays carry a channel axis; for a
    single channel given as 1-D levels it is dropped.

    Attributes
    ----------
    time_s : ndarray, shape (N,)
        Uniform simulation grid from 0, s.
    command : ndarray, shape (N,) or (N, m)
        The piecewise-constant reference at the grid points.
    states : ndarray, shape (N, order) or (N, m, order)
        The filter's states as returned by python-control: ``[y, y', y'', ...]``.
    value, first, second : ndarray, shape (N,) or (N, m)
        The shaped trajectory and its first two derivatives after the settle blend (equal to the
        first three states where no blend acts).
    filter : control.StateSpace
        The simulated system (the reference filter, block-diagonal for several channels).
    natural_frequency_rad_s : float
    """

    time_s: np.ndarray
    command: np.ndarray
    states: np.ndarray
    value: np.ndarray
    first: np.ndarray
    second: np.ndarray
    filter: control.StateSpace
    natural_frequency_rad_s: float

    def signal(self, offset_s: float = 0.0, channel: int | None = None) -> ShapedSignal:
        """One channel as a :class:`ShapedSignal`, its grid shifted by ``offset_s`` (s).

        ``channel`` is required for a multi-channel response and must be None otherwise.
        """
        if (channel is None) != (self.value.ndim == 1):
            raise OptionsError(
                f"channel must be given for a {self.value.ndim}-D response and only then; got {channel!r}"
            )
        pick = (slice(None),) if channel is None else (slice(None), channel)
        return ShapedSignal(
            self.time_s + float(offset_s), self.value[pick], self.first[pick], self.second[pick]
        )


def _block_filter(wn: float, order: int, channels: int) -> control.StateSpace:
    if channels == 1:
        return reference_filter(wn, order)
    single = reference_filter(wn, order)
    eye = np.eye(channels)
    return control.ss(
        np.kron(eye, single.A),
        np.kron(eye, single.B),
        np.eye(channels * order),
        np.zeros((channels * order, channels)),
    )


def shape_commands(
    command_times_s: Sequence[float],
    command_levels: Sequence[float] | np.ndarray,
    *,
    natural_frequency_rad_s: float,
    stop_s: float,
    order: int = DEFAULT_ORDER,
    initial_level: float | Sequence[float] = 0.0,
    grid_step_s: float = GRID_STEP_S,
    settle_window_s: tuple[float, float] | None = None,
) -> ShapedResponse:
    """Shape step sequences through the reference filter with :func:`control.forced_response`.

    Parameters
    ----------
    command_times_s : sequence of float, length K
        Times (s, in ``[0, stop_s]``, increasing) at which the references jump; they are rounded to
        the nearest grid point. python-control interpolates the input linearly between grid points,
        so a jump at a grid point after the first acts as a ramp over the grid step before it (a
        delay of half a step).
    command_levels : array_like, shape (K,) or (K, m)
        The reference level of each channel from each command time on (the trajectory's unit).
    natural_frequency_rad_s : float
        Filter bandwidth ``wn``, rad/s.
    stop_s : float
        End of the simulation, s; the grid is ``k stop_s / round(stop_s / grid_step_s)``.
    order : int, default 4
        Filter order (3 to 8).
    initial_level : float or sequence of m floats, default 0
        Reference and (rest) state before the first command.
    grid_step_s : float, default 1e-3
        Nominal grid step, s.
    settle_window_s : (float, float), optional
        ``(start, stop)`` in s: blend the response into the last command level there with a septic
        smoothstep, so that from ``stop`` on the trajectory is exactly at the final level with zero
        derivatives. ``None`` keeps the raw filter response.

    Returns
    -------
    ShapedResponse
    """
    times = np.asarray(command_times_s, dtype=np.float64).reshape(-1)
    raw_levels = np.asarray(command_levels, dtype=np.float64)
    single = raw_levels.ndim == 1
    levels = raw_levels.reshape(raw_levels.shape[0], -1) if raw_levels.ndim in (1, 2) else raw_levels
    if levels.ndim != 2 or times.size == 0 or levels.shape[0] != times.size:
        raise OptionsError(
            "command_levels must have shape (K,) or (K, m) with K = len(command_times_s) > 0; "
            f"got {raw_levels.shape} for {times.size} times"
        )
    channels = levels.shape[1]
    initial = np.broadcast_to(np.asarray(initial_level, dtype=np.float64), (channels,)).copy()
    stop_s = _check_positive("stop_s", stop_s)
    step = _check_positive("grid_step_s", grid_step_s)
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(levels)) and np.all(np.isfinite(initial))):
        raise OptionsError("command times, levels and initial_level must be finite")
    if times[0] < 0.0 or times[-1] > stop_s or np.any(np.diff(times) < 0.0):
        raise OptionsError(f"command_times_s must increase within [0, stop_s={stop_s}]; got {times.tolist()}")
    wn = _check_positive("natural_frequency_rad_s", natural_frequency_rad_s)
    n = _check_order(order)
    n_steps = max(int(round(stop_s / step)), 2)
    dt = stop_s / n_steps
    grid = np.arange(n_steps + 1) * dt
    command = np.tile(initial, (grid.size, 1))
    for index, level in zip(np.rint(times / dt).astype(int), levels, strict=True):
        command[index:] = level
    system = _block_filter(wn, n, channels)
    x0 = np.zeros((channels, n))
    x0[:, 0] = initial
    response = control.forced_response(system, grid, command.T, initial_state=x0.reshape(-1))
    states = np.asarray(response.states, dtype=np.float64).T.reshape(grid.size, channels, n)
    value, first, second = (states[:, :, k].copy() for k in range(3))
    if settle_window_s is not None:
        for c in range(channels):
            value[:, c], first[:, c], second[:, c] = _settle(
                grid, value[:, c], first[:, c], second[:, c], float(levels[-1, c]), settle_window_s
            )
    if single:
        command, states, value, first, second = (a[:, 0] for a in (command, states, value, first, second))
    return ShapedResponse(
        time_s=_readonly(grid),
        command=_readonly(command),
        states=_readonly(states),
        value=_readonly(value),
        first=_readonly(first),
        second=_readonly(second),
        filter=system,
        natural_frequency_rad_s=wn,
    )


def _settle(
    grid: np.ndarray,
    value: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    target: float,
    window_s: tuple[float, float],
) -> Derivatives:
    """Blend ``y`` into ``target``: ``y + S (target - y)`` with ``S`` a septic step over the window."""
    start, stop = (float(v) for v in window_s)
    if not (grid[0] <= start < stop <= grid[-1] + 1e-12):
        raise OptionsError(
            f"settle_window_s must satisfy 0 <= start < stop <= stop_s={grid[-1]:g}; got {window_s!r}"
        )
    span = stop - start
    s, ds, dds = septic_smoothstep((grid - start) / span)
    ds, dds = ds / span, dds / (span * span)
    gap = target - value
    blended = value + s * gap
    d1 = first + ds * gap - s * first
    d2 = second + dds * gap - 2.0 * ds * first - s * second
    done = grid >= stop - 1e-12
    blended[done], d1[done], d2[done] = target, 0.0, 0.0
    return blended, d1, d2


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


def missing_fraction(tau: float, order: int = DEFAULT_ORDER) -> float:
    """Fraction of a step not yet reached at ``tau = wn t``: ``Q(n, tau)``."""
    return float(gammaincc(_check_order(order), tau))
