"""Forward model with non-rigid mounts and non-hinge joints (used by :func:`design.simulator.simulate`).

For sensor i on segment i (``R``, ``w``, ``dw`` from the motion and the joint model), with the
nominal mounting ``M`` (sensor to segment) and lever arm ``r`` (segment coordinates), the mount's
deflection rotation ``W(t)`` (body rate ``w_W``, acceleration ``dw_W``), its translation ``d(t)``
and the pivot-to-sensor vector ``l`` (:class:`~design.mounting.WobbleModel.pivot_height_m`):

- sensor orientation ``R W M``; gyroscope ``M'(W' w + w_W)``, angular acceleration
  ``M'(W' dw - w_W x (W' w) + dw_W)`` (:func:`design.kinematics.compose_motion`);
- sensor position ``p + R r(t)`` with ``r(t) = r - l + d + W l``, so
  ``r' = d' + W (w_W x l)`` and ``r'' = d'' + W (dw_W x l + w_W x (w_W x l))``;
- specific force ``(W M)' (R'(p'' - g) + r'' + 2 w x r' + dw x r + w x (w x r))``.

With ``W = I`` and ``d = 0`` these are the rigid formulas of :func:`design.simulator.forward_model`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from design.joints import ApproximateHinge, JointModel, JointTruth, fit_hinge_axis
from design.kinematics import compose_motion, product_kinematics
from design.mount_dynamics import (
    Deflection,
    Impacts,
    draw_impacts,
    internal_factor,
    mode_deflection,
)
from design.mounting import MountModel
from design.trajectory import Motion, MotionState
from estimation.geometry import cross
from estimation.trial import GRAVITY_M_S2

__all__ = ["MountTruth", "realistic_forward_model"]

_GRAVITY_WORLD = np.array([0.0, 0.0, -GRAVITY_M_S2])
_EYE = np.eye(3)


@dataclasses.dataclass(frozen=True, eq=False)
class MountTruth:
    """How one sensor moved relative to its segment (all arrays per sample, SI units).

    Attributes
    ----------
    model : MountModel
    deflection_angles_rad : ndarray, shape (N, 3)
        ``phi``: rotation angles about the segment's x (long), y, z axes, ``W = Rot(x) Rot(y) Rot(z)``.
    deflection : ndarray, shape (N, 3, 3)
        ``W``: deflected-sensor to segment coordinates (sensor-to-segment rotation ``W M``).
    deflection_rate_rad_s : ndarray, shape (N, 3)
        Body rate of ``W``, rad/s (what the gyroscope sees on top of the segment's rate).
    translation_m : ndarray, shape (N, 3)
        ``d``: displacement of the sensor relative to the segment (segment coordinates), m; the
        pivot motion ``W l - l`` is not included.
    sensor_to_segment : ndarray, shape (N, 3, 3)
        ``W M``.
    axis_in_sensor : ndarray, shape (N, 3)
        The (best-fit) hinge axis in the sensor frame at each sample, ``(W M)' j``.
    impact_times_s : ndarray, shape (K,)
        Start times of the impacts on this mount, s.
    moving_mask : ndarray of bool, shape (N,)
        Samples of the moving part (outside the rest phases), for the summaries.
    """

    model: MountModel
    deflection_angles_rad: np.ndarray
    deflection: np.ndarray
    deflection_rate_rad_s: np.ndarray
    translation_m: np.ndarray
    sensor_to_segment: np.ndarray
    axis_in_sensor: np.ndarray
    impact_times_s: np.ndarray
    moving_mask: np.ndarray

    @property
    def wobble_deg(self) -> np.ndarray:
        """Rotation angle of ``W`` per sample, deg (shape (N,))."""
        cos = np.clip(0.5 * (np.trace(self.deflection, axis1=1, axis2=2) - 1.0), -1.0, 1.0)
        return np.degrees(np.arccos(cos))

    @property
    def translation_mm(self) -> np.ndarray:
        """``|d|`` per sample, mm (shape (N,))."""
        return 1e3 * np.linalg.norm(self.translation_m, axis=1)

    def summary(self) -> dict[str, float]:
        """RMS and max of the wobble (deg) and translation (mm) over the moving part, impact count."""
        mask = self.moving_mask if self.moving_mask.any() else np.ones_like(self.moving_mask)
        wobble, shift = self.wobble_deg[mask], self.translation_mm[mask]
        return {
            "wobble_rms_deg": float(np.sqrt(np.mean(wobble**2))),
            "wobble_max_deg": float(np.max(wobble)),
            "translation_rms_mm": float(np.sqrt(np.mean(shift**2))),
            "translation_max_mm": float(np.max(shift)),
            "n_impacts": int(self.impact_times_s.size),
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (model and :meth:`summary`)."""
        return {"model": self.model.to_dict(), **self.summary()}


def _lever_terms(
    rate: np.ndarray, acceleration: np.ndarray, r: np.ndarray, r_dot: np.ndarray, r_ddot: np.ndarray
) -> np.ndarray:
    """``r'' + 2 w x r' + dw x r + w x (w x r)`` (segment coordinates)."""
    return r_ddot + 2.0 * cross(rate, r_dot) + cross(acceleration, r) + cross(rate, cross(rate, r))


def _pivot_vector(lever_arm_m: np.ndarray, height_m: float) -> np.ndarray:
    radial = np.array([0.0, lever_arm_m[1], lever_arm_m[2]])
    norm = np.linalg.norm(radial)
    return height_m * (radial / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0]))


