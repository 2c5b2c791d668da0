"""Errors in the timing of the two IMUs, removed around a solve: one clock offset, then segments.

Where the residuals show the hinge model violated, :meth:`estimation.HingeAxisProblem.solve` asks
:func:`remove_timing_errors` whether IMU 2's samples are paired with the wrong ones of IMU 1:

1. one offset for the whole recording (:mod:`estimation.time_offset`): beyond 0.2 s without axes,
   then at the axes;
2. at the axes of what step 1 kept, an offset that changes during the recording
   (:mod:`estimation.clock_segments`): dropped samples, a clock that runs fast;
3. where no segments were re-paired, the one offset to a fraction of a sample
   (:func:`estimation.time_offset.continuous_offset`): kept where it lowers the cost at the axes to
   :data:`estimation.time_offset.SUSPECT_COST_RATIO` or less and the fit with it leaves
   :data:`FRACTION_FIT_RATIO` of the residual or less (after a whole shift: where both are lower at all).

Each correction is solved again and kept only when that fit leaves a fraction of the mean squared
gyroscope residual of the fit before it (each at its own axes): half for one offset, and
:data:`SEGMENTS_COST_RATIO` for segments. Segments are also tried against each of their shifts applied
to the whole trial, and kept only where they fit clearly better (:data:`SIMPLER_MODEL_RATIO`).
Unless that residual fell to :data:`SELF_EVIDENT_RATIO` or less, the relative orientation must confirm
the correction too: the orientation cross-check's hinge residual must fall to
:data:`ORIENTATION_RESIDUAL_RATIO` of its value or less (where both fits have one).

The searches see the rates despiked and low-passed as the solver's samples are
(:func:`_search_rates`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from estimation.clock_segments import ClockSegments, find_clock_segments
from estimation.prepared import PreparedTrial
from estimation.preprocessing import despike
from estimation.reasons import (
    clock_segments_reason,
    fractional_offset_reason,
    rest_lost_reason,
    time_offset_reason,
    unconfirmed_pairing_reason,
    weak_large_offset_reason,
)
from estimation.spectral import band_limit
from estimation.time_offset import (
    LARGE_OFFSET_COST_RATIO,
    OFFSET_COST_RATIO,
    SUSPECT_COST_RATIO,
    TimeOffset,
    axis_search_samples,
    continuous_offset,
    delayed_trial,
    find_time_offset,
    find_time_offset_without_axes,
    lifted_shift_costs,
    repaired_trial,
    shifted_trial,
    time_offset_at,
)
from estimation.trial import Trial
from estimation.verdict import NOT_IDENTIFIABLE

#: Segments of different shift are kept when the fit with them leaves this fraction of the mean
#: squared gyroscope residual of the fit with one shift, or less. Measured on the development
#: recordings: 0.003-0.06 with three samples dropped half-way, 0.03-0.6 with a clock 0.2 % fast
#: (foam `ry`: 0.62, where the axes improved from 5.6 to 1.0 deg), and no segments found on the
#: recordings as they are.
SEGMENTS_COST_RATIO = 0.7

#: Segments are preferred to the best of their shifts applied to the whole trial only when they leave
#: less than this fraction of its mean squared gyroscope residual. Measured: a constant offset of
#: one (three) samples that segments show on part of a foam recording leaves 0.44 (0.53) with the
#: segments and 0.14 (0.03) with the whole shift; three dropped samples leave 0.06 with the segments
#: and 1.7 with their shift throughout.
SIMPLER_MODEL_RATIO = 0.8

#: A shift to a fraction of a sample where none was applied before is kept when the fit with it
#: leaves this fraction of the mean squared gyroscope residual of the fit without it, or less.
#: Measured on the development recordings delayed by 0.5-2.5 samples: 0.00-0.37 where the cost at the
#: axes had fallen to 0.8 or less; 0.84-0.85 on two 10 s windows of the `rx` recording as it is,
#: whose cost had fallen to 0.76-0.78 at -2 samples (and whose axes the shift moved by up to 4 deg).
FRACTION_FIT_RATIO = 0.7

#: Passes that place the shift to a fraction of a sample, each at the axes of the fit before it.
FRACTION_PASSES = 2

#: A shift that moves by less than this (samples) from the one applied is not solved again.
FRACTION_MOVE_SAMPLES = 0.05

#: A re-pairing that passes its gyroscope test is kept only where the orientation cross-check's hinge
#: residual of the fit with it is at most this fraction of that of the fit without it (where both fits
#: have one). A clock offset turns the relative orientation away from a hinge as much as it spoils
#: the gyroscope constraint: removing the offsets of the perturbed development recordings took the
#: residual to 0.27-0.71 of its value, and to 0.37-0.88 on simulated foam and skin mounts. Pairings
#: the gyroscope constraint preferred on simulated trials without that offset (a motion repeating
#: itself 2.5 s later, a foam mount's 10.5 Hz wobble) left 0.97-1.45 of it.
ORIENTATION_RESIDUAL_RATIO = 0.9

#: ... unless its fit leaves this fraction of the mean squared gyroscope residual or less: no wobble or
#: repeated motion came near that (0.30-0.66 on the simulated trials above), and the sensor fusion
#: behind the cross-check is itself thrown by what a clock offset's data can hold (glitches an offset
#: brings within two samples of each other pass for a knock and turn its orientations).
SELF_EVIDENT_RATIO = 0.1

#: ``solve(trial) -> ((estimate, prepared trial), held warnings)``.
SolveFunction = Callable[[Trial], tuple[tuple[Any, PreparedTrial], list]]


@dataclasses.dataclass(frozen=True)
class Pairing:
    """What :func:`remove_timing_errors` found, and the estimate to return.

    Attributes
    ----------
    estimate : AxisEstimate
        The fit to the re-paired samples (the given estimate when nothing was removed).
    held : list of (str, type)
        The warnings of that fit, held back.
    reasons : tuple of str
        Reasons to add to the estimate's (each removed error, or one only suspected).
    warnings : tuple of str
        Reasons to warn about (``DataWarning``), before the fit's own warnings.
    shift_samples : float or None
        The one shift of IMU 2 applied, samples (whole samples re-paired, a fraction interpolated:
        :func:`estimation.time_offset.delayed_trial`); None without one.
    segments : tuple of (int, int) or None
        ``(first_row, shift_samples)`` of IMU 2 applied in segments (in the trial's rows); None without.
    prepared : PreparedTrial or None
        The prepared trial ``estimate`` was fitted to; None after a re-pairing in segments.
    """

    estimate: Any
    held: list
    reasons: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    shift_samples: float | None = None
    segments: tuple[tuple[int, int], ...] | None = None
    prepared: PreparedTrial | None = None


def unbiased_rates(prepared: PreparedTrial, trial: Trial) -> tuple[np.ndarray, np.ndarray]:
    """The trial's rates less the biases the prepared trial removed, (N, 3) each, rad/s."""
    bias1 = np.zeros(3) if prepared.bias1 is None else prepared.bias1
    bias2 = np.zeros(3) if prepared.bias2 is None else prepared.bias2
    return trial.gyr1 - bias1, trial.gyr2 - bias2


def _search_rates(
    prepared: PreparedTrial, trial: Trial, noise: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """The rates the offset searches compare, (N, 3) each, rad/s, and their white-noise std, rad/s.

    :func:`unbiased_rates`, despiked and low-passed as the solver's samples were (at
    ``prepared.lowpass_hz``, every sample kept; the same zero-phase filter on both IMUs leaves their
    pairing as it is). A glitch's square would outweigh the motion in the cost of each shift: ten per
    gyroscope gave every development recording a 2.4-4.3 s "offset" to try, and hid a 24 ms one at
    the axes. A soft mount's wobble above the cutoff would too: on simulated foam mounts (10.5 Hz) it
    made the cost oscillate with the wobble's period, lowest at shifts of 9-19 samples (100 Hz)
    without any offset, and hid offsets of 12 samples that moved the axes by 8-20 deg.
    """
    rate = trial.sampling_rate_hz
    rates = despike(np.hstack(unbiased_rates(prepared, trial)), rate, noise)
    if prepared.lowpass_hz is not None:
        band = band_limit(rates, rate, prepared.lowpass_hz, min_samples=trial.n_samples + 1)
        rates, noise = band.signals, noise * math.sqrt(band.noise_fraction)
    return rates[:, :3], rates[:, 3:], noise


def _hinge_residual(estimate: Any) -> float | None:
    """The orientation cross-check's hinge residual of an estimate, deg; None without one."""
    check = estimate.crosscheck
    return None if check is None else check.residual_rms_deg


def _unconfirmed(after: Any, before: Any, words: str) -> str | None:
    """Why the fit ``after`` of a re-pairing is not kept over ``before``; None where nothing says so.

    A re-pairing must keep the rest phases with both segments still that the fit before it found (a
    true clock offset pairs them, a motion paired with itself pulls them apart: two equal swings of a
    designed sequential protocol 2.25 s apart fitted 5-6 times better and came out 89 deg off). Unless
    the gyroscope residual fell to :data:`SELF_EVIDENT_RATIO` or less, the relative orientation must
    fit a hinge better with it too (:data:`ORIENTATION_RESIDUAL_RATIO`). ``words`` name the re-pairing
    (for the reason).
    """
    if before.bias_source == "rest" and after.bias_source != "rest":
        # Both segments still is an event in real time: the pairing that keeps it together is right.
        return rest_lost_reason(words, before.rest_s)
    if _residual_ratio(after, before) <= SELF_EVIDENT_RATIO:
        return None
    residual, unpaired = _hinge_residual(after), _hinge_residual(before)
    if residual is None or unpaired is None or residual <= ORIENTATION_RESIDUAL_RATIO * unpaired:
        return None
    return unconfirmed_pairing_reason(words, residual, unpaired)


def _shift_words(shift_samples: float, sampling_rate_hz: float) -> str:
    """``"IMU 2 shifted by +18.82 samples (188 ms)"``."""
    return f"IMU 2 shifted by {shift_samples:+.4g} samples ({1e3 * shift_samples / sampling_rate_hz:+.3g} ms)"


def _residual_ratio(after: Any, before: Any) -> float:
    """Mean squared gyroscope residual of one fit over another's, each at its own axes (at most 1)."""
    if not before.gyr_rms_rad_s > 0.0:
        return 1.0
    return min(1.0, (after.gyr_rms_rad_s / before.gyr_rms_rad_s) ** 2)


def remove_timing_errors(
    trial: Trial,
    estimate: Any,
    data: PreparedTrial,
    held: list,
    solve: SolveFunction,
    gyr_noise_rad_s: float,
) -> Pairing:
    """Look for a clock offset, then for segments of different offset, and remove what is found.

    Parameters
    ----------
    trial : Trial
    estimate : AxisEstimate
        The fit to ``trial`` as it is, which showed the hinge model violated.
    data : PreparedTrial
        Its prepared trial (for the biases removed).
    held : list
        Its held-back warnings.
    solve : callable
        ``solve(trial) -> ((estimate, prepared trial), held warnings)``.
    gyr_noise_rad_s : float
        White-noise std of each rate component, rad/s.

    Returns
    -------
    Pairing
    """
    pairing, fitted = _whole_samples(trial, estimate, data, held, solve, gyr_noise_rad_s)
    if pairing.segments is not None:
        return pairing
    return _with_fraction(trial, pairing, fitted, estimate, solve, gyr_noise_rad_s)


def repair_at_shift(
    trial: Trial,
    estimate: Any,
    data: PreparedTrial,
    held: list,
    solve: SolveFunction,
    gyr_noise_rad_s: float,
    shift_samples: int,
) -> Pairing:
    """Re-pair IMU 2 near a shift another fit found, where the fit with it is clearly better.

    For the pairing check's best fit (:attr:`estimation.pairing_check.PairingCheck.candidate`): the
    trial is solved with IMU 2 shifted by ``shift_samples``, the search at those axes places the
    offset to the sample, and the shift is kept where that fit leaves
    :data:`~estimation.time_offset.OFFSET_COST_RATIO` of the mean squared gyroscope residual of
    ``estimate`` or less and the relative orientation does not speak against it; then it is placed
    to a fraction of a sample (:func:`remove_timing_errors`' last step). Parameters as there, with
    ``data`` the prepared trial of ``estimate``; the pairing as it came where nothing is kept.
    """
    searched = _search_rates(data, trial, gyr_noise_rad_s)
    offset, shifted, shifted_data, shifted_held, _ = _offset_without_axes(
        trial, estimate, data, solve, gyr_noise_rad_s, searched, int(shift_samples), OFFSET_COST_RATIO
    )
    if offset is None or not offset.corrected:
        return Pairing(estimate=estimate, held=held, prepared=data)
    reason = time_offset_reason(offset)
    pairing = Pairing(shifted, shifted_held, (reason,), (reason,), shift_samples=offset.shift_samples)
    return _with_fraction(trial, pairing, shifted_data, estimate, solve, gyr_noise_rad_s)


def _whole_samples(
    trial: Trial, estimate: Any, data: PreparedTrial, held: list, solve: SolveFunction, gyr_noise_rad_s: float
) -> tuple[Pairing, PreparedTrial]:
    """:func:`remove_timing_errors` in whole samples: the pairing and the prepared trial of its estimate."""
    pairing = Pairing(estimate=estimate, held=held)
    offset, shifted, shifted_data, shifted_held, note = _one_offset(
        trial, estimate, data, solve, gyr_noise_rad_s
    )
    if note is not None:
        pairing = dataclasses.replace(pairing, reasons=(note,))
    elif offset is not None:
        reason = time_offset_reason(offset)
        if not offset.corrected:
            pairing = dataclasses.replace(pairing, reasons=(reason,))
        else:
            pairing = Pairing(
                estimate=shifted,
                held=shifted_held,
                reasons=(reason,),
                warnings=(reason,),
                shift_samples=offset.shift_samples,
            )
            # Segments are looked for even where the shifted fit no longer looks violated: in slow
            # motion, one shift between those of two segments fits both well enough.
            data = shifted_data
    base = pairing.shift_samples or 0
    found = _segments(trial, base, pairing.estimate, data, gyr_noise_rad_s)
    if found is None:
        return pairing, data
    rate = trial.sampling_rate_hz
    # A constant offset that only parts of the trial show (a soft mount hides it where the motion is
    # slow) gives segments too: each of their shifts is tried for the whole trial as well.
    (fit, _), fit_held = solve(repaired_trial(trial, found.segments))
    constants = []
    for shift in dict.fromkeys(shift for _, shift in found.segments if shift != base):
        (whole, whole_data), whole_held = solve(shifted_trial(trial, shift))
        constants.append((whole.gyr_rms_rad_s, shift, whole, whole_data, whole_held))
    if constants:
        rms, shift, whole, whole_data, whole_held = min(constants, key=lambda candidate: candidate[0])
        if not fit.gyr_rms_rad_s**2 < SIMPLER_MODEL_RATIO * rms**2:
            ratio = _residual_ratio(whole, estimate)
            words = _shift_words(shift, rate)
            if ratio <= OFFSET_COST_RATIO and _unconfirmed(whole, estimate, words) is None:
                gyr1, gyr2, noise = _search_rates(data, shifted_trial(trial, base), gyr_noise_rad_s)
                located = time_offset_at(gyr1, gyr2, whole.j1, whole.j2, noise, rate, shift - base)
                offset = TimeOffset(
                    shift_samples=shift, offset_s=located.offset_s + base / rate, cost_ratio=ratio
                )
                reason = time_offset_reason(offset)
                return Pairing(whole, whole_held, (reason,), (reason,), shift_samples=shift), whole_data
    ratio = _residual_ratio(fit, pairing.estimate)
    if not ratio <= SEGMENTS_COST_RATIO:
        return pairing, data
    note = _unconfirmed(fit, pairing.estimate, f"IMU 2 re-paired in segments ({found.describe(rate)})")
    if note is not None:
        return dataclasses.replace(pairing, reasons=(*pairing.reasons, note)), data
    reason = clock_segments_reason(dataclasses.replace(found, cost_ratio=ratio), rate)
    # One offset applied before is part of the segments' shifts: its reason would describe the wrong pairing.
    return Pairing(fit, fit_held, (reason,), (reason,), segments=found.segments), data


def _with_fraction(
    trial: Trial, pairing: Pairing, data: PreparedTrial, unshifted: Any, solve: SolveFunction, noise: float
) -> Pairing:
    """``pairing`` with IMU 2 re-paired to a fraction of a sample where that fits better.

    At the axes of ``pairing.estimate`` (IMU 2 shifted by its whole samples, ``data`` its prepared
    trial), the shift to a fraction of a sample that minimises the gyroscope cost
    (:func:`estimation.time_offset.continuous_offset`) is applied when it lowers that cost to
    :data:`estimation.time_offset.SUSPECT_COST_RATIO` of the cost without a further shift or less (or
    at all, after a whole shift was applied), and kept when the fit with it leaves
    :data:`FRACTION_FIT_RATIO` of the mean squared gyroscope residual of the fit before it or less (or
    less at all, after a whole shift). The shift is placed again at each new fit's axes, up
    to :data:`FRACTION_PASSES` times. Not where the verdict is ``"not_identifiable"``: a gyroscope bias
    left in a short trial made the cost fall to 0.78 at 65 ms there. ``unshifted``: the fit to the
    trial as it is (for the reason).
    """
    pairing = dataclasses.replace(pairing, prepared=data)
    if pairing.estimate.identifiability == NOT_IDENTIFIABLE:
        return pairing  # axes the data do not determine place no offset
    rate = trial.sampling_rate_hz
    base = pairing.shift_samples or 0
    whole = int(round(base))
    # IMU 1's sample k with IMU 2's k + whole, as shifted_trial pairs them (without building the trial).
    first, last = max(0, -whole), min(trial.n_samples, trial.n_samples - whole)
    current, current_data, current_held, total = pairing.estimate, data, pairing.held, float(base)
    for _ in range(FRACTION_PASSES):
        gyr1, gyr2, search_noise = _search_rates(current_data, trial, noise)
        paired = (gyr1[first:last], gyr2[first + whole : last + whole])
        found = continuous_offset(*paired, current.j1, current.j2, search_noise, rate)
        if found is None:
            break
        extra, cost_ratio = found
        wanted = base + extra
        if abs(wanted - total) < FRACTION_MOVE_SAMPLES:
            break
        if not (cost_ratio <= SUSPECT_COST_RATIO or (total != 0.0 and cost_ratio < 1.0)):
            break
        (fit, fit_data), fit_held = solve(delayed_trial(trial, wanted))
        improvement = _residual_ratio(fit, current)
        if not (improvement <= FRACTION_FIT_RATIO or (total != 0.0 and improvement < 1.0)):
            break
        if total == 0.0:
            # A first shift must turn the relative orientation towards a hinge too; a refinement of
            # one the orientation confirmed need not.
            note = _unconfirmed(fit, current, _shift_words(wanted, rate))
            if note is not None:
                return dataclasses.replace(pairing, reasons=(*pairing.reasons, note))
        current, current_data, current_held, total = fit, fit_data, fit_held, wanted
    if current is pairing.estimate:
        return pairing
    reason = fractional_offset_reason(total, _residual_ratio(current, unshifted), rate)
    return Pairing(current, current_held, (reason,), (reason,), shift_samples=total, prepared=current_data)


def shows_clock_offset(prepared: PreparedTrial, trial: Trial, gyr_noise_rad_s: float) -> bool:
    """Whether the search without axes finds a candidate clock offset within the axis search's range.

    :func:`estimation.time_offset.find_time_offset_without_axes` on the rates the offset searches
    compare. Misread gyroscope axes leave the lifted cost where it is (it is the same for any
    orthogonal map of one IMU's rates), so a decisive minimum at another pairing speaks for a clock
    offset, which :class:`estimation.HingeAxisProblem` then looks for before it screens for misread
    axes at the axes the offset has turned. Candidates beyond that range are left out: on motions
    that move one segment at a time the lifted cost falls to about zero at many shifts.
    """
    gyr1, gyr2, _ = _search_rates(prepared, trial, gyr_noise_rad_s)
    shift = find_time_offset_without_axes(gyr1, gyr2, trial.sampling_rate_hz)
    return shift is not None and abs(shift) <= axis_search_samples(trial.sampling_rate_hz)


def search_lifted_costs(
    prepared: PreparedTrial, trial: Trial, gyr_noise_rad_s: float, max_shift: int
) -> np.ndarray:
    """The least gyroscope cost over all axes at IMU 2's shifts ``-max_shift .. max_shift`` samples.

    :func:`estimation.time_offset.lifted_shift_costs` on the rates the offset searches compare
    (:func:`_search_rates`), shape ``(2 max_shift + 1,)``; entry ``max_shift`` is the unshifted cost.
    """
    gyr1, gyr2, _ = _search_rates(prepared, trial, gyr_noise_rad_s)
    return lifted_shift_costs(gyr1, gyr2, max_shift)


def _one_offset(trial: Trial, estimate: Any, data: PreparedTrial, solve: SolveFunction, noise: float):
    """``(offset, estimate, prepared, held, note)`` with one clock offset removed.

    First the search without axes (:func:`estimation.time_offset.find_time_offset_without_axes`):
    a shift it finds is applied and the search at the axes of that solve places the offset to the
    sample (:func:`_offset_without_axes`). Where it finds none, or one within the axis search's range
    that the fit does not keep, the search at the axes of ``estimate``
    (:func:`estimation.time_offset.find_time_offset`). Without an offset, or with one only mentioned
    (``corrected`` False), ``estimate`` comes back itself; so it does where the relative orientation
    does not confirm the offset, with ``note`` saying so (None otherwise) and the offset None.
    """
    rate = trial.sampling_rate_hz
    gyr1, gyr2, search_noise = _search_rates(data, trial, noise)
    coarse = find_time_offset_without_axes(gyr1, gyr2, rate)
    if coarse is not None:
        searched = (gyr1, gyr2, search_noise)
        found = _offset_without_axes(trial, estimate, data, solve, noise, searched, coarse)
        if found[0] is not None or abs(coarse) > axis_search_samples(rate):
            return found
    offset = find_time_offset(gyr1, gyr2, estimate.j1, estimate.j2, search_noise, rate)
    if offset is None or not offset.corrected:
        return offset, estimate, data, [], None
    (final, final_data), held = solve(shifted_trial(trial, offset.shift_samples))
    if estimate.identifiability == NOT_IDENTIFIABLE and final.identifiability == NOT_IDENTIFIABLE:
        # Axes that are not identified place no offset, and a fit with it that identifies none either
        # does not confirm it: 0.6 s of skin-mounted `random_3d` got a 131 ms "offset".
        return None, estimate, data, [], None
    return _confirmed(offset, estimate, data, final, final_data, held, rate)


def _offset_without_axes(
    trial: Trial,
    estimate: Any,
    data: PreparedTrial,
    solve: SolveFunction,
    noise: float,
    searched: tuple,
    coarse: int,
    keep_ratio: float = LARGE_OFFSET_COST_RATIO,
):
    """:func:`_one_offset` from the shift ``coarse`` the search without axes found.

    ``data``: the prepared trial of ``estimate``; ``searched``: the rates that search compared and
    their noise (:func:`_search_rates`). The shift is kept where the fit with it, placed to the
    sample at its axes, leaves ``keep_ratio`` (by default
    :data:`~estimation.time_offset.LARGE_OFFSET_COST_RATIO`) of the mean squared gyroscope residual
    of ``estimate`` or less (and the relative orientation confirms it);
    the offset comes back None otherwise, with a note where the shift lies beyond the axis search's
    range and fitted better.
    """
    rate = trial.sampling_rate_hz
    gyr1, gyr2, search_noise = searched
    moved = shifted_trial(trial, coarse)
    (final, final_data), held = solve(moved)
    *moved_rates, moved_noise = _search_rates(final_data, moved, noise)
    fine = find_time_offset(*moved_rates, final.j1, final.j2, moved_noise, rate)
    total = coarse
    if fine is not None and fine.corrected:
        total += fine.shift_samples
        (final, final_data), held = solve(shifted_trial(trial, total))
    # The fits compared at their own axes: at the shifted fit's axes a soft mount's residual keeps
    # the unshifted cost within 0.6-0.8 of it (foam development recordings, 0.3 s offset).
    located = time_offset_at(gyr1, gyr2, final.j1, final.j2, search_noise, rate, total)
    offset = dataclasses.replace(located, cost_ratio=_residual_ratio(final, estimate))
    far = abs(coarse) > axis_search_samples(rate)
    if not offset.corrected:
        # Not kept; mentioned only where the fit with it was clearly better (as at the axes).
        mentioned = far and offset.cost_ratio <= SUSPECT_COST_RATIO
        return (offset if mentioned else None), estimate, data, [], None
    if offset.cost_ratio > keep_ratio:
        if not far:
            return None, estimate, data, [], None
        words, ratio = _shift_words(total, rate), offset.cost_ratio
        return None, estimate, data, [], weak_large_offset_reason(words, ratio, LARGE_OFFSET_COST_RATIO)
    return _confirmed(offset, estimate, data, final, final_data, held, rate)


def _confirmed(offset, estimate, data, final, final_data, held, rate: float):
    """:func:`_one_offset`'s result for a shift whose fit ``final`` the relative orientation must confirm."""
    note = _unconfirmed(final, estimate, _shift_words(offset.shift_samples, rate))
    if note is not None:
        return None, estimate, data, [], note
    return offset, final, final_data, held, None


def _segments(
    trial: Trial, base: int, estimate: Any, data: PreparedTrial, noise: float
) -> ClockSegments | None:
    """Segments of different shift at the estimate's axes (IMU 2 shifted by ``base``), in the trial's rows."""
    moved = shifted_trial(trial, base)
    *rates, search_noise = _search_rates(data, moved, noise)
    found = find_clock_segments(*rates, estimate.j1, estimate.j2, search_noise, trial.sampling_rate_hz)
    if found is None:
        return None
    first = max(0, -base)  # row 0 of the shifted trial is IMU 1's row ``first``
    segments = tuple(
        (0 if i == 0 else row + first, base + shift) for i, (row, shift) in enumerate(found.segments)
    )
    return dataclasses.replace(found, segments=segments)
