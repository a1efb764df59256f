"""One style for every figure of the book: colours per method, maze drawings, bands.

The figure modules of :mod:`erl_lite.figures` and the chapters both call these
functions, so every figure draws a method, a maze and a band over seeds alike.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from ..envs.gridworld import GridWorld

# One colour per method or setting, the same in every chapter.
COLORS = {
    "erl": "#1f77b4",
    "laprep": "#d62728",
    "laprep-uniform": "#7f7f7f",
    "laprep-d3": "#ff9896",
    "allo": "#17becf",
    "uniform": "#2ca02c",
    "nonuniform": "#ff7f0e",
    "random": "#9467bd",
}
# Line style per method where one differs from solid (the paper draws the uniform-prior reference dashed).
LINESTYLES = {"laprep-uniform": "--", "laprep-d3": "-."}
S0_COLOR = "red"
WALL_COLOR = "#303030"
DISTANCE_CMAP = "viridis"


def maze_image(env: GridWorld, values: np.ndarray | None = None) -> np.ma.MaskedArray:
    """[rows, cols] image of per-state ``values`` [n_states], masked on walls."""
    img = np.full(env.shape, np.nan)
    if values is not None:
        img[env.cells[:, 0], env.cells[:, 1]] = values
    else:
        img[env.cells[:, 0], env.cells[:, 1]] = 0.0
    return np.ma.masked_invalid(img)


def plot_maze(ax, env: GridWorld, values: np.ndarray | None = None, cmap=DISTANCE_CMAP,
              label: str | None = None, show_start: bool = True, norm=None, colorbar: bool = True):
    """Draw the maze on ``ax``: walls dark, free cells coloured by ``values``, s0 in red.

    Returns the image artist (for a shared colour bar).
    """
    ax.set_facecolor(WALL_COLOR)
    if values is None:
        im = ax.imshow(maze_image(env), cmap=ListedColormap(["#f4f4f4"]), interpolation="nearest")
    else:
        im = ax.imshow(maze_image(env, values), cmap=cmap, norm=norm, interpolation="nearest")
        if colorbar:
            cb = plt.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
            if label:
                cb.set_label(label)
    if show_start:
        r, c = env.cells[env.start]
        ax.scatter([c], [r], s=40, c=S0_COLOR, marker="s", edgecolors="white", linewidths=0.8,
                   zorder=3, label="$s_0$")
    if env.goal is not None:
        r, c = env.cells[env.goal]
        ax.scatter([c], [r], s=80, c="gold", marker="*", edgecolors="black", linewidths=0.6,
                   zorder=3, label="goal")
    ax.set_xticks([])
    ax.set_yticks([])
    return im


def plot_embedding(ax, embedding: np.ndarray, env: GridWorld, values: np.ndarray | None = None,
                   cmap=DISTANCE_CMAP, label: str = "BFS distance from $s_0$ (steps)",
                   colorbar: bool = True, s: float = 10):
    """Scatter a 2-D embedding [n_states, 2], coloured by ``values`` (default: BFS distance from s0)."""
    values = env.distances(env.start) if values is None else values
    sc = ax.scatter(embedding[:, 0], embedding[:, 1], c=values, cmap=cmap, s=s, linewidths=0)
    ax.scatter(*embedding[env.start, :2], c=S0_COLOR, s=4 * s, marker="s", edgecolors="white",
               linewidths=0.8, zorder=3)
    ax.set_xlabel(r"$\phi_1$")
    ax.set_ylabel(r"$\phi_2$")
    if colorbar:
        plt.colorbar(sc, ax=ax, fraction=0.046, pad=0.04).set_label(label)
    return sc


def plot_band(ax, x: np.ndarray, ys: np.ndarray, color: str, label: str, linestyle: str = "-",
              seeds: str = "lines", ends=None):
    """Mean over seeds, each seed, and the 95% percentile-bootstrap band of the mean
    (:func:`erl_lite.evaluate.verdict.bootstrap_band`, inside the seeds' range: a rate's band stays in
    [0, 1]): ys [num_seeds, len(x)]. ``seeds``: "lines" (a thin line per seed) or "ends" (a dot per seed
    at the last point, for panels with many curves); ``ends`` [num_seeds]: the dots' values instead of
    the curves' last points (each seed's final value as the table beside the figure computes it).
    Returns the mean."""
    from ..evaluate.verdict import bootstrap_band

    ys = np.atleast_2d(np.asarray(ys, float))
    mean = ys.mean(0)
    ax.plot(x, mean, color=color, label=label, linestyle=linestyle)
    if len(ys) > 1:
        if seeds == "lines":
            for y in ys:
                ax.plot(x, y, color=color, linestyle=linestyle, lw=0.5, alpha=0.35)
        elif seeds == "ends":
            dots = ys[:, -1] if ends is None else np.asarray(ends, float)
            ax.plot(np.full(len(dots), x[-1]), dots, "o", color=color, ms=3, alpha=0.6, mfc="none")
        else:
            raise ValueError(f"seeds must be 'lines' or 'ends', got {seeds!r}")
        low, high = bootstrap_band(ys)
        ax.fill_between(x, low, high, color=color, alpha=0.2, linewidth=0)
    return mean


# --- mazes (chapters 2-7): one title and one colour per maze, the same in every chapter
MAZE_TITLES = {"umaze": "U-maze", "tmaze": "T-maze", "fourrooms": "4-rooms"}
MAZE_COLORS = {"umaze": "#1f77b4", "tmaze": "#ff7f0e", "fourrooms": "#2ca02c"}
DISTANCE_LABEL = "BFS distance from $s_0$ (steps)"


def plot_trajectories(ax, env: GridWorld, trajectories, colors, labels=None, lw: float = 1.5,
                      jitter: float = 0.12, rng: np.random.Generator | None = None):
    """Draw state trajectories [k, T+1] (or a list of them) as lines on a maze drawn on ``ax``.

    Each trajectory gets a small random offset (``jitter`` cells) so that paths
    along the same cells stay visible; its start is a dot, its end an arrow head.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    labels = [None] * len(trajectories) if labels is None else labels
    for traj, color, label in zip(trajectories, colors, labels):
        rc = env.cells[np.asarray(traj)].astype(float) + rng.uniform(-jitter, jitter, size=2)
        ax.plot(rc[:, 1], rc[:, 0], color=color, lw=lw, alpha=0.9, label=label)
        ax.plot(rc[0, 1], rc[0, 0], "o", color=color, ms=3)
        if len(rc) > 1:
            ax.annotate("", xy=(rc[-1, 1], rc[-1, 0]), xytext=(rc[-2, 1], rc[-2, 0]),
                        arrowprops=dict(arrowstyle="-|>", color=color, lw=lw))


def direction_colors(num_directions: int = 8) -> list:
    """One colour per direction of Omega, on a cyclic colour map (angle -> hue)."""
    cmap = plt.get_cmap("hsv")
    return [cmap(k / num_directions) for k in range(num_directions)]


def markdown_table(header, rows, title: str | None = None) -> str:
    """``rows`` (lists of cells) under ``header`` as a Markdown table, with ``title`` in bold above it.
    A cell's ``*`` is escaped (``V*`` is not emphasis) and its ``|`` written as ``/`` (not a column)."""
    def cell(x) -> str:
        return str(x).replace("*", "\\*").replace("|", "/")

    out = [f"**{cell(title)}**", ""] if title else []
    out += ["| " + " | ".join(map(cell, header)) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(map(cell, row)) + " |" for row in rows]
    return "\n".join(out)


def show_table(header, rows, title: str | None = None) -> None:
    """Display :func:`markdown_table` in a notebook: the table the chapters show."""
    from IPython.display import Markdown, display

    display(Markdown(markdown_table(header, rows, title)))
