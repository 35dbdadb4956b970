"""MAPPO on ``MultiSeekTorchEnv``: a team of seekers trained with TorchRL (``train_team``).

Follows TorchRL's multi-agent PPO tutorial (``tutorials/sphinx-tutorials/multiagent_ppo.py``):

- actor: one ``MultiAgentMLP`` shared by every seeker (``share_params=True``,
  ``centralised=False``: each seeker sees its own observation) giving a ``TanhNormal`` over
  the continuous action ``[north, east]`` velocity fraction in ``[-1, 1]`` (``ProbabilisticActor``);
- critic: a centralised ``MultiAgentMLP`` (``centralised=True``, ``share_params=True``: the
  value of each seeker from every seeker's observation);
- ``GAE`` advantages, ``ClipPPOLoss``, a ``Collector`` of ``num_envs * steps_per_env`` env
  steps per iteration, a replay buffer with ``SamplerWithoutReplacement`` for the minibatches.

Every ``eval_every`` iterations the actor, sampling its ``TanhNormal`` as the controller
``mappo`` does (noise from a generator seeded by ``eval_seed``, so the evaluation is
reproducible), flies ``eval_envs`` episodes of the evaluation scenario (the default scenario
with the team's seekers, observation and action modes: ``collision_weight`` and the particle
count of the training config do not apply) from seeds ``eval_seed + i`` (default 10,000+, never
the comparison seeds 0-99); the best evaluated actor (lowest settled tracking error among those
with at most ``max_collision`` collision steps, else the lowest collision rate) is exported to
``out`` in the ``multiseek.policies`` format (``module_id`` ``mappo_seeker``, action
``tanh_box``) for ``baselines.mappo``. A checkpoint (networks, optimiser, history) is written
after every iteration so that ``resume=True`` continues a killed run.

With ``TeamConfig.co_train_target`` the training scenario has a learned target and a second
learner of the same make trains the ``target`` group in the same batches (the collector's policy
is a ``TensorDictSequential`` of both actors; each minibatch updates both losses); its actor of
the exported iteration goes beside ``out`` as ``<stem>.target.pt`` (``module_id``
``mappo_target``, ``baselines.mappo.MappoTarget``) and the checkpoint holds its learner too.

Needs the ``marl`` extra (TorchRL).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import (
    NormalParamExtractor,
    TensorDictModule,
    TensorDictModuleBase,
    TensorDictSequential,
)
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.modules import MultiAgentMLP, ProbabilisticActor, TanhNormal
from torchrl.objectives import ClipPPOLoss, ValueEstimators

from multiseek.config import ScenarioConfig, check_fields, non_negative, number, positive, within
from multiseek.integrations.curves import curve_panels, table_row
from multiseek.integrations.torchrl import SEEKER_GROUP, TARGET_GROUP, MultiSeekTorchEnv
from multiseek.policies import (
    TANH_BOX_SCALE,
    load_policy,
    mlp_forward,
    tanh_box_payload,
    tanh_normal_action,
)
from multiseek.rng import torch_rng_restored, training_seed

__all__ = [
    "ITERATION_COLUMNS",
    "MODULE_ID",
    "TARGET_MODULE_ID",
    "TARGET_RETURN",
    "TeamConfig",
    "TeamTrainingRun",
    "evaluate_actor",
    "export_team_policy",
    "iteration_columns",
    "iteration_row",
    "plot_curves",
    "target_policy_path",
    "train_team",
]

#: ``module_id`` of an exported team policy (``baselines.mappo`` checks it)
MODULE_ID = "mappo_seeker"
#: ``module_id`` of a co-trained target policy (``baselines.mappo.MappoTarget`` checks it)
TARGET_MODULE_ID = "mappo_target"
#: the columns of the per-iteration table (``iteration_row``)
ITERATION_COLUMNS = (
    "iteration",
    "env steps",
    "return",
    "settled err (m)",
    "collisions",
    "eval settled (m)",
    "eval collisions",
    "steps/s",
    "wall (s)",
)
#: the figure key of each column of ``ITERATION_COLUMNS``
ITERATION_KEYS = (
    "iteration",
    "env_steps",
    "return",
    "tracking_error_settled",
    "collision_rate",
    "eval_tracking_error_settled",
    "eval_collision_rate",
    "steps_per_s",
    "wall_s",
)
_OBS = (SEEKER_GROUP, "observation")
_ACTION = (SEEKER_GROUP, "action")
#: the iteration figure of the co-trained target's mean episode return (env units)
TARGET_RETURN = "target_return"


@dataclass(frozen=True)
class TeamConfig:
    """A MAPPO run: the training scenario, the sampling, the PPO and the evaluation settings.

    ``scenario``: ``ScenarioConfig`` fields of the training env (``n_seekers``,
    ``collision_weight``, ``n_particles``, ...; ``obs_mode`` and ``action_mode`` are fixed to
    ``rich`` and ``continuous``). ``minutes``/``iterations``: stop at the first iteration that
    passes either (both None: 10 iterations); minutes count the whole run across resumes.
    ``reward_scale`` multiplies the seeker reward the loss sees (figures stay in env units).
    ``co_train_target``: the training scenario has ``learned_target=True`` and a second PPO
    learner (its own shared actor over the targets, critic, loss and optimiser) trains the
    targets on their reward (scaled by ``reward_scale`` too) in the same batches; the
    evaluation stays against the scripted target.
    ``init_policy``: a team policy file (``module_id`` ``mappo_seeker``, the actor's widths,
    e.g. from ``multiseek imitate-team``) whose layers the actor starts from on a fresh run;
    ``critic_warmup``: the first iterations update the critic only (the actor is held, so
    a warm-started actor is not pulled by an untrained critic's advantages)."""

    n_seekers: int = positive(2, integer=True)
    scenario: dict[str, Any] = field(default_factory=lambda: {"collision_weight": 10.0})
    num_envs: int = positive(128, integer=True)
    steps_per_env: int = positive(100, integer=True)
    minutes: float | None = positive(None, optional=True)
    iterations: int | None = positive(None, integer=True, optional=True)
    epochs: int = positive(4, integer=True)
    minibatch: int = positive(1600, integer=True)
    lr: float = positive(3e-4)
    gamma: float = number(0.98, above=0, maximum=1)
    gae_lambda: float = number(0.95, above=0, maximum=1)
    clip_epsilon: float = positive(0.2)
    entropy_coeff: float = non_negative(1e-3)
    max_grad_norm: float = positive(1.0)
    reward_scale: float = positive(0.1)
    hidden: int = positive(128, integer=True)
    depth: int = non_negative(2, integer=True)
    seed: int = non_negative(0, integer=True)
    eval_every: int = non_negative(10, integer=True)
    eval_envs: int = positive(64, integer=True)
    eval_seed: int = non_negative(10_000, integer=True)
    #: the evaluated collision rate under which an actor may be the best (a fraction)
    max_collision: float = within(0.01, 0.0, 1.0)
    #: torch's intra-op threads (1: small MLPs on a shared machine run far faster)
    torch_threads: int = positive(1, integer=True)
    co_train_target: bool = False
    init_policy: str | None = None
    critic_warmup: int = non_negative(0, integer=True)

    def __post_init__(self) -> None:
        check_fields(self)
        if not isinstance(self.co_train_target, bool):
            raise ValueError(
                f"TeamConfig.co_train_target must be a bool, got {self.co_train_target!r}"
            )
        if self.init_policy is not None and not Path(self.init_policy).is_file():
            raise ValueError(f"TeamConfig.init_policy: no file at {self.init_policy!r}")
        for fixed in ("n_seekers", "obs_mode", "action_mode", "learned_target"):
            if fixed in self.scenario:
                raise ValueError(f"TeamConfig.scenario must not set {fixed!r}")
        train = self.train_config()  # a bad scenario field fails here
        if self.co_train_target and train.target_actions != "continuous":
            raise ValueError(
                "TeamConfig.co_train_target needs continuous target actions, got "
                f"scenario target_action_mode={train.target_action_mode!r}"
            )

    def train_config(self) -> ScenarioConfig:
        """The training scenario (``learned_target`` with ``co_train_target``)."""
        fields = self._team_fields()
        if self.co_train_target:
            fields["learned_target"] = True
        return ScenarioConfig(**fields, **self.scenario)

    def eval_config(self) -> ScenarioConfig:
        """The evaluation scenario: the default one with the team's modes (and the training
        scenario's mixture of target motions, ``target_motions``, when it has one)."""
        motions = self.scenario.get("target_motions", ())
        return ScenarioConfig(**self._team_fields(), target_motions=motions)

    def _team_fields(self) -> dict[str, Any]:
        return {"n_seekers": self.n_seekers, "obs_mode": "rich", "action_mode": "continuous"}

    @property
    def frames_per_batch(self) -> int:
        """Env steps (of ``num_envs`` envs) per iteration."""
        return self.num_envs * self.steps_per_env

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass
class TeamTrainingRun:
    """What ``train_team`` did: per-iteration figures, env steps, the exported model."""

    config: TeamConfig
    iterations: list[dict[str, Any]]
    env_steps: int
    wall_s: float
    model: Path | None
    best: dict[str, Any] | None
    checkpoint: Path | None

    def to_json(self) -> dict[str, Any]:
        return {
            "config": self.config.to_json(),
            "env_steps": self.env_steps,
            "wall_s": self.wall_s,
            "model": None if self.model is None else str(self.model),
            "checkpoint": None if self.checkpoint is None else str(self.checkpoint),
            "best": self.best,
            "iterations": self.iterations,
        }


# ------------------------------------------------------------------ networks
def _group_mlp(
    env: MultiSeekTorchEnv, group: str, outputs: int, centralised: bool, cfg: TeamConfig
) -> MultiAgentMLP:
    """The shared-parameter tanh MLP of ``group``: each agent's observation (every agent's, when
    ``centralised``) -> ``outputs`` per agent."""
    return MultiAgentMLP(
        n_agent_inputs=env.observation_spec[group, "observation"].shape[-1],
        n_agent_outputs=outputs,
        n_agents=len(env.group_map[group]),
        centralised=centralised,
        share_params=True,
        depth=cfg.depth,
        num_cells=cfg.hidden,
        activation_class=nn.Tanh,
    )


def build_actor(
    env: MultiSeekTorchEnv, cfg: TeamConfig, group: str = SEEKER_GROUP
) -> ProbabilisticActor:
    """The decentralised actor shared by the agents of ``group`` (``seeker``, or ``target``
    with a learned target): observation ``(B, n, obs)`` -> ``TanhNormal`` action ``(B, n, 2)``
    in ``[-1, 1]`` with its log-probability."""
    obs_key, action_key = (group, "observation"), (group, "action")
    extractor = NormalParamExtractor(
        scale_mapping=f"biased_softplus_{TANH_BOX_SCALE['bias']}_{TANH_BOX_SCALE['min_val']}",
        scale_lb=TANH_BOX_SCALE["lower_bound"],
    )
    # loc and scale of the 2-D action per agent
    net = nn.Sequential(_group_mlp(env, group, 4, False, cfg), extractor)
    module = TensorDictModule(net, in_keys=[obs_key], out_keys=[(group, "loc"), (group, "scale")])
    return ProbabilisticActor(
        module,
        spec=env.full_action_spec_unbatched[action_key],
        in_keys=[(group, "loc"), (group, "scale")],
        out_keys=[action_key],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0},
        return_log_prob=True,
        log_prob_key=(group, "action_log_prob"),
    )


