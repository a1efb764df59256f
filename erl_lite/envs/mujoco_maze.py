"""Mazes in MuJoCo (Section 4.2): geometry, the task, N walkers stepped together, priors, drawing.

Shared by PointMaze (:mod:`erl_lite.envs.pointmaze`) and AntMaze
(:mod:`erl_lite.envs.antmaze`), as gymnasium-robotics' ``maze_v4.py`` is shared by
its point and ant mazes:

* :class:`MazeGeometry`: the map (``U_MAZE``, 5 x 5 cells of ``scaling`` m), the
  cell <-> (x, y) conversions of ``maze_v4.Maze``, the free space, grids of
  positions. :class:`Corridor`: the centre line and the distance along it.
* :class:`MazeTask`: the fixed start s0 at one end of the U, the goal at the other,
  the margin of the uniform prior.
* :class:`BatchedMaze`: N walkers (one ``MjData`` each) on one ``MjModel``; a
  control step is one ``mj_step`` call per walker, run on ``num_threads`` threads
  (MuJoCo releases the GIL, and every walker has its own data, so the result does
  not depend on the number of threads). Subclasses say what a control step does
  before stepping, what the policies observe and when a walker is unhealthy.
* :func:`apply_prior` (the two priors of Section 3), :func:`random_walk` (mu),
  :func:`coverage_cells`, :func:`draw_maze`, :func:`render_frame`.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"  # headless: Mesa's EGL renders off-screen; must precede `import mujoco`
import mujoco  # noqa: E402

# gymnasium-robotics' U_MAZE (maps.py): 1 wall, 0 free.
U_MAZE = ((1, 1, 1, 1, 1),
          (1, 0, 0, 0, 1),
          (1, 1, 1, 0, 1),
          (1, 0, 0, 0, 1),
          (1, 1, 1, 1, 1))
NUM_ACTION_VALUES = 5  # Appendix B.2: each action dimension discretised to 5 values
STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION  # everything mj_step reads: an exact checkpoint


# --- geometry ------------------------------------------------------------------------------

@dataclass(frozen=True)
class MazeGeometry:
    """The maze as geometry: cells, walls, free space and the corridor's centre line.

    Cell ``(i, j)`` (row i from the top, column j) has its centre at
    ``x = (j + 0.5) * scaling - x_center``, ``y = y_center - (i + 0.5) * scaling``
    (``maze_v4.Maze.cell_rowcol_to_xy``), with the map centred on the origin.

    Args:
        maze_map: rows of 1 (wall) and 0 (free).
        scaling: side of a cell in metres.
    """

    maze_map: tuple = U_MAZE
    scaling: float = 4.0

    @property
    def walls(self) -> np.ndarray:
        """[rows, cols] bool, True on wall cells."""
        return np.asarray(self.maze_map, dtype=int) == 1

    @property
    def x_center(self) -> float:
        return self.walls.shape[1] / 2 * self.scaling

    @property
    def y_center(self) -> float:
        return self.walls.shape[0] / 2 * self.scaling

    def cell_rowcol_to_xy(self, rowcol) -> np.ndarray:
        """[..., 2] (i, j) cells -> [..., 2] (x, y) centres in metres."""
        rc = np.asarray(rowcol, dtype=float)
        return np.stack([(rc[..., 1] + 0.5) * self.scaling - self.x_center,
                         self.y_center - (rc[..., 0] + 0.5) * self.scaling], -1)

    def cell_xy_to_rowcol(self, xy) -> np.ndarray:
        """[..., 2] (x, y) -> [..., 2] int (i, j) of the cell that contains each point."""
        xy = np.asarray(xy, dtype=float)
        i = np.floor((self.y_center - xy[..., 1]) / self.scaling).astype(int)
        j = np.floor((xy[..., 0] + self.x_center) / self.scaling).astype(int)
        return np.stack([i, j], -1)

    def is_free(self, xy, margin: float = 0.0) -> np.ndarray:
        """[...] bool: points at least ``margin`` metres (Chebyshev) from every wall cell."""
        xy = np.asarray(xy, dtype=float)
        walls = self.walls
        ok = np.ones(xy.shape[:-1], dtype=bool)
        for dx in (-margin, margin):
            for dy in (-margin, margin):
                rc = self.cell_xy_to_rowcol(xy + np.array([dx, dy]))
                inside = ((rc[..., 0] >= 0) & (rc[..., 0] < walls.shape[0])
                          & (rc[..., 1] >= 0) & (rc[..., 1] < walls.shape[1]))
                rc = np.clip(rc, 0, np.array(walls.shape) - 1)
                ok &= inside & ~walls[rc[..., 0], rc[..., 1]]
        return ok

    def wall_rectangles(self) -> list[tuple[float, float, float, float]]:
        """(x_min, y_min, width, height) of every wall block, for drawing."""
        s = self.scaling
        out = []
        for i, j in zip(*np.nonzero(self.walls)):
            x, y = self.cell_rowcol_to_xy((i, j))
            out.append((x - s / 2, y - s / 2, s, s))
        return out

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the whole map, walls included."""
        return (-self.x_center, self.x_center, -self.y_center, self.y_center)

    def grid(self, spacing: float = 0.5, margin: float = 0.5) -> np.ndarray:
        """[M, 2] positions on a regular grid (``spacing`` m) over the free space, ``margin`` m from walls."""
        x0, x1, y0, y1 = self.extent
        xs = np.arange(x0 + spacing / 2, x1, spacing)
        ys = np.arange(y0 + spacing / 2, y1, spacing)
        xy = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
        return xy[self.is_free(xy, margin)]

    def cell_path(self, start, goal) -> list[tuple[int, int]]:
        """The shortest 4-connected path of free cells from ``start`` to ``goal`` (BFS)."""
        walls, start, goal = self.walls, tuple(start), tuple(goal)
        prev, frontier = {start: None}, [start]
        while frontier:
            nxt = []
            for i, j in frontier:
                for di, dj in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                    c = (i + di, j + dj)
                    if (0 <= c[0] < walls.shape[0] and 0 <= c[1] < walls.shape[1]
                            and not walls[c] and c not in prev):
                        prev[c] = (i, j)
                        nxt.append(c)
            frontier = nxt
        if goal not in prev:
            raise ValueError(f"cell {goal} cannot be reached from {start}")
        path = [goal]
        while path[-1] != start:
            path.append(prev[path[-1]])
        return path[::-1]


