"""The batched particle filter (SPEC 3): one filter per target, shared by all seekers.

Particles ``(B, T, N, 4)`` are ``[n, e, vn, ve]`` (metres, m/s), float32, stored component-major
(``state``: ``(4, B, T, N)``, so that every arithmetic pass runs over contiguous memory) and shown
as a ``(B, T, N, 4)`` view; weights ``(B, T, N)`` float64, normalised. Each step: ``predict``
(``world.motion.TargetMotionModel``: constant velocity plus noise, velocities clipped,
positions reflected at the walls),
``update`` (sensor log-likelihood, normalised in log space, re-initialised from the prior when
every particle finds the reading impossible), ``resample`` (every step, or when the effective
sample size falls under ``resample_ess * N``). Randomness comes only from the per-environment
generators passed in.

Three filters (``ScenarioConfig.particle_filter``, docs/belief.md): ``"bootstrap"``, the
paper's (the steps above, re-drawn at the first reading more than 6 sigma from every
particle); ``"regularised"``: before each predict Musso's kernel jitter ``N(0, h^2 C)`` (``C``
the particle covariance, ``h = regularisation_bandwidth * musso_bandwidth(N)``), folded into
the predict noise (``F (x + j) + w`` has covariance ``F h^2 C F^T + Q``: one 4x4 Cholesky
factor per filter, ``kernels.jitter_factor``, applied to the same standard normals); an
outlier floor in the bearing likelihood (``BearingSensor.outlier_cap``); and re-drawing only
after ``reset_after`` inconsistent steps in a row; and the default ``"rao_blackwellised"``:
the regularised filter whose particles carry the mean of a Gaussian velocity, of variance
``velocity_variance`` shared by a filter's particles, marginalised in predict (``Q`` replaced
by the marginalised step's covariance, ``kernels.rao_blackwellised_factor``; jitter bandwidth
``rao_blackwellised_bandwidth``).

Speed: every pass runs over chunks of environments (about ``CHUNK_PARTICLES`` particles each,
so that a chunk's working set stays in the core's cache), and at large ``B`` the chunks run on
a small thread pool (numpy releases the GIL inside its loops and its generators). A chunk is a
set of whole environments and every operation is row-wise, so the result of environment ``b``
does not depend on ``B``, on the chunking or on the threads. ``advance`` fuses predict, update,
resample and the summaries (entropy, estimate, collision mass) in one pass per chunk; it gives
exactly what the separate calls give. With numba installed the chunks run through the compiled
kernels of ``belief.kernels`` (the same numbers, bit for bit; the numpy passes here are the
reference and the fallback). The float64 sums that the kernels mirror (the weights' total, the
equal-weight mean, the entropy's ``sum c log c``) are ``grid.sequential_sum``: left to right,
an order that ``np.add.accumulate`` defines and a loop repeats, not numpy's pairwise
``add.reduce`` (whose blocking is an implementation detail).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.belief import grid, kernels
from multiseek.belief.grid import sequential_sum
from multiseek.belief.resampling import (
    CUMULATIVE_COUNTS,
    RESAMPLERS,
    cumulative,
    effective_sample_size,
    indices_from_below,
)
from multiseek.config import ScenarioConfig
from multiseek.rng import (
    U32_ANGLE,
    U32_SCALE,
    Generators,
    as_generators,
    raw_words,
    standard_normal_f32,
    uniform,
)
from multiseek.world.motion import TargetMotionModel
from multiseek.world.sensors import INV_TURN, BearingSensor, Sensor

DTYPE = np.float32
# empty stand-ins for the kernels' optional arrays (no offsets to compute, no states to draw)
_NO_SEEKERS = np.empty((0, 0, 3))
_NO_OFFSETS = np.empty((0, 0, 0, 0), dtype=np.float32)
_NO_STATES = np.empty(0, dtype=np.uint64)
_NO_WORDS = np.empty((0, 0), dtype=np.uint64)
_NO_WEIGHTS = np.empty((0, 0, 0))
#: the scratch arrays that ``kernels.bearing_step`` takes, in its order
_STEP_BUFFERS = (
    "radius",
    "angle",
    "cosine",
    "north",
    "east",
    "bearing",
    "log_weights",
    "peak",
    "bad",
    "uniforms",
)
#: particles per chunk of environments (a chunk is at least one environment)
CHUNK_PARTICLES = int(os.environ.get("MULTISEEK_CHUNK_PARTICLES", 32768))
_threads = int(os.environ.get("MULTISEEK_THREADS", min(os.cpu_count() or 1, 8)))
_pool: ThreadPoolExecutor | None = None
#: lowest relative log-weight before exp (the smallest normal float32 is e^-87.3, float64 e^-708)
LOG_FLOOR: dict[type, np.floating] = {
    np.float32: np.float32(-87.0),
    np.float64: np.float64(-700.0),
}
#: one step's readings: bearings ``z (B, S, T)`` (radians), the seekers ``(B, S, 3)`` that
#: took them (metres, heading), and the sensor that models them
Readings = tuple[Floats, Floats, Sensor]
#: ``Readings`` as the kernels' bearing path takes them: ``z`` and seekers contiguous float64
BearingReadings = tuple[NDArray[np.float64], NDArray[np.float64], BearingSensor]


def get_num_threads() -> int:
    """Threads for the chunks of a large batch (``MULTISEEK_THREADS``, default
    ``min(cores, 8)``; ``set_num_threads`` changes it)."""
    return _threads


def set_num_threads(count: int) -> None:
    """Threads for the chunks of a large batch (1: everything on the calling thread). The
    results do not depend on it."""
    global _threads, _pool
    if count < 1:
        raise ValueError(f"thread count must be positive, got {count}")
    _threads = int(count)
    if _pool is not None:
        _pool.shutdown(wait=True)
        _pool = None


def run_chunks(fn: Callable[[int, int], None], spans: list[tuple[int, int]]) -> None:
    """``fn(lo, hi)`` for every chunk of environments, on the pool when there are several."""
    global _pool
    if len(spans) == 1 or _threads == 1:
        for lo, hi in spans:
            fn(lo, hi)
        return
    if _pool is None:
        _pool = ThreadPoolExecutor(max_workers=_threads, thread_name_prefix="multiseek")
    for future in [_pool.submit(fn, lo, hi) for lo, hi in spans]:
        future.result()


class ParticleBelief:
    """Particle filters for ``B`` environments x ``T`` targets, ``N`` particles each."""

    def __init__(self, config: ScenarioConfig, batch_size: int) -> None:
        self.config = config
        self.batch_size = batch_size
        b, t, n = batch_size, config.n_targets, config.n_particles
        self.state = np.zeros((4, b, t, n), dtype=DTYPE)  # component-major storage
        self._spare = np.zeros_like(self.state)  # the resampler writes here, then they swap
        self._weights = np.full((b, t, n), 1.0 / n)
        self._weights_stale = False  # True: uniform_weights holds but _weights is not 1/N yet
        self.uniform_weights = True
        self.reset_flags = np.zeros((b, t), dtype=bool)
        #: the velocity marginalised: each particle's velocity entries are the mean of its
        #: Gaussian velocity, of variance ``velocity_variance`` (``particle_filter=
        #: "rao_blackwellised"``; ``kernels.rao_blackwellised_factor``)
        self.rao_blackwellised = config.particle_filter == "rao_blackwellised"
        regularised = config.particle_filter != "bootstrap"  # the jitter, floor and streaks
        #: consecutive inconsistent steps of each filter (re-drawn at ``reset_after``)
        self._streak = np.zeros((b, t), dtype=np.int64)
        self._reset_after = config.reset_after if regularised else 1
        self._outlier_probability = config.outlier_probability if regularised else 0.0
        # the jitter: Musso's kernel N(0, h^2 C) of the particle covariance C before predict,
        # h = bandwidth h_opt(N, d = 4), folded into the predict noise (kernels.jitter_factor)
        bandwidth = (
            config.rao_blackwellised_bandwidth
            if self.rao_blackwellised
            else config.regularisation_bandwidth
        )
        self._jitter_h2 = (bandwidth * musso_bandwidth(n)) ** 2 if regularised else 0.0
        self._resample = RESAMPLERS[config.resampler]
        self._counts = CUMULATIVE_COUNTS.get(config.resampler)
        #: the target motion the filter assumes (transition, noise, prior, walls)
        self.motion = TargetMotionModel.from_config(config)
        # velocity noise of each slot (manoeuvring slots with motion_model="manoeuvre")
        self._velocity_sigma = self.motion.velocity_noise_per_slot(n)
        sigma32 = self._velocity_sigma.astype(DTYPE)
        self._velocity_sigma32: NDArray[np.float32] | np.float32 = (
            DTYPE(sigma32[0]) if np.all(sigma32 == sigma32[0]) else sigma32
        )
        self._velocity_sigma_row = np.ascontiguousarray(sigma32)  # (N,), for the kernels
        # the jitter's velocity-noise classes: variances (C,) (m/s)^2 and each slot's class (N,)
        sigmas, slot_class = np.unique(self._velocity_sigma, return_inverse=True)
        self._class_velocity_variance = np.ascontiguousarray(sigmas.astype(np.float64) ** 2)
        self._slot_class = np.ascontiguousarray(slot_class.reshape(-1), dtype=np.int64)
        self._position_variance = float(config.position_noise) ** 2
        #: the Rao-Blackwellised filter's velocity variance (m/s)^2 per axis ``(B, T, C)``, one
        #: per filter and velocity-noise class (shared by its particles; ``(0, 0, 0)`` for the
        #: other filters); it starts at the prior's, ``prior_velocity^2 / 3``
        self._initial_velocity_variance = float(self.motion.prior_covariance()[2, 2])
        shape = (b, t, len(sigmas)) if self.rao_blackwellised else (0, 0, 0)
        self.velocity_variance = np.full(shape, self._initial_velocity_variance)
        self._outlier_cache: tuple[Any, tuple[float, float]] = (None, (math.inf, 0.0))
        self._calls_cache: tuple[list[np.random.Generator], Any] = ([], None)
        self._chunk_buffers: dict[tuple[int, int], dict[str, NDArray[Any]]] = {}
        self._spread_buffers: dict[tuple[int, int], NDArray[np.float64]] = {}
        self._residual_cache: tuple[Any, tuple[np.floating, ...]] = (None, ())
        # the kernels' float32 constants: the motion model's and the grid's
        self._constants32 = {
            **self.motion.kernel_constants(),
            "bin_scale": DTYPE(config.entropy_bins / config.area_size),
        }
        # the predict kernel's noise terms (h2 = 0: the bootstrap filter's noise) and walls
        self._kernel_noise = (
            self._constants32["position_noise"],
            self._velocity_sigma_row,
            self._jitter_h2,
            self._position_variance,
            self._class_velocity_variance,
        )
        #: the Rao-Blackwellised filter's box margin (standard deviations of its velocity;
        #: ``rao_blackwellised_box_margin``, 0 for the other filters)
        self._box_margin = config.rao_blackwellised_box_margin if self.rao_blackwellised else 0.0
        self._kernel_walls = (
            self._constants32["prior_velocity"],
            self._constants32["area_size"],
            float(self._box_margin),
        )
        self._cached: dict[str, NDArray[np.float64]] = {}
        #: the position spread is computed in ``advance``'s chunks, on the pool's threads (the
        #: ``rich`` observations read it every step)
        self.eager_spread = config.obs_mode == "rich"
        per_env = max(t * n, 1)
        # chunks of at least CHUNK_PARTICLES particles, and no more chunks than threads: each
        # chunk's many numpy calls hold the GIL between loops, so more, smaller chunks than
        # threads only add Python overhead (measured: 16-env chunks 7.5k, 2 chunks 10.2k
        # env-steps/s at B = 256 on 2 cores)
        step = max(1, CHUNK_PARTICLES // per_env, -(-b // max(_threads, 1)))
        self._spans = [(lo, min(lo + step, b)) for lo in range(0, b, step)]

    # ---------------------------------------------------------------- weights
    @property
    def weights(self) -> NDArray[np.float64]:
        """Normalised weights ``(B, T, N)`` float64 (``1 / N`` each after a resample)."""
        self._fill_stale_weights()
        return self._weights

    @weights.setter
    def weights(self, value: Floats) -> None:
        self._weights = np.array(value, dtype=np.float64)
        self._weights_stale = False

    def _fill_stale_weights(self) -> None:
        """Write ``1 / N`` into the weight array where a resample left it stale (the weights
        are uniform, ``_set_uniform``, but the array was not filled yet)."""
        if self._weights_stale:
            self._weights.fill(1.0 / self.config.n_particles)
            self._weights_stale = False

    def _set_uniform(self) -> None:
        self.uniform_weights = True
        self._weights_stale = True

    @property
    def particles(self) -> NDArray[np.float32]:
        """The particles as a ``(B, T, N, 4)`` view of the component-major storage."""
        return self.state.transpose(1, 2, 3, 0)

    # ------------------------------------------------------------------ prior
    def prior(self, rng: np.random.Generator, count: int) -> NDArray[np.float32]:
        """``(count, 4)`` particles from the prior (``TargetMotionModel.sample_prior``):
        positions uniform over the area, velocities uniform in ``[-prior_velocity,
        prior_velocity]`` per axis."""
        return self.motion.sample_prior(rng, count)

    def initialize(self, rngs: Generators, env_ids: Sequence[int] | None = None) -> None:
        """Reset the filters of ``env_ids`` (all if None) to the prior; ``rngs[i]`` serves
        ``env_ids[i]``."""
        ids = range(self.batch_size) if env_ids is None else env_ids
        n, t = self.config.n_particles, self.config.n_targets
        weights = self.weights
        for rng, b in zip(rngs, ids, strict=True):
            for j in range(t):
                self.state[:, b, j] = self.prior(rng, n).T
            weights[b] = 1.0 / n
            self.reset_flags[b] = False
            self._streak[b] = 0
        self._restart_velocity_variance(ids)
        self._cached.clear()

    def _restart_velocity_variance(self, env_ids: Any, targets: Any = slice(None)) -> None:
        """The Rao-Blackwellised filters of ``env_ids`` (and ``targets``) back at the prior's
        velocity variance (at a reset or a re-draw; nothing for the other filters)."""
        if self.rao_blackwellised:
            self.velocity_variance[env_ids, targets] = self._initial_velocity_variance

    # ------------------------------------------------------------ chunk kernels
    def _predict_chunk(
        self, lo: int, hi: int, rngs: Generators, dt: float, calls: Any = None
    ) -> None:
        p = self.state[:, lo:hi]
        if kernels.enabled():
            self._predict_compiled(lo, hi, rngs, dt, calls)
            return
        noise = standard_normal_f32(rngs, (4, *p.shape[2:])).transpose(1, 0, 2, 3)
        if self._jitter_h2 > 0.0 or self.rao_blackwellised:
            weights = None if self.uniform_weights else self.weights[lo:hi]
            variance = self.velocity_variance[lo:hi] if self.rao_blackwellised else None
            noise = self._jittered_noise(p, noise, dt, weights, variance)
            self.motion.predict_with_noise(p, noise, dt, self.velocity_bound(variance))
            return
        self.motion.predict(p, noise, dt, self._velocity_sigma32)

    def velocity_bound(self, variance: NDArray[np.float64] | None) -> NDArray[np.float32] | None:
        """The bound ``(c, T, N)`` float32 (m/s) of each particle's velocity mean, from the
        velocity ``variance (c, T, C)`` after the step: ``max(prior_velocity - margin sqrt(p),
        0)`` per slot's class (the kernel's numbers: float64, then float32); None where the
        means are clipped at ``prior_velocity`` (no margin, or not the Rao-Blackwellised
        filter)."""
        if variance is None or self._box_margin == 0.0:
            return None
        vmax = np.float64(self._constants32["prior_velocity"])
        edge = np.maximum(vmax - self._box_margin * np.sqrt(variance), 0.0).astype(DTYPE)
        return np.ascontiguousarray(edge[..., self._slot_class])

    def _jittered_noise(
        self,
        p: NDArray[np.float32],
        noise: NDArray[np.float32],
        dt: float,
        weights: NDArray[np.float64] | None,
        variance: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float32]:
        """The regularised filter's additive noise ``L e (4, c, T, N)`` float32 of one predict
        step of particles ``p (4, c, T, N)`` for standard normals ``noise`` (same shape):
        ``L`` the Cholesky factor of ``F h^2 C F^T + Q`` per filter and velocity-noise class
        (``kernels.jitter_factor``), ``C`` the (``weights``-weighted) covariance of every
        ``stride``-th particle, sums in slot order (the numpy reference of
        ``kernels._predict``). With the chunk's velocity ``variance (c, T, C)`` (the
        Rao-Blackwellised filter) ``Q`` is its marginalised step and ``variance`` advances by
        one step in place (``kernels.rao_blackwellised_factor``)."""
        stride = max(1, p.shape[-1] // kernels.MOMENT_SAMPLES)
        x = p[..., ::stride].astype(np.float64)  # (4, c, T, K)
        scale: NDArray[np.float64] | np.float64
        if weights is None:
            w = None
            scale = np.float64(x.shape[-1])
            mean = np.cumsum(x, axis=-1)[..., -1] / scale
        else:
            w = weights[..., ::stride]
            scale = np.cumsum(w, axis=-1)[..., -1]
            mean = np.cumsum(w * x, axis=-1)[..., -1] / scale
        d = x - mean[..., None]
        moments = []
        for k in range(4):
            wd = d[k] if w is None else w * d[k]
            for m in range(k, 4):
                moments.append((np.cumsum(wd * d[m], axis=-1)[..., -1] / scale)[..., None])
        factor = self._noise_factor(moments, float(DTYPE(dt)), variance)  # 10 entries (c, T, C)
        classes = len(self._class_velocity_variance)
        shape = (*p.shape[1:-1], classes)
        f = [
            (l32[..., :1] if classes == 1 else l32[..., self._slot_class])
            for l32 in (np.broadcast_to(np.asarray(e, dtype=DTYPE), shape) for e in factor)
        ]
        e0, e1, e2, e3 = noise
        out = np.empty_like(noise)
        out[0] = f[0] * e0
        out[1] = f[1] * e0 + f[2] * e1
        out[2] = (f[3] * e0 + f[4] * e1) + f[5] * e2
        out[3] = ((f[6] * e0 + f[7] * e1) + f[8] * e2) + f[9] * e3
        return out

    def _noise_factor(
        self, moments: Any, dt: float, variance: NDArray[np.float64] | None
    ) -> tuple[Any, ...]:
        """The 10 entries of the predict noise's Cholesky factor from the particle moments
        (``(c, T, 1)`` arrays): ``kernels.jitter_factor``, or with the chunk's velocity
        ``variance (c, T, C)`` ``kernels.rao_blackwellised_factor`` (``variance`` advanced
        in place). The numpy and the torch reference (the kernel computes the same).
        ``moments`` go to the compiled functions as a tuple (numba deprecates lists)."""
        moments = tuple(moments)
        if variance is None:
            return kernels.jitter_factor(
                moments,
                self._jitter_h2,
                dt,
                self._position_variance,
                self._class_velocity_variance,
            )
        if self._jitter_h2 == 0.0:  # as the kernel: no moments without a jitter
            moments = tuple(np.zeros_like(m) for m in moments)
        factor, variance[...] = kernels.rao_blackwellised_factor(
            moments,
            self._jitter_h2,
            dt,
            self._position_variance,
            self._class_velocity_variance,
            variance,
        )
        return factor

    def _predict_compiled(
        self,
        lo: int,
        hi: int,
        rngs: Generators,
        dt: float,
        calls: Any = None,
        seekers: NDArray[np.float64] | None = None,
    ) -> None:
        """``_predict_chunk`` by the kernels: the same draws (``standard_normal_f32``'s words,
        with numpy's ``log``/``cos``/``sin``) and the same arithmetic. ``calls``: the chunk's
        ``kernels.bit_generator_calls`` when known; with ``seekers (B, S, 3)`` also the
        offsets of the bearing likelihood, into the chunk's ``north``/``east`` buffers."""
        k = kernels.get()
        buf = self._scratch(lo, hi, None if seekers is None else seekers.shape[1])
        radius, angle, cosine = buf["radius"], buf["angle"], buf["cosine"]
        half = radius.shape[1]
        calls = calls or kernels.bit_generator_calls(rngs)
        if calls is None:
            words, address, states = raw_words(rngs, half), np.uint64(0), _NO_STATES
        else:  # random_raw's words, drawn and converted in one pass
            words, address, states = _NO_WORDS, calls[0], calls[2]
        k["box_muller_inputs"](words, address, states, radius, angle, U32_SCALE, U32_ANGLE)
        sine = kernels.box_muller_transcendentals(radius, angle, cosine)
        if seekers is None:
            seekers, offsets = _NO_SEEKERS, (_NO_OFFSETS, _NO_OFFSETS)
        else:
            offsets = (buf["north"], buf["east"])
        k["predict"](
            self.state,
            (radius, cosine, sine),
            lo,
            hi,
            DTYPE(dt),
            self._kernel_noise,
            self._slot_class,
            _NO_WEIGHTS if self.uniform_weights else self.weights,
            self._kernel_walls,
            seekers,
            offsets,
            self.velocity_variance,
        )

    def _scratch(self, lo: int, hi: int, n_seekers: int | None = None) -> dict[str, NDArray[Any]]:
        """Scratch arrays of the kernels for the chunk ``lo:hi`` (made once, reused), the
        bearing offsets' for ``n_seekers`` seekers (default ``config.n_seekers``; a standalone
        filter may be given readings from any number of seekers)."""
        buf = self._chunk_buffers.get((lo, hi))
        if buf is not None and n_seekers is not None and buf["north"].shape[1] != n_seekers:
            shape = (hi - lo, n_seekers, *buf["north"].shape[2:])
            for name in ("north", "east", "bearing"):
                buf[name] = np.empty(shape, dtype=DTYPE)
        if buf is None:
            c = self.config
            m, t, n = hi - lo, c.n_targets, c.n_particles
            s = c.n_seekers if n_seekers is None else n_seekers
            per_row = self._counts[1] if self._counts is not None else None
            buf = {
                "radius": np.empty((m, 2 * t * n), dtype=DTYPE),
                "angle": np.empty((m, 2 * t * n), dtype=DTYPE),
                "cosine": np.empty((m, 2 * t * n), dtype=DTYPE),
                "north": np.empty((m, s, t, n), dtype=DTYPE),
                "east": np.empty((m, s, t, n), dtype=DTYPE),
                "bearing": np.empty((m, s, t, n), dtype=DTYPE),
                "log_weights": np.empty((m, t, n), dtype=DTYPE),
                "peak": np.empty((m, t), dtype=DTYPE),
                "bad": np.empty((m, t), dtype=bool),
                "uniforms": np.empty((m, t, per_row or n)),
            }
            self._chunk_buffers[(lo, hi)] = buf
        return buf

    def _update_chunk(self, lo: int, hi: int, ll: Floats, peak: Floats) -> None:
        """Normalised weights of environments ``lo:hi`` from their log-weights and maxima
        (``_log_weights_chunk``)."""
        ll -= peak[..., None]
        # floor the relative log-weights where exp would give denormals (about 15x slower to
        # compute): a particle e^87 less likely than the best keeps e^-87 (total < 1e-34)
        np.maximum(ll, LOG_FLOOR[ll.dtype.type], out=ll)
        w = np.exp(ll, out=ll)
        total = sequential_sum(w, keepdims=True)
        np.divide(w, total, out=self._weights[lo:hi])

    def _log_weights_chunk(
        self, lo: int, hi: int, rngs: Generators, readings: Readings
    ) -> tuple[Floats, Floats]:
        """Log-weights ``(hi - lo, T, N)`` of environments ``lo:hi`` (``rngs`` theirs, the
        step's ``readings`` of every environment) and their row maxima (filters whose reading
        is impossible re-drawn from the prior, flagged)."""
        z, seekers, sensor = readings
        z, seekers = z[lo:hi], seekers[lo:hi]
        particles = self.particles[lo:hi]
        ll, gate = self._readings_log_likelihood(sensor, z, seekers, particles)
        peak = ll.max(axis=-1)
        bad = ~np.isfinite(peak) | (peak < gate)  # the reading is impossible under every particle
        if self._w() is not None:
            with np.errstate(divide="ignore"):
                ll = ll + np.log(self.weights[lo:hi])
            peak = ll.max(axis=-1)
            bad |= ~np.isfinite(peak)  # or under every particle that has weight
        bad = self._confirmed(lo, hi, bad, peak)
        self.reset_flags[lo:hi] = bad
        if bad.any():
            peak = self._redraw_impossible(lo, rngs, readings, ll, bad)
        return ll, peak

    def _outlier_terms(self, sensor: Sensor, n_seekers: int) -> tuple[float, float]:
        """``(cap, gate)`` of the likelihood for ``n_seekers`` readings of ``sensor``: the
        outlier floor's cap on each bearing reading's squared scaled residual
        (``BearingSensor.outlier_cap``; ``inf`` for the bootstrap filter and other sensors)
        and the log-likelihood under which every particle finds the readings inconsistent."""
        key, terms = self._outlier_cache
        if key != (sensor, n_seekers):
            if self._outlier_probability > 0.0 and isinstance(sensor, BearingSensor):
                cap = sensor.outlier_cap(self._outlier_probability)
                terms = (cap, float(sensor.outlier_gate(n_seekers, cap, DTYPE)))
            else:
                terms = (math.inf, sensor.gate_log_likelihood * n_seekers)
            self._outlier_cache = ((sensor, n_seekers), terms)
        return terms

    def _readings_log_likelihood(
        self, sensor: Sensor, z: Floats, seekers: Floats, particles: NDArray[np.float32]
    ) -> tuple[Floats, Any]:
        """The log-likelihood ``(c, T, N)`` of readings ``z (c, S, T)`` and the gate under which
        a filter's readings are impossible (a number, or ``(c, T)`` per filter). A reading that
        is not finite is missing: it adds nothing, and the gate is that of the filter's count
        of readings (none: no information, never impossible), as the EKF skips it."""
        finite = np.isfinite(z)
        if finite.all():
            cap, gate = self._outlier_terms(sensor, seekers.shape[1])
            return self._log_likelihood(sensor, z, seekers, particles, cap), gate
        cap = self._outlier_terms(sensor, 1)[0]  # the cap of one reading, whatever the count
        ll = np.zeros(particles.shape[:-1], dtype=particles.dtype)
        for k in range(z.shape[1]):  # one seeker's readings at a time, the missing ones zero
            present = finite[:, k : k + 1]
            term = self._log_likelihood(
                sensor,
                np.where(present, z[:, k : k + 1], 0.0),
                seekers[:, k : k + 1],
                particles,
                cap,
            )
            ll += np.where(present[:, 0, :, None], term, 0.0).astype(ll.dtype)
        return ll, self._gates_of_counts(sensor, finite.sum(axis=1))

    def _gates_of_counts(self, sensor: Sensor, counts: NDArray[np.integer]) -> NDArray[np.float64]:
        """The gate ``(c, T)`` of each filter for its count ``counts (c, T)`` of finite
        readings (``_outlier_terms``; no reading: ``-inf``, never impossible)."""
        gate = np.full(counts.shape, -math.inf)
        for n in np.unique(counts):
            if n:
                gate[counts == n] = self._outlier_terms(sensor, int(n))[1]
        return gate

    @staticmethod
    def _log_likelihood(
        sensor: Sensor, z: Floats, seekers: Floats, particles: NDArray[np.float32], cap: float
    ) -> Floats:
        """``sensor.log_likelihood``, with the outlier floor's ``cap`` where it has one."""
        if cap == math.inf:
            return sensor.log_likelihood(z, seekers, particles)
        assert isinstance(sensor, BearingSensor)
        return sensor.log_likelihood(z, seekers, particles, outlier_cap=cap)

    def _confirmed(
        self, lo: int, hi: int, bad: NDArray[np.bool_], peak: Floats
    ) -> NDArray[np.bool_]:
        """The filters of environments ``lo:hi`` to re-draw: inconsistent (``bad (c, T)``)
        ``reset_after`` steps in a row, or whose log-weights are not finite; the bootstrap
        filter re-draws at once (``bad`` itself)."""
        if self._reset_after == 1:
            return bad
        streak = self._streak[lo:hi]
        streak[...] = np.where(bad, streak + 1, 0)
        redraw = bad & ((streak >= self._reset_after) | ~np.isfinite(peak))
        streak[redraw] = 0
        return redraw

    def _redraw_impossible(
        self, lo: int, rngs: Generators, readings: Readings, ll: Floats, bad: NDArray[np.bool_]
    ) -> Floats:
        """Re-draw from the prior the filters ``bad (c, T)`` of environments ``lo:lo + c``
        (``rngs`` theirs, the step's ``readings`` of every environment) and their rows of the
        log-weights ``ll`` (0 where the reading stays impossible); returns the new row maxima."""
        z, seekers, sensor = readings
        particles = self.particles[lo : lo + ll.shape[0]]
        for b, j in zip(*np.nonzero(bad), strict=True):
            self.state[:, lo + b, j] = self.prior(rngs[b], self.config.n_particles).T
            self._restart_velocity_variance(lo + b, j)
            row = self._readings_log_likelihood(
                sensor,
                z[lo + b : lo + b + 1, :, j : j + 1],
                seekers[lo + b : lo + b + 1],
                particles[b : b + 1, j : j + 1],
            )[0][0, 0]
            ll[b, j] = row if np.isfinite(row).any() else 0.0
        return cast("Floats", ll.max(axis=-1))

    def _resample_chunk(self, lo: int, hi: int, rngs: Generators) -> None:
        """Resample environments ``lo:hi`` from ``state`` into ``_spare``."""
        self._gather_chunk(lo, hi, self._ancestors(lo, hi, rngs))

    def _ancestors(self, lo: int, hi: int, rngs: Generators) -> NDArray[np.int64]:
        """The resampler's indices ``(hi - lo, T, N)`` of environments ``lo:hi``: the particle
        each new slot copies."""
        w = self._weights[lo:hi]
        if self._counts is not None:
            below_fn, per_row = self._counts
            u = uniform(rngs, (*w.shape[1:-1], per_row or w.shape[-1]))
            return indices_from_below(below_fn(cumulative(w), u))
        return self._resample(w, rngs)

    def _gather_chunk(self, lo: int, hi: int, idx: NDArray[np.int64]) -> None:
        """Copy the particles ``idx (hi - lo, T, N)`` of environments ``lo:hi`` from ``state``
        into ``_spare``."""
        c, t, n = idx.shape
        rows = idx.reshape(c * t, n)
        if c * t > 1:
            rows += np.arange(0, c * t * n, n, dtype=np.int64)[:, None]
        flat = rows.reshape(-1)
        src = self.state[:, lo:hi].reshape(4, -1)
        if hi - lo == self.batch_size:
            np.take(src, flat, axis=1, out=self._spare.reshape(4, -1), mode="clip")
        else:
            for k in range(4):
                np.take(src[k], flat, out=self._spare[k, lo:hi].reshape(-1), mode="clip")

    def _spans_for(self, rngs: Generators) -> list[tuple[int, int]]:
        if len(rngs) != self.batch_size:
            raise ValueError(f"expected {self.batch_size} generators, got {len(rngs)}")
        return self._spans

    def _ensure_spare(self) -> None:
        if self._spare.shape != self.state.shape or self._spare is self.state:
            self._spare = np.empty_like(self.state)

    # ---------------------------------------------------------------- predict
    def predict(self, rngs: Generators, dt: float) -> None:
        """Propagate one step of ``dt``. The bootstrap filter (``particle_filter="bootstrap"``,
        the paper's): ``pos += vel dt + N(0, position_noise^2)``, ``vel += N(0, sigma_v^2)``.
        The regularised filter folds Musso's kernel jitter ``N(0, h^2 C)`` (``C`` the particle
        covariance) into that noise: ``F x`` plus ``L e``, ``L`` the Cholesky factor of
        ``F h^2 C F^T + Q`` per filter, from the same four standard normals per particle. The
        Rao-Blackwellised filter (the default) carries the velocity as a Gaussian (the
        particles hold its means; ``velocity_variance``, per axis, is shared by a filter's
        particles): ``Q`` becomes the marginalised step's covariance, and the variance advances
        one step here. In every filter
        velocities are clipped and positions reflected at the walls (velocity flipped there).
        The recursions are in docs/belief.md."""
        rngs = as_generators(rngs, self.batch_size)
        if kernels.enabled():  # probed once, here rather than on the pool's threads
            kernels.transcendentals_match_numpy()
        run_chunks(
            lambda lo, hi: self._predict_chunk(lo, hi, rngs[lo:hi], dt), self._spans_for(rngs)
        )
        self._cached.clear()

    # ----------------------------------------------------------------- update
    def update(
        self, rngs: Generators, z: Floats, seekers: Floats, sensor: Sensor
    ) -> NDArray[np.bool_]:
        """Weight by ``log p(z | particle)`` for readings ``z (B, S, T)`` from seekers
        ``(B, S, 3)``; a reading that is not finite (NaN: not taken) is skipped. Returns the
        ``(B, T)`` flags of filters re-initialised because the readings were impossible under
        every particle (``reset_after`` steps in a row)."""
        return self._weigh(as_generators(rngs, self.batch_size), (z, seekers, sensor))

    def _weigh(self, rngs: list[np.random.Generator], readings: Readings) -> NDArray[np.bool_]:
        """``update`` on the normalised generators (numpy or kernels)."""
        self._prepare_update()
        run_chunks(
            lambda lo, hi: self._update_chunk(
                lo, hi, *self._log_weights_chunk(lo, hi, rngs[lo:hi], readings)
            ),
            self._spans_for(rngs),
        )
        self.uniform_weights = False
        self._cached.clear()
        return self.reset_flags

    def _prepare_update(self) -> None:
        self.reset_flags = np.zeros((self.batch_size, self.config.n_targets), dtype=bool)
        if not self.uniform_weights:
            self._fill_stale_weights()  # before the chunks read the weight array
        self._weights_stale = False

    def resample(self, rngs: Generators) -> None:
        """Resample every filter (``resample_ess >= 1``) or those whose effective sample size
        is under ``resample_ess * N``; weights become equal."""
        rngs = as_generators(rngs, self.batch_size)
        n = self.config.n_particles
        threshold = self.config.resample_ess
        if threshold >= 1.0:
            self._fill_stale_weights()
            self._ensure_spare()
            run_chunks(
                lambda lo, hi: self._resample_chunk(lo, hi, rngs[lo:hi]), self._spans_for(rngs)
            )
            self.state, self._spare = self._spare, self.state
            self._set_uniform()
        else:
            # environments with a filter under the threshold draw (for all their filters)
            low = effective_sample_size(self.weights) < threshold * n  # (B, T)
            envs = np.nonzero(low.any(axis=1))[0]
            if len(envs):
                w = self.weights[envs]
                idx = self._resample(w, [rngs[b] for b in envs])
                sub = self.state[:, envs]
                c, t = idx.shape[:2]
                flat = (idx + np.arange(0, c * t * n, n).reshape(c, t, 1)).ravel()
                moved = np.take(sub.reshape(4, -1), flat, axis=1).reshape(sub.shape)
                mask = low[envs]
                self.state[:, envs] = np.where(mask[None, ..., None], moved, sub)
                self.weights[envs] = np.where(mask[..., None], 1.0 / n, w)
            self.uniform_weights = bool(np.all(low))
        self._cached.clear()

    # ---------------------------------------------------------------- advance
    def advance(
        self, rngs: Generators, dt: float, z: Floats, seekers: Floats, sensor: Sensor, radius: float
    ) -> NDArray[np.float64]:
        """``predict``, ``update`` and ``resample`` in one pass per chunk, then the summaries;
        returns the mass of each target within ``radius`` of each seeker ``(B, S, T)``.
        Exactly the separate calls (the same draws in the same order per environment)."""
        rngs = as_generators(rngs, self.batch_size)
        # resampling only when the ESS is low, or a reading missing (not finite): separately
        # (count_nonzero: a C call, where ndarray.all() goes through numpy's Python wrapper)
        if self.config.resample_ess < 1.0 or np.count_nonzero(np.isfinite(z)) != np.size(z):
            self.predict(rngs, dt)
            self.update(rngs, z, seekers, sensor)
            self.resample(rngs)
            return self.mass_within(seekers, radius)
        return self._advance_fused(rngs, dt, (z, seekers, sensor), radius)

    def _advance_fused(
        self, rngs: list[np.random.Generator], dt: float, readings: Readings, radius: float
    ) -> NDArray[np.float64]:
        """``advance`` when every step resamples: one pass per chunk (numpy or kernels)."""
        z, seekers, sensor = readings
        spans = self._spans_for(rngs)
        self._prepare_update()
        self._ensure_spare()
        b, t = self.batch_size, self.config.n_targets
        out = {
            "entropy": np.empty((b, t)),
            "mean": np.empty((b, t, 4)),
            "mass": np.empty((b, seekers.shape[1], t)),
        }
        if self.eager_spread:
            out["spread"] = np.empty((b, t, 2))

        compiled = kernels.enabled() and self._counts is not None and self._w() is None
        calls = self._bit_generator_calls(rngs) if compiled else None
        # the whole step in kernels (around numpy's log, cos, sin and exp, and the sensor's
        # arctan2): the bearing sensor and generators the kernels can call
        whole = calls is not None and isinstance(sensor, BearingSensor)
        if compiled:  # the kernels' contiguous inputs, once for every chunk
            seekers32 = np.ascontiguousarray(seekers[..., :2], dtype=DTYPE)
            kernels.transcendentals_match_numpy()  # probed once, not on the pool's threads
        if whole:
            assert isinstance(sensor, BearingSensor)
            readings64: BearingReadings = (
                np.ascontiguousarray(z, dtype=np.float64),
                np.ascontiguousarray(seekers, dtype=np.float64),
                sensor,
            )
            kernels.arctan2_matches_numpy()  # probed once, here rather than on the pool's threads
        # both the compiled arctangent and the ported log/exp/sin/cos: the step in one call
        fused = whole and kernels.arctan2_matches_numpy() and kernels.transcendentals_match_numpy()

        def weigh_and_resample(lo: int, hi: int) -> None:  # into _spare, summaries into out
            r = rngs[lo:hi]
            own = None if calls is None else (calls[0], calls[1], calls[2][lo:hi])
            if fused:
                self._bearing_step_compiled(lo, hi, r, dt, own, readings64, seekers32, radius, out)
                return
            if whole:
                w = self._weigh_bearing_compiled(lo, hi, r, dt, own, readings64)
                self._resample_compiled(lo, hi, r, w, own, seekers32, radius, out)
                return
            self._predict_chunk(lo, hi, r, dt, own)
            if compiled:
                ll, peak = self._log_weights_chunk(lo, hi, r, readings)
                if ll.dtype == DTYPE:
                    kernels.relative_weights(ll, peak, LOG_FLOOR[np.float32])
                    self._resample_compiled(lo, hi, r, ll, own, seekers32, radius, out)
                    return
                self._update_chunk(lo, hi, ll, peak)
            else:
                self._update_chunk(lo, hi, *self._log_weights_chunk(lo, hi, r, readings))
            self._resample_chunk(lo, hi, r)  # into _spare
            _summaries_of(self._spare, lo, hi, self.config, seekers, radius, out)

        def chunk(lo: int, hi: int) -> None:
            weigh_and_resample(lo, hi)
            if self.eager_spread:  # the resampled (equal-weight) particles, while in cache
                deviations = self._spread_buffers.get((lo, hi))
                if deviations is None:
                    deviations = np.empty((2, hi - lo, *self.state.shape[2:]))
                    self._spread_buffers[(lo, hi)] = deviations
                out["spread"][lo:hi] = _equal_weight_spread(self._spare[:, lo:hi], deviations)

        run_chunks(chunk, spans)
        self.state, self._spare = self._spare, self.state
        self._set_uniform()
        self._cached.clear()
        self._cached["entropy"] = out["entropy"]
        self._cached["mean"] = out["mean"]
        if self.eager_spread:
            self._cached["spread"] = out["spread"]
        return out["mass"]

    def _bit_generator_calls(self, rngs: list[np.random.Generator]) -> Any:
        """``kernels.bit_generator_calls(rngs)``, kept while the generators are the same
        objects (held here, so their state addresses stay valid)."""
        held, calls = self._calls_cache
        if held != rngs:  # list equality of Generators is identity (they define no __eq__)
            calls = kernels.bit_generator_calls(rngs)
            self._calls_cache = (list(rngs), calls)
        return calls

    def _weigh_bearing_compiled(
        self, lo: int, hi: int, rngs: Generators, dt: float, calls: Any, readings: BearingReadings
    ) -> NDArray[np.float32]:
        """``_predict_chunk`` then ``_log_weights_chunk`` and ``_update_chunk``'s relative
        weights ``exp(max(ll - peak, floor))`` for the bearing sensor (the step's ``readings``
        of every environment), by the kernels around numpy's ``log``/``cos``/``sin``,
        ``arctan2`` and ``exp``: the same numbers. Returns the chunk's relative weights
        ``(hi - lo, T, N)`` float32 (a reused buffer)."""
        seekers = readings[1]
        buf = self._scratch(lo, hi, seekers.shape[1])
        self._predict_compiled(lo, hi, rngs, dt, calls, seekers)
        # the offsets' absolute bearings, numpy's arctan2 (by the compiled loop where that gives
        # numpy's bits here), into their own buffer: a loop whose output is its input does not
        # vectorise
        kernels.arctan2_f32(buf["east"], buf["north"], out=buf["bearing"])
        return self._bearing_weights(lo, hi, rngs, readings, buf)

    def _bearing_weights(
        self,
        lo: int,
        hi: int,
        rngs: Generators,
        readings: BearingReadings,
        buf: dict[str, NDArray[Any]],
        impossible: int | None = None,
    ) -> NDArray[np.float32]:
        """The rest of ``_weigh_bearing_compiled`` from the offsets' bearings in ``buf`` (the
        scratch arrays of environments ``lo:hi``): the log-weights, the gate and its re-draws,
        the relative weights. ``impossible``: where the log-weights are in ``buf`` already
        (``kernels.bearing_step`` stopped after them), the count of impossible rows."""
        z, seekers, sensor = readings
        ll, peak, bad = buf["log_weights"], buf["peak"], buf["bad"]
        if impossible is None:
            minus_inv_turn, scale, log_norm, gate, cap32 = self._residual_constants(
                sensor, seekers.shape[1]
            )
            impossible = kernels.get()["bearing_log_weights"](
                buf["bearing"],
                z,
                seekers,
                lo,
                minus_inv_turn,
                INV_TURN,
                scale,
                log_norm,
                gate,
                cap32,
                ll,
                peak,
                bad,
            )
        if self._reset_after > 1:
            if impossible:
                bad = self._confirmed(lo, hi, bad, peak)
                impossible = int(bad.any())
            else:
                self._streak[lo:hi] = 0
        self.reset_flags[lo:hi] = bad
        if impossible:
            peak = self._redraw_impossible(lo, rngs, readings, ll, bad)
        return kernels.relative_weights(ll, peak, LOG_FLOOR[np.float32])

    def _residual_constants(self, sensor: BearingSensor, n_seekers: int) -> tuple[Any, ...]:
        """``(minus_inv_turn, scale, log_norm, gate, cap)``, float32, of the bearing
        likelihood's kernel for ``n_seekers`` readings of ``sensor`` (kept while both stay)."""
        key, constants = self._residual_cache
        if key != (sensor, n_seekers):
            key = (sensor, n_seekers)
            cap, gate64 = self._outlier_terms(sensor, n_seekers)
            constants = (
                *sensor.residual_constants(n_seekers, DTYPE),
                DTYPE(gate64),
                DTYPE(cap),
            )
            self._residual_cache = (key, constants)
        return constants

    def _bearing_step_compiled(
        self,
        lo: int,
        hi: int,
        rngs: Generators,
        dt: float,
        calls: Any,
        readings: BearingReadings,
        seekers32: NDArray[np.float32],
        radius: float,
        out: dict[str, NDArray[np.float64]],
    ) -> None:
        """``_weigh_bearing_compiled`` then ``_resample_compiled`` for environments ``lo:hi``
        by ``kernels.bearing_step``, one environment after the other (its arrays stay in the
        cache): the same numbers. An environment where the kernel stops (an offset outside
        its arctangent's domain, an impossible reading) is finished by those methods' parts,
        and the kernel goes on from the next."""
        z, seekers, sensor = readings
        buf = self._scratch(lo, lo + 1, seekers.shape[1])  # one environment's scratch arrays
        arrays = tuple(buf[name] for name in _STEP_BUFFERS)
        motion = (
            DTYPE(dt),
            self._kernel_noise,
            self._slot_class,
            _NO_WEIGHTS if self.uniform_weights else self.weights,
            self._kernel_walls,
            self.velocity_variance,
        )
        minus_inv_turn, scale, log_norm, gate, cap32 = self._residual_constants(
            sensor, seekers.shape[1]
        )
        likelihood = (minus_inv_turn, INV_TURN, scale, log_norm, gate, cap32, LOG_FLOOR[DTYPE])
        summaries = self._resample_summaries(radius, out)
        step = kernels.get()["bearing_step"]
        start = lo
        while start < hi:
            status, stop = step(
                self.state,
                start,
                hi,
                (_NO_WORDS, calls[0], calls[1], calls[2][start - lo :]),
                motion,
                arrays,
                (z, seekers, seekers32),
                likelihood,
                summaries,
            )
            if self._reset_after > 1:
                self._streak[start:stop] = 0  # every reading consistent: no reset flags either
            if status == kernels.STEP_DONE:
                return
            # environment `stop` stopped inside the kernel: its step goes on here
            row = stop - lo
            own = (calls[0], calls[1], calls[2][row : row + 1])
            if status == kernels.STEP_ARCTAN2_DOMAIN:
                kernels.arctan2_outside_domain(buf["east"], buf["north"], buf["bearing"])
                w = self._bearing_weights(stop, stop + 1, rngs[row : row + 1], readings, buf)
            else:
                w = self._bearing_weights(
                    stop, stop + 1, rngs[row : row + 1], readings, buf, impossible=1
                )
            self._resample_compiled(
                stop, stop + 1, rngs[row : row + 1], w, own, seekers32, radius, out, buf
            )
            start = stop + 1

    def _resample_compiled(
        self,
        lo: int,
        hi: int,
        rngs: Generators,
        weights: NDArray[np.float32],
        calls: Any,
        seekers32: NDArray[np.float32],
        radius: float,
        out: dict[str, NDArray[np.float64]],
        buf: dict[str, NDArray[Any]] | None = None,
    ) -> None:
        """``_update_chunk``'s normalisation of the relative ``weights (hi - lo, T, N)``,
        ``_resample_chunk`` and ``_summaries_of`` by the kernel: the same numbers. The
        resampling uniforms are drawn in the kernel when ``calls`` is given (into ``buf``'s,
        by default the chunk's scratch arrays)."""
        assert self._counts is not None
        u = (self._scratch(lo, hi) if buf is None else buf)["uniforms"]
        if calls is None:
            u[...] = uniform(rngs, u.shape[1:])
            address, states = np.uint64(0), _NO_STATES
        else:
            address, states = calls[1], calls[2]
        spare, stratified, *summaries = self._resample_summaries(radius, out)
        kernels.get()["resample"](
            self.state,
            spare,
            weights,
            u,
            lo,
            hi,
            stratified,
            seekers32,
            *summaries,
            address,
            states,
        )

    def _resample_summaries(
        self, radius: float, out: dict[str, NDArray[np.float64]]
    ) -> tuple[Any, ...]:
        """``kernels.resample``'s arguments beside the particles, in its order: ``(spare,
        stratified, radius_sq, bins, bin_scale, count_log_count, log_n, entropy, mean,
        mass)`` (``radius`` metres; the summaries into ``out``'s arrays), which
        ``kernels.bearing_step`` takes as its ``summaries``."""
        c = self.config
        n = c.n_particles
        return (
            self._spare,
            c.resampler == "stratified",
            DTYPE(radius * radius),
            c.entropy_bins,
            self._constants32["bin_scale"],
            grid.count_log_count(n),
            math.log(n),
            out["entropy"],
            out["mean"],
            out["mass"],
        )

    # -------------------------------------------------------------- summaries
    def _equal_weight_shortcuts(self) -> bool:
        """True where every filter has equal weights and the equal-weight shortcuts apply
        (with an ESS threshold the weights are always used, so that a filter's result does not
        depend on whether the others of the batch resampled)."""
        return self.uniform_weights and self.config.resample_ess >= 1.0

    def _w(self) -> NDArray[np.float64] | None:
        """The weights, or None where the equal-weight shortcuts apply."""
        return None if self._equal_weight_shortcuts() else self.weights

    def estimate(self) -> NDArray[np.float64]:
        """Weighted mean ``(B, T, 4)`` of ``[n, e, vn, ve]``: the controller's ``theta_hat``."""
        if "mean" not in self._cached:
            w = self._w()
            if w is None:
                mean = _uniform_mean(self.state).transpose(1, 2, 0)
            else:
                mean = np.einsum("btn,kbtn->btk", w, self.state.astype(np.float64))
            self._cached["mean"] = mean
        return self._cached["mean"]

    def covariance(self) -> NDArray[np.float64]:
        """Weighted covariance ``(B, T, 4, 4)`` (the Rao-Blackwellised filter's: of the mixture,
        the particles' plus their velocity variance on the velocity diagonal)."""
        if "cov" not in self._cached:
            d = self.particles.astype(np.float64) - self.estimate()[:, :, None, :]
            n = self.config.n_particles
            w = self._w()
            w = np.full(d.shape[:-1], 1.0 / n) if w is None else w
            cov = np.einsum("btn,btni,btnj->btij", w, d, d)
            if self.rao_blackwellised:  # each slot's class variance, weighted
                within = np.einsum("btn,btn->bt", w, self.velocity_variance[..., self._slot_class])
                cov[..., 2, 2] += within
                cov[..., 3, 3] += within
            self._cached["cov"] = cov
        return self._cached["cov"]

    def spread(self) -> NDArray[np.float64]:
        """Standard deviation of the position ``(B, T, 2)``, metres."""
        if "spread" not in self._cached:
            w = self._w()
            if w is None:
                self._cached["spread"] = _equal_weight_spread(self.state)
            else:
                d = (
                    self.state[:2].astype(np.float64)
                    - self.estimate()[..., :2].transpose(2, 0, 1)[..., None]
                )
                self._cached["spread"] = np.sqrt(np.einsum("btn,kbtn->btk", w, d * d))
        return self._cached["spread"]

    def entropy(self) -> NDArray[np.float64]:
        """Entropy of the binned belief ``(B, T)``, nats (SPEC 3: 50 x 50 bins)."""
        if "entropy" not in self._cached:
            c = self.config
            self._cached["entropy"] = grid.entropy_unchecked(
                self.particles, self._w(), c.area_size, c.entropy_bins
            )
        return self._cached["entropy"]

    def mass_within(self, points: Floats, radius: float) -> NDArray[np.float64]:
        """Belief mass of each target within ``radius`` of each point ``(B, S, 2+)``:
        ``(B, S, T)`` (the collision penalty ``C_ij`` when the points are the seekers)."""
        return grid.mass_within(self.state, self._w(), points, radius)

    def image(self) -> NDArray[np.float32]:
        """The belief image ``(B, T, bins, bins)`` in ``[0, 1]``."""
        c = self.config
        return grid.belief_image(self.particles, self._w(), c.area_size, c.entropy_bins)


def musso_bandwidth(n_particles: int, dimension: int = 4) -> float:
    """Musso's optimal kernel bandwidth for ``n_particles`` in ``dimension`` dims (Gaussian
    kernel): ``(4 / (d + 2))^(1 / (d + 4)) N^(-1 / (d + 4))``, in units of the particle
    covariance's square root."""
    d = dimension
    return float((4 / (d + 2)) ** (1 / (d + 4)) * n_particles ** (-1 / (d + 4)))


def _equal_weight_spread(
    state: NDArray[np.float32], deviations: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """The position standard deviation ``(c, T, 2)`` (metres) of equal-weight particles
    ``state (4, c, T, N)``: ``ndarray.var(axis=-1, dtype=float64)``'s own passes (the sum,
    the division by N, the deviations squared, their sum and division), row by row, the
    float64 deviations written into ``deviations (2, c, T, N)`` when given (no 8-byte-per-
    particle temporary to allocate on each call). A row's figure does not depend on the rows
    beside it, so chunks of environments give the whole batch's."""
    position = state[:2]
    n = position.shape[-1]
    mean = np.add.reduce(position, axis=-1, dtype=np.float64, keepdims=True)
    np.true_divide(mean, n, out=mean, casting="unsafe")
    squares = np.subtract(position, mean, out=deviations)
    np.square(squares, out=squares)
    var = np.add.reduce(squares, axis=-1, dtype=np.float64)
    np.true_divide(var, n, out=var, casting="unsafe")
    return cast("NDArray[np.float64]", np.sqrt(var.transpose(1, 2, 0)))


def _summaries_of(
    state: NDArray[np.float32],
    lo: int,
    hi: int,
    c: ScenarioConfig,
    points: Floats,
    radius: float,
    out: dict[str, NDArray[np.float64]],
) -> None:
    """Entropy, mean and mass within ``radius`` of ``points`` of environments ``lo:hi`` of the
    component-major ``state`` (equal weights), written into ``out``."""
    p = state[:, lo:hi]
    positions = p.transpose(1, 2, 3, 0)[..., :2]
    out["entropy"][lo:hi] = grid.entropy_unchecked(positions, None, c.area_size, c.entropy_bins)
    out["mean"][lo:hi] = _uniform_mean(p).transpose(1, 2, 0)
    out["mass"][lo:hi] = grid.mass_within(p, None, points[lo:hi], radius)


def _uniform_mean(state: NDArray[np.float32]) -> NDArray[np.float64]:
    """Mean over the particles of component-major ``state (4, B, T, N)``: ``(4, B, T)``
    (float64 sums in particle order, ``sequential_sum``)."""
    total = sequential_sum(state)
    return np.true_divide(total, state.shape[-1], out=total)
