"""Teams of seekers (issue 16): joint greedy planning, the joint MPC, the circle's phase
spread, safety from a start inside the safe distance for every model-based controller, the
deterministic MPC and the ``seeker_separation_violations`` metric."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from script_helpers import load_benchmark

from baselines.base import make
from baselines.greedy import Greedy
from baselines.mpc import MPC
from baselines.safety import Prediction
from baselines.simple import Circle
from multiseek.belief import grid
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.metrics import EpisodeMetrics, seekers_too_close, summarize_episode
from multiseek.rollout import rollout
from multiseek.views import BeliefView
from multiseek.world.dynamics import DISCRETE_VELOCITIES


def team_view(
    config: ScenarioConfig, seekers: list[list[float]], particles: np.ndarray
) -> BeliefView:
    """A view of the team at ``seekers (S, 3)`` holding the belief ``particles (N, 4)`` (one
    target, equal weights), its other fields computed from them."""
    env = MultiSeekEnv(config=config)
    env.reset(seed=0, options={"seekers": seekers})
    view = env.belief_view("seeker_0")
    p = np.asarray(particles, dtype=np.float32)[None]  # (1, N, 4)
    mean = p.mean(axis=1, dtype=np.float64)
    d = p - mean[:, None]
    cov = np.einsum("tni,tnj->tij", d, d) / p.shape[1]
    return dataclasses.replace(
        view,
        particles=p,
        weights=np.full(p.shape[:2], 1.0 / p.shape[1]),
        estimate=mean,
        covariance=cov,
        spread=np.sqrt(np.diagonal(cov, axis1=1, axis2=2)[:, :2]),
        entropy=grid.entropy(p[..., :2], None, config.area_size, config.entropy_bins),
    )


def range_unknown_north(config: ScenarioConfig) -> np.ndarray:
    """Particles due north of (100, 100): bearing known, range 30-90 m unknown."""
    rng = np.random.default_rng(0)
    n = config.n_particles
    particles = np.zeros((n, 4))
    particles[:, 0] = rng.uniform(130.0, 190.0, n)
    particles[:, 1] = rng.normal(100.0, 0.3, n)
    return particles


def velocity(action: Any) -> np.ndarray:
    """The velocity ``[north, east]`` (fraction of full speed) of a discrete or continuous
    action."""
    if np.ndim(action) == 0:  # a discrete action's index
        return np.asarray(DISCRETE_VELOCITIES[int(action)], dtype=np.float64)
    return np.asarray(action, dtype=np.float64)


def heading_east(action: int) -> float:
    """The east component of a discrete action's velocity (fraction of full speed)."""
    return float(DISCRETE_VELOCITIES[action][1])


# ------------------------------------------------------------------------------- greedy
@pytest.mark.parametrize("exact_rows", [4096, 1])  # exact over 169 joint actions; coordinate
def test_joint_greedy_spreads_the_bearings(exact_rows: int) -> None:
    """Two seekers at one point south of a belief whose range is unknown: one reading across
    the line of sight from each side tells the range best, so the pair steps across it in
    opposite directions (east and west), with no separation cost pushing them apart."""
    config = ScenarioConfig(n_seekers=2)
    view = team_view(config, [[100.0, 100.0, 0.0]] * 2, range_unknown_north(config))
    greedy = Greedy(config, seed=0, separation_weight=0.0, exact_rows=exact_rows)
    first, second = (int(a) for a in greedy.plan(view))
    assert heading_east(first) * heading_east(second) < 0, (first, second)
    # the served actions are the plan's, and each is the least cost against the other's
    assert greedy.act(np.zeros(7, np.float32), dataclasses.replace(view, seeker_index=1)) == second
    assert int(np.argmin(greedy.team_costs[0])) == first
    assert int(np.argmin(greedy.team_costs[1])) == second


