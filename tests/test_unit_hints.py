"""A "not identifiable" verdict caused by wrong units says to check them (estimation.reasons).

Known truth: simulated trials whose gyroscope rates are scaled as a unit mistake scales them. Rates in
rad/s read as deg/s come out 57.3 times too small; a slow motion recorded in deg/s and read as rad/s
(peaking at 30 deg/s, below the loader's deg/s test at 35) comes out 57.3 times too large.
"""

from __future__ import annotations

import numpy as np
import pytest

from design.simulator import SensorModel, simulate_named
from estimation import NOT_IDENTIFIABLE, UNIQUE, DataWarning, ExcitationWarning, HingeAxisProblem
from estimation.reasons import FAST_RATE_HINT_RAD_S, SLOW_RATE_HINT_RAD_S, unit_hint_reason


@pytest.fixture(scope="module")
def problem():
    return HingeAxisProblem()


@pytest.fixture(scope="module")
def trial():
    return simulate_named("sequential_tilted", seed=1, sensor=SensorModel.typical_mems()).trial


def _peak(trial) -> float:
    return max(float(np.percentile(np.linalg.norm(g, axis=1), 99.0)) for g in (trial.gyr1, trial.gyr2))


def _unit_hints(estimate) -> list[str]:
    return [r for r in estimate.reasons if "units" in r or "deg/s" in r]


def test_rad_s_read_as_deg_s_asks_to_check_the_gyroscope_unit(problem, trial):
    wrong = trial.replace(gyr1=np.deg2rad(trial.gyr1), gyr2=np.deg2rad(trial.gyr2))
    with pytest.warns(ExcitationWarning, match="did not move"):
        estimate = problem.solve(wrong)
    assert estimate.identifiability == NOT_IDENTIFIABLE
    assert "did not move" in estimate.reasons[0]
    (hint,) = _unit_hints(estimate)
    assert "57 times too small" in hint and "--gyr-unit deg/s" in hint


def test_slow_deg_s_read_as_rad_s_asks_to_convert(problem, trial):
    scale = 30.0 / _peak(trial)  # the rates of a motion peaking at 30 deg/s, read as rad/s
    wrong = trial.replace(gyr1=trial.gyr1 * scale, gyr2=trial.gyr2 * scale)
    # No rest is found at 57 times the rates (and the fit falls apart): both are said.
    with pytest.warns(DataWarning), pytest.warns(ExcitationWarning):
        estimate = problem.solve(wrong)
    assert estimate.identifiability == NOT_IDENTIFIABLE
    (hint,) = _unit_hints(estimate)
    assert "if the gyroscopes report deg/s" in hint


def test_ordinary_rates_give_no_hint(problem, trial):
    assert SLOW_RATE_HINT_RAD_S < _peak(trial) < FAST_RATE_HINT_RAD_S
    estimate = problem.solve(trial)
    assert estimate.identifiability == UNIQUE
    assert _unit_hints(estimate) == []
    fixed = simulate_named("fixed", seed=1, sensor=SensorModel.typical_mems()).trial
    with pytest.warns(ExcitationWarning):  # a fixed joint moved as a whole: not identifiable, units fine
        stiff = problem.solve(fixed)
    assert stiff.identifiability == NOT_IDENTIFIABLE
    assert _unit_hints(stiff) == []


@pytest.mark.parametrize(
    ("peak", "expected"),
    [(0.49, "hardly turned"), (0.5, None), (15.0, None), (15.1, "faster than")],
)
def test_the_hint_thresholds(peak, expected):
    hint = unit_hint_reason(peak)
    assert (hint is None) if expected is None else (expected in hint)
