"""Sensitivity by the implicit function theorem against re-solves, and the block bootstrap."""

from __future__ import annotations

import dataclasses
import importlib
import json
import logging
import pathlib
import pkgutil
import subprocess
import sys
import types

import numpy as np
import pytest

from analysis.sensitivity_study import (
    PerturbationSizes,
    SensitivityArgumentError,
    block_bootstrap,
    circular_block_indices,
    delayed_trial,
    sensitivity,
)
from design.motions import make_motion
from design.simulator import Mounting, SensorModel, simulate, simulate_named
from estimation import EstimationOptions, HingeAxisError, HingeAxisProblem
from estimation.geometry import axis_angle_deg, random_rotation

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def problem() -> HingeAxisProblem:
    return HingeAxisProblem()


@pytest.fixture(scope="module")
def rich(problem):
    """Rich random 3D motion with realistic white noise (SensorModel()), seeded."""
    sim = simulate_named("random_3d", seed=1, sensor=SensorModel())
    return sim, problem.solve(sim.trial)


@pytest.fixture(scope="module")
def verified(rich, problem):
    sim, estimate = rich
    return sensitivity(sim.trial, estimate, problem=problem, n_bootstrap=None, verify=True)


@pytest.fixture(scope="module")
def noise_only(problem):
    """Rich motion whose only error is white sensor noise: sensors on the joint axis' centre."""
    rng = np.random.default_rng(2003)
    mounts = [Mounting(rotation=random_rotation(rng), lever_arm_m=np.zeros(3)) for _ in range(2)]
    motion = make_motion("random_3d", seed=3, duration_s=20.0, rest_s=3.0)
    sim = simulate(motion, mounting1=mounts[0], mounting2=mounts[1], sensor=SensorModel(), seed=3)
    return sim, problem.solve(sim.trial)


# ---------------------------------------------------------------------------------------------- derivatives
def test_table_has_every_perturbation_with_units(verified):
    names = [row.name for row in verified.derivatives]
    expected = [f"{s}_bias_{a}" for s in ("gyr1", "gyr2", "acc1", "acc2") for a in "xyz"] + ["delay"]
    assert names == expected
    units = {row.name: row.unit for row in verified.derivatives}
    assert units["gyr1_bias_x"] == "rad/s" and units["acc2_bias_z"] == "m/s^2" and units["delay"] == "ms"
    assert np.all(verified.hessian_eigenvalues > 0)
    for jac in (*verified.gyro_bias, *verified.acc_bias):
        assert jac.tangent_rad_per_unit.shape == (4, 3)
        assert jac.j1_jacobian_deg.shape == (3, 3) and jac.j2_jacobian_deg.shape == (3, 3)
        # the worst direction bounds every single axis component, the harmless one is below all
        per_axis = np.hypot(jac.j1_deg_per_unit, jac.j2_deg_per_unit)
        assert jac.harmless_deg_per_unit <= per_axis.min() + 1e-12
        assert per_axis.max() <= jac.worst_deg_per_unit + 1e-12


def test_derivatives_match_re_solves(verified):
    """Central re-solves at +-h agree with -H^-1 dg to 10 %.

    At these steps (gyroscope bias 1e-3 rad/s, accelerometer bias 1e-2 m/s^2, delay 1 ms) the response on
    rich motion is linear to a few per cent (the nonlinearity column) and the moves (1e-4 to 1e-2 deg)
    lie far above IPOPT's resolution, so the only differences left are the weights' dependence on the
    axes (the solver re-weights, the derivative holds the weights): measured 0.999-1.00.
    """
    for row in verified.derivatives:
        assert 0.9 < row.resolve_ratio_j1 < 1.1, row
        assert 0.9 < row.resolve_ratio_j2 < 1.1, row
        assert row.resolve_error < 0.1, row
    for row in verified.derivatives[:6]:
        assert row.nonlinearity < 0.15, row
    # sizes: gyroscope bias matters (tens of deg per rad/s), accelerometer bias hardly (the free offset
    # of the accelerometer residual absorbs it), one sample of delay a few tenths of a degree
    assert 5.0 < verified.derivative("gyr2_bias_y").j1_deg_per_unit < 100.0
    assert all(row.j1_deg_per_unit < 0.5 for row in verified.derivatives[6:12])
    assert 0.005 < verified.derivative("delay").j2_deg_per_unit < 0.5


