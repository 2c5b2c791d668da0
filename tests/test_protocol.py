"""Tests of calibration protocols (design.protocol): timeline, motion, JSON, words, plot, estimation."""

from __future__ import annotations

import json
import time

import matplotlib
import numpy as np
import pytest

from design.primitives import (
    AxisTilt,
    JointNames,
    Limits,
    Pose,
    Rest,
    SequentialRotation,
    SimultaneousPlanar,
    StaticPoses,
)
from design.protocol import PROTOCOL_FORMAT, Protocol, example_protocol, plot_protocol
from design.simulator import (
    MAX_SIMULATION_SAMPLES,
    SensorModel,
    SimulationSizeError,
    random_mounting,
    simulate,
)
from design.trajectory import Motion
from estimation import identify
from estimation.exceptions import OptionsError
from estimation.geometry import axis_angle_deg

matplotlib.use("Agg")

ELBOW = JointNames("upper arm", "forearm", "elbow")


def _full_protocol(**kwargs) -> Protocol:
    return Protocol.fitted(
        (
            Rest(5.0),
            SequentialRotation(moving_segment=1, amplitude_deg=70.0),
            SequentialRotation(moving_segment=2, repetitions=2),
            SimultaneousPlanar(repetitions=2, rate_ratios=(0.3, -2.0)),
            AxisTilt(40.0),
            StaticPoses(n_poses=5, seconds_per_move=2.0, hold_s=2.0),
            AxisTilt(-20.0, seconds=2.5),
            Rest(5.0),
        ),
        allow_shrink=True,
        names=ELBOW,
        start=Pose(inclination_deg=10.0, segment1_deg=-30.0, joint_deg=80.0),
        name="full",
        description="every primitive once",
        **kwargs,
    )


@pytest.fixture(scope="module")
def full() -> Protocol:
    return _full_protocol()


def test_timeline_and_poses(full: Protocol) -> None:
    times = full.step_times_s()
    assert len(times) == len(full.primitives)
    assert times[0][0] == 0.0 and times[-1][1] == pytest.approx(full.duration_s)
    assert full.duration_s == pytest.approx(sum(p.duration_s for p in full.primitives))
    poses = full.poses()
    assert poses[0] == full.start and len(poses) == len(full.primitives) + 1
    assert poses[5].inclination_deg == pytest.approx(40.0)
    assert poses[-1].inclination_deg == pytest.approx(-20.0)
    assert poses[-1].joint_deg == pytest.approx(80.0)


def test_protocol_motion_feeds_the_simulator_and_stays_within_the_limits(full: Protocol) -> None:
    limits = full.limits
    motion = full.to_motion(seed=2)
    assert isinstance(motion, Motion)
    assert motion.total_duration_s == pytest.approx(full.duration_s)
    assert motion.rest_s == pytest.approx(5.0)
    assert motion.parameters["protocol"] == full.to_dict()
    rng = np.random.default_rng(9)
    mountings = {
        f"mounting{i}": random_mounting(rng, segment=i, lever_arm_m=limits.lever_arm_m, offset_std_m=0.0)
        for i in (1, 2)
    }
    sim = simulate(motion, seed=2, noise_free=True, **mountings)
    rate = max(np.max(np.linalg.norm(getattr(sim.trial, f"gyr{i}"), axis=1)) for i in (1, 2))
    acc = max(
        np.max(np.linalg.norm(getattr(sim.truth.clean, f"sensor_acceleration{i}_m_s2"), axis=1))
        for i in (1, 2)
    )
    assert rate < limits.max_rate_rad_s and acc < limits.max_acc_m_s2
    assert rate > 0.5 * limits.max_rate_rad_s
    assert rate <= full.peak_rate_rad_s() * (1 + 1e-4)  # peaks sampled on different grids
    assert acc <= full.peak_acceleration_m_s2() * (1 + 1e-4)  # peaks sampled on different grids
    # the rests are exact, and the truth knows them
    assert np.all(sim.trial.gyr1[sim.truth.rest_mask] == 0.0)
    assert np.all(sim.trial.gyr2[sim.truth.rest_mask] == 0.0)
    # the joint angle at the end of each step equals the pose the protocol says
    for (_, stop), pose in zip(full.step_times_s(), full.poses()[1:], strict=True):
        state = motion.evaluate(stop)
        assert np.degrees(state.alpha[0]) == pytest.approx(pose.joint_deg, abs=1e-9)
        elevation = np.degrees(np.arcsin((state.R1[0] @ motion.joint_axis)[2]))
        assert elevation == pytest.approx(pose.inclination_deg, abs=1e-6)


