"""Compiled (numba) kernels of the particle filter's step, bit-identical to its numpy passes.

``belief.particle.ParticleBelief`` runs its step through these kernels when numba is installed
(``pip install "multiseek[fast]"``): the draws (each environment's bit generator called
through its own C function, so the words and doubles are numpy's ``random_raw`` and
``Generator.random``), the Box-Muller inputs, predict (noise, clip, wall reflection) with the
bearing likelihood's offsets (the predict kernel implements
``world.motion.TargetMotionModel.predict`` in one loop, with the model's float32 parameters
``TargetMotionModel.kernel_constants`` and ``velocity_noise_per_slot`` passed in by
``ParticleBelief``, never read from a config here; ``tests/test_kernels.py`` tests it against
``TargetMotionModel.predict`` bit for bit), the bearing residuals with the row maxima and the
impossible-reading gate, the relative weights, and one resampling kernel for the
normalisation, the cumulative weights, the stratified or systematic counts, the indices, the
gather, the entropy grid, the mean and the collision mass. numpy's float32 transcendental
functions set the bits of the noise (``log``, ``cos``, ``sin``), the weights (``exp``) and the
bearings (``arctan2``); the kernels run them as numpy's own algorithms, vectorised, only where
a probe finds them equal to numpy's on this machine, and numpy's ufuncs elsewhere:
``arctan2_f32`` is fdlibm's ``atan2f``, which numpy calls per element on x86 without AVX-512
(``arctan2_matches_numpy``); ``box_muller_transcendentals`` and ``relative_weights`` run ports of
numpy's AVX2 loops of ``log``, ``exp``, ``sin`` and ``cos`` (``transcendentals_match_numpy``;
every float32 of their ranges is checked by ``benchmarks/transcendentals_exhaustive.py``),
2-3 times faster than numpy's calls on the filter's arrays of 2,000 to 4,000 values. Where
both probes hold, ``bearing_step`` runs the whole bearing step by these kernels one
environment after the other, so that an environment's arrays (about 180 KB at 2,000
particles) stay in the cache from the draws to the summaries, rather than each kernel
streaming through the whole chunk's.

The numpy passes stay the reference: every kernel performs the IEEE operations of the pass it
replaces, in the same order and precision (no fast-math; a fused multiply-add only in the
ports, exactly where numpy's loops fuse), so an episode is the same with and without numba,
bit for bit (``tests/test_kernels.py``).
``MULTISEEK_KERNELS=0`` or ``set_enabled(False)`` runs the numpy passes. Both sides use only
orders that are defined publicly, never numpy's internals: every float64 sum (the weights'
total, the cumulative weights, the mean, the entropy's ``sum c log c``) is sequential, left to
right, in the reference by ``np.add.accumulate`` (whose running sums are defined one term at a
time; the sum is the last) and here by the same loop. The draws go through numpy's documented
C interface of each bit generator (``BitGenerator.ctypes``: ``next_uint64``, ``next_double``
and ``state_address``), checked once per generator type against ``random_raw`` and
``Generator.random`` (``bit_generator_calls``).

Layout: particles component-major ``(4, B, T, N)`` float32 ``[n, e, vn, ve]`` (metres, m/s);
each kernel works on the environments ``lo:hi`` of the whole arrays and releases the GIL, so
the chunks of a batch run on ``particle``'s thread pool.
"""

from __future__ import annotations

import ctypes
import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multiseek.rng import U32_ANGLE, U32_SCALE
from multiseek.world import kernels as world_kernels
from multiseek.world.sensors import bearing_of

_enabled = os.environ.get("MULTISEEK_KERNELS", "1") != "0"


def available() -> bool:
    """True when numba imports (the kernels can be compiled)."""
    return _KERNELS.load() is not None


def enabled() -> bool:
    """True when the particle filter uses the kernels (numba installed and not turned off)."""
    return _enabled and (_KERNELS.kernels is not None or available())


def set_enabled(flag: bool) -> None:
    """Use the kernels (when numba is installed) or the numpy passes, the filter's and the
    world's (``world.kernels``); results are the same."""
    global _enabled
    _enabled = bool(flag)
    world_kernels.set_enabled(flag)


def describe() -> str:
    """``"numba X.Y (arctan2: compiled|numpy, log/exp/sin/cos: compiled|numpy, world step:
    compiled|compiled, atan2 by numpy|numpy)"`` when the kernels run (whose float32
    arctangent and transcendentals the filter takes: ``arctan2_matches_numpy``,
    ``transcendentals_match_numpy``), otherwise why not."""
    if _KERNELS.load() is None:
        return f"off (numba not importable: {_KERNELS.error})"
    if not _enabled:
        return "off (MULTISEEK_KERNELS=0 or set_enabled(False))"
    import numba

    arctan2 = "compiled" if arctan2_matches_numpy() else "numpy"
    ported = "compiled" if transcendentals_match_numpy() else "numpy"
    world = "compiled" if world_kernels.enabled() else "numpy"
    if world_kernels.enabled() and not world_kernels.atan2_matches_numpy():
        world = "compiled, atan2 by numpy"
    return (
        f"numba {numba.__version__} (arctan2: {arctan2}, log/exp/sin/cos: {ported}, "
        f"world step: {world})"
    )


def get() -> dict[str, Any]:
    """The compiled kernels by name; numba must be available."""
    return _KERNELS.get()


_arctan2_same: bool | None = None


def arctan2_matches_numpy() -> bool:
    """True when the compiled ``arctan2_f32`` gives numpy's float32 ``arctan2`` bit for bit on
    this machine (numba installed, numpy's loop fdlibm's, as on x86 without AVX-512), probed
    once: 2^16 random pairs over six decades and every float within 64 ulps of each bound of
    the argument reduction, in all four quadrants. Where numpy runs a SIMD loop of its own
    (AVX-512) the probe differs and the filter keeps numpy's ``arctan2``."""
    global _arctan2_same
    if _arctan2_same is None:
        _arctan2_same = False
        if (compiled := _KERNELS.load()) is not None:
            rng = np.random.default_rng(0)
            magnitude = rng.standard_normal((2, 1 << 16)) * 10.0 ** rng.uniform(-3, 3, (2, 1 << 16))
            y, x = magnitude.astype(np.float32)
            near = np.concatenate(
                [
                    (np.float32(b).view(np.int32) + np.arange(-64, 65, dtype=np.int32)).view(
                        np.float32
                    )
                    for b in _ATAN_BOUNDS
                ]
            )
            y = np.concatenate([y, 2 * near, -2 * near, 2 * near, -2 * near])
            x = np.concatenate([x, *[np.full(near.size, v, np.float32) for v in (2, 2, -2, -2)]])
            out = np.empty_like(y)
            compiled["arctan2_f32"](y, x, out)
            reference = bearing_of(x, y)  # numpy's arctan2(y, x)
            _arctan2_same = bool(np.array_equal(out.view(np.int32), reference.view(np.int32)))
    return _arctan2_same


def arctan2_f32(
    y: NDArray[np.float32], x: NDArray[np.float32], out: NDArray[np.float32]
) -> NDArray[np.float32]:
    """numpy's ``arctan2(y, x, out=out)`` (``world.sensors.bearing_of(x, y, out)``, the bearing
    of the offset ``[x, y]``) for C-contiguous float32 arrays of one shape, by the compiled loop
    where ``arctan2_matches_numpy()`` (the same bits, 2-3x faster than numpy's scalar loop),
    else by numpy. ``out`` may be ``y``, but then the loop cannot vectorise and runs no faster
    than numpy's."""
    if not arctan2_matches_numpy():
        return np.asarray(bearing_of(x, y, out=out))
    if get()["arctan2_f32"](y.reshape(-1), x.reshape(-1), out.reshape(-1)):
        arctan2_outside_domain(y, x, out)  # zeros, infinities or NaN of x, y
    return out


def arctan2_outside_domain(
    y: NDArray[np.float32], x: NDArray[np.float32], out: NDArray[np.float32]
) -> None:
    """After the compiled loop, ``out``'s entries outside its domain (``x`` zero, infinite or
    NaN, or ``y`` not finite) by numpy's ``arctan2``."""
    flat_y, flat_x, flat_out = y.reshape(-1), x.reshape(-1), out.reshape(-1)
    rest = np.flatnonzero(~((np.abs(flat_x) > 0) & np.isfinite(flat_x) & np.isfinite(flat_y)))
    flat_out[rest] = bearing_of(flat_x[rest], flat_y[rest])


#: numpy's bit generators whose ``random_raw`` words are their ``next_uint64`` (not MT19937,
#: whose raw output is 32 bits): their C calls are functions of the type, not of the instance
_NUMPY_BIT_GENERATORS = (np.random.PCG64, np.random.PCG64DXSM, np.random.Philox, np.random.SFC64)
_calls: dict[type, tuple[int, int] | None] = {}


