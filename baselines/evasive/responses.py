"""The seeker side's answers to a target: a learned seeker trained against it
(``train_seeker``) or a controller's orbit radius re-tuned against it (``tune_seeker``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from baselines import learned
from baselines.base import make, takes_setting
from baselines.evasive.seekers import Seeker, evaluate
from baselines.evasive.target import target_scenario
from multiseek.config import ScenarioConfig
from multiseek.wrappers import Policy, SeekerEnv

RESPONSES = ("policy", "belief", "both", "tune")
#: orbit radii (m) that ``tune`` tries, and its tuning episodes (seeds 10000 + k)
TUNE_RADII = (12.0, 14.0, 15.0, 16.0, 18.0, 20.0, 25.0, 30.0)
TUNE_EPISODES = 20


def train_seeker(
    target: Policy,
    config: ScenarioConfig,
    timesteps: int,
    seed: int = 0,
    algo: str = "td3",
    progress_bar: bool = False,
    sb3_overrides: dict[str, Any] | None = None,
) -> Seeker:
    """A learned seeker (``baselines.learned``'s ``tuned`` preset of ``algo``) trained for
    ``timesteps`` steps in ``SeekerEnv(target_policy=target)`` on ``config``'s belief."""
    import torch
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(1)
    p = learned.preset(algo, "tuned")
    cfg = learned.training_config(p, base=config)
    env: Any = Monitor(SeekerEnv(target_policy=target, config=cfg))
    starts = max(1, min(int(p.kwargs.get("learning_starts", 0)), timesteps // 5))
    overrides = {"learning_starts": starts, **(sb3_overrides or {})}
    model = learned.build_model(p, env, timesteps, seed=seed, **overrides)
    learned.seed_training_episodes(model, seed)
    model.learn(timesteps, progress_bar=progress_bar)

    def factory(run_cfg: ScenarioConfig) -> Policy:
        return learned.LearnedController(run_cfg, model=model, algo=algo, train_config=cfg)

    name = f"{algo}-vs-target" + ("+manoeuvre" if config.motion_model == "manoeuvre" else "")
    # the seeker runs in its own action mode (a continuous TD3 seeker flies continuously)
    seeker = Seeker(name, config.replace(action_mode=cfg.action_mode), factory)
    seeker.model = model  # type: ignore[attr-defined]
    seeker.train_config = cfg  # type: ignore[attr-defined]
    return seeker


def check_tunable(name: str) -> None:
    """A ValueError unless the seeker ``name`` is a controller with an orbit ``radius`` (what
    ``--respond tune`` tunes)."""
    if not takes_setting(name, "radius"):
        raise ValueError(f"--respond tune needs a seeker with an orbit radius, got {name!r}")


def tune_seeker(
    name: str,
    config: ScenarioConfig,
    target: Policy,
    algo: str = "td3",
    seed: int = 0,
    max_collisions: float = 0.01,
    radii: Sequence[float] = TUNE_RADII,
    episodes: int = TUNE_EPISODES,
) -> tuple[Seeker, list[dict[str, Any]]]:
    """The seeker ``name`` (a controller with a ``radius`` keyword, e.g. ``circle``) re-tuned
    against ``target``: the orbit radius (m) of ``radii`` with the lowest settled error over
    ``episodes`` tuning episodes (seeds 10000 + k, never the evaluation seeds) among those whose
    collision rate is at most ``max_collisions`` (the lowest collision rate if none is)."""
    cfg = target_scenario(config, algo)
    check_tunable(name)
    search = []
    for r in radii:

        def factory(c: ScenarioConfig, r: float = float(r)) -> Policy:
            return make(name, c, seed=seed, radius=r)

        m = evaluate(factory, cfg, target, episodes, learned.EVAL_SEED_BASE)
        search.append({"radius": float(r), **m})
    ok = [m for m in search if m["collision_rate"] <= max_collisions]
    if ok:
        best = min(ok, key=lambda m: m["tracking_error_settled"])
    else:
        best = min(search, key=lambda m: m["collision_rate"])
    radius = best["radius"]

    def chosen(c: ScenarioConfig) -> Policy:
        return make(name, c, seed=seed, radius=radius)

    return Seeker(f"{name}(r={radius:g})", config, chosen), search
