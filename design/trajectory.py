"""Motion trajectories with exact analytic derivatives: scalar building blocks, rotations, Motion.

Every scalar signal returns its value and its exact first and second time derivatives, so the
simulated angular rates and accelerations are closed-form (never finite differences). Orientations
are products of elementary rotations about fixed unit axes, ``R(t) = B Rot(u_1, theta_1(t)) ...
Rot(u_m, theta_m(t))`` with a constant base rotation ``B``; :class:`RotationProduct` returns ``R``,
the body angular rate and the body angular acceleration exactly.

A :class:`Motion` describes two rigid segments joined by a hinge: the orientation ``R1(t)`` of
segment 1 (segment-1 frame to world; world z up), the joint angle ``alpha(t)`` and the position
``p(t)`` of the joint centre in the world (m). The hinge axis has the same fixed coordinates
``joint_axis`` in both segment frames and segment 2 has the orientation ``R2 = R1 Rot(joint_axis,
alpha)``. The named generators live in :mod:`design.motions`.

Time is in s; angles in rad; a signal's derivatives are per s and per s^2 of its unit.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from design.kinematics import product_kinematics
from estimation.exceptions import OptionsError
from estimation.geometry import axis_angle_matrix, cross

__all__ = [
    "E_X",
    "E_Y",
    "E_Z",
    "JOINT_AXIS_SEGMENT",
    "PULSE_PEAK_CURVATURE",
    "SMOOTHSTEP_MAX_SLOPE",
    "Antiderivative",
    "BodyFixedPoint",
    "Constant",
    "Cosine",
    "Motion",
    "MotionState",
    "Product",
    "PulseTrain",
    "RotationProduct",
    "ScalarSignal",
    "Scaled",
    "Sine",
    "SinusoidSum",
    "SmoothStep",
    "Sum",
    "VectorSignal",
    "Window",
    "as_signal",
    "check_timing",
    "hold_sequence",
    "septic_smoothstep",
]

#: Unit vectors of a frame, handy as rotation axes.
E_X = (1.0, 0.0, 0.0)
E_Y = (0.0, 1.0, 0.0)
E_Z = (0.0, 0.0, 1.0)

#: Hinge axis in segment coordinates (both segments), the default of :class:`Motion`.
JOINT_AXIS_SEGMENT = (0.0, 0.0, 1.0)

#: Largest slope of the septic smoothstep on [0, 1] (at x = 1/2): 140 / 64.
SMOOTHSTEP_MAX_SLOPE = 140.0 / 64.0

#: ``-b''(0)`` of the pulse ``b(x) = (1 - x^2)^5`` of :class:`PulseTrain`: a pulse of amplitude ``a``
#: and half-width ``w`` has the second derivative ``-10 a / w^2`` at its centre.
PULSE_PEAK_CURVATURE = 10.0

Derivatives = tuple[np.ndarray, np.ndarray, np.ndarray]


def _times(t: np.ndarray | float) -> np.ndarray:
    return np.atleast_1d(np.asarray(t, dtype=np.float64))


def septic_smoothstep(x: np.ndarray) -> Derivatives:
    """Evaluate the septic smoothstep ``s = 35x^4 - 84x^5 + 70x^6 - 20x^7`` and its derivatives.

    ``x`` is clipped to [0, 1]; ``s`` rises from 0 to 1 and its first three derivatives vanish at
    both ends, so a signal built from it is C^3 across the joins (the simulated angular acceleration
    is C^1).

    Parameters
    ----------
    x : ndarray
        Normalised time (dimensionless).

    Returns
    -------
    s, ds, dds : ndarray
        ``s(x)``, ``s'(x) = 140 x^3 (1-x)^3`` and ``s''(x) = 420 x^2 (1-x)^2 (1-2x)``; the
        derivatives are exactly zero where x is clipped.
    """
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    y = 1.0 - x
    x2 = x * x
    s = x2 * x2 * (35.0 - 84.0 * x + 70.0 * x2 - 20.0 * x2 * x)
    ds = 140.0 * (x * y) ** 3
    dds = 420.0 * (x * y) ** 2 * (1.0 - 2.0 * x)
    return s, ds, dds


class ScalarSignal(abc.ABC):
    """A scalar function of time with exact first and second derivatives.

    Subclasses implement :meth:`evaluate`. Signals combine with ``+``, ``-`` and ``*`` (by a number
    or by another signal) into :class:`Sum`, :class:`Scaled` and :class:`Product`.
    """

    @abc.abstractmethod
    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return the value and its first and second time derivatives at the times ``t``.

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Times in s.

        Returns
        -------
        value, first, second : ndarray, shape (N,)
            In the signal's unit, per s and per s^2.
        """

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        """Return the value at the times ``t`` (s)."""
        return self.evaluate(t)[0]

    def __add__(self, other: ScalarSignal | float) -> ScalarSignal:
        return Sum((self, as_signal(other)))

    def __radd__(self, other: ScalarSignal | float) -> ScalarSignal:
        return Sum((as_signal(other), self))

    def __neg__(self) -> ScalarSignal:
        return Scaled(self, -1.0)

    def __sub__(self, other: ScalarSignal | float) -> ScalarSignal:
        return Sum((self, -as_signal(other)))

    def __rsub__(self, other: ScalarSignal | float) -> ScalarSignal:
        return Sum((as_signal(other), -self))

    def __mul__(self, other: ScalarSignal | float) -> ScalarSignal:
        if isinstance(other, ScalarSignal):
            return Product(self, other)
        return Scaled(self, float(other))

    def __rmul__(self, other: float) -> ScalarSignal:
        return Scaled(self, float(other))


