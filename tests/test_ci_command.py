"""The README's test command (section "Two commands for a fresh machine") is what ``.ci/run``
runs: the same checks in the same order, with ``python3 -m pip install -q`` for ``pip install``
and ``python3`` for ``python``."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _normalised(command: str) -> str:
    command = command.replace("python3 -m pip install -q", "pip install")
    return command.replace("python3 ", "python ").strip()


def test_the_readme_test_command_is_the_one_ci_runs() -> None:
    readme = [
        line.strip()
        for line in (ROOT / "README.md").read_text().splitlines()
        if line.startswith("    pip install") and '".[all]"' in line
    ]
    ci = [
        line.strip()
        for line in (ROOT / ".ci" / "run").read_text().splitlines()
        if '".[all]"' in line
    ]
    assert len(readme) == 1 and len(ci) == 1, (readme, ci)
    assert _normalised(readme[0]) == _normalised(ci[0])
    checks = ("ruff check .", "ruff format --check .", "mypy multiseek baselines", "lint-imports")
    for check in checks:
        assert check in ci[0], check
