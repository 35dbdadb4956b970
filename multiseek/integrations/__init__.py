"""Adapters to outside training frameworks; each needs its own extra (``rllib``: Ray RLlib).

Nothing here is imported by the core: ``import multiseek.integrations.rllib`` needs ``ray``.
"""
