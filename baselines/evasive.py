"""Evasive targets: learned target policies (SB3, TD3 by default) trained against a seeker, and
alternating best responses (the seeker side answers, then the target again).

The target is ``target_0`` of ``multiseek.TargetEnv`` (learned-target mode) with continuous
actions: a velocity ``[north, east]`` as a fraction of ``target_speed`` (1.7 m/s by default).
Its observation (normalised, see ``multiseek.observations.target_observations``) holds its own
state, the seekers and the seekers' belief of it.

Reward. The SPEC's default target reward is the entropy of the seekers' belief. An evasive
target is judged by the seekers' tracking error, and the cheapest way for a slow target to hurt
a constant-velocity filter is to make it *confidently wrong* (turn, so that a tight belief runs
off along the old velocity): that lowers nothing in the entropy. The trainer therefore uses
``target_reward="tracking_error"`` (the estimate's error in units of ``safe_distance``) unless
told otherwise; both are offered.

Rounds (``alternate``). Round 0 trains a target against the named seeker. Round ``k >= 1``
first lets the seeker side respond to the target of round ``k - 1``, by

* ``policy``: a learned seeker (``baselines.learned``'s preset, ``build_model`` and
  ``SeekerEnv(target_policy=...)``) trained against that target,
* ``belief``: the same seeker with the manoeuvre-aware particle filter
  (``motion_model="manoeuvre"``),
* ``both``: a learned seeker trained with the manoeuvre-aware filter,
* ``tune``: the same controller with its orbit radius re-tuned against that target (a grid
  search on tuning seeds under a collision cap; ``circle``),

then trains the target of round ``k`` (warm-started from round ``k - 1``) against the new
seeker. Every seeker is measured against the patrol target and against the targets of its
round, on the same seeds.

``load_evasive_target(config)`` loads the shipped model ``multiseek/models/evasive_target.zip``
(with its sidecar ``evasive_target.json``) as a policy ``policy(obs, view) -> action``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines import learned
from baselines.base import make
from multiseek.actions import velocity_to_action
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout
from multiseek.views import BeliefView
from multiseek.wrappers import Policy, SeekerEnv, TargetEnv

MODELS_DIR = learned.MODELS_DIR
EVASIVE_MODEL = MODELS_DIR / "evasive_target.zip"
TARGET_ALGOS = ("td3", "ddpg", "dqn")
RESPONSES = ("policy", "belief", "both", "tune")
#: orbit radii (m) that ``tune`` tries, and its tuning episodes (seeds 10000 + k)
TUNE_RADII = (12.0, 14.0, 15.0, 16.0, 18.0, 20.0, 25.0, 30.0)
TUNE_EPISODES = 20
TARGET_REWARDS = ("tracking_error", "entropy")
#: the scenario fields a learned evasive target needs (continuous velocity actions)
EVASIVE_FIELDS: dict[str, Any] = {"learned_target": True, "target_action_mode": "continuous"}
#: SB3 keywords of the target's TD3/DDPG beside the ``tuned`` seeker preset: a 13-float
#: observation and a 2-float action need no 256-256 network (128-128 trains ~2x faster)
TARGET_SB3: dict[str, Any] = {"policy_kwargs": {"net_arch": [128, 128]}}

Log = Callable[[str], None]


def evasive_config(base: ScenarioConfig | None = None, **overrides: Any) -> ScenarioConfig:
    """The scenario of an evasive target: ``base`` (default: the paper's) in learned-target
    mode with continuous target actions, then ``overrides``."""
    cfg = ScenarioConfig.from_kwargs(base, **overrides)
    changes = {k: v for k, v in EVASIVE_FIELDS.items() if k not in overrides}
    return cfg.replace(**changes)


# --------------------------------------------------------------------------------------------
# the target policy


class TargetPolicy:
    """A trained SB3 target acting deterministically: ``policy(obs, view) -> action``.

    ``obs`` is the target's own observation (``TargetEnv`` / ``target_i`` of the parallel env);
    the ``view`` is not used. The model's velocity (fraction of ``target_speed``, ``[north,
    east]``) is returned as a float32 ``(2,)`` for ``target_actions == "continuous"`` or as the
    nearest of the 12 headings (hold under half speed) for ``"discrete"``.
    """

    def __init__(
        self,
        model: Any,
        train_config: ScenarioConfig,
        config: ScenarioConfig | None = None,
        path: Path | None = None,
        meta: dict[str, Any] | None = None,
    ) -> None:
        self.model = model
        self.train_config = train_config
        self.config = config or train_config
        self.path = path
        self.meta = meta or {}
        if self.config.n_seekers != train_config.n_seekers:
            where = f"model {str(path)!r}" if path else "the target model"
            raise ValueError(
                f"{where} was trained against {train_config.n_seekers} seeker(s); "
                f"the env has {self.config.n_seekers}"
            )
        self.mode = self.config.target_actions
        self.algo = self.meta.get("algo") or type(model).__name__.lower()

    def velocity(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        """The velocity ``(2,)`` [north, east] as a fraction of ``target_speed``, norm <= 1."""
        action, _ = self.model.predict(np.asarray(obs, dtype=np.float32), deterministic=True)
        if self.train_config.target_actions == "discrete":
            from multiseek.world.dynamics import DISCRETE_VELOCITIES

            return np.asarray(DISCRETE_VELOCITIES[int(np.asarray(action).reshape(-1)[0])])
        u = np.asarray(action, dtype=np.float64).reshape(-1)[:2]
        return u / max(float(np.linalg.norm(u)), 1.0)

    def __call__(self, obs: NDArray[np.float32], view: BeliefView | None = None) -> Any:
        u = self.velocity(obs)
        if self.mode == "continuous":
            return np.clip(u, -1.0, 1.0).astype(np.float32)
        return velocity_to_action(u, "discrete")

    def reset(self, seed: int | None = None) -> None:
        """Deterministic: nothing to re-seed."""


def save_target(model: Any, path: Path, meta: dict[str, Any]) -> None:
    """Write the model zip (no replay buffer, no noise) and its sidecar JSON ``meta``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    learned.save_model(model, path)
    learned.sidecar_path(path).write_text(json.dumps(meta, indent=2, default=str) + "\n")


