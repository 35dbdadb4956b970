"""The particle filter and the EKF on the same readings (``multiseek compare-filters`` in Python).

A ``circle`` controller flies on the env's particle filter; each episode's readings are fed to
both filters. Run: ``python examples/pf_vs_ekf.py [EPISODES] [--out DIR]``; the plot goes to
``DIR/pf_vs_ekf.png`` (default ``runs/example/``, git-ignored).
"""

import argparse
from pathlib import Path

from baselines.filter_compare import compare_filters, plot_errors
from multiseek import ScenarioConfig

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("episodes", type=int, nargs="?", default=10)
parser.add_argument("--out", type=Path, default=Path("runs/example"), help="output folder")
args = parser.parse_args()
result = compare_filters(
    controller="circle",
    episodes=args.episodes,
    seed=0,
    config=ScenarioConfig(target_motion="patrol"),
)
for name, figures in result.results().items():
    print(
        f"{name:>8}: error {figures['tracking_error']:.2f} m, "
        f"settled {figures['tracking_error_settled']:.2f} m, "
        f"NEES in 95% bounds {100 * figures['nees_in_bounds']:.0f} %, "
        f"{figures['update_us']:.0f} us/update, {figures['resets']} resets"
    )
args.out.mkdir(parents=True, exist_ok=True)
path = args.out / "pf_vs_ekf.png"
plot_errors(result, path)
print(f"wrote {path}")
