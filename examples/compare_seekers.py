"""Compare seekers on common episodes from Python (what ``multiseek compare`` does).

Every controller meets the same episodes: episode ``k`` uses seed ``seed + k`` for the target,
the sensor noise and the filter. Run: ``python examples/compare_seekers.py [EPISODES] [--out
DIR]``; the plot goes to ``DIR/compare_seekers.png`` (default ``runs/example/``, git-ignored).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from baselines.evaluate import compare, plot, table_rows
from multiseek.commands.common import print_table

CONTROLLERS = ["hover", "random", "circle", "greedy", "mpc"]


def main(episodes: int = 10, out: Path = Path("runs/example")) -> None:
    result = compare(CONTROLLERS, episodes=episodes, seed=0, target="patrol", floor=False)
    columns, rows = table_rows(result)
    print_table(f"{episodes} episodes, patrol target", columns, rows)
    summary = result.summary()  # the "results" block of the JSON
    for name in ("greedy", "mpc"):
        gain = summary["hover"]["tracking_error_settled"] / summary[name]["tracking_error_settled"]
        print(f"{name}: settled error {gain:.1f}x lower than hovering")
    out.mkdir(parents=True, exist_ok=True)
    path = out / "compare_seekers.png"
    plot(result, path)
    print(f"wrote {path}")


if __name__ == "__main__":  # the worker processes import this file: keep the run guarded
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("episodes", type=int, nargs="?", default=10)
    parser.add_argument("--out", type=Path, default=Path("runs/example"), help="output folder")
    args = parser.parse_args()
    main(args.episodes, args.out)
