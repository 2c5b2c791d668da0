"""An IMU that moved on its segment during the recording (a strap that slipped, a knock).

The hinge axis is fixed in each sensor's frame only while the sensor stays put on its segment. When
an IMU turns on its segment half-way through, the axis in its frame turns with it, and one fit of the
whole trial gives a compromise: on simulated rigid trials with IMU 2 turned by 10 deg after 40 % of
the recording the estimate lay 3-6 deg from both poses, with a standard deviation that the residuals
had widened to the same size. Nothing said when or why.

At the estimate, the trial's prepared samples are split into a part before and a part after a
candidate row, and each part is fitted on its own moments (THEORY.md section 6: the moments of a part
are the sums over its samples) under the noise model's weights, without the model error the whole fit
estimated from its residuals (a shift inflates that error, and its weights hide the shift). A shift
of the mount shows as a split whose two fits leave at most :data:`MAX_COST_RATIO` of the whole fit's
gyroscope cost (both without the :data:`OUTLIER_FRACTION` of samples that cost most at the whole
fit), with the axis of one sensor at least :data:`MIN_AXIS_Z` combined standard deviations
apart between the two parts and the other's within :data:`MAX_STILL_ANGLE_DEG`. The candidate rows
are the tenths of the trial; from the best one, the row is placed where the summed costs of the two
parts' axes cross (the per-sample costs of the two fits, summed from either end), and both parts are
fitted again there.

Measured with IMU 2 turned by 10 deg after 43 % of the trial (docs/estimation.md, "An IMU that moved
on its segment"): found on 11 of 12 simulated rigid trials (six motions, two seeds), the two parts'
fits leaving 0.005-0.34 of the cost, and on the rigid ``ry`` and ``rz`` development recordings; no
call on 108 simulated rigid, foam and skin trials and 36 windows of the development recordings
without a shift. Soft mounts mostly hide a shift: their own wander leaves most of the cost to both
parts, so it was found in only 2 of 24 simulated foam and skin trials.

Where this finds nothing, the relative orientation can (:func:`orientation_step`, passed to
:func:`find_mount_shift` as its ``step``): at the orientation cross-check's hinge, the misalignment
seen in the moved IMU's own frame steps where it turned. The split of its per-window means that
explains most of their spread places the row, and both parts are fitted there. On the development
recordings with the 10 deg turn it found all six, the foam and ``rx`` recordings included.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from estimation.geometry import axis_angle_deg
from estimation.information import tangent_information
from estimation.moments import Features, Moments, accumulate_moments
from estimation.options import EstimationOptions
from estimation.prepared import PreparedTrial
from estimation.weighting import SampleWeights, sample_weights

#: A split is a shift of the mount when the two parts' fits leave at most this fraction of the whole
#: fit's gyroscope cost (under the same weights).
MAX_COST_RATIO = 0.5

#: ... and one sensor's axis differs between the two parts by at least this many combined standard
#: deviations (Cramer-Rao, each part's own).
MIN_AXIS_Z = 5.0

#: ... while the other sensor's axis agrees between the parts within this angle, degrees: one IMU
#: moved. Where both parts' axes differ for both sensors, the parts fit different motions that each
#: leave a direction undetermined (a planar motion and a tilt of a short protocol, by 20-87 deg), not a
#: shift of the mount.
MAX_STILL_ANGLE_DEG = 2.0

#: The costs compared leave out this fraction of the samples, those that cost most at the whole fit.
OUTLIER_FRACTION = 0.005

#: Candidate splits: these fractions of the trial's prepared samples.
SPLIT_FRACTIONS = tuple(k / 10.0 for k in range(1, 10))

#: Times the row is placed where the two parts' costs cross, and both parts fitted again there.
PLACEMENT_PASSES = 2

#: Neither part may hold less than this fraction of the trial once the row is placed.
MIN_PART_FRACTION = 0.1

#: Fewer prepared samples than this are not split.
MIN_SAMPLES = 200

#: A step in the relative orientation (:func:`orientation_step`) must explain this share of the
#: spread of one frame's per-window mean misalignment (0.76-0.95 with IMU 2 turned by 10 deg on the
#: development recordings, at most 0.39 without a shift) ...
ORIENTATION_EXPLAINED = 0.6

#: ... and be this large, degrees (2.9-8.8 deg with the 10 deg turn, at most 1.4 without).
MIN_ORIENTATION_STEP_DEG = 2.0

#: Least windows on either side of such a step (10 s): on a simulated 12 s foam trial without a
#: shift (six windows), a step after the third window explained more than the threshold.
MIN_STEP_WINDOWS = 5

#: A fit of the axes to moments from a start: ``fit(moments, (j1, j2)) -> (j1, j2)``.
FitFunction = Callable[[Moments, tuple[np.ndarray, np.ndarray]], tuple[np.ndarray, np.ndarray]]


@dataclasses.dataclass(frozen=True)
class MountShift:
    """Where an IMU moved on its segment, and the axes of the two parts of the trial.

    Attributes
    ----------
    row : int
        First row of the trial after the shift.
    time_s : float
        Time stamp of that row on the trial's clock, s.
    angle_deg : tuple of 2 floats
        Angle between the two parts' axes, j1 and j2, degrees.
    axis_z : tuple of 2 floats
        Those angles over the two parts' combined standard deviations (dimensionless).
    cost_ratio : float
        Gyroscope cost of the two parts' fits over the whole fit's, under the same weights.
    before_j1, before_j2, after_j1, after_j2 : ndarray, shape (3,)
        Unit axes fitted to the rows before and from ``row`` on, each in its sensor's frame.
    evidence : str
        ``"gyroscope cost"`` (the parts' fits) or ``"relative
        orientation"`` (a step of the cross-check's misalignment, :func:`orientation_step`).
    moved_imu : int or None
        The IMU the relative orientation shows turned (None: decided by :attr:`axis_z`).
    """

    row: int
    time_s: float
    angle_deg: tuple[float, float]
    axis_z: tuple[float, float]
    cost_ratio: float
    before_j1: np.ndarray
    before_j2: np.ndarray
    after_j1: np.ndarray
    after_j2: np.ndarray
    evidence: str = "gyroscope cost"
    moved_imu: int | None = None

    @property
    def moved(self) -> int:
        """The IMU (1 or 2) that moved.

        The one the relative orientation shows, otherwise the one whose axis turned by more combined
        stds.
        """
        if self.moved_imu is not None:
            return self.moved_imu
        return 1 if self.axis_z[0] >= self.axis_z[1] else 2

    def kept_rows(self, n_samples: int) -> tuple[int, int]:
        """``(start, stop)`` of the longer part, the one the estimate fits."""
        return (self.row, n_samples) if n_samples - self.row >= self.row else (0, self.row)

    def to_dict(self) -> dict:
        """JSON-ready fields (axes as lists)."""
        return {
            "row": self.row,
            "time_s": self.time_s,
            "angle_deg": list(self.angle_deg),
            "axis_z": list(self.axis_z),
            "cost_ratio": self.cost_ratio,
            "before_j1": self.before_j1.tolist(),
            "before_j2": self.before_j2.tolist(),
            "after_j1": self.after_j1.tolist(),
            "after_j2": self.after_j2.tolist(),
            "evidence": self.evidence,
            "moved": self.moved,
        }


@dataclasses.dataclass(frozen=True)
class _Split:
    """Fits of the two parts of the prepared samples at prepared row ``k``."""

    k: int
    axes: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
    moments: tuple[Moments, Moments]
    cost_ratio: float


def find_mount_shift(
    data: PreparedTrial,
    opts: EstimationOptions,
    axes: tuple[np.ndarray, np.ndarray],
    fit: FitFunction,
    time_s: np.ndarray,
    step: tuple[int, int, int] | None = None,
) -> MountShift | None:
    """A shift of an IMU on its segment (module docstring); None without one.

    Parameters
    ----------
    data : PreparedTrial
        The whole trial, prepared (not thinned; no samples left out for saturation).
    opts : EstimationOptions
        The options of the fit; the weights are those of their noise model at ``axes``, without the
        model error the fit estimated from its residuals (a shift of the mount inflates it, and its
        weights then hide the shift).
    axes : (j1, j2)
        The whole fit's unit axes, each in its sensor's frame.
    fit : callable
        ``fit(moments, start) -> (j1, j2)``: the axes that minimise the objective of ``moments``, from
        ``start``.
    time_s : ndarray, shape (N,)
        The trial's time stamps, s (prepared sample ``i`` is the trial's row ``i * data.decimation``).
    step : (k, imu, reach), optional
        A step the relative orientation shows (:func:`orientation_step`): at prepared row ``k``,
        IMU ``imu`` turned, placed to within ``reach`` prepared rows. Where the parts' gyroscope
        fits find no shift, this one is fitted (:func:`_orientation_shift`).
    """
    prepared = _whole_fit(data, opts, axes, fit)
    if prepared is None:
        return None
    found = _gyroscope_shift(data, prepared, fit, time_s)
    if found is None and step is not None:
        found = _orientation_shift(data, prepared, fit, time_s, *step)
    return found


def _gyroscope_shift(
    data: PreparedTrial, prepared, fit: FitFunction, time_s: np.ndarray
) -> MountShift | None:
    """The shift the parts' gyroscope fits show, tried at the tenths and placed where their costs cross."""
    n = data.features.n_samples
    weights, axes, whole, counted = prepared
    splits = [_split(data, weights, int(round(f * n)), axes, fit, whole, counted) for f in SPLIT_FRACTIONS]
    placed = min(splits, key=lambda s: s.cost_ratio)
    for _ in range(PLACEMENT_PASSES):
        k = _crossing(data, weights, placed.axes)
        if k == placed.k:
            break
        if min(k, n - k) < MIN_PART_FRACTION * n:
            return None
        placed = _split(data, weights, k, axes, fit, whole, counted)
    if placed.cost_ratio > MAX_COST_RATIO or min(placed.k, n - placed.k) < MIN_PART_FRACTION * n:
        return None
    found = _shift(data, placed, time_s)
    if found is None:
        return None
    moved = found.moved - 1
    if found.axis_z[moved] < MIN_AXIS_Z or found.angle_deg[1 - moved] > MAX_STILL_ANGLE_DEG:
        return None
    return found