def as_signal(value: ScalarSignal | float) -> ScalarSignal:
    """Return ``value`` unchanged if it is a signal, else a :class:`Constant` holding it."""
    if isinstance(value, ScalarSignal):
        return value
    return Constant(float(value))


@dataclasses.dataclass(frozen=True)
class Constant(ScalarSignal):
    """A constant ``value``; both derivatives are exactly zero."""

    value: float = 0.0

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`."""
        t = _times(t)
        return np.full(t.shape, float(self.value)), np.zeros(t.shape), np.zeros(t.shape)


@dataclasses.dataclass(frozen=True)
class SinusoidSum(ScalarSignal):
    """``sum_k amplitudes[k] * sin(2 pi frequencies_hz[k] (t - reference_s) + phases_rad[k])``.

    Parameters
    ----------
    amplitudes : sequence of float
        Amplitudes in the signal's unit (rad for an angle, m for a position).
    frequencies_hz : sequence of float
        Frequencies in Hz (non-negative), one per amplitude.
    phases_rad : sequence of float
        Phases in rad, one per amplitude.
    reference_s : float, default 0
        Time origin of the phases, in s.
    """

    amplitudes: tuple[float, ...]
    frequencies_hz: tuple[float, ...]
    phases_rad: tuple[float, ...]
    reference_s: float = 0.0

    def __post_init__(self) -> None:
        fields = {}
        for name in ("amplitudes", "frequencies_hz", "phases_rad"):
            values = tuple(float(v) for v in np.atleast_1d(getattr(self, name)))
            if not all(math.isfinite(v) for v in values):
                raise OptionsError(f"SinusoidSum {name} must be finite; got {values}")
            fields[name] = values
        if len({len(v) for v in fields.values()}) != 1:
            lengths = {name: len(v) for name, v in fields.items()}
            raise OptionsError(
                f"SinusoidSum needs equally many amplitudes, frequencies and phases; got {lengths}"
            )
        if any(f < 0.0 for f in fields["frequencies_hz"]):
            raise OptionsError(f"SinusoidSum frequencies_hz must be >= 0; got {fields['frequencies_hz']}")
        for name, values in fields.items():
            object.__setattr__(self, name, values)

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`."""
        t = _times(t)
        a = np.asarray(self.amplitudes)
        w = 2.0 * np.pi * np.asarray(self.frequencies_hz)
        arg = (t[:, None] - self.reference_s) * w[None, :] + np.asarray(self.phases_rad)[None, :]
        sin, cos = np.sin(arg), np.cos(arg)
        return sin @ a, cos @ (a * w), -(sin @ (a * w * w))


@dataclasses.dataclass(frozen=True)
class SmoothStep(ScalarSignal):
    """A septic smoothstep: 0 before ``start_s``, ``height`` after ``stop_s``, C^3 everywhere.

    Parameters
    ----------
    start_s, stop_s : float
        Start and end of the transition in s (``start_s < stop_s``).
    height : float, default 1
        Total change, in the signal's unit. The largest slope is
        ``SMOOTHSTEP_MAX_SLOPE * |height| / (stop_s - start_s)``.
    """

    start_s: float
    stop_s: float
    height: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start_s) and math.isfinite(self.stop_s) and self.start_s < self.stop_s):
            raise OptionsError(
                "SmoothStep needs finite start_s < stop_s; "
                f"got start_s={self.start_s!r}, stop_s={self.stop_s!r}"
            )

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`."""
        t = _times(t)
        span = self.stop_s - self.start_s
        s, ds, dds = septic_smoothstep((t - self.start_s) / span)
        h = float(self.height)
        return h * s, h * ds / span, h * dds / (span * span)


