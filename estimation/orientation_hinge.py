"""The hinge fitted to the relative orientation of two IMUs, with a slowly drifting heading offset.

The model is described in :mod:`estimation.crosscheck` and ``docs/crosscheck.md``: ``R1 j1 =
Rz(delta(t)) R2 j2`` with a piecewise-linear heading offset ``delta(t)``, fitted by Levenberg-Marquardt
from start values of a scan over constant offsets. Split from :mod:`estimation.crosscheck`, which
uses the fit; import it from there.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from estimation.crosscheck_options import OrientationOptions
from estimation.exceptions import HingeAxisError
from estimation.geometry import normalize, tangent_basis
from estimation.least_squares import levenberg_marquardt
from estimation.sensor_orientations import SensorOrientations, _check_orientation_options, options_key

#: Most samples in a fit (long trials are thinned further than ``fit_rate_hz``): bounds memory and time.
MAX_FIT_SAMPLES = 4000

#: Most knots of the heading offset (long trials get a wider knot spacing than ``heading_knot_s``).
MAX_HEADING_KNOTS = 40

#: Grid of constant heading offsets scanned for the start values.
_N_HEADING_GRID = 72

#: Start values kept from the heading scan (local maxima of the top singular value).
_N_STARTS = 3

_EZ = np.array([0.0, 0.0, 1.0])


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
    return _rotate_z_cs(u, np.cos(angle_rad), np.sin(angle_rad))


def _rotate_z_cs(u: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """:func:`_rotate_z` from the cosines and sines of the angles."""
    out = np.empty_like(u)
    out[:, 0] = cos * u[:, 0] - sin * u[:, 1]
    out[:, 1] = sin * u[:, 0] + cos * u[:, 1]
    out[:, 2] = u[:, 2]
    return out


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


#: Default budget of residual evaluations of one fit.
_DEFAULT_MAX_NFEV = 400

#: Relative cost gain per step below which a fit has converged (``scipy.optimize.least_squares``'s).
_FTOL = 1e-8


def _hat_structure(basis: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each row of a hat basis (n, K) as its left knot ``k`` (< K - 1) and the weights of knots k, k + 1.

    Rows of :meth:`_HeadingModel.basis` have at most two neighbouring non-zeros.
    """
    n_knots = basis.shape[1]
    rows = np.arange(basis.shape[0])
    left = np.minimum(np.argmax(basis > 0.0, axis=1), n_knots - 2)
    return left, basis[rows, left], basis[rows, left + 1]