def _orientation_shift(
    data: PreparedTrial, prepared, fit: FitFunction, time_s: np.ndarray, k: int, moved: int, reach: int
) -> MountShift | None:
    """The shift of IMU ``moved`` the relative orientation places at prepared row ``k``.

    Both parts fitted as for the gyroscope test, without its tests of the cost and the axes (the
    step in the orientation is the evidence; on soft mounts the gyroscope cost hides a shift). The
    row moves to where the parts' summed costs cross when that lies within ``reach`` prepared rows
    (the orientation's window). None where a part would hold less than :data:`MIN_PART_FRACTION` of
    the trial.
    """
    n = data.features.n_samples
    if min(k, n - k) < MIN_PART_FRACTION * n:
        return None
    weights, axes, whole, counted = prepared
    placed = _split(data, weights, k, axes, fit, whole, counted)
    # The orientation places the step to a window; the parts' costs cross within it.
    crossed = _crossing(data, weights, placed.axes)
    if crossed != k and abs(crossed - k) <= reach and min(crossed, n - crossed) >= MIN_PART_FRACTION * n:
        placed = _split(data, weights, crossed, axes, fit, whole, counted)
    found = _shift(data, placed, time_s)
    if found is None:
        return None
    return dataclasses.replace(found, evidence="relative orientation", moved_imu=int(moved))


