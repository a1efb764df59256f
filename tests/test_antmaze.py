"""AntMaze (Section 4.2): geometry, the batched stepper against gymnasium-robotics, actions, priors, resets, CLI."""
import json

import numpy as np
import pytest
import torch

from erl_lite import erl
from erl_lite.__main__ import main
from erl_lite.config import MujocoERLConfig, erl_preset
from erl_lite.runs import MUJOCO_RESULT_FILES, load_result
from erl_lite.envs.antmaze import random_action_resets as antmaze_resets
from erl_lite.envs.antmaze import (AntMazeTask, BatchedAnts, MazeGeometry, action_values, apply_prior,
                                   make_gym_env)


@pytest.fixture(scope="module")
def gym_env():
    env = make_gym_env()
    yield env
    env.close()


def test_geometry_matches_gymnasium_robotics(gym_env):
    maze, geo = gym_env.unwrapped.maze, MazeGeometry()
    assert maze.maze_size_scaling == geo.scaling == 4
    assert np.array_equal(np.asarray(maze.maze_map) == 1, geo.walls)
    for i in range(5):
        for j in range(5):
            np.testing.assert_allclose(geo.cell_rowcol_to_xy((i, j)), maze.cell_rowcol_to_xy(np.array([i, j])))
            assert tuple(geo.cell_xy_to_rowcol(geo.cell_rowcol_to_xy((i, j)))) == (i, j)


def test_corridor_distance_by_hand():
    task = AntMazeTask()
    corridor = task.corridor
    np.testing.assert_allclose(task.s0_xy, [-4, 4]), np.testing.assert_allclose(task.goal_xy, [-4, -4])
    assert corridor.length == 24.0  # 8 m right, 8 m down, 8 m left along the cell centres
    pts = np.array([[-4, 4], [0, 4.5], [4, 4], [4.5, 0], [4, -4], [-4, -4], [-5, 4.5]])
    np.testing.assert_allclose(corridor.progress(pts), [0, 4, 8, 12, 16, 24, 0])
    np.testing.assert_allclose(corridor.legs(), [8, 8, 8])  # the U's three arms, whatever the vertices between
    grid = task.geometry.grid(0.5, margin=0.5)
    assert task.geometry.is_free(grid, 0.5).all() and not task.geometry.is_free([[-4.0, 0.0]]).any()


def test_batched_stepper_matches_gymnasium_robotics(gym_env):
    obs, _ = gym_env.reset(seed=3, options=dict(reset_cell=np.array([1, 1])))
    data = gym_env.unwrapped.data
    ants = BatchedAnts(2)
    for i in range(2):
        ants.set_state(i, data.qpos.copy(), data.qvel.copy())
    rng = np.random.default_rng(0)
    for _ in range(80):  # moderate torques (-0.5, 0, 0.5): the ant stays upright, no reset
        ctrl = ants.continuous(np.repeat(rng.integers(1, 4, size=(1, 8)), 2, 0))
        obs, *_ = gym_env.step(ctrl[0].astype(np.float32))
        ants.step(ctrl)
        np.testing.assert_allclose(ants.qpos[0], data.qpos, rtol=0, atol=1e-10)
        np.testing.assert_allclose(ants.qvel[0], data.qvel, rtol=0, atol=1e-10)
        np.testing.assert_allclose(ants.observation()[0], obs["observation"], rtol=0, atol=1e-10)
        np.testing.assert_allclose(ants.xy[0], obs["achieved_goal"], rtol=0, atol=1e-10)
    assert ants.num_unhealthy == 0
    assert obs["observation"].shape == (27,)
    np.testing.assert_array_equal(ants.qpos[0], ants.qpos[1])  # same start, same actions, same states


def test_five_values_per_action_dimension(gym_env):
    space = gym_env.action_space
    values = action_values(space.low, space.high)
    assert values.shape == (8, 5)
    np.testing.assert_allclose(values, np.tile([-1.0, -0.5, 0.0, 0.5, 1.0], (8, 1)))
    ants = BatchedAnts(1)
    np.testing.assert_allclose(ants.continuous(np.array([[0, 1, 2, 3, 4, 4, 0, 2]])),
                               [[-1, -0.5, 0, 0.5, 1, 1, -1, 0]])


