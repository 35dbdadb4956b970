"""Frames in the style of the paper's Figure 1: particles as dots, the seeker's recent poses as
chevrons fading with age, the true target as a red x, the estimate as a blue +.

The map is drawn with east to the right and north up, in metres.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg", force=False)
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.markers import MarkerStyle
from matplotlib.patches import Circle
from matplotlib.path import Path
from matplotlib.transforms import Affine2D
from numpy.typing import NDArray

from multiseek.arrays import Floats

SEEKER_COLOURS = ("tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:cyan", "tab:olive")
_CHEVRON = Path([(-0.8, -0.6), (0.0, 0.6), (0.8, -0.6), (0.0, -0.1), (-0.8, -0.6)], closed=True)
MAX_DRAWN_PARTICLES = 1500


def chevron(heading: float) -> MarkerStyle:
    """A chevron marker pointing along ``heading`` (radians east of north) on a map with east
    to the right and north up."""
    return MarkerStyle(_CHEVRON, transform=Affine2D().rotate(-heading))


def draw_scene(
    ax: Axes,
    area: float,
    particles: Floats,
    seeker_history: Sequence[Floats],
    targets: Floats,
    estimates: Floats | None = None,
    title: str | None = None,
    safe_distance: float | None = None,
) -> None:
    """Draw one scene: ``particles (T, N, 2+)``, ``seeker_history`` oldest first, each
    ``(S, 3)``, ``targets (T, 2+)`` and ``estimates (T, 2+)``."""
    ax.set_xlim(0, area)
    ax.set_ylim(0, area)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    pts = np.asarray(particles).reshape(-1, np.asarray(particles).shape[-1])
    if len(pts) > MAX_DRAWN_PARTICLES:
        pts = pts[:: int(np.ceil(len(pts) / MAX_DRAWN_PARTICLES))]
    ax.scatter(pts[:, 1], pts[:, 0], s=1.5, c="black", alpha=0.5, linewidths=0)
    ages = len(seeker_history)
    for age, poses in enumerate(seeker_history):
        alpha = 0.15 + 0.85 * (age + 1) / max(ages, 1)
        for i, (n, e, h) in enumerate(np.asarray(poses)):
            ax.plot(
                e,
                n,
                marker=chevron(float(h)),
                markersize=9,
                linestyle="none",
                color=SEEKER_COLOURS[i % len(SEEKER_COLOURS)],
                alpha=alpha,
            )
    if safe_distance is not None and ages:
        for n, e, _ in np.asarray(seeker_history[-1]):
            ax.add_patch(Circle((e, n), safe_distance, fill=False, ls=":", color="grey"))
    tg = np.asarray(targets)
    ax.plot(tg[:, 1], tg[:, 0], "x", color="red", markersize=10, mew=2.5)
    if estimates is not None:
        est = np.asarray(estimates)
        ax.plot(est[:, 1], est[:, 0], "+", color="blue", markersize=10, mew=2)
    if title:
        ax.set_title(title, fontsize=9)


class FrameRenderer:
    """Renders scenes to ``H x W x 3`` uint8 arrays on a reused off-screen figure."""

    def __init__(self, size_px: int = 480) -> None:
        dpi = 100
        self.figure = Figure(figsize=(size_px / dpi, size_px / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.figure)
        self.ax = self.figure.add_subplot(1, 1, 1)
        self.figure.subplots_adjust(left=0.13, right=0.97, bottom=0.1, top=0.93)

    def render(self, **scene: object) -> NDArray[np.uint8]:
        self.ax.clear()
        draw_scene(self.ax, **scene)  # type: ignore[arg-type]
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


class HumanViewer:
    """Shows frames in a matplotlib window (``render_mode="human"``)."""

    def __init__(self) -> None:
        self.figure: Figure | None = None

    def show(self, frame: NDArray[np.uint8]) -> None:
        if self.figure is None:
            self.figure = plt.figure("multiseek")
            self.image = self.figure.add_subplot(1, 1, 1).imshow(frame)
            self.figure.axes[0].axis("off")
        else:
            self.image.set_data(frame)
        if matplotlib.get_backend().lower() != "agg":
            plt.pause(0.001)

    def close(self) -> None:
        if self.figure is not None:
            plt.close(self.figure)
            self.figure = None
