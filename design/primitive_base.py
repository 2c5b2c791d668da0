"""The base class of the motion primitives: duration, limits, fitting to the limits, serialisation.

A :class:`Primitive` moves the hinge set-up from a :class:`~design.primitive_params.Pose` through a
few shaped steps; the base class derives everything else from :meth:`Primitive.moves`: its duration,
end pose, trajectories, peaks (:meth:`Primitive.profile`, measured once and scaled exactly with the
time parameter), the check against :class:`~design.primitive_params.Limits` and the stretched or
shortened copy that fits them (:meth:`Primitive.fit_to`).
"""

from __future__ import annotations

import abc
import dataclasses
import logging
import math
from typing import Any, ClassVar

import numpy as np

from design.primitive_params import JointNames, Limits, Pose
from design.primitive_profile import PrimitiveProfile, _channels, _reference_profile, measure_profile
from design.seeding import check_seed
from design.shaping import Move, ShapedSignal, hinge_motion
from design.trajectory import Motion
from estimation.exceptions import OptionsError

__all__ = ["FIT_MARGIN", "MIN_TIME_S", "REFERENCE_TIME_S", "TIME_QUANTUM_S", "Primitive"]

# The primitives log under the name of the public module that documents them.
logger = logging.getLogger("design.primitives")

#: ``fit_to`` puts the binding peak at this fraction of its limit.
FIT_MARGIN = 0.95

#: ``fit_to`` rounds stretched times up to a multiple of this, s.
TIME_QUANTUM_S = 0.01

#: Shortest time parameter ``fit_to`` proposes, s.
MIN_TIME_S = 0.2

#: Time parameter at which :meth:`Primitive.profile` measures (and caches) the peaks, s.
REFERENCE_TIME_S = 1.0


