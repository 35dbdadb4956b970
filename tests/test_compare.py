"""``multiseek compare`` end to end and its argument checks."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from multiseek.cli import main


def test_compare_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out, fig = tmp_path / "c.json", tmp_path / "c.png"
    argv = ["compare", "--controllers", "hover,circle", "--episodes", "2", "--workers", "1"]
    argv += ["--no-floor", "--json", str(out), "--plot", str(fig)]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    assert data["episodes"] == 2 and data["target"] == "patrol"
    assert data["config"]["n_particles"] == 2000
    for name in ("hover", "circle"):
        row = data["results"][name]
        for key in (
            "tracking_error",
            "tracking_error_settled",
            "collision_rate",
            "average_cost",
            "time_to_localize",
            "decision_ms",
            "bound_settled",
            "efficiency",
        ):
            assert key in row, (name, key)
        assert 0 <= row["collision_rate"] <= 1
    assert (
        data["results"]["circle"]["tracking_error_settled"]
        < data["results"]["hover"]["tracking_error_settled"]
    )
    assert fig.stat().st_size > 10_000
    assert "settled" in capsys.readouterr().out


def test_common_random_numbers(tmp_path: Path) -> None:
    """The same controller twice sees the same episodes: identical figures."""
    from baselines.evaluate import compare

    a = compare(["random"], episodes=2, workers=1, floor=False, progress=False).summary()
    b = compare(["random"], episodes=2, workers=1, floor=False, progress=False).summary()
    assert a["random"]["tracking_error"] == b["random"]["tracking_error"]


@pytest.fixture
def no_episodes(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any episode run is a test failure (the checks must come first)."""

    def forbidden(*args: object, **kwargs: object) -> None:
        raise AssertionError("an episode ran before the arguments were checked")

    monkeypatch.setattr("baselines.evaluate.run_chunk", forbidden)


@pytest.mark.parametrize(
    "argv",
    [
        ["compare", "--controllers", "hover,warp"],
        ["compare", "--controllers", "hover,hover"],
        ["compare", "--episodes", "0"],
        ["compare", "--n-seekers", "0"],
        ["compare", "--workers", "-1"],
        ["compare", "--target", "nowhere"],
        ["compare", "--json", "/no/such/folder/c.json"],
        ["compare", "--plot", "/no/such/folder/c.png"],
        ["compare", "--plot", "c.unknown-format"],
    ],
)
def test_bad_arguments_fail_at_once(
    argv: list[str], capsys: pytest.CaptureFixture, no_episodes: None
) -> None:
    code = main(argv)
    assert code != 0
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("multiseek compare: error:"), err
    assert "compare:" not in captured.out  # no progress, no table


def test_unavailable_controller_fails_at_once(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture, no_episodes: None
) -> None:
    """A registered controller that cannot be built (a missing model file) is named in one
    line before any episode runs."""
    from baselines import base

    def missing(config: object, seed: object = None, **kwargs: object) -> base.Controller:
        raise FileNotFoundError("multiseek/models/broken.zip: no such file\nmore detail")

    base.available()  # load the built-in registry first
    monkeypatch.setitem(base._REGISTRY, "broken", missing)
    assert main(["compare", "--controllers", "hover,broken", "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "multiseek compare: error: controller 'broken' is unavailable: "
        "multiseek/models/broken.zip: no such file"
    ]


def test_unavailable_evasive_target_fails_at_once(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture, no_episodes: None
) -> None:
    import baselines.evasive

    def missing(*args: object, **kwargs: object) -> None:
        raise FileNotFoundError("no shipped evasive target")

    monkeypatch.setattr(baselines.evasive, "load_evasive_target", missing)
    code = main(["compare", "--controllers", "hover", "--target", "evasive", "--episodes", "1"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "evasive target is unavailable" in err[0], err


def test_mpc_fallbacks_and_cpu_times_in_the_results() -> None:
    """Python API on a light scene: the MPC's fallback count and the decision times (wall
    clock and thread CPU) are reported; the pool of 2 workers gives the figures of 1."""
    from baselines.evaluate import compare
    from multiseek.config import ScenarioConfig

    config = ScenarioConfig(n_particles=300, max_steps=30)
    one = compare(["mpc"], episodes=2, workers=1, floor=False, progress=False, config=config)
    row = one.summary()["mpc"]
    assert row["fallbacks"] == 0
    assert row["decision_ms"] > 0 and row["decision_cpu_ms"] > 0
    two = compare(
        ["hover", "mpc"], episodes=2, workers=2, floor=False, progress=False, config=config
    )
    assert two.summary()["mpc"]["tracking_error"] == row["tracking_error"]
