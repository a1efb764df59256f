"""PointMaze and the MuJoCo maze layer: the batched stepper against gymnasium-robotics, threads,
priors, the Figure 6 measure, training and an exact resume."""
import numpy as np
import pytest

from erl_lite import erl
from erl_lite.__main__ import main
from erl_lite.config import erl_preset
from erl_lite.domains import figure6_ranks
from erl_lite.envs.mujoco_maze import apply_prior, cells_visited, coverage_cells
from erl_lite.envs.pointmaze import MAX_SPEED, BatchedPoints, PointMazeTask, make_gym_env
from erl_lite.runs import MUJOCO_RESULT_FILES, load_result


def test_geometry_matches_gymnasium_robotics():
    env = make_gym_env()
    maze, geo = env.unwrapped.maze, PointMazeTask().geometry
    assert maze.maze_size_scaling == geo.scaling == 1
    assert np.array_equal(np.asarray(maze.maze_map) == 1, geo.walls)
    for i in range(5):
        for j in range(5):
            np.testing.assert_allclose(geo.cell_rowcol_to_xy((i, j)), maze.cell_rowcol_to_xy(np.array([i, j])))
    env.close()
    task = PointMazeTask()
    np.testing.assert_allclose(task.s0_xy, [-1, 1]), np.testing.assert_allclose(task.goal_xy, [-1, -1])
    assert task.corridor.length == 6.0


def test_batched_stepper_matches_gymnasium_robotics():
    env = make_gym_env()
    obs, _ = env.reset(seed=3, options=dict(reset_cell=np.array([1, 1])))
    data = env.unwrapped.data
    points = BatchedPoints(3, num_threads=2)
    for i in range(3):
        points.set_state(i, data.qpos.copy(), data.qvel.copy())
    rng = np.random.default_rng(0)
    for _ in range(300):  # long enough to hit walls and the speed limit
        ctrl = points.continuous(np.repeat(rng.integers(0, 5, size=(1, 2)), 3, 0))
        obs, *_ = env.step(ctrl[0].astype(np.float32))
        points.step(ctrl)
        np.testing.assert_array_equal(points.qpos[0], data.qpos)
        np.testing.assert_array_equal(points.qvel[0], data.qvel)
        np.testing.assert_array_equal(np.r_[points.qpos[0], points.qvel[0]], obs["observation"])
    np.testing.assert_array_equal(points.qpos[0], points.qpos[2])  # same start, same actions, same states
    env.close()
    points.close()


def test_speed_is_clipped_and_walls_hold():
    points, rng = BatchedPoints(16), np.random.default_rng(1)
    task = points.task
    for _ in range(400):  # full force in one direction per walker, then random
        points.step(points.continuous(rng.integers(0, 5, size=(16, 2))))
        assert np.abs(points.qvel).max() <= MAX_SPEED * 1.5  # clipped before each step, then one step of force
        # the ball (radius 0.1) stays out of the wall cells: its centre is inside the free space
        assert task.geometry.is_free(points.xy, margin=0.05).all()


def test_threads_do_not_change_the_states():
    a, b = BatchedPoints(8, num_threads=1), BatchedPoints(8, num_threads=3)
    rng = np.random.default_rng(2)
    for _ in range(100):
        ctrl = a.continuous(rng.integers(0, 5, size=(8, 2)))
        a.step(ctrl), b.step(ctrl)
    np.testing.assert_array_equal(a.qpos, b.qpos), np.testing.assert_array_equal(a.qvel, b.qvel)
    b.close()


