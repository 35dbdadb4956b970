"""The model-based controllers (SPEC 6): hover, random, circle, greedy and mpc.

Each runs full episodes in every action mode it supports with one and two seekers; the MPC
solves from a cold start, survives solver failures through its fallback and keeps its own plan
outside the stand-off circle; greedy prefers to cross a line of sight over flying along it.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from baselines.base import make
from baselines.greedy import Greedy
from baselines.mpc import MPC
from multiseek.belief import grid
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout
from multiseek.views import BeliefView

CONTROLLERS = ("hover", "random", "circle", "greedy", "mpc")


# full episodes on a lighter scene (fewer particles, shorter episodes) to keep the suite fast
FAST: dict[str, Any] = {"n_particles": 500, "max_steps": 40}


@pytest.mark.parametrize("n_seekers", [1, 2])
@pytest.mark.parametrize("mode", ["discrete", "continuous"])
@pytest.mark.parametrize("name", CONTROLLERS)
def test_full_episode_in_every_mode(name: str, mode: str, n_seekers: int) -> None:
    env = MultiSeekEnv(action_mode=mode, n_seekers=n_seekers, **FAST)
    controller = make(name, env.config, seed=0)
    assert mode in controller.action_modes
    actions: list[object] = []

    def policy(obs: np.ndarray, view: BeliefView) -> object:
        action = controller(obs, view)
        assert env.action_space(env.seekers[view.seeker_index]).contains(action), action
        actions.append(action)
        return action

    episode = rollout(env, dict.fromkeys(env.seekers, policy), seed=3)
    assert len(actions) == env.config.max_steps * n_seekers
    for key in ("tracking_error", "tracking_error_settled", "collision_rate", "average_cost"):
        assert np.isfinite(episode.metrics[key]), key
    if name == "mpc":
        assert isinstance(controller, MPC)
        assert controller.fallbacks == 0, controller.last_status


def test_same_seed_same_episode() -> None:
    """A controller's randomness comes from its own generator, re-seeded per episode."""
    env = MultiSeekEnv(**FAST)
    greedy = make("greedy", env.config, seed=0)
    runs = [rollout(env, {"seeker_0": greedy}, seed=5).metrics for _ in range(2)]
    assert runs[0] == runs[1]


# ------------------------------------------------------------------------------- views
def belief_view(config: ScenarioConfig, seeker: list[float], particles: np.ndarray) -> BeliefView:
    """A view of one seeker at ``seeker [n, e, h]`` holding the belief ``particles (N, 4)``
    (one target, equal weights), its other fields computed from them."""
    env = MultiSeekEnv(config=config)
    env.reset(seed=0, options={"seekers": [seeker]})
    view = env.belief_view("seeker_0")
    p = np.asarray(particles, dtype=np.float32)[None]  # (1, N, 4)
    weights = np.full(p.shape[:2], 1.0 / p.shape[1])
    mean = p.mean(axis=1, dtype=np.float64)
    d = p - mean[:, None]
    cov = np.einsum("tni,tnj->tij", d, d) / p.shape[1]
    dist = np.linalg.norm(p[0, :, :2] - np.asarray(seeker[:2]), axis=-1)
    return dataclasses.replace(
        view,
        particles=p,
        weights=weights,
        estimate=mean,
        covariance=cov,
        spread=np.sqrt(np.diagonal(cov, axis1=1, axis2=2)[:, :2]),
        entropy=grid.entropy(p[..., :2], None, config.area_size, config.entropy_bins),
        collision=np.array([[np.mean(dist < config.safe_distance)]]),
    )


# ------------------------------------------------------------------------------- greedy
def test_greedy_crosses_the_line_of_sight() -> None:
    """Bearing known (due north), range not: a step across the line of sight (east or west)
    separates the ranges, a step along it (north or south) learns nothing."""
    config = ScenarioConfig()
    rng = np.random.default_rng(0)
    n = config.n_particles
    particles = np.zeros((n, 4))
    particles[:, 0] = rng.uniform(130.0, 190.0, n)  # north: range unknown
    particles[:, 1] = rng.normal(100.0, 0.3, n)  # east: on the line of sight
    view = belief_view(config, [100.0, 100.0, 0.0], particles)
    greedy = Greedy(config, seed=0)
    costs = greedy.action_costs(view)
    across = min(costs[3], costs[9])  # headings 90 and 270 deg
    along = min(costs[0], costs[6])  # headings 0 and 180 deg
    assert across < along - 0.02, costs
    assert costs[12] > across  # holding learns nothing either
    # the choice is within 30 deg of perpendicular to the line of sight
    assert greedy.act(np.zeros(7, np.float32), view) in (2, 3, 4, 8, 9, 10)


