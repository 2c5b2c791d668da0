"""The trial as an estimate saw it: held samples interpolated, IMU 2 re-paired by the clock offset.

An estimate was fitted to the trial with the rows an IMU held interpolated
(``AxisEstimate.held_samples``, :mod:`estimation.held_samples`), without a start or end that did not
fit a hinge at all or the part of the trial on the other side of a row where an IMU moved on its
segment (``AxisEstimate.fitted_rows``, :mod:`estimation.unfit_ends`, :mod:`estimation.mount_shift`)
and, where it found
a clock offset between the IMUs, with IMU 2's samples re-paired by whole samples and the rest of a
sample recorded for the preparation to interpolate
(``AxisEstimate.time_offset_s``, :func:`estimation.time_offset.delayed_trial`;
``AxisEstimate.time_offset_segments`` where the offset changed during the recording,
:mod:`estimation.clock_segments`). The analyses of that estimate (information, residuals, landscape,
sensitivity) have to see the same samples.
"""

from __future__ import annotations

from estimation import AxisEstimate, Trial
from estimation.held_samples import find_held_samples
from estimation.time_offset import delayed_trial, repaired_trial

#: ``metadata`` key of a trial :func:`aligned_trial` changed: applied again, it returns the trial as it is.
ALIGNED_KEY = "aligned_to_estimate"


def aligned_trial(trial: Trial, estimate: AxisEstimate) -> Trial:
    """``trial`` as the estimate fitted it: held samples filled, unfit ends cut, IMU 2 re-paired.

    A trial this function changed carries ``metadata[ALIGNED_KEY] = True`` and is returned as it is,
    so the function can be applied twice (a re-pairing in segments keeps the number of samples, so the
    count alone cannot tell).

    Parameters
    ----------
    trial : Trial
        The trial the estimate was computed from.
    estimate : AxisEstimate

    Returns
    -------
    Trial
    """
    if trial.metadata.get(ALIGNED_KEY) or trial.n_samples != estimate.n_samples:
        return trial  # already aligned
    aligned = trial
    if getattr(estimate, "held_samples", None) is not None:
        found = find_held_samples(aligned)
        aligned = aligned if found is None else found.filled(aligned)
    rows = getattr(estimate, "fitted_rows", None)
    if rows is not None:
        aligned = aligned.segment(*rows)
    offset = getattr(estimate, "time_offset_s", None)
    segments = getattr(estimate, "time_offset_segments", None)
    if segments is not None:
        aligned = repaired_trial(aligned, tuple(segments))
    elif offset is not None:
        aligned = delayed_trial(aligned, offset * aligned.sampling_rate_hz)
    if aligned is trial:
        return trial
    return aligned.replace(metadata={**aligned.metadata, ALIGNED_KEY: True})
