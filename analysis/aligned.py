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
sensitivity) have to see the same samples, weighted as the estimate weighted them: where its
accelerometer weights allowed for a mount tilt (``AxisEstimate.acc_tilt_deg``), :func:`aligned_problem`
gives the problem that holds it fixed.
"""

from __future__ import annotations

import dataclasses

from estimation import AxisEstimate, HingeAxisProblem, Trial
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


def aligned_problem(problem: HingeAxisProblem, estimate: AxisEstimate) -> HingeAxisProblem:
    """``problem`` with the accelerometer weights the estimate was fitted with.

    Where the estimate allowed for a mount tilt (``acc_tilt_deg``, found from its axis wander), a
    problem whose options give that tilt (``EstimationOptions.acc_tilt_deg``) and derive none of their
    own, so that :meth:`~estimation.HingeAxisProblem.evaluate` at the estimate's axes weights the
    samples as its fit did; ``problem`` itself otherwise.
    """
    tilt = estimate.acc_tilt_deg
    if tilt is None or problem.options.acc_tilt_deg == tilt:
        return problem
    return HingeAxisProblem(dataclasses.replace(problem.options, acc_tilt_deg=tilt, wander_acc_weights=False))
