"""Alternating best responses: a target trained against a seeker, the seeker side's answer,
the target retrained, round after round (``alternate``), and the round table."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from baselines import learned
from baselines.evasive.responses import RESPONSES, check_tunable, train_seeker, tune_seeker
from baselines.evasive.seekers import Seeker, evaluate, named_seeker
from baselines.evasive.target import (
    TARGET_REWARDS,
    TargetPolicy,
    load_target,
    load_trainable,
    save_target,
    target_scenario,
)
from baselines.evasive.training import sb3_overrides_for, train_target
from multiseek.config import ScenarioConfig
from multiseek.wrappers import Policy

Log = Callable[[str], None]


@dataclass
class Round:
    """One round: the seeker of the round, its figures against patrol and the targets it
    met (``vs``: target label -> metrics), the target trained against it, timings."""

    index: int
    seeker: str
    response: str | None
    vs: dict[str, dict[str, Any]] = field(default_factory=dict)
    target_path: str | None = None
    wall_s: dict[str, float] = field(default_factory=dict)


def alternate(
    seeker_name: str,
    rounds: int = 0,
    timesteps: int = 50_000,
    seed: int = 0,
    algo: str = "td3",
    respond: str = "belief",
    seeker_algo: str = "td3",
    seeker_timesteps: int | None = None,
    episodes: int = 100,
    eval_seed: int = 0,
    out: str | Path = "runs/evasive_target.zip",
    init: str | Path | None = None,
    base: ScenarioConfig | None = None,
    reward: str = "tracking_error",
    progress_bar: bool = False,
    command: str | None = None,
    sb3_overrides: dict[str, Any] | None = None,
    max_collisions: float = 0.01,
    log: Log = print,
) -> list[Round]:
    """Train a target against ``seeker_name`` (or start from ``init``), then ``rounds``
    alternations: the seeker side responds (``respond``), the target is retrained. Writes the
    target of round ``k`` to ``<out stem>.round<k>.zip`` and the last one to ``out`` (each with
    a sidecar JSON), and ``<out stem>.rounds.json`` with the table."""
    if respond not in RESPONSES:
        raise ValueError(f"unknown response {respond!r}; choose from {RESPONSES}")
    if reward not in TARGET_REWARDS:
        raise ValueError(f"unknown target reward {reward!r}; choose from {TARGET_REWARDS}")
    if respond == "tune" and rounds > 0:
        check_tunable(seeker_name)  # before round 0 trains, not after
    out = Path(out)
    stem = out.with_suffix("")
    base_cfg = ScenarioConfig.from_kwargs(base, target_reward=reward)
    seeker = named_seeker(seeker_name, base_cfg, seed)
    table: list[Round] = []
    tuning: list[dict[str, Any]] = []
    t_start = time.time()

    def measure(rnd: Round, who: Seeker, label: str, target: Policy | None) -> None:
        t0 = time.time()
        cfg = who.config if target is None else target_scenario(who.config, algo)
        rnd.vs[label] = evaluate(
            who.factory,
            cfg,
            target,
            episodes,
            eval_seed,
            progress_bar,
            desc=f"{who.name} vs {label}",
        )
        rnd.wall_s[f"eval {label}"] = round(time.time() - t0, 1)
        m = rnd.vs[label]
        log(
            f"round {rnd.index}: {who.name} vs {label}: settled error "
            f"{m['tracking_error_settled']:.2f} m, collisions {100 * m['collision_rate']:.1f} %"
        )

    def save(model: Any, path: Path, rnd: Round, who: Seeker, wall: float, steps: int) -> None:
        meta = {
            "algo": algo,
            "seed": seed,
            "timesteps": steps,
            "wall_time_s": round(wall, 1),
            "command": command,
            "trained_against": who.name,
            "round": rnd.index,
            "reward": reward,
            "sb3": {
                **learned.preset(algo, "tuned").kwargs,
                **sb3_overrides_for(learned.preset(algo, "tuned"), steps, sb3_overrides),
            },
            "config": target_scenario(who.config, algo).to_dict(),
            "eval_seeds": f"{eval_seed}..{eval_seed + episodes - 1}",
            "eval": rnd.vs,
        }
        save_target(model, path, meta)

    # round 0 ---------------------------------------------------------------------------
    if init is not None:  # checked before any evaluation
        target = load_target(init)
        model = load_trainable(init, algo)
    rnd = Round(0, seeker.name, None)
    measure(rnd, seeker, "patrol", None)
    if init is not None:
        total_steps = int(target.meta.get("timesteps", 0))
        log(f"round 0: target from {init} ({total_steps} steps)")
        rnd.target_path = str(init)
    else:
        log(f"round 0: training a {algo} target against {seeker.name} for {timesteps} steps")
        t0 = time.time()
        model = train_target(seeker, timesteps, seed, algo, None, progress_bar, sb3_overrides)
        rnd.wall_s["train target"] = round(time.time() - t0, 1)
        total_steps = timesteps
        target = TargetPolicy(model, target_scenario(seeker.config, algo))
    measure(rnd, seeker, "target 0", target)
    if init is None:
        path = Path(f"{stem}.round0.zip") if rounds else out
        save(model, path, rnd, seeker, rnd.wall_s["train target"], total_steps)
        rnd.target_path = str(path)
    table.append(rnd)

    # rounds 1..K -----------------------------------------------------------------------
    for k in range(1, rounds + 1):
        prev = target
        t0 = time.time()
        if respond == "belief":
            cfg = seeker.config.replace(motion_model="manoeuvre")
            seeker = Seeker(
                f"{seeker_name}+manoeuvre", cfg, named_seeker(seeker_name, cfg, seed).factory
            )
        elif respond == "tune":
            log(f"round {k}: tuning the {seeker_name} radius against target {k - 1}")
            seeker, search = tune_seeker(seeker_name, base_cfg, prev, algo, seed, max_collisions)
            tuning.append({"round": k, "search": search, "chosen": seeker.name})
        else:
            cfg = base_cfg.replace(motion_model="manoeuvre" if respond == "both" else "cv")
            steps = seeker_timesteps or timesteps
            log(
                f"round {k}: training a {seeker_algo} seeker against target {k - 1} "
                f"for {steps} steps"
            )
            trained = train_seeker(
                prev, target_scenario(cfg, algo), steps, seed + k, seeker_algo, progress_bar
            )
            seeker = Seeker(
                trained.name, cfg.replace(action_mode=trained.config.action_mode), trained.factory
            )
        rnd = Round(k, seeker.name, respond)
        rnd.wall_s["seeker response"] = round(time.time() - t0, 1)
        measure(rnd, seeker, "patrol", None)
        measure(rnd, seeker, f"target {k - 1}", prev)
        log(f"round {k}: retraining the target against {seeker.name} for {timesteps} steps")
        t0 = time.time()
        model = train_target(seeker, timesteps, seed + k, algo, model, progress_bar, sb3_overrides)
        rnd.wall_s["train target"] = round(time.time() - t0, 1)
        total_steps += timesteps
        target = TargetPolicy(model, target_scenario(seeker.config, algo))
        measure(rnd, seeker, f"target {k}", target)
        path = out if k == rounds else Path(f"{stem}.round{k}.zip")
        save(model, path, rnd, seeker, rnd.wall_s["train target"], total_steps)
        if k == rounds:
            # keep a round-numbered copy too, so that every round's target is on disk
            save(
                model,
                Path(f"{stem}.round{k}.zip"),
                rnd,
                seeker,
                rnd.wall_s["train target"],
                total_steps,
            )
        rnd.target_path = str(path)
        table.append(rnd)

    Path(f"{stem}.rounds.json").write_text(
        json.dumps(
            {
                "command": command,
                "seeker": seeker_name,
                "respond": respond,
                "episodes": episodes,
                "eval_seeds": f"{eval_seed}..{eval_seed + episodes - 1}",
                "wall_time_s": round(time.time() - t_start, 1),
                "rounds": [r.__dict__ for r in table],
                "tuning": tuning,
            },
            indent=2,
            default=str,
        )
        + "\n"
    )
    return table


def round_rows(table: Sequence[Round]) -> list[tuple[Any, ...]]:
    """Rows ``(round, seeker, target, settled error, error, collisions %, cost, localised %)``
    of a round table."""
    rows = []
    for rnd in table:
        for label, m in rnd.vs.items():
            rows.append(
                (
                    rnd.index,
                    rnd.seeker,
                    label,
                    m["tracking_error_settled"],
                    m["tracking_error"],
                    100 * m["collision_rate"],
                    m["average_cost"],
                    100 * m["localized"],
                )
            )
    return rows


ROUND_COLUMNS = (
    "round",
    "seeker",
    "target",
    "settled error (m)",
    "error (m)",
    "collisions (%)",
    "average cost",
    "localised (%)",
)
