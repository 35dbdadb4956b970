"""Compiled (numba) kernels of the particle filter's step, bit-identical to its numpy passes.

``belief.particle.ParticleBelief`` runs its predict arithmetic, its O(N) resampling (the
cumulative weights, the stratified or systematic counts, the indices and the gather) and the
integer parts of its summaries (the entropy grid's bin counts, the count of particles near each
seeker) through these kernels when numba is installed (``pip install "multiseek[fast]"``). The
numpy passes stay the reference: every kernel performs the same IEEE operations in the same
order (no fast-math, no fused multiply-add), so the particles, indices and counts are equal bit
for bit (``tests/test_kernels.py``), and an episode is the same with and without numba. The
vectorised transcendental passes (the Box-Muller normals, the sensor's ``arctan2``, ``exp``)
and the floating-point sums (the weights' total, the entropy table sum, the mean) stay in
numpy: numpy's SIMD ``log``/``sin``/``arctan2`` are faster here than numba's scalar libm calls,
and their pairwise sums set the bits.

Layout: particles component-major ``(4, B, T, N)`` float32 ``[n, e, vn, ve]`` (metres, m/s);
each kernel works on the environments ``lo:hi`` of the whole arrays and releases the GIL, so
the chunks of a batch run on ``particle``'s thread pool. ``MULTISEEK_KERNELS=0`` (or
``set_enabled(False)``) turns them off.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

_enabled = os.environ.get("MULTISEEK_KERNELS", "1") != "0"
_compiled: dict[str, Any] | None = None
_import_error: str | None = None


def available() -> bool:
    """True when numba imports (the kernels can be compiled)."""
    return _load() is not None


def enabled() -> bool:
    """True when the particle filter uses the kernels (numba installed and not turned off)."""
    return _enabled and available()


def set_enabled(flag: bool) -> None:
    """Use the kernels (when numba is installed) or the numpy passes; results are the same."""
    global _enabled
    _enabled = bool(flag)


def describe() -> str:
    """``"numba X.Y"`` when the kernels run, otherwise why not."""
    if _load() is None:
        return f"off (numba not importable: {_import_error})"
    if not _enabled:
        return "off (MULTISEEK_KERNELS=0 or set_enabled(False))"
    import numba

    return f"numba {numba.__version__}"


def get() -> dict[str, Any]:
    """The compiled kernels by name (``predict``, ``resample``); numba must be available."""
    kernels = _load()
    if kernels is None:
        raise RuntimeError(f"numba kernels unavailable: {_import_error}")
    return kernels


def _load() -> dict[str, Any] | None:
    global _compiled, _import_error
    if _compiled is not None or _import_error is not None:
        return _compiled
    try:
        import numba
    except Exception as exc:  # ImportError, or a numba that fails to load its LLVM
        _import_error = f"{type(exc).__name__}: {exc}"
        return None
    jit = numba.njit(nogil=True, cache=True, fastmath=False, error_model="numpy")
    _compiled = {"predict": jit(_predict), "resample": jit(_resample)}
    return _compiled


# ----------------------------------------------------------------------------- kernels
# Plain Python over arrays, compiled by numba in nopython mode (callable uncompiled too, which
# the tests use on tiny inputs to check the compiled ones). Every float32 operation below is the
# float32 operation of the numpy pass it replaces, in the same order.


def _predict(
    state: NDArray[np.float32],
    noise: NDArray[np.float32],
    lo: int,
    hi: int,
    dt: np.float32,
    position_noise: np.float32,
    velocity_sigma: NDArray[np.float32],
    vmax: np.float32,
    area: np.float32,
) -> None:
    """``ParticleBelief._predict_chunk`` for environments ``lo:hi``: ``pos += vel dt`` then
    ``+= noise position_noise``, ``vel += noise sigma`` clipped to ``[-vmax, vmax]``, positions
    reflected at the walls ``[0, area]`` (velocity flipped). ``noise (hi - lo, 4, T, N)``."""
    twice = np.float32(2.0) * area
    zero = np.float32(0.0)
    for b in range(lo, hi):
        for j in range(state.shape[2]):
            for a in range(2):
                for i in range(state.shape[3]):
                    p = state[a, b, j, i]
                    v = state[a + 2, b, j, i]
                    p = p + v * dt
                    p = p + noise[b - lo, a, j, i] * position_noise
                    v = v + noise[b - lo, a + 2, j, i] * velocity_sigma[i]
                    if v > vmax:
                        v = vmax
                    if v < -vmax:
                        v = -vmax
                    if p < zero:
                        p = -p
                        v = -v
                    elif p > area:
                        p = twice - p
                        v = -v
                    if p > area:
                        p = area
                    if p < zero:
                        p = zero
                    state[a, b, j, i] = p
                    state[a + 2, b, j, i] = v


def _resample(
    state: NDArray[np.float32],
    spare: NDArray[np.float32],
    weights: NDArray[np.float64],
    uniforms: NDArray[np.float64],
    lo: int,
    hi: int,
    stratified: bool,
    seekers: NDArray[np.float32],
    radius_sq: np.float32,
    bins: int,
    bin_scale: np.float32,
    counts: NDArray[np.int64],
    near: NDArray[np.int64],
) -> None:
    """Resample environments ``lo:hi`` of ``state`` into ``spare`` by the normalised
    ``weights (B, T, N)`` (stratified: ``uniforms (hi - lo, T, N)``, one per stratum;
    systematic: ``(hi - lo, T, 1)``), then count the resampled particles per entropy bin
    (``counts ((hi - lo) * T, bins * bins)``, zeroed here; bin ``i * bins + k`` from
    ``int(pos * bin_scale)`` clipped to ``[0, bins - 1]``) and within ``sqrt(radius_sq)`` of each
    seeker (``near (hi - lo, S, T)``; ``seekers (B, S, 2)`` float32 positions).

    The same numbers as ``resampling.cumulative`` (a running float64 sum, divided by its last
    entry), ``stratified_below``/``systematic_below``, ``indices_from_below`` and ``np.take``."""
    n = state.shape[3]
    t_count = state.shape[2]
    cum = np.empty(n, dtype=np.float64)
    marks = np.empty(n + 1, dtype=np.int64)
    nf = np.float64(n)
    for b in range(lo, hi):
        for j in range(t_count):
            total = 0.0
            for i in range(n):
                total += weights[b, j, i]
                cum[i] = total
            last = cum[n - 1]
            for i in range(n):
                cum[i] /= last
            cum[n - 1] = 1.0
            marks[:] = 0
            for i in range(n - 1):
                scaled = cum[i] * nf
                if stratified:
                    k = int(scaled)
                    if k > n - 1:
                        k = n - 1
                    below = k + (1 if uniforms[b - lo, j, k] < scaled - float(k) else 0)
                else:
                    below = int(np.ceil(scaled - uniforms[b - lo, j, 0]))
                    if below > n:
                        below = n
                    if below < 0:
                        below = 0
                marks[below] += 1
            marks[n] += 1  # below[-1] == N
            row = (b - lo) * t_count + j
            counts[row, :] = 0
            taken = 0
            for k in range(n):
                taken += marks[k]  # position k takes particle #{i: below_i <= k}
                for c in range(4):
                    spare[c, b, j, k] = state[c, b, j, taken]
                cn = int(spare[0, b, j, k] * bin_scale)
                ce = int(spare[1, b, j, k] * bin_scale)
                cn = min(max(cn, 0), bins - 1)
                ce = min(max(ce, 0), bins - 1)
                counts[row, cn * bins + ce] += 1
            for s in range(seekers.shape[1]):
                sn = seekers[b, s, 0]
                se = seekers[b, s, 1]
                inside = 0
                for k in range(n):
                    dn = spare[0, b, j, k] - sn
                    de = spare[1, b, j, k] - se
                    if dn * dn + de * de < radius_sq:
                        inside += 1
                near[b - lo, s, j] = inside
