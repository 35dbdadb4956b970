"""The particle filters: ``particle_filter="bootstrap"`` is the paper's filter (bit for bit the
filter before the regularised default), and the default survives a bad reading and finds a
target that jumped."""

from __future__ import annotations

import copy
import hashlib
import math

import numpy as np
import pytest

from multiseek.belief import kernels
from multiseek.belief.particle import ParticleBelief, musso_bandwidth
from multiseek.benchmark import numpy_dispatch
from multiseek.config import ScenarioConfig
from multiseek.sim import Simulator
from multiseek.world.dynamics import discrete_velocity
from multiseek.world.sensors import BearingSensor

#: sha256 of 30 steps of 2 environments (seeds 123, 124; random actions of seed 5) of the
#: particle filter as it was before the regularised default (tree 2fa2031, after the float64
#: sums took their sequential order), by numpy's SIMD dispatch of the ufuncs the filter calls
#: (``multiseek.benchmark.numpy_dispatch``): numpy's AVX-512 loops of ``log``, ``sin``,
#: ``cos``, ``exp`` and ``arctan2`` round some results differently from its AVX2 and baseline
#: loops, so the same seeds give other bits on another CPU. Each was recorded by running that
#: tree on such a machine.
BOOTSTRAP_FINGERPRINTS = {
    # Intel Xeon with AVX-512 (2026-12-14)
    "X86_V4 X86_V4 X86_V4 X86_V4 X86_V4": (
        "72fa8936b04bf18cfcf84304b7b44fad1f75742ab4b737bc9e90deba86187ba0"
    ),
    # AMD EPYC with AVX2, no AVX-512 (2026-12-22)
    "baseline(X86_V2) X86_V3 X86_V3 X86_V3 X86_V3": (
        "f07a5a338b5ba22249eb42a23164610479f61f89bf3d8b7e9dce46fd312bbd91"
    ),
}


def _fingerprint(config: ScenarioConfig) -> str:
    batch, steps = 2, 30
    sim = Simulator(config, batch)
    sim.reset([np.random.default_rng(123 + b) for b in range(batch)])
    actions = np.random.default_rng(5).integers(0, 13, size=(steps, batch, config.n_seekers))
    digest = hashlib.sha256()
    for k in range(steps):
        sim.step(discrete_velocity(actions[k]))
        snapshot = {
            "collision": sim.collision,
            "entropy": sim.entropy,
            "estimate": sim.belief.estimate(),
            "flags": sim.belief.reset_flags,
            "particles": sim.belief.particles,
            "reward": sim.seeker_reward,
            "target_reward": sim.target_reward,
            "weights": sim.belief.weights,
            "z": sim.measurements,
        }
        for key in sorted(snapshot):
            digest.update(np.ascontiguousarray(snapshot[key]).tobytes())
    return digest.hexdigest()


@pytest.mark.parametrize("compiled", [False, True])
def test_bootstrap_is_the_papers_filter_bit_for_bit(compiled: bool) -> None:
    """The bootstrap filter resamples every step with no jitter and no outlier floor, and
    re-draws at the first impossible reading: the same bits as before the default changed
    (both paths)."""
    if compiled and not kernels.available():
        pytest.skip("numba not installed")
    dispatch = numpy_dispatch()
    if dispatch not in BOOTSTRAP_FINGERPRINTS:
        pytest.skip(f"no fingerprint of the tree before recorded for numpy's dispatch {dispatch!r}")
    before = kernels.enabled()
    try:
        kernels.set_enabled(compiled)
        config = ScenarioConfig(max_steps=40, particle_filter="bootstrap")
        assert _fingerprint(config) == BOOTSTRAP_FINGERPRINTS[dispatch]
    finally:
        kernels.set_enabled(before)


def test_bootstrap_ignores_the_regularised_settings() -> None:
    config = ScenarioConfig(particle_filter="bootstrap", outlier_probability=0.3, reset_after=5)
    belief = ParticleBelief(config, 1)
    assert belief._jitter_h2 == 0.0
    assert belief._reset_after == 1
    assert belief._outlier_probability == 0.0
    default = ParticleBelief(ScenarioConfig(), 1)
    assert default.config.particle_filter == "rao_blackwellised"
    assert default._jitter_h2 == pytest.approx((0.2 * musso_bandwidth(2000)) ** 2)
    regularised = ParticleBelief(ScenarioConfig(particle_filter="regularised"), 1)
    assert regularised._jitter_h2 == pytest.approx((0.4 * musso_bandwidth(2000)) ** 2)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("particle_filter", "auxiliary"),
        ("regularisation_bandwidth", -0.1),
        ("outlier_probability", 0.6),
        ("reset_after", 0),
        ("reset_after", 2.5),
    ],
)
def test_bad_filter_settings_name_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        ScenarioConfig(**{field: value})


