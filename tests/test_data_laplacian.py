"""The exact Lap-rep objective on a run's own data, against sampling and against optimisation."""
import numpy as np
import pytest
import torch

import erl_lite as erl
from erl_lite.allo import lagged_eigenvalues
from erl_lite.data_laplacian import BufferObjective, DataLaplacian, pair_law, start_law
from erl_lite.laprep import RandomWalkData, lag_law, lag_weights, sample_lags
from erl_lite.losses import laplacian_loss
from erl_lite.metrics import laplacian_eigenvectors, random_walk_matrix

ROOM = """
#######
#S....#
#.###.#
#.....#
#######
"""


def room_cfg(prior, **kw):
    kw = {"num_walkers": 8, "buffer_batches": 4, **kw}
    return erl.LapRepConfig(env="room", prior=prior, horizon=6, p_reset=0.3,
                            beta=1.0, **kw)  # beta above the eigenvalues: no feature is 0  # beta above the eigenvalues: no feature is 0


def test_lag_law_is_the_law_sample_lags_draws_from():
    rng = np.random.default_rng(0)
    for discount in (0.0, 0.5, 0.9, 1.0):
        lags = sample_lags(np.full(200_000, 5), discount, rng)
        freq = np.bincount(lags, minlength=6)[1:] / len(lags)
        np.testing.assert_allclose(freq, lag_law(5, discount), atol=4e-3)
    # the mean over the start step t is lag_weights' law
    K = 7
    mixed = sum(np.pad(lag_law(K - t, 0.9), (0, t)) for t in range(K)) / K
    np.testing.assert_allclose(mixed, lag_weights(K, 0.9))


def test_start_law_of_the_nonuniform_prior_is_stationary():
    env = erl.GridWorld.from_ascii(ROOM)
    pi = start_law(env, "nonuniform", 0.3, 6)
    step = 0.3 * np.eye(env.n_states)[env.start] + 0.7 * pi @ np.linalg.matrix_power(random_walk_matrix(env), 6)
    np.testing.assert_allclose(pi, step, atol=1e-12)
    assert pi.sum() == pytest.approx(1.0) and pi[env.start] > 0.3
    np.testing.assert_allclose(start_law(env, "uniform", 0.3, 6), 1 / env.n_states)
    with pytest.raises(ValueError, match="unknown prior"):
        start_law(env, "gaussian", 0.3, 6)


@pytest.mark.parametrize("prior", ["uniform", "nonuniform"])
def test_pair_law_is_the_frequency_of_the_pairs_the_collector_draws(prior):
    """W and rho against the pairs of Lap-rep's own collector and sampler, after it has mixed."""
    env = erl.GridWorld.from_ascii(ROOM)
    cfg = room_cfg(prior)
    W, rho = pair_law(env, prior, cfg.p_reset, cfg.horizon, cfg.discount)
    assert W.sum() == pytest.approx(1.0) and rho.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(W, W.T)
    rng = np.random.default_rng(1)
    n = env.n_states
    counts, xs = np.zeros((n, n)), np.zeros(n)
    data = RandomWalkData(cfg, env, rng)
    for _ in range(50):
        data.collect(rng)
    for _ in range(30_000):
        data.collect(rng)
        u, v, x, _ = data.sample(64, cfg.discount, rng)
        np.add.at(counts, (u, v), 1)
        xs += np.bincount(x, minlength=n)
    emp = counts / counts.sum()
    np.testing.assert_allclose(0.5 * (emp + emp.T), W, atol=1e-3)
    np.testing.assert_allclose(xs / xs.sum(), rho, atol=1.5e-3)


def test_objective_is_the_mean_of_the_sampled_loss():
    """With a buffer large enough that its own state frequencies are the law rho (see the module)."""
    env = erl.GridWorld.from_ascii(ROOM)
    cfg = room_cfg("nonuniform", num_walkers=64, buffer_batches=50)
    own = DataLaplacian.of(cfg, env)
    # small features: the finite buffer's own term, beta E||F^T (R_buffer - R) F||^2, goes as F^4
    F = np.random.default_rng(2).normal(scale=0.3, size=(env.n_states, 2))
    T = torch.tensor(F)
    rng = np.random.default_rng(3)
    data = RandomWalkData(cfg, env, rng)
    for _ in range(50):
        data.collect(rng)
    losses = []
    for _ in range(2000):
        data.collect(rng)
        u, v, x, y = data.sample(512, cfg.discount, rng)
        losses.append(float(laplacian_loss(T[u], T[v], T[x], T[y], cfg.beta)))
    assert np.mean(losses) == pytest.approx(own.objective(F), rel=3e-3)


