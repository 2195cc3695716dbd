"""Matplotlib drawing of routes and fronts, shared by the env's render modes and the scripts.

matplotlib is imported lazily so that importing the environment stays fast.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .instance import Instance
from .routes import Routes

__all__ = [
    "plot_routes",
    "plot_replan",
    "plot_front",
    "new_figure",
    "draw_state",
    "figure_to_rgb",
    "show",
    "close",
    "save_figure",
]


def _colors(count: int) -> list:
    import matplotlib

    cmap = matplotlib.colormaps["tab10" if count <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(count)]


def plot_routes(
    ax, instance: Instance, routes: Routes, positions: Sequence[int] | np.ndarray | None = None, closed: bool = True
) -> None:
    """Draw nodes, depot and each agent's route in its own colour on ``ax``.

    ``closed=False`` draws partial routes without the way back (for a running episode);
    ``positions`` marks where each agent stands.
    """
    xy = instance.coords
    ax.scatter(xy[1:, 0], xy[1:, 1], s=14, c="0.35", zorder=3)
    ax.scatter(xy[0, 0], xy[0, 1], s=90, marker="s", c="black", zorder=4, label="depot")
    for agent, (route, color) in enumerate(zip(routes, _colors(len(routes)))):
        path = [0, *route, 0] if closed else [0, *route]
        if len(path) > 1 and len(route) > 0:
            ax.plot(xy[path, 0], xy[path, 1], "-", color=color, lw=1.6, zorder=2, label=f"agent {agent}")
        if positions is not None:
            ax.scatter(*xy[positions[agent]], s=60, facecolors="none", edgecolors=[color], lw=2, zorder=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.7)


def plot_replan(
    ax,
    coords: np.ndarray,
    situation,
    routes: Routes | None = None,
    points: np.ndarray | None = None,
    new: Sequence[int] = (),
) -> None:
    """Draw a plan part-way (a :class:`momtsp_env.Situation`): each robot's executed path dashed up to
    where it is (a cross for a failed robot, a circle for one in service) and, given whole ``routes``,
    the re-planned rest solid from there to the depot.

    ``coords: (n+1, 2)`` the nodes and ``points: (A, 2)`` the robots' positions in the units to draw
    (default: the situation's own); ``new``: ids of targets to mark as added (stars).
    """
    xy = np.asarray(coords, dtype=np.float64)
    points = situation.point if points is None else np.asarray(points, dtype=np.float64)
    visited = situation.visited
    ax.scatter(xy[1:, 0][~visited[1:]], xy[1:, 1][~visited[1:]], s=14, c="0.35", zorder=3)
    ax.scatter(xy[1:, 0][visited[1:]], xy[1:, 1][visited[1:]], s=10, c="0.75", zorder=3)
    if len(new):
        ax.scatter(
            xy[list(new), 0],
            xy[list(new), 1],
            s=70,
            marker="*",
            c="gold",
            edgecolors="black",
            lw=0.5,
            zorder=4,
            label="added",
        )
    ax.scatter(xy[0, 0], xy[0, 1], s=90, marker="s", c="black", zorder=4, label="depot")
    suffixes = situation.suffixes(routes) if routes is not None else [[] for _ in situation.executed]
    for k, color in enumerate(_colors(len(situation.executed))):
        done = np.vstack([xy[[0, *situation.executed[k]]], points[k][None]])
        ax.plot(done[:, 0], done[:, 1], "--", color=color, lw=1.0, alpha=0.7, zorder=2)
        if routes is not None and not situation.failed[k]:
            rest = np.vstack([points[k][None], xy[[*suffixes[k], 0]]])
            ax.plot(rest[:, 0], rest[:, 1], "-", color=color, lw=1.6, zorder=2, label=f"robot {k}")
        marker = (
            dict(marker="X", s=90, c="red")
            if situation.failed[k]
            else dict(marker="o", s=60, facecolors="none", edgecolors=[color], lw=2)
        )
        ax.scatter(points[k, 0], points[k, 1], zorder=5, **marker)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.7)


def plot_front(ax, points: np.ndarray, label: str | None = None, **style) -> None:
    """Scatter and step-line a front ``points: (k, 2)`` (f1, f2) on ``ax``."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    pts = pts[np.argsort(pts[:, 0], kind="stable")]
    line = ax.step(pts[:, 0], pts[:, 1], where="post", lw=1, alpha=0.6, **style)
    ax.scatter(pts[:, 0], pts[:, 1], s=16, label=label, color=line[0].get_color(), zorder=3)
    ax.set_xlabel("f1: total length")
    ax.set_ylabel("f2: makespan")
    if label:
        ax.legend(fontsize=8)


def new_figure(interactive: bool):
    """A 5x5-inch figure: a pyplot window figure if ``interactive``, else an off-screen one."""
    if interactive:
        import matplotlib.pyplot as plt

        return plt.figure(num="momtsp", figsize=(5, 5), dpi=80)
    from matplotlib.figure import Figure

    return Figure(figsize=(5, 5), dpi=80)


def draw_state(fig, instance: Instance, routes: Routes, positions: Sequence[int] | np.ndarray, title: str) -> None:
    """Redraw a running episode (partial routes, agent positions) on ``fig``."""
    fig.clear()
    ax = fig.add_subplot(1, 1, 1)
    plot_routes(ax, instance, routes, positions=positions, closed=False)
    ax.set_title(title, fontsize=9)


def figure_to_rgb(fig) -> np.ndarray:
    """Render ``fig`` to an ``(H, W, 3)`` uint8 array."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def show(fig, pause: float) -> None:
    """Show a :func:`new_figure` window figure for ``pause`` seconds; no-op on a non-GUI backend."""
    import matplotlib
    import matplotlib.pyplot as plt

    if matplotlib.get_backend().lower() in ("agg", "pdf", "svg", "ps", "cairo", "template"):
        return
    fig.canvas.draw_idle()
    plt.pause(pause)


def close(fig) -> None:
    """Release a :func:`new_figure` figure (and its window, if any)."""
    import matplotlib.pyplot as plt

    plt.close(fig)


def save_figure(fig, path: str | os.PathLike) -> Path:
    """Write ``fig`` to ``path`` atomically (format from the suffix); returns the path."""
    from .atomic import atomic_write

    fmt = Path(path).suffix.lstrip(".") or "png"
    return atomic_write(path, lambda f: fig.savefig(f, format=fmt, dpi=fig.dpi, bbox_inches="tight"))
