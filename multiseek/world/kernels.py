"""Compiled (numba) kernels of the world's step, bit-identical to its numpy functions.

The batched simulator runs one environment step's world arithmetic through two kernels when
numba is installed (``pip install "multiseek[fast]"``): ``move_and_read`` (``dynamics.
move_seekers``, ``dynamics.move_targets`` and ``BearingSensor.readings_from_noise``) and
``distances`` (the tracking error, the true seeker-target distances and the collided flags
of ``Simulator._refresh``). At ``B = 1`` those numpy functions are some 40 calls on arrays of one
to six numbers, each costing more than its arithmetic; one compiled call does the same work.

The numpy functions stay the reference: each kernel performs their IEEE operations, element by
element, in the same order and precision (no fast-math, no fused multiply-add), so an episode is
the same with and without numba, bit for bit (``tests/test_world_kernels.py``). The random
draws stay in numpy (the sensor noise is drawn before the kernel, in the reference's order).
The kernels call the C library's ``atan2`` and ``hypot`` and take Python's float ``%``, as
numpy's float64 loops do on x86 without AVX-512; ``matches_numpy`` probes that once. Where
only ``atan2`` differs (numpy's AVX-512 loop), the step runs ``move``, numpy's ``arctan2`` of
its steps and offsets, and ``read``: three calls, the numpy functions' numbers. Where ``hypot``
or ``%`` differ too, the simulator keeps the numpy functions.
``MULTISEEK_KERNELS=0`` or ``set_enabled(False)`` (also ``belief.kernels.set_enabled``) turns
them off.

Arrays are batch-first: seekers ``(B, S, 3)`` ``[n, e, h]`` (metres, radians east of north),
targets ``(B, T, 4)`` ``[n, e, vn, ve]`` (metres, m/s), readings ``(B, S, T)`` radians.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.world.sensors import bearing_of

_enabled = os.environ.get("MULTISEEK_KERNELS", "1") != "0"
_same: tuple[bool, bool] | None = None


def set_enabled(flag: bool) -> None:
    """Use the kernels (when numba is installed and they match numpy) or the numpy functions."""
    global _enabled
    _enabled = bool(flag)


def enabled() -> bool:
    """True when the simulator runs the world's step through the kernels (the arctangents by
    numpy where the C library's ``atan2`` is not numpy's here, ``atan2_matches_numpy``)."""
    return _enabled and hypot_and_mod_match_numpy()


def hypot_and_mod_match_numpy() -> bool:
    """True when the C library's ``hypot`` and Python's float ``%`` give numpy's float64
    ``hypot`` and ``mod`` here: the kernels can run (``atan2`` by numpy where it differs)."""
    return _probed()[1]


def matches_numpy() -> bool:
    """True when the kernels' ``atan2``, ``hypot`` and floating ``mod`` give numpy's float64
    ``arctan2``, ``hypot`` and ``mod`` bit for bit on this machine, probed once on random
    pairs over twelve decades, signed zeros and the multiples of 2 pi: the step in one call."""
    atan2_same, rest_same = _probed()
    return atan2_same and rest_same


def atan2_matches_numpy() -> bool:
    """True when the C library's ``atan2`` gives numpy's float64 ``arctan2`` here (not where
    numpy runs its AVX-512 loop): the kernels take the arctangents themselves, else numpy takes
    them between ``move`` and ``read``."""
    return _probed()[0]


def _probed() -> tuple[bool, bool]:
    """``(atan2 the same, hypot and mod the same)`` as numpy's float64 loops, probed once."""
    global _same
    if _same is None:
        _same = (False, False)
        if (compiled := _KERNELS.load()) is not None:
            rng = np.random.default_rng(0)
            y, x = rng.standard_normal((2, 1 << 15)) * 10.0 ** rng.uniform(-6, 6, (2, 1 << 15))
            special = np.array([0.0, -0.0, 1.0, -1.0, np.pi, -np.pi, 2 * np.pi, -2 * np.pi])
            y = np.concatenate([y, np.repeat(special, special.size), 2 * np.pi * np.arange(-9, 9)])
            x = np.concatenate([x, np.tile(special, special.size), np.ones(18)])
            out = np.empty((3, y.size))
            compiled["probe"](y, x, out)
            reference = np.stack([np.arctan2(y, x), np.hypot(y, x), np.mod(y, 2 * np.pi)])
            same = out.view(np.int64) == reference.view(np.int64)
            _same = (bool(same[0].all()), bool(same[1:].all()))
    return _same


