"""Ray RLlib adapter: ``MultiSeekRLlibEnv`` (an RLlib ``MultiAgentEnv`` over ``MultiSeekEnv``),
the seeker/target policy mapping, an episode-metrics callback and a PPO config builder.

RLlib's stock ``ParallelPettingZooEnv`` does not fit a current PettingZoo env: it calls
``render(mode)`` (PettingZoo's ``render()`` takes no argument), orders the agents by a ``set``
(so the order of ``agents`` and of the space dicts changes between processes), and sets
``agents`` once in ``__init__`` so it still lists every agent after the episode ended. This
adapter keeps ``possible_agents`` in the env's order, mirrors the env's ``agents`` after every
``reset`` and ``step`` (empty once the episode is over) and renders without an argument. The
env itself is used as it is.

``train`` runs a whole training (Ray started and stopped, per-iteration figures, checkpoints and
exported policies), ``plot_curves`` draws its curves; ``multiseek train-rllib`` is their shell.

Needs the ``rllib`` extra (``pip install 'multiseek[rllib]'``).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from ray.rllib.algorithms.algorithm_config import AlgorithmConfig
from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.env.multi_agent_env import MultiAgentEnv
from ray.rllib.utils.metrics.metrics_logger import MetricsLogger
from ray.rllib.utils.typing import AgentID, MultiAgentDict
from ray.tune.registry import register_env as _tune_register_env

from multiseek.config import ScenarioConfig, check_fields, non_negative, number, positive, within
from multiseek.env import MultiSeekEnv
from multiseek.integrations.curves import curve_panels, table_row
from multiseek.rng import TRAINING_SEED_BASE, training_seed

ENV_NAME = "multiseek"
SEEKER_POLICY = "seeker"
TARGET_POLICY = "target"
#: keys the callback logs on the env runners (sums over episodes ended this iteration)
METRIC_PREFIX = "multiseek"
#: env_config keys the adapter takes (the others are ScenarioConfig fields)
ADAPTER_KEYS = ("render_mode", "reward_scale")
#: the columns of a training's per-iteration table (``iteration_row``)
ITERATION_COLUMNS = (
    "iter",
    "seeker return",
    "target return",
    "settled error (m)",
    "collisions",
    "env steps",
    "sampling steps/s",
    "iter s",
)
#: the ``iteration_figures`` key of each column of ``ITERATION_COLUMNS``
ITERATION_KEYS = (
    "iteration",
    "seeker_return",
    "target_return",
    "tracking_error_settled",
    "collision_rate",
    "env_steps",
    "env_steps_per_s",
    "iteration_s",
)


class MultiSeekRLlibEnv(MultiAgentEnv):
    """``MultiSeekEnv`` as an RLlib ``MultiAgentEnv``. ``config`` holds ``ScenarioConfig``
    fields (RLlib passes its ``env_config`` here), optionally ``render_mode`` and
    ``reward_scale`` (a factor on the rewards handed to RLlib, for the learners' value
    targets; the env's own rewards, infos and metrics are untouched; default 1)."""

    def __init__(self, config: Mapping[str, Any] | None = None) -> None:
        kwargs = dict(config or {})
        render_mode = kwargs.pop("render_mode", None)
        self.reward_scale = float(kwargs.pop("reward_scale", 1.0))
        if not (math.isfinite(self.reward_scale) and self.reward_scale > 0):
            raise ValueError(f"reward_scale must be positive, got {self.reward_scale!r}")
        self.par_env = MultiSeekEnv(render_mode=render_mode, **kwargs)
        super().__init__()  # type: ignore[no-untyped-call, unused-ignore]  # ray: untyped
        self.render_mode = render_mode
        names: list[str] = list(self.par_env.possible_agents)
        self.possible_agents = list(names)
        no_agents: list[Any] = []  # until reset()
        self.agents = no_agents
        self.observation_spaces = {a: self.par_env.observation_space(a) for a in names}
        self.action_spaces = {a: self.par_env.action_space(a) for a in names}

    def reset(  # type: ignore[override,unused-ignore]
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[MultiAgentDict, MultiAgentDict]:
        obs, infos = self.par_env.reset(seed=seed, options=options)
        self.agents = list(self.par_env.agents)
        return _md(obs), _md(infos)

    def step(  # type: ignore[override,unused-ignore]
        self, action_dict: MultiAgentDict
    ) -> tuple[MultiAgentDict, MultiAgentDict, MultiAgentDict, MultiAgentDict, MultiAgentDict]:
        obs, rewards, terms, truncs, infos = self.par_env.step(
            {str(a): v for a, v in action_dict.items()}
        )
        self.agents = list(self.par_env.agents)
        ended = not self.agents
        terminateds, truncateds = _md(terms), _md(truncs)
        terminateds["__all__"] = all(terms.values())
        truncateds["__all__"] = all(truncs.values()) or (ended and not terminateds["__all__"])
        scaled = {a: self.reward_scale * r for a, r in rewards.items()}
        return _md(obs), _md(scaled), terminateds, truncateds, _md(infos)

    def render(self) -> Any:
        return self.par_env.render()

    def close(self) -> None:
        self.par_env.close()

    @property
    def unwrapped_env(self) -> MultiSeekEnv:
        """The PettingZoo env under the adapter."""
        return self.par_env


def _md(values: Mapping[str, Any]) -> MultiAgentDict:
    """A per-agent dict as RLlib types it."""
    out: MultiAgentDict = {}
    for key, value in values.items():
        out[key] = value
    return out


def make_env(config: Mapping[str, Any] | None = None) -> MultiSeekRLlibEnv:
    """The env creator RLlib calls with its ``env_config``."""
    return MultiSeekRLlibEnv(config)


def register_env(name: str = ENV_NAME) -> str:
    """Register the env with Ray's registry as ``name`` (use ``config.environment(name)``)."""
    _tune_register_env(name, make_env)
    return name


def policy_for(agent_id: AgentID, episode: Any = None, **kwargs: Any) -> str:
    """The policy mapping: every seeker shares ``seeker``, every target shares ``target``."""
    return SEEKER_POLICY if str(agent_id).startswith("seeker_") else TARGET_POLICY


class EpisodeMetricsCallback(RLlibCallback):
    """Logs, per ended episode, each side's return (mean over its agents), the env's own
    ``infos[...]["episode_*"]`` metrics (SPEC 4), its env steps and its sampling seconds (summed
    over the episode's chunks, as RLlib does for its own returns), as sums, so that
    per-iteration means are exact across env runners: ``multiseek/<name>`` summed and
    ``multiseek/episodes`` counted. (RLlib's own sampling timer is an exponential average
    over iterations, not a per-iteration figure.)"""

    def on_episode_end(
        self,
        *,
        episode: Any,
        prev_episode_chunks: list[Any] | None = None,
        metrics_logger: MetricsLogger | None = None,
        **kwargs: Any,
    ) -> None:
        if metrics_logger is None:
            return
        runner = kwargs.get("env_runner")
        env_config = getattr(getattr(runner, "config", None), "env_config", None) or {}
        scale = float(env_config.get("reward_scale", 1.0))
        infos = episode.get_infos(-1)
        summary = next(
            (
                {k.removeprefix("episode_"): v for k, v in info.items() if k.startswith("episode_")}
                for info in infos.values()
                if isinstance(info, dict)
                and info.get("episode_tracking_error_settled") is not None
                and not math.isnan(info["episode_tracking_error_settled"])
            ),
            None,
        )
        if summary is None:  # the episode was cut (not run to max_steps): no env metrics
            return
        chunks = [episode, *(prev_episode_chunks or [])]
        returns: dict[str, float] = {}
        for chunk in chunks:
            for aid, agent_episode in chunk.agent_episodes.items():
                ret = float(agent_episode.get_return()) / scale  # in the env's units
                returns[str(aid)] = returns.get(str(aid), 0.0) + ret
        seekers = [r for a, r in returns.items() if policy_for(a) == SEEKER_POLICY]
        targets = [r for a, r in returns.items() if policy_for(a) == TARGET_POLICY]
        values = {
            "episodes": 1.0,
            "seeker_return": float(np.mean(seekers)) if seekers else math.nan,
            "target_return": float(np.mean(targets)) if targets else math.nan,
            "tracking_error_settled": float(summary["tracking_error_settled"]),
            "collision_rate": float(summary["collision_rate"]),
            "episode_env_steps": float(sum(c.env_steps() for c in chunks)),
            "episode_s": float(sum(c.get_duration_s() for c in chunks)),
        }
        for key, value in values.items():
            metrics_logger.log_value(f"{METRIC_PREFIX}/{key}", value, reduce="sum")


@dataclass(frozen=True)
class PPOSettings:
    """PPO's hyperparameters and the sampling layout of a run: env runners (processes) and
    envs per runner; ``train_batch_size`` and ``minibatch_size`` count env steps; ``hiddens``
    the widths of the tanh MLPs of both policies."""

    algo: str = "ppo"
    num_env_runners: int = non_negative(1, integer=True)
    num_envs_per_env_runner: int = positive(1, integer=True)
    train_batch_size: int = positive(2000, integer=True)
    minibatch_size: int = positive(250, integer=True)
    num_epochs: int = positive(6, integer=True)
    lr: float = positive(3e-4)
    gamma: float = number(0.98, above=0, maximum=1)
    gae_lambda: float = within(0.95, 0.0, 1.0)
    hiddens: tuple[int, ...] = (64, 64)
    seed: int | None = 0
    #: env steps already trained (a restored run): the env runners' episodes start past them
    seed_start: int = non_negative(0, integer=True)

    def __post_init__(self) -> None:
        check_fields(self)


def build_config(
    env_config: Mapping[str, Any], settings: PPOSettings | None = None, **overrides: Any
) -> AlgorithmConfig:
    """An RLlib config (new API stack) training a ``seeker`` and a ``target`` policy at once
    on ``MultiSeekRLlibEnv(env_config)``; ``train_batch_size`` counts env steps. The value
    loss is not clipped: RLlib's default ``vf_clip_param=10`` caps the squared error of
    returns of order 100 (an entropy of ~3.5 nats a step) so that the critic never learns.
    ``overrides`` replace fields of ``settings`` (default ``PPOSettings()``)."""
    ppo = replace(settings or PPOSettings(), **overrides)
    if ppo.algo != "ppo":
        raise ValueError(f"algo must be 'ppo', got {ppo.algo!r}")
    from ray.rllib.algorithms.ppo import PPOConfig

    probe = MultiSeekRLlibEnv(env_config)
    policies = {policy_for(a) for a in probe.possible_agents}
    probe.close()
    model_config = {"fcnet_hiddens": list(ppo.hiddens), "fcnet_activation": "tanh"}
    module_specs = {p: RLModuleSpec(model_config=model_config) for p in sorted(policies)}
    return (
        PPOConfig()
        .environment(MultiSeekRLlibEnv, env_config=dict(env_config))
        .multi_agent(policies=policies, policy_mapping_fn=policy_for)
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs=module_specs))
        .env_runners(
            num_env_runners=ppo.num_env_runners,
            num_envs_per_env_runner=ppo.num_envs_per_env_runner,
            rollout_fragment_length="auto",
            # on a busy machine a batch can take minutes; RLlib's default (60 s) then returns
            # an empty iteration instead of waiting
            sample_timeout_s=900.0,
        )
        .learners(num_learners=0)
        .training(
            train_batch_size_per_learner=ppo.train_batch_size,
            minibatch_size=ppo.minibatch_size,
            num_epochs=ppo.num_epochs,
            lr=ppo.lr,
            gamma=ppo.gamma,
            lambda_=ppo.gae_lambda,
            vf_clip_param=math.inf,
        )
        .callbacks(EpisodeMetricsCallback)
        # RLlib seeds env runner w's envs with seed + w: from training_seed, not the
        # evaluation seeds 0-99
        .debugging(
            seed=None
            if ppo.seed is None
            else rllib_seed(ppo.seed, ppo.num_env_runners, ppo.seed_start)
        )
    )


