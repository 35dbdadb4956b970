"""Random-number plumbing for the batched core.

Every random draw of a batch of ``B`` environments comes from one ``numpy.random.Generator``
per environment (``rngs[b]``), so that environment ``b`` of a batch draws exactly what a single
environment seeded the same way draws. Nothing here touches the global ``numpy.random`` state.

``standard_normal_f32`` is the fast path of the particle filter's process noise (8,000 normals
per environment step, the largest single cost of a step): Box-Muller over the raw 64-bit words
of each environment's bit generator, in float32 SIMD (about 4x numpy's float64 ziggurat here).

``torch_rng_restored`` runs a training that seeds torch's global generators on a fork of them,
so that the caller's torch random state is the same afterwards.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Mapping, Sequence
from typing import cast

import numpy as np
from numpy.typing import DTypeLike, NDArray

from multiseek.arrays import Floats

Generators = Sequence[np.random.Generator]


def check_seed(seed: object, name: str = "seed") -> int | None:
    """``seed`` as an int (None stays None), or a ValueError naming ``name`` and the value:
    a seed is a non-negative integer, as ``gymnasium.utils.seeding.np_random`` takes it."""
    if seed is None:
        return None
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
        if seed >= 0:
            return int(seed)
    raise ValueError(f"{name} must be None or a non-negative integer, got {seed!r}")


#: episode seeds of training runs: training seed ``s`` takes ``TRAINING_SEED_BASE +
#: TRAINING_SEED_STRIDE * s + start`` (sub-env ``i``: plus ``i``), clear of the evaluation
#: seeds 0-99 and the tuning and selection seeds 10,000+ that evaluations use
TRAINING_SEED_BASE = 1_000_000
TRAINING_SEED_STRIDE = 1_000_000_000


def training_seed(seed: int, start: int = 0) -> int:
    """The first episode seed of training seed ``seed``'s envs (sub-env ``i`` takes it plus
    ``i``); ``start`` (under ``TRAINING_SEED_STRIDE``) moves a resumed run past the seeds of
    the run it continues, so it does not replay that run's episodes."""
    if check_seed(seed, "training seed") is None:
        raise ValueError("training seed must be a non-negative integer, got None")
    if not 0 <= start < TRAINING_SEED_STRIDE:
        raise ValueError(
            f"training seed start must lie in [0, {TRAINING_SEED_STRIDE}), got {start}"
        )
    return TRAINING_SEED_BASE + TRAINING_SEED_STRIDE * int(seed) + int(start)


def check_generators(rngs: object, count: int, name: str = "rngs") -> list[np.random.Generator]:
    """``rngs`` (a sequence or array of ``numpy.random.Generator``, not one generator) as a
    list of ``count`` of them, or a ValueError naming ``name`` (and the entry) and the value.
    The one check of a batch's generators (``Simulator.reset``, the checked resamplers)."""
    if isinstance(rngs, (np.random.Generator, str, bytes, Mapping)):
        raise ValueError(
            f"{name} must be a sequence of {count} numpy.random.Generator, got {rngs!r}"
        )
    try:
        out = list(rngs)  # type: ignore[call-overload]
    except TypeError as err:
        raise ValueError(
            f"{name} must be a sequence of {count} numpy.random.Generator, got {rngs!r}"
        ) from err
    if len(out) != count:
        raise ValueError(f"{name} must be {count} generators, got {len(out)}")
    for i, rng in enumerate(out):
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"{name}[{i}] must be a numpy.random.Generator, got {rng!r}")
    return cast("list[np.random.Generator]", out)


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
) -> Floats:
    """Draws of shape ``(B, *shape)``: row ``b`` from ``rngs[b]``."""
    out = np.empty((len(rngs), *shape), dtype=dtype)
    for b, rng in enumerate(rngs):
        rng.standard_normal(out=out[b], dtype=out.dtype)
    return out


U32_SCALE = np.float32(2.0**-32)
U32_ANGLE = np.float32(2 * np.pi * 2.0**-32)


def standard_normal_f32(rngs: Generators, shape: tuple[int, ...]) -> NDArray[np.float32]:
    """Standard normal float32 draws of shape ``(B, *shape)``, row ``b`` from ``rngs[b]``.

    Box-Muller on 32-bit uniforms: each of ``ceil(m / 2)`` raw 64-bit words of ``rngs[b]``'s
    bit generator gives two 32-bit integers ``k``; ``u = (k + 1/2) 2^-32`` lies in ``(0, 1]``
    (never 0, so no infinite radius; the largest draw is about 6.8). The first half of a row
    is ``sqrt(-2 log u1) cos(2 pi u2)``, the second half the matching ``sin``. Exactly normal
    up to float32 rounding; deterministic for the same generator states.
    """
    b = len(rngs)
    m = math.prod(shape)
    half = (m + 1) // 2
    raw = raw_words(rngs, half)
    u = raw.view(np.uint32).astype(np.float32)  # (B, 2 * half)
    radius, angle = u[:, :half], u[:, half:]
    radius += np.float32(0.5)
    radius *= U32_SCALE
    np.log(radius, out=radius)
    radius *= np.float32(-2.0)
    np.sqrt(radius, out=radius)
    angle *= U32_ANGLE
    out = np.empty((b, 2 * half), dtype=np.float32)
    np.cos(angle, out=out[:, :half])
    np.sin(angle, out=out[:, half:])
    out.reshape(b, 2, half)[...] *= radius[:, None, :]
    if 2 * half != m:
        out = out[:, :m]
    return out.reshape(b, *shape)


def raw_words(rngs: Generators, count: int) -> NDArray[np.uint64]:
    """``count`` raw 64-bit words of each generator's bit generator: ``(B, count)`` uint64
    (the input of ``standard_normal_f32``, which uses ``ceil(m / 2)`` words for ``m`` draws)."""
    if len(rngs) == 1:
        return rngs[0].bit_generator.random_raw(count).reshape(1, count)
    raw = np.empty((len(rngs), count), dtype=np.uint64)
    for i, rng in enumerate(rngs):
        raw[i] = rng.bit_generator.random_raw(count)
    return raw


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


@contextlib.contextmanager
def torch_rng_restored(cuda: bool = False) -> Iterator[None]:
    """Run the block (a training that calls ``torch.manual_seed``) on a fork of torch's global
    generators: on the way out the caller's CPU generator state is restored, and every CUDA
    device's as well where ``cuda`` (the block runs on CUDA) or CUDA is initialised already.
    The block draws exactly what it would draw without the fork. Needs torch."""
    import torch

    use_cuda = (cuda or torch.cuda.is_initialized()) and torch.cuda.is_available()
    devices = list(range(torch.cuda.device_count())) if use_cuda else []
    with torch.random.fork_rng(devices=devices):
        yield
