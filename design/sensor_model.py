"""The error model of the two simulated IMUs: sampling rate, white noise, constant biases, ranges.

Split from :mod:`design.simulator`, which applies it; import it from there.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from estimation.exceptions import OptionsError
from estimation.trial import GRAVITY_M_S2, MAX_SAMPLING_RATE_HZ, MIN_SAMPLING_RATE_HZ


def _non_negative(owner: str, name: str, value: Any) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value < 0
    ):
        raise OptionsError(f"{owner}.{name} must be a finite number >= 0; got {value!r}")
    return float(value)


def _vector3(owner: str, name: str, value: Any) -> tuple[float, float, float]:
    try:
        arr = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise OptionsError(f"{owner}.{name} must be 3 finite numbers; got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise OptionsError(f"{owner}.{name} must be 3 finite numbers; got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclasses.dataclass(frozen=True)
class SensorModel:
    """Error model of the two IMUs (both sensors share it).

    Each signal is ``clean + bias + noise``, then clipped to the range. The bias of each sensor axis
    is ``fixed + N(0, std^2)``, the random part drawn from the simulation seed, constant during a trial
    unless a gyroscope drift is set (``gyr_bias_drift_std_rad_s2``).

    Parameters
    ----------
    sampling_rate_hz : float, default 100
        Sampling rate in Hz, in [1, 100000].
    gyr_noise_rad_s : float, default 0.005
        Standard deviation of the white gyroscope noise per sample and axis, rad/s.
    acc_noise_m_s2 : float, default 0.03
        Standard deviation of the white accelerometer noise per sample and axis, m/s^2.
    gyr_bias_std_rad_s : float, default 0
        Standard deviation of the random constant gyroscope bias per axis, rad/s.
    gyr_bias_drift_std_rad_s2 : float, default 0
        Standard deviation of a random linear drift of each gyroscope bias axis, rad/s per second (a
        MEMS gyroscope warming up): the bias is ``b0 + rate * t`` with ``rate`` drawn from the seed.
    acc_bias_std_m_s2 : float, default 0
        Standard deviation of the random constant accelerometer bias per axis, m/s^2.
    gyr1_bias_rad_s, gyr2_bias_rad_s : (float, float, float), default (0, 0, 0)
        Fixed gyroscope bias of IMU 1 and IMU 2 in their own frames, rad/s.
    acc1_bias_m_s2, acc2_bias_m_s2 : (float, float, float), default (0, 0, 0)
        Fixed accelerometer bias of IMU 1 and IMU 2, m/s^2.
    gyr_range_rad_s : float or None, default None
        Gyroscope saturation: each axis is clipped to +-range (rad/s); None means no saturation.
    acc_range_m_s2 : float or None, default None
        Accelerometer saturation, m/s^2; None means no saturation.

    Raises
    ------
    OptionsError
        A value out of range (the message names the field and the value). An unknown field raises
        ``TypeError``.
    """

    sampling_rate_hz: float = 100.0
    gyr_noise_rad_s: float = 0.005
    acc_noise_m_s2: float = 0.03
    gyr_bias_std_rad_s: float = 0.0
    acc_bias_std_m_s2: float = 0.0
    gyr_bias_drift_std_rad_s2: float = 0.0
    gyr1_bias_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gyr2_bias_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    acc1_bias_m_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    acc2_bias_m_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gyr_range_rad_s: float | None = None
    acc_range_m_s2: float | None = None

    def __post_init__(self) -> None:
        owner = "SensorModel"
        rate = self.sampling_rate_hz
        if (
            isinstance(rate, bool)
            or not isinstance(rate, (int, float))
            or not math.isfinite(rate)
            or not MIN_SAMPLING_RATE_HZ <= rate <= MAX_SAMPLING_RATE_HZ
        ):
            raise OptionsError(
                f"{owner}.sampling_rate_hz must lie in "
                f"[{MIN_SAMPLING_RATE_HZ:g}, {MAX_SAMPLING_RATE_HZ:g}] Hz; got {rate!r}"
            )
        object.__setattr__(self, "sampling_rate_hz", float(rate))
        for name in (
            "gyr_noise_rad_s",
            "acc_noise_m_s2",
            "gyr_bias_std_rad_s",
            "acc_bias_std_m_s2",
            "gyr_bias_drift_std_rad_s2",
        ):
            object.__setattr__(self, name, _non_negative(owner, name, getattr(self, name)))
        for name in ("gyr1_bias_rad_s", "gyr2_bias_rad_s", "acc1_bias_m_s2", "acc2_bias_m_s2"):
            object.__setattr__(self, name, _vector3(owner, name, getattr(self, name)))
        for name in ("gyr_range_rad_s", "acc_range_m_s2"):
            value = getattr(self, name)
            if value is not None:
                value = _non_negative(owner, name, value)
                if value == 0.0:
                    raise OptionsError(f"{owner}.{name} must be positive or None; got {value!r}")
                object.__setattr__(self, name, value)

    @classmethod
    def noise_free(cls, sampling_rate_hz: float = 100.0) -> SensorModel:
        """Ideal sensors: no noise, no bias, no saturation.

        Parameters
        ----------
        sampling_rate_hz : float, default 100
            Sampling rate of both IMUs, Hz.

        Returns
        -------
        SensorModel
        """
        return cls(sampling_rate_hz=sampling_rate_hz, gyr_noise_rad_s=0.0, acc_noise_m_s2=0.0)

    @classmethod
    def typical_mems(cls, sampling_rate_hz: float = 100.0) -> SensorModel:
        """Return a typical consumer MEMS IMU.

        Noise 0.005 rad/s and 0.03 m/s^2 per sample, random constant biases of std 0.02 rad/s and
        0.05 m/s^2 per axis, ranges of 2000 deg/s (34.9 rad/s) and 16 g (156.96 m/s^2).

        Parameters
        ----------
        sampling_rate_hz : float, default 100
            Sampling rate of both IMUs, Hz.

        Returns
        -------
        SensorModel
        """
        return cls(
            sampling_rate_hz=sampling_rate_hz,
            gyr_bias_std_rad_s=0.02,
            acc_bias_std_m_s2=0.05,
            gyr_range_rad_s=float(np.deg2rad(2000.0)),
            acc_range_m_s2=16.0 * GRAVITY_M_S2,
        )

    def without_errors(self) -> SensorModel:
        """Return the same sampling rate and ranges with zero noise and zero biases."""
        zero = (0.0, 0.0, 0.0)
        return dataclasses.replace(
            self,
            gyr_noise_rad_s=0.0,
            acc_noise_m_s2=0.0,
            gyr_bias_std_rad_s=0.0,
            acc_bias_std_m_s2=0.0,
            gyr_bias_drift_std_rad_s2=0.0,
            gyr1_bias_rad_s=zero,
            gyr2_bias_rad_s=zero,
            acc1_bias_m_s2=zero,
            acc2_bias_m_s2=zero,
        )
