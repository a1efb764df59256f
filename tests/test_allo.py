import json

import numpy as np
import pytest
import torch

import erl_lite as erl
from erl_lite import allo
from erl_lite.__main__ import main
from erl_lite.allo import lagged_eigenvalues, train
from erl_lite.laprep import lag_weights, sample_pairs
from erl_lite.metrics import eigenspaces, eigenvector_cosines, random_walk_matrix

torch.set_num_threads(1)

TINY = dict(env="tmaze", num_updates=6, num_snapshots=3, log_every=2, horizon=10, num_walkers=4,
            batch_size=64, buffer_batches=2)
CORRIDOR = "##########\n#S.......#\n##########\n"   # 8 states in a row
ROOM = "#####\n#S..#\n#...#\n#...#\n#####\n"           # 3 x 3: lambda_1 = lambda_2 by symmetry


def test_allo_loss_by_hand():
    # d = 2, one pair and two states per batch: every term by hand
    phi_u, phi_v = torch.tensor([[1.0, 2.0]]), torch.tensor([[0.0, 0.0]])
    phi_x, phi_y = torch.tensor([[1.0, 1.0], [1.0, -1.0]]), torch.tensor([[2.0, 0.0], [0.0, 0.0]])
    duals = torch.tensor([[0.5, 0.0], [0.25, -1.0]])
    loss, errors, quadratic = erl.allo_loss(phi_u, phi_v, phi_x, phi_y, duals, barrier=2.0)
    # graph: 0.5 * (1 + 4) = 2.5
    # x: <u0,u0> = 1, <u1,u0> = 0, <u1,u1> = 1 -> errors 0; y: <u0,u0> = 2, <u1,u0> = 0, <u1,u1> = 0
    # -> errors [[1, 0], [0, -1]]; mean [[0.5, 0], [0, -0.5]]; product 0
    torch.testing.assert_close(errors, torch.tensor([[0.5, 0.0], [0.0, -0.5]]))
    torch.testing.assert_close(quadratic, torch.zeros(2, 2))
    torch.testing.assert_close(loss, torch.tensor(2.5 + 0.5 * 0.5 + (-1.0) * (-0.5)))
    assert not errors.requires_grad and not quadratic.requires_grad


def test_stop_gradient_moves_only_the_later_feature():
    # the constraint <u1, [[u0]]> pulls u1 along u0 and never u0 along u1; graph and barrier off
    gen = torch.Generator().manual_seed(0)
    phi_x = torch.randn(16, 2, generator=gen, requires_grad=True)
    phi_y = torch.randn(16, 2, generator=gen, requires_grad=True)
    same = torch.zeros(4, 2)
    duals = torch.tensor([[0.0, 0.0], [3.0, 0.0]])
    loss, _, _ = erl.allo_loss(same, same, phi_x, phi_y, duals, barrier=0.0)
    gx, gy = torch.autograd.grad(loss, (phi_x, phi_y))
    assert gx[:, 0].abs().max() == 0 and gy[:, 0].abs().max() == 0
    # d/d phi_x[b, 1] of 3 * 0.5 * mean_b phi_x[b, 1] phi_x[b, 0] = 1.5 * phi_x[b, 0] / 16
    torch.testing.assert_close(gx[:, 1], 1.5 * phi_x[:, 0].detach() / 16)


def _exact_loss(table, env, duals, barrier):
    """allo_loss in its exact expectation: u uniform, v ~ P(u) (lag 1); x = y = every state once."""
    u = np.repeat(np.arange(env.n_states), 4)
    v = env.transitions.reshape(-1)
    states = np.arange(env.n_states)
    return erl.allo_loss(table[u], table[v], table[states], table[states], duals, barrier)


