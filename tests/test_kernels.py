"""The compiled (numba) kernels give the numpy passes' numbers bit for bit: whole episodes with
the kernels on and off are equal in every state, weight, reading and score."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from multiseek.belief import grid, kernels, particle
from multiseek.config import ScenarioConfig
from multiseek.sim import Simulator
from multiseek.world.dynamics import discrete_velocity

if os.environ.get("CI") == "true":  # CI installs the fast extra: a missing numba is a failure
    import numba  # noqa: F401
else:
    pytest.importorskip("numba")

CONFIGS = [
    {},
    {"n_seekers": 2, "n_targets": 2, "target_motion": "flee", "resampler": "systematic"},
    {"n_particles": 333, "target_motion": "waypoints", "dt": 0.5, "position_noise": 0.7},
    {"sensor": "fov", "motion_model": "manoeuvre", "prior_velocity": 9.0, "area_size": 120.0},
    {"resampler": "multinomial", "n_seekers": 3},  # no kernel resampler: numpy resampling
    {"resample_ess": 0.5},  # the unfused path: the predict kernel only
    {"particle_filter": "bootstrap"},  # the paper's filter (the default is rao_blackwellised)
    {"particle_filter": "bootstrap", "resample_ess": 0.5, "n_seekers": 2},
    # the regularised filter: weighted jitter moments, two velocity-noise classes, the floor
    {
        "particle_filter": "regularised",
        "motion_model": "manoeuvre",
        "resample_ess": 0.5,
        "n_targets": 2,
        "dt": 0.5,
    },
    {
        "particle_filter": "regularised",
        "n_seekers": 2,
        "outlier_probability": 0.2,
        "regularisation_bandwidth": 1.5,
    },
    {"n_particles": 100, "area_size": 60.0, "prior_velocity": 9.0, "reset_after": 1},
    # the Rao-Blackwellised filter: its velocity variances, two classes, no jitter, weighted
    {"particle_filter": "rao_blackwellised", "n_seekers": 2},
    {"particle_filter": "rao_blackwellised", "motion_model": "manoeuvre", "dt": 0.5},
    {"particle_filter": "rao_blackwellised", "rao_blackwellised_bandwidth": 0.0},
    {"particle_filter": "rao_blackwellised", "resample_ess": 0.5, "n_targets": 2},
    # its velocity box with a margin: one bound per filter, and one per velocity-noise class
    {"rao_blackwellised_box_margin": 0.5, "prior_velocity": 0.6},
    {"rao_blackwellised_box_margin": 2.0, "motion_model": "manoeuvre", "prior_velocity": 1.0},
]


@pytest.fixture
def kernels_flag():
    before = kernels.enabled()
    yield kernels.set_enabled
    kernels.set_enabled(before)


def _episode(
    config: ScenarioConfig, batch: int, steps: int, seed: int = 100, action_seed: int = 7
) -> list[dict[str, np.ndarray]]:
    """Per-step snapshots of ``batch`` environments seeded ``seed + b`` under random actions."""
    sim = Simulator(config, batch)
    sim.reset([np.random.default_rng(seed + b) for b in range(batch)])
    actions = np.random.default_rng(action_seed).integers(
        0, 13, size=(steps, batch, config.n_seekers)
    )
    out = []
    for k in range(steps):
        sim.step(discrete_velocity(actions[k]))
        out.append(
            {
                "particles": sim.belief.particles.copy(),
                "weights": sim.belief.weights.copy(),
                "estimate": sim.belief.estimate().copy(),
                "entropy": sim.entropy.copy(),
                "collision": sim.collision.copy(),
                "reward": sim.seeker_reward.copy(),
                "target_reward": sim.target_reward.copy(),
                "z": sim.measurements.copy(),
                "flags": sim.belief.reset_flags.copy(),
                "velocity_variance": sim.belief.velocity_variance.copy(),
            }
        )
    return out


def _assert_same_steps(a: list[dict[str, np.ndarray]], b: list[dict[str, np.ndarray]]) -> None:
    for step, (x, y) in enumerate(zip(a, b, strict=True)):
        for key in x:
            np.testing.assert_array_equal(x[key], y[key], err_msg=f"{key} at step {step}")


def _advance_three_steps(config: ScenarioConfig, make_rngs, kernels_flag) -> None:
    """Two filters on generators from ``make_rngs()``, three fused steps with the kernels off
    and on: the same particles."""
    states = []
    for flag in (False, True):
        kernels_flag(flag)
        belief = particle.ParticleBelief(config, 2)
        rngs = make_rngs()
        belief.initialize(rngs)
        seekers = np.array([[[100.0, 100.0, 0.0]], [[50.0, 60.0, 1.0]]])
        z = np.array([[[0.5]], [[2.0]]])
        for _ in range(3):
            belief.advance(rngs, 1.0, z, seekers, Simulator(config).sensor, 20.0)
        states.append(belief.state.copy())
    np.testing.assert_array_equal(states[0], states[1])


@pytest.mark.parametrize("kwargs", CONFIGS)
@pytest.mark.parametrize("batch", [1, 6])
def test_kernels_equal_numpy_passes_bit_for_bit(kwargs: dict, batch: int, kernels_flag) -> None:
    config = ScenarioConfig(max_steps=40, **kwargs)
    kernels_flag(False)
    reference = _episode(config, batch, 25)
    kernels_flag(True)
    assert kernels.enabled()
    compiled = _episode(config, batch, 25)
    _assert_same_steps(reference, compiled)


def test_kernel_path_with_numpys_arctan2_is_the_same(kernels_flag, monkeypatch) -> None:
    """The compiled step with numpy's arctan2 (what runs where the probe finds the kernel's
    unlike numpy's) gives the episode the compiled arctangent gives, and the numpy passes'."""
    config = ScenarioConfig(max_steps=40, n_seekers=2)
    kernels_flag(True)
    with_kernel = _episode(config, 3, 20)
    monkeypatch.setattr(kernels, "_arctan2_same", False)
    assert not kernels.arctan2_matches_numpy()
    with_numpy = _episode(config, 3, 20)
    kernels_flag(False)
    reference = _episode(config, 3, 20)
    _assert_same_steps(with_numpy, with_kernel)
    _assert_same_steps(reference, with_kernel)


def _stopping_batch(
    kernels_flag, monkeypatch, flag: bool, particle_filter: str
) -> tuple[list, dict[str, int]]:
    """Four filters, three fused steps: environment 1's readings are impossible under every
    particle (its seeker in a corner, the readings pointing out of the area) and environment
    2 has a particle on its seeker (an offset of zero, outside the compiled arctangent's
    domain); the others are ordinary. Returns each step's arrays, and (kernels on) how often
    the fused step stopped at each."""
    kernels_flag(flag)
    stops = {"domain": 0, "impossible": 0}
    outside = kernels.arctan2_outside_domain
    weights = particle.ParticleBelief._bearing_weights

    def counted_outside(*args):
        stops["domain"] += 1
        return outside(*args)

    def counted_weights(self, *args, impossible=None):
        stops["impossible"] += impossible is not None
        return weights(self, *args, impossible=impossible)

    monkeypatch.setattr(kernels, "arctan2_outside_domain", counted_outside)
    monkeypatch.setattr(particle.ParticleBelief, "_bearing_weights", counted_weights)
    # the bootstrap filter without process noise or velocity: environment 2's particle stays
    # on its seeker (the default filter's jitter moves it off)
    quiet = {"position_noise": 0.0, "velocity_noise": 0.0} if particle_filter == "bootstrap" else {}
    config = ScenarioConfig(
        n_particles=200, particle_filter=particle_filter, reset_after=2, **quiet
    )
    belief = particle.ParticleBelief(config, 4)
    rngs = [np.random.default_rng(40 + b) for b in range(4)]
    belief.initialize(rngs)
    belief.state[2:] = 0.0
    seekers = np.array(
        [[[60.0, 70.0, 0.3]], [[0.0, 0.0, 0.0]], [[80.0, 90.0, 1.0]], [[40.0, 120.0, 2.0]]]
    )
    belief.state[0, 2, 0, 7], belief.state[1, 2, 0, 7] = 80.0, 90.0
    # bearings (radians east of north, relative to the heading): environment 1's south-west
    z = np.array([[[0.5]], [[3.9]], [[2.0]], [[-1.0]]])
    sensor = Simulator(config).sensor
    out = []
    for _ in range(4):
        mass = belief.advance(rngs, 1.0, z, seekers, sensor, 20.0)
        out.append(
            {
                "state": belief.state.copy(),
                "mass": mass.copy(),
                "mean": belief.estimate().copy(),
                "entropy": belief.entropy().copy(),
                "flags": belief.reset_flags.copy(),
            }
        )
    return out, stops


@pytest.mark.parametrize("particle_filter", ["bootstrap", "rao_blackwellised"])
def test_fused_step_finishes_the_environments_it_stops_at(
    particle_filter: str, kernels_flag, monkeypatch
) -> None:
    """Where ``kernels.bearing_step`` stops at an environment (an offset outside the
    arctangent's domain; an impossible reading: the bootstrap filter re-draws at once, the
    default one after two in a row) the step finishes it and goes on with the next: every
    filter equals the numpy passes'."""
    if not (kernels.arctan2_matches_numpy() and kernels.transcendentals_match_numpy()):
        pytest.skip(
            "the fused step runs only where the kernels' arctan2 and log/exp give numpy's bits"
        )
    reference, _ = _stopping_batch(kernels_flag, monkeypatch, False, particle_filter)
    compiled, stops = _stopping_batch(kernels_flag, monkeypatch, True, particle_filter)
    assert kernels.arctan2_matches_numpy() and kernels.transcendentals_match_numpy()
    assert stops["impossible"] == 4, stops  # environment 1, every step
    flagged = [bool(r["flags"][1, 0]) for r in reference]
    if particle_filter == "bootstrap":
        assert stops["domain"] >= 1, stops
        assert flagged == [True] * 4
    else:
        assert flagged == [False, True, False, True]  # two in a row, then a re-draw
    assert not any(r["flags"][[0, 2, 3]].any() for r in reference)
    _assert_same_steps(reference, compiled)


