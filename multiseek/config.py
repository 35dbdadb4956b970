"""ScenarioConfig: every default of the model (SPEC sections 1-5), validated at construction.

Units: metres, seconds, radians unless a field name says ``_deg``. Frames: north ``n`` and east
``e`` in ``[0, area_size]``; headings east of north.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

TARGET_MOTIONS = (
    "patrol",
    "constant_velocity",
    "stationary",
    "waypoints",
    "flee",
    "zigzag",
    "patrol_random",
    "regular_prior",
)
SENSORS = ("bearing", "fov")
RESAMPLERS = ("stratified", "systematic", "multinomial", "residual")
ACTION_MODES = ("discrete", "continuous")
OBS_MODES = ("paper", "rich", "grid")
BELIEFS = ("particle", "ekf", "ukf")
MOTION_MODELS = ("cv", "manoeuvre")
#: the particle filter: the Rao-Blackwellised filter (the default: the velocity marginalised),
#: the regularised filter (the default until 2026-12-22) or the paper's bootstrap filter;
#: docs/belief.md has the study behind the choice
PARTICLE_FILTERS = ("rao_blackwellised", "regularised", "bootstrap")
TARGET_REWARDS = ("entropy", "tracking_error")
BACKENDS = ("numpy", "torch")
#: resamplers of the torch backend (residual runs only on numpy)
TORCH_RESAMPLERS = ("stratified", "systematic", "multinomial")
#: a belief estimated under this many bytes is not checked against the machine's memory
MEMORY_CHECK_FLOOR = 256 * 2**20
#: the largest magnitude of a float field whose rule sets no ``maximum`` (finite values past
#: float32's range would overflow the float32 state; none of the model's figures comes near)
LARGEST_NUMBER = 1e12


@dataclass(frozen=True)
class NumberRule:
    """What a number field of a settings dataclass must be: an ``int`` (``integer``) or any
    ``int``/``float`` (never a ``bool``), finite, above ``above`` (strictly), at least
    ``minimum``, at most ``maximum`` (a float field without a ``maximum``: at most
    ``LARGEST_NUMBER`` in magnitude; integers such as seeds are not capped, the sizes are
    bounded by the memory guard); ``optional``: None is allowed too."""

    integer: bool = False
    above: float | None = None
    minimum: float | None = None
    maximum: float | None = None
    optional: bool = False

    def problem(self, value: Any) -> str | None:
        """What ``value`` must be and is not (``"be positive"``), or None when it obeys."""
        if value is None and self.optional:
            return None
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or (self.integer and not isinstance(value, int))
        ):
            return "be an integer" if self.integer else "be a number"
        if not math.isfinite(value):
            return "be finite"
        if (
            (self.above is not None and not value > self.above)
            or (self.minimum is not None and not value >= self.minimum)
            or (self.maximum is not None and not value <= self.maximum)
        ):
            return self._range()
        if not self.integer and self.maximum is None and abs(value) > LARGEST_NUMBER:
            return f"be at most {LARGEST_NUMBER:g}"
        return None

    def _range(self) -> str:
        """The allowed range in words: ``be positive``, ``be at least 1``, ``lie in (0, 1]``."""
        low = self.minimum if self.above is None else self.above
        if low is not None and self.maximum is not None:
            return f"lie in {'(' if self.above is not None else '['}{low}, {self.maximum}]"
        if self.above is not None:
            return "be positive" if self.above == 0 else f"be above {self.above}"
        if self.minimum is not None:
            return "be non-negative" if self.minimum == 0 else f"be at least {self.minimum}"
        return f"be at most {self.maximum}"


@dataclass(frozen=True)
class ChoiceRule:
    """What a name field must be: one of ``choices`` (or None when ``optional``)."""

    choices: tuple[str, ...]
    optional: bool = False

    def problem(self, value: Any) -> str | None:
        """What ``value`` must be and is not, or None when it is one of the choices."""
        if value in self.choices or (value is None and self.optional):
            return None
        return f"be {'None or ' if self.optional else ''}one of {self.choices}"


#: the ``dataclasses.field`` metadata key of a field's rule (``check_fields``)
RULE = "rule"


def number(
    default: float | None,
    *,
    integer: bool = False,
    above: float | None = None,
    minimum: float | None = None,
    maximum: float | None = None,
    optional: bool = False,
) -> Any:
    """A dataclass field of default ``default`` that ``check_fields`` holds to a
    ``NumberRule``."""
    rule = NumberRule(integer, above, minimum, maximum, optional)
    return dataclasses.field(default=default, metadata={RULE: rule})


def positive(default: float | None, *, integer: bool = False, optional: bool = False) -> Any:
    """A field that must be above 0 (an ``int`` with ``integer``; None too with ``optional``)."""
    return number(default, integer=integer, above=0, optional=optional)


def non_negative(default: float, *, integer: bool = False) -> Any:
    """A field that must be at least 0 (an ``int`` with ``integer``)."""
    return number(default, integer=integer, minimum=0)


def within(default: float, low: float, high: float) -> Any:
    """A number field that must lie in ``[low, high]``."""
    return number(default, minimum=low, maximum=high)


def one_of(default: str | None, choices: tuple[str, ...], *, optional: bool = False) -> Any:
    """A name field that must be one of ``choices`` (or None with ``optional``)."""
    return dataclasses.field(default=default, metadata={RULE: ChoiceRule(choices, optional)})


def check_number_array(name: str, value: object, shape: str = "") -> NDArray[Any]:
    """``value`` as an array of numbers (integer or float dtype), or a ValueError naming
    ``name`` and the value (``shape``, e.g. ``" (..., N)"``, is said in the first message).
    The public estimation functions' first check of an array argument."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be an array of numbers{shape}, got {value!r}") from err
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"{name} must be numbers, got dtype {arr.dtype}: {value!r}")
    return arr