@dataclasses.dataclass(frozen=True)
class Window(ScalarSignal):
    """A smooth plateau envelope: 0 outside [start_s, stop_s], 1 inside after ramps of ``ramp_s``.

    The envelope is the product of a rising and a falling :class:`SmoothStep`, so it is C^3 and
    exactly zero (with exactly zero derivatives) outside the window. Multiplying a signal by it
    gives a motion that is exactly at rest outside the window.

    Parameters
    ----------
    start_s, stop_s : float
        Window limits in s.
    ramp_s : float
        Duration of each ramp in s; ``0 < 2 ramp_s <= stop_s - start_s``. The largest slope of the
        envelope is ``SMOOTHSTEP_MAX_SLOPE / ramp_s`` (1/s).
    """

    start_s: float
    stop_s: float
    ramp_s: float

    def __post_init__(self) -> None:
        if not (
            math.isfinite(self.start_s)
            and math.isfinite(self.stop_s)
            and math.isfinite(self.ramp_s)
            and self.ramp_s > 0.0
            and 2.0 * self.ramp_s <= self.stop_s - self.start_s + 1e-12
        ):
            raise OptionsError(
                "Window needs finite limits and 0 < 2 ramp_s <= stop_s - start_s; got "
                f"start_s={self.start_s!r}, stop_s={self.stop_s!r}, ramp_s={self.ramp_s!r}"
            )

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`."""
        t = _times(t)
        up, dup, ddup = septic_smoothstep((t - self.start_s) / self.ramp_s)
        down, ddown, dddown = septic_smoothstep((self.stop_s - t) / self.ramp_s)
        inv = 1.0 / self.ramp_s
        dup, ddup = dup * inv, ddup * inv * inv
        ddown, dddown = -ddown * inv, dddown * inv * inv
        return up * down, dup * down + up * ddown, ddup * down + 2.0 * dup * ddown + up * dddown


@dataclasses.dataclass(frozen=True)
class Sum(ScalarSignal):
    """The sum of ``terms`` (derivatives add)."""

    terms: tuple[ScalarSignal, ...]

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`."""
        t = _times(t)
        total = [np.zeros(t.shape) for _ in range(3)]
        for term in self.terms:
            for acc, part in zip(total, term.evaluate(t), strict=True):
                acc += part
        return total[0], total[1], total[2]


@dataclasses.dataclass(frozen=True)
class Scaled(ScalarSignal):
    """``factor * signal``."""

    signal: ScalarSignal
    factor: float

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`."""
        v, d, dd = self.signal.evaluate(t)
        k = float(self.factor)
        return k * v, k * d, k * dd


@dataclasses.dataclass(frozen=True)
class Product(ScalarSignal):
    """``left * right`` (product rule: ``(fg)'' = f''g + 2f'g' + fg''``)."""

    left: ScalarSignal
    right: ScalarSignal

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`."""
        f, df, ddf = self.left.evaluate(t)
        g, dg, ddg = self.right.evaluate(t)
        return f * g, df * g + f * dg, ddf * g + 2.0 * df * dg + f * ddg


@dataclasses.dataclass(frozen=True)
class Cosine(ScalarSignal):
    """``cos(angle(t))`` of an angle signal (rad); the derivatives follow by the chain rule.

    ``(cos a)' = -a' sin a`` and ``(cos a)'' = -a'' sin a - a'^2 cos a``.
    """

    angle: ScalarSignal

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`."""
        a, da, dda = self.angle.evaluate(t)
        cos, sin = np.cos(a), np.sin(a)
        return cos, -sin * da, -cos * da * da - sin * dda


@dataclasses.dataclass(frozen=True)
class Sine(ScalarSignal):
    """``sin(angle(t))`` of an angle signal (rad); the derivatives follow by the chain rule.

    ``(sin a)' = a' cos a`` and ``(sin a)'' = a'' cos a - a'^2 sin a``.
    """

    angle: ScalarSignal

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`."""
        a, da, dda = self.angle.evaluate(t)
        cos, sin = np.cos(a), np.sin(a)
        return sin, cos * da, -sin * da * da + cos * dda


