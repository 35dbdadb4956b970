"""Every script of ``examples/`` runs end to end, at a small size, in a fresh process and an
empty working folder (they write their plots and logs under its ``runs/example/``), and says
what it found."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: script, its small arguments, a line its output must hold, the files it must write
RUNS = [
    ("compare_seekers.py", ["2"], "circle", ["runs/example/compare_seekers.png"]),
    ("compare_team.py", ["1"], "lowest settled tracking error", []),
    ("marl_independent_learners.py", ["--episodes", "2", "--steps", "20"], "2 episodes", []),
    ("pf_vs_ekf.py", ["1"], "wrote runs/example/pf_vs_ekf.png", ["runs/example/pf_vs_ekf.png"]),
    ("team_torchrl.py", ["1"], "mappo", []),
    ("torch_backend.py", ["--batch", "8", "--steps", "5"], "torch", []),
    (
        "track_bearings.py",
        [],
        "replayed 120 readings",
        ["runs/example/bearings.csv", "runs/example/bearings_est.csv"],
    ),
    ("train_evasive_target.py", ["--timesteps", "300", "--episodes", "1"], "settled error", []),
    ("train_seeker.py", ["300"], "settled error", []),
]


def test_every_example_is_covered() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(r[0] for r in RUNS)


@pytest.mark.parametrize(("script", "args", "says", "writes"), RUNS, ids=[r[0] for r in RUNS])
def test_example_runs(
    script: str, args: list[str], says: str, writes: list[str], tmp_path: Path
) -> None:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert says in done.stdout, done.stdout[-2000:]
    for name in writes:
        assert (tmp_path / name).stat().st_size > 0, name
