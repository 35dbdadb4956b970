"""``multiseek imitate-team``: DAgger from an expert controller to a team policy (the shared
MLP of ``train-team``); the logic is ``baselines.team_imitation``."""

from __future__ import annotations

import argparse
import json

from multiseek.commands import common

HELP = "DAgger: a team policy that imitates an expert controller (needs torch)"
DESCRIPTION = """DAgger: the shared tanh MLP of a train-team policy learns to act as an
expert controller (default: the joint greedy planner) on the states it visits itself. Round 0
is flown by the expert, the later rounds by the MLP; after each the MLP is fitted to all the
expert's actions so far. A last round flown by the final MLP measures it. --out is a team
policy for the controller mappo and for train-team --init. Prints a table of the rounds."""


def add_parser(new_parser: common.NewParser) -> None:
    out = common.out_flag("the team policy (.pt)", default="imitated_team.pt", metavar="PT")
    parents = common.training_flags(out, "the rounds' figures as JSON (after each round)")
    p = new_parser("imitate-team", help=HELP, description=DESCRIPTION, parents=parents)
    common.add_flags(
        p,
        ("--n-seekers", common.positive_int, 2, None),
        ("--expert", None, "greedy", "a registered controller"),
        ("--expert-settings", None, "{}", "JSON object of the expert's constructor settings"),
        ("--rounds", common.positive_int, 5, "rounds that fit (then one that measures)"),
        ("--episodes", common.positive_int, 48, "episodes per round"),
        ("--first-seed", int, 20_000, "seed of the first episode (tuning seeds)"),
        ("--hidden", common.positive_int, 64, "MLP width (train-team's --hidden)"),
        ("--epochs", common.positive_int, 30, "passes over the data after each round"),
        ("--lr", float, 1e-3, None),
        ("--scale", float, 0.1, "the policy's TanhNormal scale"),
        ("--workers", common.positive_int, 2, "processes flying the episodes"),
        ("--dataset", None, None, "every label so far as .npz (after each round)"),
        ("--target-motions", common.name_list, (), "comma list the episodes cycle through"),
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = common.writable_path(args.out, "--out")
    json_path = common.writable_path(args.json, "--json")
    dataset = common.writable_path(args.dataset, "--dataset")
    try:
        from baselines import team_imitation as imitation
    except ModuleNotFoundError as err:
        if err.name == "torch":
            raise ValueError("imitate-team needs torch: pip install 'multiseek[rl]'") from err
        raise
    args.expert_settings = expert_settings(args.expert_settings)
    scenario = {} if args.n_particles is None else {"n_particles": args.n_particles}
    cfg = imitation.ImitationConfig(
        scenario=scenario,
        target_motions=args.target_motions,
        **common.flag_values(
            args,
            "n_seekers expert expert_settings rounds episodes first_seed hidden epochs lr "
            "scale seed workers",
        ),
    )

    def save(run: imitation.ImitationRun) -> None:
        common.write_json(json_path, run.to_json())

    run = imitation.imitate_team(
        cfg, out, progress=not args.no_progress, on_round=save, dataset=dataset
    )
    save(run)
    title = (
        f"multiseek imitate-team: {cfg.expert} {cfg.expert_settings}, {cfg.rounds} rounds of "
        f"{cfg.episodes} episodes, {run.samples} samples"
    )
    common.print_table(title, *imitation.round_table(run))
    if run.model is not None:
        print(f"team policy {run.model} (controller: mappo, path=...; train-team --init)")
    return 0


def expert_settings(text: str) -> dict[str, object]:
    """``--expert-settings`` as a dict, or a ValueError: it must be a JSON object (the parse
    error is shown)."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(
            f"--expert-settings must be a JSON object, got {text!r} (not JSON: {err})"
        ) from err
    if not isinstance(value, dict):
        raise ValueError(f"--expert-settings must be a JSON object, got {text!r}")
    return value