def _gauss_legendre_unit(points: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes on [0, 1] and their weights (summing to 1)."""
    nodes, weights = np.polynomial.legendre.leggauss(points)
    return 0.5 * (nodes + 1.0), 0.5 * weights


#: The quadrature of :class:`Antiderivative`: eight points, exact for polynomials of degree 15.
_GAUSS_NODES, _GAUSS_WEIGHTS = _gauss_legendre_unit(8)

#: Most panels an :class:`Antiderivative` tabulates (its tables hold four floats per knot).
_MAX_PANELS = 10_000_000


@dataclasses.dataclass(frozen=True, eq=False)
class Antiderivative(ScalarSignal):
    """``F(t) = int_{start_s}^{t} f(u) du`` of a signal ``f`` that vanishes outside [start_s, stop_s].

    The first and second derivatives are the integrand's own value and first derivative, exact. The
    value is tabulated at knots (every ``step_s`` from ``start_s`` to ``stop_s``, and at each of
    ``breakpoints_s``) by eight-point Gauss-Legendre quadrature on each panel, and interpolated
    between two knots by the quintic Hermite polynomial through ``F``, ``F' = f`` and ``F'' = f'`` at
    both. On a panel of length ``h`` on which ``f`` is five times continuously differentiable, the
    interpolation error is at most ``h^6 max|f^(5)| / 46080`` (the Hermite remainder ``F^(6)(xi)
    (t - a)^3 (t - b)^3 / 6!``), and the quadrature's ``h^17 max|f^(16)| / 5.9e22``; so pass the
    points where ``f`` or one of its first five derivatives jumps (the ends of septic ramps, say) as
    ``breakpoints_s``. The panel integrals are summed in order, each value in float64.

    Before ``start_s`` the value is 0 and after ``stop_s`` it is held at ``F(stop_s)``; the integrand
    must vanish (with its derivative) outside [start_s, stop_s] for the returned derivatives to be
    those of the value there, as a signal multiplied by a :class:`Window` does.

    Parameters
    ----------
    integrand : ScalarSignal
        ``f``, in the signal's unit per s (m/s for a position, say).
    start_s, stop_s : float
        Limits of the integration in s (``start_s < stop_s``).
    step_s : float, default 0.02
        Largest distance between two knots, s.
    breakpoints_s : sequence of float, optional
        Further knots in s; those outside (start_s, stop_s) are ignored.
    """

    integrand: ScalarSignal
    start_s: float
    stop_s: float
    step_s: float = 0.02
    breakpoints_s: tuple[float, ...] = ()
    _knots: np.ndarray = dataclasses.field(init=False, repr=False)
    _table: np.ndarray = dataclasses.field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.integrand, ScalarSignal):
            raise OptionsError(f"Antiderivative integrand must be a ScalarSignal; got {self.integrand!r}")
        start, stop, step = (float(v) for v in (self.start_s, self.stop_s, self.step_s))
        if not (math.isfinite(start) and math.isfinite(stop) and start < stop):
            raise OptionsError(
                f"Antiderivative needs finite start_s < stop_s; got start_s={self.start_s!r}, "
                f"stop_s={self.stop_s!r}"
            )
        if not (math.isfinite(step) and step > 0.0):
            raise OptionsError(f"Antiderivative step_s must be a positive number of s; got {self.step_s!r}")
        panels = math.ceil((stop - start) / step)
        if panels > _MAX_PANELS:
            raise OptionsError(
                f"Antiderivative over {stop - start:g} s at step_s={step:g} needs {panels} panels, more "
                f"than {_MAX_PANELS}; take a longer step_s"
            )
        breaks = np.array(self.breakpoints_s, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(breaks)):
            raise OptionsError(f"Antiderivative breakpoints_s must be finite; got {breaks.tolist()}")
        grid = np.linspace(start, stop, panels + 1)
        breaks = breaks[(breaks > start) & (breaks < stop)]
        # a breakpoint closer to a grid knot than 1e-6 step_s would make a panel of next to no length
        nearest = np.abs(grid[np.clip(np.rint((breaks - start) / step).astype(int), 0, panels)] - breaks)
        knots = np.unique(np.concatenate([grid, breaks[nearest > 1e-6 * step]]))
        lengths = np.diff(knots)
        nodes = knots[:-1, None] + lengths[:, None] * _GAUSS_NODES[None, :]
        values = self.integrand.evaluate(nodes.reshape(-1))[0].reshape(nodes.shape)
        value = np.concatenate([[0.0], np.cumsum(lengths * (values @ _GAUSS_WEIGHTS))])
        rate, slope, _ = self.integrand.evaluate(knots)
        table = np.stack([value, rate, slope], axis=1)
        knots.flags.writeable = False
        table.flags.writeable = False
        object.__setattr__(self, "start_s", start)
        object.__setattr__(self, "stop_s", stop)
        object.__setattr__(self, "step_s", step)
        object.__setattr__(self, "breakpoints_s", tuple(float(b) for b in self.breakpoints_s))
        object.__setattr__(self, "_knots", knots)
        object.__setattr__(self, "_table", table)

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`."""
        t = _times(t)
        rate, slope, _ = self.integrand.evaluate(t)
        knots, table = self._knots, self._table
        inside = np.clip(t, knots[0], knots[-1])
        k = np.clip(np.searchsorted(knots, inside, side="right") - 1, 0, knots.size - 2)
        h = knots[k + 1] - knots[k]
        s = (inside - knots[k]) / h
        s2 = s * s
        s3 = s2 * s
        rise = s3 * (10.0 - 15.0 * s + 6.0 * s2)
        left, right = table[k], table[k + 1]
        value = (
            left[:, 0] * (1.0 - rise)
            + right[:, 0] * rise
            + h * left[:, 1] * (s - s3 * (6.0 - 8.0 * s + 3.0 * s2))
            + h * right[:, 1] * (s3 * (-4.0 + 7.0 * s - 3.0 * s2))
            + h * h * left[:, 2] * (0.5 * (s2 - s3 * (3.0 - 3.0 * s + s2)))
            + h * h * right[:, 2] * (0.5 * s3 * (1.0 - 2.0 * s + s2))
        )
        return value, rate, slope


@dataclasses.dataclass(frozen=True, eq=False)
class PulseTrain(ScalarSignal):
    """``sum_k amplitudes[k] b((t - centres_s[k]) / half_width_s)``, compact pulses ``b(x) = (1 - x^2)^5``.

    ``b`` is zero for ``|x| >= 1`` and its first four derivatives vanish at ``|x| = 1``, so the train is
    C^4 and exactly zero (with exactly zero derivatives) between the pulses. ``b'(x) = -10 x (1 -
    x^2)^4`` and ``b''(x) = (1 - x^2)^3 (90 x^2 - 10)``: the second derivative is ``-10`` at the
    centre (:data:`PULSE_PEAK_CURVATURE`), changes sign at ``|x| = 1/3`` and has side lobes of
    ``+160/27`` at ``|x| = 1/sqrt(3)``; a pulse leaves no net change in value or first derivative.

    Parameters
    ----------
    centres_s : sequence of float
        Pulse centres in s, increasing and at least ``2 half_width_s`` apart (no two overlap).
    amplitudes : sequence of float
        Peak value of each pulse, in the signal's unit.
    half_width_s : float
        Half the length of each pulse's support, s.
    """

    centres_s: tuple[float, ...]
    amplitudes: tuple[float, ...]
    half_width_s: float

    def __post_init__(self) -> None:
        centres = tuple(float(c) for c in np.atleast_1d(np.asarray(self.centres_s, dtype=np.float64)))
        amplitudes = tuple(float(a) for a in np.atleast_1d(np.asarray(self.amplitudes, dtype=np.float64)))
        width = self.half_width_s
        if not (isinstance(width, (int, float)) and math.isfinite(width) and width > 0.0):
            raise OptionsError(f"PulseTrain half_width_s must be a positive number of s; got {width!r}")
        if len(centres) != len(amplitudes):
            raise OptionsError(
                f"PulseTrain needs one amplitude per centre; got {len(centres)} centres and "
                f"{len(amplitudes)} amplitudes"
            )
        if not all(math.isfinite(v) for v in centres + amplitudes):
            raise OptionsError(
                f"PulseTrain centres_s and amplitudes must be finite; got {centres}, {amplitudes}"
            )
        gaps = np.diff(centres)
        if np.any(gaps < 2.0 * width):
            k = int(np.argmax(gaps < 2.0 * width))
            raise OptionsError(
                f"PulseTrain pulses must not overlap: centres {centres[k]:g} and {centres[k + 1]:g} s are "
                f"less than 2 half_width_s = {2.0 * width:g} s apart"
            )
        object.__setattr__(self, "centres_s", centres)
        object.__setattr__(self, "amplitudes", amplitudes)
        object.__setattr__(self, "half_width_s", float(width))

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value and first two derivatives at ``t`` (s), as :meth:`ScalarSignal.evaluate`."""
        t = _times(t)
        if not self.centres_s:
            return np.zeros(t.shape), np.zeros(t.shape), np.zeros(t.shape)
        centres, amplitudes = np.asarray(self.centres_s), np.asarray(self.amplitudes)
        after = np.searchsorted(centres, t)
        left = np.clip(after - 1, 0, centres.size - 1)
        right = np.clip(after, 0, centres.size - 1)
        nearest = np.where(np.abs(t - centres[left]) <= np.abs(t - centres[right]), left, right)
        width = self.half_width_s
        x = (t - centres[nearest]) / width
        y = np.where(np.abs(x) < 1.0, 1.0 - x * x, 0.0)
        a = amplitudes[nearest]
        y3 = y * y * y
        return (
            a * y3 * y * y,
            a * (-10.0 * x * y3 * y) / width,
            a * (y3 * (90.0 * x * x - 10.0)) / (width * width),
        )


def hold_sequence(
    values: Sequence[float], switch_times_s: Sequence[float], transition_s: Sequence[float] | float
) -> ScalarSignal:
    """Build a piecewise-constant signal with smooth (septic) transitions between its levels.

    Parameters
    ----------
    values : sequence of float, length K
        Levels held in turn, in the signal's unit.
    switch_times_s : sequence of float, length K - 1
        Start of each transition in s (increasing).
    transition_s : float or sequence of float
        Duration of each transition in s (one for all, or one per transition).

    Returns
    -------
    ScalarSignal
        ``values[0]`` before the first transition, ``values[k]`` after the k-th.
    """
    values = [float(v) for v in values]
    starts = [float(s) for s in switch_times_s]
    if len(starts) != len(values) - 1:
        raise OptionsError(
            f"hold_sequence needs one switch time per transition ({len(values) - 1}); got {len(starts)}"
        )
    durations = np.broadcast_to(np.asarray(transition_s, dtype=np.float64), (len(starts),))
    terms: list[ScalarSignal] = [Constant(values[0])]
    for k, (start, span) in enumerate(zip(starts, durations, strict=True)):
        if k and start < starts[k - 1] + durations[k - 1] - 1e-12:
            raise OptionsError(f"hold_sequence transitions overlap at transition {k} (start {start} s)")
        terms.append(SmoothStep(start, start + float(span), values[k + 1] - values[k]))
    return Sum(tuple(terms))


def _rotation_matrix(value: np.ndarray | None, name: str) -> np.ndarray:
    if value is None:
        return np.eye(3)
    m = np.array(value, dtype=np.float64)
    if m.shape != (3, 3) or not np.all(np.isfinite(m)):
        raise OptionsError(f"{name} must be a finite (3, 3) rotation matrix; got shape {m.shape}")
    if np.max(np.abs(m.T @ m - np.eye(3))) > 1e-9 or np.linalg.det(m) < 0.0:
        raise OptionsError(f"{name} must be orthonormal with determinant +1; got {m.tolist()}")
    return m


@dataclasses.dataclass(frozen=True, eq=False)
class RotationProduct:
    """``R(t) = base @ Rot(axes[0], angles[0](t)) @ ... @ Rot(axes[m-1], angles[m-1](t))``.

    ``R`` maps body coordinates to reference coordinates. The body angular rate (``R' dR/dt =
    [w]x``) and the body angular acceleration are exact:

    ``w = sum_k c_k theta_k'`` with ``c_k = Q_k' u_k`` and the tail product ``Q_k = F_{k+1} ...
    F_m``; ``dw/dt = sum_k (c_k theta_k'' - w_k x c_k theta_k')`` with ``w_k = sum_{l>k} c_l
    theta_l'`` the body rate of ``Q_k`` (from ``d(Q'v)/dt = Q' dv/dt - w_Q x Q'v``).

    Parameters
    ----------
    axes : array_like, shape (m, 3)
        Fixed rotation axes (normalised), each in the frame after the rotations to its left.
    angles : sequence of ScalarSignal, length m
        Rotation angles in rad.
    base : array_like, shape (3, 3), optional
        Constant rotation applied first (leftmost); identity by default.
    """

    axes: np.ndarray
    angles: tuple[ScalarSignal, ...]
    base: np.ndarray | None = None

    def __post_init__(self) -> None:
        axes = np.array(self.axes, dtype=np.float64).reshape(-1, 3)
        norms = np.linalg.norm(axes, axis=1)
        if not np.all(np.isfinite(norms)) or np.any(norms == 0.0):
            raise OptionsError(f"RotationProduct axes must be finite non-zero vectors; got {axes.tolist()}")
        angles = tuple(self.angles)
        if len(angles) != axes.shape[0] or not all(isinstance(a, ScalarSignal) for a in angles):
            raise OptionsError(
                "RotationProduct needs one ScalarSignal angle per axis; "
                f"got {axes.shape[0]} axes and {len(angles)} angles"
            )
        axes = axes / norms[:, None]
        base = _rotation_matrix(self.base, "RotationProduct base")
        axes.flags.writeable = False
        base.flags.writeable = False
        object.__setattr__(self, "axes", axes)
        object.__setattr__(self, "angles", angles)
        object.__setattr__(self, "base", base)

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the orientation, body rate and body angular acceleration at the times ``t``.

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Times in s.

        Returns
        -------
        rotation : ndarray, shape (N, 3, 3)
            Body-to-reference rotation matrices.
        rate : ndarray, shape (N, 3)
            Body angular rate in body coordinates, rad/s.
        acceleration : ndarray, shape (N, 3)
            Its time derivative (body coordinates), rad/s^2.
        """
        t = _times(t)
        if not self.angles:
            still = np.zeros((t.size, 3))
            return np.broadcast_to(self.base, (t.size, 3, 3)).copy(), still, still.copy()
        return product_kinematics(self.axes, [angle.evaluate(t) for angle in self.angles], base=self.base)


