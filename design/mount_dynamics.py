"""Time courses of a mount's deflection: oscillator, random forcing, impacts, drift, joint coupling.

Each axis of a mount mode (:class:`~design.mounting.WobbleModel` rotation angle or
:class:`~design.mounting.TranslationModel` displacement) obeys

``q'' + 2 zeta w_n q' + w_n^2 q = u(t)``, ``u = -gain * drive + (|w_seg| / w_ref) n(t) + impacts``

plus closed-form terms (drift, joint-angle coupling) added to ``q``, ``q'`` and ``q''``.

Integration. The forcing is built on an internal grid of step ``h = 1 / (m f_s)`` (``m`` the
smallest integer with ``m f_s >= INTERNAL_RATE_HZ = 1000`` Hz, so every sample time is a grid
point) and the oscillator is advanced with the exact discretisation for a forcing that is linear
between grid points (first-order hold, a 2-pole IIR filter applied with ``scipy.signal.lfilter``).
The states at the samples are therefore the exact position and velocity of the oscillator driven by
the piecewise-linear interpolant of ``u``, and ``q'' = u - 2 zeta w_n q' - w_n^2 q`` is its exact
acceleration: the deflection, its rate and its acceleration are mutually consistent to rounding.
The only approximation is the interpolation of the forcing between grid points, at most
``h^2 / 8 max|u''|``: about 1e-7 of the drive for the paper motions, and a few 1e-3 of the forcing
at 1 kHz for the random forcing ``n(t)`` (white noise on the grid through a 2nd-order Butterworth
low-pass at twice the natural frequency, so that the forcing and with it the accelerometer stay
band-limited; scaled so that the stationary response RMS at full level is the model's
``motion_rms``) and for the impact pulses (raised cosines of 0.3 natural periods). The oscillator
starts at rest at ``t = 0`` (exactly when the forcing vanishes there, as for every motion that
starts at rest; otherwise with the state ``h^2 u(0) / 6``).

:mod:`scipy.signal` is imported where a soft mount is simulated, not with the package: it takes
about 0.4 s to import, which every command line call would pay.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import linalg

from design.mounting import TranslationModel, WobbleModel
from design.trajectory import SinusoidSum, Window

__all__ = [
    "DRIFT_BAND_HZ",
    "INTERNAL_RATE_HZ",
    "Deflection",
    "Impacts",
    "draw_impacts",
    "internal_factor",
    "mode_deflection",
    "oscillator_filter",
]

#: Minimum rate of the internal grid on which the mount oscillators are integrated, Hz.
INTERNAL_RATE_HZ = 1000.0

#: Frequency band of the slow drift's sinusoids, Hz.
DRIFT_BAND_HZ = (0.02, 0.2)

#: Sinusoids per axis in the drift.
DRIFT_COMPONENTS = 3

#: Longest fade-in/fade-out of the drift at the start and end of the moving part, s.
DRIFT_RAMP_S = 2.0

#: Points of the grid on which the drift's window-weighted mean is removed.
_DRIFT_MEAN_POINTS = 4001

#: Cut-off of the random forcing's low-pass filter (2nd-order Butterworth) relative to ``w_n``.
FORCING_CUTOFF_RATIO = 2.0

#: Duration of an impact pulse in natural periods of the excited axis.
IMPACT_PULSE_PERIODS = 0.3

#: No impact starts within this time before the end of the moving part, s.
IMPACT_SETTLE_S = 1.0

#: Range of an impact's size relative to the model's peak.
IMPACT_SIZE_RANGE = (0.25, 1.0)


def internal_factor(sampling_rate_hz: float) -> int:
    """Internal grid points per sample interval: the smallest ``m`` with ``m f_s >= 1000`` Hz."""
    return max(1, math.ceil(INTERNAL_RATE_HZ / sampling_rate_hz - 1e-9))


def oscillator_filter(
    frequency_hz: float, damping_ratio: float, step_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact first-order-hold discretisation of ``q'' + 2 zeta w q' + w^2 q = u`` as IIR filters.

    Parameters
    ----------
    frequency_hz : float
        Natural frequency ``w / 2 pi``, Hz.
    damping_ratio : float
        ``zeta``.
    step_s : float
        Grid step ``h``, s.

    Returns
    -------
    b_position, b_velocity, a : ndarray
        ``lfilter(b_position, a, u)`` gives ``q`` (unit of ``u`` times s^2) and
        ``lfilter(b_velocity, a, u)`` gives ``q'`` on the grid, starting from rest.
    """
    w = 2.0 * np.pi * frequency_hz
    aug = np.zeros((4, 4))
    aug[:2, :2] = [[0.0, 1.0], [-w * w, -2.0 * damping_ratio * w]]
    aug[1, 2] = 1.0  # u enters the velocity equation
    aug[2, 3] = 1.0  # u' is constant over a step
    block = linalg.expm(aug * step_s)
    phi, gamma0, gamma1 = block[:2, :2], block[:2, 2], block[:2, 3]
    feed = gamma1 / step_s  # x_{k+1} = phi x_k + (gamma0 - feed) u_k + feed u_{k+1}
    g = phi @ feed + gamma0 - feed  # state xi_k = x_k - feed u_k
    trace, det = np.trace(phi), np.linalg.det(phi)
    adj = np.array([[-phi[1, 1], phi[0, 1]], [phi[1, 0], -phi[0, 0]]])
    a = np.array([1.0, -trace, det])
    out = []
    for c in (np.array([1.0, 0.0]), np.array([0.0, 1.0])):
        d = c @ feed
        out.append(np.array([d, c @ g - d * trace, c @ adj @ g + d * det]))
    return out[0], out[1], a


