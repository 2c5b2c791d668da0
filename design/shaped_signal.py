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


def _horner(coefficients: Sequence[np.ndarray], s: np.ndarray) -> np.ndarray:
    """``sum c_i s^i`` by Horner's rule, the coefficients given highest power first."""
    out = coefficients[0] * s
    for c in coefficients[1:-1]:
        out += c
        out *= s
    out += coefficients[-1]
    return out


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

    def _power_coefficients(self, k: np.ndarray) -> list[np.ndarray]:
        """The quintics of the intervals ``k`` in the power basis of ``s``, and their two derivatives.

        Seventeen arrays like ``k``: the interval's start ``t_k`` (s) and length ``h`` (s), the value's
        coefficients ``c0 .. c5`` (``y = c0 + c1 s + ... + c5 s^5``, the Hermite form expanded:
        ``c0 = y_k``, ``c1 = h d_k``, ``c2 = h^2 a_k / 2``), the first derivative's ``d_k, 2 c2 / h ..
        5 c5 / h`` and the second's ``a_k, 6 c3 / h^2 .. 20 c5 / h^2``. The constant terms are the
        node samples themselves, so at every node the samples come back exactly; the last node is a
        degenerate interval of length 1 with only constant terms. Equal nodes with zero derivatives
        give exactly zero coefficients beyond the constants.

        Computed for the intervals asked for, not kept: a table of all intervals would hold 136 bytes
        per node (1.4 kB per sample of a 100 Hz simulation of a protocol, whose nodes are 1 ms apart).
        Each interval's coefficients depend on its two nodes alone, so they are the same whichever
        intervals are computed together.
        """
        last = k == self.time_s.size - 1
        k1 = np.where(last, k, k + 1)
        t, y, d, a = self.time_s, self.value, self.first, self.second
        t0 = t[k]
        h = np.where(last, 1.0, t[k1] - t0)
        y0, d0, a0 = y[k], d[k], a[k]
        dy = y[k1] - y0  # exactly 0 at the last node
        hd0, hd1 = h * d0, h * d[k1]
        ha0, ha1 = h * h * a0, h**2 * a[k1]
        for array in (hd0, hd1, ha0, ha1):
            array[last] = 0.0
        c3 = 10.0 * dy - 6.0 * hd0 - 4.0 * hd1 - 1.5 * ha0 + 0.5 * ha1
        c4 = -15.0 * dy + 8.0 * hd0 + 7.0 * hd1 + 1.5 * ha0 - ha1
        c5 = 6.0 * dy - 3.0 * hd0 - 3.0 * hd1 - 0.5 * ha0 + 0.5 * ha1
        h2 = h * h
        return (
            [t0, h, y0, hd0, 0.5 * ha0, c3, c4, c5]
            + [d0, ha0 / h, 3.0 * c3 / h, 4.0 * c4 / h, 5.0 * c5 / h]
            + [a0, 6.0 * c3 / h2, 12.0 * c4 / h2, 20.0 * c5 / h2]
        )

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`.

        The quintic of each interval is evaluated from its power-basis coefficients by Horner's rule
        (about 2.5x faster than the Hermite basis, and as accurate: the second derivative's rounding
        error, which grows as ``1 / h^2`` in either form, is 1.8e-12 of its peak on a 1 ms grid
        against 2.4e-12 for the basis form, measured against extended precision). At the nodes the
        samples come back exactly.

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
        k = np.clip(np.searchsorted(nodes, t, side="right") - 1, 0, nodes.size - 1)
        t0, h, *c = self._power_coefficients(k)
        s = np.clip((t - t0) / h, 0.0, 1.0)
        value, first, second = _horner(c[5::-1], s), _horner(c[10:5:-1], s), _horner(c[:10:-1], s)
        outside = (t < nodes[0]) | (t > nodes[-1])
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