def test_harmless_gyro_bias_direction_moves_the_axes_much_less(rich, problem, verified):
    """The smallest singular direction (about the sensor's own axis) barely moves the re-solved axes."""
    sim, estimate = rich
    size = 2e-3
    for index, jac in enumerate(verified.gyro_bias):
        axis = estimate.j1 if index == 0 else estimate.j2
        assert axis_angle_deg(jac.harmless_direction, axis) < 5.0
        moves = []
        # Re-solve with the data-dependent steps frozen as the derivatives assume them (cutoff, no
        # model-error estimate), so only the bias differs between the two solves.
        frozen = dataclasses.replace(
            problem.options, lowpass_hz=estimate.lowpass_hz, estimate_model_error=False
        )
        for direction in (jac.worst_direction, jac.harmless_direction):
            biases = [np.asarray(estimate.gyr1_bias_rad_s), np.asarray(estimate.gyr2_bias_rad_s)]
            base = HingeAxisProblem(
                dataclasses.replace(
                    frozen, gyr1_bias_rad_s=tuple(biases[0]), gyr2_bias_rad_s=tuple(biases[1])
                )
            ).solve(sim.trial)
            biases[index] = biases[index] - size * direction  # the data carry +size * direction
            moved = HingeAxisProblem(
                dataclasses.replace(
                    frozen, gyr1_bias_rad_s=tuple(biases[0]), gyr2_bias_rad_s=tuple(biases[1])
                )
            ).solve(sim.trial)
            moves.append(np.hypot(axis_angle_deg(moved.j1, base.j1), axis_angle_deg(moved.j2, base.j2)))
        worst, harmless = moves
        assert worst == pytest.approx(jac.worst_deg_per_unit * size, rel=0.15)
        assert harmless < 0.05 * worst


def test_sequential_motion_flags_a_nonlinear_gyro_bias_response(problem, verified):
    """At the gyroscope constraint's kink the response to 1e-3 rad/s of bias is no longer linear."""
    sim = simulate_named("sequential_tilted", seed=1, sensor=SensorModel())
    report = sensitivity(sim.trial, problem.solve(sim.trial), problem=problem, n_bootstrap=None)
    gyro_rows = report.derivatives[:6]
    assert max(row.nonlinearity for row in gyro_rows) > 0.3
    assert max(row.nonlinearity for row in verified.derivatives[:6]) < 0.15
    # a timing error is harmless when one segment moves at a time and the other is still
    assert report.derivative("delay").j1_deg_per_unit < 0.1 * verified.derivative("delay").j1_deg_per_unit


def test_crlb_scales_with_the_noise(verified):
    noise = verified.noise
    assert noise is not None
    # rich motion: the gyroscope carries the information, so the bound is about proportional to its noise
    for k in range(2):
        assert noise.gyr_elasticity[k] == pytest.approx(1.0, abs=0.15)
        assert abs(noise.acc_elasticity[k]) < 0.1
        assert noise.crlb_per_gyr_noise[k] == pytest.approx(
            noise.gyr_elasticity[k] * noise.crlb_deg[k] / noise.gyr_noise_rad_s
        )


def test_delayed_trial_shifts_imu2_by_linear_interpolation(rich):
    trial = rich[0].trial
    ramp = np.outer(trial.time_s, [0.1, -0.2, 0.3])
    base = trial.replace(gyr2=ramp)
    shifted = delayed_trial(base, 0.004)
    np.testing.assert_allclose(shifted.gyr2[10:-10], ramp[10:-10] - 0.004 * np.array([0.1, -0.2, 0.3]))
    np.testing.assert_array_equal(shifted.gyr1, base.gyr1)
    np.testing.assert_array_equal(shifted.acc1, base.acc1)


def test_circular_blocks_are_contiguous_and_wrap():
    rng = np.random.default_rng(0)
    idx = circular_block_indices(103, 10, rng)
    assert idx.shape == (103,) and idx.min() >= 0 and idx.max() < 103
    steps = np.diff(idx.reshape(-1)[:100].reshape(10, 10), axis=1) % 103
    assert np.all(steps == 1)


