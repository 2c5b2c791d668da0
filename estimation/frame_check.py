"""Whether an IMU's gyroscope and accelerometer axes form a right-handed frame, from their kinematics.

In a sensor frame the measured specific force ``f`` turns with the sensor's rotation: while gravity
dominates it, ``df/dt = f x w`` (``w`` the angular rate). In a left-handed frame (one axis, or all
three, of both sensors flipped) a reflection ``M`` maps the true vectors, and ``M u x M v = -M (u x v)``
turns the relation into ``df/dt = -(f x w)``. The regression coefficient of ``df/dt`` on ``f x w``
over the trial, :func:`frame_agreement`, is therefore about +1 for a right-handed frame and -1 for a
left-handed one (measured: +0.90 to +1.08 on the six development recordings, +0.95 to +1.08 on the
simulated tilting paper motions on rigid, foam and skin mounts, 3 x 4 seeds; the simulated ``fast``
motion, whose linear accelerations are large, gives down to +0.13, and a left-handed frame is then
not recognised). A gyroscope whose rates have the opposite sign (it counts rotation clockwise)
gives -1 too, and one IMU's data cannot tell the two apart.

The hinge-axis estimator does not mind a left-handed frame (its constraints only use lengths and
scalar products, which a reflection keeps), but a sensor-fusion orientation does: integrated in a
left-handed frame, the rates turn gravity the wrong way. On the development recordings with one axis
of IMU 2 flipped, the orientation cross-check reported 27 deg of axis wander and the verdict became
"not identifiable" while the axes were those of the unflipped recording. The cross-check and the
hinge quality therefore fuse three readings (:func:`fusion_inputs`): the mirror image (its z axis
flipped, the axes mapped back; angles, residuals and rates do not change under the reflection), the
rates negated, and the data as recorded (linear accelerations, such as a walking knee's swing about
the hip, turn the specific force too), and keep the one whose relative orientation fits a hinge
best. The mirror image
of a gyroscope with the opposite sign is not a sensor of the same world as the other IMU: on the
development recordings it left 14-27 deg of hinge residual, the negated rates their usual 0.1-3 deg.

:func:`mismatch_reasons` reads the whole trial. Every solve first screens the samples the solver
prepared (:func:`mismatch_suspected`: the same checks with wider thresholds, about 0.8 ms at 64,000
samples) and calls the full check only where the screen comes near a threshold (docs/estimation.md,
"Gyroscope and accelerometer axes that disagree").
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from estimation.sensor_orientations import shared_result
from estimation.trial import GRAVITY_M_S2, Trial

logger = logging.getLogger(__name__)

#: Below this agreement the frame counts as left-handed.
LEFT_HANDED_AGREEMENT = -0.5

#: Least RMS rate at which gravity turns in the sensor frame for the agreement to count, rad/s.
#: Motion about the vertical alone hardly turns it (simulated horizontal-plane motion, rigid, foam and
#: skin mounts: 0.03-0.06 rad/s, where the agreement is anything from -1 to +0.3); the paper's
#: tilting motions turn it at 0.096-0.54 rad/s with their rest phases counted, the development
#: recordings at 1.3-1.6 rad/s.
MIN_TILT_RATE_RAD_S = 0.075

#: Length of each of the two moving averages that smooth both signals before the derivative, s: a
#: triangular window of twice this (first zero at 4 Hz, sidelobes below -26 dB), which keeps the
#: turning of gravity by the motion and removes the mounts' vibration and the jerk of fast motion.
SMOOTHING_S = 0.25

#: Length of the block means taken before the smoothing, s.
BLOCK_S = 0.05


#: Below this agreement, and above :data:`LEFT_HANDED_AGREEMENT`, a slowly moving IMU's specific force
#: turns with neither its rates nor their mirror image: its gyroscope and accelerometer axes do not
#: belong together (:attr:`FrameAgreement.turns_apart`). In one frame, slow motion gives +0.90 to
#: +1.08 (development recordings, simulated tilting motions on all mounts); one flipped or exchanged
#: gyroscope axis gave -0.1 to +0.6 on the simulated sequential motions, where the frame map is not
#: determined.
APART_AGREEMENT = 0.7

#: ... counted only where the specific force turns at least this fast, rad/s RMS: below it lever-arm
#: accelerations turn it as much (a knee-like joint in the horizontal plane, frames right: +0.58 at
#: 0.09-0.13 rad/s) ...
MIN_APART_TILT_RATE_RAD_S = 0.15

#: ... and where the motion is slow: the norm of the smoothed specific force varies by less than this
#: fraction of g (std). Fast motion's linear accelerations turn it too (simulated ``fast``: 0.11-0.13
#: of g, agreements down to +0.13 in one frame); the sequential paper motions stay below 0.012.
MAX_APART_FORCE_SPREAD = 0.05


@dataclasses.dataclass(frozen=True)
class FrameAgreement:
    """How one IMU's specific force turns with its rates.

    Attributes
    ----------
    agreement : float
        Regression coefficient of ``df/dt`` on ``f x w`` (dimensionless): about +1 right-handed,
        -1 left-handed.
    tilt_rate_rad_s : float
        RMS of ``|f x w| / |f|``, the rate at which the specific force turns in the sensor frame, rad/s.
    force_spread : float
        Standard deviation of the smoothed specific force's norm over g (dimensionless): small for
        slow motion, whose specific force is gravity.
    """

    agreement: float
    tilt_rate_rad_s: float
    force_spread: float = 0.0

    @property
    def left_handed(self) -> bool:
        """Whether the frame counts as left-handed (enough tilt, agreement below the threshold)."""
        return self.tilt_rate_rad_s >= MIN_TILT_RATE_RAD_S and self.agreement < LEFT_HANDED_AGREEMENT

    @property
    def turns_apart(self) -> bool:
        """Whether slow motion turns the specific force with neither the rates nor their mirror image.

        The gyroscope's and the accelerometer's axes then do not belong together (one axis flipped
        or exchanged on one of them). Needs the turning of :data:`MIN_APART_TILT_RATE_RAD_S`, a
        force spread below :data:`MAX_APART_FORCE_SPREAD` and an agreement between
        :data:`LEFT_HANDED_AGREEMENT` and :data:`APART_AGREEMENT`.
        """
        return (
            self.tilt_rate_rad_s >= MIN_APART_TILT_RATE_RAD_S
            and self.force_spread < MAX_APART_FORCE_SPREAD
            and LEFT_HANDED_AGREEMENT <= self.agreement < APART_AGREEMENT
        )


def _smoothed(x: np.ndarray, width: int) -> np.ndarray:
    """Two centred moving averages of ``width`` samples along the last axis (the ends shortened).

    One convolution with their triangular kernel (``2 width - 1`` taps), several times faster than
    two running sums: of all rows end to end at once, the outputs that straddle two rows left out.
    """
    x = np.asarray(x, dtype=np.float64)
    if width <= 1:
        return x
    kernel = np.convolve(np.ones(width), np.ones(width)) / width**2
    length = x.shape[-1]
    kept = max(length - kernel.size + 1, 0)
    if kept == 0:
        return np.empty((*x.shape[:-1], 0))
    joined = np.empty(x.size)
    joined[: x.size - kernel.size + 1] = np.convolve(x.reshape(-1), kernel, mode="valid")
    return joined.reshape(*x.shape[:-1], length)[..., :kept]


def _block_means(x: np.ndarray, block: int) -> np.ndarray:
    """Means of consecutive blocks of ``block`` rows (a partial last block dropped).

    A sum of ``block`` strided row slices: a reduction over the middle axis of a (K, block, 3) view
    of a strided column block is several times slower.
    """
    n = (x.shape[0] // block) * block
    total = np.array(x[0:n:block], dtype=np.float64)
    for offset in range(1, block):
        total += x[offset:n:block]
    return total / block


def frame_agreement(gyr: np.ndarray, acc: np.ndarray, sampling_rate_hz: float) -> FrameAgreement:
    """The agreement of one IMU's specific force with its rates (module docstring).

    Parameters
    ----------
    gyr : ndarray, shape (N, 3)
        Angular rates, rad/s.
    acc : ndarray, shape (N, 3)
        Specific force, m/s^2, in the same (claimed) frame.
    sampling_rate_hz : float

    Returns
    -------
    FrameAgreement
    """
    return _checks(*_imu_means(gyr, acc, sampling_rate_hz)).agreements[0]


def trial_frame_agreements(trial: Trial) -> tuple[FrameAgreement, FrameAgreement]:
    """:func:`frame_agreement` of both IMUs of a trial, with one pass over its samples."""
    return _checks(*_trial_means(trial)).agreements


def _imu_means(gyr: np.ndarray, acc: np.ndarray, sampling_rate_hz: float) -> tuple[np.ndarray, float]:
    """Block means of one IMU's ``[gyr, acc]`` as rows, shape (6, K), and their rate, Hz."""
    block = _block_length(sampling_rate_hz)
    means = np.vstack([_block_means(gyr, block).T, _block_means(acc, block).T])
    return means, sampling_rate_hz / block


