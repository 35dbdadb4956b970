"""Paired differences between two controllers of a team table (``benchmarks/team_table.py
--json``), episode by episode on the same seeds: settled error (m) and collision steps (%),
the mean difference ``A - B`` with its 95 % interval, per target and team size::

    python benchmarks/team_paired.py docs/team_continuous.json --a mappo_mixed --b greedy

and, for ``benchmarks/readme_tables.py``'s ``shield`` tables, each controller against itself
behind the shield (``shield_markdown``).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from _common import paired_difference


def rows_by_key(document: dict[str, Any]) -> dict[tuple[str, str, int], dict[str, Any]]:
    """The rows with per-episode records, by (controller, target, team size)."""
    return {
        (r["controller"], r["target"], r["n_seekers"]): r
        for r in document["rows"]
        if "per_episode" in r
    }


def paired_rows(document: dict[str, Any], a: str, b: str) -> list[dict[str, Any]]:
    """One row per (target, team size) where both controllers have per-episode records."""
    rows = rows_by_key(document)
    out = []
    for (name, target, size), first in rows.items():
        second = rows.get((b, target, size))
        if name != a or second is None:
            continue
        x = {e["seed"]: e for e in first["per_episode"]}
        y = {e["seed"]: e for e in second["per_episode"]}
        seeds = sorted(set(x) & set(y))
        row: dict[str, Any] = {"target": target, "n_seekers": size, "episodes": len(seeds)}
        for figure, scale in (("settled_m", 1.0), ("collision_rate", 100.0)):
            mean, half = paired_difference(
                [scale * x[s][figure] for s in seeds], [scale * y[s][figure] for s in seeds]
            )
            row[figure] = [mean, mean - half, mean + half]
        out.append(row)
    return out


SHIELDED = ("mappo", "mappo_mixed", "circle")


def shield_markdown(document: dict[str, Any], bases: Sequence[str] = SHIELDED) -> str:
    """Each controller against itself behind the shield (``NAME+shield``) on the same episodes
    of one team table: collision steps (%) and the worst episode's (%), unshielded -> shielded,
    and the settled-error difference shielded - unshielded (m, 95 % interval)."""
    actions = "velocity" if document.get("action_mode") == "continuous" else "discrete"
    rows = rows_by_key(document)
    lines = [
        "| controller | actions | target | S | collision % (unshielded -> shielded) "
        "| worst ep. (%) | settled diff (m) |",
        "|---|---|---|---|---|---|---|",
    ]
    for base in bases:
        paired = paired_rows(document, f"{base}+shield", base)
        for r in sorted(paired, key=lambda r: (r["target"] != "patrol", r["n_seekers"])):
            key = (r["target"], r["n_seekers"])
            plain, shielded = rows[(base, *key)], rows[(f"{base}+shield", *key)]
            m, lo, hi = r["settled_m"]
            lines.append(
                f"| {base} | {actions} | {r['target'].replace('_', ' ')} | {r['n_seekers']} "
                f"| {plain['collision_pct']:.2f} -> {shielded['collision_pct']:.2f} "
                f"| {plain['worst_episode_collision_pct']:.0f} -> "
                f"{shielded['worst_episode_collision_pct']:.0f} "
                f"| {m:+.3f} [{lo:+.3f}, {hi:+.3f}] |"
            )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("table", type=Path, help="a team_table.py JSON")
    parser.add_argument("--a", required=True, help="controller A")
    parser.add_argument("--b", required=True, help="controller B")
    args = parser.parse_args()
    rows = paired_rows(json.loads(args.table.read_text()), args.a, args.b)
    if not rows:
        raise SystemExit(f"no target and team size where both {args.a} and {args.b} ran")
    print(f"| target | S | episodes | settled {args.a} - {args.b} (m) | collision steps (pp) |")
    print("|---|---|---|---|---|")
    for r in rows:
        m, lo, hi = r["settled_m"]
        c, clo, chi = r["collision_rate"]
        print(
            f"| {r['target']} | {r['n_seekers']} | {r['episodes']} | {m:+.3f} [{lo:+.3f}, "
            f"{hi:+.3f}] | {c:+.2f} [{clo:+.2f}, {chi:+.2f}] |"
        )


if __name__ == "__main__":
    main()
