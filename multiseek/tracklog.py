"""Bearing logs: read, validate, write, record from the simulator, and replay through a filter.

A log is a CSV file with one row per measurement and the columns

========================  ==================================================================
``time``                  seconds (non-decreasing); rows with equal times are one step
``seeker`` (optional)     integer id of the seeker (several seekers); else rows of one time
                          are distinct seekers in order
``seeker_n``, ``seeker_e`` the seeker's position, metres north and east in ``[0, area]``
``heading_deg``           the seeker's heading, degrees east of north
``bearing_deg``           measured bearing relative to the heading, degrees in ``[0, 360)``
``target_n``, ``target_e`` (optional, both or neither) the true target, metres: written by the
                          simulator, used for the error
========================  ==================================================================

Lines starting with ``#`` before the header carry metadata as ``# key=value``: a simulator-
written log has ``belief_seed`` (the seed of its belief stream, ``Simulator.belief_seeds``)
and ``config`` (the ``ScenarioConfig`` as JSON), so that ``replay`` of it through the same
filter reproduces the simulator's own estimates. Any malformed line raises a ``ValueError``
naming its row (1-based, data rows) and line and the reason.

``replay(log, filter)`` runs ``ParticleFilter``, ``BearingEKF`` or ``BearingUKF`` over the log:
the prior is dated one nominal step (``config.dt``) before the first reading, then per step of
the log ``predict(t_k - t_{k-1})`` and ``update`` with the readings of all seekers at ``t_k`` (the
simulator's order: initialise, then predict, update, resample).
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import FloatArray, Floats
from multiseek.belief.ekf import BearingEKF
from multiseek.belief.filters import ParticleFilter
from multiseek.belief.ukf import BearingUKF
from multiseek.config import ScenarioConfig
from multiseek.world.sensors import bearing_of

T = TypeVar("T")

REQUIRED_COLUMNS = ("time", "seeker_n", "seeker_e", "heading_deg", "bearing_deg")
SEEKER_COLUMN = "seeker"
TRUTH_COLUMNS = ("target_n", "target_e")
FILTERS = ("particle", "ekf", "ukf")
ESTIMATE_COLUMNS = (
    "time",
    "n",
    "e",
    "vn",
    "ve",
    "std_n",
    "std_e",
    "std_vn",
    "std_ve",
    "cov_ne",
    "reset",
)


@dataclass(frozen=True)
class BearingLog:
    """A validated bearing log of ``K`` readings.

    ``time (K,)`` s, ``seeker (K,)`` int, ``pose (K, 3)`` ``[n, e, h]`` (m, m, radians east of
    north), ``bearing (K,)`` radians relative to the heading in ``[0, 2 pi)``, ``target (K, 2)``
    true positions (m) or None, ``metadata`` the ``# key=value`` lines, ``lines (K,)`` the file
    line of each reading (for messages)."""

    time: FloatArray
    seeker: NDArray[np.int64]
    pose: FloatArray
    bearing: FloatArray
    target: FloatArray | None = None
    metadata: dict[str, str] = field(default_factory=dict)
    lines: NDArray[np.int64] | None = None
    has_seeker_column: bool = True

    def __len__(self) -> int:
        return int(self.time.shape[0])

    def steps(self) -> Iterator[tuple[float, NDArray[np.int64]]]:
        """``(time, row indices)`` of each step (rows sharing one time), in order."""
        if len(self) == 0:
            return
        starts = np.concatenate([[0], np.nonzero(np.diff(self.time) != 0)[0] + 1, [len(self)]])
        for a, b in itertools.pairwise(starts):
            yield float(self.time[a]), np.arange(a, b)

    @property
    def n_steps(self) -> int:
        return sum(1 for _ in self.steps())

    @property
    def belief_seed(self) -> int | None:
        """The recorded seed of the simulator's belief stream, if any."""
        return self._header("belief_seed", int, "an integer")

    @property
    def config(self) -> ScenarioConfig | None:
        """The recorded scenario, if any."""
        return self._header("config", _config_from_json, "a JSON object of ScenarioConfig fields")

    def _header(self, key: str, parse: Callable[[str], T], what: str) -> T | None:
        """The ``# key=`` header line parsed, None without one; a ValueError naming the line
        when it is not ``what``."""
        text = self.metadata.get(key)
        if text is None:
            return None
        try:
            return parse(text)
        except ValueError as err:
            raise ValueError(f"the log's '# {key}=' line must be {what}: {err}") from err


