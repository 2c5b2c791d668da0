"""An independent second estimate of the hinge axes from 6D sensor-fusion orientations.

The constraint-based estimator (:mod:`estimation.problem`) uses the gyroscope constraint
``|w1 x j1| = |w2 x j2|`` and the accelerometer constraint ``j1'a1 = j2'a2`` sample by sample. This
module checks its answer with different information: the orientation of each IMU estimated by the VQF
filter (D. Laidig and T. Seel, Information Fusion 91, 2023) from its own gyroscope and accelerometer,
and a hinge fitted to the *relative orientation* of the two sensors.

The model (see ``docs/crosscheck.md``)
--------------------------------------
VQF returns, for each IMU, the rotation ``R_i(t)`` from sensor frame S_i to an "earth" frame E_i whose
z axis points up. Without a magnetometer the heading of E_i is arbitrary and drifts slowly and
independently for the two sensors, so ``E_1`` and ``E_2`` differ by a rotation ``Rz(delta(t))`` about
the vertical. For a hinge, the axis seen in the earth frame is the same line from both segments:

``R1(t) j1 = Rz(delta(t)) R2(t) j2`` at every t,

so the cross-check minimises ``sum_t |R1 j1 - Rz(delta) R2 j2|^2`` over the unit axes and a slowly
varying heading offset ``delta(t)`` (piecewise linear, knots every ``heading_knot_s``, a weak penalty on
changes of its drift rate). The vertical component of the equation is an inclination constraint
with the filtered gravity direction (valid at any speed); the horizontal part demands that the axis
keep its heading relative to both sensors, which a wrong axis cannot do while the joint bends faster
than ``delta(t)`` may drift. The fitted pair has matched signs (``j1' R12 j2 = +1``).
"""

from __future__ import annotations

import dataclasses
import difflib
import logging
import math
import time
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from estimation.crosscheck_result import CrossCheck, _message, _unavailable
from estimation.exceptions import HingeAxisError, OptionsError
from estimation.geometry import axis_angle_deg, normalize, quat_to_matrix, tangent_basis
from estimation.preprocessing import estimate_gyro_bias
from estimation.trial import Trial

logger = logging.getLogger(__name__)

#: Nominal accuracy of one VQF orientation, rad (about 1 deg). It scales the heading penalty only.
ORIENTATION_ERROR_RAD = math.radians(1.0)

#: Most samples in a fit (long trials are thinned further than ``fit_rate_hz``): bounds memory and time.
MAX_FIT_SAMPLES = 4000

#: Most knots of the heading offset (long trials get a wider knot spacing than ``heading_knot_s``).
MAX_HEADING_KNOTS = 40

#: Grid of constant heading offsets scanned for the start values.
_N_HEADING_GRID = 72

#: Start values kept from the heading scan (local maxima of the top singular value).
_N_STARTS = 3

_EZ = np.array([0.0, 0.0, 1.0])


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
        every axis fits (THEORY R1) and the cross-check is not available.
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


# --------------------------------------------------------------------------------------------------
# Orientations and the heading-offset model
# --------------------------------------------------------------------------------------------------


