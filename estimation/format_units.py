"""Units of the trial files and their conversion to SI (rad/s, m/s^2, s), chosen by the ``*_unit`` options.

Conversions happen only when asked for; an unknown unit raises
:class:`~estimation.exceptions.TrialFormatError` naming the option and the accepted units.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

import numpy as np

from estimation.exceptions import TrialFormatError
from estimation.trial import GRAVITY_M_S2


def _identity(x: np.ndarray) -> np.ndarray:
    return x


def _g_to_m_s2(x: np.ndarray) -> np.ndarray:
    return x * GRAVITY_M_S2


def _mg_to_m_s2(x: np.ndarray) -> np.ndarray:
    return x * (GRAVITY_M_S2 / 1000.0)


def _ms_to_s(x: np.ndarray) -> np.ndarray:
    return x / 1000.0


#: Unit option -> accepted unit -> conversion to SI (rad/s, m/s^2, s). The first unit of each is SI.
_UNIT_CONVERSIONS: Mapping[str, Mapping[str, Callable[[np.ndarray], np.ndarray]]] = MappingProxyType(
    {
        "gyr_unit": MappingProxyType({"rad/s": _identity, "deg/s": np.deg2rad}),
        "acc_unit": MappingProxyType({"m/s^2": _identity, "g": _g_to_m_s2, "mg": _mg_to_m_s2}),
        "time_unit": MappingProxyType({"s": _identity, "ms": _ms_to_s}),
    }
)


def _converters(
    gyr_unit: str, acc_unit: str, time_unit: str
) -> tuple[Callable[[np.ndarray], np.ndarray], ...]:
    """Return the (gyr, acc, time) conversions to SI; raise on an unknown unit."""
    chosen = {"gyr_unit": gyr_unit, "acc_unit": acc_unit, "time_unit": time_unit}
    out = []
    for option, unit in chosen.items():
        table = _UNIT_CONVERSIONS[option]
        if not isinstance(unit, str) or unit not in table:
            valid = ", ".join(repr(u) for u in table)
            raise TrialFormatError(f"{option} must be one of {valid}; got {unit!r}")
        out.append(table[unit])
    return tuple(out)