def build_critic(
    env: MultiSeekTorchEnv, cfg: TeamConfig, group: str = SEEKER_GROUP
) -> TensorDictModule:
    """The centralised critic of ``group``: every agent's observation -> each agent's value
    ``(B, n, 1)``."""
    net = _group_mlp(env, group, 1, True, cfg)
    return TensorDictModule(
        net, in_keys=[(group, "observation")], out_keys=[(group, "state_value")]
    )


def _shared_mlp(actor: ProbabilisticActor) -> MultiAgentMLP:
    for module in actor.modules():
        if isinstance(module, MultiAgentMLP):
            return module
    raise ValueError("the actor has no MultiAgentMLP")


def _linear_indices(params: TensorDictBase) -> list[int]:
    """The indices of the linear layers in a ``MultiAgentMLP``'s parameters, input first."""
    return sorted({int(k[0]) for k in params.keys(include_nested=True, leaves_only=True)})


def actor_layers(actor: ProbabilisticActor) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """The shared actor MLP's ``(W, b)`` per linear layer, input first (detached copies)."""
    params = _shared_mlp(actor).params
    indices = _linear_indices(params)
    return [
        (
            params[str(i), "weight"].detach().clone().cpu(),
            params[str(i), "bias"].detach().clone().cpu(),
        )
        for i in indices
    ]