def bit_generator_calls(
    rngs: Sequence[np.random.Generator],
) -> tuple[np.uint64, np.uint64, NDArray[np.uint64]] | None:
    """The addresses ``(next_uint64, next_double, states)`` of the generators' bit generators
    (numpy's C interface, ``BitGenerator.ctypes``) for the ``draw_*`` kernels: the words of
    ``random_raw`` and the doubles of ``Generator.random``. None unless the generators are
    all of one of numpy's bit generator types whose calls give numpy's draws (checked once per
    type on a fresh generator); the caller then draws through numpy. The addresses are valid
    while the generators live."""
    kind: type | None = None
    states = np.empty(len(rngs), dtype=np.uint64)
    for i, rng in enumerate(rngs):
        bit_generator = rng.bit_generator
        if kind is None:
            kind = type(bit_generator)
        elif type(bit_generator) is not kind:
            return None
        states[i] = bit_generator.ctypes.state_address
    if kind is None:
        return None
    if kind not in _calls:
        _calls[kind] = _checked_calls(kind)
    calls = _calls[kind]
    if calls is None:
        return None
    return np.uint64(calls[0]), np.uint64(calls[1]), states


def _checked_calls(kind: type) -> tuple[int, int] | None:
    """``(next_uint64, next_double)`` addresses of bit generator type ``kind``, if drawing
    through them gives what ``random_raw`` and ``Generator.random`` give (else None)."""
    if kind not in _NUMPY_BIT_GENERATORS or (compiled := _KERNELS.load()) is None:
        return None
    probe, reference = np.random.Generator(kind(2024)), np.random.Generator(kind(2024))
    iface = probe.bit_generator.ctypes
    word = ctypes.cast(iface.next_uint64, ctypes.c_void_p).value or 0
    double = ctypes.cast(iface.next_double, ctypes.c_void_p).value or 0
    states = np.array([iface.state_address], dtype=np.uint64)
    words = np.empty((1, 8), dtype=np.uint64)
    doubles = np.empty((1, 8))
    compiled["draw_words"](np.uint64(word), states, words)
    compiled["draw_doubles"](np.uint64(double), states, doubles)
    same = np.array_equal(words[0], reference.bit_generator.random_raw(8)) and np.array_equal(
        doubles[0], reference.random(8)
    )
    return (word, double) if same else None


def _c_call(numba: Any, result: str) -> Any:
    """A numba intrinsic ``f(address, state) -> result`` that calls the C function at
    ``address`` (a bit generator's ``next_uint64``/``next_double``) on the state pointer
    ``state``, both passed as uint64 (a pointer-sized integer, as the C ABI passes them)."""
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    value = getattr(types, result)
    llvm_value = ir.IntType(64) if result == "uint64" else ir.DoubleType()

    def call(typingctx: Any, address: Any, state: Any) -> Any:
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            function = ir.FunctionType(llvm_value, [ir.IntType(64)])
            pointer = builder.inttoptr(args[0], function.as_pointer())
            return builder.call(pointer, [args[1]])

        return value(types.uint64, types.uint64), codegen

    call.__name__ = f"_next_{result}"
    return intrinsic(call)


def _next_word(address: np.uint64, state: np.uint64) -> np.uint64:
    """The bit generator's next 64-bit word (replaced by the compiled intrinsic at load)."""
    raise RuntimeError("compiled kernels only")


def _next_double(address: np.uint64, state: np.uint64) -> float:
    """The bit generator's next double in [0, 1) (replaced by the compiled intrinsic)."""
    raise RuntimeError("compiled kernels only")


def _build(numba: Any, cache: bool) -> dict[str, Any]:
    """Compile (lazily, at first call) every kernel; ``cache``: keep the machine code in
    numba's cache (``__pycache__`` or ``NUMBA_CACHE_DIR``) for the next process."""
    jit = numba.njit(nogil=True, cache=cache, fastmath=False, error_model="numpy")
    g = globals()
    g["_next_word"] = _c_call(numba, "uint64")
    g["_next_double"] = _c_call(numba, "float64")
    g["_fma"], g["_float_bits"], g["_bits_float"] = _float32_intrinsics(numba)
    inline = numba.njit(
        nogil=True, cache=cache, fastmath=False, error_model="numpy", inline="always"
    )
    for name in ("_log_f32", "_exp_f32", "_cos_sin_f32", "_order_key", "_bins_of"):
        g[name] = inline(_PYTHON[name])
    # the kernels call these by their global names: make those names the compiled functions
    for name in (
        "_jitter_covariance",
        "_cholesky_entries",
        "jitter_factor",
        "rao_blackwellised_factor",
        "_moments",
        "_jitter_noise",
        "_step_axis",
        "_standard_normals",
        "_step_filter",
        "_seeker_offsets",
    ):
        g[name] = jit(_PYTHON[name])
    names = (
        "predict",
        "draw_words",
        "draw_doubles",
        "box_muller_inputs",
        "relative_log_weights",
        "bearing_log_weights",
        "resample",
        "arctan2_f32",
        "box_muller_transcendentals",
        "transcendentals",
    )
    compiled = {n: jit(_PYTHON[f"_{n}"]) for n in names}
    for name in _BEARING_STEP_PARTS:  # the fused step calls them by their global names
        g[f"_{name}"] = compiled[name]
    compiled["bearing_step"] = jit(_PYTHON["_bearing_step"])
    return compiled


#: the kernels that ``_bearing_step`` calls
_BEARING_STEP_PARTS = (
    "box_muller_inputs",
    "box_muller_transcendentals",
    "predict",
    "arctan2_f32",
    "bearing_log_weights",
    "relative_log_weights",
    "resample",
)