def check_fields(settings: Any) -> None:
    """A ValueError naming the field and its value for the first field of the dataclass
    instance ``settings`` that breaks its rule (declared with ``number``, ``positive``,
    ``non_negative``, ``within`` or ``one_of``); fields without a rule are not checked. A numpy
    number is stored as the Python number of the same value, a numpy string as the ``str``."""
    for f in dataclasses.fields(settings):
        rule = f.metadata.get(RULE)
        if rule is None:
            continue
        value = getattr(settings, f.name)
        if isinstance(value, np.generic) and value.dtype.kind in "iufU":
            value = value.item()  # numpy's numbers (a sweep's np.int64) and strings as Python's
            object.__setattr__(settings, f.name, value)
        problem = rule.problem(value)
        if problem is not None:
            raise ValueError(f"{type(settings).__name__}.{f.name} must {problem}, got {value!r}")


@dataclass(frozen=True)
class ScenarioConfig:
    """The scenario, its sensor, belief, reward and agent interface (SPEC.md).

    Units: metres, seconds and radians (speeds in m/s) unless a field name says ``_deg``.
    Frames: positions and velocities ``[north, east]``, positions in ``[0, area_size]``;
    headings and bearings in radians east of north.
    """

    # world (SPEC 1)
    area_size: float = positive(200.0)
    dt: float = positive(1.0)
    max_steps: int = positive(100, integer=True)
    n_seekers: int = positive(1, integer=True)
    n_targets: int = positive(1, integer=True)
    seeker_speed: float = positive(5.0)
    target_speed: float = non_negative(1.7)
    target_motion: str = one_of("patrol", TARGET_MOTIONS)
    #: a mixture of scripted motions: each episode's target motion is drawn uniformly from
    #: these names at reset (from the episode's world generator, before its targets); empty:
    #: ``target_motion`` in every episode (and no extra draw)
    target_motions: tuple[str, ...] = ()
    #: metres; under half of ``area_size``
    patrol_margin: float = non_negative(10.0)
    learned_target: bool = False
    #: shape ``a`` of the ``regular_prior`` target's Beta(a, a) prior (``a > 2``: finite
    #: Fisher information, see ``multiseek.bounds.beta_prior_information``)
    regular_prior_shape: float = number(4.0, above=2)
    # sensor (SPEC 2)
    sensor: str = one_of("bearing", SENSORS)
    bearing_sigma_deg: float = positive(5.0)
    fov_cone_deg: float = number(120.0, above=0, maximum=180)
    fov_alpha: float = within(0.1, 0.0, 1.0)
    # belief (SPEC 3)
    belief: str = one_of("particle", BELIEFS)
    n_particles: int = positive(2000, integer=True)
    prior_velocity: float = positive(2.0)
    position_noise: float = non_negative(1.0)
    velocity_noise: float = non_negative(0.05)
    motion_model: str = one_of("cv", MOTION_MODELS)
    manoeuvre_fraction: float = within(0.2, 0.0, 1.0)
    manoeuvre_velocity_noise: float = non_negative(0.5)
    resampler: str = one_of("stratified", RESAMPLERS)
    resample_ess: float = within(1.0, 0.0, 1.0)
    #: "rao_blackwellised" (the default): the regularised filter whose particles carry a
    #: Gaussian velocity (the mean in the particle, one variance per filter) instead of a
    #: point, the velocity marginalised in predict; "regularised": Musso's kernel jitter after
    #: resampling, an outlier floor in the bearing likelihood and re-initialisation only after
    #: ``reset_after`` inconsistent steps; "bootstrap": the paper's filter (no jitter, no
    #: floor, re-drawn at the first impossible reading). docs/belief.md has the study.
    particle_filter: str = one_of("rao_blackwellised", PARTICLE_FILTERS)
    #: the regularised filter's jitter bandwidth, a fraction of Musso's optimal one for N
    #: particles in 4 dims
    regularisation_bandwidth: float = non_negative(0.4)
    #: the Rao-Blackwellised filter's jitter bandwidth (the same fraction, tuned for it)
    rao_blackwellised_bandwidth: float = non_negative(0.2)
    #: the Rao-Blackwellised filter's velocity box: each particle's velocity mean is clipped
    #: to ``+-(prior_velocity - margin sqrt(p))`` per axis, ``p`` the filter's velocity
    #: variance (m/s)^2, so that its velocity Gaussian keeps inside the box that the bootstrap
    #: filter clips every velocity to (0.5, chosen on the tuning seeds; 0: the means clipped
    #: at ``prior_velocity``, the default before; docs/belief.md, "The filter's share of the
    #: gap, and the velocity box")
    rao_blackwellised_box_margin: float = non_negative(0.5)
    #: weight of the uniform outlier component mixed into each bearing reading's density
    outlier_probability: float = within(0.01, 0.0, 0.5)
    #: consecutive steps whose readings the whole belief finds inconsistent before it is
    #: re-drawn from the prior
    reset_after: int = number(3, integer=True, minimum=1)
    #: cells per axis of the entropy grid (at least 2: the entropy is normalised by log(bins^2))
    entropy_bins: int = number(50, integer=True, minimum=2)
    # reward (SPEC 4)
    safe_distance: float = positive(15.0)
    collision_weight: float = non_negative(1.0)
    target_reward: str = one_of("entropy", TARGET_REWARDS)
    settle_steps: int = non_negative(25, integer=True)
    localize_threshold: float = non_negative(10.0)
    # agent interface (SPEC 5)
    action_mode: str = one_of("discrete", ACTION_MODES)
    target_action_mode: str | None = one_of(None, ACTION_MODES, optional=True)
    obs_mode: str = one_of("paper", OBS_MODES)
    render_history: int = non_negative(12, integer=True)
    backend: str = one_of("numpy", BACKENDS)
    device: str = "cpu"

    def __post_init__(self) -> None:
        check_fields(self)
        self._check_target_motions()
        if isinstance(self.learned_target, np.bool_):  # numpy's bool as Python's
            object.__setattr__(self, "learned_target", bool(self.learned_target))
        if not isinstance(self.learned_target, bool):
            raise ValueError(
                f"ScenarioConfig.learned_target must be a bool, got {self.learned_target!r}"
            )
        if isinstance(self.device, np.str_):
            object.__setattr__(self, "device", str(self.device))
        if 2 * self.patrol_margin >= self.area_size:
            raise ValueError(
                f"ScenarioConfig.patrol_margin ({self.patrol_margin!r}) must be under half of "
                f"area_size ({self.area_size!r})"
            )
        self._check_backend()
        check_belief_memory(self, 1)

    def _check_target_motions(self) -> None:
        """``target_motions``: a sequence of names of ``TARGET_MOTIONS`` (stored as a tuple)."""
        value = self.target_motions
        if isinstance(value, str) or not isinstance(value, (tuple, list)):
            raise ValueError(
                f"ScenarioConfig.target_motions must be a sequence of names of {TARGET_MOTIONS}, "
                f"got {value!r}"
            )
        for name in value:
            if name not in TARGET_MOTIONS:
                raise ValueError(
                    f"ScenarioConfig.target_motions entries must be one of {TARGET_MOTIONS}, "
                    f"got {name!r}"
                )
        object.__setattr__(self, "target_motions", tuple(str(name) for name in value))

    def episode_motions(self) -> tuple[str, ...]:
        """The scripted motions an episode may have: ``target_motions``, or ``target_motion``."""
        return self.target_motions or (self.target_motion,)

    def _check_backend(self) -> None:
        """``backend``/``device``: numpy runs on the CPU; torch on the CPU or a CUDA device,
        for the particle filter with the resamplers it implements."""
        if not isinstance(self.device, str):
            raise ValueError(f"ScenarioConfig.device must be a string, got {self.device!r}")
        if self.backend == "numpy":
            if self.device != "cpu":
                raise ValueError(
                    f"ScenarioConfig.device must be 'cpu' for backend='numpy' (backend='torch' "
                    f"runs on CUDA), got {self.device!r}"
                )
            return
        if self.belief != "particle":
            raise ValueError(
                f"ScenarioConfig.backend='torch' runs the particle filter; belief="
                f"{self.belief!r} has only backend='numpy'"
            )
        if self.resampler not in TORCH_RESAMPLERS:
            raise ValueError(
                f"ScenarioConfig.resampler must be one of {TORCH_RESAMPLERS} for "
                f"backend='torch', got {self.resampler!r}"
            )
        try:
            import torch
        except ModuleNotFoundError as err:
            raise ValueError(
                "ScenarioConfig.backend='torch' needs torch (pip install torch)"
            ) from err
        try:
            device = torch.device(self.device)
        except (RuntimeError, ValueError) as err:
            raise ValueError(
                f"ScenarioConfig.device {self.device!r} is not a torch device"
            ) from err
        if device.type not in ("cpu", "cuda"):
            raise ValueError(
                f"ScenarioConfig.device must be 'cpu' or a CUDA device for backend='torch', "
                f"got {self.device!r}"
            )
        if device.type == "cuda" and not torch.cuda.is_available():
            raise ValueError(
                f"ScenarioConfig.device={self.device!r}: torch sees no CUDA device here"
            )

    # derived quantities -------------------------------------------------------------------
    @property
    def bearing_sigma(self) -> float:
        """Bearing noise standard deviation, radians."""
        return math.radians(self.bearing_sigma_deg)

    @property
    def target_actions(self) -> str:
        """Action form of learned targets (defaults to the seekers' ``action_mode``)."""
        return self.target_action_mode or self.action_mode

    @property
    def seeker_names(self) -> list[str]:
        return [f"seeker_{i}" for i in range(self.n_seekers)]

    @property
    def target_names(self) -> list[str]:
        return [f"target_{j}" for j in range(self.n_targets)] if self.learned_target else []

    def replace(self, **changes: Any) -> ScenarioConfig:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain JSON-friendly values."""
        return dataclasses.asdict(self)

    @classmethod
    def from_kwargs(cls, config: ScenarioConfig | None = None, **kwargs: Any) -> ScenarioConfig:
        """Build from ``config=`` and/or field keywords; unknown keywords are a ValueError."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(kwargs) - names)
        if unknown:
            raise ValueError(f"unknown ScenarioConfig field(s): {', '.join(unknown)}")
        if config is None:
            return cls(**kwargs)
        if not isinstance(config, cls):
            raise ValueError(f"config must be a ScenarioConfig, got {type(config).__name__}")
        return dataclasses.replace(config, **kwargs) if kwargs else config


