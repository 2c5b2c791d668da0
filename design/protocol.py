"""Calibration protocols: an ordered list of primitives with limits, a start pose and joint names.

A :class:`Protocol` turns into one :class:`design.trajectory.Motion` (:meth:`Protocol.to_motion`)
that the simulator takes unchanged, into JSON (:meth:`Protocol.to_json`, exact round trip), into
numbered plain-language instructions (:meth:`Protocol.instructions`) and Markdown, and into a plot of
the expected signals (:func:`plot_protocol`).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from design.primitive_words import _axis_name, _axis_words, _degrees, _seconds
from design.primitives import (
    AxisTilt,
    JointNames,
    Limits,
    Pose,
    Primitive,
    PrimitiveProfile,
    Rest,
    SequentialRotation,
    acceleration_per_lever_arm,
    primitive_from_dict,
)
from design.seeding import check_seed
from design.shaping import ShapedSignal, hinge_motion
from design.trajectory import Motion
from estimation.exceptions import OptionsError

__all__ = [
    "PROTOCOL_FORMAT",
    "PROTOCOL_VERSION",
    "Protocol",
    "example_protocol",
    "plot_protocol",
]

logger = logging.getLogger(__name__)

#: ``"format"`` entry of a protocol file.
PROTOCOL_FORMAT = "hingeaxis-protocol"

#: ``"version"`` entry of a protocol file.
PROTOCOL_VERSION = 1

_TOP_KEYS = ("format", "version", "name", "description", "names", "start", "limits", "primitives")


def _strict(cls: type, data: Any, where: str) -> Any:
    """Build the frozen dataclass ``cls`` from a mapping, naming an unknown key."""
    if not isinstance(data, Mapping):
        raise OptionsError(f"{where} must be an object; got {type(data).__name__}")
    names = [f.name for f in dataclasses.fields(cls)]
    for key in data:
        if key not in names:
            raise OptionsError(f"{where}: unknown key {key!r}; valid keys are: {', '.join(names)}")
    return cls(**data)


@dataclasses.dataclass(frozen=True)
class Protocol:
    """An ordered list of motion primitives, the limits they respect and how to say them.

    Parameters
    ----------
    primitives : sequence of Primitive
        The steps, in order (at least one). Each starts from the pose the previous one ends in.
    limits : Limits, default Limits()
        Rate and acceleration bounds; every step is checked against them on construction (an
        :class:`~estimation.exceptions.OptionsError` names the step, the parameter and the limit).
        :meth:`fitted` stretches the steps to fit instead.
    start : Pose, default Pose()
        Pose at the beginning (by default the hinge axis is horizontal and the joint bent 90 deg).
    names : JointNames, default JointNames()
        Words for the two segments and the joint in the instructions.
    name : str, default "protocol"
        Short identifier.
    description : str, default ""
        One line about the protocol's purpose.
    """

    primitives: tuple[Primitive, ...]
    limits: Limits = Limits()
    start: Pose = Pose()
    names: JointNames = JointNames()
    name: str = "protocol"
    description: str = ""

    def __post_init__(self) -> None:
        raw = self.primitives
        if isinstance(raw, Primitive) or not isinstance(raw, Sequence) or not raw:
            raise OptionsError(f"Protocol.primitives must be a non-empty sequence of primitives; got {raw!r}")
        steps = tuple(raw)
        for k, step in enumerate(steps, start=1):
            if not isinstance(step, Primitive):
                raise OptionsError(
                    f"Protocol.primitives[{k - 1}] must be a Primitive; got {type(step).__name__}"
                )
        object.__setattr__(self, "primitives", steps)
        for field, cls in (("limits", Limits), ("start", Pose), ("names", JointNames)):
            if not isinstance(getattr(self, field), cls):
                raise OptionsError(f"Protocol.{field} must be a {cls.__name__}; got {getattr(self, field)!r}")
        for field in ("name", "description"):
            if not isinstance(getattr(self, field), str):
                raise OptionsError(f"Protocol.{field} must be a string; got {getattr(self, field)!r}")
        if not self.name.strip():
            raise OptionsError("Protocol.name must not be empty")
        for k, (step, pose) in enumerate(zip(steps, self.poses(), strict=False), start=1):
            try:
                step.check(self.limits, pose)
            except OptionsError as exc:
                raise OptionsError(f"Protocol step {k}: {exc}") from None

    @classmethod
    def fitted(
        cls,
        primitives: Sequence[Primitive],
        *,
        limits: Limits | None = None,
        start: Pose | None = None,
        allow_shrink: bool = False,
        **kwargs: Any,
    ) -> Protocol:
        """Build a protocol after fitting every step to the limits (:meth:`Primitive.fit_to`).

        Parameters
        ----------
        primitives : sequence of Primitive
        limits : Limits, optional
        start : Pose, optional
        allow_shrink : bool, default False
            Also shorten steps slower than needed (the fastest admissible protocol).
        **kwargs
            ``names``, ``name``, ``description`` as for :class:`Protocol`.
        """
        limits = Limits() if limits is None else limits
        pose = Pose() if start is None else start
        steps = []
        for step in primitives:
            if not isinstance(step, Primitive):
                raise OptionsError(f"Protocol.fitted needs Primitive steps; got {type(step).__name__}")
            fitted = step.fit_to(limits, pose, allow_shrink=allow_shrink)
            steps.append(fitted)
            pose = fitted.end_pose(pose)
        return cls(tuple(steps), limits=limits, start=Pose() if start is None else start, **kwargs)

    # ------------------------------------------------------------------ timeline
    def poses(self) -> tuple[Pose, ...]:
        """The pose before each step and after the last one (``len(primitives) + 1`` poses)."""
        out = [self.start]
        for step in self.primitives:
            out.append(step.end_pose(out[-1]))
        return tuple(out)

    def step_times_s(self) -> tuple[tuple[float, float], ...]:
        """``(start, stop)`` of each step, s."""
        edges = np.concatenate([[0.0], np.cumsum([step.duration_s for step in self.primitives])])
        return tuple((float(a), float(b)) for a, b in zip(edges[:-1], edges[1:], strict=True))

    @property
    def duration_s(self) -> float:
        """Total length, s."""
        return float(sum(step.duration_s for step in self.primitives))

    def profiles(self) -> tuple[PrimitiveProfile, ...]:
        """Measured peaks of each step (from its start pose)."""
        return tuple(step.profile(pose) for step, pose in zip(self.primitives, self.poses(), strict=False))

    def peak_rate_rad_s(self) -> float:
        """Largest angular rate of either segment over the protocol, rad/s."""
        return max(p.peak_rate_rad_s for p in self.profiles())

    def peak_acceleration_m_s2(self, lever_arm_m: float | None = None) -> float:
        """Largest worst-case sensor acceleration at ``lever_arm_m`` (default: the limits'), m/s^2.

        Parameters
        ----------
        lever_arm_m : float, optional
            Distance of the sensor from the joint centre, m; ``self.limits.lever_arm_m`` by default.

        Returns
        -------
        float
            The largest peak over the steps (each from its start pose), m/s^2, without gravity.
        """
        lever = self.limits.lever_arm_m if lever_arm_m is None else lever_arm_m
        return max(p.peak_acc_m_s2(lever) for p in self.profiles())

    # ------------------------------------------------------------------ motion
    def to_motion(self, seed: int = 0) -> Motion:
        """The whole protocol as one :class:`~design.trajectory.Motion` for :func:`design.simulate`.

        Parameters
        ----------
        seed : int, default 0
            Draws the heading of the set-up about the vertical (uniform; it changes no IMU signal,
            only world-frame quantities such as sensor positions).

        Returns
        -------
        Motion
            ``rest_s`` is the shorter of a leading and a trailing :class:`Rest` (0 without both);
            ``parameters`` holds the protocol's dict and the seed.
        """
        pieces: list[list[ShapedSignal]] = [[], [], []]
        for step, pose, (t0, _) in zip(self.primitives, self.poses(), self.step_times_s(), strict=False):
            for c, signal in enumerate(step.channels(pose)):
                # continue exactly from the previous step's last value (poses round-trip through degrees)
                level = pieces[c][-1].value[-1] if pieces[c] else None
                pieces[c].append(signal.shifted(t0, level))
        channels = tuple(ShapedSignal.concatenate(p) for p in pieces)
        total = self.duration_s
        rest = 0.0
        first, last = self.primitives[0], self.primitives[-1]
        if len(self.primitives) > 1 and isinstance(first, Rest) and isinstance(last, Rest):
            rest = min(first.duration_s, last.duration_s)
            if total - 2.0 * rest <= 0.0:
                rest = 0.0
        seed = check_seed(seed, "Protocol.to_motion")
        heading = float(np.random.default_rng(seed).uniform(-np.pi, np.pi))
        return hinge_motion(
            channels,  # type: ignore[arg-type]
            duration_s=total - 2.0 * rest,
            rest_s=rest,
            heading_rad=heading,
            name=self.name,
            description=self.description or ", ".join(step.label(self.names) for step in self.primitives),
            parameters={"protocol": self.to_dict(), "seed": int(seed)},
        )

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (see :meth:`from_dict`)."""
        return {
            "format": PROTOCOL_FORMAT,
            "version": PROTOCOL_VERSION,
            "name": self.name,
            "description": self.description,
            "names": dataclasses.asdict(self.names),
            "start": dataclasses.asdict(self.start),
            "limits": dataclasses.asdict(self.limits),
            "primitives": [step.to_dict() for step in self.primitives],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Protocol:
        """Build a protocol from :meth:`to_dict` output; unknown keys raise, naming the key.

        Omitted entries other than ``"primitives"`` take their defaults.

        Parameters
        ----------
        data : Mapping
            The keys of :meth:`to_dict`: ``"format"`` (``"hingeaxis-protocol"`` if given),
            ``"version"``, ``"name"``, ``"description"``, ``"names"`` (a :class:`JointNames` as a
            mapping), ``"start"`` (a :class:`Pose`, degrees), ``"limits"`` (a :class:`Limits`: rad/s,
            m/s^2, m) and the required ``"primitives"`` (a list of :meth:`Primitive.to_dict` mappings).

        Returns
        -------
        Protocol
            Checked against its limits on construction.

        Raises
        ------
        OptionsError
            For an unknown or missing key, a wrong format or version, an invalid value, or a step
            that exceeds the limits.
        """
        if not isinstance(data, Mapping):
            raise OptionsError(f"a protocol must be an object; got {type(data).__name__}")
        for key in data:
            if key not in _TOP_KEYS:
                raise OptionsError(f"protocol: unknown key {key!r}; valid keys are: {', '.join(_TOP_KEYS)}")
        if data.get("format", PROTOCOL_FORMAT) != PROTOCOL_FORMAT:
            raise OptionsError(f"protocol: format must be {PROTOCOL_FORMAT!r}; got {data['format']!r}")
        if data.get("version", PROTOCOL_VERSION) != PROTOCOL_VERSION:
            raise OptionsError(
                f"protocol: version {data['version']!r} is not supported (only {PROTOCOL_VERSION})"
            )
        if "primitives" not in data:
            raise OptionsError("protocol: missing key 'primitives'")
        raw = data["primitives"]
        if not isinstance(raw, list):
            raise OptionsError(f"protocol: primitives must be a list; got {type(raw).__name__}")
        steps = tuple(primitive_from_dict(item, f"protocol primitive {k}") for k, item in enumerate(raw, 1))
        kwargs: dict[str, Any] = {}
        for key, kind in (("names", JointNames), ("start", Pose), ("limits", Limits)):
            if key in data:
                kwargs[key] = _strict(kind, data[key], f"protocol {key}")
        for key in ("name", "description"):
            if key in data:
                kwargs[key] = data[key]
        return cls(steps, **kwargs)

    def to_json(self, indent: int | None = 2) -> str:
        """JSON text of :meth:`to_dict` (floats in shortest round-trip form).

        Parameters
        ----------
        indent : int or None, default 2
            Indentation of the JSON text (as for :func:`json.dumps`); None writes a single line.

        Returns
        -------
        str
        """
        return json.dumps(self.to_dict(), indent=indent, ensure_ascii=False)

    @classmethod
    def from_json(cls, text: str) -> Protocol:
        """Parse :meth:`to_json` output; malformed JSON raises :class:`OptionsError`.

        Parameters
        ----------
        text : str
            JSON text of a protocol (as written by :meth:`to_json`, e.g. ``protocol.json`` from
            ``hingeaxis design``).

        Returns
        -------
        Protocol
            As :meth:`from_dict` builds it (same errors).
        """
        try:
            data = json.loads(text)
        except (TypeError, json.JSONDecodeError) as exc:
            raise OptionsError(f"protocol JSON cannot be parsed: {exc}") from None
        return cls.from_dict(data)

    # ------------------------------------------------------------------ words
    def instructions(self, names: JointNames | None = None) -> str:
        """Numbered plain-language instructions, with the start position and the total time.

        Parameters
        ----------
        names : JointNames, optional
            Overrides :attr:`names`.
        """
        n = self.names if names is None else names
        start = self.start
        lines = [
            f"Start position: the {n.joint} bent to about {_degrees(start.joint_deg)} (0° is straight), "
            f"and {_axis_name(n)} {_axis_words(start.inclination_deg)}."
        ]
        for k, (step, pose) in enumerate(zip(self.primitives, self.poses(), strict=False), start=1):
            lines.append(f"{k}. {step.instruction(n, pose)}")
        lines.append(f"Total time: about {_seconds(self.duration_s)}.")
        return "\n".join(lines)

    def to_markdown(self, names: JointNames | None = None) -> str:
        """A Markdown page: summary, a table of the steps with their peaks, the instructions.

        Parameters
        ----------
        names : JointNames, optional
            Overrides :attr:`names` in the table and the instructions.

        Returns
        -------
        str
            The page; peak rates in rad/s, peak accelerations in m/s^2 at ``limits.lever_arm_m``.
        """
        n = self.names if names is None else names
        lim = self.limits
        rows = [
            f"# Protocol: {self.name}",
            "",
            *([self.description, ""] if self.description else []),
            f"Total duration {self.duration_s:.1f} s; limits: angular rate {lim.max_rate_rad_s:g} rad/s, "
            f"sensor acceleration {lim.max_acc_m_s2:g} m/s^2 at {lim.lever_arm_m:g} m from the {n.joint}.",
            "",
            "| step | what | start (s) | duration (s) | peak rate (rad/s) | peak acceleration (m/s^2) |",
            "| ---: | --- | ---: | ---: | ---: | ---: |",
        ]
        for k, (step, prof, (t0, _)) in enumerate(
            zip(self.primitives, self.profiles(), self.step_times_s(), strict=True), start=1
        ):
            rows.append(
                f"| {k} | {step.label(n)} | {t0:.1f} | {step.duration_s:.1f} | {prof.peak_rate_rad_s:.2f} "
                f"| {prof.peak_acc_m_s2(lim.lever_arm_m):.2f} |"
            )
        steps = self.instructions(n).split("\n")
        rows += ["", "## Instructions", "", steps[0], "", *steps[1:-1], "", steps[-1], ""]
        return "\n".join(rows)


def example_protocol(names: JointNames | None = None, limits: Limits | None = None) -> Protocol:
    """Rest, segment 1 alone, segment 2 alone, axis tilt to 45 deg, rest (47 s with the default limits).

    From the default start (hinge horizontal) the sequential steps pin both axes up to sign
    (docs/theory.md, R3) and the tilt makes the accelerometer resolve the sign pairing, so the axes
    are unique. The steps are fitted to ``limits`` (:meth:`Protocol.fitted`): with the default limits
    they keep their default times (10 s rests, 10.5 s per rotation, a 6 s tilt), tighter limits
    stretch them.

    Parameters
    ----------
    names : JointNames, optional
        Words for the instructions; ``JointNames()`` by default.
    limits : Limits, optional
        Rate (rad/s) and acceleration (m/s^2 at ``lever_arm_m``, m) bounds; ``Limits()`` by default.

    Returns
    -------
    Protocol
    """
    return Protocol.fitted(
        (
            Rest(10.0),
            SequentialRotation(moving_segment=1),
            SequentialRotation(moving_segment=2),
            AxisTilt(45.0),
            Rest(10.0),
        ),
        limits=limits,
        names=JointNames() if names is None else names,
        name="example",
        description="rest, each segment alone about the hinge, tilt the hinge to 45 deg, rest (unique)",
    )


def plot_protocol(
    protocol: Protocol,
    ax: Any = None,
    *,
    seed: int = 0,
    sampling_rate_hz: float = 100.0,
) -> dict[str, Any]:
    """Plot the expected signals of a protocol against time.

    Panels: angles (hinge inclination, segment-1 rotation about the hinge, joint angle; degrees),
    angular rates of both segments (rad/s) and the worst-case sensor acceleration at
    ``limits.lever_arm_m`` (m/s^2), the limits dashed, step boundaries dotted and numbered.

    Parameters
    ----------
    protocol : Protocol
    ax : matplotlib Axes or sequence of up to 3 Axes, optional
        Where to draw: one Axes gets the angles and (on a twin y axis) the rates; two or three get
        the panels in order. None creates a figure with three panels.
    seed : int, default 0
        Passed to :meth:`Protocol.to_motion`.
    sampling_rate_hz : float, default 100
        Time resolution of the curves, Hz.

    Returns
    -------
    dict
        ``"axes"``: the Axes used; ``"lines"``: name -> Line2D (``inclination``, ``segment1``,
        ``joint``, ``rate1``, ``rate2``, ``rate_limit``, and with a third panel ``acceleration``,
        ``acc_limit``); ``"boundaries"``: the step-boundary lines; ``"labels"``: the step numbers.
    """
    import matplotlib.pyplot as plt

    if not isinstance(protocol, Protocol):
        raise OptionsError(f"protocol must be a Protocol; got {type(protocol).__name__}")
    if not (
        isinstance(sampling_rate_hz, (int, float))
        and math.isfinite(sampling_rate_hz)
        and sampling_rate_hz > 0
    ):
        raise OptionsError(f"sampling_rate_hz must be a positive number; got {sampling_rate_hz!r}")
    if ax is None:
        _, axes = plt.subplots(3, 1, sharex=True, figsize=(9.0, 7.0))
        axes = list(axes)
    elif isinstance(ax, Sequence) or isinstance(ax, np.ndarray):
        axes = list(np.ravel(ax))
        if not 1 <= len(axes) <= 3:
            raise OptionsError(f"ax must hold 1 to 3 Axes; got {len(axes)}")
    else:
        axes = [ax]
    if len(axes) == 1:
        axes.append(axes[0].twinx())
    motion = protocol.to_motion(seed)
    t = np.arange(0.0, motion.total_duration_s + 0.5 / sampling_rate_hz, 1.0 / sampling_rate_hz)
    state = motion.evaluate(t)
    _, omega2, domega2 = state.segment2()
    hinge_up = state.R1[:, 2, :] @ motion.joint_axis
    theta1 = motion.rotation.angles[1](t)
    lines: dict[str, Any] = {}
    lim = protocol.limits
    n = protocol.names
    angle_ax, rate_ax = axes[0], axes[1]
    (lines["inclination"],) = angle_ax.plot(
        t, np.degrees(np.arcsin(np.clip(hinge_up, -1, 1))), label="hinge inclination"
    )
    (lines["segment1"],) = angle_ax.plot(t, np.degrees(theta1), label=f"{n.segment1} about the hinge")
    (lines["joint"],) = angle_ax.plot(t, np.degrees(state.alpha), label=f"{n.joint} angle")
    angle_ax.set_ylabel("angle (deg)")
    angle_ax.legend(loc="upper right", fontsize="small")
    (lines["rate1"],) = rate_ax.plot(t, np.linalg.norm(state.omega1_b, axis=1), label=f"|w| {n.segment1}")
    (lines["rate2"],) = rate_ax.plot(t, np.linalg.norm(omega2, axis=1), label=f"|w| {n.segment2}")
    lines["rate_limit"] = rate_ax.axhline(lim.max_rate_rad_s, color="k", linestyle="--", label="rate limit")
    rate_ax.set_ylabel("angular rate (rad/s)")
    rate_ax.legend(loc="upper left" if rate_ax is not axes[0] else "lower right", fontsize="small")
    if len(axes) == 3:
        acc_ax = axes[2]
        acc = lim.lever_arm_m * np.maximum(
            acceleration_per_lever_arm(state.omega1_b, state.domega1_b),
            acceleration_per_lever_arm(omega2, domega2),
        )
        (lines["acceleration"],) = acc_ax.plot(t, acc, label=f"sensor acceleration at {lim.lever_arm_m:g} m")
        lines["acc_limit"] = acc_ax.axhline(
            lim.max_acc_m_s2, color="k", linestyle="--", label="acceleration limit"
        )
        acc_ax.set_ylabel("acceleration (m/s^2)")
        acc_ax.legend(loc="upper right", fontsize="small")
    axes[-1 if len(axes) == 3 else 0].set_xlabel("time (s)")
    boundaries, labels = [], []
    for k, (t0, t1) in enumerate(protocol.step_times_s(), start=1):
        for a in {id(a): a for a in axes[: 3 if len(axes) == 3 else 1]}.values():
            boundaries.append(a.axvline(t0, color="0.6", linestyle=":", linewidth=0.8))
        labels.append(
            angle_ax.text(
                0.5 * (t0 + t1),
                1.01,
                str(k),
                transform=angle_ax.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize="small",
            )
        )
    angle_ax.set_title(f"{protocol.name}: {protocol.duration_s:.0f} s", pad=14)
    return {"axes": axes, "lines": lines, "boundaries": boundaries, "labels": labels}
