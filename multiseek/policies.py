"""Exported MLP policies as plain torch tensors (format ``multiseek-rllib-mlp-v1``): the
payload's forward pass and its format-checked loader.

``multiseek.integrations.rllib.export_policy`` writes the payload (``{"format", "module_id",
"layers": [(W, b), ...], "activation", "action", "env_config"}``) and ``baselines.rllib_seeker``
acts with it; both import this module, which needs only torch (the ``rl`` extra), not Ray.

A ``train-team`` policy (``multiseek.integrations.torchrl_mappo``, ``module_id``
``mappo_seeker``) has the action ``{"type": "tanh_box", "dim": 2, "scale": {...}}``: its
outputs are a ``TanhNormal``'s ``loc`` and scale parameters, turned into actions by
``tanh_normal_action``.
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Mapping
from pathlib import Path
from typing import Any

FORMAT = "multiseek-rllib-mlp-v1"
#: the ``tanh_box`` action's scale mapping (TensorDict's ``NormalParamExtractor`` defaults:
#: ``softplus(x + inv_softplus(bias - min_val)) + min_val``, floored at ``lower_bound``)
TANH_BOX_SCALE: dict[str, Any] = {
    "mapping": "biased_softplus",
    "bias": 1.0,
    "min_val": 0.01,
    "lower_bound": 1e-4,
}


def tanh_box_payload(
    layers: list[tuple[Any, Any]],
    env_config: Mapping[str, Any],
    module_id: str,
    training: Mapping[str, Any],
) -> dict[str, Any]:
    """The payload of a ``tanh_box`` tanh MLP policy: ``layers`` ``(W, b)`` (torch tensors,
    input first) map an observation to ``[loc (2), scale parameters (2)]``; ``env_config``
    the scenario it was trained on (``ScenarioConfig.to_dict()``); ``training`` what
    produced it."""
    return {
        "format": FORMAT,
        "module_id": module_id,
        "layers": layers,
        "activation": "tanh",
        "action": {"type": "tanh_box", "dim": 2, "scale": dict(TANH_BOX_SCALE)},
        "env_config": dict(env_config),
        "training": dict(training),
    }


def tanh_box_scale_parameter(scale: float) -> float:
    """The scale parameter (the MLP's raw output) at which a ``tanh_box`` policy's
    ``TanhNormal`` has the scale ``scale`` (> ``TANH_BOX_SCALE["min_val"]``)."""
    s = TANH_BOX_SCALE
    if not scale > s["min_val"]:
        raise ValueError(f"scale must be over {s['min_val']}, got {scale!r}")
    return math.log(math.expm1(scale - s["min_val"])) - _scale_shift(s)


def _scale_shift(s: Mapping[str, Any]) -> float:
    """The biased softplus's shift ``inv_softplus(bias - min_val)`` of a scale mapping."""
    return math.log(math.expm1(s["bias"] - s["min_val"]))


def mlp_forward(payload: Mapping[str, Any], obs: Any) -> Any:
    """The exported actor's outputs for a float tensor ``obs (N, dim)``: logits, or for a Box
    action the Gaussian's mean then log-std."""
    import torch

    act = {"tanh": torch.tanh, "relu": torch.relu}[payload["activation"]]
    x = obs
    layers = payload["layers"]
    for i, (w, b) in enumerate(layers):
        x = torch.nn.functional.linear(x, w, b)
        if i < len(layers) - 1:
            x = act(x)
    return x


def tanh_normal_action(payload: Mapping[str, Any], out: Any, noise: Any | None) -> Any:
    """The action in ``[-1, 1]`` of a ``tanh_box`` policy from its outputs ``out (..., 2 *
    dim)`` (``loc`` then scale parameters, TensorDict's ``NormalParamExtractor`` layout):
    ``tanh(loc + scale * noise)`` for a standard normal ``noise (..., dim)`` (a sample of the
    ``TanhNormal``), ``tanh(loc)`` for None (its deterministic action)."""
    import torch

    spec = payload["action"]
    dim = int(spec["dim"])
    loc = out[..., :dim]
    if noise is None:
        return torch.tanh(loc)
    s = spec["scale"]  # softplus(x + inv_softplus(bias - min_val)) + min_val, floored
    scale = torch.nn.functional.softplus(out[..., dim : 2 * dim] + _scale_shift(s)) + s["min_val"]
    scale = scale.clamp_min(s["lower_bound"])
    return torch.tanh(loc + scale * torch.as_tensor(noise, dtype=loc.dtype))


def load_policy(path: str | Path) -> dict[str, Any]:
    """An exported policy (``torch.load(weights_only=True)``), format-checked."""
    try:
        import torch
    except ModuleNotFoundError as err:  # pragma: no cover - depends on the install
        raise ValueError("RLlib policies need torch: pip install 'multiseek[rl]'") from err
    p = Path(path)
    if not p.is_file():
        raise ValueError(
            f"no exported policy at {str(p)!r} (train-rllib --checkpoint DIR writes RLlib's, "
            "train-team --out PATH a team's)"
        )
    try:
        payload = torch.load(p, weights_only=True)
    except (  # what torch's weights-only unpickler raises on a file of another kind
        RuntimeError,
        ValueError,
        EOFError,
        OSError,
        pickle.UnpicklingError,
        KeyError,
        IndexError,
        TypeError,
        AttributeError,
    ) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        if isinstance(err, (KeyError, IndexError, TypeError, AttributeError)):
            first = f"unreadable by torch.load ({type(err).__name__} {first})"
        raise ValueError(f"{str(p)!r} is not an exported policy ({FORMAT}): {first}") from err
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ValueError(f"{str(p)!r} is not an exported policy ({FORMAT})")
    return payload
