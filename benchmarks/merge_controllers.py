"""Put some controllers' rows of a rerun in place of theirs in an earlier results JSON, and
say so in it (for a change that moves only those rows, such as retrained models):

    python benchmarks/merge_controllers.py docs/suite.json NEW.json --why "..." --command "..."

Both files are of one kind: ``benchmarks/suite_table.py``'s (``targets -> T -> results``), or
``multiseek compare``'s and ``multiseek bound-check``'s (``results``). The rerun's controllers
replace the earlier ones of the same name (in their place; new names at the end), and a record
of the merge (date, controllers, why, command) is added to the earlier file's ``merged``
(a list; ``bound-check``'s older ``{controller: text}`` form gets one entry per controller).
The episodes and seeds of the two must be the same.
"""

from __future__ import annotations

import argparse
import datetime
import json
from pathlib import Path
from typing import Any


def _results(document: dict[str, Any]) -> list[dict[str, Any]]:
    """The ``results`` dicts of a document: one per target of a suite, else its own."""
    if "targets" in document:
        return [document["targets"][t]["results"] for t in document["targets"]]
    return [document["results"]]


def merge(base: dict[str, Any], new: dict[str, Any], why: str, command: str) -> dict[str, Any]:
    """``base`` with ``new``'s controllers in place of its own (a new dict)."""
    for key in ("episodes", "seed"):
        if base.get(key) != new.get(key):
            raise ValueError(f"{key} differs: {base.get(key)!r} against {new.get(key)!r}")
    if ("targets" in base) != ("targets" in new):
        raise ValueError("one file is a suite table and the other is not")
    if "targets" in base and set(new["targets"]) - set(base["targets"]):
        raise ValueError(
            f"targets not in the earlier file: {set(new['targets']) - set(base['targets'])}"
        )
    out = json.loads(json.dumps(base))
    names: list[str] = []
    if "targets" in new:
        pairs = [
            (out["targets"][t]["results"], new["targets"][t]["results"]) for t in new["targets"]
        ]
    else:
        pairs = [(out["results"], new["results"])]
    for old_rows, new_rows in pairs:
        for name, row in new_rows.items():
            old_rows[name] = row
            names = names if name in names else [*names, name]
    record = {
        "date": datetime.date.today().isoformat(),
        "controllers": names,
        "why": why,
        "command": command,
    }
    merged = out.get("merged", [])
    if isinstance(merged, dict):
        merged.update({name: f"{record['date']}: {why} ({command})" for name in names})
    else:
        merged.append(record)
    out["merged"] = merged
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("base", type=Path)
    p.add_argument("new", type=Path)
    p.add_argument("--why", required=True)
    p.add_argument("--command", required=True, help="the command that produced NEW")
    args = p.parse_args()
    text = args.base.read_text()
    out = merge(json.loads(text), json.loads(args.new.read_text()), args.why, args.command)
    lines = text.splitlines()
    indent = len(lines[1]) - len(lines[1].lstrip()) if len(lines) > 1 else 1
    args.base.write_text(json.dumps(out, indent=indent or None) + "\n")
    names = ", ".join(sorted(_controllers(args.new)))
    print(f"{args.base}: {names} merged")


def _controllers(path: Path) -> set[str]:
    return {name for rows in _results(json.loads(path.read_text())) for name in rows}


if __name__ == "__main__":
    main()
