"""The particle filter and the EKF on the same readings (``multiseek compare-filters`` in Python).

A ``circle`` controller flies on the env's particle filter; each episode's readings are fed to
both filters. Run: ``python examples/pf_vs_ekf.py [episodes]``.
"""

import sys

from baselines.filter_compare import compare_filters, plot_errors
from multiseek import ScenarioConfig

episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 10
result = compare_filters(
    controller="circle", episodes=episodes, seed=0, config=ScenarioConfig(target_motion="patrol")
)
for name, figures in result.results().items():
    print(
        f"{name:>8}: error {figures['tracking_error']:.2f} m, "
        f"settled {figures['tracking_error_settled']:.2f} m, "
        f"NEES in 95% bounds {100 * figures['nees_in_bounds']:.0f} %, "
        f"{figures['update_us']:.0f} us/update, {figures['resets']} resets"
    )
plot_errors(result, "pf_vs_ekf.png")
print("wrote pf_vs_ekf.png")
