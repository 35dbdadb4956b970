"""The command line end to end: bench, render, and bad arguments."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from multiseek.cli import main


def test_bench_writes_the_spec_json(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "bench.json"
    assert main(["bench", "--episodes", "1", "--batch-size", "8", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    for key in (
        "single_env_steps_per_s",
        "batched_env_steps_per_s",
        "batch_size",
        "particles",
        "pf_update_us",
    ):
        assert key in data
    assert data["batch_size"] == 8 and data["particles"] == 2000
    assert data["kernels"].startswith("numba ") or data["kernels"].startswith("off")
    assert data["single_env_steps_per_s"] > 0 and data["pf_update_us"] > 0
    assert "single_env_steps_per_s" in capsys.readouterr().out


def test_bench_without_kernels_reports_it(tmp_path: Path) -> None:
    from multiseek.belief import kernels

    before = kernels.enabled()
    out = tmp_path / "bench.json"
    argv = ["bench", "--no-kernels", "--episodes", "1", "--batch-size", "4"]
    try:
        assert main([*argv, "--json", str(out)]) == 0
    finally:
        kernels.set_enabled(before)
    data = json.loads(out.read_text())
    assert data["kernels"].startswith("off") and data["batched_env_steps_per_s"] > 0


def test_bench_on_the_torch_backend(tmp_path: Path) -> None:
    pytest.importorskip("torch")
    out = tmp_path / "bench.json"
    argv = ["bench", "--backend", "torch", "--episodes", "1", "--batch-size", "8"]
    assert main([*argv, "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["backend"] == "torch" and data["device"] == "cpu" and "torch" in data
    assert data["batched_env_steps_per_s"] > 0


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


@pytest.mark.parametrize(
    "argv",
    [
        ["render", "--controller", "nope", "--out", "x.png"],
        ["render", "--out", "/no/such/folder/x.png"],
        ["render", "--out", "x.jpg"],
        ["bench", "--json", "/no/such/folder/b.json"],
        ["bench", "--backend", "torch", "--device", "tpu"],
    ],
)
def test_bad_arguments_fail_with_one_line(argv: list[str], capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("multiseek") and len(err.splitlines()) == 1


def test_console_script_runs() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "multiseek.cli", "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0 and "render" in result.stdout
