"""benchmarks/tune_controllers.py: the selection rule, the paired differences and a tiny
tuning run on the tuning seeds (10,000 and up, never the evaluation seeds 0-99)."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
from script_helpers import load_benchmark

from multiseek.metrics import Z_95


@pytest.fixture(scope="module")
def tune() -> ModuleType:
    return load_benchmark("tune_controllers")


def point(settled: float, collisions: float, ci: list[float] | None = None) -> dict[str, Any]:
    return {
        "tracking_error_settled": settled,
        "collision_rate": collisions,
        "settled_minus_incumbent_ci95": ci,
    }


def test_choose_without_a_value_in_force(tune: ModuleType) -> None:
    points = [point(1.5, 0.03), point(2.0, 0.004), point(1.9, 0.005), point(2.5, 0.0)]
    assert tune.choose(points) == 2  # 1.5 m breaks the 0.5 % cap; 0.5 % itself is allowed
    assert tune.choose(points, max_collision_rate=0.05) == 0
    assert tune.choose([point(1.0, 0.02), point(3.0, 0.01)]) == 1  # none under: fewest
    with pytest.raises(ValueError, match="at least one"):
        tune.choose([])
    with pytest.raises(ValueError, match="incumbent"):
        tune.choose(points, incumbent=4)


def test_choose_keeps_the_value_in_force_unless_significantly_better(tune: ModuleType) -> None:
    points = [
        point(1.8, 0.001, [-0.3, 0.05]),  # lower, but not with 95 % confidence
        point(2.0, 0.002, [0.0, 0.0]),  # in force
        point(1.9, 0.003, [-0.2, -0.01]),  # significantly lower
        point(1.7, 0.02, [-0.5, -0.2]),  # lowest, but over the cap
    ]
    assert tune.choose(points, incumbent=1) == 2
    points[2]["settled_minus_incumbent_ci95"] = [-0.2, 0.01]
    assert tune.choose(points, incumbent=1) == 1  # nothing significantly better: it stays
    # the value in force over the cap: the lowest error under it, significant or not
    assert tune.choose(points, incumbent=3) == 0


def test_paired_difference_known_answer(tune: ModuleType) -> None:
    reference = [{"seed": s, "m": float(s)} for s in (10, 11, 12)]
    records = [{"seed": s, "m": float(s) + d} for s, d in ((12, 3.0), (10, 1.0), (11, 2.0))]
    mean, ci = tune.paired(records, reference, "m")
    assert mean == pytest.approx(2.0)
    half = Z_95 * 1.0 / 3**0.5  # differences 1, 2, 3: standard deviation 1
    assert ci == pytest.approx([2.0 - half, 2.0 + half])


def test_a_tiny_tuning_run_uses_the_tuning_seeds(
    tune: ModuleType, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    stages = (
        tune.Stage("circle", "radius", (22.0, 25.0)),
        tune.Stage("circle", "gain", (2.0, 3.0)),
    )
    monkeypatch.setattr(tune, "STAGES", {"circle": stages})
    sections = tune.Tuner(["circle"], workers=1, max_episodes=2).run()
    circle = sections["circle"]
    assert circle["defaults"] == {"radius": 25.0, "gain": 2.0}
    first, second = circle["stages"]
    assert first["seeds"] == [10_000, 10_001] and first["episodes"] == 2
    for stage in (first, second):
        seeds = [[r["seed"] for r in p["per_episode"]] for p in stage["points"]]
        assert seeds == [[10_000, 10_001]] * 2
        incumbent = next(p for p in stage["points"] if p["value"] == stage["incumbent"])
        assert incumbent["settled_minus_incumbent"] == 0.0
        index = stage["points"].index(incumbent)
        chosen = stage["points"][tune.choose(stage["points"], index)]
        assert stage["chosen"] == chosen["value"]
    assert second["fixed"] == {"radius": first["chosen"]}
    assert circle["chosen"] == {"radius": first["chosen"], "gain": second["chosen"]}
    text = tune.markdown({"command": "cmd", "rule": tune.RULE, "controllers": sections})
    assert "seeds 10,000 and" in text and "| circle | `radius` | 25.0 |" in text


def test_tuner_rejects_bad_input(tune: ModuleType) -> None:
    with pytest.raises(ValueError, match="unknown controllers"):
        tune.Tuner(["nope"], workers=1)
    with pytest.raises(ValueError, match="workers"):
        tune.Tuner(["circle"], workers=0)
    with pytest.raises(ValueError, match="max_episodes"):
        tune.Tuner(["circle"], workers=1, max_episodes=1)