@dataclasses.dataclass(frozen=True, eq=False)
class Impacts:
    """Impacts on one mount during a trial.

    Attributes
    ----------
    times_s : ndarray, shape (K,)
        Start times of the impact pulses, s.
    sizes : ndarray, shape (K, 3)
        Signed size per axis relative to the model's peak (magnitude in [0.25, 1], random sign).
    """

    times_s: np.ndarray
    sizes: np.ndarray


def draw_impacts(rng: np.random.Generator, rate_hz: float, start_s: float, stop_s: float) -> Impacts:
    """Poisson impacts at ``rate_hz`` in ``[start_s, stop_s - min(1 s, (stop_s - start_s) / 4)]``."""
    stop = stop_s - min(IMPACT_SETTLE_S, 0.25 * (stop_s - start_s))
    span = max(0.0, stop - start_s)
    count = int(rng.poisson(rate_hz * span)) if rate_hz > 0.0 and span > 0.0 else 0
    times = np.sort(rng.uniform(start_s, stop, count))
    magnitude = rng.uniform(*IMPACT_SIZE_RANGE, count)
    signs = rng.choice((-1.0, 1.0), size=(count, 3))
    return Impacts(times_s=times, sizes=magnitude[:, None] * signs)


@dataclasses.dataclass(frozen=True, eq=False)
class Deflection:
    """A mode's deflection at the sample times (rad for rotation angles, m for displacements).

    Attributes
    ----------
    value, rate, acceleration : ndarray, shape (N, 3)
        ``q``, ``q'`` (per s) and ``q''`` (per s^2) per segment axis.
    """

    value: np.ndarray
    rate: np.ndarray
    acceleration: np.ndarray


def _scales(model: WobbleModel | TranslationModel) -> tuple[float, float, float, np.ndarray]:
    """(motion RMS, impact peak, drift RMS, flexion per rad) in SI units (rad or m)."""
    if isinstance(model, WobbleModel):
        k = np.pi / 180.0
        return (
            model.motion_rms_deg * k,
            model.impact_peak_deg * k,
            model.drift_rms_deg * k,
            np.array(model.flexion_deg_per_rad) * k,
        )
    k = 1e-3
    return (
        model.motion_rms_mm * k,
        model.impact_peak_mm * k,
        model.drift_rms_mm * k,
        np.array(model.flexion_mm_per_rad) * k,
    )