# ---------------------------------------------------------------------------------------------- bootstrap
@pytest.fixture(scope="module")
def bootstrapped(noise_only, problem):
    sim, estimate = noise_only
    calls = []
    report = sensitivity(
        sim.trial,
        estimate,
        problem=problem,
        n_bootstrap=40,
        block_s=2.0,
        seed=7,
        n_jobs=1,
        progress=lambda done, total: calls.append((done, total)),
    )
    return report, calls


def test_bootstrap_spread_is_near_the_crlb(bootstrapped):
    """Within a factor 2 of the Cramer-Rao bound: a rough check.

    The bound assumes the white-noise model and the estimate's weights; the replicates break both a
    little (block joins fake angular accelerations and so down-weight accelerometer samples, rest blocks
    can be drawn twice or not at all, dependence across a join is lost) and 40 replicates estimate an RMS
    to about 11 %. Measured: 0.85 (j1) and 0.98 (j2) of the bound.
    """
    boot = bootstrapped[0].bootstrap
    assert boot.n_failed == 0 and boot.n_bootstrap == 40
    for ratio in boot.ratio_to_crlb:
        assert 0.5 < ratio < 2.0
    for rms, (low, high) in (
        (boot.j1_rms_deg, boot.j1_quantiles_deg),
        (boot.j2_rms_deg, boot.j2_quantiles_deg),
    ):
        assert 0.0 <= low < high and low < rms
    # the replicates' estimator (no bias estimation, no low-pass) agrees with the estimate on all data
    assert max(boot.reference_shift_deg) < 0.2 * min(boot.j1_crlb_deg, boot.j2_crlb_deg)


@pytest.mark.slow
def test_bootstrap_spread_with_many_replicates_is_close_to_the_crlb(noise_only, problem):
    """200 replicates (RMS known to about 5 %) in all processes: within 25 % of the bound.

    Measured on this trial: 0.95 (j1) and 0.97 (j2) with 2 s blocks; over three noise-only trials and
    block lengths 1-5 s the ratio stayed within 0.77-1.37, the spread growing with the block length
    (fewer blocks per replicate).
    """
    sim, estimate = noise_only
    boot = block_bootstrap(sim.trial, estimate, problem=problem, n_bootstrap=200, block_s=2.0, seed=0)
    assert boot.n_failed == 0
    for ratio in boot.ratio_to_crlb:
        assert 0.75 < ratio < 1.33
    for rms, std in zip((boot.j1_rms_deg, boot.j2_rms_deg), boot.reference_std_deg, strict=True):
        assert 0.75 < rms / std < 1.33


def test_bootstrap_progress_and_logging(noise_only, problem, bootstrapped, caplog):
    calls = bootstrapped[1]
    assert calls == [(k, 40) for k in range(1, 41)]
    sim, estimate = noise_only
    with caplog.at_level(logging.INFO, logger="analysis.sensitivity"):
        block_bootstrap(sim.trial, estimate, problem=problem, n_bootstrap=20, n_jobs=1, seed=1)
    progress_lines = [r for r in caplog.records if r.name == "analysis.sensitivity" and "of 20" in r.message]
    assert 8 <= len(progress_lines) <= 11


def test_bootstrap_is_deterministic_and_independent_of_n_jobs(noise_only, problem, bootstrapped):
    sim, estimate = noise_only
    full = bootstrapped[0].bootstrap
    # replicate i draws from SeedSequence(seed).spawn(n)[i], so a shorter run repeats the first replicates
    serial = block_bootstrap(sim.trial, estimate, problem=problem, n_bootstrap=6, seed=7, n_jobs=1)
    parallel = block_bootstrap(sim.trial, estimate, problem=problem, n_bootstrap=6, seed=7, n_jobs=2)
    assert parallel.n_jobs == 2
    np.testing.assert_array_equal(serial.j1_deviation_deg, parallel.j1_deviation_deg)
    np.testing.assert_array_equal(serial.j2_deviation_deg, parallel.j2_deviation_deg)
    np.testing.assert_array_equal(serial.j1_deviation_deg, full.j1_deviation_deg[:6])
    other = block_bootstrap(sim.trial, estimate, problem=problem, n_bootstrap=6, seed=8, n_jobs=1)
    assert not np.array_equal(other.j1_deviation_deg, serial.j1_deviation_deg)


