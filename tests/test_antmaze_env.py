"""AntMazeEnv (envs/antmaze_env.py): one ant of BatchedAnts as a gymnasium env, for Figure 7's SAC agents,
and Lap-rep's random walks on ERL's ants (laprep_mujoco, env="antmaze")."""
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from erl_lite.envs.antmaze import BatchedAnts
from erl_lite.envs.antmaze_env import FALLEN, AntMazeEnv
from erl_lite.envs.rewards import PositionGoalReward


def test_passes_gymnasiums_checker_and_starts_at_rest_at_s0():
    env = AntMazeEnv()
    with pytest.warns(UserWarning):  # the unbounded observation box (velocities), as Ant-v5's
        check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(info["xy"], FALLEN.s0_xy)
    np.testing.assert_allclose(obs[:2] * 10.0, FALLEN.s0_xy, atol=1e-6)  # x, y over the 10 m half-width
    assert obs.shape == (29,) and np.all(obs[2 + 13:] == 0.0)  # qvel at rest
    assert env.action_space.shape == (8,) and env.action_space.high.tolist() == [1.0] * 8


@pytest.mark.parametrize("scale", [1.0, 0.5])
def test_steps_are_the_batched_steppers_and_actions_are_clipped_then_scaled(scale):
    env, ants = AntMazeEnv(action_scale=scale), BatchedAnts(1, FALLEN)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = rng.uniform(-2.0, 2.0, size=8)  # beyond the range: the env clips as MuJoCo's ctrlrange would
        obs, reward, terminated, truncated, info = env.step(a.astype(np.float32))
        ants.step(scale * np.clip(a.astype(np.float32).astype(np.float64), -1.0, 1.0)[None])
        np.testing.assert_array_equal(info["xy"], ants.xy[0])
        np.testing.assert_allclose(obs[2:], ants.observation()[0], rtol=1e-6, atol=1e-6)
        assert reward == 0.0 and not terminated and not truncated


def test_a_fall_puts_the_ant_back_at_s0_and_the_episode_goes_on():
    env = AntMazeEnv()
    env.reset(seed=0)
    qpos, qvel = env.ants.s0_state()
    flipped = qpos.copy()
    flipped[:2], flipped[2], flipped[3:7] = (4.0, 0.0), 0.5, (0.0, 1.0, 0.0, 0.0)  # on its back
    env.ants.set_state(0, flipped, qvel)
    _, _, terminated, truncated, info = env.step(np.zeros(8, np.float32))
    assert info["fell"] and not terminated and not truncated
    np.testing.assert_array_equal(info["xy"], FALLEN.s0_xy)
    high = qpos.copy()
    high[2] = 1.6  # above Ant-v5's 1 m: a hop, not a fall, in this task
    env.ants.set_state(0, high, qvel)
    assert not env.step(np.zeros(8, np.float32))[4]["fell"]


def test_bad_action_scale_is_an_error():
    with pytest.raises(ValueError, match="action_scale"):
        AntMazeEnv(action_scale=0.0)


def test_the_goal_reward_ends_the_episode_at_g():
    env = PositionGoalReward(AntMazeEnv(), FALLEN.goal_xy, "dense", phi=lambda xy: np.asarray(xy), eps=0.5)
    env.reset(seed=0)
    _, r, terminated, _, info = env.step(np.zeros(8, np.float32))
    assert not terminated and not info["success"]
    assert r == pytest.approx(-np.linalg.norm(info["xy"] - FALLEN.goal_xy))  # -8 m through the wall at s0
    qpos, qvel = env.unwrapped.ants.s0_state()
    qpos[:2] = FALLEN.goal_xy + (0.2, 0.0)
    env.unwrapped.ants.set_state(0, qpos, qvel)
    _, r, terminated, _, info = env.step(np.zeros(8, np.float32))
    assert terminated and info["success"] and r == pytest.approx(-np.linalg.norm(info["xy"] - FALLEN.goal_xy))


def test_laprep_walks_on_erls_ants_start_at_s0_with_half_the_torques():
    from erl_lite.config import MUJOCO_PRESETS
    from erl_lite.laprep_mujoco import collect, laprep_mujoco_preset, make_walkers

    cfg = laprep_mujoco_preset("smoke", env="antmaze", num_batches=2, num_walkers=3, horizon=15)
    assert (cfg.horizon, cfg.grid_spacing) == (15, 0.5)
    assert laprep_mujoco_preset("book", env="antmaze").horizon * 32 * 31 == 496_000
    walkers = make_walkers(cfg)
    np.testing.assert_allclose(walkers.values[:, [0, -1]], [[-0.5, 0.5]] * 8)  # MUJOCO_PRESETS' action_scale
    assert MUJOCO_PRESETS["antmaze"]["action_scale"] == 0.5 and walkers.task.healthy_z[1] == np.inf
    walkers.close()
    walks, falls = collect(cfg, np.random.default_rng(0))
    assert walks.shape == (6, 16, 2) and falls >= 0
    np.testing.assert_array_equal(walks[:3, 0], np.broadcast_to(FALLEN.s0_xy, (3, 2)))
    assert FALLEN.geometry.is_free(walks.reshape(-1, 2)).all()
    # the non-uniform prior carries the walkers on: a batch starts where the last ended, or at s0
    starts, ends = walks[3:, 0], walks[:3, -1]
    assert all(np.allclose(s, e) or np.allclose(s, FALLEN.s0_xy) for s, e in zip(starts, ends))


def test_ant_task_names_the_healthy_range_of_the_config():
    from erl_lite.envs.antmaze import HEALTHY_Z, AntMazeTask, ant_task

    assert ant_task("ant-v5") == AntMazeTask() and ant_task("ant-v5").healthy_z == HEALTHY_Z
    assert ant_task("fallen").healthy_z == (0.2, np.inf) and FALLEN == ant_task("fallen")
    with pytest.raises(ValueError, match="unhealthy"):
        ant_task("tired")
