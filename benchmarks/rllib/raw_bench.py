"""Raw PettingZoo env steps/s (multiseek.benchmark.single_env_steps_per_s: random discrete actions)
at the train-rllib scenario and at the default scenario; prints one JSON line."""

import json
import os
import time

from multiseek.benchmark import single_env_steps_per_s
from multiseek.config import ScenarioConfig

run_cfg = ScenarioConfig(
    learned_target=True, n_particles=500, obs_mode="rich", collision_weight=10.0
)
print(
    json.dumps(
        {
            "time": time.strftime("%H:%M:%S"),
            "load1": os.getloadavg()[0],
            "run_scenario_steps_per_s": single_env_steps_per_s(run_cfg, episodes=20),
            "default_scenario_steps_per_s": single_env_steps_per_s(ScenarioConfig(), episodes=20),
        }
    )
)
