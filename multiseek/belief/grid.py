"""Binning of beliefs on the ``bins x bins`` grid over the area: entropy and the belief image.

Positions ``(..., N, 2)`` are ``[n, e]`` metres in ``[0, area]``; bin ``(i, k)`` covers north
``[i, i + 1) * area / bins`` and east ``[k, k + 1) * area / bins``. Entropy in nats.
"""

from __future__ import annotations

import functools
import math
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.config import check_number_array


def bin_index(positions: Floats, area: float, bins: int) -> NDArray[np.int64]:
    """Flat bin ``i * bins + k`` of each position: ``(..., N)``."""
    scale = positions.dtype.type(bins / area) if positions.dtype.kind == "f" else bins / area
    cells = np.multiply(positions[..., :2], scale).astype(np.int64)  # (..., N, 2), truncated
    np.minimum(cells, bins - 1, out=cells)
    np.maximum(cells, 0, out=cells)
    flat = cells[..., 0] * bins
    flat += cells[..., 1]
    return flat


def _row_bins(positions: Floats, area: float, bins: int) -> tuple[NDArray[np.int64], int]:
    """Flat bins offset by ``row * bins^2`` (one histogram per leading row), and the row count."""
    flat = bin_index(positions, area, bins)
    n = flat.shape[-1]
    rows = flat.size // n if n else 0
    flat = flat.reshape(rows, n)
    if rows > 1:
        flat += np.arange(0, rows * bins * bins, bins * bins, dtype=np.int64)[:, None]
    return flat.ravel(), rows


def bin_mass(
    positions: Floats, weights: Floats | None, area: float, bins: int
) -> NDArray[np.float64]:
    """Probability mass per bin ``(..., bins * bins)``; ``weights (..., N)`` or uniform if None."""
    if weights is None:
        return cast("NDArray[np.float64]", bin_counts(positions, area, bins) / positions.shape[-2])
    idx, rows = _row_bins(positions, area, bins)
    w = np.asarray(weights, np.float64).ravel()
    mass = np.asarray(np.bincount(idx, weights=w, minlength=rows * bins * bins), np.float64)
    return mass.reshape(*positions.shape[:-2], bins * bins)


def bin_counts(positions: Floats, area: float, bins: int) -> NDArray[np.int64]:
    """Number of positions ``(..., N, 2)`` per bin: ``(..., bins * bins)``."""
    idx, rows = _row_bins(positions, area, bins)
    counts = np.bincount(idx, minlength=rows * bins * bins)
    return counts.reshape(*positions.shape[:-2], bins * bins)


@functools.lru_cache(maxsize=8)
def count_log_count(n: int) -> NDArray[np.float64]:
    """The table ``c log c`` for counts ``c = 0 .. n`` (0 for 0), read-only."""
    c = np.arange(n + 1, dtype=np.float64)
    out = np.zeros(n + 1)
    out[1:] = c[1:] * np.log(c[1:])
    out.flags.writeable = False
    return out


def sequential_sum(a: Floats, keepdims: bool = False) -> NDArray[np.float64]:
    """Float64 sums over the last axis of ``a (..., N)``, left to right (``((a0 + a1) + a2) +
    ...``, float32 terms cast first): the last of ``np.add.accumulate``'s running sums, whose
    order its definition fixes, unlike ``add.reduce``'s pairwise blocks. The compiled kernels
    (``belief.kernels``) sum in the same order. ``(...)``, or ``(..., 1)`` with ``keepdims``."""
    if a.shape[-1] == 0:
        return np.zeros(a.shape[:-1] + ((1,) if keepdims else ()))
    running = np.add.accumulate(a, axis=-1, dtype=np.float64)
    return (running[..., -1:] if keepdims else running[..., -1]).copy()


def check_binning(
    positions: object, weights: object, area: object, bins: object
) -> tuple[Floats, Floats | None]:
    """``positions`` and ``weights`` as arrays, or a ValueError naming the argument and the
    value: positions ``(..., N, 2+)`` finite numbers (metres), weights None or ``(..., N)``
    finite non-negative numbers, ``area`` a positive finite number (metres), ``bins`` a
    positive integer (not a bool)."""
    if isinstance(bins, (bool, np.bool_)) or not isinstance(bins, (int, np.integer)) or bins < 1:
        raise ValueError(f"bins must be a positive integer, got {bins!r}")
    if (
        isinstance(area, (bool, np.bool_))
        or not isinstance(area, (int, float, np.integer, np.floating))
        or not math.isfinite(area)
        or area <= 0
    ):
        raise ValueError(f"area must be a positive finite number of metres, got {area!r}")
    pos = check_number_array("positions", positions)
    if pos.ndim < 2 or pos.shape[-1] < 2:
        raise ValueError(f"positions must have shape (..., N, 2), got shape {pos.shape}")
    if not np.isfinite(pos[..., :2]).all():
        raise ValueError(f"positions must be finite, got {positions!r}")
    if weights is None:
        return pos, None
    w = check_number_array("weights", weights)
    if w.shape != pos.shape[:-1]:
        raise ValueError(
            f"weights must have shape {pos.shape[:-1]} (one per position), got shape {w.shape}"
        )
    if not np.isfinite(w).all() or (w < 0).any():
        raise ValueError(f"weights must be finite and non-negative, got {weights!r}")
    return pos, w


