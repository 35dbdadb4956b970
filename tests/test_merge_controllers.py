"""``benchmarks/merge_controllers.py``: a rerun's controllers replace theirs in place, the
others stay as they were, and the merge is recorded; files of other episodes are refused."""

from __future__ import annotations

import pytest
from script_helpers import load_benchmark

merge_controllers = load_benchmark("merge_controllers")


def _compare(rows: dict[str, float], episodes: int = 100) -> dict:
    return {"episodes": episodes, "seed": 0, "results": {k: {"e": v} for k, v in rows.items()}}


def test_rows_replaced_in_place_and_recorded() -> None:
    base = _compare({"circle": 1.0, "td3": 3.0, "dqn": 4.0})
    out = merge_controllers.merge(base, _compare({"td3": 2.5, "sac": 9.0}), "retrained", "cmd")
    assert list(out["results"]) == ["circle", "td3", "dqn", "sac"]
    assert out["results"]["td3"] == {"e": 2.5} and out["results"]["circle"] == {"e": 1.0}
    assert out["merged"][-1]["controllers"] == ["td3", "sac"]
    assert base["results"]["td3"] == {"e": 3.0}  # the input is left as it was


def test_suite_tables_merge_per_target_and_old_records_are_kept() -> None:
    base = {
        "episodes": 10,
        "seed": 0,
        "targets": {t: _compare({"circle": 1.0, "td3": 3.0}, 10) for t in ("patrol", "zigzag")},
        "merged": {"greedy": "earlier"},
    }
    new = {"episodes": 10, "seed": 0, "targets": {"zigzag": _compare({"td3": 2.0}, 10)}}
    out = merge_controllers.merge(base, new, "retrained", "cmd")
    assert out["targets"]["zigzag"]["results"]["td3"] == {"e": 2.0}
    assert out["targets"]["patrol"]["results"]["td3"] == {"e": 3.0}
    assert out["merged"]["greedy"] == "earlier" and "retrained" in out["merged"]["td3"]


def test_other_episodes_are_refused() -> None:
    with pytest.raises(ValueError, match="episodes"):
        merge_controllers.merge(_compare({"a": 1.0}), _compare({"a": 2.0}, 50), "why", "cmd")
