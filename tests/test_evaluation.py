"""Monte Carlo evaluation of protocols (design/evaluation.py): determinism, fields, progress, errors.

Protocols are short (about 8 s) and trial counts small, so the file runs in a few seconds (the worker
pool test starts two spawned processes).
"""

from __future__ import annotations

import json
import logging
import math

import numpy as np
import pytest

from design.evaluation import (
    LEVER_ARM_RANGE,
    TARGET_FRACTION,
    Evaluation,
    _p95,
    default_sensor,
    draw_trial,
    evaluate,
)
from design.motions import make_motion
from design.primitives import AxisTilt, Rest, SimultaneousPlanar
from design.protocol import Protocol
from design.simulator import SensorModel
from estimation import NoiseModel, OptionsError


@pytest.fixture(scope="module")
def short_protocol() -> Protocol:
    """The shape the designer proposes for 1 deg: planar swings, a tilt, a rest (7.6 s)."""
    return Protocol.fitted(
        (SimultaneousPlanar(amplitude_deg=30.0, repetitions=2), AxisTilt(45.0), Rest(2.0)),
        allow_shrink=True,
        name="short",
    )


@pytest.fixture(scope="module")
def result(short_protocol: Protocol) -> Evaluation:
    return evaluate(short_protocol, n_trials=6, seed=3, target_deg=1.0, n_jobs=1)


def test_fields_shapes_and_target(result: Evaluation, short_protocol: Protocol) -> None:
    assert result.n_trials == 6 and result.seed == 3 and result.name == "short"
    assert result.duration_s == pytest.approx(short_protocol.duration_s)
    assert result.errors_deg.shape == (6, 2) and result.predicted_std_deg.shape == (6, 2)
    assert result.pairing_right.dtype == bool and result.pairing_right.all()
    assert set(result.verdicts) == {"unique"} and result.unique_fraction == 1.0
    assert np.all(result.errors_deg >= 0.0) and np.all(result.errors_deg <= 90.0)
    # the 95th percentile lies between the median and the largest error of each axis
    for axis in range(2):
        errors = result.errors_deg[:, axis]
        assert np.median(errors) <= result.error_p95_deg[axis] <= errors.max()
        rms = math.sqrt(float(np.mean(errors**2)))
        assert result.rms_error_deg[axis] == pytest.approx(rms)
    assert result.fraction_within_target == 1.0 and result.target_met is True
    assert np.all(result.rest_s >= 1.0)  # the trailing rest lets the estimator remove the bias


def test_summary_and_json(result: Evaluation) -> None:
    text = result.summary()
    for fragment in ("6 trials", "95th percentile", "RMS", "Cramer-Rao", "target 1 deg", "meets"):
        assert fragment in text, fragment
    data = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    assert data["target_met"] is True and data["target_fraction"] == TARGET_FRACTION
    assert len(data["trials"]["errors_deg"]) == 6 and len(data["trials"]["verdicts"]) == 6


def test_same_result_for_any_number_of_processes(short_protocol: Protocol, result: Evaluation) -> None:
    pooled = evaluate(short_protocol, n_trials=6, seed=3, target_deg=1.0, n_jobs=2)
    assert pooled.n_jobs == 2
    np.testing.assert_array_equal(pooled.errors_deg, result.errors_deg)
    np.testing.assert_array_equal(pooled.predicted_std_deg, result.predicted_std_deg)
    assert pooled.verdicts == result.verdicts
    np.testing.assert_array_equal(pooled.pairing_right, result.pairing_right)


def test_seeds_are_spawned_per_trial(short_protocol: Protocol, result: Evaluation) -> None:
    """Trial i depends only on SeedSequence(seed).spawn(n)[i]: a shorter run repeats the first trials."""
    first = evaluate(short_protocol, n_trials=2, seed=3, n_jobs=1)
    np.testing.assert_array_equal(first.errors_deg, result.errors_deg[:2])
    other = evaluate(short_protocol, n_trials=2, seed=4, n_jobs=1)
    assert not np.array_equal(other.errors_deg, first.errors_deg)


