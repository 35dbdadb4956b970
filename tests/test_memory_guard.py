"""The memory guard (issue 15): a belief that would not fit in memory is a ValueError, raised
before anything is allocated, for one config (B = 1) and for the batched Simulator."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

import multiseek
import multiseek.config
from multiseek.config import MEMORY_CHECK_FLOOR, ScenarioConfig, belief_bytes
from multiseek.sim import Simulator

GIB = 2**30


@pytest.fixture
def sixteen_gib(monkeypatch: pytest.MonkeyPatch) -> None:
    """A machine with 16 GiB available, whatever this one has."""
    monkeypatch.setattr(multiseek.config, "available_memory_bytes", lambda: 16 * GIB)


def peak_bytes_of(fn) -> int:
    tracemalloc.start()
    try:
        fn()
    finally:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    return peak


def test_a_billion_particles_is_a_value_error_naming_the_fields_and_bytes(sixteen_gib) -> None:
    def make_env() -> None:
        with pytest.raises(ValueError) as info:
            multiseek.parallel_env(n_particles=10**9)
        message = str(info.value)
        assert "n_particles=1000000000" in message and "n_targets=1" in message
        assert f"({belief_bytes(ScenarioConfig(), 1) * 10**9 // 2000} bytes)" in message
        assert "16.0 GiB" in message

    # nothing of the belief's size was allocated before the error
    assert peak_bytes_of(make_env) < 64 * 2**20


def test_the_guard_uses_this_machines_memory() -> None:
    # 10**12 particles (about 150 TB) fit on no machine; nothing is allocated
    with pytest.raises(ValueError, match=r"n_particles=1000000000000.*bytes"):
        ScenarioConfig(n_particles=10**12)
    with pytest.raises(ValueError, match="n_particles"):
        ScenarioConfig(belief="ekf", n_particles=10**12)
    assert multiseek.config.available_memory_bytes() > 0


def test_the_batched_simulator_names_the_batch_size() -> None:
    config = ScenarioConfig(n_particles=2000, n_targets=2)  # fine for one environment
    b = 10**9

    def make_simulator() -> None:
        with pytest.raises(ValueError) as info:
            Simulator(config, batch_size=b)
        message = str(info.value)
        assert f"batch_size={b}" in message and "n_targets=2" in message
        assert f"({belief_bytes(config, b)} bytes)" in message

    assert peak_bytes_of(make_simulator) < 64 * 2**20


def test_the_ukf_and_ekf_beliefs_are_guarded_in_the_simulator(sixteen_gib) -> None:
    for belief in ("ekf", "ukf"):
        config = ScenarioConfig(belief=belief, n_particles=10**5)
        with pytest.raises(ValueError, match="batch_size=100000"):
            Simulator(config, batch_size=10**5)
    from multiseek.belief.ukf import UKFBelief

    with pytest.raises(ValueError, match="batch_size=100000"):
        UKFBelief(ScenarioConfig(belief="ukf", n_particles=10**5), 10**5)


def test_small_beliefs_never_read_the_machines_memory(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail() -> int:
        raise AssertionError("read the machine's memory for a small belief")

    monkeypatch.setattr(multiseek.config, "available_memory_bytes", fail)
    config = ScenarioConfig(n_particles=20_000, n_seekers=3, n_targets=3)
    assert belief_bytes(config, 4) < MEMORY_CHECK_FLOOR
    Simulator(config, batch_size=4)


def test_the_estimate_is_linear_in_batch_targets_and_particles() -> None:
    base = ScenarioConfig()
    one = belief_bytes(base, 1)
    assert belief_bytes(base, 8) == 8 * one
    assert belief_bytes(base.replace(n_targets=3), 1) == 3 * one
    assert belief_bytes(base.replace(n_particles=4000), 1) == 2 * one
    # more seekers, more likelihood temporaries (B, S, T, N)
    assert belief_bytes(base.replace(n_seekers=4), 1) > one


@pytest.mark.parametrize(
    ("belief", "resample_ess", "n_seekers", "n_targets"),
    [
        ("particle", 1.0, 1, 1),
        ("particle", 1.0, 3, 2),
        ("particle", 0.5, 1, 1),
        ("particle", 0.5, 2, 3),
        ("ekf", 1.0, 1, 1),
        ("ekf", 1.0, 3, 2),
    ],
)
def test_the_estimate_bounds_the_measured_peak_of_a_few_steps(
    belief: str, resample_ess: float, n_seekers: int, n_targets: int
) -> None:
    config = ScenarioConfig(
        belief=belief,
        resample_ess=resample_ess,
        n_seekers=n_seekers,
        n_targets=n_targets,
        n_particles=20_000,
    )
    b = 2

    def run() -> None:
        sim = Simulator(config, b)
        sim.reset([np.random.default_rng(i) for i in range(b)])
        for _ in range(3):
            sim.step(np.zeros((b, n_seekers, 2)))
            sim.belief.image()
            sim.belief.spread()

    run()  # compile the kernels and fill the caches first
    assert peak_bytes_of(run) <= belief_bytes(config, b)
