import numpy as np
import pytest

from erl_lite.config import erl_preset
from erl_lite.envs.gridworld import GridWorld
from erl_lite.erl import collect, sample, snapshot_points, train

HISTORY_KEYS = {"update", "env_steps", "dynamics_rank", "reach", "coverage", "loss_rep",
                "loss_boredom", "entropy_hi", "entropy_low", "wall_s"}
CORRIDOR = GridWorld.from_ascii("#######\n#S....#\n#######")  # states 0..4, s0 = 0


def smoke(**overrides):
    return erl_preset("umaze", "smoke", **{"num_updates": 2, "num_snapshots": 2, "log_every": 1, **overrides})


def test_inverse_cdf_sampling_by_hand():
    cdf = np.array([[0.25, 0.5, 1.0], [0.0, 0.0, 1.0]])
    assert sample(cdf[[0, 0, 0, 1]], np.array([0.1, 0.3, 0.9, 0.5])).tolist() == [0, 1, 2, 2]


def test_collect_follows_the_policies_by_hand():
    n, D = CORRIDOR.n_states, 8
    probs_hi = np.zeros((n, D))
    probs_hi[:, 0] = 1.0  # always the direction k = 0
    probs_low = np.zeros((n, D, 4))
    probs_low[..., 3] = 1.0  # always move right
    batch = collect(CORRIDOR.transitions, np.array([0, 2]), np.array([False, False]), probs_hi,
                    probs_low, skill_length=3, num_skills=2, rng=np.random.default_rng(0))
    assert batch.states.tolist() == [[0, 1, 2, 3, 4, 4, 4], [2, 3, 4, 4, 4, 4, 4]]
    assert batch.dirs.tolist() == [[0, 0], [0, 0]]
    assert batch.actions.tolist() == [[3] * 6, [3] * 6]