def _float32_intrinsics(numba: Any) -> tuple[Any, Any, Any]:
    """numba intrinsics ``fma(a, b, c)`` (float32 ``a * b + c`` rounded once, LLVM's
    ``llvm.fma``, one ``vfmadd`` where the loop vectorises), ``float_bits(x)`` (a float32's
    bits as int32) and ``bits_float(i)`` (int32 bits as a float32)."""
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    def fma(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return builder.fma(*args)

        return types.float32(types.float32, types.float32, types.float32), codegen

    def float_bits(typingctx: Any, x: Any) -> Any:
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return builder.bitcast(args[0], ir.IntType(32))

        return types.int32(types.float32), codegen

    def bits_float(typingctx: Any, i: Any) -> Any:
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return builder.bitcast(args[0], ir.FloatType())

        return types.float32(types.int32), codegen

    fma.__name__, float_bits.__name__, bits_float.__name__ = "_fma", "_float_bits", "_bits_float"
    return intrinsic(fma), intrinsic(float_bits), intrinsic(bits_float)


def _fma(a: np.float32, b: np.float32, c: np.float32) -> np.float32:
    """float32 ``a * b + c``, one rounding (replaced by the compiled intrinsic at load)."""
    raise RuntimeError("compiled kernels only")


def _float_bits(x: np.float32) -> np.int32:
    """A float32's bits as int32 (replaced by the compiled intrinsic at load)."""
    raise RuntimeError("compiled kernels only")


def _bits_float(i: np.int32) -> np.float32:
    """int32 bits as a float32 (replaced by the compiled intrinsic at load)."""
    raise RuntimeError("compiled kernels only")


# ----------------------------------------------------------------------------- kernels
# Plain Python over arrays, compiled by numba in nopython mode. Every floating-point operation
# below is the operation of the numpy pass it replaces, in the same order and precision.


def _draw_words(address: np.uint64, states: NDArray[np.uint64], out: NDArray[np.uint64]) -> None:
    """``out[b, :]``: the next words of bit generator ``b`` (``bit_generator_calls``), as
    ``random_raw`` gives them. The generators must not be used by another thread meanwhile."""
    for b in range(out.shape[0]):
        state = states[b]
        for i in range(out.shape[1]):
            out[b, i] = _next_word(address, state)


def _draw_doubles(address: np.uint64, states: NDArray[np.uint64], out: NDArray[np.float64]) -> None:
    """``out[b, :]``: the next doubles of bit generator ``b``, as ``Generator.random`` fills
    an array."""
    for b in range(out.shape[0]):
        state = states[b]
        for i in range(out.shape[1]):
            out[b, i] = _next_double(address, state)


def _box_muller_inputs(
    words: NDArray[np.uint64],
    address: np.uint64,
    states: NDArray[np.uint64],
    radius: NDArray[np.float32],
    angle: NDArray[np.float32],
    radius_scale: np.float32,
    angle_scale: np.float32,
) -> None:
    """The Box-Muller uniforms ``radius``/``angle (c, half)`` of ``half`` raw words per row
    (``half`` even), ``rng.standard_normal_f32``'s uniforms: the words ``(c, half)`` given
    (``rng.raw_words``), or, with ``states`` (one per row, ``bit_generator_calls``), drawn here
    word by word (``words`` then empty). Raw word ``i`` holds the 32-bit words ``2i`` (its low
    half) and ``2i + 1`` (little-endian); 32-bit word ``k`` gives ``radius[b, k] = (k + 1/2)
    2^-32`` for ``k < half`` and ``angle[b, k - half] = 2 pi k 2^-32`` after, float32 (the
    first ``half / 2`` raw words fill ``radius``, the rest ``angle``)."""
    drawing = states.shape[0] > 0
    half = radius.shape[1]
    quarter = half // 2
    low_mask = np.uint64(0xFFFFFFFF)
    shift = np.uint64(32)
    offset = np.float32(0.5)
    for b in range(radius.shape[0]):
        state = states[b] if drawing else np.uint64(0)
        for i in range(quarter):
            word = _next_word(address, state) if drawing else words[b, i]
            radius[b, 2 * i] = (np.float32(np.uint32(word & low_mask)) + offset) * radius_scale
            radius[b, 2 * i + 1] = (np.float32(np.uint32(word >> shift)) + offset) * radius_scale
        for i in range(quarter, half):
            word = _next_word(address, state) if drawing else words[b, i]
            k = 2 * i - half
            angle[b, k] = np.float32(np.uint32(word & low_mask)) * angle_scale
            angle[b, k + 1] = np.float32(np.uint32(word >> shift)) * angle_scale


def _predict(
    state: NDArray[np.float32],
    box_muller: tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]],
    lo: int,
    hi: int,
    dt: np.float32,
    noise: tuple[np.float32, NDArray[np.float32], float, float, NDArray[np.float64]],
    slot_class: NDArray[np.int64],
    weights: NDArray[np.float64],
    walls: tuple[np.float32, np.float32, float],
    seekers: NDArray[np.float64],
    offsets: tuple[NDArray[np.float32], NDArray[np.float32]],
    variance: NDArray[np.float64],
) -> None:
    """``TargetMotionModel.predict`` (``ParticleBelief._predict_chunk``) for environments
    ``lo:hi``, with the model's float32 parameters: ``pos += vel dt`` then ``+= noise``,
    ``vel += noise`` clipped to ``[-vmax, vmax]``, positions reflected at the walls ``[0,
    area]`` (velocity flipped); ``walls = (vmax, area, margin)``, ``margin`` the
    Rao-Blackwellised filter's box margin (its means clipped to ``max(vmax - margin sqrt(p),
    0)`` per velocity-noise class, ``ParticleBelief.velocity_bound``). The standard normals
    ``e`` are ``standard_normal_f32``'s (``_standard_normals``) of ``box_muller = (log_radius,
    cosine, sine)``, each ``(hi - lo, 2 T N)``. ``noise = (position_noise, velocity_sigma (N,), h2,
    q_position, q_velocity (C,))``: with ``h2 = 0`` the bootstrap filter's noise ``e
    position_noise`` and ``e velocity_sigma``; else the regularised filter's ``L e``
    (``_jitter_noise``): per filter the (weighted, when ``weights (B, T, N)`` is not empty)
    mean and covariance of every ``stride``-th particle in float64 (``_moments``), the jitter
    factor ``jitter_factor`` of each velocity-noise class ``q_velocity`` ((m/s)^2;
    ``slot_class (N,)`` gives each slot's class), cast to float32 (the numpy reference is
    ``ParticleBelief._jittered_noise``). Then, for the bearing likelihood, each predicted
    particle's offset from each seeker ``(B, S, 2+)`` (float64, cast to float32 as
    ``BearingSensor.log_likelihood`` casts them) into ``offsets = (north, east)``, each
    ``(hi - lo, S, T, N)`` (no seekers: ``seekers`` of shape ``(B, 0, 3)``). The
    Rao-Blackwellised filter passes its velocity variances ``variance (B, T, C)`` ((m/s)^2,
    advanced in place by one step): its factor is ``rao_blackwellised_factor``'s (the
    regularised filter and the bootstrap filter pass an empty ``(0, 0, 0)``)."""
    position_noise, velocity_sigma, h2, q_position, q_velocity = noise
    vmax, area, margin = walls
    marginal = variance.shape[0] > 0
    t_count = state.shape[2]
    n = state.shape[3]
    n_classes = q_velocity.shape[0]
    stride = max(1, n // MOMENT_SAMPLES)
    factors = np.empty((n_classes, 10), dtype=np.float32)
    bounds = np.empty(n_classes, dtype=np.float32)  # each class's velocity bound (m/s)
    moments = np.empty(10)
    e = np.empty((4, n), dtype=np.float32)
    for b in range(lo, hi):
        row = b - lo
        for j in range(t_count):
            _standard_normals(box_muller, row, j, e)
            bounds[:] = vmax
            if h2 > 0.0 or marginal:
                if h2 > 0.0:
                    _moments(state, weights, b, j, stride, weights.shape[0] > 0, moments)
                else:
                    moments[:] = 0.0
                for k in range(n_classes):
                    if marginal:
                        entries, variance[b, j, k] = rao_blackwellised_factor(
                            moments,
                            h2,
                            np.float64(dt),
                            q_position,
                            q_velocity[k],
                            variance[b, j, k],
                        )
                        if margin > 0.0:  # velocity_bound: float64, then float32
                            edge = np.float64(vmax) - margin * np.sqrt(variance[b, j, k])
                            bounds[k] = np.float32(edge if edge > 0.0 else 0.0)
                    else:
                        entries = jitter_factor(
                            moments, h2, np.float64(dt), q_position, q_velocity[k]
                        )
                    for m in range(10):
                        factors[k, m] = np.float32(entries[m])
                _jitter_noise(e, factors, slot_class)
            else:
                for a in range(2):
                    for i in range(n):
                        e[a, i] = e[a, i] * position_noise
                        e[a + 2, i] = e[a + 2, i] * velocity_sigma[i]
            _step_filter(state, b, j, e, dt, area, bounds, slot_class)
        _seeker_offsets(state, b, row, seekers, offsets)


def _standard_normals(
    box_muller: tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]],
    row: int,
    j: int,
    out: NDArray[np.float32],
) -> None:
    """The standard normals ``(4, N)`` float32 ``[n, e, vn, ve]`` of filter ``j`` of row
    ``row`` (``standard_normal_f32``'s ``(4, T, N)`` draws of an environment): of its ``4 T N``
    draws the position ones (entry ``f < half = 2 T N``) are ``sqrt(-2 log_radius[f]) cos[f]``
    and the velocity ones (entry ``half + f``) ``sqrt(-2 log_radius[f]) sin[f]``, from
    ``box_muller = (log_radius, cosine, sine)``, each ``(c, half)``."""
    log_radius, cosine, sine = box_muller
    minus_two = np.float32(-2.0)
    n = out.shape[1]
    t_count = log_radius.shape[1] // (2 * n)
    for a in range(2):
        base = (a * t_count + j) * n
        # 1-d views: indexing the 2-d arrays at computed offsets keeps the loop from
        # vectorising (as in every loop below that takes rows of its arrays first)
        radii, cosines, sines = (
            log_radius[row, base : base + n],
            cosine[row, base : base + n],
            sine[row, base : base + n],
        )
        position, velocity = out[a], out[a + 2]
        for i in range(n):
            r = np.sqrt(minus_two * radii[i])
            position[i] = cosines[i] * r
            velocity[i] = sines[i] * r


def _step_filter(
    state: NDArray[np.float32],
    b: int,
    j: int,
    noise: NDArray[np.float32],
    dt: np.float32,
    area: np.float32,
    bounds: NDArray[np.float32],
    slot_class: NDArray[np.int64],
) -> None:
    """One predict step of filter ``(b, j)`` of ``state (4, B, T, N)`` with the additive
    noise ``(4, N)`` float32 ``[n, e, vn, ve]``, by ``_step_axis`` per axis and particle:
    velocities clipped to ``bounds (C,)`` float32 m/s, the bound of each slot's class
    (``slot_class (N,)``), positions reflected at ``[0, area]``."""
    single = bounds.shape[0] == 1
    for a in range(2):
        position, velocity = state[a, b, j], state[a + 2, b, j]
        position_noise, velocity_noise = noise[a], noise[a + 2]
        if single:  # one bound: the loop as it vectorises
            vmax = bounds[0]
            for i in range(state.shape[3]):
                p, v = _step_axis(
                    position[i], velocity[i], position_noise[i], velocity_noise[i], dt, vmax, area
                )
                position[i] = p
                velocity[i] = v
        else:
            for i in range(state.shape[3]):
                p, v = _step_axis(
                    position[i],
                    velocity[i],
                    position_noise[i],
                    velocity_noise[i],
                    dt,
                    bounds[slot_class[i]],
                    area,
                )
                position[i] = p
                velocity[i] = v


def _step_axis(
    p: np.float32,
    v: np.float32,
    noise_p: np.float32,
    noise_v: np.float32,
    dt: np.float32,
    vmax: np.float32,
    area: np.float32,
) -> tuple[np.float32, np.float32]:
    """One axis of one particle's predict step (float32): ``p += v dt``, ``p += noise_p``,
    ``v += noise_v`` clipped to ``[-vmax, vmax]``, ``p`` reflected at the walls ``[0, area]``
    (velocity flipped there) and clipped into them."""
    zero = np.float32(0.0)
    p = p + v * dt
    p = p + noise_p
    v = v + noise_v
    v = min(v, vmax)
    v = max(v, -vmax)
    low = p < zero
    high = p > area
    p = -p if low else p
    p = np.float32(2.0) * area - p if high else p
    v = -v if low or high else v
    p = min(p, area)
    p = max(p, zero)
    return p, v