def test_exact_eigenvectors_with_duals_minus_two_lambda_are_a_fixed_point_and_rotations_are_not():
    env = erl.GridWorld.from_ascii(CORRIDOR)
    n = env.n_states
    lam, vec = np.linalg.eigh(np.eye(n) - random_walk_matrix(env))
    d = 3  # the constant eigenvector and the two smallest non-constant ones
    table = torch.tensor(vec[:, :d] * np.sqrt(n), requires_grad=True)  # orthonormal under uniform states
    duals = torch.diag(torch.tensor(-2.0 * lam[:d]))
    loss, errors, quadratic = _exact_loss(table, env, duals, barrier=0.5)
    (grad,) = torch.autograd.grad(loss, table)
    assert errors.abs().max() < 1e-12 and quadratic.abs().max() < 1e-24
    assert grad.abs().max() < 1e-12
    torch.testing.assert_close(loss, torch.tensor(lam[:d].sum(), dtype=torch.float64))  # sum_i <e_i, L e_i>
    # rotate e_1 and e_2 by 0.3 rad: Lap-rep's loss does not see it, ALLO's gradient does
    c, s = np.cos(0.3), np.sin(0.3)
    rot = np.eye(d)
    rot[1:, 1:] = [[c, -s], [s, c]]
    rotated = torch.tensor(vec[:, :d] * np.sqrt(n) @ rot, requires_grad=True)
    loss_r, errors_r, _ = _exact_loss(rotated, env, duals, barrier=0.5)
    (grad_r,) = torch.autograd.grad(loss_r, rotated)
    assert errors_r.abs().max() < 1e-12          # still orthonormal: only the order is lost
    assert grad_r.abs().max() > 1e-3
    pairs = np.repeat(np.arange(n), 4), env.transitions.reshape(-1)
    lap = [erl.laplacian_loss(t[pairs[0]], t[pairs[1]], t, t.flip(0), 1.0).item()
           for t in (table.detach(), rotated.detach())]
    assert lap[0] == pytest.approx(lap[1], abs=1e-12)


def test_lag_weights_are_the_law_of_sample_pairs_lags():
    horizon, discount = 6, 0.7
    w = lag_weights(horizon, discount)
    assert w.shape == (horizon,) and w.sum() == pytest.approx(1.0)
    # a buffer whose walks count 0, 1, 2, ...: v - u is the lag
    walks = np.tile(np.arange(horizon + 1), (50, 1))
    u, v, _, _ = sample_pairs(walks, 200000, discount, np.random.default_rng(0))
    freq = np.bincount(v - u, minlength=horizon + 1)[1:] / len(u)
    np.testing.assert_allclose(freq, w, atol=0.004)
    np.testing.assert_array_equal(lag_weights(4, 0.0), [1, 0, 0, 0])
    with pytest.raises(ValueError, match="horizon must be >= 1"):
        lag_weights(0, 0.9)


def test_lagged_eigenvalues_are_those_of_the_lagged_laplacian():
    env = erl.GridWorld.from_ascii(ROOM)
    P = random_walk_matrix(env)
    w = lag_weights(5, 0.9)
    Pw = sum(wk * np.linalg.matrix_power(P, k) for k, wk in enumerate(w, start=1))
    lam = np.linalg.eigvalsh(np.eye(env.n_states) - P)
    np.testing.assert_allclose(np.linalg.eigvalsh(np.eye(env.n_states) - Pw), lagged_eigenvalues(lam, w),
                               atol=1e-12)


def test_rayleigh_quotients_of_the_lagged_laplacian_by_matrix_products():
    env = erl.GridWorld.from_ascii(ROOM)
    cfg = erl.AlloConfig(env=ROOM, dim=3, horizon=5, discount=0.9)
    objective = allo.AlloObjective(cfg, env)
    P = random_walk_matrix(env)
    Lw = np.eye(env.n_states) - sum(wk * np.linalg.matrix_power(P, k)
                                    for k, wk in enumerate(lag_weights(5, 0.9), start=1))
    f = np.random.default_rng(0).normal(size=(env.n_states, 3)) + 0.5  # a constant part too
    np.testing.assert_allclose(objective.rayleigh_quotients(f), np.einsum("si,st,ti->i", f, Lw, f) / (f ** 2).sum(0),
                               rtol=1e-10)
    # the exact eigenvectors carry their own eigenvalues: rayleigh_error 0 whatever their scale
    vectors = objective.vectors[:, :3] * np.array([2.0, -1.0, 0.5])
    np.testing.assert_allclose(objective.rayleigh_quotients(vectors), objective.exact[1:], rtol=1e-10)
    table = np.concatenate([np.ones((env.n_states, 1)), vectors], axis=1)
    assert objective.evaluate(table)["rayleigh_error"] == pytest.approx(0.0, abs=1e-9)


def test_eigenspaces_group_close_eigenvalues():
    values = np.array([0.1, 0.1005, 0.2, 0.5])
    assert [g.tolist() for g in eigenspaces(values, 1e-2)] == [[0, 1], [2], [3]]
    assert [g.tolist() for g in eigenspaces(values, 0.0)] == [[0], [1], [2], [3]]
    with pytest.raises(ValueError, match="ascending"):
        eigenspaces(values[::-1])


