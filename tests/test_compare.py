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
    assert data["results"]["circle"]["tracking_error_settled"] < data["results"]["hover"][
        "tracking_error_settled"
    ]
    assert fig.stat().st_size > 10_000
    assert "settled" in capsys.readouterr().out


def test_common_random_numbers(tmp_path: Path) -> None:
    """The same controller twice sees the same episodes: identical figures."""
    from baselines.evaluate import compare

    a = compare(["random"], episodes=2, workers=1, floor=False, progress=False).summary()
    b = compare(["random"], episodes=2, workers=1, floor=False, progress=False).summary()
    assert a["random"]["tracking_error"] == b["random"]["tracking_error"]


@pytest.mark.parametrize(
    "argv",
    [
        ["compare", "--controllers", "hover,warp"],
        ["compare", "--episodes", "0"],
        ["compare", "--json", "/no/such/folder/c.json"],
        ["compare", "--plot", "/no/such/folder/c.png"],
    ],
)
def test_bad_arguments_fail_at_once(argv: list[str], capsys: pytest.CaptureFixture) -> None:
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse's own checks
        code = int(exit_.code or 0)
    assert code != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err and err[-1].startswith(("multiseek", "usage")) or "error" in err[-1]
    assert "compare:" not in capsys.readouterr().out  # no episode ran
