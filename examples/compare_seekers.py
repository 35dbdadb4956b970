"""Compare seekers on common episodes from Python (what ``multiseek compare`` does).

Every controller meets the same episodes: episode ``k`` uses seed ``seed + k`` for the target,
the sensor noise and the filter. Run: ``python examples/compare_seekers.py [EPISODES]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from baselines.evaluate import compare, plot, table_rows
from multiseek.commands.common import print_table

CONTROLLERS = ["hover", "random", "circle", "greedy", "mpc"]


def main(episodes: int = 10) -> None:
    result = compare(CONTROLLERS, episodes=episodes, seed=0, target="patrol", floor=False)
    columns, rows = table_rows(result)
    print_table(f"{episodes} episodes, patrol target", columns, rows)
    summary = result.summary()  # the "results" block of the JSON
    for name in ("greedy", "mpc"):
        gain = summary["hover"]["tracking_error_settled"] / summary[name]["tracking_error_settled"]
        print(f"{name}: settled error {gain:.1f}x lower than hovering")
    plot(result, Path("compare_seekers.png"))
    print("wrote compare_seekers.png")


if __name__ == "__main__":  # the worker processes import this file: keep the run guarded
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10)