def test_nonuniform_prior_resets_with_p_reset_to_s0():
    ants, rng = BatchedAnts(100), np.random.default_rng(0)
    away = ants.s0_state()[0].copy()
    away[:2] = (4.0, 0.0)
    resets = []
    for _ in range(20):
        for i in range(100):
            ants.set_state(i, away, np.zeros(14))
        mask = apply_prior("nonuniform", ants, 0.2, rng)
        resets.append(mask.mean())
        np.testing.assert_array_equal(ants.qpos[mask], np.tile(ants.s0_state()[0], (mask.sum(), 1)))
        np.testing.assert_array_equal(ants.xy[~mask], np.tile([4.0, 0.0], ((~mask).sum(), 1)))
    assert abs(np.mean(resets) - 0.2) < 0.03  # 2000 draws: 3 standard errors is 0.027


def test_uniform_prior_covers_the_free_space():
    ants, rng = BatchedAnts(60), np.random.default_rng(1)
    apply_prior("uniform", ants, 0.2, rng)
    xy = ants.xy
    task = ants.task
    assert task.geometry.is_free(xy, task.uniform_margin).all()
    arms = task.corridor.progress(xy)
    assert (arms < 8).any() and ((arms > 8) & (arms < 16)).any() and (arms > 16).any()
    assert not ants.task.unhealthy(ants.qpos, ants.qvel).any()


@pytest.mark.parametrize("pose", ["flipped", "too_high"])
def test_unhealthy_ant_is_reset_to_s0_and_counted(pose):
    ants = BatchedAnts(2)
    qpos, qvel = ants.s0_state()
    bad = qpos.copy()
    bad[:2] = (4.0, 0.0)
    if pose == "flipped":
        bad[2], bad[3:7] = 0.5, (0.0, 1.0, 0.0, 0.0)  # half a turn about x: on its back
    else:
        bad[2] = 1.6
    ants.set_state(0, bad, qvel)
    reset = ants.step(np.zeros((2, 8)))
    assert reset.tolist() == [True, False] and ants.num_unhealthy == 1
    np.testing.assert_array_equal(ants.qpos[0], qpos)