def _seeker_offsets(
    state: NDArray[np.float32],
    b: int,
    row: int,
    seekers: NDArray[np.float64],
    offsets: tuple[NDArray[np.float32], NDArray[np.float32]],
) -> None:
    """Each particle's offset of environment ``b`` from each of its seekers ``(B, S, 2+)``
    (cast to float32 as ``BearingSensor.log_likelihood`` casts them) into row ``row`` of
    ``offsets = (north, east)``, each ``(c, S, T, N)``."""
    north, east = offsets
    t_count = state.shape[2]
    n = state.shape[3]
    for s in range(seekers.shape[1]):
        sn = np.float32(seekers[b, s, 0])
        se = np.float32(seekers[b, s, 1])
        for j in range(t_count):
            north_row, east_row = north[row, s, j], east[row, s, j]
            particle_north, particle_east = state[0, b, j], state[1, b, j]
            for i in range(n):
                north_row[i] = particle_north[i] - sn
                east_row[i] = particle_east[i] - se


#: the particles a filter's jitter covariance is estimated from: every ``stride``-th slot,
#: ``stride = max(1, N // MOMENT_SAMPLES)`` (a systematic subsample of the resampled set)
MOMENT_SAMPLES = 256
#: smallest pivot (m^2 or (m/s)^2) of the jitter's Cholesky factor (a collapsed belief)
MIN_PIVOT = 1e-12


def _jitter_covariance(
    c: NDArray[np.float64] | Any,
    h2: float,
    dt: float,
    q_position: float | Any,
    q_velocity: float | Any,
) -> tuple[Any, ...]:
    """The 10 lower entries ``a00, a10, a11, a20, a21, a22, a30, a31, a32, a33`` (row by row)
    of ``F h2 C F^T + Q`` for the particle covariance ``C`` given as its 10 upper entries ``c =
    (nn, ne, n vn, n ve, ee, e vn, e ve, vn vn, vn ve, ve ve)`` (float64 numbers or arrays of
    one shape), the constant-velocity ``F`` over ``dt`` and ``Q = diag(q_position, q_position,
    q_velocity, q_velocity)``: the covariance of the jitter ``N(0, h2 C)`` added before one
    predict step plus the step's own noise."""
    nn, ne, nvn, nve, ee = c[0], c[1], c[2], c[3], c[4]
    evn, eve, vv_n, vv_ne, vv_e = c[5], c[6], c[7], c[8], c[9]
    # F C F^T with F = [[I, dt I], [0, I]]: position block P + dt (X + X^T) + dt^2 V, cross
    # block X + dt V, velocity block V
    a00 = (nn + dt * (nvn + nvn)) + (dt * dt) * vv_n
    a10 = (ne + dt * (nve + evn)) + (dt * dt) * vv_ne
    a11 = (ee + dt * (eve + eve)) + (dt * dt) * vv_e
    a20 = nvn + dt * vv_n
    a21 = evn + dt * vv_ne
    a30 = nve + dt * vv_ne
    a31 = eve + dt * vv_e
    return (
        h2 * a00 + q_position,
        h2 * a10,
        h2 * a11 + q_position,
        h2 * a20,
        h2 * a21,
        h2 * vv_n + q_velocity,
        h2 * a30,
        h2 * a31,
        h2 * vv_ne,
        h2 * vv_e + q_velocity,
    )


def _cholesky_entries(a: tuple[Any, ...]) -> tuple[Any, ...]:
    """The lower Cholesky factor ``L`` (its 10 entries row by row: ``l00, l10, l11, l20, l21,
    l22, l30, l31, l32, l33``) of the symmetric 4x4 matrix of lower entries ``a``
    (``_jitter_covariance``'s order); pivots are floored at ``MIN_PIVOT``."""
    a00, a10, a11, a20, a21, a22, a30, a31, a32, a33 = a
    l00 = np.sqrt(np.maximum(a00, MIN_PIVOT))
    l10 = a10 / l00
    l20 = a20 / l00
    l30 = a30 / l00
    l11 = np.sqrt(np.maximum(a11 - l10 * l10, MIN_PIVOT))
    l21 = (a21 - l20 * l10) / l11
    l31 = (a31 - l30 * l10) / l11
    l22 = np.sqrt(np.maximum((a22 - l20 * l20) - l21 * l21, MIN_PIVOT))
    l32 = ((a32 - l30 * l20) - l31 * l21) / l22
    l33 = np.sqrt(np.maximum(((a33 - l30 * l30) - l31 * l31) - l32 * l32, MIN_PIVOT))
    return (l00, l10, l11, l20, l21, l22, l30, l31, l32, l33)


def jitter_factor(
    c: NDArray[np.float64] | Any,
    h2: float,
    dt: float,
    q_position: float,
    q_velocity: float | NDArray[np.float64],
) -> tuple[Any, ...]:
    """The lower Cholesky factor ``L`` (10 entries, ``_cholesky_entries``) of ``F h2 C F^T +
    Q`` (``_jitter_covariance``): the covariance of the jitter ``N(0, h2 C)`` added before one
    predict step plus the step's own noise. Plain arithmetic, so the same function gives the
    numpy reference (arrays) and the kernel (scalars) bit for bit."""
    return _cholesky_entries(_jitter_covariance(c, h2, dt, q_position, q_velocity))


def rao_blackwellised_factor(
    c: NDArray[np.float64] | Any,
    h2: float,
    dt: float,
    q_position: float,
    q_velocity: float | Any,
    variance: float | Any,
) -> tuple[tuple[Any, ...], Any]:
    """The Rao-Blackwellised filter's predict factor and its next velocity variance.

    Each particle's velocity is Gaussian, mean the particle's velocity entries and variance
    ``variance = p`` (m/s)^2 per axis, shared by the particles of a filter and velocity-noise
    class. Marginalising the velocity, one step per axis moves the position by ``m dt + s e``
    (``s^2 = p dt^2 + q_position``, ``e ~ N(0, 1)``) and the mean by the Kalman update on that
    move, ``K s e`` (``K = p dt / s^2``): the increment ``(position, mean)`` has covariance
    ``[[s^2, p dt], [p dt, (p dt)^2 / s^2]]`` per axis. Returns the Cholesky factor (10
    entries) of ``F h2 C F^T`` plus that covariance, and the next ``p = p q_position / s^2 +
    q_velocity`` (the variance after the update, plus the velocity's own noise). Plain
    arithmetic: numpy arrays or the kernel's scalars, bit for bit."""
    pdt = variance * dt
    s2 = pdt * dt + q_position
    a = _jitter_covariance(c, h2, dt, s2, (pdt * pdt) / s2)
    cross = (a[0], a[1], a[2], a[3] + pdt, a[4], a[5], a[6], a[7] + pdt, a[8], a[9])
    return _cholesky_entries(cross), (variance * q_position) / s2 + q_velocity


def _jitter_noise(
    noise: NDArray[np.float32], factors: NDArray[np.float32], slot_class: NDArray[np.int64]
) -> None:
    """In place: ``L e`` of the standard normals ``noise (4, N)`` float32 with each slot's
    jitter factor ``L`` (``factors (C, 10)``, ``jitter_factor``'s entries, of the slot's
    class ``slot_class (N,)``), one pass per class with its factor in scalars."""
    n_classes = factors.shape[0]
    for k in range(n_classes):
        f0, f1, f2, f3, f4 = (
            factors[k, 0],
            factors[k, 1],
            factors[k, 2],
            factors[k, 3],
            factors[k, 4],
        )
        f5, f6, f7, f8, f9 = (
            factors[k, 5],
            factors[k, 6],
            factors[k, 7],
            factors[k, 8],
            factors[k, 9],
        )
        n0, n1, n2, n3 = noise[0], noise[1], noise[2], noise[3]
        for i in range(noise.shape[1]):
            if n_classes == 1 or slot_class[i] == k:
                e0, e1, e2, e3 = n0[i], n1[i], n2[i], n3[i]
                n0[i] = f0 * e0
                n1[i] = f1 * e0 + f2 * e1
                n2[i] = (f3 * e0 + f4 * e1) + f5 * e2
                n3[i] = ((f6 * e0 + f7 * e1) + f8 * e2) + f9 * e3


