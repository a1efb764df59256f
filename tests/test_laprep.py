import numpy as np
import pytest
import torch

import erl_lite as erl
from erl_lite import laprep
from erl_lite.laprep import LapRepNet, sample_lags, sample_pairs, train
from erl_lite.metrics import random_walk_matrix

torch.set_num_threads(1)

TINY = dict(env="tmaze", num_updates=6, num_snapshots=3, log_every=2, horizon=10, num_walkers=4,
            batch_size=32, buffer_batches=2)


def test_smoke_train_returns_every_key_with_right_shapes():
    env = erl.GridWorld.from_name("tmaze")
    for prior, dim in (("uniform", 2), ("nonuniform", 3)):
        out = train(erl.LapRepConfig(prior=prior, dim=dim, **TINY), progress=False)
        assert set(out) == {"embedding", "snapshot_updates", "snapshots", "history", "metrics"}
        assert out["embedding"].shape == (env.n_states, dim) and out["embedding"].dtype == np.float32
        assert out["snapshot_updates"].tolist() == [2, 4, 6]
        assert out["snapshots"].shape == (3, env.n_states, dim) and out["snapshots"].dtype == np.float32
        np.testing.assert_array_equal(out["snapshots"][-1], out["embedding"])
        assert [row["update"] for row in out["history"]] == [2, 4, 6]
        for row in out["history"]:
            assert set(row) == {"update", "env_steps", "loss", "alignment", "dynamics_rank", "wall_s"}
        assert out["history"][-1]["env_steps"] == 6 * 4 * 10
        assert set(out["metrics"]) >= {"alignment", "dynamics_rank", "loss", "env_steps", "wall_s"}
        assert 0.0 <= out["metrics"]["alignment"] <= 1.0 + 1e-9


def test_same_seed_same_embedding_other_seed_other_embedding():
    a = train(erl.LapRepConfig(prior="nonuniform", **TINY), progress=False)["embedding"]
    b = train(erl.LapRepConfig(prior="nonuniform", **TINY), progress=False)["embedding"]
    c = train(erl.LapRepConfig(prior="nonuniform", seed=1, **TINY), progress=False)["embedding"]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_runs_trained_together_are_the_runs_trained_alone():
    # Lap-rep and ALLO on two mazes, two priors and two d: one loop, each run the one it is alone, bit for bit
    from erl_lite.allo import AlloObjective
    from erl_lite.allo import train as train_allo

    cfgs = [erl.LapRepConfig(prior="nonuniform", **TINY), erl.LapRepConfig(**dict(TINY, env="umaze"), seed=1, dim=3),
            erl.AlloConfig(**dict(TINY, env="fourrooms"), prior="uniform", seed=2, dim=3, anneal=0.5)]
    together = laprep.fit_together(cfgs, [laprep.LapRepObjective, laprep.LapRepObjective, AlloObjective], False)
    for cfg, got in zip(cfgs, together):
        want = (train_allo if isinstance(cfg, erl.AlloConfig) else train)(cfg, progress=False)
        np.testing.assert_array_equal(got["embedding"], want["embedding"])
        np.testing.assert_array_equal(got["snapshots"], want["snapshots"])
        assert [{k: v for k, v in r.items() if k != "wall_s"} for r in got["history"]] == \
               [{k: v for k, v in r.items() if k != "wall_s"} for r in want["history"]]
    assert not np.array_equal(together[0]["embedding"], train(erl.LapRepConfig(seed=1, **TINY), False)["embedding"])
    with pytest.raises(ValueError, match="same num_updates and horizon"):
        laprep.fit_together([cfgs[0], erl.LapRepConfig(**dict(TINY, horizon=11))], [laprep.LapRepObjective] * 2)


def test_nan_loss_raises(monkeypatch):
    monkeypatch.setattr(laprep, "laplacian_loss", lambda *args: torch.tensor(float("nan"), requires_grad=True))
    with pytest.raises(RuntimeError, match="loss is nan at update 1"):
        train(erl.LapRepConfig(**TINY), progress=False)


