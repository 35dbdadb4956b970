"""The ``multiseek`` command line: parses, calls, prints. Each subcommand lives in
``multiseek.commands.<name>`` with ``add_parser(new_parser)`` (``new_parser`` makes the command's
parser) and ``run(args)``; the logic lives in the library."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

COMMANDS = (
    "bench",
    "render",
    "compare",
    "compare_filters",
    "bound_check",
    "track",
    "train",
    "train_target",
    "train_rllib",
    "train_team",
    "imitate_team",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="multiseek", description="Drone radio source seeking: simulate, compare, train."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"multiseek.commands.{name}")
        except ModuleNotFoundError as err:
            if err.name == f"multiseek.commands.{name}":
                continue
            raise
        module.add_parser(sub.add_parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, OSError) as err:
        print(f"multiseek {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
