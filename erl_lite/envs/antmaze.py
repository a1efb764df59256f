"""AntMaze (Section 4.2, Appendix B.2): the maze geometry apart from the task; batched physics.

Three pieces, kept apart as gymnasium-robotics' ``maze_v4.py`` keeps them:

* :class:`MazeGeometry`: the map (``U_MAZE``, 5 x 5 cells, ``maze_size_scaling = 4``:
  the paper's "4 x 4 x 4 blocks"), the cell <-> (x, y) conversions of
  ``maze_v4.Maze``, the free space, the corridor's centre line and the distance
  along it, grids of positions and of coverage cells. Pure geometry, no physics.
* :class:`AntMazeTask`: what the experiment adds: the fixed start s0 at one end of
  the U, the goal area at the other, the healthy range (an ant that flips over or
  leaves it is reset to s0 and counted), the 5-value discretisation of each of
  the 8 action dimensions, and the two start-state priors of Section 3.
* :class:`BatchedAnts`: N ants stepping together on the MuJoCo model of
  gymnasium-robotics' ``AntMaze_UMaze-v5`` (contact forces off, a 27-dim
  observation), one ``MjData`` per ant and one ``mj_step(model, data, 5)`` call
  per ant and control step, exactly what ``MujocoEnv.do_simulation`` does
  without the gymnasium per-step overhead (``tests/test_antmaze.py`` checks the
  states agree with the gymnasium-robotics env).

Drawing: :func:`draw_maze` (top-down matplotlib: walls, s0, goal, trajectories)
and :func:`render_frame` (a MuJoCo image where a GL backend exists).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"  # headless: Mesa's EGL renders off-screen; must precede `import mujoco`
import mujoco  # noqa: E402

ENV_ID = "AntMaze_UMaze-v5"
# gymnasium-robotics' U_MAZE (maps.py): 1 wall, 0 free.
U_MAZE = ((1, 1, 1, 1, 1),
          (1, 0, 0, 0, 1),
          (1, 1, 1, 0, 1),
          (1, 0, 0, 0, 1),
          (1, 1, 1, 1, 1))
MAZE_SIZE_SCALING = 4.0  # metres per cell (AntMazeEnv passes maze_size_scaling=4)
FRAME_SKIP = 5  # MuJoCo steps of dt = 0.01 s per control step (20 Hz)
NUM_ACTION_VALUES = 5  # Appendix B.2: each action dimension discretised to 5 values
HEALTHY_Z = (0.2, 1.0)  # Ant-v5's healthy_z_range (m)
OBS_DIM = 27  # qpos[2:] (13) + qvel (14), contact forces off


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
    scaling: float = MAZE_SIZE_SCALING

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


def ant_upright(qpos: np.ndarray) -> np.ndarray:
    """[N] the z component of the torso's up axis, from the quaternion qpos[:, 3:7] (w, x, y, z)."""
    qx, qy = qpos[:, 4], qpos[:, 5]
    return 1.0 - 2.0 * (qx ** 2 + qy ** 2)


