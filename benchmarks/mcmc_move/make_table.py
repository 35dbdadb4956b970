"""Markdown table of run.py outputs plus timing.json; paired diffs of each variant to plain.

    python benchmarks/mcmc_move/make_table.py benchmarks/results/mcmc_move/grid30.json \
        benchmarks/results/mcmc_move/best100.json
"""

import json
import math
import sys

import numpy as np

T95 = 1.959963984540054
timing = json.load(open("benchmarks/results/mcmc_move/timing.json"))
COLUMNS = (
    "variant",
    "target",
    "settled error (m)",
    "paired diff to bootstrap_50k",
    "relative",
    "lost",
    "seeds",
    "step us (numpy)",
    "MCMC move us",
    "acceptance",
    "paired diff to default (plain)",
)
print("| " + " | ".join(COLUMNS) + " |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for path in sys.argv[1:]:
    d = json.load(open(path))
    for key, summ in d["summary"].items():
        runs = d["runs"][key]
        base = np.array(runs["plain"]["per_episode"]) if "plain" in runs else None
        for name, s in summ.items():
            if name.startswith("stored_bootstrap"):
                continue
            run = runs[name]
            n = len(run["per_episode"])
            seeds = run.get("seeds", [10000, 10000 + n])
            t = timing.get(name, {})
            step = f"{t['step_us']:.0f}" if t else ""
            mc = f"{t['mcmc_us']:.0f}" if t and t["mcmc_us"] else ""
            acc = f"{run['acceptance']:.2f}" if run.get("acceptance") else ""
            pd = ""
            if base is not None and name != "plain" and not name.startswith("stored"):
                x = np.array(run["per_episode"]) - base
                pd = f"{x.mean():+.3f} ± {T95 * x.std(ddof=1) / math.sqrt(n):.3f}"
            print(
                f"| {name} | {key.split('/')[1]} | {s['mean']:.3f} ± {s['ci95']:.3f} | "
                f"{s['diff_to_reference']:+.3f} ± {s['diff_ci95']:.3f} | "
                f"{100 * s['relative_to_reference']:+.1f} % | {s['lost']} | "
                f"{seeds[0]}-{seeds[1] - 1} | {step} | {mc} | {acc} | {pd} |"
            )