def load_actor_layers(actor: ProbabilisticActor, payload: dict[str, Any], label: str) -> None:
    """Copy a team policy payload's ``(W, b)`` layers into the actor's shared MLP; a
    ValueError names ``label`` (the file) when the module or the layer shapes differ."""
    if payload.get("module_id") != MODULE_ID:
        raise ValueError(
            f"{label} is not a team policy ({MODULE_ID!r}), got {payload.get('module_id')!r}"
        )
    params = _shared_mlp(actor).params
    indices = _linear_indices(params)
    layers = payload["layers"]
    shapes = [tuple(params[str(i), "weight"].shape) for i in indices]
    given = [tuple(w.shape) for w, _ in layers]
    if shapes != given:
        # the first layer's input is the observation (the seekers and the observation mode);
        # the rest are the hidden sizes (--hidden) and the depth
        what = (
            "another observation size (seekers, obs mode)"
            if given and shapes and given[0][1] != shapes[0][1]
            else "other hidden sizes or depth (--hidden)"
        )
        raise ValueError(f"{label} has layers {given}, the actor {shapes}: {what}")
    with torch.no_grad():
        for i, (w, b) in zip(indices, layers, strict=True):
            params[str(i), "weight"].copy_(torch.as_tensor(w))
            params[str(i), "bias"].copy_(torch.as_tensor(b))


