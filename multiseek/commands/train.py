"""``multiseek train``: train a learned seeker (DQN, DDPG, TD3) against the scripted target."""

from __future__ import annotations

import argparse

from multiseek.commands import common


def add_parser(new_parser: common.NewParser) -> None:
    p = new_parser(
        "train",
        help="train a DQN/DDPG/TD3 seeker on Stable-Baselines3",
        parents=common.training_flags(
            common.out_flag(
                "model zip (the best checkpoint); NAME.last.zip, NAME.history.json beside",
                default="runs/model.zip",
            ),
            n_particles=False,
        ),
    )
    p.add_argument("--algo", choices=("dqn", "ddpg", "td3"), required=True)
    common.add_flags(
        p,
        (
            "--preset",
            ("paper", "tuned"),
            "tuned",
            "tuned (the default, the shipped models'): ours; paper: the paper's Table 1 (SPEC 5; "
            "baselines/learned/presets.py, docs/learned.md)",
        ),
        ("--timesteps", common.positive_int, 100_000, "env steps to train"),
        (
            "--n-envs",
            common.positive_int,
            1,
            "environments stepped together (multiseek.vector.SeekerVecEnv)",
        ),
        (
            "--eval-every",
            common.non_negative_int,
            10_000,
            "env steps between evaluations (0: none; the last model is kept)",
        ),
        ("--eval-episodes", common.positive_int, 20, "episodes per evaluation, seeds 10000 + k"),
        (
            "--final-episodes",
            common.positive_int,
            None,
            "episodes of the final evaluation (default: --eval-episodes)",
        ),
    )
    p.add_argument("--resume", metavar="PATH", help="continue from a checkpoint (NAME.last.zip)")
    p.add_argument("--tensorboard", metavar="DIR", help="TensorBoard log folder")
    p.add_argument("--obs-mode", choices=("paper", "rich"), help="override the preset's")
    common.add_flags(
        p,
        ("--collision-weight", float, None, "override the preset's"),
        ("--target", None, None, "target_motion (default: patrol)"),
        (
            "--max-minutes",
            common.positive_float,
            None,
            "wall-time budget: stop (after one last evaluation) once spent",
        ),
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = common.writable_path(args.out, "--out")
    assert out is not None
    from baselines import learned

    overrides = {  # the flags that replace the preset's scenario fields, when given
        "obs_mode": args.obs_mode,
        "collision_weight": args.collision_weight,
        "target_motion": args.target,
    }
    result = learned.train(
        args.algo,
        preset_name=args.preset,
        out=out,
        progress_bar=not args.no_progress,
        config_overrides={k: v for k, v in overrides.items() if v is not None},
        command=common.command_line("train"),
        **common.flag_values(
            args,
            "timesteps seed n_envs eval_every eval_episodes final_episodes resume tensorboard "
            "max_minutes",
        ),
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
