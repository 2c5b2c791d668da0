"""Options of the orientation cross-check: the sensor fusion, the heading-offset model and the agreement test.

Split from :mod:`estimation.crosscheck`, which uses them; import them from there.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from estimation.exceptions import OptionsError

#: Nominal accuracy of one VQF orientation, rad (about 1 deg). It scales the heading penalty only.
ORIENTATION_ERROR_RAD = math.radians(1.0)


def _check_number(owner: str, name: str, value: Any, *, low: float = 0.0, strict: bool = True) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value > low if strict else value >= low)
    if not ok:
        bound = f"> {low:g}" if strict else f">= {low:g}"
        raise OptionsError(f"{owner}.{name} must be a finite number {bound}; got {value!r}")
    return float(value)


def _vqf_param_names() -> tuple[str, ...]:
    vqf = _import_vqf()
    return tuple(vqf.VQF(0.01).params)


def _import_vqf():
    try:
        import vqf
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the orientation cross-check needs the 'vqf' package (pip install vqf>=2.1)"
        ) from exc
    return vqf


@dataclasses.dataclass(frozen=True, kw_only=True)
class OrientationOptions:
    """How the sensor-fusion orientations are computed and the heading offset is modelled.

    Parameters
    ----------
    vqf_params : mapping, optional
        Parameters passed to ``vqf.offlineVQF`` (names as in VQF's ``VQFParams``, e.g. ``tauAcc`` in s).
        Empty: VQF's defaults (6D fusion with rest and motion bias estimation on). An unknown name raises.
    heading_knot_s : float, default 5.0
        Spacing of the knots of the piecewise-linear heading offset ``delta(t)`` between the two
        sensors' earth frames, s. Shorter lets it follow faster drift, but also lets it absorb slow
        rotations about a vertical axis.
    heading_rate_change_deg_s2 : float, default 0.1
        Prior scale of how fast the drift rate of the heading offset changes, deg/s^2 (a residual
        gyroscope bias drifts the heading linearly, so only changes of the rate are penalised): the
        penalty on the second difference of ``delta`` at the knots is
        ``(delta_k+1 - 2 delta_k + delta_k-1) / (rate change * spacing^2)``, in units of the nominal
        orientation error (1 deg). It matters only where the data do not determine the offset
        (axis near vertical).
    fit_rate_hz : float, default 25.0
        The orientations are thinned to at most this rate for the fits, Hz (VQF itself runs on every
        sample). Long trials are thinned further, to at most ``MAX_FIT_SAMPLES`` (4000) samples, and
        the heading offset gets at most ``MAX_HEADING_KNOTS`` (40) knots (a wider spacing than
        ``heading_knot_s`` beyond about 3 min), which bounds time and memory (10 min: about 2 s).
    """

    vqf_params: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    heading_knot_s: float = 5.0
    heading_rate_change_deg_s2: float = 0.1
    fit_rate_hz: float = 25.0

    def __post_init__(self) -> None:
        owner = "OrientationOptions"
        for name in ("heading_knot_s", "heading_rate_change_deg_s2", "fit_rate_hz"):
            object.__setattr__(self, name, _check_number(owner, name, getattr(self, name)))
        if not isinstance(self.vqf_params, Mapping):
            raise OptionsError(
                f"{owner}.vqf_params must be a mapping of VQF parameter names to values; "
                f"got {type(self.vqf_params).__name__}"
            )
        known = _vqf_param_names()
        for key in self.vqf_params:
            if key not in known:
                close = difflib.get_close_matches(str(key), known, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise OptionsError(f"{owner}.vqf_params: VQF has no parameter {key!r}{hint}")
        object.__setattr__(self, "vqf_params", MappingProxyType(dict(self.vqf_params)))

    @property
    def heading_penalty(self) -> float:
        """Square root of the weight of each second difference of the heading offset in the fit, 1/rad."""
        step_rad = math.radians(self.heading_rate_change_deg_s2) * self.heading_knot_s**2
        return ORIENTATION_ERROR_RAD / step_rad


@dataclasses.dataclass(frozen=True, kw_only=True)
class CrossCheckOptions:
    """Settings of :func:`orientation_crosscheck`.

    Parameters
    ----------
    orientation : OrientationOptions
        Sensor fusion and heading-offset model.
    k_sigma : float, default 3.0
        The estimates agree when each axis' angle is at most ``k_sigma`` combined standard deviations.
    systematic_std_deg : float, default 0.5
        Standard deviation added in quadrature to the jackknife spread of the cross-check, degrees:
        errors of the sensor fusion that are common to all blocks (filter lag of the inclination during
        motion, accelerometer biases) do not show in the spread. 0.5 deg is the inclination error of
        an accelerometer bias of about 0.09 m/s^2 (``NoiseModel.acc_bias_m_s2`` is 0.1 m/s^2).
    max_blocks : int, default 10
        Most blocks of the jackknife.
    min_block_s : float, default 5.0
        Shortest block, s (fewer blocks in short trials, but never fewer than 4).
    max_std_deg : float, default 10.0
        A cross-check less certain than this (either axis, degrees) is reported as not available.
    min_joint_angle_range_deg : float, default 10.0
        Least range of the fitted joint angle (2.5 to 97.5 percentile), degrees: with less bending
        every axis fits (docs/theory.md, R1) and the cross-check is not available.
    pairing_ratio : float, default 3.0
        The sign pairing counts as resolved when the other pairing ``(j1, -j2)``, refitted, leaves a
        residual RMS at least ``pairing_ratio`` times the chosen one's ...
    pairing_min_deg : float, default 1.0
        ... and at least this many degrees more.
    """

    orientation: OrientationOptions = dataclasses.field(default_factory=OrientationOptions)
    k_sigma: float = 3.0
    systematic_std_deg: float = 0.5
    max_blocks: int = 10
    min_block_s: float = 5.0
    max_std_deg: float = 10.0
    min_joint_angle_range_deg: float = 10.0
    pairing_ratio: float = 3.0
    pairing_min_deg: float = 1.0

    def __post_init__(self) -> None:
        owner = "CrossCheckOptions"
        if not isinstance(self.orientation, OrientationOptions):
            raise OptionsError(
                f"{owner}.orientation must be an OrientationOptions; got {type(self.orientation).__name__}"
            )
        for name in ("k_sigma", "min_block_s", "max_std_deg", "min_joint_angle_range_deg"):
            object.__setattr__(self, name, _check_number(owner, name, getattr(self, name)))
        object.__setattr__(
            self,
            "systematic_std_deg",
            _check_number(owner, "systematic_std_deg", self.systematic_std_deg, strict=False),
        )
        object.__setattr__(
            self,
            "pairing_ratio",
            _check_number(owner, "pairing_ratio", self.pairing_ratio, low=1.0, strict=False),
        )
        object.__setattr__(
            self,
            "pairing_min_deg",
            _check_number(owner, "pairing_min_deg", self.pairing_min_deg, strict=False),
        )
        blocks = self.max_blocks
        if isinstance(blocks, bool) or not isinstance(blocks, int) or blocks < 4:
            raise OptionsError(f"{owner}.max_blocks must be an integer >= 4; got {blocks!r}")