def test_kernel_path_with_numpys_log_exp_sin_cos_is_the_same(kernels_flag, monkeypatch) -> None:
    """The compiled step with numpy's float32 ``log``, ``exp``, ``cos`` and ``sin`` (what runs
    where the probe finds the ports unlike numpy's loops) gives the episode the ports give, and
    the numpy passes', for the default filter and the paper's bootstrap filter."""
    for extra in ({"n_seekers": 2}, {"particle_filter": "bootstrap", "n_targets": 2}):
        config = ScenarioConfig(max_steps=40, **extra)
        kernels_flag(True)
        with_ports = _episode(config, 3, 20)
        monkeypatch.setattr(kernels, "_transcendentals_same", False)
        assert not kernels.transcendentals_match_numpy()
        with_numpy = _episode(config, 3, 20)
        monkeypatch.undo()
        kernels_flag(False)
        reference = _episode(config, 3, 20)
        _assert_same_steps(with_numpy, with_ports)
        _assert_same_steps(reference, with_ports)


def test_ported_log_exp_sin_cos_give_numpys_bits() -> None:
    """The compiled ports of numpy's float32 ``log``, ``exp``, ``cos`` and ``sin`` give numpy's
    bits on the inputs the filter feeds them (every Box-Muller radius and angle of 2^18 random
    words, every relative log-weight of a random sample in [-87, 0]), on the decades and
    specials around them, and on the two inputs that tell a fused quadrant from an unfused
    one; ``box_muller_transcendentals`` and ``relative_weights`` equal numpy's ufuncs on them.
    Where numpy's loops are not the AVX2 ones the probe says so and numpy runs (skipped)."""
    if not kernels.transcendentals_match_numpy():
        pytest.skip("numpy's float32 loops here are not the AVX2 ones the kernels port")
    rng = np.random.default_rng(11)
    words = rng.integers(0, 2**32, (2, 1 << 18), dtype=np.uint64).astype(np.float32)
    radius = (words[0] + np.float32(0.5)) * np.float32(2.0**-32)
    angle = words[1] * np.float32(2 * np.pi * 2.0**-32)
    bits = rng.integers(1, 0x7F800000, 1 << 16, dtype=np.int64).astype(np.int32)
    specials = np.array([0.0, -0.0, -2.0, np.inf, -np.inf, np.nan, 1e-42, 1.0], np.float32)
    witnesses = np.array([-1.0397208, 3.926991], np.float32)
    cases = {
        np.log: [radius, bits.view(np.float32), specials],
        np.exp: [rng.uniform(-87, 0, 1 << 16), rng.uniform(-110, 95, 1 << 12), specials],
        np.cos: [angle, rng.uniform(-2000, 2000, 1 << 14), witnesses, specials[5:6]],
        np.sin: [angle, rng.uniform(-2000, 2000, 1 << 14), witnesses, specials[5:6]],
    }
    compiled = kernels.get()["transcendentals"]
    with np.errstate(all="ignore"):
        for which, ufunc in enumerate(kernels.TRANSCENDENTALS):
            x = np.concatenate([np.asarray(v, np.float32) for v in [*cases[ufunc], witnesses]])
            out = np.empty_like(x)
            compiled(which, x, out)
            np.testing.assert_array_equal(out.view(np.int32), ufunc(x).view(np.int32))
    shape = (4, 1 << 12)
    r, a = radius[: shape[0] * shape[1]].reshape(shape), angle[: shape[0] * shape[1]].reshape(shape)
    r_out, a_out, cosine = r.copy(), a.copy(), np.empty(shape, np.float32)
    sine = kernels.box_muller_transcendentals(r_out, a_out, cosine)
    assert sine is a_out
    for mine, ufunc, x in ((r_out, np.log, r), (cosine, np.cos, a), (sine, np.sin, a)):
        np.testing.assert_array_equal(mine.view(np.int32), ufunc(x).view(np.int32))
    ll = rng.uniform(-120, 3, (3, 2, 2000)).astype(np.float32)
    peak = ll.max(axis=-1)
    peak[0, 0] = np.float32(-1.0)  # a row whose values lie above its peak
    expected = np.exp(np.maximum(ll - peak[..., None], np.float32(-87.0)))
    weights = kernels.relative_weights(ll, peak, np.float32(-87.0))
    assert weights is ll
    np.testing.assert_array_equal(weights.view(np.int32), expected.view(np.int32))