def _hinge_residual(rot1, rot2, basis, j1, j2, penalty, *, fit_axes=True):
    """The fit's residual ``[R1 k1 - Rz(delta) R2 k2 (flattened), penalty D2 delta]``, normal equations.

    The unknowns are ``x = [a1, a2, delta]`` (``k_i = normalise(j_i + T_i a_i)`` with the tangent bases
    ``T_i`` at the start) or only ``delta`` without ``fit_axes``. Returns ``(unpack, model)``:
    ``unpack(x) -> (v1, v2, delta)`` (unnormalised axes) and ``model(x, need_normal)`` as
    :func:`estimation.least_squares.levenberg_marquardt` calls it.
    """
    n, n_knots = basis.shape
    t1, t2 = tangent_basis(j1), tangent_basis(j2)
    offset = 4 if fit_axes else 0
    diff = penalty * np.diff(np.eye(n_knots), n=2, axis=0)  # (n_knots - 2, n_knots); empty for 2 knots
    penalty_normal = diff.T @ diff
    flat1, flat2 = rot1.reshape(3 * n, 3), rot2.reshape(3 * n, 3)
    left, w_left, w_right = _hat_structure(basis)
    right = left + 1

    def unpack(x):
        if fit_axes:
            return j1 + t1 @ x[0:2], j2 + t2 @ x[2:4], x[4:]
        return j1, j2, x

    def model(x, need_normal):
        v1, v2, d = unpack(x)
        k1, k2 = normalize(v1), normalize(v2)
        angle = basis @ d
        cos, sin = np.cos(angle), np.sin(angle)
        u2 = _rotate_z_cs((flat2 @ k2).reshape(n, 3), cos, sin)
        r = (flat1 @ k1).reshape(n, 3) - u2
        pen = diff @ d
        out = np.concatenate([r.ravel(), pen])
        if not need_normal:
            return out, None, None
        # The Jacobian in blocks, never formed: d r_t / d delta_k = g_t basis_tk with g_t = -e_z x u2_t
        # = (u2_y, -u2_x, 0), and for the axes d r_t / d a_1 = R1_t N1, d r_t / d a_2 = -Rz_t R2_t N2
        # (N_i: the tangent map). basis' diag(c) basis is tridiagonal (two hats per sample).
        gx, gy = u2[:, 1], -u2[:, 0]
        c = gx * gx + gy * gy
        jtj = np.zeros((offset + n_knots, offset + n_knots))
        jtr = np.empty(offset + n_knots)
        heading = jtj[offset:, offset:]
        heading[...] = penalty_normal
        heading[np.diag_indices(n_knots)] += np.bincount(left, w_left * w_left * c, n_knots)
        heading[np.diag_indices(n_knots)] += np.bincount(right, w_right * w_right * c, n_knots)
        upper = np.bincount(left, w_left * w_right * c, n_knots)[:-1]
        heading[np.arange(n_knots - 1), np.arange(1, n_knots)] += upper
        heading[np.arange(1, n_knots), np.arange(n_knots - 1)] += upper
        jtr[offset:] = basis.T @ (gx * r[:, 0] + gy * r[:, 1]) + diff.T @ pen
        if fit_axes:
            n1 = (np.eye(3) - np.outer(k1, k1)) @ t1 / np.linalg.norm(v1)
            n2 = (np.eye(3) - np.outer(k2, k2)) @ t2 / np.linalg.norm(v2)
            a = np.empty((n, 3, 4))
            a[:, :, :2] = (flat1 @ n1).reshape(n, 3, 2)
            r2n2 = (flat2 @ n2).reshape(n, 3, 2)
            a[:, 0, 2:] = sin[:, None] * r2n2[:, 1] - cos[:, None] * r2n2[:, 0]
            a[:, 1, 2:] = -sin[:, None] * r2n2[:, 0] - cos[:, None] * r2n2[:, 1]
            a[:, 2, 2:] = -r2n2[:, 2]
            a_flat = a.reshape(3 * n, 4)
            jtj[:4, :4] = a_flat.T @ a_flat
            jtj[4:, :4] = basis.T @ (a[:, 0] * gx[:, None] + a[:, 1] * gy[:, None])
            jtj[:4, 4:] = jtj[4:, :4].T
            jtr[:4] = a_flat.T @ r.ravel()
        return out, jtj, jtr

    return unpack, model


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
    ftol: float = _FTOL,
) -> _HingeFit:
    """Levenberg-Marquardt on ``R1 j1 - Rz(delta) R2 j2`` (axes in tangent coordinates at the start).

    ``ftol``: stop when an accepted step lowers the cost by at most this fraction (and the linear model
    predicts no more).
    """
    n = basis.shape[0]
    unpack, model = _hinge_residual(rot1, rot2, basis, j1, j2, penalty, fit_axes=fit_axes)
    x0 = np.concatenate([np.zeros(4), delta]) if fit_axes else np.array(delta, dtype=np.float64)
    budget = _DEFAULT_MAX_NFEV if max_nfev is None else max_nfev
    x, nfev = levenberg_marquardt(model, x0, max_nfev=budget, ftol=ftol)
    v1, v2, d = unpack(x)
    k1, k2 = normalize(v1), normalize(v2)
    r = _misalignment(rot1, rot2, basis, k1, k2, d)
    cost = float(np.einsum("ij,ij->", r, r))
    return _HingeFit(j1=k1, j2=k2, delta=np.array(d), cost=cost, rms_rad=math.sqrt(cost / n), nfev=nfev)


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
        """``R21(t) = R2' Rz(-delta) R1``: maps IMU-1 coordinates to IMU-2 coordinates, shape (N, 3, 3).

        Built a block of samples at a time (:meth:`SensorOrientations.rotation_chunks`): the result is
        the only (N, 3, 3) array.
        """
        out = np.empty((self.heading_rad.size, 3, 3))
        for block, rot1, rot2 in orientations.rotation_chunks():
            c, s = np.cos(self.heading_rad[block]), np.sin(self.heading_rad[block])
            rz_t = np.zeros((c.size, 3, 3))
            rz_t[:, 0, 0], rz_t[:, 0, 1], rz_t[:, 1, 0], rz_t[:, 1, 1], rz_t[:, 2, 2] = c, s, -s, c, 1.0
            out[block] = np.einsum("nji,njk,nkl->nil", rot2, rz_t, rot1)
        return out

    def relative_rates(self, orientations: SensorOrientations, gyr1: np.ndarray) -> np.ndarray:
        """``R21(t) w1(t)``: rates of IMU 1 (N, 3), rad/s, in IMU-2 coordinates.

        The same as ``einsum("nij,nj->ni", relative_rotation(orientations), gyr1)``, one rotation at a
        time (``R2' (Rz(-delta) (R1 w1))``) and a block of samples at a time: no (N, 3, 3) arrays.
        """
        out = np.empty((self.heading_rad.size, 3))
        for block, rot1, rot2 in orientations.rotation_chunks():
            world = np.einsum("nij,nj->ni", rot1, gyr1[block])
            out[block] = np.einsum("nji,nj->ni", rot2, _rotate_z(world, -self.heading_rad[block]))
        return out

    def window_misalignment(
        self, orientations: SensorOrientations, window_s: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The misalignment at this hinge per window of ``window_s``: medians and mean vectors.

        The misalignment of a sample is ``d = R1 j1 - Rz(delta) R2 j2`` (the fit's own axes and
        heading; every sample counts). Returns the window edges (K + 1,), s, from the first time stamp
        (the last window ends at the last stamp); the median angle of ``d`` per window (K,), degrees;
        and the mean of ``d`` per window in IMU 1's frame (``R1' d``) and in IMU 2's
        (``R2' Rz(-delta) d``), (K, 3) each (chord, about radians). A sensor that turned on its
        segment shows as a step in the mean vector of its own frame.
        """
        n = self.heading_rad.size
        angle = np.empty(n)
        in1, in2 = np.empty((n, 3)), np.empty((n, 3))
        for block, rot1, rot2 in orientations.rotation_chunks():
            heading = self.heading_rad[block]
            chord = rot1 @ self.j1 - _rotate_z(rot2 @ self.j2, heading)
            angle[block] = np.degrees(2.0 * np.arcsin(np.minimum(1.0, 0.5 * np.linalg.norm(chord, axis=1))))
            in1[block] = np.einsum("nji,nj->ni", rot1, chord)
            in2[block] = np.einsum("nji,nj->ni", rot2, _rotate_z(chord, -heading))
        time_s = orientations.time_s
        count = max(1, int((time_s[-1] - time_s[0]) // window_s))
        edges = time_s[0] + window_s * np.arange(count + 1, dtype=np.float64)
        edges[-1] = time_s[-1]
        index = np.minimum(((time_s - time_s[0]) // window_s).astype(np.int64), count - 1)
        order = np.argsort(index, kind="stable")
        splits = np.searchsorted(index[order], np.arange(1, count))
        medians = np.array([np.median(part) for part in np.split(angle[order], splits)])
        sizes = np.bincount(index, minlength=count)[:, None]
        means1 = np.stack([np.bincount(index, in1[:, c], count) for c in range(3)], axis=1) / sizes
        means2 = np.stack([np.bincount(index, in2[:, c], count) for c in range(3)], axis=1) / sizes
        return edges, medians, means1, means2

    def alignment_rms_deg(
        self,
        orientations: SensorOrientations,
        j1: np.ndarray,
        j2: np.ndarray,
        samples: np.ndarray | None = None,
    ) -> float:
        """RMS angle between ``R1 j1`` and ``Rz(delta) R2 j2`` for any axes (this fit's heading), deg.

        ``samples``: boolean mask (N,) of the samples the RMS is taken over (default all; at least one).
        """
        squared = np.empty(self.heading_rad.size)  # squared chord per sample, one block at a time
        for block, rot1, rot2 in orientations.rotation_chunks():
            chord = rot1 @ j1 - _rotate_z(rot2 @ j2, self.heading_rad[block])
            squared[block] = np.einsum("ij,ij->i", chord, chord)
        if samples is not None:
            squared = squared[samples]
        return _angle_of_misalignment(math.sqrt(float(np.mean(squared))))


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
    key = options_key(options)
    if key not in orientations._fits:
        orientations._fits[key] = _fit_hinge(orientations, options)
    return orientations._fits[key]


def _fit_hinge(orientations: SensorOrientations, options: OrientationOptions) -> OrientationHinge:
    """:func:`fit_orientation_hinge` once per orientations and options."""
    thin = _thin_indices(orientations.time_s, options.fit_rate_hz)
    rot1, rot2 = orientations.rotations(thin)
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


def _angle_of_misalignment(rms_chord: float) -> float:
    """Angle in degrees of a chord ``|u - v|`` between unit vectors."""
    return math.degrees(2.0 * math.asin(min(1.0, rms_chord / 2.0)))
