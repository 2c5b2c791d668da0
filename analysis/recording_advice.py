"""What the estimate found wrong with the recording itself, and what to record differently next time.

:mod:`analysis.identifiability_findings` says which motion is missing. The estimator's data checks say
more: no rest phase for the gyroscope biases, IMUs that moved on their mounts, sensors at their range
limit, clocks that were not synchronised, an IMU slower than the file, a start or end before the IMUs
were on, a strap that slipped. The estimate already corrects or allows for each of them (its
``reasons`` say how); these findings turn them into advice for the next recording, so that a report's
"What to do" does not say "nothing" under reasons that ask for rest phases or firmer mounts.
"""

from __future__ import annotations

from analysis.finding import Finding
from estimation import AxisEstimate
from estimation.saturation import describe_columns

__all__ = ["WANDER_SHARE", "recording_findings"]

#: The mounts' axis wander counts as a problem of the recording when it makes up at least this share
#: of the larger reported std (in quadrature: a share of 0.5 is a quarter of its variance).
WANDER_SHARE = 0.5


def recording_findings(estimate: AxisEstimate) -> tuple[Finding, ...]:
    """The findings about the recording (not the motion) an estimate's data checks support.

    Parameters
    ----------
    estimate : AxisEstimate

    Returns
    -------
    tuple of Finding
        Only the checks that found something; each with advice. ``ok`` is False where the recording
        limits the accuracy (biases not removed, mounts that moved, data left out at a range limit),
        True where the estimate corrected it (clock offsets, held samples, unfit ends, a slipped strap).
    """
    out = []
    bias = estimate.bias_axis_std_deg
    if estimate.bias_source == "none" and bias is not None and max(bias) > 0.0:
        out.append(
            Finding(
                "gyro_bias_rest",
                False,
                "no rest phase with both segments still was found, so the gyroscope biases were not "
                f"removed; the bias of a typical gyroscope adds {bias[0]:.2g} deg (j1) and {bias[1]:.2g} deg "
                "(j2) to the stds",
                "start and end the recording with 3 s of rest, both segments still, or pass the known "
                "biases (EstimationOptions.gyr1_bias_rad_s and gyr2_bias_rad_s)",
            )
        )
    wander = estimate.axis_wander_deg
    stds = [s for s in (estimate.j1_std_deg, estimate.j2_std_deg) if s is not None]
    # Without a rest phase the biases left in the data turn the orientations the wander is measured
    # on: the rest phase comes first, and the mounts are not blamed for what it may explain.
    if not out and wander is not None and stds and wander >= WANDER_SHARE * max(stds):
        out.append(
            Finding(
                "mounts",
                False,
                f"the hinge axis as the two sensors see it wanders by {wander:.2g} deg over the trial: the "
                "IMUs moved on their mounts, or the joint is not an exact hinge; that is most of the "
                f"std ({max(stds):.2g} deg)",
                "fasten the IMUs firmly to the segments (over bone rather than soft tissue, on a rigid "
                "plate rather than foam); a longer recording does not average this out",
            )
        )
    if estimate.saturated_columns is not None:
        kinds = {name[:3] for name, _, _ in estimate.saturated_columns}
        ranges = " and ".join(
            text
            for kind, text in (("gyr", "a gyroscope range above the fastest rotation"),
                               ("acc", "an accelerometer range above the largest acceleration"))
            if kind in kinds
        )  # fmt: skip
        out.append(
            Finding(
                "saturation",
                False,
                f"values at a sensor's range limit ({describe_columns(estimate.saturated_columns)}): the "
                f"hinge constraints do not hold there, and {estimate.saturation_excluded_s:.2f} s of data "
                "around them were left out",
                f"record with {ranges} (a wider full-scale setting of the IMU), or move more slowly",
            )
        )
    if estimate.time_offset_s is not None or estimate.time_offset_segments is not None:
        what = (
            f"offset by {1e3 * estimate.time_offset_s:+.3g} ms"
            if estimate.time_offset_s is not None
            else "offset by an amount that changed during the recording"
        )
        out.append(
            Finding(
                "clock_offset",
                True,
                f"the IMUs' clocks were {what}; the estimate re-paired the samples",
                "synchronise the IMUs (a shared start trigger or clock), or record both IMUs' time "
                "stamps and resample them onto one time base",
            )
        )
    held = estimate.held_samples
    if held is not None and max(held) > 0:
        out.append(
            Finding(
                "held_samples",
                True,
                f"rows held from the row before (IMU 1: {held[0]}, IMU 2: {held[1]}): an IMU ran slower "
                "than the file's rate; the estimate filled them in",
                "record both IMUs at the file's sampling rate",
            )
        )
    if estimate.mount_shift is not None:
        out.append(
            Finding(
                "mount_shift",
                True,
                "an IMU moved on its segment during the recording; the estimate used the longer part",
                "fasten the straps so that the IMUs cannot slip, and calibrate again after any knock",
            )
        )
    elif estimate.fitted_rows is not None:
        first, stop = estimate.fitted_rows
        out.append(
            Finding(
                "unfit_ends",
                True,
                "the start or end of the trial did not fit a hinge; the estimate used rows "
                f"{first}-{stop - 1}",
                "mount both IMUs before the recording starts and stop it before they come off, or cut the "
                "file to the calibration motion",
            )
        )
    return tuple(out)
