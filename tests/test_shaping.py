"""Reward shaping on the gridworlds (evaluate/shaping.py, Figure 7): the batched agents against the
one-agent code of evaluate/task.py and control.py, hand-computed curves, caching and the figure."""
import json

import numpy as np
import pytest
import torch

from erl_lite import figures
from erl_lite.envs.gridworld import GridWorld
from erl_lite.evaluate import protocol, shaping
from erl_lite.evaluate.control import DeepAgent
from erl_lite.evaluate.task import a2c_loss, goal_state, run_episodes
from erl_lite.metrics import random_walk_matrix
from erl_lite.runs import RunStore

CORRIDOR = "#" * 18 + "\n#S" + "." * 14 + "G#\n" + "#" * 18  # states 0..15, goal 15, 15 steps from s0


@pytest.fixture
def corridor(tmp_path):
    path = tmp_path / "corridor.txt"
    path.write_text(CORRIDOR)
    return str(path)


def test_batched_runner_matches_the_one_agent_runner():
    env = GridWorld.from_name("tmaze")
    goal = goal_state(env)
    rng = np.random.default_rng(0)
    A, B, T = 3, 40, 60
    probs = rng.dirichlet(np.ones(4), size=(A, env.n_states))
    probs[..., 0] *= 3  # drift up, towards the goal's bar, so that some episodes end early
    probs /= probs.sum(-1, keepdims=True)
    starts = rng.integers(0, env.n_states, size=(A, B))
    starts[starts == goal] = env.start
    uniforms = rng.random((T, A, B))
    terminal = np.arange(env.n_states) == goal
    out = shaping.run_episodes_batched(env.transitions, terminal, probs, starts, uniforms)
    ended = 0
    for a in range(A):
        ref = run_episodes(env.transitions, goal, probs[a], starts[a], uniforms[:, a].T)
        np.testing.assert_array_equal(out["states"][:, a].T, ref["states"])
        np.testing.assert_array_equal(out["alive"][:, a].T, ref["alive"])
        np.testing.assert_array_equal(np.where(ref["alive"], out["actions"][:, a].T, 0), ref["actions"])
        np.testing.assert_array_equal(out["success"][a], ref["rewards"].sum(1) > 0)
        ended += int(ref["rewards"].sum())
    assert ended > 3  # the comparison covered episodes that reached the goal