def _trial_means(trial: Trial) -> tuple[np.ndarray, float]:
    """Block means of ``[gyr1, gyr2, acc1, acc2]`` as rows, shape (12, K), and their rate, Hz."""
    block = _block_length(trial.sampling_rate_hz)
    stacked = trial.stacked_signals  # [gyr1, gyr2, acc1, acc2], C-contiguous (N, 12)
    n = (stacked.shape[0] // block) * block
    # Block sums of all 12 columns as one matrix product over contiguous rows of `block` samples.
    summing = np.tile(np.eye(12), (block, 1)) / block
    means = stacked[:n].reshape(-1, block * 12) @ summing
    return np.ascontiguousarray(means.T), trial.sampling_rate_hz / block


def _block_length(sampling_rate_hz: float) -> int:
    return max(1, int(round(BLOCK_S * sampling_rate_hz)))


def _kinematics(means: np.ndarray, rate: float, every: int = 1):
    """Smoothed rates ``w``, specific force ``f`` and ``df/dt`` of each IMU from block means.

    ``means`` (6 m, K) holds the block means at ``rate`` Hz of ``m`` IMUs as rows,
    ``[gyr_1, ..., gyr_m, acc_1, ..., acc_m]`` (three rows each). All rows are smoothed together
    (each on its own, as one call per signal would) and the specific force is differentiated
    (central differences, one-sided at the ends, as ``np.gradient``). Returns ``(w, f, df/dt)`` at
    every ``every``-th smoothed sample, each of shape (m, 3, K'); None when fewer than 3 smoothed
    samples are left.
    """
    width = max(1, int(round(SMOOTHING_S * rate)))
    smooth = _smoothed(means, width)
    count = smooth.shape[-1]
    if count < 3:
        return None
    imus = means.shape[0] // 6
    forces = smooth[3 * imus :]
    kept = (count - 1) // every + 1
    change = np.empty((forces.shape[0], kept))
    # Central differences at the kept samples 1 .. inner, which have neighbours on both sides
    # (strided slices, not an index array: much faster); the last of them is sample `last`.
    inner = kept - 1 - ((count - 1) % every == 0)
    last = every * inner
    ahead, behind = forces[:, every + 1 : last + 2 : every], forces[:, every - 1 : last : every]
    np.subtract(ahead, behind, out=change[:, 1 : 1 + inner])
    change[:, 1 : 1 + inner] *= 0.5 * rate
    change[:, 0] = (forces[:, 1] - forces[:, 0]) * rate
    if inner < kept - 1:  # the last sample is kept: one-sided
        change[:, -1] = (forces[:, -1] - forces[:, -2]) * rate
    shape = (imus, 3, kept)
    w, f = (np.ascontiguousarray(x[:, ::every]).reshape(shape) for x in (smooth[: 3 * imus], forces))
    return w, f, change.reshape(shape)


def _cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of the columns of two (..., 3, K) arrays, shape (..., 3, K)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0, :], a[..., 1, :], a[..., 2, :]
    b0, b1, b2 = b[..., 0, :], b[..., 1, :], b[..., 2, :]
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0, :])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1, :])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2, :])
    return out


