"""The command line end to end: bench, render, and bad arguments."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from multiseek.cli import main

BENCH_KEYS = {
    "single_env_steps_per_s",
    "batched_env_steps_per_s",
    "batch_size",
    "particles",
    "pf_update_us",
    "backend",
    "device",
    "threads",
    "kernels",
    "repeats",
    "load_average",
    "machine",
}
BENCH_SPEEDS = ("single_env_steps_per_s", "batched_env_steps_per_s", "pf_update_us")


def _printed_figures(out: str) -> dict[str, str]:
    """The ``figure -> value`` rows of the bench table printed to stdout."""
    rows = {}
    for line in out.splitlines():
        cells = [c.strip() for c in line.strip().strip("│").split("│")]
        if len(cells) == 2 and cells[0] in BENCH_KEYS:
            rows[cells[0]] = cells[1]
    return rows


def _assert_bench_figures(data: dict, printed: dict[str, str], batch_size: int) -> None:
    """The JSON holds every figure, each speed is a finite float, and the table printed the
    same figures (to its 4 significant digits, thousands without decimals)."""
    assert BENCH_KEYS <= set(data), BENCH_KEYS - set(data)
    assert data["batch_size"] == batch_size and data["particles"] == 2000
    assert data["repeats"] == 1
    for key in BENCH_SPEEDS:
        assert isinstance(data[key], float) and math.isfinite(data[key]), (key, data[key])
        shown = float(printed[key].replace(",", ""))
        assert shown == pytest.approx(data[key], rel=5e-4, abs=0.5), (key, shown, data[key])
    assert printed["kernels"] == data["kernels"] and printed["backend"] == data["backend"]


def test_bench_writes_the_spec_json(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "bench.json"
    assert main(["bench", "--episodes", "1", "--batch-size", "8", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    _assert_bench_figures(data, _printed_figures(capsys.readouterr().out), batch_size=8)
    assert data["kernels"].startswith("numba ") or data["kernels"].startswith("off")


def test_bench_without_kernels_reports_it(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from multiseek.belief import kernels

    before = kernels.enabled()
    out = tmp_path / "bench.json"
    argv = ["bench", "--no-kernels", "--episodes", "1", "--batch-size", "4"]
    try:
        assert main([*argv, "--json", str(out)]) == 0
    finally:
        kernels.set_enabled(before)
    data = json.loads(out.read_text())
    _assert_bench_figures(data, _printed_figures(capsys.readouterr().out), batch_size=4)
    assert data["kernels"].startswith("off")


def test_bench_peer_says_why_it_did_not_run(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A pyfebol loop that fails (a missing dependency, as pyfebol 0.5.4 without
    fast_histogram) leaves no figure and the reason in ``peer_error``."""
    from multiseek import benchmark

    monkeypatch.setattr(benchmark, "PEER_LOOP", "import fast_histogram_missing_for_the_test")
    out = tmp_path / "bench.json"
    argv = ["bench", "--peer", "--episodes", "1", "--batch-size", "4", "--json", str(out)]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    assert data["peer_steps_per_s"] is None and data["single_env_vs_peer"] is None
    assert "ModuleNotFoundError" in data["peer_error"], data["peer_error"]
    assert "fast_histogram_missing_for_the_test" in data["peer_error"]
    assert "peer_error" in capsys.readouterr().out