def test_loss_from_sums_equals_the_per_step_loss_with_its_gradients():
    env = GridWorld.from_name("umaze")
    rng = np.random.default_rng(1)
    A, B, T = 2, 8, 30
    logits = torch.tensor(rng.normal(size=(A, env.n_states, 4)), dtype=torch.float32, requires_grad=True)
    values = torch.tensor(rng.normal(size=(A, env.n_states)), dtype=torch.float32, requires_grad=True)
    probs = torch.softmax(logits, -1).detach().numpy().astype(np.float64)
    terminal = np.zeros(env.n_states, bool)
    terminal[env.transitions[env.start, 3]] = True  # one step right of s0 ends the episode
    batch = shaping.run_episodes_batched(env.transitions, terminal, probs, np.full((A, B), env.start),
                                         rng.random((T, A, B)))
    rewards = np.where(batch["alive"], rng.normal(size=(T, A, B)), 0.0)
    stats = shaping.episode_statistics(batch["states"], batch["actions"], batch["alive"], rewards, 0.9,
                                       env.n_states)
    losses, info = shaping.a2c_losses(logits, values, stats, entropy_coef=0.05, value_coef=0.5)
    losses.sum().backward()
    assert batch["alive"].sum(0).min() < T < batch["alive"].sum(0).max() + 1  # some episodes ended early
    for a in range(A):
        la = logits.detach().clone().requires_grad_(True)
        va = values.detach().clone().requires_grad_(True)
        one = dict(states=batch["states"][:, a].T, actions=batch["actions"][:, a].T,
                   alive=batch["alive"][:, a].T, rewards=rewards[:, a].T)
        ref, ref_info = a2c_loss(la[a], va[a], one, 0.9, 0.05, 0.5)
        ref.backward()
        assert losses[a].item() == pytest.approx(ref.item(), rel=1e-5)
        for k in ("policy_loss", "value_loss", "entropy"):
            assert info[k][a] == pytest.approx(ref_info[k], rel=1e-5, abs=1e-7)
        torch.testing.assert_close(logits.grad[a], la.grad[a], rtol=1e-4, atol=1e-6)
        torch.testing.assert_close(values.grad[a], va.grad[a], rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("agent_input", ["position", "onehot"])
def test_stacked_agents_equal_their_deep_agents(agent_input):
    env = GridWorld.from_name("tmaze")
    features = shaping.agent_features(env, agent_input)
    stacked = shaping.StackedDeepAgents.from_seeds(features, [3, 0, 3])
    logits, values = stacked.tables()
    for a, seed in enumerate([3, 0, 3]):
        ref_logits, ref_values = DeepAgent(features, 64, torch.Generator().manual_seed(seed)).tables()
        torch.testing.assert_close(logits[a], ref_logits, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(values[a], ref_values, rtol=1e-5, atol=1e-6)
    if agent_input == "position":
        assert features.min() == -1.0 and features.max() == 1.0 and features.shape == (env.n_states, 2)


def test_an_agent_does_not_depend_on_its_batch_mates(corridor):
    cfg = shaping.ShapingConfig(env=corridor, variants=("oracle", "l2", "sparse"), seeds=(0, 1),
                                num_batches=30, episode_length=30, num_episodes=8)
    alone = shaping.ShapingConfig(env=corridor, variants=("l2",), seeds=(1,), num_batches=30,
                                  episode_length=30, num_episodes=8)
    together, single = shaping.train_shaping(cfg, {}), shaping.train_shaping(alone, {})
    a = shaping.agent_rows(together, "l2")[1]
    for key in shaping.CURVE_KEYS:
        np.testing.assert_allclose(together[key][a], single[key][0], rtol=1e-6, atol=1e-9)
    # the seed draws the same episodes' random numbers for every variant: at the first batch the
    # three agents of seed 1 have the same weights, the same policy, hence the same episodes
    first = [together["length"][i][0] for i in (1, 3, 5)]
    assert first[0] == first[1] == first[2]


def test_shaped_agent_learns_a_corridor_the_sparse_one_cannot(corridor):
    env = GridWorld.load(corridor)
    P = random_walk_matrix(env)
    P[15], P[15, 15] = 0.0, 1.0
    assert np.linalg.matrix_power(P, 32)[env.start, 15] < 3e-4  # a random walk of 32 steps seldom gets there
    cfg = shaping.ShapingConfig(env=corridor, variants=("oracle", "sparse"), seeds=(0,), num_batches=120,
                                episode_length=32, num_episodes=16)
    out = shaping.train_shaping(cfg, {})
    oracle, sparse = (shaping.agent_rows(out, v)[0] for v in ("oracle", "sparse"))
    assert out["success"][oracle][:3].mean() < 0.1 and out["success"][oracle][-10:].mean() > 0.9
    late = out["goal_return"][oracle][-10:]
    assert 0.5 < late.mean() and late.max() <= 0.98 ** 14 + 1e-12  # 15 steps at best: gamma^14
    assert out["success"][sparse].mean() < 0.01
    assert out["steps"][sparse][-1] == 120 * 16 * 32  # every episode ran its 32 steps
    assert out["steps"][oracle][-1] < 0.75 * out["steps"][sparse][-1]  # shorter episodes, fewer steps
    np.testing.assert_array_equal(np.diff(out["steps"][oracle]), out["length"][oracle][1:] * 16)
    assert out["visits"][oracle][15] > 0 and out["policy"].shape == (2, 16, 4)


def test_reward_tables_are_the_wrappers():
    env = GridWorld.from_name("umaze")
    goal = goal_state(env)
    cfg = shaping.ShapingConfig(env="umaze")
    l2 = shaping.reward_env(env, goal, "l2", shaping.source_phi(env, goal, "position", {}, 0), cfg).reward_table()
    dist = np.linalg.norm(env.cells - env.cells[goal], axis=1)
    np.testing.assert_allclose(l2, -cfg.reward_scale * dist / dist.mean())
    mix = shaping.reward_env(env, goal, "oracle", shaping.source_phi(env, goal, "bfs", {}, 0), cfg)
    assert mix.reward_table()[goal] == 0 and mix.reward_table().mean() == pytest.approx(-cfg.reward_scale)


def test_ema_grid_and_final_window_by_hand():
    np.testing.assert_allclose(shaping.ema(np.array([1.0, 0.0, 0.0, np.nan])), [1.0, 0.9, 0.81, np.nan])
    cfg = shaping.ShapingConfig(variants=("sparse",), seeds=(0, 1))
    result = dict(config=cfg, variants=["sparse"], seeds=np.array([0, 1]),
                  steps=np.array([[20.0, 40, 60, 80, 100], [25.0, 50, 100, np.nan, np.nan]]),
                  success=np.array([[0.0, 0.0, 0.5, 1.0, 1.0], [0.0, 1.0, 0.0, np.nan, np.nan]]))
    x, ys = shaping.on_step_grid(result, "sparse", "success", num_points=4, smooth=None)
    np.testing.assert_allclose(x, [25, 50, 75, 100])
    np.testing.assert_allclose(ys, [[0.0, 0.25, 0.875, 1.0], [0.0, 1.0, 0.5, 0.0]])  # 50: halfway 40 -> 60
    windows = shaping.final_values(result, "sparse", fraction=0.4)  # the last 2 of 5 batches, 1 of 3
    assert [w.tolist() for w in windows] == [[1.0, 1.0], [0.0]]
    last = shaping.final_values(result, "sparse", fraction=0.1)
    assert [w.tolist() for w in last] == [[1.0], [0.0]]


def test_verdict_rows_follow_the_numbers():
    cfg = shaping.ShapingConfig(variants=("erl-dense", "sparse"), seeds=(0, 1, 2))
    steps = np.tile([5.0, 10.0], (6, 1))
    success = np.array([[0, 0.9], [0, 1.0], [0, 0.8], [0, 0.0], [0, 0.1], [0, 0.0]])
    results = {"umaze": dict(config=cfg, variants=["erl-dense", "sparse"], seeds=np.array([0, 1, 2] * 2),
                             steps=steps, success=success)}
    (row,) = shaping.verdicts(results)
    assert (row["a"], row["b"], row["verdict"], row["holds"]) == ("erl-dense", "sparse", "above", True)
    assert row["mean_a"] == pytest.approx(0.9) and row["mean_b"] == pytest.approx(0.1 / 3)
    assert "erl-dense 90%" in shaping.describe(results, "umaze") and "sparse 3%" in shaping.describe(results, "umaze")


def test_config_checks_itself():
    with pytest.raises(ValueError, match="unknown variant"):
        shaping.ShapingConfig(variants=("ours",))
    with pytest.raises(ValueError, match="agent_input"):
        shaping.ShapingConfig(agent_input="phi")
    assert shaping.shaping_preset("tmaze", "smoke").seeds == (0, 1)


def test_figure7_at_smoke_reuses_the_evaluation_runs(tmp_path, monkeypatch):
    monkeypatch.setenv("ERL_RUN_DIR", str(tmp_path / "runs"))
    monkeypatch.setenv("ERL_PROCESSES", "1")
    store = RunStore()
    protocol.get_curves("control", envs=("umaze",), budget="smoke", progress=False)  # chapter 8's runs
    before = sorted(p.name for p in store.root.iterdir())
    results = shaping.get_shaping(envs=("umaze",), budget="smoke", progress=False)
    after = sorted(p.name for p in store.root.iterdir())
    assert [p for p in after if p not in before and not p.startswith("shaping-")] == []  # no new representation
    ids = {rid for _, _, rid in results["umaze"]["config"].representation_ids}
    assert len(ids) == 8 and ids <= set(before)  # erl, laprep, laprep-uniform, allo x 2 smoke seeds
    # the PointMaze column at a tiny size (tests/test_shaping_sac.py tests its runs; the chapter runs them all)
    from erl_lite.evaluate import shaping_sac

    preset = shaping_sac.shaping_preset
    tiny = dict(variants=("l2", "sparse"), seeds=(0, 1), search_scales=(1.0,),
                agent=dict(total_steps=100, learning_starts=50, hidden=16, batch_size=32, episode_length=30))
    monkeypatch.setattr(shaping_sac, "shaping_preset",
                        lambda budget=None, maze="pointmaze", **kw: preset(budget, maze, **tiny))
    fig, data = figures.make("fig7", "smoke", out=tmp_path)
    payload = json.loads((tmp_path / "fig7.json").read_text())
    assert (tmp_path / "fig7.png").stat().st_size > 10_000
    umaze = payload["data"]["umaze"]
    assert set(umaze["variants"]) == set(shaping.FIGURE_VARIANTS)
    erl_dense = umaze["variants"]["erl-dense"]
    assert len(erl_dense["success"]) == 2 and len(erl_dense["steps"][0]) == len(erl_dense["success"][0])
    assert len(umaze["verdicts"]) == len(shaping.CLAIMS)
    assert set(payload["data"]) == {"umaze", "tmaze", "fourrooms", "pointmaze", "antmaze"}
    for maze in ("pointmaze", "antmaze"):
        point = payload["data"][maze]
        assert set(point["variants"]) == {"l2", "sparse"} and point["seeds"] == [0, 1]
        assert point["agent"]["maze"] == maze
        l2 = point["variants"]["l2"]
        assert l2["reward_scale"] == 1.0 and len(l2["success"]) == 2 and l2["steps"][0] == [30, 60, 90]
    assert payload["data"]["antmaze"]["agent"]["eps"] == 0.5
    assert len(fig.axes) == 10  # 2 rows x (3 gridworlds + PointMaze + AntMaze)

    def boom(*args, **kwargs):
        raise AssertionError("retrained stored shaping curves")

    monkeypatch.setattr(shaping, "train_shaping", boom)
    again = shaping.get_shaping(envs=("umaze",), budget="smoke", progress=False)
    np.testing.assert_array_equal(again["umaze"]["success"], results["umaze"]["success"])


def test_greedy_ascent_and_reward_rank_by_hand():
    env = GridWorld.from_ascii("#####\n#S#G#\n#.#.#\n#...#\n#####")  # s0 = 0, goal = 1, the wall between
    dist = env.distances(1)  # [6, 0, 5, 1, 4, 3, 2]
    assert shaping.greedy_ascent(env, -dist.astype(float)).tolist() == [0, 2, 4, 5, 6, 3, 1]
    l2 = -np.linalg.norm(env.cells - env.cells[1], axis=1)  # s0 is 2 from g through the wall
    assert shaping.greedy_ascent(env, l2).tolist() == [0]  # every neighbour of s0 is further: stuck
    assert shaping.greedy_ascent(env, l2, start=4).tolist() == [4, 2, 0]  # a tie: up (first), back to s0
    assert shaping.greedy_ascent(env, l2, start=5).tolist() == [5, 6, 3, 1]
    assert shaping.reward_rank(env, -dist.astype(float), 1) == pytest.approx(1.0)
    assert shaping.reward_rank(env, l2, 1) < 1.0
