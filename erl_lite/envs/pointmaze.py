"""PointMaze (Section 4.2's maze with a simpler body): a point mass in gymnasium-robotics' U.

gymnasium-robotics' ``PointMaze_UMaze-v3`` is the same ``U_MAZE`` map as the
AntMaze with 1 m cells: a ball of radius 0.1 m on two slide joints, no gravity, a
2-dim force action in [-1, 1] (gear 100), velocities clipped to [-5, 5] m/s
before every step, ``dt = 0.01`` s and one MuJoCo step per control step. Its
observation is (x, y, vx, vy).

* :class:`PointMazeTask`: s0 at the centre of cell (1, 1), the goal at (3, 1),
  6 m apart along the corridor.
* :class:`BatchedPoints`: N points on that model; a control step is
  ``PointEnv.step`` without gymnasium (clip the velocity, set the control,
  ``mj_step``), checked against the gymnasium-robotics env in
  ``tests/test_pointmaze.py``. A point is never unhealthy (only a non-finite
  state resets it).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .mujoco_maze import U_MAZE, BatchedMaze, MazeGeometry, MazeTask, make_gym_maze

ENV_ID = "PointMaze_UMaze-v3"
MAZE_SIZE_SCALING = 1.0  # metres per cell (PointMazeEnv passes maze_size_scaling=1)
MAX_SPEED = 5.0  # PointEnv._clip_velocity
OBS_DIM = 2  # what pi_low reads besides the position: the velocity (vx, vy)


@dataclass(frozen=True)
class PointMazeTask(MazeTask):
    """The PointMaze experiment: a 1 m-cell U, s0 at cell (1, 1), the goal at (3, 1)."""

    geometry: MazeGeometry = field(default_factory=lambda: MazeGeometry(U_MAZE, MAZE_SIZE_SCALING))
    goal_radius: float = 0.25
    uniform_margin: float = 0.15
    """uniform prior: positions at least this far (m) from walls (the ball's radius is 0.1 m)"""


def make_gym_env(**kwargs):
    """gymnasium-robotics' ``PointMaze_UMaze-v3``."""
    return make_gym_maze(ENV_ID, **kwargs)


class BatchedPoints(BatchedMaze):
    """N point masses in the PointMaze, stepped together on one MuJoCo model.

    Args:
        num_points: N.
        task: start and goal.
        num_threads: threads that step the points (the result does not depend on it).
        action_scale: the 5 force values span ``action_scale`` x [-1, 1].
    """

    obs_dim = OBS_DIM

    def __init__(self, num_points: int, task: PointMazeTask | None = None, num_threads: int = 1,
                 action_scale: float = 1.0):
        self.task = PointMazeTask() if task is None else task
        self._setup(make_gym_env, "point_env", num_points, num_threads, action_scale)

    sets_velocity = True

    def step(self, ctrl: np.ndarray) -> np.ndarray:
        """``PointEnv.step`` of every point: clip the velocity (``set_state``) and the action, then
        ``mj_step``; clipped for all points at once, stepped one ``MjData`` at a time.

        ``set_state`` also calls ``mj_forward``, which writes nothing that ``mj_step`` reads (it
        recomputes the same quantities from qpos, qvel and ctrl first), so it is left out: the states
        are gymnasium-robotics' bit for bit (``tests/test_pointmaze.py``), and 32 points step 2.4 times
        as fast as with both done point by point (``benchmarks/pointmaze_throughput.py``).

        Args:
            ctrl: [N, 2] forces. Returns: [N] bool, the points reset (never, unless non-finite).
        """
        np.clip(self._qvel, -MAX_SPEED, MAX_SPEED, out=self._qvel)
        return super().step(np.clip(ctrl, -1.0, 1.0))

    def observation(self) -> np.ndarray:
        """[N, 2] the velocity (vx, vy) / 5 m/s, in [-1, 1]."""
        return self._qvel / MAX_SPEED
