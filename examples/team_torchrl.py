"""A seeker team with MAPPO on TorchRL: a few training iterations of ``train_team`` (what
``multiseek train-team`` runs) on a small setup, then the shipped two-seeker team
(``multiseek/models/mappo_team.pt``, the controller ``mappo``) on a few episodes.

Run: ``python examples/team_torchrl.py [ITERATIONS]`` (default 3, about a minute).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from baselines.evaluate import compare, table_rows
from multiseek.commands.common import print_table
from multiseek.integrations.torchrl_mappo import (
    ITERATION_COLUMNS,
    TeamConfig,
    iteration_row,
    train_team,
)


def main(iterations: int = 3) -> None:
    # 1. train: 32 envs x 50 steps per iteration, 500 particles, evaluated every iteration
    cfg = TeamConfig(
        n_seekers=2,
        scenario={"collision_weight": 10.0, "n_particles": 500, "max_steps": 50},
        num_envs=32,
        steps_per_env=50,
        minibatch=400,
        iterations=iterations,
        eval_every=1,
        eval_envs=8,
    )
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "team.pt"
        run = train_team(cfg, out, checkpoint=Path(folder) / "team.ckpt")
        rows = [iteration_row(f) for f in run.iterations]
        print_table(f"MAPPO: {run.env_steps} env steps", ITERATION_COLUMNS, rows)

    # 2. the shipped team (DAgger from greedy, then MAPPO: 43 minutes) against the circling seekers
    result = compare(["circle", "mappo"], episodes=4, seed=0, n_seekers=2, floor=False)
    columns, table = table_rows(result)
    print_table("2 seekers, patrol target, 4 episodes", columns, table)


if __name__ == "__main__":  # compare's worker processes import this file: keep the run guarded
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
