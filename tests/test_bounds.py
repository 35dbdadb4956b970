"""The posterior Cramér-Rao bound (multiseek.bounds) and the optimised floor (multiseek.floor)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from multiseek import bounds, floor
from multiseek.belief.particle import ParticleBelief
from multiseek.config import ScenarioConfig
from multiseek.world.dynamics import initial_targets
from multiseek.world.sensors import BearingSensor

CONFIG = ScenarioConfig()
SIGMA = CONFIG.bearing_sigma
ZERO_Q = np.zeros((4, 4))


def _static(seekers: np.ndarray, target: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Static seekers ``(S, 3)`` and a stationary target ``[n, e]`` over ``steps`` steps."""
    poses = np.broadcast_to(seekers, (steps, *seekers.shape)).copy()
    states = np.broadcast_to(np.array([target[0], target[1], 0.0, 0.0]), (steps, 4)).copy()
    return poses, states


def test_two_static_seekers_at_right_angles_equal_triangulation() -> None:
    """Q = 0, flat prior, one reading each: the bound is the triangulation covariance, which for
    seekers south (range r1) and west (range r2) of the target is diag((s r2)^2, (s r1)^2)."""
    target = np.array([100.0, 100.0])
    r1, r2 = 40.0, 70.0
    seekers = np.array([[100.0 - r1, 100.0, 0.0], [100.0, 100.0 - r2, 1.0]])
    poses, states = _static(seekers, target, 1)
    cov = bounds.pcrb(poses, states, CONFIG, q=ZERO_Q, j0=1e-9 * np.eye(4))
    closed = bounds.triangulation_covariance(seekers, target, SIGMA)
    np.testing.assert_allclose(closed, np.diag([(SIGMA * r2) ** 2, (SIGMA * r1) ** 2]), atol=1e-12)
    np.testing.assert_allclose(cov[-1, :2, :2], closed, rtol=1e-6, atol=1e-9)


def test_static_triangulation_accumulates_over_readings() -> None:
    """Q = 0, position flat, velocity known to be zero: K readings per seeker give the
    triangulation covariance divided by K (any geometry, here not at right angles)."""
    target = np.array([80.0, 120.0])
    seekers = np.array([[30.0, 90.0, 0.0], [110.0, 60.0, 0.0], [150.0, 170.0, 2.0]])
    steps = 25
    poses, states = _static(seekers, target, steps)
    j0 = np.diag([1e-9, 1e-9, 1e9, 1e9])
    cov = bounds.pcrb(poses, states, CONFIG, q=ZERO_Q, j0=j0)
    for k in (1, 5, steps):
        closed = bounds.triangulation_covariance(seekers, target, SIGMA, readings=k)
        np.testing.assert_allclose(cov[k - 1, :2, :2], closed, rtol=1e-6)


def test_information_form_matches_covariance_form_of_the_optimiser() -> None:
    """The CasADi objective of the floor (Riccati form, scalar updates) equals the numpy
    information recursion's settled bound on the same path, under both motion models."""
    config = CONFIG.replace(max_steps=30, settle_steps=10)
    traj = floor.target_trajectory(config, floor.patrol_initial_conditions(config)[3])
    start = np.full((1, 2), 100.0)
    path = floor.orbit_guess(config, traj, start[0], 30.0, 1)[:, None]
    for motion in bounds.MOTIONS:
        p = ca.MX.sym("p", 30, 2)
        objective = ca.Function("f", [p], [floor._settled_objective(config, [p], traj, motion)])
        value = float(objective(path[:, 0]))
        poses = floor.poses_from_path(path, start)
        expected = bounds.bound_settled(poses, traj, config, motion=motion)
        assert value == pytest.approx(expected, rel=1e-8)