def team_payload(
    actor: ProbabilisticActor,
    train_config: ScenarioConfig,
    extra: dict[str, Any],
    module_id: str = MODULE_ID,
) -> dict[str, Any]:
    """The actor as a ``multiseek.policies`` payload: ``layers`` map an observation to
    ``[loc (2), scale parameters (2)]``, ``multiseek.policies.tanh_normal_action`` acts.
    ``module_id``: ``MODULE_ID`` for the seeker team, ``TARGET_MODULE_ID`` for a co-trained
    target."""
    return tanh_box_payload(actor_layers(actor), train_config.to_dict(), module_id, extra)


def export_team_policy(
    actor: ProbabilisticActor,
    train_config: ScenarioConfig,
    path: Path,
    extra: dict[str, Any],
    *,
    module_id: str = MODULE_ID,
) -> None:
    """Write ``team_payload`` of the actor to ``path`` (``torch.save``)."""
    torch.save(team_payload(actor, train_config, extra, module_id), path)


def target_policy_path(team_path: Path) -> Path:
    """Where the co-trained target's policy goes beside the team policy ``team_path``:
    ``<stem>.target.pt`` (``team.pt`` -> ``team.target.pt``)."""
    return team_path.with_name(f"{team_path.stem}.target.pt")


# ---------------------------------------------------------------- evaluation
def evaluate_actor(
    actor: ProbabilisticActor | Path,
    config: ScenarioConfig,
    n_envs: int,
    seed: int,
    sample: bool = True,
) -> dict[str, float]:
    """One episode in each of ``n_envs`` envs of ``config`` (seeds ``seed + i``) with the
    actor (or an exported team policy file) acting as the controller ``mappo`` does: sampling
    its ``TanhNormal`` (noise from ``numpy.random.default_rng(seed)``), or ``tanh(loc)`` with
    ``sample=False``. Returns the means of the SPEC 4 ``tracking_error_settled`` (metres) and
    ``collision_rate`` (fraction of steps) over the episodes and their standard errors
    (``*_se``)."""
    if isinstance(actor, Path):
        payload = load_policy(actor)
        if payload.get("module_id") != MODULE_ID:
            raise ValueError(f"{str(actor)!r} is not a team policy ({MODULE_ID!r})")
    else:
        payload = team_payload(actor, config, {})
    rng = np.random.default_rng(seed)
    env = MultiSeekTorchEnv(n_envs, config=config, seed=seed)
    td = env.reset()
    out: dict[str, float] = {}
    with torch.no_grad():
        for _ in range(config.max_steps):
            net_out = mlp_forward(payload, td.get(_OBS))
            noise = rng.standard_normal((n_envs, config.n_seekers, 2)) if sample else None
            td.set(_ACTION, tanh_normal_action(payload, net_out, noise).float())
            td = env.step(td)["next"]
        for key in ("tracking_error_settled", "collision_rate"):
            values = td.get((SEEKER_GROUP, "info", f"episode_{key}"))[:, 0].numpy()
            values = values[np.isfinite(values)].astype(np.float64)
            out[key] = float(values.mean()) if values.size else math.nan
            se = values.std(ddof=1) / math.sqrt(values.size) if values.size > 1 else math.nan
            out[f"{key}_se"] = float(se)
    return out


