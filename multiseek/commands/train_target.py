"""``multiseek train-target``: train an evasive target (SB3, TD3 by default) against a seeker,
optionally alternating best responses with the seeker side (``--rounds K``)."""

from __future__ import annotations

import argparse
from pathlib import Path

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
            *common.training_flags(
                common.out_flag(
                    "the last round's target; NAME.round<k>.zip and NAME.rounds.json beside",
                    default="runs/evasive_target.zip",
                ),
                "write the round table as JSON",
                seed_help="training seed",
                no_progress_help="no progress bars",
            ),
        ],
    )
    p.add_argument(
        "--seeker",
        required=True,
        help="seeker controller name (circle, greedy, mpc, td3, ...) or a model zip",
    )
    common.add_flags(
        p,
        (
            "--algo",
            ("td3", "ddpg", "dqn"),
            "td3",
            "target algorithm (dqn: discrete target actions)",
        ),
        ("--rounds", int, 0, "alternations after the first target (0: train one target)"),
        ("--timesteps", common.positive_int, 50_000, "target env steps per round"),
        (
            "--respond",
            ("policy", "belief", "both", "tune"),
            "belief",
            "the seeker's response each round: a learned seeker retrained against the target "
            "(policy), the manoeuvre-aware filter (belief), both, or the orbit radius re-tuned "
            "against the target (tune: circle)",
        ),
        (
            "--seeker-algo",
            ("dqn", "ddpg", "td3"),
            "td3",
            "learned seeker algorithm for --respond policy/both",
        ),
        (
            "--seeker-timesteps",
            common.positive_int,
            None,
            "seeker env steps per response (default: --timesteps)",
        ),
        (
            "--reward",
            ("tracking_error", "entropy"),
            "tracking_error",
            "the target's reward (see baselines/evasive/__init__.py for why tracking_error)",
        ),
    )
    p.add_argument(
        "--init",
        metavar="PATH",
        default=None,
        help="start from this target model instead of training round 0",
    )
    common.add_flags(
        p,
        (
            "--max-collisions",
            float,
            0.01,
            "--respond tune: the highest collision rate (fraction of steps) a radius may have",
        ),
        ("--eval-seed", int, 0, None),
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = common.writable_path(args.out, "--out")
    json_path = common.writable_path(args.json, "--json")
    assert out is not None
    if args.rounds < 0:
        raise ValueError(f"--rounds must be >= 0, got {args.rounds}")
    if not 0.0 <= args.max_collisions <= 1.0:
        raise ValueError(f"--max-collisions must lie in [0, 1], got {args.max_collisions}")
    if args.eval_seed < 0:
        raise ValueError(f"--eval-seed must be >= 0, got {args.eval_seed}")
    if json_path is not None:
        # the model sidecars and the round report that --out writes
        stem = out.with_suffix("")
        written = {out.with_suffix(".json"), Path(f"{stem}.rounds.json")}
        written |= {Path(f"{stem}.round{k}.json") for k in range(args.rounds + 1)}
        if json_path.resolve() in {path.resolve() for path in written}:
            raise ValueError(
                f"--json {json_path} is a file that --out {out} writes (its sidecar or round "
                "report); give another path"
            )
    out.parent.mkdir(parents=True, exist_ok=True)
    from baselines import evasive
    from multiseek.config import ScenarioConfig

    base = (
        ScenarioConfig()
        if args.n_particles is None
        else ScenarioConfig(n_particles=args.n_particles)
    )
    table = evasive.alternate(
        args.seeker,
        out=out,
        base=base,
        progress_bar=not args.no_progress,
        command=common.command_line("train-target"),
        **common.flag_values(
            args,
            "rounds timesteps seed algo respond seeker_algo seeker_timesteps episodes eval_seed "
            "init reward max_collisions",
        ),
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
