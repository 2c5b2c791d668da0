"""The protocol designer (design/designer.py): feasible, short, minimal; honest when infeasible.

The default proposal (target 1 deg, default limits, 8 mountings) is computed once (about 5 s). The
Monte Carlo confirmation and the comparison with the paper's 60 s experiment are one slow test.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from design.design_search import _last_below, _level_guess
from design.designer import (
    AMPLITUDES_DEG,
    STRUCTURES,
    Proposal,
    is_minimal,
    predict,
    propose,
)
from design.evaluation import evaluate
from design.motions import make_motion
from design.primitives import AxisTilt, JointNames, Limits, Pose, Rest, SimultaneousPlanar
from design.protocol import Protocol
from estimation import OptionsError

#: The paper's experiments: about 40 s of motion with 10 s of rest before and after.
PAPER_DURATION_S = 60.0


@pytest.fixture(scope="module")
def proposal() -> Proposal:
    return propose(1.0, Limits(), joint=JointNames("upper arm", "forearm", "elbow"))


def without(protocol: Protocol, kind: type) -> Protocol:
    steps = tuple(s for s in protocol.primitives if not isinstance(s, kind))
    return Protocol.fitted(steps, limits=protocol.limits, allow_shrink=True, name="reduced")


def test_default_proposal_is_feasible_short_and_unique(proposal: Proposal) -> None:
    assert proposal.feasible
    assert proposal.structure in STRUCTURES
    assert proposal.protocol.duration_s < 0.25 * PAPER_DURATION_S  # about 8 s
    assert proposal.verdicts == ("unique",) * 8
    a, b = proposal.predicted_std_deg
    assert a is not None and b is not None and max(a, b) <= 1.0
    # the steps respect the limits (Protocol checks them on construction) and end with enough rest
    p = proposal.protocol
    assert p.peak_rate_rad_s() <= Limits().max_rate_rad_s
    assert p.peak_acceleration_m_s2() <= Limits().max_acc_m_s2
    assert any(isinstance(s, Rest) for s in p.primitives)
    assert p.names.joint == "elbow" and "elbow" in p.instructions()
    assert "meets the target" in proposal.message or "within the target" in proposal.message


def test_proposal_is_the_shortest_feasible_candidate(proposal: Proposal) -> None:
    feasible = [c for c in proposal.candidates if c.feasible]
    assert feasible and proposal.protocol.duration_s <= min(c.duration_s for c in feasible) + 1e-9
    # every candidate not predicted was skipped because it could not be shorter
    for c in proposal.candidates:
        if c.prediction is None:
            assert c.note.startswith("skipped") and c.duration_s >= 0.0
    structures = {c.structure for c in proposal.candidates}
    assert {"sequential", "planar", "static_poses"} <= structures
    assert {c.amplitude_deg for c in proposal.candidates if c.structure == "planar"} == set(AMPLITUDES_DEG)


def test_summary_and_json(proposal: Proposal) -> None:
    text = proposal.summary()
    for fragment in ("meets the target", "steps:", "minimality", "candidates:", "predictions in"):
        assert fragment in text, fragment
    assert "predicted Cramer-Rao std" in text and "stays constant" not in text  # rigid mounts
    data = json.loads(json.dumps(proposal.to_dict(), allow_nan=False))
    assert data["feasible"] is True and data["minimal"] is True
    assert Protocol.from_dict(data["protocol"]) == proposal.protocol
    assert data["settings"]["target_deg"] == 1.0 and data["settings"]["n_mountings"] == 8


def test_prediction_matches_propose(proposal: Proposal) -> None:
    """predict() judges a protocol exactly as the search did (same seed: same mountings and noise)."""
    again = predict(proposal.protocol, 1.0)
    assert again.predicted_std_deg == pytest.approx(proposal.predicted_std_deg)
    assert again.feasible and again.verdicts == proposal.verdicts


def test_removing_any_step_breaks_a_guarantee(proposal: Proposal) -> None:
    minimal, checks = is_minimal(proposal)
    assert minimal
    assert len(checks) == len(proposal.protocol.primitives)
    for check in checks:
        assert check.breaks and check.reasons, check
        step = proposal.protocol.primitives[check.index]
        if isinstance(step, Rest):
            # the rest is what the estimator removes the gyroscope bias from
            assert any("rest" in r for r in check.reasons)
        elif isinstance(step, AxisTilt):
            assert check.prediction is not None and "up_to_sign" in check.prediction.verdicts
        else:
            assert check.prediction is not None and not check.prediction.unique
    # the search recorded the same checks
    assert [c.breaks for c in proposal.minimality] == [c.breaks for c in checks]


def test_soft_mounts_raise_the_prediction_to_the_axis_wander(proposal: Proposal) -> None:
    """The same protocol and mountings with skin mounts: the simulated mount motion and the estimator's
    axis wander (a degree or so) replace a Cramer-Rao std of about 0.1 deg; the Monte Carlo errors
    against the nominal mount grow alike."""
    skin = predict(proposal.protocol, 1.0, mount="skin")
    # One of the eight draws is "too uncertain": 5.0 / 7.5 deg off with stds of 4.9 / 15 deg (before
    # the combined std bounded any correlation of the two estimates, 5.0 / 19 deg off at 1.4 / 3.3).
    assert sum(v == "unique" for v in skin.verdicts) >= len(skin.verdicts) - 1
    identified = skin.std_deg[np.all(np.isfinite(skin.std_deg), axis=1)]
    assert identified.min() > 0.5 > 3.0 * max(proposal.predicted_std_deg)  # rigid: 0.09-0.13 deg
    soft = evaluate(proposal.protocol, n_trials=6, seed=3, n_jobs=1, mount="skin")
    assert soft.mounts == ("skin", "skin") and "skin mounts" in soft.summary()
    assert soft.to_dict()["mounts"] == ["skin", "skin"]
    assert min(soft.rms_error_deg) > 0.5 > 3.0 * max(proposal.predicted_std_deg)


def test_a_target_below_the_axis_wander_is_not_achievable() -> None:
    tight = propose(0.2, n_mountings=1, max_duration_s=15.0, mount="skin")
    assert not tight.feasible
    assert "axis wander" in tight.message and "more rigidly" in tight.message
    assert [m["name"] for m in tight.to_dict()["settings"]["mounts"]] == ["skin", "skin"]
    assert "axis-wander std" in tight.summary() and "stays constant" in tight.summary()
    with pytest.raises(OptionsError, match="unknown mount"):
        propose(1.0, n_mountings=1, mount="velcro")


def test_without_its_rest_the_gyroscope_bias_breaks_the_accuracy(proposal: Proposal) -> None:
    """The Cramer-Rao bound leaves bias out; with typical MEMS biases the rest is what keeps 1 deg."""
    protocol = proposal.protocol
    assert any(isinstance(s, Rest) for s in protocol.primitives)
    with_rest = evaluate(protocol, n_trials=20, seed=11, target_deg=1.0, n_jobs=1)
    no_rest = evaluate(without(protocol, Rest), n_trials=20, seed=11, target_deg=1.0, n_jobs=1)
    assert with_rest.target_met
    assert not no_rest.target_met
    assert max(no_rest.error_p95_deg) > 1.0 > 5.0 * max(with_rest.error_p95_deg)


@pytest.mark.slow
def test_monte_carlo_meets_target_and_beats_the_paper(proposal: Proposal) -> None:
    """Done means: 95 % of seeded trials within 1 deg, every verdict unique, shorter than 60 s.

    Also for the same accuracy: designing for the paper's own predicted accuracy still gives a
    protocol shorter than its 60 s.
    """
    result = evaluate(proposal.protocol, n_trials=100, seed=2024, target_deg=1.0, n_jobs=2)
    assert result.unique_fraction == 1.0 and result.pairing_right.all()
    assert result.fraction_within_target >= 0.95 and result.target_met
    assert max(result.error_p95_deg) <= 1.0
    paper = make_motion("horizontal_plane_sequential")
    assert paper.total_duration_s == pytest.approx(PAPER_DURATION_S)
    paper_result = evaluate(paper, n_trials=10, seed=2024, target_deg=1.0, n_jobs=1)
    assert paper_result.target_met
    assert proposal.protocol.duration_s < paper.total_duration_s
    paper_std = predict(paper, n_mountings=3).worst_std_deg
    assert paper_std is not None
    same = propose(paper_std, n_mountings=3)
    assert same.feasible and same.protocol.duration_s < PAPER_DURATION_S


def test_unreachable_target_gets_the_best_achievable_answer() -> None:
    out = propose(0.001, n_mountings=2, max_duration_s=20.0)
    assert not out.feasible
    assert "cannot be met" in out.message and "best achievable" in out.message
    worst = max(out.predicted_std_deg)  # type: ignore[type-var]
    assert 0.001 < worst < 1.0
    assert f"{worst:.3g} deg" in out.message
    assert out.protocol.duration_s <= 20.0
    assert out.minimality == () and out.minimal is None
    # the best achievable is the most accurate unique candidate tried
    tried = [c.prediction.worst_std_deg for c in out.candidates if c.prediction and c.prediction.unique]
    assert worst == pytest.approx(min(t for t in tried if t is not None))
    assert "does NOT meet the target" in out.summary()


def test_too_slow_limits_are_explained() -> None:
    out = propose(1.0, Limits(max_rate_rad_s=0.05), n_mountings=1, max_duration_s=210.0)
    assert not out.feasible
    assert out.predicted_std_deg == (None, None)
    assert "no candidate protocol identifies the axes" in out.message
    assert "0.1 rad/s" in out.message and "min_relative_rate_rad_s" in out.message
    assert out.protocol.peak_rate_rad_s() <= 0.05


def test_a_tilted_start_needs_no_axis_tilt() -> None:
    out = propose(1.0, n_mountings=2, start=Pose(inclination_deg=40.0))
    assert out.feasible and out.minimal
    assert not any(isinstance(s, AxisTilt) for s in out.protocol.primitives)
    assert out.protocol.start.inclination_deg == 40.0


def test_a_tighter_target_searches_the_level() -> None:
    out = propose(0.07, n_mountings=2)
    assert out.feasible and out.minimal
    assert max(out.predicted_std_deg) <= 0.07  # type: ignore[type-var]
    assert any(c.note == "level search" for c in out.candidates)
    loose = propose(1.0, n_mountings=2)
    assert out.protocol.duration_s > loose.protocol.duration_s


def test_quantile_over_mountings() -> None:
    protocol = Protocol.fitted(
        (SimultaneousPlanar(amplitude_deg=30.0, repetitions=2), AxisTilt(45.0), Rest(2.0)), allow_shrink=True
    )
    worst = predict(protocol, n_mountings=3)
    median = predict(protocol, n_mountings=3, quantile=0.5)
    np.testing.assert_array_equal(worst.std_deg, median.std_deg)  # same mountings, same noise
    for axis in range(2):
        assert worst.predicted_std_deg[axis] == pytest.approx(worst.std_deg[:, axis].max())
        assert median.predicted_std_deg[axis] == pytest.approx(np.median(worst.std_deg[:, axis]))


def test_level_search_helpers() -> None:
    durations = {level: 5.0 + 3.0 * level for level in range(1, 51)}
    assert _last_below(durations.__getitem__, 1, 50, 20.0) == 4  # 17 s < 20 s <= 20 s
    assert _last_below(durations.__getitem__, 1, 50, 1000.0) == 50
    assert _last_below(durations.__getitem__, 3, 50, 1.0) == 3
    # std ~ level^-0.5 through two points: exact inversion
    stds = {1: 0.1, 4: 0.05}
    assert _level_guess(stds, 4, None, 0.025) == 16
    assert _level_guess({1: 0.1}, 1, None, 0.1 / 2.0**0.6) >= 2


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"target_deg": 0.0}, "target_deg"),
        ({"target_deg": math.inf}, "target_deg"),
        ({"quantile": 1.5}, "quantile"),
        ({"quantile": 0.0}, "quantile"),
        ({"n_mountings": 0}, "n_mountings"),
        ({"seed": -2}, "seed"),
        ({"max_duration_s": -1.0}, "max_duration_s"),
        ({"min_rest_s": -1.0}, "min_rest_s"),
        ({"limits": {"max_rate_rad_s": 2}}, "limits"),
        ({"noise": 0.005}, "noise"),
        ({"joint": "elbow"}, "joint"),
        ({"start": (0, 0, 90)}, "start"),
        ({"n_jobs": 0}, "n_jobs"),
    ],
)
def test_invalid_arguments_name_the_argument(kwargs: dict, fragment: str) -> None:
    with pytest.raises(OptionsError, match=fragment):
        propose(**kwargs)


def test_unknown_keyword_raises() -> None:
    with pytest.raises(TypeError):
        propose(1.0, mountings=3)  # type: ignore[call-arg]
