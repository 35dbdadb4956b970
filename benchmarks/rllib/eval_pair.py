"""Evaluate the RLlib seeker against the scripted and SB3 seekers, versus the scripted patrol
target and versus the RLlib-trained target (the pair's own opponent). Same seeds for all.

    python benchmarks/rllib/eval_pair.py [CKPT_DIR|shipped] [EPISODES] [OUT_JSON]

``shipped`` (the default) takes ``multiseek/models/rllib_{seeker,target}.pt``; a directory
takes the ``{seeker,target}_policy.pt`` that ``train-rllib --checkpoint`` wrote there."""

import json
import sys
import time

from baselines import base
from baselines.rllib_seeker import RLlibSeeker, RLlibTarget
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.metrics import summarize_episodes
from multiseek.rollout import rollout

CKPT = sys.argv[1] if len(sys.argv) > 1 else "shipped"
EPISODES = int(sys.argv[2]) if len(sys.argv) > 2 else 30
OUT = sys.argv[3] if len(sys.argv) > 3 else "runs/rllib/eval_pair.json"
if CKPT == "shipped":
    SEEKER, TARGET = "multiseek/models/rllib_seeker.pt", "multiseek/models/rllib_target.pt"
else:
    SEEKER, TARGET = f"{CKPT}/seeker_policy.pt", f"{CKPT}/target_policy.pt"
SEEKERS = ("rllib", "circle", "greedy", "mpc", "dqn", "ddpg", "td3")
rows = []
for target in ("patrol", "rllib-target"):
    config = ScenarioConfig(learned_target=(target == "rllib-target"))
    env = MultiSeekEnv(config=config)
    for name in SEEKERS:
        if name == "rllib":
            seeker = RLlibSeeker(config, seed=0, path=SEEKER)
        else:
            seeker = base.make(name, config, seed=0)
        policies = {"seeker_0": seeker}
        if config.learned_target:
            policies["target_0"] = RLlibTarget(config, TARGET)
        t0 = time.perf_counter()
        ms = [rollout(env, policies, seed=k).metrics for k in range(EPISODES)]
        row = {
            "target": target,
            "seeker": name,
            "seeds": [0, EPISODES - 1],
            **summarize_episodes(ms).mean_row(intervals=True),  # means and 95 % intervals
            "wall_s": time.perf_counter() - t0,
        }
        rows.append(row)
        print(json.dumps(row), flush=True)
with open(OUT, "w") as f:
    json.dump(rows, f, indent=2)
