"""Learned seekers over several training seeds at one env-step budget (issue 17 item 5).

Trains (``train``) or evaluates (``evaluate``) ``<root>/<algo>_s<seed>/<algo>.zip`` for each
algorithm and training seed, every run at the same budget of env steps through the vector env:

    python benchmarks/learned_seeds.py train --root runs/learned_seeds --algos td3,ddpg,dqn \\
        --seeds 0,1,2 --timesteps 150000 --n-envs 8 --max-minutes 40
    python benchmarks/learned_seeds.py evaluate --root runs/learned_seeds --episodes 100 \\
        --json docs/learned_seeds.json --md docs/learned_seeds.md --png docs/learned_seeds.png \\
        [--ship multiseek/models]

Training selects each run's checkpoint on the selection seeds 10000-10019 (``train``'s
evaluation) and trains on episode seeds from 1,000,000 up (``multiseek.rng.training_seed``); the
evaluation here runs the compare episodes, seeds 0-99, patrol target, in the default
(discrete-action) env, through the shared ``multiseek.rollout`` loop.

Statistics: per run, the mean over episodes with its 95 % interval; per algorithm, the mean of
its runs' means with a Student-t 95 % interval over the training seeds (df = seeds - 1: the
uncertainty that a new training seed would meet); between algorithms, the difference of those
means with a Welch interval over training seeds, and beside it the interval over the shared
episodes alone (paired by episode, which leaves the training-seed spread out). ``--ship``
copies each algorithm's median run (median of its runs' settled error on the *selection*
seeds, not the evaluation seeds) into the models folder with its sidecar.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import welch_interval
from scipy import stats

from baselines.base import make
from baselines.render_episode import scenario, target_policies
from multiseek.env import MultiSeekEnv
from multiseek.metrics import mean_interval, summarize_episodes
from multiseek.rollout import rollout

METRICS = ("tracking_error_settled", "paper_settled_error", "tracking_error", "collision_rate")


def run_dir(root: Path, algo: str, seed: int) -> Path:
    """The folder of one training run."""
    return root / f"{algo}_s{seed}"


def train_all(args: argparse.Namespace) -> None:
    """Train every (algo, seed) run not yet finished, one after another."""
    root = Path(args.root)
    for algo in args.algos.split(","):
        for seed in (int(s) for s in args.seeds.split(",")):
            d = run_dir(root, algo, seed)
            if (d / f"{algo}.json").is_file():
                print(f"{d}: done already", flush=True)
                continue
            d.mkdir(parents=True, exist_ok=True)
            cmd = [
                sys.executable, "-m", "multiseek.cli", "train", "--algo", algo,
                "--preset", "tuned", "--timesteps", str(args.timesteps),
                "--n-envs", str(args.n_envs), "--seed", str(seed),
                "--eval-every", str(args.eval_every), "--eval-episodes", "20",
                "--max-minutes", str(args.max_minutes),
                "--out", str(d / f"{algo}.zip"), "--no-progress",
            ]  # fmt: skip
            print(" ".join(cmd[1:]), flush=True)
            with open(d / "train.log", "w") as log:
                subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, check=True)


def evaluate_run(algo: str, path: Path, episodes: int, seed: int) -> dict[str, Any]:
    """The compare episodes ``seed .. seed + episodes - 1`` of one model (per-episode rows)."""
    config = scenario("patrol", 1)
    env = MultiSeekEnv(config=config)
    controller = make(algo, config, path=path)
    policies: dict[str, Any] = dict.fromkeys(env.seekers, controller)
    policies.update(target_policies(env, "patrol"))
    rows = []
    for k in range(episodes):
        ep = rollout(env, policies, seed=seed + k)
        rows.append({"seed": seed + k, **{m: ep.metrics[m] for m in METRICS}})
    summary = summarize_episodes(rows, METRICS)
    return {
        "per_episode": rows,
        **{m: summary.metrics[m].mean for m in METRICS},
        **{f"{m}_ci95": summary.metrics[m].ci95 for m in METRICS},
    }


def t_interval(values: np.ndarray) -> tuple[float, float, float]:
    """Mean and Student-t 95 % interval of ``values`` (one per training seed)."""
    mean = float(values.mean())
    half = float(stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / math.sqrt(len(values)))
    return mean, mean - half, mean + half


def selection_score(d: Path, algo: str) -> dict[str, Any]:
    """The kept checkpoint's figures on the selection seeds (10000-10019) and its sidecar."""
    sidecar = json.loads((d / f"{algo}.json").read_text())
    history = json.loads((d / f"{algo}.history.json").read_text())["history"]
    best = max(history, key=lambda h: h["average_cost"])
    return {
        "selection_settled_error": best["tracking_error_settled"],
        "best_at": best["timesteps"],
        "timesteps": sidecar["timesteps"],
        "wall_time_s": sidecar["wall_time_s"],
        "command": sidecar["command"],
    }


