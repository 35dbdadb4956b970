"""Training-curve figures of the integrations (``rllib.plot_curves``,
``torchrl_mappo.plot_curves``): a row of panels against env steps, written to a file."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any


@contextmanager
def curve_panels(
    path: Path, title: str, n_panels: int, figsize: tuple[float, float], xlabel: str
) -> Iterator[Any]:
    """The ``n_panels`` matplotlib axes (a row, ``figsize`` inches) to draw on; on leaving,
    each gets the x label ``xlabel`` and a light grid, the figure the title ``title``, and it
    is saved at ``path`` (PNG or any matplotlib format, 110 dpi) and closed (also on an
    error, then without saving)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, n_panels, figsize=figsize)
    try:
        yield axes
        for ax in axes:
            ax.set_xlabel(xlabel)
            ax.grid(alpha=0.3)
        fig.suptitle(title)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)


def table_row(figures: Mapping[str, Any], keys: Sequence[str]) -> list[Any]:
    """The values of ``figures`` at ``keys``, in that order (None where one is missing)."""
    return [figures.get(key) for key in keys]