def test_kernels_on_threads_equal_one_thread(kernels_flag, monkeypatch) -> None:
    """Chunks of a few environments on the pool give what one thread gives."""
    kernels_flag(True)
    monkeypatch.setattr(particle, "CHUNK_PARTICLES", 2 * 2000)
    config = ScenarioConfig(max_steps=40)
    try:
        particle.set_num_threads(1)
        one = _episode(config, 9, 15)
        particle.set_num_threads(3)
        three = _episode(config, 9, 15)
    finally:
        particle.set_num_threads(2)
    _assert_same_steps(one, three)


def test_walls_reflect_in_the_kernel_as_in_numpy(kernels_flag) -> None:
    """Particles driven through the walls are reflected exactly as the numpy pass does."""
    config = ScenarioConfig(area_size=50.0, prior_velocity=20.0, n_particles=500)
    rngs = [np.random.default_rng(1), np.random.default_rng(2)]
    beliefs = []
    for flag in (False, True):
        kernels_flag(flag)
        belief = particle.ParticleBelief(config, 2)
        belief.initialize([np.random.default_rng(5), np.random.default_rng(6)])
        for _ in range(5):
            belief.predict([np.random.Generator(r.bit_generator.jumped()) for r in rngs], 1.0)
        beliefs.append(belief)
    moved = beliefs[0].state
    assert np.all((moved[:2] >= 0) & (moved[:2] <= 50.0))
    np.testing.assert_array_equal(beliefs[0].state, beliefs[1].state)