def test_batched_equals_one_by_one_and_more_seekers_never_hurt() -> None:
    rng = np.random.default_rng(3)
    b, k = 3, 20
    seekers = rng.uniform(0, 200, size=(b, k, 2, 3))
    targets = np.concatenate([rng.uniform(50, 150, (b, k, 2)), rng.normal(0, 1, (b, k, 2))], -1)
    batched = bounds.pcrb(seekers, targets, CONFIG)
    for i in range(b):
        np.testing.assert_allclose(batched[i], bounds.pcrb(seekers[i], targets[i], CONFIG))
        one = bounds.pcrb(seekers[i, :, :1], targets[i], CONFIG)
        # information only adds: the two-seeker bound is below the one-seeker bound (PSD order)
        assert np.all(np.linalg.eigvalsh(one - batched[i]) > -1e-9)
    noisy = bounds.position_bound(seekers, targets, CONFIG, motion="filter")
    clean = bounds.position_bound(seekers, targets, CONFIG, motion="deterministic")
    assert np.all(clean <= noisy + 1e-12)
    per_step = bounds.position_bound(seekers, targets, CONFIG)
    # shorter than the localisation phase: the last step, as the metrics do
    np.testing.assert_allclose(bounds.bound_settled(seekers, targets, CONFIG), per_step[:, -1])
    short = CONFIG.replace(settle_steps=5)
    np.testing.assert_allclose(
        bounds.bound_settled(seekers, targets, short), per_step[:, 5:].mean(axis=1)
    )


def test_episode_hook_averages_targets_and_drops_nothing() -> None:
    rng = np.random.default_rng(4)
    k = 40
    seekers = rng.uniform(0, 200, size=(k, 1, 3))
    targets = np.concatenate([rng.uniform(50, 150, (k, 2, 2)), np.zeros((k, 2, 2))], -1)
    value = bounds.episode_bound_settled(seekers, targets, CONFIG)
    each = [float(bounds.bound_settled(seekers, targets[:, j], CONFIG)) for j in range(2)]
    assert value == pytest.approx(np.mean(each))
    assert bounds.resolve_motion(CONFIG) == "deterministic"
    assert bounds.resolve_motion(CONFIG.replace(target_motion="waypoints")) == "filter"
    with pytest.raises(ValueError, match="motion"):
        bounds.pcrb(seekers, targets[:, 0], CONFIG, motion="brownian")
    with pytest.raises(ValueError, match="episode"):
        bounds.episode_bound_settled(seekers[:, 0], targets, CONFIG)


def test_hovering_seeker_is_flagged_as_outside_the_bound_regime() -> None:
    """From a static seeker the range is never observed: the bound stays near the prior and the
    validity diagnostic says so."""
    traj = floor.target_trajectory(CONFIG, floor.patrol_initial_conditions(CONFIG)[0])
    hover = np.broadcast_to(np.array([100.0, 100.0, 0.0]), (CONFIG.max_steps, 1, 3))
    assert bounds.episode_bound_settled(hover, traj[:, None], CONFIG) > 30.0
    assert bounds.episode_bound_validity(hover, traj[:, None], CONFIG) == 0.0


