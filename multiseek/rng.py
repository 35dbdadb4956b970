"""Random-number plumbing for the batched core.

Every random draw of a batch of ``B`` environments comes from one ``numpy.random.Generator``
per environment (``rngs[b]``), so that environment ``b`` of a batch draws exactly what a single
environment seeded the same way draws. Nothing here touches the global ``numpy.random`` state.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import DTypeLike, NDArray

Generators = Sequence[np.random.Generator]


def as_generators(rng: np.random.Generator | Generators, batch: int) -> list[np.random.Generator]:
    """A list of ``batch`` generators: a sequence is checked, a single generator serves B = 1."""
    if isinstance(rng, np.random.Generator):
        if batch != 1:
            raise ValueError(f"a single Generator serves a batch of 1, got batch {batch}")
        return [rng]
    rngs = list(rng)
    if len(rngs) != batch:
        raise ValueError(f"expected {batch} generators, got {len(rngs)}")
    return rngs


def standard_normal(
    rngs: Generators, shape: tuple[int, ...], dtype: DTypeLike = np.float64
) -> NDArray[np.floating]:
    """Draws of shape ``(B, *shape)``: row ``b`` from ``rngs[b]``."""
    out = np.empty((len(rngs), *shape), dtype=dtype)
    for b, rng in enumerate(rngs):
        rng.standard_normal(out=out[b], dtype=dtype)
    return out


def uniform(rngs: Generators, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """Uniform draws on ``[0, 1)`` of shape ``(B, *shape)``: row ``b`` from ``rngs[b]``."""
    out = np.empty((len(rngs), *shape), dtype=np.float64)
    for b, rng in enumerate(rngs):
        rng.random(out=out[b])
    return out


def spawn(seed: int | None, count: int) -> list[np.random.Generator]:
    """``count`` generators for seeds ``seed, seed + 1, ...`` (as Gymnasium's vector envs do)."""
    if seed is None:
        root = np.random.SeedSequence()
        return [np.random.Generator(np.random.PCG64(s)) for s in root.spawn(count)]
    return [np.random.default_rng(seed + i) for i in range(count)]
