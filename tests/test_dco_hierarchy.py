"""DCO options against the exact Laplacian eigenvector, and the Figure 8 rollouts."""
import numpy as np
import pytest

import erl_lite as erl
from erl_lite import dco
from erl_lite.evaluate import hierarchy as H
from erl_lite.evaluate.task import goal_state


def test_fiedler_of_a_corridor_is_monotone():
    env = erl.GridWorld.from_ascii("#######\n#S....#\n#######")
    s, s_next = dco.uniform_transitions(env, 200_000, np.random.default_rng(0))
    f = dco.fiedler_estimate(env.n_states, s, s_next)
    f = f * np.sign(f[-1] - f[0])
    assert np.all(np.diff(f) > 0)
    policy, terminates = dco.greedy_option(env, f)
    assert terminates.tolist() == [True, False, False, False, False]
    assert policy[1:].argmax(1).tolist() == [erl.envs.gridworld.LEFT] * 4


@pytest.mark.parametrize("maze", ["umaze", "tmaze"])
def test_estimate_matches_the_exact_eigenvector(maze):
    env = erl.GridWorld.load(maze)
    _, vec = erl.laplacian_eigenvectors(env, 1)
    s, s_next = dco.uniform_transitions(env, 500_000, np.random.default_rng(1))
    f = dco.fiedler_estimate(env.n_states, s, s_next)
    assert abs(float(f @ vec[:, 0])) > 0.99


