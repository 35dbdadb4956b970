"""Property tests (hypothesis) of the small pieces every step uses: angle wrapping, the walls
(the belief's reflection, the true targets' bounce and clip) and the resamplers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from multiseek.belief import resampling
from multiseek.config import ScenarioConfig
from multiseek.world import dynamics
from multiseek.world.motion import reflect_at_walls
from multiseek.world.sensors import BearingSensor, wrap_2pi, wrap_pi

TWO_PI = 2 * math.pi
angles = st.floats(-1e4, 1e4, allow_nan=False)
areas = st.sampled_from([200.0, 37.5, 5.0])


@given(angle=angles)
def test_wrapped_angles_lie_in_their_interval_and_keep_the_angle(angle: float) -> None:
    """``wrap_2pi`` in ``[0, 2 pi)``, ``wrap_pi`` in ``[-pi, pi]`` (``pi`` only where
    ``np.mod`` rounds up to ``2 pi``), both congruent to the angle modulo ``2 pi``."""
    a = np.array([angle])
    two, half = float(wrap_2pi(a)[0]), float(wrap_pi(a)[0])
    assert 0.0 <= two < TWO_PI
    assert -math.pi <= half <= math.pi
    for wrapped in (two, half):
        turns = (angle - wrapped) / TWO_PI
        assert abs(turns - round(turns)) < 1e-9 * max(1.0, abs(angle))


@given(
    area=areas,
    positions=hnp.arrays(np.float64, (6, 2), elements=st.floats(-0.99, 1.99)),
    velocities=hnp.arrays(np.float64, (6, 2), elements=st.floats(-3.0, 3.0)),
)
def test_the_reflection_keeps_positions_inside_and_speeds(
    area: float, positions: np.ndarray, velocities: np.ndarray
) -> None:
    """Positions up to one area outside end in ``[0, area]``, each velocity component keeps
    its size (its sign flips exactly where the position was outside), and a position that was
    inside is unchanged bit for bit."""
    pos, vel = positions * area, velocities.copy()
    before_pos, before_vel = pos.copy(), vel.copy()
    reflect_at_walls(pos, vel, area)
    assert np.all((pos >= 0.0) & (pos <= area))
    np.testing.assert_array_equal(np.abs(vel), np.abs(before_vel))
    outside = (before_pos < 0) | (before_pos > area)
    np.testing.assert_array_equal(vel, np.where(outside, -before_vel, before_vel))
    np.testing.assert_array_equal(pos[~outside], before_pos[~outside])


@given(
    area=areas,
    fractions=hnp.arrays(np.float64, (3, 2, 2), elements=st.floats(0.0, 1.0)),
    velocities=hnp.arrays(np.float64, (3, 2, 2), elements=st.floats(-20.0, 20.0)),
    dt=st.sampled_from([1.0, 0.5, 2.0]),
    clip=st.booleans(),
)
def test_true_targets_stay_in_the_area(
    area: float, fractions: np.ndarray, velocities: np.ndarray, dt: float, clip: bool
) -> None:
    """``move_targets``: every target ends inside the area. Bounced (scripted), a velocity
    component keeps its size; clipped (learned), an axis that stayed inside flew the given
    velocity, and a clipped one the distance it had to the wall (``(new - old) / dt``)."""
    config = ScenarioConfig(area_size=area, patrol_margin=area / 4, dt=dt, n_targets=2)
    targets = np.zeros((3, 2, 4))
    targets[..., :2] = fractions * area
    moved = dynamics.move_targets(targets, velocities, config, clip=clip)
    assert np.all((moved[..., :2] >= 0.0) & (moved[..., :2] <= area))
    if clip:
        free = targets[..., :2] + velocities * dt
        inside = (free >= 0.0) & (free <= area)
        np.testing.assert_array_equal(moved[..., 2:][inside], velocities[inside])
        flown = (moved[..., :2] - targets[..., :2]) / dt
        np.testing.assert_allclose(moved[..., 2:], flown, atol=1e-9)
    else:
        np.testing.assert_array_equal(np.abs(moved[..., 2:]), np.abs(velocities))


@settings(max_examples=50)
@given(
    sn=st.floats(0.0, 200.0),
    se=st.floats(0.0, 200.0),
    heading=st.floats(0.0, TWO_PI, exclude_max=True),
    bearing=st.floats(0.0, TWO_PI, exclude_max=True),
    distance=st.floats(1.0, 150.0),
)
def test_a_noiseless_reading_is_the_bearing_less_the_heading(
    sn: float, se: float, heading: float, bearing: float, distance: float
) -> None:
    """SPEC 2: a target ``distance`` m away on bearing ``b`` (east of north) reads
    ``b - heading`` in ``[0, 2 pi)`` with no noise, from any seeker pose."""
    seekers = np.array([[[sn, se, heading]]])
    targets = np.array([[[sn + distance * math.cos(bearing), se + distance * math.sin(bearing)]]])
    reading = BearingSensor(math.radians(5)).readings_from_noise(
        seekers, targets, np.zeros((1, 1, 1))
    )[0, 0, 0]
    assert 0.0 <= reading < TWO_PI
    offset = (reading - (bearing - heading)) / TWO_PI
    assert abs(offset - round(offset)) < 1e-9


weights_rows = hnp.arrays(
    np.float64, st.tuples(st.integers(1, 3), st.integers(1, 60)), elements=st.floats(0.0, 1.0)
).filter(lambda w: bool(np.all(w.sum(axis=-1) > 1e-3)))


@pytest.mark.parametrize("name", ["stratified", "systematic", "multinomial", "residual"])
@given(weights=weights_rows, seed=st.integers(0, 2**32 - 1))
def test_resamplers_return_n_indices_of_particles_with_weight(
    name: str, weights: np.ndarray, seed: int
) -> None:
    """Every resampler returns ``N`` indices per row, each of a particle of positive weight;
    the low-variance ones copy each particle within one (systematic), or two (stratified), of
    its expected ``N w_i`` times, and residual at least ``floor(N w_i)`` times."""
    resample = getattr(resampling, name)
    idx = np.asarray(resample(weights, np.random.default_rng(seed)))
    n = weights.shape[-1]
    assert idx.shape == weights.shape
    assert np.all((idx >= 0) & (idx < n))
    normalised = weights / weights.sum(axis=-1, keepdims=True)
    for row, w in zip(idx, normalised, strict=True):
        assert np.all(w[row] > 0)
        counts = np.bincount(row, minlength=n)
        expected = n * w
        if name == "systematic":
            assert np.all(np.abs(counts - expected) < 1 + 1e-9)
        elif name == "stratified":
            assert np.all(np.abs(counts - expected) < 2 + 1e-9)
        elif name == "residual":
            assert np.all(counts >= np.floor(expected + 1e-9) - 0)


@pytest.mark.parametrize("n", [3, 49, 2000])
def test_residual_copies_equal_weights_once_each(n: int) -> None:
    """Equal weights ``1 / N``: each particle once, no draw left to chance (``N w_i`` is just
    under 1 in floating point for N = 49, which a plain floor made zero copies)."""
    weights = np.full((2, n), 1.0 / n)
    idx = resampling.residual(weights, np.random.default_rng(0))
    np.testing.assert_array_equal(idx, np.tile(np.arange(n), (2, 1)))
