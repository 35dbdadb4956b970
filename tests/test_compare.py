"""``multiseek compare`` end to end and its argument checks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from baselines.base import make
from baselines.evaluate import compare
from baselines.render_episode import scenario
from multiseek.cli import main
from multiseek.env import MultiSeekEnv
from multiseek.rollout import Episode, rollout
from multiseek.world.sensors import true_bearing, wrap_pi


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
            "path_information",
            "paper_settled_error",
            "tracking_error_settled_ci95",
            "localized_fraction",
            "per_episode",
        ):
            assert key in row, (name, key)
        assert 0 <= row["collision_rate"] <= 1
    assert (
        data["results"]["circle"]["tracking_error_settled"]
        < data["results"]["hover"]["tracking_error_settled"]
    )
    assert fig.stat().st_size > 10_000
    assert "settled" in capsys.readouterr().out


def _noise(episode: Episode, sigma: float) -> np.ndarray:
    """The sensor noise ``(K, S, T)`` of a recorded episode in units of ``sigma``: each
    reading minus the noiseless bearing relative to the heading, wrapped to ``[-pi, pi)``."""
    seekers, targets = np.array(episode.seekers[1:]), np.array(episode.targets[1:])
    clean = true_bearing(seekers, targets) - seekers[:, :, None, 2]
    return np.asarray(wrap_pi(np.array(episode.measurements) - clean)) / sigma


def test_common_random_numbers_two_controllers_meet_the_same_world() -> None:
    """Episode ``k`` of every controller is drawn from seed ``seed + k``: a controller that
    hovers and one that orbits meet the same target (initial state and whole patrol
    trajectory) and the same sensor noise, though they fly apart and read other bearings."""
    config = scenario("patrol", 1)
    env = MultiSeekEnv(config=config)
    runs = {}
    for name in ("hover", "circle"):
        policies = dict.fromkeys(env.seekers, make(name, config, seed=0))
        runs[name] = [rollout(env, policies, seed=seed, record=True) for seed in (0, 1)]
    for hover, circle in zip(runs["hover"], runs["circle"], strict=True):
        np.testing.assert_array_equal(np.array(hover.targets), np.array(circle.targets))
        assert not np.allclose(np.array(hover.seekers), np.array(circle.seekers))
        assert not np.allclose(np.array(hover.measurements), np.array(circle.measurements))
        noise = _noise(hover, config.bearing_sigma)
        np.testing.assert_allclose(_noise(circle, config.bearing_sigma), noise, atol=1e-9)
        assert 0.5 < noise.std() < 2.0  # standard normal draws, not zeros
    # and the episodes of one seed differ from those of the next
    assert not np.array_equal(runs["hover"][0].targets[0], runs["hover"][1].targets[0])


def test_compare_runs_every_controller_on_the_same_targets() -> None:
    """``compare`` gives every controller episode ``seed + k``: the first episode's target
    trajectory it keeps for the plot is the same for two different controllers."""
    result = compare(["hover", "circle"], episodes=2, workers=1, floor=False, progress=False)
    hover, circle = (result.records[n][0].trajectory for n in ("hover", "circle"))
    assert hover is not None and circle is not None
    np.testing.assert_array_equal(hover["targets"], circle["targets"])
    assert not np.allclose(hover["seekers"], circle["seekers"])
    assert [r.seed for r in result.records["circle"]] == [0, 1]


@pytest.fixture
def no_episodes(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any episode run is a test failure (the checks must come first)."""

    def forbidden(*args: object, **kwargs: object) -> None:
        raise AssertionError("an episode ran before the arguments were checked")

    monkeypatch.setattr("baselines.evaluate.run_chunk", forbidden)


def test_compare_with_continuous_actions_flies_velocities(tmp_path: Path) -> None:
    """``--action-mode continuous``: the scenario's seekers take velocities (greedy's are its
    13 discrete ones, as float32: the episodes agree to rounding at first, then drift)."""
    runs = {}
    for mode in ("discrete", "continuous"):
        out = tmp_path / f"{mode}.json"
        argv = ["compare", "--controllers", "greedy", "--episodes", "1", "--workers", "1"]
        argv += ["--no-floor", "--no-progress", "--action-mode", mode, "--json", str(out)]
        assert main(argv) == 0
        runs[mode] = json.loads(out.read_text())
    assert runs["continuous"]["config"]["action_mode"] == "continuous"
    assert runs["discrete"]["config"]["action_mode"] == "discrete"
    settled = [r["results"]["greedy"]["tracking_error_settled"] for r in runs.values()]
    assert all(0 < x < 10 for x in settled)


