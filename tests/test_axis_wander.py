"""The systematic part of the std for an axis that wanders in the sensor frames (soft mounts).

Known truth: the simulator's nominal mounts. On skin-mounted sequential motions the constraint
estimate errs by 0.6-2 deg, a slow mount deflection shared by every block of the trial, while its
Cramer-Rao std is 0.2-0.4 deg; the orientation cross-check's hinge residual measures that wander.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from design.motions import make_motion
from design.simulator import SensorModel, simulate, simulate_named
from estimation import DataWarning, EstimationOptions, HingeAxisProblem
from estimation.exceptions import OptionsError
from estimation.geometry import axis_angle_deg
from estimation.reasons import EXACT_HINGE_MOTION_RESIDUAL_DEG


def _errors_over_std(estimate, truth) -> list[float]:
    return [
        axis_angle_deg(estimate.j1, truth.j1) / estimate.j1_std_deg,
        axis_angle_deg(estimate.j2, truth.j2) / estimate.j2_std_deg,
    ]


def test_skin_mounts_get_a_std_that_covers_the_error():
    """Six seeds of skin-mounted sequential_tilted: without the wander the errors are 2-9 std (RMS 5);
    with it the 12 errors over std have an RMS near one (0.4-1.8 admits the chi spread of 12 values
    and a conservative floor) and none exceeds 3.5."""
    problem = HingeAxisProblem()
    plain = HingeAxisProblem(EstimationOptions(axis_wander=False))
    z, z_plain = [], []
    for seed in range(6):
        sim = simulate_named("sequential_tilted", seed=seed, sensor=SensorModel.typical_mems(), mount="skin")
        estimate = problem.solve(sim.trial)
        assert estimate.axis_wander_deg is not None and estimate.axis_wander_deg > 0.3
        assert any("axis_wander_deg" in reason for reason in estimate.reasons)
        z += _errors_over_std(estimate, sim.truth)
        z_plain += _errors_over_std(plain.solve(sim.trial), sim.truth)
    rms = math.sqrt(float(np.mean(np.square(z))))
    assert 0.4 < rms < 1.8
    assert max(z) < 3.5
    assert math.sqrt(float(np.mean(np.square(z_plain)))) > 2.5  # what the wander corrects


def test_the_wander_is_added_in_quadrature_after_everything_else():
    """With the accelerometer weights left alone (the wander's other use, tests/test_mount_tilt.py)."""
    sim = simulate_named("sequential_tilted", seed=1, sensor=SensorModel.typical_mems(), mount="skin")
    on = HingeAxisProblem(EstimationOptions(wander_acc_weights=False)).solve(sim.trial)
    off = HingeAxisProblem(EstimationOptions(axis_wander=False)).solve(sim.trial)
    assert off.axis_wander_deg is None
    np.testing.assert_array_equal(on.j1, off.j1)
    np.testing.assert_array_equal(on.j2, off.j2)
    wander = on.axis_wander_deg
    moving = on.crosscheck.motion_residual_rms_deg
    assert wander == pytest.approx(math.sqrt(moving**2 - EXACT_HINGE_MOTION_RESIDUAL_DEG**2))
    assert on.j1_std_deg == pytest.approx(math.hypot(off.j1_std_deg, wander), rel=1e-12)
    assert on.j2_std_deg == pytest.approx(math.hypot(off.j2_std_deg, wander), rel=1e-12)
    assert json.loads(json.dumps(on.to_dict()))["axis_wander_deg"] == wander
    assert "axis wander" in on.summary() and "axis wander" not in off.summary()


def test_the_wander_needs_no_fusion():
    """With fusion="never" the cross-check still runs when the hinge model is violated."""
    sim = simulate_named("sequential_tilted", seed=2, sensor=SensorModel.typical_mems(), mount="foam")
    never = HingeAxisProblem(EstimationOptions(fusion="never")).solve(sim.trial)
    assert never.fusion is None and never.crosscheck is not None
    assert never.axis_wander_deg == pytest.approx(
        math.sqrt(never.crosscheck.motion_residual_rms_deg**2 - EXACT_HINGE_MOTION_RESIDUAL_DEG**2)
    )
    assert never.j1_std_deg >= never.axis_wander_deg


def test_the_hinge_residual_counts_where_the_cross_check_is_too_uncertain():
    """A 14 s sequential calibration on skin: the cross-check's jackknife (11 deg for j2) is too wide to
    check the axes, but its hinge fit still measures the wander; without it the errors of 1.4 / 3.7 deg
    had stds of 1.1 / 0.24 deg."""
    motion = make_motion("sequential_tilted", seed=1, duration_s=14.0, rest_s=1.0)
    sim = simulate(motion, sensor=SensorModel.typical_mems(), seed=1, mount="skin")
    with pytest.warns(DataWarning, match="biases were not removed"):  # 1 s rests erode away
        estimate = HingeAxisProblem().solve(sim.trial)
    assert not estimate.crosscheck.available and estimate.axis_wander_deg is not None
    assert estimate.axis_wander_deg == pytest.approx(
        math.sqrt(estimate.crosscheck.motion_residual_rms_deg**2 - EXACT_HINGE_MOTION_RESIDUAL_DEG**2)
    )
    assert max(_errors_over_std(estimate, sim.truth)) < 3.0


def test_rigid_mounts_on_an_exact_hinge_are_untouched():
    """No violation, no cross-check; and where the low-pass bias on ``fast`` opens the gate (seed 1),
    the cross-check's residual while the sensors move (0.31 deg; 0.24 over the whole trial) is what
    the orientation filters leave on an exact hinge."""
    for name, seed, gate in (("sequential_tilted", 0, False), ("random_3d", 0, False), ("fast", 1, True)):
        sim = simulate_named(name, seed=seed, sensor=SensorModel.typical_mems())
        on = HingeAxisProblem().solve(sim.trial)
        off = HingeAxisProblem(EstimationOptions(axis_wander=False)).solve(sim.trial)
        assert on.axis_wander_deg is None and (on.crosscheck is not None) == gate, name
        if gate:
            assert 0.0 < on.crosscheck.motion_residual_rms_deg < EXACT_HINGE_MOTION_RESIDUAL_DEG
        assert on.j1_std_deg == off.j1_std_deg and on.j2_std_deg == off.j2_std_deg


def test_the_wander_is_measured_while_the_sensors_move():
    """15 s of motion between rests of 10 s: the rest samples (where the simulated mounts do not move,
    and which inform the gyroscope constraint of nothing) would dilute the residual by about
    sqrt(15 / 35) = 0.65; without rests the two agree."""
    mems = SensorModel.typical_mems()
    sim = simulate_named("random_3d", seed=2, duration_s=15.0, sensor=mems, mount="foam")
    check = HingeAxisProblem().solve(sim.trial).crosscheck
    ratio = check.motion_residual_rms_deg / check.residual_rms_deg
    assert 1.3 < ratio < math.sqrt(35.0 / 15.0) + 0.1
    sim = simulate_named("random_3d", seed=2, rest_s=0.0, sensor=mems, mount="foam")
    with pytest.warns(DataWarning, match="biases were not removed"):
        check = HingeAxisProblem().solve(sim.trial).crosscheck
    assert check.motion_residual_rms_deg == pytest.approx(check.residual_rms_deg, rel=0.05)


def test_adopted_joint_position_axes_keep_the_wander():
    sim = simulate_named("sequential_tilted", seed=1, sensor=SensorModel.typical_mems(), mount="skin")
    estimate = HingeAxisProblem(EstimationOptions(joint_position=True)).solve(sim.trial)
    assert estimate.axis_wander_deg is not None
    assert min(estimate.j1_std_deg, estimate.j2_std_deg) >= estimate.axis_wander_deg


def test_axis_wander_option_is_checked():
    with pytest.raises(OptionsError, match="axis_wander"):
        EstimationOptions(axis_wander="yes")