def test_joint_greedy_is_the_least_joint_cost() -> None:
    """The exact plan's cost is the least over all 169 joint actions, recomputed one seeker
    at a time against each fixed action of the other on the same random numbers."""
    config = ScenarioConfig(n_seekers=2, n_particles=500)
    rng = np.random.default_rng(5)
    particles = np.zeros((500, 4))
    particles[:, :2] = rng.normal([150.0, 80.0], [12.0, 4.0], (500, 2))
    view = team_view(config, [[100.0, 100.0, 0.0], [104.0, 96.0, 1.0]], particles)
    exact = Greedy(config, seed=3)
    chosen = exact.plan(view)
    best = exact.team_costs[0, chosen[0]]
    assert best == pytest.approx(exact.team_costs[1, chosen[1]])
    table = np.empty((13, 13))
    for action in range(13):  # seeker 1's costs with seeker 0 fixed at each action in turn
        probe = Greedy(config, seed=3, exact_rows=1, sweeps=1)
        probe.plan(view)  # the same draws as `exact` (same seed, same order)
        table[action] = probe.team_costs[1] if probe.joint_action[0] == action else np.nan
    finite = table[np.isfinite(table)]
    assert finite.size >= 13 and best <= finite.min() + 1e-9


@pytest.mark.parametrize("collision_weight", [0.0, 2.0])
@pytest.mark.parametrize("horizon", [1, 2, 3])
def test_greedy_standoff_horizon_known_answer(horizon: int, collision_weight: float) -> None:
    """The stand-off term of each action: ``max(0, 1 - r / R)`` (``R`` = safe distance +
    margin = 20 m) plus ``collision_weight`` where ``r`` < 15 m (the escape rule's score), for
    a one-particle belief 12 m north of the seeker moving east at 1 m/s, averaged over the
    steps ``1 .. horizon`` with the action held (5 m a step) and the particle moving on (1 m a
    step); away from the walls, so nothing is clipped."""
    config = ScenarioConfig(n_particles=1)
    greedy = Greedy(config, seed=0, standoff_horizon=horizon)
    seeker = np.array([100.0, 100.0, 0.0])
    poses = greedy.candidate_poses(seeker)[None]  # (1, 13, 3)
    particle = np.array([[[112.0, 100.0, 0.0, 1.0]]], dtype=np.float32)  # (T, N, 4)
    predicted = greedy.motion.predict_mean(particle, config.dt)  # as _plan_team passes it
    weights = np.ones((1, 1))
    belief = Prediction(predicted, weights)
    term = greedy.safety.horizon_score(poses, belief, horizon, collision_weight)[:, 0]
    expected = np.zeros(13)
    for k in range(1, horizon + 1):
        seeker_k = seeker[:2] + k * config.seeker_speed * config.dt * DISCRETE_VELOCITIES
        target_k = np.array([112.0, 100.0 + k * 1.0])
        r = np.hypot(*(seeker_k - target_k).T)
        expected += (np.maximum(0.0, 1.0 - r / 20.0) + collision_weight * (r < 15.0)) / horizon
    np.testing.assert_allclose(term, expected, rtol=1e-6)


def test_greedy_standoff_horizon_one_is_the_one_step_planner() -> None:
    """``standoff_horizon=1`` (the default) plans exactly as the one-step planner: the same
    costs, bit for bit, as a planner built without the argument; 0 is refused by name."""
    config = ScenarioConfig(n_seekers=2, n_particles=500)
    rng = np.random.default_rng(5)
    particles = np.zeros((500, 4))
    particles[:, :2] = rng.normal([110.0, 100.0], [6.0, 3.0], (500, 2))
    particles[:, 2:] = rng.normal(0.0, 1.0, (500, 2))
    view = team_view(config, [[100.0, 100.0, 0.0], [96.0, 104.0, 1.0]], particles)
    default, one = Greedy(config, seed=3), Greedy(config, seed=3, standoff_horizon=1)
    np.testing.assert_array_equal(default.plan(view), one.plan(view))
    np.testing.assert_array_equal(default.team_costs, one.team_costs)
    longer = Greedy(config, seed=3, standoff_horizon=4)
    longer.plan(view)
    assert not np.array_equal(longer.team_costs, default.team_costs)  # the term does change
    with pytest.raises(ValueError, match="standoff_horizon"):
        Greedy(config, standoff_horizon=0)


