"""Fisher information of axes and joint position under the exact accelerometer constraint.

The parameter is ``x = [j1, j2, o1, o2, c]`` (13 numbers) on the manifold cut out by
``|j1| = |j2| = 1`` and the gauge ``j1'o1 + j2'o2 = 0`` (docs/theory.md section 2, exact constraint, with the
sign of :mod:`estimation.joint_position`). Its tangent space is spanned by ten coordinates:

* ``d1, d2`` (rad): each axis turns along its two tangent directions ``T_i`` (as in
  :mod:`estimation.information`); the gauge is kept by moving the position along
  ``n = [j1, j2] / sqrt2`` by ``-(o1'T1 d1 + o2'T2 d2) / sqrt2``;
* ``c`` (m/s^2): the constant offset of the exact residual, a nuisance parameter;
* ``eta`` (m, five numbers): the position along an orthonormal basis ``Q`` of the complement of ``n``
  in ``R^6`` (``[o1, o2]``). These are the physical directions: ``o1`` and ``o2`` perpendicular to
  their axes (two each) and the along-axis separation ``(j1, -j2) / sqrt2`` of the two points, which
  the constraint sees through the centripetal term ``-|w_i x j_i|^2``. The common along-axis shift
  ``n`` leaves the residual unchanged exactly where the gyroscope constraint holds
  (``j1'K1 j1 = -|w1 x j1|^2 = j2'K2 j2``), which is why the gauge fixes it.

The observed information is half the Hessian of the Lagrangian of the weighted objective (``-2 log L``,
weights ``1 / variance``) on that tangent space, as :func:`estimation.information.tangent_information`
does for the axes alone; for small residuals it equals ``J'WJ``. The Schur complement over the axes and
the offset gives the position's own information (m^-2, one unit for all five directions, so its
eigenvalues are comparable); over the position and the offset, the axes' information (rad^-2).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from estimation.geometry import tangent_basis

#: Joint-position verdicts.
POSITION_IDENTIFIED = "identified"
POSITION_PARTLY_IDENTIFIED = "partly_identified"
POSITION_NOT_IDENTIFIABLE = "not_identifiable"

#: A position standard deviation above this is reported as None (no information), m.
MAX_REPORTED_STD_M = 10.0

#: Eigenvalues of the position information are floored here before inversion, m^-2 (a 1 km std):
#: directions without information then come out with standard deviations far above
#: :data:`MAX_REPORTED_STD_M`.
MIN_POSITION_EIGENVALUE_M2 = 1e-6


@dataclasses.dataclass(frozen=True)
class JointInformation:
    """Information of the joint position and the axes under the exact model, and the verdict.

    Attributes
    ----------
    fisher : ndarray, shape (10, 10) or (9, 9)
        Observed information in the tangent coordinates ``[d1, d2, c, eta]`` (rad, m/s^2, m); without
        ``c`` when the offset sits at its bound (then it is held fixed).
    position_fisher : ndarray, shape (5, 5)
        Information of ``eta`` after the Schur complement over axes and offset, m^-2.
    position_eigenvalues : ndarray, shape (5,)
        Its eigenvalues, ascending, m^-2.
    position_directions : ndarray, shape (6, 5)
        Matching directions in ``[o1, o2]`` space (unit columns; o1 in IMU 1 frame, o2 in IMU 2 frame).
    o1_std_m, o2_std_m : ndarray, shape (2,)
        Cramer-Rao standard deviations of ``o_i`` along the two principal directions perpendicular to
        its axis (largest first), m; NaN where no information (above :data:`MAX_REPORTED_STD_M`).
    o1_directions, o2_directions : ndarray, shape (3, 2)
        Those principal directions (columns), each in its sensor's frame.
    o1_covariance_m2, o2_covariance_m2 : ndarray, shape (3, 3)
        Covariance of ``o_i`` projected perpendicular to its axis, m^2 (axes and offset marginalised).
    axis_std_deg : tuple of 2 floats or None
        Cramer-Rao bound on the angle error of j1 and j2 under the exact model (position and offset
        marginalised), degrees; None when the axes' information is singular.
    lever_excitation_s2 : tuple of 2 floats
        RMS over samples of ``|K_i' j_i|``, the coefficient of ``o_i`` in the residual, 1/s^2: how much
        the motion accelerates points off the axis (zero for rotation about the axis alone).
    max_std_m : float
        Standard deviation up to which a direction counts as identified, m.
    verdict : str
        ``"identified"`` (both centres known to ``max_std_m`` in all directions perpendicular to their
        axes), ``"partly_identified"`` (some of those directions) or ``"not_identifiable"`` (none).
    message : str
        The verdict in words, with numbers.
    """

    fisher: np.ndarray
    position_fisher: np.ndarray
    position_eigenvalues: np.ndarray
    position_directions: np.ndarray
    o1_std_m: np.ndarray
    o2_std_m: np.ndarray
    o1_directions: np.ndarray
    o2_directions: np.ndarray
    o1_covariance_m2: np.ndarray
    o2_covariance_m2: np.ndarray
    axis_std_deg: tuple[float, float] | None
    lever_excitation_s2: tuple[float, float]
    max_std_m: float
    verdict: str
    message: str

    def perpendicular_std_m(self, sensor: int) -> float | None:
        """Root of the trace of ``o_i``'s perpendicular covariance (sensor 1 or 2), m; None if unknown.

        Parameters
        ----------
        sensor : int
            1 for the joint centre ``o1`` in the frame of IMU 1, 2 for ``o2`` in the frame of IMU 2 (any
            value other than 1 reads IMU 2).

        Returns
        -------
        float or None
            ``sqrt(sum(o_i_std_m**2))``, m; None when a perpendicular direction has no information
            (a NaN in ``o1_std_m`` / ``o2_std_m``).
        """
        stds = self.o1_std_m if sensor == 1 else self.o2_std_m
        if not np.all(np.isfinite(stds)):
            return None
        return float(np.sqrt(np.sum(stds**2)))

    def summary(self) -> str:
        """A short report for people."""
        axis = (
            "none (singular)"
            if self.axis_std_deg is None
            else f"j1 {self.axis_std_deg[0]:.3g} deg, j2 {self.axis_std_deg[1]:.3g} deg"
        )
        return "\n".join(
            [
                f"Joint position: {self.verdict}: {self.message}",
                "  position information eigenvalues: "
                f"{np.array2string(self.position_eigenvalues, precision=3)} m^-2",
                f"  axes under the exact model: {axis} (1 sigma)",
                f"  lever-arm excitation |K'j| RMS: {self.lever_excitation_s2[0]:.3g} / "
                f"{self.lever_excitation_s2[1]:.3g} 1/s^2",
            ]
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values (NaN standard deviations become None)."""

        def clean(values: np.ndarray) -> list:
            return [float(v) if np.isfinite(v) else None for v in np.asarray(values).ravel()]

        return {
            "fisher": self.fisher.tolist(),
            "position_fisher": self.position_fisher.tolist(),
            "position_eigenvalues": self.position_eigenvalues.tolist(),
            "position_directions": self.position_directions.tolist(),
            "o1_std_m": clean(self.o1_std_m),
            "o2_std_m": clean(self.o2_std_m),
            "o1_directions": self.o1_directions.tolist(),
            "o2_directions": self.o2_directions.tolist(),
            "o1_covariance_m2": self.o1_covariance_m2.tolist(),
            "o2_covariance_m2": self.o2_covariance_m2.tolist(),
            "axis_std_deg": None if self.axis_std_deg is None else list(self.axis_std_deg),
            "lever_excitation_s2": list(self.lever_excitation_s2),
            "max_std_m": self.max_std_m,
            "verdict": self.verdict,
            "message": self.message,
        }