def _run_filter_on_model(
    seeds: int, steps: int, seeker_range: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Truth drawn from the particle filter's own model (Gaussian prior, its process noise),
    two static seekers at right angles; the PF started from the same Gaussian prior.
    Returns the squared position errors ``(B, K)``, the trajectories, the seekers and ``J_0``."""
    config = ScenarioConfig(n_particles=2000)
    m0 = np.array([100.0, 100.0, 0.0, 0.0])
    sd0 = np.array([5.0, 5.0, 0.05, 0.05])
    rngs = [np.random.default_rng(1000 + b) for b in range(seeds)]
    truth_rngs = [np.random.default_rng(5000 + b) for b in range(seeds)]
    pf = ParticleBelief(config, seeds)
    pf.initialize(rngs)
    x = np.empty((seeds, 1, 4))
    for b in range(seeds):
        x[b, 0] = m0 + sd0 * truth_rngs[b].standard_normal(4)
        pf.state[:, b, 0] = (m0 + sd0 * rngs[b].standard_normal((config.n_particles, 4))).T
    r = seeker_range
    seekers = np.broadcast_to(
        np.array([[100.0 - r, 100.0, 0.0], [100.0, 100.0 - r, 0.0]]), (seeds, 2, 3)
    ).copy()
    sensor = BearingSensor(config.bearing_sigma)
    err2 = np.empty((seeds, steps))
    traj = np.empty((seeds, steps, 4))
    noise = np.array([config.position_noise] * 2 + [config.velocity_noise] * 2)
    for k in range(steps):
        w = np.stack([g.standard_normal(4) for g in truth_rngs]) * noise
        x[:, 0, :2] += x[:, 0, 2:] * config.dt + w[:, :2]
        x[:, 0, 2:] += w[:, 2:]
        traj[:, k] = x[:, 0]
        z = sensor.sample(rngs, seekers, x)
        pf.predict(rngs, config.dt)
        pf.update(rngs, z, seekers, sensor)
        pf.resample(rngs)
        err2[:, k] = ((pf.estimate()[:, 0, :2] - x[:, 0, :2]) ** 2).sum(-1)
    poses = np.broadcast_to(seekers[:, None], (seeds, steps, 2, 3))
    return err2, traj, poses, np.diag(1.0 / sd0**2)


def test_filter_mse_is_not_below_the_bound_and_the_particle_filter_is_near_efficient() -> None:
    """On a target that obeys the filter's model, the PF's mean squared error over many seeds is
    not below the bound (the strict Bayesian one and the mean of the per-trajectory ones, up to
    three standard errors) and within 1.5x of it."""
    seeds, steps = 300, 30
    err2, traj, poses, j0 = _run_filter_on_model(seeds, steps, 60.0)
    cov = bounds.pcrb(poses, traj, CONFIG, motion="filter", j0=j0)
    along = (cov[..., 0, 0] + cov[..., 1, 1]).mean()
    strict = bounds.expected_pcrb(poses, traj, CONFIG, motion="filter", j0=j0)
    bayes = (strict[:, 0, 0] + strict[:, 1, 1]).mean()
    per_seed = err2.mean(axis=1)
    mse = per_seed.mean()
    se = per_seed.std(ddof=1) / np.sqrt(seeds)
    assert bayes <= along + 1e-12
    assert mse >= bayes - 3 * se
    assert mse >= along - 3 * se
    assert mse <= 1.5 * along


# --------------------------------------------------------------------------- the floor
def test_patrol_initial_conditions_are_those_of_the_scenario() -> None:
    listed = {tuple(np.round(c, 9)) for c in floor.patrol_initial_conditions(CONFIG)}
    assert len(listed) == 8
    drawn = set()
    for seed in range(200):
        state, _ = initial_targets(np.random.default_rng(seed), CONFIG)
        drawn.add(tuple(np.round(state[0], 9)))
    assert drawn == listed


def test_floor_solves_a_short_horizon_within_the_constraints() -> None:
    config = CONFIG.replace(max_steps=30, settle_steps=10)
    traj = floor.target_trajectory(config, floor.patrol_initial_conditions(config)[5])
    result = floor.optimal_floor(config, traj, starts=((1.5, 1), (1.5, -1)))
    path = np.concatenate([result.start[None], result.seekers[..., :2]], axis=0)[:, 0]
    steps = np.linalg.norm(np.diff(path, axis=0), axis=-1)
    assert steps.max() <= config.seeker_speed * config.dt * (1 + 1e-6)
    distance = np.linalg.norm(result.seekers[:, 0, :2] - traj[:, :2], axis=-1)
    assert distance.min() > config.safe_distance  # held with the margin: never a collision
    assert path.min() >= -1e-6 and path.max() <= config.area_size + 1e-6
    np.testing.assert_allclose(result.start, [[100.0, 100.0]])
    # the value is the numpy bound of the returned path, and optimising helped
    recomputed = bounds.bound_settled(result.seekers, traj, config)
    assert result.value == pytest.approx(recomputed, rel=1e-12)
    assert result.value <= min(result.initial_values) + 1e-12
    hover = np.broadcast_to(np.array([100.0, 100.0, 0.0]), (30, 1, 3))
    assert result.value < bounds.bound_settled(hover, traj, config)
    # headings follow the direction of travel
    d = np.diff(path, axis=0)
    moving = np.linalg.norm(d, axis=-1) > 1e-6
    heading = np.mod(np.arctan2(d[:, 1], d[:, 0]), 2 * np.pi)
    np.testing.assert_allclose(result.seekers[moving, 0, 2], heading[moving])


def test_patrol_floor_is_the_same_for_the_eight_initial_conditions() -> None:
    config = CONFIG.replace(max_steps=30, settle_steps=10)
    result = floor.patrol_floor(config, starts=((1.5, 1),))
    assert result.per_condition.shape == (8,)
    np.testing.assert_allclose(result.per_condition, result.value, rtol=1e-9)
    assert result.value == pytest.approx(result.solved.value, rel=1e-9)


# ----------------------------------------------------------- a geometry held for ever
def test_mean_norm_known_answers() -> None:
    """``E |x|`` is ``sigma sqrt(pi / 2)`` for an isotropic Gaussian (the Rayleigh mean) and
    matches a large sample for an elongated, tilted one."""
    assert bounds.mean_norm(4.0 * np.eye(2)) == pytest.approx(2.0 * np.sqrt(np.pi / 2), rel=1e-12)
    cov = np.array([[4.0, 1.2], [1.2, 1.0]])
    sample = np.random.default_rng(0).multivariate_normal(np.zeros(2), cov, size=2_000_000)
    assert bounds.mean_norm(cov) == pytest.approx(np.linalg.norm(sample, axis=1).mean(), rel=2e-3)
    for bad in (np.eye(3), np.zeros((2, 2)), np.array([[1.0, np.nan], [np.nan, 1.0]])):
        with pytest.raises(ValueError, match="covariance"):
            bounds.mean_norm(bad)


@pytest.mark.parametrize("n_seekers", [2, 3, 4])
def test_held_geometry_limit_is_the_riccati_and_lyapunov_fixed_points(n_seekers: int) -> None:
    """The filter's covariance is the discrete algebraic Riccati equation's solution and the
    error covariance the discrete Lyapunov equation's (scipy's solvers, an independent route),
    both isotropic in position for the ring of ``ring_bearings``."""
    linalg = pytest.importorskip("scipy.linalg")
    distance = 18.0
    places = bounds.ring_offsets(n_seekers, distance)
    limit = bounds.held_geometry_limit(CONFIG, places)
    angles = bounds.ring_bearings(n_seekers)
    np.testing.assert_allclose(np.hypot(places[:, 0], places[:, 1]), distance, rtol=1e-15)
    seekers = np.zeros((n_seekers, 3))
    seekers[:, :2] = places
    h = np.zeros((n_seekers, 4))
    h[:, :2] = BearingSensor(SIGMA).jacobian(seekers, np.zeros(2))
    # the bearing of the target from a seeker at -d u(angle) is angle, its gradient u_perp / d
    np.testing.assert_allclose(
        h[:, :2], np.stack([-np.sin(angles), np.cos(angles)], axis=1) / distance, atol=1e-15
    )
    f, q = bounds.transition_matrix(CONFIG), bounds.process_noise(CONFIG)
    r = SIGMA**2 * np.eye(n_seekers)
    predicted = linalg.solve_discrete_are(f.T, h.T, q, r)
    gain = predicted @ h.T @ np.linalg.inv(h @ predicted @ h.T + r)
    posterior = (np.eye(4) - gain @ h) @ predicted
    np.testing.assert_allclose(limit.model_covariance, posterior, rtol=1e-9, atol=1e-10)
    a = (np.eye(4) - gain @ h) @ f
    error = linalg.solve_discrete_lyapunov(a, gain @ r @ gain.T)
    np.testing.assert_allclose(limit.error_covariance, error, rtol=1e-9, atol=1e-10)
    for cov in (limit.model_covariance, limit.error_covariance):
        np.testing.assert_allclose(cov[:2, :2], cov[0, 0] * np.eye(2), rtol=1e-6, atol=1e-12)
    assert limit.mean_error == pytest.approx(np.sqrt(error[0, 0] * np.pi / 2), rel=1e-9)
    # a target with no process noise is tracked better than the model fears, never perfectly
    assert 0.3 < limit.mean_error < limit.model_mean_error


def test_held_geometry_limit_falls_with_seekers_and_rises_with_distance() -> None:
    errors = {
        (s, d): bounds.held_geometry_limit(CONFIG, bounds.ring_offsets(s, d)).mean_error
        for s in (2, 3, 4)
        for d in (15.0, 20.0, 30.0)
    }
    for d in (15.0, 20.0, 30.0):
        assert errors[(2, d)] > errors[(3, d)] > errors[(4, d)]
    for s in (2, 3, 4):
        assert errors[(s, 15.0)] < errors[(s, 20.0)] < errors[(s, 30.0)]
    # less process noise in the belief, less error: the noise is what the team cannot average
    quieter = ScenarioConfig(position_noise=0.35)
    pair = bounds.ring_offsets(2, 15.0)
    assert bounds.held_geometry_limit(quieter, pair).mean_error < 0.8 * errors[(2, 15.0)]
    # the ring turned as a whole reads the same (the model is isotropic)
    turned = bounds.held_geometry_limit(CONFIG, bounds.ring_offsets(2, 15.0, turn=0.7))
    assert turned.mean_error == pytest.approx(errors[(2, 15.0)], rel=1e-9)
    assert bounds.ring_offsets(3, 20.0, turn=np.zeros(5)).shape == (5, 3, 2)


def test_the_even_spread_is_the_best_held_geometry_at_a_range() -> None:
    """At one range, no other split of the lines of sight does better than ``ring_offsets``:
    two seekers 90 degrees apart beat every other separation, and three 60 degrees apart beat
    random spreads; a seeker farther out only loses."""
    distance = 15.0

    def error(angles: list[float] | np.ndarray, ranges: float | np.ndarray = distance) -> float:
        return bounds.held_geometry_limit(CONFIG, bounds.bearing_offsets(angles, ranges)).mean_error

    even2 = bounds.held_geometry_limit(CONFIG, bounds.ring_offsets(2, distance)).mean_error
    for separation in (30, 60, 80, 100, 120, 150):
        assert error([0.0, np.radians(separation)]) > even2
    assert error([0.0, np.pi / 2], np.array([distance, 20.0])) > even2
    even3 = bounds.held_geometry_limit(CONFIG, bounds.ring_offsets(3, distance)).mean_error
    rng = np.random.default_rng(0)
    for _ in range(20):
        assert error(np.sort(rng.uniform(0.0, np.pi, 3))) >= even3 - 1e-9


def test_held_geometry_limit_checks_its_arguments() -> None:
    with pytest.raises(ValueError, match="n_seekers must be an integer >= 2"):
        bounds.ring_offsets(1, 15.0)
    with pytest.raises(ValueError, match="n_seekers must be an integer >= 2"):
        bounds.ring_bearings(True)
    for bad in (0.0, -3.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="distance must be a positive number"):
            bounds.ring_offsets(2, bad)
    for shape in [(3,), (2, 3), (0, 2)]:
        with pytest.raises(ValueError, match=r"offsets must be \(S, 2\)"):
            bounds.held_geometry_limit(CONFIG, np.ones(shape))
    with pytest.raises(ValueError, match="offsets must be finite and away from the target"):
        bounds.held_geometry_limit(CONFIG, [[0.0, 0.0], [10.0, 0.0]])
    # one seeker, or two on one line of sight, never see along it: no steady state
    for places in ([[15.0, 0.0]], [[15.0, 0.0], [-15.0, 0.0]]):
        with pytest.raises(ValueError, match="did not settle in 2000 steps"):
            bounds.held_geometry_limit(CONFIG, places, max_steps=2_000)


def test_team_limit_script_holds_the_ring_and_meets_the_linear_limit(tmp_path: Path) -> None:
    """``benchmarks/team_limit.py`` end to end on ten episodes: the oracle that holds two
    seekers 20 m from the true target, 90 degrees apart, tracks with the default particle
    filter within 10 % of ``held_geometry_limit``'s figure, on both targets."""
    out = tmp_path / "limit.json"
    root = Path(__file__).resolve().parent.parent
    result = subprocess.run(
        [
            sys.executable,
            "benchmarks/team_limit.py",
            "--seeds",
            "0-9",
            "--seekers",
            "2",
            "--distances",
            "20",
            "--position-noise",
            "1.0",
            "--json",
            str(out),
        ],
        cwd=root,  # as the docs run it: no PYTHONPATH, the installed package
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    record = json.loads(out.read_text())
    (linear,) = record["linear"]
    expected = bounds.held_geometry_limit(CONFIG, bounds.ring_offsets(2, 20.0)).mean_error
    assert linear["mean_error_m"] == pytest.approx(expected, rel=1e-12)
    assert [row["target"] for row in record["held"]] == ["patrol", "constant_velocity"]
    for row in record["held"]:
        assert len(row["per_episode_settled_m"]) == 10
        assert row["held_within_0.5m_pct"] > 95.0
        assert row["settled_m"] == pytest.approx(expected, rel=0.1)
        assert row["lost"] == 0