@dataclass(frozen=True)
class Corridor:
    """The corridor's centre line, a polyline through the cell centres from s0 to the goal.

    ``progress(xy)`` is the distance along the corridor from s0 (metres): the arc
    length of the nearest point of the centre line. In the U-maze it is the
    geodesic distance a walker must travel from s0, up to the corridor's width.
    """

    points: np.ndarray
    """[P, 2] vertices of the centre line, s0 first"""

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    def legs(self) -> np.ndarray:
        """[L] lengths (m) of the centre line's straight legs, s0 first (the U-maze's arms: 2, 2, 2)."""
        seg = np.diff(self.points, axis=0)
        unit = seg / np.linalg.norm(seg, axis=1, keepdims=True)
        turns = np.flatnonzero((unit[1:] * unit[:-1]).sum(1) < 1 - 1e-9) + 1  # a segment that changes direction
        return np.array([np.linalg.norm(part, axis=1).sum() for part in np.split(seg, turns)])

    def progress(self, xy) -> np.ndarray:
        """[...] metres along the corridor from s0 of the nearest centre-line point of each [..., 2] point."""
        xy = np.asarray(xy, dtype=float)
        a, b = self.points[:-1], self.points[1:]  # [S, 2] segments
        seg = b - a
        seg_len = np.linalg.norm(seg, axis=1)
        start = np.concatenate([[0.0], np.cumsum(seg_len)[:-1]])
        rel = xy[..., None, :] - a  # [..., S, 2]
        t = np.clip((rel * seg).sum(-1) / seg_len ** 2, 0.0, 1.0)  # [..., S]
        dist = np.linalg.norm(rel - t[..., None] * seg, axis=-1)
        k = dist.argmin(-1)
        return np.take_along_axis(start + t * seg_len, k[..., None], -1)[..., 0]


