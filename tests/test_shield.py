"""The safety shield (``baselines/shield.py``, ``make("<name>+shield")``): known answers for
the substitute and the way out, proposals let through, determinism, bad settings."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from test_team import team_view

from baselines.base import make
from baselines.evaluate import build_controller
from baselines.safety import SafetyGeometry
from baselines.shield import Shield
from baselines.simple import Hover
from multiseek.cli import main
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.world.dynamics import DISCRETE_VELOCITIES, HOLD_ACTION

OBS = np.zeros(7, np.float32)


def localised_at(config: ScenarioConfig, north: float, east: float) -> np.ndarray:
    """Particles ``(N, 4)`` within 0.3 m of ``[north, east]``, at rest."""
    rng = np.random.default_rng(1)
    particles = np.zeros((config.n_particles, 4))
    particles[:, :2] = rng.normal([north, east], 0.3, (config.n_particles, 2))
    return particles


class Propose:
    """A controller that always proposes ``action`` (and counts its calls)."""

    name = "propose"

    def __init__(self, action: object) -> None:
        self.action = action
        self.calls = 0

    def reset(self, seed: int | None = None) -> None:
        self.calls = 0

    def __call__(self, observation: np.ndarray, view: object) -> object:
        self.calls += 1
        return self.action


def shield(config: ScenarioConfig, action: object, **settings: float) -> Shield:
    return Shield(config, Propose(action), **settings)  # type: ignore[arg-type]


def test_unsafe_proposal_becomes_the_nearest_safe_heading() -> None:
    """A target localised 18 m due north of a seeker at (100, 100): flying at 30 degrees ends
    13.9 m from it (inside 15 m), 0 degrees 13 m; the nearest safe heading to 30 degrees is 60
    degrees (16.1 m), nearer than hold or 90 degrees."""
    config = ScenarioConfig()
    view = team_view(config, [[100.0, 100.0, 0.0]], localised_at(config, 118.0, 100.0))
    guard = shield(config, 1)
    assert guard.act(OBS, view) == 2
    assert guard.interventions == 1
    assert guard.inner.calls == 1  # type: ignore[attr-defined]


def test_safe_proposal_and_spread_belief_pass_through() -> None:
    """A proposal that ends 18 m or more from a localised target passes unchanged; so does
    any proposal under the uniform prior (at most 1.8 % of it within 15 m of a point)."""
    config = ScenarioConfig()
    view = team_view(config, [[100.0, 100.0, 0.0]], localised_at(config, 118.0, 100.0))
    for action in (6, 9, HOLD_ACTION):  # south, west, hold
        guard = shield(config, action)
        assert guard.act(OBS, view) == action and guard.interventions == 0
    env = MultiSeekEnv(config=config)
    env.reset(seed=3)
    prior = env.belief_view("seeker_0")
    for action in range(13):
        assert shield(config, action, mass=0.05, horizon=5).act(OBS, prior) == action


def test_trapped_seeker_takes_the_way_out() -> None:
    """A target localised 4 m due east: every action ends inside 15 m, so the shield takes
    ``SafetyGeometry.way_out`` (greedy's escape rule), which heads west, away from it."""
    config = ScenarioConfig()
    particles = localised_at(config, 100.0, 104.0)
    view = team_view(config, [[100.0, 100.0, 0.0]], particles)
    guard = shield(config, 3)  # due east, straight at it
    action = guard.act(OBS, view)
    assert DISCRETE_VELOCITIES[action][1] < -0.8
    geometry = SafetyGeometry(config, 20.0)
    poses = geometry.candidate_poses(view.seekers[0])
    assert action == geometry.way_out(poses, geometry.predict(view), 5, 1.0)


def test_continuous_substitute_is_a_full_speed_velocity() -> None:
    """With velocity actions the substitute is the chosen heading's unit velocity, float32;
    a proposal that is safe comes back as the same object."""
    config = ScenarioConfig(action_mode="continuous")
    view = team_view(config, [[100.0, 100.0, 0.0]], localised_at(config, 118.0, 100.0))
    unsafe = np.array([0.866, 0.5], np.float32)  # 30 degrees at full speed
    out = shield(config, unsafe).act(OBS, view)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, DISCRETE_VELOCITIES[2], atol=1e-7)
    slow = np.array([0.1, 0.0], np.float32)  # half a metre north: 17.5 m from it
    assert shield(config, slow).act(OBS, view) is slow


def test_longer_horizon_sees_a_closing_target() -> None:
    """A target 22 m north walking south at 1.7 m/s: holding still is safe for one step
    (20.3 m) but not over five (13.5 m after them), so hold passes at horizon 1 and is
    replaced at horizon 5."""
    config = ScenarioConfig()
    particles = localised_at(config, 122.0, 100.0)
    particles[:, 2] = -1.7
    view = team_view(config, [[100.0, 100.0, 0.0]], particles)
    assert shield(config, HOLD_ACTION, horizon=1).act(OBS, view) == HOLD_ACTION
    moved = shield(config, HOLD_ACTION, horizon=5).act(OBS, view)
    assert moved != HOLD_ACTION


