"""The VQF orientations are kept as quaternions; rotation matrices are built a block of samples at a time.

Block-wise results equal those of the whole arrays bit for bit, and no (N, 3, 3) array is allocated.
"""

from __future__ import annotations

import functools
import importlib
import math
import tracemalloc

import numpy as np
import pytest

from design.simulator import SensorModel, simulate_named
from estimation.geometry import quat_to_matrix
from estimation.orientation_hinge import OrientationHinge, _rotate_z, fit_orientation_hinge
from estimation.sensor_orientations import SensorOrientations, sensor_orientations

_MODULE = importlib.import_module("estimation.sensor_orientations")


@functools.cache
def _fused():
    trial = simulate_named("random_3d", seed=2, sensor=SensorModel.typical_mems(), duration_s=30.0).trial
    orient = sensor_orientations(trial, gyr1_bias_rad_s=np.zeros(3), gyr2_bias_rad_s=np.zeros(3))
    return orient, fit_orientation_hinge(orient)


def test_orientations_are_quaternions_and_rotations_match_them():
    orient, _ = _fused()
    n = orient.time_s.size
    assert orient.quat1.shape == orient.quat2.shape == (n, 4)
    assert not orient.quat2.flags.writeable
    np.testing.assert_array_equal(orient.rot1, quat_to_matrix(orient.quat1))
    assert not orient.rot2.flags.writeable
    index = np.arange(0, n, 7)
    rot1, rot2 = orient.rotations(index)
    np.testing.assert_array_equal(rot1, orient.rot1[index])
    np.testing.assert_array_equal(rot2, orient.rot2[index])


def test_block_wise_results_equal_the_whole_array_formulas(monkeypatch):
    """Blocks of 512 samples (several, the last one partial) give the numbers of the whole arrays."""
    orient, hinge = _fused()
    rot1, rot2, heading = orient.rot1, orient.rot2, hinge.heading_rad
    c, s = np.cos(heading), np.sin(heading)
    rz_t = np.zeros((c.size, 3, 3))
    rz_t[:, 0, 0], rz_t[:, 0, 1], rz_t[:, 1, 0], rz_t[:, 1, 1], rz_t[:, 2, 2] = c, s, -s, c, 1.0
    whole_rotation = np.einsum("nji,njk,nkl->nil", rot2, rz_t, rot1)
    world = np.einsum("nij,nj->ni", rot1, orient.gyr1)
    whole_rates = np.einsum("nji,nj->ni", rot2, _rotate_z(world, -heading))
    chord = rot1 @ hinge.j1 - _rotate_z(rot2 @ hinge.j2, heading)
    whole_rms = math.sqrt(float(np.mean(np.einsum("ij,ij->i", chord, chord))))
    whole_alignment = math.degrees(2.0 * math.asin(min(1.0, whole_rms / 2.0)))

    monkeypatch.setattr(_MODULE, "CHUNK_SAMPLES", 512)
    blocks = list(orient.rotation_chunks())
    assert len(blocks) > 2 and blocks[-1][0].stop == heading.size
    np.testing.assert_array_equal(hinge.relative_rotation(orient), whole_rotation)
    np.testing.assert_array_equal(hinge.relative_rates(orient, orient.gyr1), whole_rates)
    assert hinge.alignment_rms_deg(orient, hinge.j1, hinge.j2) == whole_alignment


def test_full_length_products_allocate_no_rotation_matrices(monkeypatch):
    """On 2e5 samples the relative rates allocate their (N, 3) result and a block's worth besides;
    one (N, 3, 3) array alone would take 14.4 MB."""
    n, block = 200_000, 4096
    rng = np.random.default_rng(0)
    quats = rng.standard_normal((2, n, 4))
    quats /= np.linalg.norm(quats, axis=2, keepdims=True)
    orient = SensorOrientations(
        quat1=quats[0],
        quat2=quats[1],
        gyr1=rng.standard_normal((n, 3)),
        gyr2=rng.standard_normal((n, 3)),
        vqf_bias1_rad_s=np.zeros(3),
        vqf_bias2_rad_s=np.zeros(3),
        time_s=np.arange(n) / 100.0,
    )
    axis = np.array([0.0, 0.6, 0.8])
    hinge = OrientationHinge(
        j1=axis, j2=axis, heading_rad=rng.uniform(-np.pi, np.pi, n), residual_rms_deg=0.0,
        joint_angle_range_deg=0.0, n_samples_used=n, _lsq=None, _thin=None, _basis=None,
    )  # fmt: skip
    monkeypatch.setattr(_MODULE, "CHUNK_SAMPLES", block)
    allowance = 80 * block * 8  # a block's rotation matrices and other temporaries (about 1.5 MB), generously
    tracemalloc.start()
    try:
        hinge.relative_rates(orient, orient.gyr1)
        _, peak_rates = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        hinge.alignment_rms_deg(orient, axis, axis)
        _, peak_alignment = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak_rates < n * 3 * 8 + allowance
    assert peak_alignment < n * 8 + allowance
    assert max(peak_rates, peak_alignment) < n * 9 * 8 / 2


@pytest.mark.parametrize("name", ["rot1", "rot2"])
def test_whole_trial_rotations_are_built_on_request(name):
    orient, _ = _fused()
    first, second = getattr(orient, name), getattr(orient, name)
    assert first is not second  # not stored
    np.testing.assert_array_equal(first, second)
