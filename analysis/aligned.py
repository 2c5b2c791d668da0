"""The trial as an estimate saw it: held samples interpolated, IMU 2 re-paired by the clock offset.

An estimate was fitted to the trial with the rows an IMU held interpolated
(``AxisEstimate.held_samples``, :mod:`estimation.held_samples`), without a start or end that did not
fit a hinge at all (``AxisEstimate.fitted_rows``, :mod:`estimation.unfit_ends`) and, where it found
a clock offset between the IMUs, with IMU 2's samples shifted by whole samples
(``AxisEstimate.time_offset_s``, :mod:`estimation.time_offset`;
``AxisEstimate.time_offset_segments`` where the offset changed during the recording,
:mod:`estimation.clock_segments`). The analyses of that estimate (information, residuals, landscape,
sensitivity) have to see the same samples.
"""

from __future__ import annotations

from estimation import AxisEstimate, Trial
from estimation.held_samples import find_held_samples
from estimation.time_offset import repaired_trial, shifted_trial


def aligned_trial(trial: Trial, estimate: AxisEstimate) -> Trial:
    """``trial`` as the estimate fitted it: held samples filled, unfit ends cut, IMU 2 re-paired.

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
    if trial.n_samples != estimate.n_samples:
        return trial  # already aligned
    if getattr(estimate, "held_samples", None) is not None:
        found = find_held_samples(trial)
        trial = trial if found is None else found.filled(trial)
    rows = getattr(estimate, "fitted_rows", None)
    if rows is not None:
        trial = trial.segment(*rows)
    if offset is None and segments is None:
        return trial
    if segments is not None:
        return repaired_trial(trial, tuple(segments))
    return shifted_trial(trial, int(round(offset * trial.sampling_rate_hz)))
