"""Tests of the evaluation protocol (Figures 4 and 5) against values computed by hand or exactly."""
import dataclasses
import json

import numpy as np
import pytest
import torch

from erl_lite.agent import mc_returns
from erl_lite.envs.gridworld import RIGHT, GridWorld
from erl_lite.evaluate import protocol
from erl_lite.evaluate.control import DeepAgent
from erl_lite.evaluate.lfa import LinearCriticAgent, value_fit_r2
from erl_lite.evaluate.task import (GOALS, EvalConfig, a2c_loss, episode_returns, eval_preset, goal_state,
                                    optimal_return, run_episodes, start_states, train_agent, train_agents)
from erl_lite.metrics import value_iteration
from erl_lite.runs import RunStore

CORRIDOR = "########\n#S....G#\n########"  # states 0..5, goal 5


def test_goals_are_the_far_ends():
    for name, cell in GOALS.items():
        env = GridWorld.from_name(name)
        goal = goal_state(env)
        assert tuple(env.cells[goal]) == cell
        assert env.distances(env.start)[goal] == env.distances(env.start).max()


def test_goal_from_map_argument_and_errors():
    env = GridWorld.from_ascii(CORRIDOR)
    assert goal_state(env) == 5  # the 'G'
    assert goal_state(env, (1, 3)) == 2  # an explicit cell wins
    with pytest.raises(ValueError, match="not a free cell"):
        goal_state(env, (0, 0))
    assert goal_state(GridWorld.from_ascii("#####\n#S..#\n#####")) == 2  # no G: the furthest state


def test_uniform_starts_never_the_goal():
    env = GridWorld.from_ascii(CORRIDOR)
    s = start_states(env, 2, "uniform", 5000, np.random.default_rng(0))
    assert 2 not in s and set(s.tolist()) == {0, 1, 3, 4, 5}
    assert (start_states(env, 5, "s0", 3, np.random.default_rng(0)) == env.start).all()