def test_heading_seed_does_not_change_the_imu_signals(full: Protocol) -> None:
    short = Protocol((Rest(1.0), SequentialRotation(repetitions=1), AxisTilt(30.0)))
    a, b = short.to_motion(seed=1), short.to_motion(seed=2)
    t = np.linspace(0.0, short.duration_s, 200)
    sa, sb = a.evaluate(t), b.evaluate(t)
    np.testing.assert_allclose(sa.omega1_b, sb.omega1_b, atol=1e-15)
    assert not np.allclose(sa.R1, sb.R1)
    np.testing.assert_allclose(sa.R1[:, 2], sb.R1[:, 2], atol=1e-14)  # same attitude to gravity


def test_an_absurdly_long_protocol_is_refused_before_it_is_simulated() -> None:
    """A protocol with ``Rest(1e9)`` ended in numpy's MemoryError (``Rest(1e6)``: 12.7 GiB asked for)."""
    motion = Protocol((Rest(1e9), SequentialRotation(repetitions=1), Rest(10.0))).to_motion()
    start = time.perf_counter()
    with pytest.raises(SimulationSizeError, match=r"1e\+09 s \(rests included\) at 100 Hz") as excinfo:
        simulate(motion, sensor=SensorModel.typical_mems())
    assert time.perf_counter() - start < 2.0
    assert f"at most MAX_SIMULATION_SAMPLES = {MAX_SIMULATION_SAMPLES} samples" in str(excinfo.value)


def test_json_round_trip_is_exact(full: Protocol) -> None:
    text = full.to_json()
    again = Protocol.from_json(text)
    assert again == full
    assert again.to_json() == text
    assert Protocol.from_dict(json.loads(text)) == full
    data = json.loads(text)
    assert data["format"] == PROTOCOL_FORMAT and data["names"]["joint"] == "elbow"
    assert [p["type"] for p in data["primitives"]][:3] == ["Rest", "SequentialRotation", "SequentialRotation"]
    # defaults may be omitted
    minimal = Protocol.from_dict({"primitives": [{"type": "Rest"}]})
    assert minimal == Protocol((Rest(),))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.update(colour="red"), "'colour'"),
        (lambda d: d["limits"].update(max_jerk=1.0), "'max_jerk'"),
        (lambda d: d["start"].update(height_m=1.0), "'height_m'"),
        (lambda d: d["names"].update(hand="left"), "'hand'"),
        (lambda d: d["primitives"][1].update(speed=2.0), "'speed'"),
        (lambda d: d["primitives"][1].update(type="Spin"), "'Spin'"),
        (lambda d: d.update(version=99), "version"),
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d.pop("primitives"), "primitives"),
        (lambda d: d["primitives"][1].update(moving_segment=3), "moving_segment"),
    ],
)
def test_from_dict_names_what_is_wrong(full: Protocol, edit, message: str) -> None:
    data = json.loads(full.to_json())
    edit(data)
    with pytest.raises(OptionsError, match=message):
        Protocol.from_dict(data)


def test_from_json_rejects_malformed_text() -> None:
    with pytest.raises(OptionsError, match="JSON"):
        Protocol.from_json("{not json")


def test_protocol_checks_its_limits_and_fitted_repairs() -> None:
    steps = (Rest(2.0), SequentialRotation(amplitude_deg=90.0, seconds_per_way=0.6))
    with pytest.raises(OptionsError, match=r"step 2.*seconds_per_way.*max_rate_rad_s"):
        Protocol(steps)
    fitted = Protocol.fitted(steps)
    assert fitted.primitives[1].seconds_per_way > 0.6
    assert fitted.peak_rate_rad_s() < Limits().max_rate_rad_s
    # tighter limits make the same protocol longer
    tight = Protocol.fitted(steps, limits=Limits(max_rate_rad_s=1.0))
    assert tight.duration_s > fitted.duration_s
    with pytest.raises(OptionsError):
        Protocol(())
    with pytest.raises(OptionsError):
        Protocol((Rest(), "rest"))  # type: ignore[arg-type]
    with pytest.raises(OptionsError, match="limits"):
        Protocol((Rest(),), limits={"max_rate_rad_s": 1.0})  # type: ignore[arg-type]


