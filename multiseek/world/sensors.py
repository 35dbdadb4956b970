"""Sensors: the bearing-only antenna (SPEC 2) and Dressel's field-of-view antenna.

A sensor draws one reading per seeker per target and scores particles against readings. The
measurement model is written here once: the bearing ``h`` (``BearingGeometry``: absolute and
relative to the heading) and the wrapped residual; for the bearing sensor also the Jacobian and
the per-reading Fisher information (``fisher_information``, and ``information_terms``, the
same formula in plain arithmetic for CasADi), ``sample`` and ``log_likelihood``. The EKF, the
Cramér-Rao bound, the floor, ``greedy`` and ``mpc`` call these; no module outside ``world``
takes an arctangent (``bearing_of``).
Seekers ``(B, S, 3)`` are ``[n, e, h]`` (metres, radians east of north); targets
``(B, T, 4)`` and particles ``(B, T, N, 4)`` are ``[n, e, vn, ve]``. Readings ``z`` are
``(B, S, T)``: for ``bearing`` the bearing relative to the seeker's heading in ``[0, 2 pi)``
radians; for ``fov`` 0.0 or 1.0.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol, TypeAlias, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.config import ScenarioConfig
from multiseek.rng import Generators, as_generators, standard_normal, uniform

if TYPE_CHECKING:
    import torch

TWO_PI = 2 * np.pi
#: turns per radian
INV_TURN = 1.0 / TWO_PI
#: smallest squared range (m^2) of the numpy Jacobian (a target on the seeker)
MIN_RANGE_SQ = 1e-9
#: numbers of any array module: floats, numpy arrays, CasADi SX/MX
Expr = TypeVar("Expr")
#: the random source of ``sample``: one generator per environment (a single one for B = 1)
RandomSource: TypeAlias = np.random.Generator | Generators


def wrap_pi(angle: Floats) -> Floats:
    """Wrap radians to ``[-pi, pi)``, or ``pi`` itself where ``np.mod`` rounds a tiny
    negative ``angle + pi`` up to ``2 pi`` (so the closed ``[-pi, pi]``)."""
    return cast("Floats", np.mod(angle + np.pi, TWO_PI) - np.pi)


def wrap_2pi(angle: Floats) -> Floats:
    """Wrap radians to ``[0, 2 pi)``."""
    out = np.mod(angle, TWO_PI)
    return np.where(out >= TWO_PI, 0.0, out)


def bearing_of(dn: Any, de: Any, out: Floats | None = None) -> Any:
    """Bearing east of north ``atan2(de, dn)`` radians of the offset ``[dn, de]`` (metres
    north, east): a float for Python floats (``math.atan2``), else an array in the inputs'
    dtype (numpy's ``arctan2``, into ``out`` when given). The one place outside the compiled
    kernels where the code takes an arctangent.

    The interval is the closed ``[-pi, pi]``: due south (``dn < 0`` or ``dn = -0.0``) the sign
    of a zero ``de`` picks the end, ``pi`` for ``+0.0`` and ``-pi`` for ``-0.0`` (``(-1.0,
    -0.0)`` gives ``-pi``); in float32 the ends round to ``+-float32(pi)``, just outside."""
    if type(dn) is float and type(de) is float and out is None:  # not numpy scalars
        return math.atan2(de, dn)
    return np.arctan2(de, dn, out=out)


def true_bearing(seekers: Floats, points: Floats) -> Floats:
    """Bearing east of north ``atan2(e - se, n - sn)`` from each seeker ``(B, S, 3)`` to each
    point ``(B, T, 2+)``: ``(B, S, T)`` radians in ``[-pi, pi]`` (the ends as ``bearing_of``)."""
    dn = points[:, None, :, 0] - seekers[:, :, None, 0]
    de = points[:, None, :, 1] - seekers[:, :, None, 1]
    return np.arctan2(de, dn)


def bearing_jacobian_terms(dn: Expr, de: Expr, range_sq: Expr) -> tuple[Expr, Expr]:
    """``d beta / d [n, e]`` of the bearing ``beta = atan2(de, dn)`` of a point at offset ``[dn,
    de]`` (metres) from the seeker: ``(-de / r^2, dn / r^2)`` per metre for ``range_sq = r^2``.
    Plain arithmetic: floats, numpy arrays and CasADi symbols alike."""
    return -de / range_sq, dn / range_sq  # type: ignore[operator]


def bearing_information_terms(
    dn: Expr, de: Expr, range_sq: Expr, sigma: float
) -> tuple[Expr, Expr, Expr]:
    """The Fisher information ``J^T J / sigma^2`` (per m^2) of one bearing reading (noise
    ``sigma`` radians) about the point at offset ``[dn, de]`` (metres, ``range_sq = r^2``), as
    its entries ``(I_nn, I_ne, I_ee) = (de^2, -dn de, dn^2) / (sigma^2 r^4)``. Plain arithmetic:
    floats, numpy arrays and CasADi symbols alike (the MPC builds its objective with it)."""
    w = (1.0 / sigma**2) / (range_sq * range_sq)  # type: ignore[operator]
    return w * (de * de), -(w * dn * de), w * (dn * dn)  # type: ignore[operator]


def relative_bearing_to_particles(seekers: Floats, particles: Floats) -> Floats:
    """Bearing of each particle ``(B, T, N, 4)`` relative to each seeker's heading:
    ``(B, S, T, N)`` radians (not wrapped). Computed in the particles' dtype."""
    s = seekers.astype(particles.dtype)[:, :, None, None, :]
    dn = particles[:, None, :, :, 0] - s[..., 0]
    de = particles[:, None, :, :, 1] - s[..., 1]
    out = bearing_of(dn, de, out=de)
    out -= s[..., 2]
    return cast("Floats", out)


def reading_draws(
    draw: Callable[[Generators, tuple[int, ...]], Floats],
    rng: RandomSource,
    seekers: Floats,
    targets: Floats,
) -> Floats:
    """The draws behind ``sample``: ``draw`` (``multiseek.rng.standard_normal`` or
    ``uniform``) of one number per seeker per target, ``(B, S, T)`` for seekers ``(B, S, 3)``
    and targets ``(B, T, 4)``, row ``b`` from environment ``b``'s generator."""
    rngs = as_generators(rng, seekers.shape[0])
    return draw(rngs, (seekers.shape[1], targets.shape[1]))


class Sensor(Protocol):
    """One reading per seeker per target; log-likelihoods vectorised over batch and particles."""

    name: str
    #: per-seeker log-likelihood below which a reading is treated as impossible under a particle
    gate_log_likelihood: float

    def sample(self, rng: RandomSource, seekers: Floats, targets: Floats) -> NDArray[np.float64]:
        """Readings ``(B, S, T)`` for seekers ``(B, S, 3)`` and targets ``(B, T, 4)``."""
        ...

    def check_readings(self, z: Floats) -> None:
        """A ValueError naming the values if finite readings ``z`` are not readings of this
        sensor (the standalone filters' check of what a user hands them)."""
        ...

    def log_likelihood(self, z: Floats, seekers: Floats, particles: Floats) -> Floats:
        """``log p(z | particle)`` summed over seekers: ``(B, T, N)`` for ``z (B, S, T)``,
        seekers ``(B, S, 3)`` and particles ``(B, T, N, 4)``."""
        ...

    def log_likelihood_torch(
        self, z: torch.Tensor, seekers: torch.Tensor, north: torch.Tensor, east: torch.Tensor
    ) -> torch.Tensor:
        """``log_likelihood`` on torch tensors (the torch backend): ``z (B, S, T)`` and
        seekers ``(B, S, 3)`` float64, particle positions ``north``, ``east`` ``(B, T, N)``
        float32; returns ``(B, T, N)`` float32."""
        ...


class BearingGeometry:
    """The geometry both antennas measure: ``h``, the bearing of a point from a seeker
    (absolute, east of north, and relative to the seeker's heading), and the wrapped residual
    of two bearings."""

    def absolute_bearing(self, seeker: Floats, point: Floats) -> NDArray[np.float64]:
        """``h``: bearing east of north ``(...,)`` radians in ``[-pi, pi]`` (the ends as
        ``bearing_of``) of ``point (..., 2+)`` seen from ``seeker (..., 2+)`` (broadcast)."""
        return np.asarray(
            bearing_of(point[..., 0] - seeker[..., 0], point[..., 1] - seeker[..., 1])
        )

    def relative_bearing(self, seeker: Floats, point: Floats) -> NDArray[np.float64]:
        """The reading's mean: the bearing ``(...,)`` of ``point (..., 2+)`` relative to the
        heading of ``seeker (..., 3)``, radians (not wrapped)."""
        return self.absolute_bearing(seeker, point) - seeker[..., 2]

    @staticmethod
    def residual(a: Floats, b: Floats) -> NDArray[np.float64]:
        """Bearing residual ``a - b`` wrapped to ``[-pi, pi)`` radians (float64)."""
        return np.asarray(wrap_pi(np.asarray(a, dtype=np.float64) - b), dtype=np.float64)


class BearingSensor(BearingGeometry):
    """The paper's antenna: ``z = wrap(beta - h + N(0, sigma^2))`` in ``[0, 2 pi)``."""

    name = "bearing"

    def __init__(self, sigma: float) -> None:
        if not (math.isfinite(sigma) and sigma > 0):
            raise ValueError(f"BearingSensor sigma must be positive and finite, got {sigma!r}")
        self.sigma = float(sigma)
        self._log_norm = -math.log(self.sigma * math.sqrt(2 * math.pi))
        # a reading more than 6 sigma from every particle is treated as impossible
        self.gate_log_likelihood = self._log_norm - 0.5 * 6.0**2

    def check_readings(self, z: Floats) -> None:
        """Every finite bearing (radians, any multiple of 2 pi) is a reading."""

    def sample(self, rng: RandomSource, seekers: Floats, targets: Floats) -> NDArray[np.float64]:
        noise = reading_draws(standard_normal, rng, seekers, targets)
        return self.readings_from_noise(seekers, targets, noise)

    def readings_from_noise(
        self, seekers: Floats, targets: Floats, noise: Floats
    ) -> NDArray[np.float64]:
        """Readings ``(B, S, T)`` in ``[0, 2 pi)`` of seekers ``(B, S, 3)`` at targets ``(B, T,
        2+)`` for the given standard-normal ``noise`` (broadcast to ``(B, S, T)``): ``sample``
        with its draws supplied (common random numbers for planners)."""
        beta = true_bearing(seekers, targets)
        return np.asarray(wrap_2pi(beta - seekers[:, :, None, 2] + self.sigma * noise), np.float64)

    def log_likelihood(
        self, z: Floats, seekers: Floats, particles: Floats, outlier_cap: float = math.inf
    ) -> Floats:
        # residual in turns: t = (z + h - atan2(de, dn)) / 2 pi, wrapped by t - rint(t)
        dtype = particles.dtype.type
        s = seekers.astype(dtype)[:, :, None, None, :]  # (B, S, 1, 1, 3)
        dn = particles[:, None, :, :, 0] - s[..., 0]  # (B, S, T, N)
        de = particles[:, None, :, :, 1] - s[..., 1]
        turns = np.arctan2(de, dn, out=de)
        minus_inv_turn, scale, log_norm = self.residual_constants(z.shape[1], dtype)
        turns *= minus_inv_turn
        absolute = (z + seekers[:, :, None, 2]) * INV_TURN  # measured bearing east of north
        turns += absolute.astype(dtype)[..., None]
        whole = np.rint(turns, out=dn)
        turns -= whole
        turns *= scale
        np.square(turns, out=turns)
        if outlier_cap != math.inf:  # each reading's term capped: the outlier floor
            np.minimum(turns, dtype(outlier_cap), out=turns)
        ll = turns.sum(axis=1) if turns.shape[1] > 1 else turns[:, 0]
        np.subtract(log_norm, ll, out=ll)
        return ll

    def outlier_cap(self, probability: float) -> float:
        """The squared scaled residual ``(r / sigma)^2 / 2`` at which the reading's Gaussian
        density ``(1 - p) N(r; 0, sigma^2)`` falls to the uniform outlier density
        ``p / 2 pi`` (``inf`` for ``p = 0``; at least 0). ``log_likelihood(..., outlier_cap=)``
        caps each reading's term there: the mixture's log density approximated by the larger
        of its two components (within log 2 of the exact mixture, up to a constant)."""
        if not 0.0 <= probability < 1.0:
            raise ValueError(f"outlier probability must lie in [0, 1), got {probability!r}")
        if probability == 0.0:
            return math.inf
        uniform = probability / TWO_PI
        # a subnormal p divides to 0: take log p - log 2 pi there
        log_uniform = (
            math.log(uniform) if uniform > 0.0 else math.log(probability) - math.log(TWO_PI)
        )
        cap = self._log_norm + math.log1p(-probability) - log_uniform
        return max(cap, 0.0)

    def outlier_gate(self, n_seekers: int, cap: float, dtype: type) -> np.floating:
        """The gate of a capped ``log_likelihood`` with ``n_seekers`` readings: a particle
        is inconsistent with the step's readings when its log-likelihood is at most
        ``S log_norm - cap`` (one reading capped, or their summed residual as large), in
        ``dtype`` arithmetic; returned as the next value above, for a ``<`` test."""
        edge = self.residual_constants(n_seekers, dtype)[2] - dtype(cap)
        return cast("np.floating", np.nextafter(edge, dtype(np.inf)))

    def residual_constants(
        self, n_seekers: int, dtype: type
    ) -> tuple[np.floating, np.floating, np.floating]:
        """The constants of ``log_likelihood`` in ``dtype`` (also used by the compiled
        kernels): ``-1 / 2 pi``, the scale of a wrapped residual in turns to
        ``r / (sigma sqrt 2)``, and ``S log(1 / (sigma sqrt(2 pi)))`` for ``S`` seekers."""
        return (
            dtype(-INV_TURN),
            dtype(TWO_PI * math.sqrt(0.5) / self.sigma),
            dtype(self._log_norm * n_seekers),
        )

    def log_likelihood_torch(
        self,
        z: torch.Tensor,
        seekers: torch.Tensor,
        north: torch.Tensor,
        east: torch.Tensor,
        outlier_cap: float = math.inf,
    ) -> torch.Tensor:
        """``log_likelihood`` in torch, the same float32 steps (see ``Sensor``)."""
        s = seekers.to(north.dtype)[:, :, None, None, :]  # (B, S, 1, 1, 3)
        dn = north[:, None] - s[..., 0]  # (B, S, T, N)
        de = east[:, None] - s[..., 1]
        turns = de.atan2(dn).mul_(-1.0 / TWO_PI)
        absolute = (z + seekers[:, :, None, 2]) * (1.0 / TWO_PI)  # measured bearing, turns
        turns.add_(absolute.to(north.dtype)[..., None])
        turns.sub_(turns.round())
        turns.mul_(TWO_PI * math.sqrt(0.5) / self.sigma)
        turns.square_()
        if outlier_cap != math.inf:
            turns.clamp_(max=float(np.float32(outlier_cap)))
        ll = turns.sum(dim=1) if turns.shape[1] > 1 else turns[:, 0]
        return ll.neg_().add_(self._log_norm * z.shape[1])

    # ----------------------------------------------- the measurement model
    def jacobian(self, seeker: Floats, point: Floats) -> Floats:
        """``d beta / d [n, e]`` at ``point (..., 2+)`` seen from ``seeker (..., 3)``: ``(..., 2)``
        per metre (for the EKF and the Cramer-Rao bound); the heading does not enter."""
        dn = point[..., 0] - seeker[..., 0]
        de = point[..., 1] - seeker[..., 1]
        r2 = np.maximum(dn**2 + de**2, MIN_RANGE_SQ)
        return np.stack(bearing_jacobian_terms(dn, de, r2), axis=-1)

    def fisher_information(
        self, seeker: Floats, point: Floats, summed: bool = False
    ) -> NDArray[np.float64]:
        """Fisher information ``J^T J / sigma^2`` (per m^2) about the position of ``point (...,
        2+)`` from one reading of ``seeker (..., 3)`` (broadcast): ``(..., 2, 2)``; with
        ``summed`` the sum over the readings axis ``-1`` of the broadcast shape (``(..., S)``
        readings give ``(..., 2, 2)``)."""
        jac = self.jacobian(seeker, point)
        if summed:
            return np.asarray(np.einsum("...si,...sj->...ij", jac, jac) / self.sigma**2)
        return np.asarray(np.einsum("...i,...j->...ij", jac, jac) / self.sigma**2)

    def information_terms(self, dn: Expr, de: Expr, range_sq: Expr) -> tuple[Expr, Expr, Expr]:
        """``bearing_information_terms`` with this sensor's ``sigma``: ``(I_nn, I_ne, I_ee)``
        per m^2 at offset ``[dn, de]`` (floats, numpy arrays or CasADi symbols)."""
        return bearing_information_terms(dn, de, range_sq, self.sigma)


class FovSensor(BearingGeometry):
    """Dressel's field-of-view antenna: 1 with probability ``1 - alpha`` when the target lies in
    the front cone of ``cone`` radians around the heading, ``alpha`` in the back cone, 0.5 on
    the sides."""

    name = "fov"

    def __init__(self, cone: float, alpha: float) -> None:
        if not (0 < cone <= np.pi):
            raise ValueError(f"FovSensor cone must lie in (0, pi], got {cone!r}")
        if not (0 <= alpha <= 1):
            raise ValueError(f"FovSensor alpha must lie in [0, 1], got {alpha!r}")
        self.half_cone = 0.5 * float(cone)
        self.alpha = float(alpha)
        low = min(alpha, 1 - alpha, 0.5)
        self.gate_log_likelihood = math.log(low) - 1e-9 if low > 0 else -math.inf

    def check_readings(self, z: Floats) -> None:
        """A reading is 0 (no detection) or 1 (detection)."""
        z = np.asarray(z)
        if not np.all((z == 0) | (z == 1)):
            raise ValueError(f"fov readings must be 0 or 1, got {z.tolist()}")

    def probability_one(self, relative: Floats) -> Floats:
        """P(z = 1) for a bearing relative to the heading (radians)."""
        off = np.abs(wrap_pi(relative))
        dtype = off.dtype.type
        front = off < self.half_cone
        back = off > np.pi - self.half_cone
        return cast(
            "Floats",
            np.where(front, dtype(1 - self.alpha), np.where(back, dtype(self.alpha), dtype(0.5))),
        )

    def sample(self, rng: RandomSource, seekers: Floats, targets: Floats) -> NDArray[np.float64]:
        u = reading_draws(uniform, rng, seekers, targets)
        relative = true_bearing(seekers, targets) - seekers[:, :, None, 2]
        return (u < self.probability_one(relative)).astype(np.float64)

    def log_likelihood(self, z: Floats, seekers: Floats, particles: Floats) -> Floats:
        p_one = self.probability_one(relative_bearing_to_particles(seekers, particles))
        one = z[..., None].astype(p_one.dtype) > 0.5
        with np.errstate(divide="ignore"):
            ll = np.log(np.where(one, p_one, 1 - p_one))
        return cast("Floats", ll.sum(axis=1))

    def log_likelihood_torch(
        self, z: torch.Tensor, seekers: torch.Tensor, north: torch.Tensor, east: torch.Tensor
    ) -> torch.Tensor:
        """``log_likelihood`` in torch (see ``Sensor``)."""
        import torch

        s = seekers.to(north.dtype)[:, :, None, None, :]
        relative = torch.atan2(east[:, None] - s[..., 1], north[:, None] - s[..., 0]) - s[..., 2]
        off = torch.abs(torch.remainder(relative + math.pi, TWO_PI) - math.pi)
        p_one = torch.where(
            off < self.half_cone,
            1 - self.alpha,
            torch.where(off > math.pi - self.half_cone, self.alpha, 0.5),
        ).to(north.dtype)
        one = z[..., None] > 0.5
        return torch.log(torch.where(one, p_one, 1 - p_one)).sum(dim=1)


def make_sensor(config: ScenarioConfig) -> BearingSensor | FovSensor:
    """The sensor the config names."""
    if config.sensor == "fov":
        return FovSensor(math.radians(config.fov_cone_deg), config.fov_alpha)
    return BearingSensor(config.bearing_sigma)
