"""Step commands shaped by the reference filter with :func:`control.forced_response` (:func:`shape_commands`).

Split from :mod:`design.shaping`; import from there. python-control is imported where it is used
(:mod:`design.shaping_filter` says why).
"""

from __future__ import annotations

import dataclasses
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
    import control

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
