"""Every seeded entry point of the design layer takes an integer seed >= 0 and says so otherwise."""

from __future__ import annotations

import numpy as np
import pytest

from design import example_protocol, make_motion, random_mounting, simulate_named
from design.primitives import SequentialRotation
from estimation import OptionsError


@pytest.mark.parametrize("seed", [1.5, "3", None, -1, True])
def test_simulate_named_rejects_a_bad_seed_with_a_typed_error(seed):
    with pytest.raises(OptionsError, match="seed must be an integer >= 0") as info:
        simulate_named("random_3d", seed=seed, duration_s=2.0, rest_s=1.0)
    assert repr(seed) in str(info.value)


def test_none_is_refused_with_the_reason():
    with pytest.raises(OptionsError, match="the same seed gives the same output"):
        make_motion("random_3d", seed=None)


def test_numpy_integers_are_seeds_and_give_the_same_output():
    a = simulate_named("random_3d", seed=np.int64(4), duration_s=2.0, rest_s=1.0).trial
    b = simulate_named("random_3d", seed=4, duration_s=2.0, rest_s=1.0).trial
    np.testing.assert_array_equal(a.gyr1, b.gyr1)
    np.testing.assert_array_equal(a.acc2, b.acc2)


def test_protocols_and_primitives_check_their_seeds():
    with pytest.raises(OptionsError, match="Protocol.to_motion: seed"):
        example_protocol().to_motion(seed=-1)
    with pytest.raises(OptionsError, match="SequentialRotation.to_motion: seed"):
        SequentialRotation(moving_segment=1).to_motion(seed=2.0)


def test_random_mounting_needs_a_generator():
    with pytest.raises(OptionsError, match="default_rng"):
        random_mounting(5)
    assert random_mounting(np.random.default_rng(5)).rotation.shape == (3, 3)