def test_greedy_entropy_matches_the_grid() -> None:
    """The shared-bin entropy of the candidates equals ``grid.entropy`` row by row."""
    config = ScenarioConfig(n_targets=2)
    rng = np.random.default_rng(1)
    predicted = rng.uniform(0.0, 200.0, (2, 500, 4)).astype(np.float32)
    predicted[1, :, :2] = rng.normal(100.0, 6.0, (500, 2))
    post = rng.random((7, 2, 500))
    post /= post.sum(axis=-1, keepdims=True)
    mine = Greedy(config, seed=0)._binned_entropy(predicted, post)
    positions = np.broadcast_to(predicted[None, ..., :2], (7, 2, 500, 2))
    reference = grid.entropy(positions, post, config.area_size, config.entropy_bins)
    np.testing.assert_allclose(mine, reference, atol=1e-12)


def test_greedy_avoids_the_belief_mass() -> None:
    """A belief piled up just north of the seeker: flying into it costs the collision
    penalty, so greedy does not."""
    config = ScenarioConfig()
    rng = np.random.default_rng(2)
    particles = np.zeros((config.n_particles, 4))
    particles[:, :2] = rng.normal([112.0, 100.0], 1.0, (config.n_particles, 2))
    view = belief_view(config, [100.0, 100.0, 0.0], particles)
    greedy = Greedy(config, seed=0)
    costs = greedy.action_costs(view)
    assert costs[0] > costs[6] + 0.5  # north (into the mass) vs south


# ------------------------------------------------------------------------------- mpc
def settled_view(config: ScenarioConfig) -> BeliefView:
    """A seeker 40 m south of a well-localised target flying east at 1.7 m/s."""
    rng = np.random.default_rng(3)
    particles = np.zeros((config.n_particles, 4))
    particles[:, :2] = rng.normal([140.0, 100.0], 2.0, (config.n_particles, 2))
    particles[:, 2:] = rng.normal([0.0, 1.7], 0.05, (config.n_particles, 2))
    return belief_view(config, [100.0, 100.0, 0.0], particles)


@pytest.mark.parametrize(
    ("options", "words"),
    [
        ({"no_such_option": 1}, "No such IPOPT option: no_such_option"),
        ({"max_iter": "many"}, "type mismatch"),
        ([("tol", 1e-3)], "must be a dict"),
    ],
)
def test_mpc_names_a_bad_ipopt_option(options: object, words: str) -> None:
    with pytest.raises(ValueError, match="mpc ipopt_options") as caught:
        MPC(ScenarioConfig(), ipopt_options=options)  # type: ignore[arg-type]
    assert words in str(caught.value)


def test_mpc_cold_start_and_stand_off() -> None:
    config = ScenarioConfig()
    mpc = MPC(config, seed=0)
    view = settled_view(config)
    plan = mpc.plan(view)  # no previous plan: a cold start
    assert mpc.fallbacks == 0 and mpc.solves >= 1, mpc.last_status
    assert plan.shape == (2, mpc.horizon)
    speeds = np.linalg.norm(plan, axis=0)
    assert np.all(speeds <= config.seeker_speed * (1 + 1e-3)), speeds
    positions = mpc.planned_positions(0, view.seekers[0])
    assert np.all((positions >= -1e-3) & (positions <= config.area_size + 1e-3))
    steps = np.arange(1, mpc.horizon + 1)[:, None] * config.dt
    predicted = view.estimate[0, :2] + steps * view.estimate[0, 2:]
    distance = np.linalg.norm(positions - predicted, axis=1)
    radius = mpc.standoff[0]
    assert radius >= config.safe_distance + mpc.margin
    assert np.all(distance >= radius - 0.05), (distance, radius)
    # the plan is worth flying: it gathers bearing information (moves at speed)
    assert speeds.max() > 0.5 * config.seeker_speed


