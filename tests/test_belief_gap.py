"""``benchmarks/belief_gap.py`` (docs/belief.md, "The filter's share of the gap"): the split of
the closed-loop gap into the filter's and the flight's shares, on made-up episodes whose answers
are known, and one real episode through the script's harness."""

from __future__ import annotations

import math

import numpy as np
import pytest
from script_helpers import load_benchmark

belief_gap = load_benchmark("belief_gap")
belief_study = load_benchmark("belief_study")


def test_the_two_shares_add_up_to_the_gap() -> None:
    rng = np.random.default_rng(0)
    episodes = [
        {"seed": k, "flown_2k": 2.3 + a, "replay_50k": 2.25 + b, "flown_50k": 2.2 + c}
        for k, (a, b, c) in enumerate(rng.normal(0.0, 0.1, (40, 3)))
    ]
    row = belief_gap.summarize(episodes)
    flown_2k = np.array([e["flown_2k"] for e in episodes])
    replay = np.array([e["replay_50k"] for e in episodes])
    flown_50k = np.array([e["flown_50k"] for e in episodes])
    assert row["episodes"] == 40
    assert row["flown_2k"]["mean"] == pytest.approx(flown_2k.mean())
    assert row["gap"]["mean"] == pytest.approx((flown_2k - flown_50k).mean())
    assert row["filter_share"]["mean"] == pytest.approx((flown_2k - replay).mean())
    assert row["gap"]["mean"] == pytest.approx(
        row["filter_share"]["mean"] + row["flight_share"]["mean"]
    )
    assert row["gap"]["relative"] == pytest.approx(row["gap"]["mean"] / flown_50k.mean())
    # the paired interval: 1.96 standard errors of the per-episode differences
    diff = replay - flown_50k
    half = 1.959963984540054 * diff.std(ddof=1) / math.sqrt(len(diff))
    assert row["flight_share"]["ci95"] == pytest.approx(half, rel=1e-6)
    assert row["flown_2k_lost"] == 0


def test_an_episode_through_the_harness_matches_the_belief_study() -> None:
    """The replayed default filter equals the flown one (the script raises otherwise), and both
    flown figures are the belief study's own for that seed."""
    variants = {"default_again": {}, "ess0.5": {"resample_ess": 0.5}}
    out = belief_gap.run(("circle", "patrol", [3], variants, True, {}))
    (episode,) = out["episodes"]
    # a variant with no fields is the default filter replayed: the flown figure exactly
    assert episode["default_again"] == episode["flown_2k"]
    assert episode["ess0.5"] != episode["flown_2k"]
    study = {
        name: belief_study.episodes("circle", "patrol", range(3, 4), overrides=overrides)
        for name, overrides in (("flown_2k", {}), ("flown_50k", belief_gap.REFERENCE))
    }
    for name, result in study.items():
        assert episode[name] == pytest.approx(result["per_episode"][0], abs=1e-12)
    assert 0.0 < episode["replay_50k"] < 10.0
    row = belief_gap.summarize(out["episodes"] * 2, tuple(variants))
    assert row["default_again_gain"]["mean"] == 0.0
    assert row["ess0.5_share"]["mean"] == pytest.approx(episode["ess0.5"] - episode["replay_50k"])


def test_the_flown_filters_fields_set_the_flight_and_every_variant() -> None:
    """``--fields`` flies the default filter with those fields (here the margin 0, the default
    before 2026-12-25): its flight is the belief study's with those overrides, a variant with
    no fields of its own is that filter replayed (the flown figure exactly), and a variant's
    fields go on top (the margin 0.5 again replays another filter)."""
    margin0 = {"rao_blackwellised_box_margin": 0.0}
    variants = {"inherits": {}, "margin0.5": {"rao_blackwellised_box_margin": 0.5}}
    out = belief_gap.run(("circle", "patrol", [3], variants, False, margin0))
    (episode,) = out["episodes"]
    study = belief_study.episodes("circle", "patrol", range(3, 4), overrides=margin0)
    assert episode["flown_2k"] == pytest.approx(study["per_episode"][0], abs=1e-12)
    assert episode["inherits"] == episode["flown_2k"]
    assert episode["margin0.5"] != episode["flown_2k"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--variants", '{"x": {"n_particle": 5}}'], "--variants 'x'"),
        (["--fields", '{"rao_blackwellised_box_margin": -1}'], "--fields"),
    ],
)
def test_a_bad_field_is_refused_before_any_run(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    import sys

    before = sys.argv
    sys.argv = ["belief_gap.py", *argv]
    try:
        with pytest.raises(SystemExit):
            belief_gap.main()
    finally:
        sys.argv = before
    assert message in capsys.readouterr().err
