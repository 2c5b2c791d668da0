"""Checking a recording (design/checking.py): which excitation is missing and which primitive adds it.

The paper's motions are simulated with typical MEMS sensors (noise and gyroscope bias): the fixed
joint lacks relative motion (R1), the vertical-plane swing the sign pairing (its axis stays
horizontal); a simulation of a proposed protocol is sufficient.
"""

from __future__ import annotations

import dataclasses
import json

import pytest

from design.checking import CheckResult, check_trial, planned_content
from design.primitives import (
    AxisTilt,
    JointNames,
    Rest,
    SequentialRotation,
    SimultaneousPlanar,
    StaticPoses,
)
from design.protocol import Protocol
from design.simulator import SensorModel, simulate, simulate_named
from estimation import EstimationOptions, HingeAxisError, HingeAxisProblem, OptionsError

MEMS = SensorModel.typical_mems()


@pytest.fixture(scope="module")
def problem() -> HingeAxisProblem:
    return HingeAxisProblem()


@pytest.fixture(scope="module")
def designed() -> Protocol:
    """What propose() returns for 1 deg with the default limits (planar swings, tilt, rest)."""
    return Protocol.fitted(
        (SimultaneousPlanar(amplitude_deg=30.0, repetitions=2), AxisTilt(45.0), Rest(2.0)),
        allow_shrink=True,
        names=JointNames("upper arm", "forearm", "elbow"),
        name="designed",
    )


def record(protocol: Protocol, seed: int = 3):  # type: ignore[no-untyped-def]
    return simulate(protocol.to_motion(seed=seed), sensor=MEMS, seed=seed).trial


def kinds(result: CheckResult) -> list[tuple[str, int | None]]:
    out = []
    for m in result.missing:
        out.append((type(m.primitive).__name__, getattr(m.primitive, "moving_segment", None)))
    return out


def test_fixed_joint_needs_relative_motion(problem: HingeAxisProblem) -> None:
    result = check_trial(simulate_named("fixed", seed=1, sensor=MEMS).trial, problem=problem)
    assert not result.sufficient and result.verdict == "not_identifiable"
    assert kinds(result) == [("SequentialRotation", 1), ("SequentialRotation", 2)]
    assert {m.finding for m in result.missing} == {"R1_relative_motion"}
    for m in result.missing:
        assert "\n" not in m.instruction and m.instruction.startswith("Move only segment")
        assert "rigid body" in m.reason
    assert "NOT sufficient" in result.summary() and "SequentialRotation" in result.summary()


def test_instructions_give_default_segment_names_no_article() -> None:
    """The check printed 'Move only the segment 1: hold the segment 2 still ...' for the default names."""
    steps = (Rest(), SequentialRotation(1), SequentialRotation(2), SimultaneousPlanar(), AxisTilt(30.0),
             StaticPoses())  # fmt: skip
    generic = [step.instruction() for step in steps]
    assert generic[1].startswith("Move only segment 1: hold segment 2 still and move segment 1 so that the")
    assert generic[1].endswith("Avoid moving segment 2.")
    assert generic[0].startswith("Rest: keep both segment 1 and segment 2 completely still")
    assert "swing segment 1 and segment 2 at the same time" in generic[3]
    assert "slowly tilt segment 1 and segment 2 together" in generic[4]
    assert "poses of segment 1 and segment 2" in generic[5]
    assert not any("the segment" in text for text in generic)
    # named segments keep their article
    names = JointNames("thigh", "shank", "knee")
    named = [step.instruction(names) for step in steps]
    assert named[2].startswith("Move only the shank: hold the thigh still and bend the knee by about")
    assert named[0].startswith("Rest: keep both the thigh and the shank completely still")
    assert "swing the thigh and the shank at the same time" in named[3]
    assert "slowly tilt the thigh and the shank together" in named[4]
    assert "poses of the thigh and the shank" in named[5]


def test_vertical_plane_needs_an_axis_tilt(problem: HingeAxisProblem) -> None:
    result = check_trial(simulate_named("vertical_plane", seed=1, sensor=MEMS).trial, problem=problem)
    assert not result.sufficient and result.verdict == "up_to_sign"
    assert kinds(result) == [("AxisTilt", None)]
    (tilt,) = result.missing
    assert tilt.finding == "sign_pairing" and "horizontal" in tilt.reason
    assert isinstance(tilt.primitive, AxisTilt) and tilt.primitive.inclination_deg == 45.0
    assert "Tilt the joint" in tilt.instruction


def test_paper_sequential_motion_is_sufficient(problem: HingeAxisProblem) -> None:
    trial = simulate_named("horizontal_plane_sequential", seed=1, sensor=MEMS).trial
    result = check_trial(trial, problem=problem, target_deg=1.0)
    assert result.sufficient and result.missing == () and result.protocol_followed is None