def _random_forcing(
    rng: np.random.Generator,
    rms: np.ndarray,
    model: WobbleModel | TranslationModel,
    step_s: float,
    n_grid: int,
) -> np.ndarray:
    """Low-passed white noise per axis, scaled so that the oscillator's stationary response RMS is ``rms``.

    White noise on the grid goes through a 2nd-order Butterworth low-pass at
    ``FORCING_CUTOFF_RATIO`` times the natural frequency; the scale follows from the sum of squares
    of the impulse response of the discrete filter chain (the exact stationary variance per unit
    input variance).
    """
    from scipy import signal

    noise = rng.standard_normal((n_grid, 3))
    out = np.zeros((n_grid, 3))
    for axis in range(3):
        if rms[axis] == 0.0:
            continue
        freq = model.frequency_hz[axis]
        cutoff = min(FORCING_CUTOFF_RATIO * freq, 0.4 / step_s)
        b_lp, a_lp = signal.butter(2, cutoff, fs=1.0 / step_s)
        b, _, a = oscillator_filter(freq, model.damping_ratio, step_s)
        # 8 amplitude time constants 1 / (zeta w_n): the neglected tail of the variance is e^-16
        impulse = np.zeros(int(8.0 / (model.damping_ratio * 2.0 * np.pi * freq * step_s)) + 64)
        impulse[0] = 1.0
        response = signal.lfilter(b, a, signal.lfilter(b_lp, a_lp, impulse))
        scale = rms[axis] / math.sqrt(float(np.sum(response**2)))
        out[:, axis] = scale * signal.lfilter(b_lp, a_lp, noise[:, axis])
    return out


def _pulse(frequency_hz: float, step_s: float) -> np.ndarray:
    duration = IMPACT_PULSE_PERIODS / frequency_hz
    count = max(2, int(round(duration / step_s)))
    s = np.arange(count + 1) / count
    return 0.5 * (1.0 - np.cos(2.0 * np.pi * s))


def _impact_forcing(
    impacts: Impacts, peak: np.ndarray, model: WobbleModel | TranslationModel, step_s: float, n_grid: int
) -> np.ndarray:
    """Pulses on the grid, scaled so that each alone gives a response peak of ``size * peak``."""
    from scipy import signal

    forcing = np.zeros((n_grid, 3))
    if impacts.times_s.size == 0:
        return forcing
    for axis in range(3):
        if peak[axis] == 0.0:
            continue
        freq = model.frequency_hz[axis]
        pulse = _pulse(freq, step_s)
        b, _, a = oscillator_filter(freq, model.damping_ratio, step_s)
        probe = np.zeros(pulse.size + int(4.0 / (freq * step_s)))
        probe[: pulse.size] = pulse
        unit_peak = float(np.max(np.abs(signal.lfilter(b, a, probe))))
        for start, size in zip(impacts.times_s, impacts.sizes[:, axis], strict=True):
            j0 = int(round(start / step_s))
            j1 = min(n_grid, j0 + pulse.size)
            forcing[j0:j1, axis] += size * peak[axis] / unit_peak * pulse[: j1 - j0]
    return forcing


