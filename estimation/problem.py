"""The hinge-axis problem: built once, solved for any number of trials.

Algorithm (docs/theory.md sections 3 and 6; docs/estimation.md):

1. Prepare the trial (:mod:`estimation.prepared`): gyroscope biases from rest phases (or as given),
   despiking, the zero-phase low-pass with decimation, per-sample features and accelerometer variances.
2. Start values with no initial guess (:mod:`estimation.starts`), from the moments of an evenly thinned
   subset of at most :data:`START_SAMPLES` samples under axis-free weights: the closed-form lifted
   gyroscope solution with the sign pairing the accelerometer prefers, the accelerometer kernel, and,
   when the lifted system is rank deficient, the best distinct points of a deterministic global grid.
   Several starts are polished with IPOPT and the lowest cost wins; a single trusted lifted start goes
   straight to step 3.
3. Reweighting on all samples (:mod:`estimation.weighting`): axis-dependent gyroscope variances (and
   robust factors) at the estimate, moments centred there, IPOPT polish, until a Newton step predicts a
   move below ``reweighting_tol_deg`` or 2 % of the Cramer-Rao standard deviation. Then the relative
   gyroscope model error, and a second round if it changes the weights.
4. Polish the other sign pairing ``(j1, -j2)``; keep whichever costs less.
5. Decide the verdict from the tangent-space information, the flatness probes and the sign-pairing
   cost gap (:func:`estimation.verdict.decide`); optionally the cross-check, its fusion and the joint
   position (:func:`estimation.estimate_assembly.assemble_estimate` builds the estimate).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
import weakref
from typing import Any

import numpy as np

from estimation.band_check import band_reason, compare_bands, low_cutoff_hz
from estimation.crosscheck import MISALIGNMENT_WINDOW_S, prefers_other_pairing
from estimation.estimate_assembly import FitContext, assemble_estimate, warn_logged
from estimation.evaluation import AxisEvaluation
from estimation.exceptions import (
    DataWarning,
    ExcitationWarning,
    HingeAxisError,
    ModelWarning,
    SolverError,
    collected_warnings,
    warn_all,
)
from estimation.excitation import relative_motion
from estimation.frame_check import frame_screen, mismatch_reasons
from estimation.geometry import axis_angle_deg
from estimation.gyro_remap import (
    MAX_REFITS,
    NOT_IDENTIFIED,
    Remap,
    RemapFit,
    acc_moments,
    decide_remap,
    misread_reason,
    remap_reason,
    remap_screen,
)
from estimation.held_samples import find_held_samples
from estimation.hinge_quality_check import NOT_HINGE
from estimation.information import tangent_information
from estimation.joint_position import JointPosition, JointPositionNLP
from estimation.joint_refinement import fit_joint_position
from estimation.moments import Moments, accumulate_moments, fibonacci_sphere
from estimation.mount_shift import find_mount_shift, orientation_step
from estimation.newton import NewtonStep, flat_minimum, newton_refine, newton_step
from estimation.nlp import AxisNLP, NLPSolution, shared_nlp
from estimation.options import EstimationOptions
from estimation.pairing import (
    Pairing,
    remove_timing_errors,
    repair_at_shift,
    search_lifted_costs,
    shows_clock_offset,
    unbiased_rates,
)
from estimation.pairing_check import check_pairing, lifted_probe_shift, pairing_reach_samples, pairing_reason
from estimation.prepared import (
    PreparedTrial,
    prepare_trial,
    with_model_error,
    with_mount_tilt,
    without_mount_tilt,
)
from estimation.reasons import (
    crosscheck_pairing_reason,
    held_samples_reason,
    mount_shift_reason,
    too_uncertain_reason,
    unfit_ends_reason,
)
from estimation.result import AxisEstimate
from estimation.sensor_orientations import shared_fusion
from estimation.starts import (
    DISTINCT_DEG,
    MAX_STARTS,
    pair_distance_deg,
    single_trusted_start,
    start_solution,
    start_values,
)
from estimation.time_offset import delayed_trial, repaired_trial, shifted_trial
from estimation.trial import Trial
from estimation.uncertainty import hinge_model_violated, mount_tilt_deg
from estimation.unfit_ends import find_unfit_ends, find_unfit_ends_in_orientation
from estimation.verdict import (
    NOT_IDENTIFIABLE,
)
from estimation.weighting import SampleWeights, exact_cost, sample_weights, weighted_moments

__all__ = ["AxisEvaluation", "HingeAxisProblem", "identify"]

logger = logging.getLogger(__name__)

#: Most samples used for the start values, the flatness probes and the relative-motion test.
START_SAMPLES = 4096

#: Reweighting stops once the axes move by less than this fraction of their standard deviation.
REWEIGHTING_STD_FRACTION = 0.02

#: A reweighting pass whose Newton step predicts a move below this (degrees) is taken by Newton
#: steps on the moments instead of an IPOPT polish (:func:`estimation.newton.newton_refine`).
NEWTON_PASS_MAX_DEG = 1.0

#: ... provided the Newton steps end where one more would move the axes by less than this, rad.
NEWTON_PASS_TOL_RAD = 1e-8


def _axis_free(data: PreparedTrial, opts: EstimationOptions) -> tuple[np.ndarray, np.ndarray]:
    """Gyroscope and accelerometer weights before any axis is known (for the start values)."""
    weights = sample_weights(data, None, opts)
    return weights.gyro, weights.acc


def _repaired(pairing: Pairing) -> bool:
    """Whether IMU 2 was re-paired (by one shift or in segments)."""
    return pairing.shift_samples is not None or pairing.segments is not None


def _unchecked_axes(estimate: AxisEstimate) -> bool:
    """Whether the orientation cross-check does not check the estimate's axes."""
    check = estimate.crosscheck
    return check is None or not check.available


def _frame_suspected(data: PreparedTrial) -> tuple[bool, tuple[bool, bool]]:
    """Whether the prepared samples call for the frame check, and which IMUs look left-handed.

    :func:`~estimation.frame_check.frame_screen` of the band-limited, decimated samples the solver
    fitted, with the removed gyroscope biases added back: the full check (:func:`mismatch_reasons`)
    reads the trial as recorded, and a bias turns the rates it compares with the specific force.
    False (for both) where samples next to saturated values were left out (the kept samples are not
    evenly spaced in time).
    """
    if data.saturation is not None:
        return False, (False, False)
    features = data.features
    signals = np.vstack([features.gyr1, features.gyr2, features.acc])
    signals[9:12] *= -1.0  # Features store -acc2
    if data.bias1 is not None:
        signals[0:3] += data.bias1[:, None]
        signals[3:6] += data.bias2[:, None]
    return frame_screen(signals, data.sampling_rate_hz)


