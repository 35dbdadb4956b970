"""Learning curves of the observation experiment: evaluation metric vs env steps for runs
written by ``multiseek train`` (their ``*.history.json``).

    python benchmarks/plot_obs_curves.py runs/td3_rich/td3.history.json:rich \
        runs/td3_paperobs/td3.history.json:paper --out benchmarks/history/td3_obs_curves.png
"""

from __future__ import annotations

import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("runs", nargs="+", help="HISTORY.json:LABEL")
    p.add_argument("--out", required=True)
    p.add_argument("--hover", type=float, default=None, help="hover's settled error, m")
    p.add_argument("--circle", type=float, default=None, help="circle's settled error, m")
    p.add_argument("--title", default="TD3: paper (7 floats) vs rich observation")
    args = p.parse_args()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    keys = [
        ("tracking_error_settled", "settled tracking error (m)", 1.0),
        ("collision_rate", "collision rate (%)", 100.0),
        ("average_cost", "mean training reward per step", 1.0),
    ]
    for spec in args.runs:
        path, _, label = spec.partition(":")
        hist = json.load(open(path))["history"]
        x = [h["timesteps"] for h in hist]
        for ax, (key, _, scale) in zip(axes, keys, strict=True):
            ax.plot(x, [scale * h[key] for h in hist], marker="o", ms=3, label=label or path)
    for ref, name in ((args.hover, "hover"), (args.circle, "circle")):
        if ref is not None:
            style = ":" if name == "circle" else "--"
            axes[0].axhline(ref, ls=style, lw=1, color="grey", label=f"{name} (same seeds)")
    for ax, (_, ylabel, _) in zip(axes, keys, strict=True):
        ax.set_xlabel("env steps")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.suptitle(args.title + " (eval: 20 episodes, seeds 10000+k)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)


if __name__ == "__main__":
    main()
