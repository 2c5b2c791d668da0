"""The cross-check's sensor-fusion input: glitches of one IMU replaced, VQF's bias prior widened."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from design import SensorModel, make_motion, simulate
from estimation.crosscheck import (
    CrossCheckOptions,
    OrientationOptions,
    orientation_crosscheck,
    sensor_orientations,
)
from estimation.noise import NoiseModel
from estimation.orientation_input import (
    BIAS_CLIP_STDS,
    bias_clipped,
    glitches,
    unpaired,
    widened_bias_prior,
)

GLITCH_ROW = 1234


@pytest.fixture(scope="module")
def clean_sim():
    """60 s of rich motion without rest, white noise only: no bias to remove."""
    motion = make_motion("random_3d", duration_s=60.0, rest_s=0.0, seed=1)
    return simulate(motion, sensor=SensorModel(), seed=1)


def test_glitches_are_the_injected_spikes_with_their_neighbours_mean(clean_sim):
    trial = clean_sim.trial
    gyr, acc = np.array(trial.gyr1), np.array(trial.acc1)
    rows, columns, values = glitches(gyr, acc, trial.sampling_rate_hz)
    assert rows.size == 0  # smooth simulated motion at 100 Hz has no isolated spike
    gyr[GLITCH_ROW, 0] += 20.0
    acc[3000, 2] -= 20.0
    rows, columns, values = glitches(gyr, acc, trial.sampling_rate_hz)
    assert rows.tolist() == [GLITCH_ROW, 3000]
    assert columns.tolist() == [0, 5]
    np.testing.assert_allclose(values[0], 0.5 * (gyr[GLITCH_ROW - 1, 0] + gyr[GLITCH_ROW + 1, 0]), rtol=1e-15)
    np.testing.assert_allclose(values[1], 0.5 * (acc[2999, 2] + acc[3001, 2]), rtol=1e-15)


def test_unpaired_keeps_spikes_far_from_the_other_imus():
    np.testing.assert_array_equal(unpaired(np.array([10, 50, 97]), np.array([12, 100])), [False, True, True])
    np.testing.assert_array_equal(unpaired(np.array([10, 50]), np.array([], dtype=int)), [True, True])
    np.testing.assert_array_equal(unpaired(np.array([10]), np.array([13]), reach=3), [False])
    assert unpaired(np.array([], dtype=int), np.array([5])).size == 0


def test_the_wider_bias_prior_is_the_noise_models():
    sigma = math.degrees(NoiseModel().gyr_bias_rad_s)
    wide = {"tauAcc": 2.0, "biasSigmaInit": sigma, "biasClip": BIAS_CLIP_STDS * sigma}
    assert widened_bias_prior({"tauAcc": 2.0}) == pytest.approx(wide)
    # The user's own prior wins; a noise-model bias within VQF's default clip widens nothing.
    assert widened_bias_prior({"biasClip": 1.0}) is None
    assert widened_bias_prior({}, dataclasses.replace(NoiseModel(), gyr_bias_rad_s=1e-4)) is None


def test_the_clip_is_reached_at_the_clip():
    clip = math.radians(2.0)
    assert bias_clipped(np.array([[0.0, -clip, 0.0]]), {})
    assert not bias_clipped(np.array([[0.0, 0.9 * clip, 0.0]]), {})
    assert bias_clipped(np.array([[0.0, 0.9 * clip, 0.0]]), {"biasClip": 1.5})


def test_a_glitch_in_one_imu_does_not_show_as_axis_wander(clean_sim):
    truth = clean_sim.truth
    clean = orientation_crosscheck(clean_sim.trial, truth.j1, truth.j2).residual_rms_deg
    gyr1 = np.array(clean_sim.trial.gyr1)
    gyr1[GLITCH_ROW, 0] += 20.0  # 0.2 rad (11 deg) of rotation in one sample at 100 Hz
    glitched = clean_sim.trial.replace(gyr1=gyr1)
    residual = orientation_crosscheck(glitched, truth.j1, truth.j2).residual_rms_deg
    # Integrated, the glitch left a residual of 1.0 deg (clean: 0.05 deg); replaced, it leaves none.
    assert residual == pytest.approx(clean, abs=0.05)
    fused = sensor_orientations(glitched)
    neighbours = 0.5 * (gyr1[GLITCH_ROW - 1, 0] + gyr1[GLITCH_ROW + 1, 0])
    assert fused.gyr1[GLITCH_ROW, 0] == pytest.approx(neighbours)


def test_a_knock_both_imus_show_is_kept_as_motion(clean_sim):
    gyr1, gyr2 = np.array(clean_sim.trial.gyr1), np.array(clean_sim.trial.gyr2)
    gyr1[GLITCH_ROW, 0] += 20.0
    gyr2[GLITCH_ROW + 1, 1] += 20.0  # within PAIRING_SAMPLES of the other IMU's spike
    fused = sensor_orientations(clean_sim.trial.replace(gyr1=gyr1, gyr2=gyr2))
    assert fused.gyr1[GLITCH_ROW, 0] == gyr1[GLITCH_ROW, 0]
    assert fused.gyr2[GLITCH_ROW + 1, 1] == gyr2[GLITCH_ROW + 1, 1]


def test_a_bias_no_rest_removed_is_absorbed_by_the_wider_prior():
    motion = make_motion("random_3d", duration_s=60.0, rest_s=0.0, seed=1)
    sensor = dataclasses.replace(
        SensorModel(), gyr1_bias_rad_s=(0.05, -0.05, 0.05), gyr2_bias_rad_s=(-0.05, 0.05, 0.05)
    )
    sim = simulate(motion, sensor=sensor, seed=1)
    j1, j2 = sim.truth.j1, sim.truth.j2
    check = orientation_crosscheck(sim.trial, j1, j2)
    assert check.bias_source == "none"
    # VQF's own prior (0.5 deg/s, clipped at 2 deg/s) cannot hold 2.9 deg/s per axis: 0.92 deg of
    # residual; fused again with the noise model's prior, 0.41 deg. Given, VQF's prior is kept.
    default_prior = OrientationOptions(vqf_params={"biasSigmaInit": 0.5, "biasClip": 2.0})
    narrow = orientation_crosscheck(sim.trial, j1, j2, options=CrossCheckOptions(orientation=default_prior))
    assert check.residual_rms_deg < 0.6 * narrow.residual_rms_deg