def test_batched_collect_matches_a_loop_over_walkers():
    env = GridWorld.from_name("tmaze")
    rng = np.random.default_rng(1)
    probs_hi = rng.dirichlet(np.ones(8), size=env.n_states)
    probs_low = rng.dirichlet(np.ones(4), size=(env.n_states, 8))
    starts, is_rw, c, L = rng.integers(0, env.n_states, 6), np.array([0, 1, 0, 1, 0, 0], bool), 4, 3
    batch = collect(env.transitions, starts, is_rw, probs_hi, probs_low, c, L, np.random.default_rng(7))
    # the same draws, in the collector's order, then one walker at a time
    draws = np.random.default_rng(7)
    u_hi, u_low, mu = draws.random((L, 6)), draws.random((L * c, 6)), draws.integers(0, 4, (L * c, 6))
    for i in range(6):
        s = starts[i]
        for t in range(L * c):
            if t % c == 0:
                delta = int(np.searchsorted(np.cumsum(probs_hi[s]), u_hi[t // c, i]))
                assert batch.dirs[i, t // c] == delta
            a = mu[t, i] if is_rw[i] else int(np.searchsorted(np.cumsum(probs_low[s, delta]), u_low[t, i]))
            s = env.transitions[s, a]
            assert batch.states[i, t + 1] == s


def test_random_walkers_do_not_depend_on_the_policies():
    # train() skips the policy tables when every walker runs mu: this is why that is exact
    env = GridWorld.from_name("umaze")
    rng = np.random.default_rng(2)
    tables = [(rng.dirichlet(np.ones(8), size=env.n_states), rng.dirichlet(np.ones(4), size=(env.n_states, 8)))
              for _ in range(2)]
    starts, all_rw = rng.integers(0, env.n_states, 5), np.ones(5, bool)
    a, b = (collect(env.transitions, starts, all_rw, hi, low, 5, 3, np.random.default_rng(0)) for hi, low in tables)
    assert np.array_equal(a.states, b.states) and np.array_equal(a.actions, b.actions)


def test_only_random_walks_never_evaluate_the_policies(monkeypatch):
    from erl_lite.agent import HierarchicalAgent

    def fail(self):
        raise AssertionError("policy tables evaluated with p_rw = 1")
    monkeypatch.setattr(HierarchicalAgent, "policy_tables", fail)
    out = train(smoke(p_rw=1.0, boredom_weight=0.0), progress=False)
    assert np.isfinite(out["embedding"]).all()


def test_snapshot_points():
    assert snapshot_points(4000, 10).tolist() == list(range(400, 4001, 400))
    assert snapshot_points(2, 2).tolist() == [1, 2]
    assert snapshot_points(3, 10).tolist() == [1, 2, 3]


def test_smoke_train_returns_every_key_with_its_shape():
    cfg = smoke()
    out = train(cfg, progress=False)
    n = GridWorld.from_name("umaze").n_states
    assert set(out) == {"embedding", "snapshot_updates", "snapshots", "history", "metrics", "networks"}
    assert set(out["networks"]) == {"phi", "agent"}
    assert out["embedding"].shape == (n, 2) and out["embedding"].dtype == np.float32
    assert out["snapshot_updates"].tolist() == [1, 2]
    assert out["snapshots"].shape == (2, n, 2) and out["snapshots"].dtype == np.float32
    np.testing.assert_array_equal(out["snapshots"][-1], out["embedding"])
    assert [row["update"] for row in out["history"]] == [1, 2]
    assert all(set(row) == HISTORY_KEYS for row in out["history"])
    assert out["history"][1]["env_steps"] == 2 * cfg.num_walkers * cfg.num_skills * cfg.skill_length
    assert HISTORY_KEYS | {"pairwise_rank", "ms_per_update"} == set(out["metrics"])
    assert out["metrics"]["update"] == 2


def test_uniform_prior_and_a_layout_file_train(tmp_path):
    path = tmp_path / "line.txt"
    path.write_text("#" * 23 + "\n#S" + "." * 20 + "#\n" + "#" * 23 + "\n")
    out = train(erl_preset(str(path), "smoke", num_updates=2, prior="uniform"), progress=False)
    assert out["embedding"].shape == (21, 2)


def test_same_seed_same_embedding():
    a = train(smoke(num_updates=3), progress=False)["embedding"]
    b = train(smoke(num_updates=3), progress=False)["embedding"]
    c = train(smoke(num_updates=3, seed=1), progress=False)["embedding"]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_a_nan_loss_raises():
    with pytest.raises(RuntimeError, match=r"loss is nan at update \d+: training diverged"):
        train(smoke(num_updates=5, lr=float("inf")), progress=False)


def test_a_three_dimensional_representation_trains():
    out = train(smoke(dim=3), progress=False)
    assert out["embedding"].shape == (GridWorld.from_name("umaze").n_states, 3)


def test_a_killed_run_resumes_from_its_checkpoint_to_the_same_result(tmp_path, monkeypatch):
    import erl_lite.erl as erl

    cfg = smoke(num_updates=7, num_snapshots=3, log_every=2)
    full = train(cfg, progress=False)
    ckpt = tmp_path / "run.ckpt"
    real = erl.check_finite

    def killed_at_update_6(value, name, update):  # the process dies after the checkpoint of update 4
        if update == 6:
            raise KeyboardInterrupt
        real(value, name, update)

    monkeypatch.setattr(erl, "check_finite", killed_at_update_6)
    with pytest.raises(KeyboardInterrupt):
        train(cfg, progress=False, checkpoint=ckpt, checkpoint_every=2)
    assert ckpt.is_file()
    monkeypatch.setattr(erl, "check_finite", real)
    resumed = train(cfg, progress=False, checkpoint=ckpt, checkpoint_every=2)
    assert not ckpt.exists()
    np.testing.assert_array_equal(resumed["embedding"], full["embedding"])
    np.testing.assert_array_equal(resumed["snapshots"], full["snapshots"])
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert strip(resumed["history"]) == strip(full["history"])


def test_a_checkpoint_of_another_config_is_refused(tmp_path, monkeypatch):
    import erl_lite.erl as erl

    ckpt = tmp_path / "run.ckpt"
    monkeypatch.setattr(erl, "check_finite", lambda v, n, u: (_ for _ in ()).throw(KeyboardInterrupt) if u == 3 else None)
    with pytest.raises(KeyboardInterrupt):
        train(smoke(num_updates=4), progress=False, checkpoint=ckpt, checkpoint_every=2)
    with pytest.raises(ValueError, match="another config"):
        train(smoke(num_updates=4, seed=5), progress=False, checkpoint=ckpt, checkpoint_every=2)


def _without_clock(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def test_a_shorter_run_is_the_start_of_a_longer_one():
    """What benchmarks/book_length.py rests on: a run of u updates is the first u updates of a longer
    run bit for bit, so the longer run's snapshot at u is the shorter run's result."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "book_length.py"
    spec = importlib.util.spec_from_file_location("book_length", path)
    book_length = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(book_length)

    long = train(smoke(num_updates=12, num_snapshots=4), progress=False)  # snapshots at 3, 6, 9, 12
    short = train(smoke(num_updates=6, num_snapshots=2), progress=False)  # snapshots at 3, 6
    cut = book_length.truncate(long, 6, GridWorld.from_name("umaze"))
    np.testing.assert_array_equal(cut["embedding"], short["embedding"])
    np.testing.assert_array_equal(cut["snapshots"], short["snapshots"])
    assert _without_clock(cut["history"]) == _without_clock(short["history"])
    for key in ("dynamics_rank", "pairwise_rank", "reach", "coverage", "loss_rep"):
        assert cut["metrics"][key] == short["metrics"][key], key
    with pytest.raises(ValueError, match="not a snapshot point"):
        book_length.truncate(long, 5, GridWorld.from_name("umaze"))
