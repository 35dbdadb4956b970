"""Issue 14's rule that the bearing math is written once: no arctangent call outside
``multiseek/world/`` (the sensors own the bearing; everything else asks them)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CALL = re.compile(r"\b(?:np|numpy|math|torch)\.(?:arctan2|atan2)\(|\.atan2\(")


def test_no_arctangent_outside_world() -> None:
    offenders = []
    for package in ("multiseek", "baselines"):
        for path in sorted((ROOT / package).rglob("*.py")):
            if (ROOT / "multiseek" / "world") in path.parents:
                continue
            for number, line in enumerate(path.read_text().splitlines(), 1):
                code = line.split("#", 1)[0]
                if CALL.search(code):
                    offenders.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert not offenders, "\n".join(offenders)