def test_first_layer_lookup_equals_linear_on_one_hot():
    env = erl.GridWorld.from_name("tmaze")
    net = LapRepNet(env.n_states, 2, 16, torch.Generator().manual_seed(0))
    states = torch.tensor([0, 5, 7, 5])
    h = torch.tanh(env.one_hot(states).float() @ net.w1 + net.b1)
    expected = net.l3(torch.tanh(net.l2(h)))
    torch.testing.assert_close(net(states), expected)
    torch.testing.assert_close(net()[states], expected)


def test_lag_law_by_hand():
    # discount 0.5, max lag 3: p(k) = 0.5^(k-1) * 0.5 / (1 - 0.125) = 4/7, 2/7, 1/7
    lags = sample_lags(np.full(200000, 3), 0.5, np.random.default_rng(0))
    freq = np.bincount(lags, minlength=4)[1:] / lags.size
    np.testing.assert_allclose(freq, [4 / 7, 2 / 7, 1 / 7], atol=0.005)
    assert (sample_lags(np.array([1, 5, 9]), 0.0, np.random.default_rng(0)) == 1).all()
    uniform = sample_lags(np.full(100000, 4), 1.0, np.random.default_rng(0))
    np.testing.assert_allclose(np.bincount(uniform)[1:] / uniform.size, 0.25, atol=0.01)


def test_pairs_are_reachable_within_the_lag():
    env = erl.GridWorld.from_name("tmaze")
    rng = np.random.default_rng(0)
    walks = env.random_walk(rng.integers(0, env.n_states, 8), 20, rng)
    u, v, x, y = sample_pairs(walks, 500, 0.0, rng)   # discount 0: plain transitions
    assert all(v_ in env.transitions[u_] for u_, v_ in zip(u, v))
    u, v, _, _ = sample_pairs(walks, 500, 0.9, rng)
    dist = env.distance_matrix()
    assert (dist[u, v] <= 20).all()
    assert np.isin(x, walks).all() and np.isin(y, walks).all()


def _full_batch_loss(table, env, beta):
    """laplacian_loss in its exact expectation: u uniform, v ~ P(u); x, y independent uniform."""
    n = env.n_states
    u = np.repeat(np.arange(n), 4)
    v = env.transitions.reshape(-1)
    x, y = np.repeat(np.arange(n), n), np.tile(np.arange(n), n)
    return erl.laplacian_loss(table[u], table[v], table[x], table[y], beta)


def test_exact_eigenvectors_scaled_are_a_stationary_point_of_the_full_batch_loss():
    # With E[f_j^2] = a_j^2 along the j-th eigenvector of L = I - P (eigenvalue lam_j,
    # the constant one included) the loss is sum_j lam_j a_j^2 + beta (a_j^2 - 1)^2,
    # stationary at a_j^2 = 1 - lam_j / (2 beta).
    env, beta = erl.GridWorld.from_name("tmaze"), 0.05
    n = env.n_states
    lam, vec = np.linalg.eigh(np.eye(n) - random_walk_matrix(env))
    lam, vec = lam[:3], vec[:, :3]               # constant + 2 smallest non-constant
    scale = np.sqrt(n * (1.0 - lam / (2 * beta)))
    table = torch.tensor(vec * scale, dtype=torch.float64, requires_grad=True)
    loss = _full_batch_loss(table, env, beta)
    (grad,) = torch.autograd.grad(loss, table)
    expected = (lam * (1 - lam / (2 * beta)) + beta * (lam / (2 * beta)) ** 2).sum()
    torch.testing.assert_close(loss, torch.tensor(expected, dtype=torch.float64))
    assert grad.abs().max() < 1e-12
    # unscaled (exactly orthonormal) eigenvectors are not stationary: the gradient sees the scale
    unscaled = torch.tensor(vec * np.sqrt(n), dtype=torch.float64, requires_grad=True)
    (grad1,) = torch.autograd.grad(_full_batch_loss(unscaled, env, beta), unscaled)
    assert grad1.abs().max() > 1e-6
    # and a rotation towards a higher eigenvector raises the loss
    hi = np.linalg.eigh(np.eye(n) - random_walk_matrix(env))[1][:, 5]
    mixed = vec.copy()
    mixed[:, 2] = np.cos(0.3) * vec[:, 2] + np.sin(0.3) * hi
    worse = _full_batch_loss(torch.tensor(mixed * scale, dtype=torch.float64), env, beta)
    assert worse > loss