def test_mpc_leaves_the_stand_off_circle() -> None:
    """Starting inside the stand-off circle is feasible (a slack) and the plan flies out."""
    config = ScenarioConfig()
    mpc = MPC(config, seed=0)
    view = settled_view(config)
    view = dataclasses.replace(view, seekers=np.array([[132.0, 100.0, 0.0]]))
    mpc.plan(view)
    assert mpc.fallbacks == 0, mpc.last_status
    positions = mpc.planned_positions(0, view.seekers[0])
    steps = np.arange(1, mpc.horizon + 1) * config.dt
    predicted = view.estimate[0, :2] + steps[:, None] * view.estimate[0, 2:]
    distance = np.linalg.norm(positions - predicted, axis=1)
    assert distance[-1] > distance[0] and distance[-1] >= mpc.standoff[0] - 0.05


def test_mpc_falls_back_when_ipopt_fails() -> None:
    """With no iterations allowed every solve fails: the MPC flies its fallback plan, counts
    every failure and still returns valid actions for a whole episode."""
    env = MultiSeekEnv(**FAST)
    mpc = make("mpc", env.config, seed=0, max_iter=0)
    assert isinstance(mpc, MPC)
    episode = rollout(env, {"seeker_0": mpc}, seed=1)
    assert mpc.fallbacks == env.config.max_steps
    assert mpc.last_status.startswith("failed")
    assert np.isfinite(episode.metrics["tracking_error"])


def test_mpc_fallback_is_the_shifted_plan(monkeypatch: pytest.MonkeyPatch) -> None:
    config = ScenarioConfig()
    mpc = MPC(config, seed=0)
    view = settled_view(config)
    first = mpc.plan(view).copy()
    assert mpc.fallbacks == 0

    monkeypatch.setattr(mpc, "_solve", lambda solver, args, guess: None)  # every solve fails
    second = mpc.plan(dataclasses.replace(view, step=view.step + 1))  # the next decision
    assert mpc.fallbacks == 1
    np.testing.assert_allclose(second[:, :-1], first[:, 1:])
    np.testing.assert_allclose(second[:, -1], first[:, -1])