def _moments(
    state: NDArray[np.float32],
    weights: NDArray[np.float64],
    b: int,
    j: int,
    stride: int,
    weighted: bool,
    out: NDArray[np.float64],
) -> None:
    """Mean and covariance of every ``stride``-th particle of filter ``(b, j)`` (weights
    renormalised over those when ``weighted``), float64, summed in slot order: the 10 upper
    covariance entries in ``jitter_factor``'s order into ``out`` (the sums held in scalars,
    so that they stay in registers)."""
    n = state.shape[3]
    s0 = s1 = s2 = s3 = 0.0
    total = 0.0
    count = 0
    for i in range(0, n, stride):
        w = weights[b, j, i] if weighted else 1.0
        total += w
        count += 1
        s0 += w * np.float64(state[0, b, j, i])
        s1 += w * np.float64(state[1, b, j, i])
        s2 += w * np.float64(state[2, b, j, i])
        s3 += w * np.float64(state[3, b, j, i])
    scale = total if weighted else np.float64(count)
    m0, m1, m2, m3 = s0 / scale, s1 / scale, s2 / scale, s3 / scale
    c00 = c01 = c02 = c03 = c11 = c12 = c13 = c22 = c23 = c33 = 0.0
    for i in range(0, n, stride):
        w = weights[b, j, i] if weighted else 1.0
        d0 = np.float64(state[0, b, j, i]) - m0
        d1 = np.float64(state[1, b, j, i]) - m1
        d2 = np.float64(state[2, b, j, i]) - m2
        d3 = np.float64(state[3, b, j, i]) - m3
        wd = w * d0
        c00 += wd * d0
        c01 += wd * d1
        c02 += wd * d2
        c03 += wd * d3
        wd = w * d1
        c11 += wd * d1
        c12 += wd * d2
        c13 += wd * d3
        wd = w * d2
        c22 += wd * d2
        c23 += wd * d3
        c33 += (w * d3) * d3
    sums = (c00, c01, c02, c03, c11, c12, c13, c22, c23, c33)
    for e in range(10):
        out[e] = sums[e] / scale


def _bearing_log_weights(
    bearing: NDArray[np.float32],
    z: NDArray[np.float64],
    seekers: NDArray[np.float64],
    lo: int,
    minus_inv_turn: np.float32,
    inv_turn: float,
    scale: np.float32,
    log_norm: np.float32,
    gate: np.float32,
    cap: np.float32,
    log_weights: NDArray[np.float32],
    peak: NDArray[np.float32],
    bad: NDArray[np.bool_],
) -> int:
    """The rest of ``BearingSensor.log_likelihood`` after numpy's ``arctan2`` (``bearing
    (c, S, T, N)``, radians east of north, of environments ``lo:lo + c``; readings ``z (B, S,
    T)`` and seekers ``(B, S, 3)``, and the constants of ``BearingSensor.residual_terms``,
    whose measured bearing in turns ``float32((z + h) * inv_turn)`` is formed here):
    ``log_weights (c, T, N)``, summed over the seekers in order; then each row's maximum
    ``peak (c, T)`` (NaN if any entry is NaN, as ``ndarray.max``) and ``bad (c, T)``: the
    maximum is not finite or under ``gate`` (the reading is impossible under every
    particle). ``cap``: each seeker's squared scaled residual is capped there (the outlier
    floor of ``BearingSensor.log_likelihood``; ``inf``: no floor). Returns the number of such
    rows."""
    n_seekers = bearing.shape[1]
    n = bearing.shape[3]
    impossible = 0
    for b in range(bearing.shape[0]):
        for j in range(bearing.shape[2]):
            row = log_weights[b, j]
            # seeker by seeker, each over the particles (the innermost loop vectorises): the
            # running float32 sums in ``row``, in seeker order, as one loop over the seekers
            for s in range(n_seekers):
                absolute = np.float32((z[lo + b, s, j] + seekers[lo + b, s, 2]) * inv_turn)
                offsets = bearing[b, s, j]
                for i in range(n):
                    turns = offsets[i] * minus_inv_turn
                    turns = turns + absolute
                    turns = turns - np.rint(turns)
                    turns = turns * scale
                    turns = turns * turns
                    turns = cap if turns > cap else turns  # the outlier floor (inf: none)
                    row[i] = turns if s == 0 else row[i] + turns
            # the row's maximum over the keys of the float bits (ordered as the floats, other
            # than NaN): an integer maximum vectorises, a float one with NaN does not. No
            # value is -0.0 (``log_norm - total`` is -0.0 only where ``log_norm``, S times a
            # logarithm, is -0.0, which a logarithm never is), so the zeros' order is moot
            top_key = _order_key(_float_bits(np.float32(-np.inf)))
            nans = 0
            for i in range(n):
                value = log_norm - row[i]
                row[i] = value
                nans += value != value
                top_key = max(top_key, _order_key(_float_bits(value)))
            top = np.float32(np.nan) if nans else _bits_float(_order_key(top_key))
            peak[b, j] = top
            bad[b, j] = not np.isfinite(top) or top < gate
            impossible += bad[b, j]
    return impossible


def _order_key(bits: np.int32) -> np.int32:
    """An int32 key of a float32's bits ordered as the floats (NaN aside; -0.0 before +0.0):
    the bits for a sign bit 0, the bits with the other 31 flipped for a sign bit 1. It is its
    own inverse."""
    return bits ^ ((bits >> np.int32(31)) & np.int32(0x7FFFFFFF))


def _relative_log_weights(
    log_likelihood: NDArray[np.float32],
    peak: NDArray[np.float32],
    floor: np.float32,
    exponentiate: bool,
) -> None:
    """In place: ``max(ll - peak, floor)`` per row of ``(c, T, N)`` (``peak (c, T)``); with
    ``exponentiate`` its numpy float32 ``exp`` (``_exp_f32``) in the same pass, the relative
    weights."""
    for b in range(log_likelihood.shape[0]):
        for j in range(log_likelihood.shape[1]):
            top = peak[b, j]
            row = log_likelihood[b, j]
            for i in range(row.shape[0]):
                v = row[i] - top
                if v < floor:
                    v = floor
                row[i] = _exp_f32(v) if exponentiate else v


def _resample(
    state: NDArray[np.float32],
    spare: NDArray[np.float32],
    likelihood: NDArray[np.float32],
    uniforms: NDArray[np.float64],
    lo: int,
    hi: int,
    stratified: bool,
    seekers: NDArray[np.float32],
    radius_sq: np.float32,
    bins: int,
    bin_scale: np.float32,
    count_log_count: NDArray[np.float64],
    log_n: float,
    entropy: NDArray[np.float64],
    mean: NDArray[np.float64],
    mass: NDArray[np.float64],
    next_double: np.uint64,
    states: NDArray[np.uint64],
) -> None:
    """Weigh, resample and summarise environments ``lo:hi``.

    ``likelihood (hi - lo, T, N)`` float32 are the relative weights (``exp`` of the floored
    relative log-weights); normalised by their float64 total they are resampled (stratified:
    ``uniforms (hi - lo, T, N)``, one per stratum; systematic: ``(hi - lo, T, 1)``) from
    ``state`` into ``spare``. Then, of the resampled (equal-weight) particles: ``entropy (B, T)``
    of the ``bins x bins`` grid (bin from ``int(pos * bin_scale)`` clipped to ``[0, bins - 1]``,
    ``log N - sum c log c / N`` with ``c log c`` from ``count_log_count``), ``mean (B, T, 4)``
    and ``mass (B, S, T)`` within ``sqrt(radius_sq)`` of each seeker ``(B, S, 2)``. With
    ``states`` (one per environment, ``bit_generator_calls``) the uniforms of environment ``b``
    are drawn here, first, into ``uniforms[b - lo]`` (as ``Generator.random`` fills it);
    with an empty ``states`` they are given.

    Every float64 sum (the weights' total, the cumulative weights, the ``c log c`` over the
    cells in cell order, each mean component over the particles) is sequential, left to right
    from the first term (the start ``-0.0`` is the exact identity of addition), as
    ``np.add.accumulate`` defines its running sums: the same numbers as ``_update_chunk``'s
    total and division, ``resampling.cumulative``,
    ``stratified_below``/``systematic_below``, ``indices_from_below``, ``np.take``,
    ``grid.entropy``, ``_uniform_mean`` and ``_mass_within``."""
    n = state.shape[3]
    t_count = state.shape[2]
    cells = bins * bins
    cum = np.empty(n, dtype=np.float64)
    marks = np.empty(n + 1, dtype=np.int64)
    counts = np.empty(cells, dtype=np.int64)
    bin_of = np.empty((2, n), dtype=np.int32)
    nf = np.float64(n)
    inv_n = -1.0 / n
    counts[:] = 0
    # the uniforms of filter j are drawn in its first loop, alongside its total (filter j's
    # draws follow filter j - 1's, so the generator's sequence is that of drawing all first)
    drawn = uniforms.shape[2] if states.shape[0] > 0 else 0
    for b in range(lo, hi):
        row = b - lo
        state_address = states[row] if drawn else np.uint64(0)
        for j in range(t_count):
            weights = likelihood[row, j]
            total = -0.0
            for i in range(n):
                if i < drawn:
                    uniforms[row, j, i] = _next_double(next_double, state_address)
                total += np.float64(weights[i])
            running = -0.0
            for i in range(n):
                running += np.float64(weights[i]) / total
                cum[i] = running
            last = cum[n - 1]
            for i in range(n):
                cum[i] /= last
            # marks[v]: particles whose count of positions below them is v; position k takes
            # particle #{i: below_i <= k} (indices_from_below), branch-free
            marks[:] = 0
            for i in range(n - 1):
                scaled = cum[i] * nf
                if stratified:
                    stratum = int(scaled)
                    if stratum > n - 1:
                        stratum = n - 1
                    hit = uniforms[row, j, stratum] < scaled - float(stratum)
                    below = stratum + (1 if hit else 0)
                else:
                    below = int(np.ceil(scaled - uniforms[row, j, 0]))
                    below = min(max(below, 0), n)
                marks[below] += 1
            marks[n] += 1  # below[-1] == N
            first, last_cell = cells, -1  # the occupied cells lie in first..last_cell
            sum_n = sum_e = sum_vn = sum_ve = -0.0
            src0, src1, src2, src3 = state[0, b, j], state[1, b, j], state[2, b, j], state[3, b, j]
            dst0, dst1, dst2, dst3 = spare[0, b, j], spare[1, b, j], spare[2, b, j], spare[3, b, j]
            taken = 0
            for k in range(n):
                taken += marks[k]
                north = src0[taken]
                east = src1[taken]
                dst0[k] = north
                dst1[k] = east
                north_velocity = src2[taken]
                east_velocity = src3[taken]
                dst2[k] = north_velocity
                dst3[k] = east_velocity
                # the mean's sums, in particle order, as the resampled rows are written
                sum_n += np.float64(north)
                sum_e += np.float64(east)
                sum_vn += np.float64(north_velocity)
                sum_ve += np.float64(east_velocity)
            # the grid's counts: each particle's bins in a loop that vectorises, then the cells
            _bins_of(dst0, dst1, bin_scale, bins, bin_of)
            for k in range(n):
                cell = np.int64(bin_of[0, k]) * bins + bin_of[1, k]
                counts[cell] += 1
                first = min(first, cell)
                last_cell = max(last_cell, cell)
            # the empty cells outside first..last_cell add +0.0 to the sum: leaving them out
            # changes no bit of the entropy (not even a zero sum's sign, after + log N)
            clogc = -0.0
            for cell in range(first, last_cell + 1):
                clogc += count_log_count[counts[cell]]
                counts[cell] = 0
            clogc *= inv_n
            clogc += log_n
            entropy[b, j] = clogc
            mean[b, j, 0] = sum_n / nf
            mean[b, j, 1] = sum_e / nf
            mean[b, j, 2] = sum_vn / nf
            mean[b, j, 3] = sum_ve / nf
            for s in range(seekers.shape[1]):
                sn = seekers[b, s, 0]
                se = seekers[b, s, 1]
                inside = 0
                for k in range(n):
                    dn = dst0[k] - sn
                    de = dst1[k] - se
                    if dn * dn + de * de < radius_sq:
                        inside += 1
                mass[b, s, j] = inside / nf