def entropy(positions: Any, weights: Any, area: float, bins: int) -> NDArray[np.float64]:
    """Entropy ``-sum p log p`` (nats) of the binned belief, per leading row: ``(...)``.

    With equal weights (``weights=None``) it is ``log N - sum c log c / N`` from the integer
    counts ``c``, read from a table. Bad arguments are a ValueError naming them
    (``check_binning``).
    """
    positions, weights = check_binning(positions, weights, area, bins)
    return entropy_unchecked(positions, weights, area, int(bins))


def entropy_unchecked(
    positions: Floats, weights: Floats | None, area: float, bins: int
) -> NDArray[np.float64]:
    """``entropy`` without the checks, for the beliefs' own particles (the hot path)."""
    if weights is None:
        counts = bin_counts(positions, area, bins)
        rows = counts.reshape(-1, bins * bins)
        return entropy_of_counts(rows, positions.shape[-2]).reshape(counts.shape[:-1])
    return entropy_of_mass(bin_mass(positions, weights, area, bins))


def entropy_of_counts(counts: NDArray[np.int64], n: int) -> NDArray[np.float64]:
    """Entropy (nats) of ``n`` equal-weight particles from their bin counts ``(rows, bins^2)``:
    ``log n - sum c log c / n`` per row, ``c log c`` read from a table and summed in cell
    order (``sequential_sum``)."""
    clogc = sequential_sum(np.take(count_log_count(n), counts))
    clogc *= -1.0 / n
    clogc += math.log(n)
    return clogc


def belief_image(
    positions: Floats, weights: Floats | None, area: float, bins: int
) -> NDArray[np.float32]:
    """The belief as an image ``(..., bins, bins)`` (rows north, columns east), float32 in
    ``[0, 1]``: mass per bin divided by the largest bin's mass."""
    mass = bin_mass(positions, weights, area, bins)
    peak = mass.max(axis=-1, keepdims=True)
    image = (mass / np.where(peak > 0, peak, 1.0)).astype(np.float32)
    return image.reshape(*mass.shape[:-1], bins, bins)


def gaussian_bin_mass(mean: Floats, cov: Floats, area: float, bins: int) -> NDArray[np.float64]:
    """Mass per bin ``(..., bins * bins)`` of a 2-D Gaussian ``mean (..., 2)``, ``cov (..., 2, 2)``
    restricted to the area (renormalised), from its density at the bin centres."""
    centres = (np.arange(bins) + 0.5) * (area / bins)
    gn, ge = np.meshgrid(centres, centres, indexing="ij")
    grid = np.stack([gn.ravel(), ge.ravel()], axis=-1)  # (bins^2, 2)
    cov = np.asarray(cov, dtype=np.float64) + 1e-9 * np.eye(2)
    inv = np.linalg.inv(cov)
    d = grid - np.asarray(mean, dtype=np.float64)[..., None, :]
    maha = np.einsum("...ki,...ij,...kj->...k", d, inv, d)
    logp = -0.5 * maha
    logp -= logp.max(axis=-1, keepdims=True)
    p = np.exp(logp)
    return cast("NDArray[np.float64]", p / p.sum(axis=-1, keepdims=True))


def entropy_of_mass(mass: Floats) -> NDArray[np.float64]:
    """``-sum p log p`` over the last axis (nats)."""
    m = np.asarray(mass, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(m > 0, m * np.log(np.where(m > 0, m, 1.0)), 0.0)
    return cast("NDArray[np.float64]", -terms.sum(axis=-1))


def mass_within(
    state: Floats, weights: Floats | None, points: Floats, radius: float
) -> NDArray[np.float64]:
    """Belief mass within ``radius`` (metres, strictly inside) of each point ``(B, S, 2+)`` of
    the particles ``state (4+, B, T, N)`` (component-major ``[n, e, ...]``), weighted by
    ``weights (B, T, N)`` (equal weights when None): ``(B, S, T)``. Distances are computed in
    ``state``'s dtype (the collision penalty ``C_ij`` when the points are the seekers)."""
    dtype = state.dtype.type
    pts = points[..., :2].astype(dtype)[:, :, None, None, :]  # (B, S, 1, 1, 2)
    dn = state[0][:, None] - pts[..., 0]
    np.square(dn, out=dn)
    de = state[1][:, None] - pts[..., 1]
    np.square(de, out=de)
    dn += de
    inside = np.less(dn, dtype(radius * radius))
    if weights is None:
        count = np.count_nonzero(inside, axis=-1)
        return cast("NDArray[np.float64]", np.true_divide(count, state.shape[-1]))
    return cast(
        "NDArray[np.float64]", np.einsum("btn,bstn->bst", weights, inside.astype(np.float64))
    )
