"""Non-rigid sensor mounts: wobble and skin-like translation of an IMU relative to its segment.

A :class:`MountModel` describes how the sensor-to-segment transform of one IMU moves during a trial:

- :class:`WobbleModel`: the rotation ``W(t)`` of the sensor relative to its segment (segment
  coordinates; x is the segment's long axis), a damped second-order oscillator per axis excited by
  the segment's angular acceleration, by random motion-coupled forcing and by impacts, plus a slow
  drift and a coupling to the joint angle; optionally about a pivot below the sensor;
- :class:`TranslationModel`: a translation ``d(t)`` of the sensor relative to the segment (soft
  tissue), the same kind of oscillator excited by the linear acceleration of the sensor point.

Presets (``MOUNT_PRESETS``, :func:`mount_preset`): ``"rigid"`` (no motion: the simulator's rigid
model, bit for bit), ``"foam"`` (an IMU strapped on foam: 10.5 Hz wobble about the long axis,
0.9 deg RMS during sustained motion, impacts up to 8 deg, 1.5 deg slow drift, 2.5 cm pivot) and
``"skin"`` (soft-tissue artefact: 5 Hz, a few degrees and a few mm). The magnitudes are documented
in ``docs/simulator.md`` ("Realistic mounts and joints"); the dynamics are in
:mod:`design.mount_dynamics`.

Every model is a frozen dataclass; an unknown field raises ``TypeError`` and a value out of range
raises :class:`~estimation.exceptions.OptionsError` naming the field and the value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from estimation.exceptions import OptionsError

__all__ = [
    "MOUNT_PRESETS",
    "MountModel",
    "TranslationModel",
    "WobbleModel",
    "mount_preset",
    "resolve_mounts",
]

#: Natural frequencies allowed for a mount oscillator, Hz (the internal integration grid runs at
#: 1 kHz or more, see :mod:`design.mount_dynamics`).
FREQUENCY_RANGE_HZ = (0.5, 50.0)


def _number(owner: str, name: str, value: Any, low: float, high: float, *, open_low: bool = False) -> float:
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
    if ok:
        ok = (low < value if open_low else low <= value) and value <= high
    if not ok:
        bracket = "(" if open_low else "["
        raise OptionsError(f"{owner}.{name} must be a number in {bracket}{low:g}, {high:g}]; got {value!r}")
    return float(value)


def _triple(owner: str, name: str, value: Any, low: float, high: float) -> tuple[float, float, float]:
    try:
        arr = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise OptionsError(
            f"{owner}.{name} must be 3 numbers in [{low:g}, {high:g}]; got {value!r}"
        ) from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr < low) or np.any(arr > high):
        raise OptionsError(f"{owner}.{name} must be 3 numbers in [{low:g}, {high:g}]; got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclasses.dataclass(frozen=True)
class _Oscillator:
    """Fields shared by both oscillators (documented in the subclasses)."""

    frequency_hz: tuple[float, float, float] = (10.0, 10.0, 10.0)
    damping_ratio: float = 0.2
    axis_weights: tuple[float, float, float] = (1.0, 0.3, 0.3)
    inertial_gain: float = 1.0
    motion_reference_rad_s: float = 2.0

    def _check_common(self) -> None:
        owner = type(self).__name__
        low, high = FREQUENCY_RANGE_HZ
        object.__setattr__(self, "frequency_hz", _triple(owner, "frequency_hz", self.frequency_hz, low, high))
        object.__setattr__(
            self,
            "damping_ratio",
            _number(owner, "damping_ratio", self.damping_ratio, 0.01, 1.0),
        )
        object.__setattr__(self, "axis_weights", _triple(owner, "axis_weights", self.axis_weights, 0.0, 10.0))
        object.__setattr__(
            self, "inertial_gain", _number(owner, "inertial_gain", self.inertial_gain, 0.0, 10.0)
        )
        object.__setattr__(
            self,
            "motion_reference_rad_s",
            _number(owner, "motion_reference_rad_s", self.motion_reference_rad_s, 0.0, 100.0, open_low=True),
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (tuples become lists)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}


@dataclasses.dataclass(frozen=True)
class WobbleModel(_Oscillator):
    """Rotation of the sensor relative to its segment (a wobbling mount).

    The deflection angles ``phi = (phi_x, phi_y, phi_z)`` (rad, about the segment axes; x is the
    segment's long axis) give ``W = Rot(x, phi_x) Rot(y, phi_y) Rot(z, phi_z)`` and the
    sensor-to-segment rotation ``W(t) M``. Each angle is the sum of

    - an oscillator ``phi'' + 2 zeta w_n phi' + w_n^2 phi = u`` (``w_n = 2 pi frequency_hz``) driven by
      ``u = -inertial_gain * dw_seg`` (the segment's angular acceleration, segment coordinates),
      random forcing scaled by ``|w_seg| / motion_reference_rad_s`` (zero at rest, growing with
      the segment's rate) whose stationary response RMS at ``|w_seg| = motion_reference_rad_s`` is
      ``motion_rms_deg * axis_weights``, and impacts (short pulses whose response peaks at up to
      ``impact_peak_deg * axis_weights``);
    - a slow drift: random sinusoids of 0.02-0.2 Hz with RMS ``drift_rms_deg * axis_weights``, faded
      in and out with the moving part (zero during rest) and with zero mean over it, so the mount
      wanders about its nominal orientation;
    - ``flexion_deg_per_rad * (alpha(t) - alpha(0))``: a rotation proportional to the joint angle
      change (skin stretching over a joint).

    Parameters
    ----------
    frequency_hz : (float, float, float), default (10, 10, 10)
        Natural frequency of each axis' oscillator, Hz, in [0.5, 50].
    damping_ratio : float, default 0.2
        Damping ratio zeta of the oscillators, in [0.01, 1].
    axis_weights : (float, float, float), default (1, 0.3, 0.3)
        Relative size of the random, impact and drift deflections about the segment's x (long), y
        and z axes, each in [0, 10].
    inertial_gain : float, default 1
        Coupling to the segment's angular acceleration (dimensionless, in [0, 10]; 1 is a rigid body
        on a torsion spring about its own centre of mass). The quasi-static deflection is
        ``inertial_gain |dw_seg| / w_n^2`` rad.
    motion_reference_rad_s : float, default 2
        Segment rate at which the motion-coupled wobble has the RMS ``motion_rms_deg``, rad/s, in
        (0, 100]; the forcing scales linearly with ``|w_seg|``.
    motion_rms_deg : float, default 0
        Stationary RMS of the motion-coupled random wobble about the long axis at a segment rate of
        ``motion_reference_rad_s``, deg, in [0, 20].
    impact_peak_deg : float, default 0
        Peak deflection (long axis) of the strongest impact, deg, in [0, 30]; each impact's peak is
        drawn uniformly in [0.25, 1] times this, with random signs per axis.
    drift_rms_deg : float, default 0
        RMS of the slow drift about the long axis during the moving part, deg, in [0, 20].
    flexion_deg_per_rad : (float, float, float), default (0, 0, 0)
        Deflection per rad of joint-angle change about the segment's x, y, z axes, deg/rad, each in
        [-30, 30].
    pivot_height_m : float, default 0
        Distance from the pivot of the wobble (the foam or skin underneath) to the sensor, m, in
        [0, 0.2]. The pivot lies on the line from the sensor to the segment's long axis, so the
        sensor moves by ``W l - l`` with ``l = pivot_height_m * (radial direction)``; the
        accelerometer sees that motion's acceleration.
    """

    motion_rms_deg: float = 0.0
    impact_peak_deg: float = 0.0
    drift_rms_deg: float = 0.0
    flexion_deg_per_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    pivot_height_m: float = 0.0

    def __post_init__(self) -> None:
        self._check_common()
        owner = "WobbleModel"
        for name, high in (("motion_rms_deg", 20.0), ("impact_peak_deg", 30.0), ("drift_rms_deg", 20.0)):
            object.__setattr__(self, name, _number(owner, name, getattr(self, name), 0.0, high))
        object.__setattr__(
            self,
            "flexion_deg_per_rad",
            _triple(owner, "flexion_deg_per_rad", self.flexion_deg_per_rad, -30, 30),
        )
        object.__setattr__(
            self, "pivot_height_m", _number(owner, "pivot_height_m", self.pivot_height_m, 0.0, 0.2)
        )


@dataclasses.dataclass(frozen=True)
class TranslationModel(_Oscillator):
    """Translation of the sensor relative to its segment (skin and soft tissue).

    The displacement ``d = (d_x, d_y, d_z)`` (m, segment coordinates) is built like the
    :class:`WobbleModel` deflection: an oscillator per axis driven by ``-inertial_gain`` times the
    linear acceleration of the nominal sensor point (segment coordinates, gravity excluded: a
    soft-tissue mass on a spring), random motion-coupled forcing, impacts, a slow drift and a joint
    angle coupling. The sensor then sits at ``r + d(t)`` instead of ``r``.

    Parameters
    ----------
    frequency_hz : (float, float, float), default (10, 10, 10)
        Natural frequency per axis, Hz, in [0.5, 50].
    damping_ratio : float, default 0.2
        Damping ratio, in [0.01, 1].
    axis_weights : (float, float, float), default (1, 0.3, 0.3)
        Relative size of the random, impact and drift displacement along x (long axis), y, z.
    inertial_gain : float, default 1
        Coupling to the sensor point's acceleration (dimensionless, in [0, 10]); the quasi-static
        displacement is ``inertial_gain |a| / w_n^2`` m.
    motion_reference_rad_s : float, default 2
        Segment rate at which the motion-coupled displacement has the RMS ``motion_rms_mm``, rad/s;
        the forcing scales linearly with ``|w_seg|``.
    motion_rms_mm : float, default 0
        Stationary RMS of the motion-coupled random displacement along the long axis at a segment
        rate of ``motion_reference_rad_s``, mm, in [0, 50].
    impact_peak_mm : float, default 0
        Peak displacement of the strongest impact along the long axis, mm, in [0, 50].
    drift_rms_mm : float, default 0
        RMS of the slow drift along the long axis, mm, in [0, 50].
    flexion_mm_per_rad : (float, float, float), default (0, 0, 0)
        Displacement per rad of joint-angle change along x, y, z, mm/rad, each in [-50, 50].
    """

    motion_rms_mm: float = 0.0
    impact_peak_mm: float = 0.0
    drift_rms_mm: float = 0.0
    flexion_mm_per_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        self._check_common()
        owner = "TranslationModel"
        for name in ("motion_rms_mm", "impact_peak_mm", "drift_rms_mm"):
            object.__setattr__(self, name, _number(owner, name, getattr(self, name), 0.0, 50.0))
        object.__setattr__(
            self, "flexion_mm_per_rad", _triple(owner, "flexion_mm_per_rad", self.flexion_mm_per_rad, -50, 50)
        )


@dataclasses.dataclass(frozen=True)
class MountModel:
    """How one IMU moves relative to its segment during a trial.

    Parameters
    ----------
    name : str, default "custom"
        Label recorded in the ground truth and the trial metadata.
    wobble : WobbleModel or None, default None
        Rotation of the sensor relative to the segment; None: none.
    translation : TranslationModel or None, default None
        Translation of the sensor relative to the segment; None: none.
    impact_rate_hz : float, default 0
        Mean number of impacts per second during the moving part (a Poisson process; none in the
        last second of the motion, so the ringing has died out when the rest begins), in [0, 10].
        Every impact excites both the wobble and the translation of this mount.

    Notes
    -----
    ``MountModel()`` (no wobble, no translation) is rigid: the simulator then uses its exact rigid
    forward model, bit for bit.
    """

    name: str = "custom"
    wobble: WobbleModel | None = None
    translation: TranslationModel | None = None
    impact_rate_hz: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise OptionsError(f"MountModel.name must be a non-empty string; got {self.name!r}")
        if self.wobble is not None and not isinstance(self.wobble, WobbleModel):
            raise OptionsError(
                f"MountModel.wobble must be a WobbleModel or None; got {type(self.wobble).__name__}"
            )
        if self.translation is not None and not isinstance(self.translation, TranslationModel):
            raise OptionsError(
                "MountModel.translation must be a TranslationModel or None; "
                f"got {type(self.translation).__name__}"
            )
        object.__setattr__(
            self, "impact_rate_hz", _number("MountModel", "impact_rate_hz", self.impact_rate_hz, 0.0, 10.0)
        )

    @property
    def is_rigid(self) -> bool:
        """True when the sensor does not move relative to its segment."""
        return self.wobble is None and self.translation is None

    @classmethod
    def rigid(cls) -> MountModel:
        """Return the rigid mount (no relative motion)."""
        return cls(name="rigid")

    @classmethod
    def foam(cls) -> MountModel:
        """Return an IMU on a foam pad (strapped to a rigid segment).

        Wobble at 10.5 Hz (all axes), damping ratio 0.15, axis weights (1, 0.3, 0.2): 0.9 deg RMS
        about the long axis at a segment rate of 2 rad/s, impacts at 0.2 per second peaking at 2-8 deg,
        1.5 deg RMS drift, pivot 2.5 cm below the sensor. Calibrated on rigid/foam IMU pairs of the
        same segments (docs/simulator.md).
        """
        wobble = WobbleModel(
            frequency_hz=(10.5, 10.5, 10.5),
            damping_ratio=0.15,
            axis_weights=(1.0, 0.3, 0.2),
            inertial_gain=1.0,
            motion_reference_rad_s=2.0,
            motion_rms_deg=0.9,
            impact_peak_deg=8.0,
            drift_rms_deg=1.5,
            pivot_height_m=0.025,
        )
        return cls(name="foam", wobble=wobble, impact_rate_hz=0.2)

    @classmethod
    def skin(cls) -> MountModel:
        """Return an IMU on skin over soft tissue (soft-tissue artefact).

        Rotation at 5 Hz (damping 0.3, weights (1, 0.5, 0.5), inertial gain 0.5): 0.6 deg RMS at a
        segment rate of 2 rad/s, impacts up to 4 deg at 0.1 per second, 1 deg RMS drift, 1 deg per
        rad of flexion about the long axis (0.3 about the others). Translation at 6 Hz (damping 0.3,
        weights (1, 0.7, 0.7), inertial gain 0.3: the tissue is partly bound to the bone): 1.5 mm
        RMS at 2 rad/s, impacts up to 4 mm, 1 mm drift, 2 mm per rad of flexion along the segment
        (0.5 across it).
        """
        wobble = WobbleModel(
            frequency_hz=(5.0, 5.0, 5.0),
            damping_ratio=0.3,
            axis_weights=(1.0, 0.5, 0.5),
            inertial_gain=0.5,
            motion_reference_rad_s=2.0,
            motion_rms_deg=0.6,
            impact_peak_deg=4.0,
            drift_rms_deg=1.0,
            flexion_deg_per_rad=(1.0, 0.3, 0.3),
        )
        translation = TranslationModel(
            frequency_hz=(6.0, 6.0, 6.0),
            damping_ratio=0.3,
            axis_weights=(1.0, 0.7, 0.7),
            inertial_gain=0.3,
            motion_reference_rad_s=2.0,
            motion_rms_mm=1.5,
            impact_peak_mm=4.0,
            drift_rms_mm=1.0,
            flexion_mm_per_rad=(2.0, 0.0, 0.5),
        )
        return cls(name="skin", wobble=wobble, translation=translation, impact_rate_hz=0.1)

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON."""
        return {
            "name": self.name,
            "wobble": None if self.wobble is None else self.wobble.to_dict(),
            "translation": None if self.translation is None else self.translation.to_dict(),
            "impact_rate_hz": self.impact_rate_hz,
        }


#: The named presets: ``"rigid"``, ``"foam"``, ``"skin"``.
MOUNT_PRESETS: Mapping[str, MountModel] = MappingProxyType(
    {"rigid": MountModel.rigid(), "foam": MountModel.foam(), "skin": MountModel.skin()}
)

MountSpec = str | MountModel


def mount_phrase(names: tuple[str, str]) -> str:
    """Words for two mounts by name.

    ``""`` when both are rigid, else ``"the IMUs on skin mounts"`` or ``"IMU 1 on rigid, IMU 2 on skin
    mounts"``.
    """
    if names == ("rigid", "rigid"):
        return ""
    if names[0] == names[1]:
        return f"the IMUs on {names[0]} mounts"
    return f"IMU 1 on {names[0]}, IMU 2 on {names[1]} mounts"


def mount_preset(name: str) -> MountModel:
    """Return the preset ``name`` (one of ``MOUNT_PRESETS``).

    Parameters
    ----------
    name : str
        ``"rigid"`` (no mount motion), ``"foam"`` (a wobbling soft mount) or ``"skin"`` (a
        soft-tissue artefact).

    Returns
    -------
    MountModel
        The preset (shared, frozen).

    Raises
    ------
    OptionsError
        For an unknown name; the message lists the valid ones.
    """
    try:
        return MOUNT_PRESETS[name]
    except (KeyError, TypeError):
        raise OptionsError(f"unknown mount {name!r}; valid presets: {', '.join(MOUNT_PRESETS)}") from None


def _one_mount(value: Any) -> MountModel:
    if isinstance(value, MountModel):
        return value
    if isinstance(value, str):
        return mount_preset(value)
    raise OptionsError(
        "mount must be a preset name (" + ", ".join(MOUNT_PRESETS) + f"), a MountModel or a pair of them; "
        f"got {type(value).__name__}"
    )


def resolve_mounts(mount: MountSpec | tuple[MountSpec, MountSpec]) -> tuple[MountModel, MountModel]:
    """Turn the simulator's ``mount`` argument into one :class:`MountModel` per sensor.

    Parameters
    ----------
    mount : str, MountModel or (str or MountModel, str or MountModel)
        A preset name or a model for both sensors, or one for IMU 1 and one for IMU 2.

    Returns
    -------
    (MountModel, MountModel)
    """
    if isinstance(mount, tuple):
        if len(mount) != 2:
            raise OptionsError(f"mount as a tuple must have two entries (IMU 1, IMU 2); got {len(mount)}")
        return _one_mount(mount[0]), _one_mount(mount[1])
    model = _one_mount(mount)
    return model, model
