"""Small synthetic trials for the file-format tests (not a test module)."""

from __future__ import annotations

import numpy as np

from estimation.trial import GRAVITY_M_S2, Trial

RATE_HZ = 100.0
SIGNALS = ("acc1", "gyr1", "acc2", "gyr2")


def make_trial(n: int = 120, rate_hz: float = RATE_HZ, seed: int = 0, **kwargs) -> Trial:
    """Smooth synthetic trial: specific force of norm ~9.81 m/s^2, rates of a few rad/s."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate_hz
    fields = {}
    for k in (1, 2):
        phase = rng.uniform(0.0, 2.0 * np.pi, 3)
        tilt = 0.4 * np.sin(2.0 * np.pi * 0.5 * t + phase[0])
        fields[f"acc{k}"] = GRAVITY_M_S2 * np.column_stack(
            [np.sin(tilt), 0.1 * np.sin(tilt + phase[1]), np.cos(tilt)]
        ) + 0.01 * rng.standard_normal((n, 3))
        fields[f"gyr{k}"] = 3.0 * np.sin(2.0 * np.pi * 0.8 * t[:, None] + phase) + 0.01 * rng.standard_normal(
            (n, 3)
        )
    return Trial(**fields, sampling_rate_hz=rate_hz, **kwargs)


def assert_same_data(a: Trial, b: Trial) -> None:
    """The four signals and the time stamps of two trials are equal, bit for bit."""
    for name in (*SIGNALS, "time_s"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
