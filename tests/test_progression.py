import json

import numpy as np
import pytest

from erl_lite import figures, progression
from erl_lite.envs.gridworld import GridWorld
from erl_lite.experiments import get_runs, spec
from erl_lite.figures import fig9_fig10, style
from erl_lite.figures.fig3 import progression_animation

CORRIDOR = GridWorld.from_ascii("#######\n#S....#\n#######")  # states 0..4, s0 = 0, furthest 4


def fake_result():
    snaps = np.stack([np.stack([np.arange(5.0) * k, np.zeros(5)], 1) for k in (1, 2)]).astype(np.float32)
    history = [dict(update=u, reach=r, dynamics_rank=0.5, entropy_low=1.0, loss_boredom=3.0)
               for u, r in ((1, 1), (2, 3), (3, 2), (4, 2))]
    return dict(snapshots=snaps, snapshot_updates=np.array([2, 4]), history=history,
                embedding=snaps[-1], metrics=dict(dynamics_rank=1.0, coverage=0.8))


def test_snapshot_table_by_hand():
    table = progression.snapshot_table(fake_result(), CORRIDOR)
    assert table["updates"] == [2, 4] and table["reach"] == [3, 3] and table["furthest"] == 4
    assert table["dynamics_rank"] == pytest.approx([1.0, 1.0])
    assert np.array(table["embeddings"]).shape == (2, 5, 2)
    json.dumps(table)  # plain JSON


def test_final_numbers_by_hand():
    out = progression.final_numbers(fake_result(), CORRIDOR)
    assert out["reach_fraction"] == 0.75 and out["coverage"] == 0.8
    assert out["spread"] == pytest.approx(np.sqrt(8.0))  # positions 0, 2, 4, 6, 8: rms distance to 4


def summary(ab_reach, de_reach, ab_rank, de_rank, seeds=5):
    """A figure's summary on the U-maze: ``seeds`` runs per side at the given means, spread +-0.01."""
    jitter = np.linspace(-0.01, 0.01, seeds)
    rows = lambda reach, rank: {s: dict(reach_fraction=reach + j, dynamics_rank=rank + j, coverage=0.5)  # noqa: E731
                                for s, j in enumerate(jitter)}
    return {"umaze": {"ablation": rows(ab_reach, ab_rank), "default": rows(de_reach, de_rank)}}


@pytest.mark.parametrize("ab, de, words", [
    (0.5, 1.0, "exploration stops short"),
    (0.97, 0.95, "exploration does not stop short"),
    (0.9, 0.6, "exploration does not stop short"),
])
def test_exploration_wording_follows_the_verdict(ab, de, words):
    text = fig9_fig10.describe_exploration(summary(ab, de, 0.5, 0.5), "umaze")
    assert words in text and f"{ab:.0%}" in text and "mean of 5 seeds" in text


def test_figure9_names_the_rank_beside_the_reach_and_one_seed_decides_nothing():
    # reach within the margin but the representation worse: the sentence says both
    text = fig9_fig10.describe_exploration(summary(0.99, 1.0, 0.43, 1.0), "umaze")
    assert "does not stop short" in text and "0.43" in text and "1.00" in text and "less dynamics-aware" in text
    text = fig9_fig10.describe_exploration(summary(0.5, 1.0, 0.43, 1.0, seeds=1), "umaze")
    assert text.count("inconclusive at 1 seed (one seed has no interval)") == 2


@pytest.mark.parametrize("ab, de, words", [
    (0.5, 0.9, "less dynamics-aware"), (0.95, 0.6, "not less dynamics-aware"), (0.9, 0.92, "not less dynamics-aware"),
])
def test_rank_wording_follows_the_verdict(ab, de, words):
    assert words in fig9_fig10.describe_rank(summary(1, 1, ab, de), "umaze")


def test_specs_are_the_shared_runs():
    specs = progression.progression_specs("smoke")
    assert specs[0] == spec("erl", "umaze", seed=0, budget="smoke")
    assert len(specs) == len(progression.MAZES) * len(progression.SEEDS)
    ab = progression.ablation_specs("smoke")
    assert len(ab) == 2 * sum(len(s) for s in progression.ABLATION_SEEDS.values())
    assert all(s["boredom_weight"] == 0.0 for s in ab)


def test_figures_are_registered():
    names = figures.available()
    assert {"fig3", "fig9", "fig10"} <= set(names)


def history_at(result, update, key):
    """The history's ``key`` in the row logged at ``update`` (written by train, not by the figure)."""
    (value,) = [row[key] for row in result["history"] if row["update"] == update]
    return value


def best_reach_until(result, update):
    """Furthest reach in the history rows up to ``update``, by a plain loop."""
    return max([row["reach"] for row in result["history"] if row["update"] <= update], default=0)


def inked_fraction(png):
    """Fraction of the PNG's pixels that are not white."""
    from matplotlib.image import imread

    return float((imread(png)[..., :3].min(-1) < 0.95).mean())


def axes_by_ylabel(fig, word):
    return [ax for ax in fig.axes if word in ax.get_ylabel()]


@pytest.fixture(scope="module")
def smoke_store(tmp_path_factory):
    """A run store for the smoke runs of this module, and the default runs {(maze, seed): result}."""
    root = tmp_path_factory.mktemp("store")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ERL_RUN_DIR", str(root / "runs"))
        mp.setenv("ERL_PROCESSES", "1")
        specs = progression.progression_specs("smoke")
        runs = {(s["env"], s["seed"]): r for s, r in zip(specs, get_runs(specs, progress=False))}
        yield root, runs


