"""Resamplers for batches of particle weights, driven by the caller's generator(s).

Each resampler maps weights ``(..., N)`` (non-negative, every row with a positive total) to
indices ``(..., N)`` into the last axis; ``stratified`` ... ``residual`` check their input
(``check_resampling``, a ValueError naming ``weights`` or ``rng``), ``RESAMPLERS`` holds the
unchecked forms the particle filter calls with its normalised weights. ``rng`` is one
``numpy.random.Generator`` (any leading shape), or a sequence of ``B`` generators, one per
leading row, so that a batch draws what single environments draw.
The ``*_from_uniforms`` forms take the uniforms themselves; they give filterpy's
``monte_carlo.resampling`` indices for the same uniforms (filterpy reads the global RNG and
loops in Python; these are vectorised and O(N) for stratified and systematic).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import cast

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.config import check_number_array
from multiseek.rng import Generators, check_generators, uniform

Indices = NDArray[np.int64]
RNG = np.random.Generator | Generators


def _draw(rng: RNG, lead: tuple[int, ...], count: int) -> NDArray[np.float64]:
    if isinstance(rng, np.random.Generator):
        return rng.random((*lead, count))
    if len(lead) == 0 or len(rng) != lead[0]:
        raise ValueError(f"need one generator per leading row, got {len(rng)} for {lead}")
    return uniform(rng, (*lead[1:], count))


def cumulative(weights: Floats) -> NDArray[np.float64]:
    """Normalised cumulative weights ``(..., N)`` (float64, last entry exactly 1)."""
    return _cumulative(weights)


def _cumulative(weights: Floats) -> NDArray[np.float64]:
    cum = np.add.accumulate(np.asarray(weights, dtype=np.float64), axis=-1)  # == np.cumsum
    cum /= cum[..., -1:]
    cum[..., -1] = 1.0
    return cum


@functools.lru_cache(maxsize=8)
def _arange(n: int) -> NDArray[np.int64]:
    out = np.arange(n, dtype=np.int64)
    out.flags.writeable = False
    return out


def indices_from_below(below: NDArray[np.int64]) -> Indices:
    """Indices ``(..., N)`` from the cumulative counts ``below (..., N)`` (``below[..., i]``
    positions fall under particle ``i``'s cumulative weight, ``below[..., -1] == N``): position
    ``k`` takes the first ``i`` with ``below_i > k``, i.e. ``#{i: below_i <= k}``. The same
    indices as repeating each particle by its count, in O(N) by one ``bincount`` and a cumsum."""
    shape = below.shape
    n = shape[-1]
    rows = below.size // n
    if rows == 1:  # one row: repeating each particle by its count is cheaper
        flat = below.reshape(n)
        counts = flat.copy()
        counts[1:] -= flat[:-1]
        return np.repeat(_arange(n), counts).reshape(shape)
    offsets = np.arange(0, rows * (n + 1), n + 1, dtype=np.int64)[:, None]
    marks = np.bincount((below.reshape(rows, n) + offsets).ravel(), minlength=rows * (n + 1))
    idx = np.add.accumulate(marks.reshape(rows, n + 1)[:, :n], axis=1)
    return idx.reshape(shape)


def stratified_below(cum: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.int64]:
    """Cumulative counts ``(..., N)`` of stratified positions ``(k + u_k) / N`` strictly below
    the cumulative weights ``cum (..., N)`` (normalised, last entry 1); ``u (..., N)``."""
    n = cum.shape[-1]
    scaled = cum * n
    k = scaled.astype(np.int64)  # floor: cum >= 0
    np.minimum(k, n - 1, out=k)
    frac = np.subtract(scaled, k, out=scaled)
    # positions strictly below c: all strata under floor(N c), plus stratum k if its point is
    if k.size == n:
        hit = np.take(u, k) < frac
        below = k
    else:
        rows = np.arange(0, k.size, n, dtype=np.int64).reshape(*k.shape[:-1], 1)
        below = np.add(k, rows)
        hit = np.take(u, below) < frac  # u contiguous: flat index k + row * N
    np.add(k, hit, out=below)
    below[..., -1] = n
    return cast("NDArray[np.int64]", below)


def systematic_below(cum: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.int64]:
    """Cumulative counts ``(..., N)`` of systematic positions ``(k + u) / N`` strictly below
    ``cum (..., N)``; one offset ``u (..., 1)`` per row."""
    n = cum.shape[-1]
    below = np.ceil(cum * n - u).astype(np.int64)
    np.minimum(below, n, out=below)
    np.maximum(below, 0, out=below)
    below[..., -1] = n
    return cast("NDArray[np.int64]", below)


def stratified_from_uniforms(weights: Floats, u: NDArray[np.float64]) -> Indices:
    """Stratified: one position ``(k + u_k) / N`` in each of ``N`` strata; ``u (..., N)``."""
    u = np.ascontiguousarray(u, dtype=np.float64)
    return indices_from_below(stratified_below(_cumulative(weights), u))


def systematic_from_uniforms(weights: Floats, u: NDArray[np.float64]) -> Indices:
    """Systematic: positions ``(k + u) / N`` with one offset ``u (..., 1)`` per row."""
    return indices_from_below(systematic_below(_cumulative(weights), u))


def _search_rows(cum: NDArray[np.float64], positions: NDArray[np.float64], side: str) -> Indices:
    """Row-wise ``searchsorted`` of ``positions (..., K)`` into ``cum (..., N)``."""
    n = cum.shape[-1]
    lead = cum.shape[:-1]
    c = cum.reshape(-1, n)
    p = positions.reshape(c.shape[0], -1)
    offsets = np.arange(c.shape[0], dtype=np.float64)[:, None] * 2.0
    idx = np.searchsorted((c + offsets).ravel(), (p + offsets).ravel(), side=side)  # type: ignore[call-overload]
    idx = idx.reshape(p.shape) - np.arange(c.shape[0])[:, None] * n
    return cast("Indices", np.clip(idx, 0, n - 1).reshape(*lead, -1))


def multinomial_from_uniforms(weights: Floats, u: NDArray[np.float64]) -> Indices:
    """Multinomial: ``N`` independent draws from the weights; ``u (..., N)``."""
    return _search_rows(_cumulative(weights), u, side="left")


#: the tolerance of residual resampling's floor of ``N w_i`` (see ``residual_from_uniforms``)
RESIDUAL_TOLERANCE = 1e-9


def residual_from_uniforms(weights: Floats, u: NDArray[np.float64]) -> Indices:
    """Residual: ``floor(N w_i)`` copies of each particle, the remaining ``R`` slots drawn
    multinomially from the residual weights with the first ``R`` uniforms of ``u (..., N)``.

    ``N w_i`` is floored with a tolerance of ``RESIDUAL_TOLERANCE``: equal weights ``1 / N``
    give ``N w_i`` a rounding error under 1 (``49 * (1 / 49) = 0.9999999999999999``), which a
    plain floor would turn into no copy at all, and the step into a multinomial one. The
    copies still sum to at most ``N`` for ``N < 1 / RESIDUAL_TOLERANCE``."""
    w = np.asarray(weights, dtype=np.float64)
    n = w.shape[-1]
    expected = n * w
    copies = np.floor(expected + RESIDUAL_TOLERANCE).astype(np.int64)
    fixed = _repeat_counts_padded(copies)  # (..., N), -1 where the slot is free
    residual = np.maximum(expected - copies, 0.0)
    total = residual.sum(axis=-1, keepdims=True)
    residual = np.where(total > 0, residual / np.where(total > 0, total, 1.0), 1.0 / n)
    drawn = _search_rows(_cumulative(residual), u, side="left")
    free = fixed < 0
    # slot k + r of a row takes the r-th residual draw
    first_free = (~free).sum(axis=-1, keepdims=True)
    slot = np.arange(n) - first_free
    draws = np.take_along_axis(drawn, np.clip(slot, 0, n - 1), axis=-1)
    return np.where(free, draws, fixed)


def _repeat_counts_padded(counts: NDArray[np.int64]) -> Indices:
    """Like ``_repeat_counts`` for rows whose counts sum to at most N; free slots are -1."""
    shape = counts.shape
    n = shape[-1]
    flat = counts.reshape(-1, n)
    out = np.full(flat.shape, -1, dtype=np.int64)
    filled = flat.sum(axis=1)
    source = np.repeat(np.tile(np.arange(n, dtype=np.int64), flat.shape[0]), flat.ravel())
    rows = np.repeat(np.arange(flat.shape[0]), filled)
    cols = np.arange(source.size) - np.repeat(np.cumsum(filled) - filled, filled)
    out[rows, cols] = source
    return out.reshape(shape)


def check_resampling(weights: object, rng: object) -> NDArray[np.float64]:
    """``weights`` as float64 ``(..., N)``, or a ValueError naming ``weights`` or ``rng`` and
    the value: weights are finite non-negative numbers, ``N >= 1``, every row with a positive
    total (they need not sum to 1); ``rng`` is one ``numpy.random.Generator`` or a sequence
    of one per leading row."""
    arr = check_number_array("weights", weights, " (..., N)")
    if arr.ndim == 0 or arr.shape[-1] == 0:
        raise ValueError(f"weights must have shape (..., N) with N >= 1, got shape {arr.shape}")
    w = arr.astype(np.float64, copy=False)
    if not np.isfinite(w).all():
        raise ValueError(f"weights must be finite, got {weights!r}")
    if (w < 0).any():
        raise ValueError(f"weights must be non-negative, got {weights!r}")
    if not (w.sum(axis=-1) > 0).all():
        raise ValueError(f"weights must have a positive total in every row, got {weights!r}")
    if not isinstance(rng, np.random.Generator):
        lead = w.shape[:-1]
        if not lead:
            raise ValueError(
                f"rng must be one numpy.random.Generator for weights of shape {w.shape}, "
                f"got {rng!r}"
            )
        check_generators(rng, lead[0], "rng")  # one per leading row of weights
    return w


def _normalised(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """``w`` with every row that does not sum to 1 (to 1e-9) divided by its total."""
    total = w.sum(axis=-1, keepdims=True)
    if np.all(np.abs(total - 1.0) <= 1e-9):
        return w
    return cast("NDArray[np.float64]", w / total)


# The resamplers of ``RESAMPLERS`` (the particle filter's, unchecked) and their checked forms.
def _stratified(weights: Floats, rng: RNG) -> Indices:
    return stratified_from_uniforms(weights, _draw(rng, weights.shape[:-1], weights.shape[-1]))


def _systematic(weights: Floats, rng: RNG) -> Indices:
    return systematic_from_uniforms(weights, _draw(rng, weights.shape[:-1], 1))


def _multinomial(weights: Floats, rng: RNG) -> Indices:
    return multinomial_from_uniforms(weights, _draw(rng, weights.shape[:-1], weights.shape[-1]))


def _residual(weights: Floats, rng: RNG) -> Indices:
    return residual_from_uniforms(weights, _draw(rng, weights.shape[:-1], weights.shape[-1]))


def stratified(weights: NDArray[np.integer | np.floating], rng: RNG) -> Indices:
    """Stratified resampling (the paper's): low variance, one draw per stratum. Weights
    ``(..., N)`` need not be normalised; bad weights or ``rng`` are a ValueError
    (``check_resampling``)."""
    return _stratified(check_resampling(weights, rng), rng)


def systematic(weights: NDArray[np.integer | np.floating], rng: RNG) -> Indices:
    """Systematic resampling: one offset per row (checked as ``stratified``)."""
    return _systematic(check_resampling(weights, rng), rng)


def multinomial(weights: NDArray[np.integer | np.floating], rng: RNG) -> Indices:
    """Multinomial resampling: independent draws (the highest variance; checked as
    ``stratified``)."""
    return _multinomial(check_resampling(weights, rng), rng)


def residual(weights: NDArray[np.integer | np.floating], rng: RNG) -> Indices:
    """Residual resampling: deterministic copies, then multinomial on the remainder (checked as
    ``stratified``; rows not summing to 1 are normalised first, as the others normalise)."""
    return _residual(_normalised(check_resampling(weights, rng)), rng)


#: the O(N) resamplers as cumulative counts: ``(below(cum, u), uniforms per row or None for N)``
CUMULATIVE_COUNTS: dict[
    str, tuple[Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.int64]], int | None]
] = {
    "stratified": (stratified_below, None),
    "systematic": (systematic_below, 1),
}

#: the resamplers by name, unchecked (the particle filter's hot path: its weights are
#: normalised and finite); ``stratified`` ... ``residual`` are their checked forms
RESAMPLERS: dict[str, Callable[[Floats, RNG], Indices]] = {
    "stratified": _stratified,
    "systematic": _systematic,
    "multinomial": _multinomial,
    "residual": _residual,
}


def effective_sample_size(weights: Floats) -> NDArray[np.float64]:
    """``1 / sum w^2`` per row, for normalised weights ``(..., N)``."""
    w = np.asarray(weights, dtype=np.float64)
    return cast("NDArray[np.float64]", 1.0 / np.sum(w * w, axis=-1))