def test_returns_by_hand():
    rewards = torch.tensor([[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
    expected = torch.tensor([[0.25, 0.5, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
    torch.testing.assert_close(mc_returns(rewards, 0.5), expected)
    np.testing.assert_allclose(episode_returns(rewards.numpy(), 0.5), [0.25, 1.0])
    np.testing.assert_allclose(episode_returns(np.array([[0.0, 0.0, 0.0, 1.0]]), 0.98), [0.98 ** 3])


def test_episodes_end_at_the_goal():
    env = GridWorld.from_ascii(CORRIDOR)
    probs = np.zeros((env.n_states, 4))
    probs[:, RIGHT] = 1.0  # always right
    out = run_episodes(env.transitions, 5, probs, np.array([0, 3]), np.full((2, 8), 0.5))
    assert out["states"].tolist() == [[0, 1, 2, 3, 4, 5, 5, 5, 5], [3, 4, 5, 5, 5, 5, 5, 5, 5]]
    assert out["alive"].sum(1).tolist() == [5, 2]
    assert out["rewards"].tolist() == [[0, 0, 0, 0, 1, 0, 0, 0], [0, 1, 0, 0, 0, 0, 0, 0]]
    assert (out["actions"][~out["alive"]] == 0).all()


def _one_episode(transitions, goal, probs, start, u):
    """Reference: one episode, one step at a time, same inverse-CDF draw as the batched runner."""
    s, states, actions, rewards = start, [start], [], []
    for t in range(len(u)):
        if s == goal:
            break
        a, acc = 3, 0.0
        for k in range(3):
            acc += probs[s, k]
            if u[t] < acc:
                a = k
                break
        s = int(transitions[s, a])
        states.append(s)
        actions.append(a)
        rewards.append(1.0 if s == goal else 0.0)
    return states, actions, rewards


def test_batched_runner_matches_per_episode_loop():
    env = GridWorld.from_name("tmaze")
    rng = np.random.default_rng(3)
    goal = goal_state(env)
    probs = rng.dirichlet(np.ones(4), size=env.n_states)
    probs[:, 3] *= 4
    probs /= probs.sum(1, keepdims=True)  # drift right, towards the goal, so some episodes end early
    starts = start_states(env, goal, "uniform", 80, rng)
    uniforms = rng.random((80, 100))
    out = run_episodes(env.transitions, goal, probs, starts, uniforms)
    ended = 0
    for b in range(80):
        states, actions, rewards = _one_episode(env.transitions, goal, probs, starts[b], uniforms[b])
        n = len(actions)
        ended += n < 100
        assert out["alive"][b].sum() == n
        assert out["states"][b, :n + 1].tolist() == states
        assert out["actions"][b, :n].tolist() == actions
        assert out["rewards"][b, :n].tolist() == rewards and out["rewards"][b, n:].sum() == 0
    assert ended > 5  # the comparison covered episodes that reached the goal


def test_agents_stepping_together_take_the_steps_they_take_alone():
    env = GridWorld.from_name("tmaze")
    rng = np.random.default_rng(5)
    goal = goal_state(env)
    probs = rng.dirichlet(np.ones(4), size=(3, env.n_states))
    probs[..., 3] *= 4
    probs /= probs.sum(-1, keepdims=True)
    starts = np.stack([start_states(env, goal, "uniform", 40, rng) for _ in range(3)])
    uniforms = rng.random((3, 40, 100))
    together = run_episodes(env.transitions, goal, probs, starts, uniforms)
    for a in range(3):
        alone = run_episodes(env.transitions, goal, probs[a], starts[a], uniforms[a])
        for k, v in alone.items():
            np.testing.assert_array_equal(together[k][a], v)
    assert together["alive"].sum(-1).min() < 100  # some episodes ended early, the rest ran on


def _agents(kind, env, seeds, dims, batches=40):
    cfgs = [eval_preset(kind, env.name, "book", representation=f"r{s}", seed=s, num_batches=batches) for s in seeds]
    feats = [protocol.normalize(np.random.default_rng(10 + s).normal(size=(env.n_states, d)))
             for s, d in zip(seeds, dims)]
    return [protocol.make_agent(c, f) for c, f in zip(cfgs, feats)], cfgs


@pytest.mark.parametrize("kind", ["lfa", "control"])
def test_an_agent_trained_with_others_is_the_agent_trained_alone(kind):
    env = GridWorld.from_name("umaze")
    seeds = (2, 0, 1)
    agents, cfgs = _agents(kind, env, seeds, (2, 2, 2))
    together = train_agents(agents, env, cfgs)
    for i in (1, 0):  # each seed alone, in another order than in the batch
        alone_agent, alone_cfg = _agents(kind, env, seeds[i:i + 1], (2,))
        alone = train_agent(alone_agent[0], env, alone_cfg[0])
        for k in ("return", "success", "steps", "value_loss", "entropy", "values"):
            np.testing.assert_array_equal(together[i][k], alone[k])
        for p, q in zip(agents[i].parameters(), alone_agent[0].parameters()):  # trained in place, the same
            assert torch.equal(p, q)
    assert not np.array_equal(together[0]["return"], together[1]["return"])  # the seeds did differ
    assert together[0]["return"][-5:].mean() > together[0]["return"][:5].mean()  # and the agents learned


def test_agents_trained_together_must_share_their_config():
    env = GridWorld.from_name("tmaze")
    agents, cfgs = _agents("lfa", env, (0, 1), (2, 2), batches=3)
    with pytest.raises(ValueError, match="share their config"):
        train_agents(agents, env, [cfgs[0], dataclasses.replace(cfgs[1], lr=1e-2)])


def test_missing_curves_go_in_groups_of_one_config_and_one_d():
    env = GridWorld.from_name("tmaze")
    base = eval_preset("lfa", "tmaze", "smoke")
    items = [(dataclasses.replace(base, seed=s, representation=f"r{s}"), np.zeros((env.n_states, 2 + (s >= 5))))
             for s in range(8)]
    items.append((dataclasses.replace(base, seed=9, representation="r9", lr=1e-2), np.zeros((env.n_states, 2))))
    for processes in (1, 2, 4):
        groups = protocol.batches_of(items, processes)
        seen = sorted(c.seed for cfgs, _ in groups for c in cfgs)
        assert seen == list(range(8)) + [9]  # each curve once
        for cfgs, embs in groups:
            assert len({(dataclasses.replace(c, seed=0, representation=""), e.shape[1])
                        for c, e in zip(cfgs, embs)}) == 1
        sizes = {}
        for cfgs, embs in groups:
            sizes.setdefault((cfgs[0].lr, embs[0].shape[1]), []).append(len(cfgs))
        assert sizes[base.lr, 2] == {1: [5], 2: [3, 2], 4: [2, 1, 1, 1]}[processes]  # split across processes
        assert sizes[base.lr, 3] == {1: [3], 2: [2, 1], 4: [1, 1, 1]}[processes]
        assert sizes[1e-2, 2] == [1]


def test_a2c_loss_by_hand():
    logits = torch.zeros(3, 4, requires_grad=True)  # uniform policy: log pi = -log 4, H = log 4
    values = torch.tensor([0.5, 0.0, 0.0], requires_grad=True)
    batch = dict(states=np.array([[0, 1, 2]]), actions=np.array([[3, 0]]),
                 rewards=np.array([[0.0, 1.0]]), alive=np.array([[True, True]]))
    loss, info = a2c_loss(logits, values, batch, gamma=0.5, entropy_coef=0.1, value_coef=0.5)
    # returns G = [0.5, 1.0]; V(s) = [0.5, 0.0]; advantages [0, 1]
    log4 = np.log(4.0)
    policy = -(-log4 * 0.0 + -log4 * 1.0) / 2
    value = (0.0 ** 2 + 1.0 ** 2) / 2
    assert info["policy_loss"] == pytest.approx(policy)
    assert info["value_loss"] == pytest.approx(value)
    assert info["entropy"] == pytest.approx(log4)
    assert loss.item() == pytest.approx(policy + 0.5 * value - 0.1 * log4)


class _FixedActor(torch.nn.Module):
    """An actor with fixed logits (no parameters): the critic is then trained alone."""

    def __init__(self, logits):
        super().__init__()
        self.register_buffer("logits", torch.as_tensor(logits, dtype=torch.float32))

    def table(self):
        return self.logits


@pytest.mark.parametrize("features", ["onehot", "vstar"])
def test_linear_critic_fits_vstar_on_a_corridor(features):
    env = GridWorld.from_ascii(CORRIDOR)
    vstar = value_iteration(env, 5, 0.98)
    phi = np.eye(env.n_states) if features == "onehot" else vstar[:, None]
    agent = LinearCriticAgent(phi, generator=torch.Generator().manual_seed(0))
    optimal = np.full((env.n_states, 4), -30.0)
    optimal[:, RIGHT] = 30.0  # the optimal policy, deterministic: MC returns are exactly V*
    agent.actor = _FixedActor(optimal)
    cfg = EvalConfig(env="custom", num_batches=150, lr=3e-2, entropy_coef=0.0)
    train_agent(agent, env, cfg)
    with torch.no_grad():
        _, values = agent.tables()
    np.testing.assert_allclose(values.numpy()[:5], vstar[:5], atol=2e-2)
    assert value_fit_r2(phi, env, 5) == pytest.approx(1.0)


def test_lfa_agent_learns_the_corridor():
    env = GridWorld.from_ascii(CORRIDOR)
    agent = LinearCriticAgent(np.eye(env.n_states), generator=torch.Generator().manual_seed(0))
    curve = train_agent(agent, env, EvalConfig(env="custom", num_batches=100, lr=3e-2))
    best = optimal_return(env, 5)
    assert curve["return"][:5].mean() < best - 0.1  # the random initial policy wanders
    assert curve["return"][-10:].mean() == pytest.approx(best, abs=0.02)
    assert curve["episodes"].tolist()[:2] == [80, 160]


def test_control_agent_uses_only_the_representation():
    phi = np.array([[0.0], [1.0], [1.0]])  # states 1 and 2 look the same
    agent = DeepAgent(phi, generator=torch.Generator().manual_seed(0))
    logits, values = agent.tables()
    assert logits.shape == (3, 4) and values.shape == (3,)
    torch.testing.assert_close(logits[1], logits[2])
    assert not torch.allclose(logits[0], logits[1])


def test_normalize_keeps_the_linear_fit():
    rng = np.random.default_rng(0)
    emb = rng.normal(size=(50, 3)) * [100.0, 0.01, 0.0] + [3.0, -1.0, 7.0]  # last feature constant
    x = protocol.normalize(emb)
    np.testing.assert_allclose(x.mean(0), 0.0, atol=1e-5)
    np.testing.assert_allclose(x.std(0), [1.0, 1.0, 0.0], atol=1e-5)
    env = GridWorld.from_name("umaze")
    emb = rng.normal(size=(env.n_states, 2)) * [50.0, 0.001]
    g = goal_state(env)
    assert value_fit_r2(protocol.normalize(emb), env, g) == pytest.approx(value_fit_r2(emb, env, g), abs=1e-6)


def test_curves_are_cached(tmp_path, monkeypatch):
    store = RunStore(tmp_path)
    cfg = eval_preset("control", "tmaze", "smoke", representation="test")
    emb = np.random.default_rng(0).normal(size=(GridWorld.from_name("tmaze").n_states, 2))
    first = protocol.get_curve(cfg, emb, store)
    assert store.has(cfg, kind="eval-control") and len(first["return"]) == cfg.num_batches

    def boom(*args, **kwargs):
        raise AssertionError("recomputed a stored curve")

    monkeypatch.setattr(protocol, "evaluate_together", boom)
    second = protocol.get_curve(cfg, emb, store)
    np.testing.assert_array_equal(first["return"], second["return"])


def test_parallel_curves_come_back_in_the_order_asked_and_equal_serial_ones(tmp_path):
    # the curves are computed two processes at a time (experiments.run_parallel) but read in key order
    kwargs = dict(envs=("tmaze",), representations=("laprep",), seeds=(1, 0), budget="smoke",
                  progress=False)
    parallel = protocol.get_curves("lfa", processes=2, store=RunStore(tmp_path / "parallel"), **kwargs)
    serial = protocol.get_curves("lfa", processes=1, store=RunStore(tmp_path / "serial"), **kwargs)
    assert list(parallel) == list(serial) == [("tmaze", "laprep")]
    for key, curves in parallel.items():
        assert [c["config"].seed for c in curves] == [1, 0]
        for p, s in zip(curves, serial[key]):
            np.testing.assert_array_equal(p["return"], s["return"])
            np.testing.assert_array_equal(p["embedding"], s["embedding"])


def test_curves_of_a_representation_of_ones_own(tmp_path):
    store = RunStore(tmp_path)
    mine = {"longer": dict(method="laprep", prior="nonuniform", num_updates=8)}
    kwargs = dict(envs=("tmaze",), seeds=(0,), budget="smoke", progress=False, store=store)
    own = protocol.get_curves("lfa", representations=mine, **kwargs)
    named = protocol.get_curves("lfa", representations=("laprep",), **kwargs)
    assert list(own) == [("tmaze", "longer")]
    longer, book = own["tmaze", "longer"][0], named["tmaze", "laprep"][0]
    assert longer["config"].representation != book["config"].representation
    assert json.loads((store.root / longer["config"].representation / "config.json").read_text())[
        "config"]["num_updates"] == 8
    assert not np.array_equal(longer["embedding"], book["embedding"])


def test_a_committed_representation_is_read_only_where_its_config_is_the_specs(tmp_path, monkeypatch):
    from erl_lite import experiments
    from erl_lite.__main__ import main

    results = tmp_path / "results"
    monkeypatch.setattr(experiments, "results_dir", lambda: results)
    assert main(["train", "--method", "laprep", "--env", "tmaze", "--budget", "smoke", "--set", "num_updates=8",
                 "--seeds", "0", "--out", str(results / "long" / "tmaze"), "--quiet"]) == 0
    committed = np.load(results / "long" / "tmaze" / "seed-0" / "embedding.npy")
    store = RunStore(tmp_path / "store")
    kwargs = dict(envs=("tmaze",), seeds=(0, 1), budget="smoke", progress=False, store=store)
    rep = dict(method="laprep", prior="nonuniform", num_updates=8, stored="long/{env}/seed-{seed}")
    curves = protocol.get_curves("lfa", representations={"long": rep}, **kwargs)["tmaze", "long"]
    # seed 0 is read from results/ (nothing trained into the store), seed 1 is not committed: trained
    assert curves[0]["config"].representation.startswith("results/long/tmaze/seed-0@")
    np.testing.assert_array_equal(curves[0]["embedding"], committed)
    trained = [p.name for p in store.root.iterdir() if p.name.startswith("laprep-")]
    assert trained == [curves[1]["config"].representation]
    # another config (here the length) is never answered by the committed run
    other = protocol.get_curves("lfa", representations={"long": dict(rep, num_updates=12)}, **kwargs)
    assert not any(c["config"].representation.startswith("results/") for c in other["tmaze", "long"])
    # the same run trained through the store is the committed one, bit for bit
    np.testing.assert_array_equal(
        protocol.get_curves("lfa", representations={"long": dict(rep, stored=None)},
                            **kwargs)["tmaze", "long"][0]["embedding"], committed)


def test_compare_verdicts():
    curves = {("m", "a"): [{"return": np.array([1.0, 1.0])}, {"return": np.array([0.9, 0.9])}],
              ("m", "b"): [{"return": np.array([0.2, 0.2])}, {"return": np.array([0.3, 0.3])}]}
    out = protocol.compare(curves, "m", "a", "b")
    assert out["diff"] == pytest.approx(0.7) and out["verdict"] == "above"
    assert protocol.compare(curves, "m", "b", "a")["verdict"] == "below"
    assert protocol.compare(curves, "m", "a", "a")["verdict"] == "within"


@pytest.fixture(scope="module")
def smoke_figures(tmp_path_factory):
    """fig4 and fig5 made once at smoke through the CLI: (their output directory, the run store root)."""
    from erl_lite.__main__ import main

    root = tmp_path_factory.mktemp("figures")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ERL_RUN_DIR", str(root / "runs"))
        assert main(["figure", "fig4", "fig5", "--budget", "smoke", "--out", str(root / "figs")]) == 0
        yield root / "figs", root / "runs"


def vstar_closed_form(env, goal, gamma):
    """V* [n_states] of the goal task on a deterministic grid: gamma^(d(s, goal) - 1), 0 at the goal."""
    d = env.distances(goal).astype(float)
    return np.where(d == 0, 0.0, gamma ** (d - 1))


def r2_by_hand(features, target):
    """R^2 of the least-squares fit of target [n] on [features [n, d], 1]."""
    X = np.column_stack([features, np.ones(len(features))])
    resid = target - X @ np.linalg.lstsq(X, target, rcond=None)[0]
    return 1 - (resid ** 2).sum() / ((target - target.mean()) ** 2).sum()


def inked_fraction(png):
    """Fraction of the PNG's pixels that are not white."""
    from matplotlib.image import imread

    return float((imread(png)[..., :3].min(-1) < 0.95).mean())


@pytest.mark.parametrize("name", ["fig4", "fig5"])
def test_figure_data_at_smoke_via_cli(smoke_figures, name):
    out, store = smoke_figures
    assert inked_fraction(out / f"{name}.png") > 0.02
    payload = json.loads((out / f"{name}.json").read_text())
    assert payload["figure"] == name and payload["budget"] == "smoke"
    for maze, data in payload["data"].items():
        env = GridWorld.from_name(maze)
        gamma = eval_preset("lfa", maze, "smoke").gamma
        goal = data["goal"]
        assert data["goal_cell"] == list(GOALS[maze]) and env.index[GOALS[maze]] == goal
        vstar = vstar_closed_form(env, goal, gamma)
        assert data["optimal_return"] == pytest.approx(np.delete(vstar, goal).mean())  # uniform non-goal starts
        assert set(data["representations"]) == {"erl", "laprep", "laprep-d3", "laprep-uniform", "allo"}
        for rep in data["representations"].values():
            assert len(rep["return"]) == len(rep["seeds"]) == len(rep["representation_ids"]) == 2
            for ret, final in zip(rep["return"], rep["final_return"]):
                assert len(ret) == len(rep["episodes"])
                k = max(1, round(0.1 * len(ret)))  # the last 10% of the batches
                assert final == pytest.approx(np.mean(ret[-k:]))
            keep = np.arange(env.n_states) != goal
            for rep_id, r2 in zip(rep["representation_ids"], rep["r2"]):
                emb = np.load(store / rep_id / "embedding.npy")
                assert r2 == pytest.approx(r2_by_hand(emb[keep], vstar[keep]), abs=1e-9)


@pytest.mark.parametrize("name, rows", [("fig4", 2), ("fig5", 1)])
def test_figure_panels(smoke_figures, monkeypatch, name, rows):
    from erl_lite import figures

    out, store = smoke_figures
    monkeypatch.setenv("ERL_RUN_DIR", str(store))  # the curves are stored: this only plots
    fig, _ = figures.make(name, "smoke")
    data = json.loads((out / f"{name}.json").read_text())["data"]
    assert len(fig.axes) == 3 * rows
    curves = [ax for ax in fig.axes if ax.get_xlabel() == "training episodes"]
    assert [ax.get_title() for ax in curves] == ["U-maze", "T-maze", "4-rooms"]
    assert curves[0].get_ylabel() == "episode return"
    for ax, maze in zip(curves, ("umaze", "tmaze", "fourrooms")):
        reps = data[maze]["representations"]
        *lines, ceiling = ax.get_lines()  # per representation its mean and its seeds' ends, then E[V*(s0)]
        means = [line for line in lines if not line.get_label().startswith("_")]
        ends = [line for line in lines if line.get_label().startswith("_")]
        assert len(means) == len(reps) == len(ends)
        for line, dots, rep in zip(means, ends, reps.values()):
            np.testing.assert_allclose(line.get_ydata(), np.mean(rep["return"], 0))
            np.testing.assert_allclose(dots.get_ydata(), rep["final_return"])  # per seed, the table's final return
        np.testing.assert_allclose(ceiling.get_ydata(), data[maze]["optimal_return"])
    if rows == 2:  # fig4's bottom row: the mean R^2 of V* per representation
        for ax, maze in zip(fig.axes[3:], ("umaze", "tmaze", "fourrooms")):
            heights = [bar.get_height() for bar in ax.patches]
            assert heights == pytest.approx([np.mean(r["r2"]) for r in data[maze]["representations"].values()])
            assert ax.get_ylim() == (0, 1)
