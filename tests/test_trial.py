"""Validation of the trial data model (estimation/trial.py): every bad input has a test."""

from __future__ import annotations

import copy
import dataclasses
import pickle
import re
import warnings

import numpy as np
import pytest

from estimation.exceptions import HingeAxisError, TrialError, UnitError
from estimation.trial import (
    GRAVITY_M_S2,
    MAX_PLAUSIBLE_RATE_RAD_S,
    MAX_SAMPLING_RATE_HZ,
    MIN_SAMPLES,
    MIN_SAMPLING_RATE_HZ,
    PLAUSIBLE_ACC_NORM_M_S2,
    SIGNAL_NAMES,
    Trial,
    check_signal_units,
)

RATE_HZ = 100.0


def make_signals(n: int = 100, seed: int = 0) -> dict[str, np.ndarray]:
    """Smooth synthetic signals: specific force of norm ~9.81 m/s^2, rates of a few rad/s."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE_HZ
    out = {}
    for k in (1, 2):
        phase = rng.uniform(0.0, 2.0 * np.pi, 3)
        tilt = 0.3 * np.sin(2.0 * np.pi * 0.5 * t + phase[0])
        out[f"acc{k}"] = GRAVITY_M_S2 * np.column_stack(
            [np.sin(tilt), 0.1 * np.sin(tilt + phase[1]), np.cos(tilt)]
        ) + 0.01 * rng.standard_normal((n, 3))
        out[f"gyr{k}"] = 2.0 * np.sin(2.0 * np.pi * 0.7 * t[:, None] + phase) + 0.01 * rng.standard_normal(
            (n, 3)
        )
    return out


def make_trial(n: int = 100, **overrides) -> Trial:
    fields = {**make_signals(n), "sampling_rate_hz": RATE_HZ}
    fields.update(overrides)
    return Trial(**fields)


# ------------------------------------------------------------------------------------------------
# Valid input
# ------------------------------------------------------------------------------------------------


def test_valid_trial_basic_properties():
    trial = make_trial(150, metadata={"subject": "S01"})
    assert trial.n_samples == 150
    assert trial.sampling_rate_hz == RATE_HZ
    assert isinstance(trial.sampling_rate_hz, float)
    np.testing.assert_array_equal(trial.time_s, np.arange(150) / RATE_HZ)
    assert trial.duration_s == pytest.approx(149 / RATE_HZ)
    assert trial.metadata["subject"] == "S01"
    for name in SIGNAL_NAMES:
        array = getattr(trial, name)
        assert array.dtype == np.float64
        assert array.shape == (150, 3)
    assert repr(trial) == "Trial(n_samples=150, sampling_rate_hz=100, duration_s=1.490)"


def test_lists_and_integer_arrays_become_float64():
    signals = make_signals(30)
    trial = Trial(
        acc1=signals["acc1"].tolist(),
        gyr1=np.zeros((30, 3), dtype=np.int32),
        acc2=signals["acc2"],
        gyr2=signals["gyr2"],
        sampling_rate_hz=50,
        time_s=list(np.arange(30) / 50.0),
    )
    assert trial.acc1.dtype == trial.gyr1.dtype == trial.time_s.dtype == np.float64
    assert trial.sampling_rate_hz == 50.0
    np.testing.assert_array_equal(trial.acc1, signals["acc1"])


def test_exactly_min_samples_is_accepted():
    assert make_trial(MIN_SAMPLES).n_samples == MIN_SAMPLES


@pytest.mark.parametrize("rate", [MIN_SAMPLING_RATE_HZ, MAX_SAMPLING_RATE_HZ])
def test_sampling_rate_limits_are_inclusive(rate):
    trial = make_trial(30, sampling_rate_hz=rate)
    assert trial.sampling_rate_hz == rate
    np.testing.assert_array_equal(trial.time_s, np.arange(30) / rate)


def test_explicit_time_stamps_with_offset_and_jitter_are_kept():
    rng = np.random.default_rng(1)
    time_s = 1000.0 + np.arange(100) / RATE_HZ + rng.uniform(-1e-4, 1e-4, 100)
    trial = make_trial(100, time_s=time_s)
    np.testing.assert_array_equal(trial.time_s, time_s)
    assert trial.duration_s == pytest.approx(time_s[-1] - time_s[0])


# ------------------------------------------------------------------------------------------------
# Shapes, lengths, non-finite values
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SIGNAL_NAMES)
def test_transposed_input_is_rejected_with_a_hint(name):
    signals = make_signals(50)
    signals[name] = signals[name].T
    with pytest.raises(TrialError, match=re.escape(f"{name} must have shape (N, 3); got (3, 50)")) as info:
        Trial(**signals, sampling_rate_hz=RATE_HZ)
    assert "looks transposed" in str(info.value)
    assert "array.T" in str(info.value)


@pytest.mark.parametrize("shape", [(50,), (50, 4), (50, 2), (50, 3, 1), (1, 50, 3), (), (50, 1)], ids=str)
def test_wrong_shape_is_rejected_and_named(shape):
    signals = make_signals(50)
    signals["gyr2"] = np.zeros(shape)
    with pytest.raises(TrialError, match=re.escape(f"gyr2 must have shape (N, 3); got {shape}")) as info:
        Trial(**signals, sampling_rate_hz=RATE_HZ)
    assert "transposed" not in str(info.value)


@pytest.mark.parametrize("bad", ["abc", [[1.0, "x", 2.0]] * 30, {"a": 1}, None])
def test_non_numeric_signal_is_rejected(bad):
    signals = make_signals(30)
    signals["acc2"] = bad
    with pytest.raises(TrialError, match="acc2"):
        Trial(**signals, sampling_rate_hz=RATE_HZ)


def test_unequal_lengths_list_every_signal():
    signals = make_signals(60)
    signals["gyr1"] = signals["gyr1"][:55]
    message = "same number of samples; got acc1: 60, gyr1: 55, acc2: 60, gyr2: 60"
    with pytest.raises(TrialError, match=re.escape(message)):
        Trial(**signals, sampling_rate_hz=RATE_HZ)


@pytest.mark.parametrize("name", SIGNAL_NAMES)
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_rows_are_named(name, value):
    signals = make_signals(40)
    signals[name][3, 1] = value
    signals[name][7, 0] = value
    with pytest.raises(TrialError, match=re.escape(f"{name} holds NaN or inf in 2 row(s) (0-based): 3, 7")):
        Trial(**signals, sampling_rate_hz=RATE_HZ)


def test_many_non_finite_rows_are_summarised():
    signals = make_signals(40)
    signals["acc1"][:12] = np.nan
    with pytest.raises(TrialError, match=re.escape("12 row(s) (0-based): 0, 1, 2, 3, 4, 5, 6, 7 and 4 more")):
        Trial(**signals, sampling_rate_hz=RATE_HZ)


@pytest.mark.parametrize("n", [0, 1, MIN_SAMPLES - 1])
def test_too_few_samples(n):
    with pytest.raises(TrialError, match=f"at least {MIN_SAMPLES} samples; got {n}"):
        make_trial(n)


# ------------------------------------------------------------------------------------------------
# Sampling rate and time stamps
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("rate", [0.0, -100.0, 0.5, 100_001.0, 1e9, np.nan, np.inf])
def test_implausible_sampling_rate(rate):
    with pytest.raises(TrialError, match=r"sampling_rate_hz must lie in \[1, 100000\] Hz; got"):
        make_trial(30, sampling_rate_hz=rate)


@pytest.mark.parametrize("rate", [None, "fast", [100.0], np.array([100.0, 200.0])])
def test_non_numeric_sampling_rate(rate):
    with pytest.raises(TrialError, match="sampling_rate_hz must be a number in Hz; got"):
        make_trial(30, sampling_rate_hz=rate)


@pytest.mark.parametrize("where", [0, 10, 28])
def test_repeated_time_stamp_is_rejected(where):
    time_s = np.arange(30) / RATE_HZ
    time_s[where + 1] = time_s[where]
    with pytest.raises(
        TrialError,
        match=re.escape(f"time_s must increase strictly; it does not after row(s) {where}"),
    ):
        make_trial(30, time_s=time_s)


def test_decreasing_time_stamps_are_rejected():
    time_s = np.arange(30)[::-1] / RATE_HZ
    with pytest.raises(TrialError, match="time_s must increase strictly"):
        make_trial(30, time_s=time_s)


def test_time_stamps_in_ms_are_rejected_with_a_hint():
    time_ms = np.arange(30) * 10.0  # 100 Hz in ms
    with pytest.raises(
        TrialError, match="median step of 10 s but sampling_rate_hz=100 implies 0.01 s"
    ) as info:
        make_trial(30, time_s=time_ms)
    assert "time_unit='ms'" in str(info.value)


def test_time_stamps_disagreeing_with_rate_are_rejected():
    with pytest.raises(TrialError, match="sampling_rate_hz=200 implies 0.005 s"):
        make_trial(30, sampling_rate_hz=200.0, time_s=np.arange(30) / RATE_HZ)


def test_time_stamps_within_one_percent_of_rate_are_accepted():
    trial = make_trial(30, sampling_rate_hz=100.9, time_s=np.arange(30) / RATE_HZ)
    assert trial.sampling_rate_hz == 100.9


@pytest.mark.parametrize("rate", [101.5, 98.5, 105.0, 109.0])
def test_time_stamps_more_than_one_percent_off_the_rate_are_rejected_naming_both_rates(rate):
    with pytest.raises(TrialError, match=f"sampling_rate_hz={rate:g} implies") as info:
        make_trial(30, sampling_rate_hz=rate, time_s=np.arange(30) / RATE_HZ)
    message = str(info.value)
    assert "the time stamps mean 100 Hz" in message
    assert "at most 1% is timing jitter" in message
    assert "time_unit='ms'" not in message  # these stamps are in s; only the rate is wrong


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_non_finite_time_stamp(value):
    time_s = np.arange(30) / RATE_HZ
    time_s[4] = value
    with pytest.raises(TrialError, match=re.escape("time_s holds NaN or inf at row(s) 4")):
        make_trial(30, time_s=time_s)


def test_time_stamps_of_wrong_length():
    with pytest.raises(
        TrialError, match=re.escape("time_s must have shape (30,) like the signals; got (29,)")
    ):
        make_trial(30, time_s=np.arange(29) / RATE_HZ)


def test_non_numeric_time_stamps():
    with pytest.raises(TrialError, match="time_s must be a numeric array"):
        make_trial(30, time_s=["a"] * 30)


# ------------------------------------------------------------------------------------------------
# Unit checks
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["gyr1", "gyr2"])
def test_gyro_in_deg_per_s_raises_unit_error(name):
    signals = make_signals(100)
    signals[name] = np.rad2deg(signals[name]) * 10.0  # peaks ~1100 deg/s
    with pytest.raises(UnitError, match=f"{name} looks like deg/s, not rad/s") as info:
        Trial(**signals, sampling_rate_hz=RATE_HZ)
    message = str(info.value)
    assert "gyr_unit='deg/s'" in message
    assert "check_units=False" in message
    assert isinstance(info.value, TrialError)
    assert isinstance(info.value, HingeAxisError)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("name", ["acc1", "acc2"])
def test_accelerometer_in_g_raises_unit_error(name):
    signals = make_signals(100)
    signals[name] = signals[name] / GRAVITY_M_S2
    with pytest.raises(UnitError, match=f"{name} looks like it is in units of g, not m/s\\^2") as info:
        Trial(**signals, sampling_rate_hz=RATE_HZ)
    assert "acc_unit='g'" in str(info.value)


def test_check_units_false_bypasses_the_unit_checks():
    signals = make_signals(100)
    signals["gyr1"] = np.rad2deg(signals["gyr1"]) * 10.0
    signals["acc2"] = signals["acc2"] / GRAVITY_M_S2
    trial = Trial(**signals, sampling_rate_hz=RATE_HZ, check_units=False)
    np.testing.assert_array_equal(trial.gyr1, signals["gyr1"])
    np.testing.assert_array_equal(trial.acc2, signals["acc2"])


def test_check_units_false_still_validates_structure():
    signals = make_signals(100)
    signals["acc1"][0, 0] = np.nan
    with pytest.raises(TrialError, match="acc1 holds NaN"):
        Trial(**signals, sampling_rate_hz=RATE_HZ, check_units=False)


def test_unit_thresholds_are_borderline_safe():
    n = 200
    signals = make_signals(n)
    # Rates just below the threshold (99th percentile) are accepted as rad/s.
    signals["gyr1"] = np.tile([0.0, 0.0, 0.99 * MAX_PLAUSIBLE_RATE_RAD_S], (n, 1))
    # Accelerometer norms just inside the plausible band are accepted as m/s^2.
    low, high = PLAUSIBLE_ACC_NORM_M_S2
    signals["acc1"] = np.tile([0.0, 0.0, 1.01 * low], (n, 1))
    signals["acc2"] = np.tile([0.0, 0.0, 0.99 * high], (n, 1))
    Trial(**signals, sampling_rate_hz=RATE_HZ)
    # Just outside it they are not, on either side.
    for name, norm in (("acc1", 0.99 * low), ("acc2", 1.01 * high)):
        changed = dict(signals)
        changed[name] = np.tile([0.0, 0.0, norm], (n, 1))
        with pytest.raises(UnitError, match=f"{name} has an implausible median norm of {norm:.4g} m/s\\^2"):
            Trial(**changed, sampling_rate_hz=RATE_HZ)


def _scaled_acc(name: str, factor: float) -> dict[str, np.ndarray]:
    signals = make_signals(200)
    signals[name] = signals[name] * factor
    return signals


@pytest.mark.parametrize("name", ["acc1", "acc2"])
def test_accelerometer_in_mg_raises_unit_error_with_the_fix(name):
    signals = _scaled_acc(name, 1000.0 / GRAVITY_M_S2)  # m/s^2 -> mg: median norm ~1000
    with pytest.raises(UnitError, match=f"{name} looks like it is in mg \\(milli-g\\), not m/s\\^2") as info:
        Trial(**signals, sampling_rate_hz=RATE_HZ)
    message = str(info.value)
    assert re.search(r"its median norm is 99\d\.\d|its median norm is 100\d\.\d", message), message
    assert "Load the file with acc_unit='mg'" in message
    assert "check_units=False" in message


@pytest.mark.parametrize("name", ["acc1", "acc2"])
def test_accelerometer_converted_from_g_twice_raises_unit_error(name):
    signals = _scaled_acc(name, GRAVITY_M_S2)  # m/s^2 data multiplied by 9.81 again: ~96 m/s^2
    with pytest.raises(UnitError, match=f"{name} looks converted from g to m/s\\^2 twice") as info:
        Trial(**signals, sampling_rate_hz=RATE_HZ)
    message = str(info.value)
    assert "must not be loaded with acc_unit='g'" in message
    assert re.search(r"median norm is 9\d\.\d m/s\^2", message), message


@pytest.mark.parametrize("name", ["acc1", "acc2"])
def test_accelerometer_reading_zero_raises_unit_error(name):
    signals = _scaled_acc(name, 0.0)
    with pytest.raises(UnitError, match=f"{name} is close to zero: its median norm is 0 m/s\\^2") as info:
        Trial(**signals, sampling_rate_hz=RATE_HZ)
    assert "is the sensor disconnected" in str(info.value)


@pytest.mark.parametrize("factor", [0.3, 3.5, 4.0, 35.0])
def test_accelerometer_in_an_unknown_scale_raises_unit_error(factor):
    signals = _scaled_acc("acc2", factor)  # ~2.9, ~34, ~39, ~343 m/s^2: none is a known unit
    with pytest.raises(UnitError, match=r"acc2 has an implausible median norm of") as info:
        Trial(**signals, sampling_rate_hz=RATE_HZ)
    assert "acc_unit must name the file's unit" in str(info.value)


def test_check_units_false_accepts_any_accelerometer_scale():
    signals = _scaled_acc("acc1", 1000.0 / GRAVITY_M_S2)
    trial = Trial(**signals, sampling_rate_hz=RATE_HZ, check_units=False)
    np.testing.assert_array_equal(trial.acc1, signals["acc1"])


def test_check_signal_units_directly():
    signals = make_signals(100)
    check_signal_units(signals["acc1"], signals["gyr1"], signals["acc2"], signals["gyr2"])
    with pytest.raises(UnitError, match="gyr2"):
        check_signal_units(signals["acc1"], signals["gyr1"], signals["acc2"], 100.0 * signals["gyr2"])


def test_nothing_is_converted():
    signals = make_signals(100)
    trial = Trial(**signals, sampling_rate_hz=RATE_HZ)
    for name in SIGNAL_NAMES:
        np.testing.assert_array_equal(getattr(trial, name), signals[name])


# ------------------------------------------------------------------------------------------------
# Immutability
# ------------------------------------------------------------------------------------------------


def test_arrays_are_read_only_copies():
    signals = make_signals(50)
    time_s = np.arange(50) / RATE_HZ
    trial = Trial(**signals, sampling_rate_hz=RATE_HZ, time_s=time_s)
    for name in (*SIGNAL_NAMES, "time_s"):
        array = getattr(trial, name)
        assert not array.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            array[0, ...] = 0.0
    original = trial.acc1.copy()
    signals["acc1"][:] = 0.0
    time_s[:] = 0.0
    np.testing.assert_array_equal(trial.acc1, original)
    np.testing.assert_array_equal(trial.time_s, np.arange(50) / RATE_HZ)
    assert not np.shares_memory(trial.acc1, signals["acc1"])


def test_default_time_stamps_are_read_only():
    with pytest.raises(ValueError, match="read-only"):
        make_trial(30).time_s[0] = 1.0


def test_fields_cannot_be_reassigned():
    trial = make_trial(30)
    with pytest.raises(dataclasses.FrozenInstanceError):
        trial.sampling_rate_hz = 50.0  # type: ignore[misc]


def test_metadata_is_a_read_only_copy():
    metadata = {"subject": "S01"}
    trial = make_trial(30, metadata=metadata)
    with pytest.raises(TypeError):
        trial.metadata["subject"] = "S02"  # type: ignore[index]
    metadata["subject"] = "S03"
    assert trial.metadata["subject"] == "S01"


# ------------------------------------------------------------------------------------------------
# segment, swapped, replace
# ------------------------------------------------------------------------------------------------


def test_segment_returns_the_slice():
    trial = make_trial(100, metadata={"joint": "knee"})
    part = trial.segment(10, 60)
    assert part.n_samples == 50
    for name in (*SIGNAL_NAMES, "time_s"):
        np.testing.assert_array_equal(getattr(part, name), getattr(trial, name)[10:60])
    assert part.sampling_rate_hz == trial.sampling_rate_hz
    assert part.time_s[0] == pytest.approx(0.1)
    assert dict(part.metadata) == {"joint": "knee"}


def test_segment_whole_range():
    trial = make_trial(40)
    np.testing.assert_array_equal(trial.segment(0, 40).gyr2, trial.gyr2)


@pytest.mark.parametrize("start, stop", [(-1, 10), (0, 101), (50, 50), (60, 50)])
def test_segment_rejects_bad_bounds(start, stop):
    trial = make_trial(100)
    message = f"segment needs 0 <= start < stop <= 100; got {start}, {stop}"
    with pytest.raises(TrialError, match=re.escape(message)):
        trial.segment(start, stop)


def test_segment_shorter_than_min_samples():
    with pytest.raises(TrialError, match=f"at least {MIN_SAMPLES} samples"):
        make_trial(100).segment(0, MIN_SAMPLES - 1)


def test_segment_and_swapped_do_not_recheck_units():
    signals = make_signals(100)
    signals["gyr1"] = np.rad2deg(signals["gyr1"]) * 10.0
    trial = Trial(**signals, sampling_rate_hz=RATE_HZ, check_units=False)
    assert trial.segment(0, 50).n_samples == 50
    assert trial.swapped().n_samples == 100


def test_swapped_exchanges_the_imus():
    trial = make_trial(50, metadata={"joint": "elbow"})
    swapped = trial.swapped()
    np.testing.assert_array_equal(swapped.acc1, trial.acc2)
    np.testing.assert_array_equal(swapped.gyr1, trial.gyr2)
    np.testing.assert_array_equal(swapped.acc2, trial.acc1)
    np.testing.assert_array_equal(swapped.gyr2, trial.gyr1)
    np.testing.assert_array_equal(swapped.time_s, trial.time_s)
    assert swapped.sampling_rate_hz == trial.sampling_rate_hz
    assert dict(swapped.metadata) == {"joint": "elbow"}
    twice = swapped.swapped()
    for name in SIGNAL_NAMES:
        np.testing.assert_array_equal(getattr(twice, name), getattr(trial, name))


def test_replace_changes_one_field_and_keeps_the_rest():
    trial = make_trial(50, metadata={"a": 1})
    new_gyr = np.zeros((50, 3))
    changed = trial.replace(gyr1=new_gyr)
    np.testing.assert_array_equal(changed.gyr1, new_gyr)
    np.testing.assert_array_equal(changed.acc1, trial.acc1)
    np.testing.assert_array_equal(changed.time_s, trial.time_s)
    assert dict(changed.metadata) == {"a": 1}
    np.testing.assert_array_equal(trial.gyr1, make_trial(50).gyr1)  # the original is untouched


def test_replace_metadata():
    assert dict(make_trial(30).replace(metadata={"b": 2}).metadata) == {"b": 2}


def test_replace_sampling_rate_regenerates_time_stamps():
    trial = make_trial(50)
    changed = trial.replace(sampling_rate_hz=50.0)
    assert changed.sampling_rate_hz == 50.0
    np.testing.assert_array_equal(changed.time_s, np.arange(50) / 50.0)


def test_replace_sampling_rate_and_time_together():
    time_s = 5.0 + np.arange(50) / 50.0
    changed = make_trial(50).replace(sampling_rate_hz=50.0, time_s=time_s)
    np.testing.assert_array_equal(changed.time_s, time_s)


def test_replace_unknown_field():
    with pytest.raises(TrialError, match=re.escape("Trial has no field(s) ['gyro1']; fields are")):
        make_trial(30).replace(gyro1=np.zeros((30, 3)))


def test_replace_validates_like_a_new_trial():
    trial = make_trial(30)
    with pytest.raises(TrialError, match=re.escape("gyr1 must have shape (N, 3); got (3, 30)")):
        trial.replace(gyr1=np.zeros((3, 30)))
    with pytest.raises(TrialError, match="sampling_rate_hz must lie in"):
        trial.replace(sampling_rate_hz=0.0)


def test_replace_does_not_recheck_units():
    trial = make_trial(30)
    changed = trial.replace(gyr1=np.full((30, 3), 100.0))
    assert changed.gyr1[0, 0] == 100.0


def test_trial_can_be_pickled_and_deep_copied():
    trial = make_trial(30, metadata={"a": 1})
    for clone in (pickle.loads(pickle.dumps(trial)), copy.deepcopy(trial)):
        np.testing.assert_array_equal(clone.acc1, trial.acc1)
        assert dict(clone.metadata) == {"a": 1}
        assert not clone.acc1.flags.writeable


def test_complex_input_is_rejected():
    signals = make_signals(30)
    signals["gyr1"] = signals["gyr1"] + 1j
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", np.exceptions.ComplexWarning)
        with pytest.raises(TrialError, match="gyr1"):
            Trial(**signals, sampling_rate_hz=RATE_HZ)


def test_non_mapping_metadata_raises_trial_error():
    with pytest.raises(TrialError, match="metadata"):
        make_trial(30, metadata=None)
