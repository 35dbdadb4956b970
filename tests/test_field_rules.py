"""The field rules of ``multiseek.config`` (``number``, ``positive``, ``within``, ``one_of``,
``check_fields``) and the controllers' parameter checks built on them."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from baselines.base import make
from multiseek.config import (
    ChoiceRule,
    NumberRule,
    ScenarioConfig,
    check_fields,
    non_negative,
    number,
    one_of,
    positive,
    within,
)
from multiseek.integrations.curves import curve_panels, table_row


@dataclass(frozen=True)
class _Settings:
    count: int = positive(3, integer=True)
    weight: float = non_negative(0.5)
    share: float = within(0.2, 0.0, 1.0)
    discount: float = number(0.9, above=0, maximum=1)
    limit: float | None = positive(None, optional=True)
    mode: str = one_of("a", ("a", "b"))
    free: float = -7.0

    def __post_init__(self) -> None:
        check_fields(self)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("count", 0, "_Settings.count must be positive, got 0"),
        ("count", 2.0, "_Settings.count must be an integer, got 2.0"),
        ("count", True, "_Settings.count must be an integer, got True"),
        ("weight", -0.1, "_Settings.weight must be non-negative, got -0.1"),
        ("weight", "x", "_Settings.weight must be a number, got 'x'"),
        ("weight", float("inf"), "_Settings.weight must be finite, got inf"),
        ("share", 1.5, r"_Settings.share must lie in \[0.0, 1.0\], got 1.5"),
        ("discount", 0.0, r"_Settings.discount must lie in \(0, 1\], got 0.0"),
        ("limit", 0.0, "_Settings.limit must be positive, got 0.0"),
        ("mode", "c", r"_Settings.mode must be one of \('a', 'b'\), got 'c'"),
    ],
)
def test_a_broken_rule_names_the_field_and_value(field: str, value: object, message: str) -> None:
    with pytest.raises(ValueError, match=f"^{message}$"):
        _Settings(**{field: value})  # type: ignore[arg-type]


def test_fields_that_obey_their_rules_pass() -> None:
    s = _Settings(count=1, weight=0, share=1.0, discount=1.0, limit=2.5, mode="b", free=-1e9)
    assert (s.count, s.limit, s.mode) == (1, 2.5, "b")
    assert _Settings().limit is None
    assert NumberRule(minimum=1).problem(0) == "be at least 1"
    assert NumberRule(maximum=2).problem(3) == "be at most 2"
    assert ChoiceRule(("x",), optional=True).problem(None) is None


def test_controller_parameters_are_checked() -> None:
    config = ScenarioConfig()
    with pytest.raises(ValueError, match=r"^circle team_speed must lie in"):
        make("circle", config, team_speed=0.0)
    with pytest.raises(ValueError, match=r"^greedy samples must be an integer, got 2\.5$"):
        make("greedy", config, samples=2.5)
    with pytest.raises(ValueError, match=r"^circle radius must be positive, got -1\.0$"):
        make("circle", config, radius=-1.0)


def test_curve_panels_save_and_table_row(tmp_path: Path) -> None:
    path = tmp_path / "curves.png"
    with curve_panels(path, "title", 2, (6, 3), "env steps") as axes:
        axes[0].plot([0, 1], [1, 2])
    assert path.stat().st_size > 0
    with pytest.raises(RuntimeError), curve_panels(tmp_path / "none.png", "", 2, (6, 3), "x"):
        raise RuntimeError("drawing failed")
    assert not (tmp_path / "none.png").exists()
    assert table_row({"a": 1, "b": 2}, ("b", "c", "a")) == [2, None, 1]