def load_target(path: str | Path, config: ScenarioConfig | None = None) -> TargetPolicy:
    """A saved target model (zip + sidecar JSON) as a ``TargetPolicy`` for ``config`` (default:
    its training scenario). A missing or unreadable file is a ValueError naming the path."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"evasive target model {str(p)!r} does not exist")
    meta = learned.read_sidecar(p, required=True)
    try:
        algo = meta["algo"]
        train_config = ScenarioConfig(**meta["config"])
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(
            f"evasive target sidecar {str(learned.sidecar_path(p))!r} is not valid: {err}"
        ) from err
    model = learned.load_model(p, algo)
    return TargetPolicy(model, train_config, config=config, path=p, meta=meta)


def load_trainable(path: str | Path, algo: str = "td3") -> Any:
    """A saved target model ready to train on (its learning rate and schedules restored; the
    replay buffer starts empty); a missing or unreadable file is a ValueError naming it."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"target model {str(p)!r} does not exist")
    try:
        cls = learned.algo_class(algo)
        return cls.load(p, device="cpu", custom_objects={"action_noise": None})
    except Exception as err:
        raise ValueError(f"cannot load {algo} target model {str(p)!r}: {err}") from err


def load_evasive_target(
    config: ScenarioConfig | None = None, path: str | Path | None = None
) -> TargetPolicy:
    """The shipped evasive target ``multiseek/models/evasive_target.zip`` (or ``path``) as a
    policy ``policy(obs, view) -> action`` for the targets of ``config``. Its figures assume
    continuous target actions (``evasive_config``); with discrete ones it flies the nearest of
    the 12 headings."""
    return load_target(EVASIVE_MODEL if path is None else path, config)


# --------------------------------------------------------------------------------------------
# seekers


def make_seeker(name: str, config: ScenarioConfig, seed: int | None = 0) -> Policy:
    """A seeker by registry name (``circle``, ``greedy``, ``td3`` ...) or a model zip path."""
    if name.endswith(".zip"):
        return learned.LearnedController(config, seed=seed, path=name)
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


# --------------------------------------------------------------------------------------------
# evaluation


def evaluate(
    seeker: Callable[[ScenarioConfig], Policy],
    config: ScenarioConfig,
    target: Policy | None = None,
    episodes: int = 100,
    seed: int = 0,
    progress: bool = False,
    desc: str = "episodes",
) -> dict[str, Any]:
    """Mean SPEC 4 metrics of a seeker (driving every seeker of the env) over ``episodes``
    episodes, episode ``k`` from ``reset(seed + k)``, against ``target`` (a target policy, in
    learned-target mode) or, when None, the scripted ``config.target_motion`` (``patrol`` by
    default). ``seeker`` is a factory ``config -> policy``, called with the env's scenario
    (e.g. ``lambda cfg: make("circle", cfg)``)."""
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
    return learned.summarize(rows)