def _zero_deflection(n: int) -> Deflection:
    z = np.zeros((n, 3))
    return Deflection(value=z, rate=z, acceleration=z)


#: Internal grid points evaluated at once (bounds the memory of the rotation matrices).
_GRID_CHUNK = 200_000


@dataclasses.dataclass(frozen=True, eq=False)
class _Grid:
    """The internal grid: step, sample indices and the segment kinematics on it (segment coordinates)."""

    step_s: float
    index: np.ndarray
    rates: tuple[np.ndarray, np.ndarray]
    accelerations: tuple[np.ndarray, np.ndarray]
    joint_accelerations_m_s2: tuple[np.ndarray, np.ndarray]


def _grid(motion: Motion, joint: JointModel, n: int, sampling_rate_hz: float) -> _Grid:
    """Segment rates, accelerations and the joint centre's acceleration on the internal grid.

    Evaluated in chunks; only (G, 3) arrays are kept (about 150 bytes per grid point, 0.5 GB per
    hour of trial at the 1 kHz grid).
    """
    m = internal_factor(sampling_rate_hz)
    step = 1.0 / (sampling_rate_hz * m)
    size = (n - 1) * m + 1
    out = [np.empty((size, 3)) for _ in range(6)]
    for lo in range(0, size, _GRID_CHUNK):
        hi = min(size, lo + _GRID_CHUNK)
        fine = motion.evaluate(np.arange(lo, hi, dtype=np.float64) * step)
        rot2, w2, dw2 = joint.segment2(fine)
        parts = (
            fine.omega1_b,
            w2,
            fine.domega1_b,
            dw2,
            np.einsum("nji,nj->ni", fine.R1, fine.p_ddot),
            np.einsum("nji,nj->ni", rot2, fine.p_ddot),
        )
        for target, part in zip(out, parts, strict=True):
            target[lo:hi] = part
    return _Grid(
        step_s=step,
        index=np.arange(n) * m,
        rates=(out[0], out[1]),
        accelerations=(out[2], out[3]),
        joint_accelerations_m_s2=(out[4], out[5]),
    )


def _mount_motion(
    model: MountModel,
    segment: int,
    grid: _Grid,
    state: MotionState,
    lever_arm_m: np.ndarray,
    seed: np.random.SeedSequence,
    moving: tuple[float, float],
) -> tuple[Deflection, Deflection, Impacts]:
    """Rotation angles and translation of one mount at the samples, and its impacts."""
    n = state.time_s.size
    rng_impacts, rng_wn, rng_wd, rng_tn, rng_td = (np.random.default_rng(s) for s in seed.spawn(5))
    impacts = draw_impacts(rng_impacts, model.impact_rate_hz, *moving)
    k = segment - 1
    common = dict(
        step_s=grid.step_s,
        sample_index=grid.index,
        segment_rate=np.linalg.norm(grid.rates[k], axis=1),
        joint_angle=(state.alpha, state.alpha_dot, state.alpha_ddot),
        impacts=impacts,
        moving_s=moving,
        sample_time_s=state.time_s,
    )
    rotation = _zero_deflection(n)
    if model.wobble is not None:
        rotation = mode_deflection(
            model.wobble, drive=grid.accelerations[k], rng_noise=rng_wn, rng_drift=rng_wd, **common
        )
    translation = _zero_deflection(n)
    if model.translation is not None:
        w, dw = grid.rates[k], grid.accelerations[k]
        point = grid.joint_accelerations_m_s2[k] + _lever_terms(w, dw, lever_arm_m, np.zeros(3), np.zeros(3))
        translation = mode_deflection(
            model.translation, drive=point, rng_noise=rng_tn, rng_drift=rng_td, **common
        )
    return rotation, translation, impacts


