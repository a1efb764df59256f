"""Lap-rep in the PointMaze (laprep_mujoco.py): the data of each prior, the pairs, and a short training."""
import numpy as np
import pytest
import torch

from erl_lite.envs.pointmaze import PointMazeTask
from erl_lite.laprep import sample_pairs
from erl_lite.laprep_mujoco import MujocoLapRepConfig, collect, laprep_mujoco_preset, train
from erl_lite.losses import laplacian_loss


def test_nonuniform_data_starts_at_s0_and_carries_on():
    cfg = MujocoLapRepConfig(num_walkers=8, horizon=20, num_batches=30, p_reset=0.5)
    walks, _ = collect(cfg, np.random.default_rng(0))
    task = PointMazeTask()
    assert walks.shape == (30 * 8, 21, 2)
    starts = walks[:, 0].reshape(30, 8, 2)
    np.testing.assert_array_equal(starts[0], np.tile(task.s0_xy, (8, 1)))  # the first batch: every walker at s0
    ends = walks[:, -1].reshape(30, 8, 2)
    at_s0 = np.all(starts[1:] == task.s0_xy, -1)
    carried = np.all(starts[1:] == ends[:-1], -1)  # the others go on from where their last walk ended
    assert (at_s0 | carried).all()
    assert abs(at_s0[~np.all(ends[:-1] == task.s0_xy, -1)].mean() - 0.5) < 0.1  # p_reset = 0.5
    assert task.geometry.is_free(walks.reshape(-1, 2), margin=0.05).all()  # the ball stays out of the walls


def test_uniform_data_starts_anywhere_free():
    cfg = MujocoLapRepConfig(prior="uniform", num_walkers=50, horizon=5, num_batches=4)
    walks, _ = collect(cfg, np.random.default_rng(1))
    task = PointMazeTask()
    starts = walks[:, 0]
    assert task.geometry.is_free(starts, task.uniform_margin).all()
    assert len(np.unique(starts, axis=0)) == len(starts)  # a new position for every walk
    # uniform over the free space: the top corridor (y > 0.5) is 3 of the 7 free cells
    assert abs((starts[:, 1] > 0.5).mean() - 3 / 7) < 0.12


def test_pairs_index_one_walk_and_the_loss_is_the_gridworlds():
    rng = np.random.default_rng(2)
    walks = rng.normal(size=(6, 11, 2))
    index = np.arange(6 * 11).reshape(6, 11)
    u, v, x, y = sample_pairs(index, 200, 0.9, rng)
    assert (u // 11 == v // 11).all() and (v > u).all()  # (u, v): the same walk, v later
    feats = torch.as_tensor(walks.reshape(-1, 2))
    f = feats[torch.from_numpy(np.concatenate([u, v, x, y]))].split(200)
    by_hand = 0.5 * ((f[0] - f[1]) ** 2).sum(-1).mean() + 0.1 * (
        ((f[2] * f[3]).sum(-1) ** 2 - (f[2] ** 2).sum(-1) - (f[3] ** 2).sum(-1) + 2).mean())
    torch.testing.assert_close(laplacian_loss(*f, 0.1), by_hand)


def test_training_orders_the_corridor():
    cfg = laprep_mujoco_preset("smoke", prior="uniform", num_batches=2, num_walkers=16, horizon=50,
                               num_updates=300, log_every=100)
    out = train(cfg, progress=False)
    assert out["embedding"].shape == (len(out["grid_xy"]), 2) and out["snapshots"].shape[1:] == out["embedding"].shape
    assert [r["update"] for r in out["history"]] == [100, 200, 300]
    assert out["metrics"]["env_steps"] == 2 * 16 * 50
    # 300 updates on 1,600 uniform transitions already put the far end far from s0 in phi (0.91 measured)
    assert out["metrics"]["rank_far_end"] > 0.8, out["metrics"]


def test_same_seed_same_representation():
    cfg = laprep_mujoco_preset("smoke", num_batches=1, num_walkers=4, horizon=10, num_updates=20, log_every=10)
    a, b = train(cfg, progress=False), train(cfg, progress=False)
    np.testing.assert_array_equal(a["embedding"], b["embedding"])
    np.testing.assert_array_equal(a["trajectories"], b["trajectories"])
    c = train(laprep_mujoco_preset("smoke", num_batches=1, num_walkers=4, horizon=10, num_updates=20, log_every=10,
                                   seed=1), progress=False)
    assert not np.array_equal(a["embedding"], c["embedding"])


def test_bad_configs_are_errors():
    with pytest.raises(ValueError, match="prior"):
        MujocoLapRepConfig(prior="everywhere")
    with pytest.raises(ValueError, match="env"):
        MujocoLapRepConfig(env="fourrooms")
    with pytest.raises(ValueError, match="num_updates"):
        MujocoLapRepConfig(num_updates=0)