class CompiledKernels:
    """A module's numba kernels, compiled by ``build(numba, cache)`` at first use (kept in
    numba's on-disk cache, ``__pycache__`` or ``NUMBA_CACHE_DIR``, where one is writable), or
    why numba could not be loaded (``error``). The world's and the filter's kernels each hold
    one."""

    def __init__(self, build: Callable[[Any, bool], dict[str, Any]]) -> None:
        self._build = build
        #: the compiled kernels by name, once loaded
        self.kernels: dict[str, Any] | None = None
        #: why numba did not load (``"ImportError: ..."``), or None
        self.error: str | None = None

    def load(self) -> dict[str, Any] | None:
        """The kernels, or None where numba does not import (tried once)."""
        if self.kernels is not None or self.error is not None:
            return self.kernels
        try:
            import numba
        except Exception as exc:  # ImportError, or a numba that fails to load its LLVM
            self.error = f"{type(exc).__name__}: {exc}"
            return None
        try:
            self.kernels = self._build(numba, True)
        except RuntimeError:  # no writable cache location (numba's "no locator available")
            self.kernels = self._build(numba, False)
        return self.kernels

    def get(self) -> dict[str, Any]:
        """The kernels; a RuntimeError naming the reason where numba is unavailable."""
        kernels = self.kernels if self.kernels is not None else self.load()
        if kernels is None:
            raise RuntimeError(f"numba kernels unavailable: {self.error}")
        return kernels


def get() -> dict[str, Any]:
    """The compiled world kernels by name; numba must be available."""
    return _KERNELS.get()


def move_and_read(
    seekers: NDArray[np.float64],
    seeker_u: NDArray[np.float64],
    targets: NDArray[np.float64],
    target_velocity: NDArray[np.float64],
    noise: Floats,
    seeker_speed: float,
    dt: float,
    area: float,
    sigma: float,
    clip_targets: bool,
    new_seekers: NDArray[np.float64],
    new_targets: NDArray[np.float64],
    readings: NDArray[np.float64],
) -> None:
    """One world step, compiled: ``move_seekers(seekers, seeker_u)`` into ``new_seekers``,
    ``move_targets(targets, target_velocity, clip=clip_targets)`` into ``new_targets`` and
    ``readings_from_noise(new_seekers, new_targets, noise)`` into ``readings`` (``sigma``
    radians), the numpy functions' numbers. One kernel call where the C library's ``atan2`` is
    numpy's here; else ``move``, numpy's ``arctan2`` (``sensors.bearing_of``) of its steps and
    offsets, and ``read``. Needs ``enabled()``."""
    compiled = get()
    if atan2_matches_numpy():
        compiled["move_and_read"](
            seekers, seeker_u, targets, target_velocity, noise, seeker_speed, dt, area, sigma,
            clip_targets, new_seekers, new_targets, readings,
        )  # fmt: skip
        return
    batch, n_seekers, n_targets = readings.shape
    steps = np.empty((2, batch, n_seekers))
    offsets = np.empty((2, batch, n_seekers, n_targets))
    compiled["move"](
        seekers, seeker_u, targets, target_velocity, seeker_speed, dt, area, clip_targets,
        new_seekers, new_targets, steps, offsets,
    )  # fmt: skip
    step_bearing = bearing_of(steps[0], steps[1])
    offset_bearing = bearing_of(offsets[0], offsets[1])
    compiled["read"](
        seekers, steps, step_bearing, offset_bearing, noise, sigma, new_seekers, readings
    )


# ----------------------------------------------------------------------------- kernels
# Plain Python over arrays, compiled by numba in nopython mode; each line names the numpy
# operation it repeats.

_TWO_PI = 2 * np.pi


def _wrap_2pi(angle: float) -> float:
    """``sensors.wrap_2pi`` of one float: ``mod(angle, 2 pi)`` (Python's float ``%``, which
    numpy's ``mod`` is), then 0.0 where that rounds to 2 pi."""
    mod = angle % _TWO_PI
    return 0.0 if mod >= _TWO_PI else mod


