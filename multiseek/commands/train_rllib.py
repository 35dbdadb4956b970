"""``multiseek train-rllib``: a seeker and a learned-target policy trained at once on Ray RLlib
(shared across seekers, shared across targets), locally or on a running Ray cluster; the
training is ``multiseek.integrations.rllib.train``."""

from __future__ import annotations

import argparse

from multiseek.commands import common

DESCRIPTION = """Multi-agent training on Ray RLlib: one policy shared by the seekers and one
shared by the learned targets, trained simultaneously (learned_target=True). Prints a row per
iteration (each side's mean episode return, the seekers' settled tracking error and collision
rate over the episodes that ended in it, sampling throughput)."""


def add_parser(new_parser: common.NewParser) -> None:
    p = new_parser(
        "train-rllib",
        help="train seekers and learned targets together on Ray RLlib (needs the rllib extra)",
        description=DESCRIPTION,
        parents=common.iteration_flags("curves of the run (returns, error, throughput)"),
    )
    common.add_flags(
        p,
        ("--algo", ("ppo",), "ppo", None),
        ("--iterations", common.positive_int, 10, None),
        ("--seekers", common.positive_int, 1, "n_seekers"),
        ("--targets", common.positive_int, 1, "n_targets (all learned)"),
        (
            "--address",
            None,
            None,
            "connect to a running Ray cluster (e.g. 127.0.0.1:6379 or 'auto'); "
            "default: start a local Ray instance",
        ),
        (
            "--num-cpus",
            common.positive_int,
            None,
            "CPUs of the local Ray instance (ignored with --address)",
        ),
        ("--env-runners", common.positive_int, 1, "remote env-runner actors (one CPU each)"),
        ("--envs-per-runner", common.positive_int, 1, None),
        (
            "--batch",
            common.positive_int,
            2000,
            "env steps sampled per iteration (train_batch_size_per_learner)",
        ),
        ("--minibatch", common.positive_int, 250, None),
        ("--epochs", common.positive_int, 6, "PPO epochs per batch"),
        *common.PPO_FLAGS,
        (
            "--reward-scale",
            float,
            0.05,
            "factor on the rewards RLlib learns from (returns are shown in env units)",
        ),
        ("--hiddens", None, "64,64", "MLP sizes of both policies"),
        ("--max-steps", common.positive_int, None, "episode length"),
        ("--obs-mode", ("paper", "rich"), "rich", None),
        ("--collision-weight", float, 10.0, None),
        ("--target-reward", ("entropy", "tracking_error"), "entropy", None),
    )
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
        type=common.positive_float,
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
    checkpoint = common.writable_folder(args.checkpoint, "--checkpoint")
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
        **common.flag_values(
            args, "obs_mode collision_weight target_reward n_particles max_steps reward_scale"
        ),
    )

    def save(run: rllib.TrainingRun) -> None:
        common.write_json(json_path, run.to_json())

    settings = rllib.PPOSettings(
        num_env_runners=args.env_runners,
        num_envs_per_env_runner=args.envs_per_runner,
        train_batch_size=args.batch,
        minibatch_size=args.minibatch,
        num_epochs=args.epochs,
        hiddens=hiddens,
        **common.flag_values(args, "algo lr gamma gae_lambda seed"),
    )
    run = rllib.train(
        env_config,
        settings=settings,
        checkpoint=checkpoint,
        progress=not args.no_progress,
        on_iteration=save,
        **common.flag_values(
            args, "iterations address num_cpus checkpoint_every restore max_minutes"
        ),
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
