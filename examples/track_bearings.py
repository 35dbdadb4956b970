"""Track a target from bearings with the standalone filters, as one would with filterpy.

Two seekers fly past a target moving east; each step both take a bearing (relative to their
heading, radians) and both filters fuse them. Then the same readings go through a bearing log
(CSV) and are replayed, as ``multiseek track LOG.csv`` does with a real flight's log.
Run: ``python examples/track_bearings.py [--out DIR]``; the log and the estimates go to
``DIR/bearings.csv`` and ``DIR/bearings_est.csv`` (default ``runs/example/``, git-ignored).
"""

import argparse
from pathlib import Path

import numpy as np

from multiseek.belief import BearingEKF, ParticleFilter
from multiseek.tracklog import LogRecorder, read_log, replay, write_estimates
from multiseek.world.sensors import BearingSensor

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", type=Path, default=Path("runs/example"), help="output folder")
args = parser.parse_args()
args.out.mkdir(parents=True, exist_ok=True)
log_path, est_path = args.out / "bearings.csv", args.out / "bearings_est.csv"

rng = np.random.default_rng(0)
sensor = BearingSensor(np.radians(5.0))  # z = wrap(beta - h + N(0, sigma^2)) in [0, 2 pi)
pf = ParticleFilter(n_particles=2000, area_size=200.0, seed=0)
ekf = BearingEKF(area_size=200.0, bearing_sigma_deg=5.0)
recorder = LogRecorder()

target = np.array([80.0, 40.0, 0.0, 1.5])  # [n, e, vn, ve]: metres, m/s
seekers = np.array([[20.0, 20.0, 0.0], [180.0, 100.0, np.pi]])  # [n, e, heading east of north]
for step in range(1, 61):
    target[:2] += target[2:]
    seekers[0, :2] += [2.0, 1.0]  # the first flies north-north-east, the second south
    seekers[1, :2] += [-2.0, 0.0]
    z = sensor.sample(rng, seekers[None], target[None, None])[0, :, 0]  # (S,) radians
    pf.predict(1.0)
    pf.update(z, seekers)
    ekf.predict(1.0)
    ekf.update(z, seekers)
    recorder.record(float(step), seekers, z, target)
    if step % 15 == 0:
        for name, f in (("PF", pf), ("EKF", ekf)):
            err = np.linalg.norm(f.estimate[:2] - target[:2])
            std = np.sqrt(np.diag(f.cov)[:2])
            print(
                f"t={step:2d}s {name:>3}: error {err:5.1f} m, std {std.round(1)} m, "
                f"H {f.entropy():.2f} nats"
            )

recorder.write(log_path)
log = read_log(log_path)
est = replay(log, filter="ekf")
assert est.error is not None  # the log holds the true target
write_estimates(est_path, est)
print(
    f"replayed {len(log)} readings: final EKF error {est.error[-1]:.1f} m "
    f"(wrote {log_path}, {est_path})"
)