def rllib_seed(seed: int, env_runners: int, start: int = 0) -> int:
    """The seed RLlib is given for training seed ``seed``: ``training_seed(seed, start)``
    (``start``: the env steps a restored run has already trained), folded so that every env
    runner's ``seed + w`` (and an evaluation runner's ``+ 1,000,000``) fits the 32 bits of
    numpy's global seed, which RLlib seeds with it; never under ``TRAINING_SEED_BASE``. The
    same number as ``training_seed`` for seeds 0-4 from the start."""
    span = 2**32 - 2 * TRAINING_SEED_BASE - env_runners - 1
    return TRAINING_SEED_BASE + (training_seed(seed, start) - TRAINING_SEED_BASE) % span


#: the file in a train-rllib checkpoint folder that says how far its run got
RUN_FILE = "multiseek_run.json"


def trained_env_steps(checkpoint: str | Path) -> int:
    """The env steps the run that wrote ``checkpoint`` had trained (``RUN_FILE``; 0 for a
    checkpoint without one)."""
    path = Path(checkpoint) / RUN_FILE
    if not path.is_file():
        return 0
    return int(json.loads(path.read_text()).get("env_steps", 0))


def iteration_figures(result: Mapping[str, Any]) -> dict[str, Any]:
    """One iteration's figures from an ``algo.train()`` result: each side's mean episode return,
    the seekers' settled tracking error and collision rate (means over the episodes that ended
    in this iteration; None where none did), env steps sampled, and two throughputs:
    ``env_steps_per_s`` = env steps of those episodes over their summed wall time (sampling
    speed of one env runner: env, policy inference and RLlib's connectors) and
    ``wall_env_steps_per_s`` = env steps sampled over the whole iteration (learning too)."""
    runners = result.get("env_runners", {})
    nested = runners.get(METRIC_PREFIX)
    sums: Mapping[str, Any] = (
        nested
        if isinstance(nested, Mapping)
        else {  # RLlib keeps the logged key "multiseek/<name>" flat
            k.split("/", 1)[1]: v for k, v in runners.items() if k.startswith(METRIC_PREFIX + "/")
        }
    )

    def number(value: Any) -> float:
        """A reported figure as a float, 0 where RLlib left it missing or NaN (an iteration
        that sampled nothing)."""
        x = float(value or 0.0)
        return x if math.isfinite(x) else 0.0

    episodes = number(sums.get("episodes"))

    def mean(key: str) -> float | None:
        if episodes <= 0 or key not in sums:
            return None
        return float(sums[key]) / episodes

    steps = number(runners.get("num_env_steps_sampled"))
    episode_s = number(sums.get("episode_s"))
    episode_steps = number(sums.get("episode_env_steps"))
    iteration_s = float(result.get("time_this_iter_s", math.nan))
    return {
        "iteration": int(result.get("training_iteration", 0)),
        "episodes": int(episodes),
        "seeker_return": mean("seeker_return"),
        "target_return": mean("target_return"),
        "tracking_error_settled": mean("tracking_error_settled"),
        "collision_rate": mean("collision_rate"),
        "env_steps": int(steps),
        "env_steps_per_s": episode_steps / episode_s if episode_s > 0 else None,
        "wall_env_steps_per_s": steps / iteration_s if iteration_s > 0 else None,
        "iteration_s": iteration_s,
    }


