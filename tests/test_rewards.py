"""SPEC 4 rewards with known answers: ``r_i = -(mean_j H_j + lambda * sum_j C_ij)`` for the
seekers, ``+H_j`` (or the tracking error over ``safe_distance``) for a learned target."""

from __future__ import annotations

import numpy as np
import pytest

from multiseek.config import ScenarioConfig
from multiseek.rewards import seeker_rewards, target_rewards


def test_seeker_reward_is_minus_mean_entropy_plus_weighted_collisions() -> None:
    config = ScenarioConfig(collision_weight=10.0)
    entropy = np.array([[2.0, 4.0], [1.0, 1.0]])  # (B=2, T=2) nats
    collision = np.array(  # (B=2, S=3, T=2) belief mass within safe_distance
        [
            [[0.0, 0.0], [0.1, 0.2], [1.0, 0.0]],
            [[0.5, 0.5], [0.0, 0.0], [0.0, 0.25]],
        ]
    )
    r = seeker_rewards(entropy, collision, config)
    expected = np.array(
        [
            [-(3.0 + 0.0), -(3.0 + 10.0 * 0.3), -(3.0 + 10.0 * 1.0)],
            [-(1.0 + 10.0 * 1.0), -(1.0 + 0.0), -(1.0 + 10.0 * 0.25)],
        ]
    )
    assert r.shape == (2, 3)
    np.testing.assert_allclose(r, expected, rtol=0, atol=1e-12)


def test_seeker_reward_with_the_paper_weight() -> None:
    config = ScenarioConfig()  # collision_weight 1
    r = seeker_rewards(np.array([[5.0]]), np.array([[[0.4]]]), config)
    assert r[0, 0] == pytest.approx(-5.4)


def test_target_rewards_entropy_or_tracking_error() -> None:
    entropy = np.array([[2.0, 7.0]])
    error = np.array([[30.0, 7.5]])  # m
    np.testing.assert_array_equal(target_rewards(entropy, error, ScenarioConfig()), entropy)
    config = ScenarioConfig(target_reward="tracking_error", safe_distance=15.0)
    np.testing.assert_allclose(target_rewards(entropy, error, config), [[2.0, 0.5]])


def test_sums_over_the_last_axis_are_numpys_reduction_bit_for_bit() -> None:
    """``arrays.sum_last``/``mean_last`` (the rewards' and the step summaries' sums) give
    ``np.add.reduce(x, axis=-1)`` and its ``/ count`` bit for bit: one entry (where they skip
    the reduction; -0.0 becomes +0.0 as numpy's does, NaN and denormals kept) and several."""
    from multiseek.arrays import mean_last, sum_last

    rng = np.random.default_rng(3)
    specials = np.array([-0.0, 0.0, np.nan, np.inf, -np.inf, 5e-324, -2.5, 1e300])
    for x in (
        specials.reshape(-1, 1),
        specials.reshape(2, 4, 1),
        rng.standard_normal((3, 2, 5)),
        rng.standard_normal((4, 2)).astype(np.float32),
    ):
        expected = np.add.reduce(x, axis=-1)
        for mine, reference in (
            (sum_last(x), expected),
            (mean_last(x), expected / x.shape[-1]),
        ):
            assert mine.dtype == reference.dtype and mine.shape == reference.shape
            np.testing.assert_array_equal(
                mine.view(np.uint8), np.ascontiguousarray(reference).view(np.uint8)
            )
