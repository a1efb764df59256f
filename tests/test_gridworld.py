import numpy as np
import pytest
import torch

from erl_lite import GridWorld
from erl_lite.envs.gridworld import DOWN, LEFT, RIGHT, UP

CORRIDOR = "#####\n#S..#\n#####"


def test_bfs_on_a_corridor():
    env = GridWorld.from_ascii(CORRIDOR)
    assert env.n_states == 3
    assert env.distances(env.start).tolist() == [0, 1, 2]


def test_states_are_free_cells_in_row_major_order():
    env = GridWorld.from_ascii("#..\n.S#\n..G")
    assert env.cells.tolist() == [[0, 1], [0, 2], [1, 0], [1, 1], [2, 0], [2, 1], [2, 2]]
    assert env.start == 3 and env.goal == 6
    assert env.index[1, 2] == -1 and env.index[2, 2] == 6


def test_moves_walls_and_map_edge():
    # no border walls: moving off the map stays in place
    env = GridWorld.from_ascii("S.\n#.")
    # states: 0 (0,0) S, 1 (0,1), 2 (1,1)
    assert env.transitions[0].tolist() == [0, 0, 0, 1]  # up: edge, down: wall, left: edge, right
    assert env.transitions[1].tolist() == [1, 2, 0, 1]
    assert env.transitions[2].tolist() == [1, 2, 2, 2]


def test_each_action_moves_the_way_it_is_named():
    env = GridWorld.from_ascii("...\n.S.\n...")
    centre = env.cells[env.start]
    for action, move in ((UP, [-1, 0]), (DOWN, [1, 0]), (LEFT, [0, -1]), (RIGHT, [0, 1])):
        assert (env.cells[env.transitions[env.start, action]] - centre).tolist() == move


def test_bfs_against_hand_computed_distances():
    env = GridWorld.from_ascii(
        """
        #######
        #S#...#
        #.#.#.#
        #...#.#
        #######
        """
    )
    d = env.distances(env.start)
    expected = {(1, 1): 0, (2, 1): 1, (3, 1): 2, (3, 2): 3, (3, 3): 4, (2, 3): 5, (1, 3): 6,
                (1, 4): 7, (1, 5): 8, (2, 5): 9, (3, 5): 10}
    for (r, c), dist in expected.items():
        assert d[env.index[r, c]] == dist
    assert (env.distance_matrix() == env.distance_matrix().T).all()
    assert env.distance_matrix()[env.start].tolist() == d.tolist()


@pytest.mark.parametrize("text, message", [
    ("", "empty"),
    ("\n\n  \n", "empty"),
    ("#...#", "no start"),
    ("#S.S#", "2 start cells"),
    ("#S.x#", "unknown character 'x' at row 0, col 3"),
    ("#S. #", "unknown character ' ' at row 0, col 3"),
    ("#S.#\n#..#\n#.x.#", "unknown character 'x' at row 2, col 2"),
    ("#S..#\n#..#", "ragged rows: row 0 has 5 characters but row 1 has 4"),
    ("#S#.#", "1 free cell(s) cannot be reached"),
    ("#SG.G#", "2 goal cells"),
])
def test_bad_maps_get_a_clear_error(text, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        GridWorld.from_ascii(text)


def test_unreachable_error_names_the_cell():
    with pytest.raises(ValueError, match=r"\(row 0, col 3\)"):
        GridWorld.from_ascii("#S#.#")


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(ValueError, match="umaze, tmaze, fourrooms"):
        GridWorld.from_name("lab")


def test_builtin_mazes_match_appendix_b():
    sizes = {"umaze": 90, "tmaze": 40, "fourrooms": 60}
    for name, K in sizes.items():
        env = GridWorld.from_name(name)
        d = env.distances(env.start)
        assert abs(int(d.max()) - K) <= 0.1 * K, (name, d.max())
        # every built-in maze is solvable: all free cells reachable (checked on construction)
        assert (d >= 0).all()


def test_umaze_start_is_bottom_left_and_end_top_left():
    env = GridWorld.from_name("umaze")
    r, c = env.cells[env.start]
    assert r == env.cells[:, 0].max() and c == env.cells[:, 1].min()
    far = env.cells[env.distances(env.start).argmax()]
    assert far[0] == env.cells[:, 0].min() and far[1] == env.cells[:, 1].min()


def test_tmaze_branches_are_shared_from_the_stem():
    env = GridWorld.from_name("tmaze")
    d = env.distances(env.start)
    top = env.cells[:, 0].min()
    left = env.index[top, env.cells[:, 1].min()]
    right = env.index[top, env.cells[:, 1].max()]
    # the two branch ends are both about K = 40 away and nearly equidistant
    assert abs(d[left] - 40) <= 4 and abs(d[right] - 40) <= 4 and abs(d[left] - d[right]) <= 2


def test_fourrooms_start_is_in_the_first_room():
    env = GridWorld.from_name("fourrooms")
    rows, cols = env.shape
    r, c = env.cells[env.start]
    assert r > rows // 2 and c < cols // 2  # bottom-left room


def test_one_hot():
    env = GridWorld.from_ascii(CORRIDOR)
    x = env.one_hot([[0, 2]])
    assert x.dtype == torch.float32 and x.shape == (1, 2, 3)
    assert x.tolist() == [[[1, 0, 0], [0, 0, 1]]]


def test_batched_step_matches_a_per_walker_loop():
    env = GridWorld.from_name("fourrooms")
    rng = np.random.default_rng(0)
    states = rng.integers(0, env.n_states, 1000)
    actions = rng.integers(0, 4, 1000)
    batched = env.step(states, actions)
    looped = []
    for s, a in zip(states, actions):
        r, c = env.cells[s] + np.array([[-1, 0], [1, 0], [0, -1], [0, 1]])[a]
        inside = 0 <= r < env.shape[0] and 0 <= c < env.shape[1]
        looped.append(env.index[r, c] if inside and env.index[r, c] >= 0 else s)
    assert batched.tolist() == looped


def test_random_walk_is_deterministic_and_follows_transitions():
    env = GridWorld.from_name("umaze")
    a = env.random_walk(np.full(8, env.start), 50, np.random.default_rng(3))
    b = env.random_walk(np.full(8, env.start), 50, np.random.default_rng(3))
    c = env.random_walk(np.full(8, env.start), 50, np.random.default_rng(4))
    assert a.shape == (8, 51) and (a == b).all() and not (a == c).all()
    # each step is one of the four transitions
    ok = (env.transitions[a[:, :-1]] == a[:, 1:, None]).any(-1)
    assert ok.all()


def test_walkers_of_several_mazes_in_one_loop_take_the_steps_of_each_maze():
    from erl_lite.envs.gridworld import random_actions, walk_together

    envs = [GridWorld.from_name(m) for m in ("umaze", "fourrooms", "umaze")]
    rng = np.random.default_rng(0)
    starts = [rng.integers(0, e.n_states, n) for e, n in zip(envs, (5, 3, 4))]
    actions = [random_actions(len(s), 30, rng) for s in starts]
    walks = walk_together(envs, starts, actions)
    for env, s, a, w in zip(envs, starts, actions, walks):
        assert w.shape == (len(s), 31) and (w[:, 0] == s).all()
        # step by step by the maze's own transition table
        np.testing.assert_array_equal(w[:, 1:], np.stack([
            env.transitions[w[:, t], a[t]] for t in range(30)], 1))