def test_a_proposed_protocol_recording_is_sufficient(problem: HingeAxisProblem, designed: Protocol) -> None:
    result = check_trial(record(designed), designed, problem=problem, target_deg=1.0)
    assert result.sufficient and result.verdict == "unique" and result.missing == ()
    assert result.protocol_followed is True and result.deviations == ()
    assert "SUFFICIENT" in result.summary() and "contains what protocol 'designed'" in result.summary()
    data = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    assert data["sufficient"] is True and data["protocol"]["name"] == "designed"


def test_a_tighter_target_asks_for_more_rotation(problem: HingeAxisProblem, designed: Protocol) -> None:
    result = check_trial(record(designed), designed, problem=problem, target_deg=0.02)
    assert not result.sufficient and result.verdict == "unique"
    assert {m.finding for m in result.missing} == {"accuracy"}
    for m in result.missing:
        assert isinstance(m.primitive, SequentialRotation) and m.primitive.repetitions > 1
        assert "target is 0.02 deg" in m.reason


def test_a_recording_against_the_wrong_protocol_shows_the_deviation(
    problem: HingeAxisProblem, designed: Protocol
) -> None:
    trial = simulate_named("vertical_plane", seed=1, sensor=MEMS).trial
    result = check_trial(trial, designed, problem=problem)
    assert not result.sufficient and result.protocol_followed is False
    assert any("tilts it to about 45 deg" in d and "step 2" in d for d in result.deviations)
    # the missing tilt is the protocol's own step, with its joint names
    (tilt,) = result.missing
    assert tilt.primitive == designed.primitives[1]
    assert "elbow" in tilt.instruction


def test_a_recording_cut_short_is_reported(problem: HingeAxisProblem, designed: Protocol) -> None:
    sequential = Protocol.fitted(
        (Rest(3.0), SequentialRotation(1, repetitions=2), SequentialRotation(2, repetitions=2),
         AxisTilt(45.0), Rest(3.0)),
        allow_shrink=True,
    )  # fmt: skip
    result = check_trial(record(designed), sequential, problem=problem)
    assert any("cut short" in d for d in result.deviations)
    assert any("only segment 1 moving" in d and "step 2" in d for d in result.deviations)
    assert any("only segment 2 moving" in d and "step 3" in d for d in result.deviations)


def test_no_rest_asks_for_a_rest(problem: HingeAxisProblem) -> None:
    steps = (SimultaneousPlanar(amplitude_deg=30.0, repetitions=2), AxisTilt(45.0))
    no_rest = Protocol.fitted(steps, allow_shrink=True)
    result = check_trial(record(no_rest), no_rest, problem=problem)
    assert not result.sufficient
    assert kinds(result)[-1] == ("Rest", None)
    assert result.missing[-1].finding == "rest" and "gyroscope bias" in result.missing[-1].reason


@dataclasses.dataclass(frozen=True)
class _ConstantRatio(SimultaneousPlanar):
    """A planar swing with one rate ratio (SimultaneousPlanar refuses it: docs/theory.md, R4)."""

    def __post_init__(self) -> None:
        pass


@pytest.mark.parametrize("use_accelerometer", [False, True])
def test_constant_rate_ratio_asks_for_a_varying_one(use_accelerometer: bool) -> None:
    """R4: a constant rate ratio leaves a cone of equally good axes for the gyroscope constraint.

    The estimator's local probes can miss it (with the gyroscope alone its verdict is ``up_to_sign``
    with a Cramer-Rao bound of hundredths of a degree, while some seeds land tens of degrees off), so
    the check asks for a varying ratio whatever the verdict, unless sequential phases or held poses
    guarantee the axes.
    """
    steps = (Rest(3.0), _ConstantRatio(rate_ratios=(2.0,), repetitions=6), Rest(3.0))
    protocol = Protocol.fitted(steps, allow_shrink=True)
    problem = HingeAxisProblem(EstimationOptions(use_accelerometer=use_accelerometer))
    result = check_trial(record(protocol), problem=problem)
    assert not result.sufficient
    planar = [m for m in result.missing if m.finding == "R4_planar"]
    assert len(planar) == 1 and "constant" in planar[0].reason
    assert isinstance(planar[0].primitive, SimultaneousPlanar)
    assert len(set(planar[0].primitive.rate_ratios)) >= 2


def test_planned_content_of_a_protocol(designed: Protocol) -> None:
    plan = planned_content(designed)
    assert plan.only_segment1_s < 0.5 and plan.only_segment2_s < 0.5
    assert plan.both_moving_s > 1.0
    assert plan.max_inclination_deg == pytest.approx(45.0, abs=1.0)
    assert plan.rest_s == 2.0 and not plan.static_poses


def test_invalid_arguments(designed: Protocol) -> None:
    trial = record(designed)
    with pytest.raises(HingeAxisError, match="Trial"):
        check_trial("trial.csv")  # type: ignore[arg-type]
    with pytest.raises(OptionsError, match="protocol"):
        check_trial(trial, "protocol.json")  # type: ignore[arg-type]
    with pytest.raises(OptionsError, match="problem"):
        check_trial(trial, problem="ipopt")  # type: ignore[arg-type]
    with pytest.raises(OptionsError, match="target_deg"):
        check_trial(trial, target_deg=-1.0)