def env_runner_nodes(algo: Any) -> list[dict[str, str]]:
    """Where each remote env runner lives: its ``pid``, ``node_id`` and ``node_ip``."""

    def where(runner: Any) -> dict[str, str]:
        import os

        import ray

        return {
            "pid": str(os.getpid()),
            "node_id": ray.get_runtime_context().get_node_id(),
            "node_ip": ray.util.get_node_ip_address(),
        }

    return list(algo.env_runner_group.foreach_env_runner(where, local_env_runner=False))


def export_policy(
    algo: Any, path: Path, env_config: Mapping[str, Any], module_id: str = SEEKER_POLICY
) -> Path:
    """Write the deterministic actor of ``module_id`` (RLlib's default PPO MLP: actor encoder
    then ``pi`` head) as plain torch tensors, ``{"layers": [(W, b), ...], "activation",
    "action", "env_config"}``, loadable without Ray by ``multiseek.policies.load_policy``
    (``baselines.rllib_seeker`` acts with it). The copy is checked against the module's own
    ``forward_inference`` on random observations; a mismatch is a ValueError."""
    import torch

    from multiseek.policies import FORMAT, mlp_forward

    module = algo.get_module(module_id)
    linears = [
        m
        for part in (module.encoder.actor_encoder, module.pi)
        for m in part.modules()
        if isinstance(m, torch.nn.Linear)
    ]
    activation = str(module.model_config.get("fcnet_activation", "tanh"))
    env = MultiSeekRLlibEnv(env_config)
    agent = next(a for a in env.par_env.possible_agents if policy_for(a) == module_id)
    obs_space = env.par_env.observation_space(agent)
    act_space = env.par_env.action_space(agent)
    env.close()
    action = (
        {"type": "discrete", "n": int(act_space.n)}
        if isinstance(act_space, spaces.Discrete)
        else {"type": "box", "dim": int(np.prod(act_space.shape or (1,)))}
    )
    payload = {
        "format": FORMAT,
        "module_id": module_id,
        "layers": [
            (m.weight.detach().cpu().clone(), m.bias.detach().cpu().clone()) for m in linears
        ],
        "activation": activation,
        "action": action,
        "env_config": {k: v for k, v in env_config.items() if k not in ADAPTER_KEYS},
    }
    obs = torch.as_tensor(np.stack([obs_space.sample() for _ in range(64)]), dtype=torch.float32)
    with torch.no_grad():
        expected = module.forward_inference({"obs": obs})["action_dist_inputs"]
        got = mlp_forward(payload, obs)
    if not torch.allclose(expected, got, atol=1e-5):
        raise ValueError(f"exported {module_id!r} policy does not reproduce the RLlib module")
    torch.save(payload, path)
    return path