class Primitive(abc.ABC):
    """Base class of the motion primitives (subclasses are frozen dataclasses).

    Subclasses implement :meth:`moves`, :attr:`duration_s`, :meth:`instruction` and :meth:`label`, and
    name their time parameter in ``time_field`` (``None``: nothing to stretch).
    """

    #: The parameter :meth:`fit_to` stretches (s), or None.
    time_field: ClassVar[str | None] = None

    # -- what the primitive does ------------------------------------------------------------------
    @abc.abstractmethod
    def moves(self, start: Pose) -> tuple[Move, ...]:
        """The shaped steps of the channels from ``start`` (see :class:`design.shaping.Move`).

        Parameters
        ----------
        start : Pose
            Pose the primitive starts from (angles in degrees; see :class:`~design.primitive_params.Pose`).

        Returns
        -------
        tuple of Move
            The steps in order; their ``duration_s`` add up to :attr:`duration_s`.
        """

    @property
    def duration_s(self) -> float:
        """Length of the primitive, s."""
        return float(sum(move.duration_s for move in self.moves(Pose())))

    def end_pose(self, start: Pose | None = None) -> Pose:
        """The pose after the primitive, from ``start`` (default ``Pose()``).

        Parameters
        ----------
        start : Pose, optional
            Pose the primitive starts from; ``Pose()`` (hinge horizontal, joint bent 90 deg) by default.

        Returns
        -------
        Pose
        """
        start = Pose() if start is None else start
        net = sum((move.net for move in self.moves(start)), np.zeros(3))
        return Pose.from_channels(tuple(np.asarray(start.channels()) + net))

    @abc.abstractmethod
    def label(self, names: JointNames | None = None) -> str:
        """A few words naming the primitive (for tables and plots).

        Parameters
        ----------
        names : JointNames, optional
            Words for the segments and the joint; ``JointNames()`` ("segment 1", "segment 2", "joint")
            by default.

        Returns
        -------
        str
        """

    @abc.abstractmethod
    def instruction(self, names: JointNames | None = None, start: Pose | None = None) -> str:
        """One step of plain-language instructions (no numbering).

        Parameters
        ----------
        names : JointNames, optional
            Words for the segments and the joint; ``JointNames()`` by default.
        start : Pose, optional
            Pose the primitive starts from; ``Pose()`` (hinge horizontal, joint bent 90 deg) by default.

        Returns
        -------
        str
        """

    def to_motion(self, start: Pose | None = None, *, seed: int = 0) -> Motion:
        """The primitive alone as a :class:`~design.trajectory.Motion` starting from ``start``.

        Parameters
        ----------
        start : Pose, optional
            Pose at ``t = 0``; ``Pose()`` by default.
        seed : int, default 0
            Draws the heading of the set-up about the vertical (it changes no IMU signal).
        """
        start = Pose() if start is None else start
        channels = self.channels(start)
        seed = check_seed(seed, f"{type(self).__name__}.to_motion")
        heading = np.random.default_rng(seed).uniform(-np.pi, np.pi)
        return hinge_motion(
            channels,
            duration_s=self.duration_s,
            heading_rad=heading,
            name=type(self).__name__,
            description=self.label(),
            parameters={"primitive": self.to_dict(), "start": dataclasses.asdict(start), "seed": seed},
        )

    def channels(self, start: Pose | None = None) -> tuple[ShapedSignal, ShapedSignal, ShapedSignal]:
        """Shaped (tilt, theta1, theta2) trajectories in rad from ``t = 0`` (cached per start pose).

        Parameters
        ----------
        start : Pose, optional
            Pose the primitive starts from; ``Pose()`` (hinge horizontal, joint bent 90 deg) by default.

        Returns
        -------
        tuple of 3 ShapedSignal
            The channels of :data:`design.shaping.CHANNELS`, rad (with rates in rad/s and
            accelerations in rad/s^2), over ``[0, duration_s]`` s.
        """
        return _channels(self, Pose() if start is None else start)

    # -- limits -----------------------------------------------------------------------------------
    def profile(self, start: Pose | None = None) -> PrimitiveProfile:
        """Peaks of rate and acceleration of the shaped trajectories, from ``start``.

        Measured once (cached) at the time parameter ``REFERENCE_TIME_S`` and scaled exactly: a
        primitive is a function of ``t / T``, so its rates scale with ``1 / T`` and its
        accelerations with ``1 / T^2``.

        Parameters
        ----------
        start : Pose, optional
            Pose the primitive starts from; ``Pose()`` (hinge horizontal, joint bent 90 deg) by default.

        Returns
        -------
        PrimitiveProfile
            Duration (s), peak rates (rad/s), peak angular acceleration (rad/s^2) and peak linear
            acceleration per metre of lever arm (1/s^2).
        """
        start = Pose() if start is None else start
        if self.time_field is None:
            return measure_profile(self, start)
        ref = _reference_profile(self._canonical(), start)
        k = REFERENCE_TIME_S / float(getattr(self, self.time_field))
        return PrimitiveProfile(
            duration_s=self.duration_s,
            peak_rate_rad_s=ref.peak_rate_rad_s * k,
            peak_rate1_rad_s=ref.peak_rate1_rad_s * k,
            peak_rate2_rad_s=ref.peak_rate2_rad_s * k,
            peak_angular_acc_rad_s2=ref.peak_angular_acc_rad_s2 * k * k,
            peak_acc_per_m_s2=ref.peak_acc_per_m_s2 * k * k,
        )

    def _canonical(self) -> Primitive:
        """The primitive with its time parameter at ``REFERENCE_TIME_S`` (the profile's cache key)."""
        return self._with_time(REFERENCE_TIME_S)

    def peak_rate_rad_s(self, start: Pose | None = None) -> float:
        """Largest angular rate of either segment, rad/s.

        Parameters
        ----------
        start : Pose, optional
            Pose the primitive starts from; ``Pose()`` (hinge horizontal, joint bent 90 deg) by default.

        Returns
        -------
        float
            ``profile(start).peak_rate_rad_s``, rad/s.
        """
        return self.profile(start).peak_rate_rad_s

    def peak_acceleration_m_s2(self, lever_arm_m: float = 0.15, start: Pose | None = None) -> float:
        """Largest linear acceleration of a sensor ``lever_arm_m`` (m) from the joint centre, m/s^2.

        Parameters
        ----------
        lever_arm_m : float, default 0.15
            Distance of the sensor from the (fixed) joint centre, m; the acceleration is taken in the
            worst direction and without gravity.
        start : Pose, optional
            Pose the primitive starts from; ``Pose()`` (hinge horizontal, joint bent 90 deg) by default.

        Returns
        -------
        float
            Peak acceleration, m/s^2.
        """
        return self.profile(start).peak_acc_m_s2(lever_arm_m)

    def _required_scale(self, limits: Limits, start: Pose | None) -> float:
        """Factor on the time parameter that brings the binding peak to ``FIT_MARGIN`` of its limit."""
        prof = self.profile(start)
        rate = prof.peak_rate_rad_s / (FIT_MARGIN * limits.max_rate_rad_s)
        acc = math.sqrt(prof.peak_acc_m_s2(limits.lever_arm_m) / (FIT_MARGIN * limits.max_acc_m_s2))
        return max(rate, acc)

    def check(self, limits: Limits, start: Pose | None = None) -> None:
        """Raise :class:`OptionsError` if the primitive exceeds ``limits``.

        The message names the parameter to change, the peak and the limit, and the value that fits.

        Parameters
        ----------
        limits : Limits
            Rate (rad/s) and acceleration (m/s^2 at ``lever_arm_m``, m) bounds.
        start : Pose, optional
            Pose the primitive starts from; ``Pose()`` (hinge horizontal, joint bent 90 deg) by default.

        Raises
        ------
        OptionsError
            If ``limits`` is not a :class:`~design.primitive_params.Limits`, or a peak exceeds it.
        """
        if not isinstance(limits, Limits):
            raise OptionsError(f"limits must be a Limits; got {type(limits).__name__}")
        prof = self.profile(start)
        acc = prof.peak_acc_m_s2(limits.lever_arm_m)
        problems = []
        if prof.peak_rate_rad_s > limits.max_rate_rad_s:
            problems.append(
                f"peak angular rate {prof.peak_rate_rad_s:.3g} rad/s exceeds "
                f"Limits.max_rate_rad_s={limits.max_rate_rad_s:g}"
            )
        if acc > limits.max_acc_m_s2:
            problems.append(
                f"peak acceleration {acc:.3g} m/s^2 at lever_arm_m={limits.lever_arm_m:g} exceeds "
                f"Limits.max_acc_m_s2={limits.max_acc_m_s2:g}"
            )
        if not problems:
            return
        name = type(self).__name__
        field = self.time_field
        value = getattr(self, field) if field else None
        need = self.fit_to(limits, start)
        raise OptionsError(
            f"{name}.{field}={value:g} s is too fast: {'; '.join(problems)}; use {field} >= "
            f"{getattr(need, field):g} s (fit_to(limits) does this)"
        )

    def fit_to(self, limits: Limits, start: Pose | None = None, *, allow_shrink: bool = False) -> Primitive:
        """A copy that respects ``limits``, its time parameter putting the binding peak at ``FIT_MARGIN``.

        Parameters
        ----------
        limits : Limits
        start : Pose, optional
            Pose the primitive starts from (matters for :class:`AxisTilt`).
        allow_shrink : bool, default False
            Also shorten a primitive that is slower than needed (the fastest admissible version);
            by default only a too fast primitive is changed.

        Returns
        -------
        Primitive
            ``self`` when nothing changes.
        """
        field = self.time_field
        if field is None:
            return self
        scale = self._required_scale(limits, start)
        if scale == 0.0 or (scale * FIT_MARGIN <= 1.0 and not allow_shrink):
            return self
        value = float(getattr(self, field))
        target = max(MIN_TIME_S, math.ceil(value * scale / TIME_QUANTUM_S - 1e-9) * TIME_QUANTUM_S)
        candidate = self._with_time(round(target, 6))
        for _ in range(8):  # time scaling is exact, so this loop normally runs once
            if candidate._required_scale(limits, start) <= 1.0 / FIT_MARGIN:
                break
            target = round(target * 1.01 + TIME_QUANTUM_S, 6)
            candidate = self._with_time(target)
        logger.debug("%s: %s %.3g s -> %.3g s for %s", type(self).__name__, field, value, target, limits)
        return candidate

    def _with_time(self, value: float) -> Primitive:
        return dataclasses.replace(self, **{self.time_field: value})  # type: ignore[arg-type, type-var]

    # -- serialisation ----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready ``{"type": class name, field: value, ...}`` (tuples become lists)."""
        data: dict[str, Any] = {"type": type(self).__name__}
        for field in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, field.name)
            data[field.name] = list(value) if isinstance(value, tuple) else value
        return data