def _progress(it: Sequence[int] | range, on: bool, desc: str) -> Any:
    if not on:
        return it
    from tqdm import tqdm

    return tqdm(it, desc=desc, leave=False)


# --------------------------------------------------------------------------------------------
# training


def _sb3_overrides(p: learned.Preset, timesteps: int, extra: dict[str, Any] | None) -> dict:
    """The preset's warm-up shortened for short runs (at most a fifth of the run)."""
    out = dict(TARGET_SB3) if p.algo != "dqn" else {}
    starts = int(p.kwargs.get("learning_starts", 0))
    out["learning_starts"] = max(1, min(starts, timesteps // 5))
    out.update(extra or {})
    return out


def train_target(
    seeker: Seeker,
    timesteps: int,
    seed: int = 0,
    algo: str = "td3",
    model: Any = None,
    progress_bar: bool = False,
    sb3_overrides: dict[str, Any] | None = None,
) -> Any:
    """Train (or, with ``model``, continue training) a target of ``algo`` against ``seeker``
    for ``timesteps`` env steps in ``TargetEnv``; returns the SB3 model. The target's scenario
    is ``seeker.config`` (learned-target mode; continuous target actions except for DQN)."""
    import torch
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(1)
    if algo not in TARGET_ALGOS:
        raise ValueError(f"unknown target algorithm {algo!r}; choose from {TARGET_ALGOS}")
    cfg = target_scenario(seeker.config, algo)
    env: Any = Monitor(TargetEnv(seeker_policy=seeker.policy(cfg), config=cfg))
    env.reset(seed=seed)
    p = learned.preset(algo, "tuned")
    if model is None:
        model = learned.build_model(
            p, env, timesteps, seed=seed, **_sb3_overrides(p, timesteps, sb3_overrides)
        )
        reset = True
    else:
        model.set_env(env)
        if model.replay_buffer is None or model.replay_buffer.size() == 0:
            # a model loaded from disk has no replay buffer: collect a fresh warm-up first
            model.learning_starts = model.num_timesteps + max(1, min(1000, timesteps // 5))
        if algo != "dqn":
            model.action_noise = learned.make_noise(p, timesteps, 0, 1, seed)
        reset = False
    model.learn(timesteps, progress_bar=progress_bar, reset_num_timesteps=reset)
    return model


def target_scenario(config: ScenarioConfig, algo: str = "td3") -> ScenarioConfig:
    """The learned-target scenario of ``config`` for a target of ``algo``."""
    mode = "discrete" if algo == "dqn" else "continuous"
    return config.replace(learned_target=True, target_action_mode=mode)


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
    env.reset(seed=seed)
    starts = max(1, min(int(p.kwargs.get("learning_starts", 0)), timesteps // 5))
    overrides = {"learning_starts": starts, **(sb3_overrides or {})}
    model = learned.build_model(p, env, timesteps, seed=seed, **overrides)
    model.learn(timesteps, progress_bar=progress_bar)

    def factory(run_cfg: ScenarioConfig) -> Policy:
        return learned.LearnedController(run_cfg, model=model, algo=algo, train_config=cfg)

    name = f"{algo}-vs-target" + ("+manoeuvre" if config.motion_model == "manoeuvre" else "")
    # the seeker runs in its own action mode (a continuous TD3 seeker flies continuously)
    seeker = Seeker(name, config.replace(action_mode=cfg.action_mode), factory)
    seeker.model = model  # type: ignore[attr-defined]
    seeker.train_config = cfg  # type: ignore[attr-defined]
    return seeker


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
    try:
        make(name, cfg, seed=seed, radius=float(radii[0]))
    except TypeError as err:
        raise ValueError(
            f"--respond tune needs a seeker with an orbit radius, got {name!r}"
        ) from err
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


# --------------------------------------------------------------------------------------------
# alternating best responses


@dataclass
class Round:
    """One round: the seeker of the round, its figures against patrol and the targets it
    met (``vs``: target label -> metrics), the target trained against it, timings."""

    index: int
    seeker: str
    response: str | None
    vs: dict[str, dict[str, Any]] = field(default_factory=dict)
    target_path: str | None = None
    wall_s: dict[str, float] = field(default_factory=dict)


def alternate(
    seeker_name: str,
    rounds: int = 0,
    timesteps: int = 50_000,
    seed: int = 0,
    algo: str = "td3",
    respond: str = "belief",
    seeker_algo: str = "td3",
    seeker_timesteps: int | None = None,
    episodes: int = 100,
    eval_seed: int = 0,
    out: str | Path = "runs/evasive_target.zip",
    init: str | Path | None = None,
    base: ScenarioConfig | None = None,
    reward: str = "tracking_error",
    progress_bar: bool = False,
    command: str | None = None,
    sb3_overrides: dict[str, Any] | None = None,
    max_collisions: float = 0.01,
    log: Log = print,
) -> list[Round]:
    """Train a target against ``seeker_name`` (or start from ``init``), then ``rounds``
    alternations: the seeker side responds (``respond``), the target is retrained. Writes the
    target of round ``k`` to ``<out stem>.round<k>.zip`` and the last one to ``out`` (each with
    a sidecar JSON), and ``<out stem>.rounds.json`` with the table."""
    if respond not in RESPONSES:
        raise ValueError(f"unknown response {respond!r}; choose from {RESPONSES}")
    if reward not in TARGET_REWARDS:
        raise ValueError(f"unknown target reward {reward!r}; choose from {TARGET_REWARDS}")
    out = Path(out)
    stem = out.with_suffix("")
    base_cfg = ScenarioConfig.from_kwargs(base, target_reward=reward)
    seeker = named_seeker(seeker_name, base_cfg, seed)
    table: list[Round] = []
    tuning: list[dict[str, Any]] = []
    t_start = time.time()

    def measure(rnd: Round, who: Seeker, label: str, target: Policy | None) -> None:
        t0 = time.time()
        cfg = who.config if target is None else target_scenario(who.config, algo)
        rnd.vs[label] = evaluate(
            who.factory,
            cfg,
            target,
            episodes,
            eval_seed,
            progress_bar,
            desc=f"{who.name} vs {label}",
        )
        rnd.wall_s[f"eval {label}"] = round(time.time() - t0, 1)
        m = rnd.vs[label]
        log(
            f"round {rnd.index}: {who.name} vs {label}: settled error "
            f"{m['tracking_error_settled']:.2f} m, collisions {100 * m['collision_rate']:.1f} %"
        )

    def save(model: Any, path: Path, rnd: Round, who: Seeker, wall: float, steps: int) -> None:
        meta = {
            "algo": algo,
            "seed": seed,
            "timesteps": steps,
            "wall_time_s": round(wall, 1),
            "command": command,
            "trained_against": who.name,
            "round": rnd.index,
            "reward": reward,
            "sb3": {
                **learned.preset(algo, "tuned").kwargs,
                **_sb3_overrides(learned.preset(algo, "tuned"), steps, sb3_overrides),
            },
            "config": target_scenario(who.config, algo).to_dict(),
            "eval_seeds": f"{eval_seed}..{eval_seed + episodes - 1}",
            "eval": rnd.vs,
        }
        save_target(model, path, meta)

    # round 0 ---------------------------------------------------------------------------
    rnd = Round(0, seeker.name, None)
    measure(rnd, seeker, "patrol", None)
    if init is not None:
        target = load_target(init)
        model = load_trainable(init, algo)
        total_steps = int(target.meta.get("timesteps", 0))
        log(f"round 0: target from {init} ({total_steps} steps)")
        rnd.target_path = str(init)
    else:
        log(f"round 0: training a {algo} target against {seeker.name} for {timesteps} steps")
        t0 = time.time()
        model = train_target(seeker, timesteps, seed, algo, None, progress_bar, sb3_overrides)
        rnd.wall_s["train target"] = round(time.time() - t0, 1)
        total_steps = timesteps
        target = TargetPolicy(model, target_scenario(seeker.config, algo))
    measure(rnd, seeker, "target 0", target)
    if init is None:
        path = Path(f"{stem}.round0.zip") if rounds else out
        save(model, path, rnd, seeker, rnd.wall_s["train target"], total_steps)
        rnd.target_path = str(path)
    table.append(rnd)

    # rounds 1..K -----------------------------------------------------------------------
    for k in range(1, rounds + 1):
        prev = target
        t0 = time.time()
        if respond == "belief":
            cfg = seeker.config.replace(motion_model="manoeuvre")
            seeker = Seeker(
                f"{seeker_name}+manoeuvre", cfg, named_seeker(seeker_name, cfg, seed).factory
            )
        elif respond == "tune":
            log(f"round {k}: tuning the {seeker_name} radius against target {k - 1}")
            seeker, search = tune_seeker(seeker_name, base_cfg, prev, algo, seed, max_collisions)
            tuning.append({"round": k, "search": search, "chosen": seeker.name})
        else:
            cfg = base_cfg.replace(motion_model="manoeuvre" if respond == "both" else "cv")
            steps = seeker_timesteps or timesteps
            log(
                f"round {k}: training a {seeker_algo} seeker against target {k - 1} "
                f"for {steps} steps"
            )
            trained = train_seeker(
                prev, target_scenario(cfg, algo), steps, seed + k, seeker_algo, progress_bar
            )
            seeker = Seeker(
                trained.name, cfg.replace(action_mode=trained.config.action_mode), trained.factory
            )
        rnd = Round(k, seeker.name, respond)
        rnd.wall_s["seeker response"] = round(time.time() - t0, 1)
        measure(rnd, seeker, "patrol", None)
        measure(rnd, seeker, f"target {k - 1}", prev)
        log(f"round {k}: retraining the target against {seeker.name} for {timesteps} steps")
        t0 = time.time()
        model = train_target(seeker, timesteps, seed + k, algo, model, progress_bar, sb3_overrides)
        rnd.wall_s["train target"] = round(time.time() - t0, 1)
        total_steps += timesteps
        target = TargetPolicy(model, target_scenario(seeker.config, algo))
        measure(rnd, seeker, f"target {k}", target)
        path = out if k == rounds else Path(f"{stem}.round{k}.zip")
        save(model, path, rnd, seeker, rnd.wall_s["train target"], total_steps)
        if k == rounds:
            # keep a round-numbered copy too, so that every round's target is on disk
            save(
                model,
                Path(f"{stem}.round{k}.zip"),
                rnd,
                seeker,
                rnd.wall_s["train target"],
                total_steps,
            )
        rnd.target_path = str(path)
        table.append(rnd)

    Path(f"{stem}.rounds.json").write_text(
        json.dumps(
            {
                "command": command,
                "seeker": seeker_name,
                "respond": respond,
                "episodes": episodes,
                "eval_seeds": f"{eval_seed}..{eval_seed + episodes - 1}",
                "wall_time_s": round(time.time() - t_start, 1),
                "rounds": [r.__dict__ for r in table],
                "tuning": tuning,
            },
            indent=2,
            default=str,
        )
        + "\n"
    )
    return table


def round_rows(table: Sequence[Round]) -> list[tuple[Any, ...]]:
    """Rows ``(round, seeker, target, settled error, error, collisions %, cost, localised %)``
    of a round table."""
    rows = []
    for rnd in table:
        for label, m in rnd.vs.items():
            rows.append(
                (
                    rnd.index,
                    rnd.seeker,
                    label,
                    m["tracking_error_settled"],
                    m["tracking_error"],
                    100 * m["collision_rate"],
                    m["average_cost"],
                    100 * m["localized"],
                )
            )
    return rows


ROUND_COLUMNS = (
    "round",
    "seeker",
    "target",
    "settled error (m)",
    "error (m)",
    "collisions (%)",
    "average cost",
    "localised (%)",
)


# --------------------------------------------------------------------------------------------
# pictures


def render_strip(
    seeker: Callable[[ScenarioConfig], Policy],
    config: ScenarioConfig,
    target: Policy | None,
    seed: int,
    out: str | Path,
    frames: int = 6,
) -> dict[str, Any]:
    """Play episode ``seed`` of a seeker against ``target`` (None: the scripted motion) and
    write ``frames`` evenly spaced rendered frames side by side as a PNG; returns the episode
    metrics."""
    from PIL import Image

    cfg = config.replace(learned_target=False) if target is None else config
    env = MultiSeekEnv(render_mode="rgb_array", config=cfg)
    policies: dict[str, Any] = dict.fromkeys(env.seekers, seeker(cfg))
    if target is not None:
        policies.update(dict.fromkeys(env.targets, target))
    shots: list[NDArray[np.uint8]] = []

    def shoot(e: MultiSeekEnv) -> None:
        frame = e.render()
        assert frame is not None
        shots.append(frame)

    episode = rollout(env, policies, seed=seed, on_step=shoot)
    pick = np.linspace(0, len(shots) - 1, max(frames, 1)).round().astype(int)
    Image.fromarray(np.concatenate([shots[i] for i in pick], axis=1)).save(out)
    env.close()
    return episode.metrics
