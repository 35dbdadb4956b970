"""The seeker side of the evasive-target rounds: seekers by name and ``evaluate`` (a seeker
against a target policy or the scripted target, through the one episode runner)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from baselines.base import make
from baselines.evasive.target import evasive_config
from baselines.learned import LearnedController
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.metrics import summarize_episodes
from multiseek.rollout import rollout
from multiseek.wrappers import Policy


def make_seeker(name: str, config: ScenarioConfig, seed: int | None = 0) -> Policy:
    """A seeker by registry name (``circle``, ``greedy``, ``td3`` ...) or a model zip path."""
    if name.endswith(".zip"):
        return LearnedController(config, seed=seed, path=name)
    return make(name, config, seed=seed)


@dataclass
class Seeker:
    """One side of a round: a name, the scenario it runs in (its belief's ``motion_model``)
    and a factory of its controller for a given scenario."""

    name: str
    config: ScenarioConfig
    factory: Callable[[ScenarioConfig], Policy]

    def policy(self, config: ScenarioConfig | None = None) -> Policy:
        return self.factory(config or self.config)


def named_seeker(name: str, config: ScenarioConfig, seed: int = 0) -> Seeker:
    """A ``Seeker`` for a registry name or model path."""
    return Seeker(name, config, lambda cfg: make_seeker(name, cfg, seed))


def evaluate(
    seeker: Callable[[ScenarioConfig], Policy],
    config: ScenarioConfig,
    target: Policy | None = None,
    episodes: int = 100,
    seed: int = 0,
    progress: bool = False,
    desc: str = "episodes",
) -> dict[str, Any]:
    """Mean SPEC 4 metrics of a seeker (driving every seeker of the env), each with its 95 %
    interval (``<metric>_ci95``), over ``episodes`` episodes, episode ``k`` from ``reset(seed +
    k)``, against ``target`` (a target policy, in learned-target mode) or, when None, the
    scripted ``config.target_motion`` (``patrol`` by default). ``seeker`` is a factory
    ``config -> policy``, called with the env's scenario (e.g. ``lambda cfg: make("circle",
    cfg)``)."""
    if target is None:
        cfg = config.replace(learned_target=False)
    else:
        cfg = config if config.learned_target else evasive_config(config)
    env = MultiSeekEnv(config=cfg)
    policies: dict[str, Any] = dict.fromkeys(env.seekers, seeker(cfg))
    if target is not None:
        policies.update(dict.fromkeys(env.targets, target))
    rows = [
        rollout(env, policies, seed=seed + k).metrics
        for k in _progress(range(episodes), progress, desc)
    ]
    env.close()
    return summarize_episodes(rows).mean_row(intervals=True)


def _progress(it: Sequence[int] | range, on: bool, desc: str) -> Any:
    if not on:
        return it
    from tqdm import tqdm

    return tqdm(it, desc=desc, leave=False)