@pytest.mark.parametrize("horizon", [1, 3])
def test_greedy_escape_rule_flies_straight_out(horizon: int) -> None:
    """A one-particle belief 4 m due north of a lone seeker in the open: every action ends
    inside the safe distance (at most 9 m from the target), so the escape rule fires and the
    seeker flies due south, the action of least stand-off term, although the entropy term
    alone would pick another one; with the rule off (``escape_mass = 1``) it does not."""
    config = ScenarioConfig(n_particles=200)
    particles = np.zeros((200, 4))
    particles[:, 0] = 104.0 + np.random.default_rng(1).normal(0.0, 0.05, 200)
    particles[:, 1] = 100.0
    view = team_view(config, [[100.0, 100.0, 0.0]], particles)
    greedy = Greedy(config, seed=0, escape_horizon=horizon)
    action = int(greedy.plan(view)[0])
    assert greedy.escaping.tolist() == [True]
    np.testing.assert_allclose(DISCRETE_VELOCITIES[action], [-1.0, 0.0], atol=1e-12)
    assert np.isfinite(greedy.team_costs[0]).sum() == 1  # the other actions are ruled out
    off = Greedy(config, seed=0, escape_mass=1.0)
    off.plan(view)
    assert off.escaping.tolist() == [False] and np.isfinite(off.team_costs[0]).all()


def test_greedy_escape_rule_leaves_a_spread_belief_alone() -> None:
    """The prior (particles over the whole area) puts little mass near any pose: no seeker
    escapes, and the plan is the rule-free planner's, bit for bit; bad settings are refused by
    name."""
    config = ScenarioConfig(n_seekers=2, n_particles=500)
    particles = np.zeros((500, 4))
    particles[:, :2] = np.random.default_rng(2).uniform(0.0, config.area_size, (500, 2))
    view = team_view(config, [[100.0, 100.0, 0.0], [100.0, 100.0, 0.0]], particles)
    default, off = Greedy(config, seed=4), Greedy(config, seed=4, escape_mass=1.0)
    np.testing.assert_array_equal(default.plan(view), off.plan(view))
    np.testing.assert_array_equal(default.team_costs, off.team_costs)
    assert not default.escaping.any()
    with pytest.raises(ValueError, match="escape_mass"):
        Greedy(config, escape_mass=1.5)
    with pytest.raises(ValueError, match="escape_horizon"):
        Greedy(config, escape_horizon=0)


def test_greedy_team_escape_plans_the_others_around_the_escaping_seeker() -> None:
    """Two seekers, one 4 m south of a tight belief (trapped) and one 40 m east of it: the
    trapped one flies due south, the other is planned jointly (a finite choice of its 13)."""
    config = ScenarioConfig(n_seekers=2, n_particles=300)
    particles = np.zeros((300, 4))
    particles[:, :2] = np.random.default_rng(3).normal([104.0, 100.0], 0.05, (300, 2))
    view = team_view(config, [[100.0, 100.0, 0.0], [104.0, 140.0, 0.0]], particles)
    greedy = Greedy(config, seed=0)
    joint = greedy.plan(view)
    assert greedy.escaping.tolist() == [True, False]
    np.testing.assert_allclose(DISCRETE_VELOCITIES[joint[0]], [-1.0, 0.0], atol=1e-12)
    assert np.isfinite(greedy.team_costs[1]).all()


