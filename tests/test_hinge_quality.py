"""How hinge-like is the joint: off-axis rotation, residual-to-noise ratios, verdicts, API."""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

from design.simulator import SensorModel, simulate_named
from estimation import HingeAxisError, NoiseModel, OptionsError
from estimation.geometry import axis_angle_matrix, tangent_basis
from estimation.hinge_quality_check import (
    APPROXIMATE,
    HINGE,
    NOT_HINGE,
    UNDETERMINED,
    HingeQualityOptions,
    hinge_quality,
    rice_variance,
)


@functools.cache
def _sim(name: str, seed: int = 0, mems: bool = False):
    sensor = SensorModel.typical_mems() if mems else SensorModel()
    duration_s = None if name == "static_poses" else 30.0  # eight poses need their default duration
    return simulate_named(name, seed=seed, sensor=sensor, duration_s=duration_s)


def _rotated(j: np.ndarray, angle_deg: float) -> np.ndarray:
    return axis_angle_matrix(tangent_basis(j)[:, 0], np.radians(angle_deg)) @ j


def test_rice_variance_matches_monte_carlo():
    rng = np.random.default_rng(7)
    sigma = 0.3
    for m in (0.0, 0.2, 0.5, 1.5, 10.0):
        samples = np.hypot(m + sigma * rng.standard_normal(400_000), sigma * rng.standard_normal(400_000))
        assert rice_variance(np.array([m]), sigma)[0] == pytest.approx(samples.var(), rel=0.02)
    assert rice_variance(np.array([0.0]), 1.0)[0] == pytest.approx(2.0 - np.pi / 2.0)
    assert rice_variance(np.array([1e3]), 1.0)[0] == pytest.approx(1.0)


@pytest.mark.parametrize("name", ["random_3d", "sequential_tilted", "static_poses"])
def test_exact_hinge_at_true_axes(name):
    """Noise-only data at the truth: no off-axis rotation, residuals at the white-noise level."""
    sim = _sim(name)
    quality = hinge_quality(sim.trial, sim.truth.j1, sim.truth.j2)
    assert quality.verdict == HINGE
    assert quality.off_axis_percent < 3.0
    assert quality.alignment_rms_deg < 0.5
    assert quality.gyr_residual_ratio == pytest.approx(1.0, abs=0.12)
    assert quality.acc_residual_ratio is not None
    assert quality.acc_residual_ratio == pytest.approx(1.0, abs=0.15)
    assert quality.message.startswith("behaves like a hinge")
    assert quality.bias_source == "rest"


def test_wrong_axis_is_not_hinge_like():
    sim = _sim("random_3d")
    quality = hinge_quality(sim.trial, sim.truth.j1, _rotated(sim.truth.j2, 30.0))
    assert quality.verdict == NOT_HINGE
    assert quality.off_axis_percent == pytest.approx(100.0 * np.sin(np.radians(30.0)), abs=5.0)
    assert quality.gyr_residual_ratio > 5.0
    assert quality.message.startswith("not hinge-like")


def test_slightly_wrong_axis_is_approximately_a_hinge():
    sim = _sim("sequential_tilted")
    quality = hinge_quality(sim.trial, sim.truth.j1, _rotated(sim.truth.j2, 10.0))
    assert quality.verdict == APPROXIMATE
    assert quality.off_axis_percent == pytest.approx(100.0 * np.sin(np.radians(10.0)), abs=3.0)
    assert "approximately a hinge" in quality.message and "% of the relative rotation" in quality.message


def test_realistic_sensor_with_biases():
    sim = _sim("random_3d", seed=1, mems=True)
    truth = sim.truth
    quality = hinge_quality(
        sim.trial,
        truth.j1,
        truth.j2,
        gyr1_bias_rad_s=truth.gyr1_bias_rad_s,
        gyr2_bias_rad_s=truth.gyr2_bias_rad_s,
    )
    assert quality.verdict == HINGE and quality.bias_source == "given"
    assert quality.gyr_residual_ratio == pytest.approx(1.0, abs=0.15)
    np.testing.assert_allclose(quality.gyr1_bias_rad_s, truth.gyr1_bias_rad_s)


def test_noise_model_scales_the_ratios():
    sim = _sim("random_3d")
    nominal = hinge_quality(sim.trial, sim.truth.j1, sim.truth.j2)
    loud = hinge_quality(
        sim.trial, sim.truth.j1, sim.truth.j2, noise=NoiseModel(gyr_noise_rad_s=0.01, acc_noise_m_s2=0.06)
    )
    assert loud.gyr_residual_ratio == pytest.approx(nominal.gyr_residual_ratio / 2.0, rel=0.15)
    assert loud.acc_residual_ratio == pytest.approx(nominal.acc_residual_ratio / 2.0, rel=0.15)


def test_fixed_joint_is_undetermined():
    sim = _sim("fixed")
    quality = hinge_quality(sim.trial, sim.truth.j1, sim.truth.j2)
    assert quality.verdict == UNDETERMINED and quality.off_axis_percent is None
    assert "hardly rotated" in quality.message


def test_summary_and_to_dict():
    sim = _sim("random_3d")
    quality = hinge_quality(sim.trial, sim.truth.j1, sim.truth.j2)
    text = quality.summary()
    assert text.startswith("Hinge quality: behaves like a hinge")
    assert "Off-axis relative rotation" in text and "Gyroscope residual" in text
    data = json.loads(json.dumps(quality.to_dict()))
    assert data["verdict"] == HINGE
    assert data["noise"]["gyr_noise_rad_s"] == pytest.approx(0.005)
    assert data["off_axis_rms_deg_s"] == pytest.approx(np.degrees(data["off_axis_rms_rad_s"]))
    assert isinstance(data["reasons"], list) and data["reasons"]


def test_input_validation_and_options():
    sim = _sim("random_3d")
    trial, j1, j2 = sim.trial, sim.truth.j1, sim.truth.j2
    with pytest.raises(HingeAxisError, match="estimation.Trial"):
        hinge_quality(None, j1, j2)
    with pytest.raises(HingeAxisError, match="j1 must be"):
        hinge_quality(trial, np.full(3, np.nan), j2)
    with pytest.raises(HingeAxisError, match="both"):
        hinge_quality(trial, j1, j2, gyr2_bias_rad_s=np.zeros(3))
    with pytest.raises(HingeAxisError, match="NoiseModel"):
        hinge_quality(trial, j1, j2, noise={"gyr_noise_rad_s": 0.005})
    with pytest.raises(HingeAxisError, match="HingeQualityOptions"):
        hinge_quality(trial, j1, j2, options={})
    with pytest.raises(TypeError):
        HingeQualityOptions(hinge_max_off_axis=5.0)
    with pytest.raises(OptionsError, match="approximate_max_off_axis_percent"):
        HingeQualityOptions(hinge_max_off_axis_percent=20.0, approximate_max_off_axis_percent=10.0)
    with pytest.raises(OptionsError, match="min_slow_samples"):
        HingeQualityOptions(min_slow_samples=0)