#: metres of settled error one unit of collision rate above the limit costs in ``selection_order``
COLLISION_PENALTY_M = 100.0


def selection_order(figures: dict[str, float], max_collision: float) -> tuple[int, float]:
    """Order of evaluated actors (lower is better): those within the collision limit by
    settled error (m); then the others by settled error plus ``COLLISION_PENALTY_M`` per unit
    of collision rate above the limit (1 % over costs 1 m)."""
    err, coll = figures["tracking_error_settled"], figures["collision_rate"]
    if not math.isfinite(err):
        return (2, math.inf)
    if coll <= max_collision:
        return (0, err)
    return (1, err + COLLISION_PENALTY_M * (coll - max_collision))


# ------------------------------------------------------------------ training
def _episode_figures(data: TensorDictBase, co_train_target: bool = False) -> dict[str, float]:
    """Means over the episodes that ended in a batch: seeker return (env units, the first
    seeker's), settled tracking error (m) and collision rate; with ``co_train_target`` the
    first target's return too (``TARGET_RETURN``)."""
    done = data.get(("next", "done"))[..., 0]
    out: dict[str, float] = {}
    for key in ("tracking_error_settled", "collision_rate"):
        values = data.get(("next", SEEKER_GROUP, "info", f"episode_{key}"))[..., 0][done]
        values = values[torch.isfinite(values)]
        out[key] = float(values.mean()) if values.numel() else math.nan
    out["return"] = _episode_return(data, SEEKER_GROUP, int(done.sum()))
    if co_train_target:
        out[TARGET_RETURN] = _episode_return(data, TARGET_GROUP, int(done.sum()))
    return out


def _episode_return(data: TensorDictBase, group: str, n_done: int) -> float:
    """The first agent of ``group``'s reward summed over a batch ``(B, T)`` per ended episode
    (env units), or its mean per step times ``T`` when no episode ended."""
    reward = data.get(("next", group, "reward"))[..., 0, 0]  # (B, T) the group's first agent
    steps = data.shape[-1]
    return float(reward.sum()) / max(n_done, 1) if n_done else float(reward.mean()) * steps


def _ppo_learner(
    actor: ProbabilisticActor, critic: TensorDictModule, cfg: TeamConfig, group: str
) -> tuple[ClipPPOLoss, torch.optim.Adam]:
    """The ``ClipPPOLoss`` (with its GAE estimator) and Adam optimiser of one group's actor and
    critic, on that group's keys; the target's advantage and value target are kept under its
    group (the seeker's at the root, as before co-training existed)."""
    loss = ClipPPOLoss(
        actor_network=actor,
        critic_network=critic,
        clip_epsilon=cfg.clip_epsilon,
        entropy_coeff=cfg.entropy_coeff,
        # each minibatch's advantages standardised over all of it, the agents' dimension
        # included (one shared actor; the loss warns of that dimension). TorchRL's MAPPO
        # example turns this off instead; every shipped team was trained with it on
        normalize_advantage=True,
    )
    keys: dict[str, Any] = {
        "reward": (group, "reward"),
        "action": (group, "action"),
        "sample_log_prob": (group, "action_log_prob"),
        "value": (group, "state_value"),
        "done": (group, "done"),
        "terminated": (group, "terminated"),
    }
    if group != SEEKER_GROUP:
        keys.update(advantage=(group, "advantage"), value_target=(group, "value_target"))
    loss.set_keys(**keys)
    loss.make_value_estimator(ValueEstimators.GAE, gamma=cfg.gamma, lmbda=cfg.gae_lambda)
    return loss, torch.optim.Adam(loss.parameters(), lr=cfg.lr)


