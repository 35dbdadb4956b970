"""`multiseek compare` with run 2's RLlib seeker registered as `rllib` (one process, so that the
registration made here is the one the harness sees)."""

import sys

from baselines.base import register_factory
from baselines.rllib_seeker import RLlibSeeker
from multiseek.cli import main

PATH = "runs/rllib/long2_ckpt/seeker_policy.pt"
register_factory("rllib", lambda config, seed=None, **kw: RLlibSeeker(config, seed, path=PATH))
sys.exit(main(["compare", "--workers", "1", *sys.argv[1:]]))