def test_eigenvector_cosines_sign_scale_order_and_degeneracy():
    env = erl.GridWorld.from_ascii(CORRIDOR)
    values, vectors = erl.laplacian_eigenvectors(env, env.n_states - 1)
    e = vectors[:, :3]
    np.testing.assert_allclose(eigenvector_cosines(e * [-2.0, 5.0, 0.1], values, vectors), 1.0)
    swapped = eigenvector_cosines(e[:, [1, 0, 2]], values, vectors)
    np.testing.assert_allclose(swapped, [0.0, 0.0, 1.0], atol=1e-12)       # right span, wrong order
    mixed = eigenvector_cosines(np.stack([e[:, 0] + e[:, 1], e[:, 1]], 1), values, vectors)
    np.testing.assert_allclose(mixed, [1 / np.sqrt(2), 1.0])
    # the 3 x 3 room: lambda_1 = lambda_2, any rotation inside their eigenspace is exact
    room = erl.GridWorld.from_ascii(ROOM)
    values, vectors = erl.laplacian_eigenvectors(room, room.n_states - 1)
    assert values[1] - values[0] < 1e-12
    c, s = np.cos(0.6), np.sin(0.6)
    rotated = vectors[:, :2] @ np.array([[c, -s], [s, c]])
    np.testing.assert_allclose(eigenvector_cosines(rotated, values, vectors), 1.0)
    np.testing.assert_allclose(eigenvector_cosines(rotated, values, vectors, rtol=0.0), [c, c])
    with pytest.raises(ValueError, match="same n"):
        eigenvector_cosines(rotated[:-1], values, vectors)


def test_allo_recovers_the_exact_eigenvectors_of_a_corridor(tmp_path):
    path = tmp_path / "corridor.txt"
    path.write_text(CORRIDOR)
    cfg = erl.allo_preset(str(path), "smoke", prior="uniform", dim=3, num_updates=300, log_every=100)
    out = train(cfg, progress=False)
    assert min(out["metrics"]["cosines"]) >= 0.95
    assert out["metrics"]["cosine_constant"] >= 0.95
    # and a Lap-rep-sized budget of the same run is far from it: the test can fail
    short = train(erl.replace(cfg, num_updates=20, log_every=10), progress=False)
    assert min(short["metrics"]["cosines"]) < 0.9


def test_smoke_train_returns_every_key_with_right_shapes():
    env = erl.GridWorld.from_name("tmaze")
    for prior, dim in (("uniform", 2), ("nonuniform", 3)):
        out = train(erl.AlloConfig(prior=prior, dim=dim, **TINY), progress=False)
        assert set(out) == {"embedding", "snapshot_updates", "snapshots", "history", "metrics"}
        assert out["embedding"].shape == (env.n_states, dim) and out["embedding"].dtype == np.float32
        assert out["snapshots"].shape == (3, env.n_states, dim)
        np.testing.assert_array_equal(out["snapshots"][-1], out["embedding"])
        assert [row["update"] for row in out["history"]] == [2, 4, 6]
        assert {"cosine", "cosines", "eigenvalue_error", "rayleigh_error", "barrier",
                "alignment"} <= set(out["history"][0])
        m = out["metrics"]
        assert len(m["cosines"]) == len(m["cosines_strict"]) == dim
        assert len(m["eigenvalues"]) == len(m["exact_eigenvalues"]) == dim + 1 == len(m["rayleigh_eigenvalues"]) + 1
        assert m["exact_eigenvalues"][0] == pytest.approx(0.0, abs=1e-12)
        assert m["cosine"] == pytest.approx(np.mean(m["cosines"]))
        json.dumps(m)  # the run store writes it as JSON


