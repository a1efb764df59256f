"""Figure 3: the representation through training on the three mazes, with reach and dynamics rank.

:func:`fig3` (``python -m erl_lite figure fig3``; the progression chapter calls it)
draws the snapshots of phi through training (seed 0), one row per maze, over the
reach and dynamics-rank curves of seeds 0, 1, 2; :func:`progression_animation` is
the same snapshots as an HTML animation that works offline. :func:`plot_curves` is
shared with Figures 9 and 10 (:mod:`.fig9_fig10`). The runs and the per-run numbers
come from :mod:`erl_lite.progression`.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..envs.gridworld import GridWorld
from ..experiments import get_runs, spec
from ..metrics import dynamics_rank
from ..progression import MAZES, history_array, progression_specs, reach_so_far, runs_by_maze, snapshot_table
from . import register, style


def _snapshot_grid(fig, gs_rows, by_maze, seed=0, max_cols=10):
    """Rows of embeddings through training (one row per maze), one shared colour bar per row."""
    axes_rows = []
    for row, maze in zip(gs_rows, by_maze):
        env = GridWorld.from_name(maze)
        res = by_maze[maze][seed]
        snaps, ups = res["snapshots"], res["snapshot_updates"]
        cols = np.unique(np.linspace(0, len(snaps) - 1, min(max_cols, len(snaps))).round().astype(int))
        axes = [fig.add_subplot(row[j]) for j in range(len(cols))]
        for ax, j in zip(axes, cols):
            sc = style.plot_embedding(ax, snaps[j], env, colorbar=False, s=5)
            ax.set_title(f"update {int(ups[j])}\nrank {dynamics_rank(snaps[j], env):.2f}", fontsize=8)
            ax.set_xticks([]), ax.set_yticks([])
            ax.set_xlabel(""), ax.set_ylabel("")
        axes[0].set_ylabel(f"{style.MAZE_TITLES[maze]}\n(seed {seed})")
        cb = fig.colorbar(sc, ax=axes, fraction=0.015, pad=0.01)
        cb.set_label("BFS distance\nfrom $s_0$ (steps)", fontsize=8)
        axes_rows.append(axes)
    return axes_rows


def plot_curves(ax_reach, ax_rank, by_maze, linestyle="-", suffix=""):
    """Reach so far and dynamics rank over training, mean and 95% band over seeds, per maze."""
    for maze, seeds in by_maze.items():
        env = GridWorld.from_name(maze)
        n = len(seeds)
        label = f"{style.MAZE_TITLES[maze]}{suffix} ({n} seed{'s' if n > 1 else ''})"
        x = history_array(next(iter(seeds.values())), "update")[0]
        reach = np.stack([reach_so_far(r, env)[1] for r in seeds.values()])
        rank = np.stack([history_array(r, "dynamics_rank")[1] for r in seeds.values()])
        style.plot_band(ax_reach, x, reach, style.MAZE_COLORS[maze], label, linestyle)
        style.plot_band(ax_rank, x, rank, style.MAZE_COLORS[maze], label, linestyle)
    ax_reach.set_xlabel("update")
    ax_reach.set_ylabel("furthest state reached so far from $s_0$\n(fraction of the furthest BFS distance)")
    ax_reach.set_ylim(0, 1.05)
    ax_rank.set_xlabel("update")
    ax_rank.set_ylabel(r"dynamics rank (Spearman $\rho$ of"
                       "\n" r"$\|\phi(s)-\phi(s_0)\|$ vs BFS distance)")
    lo = min(min(l.get_ydata().min() for l in ax_rank.get_lines()) - 0.05, -0.2)
    ax_rank.set_ylim(max(lo, -1.05), 1.05)


@register("fig3", "Figure 3: the representation through training on the three mazes, with reach and dynamics rank")
def fig3(budget: str | None = None):
    """Figure 3: snapshots of phi through training (seed 0) and the curves over seeds 0, 1, 2."""
    specs = progression_specs(budget)
    by_maze = runs_by_maze(specs, get_runs(specs))
    fig = plt.figure(figsize=(16, 11))
    ncols = max(len(by_maze[m][0]["snapshots"]) for m in MAZES)
    outer = fig.add_gridspec(2, 1, height_ratios=[3, 1.3], hspace=0.25)
    top = outer[0].subgridspec(3, min(ncols, 10), wspace=0.1, hspace=0.45)
    _snapshot_grid(fig, [[top[r, c] for c in range(min(ncols, 10))] for r in range(3)], by_maze)
    bottom = outer[1].subgridspec(1, 2, wspace=0.25)
    ax_reach, ax_rank = fig.add_subplot(bottom[0]), fig.add_subplot(bottom[1])
    plot_curves(ax_reach, ax_rank, by_maze)
    ax_reach.set_title("Exploration: furthest BFS distance from $s_0$ reached")
    ax_rank.set_title("Dynamics-awareness of $\\phi$")
    ax_rank.legend(fontsize=8, loc="lower right")
    fig.suptitle("Figure 3: the representation through training (ERL, non-uniform prior; $s_0$ red). "
                 "Curves: mean and 95% band over seeds 0, 1, 2", y=0.995)
    data = {m: {s: snapshot_table(r, GridWorld.from_name(m)) for s, r in by_maze[m].items()} for m in MAZES}
    return fig, data


def progression_animation(budget: str | None = None, seed: int = 0, dpi: int = 60) -> str:
    """Figure 3 as an offline HTML animation (slider, play button): the three mazes through training.

    Returns the HTML of ``matplotlib.animation.FuncAnimation.to_jshtml`` (a few hundred KB);
    display it with ``IPython.display.HTML``.
    """
    from matplotlib import animation

    specs = [spec("erl", m, seed=seed, budget=budget) for m in MAZES]
    runs = get_runs(specs)
    envs = [GridWorld.from_name(m) for m in MAZES]
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.3))
    scats, titles = [], []
    for ax, env, res, maze in zip(axes, envs, runs, MAZES):
        snaps = res["snapshots"]
        lo, hi = snaps.reshape(-1, snaps.shape[-1]).min(0), snaps.reshape(-1, snaps.shape[-1]).max(0)
        pad = 0.05 * (hi - lo + 1e-9)
        sc = style.plot_embedding(ax, snaps[0], env, colorbar=maze == MAZES[-1], s=6)
        ax.set_xlim(lo[0] - pad[0], hi[0] + pad[0]), ax.set_ylim(lo[1] - pad[1], hi[1] + pad[1])
        scats.append(ax.collections[:2])
        titles.append(ax.set_title(""))

    def draw(i):
        for (sc, s0), res, env, title, maze in zip(scats, runs, envs, titles, MAZES):
            e = res["snapshots"][i]
            sc.set_offsets(e[:, :2])
            s0.set_offsets(e[env.start, :2][None])
            title.set_text(f"{style.MAZE_TITLES[maze]}, seed {seed}: update {int(res['snapshot_updates'][i])}"
                           f"\nrank {dynamics_rank(e, env):.2f}")
        return []

    frames = min(len(r["snapshots"]) for r in runs)
    draw(0)
    fig.tight_layout()
    anim = animation.FuncAnimation(fig, draw, frames=frames, interval=700, blit=False)
    fig.set_dpi(dpi)
    html = anim.to_jshtml(fps=1.5, default_mode="once")
    plt.close(fig)
    for name, symbol in OFFLINE_ICONS.items():  # the buttons' Font Awesome icons need the network
        html = html.replace(f'<i class="fa {name}"></i>', symbol)
    return html


# Text symbols for the animation's buttons, so that they show in a page without network access.
OFFLINE_ICONS = {"fa-minus": "&minus;", "fa-plus": "+", "fa-fast-backward": "&#9664;&#9664;",
                 "fa-step-backward": "&#9664;&#10073;", "fa-play fa-flip-horizontal": "&#9664;",
                 "fa-pause": "&#10073;&#10073;", "fa-play": "&#9654;", "fa-step-forward": "&#10073;&#9654;",
                 "fa-fast-forward": "&#9654;&#9654;"}