def _drift(
    rng: np.random.Generator, rms: np.ndarray, start_s: float, stop_s: float, time_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    out = [np.zeros((time_s.size, 3)) for _ in range(3)]
    if not np.any(rms > 0.0) or stop_s <= start_s:
        return out[0], out[1], out[2]
    window = Window(start_s, stop_s, min(DRIFT_RAMP_S, 0.25 * (stop_s - start_s)))
    for axis in range(3):
        freqs = rng.uniform(*DRIFT_BAND_HZ, DRIFT_COMPONENTS)
        phases = rng.uniform(0.0, 2.0 * np.pi, DRIFT_COMPONENTS)
        amplitude = rms[axis] * math.sqrt(2.0 / DRIFT_COMPONENTS)
        sines = SinusoidSum((amplitude,) * DRIFT_COMPONENTS, tuple(freqs), tuple(phases), start_s)
        # Zero mean over the moving part (window-weighted): the drift wanders about the nominal mount.
        dense = np.linspace(start_s, stop_s, _DRIFT_MEAN_POINTS)
        weight = window(dense)
        offset = float(np.sum(weight * sines(dense)) / np.sum(weight))
        for k, values in enumerate(((sines - offset) * window).evaluate(time_s)):
            out[k][:, axis] = values
    return out[0], out[1], out[2]


def mode_deflection(
    model: WobbleModel | TranslationModel,
    *,
    step_s: float,
    sample_index: np.ndarray,
    drive: np.ndarray,
    segment_rate: np.ndarray,
    joint_angle: tuple[np.ndarray, np.ndarray, np.ndarray],
    impacts: Impacts,
    moving_s: tuple[float, float],
    sample_time_s: np.ndarray,
    rng_noise: np.random.Generator,
    rng_drift: np.random.Generator,
) -> Deflection:
    """Deflection of one mode (rotation angles or displacement) at the sample times.

    Parameters
    ----------
    model : WobbleModel or TranslationModel
    step_s : float
        Internal grid step ``h``, s.
    sample_index : ndarray of int, shape (N,)
        Grid index of each sample.
    drive : ndarray, shape (G, 3)
        On the grid: the segment's angular acceleration (rad/s^2, rotation) or the nominal sensor
        point's acceleration (m/s^2, translation), segment coordinates.
    segment_rate : ndarray, shape (G,)
        ``|w_seg|`` on the grid, rad/s.
    joint_angle : (alpha, alpha', alpha'') at the samples, each (N,)
        Joint angle (rad) and derivatives, for the flexion coupling (relative to ``alpha[0]``).
    impacts : Impacts
    moving_s : (float, float)
        Start and end of the moving part, s (the drift lives there).
    sample_time_s : ndarray, shape (N,)
    rng_noise, rng_drift : numpy.random.Generator
        Streams for the random forcing and the drift.

    Returns
    -------
    Deflection
    """
    from scipy import signal

    motion_rms, impact_peak, drift_rms, flexion = _scales(model)
    weights = np.array(model.axis_weights)
    zeta = model.damping_ratio
    omega = 2.0 * np.pi * np.array(model.frequency_hz)
    n_grid = drive.shape[0]
    level = segment_rate / model.motion_reference_rad_s
    noise = _random_forcing(rng_noise, motion_rms * weights, model, step_s, n_grid)
    forcing = -model.inertial_gain * drive + level[:, None] * noise
    forcing += _impact_forcing(impacts, impact_peak * weights, model, step_s, n_grid)

    value = np.empty((sample_index.size, 3))
    rate = np.empty((sample_index.size, 3))
    for axis in range(3):
        b_pos, b_vel, a = oscillator_filter(model.frequency_hz[axis], zeta, step_s)
        value[:, axis] = signal.lfilter(b_pos, a, forcing[:, axis])[sample_index]
        rate[:, axis] = signal.lfilter(b_vel, a, forcing[:, axis])[sample_index]
    acceleration = forcing[sample_index] - 2.0 * zeta * omega * rate - omega**2 * value

    drift = _drift(rng_drift, drift_rms * weights, moving_s[0], moving_s[1], sample_time_s)
    alpha, alpha_dot, alpha_ddot = joint_angle
    flex = (
        np.outer(alpha - alpha[0], flexion),
        np.outer(alpha_dot, flexion),
        np.outer(alpha_ddot, flexion),
    )
    return Deflection(
        value=value + drift[0] + flex[0],
        rate=rate + drift[1] + flex[1],
        acceleration=acceleration + drift[2] + flex[2],
    )
