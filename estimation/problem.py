"""The hinge-axis problem: built once, solved for any number of trials.

Algorithm (THEORY.md sections 3 and 6):

1. Remove gyroscope biases (from rest phases, or as given).
2. Build per-sample features once. Each accelerometer sample is down-weighted by the bound on its
   unmodelled acceleration; the gyroscope variance starts axis-free.
3. Start values with no initial guess, from the moments of an evenly thinned subset of at most
   :data:`START_SAMPLES` samples: the closed-form lifted gyroscope solution with the sign pairing the
   accelerometer prefers, the accelerometer kernel, and, when the lifted system is rank deficient, the
   best distinct points of a deterministic global grid over both spheres. Each is polished with IPOPT;
   the lowest cost wins.
4. On all samples: evaluate the axis-dependent gyroscope variances (and robust weights) at the
   estimate, build the moments centred there, re-polish; repeat until the axes move by less than
   ``reweighting_tol_deg`` or 2 % of their Cramer-Rao standard deviation.
6. Polish the other sign pairing ``(j1, -j2)``; keep whichever costs less.
7. Decide the verdict from the tangent-space information and the sign-pairing cost gap
   (:func:`estimation.verdict.decide`).
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import time
import weakref
from collections.abc import Callable

import numpy as np

from estimation.crosscheck import orientation_crosscheck
from estimation.exceptions import HingeAxisError, SolverError
from estimation.excitation import RelativeMotion, relative_motion
from estimation.fusion import AxisFusion, fuse_with_crosscheck, not_fused
from estimation.geometry import axis_angle_deg, vector_angle_deg
from estimation.hinge_quality import APPROXIMATE, NOT_HINGE, hinge_quality
from estimation.information import (
    TangentInformation,
    geodesic_step,
    objective_derivatives,
    tangent_information,
)
from estimation.joint_position import (
    EXACT_MODEL_FLOOR_M_S2,
    ExactNoise,
    JointPosition,
    JointPositionNLP,
    adopt_joint_axes,
    derivative_noise_variance,
    exact_features,
    smoothed_angular_acceleration,
    solve_joint_position,
)
from estimation.lifted import acc_kernel_solution, lifted_gyro_solution
from estimation.moments import Features, Moments, accumulate_moments, fibonacci_sphere, grid_costs
from estimation.nlp import AxisNLP, NLPSolution
from estimation.noise import (
    NoiseModel,
    acc_residual_variance,
    estimate_relative_error,
    gyro_prior_variance,
    gyro_variance_from_perpendicular,
)
from estimation.options import EstimationOptions
from estimation.preprocessing import angular_acceleration, despike, estimate_gyro_bias
from estimation.result import AxisEstimate, SignCandidate
from estimation.spectral import band_limit
from estimation.trial import Trial
from estimation.verdict import (
    NOT_IDENTIFIABLE,
    UNIQUE,
    UP_TO_SIGN,
    axis_std_deg,
    decide,
    probe_flatness,
)

logger = logging.getLogger(__name__)

#: Two solutions closer than this (degrees, on both axes) are the same start.
DISTINCT_DEG = 15.0

#: Most grid points polished in addition to the closed-form starts.
MAX_GRID_STARTS = 3

#: The lifted solution is trusted as a start only if its matrices are this close to rank one.
MAX_LIFTED_RANK1_RATIO = 0.2

#: Most samples used for the start values, the flatness probes and the relative-motion test.
START_SAMPLES = 8192

#: Samples enter the errors-in-variables correction only where ``|P1 w1|^2 + |P2 w2|^2`` exceeds this
#: many gyroscope noise variances (the first-order noise term then dominates the residual variance).
CORRECTION_GATE = 50.0

#: After a low-pass at ``f_c`` the signals are decimated to no less than this many times ``f_c``.
DECIMATION_MARGIN = 4.0

#: Decimation is skipped when it would leave fewer samples than this.
MIN_DECIMATED_SAMPLES = 400

#: Reweighting stops once the axes move by less than this fraction of their standard deviation.
REWEIGHTING_STD_FRACTION = 0.02


def _pair_distance_deg(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> float:
    """Distance between two axis pairs up to a common sign flip, degrees (sign pairing matters)."""
    return min(max(vector_angle_deg(a[0], s * b[0]), vector_angle_deg(a[1], s * b[1])) for s in (1.0, -1.0))


def _sign_convention(j1: np.ndarray, hint: tuple[float, float, float] | None) -> float:
    """+1 or -1 so that ``sign * j1`` follows the hint, else has its largest-magnitude component positive."""
    if hint is not None:
        return 1.0 if float(j1 @ np.asarray(hint)) >= 0.0 else -1.0
    return 1.0 if j1[int(np.argmax(np.abs(j1)))] >= 0.0 else -1.0


@dataclasses.dataclass(frozen=True)
class _TrialData:
    """One trial prepared for the solver: features, accelerometer variances and the removed biases."""

    features: Features
    acc_variance: np.ndarray
    bias1: np.ndarray | None
    bias2: np.ndarray | None
    bias_source: str
    rest_s: float
    noise: NoiseModel
    lowpass_hz: float | None = None
    noise_fraction: float = 1.0
    decimation: int = 1
    sampling_rate_hz: float = 0.0
    dgyr1: np.ndarray | None = None
    dgyr2: np.ndarray | None = None
    step: int = 1
    derivative_noise_gain_s2: float = 0.0

    @property
    def weight_scale(self) -> float:
        """Factor on every weight ``1 / variance``: ``decimation * noise_fraction``.

        After a low-pass the noise model is the filtered one (variance times ``noise_fraction``) and
        neighbouring samples are correlated; each kept sample then carries ``decimation *
        noise_fraction`` independent samples' worth of information (1 without a low-pass).
        """
        return self.decimation * self.noise_fraction

    @property
    def n_effective(self) -> float:
        """Samples of the full trial as independent samples: ``N * noise_fraction`` after a low-pass."""
        return self.features.n_samples * self.step * self.weight_scale

    def thinned(self, max_samples: int) -> _TrialData:
        """Every k-th sample (the smallest k leaving at most ``max_samples``); ``step`` records k."""
        features, step = self.features.subset(max_samples)
        if step == 1:
            return self
        return dataclasses.replace(
            self,
            features=features,
            acc_variance=np.ascontiguousarray(self.acc_variance[::step]),
            dgyr1=None if self.dgyr1 is None else self.dgyr1[::step],
            dgyr2=None if self.dgyr2 is None else self.dgyr2[::step],
            step=step,
        )


@dataclasses.dataclass(frozen=True)
class AxisEvaluation:
    """The weighted objective of one trial at given axes (see :meth:`HingeAxisProblem.evaluate`).

    Attributes
    ----------
    j1, j2 : ndarray, shape (3,)
        The unit axes.
    features : Features
        Per-sample features of the bias-corrected trial.
    gyro_weight, acc_weight : ndarray, shape (N,)
        Per-sample weights ``1 / variance`` of the squared gyroscope residual (s^4/rad^4) and of the
        accelerometer residual (s^4/m^2), variances evaluated at (j1, j2).
    moments : Moments
        Moment matrices centred at (j1, j2).
    information : TangentInformation
        Observed information on the tangent space (rad^-2).
    acc_offset_m_s2 : float
        Best admissible accelerometer offset at (j1, j2), m/s^2.
    offset_free : bool
        Whether that offset lies strictly inside its bounds (a free nuisance parameter).
    gyr1_bias_rad_s, gyr2_bias_rad_s : ndarray or None
        Gyroscope biases removed before weighting, rad/s.
    sampling_rate_hz : float
        Sampling rate of ``features``, Hz (the trial's, divided by the decimation after a low-pass).
    """

    j1: np.ndarray
    j2: np.ndarray
    features: Features
    gyro_weight: np.ndarray
    acc_weight: np.ndarray
    moments: Moments
    information: TangentInformation
    acc_offset_m_s2: float
    offset_free: bool
    gyr1_bias_rad_s: np.ndarray | None
    gyr2_bias_rad_s: np.ndarray | None
    sampling_rate_hz: float


def _weighted_moments(data: _TrialData, weights: tuple, center: tuple[np.ndarray, np.ndarray]) -> Moments:
    """Moments of all samples under ``weights`` (from ``_weights``), centred at ``center``."""
    return accumulate_moments(
        data.features,
        weights[0],
        weights[1],
        center,
        gyr_noise_var=data.noise.gyr_noise_rad_s**2,
        correction_weight=weights[4],
    )


def _profile_relaxation(
    moments: Moments, offset_m_s2: float, iterations: int = 3, max_step_rad: float = 0.2
) -> Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Newton steps on the moment-form objective with one tangent direction held fixed.

    Returns ``relax(j1, j2, headings)``, which re-minimises K points (axes of shape (K, 3)) in the
    tangent directions orthogonal to each point's heading (rows of the (K, 6) ``headings``), for
    profile probes along curved valleys.
    """

    def relax(j1: np.ndarray, j2: np.ndarray, headings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        active = np.ones(j1.shape[0], dtype=bool)
        for _ in range(iterations):
            gradient, hessian, basis = objective_derivatives(moments, j1, j2, offset_m_s2)
            v = np.einsum("kia,ki->ka", basis, headings)
            norm = np.linalg.norm(v, axis=1)
            active &= norm > 0.0
            v /= np.where(active, norm, 1.0)[:, None]
            projector = np.eye(4) - v[:, :, None] * v[:, None, :]
            reduced = projector @ hessian @ projector
            projected = np.einsum("kab,kb->ka", projector, gradient)
            step = -np.einsum("kab,kb->ka", np.linalg.pinv(reduced, rcond=1e-10), projected)
            size = np.linalg.norm(step, axis=1)
            active &= np.isfinite(size) & (size >= 1e-12)
            if not active.any():
                break
            unit = step / np.where(active, size, 1.0)[:, None]
            moved1, moved2 = geodesic_step(j1, j2, basis, unit, np.minimum(size, max_step_rad))
            j1 = np.where(active[:, None], moved1, j1)
            j2 = np.where(active[:, None], moved2, j2)
        return j1, j2

    return relax


def _start_solution(moments: Moments, start: tuple[np.ndarray, np.ndarray], max_offset: float) -> NLPSolution:
    """A start as an (unpolished) solution: its costs under ``moments``, no IPOPT iterations."""
    offset = moments.best_offset(start[0], start[1], max_offset)
    return NLPSolution(
        j1=start[0],
        j2=start[1],
        offset_m_s2=offset,
        cost=moments.cost(start[0], start[1], offset),
        corrected_cost=moments.corrected_cost(start[0], start[1], offset),
        success=True,
        status="start",
        iterations=0,
        stats={},
    )


def _robust_weights(normalised: np.ndarray, loss: str, scale: float) -> np.ndarray:
    u = np.abs(normalised) / scale
    if loss == "huber":
        return np.where(u <= 1.0, 1.0, 1.0 / np.maximum(u, 1.0))
    if loss == "cauchy":
        return 1.0 / (1.0 + u * u)
    return np.ones_like(u)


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
        self._coarse_nlp = AxisNLP(options.ipopt_options, coarse=True)
        self._nlp = AxisNLP(options.ipopt_options)
        self._max_offset = options.noise.max_acc_offset_m_s2 if options.use_accelerometer else 0.0
        self._prepared: weakref.WeakKeyDictionary[Trial, _TrialData] = weakref.WeakKeyDictionary()
        self._joint_nlp: JointPositionNLP | None = None
        self._grid1 = fibonacci_sphere(options.grid_points, hemisphere=True)
        self._grid2 = fibonacci_sphere(2 * options.grid_points)

    # ------------------------------------------------------------------ preprocessing
    def _biases(self, trial: Trial) -> tuple[np.ndarray | None, np.ndarray | None, str, float]:
        opts = self.options
        if opts.gyr1_bias_rad_s is not None or opts.gyr2_bias_rad_s is not None:
            b1 = np.asarray(opts.gyr1_bias_rad_s or (0.0, 0.0, 0.0), dtype=np.float64)
            b2 = np.asarray(opts.gyr2_bias_rad_s or (0.0, 0.0, 0.0), dtype=np.float64)
            return b1, b2, "given", 0.0
        if not opts.remove_gyro_bias:
            return None, None, "none", 0.0
        b1, b2, rest = estimate_gyro_bias(trial, opts.rest_detection)
        rest_s = float(rest.sum() / trial.sampling_rate_hz)
        if b1 is None:
            return None, None, "none", rest_s
        return b1, b2, "rest", rest_s

    def _weights(
        self, data: _TrialData, j: tuple[np.ndarray, np.ndarray] | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per-sample weights at the axes ``j`` (None: axis-free).

        Returns the gyroscope and accelerometer weights ``1 / variance`` times robust factors, the robust
        factors themselves, and the weights of the errors-in-variables correction: the gyroscope weights
        where the first-order noise term dominates the residual variance (``|P1 w1|^2 + |P2 w2|^2 >``
        :data:`CORRECTION_GATE` ``s^2``), zero near the constraint's kink, where the linearised
        correction does not hold.
        """
        opts = self.options
        features = data.features
        n = features.n_samples
        correction = np.zeros(n)
        if not opts.use_gyroscope:
            gyro_var = np.full(n, np.inf)
        elif j is None:
            gyro_var = gyro_prior_variance(features.gyr1.T, features.gyr2.T, data.noise)
        else:
            perp1, perp2 = features.rate_components(j[0], j[1])
            gyro_var = gyro_variance_from_perpendicular(perp1, perp2, data.noise)
            gate = perp1 + perp2 > CORRECTION_GATE * data.noise.gyr_noise_rad_s**2
            correction = gate * (data.weight_scale / gyro_var)
        gyro_w = data.weight_scale / gyro_var
        acc_w = data.weight_scale / data.acc_variance if opts.use_accelerometer else np.zeros(n)
        robust_gyro = np.ones(n)
        robust_acc = np.ones(n)
        if j is not None and opts.robust_loss != "none":
            r_gyro, r_acc = features.residuals(j[0], j[1])
            robust_gyro = _robust_weights(r_gyro * np.sqrt(gyro_w), opts.robust_loss, opts.robust_scale)
            robust_acc = _robust_weights(r_acc * np.sqrt(acc_w), opts.robust_loss, opts.robust_scale)
        return gyro_w * robust_gyro, acc_w * robust_acc, robust_gyro, robust_acc, correction * robust_gyro

    def _exact_cost(
        self, data: _TrialData, robust_gyro: np.ndarray, robust_acc: np.ndarray
    ) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """The objective with the gyroscope variances evaluated at the axes themselves.

        Evaluated on ``data`` (possibly thinned) and scaled by its ``step`` to the size of the trial;
        the returned function takes K axis pairs of shape (K, 3) and returns the K costs.
        """
        opts = self.options
        features = data.features
        step = data.step
        robust_gyro = robust_gyro[::step]
        robust_acc = robust_acc[::step]
        acc_w = robust_acc / data.acc_variance if opts.use_accelerometer else np.zeros(features.n_samples)
        acc_w_sum = max(float(acc_w.sum()), np.finfo(float).tiny)
        max_offset = self._max_offset

        def cost(j1: np.ndarray, j2: np.ndarray) -> np.ndarray:
            r_gyro, r_acc = features.residuals(j1, j2)
            offset = np.clip(r_acc @ acc_w / acc_w_sum, -max_offset, max_offset)
            r_acc -= offset[:, None]
            r_acc *= r_acc
            total = r_acc @ acc_w
            if opts.use_gyroscope:
                var = gyro_variance_from_perpendicular(*features.rate_components(j1, j2), data.noise)
                r_gyro *= r_gyro
                r_gyro /= var
                total += r_gyro @ robust_gyro
            return step * data.weight_scale * total

        return cost

    # ------------------------------------------------------------------ starts
    def _starts(self, moments: Moments) -> tuple[list[tuple[np.ndarray, np.ndarray]], int, float]:
        opts = self.options
        starts: list[tuple[np.ndarray, np.ndarray]] = []
        lifted_rank, rank1_ratio = 0, 1.0
        if opts.use_gyroscope:
            lifted = lifted_gyro_solution(moments, rank_rtol=opts.rank_rtol)
            lifted_rank, rank1_ratio = lifted.rank, lifted.rank1_ratio
            pairings = [(lifted.j1, lifted.j2), (lifted.j1, -lifted.j2)]
            starts.append(min(pairings, key=lambda p: moments.profiled_cost(*p, self._max_offset)))
        if opts.use_accelerometer:
            kernel = acc_kernel_solution(moments)
            if kernel is not None:
                candidate = (kernel[0], kernel[1])
                if all(_pair_distance_deg(candidate, s) > DISTINCT_DEG for s in starts):
                    starts.append(candidate)
        need_grid = lifted_rank < 10 or rank1_ratio > MAX_LIFTED_RANK1_RATIO or not opts.use_gyroscope
        if need_grid:
            costs = grid_costs(moments, self._grid1, self._grid2)
            order = np.argsort(costs, axis=None)
            added = 0
            for flat in order[: 50 * MAX_GRID_STARTS]:
                i, k = np.unravel_index(flat, costs.shape)
                candidate = (self._grid1[i], self._grid2[k])
                if all(_pair_distance_deg(candidate, s) > DISTINCT_DEG for s in starts):
                    starts.append(candidate)
                    added += 1
                    if added == MAX_GRID_STARTS:
                        break
            logger.debug(
                "lifted rank %d, rank-one ratio %.3g: %d grid starts added", lifted_rank, rank1_ratio, added
            )
        return starts, lifted_rank, rank1_ratio

    def _polish(
        self, moments: Moments, start: tuple[np.ndarray, np.ndarray], log: list, *, coarse: bool = False
    ) -> NLPSolution:
        nlp = self._coarse_nlp if coarse else self._nlp
        sol = nlp.solve(moments, start[0], start[1], max_offset_m_s2=self._max_offset)
        log.append(sol)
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
    def _prepare(self, trial: Trial) -> _TrialData:
        """Bias removal, despiking, low-pass and features of a trial, cached while the trial lives.

        Trials are immutable, so :meth:`solve` followed by :meth:`evaluate` (or the analysis built on
        it) on the same trial prepares it once.
        """
        cached = self._prepared.get(trial)
        if cached is not None:
            return cached
        data = self._prepare_uncached(trial)
        self._prepared[trial] = data
        return data

    def _prepare_uncached(self, trial: Trial) -> _TrialData:
        opts = self.options
        bias1, bias2, bias_source, rest_s = self._biases(trial)
        rate = trial.sampling_rate_hz
        cutoff = opts.lowpass_hz
        if cutoff is not None and not isinstance(cutoff, str) and cutoff >= 0.5 * rate:
            raise HingeAxisError(
                f"lowpass_hz={cutoff!r} must lie below the Nyquist frequency {0.5 * rate:g} Hz of this trial"
            )
        fraction = 1.0
        step = 1
        band = None
        derivative_gain = 0.0
        stacked = trial.stacked_signals
        if cutoff is not None and trial.n_samples > 60:
            noise_std = np.repeat([opts.noise.gyr_noise_rad_s, opts.noise.acc_noise_m_s2], 6)
            stacked = despike(stacked, rate, noise_std)
            # One FFT: the cutoff (if automatic), the zero-phase low-pass evaluated at every step-th
            # sample, and the angular accelerations of the band-limited rates. The band-limited signals
            # are kept at no less than DECIMATION_MARGIN samples per cutoff period: every sample then
            # stands for `step` original ones (weights times step), which keeps the information and the
            # chi-square scale while all later O(N) work shrinks by `step`.
            band = band_limit(
                stacked,
                rate,
                cutoff,
                margin=DECIMATION_MARGIN,
                min_samples=MIN_DECIMATED_SAMPLES,
                derivative_columns=6,
                auto_columns=6,
            )
        if band is not None:
            cutoff, fraction, step = band.cutoff_hz, band.noise_fraction, band.step
            rate = band.sampling_rate_hz
            stacked, dgyr = band.signals, band.derivatives
            derivative_gain = band.derivative_noise_gain_s2
        else:
            cutoff = None
            stacked = np.array(stacked)
        # Despiking, the low-pass and differentiation commute with removing a constant bias, so it is
        # removed from the (fewer) samples that are kept.
        if bias1 is not None:
            stacked[:, :6] -= np.concatenate([bias1, bias2])
        gyr1, gyr2, acc1, acc2 = (stacked[:, 3 * k : 3 * k + 3] for k in range(4))
        if band is None:
            dgyr = np.hstack([angular_acceleration(gyr1, rate), angular_acceleration(gyr2, rate)])
        dgyr1, dgyr2 = np.ascontiguousarray(dgyr[:, :3]), np.ascontiguousarray(dgyr[:, 3:])
        # After a low-pass the white noise left in each sample has `fraction` of its variance.
        noise = dataclasses.replace(
            opts.noise,
            gyr_noise_rad_s=opts.noise.gyr_noise_rad_s * np.sqrt(fraction),
            acc_noise_m_s2=opts.noise.acc_noise_m_s2 * np.sqrt(fraction),
        )
        acc_variance = acc_residual_variance(acc1, gyr1, dgyr1, acc2, gyr2, dgyr2, noise)
        features = Features.from_signals(gyr1, gyr2, acc1, acc2)
        return _TrialData(
            features,
            acc_variance,
            bias1,
            bias2,
            bias_source,
            rest_s,
            noise,
            cutoff,
            fraction,
            decimation=step,
            sampling_rate_hz=rate,
            dgyr1=dgyr1,
            dgyr2=dgyr2,
            derivative_noise_gain_s2=derivative_gain,
        )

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
        opts = self.options
        data = self._prepare(trial)
        thin = data.thinned(START_SAMPLES)
        start_moments = accumulate_moments(thin.features, *self._weights(thin, None)[:2])
        solves: list[NLPSolution] = []
        starts, lifted_rank, rank1_ratio = self._starts(start_moments)
        if len(starts) == 1 and lifted_rank == 10 and rank1_ratio <= MAX_LIFTED_RANK1_RATIO:
            # A single, well-determined closed-form start: the first reweighting polish starts from it
            # (a coarse polish under the axis-free weights would only move it within the same basin).
            best = _start_solution(start_moments, starts[0], self._max_offset)
        else:
            polished = [self._polish(start_moments, s, solves, coarse=True) for s in starts]
            finite = [p for p in polished if np.isfinite(p.cost)]
            if not finite:
                raise SolverError(
                    f"no start gave a finite solution; IPOPT statuses: {[p.status for p in polished]}"
                )
            best = min(finite, key=lambda p: p.cost)
        best, moments, weights = self._reweight(data, best, solves, polish_first=not solves)
        if opts.estimate_model_error and opts.use_gyroscope:
            # The model error is estimated at the converged (and, with a robust loss, outlier-resistant)
            # solution; only if it is significant does a second round of reweighting run.
            with_error = self._with_model_error(data, best.j1, best.j2)
            if with_error is not data:
                data = with_error
                thin = data.thinned(START_SAMPLES)
                best, moments, weights = self._reweight(data, best, solves)
        alternative = self._alternative(moments, best, solves)
        if alternative.cost < best.cost:
            best, alternative = self._polish(moments, (alternative.j1, alternative.j2), solves), best
        exact_cost = self._exact_cost(thin, weights[2], weights[3])
        motion = relative_motion(
            thin.features.gyr1.T, thin.features.gyr2.T, data.sampling_rate_hz / thin.step
        )
        estimate = self._result(
            trial, data, moments, best, alternative, solves, lifted_rank, exact_cost, motion, started
        )
        if opts.joint_position and estimate.identifiability != NOT_IDENTIFIABLE:
            position = self.joint_position(trial, estimate)
            axes = {}
            if position.axes_adopted:
                std = position.information.axis_std_deg
                axes = {"j1": position.j1, "j2": position.j2, "j1_std_deg": std[0], "j2_std_deg": std[1]}
                axes["axes_source"] = "joint_position"
            estimate = dataclasses.replace(
                estimate, joint_position=position, wall_time_s=time.perf_counter() - started, **axes
            )
        return estimate

    def _reweight(
        self, data: _TrialData, best: NLPSolution, solves: list[NLPSolution], *, polish_first: bool = False
    ) -> tuple[NLPSolution, Moments, tuple]:
        """Reweighting passes on all samples until the axes stop moving; returns the last state.

        Before each IPOPT polish, one Newton step on the reweighted objective predicts how far the polish
        would move the axes; when that is below the tolerance the axes have converged and the polish is
        skipped (the returned moments then carry the weights of the returned axes). With
        ``polish_first`` the first polish always runs (``best`` is a start, not a solution).
        """
        opts = self.options
        weights = self._weights(data, (best.j1, best.j2))
        moments = None
        for iteration in range(max(1, opts.max_reweighting_iterations)):
            moments = _weighted_moments(data, weights, (best.j1, best.j2))
            predicted = None if polish_first and iteration == 0 else self._predicted_move(moments, best)
            if predicted is not None and predicted[0] < predicted[1]:
                logger.debug("reweighting converged: Newton step %.3g deg", predicted[0])
                break
            new = self._polish(moments, (best.j1, best.j2), solves)
            moved = max(axis_angle_deg(new.j1, best.j1), axis_angle_deg(new.j2, best.j2))
            best = new
            weights = self._weights(data, (best.j1, best.j2))
            stds = tangent_information(moments, best.j1, best.j2).axis_std_deg()
            logger.debug("reweighting pass %d moved the axes by %.3g deg", iteration + 1, moved)
            if moved < self._reweighting_tolerance(stds):
                break
        return best, moments, weights

    def _reweighting_tolerance(self, stds: tuple[float, float] | None) -> float:
        """Axes moving less than this (degrees) have converged: the option, or 2 % of the smaller std."""
        tolerance = self.options.reweighting_tol_deg
        if stds is not None:
            tolerance = max(tolerance, REWEIGHTING_STD_FRACTION * min(stds))
        return tolerance

    def _predicted_move(self, moments: Moments, at: NLPSolution) -> tuple[float, float] | None:
        """Angle of one Newton step of the NLP's objective from ``at``, and the tolerance, degrees.

        The accelerometer offset is profiled out when it lies inside its bounds. None when the Hessian
        is not positive definite (no prediction; the polish must run).
        """
        offset = moments.best_offset(at.j1, at.j2, self._max_offset)
        gradient, hessian, basis = objective_derivatives(moments, at.j1, at.j2, offset)
        if moments.acc_weight_sum > 0.0 and abs(offset) < 0.999 * self._max_offset:
            coupling = basis.T @ moments.acc_sum
            hessian = hessian - 2.0 * np.outer(coupling, coupling) / moments.acc_weight_sum
        eigenvalues, eigenvectors = np.linalg.eigh(hessian)
        if not eigenvalues[0] > 0.0:
            return None
        step = -(eigenvectors / eigenvalues) @ (eigenvectors.T @ gradient)
        covariance = 2.0 * (eigenvectors / eigenvalues) @ eigenvectors.T
        stds = (
            float(np.degrees(np.sqrt(np.trace(covariance[:2, :2])))),
            float(np.degrees(np.sqrt(np.trace(covariance[2:, 2:])))),
        )
        move = float(np.degrees(max(np.linalg.norm(step[:2]), np.linalg.norm(step[2:]))))
        return move, self._reweighting_tolerance(stds)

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
        weights = self._weights(data, (j1, j2))
        moments = _weighted_moments(data, weights, (j1, j2))
        f = data.features
        gyr1, gyr2 = f.gyr1.T, f.gyr2.T
        raw_rate = data.sampling_rate_hz * data.decimation
        dgyr1, dgyr2 = data.dgyr1, data.dgyr2
        if data.lowpass_hz is None:
            dgyr_variance = derivative_noise_variance(opts.noise.gyr_noise_rad_s, raw_rate)
        else:
            dgyr_variance = opts.noise.gyr_noise_rad_s**2 * data.derivative_noise_gain_s2
        smoothed = None
        if data.lowpass_hz is None:
            smoothed = smoothed_angular_acceleration(gyr1, gyr2, raw_rate, opts.noise.gyr_noise_rad_s)
        if smoothed is not None:
            dgyr1, dgyr2, dgyr_variance = smoothed
        features = exact_features(f.acc[:3].T, gyr1, dgyr1, -f.acc[3:].T, gyr2, dgyr2)
        noise = ExactNoise(
            acc_variance_m2_s4=data.noise.acc_noise_m_s2**2,
            gyr_variance_rad2_s2=data.noise.gyr_noise_rad_s**2,
            dgyr_variance_rad2_s4=dgyr_variance,
            gyr_relative_error=data.noise.gyr_relative_error,
            weight_scale=data.weight_scale,
        )
        robust = None
        if opts.robust_loss != "none":
            robust = functools.partial(_robust_weights, loss=opts.robust_loss, scale=opts.robust_scale)
        gyro_params = (
            moments.gyro, moments.gyro_center, moments.gyro_linear, moments.gyro_offset,
            moments.gyro_correction,
        )  # fmt: skip
        position = solve_joint_position(
            self._joint_nlp, gyro_params, features, (gyr1, dgyr1, gyr2, dgyr2), noise, j1, j2,
            self._max_offset, f.n_samples, max_std_m=opts.joint_position_max_std_m, robust=robust,
        )  # fmt: skip
        adopted, reason = adopt_joint_axes(position, axis_only_std)
        if position.model_floor_m_s2 > EXACT_MODEL_FLOOR_M_S2:
            logger.debug("exact-model floor estimated at %.3g m/s^2", position.model_floor_m_s2)
        return dataclasses.replace(
            position, axis_only_std_deg=axis_only_std, axes_adopted=adopted, axes_reason=reason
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
        weights = self._weights(data, (j1, j2))
        moments = _weighted_moments(data, weights, (j1, j2))
        offset = moments.best_offset(j1, j2, self._max_offset)
        offset_free = abs(offset) < 0.999 * self._max_offset
        info = tangent_information(moments, j1, j2, offset_m_s2=offset, offset_free=offset_free)
        return AxisEvaluation(
            j1=j1,
            j2=j2,
            features=data.features,
            gyro_weight=weights[0],
            acc_weight=weights[1],
            moments=moments,
            information=info,
            acc_offset_m_s2=offset,
            offset_free=offset_free,
            gyr1_bias_rad_s=data.bias1,
            gyr2_bias_rad_s=data.bias2,
            sampling_rate_hz=data.sampling_rate_hz,
        )

    def _data_at(self, trial: Trial, j1: np.ndarray, j2: np.ndarray) -> _TrialData:
        """The prepared trial with the model error :meth:`solve` would estimate at (j1, j2)."""
        data = self._prepare(trial)
        if self.options.estimate_model_error and self.options.use_gyroscope:
            data = self._with_model_error(data, j1, j2)
        return data

    def _with_model_error(self, data: _TrialData, j1: np.ndarray, j2: np.ndarray) -> _TrialData:
        """Add the relative gyroscope error the residuals at (j1, j2) imply to the data's noise model."""
        perp1, perp2 = data.features.rate_components(j1, j2)
        residual, _ = data.features.residuals(j1, j2)
        error = estimate_relative_error(residual, perp1, perp2, data.noise)
        if error <= data.noise.gyr_relative_error:
            return data
        # Only an error that changes the weights matters: its variance term (2 e)^2 |P w|^4 must reach
        # 10 % of the white-noise term 4 s^2 |P w|^2 at the median rotating sample.
        perp = np.median((perp1 + perp2)[perp1 + perp2 > 0]) if np.any(perp1 + perp2 > 0) else 0.0
        if (2.0 * error) ** 2 * perp**2 < 0.1 * 4.0 * data.noise.gyr_noise_rad_s**2 * perp:
            return data
        logger.debug("relative gyroscope model error estimated at %.3g", error)
        return dataclasses.replace(data, noise=dataclasses.replace(data.noise, gyr_relative_error=error))

    def _alternative(self, moments: Moments, best: NLPSolution, solves: list[NLPSolution]) -> NLPSolution:
        """The other sign pairing: (j1, -j2) polished, or left where it is if the polish runs back to best.

        The gyroscope cost is blind to the pairing, so the flip has the same gyroscope cost; a polish that
        slides back into the chosen solution means the flip has no basin of its own, and its cost at the
        flip itself measures how clearly the accelerometer rejects it.
        """
        flip = (best.j1, -best.j2)
        polished = self._polish(moments, flip, solves)
        if _pair_distance_deg((polished.j1, polished.j2), flip) < DISTINCT_DEG:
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

    def _result(
        self,
        trial: Trial,
        data: _TrialData,
        moments: Moments,
        best: NLPSolution,
        alternative: NLPSolution,
        solves: list[NLPSolution],
        lifted_rank: int,
        exact_cost: Callable[[np.ndarray, np.ndarray], float],
        motion: RelativeMotion,
        started: float,
    ) -> AxisEstimate:
        opts = self.options
        sign = _sign_convention(best.j1, opts.j1_hint)
        alt_sign = _sign_convention(alternative.j1, opts.j1_hint)
        j1, j2 = sign * best.j1, sign * best.j2
        alt1, alt2 = alt_sign * alternative.j1, alt_sign * alternative.j2
        n = data.features.n_samples
        reduced = best.cost / max(1.0, data.n_effective - 4.0)
        offset_free = abs(best.offset_m_s2) < 0.999 * self._max_offset
        info = tangent_information(
            moments, j1, j2, offset_m_s2=sign * best.offset_m_s2, offset_free=offset_free
        )
        offset = sign * best.offset_m_s2
        relax = _profile_relaxation(moments, offset)
        rises, ratios = probe_flatness(exact_cost, j1, j2, info, relax=relax)
        sign_gap = alternative.cost - best.cost if opts.use_accelerometer else None
        verdict, evidence, reasons = decide(
            info,
            probe_rises=rises,
            flatness_ratios=ratios,
            n_samples=int(round(data.n_effective)),
            lifted_rank=lifted_rank,
            sign_cost_gap=sign_gap,
            sign_z_threshold=opts.sign_z_threshold,
            relative_rate_rad_s=motion.peak_relative_rate_rad_s,
            min_relative_rate_rad_s=opts.min_relative_rate_rad_s,
            reduced_chi_square=reduced,
            max_std_deg=opts.max_std_deg,
            sign_threshold=opts.sign_threshold,
            rank_rtol=opts.rank_rtol,
        )
        stds = axis_std_deg(info, evidence) if verdict != NOT_IDENTIFIABLE else None
        p1, p2 = data.features.rate_components(j1, j2)
        gyr_rms = float(np.sqrt(np.mean((np.sqrt(p1) - np.sqrt(p2)) ** 2)))
        _, r_acc = data.features.residuals(j1, j2)
        acc_rms = float(np.sqrt(np.mean(r_acc**2)))
        success = best.success and alternative.success
        message = {
            UNIQUE: "hinge axes identified uniquely",
            UP_TO_SIGN: "hinge axes identified up to the sign pairing; the other pairing is in `alternative`",
            NOT_IDENTIFIABLE: "the motion does not identify the hinge axes; see `reasons`",
        }[verdict]
        if not success:
            message = f"IPOPT did not converge ({best.status}); the estimate may be inaccurate. " + message
            logger.warning("IPOPT did not converge: %s / %s", best.status, alternative.status)
        if verdict == NOT_IDENTIFIABLE:
            logger.warning("hinge axes not identifiable: %s", reasons[0])
        crosscheck, quality, fusion = None, None, None
        fuse = verdict != NOT_IDENTIFIABLE and (
            opts.fusion == "always"
            or (opts.fusion == "auto" and data.noise.gyr_relative_error > opts.noise.gyr_relative_error)
        )
        if opts.crosscheck or fuse:
            std1, std2 = (None, None) if stds is None else stds
            biases = {"gyr1_bias_rad_s": data.bias1, "gyr2_bias_rad_s": data.bias2}
            crosscheck = orientation_crosscheck(trial, j1, j2, j1_std_deg=std1, j2_std_deg=std2, **biases)
        if fuse:
            fusion = self._fuse(trial, data, j1, j2, offset, stds, crosscheck)
            if fusion.applied:
                j1, j2, stds = fusion.j1, fusion.j2, (fusion.j1_std_deg, fusion.j2_std_deg)
                if max(fusion.heterogeneity_deg) > 0.0:
                    reasons = (*reasons, fusion.message)
        if opts.crosscheck:
            quality = hinge_quality(trial, j1, j2, noise=opts.noise, **biases)
            fused = fusion is not None and fusion.applied
            if crosscheck.available and crosscheck.agrees is False and not fused:
                logger.warning("orientation cross-check disagrees: %s", crosscheck.message)
                reasons = (*reasons, crosscheck.message)
            if quality.verdict in (APPROXIMATE, NOT_HINGE):
                reasons = (
                    *reasons,
                    f"the joint does not behave like an ideal hinge ({quality.message}); the axis is the "
                    "best hinge fit and its uncertainty may be larger than the Cramer-Rao bound says",
                )
        return AxisEstimate(
            j1=j1,
            j2=j2,
            identifiability=verdict,
            evidence=evidence,
            reasons=reasons,
            alternative=SignCandidate(alt1, alt2, alternative.cost) if verdict == UP_TO_SIGN else None,
            success=success,
            status=best.status,
            message=message,
            cost=best.cost,
            gyr_rms_rad_s=gyr_rms,
            acc_rms_m_s2=acc_rms,
            j1_std_deg=None if stds is None else float(stds[0]),
            j2_std_deg=None if stds is None else float(stds[1]),
            fisher=info.fisher,
            iterations=sum(s.iterations for s in solves),
            n_solves=len(solves),
            wall_time_s=time.perf_counter() - started,
            gyr1_bias_rad_s=data.bias1,
            gyr2_bias_rad_s=data.bias2,
            bias_source=data.bias_source,
            rest_s=data.rest_s,
            acc_offset_m_s2=sign * best.offset_m_s2,
            lowpass_hz=data.lowpass_hz,
            gyr_model_error=data.noise.gyr_relative_error,
            n_samples=trial.n_samples,
            n_samples_used=n,
            crosscheck=crosscheck,
            hinge_quality=quality,
            fusion=fusion,
            solver_stats=best.stats,
        )

    def _fuse(
        self,
        trial: Trial,
        data: _TrialData,
        j1: np.ndarray,
        j2: np.ndarray,
        offset: float,
        stds: tuple[float, float] | None,
        crosscheck,
    ) -> AxisFusion:
        """Combine the estimate with the orientation cross-check (:mod:`estimation.fusion`)."""
        if crosscheck is None:
            return not_fused(j1, j2, "no cross-check")
        weights = self._weights(data, (j1, j2))
        n = data.features.n_samples
        time_s = np.asarray(trial.time_s)[:: data.decimation][:n]
        noise_var = data.noise.gyr_noise_rad_s**2
        return fuse_with_crosscheck(
            data.features, (weights[0], weights[1], weights[4]), noise_var, time_s, j1, j2, offset, stds,
            crosscheck, require_evidence=self.options.fusion == "auto",
        )  # fmt: skip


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