def training_env_config(
    *,
    n_seekers: int = 1,
    n_targets: int = 1,
    obs_mode: str = "rich",
    collision_weight: float = 10.0,
    target_reward: str = "entropy",
    n_particles: int | None = None,
    max_steps: int | None = None,
    reward_scale: float = 1.0,
) -> dict[str, Any]:
    """The ``env_config`` of a seeker-versus-learned-target training (``learned_target=True``):
    the ScenarioConfig fields, checked here (a bad field is a ValueError before Ray starts),
    and ``reward_scale``; ``n_particles`` and ``max_steps`` default to ScenarioConfig's."""
    config: dict[str, Any] = {
        "learned_target": True,
        "n_seekers": n_seekers,
        "n_targets": n_targets,
        "obs_mode": obs_mode,
        "collision_weight": collision_weight,
        "target_reward": target_reward,
    }
    if n_particles is not None:
        config["n_particles"] = n_particles
    if max_steps is not None:
        config["max_steps"] = max_steps
    ScenarioConfig(**config)
    if not (math.isfinite(reward_scale) and reward_scale > 0):
        raise ValueError(f"reward_scale must be positive, got {reward_scale}")
    return {**config, "reward_scale": reward_scale}


@dataclass
class TrainingRun:
    """What ``train`` did: ``meta`` (algorithm, env_config, runners, batch, the Ray cluster's
    nodes and CPUs, where the driver and each env runner ran), one ``iteration_figures`` dict
    per iteration (with ``wall_s``, seconds since the first iteration began) and the
    checkpoint folder (None without one)."""

    meta: dict[str, Any]
    iterations: list[dict[str, Any]] = field(default_factory=list)
    checkpoint: Path | None = None

    def to_json(self) -> dict[str, Any]:
        return {"meta": self.meta, "iterations": self.iterations}

    @property
    def env_steps(self) -> int:
        """Env steps sampled over the whole run."""
        return sum(int(f["env_steps"]) for f in self.iterations)