def _no_agreement() -> FrameAgreement:
    return FrameAgreement(agreement=float("nan"), tilt_rate_rad_s=0.0)


#: Least ratio of the smallest to the largest singular value of the frame-map regression for the
#: map to count (rotation about one axis at a time, as in ``sequential_tilted``, leaves it near 0).
MIN_MAP_CONDITION = 0.05

#: Largest entry of ``M - P`` for the map ``M`` to count as the signed permutation ``P``.
MAX_MAP_DEVIATION = 0.4


@dataclasses.dataclass(frozen=True)
class FrameMap:
    """How one IMU's rates turn its specific force: ``df/dt = f x (M w)``, fitted by least squares.

    Attributes
    ----------
    matrix : ndarray, shape (3, 3)
        ``M``: the identity when the gyroscope and the accelerometer share one right-handed frame;
        ``-I`` for a left-handed frame (or rates of the opposite sign); a signed permutation for axes
        that were swapped or flipped on one sensor only.
    condition : float
        Smallest over largest singular value of the regression (0: ``M`` is not determined).
    permutation : ndarray, shape (3, 3), or None
        The signed permutation ``M`` is close to (within ``MAX_MAP_DEVIATION``), None when ``M`` is
        not determined or close to none.
    """

    matrix: np.ndarray
    condition: float
    permutation: np.ndarray | None

    @property
    def mismatched(self) -> bool:
        """Whether the axes of the two sensors disagree by more than a sign of all three."""
        p = self.permutation
        return p is not None and not (np.array_equal(p, np.eye(3)) or np.array_equal(p, -np.eye(3)))

    def gyroscope_axes(self) -> str:
        """What the gyroscope's x, y, z are in the accelerometer's frame, e.g. ``"[x, -y, z]"``.

        Entry ``i`` names the accelerometer axis that gyroscope axis ``i`` measures: the rows of the
        transpose of :attr:`permutation` (``M`` maps the gyroscope's rates into the accelerometer's
        frame, so a gyroscope that stores ``P w`` has ``M = P^T``).
        """
        p = self.permutation if self.permutation is not None else np.eye(3)
        names = []
        for row in p.T:
            j = int(np.argmax(np.abs(row)))
            names.append(("-" if row[j] < 0 else "") + "xyz"[j])
        return f"[{', '.join(names)}]"

    def corrective_column_map(self, imu: int) -> dict[str, str]:
        """The CSV ``column_map`` that reads IMU ``imu``'s gyroscope in its accelerometer's axes.

        Gyroscope axis ``i`` measures the accelerometer's axis ``j`` with sign ``s``
        (:meth:`gyroscope_axes`), so ``gyr<imu>_<j>`` is read as ``s`` times the file's
        ``gyr<imu>_<i>`` (a leading ``-`` negates, :func:`~estimation.formats.read_csv`). The
        values are the standard column names: a file read with its own names takes those instead.
        Only the columns that move or change sign are listed; empty without a permutation.
        """
        if self.permutation is None:
            return {}
        fix = {}
        for i, row in enumerate(self.permutation.T):
            j = int(np.argmax(np.abs(row)))
            if j != i or row[j] < 0:
                fix[f"gyr{imu}_{'xyz'[j]}"] = ("-" if row[j] < 0 else "") + f"gyr{imu}_{'xyz'[i]}"
        return dict(sorted(fix.items()))


