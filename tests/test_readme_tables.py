"""The tables of the README and docs/ are written from their JSON by
``benchmarks/readme_tables.py fill`` (the last step of ``docs/make_results.sh``)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import readme_tables  # noqa: E402


def _markers(path: Path) -> list[tuple[str, str]]:
    out = []
    for line in path.read_text().splitlines():
        if line.startswith(readme_tables.TABLE_START):
            kind, source = line[len(readme_tables.TABLE_START) :].removesuffix("-->").split()
            out.append((kind, source))
    return out


def test_every_marked_table_names_a_known_kind_and_an_existing_json() -> None:
    marked = [(f, *m) for f in readme_tables.PAGES for m in _markers(f)]
    assert len(marked) >= 10  # the README's six and the docs' tables
    for path, kind, source in marked:
        assert kind in readme_tables.TABLES, (path.name, kind)
        assert (ROOT / source.partition("#")[0]).exists(), (path.name, source)


def test_fill_rewrites_only_what_lies_between_the_markers(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    marker = "<!-- table: compare docs/compare_patrol.json -->"
    page.write_text(f"before\n{marker}\n| stale |\n<!-- /table -->\nafter\n")
    assert readme_tables.fill(page, ROOT) == 1
    lines = page.read_text().splitlines()
    assert lines[0] == "before" and lines[-1] == "after"
    assert "| stale |" not in lines
    table = lines[2:-2]
    assert table[0].startswith("| controller | settled (m) |")
    assert all(row.startswith("|") for row in table) and len(table) >= 4
    text = page.read_text()
    assert readme_tables.fill(page, ROOT) == 1 and page.read_text() == text  # idempotent


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("<!-- table: nosuch docs/compare_patrol.json -->\n<!-- /table -->\n", "unknown table"),
        ("<!-- table: compare docs/compare_patrol.json -->\n| row |\n", "has no"),
    ],
)
def test_fill_refuses_an_unknown_kind_or_a_missing_end(
    tmp_path: Path, text: str, message: str
) -> None:
    page = tmp_path / "page.md"
    page.write_text(text)
    with pytest.raises(ValueError, match=message):
        readme_tables.fill(page, ROOT)
    assert page.read_text() == text  # left as it was


def test_the_committed_tables_are_those_their_json_gives(tmp_path: Path) -> None:
    """Every marked table of the README, docs/ and the models' cards is what ``fill`` writes
    from the committed JSON: no table was edited by hand or left behind by a rerun."""
    for k, source in enumerate(readme_tables.PAGES):
        if not _markers(source):
            continue
        copy = tmp_path / f"{k}_{source.name}"
        copy.write_text(source.read_text())
        readme_tables.fill(copy, ROOT)
        assert copy.read_text() == source.read_text(), source.name