def test_summary_and_json(bootstrapped, verified):
    for report in (bootstrapped[0], verified):
        text = report.summary()
        assert "gyr1_bias_x" in text and "delay" in text and "Cramer-Rao" in text
        data = json.loads(json.dumps(report.to_dict()))
        assert len(data["derivatives"]) == 13
    assert "re-solve" in verified.summary() and verified.to_dict()["bootstrap"] is None
    assert "Block bootstrap (circular block bootstrap" in bootstrapped[0].summary()
    assert bootstrapped[0].to_dict()["bootstrap"]["n_bootstrap"] == 40


# ---------------------------------------------------------------------------------------------- arguments
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_bootstrap": 0}, "n_bootstrap"),
        ({"n_bootstrap": 2.5}, "n_bootstrap"),
        ({"block_s": 0.0}, "block_s"),
        ({"block_s": -1.0}, "block_s"),
        ({"block_s": float("nan")}, "block_s"),
        ({"block_s": 1e4}, "block_s"),
        ({"block_s": 1e-4}, "block_s"),
        ({"n_jobs": 0}, "n_jobs"),
        ({"seed": -1}, "seed"),
        ({"progress": 3}, "progress"),
        ({"verify": "yes"}, "verify"),
        ({"sizes": {"gyr_bias_rad_s": 1e-3}}, "sizes"),
        ({"options": EstimationOptions(), "problem": HingeAxisProblem()}, "problem or options"),
        ({"options": {"lowpass_hz": None}}, "options"),
    ],
)
def test_bad_arguments_raise_typed_errors_naming_them(rich, kwargs, name):
    sim, estimate = rich
    with pytest.raises(SensitivityArgumentError, match=name) as info:
        sensitivity(sim.trial, estimate, **kwargs)
    assert isinstance(info.value, HingeAxisError) and isinstance(info.value, ValueError)


def test_bad_arguments_of_block_bootstrap_and_sizes(rich):
    sim, estimate = rich
    with pytest.raises(SensitivityArgumentError, match="longer than the trial"):
        block_bootstrap(sim.trial, estimate, block_s=sim.trial.duration_s + 1.0)
    with pytest.raises(SensitivityArgumentError, match="n_bootstrap"):
        block_bootstrap(sim.trial, estimate, n_bootstrap=0)
    with pytest.raises(SensitivityArgumentError, match="trial"):
        sensitivity(sim.trial.acc1, estimate)
    with pytest.raises(SensitivityArgumentError, match="estimate"):
        sensitivity(sim.trial, estimate.to_dict())
    with pytest.raises(SensitivityArgumentError, match="PerturbationSizes.delay_s"):
        PerturbationSizes(delay_s=0.0)


def test_the_package_attribute_is_the_function_and_the_module_has_its_own_name():
    """``analysis.sensitivity`` is the public function; its module is ``analysis.sensitivity_study``.

    A module ``analysis/sensitivity.py`` would share the function's name: ``import analysis.sensitivity
    as m`` then gave the function, and ``analysis.sensitivity`` the function or the module depending
    on the import order.
    """
    import analysis

    module = importlib.import_module("analysis.sensitivity_study")
    assert isinstance(module, types.ModuleType)
    assert module.sensitivity.__module__ == "analysis.sensitivity_study"
    assert analysis.sensitivity is module.sensitivity is sensitivity
    assert callable(analysis.sensitivity) and not isinstance(analysis.sensitivity, types.ModuleType)
    # The package's own directory, not find_spec: an editable install of another checkout would
    # answer for a module that this one no longer has.
    assert "sensitivity" not in {m.name for m in pkgutil.iter_modules(analysis.__path__)}


def test_the_function_survives_any_import_order():
    """A fresh interpreter that imports the module first still finds the function on the package."""
    code = (
        "import types\n"
        "import analysis.sensitivity_study as m\n"
        "import analysis\n"
        "from analysis import sensitivity\n"
        "assert analysis.sensitivity is m.sensitivity is sensitivity\n"
        "assert not isinstance(analysis.sensitivity, types.ModuleType)\n"
        "print(analysis.sensitivity.__module__)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert done.stdout.strip() == "analysis.sensitivity_study"