def test_fig3_data_follows_the_runs(smoke_store):
    root, runs = smoke_store
    fig, data = figures.make("fig3", "smoke", out=root)
    assert inked_fraction(root / "fig3.png") > 0.02
    payload = json.loads((root / "fig3.json").read_text())
    assert payload["budget"] == "smoke" and payload["data"]["umaze"]["0"]["updates"] == data["umaze"][0]["updates"]
    assert set(data) == set(progression.MAZES) and all(set(data[m]) == set(progression.SEEDS) for m in data)
    for (maze, seed), res in runs.items():
        row = data[maze][seed]
        assert row["updates"] == res["snapshot_updates"].tolist()
        assert row["dynamics_rank"] == pytest.approx([history_at(res, u, "dynamics_rank") for u in row["updates"]])
        assert row["reach"] == [best_reach_until(res, u) for u in row["updates"]]
        env = GridWorld.from_name(maze)
        assert row["furthest"] == env.distances(env.start).max()
        np.testing.assert_allclose(row["embeddings"], res["snapshots"], atol=1e-5)


def test_fig3_panels_and_curves(smoke_store):
    _, runs = smoke_store
    fig, data = figures.make("fig3", "smoke")
    # one panel per snapshot of seed 0 on each maze, titled with its update and rank
    snap_axes = [ax for ax in fig.axes if ax.get_title().startswith("update ")]
    expected = [f"update {u}\nrank {r:.2f}" for m in progression.MAZES
                for u, r in zip(data[m][0]["updates"], data[m][0]["dynamics_rank"])]
    assert [ax.get_title() for ax in snap_axes] == expected
    # laid out to be read at the book's column width: one figure about 8 in wide, one subfigure
    # per maze with its panels in rows of five, of one size, and a colour bar for the BFS distance
    assert fig.get_figwidth() <= 8.5 and len(fig.subfigs) == len(progression.MAZES) + 1
    for sub, maze in zip(fig.subfigs, progression.MAZES):
        assert sub.get_suptitle().startswith(f"{style.MAZE_TITLES[maze]} (seed 0)")
        panels = [ax for ax in sub.axes if ax.get_title().startswith("update ")]
        n = len(data[maze][0]["updates"])
        assert len(panels) == n
        specs = [ax.get_subplotspec() for ax in panels]
        assert [(ss.rowspan.start, ss.colspan.start) for ss in specs] == [(i // 5, i % 5) for i in range(n)]
        assert all(ax.get_subplotspec().get_gridspec().get_geometry() == (-(-n // 5), 5) for ax in panels)
        (colorbar,) = [ax for ax in sub.axes if ax not in panels]
        assert colorbar.get_ylabel() == "BFS distance\nfrom $s_0$ (steps)"
        (scatter, _) = panels[0].collections  # the states, then s0
        assert scatter.get_cmap().name == style.DISTANCE_CMAP
        env = GridWorld.from_name(maze)
        np.testing.assert_array_equal(scatter.get_array(), env.distances(env.start))
    fig.canvas.draw()
    width = min(ax.get_window_extent().width for ax in snap_axes) / fig.dpi
    assert width >= fig.get_figwidth() / 7  # each panel at least a seventh of the figure's width
    # the two curves: one line per maze, the mean over seeds 0, 1, 2 of what the history says
    (ax_reach,), (ax_rank,) = axes_by_ylabel(fig, "furthest state"), axes_by_ylabel(fig, "dynamics rank")
    assert ax_reach.get_xlabel() == ax_rank.get_xlabel() == "update"
    for ax, value in ((ax_reach, lambda res, env, u: best_reach_until(res, u) / env.distances(env.start).max()),
                      (ax_rank, lambda res, env, u: history_at(res, u, "dynamics_rank"))):
        means = [line for line in ax.get_lines() if not line.get_label().startswith("_")]
        seed_lines = [line for line in ax.get_lines() if line.get_label().startswith("_")]
        assert len(means) == len(progression.MAZES)
        assert len(seed_lines) == len(progression.MAZES) * len(progression.SEEDS)  # a thin line per seed
        for k, (line, maze) in enumerate(zip(means, progression.MAZES)):
            env, x = GridWorld.from_name(maze), line.get_xdata()
            per_seed = [[value(runs[maze, s], env, u) for u in x] for s in progression.SEEDS]
            np.testing.assert_allclose(line.get_ydata(), np.mean(per_seed, 0))
            for thin, y in zip(seed_lines[k * len(progression.SEEDS):], per_seed):
                np.testing.assert_allclose(thin.get_ydata(), y)


def test_fig9_at_smoke(smoke_store):
    fig, data = figures.make("fig9", "smoke")
    assert data["prior"] == "nonuniform" and set(data["summary"]["tmaze"]["ablation"]) == {0}
    assert set(data["summary"]["umaze"]["default"]) == set(progression.SEEDS)
    ab_specs = progression.ablation_specs("smoke", "nonuniform")
    for s, res in zip(ab_specs, get_runs(ab_specs, progress=False)):
        env = GridWorld.from_name(s["env"])
        final = data["summary"][s["env"]]["ablation"][s["seed"]]
        last = res["history"][-1]["update"]
        assert final["reach_fraction"] == pytest.approx(best_reach_until(res, last) / env.distances(env.start).max())
        assert final["dynamics_rank"] == pytest.approx(history_at(res, last, "dynamics_rank"))
    assert len([ax for ax in fig.axes if "rank" in ax.get_title() and "seed 0" in ax.get_title()]) == 3
    (ax_rank,) = axes_by_ylabel(fig, "dynamics rank")
    means = [line for line in ax_rank.get_lines() if not line.get_label().startswith("_")]
    assert [line.get_linestyle() for line in means] == ["-"] * 3 + ["--"] * 3  # ERL, then beta' = 0


def test_progression_animation_at_smoke(smoke_store):
    html = progression_animation("smoke")
    assert "<input" in html and 'type="range"' in html and html.count("data:image/png") >= 2