def orientation_step(
    edges_s: np.ndarray, means1: np.ndarray, means2: np.ndarray
) -> tuple[float, int, float, float] | None:
    """A step in the mean misalignment vector of one IMU's frame: where, which IMU, how clear, how big.

    For each IMU, the split of its frame's per-window mean misalignment
    (:attr:`CrossCheck.window_misalignment_imu1`, ``..._imu2``) into two parts of at least
    :data:`MIN_STEP_WINDOWS` windows that explains the largest share of their spread about the mean
    (``k (K - k) / K |mean_before - mean_after|^2`` over the total). The IMU whose frame explains
    more is the one that turned. Returns ``(time_s, imu, explained, step_deg)``: the first window
    edge after the step, s; 1 or 2; the share; the angle of ``|mean_before - mean_after|``, degrees.
    None where the share is below :data:`ORIENTATION_EXPLAINED` or the step below
    :data:`MIN_ORIENTATION_STEP_DEG`.
    """
    best = None
    for imu, means in ((1, np.asarray(means1, float)), (2, np.asarray(means2, float))):
        count = means.shape[0]
        if count < 2 * MIN_STEP_WINDOWS:
            return None
        total = float(np.sum((means - means.mean(axis=0)) ** 2))
        if not total > 0.0:
            continue
        sums = np.cumsum(means, axis=0)
        k = np.arange(MIN_STEP_WINDOWS, count - MIN_STEP_WINDOWS + 1)
        before = sums[k - 1] / k[:, None]
        after = (sums[-1] - sums[k - 1]) / (count - k)[:, None]
        gap = np.sum((before - after) ** 2, axis=1)
        score = k * (count - k) / count * gap
        i = int(np.argmax(score))
        found = (float(score[i] / total), imu, int(k[i]), float(np.degrees(np.sqrt(gap[i]))))
        if best is None or found[0] > best[0]:
            best = found
    if best is None:
        return None
    explained, imu, k, step = best
    if explained < ORIENTATION_EXPLAINED or step < MIN_ORIENTATION_STEP_DEG:
        return None
    return float(edges_s[k]), imu, explained, step


