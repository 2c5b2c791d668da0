"""JSON-ready conversion of result objects."""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from estimation import NoiseModel
from estimation.serialization import fields_as_dict, json_value


@dataclasses.dataclass(frozen=True)
class _Example:
    axis: np.ndarray
    pair: tuple
    noise: NoiseModel
    count: np.int64
    label: str | None


def test_fields_become_plain_json_types_and_round_trip():
    example = _Example(
        axis=np.array([1.0, 0.0, 0.0]),
        pair=(np.array([0.5, 0.5]), 3.0),
        noise=NoiseModel(),
        count=np.int64(7),
        label=None,
    )
    out = fields_as_dict(example)
    assert out == {
        "axis": [1.0, 0.0, 0.0],
        "pair": [[0.5, 0.5], 3.0],
        "noise": dataclasses.asdict(NoiseModel()),
        "count": 7,
        "label": None,
    }
    assert type(out["count"]) is int
    assert json.loads(json.dumps(out)) == out


def test_integer_and_boolean_arrays():
    assert json_value(np.array([[1, 2], [3, 4]])) == [[1.0, 2.0], [3.0, 4.0]]
    assert json_value(np.array([True, False])) == [True, False]
