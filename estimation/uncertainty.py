"""What the reported standard deviations count beyond the Cramer-Rao part.

:meth:`estimation.HingeAxisProblem.solve` reports for each axis the root sum of squares of

- the statistical part: the Cramer-Rao bound from the effective information (or the fused estimate's
  combination with the orientation cross-check, :mod:`estimation.fusion`);
- the gyroscope bias left in the data (:mod:`estimation.bias_sensitivity`), less the cross-check's
  share of a fused estimate, which does not move with the constraint's bias;
- the axis wander, when the residuals show the hinge model violated: the orientation cross-check's
  hinge residual while the sensors move (rest phases inform nothing and would dilute it) beyond what
  the orientation filters leave on an exact rigid hinge (``EXACT_HINGE_MOTION_RESIDUAL_DEG``). It is
  shared by both estimators and by every block of a trial, so neither the Cramer-Rao bound nor a
  jackknife sees it (``docs/estimation.md``).

The test for a violated hinge model is here too: it decides whether the wander counts; and the mount
tilt the accelerometer weights allow for, from the same residual over the whole trial.
"""

from __future__ import annotations

import math

import numpy as np

from estimation.options import EstimationOptions
from estimation.prepared import PreparedTrial
from estimation.reasons import (
    EXACT_HINGE_MOTION_RESIDUAL_DEG,
    EXACT_HINGE_RESIDUAL_DEG,
    unmeasured_wander_reason,
    wander_reason,
)

__all__ = [
    "CHI_SQUARE_EXCESS_FLOOR",
    "CHI_SQUARE_EXCESS_SIGMAS",
    "hinge_model_violated",
    "mount_tilt_deg",
    "with_axis_wander",
    "with_bias_part",
]

#: The fit is worse than the noise model allows when the reduced chi-square exceeds one by this many
#: of its standard deviations ``sqrt(2 / n)`` (and by at least ``CHI_SQUARE_EXCESS_FLOOR``).
CHI_SQUARE_EXCESS_SIGMAS = 8.0

#: ... the least excess that counts, whatever the number of samples.
CHI_SQUARE_EXCESS_FLOOR = 0.5


def hinge_model_violated(data: PreparedTrial, opts: EstimationOptions, reduced_chi_square: float) -> bool:
    """Whether the residuals show the hinge model violated, beyond the sensors' noise.

    Either the relative gyroscope model error estimated from the residuals changed the weights, or the
    fit is significantly worse than the noise model allows: a reduced chi-square above
    ``1 + max(CHI_SQUARE_EXCESS_FLOOR, CHI_SQUARE_EXCESS_SIGMAS sqrt(2 / n_effective))``. The second
    catches violations the relative error cannot describe, e.g. a joint whose small off-axis rotations
    follow the flexion angle, seen mostly where a segment rotates about the axis itself.

    Parameters
    ----------
    data : PreparedTrial
        The prepared trial, with the model error the estimate was weighted with.
    opts : EstimationOptions
        The options the trial was solved with (their noise model's own model error is the baseline).
    reduced_chi_square : float
        Cost at the solution over the effective number of samples less four (dimensionless).

    Returns
    -------
    bool
    """
    if data.noise.gyr_relative_error > opts.noise.gyr_relative_error:
        return True
    n = max(data.n_effective - 4.0, 1.0)
    excess = max(CHI_SQUARE_EXCESS_FLOOR, CHI_SQUARE_EXCESS_SIGMAS * np.sqrt(2.0 / n))
    return reduced_chi_square > 1.0 + excess