@dataclasses.dataclass(frozen=True)
class VectorSignal:
    """Three scalar signals stacked as a vector (a position in m, say).

    Parameters
    ----------
    components : tuple of three ScalarSignal
        x, y and z components.
    """

    components: tuple[ScalarSignal, ScalarSignal, ScalarSignal] = (
        Constant(),
        Constant(),
        Constant(),
    )

    def __post_init__(self) -> None:
        comps = tuple(as_signal(c) for c in self.components)
        if len(comps) != 3:
            raise OptionsError(f"VectorSignal needs 3 components; got {len(comps)}")
        object.__setattr__(self, "components", comps)

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return value, first and second derivative, each of shape (N, 3)."""
        parts = [c.evaluate(t) for c in self.components]
        return tuple(np.stack([p[k] for p in parts], axis=1) for k in range(3))  # type: ignore[return-value]


@dataclasses.dataclass(frozen=True, eq=False)
class BodyFixedPoint:
    """A point fixed in a rotating body whose reference point translates: ``p(t) = o(t) + R(t) r``.

    ``o`` is the body's reference point in the world (m), ``R`` the body's orientation (body to world)
    and ``r`` the point's fixed offset from ``o`` in body coordinates (m). With the body rate ``w``
    and its derivative ``dw`` in body coordinates (as :meth:`RotationProduct.evaluate` returns
    them), the derivatives are exact:

    ``p' = o' + R (w x r)`` and ``p'' = o'' + R (dw x r + w x (w x r))``,

    the world-frame ``W x (R r)`` and ``A x (R r) + W x (W x (R r))`` with ``W = R w`` and ``A = R dw``
    (``d(R w)/dt = R dw``, as ``w x w = 0``). ``|p - o| = |r|`` at all times. It evaluates like a
    :class:`VectorSignal`, so it can be a :class:`Motion`'s position.

    Parameters
    ----------
    origin : VectorSignal or BodyFixedPoint
        ``o(t)``, m in the world frame.
    rotation : RotationProduct
        ``R(t)``, body to world.
    offset_m : array_like, shape (3,)
        ``r``, m in body coordinates.
    """

    origin: VectorSignal | BodyFixedPoint
    rotation: RotationProduct
    offset_m: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.origin, (VectorSignal, BodyFixedPoint)):
            raise OptionsError(
                f"BodyFixedPoint origin must be a VectorSignal or a BodyFixedPoint; got {self.origin!r}"
            )
        if not isinstance(self.rotation, RotationProduct):
            raise OptionsError(f"BodyFixedPoint rotation must be a RotationProduct; got {self.rotation!r}")
        offset = np.array(self.offset_m, dtype=np.float64)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise OptionsError(
                f"BodyFixedPoint offset_m must be a finite vector of shape (3,); got {self.offset_m!r}"
            )
        offset.flags.writeable = False
        object.__setattr__(self, "offset_m", offset)

    def evaluate(self, t: np.ndarray | float) -> Derivatives:
        """Return the position (m), velocity (m/s) and acceleration (m/s^2), each of shape (N, 3).

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Times in s.

        Returns
        -------
        value, first, second : ndarray, shape (N, 3)
            ``p``, ``p'`` and ``p''`` in the world frame.
        """
        t = _times(t)
        origin, origin_rate, origin_acceleration = self.origin.evaluate(t)
        rot, rate, acceleration = self.rotation.evaluate(t)
        r = np.broadcast_to(self.offset_m, rate.shape)
        turning = cross(rate, r)
        body_acceleration = cross(acceleration, r) + cross(rate, turning)
        return (
            origin + np.einsum("nij,j->ni", rot, self.offset_m),
            origin_rate + np.einsum("nij,nj->ni", rot, turning),
            origin_acceleration + np.einsum("nij,nj->ni", rot, body_acceleration),
        )


def check_timing(duration_s: float, rest_s: float) -> None:
    """Raise :class:`OptionsError` unless ``duration_s > 0`` and ``rest_s >= 0`` (finite, in s)."""
    if not (isinstance(duration_s, (int, float)) and math.isfinite(duration_s) and duration_s > 0.0):
        raise OptionsError(f"duration_s must be a positive number of seconds; got {duration_s!r}")
    if not (isinstance(rest_s, (int, float)) and math.isfinite(rest_s) and rest_s >= 0.0):
        raise OptionsError(f"rest_s must be a non-negative number of seconds; got {rest_s!r}")


@dataclasses.dataclass(frozen=True, eq=False)
class MotionState:
    """Kinematics of segment 1 and the joint at N times (float64, SI); segment 2 via :meth:`segment2`.

    Attributes
    ----------
    time_s : ndarray, shape (N,)
        Times in s.
    R1 : ndarray, shape (N, 3, 3)
        Orientation of segment 1 (segment-1 frame to world).
    omega1_b, domega1_b : ndarray, shape (N, 3)
        Angular rate (rad/s) and angular acceleration (rad/s^2) of segment 1 in segment-1
        coordinates.
    alpha, alpha_dot, alpha_ddot : ndarray, shape (N,)
        Joint angle (rad) and its first two derivatives (rad/s, rad/s^2).
    p, p_dot, p_ddot : ndarray, shape (N, 3)
        Joint-centre position (m), velocity (m/s) and acceleration (m/s^2) in the world frame.
    joint_axis : ndarray, shape (3,)
        Unit hinge axis in segment coordinates.
    """

    time_s: np.ndarray
    R1: np.ndarray
    omega1_b: np.ndarray
    domega1_b: np.ndarray
    alpha: np.ndarray
    alpha_dot: np.ndarray
    alpha_ddot: np.ndarray
    p: np.ndarray
    p_dot: np.ndarray
    p_ddot: np.ndarray
    joint_axis: np.ndarray

    def segment2(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact orientation, angular rate and angular acceleration of segment 2.

        With ``A = Rot(j, alpha)``: ``R2 = R1 A``, ``w2 = A' w1 + alpha_dot j`` and
        ``dw2 = A' dw1 - (alpha_dot j) x (A' w1) + alpha_ddot j`` (segment-2 coordinates).

        Returns
        -------
        R2 : ndarray, shape (N, 3, 3)
            Segment-2 frame to world.
        omega2_b : ndarray, shape (N, 3)
            rad/s, segment-2 coordinates.
        domega2_b : ndarray, shape (N, 3)
            rad/s^2, segment-2 coordinates.
        """
        j = self.joint_axis
        hinge = axis_angle_matrix(j, self.alpha)
        rotated = np.einsum("nji,nj->ni", hinge, self.omega1_b)
        relative = self.alpha_dot[:, None] * j[None, :]
        omega2 = rotated + relative
        domega2 = (
            np.einsum("nji,nj->ni", hinge, self.domega1_b)
            - cross(relative, rotated)
            + self.alpha_ddot[:, None] * j[None, :]
        )
        return self.R1 @ hinge, omega2, domega2


