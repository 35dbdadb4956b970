"""Train a TD3 seeker and evaluate it against ``hover``.

python examples/train_seeker.py [TIMESTEPS]

TIMESTEPS defaults to 20,000 training steps; give fewer for a quick run, e.g.
``python examples/train_seeker.py 300``. The model goes to ``runs/example/td3.zip``.
"""

import sys

from baselines import learned
from baselines.base import make
from multiseek.config import ScenarioConfig

timesteps = int(sys.argv[1]) if len(sys.argv) > 1 else 20_000
result = learned.train(
    "td3",
    preset_name="tuned",  # rich observation, collision_weight 10, continuous actions
    timesteps=timesteps,
    eval_every=max(timesteps // 4, 1),
    eval_episodes=10,
    out="runs/example/td3.zip",
)
print("training:", result.meta["wall_time_s"], "s,", result.meta["steps_per_s"], "steps/s")

# the trained model as a controller, on the paper's scenario (seeds 0..19)
config = ScenarioConfig(action_mode="continuous", obs_mode="rich")
for name, ctrl in [
    ("td3", learned.LearnedController(config, path=result.model_path)),
    ("hover", make("hover", config)),
]:
    m = learned.evaluate_policy(ctrl, config, episodes=20, seed=0)
    print(
        f"{name:6s} settled error {m['tracking_error_settled']:.2f} m, "
        f"collisions {100 * m['collision_rate']:.1f} %, cost {m['average_cost']:.3f}"
    )