_TWO_TO_63 = np.float32(2.0**63)


def _bins_of(
    north: NDArray[np.float32],
    east: NDArray[np.float32],
    bin_scale: np.float32,
    bins: int,
    out: NDArray[np.int32],
) -> None:
    """``out (2, N)``: each position's grid bins ``[i, k]`` as ``grid.bin_index`` finds them,
    ``int64(pos * bin_scale)`` clipped to ``[0, bins - 1]``, for every float32 (NaN and the
    values from 2^63 up, whose int64 conversion is the least int64, give 0), by float32
    clamps and an int32 conversion (which vectorise where the int64 conversion does not)."""
    top = np.float32(bins - 1)
    zero = np.float32(0.0)
    for k in range(north.shape[0]):
        for a in range(2):
            x = (north[k] if a == 0 else east[k]) * bin_scale
            clamped = x if x > zero else zero
            clamped = clamped if clamped < top else top
            out[a, k] = np.int32(clamped) if x < _TWO_TO_63 else np.int32(0)


# fdlibm's single-precision arctangent (``e_atan2f.c``, ``s_atanf.c``), the one glibc's
# ``atan2f`` runs and numpy's float32 ``arctan2`` calls where it has no SIMD loop of its own
# (its baseline on x86 without AVX-512): the same float32 operations in the same order, with
# the argument reduction's five branches as selects so that the loop vectorises. Used only
# where ``arctan2_matches_numpy`` found it equal to numpy's ``arctan2`` on this machine.
_F32 = np.float32
_ATAN_HI = (_F32(4.6364760399e-01), _F32(7.8539812565e-01), _F32(9.8279368877e-01))
_ATAN_LO = (_F32(5.0121582440e-09), _F32(3.7748947079e-08), _F32(3.4473217170e-08))
_ATAN_HI3, _ATAN_LO3 = _F32(1.5707962513e00), _F32(7.5497894159e-08)
_AT = tuple(
    _F32(v)
    for v in (
        3.3333334327e-01,
        -2.0000000298e-01,
        1.4285714924e-01,
        -1.1111110449e-01,
        9.0908870101e-02,
        -7.6918758452e-02,
        6.6610731184e-02,
        -5.8335702866e-02,
        4.9768779427e-02,
        -3.6531571299e-02,
        1.6285819933e-02,
    )
)
_PI_F32, _PI_LO_F32 = _F32(3.1415927410e00), _F32(-8.7422776573e-08)
# the reduction's bounds (|y / x|): 7/16, 11/16, 19/16, 39/16, and 2^25 beyond which the
# arctangent is its limit
_ATAN_BOUNDS = (_F32(0.4375), _F32(0.6875), _F32(1.1875), _F32(2.4375), _F32(2.0**25))
_F32_MAX = _F32(np.finfo(np.float32).max)


def _arctan2_f32(y: NDArray[np.float32], x: NDArray[np.float32], out: NDArray[np.float32]) -> int:
    """``out = arctan2(y, x)`` (1-d float32, ``out`` may be ``y``) for finite ``y`` and finite
    nonzero ``x``; returns how many elements lie outside that domain, whose ``out`` holds
    ``y`` (``arctan2_f32`` recomputes them by numpy). They are counted in a second loop: a count
    in the first halves the width its loop vectorises at (4 lanes for 8)."""
    zero, one, two, half3 = _F32(0.0), _F32(1.0), _F32(2.0), _F32(1.5)
    b0, b1, b2, b3, b_limit = _ATAN_BOUNDS
    h0, h1, h2 = _ATAN_HI
    l0, l1, l2 = _ATAN_LO
    a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10 = _AT
    for i in range(y.size):
        yv = y[i]
        xv = x[i]
        ax = abs(xv)
        ay = abs(yv)
        t = ay / ax
        small = t < b0
        c0 = t < b1
        c1 = t < b2
        c2 = t < b3
        # the reduced argument (p t + q) / (r + s t): t itself below 7/16, then
        # (2t - 1) / (2 + t), (t - 1) / (t + 1), (t - 1.5) / (1 + 1.5 t) and -1 / t
        p = one if small else (two if c0 else (one if c1 else (one if c2 else zero)))
        q = zero if small else (-one if c0 else (-one if c1 else (-half3 if c2 else -one)))
        r = one if small else (two if c0 else (one if c1 else (one if c2 else zero)))
        s = zero if small else (one if c0 else (one if c1 else (half3 if c2 else one)))
        hi = zero if small else (h0 if c0 else (h1 if c1 else (h2 if c2 else _ATAN_HI3)))
        lo = zero if small else (l0 if c0 else (l1 if c1 else (l2 if c2 else _ATAN_LO3)))
        u = (p * t + q) / (r + s * t)
        z = u * u
        w = z * z
        s1 = z * (a0 + w * (a2 + w * (a4 + w * (a6 + w * (a8 + w * a10)))))
        s2 = w * (a1 + w * (a3 + w * (a5 + w * (a7 + w * a9))))
        poly = u * (s1 + s2)
        angle = (u - poly) if small else (hi - ((poly - lo) - u))
        angle = (_ATAN_HI3 + _ATAN_LO3) if t >= b_limit else angle
        # quadrants: pi - (a - pi_lo) for x < 0, the sign of y (fdlibm's four cases)
        angle = (_PI_F32 - (angle - _PI_LO_F32)) if xv < zero else angle
        inside = ax > zero and ax <= _F32_MAX and ay <= _F32_MAX
        out[i] = math.copysign(angle, yv) if inside else yv  # y kept for the numpy pass
    outside = 0
    for i in range(y.size):
        ax = abs(x[i])
        outside += not (ax > zero and ax <= _F32_MAX and abs(y[i]) <= _F32_MAX)
    return outside


#: ``bearing_step``'s results: every environment done; one stopped after its bearings (an
#: offset outside ``_arctan2_f32``'s domain, whose entries numpy still computes); one stopped
#: after its log-weights (a reading impossible under every particle of a filter: the gate's
#: re-draw still to run)
STEP_DONE, STEP_ARCTAN2_DOMAIN, STEP_IMPOSSIBLE = 0, 1, 2