def test_bench_on_the_torch_backend(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pytest.importorskip("torch")
    out = tmp_path / "bench.json"
    argv = ["bench", "--backend", "torch", "--episodes", "1", "--batch-size", "8"]
    assert main([*argv, "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["backend"] == "torch" and data["device"] == "cpu" and "torch" in data
    _assert_bench_figures(data, _printed_figures(capsys.readouterr().out), batch_size=8)


def test_render_png_strip_and_gif(tmp_path: Path) -> None:
    png = tmp_path / "strip.png"
    assert (
        main(
            ["render", "--controller", "circle", "--seed", "1", "--frames", "3", "--out", str(png)]
        )
        == 0
    )
    image = Image.open(png)
    assert image.size[0] == 3 * image.size[1]
    gif = tmp_path / "ep.gif"
    assert main(["render", "--controller", "random", "--target", "flee", "--out", str(gif)]) == 0
    assert Image.open(gif).n_frames == 101


def test_render_flies_the_action_mode_asked_for(tmp_path: Path) -> None:
    """circle asks for velocities: with --action-mode continuous it flies them unquantised,
    so its seekers' headings leave the 12 discrete ones."""
    headings = {}
    for mode in ("discrete", "continuous"):
        log = tmp_path / f"{mode}.csv"
        argv = ["render", "--controller", "circle", "--action-mode", mode, "--frames", "2"]
        assert main([*argv, "--out", str(tmp_path / f"{mode}.png"), "--log", str(log)]) == 0
        rows = [line.split(",") for line in log.read_text().splitlines() if line[:1].isdigit()]
        headings[mode] = np.array([float(row[4]) for row in rows])  # heading_deg

    def off_grid(h: np.ndarray) -> float:
        return float(np.max(np.abs((h / 30.0) - np.rint(h / 30.0))))

    assert off_grid(headings["discrete"]) < 1e-6
    assert off_grid(headings["continuous"]) > 0.1


@pytest.mark.parametrize(
    "argv",
    [
        ["render", "--controller", "nope", "--out", "x.png"],
        ["render", "--out", "/dev/null/x.png"],  # a folder that cannot be made
        ["render", "--out", "x.jpg"],
        ["bench", "--json", "/dev/null/b.json"],
        ["bench", "--backend", "torch", "--device", "tpu"],
    ],
)
def test_bad_arguments_fail_with_one_line(argv: list[str], capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("multiseek") and len(err.splitlines()) == 1


@pytest.mark.parametrize("command", ["train-team", "imitate-team"])
def test_an_empty_target_motion_list_is_refused(command: str, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main([command, "--target-motions", ","])
    assert exit_info.value.code == 2
    assert "expected a comma list of names, got ','" in capsys.readouterr().err


def test_a_checkpoint_folder_may_exist_or_be_made(tmp_path: Path) -> None:
    from multiseek.commands.common import writable_folder

    (tmp_path / "ck").mkdir()
    assert writable_folder(str(tmp_path / "ck"), "--checkpoint") == tmp_path / "ck"  # again
    assert writable_folder(str(tmp_path / "new" / "ck"), "--checkpoint").is_dir()  # type: ignore[union-attr]
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="is a file; give a folder"):
        writable_folder(str(tmp_path / "file"), "--checkpoint")


def test_an_output_folder_is_made(tmp_path: Path) -> None:
    """``--json runs/x/b.json`` on a fresh clone: the folder is made, as SB3's save makes it."""
    out = tmp_path / "runs" / "bench" / "b.json"
    assert main(["bench", "--episodes", "1", "--batch-size", "4", "--json", str(out)]) == 0
    assert out.is_file()


def test_console_script_runs() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "multiseek.cli", "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0 and "render" in result.stdout
    result = subprocess.run(  # python -m multiseek, as python -m pip
        [sys.executable, "-m", "multiseek", "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0 and "render" in result.stdout


def test_render_frames_must_be_positive(tmp_path: Path, capsys) -> None:
    from baselines.render_episode import render_episode

    with pytest.raises(ValueError, match="frames must be a positive integer, got 0"):
        render_episode("circle", "patrol", 0, tmp_path / "x.png", frames=0)
    for value in ("0", "2.5", "many"):
        with pytest.raises(SystemExit) as exit_info:  # argparse's refusal of the flag
            main(["render", "--frames", value, "--out", str(tmp_path / "x.png")])
        assert exit_info.value.code == 2
        last = capsys.readouterr().err.strip().splitlines()[-1]
        assert last.endswith(f"argument --frames: expected a positive integer, got {value!r}")


def test_a_folder_as_json_is_refused_before_the_run(tmp_path: Path, capsys) -> None:
    folder = tmp_path / "adir"
    folder.mkdir()
    argv = ["compare", "--episodes", "1", "--controllers", "hover", "--json", str(folder)]
    assert main(argv) == 2
    assert "is a folder" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse names the flag
        main(["compare", "--episodes", "1", "--seed", "-1"])