def test_instructions_are_numbered_plain_steps_with_the_names() -> None:
    protocol = example_protocol(ELBOW)
    text = protocol.instructions()
    lines = text.splitlines()
    numbered = [line for line in lines if line[:1].isdigit()]
    assert [line.split(".")[0] for line in numbered] == ["1", "2", "3", "4", "5"]
    assert numbered[0] == (
        "1. Rest: keep both the upper arm and the forearm completely still for 10 s. "
        "Do not touch the sensors."
    )
    assert "hold the upper arm still and bend the elbow" in numbered[2]
    assert "3 times" in numbered[2] and "each way" in numbered[2]
    assert "hold the forearm still" in numbered[1]
    assert "45°" in numbered[3]
    assert lines[0].startswith("Start position:") and lines[-1].startswith("Total time: about")
    for word in ("j1", "THEORY", "theory", "rad", "identif"):
        assert word not in text
    generic = Protocol(protocol.primitives).instructions()
    assert "segment 1" in generic and "segment 2" in generic and "the joint" in generic
    # names can be given at call time
    assert "thigh" in Protocol(protocol.primitives).instructions(JointNames("thigh", "shank", "knee"))


def test_markdown_has_the_table_and_the_instructions(full: Protocol) -> None:
    md = full.to_markdown()
    assert md.startswith("# Protocol: full")
    assert "| step | what |" in md and "## Instructions" in md
    assert md.count("\n| ") >= len(full.primitives) + 1
    assert "\n1. Rest" in md and "upper arm" in md


def test_plot_protocol_headless(full: Protocol) -> None:
    import matplotlib.pyplot as plt

    artists = plot_protocol(full, seed=1, sampling_rate_hz=20.0)
    axes = artists["axes"]
    assert len(axes) == 3
    assert (
        "deg" in axes[0].get_ylabel() and "rad/s" in axes[1].get_ylabel() and "m/s^2" in axes[2].get_ylabel()
    )
    assert "(s)" in axes[2].get_xlabel()
    lines = artists["lines"]
    assert lines["rate_limit"].get_linestyle() == "--" and lines["acc_limit"].get_linestyle() == "--"
    assert np.max(lines["rate1"].get_ydata()) < full.limits.max_rate_rad_s
    assert len(artists["labels"]) == len(full.primitives)
    plt.close("all")
    fig, ax = plt.subplots()
    single = plot_protocol(full, ax=ax, sampling_rate_hz=10.0)
    assert single["axes"][0] is ax and "rate1" in single["lines"]
    plt.close(fig)
    with pytest.raises(OptionsError):
        plot_protocol("protocol")  # type: ignore[arg-type]


@pytest.mark.parametrize("seed", [0, 1])
def test_estimator_identifies_the_axes_from_the_example_protocol(seed: int) -> None:
    protocol = Protocol.fitted(
        (
            Rest(10.0),
            SequentialRotation(moving_segment=1),
            SequentialRotation(moving_segment=2),
            AxisTilt(45.0),
            Rest(10.0),
        )
    )
    sim = simulate(protocol.to_motion(seed=seed), sensor=SensorModel.typical_mems(), seed=seed)
    estimate = identify(sim.trial)
    assert estimate.identifiability == "unique"
    assert axis_angle_deg(estimate.j1, sim.truth.j1) < 1.0
    assert axis_angle_deg(estimate.j2, sim.truth.j2) < 1.0
    # matched signs: the estimate is (j1, j2) or (-j1, -j2), never the mixed pairing
    assert np.dot(estimate.j1, sim.truth.j1) * np.dot(estimate.j2, sim.truth.j2) > 0.0
