"""Interactive controls for Jupyter with a kernel: train ERL live from the progression chapter."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .envs.gridworld import GridWorld
from .figures import style
from .metrics import dynamics_rank
from .progression import MAZES


def live_training_widget(budget_updates: int = 300):
    """ipywidgets controls (maze, beta', prior, updates) and a button that trains ERL live.

    Building the widget trains nothing; a click on the button runs
    :func:`erl_lite.erl.train` with a tqdm progress bar and draws the snapshots.
    """
    import ipywidgets as w
    from IPython.display import display

    from .config import erl_preset
    from .erl import train

    maze = w.Dropdown(options=[(style.MAZE_TITLES[m], m) for m in MAZES], value="umaze", description="maze")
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
                style.plot_embedding(ax, e, env, colorbar=False, s=6)
                ax.set_title(f"update {int(u)}, rank {dynamics_rank(e, env):.2f}", fontsize=9)
            fig.suptitle(f"{style.MAZE_TITLES[maze.value]}, {prior.value} prior, beta' = {beta.value}")
            fig.tight_layout()
            plt.show()
            print(f"final dynamics rank {res['metrics']['dynamics_rank']:.3f}, "
                  f"coverage {res['metrics']['coverage']:.2f}, {res['metrics']['wall_s']:.0f} s")

    button.on_click(on_click)
    box = w.VBox([w.HBox([maze, prior]), w.HBox([beta, updates, button]), out])
    display(box)
    return box
