"""The exact noise-free forward model of two rigidly mounted IMUs on a hinge and its signals.

The formulas are in the docstring of :mod:`design.simulator`. Split from it; import from there.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from design.motions import Motion
from design.sensor_mounting import Mounting
from estimation.trial import GRAVITY_M_S2

#: Gravity vector in the world frame (z up), m/s^2.
GRAVITY_WORLD_M_S2 = np.array([0.0, 0.0, -GRAVITY_M_S2])
GRAVITY_WORLD_M_S2.flags.writeable = False


@dataclasses.dataclass(frozen=True, eq=False)
class CleanSignals:
    """Exact noise-free sensor signals and the kinematics behind them (all (N, ...) float64, SI).

    Attributes
    ----------
    time_s : ndarray, shape (N,)
    gyr1, gyr2 : ndarray, shape (N, 3)
        Angular rate of each sensor in its own frame, rad/s.
    acc1, acc2 : ndarray, shape (N, 3)
        Specific force of each sensor in its own frame, m/s^2.
    dgyr1, dgyr2 : ndarray, shape (N, 3)
        Angular acceleration of each sensor in its own frame, rad/s^2.
    R1, R2 : ndarray, shape (N, 3, 3)
        Segment orientations (segment to world).
    sensor_position1_m, sensor_position2_m : ndarray, shape (N, 3)
        Sensor positions in the world frame, m.
    sensor_acceleration1_m_s2, sensor_acceleration2_m_s2 : ndarray, shape (N, 3)
        Sensor accelerations in the world frame (without gravity), m/s^2.
    joint_angle_rad : ndarray, shape (N,)
    joint_position_m : ndarray, shape (N, 3)
        Joint centre in the world frame, m.
    """

    time_s: np.ndarray
    gyr1: np.ndarray
    gyr2: np.ndarray
    acc1: np.ndarray
    acc2: np.ndarray
    dgyr1: np.ndarray
    dgyr2: np.ndarray
    R1: np.ndarray
    R2: np.ndarray
    sensor_position1_m: np.ndarray
    sensor_position2_m: np.ndarray
    sensor_acceleration1_m_s2: np.ndarray
    sensor_acceleration2_m_s2: np.ndarray
    joint_angle_rad: np.ndarray
    joint_position_m: np.ndarray

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            getattr(self, field.name).flags.writeable = False


def forward_model(
    motion: Motion, time_s: np.ndarray, mounting1: Mounting, mounting2: Mounting
) -> CleanSignals:
    """Exact noise-free IMU signals of a motion at the times ``time_s`` (s).

    Parameters
    ----------
    motion : Motion
        Segment and joint kinematics.
    time_s : ndarray, shape (N,)
        Sample times in s.
    mounting1, mounting2 : Mounting
        Sensor mountings on segment 1 and segment 2.

    Returns
    -------
    CleanSignals
    """
    state = motion.evaluate(time_s)
    rot2, omega2, domega2 = state.segment2()
    out: dict[str, np.ndarray] = {}
    for i, rot, omega, domega, mount in (
        (1, state.R1, state.omega1_b, state.domega1_b, mounting1),
        (2, rot2, omega2, domega2, mounting2),
    ):
        m, r = mount.rotation, mount.lever_arm_m
        lever_b = np.cross(domega, r) + np.cross(omega, np.cross(omega, r))  # segment coordinates
        acc_world = state.p_ddot + np.einsum("nij,nj->ni", rot, lever_b)
        specific_b = np.einsum("nji,nj->ni", rot, state.p_ddot - GRAVITY_WORLD_M_S2) + lever_b
        out[f"gyr{i}"] = omega @ m
        out[f"dgyr{i}"] = domega @ m
        out[f"acc{i}"] = specific_b @ m
        out[f"sensor_position{i}_m"] = state.p + rot @ r
        out[f"sensor_acceleration{i}_m_s2"] = acc_world
    return CleanSignals(
        time_s=state.time_s,
        R1=state.R1,
        R2=rot2,
        joint_angle_rad=state.alpha,
        joint_position_m=state.p,
        **out,
    )