# --- the task ------------------------------------------------------------------------------

def action_values(low: np.ndarray, high: np.ndarray, num_values: int = NUM_ACTION_VALUES) -> np.ndarray:
    """Appendix B.2's discretisation: [A, num_values] equally spaced values over each dimension's range."""
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    return low[:, None] + (high - low)[:, None] * np.linspace(0.0, 1.0, num_values)[None, :]


@dataclass(frozen=True)
class MazeTask:
    """Start, goal and uniform-prior margin of a maze experiment.

    s0 is the centre of ``start_cell`` (one end of the U); the goal area is the disc
    of radius ``goal_radius`` around the centre of ``goal_cell`` (the other end).
    There is no episode end in representation learning: a walker carries on from
    where it is, and the prior decides when it goes back to s0.
    """

    geometry: MazeGeometry = MazeGeometry()
    start_cell: tuple = (1, 1)
    goal_cell: tuple = (3, 1)
    goal_radius: float = 0.5
    uniform_margin: float = 1.2
    """uniform prior: positions at least this far (m) from walls"""

    @property
    def s0_xy(self) -> np.ndarray:
        return self.geometry.cell_rowcol_to_xy(self.start_cell)

    @property
    def goal_xy(self) -> np.ndarray:
        return self.geometry.cell_rowcol_to_xy(self.goal_cell)

    @property
    def corridor(self) -> Corridor:
        path = self.geometry.cell_path(self.start_cell, self.goal_cell)
        return Corridor(self.geometry.cell_rowcol_to_xy(np.array(path)))

    def sample_free_xy(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """[n, 2] positions uniform over the free space (``uniform_margin`` from walls), by rejection."""
        x0, x1, y0, y1 = self.geometry.extent
        out = np.empty((0, 2))
        while len(out) < n:
            xy = rng.uniform([x0, y0], [x1, y1], size=(4 * n + 16, 2))
            out = np.concatenate([out, xy[self.geometry.is_free(xy, self.uniform_margin)]])
        return out[:n]


def coverage_cells(task: MazeTask, size: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Free-space cells of ``size`` m (default: a quarter of a maze cell) for a MuJoCo run's coverage.

    A MuJoCo run's ``coverage`` is the fraction of these cells that any walker's
    (x, y) has lain in (:func:`cells_visited`) since the start of training, a
    running total. Not the gridworld's :class:`erl_lite.metrics.CoverageTracker`
    (fraction of states visited in the last updates) nor chapter 1's
    :func:`erl_lite.coverage.random_walk_coverage` (plain random walks, no learning).

    Returns:
        ([C, 2] cell centres, [rows, cols] int map from a cell to its index, -1 on walls).
    """
    size = task.geometry.scaling / 4 if size is None else size
    x0, x1, y0, y1 = task.geometry.extent
    nx, ny = int(round((x1 - x0) / size)), int(round((y1 - y0) / size))
    centres = np.stack(np.meshgrid(x0 + size * (np.arange(nx) + 0.5), y0 + size * (np.arange(ny) + 0.5)), -1)
    free = task.geometry.is_free(centres)
    index = np.full(free.shape, -1)
    index[free] = np.arange(free.sum())
    return centres[free], index


def cells_visited(task: MazeTask, index: np.ndarray, xy: np.ndarray, size: float | None = None) -> np.ndarray:
    """Indices (into :func:`coverage_cells`) of the free cells that the [..., 2] points ``xy`` lie in.

    The MuJoCo coverage of :func:`coverage_cells`: a run marks these cells visited
    and logs the fraction of cells marked so far.
    """
    size = task.geometry.scaling / 4 if size is None else size
    x0, _, y0, _ = task.geometry.extent
    rc = np.floor((np.asarray(xy).reshape(-1, 2) - [x0, y0]) / size).astype(int)
    rc = np.clip(rc, 0, np.array(index.shape[::-1]) - 1)
    idx = index[rc[:, 1], rc[:, 0]]
    return np.unique(idx[idx >= 0])


# --- batched physics -----------------------------------------------------------------------

class BatchedMaze:
    """N walkers in a MuJoCo maze, stepped together on one model.

    Subclasses call :meth:`_setup` with gymnasium-robotics' env and the name of its body's
    ``MujocoEnv`` (``ant_env``, ``point_env``), and define :meth:`observation`,
    :meth:`unhealthy` and (if a control step does more than ``mj_step``) :meth:`step`, with
    whatever it does first vectorised over the walkers.

    Attributes:
        num_unhealthy: walkers reset to s0 for being unhealthy since construction.
    """

    task: MazeTask
    obs_dim: int

    def _setup(self, make_env, body: str, num_walkers: int, num_threads: int, action_scale: float = 1.0) -> None:
        """Take the model, rest pose, frame skip and control range of ``make_env().unwrapped.<body>``
        (:func:`body_model`: compiled once per process) and make N walkers at s0."""
        self.model, self.frame_skip, qpos, qvel, low, high = body_model(make_env, body)
        self.init_qpos, self.init_qvel, self.ctrl_low, self.ctrl_high = qpos.copy(), qvel.copy(), low.copy(), high.copy()
        self.datas = [mujoco.MjData(self.model) for _ in range(num_walkers)]
        self._qpos = np.zeros((num_walkers, self.model.nq))
        self._qvel = np.zeros((num_walkers, self.model.nv))
        self.values = action_values(action_scale * self.ctrl_low, action_scale * self.ctrl_high)  # [A, 5]
        self.num_unhealthy = 0
        self.num_threads = max(1, min(num_threads, num_walkers))
        chunks = np.array_split(np.arange(num_walkers), self.num_threads)
        self._chunks = [c for c in chunks if len(c)]
        self._pool = ThreadPoolExecutor(self.num_threads) if self.num_threads > 1 else None
        self.reset_to_s0(np.ones(num_walkers, dtype=bool))

    @property
    def num_walkers(self) -> int:
        return len(self.datas)

    @property
    def action_dim(self) -> int:
        return self.model.nu

    def s0_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) of s0: the model at rest with its (x, y) at the start."""
        qpos = self.init_qpos.copy()
        qpos[:2] = self.task.s0_xy
        return qpos, self.init_qvel.copy()

    def set_state(self, i: int, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Put walker ``i`` in the state (qpos, qvel), as ``MujocoEnv.set_state`` does after a reset."""
        d = self.datas[i]
        mujoco.mj_resetData(self.model, d)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(self.model, d)
        self._qpos[i], self._qvel[i] = d.qpos, d.qvel

    def reset_to_s0(self, mask: np.ndarray) -> None:
        """Send the walkers where ``mask`` [N] is True back to s0."""
        qpos, qvel = self.s0_state()
        for i in np.flatnonzero(mask):
            self.set_state(i, qpos, qvel)

    def uniform_pose(self, xy: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) at rest at position ``xy`` (the ant also draws a yaw)."""
        qpos = self.init_qpos.copy()
        qpos[:2] = xy
        return qpos, self.init_qvel.copy()

    def reset_uniform(self, mask: np.ndarray, rng: np.random.Generator) -> None:
        """Put the walkers where ``mask`` is True at rest at uniform free positions."""
        idx = np.flatnonzero(mask)
        for i, p in zip(idx, self.task.sample_free_xy(len(idx), rng)):
            self.set_state(i, *self.uniform_pose(p, rng))

    @property
    def qpos(self) -> np.ndarray:
        """[N, nq] positions; a copy."""
        return self._qpos.copy()

    @property
    def qvel(self) -> np.ndarray:
        """[N, nv] velocities; a copy."""
        return self._qvel.copy()

    @property
    def xy(self) -> np.ndarray:
        """[N, 2] positions (m) of the walker's body (the ant's torso, the point)."""
        return self._qpos[:, :2].copy()

    def continuous(self, action_idx: np.ndarray) -> np.ndarray:
        """[N, A] controls from [N, A] indices into the 5 values of each dimension."""
        return self.values[np.arange(self.action_dim), action_idx]

    sets_velocity = False
    """whether a control step first writes ``qvel`` [N, nv] into the walkers (a subclass's ``step``
    changed it, as the PointMaze clips it)"""

    def _step_chunk(self, idx: np.ndarray, ctrl: np.ndarray) -> None:
        """Walkers ``idx``: set the control (and the velocity), ``mj_step``, read the state back."""
        qpos, qvel, datas, model, skip = self._qpos, self._qvel, self.datas, self.model, self.frame_skip
        sets_velocity = self.sets_velocity
        for i in idx:
            d = datas[i]
            if sets_velocity:
                d.qvel[:] = qvel[i]
            d.ctrl[:] = ctrl[i]
            mujoco.mj_step(model, d, skip)
            qpos[i], qvel[i] = d.qpos, d.qvel

    def step(self, ctrl: np.ndarray) -> np.ndarray:
        """One control step of every walker with controls ``ctrl`` [N, A].

        Unhealthy walkers are reset to s0 after the step and counted.

        Returns:
            [N] bool, the walkers that were reset.
        """
        if self._pool is None:
            self._step_chunk(np.arange(self.num_walkers), ctrl)
        else:
            for f in [self._pool.submit(self._step_chunk, c, ctrl) for c in self._chunks]:
                f.result()
        bad = self.unhealthy(self._qpos, self._qvel)
        if bad.any():
            self.num_unhealthy += int(bad.sum())
            self.reset_to_s0(bad)
        return bad

    def unhealthy(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """[N] bool: a non-finite state (subclasses add their own conditions)."""
        return ~(np.isfinite(qpos).all(1) & np.isfinite(qvel).all(1))

    def state_dict(self) -> dict:
        """Every walker's full integration state (bit-exact resume) and the reset count."""
        size = mujoco.mj_stateSize(self.model, STATE_SPEC)
        states = np.empty((self.num_walkers, size))
        for i, d in enumerate(self.datas):
            mujoco.mj_getState(self.model, d, states[i], STATE_SPEC)
        return dict(states=states, num_unhealthy=self.num_unhealthy)

    def load_state_dict(self, state: dict) -> None:
        for i, d in enumerate(self.datas):
            mujoco.mj_setState(self.model, d, np.asarray(state["states"][i]), STATE_SPEC)
            mujoco.mj_forward(self.model, d)
            self._qpos[i], self._qvel[i] = d.qpos, d.qvel
        self.num_unhealthy = int(state["num_unhealthy"])

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


_BODIES: dict = {}


def body_model(make_env, body: str) -> tuple:
    """``(model, frame_skip, init_qpos, init_qvel, ctrl_low, ctrl_high)`` of ``make_env().unwrapped.<body>``.

    Compiled once per process and ``make_env`` (gymnasium-robotics writes and compiles the maze's
    MJCF on every ``gym.make``, about 0.1 s for the PointMaze): the walkers only read the model
    (every walker steps its own ``MjData``), so one model serves every batch of walkers. The arrays
    are the cache's: copy them before changing them.
    """
    key = (getattr(make_env, "__module__", ""), getattr(make_env, "__qualname__", repr(make_env)), body)
    if key not in _BODIES:
        env = make_env()
        inner = getattr(env.unwrapped, body)
        _BODIES[key] = (inner.model, inner.frame_skip, inner.init_qpos.copy(), inner.init_qvel.copy(),
                        inner.action_space.low.astype(float), inner.action_space.high.astype(float))
        env.close()
    return _BODIES[key]


def make_gym_maze(env_id: str, **kwargs):
    """``gym.make(env_id)`` of a gymnasium-robotics maze, without its temporary MJCF file.

    gymnasium-robotics prints a notice about its Adroit hand environments to stderr when it is
    first imported; it does not concern the mazes, so the import keeps it out of the chapters.
    """
    import contextlib
    import io

    import gymnasium as gym

    with contextlib.redirect_stderr(io.StringIO()):
        import gymnasium_robotics
    gym.register_envs(gymnasium_robotics)
    env = gym.make(env_id, **kwargs)
    remove_generated_xml(env)  # the model is loaded by now
    return env


def remove_generated_xml(env) -> None:
    """gymnasium-robotics writes the maze's MJCF to a new temp file on every make and never deletes it."""
    xml = getattr(env.unwrapped, "tmp_xml_file_path", None)
    if xml is not None and os.path.isfile(xml):
        os.remove(xml)


# --- priors (Section 3) ----------------------------------------------------------------------

def apply_prior(prior: str, walkers: BatchedMaze, p_reset: float, rng: np.random.Generator) -> np.ndarray:
    """Start a batch: ``nonuniform``: each walker back to s0 with probability ``p_reset``, else it
    carries on from where it is; ``uniform``: every walker at a uniform free position.

    Returns:
        [N] bool, the walkers that were moved.
    """
    if prior == "nonuniform":
        mask = rng.random(walkers.num_walkers) < p_reset
        walkers.reset_to_s0(mask)
    elif prior == "uniform":
        mask = np.ones(walkers.num_walkers, dtype=bool)
        walkers.reset_uniform(mask, rng)
    else:
        raise ValueError(f"unknown prior {prior!r}; known priors: nonuniform, uniform")
    return mask


def random_walk(walkers: BatchedMaze, num_steps: int, rng: np.random.Generator) -> np.ndarray:
    """The uniformly random policy mu for ``num_steps``: [N, num_steps + 1, 2] positions."""
    xy = np.empty((walkers.num_walkers, num_steps + 1, 2))
    xy[:, 0] = walkers.xy
    for t in range(num_steps):
        a = rng.integers(0, NUM_ACTION_VALUES, size=(walkers.num_walkers, walkers.action_dim))
        walkers.step(walkers.continuous(a))
        xy[:, t + 1] = walkers.xy
    return xy


# --- drawing -------------------------------------------------------------------------------

def draw_maze(ax, task: "MazeTask", trajectories=None, colors=None, **line_kw):
    """Top-down picture of the maze: walls, s0 (red), goal area (green), optional trajectories.

    Args:
        ax: a matplotlib Axes.
        trajectories: a list (or [B, T, 2] array) of [T, 2] torso positions.
    Returns:
        the Axes.
    """
    from matplotlib.patches import Circle, Rectangle

    for x, y, w, h in task.geometry.wall_rectangles():
        ax.add_patch(Rectangle((x, y), w, h, facecolor="0.35", edgecolor="0.2", lw=0.5, zorder=1))
    if trajectories is not None:
        line_kw = {"lw": 0.8, "alpha": 0.7, **line_kw}
        for k, tr in enumerate(trajectories):
            tr = np.asarray(tr)
            c = None if colors is None else colors[k % len(colors)]
            ax.plot(tr[:, 0], tr[:, 1], color=c, zorder=2, **line_kw)
    ax.add_patch(Circle(task.goal_xy, task.goal_radius, color="tab:green", alpha=0.6, zorder=3, label="goal"))
    ax.plot(*task.s0_xy, "o", color="red", ms=7, zorder=4, label="$s_0$")
    x0, x1, y0, y1 = task.geometry.extent
    ax.set_xlim(x0, x1), ax.set_ylim(y0, y1), ax.set_aspect("equal")
    ax.set_xlabel("x (m)"), ax.set_ylabel("y (m)")
    return ax


def render_frame(walkers: "BatchedMaze", i: int = 0, width: int = 480, height: int = 360,
                 distance: float = 26.0, elevation: float = -60.0):
    """A MuJoCo image [H, W, 3] uint8 of walker ``i`` in the maze, or None (with a printed note) without GL."""
    try:
        renderer = mujoco.Renderer(walkers.model, height, width)
    except Exception as err:  # no GL backend (set MUJOCO_GL=egl or osmesa before importing mujoco)
        print(f"note: no MuJoCo frame: no OpenGL backend ({type(err).__name__}: {err}); "
              f"MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}")
        return None
    try:
        cam = mujoco.MjvCamera()
        cam.lookat[:] = (0.0, 0.0, 0.0)
        cam.distance, cam.elevation, cam.azimuth = distance, elevation, 90.0
        renderer.update_scene(walkers.datas[i], camera=cam)
        return renderer.render().copy()
    finally:
        renderer.close()
