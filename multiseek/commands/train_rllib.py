"""``multiseek train-rllib``: a seeker and a learned-target policy trained at once on Ray RLlib
(shared across seekers, shared across targets), locally or on a running Ray cluster; the
training is ``multiseek.integrations.rllib.train``."""

from __future__ import annotations

import argparse

from multiseek.commands import common


def add_parser(new_parser: common.NewParser) -> None:
    p = new_parser(
        "train-rllib",
        help="train seekers and learned targets together on Ray RLlib (needs the rllib extra)",
        description="Multi-agent training on Ray RLlib: one policy shared by the seekers and one "
        "shared by the learned targets, trained simultaneously (learned_target=True). Prints a "
        "row per iteration (each side's mean episode return, the seekers' settled tracking error "
        "and collision rate over the episodes that ended in it, sampling throughput).",
        parents=[
            common.seed_flag(0),
            common.n_particles_flag(),
            common.json_flag("per-iteration figures as JSON (each iteration)"),
            common.plot_flag("curves of the run (returns, error, throughput)", metavar="PNG"),
            common.no_progress_flag(),
        ],
    )
    p.add_argument("--algo", choices=("ppo",), default="ppo")
    p.add_argument("--iterations", type=common.positive_int, default=10)
    p.add_argument("--seekers", type=common.positive_int, default=1, help="n_seekers")
    p.add_argument("--targets", type=common.positive_int, default=1, help="n_targets (all learned)")
    p.add_argument(
        "--address",
        default=None,
        help="connect to a running Ray cluster (e.g. 127.0.0.1:6379 or 'auto'); "
        "default: start a local Ray instance",
    )
    p.add_argument(
        "--num-cpus",
        type=common.positive_int,
        default=None,
        help="CPUs of the local Ray instance (ignored with --address)",
    )
    p.add_argument(
        "--env-runners",
        type=common.positive_int,
        default=1,
        help="remote env-runner actors (one CPU each)",
    )
    p.add_argument("--envs-per-runner", type=common.positive_int, default=1)
    p.add_argument(
        "--batch",
        type=common.positive_int,
        default=2000,
        help="env steps sampled per iteration (train_batch_size_per_learner)",
    )
    p.add_argument("--minibatch", type=common.positive_int, default=250)
    p.add_argument("--epochs", type=common.positive_int, default=6, help="PPO epochs per batch")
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
    p.add_argument("--max-steps", type=common.positive_int, default=None, help="episode length")
    p.add_argument("--obs-mode", choices=("paper", "rich"), default="rich")
    p.add_argument("--collision-weight", type=float, default=10.0)
    p.add_argument("--target-reward", choices=("entropy", "tracking_error"), default="entropy")
    p.add_argument(
        "--checkpoint",
        metavar="DIR",
        default=None,
        help="save the algorithm here (every --checkpoint-every iterations and last)",
    )
    p.add_argument("--checkpoint-every", type=common.positive_int, default=10)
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
    p.set_defaults(func=run)


def _hiddens(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(int(x) for x in text.split(","))
    except ValueError as err:
        raise ValueError(f"--hiddens must be comma-separated integers, got {text!r}") from err
    if not sizes or min(sizes) <= 0:
        raise ValueError(f"--hiddens must be positive integers, got {text!r}")
    return sizes


def run(args: argparse.Namespace) -> int:
    json_path = common.writable_path(args.json, "--json")
    plot_path = common.figure_path(args.plot)
    checkpoint = common.writable_path(args.checkpoint, "--checkpoint")
    hiddens = _hiddens(args.hiddens)
    try:
        from multiseek.integrations import rllib
    except ModuleNotFoundError as err:
        if err.name is not None and err.name.split(".")[0] == "ray":
            raise ValueError("train-rllib needs Ray RLlib: pip install 'multiseek[rllib]'") from err
        raise
    env_config = rllib.training_env_config(  # a bad field fails here, before Ray starts
        n_seekers=args.seekers,
        n_targets=args.targets,
        obs_mode=args.obs_mode,
        collision_weight=args.collision_weight,
        target_reward=args.target_reward,
        n_particles=args.n_particles,
        max_steps=args.max_steps,
        reward_scale=args.reward_scale,
    )

    def save(run: rllib.TrainingRun) -> None:
        common.write_json(json_path, run.to_json())

    run = rllib.train(
        env_config,
        iterations=args.iterations,
        settings=rllib.PPOSettings(
            algo=args.algo,
            num_env_runners=args.env_runners,
            num_envs_per_env_runner=args.envs_per_runner,
            train_batch_size=args.batch,
            minibatch_size=args.minibatch,
            num_epochs=args.epochs,
            lr=args.lr,
            gamma=args.gamma,
            gae_lambda=args.gae_lambda,
            hiddens=hiddens,
            seed=args.seed,
        ),
        address=args.address,
        num_cpus=args.num_cpus,
        checkpoint=checkpoint,
        checkpoint_every=args.checkpoint_every,
        restore=args.restore,
        max_minutes=args.max_minutes,
        progress=not args.no_progress,
        on_iteration=save,
    )
    save(run)
    if plot_path is not None:
        rllib.plot_curves(
            run.iterations, plot_path, title=f"train-rllib {args.algo}: seeker vs learned target"
        )
    common.print_table(
        f"multiseek train-rllib --algo {args.algo}: {len(run.iterations)} iterations, "
        f"{run.env_steps} env steps, {run.iterations[-1]['wall_s']:.0f} s",
        rllib.ITERATION_COLUMNS,
        [rllib.iteration_row(f) for f in run.iterations],
    )
    if run.checkpoint is not None:
        print(
            f"checkpoint {run.checkpoint}; policies for evaluation without Ray: "
            f"{run.checkpoint}/*_policy.pt"
        )
    return 0
