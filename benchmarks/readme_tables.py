"""Markdown tables of the README from the JSON that ``docs/make_results.sh`` writes.

``python benchmarks/readme_tables.py compare docs/compare_patrol.json`` prints the seekers'
table (mean [95 % interval] over the episodes, the localised share, the paired difference of
the settled error against the ``--vs`` controller); ``filters docs/filters.json`` the filter
table; ``bound docs/bound_check.json`` the bound check; ``suite docs/suite.json`` the suite's
two tables; ``results docs/results.md`` writes the
results page from every JSON that ``docs/make_results.sh`` regenerated (a section whose JSON is
missing fails); ``fill [FILE ...]`` rewrites every table marked ``<!-- table: KIND SOURCE
-->`` ... ``<!-- /table -->`` in those files (default ``PAGES``: the README, docs/ and the
models' cards) from its JSON. Nothing here computes a
figure: it formats what the commands measured.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: the repository root, and this folder, whose scripts (suite_table, team_table, ...) the
#: formatters import their markdown from
ROOT = Path(__file__).resolve().parent.parent
if str(ROOT / "benchmarks") not in sys.path:
    sys.path.insert(0, str(ROOT / "benchmarks"))
#: the pages whose marked tables ``fill`` rewrites by default: the README, docs/ and the
#: shipped models' cards
PAGES = [
    ROOT / "README.md",
    *sorted((ROOT / "docs").glob("*.md")),
    *sorted((ROOT / "multiseek" / "models").glob("*.md")),
]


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


def bound_table(path: Path) -> str:
    """The table of a ``multiseek bound-check --json`` file: efficiency = RMS error over the
    posterior CRB's RMS, with its 95 % interval, beside the oracle filter on the same readings."""
    data = json.loads(path.read_text())
    lines = [
        "| controller | RMS error (m) | bound RMS (m) | efficiency [95 % CI] | oracle filter RMS "
        "(m) | oracle efficiency | wall contacts |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, row in data["results"].items():
        low, high = row["efficiency_ci95"]
        oracle = row.get("oracle_rms")
        oracle_eff = row.get("oracle_efficiency")
        lines.append(
            f"| {name} | {row['rms_error']:.2f} | {row['bound_rms']:.2f} | "
            f"{row['efficiency']:.2f} [{low:.2f}, {high:.2f}] | "
            f"{'-' if oracle is None else f'{oracle:.2f}'} | "
            f"{'-' if oracle_eff is None else f'{oracle_eff:.2f}'} | {row['wall_contacts']} |"
        )
    return "\n".join(lines)


#: the sections of docs/results.md: title, the command that wrote the JSON, the formatter
RESULTS_SECTIONS: tuple[tuple[str, str, str], ...] = (
    (
        "Seekers on the paper's scenario (patrol target, 1 seeker)",
        "multiseek compare --episodes 100 --seed 0 --target patrol --vs circle "
        "--json docs/compare_patrol.json",
        "compare:docs/compare_patrol.json",
    ),
    (
        "Learned seekers over three training seeds",
        "python benchmarks/learned_seeds.py evaluate --root runs/learned_seeds --episodes 100 "
        "--json docs/learned_seeds.json --md docs/learned_seeds.md",
        "text:docs/learned_seeds.md",
    ),
    (
        "The target suite",
        "python benchmarks/suite_table.py --episodes 100 --seed 0 --json docs/suite.json",
        "suite:docs/suite.json",
    ),
    (
        "The bound that holds by construction (regular prior, recursive PCRB)",
        "multiseek bound-check --controllers hover,random,circle,greedy,mpc,dqn,ddpg,td3 "
        "--episodes 100 --seed 0 --json docs/bound_check.json",
        "bound:docs/bound_check.json",
    ),
    (
        "Filters on the same readings (circle seeker)",
        "multiseek compare-filters --controller circle --episodes 50 --seed 0 "
        "--json docs/filters.json",
        "filters:docs/filters.json",
    ),
    (
        "Two seekers",
        "multiseek compare --n-seekers 2 --controllers circle,greedy,mpc,mappo,mappo+shield "
        "--episodes 100 --seed 0 --vs circle --json docs/compare_team2.json",
        "compare:docs/compare_team2.json",
    ),
    (
        "Teams of 1-4 seekers (patrol and constant-velocity targets)",
        "python benchmarks/team_table.py --controllers circle,greedy,mpc,mappo,mappo_mixed,"
        "circle+shield,mappo+shield "
        "--targets patrol,constant_velocity --seekers 1,2,3,4 --seeds 0-99 --workers 2 "
        "--json docs/team.json --png docs/team.png",
        "team:docs/team.json",
    ),
    (
        "What the belief allows a team: seekers held around the true target (an oracle)",
        "python benchmarks/team_limit.py --seeds 0-99 --json benchmarks/results/team_limit.json",
        "team_limit:benchmarks/results/team_limit.json",
    ),
    (
        "Two seekers with velocity actions",
        "multiseek compare --n-seekers 2 --controllers circle,greedy,mpc,mappo,mappo_mixed,"
        "mappo+shield,mappo_mixed+shield "
        "--episodes 100 --seed 0 --vs circle --action-mode continuous "
        "--json docs/compare_team2_continuous.json",
        "compare:docs/compare_team2_continuous.json",
    ),
    (
        "Teams of two and three with velocity actions (patrol and constant-velocity targets)",
        "python benchmarks/team_table.py --controllers circle,greedy,mpc,mappo,mappo_mixed,"
        "circle+shield,mappo+shield,mappo_mixed+shield "
        "--targets patrol,constant_velocity --seekers 2,3 --seeds 0-99 --workers 2 "
        "--action-mode continuous "
        "--json docs/team_continuous.json --png docs/team_continuous.png",
        "team:docs/team_continuous.json",
    ),
    (
        "A co-trained pair against the patrol and against its own learned target",
        "python benchmarks/cotrain_eval.py --team benchmarks/results/cotrain/pair_iter800.pt "
        "--seeds 0-99 --workers 2 --json benchmarks/results/cotrain_eval.json",
        "cotrain:benchmarks/results/cotrain_eval.json",
    ),
    (
        "The default particle filter against the bootstrap and the 50,000-particle filters",
        "python benchmarks/belief_study.py evaluation --seeds 100 --greedy-seeds 100",
        "belief:docs/belief_study.json#evaluation",
    ),
    (
        "The filter's motion model (circle, seeds 10,000-10,049)",
        "python benchmarks/belief_study.py motion --seeds 50",
        "belief:docs/belief_study.json#motion",
    ),
    (
        "The evasive target: alternating rounds (the orbit re-tuned, the target retrained)",
        "multiseek train-target --seeker circle --init multiseek/models/evasive_target.zip "
        "--rounds 2 --respond tune --timesteps 30000 --episodes 100 "
        "--out runs/evasive_r2/target.zip (its report runs/evasive_r2/target.rounds.json copied "
        "to docs/evasive_rounds.json)",
        "evasive_rounds:docs/evasive_rounds.json",
    ),
    (
        "The evasive target over three training seeds (the shipped one chosen on seeds 10,000+)",
        "python benchmarks/evasive_seeds.py --models "
        "seed0=benchmarks/results/evasive_seeds/seed0/evasive_target.zip "
        "seed1=multiseek/models/evasive_target.zip "
        "seed2=benchmarks/results/evasive_seeds/seed2/evasive_target.zip "
        "--json benchmarks/results/evasive_seeds/summary.json",
        "evasive_seeds:benchmarks/results/evasive_seeds/summary.json",
    ),
    (
        "The manoeuvre-aware belief against the evasive target (circle)",
        "python benchmarks/belief_study.py evaluation --controllers circle --targets patrol "
        "zigzag evasive --filters default_2k --variants "
        '\'{"manoeuvre": {"motion_model": "manoeuvre"}}\' --reference default_2k '
        "--section evasive_manoeuvre --seeds 100",
        "belief:docs/belief_study.json#evasive_manoeuvre",
    ),
    (
        "The shipped RLlib pair against the other seekers",
        "python benchmarks/rllib/eval_pair.py shipped 50 docs/rllib_eval_pair.json",
        "rllib_pair:docs/rllib_eval_pair.json",
    ),
)


def suite_tables(path: Path) -> str:
    """The settled-error and collision tables of a ``benchmarks/suite_table.py --json`` file."""
    from suite_table import markdown as suite_markdown

    data = json.loads(path.read_text())
    return (
        suite_markdown(data, "tracking_error_settled", "Settled error (m)")
        + "\n\n"
        + suite_markdown(data, "collision_rate", "Collision steps (%)", 100.0)
    )


def belief_gap_table(path: Path) -> str:
    """``benchmarks/belief_gap.py``'s JSON (flown on the reference too): each seeker's gap to
    the 50,000-particle filter, split into the filter's and the flight's shares."""
    from belief_gap import markdown as gap_markdown

    return gap_markdown(json.loads(path.read_text())["rows"])


def belief_replay_table(path: Path) -> str:
    """``benchmarks/belief_gap.py``'s JSON with ``--variants``: each replayed filter against
    the 50,000-particle filter on the same readings and against the default."""
    from belief_gap import variants_markdown

    data = json.loads(path.read_text())
    return variants_markdown(data["rows"], tuple(data["variants"]))


def rllib_pair_table(path: Path) -> str:
    """The table of ``benchmarks/rllib/eval_pair.py``'s JSON: each seeker against the patrol
    target and against the shipped RLlib target, the same seeds."""
    rows = json.loads(path.read_text())
    by_seeker: dict[str, dict[str, Any]] = {}
    for row in rows:
        by_seeker.setdefault(row["seeker"], {})[row["target"]] = row
    lines = [
        "| seeker | vs patrol: settled (m) | collisions (%) | vs the RLlib target: settled (m) "
        "| collisions (%) |",
        "|---|---:|---:|---:|---:|",
    ]
    for seeker, pair in by_seeker.items():
        cells = []
        for target in ("patrol", "rllib-target"):
            row = pair.get(target)
            cells += (
                ["-", "-"]
                if row is None
                else [_ci(row, "tracking_error_settled"), _ci(row, "collision_rate", 100.0)]
            )
        lines.append(f"| {seeker} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _split_source(path: Path, default: str) -> tuple[Path, str]:
    """``FILE#PART`` as ``(FILE, PART)`` (``default`` without ``#``)."""
    file, _, part = str(path).partition("#")
    return Path(file), part or default


def _section(path: Path, default: str) -> tuple[dict[str, Any], str]:
    """The JSON section ``NAME`` of ``FILE#NAME`` (``default`` without ``#``)."""
    file, section = _split_source(path, default)
    return json.loads(file.read_text())[section], section


def belief_table(path: Path) -> str:
    """A section of ``benchmarks/belief_study.py``'s JSON (``docs/belief_study.json#evaluation``,
    ``#motion``, ``docs/belief_tuning.json#tuning``, ...): the filter or the motion table."""
    from belief_study import filter_table, motion_table

    data, section = _section(path, "evaluation")
    return (motion_table if section == "motion" else filter_table)(data["summary"])


def evasive_rounds_table(path: Path) -> str:
    """The round table of a ``multiseek train-target --rounds K --out NAME.zip`` report
    (``NAME.rounds.json``): each round's seeker against the patrol and the round's targets,
    the same evaluation seeds."""
    data = json.loads(path.read_text())
    lines = [
        "| round | seeker | target | settled (m) | error (m) | collisions (%) | localised |",
        "|---|---|---|---:|---:|---:|---:|",
    ]
    for rnd in data["rounds"]:
        for target, row in rnd["vs"].items():
            lines.append(
                f"| {rnd['index']} | {rnd['seeker']} | {target} "
                f"| {_ci(row, 'tracking_error_settled')} | {_ci(row, 'tracking_error')} "
                f"| {_ci(row, 'collision_rate', 100.0)} | {100 * row['localized']:.0f} % |"
            )
    return "\n".join(lines)


def evasive_tuning_table(path: Path) -> str:
    """The orbit-radius searches of a ``--respond tune`` round table (tuning seeds)."""
    data = json.loads(path.read_text())
    lines = []
    for search in data.get("tuning", []):
        radii = [f"{row['radius']:g}" for row in search["search"]]
        errors = [f"{row['tracking_error_settled']:.2f}" for row in search["search"]]
        collisions = [f"{100 * row['collision_rate']:.1f} %" for row in search["search"]]
        if not lines:
            lines += ["| radius (m) | " + " | ".join(radii) + " |", "|---" * (len(radii) + 1) + "|"]
        lines.append(f"| round {search['round']}: settled (m) | " + " | ".join(errors) + " |")
        lines.append(f"| round {search['round']}: collisions | " + " | ".join(collisions) + " |")
    return "\n".join(lines)


def team_table(path: Path) -> str:
    """The full table of ``benchmarks/team_table.py --json`` (every target, controller, S)."""
    from team_table import markdown as team_markdown

    return str(team_markdown(json.loads(path.read_text())["rows"]))


def shield_table(path: Path) -> str:
    """The shield against each controller it wraps, on the same episodes of one
    ``benchmarks/team_table.py --json`` file (``benchmarks/team_paired.py``)."""
    from team_paired import shield_markdown

    return shield_markdown(json.loads(path.read_text()))


def circle_escape_table(path: Path) -> str:
    """The escape-rule tuning of ``benchmarks/tune_circle_escape.py --json``."""
    from tune_circle_escape import markdown as escape_markdown

    return str(escape_markdown(json.loads(path.read_text())["rows"]))


def cotrain_table(path: Path) -> str:
    """The co-trained pair's evaluation of ``benchmarks/cotrain_eval.py --json``."""
    from cotrain_eval import markdown as cotrain_markdown

    return str(cotrain_markdown(json.loads(path.read_text())["rows"]))


def team_pivot_table(path: Path) -> str:
    """Settled error (m) [95 % CI] on one target against the team size S, a column per
    controller (``FILE#TARGET``; default the patrol; controllers built for one S only left out)."""
    file, target = _split_source(path, "patrol")
    rows = [
        r
        for r in json.loads(file.read_text())["rows"]
        if r["target"] == target and r.get("settled_m") is not None
    ]
    sizes = sorted({r["n_seekers"] for r in rows})
    names = [n for n in dict.fromkeys(r["controller"] for r in rows)]
    names = [
        n
        for n in names
        if all(any(r["controller"] == n and r["n_seekers"] == k for r in rows) for k in sizes)
    ]
    cell = {(r["controller"], r["n_seekers"]): r for r in rows}
    lines = ["| S | " + " | ".join(names) + " |", "|---|" + "---:|" * len(names)]
    for k in sizes:
        values = []
        for n in names:
            r = cell[n, k]
            low, high = r["settled_ci95"]
            values.append(f"{r['settled_m']:.2f} [{low:.2f}, {high:.2f}]")
        lines.append(f"| {k} | " + " | ".join(values) + " |")
    return "\n".join(lines)


def _learned_seeds_blocks(path: Path) -> list[str]:
    """The markdown tables of ``benchmarks/learned_seeds.py evaluate --json``, in order: each
    algorithm over its training seeds, the paired differences, every run."""
    from learned_seeds import markdown as learned_markdown

    blocks = str(learned_markdown(json.loads(path.read_text()))).split("\n\n")
    return [b.strip() for b in blocks if b.startswith("|")]


def learned_seeds_tables(path: Path) -> str:
    """The README's two tables of ``benchmarks/learned_seeds.py evaluate --json``: each
    algorithm over its training seeds, and the paired differences between algorithms."""
    return "\n\n".join(_learned_seeds_blocks(path)[:2])


def learned_seeds_all_tables(path: Path) -> str:
    """``learned_seeds_tables`` and the table of every run (the models' card)."""
    return "\n\n".join(_learned_seeds_blocks(path))


def _interleaved_runs(
    path: Path, names: tuple[str, str], pattern: str
) -> tuple[int, dict[tuple[str, int], dict[str, Any]]]:
    """The ``multiseek bench --json`` runs of the folder ``path``, files ``pattern.format(name=,
    k=)`` for ``k = 1, 2, ...`` while the first name's exist: their count and the runs by
    ``(name, k)``."""
    count = 0
    while (path / pattern.format(name=names[0], k=count + 1)).is_file():
        count += 1
    runs = {
        (name, k): json.loads((path / pattern.format(name=name, k=k)).read_text())
        for name in names
        for k in range(1, count + 1)
    }
    return count, runs


def _run_cells(
    runs: dict[tuple[str, int], dict[str, Any]], names: tuple[str, str], count: int
) -> Callable[[str, str], str]:
    """``cells(key, fmt)``: one table cell per name, its runs' ``key`` joined by `` / ``."""

    def cells(key: str, fmt: str) -> str:
        return " | ".join(
            " / ".join(
                format(runs[name, k].get(key) or float("nan"), fmt) for k in range(1, count + 1)
            )
            for name in names
        )

    return cells


def bench_table(path: Path) -> str:
    """The README's speed table from the interleaved ``multiseek bench --json`` runs in the
    folder ``path`` (``bench_reg_<k>.json``: the default filter, ``bench_boot_<k>.json``: the
    bootstrap filter, ``k = 1, 2, ...``) and the least CPU time per step (``cpu_min.jsonl``)."""
    names = ("reg", "boot")
    count, runs = _interleaved_runs(path, names, "bench_{name}_{k}.json")
    order = " / ".join(str(k) for k in range(1, count + 1))
    # the default filter of the runs (before 2026-12-22 the JSON did not record it: regularised)
    default = runs["reg", 1].get("particle_filter", "regularised").replace("_", "-")
    cells = _run_cells(runs, names, count)
    lines = [
        f"| figure | {default} (default), runs {order} | bootstrap, runs {order} |",
        "|---|---:|---:|",
        "| PettingZoo env, 1 seeker, 2000 particles (steps/s) "
        f"| {cells('single_env_steps_per_s', ',.0f')} |",
        f"| pyfebol 0.5.4 loop, same scenario (steps/s) | {cells('peer_steps_per_s', ',.0f')} |",
        f"| ratio to pyfebol (same run) | {cells('single_env_vs_peer', '.2f')} |",
        f"| batched core, B = 256 (env-steps/s) | {cells('batched_env_steps_per_s', ',.0f')} |",
        f"| one filter update: predict, weight, resample (us) | {cells('pf_update_us', '.0f')} |",
        f"| load average at the end of the run | {cells('load_average', '.2f')} |",
    ]
    least = path / "cpu_min.jsonl"
    if least.is_file():
        rows = [json.loads(line) for line in least.read_text().splitlines() if line.strip()]
        single = next((r for r in rows if "single_us_cpu_min" in r), None)
        batched = next((r for r in rows if "cpu_us_per_env_step" in r), None)
        lines.append("")
        lines.append("| least time per step (`benchmarks/cpu_min.py`, the default filter) | |")
        lines.append("|---|---:|")
        if single is not None:
            lines.append(f"| PettingZoo env, us CPU per step | {single['single_us_cpu_min']:.1f} |")
        if batched is not None:
            lines.append(
                f"| batched core B = {batched['B']}, us CPU per env-step (all threads) "
                f"| {batched['cpu_us_per_env_step']:.1f} |"
            )
            lines.append(
                f"| batched core B = {batched['B']}, fastest step (env-steps/s) "
                f"| {batched['wall_env_steps_per_s']:,.0f} |"
            )
    return "\n".join(lines)


def first_version_table(path: Path) -> str:
    """The speed of the first version against this tree's, from the folder that
    ``benchmarks/against_first_version.sh`` writes (``first_version_<k>.json``,
    ``head_<k>.json``: ``multiseek bench --json`` runs interleaved; ``cpu_min.jsonl``)."""
    names = ("first_version", "head")
    count, runs = _interleaved_runs(path, names, "{name}_{k}.json")
    least: dict[str, list[float]] = {name: [] for name in names}
    cpu = path / "cpu_min.jsonl"
    if cpu.is_file():
        for line in cpu.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                least[row["name"]].append(row["single_us_cpu_min"])
    order = " / ".join(str(k) for k in range(1, count + 1))
    cells = _run_cells(runs, names, count)
    lines = [
        f"| figure | first version (da30a06), rounds {order} | this tree, rounds {order} |",
        "|---|---:|---:|",
        "| PettingZoo env, 1 seeker, 2000 particles (steps/s) "
        f"| {cells('single_env_steps_per_s', ',.0f')} |",
        f"| pyfebol 0.5.4 loop, same run (steps/s) | {cells('peer_steps_per_s', ',.0f')} |",
        f"| ratio to pyfebol (same run) | {cells('single_env_vs_peer', '.2f')} |",
        f"| batched core, B = 256 (env-steps/s) | {cells('batched_env_steps_per_s', ',.0f')} |",
        f"| load average at the end of the run | {cells('load_average', '.2f')} |",
    ]
    if all(least.values()):
        lines.append(
            "| PettingZoo env, least us CPU per step (`cpu_min.py`) | "
            + " | ".join(" / ".join(f"{v:.1f}" for v in least[name]) for name in names)
            + " |"
        )
    return "\n".join(lines)


def sampling_table(path: Path) -> str:
    """The TorchRL sampling figures of ``benchmarks/torchrl_sampling.py``'s JSON."""
    d = json.loads(path.read_text())
    runs = ", ".join(f"{v:,}" for v in d["rollout_env_steps_per_s_all"])
    core = ", ".join(f"{v:,}" for v in d["core_env_steps_per_s_all"])
    load = d.get("load_avg") or [float("nan")]
    return "\n".join(
        [
            "| B | TorchRL rollout with the policy (env-steps/s, median; runs) | bare batched core "
            "(median; runs) | policy per batched step (ms) | share of the rollout outside the "
            "core | load |",
            "|---:|---:|---:|---:|---:|---:|",
            f"| {d['num_envs']} | {d['rollout_env_steps_per_s']:,} ({runs}) "
            f"| {d['core_env_steps_per_s']:,} ({core}) | {d['policy_ms_per_batched_step']:.2f} "
            f"| {d['face_share']:.2f} | {load[0]:.1f} |",
        ]
    )


def team_limit_table(path: Path) -> str:
    """The table of ``benchmarks/team_limit.py``'s JSON: the oracle's settled error (mean and
    95 % interval) at each stand-off beside the linear limit of the belief's default motion
    model (``multiseek.bounds.held_geometry_limit``) there."""
    from multiseek.config import ScenarioConfig

    data = json.loads(path.read_text())
    held = data["held"]
    distances = sorted({row["distance_m"] for row in held})
    default_noise = ScenarioConfig().position_noise  # the linear rows of the default belief
    linear = {
        (row["n_seekers"], row["distance_m"]): row["mean_error_m"]
        for row in data["linear"]
        if row["position_noise_m"] == default_noise
    }
    lines = [
        "| target | S | "
        + " | ".join(f"held at {d:g} m" for d in distances)
        + " | linear limit at "
        + " / ".join(f"{d:g}" for d in distances)
        + " m |",
        "|---|---|" + "---|" * (len(distances) + 1),
    ]
    cells: dict[tuple[str, int], dict[float, str]] = {}
    for row in held:
        low, high = row["settled_ci95"]
        cells.setdefault((row["target"], row["n_seekers"]), {})[row["distance_m"]] = (
            f"{row['settled_m']:.3f} ({low:.3f}-{high:.3f})"
        )
    for (target, s), by_distance in cells.items():
        limits = " / ".join(f"{linear[(s, d)]:.3f}" for d in distances)
        lines.append(
            f"| {target.replace('_', ' ')} | {s} | "
            + " | ".join(by_distance.get(d, "-") for d in distances)
            + f" | {limits} |"
        )
    return "\n".join(lines)


def evasive_seeds_table(path: Path) -> str:
    """The table of ``benchmarks/evasive_seeds.py``'s JSON: circle against each training seed's
    evasive target on the tuning seeds (which chose the shipped one) and the evaluation seeds."""
    data = json.loads(path.read_text())
    lines = [
        f"| model | training seed | circle settled, tuning seeds {data['tuning_seeds']} (m) "
        f"| circle settled, evaluation seeds {data['evaluation_seeds']} (m) | localised "
        "(evaluation) | training (s) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, row in data["models"].items():
        mark = " (shipped)" if name == data["chosen"] else ""
        evaluation = row["evaluation"]
        tuning = _ci(row["tuning"], "tracking_error_settled")
        settled = _ci(evaluation, "tracking_error_settled")
        lines.append(
            f"| {name}{mark} | {row['training_seed']} | {tuning} | {settled} "
            f"| {100 * evaluation['localized']:.0f} % | {row['wall_time_s']:.0f} |"
        )
    return "\n".join(lines)


TABLES = {
    "compare": compare_table,
    "sampling": sampling_table,
    "bench": bench_table,
    "first_version": first_version_table,
    "learned_seeds": learned_seeds_tables,
    "learned_seeds_runs": learned_seeds_all_tables,
    "team": team_table,
    "team_pivot": team_pivot_table,
    "shield": shield_table,
    "team_limit": team_limit_table,
    "circle_escape": circle_escape_table,
    "cotrain": cotrain_table,
    "belief": belief_table,
    "belief_gap": belief_gap_table,
    "belief_replay": belief_replay_table,
    "evasive_rounds": evasive_rounds_table,
    "evasive_seeds": evasive_seeds_table,
    "evasive_tuning": evasive_tuning_table,
    "rllib_pair": rllib_pair_table,
    "filters": filters_table,
    "bound": bound_table,
    "suite": suite_tables,
}


def results_page(root: Path) -> str:
    """docs/results.md: every section's table, each under the command that measured it (a
    ``text`` section is a markdown file included as it is)."""
    out = [
        "# Results",
        "",
        "Written by `python benchmarks/readme_tables.py results docs/results.md` at the end of "
        "`docs/make_results.sh`, from the JSON that script regenerated (evaluation seeds 0-99; "
        "tuning and checkpoint selection on seeds 10,000 and up; training episodes from seed "
        "1,000,000 up). Every figure is a mean with its 95 % interval unless a column says "
        "otherwise. Do not edit by hand.",
    ]
    for title, command, source in RESULTS_SECTIONS:
        kind, name = source.split(":", 1)
        path = root / name
        body = path.read_text().strip() if kind == "text" else TABLES[kind](path)
        out += ["", f"## {title}", "", f"    {command}", "", body]
    return "\n".join(out) + "\n"


#: a generated table in a markdown file: ``<!-- table: KIND SOURCE -->``, the table, then
#: ``<!-- /table -->`` (``fill`` rewrites what lies between from ``TABLES[KIND](SOURCE)``)
TABLE_START = "<!-- table: "
TABLE_END = "<!-- /table -->"


def fill(path: Path, root: Path) -> int:
    """Rewrite every marked table of the markdown file ``path`` from its JSON (sources relative
    to ``root``); returns how many. A marker without its end, or an unknown kind, fails."""
    lines = path.read_text().split("\n")
    out: list[str] = []
    count, i = 0, 0
    while i < len(lines):
        line = lines[i]
        out.append(line)
        i += 1
        if not line.startswith(TABLE_START):
            continue
        kind, source = line[len(TABLE_START) :].removesuffix("-->").split()
        if kind not in TABLES:
            raise ValueError(f"{path}: unknown table kind {kind!r} (known: {sorted(TABLES)})")
        end = next((k for k in range(i, len(lines)) if lines[k].strip() == TABLE_END), None)
        if end is None:
            raise ValueError(f"{path}: table {kind} {source} has no {TABLE_END!r}")
        out += [TABLES[kind](root / source), TABLE_END]
        i = end + 1
        count += 1
    path.write_text("\n".join(out))
    return count


def main(argv: list[str]) -> int:
    if argv[:1] == ["fill"]:
        for page in [Path(name) for name in argv[1:]] or PAGES:
            print(f"{page}: {fill(page, ROOT)} tables")
        return 0
    if len(argv) != 2 or argv[0] not in (*TABLES, "results") or argv[1].startswith("-"):
        print(__doc__)  # (a flag such as --help is not an output path)
        return 2
    if argv[0] == "results":
        Path(argv[1]).write_text(results_page(ROOT))
        return 0
    print(TABLES[argv[0]](Path(argv[1])))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
