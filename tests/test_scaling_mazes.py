"""The generated mazes of benchmarks/updates_to_rank.py (chapter 6's cost curve), checked by BFS."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from erl_lite.envs.gridworld import GridWorld

_path = Path(__file__).resolve().parent.parent / "benchmarks" / "updates_to_rank.py"
_spec = importlib.util.spec_from_file_location("updates_to_rank", _path)
updates_to_rank = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(updates_to_rank)


@pytest.mark.parametrize("distance", [1, 20, 21, 50, 137])
def test_a_snake_is_one_path_as_long_as_asked(distance):
    env = GridWorld.from_ascii(updates_to_rank.snake(distance))
    d = env.distances(env.start)
    assert env.n_states == distance + 1 and d.max() == distance
    assert sorted(d.tolist()) == list(range(distance + 1))  # one cell at each distance: a single path


@pytest.mark.parametrize("num_rooms", [1, 2, 4, 5, 9])
def test_a_chain_of_rooms_is_rooms_joined_by_one_door_each(num_rooms):
    text = updates_to_rank.rooms_chain(num_rooms)
    env = GridWorld.from_ascii(text)
    assert np.isfinite(env.distances(env.start)).all()  # every cell is reachable from S (the parser checks it too)
    assert env.n_states == 25 * num_rooms + (num_rooms - 1)  # 5 x 5 rooms and one door between neighbours
    lines = text.splitlines()
    doors = [(r, c) for r, line in enumerate(lines) for c, ch in enumerate(line)
             if ch != "#" and (r % 6 == 0 or c % 6 == 0)]  # free cells on the walls' lines
    assert len(doors) == num_rooms - 1
    for r, c in doors:  # each door is the only way on: without it, part of the maze is cut off
        cut = [list(line) for line in lines]
        cut[r][c] = "#"
        with pytest.raises(ValueError, match="cannot be reached from 'S'"):
            GridWorld.from_ascii("\n".join("".join(line) for line in cut))


@pytest.mark.parametrize("distance", [50, 100, 200])
def test_rooms_reach_about_the_distance_asked(distance):
    env = GridWorld.from_ascii(updates_to_rank.rooms(distance))
    assert abs(env.distances(env.start).max() - distance) <= 3
