"""The frozen result of a hinge-axis estimate."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from estimation.verdict import UP_TO_SIGN, Evidence


@dataclasses.dataclass(frozen=True)
class SignCandidate:
    """The other sign pairing's own local minimum, reached by polishing ``(j1, -j2)``.

    Attributes
    ----------
    j1, j2 : ndarray, shape (3,)
        Unit axes in the frames of IMU 1 and IMU 2.
    cost : float
        Its objective value (chi-square units).
    """

    j1: np.ndarray
    j2: np.ndarray
    cost: float

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable values."""
        return {"j1": self.j1.tolist(), "j2": self.j2.tolist(), "cost": self.cost}


def _vec(v: np.ndarray | None) -> list[float] | None:
    return None if v is None else [float(x) for x in v]


def _rows(v: np.ndarray | None) -> list[list[float]] | None:
    return None if v is None else [_vec(row) for row in v]


#: Reduced chi-square above which :meth:`AxisEstimate.summary` says that the residuals exceed the
#: noise model (residuals twice the noise's RMS); the standard deviations are scaled by it above 1
#: (docs/estimation.md, "An honest verdict").
EXCESS_CHI_SQUARE = 4.0

#: Keys of :meth:`AxisEstimate.to_row`, in order.
ROW_FIELDS = (
    "identifiability",
    "j1_x", "j1_y", "j1_z", "j2_x", "j2_y", "j2_z",
    "j1_std_deg", "j2_std_deg",
    "reduced_chi_square", "gyr_rms_rad_s", "acc_rms_m_s2",
    "success", "status",
    "n_samples", "n_samples_used",
    "bias_source", "lowpass_hz", "gyr_model_error", "axis_wander_deg", "time_offset_s",
    "wall_time_s",
    "reasons",
)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class AxisEstimate:
    """Estimated hinge axes with the verdict, its evidence, fit quality and solver report.

    Attributes
    ----------
    j1 : ndarray, shape (3,)
        Unit axis in the frame of IMU 1.
    j2 : ndarray, shape (3,)
        Unit axis in the frame of IMU 2, pointing along the same physical direction as j1.
    identifiability : {"unique", "up_to_sign", "not_identifiable"}
        What the data determine (docs/theory.md section 3).
    evidence : Evidence
        Numbers behind the verdict.
    reasons : tuple of str
        The verdict in plain words.
    alternative : SignCandidate or None
        The other sign pairing's minimum and its cost when the verdict is ``"up_to_sign"``. Usually
        the costlier one; where the orientation cross-check chose the reported pairing
        (``EstimationOptions.crosscheck_pairing``), the one of lower cost. On a joint that is not an
        exact hinge its axes can differ from ``(j1, -j2)`` by more than a sign.
    success : bool
        True when IPOPT converged on the final solution and the other sign pairing, or stopped (at its
        iteration limit, or unable to compute a step) at a point one Newton step shows to be a minimum
        (positive definite Hessian on the spheres, a step below ``reweighting_tol_deg``; ``message``
        then says so, as on noise-free data).
    status : str
        IPOPT's return status of the final polish.
    message : str
        One line for people.
    cost : float
        Objective at the solution (chi-square units: about one per sample when the noise model fits).
    gyr_rms_rad_s : float
        RMS of the gyroscope constraint ``|w1 x j1| - |w2 x j2|``, rad/s.
    acc_rms_m_s2 : float
        RMS of the accelerometer constraint ``j1'a1 - j2'a2``, m/s^2.
    j1_std_deg, j2_std_deg : float or None
        Cramer-Rao standard deviation of each axis' angle error, degrees, with the part due to the
        gyroscope bias left in the data (``bias_axis_std_deg``) and, when the hinge model is violated,
        the axis wander (``axis_wander_deg``) added in quadrature; None when not identifiable. After a
        fusion with the cross-check (``fusion.applied``), the combined standard deviation in place of
        the Cramer-Rao one.
    fisher : ndarray, shape (4, 4)
        Tangent-space information at the solution, rad^-2.
    iterations : int
        IPOPT iterations summed over all polishes.
    n_solves : int
        Number of IPOPT solves.
    wall_time_s : float
        Time spent in :meth:`HingeAxisProblem.solve`, s.
    gyr1_bias_rad_s, gyr2_bias_rad_s : ndarray, shape (3,), or None
        Gyroscope biases that were removed (None: none removed).
    bias_source : str
        ``"rest"`` (estimated from rest phases with both sensors still), ``"sensor_rest"`` (each
        gyroscope from its own sensor's still time, when the two were never still together, as in
        sequential motions), ``"given"``, or ``"none"``.
    rest_s : float
        Duration of the detected rest phases, s (for ``"sensor_rest"`` the shorter of the two sensors'
        still times).
    acc_offset_m_s2 : float
        Constant offset of the accelerometer residual absorbed as a bounded nuisance parameter
        (accelerometer biases projected on the axis), m/s^2.
    lowpass_hz : float or None
        Cutoff of the zero-phase low-pass applied before solving, Hz (None: unfiltered).
    gyr_model_error : float
        Relative gyroscope model error in the weights (the noise model's, or the larger estimate from
        the residuals), dimensionless.
    gyr_bias_std_rad_s : float
        Standard deviation per axis of the gyroscope bias left in the data, rad/s: the noise of the
        rest-phase mean (``gyr_noise_rad_s / sqrt(n_rest)``), ``NoiseModel.gyr_bias_rad_s`` when no rest
        phase was found, 0 for given biases.
    gyr_bias_change_rad_s : ndarray, shape (6,), or None
        When the rest phases showed the biases changing (``[gyr1, gyr2]``, last phase minus first,
        rad/s): the removed bias was interpolated linearly in time between the phases, and
        ``gyr1_bias_rad_s``, ``gyr2_bias_rad_s`` are its rest-time means. None for a constant bias.
    gyr_bias_knot_time_s : ndarray, shape (P,), or None
        For an interpolated bias: the mid-times of the rest phases, s, on the trial's clock
        (``Trial.time_s``); None for a constant bias. :meth:`gyr_bias_at` evaluates the bias.
    gyr_bias_knot_rad_s : ndarray, shape (P, 6), or None
        For an interpolated bias: each rest phase's mean reading ``[gyr1, gyr2]``, rad/s; None otherwise.
    bias_axis_std_deg : (float, float) or None
        The part of ``j1_std_deg``, ``j2_std_deg`` that this bias uncertainty causes, degrees
        (:mod:`estimation.bias_sensitivity`; after a fusion, times the constraint estimate's share
        ``1 - fusion.crosscheck_share``); None when not identifiable or no bias is uncertain.
    axis_wander_deg : float or None
        The systematic part of ``j1_std_deg`` and ``j2_std_deg`` for an axis that wanders in the sensor
        frames (soft mounts, a joint that is not an exact hinge), degrees: the orientation cross-check's
        hinge residual while the sensors move (``CrossCheck.motion_residual_rms_deg``) beyond what an
        exact rigid hinge leaves (:data:`estimation.reasons.EXACT_HINGE_MOTION_RESIDUAL_DEG`), added
        in quadrature when the residuals showed the hinge model violated
        (``EstimationOptions.axis_wander``); None when not added.
    acc_tilt_deg : float or None
        The mount tilt the accelerometer weights allowed for, degrees: the wander a first fit's
        cross-check showed over the whole trial (:func:`estimation.uncertainty.mount_tilt_deg`),
        after which the trial was fitted again (``EstimationOptions.wander_acc_weights``,
        :func:`estimation.prepared.with_mount_tilt`); None where the weights allowed for none.
    band_check : estimation.band_check.BandCheck or None
        The estimate against the trial fitted again at half the low-pass cutoff, where the axis wander
        counted in the stds (``EstimationOptions.band_check``); where it ``depends`` on the
        band, the standard deviations include each axis' angle between the two fits. None where no such
        fit ran.
    pairing_check : estimation.pairing_check.PairingCheck or None
        The estimate against the trial fitted again with IMU 2's samples shifted either way, where the
        clock offset was searched for, none was removed and the orientation cross-check could not
        check the axes (``EstimationOptions.pairing_check``); where it ``depends`` on the pairing,
        the standard deviations include each axis' angle to the decisive fit. None where no such fit
        ran, or where one of them re-paired IMU 2 (``time_offset_s`` then says by how much).
    saturated_columns : tuple of (str, float, int), or None
        The columns found at a sensor's range limit (:mod:`estimation.saturation`): name (``"gyr1_z"``),
        the signed limit reached (rad/s or m/s^2) and how many samples reached it; None where no value
        was at a limit (or ``EstimationOptions.exclude_saturated`` was False).
    saturation_excluded_s : float or None
        Time left out of the fit around those values, s; None where none was.
    time_offset_s : float or None
        Clock offset removed before the fit (``EstimationOptions.time_offset_s``), s, positive when
        IMU 2's samples lagged IMU 1's: IMU 2 was re-paired by ``round(time_offset_s * rate)`` whole
        samples and the rest of ``time_offset_s * rate`` interpolated
        (:func:`estimation.time_offset.delayed_trial`). None when none was removed.
    fitted_rows : tuple of (int, int) or None
        ``(start, stop)``: the rows of the trial fitted where a start or an end that does not fit a
        hinge at all was left out (:mod:`estimation.unfit_ends`), or the part of the trial before or
        after an IMU moved on its segment (``mount_shift``); the offsets and segments above
        count rows from ``start``. None when the whole trial was fitted.
    mount_shift : MountShift or None
        Where an IMU moved on its segment during the recording (``EstimationOptions.exclude_mount_shift``,
        :mod:`estimation.mount_shift`): the row and time, the angle each axis turned by, and the axes
        fitted to the rows before and after it; the estimate then fits the longer part
        (``fitted_rows``). None when no such row was found.
    held_samples : tuple of (int, int) or None
        Rows of IMU 1 and IMU 2 that repeated the row before while the IMU moved, interpolated before
        the fit (``EstimationOptions.fill_held_samples``, :mod:`estimation.held_samples`); None when
        there were none.
    time_offset_segments : tuple of (int, int) or None
        Where IMU 2's shift changed during the recording (dropped samples, a clock that runs fast;
        :mod:`estimation.clock_segments`): ``(first_row, shift_samples)``, from IMU 1's row
        ``first_row`` of the trial on (the first from row 0) IMU 2 was shifted by ``shift_samples``
        whole samples (positive: its samples lagged). ``time_offset_s`` is then None. None when IMU 2
        was shifted by one offset or not at all.
    n_samples : int
        Samples in the trial.
    n_samples_used : int
        Samples with non-zero weight in the final objective.
    solver_stats : dict
        CasADi's statistics of the final IPOPT solve.
    crosscheck : CrossCheck or None
        The independent orientation-based estimate and whether it agrees
        (:func:`estimation.crosscheck.orientation_crosscheck`); None unless
        ``EstimationOptions(crosscheck=True)``.
    joint_position : JointPosition or None
        Joint centre and jointly refined axes from the exact accelerometer constraint; None unless
        ``EstimationOptions(joint_position=True)``.
    axes_source : str
        ``"axis_only"``, or ``"joint_position"`` when ``j1``, ``j2`` and their standard deviations come
        from the joint model (:func:`estimation.joint_position.adopt_joint_axes`); ``fisher`` and the
        verdict are always the axis-only model's.
    hinge_quality : HingeQuality or None
        How hinge-like the joint behaves (:func:`estimation.hinge_quality`); None unless
        ``EstimationOptions(crosscheck=True)``.
    fusion : AxisFusion or None
        The combination with the orientation cross-check (:mod:`estimation.fusion`); None when it was
        not attempted (``EstimationOptions.fusion``). When ``fusion.applied``, ``j1``, ``j2`` and their
        standard deviations are the combined ones and ``fusion.constraint_j1``/``constraint_j2`` hold
        the constraint estimate (``crosscheck`` then compares with the latter).
    """

    j1: np.ndarray
    j2: np.ndarray
    identifiability: str
    evidence: Evidence
    reasons: tuple[str, ...]
    alternative: SignCandidate | None
    success: bool
    status: str
    message: str
    cost: float
    gyr_rms_rad_s: float
    acc_rms_m_s2: float
    j1_std_deg: float | None
    j2_std_deg: float | None
    fisher: np.ndarray
    iterations: int
    n_solves: int
    wall_time_s: float
    gyr1_bias_rad_s: np.ndarray | None
    gyr2_bias_rad_s: np.ndarray | None
    bias_source: str
    rest_s: float
    acc_offset_m_s2: float
    lowpass_hz: float | None
    gyr_model_error: float
    gyr_bias_std_rad_s: float
    bias_axis_std_deg: tuple[float, float] | None
    axis_wander_deg: float | None
    gyr_bias_change_rad_s: np.ndarray | None
    gyr_bias_knot_time_s: np.ndarray | None
    gyr_bias_knot_rad_s: np.ndarray | None
    n_samples: int
    n_samples_used: int
    solver_stats: dict = dataclasses.field(repr=False)
    crosscheck: Any = None
    hinge_quality: Any = None
    joint_position: Any = None
    axes_source: str = "axis_only"
    fusion: Any = None
    time_offset_s: float | None = None
    time_offset_segments: tuple[tuple[int, int], ...] | None = None
    held_samples: tuple[int, int] | None = None
    fitted_rows: tuple[int, int] | None = None
    mount_shift: Any = None
    acc_tilt_deg: float | None = None
    saturated_columns: tuple[tuple[str, float, int], ...] | None = None
    saturation_excluded_s: float | None = None
    band_check: Any = None
    pairing_check: Any = None

    def gyr_bias_at(self, time_s: np.ndarray) -> np.ndarray:
        """The gyroscope bias the estimate removed at the given times, ``[gyr1, gyr2]`` (K, 6), rad/s.

        Parameters
        ----------
        time_s : array_like, shape (K,)
            Times on the trial's clock (``Trial.time_s``), s.

        Returns
        -------
        ndarray, shape (K, 6)
            Linear between the rest phases' knots for an interpolated bias (constant before the first
            and after the last), the constant removed bias otherwise, zeros when none was removed.
        """
        time_s = np.asarray(time_s, dtype=np.float64).reshape(-1)
        if self.gyr_bias_knot_time_s is not None and self.gyr_bias_knot_rad_s is not None:
            knots, values = self.gyr_bias_knot_time_s, self.gyr_bias_knot_rad_s
            return np.column_stack([np.interp(time_s, knots, values[:, k]) for k in range(6)])
        out = np.zeros((time_s.size, 6))
        if self.gyr1_bias_rad_s is not None:
            out[:, :3] = self.gyr1_bias_rad_s
        if self.gyr2_bias_rad_s is not None:
            out[:, 3:] = self.gyr2_bias_rad_s
        return out

    def summary(self) -> str:
        """A short human-readable report."""
        lines = [
            "Hinge axis estimate",
            f"  j1 (IMU 1 frame): [{self.j1[0]: .6f}, {self.j1[1]: .6f}, {self.j1[2]: .6f}]",
            f"  j2 (IMU 2 frame): [{self.j2[0]: .6f}, {self.j2[1]: .6f}, {self.j2[2]: .6f}]",
        ]
        if self.j1_std_deg is not None and self.j2_std_deg is not None:
            if self.fusion is not None and self.fusion.applied:
                kind = "Combined std"
            else:
                kind = "Cramer-Rao std" if self.axis_wander_deg is None else "Std"
            line = f"  {kind}: j1 {self.j1_std_deg:.3g} deg, j2 {self.j2_std_deg:.3g} deg"
            parts = []
            if self.bias_axis_std_deg is not None:
                b1, b2 = self.bias_axis_std_deg
                parts.append(f"gyroscope bias left in the data: {b1:.2g} / {b2:.2g} deg")
            if self.axis_wander_deg is not None:
                parts.append(f"axis wander: {self.axis_wander_deg:.2g} deg")
            if parts:
                line += f" ({'; '.join(parts)})"
            lines.append(line)
        else:
            lines.append("  Cramer-Rao std: not available (axes not identifiable)")
        verdict_words = {
            "unique": "unique",
            "up_to_sign": "unique up to the sign pairing (j1, j2) vs (j1, -j2)",
            "not_identifiable": "NOT identifiable from this motion",
        }[self.identifiability]
        lines.append(f"  Identifiability: {verdict_words}")
        if self.time_offset_s is not None:
            lines.append(f"  Clock offset removed: IMU 2 shifted by {1e3 * self.time_offset_s:+.4g} ms")
        if self.fitted_rows is not None:
            lines.append(
                f"  Rows fitted: {self.fitted_rows[0]} to {self.fitted_rows[1] - 1} of {self.n_samples}"
            )
        if self.mount_shift is not None:
            m = self.mount_shift
            lines.append(
                f"  Mount shift: at row {m.row} ({m.time_s:.4g} s), IMU {m.moved} (found in the "
                f"{m.evidence}), j1 turned by {m.angle_deg[0]:.2g} deg, j2 by {m.angle_deg[1]:.2g} deg"
            )
        if self.time_offset_segments is not None:
            shifts = ", ".join(f"{shift:+d} from row {row}" for row, shift in self.time_offset_segments)
            lines.append(f"  Changing clock offset removed: IMU 2 shifted by {shifts} (samples)")
        lines.extend(f"    - {reason}" for reason in self.reasons)
        if self.identifiability == UP_TO_SIGN and self.alternative is not None:
            a = self.alternative
            lines.append(
                f"  Other pairing: j1 [{a.j1[0]: .4f}, {a.j1[1]: .4f}, {a.j1[2]: .4f}], "
                f"j2 [{a.j2[0]: .4f}, {a.j2[1]: .4f}, {a.j2[2]: .4f}] (cost {a.cost:.6g})"
            )
        lines.append(
            f"  Residual RMS: gyroscope {self.gyr_rms_rad_s:.4g} rad/s, "
            f"accelerometer {self.acc_rms_m_s2:.4g} m/s^2"
        )
        lines.append(
            f"  Cost {self.cost:.6g} over {self.n_samples_used} of {self.n_samples} samples "
            f"(reduced chi-square {self.evidence.reduced_chi_square:.3g})"
        )
        if self.evidence.reduced_chi_square > EXCESS_CHI_SQUARE:
            lines.append(
                f"    the residuals are {math.sqrt(self.evidence.reduced_chi_square):.2g} times as large as "
                "the noise model explains (sensors moving on their mounts, a joint that is not an exact "
                "hinge, or a noise model below this sensor's noise: NoiseModel.gyr_noise_rad_s, "
                "NoiseModel.acc_noise_m_s2): the Cramer-Rao part of the standard deviations and the "
                "sign-pairing test are scaled up by it"
            )
        if self.gyr1_bias_rad_s is not None and self.gyr2_bias_rad_s is not None:
            lines.append(
                f"  Gyroscope bias removed ({self.bias_source}, {self.rest_s:.1f} s rest): "
                f"{np.array2string(self.gyr1_bias_rad_s, precision=4)}, "
                f"{np.array2string(self.gyr2_bias_rad_s, precision=4)} rad/s"
            )
            if self.gyr_bias_change_rad_s is not None:
                change = self.gyr_bias_change_rad_s
                first, second = (np.array2string(c, precision=4) for c in (change[:3], change[3:]))
                lines.append(
                    f"    drifting, interpolated between the rest phases; change {first}, {second} rad/s"
                )
        else:
            lines.append("  Gyroscope bias: none removed")
        if self.crosscheck is not None:
            lines.append(f"  Cross-check (6D orientations): {self.crosscheck.message}")
        if self.hinge_quality is not None:
            lines.append(f"  Hinge quality: {self.hinge_quality.message}")
        if self.fusion is not None:
            lines.append(f"  Fusion: {self.fusion.message}")
        if self.band_check is not None:
            b = self.band_check
            lines.append(
                f"  Band check: fitted again at {b.low_cutoff_hz:.3g} Hz, the axes move by "
                f"{b.angle_deg[0]:.2g} / {b.angle_deg[1]:.2g} deg"
                + (" (the estimate depends on the band)" if b.depends else "")
            )
        if self.pairing_check is not None:
            shown = self.pairing_check.decisive or max(
                self.pairing_check.probes, key=lambda p: max(p.angle_deg)
            )
            lines.append(
                f"  Pairing check: fitted again with IMU 2 shifted by "
                f"{' / '.join(f'{1e3 * p.shift_s:+.3g}' for p in self.pairing_check.probes)} ms, the axes "
                f"move by up to {shown.angle_deg[0]:.2g} / {shown.angle_deg[1]:.2g} deg"
                + (" (the estimate depends on the pairing)" if self.pairing_check.depends else "")
            )
        if self.joint_position is not None:
            lines.append(f"  {self.joint_position.summary()}")
        filtered = "off" if self.lowpass_hz is None else f"{self.lowpass_hz:.3g} Hz"
        line = f"  Low-pass: {filtered}; relative gyroscope model error {self.gyr_model_error:.3g}"
        if self.acc_tilt_deg is not None:
            line += f"; accelerometer weights allow for a mount tilt of {self.acc_tilt_deg:.2g} deg"
        lines.append(line)
        lines.append(
            f"  Solver: {self.status} ({'success' if self.success else 'FAILED'}), "
            f"{self.n_solves} IPOPT solves, "
            f"{self.iterations} iterations, {1e3 * self.wall_time_s:.1f} ms"
        )
        return "\n".join(lines)

    def to_row(self) -> dict[str, Any]:
        """The main fields as one flat row of scalars, keys :data:`ROW_FIELDS` in that order.

        For a table of many estimates (``pandas.DataFrame([e.to_row() for e in estimates])``, or the
        CSV table of ``hingeaxis solve --table``); :meth:`to_dict` has everything. The axes are split
        into components (``j1_x`` ...); a standard deviation, a low-pass, a wander or a time offset the
        estimate does not have is None; ``reasons`` joins the reasons with ``" | "``.
        """
        row: dict[str, Any] = {
            "identifiability": self.identifiability,
            **{
                f"j{k}_{axis}": float(v[i])
                for k, v in ((1, self.j1), (2, self.j2))
                for i, axis in enumerate("xyz")
            },
            "j1_std_deg": self.j1_std_deg,
            "j2_std_deg": self.j2_std_deg,
            "reduced_chi_square": float(self.evidence.reduced_chi_square),
            "gyr_rms_rad_s": self.gyr_rms_rad_s,
            "acc_rms_m_s2": self.acc_rms_m_s2,
            "success": self.success,
            "status": self.status,
            "n_samples": self.n_samples,
            "n_samples_used": self.n_samples_used,
            "bias_source": self.bias_source,
            "lowpass_hz": self.lowpass_hz,
            "gyr_model_error": self.gyr_model_error,
            "axis_wander_deg": self.axis_wander_deg,
            "time_offset_s": self.time_offset_s,
            "wall_time_s": self.wall_time_s,
            "reasons": " | ".join(self.reasons),
        }
        return {
            name: row[name].item() if isinstance(row[name], np.generic) else row[name] for name in ROW_FIELDS
        }

    def to_dict(self) -> dict[str, Any]:
        """All fields as JSON-serialisable values (arrays become lists)."""
        stats = {
            k: v for k, v in self.solver_stats.items() if isinstance(v, (int, float, str, bool)) or v is None
        }
        return {
            "j1": _vec(self.j1),
            "j2": _vec(self.j2),
            "identifiability": self.identifiability,
            "evidence": self.evidence.to_dict(),
            "reasons": list(self.reasons),
            "alternative": None if self.alternative is None else self.alternative.to_dict(),
            "success": self.success,
            "status": self.status,
            "message": self.message,
            "cost": self.cost,
            "gyr_rms_rad_s": self.gyr_rms_rad_s,
            "acc_rms_m_s2": self.acc_rms_m_s2,
            "j1_std_deg": self.j1_std_deg,
            "j2_std_deg": self.j2_std_deg,
            "fisher": self.fisher.tolist(),
            "iterations": self.iterations,
            "n_solves": self.n_solves,
            "wall_time_s": self.wall_time_s,
            "gyr1_bias_rad_s": _vec(self.gyr1_bias_rad_s),
            "gyr2_bias_rad_s": _vec(self.gyr2_bias_rad_s),
            "bias_source": self.bias_source,
            "rest_s": self.rest_s,
            "acc_offset_m_s2": self.acc_offset_m_s2,
            "lowpass_hz": self.lowpass_hz,
            "gyr_model_error": self.gyr_model_error,
            "gyr_bias_std_rad_s": self.gyr_bias_std_rad_s,
            "bias_axis_std_deg": None if self.bias_axis_std_deg is None else list(self.bias_axis_std_deg),
            "axis_wander_deg": self.axis_wander_deg,
            "gyr_bias_change_rad_s": _vec(self.gyr_bias_change_rad_s),
            "gyr_bias_knot_time_s": _vec(self.gyr_bias_knot_time_s),
            "gyr_bias_knot_rad_s": _rows(self.gyr_bias_knot_rad_s),
            "n_samples": self.n_samples,
            "n_samples_used": self.n_samples_used,
            "solver_stats": stats,
            "crosscheck": None if self.crosscheck is None else self.crosscheck.to_dict(),
            "hinge_quality": None if self.hinge_quality is None else self.hinge_quality.to_dict(),
            "joint_position": None if self.joint_position is None else self.joint_position.to_dict(),
            "axes_source": self.axes_source,
            "fusion": None if self.fusion is None else self.fusion.to_dict(),
            "time_offset_s": self.time_offset_s,
            "held_samples": None if self.held_samples is None else list(self.held_samples),
            "fitted_rows": None if self.fitted_rows is None else list(self.fitted_rows),
            "mount_shift": None if self.mount_shift is None else self.mount_shift.to_dict(),
            "acc_tilt_deg": self.acc_tilt_deg,
            "saturated_columns": (
                None
                if self.saturated_columns is None
                else [[name, float(limit), int(count)] for name, limit, count in self.saturated_columns]
            ),
            "saturation_excluded_s": self.saturation_excluded_s,
            "band_check": None if self.band_check is None else self.band_check.to_dict(),
            "pairing_check": None if self.pairing_check is None else self.pairing_check.to_dict(),
            "time_offset_segments": (
                None
                if self.time_offset_segments is None
                else [list(pair) for pair in self.time_offset_segments]
            ),
        }