def test_describe_and_switch(kernels_flag) -> None:
    kernels_flag(False)
    assert not kernels.enabled() and kernels.describe().startswith("off")
    kernels_flag(True)
    assert kernels.enabled() and kernels.describe().startswith("numba ")


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_sequential_sum_is_the_last_running_sum_left_to_right(dtype) -> None:
    """``grid.sequential_sum`` (the reference's total, mean and entropy sums) is the last of
    ``np.add.accumulate``'s running sums, i.e. ``((a0 + a1) + a2) + ...`` in float64, the
    order of the kernels' loops, and not numpy's pairwise ``add.reduce`` where that differs."""
    rng = np.random.default_rng(0)
    differs = 0
    for n in [1, 2, 7, 8, 9, 127, 128, 129, 300, 2000, 2500]:
        a = (rng.random((3, n)) * rng.choice([1e-8, 1.0, 1e8])).astype(dtype)
        got = grid.sequential_sum(a)
        for row, value in zip(a, got, strict=True):
            running = 0.0
            for term in row.tolist():  # Python floats: float64 additions in order
                running += term
            assert value == running, (n, value, running)
        differs += int(np.any(got != np.add.reduce(a, axis=-1, dtype=np.float64)))
        np.testing.assert_array_equal(grid.sequential_sum(a, keepdims=True)[:, 0], got)
    # float64 terms: the orders differ, so the test would see a pairwise sum (float32 terms
    # of one scale sum exactly in float64 at these sizes, in any order)
    assert differs > 0 or dtype is np.float32
    assert grid.sequential_sum(np.empty((2, 0))).tolist() == [0.0, 0.0]