def _whole_fit(
    data: PreparedTrial, opts: EstimationOptions, axes: tuple[np.ndarray, np.ndarray], fit: FitFunction
):
    """The whole trial fitted again under the noise model's weights: ``(weights, axes, cost, counted)``.

    The costs compared leave out the few samples that cost most at the whole fit (a knock, a glitch
    the despiking left): on the rigid ``rz`` recording five samples held 39 % of the cost. None where
    the trial is too short, saturated values were left out, or it was thinned.
    """
    n = data.features.n_samples
    if n < MIN_SAMPLES or data.saturation is not None or data.step != 1:
        return None
    noise = dataclasses.replace(data.noise, gyr_relative_error=opts.noise.gyr_relative_error)
    weights = sample_weights(dataclasses.replace(data, noise=noise), axes, opts)
    moments = _part_moments(data, weights, 0, n, axes)
    axes = fit(moments, axes)
    costs = _sample_costs(data, weights, axes)
    counted = costs <= np.quantile(costs, 1.0 - OUTLIER_FRACTION)
    whole = float(costs[counted].sum())
    if not whole > 0.0:
        return None
    return weights, axes, whole, counted


def _shift(data: PreparedTrial, placed: _Split, time_s: np.ndarray) -> MountShift | None:
    """The :class:`MountShift` of a split: the parts' axes, their angles and stds (None without)."""
    (b1, b2), (a1, a2) = placed.axes
    angles = (axis_angle_deg(b1, a1), axis_angle_deg(b2, a2))
    stds = [
        tangent_information(moments, *part).axis_std_deg()
        for moments, part in zip(placed.moments, placed.axes, strict=True)
    ]
    if stds[0] is None or stds[1] is None:
        return None
    z = tuple(float(angles[i] / np.hypot(stds[0][i], stds[1][i])) for i in range(2))
    row = placed.k * data.decimation
    return MountShift(
        row=row,
        time_s=float(time_s[row]),
        angle_deg=(float(angles[0]), float(angles[1])),
        axis_z=(z[0], z[1]),
        cost_ratio=float(placed.cost_ratio),
        before_j1=b1,
        before_j2=b2,
        after_j1=a1,
        after_j2=a2,
    )


def _part_moments(
    data: PreparedTrial, weights: SampleWeights, start: int, stop: int, center: tuple[np.ndarray, np.ndarray]
) -> Moments:
    """Moments of the prepared samples ``start:stop`` under ``weights``."""
    part = slice(start, stop)
    return accumulate_moments(
        _part_features(data, part),
        weights.gyro[part],
        weights.acc[part],
        center,
        gyr_noise_var=data.noise.gyr_noise_rad_s**2,
        correction_weight=weights.correction[part],
    )


def _split(
    data: PreparedTrial,
    weights: SampleWeights,
    k: int,
    axes: tuple[np.ndarray, np.ndarray],
    fit: FitFunction,
    whole: float,
    counted: np.ndarray,
) -> _Split:
    """Both parts at prepared row ``k`` fitted from the whole fit's axes; ``counted`` samples compared."""
    n = data.features.n_samples
    fitted, moments, cost = [], [], 0.0
    for start, stop in ((0, k), (k, n)):
        part = _part_moments(data, weights, start, stop, axes)
        j = fit(part, axes)
        fitted.append(j)
        moments.append(part)
        cost += float(_sample_costs(data, weights, j, start, stop)[counted[start:stop]].sum())
    return _Split(k, (fitted[0], fitted[1]), (moments[0], moments[1]), cost / whole)


def _sample_costs(
    data: PreparedTrial,
    weights: SampleWeights,
    axes: tuple[np.ndarray, np.ndarray],
    start: int = 0,
    stop: int | None = None,
) -> np.ndarray:
    """Weighted squared gyroscope residual of the prepared samples ``start:stop`` at ``axes``."""
    part = slice(start, stop)
    return weights.gyro[part] * _part_features(data, part).residuals(*axes)[0] ** 2


def _part_features(data: PreparedTrial, part: slice) -> Features:
    """The features of the prepared samples ``part`` (views, no copy)."""
    return Features(stacked=data.features.stacked[:, part], acc=data.features.acc[:, part])


def _crossing(
    data: PreparedTrial,
    weights: SampleWeights,
    axes: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
) -> int:
    """The prepared row that minimises the cost of the first axes before it plus the second's after."""
    before, after = _sample_costs(data, weights, axes[0]), _sample_costs(data, weights, axes[1])
    # total(k) = sum(before[:k]) + sum(after[k:]), k = 0 .. n
    total = np.concatenate([[0.0], np.cumsum(before - after)]) + after.sum()
    return int(np.argmin(total))
