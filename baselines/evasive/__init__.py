"""Evasive targets: learned target policies (SB3, TD3 by default) trained against a seeker, and
alternating best responses (the seeker side answers, then the target again).

The target is ``target_0`` of ``multiseek.TargetEnv`` (learned-target mode) with continuous
actions: a velocity ``[north, east]`` as a fraction of ``target_speed`` (1.7 m/s by default).
Its observation (normalised, see ``multiseek.observations.target_observations``) holds its own
state, the seekers and the seekers' belief of it.

Reward. The SPEC's default target reward is the entropy of the seekers' belief. An evasive
target is judged by the seekers' tracking error, and the cheapest way for a slow target to hurt
a constant-velocity filter is to make it *confidently wrong* (turn, so that a tight belief runs
off along the old velocity): that lowers nothing in the entropy. The trainer therefore uses
``target_reward="tracking_error"`` (the estimate's error in units of ``safe_distance``) unless
told otherwise; both are offered.

Rounds (``alternate``). Round 0 trains a target against the named seeker. Round ``k >= 1``
first lets the seeker side respond to the target of round ``k - 1``, by

* ``policy``: a learned seeker (``baselines.learned``'s preset, ``build_model`` and
  ``SeekerEnv(target_policy=...)``) trained against that target,
* ``belief``: the same seeker with the manoeuvre-aware particle filter
  (``motion_model="manoeuvre"``),
* ``both``: a learned seeker trained with the manoeuvre-aware filter,
* ``tune``: the same controller with its orbit radius re-tuned against that target (a grid
  search on tuning seeds under a collision cap; ``circle``),

then trains the target of round ``k`` (warm-started from round ``k - 1``) against the new
seeker. Every seeker is measured against the patrol target and against the targets of its
round, on the same seeds.

``load_evasive_target(config)`` loads the shipped model ``multiseek/models/evasive_target.zip``
(with its sidecar ``evasive_target.json``) as a policy ``policy(obs, view) -> action``.

Modules: ``target`` (the scenario, ``TargetPolicy``, saving and loading), ``seekers`` (seekers
by name, ``evaluate``), ``training`` (``train_target``), ``responses`` (``train_seeker``,
``tune_seeker``) and ``rounds`` (``alternate`` and its table).
"""

from baselines.evasive.responses import (
    RESPONSES,
    TUNE_EPISODES,
    TUNE_RADII,
    train_seeker,
    tune_seeker,
)
from baselines.evasive.rounds import ROUND_COLUMNS, Log, Round, alternate, round_rows
from baselines.evasive.seekers import Seeker, evaluate, make_seeker, named_seeker
from baselines.evasive.target import (
    EVASIVE_FIELDS,
    EVASIVE_MODEL,
    TARGET_ALGOS,
    TARGET_REWARDS,
    TargetPolicy,
    evasive_config,
    load_evasive_target,
    load_target,
    load_trainable,
    save_target,
    target_scenario,
)
from baselines.evasive.training import TARGET_SB3, train_target
from baselines.model_io import MODELS_DIR
from multiseek.wrappers import Policy

__all__ = [
    "EVASIVE_FIELDS",
    "EVASIVE_MODEL",
    "MODELS_DIR",
    "RESPONSES",
    "ROUND_COLUMNS",
    "TARGET_ALGOS",
    "TARGET_REWARDS",
    "TARGET_SB3",
    "TUNE_EPISODES",
    "TUNE_RADII",
    "Log",
    "Policy",
    "Round",
    "Seeker",
    "TargetPolicy",
    "alternate",
    "evaluate",
    "evasive_config",
    "load_evasive_target",
    "load_target",
    "load_trainable",
    "make_seeker",
    "named_seeker",
    "round_rows",
    "save_target",
    "target_scenario",
    "train_seeker",
    "train_target",
    "tune_seeker",
]
