"""``multiseek train-rllib``: a seeker and a learned-target policy trained at once on Ray RLlib
(shared across seekers, shared across targets), locally or on a running Ray cluster."""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

from multiseek.commands.common import positive_int, print_table, writable_path, write_json

COLUMNS = (
    "iter",
    "seeker return",
    "target return",
    "settled error (m)",
    "collisions",
    "env steps",
    "sampling steps/s",
    "iter s",
)


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "train-rllib",
        help="train seekers and learned targets together on Ray RLlib (needs the rllib extra)",
        description="Multi-agent training on Ray RLlib: one policy shared by the seekers and one "
        "shared by the learned targets, trained simultaneously (learned_target=True). Prints a "
        "row per iteration (each side's mean episode return, the seekers' settled tracking error "
        "and collision rate over the episodes that ended in it, sampling throughput).",
    )
    p.add_argument("--algo", choices=("ppo",), default="ppo")
    p.add_argument("--iterations", type=positive_int, default=10)
    p.add_argument("--seekers", type=positive_int, default=1, help="n_seekers")
    p.add_argument("--targets", type=positive_int, default=1, help="n_targets (all learned)")
    p.add_argument(
        "--address",
        default=None,
        help="connect to a running Ray cluster (e.g. 127.0.0.1:6379 or 'auto'); "
        "default: start a local Ray instance",
    )
    p.add_argument(
        "--num-cpus",
        type=positive_int,
        default=None,
        help="CPUs of the local Ray instance (ignored with --address)",
    )
    p.add_argument(
        "--env-runners",
        type=positive_int,
        default=1,
        help="remote env-runner actors (one CPU each)",
    )
    p.add_argument("--envs-per-runner", type=positive_int, default=1)
    p.add_argument(
        "--batch",
        type=positive_int,
        default=2000,
        help="env steps sampled per iteration (train_batch_size_per_learner)",
    )
    p.add_argument("--minibatch", type=positive_int, default=250)
    p.add_argument("--epochs", type=positive_int, default=6, help="PPO epochs per batch")
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--gamma", type=float, default=0.98)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument(
        "--reward-scale",
        type=float,
        default=0.05,
        help="factor on the rewards RLlib learns from (returns are shown in env units)",
    )
    p.add_argument("--hiddens", default="64,64", help="MLP sizes of both policies")
    p.add_argument(
        "--n-particles",
        type=positive_int,
        default=None,
        help="particles of the belief (default: the paper's 2000)",
    )
    p.add_argument("--max-steps", type=positive_int, default=None, help="episode length")
    p.add_argument("--obs-mode", choices=("paper", "rich"), default="rich")
    p.add_argument("--collision-weight", type=float, default=10.0)
    p.add_argument("--target-reward", choices=("entropy", "tracking_error"), default="entropy")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--checkpoint",
        metavar="DIR",
        default=None,
        help="save the algorithm here (every --checkpoint-every iterations and last)",
    )
    p.add_argument("--checkpoint-every", type=positive_int, default=10)
    p.add_argument(
        "--restore",
        metavar="DIR",
        default=None,
        help="continue from a checkpoint written by --checkpoint",
    )
    p.add_argument(
        "--max-minutes",
        type=float,
        default=None,
        help="stop after the iteration that passes this wall-clock budget",
    )
    p.add_argument("--json", metavar="PATH", help="per-iteration figures as JSON (each iteration)")
    p.add_argument("--plot", metavar="PNG", help="curves of the run (returns, error, throughput)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def env_config(args: argparse.Namespace) -> dict[str, Any]:
    """The ScenarioConfig fields of the run (learned targets always)."""
    config: dict[str, Any] = {
        "learned_target": True,
        "n_seekers": args.seekers,
        "n_targets": args.targets,
        "obs_mode": args.obs_mode,
        "collision_weight": args.collision_weight,
        "target_reward": args.target_reward,
    }
    if args.n_particles is not None:
        config["n_particles"] = args.n_particles
    if args.max_steps is not None:
        config["max_steps"] = args.max_steps
    from multiseek.config import ScenarioConfig

    ScenarioConfig(**config)  # a bad field fails here, before Ray starts
    if not (math.isfinite(args.reward_scale) and args.reward_scale > 0):
        raise ValueError(f"--reward-scale must be positive, got {args.reward_scale}")
    return {**config, "reward_scale": args.reward_scale}


def _hiddens(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(int(x) for x in text.split(","))
    except ValueError as err:
        raise ValueError(f"--hiddens must be comma-separated integers, got {text!r}") from err
    if not sizes or min(sizes) <= 0:
        raise ValueError(f"--hiddens must be positive integers, got {text!r}")
    return sizes


def _row(fig: dict[str, Any]) -> list[Any]:
    return [
        fig["iteration"],
        fig["seeker_return"],
        fig["target_return"],
        fig["tracking_error_settled"],
        fig["collision_rate"],
        fig["env_steps"],
        fig["env_steps_per_s"],
        fig["iteration_s"],
    ]


def _fmt(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def plot_curves(history: list[dict[str, Any]], path: Path, title: str = "") -> None:
    """Per-iteration curves against env steps: both sides' returns, the seekers' settled
    tracking error and collision rate, and the throughput of whole iterations (sampling and
    learning)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    def series(key: str) -> Any:
        return np.array([np.nan if f[key] is None else f[key] for f in history], dtype=float)

    steps = np.cumsum([f["env_steps"] for f in history]) / 1e3
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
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
    for ax in axes:
        ax.set_xlabel("env steps (thousands)")
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    json_path = writable_path(args.json, "--json")
    plot_path = writable_path(args.plot, "--plot")
    ckpt_arg = writable_path(args.checkpoint, "--checkpoint")
    ckpt = ckpt_arg.resolve() if ckpt_arg is not None else None
    if args.restore is not None and not Path(args.restore).is_dir():
        raise ValueError(f"--restore {args.restore!r} is not a checkpoint folder")
    config = env_config(args)
    hiddens = _hiddens(args.hiddens)
    try:
        import ray

        from multiseek.integrations import rllib as adapter
    except ModuleNotFoundError as err:
        if err.name is not None and err.name.split(".")[0] == "ray":
            raise ValueError("train-rllib needs Ray RLlib: pip install 'multiseek[rllib]'") from err
        raise
    from tqdm import tqdm

    if args.address:
        ray.init(address=args.address, log_to_driver=False)
    else:
        ray.init(num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=False)
    try:
        algo_config = adapter.build_config(
            config,
            algo=args.algo,
            num_env_runners=args.env_runners,
            num_envs_per_env_runner=args.envs_per_runner,
            train_batch_size=args.batch,
            minibatch_size=min(args.minibatch, args.batch),
            num_epochs=args.epochs,
            lr=args.lr,
            gamma=args.gamma,
            gae_lambda=args.gae_lambda,
            hiddens=hiddens,
            seed=args.seed,
        )
        algo = algo_config.build_algo()
        if args.restore is not None:
            algo.restore_from_path(str(Path(args.restore).resolve()))
        history: list[dict[str, Any]] = []
        meta = {
            "algo": args.algo,
            "env_config": config,
            "env_runners": args.env_runners,
            "envs_per_runner": args.envs_per_runner,
            "batch": args.batch,
            "address": args.address,
            "nodes": [
                {"node_id": n["NodeID"], "node_ip": n["NodeManagerAddress"]}
                for n in ray.nodes()
                if n.get("Alive")
            ],
            "driver_node_id": ray.get_runtime_context().get_node_id(),
            "env_runner_nodes": adapter.env_runner_nodes(algo),
            "cluster_cpus": ray.cluster_resources().get("CPU"),
        }
        start = time.perf_counter()
        bar = tqdm(total=args.iterations, desc="train-rllib", disable=args.no_progress)
        for runner in meta["env_runner_nodes"]:
            bar.write(
                f"env runner pid {runner['pid']} on node {runner['node_id']} ({runner['node_ip']})"
            )
        bar.write("  ".join(COLUMNS))
        for k in range(args.iterations):
            fig = adapter.iteration_figures(algo.train())
            fig["wall_s"] = time.perf_counter() - start
            history.append(fig)
            bar.write("  ".join(_fmt(v) for v in _row(fig)))
            bar.update(1)
            if ckpt is not None and ((k + 1) % args.checkpoint_every == 0):
                algo.save_to_path(str(ckpt))
            write_json(json_path, {"meta": meta, "iterations": history})
            if args.max_minutes is not None and fig["wall_s"] > 60 * args.max_minutes:
                bar.write(f"stopping: --max-minutes {args.max_minutes} reached")
                break
        bar.close()
        if ckpt is not None:
            algo.save_to_path(str(ckpt))
            for module_id in (adapter.SEEKER_POLICY, adapter.TARGET_POLICY):
                adapter.export_policy(algo, ckpt / f"{module_id}_policy.pt", config, module_id)
        algo.stop()
    finally:
        ray.shutdown()
    write_json(json_path, {"meta": meta, "iterations": history})
    if plot_path is not None:
        plot_curves(history, plot_path, title=f"train-rllib {args.algo}: seeker vs learned target")
    print_table(
        f"multiseek train-rllib --algo {args.algo}: {len(history)} iterations, "
        f"{sum(f['env_steps'] for f in history)} env steps, {history[-1]['wall_s']:.0f} s",
        COLUMNS,
        [_row(f) for f in history],
    )
    if ckpt is not None:
        print(f"checkpoint {ckpt}; policies for evaluation without Ray: {ckpt}/*_policy.pt")
    return 0
