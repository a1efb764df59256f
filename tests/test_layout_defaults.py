"""The defaults derived from a layout (config.layout_preset) hold for every layout the parser accepts.

Property tests over generated layouts: rooms from 1 x 1 to 12 x 40, straight and snake corridors
(furthest cell up to ~1000 steps from s0), and random mazes (rooms with random walls, the part
unreachable from 'S' walled off). The ground truth is the BFS distance to the furthest cell.
"""
from collections import deque

import numpy as np
import pytest

import erl_lite as erl
from erl_lite import GridWorld
from erl_lite import config as C
from erl_lite.experiments import make_config, run_meta
from erl_lite.laprep import train as train_laprep


def framed(free: np.ndarray, start: tuple[int, int]) -> str:
    """The ASCII map of a boolean grid of free cells [H, W], walls around it, 'S' at ``start``."""
    rows = [["." if f else "#" for f in row] for row in free]
    rows[start[0]][start[1]] = "S"
    width = free.shape[1] + 2
    return "\n".join(["#" * width, *("#" + "".join(r) + "#" for r in rows), "#" * width]) + "\n"


def room(rng, h: int, w: int) -> str:
    return framed(np.ones((h, w), bool), (int(rng.integers(h)), int(rng.integers(w))))


def corridor(n: int) -> str:
    return framed(np.ones((1, n), bool), (0, 0))


def snake(rows: int, width: int) -> str:
    """A 1-wide corridor that runs ``rows`` times across ``width`` cells, turning at alternate ends."""
    free = np.zeros((2 * rows - 1, width), bool)
    free[::2] = True
    for r in range(rows - 1):
        free[2 * r + 1, width - 1 if r % 2 == 0 else 0] = True
    return framed(free, (0, 0))


def random_maze(rng, h: int, w: int, p_wall: float) -> str:
    """A room with random walls; the free cells 'S' cannot reach become walls (the parser refuses them)."""
    free = rng.random((h, w)) >= p_wall
    start = tuple(int(i) for i in rng.choice(np.argwhere(free))) if free.any() else (0, 0)
    free[start] = True
    seen = np.zeros_like(free)
    seen[start] = True
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < h and 0 <= cc < w and free[rr, cc] and not seen[rr, cc]:
                seen[rr, cc] = True
                queue.append((rr, cc))
    return framed(seen, start)


def generated_layouts(seed: int = 14) -> list[str]:
    rng = np.random.default_rng(seed)
    out = ["S\n", "S.\n", "#####\n#S..#\n#...#\n#####\n"]  # one cell, two cells, the 2 x 3 room
    out += [room(rng, int(rng.integers(1, 13)), int(rng.integers(1, 41))) for _ in range(20)]
    out += [corridor(int(n)) for n in (1, 2, 5, 9, 10, 11, 15, 44, 45, 46, 89, 90, 95, 150, 174, 400)]
    out += [snake(int(rng.integers(2, 12)), int(rng.integers(2, 90))) for _ in range(8)]
    out += [random_maze(rng, int(rng.integers(2, 20)), int(rng.integers(2, 40)), float(rng.uniform(0.1, 0.45)))
            for _ in range(20)]
    return out


def furthest(path) -> int:
    env = GridWorld.from_file(path)
    return int(env.distances(env.start).max())


def test_the_generated_layouts_span_tiny_to_far():
    dists = []
    for text in generated_layouts():
        env = GridWorld.from_ascii(text)  # every one is a layout the parser accepts
        dists.append(int(env.distances(env.start).max()))
    assert min(dists) == 0 and max(dists) > 500 and sum(d > 90 for d in dists) >= 8


@pytest.mark.parametrize("index", range(len(generated_layouts())))
def test_layout_defaults_are_valid_configs(index, tmp_path):
    path = tmp_path / "layout.txt"
    path.write_text(generated_layouts()[index])
    far = furthest(path)
    for budget in C.BUDGETS:
        for prior in ("nonuniform", "uniform"):
            for method in ("erl", "laprep"):
                cfg = make_config(method, str(path), prior=prior, budget=budget)  # constructs: it checked itself
                meta = run_meta(method, budget, cfg)  # the paper's config for this layout is valid too
                assert meta["config"]["env"] == str(path)
                if method == "erl":  # a batch of K = 2 x the paper's K steps can reach the furthest cell
                    assert far <= cfg.horizon and cfg.skill_length <= cfg.horizon


@pytest.mark.parametrize("text", [
    "S\n", "#####\n#S..#\n#...#\n#####\n", corridor(11), corridor(174), snake(4, 30),
    random_maze(np.random.default_rng(3), 12, 30, 0.3),
], ids=["one-cell", "room-2x3", "corridor-11", "corridor-174", "snake-4x30", "random-12x30"])
def test_a_tiny_run_trains_on_layout_defaults(text, tmp_path):
    path = tmp_path / "layout.txt"
    path.write_text(text)
    n_states = GridWorld.from_file(path).n_states
    cfg = C.replace(make_config("erl", str(path), budget="smoke"), num_updates=2)
    result = erl.train(cfg, progress=False)
    assert result["embedding"].shape == (n_states, cfg.dim) and np.isfinite(result["embedding"]).all()
    cfg = C.replace(make_config("laprep", str(path), budget="smoke"), num_updates=2)
    result = train_laprep(cfg, progress=False)
    assert result["embedding"].shape == (n_states, cfg.dim) and np.isfinite(result["embedding"]).all()


@pytest.mark.parametrize("steps", [1, 50, 174, 400])
def test_a_layout_trains_for_longer_the_further_its_far_end(steps, tmp_path):
    path = tmp_path / "corridor.txt"
    path.write_text(corridor(steps + 1))
    assert int(GridWorld.from_file(path).distances(GridWorld.from_file(path).start).max()) == steps
    for budget in ("book", "paper"):
        cfg = make_config("erl", str(path), budget=budget)
        assert cfg.num_updates == max(C.BUDGET_UPDATES[budget], C.LAYOUT_UPDATES_PER_STEP * steps)
    assert make_config("erl", str(path), budget="smoke").num_updates == C.BUDGET_UPDATES["smoke"]
    # the paper's mazes keep their measured lengths, whatever their size
    assert make_config("erl", "umaze", budget="book").num_updates == C.BUDGET_UPDATES_BY_MAZE["book"]["umaze"]
