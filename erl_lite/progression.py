"""Progressive exploration (Figure 3) and the boredom ablations (Figures 9, 10, Appendix C).

The figure functions are registered with :mod:`erl_lite.figures`, so
``python -m erl_lite figure fig3 --budget smoke --out DIR`` and the chapters
call the same code. Every run comes from :func:`erl_lite.experiments.get_runs`:

* Figure 3 uses the default runs ``spec("erl", maze, seed=s)``, seeds 0, 1, 2 on
  the three mazes (shared with the evaluation chapters);
* Figure 9 uses ``boredom_weight=0`` in the non-uniform prior, Figure 10 in the
  uniform prior, with :data:`ABLATION_SEEDS` (3 seeds on the U-maze, 1 on the
  others, to fit the book's time budget); both compare with the default runs.

Each function returns ``(figure, data)``; ``data`` holds, per maze and seed, the
snapshot updates, the dynamics rank and the reach at each snapshot, and the
embeddings (as lists), so the figure can be re-plotted or tested.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from . import plots
from .envs.gridworld import GridWorld
from .experiments import get_runs, spec
from .figures import register
from .metrics import dynamics_rank, spread

MAZES = ("umaze", "tmaze", "fourrooms")
SEEDS = (0, 1, 2)
# The ablations: 3 seeds on the U-maze, 1 on the others (both priors), for the book's time on 2 cores.
# Not fewer on the U-maze: without boredom in the uniform prior its seeds differ (book budget: dynamics
# rank 0.999, 0.57, 0.79 for seeds 0, 1, 2), so one seed would decide Figure 10's verdict by chance.
ABLATION_SEEDS = {"umaze": (0, 1, 2), "tmaze": (0,), "fourrooms": (0,)}
PRIORS = ("nonuniform", "uniform")


# --- the runs -------------------------------------------------------------------------------
def progression_specs(budget: str | None = None) -> list[dict]:
    """The default ERL runs: every maze, seeds 0, 1, 2 (maze-major order)."""
    return [spec("erl", m, seed=s, budget=budget) for m in MAZES for s in SEEDS]


def ablation_specs(budget: str | None = None, prior: str | None = None) -> list[dict]:
    """The beta' = 0 runs of Appendix A (one prior, or both when ``prior`` is None)."""
    priors = PRIORS if prior is None else (prior,)
    return [spec("erl", m, prior=p, seed=s, budget=budget, boredom_weight=0.0)
            for p in priors for m in MAZES for s in ABLATION_SEEDS[m]]


def chapter_specs(budget: str | None = None) -> list[dict]:
    """Every run of the ablation chapter (default runs and both ablations), for one ``get_runs`` call."""
    return progression_specs(budget) + ablation_specs(budget)


def _by_maze(specs, runs):
    out = {}
    for s, r in zip(specs, runs):
        out.setdefault(s["env"], {})[s["seed"]] = r
    return out


# --- per-run numbers --------------------------------------------------------------------------
def history_array(result: dict, key: str) -> tuple[np.ndarray, np.ndarray]:
    """(updates [T], values [T]) of one history column."""
    rows = result["history"]
    return np.array([r["update"] for r in rows]), np.array([r[key] for r in rows], float)


def reach_so_far(result: dict, env: GridWorld) -> tuple[np.ndarray, np.ndarray]:
    """(updates, furthest BFS distance from s0 reached by any batch so far / the maze's furthest)."""
    x, y = history_array(result, "reach")
    return x, np.maximum.accumulate(y) / env.distances(env.start).max()


def snapshot_table(result: dict, env: GridWorld) -> dict:
    """Per snapshot: update, dynamics rank of the snapshot, reach so far (steps), embedding (list)."""
    x, reach = history_array(result, "reach")
    best = np.maximum.accumulate(reach)
    updates = np.asarray(result["snapshot_updates"]).tolist()
    at = [int(best[np.searchsorted(x, u, side="right") - 1]) if (x <= u).any() else 0 for u in updates]
    return dict(updates=updates,
                dynamics_rank=[dynamics_rank(e, env) for e in result["snapshots"]],
                reach=at, furthest=int(env.distances(env.start).max()),
                embeddings=np.round(np.asarray(result["snapshots"], float), 5).tolist())