def tangent_coordinates(x: np.ndarray, offset_free: bool) -> np.ndarray:
    """Basis ``B`` (13 x 10; 13 x 9 without the offset) of the constraint manifold's tangent space.

    Columns: ``d1`` (2), ``d2`` (2), ``c`` (if free), ``eta`` (5); see the module docstring.
    """
    j1, j2, o1, o2 = x[0:3], x[3:6], x[6:9], x[9:12]
    normal = np.concatenate([j1, j2]) / np.sqrt(2.0)
    # Orthonormal complement of the gauge direction in [o1, o2].
    q_full = np.linalg.svd(np.eye(6) - np.outer(normal, normal))[0]
    q = q_full[:, :5]
    columns = []
    for block, j, o in ((slice(0, 3), j1, o1), (slice(3, 6), j2, o2)):
        t = tangent_basis(j)
        for k in range(2):
            col = np.zeros(13)
            col[block] = t[:, k]
            col[6:12] = -normal * float(o @ t[:, k]) / np.sqrt(2.0)
            columns.append(col)
    if offset_free:
        col = np.zeros(13)
        col[12] = 1.0
        columns.append(col)
    for k in range(5):
        col = np.zeros(13)
        col[6:12] = q[:, k]
        columns.append(col)
    return np.column_stack(columns)


