"""Helpers shared by the subcommands: the parent parsers of their shared flags, output paths,
JSON, tables.

A command builds its parser as ``new_parser(name, parents=[json_flag(), seed_flag(), ...])``
so that every shared flag has one spelling, metavar and type; the help text and default may be
the command's own. ``training_flags`` and ``evaluation_flags`` are those lists for the training
and the controller-comparing commands; ``add_flags`` adds a command's own one-value flags from a
table, and ``flag_values`` hands the flags on to a library call whose parameters bear their names.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import shutil
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

#: what ``add_parser`` of a command module is handed: ``add_parser`` of the command line's
#: subparsers (``new_parser(name, help=..., parents=[...])`` returns the command's parser)
NewParser = Callable[..., argparse.ArgumentParser]


def _flag(*names: str, **options: Any) -> argparse.ArgumentParser:
    """A parent parser of the one flag ``names`` (``add_argument``'s ``options``)."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument(*names, **options)
    return parent


def json_flag(help: str = "write the results as JSON") -> argparse.ArgumentParser:
    """``--json PATH``."""
    return _flag("--json", metavar="PATH", help=help)


def plot_flag(help: str, metavar: str = "PATH") -> argparse.ArgumentParser:
    """``--plot PATH``: a figure file, its format from the suffix (see ``figure_path``)."""
    return _flag("--plot", metavar=metavar, help=help)


def seed_flag(default: int | None = 0, help: str | None = None) -> argparse.ArgumentParser:
    """``--seed N``."""
    return _flag("--seed", type=non_negative_int, default=default, help=help)


def action_mode_flag() -> argparse.ArgumentParser:
    """``--action-mode {discrete,continuous}``: the seekers' actions (``ScenarioConfig``)."""
    from multiseek.config import ACTION_MODES

    return _flag(
        "--action-mode",
        choices=ACTION_MODES,
        default="discrete",
        help="the seekers' actions: the paper's 12 headings and hold, or velocities "
        "(a continuous-action controller such as mappo flies unquantised)",
    )


def episodes_flag(
    default: int, help: str | None = None, type: Callable[[str], int] | None = None
) -> argparse.ArgumentParser:
    """``--episodes N`` (``type`` defaults to ``positive_int``)."""
    return _flag("--episodes", type=type or positive_int, default=default, help=help)


def out_flag(
    help: str, default: str | None = None, metavar: str | None = None, required: bool = False
) -> argparse.ArgumentParser:
    """``--out PATH``: the command's main output file."""
    return _flag("--out", default=default, required=required, metavar=metavar, help=help)


def no_progress_flag(help: str = "no progress bar") -> argparse.ArgumentParser:
    """``--no-progress``."""
    return _flag("--no-progress", action="store_true", help=help)


def n_particles_flag() -> argparse.ArgumentParser:
    """``--n-particles N`` (default None: ScenarioConfig's)."""
    return _flag(
        "--n-particles",
        type=positive_int,
        default=None,
        help="particles of the belief (default: the paper's 2000)",
    )


def training_flags(
    out: argparse.ArgumentParser | None = None,
    json_help: str | None = None,
    plot_help: str | None = None,
    *,
    n_particles: bool = True,
    seed_help: str | None = None,
    no_progress_help: str = "no progress bar",
) -> list[argparse.ArgumentParser]:
    """The parents of the training commands, in the order their help lists them: ``--seed``
    (default 0), ``--n-particles`` (with ``n_particles``), ``--out`` (``out``, an ``out_flag``),
    ``--json`` and ``--plot PNG`` (each with its help, when given) and ``--no-progress``."""
    parents = [seed_flag(0, seed_help)]
    if n_particles:
        parents.append(n_particles_flag())
    if out is not None:
        parents.append(out)
    if json_help is not None:
        parents.append(json_flag(json_help))
    if plot_help is not None:
        parents.append(plot_flag(plot_help, metavar="PNG"))
    return [*parents, no_progress_flag(no_progress_help)]


def iteration_flags(
    plot_help: str, out: argparse.ArgumentParser | None = None
) -> list[argparse.ArgumentParser]:
    """``training_flags`` of the trainers that report per iteration (``train-rllib``,
    ``train-team``): their ``--json`` holds the figures of every iteration, written after each."""
    return training_flags(out, "per-iteration figures as JSON (each iteration)", plot_help)


def evaluation_flags(json_help: str, plot_help: str | None = None) -> list[argparse.ArgumentParser]:
    """The parents of the commands that play controllers on common episodes (``compare``,
    ``bound-check``): ``--episodes``, ``--seed``, ``--json``, ``--plot`` (with ``plot_help``)
    and ``--no-progress``."""
    parents = [
        episodes_flag(100, "episodes per controller", type=int),
        seed_flag(0, "episode k uses seed + k"),
        json_flag(json_help),
    ]
    if plot_help is not None:
        parents.append(plot_flag(plot_help))
    return [*parents, no_progress_flag()]


#: a row of ``add_flags``: the flag; its kind, a type (a callable, None: the string) or the
#: tuple of its choices; its default; its help (None: no help text)
Flag = tuple[str, Callable[[str], Any] | tuple[str, ...] | None, Any, str | None]


def add_flags(parser: argparse.ArgumentParser, *flags: Flag) -> None:
    """``parser.add_argument(flag, type=kind or choices=kind, default=..., help=...)`` for each
    row of ``flags``, in order: a command's flags of one value as one table."""
    for flag, kind, default, help in flags:
        given: dict[str, Any] = {"choices": kind} if isinstance(kind, tuple) else {"type": kind}
        parser.add_argument(flag, default=default, help=help, **given)


#: ``--lr``, ``--gamma`` and ``--gae-lambda`` with the defaults both PPO trainers share
#: (``train-rllib``, ``train-team``)
PPO_FLAGS: tuple[Flag, ...] = (
    ("--lr", float, 3e-4, None),
    ("--gamma", float, 0.98, None),
    ("--gae-lambda", float, 0.95, None),
)


def flag_values(args: argparse.Namespace, names: str) -> dict[str, Any]:
    """The parsed values of the flags ``names`` (their dests, space-separated), by dest: the
    keywords of a library call whose parameters are named as the flags."""
    return {name: getattr(args, name) for name in names.split()}


def command_line(command: str) -> str | None:
    """The command line as typed (``multiseek <command> ...``) for the metadata of a run, when
    ``command`` is the subcommand this process runs; None otherwise (tests, scripts)."""
    return "multiseek " + shlex.join(sys.argv[1:]) if sys.argv[1:2] == [command] else None


def write_json_file(path: Path | None, data: Any) -> None:
    """``write_json``, then ``wrote PATH`` on stdout (nothing for None)."""
    write_json(path, data)
    if path is not None:
        print(f"wrote {path}")


def writable_path(path: str | None, what: str) -> Path | None:
    """``path`` as a Path after making its folder (with its parents, as SB3's ``save`` does)
    and checking that it is writable (so that a long run fails at once, not at its end); None
    stays None."""
    if path is None:
        return None
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise ValueError(f"{what} {path!r} is a folder; give a file path")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"{what} {path!r}: cannot make folder {str(folder)!r} ({err})") from err
    if not os.access(folder, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ValueError(f"{what} {path!r} is not writable")
    return p


def writable_folder(path: str | None, what: str) -> Path | None:
    """``path`` as a folder Path, made (with its parents) when missing, after checking that it
    is writable; an existing file there is a ValueError; None stays None."""
    if path is None:
        return None
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{what} {path!r} is a file; give a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"{what} {path!r}: cannot make the folder ({err})") from err
    if not os.access(p, os.W_OK):
        raise ValueError(f"{what} {path!r} is not writable")
    return p