def _config_from_json(text: str) -> ScenarioConfig:
    """A ``ScenarioConfig`` from its JSON fields (an unknown field is a ValueError)."""
    fields = json.loads(text)  # a JSONDecodeError is a ValueError
    if not isinstance(fields, dict):
        raise ValueError(f"got {text!r}")
    return ScenarioConfig.from_kwargs(None, **fields)


# ------------------------------------------------------------------------------------ reading
def _fail(source: str, row: int, line: int, reason: str) -> ValueError:
    return ValueError(f"{source}: row {row} (line {line}): {reason}")


def _number(source: str, row: int, line: int, column: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _fail(source, row, line, f"{column} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise _fail(source, row, line, f"{column} {text!r} is not a finite number")
    return value


def read_log(source: str | Path | io.TextIOBase) -> BearingLog:
    """Read and validate a bearing log from a path or an open text stream."""
    if isinstance(source, (str, Path)):
        name = str(source)
        with open(source, newline="", encoding="utf-8") as fh:
            return _parse(fh.read(), name)
    return _parse(source.read(), getattr(source, "name", "<log>"))


def parse_log(text: str, name: str = "<log>") -> BearingLog:
    """Validate a bearing log given as text."""
    return _parse(text, name)


def _parse(text: str, name: str) -> BearingLog:
    lines = text.splitlines()
    metadata: dict[str, str] = {}
    start = 0
    while start < len(lines) and (lines[start].startswith("#") or not lines[start].strip()):
        body = lines[start][1:].strip()
        if "=" in body:
            key, value = body.split("=", 1)
            metadata[key.strip()] = value.strip()
        start += 1
    if start >= len(lines):
        raise ValueError(f"{name}: no header line (expected columns {', '.join(REQUIRED_COLUMNS)})")
    reader = csv.reader(lines[start:])
    header = [h.strip().lstrip("\ufeff") for h in next(reader)]
    header_line = start + 1
    seen: set[str] = set()
    for col in header:
        if col in seen:
            raise ValueError(f"{name}: header (line {header_line}): column {col!r} appears twice")
        seen.add(col)
    for col in REQUIRED_COLUMNS:
        if col not in seen:
            raise ValueError(
                f"{name}: header (line {header_line}): missing column {col!r} "
                f"(found {', '.join(header)})"
            )
    truth = [c in seen for c in TRUTH_COLUMNS]
    if any(truth) and not all(truth):
        missing = TRUTH_COLUMNS[truth.index(False)]
        raise ValueError(
            f"{name}: header (line {header_line}): missing column {missing!r} "
            f"(target_n and target_e come together)"
        )
    has_truth = all(truth)
    has_seeker = SEEKER_COLUMN in seen
    index = {c: i for i, c in enumerate(header)}
    times: list[float] = []
    seekers: list[int] = []
    poses: list[tuple[float, float, float]] = []
    bearings: list[float] = []
    targets: list[tuple[float, float]] = []
    line_nos: list[int] = []
    row = 0
    in_step: set[int] = set()
    for offset, fields in enumerate(reader):
        line = header_line + 1 + offset
        if not fields or all(not f.strip() for f in fields):
            continue
        row += 1
        if len(fields) != len(header):
            raise _fail(name, row, line, f"expected {len(header)} fields, got {len(fields)}")
        values = {c: fields[i].strip() for c, i in index.items()}
        t = _number(name, row, line, "time", values["time"])
        if times and t < times[-1]:
            raise _fail(name, row, line, f"time {t:g} goes backwards (previous row {times[-1]:g})")
        if not times or t != times[-1]:
            in_step = set()
        if has_seeker:
            text = values[SEEKER_COLUMN]
            try:
                s = int(text)
            except ValueError:
                raise _fail(name, row, line, f"seeker {text!r} is not an integer") from None
            if s < 0:
                raise _fail(name, row, line, f"seeker {s} is negative")
        else:
            s = len(in_step)
        if s in in_step:
            raise _fail(name, row, line, f"seeker {s} appears twice at time {t:g}")
        in_step.add(s)
        sn = _number(name, row, line, "seeker_n", values["seeker_n"])
        se = _number(name, row, line, "seeker_e", values["seeker_e"])
        heading = _number(name, row, line, "heading_deg", values["heading_deg"])
        bearing = _number(name, row, line, "bearing_deg", values["bearing_deg"])
        if not 0.0 <= bearing < 360.0:
            raise _fail(name, row, line, f"bearing_deg {bearing:g} outside [0, 360)")
        if has_truth:
            tn = _number(name, row, line, "target_n", values["target_n"])
            te = _number(name, row, line, "target_e", values["target_e"])
            targets.append((tn, te))
        times.append(t)
        seekers.append(s)
        poses.append((sn, se, float(np.radians(heading % 360.0))))
        bearings.append(float(np.radians(bearing)))
        line_nos.append(line)
    if not times:
        raise ValueError(f"{name}: no measurements after the header (line {header_line})")
    return BearingLog(
        time=np.array(times),
        seeker=np.array(seekers, dtype=np.int64),
        pose=np.array(poses),
        bearing=np.array(bearings),
        target=np.array(targets) if has_truth else None,
        metadata=metadata,
        lines=np.array(line_nos, dtype=np.int64),
        has_seeker_column=has_seeker,
    )


# ------------------------------------------------------------------------------------ writing
def exact_degrees(radians: float) -> float:
    """Degrees ``d`` whose ``numpy.radians(d)`` is the given radians exactly where a float allows
    (the nearest otherwise), so that a written log reads back bit for bit."""
    rad = float(radians)
    d = float(np.degrees(rad))
    best, best_err = d, abs(float(np.radians(d)) - rad)
    if best_err == 0.0:
        return d
    for direction in (math.inf, -math.inf):
        c = d
        for _ in range(8):
            c = math.nextafter(c, direction)
            err = abs(float(np.radians(c)) - rad)
            if err < best_err:
                best, best_err = c, err
            if err == 0.0:
                return c
    return best


def _bearing_degrees(radians: float) -> float:
    """Relative bearing in degrees in ``[0, 360)`` (exact round trip where possible)."""
    d = exact_degrees(radians)
    if not 0.0 <= d < 360.0:
        d = float(np.degrees(radians)) % 360.0
        d = 0.0 if d >= 360.0 else d
    return d


def format_log(log: BearingLog) -> str:
    """The CSV text of ``log`` (metadata lines, header, one row per reading)."""
    out = io.StringIO()
    for key, value in log.metadata.items():
        out.write(f"# {key}={value}\n")
    writer = csv.writer(out, lineterminator="\n")
    columns = ["time", SEEKER_COLUMN, "seeker_n", "seeker_e", "heading_deg", "bearing_deg"]
    if log.target is not None:
        columns += list(TRUTH_COLUMNS)
    writer.writerow(columns)
    for k in range(len(log)):
        row: list[Any] = [
            repr(float(log.time[k])),
            int(log.seeker[k]),
            repr(float(log.pose[k, 0])),
            repr(float(log.pose[k, 1])),
            repr(exact_degrees(float(log.pose[k, 2]))),
            repr(_bearing_degrees(float(log.bearing[k]))),
        ]
        if log.target is not None:
            row += [repr(float(log.target[k, 0])), repr(float(log.target[k, 1]))]
        writer.writerow(row)
    return out.getvalue()


def write_log(path: str | Path, log: BearingLog) -> None:
    """Write ``log`` as CSV to ``path``."""
    Path(path).write_text(format_log(log), encoding="utf-8")


class LogRecorder:
    """Collects a bearing log step by step (from the simulator, an env or a real flight).

    ``record(time, seekers (S, 3), z (S,), target (2+,) or None)`` adds one step: seeker poses
    ``[n, e, h]`` (m, radians east of north), readings relative to the heading (radians) and
    optionally the true target. ``record_simulator(sim)`` reads environment ``env`` of a
    ``Simulator`` (call it after reset, which stores the config and belief seed, and after every
    step, as ``baselines.rollout``'s ``on_step`` does). ``log()`` / ``write(path)`` give the result.
    """

    def __init__(
        self, config: ScenarioConfig | None = None, belief_seed: int | None = None
    ) -> None:
        self.metadata: dict[str, str] = {}
        self._rows: list[tuple[float, int, float, float, float, float]] = []
        self._targets: list[tuple[float, float]] = []
        self._with_truth: bool | None = None
        if config is not None or belief_seed is not None:
            self.start(config, belief_seed)

    def start(self, config: ScenarioConfig | None, belief_seed: int | None) -> None:
        """Begin a new log (forgets earlier rows) with the given metadata."""
        self.metadata = {}
        if belief_seed is not None:
            self.metadata["belief_seed"] = str(int(belief_seed))
        if config is not None:
            self.metadata["config"] = json.dumps(config.to_dict(), separators=(",", ":"))
        self._rows = []
        self._targets = []
        self._with_truth = None

    def record(
        self,
        time: float,
        seekers: Floats | Sequence[Sequence[float]],
        z: Floats | Sequence[float],
        target: Floats | Sequence[float] | None = None,
    ) -> None:
        """Add the readings ``z (S,)`` of seekers ``(S, 3)`` at ``time`` seconds."""
        poses = np.asarray(seekers, dtype=np.float64)
        zz = np.asarray(z, dtype=np.float64).reshape(-1)
        if poses.ndim != 2 or poses.shape != (zz.shape[0], 3):
            raise ValueError(f"seekers must have shape ({zz.shape[0]}, 3), got {poses.shape}")
        t = float(time)
        if not math.isfinite(t) or (self._rows and t < self._rows[-1][0]):
            prev = self._rows[-1][0] if self._rows else None
            raise ValueError(f"time must be finite and non-decreasing, got {t!r} after {prev!r}")
        if not (np.all(np.isfinite(poses)) and np.all(np.isfinite(zz))):
            raise ValueError(f"seekers and z must be finite, got {poses.tolist()}, {zz.tolist()}")
        with_truth = target is not None
        if self._with_truth is not None and with_truth != self._with_truth:
            raise ValueError("give the target on every step or on none")
        self._with_truth = with_truth
        for s in range(zz.shape[0]):
            self._rows.append(
                (t, s, float(poses[s, 0]), float(poses[s, 1]), float(poses[s, 2]), float(zz[s]))
            )
            if target is not None:
                tgt = np.asarray(target, dtype=np.float64).reshape(-1)
                self._targets.append((float(tgt[0]), float(tgt[1])))

    def record_simulator(self, sim: Any, env: int = 0, target: int = 0) -> None:
        """Record environment ``env`` of a ``Simulator`` for target ``target``: at step 0 the
        config and ``belief_seeds[env]`` (a new log), afterwards the step's readings."""
        step = int(sim.state.step[env])
        if step == 0:
            seeds = getattr(sim, "belief_seeds", None)
            self.start(sim.config, None if seeds is None else int(seeds[env]))
            return
        self.record(
            step * sim.config.dt,
            sim.state.seekers[env],
            sim.measurements[env, :, target],
            sim.state.targets[env, target],
        )

    def log(self) -> BearingLog:
        """The recorded log (validated like a file)."""
        if not self._rows:
            raise ValueError("the recorder holds no readings")
        return parse_log(format_log(self._raw()), "<recorder>")

    def _raw(self) -> BearingLog:
        arr = np.array(self._rows)
        return BearingLog(
            time=arr[:, 0],
            seeker=arr[:, 1].astype(np.int64),
            pose=arr[:, 2:5],
            bearing=np.mod(arr[:, 5], 2 * np.pi),
            target=np.array(self._targets) if self._with_truth else None,
            metadata=dict(self.metadata),
        )

    def write(self, path: str | Path) -> None:
        """Write the recorded log as CSV."""
        if not self._rows:
            raise ValueError("the recorder holds no readings")
        Path(path).write_text(format_log(self._raw()), encoding="utf-8")


def log_from_episode(
    seekers: Sequence[Floats] | Floats,
    measurements: Sequence[Floats] | Floats,
    targets: Sequence[Floats] | Floats | None = None,
    dt: float = 1.0,
    config: ScenarioConfig | None = None,
    belief_seed: int | None = None,
    target: int = 0,
) -> BearingLog:
    """A log from per-step arrays: seekers ``(K, S, 3)``, readings ``(K, S)`` or ``(K, S, T)``,
    true targets ``(K, T, 4)`` / ``(K, 2+)`` or None; step ``k`` is at ``(k + 1) dt`` seconds.
    When ``seekers`` and ``targets`` also hold the state at reset (``K + 1`` entries, as
    ``baselines.rollout`` records them), that first entry is dropped."""
    z = np.asarray(measurements, dtype=np.float64)
    if z.ndim == 3:
        z = z[:, :, target]
    k = z.shape[0]
    poses = np.asarray(seekers, dtype=np.float64)
    if poses.shape[0] == k + 1:
        poses = poses[1:]
    truth = None if targets is None else np.asarray(targets, dtype=np.float64)
    if truth is not None:
        if truth.shape[0] == k + 1:
            truth = truth[1:]
        if truth.ndim == 3:
            truth = truth[:, target]
    rec = LogRecorder(config, belief_seed)
    for i in range(k):
        rec.record((i + 1) * dt, poses[i], z[i], None if truth is None else truth[i])
    return rec.log()


# ------------------------------------------------------------------------------------- replay
@dataclass(frozen=True)
class TrackEstimates:
    """Per-step estimates of a replay: ``time (K,)`` s, ``state (K, 4)`` ``[n, e, vn, ve]``,
    ``cov (K, 4, 4)``, ``resets (K,)`` filter re-initialisations, ``truth (K, 2)`` or None."""

    filter: str
    seed: int
    time: FloatArray
    state: FloatArray
    cov: FloatArray
    resets: NDArray[np.bool_]
    truth: FloatArray | None = None

    @property
    def std(self) -> FloatArray:
        """Standard deviations ``(K, 4)`` of ``[n, e, vn, ve]``."""
        return np.sqrt(np.maximum(np.diagonal(self.cov, axis1=1, axis2=2), 0.0))

    @property
    def error(self) -> FloatArray | None:
        """Position error ``(K,)`` metres against the true target, if the log has it."""
        if self.truth is None:
            return None
        return cast("FloatArray | None", np.linalg.norm(self.state[:, :2] - self.truth, axis=1))

    def summary(self) -> dict[str, Any]:
        """Figures for a table: steps, resets, final estimate and spread, errors if known."""
        out: dict[str, Any] = {
            "filter": self.filter,
            "steps": len(self.time),
            "resets": int(self.resets.sum()),
            "final_n": float(self.state[-1, 0]),
            "final_e": float(self.state[-1, 1]),
            "final_std_n": float(self.std[-1, 0]),
            "final_std_e": float(self.std[-1, 1]),
        }
        err = self.error
        if err is not None:
            out["mean_error"] = float(err.mean())
            out["final_error"] = float(err[-1])
        return out


def _resolve_config(log: BearingLog, config: ScenarioConfig | None) -> ScenarioConfig:
    cfg = config if config is not None else (log.config or ScenarioConfig())
    return cfg.replace(n_targets=1, sensor="bearing") if cfg.n_targets != 1 else cfg


def replay(
    log: BearingLog | str | Path,
    filter: str = "particle",
    seed: int | None = None,
    config: ScenarioConfig | None = None,
) -> TrackEstimates:
    """Run ``filter`` (``particle``, ``ekf`` or ``ukf``) over ``log``; one estimate per step.

    ``config`` defaults to the log's recorded one (else ``ScenarioConfig()``), ``seed`` to the
    log's ``belief_seed`` (else 0). Seeker positions must lie in ``[0, area_size]``."""
    if filter not in FILTERS:
        raise ValueError(f"filter must be one of {FILTERS}, got {filter!r}")
    if not isinstance(log, BearingLog):
        log = read_log(log)
    cfg = _resolve_config(log, config)
    if seed is None:
        seed = log.belief_seed if log.belief_seed is not None else 0
    area = cfg.area_size
    outside = np.nonzero(np.any((log.pose[:, :2] < 0) | (log.pose[:, :2] > area), axis=1))[0]
    if len(outside):
        k = int(outside[0])
        line = int(log.lines[k]) if log.lines is not None else k + 2
        raise ValueError(
            f"row {k + 1} (line {line}): seeker position {log.pose[k, :2].tolist()} outside "
            f"the area [0, {area:g}] (set config.area_size)"
        )
    f: ParticleFilter | BearingEKF | BearingUKF
    if filter == "particle":
        f = ParticleFilter(config=cfg, seed=seed)
    elif filter == "ukf":
        f = BearingUKF(config=cfg)
    else:
        f = BearingEKF(config=cfg)
    times, states, covs, resets, truth = [], [], [], [], []
    previous: float | None = None
    for t, rows in log.steps():
        f.predict(cfg.dt if previous is None else t - previous)
        resets.append(f.update(log.bearing[rows], log.pose[rows]))
        previous = t
        times.append(t)
        states.append(f.estimate)
        covs.append(f.cov)
        if log.target is not None:
            truth.append(log.target[rows[0]])
    return TrackEstimates(
        filter=filter,
        seed=int(seed),
        time=np.array(times),
        state=np.array(states),
        cov=np.array(covs),
        resets=np.array(resets, dtype=bool),
        truth=np.array(truth) if truth else None,
    )


def write_estimates(path: str | Path, est: TrackEstimates) -> None:
    """Write ``est`` as CSV: ``time, n, e, vn, ve, std_n, std_e, std_vn, std_ve, cov_ne, reset``
    (metres, m/s, seconds) and, when the truth is known, ``target_n, target_e, error``."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    columns = list(ESTIMATE_COLUMNS)
    err = est.error
    if est.truth is not None:
        columns += ["target_n", "target_e", "error"]
    writer.writerow(columns)
    std = est.std
    for k in range(len(est.time)):
        row: list[Any] = [repr(float(est.time[k]))]  # the log's times, digit for digit
        row += [f"{v:.6f}" for v in est.state[k]]
        row += [f"{v:.6f}" for v in std[k]]
        row += [f"{est.cov[k, 0, 1]:.6f}", int(est.resets[k])]
        if est.truth is not None and err is not None:
            row += [f"{est.truth[k, 0]:.6f}", f"{est.truth[k, 1]:.6f}", f"{err[k]:.6f}"]
        writer.writerow(row)
    Path(path).write_text(out.getvalue(), encoding="utf-8")


def plot_track(
    log: BearingLog, est: TrackEstimates, path: str | Path, area_size: float | None = None
) -> None:
    """A PNG of the replay: the seekers' paths, the estimated track with 2-sigma ellipses and
    the true target where known (left); the error or the spread over time (right)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse

    cfg = log.config
    area = area_size if area_size is not None else (cfg.area_size if cfg else None)
    fig = Figure(figsize=(11, 5), dpi=100)
    FigureCanvasAgg(fig)
    ax, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.1, 1]})
    # map: east on x, north on y
    for s in np.unique(log.seeker):
        rows = log.seeker == s
        ax.plot(log.pose[rows, 1], log.pose[rows, 0], "-", lw=1, color="tab:blue", alpha=0.6)
        ax.plot(log.pose[rows, 1][-1:], log.pose[rows, 0][-1:], "^", color="tab:blue")
    ax.plot([], [], "-^", color="tab:blue", label="seekers")
    if est.truth is not None:
        ax.plot(est.truth[:, 1], est.truth[:, 0], "--", color="tab:red", label="true target")
        ax.plot(est.truth[-1, 1], est.truth[-1, 0], "x", color="tab:red", ms=10, mew=2)
    ax.plot(
        est.state[:, 1], est.state[:, 0], "-", color="tab:green", label=f"{est.filter} estimate"
    )
    every = max(len(est.time) // 10, 1)
    for k in range(0, len(est.time), every):
        vals, vecs = np.linalg.eigh(est.cov[k, :2, :2])
        vals = np.maximum(vals, 0.0)
        # matplotlib angle is from the x (east) axis; the eigenvector is [n, e]
        # (the bearing of the mirrored vector [e, n] is the angle from east toward north)
        angle = math.degrees(bearing_of(float(vecs[1, 1]), float(vecs[0, 1])))
        ax.add_patch(
            Ellipse(
                (est.state[k, 1], est.state[k, 0]),
                4 * math.sqrt(vals[1]),
                4 * math.sqrt(vals[0]),
                angle=angle,
                fill=False,
                color="tab:green",
                alpha=0.5,
            )
        )
    if area is not None:
        ax.set_xlim(0, area)
        ax.set_ylim(0, area)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title("track (2-sigma ellipses)")
    ax.legend(loc="best", fontsize=8)
    err = est.error
    if err is not None:
        ax2.plot(est.time, err, color="tab:green", label="error")
        ax2.set_ylabel("position error (m)")
    std = est.std
    ax2.plot(est.time, std[:, 0], ":", color="tab:purple", label="std north")
    ax2.plot(est.time, std[:, 1], "--", color="tab:purple", label="std east")
    ax2.set_xlabel("time (s)")
    ax2.set_yscale("log")
    ax2.set_title("error and uncertainty" if err is not None else "uncertainty")
    ax2.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(str(path), format="png")
