"""How Algorithm 1's cost grows with the maze: updates (and wall time) to dynamics rank >= 0.95 on
generated mazes, against the furthest BFS distance from s0.

    python benchmarks/updates_to_rank.py --lengths 50,100,150 [--family snake|rooms] [--seed 0] [--out results/scaling]

Two families: ``snake``, a 1-wide corridor folded into rows (every cell on the one path from S);
``rooms``, a chain of 5 x 5 rooms joined by one-cell doors, laid out four to a row in a snake
(the furthest cell is the far corner of the last room; a length is met as nearly as whole rooms
allow, and the file records the distance the maze has). Each maze is a maze of our own
(``--layout``): its preset comes from its furthest distance (:func:`erl_lite.config.layout_preset`,
K = 2 x the distance rounded to tens), at the book budget but trained for ``max(--min-updates,
--per-step x distance)`` updates (default ``max(4000, 50 x distance)``), logging every 100, so that the first update whose dynamics rank reaches the
threshold can be read from the history (and whether it stays there). A script, not a test:
timings vary.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

THRESHOLD = 0.95


def snake(distance: int, width: int = 20) -> str:
    """ASCII map of a 1-wide corridor folded into rows of ``width`` cells, whose furthest cell is
    ``distance`` steps from S (every cell is on the one path from S)."""
    cells = distance + 1
    rows, left, r = [], cells, 0
    while left > 0:
        n = min(width, left)
        rows.append(n)
        left -= n
        if left > 0:
            left -= 1  # the connector cell to the next row
            if left == 0:  # the connector is the last cell: an empty row below it, so that it is drawn
                rows.append(0)
        r += 1
    grid = [["#"] * (width + 2) for _ in range(2 * len(rows) + 1)]
    for i, n in enumerate(rows):
        cols = range(1, n + 1) if i % 2 == 0 else range(width, width - n, -1)
        for c in cols:
            grid[1 + 2 * i][c] = "."
        if i + 1 < len(rows):
            grid[2 + 2 * i][width if i % 2 == 0 else 1] = "."
    grid[1][1] = "S"
    return "\n".join("".join(row) for row in grid) + "\n"


def rooms_chain(num_rooms: int, side: int = 5, per_row: int = 4) -> str:
    """ASCII map of ``num_rooms`` rooms of ``side`` x ``side`` cells in a chain, ``per_row`` to a row,
    each joined to the next by a one-cell door in the middle of their shared wall (rows of rooms
    run left to right, then right to left); S in the first room's top-left corner."""
    rows = -(-num_rooms // per_row)
    step = side + 1
    grid = [["#"] * (min(num_rooms, per_row) * step + 1) for _ in range(rows * step + 1)]
    place = [(k // per_row, k % per_row if (k // per_row) % 2 == 0 else per_row - 1 - k % per_row)
             for k in range(num_rooms)]
    for i, j in place:
        for r in range(side):
            for c in range(side):
                grid[1 + i * step + r][1 + j * step + c] = "."
    for (i, j), (i2, j2) in zip(place, place[1:]):
        if i == i2:  # a door in the vertical wall between two rooms of a row
            grid[1 + i * step + side // 2][max(j, j2) * step] = "."
        else:  # a door in the floor of the last room of a row
            grid[i2 * step][1 + j * step + side // 2] = "."
    grid[1][1] = "S"
    return "\n".join("".join(row) for row in grid) + "\n"


def rooms(distance: int) -> str:
    """The chain of rooms (:func:`rooms_chain`) whose furthest cell from S is nearest ``distance`` steps."""
    from erl_lite.envs.gridworld import GridWorld

    best = None
    for n in range(1, 1000):
        text = rooms_chain(n)
        env = GridWorld.from_ascii(text)
        furthest = int(env.distances(env.start).max())
        if best is None or abs(furthest - distance) < abs(best[0] - distance):
            best = (furthest, text)
        if furthest >= distance:
            return best[1]
    raise ValueError(f"no chain of rooms reaches {distance} steps")


FAMILIES = {"snake": snake, "rooms": rooms}


def measure(distance: int, seed: int, family: str = "snake", per_step: int = 50, min_updates: int = 4000) -> dict:
    import erl_lite as erl

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{family}{distance}.txt"
        path.write_text(FAMILIES[family](distance))
        env = erl.GridWorld.load(str(path))
        furthest = int(env.distances(env.start).max())
        updates = max(min_updates, per_step * furthest)
        cfg = erl.erl_preset(str(path), "book", seed=seed, num_updates=updates, log_every=100)
        t0 = time.perf_counter()
        result = erl.train(cfg, progress=False)
        wall = time.perf_counter() - t0
    hist = result["history"]
    ranks = np.array([row["dynamics_rank"] for row in hist])
    steps = np.array([row["update"] for row in hist])
    hit = np.flatnonzero(ranks >= THRESHOLD)
    stays = [k for k in hit if (ranks[k:] >= THRESHOLD).all()]
    return dict(family=family, n_states=env.n_states, distance=furthest, horizon=cfg.horizon, skill_length=cfg.skill_length, num_updates=updates,
                seed=seed, wall_s=wall, s_per_update=wall / updates,
                first_update_at_threshold=int(steps[hit[0]]) if len(hit) else None,
                update_from_which_it_stays=int(steps[stays[0]]) if stays else None,
                final_rank=float(ranks[-1]), ranks=ranks.tolist(), updates=steps.tolist(),
                reach=[row["reach"] for row in hist], coverage=[row["coverage"] for row in hist])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lengths", default="50,100,150", help="furthest distances of the corridors")
    parser.add_argument("--family", choices=tuple(FAMILIES), default="snake")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--per-step", type=int, default=50, help="train per_step x distance updates ...")
    parser.add_argument("--min-updates", type=int, default=4000, help="... and at least this many")
    parser.add_argument("--out", metavar="DIR", help="write one JSON per corridor here")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    print(f"{'distance':>8s} {'K':>4s} {'updates to rank>=0.95':>22s} {'stays from':>10s} {'s/update':>9s} "
          f"{'final rank':>10s}")
    for d in (int(x) for x in args.lengths.split(",")):
        row = measure(d, args.seed, args.family, args.per_step, args.min_updates)
        row.update(machine=f"{platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}",
                   date=time.strftime("%Y-%m-%d"), load_average=os.getloadavg(), threshold=THRESHOLD)
        print(f"{row['distance']:8d} {row['horizon']:4d} {str(row['first_update_at_threshold']):>22s} "
              f"{str(row['update_from_which_it_stays']):>10s} {row['s_per_update']:9.3f} {row['final_rank']:10.3f}",
              flush=True)
        if args.out:
            Path(args.out).mkdir(parents=True, exist_ok=True)
            with open(Path(args.out) / f"{args.family}-{d}-s{args.seed}.json", "w") as f:
                json.dump(row, f, indent=1)
                f.write("\n")


if __name__ == "__main__":
    main()