def test_smoke_train_writes_every_file(tmp_path):
    out = tmp_path / "ant"
    assert main(["train", "--method", "erl", "--env", "antmaze", "--budget", "smoke", "--seed", "2",
                 "--out", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([*MUJOCO_RESULT_FILES, "provenance.json"])
    with np.load(out / "embedding_grid.npz") as g:
        xy, phi = g["xy"], g["phi"]
    assert xy.ndim == 2 and xy.shape[1] == 2 and phi.shape == (len(xy), 2) and np.isfinite(phi).all()
    assert AntMazeTask().geometry.is_free(xy).all()
    result = load_result(out)
    assert result["snapshots"].shape[1:] == (len(xy), 2)
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["env"] == "antmaze" and cfg["config"]["type"] == "MujocoERLConfig" and cfg["config"]["seed"] == 2
    assert {"boredom_scale", "num_walkers"} <= {d["field"] for d in cfg["deviations"]}
    for row in result["history"]:
        assert {"update", "env_steps", "reach", "coverage", "resets", "dynamics_rank", "wall_s"} <= set(row)
        assert 0 <= row["coverage"] <= 1 and row["reach"] >= 0
    assert -1 <= result["metrics"]["dynamics_rank"] <= 1


def test_same_seed_same_result():
    cfg = erl_preset("antmaze", "smoke", seed=5)
    a, b = erl.train(cfg, progress=False), erl.train(cfg, progress=False)
    np.testing.assert_array_equal(a["embedding"], b["embedding"])
    np.testing.assert_array_equal(a["trajectories"], b["trajectories"])
    c = erl.train(erl_preset("antmaze", "smoke", seed=6), progress=False)
    assert not np.array_equal(a["embedding"], c["embedding"])


def test_full_observation_phi_and_uniform_prior():
    result = erl.train(erl_preset("antmaze", "smoke", phi_input="full", prior="uniform"), progress=False)
    assert result["embedding"].shape[1] == 2 and np.isfinite(result["embedding"]).all()


def test_nan_loss_stops_with_runtime_error(monkeypatch):
    monkeypatch.setattr(erl, "representation_loss",
                        lambda *a, **k: torch.tensor(float("nan"), requires_grad=True))
    with pytest.raises(RuntimeError, match="representation loss is nan"):
        erl.train(erl_preset("antmaze", "smoke", p_rw=1.0), progress=False)


@pytest.mark.parametrize("extra, message", [
    (["--method", "laprep"], "--env antmaze trains ERL only"),
    (["--set", "colour=red"], "unknown config key 'colour'"),
    (["--set", "phi_input=pixels"], "phi_input must be one of"),
])
def test_errors_exit_2(extra, message, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--env", "antmaze", "--budget", "smoke", "--out", str(out), "--quiet", *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_config_defaults_are_appendix_b2():
    cfg = MujocoERLConfig()
    assert (cfg.dim, cfg.beta, cfg.boredom_weight, cfg.skill_length, cfg.num_skills, cfg.num_walkers,
            cfg.p_rw, cfg.p_reset, cfg.horizon, cfg.entropy_hi, cfg.entropy_low) == \
        (2, 0.2, 5.0, 100, 5, 32, 0.3, 0.2, 500, 0.15, 0.1)


def test_random_action_resets_counts_falls_only_when_asked():
    rng = lambda: np.random.default_rng(0)  # noqa: E731
    full = antmaze_resets(8, 150, rng(), 1.0, "ant-v5")
    falls = antmaze_resets(8, 150, rng(), 1.0, "fallen")
    gentle = antmaze_resets(8, 150, rng(), 0.2, "fallen")
    assert full > 0 and falls <= full  # hops above 1 m are resets only under Ant-v5's range
    assert gentle < full


def test_default_antmaze_departures_are_named():
    cfg = erl_preset("antmaze", "paper")
    assert (cfg.action_scale, cfg.unhealthy) == (0.5, "fallen")
    from erl_lite.config import deviations
    named = {d["field"]: d for d in deviations(cfg)}
    assert named["action_scale"]["paper"] == 1.0 and "reset" in named["action_scale"]["why"]
    assert named["unhealthy"]["paper"] == "ant-v5"
    assert (cfg.low_update, cfg.obs_norm, cfg.entropy_low) == ("ppo", True, 0.0125)
    assert named["low_update"]["paper"] == "a2c" and "PPO" in named["low_update"]["why"]
    assert "action_scale" not in {d["field"] for d in deviations(erl_preset("pointmaze", "paper"))}


def test_high_level_return_stops_at_the_first_reset():
    phi = torch.tensor([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 0.0], [5.0, 0.0]])
    keys = torch.tensor([[0, 1, 2, 3, 4]])
    tele = torch.tensor([[False, False, True, False]])  # reset after the step 2 -> 3
    np.testing.assert_allclose(erl.skill_returns(phi, keys, tele, 2).numpy(), [[2.0, 2.0]])
    np.testing.assert_allclose(erl.skill_returns(phi, keys, None, 2).numpy(), [[5.0, 5.0]])


def test_antmaze_verdicts_follow_their_numbers():
    from erl_lite.figures.fig6 import antmaze_verdict, departures_verdict
    task = AntMazeTask()
    xy = task.geometry.grid(1.0)
    progress = task.corridor.progress(xy)
    row = dict(update=10, resets_per_1000=1.0, reach_max=22.0, coverage=0.9, skill_cosine=0.5)
    good = dict(grid_xy=xy, embedding=np.stack([progress, 0 * progress], 1), history=[row])
    text = antmaze_verdict(good, random_resets=2.0, paper_random_resets=20.0)
    assert text.count("not met") == 0 and "20x fewer" in text and "2.0x fewer" in text
    bad = dict(good, embedding=xy, history=[dict(row, reach_max=5.0, resets_per_1000=10.0, skill_cosine=0.0)])
    text = antmaze_verdict(bad, random_resets=2.0, paper_random_resets=20.0)
    assert text.count("not met") == 3 and "has not learned to walk" in text
    assert "1.0 resets per 1000 steps (faithful 10.0)" in departures_verdict({"f": bad, "d": good})


@pytest.mark.parametrize("budget", ["smoke", "book", "paper"])
def test_every_budget_logs_a_history(budget):
    for env in ("antmaze", "pointmaze"):
        cfg = erl_preset(env, budget)
        assert cfg.num_updates // cfg.log_every >= 2  # the chapter's curves and tables need rows


def test_walking_verdict_names_the_runs_whose_skills_follow_their_directions():
    from erl_lite.figures.fig6 import walking_verdict

    run = lambda cos: {"history": [{"update": u, "skill_cosine": cos} for u in (10, 20)]}  # noqa: E731
    text = walking_verdict({"a2c": run(0.05), "ppo": run(0.9)})
    assert "*a2c* 0.05 after 20 updates" in text and "follow their directions (cosine >= 0.3): *ppo*." in text
    assert "In none of them" in walking_verdict({"a2c": run(0.05)})
