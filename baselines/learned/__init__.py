"""Learned seekers on Stable-Baselines3: ``dqn``, ``ddpg`` and ``td3`` (SPEC 6).

Two presets per algorithm:

* ``paper`` -- Table 1 of the paper: batch 128, replay 1e5, learning rate 5e-4 (DQN) / 1e-3
  (DDPG, TD3), soft target update tau 5e-4 / 1e-3 / 1e-3, warm-up 1000 / 10000 / 10000 steps,
  two hidden layers of 512 and 384 ReLU units (tanh actor output, SB3's default for DDPG/TD3),
  gamma 0.995, the paper's 7-float ``paper`` observation and the paper's ``collision_weight = 1``.
  The paper's exploration "0.9 to 0.1, decay 1666" is an exponential schedule
  ``eps = 0.1 + 0.8 exp(-t / 1666)`` that is within 5 % of its end after ``3 * 1666 = 5000`` steps.
  SB3 only has linear schedules, so it maps to a linear decay 0.9 -> 0.1 over 5000 steps:
  ``exploration_initial_eps=0.9, exploration_final_eps=0.1, exploration_fraction=5000 / T`` for
  DQN, and for DDPG/TD3 a Gaussian action noise (``LinearDecayNoise``) whose standard deviation
  (in units of the action range, actions in [-1, 1]) decays linearly from 0.9 to 0.1 over the
  first 5000 noisy steps (SB3 acts uniformly at random during the warm-up, without noise).
* ``tuned`` -- ours, sized for 2 CPU cores: the normalised relative ``rich`` observation,
  ``collision_weight = 10`` (with the paper's weight 1 the return barely separates 1 % from
  10 % collisions; 10 makes a collision step cost about as much as the whole entropy term),
  gamma 0.98, shorter warm-up, 256-256 networks (about 2x the gradient steps per second of
  512-384 on one thread), a noise of 0.5 -> 0.1 over half the run for DDPG/TD3, and
  continuous actions for DDPG/TD3 (the paper's DDPG/TD3 chose among the headings too).

``LearnedController`` loads a saved model and acts deterministically; it rebuilds the
observation the model was trained on from the ``BeliefView`` when the running env uses another
``obs_mode`` and converts between discrete and continuous actions. The registry names ``dqn``,
``ddpg`` and ``td3`` load the shipped models ``multiseek/models/<algo>.zip``, each with a
sidecar ``<algo>.json`` holding its training config and figures.

Modules: ``presets`` (the presets, the SB3 model and its noise), ``controller``
(``LearnedController`` and the registry names), ``training`` (``train`` and its evaluation);
saving and loading models is ``baselines.model_io``.
"""

from baselines.learned.controller import (
    OBS_FIELDS,
    LearnedController,
    model_policy,
    observation_from_view,
)
from baselines.learned.presets import (
    PAPER_EPS_DECAY,
    PAPER_EPS_STEPS,
    PRESETS,
    LinearDecayNoise,
    Preset,
    build_model,
    make_noise,
    preset,
    seed_training_episodes,
    training_config,
)
from baselines.learned.training import EVAL_SEED_BASE, TrainResult, evaluate_policy, train
from baselines.model_io import (
    ALGOS,
    INFERENCE_OBJECTS,
    MODELS_DIR,
    algo_class,
    load_model,
    read_sidecar,
    save_model,
    sidecar_path,
)
from multiseek.metrics import METRIC_NAMES as METRICS

__all__ = [
    "ALGOS",
    "EVAL_SEED_BASE",
    "INFERENCE_OBJECTS",
    "METRICS",
    "MODELS_DIR",
    "OBS_FIELDS",
    "PAPER_EPS_DECAY",
    "PAPER_EPS_STEPS",
    "PRESETS",
    "LearnedController",
    "LinearDecayNoise",
    "Preset",
    "TrainResult",
    "algo_class",
    "build_model",
    "evaluate_policy",
    "load_model",
    "make_noise",
    "model_policy",
    "observation_from_view",
    "preset",
    "read_sidecar",
    "save_model",
    "seed_training_episodes",
    "sidecar_path",
    "train",
    "training_config",
]
