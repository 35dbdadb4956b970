"""Markdown tables of the README from the JSON that ``docs/make_results.sh`` writes.

``python benchmarks/readme_tables.py compare docs/compare_patrol.json`` prints the seekers'
table (mean [95 % interval] over the episodes, the localised share, the paired difference of
the settled error against the ``--vs`` controller); ``filters docs/filters.json`` the filter
table. Nothing here computes a figure: it formats what the commands measured.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any


def _ci(row: dict[str, Any], key: str, scale: float = 1.0, digits: int = 2) -> str:
    mean = row.get(key)
    if mean is None:
        return "-"
    low, high = row.get(f"{key}_ci95") or (None, None)
    if low is None:
        return f"{scale * mean:.{digits}f}"
    return f"{scale * mean:.{digits}f} [{scale * low:.{digits}f}, {scale * high:.{digits}f}]"


def compare_table(path: Path) -> str:
    """The seekers' table of a ``multiseek compare --json`` file."""
    data = json.loads(path.read_text())
    lines = [
        "| controller | settled (m) | paper T2 (m) | collisions (%) | avg cost | localised "
        "| localise (steps) | decision (ms) | settled vs "
        f"{_vs(data)} (m) | trained w_c |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, row in data["results"].items():
        if "skipped" in row or "tracking_error_settled" not in row:
            continue
        paired = row.get("paired")
        diff = "-" if not paired else _ci(paired, "tracking_error_settled")
        weight = row.get("trained_collision_weight")
        lines.append(
            f"| {name} | {_ci(row, 'tracking_error_settled')} | {_ci(row, 'paper_settled_error')} "
            f"| {_ci(row, 'collision_rate', 100.0)} | {_ci(row, 'average_cost')} "
            f"| {100 * row['localized_fraction']:.0f} % | {_ci(row, 'time_to_localize', digits=1)} "
            f"| {row['decision_ms']:.3g} | {diff} | {'-' if weight is None else weight} |"
        )
    return "\n".join(lines)


def _vs(data: dict[str, Any]) -> str:
    for row in data["results"].values():
        if isinstance(row, dict) and row.get("paired"):
            return str(row["paired"]["vs"])
    return "-"


def filters_table(path: Path) -> str:
    """The filters' table of a ``multiseek compare-filters --json`` file."""
    results = json.loads(path.read_text())["results"]
    names = list(results)
    rows = [
        ("settled error, mean (m)", "tracking_error_settled", "{:.2f}"),
        ("settled error, median (m)", "tracking_error_settled_median", "{:.2f}"),
        ("tracking error (m)", "tracking_error", "{:.2f}"),
        ("NEES inside the 95 % bounds (ideal 0.95)", "nees_in_bounds", "{:.2f}"),
        ("update (us, median)", "update_us", "{:.0f}"),
        ("episodes with a filter reset", "episodes_with_reset", "{}"),
        ("lost episodes (settled > 10 m)", "lost_episodes", "{}"),
    ]
    lines = ["| figure | " + " | ".join(names) + " |", "|---|" + "---:|" * len(names)]
    for label, key, fmt in rows:
        cells = ["-" if results[n].get(key) is None else fmt.format(results[n][key]) for n in names]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] not in ("compare", "filters"):
        print(__doc__)
        return 2
    table = compare_table if argv[0] == "compare" else filters_table
    print(table(Path(argv[1])))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
