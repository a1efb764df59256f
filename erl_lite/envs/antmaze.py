"""AntMaze (Section 4.2, Appendix B.2): the ant's task and N ants stepped together.

The maze itself (geometry, corridor, priors, drawing) is shared with PointMaze in
:mod:`erl_lite.envs.mujoco_maze`; this module adds what is the ant's:

* :class:`AntMazeTask`: the U of gymnasium-robotics' ``AntMaze_UMaze-v5``
  (``maze_size_scaling = 4``: the paper's "4 x 4 x 4 blocks"), s0 at one end, the
  goal at the other, and the healthy range: an ant whose torso leaves
  ``healthy_z`` or turns over (up axis below the horizontal), or whose state is
  not finite, is *unhealthy*: it is put back at s0 and counted.
* :class:`BatchedAnts`: N ants on the MuJoCo model of ``AntMaze_UMaze-v5``
  (contact forces off, a 27-dim observation), one ``mj_step(model, data, 5)`` per
  ant and control step, exactly what ``MujocoEnv.do_simulation`` does without the
  gymnasium per-step overhead (``tests/test_antmaze.py`` checks the states agree
  with the gymnasium-robotics env).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .mujoco_maze import (NUM_ACTION_VALUES, U_MAZE, BatchedMaze, Corridor, MazeGeometry,  # noqa: F401
                          MazeTask, action_values, apply_prior, coverage_cells, draw_maze,
                          random_walk, make_gym_maze, render_frame)

ENV_ID = "AntMaze_UMaze-v5"
MAZE_SIZE_SCALING = 4.0  # metres per cell (AntMazeEnv passes maze_size_scaling=4)
FRAME_SKIP = 5  # MuJoCo steps of dt = 0.01 s per control step (20 Hz)
HEALTHY_Z = (0.2, 1.0)  # Ant-v5's healthy_z_range (m)
OBS_DIM = 27  # qpos[2:] (13) + qvel (14), contact forces off


def ant_upright(qpos: np.ndarray) -> np.ndarray:
    """[N] the z component of the torso's up axis, from the quaternion qpos[:, 3:7] (w, x, y, z)."""
    qx, qy = qpos[:, 4], qpos[:, 5]
    return 1.0 - 2.0 * (qx ** 2 + qy ** 2)


@dataclass(frozen=True)
class AntMazeTask(MazeTask):
    """The AntMaze experiment (Appendix B.2): a 4 m-cell U, s0 at (1, 1), the goal at (3, 1).

    ``healthy_z`` is Ant-v5's range; ``(0.2, inf)`` counts only falls and flips, not hops.
    """

    geometry: MazeGeometry = field(default_factory=lambda: MazeGeometry(U_MAZE, MAZE_SIZE_SCALING))
    healthy_z: tuple = HEALTHY_Z
    uniform_margin: float = 1.2
    """uniform prior: torso positions at least this far (m) from walls, so the legs start clear of them"""

    def unhealthy(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """[N] bool: torso height outside ``healthy_z``, flipped over, or a non-finite state."""
        z = qpos[:, 2]
        finite = np.isfinite(qpos).all(1) & np.isfinite(qvel).all(1)
        return ~finite | (z < self.healthy_z[0]) | (z > self.healthy_z[1]) | (ant_upright(qpos) < 0.0)


def ant_task(unhealthy: str = "ant-v5") -> AntMazeTask:
    """The AntMaze task with the healthy range that :class:`~erl_lite.config.MujocoERLConfig`'s
    ``unhealthy`` names: ``ant-v5`` (Ant-v5's ``healthy_z``, a hop above 1 m counts) or ``fallen``
    (only falls below 0.2 m and flips)."""
    if unhealthy not in ("ant-v5", "fallen"):
        raise ValueError(f"unhealthy must be ant-v5 or fallen, got {unhealthy!r}")
    return AntMazeTask(healthy_z=HEALTHY_Z if unhealthy == "ant-v5" else (HEALTHY_Z[0], float("inf")))


def make_gym_env(**kwargs):
    """gymnasium-robotics' ``AntMaze_UMaze-v5`` with contact forces off (27-dim observation)."""
    kwargs.setdefault("include_cfrc_ext_in_observation", False)
    return make_gym_maze(ENV_ID, **kwargs)


class BatchedAnts(BatchedMaze):
    """N ants in the AntMaze, stepped together on one MuJoCo model.

    ``step(ctrl)`` is ``MujocoEnv._step_mujoco_simulation`` for every ant (``data.ctrl = a``,
    ``mj_step(model, data, nstep=5)``) minus ``mj_rnePostConstraint``, which only fills the
    contact forces, left out of the observation here.

    Args:
        num_ants: N.
        task: start, goal and healthy range.
        num_threads: threads that step the ants (the result does not depend on it).
        action_scale: the 5 torque values span ``action_scale`` x the actuators' range.
    """

    obs_dim = OBS_DIM

    def __init__(self, num_ants: int, task: AntMazeTask | None = None, num_threads: int = 1,
                 action_scale: float = 1.0):
        self.task = AntMazeTask() if task is None else task
        self._setup(make_gym_env, "ant_env", num_ants, num_threads, action_scale)

    @property
    def num_ants(self) -> int:
        return self.num_walkers

    def uniform_pose(self, xy, rng):
        """At rest at ``xy``, facing a uniform yaw."""
        qpos, qvel = self.init_qpos.copy(), self.init_qvel.copy()
        a = rng.uniform(-np.pi, np.pi)
        qpos[:2], qpos[3:7] = xy, (np.cos(a / 2), 0.0, 0.0, np.sin(a / 2))
        return qpos, qvel

    def observation(self) -> np.ndarray:
        """[N, 27] the gymnasium-robotics ``observation`` (qpos without x, y; qvel)."""
        return np.concatenate([self._qpos[:, 2:], self._qvel], 1)

    def unhealthy(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        return self.task.unhealthy(qpos, qvel)


def random_action_resets(num_ants: int, num_steps: int, rng: np.random.Generator, action_scale: float = 1.0,
                         unhealthy: str = "ant-v5") -> float:
    """Resets to s0 per 1000 control steps per ant under the random policy mu from s0.

    Args:
        action_scale, unhealthy: as :class:`~erl_lite.config.MujocoERLConfig` (``ant-v5`` or ``fallen``).
    """
    ants = BatchedAnts(num_ants, ant_task(unhealthy), action_scale=action_scale)
    random_walk(ants, num_steps, rng)
    return 1000.0 * ants.num_unhealthy / (num_ants * num_steps)
