"""``multiseek train-team``: a seeker team trained with MAPPO on the batched TorchRL env; the
training is ``multiseek.integrations.torchrl_mappo.train_team``."""

from __future__ import annotations

import argparse
from pathlib import Path

from multiseek.commands import common

DESCRIPTION = """MAPPO (TorchRL's ClipPPOLoss): one actor shared by the seekers, acting on its
own rich observation with continuous velocity actions, and a centralised critic, trained on the
batched env. Every --eval-every iterations the actor, sampling as the controller mappo does, is
evaluated on the default scenario (seeds 10,000+); the best goes to --out as a policy for the
controller mappo (torch only). With --co-train-target the training scenario has a learned
target, trained by a second PPO learner in the same batches (the evaluation stays against the
scripted target); its policy goes beside --out as <stem>.target.pt. --init starts the actor
from a team policy (e.g. from imitate-team), --critic-warmup holds it while the critic learns.
Prints a table of the iterations."""


def add_parser(new_parser: common.NewParser) -> None:
    p = new_parser(
        "train-team",
        help="train a seeker team with MAPPO on TorchRL (needs the marl extra)",
        description=DESCRIPTION,
        parents=common.iteration_flags(
            "training curves (return, settled error, collisions)",
            common.out_flag(
                "the exported team policy (.pt)", default="mappo_team.pt", metavar="PT"
            ),
        ),
    )
    common.add_flags(
        p,
        ("--n-seekers", common.positive_int, 2, None),
        ("--minutes", float, None, "wall-clock budget of the whole run"),
        ("--iterations", common.positive_int, None, "at most this many"),
        ("--num-envs", common.positive_int, 128, "batched envs"),
        ("--steps-per-env", common.positive_int, 100, "steps of each env per iteration"),
        ("--epochs", common.positive_int, 4, "PPO epochs per batch"),
        ("--minibatch", common.positive_int, 1600, "env steps per minibatch"),
        *common.PPO_FLAGS,
        ("--entropy-coeff", float, 1e-3, None),
        ("--reward-scale", float, 0.1, None),
        ("--hidden", common.positive_int, 128, "MLP width (both nets)"),
        ("--collision-weight", float, 10.0, None),
        ("--max-steps", common.positive_int, None, "training episode length"),
        ("--eval-every", int, 10, "iterations (0: never)"),
        ("--eval-envs", int, 64, "evaluation episodes"),
        ("--init", None, None, "a team policy to start the actor from (imitate-team --out)"),
        ("--critic-warmup", int, 0, "first iterations that train the critic only"),
        (
            "--target-motions",
            common.name_list,
            (),
            "comma list: each training and evaluation episode's target motion is drawn from "
            "these (ScenarioConfig.target_motions; default: the patrol)",
        ),
    )
    p.add_argument(
        "--checkpoint",
        metavar="PATH",
        default=None,
        help="the run's state after every iteration (default: --out with .ckpt)",
    )
    p.add_argument("--resume", action="store_true", help="continue from --checkpoint")
    p.add_argument(
        "--co-train-target",
        action="store_true",
        help="train a learned target (its own PPO learner) against the team in the same run; "
        "its policy goes beside --out as <stem>.target.pt",
    )
    p.add_argument(
        "--snapshots",
        metavar="DIR",
        default=None,
        help="keep every evaluated actor here (the folder is made when missing)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = common.writable_path(args.out, "--out")
    assert out is not None
    checkpoint = common.writable_path(
        args.checkpoint or str(out.with_suffix(".ckpt")), "--checkpoint"
    )
    json_path = common.writable_path(args.json, "--json")
    plot_path = common.figure_path(args.plot)
    snapshots = common.writable_folder(args.snapshots, "--snapshots")
    try:
        from multiseek.integrations import torchrl_mappo as mappo
    except ModuleNotFoundError as err:
        if err.name is not None and err.name.split(".")[0] in ("torchrl", "tensordict"):
            raise ValueError("train-team needs TorchRL: pip install 'multiseek[marl]'") from err
        raise
    scenario: dict[str, object] = {"collision_weight": args.collision_weight}
    if args.n_particles is not None:
        scenario["n_particles"] = args.n_particles
    if args.max_steps is not None:
        scenario["max_steps"] = args.max_steps
    if args.target_motions:
        scenario["target_motions"] = args.target_motions
    cfg = mappo.TeamConfig(
        scenario=scenario,
        **common.flag_values(
            args,
            "n_seekers num_envs steps_per_env minutes iterations epochs minibatch lr gamma "
            "gae_lambda entropy_coeff reward_scale hidden seed eval_every eval_envs "
            "co_train_target critic_warmup",
        ),
        init_policy=args.init,
    )

    def save(run: mappo.TeamTrainingRun) -> None:
        common.write_json(json_path, run.to_json())

    run = mappo.train_team(
        cfg,
        out=out,
        checkpoint=checkpoint,
        resume=args.resume,
        progress=not args.no_progress,
        on_iteration=save,
        snapshots=snapshots,
    )
    save(run)
    if plot_path is not None:
        mappo.plot_curves(
            run.iterations, plot_path, title=f"train-team: MAPPO, {args.n_seekers} seekers"
        )
    rows = run.iterations
    if len(rows) > 20:  # the evaluated iterations and the last one
        rows = [f for f in rows if "eval_collision_rate" in f or f is rows[-1]]
    common.print_table(
        f"multiseek train-team: {len(run.iterations)} iterations, {run.env_steps} env steps, "
        f"{run.wall_s:.0f} s",
        mappo.iteration_columns(cfg.co_train_target),
        [mappo.iteration_row(f, cfg.co_train_target) for f in rows],
    )
    if run.best is not None:
        print(
            f"best evaluated actor: iteration {run.best['iteration']}, settled error "
            f"{run.best['eval_tracking_error_settled']:.3g} m, collisions "
            f"{run.best['eval_collision_rate']:.3g} (seeds 10,000+)"
        )
    if run.model is not None:
        print(f"team policy {Path(run.model)} (controller: mappo, path=...)")
        if cfg.co_train_target:
            target = mappo.target_policy_path(Path(run.model))
            print(f"target policy {target} (baselines.mappo.MappoTarget, learned_target=True)")
    print(f"checkpoint {checkpoint} (--resume continues)")
    return 0