def _bearing_step(
    state: NDArray[np.float32],
    lo: int,
    hi: int,
    draws: tuple[NDArray[np.uint64], np.uint64, np.uint64, NDArray[np.uint64]],
    motion: tuple[Any, ...],
    buffers: tuple[NDArray[Any], ...],
    readings: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float32]],
    likelihood: tuple[Any, ...],
    summaries: tuple[Any, ...],
) -> tuple[int, int]:
    """The bearing filter's whole step for environments ``lo:hi``, one environment after the
    other through every kernel, so that each one's arrays stay in the cache: the kernels as
    ``ParticleBelief`` calls them one by one (``_box_muller_inputs``, drawing;
    ``_box_muller_transcendentals``, the ports; ``_predict`` with the bearing offsets;
    ``_arctan2_f32``; ``_bearing_log_weights``; ``_relative_log_weights`` with ``exp``;
    ``_resample``, drawing), the same numbers and, per generator, the same draws. Only where
    both probes hold (``arctan2_matches_numpy``, ``transcendentals_match_numpy``).

    Returns ``(STEP_DONE, hi)``, or ``(status, b)`` where environment ``b`` stopped (the ones
    before it done): ``STEP_ARCTAN2_DOMAIN`` after its offsets' arctangent, ``STEP_IMPOSSIBLE``
    after its log-weights; the caller finishes it from ``buffers`` and calls again from
    ``b + 1``.

    ``draws = (words (0, 0), next_word, next_double, states (hi - lo,))``
    (``bit_generator_calls``); ``motion = (dt, noise, slot_class, weights, walls,
    variance)`` as ``_predict`` takes them; ``buffers = (radius, angle, cosine, north, east,
    bearing, log_weights, peak, bad, uniforms)``, scratch arrays of one environment (a first
    axis of 1); ``readings = (z, seekers, seekers32)`` of every environment (float64 ``(B, S,
    T)`` and ``(B, S, 3)``, float32 ``(B, S, 2)``); ``likelihood = (minus_inv_turn,
    inv_turn, scale, log_norm, gate, cap, floor)``; ``summaries = (spare, stratified,
    radius_sq, bins, bin_scale, count_log_count, log_n, entropy, mean, mass)``, as
    ``_resample`` takes them."""
    words, next_word, next_double, states = draws
    dt, noise, slot_class, weights, walls, variance = motion
    radius, angle, cosine, north, east, bearing, log_weights, peak, bad, uniforms = buffers
    z, seekers, seekers32 = readings
    minus_inv_turn, inv_turn, scale, log_norm, gate, cap, floor = likelihood
    spare, stratified, radius_sq, bins, bin_scale, count_log_count, log_n = summaries[:7]
    entropy, mean, mass = summaries[7:]
    flat_north = north.reshape(north.size)
    flat_east = east.reshape(east.size)
    flat_bearing = bearing.reshape(bearing.size)
    for b in range(lo, hi):
        own = states[b - lo : b - lo + 1]
        _box_muller_inputs(words, next_word, own, radius, angle, U32_SCALE, U32_ANGLE)
        _box_muller_transcendentals(radius, angle, cosine)
        _predict(
            state,
            (radius, cosine, angle),
            b,
            b + 1,
            dt,
            noise,
            slot_class,
            weights,
            walls,
            seekers,
            (north, east),
            variance,
        )
        if _arctan2_f32(flat_east, flat_north, flat_bearing):
            return STEP_ARCTAN2_DOMAIN, b
        if _bearing_log_weights(
            bearing,
            z,
            seekers,
            b,
            minus_inv_turn,
            inv_turn,
            scale,
            log_norm,
            gate,
            cap,
            log_weights,
            peak,
            bad,
        ):
            return STEP_IMPOSSIBLE, b
        _relative_log_weights(log_weights, peak, floor, True)
        _resample(
            state,
            spare,
            log_weights,
            uniforms,
            b,
            b + 1,
            stratified,
            seekers32,
            radius_sq,
            bins,
            bin_scale,
            count_log_count,
            log_n,
            entropy,
            mean,
            mass,
            next_double,
            own,
        )
    return STEP_DONE, hi


# numpy's own float32 SIMD loops of ``log``, ``exp``, ``sin`` and ``cos`` on x86 with AVX2 and
# FMA3 (numpy's ``simd_log_FLOAT`` and ``simd_exp_FLOAT`` of ``loops_exponent_log``, and
# ``simd_sincos_f32`` of ``loops_trigonometric``), one lane at a time: the same float32
# operations in the same order, each fused multiply-add where numpy's build fuses (its explicit
# ones, and in sin/cos the quadrant's ``x * 2/pi + magic`` that the compiler contracts), and the
# branches as selects so that the loops vectorise. Used only where
# ``transcendentals_match_numpy`` finds them equal to numpy's on this machine; every float32 of
# their domains here is checked by ``benchmarks/transcendentals_exhaustive.py``.
def _hex32(text: str) -> np.float32:
    return np.float32(float.fromhex(text))


_LOG_P = tuple(
    _F32(v)
    for v in (
        0.0,
        9.999999999999998702752e-01,
        2.112677543073053063722e00,
        1.480000633576506585156e00,
        3.808837741388407920751e-01,
        2.589979117907922693523e-02,
    )
)
_LOG_Q = tuple(
    _F32(v)
    for v in (
        1.0,
        2.612677543073109236779e00,
        2.453006071784736363091e00,
        9.864942958519418960339e-01,
        1.546476374983906719538e-01,
        5.875095403124574342950e-03,
    )
)
_LN2_F32, _SQRT_HALF_F32 = _F32(0.6931471805599453), _F32(0.7071067811865476)
_F32_TINY = _F32(np.finfo(np.float32).tiny)
_TWO_POW_100 = np.array([0x71800000], dtype=np.int32).view(np.float32)[0]
_EXP_P = tuple(
    _F32(v)
    for v in (
        9.999999999980870924916e-01,
        7.257664613233124478488e-01,
        2.473615434895520810817e-01,
        5.114512081637298353406e-02,
        6.757896990527504603057e-03,
        5.082762527590693718096e-04,
    )
)
_EXP_Q = (_F32(1.0), _F32(-2.742335390411667452936e-01), _F32(2.159509375685829852307e-02))
_ROUNDING_MAGIC = _hex32("0x1.8p+23")  # x + 1.5 2^23 - 1.5 2^23 rounds x to an integer
_LN2_HIGH, _LN2_LOW = _F32(-6.93145752e-1), _F32(-1.42860677e-6)
_LOG2E_F32 = _F32(1.4426950408889634)
_EXP_MAX, _EXP_MIN = _F32(88.72283935546875), _F32(-103.97208404541015625)
_TWO_OVER_PI = _hex32("0x1.45f306p-1")
_HALF_PI_PARTS = (_hex32("-0x1.921fb0p+00"), _hex32("-0x1.5110b4p-22"), _hex32("-0x1.846988p-48"))
_COS_C = tuple(
    _hex32(h) for h in ("0x1p+0", "-0x1p-1", "0x1.55553cp-5", "-0x1.6c06dcp-10", "0x1.98e616p-16")
)
_SIN_C = tuple(
    _hex32(h) for h in ("-0x1.555556p-3", "0x1.11119ap-7", "-0x1.a06bbap-13", "0x1.7d3bbcp-19")
)
#: numpy's sin/cos loops leave |x| beyond these to the C library: the ports' domain
SINCOS_LIMIT = _F32(71476.0625)
_NAN_F32, _INF_F32 = _F32(np.nan), _F32(np.inf)
_MINUS_NAN_F32 = np.array([0xFFC00000], dtype=np.uint32).view(np.float32)[0]


def _log_f32(x: np.float32) -> np.float32:
    """numpy's float32 ``log`` (its AVX2 loop) of one float32: ``x = m 2^k`` with
    ``m`` in ``(sqrt(1/2), sqrt(2)]`` (denormals scaled by 2^100 first), then ``k ln 2 +
    P(m - 1) / Q(m - 1)`` in fused steps; NaN, negative, zero and infinite ``x`` as numpy."""
    zero, one = _F32(0.0), _F32(1.0)
    negative = x < zero
    v = zero if negative else x
    denormal = v < _F32_TINY
    v = v * _TWO_POW_100 if denormal else v
    bits = _float_bits(v)
    exponent = _F32(np.int32((bits >> 23) - 126))
    exponent = exponent - _F32(100.0) if denormal else exponent
    m = _bits_float(np.int32((bits & 0x7FFFFF) | (126 << 23)))
    low = m <= _SQRT_HALF_F32
    m = (m + m) if low else m
    exponent = (exponent - one) if low else exponent
    m = m - one
    p0, p1, p2, p3, p4, p5 = _LOG_P
    q0, q1, q2, q3, q4, q5 = _LOG_Q
    num = _fma(_fma(_fma(_fma(_fma(p5, m, p4), m, p3), m, p2), m, p1), m, p0)
    den = _fma(_fma(_fma(_fma(_fma(q5, m, q4), m, q3), m, q2), m, q1), m, q0)
    out = _fma(exponent, _LN2_F32, num / den)
    out = _NAN_F32 if x != x else out
    out = _MINUS_NAN_F32 if negative else out
    out = -_INF_F32 if x == zero else out
    return _INF_F32 if x == _INF_F32 else out


