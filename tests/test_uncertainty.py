"""The parts of the reported std beyond Cramer-Rao (estimation.uncertainty), against closed forms.

The wiring into ``HingeAxisProblem.solve`` is tested on simulated soft mounts in test_axis_wander.py;
here each branch of the assembly is checked on its own, including the one no realistic trial reaches
(a violated hinge model whose cross-check could not fit a hinge at all).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from design.simulator import SensorModel, simulate_named
from estimation import EstimationOptions
from estimation.prepared import prepare_trial
from estimation.reasons import EXACT_HINGE_MOTION_RESIDUAL_DEG, EXACT_HINGE_RESIDUAL_DEG
from estimation.uncertainty import (
    CHI_SQUARE_EXCESS_FLOOR,
    CHI_SQUARE_EXCESS_SIGMAS,
    hinge_model_violated,
    mount_tilt_deg,
    with_axis_wander,
    with_bias_part,
)


def test_no_hinge_fit_leaves_the_stds_and_says_the_wander_is_left_out():
    stds, wander, reason = with_axis_wander((0.4, 0.7), None, 0.12, "the joint hardly bent (3.0 deg)")
    assert stds == (0.4, 0.7)
    assert wander is None
    assert "could not fit a hinge" in reason
    assert "the joint hardly bent (3.0 deg)" in reason
    assert "0.12" in reason
    assert "may be too small" in reason


@pytest.mark.parametrize("residual", [0.0, 0.1, EXACT_HINGE_MOTION_RESIDUAL_DEG])
def test_a_residual_within_the_exact_hinge_level_adds_nothing(residual):
    assert with_axis_wander((0.4, 0.7), residual, 0.1) == ((0.4, 0.7), None, None)


def test_the_wander_is_the_residual_beyond_the_exact_hinge_level_in_quadrature():
    residual = math.hypot(EXACT_HINGE_MOTION_RESIDUAL_DEG, 0.4)  # a wander of exactly 0.4 deg
    stds, wander, reason = with_axis_wander((0.3, 1.0), residual, 0.1)
    assert wander == pytest.approx(0.4, rel=1e-12)
    assert stds == pytest.approx((0.5, math.hypot(1.0, 0.4)), rel=1e-12)
    assert "axis_wander_deg" in reason


def test_the_mount_tilt_is_the_whole_trial_residual_beyond_its_exact_hinge_level():
    """The tilt uses the residual over the whole trial and its own exact-hinge level, not the wander's."""
    assert mount_tilt_deg(None) is None and mount_tilt_deg(EXACT_HINGE_RESIDUAL_DEG) is None
    assert mount_tilt_deg(math.hypot(EXACT_HINGE_RESIDUAL_DEG, 1.2)) == pytest.approx(1.2, rel=1e-12)
    assert EXACT_HINGE_RESIDUAL_DEG < EXACT_HINGE_MOTION_RESIDUAL_DEG


def test_the_bias_part_leaves_out_the_crosscheck_share():
    stds, bias = with_bias_part((0.3, 0.3), np.array([0.4, 0.4]), (0.0, 0.5))
    np.testing.assert_allclose(bias, [0.4, 0.2], rtol=1e-15)
    assert stds == pytest.approx((0.5, math.hypot(0.3, 0.2)), rel=1e-12)
    stds, bias = with_bias_part((0.3, 0.6), np.array([0.4, 0.8]), (1.0, 1.0))
    assert stds == (0.3, 0.6)
    np.testing.assert_array_equal(bias, [0.0, 0.0])


def test_the_hinge_model_is_violated_beyond_the_chi_square_excess_or_by_a_larger_model_error():
    opts = EstimationOptions()
    trial = simulate_named("sequential_tilted", seed=0, sensor=SensorModel.typical_mems()).trial
    data = prepare_trial(trial, opts)
    n = max(data.n_effective - 4.0, 1.0)
    threshold = 1.0 + max(CHI_SQUARE_EXCESS_FLOOR, CHI_SQUARE_EXCESS_SIGMAS * math.sqrt(2.0 / n))
    assert threshold > 1.0 + CHI_SQUARE_EXCESS_FLOOR - 1e-12
    assert not hinge_model_violated(data, opts, 1.0)
    assert not hinge_model_violated(data, opts, threshold * (1.0 - 1e-9))
    assert hinge_model_violated(data, opts, threshold * (1.0 + 1e-9))
    larger = dataclasses.replace(
        data, noise=dataclasses.replace(data.noise, gyr_relative_error=opts.noise.gyr_relative_error + 0.01)
    )
    assert hinge_model_violated(larger, opts, 1.0)
