"""A C^2 signal through samples of its value and two derivatives (:class:`ShapedSignal`, quintic Hermite).

Split from :mod:`design.shaping`; import it from there.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from design.trajectory import ScalarSignal
from estimation.exceptions import OptionsError

Derivatives = tuple[np.ndarray, np.ndarray, np.ndarray]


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
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`.

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Times in s; outside ``[start_s, stop_s]`` the end values hold with zero derivatives.

        Returns
        -------
        value, first, second : ndarray, shape (N,)
            In the signal's unit, per s and per s^2.
        """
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

        Parameters
        ----------
        offset_s : float
            Delay added to every node time, s.
        start_value : float, optional
            Value of the first node, in the signal's unit; by default the values are kept.

        Returns
        -------
        ShapedSignal
        """
        value = self.value if start_value is None else (self.value - self.value[0]) + float(start_value)
        return ShapedSignal(self.time_s + float(offset_s), value, self.first, self.second)

    @classmethod
    def constant(cls, value: float, start_s: float, stop_s: float) -> ShapedSignal:
        """A signal holding ``value`` on ``[start_s, stop_s]`` (two nodes, exact zeros).

        Parameters
        ----------
        value : float
            The constant value, in the signal's unit (rad for the hinge channels).
        start_s, stop_s : float
            First and last node time, s, ``start_s < stop_s``.

        Returns
        -------
        ShapedSignal
        """
        return cls(np.array([start_s, stop_s]), np.full(2, float(value)), np.zeros(2), np.zeros(2))

    @classmethod
    def concatenate(cls, pieces: Sequence[ShapedSignal]) -> ShapedSignal:
        """Join signals end to start (each must start at the previous one's stop time and value).

        Parameters
        ----------
        pieces : sequence of ShapedSignal
            At least one signal; piece ``k`` must start where piece ``k - 1`` stops, in time (s) and
            value, to 1e-9.

        Returns
        -------
        ShapedSignal
            The shared nodes appear once.

        Raises
        ------
        OptionsError
            For no pieces, or a piece that does not continue the previous one.
        """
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