class HingeAxisProblem:
    """Hinge-axis identification problem: the CasADi/IPOPT solver is built once and reused.

    Parameters
    ----------
    options : EstimationOptions, optional
        Weighting, preprocessing and solver settings.

    Examples
    --------
    >>> from design import simulate_named
    >>> from estimation import HingeAxisProblem
    >>> problem = HingeAxisProblem()
    >>> estimate = problem.solve(simulate_named("sequential_tilted", seed=1).trial)
    >>> estimate.identifiability
    'unique'
    """

    def __init__(self, options: EstimationOptions | None = None) -> None:
        if options is None:
            options = EstimationOptions()
        if not isinstance(options, EstimationOptions):
            raise HingeAxisError(f"options must be an EstimationOptions; got {type(options).__name__}")
        self.options = options
        # The solvers are built once per thread and shared by every problem with the same IPOPT options
        # (estimation.nlp.shared_nlp); building them here checks the options, and a solve in another
        # thread uses that thread's own.
        shared_nlp(options.ipopt_options, coarse=True)
        shared_nlp(options.ipopt_options)
        shared_nlp(options.ipopt_options, copies=2)
        self._max_offset = options.noise.max_acc_offset_m_s2 if options.use_accelerometer else 0.0
        self._prepared: weakref.WeakKeyDictionary[Trial, PreparedTrial] = weakref.WeakKeyDictionary()
        self._joint_nlp: JointPositionNLP | None = None
        self._grid1 = fibonacci_sphere(options.grid_points, hemisphere=True)
        self._grid2 = fibonacci_sphere(2 * options.grid_points)

    @property
    def _nlp(self) -> AxisNLP:
        return shared_nlp(self.options.ipopt_options)

    @property
    def _coarse_nlp(self) -> AxisNLP:
        return shared_nlp(self.options.ipopt_options, coarse=True)

    # ------------------------------------------------------------------ starts
    def _polish(
        self, moments: Moments, start: tuple[np.ndarray, np.ndarray], log: list, *, coarse: bool = False
    ) -> NLPSolution:
        nlp = self._coarse_nlp if coarse else self._nlp
        sol = nlp.solve(moments, start[0], start[1], max_offset_m_s2=self._max_offset)
        log.append(sol)
        return self._not_worse(moments, start, sol)

    def _fit_axes(
        self, moments: Moments, start: tuple[np.ndarray, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """The axes IPOPT polishes from ``start`` on ``moments`` (no worse than the start)."""
        sol = self._polish(moments, start, [])
        return sol.j1, sol.j2

    def _polish_with_flip(
        self, moments: Moments, start: tuple[np.ndarray, np.ndarray], log: list
    ) -> tuple[NLPSolution, tuple[tuple[np.ndarray, np.ndarray], NLPSolution] | None]:
        """Polish ``start`` and its other sign pairing ``(j1, -j2)`` together, in one IPOPT call.

        Returns the polished start and ``(flip, polished flip)``, both on these moments, for
        :meth:`_alternative`. If the batch does not succeed, the start is polished on its own and the
        flip is None (the alternative is then polished later).
        """
        flip = (start[0], -start[1])
        nlp = shared_nlp(self.options.ipopt_options, copies=2)
        sol, flipped = nlp.solve_many(moments, [start, flip], max_offset_m_s2=self._max_offset)
        if not sol.success:
            logger.debug("polish with the flipped pairing ended with %s: polishing alone", sol.status)
            return self._polish(moments, start, log), None
        log.append(sol)
        return self._not_worse(moments, start, sol), (flip, self._not_worse(moments, flip, flipped))

    def _polish_starts(
        self, moments: Moments, starts: list[tuple[np.ndarray, np.ndarray]], log: list
    ) -> list[NLPSolution]:
        """Coarse polish of every start in one batched IPOPT call (``AxisNLP.solve_many``).

        If the batch does not succeed (one copy's trouble stops them all), each start is polished on
        its own.
        """
        batch_nlp = shared_nlp(self.options.ipopt_options, coarse=True, copies=MAX_STARTS)
        batch = batch_nlp.solve_many(moments, starts, max_offset_m_s2=self._max_offset)
        if not batch[0].success:
            logger.debug("batched start polish ended with %s: polishing each start", batch[0].status)
            return [self._polish(moments, s, log, coarse=True) for s in starts]
        log.append(batch[0])
        return [self._not_worse(moments, s, sol) for s, sol in zip(starts, batch, strict=True)]

    def _not_worse(
        self, moments: Moments, start: tuple[np.ndarray, np.ndarray], sol: NLPSolution
    ) -> NLPSolution:
        """``sol``, or the start itself where that has the lower objective."""
        offset = moments.best_offset(start[0], start[1], self._max_offset)
        start_objective = moments.corrected_cost(start[0], start[1], offset)
        if start_objective < sol.corrected_cost:
            # A polish never makes the start worse (near a quartic minimum of noise-free data IPOPT may
            # stop at an acceptable point farther from it than the start).
            return dataclasses.replace(
                sol,
                j1=start[0],
                j2=start[1],
                offset_m_s2=offset,
                cost=moments.cost(start[0], start[1], offset),
                corrected_cost=start_objective,
            )
        return sol

    # ------------------------------------------------------------------ main
    def _prepare(self, trial: Trial) -> PreparedTrial:
        """Bias removal, despiking, low-pass and features of a trial, cached while the trial lives.

        Trials are immutable, so :meth:`solve` followed by :meth:`evaluate` (or the analysis built on
        it) on the same trial prepares it once.
        """
        cached = self._prepared.get(trial)
        if cached is not None:
            return cached
        data = prepare_trial(trial, self.options)
        self._prepared[trial] = data
        return data

    def solve(self, trial: Trial) -> AxisEstimate:
        """Estimate the hinge axes of one trial.

        Parameters
        ----------
        trial : Trial
            Raw data of the two IMUs (SI units).

        Returns
        -------
        AxisEstimate
            The axes, the verdict with its evidence, fit quality and solver report. Solver failure is
            reported in ``success``/``status``/``message``, not raised.

        Raises
        ------
        HingeAxisError
            If ``trial`` is not a :class:`Trial`.
        SolverError
            If no start produced a finite solution.
        """
        if not isinstance(trial, Trial):
            raise HingeAxisError(f"solve() needs an estimation.Trial; got {type(trial).__name__}")
        started = time.perf_counter()
        return self._solve_checked(trial, started, look_for_held=self.options.fill_held_samples)

    def _solve_checked(
        self,
        trial: Trial,
        started: float,
        *,
        look_for_held: bool,
        look_for_ends: bool = True,
        look_for_mount_shift: bool = True,
    ) -> AxisEstimate:
        """:meth:`solve`: the solve, then the data checks where the residuals or saturation call for them."""
        opts = self.options
        given = opts.time_offset_s not in (None, "auto")
        shift = float(opts.time_offset_s * trial.sampling_rate_hz) if given else 0.0
        solved = delayed_trial(trial, shift)
        with shared_fusion():
            # The band check fits the same trial again: it shares the sensor fusion and the
            # cross-check's hinge fit, which do not depend on the low-pass.
            (estimate, data), held = self._solve_holding_warnings(solved, started)
            if opts.band_check and estimate.axis_wander_deg is not None:
                # The sensors move on their mounts (the wander counts): does that motion drive the fit?
                estimate = self._band_checked(solved, estimate, started)
        if shift:
            estimate = dataclasses.replace(
                estimate, time_offset_s=shift / trial.sampling_rate_hz, n_samples=trial.n_samples
            )
        violated = hinge_model_violated(data, opts, estimate.evidence.reduced_chi_square)
        if look_for_held and (violated or data.saturation is not None):
            found = find_held_samples(trial)
            if found is not None:
                # Held rows pass for saturation, a clock error and a bad fit: the first solve's
                # warnings go, and the filled trial is solved and checked as any other.
                reason = held_samples_reason(found.counts(), trial.n_samples)
                warn_logged(reason, DataWarning)
                filled = self._solve_checked(
                    found.filled(trial),
                    started,
                    look_for_held=False,
                    look_for_ends=look_for_ends,
                    look_for_mount_shift=look_for_mount_shift,
                )
                return dataclasses.replace(
                    filled, held_samples=found.counts(), reasons=(*filled.reasons, reason)
                )
        # A gyroscope axis flipped or exchanged against the accelerometer's fits the gyroscope
        # residuals alike (a reflected axis fits them exactly): the relative rotation then is not
        # hinge-like, the specific force turns apart from the rates, and the accelerometer residual at
        # the axes the gyroscope prefers falls where they are read back. All three are screened for.
        quality = estimate.hinge_quality
        not_hinge = quality is not None and quality.verdict == NOT_HINGE
        suspected, left_handed = _frame_suspected(data)
        moments = acc_moments(data, opts, (estimate.j1, estimate.j2))
        acc_rms, remaps = remap_screen(moments, estimate.j1, estimate.j2, self._max_offset)
        tilt_free = False
        if not remaps and estimate.identifiability == NOT_IDENTIFIABLE and opts.acc_tilt_deg is None:
            # Misread axes turn one sensor's orientation against the other's as a sensor tilting on
            # its mount would, and the weights that allow for such a tilt hide the accelerometer
            # residual the screen looks for: an estimate that is not identified is screened without.
            rigid = without_mount_tilt(data)
            if rigid is not data:
                moments = acc_moments(rigid, opts, (estimate.j1, estimate.j2))
                acc_rms, remaps = remap_screen(moments, estimate.j1, estimate.j2, self._max_offset)
                tilt_free = bool(remaps)
        noise = opts.noise.gyr_noise_rad_s
        repaired = None
        if remaps and opts.time_offset_s == "auto" and shows_clock_offset(data, solved, noise):
            # A clock offset turns the axes the screen fits at (100 ms on 5-8 s of rigid random_3d
            # named or listed misread axes in 4 of 12 trials): the offset is looked for first, and
            # where a re-pairing is kept, it explains the data instead.
            repaired = remove_timing_errors(trial, estimate, data, held, self._pairing_solve(started), noise)
            if _repaired(repaired):
                remaps = ()
            else:
                repaired = None
        if not (violated or not_hinge or suspected or any(left_handed) or remaps):
            warn_all(held)
            return estimate
        # The data do not fit an exact hinge, or their frames look wrong: look for errors in the data
        # that explain it.
        mismatches = mismatch_reasons(trial)
        if remaps and not mismatches:
            mismatches = self._misread_axes(
                solved, estimate, remaps, acc_rms, left_handed, started, tilt_free
            )
        if not (mismatches or violated):
            warn_all(held)
            return estimate
        if mismatches:
            warn_all(held)
            for reason in mismatches:
                warn_logged(reason, DataWarning)
            # Next to the verdict's own reason: the data error explains the rest.
            reasons = (*estimate.reasons[:1], *mismatches, *estimate.reasons[1:])
            return dataclasses.replace(estimate, reasons=reasons)
        ends = None
        if look_for_ends and opts.exclude_unfit_ends and not shift:
            ends = find_unfit_ends(
                *unbiased_rates(data, trial), estimate.j1, estimate.j2, trial.sampling_rate_hz
            )
            check = estimate.crosscheck
            if ends is None and check is not None and check.window_misalignment_deg is not None:
                ends = find_unfit_ends_in_orientation(
                    check.window_edges_s, check.window_misalignment_deg, np.asarray(trial.time_s)
                )
        if ends is not None:
            # IMUs put on or taken off: the rest of the trial is solved and checked as any other.
            reason = unfit_ends_reason(ends, trial.n_samples, trial.sampling_rate_hz)
            return self._solve_rows(trial, started, (ends.start, ends.stop), reason)
        if opts.time_offset_s != "auto":
            first = max(0, -int(round(shift)))  # the prepared rows of a given shift start there
            moved = self._fit_mount_shift(
                trial, started, data, estimate, look_for_mount_shift, first_row=first
            )
            if moved is not None:
                return moved
            warn_all(held)
            return estimate
        pairing = repaired
        if pairing is None:
            pairing = remove_timing_errors(trial, estimate, data, held, self._pairing_solve(started), noise)
        if pairing.segments is None:
            # IMU 1's row k of a trial re-paired by a whole shift s is its row k + max(0, -s) here.
            first = max(0, -int(round(pairing.shift_samples or 0)))
            prepared = data if pairing.prepared is None else pairing.prepared
            moved = self._fit_mount_shift(
                trial, started, prepared, pairing.estimate, look_for_mount_shift, first_row=first
            )
            if moved is not None:
                return moved
        checked: list[tuple[str, type[Warning]]] = []
        if not _repaired(pairing) and opts.pairing_check and _unchecked_axes(pairing.estimate):
            # Nothing else checks the axes against a clock offset the search could not place.
            prepared = data if pairing.prepared is None else pairing.prepared
            pairing, checked = self._pairing_checked(trial, pairing, prepared, started)
        # After a re-pairing, the first solve's warnings described samples paired wrongly: only the
        # last solve's count.
        for reason in pairing.warnings:
            warn_logged(reason, DataWarning)
        warn_all(pairing.held)
        warn_all(checked)
        paired = pairing.estimate
        changes: dict = {}
        if _repaired(pairing):
            changes.update(
                n_samples=trial.n_samples, time_offset_segments=pairing.segments, time_offset_s=None
            )
            if opts.band_check and paired.axis_wander_deg is not None:
                # The check above was of the trial as it came; this estimate is the re-paired trial's.
                if pairing.segments is not None:
                    repaired_samples = repaired_trial(trial, pairing.segments)
                else:
                    repaired_samples = delayed_trial(trial, pairing.shift_samples)
                with shared_fusion():
                    paired = self._band_checked(repaired_samples, paired, started)
        if pairing.shift_samples is not None:
            changes["time_offset_s"] = pairing.shift_samples / trial.sampling_rate_hz
        return dataclasses.replace(paired, reasons=(*paired.reasons, *pairing.reasons), **changes)

    def _pairing_solve(self, started: float):
        """The solve :func:`estimation.pairing.remove_timing_errors` calls for each re-paired trial."""
        return lambda trial: self._solve_holding_warnings(trial, started)

    def _fit_mount_shift(
        self,
        trial: Trial,
        started: float,
        data: PreparedTrial,
        estimate: AxisEstimate,
        look: bool,
        *,
        first_row: int = 0,
    ) -> AxisEstimate | None:
        """The fit of the longer part where an IMU moved on its segment (:mod:`estimation.mount_shift`).

        ``data`` is the prepared trial ``estimate`` was fitted to: ``trial`` from its row
        ``first_row`` on (IMU 2 re-paired by a clock offset). None when ``look`` or
        ``EstimationOptions.exclude_mount_shift`` is False or no shift is found; otherwise the longer
        part of ``trial`` is solved and checked as any other trial (its clock offset found again,
        without looking for a second shift), and the whole trial's warnings are not given.
        """
        if not (look and self.options.exclude_mount_shift):
            return None
        time_s = np.asarray(trial.time_s)[first_row:]
        check, step = estimate.crosscheck, None
        if check is not None and check.window_misalignment_imu2 is not None:
            # Soft mounts hide a shift in the gyroscope cost; the relative orientation shows it.
            found = orientation_step(
                check.window_edges_s, check.window_misalignment_imu1, check.window_misalignment_imu2
            )
            if found is not None:
                k = int(np.searchsorted(time_s, found[0])) // data.decimation
                reach = int(MISALIGNMENT_WINDOW_S * trial.sampling_rate_hz) // data.decimation
                step = (k, found[1], reach)
        axes = (estimate.j1, estimate.j2)
        moved = find_mount_shift(data, self.options, axes, self._fit_axes, time_s, step=step)
        if moved is None:
            return None
        moved = dataclasses.replace(moved, row=moved.row + first_row)
        reason = mount_shift_reason(moved, trial.n_samples)
        return self._solve_rows(trial, started, moved.kept_rows(trial.n_samples), reason, mount_shift=moved)

    def _solve_rows(
        self, trial: Trial, started: float, rows: tuple[int, int], reason: str, **fields: Any
    ) -> AxisEstimate:
        """The rows ``start:stop`` of ``trial`` solved and checked as any trial, for ``reason``.

        The reason is warned about (``DataWarning``) and added to the estimate's; the rows are not
        searched for unfit ends or a mount shift again. ``fields`` are further fields of the estimate.
        """
        warn_logged(reason, DataWarning)
        kept = self._solve_checked(
            trial.segment(*rows),
            started,
            look_for_held=False,
            look_for_ends=False,
            look_for_mount_shift=False,
        )
        return dataclasses.replace(
            kept, fitted_rows=rows, n_samples=trial.n_samples, reasons=(*kept.reasons, reason), **fields
        )

    def _band_checked(self, trial: Trial, estimate: AxisEstimate, started: float) -> AxisEstimate:
        """``estimate`` compared with ``trial`` fitted at half its cutoff (:mod:`estimation.band_check`).

        The second fit shares this problem's solvers (``EstimationOptions.band_check`` off in it, and
        its warnings not given). Where the estimate depends on the band, its standard deviations
        include each axis' angle between the fits, and above ``max_std_deg`` it is not identifiable.
        """
        opts = self.options
        low = low_cutoff_hz(estimate.lowpass_hz)
        if low is None:
            return estimate
        # Cheap to build: the solvers are shared (estimation.nlp.shared_nlp), the cutoff is the trial's.
        other = HingeAxisProblem(dataclasses.replace(opts, lowpass_hz=low, band_check=False))
        (fitted, _), _ = other._solve_holding_warnings(trial, started)
        check = compare_bands(estimate, fitted, low)
        logger.info("band check at %.3g Hz: axes moved by %.3g / %.3g deg", low, *check.angle_deg)
        if not check.depends:
            return dataclasses.replace(estimate, band_check=check)
        counted = "the dependence on the frequency band and the other parts of the std are"
        return self._widened(estimate, check.angle_deg, band_reason(check), counted, band_check=check)

    def _pairing_checked(
        self, trial: Trial, pairing: Pairing, data: PreparedTrial, started: float
    ) -> tuple[Pairing, list[tuple[str, type[Warning]]]]:
        """``pairing``'s estimate against fits with IMU 2 shifted (:mod:`estimation.pairing_check`).

        The shifted fits share this problem's solvers (the pairing fixed, no band check, their
        warnings not given). Where the best of them fits clearly better
        (:attr:`~estimation.pairing_check.PairingCheck.candidate`), IMU 2 is re-paired near its
        shift where that is kept (:func:`estimation.pairing.repair_at_shift`): that pairing comes
        back, with no warnings of its own. Otherwise the estimate comes back checked, with the
        check's warnings held: where it depends on the pairing, its standard deviations include each
        axis' angle to the decisive fit, and above ``max_std_deg`` it is not identifiable.
        ``data`` is the prepared trial of ``pairing.estimate``.
        """
        opts = self.options
        estimate = pairing.estimate
        fixed = HingeAxisProblem(dataclasses.replace(opts, time_offset_s=None, band_check=False))

        def fit_shifted(shift: int) -> AxisEstimate:
            return fixed._solve_holding_warnings(shifted_trial(trial, shift), started)[0][0]

        rate, noise = trial.sampling_rate_hz, opts.noise.gyr_noise_rad_s
        reach = pairing_reach_samples(rate, trial.n_samples)
        lifted = lifted_probe_shift(search_lifted_costs(data, trial, noise, reach)) if reach >= 2 else None
        check = check_pairing(estimate, fit_shifted, rate, trial.n_samples, lifted_shift=lifted)
        for probe in check.probes:
            logger.info(
                "pairing check at %+.3g s: gyroscope RMS x%.3g, axes moved by %.3g / %.3g deg",
                probe.shift_s,
                probe.gyr_rms_ratio,
                *probe.angle_deg,
            )
        lost = estimate.identifiability == NOT_IDENTIFIABLE
        candidate = check.candidate
        if candidate is not None:
            shift = int(round(candidate.shift_s * rate))
            solve = self._pairing_solve(started)
            repaired = repair_at_shift(trial, estimate, data, pairing.held, solve, noise, shift)
            if _repaired(repaired) and not (lost and repaired.estimate.identifiability == NOT_IDENTIFIABLE):
                return repaired, []
        if lost:
            # Axes that are not identified have no std to widen: only a clearly better pairing that
            # identifies them counts (one that does not would only add an offset nothing confirms).
            return pairing, []
        held: list[tuple[str, type[Warning]]] = []
        with collected_warnings(held):
            if check.depends:
                counted = "the dependence on the pairing of the samples and the other parts of the std are"
                estimate = self._widened(
                    estimate, check.decisive.angle_deg, pairing_reason(check), counted, pairing_check=check
                )
            else:
                estimate = dataclasses.replace(estimate, pairing_check=check)
        return dataclasses.replace(pairing, estimate=estimate), held

    def _widened(
        self, estimate: AxisEstimate, angles: tuple[float, float], reason: str, counted: str, **fields: Any
    ) -> AxisEstimate:
        """``estimate`` with each std including the axis' angle to a second fit it depends on.

        Above ``max_std_deg`` the estimate is not identifiable (``counted`` words what the reason
        counts); otherwise ``reason`` is warned about (``ModelWarning``) and added. ``fields`` are the
        check's fields of the estimate.
        """
        opts = self.options
        stds = tuple(
            float(math.hypot(s or 0.0, a))
            for s, a in zip((estimate.j1_std_deg, estimate.j2_std_deg), angles, strict=True)
        )
        if max(stds) <= opts.max_std_deg:
            warn_logged(reason, ModelWarning)
            return dataclasses.replace(
                estimate,
                j1_std_deg=stds[0],
                j2_std_deg=stds[1],
                reasons=(*estimate.reasons, reason),
                **fields,
            )
        first = too_uncertain_reason(stds, opts.max_std_deg, counted)
        warn_logged(f"hinge axes not identifiable: {first}", ExcitationWarning)
        return dataclasses.replace(
            estimate,
            identifiability=NOT_IDENTIFIABLE,
            j1_std_deg=None,
            j2_std_deg=None,
            bias_axis_std_deg=None,
            axis_wander_deg=None,
            alternative=None,
            reasons=(first, reason, *estimate.reasons[1:]),
            **fields,
        )

    def _misread_axes(
        self,
        trial: Trial,
        estimate: AxisEstimate,
        remaps: tuple[Remap, ...],
        acc_rms: float,
        left_handed: tuple[bool, bool],
        started: float,
        tilt_free: bool = False,
    ) -> tuple[str, ...]:
        """Reasons for gyroscope axes read with a wrong sign or order (:mod:`estimation.gyro_remap`).

        ``remaps`` passed the screen at the estimate (``acc_rms``: its weighted accelerometer RMS,
        m/s^2); each is solved with its axes read back, and :func:`~estimation.gyro_remap.decide_remap`
        names one, says that the axes are misread, or finds nothing. ``trial`` is the trial as solved
        (after a given clock offset). ``tilt_free``: the screen ran under the accelerometer weights
        of rigid mounts (a mount tilt the estimate allowed for left out); so do the refits' residuals
        and screens then, and only refits that identify the axes count.
        """
        fits = []
        queue, tried = list(remaps), 0
        while queue and tried < 2 * MAX_REFITS:
            remap = queue.pop(0)
            if any(f.remap.imu == remap.imu and np.array_equal(f.remap.matrix, remap.matrix) for f in fits):
                continue
            tried += 1
            (fit, data), _ = self._solve_holding_warnings(remap.corrected(trial), started)
            if tilt_free:
                data = without_mount_tilt(data)
            moments = acc_moments(data, self.options, (fit.j1, fit.j2))
            rms, further = remap_screen(moments, fit.j1, fit.j2, self._max_offset)
            clean = not further and not (tilt_free and fit.identifiability == NOT_IDENTIFIABLE)
            fits.append(RemapFit(remap, rms, rms / acc_rms, fit.evidence.reduced_chi_square, clean))
            # Read back the right way, the data look as recorded data do: no remap passes their screen.
            # One that still does is followed, composed with this one, where it is of the same IMU.
            queue.extend(
                composed
                for composed in (remap.then(next_remap) for next_remap in further[:1])
                if composed is not None
            )
        named, confirmed = decide_remap(fits)
        if named is not None and estimate.identifiability == NOT_IDENTIFIABLE:
            return (misread_reason(confirmed, acc_rms, NOT_IDENTIFIED),)
        if named is not None:
            note = ""
            if left_handed[named.remap.imu - 1]:
                note = (
                    " (its specific force turns against its rates, as it would in a left-handed frame, "
                    "which a mirror image or rates counted the other way round would fit as they are)"
                )
            return (remap_reason(named, acc_rms, estimate.evidence.reduced_chi_square, note),)
        if confirmed:
            return (misread_reason(confirmed, acc_rms),)
        return ()

    def _solve_holding_warnings(self, trial: Trial, started: float):
        """``(_solve(trial, keep_data=True), warnings)``: the warnings held back (given if it raises)."""
        held: list[tuple[str, type[Warning]]] = []
        try:
            with collected_warnings(held):
                result = self._solve(trial, started, keep_data=True)
        except Exception:
            warn_all(held)
            raise
        return result, held

    def _solve(self, trial: Trial, started: float, *, keep_data: bool = False):
        """:meth:`solve` without the clock offset: the estimate (and, with ``keep_data``, its data)."""
        opts = self.options
        data = self._prepare(trial)
        thin = data.thinned(START_SAMPLES)
        start_moments = accumulate_moments(thin.features, *_axis_free(thin, self.options))
        solves: list[NLPSolution] = []
        starts, lifted_rank, rank1_ratio = start_values(
            start_moments, opts, self._grid1, self._grid2, self._max_offset
        )
        if single_trusted_start(starts, lifted_rank, rank1_ratio):
            # A single, well-determined closed-form start: the first reweighting polish starts from it
            # (a coarse polish under the axis-free weights would only move it within the same basin).
            best = start_solution(start_moments, starts[0], self._max_offset)
        else:
            polished = self._polish_starts(start_moments, starts, solves)
            finite = [p for p in polished if np.isfinite(p.cost)]
            if not finite:
                raise SolverError(
                    f"no start gave a finite solution; IPOPT statuses: {[p.status for p in polished]}"
                )
            best = min(finite, key=lambda p: p.cost)
        prepared = data
        fit, data = self._fit(prepared, best, solves, polish_first=not solves)
        held: list[tuple[str, type[Warning]]] = []
        # The cross-check's fit of the relative orientation does not depend on the estimate: a second
        # estimate of the trial (for the mount tilt) shares it.
        with shared_fusion():
            with collected_warnings(held):  # given unless the estimate is replaced
                # (the starts' thinned samples serve unless the model error changed the data)
                thinned = thin if data is prepared else data.thinned(START_SAMPLES)
                estimate, chosen = self._estimate(trial, data, thinned, fit, solves, lifted_rank, started)
            tilted = self._with_tilt(prepared, data, estimate)
            if tilted is None:
                warn_all(held)
            else:
                # A sensor tilting on its mount by the wander turns the gravity it measures: the
                # accelerometer weights allow for it and the trial is fitted again from the estimate,
                # its model error estimated again too (the first one belongs to the first fit's axes).
                fit, data = self._fit(tilted, chosen, solves)
                estimate, _ = self._estimate(
                    trial, data, data.thinned(START_SAMPLES), fit, solves, lifted_rank, started
                )
        if opts.joint_position and estimate.identifiability != NOT_IDENTIFIABLE:
            position = self.joint_position(trial, estimate)
            if position.axes_adopted and estimate.fusion is not None and estimate.fusion.applied:
                # The joint model is a hinge model too: where the data showed the hinge model violated
                # and the estimate was combined with the orientation cross-check, the combination stays.
                position = dataclasses.replace(
                    position,
                    axes_adopted=False,
                    axes_reason="the estimate was combined with the orientation cross-check (the joint "
                    "does not behave like an exact hinge); the combined axes are kept",
                )
            axes = {}
            if position.axes_adopted:
                std = position.information.axis_std_deg
                if estimate.bias_axis_std_deg is not None:
                    # The joint model uses the same rates: the bias left in them moves its axes alike.
                    std = np.hypot(std, estimate.bias_axis_std_deg)
                if estimate.axis_wander_deg is not None:
                    std = np.hypot(std, estimate.axis_wander_deg)
                axes = {"j1": position.j1, "j2": position.j2}
                axes.update(j1_std_deg=float(std[0]), j2_std_deg=float(std[1]))
                axes["axes_source"] = "joint_position"
            estimate = dataclasses.replace(
                estimate, joint_position=position, wall_time_s=time.perf_counter() - started, **axes
            )
        return (estimate, data) if keep_data else estimate

    def _fit(
        self,
        data: PreparedTrial,
        start: NLPSolution,
        solves: list[NLPSolution],
        *,
        polish_first: bool = False,
    ) -> tuple[tuple[NLPSolution, Moments, SampleWeights, NLPSolution | None], PreparedTrial]:
        """Reweighting from ``start``, then the model error and, where it is significant, again.

        Returns the converged state of :meth:`_reweight` and the data with the model error.
        """
        opts = self.options
        fit = self._reweight(data, start, solves, polish_first=polish_first)
        if opts.estimate_model_error and opts.use_gyroscope:
            # The model error is estimated at the converged (and, with a robust loss, outlier-resistant)
            # solution; only if it is significant does a second round of reweighting run.
            with_error = with_model_error(data, fit[0].j1, fit[0].j2)
            if with_error is not data:
                data = with_error
                fit = self._reweight(data, fit[0], solves)
        return fit, data

    def _with_tilt(
        self, prepared: PreparedTrial, data: PreparedTrial, estimate: AxisEstimate
    ) -> PreparedTrial | None:
        """``prepared`` with the accelerometer variances of the mount tilt the estimate's cross-check shows.

        The tilt is the wander over the whole trial (:func:`estimation.uncertainty.mount_tilt_deg`),
        allowed for wherever the residuals of the fit (on ``data``, with its model error) show the hinge
        model violated and the axis wander counts, also where the first fit's stds were too large for an
        identified axis: the refit is what may bring them down. None where the options leave the
        weights alone or give the tilt, there is no such tilt, or it would not change the weights
        (:func:`estimation.prepared.with_mount_tilt`).
        """
        opts = self.options
        if not (opts.wander_acc_weights and opts.axis_wander):
            return None
        if not (opts.use_accelerometer and opts.use_gyroscope):
            return None
        if opts.acc_tilt_deg is not None:
            return None  # a given tilt is in the data from the start
        check = estimate.crosscheck
        if check is None or not hinge_model_violated(data, opts, estimate.evidence.reduced_chi_square):
            return None
        tilt = mount_tilt_deg(check.residual_rms_deg)
        if tilt is None:
            return None
        tilted = with_mount_tilt(prepared, tilt)
        return None if tilted is prepared else tilted

    def _estimate(
        self,
        trial: Trial,
        data: PreparedTrial,
        thin: PreparedTrial,
        fit: tuple[NLPSolution, Moments, SampleWeights, NLPSolution | None],
        solves: list[NLPSolution],
        lifted_rank: int,
        started: float,
    ) -> tuple[AxisEstimate, NLPSolution]:
        """The estimate from a converged fit ``(best, moments, weights, flipped)`` (:meth:`_reweight`).

        The other sign pairing's minimum, the verdict, the cross-check and the pairing it supports;
        returns the estimate and the solution its axes came from. ``thin`` is ``data`` thinned to
        ``START_SAMPLES`` (for the exact cost and the relative motion).
        """
        opts = self.options
        best, moments, weights, flipped = fit
        alternative = self._alternative(moments, best, solves, flipped)
        if alternative.cost < best.cost:
            best, alternative = self._polish(moments, (alternative.j1, alternative.j2), solves), best
        cost_at = exact_cost(thin, weights, opts, self._max_offset, at=(best.j1, best.j2))
        motion = relative_motion(
            thin.features.gyr1.T, thin.features.gyr2.T, data.sampling_rate_hz / thin.step
        )
        chosen = best
        context = FitContext(trial, data, moments, weights, lifted_rank, motion, started)
        checks = {
            "options": opts,
            "max_offset_m_s2": self._max_offset,
            "stationary": lambda sol: self._stationary_point(moments, sol),
        }
        with shared_fusion():  # the cross-check and the hinge quality share one sensor fusion
            estimate = assemble_estimate(context, best, alternative, solves, cost_at, **checks)
            other, compared = estimate.alternative, (estimate.j1, estimate.j2)
            if estimate.fusion is not None and estimate.fusion.applied:
                compared = (estimate.fusion.constraint_j1, estimate.fusion.constraint_j2)
            if (
                opts.crosscheck_pairing
                and other is not None
                and prefers_other_pairing(estimate.crosscheck, compared, (other.j1, other.j2))
            ):
                # The constraint cannot tell the pairings apart, the relative orientation can: the
                # pairing it supports is reported, the other stays the alternative.
                chosen = self._polish(moments, (alternative.j1, alternative.j2), solves)
                note = crosscheck_pairing_reason(estimate.crosscheck, (other.j1, other.j2), compared)
                cost_at = exact_cost(thin, weights, opts, self._max_offset, at=(chosen.j1, chosen.j2))
                estimate = assemble_estimate(
                    context, chosen, best, solves, cost_at, pairing_note=note, **checks
                )
        return estimate, chosen

    def _reweight(
        self, data: PreparedTrial, best: NLPSolution, solves: list[NLPSolution], *, polish_first: bool = False
    ) -> tuple[NLPSolution, Moments, tuple, tuple | None]:
        """Reweighting passes on all samples until the axes stop moving; returns the last state.

        Before each IPOPT polish, one Newton step on the reweighted objective predicts how far the polish
        would move the axes; when that is below the tolerance the axes have converged and the polish is
        skipped (the returned moments then carry the weights of the returned axes). With
        ``polish_first`` the first polish always runs (``best`` is a start, not a solution).

        Each polish runs together with the other sign pairing of its start
        (:meth:`_polish_with_flip`); the last state includes the flip of the polish that gave the
        returned axes (None when no polish ran), polished on the same moments as they were.
        """
        opts = self.options
        weights = sample_weights(data, (best.j1, best.j2), opts)
        moments = None
        flipped = None
        at_best = None  # the Newton step at `best` on `moments`, where one was computed
        for iteration in range(max(1, opts.max_reweighting_iterations)):
            moments = weighted_moments(data, weights, (best.j1, best.j2))
            predicted = None if polish_first and iteration == 0 else self._predicted_move(moments, best)
            at_best = None if predicted is None else predicted[2]
            if predicted is not None and predicted[0] < predicted[1]:
                logger.debug("reweighting converged: Newton step %.3g deg", predicted[0])
                break
            new = None
            if predicted is not None and predicted[0] < NEWTON_PASS_MAX_DEG:
                # Close to this pass's minimum: Newton steps reach it without an IPOPT call (the other
                # pairing is then polished on the final moments, flipped None). IPOPT polishes when
                # they do not lower the objective or stop short of their own convergence.
                refined = newton_refine(moments, best, self._max_offset, first=predicted[2])
                remaining = newton_step(moments, refined, self._max_offset)
                if refined is not best and remaining is not None and remaining.move_rad < NEWTON_PASS_TOL_RAD:
                    new, flipped, at_best = refined, None, remaining
            if new is None:
                new, flipped = self._polish_with_flip(moments, (best.j1, best.j2), solves)
                at_best = None
            moved = max(axis_angle_deg(new.j1, best.j1), axis_angle_deg(new.j2, best.j2))
            best = new
            weights = sample_weights(data, (best.j1, best.j2), opts)
            stds = tangent_information(moments, best.j1, best.j2).axis_std_deg()
            logger.debug("reweighting pass %d moved the axes by %.3g deg", iteration + 1, moved)
            if moved < self._reweighting_tolerance(stds):
                break
        else:
            logger.debug(
                "reweighting stopped after %d passes before meeting its tolerance",
                opts.max_reweighting_iterations,
            )
        return newton_refine(moments, best, self._max_offset, first=at_best), moments, weights, flipped

    def _reweighting_tolerance(self, stds: tuple[float, float] | None) -> float:
        """Axes moving less than this (degrees) have converged: the option, or 2 % of the smaller std."""
        tolerance = self.options.reweighting_tol_deg
        if stds is not None:
            tolerance = max(tolerance, REWEIGHTING_STD_FRACTION * min(stds))
        return tolerance

    def _predicted_move(self, moments: Moments, at: NLPSolution) -> tuple[float, float, NewtonStep] | None:
        """Angle of one Newton step of the NLP's objective from ``at``, the tolerance (degrees), the step.

        The accelerometer offset is profiled out when it lies inside its bounds. None when the Hessian
        is not positive definite (no prediction; the polish must run).
        """
        newton = newton_step(moments, at, self._max_offset)
        if newton is None:
            return None
        return float(np.degrees(newton.move_rad)), self._reweighting_tolerance(newton.axis_std_deg()), newton

    def _stationary_point(self, moments: Moments, sol: NLPSolution) -> str | None:
        """Why a point IPOPT did not call converged is a minimum, in words; None if it is not shown.

        Either the test :meth:`_reweight` uses to skip a polish: the Hessian on the spheres is positive
        definite and one Newton step of the objective would move the axes by less than
        ``reweighting_tol_deg`` (and 2 % of their standard deviation); or, where the Hessian is not
        positive definite, a flat minimum (:func:`estimation.newton.flat_minimum`: no lower objective
        ``reweighting_tol_deg`` to either side along the Hessian's eigenvectors). On noise-free data
        IPOPT can stop at its iteration limit, or fail to compute a step, right next to the exact
        point, where the cost has a quartic floor.
        """
        tolerance_deg = self.options.reweighting_tol_deg
        predicted = self._predicted_move(moments, sol)
        if predicted is None:
            if flat_minimum(moments, sol, self._max_offset, np.radians(tolerance_deg)):
                return f"at a flat minimum (no lower cost within {tolerance_deg:.2g} deg)"
            return None
        move, tolerance, _ = predicted
        if move < min(tolerance, tolerance_deg):
            return f"at a stationary point (Newton step {move:.2g} deg)"
        return None

    def joint_position(self, trial: Trial, estimate: AxisEstimate) -> JointPosition:
        """Joint centre and refined axes from the exact accelerometer constraint.

        Starts from the axis-only estimate, solves the joint position in closed form for those axes, then
        refines axes and position together in one CasADi/IPOPT NLP (:mod:`estimation.joint_position`)
        with the same gyroscope moments, reweighting twice at the solution. The exact residual's
        variance is propagated from the noise model
        (:func:`estimation.joint_position.exact_residual_variance`: accelerometer noise, rate noise in
        the centripetal term, angular-acceleration noise after the low-pass and the central difference,
        or of a Savitzky-Golay derivative when the rates are unfiltered, at the lever arms ``o_i`` being
        estimated) plus a model floor estimated from the residuals (at least 0.005 m/s^2). The
        information, the per-direction Cramer-Rao standard deviations of the centre and the
        joint-position verdict come with it (:mod:`estimation.joint_information`), and
        ``axes_adopted`` says whether :meth:`solve` reports these axes
        (:func:`estimation.joint_position.adopt_joint_axes`).

        Parameters
        ----------
        trial : Trial
        estimate : AxisEstimate
            The axis-only estimate of the same trial (:meth:`solve`).

        Returns
        -------
        JointPosition
        """
        if not isinstance(trial, Trial):
            raise HingeAxisError(f"joint_position() needs an estimation.Trial; got {type(trial).__name__}")
        if self._joint_nlp is None:
            self._joint_nlp = JointPositionNLP(self.options.ipopt_options)
        opts = self.options
        earlier = estimate.joint_position
        if estimate.axes_source == "joint_position" and earlier is not None:
            j1, j2, axis_only_std = earlier.axis_only_j1, earlier.axis_only_j2, earlier.axis_only_std_deg
        else:
            j1, j2 = estimate.j1, estimate.j2
            axis_only_std = None
            if estimate.j1_std_deg is not None and estimate.j2_std_deg is not None:
                axis_only_std = (estimate.j1_std_deg, estimate.j2_std_deg)
        data = self._data_at(trial, j1, j2)
        return fit_joint_position(
            self._joint_nlp, data, opts, j1, j2, axis_only_std=axis_only_std, max_offset_m_s2=self._max_offset
        )

    def evaluate(self, trial: Trial, j1: np.ndarray, j2: np.ndarray) -> AxisEvaluation:
        """The objective and its information at given axes, with this problem's preprocessing.

        Removes the gyroscope biases as :meth:`solve` would, weights every sample with the variances
        evaluated at (j1, j2), and returns the moments (centred at the axes), the per-sample weights and
        the tangent-space information. The analysis layer builds Fisher reports and time-resolved
        information on it.

        Parameters
        ----------
        trial : Trial
        j1, j2 : array_like, shape (3,)
            Axes in the frames of IMU 1 and IMU 2 (normalised here).

        Returns
        -------
        AxisEvaluation
        """
        if not isinstance(trial, Trial):
            raise HingeAxisError(f"evaluate() needs an estimation.Trial; got {type(trial).__name__}")
        axes = []
        for name, value in (("j1", j1), ("j2", j2)):
            v = np.asarray(value, dtype=np.float64).reshape(-1)
            if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) == 0.0:
                raise HingeAxisError(f"{name} must be a finite non-zero vector of 3 numbers; got {value!r}")
            axes.append(v / np.linalg.norm(v))
        j1, j2 = axes
        data = self._data_at(trial, j1, j2)
        weights = sample_weights(data, (j1, j2), self.options)
        moments = weighted_moments(data, weights, (j1, j2))
        offset = moments.best_offset(j1, j2, self._max_offset)
        offset_free = abs(offset) < 0.999 * self._max_offset
        info = tangent_information(moments, j1, j2, offset_m_s2=offset, offset_free=offset_free)
        return AxisEvaluation(
            j1=j1,
            j2=j2,
            features=data.features,
            gyro_weight=weights.gyro,
            acc_weight=weights.acc,
            moments=moments,
            information=info,
            acc_offset_m_s2=offset,
            offset_free=offset_free,
            gyr1_bias_rad_s=data.bias1,
            gyr2_bias_rad_s=data.bias2,
            sampling_rate_hz=data.sampling_rate_hz,
        )

    def _data_at(self, trial: Trial, j1: np.ndarray, j2: np.ndarray) -> PreparedTrial:
        """The prepared trial with the model error :meth:`solve` would estimate at (j1, j2)."""
        data = self._prepare(trial)
        if self.options.estimate_model_error and self.options.use_gyroscope:
            data = with_model_error(data, j1, j2)
        return data

    def _alternative(
        self,
        moments: Moments,
        best: NLPSolution,
        solves: list[NLPSolution],
        flipped: tuple[tuple[np.ndarray, np.ndarray], NLPSolution] | None = None,
    ) -> NLPSolution:
        """The other sign pairing: (j1, -j2) polished, or left where it is if the polish runs back to best.

        The gyroscope cost is blind to the pairing, so the flip has the same gyroscope cost; a polish that
        slides back into the chosen solution means the flip has no basin of its own, and its cost at the
        flip itself measures how clearly the accelerometer rejects it. A polish that ends at a minimum
        of its own, nearer the flip than ``best`` (up to the common sign), found the other pairing's
        minimum even where that lies far from the flip: a joint that is not an exact hinge moves the two
        pairings' minima apart (a knee-like joint on a planar motion: 22 deg), and the flip's own cost
        would then call an ambiguous pairing resolved. ``flipped``: the flip and its polish from the
        reweighting polish that gave ``best`` (:meth:`_polish_with_flip`), which then need no IPOPT
        call of their own.
        """
        flip = (best.j1, -best.j2)
        start, polished = flipped if flipped is not None else (flip, self._polish(moments, flip, solves))
        reached = (polished.j1, polished.j2)
        to_flip = pair_distance_deg(reached, start)
        if to_flip < DISTINCT_DEG:
            return polished
        to_best = pair_distance_deg(reached, (best.j1, best.j2))
        if to_best >= DISTINCT_DEG and to_flip < to_best:
            logger.debug("the other pairing's minimum lies %.3g deg from the flip", to_flip)
            return polished
        offset = moments.best_offset(*flip, self._max_offset)
        return dataclasses.replace(
            polished,
            j1=flip[0],
            j2=flip[1],
            offset_m_s2=offset,
            cost=moments.cost(*flip, offset),
            corrected_cost=moments.corrected_cost(*flip, offset),
        )


def identify(trial: Trial, options: EstimationOptions | None = None) -> AxisEstimate:
    """Estimate the hinge axes of one trial: ``HingeAxisProblem(options).solve(trial)``.

    For many trials build one :class:`HingeAxisProblem` and call :meth:`~HingeAxisProblem.solve`
    repeatedly: the solver is then built only once.

    Parameters
    ----------
    trial : Trial
    options : EstimationOptions, optional

    Returns
    -------
    AxisEstimate
    """
    return HingeAxisProblem(options).solve(trial)