def test_uniform_prior_eigenpairs_are_those_of_the_lagged_maze_laplacian():
    env = erl.GridWorld.from_name("tmaze")
    cfg = erl.laprep_preset("tmaze", "smoke", prior="uniform")
    own = DataLaplacian.of(cfg, env)
    lam, vec = laplacian_eigenvectors(env, 4)
    np.testing.assert_allclose(own.values[1:5], lagged_eigenvalues(lam, lag_weights(cfg.horizon, cfg.discount)),
                               rtol=1e-8)
    v = own.vectors[:, 1:3] / np.linalg.norm(own.vectors[:, 1:3], axis=0)
    np.testing.assert_allclose(np.abs(np.sum(v * vec[:, :2], 0)), 1.0, atol=1e-6)
    assert own.values[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("prior", ["uniform", "nonuniform"])
def test_the_minimum_is_reached_by_rotated_eigenvectors_and_by_nothing_lower(prior):
    env = erl.GridWorld.from_ascii(ROOM)
    own = DataLaplacian.of(room_cfg(prior), env)
    for d in (2, 3):
        opt = own.optimum(d)
        assert own.objective(opt) == pytest.approx(own.minimum(d), rel=1e-10)
        Q, _ = np.linalg.qr(np.random.default_rng(d).normal(size=(d, d)))
        assert own.excess(opt @ Q) == pytest.approx(0.0, abs=1e-9)
        assert own.energy(opt @ Q) == pytest.approx(1.0)
        scales = np.sqrt(1 - own.values[1:d] / (2 * own.beta))  # the optimum's feature norms
        assert own.balance(opt @ Q) == pytest.approx(scales.min() / scales.max())
        # mixing in the next eigenvector costs what the module docstring says
        mixed = opt.copy()
        s = np.sqrt(1 - own.values[d - 1] / (2 * own.beta))
        mixed[:, d - 1] = s * (np.cos(0.3) * own.vectors[:, d - 1] + np.sin(0.3) * own.vectors[:, d])
        predicted = np.sin(0.3) ** 2 * s ** 2 * (own.values[d] - own.values[d - 1]) / own.minimum(d)
        assert own.excess(mixed) == pytest.approx(predicted, rel=1e-6)
        assert own.energy(mixed) < 1.0
    # descent from random features finds the minimum, never below it
    L, R = torch.tensor(own.L), torch.tensor(own.rho)
    F = torch.tensor(np.random.default_rng(0).normal(scale=0.3, size=(env.n_states, 3)), requires_grad=True)
    opt = torch.optim.LBFGS([F], max_iter=3000, tolerance_grad=1e-12, tolerance_change=1e-15,
                            line_search_fn="strong_wolfe")

    def closure():
        opt.zero_grad()
        gram = F.T @ (R[:, None] * F)
        loss = (F * (L @ F)).sum() + own.beta * ((gram - torch.eye(3, dtype=F.dtype)) ** 2).sum()
        loss.backward()
        return loss

    for _ in range(5):
        opt.step(closure)
    found = own.objective(F.detach().numpy())
    assert found >= own.minimum(3) - 1e-12
    assert found == pytest.approx(own.minimum(3), rel=1e-5)


def test_a_collapsed_direction_shows_in_the_balance_and_not_in_the_energy():
    env = erl.GridWorld.from_ascii(ROOM)
    own = DataLaplacian.of(room_cfg("nonuniform"), env)
    opt = own.optimum(3)
    collapsed = np.stack([opt[:, 0], opt[:, 1], opt[:, 1]], 1)
    assert own.energy(collapsed) == pytest.approx(1.0)
    assert own.balance(collapsed) == pytest.approx(0.0, abs=1e-9)
    assert own.excess(collapsed) > 0.1


def sampled_loss(cfg, env, F, batches=3000, seed=3):
    """Mean of Lap-rep's minibatch loss on F over the collector's batches, after it has mixed."""
    T = torch.tensor(F)
    rng = np.random.default_rng(seed)
    data = RandomWalkData(cfg, env, rng)
    for _ in range(50):
        data.collect(rng)
    losses = []
    for _ in range(batches):
        data.collect(rng)
        u, v, x, y = data.sample(512, cfg.discount, rng)
        losses.append(float(laplacian_loss(T[u], T[v], T[x], T[y], cfg.beta)))
    return np.mean(losses)


@pytest.mark.parametrize("prior", ["uniform", "nonuniform"])
def test_buffer_objective_is_the_mean_loss_of_a_small_buffer_where_the_stationary_one_is_not(prior):
    env = erl.GridWorld.from_ascii(ROOM)
    cfg = room_cfg(prior)  # 4 batches of 8 walks: the buffer's own frequencies are far from rho
    F = np.random.default_rng(2).normal(size=(env.n_states, 2))
    sampled = sampled_loss(cfg, env, F)
    buffered = BufferObjective(cfg, env, num_buffers=20_000).objective(F)
    stationary = DataLaplacian.of(cfg, env).objective(F)
    assert sampled == pytest.approx(buffered, rel=0.01)
    assert abs(sampled - stationary) > 3 * abs(sampled - buffered)


def test_buffer_objective_gradient_and_minimum():
    env = erl.GridWorld.from_ascii(ROOM)
    cfg = room_cfg("nonuniform")
    bo = BufferObjective(cfg, env, num_buffers=500)
    F = np.random.default_rng(4).normal(size=(env.n_states, 3))
    T = torch.tensor(F, requires_grad=True)
    R = torch.tensor(bo.frequencies)
    G = torch.einsum("nd,sn,ne->sde", T, R, T) - torch.eye(3, dtype=T.dtype)
    loss = (T * (torch.tensor(bo.L) @ T)).sum() + cfg.beta * (G ** 2).sum((1, 2)).mean()
    loss.backward()
    value, grad = bo.value_and_grad(F)
    assert value == pytest.approx(float(loss.detach()), rel=1e-12)
    np.testing.assert_allclose(grad, T.grad.numpy(), rtol=1e-9, atol=1e-12)
    for d in (2, 3):
        low, best = bo.minimise(d)
        assert low == pytest.approx(bo.objective(best))
        assert bo.excess(best) == pytest.approx(0.0, abs=1e-12)
        # below the stationary optimum, which the buffer's fluctuations penalise
        assert low < bo.objective(bo.stationary.optimum(d))
        # a search over every state finds nothing lower than the subspace search
        X = torch.tensor(best + 0.05 * np.random.default_rng(d).normal(size=best.shape), requires_grad=True)
        opt = torch.optim.LBFGS([X], max_iter=3000, tolerance_grad=1e-12, tolerance_change=1e-15,
                                line_search_fn="strong_wolfe")

        def closure():
            v, g = bo.value_and_grad(X.detach().numpy())
            X.grad = torch.from_numpy(g)
            return torch.tensor(v)

        opt.step(closure)
        assert bo.objective(X.detach().numpy()) >= low * (1 - 1e-4)
        rng = np.random.default_rng(5)
        for _ in range(5):
            assert bo.excess(best + 0.01 * rng.normal(size=best.shape)) > 0


def test_span_excess_ignores_the_features_scales_and_sees_their_directions():
    env = erl.GridWorld.from_ascii(ROOM)
    bo = BufferObjective(room_cfg("nonuniform"), env, num_buffers=500)
    _, best = bo.minimise(2)
    assert bo.span_excess(best @ np.array([[2.0, 0.3], [-0.5, 0.7]])) == pytest.approx(0.0, abs=1e-6)
    assert bo.excess(best @ np.array([[2.0, 0.3], [-0.5, 0.7]])) > 1.0
    turned = best.copy()
    turned[:, 1] = np.linalg.norm(best[:, 1]) * bo.stationary.vectors[:, 4] / np.linalg.norm(bo.stationary.vectors[:, 4])
    assert bo.span_excess(turned) > 0.05


def test_the_stopping_rule_fires_where_a_decaying_curve_stops_falling_by_tol_over_the_window():
    from erl_lite.data_laplacian import converged_at

    # e(u) = a + b exp(-u / tau) falls by less than tol over the next w updates exactly from
    # u* = tau ln(b ((1 - tol) - exp(-w / tau)) / (tol a)) on
    a, b, tau, w, tol = 0.05, 1.0, 3000.0, 4000, 0.05
    updates = np.arange(500, 60001, 500)
    excess = a + b * np.exp(-updates / tau)
    u_star = tau * np.log(b * ((1 - tol) - np.exp(-w / tau)) / (tol * a))
    assert converged_at(updates, excess, w, tol) == updates[updates >= u_star][0]
    # the lowest so far, not the last value: a spike is not a fall
    spiky = excess.copy()
    spiky[10] *= 3
    assert converged_at(updates, spiky, w, tol) == converged_at(updates, excess, w, tol)
    # still falling fast at the end: no full window qualifies
    assert converged_at(updates[:40], excess[:40], w, tol) is None
    # a flat curve has converged at its first snapshot
    assert converged_at(updates, np.full(len(updates), 0.3), w, tol) == 500


def test_a_run_has_settled_from_the_first_update_after_which_its_excess_stays_within_tol():
    from erl_lite.data_laplacian import settled_at

    # e(u) = a + b exp(-u / tau) is <= tol exactly from u* = tau ln(b / (tol - a)) on
    a, b, tau, tol = 0.02, 1.0, 3000.0, 0.05
    updates = np.arange(500, 40001, 500)
    excess = a + b * np.exp(-updates / tau)
    u_star = tau * np.log(b / (tol - a))
    assert settled_at(updates, excess, tol) == updates[updates >= u_star][0]
    # a later excursion above tol moves it past the excursion; one at the very end undoes it
    bumped = excess.copy()
    bumped[60] = 2 * tol
    assert settled_at(updates, bumped, tol) == updates[61]
    bumped[-1] = 2 * tol
    assert settled_at(updates, bumped, tol) is None
    # a plateau above tol never settles, however flat; a curve within tol throughout settled at once
    assert settled_at(updates, np.full(len(updates), 1.5 * tol), tol) is None
    assert settled_at(updates, np.full(len(updates), 0.5 * tol), tol) == 500