# ------------------------------------------------------------------------------ memory guard
def belief_bytes(config: ScenarioConfig, batch_size: int = 1) -> int:
    """Estimated peak bytes of the belief of ``batch_size`` environments of ``config``, from
    its ``(B, T, N)`` arrays (``S`` = ``n_seekers``); an upper bound of the peaks tracemalloc
    measures over a few steps (``tests/test_memory_guard.py``).

    Particle filter, per particle: the particles float32 ``(B, T, N, 4)`` and the resampler's
    spare copy (32), weights float64 (8), the compiled path's scratch (radius, angle and cosine
    float32 ``(B, 2 T N)``, log-weights, resampling uniforms: 36), the log-likelihood,
    normalisation and resampling temporaries of the numpy passes and of the ESS-threshold path
    (about 84), per seeker the north/east offsets and their bearings float32 ``(B, S, T, N)``
    (12), and with
    ``obs_mode="rich"`` the position spread's float64 deviations ``(2, B, T, N)`` (16).
    EKF/UKF, per sample: weights (8), the float32 samples (16), their float64 construction
    and einsum temporaries (64) and the collision mass's float64 copy (32), plus per seeker its
    two float64 offsets and the mask ``(B, S, T, N)`` (17)."""
    s, t, n = config.n_seekers, config.n_targets, config.n_particles
    if config.belief == "particle":
        per_particle = 32 + 8 + 36 + 84 + s * 12 + (16 if config.obs_mode == "rich" else 0)
    else:
        per_particle = 8 + 16 + 64 + 32 + s * 17
    return int(batch_size) * t * n * per_particle


