"""``multiseek train``: train a learned seeker (DQN, DDPG, TD3) against the scripted target."""

from __future__ import annotations

import argparse
import shlex
import sys

from multiseek.commands import common


def add_parser(new_parser: common.NewParser) -> None:
    p = new_parser(
        "train",
        help="train a DQN/DDPG/TD3 seeker on Stable-Baselines3",
        parents=[
            common.seed_flag(0),
            common.out_flag(
                "model zip (the best checkpoint); NAME.last.zip, NAME.history.json beside",
                default="runs/model.zip",
            ),
            common.no_progress_flag(),
        ],
    )
    p.add_argument("--algo", choices=("dqn", "ddpg", "td3"), required=True)
    p.add_argument(
        "--preset",
        choices=("paper", "tuned"),
        default="tuned",
        help="paper: Table 1 of the paper; tuned: ours (see baselines/learned/presets.py)",
    )
    p.add_argument(
        "--timesteps", type=common.positive_int, default=100_000, help="env steps to train"
    )
    p.add_argument(
        "--n-envs",
        type=common.positive_int,
        default=1,
        help="environments stepped together (multiseek.vector.SeekerVecEnv)",
    )
    p.add_argument(
        "--eval-every",
        type=int,
        default=10_000,
        help="env steps between evaluations (0: none; the last model is kept)",
    )
    p.add_argument(
        "--eval-episodes",
        type=common.positive_int,
        default=20,
        help="episodes per evaluation, seeds 10000 + k",
    )
    p.add_argument(
        "--final-episodes",
        type=common.positive_int,
        default=None,
        help="episodes of the final evaluation (default: --eval-episodes)",
    )
    p.add_argument("--resume", metavar="PATH", help="continue from a checkpoint (NAME.last.zip)")
    p.add_argument("--tensorboard", metavar="DIR", help="TensorBoard log folder")
    p.add_argument("--obs-mode", choices=("paper", "rich"), help="override the preset's")
    p.add_argument("--collision-weight", type=float, help="override the preset's")
    p.add_argument("--target", default=None, help="target_motion (default: patrol)")
    p.add_argument(
        "--max-minutes",
        type=float,
        default=None,
        help="wall-time budget: stop (after one last evaluation) once spent",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = common.writable_path(args.out, "--out")
    assert out is not None
    from baselines import learned

    overrides = {}
    if args.obs_mode is not None:
        overrides["obs_mode"] = args.obs_mode
    if args.collision_weight is not None:
        overrides["collision_weight"] = args.collision_weight
    if args.target is not None:
        overrides["target_motion"] = args.target
    result = learned.train(
        args.algo,
        preset_name=args.preset,
        timesteps=args.timesteps,
        seed=args.seed,
        n_envs=args.n_envs,
        out=out,
        eval_every=args.eval_every,
        eval_episodes=args.eval_episodes,
        final_episodes=args.final_episodes,
        resume=args.resume,
        tensorboard=args.tensorboard,
        progress_bar=not args.no_progress,
        config_overrides=overrides,
        max_minutes=args.max_minutes,
        command="multiseek " + shlex.join(sys.argv[1:]) if sys.argv[1:2] == ["train"] else None,
    )
    f = result.final
    common.print_table(
        f"multiseek train --algo {args.algo} ({result.meta['timesteps']} steps, "
        f"{result.meta['wall_time_s']:.0f} s, {result.meta['steps_per_s']:.0f} steps/s): "
        f"{f['episodes']} episodes, seeds {result.meta['eval_seeds']}",
        ["metric", "value"],
        [(k, f[k]) for k in (*learned.METRICS, "localized")],
    )
    print(
        f"model {result.model_path} (best at {result.meta['best_at']} steps), "
        f"checkpoint {result.last_path}, history {result.history_path}"
    )
    return 0