def _probe(y: NDArray[np.float64], x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    for k in range(y.shape[0]):
        out[0, k] = math.atan2(y[k], x[k])
        out[1, k] = math.hypot(y[k], x[k])
        out[2, k] = y[k] % _TWO_PI


def _move(
    seekers: NDArray[np.float64],
    seeker_u: NDArray[np.float64],
    targets: NDArray[np.float64],
    target_velocity: NDArray[np.float64],
    seeker_speed: float,
    dt: float,
    area: float,
    clip_targets: bool,
    new_seekers: NDArray[np.float64],
    new_targets: NDArray[np.float64],
    steps: NDArray[np.float64],
    offsets: NDArray[np.float64],
) -> None:
    """``move_seekers``' positions into ``new_seekers[..., :2]`` and its clipped velocities
    ``u * seeker_speed`` (m/s) into ``steps`` ``(2, B, S)`` [north, east]; ``move_targets(targets,
    target_velocity, clip=clip_targets)`` into ``new_targets``; ``true_bearing``'s offsets
    ``[dn, de]`` (metres) from each moved seeker to each moved target into ``offsets`` ``(2, B,
    S, T)``. The headings and readings need the arctangents of ``steps`` and ``offsets``
    (``_read``)."""
    batch, n_seekers = seekers.shape[0], seekers.shape[1]
    n_targets = targets.shape[1]
    unit_step = dt == 1.0
    for b in range(batch):
        for i in range(n_seekers):
            # clip_norm: u * (1 / maximum(sqrt(u_n^2 + u_e^2), 1))
            un, ue = seeker_u[b, i, 0], seeker_u[b, i, 1]
            norm = math.sqrt(un * un + ue * ue)
            factor = 1.0 / (norm if (norm >= 1.0 or norm != norm) else 1.0)
            un = un * factor * seeker_speed
            ue = ue * factor * seeker_speed
            steps[0, b, i] = un
            steps[1, b, i] = ue
            for axis in range(2):
                step = un if axis == 0 else ue
                pos = seekers[b, i, axis] + (step if unit_step else step * dt)
                pos = pos if (pos >= 0.0 or pos != pos) else 0.0  # np.maximum(pos, 0)
                pos = pos if (pos <= area or pos != pos) else area  # np.minimum(pos, area)
                new_seekers[b, i, axis] = pos
        for j in range(n_targets):
            for axis in range(2):
                velocity = target_velocity[b, j, axis]
                previous = targets[b, j, axis]
                pos = previous + (velocity if unit_step else velocity * dt)
                if clip_targets:  # clipped; the velocity on a clipped axis is the one flown
                    if pos < 0.0 or pos > area:
                        pos = 0.0 if pos < 0.0 else area
                        velocity = (pos - previous) / dt
                elif pos < 0.0:  # reflect_at_walls: -p below 0, 2 area - p above, then clipped
                    pos = -pos
                    velocity = -velocity
                elif pos > area:
                    pos = 2.0 * area - pos
                    velocity = -velocity
                pos = pos if (pos <= area or pos != pos) else area
                pos = pos if (pos >= 0.0 or pos != pos) else 0.0
                new_targets[b, j, axis] = pos
                new_targets[b, j, 2 + axis] = velocity
        for i in range(n_seekers):
            for j in range(n_targets):
                offsets[0, b, i, j] = new_targets[b, j, 0] - new_seekers[b, i, 0]
                offsets[1, b, i, j] = new_targets[b, j, 1] - new_seekers[b, i, 1]


def _read(
    seekers: NDArray[np.float64],
    steps: NDArray[np.float64],
    step_bearing: NDArray[np.float64],
    offset_bearing: NDArray[np.float64],
    noise: NDArray[np.float64],
    sigma: float,
    new_seekers: NDArray[np.float64],
    readings: NDArray[np.float64],
) -> None:
    """``move_seekers``' headings into ``new_seekers[..., 2]`` (the bearing ``step_bearing``
    ``(B, S)`` of each step moved into ``[0, 2 pi)``, the old heading while holding) and
    ``readings_from_noise``' readings into ``readings`` (``offset_bearing`` ``(B, S, T)`` the
    bearings of ``_move``'s offsets), element by element."""
    for b in range(seekers.shape[0]):
        for i in range(seekers.shape[1]):
            heading = seekers[b, i, 2]
            if math.hypot(steps[0, b, i], steps[1, b, i]) > 1e-9:  # heading_of, in [0, 2 pi)
                heading = step_bearing[b, i]
                if heading < 0:
                    heading = heading + _TWO_PI
            new_seekers[b, i, 2] = heading
            for j in range(readings.shape[2]):
                beta = offset_bearing[b, i, j]
                readings[b, i, j] = _wrap_2pi(beta - heading + sigma * noise[b, i, j])


def _move_and_read(
    seekers: NDArray[np.float64],
    seeker_u: NDArray[np.float64],
    targets: NDArray[np.float64],
    target_velocity: NDArray[np.float64],
    noise: NDArray[np.float64],
    seeker_speed: float,
    dt: float,
    area: float,
    sigma: float,
    clip_targets: bool,
    new_seekers: NDArray[np.float64],
    new_targets: NDArray[np.float64],
    readings: NDArray[np.float64],
) -> None:
    """``move_seekers(seekers, seeker_u)`` into ``new_seekers``, ``move_targets(targets,
    target_velocity, clip=clip_targets)`` into ``new_targets`` and
    ``readings_from_noise(new_seekers, new_targets, noise)`` into ``readings``: ``_move``, the
    C library's ``atan2`` of its steps and offsets, and ``_read``, in one call."""
    batch, n_seekers, n_targets = readings.shape
    steps = np.empty((2, batch, n_seekers))
    offsets = np.empty((2, batch, n_seekers, n_targets))
    _move(
        seekers, seeker_u, targets, target_velocity, seeker_speed, dt, area, clip_targets,
        new_seekers, new_targets, steps, offsets,
    )  # fmt: skip
    step_bearing = np.empty((batch, n_seekers))
    offset_bearing = np.empty((batch, n_seekers, n_targets))
    for b in range(batch):
        for i in range(n_seekers):
            step_bearing[b, i] = math.atan2(steps[1, b, i], steps[0, b, i])
            for j in range(n_targets):
                offset_bearing[b, i, j] = math.atan2(offsets[1, b, i, j], offsets[0, b, i, j])
    _read(seekers, steps, step_bearing, offset_bearing, noise, sigma, new_seekers, readings)


def _distances(
    seekers: NDArray[np.float64],
    targets: NDArray[np.float64],
    estimate: NDArray[np.float64],
    safe_distance: float,
    tracking_error: NDArray[np.float64],
    true_distance: NDArray[np.float64],
    collided: NDArray[np.bool_],
) -> None:
    """``Simulator._refresh``'s ``hypot(targets - estimate)`` ``(B, T)`` and ``hypot(targets -
    seekers)`` ``(B, S, T)``, metres, and ``Simulator.step``'s ``collided (B,)``: some seeker
    under ``safe_distance`` of some target."""
    for b in range(seekers.shape[0]):
        near = False
        for j in range(targets.shape[1]):
            tn, te = targets[b, j, 0], targets[b, j, 1]
            tracking_error[b, j] = math.hypot(tn - estimate[b, j, 0], te - estimate[b, j, 1])
            for i in range(seekers.shape[1]):
                distance = math.hypot(tn - seekers[b, i, 0], te - seekers[b, i, 1])
                true_distance[b, i, j] = distance
                near = near or distance < safe_distance
        collided[b] = near


_PYTHON = {"wrap_2pi": _wrap_2pi, "move": _move, "read": _read}


def _build(numba: Any, cache: bool) -> dict[str, Any]:
    """Compile (lazily, at first call) every kernel."""
    jit = numba.njit(nogil=True, cache=cache, fastmath=False, error_model="numpy")
    for name in ("wrap_2pi", "move", "read"):  # the helpers the kernels call, compiled
        globals()[f"_{name}"] = jit(_PYTHON[name])
    return {
        "probe": jit(_probe),
        "move_and_read": jit(_move_and_read),
        "move": _move,
        "read": _read,
        "distances": jit(_distances),
    }


_KERNELS = CompiledKernels(_build)