def test_outlier_cap_is_where_the_gaussian_meets_the_floor() -> None:
    sensor = BearingSensor(math.radians(5.0))
    cap = sensor.outlier_cap(0.01)
    r = math.sqrt(2 * cap) * sensor.sigma  # residual (radians) of the cap
    gauss = (
        0.99 * math.exp(-0.5 * (r / sensor.sigma) ** 2) / (sensor.sigma * math.sqrt(2 * math.pi))
    )
    assert gauss == pytest.approx(0.01 / (2 * math.pi))
    assert sensor.outlier_cap(0.0) == math.inf
    with pytest.raises(ValueError, match="outlier probability"):
        sensor.outlier_cap(1.0)


SEEKERS = np.array([[[20.0, 20.0, 0.0], [20.0, 180.0, 0.5]]])  # (1, S, 3): two static seekers


def _track(
    config: ScenarioConfig,
    targets: list[np.ndarray],
    corrupt: dict[int, float] | None = None,
    seed: int = 3,
) -> tuple[list[float], list[bool]]:
    """Position errors (m) and reset flags of a filter fed the readings of ``SEEKERS`` of the
    target positions ``targets[k]`` ``(2,)``; ``corrupt[k]``: radians added to both readings
    of step ``k``."""
    belief = ParticleBelief(config, 1)
    rngs = [np.random.default_rng(seed)]
    belief.initialize(rngs)
    sensor = BearingSensor(config.bearing_sigma)
    noise_rng = np.random.default_rng(seed + 1000)
    errors, flags = [], []
    for k, position in enumerate(targets):
        truth = np.array([[[*position, 0.0, 0.0]]])  # (1, T, 4)
        z = sensor.readings_from_noise(SEEKERS, truth, noise_rng.standard_normal((1, 2, 1)))
        if corrupt and k in corrupt:
            z = np.mod(z + corrupt[k], 2 * math.pi)
        belief.advance(rngs, config.dt, z, SEEKERS, sensor, config.safe_distance)
        errors.append(float(np.hypot(*(belief.estimate()[0, 0, :2] - position))))
        flags.append(bool(belief.reset_flags[0, 0]))
    return errors, flags


def test_one_reading_180_degrees_off_does_not_wipe_the_belief() -> None:
    """A filter fed one step of readings turned by 180 degrees is, three steps later, within
    twice the error of the same runs without them (mean over 12 runs; one run's error three
    steps on is a draw of the filter's own noise, which resampling re-draws), no reset is
    flagged, and the bad step moves no estimate by more than 1 m. The bootstrap filter
    re-draws from the prior at that reading and is lost by over 50 m at that step."""
    config = ScenarioConfig(n_seekers=2)
    targets = [np.array([110.0, 90.0])] * 45
    bad_step = 40
    clean_before, clean_later, hit_later = [], [], []
    for seed in range(12):
        clean, _ = _track(config, targets, seed=seed)
        hit, flags = _track(config, targets, corrupt={bad_step: math.pi}, seed=seed)
        assert hit[:bad_step] == clean[:bad_step]
        assert not any(flags)
        assert hit[bad_step] <= clean[bad_step - 1] + 1.0
        clean_before.append(clean[bad_step - 1])
        clean_later.append(clean[bad_step + 3])
        hit_later.append(hit[bad_step + 3])
    assert np.median(clean_before) < 5.0  # converged
    assert np.mean(hit_later) <= 2 * np.mean(clean_later)
    paper, paper_flags = _track(
        ScenarioConfig(n_seekers=2, particle_filter="bootstrap"),
        targets,
        corrupt={bad_step: math.pi},
    )
    assert paper_flags[bad_step]
    assert paper[bad_step] > 50.0


@pytest.mark.parametrize("particle_filter", ["rao_blackwellised", "regularised"])
@pytest.mark.parametrize("seed", [3, 4, 5])
def test_a_target_that_jumps_80_m_is_found_again_within_15_steps(
    particle_filter: str, seed: int
) -> None:
    """The belief truly wrong (the target jumped 80 m): inconsistent readings for
    ``reset_after`` steps re-draw it, flagged, and the error is under 10 m within 15 steps;
    from the fifth step on it stays within 25 m (the two static seekers are 130 m away, where
    5 degrees of bearing noise are 11 m across: a converged filter there is about 10 m off)."""
    config = ScenarioConfig(n_seekers=2, particle_filter=particle_filter)
    before, after = np.array([110.0, 90.0]), np.array([150.0, 158.0])
    assert np.hypot(*(after - before)) == pytest.approx(79.0, abs=1.0)
    jump = 40
    errors, flags = _track(config, [before] * jump + [after] * 20, seed=seed)
    assert errors[jump - 1] < 8.0
    assert not any(flags[:jump])
    assert any(flags[jump : jump + config.reset_after + 1])
    assert min(errors[jump : jump + 15]) < 10.0
    assert max(errors[jump + 5 : jump + 15]) < 25.0


