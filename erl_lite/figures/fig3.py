"""Figure 3: the representation through training on the three mazes, with reach and dynamics rank.

:func:`fig3` (``python -m erl_lite figure fig3``; the progression chapter calls it)
draws the snapshots of phi through training (seed 0), per maze two rows of five with a
colour bar (the BFS distance from s0), over the reach and dynamics-rank curves of
the seeds of :data:`erl_lite.progression.SEEDS`, as one tall figure the width of the book's text column;
:func:`progression_animation` is the same snapshots as an HTML animation that works offline. :func:`plot_curves` is
shared with Figures 9 and 10 (:mod:`.fig9_fig10`). The runs and the per-run numbers
come from :mod:`erl_lite.progression`.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..envs.gridworld import GridWorld
from ..experiments import get_runs, spec
from ..metrics import dynamics_rank, reach_so_far
from ..progression import MAZES, SEEDS, progression_specs, runs_by_maze, snapshot_table
from ..runs import history_array
from . import register, style


def _snapshot_grid(subfigs, by_maze, seed=0, max_cols=10, per_row=5):
    """The embeddings through training, one subfigure per maze: rows of ``per_row`` snapshots, one colour bar.

    Each panel is titled with its update and the dynamics rank there; each maze's subfigure
    has the maze as its title and a colour bar for the BFS distance from s0 (the same for
    every snapshot of that maze). Returns the panels of each maze, in order.
    """
    axes_rows = []
    for sub, maze in zip(subfigs, by_maze):
        env = GridWorld.from_name(maze)
        res = by_maze[maze][seed]
        snaps, ups = res["snapshots"], res["snapshot_updates"]
        cols = np.unique(np.linspace(0, len(snaps) - 1, min(max_cols, len(snaps))).round().astype(int))
        nrows = -(-len(cols) // per_row)
        grid = sub.subplots(nrows, per_row, squeeze=False)  # panels of one size, whatever their number
        axes = list(grid.flat[:len(cols)])
        for ax in grid.flat[len(cols):]:
            ax.remove()
        for ax, j in zip(axes, cols):
            sc = style.plot_embedding(ax, snaps[j], env, colorbar=False, s=9)
            ax.set_title(f"update {int(ups[j])}\nrank {dynamics_rank(snaps[j], env):.2f}", fontsize=9)
            ax.set_xticks([]), ax.set_yticks([])
            ax.set_xlabel(""), ax.set_ylabel("")
        sub.suptitle(f"{style.MAZE_TITLES[maze]} (seed {seed}): $\\phi$ at {len(cols)} points of training",
                     fontsize=11, fontweight="bold")
        cb = sub.colorbar(sc, ax=axes, fraction=0.04, pad=0.02, aspect=25)
        cb.set_label("BFS distance\nfrom $s_0$ (steps)", fontsize=9)
        cb.ax.tick_params(labelsize=8)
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
    """Figure 3: snapshots of phi through training (seed 0) and the curves over :data:`erl_lite.progression.SEEDS`."""
    specs = progression_specs(budget)
    by_maze = runs_by_maze(specs, get_runs(specs))
    # One tall figure, about as wide as the book's text column (8 in, 800 px inline), so
    # that the page shows it near its own size: per maze two rows of five snapshots with
    # their colour bar, then the two curves.
    rows = [-(-min(10, len(by_maze[m][0]["snapshots"])) // 5) for m in by_maze]  # rows of five per maze
    heights = [0.75 + 1.75 * r for r in rows] + [3.6]  # inches: title and colour bar, panels; curves
    fig = plt.figure(figsize=(8, sum(heights) + 0.6), layout="constrained")
    *maze_figs, curve_fig = fig.subfigures(len(heights), 1, height_ratios=heights, hspace=0.02)
    _snapshot_grid(maze_figs, by_maze)
    ax_reach, ax_rank = curve_fig.subplots(1, 2)
    plot_curves(ax_reach, ax_rank, by_maze)
    for ax in (ax_reach, ax_rank):
        ax.yaxis.label.set_fontsize(9)
    ax_reach.set_title("Exploration: furthest BFS\ndistance from $s_0$ reached", fontsize=10)
    ax_rank.set_title("Dynamics-awareness of $\\phi$", fontsize=10)
    ax_rank.legend(fontsize=8, loc="best")
    curve_fig.suptitle(f"Seeds {', '.join(map(str, SEEDS))}: mean, 95% bootstrap band and each seed", fontsize=11, fontweight="bold")
    fig.suptitle("Figure 3: the representation through training\n"
                 "(ERL, non-uniform prior; $s_0$ red square; colour: BFS distance from $s_0$)", fontsize=12)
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
