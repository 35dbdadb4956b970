"""The particle filter on torch (``ScenarioConfig.backend="torch"``), on the CPU or a CUDA device.

The model is ``belief.particle.ParticleBelief``'s (SPEC 3), and so is the storage: particles
component-major ``(4, B, T, N)`` float32 (``[n, e, vn, ve]``, metres and m/s), here a torch
tensor on ``config.device``. The hot path (``advance``: predict, weight, resample, then the
entropy, mean and collision mass of the equal-weight belief) runs in torch; the sensor's
likelihood is its ``log_likelihood_torch``. Everything else (weighted summaries, covariance,
the belief image) is the numpy class's own code over a host view of the particles (on the CPU
the numpy array and the tensor share memory; on CUDA a copy made when asked for).
``tests/test_torch_backend.py`` checks every torch kernel against its numpy twin on the same
inputs and the two backends against each other in distribution.

Randomness: the prior (at reset and at a re-initialisation) is drawn from the environments'
numpy generators exactly as the numpy backend draws it, so both backends start from the same
particles. The process noise and the resampling uniforms come from one ``torch.Generator`` per
chunk of environments, seeded from those generators at reset. The same seed, batch size,
device and thread count give the same episode bit for bit; the draws are not the numpy
backend's, so episodes agree with it in distribution, not number for number.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, cast

import numpy as np
import torch
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.belief import grid, kernels
from multiseek.belief.particle import LOG_FLOOR, ParticleBelief, Readings, run_chunks
from multiseek.config import ScenarioConfig
from multiseek.rng import Generators, as_generators


def _seed_from(words: Sequence[int]) -> int:
    """A 63-bit torch seed from integers (numpy's SeedSequence mixing)."""
    state = np.random.SeedSequence([int(w) for w in words]).generate_state(2, np.uint32)
    return (int(state[0]) << 31) ^ int(state[1])


def stratified_below(cum: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """``resampling.stratified_below`` in torch: cumulative counts ``(..., N)`` of positions
    ``(k + u_k) / N`` strictly below ``cum (..., N)`` (normalised, last entry 1)."""
    n = cum.shape[-1]
    scaled = cum * n
    k = scaled.long().clamp_(max=n - 1)
    below = k + (torch.gather(u, -1, k) < scaled - k)
    below[..., -1] = n
    return below


def systematic_below(cum: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """``resampling.systematic_below`` in torch: one offset ``u (..., 1)`` per row."""
    n = cum.shape[-1]
    below = torch.ceil(cum * n - u).long().clamp_(0, n)
    below[..., -1] = n
    return below


def indices_from_below(below: torch.Tensor) -> torch.Tensor:
    """``resampling.indices_from_below`` in torch: position ``k`` takes the first particle
    ``i`` with ``below_i > k``, i.e. ``#{i: below_i <= k}`` (a scatter and a cumsum)."""
    n = below.shape[-1]
    marks = torch.zeros((*below.shape[:-1], n + 1), dtype=torch.int64, device=below.device)
    marks.scatter_add_(-1, below, torch.ones_like(below))
    return torch.cumsum(marks[..., :n], dim=-1)


def cumulative(weights: torch.Tensor) -> torch.Tensor:
    """``resampling.cumulative`` in torch: normalised cumulative weights ``(..., N)`` float64
    (last entry exactly 1) of weights that need not sum to 1."""
    cum = torch.cumsum(weights, dim=-1, dtype=torch.float64)
    cum /= cum[..., -1:].clone()
    cum[..., -1] = 1.0
    return cum


def resample_indices(resampler: str, cum: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Indices ``(..., N)`` of ``resampler`` (stratified, systematic, multinomial) for the
    normalised cumulative weights ``cum (..., N)`` and uniforms ``u`` (``(..., 1)`` for
    systematic, ``(..., N)`` otherwise): the numpy resamplers' indices for the same uniforms."""
    if resampler == "multinomial":
        return torch.searchsorted(cum, u).clamp_(max=cum.shape[-1] - 1)
    if resampler == "systematic":
        return indices_from_below(systematic_below(cum, u))
    return indices_from_below(stratified_below(cum, u))


def grid_entropy(
    north: torch.Tensor,
    east: torch.Tensor,
    area: float,
    bins: int,
    count_log_count: torch.Tensor,
    row_offsets: torch.Tensor,
) -> torch.Tensor:
    """``grid.entropy`` of equal-weight particles ``(c, T, N)`` in torch: ``(c, T)`` nats,
    ``log N - sum c log c / N`` over the bin counts. ``count_log_count`` is
    ``grid.count_log_count(N)``; ``row_offsets (c, T, 1)`` are ``row * bins^2``."""
    n = north.shape[-1]
    scale = float(np.float32(bins / area))
    # whole bins in float32 (exact below 2^24), one conversion: floor(clamp(x)) is the numpy
    # backend's clamp(trunc(x)) for x >= 0
    cells = (north * scale).clamp_(0, bins - 1).floor_().mul_(bins)
    cells.add_((east * scale).clamp_(0, bins - 1).floor_())
    flat = cells.long().add_(row_offsets)
    rows = flat.shape[0] * flat.shape[1]
    counts = torch.bincount(flat.view(-1), minlength=rows * bins * bins)
    clogc = count_log_count[counts].view(*flat.shape[:2], -1).sum(dim=-1)
    return math.log(n) - clogc / n


def mass_within(
    north: torch.Tensor, east: torch.Tensor, points: torch.Tensor, radius: float
) -> torch.Tensor:
    """Equal-weight mass of particles ``(c, T, N)`` within ``radius`` of each point
    ``(c, S, 2+)``: ``(c, S, T)`` float64 (``grid.mass_within`` in torch)."""
    pts = points[:, :, None, None, :2].to(north.dtype)  # (c, S, 1, 1, 2)
    dn = north[:, None] - pts[..., 0]
    de = east[:, None] - pts[..., 1]
    inside = (dn * dn + de * de) < float(np.float32(radius * radius))
    return inside.sum(dim=-1).double() / north.shape[-1]  # integer counts, exact


class TorchParticleBelief(ParticleBelief):
    """``ParticleBelief`` with its particles, weights and hot path on a torch device."""

    def __init__(self, config: ScenarioConfig, batch_size: int) -> None:
        self.device = torch.device(config.device)
        self._host: NDArray[np.float32] | None = None  # host copy of the particles (CUDA)
        self._t = torch.zeros(0)
        super().__init__(config, batch_size)  # sets self.state, so self._t, through the setter
        self._tspare = torch.empty_like(self._t)
        self._spare = np.zeros((0, 0, 0, 0), dtype=np.float32)  # the numpy spare is unused
        b, t, n = batch_size, config.n_targets, config.n_particles
        self._tweights: torch.Tensor | None = None  # (B, T, N) float64 when not all 1 / N
        self._velocity_sigma_t: torch.Tensor | float = (
            float(self._velocity_sigma32)
            if isinstance(self._velocity_sigma32, np.floating)
            else torch.as_tensor(self._velocity_sigma32, device=self.device)
        )
        self._clogc = torch.tensor(grid.count_log_count(n), device=self.device)
        if self.device.type != "cpu":
            self._spans = [(0, b)]  # one chunk: the device parallelises each kernel
        self._generators = [torch.Generator(device=self.device) for _ in self._spans]
        for k, g in enumerate(self._generators):
            g.manual_seed(k)
        self._bin_offsets = {
            (lo, hi): torch.arange(
                0, (hi - lo) * t * config.entropy_bins**2, config.entropy_bins**2
            )
            .to(self.device)
            .view(hi - lo, t, 1)
            for lo, hi in self._spans
        }
        # per-chunk draw buffers, reused every step (a fresh 8 MB CPU tensor costs its page
        # faults each time: torch.randn into a new tensor was 2x slower than into this)
        self._buffers: dict[tuple[str, int], torch.Tensor] = {}

    # ------------------------------------------------------------- host views
    @property
    def state(self) -> NDArray[np.float32]:
        """The particles component-major ``(4, B, T, N)`` as numpy (shares the tensor's memory on
        the CPU; a copy from the device otherwise, kept until the particles change)."""
        if self.device.type == "cpu":
            return self._t.numpy()
        if self._host is None:
            self._host = self._t.cpu().numpy()
        return self._host

    @state.setter
    def state(self, value: Floats) -> None:
        self._t = torch.as_tensor(np.ascontiguousarray(value, dtype=np.float32), device=self.device)
        self._host = None

    @property
    def weights(self) -> NDArray[np.float64]:
        """Normalised weights ``(B, T, N)`` float64 on the host."""
        if self._tweights is None:
            b, t, n = self.batch_size, self.config.n_targets, self.config.n_particles
            return np.full((b, t, n), 1.0 / n)
        return self._tweights.cpu().numpy()

    @weights.setter
    def weights(self, value: Floats) -> None:
        self._tweights = torch.as_tensor(np.array(value, dtype=np.float64), device=self.device)

    def _set_uniform(self) -> None:
        self.uniform_weights = True
        self._tweights = None

    def _buffer(
        self, name: str, lo: int, shape: Sequence[int], dtype: torch.dtype = torch.float32
    ) -> torch.Tensor:
        """A reusable tensor of ``shape`` for chunk ``lo`` (contents undefined)."""
        key = (name, lo)
        buf = self._buffers.get(key)
        if buf is None or buf.shape != tuple(shape) or buf.dtype != dtype:
            buf = self._buffers[key] = torch.empty(tuple(shape), dtype=dtype, device=self.device)
        return buf

    def _changed(self) -> None:
        self._host = None
        self._cached.clear()

    # ------------------------------------------------------------------ reset
    def initialize(self, rngs: Generators, env_ids: Sequence[int] | None = None) -> None:
        """Reset the filters of ``env_ids`` (all if None) to the prior drawn from ``rngs`` (as
        the numpy backend draws it), then reseed the chunk generators that serve them."""
        ids = list(range(self.batch_size)) if env_ids is None else list(env_ids)
        rngs = list(rngs)
        n, t = self.config.n_particles, self.config.n_targets
        prior = np.empty((4, len(ids), t, n), dtype=np.float32)
        words: dict[int, int] = {}
        for i, (rng, b) in enumerate(zip(rngs, ids, strict=True)):
            for j in range(t):
                prior[:, i, j] = self.prior(rng, n).T
            words[b] = int(rng.integers(0, 2**63))
            self.reset_flags[b] = False
            self._streak[b] = 0
        self._restart_velocity_variance(ids)
        index = torch.as_tensor(ids, device=self.device)
        self._t.index_copy_(1, index, torch.as_tensor(prior, device=self.device))
        if self._tweights is not None:
            self._tweights[index] = 1.0 / n
        for (lo, hi), g in zip(self._spans, self._generators, strict=True):
            mine = [words[b] for b in range(lo, hi) if b in words]
            if not mine:
                continue
            if len(mine) < hi - lo:  # some environments of the chunk go on: keep their stream
                mine.append(int(torch.randint(0, 2**62, (1,), generator=g, device=self.device)))
            g.manual_seed(_seed_from(mine))
        self._changed()

    # ------------------------------------------------------------ chunk kernels
    def _predict_span(self, lo: int, hi: int, dt: float) -> None:
        p = self._t[:, lo:hi]
        g = self._generators[self._spans.index((lo, hi))]
        noise = torch.randn(p.shape, generator=g, out=self._buffer("noise", lo, p.shape))
        if self._jitter_h2 > 0.0 or self.rao_blackwellised:
            weights = None if self._tweights is None else self._tweights[lo:hi]
            variance = self.velocity_variance[lo:hi] if self.rao_blackwellised else None
            step = self._jittered_noise_torch(p, noise, dt, weights, variance)  # advances it
            bound = self.velocity_bound(variance)
            self.motion.predict_torch(
                p,
                step,
                dt,
                None,
                None if bound is None else torch.as_tensor(bound, device=p.device),
            )
            return
        self.motion.predict_torch(p, noise, dt, self._velocity_sigma_t)

    def _jittered_noise_torch(
        self,
        p: torch.Tensor,
        noise: torch.Tensor,
        dt: float,
        weights: torch.Tensor | None,
        variance: NDArray[np.float64] | None = None,
    ) -> torch.Tensor:
        """``ParticleBelief._jittered_noise`` in torch: the regularised filter's additive noise
        ``L e (4, c, T, N)`` for standard normals ``noise`` (the factors ``L`` from the
        covariance of every ``stride``-th particle, computed on the host: ``(c, T, 10)``
        numbers; with the Rao-Blackwellised filter's velocity ``variance``, its step)."""
        stride = max(1, p.shape[-1] // kernels.MOMENT_SAMPLES)
        x = p[..., ::stride].to(torch.float64)  # (4, c, T, K)
        if weights is None:
            w = torch.full(x.shape[1:], 1.0 / x.shape[-1], dtype=torch.float64, device=x.device)
        else:
            w = weights[..., ::stride]
            w = w / w.sum(dim=-1, keepdim=True)
        mean = (w * x).sum(dim=-1, keepdim=True)
        d = x - mean
        moments = [
            ((w * d[k] * d[m]).sum(dim=-1)).cpu().numpy()[..., None]
            for k in range(4)
            for m in range(k, 4)
        ]
        factor = self._noise_factor(moments, float(np.float32(dt)), variance)
        shape = (*p.shape[1:-1], len(self._class_velocity_variance))
        f = torch.as_tensor(
            np.stack([np.broadcast_to(e, shape) for e in factor]).astype(np.float32),
            device=p.device,
        )[..., torch.as_tensor(self._slot_class, device=p.device)]  # (10, c, T, N)
        e0, e1, e2, e3 = noise
        return torch.stack(
            (
                f[0] * e0,
                f[1] * e0 + f[2] * e1,
                f[3] * e0 + f[4] * e1 + f[5] * e2,
                f[6] * e0 + f[7] * e1 + f[8] * e2 + f[9] * e3,
            )
        )

    def _readings_log_likelihood_torch(
        self,
        sensor: Any,
        z: torch.Tensor,
        seekers: torch.Tensor,
        north: torch.Tensor,
        east: torch.Tensor,
    ) -> tuple[torch.Tensor, Any]:
        """``ParticleBelief._readings_log_likelihood`` in torch: the log-likelihood of the
        finite readings ``z (c, S, T)`` and the gate (a number, or a ``(c, T)`` tensor)."""

        def of(zs: torch.Tensor, ss: torch.Tensor, cap: float) -> torch.Tensor:
            if cap == math.inf:
                return cast("torch.Tensor", sensor.log_likelihood_torch(zs, ss, north, east))
            return cast(
                "torch.Tensor", sensor.log_likelihood_torch(zs, ss, north, east, outlier_cap=cap)
            )

        finite = torch.isfinite(z)
        if bool(finite.all()):
            cap, gate = self._outlier_terms(sensor, seekers.shape[1])
            return of(z, seekers, cap), gate
        cap = self._outlier_terms(sensor, 1)[0]
        ll: torch.Tensor | None = None
        for k in range(z.shape[1]):  # one seeker's readings at a time, the missing ones zero
            present = finite[:, k : k + 1]
            term = of(torch.where(present, z[:, k : k + 1], 0.0), seekers[:, k : k + 1], cap)
            term = torch.where(present[:, 0, :, None], term, 0.0)
            ll = term if ll is None else ll + term
        assert ll is not None
        gates = self._gates_of_counts(sensor, finite.sum(dim=1).cpu().numpy())
        return ll, torch.as_tensor(gates, dtype=ll.dtype, device=ll.device)

    def _log_weights_span(
        self,
        lo: int,
        hi: int,
        rngs: Generators,
        z: torch.Tensor,
        seekers: torch.Tensor,
        sensor: Any,
    ) -> torch.Tensor:
        """Relative log-weights ``(c, T, N)`` float32 (0 at the best particle, floored), with the
        impossible-reading re-initialisation of the numpy backend."""
        zc, sc = z[lo:hi], seekers[lo:hi]
        p = self._t[:, lo:hi]
        ll, gate = self._readings_log_likelihood_torch(sensor, zc, sc, p[0], p[1])
        peak = ll.amax(dim=-1)
        bad = ~torch.isfinite(peak) | (peak < gate)
        if self._tweights is not None and not self._equal_weight_shortcuts():
            ll = ll + torch.log(self._tweights[lo:hi]).to(ll.dtype)
            peak = ll.amax(dim=-1)
            bad |= ~torch.isfinite(peak)
        bad_host = bad.cpu().numpy()
        if self._reset_after > 1:
            if bad_host.any():
                bad_host = self._confirmed(lo, hi, bad_host, peak.cpu().numpy())
            else:
                self._streak[lo:hi] = 0
        self.reset_flags[lo:hi] = bad_host
        if bad_host.any():
            n = self.config.n_particles
            for b, j in zip(*np.nonzero(bad_host), strict=True):
                fresh = torch.as_tensor(self.prior(rngs[b], n).T.copy(), device=self.device)
                self._t[:, lo + b, j] = fresh
                self._restart_velocity_variance(lo + b, j)
                args = (zc[b : b + 1, :, j : j + 1], sc[b : b + 1])
                positions = (fresh[0][None, None], fresh[1][None, None])
                row = self._readings_log_likelihood_torch(sensor, *args, *positions)[0][0, 0]
                ll[b, j] = row if bool(torch.isfinite(row).any()) else 0.0
            peak = ll.amax(dim=-1)
        ll = ll - peak[..., None]
        return ll.clamp_(min=float(LOG_FLOOR[np.float32]))

    def _indices_span(self, lo: int, hi: int, cum: torch.Tensor) -> torch.Tensor:
        """Resampling indices ``(c, T, N)`` for the normalised cumulative weights."""
        g = self._generators[self._spans.index((lo, hi))]
        shape = cum.shape
        per_row = 1 if self.config.resampler == "systematic" else shape[-1]
        u = torch.rand(
            (*shape[:-1], per_row),
            generator=g,
            out=self._buffer("uniform", lo, (*shape[:-1], per_row), cum.dtype),
        )
        return resample_indices(self.config.resampler, cum, u)

    def _take_span(self, lo: int, hi: int, idx: torch.Tensor) -> None:
        """Resampled particles of environments ``lo:hi`` into the spare tensor."""
        src = self._t[:, lo:hi]
        torch.gather(src, 3, idx.unsqueeze(0).expand(src.shape), out=self._tspare[:, lo:hi])

    def _summaries_span(
        self, lo: int, hi: int, points: torch.Tensor, radius: float, out: dict[str, torch.Tensor]
    ) -> None:
        """Entropy, mean and mass within ``radius`` of ``points`` of the equal-weight belief of
        environments ``lo:hi`` in the spare tensor."""
        c = self.config
        p = self._tspare[:, lo:hi]
        n = p.shape[-1]
        out["entropy"][lo:hi] = grid_entropy(
            p[0], p[1], c.area_size, c.entropy_bins, self._clogc, self._bin_offsets[(lo, hi)]
        )
        # float32 (cascade) sums: within ~1e-7 of numpy's float64 ones, half the memory traffic
        out["mean"][lo:hi] = (p.sum(dim=-1).double() / n).permute(1, 2, 0)
        out["mass"][lo:hi] = mass_within(p[0], p[1], points[lo:hi], radius)

    def _tensors(self, z: Floats, seekers: Floats) -> tuple[torch.Tensor, torch.Tensor]:
        return (
            torch.as_tensor(np.asarray(z, np.float64), device=self.device),
            torch.as_tensor(np.asarray(seekers, np.float64), device=self.device),
        )

    # --------------------------------------------------------- separate calls
    def predict(self, rngs: Generators, dt: float) -> None:
        rngs = as_generators(rngs, self.batch_size)
        run_chunks(lambda lo, hi: self._predict_span(lo, hi, dt), self._spans_for(rngs))
        self._changed()

    def _weigh(self, rngs: list[np.random.Generator], readings: Readings) -> NDArray[np.bool_]:
        z, seekers, sensor = readings
        self.reset_flags = np.zeros((self.batch_size, self.config.n_targets), dtype=bool)
        zt, st = self._tensors(z, seekers)
        weights = torch.empty(
            (self.batch_size, self.config.n_targets, self.config.n_particles),
            dtype=torch.float64,
            device=self.device,
        )

        def span(lo: int, hi: int) -> None:
            w = torch.exp(self._log_weights_span(lo, hi, rngs[lo:hi], zt, st, sensor))
            weights[lo:hi] = w / w.sum(dim=-1, keepdim=True, dtype=torch.float64)

        run_chunks(span, self._spans_for(rngs))
        self._tweights = weights
        self.uniform_weights = False
        self._changed()
        return self.reset_flags

    def resample(self, rngs: Generators) -> None:
        """Resample every filter (``resample_ess >= 1``) or those whose effective sample size
        is under ``resample_ess * N``; weights become equal."""
        rngs = as_generators(rngs, self.batch_size)
        n = self.config.n_particles
        if self._tweights is None:
            self._tweights = torch.full(
                (self.batch_size, self.config.n_targets, n),
                1.0 / n,
                dtype=torch.float64,
                device=self.device,
            )
        w = self._tweights
        threshold = self.config.resample_ess

        def span(lo: int, hi: int) -> None:
            self._take_span(lo, hi, self._indices_span(lo, hi, cumulative(w[lo:hi])))

        run_chunks(span, self._spans_for(rngs))
        if threshold >= 1.0:
            self._t, self._tspare = self._tspare, self._t
            self._set_uniform()
        else:
            low = 1.0 / (w * w).sum(dim=-1) < threshold * n  # (B, T)
            self._t = torch.where(low[None, ..., None], self._tspare, self._t)  # a new tensor
            self._tweights = torch.where(low[..., None], torch.full_like(w, 1.0 / n), w)
            self.uniform_weights = bool(low.all())
            if self.uniform_weights:
                self._tweights = None
        self._changed()

    # ---------------------------------------------------------------- advance
    def _advance_fused(
        self, rngs: list[np.random.Generator], dt: float, readings: Readings, radius: float
    ) -> NDArray[np.float64]:
        """``advance`` when every step resamples, on torch: one pass per chunk."""
        z, seekers, sensor = readings
        spans = self._spans_for(rngs)
        self.reset_flags = np.zeros((self.batch_size, self.config.n_targets), dtype=bool)
        zt, st = self._tensors(z, seekers)
        b, t = self.batch_size, self.config.n_targets
        kw: dict[str, Any] = {"dtype": torch.float64, "device": self.device}
        out = {
            "entropy": torch.empty((b, t), **kw),
            "mean": torch.empty((b, t, 4), **kw),
            "mass": torch.empty((b, seekers.shape[1], t), **kw),
        }

        def chunk(lo: int, hi: int) -> None:
            self._predict_span(lo, hi, dt)
            rel = self._log_weights_span(lo, hi, rngs[lo:hi], zt, st, sensor)
            # relative log-weights straight to the cumulative: no normalised weights needed
            self._take_span(lo, hi, self._indices_span(lo, hi, cumulative(torch.exp(rel))))
            self._summaries_span(lo, hi, st, radius, out)

        run_chunks(chunk, spans)
        self._t, self._tspare = self._tspare, self._t
        self._set_uniform()
        self._changed()
        host = {k: v.cpu().numpy() for k, v in out.items()}
        self._cached["entropy"] = host["entropy"]
        self._cached["mean"] = host["mean"]
        return host["mass"]
