"""Gridworlds written as ASCII maps, with batched walkers.

A map is data: ``#`` is a wall, ``.`` a free cell, ``S`` the fixed start
state s0 (exactly one) and ``G`` an optional goal. The free cells, read in
row-major order, are the states ``0 .. n_states-1``. Actions are
``0..3 = up, down, left, right``; a move into a wall or off the map leaves the
agent where it is.

Everything an experiment needs is an array: ``transitions[s, a]`` is the next
state, so N walkers step together with one fancy-indexing operation
(:meth:`GridWorld.step`), and a random walk of T steps is a loop over time
only (:meth:`GridWorld.random_walk`).
"""
from __future__ import annotations

import textwrap
from collections import deque
from importlib import resources

import numpy as np
import torch

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3
ACTION_NAMES = ("up", "down", "left", "right")
MOVES = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]])  # (d_row, d_col) per action

WALL, FREE, START, GOAL = "#", ".", "S", "G"
MAP_NAMES = ("umaze", "tmaze", "fourrooms")


class GridWorld:
    """A deterministic gridworld parsed from an ASCII map.

    Attributes:
        name: the map's name (``"custom"`` for a map given as text).
        layout: tuple of the map's rows, as written.
        shape: (rows, cols) of the map, walls included.
        n_states: number of free cells.
        cells: [n_states, 2] int array, (row, col) of each state, row-major.
        index: [rows, cols] int array, the state at each cell, -1 on walls.
        start: the state s0 marked ``S``.
        goal: the state marked ``G``, or ``None``.
        transitions: [n_states, 4] int array, next state per (state, action).
    """

    def __init__(self, layout: str, name: str = "custom"):
        rows = _parse_rows(layout)
        self.name = name
        self.layout = tuple(rows)
        self.shape = (len(rows), len(rows[0]))
        grid = np.array([list(r) for r in rows])
        starts = np.argwhere(grid == START)
        goals = np.argwhere(grid == GOAL)
        if len(starts) == 0:
            raise ValueError("map has no start cell 'S'; mark exactly one free cell with 'S'")
        if len(starts) > 1:
            where = ", ".join(f"(row {r}, col {c})" for r, c in starts)
            raise ValueError(f"map has {len(starts)} start cells 'S' at {where}; exactly one is allowed")
        if len(goals) > 1:
            where = ", ".join(f"(row {r}, col {c})" for r, c in goals)
            raise ValueError(f"map has {len(goals)} goal cells 'G' at {where}; at most one is allowed")

        free = grid != WALL
        self.cells = np.argwhere(free)  # row-major, as np.argwhere orders them
        self.n_states = len(self.cells)
        self.index = np.full(self.shape, -1, dtype=np.int64)
        self.index[free] = np.arange(self.n_states)
        self.start = int(self.index[tuple(starts[0])])
        self.goal = int(self.index[tuple(goals[0])]) if len(goals) else None

        target = self.cells[:, None, :] + MOVES[None, :, :]  # [n, 4, 2]
        inside = (
            (target[..., 0] >= 0) & (target[..., 0] < self.shape[0])
            & (target[..., 1] >= 0) & (target[..., 1] < self.shape[1])
        )
        clipped = np.clip(target, 0, np.array(self.shape) - 1)
        nxt = self.index[clipped[..., 0], clipped[..., 1]]
        stay = ~inside | (nxt < 0)
        self.transitions = np.where(stay, np.arange(self.n_states)[:, None], nxt)
        self._flat_transitions = self.transitions.ravel()  # [n_states * 4], index s * 4 + a

        dist = self.distances(self.start)
        if (dist < 0).any():
            lost = self.cells[dist < 0][:5]
            where = ", ".join(f"(row {r}, col {c})" for r, c in lost)
            more = " ..." if (dist < 0).sum() > 5 else ""
            raise ValueError(
                f"{int((dist < 0).sum())} free cell(s) cannot be reached from 'S': {where}{more}"
            )
        self._distance_matrix = None

    # --- construction ---------------------------------------------------------
    @classmethod
    def from_ascii(cls, text: str, name: str = "custom") -> "GridWorld":
        """Parse a map: ``#`` wall, ``.`` free, ``S`` start (one), ``G`` goal (optional)."""
        return cls(text, name=name)

    @classmethod
    def from_name(cls, name: str) -> "GridWorld":
        """One of the paper's mazes: ``"umaze"``, ``"tmaze"`` or ``"fourrooms"``."""
        key = name.lower().replace("-", "").replace("_", "")
        if key not in MAP_NAMES:
            raise ValueError(f"unknown maze {name!r}; known mazes: {', '.join(MAP_NAMES)}")
        text = resources.files("erl_lite.envs.maps").joinpath(f"{key}.txt").read_text()
        return cls(text, name=key)

    @classmethod
    def load(cls, name: str) -> "GridWorld":
        """The one maze loader: a built-in maze by name (case, ``-`` and ``_`` ignored), else a layout file."""
        key = name.lower().replace("-", "").replace("_", "")
        return cls.from_name(key) if key in MAP_NAMES else cls.from_file(name)

    @classmethod
    def from_file(cls, path) -> "GridWorld":
        """Read a map from a text file (the file's stem becomes the name)."""
        from pathlib import Path

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"layout file not found: {path}")
        return cls(path.read_text(), name=path.stem)

    # --- geometry -------------------------------------------------------------
    def distances(self, src: int) -> np.ndarray:
        """BFS steps from state ``src`` to every state: [n_states] int, -1 if unreachable."""
        if not 0 <= src < self.n_states:
            raise ValueError(f"state {src} out of range 0..{self.n_states - 1}")
        dist = np.full(self.n_states, -1, dtype=np.int64)
        dist[src] = 0
        queue = deque([src])
        while queue:
            s = queue.popleft()
            for t in self.transitions[s]:
                if dist[t] < 0:
                    dist[t] = dist[s] + 1
                    queue.append(t)
        return dist

    def distance_matrix(self) -> np.ndarray:
        """All-pairs BFS distances: [n_states, n_states] int (computed once, then cached)."""
        if self._distance_matrix is None:
            self._distance_matrix = np.stack([self.distances(s) for s in range(self.n_states)])
        return self._distance_matrix

    def one_hot(self, states) -> torch.Tensor:
        """One-hot observations: states [...] int -> [..., n_states] float32 tensor."""
        states = torch.as_tensor(np.asarray(states), dtype=torch.long)
        return torch.nn.functional.one_hot(states, self.n_states).to(torch.float32)

    def render(self, states=None, char: str = "o") -> str:
        """The map as text, with ``char`` drawn on the given states."""
        grid = [list(r) for r in self.layout]
        for s in np.atleast_1d(states) if states is not None else ():
            r, c = self.cells[int(s)]
            grid[r][c] = char
        return "\n".join("".join(r) for r in grid)

    def __repr__(self) -> str:
        return f"GridWorld({self.name!r}, shape={self.shape}, n_states={self.n_states})"

    # --- batched walkers ------------------------------------------------------
    def step(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Step N walkers at once: states [N], actions [N] -> next states [N]."""
        return self.transitions[states, actions]

    def random_walk(self, starts: np.ndarray, num_steps: int, rng: np.random.Generator) -> np.ndarray:
        """Uniformly random walks from ``starts`` [N]: returns [N, num_steps + 1] states.

        The walk is stored time-major and returned as a transposed view; each
        step is one ``np.take`` on the flattened transition table for all N walkers.
        """
        return walk_together([self], [starts], [random_actions(len(starts), num_steps, rng)])[0]


def random_actions(num_walkers: int, num_steps: int, rng: np.random.Generator) -> np.ndarray:
    """The uniformly random actions of ``num_walkers`` walkers for ``num_steps`` steps: [num_steps, N] int64."""
    return rng.integers(0, 4, size=(num_steps, num_walkers), dtype=np.int64)


def walk_together(envs: list[GridWorld], starts: list[np.ndarray], actions: list[np.ndarray]) -> list[np.ndarray]:
    """Walkers of several mazes taking the given actions, in one loop over time.

    Args:
        envs: R mazes (the same maze may repeat).
        starts: R arrays [N_r] of start states; actions: R arrays [K, N_r] (the same K).
    Returns:
        R walks [N_r, K + 1] (transposed views of one time-major array): each the walk its
        walkers take alone, since every maze's table is offset into one table of ``sum n_r`` states.
    """
    offsets = np.cumsum([0] + [env.n_states for env in envs[:-1]])
    flat = envs[0]._flat_transitions if len(envs) == 1 else \
        np.concatenate([env._flat_transitions + off for env, off in zip(envs, offsets)])
    acts = actions[0] if len(envs) == 1 else np.concatenate(actions, axis=1)
    traj = np.empty((acts.shape[0] + 1, acts.shape[1]), dtype=np.int64)
    traj[0] = np.concatenate([np.asarray(s, dtype=np.int64) + off for s, off in zip(starts, offsets)])
    for t in range(acts.shape[0]):
        idx = traj[t] * 4
        idx += acts[t]
        np.take(flat, idx, out=traj[t + 1])
    cuts = np.cumsum([len(s) for s in starts])[:-1]
    return [(part - off).T if off else part.T for part, off in zip(np.split(traj, cuts, axis=1), offsets)]


def _parse_rows(layout: str) -> list[str]:
    """Split a map into rows and check every character.

    Blank lines around the map and indentation common to every row (as in an
    indented triple-quoted string) are dropped; any other space is an error.
    """
    lines = [line.rstrip("\r") for line in textwrap.dedent(layout).split("\n")]
    while lines and not lines[0].strip():
        lines.pop(0)
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise ValueError("map is empty: give at least one row with an 'S' cell")
    for r, line in enumerate(lines):
        for c, ch in enumerate(line):
            if ch not in (WALL, FREE, START, GOAL):
                raise ValueError(
                    f"unknown character {ch!r} at row {r}, col {c}; "
                    f"use '#' wall, '.' free, 'S' start, 'G' goal"
                )
    widths = {len(line) for line in lines}
    if len(widths) > 1:
        width = len(lines[0])
        bad = next(r for r, line in enumerate(lines) if len(line) != width)
        raise ValueError(
            f"ragged rows: row 0 has {width} characters but row {bad} has {len(lines[bad])}; "
            "every row must have the same length"
        )
    return lines