def _check_axis(name: str, value: Any) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise HingeAxisError(f"{name} must be 3 finite numbers; got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or float(np.linalg.norm(arr)) == 0.0:
        raise HingeAxisError(f"{name} must be a non-zero vector of 3 finite numbers; got {value!r}")
    return arr / np.linalg.norm(arr)


def _check_bias(name: str, value: Any) -> np.ndarray | None:
    if value is None:
        return None
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise HingeAxisError(f"{name} must be None or 3 finite numbers in rad/s; got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise HingeAxisError(f"{name} must be None or 3 finite numbers in rad/s; got {value!r}")
    return arr


def _check_std(name: str, value: Any) -> float | None:
    if value is None:
        return None
    ok = isinstance(value, (int, float, np.floating)) and not isinstance(value, bool)
    if not ok or not math.isfinite(float(value)) or float(value) < 0.0:
        raise HingeAxisError(f"{name} must be None or a finite number >= 0 (degrees); got {value!r}")
    return float(value)


def _check_trial(trial: Any) -> Trial:
    if not isinstance(trial, Trial):
        raise HingeAxisError(f"trial must be an estimation.Trial; got {type(trial).__name__}")
    return trial


def _check_orientation_options(options: Any) -> OrientationOptions:
    if options is None:
        return OrientationOptions()
    if not isinstance(options, OrientationOptions):
        raise HingeAxisError(f"options must be an OrientationOptions; got {type(options).__name__}")
    return options


def resolve_gyro_biases(
    trial: Trial, gyr1_bias_rad_s: Any, gyr2_bias_rad_s: Any
) -> tuple[np.ndarray | None, np.ndarray | None, str]:
    """The gyroscope biases to remove before the fusion, rad/s, and where they come from.

    Given biases are used as they are (``"given"``); when both are omitted they are estimated from the
    rest phases like the estimator does (``"rest"``, :func:`estimation.preprocessing.estimate_gyro_bias`);
    without enough rest none are removed (``"none"``) and VQF's own bias estimation has to cope.

    Raises
    ------
    HingeAxisError
        A bias that is not None or 3 finite numbers, or only one of the two given.
    """
    bias1 = _check_bias("gyr1_bias_rad_s", gyr1_bias_rad_s)
    bias2 = _check_bias("gyr2_bias_rad_s", gyr2_bias_rad_s)
    if (bias1 is None) != (bias2 is None):
        raise HingeAxisError("give both gyr1_bias_rad_s and gyr2_bias_rad_s, or neither")
    if bias1 is not None:
        return bias1, bias2, "given"
    rest1, rest2, _ = estimate_gyro_bias(trial)
    if rest1 is None:
        return None, None, "none"
    return rest1, rest2, "rest"


@dataclasses.dataclass(frozen=True, eq=False)
class SensorOrientations:
    """6D orientations of both IMUs from VQF (rotation sensor frame -> that sensor's earth frame).

    Attributes
    ----------
    rot1, rot2 : ndarray, shape (N, 3, 3)
        ``R_i(t)`` maps S_i coordinates to E_i coordinates; E_i is z-up with an arbitrary, drifting heading.
    gyr1, gyr2 : ndarray, shape (N, 3)
        The rates given to VQF (given biases removed), rad/s.
    vqf_bias1_rad_s, vqf_bias2_rad_s : ndarray, shape (3,)
        Median of VQF's own gyroscope-bias estimate over the trial (on top of any removed bias), rad/s.
    time_s : ndarray, shape (N,)
        Time stamps, s.
    """

    rot1: np.ndarray
    rot2: np.ndarray
    gyr1: np.ndarray
    gyr2: np.ndarray
    vqf_bias1_rad_s: np.ndarray
    vqf_bias2_rad_s: np.ndarray
    time_s: np.ndarray


def sensor_orientations(
    trial: Trial,
    *,
    gyr1_bias_rad_s: np.ndarray | None = None,
    gyr2_bias_rad_s: np.ndarray | None = None,
    options: OrientationOptions | None = None,
) -> SensorOrientations:
    """Run VQF (6D: gyroscope and accelerometer, no magnetometer) on both IMUs.

    Parameters
    ----------
    trial : Trial
    gyr1_bias_rad_s, gyr2_bias_rad_s : array_like, shape (3,), optional
        Gyroscope biases subtracted before the fusion, rad/s (VQF's own bias estimation stays on).
    options : OrientationOptions, optional

    Returns
    -------
    SensorOrientations
    """
    trial = _check_trial(trial)
    options = _check_orientation_options(options)
    bias1 = _check_bias("gyr1_bias_rad_s", gyr1_bias_rad_s)
    bias2 = _check_bias("gyr2_bias_rad_s", gyr2_bias_rad_s)
    vqf = _import_vqf()
    period_s = 1.0 / trial.sampling_rate_hz
    rots, rates, biases = [], [], []
    for gyr, acc, bias in ((trial.gyr1, trial.acc1, bias1), (trial.gyr2, trial.acc2, bias2)):
        rate = np.array(gyr, dtype=np.float64) - (0.0 if bias is None else bias)
        out = vqf.offlineVQF(
            np.ascontiguousarray(rate),
            np.ascontiguousarray(acc, dtype=np.float64),
            None,
            period_s,
            dict(options.vqf_params),
        )
        rots.append(quat_to_matrix(out["quat6D"]))
        rates.append(rate)
        biases.append(np.median(out["bias"], axis=0))
    return SensorOrientations(
        rot1=rots[0],
        rot2=rots[1],
        gyr1=rates[0],
        gyr2=rates[1],
        vqf_bias1_rad_s=biases[0],
        vqf_bias2_rad_s=biases[1],
        time_s=np.asarray(trial.time_s),
    )


class _HeadingModel:
    """Piecewise-linear heading offset ``delta(t)`` with knots every ``knot_s`` seconds."""

    def __init__(self, time_s: np.ndarray, knot_s: float) -> None:
        self.t0 = float(time_s[0])
        span = float(time_s[-1]) - self.t0
        n_knots = min(MAX_HEADING_KNOTS, max(2, int(math.ceil(span / knot_s)) + 1))
        self.knots = np.linspace(0.0, max(span, 1e-9), n_knots)

    @property
    def n_knots(self) -> int:
        return int(self.knots.size)

    def basis(self, time_s: np.ndarray) -> np.ndarray:
        """Hat functions at the given times, shape (n, n_knots); rows sum to one."""
        t = np.clip(np.asarray(time_s, dtype=np.float64) - self.t0, self.knots[0], self.knots[-1])
        h = self.knots[1] - self.knots[0]
        return np.maximum(0.0, 1.0 - np.abs(t[:, None] - self.knots[None, :]) / h)

    def evaluate(self, time_s: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """``delta(t)`` at the given times from its knot values, rad (no dense basis: any length)."""
        return np.interp(np.asarray(time_s, dtype=np.float64) - self.t0, self.knots, delta)


def _rotate_z(u: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    """Rotate each row of ``u`` (n, 3) about z by its angle (n,)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.column_stack([c * u[:, 0] - s * u[:, 1], s * u[:, 0] + c * u[:, 1], u[:, 2]])


@dataclasses.dataclass(frozen=True)
class _HingeFit:
    j1: np.ndarray
    j2: np.ndarray
    delta: np.ndarray
    cost: float  # sum of squared sample residuals (penalty excluded)
    rms_rad: float
    nfev: int


def _misalignment(rot1, rot2, basis, j1, j2, delta) -> np.ndarray:
    return rot1 @ j1 - _rotate_z(rot2 @ j2, basis @ delta)


def _fit(
    rot1: np.ndarray,
    rot2: np.ndarray,
    basis: np.ndarray,
    j1: np.ndarray,
    j2: np.ndarray,
    delta: np.ndarray,
    penalty: float,
    *,
    fit_axes: bool = True,
    max_nfev: int | None = None,
) -> _HingeFit:
    """Levenberg-Marquardt on ``R1 j1 - Rz(delta) R2 j2`` (axes in tangent coordinates at the start)."""
    n, n_knots = basis.shape
    t1, t2 = tangent_basis(j1), tangent_basis(j2)
    offset = 4 if fit_axes else 0
    diff = penalty * np.diff(np.eye(n_knots), n=2, axis=0)  # (n_knots - 2, n_knots); empty for 2 knots
    pen = np.zeros((diff.shape[0], offset + n_knots))
    pen[:, offset:] = diff

    def unpack(x):
        if fit_axes:
            return j1 + t1 @ x[0:2], j2 + t2 @ x[2:4], x[4:]
        return j1, j2, x

    def fun(x):
        v1, v2, d = unpack(x)
        r = _misalignment(rot1, rot2, basis, normalize(v1), normalize(v2), d).ravel()
        return np.concatenate([r, diff @ d])

    def jac(x):
        v1, v2, d = unpack(x)
        k1, k2 = normalize(v1), normalize(v2)
        angle = basis @ d
        u2 = _rotate_z(rot2 @ k2, angle)
        blocks = []
        if fit_axes:
            n1 = (np.eye(3) - np.outer(k1, k1)) @ t1 / np.linalg.norm(v1)
            n2 = (np.eye(3) - np.outer(k2, k2)) @ t2 / np.linalg.norm(v2)
            blocks.append(rot1 @ n1)
            r2n2 = rot2 @ n2
            blocks.append(-np.stack([_rotate_z(r2n2[:, :, i], angle) for i in range(2)], axis=2))
        ez_cross_u2 = np.column_stack([-u2[:, 1], u2[:, 0], np.zeros(n)])
        blocks.append(-ez_cross_u2[:, :, None] * basis[:, None, :])
        jmat = np.concatenate(blocks, axis=2).reshape(3 * n, -1)
        return np.vstack([jmat, pen])

    x0 = np.concatenate([np.zeros(4), delta]) if fit_axes else np.array(delta, dtype=np.float64)
    kwargs = {} if max_nfev is None else {"max_nfev": max_nfev}
    res = least_squares(fun, x0, jac=jac, method="lm", **kwargs)
    v1, v2, d = unpack(res.x)
    k1, k2 = normalize(v1), normalize(v2)
    r = _misalignment(rot1, rot2, basis, k1, k2, d)
    cost = float(np.einsum("ij,ij->", r, r))
    return _HingeFit(
        j1=k1, j2=k2, delta=np.array(d), cost=cost, rms_rad=math.sqrt(cost / n), nfev=int(res.nfev)
    )


def _heading_scan(rot1: np.ndarray, rot2: np.ndarray) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """Start values: for a constant heading offset d, ``sum_t R1' Rz(d) R2`` has top singular vectors j1, j2.

    ``j1' R1' Rz(d) R2 j2 <= 1`` with equality for the hinge at every sample, so the top singular value
    of the summed relative orientation is largest near the true offset (and equals N for a hinge).
    """
    proj = np.eye(3) - np.outer(_EZ, _EZ)
    cross = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    a0 = np.einsum("nji,j,k,nkl->il", rot1, _EZ, _EZ, rot2)
    a1 = np.einsum("nji,jk,nkl->il", rot1, proj, rot2)
    a2 = np.einsum("nji,jk,nkl->il", rot1, cross, rot2)
    grid = np.linspace(0.0, 2.0 * np.pi, _N_HEADING_GRID, endpoint=False)
    top = np.empty(grid.size)
    vectors = []
    for i, d in enumerate(grid):
        u, s, vt = np.linalg.svd(a0 + np.cos(d) * a1 + np.sin(d) * a2)
        top[i] = s[0]
        vectors.append((u[:, 0], vt[0]))
    peaks = [i for i in range(grid.size) if top[i] >= top[i - 1] and top[i] >= top[(i + 1) % grid.size]]
    peaks = sorted(peaks, key=lambda i: -top[i])[:_N_STARTS]
    return [(float(grid[i]), vectors[i][0], vectors[i][1]) for i in peaks]


def _global_fit(rot1, rot2, basis, penalty) -> _HingeFit:
    best = None
    for d0, j1, j2 in _heading_scan(rot1, rot2):
        fit = _fit(rot1, rot2, basis, j1, j2, np.full(basis.shape[1], d0), penalty, max_nfev=400)
        if best is None or fit.cost < best.cost:
            best = fit
    return best


@dataclasses.dataclass(frozen=True, eq=False)
class OrientationHinge:
    """The hinge that best explains the relative orientation of two IMUs (no initial guess).

    Attributes
    ----------
    j1, j2 : ndarray, shape (3,)
        Fitted unit axes in the frames of IMU 1 and IMU 2, matched signs (``j1' R12 j2 ~ +1``); global
        sign arbitrary.
    heading_rad : ndarray, shape (N,)
        Fitted heading offset ``delta(t)`` between the two earth frames at every sample, rad:
        ``R1 j1 = Rz(delta) R2 j2`` for the hinge.
    residual_rms_deg : float
        RMS angle between ``R1 j1`` and ``Rz(delta) R2 j2``, degrees.
    joint_angle_range_deg : float
        2.5 to 97.5 percentile range of the joint angle about the fitted axis, degrees.
    n_samples_used : int
        Samples in the fit (after thinning).
    """

    j1: np.ndarray
    j2: np.ndarray
    heading_rad: np.ndarray
    residual_rms_deg: float
    joint_angle_range_deg: float
    n_samples_used: int
    _lsq: _HingeFit = dataclasses.field(repr=False)
    _thin: np.ndarray = dataclasses.field(repr=False)
    _basis: np.ndarray = dataclasses.field(repr=False)

    def relative_rotation(self, orientations: SensorOrientations) -> np.ndarray:
        """``R21(t) = R2' Rz(-delta) R1``: maps IMU-1 coordinates to IMU-2 coordinates, shape (N, 3, 3)."""
        c, s = np.cos(self.heading_rad), np.sin(self.heading_rad)
        rz_t = np.zeros((c.size, 3, 3))
        rz_t[:, 0, 0], rz_t[:, 0, 1], rz_t[:, 1, 0], rz_t[:, 1, 1], rz_t[:, 2, 2] = c, s, -s, c, 1.0
        return np.einsum("nji,njk,nkl->nil", orientations.rot2, rz_t, orientations.rot1)

    def alignment_rms_deg(self, orientations: SensorOrientations, j1: np.ndarray, j2: np.ndarray) -> float:
        """RMS angle between ``R1 j1`` and ``Rz(delta) R2 j2`` for any axes (this fit's heading), deg."""
        chord = orientations.rot1 @ j1 - _rotate_z(orientations.rot2 @ j2, self.heading_rad)
        return _angle_of_misalignment(math.sqrt(float(np.mean(np.einsum("ij,ij->i", chord, chord)))))


def fit_orientation_hinge(
    orientations: SensorOrientations, options: OrientationOptions | None = None
) -> OrientationHinge:
    """Fit one hinge to the relative orientation of two IMUs, allowing a slowly drifting heading offset.

    Minimises ``sum_t |R1 j1 - Rz(delta(t)) R2 j2|^2`` over unit ``j1, j2`` and the piecewise-linear
    ``delta`` (knots every ``heading_knot_s``, a weak penalty on changes of its rate) on samples thinned to
    ``fit_rate_hz``. Start values: for each of 72 constant offsets, the top singular vectors of
    ``sum_t R1' Rz(d) R2``; the best local maxima are polished by Levenberg-Marquardt.

    Parameters
    ----------
    orientations : SensorOrientations
        From :func:`sensor_orientations`.
    options : OrientationOptions, optional

    Returns
    -------
    OrientationHinge
    """
    if not isinstance(orientations, SensorOrientations):
        raise HingeAxisError(
            f"orientations must be a SensorOrientations (from sensor_orientations); got "
            f"{type(orientations).__name__}"
        )
    options = _check_orientation_options(options)
    thin = _thin_indices(orientations.time_s, options.fit_rate_hz)
    rot1, rot2 = orientations.rot1[thin], orientations.rot2[thin]
    model = _HeadingModel(orientations.time_s, options.heading_knot_s)
    basis = model.basis(orientations.time_s[thin])
    fit = _global_fit(rot1, rot2, basis, options.heading_penalty)
    angle = _joint_angle_rad(rot1, rot2, basis, fit)
    angle_range = math.degrees(float(np.percentile(angle, 97.5) - np.percentile(angle, 2.5)))
    return OrientationHinge(
        j1=fit.j1,
        j2=fit.j2,
        heading_rad=model.evaluate(orientations.time_s, fit.delta),
        residual_rms_deg=_angle_of_misalignment(fit.rms_rad),
        joint_angle_range_deg=angle_range,
        n_samples_used=int(thin.size),
        _lsq=fit,
        _thin=thin,
        _basis=basis,
    )


def _thin_indices(time_s: np.ndarray, rate_hz: float) -> np.ndarray:
    """Every k-th sample: at most ``rate_hz`` and at most ``MAX_FIT_SAMPLES`` samples."""
    n = time_s.size
    sampling = (n - 1) / max(float(time_s[-1] - time_s[0]), 1e-12)
    step = max(1, int(round(sampling / rate_hz)), int(math.ceil(n / MAX_FIT_SAMPLES)))
    return np.arange(0, n, step)


def _joint_angle_rad(rot1, rot2, basis, fit: _HingeFit) -> np.ndarray:
    """Joint angle about the fitted axis (arbitrary zero), unwrapped, rad."""
    angle = basis @ fit.delta
    p2 = tangent_basis(fit.j2)[:, 0]
    t1 = tangent_basis(fit.j1)
    v = np.einsum("nji,nj->ni", rot1, _rotate_z(rot2 @ p2, angle))
    return np.unwrap(np.arctan2(v @ t1[:, 1], v @ t1[:, 0]))


# --------------------------------------------------------------------------------------------------
def _jackknife(
    rot1, rot2, basis, fit: _HingeFit, penalty: float, n_blocks: int
) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray]:
    """Block jackknife of the orientation hinge.

    Returns each axis' standard deviation (degrees, root of the 2 x 2 trace), the block edges (indices
    into the thinned samples) and the leave-one-block-out axes (rows, the fit's signs).
    """
    n = rot1.shape[0]
    edges = np.linspace(0, n, n_blocks + 1).astype(int)
    t1, t2 = tangent_basis(fit.j1), tangent_basis(fit.j2)
    devs = np.empty((n_blocks, 4))
    sub1, sub2 = np.empty((n_blocks, 3)), np.empty((n_blocks, 3))
    for k in range(n_blocks):
        keep = np.ones(n, dtype=bool)
        keep[edges[k] : edges[k + 1]] = False
        sub = _fit(rot1[keep], rot2[keep], basis[keep], fit.j1, fit.j2, fit.delta, penalty, max_nfev=200)
        sub1[k], sub2[k] = sub.j1, sub.j2
        devs[k, :2] = t1.T @ sub.j1
        devs[k, 2:] = t2.T @ sub.j2
    centred = devs - devs.mean(axis=0)
    cov = (n_blocks - 1) / n_blocks * centred.T @ centred
    return (
        math.degrees(math.sqrt(max(np.trace(cov[:2, :2]), 0.0))),
        math.degrees(math.sqrt(max(np.trace(cov[2:, 2:]), 0.0))),
        edges,
        sub1,
        sub2,
    )


def _angle_of_misalignment(rms_chord: float) -> float:
    """Angle in degrees of a chord ``|u - v|`` between unit vectors."""
    return math.degrees(2.0 * math.asin(min(1.0, rms_chord / 2.0)))


def orientation_crosscheck(
    trial: Trial,
    j1: np.ndarray,
    j2: np.ndarray,
    *,
    j1_std_deg: float | None = None,
    j2_std_deg: float | None = None,
    gyr1_bias_rad_s: np.ndarray | None = None,
    gyr2_bias_rad_s: np.ndarray | None = None,
    options: CrossCheckOptions | None = None,
) -> CrossCheck:
    """Check a hinge-axis estimate against a hinge fitted to the VQF relative orientation.

    Each IMU's orientation is estimated by VQF from its own gyroscope and accelerometer (6D, no
    magnetometer, the given biases removed first, VQF's bias estimation on). A hinge is fitted to the
    relative orientation allowing a slowly drifting heading offset between the two sensors' earth
    frames (module docstring, ``docs/crosscheck.md``); the fit has no initial guess and does not use
    the estimate. Its uncertainty comes from a block jackknife over contiguous pieces of the trial.

    Parameters
    ----------
    trial : Trial
    j1, j2 : array_like, shape (3,)
        The estimate to check: axes in the frames of IMU 1 and IMU 2, same physical direction.
    j1_std_deg, j2_std_deg : float, optional
        The estimate's standard deviation of each axis' angle error, degrees (e.g. the Cramer-Rao
        values of :class:`estimation.AxisEstimate`); None counts as 0.
    gyr1_bias_rad_s, gyr2_bias_rad_s : array_like, shape (3,), optional
        Gyroscope biases to subtract before the sensor fusion, rad/s.
    options : CrossCheckOptions, optional

    Returns
    -------
    CrossCheck
        ``available=False`` with a reason when the joint hardly bent or the fit leaves the axes
        undetermined.

    Raises
    ------
    HingeAxisError
        A non-Trial argument, an axis that is not 3 finite numbers (or zero), a negative std, a
        bias that is not None or 3 finite numbers.

    Examples
    --------
    >>> from design.simulator import simulate_named            # doctest: +SKIP
    >>> sim = simulate_named("random_3d", seed=0)                # doctest: +SKIP
    >>> check = orientation_crosscheck(sim.trial, sim.truth.j1, sim.truth.j2)  # doctest: +SKIP
    >>> check.agrees                                             # doctest: +SKIP
    True
    """
    start = time.perf_counter()
    trial = _check_trial(trial)
    options = CrossCheckOptions() if options is None else options
    if not isinstance(options, CrossCheckOptions):
        raise HingeAxisError(f"options must be a CrossCheckOptions; got {type(options).__name__}")
    je1, je2 = _check_axis("j1", j1), _check_axis("j2", j2)
    std_e1, std_e2 = _check_std("j1_std_deg", j1_std_deg), _check_std("j2_std_deg", j2_std_deg)
    orient = options.orientation
    bias1, bias2, bias_source = resolve_gyro_biases(trial, gyr1_bias_rad_s, gyr2_bias_rad_s)
    orientations = sensor_orientations(trial, gyr1_bias_rad_s=bias1, gyr2_bias_rad_s=bias2, options=orient)
    n_used = int(_thin_indices(orientations.time_s, orient.fit_rate_hz).size)
    n_blocks = int(min(options.max_blocks, max(4, math.floor(trial.duration_s / options.min_block_s))))
    if n_used < 10 * n_blocks:
        return _unavailable(
            f"too few samples for the fit ({n_used} after thinning to {orient.fit_rate_hz:g} Hz; "
            f"{10 * n_blocks} needed)",
            options.k_sigma,
            n_used,
            start,
            bias_source=bias_source,
        )
    hinge = fit_orientation_hinge(orientations, orient)
    fit, basis, penalty = hinge._lsq, hinge._basis, orient.heading_penalty
    rot1, rot2 = orientations.rot1[hinge._thin], orientations.rot2[hinge._thin]
    residual_deg = hinge.residual_rms_deg
    angle_range = hinge.joint_angle_range_deg
    drift_deg = math.degrees(float(hinge.heading_rad.max() - hinge.heading_rad.min()))
    known = {
        "bias_source": bias_source,
        "residual_rms_deg": residual_deg,
        "joint_angle_range_deg": angle_range,
        "heading_drift_deg": drift_deg,
    }
    if angle_range < options.min_joint_angle_range_deg:
        return _unavailable(
            f"the joint bent by only {angle_range:.1f} deg (2.5-97.5 percentile range of the fitted joint "
            f"angle; at least {options.min_joint_angle_range_deg:g} deg needed): every axis fits a joint "
            "that does not bend (THEORY R1)",
            options.k_sigma,
            n_used,
            start,
            **known,
        )

    # The other sign pairing (j1, -j2): heading first (exact for a horizontal axis), then all.
    alt = _fit(rot1, rot2, basis, fit.j1, -fit.j2, fit.delta + np.pi, penalty, fit_axes=False, max_nfev=200)
    alt = _fit(rot1, rot2, basis, alt.j1, alt.j2, alt.delta, penalty, max_nfev=200)
    alt_deg = _angle_of_misalignment(alt.rms_rad)
    pairing_resolved = alt_deg >= options.pairing_ratio * residual_deg and (
        alt_deg - residual_deg >= options.pairing_min_deg
    )
    known["other_pairing_rms_deg"] = alt_deg
    known["pairing_resolved"] = bool(pairing_resolved)
    known["n_blocks"] = n_blocks

    jk1, jk2, edges, sub1, sub2 = _jackknife(rot1, rot2, basis, fit, penalty, n_blocks)
    thin_time = orientations.time_s[hinge._thin]
    known["block_edges_s"] = np.append(thin_time[edges[:-1]], orientations.time_s[-1])
    std1 = math.hypot(jk1, options.systematic_std_deg)
    std2 = math.hypot(jk2, options.systematic_std_deg)
    if not (math.isfinite(std1) and math.isfinite(std2)) or max(std1, std2) > options.max_std_deg:
        return _unavailable(
            f"the relative orientation does not determine the axes (jackknife std {std1:.2g} deg for j1, "
            f"{std2:.2g} deg for j2; at most {options.max_std_deg:g} deg accepted)",
            options.k_sigma,
            n_used,
            start,
            **known,
        )

    # Match the estimate's global sign; an unresolved pairing follows the estimate too.
    c1, c2 = fit.j1.copy(), fit.j2.copy()
    if float(c1 @ je1) < 0.0:
        c1, c2 = -c1, -c2
    same_pairing = float(c2 @ je2) >= 0.0
    pairing_agrees: bool | None = bool(same_pairing) if pairing_resolved else None
    if not pairing_resolved and not same_pairing:
        c2 = -c2
    known["jackknife_j1"] = sub1 * (1.0 if float(c1 @ fit.j1) >= 0.0 else -1.0)
    known["jackknife_j2"] = sub2 * (1.0 if float(c2 @ fit.j2) >= 0.0 else -1.0)
    angle1, angle2 = axis_angle_deg(c1, je1), axis_angle_deg(c2, je2)
    comb1 = math.hypot(std1, std_e1 or 0.0)
    comb2 = math.hypot(std2, std_e2 or 0.0)
    within = angle1 <= options.k_sigma * comb1 and angle2 <= options.k_sigma * comb2
    agrees = bool(within and pairing_agrees is not False)
    message = _message(agrees, within, pairing_agrees, (angle1, angle2), (comb1, comb2), options.k_sigma)
    logger.info("orientation cross-check: %s", message)
    return CrossCheck(
        available=True,
        reason="",
        message=message,
        agrees=agrees,
        j1=c1,
        j2=c2,
        j1_angle_deg=angle1,
        j2_angle_deg=angle2,
        j1_std_deg=std1,
        j2_std_deg=std2,
        j1_combined_std_deg=comb1,
        j2_combined_std_deg=comb2,
        k_sigma=options.k_sigma,
        pairing_agrees=pairing_agrees,
        n_samples_used=n_used,
        wall_time_s=time.perf_counter() - start,
        **known,
    )
