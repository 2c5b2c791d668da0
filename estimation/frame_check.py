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
hinge quality therefore fuse two copies (:func:`fusion_inputs`): the mirror image (its z axis
flipped, the axes mapped back; angles, residuals and rates do not change under the reflection) and
the rates negated, and keep the one whose relative orientation fits a hinge better. The mirror image
of a gyroscope with the opposite sign is not a sensor of the same world as the other IMU: on the
development recordings it left 14-27 deg of hinge residual, the negated rates their usual 0.1-3 deg.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from estimation.geometry import cross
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
    """Centred moving average of ``width`` samples along the rows (the ends shortened)."""
    if width <= 1:
        return np.asarray(x, dtype=np.float64)
    sums = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
    return (sums[width:] - sums[:-width]) / width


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
    block = _block_length(sampling_rate_hz)
    return _agreement(_block_means(gyr, block), _block_means(acc, block), sampling_rate_hz / block)


def trial_frame_agreements(trial: Trial) -> tuple[FrameAgreement, FrameAgreement]:
    """:func:`frame_agreement` of both IMUs of a trial, with one pass over its samples."""
    (g1, a1), (g2, a2), rate = _trial_block_means(trial)
    return _agreement(g1, a1, rate), _agreement(g2, a2, rate)


def _trial_block_means(trial: Trial):
    """Block means of both IMUs' rates and specific force, ``((gyr1, acc1), (gyr2, acc2), rate_hz)``."""
    block = _block_length(trial.sampling_rate_hz)
    stacked = trial.stacked_signals  # [gyr1, gyr2, acc1, acc2], C-contiguous (N, 12)
    n = (stacked.shape[0] // block) * block
    # Block sums of all 12 columns as one matrix product over contiguous rows of `block` samples.
    summing = np.tile(np.eye(12), (block, 1)) / block
    means = stacked[:n].reshape(-1, block * 12) @ summing
    rate = trial.sampling_rate_hz / block
    return (means[:, 0:3], means[:, 6:9]), (means[:, 3:6], means[:, 9:12]), rate


def _block_length(sampling_rate_hz: float) -> int:
    return max(1, int(round(BLOCK_S * sampling_rate_hz)))


def _kinematics(gyr: np.ndarray, acc: np.ndarray, rate: float, least: int):
    """Smoothed rates ``w``, specific force ``f`` and ``df/dt`` from block means at ``rate`` Hz.

    None when fewer than ``least`` smoothed samples are left.
    """
    width = max(1, int(round(SMOOTHING_S * rate)))
    w, f = _smoothed(_smoothed(gyr, width), width), _smoothed(_smoothed(acc, width), width)
    if f.shape[0] < least:
        return None
    return w, f, np.gradient(f, 1.0 / rate, axis=0)


def _agreement(gyr: np.ndarray, acc: np.ndarray, rate: float) -> FrameAgreement:
    """:func:`frame_agreement` of block means at ``rate`` Hz."""
    smoothed = _kinematics(gyr, acc, rate, least=3)
    if smoothed is None:
        return FrameAgreement(agreement=float("nan"), tilt_rate_rad_s=0.0)
    w, f, change = smoothed
    turning = cross(f, w)
    power = float(np.sum(turning * turning))
    norms = np.maximum(np.einsum("ij,ij->i", f, f), np.finfo(float).tiny)
    tilt = float(np.sqrt(np.mean(np.einsum("ij,ij->i", turning, turning) / norms)))
    agreement = float(np.sum(change * turning) / power) if power > 0.0 else float("nan")
    spread = float(np.std(np.sqrt(norms)) / GRAVITY_M_S2)
    return FrameAgreement(agreement=agreement, tilt_rate_rad_s=tilt, force_spread=spread)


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
    block = _block_length(sampling_rate_hz)
    return _frame_map(_block_means(gyr, block), _block_means(acc, block), sampling_rate_hz / block)


def trial_frame_maps(trial: Trial) -> tuple[FrameMap, FrameMap]:
    """:func:`frame_map` of both IMUs of a trial, with one pass over its samples."""
    (g1, a1), (g2, a2), rate = _trial_block_means(trial)
    return _frame_map(g1, a1, rate), _frame_map(g2, a2, rate)


def _frame_map(gyr: np.ndarray, acc: np.ndarray, rate: float) -> FrameMap:
    """:func:`frame_map` of block means at ``rate`` Hz."""
    smoothed = _kinematics(gyr, acc, rate, least=9)
    if smoothed is None:
        return FrameMap(matrix=np.full((3, 3), np.nan), condition=0.0, permutation=None)
    w, f, change = smoothed
    # (f x (M w))_i = sum_jk S(f)_ij M_jk w_k with S(f) the cross-product matrix of f: linear in M.
    skew = np.zeros((f.shape[0], 3, 3))
    skew[:, 0, 1], skew[:, 0, 2] = -f[:, 2], f[:, 1]
    skew[:, 1, 0], skew[:, 1, 2] = f[:, 2], -f[:, 0]
    skew[:, 2, 0], skew[:, 2, 1] = -f[:, 1], f[:, 0]
    design = np.einsum("nij,nk->nijk", skew, w).reshape(-1, 9)
    solution, _, _, singular = np.linalg.lstsq(design, change.reshape(-1), rcond=None)
    matrix = solution.reshape(3, 3)
    condition = float(singular[-1] / singular[0]) if singular.size == 9 and singular[0] > 0 else 0.0
    return FrameMap(matrix=matrix, condition=condition, permutation=_nearest_permutation(matrix, condition))


def _nearest_permutation(matrix: np.ndarray, condition: float) -> np.ndarray | None:
    """The signed permutation within ``MAX_MAP_DEVIATION`` of ``matrix`` (None if none, or ill-posed)."""
    if not (condition >= MIN_MAP_CONDITION and np.all(np.isfinite(matrix))):
        return None
    columns = np.argmax(np.abs(matrix), axis=1)
    if len(set(columns.tolist())) != 3:
        return None
    permutation = np.zeros((3, 3))
    permutation[np.arange(3), columns] = np.sign(matrix[np.arange(3), columns])
    return permutation if np.max(np.abs(matrix - permutation)) <= MAX_MAP_DEVIATION else None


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
    return _swapped(*_trial_block_means(trial))


def _swapped(imu1, imu2, rate: float) -> SwappedGyroscopes | None:
    """:func:`swapped_gyroscopes` of block means ``(gyr, acc)`` of each IMU at ``rate`` Hz."""
    (g1, a1), (g2, a2) = imu1, imu2
    own = (_agreement(g1, a1, rate), _agreement(g2, a2, rate))
    crossed = (_agreement(g2, a1, rate), _agreement(g1, a2, rate))
    if min(a.tilt_rate_rad_s for a in own) < MIN_TILT_RATE_RAD_S:
        return None
    return SwappedGyroscopes(
        own=(own[0].agreement, own[1].agreement), crossed=(crossed[0].agreement, crossed[1].agreement)
    )


def mismatch_reasons(trial: Trial) -> tuple[str, ...]:
    """Reasons for gyroscope and accelerometer axes that disagree, from one pass over the trial.

    Gyroscope columns exchanged between the IMUs (:func:`swapped_gyroscopes`; then each IMU's frame
    map would describe the other's rates), else each IMU whose frame map is a signed permutation
    other than the identity (:func:`trial_frame_maps`), or whose map the motion does not determine
    while its specific force turns apart from its rates (:attr:`FrameAgreement.turns_apart`). A
    left-handed frame is not a mismatch.
    """
    (g1, a1), (g2, a2), rate = _trial_block_means(trial)
    exchanged = _swapped((g1, a1), (g2, a2), rate)
    if exchanged is not None and exchanged.swapped:
        return (swapped_reason(exchanged),)
    reasons = []
    for imu, (gyr, acc) in enumerate(((g1, a1), (g2, a2)), start=1):
        mapped = _frame_map(gyr, acc, rate)
        if mapped.mismatched:
            reasons.append(mismatch_reason(imu, mapped))
        elif mapped.permutation is None:
            agreement = _agreement(gyr, acc, rate)
            if agreement.turns_apart:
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
        What to say when both copies fit a hinge alike (:func:`fusion_inputs`; empty for the trial).
    """

    trial: Trial
    axis_maps: tuple[np.ndarray | None, np.ndarray | None]
    rate_maps: tuple[np.ndarray | None, np.ndarray | None]
    note: str = ""
    undecided_note: str = ""


def fusion_inputs(trial: Trial) -> tuple[FusionInput, ...]:
    """The trial as a sensor fusion can integrate it: itself, or two candidate copies.

    Both frames right-handed (or undetermined): the trial itself. Otherwise the IMUs whose specific
    force turns against their rates (:func:`frame_agreement`) explain it one of two ways, which their
    own data cannot tell apart: a left-handed frame, fused as its mirror image (:data:`MIRROR` on
    rates and specific force, the axes mapped back), or a gyroscope that counts rotation the other
    way round, fused with its rates negated (the axes unchanged). The caller fuses both and keeps the
    one whose relative orientation fits a hinge better; motions that fit a hinge either way (one
    segment rotating at a time, planar motion: 0.05-0.09 deg of hinge residual for both on simulated
    ``sequential_tilted`` and ``vertical_plane``, against 0.1 and 13-17 deg on ``random_3d`` and
    ``static_poses``) get the ``undecided_note``.

    Returns
    -------
    tuple of FusionInput
        One entry, or two (the mirror image first).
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
    )  # fmt: skip


def mirrored(vector: np.ndarray | None, mirror: np.ndarray | None) -> np.ndarray | None:
    """``vector`` (3,) or rows (K, 3) reflected by ``mirror`` (None: unchanged)."""
    if vector is None or mirror is None:
        return vector
    return np.asarray(vector, dtype=np.float64) @ mirror
