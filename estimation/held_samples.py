"""Samples an IMU holds (repeats) while it moves: found, and interpolated from its fresh samples.

A file whose rows come faster than one IMU samples (an IMU at 50 Hz in a 100 Hz log, a merge of two
streams that repeats the last sample, a radio link that resends a packet) repeats that IMU's rows:
all six of its values equal the row before. The constraints then pair IMU 1's current sample with a
stale one of IMU 2, an error that comes and goes with every repeat. Every held value is also repeated
at the peaks, which the saturation test (:mod:`estimation.saturation`) takes for a range limit. On
the development recordings with IMU 2's rows held in pairs (in fours), the axes moved by up to 1.2
(32) deg, and every recording was said to be saturated.

A row counts as held when all six values of the IMU equal those of the row before while the IMU
moves (its rate above :data:`MOVING_RAD_S`: a real sensor's noise changes some value from one sample
to the next, while a still sensor on a coarse quantisation may repeat them all). The check runs where the
first fit shows the hinge model violated or a sensor saturated (held rows do both), so that trials
without held rows pay nothing; the held rows are then
filled by not-a-knot cubic splines through the fresh rows around them
(:func:`estimation.plausibility.spline_fill`, as gaps are filled), at their own time stamps; held
rows after the IMU's last fresh row keep their values.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from estimation.plausibility import spline_fill
from estimation.trial import Trial

#: A repeated row counts as held only while the IMU's rate exceeds this, rad/s.
MOVING_RAD_S = 0.2


@dataclasses.dataclass(frozen=True)
class HeldSamples:
    """The rows each IMU holds.

    Attributes
    ----------
    held1, held2 : ndarray of bool, shape (N,)
        Rows whose six values of IMU 1 (IMU 2) repeat the row before while it moves.
    """

    held1: np.ndarray
    held2: np.ndarray

    def counts(self) -> tuple[int, int]:
        """Held rows of IMU 1 and IMU 2."""
        return int(np.count_nonzero(self.held1)), int(np.count_nonzero(self.held2))

    def filled(self, trial: Trial) -> Trial:
        """The trial with each IMU's held rows interpolated from its fresh rows (module docstring)."""
        changes = {}
        for imu, held in ((1, self.held1), (2, self.held2)):
            if not held.any():
                continue
            values = np.hstack([getattr(trial, f"acc{imu}"), getattr(trial, f"gyr{imu}")])
            fresh = np.flatnonzero(~held)
            inner = held & (np.arange(held.size) < fresh[-1])
            out = spline_fill(np.asarray(trial.time_s), values, inner)
            changes[f"acc{imu}"], changes[f"gyr{imu}"] = out[:, :3], out[:, 3:]
        return trial.replace(**changes)


def find_held_samples(trial: Trial) -> HeldSamples | None:
    """The rows each IMU holds while it moves (module docstring); None when neither holds any.

    Parameters
    ----------
    trial : Trial
    """
    masks = []
    for imu in (1, 2):
        acc, gyr = getattr(trial, f"acc{imu}"), getattr(trial, f"gyr{imu}")
        # One column first: on most trials no rate repeats, and the other columns are not read.
        rows = np.flatnonzero(gyr[1:, 0] == gyr[:-1, 0]) + 1
        rows = rows[np.all(gyr[rows] == gyr[rows - 1], axis=1) & np.all(acc[rows] == acc[rows - 1], axis=1)]
        rows = rows[np.einsum("ij,ij->i", gyr[rows], gyr[rows]) > MOVING_RAD_S**2]
        mask = np.zeros(trial.n_samples, dtype=bool)
        mask[rows] = True
        masks.append(mask)
    if not (masks[0].any() or masks[1].any()):
        return None
    return HeldSamples(*masks)