def frame_map(gyr: np.ndarray, acc: np.ndarray, sampling_rate_hz: float) -> FrameMap:
    """Fit ``df/dt = f x (M w)`` over one IMU's trial (the smoothing of :func:`frame_agreement`).

    Parameters
    ----------
    gyr : ndarray, shape (N, 3)
        Angular rates, rad/s.
    acc : ndarray, shape (N, 3)
        Specific force, m/s^2.
    sampling_rate_hz : float

    Returns
    -------
    FrameMap
    """
    return _checks(*_imu_means(gyr, acc, sampling_rate_hz)).maps[0]


def trial_frame_maps(trial: Trial) -> tuple[FrameMap, FrameMap]:
    """:func:`frame_map` of both IMUs of a trial, with one pass over its samples."""
    return _checks(*_trial_means(trial)).maps


def _undetermined_map() -> FrameMap:
    return FrameMap(matrix=np.full((3, 3), np.nan), condition=0.0, permutation=None)


_IDENTITY = np.eye(3)
_IDENTITY.flags.writeable = False


@dataclasses.dataclass(frozen=True)
class _Sums:
    """The sums over the samples behind every agreement and frame map of ``m`` IMUs.

    Attributes
    ----------
    fourth : ndarray, shape (m, 3, 3, 3, 3)
        ``[i, j, J, k, l]``: the sum of ``f_j f_J w_k w_l`` with ``f`` IMU ``i``'s specific force and
        ``w`` its rates.
    rhs : ndarray, shape (m, m, 3, 3)
        ``[i, a, j, k]``: the sum of ``(df/dt x f)_j w_k`` with ``f`` IMU ``i``'s, ``w`` IMU ``a``'s.
    power : ndarray, shape (m, m)
        The sum of ``|f x w|^2 = |f|^2 |w|^2 - (f'w)^2``, ``f`` IMU ``i``'s, ``w`` IMU ``a``'s.
    tilt_rad_s, spread : ndarray, shape (m,)
        :attr:`FrameAgreement.tilt_rate_rad_s` and :attr:`FrameAgreement.force_spread` of each IMU.
    """

    fourth: np.ndarray
    rhs: np.ndarray
    power: np.ndarray
    tilt_rad_s: np.ndarray
    spread: np.ndarray

    @property
    def agreements(self) -> np.ndarray:
        """``sum df/dt . (f x w) / sum |f x w|^2`` for each IMU's ``f`` and each IMU's ``w``, (m, m).

        ``df/dt . (f x w) = (df/dt x f) . w``: the trace of each block of :attr:`rhs`.
        """
        turned = np.einsum("iajj->ia", self.rhs)
        positive = self.power > 0.0
        return np.where(positive, turned / np.where(positive, self.power, 1.0), np.nan)


#: The six distinct products ``v_j v_J`` (j <= J) of a 3-vector: their ``j`` and ``J``, and for each
#: ``(j, J)`` which of them it is; the squares are products 0, 3 and 5.
_PAIR_ROWS, _PAIR_COLUMNS = np.triu_indices(3)
_PAIRS = np.array([[0, 1, 2], [1, 3, 4], [2, 4, 5]])


def _products(x: np.ndarray) -> np.ndarray:
    """The six distinct products of the entries of each IMU's vectors, (m, 6, K) from (m, 3, K)."""
    out = np.empty((x.shape[0], 6, x.shape[2]))
    for k, (j, jj) in enumerate(zip(_PAIR_ROWS.tolist(), _PAIR_COLUMNS.tolist(), strict=True)):
        np.multiply(x[:, j], x[:, jj], out=out[:, k])
    return out


def _sums(w: np.ndarray, f: np.ndarray, change: np.ndarray) -> _Sums:
    """:class:`_Sums` of the smoothed rates, specific forces and derivatives ``(m, 3, K)`` of m IMUs."""
    imus, _, samples = f.shape
    force_products, rate_products = _products(f), _products(w)
    # [i, j, J, k, l]: one matrix product over the samples of the distinct products of each vector.
    fourth = (force_products @ rate_products.transpose(0, 2, 1))[:, _PAIRS][..., _PAIRS]
    rhs = (_cross_rows(change, f) @ w.reshape(3 * imus, samples).T).reshape(imus, 3, imus, 3)
    norms, speeds = (x[:, 0] + x[:, 3] + x[:, 5] for x in (force_products, rate_products))  # |f|^2, |w|^2
    norms = np.maximum(norms, np.finfo(float).tiny)
    along = np.einsum("ijk,ajk->iak", f, w)  # f'w, f IMU i's, w IMU a's
    power = norms @ speeds.T - np.einsum("iak,iak->ia", along, along)
    own = along[np.arange(imus), np.arange(imus)]
    # Per sample: |f x w|^2 / |f|^2 = |w|^2 - (f'w)^2 / |f|^2.
    tilt = np.sqrt(np.maximum(np.mean(speeds - own * own / norms, axis=-1), 0.0))
    mean_norm = np.mean(np.sqrt(norms), axis=-1)
    spread = np.sqrt(np.maximum(np.mean(norms, axis=-1) - mean_norm * mean_norm, 0.0)) / GRAVITY_M_S2
    return _Sums(fourth, rhs.transpose(0, 2, 1, 3), power, tilt, spread)