def realistic_forward_model(
    motion: Motion,
    time_s: np.ndarray,
    mountings: tuple[Any, Any],
    mounts: tuple[MountModel, MountModel],
    joint: JointModel,
    seeds: tuple[np.random.SeedSequence, np.random.SeedSequence],
    sampling_rate_hz: float,
) -> tuple[dict[str, np.ndarray], tuple[MountTruth | None, MountTruth | None], JointTruth | None]:
    """Noise-free signals with mount motion and the joint model, and their ground truth.

    Parameters
    ----------
    motion : Motion
    time_s : ndarray, shape (N,)
        Sample times ``k / sampling_rate_hz``, s.
    mountings : (Mounting, Mounting)
        Nominal mountings (``rotation`` sensor to segment, ``lever_arm_m`` in segment coordinates).
    mounts : (MountModel, MountModel)
    joint : HingeJoint or ApproximateHinge
    seeds : (SeedSequence, SeedSequence)
        Randomness of mount 1 and mount 2.
    sampling_rate_hz : float

    Returns
    -------
    signals : dict
        The fields of :class:`design.simulator.CleanSignals`.
    mount_truths : (MountTruth or None, MountTruth or None)
        None for a rigid mount.
    joint_truth : JointTruth or None
        None for an exact hinge.
    """
    state = motion.evaluate(time_s)
    moving = ~motion.rest_mask(time_s)
    rot2, w2, dw2 = joint.segment2(state)
    axes = (motion.joint_axis, motion.joint_axis)
    joint_truth = None
    if isinstance(joint, ApproximateHinge):
        relative, _, _ = joint.relative_motion(state)
        fit = moving if moving.any() else np.ones_like(moving)
        j1, j2, _ = fit_hinge_axis(relative[fit], motion.joint_axis)
        mapped = np.einsum("nij,j->ni", relative, j2)
        deviation = np.degrees(np.arccos(np.clip(mapped @ j1, -1.0, 1.0)))
        joint_truth = JointTruth(joint, j1, j2, motion.joint_axis, deviation, fit)
        axes = (j1, j2)

    grid = None
    if not (mounts[0].is_rigid and mounts[1].is_rigid):
        grid = _grid(motion, joint, time_s.size, sampling_rate_hz)
    moving_s = (motion.rest_s, motion.rest_s + motion.duration_s)
    out: dict[str, np.ndarray] = {}
    truths: list[MountTruth | None] = []
    n = time_s.size
    for i, rot, w, dw, mounting, model, seed, axis in zip(
        (1, 2),
        (state.R1, rot2),
        (state.omega1_b, w2),
        (state.domega1_b, dw2),
        mountings,
        mounts,
        seeds,
        axes,
        strict=True,
    ):
        m, r = mounting.rotation, mounting.lever_arm_m
        if model.is_rigid or grid is None:
            angles, shift, impacts = _zero_deflection(n), _zero_deflection(n), None
        else:
            angles, shift, impacts = _mount_motion(model, i, grid, state, r, seed, moving_s)
        defl, defl_rate, defl_acc = product_kinematics(
            _EYE, [(angles.value[:, k], angles.rate[:, k], angles.acceleration[:, k]) for k in range(3)]
        )
        height = 0.0 if model.wobble is None else model.wobble.pivot_height_m
        pivot = _pivot_vector(r, height)
        r_t = r - pivot + shift.value + np.einsum("nij,j->ni", defl, pivot)
        r_dot = shift.rate + np.einsum("nij,nj->ni", defl, np.cross(defl_rate, pivot))
        r_ddot = shift.acceleration + np.einsum(
            "nij,nj->ni", defl, np.cross(defl_acc, pivot) + np.cross(defl_rate, np.cross(defl_rate, pivot))
        )
        lever = _lever_terms(w, dw, r_t, r_dot, r_ddot)
        specific = np.einsum("nji,nj->ni", rot, state.p_ddot - _GRAVITY_WORLD) + lever
        _, sensor_rate, sensor_acc = compose_motion(rot, w, dw, defl, defl_rate, defl_acc)
        to_sensor = defl @ m  # sensor to segment
        out[f"gyr{i}"] = sensor_rate @ m
        out[f"dgyr{i}"] = sensor_acc @ m
        out[f"acc{i}"] = np.einsum("nji,nj->ni", to_sensor, specific)
        out[f"sensor_position{i}_m"] = state.p + np.einsum("nij,nj->ni", rot, r_t)
        out[f"sensor_acceleration{i}_m_s2"] = state.p_ddot + np.einsum("nij,nj->ni", rot, lever)
        if impacts is None:
            truths.append(None)
            continue
        truths.append(
            MountTruth(
                model=model,
                deflection_angles_rad=angles.value,
                deflection=defl,
                deflection_rate_rad_s=defl_rate,
                translation_m=shift.value,
                sensor_to_segment=to_sensor,
                axis_in_sensor=np.einsum("nji,j->ni", to_sensor, axis),
                impact_times_s=impacts.times_s,
                moving_mask=moving,
            )
        )
    signals = dict(
        time_s=state.time_s,
        R1=state.R1,
        R2=rot2,
        joint_angle_rad=state.alpha,
        joint_position_m=state.p,
        **out,
    )
    return signals, (truths[0], truths[1]), joint_truth