@pytest.mark.parametrize("maze", ["umaze", "tmaze"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_option_on_the_exact_eigenvector_ends_at_its_extremum(maze, sign):
    env = erl.GridWorld.load(maze)
    _, vec = erl.laplacian_eigenvectors(env, 1)
    f = sign * vec[:, 0]
    policy, terminates = dco.greedy_option(env, f)
    assert np.flatnonzero(terminates).tolist() == [int(f.argmin())]
    ends = dco.run_option(env, policy, terminates, np.arange(env.n_states),
                          env.n_states)[:, -1]
    assert set(ends.tolist()) == {int(f.argmin())}


def test_covering_options_are_own_estimates():
    env = erl.GridWorld.load("umaze")
    _, vec = erl.laplacian_eigenvectors(env, 1)
    opts = dco.covering_options(env, 8, 50_000, seed=3)
    assert opts["policy"].shape == (8, env.n_states, 4)
    assert np.all(np.abs(opts["eigenvectors"] @ vec[:, 0]) > 0.9)
    assert len({tuple(np.round(e, 6)) for e in opts["eigenvectors"]}) == 8
    again = dco.covering_options(env, 8, 50_000, seed=3)
    np.testing.assert_array_equal(opts["eigenvectors"], again["eigenvectors"])


def _sets(env, seeds, policy):
    term = np.zeros((8, env.n_states), bool)
    return {(v, k): (policy, term) for v in ("ours", "dco") for k in seeds}


def test_rollouts_count_success_and_closest_distance():
    env = erl.GridWorld.load("tmaze")
    goal = goal_state(env)
    dist = env.distances(goal)
    cfg = H.HierarchyConfig(env="tmaze", num_batches=2, seeds=(0, 1))
    # every option walks down the BFS distance to g: every episode succeeds
    to_goal = np.zeros((env.n_states, 4))
    to_goal[np.arange(env.n_states), dist[env.transitions].argmin(1)] = 1.0
    res = H.train_hierarchy(cfg, env, _sets(env, cfg.seeds, np.tile(to_goal, (8, 1, 1))),
                            c=20, L=4)
    assert res["goal_distance"] == dist[env.start] <= 80
    assert np.all(res["success"] == 1.0) and np.all(res["closest"] == 0.0)
    # options that bump into a wall from s0 forever: never there, closest = dist(s0, g)
    stay = np.zeros((env.n_states, 4))
    stuck = np.flatnonzero(env.transitions[env.start] == env.start)[0]
    stay[:, stuck] = 1.0
    res = H.train_hierarchy(cfg, env, _sets(env, cfg.seeds, np.tile(stay, (8, 1, 1))),
                            c=20, L=4)
    assert np.all(res["success"] == 0.0)
    assert np.all(res["closest"] == dist[env.start])


def test_options_are_masked_in_their_termination_set():
    env = erl.GridWorld.load("umaze")
    term = np.zeros((8, env.n_states), bool)
    term[:7] = True  # options 0-6 are never available; option 7 walks to g
    goal = goal_state(env)
    dist = env.distances(goal)
    policy = np.zeros((8, env.n_states, 4))
    policy[:7, :, 0] = 1.0
    policy[7, np.arange(env.n_states), dist[env.transitions].argmin(1)] = 1.0
    sets = {(v, k): (policy, term) for v in ("ours", "dco") for k in (0,)}
    cfg = H.HierarchyConfig(env="umaze", num_batches=1, seeds=(0,))
    res = H.train_hierarchy(cfg, env, sets, c=30, L=4)
    assert np.all(res["success"] == 1.0)


def test_ema_and_verdicts():
    np.testing.assert_allclose(H.ema(np.array([1.0, 0.0, 0.0]), 0.5), [1.0, 0.5, 0.25])
    res = dict(agents=[("ours", 0), ("dco", 0)],
               success=np.array([[0.0, 1.0], [0.0, 0.0]]),
               closest=np.array([[5.0, 0.0], [9.0, 7.0]]))
    (row,) = H.verdicts({"umaze": res}, fraction=0.5)
    assert row["ours_reaches"] and row["dco_fails"] and row["dco_closest"] == 7.0
    assert row["status"] == "inconclusive"  # one seed each: no interval over seeds
    seeds = [("ours", s) for s in range(3)] + [("dco", s) for s in range(3)]
    ours, dco = [[0.0, 1.0], [0.0, 0.9], [0.0, 1.0]], [[0.0, 0.0], [0.0, 0.1], [0.0, 0.0]]
    three = dict(agents=seeds, success=np.array(ours + dco), closest=np.zeros((6, 2)))
    (row,) = H.verdicts({"umaze": three}, fraction=0.5)
    assert row["status"] == "reproduces" and row["ours_verdict"].low > 0.5 and row["dco_verdict"].high < 0.5
    (row,) = H.verdicts({"umaze": dict(three, success=np.array(dco + ours))}, fraction=0.5)
    assert row["status"] == "does not reproduce"


def test_figure_data_and_drawing_from_a_tiny_run():
    import json

    from erl_lite.figures import fig8
    from erl_lite.runs import to_plain

    env = erl.GridWorld.load("tmaze")
    cfg = H.HierarchyConfig(env="tmaze", num_batches=3, seeds=(0, 1))
    opts = dco.covering_options(env, 8, 5_000, seed=0)
    sets = {(v, k): (opts["policy"], opts["terminates"])
            for v in ("ours", "dco") for k in cfg.seeds}
    res = H.train_hierarchy(cfg, env, sets, c=20, L=4)
    results = {"tmaze": dict(res, config=cfg, skills_s=0.0)}
    data = fig8.figure_data(results)
    entry = data["tmaze"]["variants"]["dco"]
    assert np.array(entry["success"]).shape == (2, 3)
    np.testing.assert_allclose(entry["success_smoothed_mean"],
                               H.ema(res["success"][H.agent_rows(res, "dco")]).mean(0))
    json.dumps(to_plain(data))
    fig = fig8.draw_figure(results, "smoke")
    assert len(fig.axes) == 2


def test_low_level_sets_are_the_same_built_in_worker_processes():
    # chapter 11 builds every (maze, seed)'s skills and options in a pool: each job draws from its
    # own seed only, so where it runs cannot change it
    cfg = H.HierarchyConfig(env="tmaze", seeds=(0, 1), skill_updates=2, dco_samples=2_000)
    env = erl.GridWorld.load("tmaze")
    rng = np.random.default_rng(0)
    embeddings = {k: rng.normal(size=(env.n_states, 2)).astype(np.float32) for k in cfg.seeds}
    here = H.low_level_sets(cfg, env, embeddings, c=20, L=2, processes=1)
    (pooled, seconds), (again, _) = H.many_low_level_sets([(cfg, env, embeddings, 20, 2)] * 2, processes=2)
    assert set(here) == set(pooled) == {(v, k) for v in ("ours", "dco") for k in cfg.seeds} and seconds > 0
    for key, (policy, terminates) in here.items():
        for sets in (pooled, again):
            np.testing.assert_array_equal(sets[key][0], policy)
            np.testing.assert_array_equal(sets[key][1], terminates)
    assert not np.array_equal(here["ours", 0][0], here["ours", 1][0])  # the seeds differ
