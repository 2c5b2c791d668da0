"""The critically damped reference filter ``wn^n / (s + wn)^n`` and its step response's factors.

The bandwidth formulas are in the docstring of :mod:`design.shaping`. Split from it; import from there.

python-control is imported where a filter is built, not with the package: importing it takes about
0.7 s (it imports matplotlib.pyplot), which every command line call would pay, ``hingeaxis solve``
and ``--help`` included.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.special import gammaincc, gammainccinv

from estimation.exceptions import OptionsError

if TYPE_CHECKING:
    import control

#: Default filter order: C^3 trajectories (continuous angular acceleration and jerk).
DEFAULT_ORDER = 4

#: Fraction of a step still missing when a move's time is up.
SETTLE_FRACTION = 0.01


def _check_order(order: int) -> int:
    if isinstance(order, bool) or not isinstance(order, int) or not 3 <= order <= 8:
        raise OptionsError(f"order must be an integer from 3 to 8 (C^2 trajectories); got {order!r}")
    return order


def _check_positive(name: str, value: float) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value <= 0
    ):
        raise OptionsError(f"{name} must be a positive finite number; got {value!r}")
    return float(value)


def reference_filter(natural_frequency_rad_s: float, order: int = DEFAULT_ORDER) -> control.StateSpace:
    """Critically damped low-pass ``wn^n / (s + wn)^n`` in chain-of-integrators form.

    Parameters
    ----------
    natural_frequency_rad_s : float
        ``wn`` in rad/s (all ``n`` poles at ``-wn``).
    order : int, default 4
        ``n``, from 3 to 8.

    Returns
    -------
    control.StateSpace
        One input (the reference), ``n`` outputs equal to the states ``[y, y', ..., y^(n-1)]``;
        DC gain 1.
    """
    wn = _check_positive("natural_frequency_rad_s", natural_frequency_rad_s)
    n = _check_order(order)
    a = np.zeros((n, n))
    a[:-1, 1:] = np.eye(n - 1)
    a[-1, :] = [-math.comb(n, k) * wn ** (n - k) for k in range(n)]
    b = np.zeros((n, 1))
    b[-1, 0] = wn**n
    import control

    return control.ss(a, b, np.eye(n), np.zeros((n, 1)))


def reference_transfer_function(
    natural_frequency_rad_s: float, order: int = DEFAULT_ORDER
) -> control.TransferFunction:
    """The same filter as a transfer function ``wn^n / (s + wn)^n`` (input to position)."""
    wn = _check_positive("natural_frequency_rad_s", natural_frequency_rad_s)
    n = _check_order(order)
    import control

    return control.tf([wn**n], np.poly(np.full(n, -wn)))


def step_peak_factors(order: int = DEFAULT_ORDER) -> tuple[float, float]:
    """Peaks of the normalised rate and acceleration of the filter's unit step response.

    Parameters
    ----------
    order : int, default 4

    Returns
    -------
    rate_factor, acceleration_factor : float
        ``c1 = max |y'| / (A wn)`` at ``tau = n - 1`` and ``c2 = max |y''| / (A wn^2)`` at
        ``tau = n - 1 - sqrt(n - 1)``.
    """
    n = _check_order(order)
    fact = math.factorial(n - 1)
    tau1 = n - 1.0
    c1 = tau1 ** (n - 1) * math.exp(-tau1) / fact
    tau2 = n - 1.0 - math.sqrt(n - 1.0)
    c2 = tau2 ** (n - 2) * math.exp(-tau2) * math.sqrt(n - 1.0) / fact
    return c1, c2


def settle_factor(order: int = DEFAULT_ORDER, fraction: float = SETTLE_FRACTION) -> float:
    """``tau = wn t`` after which a step lacks only ``fraction`` of its height (``Q(n, tau) = fraction``)."""
    n = _check_order(order)
    if not 0.0 < fraction < 1.0:
        raise OptionsError(f"fraction must lie in (0, 1); got {fraction!r}")
    return float(gammainccinv(n, fraction))


def bandwidth_for_limits(
    amplitude_rad: float,
    max_rate_rad_s: float,
    max_acc_m_s2: float,
    lever_arm_m: float,
    order: int = DEFAULT_ORDER,
) -> float:
    """Largest ``wn`` (rad/s) keeping one shaped step about a fixed axis within the limits.

    Parameters
    ----------
    amplitude_rad : float
        Step height ``A`` in rad (its sign does not matter).
    max_rate_rad_s : float
        Bound on the angular rate, rad/s.
    max_acc_m_s2 : float
        Bound on the linear acceleration at ``lever_arm_m``, m/s^2.
    lever_arm_m : float
        Distance of the sensor from the axis, m.
    order : int, default 4

    Returns
    -------
    float
        ``min(w_max / (c1 A), sqrt(a_max / (L A g(A))))``, see the module docstring; ``inf`` for
        ``A = 0``.
    """
    n = _check_order(order)
    amp = abs(float(amplitude_rad))
    if amp == 0.0:
        return math.inf
    c1, _ = step_peak_factors(n)
    tau = np.linspace(0.0, 4.0 * n, 4001)
    fact = math.factorial(n - 1)
    f1 = tau ** (n - 1) * np.exp(-tau) / fact
    f2 = tau ** (n - 2) * (n - 1.0 - tau) * np.exp(-tau) / fact
    g = float(np.max(np.sqrt(f2**2 + amp**2 * f1**4)))
    wn_rate = _check_positive("max_rate_rad_s", max_rate_rad_s) / (c1 * amp)
    wn_acc = math.sqrt(
        _check_positive("max_acc_m_s2", max_acc_m_s2)
        / (_check_positive("lever_arm_m", lever_arm_m) * amp * g)
    )
    return min(wn_rate, wn_acc)


def missing_fraction(tau: float, order: int = DEFAULT_ORDER) -> float:
    """Fraction of a step not yet reached at ``tau = wn t``: ``Q(n, tau)``."""
    return float(gammaincc(_check_order(order), tau))