def _maps_from_sums(sums: _Sums) -> tuple[FrameMap, ...]:
    """:func:`frame_map` of each IMU from :class:`_Sums` (its specific force with its own rates).

    ``(f x (M w))_i = sum_jk S(f)_ij M_jk w_k`` with ``S(f)`` the cross-product matrix of ``f`` is
    linear in ``M``. The fit is solved by its normal equations: ``S' S = |f|^2 I - f f'`` makes the
    normal matrix ``sum (|f|^2 I - f f') kron (w w')`` and ``S' df = df x f`` the right-hand side
    ``sum (df x f) w'``. Its eigenvalues are the squared singular values of the regression.
    """
    fourth = sums.fourth
    weighted = np.einsum("ijjkl->ikl", fourth)  # sum of |f|^2 w_k w_l
    normal = np.einsum("jJ,ikl->ijkJl", _IDENTITY, weighted) - fourth.transpose(0, 1, 3, 2, 4)
    normal = normal.reshape(-1, 9, 9)
    finite = np.all(np.isfinite(normal), axis=(1, 2)) & np.all(np.isfinite(sums.rhs), axis=(1, 2, 3))
    eigenvalues, vectors = np.linalg.eigh(np.where(finite[:, None, None], normal, 0.0))
    largest = eigenvalues[:, -1:]
    # The pseudo-inverse (as a least-squares solver's): directions the data leave out get no weight.
    kept = (eigenvalues > 9.0 * np.finfo(float).eps * largest) & (largest > 0.0)
    inverse = np.where(kept, 1.0 / np.where(kept, eigenvalues, 1.0), 0.0)
    rhs = np.einsum("iijk->ijk", sums.rhs).reshape(-1, 9, 1)
    matrices = (vectors @ (inverse[..., None] * (vectors.transpose(0, 2, 1) @ rhs))).reshape(-1, 3, 3)
    maps = []
    for values, matrix, usable in zip(eigenvalues, matrices, finite, strict=True):
        if not (usable and values[-1] > 0.0):
            maps.append(_undetermined_map())
            continue
        condition = float(np.sqrt(max(values[0], 0.0) / values[-1]))
        maps.append(FrameMap(matrix, condition, _nearest_permutation(matrix, condition)))
    return tuple(maps)


def _nearest_permutation(
    matrix: np.ndarray,
    condition: float,
    *,
    min_condition: float = MIN_MAP_CONDITION,
    max_deviation: float = MAX_MAP_DEVIATION,
) -> np.ndarray | None:
    """The signed permutation within ``MAX_MAP_DEVIATION`` of ``matrix`` (None if none, or ill-posed).

    In plain Python on the nine entries: for a 3 x 3 matrix several times faster than array calls.
    """
    if not condition >= min_condition:
        return None
    rows = matrix.tolist()
    if not all(math.isfinite(value) for row in rows for value in row):
        return None
    columns = [max(range(3), key=lambda j, row=row: abs(row[j])) for row in rows]  # the first largest
    if len(set(columns)) != 3:
        return None
    permutation = np.zeros((3, 3))
    deviation = 0.0
    for i, (row, column) in enumerate(zip(rows, columns, strict=True)):
        sign = math.copysign(1.0, row[column]) if row[column] != 0.0 else 0.0
        permutation[i, column] = sign
        deviation = max(
            deviation, *(abs(value - (sign if j == column else 0.0)) for j, value in enumerate(row))
        )
    return permutation if deviation <= max_deviation else None


def mismatch_reason(imu: int, mapped: FrameMap) -> str:
    """What the estimate says when IMU ``imu``'s gyroscope and accelerometer axes disagree."""
    return (
        f"the gyroscope and accelerometer axes of IMU {imu} disagree: its rates turn its specific force "
        f"as if the gyroscope's x, y, z were the accelerometer's {mapped.gyroscope_axes()} (fit of "
        "df/dt = f x (M w)), so the hinge constraints, which assume one frame, do not hold and the axes "
        f"are not to be trusted; check the order and the signs of IMU {imu}'s axes in the file. If "
        "the accelerometer's axes are the sensor's, reading the gyroscope in them fixes it: "
        f"column_map={mapped.corrective_column_map(imu)!r} (with the file's own names of these columns)"
    )


#: The gyroscope columns count as exchanged between the IMUs when each IMU's specific force turns with
#: the other column's rates with at least this agreement...
SWAPPED_AGREEMENT = 0.75

#: ... and by at least this much more than with its own column's. On the development recordings the
#: other IMU's rates agree by 0.21-0.81 (the chain's segments turn much alike), their own by 0.89-1.07;
#: on simulated paper motions the other IMU's by -0.21 to +0.43.
SWAPPED_MARGIN = 0.15


@dataclasses.dataclass(frozen=True)
class SwappedGyroscopes:
    """The frame agreements of each IMU's specific force with its own and the other column's rates.

    Attributes
    ----------
    own : tuple of float
        :attr:`FrameAgreement.agreement` of ``(gyr1, acc1)`` and ``(gyr2, acc2)``.
    crossed : tuple of float
        Those of ``(gyr2, acc1)`` and ``(gyr1, acc2)``.
    """

    own: tuple[float, float]
    crossed: tuple[float, float]

    @property
    def swapped(self) -> bool:
        """Whether both accelerometers turn with the other column's rates, clearly better than their own."""
        return all(
            c >= SWAPPED_AGREEMENT and c >= o + SWAPPED_MARGIN
            for o, c in zip(self.own, self.crossed, strict=True)
        )