def _with_target_return(
    items: tuple[str, ...], entry: str, co_train_target: bool
) -> tuple[str, ...]:
    """``items`` (the iteration table's columns or keys) with ``entry`` after the seekers'
    return (the third item) when co-training."""
    return (*items[:3], entry, *items[3:]) if co_train_target else items


def iteration_columns(co_train_target: bool = False) -> tuple[str, ...]:
    """``ITERATION_COLUMNS``, with the target's return after the seekers' when co-training."""
    return _with_target_return(ITERATION_COLUMNS, "target return", co_train_target)


def iteration_row(f: dict[str, Any], co_train_target: bool = False) -> list[Any]:
    """A row of ``iteration_columns(co_train_target)`` for one iteration's figures (None
    where there was no evaluation)."""
    return table_row(f, _with_target_return(ITERATION_KEYS, TARGET_RETURN, co_train_target))


def train_team(
    cfg: TeamConfig,
    out: Path | None,
    checkpoint: Path | None = None,
    resume: bool = False,
    progress: bool = True,
    on_iteration: Callable[[TeamTrainingRun], None] | None = None,
    snapshots: Path | None = None,
) -> TeamTrainingRun:
    """Train a seeker team with MAPPO; the best evaluated actor goes to ``out`` (the last one
    when ``eval_every`` is 0), the run's state to ``checkpoint`` after every iteration
    (``resume=True`` continues from it: the figures, the networks, the optimiser);
    ``snapshots``: a folder that keeps every evaluated actor as ``iter<N>.pt`` (and, when
    co-training, the target's as ``iter<N>.target.pt``)."""
    if snapshots is not None and not snapshots.is_dir():
        raise ValueError(f"snapshots folder {str(snapshots)!r} does not exist")
    if resume and (checkpoint is None or not checkpoint.is_file()):
        raise ValueError(f"--resume: no checkpoint at {str(checkpoint)!r}")
    threads_before = torch.get_num_threads()
    torch.set_num_threads(cfg.torch_threads)
    try:
        # _train seeds torch's global generators: the caller's torch random state is kept
        cuda = str(cfg.train_config().device).startswith("cuda")
        with torch_rng_restored(cuda=cuda):
            return _train(cfg, out, checkpoint, resume, progress, on_iteration, snapshots)
    finally:
        torch.set_num_threads(threads_before)