def test_resample_kernel_sums_in_the_defined_order(kernels_flag) -> None:
    """The resample kernel's mean and entropy of one resampled filter are the sequential sums of
    the particles it wrote (in order) and of the cells' ``c log c`` (in cell order)."""
    c = ScenarioConfig(n_particles=2000)
    b = particle.ParticleBelief(c, 1)
    rngs = [np.random.default_rng(3)]
    b.initialize(rngs)
    kernels_flag(True)
    sensor = Simulator(c).sensor
    b.advance(rngs, 1.0, np.array([[[0.5]]]), np.array([[[100.0, 100.0, 0.0]]]), sensor, 20.0)
    mean, entropy = b.estimate()[0, 0], b.entropy()[0, 0]
    state = b.state[:, 0, 0].astype(np.float64)  # (4, N), the particles the kernel wrote
    for k in range(4):
        running = 0.0
        for term in state[k].tolist():
            running += term
        assert mean[k] == running / c.n_particles
    cells = np.clip((b.state[:2, 0, 0] * np.float32(c.entropy_bins / c.area_size)), 0, None)
    idx = np.minimum(cells.astype(np.int64), c.entropy_bins - 1)
    counts = np.bincount(idx[0] * c.entropy_bins + idx[1], minlength=c.entropy_bins**2)
    running = 0.0
    for term in grid.count_log_count(c.n_particles)[counts].tolist():
        running += term
    assert entropy == running * (-1.0 / c.n_particles) + math.log(c.n_particles)


def test_kernel_draws_are_numpys_draws() -> None:
    """Words and doubles drawn through the bit generators' C interface are ``random_raw``'s and
    ``Generator.random``'s, and the generators move on as numpy's calls move them."""
    k = kernels.get()
    mine = [np.random.default_rng(s) for s in (1, 2, 3)]
    ref = [np.random.default_rng(s) for s in (1, 2, 3)]
    calls = kernels.bit_generator_calls(mine)
    assert calls is not None
    words = np.empty((3, 100), dtype=np.uint64)
    k["draw_words"](calls[0], calls[2], words)
    np.testing.assert_array_equal(words, [r.bit_generator.random_raw(100) for r in ref])
    doubles = np.empty((3, 50))
    k["draw_doubles"](calls[1], calls[2], doubles)
    np.testing.assert_array_equal(doubles, [r.random(50) for r in ref])
    np.testing.assert_array_equal([r.random() for r in mine], [r.random() for r in ref])


def test_kernel_arctan2_gives_numpys_bits() -> None:
    """``kernels.arctan2_f32`` is numpy's float32 ``arctan2`` bit for bit, over six decades,
    all quadrants, the argument reduction's bounds, and the zeros, infinities and NaN that
    the loop hands back to numpy; in place too. Where the loop is not fdlibm's (numpy's
    AVX-512 arctan2) the probe says so and numpy runs."""
    rng = np.random.default_rng(7)
    shape = (3, 5, 4001)
    y = (rng.standard_normal(shape) * 10.0 ** rng.uniform(-4, 4, shape)).astype(np.float32)
    x = (rng.standard_normal(shape) * 10.0 ** rng.uniform(-4, 4, shape)).astype(np.float32)
    bounds = np.array([0.4375, 0.6875, 1.1875, 2.4375, 2.0**25], dtype=np.float32)
    near = (bounds.view(np.int32)[:, None] + np.arange(-3, 4, dtype=np.int32)).view(np.float32)
    y[0, 0, : near.size] = 2 * near.ravel()  # |y / x| right at each bound, x = +-2
    x[0, 0, : near.size] = 2.0
    x[0, 1, : near.size] = -2.0
    y[0, 1, : near.size] = -2 * near.ravel()
    specials = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 1.0, -1.0, 1e-45], np.float32)
    pairs = np.array([(a, b) for a in specials for b in specials], dtype=np.float32)
    y[1, 0, : len(pairs)], x[1, 0, : len(pairs)] = pairs.T
    expected = np.arctan2(y, x)
    out = kernels.arctan2_f32(y, x, np.empty_like(y))
    np.testing.assert_array_equal(out.view(np.int32), expected.view(np.int32))
    in_place = y.copy()
    kernels.arctan2_f32(in_place, x, out=in_place)
    np.testing.assert_array_equal(in_place.view(np.int32), expected.view(np.int32))
    if kernels.arctan2_matches_numpy():  # the loop itself, not numpy's fallback
        finite = np.abs(x[2].ravel()) > 0
        mine = np.empty(int(finite.sum()), dtype=np.float32)
        outside = kernels.get()["arctan2_f32"](y[2].ravel()[finite], x[2].ravel()[finite], mine)
        assert outside == 0
        np.testing.assert_array_equal(mine, expected[2].ravel()[finite])


