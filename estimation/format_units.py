"""Units of the trial files and their conversion to SI (rad/s, m/s^2, s), chosen by the ``*_unit`` options.

Conversions happen only when asked for, by an option or by a unit in a CSV header
(:func:`_resolve_units`); an unknown unit raises :class:`~estimation.exceptions.TrialFormatError`
naming the option (or the column) and the accepted units.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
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
    return x / 1e3


def _us_to_s(x: np.ndarray) -> np.ndarray:
    return x / 1e6


def _ns_to_s(x: np.ndarray) -> np.ndarray:
    return x / 1e9


#: Time unit -> its length in s (the conversions divide by 1e3, 1e6 and 1e9, exact in float64).
_TIME_UNIT_S: Mapping[str, float] = MappingProxyType({"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9})

#: Time unit -> its name in messages.
_TIME_UNIT_NAMES = {"s": "seconds", "ms": "milliseconds", "us": "microseconds", "ns": "nanoseconds"}


#: Unit option -> accepted unit -> conversion to SI (rad/s, m/s^2, s). The first unit of each is SI.
_UNIT_CONVERSIONS: Mapping[str, Mapping[str, Callable[[np.ndarray], np.ndarray]]] = MappingProxyType(
    {
        "gyr_unit": MappingProxyType({"rad/s": _identity, "deg/s": np.deg2rad}),
        "acc_unit": MappingProxyType({"m/s^2": _identity, "g": _g_to_m_s2, "mg": _mg_to_m_s2}),
        "time_unit": MappingProxyType({"s": _identity, "ms": _ms_to_s, "us": _us_to_s, "ns": _ns_to_s}),
    }
)


#: Unit option -> the units it accepts, SI first (for command-line choices).
UNIT_CHOICES: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {option: tuple(table) for option, table in _UNIT_CONVERSIONS.items()}
)


#: Other spellings of a unit accepted in a CSV header (``acc1_x [m/s²]``), and the unit they mean.
_HEADER_UNIT_SPELLINGS: Mapping[str, str] = MappingProxyType(
    {"m/s²": "m/s^2", "m/s2": "m/s^2", "°/s": "deg/s", "\u00b5s": "us", "\u03bcs": "us"}
)

#: What the messages call the columns of each unit option.
_KIND_NAMES = {"gyr_unit": "gyroscope (gyr*)", "acc_unit": "accelerometer (acc*)", "time_unit": "time (t)"}


def _converters(
    gyr_unit: str | None, acc_unit: str | None, time_unit: str | None
) -> tuple[Callable[[np.ndarray], np.ndarray], ...]:
    """Return the (gyr, acc, time) conversions to SI; None is the SI unit; raise on an unknown unit."""
    chosen = {"gyr_unit": gyr_unit, "acc_unit": acc_unit, "time_unit": time_unit}
    out = []
    for option, unit in chosen.items():
        table = _UNIT_CONVERSIONS[option]
        if unit is None:
            unit = next(iter(table))
        if not isinstance(unit, str) or unit not in table:
            valid = ", ".join(repr(u) for u in table)
            raise TrialFormatError(f"{option} must be one of {valid}; got {unit!r}")
        out.append(table[unit])
    return tuple(out)


def _time_unit_guess(
    step_s: float, time_unit: str, low_hz: float, high_hz: float
) -> tuple[str, float] | None:
    """Return the other time unit that puts the sampling rate in [low_hz, high_hz], and that rate.

    ``step_s`` is the median step read in ``time_unit``. Of several units that fit, the one whose
    rate is nearest 100 Hz (on a log scale; IMUs sample at about 10 Hz to 2 kHz) wins; None when no
    unit fits.
    """
    raw_step = step_s / _TIME_UNIT_S[time_unit]
    fits = []
    for unit, seconds in _TIME_UNIT_S.items():
        rate = 1.0 / (raw_step * seconds)
        if unit != time_unit and low_hz <= rate <= high_hz:
            fits.append((abs(np.log10(rate / 100.0)), unit, rate))
    if not fits:
        return None
    _, unit, rate = min(fits)
    return unit, rate


def _unit_option(column: str) -> str:
    """Return the unit option of a CSV column: ``"t"`` -> ``"time_unit"``, ``"gyr1_x"`` -> ``"gyr_unit"``."""
    return "time_unit" if column == "t" else f"{column[:3]}_unit"


def _resolve_units(
    source: str,
    given: Mapping[str, str | None],
    header_units: Mapping[str, str],
    labels: Mapping[str, str],
    columns: Sequence[str],
) -> dict[str, str | None]:
    """Combine the unit options with the units a CSV header names; return the unit of each option.

    Parameters
    ----------
    source : str
        The file and header line, for the messages (``"trial.csv, line 1"``).
    given : mapping of str to str or None
        ``gyr_unit``, ``acc_unit`` and ``time_unit`` as passed (None: not given).
    header_units : mapping of str to str
        Hingeaxis column name -> the unit written in its header field, for the fields with one.
    labels : mapping of str to str
        Hingeaxis column name -> how the messages name it (the header field and our name).
    columns : sequence of str
        The hingeaxis names of the columns read.

    Returns
    -------
    dict of str to str or None
        Each option's unit: the one given, else the header's, else None (the SI unit).

    Raises
    ------
    TrialFormatError
        A header unit that the option does not support; two units for the columns of one option;
        a header unit that disagrees with the option given; or, without the option, a header that
        gives a unit for some of an option's columns but not for others.
    """
    resolved: dict[str, str | None] = {}
    for option, table in _UNIT_CONVERSIONS.items():
        found: dict[str, list[str]] = {}  # unit -> columns
        for column in columns:
            if _unit_option(column) != option or column not in header_units:
                continue
            written = header_units[column]
            unit = _HEADER_UNIT_SPELLINGS.get(written, written)
            if unit not in table:
                spellings = [f"{s!r} for {u!r}" for s, u in _HEADER_UNIT_SPELLINGS.items() if u in table]
                also = f" (or {', '.join(spellings)})" if spellings else ""
                raise TrialFormatError(
                    f"{source}, column {labels[column]}: the unit {written!r} is not supported for "
                    f"{_KIND_NAMES[option]} columns; write one of {', '.join(map(repr, table))}{also} "
                    "in the header"
                )
            found.setdefault(unit, []).append(column)
        unit = given[option]
        if len(found) > 1:
            (u1, c1), (u2, c2) = list(found.items())[:2]
            raise TrialFormatError(
                f"{source}: the header gives the {_KIND_NAMES[option]} columns different units: "
                f"column {labels[c1[0]]} is in {u1}, column {labels[c2[0]]} in {u2}; one {option} "
                "applies to all of them, so convert the file to one unit"
            )
        if found:
            header_unit, carriers = next(iter(found.items()))
            if unit is not None and unit != header_unit:
                raise TrialFormatError(
                    f"{source}, column {labels[carriers[0]]}: the header gives the unit "
                    f"{header_units[carriers[0]]!r} but {option}={unit!r} was passed; pass "
                    f"{option}={header_unit!r} or omit {option} to use the header's unit (or correct "
                    "the header if it is wrong)"
                )
            bare = [c for c in columns if _unit_option(c) == option and c not in header_units]
            if unit is None and bare:
                raise TrialFormatError(
                    f"{source}: the header gives column {labels[carriers[0]]} the unit {header_unit} "
                    f"but no unit to column(s) {', '.join(labels[c] for c in bare)}; give every "
                    f"{_KIND_NAMES[option]} column its unit, or pass {option} to set the unit of all"
                )
            unit = header_unit
        resolved[option] = unit
    return resolved
