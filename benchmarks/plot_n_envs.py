"""TD3 learning curves against wall time: one env against ``--n-envs K`` (multiseek.vector).

    python benchmarks/plot_n_envs.py runs/td3_scale/single/td3.history.json \
        runs/td3_scale/n8/td3.history.json --out benchmarks/history/td3_n_envs.png \
        --json benchmarks/results/td3_n_envs.json

Each history is the ``NAME.history.json`` that ``multiseek train`` writes (one row per
evaluation on the fixed seeds 10000+k). The x axis is training wall time: the run's wall clock
at the evaluation minus the time spent evaluating so far (``eval_s``), so that a run that
evaluates more often is not charged for it. The score is the settled tracking error (m), as a
running mean over three evaluations. The table says when each run first reached the one-env
run's final score (its last three evaluations' mean).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def curve(path: Path) -> dict[str, np.ndarray]:
    """Training seconds, total seconds, env steps and the smoothed settled error of a run."""
    rows = json.loads(path.read_text())["history"]
    error = np.array([r["tracking_error_settled"] for r in rows])
    smooth = np.array([error[max(0, k - 2) : k + 1].mean() for k in range(len(error))])
    wall = np.array([r["wall_s"] for r in rows])
    return {
        "train_s": wall - np.array([r.get("eval_s", 0.0) for r in rows]),
        "wall_s": wall,
        "steps": np.array([r["timesteps"] for r in rows]),
        "error": error,
        "smooth": smooth,
    }


def first_reach(c: dict[str, np.ndarray], score: float) -> dict[str, float | None]:
    """Training seconds, wall seconds and env steps at which the smoothed error first fell to
    ``score`` (None if never)."""
    hit = np.nonzero(c["smooth"] <= score)[0]
    if not len(hit):
        return {"train_s": None, "wall_s": None, "steps": None}
    k = int(hit[0])
    return {
        "train_s": float(c["train_s"][k]),
        "wall_s": float(c["wall_s"][k]),
        "steps": int(c["steps"][k]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("single", type=Path, help="history of the one-env run")
    parser.add_argument("vector", type=Path, help="history of the --n-envs K run")
    parser.add_argument("--label", default="--n-envs 8")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/history/td3_n_envs.png"))
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = {"one env": curve(args.single), args.label: curve(args.vector)}
    score = float(runs["one env"]["smooth"][-1])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for name, c in runs.items():
        (line,) = axes[0].plot(c["train_s"] / 60, c["smooth"], label=name)
        axes[0].plot(c["train_s"] / 60, c["error"], ".", color=line.get_color(), alpha=0.3)
        axes[1].plot(c["steps"] / 1000, c["smooth"], label=name)
    for ax in axes:
        ax.axhline(score, color="grey", ls=":", lw=1)
        ax.set_ylabel("settled tracking error (m), 20 eval episodes")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend()
    axes[0].set_xlabel("training wall time (min, evaluations excluded)")
    axes[1].set_xlabel("env steps (thousands)")
    axes[0].set_title("TD3 (tuned preset), seed 0: against wall time")
    axes[1].set_title("the same runs against env steps")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    rows = []
    print(f"target: the one-env run's final score, {score:.2f} m (mean of its last 3 evaluations)")
    print(f"{'run':12s} {'env steps':>10s} {'train min':>10s} {'reached at (train min)':>24s}")
    for name, c in runs.items():
        reach = first_reach(c, score)
        rows.append(
            {
                "run": name,
                "env_steps": int(c["steps"][-1]),
                "train_s": float(c["train_s"][-1]),
                "wall_s": float(c["wall_s"][-1]),
                "final_smoothed_error": float(c["smooth"][-1]),
                "best_smoothed_error": float(c["smooth"].min()),
                "reached_target": reach,
            }
        )
        at = "never" if reach["train_s"] is None else f"{reach['train_s'] / 60:.1f}"
        print(f"{name:12s} {c['steps'][-1]:>10d} {c['train_s'][-1] / 60:>10.1f} {at:>24s}")
    if args.json:
        args.json.write_text(json.dumps({"target_error": score, "runs": rows}, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
