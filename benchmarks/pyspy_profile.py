"""A sampling profile (py-spy) of a workload, summarised as the share of samples per function:
by own time (the frame on top of the stack) and inclusive (anywhere on the stack).

    pip install py-spy
    python benchmarks/pyspy_profile.py single            # the PettingZoo env, B = 1, 3000 steps
    python benchmarks/pyspy_profile.py batched numpy     # the batched core, B = 256, 200 steps
    python benchmarks/pyspy_profile.py batched torch

py-spy samples the running interpreter from outside (``--native`` adds the C frames of numpy
and torch below the Python ones), so the profile costs the workload nothing, unlike cProfile.
"""

from __future__ import annotations

import collections
import subprocess
import sys
import tempfile
from pathlib import Path

WORKLOADS = {
    "single": """
import numpy as np
from multiseek.env import MultiSeekEnv
env = MultiSeekEnv()
rng = np.random.default_rng(0)
env.reset(seed=0)
for _ in range(3000):
    if not env.agents:
        env.reset()
    env.step({"seeker_0": int(rng.integers(0, 13))})
""",
    "batched": """
import sys
import numpy as np
from multiseek.config import ScenarioConfig
from multiseek.rng import spawn
from multiseek.sim import Simulator
from multiseek.world.dynamics import discrete_velocity
sim = Simulator(ScenarioConfig(backend=sys.argv[1]), 256)
sim.reset(spawn(0, 256))
rng = np.random.default_rng(0)
for _ in range(200):
    sim.step(discrete_velocity(rng.integers(0, 13, size=(256, 1))))
""",
}


def _frame_name(frame: str) -> str:
    """``func (dir/file.py:line)`` or ``symbol (lib.so)`` as ``func (file.py)``."""
    func, sep, where = frame.rpartition(" (")
    if not sep:
        return frame
    where = where.removesuffix(")").split(":")[0].rsplit("/", 1)[-1]
    return f"{func} ({where})"


def summarise(raw: Path, top: int = 25) -> None:
    """Print the functions with the largest own and inclusive shares of the samples."""
    own: collections.Counter[str] = collections.Counter()
    inclusive: collections.Counter[str] = collections.Counter()
    total = 0
    for line in raw.read_text().splitlines():
        stack, _, count = line.rpartition(" ")
        if not stack:
            continue
        n = int(count)
        frames = [_frame_name(f) for f in stack.split(";")]
        total += n
        own[frames[-1]] += n
        for name in set(frames):
            inclusive[name] += n
    print(f"{total} samples")
    print(f"{'own %':>6s}  function")
    for name, n in own.most_common(top):
        print(f"{100 * n / total:6.1f}  {name}")
    print(f"\n{'incl %':>6s}  function")
    for name, n in inclusive.most_common(top + 10):
        print(f"{100 * n / total:6.1f}  {name}")


def main() -> None:
    kind = sys.argv[1] if len(sys.argv) > 1 else "single"
    extra = sys.argv[2:]
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "profile.txt"
        cmd = ["py-spy", "record", "--format", "raw", "--rate", "500", "--native", "-o", str(raw)]
        cmd += ["--", sys.executable, "-c", WORKLOADS[kind], *extra]
        subprocess.run(cmd, check=True, capture_output=True)
        summarise(raw)


if __name__ == "__main__":
    main()