def final_numbers(result: dict, env: GridWorld) -> dict:
    """Final dynamics rank, reach so far (fraction of the furthest distance), coverage, spread."""
    _, frac = reach_so_far(result, env)
    return dict(dynamics_rank=float(result["metrics"]["dynamics_rank"]), reach_fraction=float(frac[-1]),
                coverage=float(result["metrics"]["coverage"]), spread=spread(result["embedding"]))


# --- Figure 3 ---------------------------------------------------------------------------------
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
            sc = plots.plot_embedding(ax, snaps[j], env, colorbar=False, s=5)
            ax.set_title(f"update {int(ups[j])}\nrank {dynamics_rank(snaps[j], env):.2f}", fontsize=8)
            ax.set_xticks([]), ax.set_yticks([])
            ax.set_xlabel(""), ax.set_ylabel("")
        axes[0].set_ylabel(f"{plots.MAZE_TITLES[maze]}\n(seed {seed})")
        cb = fig.colorbar(sc, ax=axes, fraction=0.015, pad=0.01)
        cb.set_label("BFS distance\nfrom $s_0$ (steps)", fontsize=8)
        axes_rows.append(axes)
    return axes_rows


def plot_curves(ax_reach, ax_rank, by_maze, linestyle="-", suffix=""):
    """Reach so far and dynamics rank over training, mean and 95% band over seeds, per maze."""
    for maze, seeds in by_maze.items():
        env = GridWorld.from_name(maze)
        n = len(seeds)
        label = f"{plots.MAZE_TITLES[maze]}{suffix} ({n} seed{'s' if n > 1 else ''})"
        x = history_array(next(iter(seeds.values())), "update")[0]
        reach = np.stack([reach_so_far(r, env)[1] for r in seeds.values()])
        rank = np.stack([history_array(r, "dynamics_rank")[1] for r in seeds.values()])
        plots.plot_band(ax_reach, x, reach, plots.MAZE_COLORS[maze], label, linestyle)
        plots.plot_band(ax_rank, x, rank, plots.MAZE_COLORS[maze], label, linestyle)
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
    by_maze = _by_maze(specs, get_runs(specs))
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
        sc = plots.plot_embedding(ax, snaps[0], env, colorbar=maze == MAZES[-1], s=6)
        ax.set_xlim(lo[0] - pad[0], hi[0] + pad[0]), ax.set_ylim(lo[1] - pad[1], hi[1] + pad[1])
        scats.append(ax.collections[:2])
        titles.append(ax.set_title(""))

    def draw(i):
        for (sc, s0), res, env, title, maze in zip(scats, runs, envs, titles, MAZES):
            e = res["snapshots"][i]
            sc.set_offsets(e[:, :2])
            s0.set_offsets(e[env.start, :2][None])
            title.set_text(f"{plots.MAZE_TITLES[maze]}, seed {seed}: update {int(res['snapshot_updates'][i])}"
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


# --- Figures 9 and 10 -------------------------------------------------------------------------
def _final_row(fig_axes, by_maze, seed=0, title=""):
    for ax, maze in zip(fig_axes, MAZES):
        env = GridWorld.from_name(maze)
        res = by_maze[maze][seed]
        plots.plot_embedding(ax, res["embedding"], env, s=6, label="BFS dist. from $s_0$")
        ax.set_title(f"{plots.MAZE_TITLES[maze]}{title}, seed {seed}\n"
                     f"rank {res['metrics']['dynamics_rank']:.2f}, update {int(res['snapshot_updates'][-1])}",
                     fontsize=9)


def _summary(ablation, default):
    out = {}
    for maze in MAZES:
        env = GridWorld.from_name(maze)
        out[maze] = {
            "ablation": {s: final_numbers(r, env) for s, r in ablation[maze].items()},
            "default": {s: final_numbers(r, env) for s, r in default[maze].items()},
        }
    return out


def _ablation_figure(prior: str, budget: str | None, name: str):
    specs_ab = ablation_specs(budget, prior)
    specs_def = progression_specs(budget)
    runs = get_runs(specs_ab + specs_def)
    ablation = _by_maze(specs_ab, runs[:len(specs_ab)])
    default = _by_maze(specs_def, runs[len(specs_ab):])
    fig = plt.figure(figsize=(15, 8.5))
    gs = fig.add_gridspec(2, 6, height_ratios=[1, 0.9], hspace=0.45, wspace=1.2)
    prior_words = "non-uniform prior" if prior == "nonuniform" else "uniform prior"
    _final_row([fig.add_subplot(gs[0, 2 * i:2 * i + 2]) for i in range(3)], ablation,
               title=r" ($\beta'=0$)")
    ax_reach, ax_rank = fig.add_subplot(gs[1, :3]), fig.add_subplot(gs[1, 3:])
    plot_curves(ax_reach, ax_rank, default, "-", r" ERL")
    plot_curves(ax_reach, ax_rank, ablation, "--", r" $\beta'=0$")
    ax_reach.set_title("Exploration (solid: ERL, non-uniform; dashed: $\\beta'=0$, " + prior_words + ")",
                       fontsize=10)
    ax_rank.set_title("Dynamics rank (solid: ERL; dashed: $\\beta'=0$)", fontsize=10)
    ax_rank.legend(fontsize=7, loc="lower right", ncol=2)
    fig.suptitle(f"{name}: representations learned without the boredom term ($\\beta' = 0$), {prior_words}",
                 y=0.99)
    data = {"prior": prior, "seeds": {m: list(ABLATION_SEEDS[m]) for m in MAZES},
            "summary": _summary(ablation, default),
            "ablation": {m: {s: snapshot_table(r, GridWorld.from_name(m)) for s, r in ablation[m].items()}
                         for m in MAZES}}
    return fig, data


@register("fig9", "Figure 9: beta' = 0 in the non-uniform prior (does exploration stop?)")
def fig9(budget: str | None = None):
    """Figure 9 (Appendix A.1): without boredom, non-uniform prior, against the default runs."""
    return _ablation_figure("nonuniform", budget, "Figure 9")


@register("fig10", "Figure 10: beta' = 0 in the uniform prior (dynamics-awareness)")
def fig10(budget: str | None = None):
    """Figure 10 (Appendix A.2): without boredom, uniform prior, against the default runs."""
    return _ablation_figure("uniform", budget, "Figure 10")


def mean_over_seeds(summary: dict, maze: str, which: str, key: str) -> float:
    """Mean of one final number over the seeds of ``summary[maze][which]``."""
    return float(np.mean([v[key] for v in summary[maze][which].values()]))


def describe_exploration(summary: dict, maze: str, margin: float = 0.1) -> str:
    """One sentence, from the numbers, on whether the ablation explored less than ERL (Figure 9).

    Compares the reach so far (fraction of the furthest BFS distance, mean over seeds) of the
    beta' = 0 runs with the default runs; a difference within ``margin`` counts as no effect.
    """
    ab, de = (mean_over_seeds(summary, maze, w, "reach_fraction") for w in ("ablation", "default"))
    cov_ab, cov_de = (mean_over_seeds(summary, maze, w, "coverage") for w in ("ablation", "default"))
    n = len(summary[maze]["ablation"])
    verdict = ("exploration stopped short without boredom, as the paper reports" if ab < de - margin else
               "it got further without boredom, against the paper" if ab > de + margin else
               f"within {margin:.0%} of ERL: we do not see the paper's effect here")
    return (f"{plots.MAZE_TITLES[maze]}: beta'=0 reached {ab:.0%} of the furthest distance "
            f"(mean of {n} seed{'s' if n > 1 else ''}; coverage {cov_ab:.0%}), ERL {de:.0%} "
            f"(coverage {cov_de:.0%}): {verdict}.")


def describe_rank(summary: dict, maze: str, margin: float = 0.05) -> str:
    """One sentence, from the numbers, on the ablation's dynamics rank against ERL's (Figure 10)."""
    ab, de = (mean_over_seeds(summary, maze, w, "dynamics_rank") for w in ("ablation", "default"))
    n = len(summary[maze]["ablation"])
    verdict = ("less dynamics-aware without boredom, as the paper reports" if ab < de - margin else
               "more dynamics-aware without boredom, against the paper" if ab > de + margin else
               f"the same within {margin}: no effect of the boredom term here")
    return (f"{plots.MAZE_TITLES[maze]}: dynamics rank {ab:.2f} with beta'=0 "
            f"(mean of {n} seed{'s' if n > 1 else ''}) against {de:.2f} for ERL: {verdict}.")


# --- Appendix C -------------------------------------------------------------------------------
def switching_utility(result: dict, env: GridWorld, skill_length: int) -> dict:
    """Appendix C, measured from a run's history and snapshots.

    Early on a skill is close to a random walk: its entropy is near ln 4 and its
    boredom term (eq. 5, squared steps) per step is about the attractive term of
    eq. (4) per random-walk step, so it acts as extra attraction. Later a trained
    skill moves consistently and its per-step length in phi exceeds a random walk's.

    Returns:
        dict of arrays over the snapshots: ``updates``, ``entropy_low`` (history, nearest row),
        ``boredom_per_step`` (history ``loss_boredom`` / c) and ``rw_step`` (mean
        ``||phi(s) - phi(s')||^2`` of one uniformly random move, averaged over the states
        reached so far, from the snapshot), and their ``ratio``.
    """
    x, ent = history_array(result, "entropy_low")
    _, bored = history_array(result, "loss_boredom")
    _, reach = history_array(result, "reach")
    best = np.maximum.accumulate(reach)
    dist = env.distances(env.start)
    out = dict(updates=[], entropy_low=[], boredom_per_step=[], rw_step=[])
    for u, e in zip(result["snapshot_updates"], result["snapshots"]):
        i = max(int(np.searchsorted(x, u, side="right")) - 1, 0)
        seen = dist <= best[i]
        step = ((e[env.transitions] - e[:, None, :]) ** 2).sum(-1).mean(1)  # [n]: E_a ||phi(s') - phi(s)||^2
        out["updates"].append(int(u))
        out["entropy_low"].append(float(ent[i]))
        out["boredom_per_step"].append(float(bored[i]) / skill_length)
        out["rw_step"].append(float(step[seen].mean()))
    out = {k: np.array(v) for k, v in out.items()}
    out["ratio"] = out["boredom_per_step"] / np.maximum(out["rw_step"], 1e-12)
    return out


# --- interactive (Jupyter with a kernel) ----------------------------------------------------
def live_training_widget(budget_updates: int = 300):
    """ipywidgets controls (maze, beta', prior, updates) and a button that trains ERL live.

    Building the widget trains nothing; a click on the button runs
    :func:`erl_lite.erl.train` with a tqdm progress bar and draws the snapshots.
    """
    import ipywidgets as w
    from IPython.display import display

    from .config import erl_preset
    from .erl import train

    maze = w.Dropdown(options=[(plots.MAZE_TITLES[m], m) for m in MAZES], value="umaze", description="maze")
    beta = w.FloatSlider(value=2.0, min=0.0, max=5.0, step=0.5, description="beta'")
    prior = w.ToggleButtons(options=["nonuniform", "uniform"], value="nonuniform", description="prior")
    updates = w.IntSlider(value=budget_updates, min=50, max=4000, step=50, description="updates")
    button = w.Button(description="train", button_style="primary", icon="play")
    out = w.Output()

    def on_click(_):
        out.clear_output()
        with out:
            cfg = erl_preset(maze.value, "book", prior=prior.value, boredom_weight=float(beta.value),
                             num_updates=int(updates.value), num_snapshots=5,
                             log_every=max(1, int(updates.value) // 20))
            res = train(cfg, progress=True)
            env = GridWorld.from_name(maze.value)
            fig, axes = plt.subplots(1, len(res["snapshots"]), figsize=(3 * len(res["snapshots"]), 3))
            for ax, e, u in zip(np.atleast_1d(axes), res["snapshots"], res["snapshot_updates"]):
                plots.plot_embedding(ax, e, env, colorbar=False, s=6)
                ax.set_title(f"update {int(u)}, rank {dynamics_rank(e, env):.2f}", fontsize=9)
            fig.suptitle(f"{plots.MAZE_TITLES[maze.value]}, {prior.value} prior, beta' = {beta.value}")
            fig.tight_layout()
            plt.show()
            print(f"final dynamics rank {res['metrics']['dynamics_rank']:.3f}, "
                  f"coverage {res['metrics']['coverage']:.2f}, {res['metrics']['wall_s']:.0f} s")

    button.on_click(on_click)
    box = w.VBox([w.HBox([maze, prior]), w.HBox([beta, updates, button]), out])
    display(box)
    return box