def test_walkers_share_one_compiled_model_and_nothing_else():
    a, b = BatchedPoints(4), BatchedPoints(4)
    assert a.model is b.model  # compiled once per process (mujoco_maze.body_model)
    rng = np.random.default_rng(5)
    steps = [a.continuous(rng.integers(0, 5, size=(4, 2))) for _ in range(50)]
    for ctrl in steps:  # a steps while b rests, then b takes the same steps: the same states
        a.step(ctrl)
    assert not np.array_equal(a.qpos, b.qpos)
    for ctrl in steps:
        b.step(ctrl)
    np.testing.assert_array_equal(a.qpos, b.qpos), np.testing.assert_array_equal(a.qvel, b.qvel)
    a.init_qpos[:] = 99.0  # a walker's rest pose is its own copy
    assert not np.array_equal(BatchedPoints(1).init_qpos, a.init_qpos)


def test_nonuniform_prior_resets_with_p_reset():
    points, rng = BatchedPoints(200), np.random.default_rng(0)
    away = np.array([1.0, 0.0])
    for i in range(200):
        points.set_state(i, away, np.zeros(2))
    mask = apply_prior("nonuniform", points, 0.3, rng)
    assert abs(mask.mean() - 0.3) < 3 * np.sqrt(0.3 * 0.7 / 200)
    np.testing.assert_array_equal(points.xy[mask], np.tile(points.task.s0_xy, (mask.sum(), 1)))
    np.testing.assert_array_equal(points.xy[~mask], np.tile(away, ((~mask).sum(), 1)))
    apply_prior("uniform", points, 0.3, rng)
    assert points.task.geometry.is_free(points.xy, points.task.uniform_margin).all()


def test_coverage_cells_by_hand():
    task = PointMazeTask()
    cells, index = coverage_cells(task)  # quarter-metre cells: 7 free maze cells x 16
    assert len(cells) == 7 * 16 and index.shape == (20, 20)
    idx = cells_visited(task, index, np.array([[-1.1, 1.1], [-1.05, 1.05], [0.0, 0.0], [1.0, -1.0]]))
    assert len(idx) == 2  # the first two points share a cell, the centre of the map is a wall


def test_figure6_ranks_by_hand():
    task = PointMazeTask()
    xy = task.geometry.grid(0.125, margin=0.125)
    progress = task.corridor.progress(xy)
    # phi that lays the corridor out straight ranks 1 from both ends
    straight = np.stack([progress, np.zeros_like(progress)], 1)
    ranks = figure6_ranks(xy, straight, task)
    assert ranks["s0"] > 0.999 and ranks["far_end"] > 0.999
    # the raw position ignores the wall: the far end looks close to s0
    raw = figure6_ranks(xy, xy, task)
    assert raw["s0"] < 0.9 and raw["best"] == max(raw["s0"], raw["far_end"])