@pytest.mark.parametrize(
    "argv",
    [
        ["compare", "--controllers", "hover,warp"],
        ["compare", "--controllers", "hover,hover"],
        ["compare", "--episodes", "0"],
        ["compare", "--n-seekers", "0"],
        ["compare", "--workers", "-1"],
        ["compare", "--target", "nowhere"],
        ["compare", "--json", "/dev/null/c.json"],
        ["compare", "--plot", "/dev/null/c.png"],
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


@pytest.mark.parametrize(
    "error", [ImportError("no module named 'x'"), OSError("no such file"), ValueError("misfit")]
)
def test_a_missing_package_or_model_reads_unavailable(
    monkeypatch: pytest.MonkeyPatch, error: Exception
) -> None:
    """A controller that can't be built for want of a package, a model file or a fitting
    model is a one-line ValueError "unavailable" (and ``buildable_controllers`` skips it)."""
    from baselines import base, evaluate

    def missing(config: object, seed: object = None, **kwargs: object) -> base.Controller:
        raise error

    base.available()  # load the built-in registry first
    monkeypatch.setitem(base._REGISTRY, "probe", missing)
    with pytest.raises(ValueError, match=f"controller 'probe' is unavailable: {error}") as info:
        evaluate.build_controller("probe", scenario("patrol"))
    assert info.value.__cause__ is error
    monkeypatch.setattr(evaluate, "available", lambda: ["probe"])
    assert evaluate.buildable_controllers(scenario("patrol")) == (
        [],
        {"probe": f"controller 'probe' is unavailable: {error}"},
    )


def test_a_bug_in_a_controller_propagates_as_it_is(monkeypatch: pytest.MonkeyPatch) -> None:
    """A KeyError raised inside a controller's ``__init__`` is a bug, not an unavailable
    controller: it reaches the caller unwrapped, through ``check_setup`` as well."""
    from baselines import base
    from baselines.evaluate import build_controller, check_setup

    class Probe(base.Controller):
        def __init__(self, config: object, seed: object = None) -> None:
            settings: dict[str, int] = {}
            self.samples = settings["no such key"]

        def act(self, observation: object, view: object) -> int:  # pragma: no cover
            return 0

    base.available()
    monkeypatch.setitem(base._REGISTRY, "probe", Probe)
    with pytest.raises(KeyError, match="no such key"):
        build_controller("probe", scenario("patrol"))
    with pytest.raises(KeyError, match="no such key"):
        check_setup(["hover", "probe"], scenario("patrol"), "patrol")


def test_a_controller_named_with_its_model_file_flies_that_file() -> None:
    """``NAME=PATH`` is the learned controller NAME flying the model PATH: the shipped file
    given by its path flies the same episodes as the shipped controller."""
    pytest.importorskip("stable_baselines3")
    from baselines.learned import MODELS_DIR

    spec = f"dqn={MODELS_DIR / 'dqn.zip'}"
    result = compare(["dqn", spec], episodes=2, workers=1, floor=False, progress=False)
    for a, b in zip(result.records["dqn"], result.records[spec], strict=True):
        assert a.metrics == b.metrics
    # make itself takes the form, so every command that builds controllers by name does
    from baselines.learned import LearnedController

    built = make(spec, scenario("patrol"))
    assert isinstance(built, LearnedController) and built.path == MODELS_DIR / "dqn.zip"
    for bad, words in (("circle=x.zip", "needs a learned controller"), ("dqn=", "no model path")):
        with pytest.raises(ValueError, match=words):
            compare([bad], episodes=1, workers=1, floor=False, progress=False)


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
    records = one.records["mpc"]
    assert [len(r.decision_ms) for r in records] == [config.max_steps] * 2  # one per step
    assert [len(r.decision_cpu_ms) for r in records] == [config.max_steps] * 2
    assert row["decision_ms"] == np.median([t for r in records for t in r.decision_ms])
    assert row["decision_cpu_ms"] == np.median([t for r in records for t in r.decision_cpu_ms])
    two = compare(
        ["hover", "mpc"], episodes=2, workers=2, floor=False, progress=False, config=config
    )
    assert two.summary()["mpc"]["tracking_error"] == row["tracking_error"]


def test_decision_time_is_per_step_and_seeker() -> None:
    """A team planner solves at a step's first seeker call and serves the others from it: the
    median over calls would be a median of cache hits. The time is the step's calls over S."""
    from multiseek.rollout import step_ms_per_seeker

    calls = [30.0, 0.01, 28.0, 0.01, 32.0, 0.02]  # three steps of two seekers
    assert step_ms_per_seeker(calls, 2) == [15.005, 14.005, 16.01]
    assert step_ms_per_seeker(calls, 1) == calls  # one seeker: each call is a step
    with pytest.raises(ValueError, match="does not divide"):
        step_ms_per_seeker(calls, 4)