def test_draws_vary_lever_arms_within_the_range() -> None:
    children = np.random.SeedSequence(0).spawn(20)
    lengths = []
    for child in children:
        draw = draw_trial(child, 0.2, vary_lever_arm=True)
        lengths += [-draw.mounting1.lever_arm_m[0], draw.mounting2.lever_arm_m[0]]
    low, high = LEVER_ARM_RANGE
    assert 0.2 * low - 0.1 < min(lengths) and max(lengths) < 0.2 * high + 0.1
    assert np.std(lengths) > 0.02  # a spread beyond random_mounting's 0.02 m offsets
    fixed = draw_trial(children[0], 0.2, vary_lever_arm=False)
    assert abs(-fixed.mounting1.lever_arm_m[0] - 0.2) < 0.1


def test_progress_callback_and_info_logs(short_protocol: Protocol, caplog: pytest.LogCaptureFixture) -> None:
    calls: list[tuple[int, int]] = []
    with caplog.at_level(logging.INFO, logger="design.evaluation"):
        evaluate(short_protocol, n_trials=3, seed=0, n_jobs=1, progress=lambda d, t: calls.append((d, t)))
    assert calls == [(1, 3), (2, 3), (3, 3)]
    messages = [r.getMessage() for r in caplog.records if r.name == "design.evaluation"]
    assert any("3 of 3 trials (100 %" in m for m in messages)


def test_a_motion_can_be_evaluated() -> None:
    """The paper's motions are Motions, not protocols: they go through the same Monte Carlo."""
    motion = make_motion("horizontal_plane_sequential", duration_s=12.0, rest_s=2.0)
    out = evaluate(motion, n_trials=2, seed=0, n_jobs=1, target_deg=1.0)
    assert out.name == "horizontal_plane_sequential"
    assert out.duration_s == pytest.approx(16.0)
    assert out.target_met is True


def test_default_sensor_takes_the_noise_levels() -> None:
    sensor = default_sensor(NoiseModel(gyr_noise_rad_s=0.01, acc_noise_m_s2=0.05))
    mems = SensorModel.typical_mems()
    assert sensor.gyr_noise_rad_s == 0.01 and sensor.acc_noise_m_s2 == 0.05
    assert sensor.gyr_bias_std_rad_s == mems.gyr_bias_std_rad_s > 0.0


def test_failed_trials_count_as_infinitely_wrong() -> None:
    assert _p95(np.array([0.1] * 19 + [0.2])) == pytest.approx(np.percentile([0.1] * 19 + [0.2], 95))
    assert _p95(np.array([0.1] * 18 + [np.nan, np.nan])) == math.inf


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"n_trials": 0}, "n_trials"),
        ({"n_trials": 2.5}, "n_trials"),
        ({"seed": -1}, "seed"),
        ({"n_jobs": 0}, "n_jobs"),
        ({"target_deg": 0.0}, "target_deg"),
        ({"target_deg": math.nan}, "target_deg"),
        ({"sensor": "mems"}, "sensor"),
        ({"noise": 0.01}, "noise"),
        ({"progress": 3}, "progress"),
    ],
)
def test_invalid_arguments_name_the_argument(short_protocol: Protocol, kwargs: dict, fragment: str) -> None:
    with pytest.raises(OptionsError, match=fragment):
        evaluate(short_protocol, **kwargs)


def test_protocol_must_be_a_protocol_or_motion() -> None:
    with pytest.raises(OptionsError, match="Protocol or a Motion"):
        evaluate("protocol.json")  # type: ignore[arg-type]


def test_unknown_keyword_raises(short_protocol: Protocol) -> None:
    with pytest.raises(TypeError):
        evaluate(short_protocol, n_trial=3)  # type: ignore[call-arg]
