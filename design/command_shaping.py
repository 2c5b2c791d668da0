"""Step commands shaped by the reference filter with :func:`control.forced_response` (:func:`shape_commands`).

Split from :mod:`design.shaping`; import from there. python-control is imported where it is used
(:mod:`design.shaping_filter` says why).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from design.shaped_signal import Derivatives, ShapedSignal, _readonly
from design.shaping_filter import DEFAULT_ORDER, _check_order, _check_positive, reference_filter
from design.trajectory import septic_smoothstep
from estimation.exceptions import OptionsError

if TYPE_CHECKING:
    import control

#: Grid step of the filter simulation, s (1 kHz).
GRID_STEP_S = 1e-3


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
        The filter's states ``[y, y', y'', ...]``: as python-control's ``forced_response`` returns
        them, or superposed from its unit responses on grids longer than the settling time.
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
    import control

    return control.ss(
        np.kron(eye, single.A),
        np.kron(eye, single.B),
        np.eye(channels * order),
        np.zeros((channels * order, channels)),
    )


#: What is left of a unit step's transient when :func:`settling_steps` calls it settled, relative
#: to the largest value of each state (below double-precision rounding).
SETTLED_FRACTION = 1e-17


def settling_steps(natural_frequency_rad_s: float, order: int, step_s: float) -> int:
    """Grid steps after which the reference filter's response to a step has settled to rounding.

    The transient of ``wn^n / (s + wn)^n`` and of each of its state derivatives ``y^(d)`` (relative to
    ``wn^d``) is ``exp(-x)`` times a polynomial of degree ``n - 1`` in ``x = wn t`` with coefficients
    at most ``n`` in size: it is below :data:`SETTLED_FRACTION` from the first ``x`` with
    ``n exp(-x) x^n <= SETTLED_FRACTION`` (``x`` = 57 for order 4, 76 for order 8).
    """
    x = 1.0
    while order * math.exp(-x) * x**order > SETTLED_FRACTION:
        x += 0.5
    return math.ceil(x / (natural_frequency_rad_s * step_s))


def _superposed_states(
    wn: float, order: int, unit_grid: np.ndarray, command: np.ndarray, initial: np.ndarray
) -> np.ndarray:
    """The filter states on the whole grid from two unit responses simulated by python-control.

    The filter is linear and time invariant, and ``command`` (N, m) is piecewise constant: the states
    are the steady state of the command, ``command(t) e_1``, plus each jump's transient, the jump
    times a unit response minus ``e_1``, for the settling time after it (:func:`settling_steps`;
    beyond it the transient is below rounding). python-control simulates the two unit responses on
    ``unit_grid``, the first ``settle + 2`` grid points: a step at the first grid point, and a step at
    a later one, which its linear interpolation of the input makes a ramp over the grid step before
    it. Equal, to rounding, to simulating the whole grid (``forced_response`` steps through it one
    sample at a time in Python: 0.35 s for a 100 s protocol, against 0.03 s this way).
    """
    import control

    unit_input = np.ones((2, unit_grid.size))
    unit_input[1, 0] = 0.0
    unit = control.forced_response(_block_filter(wn, order, 2), unit_grid, unit_input)
    unit_states = np.asarray(unit.states, dtype=np.float64).T.reshape(unit_grid.size, 2, order)
    settled = np.zeros(order)
    settled[0] = 1.0
    at_start = unit_states[:-1, 0] - settled  # step at the first grid point: x(t_m), m = 0 ..
    later = unit_states[1:, 1] - settled  # step at grid point j > 0: x(t_j+m) = this at m
    size = command.shape[0]
    states = np.zeros((size, command.shape[1], order))
    states[:, :, 0] = command
    previous = np.vstack([initial[None, :], command[:-1]])
    for index, channel in zip(*np.nonzero(command != previous), strict=True):
        transient = at_start if index == 0 else later
        stop = min(size, index + transient.shape[0])
        jump = command[index, channel] - previous[index, channel]
        states[index:stop, channel] += jump * transient[: stop - index]
    return states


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

    On a grid longer than the filter's settling time (:func:`settling_steps`) python-control
    simulates two unit responses and the states are superposed from them (:func:`_superposed_states`;
    equal to a simulation of the whole grid to rounding, and 5-7x faster on a 100 s protocol).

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
    # The level of the last command at or before each grid point (a later command at the same
    # point replaces an earlier one), the initial level before the first.
    latest = np.searchsorted(np.rint(times / dt).astype(int), np.arange(grid.size), side="right") - 1
    command = np.where(latest[:, None] >= 0, levels[np.maximum(latest, 0)], initial[None, :])
    system = _block_filter(wn, n, channels)
    settle = settling_steps(wn, n, dt)
    if settle + 2 < grid.size:
        states = _superposed_states(wn, n, grid[: settle + 2], command, initial)
    else:
        x0 = np.zeros((channels, n))
        x0[:, 0] = initial
        import control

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