def swapped_gyroscopes(trial: Trial) -> SwappedGyroscopes | None:
    """Whether the gyroscope columns of the two IMUs look exchanged (a column map mixing the IMUs).

    Each IMU's specific force turns with its own rates (module docstring): with the other IMU's
    rates the agreement falls, because the segments turn differently at the joint and the frames
    differ. Returns None where the specific force hardly turns (the agreement does not count).
    """
    return _checks(*_trial_means(trial)).swapped


@dataclasses.dataclass(frozen=True)
class _Checks:
    """The frame checks of both IMUs of a trial, from one smoothing of its block means."""

    agreements: tuple[FrameAgreement, FrameAgreement]
    maps: tuple[FrameMap, FrameMap]
    swapped: SwappedGyroscopes | None


def _checks(
    means: np.ndarray, rate: float, *, every: int = 1, min_tilt_rad_s: float = MIN_TILT_RATE_RAD_S
) -> _Checks:
    """:class:`_Checks` of block means ``[gyr1, gyr2, acc1, acc2]`` as rows (12, K) at ``rate`` Hz.

    Also for one IMU, ``[gyr, acc]`` (6, K): then ``swapped`` is None and the tuples have one entry.
    With ``every`` > 1 the sums run over every ``every``-th smoothed sample only; the agreements with
    the other IMU's rates are left out (``swapped`` None) where either IMU's gravity turns at less
    than ``min_tilt_rad_s``. Every agreement and frame map comes from sums of products of the
    smoothed signals (:class:`_Sums`).
    """
    imus = means.shape[0] // 6
    found = _kinematics(means, rate, every)
    if found is None or found[0].shape[-1] < 3:
        return _Checks((_no_agreement(),) * imus, (_undetermined_map(),) * imus, None)
    sums = _sums(*found)
    agreements = sums.agreements
    own = tuple(
        FrameAgreement(float(agreements[k, k]), float(sums.tilt_rad_s[k]), float(sums.spread[k]))
        for k in range(imus)
    )
    maps = _maps_from_sums(sums) if found[0].shape[-1] >= 9 else (_undetermined_map(),) * imus
    if imus != 2 or min(a.tilt_rate_rad_s for a in own) < min_tilt_rad_s:
        return _Checks(own, maps, None)
    swapped = SwappedGyroscopes(
        own=(float(agreements[0, 0]), float(agreements[1, 1])),
        crossed=(float(agreements[0, 1]), float(agreements[1, 0])),
    )
    return _Checks(own, maps, swapped)


def mismatch_reasons(trial: Trial) -> tuple[str, ...]:
    """Reasons for gyroscope and accelerometer axes that disagree, from one pass over the trial.

    Gyroscope columns exchanged between the IMUs (:func:`swapped_gyroscopes`; then each IMU's frame
    map would describe the other's rates), else each IMU whose frame map is a signed permutation
    other than the identity (:func:`trial_frame_maps`), or whose map the motion does not determine
    while its specific force turns apart from its rates (:attr:`FrameAgreement.turns_apart`). A
    left-handed frame is not a mismatch.
    """
    checks = _checks(*_trial_means(trial))
    if checks.swapped is not None and checks.swapped.swapped:
        return (swapped_reason(checks.swapped),)
    reasons = []
    for imu, (agreement, mapped) in enumerate(zip(checks.agreements, checks.maps, strict=True), start=1):
        if mapped.mismatched:
            reasons.append(mismatch_reason(imu, mapped))
        elif mapped.permutation is None and agreement.turns_apart:
            reasons.append(apart_reason(imu, agreement))
    return tuple(reasons)


def apart_reason(imu: int, found: FrameAgreement) -> str:
    """What the estimate says when IMU ``imu``'s specific force turns apart from its rates."""
    return (
        f"the gyroscope and accelerometer axes of IMU {imu} do not seem to belong together: while the "
        f"sensor turns (gravity turning at {found.tilt_rate_rad_s:.2f} rad/s RMS in its frame), its "
        f"specific force turns with its rates by only {found.agreement:+.2f} of what one frame gives "
        "(+1; +0.9 to +1.1 measured on slow motion), so the hinge constraints, which assume one frame, "
        "do not hold and the axes are not to be trusted. The motion turns the sensor about too few "
        f"axes to tell which gyroscope axes are flipped or exchanged: check the order and the signs of "
        f"IMU {imu}'s axes in the file, or record a motion about several axes, which names them"
    )


def swapped_reason(found: SwappedGyroscopes) -> str:
    """What the estimate says when the gyroscope columns look exchanged between the IMUs."""
    return (
        "the gyroscope columns look exchanged between the IMUs (or the accelerometer columns: the data "
        "cannot tell which): acc1 turns with gyr2's rates (agreement "
        f"{found.crossed[0]:.2f}, 1 for a sensor's own rates) and acc2 with gyr1's ({found.crossed[1]:.2f}), "
        f"more than with their own IMU's ({found.own[0]:.2f}, {found.own[1]:.2f}), so the hinge "
        "constraints pair the wrong sensors and the axes are not to be trusted; check which columns of "
        "the file belong to which IMU. If the accelerometer columns are right, exchanging the "
        f"gyroscope columns fixes it: column_map={EXCHANGED_GYROSCOPES!r} (with the file's own names "
        "of these columns)"
    )