def _cgroup_headroom() -> int | None:
    """Bytes left under the process's cgroup memory limit (v2 or v1), or None without one."""
    for limit_path, usage_path in (
        ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
        (
            "/sys/fs/cgroup/memory/memory.limit_in_bytes",
            "/sys/fs/cgroup/memory/memory.usage_in_bytes",
        ),
    ):
        try:
            with open(limit_path, encoding="ascii") as f:
                text = f.read().strip()
            if text == "max":
                continue
            limit = int(text)
            if limit >= 2**60:  # v1's "no limit"
                continue
            with open(usage_path, encoding="ascii") as f:
                usage = int(f.read().strip())
            return max(limit - usage, 0)
        except (OSError, ValueError):
            continue
    return None


def available_memory_bytes() -> int:
    """Memory this process can still take, bytes: ``MemAvailable`` of ``/proc/meminfo`` (else
    the physical memory, ``SC_PHYS_PAGES * SC_PAGE_SIZE``), capped by a cgroup limit."""
    available: int | None = None
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    available = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        available = None
    if available is None:
        try:
            available = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (AttributeError, OSError, ValueError):
            return 2**63 - 1  # unknown: nothing to compare with
    headroom = _cgroup_headroom()
    return available if headroom is None else min(available, headroom)


def grid_bytes(config: ScenarioConfig, batch_size: int = 1) -> int:
    """Estimated peak bytes of the entropy grid of ``batch_size`` environments: per target and
    per cell of the ``entropy_bins^2`` grid, the bin counts or masses, their ``c log c`` or
    ``p log p`` terms and running sums, and the belief image's mass and float32 image (32),
    and with ``obs_mode="grid"`` the ``(T + 1, bins, bins)`` float32 observation and its
    copies (12 per cell of each layer)."""
    cells = config.entropy_bins**2
    t = config.n_targets
    per_env = t * cells * 32 + ((t + 1) * cells * 12 if config.obs_mode == "grid" else 0)
    return int(batch_size) * per_env