def with_bias_part(
    stds_deg: tuple[float, float], bias_axis_deg: np.ndarray, crosscheck_share: tuple[float, float]
) -> tuple[tuple[float, float], np.ndarray]:
    """Add the bias part to the statistical stds, less the cross-check's share of a fused estimate.

    Parameters
    ----------
    stds_deg : tuple of 2 floats
        Statistical standard deviation of each axis, degrees.
    bias_axis_deg : ndarray, shape (2,)
        Standard deviation each axis gets from the gyroscope bias left in the data, degrees.
    crosscheck_share : tuple of 2 floats
        Weight of the orientation cross-check in each fused axis, 0..1 (0 when not fused).

    Returns
    -------
    stds_deg : tuple of 2 floats
        ``hypot(stds, bias part)``, degrees.
    bias_axis_deg : ndarray, shape (2,)
        The bias part that was added, degrees.
    """
    bias = np.asarray(bias_axis_deg, dtype=np.float64) * (1.0 - np.asarray(crosscheck_share))
    return (float(np.hypot(stds_deg[0], bias[0])), float(np.hypot(stds_deg[1], bias[1]))), bias


def with_axis_wander(
    stds_deg: tuple[float, float],
    residual_rms_deg: float | None,
    model_error: float,
    unavailable_reason: str = "",
    *,
    biases_removed: bool = True,
) -> tuple[tuple[float, float], float | None, str | None]:
    """Add the axis wander a violated hinge model shows to both stds.

    The wander is ``sqrt(residual^2 - EXACT_HINGE_MOTION_RESIDUAL_DEG^2)`` where the cross-check's
    hinge residual while the sensors move exceeds ``EXACT_HINGE_MOTION_RESIDUAL_DEG``, and nothing
    below it. Without a hinge fit at all (``residual_rms_deg`` None) the stds stay as they are and
    the reason says that they leave the wander out.

    Parameters
    ----------
    stds_deg : tuple of 2 floats
        Standard deviation of each axis so far, degrees.
    residual_rms_deg : float or None
        RMS angle of the orientation cross-check's hinge residual while the sensors move
        (``CrossCheck.motion_residual_rms_deg``), degrees; None when the cross-check could not fit a
        hinge.
    model_error : float
        Relative gyroscope model error of the estimate (dimensionless), quoted in the reason.
    unavailable_reason : str, optional
        Why the cross-check could not fit a hinge (with ``residual_rms_deg`` None).
    biases_removed : bool, default True
        False where the gyroscope biases stayed in the data (the reason names them as a cause).

    Returns
    -------
    stds_deg : tuple of 2 floats
        The stds with the wander, degrees.
    wander_deg : float or None
        The wander added, degrees; None when none was.
    reason : str or None
        What the estimate's reasons should say; None when the residual is within the exact-hinge level.
    """
    if residual_rms_deg is None:
        return stds_deg, None, unmeasured_wander_reason(model_error, unavailable_reason)
    if not residual_rms_deg > EXACT_HINGE_MOTION_RESIDUAL_DEG:
        return stds_deg, None, None
    wander = math.sqrt(residual_rms_deg**2 - EXACT_HINGE_MOTION_RESIDUAL_DEG**2)
    stds = (float(np.hypot(stds_deg[0], wander)), float(np.hypot(stds_deg[1], wander)))
    return stds, wander, wander_reason(wander, residual_rms_deg, biases_removed=biases_removed)


def mount_tilt_deg(residual_rms_deg: float | None) -> float | None:
    """The mount tilt the accelerometer weights allow for, from the cross-check's residual, degrees.

    ``sqrt(residual^2 - EXACT_HINGE_RESIDUAL_DEG^2)`` with the hinge residual over the whole trial
    (``CrossCheck.residual_rms_deg``), rest phases included: the tilt's variance is added to every
    accelerometer sample (:func:`estimation.prepared.with_mount_tilt`), the still ones too, where
    the accelerometer counts most. This keeps the weights calibrated in ``docs/estimation.md``
    ("Accelerometer weights on soft mounts"); the axis wander of the stds is measured while the
    sensors move (:func:`with_axis_wander`).

    Parameters
    ----------
    residual_rms_deg : float or None
        RMS angle of the orientation cross-check's hinge residual over the trial, degrees.

    Returns
    -------
    float or None
        The tilt, degrees; None without a hinge fit or at most the exact-hinge level.
    """
    if residual_rms_deg is None or not residual_rms_deg > EXACT_HINGE_RESIDUAL_DEG:
        return None
    return math.sqrt(residual_rms_deg**2 - EXACT_HINGE_RESIDUAL_DEG**2)