def median_seed(selection_errors: dict[int, float]) -> int:
    """The training seed whose selection-seed settled error is the median (the upper median
    for an even count): what is shipped, not the best."""
    order = sorted(selection_errors, key=lambda s: selection_errors[s])
    return order[len(order) // 2]


def evaluate_all(args: argparse.Namespace) -> dict[str, Any]:
    """Evaluate every run; the per-algorithm table and the pairwise differences."""
    import torch

    torch.set_num_threads(1)
    root = Path(args.root)
    algos = args.algos.split(",")
    seeds = [int(s) for s in args.seeds.split(",")]
    missing = [
        str(run_dir(root, a, s) / f"{a}.zip")
        for a in algos
        for s in seeds
        if not (run_dir(root, a, s) / f"{a}.zip").is_file()
    ]
    if missing:  # the runs are not committed: `train` makes them (docs/make_results.sh)
        raise SystemExit(f"learned_seeds.py evaluate: no run at {', '.join(missing)}; train first")
    runs: dict[str, dict[int, dict[str, Any]]] = {}
    for algo in algos:
        runs[algo] = {}
        for seed in seeds:
            d = run_dir(root, algo, seed)
            t0 = time.time()
            result = evaluate_run(algo, d / f"{algo}.zip", args.episodes, args.seed)
            result.update(selection_score(d, algo))
            runs[algo][seed] = result
            print(
                f"{algo} seed {seed}: settled {result['tracking_error_settled']:.3f} m, "
                f"collisions {100 * result['collision_rate']:.2f} % "
                f"({time.time() - t0:.0f} s)",
                flush=True,
            )
    per_algo: dict[str, Any] = {}
    for algo in algos:
        entry: dict[str, Any] = {}
        for m in METRICS:
            values = np.array([runs[algo][s][m] for s in seeds])
            mean, lo, hi = t_interval(values)
            entry[m] = mean
            entry[f"{m}_ci95_over_seeds"] = [lo, hi]
            entry[f"{m}_per_seed"] = values.tolist()
        entry["median_seed"] = median_seed(
            {s: runs[algo][s]["selection_settled_error"] for s in seeds}
        )
        per_algo[algo] = entry
    pairs: dict[str, Any] = {}
    for i, a in enumerate(algos):
        for b in algos[i + 1 :]:
            seed_means = {
                x: np.array([runs[x][s]["tracking_error_settled"] for s in seeds]) for x in (a, b)
            }
            diff, lo, hi = welch_interval(seed_means[a], seed_means[b])
            per_episode = np.array([
                np.mean([runs[a][s]["per_episode"][k]["tracking_error_settled"] for s in seeds])
                - np.mean([runs[b][s]["per_episode"][k]["tracking_error_settled"] for s in seeds])
                for k in range(args.episodes)
            ])  # fmt: skip
            shared = mean_interval(per_episode)
            assert shared.ci95 is not None  # two or more episodes
            pairs[f"{a} - {b}"] = {
                "settled_error_difference": diff,
                "ci95_over_training_seeds": [lo, hi],
                "ci95_over_shared_episodes": list(shared.ci95),
            }
    out = {
        "episodes": args.episodes,
        "evaluation_seeds": f"{args.seed}..{args.seed + args.episodes - 1}",
        "training_seeds": seeds,
        "scenario": "patrol target, 1 seeker, default discrete-action env (multiseek compare)",
        "runs": {a: {str(s): r for s, r in rs.items()} for a, rs in runs.items()},
        "algorithms": per_algo,
        "differences": pairs,
    }
    return out


def markdown(out: dict[str, Any]) -> str:
    """The tables of ``docs/learned_seeds.md``."""
    algos = list(out["algorithms"])
    seeds = out["training_seeds"]
    any_run = out["runs"][algos[0]][str(seeds[0])]
    lines = [
        f"Evaluation: {out['episodes']} episodes, seeds {out['evaluation_seeds']}, "
        f"{out['scenario']}. Budget: {any_run['timesteps']:,} env steps per run "
        f"(`{any_run['command'].split(' --out')[0]}`, per seed). Training seeds {seeds}.",
        "",
        "| algorithm | settled error (m), mean over seeds [t 95 % CI] | per seed | paper's "
        "settled error (m) | collisions (%) | median run on selection seeds (what `--ship` "
        "copies) |",
        "|---|---|---|---|---|---|",
    ]
    for a in algos:
        e = out["algorithms"][a]
        lo, hi = e["tracking_error_settled_ci95_over_seeds"]
        per_seed = ", ".join(f"{v:.2f}" for v in e["tracking_error_settled_per_seed"])
        clo, chi = e["collision_rate_ci95_over_seeds"]
        lines.append(
            f"| {a} | {e['tracking_error_settled']:.2f} [{lo:.2f}, {hi:.2f}] | {per_seed} | "
            f"{e['paper_settled_error']:.2f} | {100 * e['collision_rate']:.2f} "
            f"[{100 * clo:.2f}, {100 * chi:.2f}] | {e['median_seed']} |"
        )
    lines += [
        "",
        "| difference (settled error, m) | mean | 95 % CI over training seeds (Welch) | "
        "95 % CI over the shared episodes only |",
        "|---|---:|---|---|",
    ]
    for name, d in out["differences"].items():
        lo, hi = d["ci95_over_training_seeds"]
        elo, ehi = d["ci95_over_shared_episodes"]
        lines.append(
            f"| {name} | {d['settled_error_difference']:+.2f} | [{lo:+.2f}, {hi:+.2f}] | "
            f"[{elo:+.2f}, {ehi:+.2f}] |"
        )
    lines += [
        "",
        "| run | settled error (m) [95 % CI over episodes] | selection-seed settled error (m) "
        "| best at (steps) | training wall time (s) |",
        "|---|---|---:|---:|---:|",
    ]
    for a in algos:
        for s in seeds:
            r = out["runs"][a][str(s)]
            lo, hi = r["tracking_error_settled_ci95"]
            lines.append(
                f"| {a} seed {s} | {r['tracking_error_settled']:.2f} [{lo:.2f}, {hi:.2f}] | "
                f"{r['selection_settled_error']:.2f} | {r['best_at']:,} | {r['wall_time_s']:.0f} |"
            )
    return "\n".join(lines) + "\n"


def plot(out: dict[str, Any], path: Path) -> None:
    """Each run's settled error (dots) and each algorithm's mean with its t interval."""
    import matplotlib.pyplot as plt

    algos = list(out["algorithms"])
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for i, a in enumerate(algos):
        e = out["algorithms"][a]
        lo, hi = e["tracking_error_settled_ci95_over_seeds"]
        m = e["tracking_error_settled"]
        ax.errorbar([i], [m], yerr=[[m - lo], [hi - m]], fmt="s", color="k", capsize=6)
        ax.plot([i + 0.15] * len(e["tracking_error_settled_per_seed"]),
                e["tracking_error_settled_per_seed"], "o", alpha=0.6)  # fmt: skip
    ax.set_xticks(range(len(algos)), algos)
    ax.set_ylabel("settled error (m)")
    ax.set_title(f"learned seekers, {len(out['training_seeds'])} training seeds, t 95 % CI")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def ship(out: dict[str, Any], root: Path, models: Path) -> None:
    """Copy each algorithm's median run (by the selection seeds) into ``models``."""
    for algo, e in out["algorithms"].items():
        d = run_dir(root, algo, e["median_seed"])
        for suffix in (".zip", ".json"):
            shutil.copy(d / f"{algo}{suffix}", models / f"{algo}{suffix}")
        print(f"shipped {d / algo}.zip as {models / algo}.zip (median seed {e['median_seed']})")


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("mode", choices=["train", "evaluate"])
    p.add_argument("--root", default="runs/learned_seeds")
    p.add_argument("--algos", default="td3,ddpg,dqn")
    p.add_argument("--seeds", default="0,1,2", help="training seeds")
    p.add_argument("--timesteps", type=int, default=150_000, help="env steps per run")
    p.add_argument("--n-envs", type=int, default=8)
    p.add_argument("--eval-every", type=int, default=25_000)
    p.add_argument("--max-minutes", type=float, default=40, help="wall-time cap per run")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0, help="first evaluation seed")
    p.add_argument("--json")
    p.add_argument("--md")
    p.add_argument("--png")
    p.add_argument("--ship", help="models folder to copy the median runs into")
    args = p.parse_args()
    if args.mode == "train":
        train_all(args)
        return
    out = evaluate_all(args)
    text = markdown(out)
    print(text)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    if args.md:
        Path(args.md).write_text(text)
    if args.png:
        plot(out, Path(args.png))
    if args.ship:
        ship(out, Path(args.root), Path(args.ship))


if __name__ == "__main__":
    main()