def iteration_row(fig: Mapping[str, Any]) -> list[Any]:
    """One iteration's figures in the order of ``ITERATION_COLUMNS``."""
    return table_row(fig, ITERATION_KEYS)


def _cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def train(
    env_config: Mapping[str, Any],
    *,
    iterations: int,
    settings: PPOSettings | None = None,
    address: str | None = None,
    num_cpus: int | None = None,
    checkpoint: str | Path | None = None,
    checkpoint_every: int = 10,
    restore: str | Path | None = None,
    max_minutes: float | None = None,
    progress: bool = True,
    on_iteration: Callable[[TrainingRun], None] | None = None,
) -> TrainingRun:
    """Train the ``seeker`` and ``target`` policies of ``build_config`` for ``iterations``
    iterations (fewer once ``max_minutes`` of wall time have passed after an iteration), on
    a local Ray instance of ``num_cpus`` CPUs or on the running cluster at ``address``; Ray
    is shut down at the end, also on an error. ``settings`` (default ``PPOSettings()``): its
    ``minibatch_size`` is capped at ``train_batch_size``. Writes a line per iteration to
    stdout (tqdm, with a bar unless ``progress`` is False) and calls ``on_iteration(run)``
    after each. With ``checkpoint`` (a folder) saves the algorithm there every
    ``checkpoint_every`` iterations and at the end, then the two policies for evaluation
    without Ray as ``<policy>_policy.pt`` (``export_policy``); ``restore`` continues from
    such a checkpoint."""
    if restore is not None and not Path(restore).is_dir():
        raise ValueError(f"restore {str(restore)!r} is not a checkpoint folder")
    import ray
    from tqdm import tqdm

    ckpt = None if checkpoint is None else Path(checkpoint).resolve()
    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
    try:
        ppo = settings or PPOSettings()
        ppo = replace(ppo, minibatch_size=min(ppo.minibatch_size, ppo.train_batch_size))
        done_before = 0 if restore is None else trained_env_steps(restore)
        if done_before:  # a restored run's episodes start past those it has trained on
            ppo = replace(ppo, seed_start=done_before)
        algo_config = build_config(env_config, ppo)
        if algo_config.seed is not None:
            # the learner builds its networks in this process, which RLlib does not seed (its
            # env runners it does): the same seed, the same initial weights
            from ray.rllib.utils.debug import update_global_seed_if_necessary

            update_global_seed_if_necessary("torch", algo_config.seed)
        trainer = algo_config.build_algo()
        if restore is not None:
            try:
                trainer.restore_from_path(str(Path(restore).resolve()))
            except (RuntimeError, KeyError, ValueError) as err:  # another setup's networks
                trainer.stop()
                first = str(err).strip().splitlines()[0] if str(err).strip() else repr(err)
                raise ValueError(
                    f"--restore {restore} was written by another setup (seekers, observation, "
                    f"network sizes) than this run's: {first}"
                ) from err
        run = TrainingRun(
            meta={
                "algo": ppo.algo,
                "env_config": dict(env_config),
                "env_runners": ppo.num_env_runners,
                "envs_per_runner": ppo.num_envs_per_env_runner,
                "batch": ppo.train_batch_size,
                "address": address,
                "nodes": [
                    {"node_id": n["NodeID"], "node_ip": n["NodeManagerAddress"]}
                    for n in ray.nodes()
                    if n.get("Alive")
                ],
                "driver_node_id": ray.get_runtime_context().get_node_id(),
                "env_runner_nodes": env_runner_nodes(trainer),
                "cluster_cpus": ray.cluster_resources().get("CPU"),
            },
            checkpoint=ckpt,
        )
        start = time.perf_counter()
        bar = tqdm(total=iterations, desc="train-rllib", disable=not progress)
        for runner in run.meta["env_runner_nodes"]:
            bar.write(
                f"env runner pid {runner['pid']} on node {runner['node_id']} ({runner['node_ip']})"
            )
        bar.write("  ".join(ITERATION_COLUMNS))
        for k in range(iterations):
            fig = iteration_figures(trainer.train())
            fig["wall_s"] = time.perf_counter() - start
            run.iterations.append(fig)
            bar.write("  ".join(_cell(v) for v in iteration_row(fig)))
            bar.update(1)
            if ckpt is not None and ((k + 1) % checkpoint_every == 0):
                save_checkpoint(trainer, ckpt, done_before + run.env_steps)
            if on_iteration is not None:
                on_iteration(run)
            if max_minutes is not None and fig["wall_s"] > 60 * max_minutes:
                bar.write(f"stopping: max_minutes {max_minutes} reached")
                break
        bar.close()
        if ckpt is not None:
            save_checkpoint(trainer, ckpt, done_before + run.env_steps)
            for module_id in (SEEKER_POLICY, TARGET_POLICY):
                export_policy(trainer, ckpt / f"{module_id}_policy.pt", env_config, module_id)
        trainer.stop()
    finally:
        ray.shutdown()
    return run


