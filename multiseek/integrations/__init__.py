"""Adapters to outside training frameworks; each needs its own extra (``rllib``: Ray RLlib;
``marl``: TorchRL, for ``multiseek.integrations.torchrl.MultiSeekTorchEnv``).

Nothing here is imported by the core: ``import multiseek.integrations.rllib`` needs ``ray``,
``import multiseek.integrations.torchrl`` needs ``torchrl``.
"""
