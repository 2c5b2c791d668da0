"""Words of the plain-language instructions: durations, angles and counts rounded for a person.

Shared by the primitives' :meth:`~design.primitives.Primitive.instruction` and the protocol's
instructions (:mod:`design.protocol`).
"""

from __future__ import annotations

import re

from design.primitive_params import JointNames

#: A name that ends in a number (the default "segment 1", "segment 2") is a label and takes no article.
_NUMBERED_NAME = re.compile(r"\s\d+$")


def _the(name: str) -> str:
    """A segment's name with its article: ``"the thigh"``, but ``"segment 1"`` (a numbered label)."""
    return name if _NUMBERED_NAME.search(name) else f"the {name}"


def _seconds(value: float) -> str:
    """Duration rounded for a person: to 0.5 s below 3 s, to 1 s below 60 s, else to 5 s."""
    step = 0.5 if value < 3.0 else 1.0 if value < 60.0 else 5.0
    rounded = max(step, round(value / step) * step)
    return f"{rounded:g} s"


def _degrees(value: float) -> str:
    """An angle rounded to 5 degrees (at least 5 when non-zero)."""
    rounded = round(abs(value) / 5.0) * 5.0
    if abs(value) > 0.0:
        rounded = max(rounded, 5.0)
    return f"{rounded:g}°"


def _times(count: int) -> str:
    return "once" if count == 1 else "twice" if count == 2 else f"{count} times"


def _axis_words(inclination_deg: float) -> str:
    if abs(inclination_deg) >= 87.5:
        return "points straight up (vertical)"
    if abs(inclination_deg) <= 2.5:
        return "is horizontal"
    side = "" if inclination_deg > 0 else " the other way"
    return f"is tilted about {_degrees(inclination_deg)} from horizontal{side}"


def _axis_short(inclination_deg: float) -> str:
    if abs(inclination_deg) >= 87.5:
        return "vertical"
    if abs(inclination_deg) <= 2.5:
        return "horizontal"
    return f"about {_degrees(inclination_deg)} from horizontal"


def _axis_name(names: JointNames) -> str:
    return f"the {names.joint}'s turning axis (the line the {names.joint} bends about)"