def figure_path(path: str | None, what: str = "--plot") -> Path | None:
    """``writable_path`` of a figure file whose suffix matplotlib can write."""
    p = writable_path(path, what)
    if p is not None:
        from matplotlib.figure import Figure

        formats = Figure().canvas.get_supported_filetypes()
        if p.suffix.lstrip(".").lower() not in formats:
            raise ValueError(
                f"{what} {path!r}: unknown figure format; use one of {', '.join(formats)}"
            )
    return p


def write_json(path: Path | None, data: Any) -> None:
    """``data`` as indented JSON at ``path`` (nothing for None; floats for numpy scalars)."""
    if path is not None:
        path.write_text(json.dumps(data, indent=2, default=float) + "\n")


def print_table(title: str, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    """A readable table on stdout."""
    table = Table(title=title)
    for i, col in enumerate(columns):
        table.add_column(col, justify="left" if i == 0 else "right")
    for row in rows:
        table.add_row(*[_fmt(v) for v in row])
    Console(width=max(shutil.get_terminal_size((160, 24)).columns, 150)).print(table)


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}" if abs(value) < 1e4 else f"{value:,.0f}"
    return str(value)


def _number(text: str, kind: type, what: str, ok: Callable[[float], bool]) -> Any:
    """``text`` as a ``kind`` for which ``ok`` holds, or argparse's one-line refusal naming
    ``what`` was expected and what was given (``argument --frames: expected a positive
    integer, got '0'``)."""
    try:
        value = kind(text)
    except ValueError:
        value = None
    if value is None or not ok(value):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """An argparse type: an integer above zero."""
    return int(_number(text, int, "a positive integer", lambda v: v > 0))


def non_negative_int(text: str) -> int:
    """An argparse type: an integer at least zero."""
    return int(_number(text, int, "a non-negative integer", lambda v: v >= 0))


def positive_float(text: str) -> float:
    """An argparse type: a finite number above zero."""
    return float(_number(text, float, "a positive number", lambda v: v > 0 and math.isfinite(v)))


def name_list(text: str) -> tuple[str, ...]:
    """A comma list of names (``"patrol,constant_velocity"``) as a tuple, blanks dropped; a
    list of no names is argparse's error."""
    names = tuple(name.strip() for name in text.split(",") if name.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"expected a comma list of names, got {text!r}")
    return names
