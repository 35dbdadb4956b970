"""Train an evasive target against a seeker, measure it, and play the shipped one.

    python examples/train_evasive_target.py --seeker circle --timesteps 3000 --episodes 10

trains a TD3 target (``target_0`` of ``multiseek.TargetEnv``, continuous velocity actions,
rewarded by the seekers' tracking error) against ``--seeker`` for a few thousand steps, then
compares the seeker's settled error against the scripted patrol target and against the new
target on the same seeds. The shipped target (``multiseek/models/evasive_target.zip``, trained
for much longer, see ``multiseek/models/EVASIVE.md``) is measured the same way when present.
The full command with alternating rounds is ``multiseek train-target``.
"""

from __future__ import annotations

import argparse

from baselines import evasive
from baselines.base import make
from multiseek.config import ScenarioConfig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeker", default="circle")
    parser.add_argument("--timesteps", type=int, default=3000)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    config = ScenarioConfig(target_reward="tracking_error")
    seeker = evasive.named_seeker(args.seeker, config)
    model = evasive.train_target(seeker, args.timesteps, seed=args.seed, progress_bar=True)
    fresh = evasive.TargetPolicy(model, evasive.target_scenario(config))

    def factory(cfg: ScenarioConfig) -> evasive.Policy:
        return make(args.seeker, cfg, seed=0)

    rows = [("patrol", evasive.evaluate(factory, config, None, args.episodes))]
    rows.append(("fresh target", evasive.evaluate(factory, config, fresh, args.episodes)))
    if evasive.EVASIVE_MODEL.is_file():
        shipped = evasive.load_evasive_target(evasive.evasive_config(config))
        rows.append(("shipped target", evasive.evaluate(factory, config, shipped, args.episodes)))
    print(f"{args.seeker}, {args.episodes} episodes (seeds 0..{args.episodes - 1}):")
    for name, m in rows:
        print(
            f"  vs {name:15s} settled error {m['tracking_error_settled']:6.2f} m, "
            f"collisions {100 * m['collision_rate']:4.1f} %"
        )


if __name__ == "__main__":
    main()
