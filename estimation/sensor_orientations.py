"""The 6D sensor-fusion orientations of both IMUs (VQF) and the gyroscope biases removed before it.

Split from :mod:`estimation.crosscheck`, which uses them; import them from there. The orientations are
kept as VQF's quaternions, (N, 4) per IMU (32 MB at 10^6 samples); rotation matrices are built for the
samples a computation needs (:meth:`SensorOrientations.rotations`) or a block of samples at a time
(:meth:`SensorOrientations.rotation_chunks`), never for the whole trial unless asked for
(:attr:`SensorOrientations.rot1`).
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import logging
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from estimation.crosscheck_options import OrientationOptions, _import_vqf
from estimation.exceptions import HingeAxisError
from estimation.geometry import quat_to_matrix
from estimation.orientation_input import bias_clipped, glitches, unpaired, widened_bias_prior
from estimation.preprocessing import estimate_gyro_bias
from estimation.time_offset import FRACTIONAL_SHIFT_KEY
from estimation.trial import Trial

logger = logging.getLogger(__name__)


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


#: Samples per block of :meth:`SensorOrientations.rotation_chunks` (the two blocks of rotation matrices
#: take 9.4 MB). A power of two: the blocks start at multiples of any SIMD width, so element-wise NumPy
#: functions (``cos``, ``sin``) give the numbers of the whole array, bit for bit.
CHUNK_SAMPLES = 2**16


@dataclasses.dataclass(frozen=True, eq=False)
class SensorOrientations:
    """6D orientations of both IMUs from VQF (rotation sensor frame -> that sensor's earth frame).

    Attributes
    ----------
    quat1, quat2 : ndarray, shape (N, 4)
        ``R_i(t)`` as scalar-first quaternions ``[w, x, y, z]`` as VQF returns them (unit up to
        rounding; :func:`estimation.geometry.quat_to_matrix` normalises). ``R_i`` maps S_i coordinates
        to E_i coordinates; E_i is z-up with an arbitrary, drifting heading.
    gyr1, gyr2 : ndarray, shape (N, 3)
        The rates given to VQF (given biases removed, glitches only this IMU shows replaced:
        :mod:`estimation.orientation_input`), rad/s.
    vqf_bias1_rad_s, vqf_bias2_rad_s : ndarray, shape (3,)
        Median of VQF's own gyroscope-bias estimate over the trial (on top of any removed bias), rad/s.
    time_s : ndarray, shape (N,)
        Time stamps, s.

    Notes
    -----
    The rotation matrices are not stored: :attr:`rot1` and :attr:`rot2` build all N of them on every
    access (72 MB each at 10^6 samples); :meth:`rotations` builds those of some samples and
    :meth:`rotation_chunks` a block at a time.
    """

    quat1: np.ndarray
    quat2: np.ndarray
    gyr1: np.ndarray
    gyr2: np.ndarray
    vqf_bias1_rad_s: np.ndarray
    vqf_bias2_rad_s: np.ndarray
    time_s: np.ndarray
    _fits: dict = dataclasses.field(default_factory=dict, repr=False)

    @property
    def rot1(self) -> np.ndarray:
        """``R_1(t)``, read-only, shape (N, 3, 3), built from :attr:`quat1` on each access (costly)."""
        return _read_only(quat_to_matrix(self.quat1))

    @property
    def rot2(self) -> np.ndarray:
        """``R_2(t)``, read-only, shape (N, 3, 3), built from :attr:`quat2` on each access (costly)."""
        return _read_only(quat_to_matrix(self.quat2))

    def rotations(self, index: Any) -> tuple[np.ndarray, np.ndarray]:
        """``R_1`` and ``R_2`` at some samples, each of shape (n, 3, 3).

        Parameters
        ----------
        index : array_like of int, or slice
            The samples, as for indexing ``quat1``.

        Returns
        -------
        rot1, rot2 : ndarray, shape (n, 3, 3)
            Equal, bit for bit, to ``self.rot1[index]`` and ``self.rot2[index]``.
        """
        return quat_to_matrix(self.quat1[index]), quat_to_matrix(self.quat2[index])

    def rotation_chunks(self) -> Iterator[tuple[slice, np.ndarray, np.ndarray]]:
        """``(samples, R_1, R_2)`` for consecutive blocks of :data:`CHUNK_SAMPLES` samples.

        Yields
        ------
        samples : slice
            The block's samples.
        rot1, rot2 : ndarray, shape (n, 3, 3)
            :meth:`rotations` of the block.
        """
        n = self.quat1.shape[0]
        for start in range(0, n, CHUNK_SAMPLES):
            block = slice(start, min(start + CHUNK_SAMPLES, n))
            yield (block, *self.rotations(block))


#: Orientations fused inside :func:`shared_fusion`, by trial, biases and options (and the other
#: results :func:`shared_result` keeps there).
_FUSED: contextvars.ContextVar[dict[tuple, Any] | None] = contextvars.ContextVar(
    "hingeaxis_fused_orientations", default=None
)


@contextlib.contextmanager
def shared_fusion() -> Iterator[None]:
    """Within the block, fuse each trial once per biases and options, and fit each hinge once.

    The orientation cross-check and the hinge quality of one estimate fuse the same trial with the
    same settings and fit the same hinge; :meth:`estimation.HingeAxisProblem.solve` runs both inside
    this block, and a second fit of the same trial (:func:`shared_result`) too. The orientations (two
    (N, 4) quaternion and two (N, 3) rate arrays per trial, 112 MB at 10^6 samples) are dropped when
    it ends. A block inside another shares the outer one's.
    """
    if _FUSED.get() is not None:
        yield
        return
    token = _FUSED.set({})
    try:
        yield
    finally:
        _FUSED.reset(token)


def shared_result(key: tuple, compute: Callable[[], Any]) -> Any:
    """``compute()``, once per ``key`` inside a :func:`shared_fusion` block (every time outside one).

    ``key`` must identify everything the result depends on (objects by ``id`` only while they live
    through the block).
    """
    cache = _FUSED.get()
    if cache is None:
        return compute()
    if key not in cache:
        cache[key] = compute()
    return cache[key]


def options_key(options: OrientationOptions) -> tuple:
    """A hashable key of the orientation options (their ``vqf_params`` mapping included)."""
    return tuple((f.name, repr(getattr(options, f.name))) for f in dataclasses.fields(options))


def _read_only(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def sensor_orientations(
    trial: Trial,
    *,
    gyr1_bias_rad_s: np.ndarray | None = None,
    gyr2_bias_rad_s: np.ndarray | None = None,
    options: OrientationOptions | None = None,
) -> SensorOrientations:
    """Run VQF (6D: gyroscope and accelerometer, no magnetometer) on both IMUs.

    Glitches (isolated spikes) that only one IMU shows are replaced first, and without removed biases
    VQF's bias prior is widened to the default noise model's bias (:mod:`estimation.orientation_input`).
    A trial whose IMU 2 was re-paired by a fraction of a sample (``Trial.metadata`` key
    :data:`estimation.time_offset.FRACTIONAL_SHIFT_KEY`) gets IMU 2's orientations and rates at
    ``k + fraction``: slerp and linear interpolation between neighbouring samples after the fusion.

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
    fused = _FUSED.get()
    if fused is None:
        return _fuse(trial, bias1, bias2, options)
    key = (id(trial), *(None if b is None else b.tobytes() for b in (bias1, bias2)), options_key(options))
    if key not in fused:
        fused[key] = _fuse(trial, bias1, bias2, options)
    return fused[key]


def _rates(gyr: np.ndarray, bias: np.ndarray | None) -> np.ndarray:
    """The rates given to VQF: ``gyr`` less the bias, C-contiguous, rad/s."""
    return np.array(gyr, dtype=np.float64) if bias is None else gyr - bias


def _fuse(
    trial: Trial, bias1: np.ndarray | None, bias2: np.ndarray | None, options: OrientationOptions
) -> SensorOrientations:
    """VQF on both IMUs (:func:`sensor_orientations` without its cache); read-only arrays.

    The glitches only one IMU shows are replaced first; without removed biases, both IMUs are fused
    again with a wider bias prior where VQF's estimate reached its clip in either
    (:mod:`estimation.orientation_input`). ``offlineVQF`` needs about 200 MB of its own on
    10^6 samples; while it runs on IMU 2 only IMU 1's quaternions are kept (its rates are computed
    again afterwards, the same numbers).
    """
    vqf = _import_vqf()
    period_s = 1.0 / trial.sampling_rate_hz
    rate = trial.sampling_rate_hz
    found = [glitches(trial.gyr1, trial.acc1, rate), glitches(trial.gyr2, trial.acc2, rate)]
    keep = [unpaired(found[0][0], found[1][0]), unpaired(found[1][0], found[0][0])]
    replaced = [tuple(part[mask] for part in spikes) for spikes, mask in zip(found, keep, strict=True)]
    for k, (rows, _, _) in enumerate(replaced):
        if rows.size:
            logger.debug("sensor fusion of IMU %d: %d glitch values replaced", k + 1, rows.size)
    sensors = (
        (trial.gyr1, trial.acc1, bias1, replaced[0]),
        (trial.gyr2, trial.acc2, bias2, replaced[1]),
    )
    params = dict(options.vqf_params)
    quats, biases, clipped = _run_vqf(vqf, sensors, period_s, params)
    wider = widened_bias_prior(params) if bias1 is None and clipped else None
    if wider is not None:
        logger.debug("sensor fusion: VQF's bias estimate reached its clip; fused again with %s", wider)
        del quats
        quats, biases, _ = _run_vqf(vqf, sensors, period_s, wider)
    rates2 = _inputs(trial.gyr2, trial.acc2, bias2, replaced[1], rates_only=True)
    fraction = float(trial.metadata.get(FRACTIONAL_SHIFT_KEY, 0.0))
    if fraction:
        # IMU 2 re-paired by a fraction of a sample beyond its whole samples (a clock offset found
        # by the estimator, estimation.time_offset.delayed_trial): its orientations and rates at
        # k + fraction, as the solver's preparation delays its signals. Each IMU is fused alone, so
        # its orientation series is re-paired after the fusion, between neighbouring samples.
        quats[1] = _quats_at(quats[1], fraction)
        rates2 = _rows_at(rates2, fraction)
    return SensorOrientations(
        quat1=_read_only(quats[0]),
        quat2=_read_only(quats[1]),
        gyr1=_read_only(_inputs(trial.gyr1, trial.acc1, bias1, replaced[0], rates_only=True)),
        gyr2=_read_only(rates2),
        vqf_bias1_rad_s=biases[0],
        vqf_bias2_rad_s=biases[1],
        time_s=np.asarray(trial.time_s),
    )


def _neighbours(n: int, fraction: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Rows ``a``, ``b`` and the weight ``t`` of ``b`` that place row ``k + fraction`` between them.

    ``|fraction| < 1``; at the ends the nearest row is repeated.
    """
    k = np.arange(n)
    if fraction >= 0.0:
        return k, np.minimum(k + 1, n - 1), fraction
    return np.maximum(k - 1, 0), k, 1.0 + fraction


def _rows_at(x: np.ndarray, fraction: float) -> np.ndarray:
    """Rows of ``x`` (N, C) linearly interpolated at ``k + fraction``."""
    a, b, t = _neighbours(x.shape[0], fraction)
    return (1.0 - t) * x[a] + t * x[b]


def _quats_at(quat: np.ndarray, fraction: float) -> np.ndarray:
    """Unit quaternions (N, 4) interpolated at ``k + fraction`` along the shorter arc (slerp)."""
    a, b, t = _neighbours(quat.shape[0], fraction)
    qa, qb = quat[a], quat[b]
    dot = np.einsum("ij,ij->i", qa, qb)
    qb = np.where(dot[:, None] < 0.0, -qb, qb)
    angle = np.arccos(np.clip(np.abs(dot), -1.0, 1.0))
    small = angle < 1e-9
    sin = np.where(small, 1.0, np.sin(angle))
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * angle) / sin)
    wb = np.where(small, t, np.sin(t * angle) / sin)
    out = wa[:, None] * qa + wb[:, None] * qb
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def _run_vqf(vqf, sensors, period_s: float, params: dict) -> tuple[list, list, bool]:
    """Both IMUs' quaternions, the median of VQF's bias estimates, and whether one reached its clip."""
    quats, biases, clipped = [], [], False
    for gyr, acc, bias, glitch in sensors:
        rates, forces = _inputs(gyr, acc, bias, glitch)
        out = vqf.offlineVQF(rates, forces, None, period_s, params)
        del rates, forces
        quats.append(out["quat6D"])
        biases.append(np.median(out["bias"], axis=0))
        clipped = clipped or bias_clipped(out["bias"], params)
        del out  # VQF's other outputs (several (N, 3) and (N,) arrays) go before the next IMU's
    return quats, biases, clipped


def _inputs(gyr, acc, bias, glitch, *, rates_only=False):
    """The rates (bias removed) and specific force VQF gets, C-contiguous, with the glitches replaced.

    ``glitch``: rows, columns (0-2 rates, 3-5 specific force) and values
    (:func:`estimation.orientation_input.glitches`). With ``rates_only`` the rates alone.
    """
    rows, columns, values = glitch
    rates = _rates(gyr, bias)
    in_rates = columns < 3
    rates[rows[in_rates], columns[in_rates]] = values[in_rates]
    if rates_only:
        return rates
    forces = np.array(acc, dtype=np.float64)
    forces[rows[~in_rates], columns[~in_rates] - 3] = values[~in_rates]
    return rates, forces