def lagrangian_hessian(x: np.ndarray, gradient: np.ndarray, hessian: np.ndarray) -> np.ndarray:
    """Hessian of the Lagrangian of ``f`` with the norm and gauge constraints at ``x`` (13 x 13).

    The multipliers solve ``grad f = Jg' lambda`` in least squares (they are exact at a KKT point).
    """
    j1, j2, o1, o2 = x[0:3], x[3:6], x[6:9], x[9:12]
    jac = np.zeros((3, 13))
    jac[0, 0:3] = 2.0 * j1
    jac[1, 3:6] = 2.0 * j2
    jac[2, 0:3], jac[2, 3:6], jac[2, 6:9], jac[2, 9:12] = o1, o2, j1, j2
    multipliers = np.linalg.lstsq(jac.T, gradient, rcond=None)[0]
    out = np.array(hessian, dtype=np.float64)
    out[0:3, 0:3] -= 2.0 * multipliers[0] * np.eye(3)
    out[3:6, 3:6] -= 2.0 * multipliers[1] * np.eye(3)
    for a, b in ((slice(0, 3), slice(6, 9)), (slice(3, 6), slice(9, 12))):
        out[a, b] -= multipliers[2] * np.eye(3)
        out[b, a] -= multipliers[2] * np.eye(3)
    return 0.5 * (out + out.T)


def _schur(fisher: np.ndarray, keep: np.ndarray) -> np.ndarray | None:
    """Information of the ``keep`` coordinates with the others marginalised; None if those are singular."""
    other = ~keep
    a = fisher[np.ix_(keep, keep)]
    if not np.any(other):
        return a
    b = fisher[np.ix_(keep, other)]
    c = fisher[np.ix_(other, other)]
    evals = np.linalg.eigvalsh(c)
    if evals[0] <= 1e-12 * max(evals[-1], np.finfo(float).tiny):
        return None
    out = a - b @ np.linalg.solve(c, b.T)
    return 0.5 * (out + out.T)


