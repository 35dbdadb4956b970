"""``multiseek train-target``: train an evasive target (SB3, TD3 by default) against a seeker,
optionally alternating best responses with the seeker side (``--rounds K``)."""

from __future__ import annotations

import argparse
import shlex
import sys

from multiseek.commands import common


def add_parser(new_parser: common.NewParser) -> None:
    p = new_parser(
        "train-target",
        help="train an evasive target against a seeker (and alternate best responses)",
        description="Train a learned target (target_0 of TargetEnv, continuous velocity actions) "
        "against a seeker; with --rounds K the seeker side responds (--respond) and the target "
        "is retrained, K times, with a table of the seeker's metrics per round.",
        parents=[
            common.episodes_flag(
                100, "evaluation episodes per (seeker, target) pair, seeds --eval-seed + k"
            ),
            common.seed_flag(0, "training seed"),
            common.n_particles_flag(),
            common.out_flag(
                "the last round's target; NAME.round<k>.zip and NAME.rounds.json beside",
                default="runs/evasive_target.zip",
            ),
            common.json_flag("write the round table as JSON"),
            common.no_progress_flag("no progress bars"),
        ],
    )
    p.add_argument(
        "--seeker",
        required=True,
        help="seeker controller name (circle, greedy, mpc, td3, ...) or a model zip",
    )
    p.add_argument(
        "--algo",
        choices=("td3", "ddpg", "dqn"),
        default="td3",
        help="target algorithm (dqn: discrete target actions)",
    )
    p.add_argument(
        "--rounds",
        type=int,
        default=0,
        help="alternations after the first target (0: train one target)",
    )
    p.add_argument(
        "--timesteps", type=common.positive_int, default=50_000, help="target env steps per round"
    )
    p.add_argument(
        "--respond",
        choices=("policy", "belief", "both", "tune"),
        default="belief",
        help="the seeker's response each round: a learned seeker retrained against "
        "the target (policy), the manoeuvre-aware filter (belief), both, or the orbit radius "
        "re-tuned against the target (tune: circle)",
    )
    p.add_argument(
        "--seeker-algo",
        choices=("dqn", "ddpg", "td3"),
        default="td3",
        help="learned seeker algorithm for --respond policy/both",
    )
    p.add_argument(
        "--seeker-timesteps",
        type=common.positive_int,
        default=None,
        help="seeker env steps per response (default: --timesteps)",
    )
    p.add_argument(
        "--reward",
        choices=("tracking_error", "entropy"),
        default="tracking_error",
        help="the target's reward (see baselines/evasive/__init__.py for why tracking_error)",
    )
    p.add_argument(
        "--init",
        metavar="PATH",
        default=None,
        help="start from this target model instead of training round 0",
    )
    p.add_argument(
        "--max-collisions",
        type=float,
        default=0.01,
        help="--respond tune: the highest collision rate (fraction of steps) a radius may have",
    )
    p.add_argument("--eval-seed", type=int, default=0)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = common.writable_path(args.out, "--out")
    json_path = common.writable_path(args.json, "--json")
    assert out is not None
    if args.rounds < 0:
        raise ValueError(f"--rounds must be >= 0, got {args.rounds}")
    out.parent.mkdir(parents=True, exist_ok=True)
    from baselines import evasive
    from multiseek.config import ScenarioConfig

    base = (
        ScenarioConfig()
        if args.n_particles is None
        else ScenarioConfig(n_particles=args.n_particles)
    )
    command = "multiseek " + shlex.join(sys.argv[1:]) if sys.argv[1:2] == ["train-target"] else None
    table = evasive.alternate(
        args.seeker,
        rounds=args.rounds,
        timesteps=args.timesteps,
        seed=args.seed,
        algo=args.algo,
        respond=args.respond,
        seeker_algo=args.seeker_algo,
        seeker_timesteps=args.seeker_timesteps,
        episodes=args.episodes,
        eval_seed=args.eval_seed,
        out=out,
        init=args.init,
        base=base,
        reward=args.reward,
        progress_bar=not args.no_progress,
        command=command,
        max_collisions=args.max_collisions,
    )
    rows = evasive.round_rows(table)
    common.print_table(
        f"multiseek train-target --seeker {args.seeker}: the seeker of each round against "
        f"patrol and the targets of its round ({args.episodes} episodes, seeds "
        f"{args.eval_seed}..{args.eval_seed + args.episodes - 1})",
        evasive.ROUND_COLUMNS,
        rows,
    )
    for rnd in table:
        print(f"round {rnd.index}: target {rnd.target_path}; wall s {rnd.wall_s}")
    common.write_json(
        json_path, {"rounds": [dict(zip(evasive.ROUND_COLUMNS, r, strict=True)) for r in rows]}
    )
    return 0