@dataclasses.dataclass(frozen=True, eq=False)
class Motion:
    """A hinge-joint motion: segment-1 orientation, joint angle and joint-centre position over time.

    Parameters
    ----------
    name : str
        Short identifier (the registry key for generated motions).
    description : str
        One line: what moves and which identifiability result it illustrates.
    rotation : RotationProduct
        ``R1(t)``, segment-1 frame to world (world z up).
    joint_angle : ScalarSignal
        ``alpha(t)`` in rad.
    duration_s : float
        Length of the moving part in s.
    rest_s : float, default 0
        Exact rest before and after the moving part, in s; the trial spans ``total_duration_s``.
    position : VectorSignal or BodyFixedPoint, optional
        Joint-centre position in the world frame, m; fixed at the origin by default.
    joint_axis : array_like, shape (3,), optional
        Hinge axis in segment coordinates (normalised); ``JOINT_AXIS_SEGMENT`` by default.
    parameters : mapping, optional
        The generator's arguments, recorded for the ground-truth sidecar.
    """

    name: str
    description: str
    rotation: RotationProduct
    joint_angle: ScalarSignal
    duration_s: float
    rest_s: float = 0.0
    position: VectorSignal | BodyFixedPoint = VectorSignal()
    joint_axis: np.ndarray = JOINT_AXIS_SEGMENT  # type: ignore[assignment]
    parameters: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        check_timing(self.duration_s, self.rest_s)
        if not isinstance(self.position, (VectorSignal, BodyFixedPoint)):
            raise OptionsError(
                f"Motion position must be a VectorSignal or a BodyFixedPoint (m); got {self.position!r}"
            )
        axis = np.array(self.joint_axis, dtype=np.float64).reshape(-1)
        if axis.shape != (3,) or not np.all(np.isfinite(axis)) or np.linalg.norm(axis) == 0.0:
            raise OptionsError(f"joint_axis must be a finite non-zero vector of shape (3,); got {axis!r}")
        axis = axis / np.linalg.norm(axis)
        axis.flags.writeable = False
        object.__setattr__(self, "joint_axis", axis)
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    @property
    def total_duration_s(self) -> float:
        """Rest, motion and rest: ``duration_s + 2 rest_s``, in s."""
        return float(self.duration_s + 2.0 * self.rest_s)

    @property
    def rest_intervals_s(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The closed rest intervals (s) before and after the motion; empty if ``rest_s == 0``."""
        end = self.rest_s + self.duration_s
        return (0.0, float(self.rest_s)), (float(end), self.total_duration_s)

    def rest_mask(self, t: np.ndarray) -> np.ndarray:
        """Return a mask of the times ``t`` (s) in a rest interval (none if ``rest_s == 0``).

        Parameters
        ----------
        t : array_like
            Times in s, any shape.

        Returns
        -------
        ndarray of bool, same shape as ``t``
            True where ``t`` lies in one of the closed :attr:`rest_intervals_s`.
        """
        t = np.asarray(t, dtype=np.float64)
        if self.rest_s <= 0.0:
            return np.zeros(t.shape, dtype=bool)
        (a0, a1), (b0, b1) = self.rest_intervals_s
        return ((t >= a0) & (t <= a1)) | ((t >= b0) & (t <= b1))

    def evaluate(self, t: np.ndarray | float) -> MotionState:
        """Evaluate the exact kinematics at the times ``t`` (s); see :class:`MotionState`.

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Times in s (from the start of the leading rest).

        Returns
        -------
        MotionState
            Segment-1 orientation, angular velocity (rad/s) and acceleration (rad/s^2), joint angle
            (rad) and its derivatives, joint-centre position (m) and its derivatives, at the N times.
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        rot, omega, domega = self.rotation.evaluate(t)
        alpha, alpha_dot, alpha_ddot = self.joint_angle.evaluate(t)
        p, p_dot, p_ddot = self.position.evaluate(t)
        return MotionState(
            time_s=t,
            R1=rot,
            omega1_b=omega,
            domega1_b=domega,
            alpha=alpha,
            alpha_dot=alpha_dot,
            alpha_ddot=alpha_ddot,
            p=p,
            p_dot=p_dot,
            p_ddot=p_ddot,
            joint_axis=self.joint_axis,
        )

    def __repr__(self) -> str:
        return f"Motion(name={self.name!r}, duration_s={self.duration_s:g}, rest_s={self.rest_s:g})"
