"""The trial as an estimate saw it: IMU 2 shifted by the clock offset the estimate removed.

An estimate that found and removed a clock offset between the IMUs (``AxisEstimate.time_offset_s``,
:mod:`estimation.time_offset`; or one that changed during the recording,
``AxisEstimate.time_offset_segments``) was fitted to the trial with IMU 2's samples shifted by whole
samples;
the analyses of that estimate (information, residuals, landscape, sensitivity) have to see the same
samples.
"""

from __future__ import annotations

from estimation import AxisEstimate, Trial
from estimation.time_offset import repaired_trial, shifted_trial


def aligned_trial(trial: Trial, estimate: AxisEstimate) -> Trial:
    """``trial`` with IMU 2 shifted by the estimate's clock offset (or its segments); ``trial`` without.

    A trial that is already shifted (fewer samples than the estimate's ``n_samples``) is returned as
    it is, so the function can be applied twice.

    Parameters
    ----------
    trial : Trial
        The trial the estimate was computed from.
    estimate : AxisEstimate

    Returns
    -------
    Trial
    """
    offset = getattr(estimate, "time_offset_s", None)
    segments = getattr(estimate, "time_offset_segments", None)
    if (offset is None and segments is None) or trial.n_samples != estimate.n_samples:
        return trial
    if segments is not None:
        return repaired_trial(trial, tuple(segments))
    return shifted_trial(trial, int(round(offset * trial.sampling_rate_hz)))