# ------------------------------------------------------------------------------- circle
@pytest.mark.parametrize("mode", ["continuous", "discrete"])
def test_circle_spreads_the_team_in_phase(mode: str) -> None:
    """Two seekers orbiting one estimate settle ``pair_spacing_deg`` apart (the default, and
    60 degrees), three 120 degrees (with discrete actions too, where every move is at full
    speed or a hold)."""
    default = float(np.degrees(Circle(ScenarioConfig()).pair_spacing))
    for n_seekers, kwargs, spacing in (
        (2, {}, default),
        (2, {"pair_spacing_deg": 60.0}, 60.0),
        (3, {}, 120.0),
    ):
        config = ScenarioConfig(action_mode=mode, n_seekers=n_seekers)
        rng = np.random.default_rng(4)
        particles = np.zeros((config.n_particles, 4))
        particles[:, :2] = rng.normal([100.0, 100.0], 1.0, (config.n_particles, 2))
        circle = make("circle", config, seed=0, **kwargs)
        assert isinstance(circle, Circle)
        seekers = np.tile([[100.0, 100.0, 0.0]], (n_seekers, 1))  # all start at one point
        for step in range(150):
            view = team_view(config, seekers.tolist(), particles)
            moves = [
                velocity(
                    circle(
                        np.zeros(7, np.float32),
                        dataclasses.replace(view, seeker_index=i, step=step),
                    )
                )
                for i in range(n_seekers)
            ]
            for i, u in enumerate(moves):
                seekers[i, :2] += u * config.seeker_speed * config.dt
        angles = np.degrees(np.arctan2(seekers[:, 1] - 100.0, seekers[:, 0] - 100.0))
        gaps = np.sort(np.mod(angles - angles[0], 360.0))[1:]
        nearest = min(gaps.min(), 360.0 - gaps.max())
        assert nearest == pytest.approx(spacing, abs=10.0), angles
        radii = np.hypot(seekers[:, 0] - 100.0, seekers[:, 1] - 100.0)
        np.testing.assert_allclose(radii, circle.radius, atol=4.0)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("radius", 0.0),
        ("wall_margin", -1.0),
        ("team_speed", 1.5),
        ("phase_gain", float("nan")),
        ("exit_fraction", 1.2),
        ("pair_spacing_deg", 0.0),
        ("pair_spacing_deg", 200.0),
        ("escape_margin", -1.0),
        ("escape_team_size", 0),
        ("escape_team_size", 2.5),
    ],
)
def test_circle_rejects_bad_settings(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        Circle(ScenarioConfig(n_seekers=2), **{field: value})


@pytest.mark.parametrize("mode", ["continuous", "discrete"])
def test_circle_team_of_three_escapes_the_target(mode: str) -> None:
    """A follower of a team of three 8 m from the estimate, ahead of its slot (where phase
    keeping alone would hold it): it flies straight away from the estimate at full speed; 30 m
    out it orbits as before; in a pair the rule is off (``escape_team_size`` 3)."""
    config = ScenarioConfig(action_mode=mode, n_seekers=3)
    rng = np.random.default_rng(5)
    particles = np.zeros((config.n_particles, 4))
    particles[:, :2] = rng.normal([100.0, 100.0], 0.5, (config.n_particles, 2))
    seekers = [[130.0, 100.0, 0.0], [100.0, 108.0, 0.0], [70.0, 100.0, 0.0]]
    view = team_view(config, seekers, particles)
    circle = Circle(config, seed=0)
    u = velocity(circle(np.zeros(7, np.float32), dataclasses.replace(view, seeker_index=1)))
    away = np.array([0.0, 1.0])  # the follower is due east of the estimate
    assert np.linalg.norm(u) == pytest.approx(1.0) and u @ away > 0.85, u
    escaping = circle._escape(np.array([130.0, 100.0]), view.estimate[0, :2], 0.0)
    assert escaping is None  # the leader, 30 m out, is not escaping
    # the way out runs into the south wall: it slides east along it
    slide = circle._escape(np.array([2.0, 50.0]), np.array([10.0, 48.0]), 0.0)
    assert slide is not None and np.allclose(slide, [0.0, 1.0]), slide
    # cornered in the south-west corner: along the wall whose way ends farther from the target
    corner = circle._escape(np.array([1.0, 1.0]), np.array([10.0, 5.0]), 0.0)
    assert corner is not None and np.allclose(corner, [0.0, 1.0]), corner
    # three seekers at one point 10 m from the estimate: they escape on diverging ways
    point, estimate = np.array([110.0, 100.0]), np.array([100.0, 100.0])
    escape = circle._escape(point, estimate, 0.0)
    assert escape is not None and np.allclose(escape, [1.0, 0.0])
    together = np.tile([110.0, 100.0, 0.0], (3, 1))
    ways = [circle._apart(point, escape, together, i) for i in range(3)]
    assert all(w[0] > 0.4 for w in ways), ways  # each flies out, away from the estimate
    east = sorted(float(w[1]) for w in ways)
    assert east[0] < -0.3 and abs(east[1]) < 1e-9 and east[2] > 0.3, ways  # and apart
    pair = Circle(ScenarioConfig(action_mode=mode, n_seekers=2), seed=0)
    assert pair.escape_team_size == 3  # a pair keeps the tuned orbit: no escape at S = 2


# ------------------------------------------------------------------------------- safety
@pytest.mark.parametrize("n_seekers", [1, 2])
@pytest.mark.parametrize("name", ["greedy", "mpc", "circle"])
def test_a_seeker_inside_the_safe_distance_leaves_it(name: str, n_seekers: int) -> None:
    """A target at the centre of the area (where the prior's estimate is) and every seeker
    starting 4 m from it, twelve episodes (seeds 1-12): in the median episode the last seeker
    to leave is outside the safe distance within 7 steps, and back inside it on at most 3 of
    the 14 steps after the sixth (the belief still settling). One episode is a draw of the
    filter's noise: single greedy seekers sometimes leave after 10-11 steps, and a single MPC
    seeker, which keeps close to the estimate, is back inside on 0-14 steps (median 3, with
    the box margin 0 or 0.5); four episodes were too few for a median."""
    config = ScenarioConfig(
        n_seekers=n_seekers, target_motion="stationary", n_particles=500, max_steps=20
    )
    env = MultiSeekEnv(config=config)
    controller = make(name, config, seed=0)
    starts = [[104.0, 100.0, 0.0], [100.0, 96.0, 0.0]][:n_seekers]
    options: dict[str, Any] = {"seekers": starts, "targets": [[100.0, 100.0, 0.0, 0.0]]}
    leave, back = [], []
    for seed in range(1, 13):
        distances: list[np.ndarray] = []

        def on_step(env: MultiSeekEnv, distances: list = distances) -> None:
            distances.append(env.simulator.true_distance[0, :, 0].copy())

        rollout(
            env, dict.fromkeys(env.seekers, controller), seed=seed, options=options, on_step=on_step
        )
        inside = np.array(distances[1:]) < config.safe_distance  # (steps, S), after each step
        assert np.all(~inside.all(axis=0)), (seed, np.array(distances).round(1).T)
        leave.append(int(np.argmin(inside, axis=0).max()))  # the last seeker out
        back.append(int(inside[6:].sum(axis=0).max()))
    assert np.median(leave) <= 7, leave
    assert np.median(back) <= 3, back


# ------------------------------------------------------------------------------- mpc
def test_mpc_with_an_iteration_cap_is_deterministic() -> None:
    """No CPU-time cap: the same episode twice gives the same decisions, bit for bit, and the
    fallbacks are counted (none here; all with no iterations allowed)."""
    env = MultiSeekEnv(n_seekers=2, n_particles=500, max_steps=15)
    runs = []
    for _ in range(2):
        mpc = make("mpc", env.config, seed=0)
        assert isinstance(mpc, MPC) and mpc.max_cpu_time is None
        actions: list[np.ndarray] = []

        def policy(
            obs: np.ndarray, view: BeliefView, mpc: MPC = mpc, actions: list = actions
        ) -> Any:
            action = mpc(obs, view)
            actions.append(np.asarray(action))
            return action

        rollout(env, dict.fromkeys(env.seekers, policy), seed=3)
        assert mpc.fallbacks == 0 and mpc.decisions == env.config.max_steps
        runs.append(np.array(actions))
    np.testing.assert_array_equal(runs[0], runs[1])
    failing = make("mpc", env.config, seed=0, max_iter=0)
    assert isinstance(failing, MPC)
    rollout(env, dict.fromkeys(env.seekers, failing), seed=3)
    assert failing.fallbacks == failing.decisions == env.config.max_steps


def test_mpc_keeps_the_seekers_apart() -> None:
    """Two seekers starting at one point: the joint plan separates them by min_separation."""
    config = ScenarioConfig(n_seekers=2)
    rng = np.random.default_rng(3)
    particles = np.zeros((config.n_particles, 4))
    particles[:, :2] = rng.normal([140.0, 100.0], 2.0, (config.n_particles, 2))
    view = team_view(config, [[100.0, 100.0, 0.0]] * 2, particles)
    mpc = MPC(config, seed=0)
    mpc.plan(view)
    assert mpc.fallbacks == 0, mpc.last_status
    first, second = (mpc.planned_positions(i, view.seekers[i]) for i in range(2))
    gaps = np.linalg.norm(first - second, axis=1)
    assert gaps[-1] >= mpc.min_separation - 0.05, gaps


# ------------------------------------------------------------------------------- metric
def test_seeker_separation_violations_known_answers() -> None:
    pair = np.array(
        [
            [[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]],  # exactly 5 m: not under
            [[0.0, 0.0, 0.0], [3.0, 3.9, 0.0]],  # under 5 m
            [[10.0, 10.0, 0.0], [10.0, 10.0, 2.0]],  # one point
        ]
    )
    np.testing.assert_array_equal(seekers_too_close(pair), [False, True, True])
    three = np.array([[[0.0, 0.0, 0.0], [50.0, 0.0, 0.0], [52.0, 1.0, 0.0]]])
    assert seekers_too_close(three).tolist() == [True]  # any pair counts
    assert seekers_too_close(np.zeros((4, 1, 3))).tolist() == [False] * 4  # one seeker

    config = ScenarioConfig(n_seekers=2, max_steps=4)
    records = EpisodeMetrics(config, batch_size=1)
    for step, gap in enumerate([1.0, 6.0, 2.0, 9.0], start=1):
        seekers = np.array([[[0.0, 0.0, 0.0], [gap, 0.0, 0.0]]])
        records.record(np.array([step]), np.ones(1), np.zeros(1, bool), np.zeros(1), seekers)
    assert records.summary(0)["seeker_separation_violations"] == 0.5
    lone = summarize_episode(np.ones(3), np.zeros(3, bool), np.zeros(3), 1, 10.0)
    assert lone["seeker_separation_violations"] == 0.0


def test_the_env_reports_separation_violations() -> None:
    """Two hovering seekers at one point violate on every step; the info key carries it."""
    env = MultiSeekEnv(n_seekers=2, n_particles=200, max_steps=5)
    hover = make("hover", env.config)
    start = {"seekers": [[50.0, 50.0, 0.0], [52.0, 50.0, 0.0]]}
    episode = rollout(env, dict.fromkeys(env.seekers, hover), seed=0, options=start)
    assert episode.metrics["seeker_separation_violations"] == 1.0


def test_circle_escape_tuning_rows() -> None:
    """``benchmarks/tune_circle_escape.py``: a row per (margin, S, target) from the tuning
    seeds, ``off`` (None) the rules disabled, the markdown a line per row."""
    module = load_benchmark("tune_circle_escape")
    rows = [module.run((margin, 3, "patrol", 2)) for margin in (None, 5.0)]
    for row, margin in zip(rows, (None, 5.0), strict=True):
        assert row["escape_margin"] == margin and len(row["per_episode_settled_m"]) == 2
        assert 0.0 <= row["collision_pct"] <= row["worst_episode_collision_pct"] <= 100.0
        assert 0.0 <= row["separation_violation_pct"] <= 100.0
    table = module.markdown(rows).splitlines()
    assert (
        len(table) == 4 and "| 3 | patrol | off |" in table[2] and "| 3 | patrol | 5 |" in table[3]
    )


def test_controller_variants_pairs_each_variant_against_the_first() -> None:
    """``benchmarks/controller_variants.py``: the same seeds per variant, the paired
    difference against the first (zero for an identical variant), a markdown line each."""
    module = load_benchmark("controller_variants")
    runs = {
        name: module.run(("circle", name, settings, 1, "patrol", [10_000, 10_001]))["episodes"]
        for name, settings in (
            ("default", {}),
            ("same", {"radius": 25.0}),
            ("wide", {"radius": 35.0}),
        )
    }
    rows = module.summarize(runs)
    assert [r["variant"] for r in rows] == ["default", "same", "wide"]
    assert "diff_m" not in rows[0] and rows[1]["diff_m"] == 0.0 and rows[2]["diff_m"] != 0.0
    assert len(module.markdown(rows).splitlines()) == 5


def test_controller_variants_config_entry_sets_scenario_fields() -> None:
    """A variant's ``"config"`` entry overrides scenario fields for its episodes only (and is
    not passed to the controller)."""
    module = load_benchmark("controller_variants")
    settings = {"config": {"n_particles": 300}}
    small = module.run(("circle", "small", settings, 1, "patrol", [10_000]))["episodes"]
    default = module.run(("circle", "default", {}, 1, "patrol", [10_000]))["episodes"]
    assert settings == {"config": {"n_particles": 300}}
    assert small[0]["settled_m"] != default[0]["settled_m"]


def test_team_table_runs_either_action_mode() -> None:
    """``benchmarks/team_table.py --action-mode``: greedy tracks in both modes; a team size a
    controller cannot be built for is a row with the reason."""
    module = load_benchmark("team_table")
    out = {
        mode: module.run_episodes("greedy", "patrol", 1, [3], mode)["episodes"][0]["metrics"]
        for mode in ("discrete", "continuous")
    }
    for metrics in out.values():
        assert 0 < metrics["tracking_error_settled"] < 10
    assert "error" in module.run_episodes("mappo", "patrol", 3, [3], "continuous")


def test_team_table_writes_only_where_it_is_told(tmp_path: Path) -> None:
    """No default output (a partial run never replaces the committed docs/team.json or its
    plot); bad --seeds are argparse's one-line errors."""
    module = load_benchmark("team_table")
    base = ["--controllers", "circle", "--targets", "patrol", "--seekers", "1"]
    with pytest.raises(SystemExit):
        module.main([*base, "--seeds", "3"])  # no --json
    for seeds in ("-1", "a-b", "", "3,3", "5-2"):
        with pytest.raises(SystemExit):
            module.main([*base, "--seeds", seeds, "--json", str(tmp_path / "t.json")])
    module.main([*base, "--seeds", "3", "--json", str(tmp_path / "t.json")])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.json"]  # and no plot


def test_team_table_variants_build_the_named_settings() -> None:
    """``--variants``: a named row is its controller built with the settings (the default
    settings reproduce the plain row's episode exactly); a bad setting is that row's reason."""
    module = load_benchmark("team_table")
    plain = module.run_episodes("greedy", "patrol", 1, [3])["episodes"][0]["metrics"]
    variants = {
        "greedy_h1": {"controller": "greedy", "standoff_horizon": 1},
        "greedy_h0": {"controller": "greedy", "standoff_horizon": 0},
    }
    same = module.run_episodes("greedy_h1", "patrol", 1, [3], "discrete", variants)
    assert same["episodes"][0]["metrics"] == plain
    bad = module.run_episodes("greedy_h0", "patrol", 1, [3], "discrete", variants)
    assert "standoff_horizon" in bad["error"]


def test_trace_episode_lists_the_steps_inside_the_safe_distance(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``benchmarks/trace_episode.py``: seed 96 of the constant-velocity target starts 6.0 m
    from the seekers, so the start (step 0) is a row, and every row's least distance is under
    the 15 m safe distance."""
    module = load_benchmark("trace_episode")
    argv = ["trace_episode.py", "--controller", "circle", "--n-seekers", "2", "--seed", "96"]
    monkeypatch.setattr("sys.argv", argv)
    module.main()
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("seed 96: the target starts 6.0 m from the seekers")
    rows = [line.split(" | ") for line in lines[3:]]
    assert rows and rows[0][0] == "| 0"
    for row in rows:
        assert min(float(d) for d in row[1].split(" / ")) < 15.0


def test_team_table_merge_replaces_measured_rows_and_keeps_the_rest() -> None:
    """``--merge``: a row this run measures replaces its old one, the others stay, new ones
    are appended; another action mode or other seeds are refused."""
    module = load_benchmark("team_table")
    old = [
        {"controller": "circle", "target": "patrol", "n_seekers": 2, "settled_m": 9.0},
        {"controller": "greedy", "target": "patrol", "n_seekers": 2, "settled_m": 1.3},
    ]
    table = {"seeds": [0, 9], "action_mode": "continuous", "rows": old}
    new = [
        {"controller": "circle", "target": "patrol", "n_seekers": 2, "settled_m": 1.9},
        {"controller": "circle", "target": "patrol", "n_seekers": 3, "settled_m": 1.8},
    ]
    merged = module.merge_rows(table, new, [0, 9], "continuous")
    assert merged == [new[0], new[1], old[1]]  # by target, controller, then team size
    with pytest.raises(ValueError, match="action mode"):
        module.merge_rows(table, new, [0, 9], "discrete")
    with pytest.raises(ValueError, match="seeds"):
        module.merge_rows(table, new, [0, 99], "continuous")


def test_team_paired_differences_match_seeds() -> None:
    """``benchmarks/team_paired.py``: the mean paired difference over the shared seeds."""
    module = load_benchmark("team_paired")

    def row(controller: str, settled: list[float]) -> dict[str, Any]:
        episodes = [
            {"seed": s, "settled_m": v, "collision_rate": 0.01 * s} for s, v in enumerate(settled)
        ]
        return {
            "controller": controller,
            "target": "patrol",
            "n_seekers": 3,
            "per_episode": episodes,
        }

    document = {"rows": [row("a", [1.0, 2.0, 3.0]), row("b", [1.5, 2.0, 3.5])]}
    (out,) = module.paired_rows(document, "a", "b")
    assert out["episodes"] == 3
    assert out["settled_m"][0] == pytest.approx(-1.0 / 3)
    assert out["collision_rate"][0] == pytest.approx(0.0)
    assert module.paired_rows(document, "a", "c") == []


def test_shield_table_pairs_each_controller_with_itself_behind_the_shield() -> None:
    """``team_paired.shield_markdown``: one row per (target, S) where both ran, the collision
    shares and worst episodes unshielded -> shielded, the settled difference shielded - plain."""
    module = load_benchmark("team_paired")

    def row(controller: str, target: str, settled: list[float], worst: float) -> dict[str, Any]:
        return {
            "controller": controller,
            "target": target,
            "n_seekers": 2,
            "collision_pct": worst / 2,
            "worst_episode_collision_pct": worst,
            "per_episode": [
                {"seed": s, "settled_m": v, "collision_rate": 0.0} for s, v in enumerate(settled)
            ],
        }

    document = {
        "action_mode": "continuous",
        "rows": [
            row("circle", "constant_velocity", [2.0, 2.0], 8.0),
            row("circle+shield", "constant_velocity", [2.5, 2.1], 2.0),
            row("circle", "patrol", [1.0, 1.0], 4.0),
            row("circle+shield", "patrol", [1.0, 1.0], 0.0),
            row("greedy", "patrol", [1.0, 1.0], 0.0),  # no shielded twin: no row
        ],
    }
    lines = module.shield_markdown(document).splitlines()
    assert lines[0].startswith("| controller | actions | target | S |")
    assert len(lines) == 4  # header, rule, patrol first, then constant velocity
    assert lines[2].startswith("| circle | velocity | patrol | 2 | 2.00 -> 0.00 | 4 -> 0 | +0.000")
    assert lines[3].startswith("| circle | velocity | constant velocity | 2 | 4.00 -> 1.00 |")
    assert "| 8 -> 2 |" in lines[3]
    assert "+0.300 [" in lines[3]