def record_bytes(config: ScenarioConfig, batch_size: int = 1) -> int:
    """Bytes of the metrics' per-step records ``(B, max_steps)``: the tracking error and the
    reward (float64) and two flags (bool), 18 bytes a step."""
    return int(batch_size) * config.max_steps * 18


def check_belief_memory(config: ScenarioConfig, batch_size: int = 1) -> None:
    """A ValueError naming ``n_particles``, ``n_targets``, ``n_seekers``, ``entropy_bins``,
    ``max_steps`` (and ``batch_size`` above 1) and the bytes of each part when the belief
    (``belief_bytes``), the entropy grid (``grid_bytes``) and the per-step records
    (``record_bytes``) of ``batch_size`` environments would need more memory than is available
    (``available_memory_bytes``). Allocates nothing; totals under ``MEMORY_CHECK_FLOOR`` bytes
    are not checked. The CUDA device's memory is not checked (``backend="torch"`` on a GPU:
    the belief is left out)."""
    on_gpu = config.backend == "torch" and config.device != "cpu"
    belief = 0 if on_gpu else belief_bytes(config, batch_size)
    grid = grid_bytes(config, batch_size)
    records = record_bytes(config, batch_size)
    needed = belief + grid + records
    if needed < MEMORY_CHECK_FLOOR:
        return
    available = available_memory_bytes()
    if needed <= available:
        return
    batch = f", batch_size={batch_size}" if batch_size != 1 else ""
    parts = {
        "n_particles": (
            belief,
            f"the {config.belief} belief of n_particles={config.n_particles}, "
            f"n_targets={config.n_targets}, n_seekers={config.n_seekers} ({belief} bytes)",
        ),
        "entropy_bins": (
            grid,
            f"the entropy grid of entropy_bins={config.entropy_bins} ({grid} bytes)",
        ),
        "max_steps": (
            records,
            f"the per-step records of max_steps={config.max_steps} ({records} bytes)",
        ),
    }
    largest = max(parts, key=lambda k: parts[k][0])
    described = [text for size, text in parts.values() if size]
    what = ", ".join(described[:-1]) + (" and " if len(described) > 1 else "") + described[-1]
    raise ValueError(
        f"scenario too large for memory: {what}{batch} would need about "
        f"{needed / 2**30:.1f} GiB ({needed} bytes), more than the {available / 2**30:.1f} GiB "
        f"({available} bytes) of memory available; lower {largest}"
        + (" or the batch size" if batch else "")
    )