def test_regularised_filter_stays_finite_and_inside_under_wild_readings() -> None:
    """Property-style: random readings (no target) every step keep the particles finite and
    in the area, the weights normalised."""
    config = ScenarioConfig(n_seekers=2, n_particles=300, motion_model="manoeuvre")
    belief = ParticleBelief(config, 3)
    rngs = [np.random.default_rng(s) for s in range(3)]
    belief.initialize(rngs)
    sensor = BearingSensor(config.bearing_sigma)
    seekers = np.repeat(SEEKERS, 3, axis=0)
    draws = np.random.default_rng(9)
    for _ in range(30):
        z = draws.uniform(0, 2 * math.pi, size=(3, 2, 1))
        belief.advance(rngs, 1.0, z, seekers, sensor, 15.0)
        assert np.all(np.isfinite(belief.state))
        assert np.all((belief.state[:2] >= 0) & (belief.state[:2] <= config.area_size))
        np.testing.assert_allclose(belief.weights.sum(axis=-1), 1.0)


def test_the_outlier_cap_is_finite_for_a_subnormal_probability() -> None:
    """Found by the kernels' property test: ``p / 2 pi`` underflows to 0 for the smallest
    positive float, so the cap takes ``log p - log 2 pi``."""
    sensor = BearingSensor(math.radians(5.0))
    cap = sensor.outlier_cap(5e-324)
    assert math.isfinite(cap) and cap > 700
    log_norm = -math.log(math.radians(5.0) * math.sqrt(2 * math.pi))
    assert sensor.outlier_cap(0.01) == log_norm + math.log1p(-0.01) - math.log(0.01 / (2 * math.pi))


@pytest.mark.parametrize("compiled", [True, False])
def test_a_missing_reading_is_skipped_not_a_reset(compiled: bool) -> None:
    """One seeker's reading not finite (NaN): the belief weighs by the others' readings
    alone, exactly as a filter of those seekers would, and nothing is re-drawn (the EKF belief
    skips it too); no finite reading at all leaves the particles to the motion model."""
    sensor = BearingSensor(math.radians(5.0))
    pair, single = ScenarioConfig(n_seekers=2), ScenarioConfig(n_seekers=1)
    seekers = np.array([[[20.0, 30.0, 0.0], [150.0, 60.0, 1.0]]])
    target = np.array([[[100.0, 120.0, 1.0, 0.0]]])
    was = kernels.enabled()
    kernels.set_enabled(compiled)
    try:
        a, b = ParticleBelief(pair, 1), ParticleBelief(single, 1)
        a.initialize([np.random.default_rng(3)])
        b.initialize([np.random.default_rng(3)])
        rng_a = [np.random.default_rng(4)]
        noise = np.random.default_rng(5)
        for _ in range(10):  # both seekers read: a converges
            z = sensor.sample(noise, seekers, target)
            a.advance(rng_a, 1.0, z, seekers, sensor, 15.0)
        b.state = a.state.copy()  # and the same generator state and velocity variances
        rng_b = [copy.deepcopy(rng_a[0])]
        b.velocity_variance[...] = a.velocity_variance
        before = a.estimate().copy()
        z = sensor.sample(noise, seekers, target)
        z[0, 0, 0] = np.nan  # seeker 0's reading missing
        a.advance(rng_a, 1.0, z, seekers, sensor, 15.0)
        b.advance(rng_b, 1.0, z[:, 1:], seekers[:, 1:], sensor, 15.0)
        assert not a.reset_flags.any()
        np.testing.assert_array_equal(a.state, b.state)
        assert np.hypot(*(a.estimate() - before)[0, 0, :2]) < 5.0
        z[:] = np.nan  # nobody reads: no reset either
        a.advance(rng_a, 1.0, z, seekers, sensor, 15.0)
        assert not a.reset_flags.any()
        assert np.hypot(*(a.estimate()[0, 0, :2] - target[0, 0, :2])) < 10.0
    finally:
        kernels.set_enabled(was)