def _perpendicular(covariance: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Projected covariance, the two principal stds (largest first, NaN above the cap) and directions."""
    p = np.eye(3) - np.outer(j, j)
    projected = p @ covariance @ p
    projected = 0.5 * (projected + projected.T)
    evals, evecs = np.linalg.eigh(projected)
    stds = np.sqrt(np.maximum(evals[::-1][:2], 0.0))
    stds = np.where(stds <= MAX_REPORTED_STD_M, stds, np.nan)
    return projected, stds, evecs[:, ::-1][:, :2]


def _message(
    verdict: str, o1_std: np.ndarray, o2_std: np.ndarray, d1: np.ndarray, d2: np.ndarray, lever, max_std_m
) -> str:
    def mm(values: np.ndarray) -> str:
        return "/".join("unknown" if not np.isfinite(v) else f"{1e3 * v:.2g}" for v in values)

    stds = f"o1 to {mm(o1_std)} mm, o2 to {mm(o2_std)} mm"
    if verdict == POSITION_IDENTIFIED:
        return f"joint centre identifiable in all directions perpendicular to the axis ({stds}, 1 sigma)"
    if verdict == POSITION_NOT_IDENTIFIABLE:
        return (
            f"joint centre not identifiable: no direction is known to {1e3 * max_std_m:.3g} mm ({stds}); "
            f"the motion gives little lever-arm information (|K'j| RMS {lever[0]:.3g} / {lever[1]:.3g} "
            "1/s^2): rotate the segments about axes other than the hinge (swing the whole limb) or "
            "move faster"
        )
    parts = []
    for name, frame, stds_i, dirs in (("o1", "IMU 1", o1_std, d1), ("o2", "IMU 2", o2_std, d2)):
        good = np.isfinite(stds_i) & (stds_i <= max_std_m)
        if good.all():
            parts.append(f"{name} in both perpendicular directions")
        elif good.any():
            u = dirs[:, int(np.argmax(good))]
            parts.append(f"{name} only along [{u[0]:.2f}, {u[1]:.2f}, {u[2]:.2f}] ({frame} frame)")
        else:
            parts.append(f"{name} in no direction")
    return (
        f"joint centre partly identifiable to {1e3 * max_std_m:.3g} mm: {'; '.join(parts)} ({stds}); "
        "add rotations of the whole limb about other axes"
    )


def joint_information(
    x: np.ndarray,
    gradient: np.ndarray,
    hessian: np.ndarray,
    *,
    offset_free: bool,
    lever_excitation_s2: tuple[float, float],
    max_std_m: float,
) -> JointInformation:
    """Information, standard deviations and verdict of the joint position at a solution ``x``.

    Parameters
    ----------
    x : ndarray, shape (13,)
        ``[j1, j2, o1, o2, c]`` (unit axes, m, m/s^2).
    gradient, hessian : ndarray, shapes (13,) and (13, 13)
        Euclidean gradient and Hessian of the weighted objective ``sum_k w_k e_k^2`` plus the gyroscope
        part (``-2 log L``, no errors-in-variables correction) at ``x``.
    offset_free : bool
        The offset lies strictly inside its bounds (a free nuisance parameter); otherwise it is fixed.
    lever_excitation_s2 : (float, float)
        RMS of ``|K_i' j_i|`` per sensor, 1/s^2 (evidence for the message).
    max_std_m : float
        Standard deviation up to which a direction counts as identified, m.

    Returns
    -------
    JointInformation
    """
    j1, j2 = x[0:3], x[3:6]
    basis = tangent_coordinates(x, offset_free)
    fisher = 0.5 * basis.T @ lagrangian_hessian(x, gradient, hessian) @ basis
    fisher = 0.5 * (fisher + fisher.T)
    size = fisher.shape[0]
    position = np.zeros(size, dtype=bool)
    position[-5:] = True
    axes = np.zeros(size, dtype=bool)
    axes[:4] = True
    q = basis[6:12, -5:]
    pos_info = _schur(fisher, position)
    if pos_info is None:
        pos_info = np.zeros((5, 5))
    evals, evecs = np.linalg.eigh(pos_info)
    floored = np.maximum(evals, MIN_POSITION_EIGENVALUE_M2)
    eta_cov = (evecs / floored) @ evecs.T
    o_cov = q @ eta_cov @ q.T
    cov1, std1, dir1 = _perpendicular(o_cov[:3, :3], j1)
    cov2, std2, dir2 = _perpendicular(o_cov[3:, 3:], j2)
    axis_info = _schur(fisher, axes)
    axis_std = None
    if axis_info is not None:
        a_evals = np.linalg.eigvalsh(axis_info)
        if a_evals[0] > 0.0:
            cov = np.linalg.inv(axis_info)
            axis_std = (
                float(np.degrees(np.sqrt(np.trace(cov[:2, :2])))),
                float(np.degrees(np.sqrt(np.trace(cov[2:, 2:])))),
            )
    stds = np.concatenate([std1, std2])
    known = np.isfinite(stds) & (stds <= max_std_m)
    if known.all():
        verdict = POSITION_IDENTIFIED
    elif known.any():
        verdict = POSITION_PARTLY_IDENTIFIED
    else:
        verdict = POSITION_NOT_IDENTIFIABLE
    return JointInformation(
        fisher=fisher,
        position_fisher=pos_info,
        position_eigenvalues=evals,
        position_directions=q @ evecs,
        o1_std_m=std1,
        o2_std_m=std2,
        o1_directions=dir1,
        o2_directions=dir2,
        o1_covariance_m2=cov1,
        o2_covariance_m2=cov2,
        axis_std_deg=axis_std,
        lever_excitation_s2=(float(lever_excitation_s2[0]), float(lever_excitation_s2[1])),
        max_std_m=float(max_std_m),
        verdict=verdict,
        message=_message(verdict, std1, std2, dir1, dir2, lever_excitation_s2, max_std_m),
    )