def test_duals_ascend_on_the_constraint_errors_and_barrier_grows():
    env = erl.GridWorld.from_name("tmaze")
    cfg = erl.AlloConfig(dim=1, dual_lr=0.1, barrier_rate=1.0, **TINY)
    objective = allo.AlloObjective(cfg, env)
    phi = torch.ones(8, 2)  # <u0, u0> = 1, <u1, u0> = 1, <u1, u1> = 1: errors [[0, 0], [1, 0]]
    objective.loss(phi, phi, phi, phi)
    objective.step(1.0)
    torch.testing.assert_close(objective.duals, torch.tensor([[0.0, 0.0], [0.1, 0.0]]))
    assert objective.barrier == pytest.approx(cfg.barrier + 1.0 * 1.0 / 4)  # mean of [[0, 0], [1, 0]]
    # annealed over the last half of 6 updates: 1, 1, 1, then 3/3, 2/3, 1/3; each step scaled by it
    assert [objective.step_scale(u) for u in range(1, 7)] == pytest.approx([1, 1, 1, 1, 2 / 3, 1 / 3])
    objective.loss(phi, phi, phi, phi)
    objective.step(0.5)
    torch.testing.assert_close(objective.duals, torch.tensor([[0.0, 0.0], [0.15, 0.0]]))


def test_same_seed_same_embedding_other_seed_other_embedding():
    a = train(erl.AlloConfig(**TINY), progress=False)["embedding"]
    b = train(erl.AlloConfig(**TINY), progress=False)["embedding"]
    c = train(erl.AlloConfig(seed=1, **TINY), progress=False)["embedding"]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_nan_loss_raises(monkeypatch):
    nan = torch.tensor(float("nan"), requires_grad=True)
    monkeypatch.setattr(allo, "allo_loss", lambda *args: (nan, torch.zeros(11, 11), torch.zeros(11, 11)))
    with pytest.raises(RuntimeError, match="ALLO loss is nan at update 1"):
        train(erl.AlloConfig(**TINY), progress=False)


def test_bad_input_is_a_one_line_error(tmp_path, capsys):
    with pytest.raises(ValueError, match="dim must be an integer >= 1"):
        erl.AlloConfig(dim=0)
    with pytest.raises(ValueError, match="barrier must be >= 0"):
        erl.AlloConfig(barrier=-1.0)
    with pytest.raises(ValueError, match=r"duals must be \[d, d\] = \[2, 2\]"):
        erl.allo_loss(torch.zeros(3, 2), torch.zeros(3, 2), torch.zeros(3, 2), torch.zeros(3, 2),
                      torch.zeros(3, 3), 1.0)
    path = tmp_path / "room.txt"
    path.write_text(ROOM)
    with pytest.raises(ValueError, match="dim=9 needs more than the 9 states"):
        train(erl.allo_preset(str(path), "smoke", dim=9), progress=False)
    assert main(["train", "--method", "allo", "--env", "tmaze", "--budget", "smoke",
                 "--set", "dual_lr=-1", "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "error: dual_lr must be >= 0, got -1.0" and not (tmp_path / "bad").exists()


def test_cli_writes_the_five_files_and_provenance(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--method", "allo", "--env", "tmaze", "--budget", "smoke", "--prior", "uniform",
                 "--set", "dim=3", "--quiet", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([*erl.runs.RESULT_FILES, "provenance.json"])
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["method"] == "allo" and cfg["config"]["type"] == "AlloConfig" and cfg["config"]["dim"] == 3
    assert np.load(out / "embedding.npy").shape == (erl.GridWorld.from_name("tmaze").n_states, 3)
    assert len(json.loads((out / "metrics.json").read_text())["cosines"]) == 3


def test_deviations_name_allo_departures():
    devs = {d["field"]: d for d in erl.deviations(erl.allo_preset("umaze", "paper"))}
    assert set(devs) == {"barrier", "anneal", "hidden"}
    assert devs["barrier"]["paper"] == 2.0 and devs["anneal"]["paper"] == 0.0 and devs["hidden"]["paper"] == 256
    book = {d["field"]: d for d in erl.deviations(erl.allo_preset("umaze", "book", dim=2))}
    assert set(book) == {"barrier", "anneal", "hidden", "num_updates", "dim"}
    assert book["num_updates"]["paper"] == 80000 and "ALLO paper" in book["num_updates"]["why"]


def test_the_run_store_trains_and_loads_an_allo_run(tmp_path):
    store = erl.RunStore(tmp_path)
    spec = erl.spec("allo", "tmaze", prior="uniform", budget="smoke", dim=2)
    first = erl.get_runs([spec], store=store, progress=False)[0]
    again = erl.get_runs([spec], store=store, progress=False)[0]
    assert first["config"]["method"] == "allo" and first["embedding"].shape[1] == 2
    np.testing.assert_array_equal(first["embedding"], again["embedding"])
    assert len(list(tmp_path.glob("allo-*"))) == 1