#: The CSV ``column_map`` that exchanges the gyroscope columns of the two IMUs.
EXCHANGED_GYROSCOPES = {f"gyr{imu}_{axis}": f"gyr{3 - imu}_{axis}" for imu in (1, 2) for axis in "xyz"}


#: Two copies fit a hinge alike when the worse one's residual is at most this factor times the better
#: one's, plus :data:`ALIKE_RESIDUAL_DEG`.
ALIKE_RESIDUAL_RATIO = 1.5
ALIKE_RESIDUAL_DEG = 0.5

#: The reflection that turns a left-handed frame right-handed: its z axis flipped (its own inverse).
MIRROR = np.diag([1.0, 1.0, -1.0])


@dataclasses.dataclass(frozen=True)
class FusionInput:
    """A copy of a trial that a sensor fusion can integrate, and how to map vectors into it.

    Attributes
    ----------
    trial : Trial
    axis_maps : tuple of 2 (ndarray (3, 3) or None)
        Per IMU, the matrix ``A`` with which a vector ``v`` of that IMU's frame is ``v @ A`` in the
        copy's (and back: every map here is its own inverse); None: unchanged.
    rate_maps : tuple of 2 (ndarray (3, 3) or None)
        The same for the gyroscope's rates (and its biases).
    note : str
        What was changed, in words (empty for the trial itself).
    undecided_note : str
        What to say when the best two readings fit a hinge alike (:func:`fusion_inputs`; empty for the trial).
    """

    trial: Trial
    axis_maps: tuple[np.ndarray | None, np.ndarray | None]
    rate_maps: tuple[np.ndarray | None, np.ndarray | None]
    note: str = ""
    undecided_note: str = ""


def shared_fusion_inputs(trial: Trial) -> tuple[FusionInput, ...]:
    """:func:`fusion_inputs`, made once per trial in each block of shared sensor fusion.

    Inside :func:`estimation.sensor_orientations.shared_fusion`, the cross-check and the hinge
    quality of an estimate, and a second fit of the same trial (the band check), then fuse and fit
    the same candidate copies: their results are shared by the copies' identity. Made anew for each
    call, the copies had the mirror image and the negated rates fused and fitted again each time
    (120 s of simulated skin-mounted walking: 26 of the 66 hinge fits of one solve).
    """
    return shared_result(("fusion_inputs", id(trial)), lambda: fusion_inputs(trial))


def fusion_inputs(trial: Trial) -> tuple[FusionInput, ...]:
    """The trial as a sensor fusion can integrate it: itself, or three candidate copies.

    Both frames right-handed (or undetermined): the trial itself. Otherwise the IMUs whose specific
    force turns against their rates (:func:`frame_agreement`) explain it one of two ways, which their
    own data cannot tell apart: a left-handed frame, fused as its mirror image (:data:`MIRROR` on
    rates and specific force, the axes mapped back), or a gyroscope that counts rotation the other
    way round, fused with its rates negated (the axes unchanged). Or the motion's linear
    accelerations turned the specific force (the agreement assumes gravity dominates it): a walking
    knee that swings about the hip gave -0.3 and -0.5 in right-handed frames, and the mirror image and
    the negated rates then fitted a hinge 15-89 deg off, so the trial as recorded is the third
    candidate (it says nothing where it fits best: the frames are as they should be). The caller
    fuses all three and keeps the one whose relative orientation fits a hinge best; motions that fit
    a hinge either way (one segment rotating at a time, planar motion: 0.05-0.09 deg of hinge
    residual for both on simulated ``sequential_tilted`` and ``vertical_plane``, against 0.1 and
    13-17 deg on ``random_3d`` and ``static_poses``) get the ``undecided_note``.

    Returns
    -------
    tuple of FusionInput
        One entry, or three (the mirror image, the negated rates, the trial as recorded).
    """
    checks = trial_frame_agreements(trial)
    flipped = [imu for imu, check in enumerate(checks, start=1) if check.left_handed]
    if not flipped:
        return (FusionInput(trial, (None, None), (None, None)),)
    agreements = ", ".join(f"{checks[imu - 1].agreement:+.2f}" for imu in flipped)
    names = " and ".join(f"IMU {imu}" for imu in flipped)
    turned = (
        f"the specific force of {names} turns against the rates (agreement {agreements}, +1 when the "
        "gyroscope and the accelerometer share one right-handed frame)"
    )
    maps = tuple(MIRROR if imu in flipped else None for imu in (1, 2))
    negation = tuple(-np.eye(3) if imu in flipped else None for imu in (1, 2))
    reflected = {
        f"{kind}{imu}": getattr(trial, f"{kind}{imu}") @ MIRROR for imu in flipped for kind in ("gyr", "acc")
    }
    mirror = trial.replace(**reflected)
    negated = trial.replace(**{f"gyr{imu}": -getattr(trial, f"gyr{imu}") for imu in flipped})
    fix = "the hinge-axis estimate does not mind; if that is not intended, check the signs of the axes"
    undecided = (
        f"{turned}: a left-handed frame, or a gyroscope that counts rotation the other way round; this "
        f"motion fits a hinge either way, so the cross-check cannot tell which; {fix}"
    )
    return (
        FusionInput(
            mirror, maps, maps,
            f"{turned}: a left-handed frame, fused as its mirror image (z axis flipped) and the axes "
            f"mapped back; {fix}",
            undecided,
        ),
        FusionInput(
            negated, (None, None), negation,
            f"{turned}: the gyroscope counts rotation the other way round, so the sensor fusion took "
            f"the rates negated; {fix}",
            undecided,
        ),
        FusionInput(trial, (None, None), (None, None), "", undecided),
    )  # fmt: skip


