"""The two kinematic constraints at the estimate, sample by sample (a part of the report).

Split from :mod:`analysis.report`; import :class:`ReportResiduals` and :func:`report_residuals` from there.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from analysis.aligned import aligned_trial
from analysis.debiased import debiased_gyros
from estimation import AxisEstimate, HingeAxisProblem, Trial
from estimation.exceptions import HingeAxisError
from estimation.residuals import acc_residual, gyro_residual_norm


@dataclasses.dataclass(frozen=True, eq=False)
class ReportResiduals:
    """The two kinematic constraints evaluated at the estimate, sample by sample.

    Attributes
    ----------
    time_s : ndarray, shape (N,)
        Sample times from the start of the trial, s.
    fitted_time_s : ndarray, shape (M,)
        Times of the samples the estimator fits, s (after a low-pass it keeps every k-th sample, so
        M is about N / k).
    gyro_rad_s : ndarray, shape (M,)
        ``|w1 x j1| - |w2 x j2|`` on the signals the estimator fits (gyroscope biases removed, then its
        despiking, low-pass and decimation), rad/s; its RMS is ``estimate.gyr_rms_rad_s``.
    acc_m_s2 : ndarray, shape (M,)
        ``j1'a1 - j2'a2`` on the signals the estimator fits, m/s^2 (the constant offset not removed);
        its RMS is ``estimate.acc_rms_m_s2``.
    gyro_raw_rad_s, acc_raw_m_s2 : ndarray, shape (N,)
        The same on the recorded signals at every sample (gyroscope biases removed, nothing filtered).
    acc_offset_m_s2 : float
        The constant accelerometer offset the estimator absorbs at these axes (the weighted mean of
        ``acc_m_s2`` within its bounds), m/s^2.
    lowpass_hz : float or None
        Cutoff of the estimator's low-pass, Hz; None when it did not filter.
    """

    time_s: np.ndarray
    fitted_time_s: np.ndarray
    gyro_rad_s: np.ndarray
    acc_m_s2: np.ndarray
    gyro_raw_rad_s: np.ndarray
    acc_raw_m_s2: np.ndarray
    acc_offset_m_s2: float
    lowpass_hz: float | None

    def to_dict(self) -> dict[str, Any]:
        """Statistics of the residuals (the series themselves are not stored)."""

        def rms(x: np.ndarray) -> float:
            return float(np.sqrt(np.mean(x**2)))

        return {
            "gyro_rms_rad_s": rms(self.gyro_rad_s),
            "gyro_max_abs_rad_s": float(np.max(np.abs(self.gyro_rad_s))),
            "gyro_raw_rms_rad_s": rms(self.gyro_raw_rad_s),
            "acc_rms_m_s2": rms(self.acc_m_s2),
            "acc_max_abs_m_s2": float(np.max(np.abs(self.acc_m_s2))),
            "acc_rms_about_offset_m_s2": rms(self.acc_m_s2 - self.acc_offset_m_s2),
            "acc_raw_rms_m_s2": rms(self.acc_raw_m_s2),
            "acc_offset_m_s2": self.acc_offset_m_s2,
            "lowpass_hz": self.lowpass_hz,
            "n_fitted_samples": int(self.fitted_time_s.size),
        }


def report_residuals(
    trial: Trial, estimate: AxisEstimate, problem: HingeAxisProblem | None = None
) -> ReportResiduals:
    """Evaluate both constraints at the estimate (:mod:`estimation.residuals`).

    The fitted residuals use the signals exactly as the estimator prepares them
    (:meth:`estimation.HingeAxisProblem.evaluate`: gyroscope biases removed, despiked, low-passed), so
    their RMS values equal ``estimate.gyr_rms_rad_s`` and ``estimate.acc_rms_m_s2``; the raw residuals
    use the recorded signals with only the estimator's gyroscope biases removed.

    Parameters
    ----------
    trial : Trial
    estimate : AxisEstimate
        The estimate of this trial.
    problem : HingeAxisProblem, optional
        The problem of the estimate (a default problem when omitted).

    Returns
    -------
    ReportResiduals
    """
    problem = problem or HingeAxisProblem()
    j1, j2 = estimate.j1, estimate.j2
    trial = aligned_trial(trial, estimate)  # the samples the estimate was fitted to
    evaluation = problem.evaluate(trial, j1, j2)
    f = evaluation.features
    time_s = trial.time_s - trial.time_s[0]
    step = max(1, round(trial.sampling_rate_hz / evaluation.sampling_rate_hz))
    fitted_time_s = time_s[::step]
    if fitted_time_s.size != f.n_samples:
        raise HingeAxisError(
            f"the estimator fits {f.n_samples} of {trial.n_samples} samples at "
            f"{evaluation.sampling_rate_hz:g} Hz, which is not every {step}-th sample"
        )
    gyr1, gyr2 = debiased_gyros(trial, estimate)
    return ReportResiduals(
        time_s=time_s,
        fitted_time_s=fitted_time_s,
        gyro_rad_s=gyro_residual_norm(f.gyr1.T, f.gyr2.T, j1, j2),
        acc_m_s2=acc_residual(f.acc[:3].T, -f.acc[3:].T, j1, j2),
        gyro_raw_rad_s=gyro_residual_norm(gyr1, gyr2, j1, j2),
        acc_raw_m_s2=acc_residual(trial.acc1, trial.acc2, j1, j2),
        acc_offset_m_s2=float(evaluation.acc_offset_m_s2),
        lowpass_hz=estimate.lowpass_hz,
    )