def _train(
    cfg: TeamConfig,
    out: Path | None,
    checkpoint: Path | None,
    resume: bool,
    progress: bool,
    on_iteration: Callable[[TeamTrainingRun], None] | None,
    snapshots: Path | None,
) -> TeamTrainingRun:
    torch.manual_seed(cfg.seed)
    train_config = cfg.train_config()
    history: list[dict[str, Any]] = []
    env_steps, wall_before, best = 0, 0.0, None
    state = None
    if resume and checkpoint is not None:
        state = torch.load(checkpoint, weights_only=False)
        saved = TeamConfig(**state["config"])
        if {**saved.to_json(), "minutes": None, "iterations": None} != {
            **cfg.to_json(),
            "minutes": None,
            "iterations": None,
        }:
            raise ValueError(f"--resume: {str(checkpoint)!r} was written by another setup")
        history, env_steps, wall_before, best = (
            state["history"],
            state["env_steps"],
            state["wall_s"],
            state["best"],
        )
        torch.manual_seed(cfg.seed + len(history))
    start_iteration = len(history)
    # training episodes from training_seed (apart from the evaluation seeds 0-99 and the
    # selection seeds 10,000+); a resumed run starts past the sub-envs' seeds before it
    env = MultiSeekTorchEnv(
        cfg.num_envs,
        config=train_config,
        seed=training_seed(cfg.seed, start_iteration * cfg.num_envs),
    )
    actor = build_actor(env, cfg)
    critic = build_critic(env, cfg)
    loss, optimiser = _ppo_learner(actor, critic, cfg, SEEKER_GROUP)
    if state is not None:
        loss.load_state_dict(state["loss"])
        optimiser.load_state_dict(state["optimiser"])
    elif cfg.init_policy is not None:
        load_actor_layers(actor, load_policy(cfg.init_policy), repr(cfg.init_policy))
    #: (group, loss, optimiser) of each learner: the seekers, then a co-trained target
    learners = [(SEEKER_GROUP, loss, optimiser)]
    policy: TensorDictModuleBase = actor
    target_actor = None
    if cfg.co_train_target:
        target_actor = build_actor(env, cfg, TARGET_GROUP)
        target_critic = build_critic(env, cfg, TARGET_GROUP)
        target_loss, target_optimiser = _ppo_learner(target_actor, target_critic, cfg, TARGET_GROUP)
        if state is not None:
            target_loss.load_state_dict(state[f"{TARGET_GROUP}_loss"])
            target_optimiser.load_state_dict(state[f"{TARGET_GROUP}_optimiser"])
        learners.append((TARGET_GROUP, target_loss, target_optimiser))
        policy = TensorDictSequential(actor, target_actor)
    collector = Collector(
        env,
        policy,
        frames_per_batch=cfg.frames_per_batch,
        total_frames=-1,
        auto_register_policy_transforms=False,
    )
    buffer = ReplayBuffer(
        storage=LazyTensorStorage(cfg.frames_per_batch),
        sampler=SamplerWithoutReplacement(),
        batch_size=cfg.minibatch,
    )

    def export(path: Path, info: dict[str, Any]) -> None:
        """The team policy at ``path`` and, when co-training, the target's beside it."""
        export_team_policy(actor, train_config, path, info)
        if target_actor is not None:
            target_path = target_policy_path(path)
            export_team_policy(
                target_actor, train_config, target_path, info, module_id=TARGET_MODULE_ID
            )

    max_iterations = cfg.iterations
    if max_iterations is None and cfg.minutes is None:
        max_iterations = 10
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=max_iterations, initial=start_iteration, desc="train-team", unit="it")
    t_start = time.perf_counter()
    run = TeamTrainingRun(cfg, history, env_steps, wall_before, None, best, checkpoint)
    model_written = False
    try:
        iterator = iter(collector)
        # a resumed run whose budget (iterations, or minutes over every part) is already spent
        # trains nothing more
        spent = (max_iterations is not None and start_iteration >= max_iterations) or (
            cfg.minutes is not None and wall_before >= cfg.minutes * 60
        )
        if out is not None and out.is_file():
            run.model = out
        while not spent:
            iteration = len(history) + 1
            t0 = time.perf_counter()
            data = next(iterator)
            sample_s = time.perf_counter() - t0
            figures = _episode_figures(data, cfg.co_train_target)
            for group, group_loss, _ in learners:
                data.set(
                    ("next", group, "reward"),
                    data.get(("next", group, "reward")) * cfg.reward_scale,
                )
                with torch.no_grad():
                    group_loss.value_estimator(
                        data,
                        params=group_loss.critic_network_params,
                        target_params=group_loss.target_critic_network_params,
                    )
            buffer.extend(data.reshape(-1))
            losses: dict[str, list[float]] = {group: [] for group, _, _ in learners}
            for _ in range(cfg.epochs):
                for _ in range(max(cfg.frames_per_batch // cfg.minibatch, 1)):
                    minibatch = buffer.sample()
                    for group, group_loss, group_optimiser in learners:
                        terms = group_loss(minibatch)
                        total = terms["loss_critic"]
                        if iteration > cfg.critic_warmup:
                            total = total + terms["loss_objective"] + terms["loss_entropy"]
                        total.backward()
                        torch.nn.utils.clip_grad_norm_(group_loss.parameters(), cfg.max_grad_norm)
                        group_optimiser.step()
                        group_optimiser.zero_grad()
                        losses[group].append(float(total.detach()))
            collector.update_policy_weights_()
            env_steps += cfg.frames_per_batch
            wall = wall_before + time.perf_counter() - t_start
            row: dict[str, Any] = {
                "iteration": iteration,
                "env_steps": env_steps,
                **figures,
                "loss": float(np.mean(losses[SEEKER_GROUP])),
                "sample_s": sample_s,
                "update_s": time.perf_counter() - t0 - sample_s,
                "steps_per_s": cfg.frames_per_batch / sample_s,
                "wall_s": wall,
            }
            if cfg.co_train_target:
                row["target_loss"] = float(np.mean(losses[TARGET_GROUP]))
            finished = (max_iterations is not None and iteration >= max_iterations) or (
                cfg.minutes is not None and wall >= cfg.minutes * 60
            )
            if cfg.eval_every and (iteration % cfg.eval_every == 0 or finished):
                ev = evaluate_actor(actor, cfg.eval_config(), cfg.eval_envs, cfg.eval_seed)
                row["eval_tracking_error_settled"] = ev["tracking_error_settled"]
                row["eval_collision_rate"] = ev["collision_rate"]
                if snapshots is not None:
                    info = {"iteration": iteration, "env_steps": env_steps, **ev}
                    export(snapshots / f"iter{iteration}.pt", info)
                if best is None or selection_order(ev, cfg.max_collision) < selection_order(
                    {
                        "tracking_error_settled": best["eval_tracking_error_settled"],
                        "collision_rate": best["eval_collision_rate"],
                    },
                    cfg.max_collision,
                ):
                    best = {k: row[k] for k in ("iteration", "env_steps", "wall_s")}
                    best["eval_tracking_error_settled"] = ev["tracking_error_settled"]
                    best["eval_collision_rate"] = ev["collision_rate"]
                    if out is not None:
                        export(out, best)
                        model_written = True
            elif not cfg.eval_every and out is not None:
                export(out, {"iteration": iteration})
                model_written = True
            history.append(row)
            run.env_steps, run.wall_s, run.best = env_steps, wall, best
            run.model = out if (model_written or (out is not None and out.is_file())) else None
            if checkpoint is not None:
                saved_state = {
                    "config": cfg.to_json(),
                    "history": history,
                    "env_steps": env_steps,
                    "wall_s": wall,
                    "best": best,
                    "loss": loss.state_dict(),
                    "optimiser": optimiser.state_dict(),
                }
                for group, group_loss, group_optimiser in learners[1:]:  # the target's
                    saved_state[f"{group}_loss"] = group_loss.state_dict()
                    saved_state[f"{group}_optimiser"] = group_optimiser.state_dict()
                torch.save(saved_state, checkpoint)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(
                    steps=env_steps,
                    err=f"{figures['tracking_error_settled']:.2f}",
                    coll=f"{figures['collision_rate']:.3f}",
                    sps=f"{row['steps_per_s']:.0f}",
                )
            if on_iteration is not None:
                on_iteration(run)
            if finished:
                break
    finally:
        collector.shutdown()
        if bar is not None:
            bar.close()
    return run


def plot_curves(iterations: list[dict[str, Any]], path: Path, title: str) -> None:
    """Training curves against env steps: return (the seekers', and a co-trained target's
    when the figures have it), settled tracking error (training episodes and evaluations),
    collision rate; a PNG (or any matplotlib format) at ``path``."""
    co_trained = any(f.get(TARGET_RETURN) is not None for f in iterations)
    curves: tuple[tuple[int, str, str, str], ...] = (
        (0, "return", "training", "seeker episode return (training reward)"),
        (1, "tracking_error_settled", "training", "settled tracking error (m)"),
        (1, "eval_tracking_error_settled", "evaluation (seeds 10,000+)", ""),
        (2, "collision_rate", "training", "collision rate (fraction of steps)"),
        (2, "eval_collision_rate", "evaluation (seeds 10,000+)", ""),
    )
    if co_trained:
        curves = (
            (0, "return", "seekers", "episode return (training reward)"),
            (0, TARGET_RETURN, "learned target", ""),
            *curves[1:],
        )
    with curve_panels(path, title, 3, (14, 4), "env steps") as axes:
        for ax_index, key, label, ylabel in curves:
            pts = [(f["env_steps"], f[key]) for f in iterations if f.get(key) is not None]
            if pts:
                xs, ys = zip(*pts, strict=True)
                style = "o-" if key.startswith("eval") else "-"
                axes[ax_index].plot(xs, ys, style, ms=3, label=label)
            if ylabel:
                axes[ax_index].set_ylabel(ylabel)
        axes[1].set_yscale("log")
        axes[1].legend()
        axes[2].legend()
        if co_trained:
            axes[0].legend()