def test_smoke_train_writes_every_file(tmp_path):
    out = tmp_path / "point"
    assert main(["train", "--env", "pointmaze", "--budget", "smoke", "--seed", "1", "--out", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([*MUJOCO_RESULT_FILES, "provenance.json"])
    result = load_result(out)
    assert result["grid_xy"].shape[1] == 2 and result["embedding"].shape == (len(result["grid_xy"]), 2)
    assert result["trajectories"].shape == (4, 21, 2)
    assert {"dynamics_rank", "rank_far_end", "coverage", "reach_max", "resets_per_1000"} <= set(result["metrics"])


@pytest.mark.parametrize("env", ["pointmaze", "antmaze"])
def test_threads_and_a_resumed_run_give_the_same_result(env, tmp_path, monkeypatch):
    cfg = erl_preset(env, "smoke", num_updates=6, skill_length=5, horizon=10)
    base = erl.train(cfg, progress=False)
    threaded = erl.train(cfg, progress=False, threads=2)
    np.testing.assert_array_equal(base["embedding"], threaded["embedding"])
    np.testing.assert_array_equal(base["trajectories"], threaded["trajectories"])
    # kill the run after its checkpoint at update 3, then resume it
    ckpt = tmp_path / "ck.pt"
    calls = {"n": 0}
    real = erl.representation_loss

    def dying(*a, **k):
        calls["n"] += 1
        if calls["n"] == 5:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(erl, "representation_loss", dying)
    with pytest.raises(KeyboardInterrupt):
        erl.train(cfg, progress=False, checkpoint=ckpt, checkpoint_every=3)
    assert ckpt.is_file()
    monkeypatch.setattr(erl, "representation_loss", real)
    resumed = erl.train(cfg, progress=False, checkpoint=ckpt, checkpoint_every=3)
    np.testing.assert_array_equal(base["embedding"], resumed["embedding"])
    np.testing.assert_array_equal(base["trajectories"], resumed["trajectories"])
    assert not ckpt.exists()


def test_pointmaze_targets_are_computed_from_the_grid():
    from erl_lite.figures.fig6 import pointmaze_targets, pointmaze_targets_table, runs_table
    task = PointMazeTask()
    xy = task.geometry.grid(0.25, margin=0.125)
    progress = task.corridor.progress(xy)
    good = dict(grid_xy=xy, embedding=np.stack([progress, 0 * progress], 1),
                config={"config": {"seed": 0, "num_updates": 10}},
                metrics=dict(coverage=0.95, wall_s=120.0), history=[dict(update=10, coverage=0.95)])
    bad = dict(good, embedding=xy, metrics=dict(coverage=0.5, wall_s=400.0))
    rows = pointmaze_targets([good, bad])
    assert rows[0]["met"] == dict(rank=True, coverage=True, minutes=True)
    assert rows[1]["met"] == dict(rank=False, coverage=False, minutes=False)
    table = pointmaze_targets_table(rows)
    assert table.count("**not met**") == 3 and len(table.splitlines()) == 4
    assert "| a | 10 |" in runs_table({"a": good})


def test_position_representation_is_the_scaled_position_and_phi_is_not_trained():
    # the probe of MujocoERLConfig.representation: phi frozen at (x, y) / half-width
    cfg = erl_preset("pointmaze", "smoke", representation="position")
    res = erl.train(cfg, progress=False)
    from erl_lite.domains import make_domain
    import torch
    untrained, _ = make_domain(cfg, np.random.default_rng(0)).networks(torch.Generator().manual_seed(cfg.seed))
    for name, value in untrained.state_dict().items():  # phi's weights are those it started with
        assert torch.equal(value, res["networks"]["phi"][name]), name
    half_width = PointMazeTask().geometry.x_center
    np.testing.assert_allclose(res["embedding"], res["grid_xy"] / half_width, rtol=1e-6)
    # the rewards came from the position: Figure 6's rank of the position itself
    assert res["metrics"]["dynamics_rank"] == pytest.approx(
        figure6_ranks(res["grid_xy"], res["grid_xy"], PointMazeTask())["s0"])
    fresh = erl_preset("pointmaze", "smoke", representation="learned")
    learned = erl.train(fresh, progress=False)
    assert not np.allclose(learned["embedding"], res["embedding"])
    with pytest.raises(ValueError, match="needs dim=2"):
        erl_preset("pointmaze", "smoke", representation="position", dim=3)


def test_antmaze_checks_follow_the_targets():
    from erl_lite.figures.fig6 import ANTMAZE_TARGETS, antmaze_checks
    from erl_lite.envs.antmaze import AntMazeTask

    task = AntMazeTask()
    xy = task.geometry.grid(1.0, margin=0.5)
    progress = task.corridor.progress(xy)
    run = dict(grid_xy=xy, embedding=np.stack([progress, np.zeros_like(progress)], 1),  # phi = the corridor
               history=[dict(resets_per_1000=2.0, reach_max=21.0)])
    out = antmaze_checks(run, paper_random_resets=20.0)
    assert out["rank"] == (pytest.approx(1.0), True)
    assert out["reach"] == (21.0, True) and out["fewer_resets"] == (pytest.approx(10.0), True)
    run["history"] = [dict(resets_per_1000=10.0, reach_max=ANTMAZE_TARGETS["reach"] - 1)]
    out = antmaze_checks(run, paper_random_resets=20.0)
    assert not out["reach"][1] and not out["fewer_resets"][1]
