"""Two seekers against the patrolling target: the scripted ``circle``, ``greedy`` and ``mpc``
controllers (one controller serves both seekers and plans for the team) and the learned MAPPO
team ``mappo``, on common
episodes (episode ``k`` uses seed ``k``). What ``multiseek compare --n-seekers 2 --controllers
circle,greedy,mpc,mappo`` runs.

Run: ``python examples/compare_team.py [EPISODES]`` (default 4).
"""

from __future__ import annotations

import sys

from baselines.evaluate import compare, table_rows
from multiseek.commands.common import print_table

CONTROLLERS = ["circle", "greedy", "mpc", "mappo"]


def main(episodes: int = 4) -> None:
    result = compare(CONTROLLERS, episodes=episodes, seed=0, n_seekers=2, floor=False)
    columns, rows = table_rows(result)
    print_table(f"2 seekers, patrol target, {episodes} episodes", columns, rows)
    summary = result.summary()
    best = min(CONTROLLERS, key=lambda name: summary[name]["tracking_error_settled"])
    print(f"lowest settled tracking error: {best}")


if __name__ == "__main__":  # compare's worker processes import this file: keep the run guarded
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4)
