"""DAgger (Ross, Gordon and Bagnell 2011) for a seeker team: the shared tanh MLP of a
``train-team`` policy learns to act as an expert controller (by default the joint greedy
planner) on the states that the MLP itself visits. Its file is a team policy (``module_id``
``mappo_seeker``) that the controller ``mappo`` flies and that ``multiseek train-team
--init`` starts MAPPO from.

Round 0 lets the expert fly and records, for every seeker and step, the seeker's ``rich``
observation and the expert's velocity fraction ``[north, east]`` (its action in a
``continuous`` env); every later round lets the MLP fly (sampling its ``TanhNormal``) and
records the expert's action at the states reached. After each round the MLP is fitted to all
the data so far (mean squared error of ``tanh(loc)`` to the expert's velocity). The scale of
the policy's ``TanhNormal`` is held at ``scale`` (the scale parameters' weights are zero).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.base import Controller, make
from baselines.mappo import MODULE_ID, tanh_box_velocity
from multiseek.config import ScenarioConfig, check_fields, non_negative, positive
from multiseek.env import MultiSeekEnv
from multiseek.metrics import Z_95, mean_interval
from multiseek.policies import tanh_box_payload, tanh_box_scale_parameter
from multiseek.rng import torch_rng_restored
from multiseek.rollout import rollout
from multiseek.views import BeliefView

#: the columns of the rounds table (``ImitationRun.rounds``)
ROUND_COLUMNS = (
    "round",
    "flown by",
    "samples",
    "fit loss",
    "settled m",
    "collision %",
    "sep. viol. %",
)


@dataclass(frozen=True)
class ImitationConfig:
    """A DAgger run. ``expert``: a registered controller and its constructor ``settings``;
    ``scenario``: ``ScenarioConfig`` fields (``obs_mode`` and ``action_mode`` are fixed to
    ``rich`` and ``continuous``, as in ``train-team``); ``target_motions``: the targets the
    episodes cycle through (empty: the scenario's); ``rounds`` of ``episodes`` each (seeds
    from ``first_seed``, round after round), then one more round flown by the final MLP
    that only measures it; ``hidden``/``depth``: the MLP (``train-team``'s ``--hidden``, depth
    2); ``epochs`` passes over all the data after each round, minibatches of ``batch``,
    Adam at ``lr``; ``scale``: the ``TanhNormal`` scale the policy flies with."""

    n_seekers: int = positive(2, integer=True)
    expert: str = "greedy"
    expert_settings: dict[str, Any] = field(default_factory=dict)
    scenario: dict[str, Any] = field(default_factory=dict)
    #: target motions the episodes cycle through (episode ``first_seed + k`` flies
    #: ``target_motions[k % len]``); empty: the scenario's own
    target_motions: tuple[str, ...] = ()
    # the episodes
    rounds: int = positive(5, integer=True)
    episodes: int = positive(48, integer=True)
    first_seed: int = non_negative(20_000, integer=True)
    workers: int = positive(2, integer=True)
    # the policy
    hidden: int = positive(64, integer=True)
    depth: int = positive(2, integer=True)
    scale: float = positive(0.1)
    # the fit
    epochs: int = positive(30, integer=True)
    batch: int = positive(512, integer=True)
    lr: float = positive(1e-3)
    seed: int = 0

    def __post_init__(self) -> None:
        check_fields(self)
        for fixed in ("n_seekers", "obs_mode", "action_mode"):
            if fixed in self.scenario:
                raise ValueError(f"ImitationConfig.scenario must not set {fixed!r}")
        tanh_box_scale_parameter(self.scale)  # a scale the mapping cannot give fails here
        ScenarioConfig(target_motions=self.target_motions)  # the core's check of the names
        self.env_config()  # a bad scenario field fails here
        make(self.expert, self.env_config(), seed=0, **self.expert_settings)

    def env_config(self, target_motion: str | None = None) -> ScenarioConfig:
        """The scenario the expert and the MLP fly (with ``target_motion``, if given)."""
        fields = dict(self.scenario)
        if target_motion is not None:
            fields["target_motion"] = target_motion
        return ScenarioConfig(
            n_seekers=self.n_seekers, obs_mode="rich", action_mode="continuous", **fields
        )

    def target_motion(self, seed: int) -> str | None:
        """The target motion of the episode of ``seed`` (None: the scenario's)."""
        if not self.target_motions:
            return None
        return self.target_motions[(seed - self.first_seed) % len(self.target_motions)]

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass
class ImitationRun:
    """What ``imitate_team`` did: a row per round (``ROUND_COLUMNS``' figures), the samples
    aggregated, the policy file written."""

    config: ImitationConfig
    rounds: list[dict[str, Any]]
    samples: int
    model: Path | None

    def to_json(self) -> dict[str, Any]:
        return {
            "config": self.config.to_json(),
            "samples": self.samples,
            "model": None if self.model is None else str(self.model),
            "rounds": self.rounds,
        }


class LabelledSeeker:
    """The policy of every seeker in a DAgger episode: records each seeker's observation and
    the expert's velocity fraction for it, then flies the expert's action (``payload`` None)
    or a sample of the MLP ``payload`` (its noise from a generator seeded by ``reset``).
    ``observations`` and ``actions``: the lists it appends to (new ones by default)."""

    def __init__(
        self,
        expert: Controller,
        payload: Mapping[str, Any] | None,
        observations: list[NDArray[np.float32]] | None = None,
        actions: list[NDArray[np.float64]] | None = None,
    ) -> None:
        self.expert = expert
        self.payload = None if payload is None else dict(payload)
        self.rng = np.random.default_rng(0)
        #: the record (lists to append to: seekers of several envs may share one)
        self.observations = [] if observations is None else observations
        self.actions = [] if actions is None else actions

    def reset(self, seed: int | None = None) -> None:
        self.expert.reset(seed)
        self.rng = np.random.default_rng(seed)

    def __call__(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        label = np.asarray(self.expert.act(observation, view), dtype=np.float64)
        self.observations.append(np.asarray(observation, dtype=np.float32).copy())
        self.actions.append(label)
        if self.payload is None:
            return label.astype(np.float32)
        return tanh_box_velocity(self.payload, observation, self.rng).astype(np.float32)


def collect(task: tuple[ImitationConfig, Mapping[str, Any] | None, list[int]]) -> dict[str, Any]:
    """The episodes ``seeds`` flown by the expert (``payload`` None) or the MLP: the
    observations ``(n, dim)``, the expert's actions ``(n, 2)`` and each episode's settled
    error (m), collision and separation rates."""
    cfg, payload, seeds = task
    envs: dict[str | None, tuple[MultiSeekEnv, LabelledSeeker]] = {}
    observations: list[NDArray[np.float32]] = []
    actions: list[NDArray[np.float64]] = []
    episodes = []
    for seed in seeds:
        motion = cfg.target_motion(seed)
        if motion not in envs:
            config = cfg.env_config(motion)
            expert = make(cfg.expert, config, seed=0, **cfg.expert_settings)
            labelled = LabelledSeeker(expert, payload, observations, actions)
            envs[motion] = MultiSeekEnv(config=config), labelled
        env, seeker = envs[motion]
        metrics = rollout(env, dict.fromkeys(env.seekers, seeker), seed=seed).metrics
        episodes.append(
            {
                "seed": seed,
                "target_motion": env.config.target_motion,
                "settled_m": float(metrics["tracking_error_settled"]),
                "collision_rate": float(metrics["collision_rate"]),
                "separation_rate": float(metrics["seeker_separation_violations"]),
            }
        )
    env = next(iter(envs.values()))[0]
    dim = int(np.prod(env.observation_space(env.seekers[0]).shape or (0,)))
    return {
        "observations": np.asarray(observations, dtype=np.float32).reshape(-1, dim),
        "actions": np.asarray(actions, dtype=np.float32).reshape(-1, 2),
        "episodes": episodes,
    }


def build_mlp(n_inputs: int, cfg: ImitationConfig) -> Any:
    """The tanh MLP ``n_inputs -> [loc (2), scale parameters (2)]`` of a team policy, its
    scale rows zero and biased to ``cfg.scale``."""
    import torch
    from torch import nn

    with torch_rng_restored():  # the initial weights from cfg.seed; the caller's state kept
        torch.manual_seed(cfg.seed)
        layers: list[nn.Module] = []
        width = n_inputs
        for _ in range(cfg.depth):
            layers += [nn.Linear(width, cfg.hidden), nn.Tanh()]
            width = cfg.hidden
        last = nn.Linear(width, 4)
    with torch.no_grad():
        last.weight[2:].zero_()
        last.bias[2:].fill_(tanh_box_scale_parameter(cfg.scale))
    return nn.Sequential(*layers, last)


def fit(
    net: Any,
    observations: NDArray[np.float32],
    actions: NDArray[np.float32],
    cfg: ImitationConfig,
    generator: Any,
) -> float:
    """``cfg.epochs`` passes of Adam over the data, minimising the mean squared error of
    ``tanh(loc)`` to the expert's velocity fractions; the scale rows stay as built. Returns
    the last epoch's mean loss."""
    import torch

    obs = torch.as_tensor(observations)
    target = torch.as_tensor(actions)
    optimiser = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    last = net[-1]
    loss_sum = math.nan
    for _ in range(cfg.epochs):
        order = torch.randperm(obs.shape[0], generator=generator)
        loss_sum, batches = 0.0, 0
        for start in range(0, obs.shape[0], cfg.batch):
            rows = order[start : start + cfg.batch]
            loss = ((torch.tanh(net(obs[rows])[:, :2]) - target[rows]) ** 2).mean()
            optimiser.zero_grad()
            loss.backward()
            last.weight.grad[2:] = 0.0  # the scale rows are not fitted
            last.bias.grad[2:] = 0.0
            optimiser.step()
            loss_sum += float(loss.detach())
            batches += 1
        loss_sum /= max(batches, 1)
    return loss_sum


def mlp_layers(net: Any) -> list[tuple[Any, Any]]:
    """The MLP's ``(W, b)`` per linear layer, input first (detached copies)."""
    from torch import nn

    return [
        (m.weight.detach().clone(), m.bias.detach().clone())
        for m in net
        if isinstance(m, nn.Linear)
    ]


def imitate_team(
    cfg: ImitationConfig,
    out: Path | None,
    progress: bool = True,
    on_round: Callable[[ImitationRun], None] | None = None,
    dataset: Path | None = None,
) -> ImitationRun:
    """Run DAgger (module docstring); the final MLP goes to ``out`` as a team policy, and
    every label so far to ``dataset`` (``.npz``: ``observations``, ``actions``, ``round``)
    after each round."""
    import torch

    config = cfg.env_config()
    run = ImitationRun(cfg, [], 0, None)
    observations: list[NDArray[np.float32]] = []
    actions: list[NDArray[np.float32]] = []
    rounds_of: list[NDArray[np.int16]] = []
    net: Any = None
    payload: dict[str, Any] | None = None
    generator = torch.Generator().manual_seed(cfg.seed)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=(cfg.rounds + 1) * cfg.episodes, desc="imitate-team", unit="ep")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with ProcessPoolExecutor(cfg.workers) as pool:
            for index in range(cfg.rounds + 1):
                first = cfg.first_seed + index * cfg.episodes
                seeds = list(range(first, first + cfg.episodes))
                chunks = [seeds[i :: cfg.workers] for i in range(cfg.workers)]
                episodes: list[dict[str, Any]] = []
                for part in pool.map(collect, [(cfg, payload, c) for c in chunks if c]):
                    observations.append(part["observations"])
                    actions.append(part["actions"])
                    rounds_of.append(np.full(len(part["actions"]), index, dtype=np.int16))
                    episodes.extend(part["episodes"])
                    if bar is not None:
                        bar.update(len(part["episodes"]))
                row = _round_row(index, payload is None, episodes)
                obs, act = np.concatenate(observations), np.concatenate(actions)
                if dataset is not None:
                    rounds = np.concatenate(rounds_of)
                    np.savez_compressed(dataset, observations=obs, actions=act, round=rounds)
                if index < cfg.rounds:
                    if net is None:
                        net = build_mlp(obs.shape[1], cfg)
                    row["fit_loss"] = fit(net, obs, act, cfg, generator)
                    row["samples"] = int(obs.shape[0])
                    run.samples = int(obs.shape[0])
                    training = {"method": "dagger", "rounds": index + 1, **cfg.to_json()}
                    payload = tanh_box_payload(
                        mlp_layers(net), config.to_dict(), MODULE_ID, training
                    )
                    if out is not None:
                        torch.save(payload, out)
                        run.model = out
                run.rounds.append(row)
                if on_round is not None:
                    on_round(run)
    finally:
        torch.set_num_threads(threads)
        if bar is not None:
            bar.close()
    return run


def _round_row(index: int, expert_flew: bool, episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """A round's figures over the episodes flown: the means of the settled error (m, with its
    standard error), the collision and separation rates (fractions)."""
    settled = np.array([e["settled_m"] for e in episodes])
    summary = mean_interval(settled[np.isfinite(settled)])
    return {
        "round": index,
        "flown_by": "expert" if expert_flew else "mlp",
        "episodes": len(episodes),
        "settled_m": math.nan if summary.mean is None else summary.mean,
        "settled_se": math.nan if summary.se is None else summary.se,
        "collision_rate": float(np.mean([e["collision_rate"] for e in episodes])),
        "worst_collision_rate": float(np.max([e["collision_rate"] for e in episodes])),
        "separation_rate": float(np.mean([e["separation_rate"] for e in episodes])),
        "fit_loss": None,
        "samples": None,
    }


def round_table(run: ImitationRun) -> tuple[tuple[str, ...], list[list[Any]]]:
    """``ROUND_COLUMNS`` and a row per round of ``run``, for ``print_table``."""
    return ROUND_COLUMNS, [round_table_row(r) for r in run.rounds]


def round_table_row(row: Mapping[str, Any]) -> list[Any]:
    """A row of ``ROUND_COLUMNS`` for one round."""
    return [
        row["round"],
        row["flown_by"],
        row["samples"],
        None if row["fit_loss"] is None else f"{row['fit_loss']:.4f}",
        f"{row['settled_m']:.3f} ± {Z_95 * row['settled_se']:.3f}",
        f"{100 * row['collision_rate']:.2f}",
        f"{100 * row['separation_rate']:.2f}",
    ]