def save_checkpoint(trainer: Any, folder: Path, env_steps: int) -> None:
    """RLlib's checkpoint of ``trainer`` in ``folder`` and ``RUN_FILE`` beside it: the env
    steps trained so far (over every restore), which a restored run's episodes start past."""
    trainer.save_to_path(str(folder))
    (folder / RUN_FILE).write_text(json.dumps({"env_steps": int(env_steps)}) + "\n")


def plot_curves(history: list[dict[str, Any]], path: Path, title: str = "") -> None:
    """Per-iteration curves of ``TrainingRun.iterations`` against env steps: both sides'
    returns, the seekers' settled tracking error (metres) and collision rate, and the
    throughput of whole iterations (sampling and learning), as a figure file at ``path``."""

    def series(key: str) -> Any:
        return np.array([np.nan if f[key] is None else f[key] for f in history], dtype=float)

    steps = np.cumsum([f["env_steps"] for f in history]) / 1e3
    with curve_panels(path, title, 3, (13, 3.6), "env steps (thousands)") as axes:
        axes[0].plot(steps, series("seeker_return"), label="seeker")
        axes[0].plot(steps, series("target_return"), label="target")
        axes[0].set_ylabel("mean episode return")
        axes[0].legend()
        err = series("tracking_error_settled")
        axes[1].plot(steps, err, color="tab:red", alpha=0.35, label="per iteration")
        k = min(5, len(err))
        if k > 1:
            smooth = np.convolve(err, np.ones(k) / k, mode="valid")
            axes[1].plot(steps[k - 1 :], smooth, color="tab:red", label=f"mean of {k}")
        axes[1].set_ylabel("settled tracking error (m)")
        ax2 = axes[1].twinx()
        ax2.plot(steps, 100 * series("collision_rate"), color="tab:gray", lw=0.8)
        ax2.set_ylabel("collision steps (%)", color="tab:gray")
        axes[1].legend(loc="upper right")
        wall = [f["env_steps"] / f["iteration_s"] for f in history]
        axes[2].plot(steps, wall, color="tab:green")
        axes[2].set_ylabel("env steps/s, whole iteration")