def mirrored(vector: np.ndarray | None, mirror: np.ndarray | None) -> np.ndarray | None:
    """``vector`` (3,) or rows (K, 3) reflected by ``mirror`` (None: unchanged)."""
    if vector is None or mirror is None:
        return vector
    return np.asarray(vector, dtype=np.float64) @ mirror


#: The screen (:func:`mismatch_suspected`) runs the checks of :func:`mismatch_reasons` on the solver's
#: prepared samples and calls for the full check where any of them comes within these margins of
#: its threshold: agreements within SCREEN_AGREEMENT_MARGIN, rates above SCREEN_RATE_FACTOR of theirs,
#: force spreads below SCREEN_SPREAD_FACTOR times theirs, ...
SCREEN_AGREEMENT_MARGIN = 0.1
SCREEN_RATE_FACTOR = 0.75
SCREEN_SPREAD_FACTOR = 1.5

#: ... and frame maps of at least half the condition within MAX_MAP_DEVIATION + 0.2 of a signed
#: permutation other than +-I.
SCREEN_MAP_CONDITION = 0.5 * MIN_MAP_CONDITION
SCREEN_MAP_DEVIATION = MAX_MAP_DEVIATION + 0.2

#: The screen's sums run over the smoothed samples at about this rate, Hz, or more.
SCREEN_RATE_HZ = 6.0


def mismatch_suspected(signals: np.ndarray, sampling_rate_hz: float) -> bool:
    """Whether :func:`mismatch_reasons` may find gyroscope and accelerometer axes that disagree.

    :func:`frame_screen`'s first answer (see there).
    """
    return frame_screen(signals, sampling_rate_hz)[0]


def frame_screen(signals: np.ndarray, sampling_rate_hz: float) -> tuple[bool, tuple[bool, bool]]:
    """Whether :func:`mismatch_reasons` may find axes that disagree, and which IMUs look left-handed.

    Parameters
    ----------
    signals : ndarray, shape (12, N)
        Rows ``[gyr1, gyr2, acc1, acc2]`` (rad/s, m/s^2) at ``sampling_rate_hz``: the solver's prepared
        samples (band-limited and decimated, biases removed) serve.
    sampling_rate_hz : float

    Returns
    -------
    suspected : bool
        True where any check of :func:`mismatch_reasons` on these samples comes within the screen's
        margins (:data:`SCREEN_AGREEMENT_MARGIN` and the constants after it) of its threshold.
    left_handed : (bool, bool)
        For each IMU, whether its agreement comes within the margin of
        :attr:`FrameAgreement.left_handed` (a mirror image, negated rates, or one flipped axis on
        motion about one axis at a time: the solver tells them apart, ``HingeAxisProblem``).
    """
    block = _block_length(sampling_rate_hz)
    if block > 1:
        n = (signals.shape[1] // block) * block
        signals = signals[:, :n].reshape(signals.shape[0], -1, block).mean(axis=-1)
    rate = sampling_rate_hz / block
    every = max(1, int(rate // SCREEN_RATE_HZ))
    checks = _checks(signals, rate, every=every, min_tilt_rad_s=SCREEN_RATE_FACTOR * MIN_TILT_RATE_RAD_S)
    margin = SCREEN_AGREEMENT_MARGIN
    first, second = (
        a.tilt_rate_rad_s >= SCREEN_RATE_FACTOR * MIN_TILT_RATE_RAD_S
        and a.agreement < LEFT_HANDED_AGREEMENT + margin
        for a in checks.agreements
    )
    return _suspected(checks, margin), (first, second)


def _suspected(checks: _Checks, margin: float) -> bool:
    """:func:`frame_screen`'s first answer from its checks."""
    found = checks.swapped
    if found is not None and all(
        c >= SWAPPED_AGREEMENT - margin and c >= o + SWAPPED_MARGIN - margin
        for o, c in zip(found.own, found.crossed, strict=True)
    ):
        return True
    for agreement, mapped in zip(checks.agreements, checks.maps, strict=True):
        near = _nearest_permutation(
            mapped.matrix,
            mapped.condition,
            min_condition=SCREEN_MAP_CONDITION,
            max_deviation=SCREEN_MAP_DEVIATION,
        )
        if near is not None and abs(np.trace(near)) != 3.0:  # a signed permutation other than +-I
            return True
        if (
            agreement.tilt_rate_rad_s >= SCREEN_RATE_FACTOR * MIN_APART_TILT_RATE_RAD_S
            and agreement.force_spread < SCREEN_SPREAD_FACTOR * MAX_APART_FORCE_SPREAD
            and LEFT_HANDED_AGREEMENT - margin <= agreement.agreement < APART_AGREEMENT + margin
        ):
            return True
    return False