def _exp_f32(x: np.float32) -> np.float32:
    """numpy's float32 ``exp`` (its AVX2 loop) of one float32: ``k = rint(x log2 e)``,
    ``r = x - k ln 2`` (Cody-Waite, two parts), ``P(r) / Q(r)`` scaled by ``2^k`` through the
    exponent bits (below ``k = -125`` by a division, numpy's denormal path); infinity from
    88.72, zero below -103.97, NaN as numpy."""
    zero = _F32(0.0)
    above, below, nan = x >= _EXP_MAX, x <= _EXP_MIN, x != x
    v = zero if (above or below or nan) else x
    k = v * _LOG2E_F32
    k = k + _ROUNDING_MAGIC  # not fused in numpy's build
    k = k - _ROUNDING_MAGIC
    r = _fma(k, _LN2_HIGH, v)
    r = _fma(k, _LN2_LOW, r)
    r = _fma(k, zero, r)
    p0, p1, p2, p3, p4, p5 = _EXP_P
    q0, q1, q2 = _EXP_Q
    num = _fma(_fma(_fma(_fma(_fma(p5, r, p4), r, p3), r, p2), r, p1), r, p0)
    poly = num / _fma(_fma(q2, r, q1), r, q0)
    lowest = _F32(-125.0)
    if k <= lowest:  # 2^k below the normal range: 2^-125 by the bits, the rest by a division
        scale = _F32(np.int32(np.int32(1) << np.int32(lowest - k)))
        out = _bits_float(np.int32(_float_bits(poly) - (125 << 23))) / scale
    else:
        out = _bits_float(np.int32(_float_bits(poly) + (np.int32(k) << 23)))
    out = _NAN_F32 if nan else out
    out = _INF_F32 if above else out
    return zero if below else out


def _cos_sin_f32(x: np.float32) -> tuple[np.float32, np.float32]:
    """numpy's float32 ``(cos(x), sin(x))`` (its AVX2 loops) of one float32 with ``|x| <=
    SINCOS_LIMIT``, from one reduction: quadrant ``k = rint(x 2/pi)`` (one fused
    multiply-add with the rounding constant), ``r = x - k pi/2`` (Cody-Waite, three parts),
    the sine and cosine polynomials of ``r``; the sine of ``x`` takes the sine polynomial
    where ``k`` is even, the cosine where ``k + 1`` is, each negated where bit 1 of its
    quadrant is set; NaN as numpy."""
    zero = _F32(0.0)
    nan = x != x
    v = zero if nan else x
    k = _fma(v, _TWO_OVER_PI, _ROUNDING_MAGIC) - _ROUNDING_MAGIC
    high, middle, low = _HALF_PI_PARTS
    r = _fma(k, low, _fma(k, middle, _fma(k, high, v)))
    r2 = r * r
    c0, c2, c4, c6, c8 = _COS_C
    s3, s5, s7, s9 = _SIN_C
    cos_r = _fma(_fma(_fma(_fma(c8, r2, c6), r2, c4), r2, c2), r2, c0)
    sin_r = _fma(_fma(_fma(_fma(_fma(s9, r2, s7), r2, s5), r2, s3), r2, zero), r, r)
    quadrant = np.int32(k)
    sin_x = sin_r if (quadrant & 1) == 0 else cos_r
    sin_x = (zero - sin_x) if (quadrant & 2) == 2 else sin_x
    quadrant = quadrant + np.int32(1)
    cos_x = sin_r if (quadrant & 1) == 0 else cos_r
    cos_x = (zero - cos_x) if (quadrant & 2) == 2 else cos_x
    return (_NAN_F32, _NAN_F32) if nan else (cos_x, sin_x)


def _box_muller_transcendentals(
    radius: NDArray[np.float32], angle: NDArray[np.float32], cosine: NDArray[np.float32]
) -> None:
    """In place, ``(c, half)`` each: ``radius = log(radius)``, ``cosine = cos(angle)``,
    ``angle = sin(angle)`` (numpy's float32 loops' bits; angles within ``SINCOS_LIMIT``)."""
    for b in range(radius.shape[0]):
        radii, angles, cosines = radius[b], angle[b], cosine[b]
        for i in range(radii.shape[0]):
            radii[i] = _log_f32(radii[i])
        for i in range(angles.shape[0]):
            cosines[i], angles[i] = _cos_sin_f32(angles[i])


def _transcendentals(which: int, x: NDArray[np.float32], out: NDArray[np.float32]) -> None:
    """``out = f(x)`` (1-d float32) for ``f`` = log, exp, cos, sin (``which`` 0-3), the
    ports one by one (the probe's and the exhaustive check's entry)."""
    for i in range(x.size):
        v = x[i]
        if which == 0:
            out[i] = _log_f32(v)
        elif which == 1:
            out[i] = _exp_f32(v)
        else:
            cos_v, sin_v = _cos_sin_f32(v)
            out[i] = cos_v if which == 2 else sin_v


#: the ufuncs that ``_transcendentals`` ports, in the order of its ``which``
TRANSCENDENTALS = (np.log, np.exp, np.cos, np.sin)
#: inputs where a port that fused (exp) or did not fuse (cos) the quadrant's multiply-add
#: would differ from numpy's loop (found by the exhaustive check)
_FUSION_WITNESSES = (_F32(-1.0397208), _F32(3.926991))
_transcendentals_same: bool | None = None


def transcendentals_match_numpy() -> bool:
    """True when the compiled ports of numpy's float32 ``log``, ``exp``, ``cos`` and ``sin``
    give numpy's bits on this machine (numba installed, numpy's loops the AVX2 ones, as on
    x86 without AVX-512), probed once: 2^16 random floats of each function's range (log: all
    positive floats, denormals and specials; exp: -104 to 89; sin, cos: within 1,000 radians)
    and the inputs that tell a fused from an unfused quadrant. Elsewhere the filter keeps
    numpy's ufuncs."""
    global _transcendentals_same
    if _transcendentals_same is None:
        _transcendentals_same = False
        if (compiled := _KERNELS.load()) is not None:
            rng = np.random.default_rng(0)
            n = 1 << 16
            specials = np.array([0.0, -0.0, -1.0, np.inf, -np.inf, np.nan, 1e-40, 1.0], np.float32)
            bits = rng.integers(1, 0x7F800000, n, dtype=np.int64).astype(np.int32)
            inputs = (
                np.concatenate([bits.view(np.float32), specials]),
                np.concatenate([rng.uniform(-104, 89, n), specials, _FUSION_WITNESSES]),
                np.concatenate([rng.uniform(-1000, 1000, n), [np.nan], _FUSION_WITNESSES]),
                np.concatenate([rng.uniform(-1000, 1000, n), [np.nan], _FUSION_WITNESSES]),
            )
            same = True
            with np.errstate(all="ignore"):
                for which, (ufunc, x) in enumerate(zip(TRANSCENDENTALS, inputs, strict=True)):
                    x = np.ascontiguousarray(x, dtype=np.float32)
                    out = np.empty_like(x)
                    compiled["transcendentals"](which, x, out)
                    same &= bool(np.array_equal(out.view(np.int32), ufunc(x).view(np.int32)))
            _transcendentals_same = same
    return _transcendentals_same


def box_muller_transcendentals(
    radius: NDArray[np.float32], angle: NDArray[np.float32], cosine: NDArray[np.float32]
) -> NDArray[np.float32]:
    """numpy's ``log(radius, out=radius)``, ``cos(angle, out=cosine)`` and ``sin(angle,
    out=angle)`` for C-contiguous float32 ``(c, half)`` arrays (``radius`` in ``(0, 1]``,
    ``angle`` in ``[0, 2 pi)``), by one compiled loop where ``transcendentals_match_numpy()``
    (the same bits), else by numpy; returns ``angle``, now the sines."""
    if transcendentals_match_numpy():
        get()["box_muller_transcendentals"](radius, angle, cosine)
        return angle
    np.log(radius, out=radius)
    np.cos(angle, out=cosine)
    return np.sin(angle, out=angle)


def relative_weights(
    log_likelihood: NDArray[np.float32], peak: NDArray[np.float32], floor: np.float32
) -> NDArray[np.float32]:
    """In place and returned: ``exp(max(ll - peak, floor))`` of the float32 log-weights
    ``(c, T, N)`` and their row maxima ``peak (c, T)``, numpy's ``exp`` bits (in one compiled
    pass where ``transcendentals_match_numpy()``)."""
    if transcendentals_match_numpy():
        get()["relative_log_weights"](log_likelihood, peak, floor, True)
        return log_likelihood
    get()["relative_log_weights"](log_likelihood, peak, floor, False)
    return np.exp(log_likelihood, out=log_likelihood)


#: the kernels as plain Python functions (``_build`` compiles these)
_PYTHON: dict[str, Any] = {
    f.__name__: f
    for f in (
        _step_axis,
        _standard_normals,
        _step_filter,
        _seeker_offsets,
        _predict,
        _jitter_covariance,
        _cholesky_entries,
        jitter_factor,
        rao_blackwellised_factor,
        _moments,
        _jitter_noise,
        _draw_words,
        _draw_doubles,
        _box_muller_inputs,
        _relative_log_weights,
        _bearing_log_weights,
        _resample,
        _arctan2_f32,
        _log_f32,
        _exp_f32,
        _cos_sin_f32,
        _order_key,
        _bins_of,
        _box_muller_transcendentals,
        _transcendentals,
        _bearing_step,
    )
}


_KERNELS = world_kernels.CompiledKernels(_build)
