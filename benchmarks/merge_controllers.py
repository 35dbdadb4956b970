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


def _results(document: dict[str, Any]) -> dict[str | None, dict[str, Any]]:
    """The ``results`` dicts of a document by target (a suite's), or its own under None."""
    if "targets" in document:
        return {t: document["targets"][t]["results"] for t in document["targets"]}
    return {None: document["results"]}


def merge(base: dict[str, Any], new: dict[str, Any], why: str, command: str) -> dict[str, Any]:
    """``base`` with ``new``'s controllers in place of its own (a new dict)."""
    for key in ("episodes", "seed"):
        if base.get(key) != new.get(key):
            raise ValueError(f"{key} differs: {base.get(key)!r} against {new.get(key)!r}")
    if ("targets" in base) != ("targets" in new):
        raise ValueError("one file is a suite table and the other is not")
    out = json.loads(json.dumps(base))
    old_results, new_results = _results(out), _results(new)
    if missing := set(new_results) - set(old_results):
        raise ValueError(f"targets not in the earlier file: {missing}")
    names: list[str] = []
    for target, rows in new_results.items():
        for name, row in rows.items():
            old_results[target][name] = row
            if name not in names:
                names.append(name)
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
    new = json.loads(args.new.read_text())
    out = merge(json.loads(text), new, args.why, args.command)
    lines = text.splitlines()
    indent = len(lines[1]) - len(lines[1].lstrip()) if len(lines) > 1 else 1
    args.base.write_text(json.dumps(out, indent=indent or None) + "\n")
    names = sorted({name for rows in _results(new).values() for name in rows})
    print(f"{args.base}: {', '.join(names)} merged")


if __name__ == "__main__":
    main()
