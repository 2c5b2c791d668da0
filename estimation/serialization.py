"""JSON-ready values of result objects: arrays and tuples become lists, option dataclasses dicts."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np


def json_value(value: Any) -> Any:
    """``value`` as plain JSON types.

    Arrays and tuples become (nested) lists of Python numbers, dataclasses (noise models, options) dicts
    of their fields, NumPy scalars Python numbers; other values stay as they are.
    """
    if isinstance(value, np.ndarray):
        return value.astype(np.float64).tolist() if value.dtype.kind in "fiu" else value.tolist()
    if isinstance(value, (tuple, list)):
        return [json_value(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return fields_as_dict(value)
    return value


def fields_as_dict(obj: Any) -> dict[str, Any]:
    """Every field of the dataclass instance ``obj`` as :func:`json_value`."""
    return {field.name: json_value(getattr(obj, field.name)) for field in dataclasses.fields(obj)}
