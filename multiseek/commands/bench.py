"""``multiseek bench``: simulator throughput (SPEC 7)."""

from __future__ import annotations

import argparse

from multiseek import benchmark
from multiseek.belief import kernels
from multiseek.commands import common
from multiseek.config import BACKENDS, PARTICLE_FILTERS, ScenarioConfig


def add_parser(new_parser: common.NewParser) -> None:
    p = new_parser(
        "bench",
        help="measure steps per second of the env and the batched core",
        parents=[
            common.episodes_flag(20, "episodes of the single env"),
            common.json_flag("write the figures as JSON (SPEC 7)"),
        ],
    )
    p.add_argument("--batch-size", type=common.positive_int, default=256)
    p.add_argument(
        "--repeats", type=common.positive_int, default=1, help="report medians of N runs"
    )
    p.add_argument("--peer", action="store_true", help="also time the pyfebol loop (if installed)")
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="numpy",
        help="array backend of the particle filter (ScenarioConfig.backend)",
    )
    p.add_argument(
        "--device", default="cpu", help="torch device for --backend torch (cpu, cuda, cuda:1)"
    )
    p.add_argument(
        "--particle-filter",
        choices=PARTICLE_FILTERS,
        default=ScenarioConfig.particle_filter,
        help="the particle filter (ScenarioConfig.particle_filter; bootstrap: the paper's)",
    )
    p.add_argument(
        "--no-kernels",
        action="store_true",
        help="run the numpy passes instead of the compiled kernels (the same numbers, slower)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = common.writable_path(args.json, "--json")
    config = ScenarioConfig(  # ValueError if unusable
        backend=args.backend, device=args.device, particle_filter=args.particle_filter
    )
    if args.no_kernels:
        kernels.set_enabled(False)
    result = benchmark.run(
        batch_size=args.batch_size,
        episodes=args.episodes,
        config=config,
        repeats=args.repeats,
        peer=args.peer,
    )
    common.print_table(
        "multiseek bench",
        ["figure", "value"],
        [(k, v) for k, v in result.items()],
    )
    common.write_json(out, result)
    return 0