@pytest.mark.parametrize(
    "kind", [np.random.PCG64, np.random.PCG64DXSM, np.random.MT19937, np.random.Philox]
)
def test_every_numpy_bit_generator_gives_the_numpy_draws(kind, kernels_flag) -> None:
    """Generators of each numpy type step the same filter with the kernels on and off (MT19937,
    whose raw words are 32 bits, draws through numpy)."""
    if kind is np.random.MT19937:
        assert kernels.bit_generator_calls([np.random.Generator(kind(1))]) is None
    _advance_three_steps(
        ScenarioConfig(n_particles=300),
        lambda: [np.random.Generator(kind(s)) for s in (1, 2)],
        kernels_flag,
    )


def test_mixed_bit_generators_fall_back_to_numpys_draws(kernels_flag) -> None:
    """Generators of different kinds have no common C call: numpy draws, results unchanged."""
    mixed = [np.random.Generator(np.random.MT19937(1)), np.random.default_rng(2)]
    assert kernels.bit_generator_calls(mixed) is None
    _advance_three_steps(
        ScenarioConfig(n_particles=300),
        lambda: [np.random.Generator(np.random.MT19937(1)), np.random.default_rng(2)],
        kernels_flag,
    )


kernel_configs = st.fixed_dictionaries(
    {
        "n_seekers": st.integers(1, 3),
        "n_targets": st.integers(1, 2),
        "n_particles": st.integers(2, 400),
        "area_size": st.floats(30.0, 400.0),
        "target_motion": st.sampled_from(["patrol", "constant_velocity", "waypoints", "flee"]),
        "resampler": st.sampled_from(["stratified", "systematic"]),
        "motion_model": st.sampled_from(["cv", "manoeuvre"]),
        "entropy_bins": st.integers(2, 60),
        "dt": st.floats(0.1, 2.0),
        "position_noise": st.floats(0.0, 5.0),
        "velocity_noise": st.floats(0.0, 3.0),
        "prior_velocity": st.floats(0.5, 20.0),
        "bearing_sigma_deg": st.floats(0.2, 40.0),
        "safe_distance": st.floats(1.0, 60.0),
        "particle_filter": st.sampled_from(["regularised", "bootstrap", "rao_blackwellised"]),
        "regularisation_bandwidth": st.floats(0.0, 2.0),
        "rao_blackwellised_bandwidth": st.floats(0.0, 2.0),
        "rao_blackwellised_box_margin": st.floats(0.0, 3.0),
        "outlier_probability": st.floats(0.0, 0.5),
        "reset_after": st.integers(1, 4),
    }
)


@given(kwargs=kernel_configs, seed=st.integers(0, 2**31))
def test_kernels_equal_numpy_passes_on_random_configs(kwargs: dict, seed: int) -> None:
    """Property: for any config the kernels serve, the episode is the numpy passes' bit for
    bit (tiny particle counts, one-bin grids, wall bounces in small areas, zero noise)."""
    config = ScenarioConfig(max_steps=12, **kwargs)
    before = kernels.enabled()  # hypothesis runs examples outside function-scoped fixtures
    try:
        runs = []
        for flag in (False, True):
            kernels.set_enabled(flag)
            runs.append(_episode(config, 3, 10, seed=seed, action_seed=seed))
    finally:
        kernels.set_enabled(before)
    _assert_same_steps(*runs)


def test_kernels_compile_without_a_writable_cache() -> None:
    """Where numba finds no writable cache location it raises at decoration; the kernels are
    then compiled in memory (a fresh process, so that nothing is cached yet)."""
    code = """
import numba
import numpy as np
real = numba.njit
def njit(*args, **kwargs):
    if kwargs.get("cache"):
        raise RuntimeError("cannot cache function: no locator available")
    return real(*args, **kwargs)
numba.njit = njit
from multiseek.belief import kernels
from multiseek.config import ScenarioConfig
from multiseek.sim import Simulator
assert kernels.enabled(), kernels.describe()
out = []
for flag in (False, True):
    kernels.set_enabled(flag)
    sim = Simulator(ScenarioConfig(n_particles=200), 2)
    sim.reset([np.random.default_rng(1), np.random.default_rng(2)])
    sim.step(np.zeros((2, 1, 2)))
    out.append(sim.belief.state.copy())
assert np.array_equal(out[0], out[1])
print("ok")
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-2000:]