@dataclass(frozen=True)
class AntMazeTask:
    """Start, goal, healthy range and actions of the AntMaze experiment (Appendix B.2).

    ## Starting State
    s0: the ant at rest, joints at 0, torso at height 0.75 m over the centre of
    ``start_cell`` (one end of the U); the goal area is the disc of radius
    ``goal_radius`` around the centre of ``goal_cell`` (the other end).

    ## Episode End
    There is none in representation learning: a walker carries on from where it
    is, and the prior decides when it goes back to s0. An ant whose torso
    leaves ``healthy_z`` or turns over (up axis below the horizontal), or whose
    state is not finite, is *unhealthy*: it is put back at s0 and counted.
    """

    geometry: MazeGeometry = field(default_factory=MazeGeometry)
    start_cell: tuple = (1, 1)
    goal_cell: tuple = (3, 1)
    goal_radius: float = 0.5
    healthy_z: tuple = HEALTHY_Z
    uniform_margin: float = 1.2
    """uniform prior: torso positions at least this far (m) from walls, so the legs start clear of them"""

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

    def unhealthy(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """[N] bool: torso height outside ``healthy_z``, flipped over, or a non-finite state."""
        z = qpos[:, 2]
        finite = np.isfinite(qpos).all(1) & np.isfinite(qvel).all(1)
        return ~finite | (z < self.healthy_z[0]) | (z > self.healthy_z[1]) | (ant_upright(qpos) < 0.0)

    def sample_free_xy(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """[n, 2] torso positions uniform over the free space (``uniform_margin`` from walls), by rejection."""
        x0, x1, y0, y1 = self.geometry.extent
        out = np.empty((0, 2))
        while len(out) < n:
            xy = rng.uniform([x0, y0], [x1, y1], size=(4 * n + 16, 2))
            out = np.concatenate([out, xy[self.geometry.is_free(xy, self.uniform_margin)]])
        return out[:n]


# --- batched physics -----------------------------------------------------------------------

def make_gym_env(**kwargs):
    """gymnasium-robotics' ``AntMaze_UMaze-v5`` with contact forces off (27-dim observation)."""
    import gymnasium as gym
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    kwargs.setdefault("include_cfrc_ext_in_observation", False)
    env = gym.make(ENV_ID, **kwargs)
    # gymnasium-robotics writes the maze's MJCF to a new file in the temp directory on every
    # make and never deletes it; the model is loaded by now, so remove it.
    xml = getattr(env.unwrapped, "tmp_xml_file_path", None)
    if xml is not None and os.path.isfile(xml):
        os.remove(xml)
    return env


class BatchedAnts:
    """N ants in the AntMaze, stepped together on one MuJoCo model.

    ``step(ctrl)`` is ``MujocoEnv._step_mujoco_simulation`` for every ant (``data.ctrl = a``,
    ``mj_step(model, data, nstep=5)``) minus ``mj_rnePostConstraint``, which only fills the
    contact forces, left out of the observation here.

    Args:
        num_ants: N.
        task: start, goal and healthy range.
    Attributes:
        model: the ``MjModel`` of gymnasium-robotics' env (maze walls included).
        init_qpos, init_qvel: the ant at rest at the origin (x, y replaced by the start).
        num_unhealthy: ants reset to s0 for being unhealthy since construction.
    """

    def __init__(self, num_ants: int, task: AntMazeTask | None = None):
        self.task = AntMazeTask() if task is None else task
        env = make_gym_env()
        ant = env.unwrapped.ant_env
        self.model = ant.model
        self.init_qpos, self.init_qvel = ant.init_qpos.copy(), ant.init_qvel.copy()
        self.frame_skip = ant.frame_skip
        self.ctrl_low, self.ctrl_high = ant.action_space.low.astype(float), ant.action_space.high.astype(float)
        env.close()
        self.datas = [mujoco.MjData(self.model) for _ in range(num_ants)]
        self._qpos = np.zeros((num_ants, self.model.nq))
        self._qvel = np.zeros((num_ants, self.model.nv))
        self.values = action_values(self.ctrl_low, self.ctrl_high)  # [8, 5]
        self.num_unhealthy = 0
        self.reset_to_s0(np.ones(num_ants, dtype=bool))

    @property
    def num_ants(self) -> int:
        return len(self.datas)

    @property
    def action_dim(self) -> int:
        return self.model.nu

    def s0_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(qpos [15], qvel [14]) of s0."""
        qpos = self.init_qpos.copy()
        qpos[:2] = self.task.s0_xy
        return qpos, self.init_qvel.copy()

    def set_state(self, i: int, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Put ant ``i`` in the state (qpos, qvel), as ``MujocoEnv.set_state`` does."""
        d = self.datas[i]
        mujoco.mj_resetData(self.model, d)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(self.model, d)
        self._qpos[i], self._qvel[i] = d.qpos, d.qvel

    def reset_to_s0(self, mask: np.ndarray) -> None:
        """Send the ants where ``mask`` [N] is True back to s0."""
        qpos, qvel = self.s0_state()
        for i in np.flatnonzero(mask):
            self.set_state(i, qpos, qvel)

    def reset_uniform(self, mask: np.ndarray, rng: np.random.Generator) -> None:
        """Put the ants where ``mask`` is True at rest at uniform free positions, facing a uniform yaw."""
        idx = np.flatnonzero(mask)
        xy = self.task.sample_free_xy(len(idx), rng)
        yaw = rng.uniform(-np.pi, np.pi, len(idx))
        for i, p, a in zip(idx, xy, yaw):
            qpos, qvel = self.init_qpos.copy(), self.init_qvel.copy()
            qpos[:2], qpos[3:7] = p, (np.cos(a / 2), 0.0, 0.0, np.sin(a / 2))
            self.set_state(i, qpos, qvel)

    @property
    def qpos(self) -> np.ndarray:
        """[N, 15] positions (torso x, y, z, quaternion, 8 joint angles); a copy."""
        return self._qpos.copy()

    @property
    def qvel(self) -> np.ndarray:
        """[N, 14] velocities; a copy."""
        return self._qvel.copy()

    @property
    def xy(self) -> np.ndarray:
        """[N, 2] torso positions (m)."""
        return self._qpos[:, :2].copy()

    def observation(self) -> np.ndarray:
        """[N, 27] the gymnasium-robotics ``observation`` (qpos without x, y; qvel)."""
        return np.concatenate([self._qpos[:, 2:], self._qvel], 1)

    def continuous(self, action_idx: np.ndarray) -> np.ndarray:
        """[N, 8] torques from [N, 8] indices into the 5 values of each dimension."""
        return self.values[np.arange(self.action_dim), action_idx]

    def step(self, ctrl: np.ndarray) -> np.ndarray:
        """One control step (5 MuJoCo steps) of every ant with torques ``ctrl`` [N, 8].

        Unhealthy ants are reset to s0 after the step and counted.

        Returns:
            [N] bool, the ants that were reset.
        """
        m, n = self.model, self.frame_skip
        qpos, qvel = self._qpos, self._qvel
        for i, d in enumerate(self.datas):
            d.ctrl[:] = ctrl[i]
            mujoco.mj_step(m, d, n)
            qpos[i], qvel[i] = d.qpos, d.qvel
        bad = self.task.unhealthy(qpos, qvel)
        if bad.any():
            self.num_unhealthy += int(bad.sum())
            self.reset_to_s0(bad)
        return bad


# --- priors (Section 3) ----------------------------------------------------------------------

def apply_prior(prior: str, ants: BatchedAnts, p_reset: float, rng: np.random.Generator) -> np.ndarray:
    """Start a batch: ``nonuniform``: each ant back to s0 with probability ``p_reset``, else it
    carries on from where it is; ``uniform``: every ant at a uniform free position.

    Returns:
        [N] bool, the ants that were moved.
    """
    if prior == "nonuniform":
        mask = rng.random(ants.num_ants) < p_reset
        ants.reset_to_s0(mask)
    elif prior == "uniform":
        mask = np.ones(ants.num_ants, dtype=bool)
        ants.reset_uniform(mask, rng)
    else:
        raise ValueError(f"unknown prior {prior!r}; known priors: nonuniform, uniform")
    return mask


def random_walk(ants: BatchedAnts, num_steps: int, rng: np.random.Generator) -> np.ndarray:
    """The uniformly random policy mu for ``num_steps``: [N, num_steps + 1, 2] torso positions."""
    xy = np.empty((ants.num_ants, num_steps + 1, 2))
    xy[:, 0] = ants.xy
    for t in range(num_steps):
        ants.step(ants.continuous(rng.integers(0, NUM_ACTION_VALUES, size=(ants.num_ants, ants.action_dim))))
        xy[:, t + 1] = ants.xy
    return xy


# --- drawing -------------------------------------------------------------------------------

def draw_maze(ax, task: AntMazeTask | None = None, trajectories=None, colors=None, **line_kw):
    """Top-down picture of the maze: walls, s0 (red), goal area (green), optional trajectories.

    Args:
        ax: a matplotlib Axes.
        trajectories: a list (or [B, T, 2] array) of [T, 2] torso positions.
    Returns:
        the Axes.
    """
    from matplotlib.patches import Circle, Rectangle

    task = AntMazeTask() if task is None else task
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


def render_frame(ants: BatchedAnts, i: int = 0, width: int = 480, height: int = 360,
                 distance: float = 26.0, elevation: float = -60.0):
    """A MuJoCo image [H, W, 3] uint8 of ant ``i`` in the maze, or None (with a printed note) without GL."""
    try:
        renderer = mujoco.Renderer(ants.model, height, width)
    except Exception as err:  # no GL backend (set MUJOCO_GL=egl or osmesa before importing mujoco)
        print(f"note: no MuJoCo frame: no OpenGL backend ({type(err).__name__}: {err}); "
              f"MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}")
        return None
    try:
        cam = mujoco.MjvCamera()
        cam.lookat[:] = (0.0, 0.0, 0.0)
        cam.distance, cam.elevation, cam.azimuth = distance, elevation, 90.0
        renderer.update_scene(ants.datas[i], camera=cam)
        return renderer.render().copy()
    finally:
        renderer.close()