def test_mpc_falls_back_to_the_cold_start_once_the_plan_is_used_up(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A horizon of failed decisions in a row has shifted the last plan to its last velocity
    repeated (flown into a wall when the solves keep failing): the next fallback is the cold
    start around the estimate of now."""
    config = ScenarioConfig()
    mpc = MPC(config, seed=0)
    view = settled_view(config)
    mpc.plan(view)
    monkeypatch.setattr(mpc, "_solve", lambda solver, args, guess: None)  # every solve fails
    plans = [mpc.plan(dataclasses.replace(view, step=view.step + k)) for k in range(1, 8)]
    assert mpc.fallbacks == 7
    cold = mpc.cold_start(np.asarray(view.seekers[:, :2]), np.asarray(view.estimate))[0]
    for k, plan in enumerate(plans, start=1):
        if k < mpc.horizon:  # the warm plan, shifted
            assert not np.allclose(plan, cold)
        else:
            np.testing.assert_allclose(plan, cold)


def test_mpc_solver_error_is_a_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    """An exception inside the CasADi call is caught and counted, not raised."""
    config = ScenarioConfig()
    mpc = MPC(config, seed=0)
    view = settled_view(config)
    mpc.plan(view)

    class Raising:
        def __call__(self, *args: object) -> None:
            raise RuntimeError("Error in Function::call for 'mpc_plan'")

        def stats(self) -> dict[str, object]:
            return {}

    monkeypatch.setattr(mpc, "_warm", Raising())
    monkeypatch.setattr(mpc, "_cold", Raising())
    plan = mpc.plan(dataclasses.replace(view, step=view.step + 1))
    assert mpc.fallbacks == 1 and np.all(np.isfinite(plan))
    assert "Error in Function::call" in mpc.last_status


def test_mpc_rejects_bad_settings() -> None:
    config = ScenarioConfig()
    for kwargs in (
        {"horizon": 0},
        {"margin": -1.0},
        {"max_cpu_time": 0.0},
        {"min_separation": 0.0},
    ):
        with pytest.raises(ValueError):
            MPC(config, **kwargs)  # type: ignore[arg-type]


# ------------------------------------------------------------------------------- circle
def test_circle_reverses_at_the_wall() -> None:
    """An estimate 10 m from the south wall: the orbit would leave the area, so the circle
    sweeps the inner arc instead of sliding along the wall past the target."""
    config = ScenarioConfig(action_mode="continuous")
    rng = np.random.default_rng(4)
    particles = np.zeros((config.n_particles, 4))
    particles[:, :2] = rng.normal([10.0, 100.0], 1.0, (config.n_particles, 2))
    circle = make("circle", config, seed=0)
    seeker = np.array([12.0, 125.0, 0.0])  # east of the target, near the wall, on the orbit
    lowest = np.inf
    for _ in range(40):
        view = belief_view(config, seeker.tolist(), particles)
        u = np.asarray(circle(np.zeros(7, np.float32), view), dtype=np.float64)
        seeker[:2] = np.clip(seeker[:2] + u * config.seeker_speed * config.dt, 0, 200)
        lowest = min(lowest, float(np.linalg.norm(seeker[:2] - [10.0, 100.0])))
    assert lowest > config.safe_distance


def test_make_names_a_setting_a_controller_does_not_take() -> None:
    from baselines.base import takes_setting

    config = ScenarioConfig()
    with pytest.raises(ValueError, match="controller 'circle' takes no setting 'bogus'"):
        make("circle", config, bogus=1)
    with pytest.raises(ValueError, match="takes no setting 'shield_bogus'; its settings: shield_"):
        make("circle+shield", config, shield_bogus=1)
    with pytest.raises(ValueError, match="unknown controller None"):
        make(None, config)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="gain"):
        make("circle", config, gain=float("nan"))
    with pytest.raises(ValueError, match="max_iter"):
        make("mpc", config, max_iter=2.5)
    assert takes_setting("circle", "radius") and takes_setting("circle+shield", "radius")
    assert takes_setting("circle+shield", "shield_mass")
    assert not takes_setting("greedy", "radius") and not takes_setting("nobody", "radius")


def test_learned_controllers_name_a_setting_they_do_not_take() -> None:
    pytest.importorskip("stable_baselines3")
    pair = ScenarioConfig(n_seekers=2)
    for name, config in (
        ("td3", ScenarioConfig()),
        ("dqn", ScenarioConfig()),
        ("mappo_mixed", pair),
    ):
        with pytest.raises(ValueError, match=f"controller {name!r} takes no setting 'bogus'"):
            make(name, config, bogus=1)
    with pytest.raises(ValueError, match=r"no exported policy at '/nonexistent\.pt'.*train-team"):
        make("mappo", pair, path="/nonexistent.pt")
    with pytest.raises(ValueError, match=r"dqn\.zip' is not an exported policy"):
        make("mappo", pair, path="multiseek/models/dqn.zip")  # an SB3 zip, not a team


def test_a_flag_setting_must_be_a_boolean() -> None:
    with pytest.raises(ValueError, match="circle clockwise must be True or False, got 'no'"):
        make("circle", ScenarioConfig(), clockwise="no")  # "no" is truthy: it meant clockwise
    pytest.importorskip("torch")
    with pytest.raises(ValueError, match="mappo sample must be True or False, got 'yes'"):
        make("mappo", ScenarioConfig(n_seekers=2), sample="yes")


@pytest.mark.parametrize("name", ["circle", "greedy", "mpc", "circle+shield"])
def test_a_controller_for_another_team_size_is_a_value_error(name: str) -> None:
    env = MultiSeekEnv(config=ScenarioConfig(n_seekers=2, max_steps=3))
    obs, _ = env.reset(seed=0)
    controller = make(name, ScenarioConfig())  # built for one seeker
    with pytest.raises(ValueError, match="built for n_seekers=1, the env has 2"):
        controller(obs["seeker_0"], env.belief_view("seeker_0"))