def test_substitutes_of_seekers_at_one_point_part_them() -> None:
    """Two seekers at (100, 100), a target localised 18 m due north, both proposing 30
    degrees (unsafe): seeker 0 gets the nearest safe heading, 60 degrees; seeker 1, asked next
    in the same step, gets a safe action that ends at least ``spacing`` (5 m) from where seeker
    0 is going. With ``spacing=0`` it is given seeker 0's substitute, and the two stay
    together; the next step starts over (its first seeker is not kept out of anyone's way)."""
    config = ScenarioConfig(n_seekers=2)
    view = team_view(
        config, [[100.0, 100.0, 0.0], [100.0, 100.0, 0.0]], localised_at(config, 118.0, 100.0)
    )
    second = dataclasses.replace(view, seeker_index=1)
    geometry = SafetyGeometry(config, 20.0)
    ends = geometry.candidate_poses(view.seekers[0])[:, :2]
    target = np.array([118.0, 100.0])
    for spacing in (5.0, 0.0):
        guard = shield(config, 1, spacing=spacing)
        assert guard.act(OBS, view) == 2
        other = guard.act(OBS, second)
        assert guard.interventions == 2
        assert np.hypot(*(ends[other] - target)) > config.safe_distance + 0.5
        if spacing:
            assert np.hypot(*(ends[other] - ends[2])) >= spacing
        else:
            assert other == 2
    guard = shield(config, 1)
    assert guard.act(OBS, view) == 2
    parted = guard.act(OBS, second)
    assert guard.act(OBS, second) == parted  # asked again: the same answer
    assert guard.act(OBS, view) == 2  # seeker 0 keeps out of no one's way
    later = dataclasses.replace(second, step=view.step + 1)
    assert guard.act(OBS, later) == 2  # a new step: nobody decided yet


def test_mass_one_lets_every_proposal_through() -> None:
    config = ScenarioConfig()
    view = team_view(config, [[100.0, 100.0, 0.0]], localised_at(config, 100.0, 104.0))
    guard = shield(config, 3, mass=1.0)
    assert guard.act(OBS, view) == 3 and guard.interventions == 0


def test_shielded_controller_by_name_is_deterministic() -> None:
    """``make("circle+shield")`` is circle behind a shield; the same seed gives the same
    episode, and ``interventions`` restarts at each reset."""
    config = ScenarioConfig(target_motion="constant_velocity")
    figures = []
    for _ in range(2):
        env = MultiSeekEnv(config=config)
        guard = make("circle+shield", config, shield_mass=0.1, shield_horizon=3)
        assert isinstance(guard, Shield) and guard.horizon == 3 and guard.mass == 0.1
        obs, _ = env.reset(seed=96)
        guard.reset(96)
        assert guard.interventions == 0
        path = []
        while env.agents:
            obs, *_ = env.step({a: guard(obs[a], env.belief_view(a)) for a in env.agents})
            path.append(env.simulator.state.seekers[0, 0].copy())
        figures.append((np.array(path), guard.interventions))
    np.testing.assert_array_equal(figures[0][0], figures[1][0])
    assert figures[0][1] == figures[1][1]


def test_shield_forwards_the_inner_controllers_figures() -> None:
    """After a decision the shield's ``team_costs`` and ``joint_action`` are its greedy's own
    (the same objects, non-zero), and equal those of a greedy of the same seed deciding alone
    on the same view."""
    config = ScenarioConfig()
    guard = make("greedy+shield", config, seed=3)
    assert isinstance(guard, Shield)
    assert guard.team_costs.shape == (1, 13)  # greedy's own attribute
    assert guard.train_config is None
    env = MultiSeekEnv(config=config)
    obs, _ = env.reset(seed=0)
    view = env.belief_view("seeker_0")
    action = guard(obs["seeker_0"], view)
    inner = guard.inner
    assert guard.team_costs is inner.team_costs and guard.joint_action is inner.joint_action
    assert np.all(guard.team_costs > 0) and np.ptp(guard.team_costs) > 0  # a real decision
    alone = make("greedy", config, seed=3)
    assert alone(obs["seeker_0"], view) == action  # the shield let the proposal through
    np.testing.assert_array_equal(guard.team_costs, alone.team_costs)
    np.testing.assert_array_equal(guard.joint_action, alone.joint_action)


@pytest.mark.parametrize(
    ("settings", "field"),
    [
        ({"shield_mass": 0.0}, "mass"),
        ({"shield_mass": 1.5}, "mass"),
        ({"shield_horizon": 0}, "horizon"),
        ({"shield_spacing": -1.0}, "spacing"),
    ],
)
def test_bad_shield_settings_are_refused_by_name(settings: dict, field: str) -> None:
    with pytest.raises(ValueError, match=f"shield {field} must"):
        make("hover+shield", ScenarioConfig(), **settings)


def test_unknown_shielded_name_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown controller 'nothing\\+shield'"):
        make("nothing+shield", ScenarioConfig())
    with pytest.raises(ValueError, match="unknown controller"):
        build_controller("nothing+shield", ScenarioConfig())
    assert isinstance(build_controller("hover+shield", ScenarioConfig()).inner, Hover)  # type: ignore[attr-defined]


def test_view_is_not_changed() -> None:
    config = ScenarioConfig()
    view = team_view(config, [[100.0, 100.0, 0.0]], localised_at(config, 118.0, 100.0))
    before = dataclasses.replace(view, particles=view.particles.copy())
    shield(config, 1).act(OBS, view)
    np.testing.assert_array_equal(view.particles, before.particles)


def test_compare_runs_a_shielded_controller(tmp_path: Path) -> None:
    """``multiseek compare --controllers circle,circle+shield`` end to end: both rows, on the
    same episodes, with a collision rate in [0, 1]."""
    out = tmp_path / "c.json"
    argv = ["compare", "--controllers", "circle,circle+shield", "--episodes", "1"]
    argv += ["--workers", "1", "--no-floor", "--no-progress", "--target", "constant_velocity"]
    assert main([*argv, "--json", str(out)]) == 0
    results = json.loads(out.read_text())["results"]
    for name in ("circle", "circle+shield"):
        assert 0.0 <= results[name]["collision_rate"] <= 1.0
